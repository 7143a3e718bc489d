//! Writing a folded result by file extension: the one export path of the CLI (`--out`) and
//! the window (its Export buttons).

use crate::app::{self, AppError, Exit, Loaded};
use crate::render::{self, View};
use bar_hinge::{Model, State};
use std::path::Path;

/// The output formats, by extension.
pub const FORMATS: [&str; 5] = ["fold", "svg", "obj", "stl", "png"];

/// How the outputs are written.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportOptions {
    /// Added triangulation edges as FOLD 1.2's `J` instead of `F`.
    pub facets_as_join: bool,
    /// STL with each triangle twice, reversed.
    pub stl_double_sided: bool,
    /// PNG: colour by strain instead of the paper's colours.
    pub strain: bool,
    /// PNG: the strain (fraction) that maps to red.
    pub strain_clip: f32,
    /// PNG: the image size.
    pub size: (u32, u32),
    /// PNG: the camera.
    pub view: View,
}

impl ExportOptions {
    /// The defaults: `F` facets, one-sided STL, material colours, 5 % strain clip,
    /// 1024×768, isometric view.
    pub const DEFAULT: ExportOptions = ExportOptions {
        facets_as_join: false,
        stl_double_sided: false,
        strain: false,
        strain_clip: 0.05,
        size: (1024, 768),
        view: View::Iso,
    };
}

impl Default for ExportOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The extension of `path`, lower case.
pub fn ext(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Refuses an output whose extension is not one of [`FORMATS`] (checked before any work).
pub fn check_format(path: &Path) -> Result<(), AppError> {
    if FORMATS.contains(&ext(path).as_str()) {
        return Ok(());
    }
    Err(AppError::input(format!(
        "{}: unknown output format: use .fold, .svg, .obj, .stl or .png",
        path.display()
    )))
}

/// The bytes of `path`'s format for the state `state` of `model`, loaded from `l`;
/// `strain` is the per-node strain of the state (for strain colours).
pub fn encode(
    path: &Path,
    l: &Loaded,
    model: &Model,
    state: &State,
    strain: &[f32],
    options: &ExportOptions,
) -> Result<Vec<u8>, AppError> {
    check_format(path)?;
    let folded = app::folded_state(l, model, state);
    Ok(match ext(path).as_str() {
        "fold" => fold_io::write_fold(
            &app::folded_pattern(l, &folded, options.facets_as_join),
            &fold_io::FoldWriteOptions::DEFAULT,
        )
        .into_bytes(),
        "svg" => fold_io::write_svg(&l.pattern, &fold_io::SvgWriteOptions::DEFAULT).into_bytes(),
        "obj" => fold_io::write_obj(&folded).into_bytes(),
        "stl" => fold_io::write_stl(&folded, options.stl_double_sided),
        _ => {
            let positions: Vec<[f32; 3]> = state.pos.iter().map(|p| p.to_array()).collect();
            let colors = render::vertex_colors(options.strain, strain, options.strain_clip);
            let img = render::render_offscreen(&render::Scene {
                positions: &positions,
                triangles: &folded.triangles,
                colors: colors.as_deref(),
                view: options.view,
                size: options.size,
            })
            .map_err(|e| {
                AppError::new(Exit::Gpu, format!("{}: cannot render: {e}", path.display()))
            })?;
            render::encode_png(&img, options.size)
                .map_err(|e| AppError::input(format!("{}: {e}", path.display())))?
        }
    })
}

/// Writes `path` in its format (see [`encode`]).
pub fn write(
    path: &Path,
    l: &Loaded,
    model: &Model,
    state: &State,
    strain: &[f32],
    options: &ExportOptions,
) -> Result<(), AppError> {
    let bytes = encode(path, l, model, state, strain, options)?;
    std::fs::write(path, bytes)
        .map_err(|e| AppError::input(format!("{}: cannot write: {e}", path.display())))
}
