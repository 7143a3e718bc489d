//! The plain data crease-mesh hands on ([`Mesh`], [`MeshEdge`], [`CleanupReport`]), its
//! options ([`MeshOptions`]) and errors ([`MeshError`]).

use fold_io::Assignment;

/// How close two vertices must be to merge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tolerance {
    /// An absolute distance in the pattern's units.
    Absolute(f64),
    /// A fraction of the pattern's size (the larger side of its bounding box).
    Relative(f64),
}

/// Options for [`build_mesh`](crate::build_mesh).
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
    /// Whose import rules mesh a planar graph (SVG input, FOLD without faces). Default
    /// [`Triangulation::Delaunay`].
    pub triangulation: Triangulation,
}

/// Whose rules turn a planar graph into a mesh (see the crate doc, "Origami Simulator's
/// mesh").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Triangulation {
    /// This project's: vertices merged in file order; quads split along the shorter
    /// diagonal; larger faces, and faces with holes, by a constrained Delaunay
    /// triangulation (well-shaped triangles, holes the app cannot mesh).
    #[default]
    Delaunay,
    /// Origami Simulator's, so that a file gives the app's mesh: vertices merged in the
    /// order its importer meets them, the first one keeping its position.
    App,
}

impl MeshOptions {
    /// FOLD's defaults.
    pub const DEFAULT: MeshOptions = MeshOptions {
        merge_tolerance: Tolerance::Relative(1e-9),
        force_cleanup: false,
        merge_collinear: false,
        triangulation: Triangulation::Delaunay,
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

    /// Sets [`Self::triangulation`].
    pub fn with_triangulation(mut self, t: Triangulation) -> Self {
        self.triangulation = t;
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
    /// Collinear degree-2 vertices removed (with [`MeshOptions::merge_collinear`], or by
    /// Origami Simulator's rules with [`Triangulation::App`], cut copies left straight
    /// included).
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
    /// Per mesh vertex, held fixed (from the pattern's `vertex_fixed`; cut copies follow
    /// their original). Empty when the pattern fixes none.
    pub vertex_fixed: Vec<bool>,
    /// Per mesh edge, the crease stiffness of the input edge it comes from (the pattern's
    /// `edge_fold_stiffness`); `None` for the global value. Empty when the pattern sets none.
    pub edge_fold_stiffness: Vec<Option<f64>>,
    /// Per mesh edge, the fold stage of the input edge it comes from (the pattern's
    /// `edge_fold_stage`); `None` for every stage, and for edges the mesher added. Empty when
    /// the pattern sets none.
    pub edge_fold_stage: Vec<Option<u32>>,
    /// Per mesh vertex, the pattern's `vertex_force` (on the mesh vertex an input vertex
    /// became; a cut's copies carry none). Empty when the pattern has none.
    pub vertex_force: Vec<Option<[f64; 3]>>,
    /// Per mesh vertex, the pattern's `vertex_displacement` (cut copies follow their
    /// original). Empty when the pattern has none.
    pub vertex_displacement: Vec<Option<[f64; 3]>>,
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

/// The largest edge count [`build_mesh`](crate::build_mesh) accepts (bounded time and memory on hostile input).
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
