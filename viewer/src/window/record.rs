//! Recording what the window shows: a state per frame while the record button is on, saved
//! as a GIF (seen by the window's camera) or a glTF binary by `origami animate`'s writers.

use crate::animate::{self, Animation};
use crate::app::{AppError, Loaded};
use crate::cli::RenderArgs;
use crate::render::{Camera, View};
use bar_hinge::{Model, State};
use std::path::{Path, PathBuf};

/// A recording in progress.
pub(super) struct Recording {
    /// `gif` or `glb`.
    pub ext: &'static str,
    pub states: Vec<State>,
    pub percents: Vec<f32>,
}

impl Recording {
    /// Recordings stop (and save) by themselves at this many frames.
    pub const MAX_FRAMES: usize = 600;

    pub fn new(ext: &'static str) -> Recording {
        Recording {
            ext,
            states: Vec::new(),
            percents: Vec::new(),
        }
    }

    /// Adds a frame.
    pub fn push(&mut self, state: State, percent: f32) {
        self.states.push(state);
        self.percents.push(percent);
    }

    /// Where a recording of `l` goes: beside the pattern (`NAME-recording.gif` / `.glb`; the
    /// embedded pattern's in the working folder).
    pub fn path_for(l: &Loaded, ext: &str) -> PathBuf {
        let base = match &l.path {
            Some(p) => p.with_extension(""),
            None => PathBuf::from("miura"),
        };
        PathBuf::from(format!("{}-recording.{ext}", base.display()))
    }

    /// Saves the recording to `path` (its format by extension), the GIF `size` pixels, seen
    /// by `camera`.
    #[allow(clippy::too_many_arguments)]
    pub fn save(
        self,
        path: &Path,
        l: &Loaded,
        model: &Model,
        solver: String,
        camera: &Camera,
        size: (u32, u32),
        strain: Option<f32>,
    ) -> Result<(), AppError> {
        if self.states.is_empty() {
            return Err(AppError::input("nothing recorded"));
        }
        let n = self.states.len();
        let anim = Animation {
            model: model.clone(),
            states: self.states,
            percents: self.percents,
            stage_positions: None,
            steps: vec![0; n],
            converged: vec![true; n],
            seconds: 0.0,
            solver,
        };
        let look = RenderArgs {
            strain: strain.is_some(),
            strain_clip: strain.unwrap_or(5.0),
            size,
            view: View::Iso,
        };
        animate::write(l, &anim, &[path.to_path_buf()], &look, 30.0, Some(camera))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bar_hinge::{CpuSolver, Params, Solver};

    #[test]
    fn a_recording_saves_one_glb_morph_target_per_frame_and_its_path_is_beside_the_file() {
        let l = crate::app::load(None, 0).unwrap();
        let model = l.model().unwrap();
        let mut s = CpuSolver::new(model.clone(), Params::DEFAULT).unwrap();
        let mut r = Recording::new("glb");
        for _ in 0..4 {
            s.step(50).unwrap();
            r.push(s.read_state().unwrap(), 100.0);
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rec.glb");
        let cam = Camera::for_view(View::Iso, &[[0.0; 3], [1.0; 3]]);
        r.save(&path, &l, &model, "cpu".into(), &cam, (64, 48), None)
            .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..4], b"glTF");
        let jl = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        let json: serde_json::Value = serde_json::from_slice(&bytes[20..20 + jl]).unwrap();
        let targets = json["meshes"][0]["primitives"][0]["targets"]
            .as_array()
            .unwrap();
        assert_eq!(targets.len(), 4, "one morph target per recorded frame");
        assert!(Recording::new("gif")
            .save(&path, &l, &model, "cpu".into(), &cam, (64, 48), None)
            .is_err_and(|e| e.message.contains("nothing recorded")));
        assert_eq!(
            Recording::path_for(&l, "gif"),
            PathBuf::from("miura-recording.gif")
        );
        let mut named = crate::app::load(None, 0).unwrap();
        named.path = Some(PathBuf::from("/x/crane.svg"));
        assert_eq!(
            Recording::path_for(&named, "glb"),
            PathBuf::from("/x/crane-recording.glb")
        );
    }
}
