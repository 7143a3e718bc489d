//! # gpu-solver: the explicit bar-and-hinge solver in wgpu compute shaders
//!
//! The fourth stage: bar-hinge's [`Model`](bar_hinge::Model) packed into storage buffers (see [`layout`]) and
//! stepped by the WGSL kernels in `solver.wgsl`, two dispatches a step (every element's forces,
//! then every node's gather and integration), with no float atomics and no caps on how many
//! bars, creases or faces meet at a node. Many steps are recorded into one command encoder and
//! submitted together ([`GpuSolver::set_batch`]); parameters live in a uniform buffer, so
//! changing them rebuilds nothing. State comes back only when asked for.
//! [`GpuSolver::kernel_times`] times each kernel on the GPU with timestamp queries (where the
//! device has them), for finding which one falls short of the memory bandwidth.
//!
//! The kernels are twins of bar-hinge's CPU functions ([`bar_hinge::face_forces`],
//! [`bar_hinge::crease_forces`], [`bar_hinge::bar_force`], [`bar_hinge::node_force`]); the tests
//! compare each kernel with its twin and whole runs with the CPU solver.
//!
//! ## Order
//!
//! The buffers hold the model in the solver's own order ([`layout::Packed`]): nodes
//! renumbered as the CPU solver does where the input listed them scattered
//! ([`bar_hinge::order`]), elements sorted by their smallest node, so that neighbouring
//! threads read neighbouring memory. Every index the solver takes or returns is the model's;
//! [`GpuSolver::position_buffer`] is in model order too (a small `publish` kernel copies the
//! positions there after each batch, only where the order changed). On lavapipe a shuffled
//! 263,169-node Miura-ori went from 1,380 to 732 ns per node-step (grid order: 710).
//!
//! ## Limits
//!
//! The element forces live in two arrays (faces and bars in one, 48 bytes per face and 16
//! per bar; creases in the other, 32 per crease), so that a sheet of about 900,000 nodes fits
//! storage bindings of 128 MiB (lavapipe's and WebGPU's default limit), and the `elements`
//! and `nodes` kernels bind 8 storage buffers, WebGPU's default (contact's kernels bind 10:
//! [`GpuContext`] opens its device with the adapter's own limits, and Vulkan, Metal and D3D12
//! adapters allow more). [`GpuSolver::new`] refuses a device that allows fewer, or a model
//! that does not fit, with [`GpuError::TooLarge`] naming the buffer.
//!
//! ## Self-contact
//!
//! [`GpuSolver::set_contact`] (`contact`) turns on bar-hinge's self-contact
//! ([`bar_hinge::contact`]) in the explicit step, with the CPU solver's scheme
//! ([`bar_hinge::contact::explicit`]): the barrier's force at the step's start added to the
//! step, each node's displacement limited to 0.45 of the smallest gap of its pairs. Per step
//! four dispatches instead of two: `elements`, `contact_pairs` (a thread per listed pair,
//! writing its four nodes' forces and its gap to its own slots), `nodes_contact` (a thread
//! per node, gathering its pairs' slots in the pairs' order, and each workgroup's sum of the
//! momentum its limits took) and `contact_give_back` (each workgroup adds the sums up in
//! one fixed order, and a thread per node gives that momentum back as one uniform
//! velocity, when no node is fixed): no float atomics. The pair list is found again between
//! batches when due (a node has drifted 3/8 of the search margin), in compute shaders
//! ([`broad`], `broad.wgsl`: a sort-based uniform grid, integer atomics and scans, every
//! list sorted so that it is bar-hinge's `Contact::pairs` list in its order; a look returns
//! two floats, a search three integers) or by bar-hinge's broad phase on the CPU at
//! positions read back ([`PairSearch`]; the default searches on the GPU unless the adapter
//! is a software one, where the CPU is faster); a node never goes farther than half the
//! search margin from where the list was made, so the list holds every pair within `h`
//! however long a batch is. A list the device's bindings cannot hold is refused with
//! [`GpuError::TooLarge`]. Contact off records the contact-free kernels unchanged (bit for
//! bit). The kernels' CPU twin is `ExplicitContact::correct`; the tests compare one step of
//! each from the same folded state, and the GPU's pair lists with the CPU's. The momentum given back is the CPU's `give_back_momentum`: without it a limited node
//! loses momentum its partner keeps and the folded sheet drifts as a rigid body, which the
//! neighbour damping never stops (`waterbombBase.svg` at 100 %: 0.71 radii per 1,000 steps;
//! now under 1e-6).
//!
//! ## The implicit solver's conjugate gradients
//!
//! [`GpuCg`] (`cg`, kernels in `cg.wgsl`) runs the Newton steps' linear solves of bar-hinge's
//! [`ImplicitSolver`](bar_hinge::ImplicitSolver) in `f64`: matrix-free (the element blocks
//! of [`bar_hinge::ElementSystem`], each node gathering its own rows), block-Jacobi
//! preconditioned, many iterations per submission, only scalars read back until the end.
//! It is the twin of [`bar_hinge::ElementSystem::solve_cg`], and
//! [`GpuCg::into_backend`] plugs it into
//! [`ImplicitSolver::with_cg_backend`](bar_hinge::ImplicitSolver::with_cg_backend). It needs
//! [`wgpu::Features::SHADER_F64`] ([`GpuContext`] asks for it where the adapter has it).
//!
//! ## Adapters
//!
//! [`GpuContext::new`] honours `WGPU_BACKEND` (e.g. `vulkan`, `gl`) and `WGPU_ADAPTER_NAME`
//! (a case-insensitive part of the adapter's name) and reports the adapter it took. With no
//! adapter it says to install a Vulkan driver (Mesa's `mesa-vulkan-drivers` gives a software
//! one, lavapipe) or to use the CPU solver.
//!
//! ## Example
//!
//! ```
//! use bar_hinge::{Model, ModelOptions, Params, Solver};
//! use crease_mesh::{build_mesh, MeshOptions};
//! use fold_io::{read_svg, SvgReadOptions};
//!
//! let svg = r##"<svg xmlns="http://www.w3.org/2000/svg">
//!   <rect x="0" y="0" width="100" height="100" stroke="#000"/>
//!   <line x1="50" y1="0" x2="50" y2="100" stroke="#00f" stroke-opacity="0.5"/>
//! </svg>"##;
//! let cp = read_svg(svg, "half.svg", &SvgReadOptions::DEFAULT).unwrap();
//! let mesh = build_mesh(&cp, &MeshOptions::for_svg(), "half.svg").unwrap();
//! let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
//! let ctx = match gpu_solver::GpuContext::new() {
//!     Ok(ctx) => ctx,
//!     Err(e) => {
//!         eprintln!("skipping the GPU example: {e}");
//!         return;
//!     }
//! };
//! let mut solver =
//!     gpu_solver::GpuSolver::new(&ctx.device, &ctx.queue, model, Params::DEFAULT).unwrap();
//! solver.step(3000).unwrap();
//! let state = solver.read_state().unwrap();
//! // The valley, drawn at 50 % opacity, folds to 90°, on the GPU as on the CPU.
//! let theta = state.theta[0].to_degrees();
//! assert!((theta - 90.0).abs() < 1.0, "{theta} on {}", ctx.info.name);
//! ```
//!
//! ## Modules
//!
//! [`GpuContext`] (`context`) chooses the adapter; [`GpuCg`] (`cg`) solves the implicit
//! solver's linear systems; `contact` adds self-contact to the explicit step;
//! [`GpuSolver`] (`solver`) packs and uploads
//! the model ([`layout`]), records the steps and implements [`bar_hinge::Solver`]; `readback`
//! reads buffers and reductions back ([`Stats`], `stats`); `diagnostics` runs kernels alone and times
//! them ([`KernelTimes`]); [`GpuError`] (`error`) says what failed.

#![deny(unsafe_code)]

pub mod broad;
mod buffers;
pub mod cg;
pub mod contact;
mod context;
mod diagnostics;
mod error;
pub mod layout;
mod readback;
mod solver;
mod stats;

pub use cg::GpuCg;
pub use contact::PairSearch;
pub use context::GpuContext;
pub use diagnostics::{ElementForces, KernelTimes};
pub use error::GpuError;
pub use readback::PendingRead;
pub use solver::GpuSolver;
pub use stats::Stats;
