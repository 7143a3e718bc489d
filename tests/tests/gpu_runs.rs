//! Whole runs on the GPU against the CPU solver (Mesa lavapipe in CI). With no adapter these
//! print why and pass, unless `ORIGAMI_REQUIRE_GPU=1`, where they fail.

use bar_hinge::Solver;
use bar_hinge::{CpuSolver, Model, ModelOptions, Params};
use bench::patterns::{miura, rms_after_alignment};
use crease_mesh::{build_mesh, MeshOptions};
use gpu_solver::{GpuContext, GpuSolver};
use tests::*;

fn context() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(c) => Some(c),
        Err(e) => {
            if std::env::var("ORIGAMI_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("ORIGAMI_REQUIRE_GPU=1 but {e}");
            }
            eprintln!("skipped: {e}");
            None
        }
    }
}

fn shared_model(rel: &str) -> Model {
    let (_, mesh) = load(&patterns().join("origami-simulator").join(rel));
    Model::new(&mesh, &ModelOptions::default()).unwrap()
}

/// Largest node distance between the two solvers after `steps` steps, model units (radius 1).
fn cpu_gpu_gap(ctx: &GpuContext, m: Model, params: Params, steps: u64) -> f32 {
    let mut cpu = CpuSolver::new(m.clone(), params).unwrap();
    let mut gpu = GpuSolver::new(&ctx.device, &ctx.queue, m, params).unwrap();
    cpu.step(steps).unwrap();
    gpu.step(steps).unwrap();
    let g = gpu.read_state().unwrap();
    cpu.state()
        .pos
        .iter()
        .zip(&g.pos)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f32::max)
}

/// 2,000 steps: the two agree within 1e-4 of the model size. Both run f32 with the same
/// formulas in the same order; the GPU's fused multiply-adds and few-ulp atan2/sqrt make
/// them differ by rounding only, which the damped dynamics keep near 1e-6.
#[test]
fn gpu_runs_match_the_cpu() {
    let Some(ctx) = context() else { return };
    let m = miura(10, 10, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians());
    let mesh = build_mesh(&m.pattern, &MeshOptions::for_fold(), "miura").unwrap();
    let miura_model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    for (name, model, percent) in [
        ("miura 10×10", miura_model, 100.0),
        (
            "huffmanWaterbomb",
            shared_model("Tessellations/huffmanWaterbomb.svg"),
            100.0,
        ),
        // At 100 % the crane passes a near-singular hinge where f32 rounding picks the branch.
        (
            "traditionalCrane",
            shared_model("Origami/traditionalCrane.svg"),
            50.0,
        ),
    ] {
        let gap = cpu_gpu_gap(
            &ctx,
            model,
            Params::DEFAULT.with_fold_percent(percent),
            2000,
        );
        eprintln!("{name}: CPU–GPU gap {gap:.2e}");
        assert!(gap < 1e-4, "{name}: CPU and GPU differ by {gap}");
    }
}

#[test]
fn gpu_miura_reaches_its_exact_shape() {
    let Some(ctx) = context() else { return };
    let m = miura(6, 6, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians());
    let mesh = build_mesh(&m.pattern, &MeshOptions::for_fold(), "miura").unwrap();
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let mut g = GpuSolver::new(&ctx.device, &ctx.queue, model, Params::DEFAULT).unwrap();
    let r = g
        .until_converged(&bar_hinge::Convergence::DEFAULT.with_max_steps(100_000))
        .unwrap();
    assert!(r.converged, "not converged after {} steps", r.steps);
    let s = g.read_state().unwrap();
    let got: Vec<[f64; 3]> = s.pos.iter().map(|p| g.model().to_input(*p)).collect();
    let (lo, hi) = fold_io::bounding_box(&m.folded).unwrap();
    let size = ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt();
    let rms = rms_after_alignment(&got, &m.folded);
    assert!(rms < 0.005 * size, "RMS {rms} of size {size}");
}

#[test]
fn reading_back_mid_run_changes_nothing() {
    let Some(ctx) = context() else { return };
    let m = shared_model("Bases/birdBase.svg");
    let mut a = GpuSolver::new(&ctx.device, &ctx.queue, m.clone(), Params::DEFAULT).unwrap();
    let mut b = GpuSolver::new(&ctx.device, &ctx.queue, m, Params::DEFAULT).unwrap();
    a.step(1000).unwrap();
    b.step(400).unwrap();
    let _ = b.read_state().unwrap();
    let _ = b.stats().unwrap();
    b.set_batch(37);
    b.step(600).unwrap();
    assert_eq!(a.read_state().unwrap(), b.read_state().unwrap());
}

#[test]
fn gpu_divergence_is_detected() {
    let Some(ctx) = context() else { return };
    let m = shared_model("Bases/birdBase.svg");
    let mut g = GpuSolver::new(
        &ctx.device,
        &ctx.queue,
        m,
        Params::DEFAULT.with_face_stiffness(2e6),
    )
    .unwrap();
    let e = g.step(2000).unwrap_err().to_string();
    assert!(e.contains("diverged"), "{e}");
}

/// The GPU's explicit solver with contact at its defaults, held to what the CPU's is held
/// to (`contact.rs`): checked every 100 steps for 15,000 steps, no crossing pair and no
/// pair closer than h/2, the result still folded (fold-angle error within 10° of the
/// contact-free run's and under a tenth of the flat sheet's). Whole runs with contact are
/// not equal to the CPU's step for step: the displacement limit makes
/// every collision path-dependent (the CPU's own runs part by up to 0.07 radii between
/// 100-step and 500-step calls), so equality is tested one step at a time (gpu-solver's
/// `contact_kernels_match_their_cpu_twin`).
#[test]
fn gpu_contact_runs_fold_bases_without_crossings() {
    use bar_hinge::contact::ContactOptions;
    let Some(ctx) = context() else { return };
    let h = ContactOptions::DEFAULT_THICKNESS;
    let o = Some(ContactOptions::DEFAULT);
    for name in [
        "Bases/birdBase.svg",
        "Bases/squareBase.svg",
        "Bases/waterbombBase.svg",
    ] {
        let model = shared_model(name);
        let mut free = CpuSolver::new(model.clone(), Params::DEFAULT).unwrap();
        free.step(15_000).unwrap();
        let free_rms = free.fold_angle_rms_error_deg().unwrap();
        // The pair search in compute shaders (on lavapipe, Auto would search on the CPU).
        let mut g = GpuSolver::new(&ctx.device, &ctx.queue, model.clone(), Params::DEFAULT)
            .unwrap()
            .with_pair_search(gpu_solver::PairSearch::Gpu)
            .with_contact(o)
            .unwrap();
        let x = |g: &GpuSolver| -> Vec<[f64; 3]> {
            let p = g.read_state().unwrap().pos;
            p.iter().map(|v| v.as_dvec3().to_array()).collect()
        };
        // The same checks as the CPU's run (the GPU gives back the limits' momentum in
        // contact_give_back).
        let min = check_contact_run(name, &model, &x(&g), 150, || {
            g.step(100).unwrap();
            x(&g)
        });
        let rms = g.fold_angle_rms_error_deg().unwrap();
        check_still_folded(name, &model, rms, free_rms);
        eprintln!(
            "{name}: GPU {rms:.2}°, contact-free {free_rms:.2}°, min distance {:.2} h",
            min / h
        );
    }
}
