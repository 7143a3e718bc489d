//! Cross-crate integration tests live in `tests/`: they read real patterns from
//! `../shared/patterns`, mesh and fold them, and compare with reference results (Origami
//! Simulator's exported states and goldens, exact rigid foldings). This library holds the
//! helpers they share.

use bar_hinge::Solver;
use bar_hinge::{CpuSolver, Model, ModelOptions, Params};
use crease_mesh::{build_mesh, Mesh, MeshOptions};
use fold_io::{read_file, CreasePattern, ReadOptions};
use std::path::{Path, PathBuf};

/// The mean of the points: the centroid of a sheet of unit masses.
pub fn centroid(x: &[[f64; 3]]) -> [f64; 3] {
    let n = x.len().max(1) as f64;
    std::array::from_fn(|c| x.iter().map(|p| p[c]).sum::<f64>() / n)
}

/// How far the centroid of `x` is from `c0`.
pub fn centroid_shift(x: &[[f64; 3]], c0: [f64; 3]) -> f64 {
    let c = centroid(x);
    (0..3).map(|k| (c[k] - c0[k]).powi(2)).sum::<f64>().sqrt()
}

/// An explicit contact run at the default thickness from `start`, checked after each of
/// `looks` calls of `step` (which steps the solver and returns its positions, model units):
/// no crossing pair in any state (f32 states: the crossing tolerance is 1e-6,
/// `INTERSECTION_TOLERANCE`'s), every pair at least h/2 apart and some within h, and the
/// centroid within 1e-4 radii of where it started (no node is held, so the sheet's momentum
/// stays zero; f32 rounding measured under 1e-7: before the limits gave back the momentum
/// they take, the square base drifted 0.42 radii per 1,000 steps). Returns the smallest
/// distance.
pub fn check_contact_run(
    name: &str,
    model: &Model,
    start: &[[f64; 3]],
    looks: usize,
    mut step: impl FnMut() -> Vec<[f64; 3]>,
) -> f64 {
    use bar_hinge::contact::intersect::intersecting_pairs;
    use bar_hinge::contact::{Contact, ContactOptions};
    let h = ContactOptions::DEFAULT_THICKNESS;
    let check = Contact::new(model, Contact::barrier_of(&ContactOptions::DEFAULT, 0.7));
    let c0 = centroid(start);
    let (mut min, mut shift) = (f64::INFINITY, 0.0f64);
    for k in 0..looks {
        let y = step();
        let crossing = intersecting_pairs(&y, &model.faces, 1e-6).len();
        assert_eq!(crossing, 0, "{name} at look {}", k + 1);
        let pairs = check.pairs(&y, None, h);
        min = min.min(check.min_distance(&y, &pairs));
        shift = shift.max(centroid_shift(&y, c0));
    }
    assert!(min >= 0.5 * h && min < h, "{name}: {min}");
    assert!(shift <= 1e-4, "{name}: the centroid moved {shift} radii");
    min
}

/// A contact fold that still looks folded: its fold-angle error `rms` at most 10° above the
/// contact-free run's `free_rms`, and under a tenth of the flat sheet's.
pub fn check_still_folded(name: &str, model: &Model, rms: f64, free_rms: f64) {
    let flat =
        bar_hinge::metrics::fold_angle_rms_error_deg(model, &vec![0.0; model.creases.len()], 100.0);
    assert!(rms <= free_rms + 10.0, "{name}: {rms}° against {free_rms}°");
    assert!(rms < 0.1 * flat, "{name}: {rms}° against {flat}° flat");
}

/// `../shared/patterns`, beside the repository. Panics (the test fails) when it is missing:
/// CI must have it.
pub fn patterns() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/patterns");
    assert!(p.is_dir(), "the shared patterns must be at {}", p.display());
    p
}

/// Mesh options by file type: SVG merges within 3 user units, FOLD within 1e-9 of its size.
pub fn mesh_options(path: &Path) -> MeshOptions {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"))
    {
        MeshOptions::for_svg()
    } else {
        MeshOptions::for_fold()
    }
}

/// Reads and meshes a file.
pub fn load(path: &Path) -> (CreasePattern, Mesh) {
    let cp = read_file(path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let mesh = build_mesh(&cp, &mesh_options(path), &path.display().to_string())
        .unwrap_or_else(|e| panic!("{e}"));
    (cp, mesh)
}

/// A CPU solver for a mesh at `params` (the pattern's fixed vertices and crease stiffnesses
/// come with the mesh).
pub fn solver(mesh: &Mesh, params: Params) -> CpuSolver {
    CpuSolver::new(Model::new(mesh, &ModelOptions::default()).unwrap(), params).unwrap()
}

/// Every `.svg` and `.fold` file under `dir`, sorted.
pub fn all_patterns(dir: &Path) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if matches!(p.extension().and_then(|e| e.to_str()), Some("svg" | "fold")) {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, &mut out);
    out.sort();
    out
}

/// The mesh fuzz target's decoding of bytes into a line arrangement (shared with
/// `fuzz/fuzz_targets/mesh.rs` so its crashes replay here): vertices on a 16×16 integer grid
/// (coincidences, collinear overlaps and crossings are common), then edges of every
/// assignment, at most 65. `None` for fewer than 4 bytes.
pub fn arrangement_from_bytes(data: &[u8]) -> Option<CreasePattern> {
    use fold_io::{Assignment, Edge};
    if data.len() < 4 {
        return None;
    }
    let nv = (data[0] as usize % 24) + 3;
    let mut cp = CreasePattern {
        dimension: 2,
        ..Default::default()
    };
    let mut it = data[1..].iter().copied();
    for _ in 0..nv {
        let x = it.next().unwrap_or(0) % 16;
        let y = it.next().unwrap_or(0) % 16;
        cp.vertices.push([x as f64, y as f64, 0.0]);
    }
    while let (Some(a), Some(b), Some(k)) = (it.next(), it.next(), it.next()) {
        let asg = Assignment::ALL[k as usize % 7];
        cp.edges.push(Edge {
            vertices: [a as usize % nv, b as usize % nv],
            assignment: asg,
            fold_angle: asg.default_fold_angle(),
        });
        if cp.edges.len() > 64 {
            break;
        }
    }
    Some(cp)
}

/// What the mesh fuzz target asserts of a pattern: the mesh is valid (every triangle
/// counter-clockwise with positive area, every edge on its left triangle) or an error, and
/// the model folds 50 steps without NaN or reports divergence.
pub fn check_mesh_and_fold(cp: &CreasePattern, opts: &MeshOptions) {
    let Ok(mesh) = build_mesh(cp, opts, "fuzz") else {
        return;
    };
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.flat[i]);
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        assert!(area > 0.0, "triangle {t:?} has area {area}");
    }
    for e in &mesh.edges {
        let t = mesh.triangles[e.left];
        assert!(t.contains(&e.vertices[0]) && t.contains(&e.vertices[1]));
    }
    let Ok(model) = Model::new(&mesh, &ModelOptions::default()) else {
        return;
    };
    let mut s = CpuSolver::new(model, Params::DEFAULT).unwrap();
    match s.step(50) {
        Ok(()) => assert!(s.state().pos.iter().all(|p| p.is_finite())),
        Err(e) => assert!(e.to_string().contains("diverged"), "{e}"),
    }
}
