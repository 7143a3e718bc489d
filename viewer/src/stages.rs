//! A pattern's fold stages: per-crease stage numbers, or a multi-frame FOLD's frames, as
//! crease targets along a timeline (`origami animate --stages`, the window's and the web
//! page's stage slider).

use crate::app::{AppError, Loaded};
use bar_hinge::{Model, Schedule};

/// Where a sequence's stages come from.
#[derive(Clone, Debug, PartialEq)]
pub enum Stages {
    /// A stage number per crease (`origami:edges_foldStage`, `data-stage`).
    Creases(Schedule),
    /// A multi-frame FOLD whose frames 1 … K give the crease targets after each stage (in
    /// model crease order, radians); stage k moves every crease from its target after stage
    /// k − 1 (flat before stage 1) to its target in frame k.
    Frames(Vec<Vec<f32>>),
}

impl Stages {
    /// The pattern's stages: its per-crease stage numbers, or else its FOLD frames; an error
    /// when it has neither, or when a frame's topology differs from frame 0's.
    pub fn of(l: &Loaded, model: &Model) -> Result<Stages, AppError> {
        if let Some(s) = Schedule::of_edges(model, &l.mesh.edge_fold_stage) {
            return Ok(Stages::Creases(s));
        }
        if let Some(frames) = frame_targets(l, model)? {
            return Ok(Stages::Frames(frames));
        }
        Err(AppError::input(format!(
            "{}: --stages, but no crease has a fold stage (origami:edges_foldStage in FOLD, data-stage in SVG) and the file has no file_frames to fold through",
            l.name
        )))
    }

    /// K, the number of stages.
    pub fn count(&self) -> usize {
        match self {
            Stages::Creases(s) => s.stages as usize,
            Stages::Frames(f) => f.len(),
        }
    }

    /// Every crease's target at sequence position `s` (0 … K); `full`: the model's targets.
    pub fn targets(&self, full: &[f32], s: f64) -> Vec<f32> {
        match self {
            Stages::Creases(sch) => sch.targets(full, s),
            Stages::Frames(f) => {
                let s = s.clamp(0.0, f.len() as f64);
                let k = (s.ceil() as usize).max(1);
                let frac = (s - (k - 1) as f64) as f32;
                let to = &f[k - 1];
                let zero = vec![0.0; to.len()];
                let from = if k >= 2 { &f[k - 2] } else { &zero };
                from.iter()
                    .zip(to)
                    .map(|(a, b)| a + (b - a) * frac)
                    .collect()
            }
        }
    }
}

/// The crease targets of each of a FOLD file's `file_frames` (`None`: not a FOLD file or
/// no frames). A frame must keep frame 0's vertices, edges and faces (only angles, and
/// coordinates, may change); a crease whose edge has no angle in a frame keeps the one it had.
fn frame_targets(l: &Loaded, model: &Model) -> Result<Option<Vec<Vec<f32>>>, AppError> {
    let text = match (&l.text, l.path.as_deref()) {
        // Loaded from text (the web page): a FOLD text by its name.
        (Some(t), _) => {
            if fold_io::Format::of(std::path::Path::new(&l.name)) == Some(fold_io::Format::Svg)
                || t.trim_start().starts_with('<')
            {
                return Ok(None);
            }
            t.clone()
        }
        (None, Some(path)) => {
            if fold_io::Format::of(path) != Some(fold_io::Format::Fold) {
                return Ok(None);
            }
            std::fs::read_to_string(path)
                .map_err(|e| AppError::input(format!("{}: cannot read: {e}", l.name)))?
        }
        (None, None) => return Ok(None),
    };
    let root: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| AppError::input(format!("{}: {e}", l.name)))?;
    let frames = fold_io::count_frames(&root);
    if frames < 2 {
        return Ok(None);
    }
    let base = &l.pattern;
    let mut targets = model
        .crease_target
        .iter()
        .map(|_| 0.0f32)
        .collect::<Vec<_>>();
    let mut out = Vec::with_capacity(frames - 1);
    for k in 1..frames {
        let cp = fold_io::read_fold(
            &text,
            &l.name,
            &fold_io::FoldReadOptions::DEFAULT.with_frame(k),
        )?;
        let at = format!("{}: file_frames[{}]", l.name, k - 1);
        if cp.vertices.len() != base.vertices.len() {
            return Err(AppError::input(format!(
                "{at}: vertices_coords has {} vertices, frame 0 {}: a fold sequence keeps the topology (use frame_inherit)",
                cp.vertices.len(),
                base.vertices.len()
            )));
        }
        if cp.edges.len() != base.edges.len() {
            return Err(AppError::input(format!(
                "{at}: edges_vertices has {} edges, frame 0 {}",
                cp.edges.len(),
                base.edges.len()
            )));
        }
        if let Some(i) =
            (0..cp.edges.len()).find(|&i| cp.edges[i].vertices != base.edges[i].vertices)
        {
            return Err(AppError::input(format!(
                "{at}: edges_vertices[{i}] is {:?}, in frame 0 {:?}",
                cp.edges[i].vertices, base.edges[i].vertices
            )));
        }
        if !cp.faces.is_empty() && cp.faces != base.faces {
            let i = (0..cp.faces.len().min(base.faces.len()))
                .find(|&i| cp.faces[i] != base.faces[i])
                .unwrap_or(cp.faces.len().min(base.faces.len()));
            return Err(AppError::input(format!(
                "{at}: faces_vertices differs from frame 0's at face {i}"
            )));
        }
        for (m, e) in l.mesh.edges.iter().enumerate() {
            let (Some(c), crease_mesh::EdgeOrigin::Input(i)) = (model.edge_crease[m], e.origin)
            else {
                continue;
            };
            if let Some(a) = cp.edges.get(i).and_then(|e| e.fold_angle) {
                targets[c as usize] = a.to_radians() as f32;
            }
        }
        out.push(targets.clone());
    }
    Ok(Some(out))
}
