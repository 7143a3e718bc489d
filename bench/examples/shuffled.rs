//! CPU step speed on a Miura-ori in grid order and with its vertices (and edges) shuffled:
//! the solvers' own node order (`bar_hinge::order`) should make the two alike (`T` = threads,
//! `GPU=1` for the GPU solver).
use bar_hinge::Solver;
fn main() {
    let threads: usize = std::env::var("T")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(1);
    // GPU=1: the GPU solver on the first adapter instead (batches of 100 steps).
    let gpu = std::env::var("GPU").is_ok_and(|v| v == "1");
    let ctx = gpu.then(|| gpu_solver::GpuContext::new().expect("a GPU adapter"));
    if let Some(c) = &ctx {
        println!("adapter: {}", c.info.name);
    }
    for n in [4225usize, 16641, 66049, 263169] {
        for shuffled in [false, true] {
            let mut m = bench::patterns::miura_with_nodes(n);
            if shuffled {
                bench::patterns::shuffle(&mut m.pattern, 7);
            }
            let mesh =
                crease_mesh::build_mesh(&m.pattern, &crease_mesh::MeshOptions::for_fold(), "m")
                    .unwrap();
            let model = bar_hinge::Model::new(&mesh, &Default::default()).unwrap();
            let nodes = model.nodes();
            let params = bar_hinge::Params::DEFAULT;
            let mut step: Box<dyn FnMut(u64)> = match &ctx {
                Some(c) => {
                    let mut g =
                        gpu_solver::GpuSolver::new(&c.device, &c.queue, model, params).unwrap();
                    g.set_batch(100);
                    Box::new(move |k| g.step(k).unwrap())
                }
                None => {
                    let mut s = bar_hinge::CpuSolver::new(model, params)
                        .unwrap()
                        .with_threads(threads);
                    Box::new(move |k| s.step(k).unwrap())
                }
            };
            step(20);
            let steps = (4_000_000 / nodes).max(10) as u64;
            let dt = bench::best_of(3, || step(steps));
            println!(
                "{nodes} nodes, shuffled {shuffled}: {:.0} steps/s, {:.1} ns/node-step",
                steps as f64 / dt,
                dt * 1e9 / (steps as f64 * nodes as f64)
            );
        }
    }
}
