//! Shader checks that need no adapter: naga validates `solver.wgsl`, and every GPU-side Rust
//! struct has the size and field offsets of its WGSL twin.

use gpu_solver::layout::*;
use std::mem::{offset_of, size_of};

const SOURCE: &str = include_str!("../src/solver.wgsl");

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
    assert_eq!(entries, ["elements", "nodes", "reduce", "publish"]);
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
}
