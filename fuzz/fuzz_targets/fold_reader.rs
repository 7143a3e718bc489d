//! The FOLD reader on arbitrary bytes: it returns a pattern or an error, never panics; a
//! pattern it returns meshes or fails cleanly, and its edges index real vertices.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    for frame in 0..2 {
        let opts = fold_io::FoldReadOptions::DEFAULT.with_frame(frame);
        if let Ok(cp) = fold_io::read_fold(&text, "fuzz.fold", &opts) {
            assert!(cp.edges.iter().all(|e| e.vertices.iter().all(|&v| v < cp.vertices.len())));
            let _ = fold_io::write_fold(&cp, &fold_io::FoldWriteOptions::DEFAULT);
            let _ = crease_mesh::build_mesh(&cp, &crease_mesh::MeshOptions::for_fold(), "fuzz.fold");
        }
    }
});
