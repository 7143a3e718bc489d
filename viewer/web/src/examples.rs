//! The patterns in the page's examples menu, built into the page (`viewer/web/examples/`,
//! drawn for this project); the bundled 6×6 Miura-ori is the viewer's own
//! ([`viewer::app::DEFAULT_PATTERN`]). The workspace's `tests/tests/web.rs` folds each one.

use viewer::app::{self, AppError, Loaded};

/// One example: its menu name, its file name and its text.
pub struct Example {
    /// As the menu shows it.
    pub name: &'static str,
    /// A file name (its extension gives the format).
    pub file: &'static str,
    /// The pattern (`None`: the viewer's bundled Miura-ori).
    pub text: Option<&'static str>,
}

/// The menu, in order.
pub const EXAMPLES: [Example; 4] = [
    Example {
        name: "Miura-ori 6×6 (bundled)",
        file: "miura.fold",
        text: None,
    },
    Example {
        name: "Waterbomb base",
        file: "waterbomb-base.svg",
        text: Some(include_str!("../examples/waterbomb-base.svg")),
    },
    Example {
        name: "Preliminary base",
        file: "preliminary-base.svg",
        text: Some(include_str!("../examples/preliminary-base.svg")),
    },
    Example {
        name: "Accordion pleats",
        file: "pleats.svg",
        text: Some(include_str!("../examples/pleats.svg")),
    },
];

/// Reads and meshes an example as a dropped file of that name would be.
pub fn load(e: &Example) -> Result<Loaded, AppError> {
    match e.text {
        None => app::load(None, 0),
        Some(text) => app::load_text(text, e.file, crease_mesh::Triangulation::Delaunay),
    }
}
