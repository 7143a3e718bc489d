//! The pipeline the CLI and the window share: load (a file or the embedded Miura-ori), mesh,
//! model, solve, and turn the result into what the writers take.

use bar_hinge::{Convergence, CpuSolver, Model, ModelOptions, Params, SolverError, State};
use crease_mesh::{build_mesh, EdgeOrigin, Mesh, MeshOptions};
use fold_io::{Assignment, CreasePattern, Edge, FoldReadOptions, FoldedState, ReadOptions};
use std::path::Path;

/// The embedded default pattern: a 6×6 Miura-ori with its exact rigid-folding angles.
pub const DEFAULT_PATTERN: &str = include_str!("../assets/miura.fold");
/// The name the embedded pattern goes by in messages.
pub const DEFAULT_NAME: &str = "<embedded miura.fold>";

/// An error for the user: one line, and the exit code it maps to.
#[derive(Debug)]
pub struct AppError {
    /// The line to print.
    pub message: String,
    /// 1: bad input or output; 3: the simulation diverged; 4: no GPU adapter.
    pub code: i32,
}

impl AppError {
    /// A bad-input error (exit 1).
    pub fn input(message: impl Into<String>) -> AppError {
        AppError {
            message: message.into(),
            code: 1,
        }
    }
}

impl From<fold_io::Error> for AppError {
    fn from(e: fold_io::Error) -> Self {
        AppError::input(e.to_string())
    }
}

/// A loaded pattern: the file, its mesh and the model options its custom fields ask for.
pub struct Loaded {
    /// Name for messages.
    pub name: String,
    /// The pattern as read.
    pub pattern: CreasePattern,
    /// Its mesh.
    pub mesh: Mesh,
    /// Options from the FOLD custom fields.
    pub options: ModelOptions,
}

/// Reads and meshes `input` (the embedded Miura-ori when `None`), reading FOLD frame `frame`.
pub fn load(input: Option<&Path>, frame: usize) -> Result<Loaded, AppError> {
    let read = ReadOptions {
        fold: FoldReadOptions::DEFAULT.with_frame(frame),
        ..ReadOptions::default()
    };
    let (name, pattern, is_svg) = match input {
        None => (
            DEFAULT_NAME.to_string(),
            fold_io::read_fold(DEFAULT_PATTERN, DEFAULT_NAME, &read.fold)?,
            false,
        ),
        Some(p) => {
            let name = p.display().to_string();
            let is_svg = fold_io::Format::of(p) == Some(fold_io::Format::Svg);
            (name, fold_io::read_file(p, &read)?, is_svg)
        }
    };
    let mopts = if is_svg {
        MeshOptions::for_svg()
    } else {
        MeshOptions::for_fold()
    };
    let mesh = build_mesh(&pattern, &mopts, &name).map_err(|e| AppError::input(e.to_string()))?;
    let options = ModelOptions::from_pattern(&pattern, &mesh)
        .map_err(|e| AppError::input(format!("{name}: {e}")))?;
    Ok(Loaded {
        name,
        pattern,
        mesh,
        options,
    })
}

impl Loaded {
    /// Every warning: the reader's, then the mesher's.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = self.pattern.warnings.clone();
        w.extend(self.mesh.report.warnings.iter().cloned());
        w
    }

    /// The bar-and-hinge model.
    pub fn model(&self) -> Result<Model, AppError> {
        Model::new(&self.mesh, &self.options)
            .map_err(|e| AppError::input(format!("{}: {e}", self.name)))
    }
}

/// Maps a solver error to the user's line.
pub fn solver_error(name: &str, e: SolverError) -> AppError {
    let code = if matches!(e, SolverError::Diverged { .. }) {
        3
    } else {
        1
    };
    AppError {
        message: format!("{name}: {e}"),
        code,
    }
}

/// How long to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Run {
    /// Exactly this many steps (0: the starting state).
    Steps(u64),
    /// Until converged, at most this many steps.
    UntilConverged(u64),
}

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunReport {
    /// Steps taken.
    pub steps: u64,
    /// Converged (always true for a fixed step count that finished).
    pub converged: bool,
    /// Seconds spent stepping.
    pub seconds: f64,
}

/// Drives a solver through a [`Run`] in chunks of `chunk` steps, calling
/// `progress(steps_done, steps_planned)` between them: `step(n)` takes n steps,
/// `converge(n)` steps until converged or n steps ran.
pub fn drive<E>(
    run: Run,
    chunk: u64,
    step: &mut dyn FnMut(u64) -> Result<(), E>,
    converge: &mut dyn FnMut(u64) -> Result<bar_hinge::ConvergenceReport, E>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RunReport, E> {
    let t0 = std::time::Instant::now();
    let (steps, converged) = match run {
        Run::Steps(n) => {
            let mut done = 0;
            while done < n {
                let k = (n - done).min(chunk);
                step(k)?;
                done += k;
                progress(done, n);
            }
            (n, true)
        }
        Run::UntilConverged(max) => {
            let mut done = 0;
            let mut converged = false;
            while done < max && !converged {
                let r = converge((max - done).min(chunk))?;
                done += r.steps;
                converged = r.converged;
                progress(done, max);
            }
            (done, converged)
        }
    };
    Ok(RunReport {
        steps,
        converged,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Runs the CPU solver (1,000 steps between divergence checks and progress reports).
pub fn run_cpu(
    solver: &mut CpuSolver,
    run: Run,
    name: &str,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RunReport, AppError> {
    let cell = std::cell::RefCell::new(solver);
    drive(
        run,
        1000,
        &mut |n| cell.borrow_mut().step(n),
        &mut |n| {
            cell.borrow_mut()
                .until_converged(&Convergence::DEFAULT.with_max_steps(n))
        },
        progress,
    )
    .map_err(|e| solver_error(name, e))
}

/// The folded result in the input's units, with each edge's current fold angle: the
/// solver's unwrapped θ for driven creases, the measured angle for free hinges, 0 for
/// borders.
pub fn folded_state(loaded: &Loaded, model: &Model, state: &State) -> FoldedState {
    let mesh = &loaded.mesh;
    let positions: Vec<[f64; 3]> = state.pos.iter().map(|p| model.to_input(*p)).collect();
    let edges = mesh
        .edges
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let angle = match (model.edge_crease[i], e.right) {
                (Some(c), _) => Some((state.theta[c as usize] as f64).to_degrees()),
                (None, Some(r)) => {
                    let wing = |t: usize| {
                        mesh.triangles[t]
                            .iter()
                            .copied()
                            .find(|v| !e.vertices.contains(v))
                            .unwrap_or(e.vertices[0])
                    };
                    let p = |v: usize| state.pos[v].as_dvec3();
                    let th = bar_hinge::math::f64x::fold_angle_of(
                        p(wing(e.left)),
                        p(wing(r)),
                        p(e.vertices[0]),
                        p(e.vertices[1]),
                    );
                    Some(th.to_degrees())
                }
                (None, None) => Some(0.0),
            };
            Edge {
                vertices: e.vertices,
                assignment: e.assignment,
                fold_angle: angle,
            }
        })
        .collect();
    FoldedState {
        positions,
        flat: mesh.flat.clone(),
        triangles: mesh.triangles.clone(),
        edges,
    }
}

/// The folded form as a FOLD pattern: the input's metadata, units and custom fields, the
/// mesh's vertices (the input's first, in order; new ones after), edges, current angles and
/// triangles. Added triangulation edges are `F`, or `J` with `facets_as_join`.
pub fn folded_pattern(loaded: &Loaded, state: &FoldedState, facets_as_join: bool) -> CreasePattern {
    let mut cp = loaded.pattern.clone();
    cp.vertices = state.positions.clone();
    cp.dimension = 3;
    cp.edges = state
        .edges
        .iter()
        .zip(&loaded.mesh.edges)
        .map(|(e, m)| {
            let mut e = e.clone();
            if facets_as_join && m.origin == EdgeOrigin::Added {
                e.assignment = Assignment::Join;
            }
            e
        })
        .collect();
    cp.faces = state.triangles.iter().map(|t| t.to_vec()).collect();
    cp.frame_classes = vec!["foldedForm".into()];
    cp.frame_attributes = vec!["3D".into()];
    cp.file_meta.insert(
        "file_creator".into(),
        serde_json::Value::from(format!("origami-rs {}", env!("CARGO_PKG_VERSION"))),
    );
    cp
}

/// Parameters named on the command line or in the window.
pub fn params_with(
    base: Params,
    percent: Option<f32>,
    axial: Option<f32>,
    face: Option<f32>,
    fold: Option<f32>,
    facet: Option<f32>,
    damping: Option<f32>,
) -> Params {
    Params {
        axial_stiffness: axial.unwrap_or(base.axial_stiffness),
        face_stiffness: face.unwrap_or(base.face_stiffness),
        fold_stiffness: fold.unwrap_or(base.fold_stiffness),
        facet_stiffness: facet.unwrap_or(base.facet_stiffness),
        damping: damping.unwrap_or(base.damping),
        fold_percent: percent.unwrap_or(base.fold_percent),
    }
}
