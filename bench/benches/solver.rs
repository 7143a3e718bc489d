//! Scaling benchmarks (the paper's Figure 9 for our solvers), convergence, and import + mesh.
//!
//! Sizes: `ORIGAMI_BENCH_SIZES` (comma-separated node counts, default `100,1000,10000,100000`;
//! a bigger machine can add `1000000`). Every size is an n×n Miura-ori with exact targets
//! (`bench::patterns::miura_with_nodes`), plus the waterbomb grid for the CPU.
//! `cargo run -p bench --bin report` turns the results into BENCHMARKS.md.

use bar_hinge::Solver;
use bar_hinge::{
    Convergence, CpuSolver, ImplicitOptions, ImplicitSolver, Model, ModelOptions, Params,
};
use bench::patterns::{miura, miura_with_nodes, shuffle, waterbomb};
use crease_mesh::{build_mesh, MeshOptions};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::path::Path;
use std::time::{Duration, Instant};

fn sizes() -> Vec<usize> {
    std::env::var("ORIGAMI_BENCH_SIZES")
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![100, 1000, 10_000, 100_000])
}

/// Where criterion writes its results (`CRITERION_HOME`, as criterion reads it, else the
/// workspace's `target/criterion`): the notes beside them for `report` go there too.
fn criterion_home() -> std::path::PathBuf {
    std::env::var_os("CRITERION_HOME")
        .map(Into::into)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/criterion"))
}

fn model_of(cp: &fold_io::CreasePattern) -> Model {
    let mesh = build_mesh(cp, &MeshOptions::for_fold(), "generated").unwrap();
    Model::new(&mesh, &ModelOptions::default()).unwrap()
}

/// A solver warmed up 200 steps from flat (so every crease is working, none at rest).
fn warm_cpu(model: Model, threads: usize) -> CpuSolver {
    let mut s = CpuSolver::new(model, Params::DEFAULT)
        .unwrap()
        .with_threads(threads);
    s.step(200).unwrap();
    s
}

fn cpu_steps(c: &mut Criterion) {
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    for (pattern, make) in [
        (
            "miura",
            (|n: usize| miura_with_nodes(n).pattern) as fn(usize) -> fold_io::CreasePattern,
        ),
        ("waterbomb", |n: usize| {
            waterbomb(((n as f64 / 3.0).sqrt().round() as usize).max(1))
        }),
    ] {
        for threads in [1, all] {
            let mut g = c.benchmark_group(format!("cpu_step/{pattern}/threads={threads}"));
            g.sample_size(10)
                .warm_up_time(Duration::from_millis(500))
                .measurement_time(Duration::from_secs(2));
            for &n in &sizes() {
                let model = model_of(&make(n));
                let nodes = model.nodes();
                let mut s = warm_cpu(model, threads);
                // 100 steps per iteration, as `step` runs them (the parallel path keeps its
                // threads for the whole call); the report divides by 100.
                g.throughput(Throughput::Elements(nodes as u64 * 100));
                g.bench_with_input(BenchmarkId::from_parameter(nodes), &nodes, |b, _| {
                    b.iter(|| s.step(100).unwrap())
                });
            }
            g.finish();
        }
    }
}

/// Origami Simulator's mesh sizes from the side-by-side runs (8×8, 24×24 and 64×64
/// Miura-ori: 81, 625 and 4,225 nodes), on one thread and on all: `report` sets them against
/// the app's steps/s.
fn vs_origami_simulator(c: &mut Criterion) {
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    for threads in [1, all] {
        let mut g = c.benchmark_group(format!("vs_origami_simulator/threads={threads}"));
        g.sample_size(10)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(2));
        for nodes in [81, 625, 4225] {
            let model = model_of(&miura_with_nodes(nodes).pattern);
            assert_eq!(model.nodes(), nodes, "the app's mesh size");
            let mut s = warm_cpu(model, threads);
            g.throughput(Throughput::Elements(nodes as u64 * 100));
            g.bench_with_input(BenchmarkId::from_parameter(nodes), &nodes, |b, _| {
                b.iter(|| s.step(100).unwrap())
            });
        }
        g.finish();
    }
}

/// The same Miura-ori in grid order and with its vertices and edges shuffled
/// (`patterns::shuffle`), CPU solver on one thread and on all: the solvers renumber a
/// scattered input (`bar_hinge::order`), so the two should run alike.
fn input_order(c: &mut Criterion) {
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    for threads in [1, all] {
        let mut g = c.benchmark_group(format!("input_order/threads={threads}"));
        g.sample_size(10)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(2));
        for nodes in [4225, 66049] {
            for order in ["grid", "shuffled"] {
                let mut m = miura_with_nodes(nodes);
                if order == "shuffled" {
                    shuffle(&mut m.pattern, 7);
                }
                let model = model_of(&m.pattern);
                assert_eq!(model.nodes(), nodes);
                let mut s = warm_cpu(model, threads);
                g.throughput(Throughput::Elements(nodes as u64 * 100));
                g.bench_with_input(BenchmarkId::new(order, nodes), &nodes, |b, _| {
                    b.iter(|| s.step(100).unwrap())
                });
            }
        }
        g.finish();
    }
}

fn gpu_steps(c: &mut Criterion) {
    let ctx = match gpu_solver::GpuContext::new() {
        Ok(ctx) => ctx,
        Err(e) => {
            eprintln!("gpu benchmarks skipped: {e}");
            return;
        }
    };
    eprintln!(
        "gpu benchmarks on {} ({:?})",
        ctx.info.name, ctx.info.backend
    );
    let dir = criterion_home();
    let _ = std::fs::create_dir_all(&dir);
    let _ = std::fs::write(
        dir.join("gpu-adapter.txt"),
        format!(
            "{} ({:?}, {:?})",
            ctx.info.name, ctx.info.backend, ctx.info.device_type
        ),
    );
    // Built once for all K (a million-node mesh takes seconds).
    let models: Vec<Model> = sizes()
        .iter()
        .map(|&n| model_of(&miura_with_nodes(n).pattern))
        .collect();
    for k in [1u64, 100, 1000] {
        let mut g = c.benchmark_group(format!("gpu_step/K={k}"));
        g.sample_size(10)
            .warm_up_time(Duration::from_millis(300))
            .measurement_time(Duration::from_secs(2));
        for model in &models {
            let model = model.clone();
            let nodes = model.nodes();
            let mut s =
                match gpu_solver::GpuSolver::new(&ctx.device, &ctx.queue, model, Params::DEFAULT) {
                    Ok(s) => s,
                    // Too large for this adapter's buffer limits: say so and go on.
                    Err(e) => {
                        eprintln!("gpu_step/K={k}/{nodes}: skipped ({e})");
                        continue;
                    }
                };
            s.set_batch(k);
            s.step(200).unwrap();
            // Skip a combination whose one iteration would take over 3 s (a software adapter
            // at large N): criterion needs ten of them.
            let t0 = Instant::now();
            s.submit_steps(10);
            s.wait().unwrap();
            let per_step = t0.elapsed().as_secs_f64() / 10.0;
            if per_step * k as f64 > 3.0 {
                eprintln!(
                    "gpu_step/K={k}/{nodes}: skipped ({:.1} s per submission)",
                    per_step * k as f64
                );
                continue;
            }
            g.throughput(Throughput::Elements(nodes as u64 * k));
            g.bench_with_input(BenchmarkId::from_parameter(nodes), &nodes, |b, _| {
                b.iter(|| {
                    s.submit_steps(k);
                    s.wait().unwrap();
                })
            });
        }
        g.finish();
    }
}

/// The paper's stiff MERLIN comparison settings: EA = 1e5, k_facet = 1e4, k_fold = 0.1.
fn stiff_params() -> Params {
    Params::DEFAULT
        .with_axial_stiffness(1e5)
        .with_facet_stiffness(1e4)
        .with_fold_stiffness(0.1)
}

/// Time to converge from flat, for the exact 10×10 Miura-ori, at the defaults and at the
/// paper's stiff MERLIN comparison (EA = 1e5, k_facet = 1e4, k_fold = 0.1).
fn converge(c: &mut Criterion) {
    let m = miura(10, 10, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians());
    let model = model_of(&m.pattern);
    let stiff = stiff_params();
    let mut g = c.benchmark_group("converge/miura10x10");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(5));
    // The stiff run is capped at 300,000 steps (about 5 s here): the explicit method needs
    // about 150,000 for this model at these settings in the paper, and criterion needs ten runs.
    for (name, params, cap) in [
        ("defaults", Params::DEFAULT, 200_000),
        ("stiff", stiff, 300_000),
    ] {
        // Record the step count once (it is deterministic).
        let mut s = CpuSolver::new(model.clone(), params)
            .unwrap()
            .with_threads(1);
        let r = s
            .until_converged(&Convergence::DEFAULT.with_max_steps(cap))
            .unwrap();
        eprintln!(
            "converge/miura10x10/{name}: {} steps, converged {}",
            r.steps, r.converged
        );
        let dir = criterion_home();
        let _ = std::fs::create_dir_all(&dir);
        let steps = if r.converged {
            r.steps.to_string()
        } else {
            format!("> {} (not converged)", r.steps)
        };
        let _ = std::fs::write(dir.join(format!("converge-{name}.steps")), steps);
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut s = CpuSolver::new(model.clone(), params)
                    .unwrap()
                    .with_threads(1);
                s.until_converged(&Convergence::DEFAULT.with_max_steps(cap))
                    .unwrap()
            })
        });
    }
    g.finish();
}

/// The implicit solver (issue #14's targets): the stiff 10×10 Miura-ori from flat to 100 %
/// against 20,000 explicit steps of the same mesh; the time to equilibrium at the defaults,
/// implicit against explicit, per pattern; and the time of one Newton iteration (assembly,
/// factorisation or CG, line search) against the node count, direct and CG.
fn implicit(c: &mut Criterion) {
    let m = miura(10, 10, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians());
    let model = model_of(&m.pattern);
    let stiff = stiff_params();
    let mut g = c.benchmark_group("implicit/stiff_miura10x10");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("implicit_solve", |b| {
        b.iter(|| {
            let mut s =
                ImplicitSolver::new(model.clone(), stiff, ImplicitOptions::DEFAULT).unwrap();
            s.solve().unwrap().iterations
        })
    });
    g.bench_function("explicit_20000_steps", |b| {
        b.iter(|| {
            let mut s = CpuSolver::new(model.clone(), stiff).unwrap();
            s.step(20_000).unwrap();
        })
    });
    g.finish();

    // Time to equilibrium at the defaults: the explicit solver until converged (the CLI's
    // criterion), the implicit solver's whole solve.
    let shared = |rel: &str| {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../shared/patterns/origami-simulator")
            .join(rel);
        let cp = fold_io::read_file(&path, &Default::default()).unwrap();
        let mesh = crease_mesh::build_mesh(&cp, &crease_mesh::MeshOptions::for_svg(), rel).unwrap();
        Model::new(&mesh, &ModelOptions::default()).unwrap()
    };
    let cases: Vec<(String, Model, f32)> = vec![
        (
            "miura6x6".into(),
            model_of(&miura(6, 6, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians()).pattern),
            100.0,
        ),
        ("miura10x10".into(), model.clone(), 100.0),
        (
            "simpleVertex".into(),
            shared("SimpleFolds/simpleVertex.svg"),
            50.0,
        ),
        ("birdBase".into(), shared("Bases/birdBase.svg"), 50.0),
        ("squareBase".into(), shared("Bases/squareBase.svg"), 50.0),
        (
            "huffmanWaterbomb".into(),
            shared("Tessellations/huffmanWaterbomb.svg"),
            50.0,
        ),
    ];
    let mut g = c.benchmark_group("implicit/to_equilibrium");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(2));
    for (name, model, percent) in &cases {
        let p = Params::DEFAULT.with_fold_percent(*percent);
        g.bench_function(BenchmarkId::new("explicit", name), |b| {
            b.iter(|| {
                let mut s = CpuSolver::new(model.clone(), p).unwrap();
                s.until_converged(&Convergence::DEFAULT).unwrap().steps
            })
        });
        g.bench_function(BenchmarkId::new("implicit", name), |b| {
            b.iter(|| {
                let mut s =
                    ImplicitSolver::new(model.clone(), p, ImplicitOptions::DEFAULT).unwrap();
                s.solve().unwrap().iterations
            })
        });
    }
    g.finish();

    // One Newton iteration against the node count: from the flat sheet (the equilibrium at
    // 0 %), the target moved to 1 % and back, alternately; one iteration each time
    // (assembly, the linear solve, the line search, the next assembly). Direct (sparse
    // Cholesky), conjugate gradients on the CPU (matrix-free) and on the GPU (where the
    // adapter has f64). The CG iterations per Newton iteration go to stderr.
    let mut g = c.benchmark_group("implicit/newton_iteration");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(2));
    let max: usize = std::env::var("IMPLICIT_MAX_NODES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(70_000);
    let ctx = gpu_solver::GpuContext::new().ok();
    for nodes in [1_000usize, 4_000, 16_000, 66_000, 263_000, 1_000_000] {
        if nodes > max {
            continue;
        }
        let model = model_of(&bench::patterns::miura_with_nodes(nodes).pattern);
        g.throughput(Throughput::Elements(model.nodes() as u64));
        for name in ["direct", "cg", "cg_gpu"] {
            // From flat, block-Jacobi CG needs about N^0.75 iterations (900 at 1,000 nodes,
            // 8,800 at 16,000): a Newton iteration takes seconds past these sizes; the cost
            // of one CG iteration up to a million nodes is `--example cg_scaling`'s.
            if (name == "cg" && nodes > 4_000) || (name == "cg_gpu" && nodes > 1_000) {
                continue;
            }
            let linear = match name {
                "direct" => bar_hinge::LinearSolver::Direct,
                _ => bar_hinge::LinearSolver::CG,
            };
            let o = ImplicitOptions::DEFAULT.with_linear(linear);
            let mut s = ImplicitSolver::new(model.clone(), Params::DEFAULT, o).unwrap();
            if name == "cg_gpu" {
                let Some(ctx) = &ctx else { continue };
                let cg = match gpu_solver::GpuCg::new(&ctx.device, &ctx.queue) {
                    Ok(cg) => cg,
                    Err(e) => {
                        eprintln!("cg_gpu skipped: {e}");
                        continue;
                    }
                };
                s = s.with_cg_backend(ctx.info.name.clone(), cg.into_backend());
            }
            let mut pct = 0.0f32;
            let mut one = |s: &mut ImplicitSolver| {
                pct = if pct == 0.0 { 1.0 } else { 0.0 };
                s.set_params(Params::DEFAULT.with_fold_percent(pct))
                    .unwrap();
                s.advance(1)
            };
            // A model too large for the device's buffers is skipped, saying why.
            if let Err(e) = one(&mut s) {
                eprintln!("{name} at {} nodes skipped: {e}", model.nodes());
                continue;
            }
            if !s.report().warnings.is_empty() {
                eprintln!(
                    "{name} at {} nodes: {:?}",
                    model.nodes(),
                    s.report().warnings
                );
                if s.report()
                    .warnings
                    .iter()
                    .any(|w| w.contains("backend failed"))
                {
                    continue;
                }
            }
            let before = (s.steps(), s.report().linear_iterations);
            g.bench_function(BenchmarkId::new(name, model.nodes()), |b| {
                b.iter(|| one(&mut s).unwrap())
            });
            let newton = s.steps() - before.0;
            if newton > 0 && name != "direct" {
                eprintln!(
                    "{name} at {} nodes: {:.0} CG iterations per Newton iteration",
                    model.nodes(),
                    (s.report().linear_iterations - before.1) as f64 / newton as f64
                );
            }
        }
    }
    g.finish();
}

/// A 5,000-line SVG: a 50×50 grid of squares with both diagonals (crossings everywhere).
fn grid_svg(n: usize) -> String {
    let mut s = String::from("<svg xmlns=\"http://www.w3.org/2000/svg\">\n");
    let size = 10.0 * n as f64;
    for i in 0..=n {
        let x = 10.0 * i as f64;
        s.push_str(&format!(
            "<line x1=\"{x}\" y1=\"0\" x2=\"{x}\" y2=\"{size}\" stroke=\"{}\"/>\n",
            if i == 0 || i == n { "#000" } else { "#f00" }
        ));
        s.push_str(&format!(
            "<line x1=\"0\" y1=\"{x}\" x2=\"{size}\" y2=\"{x}\" stroke=\"{}\"/>\n",
            if i == 0 || i == n { "#000" } else { "#00f" }
        ));
    }
    // Long diagonals across the whole sheet, every one crossing hundreds of grid lines.
    let mut k = 0;
    while 2 * (n + 1) + k < 5000 {
        let t = 10.0 * (k % (2 * n)) as f64 / 2.0 + 2.5;
        s.push_str(&format!(
            "<line x1=\"{t}\" y1=\"0\" x2=\"0\" y2=\"{t}\" stroke=\"#ff0\"/>\n"
        ));
        k += 1;
    }
    s.push_str("</svg>\n");
    s
}

fn import_and_mesh(c: &mut Criterion) {
    let shared =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/patterns/origami-simulator");
    let mut g = c.benchmark_group("mesh");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_secs(2));
    for rel in [
        "Tessellations/langHoneycomb.svg",
        "Tessellations/huffmanWaterbomb.svg",
        "Polygami/polygamiCross.svg",
        "Curved/Leafy_Opus_T-69.svg",
    ] {
        let path = shared.join(rel);
        let Ok(text) = std::fs::read_to_string(&path) else {
            eprintln!("mesh/{rel}: skipped, {} not found", path.display());
            continue;
        };
        let name = rel.rsplit('/').next().unwrap_or(rel).to_string();
        g.bench_function(name, |b| {
            b.iter(|| {
                let cp = fold_io::read_svg(&text, rel, &fold_io::SvgReadOptions::DEFAULT).unwrap();
                build_mesh(&cp, &MeshOptions::for_svg(), rel).unwrap()
            })
        });
    }
    let svg = grid_svg(50);
    g.bench_function("generated-5000-lines", |b| {
        b.iter(|| {
            let cp =
                fold_io::read_svg(&svg, "grid.svg", &fold_io::SvgReadOptions::DEFAULT).unwrap();
            build_mesh(
                &cp,
                &MeshOptions::for_svg()
                    .with_merge_tolerance(crease_mesh::Tolerance::Absolute(1e-6)),
                "grid.svg",
            )
            .unwrap()
        })
    });
    g.finish();
}

/// Contact's cost: the explicit step with and without contact at the app's 625 and 4,225
/// nodes (Miura-ori at 100 %, all threads; each solver folded 2,000 steps from flat first,
/// and every iteration the same 100 steps from that state, restored by `write_state`, so
/// that each sample times the same work); the same from a Miura-ori folded flat (169 and
/// 625 nodes, its layers within the thickness of each other: the implicit solver with
/// contact folds it first), with the narrowing margin and with the full one; and the broad
/// phase (`Contact::pairs` at the thickness, on the flat sheet of a Miura-ori, at the default
/// thickness and at one proportional to the mesh spacing) against the number of triangles up
/// to `CONTACT_MAX_TRIANGLES` (default 1,000,000).
fn contact(c: &mut Criterion) {
    use bar_hinge::contact::{Contact, ContactOptions};
    let mut g = c.benchmark_group("contact/explicit_step");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for nodes in [625, 4225] {
        for on in [false, true] {
            let model = model_of(&miura_with_nodes(nodes).pattern);
            let mut s = CpuSolver::new(model, Params::DEFAULT)
                .unwrap()
                .with_contact(on.then_some(ContactOptions::DEFAULT));
            s.step(2000).unwrap();
            let start = s.state().clone();
            g.throughput(Throughput::Elements(nodes as u64 * 100));
            let id = format!("{}/{nodes}", if on { "with" } else { "without" });
            g.bench_function(id, |b| {
                b.iter(|| {
                    s.write_state(&start).unwrap();
                    s.step(100).unwrap()
                })
            });
        }
    }
    g.finish();
    // The same on a sheet folded flat: the exact Miura-ori folding flat (γ = 90°), folded to
    // 100 % by the implicit solver with contact, its layers stacked within the thickness of
    // each other, so that every step with contact takes the barrier's forces and limits.
    let mut g = c.benchmark_group("contact/explicit_step_flat");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for nodes in [169, 625] {
        let k = ((nodes as f64).sqrt().round() as usize) - 1;
        let pattern = miura(k, k, 1.0, 1.0, 60f64.to_radians(), 90f64.to_radians());
        let model = model_of(&pattern.pattern);
        let mut flat = ImplicitSolver::new(
            model.clone(),
            Params::DEFAULT,
            ImplicitOptions::DEFAULT.with_contact(Some(ContactOptions::DEFAULT)),
        )
        .unwrap();
        assert!(flat.solve().unwrap().converged);
        let start = flat.read_state().unwrap();
        for (id, on, full) in [
            ("without", false, false),
            ("with", true, false),
            ("with_full_margin", true, true),
        ] {
            let mut s = CpuSolver::new(model.clone(), Params::DEFAULT)
                .unwrap()
                .with_contact(on.then_some(ContactOptions::DEFAULT))
                .with_full_contact_margin(full);
            g.throughput(Throughput::Elements(nodes as u64 * 100));
            g.bench_function(format!("{id}/{nodes}"), |b| {
                b.iter(|| {
                    s.write_state(&start).unwrap();
                    s.step(100).unwrap()
                })
            });
        }
    }
    g.finish();
    let max: usize = std::env::var("CONTACT_MAX_TRIANGLES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000);
    let mut g = c.benchmark_group("contact/broad_phase");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_secs(2));
    for triangles in [10_000, 100_000, 1_000_000]
        .into_iter()
        .filter(|&t| t <= max)
    {
        let model = model_of(&miura_with_nodes(triangles / 2).pattern);
        let tris = model.faces.len();
        let x: Vec<[f64; 3]> = model.rest.iter().map(|p| p.as_dvec3().to_array()).collect();
        // At the default thickness, and at a thickness that keeps its ratio to the mesh
        // spacing (the default's at 9,800 triangles): the work per triangle grows with
        // (h / spacing)² in the first, and stays flat in the second if the grid is linear.
        for (name, h) in [
            ("default_h", ContactOptions::DEFAULT_THICKNESS),
            (
                "h_per_spacing",
                ContactOptions::DEFAULT_THICKNESS * (9800.0 / tris as f64).sqrt(),
            ),
        ] {
            let options = ContactOptions::DEFAULT.with_thickness(h);
            let contact = Contact::new(&model, Contact::barrier_of(&options, 0.7));
            g.throughput(Throughput::Elements(tris as u64));
            g.bench_with_input(BenchmarkId::new(name, tris), &tris, |b, _| {
                b.iter(|| contact.pairs(&x, None, h).len())
            });
        }
    }
    g.finish();
    // The explicit solvers' own search (h plus the 4h margin), with h proportional to the
    // mesh spacing (the default's at 9,800 triangles: about 12 pairs per triangle at every
    // size): on the CPU, and on the GPU in compute shaders (gpu-solver's broad phase, where
    // the grid fits the device's bindings; the CPU's otherwise, which the printed search
    // counts show; a list the device cannot hold is printed and skipped).
    let ctx = gpu_solver::GpuContext::new().ok();
    let mut g = c.benchmark_group("contact/pair_search");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_secs(2));
    for triangles in [10_000, 100_000, 1_000_000]
        .into_iter()
        .filter(|&t| t <= max)
    {
        let model = model_of(&miura_with_nodes(triangles / 2).pattern);
        let tris = model.faces.len();
        let x: Vec<[f64; 3]> = model.rest.iter().map(|p| p.as_dvec3().to_array()).collect();
        let options = ContactOptions::DEFAULT
            .with_thickness(ContactOptions::DEFAULT_THICKNESS * (9800.0 / tris as f64).sqrt());
        let explicit = bar_hinge::contact::explicit::ExplicitContact::new(Contact::new(
            &model,
            Contact::barrier_of(&options, 0.7),
        ));
        let reach = explicit.search_reach();
        g.throughput(Throughput::Elements(tris as u64));
        g.bench_with_input(BenchmarkId::new("cpu", tris), &tris, |b, _| {
            b.iter(|| explicit.contact.pairs(&x, None, reach).len())
        });
        if let Some(ctx) = &ctx {
            let s =
                gpu_solver::GpuSolver::new(&ctx.device, &ctx.queue, model.clone(), Params::DEFAULT)
                    .unwrap()
                    .with_pair_search(gpu_solver::PairSearch::Gpu)
                    .with_contact(Some(options));
            let mut s = match s {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("{tris} triangles: not on this GPU: {e}");
                    continue;
                }
            };
            eprintln!(
                "{tris} triangles: {} pairs; searches (GPU, CPU) {:?}",
                s.find_contact_pairs().unwrap(),
                s.contact_searches()
            );
            g.bench_with_input(BenchmarkId::new("gpu", tris), &tris, |b, _| {
                b.iter(|| s.find_contact_pairs().unwrap())
            });
        }
    }
    g.finish();
}

/// One element Hessian, closed form against the gradient run on dual numbers (the
/// reference the closed forms are tested against), on a folded crease and a skewed face.
fn element_hessians(c: &mut Criterion) {
    use bar_hinge::implicit::elements::*;
    let tri = [[0.0, 0.0, 0.0], [1.0, 0.1, 0.2], [0.2, 0.9, -0.1]];
    let rest = [1.0, 1.1, 1.04];
    let quad = [
        [0.3, 1.0, 0.4],
        [0.5, -1.0, 0.2],
        [0.0, 0.0, 0.0],
        [1.0, 0.1, 0.0],
    ];
    let mut g = c.benchmark_group("element_hessians");
    g.bench_function("face/closed_form", |b| {
        b.iter(|| face_hessian(tri[0], tri[1], tri[2], rest, 0.3))
    });
    g.bench_function("face/dual_numbers", |b| {
        b.iter(|| hessian(tri, |p| Some(face_gradient(p[0], p[1], p[2], rest, 0.3))))
    });
    g.bench_function("crease/closed_form", |b| {
        b.iter(|| crease_hessian(quad, 0.8, 0.4, 0.0))
    });
    g.bench_function("crease/dual_numbers", |b| {
        b.iter(|| hessian(quad, |p| crease_gradient(p, 0.8, 0.4, 0.0).map(|r| r.0)))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    // No plots: BENCHMARKS.md's report draws its own (and criterion's need system fonts).
    config = Criterion::default().without_plots();
    targets = vs_origami_simulator, input_order, cpu_steps, gpu_steps, converge, implicit, element_hessians, import_and_mesh, contact
}
criterion_main!(benches);
