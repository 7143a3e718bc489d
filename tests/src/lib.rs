//! Cross-crate integration tests live in `tests/`: they read real patterns from
//! `../shared/patterns`, mesh and fold them, and compare with reference results (Origami
//! Simulator's exported states and goldens, exact rigid foldings). This library holds the
//! helpers they share.

use bar_hinge::{CpuSolver, Model, ModelOptions, Params};
use crease_mesh::{build_mesh, Mesh, MeshOptions};
use fold_io::{read_file, CreasePattern, ReadOptions};
use std::path::{Path, PathBuf};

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

/// A CPU solver for a mesh at `params`, with the pattern's custom fields applied.
pub fn solver(cp: &CreasePattern, mesh: &Mesh, params: Params) -> CpuSolver {
    let opts = ModelOptions::from_pattern(cp, mesh).unwrap();
    CpuSolver::new(Model::new(mesh, &opts).unwrap(), params).unwrap()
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
