//! The planar-graph path (every SVG, and FOLD files without faces): cleanup, face tracing,
//! holes and nested sheets, triangulation.

use crate::assemble::{assemble, Triangulated};
use crate::types::*;
use crate::{cleanup, faces, triangulate};
use fold_io::CreasePattern;

/// The input's edges as graph edges, each remembering its input index.
pub(crate) fn graph_edges(cp: &CreasePattern) -> Vec<GraphEdge> {
    cp.edges
        .iter()
        .enumerate()
        .map(|(i, e)| GraphEdge {
            a: e.vertices[0],
            b: e.vertices[1],
            assignment: e.assignment,
            angle: e.fold_angle,
            origin: i,
        })
        .collect()
}

pub(crate) fn pattern_size(pts: &[[f64; 3]]) -> f64 {
    fold_io::bounding_box(pts)
        .map(|(lo, hi)| (hi[0] - lo[0]).max(hi[1] - lo[1]).max(hi[2] - lo[2]))
        .unwrap_or(0.0)
}

pub(crate) fn from_graph(
    cp: &CreasePattern,
    options: &MeshOptions,
    file: &str,
) -> Result<Mesh, MeshError> {
    let mut report = CleanupReport::default();
    if cp.dimension == 3 && cp.vertices.iter().any(|p| p[2] != 0.0) {
        report.warnings.push(format!(
            "{file}: 3D coordinates without faces_vertices: faces traced from the x, y projection"
        ));
    }
    let size = pattern_size(&cp.vertices);
    let tol = match options.merge_tolerance {
        Tolerance::Absolute(t) => t,
        Tolerance::Relative(r) => r * size,
    }
    .max(0.0);
    let mut pts: Vec<[f64; 2]> = cp.vertices.iter().map(|p| [p[0], p[1]]).collect();
    let n_in = pts.len();
    let edges = graph_edges(cp);
    let app = options.triangulation == Triangulation::App;
    // A vertex's place in Origami Simulator's vertex order: an input vertex (its cluster's
    // first point) as the app's importer meets it; crossing points after them all.
    let ranks = &cp.vertex_import_rank;
    let app_key = |i: usize| match ranks.get(i) {
        Some(r) if i < n_in => r[0],
        _ if i < n_in => i as u64,
        _ => (6 << 61) + (i - n_in) as u64,
    };
    let in_app_order = |mut v: Vec<usize>| {
        v.sort_by_key(|&i| (app_key(i), i));
        v
    };
    let map = if app {
        let order = in_app_order((0..n_in).collect());
        let map = cleanup::merge_map_app(&pts, tol, &order);
        // The app's merged vertex takes the position of the last point (in its order)
        // that joined it.
        let mut last = order;
        last.sort_by_key(|&i| (ranks.get(i).map_or(i as u64, |r| r[1]), i));
        let original = pts.clone();
        for &i in &last {
            pts[map[i]] = original[i];
        }
        map
    } else {
        cleanup::merge_map(&pts, tol, 0)
    };
    report.vertices_merged = map.iter().enumerate().filter(|(i, m)| *i != **m).count();
    let edges = cleanup::remap_edges(&edges, &map, &mut report, file);
    let mut g = cleanup::Graph { pts, edges };
    let made = cleanup::split_crossings(&mut g, tol, &mut report, app);
    // Crossing points of three or more lines land near each other: merge the new ones.
    // Then one remap in every case: it also drops an edge that a split made twice (a border
    // split at a crease's end next to it, the crease running along that piece).
    let m2: Vec<usize> = if g.pts.len() == n_in {
        (0..n_in).collect()
    } else if app {
        // The app walks its edge list from the end (the later edge of a pair outer, the
        // earlier inner) and makes a point where two edges cross; the edges split there,
        // so a crossing of a third edge near it finds a split end within the tolerance
        // and takes that point: a cluster of crossings lies where its first pair crosses.
        let edge_ranks = &cp.edge_import_rank;
        let rank = |e: usize| edge_ranks.get(e).copied().unwrap_or(e as u64);
        let mut new: Vec<usize> = (n_in..g.pts.len()).collect();
        new.sort_by_key(|&i| {
            let (a, b) = made[i - n_in];
            let (lo, hi) = (rank(a).min(rank(b)), rank(a).max(rank(b)));
            (std::cmp::Reverse(hi), std::cmp::Reverse(lo), i)
        });
        let mut order = in_app_order((0..n_in).filter(|&i| map[i] == i).collect());
        order.extend(new);
        cleanup::merge_map_app(&g.pts, tol, &order)
    } else {
        cleanup::merge_map(&g.pts, tol, n_in)
    };
    report.vertices_merged += m2.iter().enumerate().filter(|(i, m)| *i != **m).count();
    g.edges = cleanup::remap_edges(&g.edges, &m2, &mut report, file);
    let chain: Vec<usize> = map.iter().map(|&c| m2[c]).collect();
    if app {
        let order = in_app_order((0..g.pts.len()).collect());
        report.collinear_vertices_merged = cleanup::merge_redundant_app(&mut g, &order);
    } else if options.merge_collinear {
        report.collinear_vertices_merged = cleanup::merge_collinear(&mut g, tol.max(1e-12 * size));
    }
    // Drop vertices on no edge; keep order.
    let mut used = vec![false; g.pts.len()];
    for e in &g.edges {
        used[e.a] = true;
        used[e.b] = true;
    }
    let mut compact = vec![usize::MAX; g.pts.len()];
    let mut pts = Vec::new();
    // Per kept vertex, its place in Origami Simulator's vertex order (the first point of its
    // cluster as the app's importer meets it; crossing points after every input point).
    let mut app_order: Vec<u64> = Vec::new();
    for (i, p) in g.pts.iter().enumerate() {
        if used[i] {
            compact[i] = pts.len();
            pts.push(*p);
            app_order.push(app_key(i));
        }
    }
    report.isolated_vertices_dropped = (0..n_in).filter(|&i| chain[i] == i && !used[i]).count();
    for e in g.edges.iter_mut() {
        e.a = compact[e.a];
        e.b = compact[e.b];
    }
    let vertex_map: Vec<Option<usize>> = (0..n_in)
        .map(|i| Some(compact[chain[i]]).filter(|&v| v != usize::MAX))
        .collect();

    let traced = faces::trace(&pts, &g.edges);
    report.holes = traced.holes;
    report.components = traced.components;
    if traced.dangling_edges > 0 {
        report.warnings.push(format!(
            "{file}: {} edge(s) end inside a face without closing it (dangling); the face is triangulated around them",
            traced.dangling_edges
        ));
    }
    // The app opens cuts before it triangulates, then removes each vertex copy left
    // straight between two border edges: those faces lose that corner, and the two border
    // edges become one.
    let (dropped, joined) = if app {
        app_cut_corners(&pts, &g.edges, &traced.faces, &app_order)
    } else {
        (vec![Vec::new(); traced.faces.len()], Vec::new())
    };
    report.collinear_vertices_merged += dropped.iter().map(Vec::len).sum::<usize>();
    let mut tris = Vec::new();
    let mut tri_face = Vec::new();
    let mut nfaces = 0;
    let mut nbrs: Vec<Vec<usize>> = vec![Vec::new(); pts.len()];
    for e in &g.edges {
        nbrs[e.a].push(e.b);
        nbrs[e.b].push(e.a);
    }
    let continues =
        |a: usize, b: usize| continues_edge(&pts, &nbrs, a, b) || continues_edge(&pts, &nbrs, b, a);
    for (f, dropped) in traced.faces.iter().zip(&dropped) {
        let app_order = app.then_some(&app_order[..]);
        match triangulate::triangulate(&pts, f, &continues, app_order, dropped) {
            Ok(t) => {
                tri_face.extend(std::iter::repeat_n(nfaces, t.len()));
                tris.extend(t);
                nfaces += 1;
            }
            Err(why) => report.warnings.push(format!(
                "{file}: a face with {} vertices (first vertex {}) could not be triangulated and is left out: {why}",
                f.outer.len(),
                f.outer[0]
            )),
        }
    }
    report.faces = nfaces;
    let rest: Vec<[f64; 3]> = pts.iter().map(|p| [p[0], p[1], 0.0]).collect();
    let mut edges = g.edges;
    let joined_inputs: Vec<usize> = joined.iter().flat_map(|(_, inputs)| *inputs).collect();
    edges.extend(joined.into_iter().map(|(e, _)| e));
    assemble(
        Triangulated {
            rest,
            tris,
            tri_face,
            edges: &edges,
            vertex_map,
            n_input_edges: cp.edges.len(),
            joined_inputs,
            from_3d: false,
            report,
        },
        file,
    )
}

/// Whether segment a→b continues, straight through a, an edge (w, a) that arrives at a
/// from the other side (within 1e-6 rad).
fn continues_edge(pts: &[[f64; 2]], nbrs: &[Vec<usize>], a: usize, b: usize) -> bool {
    let d = [pts[b][0] - pts[a][0], pts[b][1] - pts[a][1]];
    nbrs[a].iter().any(|&w| {
        let u = [pts[a][0] - pts[w][0], pts[a][1] - pts[w][1]];
        let cr = u[0] * d[1] - u[1] * d[0];
        let dt = u[0] * d[0] + u[1] * d[1];
        dt > 0.0 && cr.abs() <= 1e-6 * dt
    })
}

/// A border edge that joins the two sides of a corner the app removed, with the input
/// edges of those two sides.
type Joined = (GraphEdge, [usize; 2]);

/// Origami Simulator's cut opening, as it changes the faces (see the crate doc): per face,
/// the corners it loses, and the border edges that join the two sides of each lost corner
/// (with the input edges of the two sides).
///
/// The app splits every vertex on a cut into one copy per fan of faces between cuts (and
/// the outside), then removes every vertex with exactly two neighbours whose directions are
/// within `|cos θ + 1| < 0.01` of opposite and whose edges have one assignment, in its
/// vertex order. A copy has exactly two neighbours where its fan is a single face whose two
/// sides at the corner are cut or border edges (a cut opens into two border edges); such a
/// corner goes, and its two sides become one border edge. Faces are taken as the app keeps
/// them (outer ring only; faces with holes or a ring through a vertex twice are left as
/// they are), corners in the app's vertex order, each test on the ring as the earlier
/// removals left it.
fn app_cut_corners(
    pts: &[[f64; 2]],
    edges: &[GraphEdge],
    faces: &[crate::faces::Face],
    app_order: &[u64],
) -> (Vec<Vec<usize>>, Vec<Joined>) {
    use fold_io::Assignment;
    use std::collections::HashMap;
    let mut dropped = vec![Vec::new(); faces.len()];
    let mut joined = Vec::new();
    let on_cut = {
        let mut on = vec![false; pts.len()];
        for e in edges.iter().filter(|e| e.assignment == Assignment::Cut) {
            on[e.a] = true;
            on[e.b] = true;
        }
        on
    };
    if !on_cut.iter().any(|&c| c) {
        return (dropped, joined);
    }
    let key = |a: usize, b: usize| (a.min(b), a.max(b));
    // Sides that open into border edges (cuts and borders), with the input edge each came
    // from.
    let mut open: HashMap<(usize, usize), usize> = edges
        .iter()
        .filter(|e| matches!(e.assignment, Assignment::Cut | Assignment::Border))
        .map(|e| (key(e.a, e.b), e.origin))
        .collect();
    for (f, lost) in faces.iter().zip(dropped.iter_mut()) {
        if !f.inner.is_empty() || !crate::faces::visits_each_once(&f.outer) {
            continue;
        }
        let mut ring = f.outer.clone();
        let mut corners: Vec<usize> = ring.iter().copied().filter(|&v| on_cut[v]).collect();
        corners.sort_by_key(|&v| (app_order[v], v));
        for v in corners {
            if ring.len() <= 3 {
                break;
            }
            let n = ring.len();
            let Some(k) = ring.iter().position(|&w| w == v) else {
                continue;
            };
            let (a, b) = (ring[(k + n - 1) % n], ring[(k + 1) % n]);
            let (Some(&origin), Some(&other)) = (open.get(&key(a, v)), open.get(&key(v, b))) else {
                continue;
            };
            if !crate::cleanup::app_straight(pts, a, v, b) || open.contains_key(&key(a, b)) {
                continue;
            }
            ring.remove(k);
            lost.push(v);
            open.insert(key(a, b), origin);
            joined.push((
                GraphEdge {
                    a,
                    b,
                    assignment: Assignment::Border,
                    angle: None,
                    origin,
                },
                [origin, other],
            ));
        }
    }
    (dropped, joined)
}
