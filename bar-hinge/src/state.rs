//! The solver's state (what a step reads and writes) and the check that a state fits a model.

use crate::error::SolverError;
use crate::model::Model;
use glam::Vec3;

/// The solver's state: what a step reads and writes.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Node positions, model units.
    pub pos: Vec<Vec3>,
    /// Node velocities.
    pub vel: Vec<Vec3>,
    /// Unwrapped fold angle of each crease, radians.
    pub theta: Vec<f32>,
    /// Steps taken.
    pub steps: u64,
}

/// Checks that `state` has one position and velocity per node and one θ per crease.
pub fn check_state(model: &Model, state: &State) -> Result<(), SolverError> {
    let (n, c) = (model.nodes(), model.creases.len());
    if state.pos.len() == n && state.vel.len() == n && state.theta.len() == c {
        return Ok(());
    }
    Err(SolverError::BadState(format!(
        "{} positions, {} velocities and {} fold angles for a model of {n} nodes and {c} creases",
        state.pos.len(),
        state.vel.len(),
        state.theta.len()
    )))
}
