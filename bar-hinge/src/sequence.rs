//! Fold sequences: creases folded in stages, one group after another ([`Schedule`]).
//!
//! A stage number per crease (from the pattern's `origami:edges_foldStage` / `data-stage`,
//! 1 … K, or none) gives, at every position `s` of the sequence (0 = flat, K = all folded),
//! each crease's target as a fraction of its full target: a crease of stage `j` is flat until
//! `s = j − 1`, folds linearly while `s` goes to `j`, and holds its full target after; a
//! crease without a stage folds through the whole sequence, `s / K` of its target. The
//! solvers take these targets through [`crate::Solver::set_crease_targets`] with their state
//! kept, so a sequence follows the path the physics takes.

use crate::model::Model;

/// Each crease's stage, and how many stages there are.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Schedule {
    /// Per crease (model order): its stage, 1 … `stages`, or `None` (every stage).
    pub crease_stage: Vec<Option<u32>>,
    /// K, the number of stages (at least 1).
    pub stages: u32,
}

impl Schedule {
    /// The schedule of `model` from per-mesh-edge stages (`Mesh::edge_fold_stage`; an empty
    /// list: no stages). `None` when no crease has a stage.
    pub fn of_edges(model: &Model, edge_stage: &[Option<u32>]) -> Option<Schedule> {
        let mut crease_stage = vec![None; model.creases.len()];
        for (e, c) in model.edge_crease.iter().enumerate() {
            if let (Some(c), Some(s)) = (c, edge_stage.get(e).copied().flatten()) {
                crease_stage[*c as usize] = Some(s);
            }
        }
        let stages = crease_stage.iter().flatten().copied().max()?;
        Some(Schedule {
            crease_stage,
            stages,
        })
    }

    /// The fraction of its full target crease `c` has at sequence position `s` (clamped to
    /// 0 … K).
    pub fn fraction(&self, c: usize, s: f64) -> f64 {
        let s = s.clamp(0.0, self.stages as f64);
        match self.crease_stage[c] {
            Some(j) => (s - (j as f64 - 1.0)).clamp(0.0, 1.0),
            None => s / self.stages as f64,
        }
    }

    /// Every crease's target at position `s`: `full[c] × fraction(c, s)` (`full`: the
    /// model's full targets, [`Model::crease_target`]).
    pub fn targets(&self, full: &[f32], s: f64) -> Vec<f32> {
        full.iter()
            .enumerate()
            .map(|(c, &t)| (t as f64 * self.fraction(c, s)) as f32)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stage_folds_in_its_own_interval_and_holds_after() {
        let s = Schedule {
            crease_stage: vec![Some(1), Some(2), None],
            stages: 2,
        };
        let full = [1.0f32, -2.0, 4.0];
        assert_eq!(s.targets(&full, 0.0), vec![0.0, 0.0, 0.0]);
        assert_eq!(s.targets(&full, 0.5), vec![0.5, 0.0, 1.0]);
        assert_eq!(s.targets(&full, 1.0), vec![1.0, 0.0, 2.0]);
        assert_eq!(s.targets(&full, 1.5), vec![1.0, -1.0, 3.0]);
        assert_eq!(s.targets(&full, 2.0), vec![1.0, -2.0, 4.0]);
        // Outside 0 … K: clamped.
        assert_eq!(s.targets(&full, 7.0), s.targets(&full, 2.0));
        assert_eq!(s.targets(&full, -1.0), s.targets(&full, 0.0));
    }
}
