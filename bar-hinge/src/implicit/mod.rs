//! The implicit solver: the equilibrium of the same bar-and-hinge model, found by Newton's
//! method on its total energy instead of by explicit dynamics, in `f64`. It is the paper's
//! "immediate future work" (§5): stiff and rigid sheets, where the explicit Δt shrinks with
//! √EA, fold in tens of Newton iterations.
//!
//! ## The energy
//!
//! Bars `½ k (l − l0)²`, driven creases `½ k (θ − θ*)²` and face angles `½ k_face (α − α0)²`,
//! with exactly the stiffnesses, normalisation and fold-percent targets of the explicit
//! solver ([`elements`]): its negative gradient is the explicit solver's force. External
//! loads add `−λ Σ f·x`; prescribed displacements hold their nodes at `x0 + λ u`.
//!
//! ## One Newton iteration
//!
//! Element Hessians (bar 6×6, face 9×9, crease 12×12, in closed form: tested equal to the
//! analytic gradient differentiated exactly with dual numbers) are projected to positive
//! semidefinite (negative eigenvalues clamped) and assembled over the free degrees of
//! freedom: fixed vertices are eliminated, and `μ I` is added (`μ = regularization × ` the
//! mean diagonal entry) so that the six rigid-body modes and the zero-stiffness mechanisms
//! of free hinges (borders, cuts, `U`, `null` angles) never make the system singular. The
//! step `(H + μ I) d = −g` is solved by a Cholesky factorisation (dense up to 120 unknowns,
//! else faer's supernodal sparse one after a minimum-degree ordering; the
//! symbolic analysis and the factor's memory once per model), or by matrix-free conjugate gradients ([`LinearSolver::Cg`]:
//! the element Hessians kept as 3×3 node blocks and multiplied by gathering over the
//! model's per-node lists, block-Jacobi preconditioned, [`matrix_free`]), on the CPU or,
//! through [`ImplicitSolver::with_cg_backend`], on the GPU (`gpu_solver::GpuCg`, the same
//! iteration in WGSL, `f64`); and scaled by a backtracking (Armijo) line search. Since the
//! energy does not change under rigid motions, its gradient has no rigid component and the
//! regularised step moves the sheet no more than the physics does.
//!
//! ## Continuation and loads
//!
//! From the state's own fold percent the target is reached in increments chosen adaptively
//! (first the whole way, or [`ImplicitOptions::first_increment`] percentage points; ten
//! times larger after an increment converging in at most 20 iterations, up to
//! [`ImplicitOptions::max_increment`]; halved and retried after one that fails; waypoints
//! short of the goal converged to [`ImplicitOptions::waypoint_tolerance`] only; with
//! contact, after [`CONTACT_WAYPOINT_PATIENCE`] iterations, to [`CONTACT_WAYPOINT_LOOSE`]
//! times that),
//! so that the path stays on the branch the explicit dynamics follow. Then the loads, if
//! any, are ramped over [`ImplicitOptions::load_steps`] increments, and each increment's
//! load factor, energy, largest loaded displacement and support reaction are recorded
//! ([`CurvePoint`]).
//!
//! ## Dynamic paths
//!
//! With [`ImplicitOptions::time_step`] `h` there is no continuation: the targets go to the
//! goal at once and the sheet follows a dynamic path of backward-Euler steps, each the
//! minimum of the incremental potential `E(x) + ‖x − x̂‖² / (2 h²)` (unit masses,
//! `x̂ = x + h v`, Newton started from `x̂` as far as no layer crosses), `h` halved after a
//! step that fails and doubled back after an easy one, the velocity damped by
//! [`DYNAMIC_KEEP`] per step; once no node moves by [`DYNAMIC_SLOW`] model radii in a step,
//! Newton on the static energy gives the equilibrium it ends at. With contact the
//! quasi-static continuation can jam where layers press together (the increments then halve
//! without end); below [`CONTACT_MIN_INCREMENT`] points the fold goes on from the last
//! converged increment (at rest) as such a dynamic path, its steps starting
//! [`DYNAMIC_STALL_FIRST`] times shorter than the longest, [`DYNAMIC_STEPS_PER_DT`]
//! explicit steps, with a budget of [`ImplicitOptions::max_iterations`] of its own, and the
//! report's notes say so.
//!
//! ## Settling a state of the dynamics
//!
//! [`settle::settle`] runs Newton from a given state (an explicit run's, with its contact)
//! at the fold percent it is already at: the static equilibrium nearest it, in a few
//! iterations.
//!
//! ## Stopping
//!
//! An increment has converged when the gradient's norm over the free degrees of freedom is
//! below [`ImplicitOptions::tolerance`] times the norm of the element forces that make it up
//! (they cancel at equilibrium), or when a full Newton step moves no node by more than
//! [`ImplicitOptions::step_tolerance`] (model radii). The report gives the iterations, line
//! search cuts, energy and residual; not converging is a warning with the residual, not an
//! error.
//!
//! ## Units
//!
//! Positions are model units (the mesh centred and scaled to radius 1, as for the explicit
//! solver). A force `origami:vertices_force` is in the model's force units (those of the
//! stiffnesses: a crease of stiffness `k` turns by `F d / k` under a force `F` at lever arm
//! `d`, both in model units) and in the input's directions; a displacement
//! `origami:vertices_displacement` is in the input's length units and directions.

// Coordinates are indexed by axis (0..3) throughout: clearer than iterator chains here.
#![allow(clippy::needless_range_loop)]

pub mod elements;
pub mod matrix_free;
pub mod real;
pub mod settle;
pub mod system;

use crate::contact::{Contact, ContactOptions, Pair};
use crate::convergence::{Convergence, ConvergenceReport, StopReason};
use crate::error::SolverError;
use crate::metrics;
use crate::model::{CreaseKind, Model};
use crate::params::Params;
use crate::probe::Probe;
use crate::solver::Solver;
use crate::state::{check_state, State};
use elements::*;
use glam::Vec3;
use matrix_free::{CgSettings, ElementSystem};
use real::V3;
use system::{CgReport, System};

/// A conjugate-gradient solver run outside this crate (the GPU's: `gpu_solver::GpuCg`),
/// given the element-by-element system, the right-hand side (`3 × nodes`, zero at fixed
/// nodes, overwritten by the solution) and the settings; it must do what
/// [`ElementSystem::solve_cg`] does. An `Err` is a message: the solve is reported as failed.
pub type CgBackend =
    Box<dyn FnMut(&ElementSystem, &mut [f64], &CgSettings) -> Result<CgReport, String> + Send>;

/// Shown the positions (model units) of every state the solver moves to: after each
/// accepted line-search step and each accepted prediction.
pub type Observer = Box<dyn FnMut(&[[f64; 3]]) + Send>;

/// How the implicit solver runs. Every default is documented on its field.
#[derive(Clone, Debug, PartialEq)]
pub struct ImplicitOptions {
    /// Newton iterations over all increments together. Default 1,000.
    pub max_iterations: u32,
    /// Newton iterations of one increment before it counts as failed (and is retried at half
    /// the size). Default 40.
    pub max_increment_iterations: u32,
    /// Converged when ‖g‖ ≤ tolerance · ‖element forces‖. Default 1e-8.
    pub tolerance: f64,
    /// …or when a full step moves no node farther than this (model radii). Default 1e-11.
    pub step_tolerance: f64,
    /// The size of the first fold-percent increment, percentage points. Default 100: the
    /// whole way in one increment where Newton converges (halved where it does not, or
    /// where a crease jumps to another branch: [`Self::max_theta_jump`]). At most
    /// [`CONTACT_MAX_INCREMENT`] with contact, and at most [`STIFF_FIRST_INCREMENT`] on a
    /// stiff sheet ([`STIFF_RATIO`]). Measured over the 32 shared Origami Simulator
    /// patterns from flat (BENCHMARKS.md): at 50 % every one ends on the same equilibrium
    /// as with a first increment of 10 except `langHoneycomb.svg`, which then reaches the
    /// explicit dynamics' equilibrium instead of another, in 100 iterations against 147; at
    /// 100 % the same equilibria but for `Crossing_curves.svg` (on another branch than
    /// the dynamics' either way).
    pub first_increment: f64,
    /// The largest fold-percent increment, percentage points. Default 100: once the branch
    /// is chosen, the rest of the way is taken in one increment where Newton converges
    /// (halved where it does not, or where a crease jumps: [`Self::max_theta_jump`]).
    pub max_increment: f64,
    /// An increment that converges within half of [`Self::max_increment_iterations`] makes
    /// the next this many times larger (up to [`Self::max_increment`]). Default 10.
    pub increment_growth: f64,
    /// The relative residual at which an increment short of the goal (a waypoint on the
    /// path) counts as converged; the last increment goes to [`Self::tolerance`]. Default
    /// 1e-3: a waypoint only has to keep the path on its branch.
    pub waypoint_tolerance: f64,
    /// An increment is refused (and retried at half the size) when a driven crease's θ moves
    /// by more than this (radians) beyond twice the largest change of any target: a jump to
    /// another branch (layers popping through), which the explicit dynamics, moving
    /// continuously, would not take. Default 0.35 (20°).
    pub max_theta_jump: f64,
    /// `μ` relative to the mean diagonal of the stiffness matrix. Default 1e-12: small
    /// enough that nearly-free modes still converge in a few iterations, large enough that
    /// the rigid-body modes keep the factorisation positive definite in `f64`.
    pub regularization: f64,
    /// The largest backward-Euler time step `h` (model time units) of a dynamic path to the
    /// goal (see the module's "Dynamic paths"), then the static equilibrium there; `None`:
    /// the quasi-static continuation. Default `None`.
    pub time_step: Option<f64>,
    /// Increments the loads are ramped over. Default 1.
    pub load_steps: u32,
    /// How face and crease Hessians are made positive semidefinite. Default
    /// [`HessianMode::Auto`].
    pub hessian: HessianMode,
    /// How each Newton step's linear system is solved. Default [`LinearSolver::Direct`].
    pub linear: LinearSolver,
    /// Self-contact ([`crate::contact`]): the barrier enters the energy and every step is
    /// limited by continuous collision detection. Default `None` (off).
    pub contact: Option<ContactOptions>,
}

/// The linear solver of each Newton step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinearSolver {
    /// Cholesky: dense up to [`system::DENSE_MAX`] unknowns, else sparse (faer's
    /// supernodal one), the symbolic analysis once per model: exact to rounding.
    Direct,
    /// Preconditioned conjugate gradients (3×3 block-Jacobi), matrix-free: no global matrix
    /// is assembled, the element Hessians are kept as blocks and multiplied by gathering over
    /// the model's per-node lists ([`matrix_free`]); from zero, to a relative residual of
    /// `tolerance` or `max_iterations` iterations. The same on the GPU
    /// ([`ImplicitSolver::with_cg_backend`]).
    Cg {
        /// Relative residual ‖b − A x‖ / ‖b‖ at which it stops. 1e-10 in
        /// [`LinearSolver::CG`].
        tolerance: f64,
        /// Iteration cap. 10,000 in [`LinearSolver::CG`].
        max_iterations: u64,
    },
}

impl LinearSolver {
    /// Conjugate gradients with the default tolerance (1e-10) and cap (10,000).
    pub const CG: LinearSolver = LinearSolver::Cg {
        tolerance: 1e-10,
        max_iterations: 10_000,
    };
}

/// How the face and crease Hessians are made positive semidefinite (bars are always the
/// exact Hessian with its negative eigenvalues clamped, in closed form).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HessianMode {
    /// `k ∇θ ∇θᵀ` and `k Σ ∇α ∇αᵀ`: the Gauss–Newton split, positive semidefinite by
    /// construction and cheap; exact where the springs are at their targets (so Newton stays
    /// quadratic on rigid foldings), an approximation where they are frustrated.
    GaussNewton,
    /// The exact element Hessian (closed form, equal to the analytic gradient differentiated
    /// with dual numbers) with its negative eigenvalues clamped: several times the cost per
    /// iteration.
    Projected,
    /// The exact Hessian, unprojected: quadratic convergence at any strict minimum, where
    /// the assembled matrix is positive definite; where it is not (far from one), that
    /// iteration falls back to [`HessianMode::GaussNewton`]. Where it does not factorise
    /// as it is, it is shifted by `μ = ‖g‖ / (√N R)` (N nodes within radius R;
    /// Levenberg–Marquardt with μ ∝ ‖g‖, which keeps the quadratic rate): with no vertex
    /// fixed, the rigid rotations' curvature is `−gᵀ Ω² x`, negative about half the time
    /// until the residual vanishes, and without the shift the factorisation failed there
    /// and Newton fell back to Gauss–Newton's linear rate. The direct solver tries the
    /// unshifted matrix first (with contact too); conjugate gradients, which need a
    /// positive definite matrix and cannot tell, always take the shift.
    Exact,
    /// Gauss–Newton while it converges fast; within an increment, the exact Hessian
    /// ([`HessianMode::Exact`]) once a full step cuts a residual under 1e-1 by less than a
    /// factor 0.3 (Gauss–Newton, and projection, converge only linearly where creases stay
    /// frustrated, as on non-rigid-foldable patterns).
    Auto,
}

impl ImplicitOptions {
    /// The defaults.
    pub const DEFAULT: ImplicitOptions = ImplicitOptions {
        max_iterations: 1000,
        max_increment_iterations: 40,
        tolerance: 1e-8,
        step_tolerance: 1e-11,
        first_increment: 100.0,
        max_increment: 100.0,
        increment_growth: 10.0,
        waypoint_tolerance: 1e-3,
        max_theta_jump: 0.35,
        regularization: 1e-12,
        time_step: None,
        load_steps: 1,
        hessian: HessianMode::Auto,
        linear: LinearSolver::Direct,
        contact: None,
    };

    /// Sets [`Self::max_iterations`].
    pub fn with_max_iterations(mut self, n: u32) -> Self {
        self.max_iterations = n;
        self
    }

    /// Sets [`Self::time_step`].
    pub fn with_time_step(mut self, h: Option<f64>) -> Self {
        self.time_step = h;
        self
    }

    /// Sets [`Self::hessian`].
    pub fn with_hessian(mut self, mode: HessianMode) -> Self {
        self.hessian = mode;
        self
    }

    /// Sets [`Self::linear`].
    pub fn with_linear(mut self, linear: LinearSolver) -> Self {
        self.linear = linear;
        self
    }

    /// Sets [`Self::contact`].
    pub fn with_contact(mut self, contact: Option<ContactOptions>) -> Self {
        self.contact = contact;
        self
    }

    /// Sets [`Self::load_steps`].
    pub fn with_load_steps(mut self, n: u32) -> Self {
        self.load_steps = n.max(1);
        self
    }
}

impl Default for ImplicitOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// External loads per node, in model units (see the module doc).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Loads {
    /// Per node, a force, or none. Empty: no forces.
    pub force: Vec<Option<[f64; 3]>>,
    /// Per node, a prescribed displacement (model units), or none. Empty: none.
    pub displacement: Vec<Option<[f64; 3]>>,
}

impl Loads {
    /// The loads a mesh carries (the pattern's `origami:vertices_force` and
    /// `origami:vertices_displacement`), in `model`'s units: forces as given, displacements
    /// scaled from the input's length units.
    pub fn of_mesh(mesh: &crease_mesh::Mesh, model: &Model) -> Loads {
        Loads {
            force: mesh.vertex_force.clone(),
            displacement: mesh
                .vertex_displacement
                .iter()
                .map(|d| d.map(|d| d.map(|c| c * model.scale)))
                .collect(),
        }
    }

    /// Whether any load is given.
    pub fn any(&self) -> bool {
        self.force.iter().any(Option::is_some) || self.displacement.iter().any(Option::is_some)
    }
}

/// One point of a load–displacement curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurvePoint {
    /// The load factor λ, rising to 1.
    pub load_factor: f64,
    /// Total energy (internal minus the loads' work).
    pub energy: f64,
    /// The largest displacement of a loaded vertex since the loads were first applied
    /// (model units).
    pub displacement: f64,
    /// The force summed over the fixed vertices (model units): it balances the applied loads
    /// at equilibrium.
    pub reaction: [f64; 3],
}

/// What a solve did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImplicitReport {
    /// Newton iterations, all increments together.
    pub iterations: u64,
    /// Increments completed (fold percent and loads; on a dynamic path, its backward-Euler
    /// steps).
    pub increments: u64,
    /// The fold percent each completed fold-percent increment ended at, in order (the
    /// path the continuation took).
    pub increment_percents: Vec<f64>,
    /// Fold-percent increments that failed (did not converge, or jumped to another branch)
    /// and were retried at half the size.
    pub failed_increments: u64,
    /// Linear-solver iterations (0 for direct solves).
    pub linear_iterations: u64,
    /// Line-search step halvings.
    pub line_search_cuts: u64,
    /// Final total energy.
    pub energy: f64,
    /// Final relative residual ‖g‖ / ‖element forces‖.
    pub residual: f64,
    /// Whether the last increment converged and the target was reached.
    pub converged: bool,
    /// The `μ` last used to regularise the system.
    pub regularization: f64,
    /// Element Hessians that had negative eigenvalues clamped, in the last assembly.
    pub projected_elements: u64,
    /// The relative residual before each iteration of the last Newton solve, and after it.
    pub residual_history: Vec<f64>,
    /// The load–displacement curve (empty without loads).
    pub curve: Vec<CurvePoint>,
    /// Warnings (not converged, a mechanism under load, …).
    pub warnings: Vec<String>,
    /// What was regularised and why (no fixed vertex: rigid-body modes; free hinges).
    pub notes: Vec<String>,
    /// With contact: the pairs within the thickness at the end.
    pub contact_pairs: usize,
    /// With contact: their smallest distance (model units; infinite when there is none).
    pub min_distance: f64,
    /// With contact: Newton steps that continuous collision detection cut short.
    pub contact_limited_steps: u64,
}

/// Coefficients in `f64`, from the model and the parameters, exactly as the explicit solver
/// derives them.
#[derive(Clone, Debug, PartialEq)]
struct Coef {
    bar_k: Vec<f64>,
    crease_k: Vec<f64>,
    target: Vec<f64>,
    face_k: f64,
}

impl Coef {
    fn new(m: &Model, p: &Params) -> Coef {
        let factor = p.fold_percent as f64 / 100.0;
        Coef {
            bar_k: m
                .bar_rest
                .iter()
                .map(|&l| p.axial_stiffness as f64 / l as f64)
                .collect(),
            crease_k: (0..m.creases.len())
                .map(|i| {
                    let k = m.crease_stiffness[i].unwrap_or(match m.crease_kind[i] {
                        CreaseKind::Fold => p.fold_stiffness,
                        CreaseKind::Facet => p.facet_stiffness,
                    });
                    m.crease_rest[i] as f64 * k as f64
                })
                .collect(),
            target: m.crease_target.iter().map(|&t| t as f64 * factor).collect(),
            face_k: p.face_stiffness as f64,
        }
    }
}

/// The implicit solver (see the module doc).
pub struct ImplicitSolver {
    model: Model,
    params: Params,
    options: ImplicitOptions,
    coef: Coef,
    x: Vec<[f64; 3]>,
    theta: Vec<f64>,
    /// Fixed by the model, by the caller, or by a prescribed displacement.
    fixed: Vec<bool>,
    held: Vec<bool>,
    loads: Loads,
    /// The fold percent the current state is in equilibrium at.
    at_percent: f64,
    /// The load factor the current state is in equilibrium at.
    at_load: f64,
    load_origin: Vec<[f64; 3]>,
    system: System,
    iterations: u64,
    report: ImplicitReport,
    /// The Hessian in use now (never `Auto`).
    mode: HessianMode,
    /// The iteration count when the current solve began (the budget is per solve).
    solve_start: u64,
    /// The tolerance of an increment before the last (a waypoint), 0 for the last.
    waypoint_tolerance: f64,
    /// Where conjugate gradients run, if not here, and its name.
    backend: Option<(String, CgBackend)>,
    /// Shown every state a step moves to.
    observer: Option<Observer>,
    /// The contact model, when contact is on.
    contact: Option<Contact>,
    /// The pairs [`Self::energy_at`] sums: those that can matter for the motion under test.
    contact_pairs: Vec<Pair>,
    /// The contact pairs the linear system's pattern holds (after the model's elements, in
    /// this order), and where each is.
    contact_slots: std::collections::HashMap<[u32; 4], usize>,
    contact_quads: Vec<[u32; 4]>,
}

/// [`HessianMode::Auto`] switches to the exact Hessian only under this relative residual:
/// above it, on stiff sheets, slow progress is the nonlinearity of rotations followed along
/// straight steps, which the exact Hessian does not speed up but makes dearer. (It was
/// 1e-3; on frustrated patterns Gauss–Newton then crawled for tens of iterations at
/// residuals of 1e-3 to 1e-2: `huffmanWaterbomb.svg` at 50 % took 150 iterations, 39 with
/// 1e-1, and `traditionalCrane.svg` 721 against 28.)
const SWITCH_BELOW: f64 = 1e-1;

/// With contact, fold-percent increments are at most this many points: layers meet on the
/// way and the barrier decides which goes where, so the path must come close to the one the
/// sheet would take. (In one increment `frogBase.svg` at 100 % jams its flaps at a
/// fold-angle RMS error of 44°; in 10-, 25- or 50-point increments, 1.2–1.8°. With the exact
/// contact Hessians, 25-point increments ended every pattern of BENCHMARKS.md's contact
/// table where 10-point ones do, in 30–40 % fewer iterations on the bases, the Huffman
/// waterbomb and `miura-ori.svg`; 50-point ones end 30 of the 32 shared patterns at the
/// fold-angle errors of 25-point ones (`pinwheelBase.svg` 0.2° nearer its targets,
/// `polygamiCross.svg` 0.6° farther), in fewer iterations on 28 (the bases 14–28 instead
/// of 19–40), more on the three jams that end along a dynamic path and
/// `langRattanWeave.svg`.)
pub const CONTACT_MAX_INCREMENT: f64 = 50.0;

/// With contact, a quasi-static continuation whose increments have been halved below this
/// many points is given up, and the fold goes on from its last converged increment (at
/// rest) as a dynamic path (backward Euler, then the static equilibrium): layers pressed
/// together jam the quasi-static path where the explicit dynamics slide past. (Halving on
/// down to 1e-3 points, `traditionalCrane.svg` stopped at 70.8 % and `flappingBird.svg` at
/// 53.6 % after 1,000 iterations; giving up below 1 point they stalled at 60 % and 52.5 %
/// and finished along the dynamic path. Below 10 points, after three failed increments from
/// 50, the iterations spent on a continuation that will stall are fewer: over the 32 shared
/// patterns the same end states but two, the crane in 936 iterations instead of 1,481, the
/// bird 330 instead of 523, `waterbomb.svg` 269 instead of 756, and `airplane.svg` leaves
/// its jam for the explicit dynamics' fold, 19.4° from its targets instead of 49.2°:
/// BENCHMARKS.md, "Contact"; measured while contact still kept the exact Hessian's shift,
/// since when the bird no longer stalls. The dynamic path started from where the solve
/// started until going on from the stall was measured, with the exact contact Hessians,
/// over the same 32 at 100 %: 3,534 → 3,002 iterations, every end state the same but the
/// crane's, 25.5° → 25.0° from its targets, and `polygamiCross.svg`'s, 9.7° → 10.1°;
/// `airplane.svg` 728 → 469, `BoxPleatPyramid.fold` 310 → 199, the crane 650 → 522. With
/// the projected contact Hessians the crane had not settled from its jam.)
pub const CONTACT_MIN_INCREMENT: f64 = 10.0;

/// The dynamic path's largest backward-Euler step when the solver picks it (the contact
/// fallback), in explicit steps `Δt` ([`crate::Model::dt`]).
pub const DYNAMIC_STEPS_PER_DT: f64 = 100.0;

/// The contact fallback's dynamic path starts with a backward-Euler step this many times
/// shorter than [`DYNAMIC_STEPS_PER_DT`] and doubles it back after easy steps: it starts at
/// rest where a quasi-static increment has just failed three times, and a long first step is
/// nearly that static solve. Measured on the six shared patterns that stall at 100 % (one
/// run each; BENCHMARKS.md, "Contact"): 1,987 iterations with 1, 1,800 with 4, 1,690 with
/// 8, 1,659 with 16, 1,726 with 32 and 1,616 with 64, every end state but the crane's the
/// same (25.0° with 1, 8 and 16, 25.9° with 32, 25.1° with 64); `airplane.svg` had first
/// spent four failed steps of 40 iterations halving down from the longest. Over the 32 at
/// 100 %, 16 against 1: 3,002 → 2,674 iterations; at 75 %, 1,879 → 1,820 (the crane 219 →
/// 262 there, `russianTriangle.svg` 276 → 202). (Measured before
/// [`CONTACT_LAST_INCREMENT`], since when of the 32 only the crane stalls at 100 %.)
pub const DYNAMIC_STALL_FIRST: f64 = 16.0;

/// A dynamic path is slow enough for the static solve once no node moved by more than this
/// many model radii in its last step.
pub const DYNAMIC_SLOW: f64 = 1e-3;

/// The share of its velocity a dynamic path's node keeps from one backward-Euler step to the
/// next (mass-proportional damping, so that the path settles: undamped, the flapping bird
/// was still swinging by 1 % of its radius per step after 5,000 iterations, measured while
/// the contact Hessians were still projected).
pub const DYNAMIC_KEEP: f64 = 0.5;

/// A sheet whose axial stiffness is more than this many times its fold stiffness
/// ([`Params::axial_stiffness`] over [`Params::fold_stiffness`]; Origami Simulator's
/// defaults give about 29) starts with an increment of at most [`STIFF_FIRST_INCREMENT`].
pub const STIFF_RATIO: f64 = 1e3;

/// The largest first fold-percent increment on a stiff sheet ([`STIFF_RATIO`]): there a
/// Newton step along a rotation's tangent stretches the bars at second order, the line
/// search holds the steps short, and a whole-way increment fails after
/// [`ImplicitOptions::max_increment_iterations`]. Measured on the exact 10×10 Miura-ori at
/// EA 1e5, k_facet 1e4, k_fold 0.1, flat to 100 %: first increments of 10, 25, 50 and 100
/// took 127, 102, 129 and 169 Newton iterations.
pub const STIFF_FIRST_INCREMENT: f64 = 25.0;

/// With contact, an increment has converged at this relative residual (unless
/// [`ImplicitOptions::tolerance`] is looser): where layers press on each other the barrier's
/// Hessian, projected to positive semidefinite, loses its negative curvature term and Newton
/// converges linearly, stalling between 1e-8 and 1e-7 on `frogBase.svg` at 100 %; 1e-6 of
/// the element forces is still far below what moves a node visibly.
pub const CONTACT_TOLERANCE: f64 = 1e-6;

/// With contact, a waypoint (an increment short of the goal, or a backward-Euler step of a
/// dynamic path) that has taken this many Newton iterations is accepted at
/// [`CONTACT_WAYPOINT_LOOSE`] times [`ImplicitOptions::waypoint_tolerance`]. Contact puts
/// waypoints where the contact-free solve has none ([`CONTACT_MAX_INCREMENT`], the dynamic
/// fallback), and Newton can zig-zag at one for tens of iterations without getting nearer
/// the branch the next increment follows: `huffmanWaterbomb.svg`, folded to 100 %, took 29
/// iterations to its 50 % waypoint with no pair within `h`, its residual between 1e-2 and
/// 6e-2 from the 9th to the 26th. Measured over the 32 shared patterns at 100 % (the
/// default thickness; BENCHMARKS.md, "Contact"): 4,171 → 3,534 iterations, every end state
/// within 0.04° but the crane's (26.1° → 25.5°), no crossing; `huffmanWaterbomb.svg` 57 →
/// 24, `traditionalCrane.svg` 945 → 650, `langHoneycomb.svg` 284 → 180, `housePopup.svg` 32 →
/// 41 the largest loss. Without contact it is not applied: there the same rule left every
/// pattern's end state but took `langRattanWeave.svg` from 123 to 334 iterations at 100 %.
pub const CONTACT_WAYPOINT_PATIENCE: u32 = 8;

/// See [`CONTACT_WAYPOINT_PATIENCE`]: 30, so a waypoint accepted late is at 3e-2 at the
/// default waypoint tolerance.
pub const CONTACT_WAYPOINT_LOOSE: f64 = 30.0;

/// With contact, the last increment of a continuation (the one to the goal, which converges
/// fully) may take this many times [`ImplicitOptions::max_increment_iterations`] before it
/// counts as failed. Where layers must slide past each other the line search and the CCD
/// cut Newton's steps short and the residual stays near its start for tens of iterations
/// before it falls: `airplane.svg`'s increment from 50 to 100 % stays at a relative residual
/// of 0.5–1 until its 105th iteration and converges at its 115th; at 40 it failed, the
/// increments halved and the solve went on as a dynamic path. Measured over the 32 shared
/// patterns at 100 % (BENCHMARKS.md, "Contact"): 2,674 → 1,832 iterations, every end state
/// within 0.03° but the crane's (25.0° → 25.1°) and `polygamiCross.svg`'s (9.7° → 10.4°);
/// `airplane.svg` 309 → 143, `russianTriangle.svg` 303 → 86 and `waterbomb.svg` 245 → 75
/// no longer stall, `BoxPleatPyramid.fold` 238 → 80; the crane, whose last increments fail
/// either way, 403 → 543. At 75 %: 1,820 → 1,814; at 50 %: 1,143 → 968.
pub const CONTACT_LAST_INCREMENT: u32 = 3;

/// Backward Euler's inertia term `‖x − x̂‖² / (2 h²)` (unit masses) added to the energy of
/// one time step.
#[derive(Clone, Copy)]
struct Inertia<'a> {
    /// Where the nodes would go by their velocities alone, `x + h v`.
    x_hat: &'a [[f64; 3]],
    /// The time step.
    h: f64,
}

/// What one increment's Newton iterations did.
struct Newton {
    converged: bool,
    iterations: u32,
}

impl ImplicitSolver {
    /// A solver at the model's starting state, in equilibrium at 0 % (the flat sheet).
    pub fn new(
        model: Model,
        params: Params,
        options: ImplicitOptions,
    ) -> Result<ImplicitSolver, SolverError> {
        params.validate()?;
        let x: Vec<[f64; 3]> = model.rest.iter().map(|p| p.as_dvec3().to_array()).collect();
        let theta = model.initial_theta(0.0).iter().map(|&t| t as f64).collect();
        let fixed = model.fixed.clone();
        let system = Self::pattern(&model, &fixed, options.linear, &[]);
        let contact = options.contact.map(|c| {
            Contact::new(
                &model,
                Contact::barrier_of(&c, params.fold_stiffness as f64),
            )
        });
        Ok(ImplicitSolver {
            backend: None,
            observer: None,
            contact,
            contact_pairs: Vec::new(),
            contact_slots: Default::default(),
            contact_quads: Vec::new(),
            coef: Coef::new(&model, &params),
            held: vec![false; model.nodes()],
            load_origin: x.clone(),
            x,
            theta,
            fixed,
            loads: Loads::default(),
            at_percent: 0.0,
            at_load: 0.0,
            system,
            iterations: 0,
            report: ImplicitReport::default(),
            solve_start: 0,
            waypoint_tolerance: 0.0,
            mode: match options.hessian {
                HessianMode::Auto => HessianMode::GaussNewton,
                m => m,
            },
            model,
            params,
            options,
        })
    }

    /// Applies external loads (per node, model units); refused unless each list is empty or
    /// has one entry per node. Prescribed nodes are held as the load ramps.
    pub fn with_loads(mut self, loads: Loads) -> Result<Self, SolverError> {
        let n = self.model.nodes();
        for (what, len) in [
            ("forces", loads.force.len()),
            ("displacements", loads.displacement.len()),
        ] {
            if len != 0 && len != n {
                return Err(SolverError::BadState(format!(
                    "{len} {what} for a model of {n} nodes"
                )));
            }
        }
        self.loads = loads;
        self.refix();
        Ok(self)
    }

    /// The options in force.
    pub fn options(&self) -> &ImplicitOptions {
        &self.options
    }

    /// What the last solve did.
    pub fn report(&self) -> &ImplicitReport {
        &self.report
    }

    /// Positions, model units, `f64`.
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.x
    }

    /// Runs every conjugate-gradient solve through `backend` (the GPU's, from
    /// `gpu_solver`); the linear solver becomes [`LinearSolver::CG`] unless it already is
    /// conjugate gradients. `name` says where it runs (an adapter's name).
    pub fn with_cg_backend(mut self, name: impl Into<String>, backend: CgBackend) -> Self {
        if self.options.linear == LinearSolver::Direct {
            self.options.linear = LinearSolver::CG;
            self.system = Self::pattern(
                &self.model,
                &self.fixed,
                self.options.linear,
                &self.contact_quads,
            );
        }
        self.backend = Some((name.into(), backend));
        self
    }

    /// Shows `observer` every state the solver moves to (see [`Observer`]): for checking
    /// what a run passes through, not only where it ends.
    pub fn with_observer(mut self, observer: Observer) -> Self {
        self.observer = Some(observer);
        self
    }

    fn observe(&mut self) {
        if let Some(o) = &mut self.observer {
            o(&self.x);
        }
    }

    /// The name of the backend conjugate gradients run through ([`Self::with_cg_backend`]),
    /// if any.
    pub fn cg_backend(&self) -> Option<&str> {
        self.backend.as_ref().map(|b| b.0.as_str())
    }

    /// The Newton system at the current state and targets, element by element, and its
    /// right-hand side `−g` (`3 × nodes`, zero at fixed nodes), with the regularisation `μ`
    /// a solve would add: what [`LinearSolver::Cg`] solves, for testing and timing linear
    /// solvers. `None` unless the linear solver is conjugate gradients.
    pub fn newton_system(&mut self) -> Option<(ElementSystem, Vec<f64>, f64)> {
        self.system.elements.as_ref()?;
        let lambda = self.at_load;
        let (g, _) = self.assemble(lambda, None, true);
        let mu = self.regularisation();
        let free = &self.system.free_of;
        let rhs = g
            .iter()
            .zip(free)
            .map(|(v, &k)| if k == u32::MAX { 0.0 } else { -v })
            .collect();
        Some((self.system.elements.clone()?, rhs, mu))
    }

    /// The linear system's pattern: the model's elements, then the contact pairs `quads`.
    fn pattern(model: &Model, fixed: &[bool], linear: LinearSolver, quads: &[[u32; 4]]) -> System {
        if let LinearSolver::Cg { .. } = linear {
            return System::matrix_free(model, fixed, quads);
        }
        let bars = model.bars.iter().map(|b| &b[..]);
        let faces = model.faces.iter().map(|f| &f[..]);
        let creases = model.creases.iter().map(|c| &c[..]);
        let contacts = quads.iter().map(|c| &c[..]);
        System::new(
            model.nodes(),
            fixed,
            bars.chain(faces).chain(creases).chain(contacts),
        )
    }

    /// Makes sure the pattern holds every pair of `pairs`: rebuilt over them when one is
    /// missing (the pairs near now, so that it lasts a few iterations).
    fn ensure_contact_pattern(&mut self, pairs: &[Pair]) {
        if pairs
            .iter()
            .all(|p| self.contact_slots.contains_key(&p.nodes))
        {
            return;
        }
        self.contact_quads = pairs.iter().map(|p| p.nodes).collect();
        self.contact_slots = self
            .contact_quads
            .iter()
            .enumerate()
            .map(|(k, &q)| (q, k))
            .collect();
        self.system = Self::pattern(
            &self.model,
            &self.fixed,
            self.options.linear,
            &self.contact_quads,
        );
    }

    /// For a motion `d` of every node from the current state: sets the pairs the energy
    /// sums to every pair that can come within `h` along it, and returns the largest
    /// fraction of it that keeps every pair out of the barrier's core (1 without contact).
    fn limit_motion(&mut self, d: &[[f64; 3]]) -> f64 {
        let Some(c) = &self.contact else {
            return 1.0;
        };
        let pairs = c.pairs(&self.x, Some(d), c.barrier.thickness);
        let t = c.max_step(&self.x, d, &pairs);
        self.contact_pairs = pairs;
        t
    }

    /// The free-degree-of-freedom vector `d` as a motion per node.
    fn motion_of(&self, d: &[f64]) -> Vec<[f64; 3]> {
        let mut out = vec![[0.0; 3]; self.model.nodes()];
        for (dof, &k) in self.system.free_of.iter().enumerate() {
            if k != u32::MAX {
                out[dof / 3][dof % 3] = d[k as usize];
            }
        }
        out
    }

    /// Recomputes the fixed set (model, held, prescribed) and the pattern when it changed.
    fn refix(&mut self) {
        let n = self.model.nodes();
        let fixed: Vec<bool> = (0..n)
            .map(|i| {
                self.model.fixed[i]
                    || self.held[i]
                    || self.loads.displacement.get(i).is_some_and(|d| d.is_some())
            })
            .collect();
        if fixed != self.fixed {
            self.system = Self::pattern(
                &self.model,
                &fixed,
                self.options.linear,
                &self.contact_quads,
            );
            self.fixed = fixed;
        }
    }

    fn node(&self, i: u32) -> [f64; 3] {
        self.x[i as usize]
    }

    /// Total energy at positions `x` (creases unwrapped against the accepted θ), with load
    /// factor `lambda` and the inertia term against `x_hat`.
    fn energy_at(&self, x: &[[f64; 3]], lambda: f64, inertia: Option<Inertia>) -> f64 {
        let m = &self.model;
        let c = &self.coef;
        let mut e = 0.0;
        for (b, &[i, j]) in m.bars.iter().enumerate() {
            e += bar_energy(
                x[i as usize],
                x[j as usize],
                m.bar_rest[b] as f64,
                c.bar_k[b],
            );
        }
        for (f, t) in m.faces.iter().enumerate() {
            let rest = m.face_rest_angles[f].map(|a| a as f64);
            e += face_energy(
                x[t[0] as usize],
                x[t[1] as usize],
                x[t[2] as usize],
                rest,
                c.face_k,
            );
        }
        for (k, cr) in m.creases.iter().enumerate() {
            e += crease_energy(
                cr.map(|i| x[i as usize]),
                c.crease_k[k],
                c.target[k],
                self.theta[k],
            );
        }
        for (i, f) in self.loads.force.iter().enumerate() {
            if let Some(f) = f {
                e -= lambda * (0..3).map(|a| f[a] * x[i][a]).sum::<f64>();
            }
        }
        if let Some(c) = &self.contact {
            e += c.energy(x, &self.contact_pairs);
        }
        if let Some(Inertia { x_hat, h }) = inertia {
            let s: f64 = x
                .iter()
                .zip(x_hat)
                .map(|(p, q)| (0..3).map(|a| (p[a] - q[a]).powi(2)).sum::<f64>())
                .sum();
            e += s / (2.0 * h * h);
        }
        e
    }

    /// The gradient over every degree of freedom, the squared norm of the element forces it
    /// is made of, and (with `hessian`) the projected Hessian assembled into the system.
    fn assemble(
        &mut self,
        lambda: f64,
        inertia: Option<Inertia>,
        hessian: bool,
    ) -> (Vec<f64>, f64) {
        let n = self.model.nodes();
        let mut g = vec![0.0; 3 * n];
        let mut scale = 0.0;
        // The contact pairs active now (closer than h), and the pattern made to hold the
        // pairs near (within 1.5 h).
        let mut active = Vec::new();
        if let Some(c) = &self.contact {
            let h = c.barrier.thickness;
            let near = c.pairs(&self.x, None, 1.5 * h);
            active = c.active(&self.x, &near).unwrap_or_default();
            if hessian {
                self.ensure_contact_pattern(&near);
            }
            self.contact_pairs = near;
        }
        if hessian {
            self.system.clear();
        }
        let mut projected = 0u64;
        let add = |g: &mut Vec<f64>, scale: &mut f64, nodes: &[u32], ge: &[[f64; 3]]| {
            for (a, &i) in nodes.iter().enumerate() {
                for c in 0..3 {
                    g[3 * i as usize + c] += ge[a][c];
                    *scale += ge[a][c] * ge[a][c];
                }
            }
        };
        let m = &self.model;
        let coef = &self.coef;
        let mode = self.mode;
        let (nb, nf) = (m.bars.len(), m.faces.len());
        for (b, nodes) in m.bars.iter().enumerate() {
            let (rest, k) = (m.bar_rest[b] as f64, coef.bar_k[b]);
            let x = nodes.map(|i| self.node(i));
            let ge = bar_gradient(V3::<f64>::of(x[0]), V3::of(x[1]), rest, k);
            add(&mut g, &mut scale, nodes, &ge.map(|v| v.value()));
            if hessian {
                let h = bar_hessian(x[0], x[1], rest, k, mode != HessianMode::Exact);
                self.system.add_element(b, nodes, &h);
            }
        }
        for (f, nodes) in m.faces.iter().enumerate() {
            let rest = m.face_rest_angles[f].map(|a| a as f64);
            let k = coef.face_k;
            let x = nodes.map(|i| self.node(i));
            let ge = face_gradient(V3::<f64>::of(x[0]), V3::of(x[1]), V3::of(x[2]), rest, k);
            add(&mut g, &mut scale, nodes, &ge.map(|v| v.value()));
            if hessian && k > 0.0 {
                match mode {
                    HessianMode::GaussNewton | HessianMode::Auto => {
                        let h = face_gauss_newton(x[0], x[1], x[2], k);
                        self.system.add_element(nb + f, nodes, &h);
                    }
                    HessianMode::Projected | HessianMode::Exact => {
                        let mut h = face_hessian(x[0], x[1], x[2], rest, k);
                        if mode == HessianMode::Projected {
                            projected += (project_psd(&mut h, 9) > 0) as u64;
                        }
                        self.system.add_element(nb + f, nodes, &h);
                    }
                }
            }
        }
        for (c, nodes) in m.creases.iter().enumerate() {
            let (k, target, reference) = (coef.crease_k[c], coef.target[c], self.theta[c]);
            let x = nodes.map(|i| self.node(i));
            let Some((dtheta, theta)) = crease_dtheta(x.map(V3::<f64>::of), reference) else {
                continue;
            };
            let dtheta = dtheta.map(|v| v.value());
            let s = k * (theta - target);
            add(&mut g, &mut scale, nodes, &dtheta.map(|d| d.map(|c| c * s)));
            if hessian && k > 0.0 {
                match mode {
                    HessianMode::GaussNewton | HessianMode::Auto => {
                        let h = crease_gauss_newton_of(&dtheta, k);
                        self.system.add_element(nb + nf + c, nodes, &h);
                    }
                    HessianMode::Projected | HessianMode::Exact => {
                        let mut h = crease_hessian_of(x, k, target, &dtheta, theta);
                        if mode == HessianMode::Projected {
                            projected += (project_psd(&mut h, 12) > 0) as u64;
                        }
                        self.system.add_element(nb + nf + c, nodes, &h);
                    }
                }
            }
        }
        let base = nb + nf + m.creases.len();
        for (pair, jet) in &active {
            let ge: [[f64; 3]; 4] =
                std::array::from_fn(|a| std::array::from_fn(|c| jet.g[3 * a + c]));
            add(&mut g, &mut scale, &pair.nodes, &ge);
            if hessian {
                // The exact Hessian with the exact element Hessians (its indefinite part is
                // what the shift and the Gauss–Newton fallback of `solve_regularised` and
                // `newton` are for); projected otherwise. Projected alongside the exact
                // element Hessians it cost Newton its quadratic rate where layers touch: the
                // crane's dynamic path then ended at a relative residual of 3e-4 after 1,000
                // iterations instead of converging in 744.
                let h = if mode == HessianMode::Exact {
                    jet.h.to_vec()
                } else {
                    crate::contact::barrier::projected_hessian(jet)
                };
                let slot = self.contact_slots[&pair.nodes];
                self.system.add_element(base + slot, &pair.nodes, &h);
            }
        }
        for (i, f) in self.loads.force.iter().enumerate() {
            if let Some(f) = f {
                for c in 0..3 {
                    g[3 * i + c] -= lambda * f[c];
                    scale += (lambda * f[c]).powi(2);
                }
            }
        }
        if let Some(Inertia { x_hat, h }) = inertia {
            for i in 0..n {
                for c in 0..3 {
                    g[3 * i + c] += (self.x[i][c] - x_hat[i][c]) / (h * h);
                }
            }
            if hessian {
                self.system.add_diagonal(1.0 / (h * h));
            }
        }
        if hessian {
            self.report.projected_elements = projected;
        }
        (g, scale.sqrt())
    }

    /// The free part of `g` and its norm relative to `scale` (the larger of the element
    /// forces' norm and the increment's starting imbalance).
    fn residual(&self, g: &[f64], scale: f64) -> (Vec<f64>, f64) {
        let free: Vec<f64> = (0..g.len())
            .filter(|&d| self.system.free_of[d] != u32::MAX)
            .map(|d| g[d])
            .collect();
        let norm = free.iter().map(|v| v * v).sum::<f64>().sqrt();
        let rel = if norm < 1e-14 {
            0.0
        } else {
            norm / scale.max(1e-300)
        };
        (free, rel)
    }

    fn free_norm(&self, g: &[f64]) -> f64 {
        (0..g.len())
            .filter(|&d| self.system.free_of[d] != u32::MAX)
            .map(|d| g[d] * g[d])
            .sum::<f64>()
            .sqrt()
    }

    /// Newton iterations at the current targets and load factor, at most `max`.
    fn newton(&mut self, lambda: f64, max: u32, inertia: Option<Inertia>) -> Newton {
        let mut it = 0;
        let mut start: Option<f64> = None;
        self.report.residual_history.clear();
        // The Hessian this increment asks for; a fallback to the projected one lasts one
        // iteration.
        let mut wanted = match self.options.hessian {
            HessianMode::Auto => HessianMode::GaussNewton,
            m => m,
        };
        let mut full_step = false;
        let mut energy = None;
        loop {
            self.mode = wanted;
            let (g, scale) = self.assemble(lambda, inertia, true);
            let norm = self.free_norm(&g);
            let reference = *start.get_or_insert(norm);
            let (gf, rel) = self.residual(&g, scale.max(reference));
            self.report.residual = rel;
            if let (HessianMode::Auto, Some(&last)) =
                (self.options.hessian, self.report.residual_history.last())
            {
                // Only where steps are full: slow progress under a cut step is the line
                // search's, which the exact Hessian does not change.
                if self.mode == HessianMode::GaussNewton
                    && full_step
                    && rel > 0.3 * last
                    && rel < SWITCH_BELOW
                {
                    // Slow: redo this iteration's matrix with the exact Hessian.
                    wanted = HessianMode::Exact;
                    self.mode = HessianMode::Exact;
                    self.assemble(lambda, inertia, true);
                }
            }
            self.report.residual_history.push(rel);
            // With contact, a waypoint that Newton has worked on for a while is close enough.
            let late_waypoint = self.contact.is_some()
                && self.waypoint_tolerance > 0.0
                && it >= CONTACT_WAYPOINT_PATIENCE
                && rel <= CONTACT_WAYPOINT_LOOSE * self.waypoint_tolerance;
            if rel <= self.tolerance() || late_waypoint {
                return Newton {
                    converged: true,
                    iterations: it,
                };
            }
            if it >= max || self.iterations - self.solve_start >= self.options.max_iterations as u64
            {
                return Newton {
                    converged: false,
                    iterations: it,
                };
            }
            let mut d: Vec<f64> = gf.iter().map(|v| -v).collect();
            let mut solved = self.solve_regularised(&mut d);
            let descends = solved && gf.iter().zip(&d).map(|(a, b)| a * b).sum::<f64>() < 0.0;
            if !descends && self.mode == HessianMode::Exact {
                // Not positive definite here: the Gauss–Newton matrix always is (and costs
                // no eigen-decompositions, unlike the projected one).
                self.mode = HessianMode::GaussNewton;
                self.assemble(lambda, inertia, true);
                d = gf.iter().map(|v| -v).collect();
                solved = self.solve_regularised(&mut d);
            }
            if !solved {
                return Newton {
                    converged: false,
                    iterations: it,
                };
            }
            if it == 0 && lambda > 0.0 {
                self.check_mechanism(&gf, &d);
            }
            it += 1;
            self.iterations += 1;
            let Some((alpha, e)) = self.line_search(&gf, &d, lambda, inertia, energy) else {
                return Newton {
                    converged: false,
                    iterations: it,
                };
            };
            full_step = alpha == 1.0;
            // The energy here, for the next line search (with contact its pairs change with
            // each step, so it is found again).
            energy = self.contact.is_none().then_some(e);
            let moved = d.iter().fold(0.0f64, |m, v| m.max(v.abs())) * alpha;
            if alpha == 1.0 && moved <= self.options.step_tolerance {
                let (g, scale) = self.assemble(lambda, inertia, false);
                self.report.residual = self.residual(&g, scale.max(reference)).1;
                return Newton {
                    converged: true,
                    iterations: it,
                };
            }
        }
    }

    /// The relative residual an increment must reach: [`ImplicitOptions::tolerance`], and
    /// with contact at most [`CONTACT_TOLERANCE`].
    fn tolerance(&self) -> f64 {
        let t = match self.contact {
            Some(_) => self.options.tolerance.max(CONTACT_TOLERANCE),
            None => self.options.tolerance,
        };
        t.max(self.waypoint_tolerance)
    }

    /// Solves `(H + μ I) d = rhs` in place, raising μ tenfold (up to five times) when the
    /// factorisation fails.
    fn solve_regularised(&mut self, d: &mut [f64]) -> bool {
        let base = self.regularisation();
        let mut mu = base;
        if self.mode == HessianMode::Exact {
            // Away from equilibrium the exact Hessian is not positive semidefinite along the
            // rigid rotations even where the sheet is at a minimum: their curvature is
            // `−gᵀ Ω² x`, of the order of the residual (at most ‖g‖ / (√N R) for unit
            // rotations over N nodes within radius R). A shift of that size
            // (Levenberg–Marquardt with μ ∝ ‖g‖, which keeps Newton's quadratic rate) lets
            // the factorisation through instead of falling back to Gauss–Newton's linear
            // rate on frustrated patterns. The direct solver tries the unshifted matrix
            // first (below): where it is positive definite, the shift would only shorten
            // the step along the soft modes.
            let g = d.iter().map(|v| v * v).sum::<f64>().sqrt();
            mu = mu.max(g / (self.radius() * (self.model.nodes().max(1) as f64).sqrt()));
        }
        let rhs = d.to_vec();
        if let LinearSolver::Cg {
            tolerance,
            max_iterations,
        } = self.options.linear
        {
            let settings = CgSettings {
                mu,
                tolerance,
                max_iterations,
            };
            let Some(es) = &self.system.elements else {
                return false;
            };
            let mut full = self.system.expand(d);
            let r = match &mut self.backend {
                Some((_, run)) => match run(es, &mut full, &settings) {
                    Ok(r) => r,
                    Err(why) => {
                        let w = format!("the conjugate-gradient backend failed: {why}");
                        if !self.report.warnings.contains(&w) {
                            self.report.warnings.push(w);
                        }
                        return false;
                    }
                },
                None => es.solve_cg(&mut full, &settings),
            };
            self.system.compress(&full, d);
            self.report.linear_iterations += r.iterations;
            self.report.regularization = mu;
            if !r.converged && !self.report.warnings.iter().any(|w| w.contains("conjugate")) {
                self.report.warnings.push(format!(
                    "conjugate gradients stopped at a relative residual of {:.2e} after {} iterations (raise its iteration cap, or use the direct solver)",
                    r.relative_residual, r.iterations
                ));
            }
            return d.iter().all(|v| v.is_finite());
        }
        if mu > base {
            // The exact Hessian without the rotations' shift, where it factorises: a shifted
            // step with μ ∝ ‖g‖ is a short, gradient-like one along the creases' soft modes,
            // and the residual then zig-zags (a full step that overshoots, a halved one that
            // recovers) for tens of iterations: `waterbomb.svg` at 50 % took 85 iterations
            // with the shift always on, 36 like this (BENCHMARKS.md, "The implicit solver").
            // With contact too (where the barrier's exact Hessians make the matrix
            // indefinite, the factorisation fails and the shift is taken): over the 32
            // shared patterns 9 % fewer iterations, `flappingBird.svg` 49 instead of 330
            // (its quasi-static path no longer stalls), `huffmanTower.svg` 100 instead of 60
            // (BENCHMARKS.md, "Contact"). (With 25-point increments given up below 1 point,
            // at 0.4 % thickness, it had made the crane's dynamic path longer, 1,482
            // iterations against 992; it then took 947 against 936.)
            if self.solve_shifted(base, &rhs, d) {
                return true;
            }
        }
        for _ in 0..6 {
            if self.solve_shifted(mu, &rhs, d) {
                return true;
            }
            mu *= 10.0;
        }
        false
    }

    /// Solves `(H + μ I) d = rhs` by factorisation; whether it went through (the
    /// regularisation reported is then `mu`).
    fn solve_shifted(&mut self, mu: f64, rhs: &[f64], d: &mut [f64]) -> bool {
        self.system.add_diagonal(mu);
        d.copy_from_slice(rhs);
        let ok = self.system.solve(d).is_ok();
        // The factorisation keeps the regularised matrix; the values go back.
        self.system.add_diagonal(-mu);
        if ok {
            self.report.regularization = mu;
        }
        ok
    }

    /// [`ImplicitOptions::max_increment`], and with contact at most
    /// [`CONTACT_MAX_INCREMENT`].
    fn max_increment(&self) -> f64 {
        let m = self.options.max_increment.max(1e-3);
        match self.contact {
            Some(_) => m.min(CONTACT_MAX_INCREMENT),
            None => m,
        }
    }

    /// The largest distance of a node from the nodes' centroid (model units; at least 1e-9).
    fn radius(&self) -> f64 {
        let n = self.x.len().max(1) as f64;
        let c: [f64; 3] = std::array::from_fn(|k| self.x.iter().map(|p| p[k]).sum::<f64>() / n);
        let r2 = self.x.iter().fold(0.0f64, |m, p| {
            m.max((0..3).map(|k| (p[k] - c[k]).powi(2)).sum::<f64>())
        });
        r2.sqrt().max(1e-9)
    }

    /// `μ`: [`ImplicitOptions::regularization`] times the mean diagonal entry.
    fn regularisation(&self) -> f64 {
        let diag = self.system.diagonal();
        let mean = diag.iter().map(|v| v.abs()).sum::<f64>() / diag.len().max(1) as f64;
        self.options.regularization * mean.max(1e-12)
    }

    /// Backtracking line search along the free direction `d`; moves the state and returns the
    /// step length taken and the energy there, or `None` when no decrease was found.
    /// `energy`: the energy at the current state when the caller has it (the last line
    /// search's, in the same Newton iteration sequence), else it is computed.
    fn line_search(
        &mut self,
        gf: &[f64],
        d: &[f64],
        lambda: f64,
        inertia: Option<Inertia>,
        energy: Option<f64>,
    ) -> Option<(f64, f64)> {
        // With contact, no step goes past what continuous collision detection allows, and
        // the energy sums every pair the step can bring within h.
        let alpha_max = match self.contact {
            Some(_) => {
                let motion = self.motion_of(d);
                self.limit_motion(&motion)
            }
            None => 1.0,
        };
        let e0 = match energy {
            Some(e) => e,
            None => self.energy_at(&self.x, lambda, inertia),
        };
        let slope: f64 = gf.iter().zip(d).map(|(a, b)| a * b).sum();
        let free: Vec<usize> = (0..3 * self.model.nodes())
            .filter(|&k| self.system.free_of[k] != u32::MAX)
            .collect();
        let mut trial = self.x.clone();
        let armijo =
            |e: f64, alpha: f64| e.is_finite() && e <= e0 + 1e-4 * alpha * slope + 1e-14 * e0.abs();
        let mut alpha = alpha_max;
        if alpha < 1.0 {
            self.report.contact_limited_steps += 1;
        }
        for _ in 0..40 {
            for (k, &dof) in free.iter().enumerate() {
                trial[dof / 3][dof % 3] = self.x[dof / 3][dof % 3] + alpha * d[k];
            }
            let e = self.energy_at(&trial, lambda, inertia);
            // Armijo, with room for rounding where the energy is flat to machine precision.
            let mut accept = armijo(e, alpha);
            if !accept && alpha == 1.0 && self.contact.is_none() && e - e0 <= 1e-8 * e0.abs() {
                // Near rest the energy's rounding (the element energies' cancellations,
                // about 1e-16 of each term's size) outgrows the decrease a Newton step
                // brings (of the order of ‖g‖²/k): where the full step leaves the energy
                // level to 1e-8 and halves the gradient, take it, as Newton on the gradient
                // would.
                let x = std::mem::replace(&mut self.x, trial.clone());
                let (g, _) = self.assemble(lambda, inertia, false);
                let halved =
                    self.free_norm(&g) <= 0.5 * gf.iter().map(|v| v * v).sum::<f64>().sqrt();
                self.x = x;
                accept = halved;
            }
            if accept {
                self.x = trial;
                self.accept_theta();
                self.observe();
                return Some((alpha, e));
            }
            alpha *= 0.5;
            self.report.line_search_cuts += 1;
        }
        None
    }

    /// Sets the contact pairs to those within `h` now, and reports the smallest distance.
    fn refresh_contact(&mut self) {
        if let Some(c) = &self.contact {
            self.contact_pairs = c.pairs(&self.x, None, c.barrier.thickness);
            self.report.contact_pairs = self.contact_pairs.len();
            self.report.min_distance = c.min_distance(&self.x, &self.contact_pairs);
        }
    }

    /// The contact model, when contact is on.
    pub fn contact(&self) -> Option<&Contact> {
        self.contact.as_ref()
    }

    /// Unwraps every crease's θ against its last accepted value at the current positions.
    fn accept_theta(&mut self) {
        for (k, cr) in self.model.creases.iter().enumerate() {
            if let Some(t) =
                crease_theta(cr.map(|i| V3::<f64>::of(self.x[i as usize])), self.theta[k])
            {
                self.theta[k] = t;
            }
        }
    }

    fn set_targets(&mut self, percent: f64) {
        let p = self.params.with_fold_percent(percent as f32);
        self.coef = Coef::new(&self.model, &p);
        // Exact f64 factor, not the f32-rounded percent.
        let factor = percent / 100.0;
        for (t, &full) in self.coef.target.iter_mut().zip(&self.model.crease_target) {
            *t = full as f64 * factor;
        }
    }

    /// Places the prescribed nodes at `origin + λ u`.
    fn place_prescribed(&mut self, lambda: f64) {
        for (i, u) in self.loads.displacement.iter().enumerate() {
            if let Some(u) = u {
                for c in 0..3 {
                    self.x[i][c] = self.load_origin[i][c] + lambda * u[c];
                }
            }
        }
    }

    /// From the current equilibrium to the parameters' fold percent, then through the loads.
    pub fn solve(&mut self) -> Result<&ImplicitReport, SolverError> {
        let start_iterations = self.iterations;
        self.solve_start = self.iterations;
        self.report = ImplicitReport::default();
        let goal = self.params.fold_percent as f64;
        let mut step = self
            .options
            .first_increment
            .max(1e-3)
            .min(self.max_increment());
        let stiffness_ratio =
            self.params.axial_stiffness as f64 / (self.params.fold_stiffness as f64).max(1e-30);
        if stiffness_ratio > STIFF_RATIO {
            step = step.min(STIFF_FIRST_INCREMENT);
        }
        let mut reached = true;
        // The loads are off while the fold percent moves.
        let lambda0 = if self.loads.any() { self.at_load } else { 0.0 };
        // The last converged increment (positions and percent), for a secant predictor.
        let mut previous: Option<(Vec<[f64; 3]>, f64)> = None;
        let mut dynamic_note = None;
        if let Some(h) = self.options.time_step {
            // A dynamic path the whole way: no continuation.
            let (ok, steps) = self.dynamic_path(goal, lambda0, h, h);
            reached = ok;
            dynamic_note = ok.then(|| format!(
                "folded as a dynamic path: {steps} backward-Euler steps of at most {h} time units, then the static equilibrium"
            ));
        }
        while reached && self.at_percent != goal {
            let left = goal - self.at_percent;
            let next = if left.abs() <= step {
                goal
            } else {
                self.at_percent + step * left.signum()
            };
            let saved = (self.x.clone(), self.theta.clone());
            self.set_targets(next);
            if let Some((px, pp)) = &previous {
                self.predict(px, *pp, next, lambda0);
            }
            let max = match self.contact {
                // Layers that must slide past each other take many short steps before the
                // residual falls (see `CONTACT_LAST_INCREMENT`).
                Some(_) if next == goal => {
                    CONTACT_LAST_INCREMENT.saturating_mul(self.options.max_increment_iterations)
                }
                _ => self.options.max_increment_iterations,
            };
            self.waypoint_tolerance = if next == goal {
                0.0
            } else {
                self.options.waypoint_tolerance
            };
            let mut r = self.newton(lambda0, max, None);
            self.waypoint_tolerance = 0.0;
            if r.converged && self.jumped(&saved.1, next) {
                // Another branch: refuse, as a failed increment.
                r.converged = false;
            }
            if r.converged {
                previous = Some((saved.0, self.at_percent));
                self.at_percent = next;
                self.report.increments += 1;
                self.report.increment_percents.push(next);
                if r.iterations <= self.options.max_increment_iterations / 2 {
                    step =
                        (self.options.increment_growth.max(1.0) * step).min(self.max_increment());
                }
            } else {
                (self.x, self.theta) = saved;
                self.set_targets(self.at_percent);
                self.report.failed_increments += 1;
                // Half of what was tried (not of a step larger than what was left, which
                // would try the same increment again).
                step = 0.5 * step.min(left.abs());
                if self.contact.is_some() && step < CONTACT_MIN_INCREMENT {
                    // Layers in contact jam a quasi-static path (BENCHMARKS.md, "Contact"):
                    // the fold goes on from the last converged increment as a dynamic path,
                    // the way the explicit dynamics go, with a budget of its own.
                    let from = self.at_percent;
                    let h = DYNAMIC_STEPS_PER_DT * self.model.dt(&self.params) as f64;
                    self.solve_start = self.iterations;
                    let (ok, steps) = self.dynamic_path(goal, lambda0, h / DYNAMIC_STALL_FIRST, h);
                    if ok {
                        dynamic_note = Some(format!(
                            "the quasi-static continuation stalled at {from:.3} % with layers in contact: the fold went on from there as a dynamic path ({steps} backward-Euler steps of at most {h:.3} time units), then to its static equilibrium"
                        ));
                    } else {
                        reached = false;
                        self.report.warnings.push(format!(
                            "the implicit solver did not reach {goal} %: the quasi-static continuation stalled at {from:.3} % with layers in contact, and the dynamic path taken instead did not settle at a static equilibrium in {} more Newton iterations (relative residual {:.2e}; raise --max-iterations, or fold with the explicit method)",
                            self.iterations - self.solve_start,
                            self.report.residual
                        ));
                    }
                    break;
                }
                if step < 1e-3
                    || self.iterations - self.solve_start >= self.options.max_iterations as u64
                {
                    reached = false;
                    self.report.warnings.push(format!(
                        "the implicit solver did not reach {goal} %: it stopped at {:.3} % with a relative residual of {:.2e} after {} Newton iterations (raise --max-iterations, or fold in smaller steps with the explicit method)",
                        self.at_percent,
                        self.report.residual,
                        self.iterations - start_iterations
                    ));
                    break;
                }
            }
        }
        self.set_targets(self.at_percent);
        if reached && self.loads.any() && self.at_load < 1.0 {
            reached = self.ramp_loads();
        }
        self.refresh_contact();
        self.report.energy = self.energy_at(&self.x, self.at_load, None);
        self.report.notes = self.regularisation_notes();
        self.report.notes.extend(dynamic_note);
        self.report.iterations = self.iterations - start_iterations;
        self.report.converged = reached;
        if !reached && self.report.warnings.is_empty() {
            self.report.warnings.push(format!(
                "the implicit solver did not converge: relative residual {:.2e} after {} Newton iterations (raise --max-iterations)",
                self.report.residual, self.report.iterations
            ));
        }
        let far = self.x.iter().any(|p| {
            p.iter()
                .any(|v| !v.is_finite() || v.abs() > crate::divergence::MAX_RADIUS as f64)
        });
        if far {
            return Err(SolverError::Diverged {
                steps: self.iterations,
                why: "a node left the model's neighbourhood under load: the pattern is a mechanism that cannot carry it (fix more vertices, or give the free hinges stiffness)".into(),
                min_bar: self.model.min_bar(),
            });
        }
        Ok(&self.report)
    }

    /// Whether the increment to `next` % moved some driven crease's θ (from `before`) by more
    /// than [`ImplicitOptions::max_theta_jump`] beyond twice the largest target change.
    fn jumped(&self, before: &[f64], next: f64) -> bool {
        let dp = ((next - self.at_percent) / 100.0).abs();
        let largest = self
            .model
            .crease_target
            .iter()
            .fold(0.0f64, |m, &t| m.max((t as f64 * dp).abs()));
        let limit = 2.0 * largest + self.options.max_theta_jump;
        self.theta
            .iter()
            .zip(before)
            .any(|(a, b)| (a - b).abs() > limit)
    }

    /// The secant predictor: from the last two equilibria (`px` at `pp` %, the current one at
    /// `at_percent`), extrapolates the free nodes to `next` %, keeping the prediction only
    /// where it lowers the energy at the new targets.
    fn predict(&mut self, px: &[[f64; 3]], pp: f64, next: f64, lambda: f64) {
        let span = self.at_percent - pp;
        if span == 0.0 {
            return;
        }
        let s = (next - self.at_percent) / span;
        let motion: Vec<[f64; 3]> = (0..self.x.len())
            .map(|i| {
                if self.fixed[i] {
                    [0.0; 3]
                } else {
                    std::array::from_fn(|c| s * (self.x[i][c] - px[i][c]))
                }
            })
            .collect();
        // Cut short where it would bring layers into each other's core.
        let limit = self.limit_motion(&motion);
        let mut trial = self.x.clone();
        for (p, m) in trial.iter_mut().zip(&motion) {
            for c in 0..3 {
                p[c] += limit * m[c];
            }
        }
        if self.energy_at(&trial, lambda, None) < self.energy_at(&self.x, lambda, None) {
            self.x = trial;
            self.accept_theta();
            self.observe();
        }
    }

    /// The force a held node's support exerts (model units): the total energy's gradient
    /// there, which balances the internal forces and any load on the node.
    pub fn support_force(&mut self, node: usize) -> [f64; 3] {
        let (g, _) = self.assemble(self.at_load, None, false);
        [g[3 * node], g[3 * node + 1], g[3 * node + 2]]
    }

    /// Warns when a load step is governed by the regularisation: `μ |d|²` against
    /// `dᵀ (H + μ I) d = −gᵀ d`. Above one half, the load pushes along a direction with
    /// (nearly) no stiffness: a mechanism that cannot carry it.
    fn check_mechanism(&mut self, g: &[f64], d: &[f64]) {
        let mu = self.report.regularization;
        let dd: f64 = d.iter().map(|v| v * v).sum();
        let gd: f64 = -g.iter().zip(d).map(|(a, b)| a * b).sum::<f64>();
        if gd > 0.0 && mu * dd > 0.5 * gd {
            let w = "the loads act on a mechanism (a motion with no stiffness: free hinges, or too few fixed vertices), which cannot carry them; the result only shows where the mechanism ends up".to_string();
            if !self.report.warnings.contains(&w) {
                self.report.warnings.push(w);
            }
        }
    }

    fn regularisation_notes(&self) -> Vec<String> {
        let mut notes = Vec::new();
        let mu = self.report.regularization;
        if !self.fixed.iter().any(|&f| f) {
            notes.push(format!(
                "no vertex is fixed: the six rigid-body modes were regularised (μ = {mu:.2e}); the sheet is not moved rigidly"
            ));
        }
        if self.model.creases.is_empty() && !self.model.faces.is_empty() {
            notes.push(format!(
                "no crease is driven: every hinge swings freely (zero stiffness) and was regularised (μ = {mu:.2e})"
            ));
        }
        notes
    }

    /// The load ramp: `load_steps` increments of λ, each halved on failure.
    fn ramp_loads(&mut self) -> bool {
        if self.at_load == 0.0 {
            self.load_origin = self.x.clone();
        }
        let steps = self.options.load_steps.max(1) as f64;
        let mut dl = 1.0 / steps;
        while self.at_load < 1.0 {
            let next = (self.at_load + dl).min(1.0);
            let saved = (self.x.clone(), self.theta.clone());
            self.place_prescribed(next);
            let r = self.newton(next, self.options.max_increment_iterations, None);
            if r.converged {
                self.at_load = next;
                self.report.increments += 1;
                let point = self.curve_point();
                self.report.curve.push(point);
            } else {
                (self.x, self.theta) = saved;
                dl *= 0.5;
                if dl < 1e-6
                    || self.iterations - self.solve_start >= self.options.max_iterations as u64
                {
                    self.report.warnings.push(format!(
                        "the loads could not be carried beyond a load factor of {:.4} (relative residual {:.2e}): the pattern may be a mechanism under them",
                        self.at_load, self.report.residual
                    ));
                    return false;
                }
            }
        }
        true
    }

    /// From the current state to the targets at `goal` % as a dynamic path: backward-Euler
    /// steps (each minimising `E(x) + ‖x − x̂‖² / (2 h²)`, `x̂ = x + h v`, unit masses),
    /// starting at `h_first` time units, halved after a step that does not converge and
    /// doubled back (up to `h_max`) after an easy one, until no node moves by more than
    /// [`DYNAMIC_SLOW`] model radii in a step; then Newton on the static energy from there,
    /// with what is left of the iteration budget. Returns whether it ended at a static
    /// equilibrium, and the steps taken.
    fn dynamic_path(&mut self, goal: f64, lambda: f64, h_first: f64, h_max: f64) -> (bool, u64) {
        let mut h = h_first.min(h_max);
        self.set_targets(goal);
        let radius = self.radius();
        let mut v = vec![[0.0; 3]; self.model.nodes()];
        let mut steps = 0u64;
        let budget = |s: &Self| s.iterations - s.solve_start >= s.options.max_iterations as u64;
        let reached = loop {
            if budget(self) {
                break false;
            }
            let x_hat: Vec<[f64; 3]> = self
                .x
                .iter()
                .zip(&v)
                .map(|(p, w)| std::array::from_fn(|c| p[c] + h * w[c]))
                .collect();
            let before = (self.x.clone(), self.theta.clone());
            // Start from the inertial prediction, as far towards it as no layer crosses (held
            // nodes have no velocity, so they stay).
            let motion: Vec<[f64; 3]> = (0..x_hat.len())
                .map(|i| std::array::from_fn(|c| x_hat[i][c] - self.x[i][c]))
                .collect();
            let t = self.limit_motion(&motion);
            for (p, m) in self.x.iter_mut().zip(&motion) {
                for c in 0..3 {
                    p[c] += t * m[c];
                }
            }
            self.accept_theta();
            let max = self.options.max_increment_iterations;
            // A step on the way needs no more than a waypoint's accuracy.
            self.waypoint_tolerance = self.options.waypoint_tolerance;
            let r = self.newton(lambda, max, Some(Inertia { x_hat: &x_hat, h }));
            self.waypoint_tolerance = 0.0;
            if !r.converged {
                (self.x, self.theta) = before;
                h *= 0.5;
                if h < 1e-9 * h_max {
                    break false;
                }
                continue;
            }
            steps += 1;
            self.report.increments += 1;
            let mut moved = 0.0f64;
            for ((w, p), q) in v.iter_mut().zip(&self.x).zip(&before.0) {
                for c in 0..3 {
                    w[c] = DYNAMIC_KEEP * (p[c] - q[c]) / h;
                    moved = moved.max((p[c] - q[c]).abs());
                }
            }
            if r.iterations <= max / 4 {
                h = (2.0 * h).min(h_max);
            }
            if moved > DYNAMIC_SLOW * radius {
                continue;
            }
            // Slow enough: the static equilibrium from here, with what is left of the budget.
            let left = (self.options.max_iterations as u64)
                .saturating_sub(self.iterations - self.solve_start)
                .min(u32::MAX as u64) as u32;
            break self.newton(lambda, left, None).converged;
        };
        if reached {
            self.at_percent = goal;
            self.report.increment_percents.push(goal);
        }
        (reached, steps)
    }

    fn curve_point(&mut self) -> CurvePoint {
        let (g, _) = self.assemble(self.at_load, None, false);
        // At a held node the support's force balances the internal force and any load there:
        // it is the total energy's gradient at that node.
        let mut reaction = [0.0; 3];
        for i in (0..self.model.nodes()).filter(|&i| self.fixed[i]) {
            for c in 0..3 {
                reaction[c] += g[3 * i + c];
            }
        }
        let loaded = |i: usize| {
            self.loads.force.get(i).is_some_and(|f| f.is_some())
                || self.loads.displacement.get(i).is_some_and(|d| d.is_some())
        };
        let displacement = (0..self.model.nodes())
            .filter(|&i| loaded(i))
            .map(|i| {
                (0..3)
                    .map(|c| (self.x[i][c] - self.load_origin[i][c]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max);
        CurvePoint {
            load_factor: self.at_load,
            energy: self.energy_at(&self.x, self.at_load, None),
            displacement,
            reaction,
        }
    }
}

impl Solver for ImplicitSolver {
    fn model(&self) -> &Model {
        &self.model
    }

    fn params(&self) -> &Params {
        &self.params
    }

    fn set_params(&mut self, params: Params) -> Result<(), SolverError> {
        params.validate()?;
        if let Some(c) = &mut self.contact {
            c.barrier.follow_fold_stiffness(
                self.params.fold_stiffness as f64,
                params.fold_stiffness as f64,
            );
        }
        self.params = params;
        // The targets of the equilibrium the state is at stay until the next solve moves them.
        let at = self.at_percent;
        self.set_targets(at);
        Ok(())
    }

    fn set_crease_targets(&mut self, targets: &[f32]) -> Result<(), SolverError> {
        self.model.check_crease_targets(targets)?;
        self.model.crease_target = targets.to_vec();
        let at = self.at_percent;
        self.set_targets(at);
        Ok(())
    }

    /// The explicit step's Δt (the implicit solver has no stability limit; a
    /// [`ImplicitOptions::time_step`] is its own).
    fn dt(&self) -> f32 {
        self.options
            .time_step
            .map_or(self.model.dt(&self.params), |h| h as f32)
    }

    /// Newton iterations taken.
    fn steps(&self) -> u64 {
        self.iterations
    }

    /// Up to `n` Newton iterations towards the equilibrium at the parameters' fold percent
    /// (the whole target at once, no continuation: for a window that solves a little each
    /// frame); `max_speed` in the probe is 0 once converged.
    fn advance(&mut self, n: u64) -> Result<Probe, SolverError> {
        self.solve_start = self.iterations;
        let goal = self.params.fold_percent as f64;
        self.set_targets(goal);
        let lambda = if self.loads.any() { self.at_load } else { 0.0 };
        let r = self.newton(lambda, n.min(u32::MAX as u64) as u32, None);
        if r.converged {
            self.at_percent = goal;
        }
        let probe = self.probe()?;
        let finite = self.x.iter().all(|p| p.iter().all(|v| v.is_finite()));
        let radius = self
            .x
            .iter()
            .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
            .fold(0.0, f64::max);
        crate::divergence::divergence(
            self.iterations,
            finite,
            radius as f32,
            probe.global_error_percent,
            self.model.min_bar(),
        )?;
        Ok(Probe {
            max_speed: if r.converged { 0.0 } else { f32::INFINITY },
            ..probe
        })
    }

    fn probe(&self) -> Result<Probe, SolverError> {
        let pos: Vec<Vec3> = self
            .x
            .iter()
            .map(|p| glam::DVec3::from(*p).as_vec3())
            .collect();
        Ok(Probe {
            global_error_percent: metrics::global_error_percent(&self.model, &pos),
            max_speed: 0.0,
            kinetic_energy: 0.0,
        })
    }

    fn read_state(&self) -> Result<State, SolverError> {
        Ok(State {
            pos: self
                .x
                .iter()
                .map(|p| glam::DVec3::from(*p).as_vec3())
                .collect(),
            vel: vec![Vec3::ZERO; self.model.nodes()],
            theta: self.theta.iter().map(|&t| t as f32).collect(),
            steps: self.iterations,
        })
    }

    fn write_state(&mut self, state: &State) -> Result<(), SolverError> {
        check_state(&self.model, state)?;
        self.x = state.pos.iter().map(|p| p.as_dvec3().to_array()).collect();
        self.theta = state.theta.iter().map(|&t| t as f64).collect();
        self.iterations = state.steps;
        Ok(())
    }

    fn node_strain(&self) -> Result<Vec<f32>, SolverError> {
        Ok(metrics::node_strain(&self.model, &self.read_state()?.pos))
    }

    fn fold_angle_rms_error_deg(&self) -> Result<f64, SolverError> {
        let theta: Vec<f32> = self.theta.iter().map(|&t| t as f32).collect();
        Ok(metrics::fold_angle_rms_error_deg(
            &self.model,
            &theta,
            self.params.fold_percent,
        ))
    }

    fn set_fixed(&mut self, node: usize, fixed: bool) -> Result<(), SolverError> {
        if node >= self.model.nodes() {
            return Err(SolverError::BadNode(node));
        }
        self.held[node] = fixed;
        self.refix();
        Ok(())
    }

    fn drag_node(&mut self, node: usize, to: Vec3) -> Result<(), SolverError> {
        self.set_fixed(node, true)?;
        self.x[node] = to.as_dvec3().to_array();
        Ok(())
    }

    /// The whole solve ([`ImplicitSolver::solve`]): `steps` in the report are Newton
    /// iterations; `crit`'s step budget caps them, its time budget is not used.
    fn until_converged(&mut self, crit: &Convergence) -> Result<ConvergenceReport, SolverError> {
        let cap = crit.max_steps.min(u32::MAX as u64) as u32;
        let own = self.options.max_iterations;
        self.options.max_iterations = own.min(cap.max(1));
        let r = self.solve().cloned();
        self.options.max_iterations = own;
        let r = r?;
        Ok(ConvergenceReport {
            steps: r.iterations,
            converged: r.converged,
            stop_reason: if r.converged {
                StopReason::Converged
            } else {
                StopReason::MaxSteps
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A two-triangle sheet, folded part way and jiggled, no vertex fixed.
    fn model() -> Model {
        let text = r#"{"vertices_coords": [[0,0],[1,0],[1,1],[0,1]],
            "edges_vertices": [[0,1],[1,2],[2,3],[3,0],[0,2]],
            "edges_assignment": ["B","B","B","B","V"], "edges_foldAngle": [null,null,null,null,120]}"#;
        let cp = fold_io::read_fold(text, "t.fold", &fold_io::FoldReadOptions::DEFAULT).unwrap();
        let mesh =
            crease_mesh::build_mesh(&cp, &crease_mesh::MeshOptions::for_fold(), "t.fold").unwrap();
        Model::new(&mesh, &Default::default()).unwrap()
    }

    #[test]
    fn the_assembled_exact_matrix_is_the_derivative_of_the_assembled_gradient() {
        let o = ImplicitOptions::DEFAULT.with_hessian(HessianMode::Exact);
        let mut s = ImplicitSolver::new(model(), Params::DEFAULT, o).unwrap();
        let mut rng = crate::test_rng::Rng(3);
        for p in s.x.iter_mut() {
            for c in p.iter_mut() {
                *c += 0.2 * (rng.unit() - 0.5);
            }
        }
        s.accept_theta();
        s.set_targets(100.0);
        let (g0, _) = s.assemble(0.0, None, true);
        let n = s.system.n;
        let v: Vec<f64> = (0..n).map(|_| rng.unit() - 0.5).collect();
        let mut hv = vec![0.0; n];
        s.system.multiply(&v, &mut hv);
        let eps = 1e-6;
        let base = s.x.clone();
        let mut at = |sign: f64| {
            for d in 0..3 * s.model.nodes() {
                let k = s.system.free_of[d];
                s.x[d / 3][d % 3] = base[d / 3][d % 3] + sign * eps * v[k as usize];
            }
            let (g, _) = s.assemble(0.0, None, false);
            g
        };
        let (gp, gm) = (at(1.0), at(-1.0));
        let fd: Vec<f64> = (0..n).map(|k| (gp[k] - gm[k]) / (2.0 * eps)).collect();
        let num: f64 = fd.iter().zip(&hv).map(|(a, b)| (a - b).powi(2)).sum();
        let den: f64 = hv.iter().map(|a| a * a).sum();
        assert!(g0.iter().all(|x| x.is_finite()));
        // Central differences at 1e-6: accurate to about 1e-8 here.
        assert!(
            (num / den).sqrt() < 1e-6,
            "H v against FD: {}",
            (num / den).sqrt()
        );
    }

    /// The same folded, jiggled state in a solver of each linear kind.
    fn both_kinds(mode: HessianMode) -> (ImplicitSolver, ImplicitSolver) {
        let make = |linear| {
            let o = ImplicitOptions::DEFAULT
                .with_hessian(mode)
                .with_linear(linear);
            let mut s = ImplicitSolver::new(model(), Params::DEFAULT, o).unwrap();
            let mut rng = crate::test_rng::Rng(5);
            for p in s.x.iter_mut() {
                for c in p.iter_mut() {
                    *c += 0.2 * (rng.unit() - 0.5);
                }
            }
            s.accept_theta();
            s.set_targets(100.0);
            s
        };
        (make(LinearSolver::Direct), make(LinearSolver::CG))
    }

    #[test]
    fn the_element_blocks_multiply_as_the_assembled_matrix() {
        for mode in [
            HessianMode::GaussNewton,
            HessianMode::Projected,
            HessianMode::Exact,
        ] {
            let (mut a, mut e) = both_kinds(mode);
            a.assemble(0.0, None, true);
            e.assemble(0.0, None, true);
            a.system.add_diagonal(0.25);
            e.system.add_diagonal(0.25);
            assert!(e.system.elements.is_some() && a.system.elements.is_none());
            let n = a.system.n;
            let mut rng = crate::test_rng::Rng(9);
            let v: Vec<f64> = (0..n).map(|_| rng.unit() - 0.5).collect();
            let (mut ya, mut ye) = (vec![0.0; n], vec![0.0; n]);
            a.system.multiply(&v, &mut ya);
            e.system.multiply(&v, &mut ye);
            let num: f64 = ya.iter().zip(&ye).map(|(p, q)| (p - q).powi(2)).sum();
            let den: f64 = ya.iter().map(|p| p * p).sum();
            // The same products summed in another order: equal to rounding.
            assert!(
                (num / den).sqrt() < 1e-13,
                "{mode:?}: {}",
                (num / den).sqrt()
            );
            let (da, de) = (a.system.diagonal(), e.system.diagonal());
            assert!(da
                .iter()
                .zip(&de)
                .all(|(p, q)| (p - q).abs() <= 1e-13 * p.abs()));
        }
    }

    #[test]
    fn matrix_free_cg_solves_what_the_factorisation_solves() {
        let (mut a, mut e) = both_kinds(HessianMode::GaussNewton);
        let (ga, _) = a.assemble(0.0, None, true);
        e.assemble(0.0, None, true);
        let (gf, _) = a.residual(&ga, 1.0);
        let mut direct: Vec<f64> = gf.iter().map(|v| -v).collect();
        let mut cg = direct.clone();
        assert!(a.solve_regularised(&mut direct));
        assert!(e.solve_regularised(&mut cg));
        assert!(e.report.linear_iterations > 0);
        // No vertex is fixed, so the solutions may differ by a rigid motion (which μ = 1e-12
        // of the mean diagonal barely penalises, and which a Newton step does not feel):
        // compare what the matrix makes of them. CG stops at a relative residual of 1e-10.
        let n = a.system.n;
        let (mut hd, mut hc) = (vec![0.0; n], vec![0.0; n]);
        a.system.multiply(&direct, &mut hd);
        a.system.multiply(&cg, &mut hc);
        let num: f64 = hd.iter().zip(&hc).map(|(p, q)| (p - q).powi(2)).sum();
        let den: f64 = hd.iter().map(|p| p * p).sum();
        assert!((num / den).sqrt() < 1e-8, "{}", (num / den).sqrt());
    }
}
