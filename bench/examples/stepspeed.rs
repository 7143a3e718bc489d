//! Quick timing of the CPU step on Miura-ori of several sizes, for profiling (`T` = threads,
//! default 1; `KERNELS` = avx512, avx512-gather, avx2, avx2-free, portable or timed, default
//! `Kernels::Auto`'s choice; `SIZES` = node counts, default 81,625,4225); the recorded
//! figures come from the criterion benchmarks.
use bar_hinge::Solver;
fn main() {
    let sizes: Vec<usize> = std::env::var("SIZES")
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![81, 625, 4225]);
    for n in sizes {
        let m = bench::patterns::miura_with_nodes(n);
        let mesh = crease_mesh::build_mesh(&m.pattern, &crease_mesh::MeshOptions::for_fold(), "m")
            .unwrap();
        let model = bar_hinge::Model::new(&mesh, &Default::default()).unwrap();
        let nodes = model.nodes();
        let mut s = bar_hinge::CpuSolver::new(model, bar_hinge::Params::DEFAULT)
            .unwrap()
            .with_threads(
                std::env::var("T")
                    .ok()
                    .and_then(|t| t.parse().ok())
                    .unwrap_or(1),
            )
            .with_kernels(match std::env::var("KERNELS").as_deref() {
                Ok("avx512") => bar_hinge::Kernels::Avx512,
                Ok("avx512-gather") => bar_hinge::Kernels::Avx512Gather,
                Ok("avx2") => bar_hinge::Kernels::Avx2,
                Ok("avx2-free") => bar_hinge::Kernels::Avx2Free,
                Ok("portable") => bar_hinge::Kernels::Portable,
                Ok("timed") => bar_hinge::Kernels::Timed,
                _ => bar_hinge::Kernels::Auto,
            });
        s.step(200).unwrap();
        let steps = (1_000_000 / nodes).max(100) as u64;
        let dt = bench::best_of(5, || s.step(steps).unwrap());
        println!(
            "{:?}, {nodes} nodes: {:.0} steps/s, {:.1} ns/node-step",
            s.kernels(),
            steps as f64 / dt,
            dt * 1e9 / (steps as f64 * nodes as f64)
        );
    }
}
