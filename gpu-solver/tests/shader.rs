//! Shader checks that need no adapter: naga validates `solver.wgsl`, and every GPU-side Rust
//! struct has the size and field offsets of its WGSL twin.

use gpu_solver::layout::*;
use std::mem::{offset_of, size_of};

const SOURCE: &str = gpu_solver::layout::SOLVER_WGSL;

fn module() -> naga::Module {
    naga::front::wgsl::parse_str(SOURCE)
        .unwrap_or_else(|e| panic!("solver.wgsl: {}", e.emit_to_string(SOURCE)))
}

#[test]
fn solver_wgsl_validates() {
    let m = module();
    let mut v = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    );
    v.validate(&m)
        .unwrap_or_else(|e| panic!("solver.wgsl: {}", e.emit_to_string(SOURCE)));
    let entries: Vec<&str> = m.entry_points.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(
        entries,
        [
            "elements",
            "nodes",
            "reduce",
            "publish",
            "contact_pairs",
            "nodes_contact",
            "contact_give_back"
        ]
    );
}

/// (member name, offset) and span of a WGSL struct.
fn wgsl_struct(m: &naga::Module, name: &str) -> (Vec<(String, u32)>, u32) {
    for (_, ty) in m.types.iter() {
        if ty.name.as_deref() == Some(name) {
            if let naga::TypeInner::Struct { members, span } = &ty.inner {
                return (
                    members
                        .iter()
                        .map(|x| (x.name.clone().unwrap_or_default(), x.offset))
                        .collect(),
                    *span,
                );
            }
        }
    }
    panic!("no struct {name} in solver.wgsl");
}

macro_rules! check {
    ($m:expr, $wgsl:literal, $rust:ty, [$($field:ident),*]) => {{
        let (members, span) = wgsl_struct(&$m, $wgsl);
        assert_eq!(span as usize, size_of::<$rust>(), "{} size", $wgsl);
        let rust: Vec<(String, u32)> = vec![$((stringify!($field).to_string(), offset_of!($rust, $field) as u32)),*];
        assert_eq!(members, rust, "{} members and offsets", $wgsl);
    }};
}

#[test]
fn rust_structs_match_their_wgsl_twins() {
    let m = module();
    check!(
        m,
        "Params",
        GpuParams,
        [
            dt,
            axial_stiffness,
            face_stiffness,
            fold_stiffness,
            facet_stiffness,
            damping,
            fold_factor,
            crease_guard,
            face_guard,
            n_nodes,
            n_faces,
            n_creases,
            n_bars,
            _pad0,
            _pad1,
            _pad2
        ]
    );
    check!(m, "Bar", GpuBar, [a, b, rest, _pad]);
    check!(
        m,
        "Crease",
        GpuCrease,
        [p1, p2, p3, p4, face1, face2, rest, stiffness, goal, kind]
    );
    check!(m, "Face", GpuFace, [nodes, rest]);
    check!(m, "NodeRange", GpuNodeRange, [begin, end, fixed, _pad]);
    check!(
        m,
        "ContactParams",
        GpuContactParams,
        [thickness, core, stiffness, step_cap, drift_cap, n_pairs, lost_at, n_groups]
    );
    check!(
        m,
        "ContactPair",
        GpuContactPair,
        [nodes, kind, eps, _pad0, _pad1]
    );
}

/// The value of a `u32` constant of the shader.
fn wgsl_u32(m: &naga::Module, name: &str) -> u32 {
    let (_, c) = m
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no constant {name} in solver.wgsl"));
    match m.global_expressions[c.init] {
        naga::Expression::Literal(naga::Literal::U32(v)) => v,
        ref other => panic!("{name} is not a u32 literal: {other:?}"),
    }
}

#[test]
fn shared_constants_match_the_shader() {
    let m = module();
    for (name, value) in SHADER_CONSTANTS {
        assert_eq!(wgsl_u32(&m, name), value, "{name}");
    }
    // Every kernel runs WORKGROUP_SIZE threads a workgroup.
    for e in &m.entry_points {
        assert_eq!(
            e.workgroup_size,
            [WORKGROUP_SIZE, 1, 1],
            "{}'s workgroup size",
            e.name
        );
    }
    // The element byte counts the limit check uses are the shader structs' spans.
    for (wgsl, bytes) in [
        ("Crease", bytes::CREASE),
        ("Face", bytes::FACE),
        ("Bar", bytes::BAR),
        ("NodeRange", bytes::NODE_RANGE),
    ] {
        assert_eq!(wgsl_struct(&m, wgsl).1 as u64, bytes, "{wgsl}");
    }
}

#[test]
fn binding_indices_match_the_shader() {
    let m = module();
    let mut seen = Vec::new();
    for (_, g) in m.global_variables.iter() {
        let (Some(name), Some(b)) = (g.name.as_deref(), g.binding.as_ref()) else {
            continue;
        };
        let rust = binding::ALL
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("{name} has no constant in layout::binding"));
        assert_eq!((b.group, b.binding), (0, rust.1), "{name}");
        seen.push(name.to_string());
    }
    assert_eq!(
        seen.len(),
        binding::ALL.len(),
        "every binding is in the shader"
    );
}

const CG_SOURCE: &str = include_str!("../src/cg.wgsl");

/// `cg.wgsl`, validated with 64-bit floats allowed (and only what it needs beyond WebGPU's
/// base: `f64`).
fn cg_module() -> (naga::Module, naga::valid::ModuleInfo) {
    let m = naga::front::wgsl::parse_str(CG_SOURCE)
        .unwrap_or_else(|e| panic!("cg.wgsl: {}", e.emit_to_string(CG_SOURCE)));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::FLOAT64,
    )
    .validate(&m)
    .unwrap_or_else(|e| panic!("cg.wgsl: {}", e.emit_to_string(CG_SOURCE)));
    (m, info)
}

/// The bindings entry point `k` uses, ascending, as naga's analysis finds them.
fn used_bindings(m: &naga::Module, info: &naga::valid::ModuleInfo, k: usize) -> Vec<u32> {
    let ep = info.get_entry_point(k);
    let mut used: Vec<u32> = m
        .global_variables
        .iter()
        .filter(|(h, g)| g.binding.is_some() && !ep[*h].is_empty())
        .map(|(_, g)| g.binding.as_ref().unwrap().binding)
        .collect();
    used.sort_unstable();
    used
}

#[test]
fn cg_wgsl_validates_and_matches_its_host() {
    use gpu_solver::cg::*;
    let (m, info) = cg_module();
    let entries: Vec<&str> = m.entry_points.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(entries, CG_ENTRIES);
    for e in &m.entry_points {
        assert_eq!(e.workgroup_size, [CG_WORKGROUP, 1, 1], "{}", e.name);
    }
    for (name, value) in CG_SHADER_CONSTANTS {
        assert_eq!(wgsl_u32(&m, name), value, "{name}");
    }
    check!(
        m,
        "Dims",
        CgDims,
        [
            nodes, groups, nb_off, nb_items, nf_off, nf_items, nc_off, nc_items, bars, faces,
            creases, free
        ]
    );
    // Each kernel's bind group holds exactly the bindings naga finds it using.
    for (k, e) in m.entry_points.iter().enumerate() {
        assert_eq!(
            used_bindings(&m, &info, k),
            cg_bindings(&e.name),
            "{}",
            e.name
        );
    }
}

/// `broad.wgsl` (with `distance.wgsl`): validated; its entry points, bindings, the bindings
/// each kernel uses, and its structs against the Rust side.
#[test]
fn broad_wgsl_validates_and_matches_its_host() {
    use gpu_solver::broad::*;
    let src = gpu_solver::layout::BROAD_WGSL;
    let m = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("broad.wgsl: {}", e.emit_to_string(src)));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&m)
    .unwrap_or_else(|e| panic!("broad.wgsl: {}", e.emit_to_string(src)));
    let entries: Vec<&str> = m.entry_points.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(entries, ENTRIES);
    for e in &m.entry_points {
        assert_eq!(e.workgroup_size, [WORKGROUP_SIZE, 1, 1], "{}", e.name);
    }
    let mut seen = 0;
    for (_, g) in m.global_variables.iter() {
        let (Some(name), Some(b)) = (g.name.as_deref(), g.binding.as_ref()) else {
            continue;
        };
        let rust = binding::ALL
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("{name} has no constant in broad::binding"));
        assert_eq!((b.group, b.binding), (0, rust.1), "{name}");
        seen += 1;
    }
    assert_eq!(seen, binding::ALL.len());
    for (k, e) in m.entry_points.iter().enumerate() {
        assert_eq!(used_bindings(&m, &info, k), uses(&e.name), "{}", e.name);
    }
    check!(
        m,
        "BroadParams",
        GpuBroadParams,
        [
            n_nodes, n_faces, n_edges, table_mask, inv_cell, reach, thickness, n_entries, n_pairs,
            max_cells, _pad1, _pad2
        ]
    );
    check!(m, "ScanParams", GpuScanParams, [n, _pad0, _pad1, _pad2]);
    check!(
        m,
        "BroadPair",
        GpuContactPair,
        [nodes, kind, eps, _pad0, _pad1]
    );
}
