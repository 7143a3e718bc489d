//! Watch the stiff MERLIN-comparison Miura (EA = 1e5, k_facet = 1e4, k_fold = 0.1) converge.
use bar_hinge::Solver;
fn main() {
    let m = bench::patterns::miura(10, 10, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians());
    let mesh =
        crease_mesh::build_mesh(&m.pattern, &crease_mesh::MeshOptions::for_fold(), "m").unwrap();
    let model = bar_hinge::Model::new(&mesh, &Default::default()).unwrap();
    let p = bar_hinge::Params::DEFAULT
        .with_axial_stiffness(1e5)
        .with_facet_stiffness(1e4)
        .with_fold_stiffness(0.1);
    let mut s = bar_hinge::CpuSolver::new(model, p).unwrap().with_threads(1);
    println!("dt {}", s.dt());
    // STEPS (default 300,000) steps, a line every tenth of them.
    let total: u64 = std::env::var("STEPS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(300_000);
    let every = (total / 10).max(1);
    for k in 1..=total / every {
        s.step(every).unwrap();
        let vmax = s.state().vel.iter().map(|v| v.length()).fold(0.0, f32::max);
        let got = s.positions_in_input_units();
        let rms = bench::patterns::rms_after_alignment(&got, &m.folded);
        println!("{:>7} steps: max speed {vmax:.2e}, error {:.4} %, rms to exact {rms:.2e}, angle err {:.3}°", k * every, s.probe().unwrap().global_error_percent, s.fold_angle_rms_error_deg().unwrap());
    }
}
