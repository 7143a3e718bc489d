//! CPU steps/s on crease pattern files given on the command line (`T` = threads, default
//! all): `cargo run --release -p bench --example files -- a.svg b.fold`.
use bar_hinge::Solver;
fn main() {
    let threads: Option<usize> = std::env::var("T").ok().and_then(|t| t.parse().ok());
    for f in std::env::args().skip(1) {
        let path = std::path::Path::new(&f);
        let cp = fold_io::read_file(path, &Default::default()).unwrap();
        let options = match fold_io::Format::of(path) {
            Some(fold_io::Format::Svg) => crease_mesh::MeshOptions::for_svg(),
            _ => crease_mesh::MeshOptions::for_fold(),
        };
        let mesh = crease_mesh::build_mesh(&cp, &options, &f).unwrap();
        let opts = bar_hinge::ModelOptions::default();
        let model = bar_hinge::Model::new(&mesh, &opts).unwrap();
        let nodes = model.nodes();
        let mut s = bar_hinge::CpuSolver::new(model, bar_hinge::Params::DEFAULT).unwrap();
        if let Some(t) = threads {
            s = s.with_threads(t);
        }
        s.step(100).unwrap();
        let steps = (2_000_000 / nodes).max(20) as u64;
        let dt = bench::best_of(3, || s.step(steps).unwrap());
        println!(
            "{}: {nodes} nodes, {:.0} steps/s, {:.1} ns/node-step",
            path.file_name().unwrap().to_string_lossy(),
            steps as f64 / dt,
            dt * 1e9 / (steps as f64 * nodes as f64)
        );
    }
}
