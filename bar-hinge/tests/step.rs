//! The solver's step (lane kernels, its own element order and force layout, threads, AVX2 or
//! portable loads) against the plainest reading of the method: the scalar functions of this
//! crate, one element at a time in mesh order, each node summing its forces in
//! `Model::gather` order. They must agree bit for bit: the fast step reorders where results
//! are stored, never the arithmetic.

use bar_hinge::math::f32x;
use bar_hinge::Solver;
use bar_hinge::{
    bar_force, crease_forces, node_force, Coefficients, CpuSolver, Kernels, Model, ModelOptions,
    Params, State, FACE_GUARD,
};
use crease_mesh::{build_mesh, MeshOptions};
use fold_io::{read_fold, FoldReadOptions};
use glam::Vec3;

/// An n×n grid of squares: interior verticals valleys, horizontals mountains (not flat
/// foldable: the step is pushed hard everywhere), quads split by the mesher into facet creases.
fn grid(n: usize) -> Model {
    grid_listed(n, 0)
}

/// The grid with its vertices listed in a scrambled order (`seed` 0: row by row).
fn grid_listed(n: usize, seed: u64) -> Model {
    let count = (n + 1) * (n + 1);
    let mut label: Vec<usize> = (0..count).collect();
    let mut x = seed;
    for i in (1..count).rev() {
        if seed == 0 {
            break;
        }
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        label.swap(i, (x % (i as u64 + 1)) as usize);
    }
    let id = |i: usize, j: usize| label[i * (n + 1) + j];
    let mut v = vec![String::new(); count];
    for i in 0..=n {
        for j in 0..=n {
            v[id(i, j)] = format!("[{j}, {i}]");
        }
    }
    let (mut e, mut a) = (Vec::new(), Vec::new());
    for i in 0..=n {
        for j in 0..n {
            e.push(format!("[{}, {}]", id(i, j), id(i, j + 1)));
            a.push(if i == 0 || i == n { "\"B\"" } else { "\"M\"" });
            e.push(format!("[{}, {}]", id(j, i), id(j + 1, i)));
            a.push(if i == 0 || i == n { "\"B\"" } else { "\"V\"" });
        }
    }
    let text = format!(
        r#"{{"vertices_coords": [{}], "edges_vertices": [{}], "edges_assignment": [{}]}}"#,
        v.join(","),
        e.join(","),
        a.join(",")
    );
    let cp = read_fold(&text, "grid.fold", &FoldReadOptions::DEFAULT).unwrap();
    let mesh = build_mesh(&cp, &MeshOptions::for_fold(), "grid.fold").unwrap();
    Model::new(&mesh, &ModelOptions::default()).unwrap()
}

/// `n` steps, element by element in mesh order.
fn reference_steps(m: &Model, c: &Coefficients, fixed: &[bool], s: &mut State, n: u64) {
    let (crease_base, bar_base, len) = m.element_layout();
    let mut forces = vec![Vec3::ZERO; len];
    let mut normals = vec![Vec3::ZERO; m.faces.len()];
    for _ in 0..n {
        for (f, idx) in m.faces.iter().enumerate() {
            let [a, b, cc] = idx.map(|x| s.pos[x as usize]);
            let (nf, ff) =
                f32x::face_angle_forces(a, b, cc, m.face_rest_angles[f], c.face_k, FACE_GUARD);
            normals[f] = nf;
            forces[3 * f..3 * f + 3].copy_from_slice(&ff);
        }
        for b in 0..m.bars.len() {
            forces[bar_base + b] = bar_force(m, &s.pos, &s.vel, b, c.bar_k[b], c.bar_c[b]);
        }
        for i in 0..m.creases.len() {
            let (k, t) = (c.crease_k[i], c.crease_target[i]);
            let f = crease_forces(m, &s.pos, &normals, i, k, t, &mut s.theta[i]);
            let slot = crease_base + 4 * i;
            forces[slot..slot + 4].copy_from_slice(&f.unwrap_or([Vec3::ZERO; 4]));
        }
        for (i, &held) in fixed.iter().enumerate() {
            if held {
                s.vel[i] = Vec3::ZERO;
                continue;
            }
            let f = node_force(m, i, &forces);
            s.vel[i] += f * c.dt;
            s.pos[i] += s.vel[i] * c.dt;
        }
    }
    s.steps += n;
}

fn bits(s: &State) -> (Vec<[u32; 3]>, Vec<[u32; 3]>, Vec<u32>) {
    let v = |x: &[Vec3]| x.iter().map(|p| p.to_array().map(f32::to_bits)).collect();
    (
        v(&s.pos),
        v(&s.vel),
        s.theta.iter().map(|t| t.to_bits()).collect(),
    )
}

/// A solver on `model` at 80 %, some nodes held, every node moving (so that damping, the
/// fixed-node rule and every lane of every chunk are exercised), next to its reference.
fn check(model: Model, threads: usize, kernels: Kernels, steps: u64) {
    let params = Params::DEFAULT.with_fold_percent(80.0);
    let mut s = CpuSolver::new(model, params)
        .unwrap()
        .with_threads(threads)
        .with_kernels(kernels);
    let n = s.model().nodes();
    let mut start = s.state().clone();
    for (i, v) in start.vel.iter_mut().enumerate() {
        let h = (i as f32 * 0.618_034).fract();
        *v = Vec3::new(h - 0.5, (h * 7.0).fract() - 0.5, (h * 13.0).fract() - 0.5) * 0.1;
    }
    s.write_state(&start.clone()).unwrap();
    for i in (0..n).step_by(37) {
        s.set_fixed(i, true).unwrap();
    }
    let mut want = s.state().clone();
    let (model, coef, fixed) = (
        s.model().clone(),
        s.coefficients().clone(),
        s.fixed().to_vec(),
    );
    // Two calls: the second starts from the state the first left (θ in and out of the
    // solver's own order).
    s.step(steps / 2).unwrap();
    s.step(steps - steps / 2).unwrap();
    reference_steps(&model, &coef, &fixed, &mut want, steps);
    assert_eq!(
        bits(s.state()),
        bits(&want),
        "{n} nodes, {threads} threads, {kernels:?} kernels"
    );
    assert_ne!(bits(&want), bits(&start), "the state moved");
}

#[test]
fn the_step_is_the_reference_step_bit_for_bit() {
    // 676 nodes: enough for three threads of the parallel step, so two and three threads
    // really split it.
    let big = grid(25);
    assert!(big.nodes() >= 3 * bar_hinge::PARALLEL_THRESHOLD);
    for threads in [1, 2, 3] {
        check(big.clone(), threads, Kernels::Auto, 300);
    }
    for kernels in every_kernel() {
        check(big.clone(), 2, kernels, 300);
    }
}

/// Every kernel set this CPU can run (the portable one always).
fn every_kernel() -> Vec<Kernels> {
    let mut k: Vec<Kernels> = [
        Kernels::Avx512,
        Kernels::Avx512Gather,
        Kernels::Avx2,
        Kernels::Avx2Free,
        Kernels::Portable,
    ]
    .iter()
    .map(|k| k.resolve())
    .collect();
    k.dedup();
    eprintln!("kernels on this CPU: {k:?}");
    let mut available = Kernels::available();
    assert_eq!(available[0], Kernels::Auto.resolve(), "Auto's choice first");
    available.sort_by_key(|a| k.iter().position(|b| b == a));
    assert_eq!(k, available, "every set, once");
    k
}

#[test]
fn the_kernel_trial_picks_a_set_this_cpu_has_and_leaves_the_state_as_it_was() {
    let m = grid(25);
    let s = CpuSolver::new(m.clone(), Params::DEFAULT).unwrap();
    assert!(
        Kernels::available().contains(&s.kernels()),
        "{:?}",
        s.kernels()
    );
    assert_eq!(s.steps(), 0, "the trial's steps are not the solver's");
    assert_eq!(s.skipped_creases(), 0);
    let start = State {
        pos: m.rest.clone(),
        vel: vec![Vec3::ZERO; m.nodes()],
        theta: m.initial_theta(Params::DEFAULT.fold_percent),
        steps: 0,
    };
    assert_eq!(
        bits(s.state()),
        bits(&start),
        "the state is the starting one"
    );
}

#[test]
fn a_scrambled_input_is_renumbered_inside_and_steps_the_same() {
    // The grid with its vertices shuffled: the solver numbers the nodes in fronts of its own
    // (bar_hinge::order), and every index in and out stays the model's.
    let m = grid_listed(25, 0x9e37_79b9);
    let order = bar_hinge::order::solver_order(m.nodes(), &m.bars);
    assert!(
        order.iter().enumerate().any(|(k, &i)| k != i as usize),
        "the scrambled grid must take the renumbered path"
    );
    for threads in [1, 2] {
        check(m.clone(), threads, Kernels::Auto, 300);
    }
    check(m, 1, Kernels::Portable, 300);
}

#[test]
fn tiny_models_fill_part_of_a_chunk() {
    // One and two squares: fewer faces, bars and creases than a chunk has lanes.
    for n in [1, 2] {
        for kernels in every_kernel() {
            check(grid(n), 1, kernels, 500);
        }
    }
}

#[test]
fn a_state_of_another_model_is_refused() {
    let mut s = CpuSolver::new(grid(2), Params::DEFAULT).unwrap();
    let good = s.state().clone();
    let mut bad = good.clone();
    bad.vel.pop();
    let e = s.write_state(&bad).unwrap_err().to_string();
    assert!(
        e.contains(&format!("{} velocities", good.vel.len() - 1)),
        "{e}"
    );
    let mut bad = good.clone();
    bad.theta.push(0.0);
    assert!(s.write_state(&bad).is_err());
    assert_eq!(s.state(), &good, "a refused state changes nothing");
    s.write_state(&good).unwrap();
}

#[test]
fn crease_targets_set_to_half_step_as_the_fold_percent_at_half() {
    // Targets t / 2 at 100 % and targets t at 50 % multiply to the same bits (t × 0.5 × 1 and
    // t × 0.5), so the two solvers must agree bit for bit.
    let m = grid(6);
    let mut a = CpuSolver::new(m.clone(), Params::DEFAULT).unwrap();
    let half: Vec<f32> = m.crease_target.iter().map(|t| t * 0.5).collect();
    a.set_crease_targets(&half).unwrap();
    let mut b = CpuSolver::new(m.clone(), Params::DEFAULT.with_fold_percent(50.0)).unwrap();
    b.write_state(a.state()).unwrap();
    a.step(300).unwrap();
    b.step(300).unwrap();
    assert_eq!(bits(a.state()), bits(b.state()));
    let err = a.set_crease_targets(&half[1..]).unwrap_err();
    assert!(err.to_string().contains("targets for"), "{err}");
    let mut nan = half.clone();
    nan[3] = f32::NAN;
    let err = a.set_crease_targets(&nan).unwrap_err();
    assert!(err.to_string().contains("crease 3"), "{err}");
}

#[test]
fn a_lopsided_split_between_threads_steps_the_same_bits() {
    // 676 nodes on three threads, the first given one chunk, the last two: against one
    // thread, bit for bit (and again after the split has moved toward the threads' speeds).
    let m = grid(25);
    let c = m.nodes().div_ceil(bar_hinge::lanes::W);
    let mut three = CpuSolver::new(m.clone(), Params::DEFAULT)
        .unwrap()
        .with_threads(3)
        .with_split(&[0, 1, c - 2, c])
        .unwrap();
    let mut one = CpuSolver::new(m, Params::DEFAULT).unwrap().with_threads(1);
    for _ in 0..3 {
        three.step(100).unwrap();
        one.step(100).unwrap();
        assert_eq!(bits(three.state()), bits(one.state()));
    }
    assert!(CpuSolver::new(grid(25), Params::DEFAULT)
        .unwrap()
        .with_split(&[0, 5, 3, c])
        .is_err());
}
