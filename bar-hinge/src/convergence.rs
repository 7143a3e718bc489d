//! When a run to equilibrium stops ([`Convergence`]), why it stopped ([`StopReason`]), and
//! its bookkeeping ([`Monitor`]), which [`crate::Solver::until_converged`] drives for every
//! solver.
//!
//! ## The rule
//!
//! Every `check_every` steps the solver's [`Probe`] is read:
//!
//! * **Converged** when the largest node speed is under `max_speed` and the global error
//!   moved by less than `max_error_change` since the last check, for `consecutive` checks in
//!   a row.
//! * **Stagnated** when, over the last `stagnation_window` steps, none of the three measures
//!   (global error, RMS fold-angle error, largest speed) got better than its best before the
//!   window by more than `min_improvement` of it (relative) and more than a small absolute
//!   floor: the run no longer approaches equilibrium, it hovers (a soft mode oscillating, a
//!   creep too slow to finish). A measure that keeps falling, however slowly past that
//!   threshold, keeps the run going. Samples are taken ten times per window, so the fold
//!   angles (read back from a GPU) are read only every `stagnation_window / 10` steps.
//! * **Out of steps** after `max_steps`, **out of time** after `max_seconds` (measured
//!   from the call, checked after every batch).
//!
//! None of these is an error: the report says which one happened. Divergence is an error
//! ([`crate::SolverError::Diverged`]).

use crate::probe::Probe;

/// When [`crate::Solver::until_converged`] stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Convergence {
    /// Steps between checks. Default 100.
    pub check_every: u64,
    /// Give up after this many steps (not an error). Default 200,000.
    pub max_steps: u64,
    /// Converged when the largest node speed is below this (model radii per unit time)…
    /// Default 1e-4.
    pub max_speed: f32,
    /// …and the global error changed by less than this (percentage points) since the last
    /// check… Default 1e-4.
    pub max_error_change: f32,
    /// …for this many consecutive checks. Default 3.
    pub consecutive: u32,
    /// Stagnated when no measure improved over this many steps; 0 turns the test off.
    /// Default 20,000 (twice the steps the shipped patterns take to converge at the
    /// defaults, so that a run still settling is not cut off).
    pub stagnation_window: u64,
    /// The relative improvement over a window that counts as progress. Default 1e-3.
    pub min_improvement: f64,
    /// Give up after this many seconds (not an error). Default `None`: no limit.
    pub max_seconds: Option<f64>,
}

/// Absolute floors under which a change is not progress: global error (percentage points),
/// fold-angle error (degrees), speed (model radii per unit time).
const FLOORS: [f64; 3] = [1e-6, 1e-5, 1e-6];

impl Convergence {
    /// The defaults.
    pub const DEFAULT: Convergence = Convergence {
        check_every: 100,
        max_steps: 200_000,
        max_speed: 1e-4,
        max_error_change: 1e-4,
        consecutive: 3,
        stagnation_window: 20_000,
        min_improvement: 1e-3,
        max_seconds: None,
    };

    /// Sets the step budget.
    pub fn with_max_steps(mut self, n: u64) -> Self {
        self.max_steps = n;
        self
    }

    /// Sets the time budget.
    pub fn with_max_seconds(mut self, s: Option<f64>) -> Self {
        self.max_seconds = s;
        self
    }

    /// Sets the stagnation window (0: never stop for stagnation).
    pub fn with_stagnation_window(mut self, steps: u64) -> Self {
        self.stagnation_window = steps;
        self
    }
}

impl Default for Convergence {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The convergence criterion held.
    Converged,
    /// No measure improved over the stagnation window.
    Stagnated,
    /// The step budget ran out.
    MaxSteps,
    /// The time budget ran out.
    MaxSeconds,
    /// A fixed number of steps was asked for and taken.
    Steps,
}

impl StopReason {
    /// The name scripts see (`--json`'s `stop_reason`): `converged`, `stagnated`,
    /// `max_steps`, `max_seconds` or `steps`.
    pub fn as_str(self) -> &'static str {
        match self {
            StopReason::Converged => "converged",
            StopReason::Stagnated => "stagnated",
            StopReason::MaxSteps => "max_steps",
            StopReason::MaxSeconds => "max_seconds",
            StopReason::Steps => "steps",
        }
    }
}

/// What [`crate::Solver::until_converged`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConvergenceReport {
    /// Steps taken by this call.
    pub steps: u64,
    /// Whether the criterion was met.
    pub converged: bool,
    /// Why it stopped.
    pub stop_reason: StopReason,
}

/// The samples of the stagnation test: the best of each measure before the window and the
/// samples in it.
struct Stagnation {
    every: u64,
    next: u64,
    window: std::collections::VecDeque<[f64; 3]>,
    best_before: Option<[f64; 3]>,
    min_improvement: f64,
}

impl Stagnation {
    fn new(crit: &Convergence) -> Option<Stagnation> {
        (crit.stagnation_window > 0).then(|| {
            let every = (crit.stagnation_window / 10).max(1);
            Stagnation {
                every,
                next: every,
                window: Default::default(),
                best_before: None,
                min_improvement: crit.min_improvement,
            }
        })
    }

    /// Adds a sample; true when the window is full and nothing in it beat the best before.
    fn stagnated(&mut self, sample: [f64; 3]) -> bool {
        self.window.push_back(sample);
        if self.window.len() <= 10 {
            return false;
        }
        let leaving = self.window.pop_front().unwrap_or(sample);
        let before = match self.best_before {
            Some(b) => std::array::from_fn(|k| b[k].min(leaving[k])),
            None => leaving,
        };
        self.best_before = Some(before);
        let improved = (0..3).any(|k| {
            let best_now = self.window.iter().map(|s| s[k]).fold(f64::MAX, f64::min);
            before[k] - best_now > (self.min_improvement * before[k].abs()).max(FLOORS[k])
        });
        !improved
    }
}

/// The rule of this module applied to a run as it goes: fed each check's probe, it says
/// when to stop. [`crate::Solver::until_converged`] drives it.
pub struct Monitor {
    crit: Convergence,
    t0: std::time::Instant,
    calm: u32,
    last_error: f32,
    stagnation: Option<Stagnation>,
}

impl Monitor {
    /// A run that starts with global error `error`, now.
    pub fn new(crit: &Convergence, error: f32) -> Monitor {
        Monitor {
            crit: *crit,
            t0: std::time::Instant::now(),
            calm: 0,
            last_error: error,
            stagnation: Stagnation::new(crit),
        }
    }

    /// Before a batch, after `done` steps: the budget that stops the run, if one has run out,
    /// else how many steps to take before the next check.
    pub fn next_batch(&self, done: u64) -> Result<u64, StopReason> {
        if done >= self.crit.max_steps {
            return Err(StopReason::MaxSteps);
        }
        if self
            .crit
            .max_seconds
            .is_some_and(|s| self.t0.elapsed().as_secs_f64() >= s)
        {
            return Err(StopReason::MaxSeconds);
        }
        Ok(self.crit.check_every.min(self.crit.max_steps - done).max(1))
    }

    /// After a batch that brought the run to `done` steps and measured `probe`: whether it
    /// converged or stagnated. `fold_error` gives the RMS fold-angle error (degrees) when the
    /// stagnation test samples it.
    pub fn observe<E>(
        &mut self,
        done: u64,
        probe: &Probe,
        fold_error: impl FnOnce() -> Result<f64, E>,
    ) -> Result<Option<StopReason>, E> {
        let (err, speed) = (probe.global_error_percent, probe.max_speed);
        if speed < self.crit.max_speed && (err - self.last_error).abs() < self.crit.max_error_change
        {
            self.calm += 1;
            if self.calm >= self.crit.consecutive {
                return Ok(Some(StopReason::Converged));
            }
        } else {
            self.calm = 0;
        }
        self.last_error = err;
        if let Some(s) = self.stagnation.as_mut() {
            if done >= s.next {
                s.next = done + s.every;
                if s.stagnated([err as f64, fold_error()?, speed as f64]) {
                    return Ok(Some(StopReason::Stagnated));
                }
            }
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn crit() -> Convergence {
        Convergence::DEFAULT.with_stagnation_window(1000)
    }

    #[test]
    fn a_hovering_measure_stagnates_after_one_window() {
        let mut s = Stagnation::new(&crit()).unwrap();
        // Ten samples fill the window; the eleventh compares it with the one before.
        for k in 0..10 {
            assert!(!s.stagnated([1.0 + 0.01 * (k % 2) as f64, 2.0, 0.5]), "{k}");
        }
        assert!(s.stagnated([1.0, 2.0, 0.5]));
    }

    #[test]
    fn slow_real_progress_in_any_measure_keeps_going() {
        let mut s = Stagnation::new(&crit()).unwrap();
        // The fold-angle error falls 0.5 % a sample (5 % a window, over the 0.1 % threshold)
        // while the others hover: not stagnated.
        let mut fold = 10.0;
        for _ in 0..100 {
            assert!(!s.stagnated([1.0, fold, 0.5]));
            fold *= 0.995;
        }
        // A fall of 0.001 % a sample (0.01 % a window) is not progress.
        let mut s = Stagnation::new(&crit()).unwrap();
        let mut stopped = false;
        for _ in 0..11 {
            stopped = s.stagnated([1.0, fold, 0.5]);
            fold *= 0.99999;
        }
        assert!(stopped);
    }

    #[test]
    fn changes_below_the_floors_are_not_progress() {
        let mut s = Stagnation::new(&crit()).unwrap();
        let mut stopped = false;
        for k in 0..11 {
            // Relative falls of 10 % a sample, but all under the absolute floors.
            let x = 1e-8 * 0.9f64.powi(k);
            stopped = s.stagnated([x, x, x]);
        }
        assert!(stopped);
    }
}
