//! Matrix-free conjugate gradients in `f64` on the GPU for the implicit solver's Newton
//! steps: [`GpuCg`], the twin of [`bar_hinge::ElementSystem::solve_cg`].
//!
//! The Newton loop (element Hessians, line search) stays in bar-hinge on the CPU; each
//! linear solve uploads the element blocks ([`bar_hinge::ElementSystem`]: no global matrix)
//! and the right-hand side, then runs the iterations in `cg.wgsl`: every node gathers its own
//! rows over the model's incidence lists, the block-Jacobi preconditioner is inverted per
//! node on the GPU, dot products are reduced in two deterministic levels, α and β are
//! computed on the GPU. Many iterations are recorded per submission (8 at first, doubling
//! to 512) and only 16 scalars come back after each; the solution comes back once.
//!
//! Needs [`wgpu::Features::SHADER_F64`] (Vulkan adapters have it, lavapipe included; WebGPU
//! and GL do not): [`GpuCg::new`] refuses a device without it, saying so.

use crate::error::GpuError;
use crate::readback::read_mapped;
use bar_hinge::{CgReport, CgSettings, ElementSystem};
use bytemuck::{Pod, Zeroable};

/// The uniform block (`Dims` in `cg.wgsl`): sizes and where each list starts in the one
/// `u32` topology buffer.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct CgDims {
    pub nodes: u32,
    pub groups: u32,
    pub nb_off: u32,
    pub nb_items: u32,
    pub nf_off: u32,
    pub nf_items: u32,
    pub nc_off: u32,
    pub nc_items: u32,
    pub bars: u32,
    pub faces: u32,
    pub creases: u32,
    pub free: u32,
}

/// Threads per workgroup of every kernel (`WG` in the shader).
pub const CG_WORKGROUP: u32 = 256;
/// Scalars before the partial sums in the scalar buffer (`S_PARTIALS`).
pub const CG_SCALARS: usize = 16;
const S_MU: usize = 7;
const S_DONE: usize = 8;
const S_ITERATIONS: usize = 9;
const S_TOL2: usize = 10;
const S_RR: usize = 4;
const S_BB: usize = 5;

/// The scalar slots the host reads or writes, by their names in `cg.wgsl` (a test checks
/// them against the shader).
pub const CG_SHADER_CONSTANTS: [(&str, u32); 8] = [
    ("WG", CG_WORKGROUP),
    ("S_PARTIALS", CG_SCALARS as u32),
    ("S_MU", S_MU as u32),
    ("S_DONE", S_DONE as u32),
    ("S_ITERATIONS", S_ITERATIONS as u32),
    ("S_TOL2", S_TOL2 as u32),
    ("S_RR", S_RR as u32),
    ("S_BB", S_BB as u32),
];

/// The most iterations recorded in one submission.
const MAX_BATCH: u64 = 512;

/// One model's buffers on the device.
struct Resident {
    /// The fixed set and the topology (contact pairs come and go among the creases).
    key: (Vec<u32>, usize, usize, Vec<[u32; 4]>),
    nodes: usize,
    groups: u32,
    bar_blocks: wgpu::Buffer,
    face_blocks: wgpu::Buffer,
    crease_blocks: wgpu::Buffer,
    vecs: wgpu::Buffer,
    scal: wgpu::Buffer,
    staging: wgpu::Buffer,
    groups_of: Vec<wgpu::BindGroup>,
}

/// Conjugate gradients on the GPU (see the module doc).
pub struct GpuCg {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipelines: Vec<wgpu::ComputePipeline>,
    resident: Option<Resident>,
    /// Submissions made by the last solve.
    pub submissions: u64,
}

/// The kernels, in `pipelines` order.
pub const CG_ENTRIES: [&str; 8] = [
    "precond",
    "start",
    "reduce_start",
    "matvec",
    "reduce_alpha",
    "update",
    "reduce_beta",
    "direction",
];
const PRECOND: usize = 0;
const START: usize = 1;
const REDUCE_START: usize = 2;
const MATVEC: usize = 3;
const REDUCE_ALPHA: usize = 4;
const UPDATE: usize = 5;
const REDUCE_BETA: usize = 6;
const DIRECTION: usize = 7;

impl GpuCg {
    /// Compiles the kernels; refuses a device without 64-bit floats in shaders.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Result<GpuCg, GpuError> {
        if !device.features().contains(wgpu::Features::SHADER_F64) {
            return Err(GpuError::Unsupported(
                "this device has no 64-bit floats in shaders (SHADER_F64), which the implicit solver's GPU conjugate gradients need: use a Vulkan adapter, or the CPU (--solver cpu)".into(),
            ));
        }
        let module = device.create_shader_module(wgpu::include_wgsl!("cg.wgsl"));
        let pipelines = CG_ENTRIES
            .iter()
            .map(|entry| crate::buffers::pipeline(device, &module, entry))
            .collect();
        Ok(GpuCg {
            device: device.clone(),
            queue: queue.clone(),
            pipelines,
            resident: None,
            submissions: 0,
        })
    }

    fn buffer(
        &self,
        label: &str,
        bytes: u64,
        usage: wgpu::BufferUsages,
    ) -> Result<wgpu::Buffer, GpuError> {
        let limits = self.device.limits();
        let bytes = bytes.max(16);
        if bytes > limits.max_storage_buffer_binding_size || bytes > limits.max_buffer_size {
            return Err(GpuError::TooLarge(format!(
                "the conjugate gradients' {label} buffer needs {bytes} bytes, over this device's storage binding limit of {} bytes (use the CPU: --solver cpu)",
                limits.max_storage_buffer_binding_size
            )));
        }
        Ok(self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.next_multiple_of(8),
            usage,
            mapped_at_creation: false,
        }))
    }

    /// Uploads `sys`'s topology (once per model and fixed set) and makes the buffers.
    fn make_resident(&mut self, sys: &ElementSystem) -> Result<(), GpuError> {
        let key = (
            sys.free.clone(),
            sys.bars.len(),
            sys.faces.len(),
            sys.creases.clone(),
        );
        if self.resident.as_ref().is_some_and(|r| r.key == key) {
            return Ok(());
        }
        self.resident = None;
        let nodes = sys.nodes();
        let groups = nodes.div_ceil(CG_WORKGROUP as usize).max(1) as u32;
        if groups > self.device.limits().max_compute_workgroups_per_dimension {
            return Err(GpuError::TooLarge(format!(
                "{nodes} nodes need {groups} workgroups, over this device's limit of {}",
                self.device.limits().max_compute_workgroups_per_dimension
            )));
        }
        // The topology, one u32 array.
        let mut topo: Vec<u32> = Vec::new();
        let section = |topo: &mut Vec<u32>, items: &[u32]| {
            let at = topo.len() as u32;
            topo.extend_from_slice(items);
            at
        };
        let dims = CgDims {
            nodes: nodes as u32,
            groups,
            nb_off: section(&mut topo, &sys.node_bars.offsets),
            nb_items: section(&mut topo, &sys.node_bars.items),
            nf_off: section(&mut topo, &sys.node_faces.offsets),
            nf_items: section(&mut topo, &sys.node_faces.items),
            nc_off: section(&mut topo, &sys.node_creases.offsets),
            nc_items: section(&mut topo, &sys.node_creases.items),
            bars: section(&mut topo, bytemuck::cast_slice(&sys.bars)),
            faces: section(&mut topo, bytemuck::cast_slice(&sys.faces)),
            creases: section(&mut topo, bytemuck::cast_slice(&sys.creases)),
            free: section(&mut topo, &sys.free),
        };
        use wgpu::BufferUsages as U;
        let store = U::STORAGE | U::COPY_DST;
        let f64s = |n: usize| (n * 8) as u64;
        let dims_buf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cg dims"),
            size: std::mem::size_of::<CgDims>() as u64,
            usage: U::UNIFORM | U::COPY_DST,
            mapped_at_creation: false,
        });
        self.queue
            .write_buffer(&dims_buf, 0, bytemuck::bytes_of(&dims));
        let topo_buf = self.buffer("topology", (topo.len() * 4) as u64, store)?;
        self.queue
            .write_buffer(&topo_buf, 0, bytemuck::cast_slice(&topo));
        let bar_blocks = self.buffer("bar block", f64s(sys.bar_blocks.len()), store)?;
        let face_blocks = self.buffer("face block", f64s(sys.face_blocks.len()), store)?;
        let crease_blocks = self.buffer("crease block", f64s(sys.crease_blocks.len()), store)?;
        let vecs = self.buffer("vector", f64s(24 * nodes), store | U::COPY_SRC)?;
        let scal = self.buffer(
            "scalar",
            f64s(CG_SCALARS + 2 * groups as usize),
            store | U::COPY_SRC,
        )?;
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cg scalars readback"),
            size: f64s(CG_SCALARS),
            usage: U::MAP_READ | U::COPY_DST,
            mapped_at_creation: false,
        });
        let all: [(u32, &wgpu::Buffer); 7] = [
            (0, &dims_buf),
            (1, &topo_buf),
            (2, &bar_blocks),
            (3, &face_blocks),
            (4, &crease_blocks),
            (5, &vecs),
            (6, &scal),
        ];
        // Each kernel's own layout holds only the bindings it uses.
        let groups_of = self
            .pipelines
            .iter()
            .zip(CG_ENTRIES)
            .map(|(p, entry)| {
                let used = cg_bindings(entry);
                let entries: Vec<wgpu::BindGroupEntry> = all
                    .iter()
                    .filter(|(b, _)| used.contains(b))
                    .map(|(b, buf)| wgpu::BindGroupEntry {
                        binding: *b,
                        resource: buf.as_entire_binding(),
                    })
                    .collect();
                self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some(entry),
                    layout: &p.get_bind_group_layout(0),
                    entries: &entries,
                })
            })
            .collect();
        self.resident = Some(Resident {
            key,
            nodes,
            groups,
            bar_blocks,
            face_blocks,
            crease_blocks,
            vecs,
            scal,
            staging,
            groups_of,
        });
        Ok(())
    }

    /// Solves `(A + mu I) x = b` for the system `sys` as [`ElementSystem::solve_cg`] does
    /// (`b`: `3 × nodes`, zero at fixed nodes, overwritten by x).
    pub fn solve(
        &mut self,
        sys: &ElementSystem,
        b: &mut [f64],
        s: &CgSettings,
    ) -> Result<CgReport, GpuError> {
        if b.len() != 3 * sys.nodes() {
            return Err(GpuError::Solver(bar_hinge::SolverError::BadState(format!(
                "a right-hand side of {} entries for {} nodes",
                b.len(),
                sys.nodes()
            ))));
        }
        self.make_resident(sys)?;
        self.submissions = 0;
        let r = self.resident.as_ref().expect("made resident above");
        let q = &self.queue;
        for (buf, data) in [
            (&r.bar_blocks, &sys.bar_blocks),
            (&r.face_blocks, &sys.face_blocks),
            (&r.crease_blocks, &sys.crease_blocks),
        ] {
            if !data.is_empty() {
                q.write_buffer(buf, 0, bytemuck::cast_slice(data));
            }
        }
        q.write_buffer(&r.vecs, (3 * r.nodes * 8) as u64, bytemuck::cast_slice(b));
        let mut scalars = [0.0f64; CG_SCALARS];
        scalars[S_MU] = s.mu + sys.shift;
        scalars[S_TOL2] = s.tolerance * s.tolerance;
        q.write_buffer(&r.scal, 0, bytemuck::cast_slice(&scalars));

        let mut done_iterations = 0u64;
        let mut batch = 8u64;
        let mut first = true;
        let back = loop {
            let count = batch.min(s.max_iterations - done_iterations);
            let mut enc = self.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                let mut run = |k: usize, groups: u32| {
                    pass.set_pipeline(&self.pipelines[k]);
                    pass.set_bind_group(0, &r.groups_of[k], &[]);
                    pass.dispatch_workgroups(groups, 1, 1);
                };
                if first {
                    run(PRECOND, r.groups);
                    run(START, r.groups);
                    run(REDUCE_START, 1);
                }
                for _ in 0..count {
                    run(MATVEC, r.groups);
                    run(REDUCE_ALPHA, 1);
                    run(UPDATE, r.groups);
                    run(REDUCE_BETA, 1);
                    run(DIRECTION, r.groups);
                }
            }
            first = false;
            done_iterations += count;
            enc.copy_buffer_to_buffer(&r.scal, 0, &r.staging, 0, (CG_SCALARS * 8) as u64);
            q.submit([enc.finish()]);
            self.submissions += 1;
            let back: Vec<f64> =
                bytemuck::cast_slice(&read_mapped(&self.device, &r.staging)?).to_vec();
            if back[S_DONE] != 0.0 || done_iterations >= s.max_iterations {
                break back;
            }
            batch = (2 * batch).min(MAX_BATCH);
        };
        // x comes back once.
        let x_bytes = (3 * r.nodes * 8) as u64;
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cg solution readback"),
            size: x_bytes.max(8),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        if x_bytes > 0 {
            enc.copy_buffer_to_buffer(&r.vecs, 0, &staging, 0, x_bytes);
        }
        q.submit([enc.finish()]);
        let x = read_mapped(&self.device, &staging)?;
        b.copy_from_slice(&bytemuck::cast_slice::<u8, f64>(&x)[..b.len()]);
        let (rr, bb) = (back[S_RR], back[S_BB]);
        Ok(CgReport {
            iterations: back[S_ITERATIONS] as u64,
            relative_residual: if bb == 0.0 { 0.0 } else { (rr / bb).sqrt() },
            converged: back[S_DONE] == 1.0,
        })
    }

    /// A [`bar_hinge::CgBackend`] for [`bar_hinge::ImplicitSolver::with_cg_backend`]: every
    /// Newton step's conjugate gradients on this device.
    pub fn into_backend(mut self) -> bar_hinge::CgBackend {
        Box::new(move |sys, b, s| self.solve(sys, b, s).map_err(|e| e.to_string()))
    }
}

/// The bindings kernel `entry` uses (its automatic layout holds only these; a test checks
/// them against naga's analysis of `cg.wgsl`).
pub fn cg_bindings(entry: &str) -> &'static [u32] {
    match entry {
        "precond" | "matvec" => &[0, 1, 2, 3, 4, 5, 6],
        "start" | "update" | "direction" => &[0, 5, 6],
        _ => &[0, 6],
    }
}
