//! Ear clipping as Origami Simulator triangulates faces of five or more corners (it calls
//! the `earcut` library), for [`crate::Triangulation::App`]: the same ring, the same start,
//! the same order of ears, so that the same face gives the same triangles.
//!
//! The rules, as the app applies them to one face (its corners listed as the app lists them,
//! in the app's own coordinates, x and the SVG's y):
//!
//! 1. The ring is linked in the list's order when its signed area
//!    `Σ (x_prev − x) (y + y_prev)` is positive, else in reverse; the last node linked is the
//!    first candidate ear.
//! 2. A candidate `b` (between `a` before and `c` after it) is an ear when
//!    `(b.y − a.y)(c.x − b.x) − (b.x − a.x)(c.y − b.y) < 0` and no other corner of the ring
//!    lies in the triangle `a b c` (edges included) at a reflex or straight corner of its own.
//! 3. An ear is cut off as the triangle `(a, b, c)`, and the next candidate is the corner
//!    after `c` (skipping `c`); otherwise the next candidate is `c`. A full turn without an
//!    ear drops repeated and collinear corners and tries once more; when that fails too the
//!    app cures self-intersections or splits the ring, which this module does not follow: it
//!    returns `None` and the caller triangulates the face its own way.
//! 4. The triangles keep the ring's orientation when the face's first side (corners 0 → 1)
//!    appears in that direction in the first triangle that has it, else all are reversed.

/// Triangulates the ring `xy` (corners in the app's order and coordinates) as the app does;
/// triangles index into `xy`. `None` where the app would need its repair passes.
pub(crate) fn triangulate(xy: &[[f64; 2]]) -> Option<Vec<[usize; 3]>> {
    let n = xy.len();
    if n < 3 {
        return None;
    }
    let mut sum = 0.0;
    let mut j = n - 1;
    for i in 0..n {
        sum += (xy[j][0] - xy[i][0]) * (xy[i][1] + xy[j][1]);
        j = i;
    }
    // Linking order: forward when the signed area is positive.
    let order: Vec<usize> = if sum > 0.0 {
        (0..n).collect()
    } else {
        (0..n).rev().collect()
    };
    // Node k holds corner order[k]; next/prev are node links.
    let mut next: Vec<usize> = (0..n).map(|k| (k + 1) % n).collect();
    let mut prev: Vec<usize> = (0..n).map(|k| (k + n - 1) % n).collect();
    let at = |k: usize| xy[order[k]];
    let same = |a: usize, b: usize| at(a) == at(b);
    let remove = |k: usize, next: &mut Vec<usize>, prev: &mut Vec<usize>| {
        let (p, q) = (prev[k], next[k]);
        next[p] = q;
        prev[q] = p;
    };
    let mut ear = n - 1;
    if same(ear, next[ear]) {
        remove(ear, &mut next, &mut prev);
        ear = next[ear];
    }
    let area = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[1] - p[1]) * (r[0] - q[0]) - (q[0] - p[0]) * (r[1] - q[1])
    };
    let inside = |a: [f64; 2], b: [f64; 2], c: [f64; 2], p: [f64; 2]| {
        (c[0] - p[0]) * (a[1] - p[1]) - (a[0] - p[0]) * (c[1] - p[1]) >= 0.0
            && (a[0] - p[0]) * (b[1] - p[1]) - (b[0] - p[0]) * (a[1] - p[1]) >= 0.0
            && (b[0] - p[0]) * (c[1] - p[1]) - (c[0] - p[0]) * (b[1] - p[1]) >= 0.0
    };
    let mut tris: Vec<[usize; 3]> = Vec::with_capacity(n - 2);
    for pass in 0..2 {
        let mut stop = ear;
        while prev[ear] != next[ear] {
            let (a, b, c) = (prev[ear], ear, next[ear]);
            let is_ear = area(at(a), at(b), at(c)) < 0.0 && {
                let mut p = next[c];
                let mut clear = true;
                while p != a {
                    if inside(at(a), at(b), at(c), at(p))
                        && area(at(prev[p]), at(p), at(next[p])) >= 0.0
                    {
                        clear = false;
                        break;
                    }
                    p = next[p];
                }
                clear
            };
            if is_ear {
                tris.push([order[a], order[b], order[c]]);
                remove(b, &mut next, &mut prev);
                ear = next[c];
                stop = next[c];
                continue;
            }
            ear = c;
            if ear == stop {
                break;
            }
        }
        if prev[ear] == next[ear] {
            break;
        }
        if pass == 1 {
            return None;
        }
        // Drop repeated and collinear corners, then one more pass.
        let mut p = ear;
        let mut end = ear;
        loop {
            let mut again = false;
            if same(p, next[p]) || area(at(prev[p]), at(p), at(next[p])) == 0.0 {
                remove(p, &mut next, &mut prev);
                p = prev[p];
                end = p;
                if p == next[p] {
                    return None;
                }
                again = true;
            } else {
                p = next[p];
            }
            if !again && p == end {
                break;
            }
        }
        ear = end;
    }
    // Orientation as the face's first side says.
    let mut flip = None;
    'find: for t in &tris {
        for k in 0..3 {
            let (x, y) = (t[k], t[(k + 1) % 3]);
            if (x, y) == (0, 1) {
                flip = Some(false);
                break 'find;
            }
            if (x, y) == (1, 0) {
                flip = Some(true);
                break 'find;
            }
        }
    }
    if flip == Some(true) {
        for t in tris.iter_mut() {
            t.swap(0, 2);
        }
    }
    Some(tris)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area2(xy: &[[f64; 2]], t: &[usize; 3]) -> f64 {
        let (a, b, c) = (xy[t[0]], xy[t[1]], xy[t[2]]);
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    }

    #[test]
    fn a_convex_hexagon_is_cut_into_four_triangles_of_its_orientation_covering_it() {
        let xy: Vec<[f64; 2]> = (0..6)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / 6.0;
                [t.cos(), t.sin()]
            })
            .collect();
        for ring in [xy.clone(), xy.iter().rev().copied().collect::<Vec<_>>()] {
            let tris = triangulate(&ring).unwrap();
            assert_eq!(tris.len(), 4);
            let whole: f64 = (0..6)
                .map(|k| {
                    let (a, b) = (ring[k], ring[(k + 1) % 6]);
                    a[0] * b[1] - b[0] * a[1]
                })
                .sum();
            let sum: f64 = tris.iter().map(|t| area2(&ring, t)).sum();
            // Every triangle turns as the ring does, and together they cover it.
            assert!(tris.iter().all(|t| area2(&ring, t) * whole > 0.0));
            assert!((sum - whole).abs() < 1e-12);
        }
    }

    #[test]
    fn a_straight_corner_is_kept_in_a_triangle_or_dropped_only_after_a_failed_turn() {
        // A square with a T-junction corner on one side: the straight corner (2, 0)'s
        // triangles have no zero area.
        let ring = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        let tris = triangulate(&ring).unwrap();
        assert_eq!(tris.len(), 3);
        assert!(tris.iter().all(|t| area2(&ring, t).abs() > 0.0));
        assert!(tris.iter().any(|t| t.contains(&1)));
    }

    #[test]
    fn a_non_convex_ring_gets_only_inside_triangles() {
        // An L shape.
        let ring = [
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ];
        let tris = triangulate(&ring).unwrap();
        assert_eq!(tris.len(), 4);
        let sum: f64 = tris.iter().map(|t| area2(&ring, t)).sum();
        assert!((sum - 2.0 * 3.0).abs() < 1e-12, "{sum}");
        assert!(tris.iter().all(|t| area2(&ring, t) > 0.0));
    }
}
