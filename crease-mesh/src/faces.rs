//! Faces of a planar graph: half-edges with neighbours sorted by angle, the outer face of each
//! component dropped, components nested inside faces of others, holes.

use crate::types::GraphEdge;
use fold_io::Assignment;

/// A face to triangulate: its outer cycle (counter-clockwise) and inner loops (the outer
/// cycles of components floating inside it, clockwise), as vertex indices.
#[derive(Clone, Debug)]
pub(crate) struct Face {
    pub outer: Vec<usize>,
    pub inner: Vec<Vec<usize>>,
}

pub(crate) struct Traced {
    pub faces: Vec<Face>,
    pub holes: usize,
    pub components: usize,
    pub dangling_edges: usize,
}

/// Whether the ring visits each of its vertices once (a dangling edge makes a ring pass
/// through its base twice).
pub(crate) fn visits_each_once(ring: &[usize]) -> bool {
    let mut unique = ring.to_vec();
    unique.sort_unstable();
    unique.dedup();
    unique.len() == ring.len()
}

fn area(pts: &[[f64; 2]], cycle: &[usize]) -> f64 {
    let n = cycle.len();
    let mut a = 0.0;
    for i in 0..n {
        let p = pts[cycle[i]];
        let q = pts[cycle[(i + 1) % n]];
        a += p[0] * q[1] - q[0] * p[1];
    }
    a / 2.0
}

/// Even-odd point-in-polygon.
pub(crate) fn inside(pts: &[[f64; 2]], cycle: &[usize], p: [f64; 2]) -> bool {
    let n = cycle.len();
    let mut c = false;
    for i in 0..n {
        let a = pts[cycle[i]];
        let b = pts[cycle[(i + 1) % n]];
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                c = !c;
            }
        }
    }
    c
}

fn find(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

/// Traces every face of the planar graph (no crossings) and decides which are paper.
pub(crate) fn trace(pts: &[[f64; 2]], edges: &[GraphEdge]) -> Traced {
    let nv = pts.len();
    let ne = edges.len();
    // Outgoing half-edges per vertex, sorted counter-clockwise by angle.
    // Half-edge 2e runs a→b, 2e+1 runs b→a.
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); nv];
    for (i, e) in edges.iter().enumerate() {
        out[e.a].push(2 * i);
        out[e.b].push(2 * i + 1);
    }
    let head = |h: usize| {
        let e = edges[h / 2];
        if h.is_multiple_of(2) {
            e.b
        } else {
            e.a
        }
    };
    // A half-edge starts where its twin ends.
    let tail = |h: usize| head(h ^ 1);
    let mut pos = vec![0usize; 2 * ne];
    for (v, list) in out.iter_mut().enumerate() {
        let p = pts[v];
        list.sort_by(|&x, &y| {
            let qx = pts[head(x)];
            let qy = pts[head(y)];
            let ax = (qx[1] - p[1]).atan2(qx[0] - p[0]);
            let ay = (qy[1] - p[1]).atan2(qy[0] - p[0]);
            ax.total_cmp(&ay)
        });
        for (k, &h) in list.iter().enumerate() {
            pos[h] = k;
        }
    }
    // next(u→v) = the half-edge out of v just clockwise of v→u: the face stays on the left.
    let next = |h: usize| {
        let twin = h ^ 1;
        let v = tail(twin);
        let list = &out[v];
        let k = pos[twin];
        list[(k + list.len() - 1) % list.len()]
    };
    let mut face_of = vec![usize::MAX; 2 * ne];
    let mut cycles: Vec<Vec<usize>> = Vec::new(); // half-edges
    for h0 in 0..2 * ne {
        if face_of[h0] != usize::MAX {
            continue;
        }
        let f = cycles.len();
        let mut cyc = Vec::new();
        let mut h = h0;
        loop {
            face_of[h] = f;
            cyc.push(h);
            h = next(h);
            if h == h0 || face_of[h] != usize::MAX {
                break;
            }
        }
        cycles.push(cyc);
    }
    let verts: Vec<Vec<usize>> = cycles
        .iter()
        .map(|c| c.iter().map(|&h| tail(h)).collect())
        .collect();
    let areas: Vec<f64> = verts.iter().map(|c| area(pts, c)).collect();

    // Components.
    let mut parent: Vec<usize> = (0..nv).collect();
    for e in edges {
        let (ra, rb) = (find(&mut parent, e.a), find(&mut parent, e.b));
        if ra != rb {
            parent[ra] = rb;
        }
    }
    let comp_of_face: Vec<usize> = verts.iter().map(|c| find(&mut parent, c[0])).collect();
    let mut comps: Vec<usize> = comp_of_face.clone();
    comps.sort_unstable();
    comps.dedup();

    let bbox = |c: &[usize]| {
        let mut b = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
        for &v in c {
            b[0] = b[0].min(pts[v][0]);
            b[1] = b[1].min(pts[v][1]);
            b[2] = b[2].max(pts[v][0]);
            b[3] = b[3].max(pts[v][1]);
        }
        b
    };
    let boxes: Vec<[f64; 4]> = verts.iter().map(|c| bbox(c)).collect();
    let positive: Vec<usize> = (0..cycles.len()).filter(|&f| areas[f] > 0.0).collect();

    // Each component's outer faces (area ≤ 0) and the positive face of another component that
    // contains it, if any (the smallest such).
    let mut host: Vec<Option<usize>> = vec![None; cycles.len()];
    for f in 0..cycles.len() {
        if areas[f] > 0.0 {
            continue;
        }
        // A point of this component strictly inside its outer boundary region: use a vertex.
        let p = pts[verts[f][0]];
        let mut best: Option<usize> = None;
        for &g in &positive {
            if comp_of_face[g] == comp_of_face[f] {
                continue;
            }
            let b = boxes[g];
            if p[0] < b[0] || p[0] > b[2] || p[1] < b[1] || p[1] > b[3] {
                continue;
            }
            if inside(pts, &verts[g], p) && best.is_none_or(|k| areas[g] < areas[k]) {
                best = Some(g);
            }
        }
        host[f] = best;
    }

    // Holes: positive faces bounded only by border edges, every one of which has paper (a
    // positive face, or the outer face of a component nested in a face) on its other side.
    let mut is_hole = vec![false; cycles.len()];
    for &f in &positive {
        let all = cycles[f].iter().all(|&h| {
            let e = edges[h / 2];
            let other = face_of[h ^ 1];
            e.assignment == Assignment::Border
                && other != f
                && (areas[other] > 0.0 || host[other].is_some())
        });
        is_hole[f] = all;
    }
    // A component nested in a hole is a separate piece, not part of the hole's paper.
    let mut faces: Vec<Face> = Vec::new();
    let mut index_of = vec![usize::MAX; cycles.len()];
    for &f in &positive {
        if is_hole[f] {
            continue;
        }
        index_of[f] = faces.len();
        faces.push(Face {
            outer: verts[f].clone(),
            inner: Vec::new(),
        });
    }
    for f in 0..cycles.len() {
        if let Some(g) = host[f] {
            if index_of[g] != usize::MAX {
                faces[index_of[g]].inner.push(verts[f].clone());
            }
        }
    }
    let dangling_edges = (0..ne)
        .filter(|&e| face_of[2 * e] == face_of[2 * e + 1])
        .count();
    Traced {
        holes: is_hole.iter().filter(|&&h| h).count(),
        faces,
        components: comps.len(),
        dangling_edges,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ge(a: usize, b: usize, assignment: Assignment) -> GraphEdge {
        GraphEdge {
            a,
            b,
            assignment,
            angle: None,
            origin: 0,
        }
    }

    #[test]
    fn square_with_diagonal_has_two_faces() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let b = Assignment::Border;
        let edges = [
            ge(0, 1, b),
            ge(1, 2, b),
            ge(2, 3, b),
            ge(3, 0, b),
            ge(0, 2, Assignment::Valley),
        ];
        let t = trace(&pts, &edges);
        assert_eq!(t.faces.len(), 2);
        assert_eq!(t.holes, 0);
        for f in &t.faces {
            assert_eq!(f.outer.len(), 3);
            assert!(area(&pts, &f.outer) > 0.0);
        }
    }

    #[test]
    fn floating_border_loop_is_a_hole() {
        let pts = [
            [0.0, 0.0],
            [10.0, 0.0],
            [10.0, 10.0],
            [0.0, 10.0],
            [4.0, 4.0],
            [6.0, 4.0],
            [6.0, 6.0],
            [4.0, 6.0],
        ];
        let b = Assignment::Border;
        let edges = [
            ge(0, 1, b),
            ge(1, 2, b),
            ge(2, 3, b),
            ge(3, 0, b),
            ge(4, 5, b),
            ge(5, 6, b),
            ge(6, 7, b),
            ge(7, 4, b),
        ];
        let t = trace(&pts, &edges);
        assert_eq!(t.components, 2);
        assert_eq!(t.holes, 1);
        assert_eq!(t.faces.len(), 1);
        assert_eq!(t.faces[0].inner.len(), 1);
    }
}
