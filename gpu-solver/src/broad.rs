//! The contact pairs' broad phase in compute shaders (`broad.wgsl`): the pair list of
//! bar-hinge's `Contact::pairs` (every vertex–triangle and edge–edge pair within the search
//! reach, neighbours on the flat sheet left out), found on the GPU from the GPU's positions,
//! with each node's list of its pair slots, so that the contact kernels never wait for the
//! CPU. A sort-based uniform grid (counting sorts with integer atomics and exclusive scans;
//! each list an atomic fills is sorted before use, so the result does not depend on
//! scheduling); the shader's header says how. What comes back to the CPU is three integers
//! per search (the entries, an overflow flag and the pairs, to size the buffers) and two
//! floats per look (the largest drift from where the pairs were found, and the largest
//! motion since the last look).
//!
//! The cells are the mean rest size of the inflated primitives' boxes (the triangles keep
//! their size while folding), as in bar-hinge's grid. A primitive whose box spans more than
//! [`MAX_CELLS`] cells (a bar far longer than the mesh's mean element, lying across the
//! grid's axes, or a diverging state) stops the search, and the caller searches on the CPU
//! instead; so does a grid larger than the device's storage bindings.

use crate::buffers::{bind_group, binding_cap, groups, storage, vec4s};
use crate::error::GpuError;
use crate::layout::{GpuContactPair, BROAD_WGSL};
use crate::readback::read_mapped;
use bar_hinge::contact::broad::Aabb;
use bar_hinge::Model;
use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

/// The broad phase's uniform block (`BroadParams` in `broad.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuBroadParams {
    pub n_nodes: u32,
    pub n_faces: u32,
    pub n_edges: u32,
    /// The hash table's length − 1 (a power of two).
    pub table_mask: u32,
    /// 1 / the cell size.
    pub inv_cell: f32,
    /// Pairs closer than this are listed.
    pub reach: f32,
    /// `h`: pairs closer than this at rest are left out.
    pub thickness: f32,
    pub n_entries: u32,
    pub n_pairs: u32,
    /// The most cells one primitive may span before the search gives way to the CPU's:
    /// [`MAX_CELLS`], or less where the primitives are so many that their entries could
    /// overflow a `u32` count.
    pub max_cells: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// The most cells one primitive's box may span on the GPU (4,096: a box 16 cells wide on
/// each axis).
pub const MAX_CELLS: u32 = 4096;

/// A scan's uniform block (`ScanParams`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuScanParams {
    pub n: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// `@binding`s of `broad.wgsl` (a naga test checks them against the shader).
pub mod binding {
    pub const PARAMS: u32 = 0;
    pub const POS: u32 = 1;
    pub const REST: u32 = 2;
    pub const NODE_AT: u32 = 3;
    pub const PRIMS: u32 = 4;
    pub const PRIM_CELLS: u32 = 5;
    pub const ENTRIES: u32 = 6;
    pub const BUCKETS: u32 = 7;
    pub const CURSOR: u32 = 8;
    pub const SORTED: u32 = 9;
    pub const QUERY_PAIRS: u32 = 10;
    pub const OUT_PAIRS: u32 = 11;
    pub const PARTNER: u32 = 12;
    pub const STATUS: u32 = 13;
    pub const NODE_SLOTS: u32 = 14;
    pub const SLOT_CURSOR: u32 = 15;
    pub const ITEMS: u32 = 16;
    pub const ANCHOR: u32 = 17;
    pub const LAST: u32 = 18;
    pub const LOOKS: u32 = 19;
    pub const SCAN: u32 = 20;
    pub const SCAN_DATA: u32 = 21;
    pub const SCAN_SUMS: u32 = 22;

    /// Every binding, by its name in the shader.
    pub const ALL: [(&str, u32); 23] = [
        ("bp", PARAMS),
        ("pos", POS),
        ("rest", REST),
        ("node_at", NODE_AT),
        ("prims", PRIMS),
        ("prim_cells", PRIM_CELLS),
        ("entries", ENTRIES),
        ("buckets", BUCKETS),
        ("cursor", CURSOR),
        ("sorted", SORTED),
        ("query_pairs", QUERY_PAIRS),
        ("out_pairs", OUT_PAIRS),
        ("partner", PARTNER),
        ("status", STATUS),
        ("node_slots", NODE_SLOTS),
        ("slot_cursor", SLOT_CURSOR),
        ("items", ITEMS),
        ("anchor", ANCHOR),
        ("last", LAST),
        ("looks", LOOKS),
        ("scan", SCAN),
        ("scan_data", SCAN_DATA),
        ("scan_sums", SCAN_SUMS),
    ];
}

/// The bindings each entry point of `broad.wgsl` uses, ascending (a naga test checks them
/// against what the shader's entry points use).
pub fn uses(entry: &str) -> &'static [u32] {
    use binding::*;
    match entry {
        "grid_count" => &[PARAMS, POS, NODE_AT, PRIMS, PRIM_CELLS, STATUS],
        "grid_fill" => &[
            PARAMS, POS, NODE_AT, PRIMS, PRIM_CELLS, ENTRIES, BUCKETS, STATUS,
        ],
        "grid_scatter" => &[PARAMS, ENTRIES, CURSOR, SORTED],
        "pairs_count" | "pairs_write" => &[
            PARAMS,
            POS,
            REST,
            NODE_AT,
            PRIMS,
            BUCKETS,
            SORTED,
            QUERY_PAIRS,
            OUT_PAIRS,
            PARTNER,
            STATUS,
        ],
        "slots_count" => &[PARAMS, OUT_PAIRS, NODE_SLOTS],
        "slots_fill" => &[PARAMS, OUT_PAIRS, SLOT_CURSOR, ITEMS],
        "slots_sort" => &[PARAMS, NODE_SLOTS, ITEMS],
        "looks_at" => &[PARAMS, POS, ANCHOR, LAST, LOOKS],
        _ => &[SCAN, SCAN_DATA, SCAN_SUMS],
    }
}

/// The entry points of `broad.wgsl`, in the shader's order.
pub const ENTRIES: [&str; 12] = [
    "grid_count",
    "grid_fill",
    "grid_scatter",
    "pairs_count",
    "pairs_write",
    "slots_count",
    "slots_fill",
    "slots_sort",
    "looks_at",
    "scan_local",
    "scan_blocks",
    "scan_add",
];

/// A storage buffer of `bytes` (at least 16), zeroed.
fn buffer(device: &wgpu::Device, label: &str, bytes: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.max(16).next_multiple_of(16),
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_DST
            | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}

/// A storage buffer that grows (doubling) as what it must hold grows.
pub(crate) struct Growing {
    label: &'static str,
    pub(crate) buf: wgpu::Buffer,
    bytes: u64,
}

impl Growing {
    fn new(device: &wgpu::Device, label: &'static str) -> Growing {
        // Room for one of the largest element (a pair, 32 bytes) and more.
        Growing {
            label,
            buf: buffer(device, label, 64),
            bytes: 64,
        }
    }

    /// At least `bytes` long (made anew, empty, where it was shorter).
    fn hold(&mut self, device: &wgpu::Device, bytes: u64) {
        if bytes > self.bytes {
            let size = bytes.max(2 * self.bytes).next_multiple_of(16);
            self.buf = buffer(device, self.label, size);
            self.bytes = size;
        }
    }
}

/// The broad phase of one model on one device, over the solver's positions.
pub(crate) struct GpuBroad {
    device: wgpu::Device,
    queue: wgpu::Queue,
    /// The solver's positions (GPU order).
    pos: wgpu::Buffer,
    params: GpuBroadParams,
    uniform: wgpu::Buffer,
    pipelines: Vec<wgpu::ComputePipeline>,
    rest: wgpu::Buffer,
    node_at: wgpu::Buffer,
    prims: wgpu::Buffer,
    prim_cells: wgpu::Buffer,
    status: wgpu::Buffer,
    query_pairs: wgpu::Buffer,
    /// `n + 1` offsets: the contact kernels' `contact_offsets`.
    pub(crate) node_slots: wgpu::Buffer,
    slot_cursor: wgpu::Buffer,
    /// Where the nodes were at the last search (GPU order).
    pub(crate) anchor: wgpu::Buffer,
    last: wgpu::Buffer,
    looks: wgpu::Buffer,
    entries: Growing,
    sorted: Growing,
    buckets: Growing,
    cursor: Growing,
    /// The pairs (`GpuContactPair`, GPU node indices).
    pub(crate) out_pairs: Growing,
    partner: Growing,
    /// `4 × pair + slot` per node: the contact kernels' `contact_items`.
    pub(crate) items: Growing,
    /// `looks_at`'s bind group (its buffers never change).
    looks_bind: Option<wgpu::BindGroup>,
    /// Pair searches run on the GPU.
    pub(crate) searches: u64,
}

impl GpuBroad {
    /// The broad phase of `model` at the positions `pos` (GPU order; `node_at`: model node →
    /// GPU node), listing pairs within `reach` and leaving out those closer than
    /// `thickness` at rest.
    pub(crate) fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        model: &Model,
        node_at: &[u32],
        pos: &wgpu::Buffer,
        reach: f64,
        thickness: f64,
    ) -> GpuBroad {
        let n = model.nodes();
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("broad.wgsl"),
            source: wgpu::ShaderSource::Wgsl(BROAD_WGSL.into()),
        });
        let pipelines = ENTRIES
            .iter()
            .map(|e| crate::buffers::pipeline(device, &module, e))
            .collect();
        // The cell: the mean size of the inflated boxes at rest, as bar-hinge's grid takes it.
        let extent = |nodes: &[u32], r: f64| {
            Aabb::of(
                nodes
                    .iter()
                    .map(|&i| model.rest[i as usize].as_dvec3().to_array()),
            )
            .inflated(r)
            .extent()
        };
        let sizes: Vec<f64> = model
            .faces
            .iter()
            .map(|t| extent(t, reach))
            .chain(model.bars.iter().map(|e| extent(e, 0.5 * reach)))
            .collect();
        let mean = sizes.iter().sum::<f64>() / sizes.len().max(1) as f64;
        let prims: Vec<[u32; 4]> = model
            .faces
            .iter()
            .map(|t| [t[0], t[1], t[2], 0])
            .chain(model.bars.iter().map(|e| [e[0], e[1], e[1], 1]))
            .collect();
        let params = GpuBroadParams {
            n_nodes: n as u32,
            n_faces: model.faces.len() as u32,
            n_edges: model.bars.len() as u32,
            table_mask: 0,
            inv_cell: if mean > 0.0 { (1.0 / mean) as f32 } else { 1.0 },
            reach: reach as f32,
            thickness: thickness as f32,
            max_cells: MAX_CELLS.min((u32::MAX as usize / prims.len().max(1)) as u32),
            ..Default::default()
        };
        let init =
            |label: &str, bytes: &[u8]| storage(device, label, bytes, wgpu::BufferUsages::empty());
        let mut broad = GpuBroad {
            device: device.clone(),
            queue: queue.clone(),
            pos: pos.clone(),
            uniform: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("broad"),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            }),
            params,
            pipelines,
            rest: init("broad rest", bytemuck::cast_slice(&vec4s(&model.rest))),
            node_at: init("broad node_at", bytemuck::cast_slice(node_at)),
            prims: init("broad prims", bytemuck::cast_slice(&prims)),
            prim_cells: buffer(device, "prim_cells", 4 * (prims.len() as u64 + 1)),
            status: buffer(device, "broad status", 16),
            query_pairs: buffer(
                device,
                "query_pairs",
                4 * (n as u64 + model.bars.len() as u64 + 1),
            ),
            node_slots: buffer(device, "contact_offsets", 4 * (n as u64 + 1)),
            slot_cursor: buffer(device, "slot_cursor", 4 * n as u64),
            anchor: buffer(device, "anchor", 16 * n as u64),
            last: buffer(device, "last look", 16 * n as u64),
            looks: buffer(device, "looks", 16),
            entries: Growing::new(device, "grid entries"),
            sorted: Growing::new(device, "grid sorted"),
            buckets: Growing::new(device, "grid buckets"),
            cursor: Growing::new(device, "grid cursor"),
            out_pairs: Growing::new(device, "pairs"),
            partner: Growing::new(device, "partner"),
            items: Growing::new(device, "contact_items"),
            looks_bind: None,
            searches: 0,
        };
        broad.looks_bind = Some(broad.bind("looks_at"));
        broad
    }

    fn pipeline(&self, entry: &str) -> &wgpu::ComputePipeline {
        &self.pipelines[ENTRIES
            .iter()
            .position(|e| *e == entry)
            .expect("an entry point")]
    }

    /// The bind group of `entry` over the buffers now.
    fn bind(&self, entry: &str) -> wgpu::BindGroup {
        use binding::*;
        let of = |b: u32| -> &wgpu::Buffer {
            match b {
                PARAMS => &self.uniform,
                POS => &self.pos,
                REST => &self.rest,
                NODE_AT => &self.node_at,
                PRIMS => &self.prims,
                PRIM_CELLS => &self.prim_cells,
                ENTRIES => &self.entries.buf,
                BUCKETS => &self.buckets.buf,
                CURSOR => &self.cursor.buf,
                SORTED => &self.sorted.buf,
                QUERY_PAIRS => &self.query_pairs,
                OUT_PAIRS => &self.out_pairs.buf,
                PARTNER => &self.partner.buf,
                STATUS => &self.status,
                NODE_SLOTS => &self.node_slots,
                SLOT_CURSOR => &self.slot_cursor,
                ITEMS => &self.items.buf,
                ANCHOR => &self.anchor,
                LAST => &self.last,
                _ => &self.looks,
            }
        };
        let list: Vec<(u32, &wgpu::Buffer)> = uses(entry).iter().map(|&b| (b, of(b))).collect();
        bind_group(&self.device, entry, self.pipeline(entry), &list)
    }

    /// Records `entry` over `n` threads.
    fn dispatch(&self, enc: &mut wgpu::CommandEncoder, entry: &str, n: u32) {
        let bg = self.bind(entry);
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(self.pipeline(entry));
        pass.set_bind_group(0, &bg, &[]);
        let (x, y) = groups(n);
        pass.dispatch_workgroups(x, y, 1);
    }

    /// Records an exclusive scan of the first `n` `u32`s of `data` (which has `n + 1`), the
    /// total written at `data[n]`.
    fn scan(&self, enc: &mut wgpu::CommandEncoder, data: &wgpu::Buffer, n: u32) {
        let device = &self.device;
        let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scan"),
            contents: bytemuck::bytes_of(&GpuScanParams {
                n,
                ..Default::default()
            }),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let sums = buffer(device, "scan sums", 4 * n.div_ceil(256).max(1) as u64);
        let list = [
            (binding::SCAN, &params),
            (binding::SCAN_DATA, data),
            (binding::SCAN_SUMS, &sums),
        ];
        let (x, y) = groups(n);
        for (entry, gx, gy) in [
            ("scan_local", x, y),
            ("scan_blocks", 1, 1),
            ("scan_add", x, y),
        ] {
            let bg = bind_group(device, entry, self.pipeline(entry), &list);
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(self.pipeline(entry));
            pass.set_bind_group(0, &bg, &[]);
            pass.dispatch_workgroups(gx, gy, 1);
        }
    }

    /// Submits `enc` with copies of `(buffer, byte offset, bytes)` ranges appended one after
    /// another, and returns their bytes.
    fn submit_read(
        &self,
        mut enc: wgpu::CommandEncoder,
        ranges: &[(&wgpu::Buffer, u64, u64)],
    ) -> Result<Vec<u8>, GpuError> {
        let total: u64 = ranges.iter().map(|r| r.2).sum();
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("broad readback"),
            size: total.max(16),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut to = 0;
        for (b, at, bytes) in ranges {
            if *bytes > 0 {
                enc.copy_buffer_to_buffer(b, *at, &staging, to, *bytes);
            }
            to += bytes;
        }
        self.queue.submit([enc.finish()]);
        let mut raw = read_mapped(&self.device, &staging)?;
        raw.truncate(total as usize);
        Ok(raw)
    }

    /// [`Self::submit_read`] of single `u32` words.
    fn submit_read_words(
        &self,
        enc: wgpu::CommandEncoder,
        words: &[(&wgpu::Buffer, u64)],
    ) -> Result<Vec<u32>, GpuError> {
        let ranges: Vec<_> = words.iter().map(|&(b, at)| (b, at, 4)).collect();
        let raw = self.submit_read(enc, &ranges)?;
        Ok(bytemuck::pod_collect_to_vec::<u8, u32>(&raw))
    }

    /// The largest drift of a node from where the pairs were found and its largest motion
    /// since the last look (model units); this look becomes the last.
    pub(crate) fn looks(&self) -> Result<(f64, f64), GpuError> {
        let mut enc = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(self.pipeline("looks_at"));
            pass.set_bind_group(0, self.looks_bind.as_ref(), &[]);
            pass.dispatch_workgroups(1, 1, 1);
        }
        let w = self.submit_read_words(enc, &[(&self.looks, 0), (&self.looks, 4)])?;
        Ok((f32::from_bits(w[0]) as f64, f32::from_bits(w[1]) as f64))
    }

    /// Finds the pairs at the positions now and makes each node's slot list; the anchor
    /// becomes those positions. Returns the number of pairs, or `None` where a
    /// primitive spans too many cells or the grid would not fit the device's storage
    /// bindings (search on the CPU then); [`GpuError::TooLarge`] where the pairs would not.
    pub(crate) fn search(&mut self) -> Result<Option<u32>, GpuError> {
        let (device, queue) = (&self.device.clone(), &self.queue.clone());
        let p = self.params;
        let (n, prims, queries) = (p.n_nodes, p.n_faces + p.n_edges, p.n_nodes + p.n_edges);
        // Each primitive's cells, scanned: the entries.
        let mut enc = device.create_command_encoder(&Default::default());
        enc.clear_buffer(&self.status, 0, None);
        self.dispatch(&mut enc, "grid_count", prims);
        self.scan(&mut enc, &self.prim_cells, prims);
        let w = self.submit_read_words(
            enc,
            &[(&self.prim_cells, 4 * prims as u64), (&self.status, 0)],
        )?;
        if w[1] != 0 {
            return Ok(None);
        }
        let e = w[0];
        let table = (2 * e as u64).next_power_of_two().max(64);
        let cap = binding_cap(&device.limits());
        if 16 * e as u64 > cap || 4 * (table + 1) > cap {
            // The grid does not fit the device's bindings: the CPU searches.
            return Ok(None);
        }
        self.entries.hold(device, 16 * e as u64);
        self.sorted.hold(device, 16 * e as u64);
        self.buckets.hold(device, 4 * (table + 1));
        self.cursor.hold(device, 4 * table);
        self.params.table_mask = (table - 1) as u32;
        self.params.n_entries = e;
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&self.params));
        // The grid, then each query's pairs counted and scanned: the pairs.
        let mut enc = device.create_command_encoder(&Default::default());
        enc.clear_buffer(&self.buckets.buf, 0, None);
        self.dispatch(&mut enc, "grid_fill", prims);
        self.scan(&mut enc, &self.buckets.buf, table as u32);
        enc.copy_buffer_to_buffer(&self.buckets.buf, 0, &self.cursor.buf, 0, 4 * table);
        self.dispatch(&mut enc, "grid_scatter", e);
        self.dispatch(&mut enc, "pairs_count", queries);
        self.scan(&mut enc, &self.query_pairs, queries);
        let w = self.submit_read_words(enc, &[(&self.query_pairs, 4 * queries as u64)])?;
        let pairs = w[0];
        let pair_bytes = std::mem::size_of::<GpuContactPair>() as u64;
        crate::contact::lists_fit(device, pairs as u64, n as usize)?;
        self.out_pairs.hold(device, pair_bytes * pairs as u64);
        self.partner.hold(device, 4 * pairs as u64);
        self.items.hold(device, 16 * pairs as u64);
        self.params.n_pairs = pairs;
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&self.params));
        // The pairs written, then each node's slots.
        let mut enc = device.create_command_encoder(&Default::default());
        self.dispatch(&mut enc, "pairs_write", queries);
        enc.clear_buffer(&self.node_slots, 0, None);
        self.dispatch(&mut enc, "slots_count", pairs);
        self.scan(&mut enc, &self.node_slots, n);
        enc.copy_buffer_to_buffer(&self.node_slots, 0, &self.slot_cursor, 0, 4 * n as u64);
        self.dispatch(&mut enc, "slots_fill", pairs);
        self.dispatch(&mut enc, "slots_sort", n);
        enc.copy_buffer_to_buffer(&self.pos, 0, &self.anchor, 0, 16 * n as u64);
        queue.submit([enc.finish()]);
        self.searches += 1;
        Ok(Some(pairs))
    }

    /// The pairs of the last search, read back (GPU node indices).
    pub(crate) fn read_pairs(&self) -> Result<Vec<GpuContactPair>, GpuError> {
        let bytes = self.params.n_pairs as u64 * std::mem::size_of::<GpuContactPair>() as u64;
        let enc = self.device.create_command_encoder(&Default::default());
        let raw = self.submit_read(enc, &[(&self.out_pairs.buf, 0, bytes)])?;
        Ok(bytemuck::pod_collect_to_vec(&raw))
    }
}
