//! # crease-mesh: any crease pattern to a clean triangulated mesh
//!
//! The second stage: it takes fold-io's [`CreasePattern`] and returns a [`Mesh`] that the
//! bar-and-hinge model consumes: vertices, counter-clockwise triangles, and edges with their
//! assignment, target angle and one or two adjacent triangles, plus maps from the input's
//! vertex and edge indices to the mesh's.
//!
//! ## Stages
//!
//! 1. **Planar graph cleanup** (2D input without faces, which is every SVG; or on request with
//!    [`MeshOptions::force_cleanup`]): merge vertices closer than the tolerance (greedy, in
//!    index order, so the lower index survives), drop zero-length and duplicate edges (on a
//!    conflict the crease wins over the border, with a warning), split edges at crossings and
//!    T-junctions (a uniform grid keeps this near-linear, not O(E²)), drop vertices on no edge,
//!    optionally merge collinear degree-2 vertices. Vertex order is kept: new vertices
//!    (crossings, cut copies) are appended.
//! 2. **Faces**: from `faces_vertices` when present (2D crease patterns oriented
//!    counter-clockwise; 3D or folded forms keep the file's orientation, made consistent
//!    across each component); otherwise traced from the planar graph (half-edges sorted by
//!    angle), dropping each component's outer face. A face bounded only by border edges with
//!    paper on their other side is a **hole**; a component floating inside a face of another
//!    (a border loop, or loose creases) becomes an inner loop of that face.
//! 3. **Triangulation**: triangles stay; quads split along the shorter diagonal (as Origami
//!    Simulator does); larger polygons, non-convex ones and faces with holes by a constrained
//!    Delaunay triangulation (spade). Every added edge is a facet crease (`F`, target 0).
//! 4. **Cuts**: each cut (`C`) edge becomes two border edges, and the vertices along it are
//!    duplicated so its sides separate; where a cut ends inside the paper, the end vertex stays
//!    shared.
//!
//! ## Example
//!
//! ```
//! use fold_io::{read_svg, SvgReadOptions, Assignment};
//! let svg = r##"<svg xmlns="http://www.w3.org/2000/svg">
//!   <rect x="0" y="0" width="100" height="100" stroke="#000"/>
//!   <line x1="0" y1="0" x2="100" y2="100" stroke="#f00"/>
//! </svg>"##;
//! let cp = read_svg(svg, "square.svg", &SvgReadOptions::DEFAULT).unwrap();
//! let mesh = crease_mesh::build_mesh(&cp, &crease_mesh::MeshOptions::for_svg(), "square.svg").unwrap();
//! assert_eq!(mesh.triangles.len(), 2);
//! let creases: Vec<_> = mesh.edges.iter().filter(|e| e.right.is_some()).collect();
//! assert_eq!(creases.len(), 1);
//! assert_eq!(creases[0].assignment, Assignment::Mountain);
//! assert_eq!(mesh.report.min_triangle_angle_deg, 45.0);
//! ```

mod cleanup;
mod faces;
mod triangulate;

pub use fold_io::{Assignment, CreasePattern};
use std::collections::{BTreeMap, HashMap};

/// How close two vertices must be to merge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tolerance {
    /// An absolute distance in the pattern's units.
    Absolute(f64),
    /// A fraction of the pattern's size (the larger side of its bounding box).
    Relative(f64),
}

/// Options for [`build_mesh`].
#[derive(Clone, Debug, PartialEq)]
pub struct MeshOptions {
    /// Vertex merge tolerance. [`MeshOptions::for_svg`]: 3 user units (Origami Simulator's);
    /// [`MeshOptions::for_fold`] and `DEFAULT`: 1e-9 of the pattern size.
    pub merge_tolerance: Tolerance,
    /// Clean up the planar graph and trace faces even when the file gives `faces_vertices`.
    /// Default false.
    pub force_cleanup: bool,
    /// Remove degree-2 vertices between collinear edges of the same assignment and angle.
    /// Default false.
    pub merge_collinear: bool,
}

impl MeshOptions {
    /// FOLD's defaults.
    pub const DEFAULT: MeshOptions = MeshOptions {
        merge_tolerance: Tolerance::Relative(1e-9),
        force_cleanup: false,
        merge_collinear: false,
    };

    /// Defaults for SVG input: merge within 3 user units, as Origami Simulator does.
    pub fn for_svg() -> MeshOptions {
        MeshOptions {
            merge_tolerance: Tolerance::Absolute(3.0),
            ..Self::DEFAULT
        }
    }

    /// Defaults for FOLD input.
    pub fn for_fold() -> MeshOptions {
        Self::DEFAULT
    }

    /// Sets the merge tolerance.
    pub fn with_merge_tolerance(mut self, t: Tolerance) -> Self {
        self.merge_tolerance = t;
        self
    }

    /// Sets [`Self::force_cleanup`].
    pub fn with_force_cleanup(mut self, on: bool) -> Self {
        self.force_cleanup = on;
        self
    }

    /// Sets [`Self::merge_collinear`].
    pub fn with_merge_collinear(mut self, on: bool) -> Self {
        self.merge_collinear = on;
        self
    }
}

impl Default for MeshOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Where a mesh edge came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeOrigin {
    /// From this input edge (all of it, or a piece after splitting).
    Input(usize),
    /// Added by the triangulation: a facet crease.
    Added,
}

/// One mesh edge: a bar, and a crease when it has two triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshEdge {
    /// Its two vertices, oriented so that `left` runs `vertices[0] → vertices[1]`
    /// counter-clockwise.
    pub vertices: [usize; 2],
    /// Its type; the two sides of a cut are `Border`, added edges `Flat`.
    pub assignment: Assignment,
    /// Target fold angle in degrees (positive valley); `None` for a free hinge.
    pub target: Option<f64>,
    /// The triangle on its left.
    pub left: usize,
    /// The triangle on its right, if any (then it is a crease).
    pub right: Option<usize>,
    /// The input edge it came from.
    pub origin: EdgeOrigin,
}

/// What cleanup, face finding and triangulation did; `origami info` prints it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CleanupReport {
    /// Vertices merged into a nearer-than-tolerance earlier vertex.
    pub vertices_merged: usize,
    /// Edges dropped because both ends merged into one vertex.
    pub zero_length_edges_dropped: usize,
    /// Edges dropped as duplicates of another.
    pub duplicate_edges_dropped: usize,
    /// Proper crossings split (each adds one vertex).
    pub crossings_split: usize,
    /// T-junctions split (an endpoint on another edge's interior).
    pub t_junctions_split: usize,
    /// Vertices on no edge, dropped.
    pub isolated_vertices_dropped: usize,
    /// Collinear degree-2 vertices removed (only with [`MeshOptions::merge_collinear`]).
    pub collinear_vertices_merged: usize,
    /// Faces (polygons) found.
    pub faces: usize,
    /// Holes found.
    pub holes: usize,
    /// Connected components of the edge graph.
    pub components: usize,
    /// Triangles made.
    pub triangles: usize,
    /// Facet creases added by the triangulation.
    pub facet_creases_added: usize,
    /// Vertex copies made to open cuts.
    pub cut_vertices_duplicated: usize,
    /// Input edges that lie on no face (outside the paper, or inside a hole): not in the mesh.
    pub edges_off_paper: usize,
    /// Smallest interior angle of any triangle, degrees.
    pub min_triangle_angle_deg: f64,
    /// Everything worth telling the user, one line each, naming the file and index.
    pub warnings: Vec<String>,
}

/// The triangulated mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Rest (and starting) coordinates: the flat pattern at z = 0 for 2D input, the file's 3D
    /// coordinates otherwise.
    pub vertices: Vec<[f64; 3]>,
    /// Flat 2D coordinates (for 3D input, the x and y of the 3D coordinates).
    pub flat: Vec<[f64; 2]>,
    /// Triangles, counter-clockwise in the flat pattern (for 3D input, in the file's face
    /// orientation).
    pub triangles: Vec<[usize; 3]>,
    /// For each triangle, the face (polygon) it came from.
    pub triangle_face: Vec<usize>,
    /// Edges: input edges first (in input order, pieces in order), added facet creases last.
    pub edges: Vec<MeshEdge>,
    /// Input vertex index → mesh vertex index (`None` when dropped as isolated).
    pub vertex_map: Vec<Option<usize>>,
    /// Input edge index → mesh edges made from it (empty when it was dropped).
    pub edge_map: Vec<Vec<usize>>,
    /// For each mesh vertex, the mesh vertex it copies (itself unless it opens a cut).
    pub vertex_parent: Vec<usize>,
    /// True when the input was 3D or a folded form (rest state from the coordinates).
    pub from_3d: bool,
    /// What happened.
    pub report: CleanupReport,
}

/// Why a mesh could not be built.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The pattern has no face at all to fold.
    #[error("{file}: no faces: the edges enclose no area (is the border drawn in black, #000?)")]
    NoFaces {
        /// The file.
        file: String,
    },
    /// A coordinate is not finite.
    #[error("{file}: vertex {index} has a non-finite coordinate")]
    NonFinite {
        /// The file.
        file: String,
        /// The vertex.
        index: usize,
    },
    /// More edges than [`MAX_EDGES`].
    #[error("{file}: {edges} edges is more than the {max} crease-mesh accepts")]
    TooLarge {
        /// The file.
        file: String,
        /// Its edge count.
        edges: usize,
        /// The limit.
        max: usize,
    },
}

/// The largest edge count [`build_mesh`] accepts (bounded time and memory on hostile input).
pub const MAX_EDGES: usize = 4_000_000;

/// An edge of the planar graph during cleanup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GraphEdge {
    pub a: usize,
    pub b: usize,
    pub assignment: Assignment,
    pub angle: Option<f64>,
    pub origin: usize,
}

/// The input's edges as graph edges, each remembering its input index.
fn graph_edges(cp: &CreasePattern) -> Vec<GraphEdge> {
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

fn pattern_size(pts: &[[f64; 3]]) -> f64 {
    fold_io::bounding_box(pts)
        .map(|(lo, hi)| (hi[0] - lo[0]).max(hi[1] - lo[1]).max(hi[2] - lo[2]))
        .unwrap_or(0.0)
}

/// Builds the mesh. `file` names the input in warnings and errors.
pub fn build_mesh(
    cp: &CreasePattern,
    options: &MeshOptions,
    file: &str,
) -> Result<Mesh, MeshError> {
    for (i, p) in cp.vertices.iter().enumerate() {
        if !p.iter().all(|x| x.is_finite()) {
            return Err(MeshError::NonFinite {
                file: file.into(),
                index: i,
            });
        }
    }
    if cp.edges.len() > MAX_EDGES {
        return Err(MeshError::TooLarge {
            file: file.into(),
            edges: cp.edges.len(),
            max: MAX_EDGES,
        });
    }
    let three_d = cp.dimension == 3 && cp.vertices.iter().any(|p| p[2] != 0.0);
    let use_faces = !cp.faces.is_empty() && !options.force_cleanup;
    if use_faces {
        from_faces(cp, file, three_d || cp.is_folded_form())
    } else {
        from_graph(cp, options, file)
    }
}

fn from_graph(cp: &CreasePattern, options: &MeshOptions, file: &str) -> Result<Mesh, MeshError> {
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
    let pts: Vec<[f64; 2]> = cp.vertices.iter().map(|p| [p[0], p[1]]).collect();
    let n_in = pts.len();
    let edges = graph_edges(cp);
    let map = cleanup::merge_map(&pts, tol, 0);
    report.vertices_merged = map.iter().enumerate().filter(|(i, m)| *i != **m).count();
    let edges = cleanup::remap_edges(&edges, &map, &mut report, file);
    let mut g = cleanup::Graph { pts, edges };
    cleanup::split_crossings(&mut g, tol, &mut report);
    // Crossing points of three or more lines land near each other: merge the new ones.
    let mut chain: Vec<usize> = map.clone();
    if g.pts.len() > n_in {
        let m2 = cleanup::merge_map(&g.pts, tol, n_in);
        let extra = m2.iter().enumerate().filter(|(i, m)| *i != **m).count();
        report.vertices_merged += extra;
        g.edges = cleanup::remap_edges(&g.edges, &m2, &mut report, file);
        for c in chain.iter_mut() {
            *c = m2[*c];
        }
    }
    if options.merge_collinear {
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
    for (i, p) in g.pts.iter().enumerate() {
        if used[i] {
            compact[i] = pts.len();
            pts.push(*p);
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
    for f in &traced.faces {
        match triangulate::triangulate(&pts, f, &continues) {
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
    assemble(
        rest,
        tris,
        tri_face,
        &g.edges,
        vertex_map,
        cp.edges.len(),
        false,
        report,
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

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn from_faces(cp: &CreasePattern, file: &str, keep_orientation: bool) -> Result<Mesh, MeshError> {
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
        match triangulate::triangulate(&local, &lf, &|_, _| false) {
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
        pts.clone(),
        tris,
        tri_face,
        &edges,
        vertex_map,
        cp.edges.len(),
        keep_orientation,
        report,
        file,
    )
}

fn root(p: &mut [usize], mut x: usize) -> usize {
    while p[x] != x {
        p[x] = p[p[x]];
        x = p[x];
    }
    x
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

/// Opens cuts by duplicating vertices, then builds the edges from the triangles.
#[allow(clippy::too_many_arguments)]
fn assemble(
    mut rest: Vec<[f64; 3]>,
    mut tris: Vec<[usize; 3]>,
    tri_face: Vec<usize>,
    gedges: &[GraphEdge],
    vertex_map: Vec<Option<usize>>,
    n_input_edges: usize,
    from_3d: bool,
    mut report: CleanupReport,
    file: &str,
) -> Result<Mesh, MeshError> {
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
            let mut by_w: HashMap<usize, Vec<usize>> = HashMap::new();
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
    })
}
