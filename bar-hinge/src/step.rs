//! The parallel explicit step: the passes one thread runs over its share of the elements and
//! nodes (faces and bars, creases, gather and integrate), on the lane kernels of [`crate::lanes`],
//! separated by barriers.

use crate::kernels::Kernels;
use crate::lanes::{self, Line, Loads, Scalar, L, W};
#[cfg(target_arch = "x86_64")]
use crate::lanes::{Avx2, Avx2Free, Avx512, Avx512Gather};
use crate::parallel::{Shared, SpinBarrier};
use crate::plan::{chunks, element_range, Plan, PlanCoefficients};
use crate::reference::{CREASE_GUARD, FACE_GUARD};
use glam::Vec3;

/// One call of `CpuSolver::steps_on`: what every thread reads and writes.
pub(crate) struct StepJob<'a> {
    pub plan: &'a Plan,
    pub pc: &'a PlanCoefficients,
    pub dt: f32,
    pub face_k: f32,
    pub pos: Shared<Vec3>,
    pub vel: Shared<Vec3>,
    pub theta: Shared<f32>,
    /// The normals' and forces' lines, in the plan's layout (that of the kernels).
    pub normals: Shared<Line>,
    pub forces: Shared<Line>,
    pub fixed: &'a [bool],
    pub barrier: SpinBarrier,
    pub skipped: std::sync::atomic::AtomicU64,
    pub threads: usize,
    pub n: u64,
    pub kernels: Kernels,
    /// Node chunk boundaries: thread t steps chunks `split[t] .. split[t + 1]`.
    pub split: &'a [usize],
    /// Nanoseconds each thread spent computing (barrier waits excluded), for the next split.
    pub busy: &'a [std::sync::atomic::AtomicU64],
    /// A limited run (contact's, [`crate::contact::explicit`]), when set: see [`RunLimit`].
    pub limit: Option<RunLimit<'a>>,
}

/// How far each node may move from where a run of steps started: after every step a node
/// beyond its limit is pulled back onto it (its velocity made the motion it made), and once
/// any node is past half its limit the run ends after that step. Plan order.
pub(crate) struct RunLimit<'a> {
    /// Where the run started.
    pub start: &'a [Vec3],
    /// Each node's squared limit.
    pub squared: &'a [f32],
    /// Set when the run ended early.
    pub stop: std::sync::atomic::AtomicBool,
    /// Steps the run made (written by thread 0).
    pub done: std::sync::atomic::AtomicU64,
    /// Each node's velocity change from being pulled back (zero for the others): the
    /// momentum the limit took, for the caller to give back.
    pub lost: crate::parallel::Shared<Vec3>,
}

impl RunLimit<'_> {
    /// Nodes `nodes` after a step (`p`, `v` their own positions and velocities): pulls back
    /// those beyond their limit (recording what their velocities lost); whether the run must
    /// end.
    ///
    /// # Safety
    /// `nodes` is this thread's own range: nobody else touches its part of `lost`.
    unsafe fn apply(
        &self,
        nodes: std::ops::Range<usize>,
        p: &mut [Vec3],
        v: &mut [Vec3],
        dt: f32,
    ) -> bool {
        let mut end = false;
        // SAFETY: the caller's range is its own.
        let lost = unsafe { self.lost.part(nodes.clone()) };
        for (k, i) in nodes.enumerate() {
            let d = p[k] - self.start[i];
            let (s, lim) = (d.length_squared(), self.squared[i]);
            if s > 0.25 * lim {
                end = true;
                if s > lim {
                    let before = p[k] - v[k] * dt;
                    p[k] = self.start[i] + d * (lim / s).sqrt();
                    let pulled = (p[k] - before) / dt;
                    lost[k] += pulled - v[k];
                    v[k] = pulled;
                }
            }
        }
        end
    }
}

/// `lines` as the flat floats they are.
#[inline(always)]
fn flat(lines: &[Line]) -> &[f32] {
    // SAFETY: `Line` is `repr(C)`, `W` `f32`s with no padding.
    unsafe { std::slice::from_raw_parts(lines.as_ptr().cast::<f32>(), lines.len() * W) }
}

impl StepJob<'_> {
    /// Thread `t`'s part of the `n` steps on the solver's [`Kernels`] (resolved: the CPU has
    /// what they need).
    pub fn run(&self, t: usize) {
        match self.kernels {
            // SAFETY: `Kernels::resolve` chose these only where the CPU has them.
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx512 => unsafe { self.run_avx512(t) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            Kernels::Avx512Gather => unsafe { self.run_avx512_gather(t) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            Kernels::Avx2 => unsafe { self.run_avx2(t) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            Kernels::Avx2Free => unsafe { self.run_avx2_free(t) },
            // SAFETY: scalar loads are bounds-checked.
            _ => unsafe { self.run_lanes::<Scalar>(t) },
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn run_avx512(&self, t: usize) {
        // SAFETY: the CPU has AVX-512F and VL (the caller's promise); the plan's indices are in
        // bounds.
        unsafe { self.run_lanes::<Avx512>(t) };
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn run_avx512_gather(&self, t: usize) {
        // SAFETY: the CPU has AVX-512F (the caller's promise); the plan's indices are in
        // bounds.
        unsafe { self.run_lanes::<Avx512Gather>(t) };
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2_free(&self, t: usize) {
        // SAFETY: the CPU has AVX2 (the caller's promise); the plan's indices are in bounds.
        unsafe { self.run_lanes::<Avx2Free>(t) };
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
        debug_assert_eq!(pl.layout, G::LAYOUT);
        // Lines per block.
        let k = G::LAYOUT.lines();
        let n_nodes = self.fixed.len();
        let nodes = (self.split[t] * W).min(n_nodes)..(self.split[t + 1] * W).min(n_nodes);
        let fr = element_range(&pl.face_key, nodes.clone(), t, threads);
        let cr = element_range(&pl.crease_key, nodes.clone(), t, threads);
        let br = element_range(&pl.bar_key, nodes.clone(), t, threads);
        let (fr, cr, br) = (
            fr.start / W..chunks(fr.end),
            cr.start / W..chunks(cr.end),
            br.start / W..chunks(br.end),
        );
        let mut skip = 0u64;
        let timed = threads > 1;
        let mut busy = std::time::Duration::ZERO;
        let mut t0 = timed.then(std::time::Instant::now);
        for _ in 0..self.n {
            // Pass 1: faces (normals, face-angle forces) and bars; reads pos and vel.
            // SAFETY: see `Shared`: pos and vel are not written in this pass; the normal and
            // force blocks of this thread's face and bar chunks are its own (the ranges of
            // different threads are disjoint); `G` is usable (the caller's promise).
            unsafe {
                let (p, v) = (self.pos.all(), self.vel.all());
                let out_n = self.normals.part(k * fr.start..k * fr.end);
                let out_f = self.forces.part(3 * k * fr.start..3 * k * fr.end);
                faces_pass::<G>(pl, self.face_k, p, fr.clone(), out_n, out_f);
                let out_b = self
                    .forces
                    .part(k * (pl.bar_block + 2 * br.start)..k * (pl.bar_block + 2 * br.end));
                bars_pass::<G>(pl, self.pc, p, v, br.clone(), out_b);
            }
            self.wait(&mut t0, &mut busy);
            // Pass 2: creases; reads pos and normals.
            // SAFETY: pos and the normals are not written in this pass (the barrier above
            // ended pass 1); θ and the force blocks of this thread's crease chunks are its own.
            unsafe {
                let (p, nrm) = (self.pos.all(), flat(self.normals.all()));
                let th = self.theta.part(cr.start * W..cr.end * W);
                let out = self
                    .forces
                    .part(k * (pl.crease_block + 4 * cr.start)..k * (pl.crease_block + 4 * cr.end));
                skip += creases_pass::<G>(pl, self.pc, p, nrm, cr.clone(), th, out);
            }
            self.wait(&mut t0, &mut busy);
            // Pass 3: nodes gather and integrate their own range; reads the forces.
            // SAFETY: the forces are not written in this pass (the barrier above ended pass
            // 2); this thread writes only the positions and velocities of its own nodes, and
            // nobody reads those until the barrier below.
            unsafe {
                let f = flat(self.forces.all());
                let (p, v) = (self.pos.part(nodes.clone()), self.vel.part(nodes.clone()));
                nodes_pass::<G>(pl, f, self.fixed, self.dt, nodes.clone(), p, v);
                if let Some(l) = &self.limit {
                    if l.apply(nodes.clone(), p, v, self.dt) {
                        l.stop.store(true, std::sync::atomic::Ordering::Relaxed);
                    }
                }
            }
            self.wait(&mut t0, &mut busy);
            if let Some(l) = &self.limit {
                // Nobody sets `stop` again before every thread has read it here: the next
                // pass 3 is two barriers away.
                if t == 0 {
                    l.done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                }
                if l.stop.load(std::sync::atomic::Ordering::Relaxed) {
                    break;
                }
            }
        }
        self.skipped
            .fetch_add(skip, std::sync::atomic::Ordering::Relaxed);
        if let Some(b) = self.busy.get(t) {
            b.store(busy.as_nanos() as u64, std::sync::atomic::Ordering::Relaxed);
        }
    }

    /// The barrier between passes; with several threads, the pass's time (since `t0`) added
    /// to `busy` first and the clock restarted after, so waiting is not counted as work.
    #[inline(always)]
    fn wait(&self, t0: &mut Option<std::time::Instant>, busy: &mut std::time::Duration) {
        if let Some(t) = t0 {
            *busy += t.elapsed();
        }
        self.barrier.wait();
        if t0.is_some() {
            *t0 = Some(std::time::Instant::now());
        }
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
        let (end, k) = ((start + W).min(nodes.end), start - nodes.start);
        let own = k..k + (end - start);
        // SAFETY: the plan's offsets are in bounds; `G` is usable (the caller's promise).
        unsafe {
            let sum = G::sum_rows(f, &pl.gather[row0 as usize..(row0 + depth) as usize]);
            G::integrate(
                sum,
                dt,
                &fixed[start..end],
                &mut p[own.clone()],
                &mut v[own],
            );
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
    out_n: &mut [Line],
    out_f: &mut [Line],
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
        let n_l = G::LAYOUT.lines();
        // SAFETY: `G` is usable.
        unsafe {
            G::store(n, &mut out_n[n_l * o..n_l * o + n_l]);
            for (j, fj) in f.into_iter().enumerate() {
                let b = 3 * o + j;
                G::store(fj, &mut out_f[n_l * b..n_l * b + n_l]);
            }
        }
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
    out: &mut [Line],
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
        let f = lanes::bar_force(pi, pj, vi, vj, pl.bar_rest[q], pc.bar_k[q], pc.bar_c[q]);
        let k = G::LAYOUT.lines();
        // SAFETY: `G` is usable.
        unsafe {
            G::store(f, &mut out[2 * k * o..2 * k * o + k]);
            G::store(-f, &mut out[2 * k * o + k..2 * k * o + 2 * k]);
        }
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
    out: &mut [Line],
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
        let k = G::LAYOUT.lines();
        for (j, fj) in f.into_iter().enumerate() {
            // SAFETY: `G` is usable.
            unsafe { G::store(fj, &mut out[k * (4 * o + j)..k * (4 * o + j) + k]) };
        }
        skipped += ok.count_false((len - q * W).min(W));
    }
    skipped
}
