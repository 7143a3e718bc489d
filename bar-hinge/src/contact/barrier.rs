//! The contact barrier of a pair, after Incremental Potential Contact (Li et al. 2020) with
//! the thickness offset of its codimensional form (Li et al. 2021): zero at distances of
//! the thickness `h` and beyond, growing without bound as the distance falls to `h / 2`.
//!
//! With the gap `t = (d − h/2) / (h/2)` (1 at `d = h`, 0 at `d = h/2`), a pair's energy is
//! `κ B(t)`, `B(t) = −(t − 1)² ln t`: `B`, `B'` and `B''` vanish at `t = 1` (the energy is
//! C² where it switches on) and `B → ∞` as `t → 0`. Edge–edge pairs are multiplied by
//! IPC's mollifier `m(c)`, `c = |e₀ × e₁|²`, `m = (2 − c/ε) c/ε` below `ε = 10⁻³ |e₀|²|e₁|²`
//! (rest lengths) and 1 above: nearly parallel edges hand over smoothly to the
//! vertex–triangle pairs that cover them, and their (singular) line–line distance never
//! matters.

use super::distance::{point_triangle, segment_segment, squared_jet, variables, Closest};
use super::jet::{Jet, VARS};
use crate::implicit::real::V3;

/// The barrier's shape: where it acts and how stiff it is (model units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Barrier {
    /// The sheet thickness `h`: pairs closer than this repel.
    pub thickness: f64,
    /// `κ`, the energy scale.
    pub stiffness: f64,
}

/// Vertex–triangle (node 0 against the triangle of nodes 1, 2, 3) or edge–edge (nodes 0, 1
/// against nodes 2, 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PairKind {
    /// A node against a triangle.
    VertexFace,
    /// A segment against a segment.
    EdgeEdge,
}

impl Barrier {
    /// `κ` following a change of `k_fold` from `old` to `new` (κ is proportional to it,
    /// [`super::ContactOptions::stiffness`]); unchanged where `old` is not positive.
    pub fn follow_fold_stiffness(&mut self, old: f64, new: f64) {
        if old > 0.0 {
            self.stiffness *= new / old;
        }
    }

    /// The distance no pair may reach: `h / 2`.
    pub fn core(&self) -> f64 {
        0.5 * self.thickness
    }

    /// `κ B` and its first two derivatives with respect to the squared distance `s`; `None`
    /// at or inside the core (the energy is infinite there), zeros at or beyond `h`.
    pub fn of_squared(&self, s: f64) -> Option<(f64, f64, f64)> {
        let d = s.sqrt();
        let core = self.core();
        if d <= core {
            return None;
        }
        if d >= self.thickness {
            return Some((0.0, 0.0, 0.0));
        }
        let gap = self.thickness - core;
        let t = (d - core) / gap;
        let ln = t.ln();
        let b = -(t - 1.0) * (t - 1.0) * ln;
        let b1 = -2.0 * (t - 1.0) * ln - (t - 1.0) * (t - 1.0) / t;
        let b2 = -2.0 * ln - 4.0 * (t - 1.0) / t + (t - 1.0) * (t - 1.0) / (t * t);
        // t(s) = (√s − core) / gap.
        let t1 = 0.5 / (gap * d);
        let t2 = -0.25 / (gap * d * s);
        let k = self.stiffness;
        Some((k * b, k * b1 * t1, k * (b2 * t1 * t1 + b1 * t2)))
    }
}

/// The mollifier's threshold `ε` of an edge–edge pair from its rest positions.
pub fn mollifier_threshold(rest: &[[f64; 3]; 4]) -> f64 {
    let l = |a: usize, b: usize| {
        (0..3)
            .map(|c| (rest[b][c] - rest[a][c]).powi(2))
            .sum::<f64>()
    };
    1e-3 * l(0, 1) * l(2, 3)
}

pub(crate) fn closest(kind: PairKind, x: &[[f64; 3]; 4]) -> (Closest, f64) {
    match kind {
        PairKind::VertexFace => point_triangle(x),
        PairKind::EdgeEdge => segment_segment(x),
    }
}

/// The squared distance of a pair.
pub fn pair_squared_distance(kind: PairKind, x: &[[f64; 3]; 4]) -> f64 {
    closest(kind, x).1
}

/// IPC's mollifier `m(c)` and its first two derivatives (see the module doc).
pub(crate) fn mollifier(c: f64, eps: f64) -> (f64, f64, f64) {
    if c >= eps || eps <= 0.0 {
        return (1.0, 0.0, 0.0);
    }
    let r = c / eps;
    ((2.0 - r) * r, (2.0 - 2.0 * r) / eps, -2.0 / (eps * eps))
}

fn cross_squared(x: &[[f64; 3]; 4]) -> f64 {
    let v = x.map(V3::<f64>::of);
    (v[1] - v[0]).cross(v[3] - v[2]).length_squared()
}

/// A pair's barrier energy at `x`: `f64::INFINITY` inside the core. `eps` is the
/// mollifier's threshold (edge–edge pairs only, [`mollifier_threshold`]).
pub fn pair_energy(kind: PairKind, x: &[[f64; 3]; 4], eps: f64, b: &Barrier) -> f64 {
    let s = pair_squared_distance(kind, x);
    let Some((e, _, _)) = b.of_squared(s) else {
        return f64::INFINITY;
    };
    if e == 0.0 || kind == PairKind::VertexFace {
        return e;
    }
    mollifier(cross_squared(x), eps).0 * e
}

/// A pair's energy with its gradient and Hessian over the 12 coordinates (row-major, not
/// projected); `None` inside the core, a zero jet beyond `h`.
pub fn pair_jet(kind: PairKind, x: &[[f64; 3]; 4], eps: f64, b: &Barrier) -> Option<Jet> {
    let (feature, s) = closest(kind, x);
    let (e0, e1, e2) = b.of_squared(s)?;
    if e0 == 0.0 && e1 == 0.0 {
        return Some(Jet::constant(0.0));
    }
    let e = squared_jet(feature, x).map(e0, e1, e2);
    if kind == PairKind::VertexFace {
        return Some(e);
    }
    let c = cross_squared(x);
    let (m0, m1, m2) = mollifier(c, eps);
    if m1 == 0.0 && m2 == 0.0 {
        return Some(e);
    }
    let vars = variables(x);
    let cj = (vars[1] - vars[0])
        .cross(vars[3] - vars[2])
        .length_squared();
    Some(cj.map(m0, m1, m2) * e)
}

/// The pair's Hessian projected to positive semidefinite (its negative eigenvalues clamped).
pub fn projected_hessian(j: &Jet) -> Vec<f64> {
    let mut h = j.h.to_vec();
    crate::implicit::elements::project_psd(&mut h, VARS);
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Rng;

    const B: Barrier = Barrier {
        thickness: 0.1,
        stiffness: 2.0,
    };

    #[test]
    fn the_barrier_is_zero_beyond_the_thickness_and_unbounded_at_the_core() {
        assert_eq!(B.of_squared(0.1f64.powi(2)), Some((0.0, 0.0, 0.0)));
        assert_eq!(B.of_squared(0.2f64.powi(2)), Some((0.0, 0.0, 0.0)));
        assert_eq!(B.of_squared(0.05f64.powi(2)), None);
        // C¹ at h: just inside, value and slope are small of second and first order.
        let (e, g, _) = B.of_squared((0.1f64 - 1e-6).powi(2)).unwrap();
        assert!(e < 1e-8 && g.abs() < 1e-3, "{e} {g}");
        // Monotone and growing without bound toward the core.
        let mut last = 0.0;
        for k in 1..60 {
            let d = 0.05 + 0.05 * 0.8f64.powi(k);
            let (e, g, _) = B.of_squared(d * d).unwrap();
            assert!(e > last && g < 0.0, "{d}: {e} {g}");
            last = e;
        }
        assert!(last > 10.0 * B.stiffness, "{last}");
    }

    #[test]
    fn the_derivatives_in_the_squared_distance_are_those_of_the_value() {
        for d in [0.051, 0.06, 0.075, 0.09, 0.099] {
            let s = d * d;
            let (_, g, h) = B.of_squared(s).unwrap();
            let eps = 1e-9;
            let e = |s: f64| B.of_squared(s).unwrap().0;
            let de = |s: f64| B.of_squared(s).unwrap().1;
            let fd = (e(s + eps) - e(s - eps)) / (2.0 * eps);
            let fd2 = (de(s + eps) - de(s - eps)) / (2.0 * eps);
            assert!((fd - g).abs() < 1e-5 * g.abs(), "{d}: {fd} {g}");
            assert!((fd2 - h).abs() < 1e-5 * h.abs(), "{d}: {fd2} {h}");
        }
    }

    /// Random pairs in the barrier's active range: the jet's gradient and Hessian against
    /// central differences of the energy (value) and of the jet's gradient. Relative error
    /// below 1e-5 as the issue asks, with steps of 1e-7 on distances of order 0.07 (the
    /// truncation error, about (1e-7 / 0.02)² of the barrier's curvature scale, is 1e-11).
    #[test]
    fn pair_gradients_and_hessians_match_finite_differences() {
        let mut rng = Rng(21);
        let mut checked = [0usize; 2];
        while checked.iter().any(|&c| c < 40) {
            let kind = if checked[0] < 40 {
                PairKind::VertexFace
            } else {
                PairKind::EdgeEdge
            };
            let mut x: [[f64; 3]; 4] =
                std::array::from_fn(|_| std::array::from_fn(|_| rng.unit() - 0.5));
            // Pull node 0 (and 1, for edges) close to the other primitive.
            for a in 0..4 {
                x[a][2] *= 0.05;
            }
            x[0][2] += 0.06 + 0.03 * rng.unit();
            if kind == PairKind::EdgeEdge {
                x[1][2] = x[0][2] + 0.02 * (rng.unit() - 0.5);
            }
            let s = pair_squared_distance(kind, &x);
            if !(s.sqrt() > 0.055 && s.sqrt() < 0.095) {
                continue;
            }
            let eps_m = mollifier_threshold(&x);
            let Some(j) = pair_jet(kind, &x, eps_m, &B) else {
                continue;
            };
            let step = 1e-7;
            let mut ok = true;
            for k in 0..VARS {
                let (mut p, mut m) = (x, x);
                p[k / 3][k % 3] += step;
                m[k / 3][k % 3] -= step;
                // Keep to pairs whose closest features do not switch within the stencil.
                let (fp, fm) = (closest(kind, &p).0, closest(kind, &m).0);
                if fp != closest(kind, &x).0 || fm != fp {
                    ok = false;
                    break;
                }
            }
            if !ok {
                continue;
            }
            let scale_g = j.g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let scale_h = j.h.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for k in 0..VARS {
                let (mut p, mut m) = (x, x);
                p[k / 3][k % 3] += step;
                m[k / 3][k % 3] -= step;
                let fd = (pair_energy(kind, &p, eps_m, &B) - pair_energy(kind, &m, eps_m, &B))
                    / (2.0 * step);
                assert!(
                    (fd - j.g[k]).abs() <= 1e-5 * scale_g,
                    "{kind:?} g[{k}] {fd} {}",
                    j.g[k]
                );
                let (jp, jm) = (
                    pair_jet(kind, &p, eps_m, &B).unwrap(),
                    pair_jet(kind, &m, eps_m, &B).unwrap(),
                );
                for i in 0..VARS {
                    let fd = (jp.g[i] - jm.g[i]) / (2.0 * step);
                    let h = j.h[i * VARS + k];
                    assert!(
                        (fd - h).abs() <= 1e-5 * scale_h,
                        "{kind:?} h[{i},{k}] {fd} {h}"
                    );
                }
            }
            checked[kind as usize] += 1;
        }
    }

    #[test]
    fn the_projected_hessian_is_positive_semidefinite() {
        let x = [
            [0.2, 0.1, 0.07],
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let j = pair_jet(PairKind::VertexFace, &x, 0.0, &B).unwrap();
        let h = projected_hessian(&j);
        let (lambda, _) = crate::implicit::elements::symmetric_eigen(&h, VARS);
        let top = lambda.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(lambda.iter().all(|&l| l >= -1e-12 * top), "{lambda:?}");
        assert!(top > 0.0);
    }
}
