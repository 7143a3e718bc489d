//! The CPU reference solver: the paper's explicit step, gather-only, on sixteen-lane kernels
//! ([`crate::lanes`]) in the solver's own element order (the private `plan` module),
//! multi-threaded over nodes and their elements with rayon where the model is large enough to
//! pay for it. The public per-element functions below ([`crease_forces`], [`bar_force`],
//! [`face_forces`], [`node_force`]) are the scalar reference the step and the GPU kernels are
//! tested against.

use crate::lanes::{self, Loads, Scalar, L, V, W};
#[cfg(target_arch = "x86_64")]
use crate::lanes::{Avx2, Avx512};
use crate::math::f32x;
use crate::model::{CreaseKind, Model};
use crate::plan::{chunks, element_range, node_range, Plan, PlanCoefficients, BLOCK};
use crate::Params;
use glam::Vec3;

/// Guard below which a crease (length or wing height) is skipped for a step (model units).
pub const CREASE_GUARD: f32 = 1e-6;
/// Guard below which a face-angle term (a side at the corner) is skipped.
pub const FACE_GUARD: f32 = 1e-7;
/// Nodes per thread of a parallel step: a model runs [`CpuSolver::step`] on
/// `min(pool threads, nodes / PARALLEL_THRESHOLD)` threads of the solver's rayon pool (at least
/// one), each a range of whole sixteen-node chunks and the elements whose smallest node lies
/// in it, with spin barriers between the passes. Under twice this a model stays on one
/// thread, where the barriers would cost more than the work shared (measured on two cores:
/// two threads lose at 81 nodes, gain 1.2× at 144 and 1.4× at 256).
pub const PARALLEL_THRESHOLD: usize = 128;

/// Divergence: a node farther than this from the centre (model radii; the model starts
/// within 1).
pub const MAX_RADIUS: f32 = 100.0;
/// Divergence: a global error (mean bar strain) above this, in percent. Origami Simulator's
/// own runs stay below a few percent; 50 % means the mesh has blown apart.
pub const MAX_GLOBAL_ERROR_PERCENT: f32 = 50.0;

/// The divergence rule both solvers apply after each batch of steps: `Err(Diverged)` when a
/// position or velocity is not finite, a node is beyond [`MAX_RADIUS`], or the global error
/// (mean bar strain, percent) passes [`MAX_GLOBAL_ERROR_PERCENT`].
pub fn divergence(
    steps: u64,
    finite: bool,
    max_radius: f32,
    global_error_percent: f32,
    min_bar: f32,
) -> Result<(), SolverError> {
    let why = if !finite {
        "a position or velocity became NaN or infinite".to_string()
    } else if max_radius > MAX_RADIUS {
        format!("a node is {max_radius:.1e} model radii from the centre")
    } else if global_error_percent > MAX_GLOBAL_ERROR_PERCENT {
        format!("the bars are stretched by {global_error_percent:.0} % on average")
    } else {
        return Ok(());
    };
    Err(SolverError::Diverged {
        steps,
        why,
        min_bar,
    })
}

/// The solver's state: what a step reads and writes.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Node positions, model units.
    pub pos: Vec<Vec3>,
    /// Node velocities.
    pub vel: Vec<Vec3>,
    /// Unwrapped fold angle of each crease, radians.
    pub theta: Vec<f32>,
    /// Steps taken.
    pub steps: u64,
}

/// Which vector code runs the CPU step. Every choice computes the same IEEE operations, so
/// they give the same bits; they differ only in speed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Kernels {
    /// The widest the CPU has (detected at run time): AVX-512, else AVX2, else portable.
    #[default]
    Auto,
    /// AVX-512F: sixteen-lane gather instructions (x86-64 CPUs with AVX-512F).
    Avx512,
    /// AVX2: eight-lane gather instructions (x86-64 CPUs with AVX2).
    Avx2,
    /// Lane-by-lane loads and the compiler's baseline vector unit (SSE2 on x86-64, NEON on
    /// aarch64): runs anywhere.
    Portable,
}

impl Kernels {
    /// What runs on this CPU when `self` is asked for: a choice the CPU lacks falls back to
    /// the next narrower one, [`Kernels::Auto`] to the widest present.
    pub fn resolve(self) -> Kernels {
        #[cfg(target_arch = "x86_64")]
        {
            let avx512 = std::arch::is_x86_feature_detected!("avx512f");
            let avx2 = std::arch::is_x86_feature_detected!("avx2");
            match self {
                Kernels::Auto | Kernels::Avx512 if avx512 => Kernels::Avx512,
                Kernels::Auto | Kernels::Avx512 | Kernels::Avx2 if avx2 => Kernels::Avx2,
                _ => Kernels::Portable,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Kernels::Portable
    }
}

/// Why stepping stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// Positions or velocities became NaN or infinite, a node flew off ([`MAX_RADIUS`]) or
    /// the bars stretched beyond [`MAX_GLOBAL_ERROR_PERCENT`]. Checked after every
    /// [`CpuSolver::step`] call.
    #[error("the simulation diverged after {steps} steps ({why}); lower the axial stiffness or the fold stiffness, raise the damping, or refine skinny triangles (smallest bar {min_bar:.3e} of the model radius)")]
    Diverged {
        /// Steps taken when it was detected.
        steps: u64,
        /// What was seen.
        why: String,
        /// The shortest bar, for the hint.
        min_bar: f32,
    },
    /// A parameter is out of its domain.
    #[error("invalid parameter: {0}")]
    BadParams(String),
    /// A node index is out of range.
    #[error("node {0} does not exist")]
    BadNode(usize),
    /// A state given to [`CpuSolver::set_state`] has other counts than the model.
    #[error("the state does not fit the model: {0}")]
    BadState(String),
}

/// Checks that `state` has one position and velocity per node and one θ per crease.
pub fn check_state(model: &Model, state: &State) -> Result<(), SolverError> {
    let (n, c) = (model.nodes(), model.creases.len());
    if state.pos.len() == n && state.vel.len() == n && state.theta.len() == c {
        return Ok(());
    }
    Err(SolverError::BadState(format!(
        "{} positions, {} velocities and {} fold angles for a model of {n} nodes and {c} creases",
        state.pos.len(),
        state.vel.len(),
        state.theta.len()
    )))
}

/// When [`CpuSolver::until_converged`] stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Convergence {
    /// Steps between checks. Default 100.
    pub check_every: u64,
    /// Give up after this many steps (not an error). Default 200,000.
    pub max_steps: u64,
    /// Converged when the largest node speed is below this (model radii per unit time)…
    /// Default 1e-4.
    pub max_speed: f32,
    /// …and the global error changed by less than this (percentage points) since the last
    /// check… Default 1e-4.
    pub max_error_change: f32,
    /// …for this many consecutive checks. Default 3.
    pub consecutive: u32,
}

impl Convergence {
    /// The defaults.
    pub const DEFAULT: Convergence = Convergence {
        check_every: 100,
        max_steps: 200_000,
        max_speed: 1e-4,
        max_error_change: 1e-4,
        consecutive: 3,
    };

    /// Sets the step budget.
    pub fn with_max_steps(mut self, n: u64) -> Self {
        self.max_steps = n;
        self
    }
}

impl Default for Convergence {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// What [`CpuSolver::until_converged`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConvergenceReport {
    /// Steps taken by this call.
    pub steps: u64,
    /// Whether the criterion was met (false: the step budget ran out first).
    pub converged: bool,
}

/// Energies of the current state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    /// Σ ½ m v².
    pub kinetic: f64,
    /// Σ ½ k (l − l0)² over bars.
    pub axial: f64,
    /// Σ ½ k (θ − θ_target)² over creases.
    pub crease: f64,
    /// Σ ½ k_face (α − α0)² over face angles.
    pub face: f64,
}

impl Energy {
    /// Kinetic plus potential.
    pub fn total(&self) -> f64 {
        self.kinetic + self.axial + self.crease + self.face
    }
}

/// Coefficients derived from the parameters, per element: what a step multiplies by.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Coefficients {
    /// Time step.
    pub dt: f32,
    /// Bar stiffness `EA / l0`.
    pub bar_k: Vec<f32>,
    /// Bar damping `2 ζ sqrt(k)`.
    pub bar_c: Vec<f32>,
    /// Crease stiffness `l0 · k_fold` or `l0 · k_facet` (or the edge's own).
    pub crease_k: Vec<f32>,
    /// Crease target × fold percent, radians.
    pub crease_target: Vec<f32>,
    /// Face stiffness.
    pub face_k: f32,
}

impl Coefficients {
    /// The coefficients of `model` at `p`.
    pub fn new(model: &Model, p: &Params) -> Coefficients {
        let factor = p.fold_percent / 100.0;
        Coefficients {
            dt: model.dt(p),
            bar_k: model
                .bar_rest
                .iter()
                .map(|&l| f32x::axial_stiffness(p.axial_stiffness, l))
                .collect(),
            bar_c: model
                .bar_rest
                .iter()
                .map(|&l| {
                    f32x::damping_coefficient(
                        p.damping,
                        f32x::axial_stiffness(p.axial_stiffness, l),
                    )
                })
                .collect(),
            crease_k: (0..model.creases.len())
                .map(|i| {
                    let k = model.crease_stiffness[i].unwrap_or(match model.crease_kind[i] {
                        CreaseKind::Fold => p.fold_stiffness,
                        CreaseKind::Facet => p.facet_stiffness,
                    });
                    model.crease_rest[i] * k
                })
                .collect(),
            crease_target: model.crease_target.iter().map(|&t| t * factor).collect(),
            face_k: p.face_stiffness,
        }
    }
}

/// The CPU solver.
pub struct CpuSolver {
    model: Model,
    params: Params,
    coef: Coefficients,
    state: State,
    fixed: Vec<bool>,
    pool: rayon::ThreadPool,
    /// The step's own element order and layout, and the coefficients in that order.
    plan: Plan,
    plan_coef: PlanCoefficients,
    // Per-step scratch: normal and force blocks, θ in plan order (padded to whole chunks),
    // positions, velocities and fixed flags in the plan's node order.
    normals: Vec<V>,
    forces: Vec<V>,
    theta: Vec<f32>,
    pos: Vec<Vec3>,
    vel: Vec<Vec3>,
    fixed_plan: Vec<bool>,
    kernels: Kernels,
    skipped_creases: u64,
}

/// A raw view of a slice shared by the threads of one parallel step. Within a pass every
/// thread writes only its own index range of the arrays that pass writes, and no thread reads
/// those arrays until the next barrier, so the views never alias a live write.
#[derive(Clone, Copy)]
struct Shared<T>(*mut T, usize);
unsafe impl<T> Send for Shared<T> {}
unsafe impl<T> Sync for Shared<T> {}

impl<T> Shared<T> {
    fn new(v: &mut [T]) -> Self {
        Shared(v.as_mut_ptr(), v.len())
    }
    /// Safety: nobody writes the slice until the caller's next barrier.
    unsafe fn all(&self) -> &[T] {
        std::slice::from_raw_parts(self.0, self.1)
    }
    /// Safety: `r` is this thread's own range, disjoint from every other thread's.
    #[allow(clippy::mut_from_ref)]
    unsafe fn part(&self, r: std::ops::Range<usize>) -> &mut [T] {
        debug_assert!(r.end <= self.1);
        std::slice::from_raw_parts_mut(self.0.add(r.start), r.len())
    }
}

/// A barrier that spins (then yields), so the threads of a parallel step stay awake between
/// its passes: waking a sleeping pool thread costs more than a small model's pass.
struct SpinBarrier {
    count: std::sync::atomic::AtomicUsize,
    generation: std::sync::atomic::AtomicUsize,
    n: usize,
}

impl SpinBarrier {
    fn new(n: usize) -> Self {
        SpinBarrier {
            count: 0.into(),
            generation: 0.into(),
            n,
        }
    }
    fn wait(&self) {
        use std::sync::atomic::Ordering::*;
        let g = self.generation.load(Acquire);
        if self.count.fetch_add(1, AcqRel) + 1 == self.n {
            self.count.store(0, Relaxed);
            self.generation.fetch_add(1, Release);
            return;
        }
        let mut spins = 0u32;
        while self.generation.load(Acquire) == g {
            spins += 1;
            if spins < 1 << 14 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
    }
}

/// One call of [`CpuSolver::steps_on`]: what every thread reads and writes.
struct StepJob<'a> {
    plan: &'a Plan,
    pc: &'a PlanCoefficients,
    dt: f32,
    face_k: f32,
    pos: Shared<Vec3>,
    vel: Shared<Vec3>,
    theta: Shared<f32>,
    normals: Shared<V>,
    forces: Shared<V>,
    fixed: &'a [bool],
    barrier: SpinBarrier,
    skipped: std::sync::atomic::AtomicU64,
    threads: usize,
    n: u64,
    kernels: Kernels,
}

/// `blocks` as the flat floats they are (see [`BLOCK`]).
#[inline(always)]
fn flat(blocks: &[V]) -> &[f32] {
    // SAFETY: `V` is `repr(C)`, three `L`s of `W` `f32` each with no padding.
    unsafe { std::slice::from_raw_parts(blocks.as_ptr().cast::<f32>(), blocks.len() * BLOCK) }
}

impl StepJob<'_> {
    /// Thread `t`'s part of the `n` steps on the solver's [`Kernels`] (resolved: the CPU has
    /// what they need).
    fn run(&self, t: usize) {
        match self.kernels {
            // SAFETY: `Kernels::resolve` chose these only where the CPU has them.
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx512 => unsafe { self.run_avx512(t) },
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx2 => unsafe { self.run_avx2(t) },
            // SAFETY: scalar loads are bounds-checked.
            _ => unsafe { self.run_lanes::<Scalar>(t) },
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn run_avx512(&self, t: usize) {
        // SAFETY: the CPU has AVX-512F (the caller's promise); the plan's indices are in
        // bounds.
        unsafe { self.run_lanes::<Avx512>(t) };
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(&self, t: usize) {
        // SAFETY: the CPU has AVX2 (the caller's promise); the plan's indices are in bounds.
        unsafe { self.run_lanes::<Avx2>(t) };
    }

    /// # Safety
    /// `G` may be used on this CPU.
    #[inline(always)]
    unsafe fn run_lanes<G: Loads>(&self, t: usize) {
        let (pl, threads) = (self.plan, self.threads);
        let nodes = node_range(self.fixed.len(), t, threads);
        let fr = element_range(&pl.face_key, nodes.clone(), t, threads);
        let cr = element_range(&pl.crease_key, nodes.clone(), t, threads);
        let br = element_range(&pl.bar_key, nodes.clone(), t, threads);
        let (fr, cr, br) = (
            fr.start / W..chunks(fr.end),
            cr.start / W..chunks(cr.end),
            br.start / W..chunks(br.end),
        );
        let mut skip = 0u64;
        for _ in 0..self.n {
            // Pass 1: faces (normals, face-angle forces) and bars; reads pos and vel.
            // SAFETY (all passes): see `Shared`; the passes are separated by barriers, and
            // each thread writes only the blocks of its own chunks and its own nodes.
            unsafe {
                let (p, v) = (self.pos.all(), self.vel.all());
                let out_n = self.normals.part(fr.clone());
                let out_f = self.forces.part(3 * fr.start..3 * fr.end);
                faces_pass::<G>(pl, self.face_k, p, fr.clone(), out_n, out_f);
                let out_b = self
                    .forces
                    .part(pl.bar_block + br.start..pl.bar_block + br.end);
                bars_pass::<G>(pl, self.pc, p, v, br.clone(), out_b);
            }
            self.barrier.wait();
            // Pass 2: creases; reads pos and normals.
            unsafe {
                let (p, nrm) = (self.pos.all(), flat(self.normals.all()));
                let th = self.theta.part(cr.start * W..cr.end * W);
                let out = self
                    .forces
                    .part(pl.crease_block + 4 * cr.start..pl.crease_block + 4 * cr.end);
                skip += creases_pass::<G>(pl, self.pc, p, nrm, cr.clone(), th, out);
            }
            self.barrier.wait();
            // Pass 3: nodes gather and integrate their own range; reads the forces.
            unsafe {
                let f = flat(self.forces.all());
                let (p, v) = (self.pos.part(nodes.clone()), self.vel.part(nodes.clone()));
                nodes_pass::<G>(pl, f, self.fixed, self.dt, nodes.clone(), p, v);
            }
            self.barrier.wait();
        }
        self.skipped
            .fetch_add(skip, std::sync::atomic::Ordering::Relaxed);
    }
}

/// Nodes `nodes` (from a multiple of [`W`]): each sums its forces (gather rows, in list order)
/// and integrates, `v += F Δt`, `p += v Δt`; fixed nodes get `v = 0`. `p` and `v` are the
/// range's own.
///
/// # Safety
/// `G` may be used on this CPU.
#[inline(always)]
unsafe fn nodes_pass<G: Loads>(
    pl: &Plan,
    f: &[f32],
    fixed: &[bool],
    dt: f32,
    nodes: std::ops::Range<usize>,
    p: &mut [Vec3],
    v: &mut [Vec3],
) {
    for start in nodes.clone().step_by(W) {
        let (row0, depth) = pl.gather_rows[start / W];
        let mut sum = V::ZERO;
        for row in &pl.gather[row0 as usize..(row0 + depth) as usize] {
            let mut at = [0u32; W];
            for l in 0..W {
                at[l] = row[l] & !Model::NEGATE;
            }
            // SAFETY: the plan's offsets are in bounds; `G` is usable (the caller's promise).
            let g = unsafe { G::flat(f, &at) };
            sum = sum
                + V {
                    x: g.x.flip_sign(row),
                    y: g.y.flip_sign(row),
                    z: g.z.flip_sign(row),
                };
        }
        for l in 0..(nodes.end - start).min(W) {
            let (i, k) = (start + l, start + l - nodes.start);
            if fixed[i] {
                v[k] = Vec3::ZERO;
                continue;
            }
            v[k] += sum.lane(l) * dt;
            p[k] += v[k] * dt;
        }
    }
}

/// Face chunks `fr`: normals into `out_n` (a block per chunk), face-angle forces into `out_f`
/// (three blocks per chunk).
///
/// # Safety
/// `G` may be used on this CPU.
#[inline(always)]
unsafe fn faces_pass<G: Loads>(
    pl: &Plan,
    face_k: f32,
    p: &[Vec3],
    fr: std::ops::Range<usize>,
    out_n: &mut [V],
    out_f: &mut [V],
) {
    let k = L::splat(face_k);
    for (o, q) in fr.enumerate() {
        let at = &pl.face_nodes[q];
        // SAFETY: node indices are in bounds; `G` is usable.
        let (a, b, c) = unsafe {
            (
                G::vec3s(p, &at[0]),
                G::vec3s(p, &at[1]),
                G::vec3s(p, &at[2]),
            )
        };
        let (n, f) = lanes::face_angle_forces(a, b, c, pl.face_rest[q], k, FACE_GUARD);
        out_n[o] = n;
        out_f[3 * o] = f[0];
        out_f[3 * o + 1] = f[1];
        out_f[3 * o + 2] = f[2];
    }
}

/// Bar chunks `br`: the force on each bar's first node, one block per chunk.
///
/// # Safety
/// `G` may be used on this CPU.
#[inline(always)]
unsafe fn bars_pass<G: Loads>(
    pl: &Plan,
    pc: &PlanCoefficients,
    p: &[Vec3],
    v: &[Vec3],
    br: std::ops::Range<usize>,
    out: &mut [V],
) {
    for (o, q) in br.enumerate() {
        let [i, j] = &pl.bar_nodes[q];
        // SAFETY: node indices are in bounds; `G` is usable.
        let (pi, pj, vi, vj) = unsafe {
            (
                G::vec3s(p, i),
                G::vec3s(p, j),
                G::vec3s(v, i),
                G::vec3s(v, j),
            )
        };
        out[o] = lanes::bar_force(pi, pj, vi, vj, pl.bar_rest[q], pc.bar_k[q], pc.bar_c[q]);
    }
}

/// Crease chunks `cr`: θ (plan order, whole chunks) updated in `th`, the forces on their four
/// nodes into `out` (four blocks per chunk). Returns how many were skipped by a guard.
///
/// # Safety
/// `G` may be used on this CPU.
#[inline(always)]
unsafe fn creases_pass<G: Loads>(
    pl: &Plan,
    pc: &PlanCoefficients,
    p: &[Vec3],
    normals: &[f32],
    cr: std::ops::Range<usize>,
    th: &mut [f32],
    out: &mut [V],
) -> u64 {
    let len = pl.crease_of.len();
    let mut skipped = 0;
    for (o, q) in cr.enumerate() {
        let at = &pl.crease_nodes[q];
        let nr = &pl.crease_normals[q];
        // SAFETY: node and normal offsets are in bounds; `G` is usable.
        let (nodes, n1, n2) = unsafe {
            (
                [
                    G::vec3s(p, &at[0]),
                    G::vec3s(p, &at[1]),
                    G::vec3s(p, &at[2]),
                    G::vec3s(p, &at[3]),
                ],
                G::flat(normals, &nr[0]),
                G::flat(normals, &nr[1]),
            )
        };
        let mut theta = L::splat(0.0);
        theta.0.copy_from_slice(&th[o * W..o * W + W]);
        let (new_theta, f, ok) = lanes::crease_forces(
            nodes,
            n1,
            n2,
            pc.crease_k[q],
            pc.crease_target[q],
            theta,
            CREASE_GUARD,
        );
        th[o * W..o * W + W].copy_from_slice(&new_theta.0);
        for (j, fj) in f.into_iter().enumerate() {
            out[4 * o + j] = fj;
        }
        skipped += ok.count_false((len - q * W).min(W));
    }
    skipped
}

impl CpuSolver {
    /// A solver at the model's starting state (velocities 0, θ as measured), on a rayon pool
    /// of its own with one thread per core (see [`CpuSolver::with_threads`]).
    pub fn new(model: Model, params: Params) -> Result<CpuSolver, SolverError> {
        params.validate().map_err(SolverError::BadParams)?;
        let coef = Coefficients::new(&model, &params);
        let n = model.nodes();
        let state = State {
            pos: model.rest.clone(),
            vel: vec![Vec3::ZERO; n],
            theta: model.initial_theta(params.fold_percent),
            steps: 0,
        };
        let plan = Plan::new(&model);
        Ok(CpuSolver {
            fixed: model.fixed.clone(),
            normals: vec![V::ZERO; plan.normal_blocks()],
            forces: plan.force_blocks(),
            theta: vec![0.0; chunks(model.creases.len()) * W],
            pos: vec![Vec3::ZERO; n],
            vel: vec![Vec3::ZERO; n],
            fixed_plan: plan
                .node_of
                .iter()
                .map(|&i| model.fixed[i as usize])
                .collect(),
            plan_coef: plan.coefficients(&coef),
            kernels: Kernels::Auto.resolve(),
            plan,
            model,
            params,
            coef,
            state,
            pool: rayon::ThreadPoolBuilder::new().build().map_err(|e| {
                SolverError::BadParams(format!("cannot start the solver's threads: {e}"))
            })?,
            skipped_creases: 0,
        })
    }

    /// Runs on a dedicated pool of `threads` threads (results are bit-identical for any
    /// count: every sum is gathered in the same order).
    pub fn with_threads(mut self, threads: usize) -> Self {
        if let Ok(pool) = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()
        {
            self.pool = pool;
        }
        self
    }

    /// Runs the step on `kernels` (resolved for this CPU, see [`Kernels::resolve`]). Default
    /// [`Kernels::Auto`]. All give the same bits; this is for checking that, and for timing
    /// them.
    pub fn with_kernels(mut self, kernels: Kernels) -> Self {
        self.kernels = kernels.resolve();
        self
    }

    /// The vector code the step runs on.
    pub fn kernels(&self) -> Kernels {
        self.kernels
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The parameters in force.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Replaces the state (e.g. to continue from a saved or GPU state); refused
    /// ([`SolverError::BadState`]) unless it has one position and velocity per node and one
    /// θ per crease.
    pub fn set_state(&mut self, state: State) -> Result<(), SolverError> {
        check_state(&self.model, &state)?;
        self.state = state;
        Ok(())
    }

    /// The coefficients in force.
    pub fn coefficients(&self) -> &Coefficients {
        &self.coef
    }

    /// The nodes held fixed now (the model's, plus any held or dragged).
    pub fn fixed(&self) -> &[bool] {
        &self.fixed
    }

    /// The time step in force.
    pub fn dt(&self) -> f32 {
        self.coef.dt
    }

    /// Crease-steps skipped by the guards (a collapsed crease is skipped for that step).
    pub fn skipped_creases(&self) -> u64 {
        self.skipped_creases
    }

    /// Changes the parameters between steps (targets, stiffnesses, damping and Δt follow).
    pub fn set_params(&mut self, params: Params) -> Result<(), SolverError> {
        params.validate().map_err(SolverError::BadParams)?;
        self.params = params;
        self.coef = Coefficients::new(&self.model, &params);
        self.plan_coef = self.plan.coefficients(&self.coef);
        Ok(())
    }

    /// Changes only the fold percent.
    pub fn set_fold_percent(&mut self, percent: f32) -> Result<(), SolverError> {
        let p = self.params.with_fold_percent(percent);
        self.set_params(p)
    }

    /// Holds a node fixed (velocity zero) or releases it. Nodes fixed by the model stay so.
    pub fn set_fixed(&mut self, node: usize, fixed: bool) -> Result<(), SolverError> {
        if node >= self.fixed.len() {
            return Err(SolverError::BadNode(node));
        }
        self.fixed[node] = fixed || self.model.fixed[node];
        self.fixed_plan[self.plan.node_at[node] as usize] = self.fixed[node];
        if self.fixed[node] {
            self.state.vel[node] = Vec3::ZERO;
        }
        Ok(())
    }

    /// Moves a node (dragging): it is held there, fixed, until [`Self::set_fixed`] releases it.
    pub fn drag_node(&mut self, node: usize, to: Vec3) -> Result<(), SolverError> {
        self.set_fixed(node, true)?;
        self.state.pos[node] = to;
        Ok(())
    }

    /// Takes `n` steps, then checks for divergence.
    pub fn step(&mut self, n: u64) -> Result<(), SolverError> {
        self.advance(n);
        self.check().map(|_| ())
    }

    /// `n` steps, on the pool when the model is large enough, unchecked.
    fn advance(&mut self, n: u64) {
        let threads = (self.model.nodes() / PARALLEL_THRESHOLD)
            .clamp(1, self.pool.current_num_threads().max(1));
        self.steps_on(n, threads);
    }

    /// The divergence check; returns the global error it measured on the way.
    fn check(&self) -> Result<f32, SolverError> {
        let finite = self
            .state
            .pos
            .iter()
            .zip(&self.state.vel)
            .all(|(p, v)| p.is_finite() && v.is_finite());
        let radius = self
            .state
            .pos
            .iter()
            .map(|p| p.length())
            .fold(0.0, f32::max);
        let error = if finite {
            self.global_error_percent()
        } else {
            0.0
        };
        divergence(
            self.state.steps,
            finite,
            radius,
            error,
            self.model.min_bar(),
        )
        .map(|()| error)
    }

    /// One explicit step: normals and face-angle forces per face → fold angles, crease
    /// geometry and crease forces per crease → bar forces per bar → per node, gather the
    /// forces, then `v += F Δt / m`, `p += v Δt`.
    pub fn step_once(&mut self) {
        self.steps_on(1, 1);
    }

    /// `n` steps on `threads` threads (1: the calling thread). Every pass computes each
    /// element and node exactly as the sequential step does, so the result does not depend
    /// on `threads`.
    fn steps_on(&mut self, n: u64, threads: usize) {
        // θ into plan order (the padding lanes past the last crease are computed and dropped:
        // whatever they hold).
        for (t, &i) in self.theta.iter_mut().zip(&self.plan.crease_of) {
            *t = self.state.theta[i as usize];
        }
        for ((p, v), &i) in self
            .pos
            .iter_mut()
            .zip(&mut self.vel)
            .zip(&self.plan.node_of)
        {
            *p = self.state.pos[i as usize];
            *v = self.state.vel[i as usize];
        }
        let job = StepJob {
            plan: &self.plan,
            pc: &self.plan_coef,
            dt: self.coef.dt,
            face_k: self.coef.face_k,
            pos: Shared::new(&mut self.pos),
            vel: Shared::new(&mut self.vel),
            theta: Shared::new(&mut self.theta),
            normals: Shared::new(&mut self.normals),
            forces: Shared::new(&mut self.forces),
            fixed: &self.fixed_plan,
            barrier: SpinBarrier::new(threads),
            skipped: std::sync::atomic::AtomicU64::new(0),
            threads,
            n,
            kernels: self.kernels,
        };
        if threads <= 1 {
            job.run(0);
        } else {
            self.pool.broadcast(|ctx| job.run(ctx.index()));
        }
        self.skipped_creases += job.skipped.into_inner();
        for (k, &i) in self.plan.crease_of.iter().enumerate() {
            self.state.theta[i as usize] = self.theta[k];
        }
        for ((p, v), &i) in self.pos.iter().zip(&self.vel).zip(&self.plan.node_of) {
            self.state.pos[i as usize] = *p;
            self.state.vel[i as usize] = *v;
        }
        self.state.steps += n;
    }

    /// Steps until the [`Convergence`] criterion holds or `max_steps` run out.
    pub fn until_converged(
        &mut self,
        crit: &Convergence,
    ) -> Result<ConvergenceReport, SolverError> {
        let start = self.state.steps;
        let mut calm = 0;
        let mut last_error = self.global_error_percent();
        while self.state.steps - start < crit.max_steps {
            let n = crit
                .check_every
                .min(crit.max_steps - (self.state.steps - start))
                .max(1);
            self.advance(n);
            let err = self.check()?;
            let speed = self
                .state
                .vel
                .iter()
                .map(|v| v.length())
                .fold(0.0, f32::max);
            if speed < crit.max_speed && (err - last_error).abs() < crit.max_error_change {
                calm += 1;
                if calm >= crit.consecutive {
                    return Ok(ConvergenceReport {
                        steps: self.state.steps - start,
                        converged: true,
                    });
                }
            } else {
                calm = 0;
            }
            last_error = err;
        }
        Ok(ConvergenceReport {
            steps: self.state.steps - start,
            converged: false,
        })
    }

    /// Per-node strain: the mean of |ε| = |l − l0| / l0 over the node's bars.
    pub fn node_strain(&self) -> Vec<f32> {
        node_strain(&self.model, &self.state.pos)
    }

    /// Global error: the mean node strain, in percent.
    pub fn global_error_percent(&self) -> f32 {
        let s = self.node_strain();
        100.0 * s.iter().sum::<f32>() / s.len().max(1) as f32
    }

    /// Energies of the current state (f64 sums).
    pub fn energy(&self) -> Energy {
        energy(&self.model, &self.coef, &self.state)
    }

    /// RMS difference, degrees, between each driven crease's θ and its target × percent.
    pub fn fold_angle_rms_error_deg(&self) -> f64 {
        let n = self.state.theta.len();
        if n == 0 {
            return 0.0;
        }
        let s: f64 = self
            .state
            .theta
            .iter()
            .zip(&self.coef.crease_target)
            .map(|(t, g)| ((t - g) as f64).powi(2))
            .sum();
        (s / n as f64).sqrt().to_degrees()
    }

    /// Positions in the input's units and frame.
    pub fn positions_in_input_units(&self) -> Vec<[f64; 3]> {
        self.state
            .pos
            .iter()
            .map(|p| self.model.to_input(*p))
            .collect()
    }
}

/// Crease `i`'s step: updates its unwrapped θ from the face normals and returns the forces
/// on its four nodes `[p1, p2, p3, p4]`, or `None` when a guard skips it this step (θ is
/// then left as it was if the crease has collapsed to under [`CREASE_GUARD`]).
#[inline]
pub fn crease_forces(
    m: &Model,
    pos: &[Vec3],
    normals: &[Vec3],
    i: usize,
    k: f32,
    target: f32,
    theta: &mut f32,
) -> Option<[Vec3; 4]> {
    let [f1, f2] = m.crease_faces[i];
    f32x::crease_step(
        m.creases[i].map(|x| pos[x as usize]),
        normals[f1 as usize],
        normals[f2 as usize],
        k,
        target,
        theta,
        CREASE_GUARD,
    )
}

/// Bar `b`'s axial plus damping force on its first node (the second takes the opposite).
#[inline]
pub fn bar_force(m: &Model, pos: &[Vec3], vel: &[Vec3], b: usize, k: f32, c: f32) -> Vec3 {
    let [i, j] = m.bars[b].map(|x| x as usize);
    f32x::axial_force(pos[i], pos[j], m.bar_rest[b], k) + f32x::damping_force(vel[i], vel[j], c)
}

/// Face `f`'s unit normal from the positions.
#[inline]
pub fn face_normal(m: &Model, pos: &[Vec3], f: usize) -> Vec3 {
    let [a, b, c] = m.faces[f];
    f32x::face_normal(pos[a as usize], pos[b as usize], pos[c as usize])
}

/// Face-angle forces of face `f` on its three nodes (see [`f32x::face_angle_forces`]).
#[inline]
pub fn face_forces(m: &Model, pos: &[Vec3], f: usize, k: f32) -> [Vec3; 3] {
    let [a, b, c] = m.faces[f].map(|x| pos[x as usize]);
    f32x::face_angle_forces(a, b, c, m.face_rest_angles[f], k, FACE_GUARD).1
}

/// Gathers node `i`'s total force from the element-force array (laid out as
/// [`Model::element_layout`] says), in [`Model::gather`] order.
#[inline]
pub fn node_force(m: &Model, i: usize, forces: &[Vec3]) -> Vec3 {
    let mut f = Vec3::ZERO;
    for &item in m.gather.of(i) {
        let v = forces[(item & !Model::NEGATE) as usize];
        // f − v as f + (−v), the sign flipped without a branch (the same IEEE result; the
        // flag is data-dependent and would mispredict).
        let sign = item & Model::NEGATE;
        let flip = |x: f32| f32::from_bits(x.to_bits() ^ sign);
        f += Vec3::new(flip(v.x), flip(v.y), flip(v.z));
    }
    f
}

/// Per-node strain of positions `pos`.
pub fn node_strain(m: &Model, pos: &[Vec3]) -> Vec<f32> {
    (0..m.nodes())
        .map(|i| {
            let list = m.node_bars.of(i);
            if list.is_empty() {
                return 0.0;
            }
            let s: f32 = list
                .iter()
                .map(|&item| {
                    let b = (item >> 1) as usize;
                    let [x, y] = m.bars[b];
                    let l = (pos[y as usize] - pos[x as usize]).length();
                    ((l - m.bar_rest[b]) / m.bar_rest[b]).abs()
                })
                .sum();
            s / list.len() as f32
        })
        .collect()
}

/// Energies of state `s` of model `m` with coefficients `c`.
pub fn energy(m: &Model, c: &Coefficients, s: &State) -> Energy {
    let mut e = Energy::default();
    for v in &s.vel {
        e.kinetic += 0.5 * v.length_squared() as f64;
    }
    for (b, &[i, j]) in m.bars.iter().enumerate() {
        e.axial += f32x::bar_energy(
            s.pos[i as usize],
            s.pos[j as usize],
            m.bar_rest[b],
            c.bar_k[b],
        ) as f64;
    }
    for (i, &th) in s.theta.iter().enumerate() {
        // θ of the current positions, on the branch of the last step's θ.
        let [p1, p2, p3, p4] = m.creases[i].map(|x| s.pos[x as usize]);
        let th = f32x::unwrap(f32x::fold_angle_of(p1, p2, p3, p4), th);
        let d = (th - c.crease_target[i]) as f64;
        e.crease += 0.5 * c.crease_k[i] as f64 * d * d;
    }
    for (f, idx) in m.faces.iter().enumerate() {
        let [a, b, cc] = idx.map(|x| s.pos[x as usize]);
        let ang = f32x::face_angles(a, b, cc);
        for (a, r) in ang.iter().zip(&m.face_rest_angles[f]) {
            let d = (a - r) as f64;
            e.face += 0.5 * c.face_k as f64 * d * d;
        }
    }
    e
}
