//! Mesh building and the model on arbitrary line arrangements (decoded by
//! `tests::arrangement_from_bytes`): the mesh is valid or an error, and the model folds
//! without NaN or reports divergence (`tests::check_mesh_and_fold`).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Some(cp) = tests::arrangement_from_bytes(data) {
        let opts = crease_mesh::MeshOptions::DEFAULT.with_merge_tolerance(crease_mesh::Tolerance::Absolute(1e-9));
        tests::check_mesh_and_fold(&cp, &opts);
    }
});
