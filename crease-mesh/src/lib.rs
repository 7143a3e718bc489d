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
