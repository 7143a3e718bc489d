//! Contact in the explicit step: the barrier's force added to the step's own, and a
//! per-step displacement limit that keeps every pair out of the barrier's core.
//!
//! The explicit step is semi-implicit Euler, `v += F Δt`, `x += v Δt`; the barrier's force
//! at the step's starting positions enters as `v += F_c Δt`, `x += F_c Δt²` after the
//! step's own update, which is the same step with `F + F_c`. Then each node's displacement
//! is limited to 0.45 of the smallest gap (distance minus `h / 2`) of any pair it is in: a
//! pair's distance falls by at most the sum of its two sides' displacements, so it keeps
//! at least a tenth of its gap, whatever the directions (the barrier's stiffness grows
//! without bound, no fixed Δt could be stable near the core; the limit is). A node that was
//! limited gets the velocity of the motion it made.
//!
//! While no listed pair is within `h` the barrier has no force, and the solver runs many
//! steps in one go, exactly as without contact, each node limited to 0.45 of its pairs'
//! smallest distance beyond `h` from where the run started
//! ([`ExplicitContact::free_run_limits`]): no pair enters `h` during the run (the run ends
//! once a node is past half its limit). Only steps with a pair within `h` go one at a time.
//!
//! The pairs are those within `h` plus a margin ([`MARGIN`] `h`, at least [`MIN_MARGIN`])
//! of the positions where they were last found; no node moves by more than an eighth of the
//! margin in a step or a run ([`STEP`]), and they are found again once some node has
//! drifted by three eighths ([`REFRESH`]), so a pair that is not listed is always farther
//! apart than `h` (and cannot cross). The CPU solver narrows the margin while its nodes
//! move slowly, once the list holds [`NARROW_FROM`] pairs per node: at each search to
//! [`NARROW_PER_STEP`] times the largest step a node made (or would have made but for the
//! step cap) since the last, at least [`NARROW_MARGIN`] `h`. The narrowed cap never clips a
//! motion: a free run, or a step it would clip, finds the pairs again in the full margin
//! first and goes on with that. A sheet folded flat, whose stacked layers all lie within
//! `h` plus the full margin of each other, then lists a quarter to a half as many pairs;
//! the argument above holds for any margin ([`crate::CpuSolver::with_full_contact_margin`]
//! keeps the full one).
//!
//! Between searches a listed pair is measured again only when its distance when it was last
//! measured, less twice the largest displacement of its four nodes since then, no longer
//! keeps it beyond `h` (a pair's distance falls by at most the largest displacement of each
//! side's nodes): a settled flat fold, whose layers jitter in place, re-measures only its
//! pairs near `h` and those of the nodes that really move.
//! The pairs are measured, and their barrier gradients taken, in parallel on the solver's
//! pool (all on the calling thread for a model the CPU solver steps on one thread, where
//! handing the work to the pool costs more than the work); forces are summed in the pairs'
//! order, so the result does not depend on the thread count. The CPU solver's step with a
//! pair within `h` measures the pairs once: what the look for a free run measured, which
//! found that pair, goes to the step's correction.
//!
//! The GPU solver (`gpu-solver`) runs the same scheme in its kernels, with this type's
//! margins ([`ExplicitContact::search_reach`], [`ExplicitContact::refresh_drift`], each node
//! held within [`ExplicitContact::drift_cap`] of where the pairs were found) and the same
//! pair list, found in its own compute shaders or by this type
//! ([`ExplicitContact::search_at`]); [`ExplicitContact::correct`] is its kernels' CPU twin.
//!
//! The limits are inelastic (a limited node loses momentum that its partner keeps), in a
//! step with contact and in a free run alike; what they take is given back to the whole
//! sheet as one uniform velocity ([`give_back_momentum`]), which changes no distance, so
//! a sheet with no fixed node keeps its momentum (zero from rest) and does not drift away
//! after its collisions.

use super::barrier::{self, PairKind};
use super::distance::{
    cross, dot, point_triangle, segment_segment, squared_gradient, sub, Closest,
};
use super::{Contact, Pair};
use glam::Vec3;

/// The search margin in thicknesses (at least [`MIN_MARGIN`]): pairs within `h` plus the
/// margin are listed, and found again once a node has drifted by [`REFRESH`] of the margin.
pub const MARGIN: f64 = 4.0;

/// The smallest search margin, model units (the pattern scaled to radius 1): 1.6 % of the
/// radius, [`MARGIN`] thicknesses at 0.4 %. A margin that shrank with a thin sheet would
/// shrink [`STEP`] with it, and the step cap would then clip the fast motions of a fold's
/// start while no layer is anywhere near another (at 0.2 % it did: the contact run no
/// longer followed the contact-free dynamics); with this floor the cap is at least 0.2 % of
/// the radius per step whatever the thickness (that of the old default for any thinner
/// sheet), and the pairs are searched no more often than at that default.
pub const MIN_MARGIN: f64 = 0.016;

/// The narrowest search margin of a solver that narrows it (the module doc), in
/// thicknesses.
pub const NARROW_MARGIN: f64 = 1.0;

/// How many times the largest step since the last search a narrowed margin is (the module
/// doc): the step cap ([`STEP`] margins) is then half as much again as that step.
pub const NARROW_PER_STEP: f64 = 12.0;

/// The listed pairs per node from which a narrowing solver narrows its margin (the module
/// doc): a sparser list costs little to bound, and a narrower margin would only search
/// more often.
pub const NARROW_FROM: usize = 16;

/// Steps with contact after a search at which a narrowing solver searches again early, when
/// the steps since allow a margin under half the present one (the module doc).
pub const NARROW_AFTER: u32 = 50;

/// The drift (in margins) after which the pairs are found again.
pub const REFRESH: f64 = 0.375;

/// The most a node moves in one step, or in one free run, in margins: with [`REFRESH`], no
/// node drifts by more than half the margin between searches, so two unlisted primitives
/// (farther than `h` plus the margin when they were searched) stay farther than `h`.
pub const STEP: f64 = 0.125;

/// Contact for an explicit solver: the pairs kept between searches, and what the last step
/// did.
#[derive(Clone, Debug)]
pub struct ExplicitContact {
    /// The contact model.
    pub contact: Contact,
    pairs: Vec<Pair>,
    /// Each listed pair's nodes (those of [`Self::pairs`], beside the two lists below for
    /// the bounds' loop).
    nodes: Vec<[u32; 4]>,
    /// Each pair's distance when it was last measured.
    dist: Vec<f64>,
    /// Each pair's nodes' positions then.
    at: Vec<[Vec3; 4]>,
    anchor: Vec<[f64; 3]>,
    /// Nodes whose displacement the last step limited.
    pub limited: usize,
    /// Pair searches so far.
    pub searches: u64,
    /// Free runs so far ([`ExplicitContact::free_run_limits`] that found no pair within `h`).
    pub free_runs: u64,
    /// Whether the pair searches and measures run all on the calling thread instead of in
    /// parallel on the calling rayon pool (the same results): set by the CPU solver for a
    /// model it steps on one thread, where handing the work to a pool thread and waiting
    /// for it (tens of µs a call) costs more than the work.
    pub(crate) inline: bool,
    /// Whether the margin narrows while the nodes move slowly (set by the CPU solver; the
    /// GPU solver keeps the full margin, whose caps its kernels take once). At each search
    /// the margin is [`NARROW_PER_STEP`] times the largest displacement a node made in one
    /// step since the last search, or would have made but for the step cap, between
    /// [`NARROW_MARGIN`] thicknesses and the full margin ([`MARGIN`] `h`, at least
    /// [`MIN_MARGIN`]); it is the full one at the first search, while the last search in
    /// the full margin listed fewer than [`NARROW_FROM`] pairs per node, for a free run and
    /// for a step the narrowed cap would clip (each searches again at once, in the full
    /// margin, so that the narrowing never clips a motion), and at the search after either.
    /// After [`NARROW_AFTER`] steps whose largest allows a margin under half the present
    /// one, the pairs are found again early. A folded flat stack then lists the layers
    /// within about `2 h` of each other instead of `7 h`; the argument that no unlisted
    /// pair comes within `h` is the same for any margin.
    pub(crate) adaptive: bool,
    /// The margin of the last search (model units; 0 before the first).
    width: f64,
    /// The largest displacement of a node in one step since the last search, or what it
    /// would have been without the step cap.
    peak: f64,
    /// Whether the next search takes the full margin (for or after a free run, or a step
    /// the cap clips or the narrowed cap would).
    wide: bool,
    /// Steps with contact since the last search.
    since: u32,
    /// Whether the last search in the full margin listed [`NARROW_FROM`] pairs per node.
    dense: bool,
}

impl ExplicitContact {
    /// Contact for `contact`'s mesh; the pairs are found at the first step.
    pub fn new(contact: Contact) -> ExplicitContact {
        ExplicitContact {
            contact,
            pairs: Vec::new(),
            nodes: Vec::new(),
            dist: Vec::new(),
            at: Vec::new(),
            anchor: Vec::new(),
            limited: 0,
            searches: 0,
            free_runs: 0,
            inline: false,
            adaptive: false,
            width: 0.0,
            peak: 0.0,
            wide: false,
            since: 0,
            dense: false,
        }
    }

    /// The full search margin: [`MARGIN`] thicknesses, at least [`MIN_MARGIN`].
    fn full_margin(&self) -> f64 {
        (MARGIN * self.contact.barrier.thickness).max(MIN_MARGIN)
    }

    /// The search margin: the full one, or that of the last search where it narrows
    /// ([`Self::adaptive`]).
    fn margin(&self) -> f64 {
        if self.width > 0.0 {
            self.width
        } else {
            self.full_margin()
        }
    }

    /// Whether the margin is narrowed now ([`Self::adaptive`]).
    fn narrowed(&self) -> bool {
        self.adaptive && self.width < self.full_margin()
    }

    /// The margin for a search now ([`Self::adaptive`]).
    fn next_margin(&self) -> f64 {
        let full = self.full_margin();
        if !self.adaptive || self.wide || self.anchor.is_empty() || !self.dense {
            return full;
        }
        (NARROW_PER_STEP * self.peak).clamp(NARROW_MARGIN * self.contact.barrier.thickness, full)
    }

    /// The pairs listed now.
    pub fn pairs(&self) -> &[Pair] {
        &self.pairs
    }

    /// The largest distance of a node at `x` from where it was when the pairs were found
    /// (infinite before the first search).
    fn drift_of(&self, x: &[[f64; 3]]) -> f64 {
        if self.anchor.len() != x.len() {
            return f64::INFINITY;
        }
        x.iter()
            .zip(&self.anchor)
            .map(|(p, a)| (0..3).map(|c| (p[c] - a[c]).powi(2)).sum::<f64>())
            .fold(0.0, f64::max)
            .sqrt()
    }

    /// Where the nodes were when the pairs were last found (model units, model order; empty
    /// before the first search).
    pub fn anchor(&self) -> &[[f64; 3]] {
        &self.anchor
    }

    /// How far beyond `h` (in a free run) or beyond the core (in a step with contact) a
    /// pair's distance bound must be for its limit on its nodes, 0.45 of that gap, to lie
    /// above the step cap ([`Self::step_cap`]), which every node's limit is under anyway:
    /// the pairs farther are passed over. The relative slack is far above the rounding of
    /// the products, so that passing them over changes no limit by a bit.
    fn past_cap(&self) -> f64 {
        self.step_cap() / 0.45 * (1.0 + 1e-9)
    }

    /// The most a node moves in one step: [`STEP`] margins.
    pub fn step_cap(&self) -> f64 {
        STEP * self.margin()
    }

    /// How far a node may go from [`Self::anchor`] with the pair list still holding every
    /// pair within `h`: half the margin (two nodes each that far bring an unlisted pair from
    /// beyond `h` plus the margin to `h`).
    pub fn drift_cap(&self) -> f64 {
        0.5 * self.margin()
    }

    /// The reach of a pair search: `h` plus the margin.
    pub fn search_reach(&self) -> f64 {
        self.contact.barrier.thickness + self.margin()
    }

    /// The drift from [`Self::anchor`] after which the pairs are found again ([`REFRESH`]
    /// of the margin).
    pub fn refresh_drift(&self) -> f64 {
        REFRESH * self.margin()
    }

    /// Finds the pairs at `x0` now, whatever the drift ([`Self::refresh_at`] when due).
    pub fn search_at(&mut self, x0: &[Vec3]) {
        self.anchor.clear();
        self.refresh_at(x0);
    }

    /// For a solver that takes many steps between looks at the positions (the GPU's, in
    /// `gpu-solver`): the pairs found again at `x0` when due, as before every step here
    /// (some node has drifted by [`REFRESH`] of the margin); returns whether they were,
    /// and the largest drift of a node from [`Self::anchor`] after the look (0 where they
    /// were). Between looks such a solver must keep every node within [`Self::drift_cap`]
    /// of [`Self::anchor`].
    pub fn refresh_at(&mut self, x0: &[Vec3]) -> (bool, f64) {
        let x: Vec<[f64; 3]> = x0.iter().map(|p| p.as_dvec3().to_array()).collect();
        match self.refresh(&x, x0) {
            Some(drift) => (false, drift),
            None => (true, 0.0),
        }
    }

    /// Finds the pairs again when some node has drifted by [`REFRESH`] of the margin since
    /// they were found; otherwise returns that drift.
    fn refresh(&mut self, x: &[[f64; 3]], x0: &[Vec3]) -> Option<f64> {
        let limit = REFRESH * self.margin();
        let drift = self.drift_of(x);
        // A narrowing solver searches again early when the margin could change: back to
        // the full one as soon as it is needed, down to a narrower one once the steps have
        // stayed small for a while.
        let early = self.adaptive
            && !self.anchor.is_empty()
            && ((self.wide && self.width < self.full_margin())
                || (self.since >= NARROW_AFTER && self.next_margin() < 0.5 * self.width));
        if drift <= limit && !early {
            return Some(drift);
        }
        self.width = self.next_margin();
        self.peak = 0.0;
        self.wide = false;
        self.since = 0;
        self.pairs = self
            .contact
            .pairs_in(x, None, self.search_reach(), !self.inline);
        self.nodes = self.pairs.iter().map(|p| p.nodes).collect();
        self.dist = self
            .pairs
            .iter()
            .map(|p| barrier::pair_squared_distance(p.kind, &p.nodes.map(|i| x[i as usize])).sqrt())
            .collect();
        self.at = self
            .nodes
            .iter()
            .map(|n| n.map(|i| x0[i as usize]))
            .collect();
        self.anchor = x.to_vec();
        if self.width >= self.full_margin() {
            self.dense = self.pairs.len() >= NARROW_FROM * x.len();
        }
        self.searches += 1;
        None
    }

    /// For each listed pair at `x` (`x0` in `f32`; in parallel, in chunks): a lower bound on
    /// its distance, measured again where the bound falls below `h`; with `gradients`, the
    /// barrier's gradient of each measured pair within `h`, in the pairs' order.
    fn bounds(
        &mut self,
        x: &[[f64; 3]],
        x0: &[Vec3],
        gradients: bool,
    ) -> (Vec<f64>, Vec<(usize, Gradient)>) {
        use rayon::prelude::*;
        const CHUNK: usize = 256;
        let b = self.contact.barrier;
        let h = b.thickness;
        let mut bound = vec![0.0; self.pairs.len()];
        // Two passes a chunk: every pair's bound in a tight loop, then the few it lets
        // within `h` measured again.
        let work = |c: usize,
                    (pairs, nodes): (&[Pair], &[[u32; 4]]),
                    (dist, at): (&mut [f64], &mut [[Vec3; 4]]),
                    bound: &mut [f64]| {
            lower_bounds(x, nodes, dist, at, bound);
            let mut grads = Vec::new();
            for k in 0..pairs.len() {
                if bound[k] >= h {
                    continue;
                }
                let p = &pairs[k];
                let y = p.nodes.map(|i| x[i as usize]);
                let (feature, s) = barrier::closest(p.kind, &y);
                let d = s.sqrt();
                (dist[k], at[k]) = (d, p.nodes.map(|i| x0[i as usize]));
                bound[k] = d;
                if gradients && d < h {
                    grads.push((c * CHUNK + k, gradient_at(p, &y, &b, feature, s)));
                }
            }
            grads
        };
        // In parallel on the calling pool, or all on this thread ([`Self::inline`]): the
        // same gradients, in the same order, either way.
        let grads: Vec<Vec<(usize, Gradient)>> = if self.inline || self.pairs.len() <= CHUNK {
            self.pairs
                .chunks(CHUNK)
                .zip(self.nodes.chunks(CHUNK))
                .zip(self.dist.chunks_mut(CHUNK).zip(self.at.chunks_mut(CHUNK)))
                .zip(bound.chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, ((p, m), b))| work(c, p, m, b))
                .collect()
        } else {
            self.pairs
                .par_chunks(CHUNK)
                .zip(self.nodes.par_chunks(CHUNK))
                .zip(
                    self.dist
                        .par_chunks_mut(CHUNK)
                        .zip(self.at.par_chunks_mut(CHUNK)),
                )
                .zip(bound.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, ((p, m), b))| work(c, p, m, b))
                .collect()
        };
        (bound, grads.into_iter().flatten().collect())
    }

    /// Before a free run from `x0` (steps without the barrier, [`crate::CpuSolver`]'s):
    /// `None` when some listed pair is within `h` (its force is due: step by step then);
    /// otherwise each node's limit on its motion over the run, 0.45 of the smallest
    /// distance beyond `h` of its pairs (at most [`STEP`] margins). Within those limits no
    /// pair comes within `h`, so the barrier's force stays zero all along the run, and the
    /// run is the contact-free dynamics.
    pub fn free_run_limits(&mut self, x0: &[Vec3], fixed: &[bool]) -> Option<Vec<f64>> {
        self.free_run_or_measured(x0, fixed).ok()
    }

    /// [`Self::free_run_limits`], with what it measured where a pair is within `h`: the
    /// bounds and the gradients a step with contact from `x0` needs, for
    /// [`Self::correct_measured`] (the CPU solver's step, which so measures the pairs once).
    pub(crate) fn free_run_or_measured(
        &mut self,
        x0: &[Vec3],
        fixed: &[bool],
    ) -> Result<Vec<f64>, Measured> {
        let x: Vec<[f64; 3]> = x0.iter().map(|p| p.as_dvec3().to_array()).collect();
        let h = self.contact.barrier.thickness;
        let bound = loop {
            self.refresh(&x, x0);
            // With the gradients of the pairs within h (there are none in a free run).
            let (bound, grads) = self.bounds(&x, x0, true);
            if bound.iter().any(|&d| d < h) {
                return Err(Measured { bound, grads });
            }
            // A free run takes the full margin: its steps are not looked at one by one,
            // and a narrowed cap would hold back a sheet that starts to move.
            if self.narrowed() {
                self.wide = true;
                continue;
            }
            break bound;
        };
        let mut cap = vec![STEP * self.margin(); x.len()];
        let far = h + self.past_cap();
        for (n, &d) in self.nodes.iter().zip(&bound) {
            if d >= far {
                continue;
            }
            for &n in n {
                cap[n as usize] = cap[n as usize].min(0.45 * (d - h));
            }
        }
        for (c, &f) in cap.iter_mut().zip(fixed) {
            if f {
                *c = f64::INFINITY;
            }
        }
        self.free_runs += 1;
        // And the next search too.
        self.wide = true;
        Ok(cap)
    }

    /// After an unconstrained step from `x0` to `pos`, `vel` (time step `dt`): adds the
    /// barrier's force at `x0` and limits every free node's displacement (see the module
    /// doc). Fixed nodes are left alone.
    ///
    /// A pair measured at distance `d₀` is at least `d₀ − 2 δ` apart while none of its
    /// nodes is farther than `δ` from where it was then: only the pairs that bound lets
    /// within `h` are measured again (their force and their exact gap); for the others the
    /// bound is their gap.
    pub fn correct(
        &mut self,
        x0: &[Vec3],
        pos: &mut [Vec3],
        vel: &mut [Vec3],
        fixed: &[bool],
        dt: f32,
    ) {
        self.correct_measured(None, x0, pos, vel, fixed, dt);
    }

    /// [`Self::correct`], with `measured` what [`Self::free_run_or_measured`] returned at
    /// these same positions `x0`, called just before (no other call between): the pairs are
    /// not measured again (measuring again where nothing moved gives the same).
    pub(crate) fn correct_measured(
        &mut self,
        measured: Option<Measured>,
        x0: &[Vec3],
        pos: &mut [Vec3],
        vel: &mut [Vec3],
        fixed: &[bool],
        dt: f32,
    ) {
        let x: Vec<[f64; 3]> = x0.iter().map(|p| p.as_dvec3().to_array()).collect();
        let core = self.contact.barrier.core();
        let dt = dt as f64;
        let mut measured = measured;
        let (f, cap, step_cap) = loop {
            let searched = self.searches;
            self.refresh(&x, x0);
            let mut f = vec![[0.0; 3]; x.len()];
            // Each node's limit from its pairs; the step cap on top of that.
            let step_cap = STEP * self.margin();
            let mut cap = vec![f64::INFINITY; x.len()];
            let (bound, grads) = match measured.take() {
                Some(m) => {
                    // The same positions as the measure's refresh: no search can be due.
                    debug_assert_eq!(self.searches, searched);
                    (m.bound, m.grads)
                }
                None => self.bounds(&x, x0, true),
            };
            // (A pair farther than `far` could only lower a node's limit to somewhere above
            // the step cap, which the limit is under anyway.)
            let far = core + self.past_cap();
            for (n, &d) in self.nodes.iter().zip(&bound) {
                if d >= far {
                    continue;
                }
                let gap = (d - core).max(0.0);
                for &n in n {
                    cap[n as usize] = cap[n as usize].min(0.45 * gap);
                }
            }
            for (k, g) in grads {
                for (a, &n) in self.pairs[k].nodes.iter().enumerate() {
                    for c in 0..3 {
                        f[n as usize][c] -= g[a][c];
                    }
                }
            }
            // A narrowed step cap never clips a step: where it would, the pairs are found
            // again in the full margin and the step is limited as with that.
            if self.narrowed()
                && (0..x.len()).any(|i| {
                    let len = wanted_step(x0[i], pos[i], f[i], dt).length();
                    !fixed[i] && len > step_cap && cap[i] > step_cap
                })
            {
                self.wide = true;
                continue;
            }
            break (f, cap, step_cap);
        };
        self.limited = 0;
        // The velocity the limits take, summed in node order (each node's rounded to f32,
        // as a free run records its own).
        let mut lost = glam::DVec3::ZERO;
        for i in 0..x.len() {
            if fixed[i] {
                continue;
            }
            let mut v = vel[i].as_dvec3();
            v += glam::DVec3::from(f[i]) * dt;
            let start = x0[i].as_dvec3();
            let mut d = wanted_step(x0[i], pos[i], f[i], dt);
            let len = d.length();
            self.peak = self.peak.max(len.min(cap[i]));
            if len > step_cap && cap[i] > step_cap {
                self.wide = true;
            }
            let limit = cap[i].min(step_cap);
            if len > limit {
                let wanted = v;
                d *= limit / len;
                v = d / dt;
                lost += (v - wanted).as_vec3().as_dvec3();
                self.limited += 1;
            }
            pos[i] = (start + d).as_vec3();
            vel[i] = v.as_vec3();
        }
        if self.limited > 0 {
            give_back_momentum(lost, pos, vel, fixed, dt as f32);
        }
        self.since = self.since.saturating_add(1);
    }
}

/// A node's displacement over the step from `x0` to `pos` with the barrier's force `f`
/// added (`f Δt²`), before any limit.
fn wanted_step(x0: Vec3, pos: Vec3, f: [f64; 3], dt: f64) -> glam::DVec3 {
    pos.as_dvec3() - x0.as_dvec3() + glam::DVec3::from(f) * dt * dt
}

/// Gives the momentum that displacement limits took (`lost`: the nodes' velocity changes
/// from their limits summed, unit masses) back to the whole sheet, as one uniform velocity
/// `u = −lost / n` added to every node (and `u Δt` to its position), when no node is held.
///
/// A limit stops a node and not the partner it is closing on, so without this a collision
/// leaves the sheet a net velocity that neighbour damping (relative velocities only) never
/// removes: the folded sheet drifts away as a rigid body (`squareBase.svg` at 100 %: 0.42
/// model radii per 1,000 steps). A uniform velocity changes no distance, so no pair comes
/// nearer and the limits' guarantee stands. With a node held, its support takes the
/// momentum instead and nothing is given back. Callers sum `lost` in a fixed order in
/// `f64`, so the result does not depend on the thread count.
pub fn give_back_momentum(
    lost: glam::DVec3,
    pos: &mut [Vec3],
    vel: &mut [Vec3],
    fixed: &[bool],
    dt: f32,
) {
    if lost == glam::DVec3::ZERO || pos.is_empty() || fixed.iter().any(|&f| f) {
        return;
    }
    let u = -lost / pos.len() as f64;
    let dt = dt as f64;
    for (p, v) in pos.iter_mut().zip(vel.iter_mut()) {
        *v = (v.as_dvec3() + u).as_vec3();
        *p = (p.as_dvec3() + u * dt).as_vec3();
    }
}

/// A pair's barrier gradient: one vector per node.
type Gradient = [[f64; 3]; 4];

/// Each pair's lower bound on its distance at `x`: its distance `dist` when it was last
/// measured, less twice the largest displacement of its `nodes` from where they were then
/// (`at`).
#[inline(never)]
fn lower_bounds(
    x: &[[f64; 3]],
    nodes: &[[u32; 4]],
    dist: &[f64],
    at: &[[Vec3; 4]],
    bound: &mut [f64],
) {
    for (((n, &d), r), bd) in nodes.iter().zip(dist).zip(at).zip(bound) {
        let mut moved = 0.0f64;
        for a in 0..4 {
            let (q, r) = (x[n[a] as usize], r[a]);
            let (dx, dy, dz) = (q[0] - r.x as f64, q[1] - r.y as f64, q[2] - r.z as f64);
            moved = moved.max(dx * dx + dy * dy + dz * dz);
        }
        *bd = d - 2.0 * moved.sqrt();
    }
}

/// The listed pairs' bounds at some positions, and the gradients of those within `h`
/// ([`ExplicitContact::free_run_or_measured`]).
#[derive(Clone, Debug)]
pub(crate) struct Measured {
    bound: Vec<f64>,
    grads: Vec<(usize, Gradient)>,
}

/// A pair's barrier gradient over its four nodes (zero beyond `h`; the energy is infinite
/// inside the core, where the gradient is left zero: the displacement limit keeps every
/// pair out of it).
pub fn pair_gradient(p: &Pair, x: &[[f64; 3]; 4], b: &barrier::Barrier) -> [[f64; 3]; 4] {
    let (feature, s) = match p.kind {
        PairKind::VertexFace => point_triangle(x),
        PairKind::EdgeEdge => segment_segment(x),
    };
    gradient_at(p, x, b, feature, s)
}

/// [`pair_gradient`] with the pair's closest features and squared distance already found.
fn gradient_at(
    p: &Pair,
    x: &[[f64; 3]; 4],
    b: &barrier::Barrier,
    feature: Closest,
    s: f64,
) -> [[f64; 3]; 4] {
    let mut g = [[0.0; 3]; 4];
    let Some((e, e1, _)) = b.of_squared(s) else {
        return g;
    };
    if e1 == 0.0 {
        return g;
    }
    // ∂s in closed form; for edges, the mollifier's factor and its gradient too
    // (∂|u × v|²/∂u = 2 |v|² u − 2 (u·v) v, u = x₁ − x₀, and likewise for v = x₃ − x₂).
    let ds = squared_gradient(feature, x);
    match p.kind {
        PairKind::VertexFace => {
            for a in 0..4 {
                for c in 0..3 {
                    g[a][c] = e1 * ds[a][c];
                }
            }
        }
        PairKind::EdgeEdge => {
            let (u, v) = (sub(x[1], x[0]), sub(x[3], x[2]));
            let (uu, uv, vv) = (dot(u, u), dot(u, v), dot(v, v));
            let cs = cross_len_sq(u, v);
            let (m, m1, _) = barrier::mollifier(cs, p.eps);
            let du: [f64; 3] = std::array::from_fn(|c| 2.0 * (vv * u[c] - uv * v[c]));
            let dv: [f64; 3] = std::array::from_fn(|c| 2.0 * (uu * v[c] - uv * u[c]));
            let dcs = [du.map(|c| -c), du, dv.map(|c| -c), dv];
            for a in 0..4 {
                for c in 0..3 {
                    g[a][c] = m * e1 * ds[a][c] + m1 * dcs[a][c] * e;
                }
            }
        }
    }
    g
}

/// |u × v|², as the jets compute it (the cross product's squared length).
fn cross_len_sq(u: [f64; 3], v: [f64; 3]) -> f64 {
    let n = cross(u, v);
    dot(n, n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::barrier::{pair_jet, Barrier};
    use crate::test_rng::Rng;

    #[test]
    fn the_explicit_gradient_is_the_jets() {
        let b = Barrier {
            thickness: 0.1,
            stiffness: 2.0,
        };
        let mut rng = Rng(31);
        let mut checked = 0;
        while checked < 60 {
            let kind = if checked % 2 == 0 {
                PairKind::VertexFace
            } else {
                PairKind::EdgeEdge
            };
            let mut x: [[f64; 3]; 4] =
                std::array::from_fn(|_| std::array::from_fn(|_| rng.unit() - 0.5));
            for p in x.iter_mut() {
                p[2] *= 0.05;
            }
            x[0][2] += 0.07;
            x[1][2] += 0.07 * (kind == PairKind::EdgeEdge) as u8 as f64;
            let eps = barrier::mollifier_threshold(&x);
            let Some(j) = pair_jet(kind, &x, eps, &b) else {
                continue;
            };
            if j.v == 0.0 {
                continue;
            }
            let p = Pair {
                kind,
                nodes: [0, 1, 2, 3],
                eps,
            };
            let g = pair_gradient(&p, &x, &b);
            let scale = j.g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..12 {
                assert!(
                    (g[k / 3][k % 3] - j.g[k]).abs() <= 1e-12 * scale,
                    "{kind:?} {k}"
                );
            }
            checked += 1;
        }
    }
}
