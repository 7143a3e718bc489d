//! # fold-io: crease patterns in and out
//!
//! The first stage of the origami simulator: it reads FOLD (spec 1.0–1.2) and SVG crease
//! patterns into one plain struct, [`CreasePattern`], and writes FOLD, SVG, OBJ and STL.
//! It knows no mesh and no solver: merging near vertices, splitting crossings and tracing
//! faces belong to `crease-mesh`.
//!
//! ## Conventions
//!
//! * Fold angles are in degrees, positive for valley, negative for mountain, `None` for a free
//!   hinge (a FOLD `null`; Origami Simulator's documented meaning).
//! * FOLD: missing fields are filled in with one warning each (no `edges_assignment`: all `U`,
//!   or inferred from the angles' signs when angles are given; no `edges_foldAngle`: M −180,
//!   V +180, F/J 0, B/C/U free; the pre-1.1 names `edges_foldAngles`/`edges_lengths`; edges
//!   from `vertices_vertices`). Custom fields (keys with a colon) are kept and written back;
//!   this project's own (`origami:edges_foldStiffness`, `origami:vertices_fixed`) are read into
//!   typed fields of the pattern ([`origami_fields`]).
//! * SVG: stroke colour gives the type and `opacity × stroke-opacity × 180°` the angle, as
//!   Origami Simulator reads them (see [`color`]). The result is 2D, in user units, with
//!   **SVG's y axis flipped**: an SVG point (x, y) becomes (x, −y), so faces read
//!   counter-clockwise seen from +z and a valley drawn in the SVG folds as a valley, exactly
//!   as Origami Simulator folds it. Curves (path curves and arcs, circles, ellipses) are
//!   flattened by lyon_geom to [`SvgReadOptions::curve_tolerance`] (default 0.2 user units,
//!   measured before transforms); all coordinates, path data included, are read in `f64`.
//!   Elements with other colours and elements that carry no creases (`text`, `image`, …) are
//!   counted and reported in warnings; `<defs>`/`<symbol>` contents are skipped. A DOCTYPE with
//!   entity declarations is refused: entities are never expanded.
//!
//! ## Example
//!
//! ```
//! let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">
//!   <rect x="0" y="0" width="10" height="10" stroke="#000"/>
//!   <line x1="0" y1="0" x2="10" y2="10" stroke="#0000ff" stroke-opacity="0.5"/>
//! </svg>"##;
//! let cp = fold_io::read_svg(svg, "square.svg", &fold_io::SvgReadOptions::DEFAULT).unwrap();
//! assert_eq!(cp.edges.len(), 5);
//! let valley = cp.edges.iter().find(|e| e.assignment == fold_io::Assignment::Valley).unwrap();
//! assert_eq!(valley.fold_angle, Some(90.0));
//! // SVG y points down; the pattern's y points up.
//! assert!(cp.vertices.iter().all(|p| p[1] <= 0.0));
//!
//! let text = fold_io::write_fold(&cp, &fold_io::FoldWriteOptions::DEFAULT);
//! let back = fold_io::read_fold(&text, "square.fold", &fold_io::FoldReadOptions::DEFAULT).unwrap();
//! assert_eq!(back.edges, cp.edges);
//! ```

pub mod color;
mod error;
mod export;
mod fold;
pub mod origami_fields;
mod path_data;
mod pattern;
mod svg;

pub use error::{Error, Result};
pub use export::{write_obj, write_stl};
pub use fold::{
    count_frames, read_fold, write_fold, write_fold_frames, FoldReadOptions, FoldWriteOptions,
};
pub use pattern::{bounding_box, Assignment, CreasePattern, Edge, FoldedState};
pub use svg::{read_svg, write_svg, SvgReadOptions, SvgWriteOptions};

use std::path::Path;

/// Options for [`read_file`]: the FOLD and SVG options together.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReadOptions {
    /// For `.fold` files.
    pub fold: FoldReadOptions,
    /// For `.svg` files.
    pub svg: SvgReadOptions,
}

/// The input formats, chosen by file extension (case-insensitive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.fold` (JSON).
    Fold,
    /// `.svg`.
    Svg,
}

impl Format {
    /// The format of a path by its extension, if fold-io reads it.
    pub fn of(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "fold" | "json" => Some(Format::Fold),
            "svg" => Some(Format::Svg),
            _ => None,
        }
    }
}

/// Reads a text in the given format. `file` names it in errors.
pub fn read_str(
    text: &str,
    format: Format,
    file: &str,
    options: &ReadOptions,
) -> Result<CreasePattern> {
    match format {
        Format::Fold => read_fold(text, file, &options.fold),
        Format::Svg => read_svg(text, file, &options.svg),
    }
}

/// Reads a `.fold` or `.svg` file.
pub fn read_file(path: &Path, options: &ReadOptions) -> Result<CreasePattern> {
    let file = path.display().to_string();
    let format = Format::of(path).ok_or_else(|| Error::UnknownFormat { file: file.clone() })?;
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        file: file.clone(),
        source,
    })?;
    let text = String::from_utf8(bytes).map_err(|e| Error::Invalid {
        file: file.clone(),
        message: format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ),
    })?;
    read_str(&text, format, &file, options)
}
