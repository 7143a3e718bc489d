//! The one interface that drives every solver: [`Solver`]. The CPU solver ([`crate::CpuSolver`])
//! and the GPU solver (`gpu_solver::GpuSolver`) implement it; the CLI, the window, the tests
//! and the benchmarks drive either through it, and [`Solver::until_converged`] is written
//! once, here, for all of them. Data still crosses crates as plain structs ([`Model`] in,
//! [`State`] out); the trait only drives.

use crate::convergence::{Convergence, ConvergenceReport, Monitor, StopReason};
use crate::error::SolverError;
use crate::model::Model;
use crate::params::Params;
use crate::probe::Probe;
use crate::state::State;
use glam::Vec3;

/// A bar-and-hinge solver: steps a [`Model`] and hands its [`State`] out and in.
///
/// Every index it takes or returns is the model's (node `i` is `model().rest[i]`), whatever
/// order the solver keeps inside.
pub trait Solver {
    /// The model being stepped.
    fn model(&self) -> &Model;

    /// The parameters in force.
    fn params(&self) -> &Params;

    /// Changes the parameters between steps (targets, stiffnesses, damping and Δt follow);
    /// refused with [`SolverError::BadParams`] when [`Params::validate`] fails.
    fn set_params(&mut self, params: Params) -> Result<(), SolverError>;

    /// Changes only the fold percent.
    fn set_fold_percent(&mut self, percent: f32) -> Result<(), SolverError> {
        let p = self.params().with_fold_percent(percent);
        self.set_params(p)
    }

    /// Replaces every crease's full target (its angle at 100 %, radians, in model crease
    /// order; the fold percent still scales it) between steps, the state kept: how fold
    /// sequences drive one group of creases after another. Refused with
    /// [`SolverError::BadTargets`] unless there is one finite angle per crease.
    fn set_crease_targets(&mut self, targets: &[f32]) -> Result<(), SolverError>;

    /// The time step of one explicit step (model time units).
    fn dt(&self) -> f32;

    /// Steps taken since the start (or since the step count of the last written state).
    fn steps(&self) -> u64;

    /// Takes `n` steps, then applies the divergence rule ([`crate::divergence`]); returns what
    /// it measured for the check.
    fn advance(&mut self, n: u64) -> Result<Probe, SolverError>;

    /// Takes `n` steps and checks for divergence.
    fn step(&mut self, n: u64) -> Result<(), SolverError> {
        self.advance(n).map(|_| ())
    }

    /// The convergence measures of the current state, without stepping.
    fn probe(&self) -> Result<Probe, SolverError>;

    /// A copy of the current state (read back from the device where there is one).
    fn read_state(&self) -> Result<State, SolverError>;

    /// Replaces the state (model order, as [`Self::read_state`] gives it); refused with
    /// [`SolverError::BadState`] unless it has one position and velocity per node and one θ
    /// per crease.
    fn write_state(&mut self, state: &State) -> Result<(), SolverError>;

    /// Per-node strain (mean |ε| of the node's bars) of the current state.
    fn node_strain(&self) -> Result<Vec<f32>, SolverError>;

    /// RMS difference, degrees, between each driven crease's θ and its target × percent.
    fn fold_angle_rms_error_deg(&self) -> Result<f64, SolverError>;

    /// Holds a node fixed (velocity zero) or releases it; nodes fixed by the model stay so.
    fn set_fixed(&mut self, node: usize, fixed: bool) -> Result<(), SolverError>;

    /// Moves a node (dragging) and holds it there, fixed, until [`Self::set_fixed`] releases
    /// it.
    fn drag_node(&mut self, node: usize, to: Vec3) -> Result<(), SolverError>;

    /// Steps until `crit` says stop: converged, stagnated, or out of steps or seconds (see
    /// [`Convergence`]). Running out is not an error; divergence is.
    fn until_converged(&mut self, crit: &Convergence) -> Result<ConvergenceReport, SolverError> {
        self.until_converged_with(crit, &mut |_| {})
    }

    /// As [`Self::until_converged`], calling `progress(steps taken by this call)` after
    /// every check.
    fn until_converged_with(
        &mut self,
        crit: &Convergence,
        progress: &mut dyn FnMut(u64),
    ) -> Result<ConvergenceReport, SolverError> {
        let start = self.steps();
        let mut monitor = Monitor::new(crit, self.probe()?.global_error_percent);
        let stop_reason = loop {
            let n = match monitor.next_batch(self.steps() - start) {
                Ok(n) => n,
                Err(reason) => break reason,
            };
            let probe = self.advance(n)?;
            let done = self.steps() - start;
            progress(done);
            if let Some(reason) =
                monitor.observe(done, &probe, || self.fold_angle_rms_error_deg())?
            {
                break reason;
            }
        };
        Ok(ConvergenceReport {
            steps: self.steps() - start,
            converged: stop_reason == StopReason::Converged,
            stop_reason,
        })
    }
}
