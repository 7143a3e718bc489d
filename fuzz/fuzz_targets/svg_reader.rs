//! The SVG reader on arbitrary bytes: a pattern or an error, never a panic; what it returns
//! has finite coordinates and valid indices, and meshes or fails cleanly.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let opts = fold_io::SvgReadOptions { max_segments: 20_000, ..fold_io::SvgReadOptions::DEFAULT };
    if let Ok(cp) = fold_io::read_svg(&text, "fuzz.svg", &opts) {
        assert!(cp.vertices.iter().all(|p| p.iter().all(|x| x.is_finite())));
        assert!(cp.edges.iter().all(|e| e.vertices.iter().all(|&v| v < cp.vertices.len())));
        let _ = crease_mesh::build_mesh(&cp, &crease_mesh::MeshOptions::for_svg(), "fuzz.svg");
    }
});
