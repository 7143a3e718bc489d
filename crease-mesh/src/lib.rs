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
//!    Simulator does; a tie goes to the diagonal that continues a crease); larger polygons, non-convex ones and faces with holes by a constrained
//!    Delaunay triangulation (spade). Every added edge is a facet crease (`F`, target 0).
//! 4. **Cuts**: each cut (`C`) edge becomes two border edges, and the vertices along it are
//!    duplicated so its sides separate; where a cut ends inside the paper, the end vertex stays
//!    shared.
//!
//! ## Origami Simulator's mesh ([`Triangulation::App`], `--triangulation app`)
//!
//! The same SVG gives Origami Simulator's own mesh, so that a pattern folds here as it does
//! in the app (results depend on the triangulation). The app's rules, read from its
//! behaviour (its meshes of every shipped SVG, dumped by the app itself, are in the test
//! data) and from its source, and followed here:
//!
//! * **Import order.** The app meets the SVG's points grouped by stroke type (borders,
//!   mountains, valleys, cuts, facets, undriven), within a type by element kind (paths,
//!   lines, rects, polygons, polylines), then in document order, then in each element's own
//!   order (fold-io records this as `CreasePattern::vertex_import_rank`; its edge list
//!   groups cuts last, `edge_import_rank`). It reads `line`, `rect`, `polygon` and
//!   `polyline` coordinates through the browser's SVG DOM, in `f32`, and path data in `f64`
//!   (fold-io's `SvgReadOptions::app_compatible`, which `--triangulation app` turns on): the
//!   rounding can tip a quad's diagonal.
//! * **Merging** (3 user units). Points are taken in that order; each joins the first
//!   cluster whose first point lies closer than the tolerance, looked up in a grid of cells
//!   as wide as the tolerance keyed by rounding, searching the cell's x, then x − 1, then
//!   x + 1, each with its y, y − 1, y + 1; otherwise it starts a cluster. A cluster's vertex
//!   lands on its **last** point, not its first.
//! * **Crossings.** The app splits edges where they cross, walking its edge list from the
//!   end; a crossing near a split end (within the tolerance along either edge) takes that
//!   end, so a cluster of nearly concurrent crossings lies where its first pair crosses in
//!   that walk. Pairs are classified by where their lines cross, measured along each edge:
//!   inside both (farther than the tolerance from the ends) makes a point; inside one and
//!   within the tolerance of an end of the other splits the first at that end (a
//!   T-junction); an end merely near another edge, its line crossing elsewhere, splits
//!   nothing (the default splits there).
//! * **Redundant vertices.** A vertex on exactly two edges of one assignment whose
//!   directions are within `|cos θ + 1| < 0.01` of opposite (about 8° from straight) is
//!   removed and the edges joined, in the app's vertex order, the joined angle the mean of the
//!   non-zero ones.
//! * **Quads.** The diagonal of smaller squared length as computed; on an exact tie (a
//!   square, a rectangle) the diagonal through the face's corner that comes first in the
//!   app's vertex order.
//! * **Larger faces.** Ear clipping as the app's `earcut` does it: the app's list of the
//!   face (this mesh's ring turned so that its first corner in the app's order is second to
//!   last, in the SVG's own y), linked forward when its signed area is positive; an ear is a
//!   strictly convex corner with no reflex or straight corner in its triangle; after a cut
//!   the next candidate skips one corner; a failed turn drops repeated and collinear corners
//!   and tries again (the module `ear` has the details). Where the app would go on to its
//!   repair passes, the face is triangulated as by default.
//!
//! Paths are walked as the app walks them (fold-io's `SvgReadOptions::app_compatible`):
//! curves and arcs give nothing, a relative command after one, or after a close-path,
//! starts from the last point kept, and a move-to followed by curves only is still a point
//! the app meets (it can decide its cluster's place in the order; with no edge it is then
//! dropped as isolated).
//!
//! * **Cuts** are opened before the faces are triangulated, and that changes the faces: the
//!   app gives every vertex on a cut one copy per fan of faces between cuts, then removes
//!   every vertex (copies included) whose only two neighbours lie within `|cos θ + 1| <
//!   0.01` of opposite directions along edges of one assignment. A cut opens into two border
//!   edges, so a copy whose fan is a single face with a cut or border edge on both sides of
//!   the corner, straight, goes: that face loses the corner (its list keeps its turn, the
//!   corner is taken out where it stood) and its two sides become one border edge. Those
//!   corners are counted in `CleanupReport::collinear_vertices_merged`.
//! * **Duplicates after splitting.** A border split at a crease's end (a T-junction) can
//!   leave a piece that a crease already covers (`huffmanTower.svg`, whose border runs
//!   0.9 units from such an end): one edge stays, the crease (both modes).
//!
//! Not followed: a crease dangling inside a face (`housePopup.svg` has one of 4.9 units):
//! the app's ear clipping drops its free end, which then hangs on its one bar outside every
//! triangle; this mesh triangulates the face around it, with two facet creases more
//! than the app's (the only shipped SVG whose mesh differs). Faces with holes, which the app
//! cannot mesh, are triangulated as by default. The default stays
//! [`Triangulation::Delaunay`]: its triangles are well shaped wherever a face is large or
//! non-convex, it meshes holes, and its merge keeps each cluster's first vertex where the
//! file put it.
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

mod assemble;
mod cleanup;
mod ear;
mod faces;
mod given_faces;
mod graph;
mod triangulate;
mod types;

pub use fold_io::{Assignment, CreasePattern};
pub use types::{
    CleanupReport, EdgeOrigin, Mesh, MeshEdge, MeshError, MeshOptions, Tolerance, Triangulation,
    MAX_EDGES,
};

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
    let mut mesh = if use_faces {
        given_faces::from_faces(cp, file, three_d || cp.is_folded_form())?
    } else {
        graph::from_graph(cp, options, file)?
    };
    assemble::carry_fields(cp, &mut mesh);
    Ok(mesh)
}
