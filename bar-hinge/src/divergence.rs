//! The divergence rule every solver applies after each batch of steps.

use crate::error::SolverError;

/// Divergence: a node farther than this from the centre (model radii; the model starts
/// within 1).
pub const MAX_RADIUS: f32 = 100.0;
/// Divergence: a global error (mean bar strain) above this, in percent. Origami Simulator's
/// own runs stay below a few percent; 50 % means the mesh has blown apart.
pub const MAX_GLOBAL_ERROR_PERCENT: f32 = 50.0;

/// The divergence rule both solvers apply after each batch of steps: `Err(Diverged)` when a
/// position or velocity is not finite, a node is beyond [`MAX_RADIUS`], or the global error
/// (mean bar strain, percent) passes [`MAX_GLOBAL_ERROR_PERCENT`].
pub fn divergence(
    steps: u64,
    finite: bool,
    max_radius: f32,
    global_error_percent: f32,
    min_bar: f32,
) -> Result<(), SolverError> {
    let why = if !finite {
        "a position or velocity became NaN or infinite".to_string()
    } else if max_radius > MAX_RADIUS {
        format!("a node is {max_radius:.1e} model radii from the centre")
    } else if global_error_percent > MAX_GLOBAL_ERROR_PERCENT {
        format!("the bars are stretched by {global_error_percent:.0} % on average")
    } else {
        return Ok(());
    };
    Err(SolverError::Diverged {
        steps,
        why,
        min_bar,
    })
}
