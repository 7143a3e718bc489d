//! `origami animate`: a fold recorded frame by frame, from one fold percent to another or
//! through the pattern's fold stages, written as a multi-frame FOLD ([`fold_frames`]), an
//! animated GIF ([`gif`]), a glTF binary with one morph target per frame ([`glb`]) or a
//! folder of PNG frames.
//!
//! The solver's state carries over from frame to frame (velocities included, no restart
//! from flat), so the path is the one the physics follows: frame `i` of `N` changes the
//! targets (the fold percent `P + (Q − P) i / (N − 1)`, or the stage targets of
//! [`bar_hinge::Schedule`] at position `K i / (N − 1)`) and then steps to convergence, or
//! `--steps-per-frame` steps, from where frame `i − 1` ended. Frame 0 is the state at `P`
//! (flat for the default 0), the last frame the state at `Q`.

pub mod fold_frames;
pub mod gif;
pub mod glb;

use crate::app::{AppError, Exit};
use bar_hinge::{Model, State};
use std::path::Path;

// The command and its drivers (native only: the command line, threads, the offscreen GPU).
#[cfg(not(target_arch = "wasm32"))]
mod run;
#[cfg(not(target_arch = "wasm32"))]
pub use run::{command, record, write, AnimateArgs, WriteTimes};

/// The recorded frames.
#[derive(Clone, Debug)]
pub struct Animation {
    /// The model as built from the file (full crease targets, before any stage).
    pub model: Model,
    /// Each frame's state (model order).
    pub states: Vec<State>,
    /// Each frame's fold percent.
    pub percents: Vec<f32>,
    /// Each frame's position along the stages (0 … K), with `--stages`.
    pub stage_positions: Option<Vec<f64>>,
    /// Steps (or Newton iterations) per frame.
    pub steps: Vec<u64>,
    /// Whether each frame converged (true for a fixed step count).
    pub converged: Vec<bool>,
    /// Solver seconds, all frames.
    pub seconds: f64,
    /// `cpu`, `gpu:<adapter>`.
    pub solver: String,
}

/// The output kinds, by extension (a path ending in `/` is a folder of PNG frames).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputKind {
    /// Multi-frame FOLD 1.2.
    Fold,
    /// Animated GIF.
    Gif,
    /// glTF 2.0 binary with morph targets.
    Glb,
    /// A folder of `frame-NNNN.png`.
    PngFolder,
}

impl OutputKind {
    /// The kind of `path`, or an error naming it and what is supported.
    pub fn of(path: &Path) -> Result<OutputKind, AppError> {
        let s = path.to_string_lossy();
        if s.ends_with('/') || s.ends_with(std::path::MAIN_SEPARATOR) {
            return Ok(OutputKind::PngFolder);
        }
        match crate::export::ext(path).as_str() {
            "fold" => Ok(OutputKind::Fold),
            "gif" => Ok(OutputKind::Gif),
            "glb" => Ok(OutputKind::Glb),
            "mp4" | "webm" => Err(AppError::new(
                Exit::Usage,
                format!(
                    "{}: no video encoder: no well-kept MP4/WebM encoder crate builds here without downloading a codec; write .gif, or PNG frames (DIR/) and encode them with ffmpeg",
                    path.display()
                ),
            )),
            _ => Err(AppError::new(
                Exit::Usage,
                format!(
                    "{}: unknown animation format: use .fold, .gif, .glb, or a folder ending in /",
                    path.display()
                ),
            )),
        }
    }
}

pub use crate::stages::Stages;
