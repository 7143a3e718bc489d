//! What a solver measures after a batch of steps: [`Probe`].

/// What a solver measured after a batch of steps: the convergence measures and the
/// divergence check's inputs, cheap to get (the GPU reduces them on the device).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Probe {
    /// Mean node strain, percent (Origami Simulator's global error).
    pub global_error_percent: f32,
    /// The largest node speed, model radii per unit time.
    pub max_speed: f32,
    /// Σ ½ |v|².
    pub kinetic_energy: f64,
}
