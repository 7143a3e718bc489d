//! The implicit solver on pattern files at a fold percent, against the explicit solver run to
//! convergence: iterations, increments, time. `cargo run --release -p bench --example
//! implicit_files -- 50 FILE...`.

use bar_hinge::{
    Convergence, CpuSolver, ImplicitOptions, ImplicitSolver, Model, ModelOptions, Params, Solver,
};

fn main() {
    let mut args = std::env::args().skip(1);
    let percent: f32 = args.next().and_then(|s| s.parse().ok()).unwrap_or(100.0);
    for f in args {
        let path = std::path::Path::new(&f);
        let cp = fold_io::read_file(path, &Default::default()).unwrap();
        let opts = if f.ends_with(".svg") {
            crease_mesh::MeshOptions::for_svg()
        } else {
            crease_mesh::MeshOptions::for_fold()
        };
        let mesh = crease_mesh::build_mesh(&cp, &opts, &f).unwrap();
        let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
        let p = Params::DEFAULT.with_fold_percent(percent);
        let t0 = std::time::Instant::now();
        let mut e = CpuSolver::new(model.clone(), p).unwrap();
        let re = e.until_converged(&Convergence::DEFAULT).unwrap();
        let te = t0.elapsed().as_secs_f64();
        let t0 = std::time::Instant::now();
        let mut o = ImplicitOptions::DEFAULT;
        match std::env::var("HESSIAN").as_deref() {
            Ok("exact") => o = o.with_hessian(bar_hinge::HessianMode::Exact),
            Ok("projected") => o = o.with_hessian(bar_hinge::HessianMode::Projected),
            Ok("gn") => o = o.with_hessian(bar_hinge::HessianMode::GaussNewton),
            _ => {}
        }
        let mut s = ImplicitSolver::new(model, p, o).unwrap();
        let r = s.solve().unwrap().clone();
        let ti = t0.elapsed().as_secs_f64();
        println!(
            "{f}: {} nodes; explicit {} steps {:.4} s ({:?}); implicit {} iterations, {} increments, {} cuts, {:.4} s, converged {}; ratio {:.1}",
            s.model().nodes(), re.steps, te, re.stop_reason, r.iterations, r.increments, r.line_search_cuts, ti, r.converged, te / ti
        );
    }
}
