//! The plain data that fold-io hands on: [`CreasePattern`] (read from FOLD or SVG) and
//! [`FoldedState`] (what the writers of folded results take).

use serde_json::{Map, Value};

/// An edge's type, FOLD's `edges_assignment` letters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Assignment {
    /// `B`: border of the paper.
    Border,
    /// `M`: mountain fold (negative fold angle).
    Mountain,
    /// `V`: valley fold (positive fold angle).
    Valley,
    /// `F`: flat (facet) crease, target 0.
    Flat,
    /// `U`: unassigned: a hinge that swings freely.
    Unassigned,
    /// `C`: cut: stands for two border edges.
    Cut,
    /// `J`: join, a triangulation edge (FOLD 1.2); read as a facet crease.
    Join,
}

impl Assignment {
    /// All assignments, in FOLD's letter order `B M V F U C J`.
    pub const ALL: [Assignment; 7] = [
        Assignment::Border,
        Assignment::Mountain,
        Assignment::Valley,
        Assignment::Flat,
        Assignment::Unassigned,
        Assignment::Cut,
        Assignment::Join,
    ];

    /// The FOLD letter.
    pub fn letter(self) -> char {
        match self {
            Assignment::Border => 'B',
            Assignment::Mountain => 'M',
            Assignment::Valley => 'V',
            Assignment::Flat => 'F',
            Assignment::Unassigned => 'U',
            Assignment::Cut => 'C',
            Assignment::Join => 'J',
        }
    }

    /// Parses a FOLD letter (upper case, as the spec writes them).
    pub fn from_letter(s: &str) -> Option<Assignment> {
        Some(match s {
            "B" => Assignment::Border,
            "M" => Assignment::Mountain,
            "V" => Assignment::Valley,
            "F" => Assignment::Flat,
            "U" => Assignment::Unassigned,
            "C" => Assignment::Cut,
            "J" => Assignment::Join,
            _ => return None,
        })
    }

    /// The fold angle a file that gives none implies (degrees; `None` = free hinge), as
    /// METHOD.md §6 says: mountain −180, valley +180, flat and join 0, the rest free.
    pub fn default_fold_angle(self) -> Option<f64> {
        match self {
            Assignment::Mountain => Some(-180.0),
            Assignment::Valley => Some(180.0),
            Assignment::Flat | Assignment::Join => Some(0.0),
            Assignment::Border | Assignment::Unassigned | Assignment::Cut => None,
        }
    }
}

/// One edge of a crease pattern.
#[derive(Clone, Debug, PartialEq)]
pub struct Edge {
    /// Indices into [`CreasePattern::vertices`].
    pub vertices: [usize; 2],
    /// Its type.
    pub assignment: Assignment,
    /// Target fold angle in degrees, positive valley; `None` is a free hinge.
    pub fold_angle: Option<f64>,
}

/// A crease pattern (or folded form) as read from a FOLD or SVG file.
///
/// Coordinates are in the file's units (SVG: user units, y flipped). Every vertex has three
/// coordinates; `dimension` says whether the file gave two or three.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CreasePattern {
    /// Vertex coordinates; z is 0 for 2D input.
    pub vertices: Vec<[f64; 3]>,
    /// 2 or 3: how many coordinates the file gave (the largest over all vertices).
    pub dimension: usize,
    /// Edges with assignment and target angle.
    pub edges: Vec<Edge>,
    /// Faces as vertex cycles, if the file gave them (empty otherwise: crease-mesh traces them).
    pub faces: Vec<Vec<usize>>,
    /// `frame_classes`, e.g. `creasePattern` or `foldedForm`.
    pub frame_classes: Vec<String>,
    /// `frame_attributes`, e.g. `2D`, `3D`.
    pub frame_attributes: Vec<String>,
    /// `frame_unit`, if given.
    pub frame_unit: Option<String>,
    /// `frame_title`, if given.
    pub frame_title: Option<String>,
    /// File metadata: the `file_*` keys other than `file_frames` (`file_spec`, `file_creator`,
    /// `file_author`, `file_title`, `file_description`, `file_classes`), as in the file.
    pub file_meta: Map<String, Value>,
    /// Custom fields (keys with a colon), kept in file order and written back unchanged,
    /// except this project's own, read into the typed fields below ([`crate::origami_fields`]).
    pub custom: Map<String, Value>,
    /// `origami:edges_foldStiffness`: per edge, that crease's stiffness (replacing `k_fold`
    /// or `k_facet`) or `None` for the global value. Empty when the file has none.
    pub edge_fold_stiffness: Vec<Option<f64>>,
    /// `origami:edges_foldStage` (FOLD) or `data-stage` (SVG): per edge, the stage of a fold
    /// sequence in which it folds (1, 2, …, K without gaps), or `None` for every stage (it
    /// folds through the whole sequence). Empty when the file has none.
    pub edge_fold_stage: Vec<Option<u32>>,
    /// `origami:vertices_fixed`: per vertex, whether it is held fixed. Empty when the file
    /// has none.
    pub vertex_fixed: Vec<bool>,
    /// `origami:vertices_force`: per vertex, an external force (the model's force units, the
    /// input's directions) or `None`. Empty when the file has none.
    pub vertex_force: Vec<Option<[f64; 3]>>,
    /// `origami:vertices_displacement`: per vertex, a prescribed displacement (input units)
    /// or `None`. Empty when the file has none.
    pub vertex_displacement: Vec<Option<[f64; 3]>>,
    /// SVG input: per vertex, its ranks in the order Origami Simulator's importer meets its
    /// points (the element's stroke type: border, mountain, valley, cut, facet, undriven;
    /// then the element's kind: path, line, rect, polygon, polyline, others; then document
    /// order; then the point's order within the element), the first and the last time, for
    /// crease-mesh's app-compatible vertex merging. Empty for FOLD input.
    pub vertex_import_rank: Vec<[u64; 2]>,
    /// SVG input: per edge, its rank in Origami Simulator's edge list (borders, mountains,
    /// valleys, facets, undriven, cuts; then as for [`Self::vertex_import_rank`], the
    /// segment's order within its element last). Empty for FOLD input.
    pub edge_import_rank: Vec<u64>,
    /// SVG `viewBox` (min x, min y, width, height) in SVG coordinates, when read from SVG.
    pub view_box: Option<[f64; 4]>,
    /// What was filled in or ignored while reading, one message each, naming the file.
    pub warnings: Vec<String>,
}

impl CreasePattern {
    /// Whether the frame is a folded form (`frame_classes` contains `foldedForm`).
    pub fn is_folded_form(&self) -> bool {
        self.frame_classes.iter().any(|c| c == "foldedForm")
    }

    /// Count of edges per assignment, in [`Assignment::ALL`] order.
    pub fn count_by_assignment(&self) -> [usize; 7] {
        let mut counts = [0; 7];
        for e in &self.edges {
            let i = Assignment::ALL
                .iter()
                .position(|a| *a == e.assignment)
                .unwrap_or(0);
            counts[i] += 1;
        }
        counts
    }

    /// Axis-aligned bounding box `(min, max)` of the vertices, or `None` when there are none.
    pub fn bounding_box(&self) -> Option<([f64; 3], [f64; 3])> {
        bounding_box(&self.vertices)
    }
}

/// Axis-aligned bounding box of points, `None` when empty.
pub fn bounding_box(points: &[[f64; 3]]) -> Option<([f64; 3], [f64; 3])> {
    let first = *points.first()?;
    let mut lo = first;
    let mut hi = first;
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    Some((lo, hi))
}

/// A folded result, as the OBJ and STL writers take it (and as the viewer builds a folded FOLD
/// file from). Plain data: fold-io depends on no solver.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FoldedState {
    /// Folded 3D positions, in the input's units and frame.
    pub positions: Vec<[f64; 3]>,
    /// Flat-pattern 2D coordinates of the same vertices (texture coordinates in OBJ).
    pub flat: Vec<[f64; 2]>,
    /// Triangles, counter-clockwise in the flat pattern.
    pub triangles: Vec<[usize; 3]>,
    /// Edges with assignment and (current or target) fold angle.
    pub edges: Vec<Edge>,
}
