//! From triangles to the mesh: cuts opened by duplicating vertices, edges built from the
//! triangles' sides (creases where two triangles meet), the input's per-vertex and per-edge
//! fields carried over, and the report finished.

use crate::types::*;
use fold_io::{Assignment, CreasePattern};
use std::collections::{BTreeMap, HashMap};

/// Carries the pattern's per-vertex and per-edge fields over to the mesh's vertices and
/// edges, in one pass each: a mesh vertex is fixed when any input vertex merged into it is
/// (and so is every copy made of it to open a cut); a mesh edge takes the stiffness of the
/// input edge it is a piece of.
pub(crate) fn carry_fields(cp: &CreasePattern, mesh: &mut Mesh) {
    if !cp.vertex_fixed.is_empty() {
        let mut fixed = vec![false; mesh.vertices.len()];
        for (i, _) in cp.vertex_fixed.iter().enumerate().filter(|(_, f)| **f) {
            if let Some(Some(m)) = mesh.vertex_map.get(i) {
                fixed[*m] = true;
            }
        }
        for k in 0..fixed.len() {
            fixed[k] |= fixed[mesh.vertex_parent[k]];
        }
        mesh.vertex_fixed = fixed;
    }
    let per_vertex = |list: &[Option<[f64; 3]>], copies: bool| {
        let mut out = vec![None; mesh.vertices.len()];
        for (i, v) in list.iter().enumerate() {
            if let (Some(v), Some(Some(m))) = (v, mesh.vertex_map.get(i)) {
                out[*m] = Some(*v);
            }
        }
        if copies {
            for k in 0..out.len() {
                if out[k].is_none() {
                    out[k] = out[mesh.vertex_parent[k]];
                }
            }
        }
        out
    };
    if !cp.vertex_force.is_empty() {
        mesh.vertex_force = per_vertex(&cp.vertex_force, false);
    }
    if !cp.vertex_displacement.is_empty() {
        mesh.vertex_displacement = per_vertex(&cp.vertex_displacement, true);
    }
    // Per input edge → per mesh edge: every piece of a split edge carries its value.
    fn per_edge<T: Copy>(mesh: &Mesh, per_input: &[Option<T>]) -> Vec<Option<T>> {
        let mut out = vec![None; mesh.edges.len()];
        for (i, pieces) in mesh.edge_map.iter().enumerate() {
            for &m in pieces {
                out[m] = per_input.get(i).copied().flatten();
            }
        }
        out
    }
    if !cp.edge_fold_stiffness.is_empty() {
        mesh.edge_fold_stiffness = per_edge(mesh, &cp.edge_fold_stiffness);
    }
    if !cp.edge_fold_stage.is_empty() {
        mesh.edge_fold_stage = per_edge(mesh, &cp.edge_fold_stage);
    }
}

fn tri_min_angle(p: [[f64; 3]; 3]) -> f64 {
    let mut m = f64::MAX;
    for k in 0..3 {
        let a = p[k];
        let b = p[(k + 1) % 3];
        let c = p[(k + 2) % 3];
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let d = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        let cr = norm([
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ]);
        m = m.min(cr.atan2(d).to_degrees());
    }
    m
}

/// What the graph path and the faces path hand to [`assemble`]: triangulated faces over the
/// input's vertices, before cuts are opened and edges built.
pub(crate) struct Triangulated<'a> {
    /// Rest coordinates of the vertices.
    pub rest: Vec<[f64; 3]>,
    /// Triangles over them.
    pub tris: Vec<[usize; 3]>,
    /// Each triangle's face.
    pub tri_face: Vec<usize>,
    /// The graph's edges (assignment, angle, input index).
    pub edges: &'a [GraphEdge],
    /// Input vertex → vertex.
    pub vertex_map: Vec<Option<usize>>,
    /// How many edges the input had.
    pub n_input_edges: usize,
    /// Input edges joined into longer border edges (Origami Simulator's cut opening): not
    /// off the paper when no mesh edge is left of them.
    pub joined_inputs: Vec<usize>,
    /// Whether the rest state is the file's 3D coordinates.
    pub from_3d: bool,
    /// What happened so far.
    pub report: CleanupReport,
}

/// Opens cuts by duplicating vertices, then builds the edges from the triangles.
pub(crate) fn assemble(t: Triangulated<'_>, file: &str) -> Result<Mesh, MeshError> {
    let Triangulated {
        mut rest,
        mut tris,
        tri_face,
        edges: gedges,
        vertex_map,
        n_input_edges,
        joined_inputs,
        from_3d,
        mut report,
    } = t;
    if tris.is_empty() {
        return Err(MeshError::NoFaces { file: file.into() });
    }
    let key = |a: usize, b: usize| (a.min(b), a.max(b));
    let attrs: HashMap<(usize, usize), GraphEdge> =
        gedges.iter().map(|e| (key(e.a, e.b), *e)).collect();
    let is_cut = |a: usize, b: usize| {
        attrs
            .get(&key(a, b))
            .is_some_and(|e| e.assignment == Assignment::Cut)
    };

    // Cuts: split each vertex on a cut into one copy per fan of triangles joined by non-cut
    // edges around it.
    let nv0 = rest.len();
    let mut parent: Vec<usize> = (0..nv0).collect();
    let cut_vertices: Vec<usize> = {
        let mut v: Vec<usize> = gedges
            .iter()
            .filter(|e| e.assignment == Assignment::Cut)
            .flat_map(|e| [e.a, e.b])
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    if !cut_vertices.is_empty() {
        let mut around: HashMap<usize, Vec<usize>> = HashMap::new();
        for (t, tri) in tris.iter().enumerate() {
            for &v in tri {
                around.entry(v).or_default().push(t);
            }
        }
        for v in cut_vertices {
            let Some(ts) = around.get(&v) else { continue };
            let mut uf: Vec<usize> = (0..ts.len()).collect();
            // Triangles around v sharing an edge (v, w) that is not a cut are one fan.
            // Ordered, so that which fan keeps v (and which get copies) never depends on a
            // hash order.
            let mut by_w: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
            for (k, &t) in ts.iter().enumerate() {
                for &w in &tris[t] {
                    if w != v {
                        by_w.entry(w).or_default().push(k);
                    }
                }
            }
            for (w, ks) in by_w {
                if is_cut(v, w) {
                    continue;
                }
                for pair in ks.windows(2) {
                    let (a, b) = (root(&mut uf, pair[0]), root(&mut uf, pair[1]));
                    uf[a] = b;
                }
            }
            let mut groups: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
            for (k, &t) in ts.iter().enumerate() {
                let r = root(&mut uf, k);
                groups.entry(r).or_default().push(t);
            }
            for (_, group) in groups.into_iter().skip(1) {
                let copy = rest.len();
                rest.push(rest[v]);
                parent.push(v);
                report.cut_vertices_duplicated += 1;
                for t in group {
                    for x in tris[t].iter_mut() {
                        if *x == v {
                            *x = copy;
                        }
                    }
                }
            }
        }
    }

    // Edges from the triangles' sides.
    // Per undirected side: (triangle, from, to) as each triangle runs it.
    type Sides = BTreeMap<(usize, usize), Vec<(usize, usize, usize)>>;
    let mut sides: Sides = BTreeMap::new();
    for (t, tri) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            sides.entry(key(a, b)).or_default().push((t, a, b));
        }
    }
    let mut edges: Vec<(usize, usize, MeshEdge)> = Vec::new(); // (origin order, seq, edge)
    let mut nonmanifold = 0;
    let mut flipped_pairs = 0;
    for (k, list) in &sides {
        let orig = attrs.get(&key(parent[k.0], parent[k.1])).copied();
        let (assignment, target, origin) = match orig {
            Some(e) => (e.assignment, e.angle, EdgeOrigin::Input(e.origin)),
            None => {
                report.facet_creases_added += 1;
                (Assignment::Flat, Some(0.0), EdgeOrigin::Added)
            }
        };
        let order = match origin {
            EdgeOrigin::Input(i) => i,
            EdgeOrigin::Added => usize::MAX,
        };
        let mut push = |[a, b]: [usize; 2], assignment, left, right| {
            let edge = MeshEdge {
                vertices: [a, b],
                assignment,
                target,
                left,
                right,
                origin,
            };
            edges.push((order, edges.len(), edge));
        };
        if assignment == Assignment::Cut || list.len() == 1 {
            // A cut opens into two border edges, one per side.
            let assignment = if assignment == Assignment::Cut {
                Assignment::Border
            } else {
                assignment
            };
            for &(t, a, b) in list {
                push([a, b], assignment, t, None);
            }
            continue;
        }
        if list.len() > 2 {
            nonmanifold += 1;
        }
        let (t1, a, b) = list[0];
        let (t2, c, _) = list[1];
        if c == a {
            flipped_pairs += 1;
        }
        push([a, b], assignment, t1, Some(t2));
    }
    if nonmanifold > 0 {
        report.warnings.push(format!(
            "{file}: {nonmanifold} edge(s) are shared by more than two triangles; only two are hinged"
        ));
    }
    if flipped_pairs > 0 {
        report.warnings.push(format!(
            "{file}: {flipped_pairs} crease(s) join triangles of opposite orientation"
        ));
    }
    edges.sort_by_key(|(o, s, _)| (*o, *s));
    let edges: Vec<MeshEdge> = edges.into_iter().map(|(_, _, e)| e).collect();
    let mut edge_map = vec![Vec::new(); n_input_edges];
    for (i, e) in edges.iter().enumerate() {
        if let EdgeOrigin::Input(o) = e.origin {
            edge_map[o].push(i);
        }
    }
    let mut in_graph = vec![false; n_input_edges];
    for g in gedges {
        in_graph[g.origin] = true;
    }
    for i in joined_inputs {
        in_graph[i] = false;
    }
    let off: Vec<usize> = (0..n_input_edges)
        .filter(|&i| edge_map[i].is_empty() && in_graph[i])
        .collect();
    report.edges_off_paper = off.len();
    if report.edges_off_paper > 0 {
        let list: Vec<String> = off.iter().take(10).map(|i| i.to_string()).collect();
        report.warnings.push(format!(
            "{file}: {} input edge(s) lie on no face (outside the paper or in a hole) and are left out: {}{}",
            report.edges_off_paper,
            list.join(", "),
            if report.edges_off_paper > 10 { ", …" } else { "" }
        ));
    }
    report.triangles = tris.len();
    report.min_triangle_angle_deg = tris
        .iter()
        .map(|t| tri_min_angle(t.map(|i| rest[i])))
        .fold(f64::MAX, f64::min);
    // Round away float noise in the report (e.g. 44.99999999999999 for a right isosceles).
    report.min_triangle_angle_deg = (report.min_triangle_angle_deg * 1e9).round() / 1e9;
    let flat = rest.iter().map(|p| [p[0], p[1]]).collect();
    Ok(Mesh {
        vertices: rest,
        flat,
        triangles: tris,
        triangle_face: tri_face,
        edges,
        vertex_map,
        edge_map,
        vertex_parent: parent,
        from_3d,
        report,
        vertex_fixed: Vec::new(),
        edge_fold_stiffness: Vec::new(),
        edge_fold_stage: Vec::new(),
        vertex_force: Vec::new(),
        vertex_displacement: Vec::new(),
    })
}

/// The root of `x` in the union-find forest `p`, halving paths on the way.
pub(crate) fn root(p: &mut [usize], mut x: usize) -> usize {
    while p[x] != x {
        p[x] = p[p[x]];
        x = p[x];
    }
    x
}

/// The Euclidean length of `v`.
pub(crate) fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}
