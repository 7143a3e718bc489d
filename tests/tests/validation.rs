//! The project's proof of correctness for the CPU solver: exact rigid foldings, single creases,
//! free hinges, Origami Simulator's exported states and goldens, and energy decay.

use bar_hinge::Solver;
use bar_hinge::{Convergence, CpuSolver, Model, ModelOptions, Params};
use bench::patterns::{miura, rms_after_alignment};
use crease_mesh::{build_mesh, MeshOptions};
use fold_io::{read_fold, read_svg, FoldReadOptions, SvgReadOptions};
use glam::Vec3;
use serde_json::Value;
use tests::*;

fn fold_angles_deg(s: &CpuSolver) -> Vec<f64> {
    s.state()
        .theta
        .iter()
        .map(|t| (*t as f64).to_degrees())
        .collect()
}

/// Miura-ori folded from flat at 100 % reaches its exact rigid shape.
#[test]
fn miura_folds_to_its_exact_shape() {
    for (nx, ny, gamma_deg) in [(3, 3, 30.0), (4, 6, 45.0), (6, 4, 20.0)] {
        let m = miura(
            nx,
            ny,
            1.0,
            1.0,
            60f64.to_radians(),
            f64::to_radians(gamma_deg),
        );
        let mesh = build_mesh(&m.pattern, &MeshOptions::for_fold(), "miura").unwrap();
        let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
        let mut s = CpuSolver::new(model, Params::DEFAULT).unwrap();
        let r = s
            .until_converged(&Convergence::DEFAULT.with_max_steps(100_000))
            .unwrap();
        assert!(
            r.converged,
            "{nx}×{ny} γ={gamma_deg}: not converged in {} steps",
            r.steps
        );
        let got = s.positions_in_input_units();
        let size = {
            let (lo, hi) = fold_io::bounding_box(&m.folded).unwrap();
            ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
        };
        let rms = rms_after_alignment(&got, &m.folded);
        assert!(
            rms < 0.005 * size,
            "{nx}×{ny} γ={gamma_deg}: RMS {rms} vs size {size}"
        );
        // Fold angles of the M/V creases against their exact targets.
        let th = fold_angles_deg(&s);
        let mut sq = 0.0;
        let mut n = 0;
        for (c, &edge) in s.model().crease_edge.iter().enumerate() {
            let e = &mesh.edges[edge as usize];
            if let (Some(t), crease_mesh::EdgeOrigin::Input(_)) = (e.target, e.origin) {
                if t != 0.0 {
                    sq += (th[c] - t).powi(2);
                    n += 1;
                }
            }
        }
        let rms_deg = (sq / n as f64).sqrt();
        assert!(
            rms_deg < 1.0,
            "{nx}×{ny} γ={gamma_deg}: fold angles off by {rms_deg}° RMS"
        );
        eprintln!(
            "miura {nx}×{ny} γ={gamma_deg}: {} steps, RMS {:.2e} of size, angles {rms_deg:.3}° RMS",
            r.steps,
            rms / size
        );
    }
}

fn single_crease(opacity: f64) -> CpuSolver {
    let svg = format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg"><rect x="0" y="0" width="100" height="100" stroke="#000"/>
        <line x1="50" y1="0" x2="50" y2="100" stroke="#00f" stroke-opacity="{opacity}"/></svg>"##
    );
    let cp = read_svg(&svg, "crease.svg", &SvgReadOptions::DEFAULT).unwrap();
    let mesh = build_mesh(&cp, &MeshOptions::for_svg(), "crease.svg").unwrap();
    solver(&mesh, Params::DEFAULT)
}

#[test]
fn an_undamped_run_stagnates_and_a_damped_one_converges() {
    // Without damping the single crease swings for ever about 90°: its measures hover, so
    // the run stops as stagnated, long before the step budget, and says so.
    let mut s = single_crease(0.5);
    s.set_params(Params::DEFAULT.with_damping(0.0)).unwrap();
    let crit = Convergence::DEFAULT.with_max_steps(1_000_000);
    let r = s.until_converged(&crit).unwrap();
    assert_eq!(r.stop_reason, bar_hinge::StopReason::Stagnated, "{r:?}");
    assert!(!r.converged);
    assert!(
        r.steps < 10 * crit.stagnation_window,
        "stopped after {} steps",
        r.steps
    );
    // With the default damping the same crease converges (stagnation does not cut it off).
    let mut s = single_crease(0.5);
    let r = s.until_converged(&crit).unwrap();
    assert_eq!(r.stop_reason, bar_hinge::StopReason::Converged, "{r:?}");
    // The stagnation test off: the undamped run uses its whole budget.
    let mut s = single_crease(0.5);
    s.set_params(Params::DEFAULT.with_damping(0.0)).unwrap();
    let r = s
        .until_converged(&crit.with_max_steps(60_000).with_stagnation_window(0))
        .unwrap();
    assert_eq!(
        (r.stop_reason, r.steps),
        (bar_hinge::StopReason::MaxSteps, 60_000)
    );
}

#[test]
fn a_single_crease_reaches_90_and_170_degrees() {
    for (opacity, want) in [(0.5, 90.0), (170.0 / 180.0, 170.0)] {
        let mut s = single_crease(opacity);
        let r = s.until_converged(&Convergence::DEFAULT).unwrap();
        assert!(r.converged);
        let c = s
            .model()
            .edge_crease
            .iter()
            .zip(&s.model().crease_kind)
            .position(|(_, k)| *k == bar_hinge::CreaseKind::Fold)
            .unwrap();
        let th = fold_angles_deg(&s)[c];
        assert!((th - want).abs() < 0.5, "target {want}: reached {th}");
    }
}

#[test]
fn an_undriven_hinge_stays_where_it_is_put() {
    // A 3D folded form: two triangles hinged along a U edge, opened to 60°.
    let a = 60f64.to_radians();
    let text = format!(
        r#"{{"frame_classes": ["foldedForm"], "vertices_coords": [[0,0,0],[1,0,0],[0.5,1,0],[0.5,{},{}]],
        "edges_vertices": [[0,1],[1,2],[2,0],[1,3],[3,0]], "edges_assignment": ["U","B","B","B","B"],
        "faces_vertices": [[0,1,2],[1,0,3]]}}"#,
        -a.cos(),
        a.sin()
    );
    let cp = read_fold(&text, "hinge.fold", &FoldReadOptions::DEFAULT).unwrap();
    let mesh = build_mesh(&cp, &MeshOptions::for_fold(), "hinge.fold").unwrap();
    let mut s = solver(&mesh, Params::DEFAULT);
    assert!(s.model().creases.is_empty(), "a U edge drives nothing");
    let start = s.state().pos.clone();
    s.step(5000).unwrap();
    for (p, q) in s.state().pos.iter().zip(&start) {
        assert!((*p - *q).length() < 1e-6, "moved from {q} to {p}");
    }
}

fn percent_from_name(name: &str) -> f32 {
    name.rsplit('_')
        .next()
        .unwrap()
        .trim_end_matches(".fold")
        .parse()
        .unwrap()
}

/// Starting from Origami Simulator's exported state at fold p % with fold percent p, every
/// node stays within 1e-3 (model units) over 20,000 steps.
#[test]
fn reference_states_are_equilibria() {
    let files = all_patterns(&patterns().join("reference-states"));
    assert!(files.len() >= 18);
    for f in files {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        let (_, mesh) = load(&f);
        let p = percent_from_name(&name);
        let mut s = solver(&mesh, Params::DEFAULT.with_fold_percent(p));
        let start = s.state().pos.clone();
        s.step(20_000).unwrap();
        let worst = s
            .state()
            .pos
            .iter()
            .zip(&start)
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0, f32::max);
        assert!(worst < 1e-3, "{name}: a node moved {worst}");
    }
}

/// From flat, at the defaults, after the golden's steps, positions match Origami Simulator's
/// WebGL solver within 1e-3 of the model size (radius 1). The golden lists nodes in the
/// app's order, which need not be ours, and a free sheet may end up rigidly rotated when the
/// two triangulations of an uncreased square differ (the square base's quads): so the node
/// sets are aligned by iterative closest point (proper rotations only) in the app's frame
/// (x, y, z) = ours (x, z, −y), and every node of either set must lie within 1e-3 of the
/// other set.
#[test]
fn goldens_match_origami_simulator() {
    let dir = patterns().join("goldens");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_none_or(|x| x != "json") {
            continue;
        }
        n += 1;
        let g: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let model = g["model"].as_str().unwrap();
        let file = patterns().join("origami-simulator").join(model);
        let (_, mesh) = load(&file);
        let fold = g["fold"].as_f64().unwrap() as f32 * 100.0;
        let steps = g["iters"].as_u64().unwrap() * g["numSteps"].as_u64().unwrap();
        let mut s = solver(&mesh, Params::DEFAULT.with_fold_percent(fold));
        s.step(steps).unwrap();
        let want: Vec<Vec3> = g["positions"]
            .as_array()
            .unwrap()
            .chunks(3)
            .map(|c| {
                Vec3::new(
                    c[0].as_f64().unwrap() as f32,
                    c[1].as_f64().unwrap() as f32,
                    c[2].as_f64().unwrap() as f32,
                )
            })
            .collect();
        assert_eq!(want.len(), s.model().nodes(), "{model}: node count");
        let ours: Vec<[f64; 3]> = s
            .state()
            .pos
            .iter()
            .map(|p| [p.x as f64, p.z as f64, -p.y as f64])
            .collect();
        let want: Vec<[f64; 3]> = want.iter().map(|p| p.as_dvec3().to_array()).collect();
        let d = bench::patterns::hausdorff_after_icp(&ours, &want);
        eprintln!("{}: {d:.2e}", path.display());
        assert!(d < 1e-3, "{}: deviation {d}", path.display());
    }
    assert!(n >= 3);
}

/// A damped run from rest loses energy: sampled every 1,000 steps, the total never rises by
/// more than 1e-3 of its initial value, and it ends below 1 % of it on a pattern with an
/// exact solution (the Miura, whose folded state has zero energy).
#[test]
fn energy_decays_on_a_damped_run() {
    let m = miura(4, 4, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians());
    let mesh = build_mesh(&m.pattern, &MeshOptions::for_fold(), "miura").unwrap();
    let mut s = CpuSolver::new(
        Model::new(&mesh, &ModelOptions::default()).unwrap(),
        Params::DEFAULT,
    )
    .unwrap();
    let e0 = s.energy().total();
    assert!(e0 > 0.0);
    let mut prev = e0;
    for _ in 0..40 {
        s.step(1000).unwrap();
        let e = s.energy().total();
        assert!(e <= prev + 1e-3 * e0, "energy rose from {prev} to {e}");
        prev = e;
    }
    assert!(prev < 0.01 * e0, "ended at {prev} of {e0}");
}

#[test]
fn fixed_vertices_from_the_fold_custom_field() {
    let text = r#"{"vertices_coords": [[0,0],[1,0],[1,1],[0,1]], "edges_vertices": [[0,1],[1,2],[2,3],[3,0],[0,2]],
        "edges_assignment": ["B","B","B","B","V"], "edges_foldAngle": [null,null,null,null,90],
        "origami:vertices_fixed": [true, true, false, false], "origami:edges_foldStiffness": [null,null,null,null,2.0]}"#;
    let cp = read_fold(text, "fixed.fold", &FoldReadOptions::DEFAULT).unwrap();
    let mesh = build_mesh(&cp, &MeshOptions::for_fold(), "fixed.fold").unwrap();
    let mut s = solver(&mesh, Params::DEFAULT);
    assert_eq!(s.model().crease_stiffness, vec![Some(2.0)]);
    let start = s.state().pos.clone();
    s.step(10_000).unwrap();
    let pos = &s.state().pos;
    assert_eq!(pos[0], start[0]);
    assert_eq!(pos[1], start[1]);
    assert!((pos[3] - start[3]).length() > 0.1, "the free wing folds up");
    assert!((s.state().theta[0].to_degrees() - 90.0).abs() < 1.0);
    // A malformed field is an error naming it.
    let bad = text.replace("[true, true, false, false]", "[true, 7, false, false]");
    let e = read_fold(&bad, "bad.fold", &FoldReadOptions::DEFAULT)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.fold") && e.contains("origami:vertices_fixed[1]"),
        "{e}"
    );
    // Written back from the typed fields, they read the same.
    let again = read_fold(
        &fold_io::write_fold(&cp, &fold_io::FoldWriteOptions::DEFAULT),
        "again.fold",
        &FoldReadOptions::DEFAULT,
    )
    .unwrap();
    assert_eq!(again.vertex_fixed, vec![true, true, false, false]);
    assert_eq!(again.edge_fold_stiffness, cp.edge_fold_stiffness);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let m = bench::patterns::miura_with_nodes(5000);
    let mesh = build_mesh(&m.pattern, &MeshOptions::for_fold(), "miura").unwrap();
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    assert!(
        model.nodes() >= 3 * bar_hinge::PARALLEL_THRESHOLD,
        "large enough to run on three threads"
    );
    let mut one = CpuSolver::new(model.clone(), Params::DEFAULT)
        .unwrap()
        .with_threads(1);
    let mut two = CpuSolver::new(model, Params::DEFAULT)
        .unwrap()
        .with_threads(2);
    let mut three = CpuSolver::new(one.model().clone(), Params::DEFAULT)
        .unwrap()
        .with_threads(3);
    one.step(50).unwrap();
    two.step(50).unwrap();
    three.step(50).unwrap();
    assert_eq!(one.state(), two.state(), "bit-identical");
    assert_eq!(
        one.state(),
        three.state(),
        "bit-identical with uneven shares"
    );
}

#[test]
fn divergence_is_detected_and_explained() {
    let mut s = single_crease(1.0);
    // Δt follows the axial stiffness only (METHOD.md §3): a face stiffness 10⁵ times the
    // axial one makes the explicit step unstable, and the solver must say so.
    s.set_params(Params::DEFAULT.with_face_stiffness(2e6))
        .unwrap();
    let e = s.step(2000).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("diverged") && msg.contains("damping"), "{msg}");
}
