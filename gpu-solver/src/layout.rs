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
    pub crease_base: u32,
    pub bar_base: u32,
    pub n_elements: u32,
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

/// A crease (`Crease`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuCrease {
    pub nodes: [u32; 4],
    pub face1: u32,
    pub face2: u32,
    pub rest: f32,
    /// Negative: use the global stiffness of its kind.
    pub stiffness: f32,
    pub goal: f32,
    /// 0 fold, 1 facet.
    pub kind: u32,
    pub _pad0: u32,
    pub _pad1: u32,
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

/// Bit 31 of a node item: subtract the force (a bar's second node).
pub const NEGATE: u32 = Model::NEGATE;

/// Everything the kernels read, packed.
pub struct Packed {
    pub bars: Vec<GpuBar>,
    pub creases: Vec<GpuCrease>,
    pub faces: Vec<GpuFace>,
    pub node_range: Vec<GpuNodeRange>,
    pub node_items: Vec<u32>,
    pub crease_base: u32,
    pub bar_base: u32,
    pub n_elements: u32,
}

/// Packs the model: element forces live at `[3F faces | 4C creases | B bars]`
/// ([`Model::element_layout`]), and each node gathers the CPU solver's own list
/// ([`Model::gather`]).
pub fn pack(model: &Model, fixed: &[bool]) -> Packed {
    let (crease_base, bar_base, _) = model.element_layout();
    let (crease_base, bar_base) = (crease_base as u32, bar_base as u32);
    let bars = model
        .bars
        .iter()
        .zip(&model.bar_rest)
        .map(|(b, &rest)| GpuBar {
            a: b[0],
            b: b[1],
            rest,
            _pad: 0,
        })
        .collect();
    let creases = (0..model.creases.len())
        .map(|i| GpuCrease {
            nodes: model.creases[i],
            face1: model.crease_faces[i][0],
            face2: model.crease_faces[i][1],
            rest: model.crease_rest[i],
            stiffness: model.crease_stiffness[i].unwrap_or(-1.0),
            goal: model.crease_target[i],
            kind: match model.crease_kind[i] {
                CreaseKind::Fold => 0,
                CreaseKind::Facet => 1,
            },
            _pad0: 0,
            _pad1: 0,
        })
        .collect();
    let faces = model
        .faces
        .iter()
        .zip(&model.face_rest_angles)
        .map(|(f, r)| GpuFace {
            nodes: [f[0], f[1], f[2], 0],
            rest: [r[0], r[1], r[2], 0.0],
        })
        .collect();
    // The CPU solver's own gather lists: the same element-force layout on both.
    let node_range = (0..model.nodes())
        .map(|i| GpuNodeRange {
            begin: model.gather.offsets[i],
            end: model.gather.offsets[i + 1],
            fixed: fixed[i] as u32,
            _pad: 0,
        })
        .collect();
    let node_items = model.gather.items.clone();
    Packed {
        bars,
        creases,
        faces,
        node_range,
        node_items,
        crease_base,
        bar_base,
        n_elements: bar_base + model.bars.len() as u32,
    }
}

/// The uniform block for `params`.
pub fn gpu_params(model: &Model, packed: &Packed, params: &Params) -> GpuParams {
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
        crease_base: packed.crease_base,
        bar_base: packed.bar_base,
        n_elements: packed.n_elements,
    }
}
