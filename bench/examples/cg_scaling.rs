//! Conjugate gradients against the node count: the time of one CG iteration on the CPU
//! (matrix-free, rayon) and on the GPU (`GpuCg`, where the adapter has f64 and the blocks
//! fit), and the iterations one Newton step from the flat sheet needs to a relative
//! residual of 1e-10 (up to `CG_FULL_MAX` nodes, default 16,000).
//!
//! `cargo run --release -p bench --example cg_scaling [-- 1000,4000,...]`

use bar_hinge::{CgSettings, ImplicitOptions, ImplicitSolver, LinearSolver, Params};
use std::time::Instant;

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .nth(1)
        .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| vec![1_000, 4_000, 16_000, 66_000, 263_000, 1_000_000]);
    let full_max: usize = std::env::var("CG_FULL_MAX")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(16_000);
    let ctx = gpu_solver::GpuContext::new().ok();
    let mut gpu = ctx
        .as_ref()
        .and_then(|c| gpu_solver::GpuCg::new(&c.device, &c.queue).ok());
    if let Some(c) = &ctx {
        eprintln!("GPU: {} ({:?})", c.info.name, c.info.backend);
    }
    println!("| nodes | CPU CG iteration | GPU CG iteration | CG iterations to 1e-10 (one Newton step from flat) |");
    println!("| ---: | ---: | ---: | ---: |");
    for n in sizes {
        let pattern = bench::patterns::miura_with_nodes(n).pattern;
        let mesh =
            crease_mesh::build_mesh(&pattern, &crease_mesh::MeshOptions::for_fold(), "m").unwrap();
        let model = bar_hinge::Model::new(&mesh, &Default::default()).unwrap();
        let nodes = model.nodes();
        let o = ImplicitOptions::DEFAULT.with_linear(LinearSolver::CG);
        let mut s = ImplicitSolver::new(model, Params::DEFAULT.with_fold_percent(1.0), o).unwrap();
        let (sys, rhs, mu) = s.newton_system().unwrap();
        let fixed = |k| CgSettings {
            mu,
            tolerance: 0.0,
            max_iterations: k,
        };
        // Per iteration: m more iterations against 10 (set-up, the first read-back and the
        // few extra submissions cancel), m from 500 down to 20 with the size; the faster of
        // two tries.
        let m = (2_000_000 / nodes).clamp(20, 500) as u64;
        let time = |f: &mut dyn FnMut(u64)| {
            let once = |f: &mut dyn FnMut(u64), k: u64| {
                let t = Instant::now();
                f(k);
                t.elapsed().as_secs_f64()
            };
            (0..2)
                .map(|_| (once(f, 10 + m) - once(f, 10)) / m as f64)
                .fold(f64::INFINITY, f64::min)
        };
        let cpu = time(&mut |k| {
            let mut b = rhs.clone();
            sys.solve_cg(&mut b, &fixed(k));
        });
        let on_gpu = gpu.as_mut().map(|g| {
            let mut failed = None;
            let t = time(&mut |k| {
                let mut b = rhs.clone();
                if let Err(e) = g.solve(&sys, &mut b, &fixed(k)) {
                    failed = Some(e.to_string());
                }
            });
            match failed {
                Some(e) => format!("does not fit ({})", e.split(':').next().unwrap_or("")),
                None => format!("{:.3} ms", 1e3 * t),
            }
        });
        let full = if nodes <= full_max {
            let mut b = rhs.clone();
            let r = sys.solve_cg(
                &mut b,
                &CgSettings {
                    mu,
                    tolerance: 1e-10,
                    max_iterations: 100_000,
                },
            );
            format!(
                "{} ({})",
                r.iterations,
                if r.converged {
                    "converged"
                } else {
                    "not converged"
                }
            )
        } else {
            "not run".into()
        };
        println!(
            "| {nodes} | {:.3} ms | {} | {full} |",
            1e3 * cpu,
            on_gpu.unwrap_or_else(|| "no f64 adapter".into())
        );
    }
}
