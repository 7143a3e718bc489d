//! Polygon triangulation: triangles as they are, quads along the shorter diagonal (as Origami
//! Simulator does), anything larger (non-convex, with holes, with dangling edges) by a
//! constrained Delaunay triangulation (spade) of its boundary, keeping the triangles inside.

use crate::faces::{visits_each_once, Face};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use std::collections::HashMap;

fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Triangulates one counter-clockwise face. Triangles come out counter-clockwise.
///
/// `continues(a, b)` tells whether the diagonal a–b would continue an existing edge straight
/// through a or b: it breaks the tie between the two equal diagonals of a square or
/// rectangle, where paper folds along the continuation of its creases (the square base's
/// missing diagonal, for example).
///
/// With `app_order` (Origami Simulator's rules, [`crate::Triangulation::App`]), the face is
/// triangulated as the app does it (`triangulate_app`): a quad takes the diagonal whose
/// squared length is smaller, exactly as computed, and on an exact tie the one through its
/// corner first in the app's vertex order.
///
/// `dropped` (app rules only) lists corners that the app removes from this face after
/// opening its cuts (a vertex left straight between two border edges on this side of a
/// cut): the face's list is turned by its full ring, then they are taken out of it.
pub(crate) fn triangulate(
    pts: &[[f64; 2]],
    face: &Face,
    continues: &dyn Fn(usize, usize) -> bool,
    app_order: Option<&[u64]>,
    dropped: &[usize],
) -> Result<Vec<[usize; 3]>, String> {
    if let Some(key) = app_order {
        return triangulate_app(pts, face, key, dropped);
    }
    let o = &face.outer;
    let simple = face.inner.is_empty() && visits_each_once(o);
    if simple && o.len() == 3 {
        return Ok(vec![[o[0], o[1], o[2]]]);
    }
    if simple && o.len() == 4 {
        return Ok(split_quad(pts, o, |p| {
            let (d02, d13) = (dist(p[0], p[2]), dist(p[1], p[3]));
            if (d02 - d13).abs() <= 1e-9 * d02.max(d13) {
                !continues(o[1], o[3]) || continues(o[0], o[2])
            } else {
                d02 < d13
            }
        }));
    }
    cdt(pts, face)
}

/// Quad `q` as two triangles, along 0–2 or 1–3: the one `prefer_02` picks (given the
/// corners) where both diagonals lie inside, else the one that does (0–2 needs corners 1
/// and 3 on opposite sides of it; likewise 1–3).
fn split_quad(
    pts: &[[f64; 2]],
    q: &[usize],
    prefer_02: impl FnOnce(&[[f64; 2]]) -> bool,
) -> Vec<[usize; 3]> {
    let p: Vec<[f64; 2]> = q.iter().map(|&v| pts[v]).collect();
    let ok02 = orient(p[0], p[1], p[2]) > 0.0 && orient(p[0], p[2], p[3]) > 0.0;
    let ok13 = orient(p[1], p[2], p[3]) > 0.0 && orient(p[1], p[3], p[0]) > 0.0;
    let use02 = match (ok02, ok13) {
        (true, true) => prefer_02(&p),
        (a, _) => a,
    };
    if use02 {
        vec![[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
    } else {
        vec![[q[1], q[2], q[3]], [q[1], q[3], q[0]]]
    }
}

/// The app's triangulation of a face: the list the app keeps for it (this mesh's ring,
/// counter-clockwise here and clockwise in the SVG's own y, turned so that its corner first
/// in the app's vertex order is second to last), with the `dropped` corners taken out where
/// they stood; a quad along its smaller squared diagonal as computed, 0–2 of the list on a
/// tie (the diagonal through that first corner); five corners or more by the app's ear
/// clipping on the SVG's coordinates. Anything else (holes, a ring through a vertex twice,
/// ear clipping stuck) is triangulated as by default, without the dropped corners.
fn triangulate_app(
    pts: &[[f64; 2]],
    face: &Face,
    key: &[u64],
    dropped: &[usize],
) -> Result<Vec<[usize; 3]>, String> {
    let o = &face.outer;
    let n = o.len();
    let first = (0..n).min_by_key(|&k| key[o[k]]).unwrap_or(0);
    let list: Vec<usize> = (0..n)
        .map(|k| o[(first + 2 + k) % n])
        .filter(|v| !dropped.contains(v))
        .collect();
    let simple = face.inner.is_empty() && visits_each_once(&list);
    let l = &list;
    if simple && l.len() == 3 {
        return Ok(vec![[l[0], l[1], l[2]]]);
    }
    if simple && l.len() == 4 {
        let sq = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
        return Ok(split_quad(pts, l, |p| sq(p[1], p[3]) >= sq(p[0], p[2])));
    }
    if simple && l.len() >= 5 {
        let xy: Vec<[f64; 2]> = l.iter().map(|&v| [pts[v][0], -pts[v][1]]).collect();
        if let Some(t) = crate::ear::triangulate(&xy) {
            return Ok(t.iter().map(|t| t.map(|k| l[k])).collect());
        }
    }
    let reduced = Face {
        outer: o.iter().copied().filter(|v| !dropped.contains(v)).collect(),
        inner: face.inner.clone(),
    };
    cdt(pts, &reduced)
}

fn cdt(pts: &[[f64; 2]], face: &Face) -> Result<Vec<[usize; 3]>, String> {
    let mut t: ConstrainedDelaunayTriangulation<Point2<f64>> =
        ConstrainedDelaunayTriangulation::new();
    let mut handle_of: HashMap<usize, spade::handles::FixedVertexHandle> = HashMap::new();
    let mut ours: HashMap<usize, usize> = HashMap::new();
    let loops: Vec<&Vec<usize>> = std::iter::once(&face.outer)
        .chain(face.inner.iter())
        .collect();
    for l in &loops {
        for &v in l.iter() {
            if handle_of.contains_key(&v) {
                continue;
            }
            let p = pts[v];
            let h = t
                .insert(Point2::new(p[0], p[1]))
                .map_err(|e| format!("vertex {v} cannot be triangulated: {e:?}"))?;
            if let Some(&other) = ours.get(&h.index()) {
                if other != v {
                    return Err(format!("vertices {other} and {v} coincide"));
                }
            }
            ours.insert(h.index(), v);
            handle_of.insert(v, h);
        }
    }
    // Every loop's directed edges (a loop has the paper on its left).
    let sides: Vec<(usize, usize)> = loops
        .iter()
        .flat_map(|l| (0..l.len()).map(move |i| (l[i], l[(i + 1) % l.len()])))
        .filter(|(a, b)| handle_of[a] != handle_of[b])
        .collect();
    for &(a, b) in &sides {
        let (ha, hb) = (handle_of[&a], handle_of[&b]);
        if !t.can_add_constraint(ha, hb) {
            return Err(format!(
                "its boundary edge {a}–{b} crosses another boundary edge"
            ));
        }
        t.add_constraint(ha, hb);
    }
    // Inside = reachable, without crossing a constraint, from the left side of a loop edge
    // (every loop has the paper on its left). Exact, unlike a centroid test on slivers.
    let mut inside_face = vec![false; t.num_all_faces()];
    let mut stack = Vec::new();
    for &(a, b) in &sides {
        if let Some(e) = t.get_edge_from_neighbors(handle_of[&a], handle_of[&b]) {
            if let Some(f) = e.face().as_inner() {
                let k = f.fix().index();
                if !inside_face[k] {
                    inside_face[k] = true;
                    stack.push(f.fix());
                }
            }
        }
    }
    while let Some(f) = stack.pop() {
        for e in t.face(f).adjacent_edges() {
            if e.is_constraint_edge() {
                continue;
            }
            if let Some(g) = e.rev().face().as_inner() {
                let k = g.fix().index();
                if !inside_face[k] {
                    inside_face[k] = true;
                    stack.push(g.fix());
                }
            }
        }
    }
    let mut tris = Vec::new();
    for f in t.inner_faces() {
        if !inside_face[f.fix().index()] {
            continue;
        }
        let ids: Vec<usize> = f
            .vertices()
            .iter()
            .map(|h| ours[&h.fix().index()])
            .collect();
        tris.push([ids[0], ids[1], ids[2]]);
    }
    if tris.is_empty() {
        return Err("no triangle lies inside it".into());
    }
    Ok(tris)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn total_area(pts: &[[f64; 2]], tris: &[[usize; 3]]) -> f64 {
        tris.iter()
            .map(|t| orient(pts[t[0]], pts[t[1]], pts[t[2]]) / 2.0)
            .sum()
    }

    #[test]
    fn quad_takes_the_shorter_diagonal() {
        let pts = [[0.0, 0.0], [3.0, 0.0], [4.0, 1.0], [1.0, 1.0]];
        let f = Face {
            outer: vec![0, 1, 2, 3],
            inner: vec![],
        };
        let t = triangulate(&pts, &f, &|_, _| false, None, &[]).unwrap();
        // 1–3 has length √5 < 0–2's √17.
        assert!(t.iter().all(|tri| tri.contains(&1) && tri.contains(&3)));
        // A non-convex quad uses the diagonal inside it.
        let pts = [[0.0, 0.0], [2.0, 0.0], [0.5, 0.5], [0.0, 2.0]];
        let t = triangulate(
            &pts,
            &Face {
                outer: vec![0, 1, 2, 3],
                inner: vec![],
            },
            &|_, _| false,
            None,
            &[],
        )
        .unwrap();
        assert!((total_area(&pts, &t) - 0.5 * 2.0 * 0.5 * 2.0).abs() < 1e-12);
        assert!(t.iter().all(|tri| tri.contains(&0) && tri.contains(&2)));
        // A square's tie goes to the diagonal that continues a crease.
        let pts = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let f = Face {
            outer: vec![0, 1, 2, 3],
            inner: vec![],
        };
        let t = triangulate(
            &pts,
            &f,
            &|a, b| (a, b) == (1, 3) || (a, b) == (3, 1),
            None,
            &[],
        )
        .unwrap();
        assert!(t.iter().all(|tri| tri.contains(&1) && tri.contains(&3)));
        let t = triangulate(&pts, &f, &|_, _| false, None, &[]).unwrap();
        assert!(t.iter().all(|tri| tri.contains(&0) && tri.contains(&2)));
    }

    #[test]
    fn l_shape_with_a_hole_covers_its_area() {
        let pts = [
            [0.0, 0.0],
            [4.0, 0.0],
            [4.0, 2.0],
            [2.0, 2.0],
            [2.0, 4.0],
            [0.0, 4.0],
            [0.5, 0.5],
            [0.5, 1.5],
            [1.5, 1.5],
            [1.5, 0.5],
        ];
        let f = Face {
            outer: vec![0, 1, 2, 3, 4, 5],
            inner: vec![vec![6, 7, 8, 9]],
        };
        let t = triangulate(&pts, &f, &|_, _| false, None, &[]).unwrap();
        assert!((total_area(&pts, &t) - (12.0 - 1.0)).abs() < 1e-12);
        assert!(t
            .iter()
            .all(|tri| orient(pts[tri[0]], pts[tri[1]], pts[tri[2]]) > 0.0));
    }
}
