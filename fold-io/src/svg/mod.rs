//! SVG crease patterns: the document tree (`tree`), its CSS (`css`) and transforms
//! (`transform`), reading (`read`) and writing (`write`).

mod css;
mod read;
mod transform;
mod tree;
mod write;

pub use read::{read_svg, SvgReadOptions};
pub use write::{write_svg, SvgWriteOptions};
