//! Distances between the primitives of a contact pair: a point and a triangle, two
//! segments. Each is classified first (which features are closest: the triangle's plane, an
//! edge's line, a vertex; two lines), and then computed by that feature's smooth formula, so
//! that its derivatives on [`Jet`]s are exact where the classification holds (the approach
//! of Incremental Potential Contact, Li et al. 2020). All distances are squared.

use super::jet::Jet;
use crate::implicit::real::{Real, V3};

/// Which features of a pair are closest, with the pair's local node numbers (0..4): the
/// point or the first segment's nodes first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Closest {
    /// Node to node.
    PointPoint(usize, usize),
    /// Node to the line through two nodes.
    PointLine(usize, usize, usize),
    /// Node 0 to the plane of nodes 1, 2, 3.
    PointPlane,
    /// The line of nodes 0, 1 to the line of nodes 2, 3.
    LineLine,
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The squared distance of the feature pair `kind` over the pair's nodes `x`, on any
/// [`Real`]: the smooth formula of that pair of features.
pub fn squared<T: Real>(kind: Closest, x: &[V3<T>; 4]) -> T {
    match kind {
        Closest::PointPoint(i, j) => (x[i] - x[j]).length_squared(),
        Closest::PointLine(p, a, b) => {
            let e = x[b] - x[a];
            (x[a] - x[p]).cross(x[b] - x[p]).length_squared() / e.length_squared()
        }
        Closest::PointPlane => {
            let n = (x[2] - x[1]).cross(x[3] - x[1]);
            let s = (x[0] - x[1]).dot(n);
            s * s / n.length_squared()
        }
        Closest::LineLine => {
            let n = (x[1] - x[0]).cross(x[3] - x[2]);
            let s = (x[2] - x[0]).dot(n);
            s * s / n.length_squared()
        }
    }
}

/// The gradient of [`squared`] for `kind` at `x` over the pair's four nodes, in closed form:
/// each formula is the squared length of `r`, from the closest point of one feature to
/// that of the other, whose parameters are stationary, so the gradient on a node is `±2 r`
/// times that node's weight in its closest point (the same values as the jets, at a
/// fraction of their cost).
pub fn squared_gradient(kind: Closest, x: &[[f64; 3]; 4]) -> [[f64; 3]; 4] {
    let mut g = [[0.0; 3]; 4];
    let mut put = |k: usize, w: f64, r: [f64; 3]| {
        for c in 0..3 {
            g[k][c] += 2.0 * w * r[c];
        }
    };
    match kind {
        Closest::PointPoint(i, j) => {
            let r = sub(x[i], x[j]);
            put(i, 1.0, r);
            put(j, -1.0, r);
        }
        Closest::PointLine(p, a, b) => {
            let e = sub(x[b], x[a]);
            let t = dot(sub(x[p], x[a]), e) / dot(e, e);
            let q: [f64; 3] = std::array::from_fn(|c| x[a][c] + t * e[c]);
            let r = sub(x[p], q);
            put(p, 1.0, r);
            put(a, -(1.0 - t), r);
            put(b, -t, r);
        }
        Closest::PointPlane => {
            let (e1, e2) = (sub(x[2], x[1]), sub(x[3], x[1]));
            let n = cross(e1, e2);
            let nn = dot(n, n);
            let w = sub(x[0], x[1]);
            let (b2, b3) = (dot(cross(w, e2), n) / nn, dot(cross(e1, w), n) / nn);
            let r = n.map(|c| c * dot(w, n) / nn);
            put(0, 1.0, r);
            put(1, -(1.0 - b2 - b3), r);
            put(2, -b2, r);
            put(3, -b3, r);
        }
        Closest::LineLine => {
            let (u, v, w) = (sub(x[1], x[0]), sub(x[3], x[2]), sub(x[0], x[2]));
            let (a, b, c, d, e) = (dot(u, u), dot(u, v), dot(v, v), dot(u, w), dot(v, w));
            let den = a * c - b * b;
            let (s, t) = ((b * e - c * d) / den, (a * e - b * d) / den);
            let r: [f64; 3] = std::array::from_fn(|k| w[k] + s * u[k] - t * v[k]);
            put(0, 1.0 - s, r);
            put(1, s, r);
            put(2, -(1.0 - t), r);
            put(3, -t, r);
        }
    }
    g
}

/// Point `p` to the segment `a b`: the closest features and the squared distance.
fn point_segment(x: &[[f64; 3]; 4], p: usize, a: usize, b: usize) -> (Closest, f64) {
    let e = sub(x[b], x[a]);
    let ee = dot(e, e);
    let t = if ee > 0.0 {
        dot(sub(x[p], x[a]), e) / ee
    } else {
        0.0
    };
    let kind = if t <= 0.0 {
        Closest::PointPoint(p, a)
    } else if t >= 1.0 {
        Closest::PointPoint(p, b)
    } else {
        Closest::PointLine(p, a, b)
    };
    (kind, squared_f64(kind, x))
}

/// [`squared`] on `f64`, on plain arrays: the same operations in the same order (so the same
/// bits), without the generic vectors' conversions, in the pair measures' inner loop.
fn squared_f64(kind: Closest, x: &[[f64; 3]; 4]) -> f64 {
    match kind {
        Closest::PointPoint(i, j) => {
            let r = sub(x[i], x[j]);
            dot(r, r)
        }
        Closest::PointLine(p, a, b) => {
            let e = sub(x[b], x[a]);
            let c = cross(sub(x[a], x[p]), sub(x[b], x[p]));
            dot(c, c) / dot(e, e)
        }
        Closest::PointPlane => {
            let n = cross(sub(x[2], x[1]), sub(x[3], x[1]));
            let s = dot(sub(x[0], x[1]), n);
            s * s / dot(n, n)
        }
        Closest::LineLine => {
            let n = cross(sub(x[1], x[0]), sub(x[3], x[2]));
            let s = dot(sub(x[2], x[0]), n);
            s * s / dot(n, n)
        }
    }
}

fn nearest(options: impl IntoIterator<Item = (Closest, f64)>) -> (Closest, f64) {
    options
        .into_iter()
        .fold((Closest::PointPoint(0, 1), f64::INFINITY), |best, o| {
            if o.1 < best.1 {
                o
            } else {
                best
            }
        })
}

/// Node 0 to the triangle of nodes 1, 2, 3: the closest features and the squared distance.
pub fn point_triangle(x: &[[f64; 3]; 4]) -> (Closest, f64) {
    let (e1, e2) = (sub(x[2], x[1]), sub(x[3], x[1]));
    let n = cross(e1, e2);
    let nn = dot(n, n);
    let scale = dot(e1, e1).max(dot(e2, e2));
    if nn > 1e-24 * scale * scale {
        // Barycentric coordinates of the projection: inside, the plane is closest.
        let w = sub(x[0], x[1]);
        let b2 = dot(cross(w, e2), n) / nn;
        let b3 = dot(cross(e1, w), n) / nn;
        if b2 >= 0.0 && b3 >= 0.0 && b2 + b3 <= 1.0 {
            return (Closest::PointPlane, squared_f64(Closest::PointPlane, x));
        }
    }
    nearest([
        point_segment(x, 0, 1, 2),
        point_segment(x, 0, 2, 3),
        point_segment(x, 0, 3, 1),
    ])
}

/// The segment of nodes 0, 1 to that of nodes 2, 3: the closest features and the squared
/// distance. Parallel (or nearly: sin² of their angle under 1e-12) segments are closest at
/// an end.
pub fn segment_segment(x: &[[f64; 3]; 4]) -> (Closest, f64) {
    let (u, v, w) = (sub(x[1], x[0]), sub(x[3], x[2]), sub(x[0], x[2]));
    let (a, b, c, d, e) = (dot(u, u), dot(u, v), dot(v, v), dot(u, w), dot(v, w));
    let den = a * c - b * b;
    if den > 1e-12 * a * c {
        let s = (b * e - c * d) / den;
        let t = (a * e - b * d) / den;
        if s > 0.0 && s < 1.0 && t > 0.0 && t < 1.0 {
            return (Closest::LineLine, squared_f64(Closest::LineLine, x));
        }
    }
    nearest([
        point_segment(x, 0, 2, 3),
        point_segment(x, 1, 2, 3),
        point_segment(x, 2, 0, 1),
        point_segment(x, 3, 0, 1),
    ])
}

/// The pair's nodes `x` as [`Jet`] variables, coordinate `3 node + axis`.
pub fn variables(x: &[[f64; 3]; 4]) -> [V3<Jet>; 4] {
    std::array::from_fn(|a| V3(std::array::from_fn(|c| Jet::variable(x[a][c], 3 * a + c))))
}

/// The squared distance of `kind` at `x` as a [`Jet`] over the pair's 12 coordinates.
pub fn squared_jet(kind: Closest, x: &[[f64; 3]; 4]) -> Jet {
    squared(kind, &variables(x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::jet::VARS;
    use crate::test_rng::Rng;

    /// The plain-array `f64` formulas are the generic ones to the bit, for every feature
    /// pair, on random nodes (the pair measures use the first, the jets the second).
    #[test]
    fn the_f64_formulas_are_the_generic_ones_bit_for_bit() {
        let mut rng = Rng(7);
        for _ in 0..500 {
            let x: [[f64; 3]; 4] =
                std::array::from_fn(|_| std::array::from_fn(|_| rng.unit() - 0.5));
            let v = x.map(V3::<f64>::of);
            for kind in [
                Closest::PointPoint(0, 2),
                Closest::PointPoint(3, 1),
                Closest::PointLine(0, 1, 2),
                Closest::PointLine(2, 3, 0),
                Closest::PointPlane,
                Closest::LineLine,
            ] {
                let (a, b) = (squared_f64(kind, &x), squared(kind, &v));
                assert_eq!(a.to_bits(), b.to_bits(), "{kind:?}: {a} against {b}");
            }
        }
    }

    /// The distance from a point to a triangle, by sampling the triangle densely: an
    /// independent upper bound that the exact distance must meet within the sampling step.
    fn sampled_point_triangle(x: &[[f64; 3]; 4]) -> f64 {
        let n = 200;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=n - i {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                let q: [f64; 3] = std::array::from_fn(|c| {
                    x[1][c] + s * (x[2][c] - x[1][c]) + t * (x[3][c] - x[1][c])
                });
                best = best.min(dot(sub(x[0], q), sub(x[0], q)).sqrt());
            }
        }
        best
    }

    fn sampled_segments(x: &[[f64; 3]; 4]) -> f64 {
        let n = 400;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=n {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                let p: [f64; 3] = std::array::from_fn(|c| x[0][c] + s * (x[1][c] - x[0][c]));
                let q: [f64; 3] = std::array::from_fn(|c| x[2][c] + t * (x[3][c] - x[2][c]));
                best = best.min(dot(sub(p, q), sub(p, q)).sqrt());
            }
        }
        best
    }

    fn random(rng: &mut Rng) -> [[f64; 3]; 4] {
        std::array::from_fn(|_| std::array::from_fn(|_| 2.0 * rng.unit() - 1.0))
    }

    #[test]
    fn classified_distances_match_sampled_ones() {
        let mut rng = Rng(5);
        for case in 0..200 {
            let x = random(&mut rng);
            // Sampling overestimates by at most the grid's half-diagonal: about 2/200 and
            // 2/400 of these unit-sized primitives.
            let (_, pt) = point_triangle(&x);
            let sampled = sampled_point_triangle(&x);
            assert!(
                pt.sqrt() <= sampled + 1e-12,
                "{case}: {} > {sampled}",
                pt.sqrt()
            );
            assert!(
                sampled - pt.sqrt() < 0.015,
                "{case}: {} vs {sampled}",
                pt.sqrt()
            );
            let (_, ss) = segment_segment(&x);
            let sampled = sampled_segments(&x);
            assert!(
                ss.sqrt() <= sampled + 1e-12,
                "{case}: {} > {sampled}",
                ss.sqrt()
            );
            assert!(
                sampled - ss.sqrt() < 0.01,
                "{case}: {} vs {sampled}",
                ss.sqrt()
            );
        }
    }

    #[test]
    fn parallel_and_degenerate_pairs_have_finite_distances() {
        // Parallel segments 0.3 apart, overlapping: closest at an end, exactly 0.3.
        let x = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.5, 0.3, 0.0],
            [1.5, 0.3, 0.0],
        ];
        let (kind, s) = segment_segment(&x);
        assert!(!matches!(kind, Closest::LineLine));
        assert!((s.sqrt() - 0.3).abs() < 1e-15, "{s}");
        // A triangle collapsed to a segment: the distance to that segment.
        let x = [
            [0.5, 0.2, 0.0],
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
        ];
        let (_, s) = point_triangle(&x);
        assert!((s.sqrt() - 0.2).abs() < 1e-15, "{s}");
    }

    #[test]
    fn the_closed_form_gradient_is_the_jets() {
        let mut rng = Rng(11);
        for case in 0..100 {
            for kind in [
                Closest::PointPoint(1, 3),
                Closest::PointLine(2, 0, 3),
                Closest::PointPlane,
                Closest::LineLine,
            ] {
                let x = random(&mut rng);
                let j = squared_jet(kind, &x);
                let g = squared_gradient(kind, &x);
                let scale = j.g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for k in 0..VARS {
                    // Both are exact derivatives of one formula, computed in different
                    // orders: they agree to rounding (relative to the largest component;
                    // divisions by a small |n|² or denominator cost digits, hence 1e-9).
                    assert!(
                        (g[k / 3][k % 3] - j.g[k]).abs() <= 1e-9 * scale,
                        "{case} {kind:?} {k}: {} vs {}",
                        g[k / 3][k % 3],
                        j.g[k]
                    );
                }
            }
        }
    }

    #[test]
    fn jets_give_the_gradient_of_each_formula() {
        let mut rng = Rng(9);
        for kind in [
            Closest::PointPoint(0, 2),
            Closest::PointLine(0, 1, 3),
            Closest::PointPlane,
            Closest::LineLine,
        ] {
            let x = random(&mut rng);
            let j = squared_jet(kind, &x);
            let eps = 1e-6;
            for k in 0..VARS {
                let (mut p, mut m) = (x, x);
                p[k / 3][k % 3] += eps;
                m[k / 3][k % 3] -= eps;
                let fd = (squared_f64(kind, &p) - squared_f64(kind, &m)) / (2.0 * eps);
                assert!(
                    (fd - j.g[k]).abs() < 1e-7 * (1.0 + fd.abs()),
                    "{kind:?} {k}"
                );
            }
        }
    }
}
