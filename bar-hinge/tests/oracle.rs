//! The sharpest check: Origami Simulator's own mesh and its node positions after 1 … 20,000
//! steps (`../shared/patterns/oracle`), against this solver from the same mesh.

use bar_hinge::Solver;
use bar_hinge::{CpuSolver, Model, ModelOptions, Params};
use crease_mesh::{build_mesh, MeshOptions};
use fold_io::{read_file, ReadOptions};
use glam::Vec3;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn oracle_dir() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/patterns/oracle");
    assert!(p.is_dir(), "the oracle must be at {}", p.display());
    p
}

fn points(v: &Value) -> Vec<[f64; 3]> {
    let a = v.as_array().unwrap();
    if a.first().is_some_and(Value::is_array) {
        a.iter()
            .map(|p| {
                let p = p.as_array().unwrap();
                [
                    p[0].as_f64().unwrap(),
                    p[1].as_f64().unwrap(),
                    p[2].as_f64().unwrap(),
                ]
            })
            .collect()
    } else {
        a.chunks(3)
            .map(|c| {
                [
                    c[0].as_f64().unwrap(),
                    c[1].as_f64().unwrap(),
                    c[2].as_f64().unwrap(),
                ]
            })
            .collect()
    }
}

/// Largest distance between our node i and the app's node i, in the app's frame (model
/// radius 1): app (x, y, z) = ours (x, z, −y).
fn deviation(pos: &[Vec3], want: &[[f64; 3]]) -> f64 {
    want.iter()
        .enumerate()
        .map(|(i, w)| {
            let p = pos[i].as_dvec3();
            let app = [p.x, p.z, -p.y];
            ((app[0] - w[0]).powi(2) + (app[1] - w[1]).powi(2) + (app[2] - w[2]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max)
}

fn run(name: &str) -> Vec<(u64, f64)> {
    let dir = oracle_dir();
    let cp = read_file(&dir.join(format!("{name}.fold")), &ReadOptions::default()).unwrap();
    let exp: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join(format!("{name}.expect.json"))).unwrap(),
    )
    .unwrap();
    let mesh = build_mesh(&cp, &MeshOptions::for_fold(), name).unwrap();
    assert_eq!(mesh.vertices.len(), cp.vertices.len(), "node i is vertex i");
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    // Our normalisation is the app's: the same scale factor.
    let scale = exp["scale"].as_f64().unwrap();
    assert!(
        (model.scale - scale).abs() < 1e-9 * scale,
        "scale {} vs {scale}",
        model.scale
    );
    let p = &exp["params"];
    let params = Params {
        axial_stiffness: p["axialStiffness"].as_f64().unwrap() as f32,
        face_stiffness: p["faceStiffness"].as_f64().unwrap() as f32,
        fold_stiffness: p["creaseStiffness"].as_f64().unwrap() as f32,
        facet_stiffness: p["panelStiffness"].as_f64().unwrap() as f32,
        damping: p["percentDamping"].as_f64().unwrap() as f32,
        fold_percent: exp["percent"].as_f64().unwrap() as f32,
    };
    let mut s = CpuSolver::new(model, params).unwrap();
    let mut marks: Vec<(u64, Vec<[f64; 3]>)> = exp["snapshots"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.parse().unwrap(), points(v)))
        .collect();
    marks.push((exp["steps"].as_u64().unwrap(), points(&exp["final"])));
    marks.sort_by_key(|m| m.0);
    let mut out = Vec::new();
    for (steps, want) in marks {
        s.step(steps - s.state().steps).unwrap();
        out.push((steps, deviation(&s.state().pos, &want)));
    }
    out
}

/// Tolerance: the app runs float32 on the GPU and so do we, in a different summation order;
/// rounding differences of ~1e-7 per step stay below 1e-5 of the radius over these runs
/// (the oracle's own statement of a correct solver's agreement is ~1e-5). 5e-5 leaves room
/// for that without admitting a wrong formula, which shows up as 1e-3 or more within 100 steps.
const TOL: f64 = 5e-5;

#[test]
fn single_crease_matches_origami_simulator() {
    for (steps, d) in run("singleCrease_p50") {
        eprintln!("singleCrease_p50 after {steps}: {d:.2e}");
        assert!(d < TOL, "after {steps} steps: max deviation {d:.2e}");
    }
}

#[test]
fn bird_base_matches_origami_simulator() {
    for (steps, d) in run("birdBase_p100") {
        eprintln!("birdBase_p100 after {steps}: {d:.2e}");
        assert!(d < TOL, "after {steps} steps: max deviation {d:.2e}");
    }
}
