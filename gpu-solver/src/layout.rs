//! GPU-side structs, `#[repr(C)]` and `Pod` with explicit padding; each has a twin in
//! `solver.wgsl`, and a test checks their sizes and field offsets against the shader with naga.

use bar_hinge::{CreaseKind, Model, Params};
use bytemuck::{Pod, Zeroable};

/// The uniform block (`Params` in the shader).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuParams {
    pub dt: f32,
    pub axial_stiffness: f32,
    pub face_stiffness: f32,
    pub fold_stiffness: f32,
    pub facet_stiffness: f32,
    pub damping: f32,
    pub fold_factor: f32,
    pub crease_guard: f32,
    pub face_guard: f32,
    pub n_nodes: u32,
    pub n_faces: u32,
    pub n_creases: u32,
    pub n_bars: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

/// A bar (`Bar`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuBar {
    pub a: u32,
    pub b: u32,
    pub rest: f32,
    pub _pad: u32,
}

/// A crease (`Crease`): scalar members only, 40 bytes (no `vec4` that would align it to 48),
/// so that three million of them (a million-node sheet) fit a 128 MiB binding.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuCrease {
    /// `p1, p2` (the wings), `p3 → p4` (the crease).
    pub p1: u32,
    pub p2: u32,
    pub p3: u32,
    pub p4: u32,
    pub face1: u32,
    pub face2: u32,
    pub rest: f32,
    /// Negative: use the global stiffness of its kind.
    pub stiffness: f32,
    pub goal: f32,
    /// 0 fold, 1 facet.
    pub kind: u32,
}

/// A triangle (`Face`): nodes (w unused) and rest angles (w unused).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuFace {
    pub nodes: [u32; 4],
    pub rest: [f32; 4],
}

/// A node's slice of `node_items` and its fixed flag (`NodeRange`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuNodeRange {
    pub begin: u32,
    pub end: u32,
    pub fixed: u32,
    pub _pad: u32,
}

/// The contact block (`ContactParams` in the shader), model units.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuContactParams {
    /// The sheet thickness `h`.
    pub thickness: f32,
    /// `h / 2`, the barrier's core.
    pub core: f32,
    /// `κ`, the barrier's energy scale.
    pub stiffness: f32,
    /// The most a node moves in one step.
    pub step_cap: f32,
    /// The farthest a node goes from where the pairs were found.
    pub drift_cap: f32,
    pub n_pairs: u32,
    /// Where the per-workgroup momentum sums start in `pair_force` (`4 × n_pairs`); the
    /// velocity given back follows them.
    pub lost_at: u32,
    /// How many workgroups `nodes_contact` runs (one momentum sum each).
    pub n_groups: u32,
}

/// A contact pair (`ContactPair`): GPU node indices, [`VERTEX_FACE`] or [`EDGE_EDGE`], the
/// edge–edge mollifier's threshold.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuContactPair {
    pub nodes: [u32; 4],
    pub kind: u32,
    pub eps: f32,
    pub _pad0: u32,
    pub _pad1: u32,
}

/// `ContactPair::kind` of a node against a triangle.
pub const VERTEX_FACE: u32 = 0;
/// `ContactPair::kind` of two segments.
pub const EDGE_EDGE: u32 = 1;

/// Bit 31 of a node item: subtract the force (a bar's second node).
pub const NEGATE: u32 = Model::NEGATE;
/// Bits 29–30 of a node item: which force array it reads.
pub const KIND_SHIFT: u32 = 29;
/// Node item kind: `elem_force[index]` (index `3 f + corner`).
pub const FACE_ITEM: u32 = 0;
/// Node item kind: crease `index / 4`, role `index % 4` (p1, p2, p3, p4), from the crease's
/// two entries of `crease_force`.
pub const CREASE_ITEM: u32 = 1;
/// Node item kind: `elem_force[3 F + index]` (F faces).
pub const BAR_ITEM: u32 = 2;
/// Bits 0–28 of a node item: the index.
pub const INDEX_MASK: u32 = (1 << KIND_SHIFT) - 1;

/// Threads per workgroup of every kernel (`WG` in the shader).
pub const WORKGROUP_SIZE: u32 = 256;

/// Bytes per element of the arrays whose size the device limits: [`crate::GpuSolver::check_fits`]
/// checks each against `max_storage_buffer_binding_size`.
pub mod bytes {
    use super::{GpuBar, GpuCrease, GpuFace, GpuNodeRange};
    use std::mem::size_of;
    /// A `vec4<f32>` (positions, velocities, forces).
    pub const VEC4: u64 = 16;
    /// `elem_force` per face: one `vec4` per corner.
    pub const FACE_FORCE: u64 = 3 * VEC4;
    /// `elem_force` per bar: one `vec4`.
    pub const BAR_FORCE: u64 = VEC4;
    /// `crease_force` per crease: two `vec4`s.
    pub const CREASE_FORCE: u64 = 2 * VEC4;
    /// `creases` per crease.
    pub const CREASE: u64 = size_of::<GpuCrease>() as u64;
    /// `faces` per face.
    pub const FACE: u64 = size_of::<GpuFace>() as u64;
    /// `bars` per bar.
    pub const BAR: u64 = size_of::<GpuBar>() as u64;
    /// `node_range` per node.
    pub const NODE_RANGE: u64 = size_of::<GpuNodeRange>() as u64;
    /// `node_items` per item.
    pub const NODE_ITEM: u64 = 4;
}

/// The solver's kernels: `solver.wgsl` with `distance.wgsl` (the contact pairs' closest
/// features, shared with the broad phase's `broad.wgsl`).
pub const SOLVER_WGSL: &str = concat!(include_str!("solver.wgsl"), include_str!("distance.wgsl"));

/// The broad phase's kernels: `broad.wgsl` with `distance.wgsl`.
pub const BROAD_WGSL: &str = concat!(include_str!("broad.wgsl"), include_str!("distance.wgsl"));

/// The `@binding` index of each buffer in group 0 of `solver.wgsl` (a naga test checks
/// every one against the shader).
pub mod binding {
    /// `params`, the uniform block.
    pub const PARAMS: u32 = 0;
    /// `pos`, positions in the GPU's order.
    pub const POS: u32 = 1;
    /// `vel`, velocities.
    pub const VEL: u32 = 2;
    /// `theta`, unwrapped fold angles.
    pub const THETA: u32 = 3;
    /// `bars`.
    pub const BARS: u32 = 4;
    /// `creases`.
    pub const CREASES: u32 = 5;
    /// `faces`.
    pub const FACES: u32 = 6;
    /// `elem_force`: face forces, then bar forces.
    pub const ELEM_FORCE: u32 = 7;
    /// `node_range`.
    pub const NODE_RANGE: u32 = 8;
    /// `node_items`.
    pub const NODE_ITEMS: u32 = 9;
    /// `partials`, the reduction's per-workgroup sums.
    pub const PARTIALS: u32 = 10;
    /// `strain_out`, per-node strain.
    pub const STRAIN: u32 = 11;
    /// `model_pos`, positions in model order (where the GPU renumbered).
    pub const MODEL_POS: u32 = 12;
    /// `node_at`, model node → GPU node.
    pub const NODE_AT: u32 = 13;
    /// `crease_force`.
    pub const CREASE_FORCE: u32 = 14;
    /// `contact`, the contact uniform block.
    pub const CONTACT: u32 = 16;
    /// `pairs`, the listed contact pairs.
    pub const PAIRS: u32 = 17;
    /// `pair_force`, four per pair (force on each node, gap in w).
    pub const PAIR_FORCE: u32 = 18;
    /// `contact_offsets`, `n + 1` offsets: node `i`'s slots are
    /// `contact_items[offsets[i]..offsets[i + 1]]`.
    pub const CONTACT_OFFSETS: u32 = 19;
    /// `contact_items`, `4 × pair + slot`.
    pub const CONTACT_ITEMS: u32 = 20;
    /// `anchor`, where each node was when the pairs were found.
    pub const ANCHOR: u32 = 21;
    /// Every binding by its name in the shader.
    pub const ALL: [(&str, u32); 21] = [
        ("params", PARAMS),
        ("pos", POS),
        ("vel", VEL),
        ("theta", THETA),
        ("bars", BARS),
        ("creases", CREASES),
        ("faces", FACES),
        ("elem_force", ELEM_FORCE),
        ("node_range", NODE_RANGE),
        ("node_items", NODE_ITEMS),
        ("partials", PARTIALS),
        ("strain_out", STRAIN),
        ("model_pos", MODEL_POS),
        ("node_at", NODE_AT),
        ("crease_force", CREASE_FORCE),
        ("contact", CONTACT),
        ("pairs", PAIRS),
        ("pair_force", PAIR_FORCE),
        ("contact_offsets", CONTACT_OFFSETS),
        ("contact_items", CONTACT_ITEMS),
        ("anchor", ANCHOR),
    ];
}

/// The constants the shader declares with the same name and value (a naga test checks them).
pub const SHADER_CONSTANTS: [(&str, u32); 8] = [
    ("WG", WORKGROUP_SIZE),
    ("KIND_SHIFT", KIND_SHIFT),
    ("INDEX_MASK", INDEX_MASK),
    ("NEGATE", NEGATE),
    ("FACE_ITEM", FACE_ITEM),
    ("CREASE_ITEM", CREASE_ITEM),
    ("BAR_ITEM", BAR_ITEM),
    ("VERTEX_FACE", VERTEX_FACE),
];

/// Everything the kernels read, packed, in the solver's own order. Element forces live in two
/// arrays of `vec4<f32>`: `elem_force` (3 per face, one per corner, then one per bar, on its
/// first node) and `crease_force` (2 per crease: `(k (θ* − θ) ∂θ/∂p1, t1)` and
/// `(… ∂θ/∂p2, t2)`, from which a node at p3 or p4 forms its own force, as
/// `bar_hinge::math::f32x::fold_angle_gradient` does), so that the elements kernel binds
/// WebGPU's default of 8 storage buffers. Node items are `kind << 29 | index` with [`NEGATE`] on top, items of one node in
/// [`Model::gather`]'s order. Nodes are renumbered as the CPU solver does
/// ([`bar_hinge::order::ModelOrder`]: the input's order where it is local, breadth-first
/// fronts where it is scattered), each kind of element sorted by its smallest node, so that a
/// warp's nodes and elements sit together in memory. Every buffer indexed by
/// node (`pos`, `vel`, `node_range`, `strain`) is in this node order, `theta` in this crease
/// order; the solver translates at its edges, so its callers only ever see model indices.
pub struct Packed {
    pub bars: Vec<GpuBar>,
    pub creases: Vec<GpuCrease>,
    pub faces: Vec<GpuFace>,
    pub node_range: Vec<GpuNodeRange>,
    pub node_items: Vec<u32>,
    /// GPU node k is model node `node_of[k]`.
    pub node_of: Vec<u32>,
    /// Model node i is GPU node `node_at[i]`.
    pub node_at: Vec<u32>,
    /// GPU face k is model face `face_of[k]`.
    pub face_of: Vec<u32>,
    /// GPU crease k is model crease `crease_of[k]`.
    pub crease_of: Vec<u32>,
    /// GPU bar k is model bar `bar_of[k]`.
    pub bar_of: Vec<u32>,
}

impl Packed {
    /// Whether the GPU's node order is the model's.
    pub fn keeps_node_order(&self) -> bool {
        self.node_of
            .iter()
            .enumerate()
            .all(|(k, &i)| k == i as usize)
    }

    /// The node item for model slot `s` of the element-force array
    /// ([`Model::element_layout`]: `crease_base`, `bar_base`), without [`NEGATE`].
    pub fn item(
        s: usize,
        (crease_base, bar_base): (usize, usize),
        face_at: &[u32],
        crease_at: &[u32],
        bar_at: &[u32],
    ) -> u32 {
        let (kind, index) = if s < crease_base {
            (FACE_ITEM, 3 * face_at[s / 3] + (s % 3) as u32)
        } else if s < bar_base {
            let s = s - crease_base;
            (CREASE_ITEM, 4 * crease_at[s / 4] + (s % 4) as u32)
        } else {
            (BAR_ITEM, bar_at[s - bar_base])
        };
        debug_assert!(index <= INDEX_MASK);
        kind << KIND_SHIFT | index
    }
}

/// Packs the model (see [`Packed`]); each node gathers the CPU solver's own list
/// ([`Model::gather`], same order, items pointing into the GPU's arrays).
pub fn pack(model: &Model, fixed: &[bool]) -> Packed {
    use bar_hinge::order::{inverse, ModelOrder};
    let (crease_base, bar_base, _) = model.element_layout();
    // The CPU solver's own order (its plan uses the same function).
    let ModelOrder {
        node_of,
        node_at,
        face_of,
        crease_of,
        bar_of,
        ..
    } = ModelOrder::of(model);
    let at = |i: u32| node_at[i as usize];
    let (face_at, crease_at, bar_at) = (inverse(&face_of), inverse(&crease_of), inverse(&bar_of));
    let bars = bar_of
        .iter()
        .map(|&b| {
            let b = b as usize;
            GpuBar {
                a: at(model.bars[b][0]),
                b: at(model.bars[b][1]),
                rest: model.bar_rest[b],
                _pad: 0,
            }
        })
        .collect();
    let creases = crease_of
        .iter()
        .map(|&c| {
            let i = c as usize;
            let [p1, p2, p3, p4] = model.creases[i].map(at);
            GpuCrease {
                p1,
                p2,
                p3,
                p4,
                face1: face_at[model.crease_faces[i][0] as usize],
                face2: face_at[model.crease_faces[i][1] as usize],
                rest: model.crease_rest[i],
                stiffness: model.crease_stiffness[i].unwrap_or(-1.0),
                goal: model.crease_target[i],
                kind: match model.crease_kind[i] {
                    CreaseKind::Fold => 0,
                    CreaseKind::Facet => 1,
                },
            }
        })
        .collect();
    let faces = face_of
        .iter()
        .map(|&f| {
            let (n, r) = (model.faces[f as usize], model.face_rest_angles[f as usize]);
            GpuFace {
                nodes: [at(n[0]), at(n[1]), at(n[2]), 0],
                rest: [r[0], r[1], r[2], 0.0],
            }
        })
        .collect();
    let mut packed = Packed {
        bars,
        creases,
        faces,
        node_range: Vec::with_capacity(model.nodes()),
        node_items: Vec::with_capacity(model.gather.items.len()),
        node_of,
        node_at,
        face_of,
        crease_of,
        bar_of,
    };
    // The CPU solver's own gather lists, in its order: the same sums on both.
    for k in 0..model.nodes() {
        let i = packed.node_of[k] as usize;
        let begin = packed.node_items.len() as u32;
        for &item in model.gather.of(i) {
            let s = (item & !NEGATE) as usize;
            let it = Packed::item(s, (crease_base, bar_base), &face_at, &crease_at, &bar_at);
            packed.node_items.push(it | (item & NEGATE));
        }
        packed.node_range.push(GpuNodeRange {
            begin,
            end: packed.node_items.len() as u32,
            fixed: fixed[i] as u32,
            _pad: 0,
        });
    }
    packed
}

/// The uniform block for `params`.
pub fn gpu_params(model: &Model, params: &Params) -> GpuParams {
    GpuParams {
        dt: model.dt(params),
        axial_stiffness: params.axial_stiffness,
        face_stiffness: params.face_stiffness,
        fold_stiffness: params.fold_stiffness,
        facet_stiffness: params.facet_stiffness,
        damping: params.damping,
        fold_factor: params.fold_percent / 100.0,
        crease_guard: bar_hinge::CREASE_GUARD,
        face_guard: bar_hinge::FACE_GUARD,
        n_nodes: model.nodes() as u32,
        n_faces: model.faces.len() as u32,
        n_creases: model.creases.len() as u32,
        n_bars: model.bars.len() as u32,
        _pad0: 0,
        _pad1: 0,
        _pad2: 0,
    }
}
