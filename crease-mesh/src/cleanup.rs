//! Planar graph cleanup of a 2D crease pattern: merging near vertices, dropping zero-length and
//! duplicate edges, splitting crossings and T-junctions, dropping isolated vertices.

use crate::types::{CleanupReport, GraphEdge};
use fold_io::Assignment;
use std::collections::{HashMap, HashSet};

/// A planar straight-line graph in the making.
pub(crate) struct Graph {
    pub pts: Vec<[f64; 2]>,
    pub edges: Vec<GraphEdge>,
}

/// Greedy merge in index order: each vertex joins the first earlier representative within
/// `tol`, found through a hash grid of cell `tol` (so only the 3×3 neighbouring cells are
/// searched); vertices before `from` are only representatives. Returns the map old index →
/// representative index (into the same array).
pub(crate) fn merge_map(pts: &[[f64; 2]], tol: f64, from: usize) -> Vec<usize> {
    let order: Vec<usize> = (0..pts.len()).collect();
    cluster(pts, tol, &order, from, false)
}

/// Origami Simulator's merge (fold.js `collapseNearbyVertices`): vertices taken in the
/// order `order`; each joins the first earlier representative closer than `tol` (strictly),
/// searched in the cells of a grid of cell `tol` keyed by rounding (half up), in the order
/// x, x − 1, x + 1 (outer) by y, y − 1, y + 1 (inner), each cell in insertion order, with the
/// SVG's own y (ours negated); otherwise it becomes a representative, keeping its position.
pub(crate) fn merge_map_app(pts: &[[f64; 2]], tol: f64, order: &[usize]) -> Vec<usize> {
    cluster(pts, tol, order, 0, true)
}

/// The greedy merge of both: this project's rule (cells by flooring, searched −1, 0, 1,
/// within `tol` inclusive) or, with `app`, the app's (above).
fn cluster(pts: &[[f64; 2]], tol: f64, order: &[usize], from: usize, app: bool) -> Vec<usize> {
    let mut map: Vec<usize> = (0..pts.len()).collect();
    if tol <= 0.0 {
        return map;
    }
    let cell = |p: [f64; 2]| {
        if app {
            let r = |v: f64| (v / tol + 0.5).floor() as i64;
            (r(p[0]), r(-p[1]))
        } else {
            ((p[0] / tol).floor() as i64, (p[1] / tol).floor() as i64)
        }
    };
    let steps: [i64; 3] = if app { [0, -1, 1] } else { [-1, 0, 1] };
    let near = |d: f64| if app { d < tol } else { d <= tol };
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for &i in order {
        let p = pts[i];
        let (cx, cy) = cell(p);
        let mut found = None;
        if i >= from {
            'search: for dx in steps {
                for dy in steps {
                    if let Some(list) = grid.get(&(cx.saturating_add(dx), cy.saturating_add(dy))) {
                        for &j in list {
                            let q = pts[j];
                            if near((p[0] - q[0]).hypot(p[1] - q[1])) {
                                found = Some(j);
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        match found {
            Some(j) => map[i] = j,
            None => grid.entry((cx, cy)).or_default().push(i),
        }
    }
    map
}

fn priority(a: Assignment) -> u8 {
    match a {
        Assignment::Mountain | Assignment::Valley => 5,
        Assignment::Cut => 4,
        Assignment::Flat | Assignment::Join => 3,
        Assignment::Unassigned => 2,
        Assignment::Border => 1,
    }
}

/// Applies a vertex map to the edges, dropping zero-length edges and duplicates (keeping the
/// crease over the border on a conflict, and warning).
pub(crate) fn remap_edges(
    edges: &[GraphEdge],
    map: &[usize],
    report: &mut CleanupReport,
    file: &str,
) -> Vec<GraphEdge> {
    let mut out: Vec<GraphEdge> = Vec::with_capacity(edges.len());
    let mut seen: HashMap<(usize, usize), usize> = HashMap::new();
    for e in edges {
        let a = map[e.a];
        let b = map[e.b];
        if a == b {
            report.zero_length_edges_dropped += 1;
            continue;
        }
        let key = (a.min(b), a.max(b));
        if let Some(&k) = seen.get(&key) {
            report.duplicate_edges_dropped += 1;
            let kept = &mut out[k];
            if kept.assignment != e.assignment || kept.angle != e.angle {
                report.warnings.push(format!(
                    "{file}: input edges {} ({}) and {} ({}) coincide; kept the {}",
                    kept.origin,
                    kept.assignment.letter(),
                    e.origin,
                    e.assignment.letter(),
                    if priority(e.assignment) > priority(kept.assignment) {
                        e.assignment.letter()
                    } else {
                        kept.assignment.letter()
                    }
                ));
                if priority(e.assignment) > priority(kept.assignment) {
                    kept.assignment = e.assignment;
                    kept.angle = e.angle;
                    kept.origin = e.origin;
                }
            }
            continue;
        }
        seen.insert(key, out.len());
        out.push(GraphEdge { a, b, ..*e });
    }
    out
}

fn sub(p: [f64; 2], q: [f64; 2]) -> [f64; 2] {
    [p[0] - q[0], p[1] - q[1]]
}

fn cross(u: [f64; 2], v: [f64; 2]) -> f64 {
    u[0] * v[1] - u[1] * v[0]
}

fn dot(u: [f64; 2], v: [f64; 2]) -> f64 {
    u[0] * v[0] + u[1] * v[1]
}

/// Cells of a uniform grid that a segment passes through (column by column), so that only
/// edges sharing a cell are tested against each other.
struct Grid {
    x0: f64,
    y0: f64,
    h: f64,
    n: usize,
}

impl Grid {
    fn cells(&self, p: [f64; 2], q: [f64; 2], pad: f64, out: &mut Vec<usize>) {
        out.clear();
        let idx = |v: f64, o: f64| (((v - o) / self.h).floor().max(0.0) as usize).min(self.n - 1);
        let (lo, hi) = if p[0] <= q[0] { (p, q) } else { (q, p) };
        let c0 = idx(lo[0] - pad, self.x0);
        let c1 = idx(hi[0] + pad, self.x0);
        for cx in c0..=c1 {
            // The part of the segment inside this column's x slab (padded).
            let xa = (self.x0 + cx as f64 * self.h - pad).max(lo[0]);
            let xb = (self.x0 + (cx + 1) as f64 * self.h + pad).min(hi[0]);
            let y_at = |x: f64| {
                if hi[0] - lo[0] <= 0.0 {
                    lo[1]
                } else {
                    lo[1] + (hi[1] - lo[1]) * ((x - lo[0]) / (hi[0] - lo[0])).clamp(0.0, 1.0)
                }
            };
            let (ya, yb) = if hi[0] - lo[0] <= 0.0 {
                (lo[1].min(hi[1]), lo[1].max(hi[1]))
            } else {
                let (a, b) = (y_at(xa), y_at(xb));
                (a.min(b), a.max(b))
            };
            let r0 = idx(ya - pad, self.y0);
            let r1 = idx(yb + pad, self.y0);
            for cy in r0..=r1 {
                out.push(cy * self.n + cx);
            }
        }
    }
}

/// Splits edges at proper crossings (a new vertex) and at T-junctions (an endpoint of one edge
/// within `tol` of another's interior). Cost grows with the number of edge pairs that share a
/// grid cell, not with E². Returns, per new crossing point (in the order they are appended to
/// `g.pts`), the input edges (`origin`s) of the two edges that made it.
///
/// With `app`, each pair is classified as Origami Simulator's `findIntersections` does: by
/// where the two lines cross, measured along each edge; a crossing within `tol` of an edge's
/// ends but inside the other splits the other at that end (a T-junction), one inside both
/// makes a point; an end merely near another edge, its line crossing elsewhere, splits
/// nothing.
pub(crate) fn split_crossings(
    g: &mut Graph,
    tol: f64,
    report: &mut CleanupReport,
    app: bool,
) -> Vec<(usize, usize)> {
    let mut made: Vec<(usize, usize)> = Vec::new();
    let ne = g.edges.len();
    if ne < 2 {
        return made;
    }
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in &g.pts {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    let n = ((ne as f64).sqrt().ceil() as usize).clamp(1, 1024);
    let h = ((x1 - x0).max(y1 - y0) / n as f64).max(tol).max(1e-300);
    let n = (((x1 - x0).max(y1 - y0) / h).ceil() as usize + 1).max(1);
    let grid = Grid { x0, y0, h, n };
    let mut cells: HashMap<usize, Vec<u32>> = HashMap::new();
    let mut buf = Vec::new();
    for (i, e) in g.edges.iter().enumerate() {
        grid.cells(g.pts[e.a], g.pts[e.b], tol, &mut buf);
        for &c in &buf {
            cells.entry(c).or_default().push(i as u32);
        }
    }
    let mut tested: HashSet<(u32, u32)> = HashSet::new();
    // Per edge: (parameter along the edge, vertex) split points.
    let mut splits: Vec<Vec<(f64, usize)>> = vec![Vec::new(); ne];
    let mut new_pts: Vec<[f64; 2]> = Vec::new();
    let base = g.pts.len();
    let mut keys: Vec<usize> = cells.keys().copied().collect();
    keys.sort_unstable();
    for key in keys {
        let list = &cells[&key];
        for (ii, &i) in list.iter().enumerate() {
            for &j in &list[ii + 1..] {
                let pair = (i.min(j), i.max(j));
                if !tested.insert(pair) {
                    continue;
                }
                let (ei, ej) = (g.edges[i as usize], g.edges[j as usize]);
                if app {
                    let (p, q, r, s) = (g.pts[ei.a], g.pts[ei.b], g.pts[ej.a], g.pts[ej.b]);
                    let den = (s[1] - r[1]) * (q[0] - p[0]) - (s[0] - r[0]) * (q[1] - p[1]);
                    if den == 0.0 {
                        continue;
                    }
                    let ua = ((s[0] - r[0]) * (p[1] - r[1]) - (s[1] - r[1]) * (p[0] - r[0])) / den;
                    let ub = ((q[0] - p[0]) * (p[1] - r[1]) - (q[1] - p[1]) * (p[0] - r[0])) / den;
                    let (l1, l2) = (
                        dot(sub(q, p), sub(q, p)).sqrt(),
                        dot(sub(s, r), sub(s, r)).sqrt(),
                    );
                    let (d1, d2) = (ua * l1, ub * l2);
                    if d1 < -tol || d1 > l1 + tol || d2 < -tol || d2 > l2 + tol {
                        continue;
                    }
                    let in1 = d1 > tol && d1 < l1 - tol;
                    let in2 = d2 > tol && d2 < l2 - tol;
                    match (in1, in2) {
                        (true, true) => {
                            let v = base + new_pts.len();
                            new_pts.push([p[0] + ua * (q[0] - p[0]), p[1] + ua * (q[1] - p[1])]);
                            made.push((ei.origin, ej.origin));
                            splits[i as usize].push((ua, v));
                            splits[j as usize].push((ub, v));
                            report.crossings_split += 1;
                        }
                        (true, false) => {
                            let v = if d2 <= tol { ej.a } else { ej.b };
                            if v != ei.a && v != ei.b {
                                splits[i as usize].push((ua, v));
                                report.t_junctions_split += 1;
                            }
                        }
                        (false, true) => {
                            let v = if d1 <= tol { ei.a } else { ei.b };
                            if v != ej.a && v != ej.b {
                                splits[j as usize].push((ub, v));
                                report.t_junctions_split += 1;
                            }
                        }
                        (false, false) => {}
                    }
                    continue;
                }
                // T-junctions: each endpoint against the other edge's interior.
                for (e, idx, other) in [(ei, i, ej), (ej, j, ei)] {
                    let (p, q) = (g.pts[e.a], g.pts[e.b]);
                    let d = sub(q, p);
                    let len2 = dot(d, d);
                    if len2 == 0.0 {
                        continue;
                    }
                    let len = len2.sqrt();
                    for v in [other.a, other.b] {
                        if v == e.a || v == e.b {
                            continue;
                        }
                        let r = g.pts[v];
                        let t = dot(sub(r, p), d) / len2;
                        if t * len <= tol || (1.0 - t) * len <= tol {
                            continue;
                        }
                        if cross(d, sub(r, p)).abs() / len <= tol {
                            splits[idx as usize].push((t, v));
                            report.t_junctions_split += 1;
                        }
                    }
                }
                if ei.a == ej.a || ei.a == ej.b || ei.b == ej.a || ei.b == ej.b {
                    continue;
                }
                let (p, q, r, s) = (g.pts[ei.a], g.pts[ei.b], g.pts[ej.a], g.pts[ej.b]);
                let (d1, d2) = (sub(q, p), sub(s, r));
                let den = cross(d1, d2);
                let (l1, l2) = (dot(d1, d1).sqrt(), dot(d2, d2).sqrt());
                if den.abs() <= 1e-12 * l1 * l2 {
                    continue;
                }
                let t = cross(sub(r, p), d2) / den;
                let u = cross(sub(r, p), d1) / den;
                if t * l1 > tol && (1.0 - t) * l1 > tol && u * l2 > tol && (1.0 - u) * l2 > tol {
                    let v = base + new_pts.len();
                    new_pts.push([p[0] + t * d1[0], p[1] + t * d1[1]]);
                    made.push((ei.origin, ej.origin));
                    splits[i as usize].push((t, v));
                    splits[j as usize].push((u, v));
                    report.crossings_split += 1;
                }
            }
        }
    }
    if new_pts.is_empty() && splits.iter().all(Vec::is_empty) {
        return made;
    }
    g.pts.extend(new_pts);
    let mut edges = Vec::with_capacity(ne * 2);
    for (i, e) in g.edges.iter().enumerate() {
        let mut s = std::mem::take(&mut splits[i]);
        s.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut prev = e.a;
        for (_, v) in s {
            if v != prev {
                edges.push(GraphEdge {
                    a: prev,
                    b: v,
                    ..*e
                });
                prev = v;
            }
        }
        if prev != e.b {
            edges.push(GraphEdge {
                a: prev,
                b: e.b,
                ..*e
            });
        }
    }
    g.edges = edges;
    made
}

/// Removes degree-2 vertices whose two edges are collinear (within `tol`) and have the same
/// assignment and angle, joining the two edges. Returns how many were removed (the vertex
/// stays in the array, isolated, and is dropped with the others).
/// Origami Simulator's removal of redundant vertices: in the order `order`, a vertex on
/// exactly two edges of the same assignment whose directions to its two neighbours are
/// within `|cos + 1| < 0.01` of opposite (about 8°) is removed and its edges joined; the
/// joined edge's angle is the mean of the two angles that are not zero (the first's when
/// both are). Returns how many were removed.
/// Origami Simulator's test for a vertex `v` that merely splits the line from `a` to `b`:
/// the directions to its two neighbours within `|cos θ + 1| < 0.01` of opposite (about 8°
/// from straight). NaN (a zero-length neighbour) is not straight.
pub(crate) fn app_straight(pts: &[[f64; 2]], a: usize, v: usize, b: usize) -> bool {
    let (u0, u1) = (sub(pts[a], pts[v]), sub(pts[b], pts[v]));
    let cos = dot(u0, u1) / (dot(u0, u0) * dot(u1, u1)).sqrt();
    (cos + 1.0).abs() < 0.01
}

pub(crate) fn merge_redundant_app(g: &mut Graph, order: &[usize]) -> usize {
    let mut inc = incidence(g);
    let mut dead = vec![false; g.edges.len()];
    let mut removed = 0;
    for &v in order {
        if inc[v].len() != 2 {
            continue;
        }
        let (i, j) = (inc[v][0], inc[v][1]);
        let (ei, ej) = (g.edges[i], g.edges[j]);
        if ei.assignment != ej.assignment {
            continue;
        }
        let a = if ei.a == v { ei.b } else { ei.a };
        let b = if ej.a == v { ej.b } else { ej.a };
        if a == b {
            continue;
        }
        if !app_straight(&g.pts, a, v, b) {
            continue;
        }
        let nonzero: Vec<f64> = [ei.angle, ej.angle]
            .into_iter()
            .flatten()
            .filter(|&x| x != 0.0)
            .collect();
        let angle = if nonzero.is_empty() {
            ei.angle
        } else {
            Some(nonzero.iter().sum::<f64>() / nonzero.len() as f64)
        };
        g.edges[i] = GraphEdge { a, b, angle, ..ei };
        join(&mut inc, &mut dead, v, b, i, j);
        removed += 1;
    }
    drop_dead(g, &dead);
    removed
}

/// Per vertex, the edges on it.
fn incidence(g: &Graph) -> Vec<Vec<usize>> {
    let mut inc: Vec<Vec<usize>> = vec![Vec::new(); g.pts.len()];
    for (i, e) in g.edges.iter().enumerate() {
        inc[e.a].push(i);
        inc[e.b].push(i);
    }
    inc
}

/// After edge `i` (from v's other neighbour) was extended over `v` to `b`, replacing edge
/// `j` (v–b): `j` is dead, `b` sees `i`, `v` has no edges.
fn join(inc: &mut [Vec<usize>], dead: &mut [bool], v: usize, b: usize, i: usize, j: usize) {
    dead[j] = true;
    for x in inc[b].iter_mut() {
        if *x == j {
            *x = i;
        }
    }
    inc[v].clear();
}

fn drop_dead(g: &mut Graph, dead: &[bool]) {
    let mut k = 0;
    g.edges.retain(|_| {
        k += 1;
        !dead[k - 1]
    });
}

pub(crate) fn merge_collinear(g: &mut Graph, tol: f64) -> usize {
    let mut removed = 0;
    {
        let mut inc = incidence(g);
        let mut dead = vec![false; g.edges.len()];
        for v in 0..g.pts.len() {
            if inc[v].len() != 2 {
                continue;
            }
            let (i, j) = (inc[v][0], inc[v][1]);
            if dead[i] || dead[j] {
                continue;
            }
            let (ei, ej) = (g.edges[i], g.edges[j]);
            if ei.assignment != ej.assignment || ei.angle != ej.angle {
                continue;
            }
            let a = if ei.a == v { ei.b } else { ei.a };
            let b = if ej.a == v { ej.b } else { ej.a };
            if a == b {
                continue;
            }
            let (pa, pb, pv) = (g.pts[a], g.pts[b], g.pts[v]);
            let d = sub(pb, pa);
            let len = dot(d, d).sqrt();
            if len == 0.0
                || cross(d, sub(pv, pa)).abs() / len > tol
                || dot(sub(pv, pa), d) <= 0.0
                || dot(sub(pv, pb), d) >= 0.0
            {
                continue;
            }
            g.edges[i] = GraphEdge { a, b, ..ei };
            join(&mut inc, &mut dead, v, b, i, j);
            removed += 1;
        }
        drop_dead(g, &dead);
    }
    removed
}
