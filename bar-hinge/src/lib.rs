//! # bar-hinge: the bar-and-hinge origami model and its CPU reference solver
//!
//! The third stage and the heart of the project: the model of Ghassaei, Demaine and
//! Gershenfeld (2018) as pure, tested math ([`math`]) and an explicit solver
//! ([`CpuSolver`]) that the GPU solver, the viewer and the benchmarks are checked against.
//!
//! ## The model (METHOD.md §2–3)
//!
//! * The mesh is centred on its bounding-box centre and scaled to radius 1 ([`Model::center`],
//!   [`Model::scale`]); every stiffness is for that scale. Every node has mass 1.
//! * **Bars** on every mesh edge: `F = −k (l − l0)`, `k = EA / l0`, with viscous damping
//!   `c (v_neighbour − v)`, `c = 2 ζ sqrt(k)` per bar.
//! * **Creases** on edges with two triangles that are driven: mountain/valley with
//!   `k = l0 · k_fold`, facet creases (`F`, `J`, added) with `k = l0 · k_facet` and target 0.
//!   Border, cut and unassigned (`U`) edges, and `null` angles, swing freely.
//! * **Faces**: each interior angle pulled to its rest value with `k_face`.
//! * **Fold angle** θ: 0 flat, +π valley, −π mountain; unwrapped each step against the last
//!   (5 rad threshold, as Origami Simulator).
//! * **Step**: semi-implicit Euler, `v += F Δt`, `p += v Δt`, `Δt = 0.9 / (2π sqrt(EA / l0_min))`.
//!
//! Per-node incidence lists in CSR form ([`Csr`]) feed a gather-only step: every element's
//! force is computed once, then each node sums its own in a fixed order ([`Model::gather`]),
//! so results are bit-identical for any thread count.
//!
//! ## How the CPU step is fast
//!
//! * [`lanes`]: the face, crease and bar kernels on sixteen elements at once, the scalar
//!   functions of [`math::f32x`] rewritten on lane arrays with their branches as selects. The
//!   compiler turns them into vector instructions. The kernel set is chosen at run time
//!   ([`Kernels`]): on AMD CPUs (AVX-512 or AVX2) each lane's vector is fetched by one
//!   128-bit load and an in-register transpose (no gathers: a sixteen-lane gather takes
//!   about 17 cycles on Zen 5), on other CPUs with AVX-512 or AVX2 by gather instructions,
//!   on SSE2 or NEON by plain loads.
//! * The solver keeps its own node order where the input's is scattered (an SVG's vertices
//!   come in drawing order): breadth-first fronts through the mesh ([`order`]), so that
//!   consecutive nodes are neighbours on the sheet and a thread's share of them is one strip.
//!   On two threads that made the SVG tessellations Origami Simulator ships up to 1.9× faster
//!   (`huffmanTower.svg`), and a shuffled 263,169-node Miura-ori 3.6× faster on one thread, 4.4× on two.
//! * The solver keeps its own element order: sorted by smallest node, so a thread that
//!   integrates a range of nodes computes the elements those nodes mostly gather from, and
//!   stores every force and normal in 64-byte lines, in the kernels' [`lanes::Layout`]:
//!   blocks of sixteen x's, y's and z's (one vector store each, for gathers) or
//!   `(x, y, z)` packed lane after lane (for the gather-free kernels' 16-byte loads of a
//!   lane's whole vector). Positions are loaded by offsets the plan stores, 16 bytes each
//!   (the position arrays end with a padding element). Each node's gather list, padded to
//!   the longest of its chunk with −0.0 (the identity of addition), is summed sixteen nodes
//!   at a time, in the model's order.
//! * Threads split the nodes (and with them the elements) into whole chunks; the passes of a
//!   step are separated by spin barriers, all `n` steps of a [`CpuSolver::step`] call run in
//!   one parallel region, and each thread gets at least [`PARALLEL_THRESHOLD`] nodes (so small
//!   models stay on one thread).
//!
//! None of this changes the arithmetic: `tests/step.rs` checks the step bit for bit against
//! the plain scalar functions applied one element at a time in mesh order, on 1, 2 and 3
//! threads, on every kernel set the CPU can run (AVX-512, AVX2, portable), and on a mesh whose
//! vertices are listed scrambled (so renumbered inside).
//!
//! ## Driving a solver
//!
//! Every solver (this crate's [`CpuSolver`], `gpu_solver::GpuSolver`) implements one small
//! interface, [`Solver`]: step ([`Solver::advance`], [`Solver::step`]), read and write the
//! [`State`], change [`Params`], hold or drag nodes, and run to equilibrium
//! ([`Solver::until_converged`], written once for all of them: converged, stagnated, or out
//! of steps or seconds, see [`convergence`]). What a state measures (global error, RMS
//! fold-angle error, kinetic energy, strain) is in [`metrics`], the same for every solver.
//!
//! ## The implicit solver
//!
//! [`ImplicitSolver`] ([`implicit`]) finds the equilibrium of the same model by Newton's method
//! on its total energy, in `f64`: for stiff and rigid sheets, where the explicit Δt shrinks
//! with √EA. It implements [`Solver`] too (its `until_converged` is the whole solve).
//!
//! ## Contact
//!
//! [`contact`] (its own manual) gives the sheet a thickness: a barrier between non-neighbouring
//! node–triangle and edge–edge pairs, its Hessian exact on second-order jets, continuous
//! collision detection, a grid broad phase and a count of crossing triangles. The implicit
//! solver takes it through [`ImplicitOptions::contact`] (the barrier in its energy, every
//! Newton step limited by CCD), the CPU solver through [`CpuSolver::with_contact`] (the
//! barrier's force and a per-step displacement limit; while no pair is within the thickness,
//! runs of plain steps, the same bits as without contact; the same result on any number of
//! threads). An explicit run with contact can hover instead of settling (layers pressed
//! together jitter under the displacement limit); [`settle`] takes such a state to the
//! static equilibrium it hovers near, by the implicit solver's Newton iterations from it.
//!
//! ## Files
//!
//! One concept each: `model` ([`Model`]), `params` ([`Params`] and their ranges),
//! `coefficients`, `state`, `error`, `divergence`, `probe`, `solver` (the interface),
//! [`convergence`], [`metrics`], [`reference`](mod@reference) (the scalar per-element functions), [`math`],
//! [`lanes`], [`order`], `plan` (the step's layout), `parallel` (shared views and the barrier),
//! `step` (the passes), `kernels`, `cpu` ([`CpuSolver`]), [`implicit`] (its own manual),
//! [`sequence`] (fold stages: each crease's target along a sequence), [`contact`].
//!
//! ## Example
//!
//! ```
//! use fold_io::{read_svg, SvgReadOptions};
//! use crease_mesh::{build_mesh, MeshOptions};
//! use bar_hinge::{CpuSolver, Model, ModelOptions, Params, Solver};
//!
//! let svg = r##"<svg xmlns="http://www.w3.org/2000/svg">
//!   <rect x="0" y="0" width="100" height="100" stroke="#000"/>
//!   <line x1="50" y1="0" x2="50" y2="100" stroke="#00f" stroke-opacity="0.5"/>
//! </svg>"##;
//! let cp = read_svg(svg, "half.svg", &SvgReadOptions::DEFAULT).unwrap();
//! let mesh = build_mesh(&cp, &MeshOptions::for_svg(), "half.svg").unwrap();
//! let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
//! let mut solver = CpuSolver::new(model, Params::DEFAULT).unwrap();
//! solver.step(3000).unwrap();
//! // The valley, drawn at 50 % opacity, folds to 90°.
//! let crease = solver.model().edge_crease.iter().flatten().next().copied().unwrap();
//! let theta = solver.state().theta[crease as usize].to_degrees();
//! assert!((theta - 90.0).abs() < 1.0, "{theta}");
//! ```

#![deny(unsafe_op_in_unsafe_fn, clippy::undocumented_unsafe_blocks)]

mod coefficients;
pub mod contact;
pub mod convergence;
mod cpu;
mod divergence;
mod error;
pub mod implicit;
mod kernels;
pub mod lanes;
pub mod math;
pub mod metrics;
mod model;
pub mod order;
mod parallel;
mod params;
mod plan;
mod probe;
pub mod reference;
pub mod sequence;
mod solver;
mod state;
mod step;
#[cfg(test)]
mod test_rng;

pub use coefficients::Coefficients;
pub use convergence::{Convergence, ConvergenceReport, StopReason};
pub use cpu::{CpuSolver, PARALLEL_THRESHOLD};
pub use divergence::{divergence, MAX_GLOBAL_ERROR_PERCENT, MAX_RADIUS};
pub use error::SolverError;
pub use implicit::matrix_free::{CgSettings, ElementSystem};
pub use implicit::settle::{settle, Settled, SETTLE_ITERATIONS};
pub use implicit::system::CgReport;
pub use implicit::{
    CgBackend, HessianMode, ImplicitOptions, ImplicitReport, ImplicitSolver, LinearSolver, Loads,
    Observer,
};
pub use kernels::Kernels;
pub use metrics::{energy, node_strain, Energy};
pub use model::{CreaseKind, Csr, Model, ModelError, ModelOptions};
pub use params::{ParamError, ParamRange, Params, Rule};
pub use probe::Probe;
pub use reference::{
    bar_force, crease_forces, face_forces, face_normal, node_force, CREASE_GUARD, FACE_GUARD,
};
pub use sequence::Schedule;
pub use solver::Solver;
pub use state::{check_state, State};
