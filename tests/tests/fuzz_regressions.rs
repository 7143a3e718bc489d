//! Every input the fuzzers (`fuzz/`) found a crash with, kept as a regression test: each must
//! now read to a pattern or a clear error, and mesh and fold or fail cleanly, as the fuzz
//! targets require.

use std::path::Path;

fn inputs(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz-regressions")
        .join(target);
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let p = e.unwrap().path();
            (p.display().to_string(), std::fs::read(&p).unwrap())
        })
        .filter(|(n, _)| !n.ends_with(".md"))
        .collect();
    out.sort();
    out
}

fn check_pattern(cp: &fold_io::CreasePattern, opts: &crease_mesh::MeshOptions) {
    assert!(cp
        .edges
        .iter()
        .all(|e| e.vertices.iter().all(|&v| v < cp.vertices.len())));
    tests::check_mesh_and_fold(cp, opts);
}

#[test]
fn svg_reader_crashes_stay_fixed() {
    for (name, data) in inputs("svg_reader") {
        let text = String::from_utf8_lossy(&data);
        let opts = fold_io::SvgReadOptions {
            max_segments: 20_000,
            ..fold_io::SvgReadOptions::DEFAULT
        };
        if let Ok(cp) = fold_io::read_svg(&text, &name, &opts) {
            assert!(
                cp.vertices.iter().all(|p| p.iter().all(|x| x.is_finite())),
                "{name}"
            );
            check_pattern(&cp, &crease_mesh::MeshOptions::for_svg());
        }
    }
}

#[test]
fn fold_reader_crashes_stay_fixed() {
    for (name, data) in inputs("fold_reader") {
        let text = String::from_utf8_lossy(&data);
        if let Ok(cp) = fold_io::read_fold(&text, &name, &fold_io::FoldReadOptions::DEFAULT) {
            check_pattern(&cp, &crease_mesh::MeshOptions::for_fold());
        }
    }
}

#[test]
fn mesh_crashes_stay_fixed() {
    for (_, data) in inputs("mesh") {
        if let Some(cp) = tests::arrangement_from_bytes(&data) {
            let opts = crease_mesh::MeshOptions::DEFAULT
                .with_merge_tolerance(crease_mesh::Tolerance::Absolute(1e-9));
            tests::check_mesh_and_fold(&cp, &opts);
        }
    }
}
