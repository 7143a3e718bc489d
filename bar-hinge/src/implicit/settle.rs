//! Settling a state of the explicit dynamics: the static equilibrium nearest it, by Newton's
//! method from it ([`settle`]).
//!
//! An explicit run with contact can hover instead of settling: layers pressed together sit
//! where the barrier is far stiffer than the explicit step can integrate, and the
//! displacement limit that keeps them apart leaves them a small jitter (BENCHMARKS.md,
//! "Contact"); the run then stops as stagnated, near a static equilibrium but not at it.
//! Newton's method on the same energy (bars, creases, face angles and the barrier), started
//! from the hovering state at the fold percent it was folding to, with every step limited by
//! continuous collision detection, finds that equilibrium in a few iterations: the fold the
//! dynamics reached, at rest, with no layer passing through another.

use super::{ImplicitOptions, ImplicitSolver, CONTACT_LAST_INCREMENT};
use crate::contact::ContactOptions;
use crate::error::SolverError;
use crate::model::Model;
use crate::params::Params;
use crate::solver::Solver;
use crate::state::State;

/// The Newton iterations [`settle`] allows by default: those of the implicit solver's last
/// increment with contact ([`CONTACT_LAST_INCREMENT`] times
/// [`ImplicitOptions::max_increment_iterations`], 120 at the defaults). Measured on the 13
/// shared patterns whose explicit runs with contact stagnate: 5 to 18.
pub const SETTLE_ITERATIONS: u32 =
    CONTACT_LAST_INCREMENT * ImplicitOptions::DEFAULT.max_increment_iterations;

/// What [`settle`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct Settled {
    /// The state it ended at (model order and units, at rest). Where it did not converge,
    /// the state its last iteration reached: the caller decides whether to keep it.
    pub state: State,
    /// Whether Newton converged (the implicit solver's own test).
    pub converged: bool,
    /// Newton iterations taken.
    pub iterations: u64,
    /// The relative residual ‖g‖ / ‖element forces‖ at the end.
    pub residual: f64,
}

/// The static equilibrium nearest `state` (model order, as [`Solver::read_state`] gives it)
/// of `model` under `params` (at its fold percent), with `contact` as the explicit run had
/// it: at most `max_iterations` Newton iterations of the implicit solver with the default
/// [`ImplicitOptions`], started from `state`'s positions and crease angles, with no
/// continuation (the fold percent is already reached). The state's step count is kept, and
/// its velocities are zero.
///
/// With contact, `state` must keep every pair outside the barrier's core (as every state of
/// the explicit solvers does) and no layer may pass through another: Newton's steps never
/// cross a surface, so they keep what the state has.
///
/// Errors: [`SolverError::BadParams`] for invalid parameters, [`SolverError::BadState`] for a
/// state of another model's size, [`SolverError::Diverged`] if Newton diverges.
///
/// ```
/// # use bar_hinge::{settle, CpuSolver, Model, Params, Solver, SETTLE_ITERATIONS};
/// # let text = r#"{"vertices_coords": [[0,0],[1,0],[1,1],[0,1]],
/// #     "edges_vertices": [[0,1],[1,2],[2,3],[3,0],[0,2]],
/// #     "edges_assignment": ["B","B","B","B","V"], "edges_foldAngle": [null,null,null,null,90]}"#;
/// # let cp = fold_io::read_fold(text, "t.fold", &Default::default()).unwrap();
/// # let mesh = crease_mesh::build_mesh(&cp, &crease_mesh::MeshOptions::for_fold(), "t").unwrap();
/// let model = Model::new(&mesh, &Default::default()).unwrap();
/// let mut cpu = CpuSolver::new(model.clone(), Params::DEFAULT).unwrap();
/// cpu.step(30).unwrap(); // still swinging towards 90°
/// assert!(cpu.fold_angle_rms_error_deg().unwrap() > 1.0);
/// let s = settle(&model, &Params::DEFAULT, None, &cpu.read_state().unwrap(), SETTLE_ITERATIONS)
///     .unwrap();
/// assert!(s.converged);
/// cpu.write_state(&s.state).unwrap();
/// assert!(cpu.fold_angle_rms_error_deg().unwrap() < 1e-3);
/// ```
pub fn settle(
    model: &Model,
    params: &Params,
    contact: Option<ContactOptions>,
    state: &State,
    max_iterations: u32,
) -> Result<Settled, SolverError> {
    let options = ImplicitOptions::DEFAULT
        .with_contact(contact)
        .with_max_iterations(max_iterations.max(1));
    let mut s = ImplicitSolver::new(model.clone(), *params, options)?;
    s.write_state(&State {
        steps: 0,
        ..state.clone()
    })?;
    let probe = s.advance(max_iterations.max(1) as u64)?;
    let mut out = s.read_state()?;
    let iterations = out.steps;
    out.steps = state.steps;
    Ok(Settled {
        state: out,
        converged: probe.max_speed == 0.0,
        iterations,
        residual: s.report().residual,
    })
}
