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
//! The pairs are those within `h` plus a margin ([`MARGIN`] `h`) of the positions where they
//! were last found; no node moves by more than an eighth of the margin in a step or a run
//! ([`STEP`]), and they are found again once some node has drifted by three eighths
//! ([`REFRESH`]), so a pair that is not listed is always farther apart than `h` (and cannot
//! cross). Between searches a listed pair is measured again only when its distance when
//! found, less twice the largest drift since, no longer keeps it beyond `h`.

use super::barrier::{self, PairKind};
use super::distance::{point_triangle, segment_segment, squared};
use super::{Contact, Pair};
use crate::implicit::real::{Dual, V3};
use glam::Vec3;

/// The search margin in thicknesses: pairs within `(1 + MARGIN) h` are listed, and found
/// again once a node has drifted by [`REFRESH`] of the margin.
pub const MARGIN: f64 = 4.0;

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
    /// Each pair's distance when it was found.
    found_at: Vec<f64>,
    anchor: Vec<[f64; 3]>,
    /// Nodes whose displacement the last step limited.
    pub limited: usize,
    /// Pair searches so far.
    pub searches: u64,
    /// Free runs so far ([`ExplicitContact::free_run_limits`] that found no pair within `h`).
    pub free_runs: u64,
}

impl ExplicitContact {
    /// Contact for `contact`'s mesh; the pairs are found at the first step.
    pub fn new(contact: Contact) -> ExplicitContact {
        ExplicitContact {
            contact,
            pairs: Vec::new(),
            found_at: Vec::new(),
            anchor: Vec::new(),
            limited: 0,
            searches: 0,
            free_runs: 0,
        }
    }

    fn margin(&self) -> f64 {
        MARGIN * self.contact.barrier.thickness
    }

    /// The pairs listed now.
    pub fn pairs(&self) -> &[Pair] {
        &self.pairs
    }

    /// Finds the pairs again when some node has drifted by a quarter of the margin since
    /// they were found; returns the largest drift since then.
    fn refresh(&mut self, x: &[[f64; 3]]) -> f64 {
        let limit = REFRESH * self.margin();
        let drift = if self.anchor.len() == x.len() {
            x.iter()
                .zip(&self.anchor)
                .map(|(p, a)| (0..3).map(|c| (p[c] - a[c]).powi(2)).sum::<f64>())
                .fold(0.0, f64::max)
                .sqrt()
        } else {
            f64::INFINITY
        };
        if drift <= limit {
            return drift;
        }
        let reach = self.contact.barrier.thickness + self.margin();
        self.pairs = self.contact.pairs(x, None, reach);
        self.found_at = self
            .pairs
            .iter()
            .map(|p| barrier::pair_squared_distance(p.kind, &p.nodes.map(|i| x[i as usize])).sqrt())
            .collect();
        self.anchor = x.to_vec();
        self.searches += 1;
        0.0
    }

    /// Before a free run from `x0` (steps without the barrier, [`crate::CpuSolver`]'s):
    /// `None` when some listed pair is within `h` (its force is due: step by step then);
    /// otherwise each node's limit on its motion over the run, 0.45 of the smallest
    /// distance beyond `h` of its pairs (at most [`STEP`] margins). Within those limits no
    /// pair comes within `h`, so the barrier's force stays zero all along the run, and the
    /// run is the contact-free dynamics.
    pub fn free_run_limits(&mut self, x0: &[Vec3], fixed: &[bool]) -> Option<Vec<f64>> {
        let x: Vec<[f64; 3]> = x0.iter().map(|p| p.as_dvec3().to_array()).collect();
        let drift = self.refresh(&x);
        let h = self.contact.barrier.thickness;
        let mut cap = vec![STEP * self.margin(); x.len()];
        for (p, &d0) in self.pairs.iter().zip(&self.found_at) {
            let mut d = d0 - 2.0 * drift;
            if d < h {
                d = barrier::pair_squared_distance(p.kind, &p.nodes.map(|i| x[i as usize])).sqrt();
                if d < h {
                    return None;
                }
            }
            for &n in &p.nodes {
                cap[n as usize] = cap[n as usize].min(0.45 * (d - h));
            }
        }
        for (c, &f) in cap.iter_mut().zip(fixed) {
            if f {
                *c = f64::INFINITY;
            }
        }
        self.free_runs += 1;
        Some(cap)
    }

    /// After an unconstrained step from `x0` to `pos`, `vel` (time step `dt`): adds the
    /// barrier's force at `x0` and limits every free node's displacement (see the module
    /// doc). Fixed nodes are left alone.
    ///
    /// A pair found at distance `d₀` is at least `d₀ − 2 δ` apart once no node has drifted
    /// by more than `δ`: only the pairs that bound lets within `h` are measured again (their
    /// force and their exact gap); for the others the bound is their gap.
    pub fn correct(
        &mut self,
        x0: &[Vec3],
        pos: &mut [Vec3],
        vel: &mut [Vec3],
        fixed: &[bool],
        dt: f32,
    ) {
        let x: Vec<[f64; 3]> = x0.iter().map(|p| p.as_dvec3().to_array()).collect();
        let drift = self.refresh(&x);
        let b = self.contact.barrier;
        let core = b.core();
        let mut f = vec![[0.0; 3]; x.len()];
        let mut cap = vec![STEP * self.margin(); x.len()];
        for (p, &d0) in self.pairs.iter().zip(&self.found_at) {
            let mut d = d0 - 2.0 * drift;
            if d < b.thickness {
                d = barrier::pair_squared_distance(p.kind, &p.nodes.map(|i| x[i as usize])).sqrt();
                add_force(&mut f, p, &x, &b);
            }
            let gap = (d - core).max(0.0);
            for &n in &p.nodes {
                cap[n as usize] = cap[n as usize].min(0.45 * gap);
            }
        }
        let dt = dt as f64;
        self.limited = 0;
        for i in 0..x.len() {
            if fixed[i] {
                continue;
            }
            let mut v = vel[i].as_dvec3();
            let fi = glam::DVec3::from(f[i]);
            v += fi * dt;
            let start = x0[i].as_dvec3();
            let mut d = pos[i].as_dvec3() - start + fi * dt * dt;
            let len = d.length();
            if len > cap[i] {
                d *= cap[i] / len;
                v = d / dt;
                self.limited += 1;
            }
            pos[i] = (start + d).as_vec3();
            vel[i] = v.as_vec3();
        }
    }
}

fn add_force(f: &mut [[f64; 3]], p: &Pair, x: &[[f64; 3]], b: &barrier::Barrier) {
    let g = pair_gradient(p, &p.nodes.map(|i| x[i as usize]), b);
    for (a, &n) in p.nodes.iter().enumerate() {
        for c in 0..3 {
            f[n as usize][c] -= g[a][c];
        }
    }
}

/// A pair's barrier gradient over its four nodes (zero beyond `h`; the energy is infinite
/// inside the core, where the gradient is left zero: the displacement limit keeps every
/// pair out of it).
pub fn pair_gradient(p: &Pair, x: &[[f64; 3]; 4], b: &barrier::Barrier) -> [[f64; 3]; 4] {
    let mut g = [[0.0; 3]; 4];
    let (feature, s) = match p.kind {
        PairKind::VertexFace => point_triangle(x),
        PairKind::EdgeEdge => segment_segment(x),
    };
    let Some((e, e1, _)) = b.of_squared(s) else {
        return g;
    };
    if e1 == 0.0 {
        return g;
    }
    // ∂s along each coordinate, by dual numbers; for edges, the mollifier's factor and its
    // gradient too.
    let cross_sq = |y: &[V3<Dual>; 4]| (y[1] - y[0]).cross(y[3] - y[2]).length_squared();
    for a in 0..4 {
        for c in 0..3 {
            let y: [V3<Dual>; 4] = std::array::from_fn(|k| {
                V3(std::array::from_fn(|j| {
                    Dual::new(x[k][j], if k == a && j == c { 1.0 } else { 0.0 })
                }))
            });
            let ds = squared(feature, &y).d;
            g[a][c] = match p.kind {
                PairKind::VertexFace => e1 * ds,
                PairKind::EdgeEdge => {
                    let cs = cross_sq(&y);
                    let (m, m1, _) = barrier::mollifier(cs.v, p.eps);
                    m * e1 * ds + m1 * cs.d * e
                }
            };
        }
    }
    g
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
