//! The CPU solver: the paper's explicit step, gather-only, on sixteen-lane kernels
//! ([`crate::lanes`]) in the solver's own element order (the private `plan` module),
//! multi-threaded over nodes and their elements (the private `step` module) where the model
//! is large enough to pay for it.

use crate::coefficients::Coefficients;
use crate::divergence::divergence;
use crate::error::SolverError;
use crate::kernels::Kernels;
use crate::lanes::{Line, W};
use crate::metrics::{self, Energy};
use crate::model::Model;
use crate::parallel::{Shared, SpinBarrier};
use crate::params::Params;
use crate::plan::{chunks, Plan, PlanCoefficients};
use crate::probe::Probe;
use crate::solver::Solver;
use crate::state::{check_state, State};
use crate::step::StepJob;
use glam::Vec3;

/// Nodes per thread of a parallel step: a model runs [`CpuSolver::step`] on
/// `min(pool threads, nodes / PARALLEL_THRESHOLD)` threads of the solver's rayon pool (at least
/// one), each a range of whole sixteen-node chunks and the elements whose smallest node lies
/// in it, with spin barriers between the passes. Under twice this a model stays on one
/// thread, where the barriers would cost more than the work shared (measured on two cores:
/// two threads lose at 81 nodes, gain 1.2× at 144 and 1.4× at 256).
pub const PARALLEL_THRESHOLD: usize = 128;

/// The solver's rayon pool, or none where no thread can be started (wasm32 in a browser
/// without wasm threads, where rayon's builder reports an error): then everything runs on
/// the calling thread (the same bits: results do not depend on the thread count).
struct Pool(Option<rayon::ThreadPool>);

impl Pool {
    /// `threads` threads (`None`: one per core).
    fn new(threads: Option<usize>) -> Pool {
        let b = rayon::ThreadPoolBuilder::new();
        let b = match threads {
            Some(t) => b.num_threads(t),
            None => b,
        };
        Pool(b.build().ok())
    }

    fn threads(&self) -> usize {
        self.0
            .as_ref()
            .map_or(1, |p| p.current_num_threads().max(1))
    }

    fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.0 {
            Some(p) => p.install(f),
            None => f(),
        }
    }

    /// `f` on this thread when `here`, else on the pool ([`Pool::install`]).
    fn install_unless<R: Send>(&self, here: bool, f: impl FnOnce() -> R + Send) -> R {
        if here {
            f()
        } else {
            self.install(f)
        }
    }

    /// Runs `f(t)` on every thread t of the pool (only `f(0)` without one).
    fn broadcast(&self, f: impl Fn(usize) + Sync) {
        match &self.0 {
            Some(p) => {
                p.broadcast(|ctx| f(ctx.index()));
            }
            None => f(0),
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
    pool: Pool,
    /// The step's own element order and layout, and the coefficients in that order.
    plan: Plan,
    plan_coef: PlanCoefficients,
    // Per-step scratch: normal and force blocks, θ in plan order (padded to whole chunks),
    // positions, velocities and fixed flags in the plan's node order. Positions and
    // velocities end with one padding element, which the lane loads may read past a node
    // (`crate::lanes::Loads`): never stepped, never read back.
    normals: Vec<Line>,
    forces: Vec<Line>,
    theta: Vec<f32>,
    pos: Vec<Vec3>,
    vel: Vec<Vec3>,
    fixed_plan: Vec<bool>,
    kernels: Kernels,
    skipped_creases: u64,
    /// Where the parallel step splits the nodes: chunk boundaries (threads + 1 of them),
    /// moved after each call toward the threads' measured speeds (empty: not yet split).
    split: Vec<usize>,
    /// Self-contact, when on ([`CpuSolver::with_contact`]).
    contact: Option<crate::contact::explicit::ExplicitContact>,
    /// Whether contact keeps the full search margin ([`CpuSolver::with_full_contact_margin`]).
    full_contact_margin: bool,
}

impl CpuSolver {
    /// A solver at the model's starting state (velocities 0, θ as measured), on a rayon pool
    /// of its own with one thread per core (see [`CpuSolver::with_threads`]).
    pub fn new(model: Model, params: Params) -> Result<CpuSolver, SolverError> {
        params.validate()?;
        let coef = Coefficients::new(&model, &params);
        let n = model.nodes();
        let state = State {
            pos: model.rest.clone(),
            vel: vec![Vec3::ZERO; n],
            theta: model.initial_theta(params.fold_percent),
            steps: 0,
        };
        let kernels = Kernels::Auto.resolve();
        let plan = Plan::new(&model, kernels.layout());
        Ok(CpuSolver {
            fixed: model.fixed.clone(),
            normals: plan.normal_lines(),
            forces: plan.force_lines(),
            theta: vec![0.0; chunks(model.creases.len()) * W],
            pos: vec![Vec3::ZERO; n + 1],
            vel: vec![Vec3::ZERO; n + 1],
            fixed_plan: plan
                .node_of
                .iter()
                .map(|&i| model.fixed[i as usize])
                .collect(),
            plan_coef: plan.coefficients(&coef),
            kernels,
            plan,
            model,
            params,
            coef,
            state,
            pool: Pool::new(None),
            skipped_creases: 0,
            split: Vec::new(),
            contact: None,
            full_contact_margin: false,
        })
    }

    /// Times a few single-thread steps of every kernel set the CPU has on this model, three
    /// rounds interleaved (the least time of each counts), and returns the quickest
    /// ([`Kernels::Auto`]'s choice unless another is at least 10 % quicker); the
    /// state is left as it was (every set computes the same bits, so the choice changes only
    /// the speed). About 3 ms for small models; one step a set and round for large ones,
    /// plus a rebuild of the plan at each switch between sets of different layouts.
    fn kernel_trial(&mut self) -> Kernels {
        let candidates = Kernels::available();
        if candidates.len() < 2 || self.model.nodes() == 0 {
            return candidates.first().copied().unwrap_or(Kernels::Portable);
        }
        let saved = (self.state.clone(), self.skipped_creases);
        let time = |s: &mut CpuSolver, k: Kernels, n: u64| {
            s.set_kernels(k);
            let t0 = std::time::Instant::now();
            s.steps_on(n, 1);
            t0.elapsed().as_secs_f64()
        };
        // Steps per sample: about 0.3 ms each, from one step of the first set (after one
        // untimed step, which faults the buffers in).
        time(self, candidates[0], 1);
        let one = time(self, candidates[0], 1).max(1e-7);
        let n = (3e-4 / one).clamp(1.0, 64.0) as u64;
        let rounds = if one > 0.01 { 1 } else { 3 };
        let mut best = vec![f64::INFINITY; candidates.len()];
        for _ in 0..rounds {
            for (b, &k) in best.iter_mut().zip(&candidates) {
                *b = b.min(time(self, k, n));
            }
        }
        (self.state, self.skipped_creases) = saved;
        // Auto's set unless another beats it by 10 %: a noisy host's samples must not move a
        // run off its usual kernels for a few percent.
        let fastest = (0..candidates.len())
            .min_by(|&a, &b| best[a].total_cmp(&best[b]))
            .unwrap_or(0);
        if best[fastest] < 0.9 * best[0] {
            candidates[fastest]
        } else {
            candidates[0]
        }
    }

    /// Runs on a dedicated pool of `threads` threads (results are bit-identical for any
    /// count: every sum is gathered in the same order).
    pub fn with_threads(mut self, threads: usize) -> Self {
        self.pool = Pool::new(Some(threads.max(1)));
        self
    }

    /// Starts the parallel step with this split of the nodes between its threads: chunk
    /// boundaries (chunks of [`crate::lanes::W`] nodes in the solver's own node order), the
    /// first 0, the last ⌈nodes / W⌉, increasing; one thread per range. After each call the
    /// split moves toward the threads' measured speeds, as it does from the default even
    /// split. Any split gives the same bits: this is for checking that, and for experiments.
    pub fn with_split(mut self, boundaries: &[usize]) -> Result<Self, SolverError> {
        let c = chunks(self.fixed_plan.len());
        let ok = boundaries.len() >= 2
            && boundaries[0] == 0
            && boundaries[boundaries.len() - 1] == c
            && boundaries.windows(2).all(|w| w[0] < w[1]);
        if !ok {
            return Err(SolverError::BadState(format!(
                "split {boundaries:?}: give increasing chunk boundaries from 0 to {c}"
            )));
        }
        self.split = boundaries.to_vec();
        Ok(self)
    }

    /// Runs the step on `kernels` (resolved for this CPU, see [`Kernels::resolve`];
    /// [`Kernels::Timed`] runs the timed trial on this model). Default [`Kernels::Auto`], by
    /// the CPU's features and vendor. All give the same bits; this is for checking that, and
    /// for timing them.
    pub fn with_kernels(mut self, kernels: Kernels) -> Self {
        let k = match kernels {
            Kernels::Timed => self.kernel_trial(),
            k => k,
        };
        self.set_kernels(k);
        self
    }

    /// Runs on `kernels` (resolved), storing forces and normals in their layout: the plan
    /// is rebuilt when the layout changes (same order, other offsets).
    fn set_kernels(&mut self, kernels: Kernels) {
        self.kernels = kernels.resolve();
        if self.plan.layout != self.kernels.layout() {
            self.plan = Plan::new(&self.model, self.kernels.layout());
            self.normals = self.plan.normal_lines();
            self.forces = self.plan.force_lines();
        }
    }

    /// The vector code the step runs on.
    pub fn kernels(&self) -> Kernels {
        self.kernels
    }

    /// The state (without a copy; [`Solver::read_state`] gives one).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The coefficients in force.
    pub fn coefficients(&self) -> &Coefficients {
        &self.coef
    }

    /// The nodes held fixed now (the model's, plus any held or dragged).
    pub fn fixed(&self) -> &[bool] {
        &self.fixed
    }

    /// Crease-steps skipped by the guards (a collapsed crease is skipped for that step).
    pub fn skipped_creases(&self) -> u64 {
        self.skipped_creases
    }

    /// Turns self-contact on ([`crate::contact`], [`crate::contact::explicit`]): every step
    /// adds the barrier's force and limits each node's displacement so that no layer passes
    /// through another. While no pair is within the thickness, steps run many at a time as
    /// without contact; otherwise one at a time. `None` turns it off.
    pub fn with_contact(mut self, options: Option<crate::contact::ContactOptions>) -> Self {
        self.set_contact(options);
        self
    }

    /// [`CpuSolver::with_contact`] in place.
    pub fn set_contact(&mut self, options: Option<crate::contact::ContactOptions>) {
        self.contact = options.map(|o| {
            let b = crate::contact::Contact::barrier_of(&o, self.params.fold_stiffness as f64);
            crate::contact::explicit::ExplicitContact::new(crate::contact::Contact::new(
                &self.model,
                b,
            ))
        });
    }

    /// With `on`, contact keeps the full search margin ([`crate::contact::explicit::MARGIN`]
    /// thicknesses, at least [`crate::contact::explicit::MIN_MARGIN`]) at every search, as
    /// the GPU solver does. By default (`false`) the margin narrows while the nodes move
    /// slowly (down to [`crate::contact::explicit::NARROW_MARGIN`] thicknesses: the module
    /// doc of [`crate::contact::explicit`]), which lists fewer pairs in a folded flat stack;
    /// no layer passes through another either way.
    pub fn with_full_contact_margin(mut self, on: bool) -> Self {
        self.full_contact_margin = on;
        self
    }

    /// The contact state, when contact is on.
    pub fn contact(&self) -> Option<&crate::contact::explicit::ExplicitContact> {
        self.contact.as_ref()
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
        self.limited_steps_on(n, threads, None);
    }

    /// [`CpuSolver::steps_on`], with `limit` (model order) each node's limit on its motion
    /// from where the run starts ([`crate::step::RunLimit`]): ends early, once a node is
    /// past half its limit. Returns the steps made.
    fn limited_steps_on(&mut self, n: u64, threads: usize, limit: Option<&[f64]>) -> u64 {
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
        if self.split.len() != threads + 1 {
            self.split = even_split(chunks(self.fixed_plan.len()), threads);
        }
        let busy: Vec<std::sync::atomic::AtomicU64> = (0..threads).map(|_| 0.into()).collect();
        let start: Vec<Vec3> = match limit {
            Some(_) => self.pos.clone(),
            None => Vec::new(),
        };
        let n_nodes = self.fixed_plan.len();
        let mut lost = vec![Vec3::ZERO; if limit.is_some() { n_nodes } else { 0 }];
        let squared: Vec<f32> = match limit {
            Some(l) => self
                .plan
                .node_of
                .iter()
                .map(|&i| (l[i as usize] * l[i as usize]) as f32)
                .collect(),
            None => Vec::new(),
        };
        let job = StepJob {
            limit: limit.map(|_| crate::step::RunLimit {
                start: &start,
                squared: &squared,
                stop: false.into(),
                done: 0.into(),
                lost: Shared::new(&mut lost),
            }),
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
            split: &self.split,
            busy: &busy,
        };
        if threads <= 1 {
            job.run(0);
        } else {
            self.pool.broadcast(|t| job.run(t));
        }
        let done = job
            .limit
            .as_ref()
            .map_or(n, |l| l.done.load(std::sync::atomic::Ordering::Relaxed));
        self.skipped_creases += job.skipped.into_inner();
        if !lost.is_empty() {
            crate::contact::explicit::give_back_momentum(
                lost.iter().map(|l| l.as_dvec3()).sum(),
                &mut self.pos[..n_nodes],
                &mut self.vel[..n_nodes],
                &self.fixed_plan,
                self.coef.dt,
            );
        }
        if threads > 1 && done >= 20 {
            let busy: Vec<u64> = busy
                .iter()
                .map(|b| b.load(std::sync::atomic::Ordering::Relaxed))
                .collect();
            self.split = rebalance(&self.split, &busy);
        }
        for (k, &i) in self.plan.crease_of.iter().enumerate() {
            self.state.theta[i as usize] = self.theta[k];
        }
        for ((p, v), &i) in self.pos.iter().zip(&self.vel).zip(&self.plan.node_of) {
            self.state.pos[i as usize] = *p;
            self.state.vel[i as usize] = *v;
        }
        self.state.steps += done;
        done
    }

    /// Energies of the current state (f64 sums).
    pub fn energy(&self) -> Energy {
        metrics::energy(&self.model, &self.coef, &self.state)
    }

    /// The divergence rule on the current state; returns the probe it measured on the way.
    fn check(&self) -> Result<Probe, SolverError> {
        let s = &self.state;
        let finite = s
            .pos
            .iter()
            .zip(&s.vel)
            .all(|(p, v)| p.is_finite() && v.is_finite());
        let radius = s.pos.iter().map(|p| p.length()).fold(0.0, f32::max);
        let probe = if finite {
            self.measure()
        } else {
            Probe::default()
        };
        divergence(
            s.steps,
            finite,
            radius,
            probe.global_error_percent,
            self.model.min_bar(),
        )
        .map(|()| probe)
    }

    fn measure(&self) -> Probe {
        let s = &self.state;
        Probe {
            global_error_percent: metrics::global_error_percent(&self.model, &s.pos),
            max_speed: metrics::max_speed(&s.vel),
            kinetic_energy: metrics::kinetic_energy(&s.vel),
        }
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

/// `chunks` node chunks split evenly into `threads` ranges (boundaries, threads + 1).
fn even_split(chunks: usize, threads: usize) -> Vec<usize> {
    (0..=threads).map(|t| chunks * t / threads).collect()
}

/// Moves the split toward the threads' speeds: thread t did `split[t+1] − split[t]` chunks
/// in `busy[t]` ns of work (barrier waits excluded), so the next split gives each a share in
/// proportion to chunks per ns, half way from the current one (a host that slows one core
/// for a moment does not swing the split), every thread keeping at least one chunk when
/// there are enough. The split changes which thread computes what, never a result.
fn rebalance(split: &[usize], busy: &[u64]) -> Vec<usize> {
    let threads = busy.len();
    let total = split[threads];
    if total < threads || busy.contains(&0) {
        return split.to_vec();
    }
    let speed: Vec<f64> = (0..threads)
        .map(|t| (split[t + 1] - split[t]).max(1) as f64 / busy[t] as f64)
        .collect();
    let sum: f64 = speed.iter().sum();
    let mut out = vec![0usize; threads + 1];
    let mut acc = 0.0;
    for t in 0..threads {
        let now = (split[t + 1] - split[t]) as f64;
        let want = total as f64 * speed[t] / sum;
        acc += 0.5 * (now + want);
        out[t + 1] = (acc.round() as usize).clamp(out[t] + 1, total - (threads - 1 - t));
    }
    out[threads] = total;
    out
}

impl Solver for CpuSolver {
    fn model(&self) -> &Model {
        &self.model
    }

    fn params(&self) -> &Params {
        &self.params
    }

    fn set_params(&mut self, params: Params) -> Result<(), SolverError> {
        params.validate()?;
        if let Some(c) = &mut self.contact {
            c.contact.barrier.follow_fold_stiffness(
                self.params.fold_stiffness as f64,
                params.fold_stiffness as f64,
            );
        }
        self.params = params;
        self.coef = Coefficients::new(&self.model, &params);
        self.plan_coef = self.plan.coefficients(&self.coef);
        Ok(())
    }

    fn set_crease_targets(&mut self, targets: &[f32]) -> Result<(), SolverError> {
        self.model.check_crease_targets(targets)?;
        self.model.crease_target = targets.to_vec();
        self.coef = Coefficients::new(&self.model, &self.params);
        self.plan_coef = self.plan.coefficients(&self.coef);
        Ok(())
    }

    fn dt(&self) -> f32 {
        self.coef.dt
    }

    fn steps(&self) -> u64 {
        self.state.steps
    }

    fn advance(&mut self, n: u64) -> Result<Probe, SolverError> {
        let threads = (self.model.nodes() / PARALLEL_THRESHOLD).clamp(1, self.pool.threads());
        match self.contact.take() {
            None => self.steps_on(n, threads),
            Some(mut c) => {
                let dt = self.coef.dt;
                let mut left = n;
                // A model stepped on one thread has its contact work done on this thread
                // too: handing it to the pool twice a step cost more than the step (a
                // 9-node sheet: 50 µs a step against 0.3 µs without contact).
                c.inline = threads == 1;
                c.adaptive = !self.full_contact_margin;
                while left > 0 {
                    // While no pair is within h, the barrier has no force: steps run as
                    // without contact, limited so that none comes within h (a free run);
                    // otherwise one step and its contact correction.
                    let x0 = self.state.pos.clone();
                    let look = self
                        .pool
                        .install_unless(c.inline, || c.free_run_or_measured(&x0, &self.fixed));
                    match look {
                        Ok(limit) if left > 1 => {
                            left -= self.limited_steps_on(left, threads, Some(&limit));
                        }
                        look => {
                            self.steps_on(1, threads);
                            let (pos, vel) = (&mut self.state.pos, &mut self.state.vel);
                            self.pool.install_unless(c.inline, || {
                                c.correct_measured(look.err(), &x0, pos, vel, &self.fixed, dt)
                            });
                            left -= 1;
                        }
                    }
                }
                self.contact = Some(c);
            }
        }
        self.check()
    }

    fn probe(&self) -> Result<Probe, SolverError> {
        Ok(self.measure())
    }

    fn read_state(&self) -> Result<State, SolverError> {
        Ok(self.state.clone())
    }

    fn write_state(&mut self, state: &State) -> Result<(), SolverError> {
        check_state(&self.model, state)?;
        self.state = state.clone();
        Ok(())
    }

    fn node_strain(&self) -> Result<Vec<f32>, SolverError> {
        Ok(metrics::node_strain(&self.model, &self.state.pos))
    }

    fn fold_angle_rms_error_deg(&self) -> Result<f64, SolverError> {
        Ok(metrics::fold_angle_rms_error_deg(
            &self.model,
            &self.state.theta,
            self.params.fold_percent,
        ))
    }

    fn set_fixed(&mut self, node: usize, fixed: bool) -> Result<(), SolverError> {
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

    fn drag_node(&mut self, node: usize, to: Vec3) -> Result<(), SolverError> {
        self.set_fixed(node, true)?;
        self.state.pos[node] = to;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rebalance_moves_work_to_the_faster_thread_and_keeps_the_split_whole() {
        let even = even_split(100, 2);
        assert_eq!(even, vec![0, 50, 100]);
        // Equal speeds: the split stays.
        assert_eq!(rebalance(&even, &[1000, 1000]), even);
        // Thread 1 took twice as long for its half: speeds 2 : 1, target 67 : 33, half way.
        let r = rebalance(&even, &[1000, 2000]);
        assert_eq!(r, vec![0, 58, 100]);
        // Repeated, it settles on the speeds' ratio.
        let mut s = even.clone();
        for _ in 0..30 {
            let busy = [(s[1] - s[0]) as u64 * 10, (s[2] - s[1]) as u64 * 20];
            s = rebalance(&s, &busy);
        }
        assert!((66..=68).contains(&s[1]), "{s:?}");
        // Every thread keeps a chunk, whatever the timings; nothing measured: no change.
        let three = even_split(3, 3);
        assert_eq!(
            rebalance(&three, &[1, 1_000_000, 1_000_000]),
            vec![0, 1, 2, 3]
        );
        assert_eq!(rebalance(&even, &[0, 5]), even);
    }
}
