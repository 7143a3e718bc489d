//! The given-faces path: a FOLD file's `faces_vertices` (2D patterns made counter-clockwise,
//! 3D and folded forms oriented consistently per component), triangulated.

use crate::assemble::{assemble, norm, root, Triangulated};
use crate::graph::{graph_edges, pattern_size};
use crate::types::*;
use crate::{faces, triangulate};
use fold_io::CreasePattern;
use std::collections::HashMap;

fn newell(pts: &[[f64; 3]], cycle: &[usize]) -> [f64; 3] {
    let mut n = [0.0; 3];
    for i in 0..cycle.len() {
        let p = pts[cycle[i]];
        let q = pts[cycle[(i + 1) % cycle.len()]];
        n[0] += (p[1] - q[1]) * (p[2] + q[2]);
        n[1] += (p[2] - q[2]) * (p[0] + q[0]);
        n[2] += (p[0] - q[0]) * (p[1] + q[1]);
    }
    n
}

pub(crate) fn from_faces(
    cp: &CreasePattern,
    file: &str,
    keep_orientation: bool,
) -> Result<Mesh, MeshError> {
    let mut report = CleanupReport::default();
    let pts = &cp.vertices;
    let size = pattern_size(pts).max(1e-300);
    let mut faces: Vec<Vec<usize>> = cp.faces.clone();
    if keep_orientation {
        orient_consistently(&mut faces, &mut report, file);
    }
    // Repeated faces.
    let mut seen: HashMap<Vec<usize>, usize> = HashMap::new();
    for (i, f) in faces.iter().enumerate() {
        let mut k = f.clone();
        k.sort_unstable();
        if let Some(j) = seen.insert(k, i) {
            report
                .warnings
                .push(format!("{file}: faces_vertices[{i}] repeats face {j}"));
        }
    }
    let mut tris = Vec::new();
    let mut tri_face = Vec::new();
    for (fi, f) in faces.iter_mut().enumerate() {
        let n = newell(pts, f);
        let len = norm(n);
        if len <= 1e-300 {
            report.warnings.push(format!(
                "{file}: faces_vertices[{fi}] has zero area; left out"
            ));
            continue;
        }
        let nz = [n[0] / len, n[1] / len, n[2] / len];
        if !keep_orientation && nz[2] < 0.0 {
            f.reverse();
        }
        let n = newell(pts, f);
        let nz = [n[0] / len, n[1] / len, n[2] / len];
        // In-plane basis u, v with u × v = the face normal: counter-clockwise stays so.
        let a = if nz[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let mut u = [
            a[1] * nz[2] - a[2] * nz[1],
            a[2] * nz[0] - a[0] * nz[2],
            a[0] * nz[1] - a[1] * nz[0],
        ];
        let ul = norm(u);
        u = u.map(|x| x / ul);
        let v = [
            nz[1] * u[2] - nz[2] * u[1],
            nz[2] * u[0] - nz[0] * u[2],
            nz[0] * u[1] - nz[1] * u[0],
        ];
        let c = pts[f[0]];
        let mut local: Vec<[f64; 2]> = Vec::with_capacity(f.len());
        let mut off_plane: f64 = 0.0;
        for &vi in f.iter() {
            let d = [pts[vi][0] - c[0], pts[vi][1] - c[1], pts[vi][2] - c[2]];
            local.push([
                d[0] * u[0] + d[1] * u[1] + d[2] * u[2],
                d[0] * v[0] + d[1] * v[1] + d[2] * v[2],
            ]);
            off_plane = off_plane.max((d[0] * nz[0] + d[1] * nz[1] + d[2] * nz[2]).abs());
        }
        if off_plane > 1e-6 * size {
            report.warnings.push(format!(
                "{file}: faces_vertices[{fi}] is not planar (a vertex lies {off_plane:.3e} off its plane); triangulated in its best-fit plane"
            ));
        }
        if self_intersects(&local) {
            report
                .warnings
                .push(format!("{file}: faces_vertices[{fi}] intersects itself"));
        }
        let lf = faces::Face {
            outer: (0..f.len()).collect(),
            inner: Vec::new(),
        };
        match triangulate::triangulate(&local, &lf, &|_, _| false, None, &[]) {
            Ok(t) => {
                for tri in t {
                    tris.push(tri.map(|k| f[k]));
                    tri_face.push(fi);
                }
            }
            Err(why) => report.warnings.push(format!(
                "{file}: faces_vertices[{fi}] could not be triangulated and is left out: {why}"
            )),
        }
    }
    report.faces = cp.faces.len();
    let edges = graph_edges(cp);
    let vertex_map = (0..pts.len()).map(Some).collect();
    let mut comp: Vec<usize> = (0..pts.len()).collect();
    for t in &tris {
        for k in 0..3 {
            let (a, b) = (root(&mut comp, t[k]), root(&mut comp, t[(k + 1) % 3]));
            comp[a] = b;
        }
    }
    let mut roots: Vec<usize> = tris.iter().map(|t| root(&mut comp, t[0])).collect();
    roots.sort_unstable();
    roots.dedup();
    report.components = roots.len();
    assemble(
        Triangulated {
            rest: pts.clone(),
            tris,
            tri_face,
            edges: &edges,
            vertex_map,
            n_input_edges: cp.edges.len(),
            joined_inputs: Vec::new(),
            from_3d: keep_orientation,
            report,
        },
        file,
    )
}

fn self_intersects(poly: &[[f64; 2]]) -> bool {
    let n = poly.len();
    if !(4..=2000).contains(&n) {
        return false;
    }
    let cr = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    for i in 0..n {
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue;
            }
            let (p, q) = (poly[i], poly[(i + 1) % n]);
            let (r, s) = (poly[j], poly[(j + 1) % n]);
            if cr(p, q, r) * cr(p, q, s) < 0.0 && cr(r, s, p) * cr(r, s, q) < 0.0 {
                return true;
            }
        }
    }
    false
}

/// Flips faces so that neighbours traverse their shared edge in opposite directions, per
/// connected component (breadth first from each component's first face).
fn orient_consistently(faces: &mut [Vec<usize>], report: &mut CleanupReport, file: &str) {
    let mut by_edge: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (i, f) in faces.iter().enumerate() {
        for k in 0..f.len() {
            let (a, b) = (f[k], f[(k + 1) % f.len()]);
            by_edge.entry((a.min(b), a.max(b))).or_default().push(i);
        }
    }
    let dir = |f: &[usize], a: usize, b: usize| -> bool {
        (0..f.len()).any(|k| f[k] == a && f[(k + 1) % f.len()] == b)
    };
    let mut done = vec![false; faces.len()];
    let mut flipped = 0;
    let mut conflicts = 0;
    for s in 0..faces.len() {
        if done[s] {
            continue;
        }
        done[s] = true;
        let mut queue = std::collections::VecDeque::from([s]);
        while let Some(f) = queue.pop_front() {
            let cyc = faces[f].clone();
            for k in 0..cyc.len() {
                let (a, b) = (cyc[k], cyc[(k + 1) % cyc.len()]);
                for &g in &by_edge[&(a.min(b), a.max(b))] {
                    if g == f {
                        continue;
                    }
                    let same = dir(&faces[g], a, b);
                    if done[g] {
                        if same {
                            conflicts += 1;
                        }
                        continue;
                    }
                    if same {
                        faces[g].reverse();
                        flipped += 1;
                    }
                    done[g] = true;
                    queue.push_back(g);
                }
            }
        }
    }
    if flipped > 0 {
        report.warnings.push(format!(
            "{file}: {flipped} face(s) reversed to match their neighbours' orientation"
        ));
    }
    if conflicts > 0 {
        report.warnings.push(format!(
            "{file}: the faces cannot be oriented consistently ({} edge conflicts: non-orientable or non-manifold)",
            conflicts / 2
        ));
    }
}
