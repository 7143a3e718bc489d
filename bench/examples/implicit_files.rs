//! Time to equilibrium, implicit against explicit, on pattern files at a fold percent:
//!
//! `cargo run --release -p bench --example implicit_files -- PERCENT FILE...`
//!
//! (`miura:N` in place of a file: the exact N×N Miura-ori of `bench::patterns::miura`.)
//!
//! For each file: the explicit solver from flat to the CLI's convergence criterion
//! (`Convergence::DEFAULT`, all threads), the implicit solver from flat with its defaults,
//! each the fastest of `RUNS` runs (default 3); then the explicit run is taken on to a
//! tighter criterion (speeds under 1e-6) and the largest distance between the two
//! equilibria after the best rigid motion is printed, in model radii. The median ratio is
//! taken over the files where both converge and agree within 1e-3 (the same branch).
//! `HESSIAN=exact|projected|gn` picks the implicit solver's Hessian; `FIRST`,
//! `MAX_INCREMENT`, `GROWTH` and `WAYPOINT` override the continuation's options; `REPEAT=N`
//! then solves the implicit problem N more times and prints the mean (for profilers);
//! `HISTORY=1` prints the relative residual after each Newton iteration of the last
//! increment.

use bar_hinge::{
    Convergence, CpuSolver, ImplicitOptions, ImplicitSolver, Model, ModelOptions, Params, Solver,
};

fn main() {
    let mut args = std::env::args().skip(1);
    let percent: f32 = args.next().and_then(|s| s.parse().ok()).unwrap_or(100.0);
    let runs: usize = std::env::var("RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let mut ratios = Vec::new();
    for f in args {
        let path = std::path::Path::new(&f);
        let name = path
            .file_name()
            .map_or(f.clone(), |n| n.to_string_lossy().into());
        let read = match f.strip_prefix("miura:").and_then(|n| n.parse().ok()) {
            Some(n) => {
                let m =
                    bench::patterns::miura(n, n, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians());
                Ok(m.pattern)
            }
            None => fold_io::read_file(path, &Default::default()),
        };
        let mesh = read.map_err(|e| e.to_string()).and_then(|cp| {
            let opts = if f.ends_with(".svg") && !f.starts_with("miura:") {
                crease_mesh::MeshOptions::for_svg()
            } else {
                crease_mesh::MeshOptions::for_fold()
            };
            crease_mesh::build_mesh(&cp, &opts, &f).map_err(|e| e.to_string())
        });
        let mesh = match mesh {
            Ok(m) => m,
            Err(e) => {
                println!("{name}: {e}");
                continue;
            }
        };
        let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
        let p = Params::DEFAULT.with_fold_percent(percent);
        let mut o = ImplicitOptions::DEFAULT;
        let env = |k: &str| std::env::var(k).ok().and_then(|s| s.parse::<f64>().ok());
        if let Some(v) = env("FIRST") {
            o.first_increment = v;
        }
        if let Some(v) = env("MAX_INCREMENT") {
            o.max_increment = v;
        }
        if let Some(v) = env("GROWTH") {
            o.increment_growth = v;
        }
        if let Some(v) = env("WAYPOINT") {
            o.waypoint_tolerance = v;
        }
        match std::env::var("HESSIAN").as_deref() {
            Ok("exact") => o = o.with_hessian(bar_hinge::HessianMode::Exact),
            Ok("projected") => o = o.with_hessian(bar_hinge::HessianMode::Projected),
            Ok("gn") => o = o.with_hessian(bar_hinge::HessianMode::GaussNewton),
            _ => {}
        }
        let (mut te, mut ti) = (f64::MAX, f64::MAX);
        let mut explicit = None;
        let mut implicit = None;
        for _ in 0..runs {
            let t0 = std::time::Instant::now();
            let mut e = CpuSolver::new(model.clone(), p).unwrap();
            let r = e.until_converged(&Convergence::DEFAULT);
            te = te.min(t0.elapsed().as_secs_f64());
            explicit = Some((e, r));
            let t0 = std::time::Instant::now();
            let mut s = ImplicitSolver::new(model.clone(), p, o.clone()).unwrap();
            let r = s.solve().cloned();
            ti = ti.min(t0.elapsed().as_secs_f64());
            implicit = Some((s, r));
        }
        let (Some((mut e, Ok(re))), Some((s, Ok(ri)))) = (explicit, implicit) else {
            println!("{name}: a solver failed");
            continue;
        };
        let tight = Convergence {
            max_speed: 1e-6,
            max_error_change: 1e-6,
            ..Convergence::DEFAULT.with_max_steps(1_000_000)
        };
        let _ = e.until_converged(&tight);
        let rest: Vec<[f64; 3]> = e
            .state()
            .pos
            .iter()
            .map(|p| p.as_dvec3().to_array())
            .collect();
        let d = bench::patterns::max_distance_after_alignment(s.positions(), &rest);
        println!(
            "{name}: {} nodes; explicit {} steps {:.2} ms ({:?}); implicit {} iterations, {} increments, {} cuts, {:.2} ms, converged {}; ratio {:.1}; distance {d:.1e}; path {:?}, {} failed",
            s.model().nodes(),
            re.steps,
            te * 1e3,
            re.stop_reason,
            ri.iterations,
            ri.increments,
            ri.line_search_cuts,
            ti * 1e3,
            ri.converged,
            te / ti,
            ri.increment_percents,
            ri.failed_increments
        );
        if std::env::var_os("HISTORY").is_some() {
            let h: Vec<String> = ri
                .residual_history
                .iter()
                .map(|r| format!("{r:.1e}"))
                .collect();
            println!("  residuals: {}", h.join(" "));
        }
        // For profiling the implicit solve alone: `REPEAT=N` solves it N more times.
        let repeat = env("REPEAT").map_or(0, |v| v as usize);
        if repeat > 0 {
            let t0 = std::time::Instant::now();
            for _ in 0..repeat {
                let mut s = ImplicitSolver::new(model.clone(), p, o.clone()).unwrap();
                let _ = s.solve();
            }
            println!(
                "  {repeat} more implicit solves: {:.3} ms each",
                t0.elapsed().as_secs_f64() * 1e3 / repeat as f64
            );
        }
        if ri.converged && d < 1e-3 {
            ratios.push(te / ti);
        }
    }
    ratios.sort_by(f64::total_cmp);
    if let Some(m) = ratios.get(ratios.len() / 2) {
        let median = if ratios.len() % 2 == 0 {
            0.5 * (ratios[ratios.len() / 2 - 1] + m)
        } else {
            *m
        };
        println!(
            "median ratio over the {} files where both agree: {median:.1}",
            ratios.len()
        );
    }
}
