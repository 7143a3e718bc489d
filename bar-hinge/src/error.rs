//! Why a solver stopped or refused: [`SolverError`], shared by every solver.

use crate::params::ParamError;

/// Why stepping stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// Positions or velocities became NaN or infinite, a node flew off ([`crate::MAX_RADIUS`]) or
    /// the bars stretched beyond [`crate::MAX_GLOBAL_ERROR_PERCENT`]. Checked after every
    /// [`crate::Solver::advance`] call.
    #[error("the simulation diverged after {steps} steps ({why}); lower the axial stiffness or the fold stiffness, raise the damping, or refine skinny triangles (smallest bar {min_bar:.3e} of the model radius)")]
    Diverged {
        /// Steps taken when it was detected.
        steps: u64,
        /// What was seen.
        why: String,
        /// The shortest bar, for the hint.
        min_bar: f32,
    },
    /// A parameter is out of its domain.
    #[error("invalid parameter: {0}")]
    BadParams(#[from] ParamError),
    /// A node index is out of range.
    #[error("node {0} does not exist")]
    BadNode(usize),
    /// A state given to [`crate::Solver::write_state`] has other counts than the model.
    #[error("the state does not fit the model: {0}")]
    BadState(String),
    /// Crease targets given to [`crate::Solver::set_crease_targets`] do not fit the model.
    #[error("the crease targets do not fit the model: {0}")]
    BadTargets(String),
    /// The device a solver runs on failed (a GPU solver's readback or device loss).
    #[error("the device failed: {0}")]
    Device(String),
}
