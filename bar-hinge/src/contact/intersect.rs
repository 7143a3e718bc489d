//! Counting the layers that pass through each other: pairs of vertex-disjoint triangles that
//! cross, for any state of any solver (and for folded FOLD input). Two triangles cross when
//! an edge of one passes through the other: both its ends farther than the tolerance from
//! the other's plane, on opposite sides, and the crossing point inside the other by more
//! than the tolerance. Triangles that only touch, or lie in one plane, within the tolerance
//! do not count: with zero thickness a flat fold's coplanar layers are not a crossing.

use super::broad::{Aabb, Grid};
use super::distance::{cross, dot, sub};

/// Whether the segment `p q` passes through the triangle `t` by more than `tol`.
pub fn segment_crosses_triangle(p: [f64; 3], q: [f64; 3], t: &[[f64; 3]; 3], tol: f64) -> bool {
    let n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
    let len = dot(n, n).sqrt();
    if len == 0.0 {
        return false;
    }
    let n = n.map(|v| v / len);
    let (dp, dq) = (dot(sub(p, t[0]), n), dot(sub(q, t[0]), n));
    if !((dp > tol && dq < -tol) || (dp < -tol && dq > tol)) {
        return false;
    }
    let s = dp / (dp - dq);
    let x: [f64; 3] = std::array::from_fn(|c| p[c] + s * (q[c] - p[c]));
    (0..3).all(|k| {
        let (u, v) = (t[k], t[(k + 1) % 3]);
        let e = sub(v, u);
        let el = dot(e, e).sqrt();
        el > 0.0 && dot(cross(e, sub(x, u)), n) / el > tol
    })
}

/// Whether triangles `a` and `b` cross (see the module doc).
pub fn triangles_cross(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3], tol: f64) -> bool {
    (0..3).any(|k| segment_crosses_triangle(a[k], a[(k + 1) % 3], b, tol))
        || (0..3).any(|k| segment_crosses_triangle(b[k], b[(k + 1) % 3], a, tol))
}

/// The pairs of vertex-disjoint triangles of `faces` at positions `x` that cross by more
/// than `tol` (same units as `x`), each as `(lower face, higher face)`, ascending; found
/// through the grid of [`super::broad`], not by testing every pair.
pub fn intersecting_pairs(x: &[[f64; 3]], faces: &[[u32; 3]], tol: f64) -> Vec<(u32, u32)> {
    let tri = |f: usize| faces[f].map(|i| x[i as usize]);
    let boxes: Vec<Aabb> = (0..faces.len()).map(|f| Aabb::of(tri(f))).collect();
    let grid = Grid::new(boxes.clone());
    let mut out = Vec::new();
    let mut near = Vec::new();
    for (f, b) in boxes.iter().enumerate() {
        grid.query(b, &mut near);
        for &g in near.iter().filter(|&&g| g as usize > f) {
            let (fa, fb) = (faces[f], faces[g as usize]);
            if fa.iter().any(|v| fb.contains(v)) {
                continue;
            }
            if triangles_cross(&tri(f), &tri(g as usize), tol) {
                out.push((f as u32, g));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Rng;

    /// An independent test: the separating axis theorem (two triangles are disjoint iff
    /// one of the 11 axes, the two normals and the 9 edge–edge cross products, separates
    /// their projections). Exact for triangles in general position.
    fn sat_intersect(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> bool {
        let mut axes = vec![
            cross(sub(a[1], a[0]), sub(a[2], a[0])),
            cross(sub(b[1], b[0]), sub(b[2], b[0])),
        ];
        for i in 0..3 {
            for j in 0..3 {
                axes.push(cross(sub(a[(i + 1) % 3], a[i]), sub(b[(j + 1) % 3], b[j])));
            }
        }
        !axes.iter().any(|ax| {
            let pa = a.map(|p| dot(p, *ax));
            let pb = b.map(|p| dot(p, *ax));
            let (amin, amax) = (
                pa.iter().cloned().fold(f64::INFINITY, f64::min),
                pa.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            );
            let (bmin, bmax) = (
                pb.iter().cloned().fold(f64::INFINITY, f64::min),
                pb.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            );
            amax < bmin || bmax < amin
        })
    }

    #[test]
    fn the_crossing_test_agrees_with_separating_axes_on_random_triangles() {
        let mut rng = Rng(17);
        let mut crossing = 0;
        for _ in 0..20_000 {
            let t = || -> [[f64; 3]; 3] { [[0.0; 3]; 3] };
            let mut a = t();
            let mut b = t();
            for p in a.iter_mut().chain(b.iter_mut()) {
                *p = std::array::from_fn(|_| rng.unit());
            }
            let ours = triangles_cross(&a, &b, 0.0);
            assert_eq!(ours, sat_intersect(&a, &b), "{a:?} {b:?}");
            crossing += ours as usize;
        }
        // Both outcomes were exercised.
        assert!(crossing > 1000 && crossing < 19_000, "{crossing}");
    }

    #[test]
    fn the_grid_count_equals_the_brute_force_count() {
        // Random small triangles in a box, vertex-disjoint by construction except where a
        // shared vertex is planted: the grid must find what testing every pair finds.
        let mut rng = Rng(23);
        let mut x = Vec::new();
        let mut faces = Vec::new();
        for f in 0..300u32 {
            let c: [f64; 3] = std::array::from_fn(|_| rng.unit());
            for _ in 0..3 {
                x.push(std::array::from_fn(|k| c[k] + 0.15 * (rng.unit() - 0.5)));
            }
            let mut tri = [3 * f, 3 * f + 1, 3 * f + 2];
            if f % 7 == 6 {
                tri[0] = 3 * (f - 1);
            }
            faces.push(tri);
        }
        let pairs = intersecting_pairs(&x, &faces, 0.0);
        let mut brute = Vec::new();
        for f in 0..faces.len() {
            for g in f + 1..faces.len() {
                if faces[f].iter().any(|v| faces[g].contains(v)) {
                    continue;
                }
                let t = |f: usize| faces[f].map(|i| x[i as usize]);
                if sat_intersect(&t(f), &t(g)) {
                    brute.push((f as u32, g as u32));
                }
            }
        }
        assert!(!brute.is_empty());
        assert_eq!(pairs, brute);
    }

    #[test]
    fn touching_and_coplanar_layers_do_not_count() {
        let a = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        // Coplanar, overlapping.
        let b = [[0.2, 0.2, 0.0], [1.2, 0.2, 0.0], [0.2, 1.2, 0.0]];
        assert!(!triangles_cross(&a, &b, 1e-9));
        // A vertex resting on the face.
        let c = [[0.2, 0.2, 0.0], [0.3, 0.2, 1.0], [0.2, 0.3, 1.0]];
        assert!(!triangles_cross(&a, &c, 1e-9));
        // Through it.
        let d = [[0.2, 0.2, -0.1], [0.3, 0.2, 1.0], [0.2, 0.3, 1.0]];
        assert!(triangles_cross(&a, &d, 1e-9));
    }
}
