//! An animation as one multi-frame FOLD 1.2 file: frame 0 (the file's top level) the mesh as
//! a crease pattern (its vertices in the order `origami fold --out X.fold` writes them, the
//! input's first; its edges with their full target angles; its triangles), then one
//! `foldedForm` frame per animation frame in `file_frames`, each with `frame_inherit: true`
//! and `frame_parent: 0` (no chains, however many frames), holding only what changes:
//! `vertices_coords` (input units) and `edges_foldAngle` (degrees).

use super::Animation;
use crate::app::{self, Loaded};
use bar_hinge::State;
use glam::Vec3;
use serde_json::{json, Value};

/// The FOLD text of `anim`.
pub fn write(l: &Loaded, anim: &Animation) -> String {
    let model = &anim.model;
    let rest = State {
        pos: model.rest.clone(),
        vel: vec![Vec3::ZERO; model.nodes()],
        theta: vec![0.0; model.creases.len()],
        steps: 0,
    };
    let flat = app::folded_state(l, model, &rest);
    let mut cp = app::folded_pattern(l, &flat, false);
    // The crease pattern: the mesh's own coordinates (the input's, in f64: not the f32 round
    // trip of the model), each crease at its full target.
    cp.vertices = l.mesh.vertices.clone();
    if !l.mesh.from_3d {
        cp.dimension = 2;
    }
    for (i, e) in cp.edges.iter_mut().enumerate() {
        if let Some(c) = model.edge_crease[i] {
            e.fold_angle = Some((model.crease_target[c as usize] as f64).to_degrees());
        }
    }
    cp.frame_classes = vec!["creasePattern".into()];
    cp.frame_attributes = vec![if l.mesh.from_3d { "3D" } else { "2D" }.into()];
    let frames: Vec<Value> = anim
        .states
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let f = app::folded_state(l, model, s);
            let title = match &anim.stage_positions {
                Some(p) => format!("frame {k}: stage position {:.3}", p[k]),
                None => format!("frame {k}: {} %", anim.percents[k]),
            };
            json!({
                "frame_title": title,
                "frame_classes": ["foldedForm"],
                "frame_attributes": ["3D"],
                "frame_inherit": true,
                "frame_parent": 0,
                "vertices_coords": f.positions,
                "edges_foldAngle": f.edges.iter().map(|e| e.fold_angle).collect::<Vec<_>>(),
            })
        })
        .collect();
    fold_io::write_fold_frames(&cp, frames, &fold_io::FoldWriteOptions::DEFAULT)
}
