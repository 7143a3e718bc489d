//! Why the GPU solver could not run: [`GpuError`].

use bar_hinge::SolverError;

/// Why the GPU solver could not run.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter matched.
    #[error("no GPU adapter found{0}: install a Vulkan driver (on Debian/Ubuntu, `apt-get install mesa-vulkan-drivers` gives a software one, lavapipe) or use the CPU solver (--solver cpu)")]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("the GPU adapter {adapter} refused a device: {why}")]
    Device {
        /// The adapter's name.
        adapter: String,
        /// What wgpu said.
        why: String,
    },
    /// The model needs more than the device allows.
    #[error("the model is too large for this GPU: {0}")]
    TooLarge(String),
    /// The device lacks a feature this needs.
    #[error("{0}")]
    Unsupported(String),
    /// Reading back a buffer failed.
    #[error("reading back from the GPU failed: {0}")]
    Readback(String),
    /// The simulation diverged, or a parameter or node was bad.
    #[error(transparent)]
    Solver(#[from] SolverError),
}

impl From<GpuError> for SolverError {
    /// A GPU failure as the solver interface's error: the solver's own errors pass through,
    /// everything else is [`SolverError::Device`].
    fn from(e: GpuError) -> SolverError {
        match e {
            GpuError::Solver(s) => s,
            other => SolverError::Device(other.to_string()),
        }
    }
}
