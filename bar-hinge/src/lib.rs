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
//! force is computed once, then each node sums its own in a fixed order, so results are
//! bit-identical for any thread count.
//!
//! ## Example
//!
//! ```
//! use fold_io::{read_svg, SvgReadOptions};
//! use crease_mesh::{build_mesh, MeshOptions};
//! use bar_hinge::{CpuSolver, Model, ModelOptions, Params};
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

pub mod lanes;
pub mod math;
mod model;
mod params;
mod plan;
mod solver;

pub use model::{CreaseKind, Csr, Model, ModelError, ModelOptions};
pub use params::Params;
pub use solver::{
    bar_force, crease_forces, divergence, energy, face_forces, face_normal, node_force,
    node_strain, Coefficients, Convergence, ConvergenceReport, CpuSolver, Energy, SolverError,
    State, CREASE_GUARD, FACE_GUARD, MAX_GLOBAL_ERROR_PERCENT, MAX_RADIUS, PARALLEL_THRESHOLD,
};
