//! The GPU-side reductions of the state, finished on the CPU: [`Stats`].

/// GPU-side reductions of the state (sums over workgroups finished on the CPU).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    /// Σ ½ |v|².
    pub kinetic_energy: f64,
    /// max |v|.
    pub max_speed: f32,
    /// Mean node strain, percent (Origami Simulator's global error).
    pub global_error_percent: f32,
    /// max |p|, model radii.
    pub max_radius: f32,
    /// Whether every value was finite.
    pub finite: bool,
}

impl Stats {
    /// The convergence measures among these.
    pub fn probe(&self) -> bar_hinge::Probe {
        bar_hinge::Probe {
            global_error_percent: self.global_error_percent,
            max_speed: self.max_speed,
            kinetic_energy: self.kinetic_energy,
        }
    }
}
