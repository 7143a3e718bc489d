//! The implicit solver on the exact 10×10 Miura-ori at the stiff settings (EA 1e5, k_facet
//! 1e4, k_fold 0.1), flat to 100 %: iterations, time, and the distance to the exact shape.
//! `cargo run --release -p bench --example implicit`.

use bar_hinge::{ImplicitOptions, ImplicitSolver, Model, ModelOptions, Params, Solver};
use crease_mesh::{build_mesh, MeshOptions};

fn main() {
    let n: usize = std::env::var("N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let m = bench::patterns::miura(n, n, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians());
    let mesh = build_mesh(&m.pattern, &MeshOptions::for_fold(), "miura").unwrap();
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let stiff = std::env::var("DEFAULTS").is_err();
    let p = if stiff {
        Params::DEFAULT
            .with_axial_stiffness(1e5)
            .with_facet_stiffness(1e4)
            .with_fold_stiffness(0.1)
    } else {
        Params::DEFAULT
    };
    let t0 = std::time::Instant::now();
    let mut o = ImplicitOptions::DEFAULT;
    if std::env::var_os("PROJECTED").is_some() {
        o = o.with_hessian(bar_hinge::HessianMode::Projected);
    }
    if let Some(f) = std::env::var("FIRST").ok().and_then(|s| s.parse().ok()) {
        o.first_increment = f;
        o.max_increment = f.max(o.max_increment);
    }
    let mut s = ImplicitSolver::new(model, p, o).unwrap();
    let r = s.solve().unwrap().clone();
    let secs = t0.elapsed().as_secs_f64();
    let got: Vec<[f64; 3]> = s
        .positions()
        .iter()
        .map(|p| s.model().to_input(glam::DVec3::from(*p).as_vec3()))
        .collect();
    let size = {
        let (lo, hi) = fold_io::bounding_box(&m.folded).unwrap();
        ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
    };
    let rms = bench::patterns::rms_after_alignment(&got, &m.folded);
    println!(
        "{} nodes: {} Newton iterations, {} increments, {} cuts, residual {:.2e}, converged {}, {:.3} s; shape RMS {:.2e} of size; fold RMS {:.4}°; projected {}",
        s.model().nodes(),
        r.iterations,
        r.increments,
        r.line_search_cuts,
        r.residual,
        r.converged,
        secs,
        rms / size,
        s.fold_angle_rms_error_deg().unwrap(),
        r.projected_elements,
    );
    if std::env::var_os("SKIP_EXPLICIT").is_some() {
        return;
    }
    // The explicit solver's 20,000 steps on the same mesh and parameters, for comparison.
    let mut e = bar_hinge::CpuSolver::new(s.model().clone(), p).unwrap();
    let t0 = std::time::Instant::now();
    e.step(20_000).unwrap();
    println!(
        "explicit: 20,000 steps in {:.3} s ({:.1}× the implicit solve)",
        t0.elapsed().as_secs_f64(),
        t0.elapsed().as_secs_f64() / secs
    );
    for w in &r.warnings {
        println!("warning: {w}");
    }
}
