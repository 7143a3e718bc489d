//! Which solver runs (CPU or GPU, [`SolverChoice`]) and the one handle the CLI and the window
//! drive it through ([`Backend::solver_mut`], bar-hinge's [`Solver`] interface).

use crate::app::{solver_error, AppError, Exit};
use bar_hinge::{CpuSolver, ImplicitSolver, Model, Params, Solver};
use clap::ValueEnum;
use gpu_solver::{GpuContext, GpuError, GpuSolver};

/// Which solver to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SolverChoice {
    /// A hardware GPU when there is one, else the CPU (and say why). A software adapter
    /// (Mesa's lavapipe) is passed over: on the same two cores the CPU solver takes 17 to 30
    /// times as many steps per second (100 to 100,000 nodes, BENCHMARKS.md). Where
    /// `WGPU_ADAPTER_NAME` names an adapter, that one is taken, software or not. A model too
    /// large for the GPU's buffers folds on the CPU.
    Auto,
    /// The GPU, or an error when there is no adapter.
    Gpu,
    /// The CPU reference solver.
    Cpu,
}

/// A solver of either kind.
pub enum Backend {
    /// The CPU solver.
    Cpu(Box<CpuSolver>),
    /// The GPU solver and its adapter's name.
    Gpu(Box<GpuSolver>, String),
    /// The implicit solver (Newton on the CPU; its conjugate gradients on the GPU with
    /// `--solver gpu`).
    Implicit(Box<ImplicitSolver>),
}

/// Which method folds: explicit dynamics (the paper's) or Newton on the energy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Origami Simulator's explicit integration with neighbour damping.
    Explicit,
    /// Newton's method on the total energy ([`bar_hinge::implicit`]): stiff and rigid sheets
    /// in tens of iterations.
    Implicit,
}

/// A GPU failure as the CLI's error: no adapter as it is, the rest naming the input.
pub(crate) fn gpu_error(name: &str, e: GpuError) -> AppError {
    match e {
        GpuError::Solver(s) => solver_error(name, s),
        GpuError::NoAdapter(_) => AppError::new(Exit::Gpu, e.to_string()),
        other => AppError::new(Exit::Gpu, format!("{name}: {other}")),
    }
}

/// The CPU solver on `model`.
fn cpu(model: Model, params: Params, name: &str) -> Result<Backend, AppError> {
    let s = CpuSolver::new(model, params).map_err(|e| solver_error(name, e))?;
    Ok(Backend::Cpu(Box::new(s)))
}

/// Whether [`SolverChoice::Auto`] passes over this adapter: a software one, unless
/// `WGPU_ADAPTER_NAME` chose it.
fn auto_passes_over(info: &wgpu::AdapterInfo) -> bool {
    info.device_type == wgpu::DeviceType::Cpu && std::env::var_os("WGPU_ADAPTER_NAME").is_none()
}

impl Backend {
    /// Makes the solver `choice` asks for; with [`SolverChoice::Auto`], also why it took the
    /// CPU where it did (for a note on stderr).
    pub fn new(
        choice: SolverChoice,
        model: Model,
        params: Params,
        name: &str,
    ) -> Result<(Backend, Option<String>), AppError> {
        if choice == SolverChoice::Cpu {
            return Ok((cpu(model, params, name)?, None));
        }
        match GpuContext::new() {
            Ok(ctx) => Self::on_device(
                choice,
                &ctx.device,
                &ctx.queue,
                &ctx.info,
                model,
                params,
                name,
            ),
            Err(e) if choice == SolverChoice::Gpu => Err(gpu_error(name, e)),
            Err(e) => Ok((
                cpu(model, params, name)?,
                Some(format!("{e}; using the CPU solver")),
            )),
        }
    }

    /// As [`Backend::new`], on a device already open (the window's) from the adapter `info`.
    pub fn on_device(
        choice: SolverChoice,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        info: &wgpu::AdapterInfo,
        model: Model,
        params: Params,
        name: &str,
    ) -> Result<(Backend, Option<String>), AppError> {
        let why_cpu = match choice {
            SolverChoice::Cpu => return Ok((cpu(model, params, name)?, None)),
            SolverChoice::Auto if auto_passes_over(info) => Some(format!(
                "the only GPU adapter, {}, is a software one, slower than the CPU solver: using the CPU solver (--solver gpu takes it anyway)",
                info.name
            )),
            // Too large for this GPU's buffers: auto still folds, on the CPU.
            SolverChoice::Auto => GpuSolver::check_fits(&device.limits(), &model)
                .err()
                .map(|e| format!("{name}: {e}; using the CPU solver")),
            SolverChoice::Gpu => None,
        };
        if let Some(why) = why_cpu {
            return Ok((cpu(model, params, name)?, Some(why)));
        }
        let g = GpuSolver::new(device, queue, model, params).map_err(|e| gpu_error(name, e))?;
        Ok((Backend::Gpu(Box::new(g), info.name.clone()), None))
    }

    /// The CPU solver on a pool of `threads` threads (the same bits for any count); the
    /// other solvers as they are.
    pub fn with_threads(self, threads: usize) -> Backend {
        match self {
            Backend::Cpu(s) => Backend::Cpu(Box::new(s.with_threads(threads))),
            other => other,
        }
    }

    /// `"cpu"` or `"gpu:<adapter name>"`.
    pub fn name(&self) -> String {
        match self {
            Backend::Implicit(s) => match s.cg_backend() {
                Some(adapter) => format!("gpu:{adapter}"),
                None => "cpu".into(),
            },
            Backend::Cpu(_) => "cpu".into(),
            Backend::Gpu(_, a) => format!("gpu:{a}"),
        }
    }

    /// The solver, to drive.
    pub fn solver(&self) -> &dyn Solver {
        match self {
            Backend::Cpu(s) => s.as_ref(),
            Backend::Gpu(s, _) => s.as_ref(),
            Backend::Implicit(s) => s.as_ref(),
        }
    }

    /// The solver, to drive and change.
    pub fn solver_mut(&mut self) -> &mut dyn Solver {
        match self {
            Backend::Cpu(s) => s.as_mut(),
            Backend::Gpu(s, _) => s.as_mut(),
            Backend::Implicit(s) => s.as_mut(),
        }
    }

    /// The GPU solver, for its own methods (the web page submits steps without waiting).
    pub fn gpu_mut(&mut self) -> Option<&mut GpuSolver> {
        match self {
            Backend::Gpu(s, _) => Some(s),
            Backend::Cpu(_) | Backend::Implicit(_) => None,
        }
    }

    /// The GPU solver, where that is the one running (its position buffer draws the mesh).
    pub fn gpu(&self) -> Option<&GpuSolver> {
        match self {
            Backend::Gpu(s, _) => Some(s),
            Backend::Cpu(_) | Backend::Implicit(_) => None,
        }
    }

    /// Turns self-contact on or off in an explicit solver, CPU or GPU (the implicit
    /// solver takes contact in its options). `name` is the file's, for the error.
    pub fn set_contact(
        &mut self,
        contact: Option<bar_hinge::contact::ContactOptions>,
        name: &str,
    ) -> Result<(), AppError> {
        match self {
            Backend::Cpu(s) => s.set_contact(contact),
            Backend::Gpu(s, _) => s.set_contact(contact).map_err(|e| gpu_error(name, e))?,
            Backend::Implicit(_) => {}
        }
        Ok(())
    }
}
