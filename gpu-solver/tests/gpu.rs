//! Every kernel against its CPU twin, on a real adapter (Mesa lavapipe in CI).
//! With no adapter these tests print why and pass, unless `ORIGAMI_REQUIRE_GPU=1`, where they
//! fail.

use bar_hinge::Solver;
use bar_hinge::{Coefficients, CpuSolver, Model, ModelOptions, Params, State};
use crease_mesh::{build_mesh, MeshOptions};
use glam::Vec3;
use gpu_solver::{GpuContext, GpuSolver};
use std::path::Path;

fn context() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(c) => {
            eprintln!(
                "adapter: {} ({:?}, {:?})",
                c.info.name, c.info.backend, c.info.device_type
            );
            Some(c)
        }
        Err(e) => {
            if std::env::var("ORIGAMI_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("ORIGAMI_REQUIRE_GPU=1 but {e}");
            }
            eprintln!("skipped: {e}");
            None
        }
    }
}

fn model(rel: &str) -> Model {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/patterns/origami-simulator")
        .join(rel);
    let cp = fold_io::read_file(&p, &Default::default()).unwrap_or_else(|e| panic!("{e}"));
    let mesh = build_mesh(&cp, &MeshOptions::for_svg(), rel).unwrap();
    Model::new(&mesh, &ModelOptions::default()).unwrap()
}

/// A random perturbed state: a partly folded pattern (400 CPU steps) plus noise on every
/// position and velocity, so every term of every kernel is exercised away from rest.
fn perturbed(m: &Model, params: Params) -> State {
    let mut s = CpuSolver::new(m.clone(), params).unwrap();
    s.step(400).unwrap();
    let mut st = s.state().clone();
    let mut x: u64 = 0x9e3779b97f4a7c15;
    let mut r = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 40) as f32 / (1u64 << 24) as f32 - 0.5
    };
    for p in st.pos.iter_mut() {
        *p += Vec3::new(r(), r(), r()) * 2e-3;
    }
    for v in st.vel.iter_mut() {
        *v += Vec3::new(r(), r(), r()) * 1e-2;
    }
    st
}

/// Largest |a − b| over an array, relative to the largest |b|: a difference of f32 rounding
/// (the GPU may fuse multiply-adds and its atan2 and sqrt are a few ulp off), which on
/// these sums of a few dozen terms stays near 1e-6; 1e-4 leaves room for cancellation in
/// l − l0 on strained bars while any wrong term or index shows up at order 1.
fn rel_diff(a: &[Vec3], b: &[Vec3]) -> f32 {
    let scale = b.iter().map(|v| v.length()).fold(0.0, f32::max).max(1e-30);
    a.iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).length())
        .fold(0.0, f32::max)
        / scale
}

const TOL: f32 = 1e-4;

#[test]
fn kernels_match_their_cpu_twins() {
    let Some(ctx) = context() else { return };
    for pattern in [
        "Origami/traditionalCrane.svg",
        "Tessellations/huffmanWaterbomb.svg",
    ] {
        let m = model(pattern);
        let params = Params::DEFAULT.with_fold_percent(70.0);
        let st = perturbed(&m, params);
        let mut g = GpuSolver::new(&ctx.device, &ctx.queue, m.clone(), params).unwrap();
        g.write_state(&st).unwrap();
        let coef = Coefficients::new(&m, &params);

        // elements: faces, creases (θ too), bars.
        let gpu = g.kernel_elements().unwrap();
        let normals: Vec<Vec3> = (0..m.faces.len())
            .map(|f| bar_hinge::face_normal(&m, &st.pos, f))
            .collect();
        let face: Vec<[Vec3; 3]> = (0..m.faces.len())
            .map(|f| bar_hinge::face_forces(&m, &st.pos, f, coef.face_k))
            .collect();
        let mut theta = st.theta.clone();
        let crease: Vec<[Vec3; 4]> = (0..m.creases.len())
            .map(|c| {
                bar_hinge::crease_forces(
                    &m,
                    &st.pos,
                    &normals,
                    c,
                    coef.crease_k[c],
                    coef.crease_target[c],
                    &mut theta[c],
                )
                .unwrap_or([Vec3::ZERO; 4])
            })
            .collect();
        let bar: Vec<Vec3> = (0..m.bars.len())
            .map(|b| bar_hinge::bar_force(&m, &st.pos, &st.vel, b, coef.bar_k[b], coef.bar_c[b]))
            .collect();
        let flat3 = |v: &[[Vec3; 3]]| v.iter().flatten().copied().collect::<Vec<_>>();
        let flat4 = |v: &[[Vec3; 4]]| v.iter().flatten().copied().collect::<Vec<_>>();
        let d = rel_diff(&flat3(&gpu.face), &flat3(&face));
        assert!(d < TOL, "{pattern}: face kernel off by {d:e}");
        let d = rel_diff(&flat4(&gpu.crease), &flat4(&crease));
        assert!(d < TOL, "{pattern}: crease kernel off by {d:e}");
        let d = rel_diff(&gpu.bar, &bar);
        assert!(d < TOL, "{pattern}: bar kernel off by {d:e}");
        let dt = gpu
            .theta
            .iter()
            .zip(&theta)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(dt < 1e-4, "{pattern}: θ off by {dt} rad");

        // nodes: gather the GPU's own element forces on the CPU and integrate.
        let (pos, vel) = g.kernel_nodes().unwrap();
        let dtime = coef.dt;
        let mut want_p = st.pos.clone();
        let mut want_v = st.vel.clone();
        for i in 0..m.nodes() {
            let f = bar_hinge::node_force(&m, i, &gpu.all);
            want_v[i] += f * dtime;
            want_p[i] += want_v[i] * dtime;
        }
        let d = rel_diff(&vel, &want_v);
        assert!(d < TOL, "{pattern}: node kernel velocities off by {d:e}");
        let dp = pos
            .iter()
            .zip(&want_p)
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0, f32::max);
        assert!(dp < 1e-6, "{pattern}: node kernel positions off by {dp:e}");
    }
}

#[test]
fn reductions_match_the_cpu() {
    let Some(ctx) = context() else { return };
    let m = model("Tessellations/huffmanWaterbomb.svg");
    let params = Params::DEFAULT;
    let st = perturbed(&m, params);
    let mut g = GpuSolver::new(&ctx.device, &ctx.queue, m.clone(), params).unwrap();
    g.write_state(&st).unwrap();
    let s = g.stats().unwrap();
    let strain = bar_hinge::node_strain(&m, &st.pos);
    let err = 100.0 * strain.iter().sum::<f32>() / strain.len() as f32;
    let ke: f64 = st.vel.iter().map(|v| 0.5 * v.length_squared() as f64).sum();
    let vmax = st.vel.iter().map(|v| v.length()).fold(0.0, f32::max);
    assert!(
        ((s.kinetic_energy - ke) / ke).abs() < 1e-5,
        "{} vs {ke}",
        s.kinetic_energy
    );
    assert!(
        ((s.global_error_percent - err) / err).abs() < 1e-4,
        "{} vs {err}",
        s.global_error_percent
    );
    assert!(((s.max_speed - vmax) / vmax).abs() < 1e-5);
    assert!(s.finite);
    let gs = g.node_strain().unwrap();
    let d = gs
        .iter()
        .zip(&strain)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(d < 1e-5, "per-node strain off by {d}");
}

#[test]
fn fixed_and_dragged_nodes_hold() {
    let Some(ctx) = context() else { return };
    let m = model("Bases/birdBase.svg");
    let mut g = GpuSolver::new(&ctx.device, &ctx.queue, m.clone(), Params::DEFAULT).unwrap();
    g.set_fixed(0, true).unwrap();
    let to = m.rest[1] + Vec3::new(0.0, 0.0, 0.3);
    g.drag_node(1, to).unwrap();
    g.step(500).unwrap();
    let s = g.read_state().unwrap();
    assert_eq!(s.pos[0], m.rest[0]);
    assert_eq!(s.pos[1], to);
    assert_eq!(s.vel[0], Vec3::ZERO);
    g.set_fixed(1, false).unwrap();
    g.step(10).unwrap();
    assert_ne!(
        g.read_state().unwrap().pos[1],
        to,
        "released, it moves again"
    );
    assert!(g.set_fixed(10_000, true).is_err());
}

/// The contents of a GPU buffer of `vec4<f32>`s.
fn read_vec4s(ctx: &GpuContext, buf: &wgpu::Buffer, n: usize) -> Vec<Vec3> {
    let size = (n * 16) as u64;
    let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(buf, 0, &staging, 0, size);
    ctx.queue.submit([enc.finish()]);
    staging.map_async(wgpu::MapMode::Read, .., |r| r.unwrap());
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .unwrap();
    let data = staging.get_mapped_range(..).unwrap().to_vec();
    bytemuck::cast_slice::<u8, [f32; 4]>(&data)
        .iter()
        .map(|v| Vec3::new(v[0], v[1], v[2]))
        .collect()
}

#[test]
fn a_renumbered_solver_speaks_model_indices() {
    let Some(ctx) = context() else { return };
    // Drawn in an order the solver renumbers (bar_hinge::order), so that every model index
    // in and out goes through the permutation: the kernel tests above cover this pattern
    // too.
    let m = model("Tessellations/huffmanWaterbomb.svg");
    let mut g = GpuSolver::new(&ctx.device, &ctx.queue, m.clone(), Params::DEFAULT).unwrap();
    let order = g.node_order().to_vec();
    assert!(
        order.iter().enumerate().any(|(k, &i)| k != i as usize),
        "huffmanWaterbomb.svg is expected to be renumbered"
    );
    let n = m.nodes();
    // The position buffer is in model order from the start, after steps and after a drag.
    assert_eq!(read_vec4s(&ctx, g.position_buffer(), n), m.rest);
    g.step(300).unwrap();
    let s = g.read_state().unwrap();
    assert_eq!(read_vec4s(&ctx, g.position_buffer(), n), s.pos);
    let node = order[n / 2] as usize;
    let to = s.pos[node] + Vec3::new(0.0, 0.0, 0.05);
    g.drag_node(node, to).unwrap();
    assert_eq!(read_vec4s(&ctx, g.position_buffer(), n)[node], to);
    g.step(100).unwrap();
    let s = g.read_state().unwrap();
    assert_eq!(s.pos[node], to, "the dragged node holds");
    assert_eq!(s.vel[node], Vec3::ZERO);
    // write_state takes model order: a state written and read back is the same state.
    let mut st = s.clone();
    st.pos.reverse();
    st.theta.reverse();
    g.write_state(&st).unwrap();
    let back = g.read_state().unwrap();
    assert_eq!((back.pos, back.theta), (st.pos.clone(), st.theta.clone()));
    assert_eq!(read_vec4s(&ctx, g.position_buffer(), n), st.pos);
    // A state of another model is refused, not half written.
    st.pos.pop();
    let e = g.write_state(&st).unwrap_err().to_string();
    assert!(e.contains(&format!("{} positions", n - 1)), "{e}");
}

/// A read started without waiting (the web page's) gives, once mapped, exactly the state and
/// stats that the blocking reads give, in model order on a renumbered model, at the step
/// count it was started at.
#[test]
fn a_pending_read_gives_the_blocking_reads_bits() {
    let Some(ctx) = context() else { return };
    let m = model("Tessellations/huffmanWaterbomb.svg");
    let mut g = GpuSolver::new(&ctx.device, &ctx.queue, m, Params::DEFAULT).unwrap();
    g.step(250).unwrap();
    let pending = g.start_read();
    // Native wgpu maps the buffer once polled: try_take polls without waiting, so this loop
    // ends after the GPU finishes (a bound keeps a broken map from hanging the test).
    let mut answer = None;
    for _ in 0..100_000 {
        answer = pending.try_take(&g);
        if answer.is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_micros(100));
    }
    let (state, stats) = answer.expect("mapped within 10 s").unwrap();
    assert_eq!(state.steps, 250);
    let want = g.read_state().unwrap();
    assert_eq!(
        (state.pos, state.vel, state.theta),
        (want.pos, want.vel, want.theta)
    );
    let s = g.stats().unwrap();
    assert_eq!(stats.global_error_percent, s.global_error_percent);
    assert_eq!(stats.kinetic_energy, s.kinetic_energy);
    assert_eq!(stats.max_radius, s.max_radius);
    assert!(stats.finite);
    g.check_stats(state.steps, &stats).unwrap();
}

/// A device on the first adapter with `limits` (None where there is no adapter).
fn device_with(
    limits: impl Fn(wgpu::Limits) -> wgpu::Limits,
) -> Option<(wgpu::Device, wgpu::Queue)> {
    context()?;
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
        .into_iter()
        .next()?;
    let wanted = limits(adapter.limits());
    pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        required_limits: wanted,
        ..Default::default()
    }))
    .ok()
}

#[test]
fn too_small_a_device_is_refused_with_the_reason() {
    let m = model("Tessellations/huffmanWaterbomb.svg");
    // Storage bindings of 16 KiB: its 800-odd triangles' forces (48 bytes each) do not fit.
    let Some((device, queue)) = device_with(|l| wgpu::Limits {
        max_storage_buffer_binding_size: 16 << 10,
        ..l
    }) else {
        return;
    };
    let e = GpuSolver::new(&device, &queue, m.clone(), Params::DEFAULT)
        .err()
        .expect("refused");
    let msg = e.to_string();
    assert!(matches!(e, gpu_solver::GpuError::TooLarge(_)), "{msg}");
    assert!(
        msg.contains("16384 bytes") && msg.contains("CPU solver"),
        "{msg}"
    );
    // WebGPU's default of 8 storage buffers per stage is enough; one fewer is refused.
    let Some((device, queue)) = device_with(|l| wgpu::Limits {
        max_storage_buffers_per_shader_stage: 8,
        ..l
    }) else {
        return;
    };
    let mut g = GpuSolver::new(&device, &queue, m.clone(), Params::DEFAULT).unwrap();
    g.step(10).unwrap();
    let Some((device, queue)) = device_with(|l| wgpu::Limits {
        max_storage_buffers_per_shader_stage: 7,
        ..l
    }) else {
        return;
    };
    let msg = GpuSolver::new(&device, &queue, m, Params::DEFAULT)
        .err()
        .expect("refused")
        .to_string();
    assert!(msg.contains("needs 8"), "{msg}");
}

#[test]
fn kernel_times_are_measured_and_leave_the_run_alone() {
    let Some(ctx) = context() else { return };
    let m = model("Tessellations/huffmanWaterbomb.svg");
    let mut g = GpuSolver::new(&ctx.device, &ctx.queue, m, Params::DEFAULT).unwrap();
    g.step(50).unwrap();
    let before = g.read_state().unwrap();
    let Some(t) = g.kernel_times(20).unwrap() else {
        assert!(
            !ctx.device
                .features()
                .contains(wgpu::Features::TIMESTAMP_QUERY),
            "a device with timestamps must time its kernels"
        );
        eprintln!("skipped: {} has no timestamp queries", ctx.info.name);
        return;
    };
    eprintln!("{t:?}");
    assert!(t.elements_ns > 0.0 && t.elements_ns.is_finite(), "{t:?}");
    assert!(t.nodes_ns > 0.0 && t.nodes_ns.is_finite(), "{t:?}");
    // 440 nodes: well over 100 kB each way, under 10 MB.
    for b in [t.elements_bytes, t.nodes_bytes] {
        assert!((100_000..10_000_000).contains(&b), "{t:?}");
    }
    assert_eq!(g.read_state().unwrap(), before, "the state is as it was");
    // And the run goes on exactly as an untimed one.
    let mut h =
        GpuSolver::new(&ctx.device, &ctx.queue, g.model().clone(), Params::DEFAULT).unwrap();
    h.step(50).unwrap();
    g.step(30).unwrap();
    h.step(30).unwrap();
    assert_eq!(g.read_state().unwrap(), h.read_state().unwrap());
}

#[test]
fn new_crease_targets_mid_run_step_as_on_the_cpu() {
    let Some(ctx) = context() else { return };
    let m = model("Bases/birdBase.svg");
    let p = Params::DEFAULT;
    let mut g = GpuSolver::new(&ctx.device, &ctx.queue, m.clone(), p).unwrap();
    let mut c = CpuSolver::new(m.clone(), p).unwrap();
    g.step(200).unwrap();
    c.step(200).unwrap();
    // Halfway through, the first half of the creases flat again and the rest reversed.
    let targets: Vec<f32> = m
        .crease_target
        .iter()
        .enumerate()
        .map(|(i, &t)| if i < m.creases.len() / 2 { 0.0 } else { -t })
        .collect();
    g.set_crease_targets(&targets).unwrap();
    c.set_crease_targets(&targets).unwrap();
    assert_eq!(g.model().crease_target, targets);
    // Both from the CPU's state, so only the steps after the change are compared.
    g.write_state(c.state()).unwrap();
    g.step(50).unwrap();
    c.step(50).unwrap();
    let (gs, cs) = (g.read_state().unwrap(), c.state().clone());
    let d = rel_diff(&gs.pos, &cs.pos);
    assert!(d < TOL, "positions differ by {d:e} of the largest");
    // The targets really changed what the step does.
    let mut same = CpuSolver::new(m.clone(), p).unwrap();
    same.step(200).unwrap();
    same.step(50).unwrap();
    assert!(rel_diff(&same.state().pos, &cs.pos) > 1e-4);
    assert!(g.set_crease_targets(&targets[1..]).is_err());
}

/// A Newton system of the Miura-ori with one triangle's corners fixed: folded to 30 % by the
/// implicit solver, its targets then moved to 70 %.
fn miura_newton_system() -> (bar_hinge::ElementSystem, Vec<f64>, f64) {
    let cp = fold_io::read_file(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../shared/patterns/origami-simulator/Tessellations/miura-ori.svg"),
        &Default::default(),
    )
    .unwrap();
    let mesh = build_mesh(&cp, &MeshOptions::for_svg(), "miura-ori.svg").unwrap();
    let first = mesh.triangles[0].to_vec();
    let o = ModelOptions {
        fixed: first,
        ..Default::default()
    };
    let m = Model::new(&mesh, &o).unwrap();
    let cg = bar_hinge::ImplicitOptions::DEFAULT.with_linear(bar_hinge::LinearSolver::CG);
    let mut a = bar_hinge::ImplicitSolver::new(
        m.clone(),
        Params::DEFAULT.with_fold_percent(30.0),
        cg.clone(),
    )
    .unwrap();
    a.solve().unwrap();
    let mut b =
        bar_hinge::ImplicitSolver::new(m, Params::DEFAULT.with_fold_percent(70.0), cg).unwrap();
    b.write_state(&a.read_state().unwrap()).unwrap();
    b.newton_system().expect("a CG solver has one")
}

#[test]
fn gpu_conjugate_gradients_equal_the_cpu_twin() {
    let Some(ctx) = context() else { return };
    let (sys, rhs, mu) = miura_newton_system();
    let mut gpu = match gpu_solver::GpuCg::new(&ctx.device, &ctx.queue) {
        Ok(g) => g,
        Err(e) => {
            // Only where the adapter has no f64 (GL, WebGPU); lavapipe's Vulkan has it.
            assert!(e.to_string().contains("SHADER_F64"), "{e}");
            if std::env::var("ORIGAMI_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("ORIGAMI_REQUIRE_GPU=1 but {e}");
            }
            return;
        }
    };
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(norm(&rhs) > 0.0);
    for (tolerance, max) in [(1e-10, 100_000), (0.0, 37)] {
        let s = bar_hinge::CgSettings {
            mu,
            tolerance,
            max_iterations: max,
        };
        let (mut x_cpu, mut x_gpu) = (rhs.clone(), rhs.clone());
        let rc = sys.solve_cg(&mut x_cpu, &s);
        let rg = gpu.solve(&sys, &mut x_gpu, &s).unwrap();
        eprintln!(
            "tolerance {tolerance:e}: CPU {rc:?}, GPU {rg:?} in {} submissions",
            gpu.submissions
        );
        let diff: Vec<f64> = x_cpu.iter().zip(&x_gpu).map(|(a, b)| a - b).collect();
        let rel = norm(&diff) / norm(&x_cpu);
        if tolerance > 0.0 {
            assert!(rc.converged && rg.converged, "{rc:?} {rg:?}");
            // The same iteration, its sums in another order: the counts agree within 2 %.
            let (a, b) = (rc.iterations as f64, rg.iterations as f64);
            assert!((a - b).abs() <= 0.02 * a + 2.0, "{a} against {b}");
            // Both within the residual 1e-10 times the condition number of the truth; each
            // other much closer than that.
            assert!(rel < 1e-6, "CPU and GPU solutions {rel:e} apart");
        } else {
            // A fixed count of 37 iterations: the same iterate to rounding (1e-10 covers
            // the rounding of 37 iterations at this system's condition number).
            assert_eq!((rc.iterations, rg.iterations), (37, 37));
            assert!(!rc.converged && !rg.converged);
            assert!(rel < 1e-10, "after 37 iterations {rel:e} apart");
            assert!((rc.relative_residual / rg.relative_residual - 1.0).abs() < 1e-8);
        }
    }
}

#[test]
fn the_implicit_solver_folds_the_same_with_its_conjugate_gradients_on_the_gpu() {
    let Some(ctx) = context() else { return };
    let Ok(gpu) = gpu_solver::GpuCg::new(&ctx.device, &ctx.queue) else {
        // No f64 on this adapter: the twin test above says so (and fails where required).
        return;
    };
    let m = model("Bases/birdBase.svg");
    let o = bar_hinge::ImplicitOptions::DEFAULT.with_linear(bar_hinge::LinearSolver::CG);
    let p = Params::DEFAULT.with_fold_percent(50.0);
    let mut cpu = bar_hinge::ImplicitSolver::new(m.clone(), p, o.clone()).unwrap();
    let mut on_gpu = bar_hinge::ImplicitSolver::new(m, p, o)
        .unwrap()
        .with_cg_backend(ctx.info.name.clone(), gpu.into_backend());
    assert_eq!(on_gpu.cg_backend(), Some(ctx.info.name.as_str()));
    let rc = cpu.solve().unwrap().clone();
    let rg = on_gpu.solve().unwrap().clone();
    assert!(rc.converged && rg.converged, "{rc:?}\n{rg:?}");
    assert!(rg.linear_iterations > 0);
    // Neither run fixes a vertex, so the sheets may sit a rigid motion apart (which μ
    // barely penalises): compare every distance between two nodes.
    let (a, b) = (cpu.positions(), on_gpu.positions());
    let dist = |x: &[[f64; 3]], i: usize, j: usize| {
        (0..3)
            .map(|k| (x[i][k] - x[j][k]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let mut d = 0.0f64;
    for i in 0..a.len() {
        for j in 0..i {
            d = d.max((dist(a, i, j) - dist(b, i, j)).abs());
        }
    }
    eprintln!(
        "birdBase 50 %: CPU {} Newton / {} CG iterations, GPU {} / {}, shapes {d:.1e} apart",
        rc.iterations, rc.linear_iterations, rg.iterations, rg.linear_iterations
    );
    // Both stop at a relative residual of 1e-8 on the same branch: within 1e-8 of the
    // model radius (1) of each other (measured on lavapipe: 7e-16).
    assert!(d < 1e-8, "{d:e}");
}

#[test]
fn gpu_conjugate_gradients_refuse_a_device_without_f64() {
    if context().is_none() {
        return;
    }
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
        .into_iter()
        .next()
        .unwrap();
    // A device opened without the feature, whatever the adapter has.
    let (device, queue) = pollster::block_on(adapter.request_device(&Default::default())).unwrap();
    let e = gpu_solver::GpuCg::new(&device, &queue)
        .err()
        .expect("refused");
    assert!(matches!(e, gpu_solver::GpuError::Unsupported(_)));
    let msg = e.to_string();
    assert!(
        msg.contains("SHADER_F64") && msg.contains("--solver cpu"),
        "{msg}"
    );
}

/// One step with contact from a flat-folded state with pairs inside the barrier, on the GPU
/// and on the CPU (bar-hinge's `contact::explicit`, the kernels' twin), from the same state.
/// Compared: each node's contact share of its velocity change over the step (the step with
/// contact less the same solver's step without), relative to the largest. (Near the
/// contact's equilibrium the two shares nearly cancel the other forces, so the net change is
/// a small difference, and not what the kernels are tested on.) The CPU
/// takes the barrier in f64 from f32 positions; the GPU in f32: its distances are off by
/// f32 rounding of the positions (about 1e-7 of the model size, 5e-5 of the barrier's
/// width h/2 at the default thickness), and the bar forces by the usual f32 cancellation
/// (1e-4 of the largest force, `TOL`); 1e-3 covers both, while a wrong sign, pair or node
/// slot shows up at order 1 (the share is asserted to be of the order of the other forces).
#[test]
fn contact_kernels_match_their_cpu_twin() {
    use bar_hinge::contact::ContactOptions;
    let Some(ctx) = context() else { return };
    let m = model("Bases/birdBase.svg");
    let p = Params::DEFAULT;
    let o = Some(ContactOptions::DEFAULT);
    let mut fold = CpuSolver::new(m.clone(), p).unwrap().with_contact(o);
    // Folded until some pair is inside the barrier (measured: from step 7,500).
    let within_h = |s: &CpuSolver| {
        let c = s.contact().unwrap();
        let h = c.contact.barrier.thickness;
        let x: Vec<[f64; 3]> = s
            .state()
            .pos
            .iter()
            .map(|v| v.as_dvec3().to_array())
            .collect();
        let pairs = c.contact.pairs(&x, None, h);
        c.contact.min_distance(&x, &pairs) < h
    };
    while !within_h(&fold) {
        assert!(fold.steps() < 20_000, "no pair came within h");
        fold.step(100).unwrap();
    }
    eprintln!("pairs within h from step {}", fold.steps());
    fold.step(200).unwrap();
    let start = fold.state().clone();

    let dv =
        |s: &State| -> Vec<Vec3> { s.vel.iter().zip(&start.vel).map(|(a, b)| *a - *b).collect() };
    let mut cpu = CpuSolver::new(m.clone(), p).unwrap().with_contact(o);
    cpu.write_state(&start).unwrap();
    cpu.step(1).unwrap();
    let mut gpu = GpuSolver::new(&ctx.device, &ctx.queue, m.clone(), p)
        .unwrap()
        .with_contact(o)
        .unwrap();
    gpu.write_state(&start).unwrap();
    gpu.step(1).unwrap();
    let mut free = CpuSolver::new(m.clone(), p).unwrap();
    free.write_state(&start).unwrap();
    free.step(1).unwrap();
    let (c, g, f) = (
        dv(cpu.state()),
        dv(&gpu.read_state().unwrap()),
        dv(free.state()),
    );
    let mut gpu_free = GpuSolver::new(&ctx.device, &ctx.queue, m.clone(), p).unwrap();
    gpu_free.write_state(&start).unwrap();
    gpu_free.step(1).unwrap();
    let gf = dv(&gpu_free.read_state().unwrap());
    // Each solver's contact share: its step with contact less its step without.
    let share =
        |a: &[Vec3], b: &[Vec3]| -> Vec<Vec3> { a.iter().zip(b).map(|(x, y)| *x - *y).collect() };
    let (sc, sg) = (share(&c, &f), share(&g, &gf));
    let d = rel_diff(&sg, &sc);
    eprintln!(
        "contact shares differ by {d:e} of the largest; steps without contact by {:e}",
        rel_diff(&gf, &f)
    );
    assert!(d < 1e-3, "contact shares differ by {d:e} of the largest");
    // Contact really acted: its share is of the order of the step's own forces.
    let largest = |v: &[Vec3]| v.iter().map(|x| x.length()).fold(0.0, f32::max);
    assert!(
        largest(&sc) > 0.1 * largest(&f),
        "contact's share is only {:e}",
        largest(&sc)
    );

    // The displacement limits: every node thrown at twice the thickness per step in some
    // direction, so that each is held to its pairs' gaps or to the step's cap. Compared:
    // the displacements, relative to the largest (f32 gaps against f64 ones, as above).
    let h = ContactOptions::DEFAULT.thickness as f32;
    let dt = cpu.dt();
    let mut thrown = start.clone();
    for (i, v) in thrown.vel.iter_mut().enumerate() {
        let a = i as f32 * 2.4;
        *v = Vec3::new(a.cos(), a.sin(), 0.5 - (i % 2) as f32) * (2.0 * h / dt);
    }
    let moved = |s: &State| -> Vec<Vec3> {
        s.pos
            .iter()
            .zip(&thrown.pos)
            .map(|(a, b)| *a - *b)
            .collect()
    };
    let mut cpu = CpuSolver::new(m.clone(), p).unwrap().with_contact(o);
    cpu.write_state(&thrown).unwrap();
    cpu.step(1).unwrap();
    let mut gpu = GpuSolver::new(&ctx.device, &ctx.queue, m.clone(), p)
        .unwrap()
        .with_pair_search(gpu_solver::PairSearch::Gpu)
        .with_contact(o)
        .unwrap();
    gpu.write_state(&thrown).unwrap();
    gpu.step(1).unwrap();
    let limited = cpu.contact().unwrap().limited;
    assert!(limited > m.nodes() / 2, "only {limited} nodes limited");
    let d = rel_diff(&moved(&gpu.read_state().unwrap()), &moved(cpu.state()));
    eprintln!("limited displacements differ by {d:e} of the largest");
    assert!(
        d < 1e-3,
        "limited displacements differ by {d:e} of the largest"
    );
    // Both found their pairs at the same state: the same list (the GPU's in f32: the eps
    // thresholds to f32 rounding).
    let (g, c) = (
        gpu.contact_pairs().unwrap(),
        cpu.contact().unwrap().pairs().to_vec(),
    );
    assert_eq!(kinds_and_nodes(&g), kinds_and_nodes(&c));
    for (a, b) in g.iter().zip(&c) {
        assert!((a.eps - b.eps).abs() <= 1e-6 * b.eps.abs(), "{a:?} {b:?}");
    }
}

fn kinds_and_nodes(
    p: &[bar_hinge::contact::Pair],
) -> Vec<(bar_hinge::contact::PairKind, [u32; 4])> {
    p.iter().map(|p| (p.kind, p.nodes)).collect()
}

/// The GPU's pair search (`broad.wgsl`) lists what bar-hinge's `Contact::pairs` lists at the
/// same positions, in the same order: every vertex–triangle and edge–edge pair within the
/// search reach (h plus the margin: 4h, at least `MIN_MARGIN`), neighbours on the flat sheet
/// left out. Folded states of three patterns (hundreds to thousands of pairs, layers within
/// h of each other): the crane and the Miura-ori at the default thickness, whose margin is
/// the floor; the bird base at 0.4 % of the radius, where the margin is 4h (at the default
/// its folded state lists only 82 pairs). The
/// GPU measures in f32: pairs within 1e-4 of the reach of the reach's boundary, or of h of
/// the rest exclusion's, may fall either way and are set aside (counted: under 1 %).
#[test]
fn gpu_pair_search_lists_the_cpu_pairs() {
    use bar_hinge::contact::{barrier, ContactOptions, PairKind};
    let Some(ctx) = context() else { return };
    for (name, steps, h) in [
        ("Bases/birdBase.svg", 8000, 0.004),
        (
            "Origami/traditionalCrane.svg",
            6000,
            ContactOptions::DEFAULT_THICKNESS,
        ),
        (
            "Tessellations/miura-ori.svg",
            4000,
            ContactOptions::DEFAULT_THICKNESS,
        ),
    ] {
        let o = Some(ContactOptions::DEFAULT.with_thickness(h));
        let m = model(name);
        // With the GPU solver's full margin, whose reach the lists below are compared at.
        let mut fold = CpuSolver::new(m.clone(), Params::DEFAULT)
            .unwrap()
            .with_contact(o)
            .with_full_contact_margin(true);
        fold.step(steps).unwrap();
        let state = fold.state().clone();
        let mut gpu = GpuSolver::new(&ctx.device, &ctx.queue, m.clone(), Params::DEFAULT)
            .unwrap()
            .with_pair_search(gpu_solver::PairSearch::Gpu)
            .with_contact(o)
            .unwrap();
        gpu.write_state(&state).unwrap();
        // The first look after the written state finds the pairs there.
        gpu.step(1).unwrap();
        assert_eq!(
            gpu.contact_searches(),
            (2, 0),
            "{name}: searched on the GPU"
        );
        let got = gpu.contact_pairs().unwrap();
        let c = fold.contact().unwrap();
        let x: Vec<[f64; 3]> = state.pos.iter().map(|v| v.as_dvec3().to_array()).collect();
        let rest: Vec<[f64; 3]> = m.rest.iter().map(|v| v.as_dvec3().to_array()).collect();
        let reach = c.search_reach();
        let want = c.contact.pairs(&x, None, reach);
        let at = |p: &bar_hinge::contact::Pair, x: &[[f64; 3]]| {
            barrier::pair_squared_distance(p.kind, &p.nodes.map(|i| x[i as usize])).sqrt()
        };
        let clear = |p: &&bar_hinge::contact::Pair| {
            (at(p, &x) - reach).abs() > 1e-4 * reach && (at(p, &rest) - h).abs() > 1e-4 * h
        };
        let (g, w): (Vec<_>, Vec<_>) = (
            got.iter().filter(clear).copied().collect(),
            want.iter().filter(clear).copied().collect(),
        );
        let set_aside = (got.len() - g.len()) + (want.len() - w.len());
        eprintln!(
            "{name}: {} pairs on the CPU, {} on the GPU, {set_aside} at a boundary",
            want.len(),
            got.len()
        );
        assert!(want.len() > 100, "{name}: only {} pairs", want.len());
        assert!(
            want.iter().any(|p| p.kind == PairKind::EdgeEdge)
                && want.iter().any(|p| p.kind == PairKind::VertexFace)
        );
        assert!(
            set_aside * 100 <= want.len(),
            "{name}: {set_aside} set aside"
        );
        assert_eq!(kinds_and_nodes(&g), kinds_and_nodes(&w), "{name}");
        for (a, b) in g.iter().zip(&w) {
            assert!(
                (a.eps - b.eps).abs() <= 1e-6 * b.eps.abs(),
                "{name}: {a:?} {b:?}"
            );
        }
    }
}

/// Contact turned off again gives the contact-free kernels' steps, bit for bit.
#[test]
fn contact_off_is_the_contact_free_step() {
    use bar_hinge::contact::ContactOptions;
    let Some(ctx) = context() else { return };
    let m = model("Bases/birdBase.svg");
    let p = Params::DEFAULT;
    let mut a = GpuSolver::new(&ctx.device, &ctx.queue, m.clone(), p).unwrap();
    let mut b = GpuSolver::new(&ctx.device, &ctx.queue, m, p)
        .unwrap()
        .with_contact(Some(ContactOptions::DEFAULT))
        .unwrap();
    b.step(10).unwrap();
    b.set_contact(None).unwrap();
    b.write_state(&a.read_state().unwrap()).unwrap();
    a.step(500).unwrap();
    b.step(500).unwrap();
    assert_eq!(a.read_state().unwrap(), b.read_state().unwrap());
}

/// A state whose triangles span more of the grid's cells than the GPU's search takes (a node
/// thrown 60 radii out: far from any fold) is searched on the CPU instead, and the list is
/// still bar-hinge's.
#[test]
fn a_pair_search_the_grid_cannot_take_runs_on_the_cpu() {
    use bar_hinge::contact::ContactOptions;
    let Some(ctx) = context() else { return };
    let m = model("Bases/birdBase.svg");
    let o = Some(ContactOptions::DEFAULT);
    let mut gpu = GpuSolver::new(&ctx.device, &ctx.queue, m.clone(), Params::DEFAULT)
        .unwrap()
        .with_pair_search(gpu_solver::PairSearch::Gpu)
        .with_contact(o)
        .unwrap();
    let mut state = gpu.read_state().unwrap();
    state.pos[0] = Vec3::splat(60.0);
    gpu.write_state(&state).unwrap();
    let n = gpu.find_contact_pairs().unwrap();
    assert_eq!(gpu.contact_searches(), (1, 1));
    let cpu = bar_hinge::contact::Contact::new(
        &m,
        bar_hinge::contact::Contact::barrier_of(&ContactOptions::DEFAULT, 0.7),
    );
    let reach = 5.0 * ContactOptions::DEFAULT.thickness;
    let x: Vec<[f64; 3]> = state.pos.iter().map(|v| v.as_dvec3().to_array()).collect();
    let want = cpu.pairs(&x, None, reach);
    assert_eq!(n, want.len());
    assert_eq!(gpu.contact_pairs().unwrap(), want);
}

/// A pair list the device's storage bindings cannot hold is refused with the reason (and
/// what to do), not a panic: `miura-ori.svg` folded, its 7,831 pairs' forces (64 bytes each)
/// against bindings of 256 KiB, with the search on either side.
#[test]
fn a_pair_list_too_large_for_the_device_is_refused_with_the_reason() {
    use bar_hinge::contact::ContactOptions;
    let m = model("Tessellations/miura-ori.svg");
    let o = Some(ContactOptions::DEFAULT);
    let mut fold = CpuSolver::new(m.clone(), Params::DEFAULT)
        .unwrap()
        .with_contact(o);
    fold.step(4000).unwrap();
    let Some((device, queue)) = device_with(|l| wgpu::Limits {
        max_storage_buffer_binding_size: 256 << 10,
        ..l
    }) else {
        return;
    };
    for search in [gpu_solver::PairSearch::Gpu, gpu_solver::PairSearch::Cpu] {
        let mut gpu = GpuSolver::new(&device, &queue, m.clone(), Params::DEFAULT)
            .unwrap()
            .with_pair_search(search)
            .with_contact(o)
            .unwrap();
        gpu.write_state(fold.state()).unwrap();
        let e = gpu.find_contact_pairs().expect_err("refused");
        let msg = e.to_string();
        assert!(matches!(e, gpu_solver::GpuError::TooLarge(_)), "{msg}");
        assert!(
            msg.contains("262144 bytes") && msg.contains("--thickness"),
            "{search:?}: {msg}"
        );
    }
}
