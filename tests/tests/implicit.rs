//! The implicit solver against exact shapes and the explicit solver: the stiff Miura-ori
//! (MERLIN's comparison settings) reaches its exact rigid-folding shape, and at the default
//! parameters the implicit equilibrium is the explicit solver's converged state.

use bar_hinge::{
    Convergence, CpuSolver, ImplicitOptions, ImplicitSolver, Model, ModelOptions, Params, Solver,
};
use bench::patterns::{max_distance_after_alignment, miura, rms_after_alignment};
use crease_mesh::{build_mesh, MeshOptions};
use tests::*;

fn size(points: &[[f64; 3]]) -> f64 {
    let (lo, hi) = fold_io::bounding_box(points).unwrap();
    ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
}

fn input_positions(s: &ImplicitSolver) -> Vec<[f64; 3]> {
    let m = s.model();
    s.positions()
        .iter()
        .map(|p| (glam::DVec3::from(*p) / m.scale + m.center).to_array())
        .collect()
}

#[test]
fn the_stiff_miura_reaches_its_exact_shape_in_few_newton_iterations() {
    // The paper's MERLIN settings: EA 1e5, k_facet 1e4, k_fold 0.1 (the explicit solver
    // needs about ten million steps here, BENCHMARKS.md).
    let m = miura(10, 10, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians());
    let mesh = build_mesh(&m.pattern, &MeshOptions::for_fold(), "miura").unwrap();
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let p = Params::DEFAULT
        .with_axial_stiffness(1e5)
        .with_facet_stiffness(1e4)
        .with_fold_stiffness(0.1);
    let mut s = ImplicitSolver::new(model, p, ImplicitOptions::DEFAULT).unwrap();
    let r = s.solve().unwrap().clone();
    assert!(r.converged, "{r:?}");
    assert!(r.iterations <= 200, "{} Newton iterations", r.iterations);
    let got = input_positions(&s);
    let rms = rms_after_alignment(&got, &m.folded) / size(&m.folded);
    assert!(rms < 1e-4, "shape RMS {rms:e} of the size");
    let angles = s.fold_angle_rms_error_deg().unwrap();
    assert!(angles < 0.05, "fold angles off by {angles}° RMS");
    eprintln!(
        "stiff 10×10 Miura: {} iterations, {} increments, shape RMS {rms:.1e}, angles {angles:.1e}°",
        r.iterations, r.increments
    );
}

#[test]
fn the_first_increment_is_the_whole_way_except_on_a_stiff_sheet() {
    // `ImplicitOptions::first_increment` (100 points) and `STIFF_FIRST_INCREMENT` (25 on a
    // sheet whose axial stiffness is over `STIFF_RATIO` times its fold stiffness).
    let m = miura(6, 6, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians());
    let mesh = build_mesh(&m.pattern, &MeshOptions::for_fold(), "miura").unwrap();
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let mut s =
        ImplicitSolver::new(model.clone(), Params::DEFAULT, ImplicitOptions::DEFAULT).unwrap();
    let r = s.solve().unwrap().clone();
    assert!(r.converged, "{r:?}");
    assert_eq!(
        (r.increment_percents.as_slice(), r.failed_increments),
        (&[100.0][..], 0),
        "the whole way at the defaults"
    );
    let stiff = Params::DEFAULT
        .with_axial_stiffness(1e5)
        .with_facet_stiffness(1e4)
        .with_fold_stiffness(0.1);
    assert!(
        stiff.axial_stiffness as f64 / stiff.fold_stiffness as f64
            > bar_hinge::implicit::STIFF_RATIO
    );
    let mut s = ImplicitSolver::new(model, stiff, ImplicitOptions::DEFAULT).unwrap();
    let r = s.solve().unwrap().clone();
    assert!(r.converged, "{r:?}");
    let first = bar_hinge::implicit::STIFF_FIRST_INCREMENT;
    assert_eq!(
        r.increment_percents.first(),
        Some(&first),
        "a stiff sheet's first increment: {:?}",
        r.increment_percents
    );
    assert_eq!(r.increment_percents.last(), Some(&100.0));
}

fn compare(name: &str, mesh: &crease_mesh::Mesh, percent: f32) {
    let model = Model::new(mesh, &ModelOptions::default()).unwrap();
    let p = Params::DEFAULT.with_fold_percent(percent);
    let mut e = CpuSolver::new(model.clone(), p).unwrap();
    // The explicit run to a tighter criterion than the CLI's (speeds under 1e-6 instead of
    // 1e-4), so that its soft modes have crept close to rest.
    let crit = Convergence {
        max_speed: 1e-6,
        max_error_change: 1e-6,
        ..Convergence::DEFAULT.with_max_steps(1_000_000)
    };
    let re = e.until_converged(&crit).unwrap();
    let mut s = ImplicitSolver::new(model, p, ImplicitOptions::DEFAULT).unwrap();
    let ri = s.solve().unwrap().clone();
    assert!(ri.converged, "{name}: implicit {ri:?}");
    let explicit: Vec<[f64; 3]> = e
        .state()
        .pos
        .iter()
        .map(|p| p.as_dvec3().to_array())
        .collect();
    let d = max_distance_after_alignment(s.positions(), &explicit);
    eprintln!(
        "{name} at {percent} %: explicit {} steps ({:?}), implicit {} iterations, max distance {d:.2e}",
        re.steps, re.stop_reason, ri.iterations
    );
    // The explicit run stops while soft modes still creep: 1e-3 of the model radius.
    assert!(
        d < 1e-3,
        "{name}: the equilibria differ by {d:e} of the model radius"
    );
}

#[test]
fn at_the_defaults_the_implicit_equilibrium_is_the_explicit_one() {
    for n in [6, 10] {
        let m = miura(n, n, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians());
        let mesh = build_mesh(&m.pattern, &MeshOptions::for_fold(), "miura").unwrap();
        compare(&format!("miura {n}×{n}"), &mesh, 100.0);
    }
    for rel in [
        "SimpleFolds/simpleVertex.svg",
        "Bases/birdBase.svg",
        "Bases/squareBase.svg",
        "Tessellations/huffmanWaterbomb.svg",
        "Origami/traditionalCrane.svg",
        "Origami/flappingBird.svg",
    ] {
        let (_, mesh) = load(&patterns().join("origami-simulator").join(rel));
        compare(rel, &mesh, 50.0);
    }
}

#[test]
fn newton_converges_quadratically_on_frustrated_patterns_with_no_vertex_fixed() {
    // No pattern here fixes a vertex, and none folds rigidly: the creases stay frustrated
    // at equilibrium. Gauss–Newton converges only linearly there (factors 0.5–0.9 a step);
    // the exact Hessian, shifted by μ ∝ ‖g‖ for the rigid rotations' curvature (negative
    // about half the time until the residual vanishes) where it does not factorise
    // unshifted, converges quadratically. Measured: the crane at 50 % in 25 iterations (721
    // before the shift, when the exact Hessian's factorisation failed and each such
    // iteration fell back to Gauss–Newton), the Huffman waterbomb in 32 (150), the
    // waterbomb tessellation in 36 (85 with the shift on in every exact iteration, whose
    // short steps along the soft modes made the residual zig-zag).
    for (rel, most) in [
        ("Origami/traditionalCrane.svg", 60),
        ("Tessellations/huffmanWaterbomb.svg", 80),
        ("Tessellations/waterbomb.svg", 72),
    ] {
        let (_, mesh) = load(&patterns().join("origami-simulator").join(rel));
        let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
        assert!(!model.fixed.iter().any(|&f| f), "{rel}");
        let p = Params::DEFAULT.with_fold_percent(50.0);
        let mut s = ImplicitSolver::new(model, p, ImplicitOptions::DEFAULT).unwrap();
        let r = s.solve().unwrap().clone();
        assert!(r.converged, "{rel}: {:?}", r.warnings);
        // Twice the measured count: room for rounding differences between hosts, and
        // still an order of magnitude under the linear rate's.
        assert!(r.iterations <= most, "{rel}: {} iterations", r.iterations);
        // The last step of the last increment cuts the residual at least a hundredfold
        // (measured: 8.5e-8 → 2.7e-14 and 2.6e-5 → 3.4e-9, quadratic; Gauss–Newton's linear
        // rate here is 0.5–0.9 a step).
        let h = &r.residual_history;
        let (a, b) = (h[h.len() - 2], h[h.len() - 1]);
        assert!(b <= 1e-2 * a, "{rel}: the last increment's residuals {h:?}");
    }
}

#[test]
fn conjugate_gradients_give_the_direct_solver_s_equilibrium() {
    let m = miura(6, 6, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians());
    let mesh = build_mesh(&m.pattern, &MeshOptions::for_fold(), "miura").unwrap();
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let p = Params::DEFAULT;
    let mut direct = ImplicitSolver::new(model.clone(), p, ImplicitOptions::DEFAULT).unwrap();
    let rd = direct.solve().unwrap().clone();
    let o = ImplicitOptions::DEFAULT.with_linear(bar_hinge::LinearSolver::CG);
    let mut cg = ImplicitSolver::new(model, p, o).unwrap();
    let rc = cg.solve().unwrap().clone();
    assert!(rd.converged && rc.converged, "{rd:?} {rc:?}");
    assert!(rc.linear_iterations > 0 && rd.linear_iterations == 0);
    // Both stop at a relative residual of 1e-8: their states agree far inside 1e-6.
    let d = max_distance_after_alignment(direct.positions(), cg.positions());
    assert!(d < 1e-6, "direct and CG differ by {d:e}");
    eprintln!(
        "miura 6×6: direct {} Newton iterations, CG {} Newton and {} CG iterations, {d:.1e} apart",
        rd.iterations, rc.iterations, rc.linear_iterations
    );
}
