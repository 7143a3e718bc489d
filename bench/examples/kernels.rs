//! GPU time of each kernel (timestamp queries, `GpuSolver::kernel_times`) on Miura-ori of
//! several sizes, with the bytes each moves and the bandwidth that makes: where a step's time
//! goes on a card. `SIZES` = node counts (default 1000,10000,100000,1000000).
use bar_hinge::Solver;
fn main() {
    let ctx = gpu_solver::GpuContext::new().expect("a GPU adapter");
    println!("adapter: {} ({:?})", ctx.info.name, ctx.info.backend);
    let sizes: Vec<usize> = std::env::var("SIZES")
        .unwrap_or_else(|_| "1000,10000,100000,1000000".into())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    println!("| nodes | elements µs | GB/s | nodes µs | GB/s | step µs (both) |");
    println!("| ---: | ---: | ---: | ---: | ---: | ---: |");
    for n in sizes {
        let m = bench::patterns::miura_with_nodes(n);
        let mesh = crease_mesh::build_mesh(&m.pattern, &crease_mesh::MeshOptions::for_fold(), "m")
            .unwrap();
        let model = bar_hinge::Model::new(&mesh, &Default::default()).unwrap();
        let nodes = model.nodes();
        let mut g = match gpu_solver::GpuSolver::new(
            &ctx.device,
            &ctx.queue,
            model,
            bar_hinge::Params::DEFAULT,
        ) {
            Ok(g) => g,
            Err(e) => {
                println!("| {nodes} | skipped: {e} |");
                continue;
            }
        };
        g.step(200).unwrap();
        // Enough dispatches for about a tenth of a second at 1 ns per node-dispatch.
        let k = (100_000_000 / nodes).clamp(5, 2000) as u32;
        let Some(t) = g.kernel_times(k).unwrap() else {
            println!("the device has no timestamp queries");
            return;
        };
        println!(
            "| {nodes} | {:.1} | {:.0} | {:.1} | {:.0} | {:.1} |",
            t.elements_ns / 1e3,
            t.elements_gb_per_s(),
            t.nodes_ns / 1e3,
            t.nodes_gb_per_s(),
            (t.elements_ns + t.nodes_ns) / 1e3
        );
    }
}
