//! The pipeline the CLI and the window share: load (a file or the embedded Miura-ori), mesh,
//! model, solve, and turn the result into what the writers take.

use bar_hinge::{Convergence, Model, ModelOptions, Solver, SolverError, State, StopReason};
use crease_mesh::{build_mesh, EdgeOrigin, Mesh, MeshOptions, Triangulation};
use fold_io::{Assignment, CreasePattern, Edge, FoldReadOptions, FoldedState, ReadOptions};
use std::path::Path;

/// The embedded default pattern: a 6×6 Miura-ori with its exact rigid-folding angles.
pub const DEFAULT_PATTERN: &str = include_str!("../assets/miura.fold");
/// The name the embedded pattern goes by in messages.
pub const DEFAULT_NAME: &str = "<embedded miura.fold>";

/// The process's exit codes (scripts rely on them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exit {
    /// 0: done.
    Ok = 0,
    /// 1: bad input or output (a file, a parameter, a state).
    BadInput = 1,
    /// 2: bad usage (the arguments).
    Usage = 2,
    /// 3: the simulation diverged.
    Diverged = 3,
    /// 4: no GPU adapter, or a GPU failure.
    Gpu = 4,
    /// 101: an internal error (a panic caught at the top).
    Internal = 101,
}

impl Exit {
    /// The number the process exits with.
    pub fn code(self) -> i32 {
        self as i32
    }
}

/// An error for the user: one line, and the exit code it maps to.
#[derive(Debug)]
pub struct AppError {
    /// The line to print.
    pub message: String,
    /// How the process exits.
    pub code: Exit,
}

impl AppError {
    /// An error with exit code `code`.
    pub fn new(code: Exit, message: impl Into<String>) -> AppError {
        AppError {
            message: message.into(),
            code,
        }
    }

    /// A bad-input error (exit 1).
    pub fn input(message: impl Into<String>) -> AppError {
        AppError::new(Exit::BadInput, message)
    }
}

impl From<fold_io::Error> for AppError {
    fn from(e: fold_io::Error) -> Self {
        AppError::input(e.to_string())
    }
}

/// A loaded pattern: the file and its mesh (which carries the pattern's fixed vertices and
/// crease stiffnesses).
pub struct Loaded {
    /// Name for messages.
    pub name: String,
    /// The file it came from (`None`: the embedded Miura-ori, or a text).
    pub path: Option<std::path::PathBuf>,
    /// The text it was read from, when it was given as text ([`load_text`]: the web page).
    pub text: Option<String>,
    /// The pattern as read.
    pub pattern: CreasePattern,
    /// Its mesh.
    pub mesh: Mesh,
    /// Whose rules meshed it (a file opened later in the window is meshed the same way).
    pub triangulation: Triangulation,
}

/// `--triangulation`: whose rules mesh an SVG (or a FOLD file without faces).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum TriangulationArg {
    /// This project's: vertices merged in file order, quads along the shorter diagonal,
    /// larger faces and faces with holes by constrained Delaunay triangulation.
    #[default]
    Delaunay,
    /// Origami Simulator's, so that a file gives the app's own mesh (crease-mesh's crate
    /// doc lists the rules).
    App,
}

impl From<TriangulationArg> for Triangulation {
    fn from(t: TriangulationArg) -> Triangulation {
        match t {
            TriangulationArg::Delaunay => Triangulation::Delaunay,
            TriangulationArg::App => Triangulation::App,
        }
    }
}

/// Reads and meshes `input` (the embedded Miura-ori when `None`), reading FOLD frame `frame`,
/// with this project's mesh rules.
pub fn load(input: Option<&Path>, frame: usize) -> Result<Loaded, AppError> {
    load_with(input, frame, Triangulation::Delaunay)
}

/// As [`load`], meshing by `triangulation`'s rules.
pub fn load_with(
    input: Option<&Path>,
    frame: usize,
    triangulation: Triangulation,
) -> Result<Loaded, AppError> {
    let read = read_options(frame, triangulation);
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
    let mut l = mesh(name, pattern, is_svg, triangulation)?;
    l.path = input.map(Path::to_path_buf);
    Ok(l)
}

/// Reads and meshes a pattern given as text (a browser's dropped or fetched file): `name`
/// names it in messages, and its extension (`.svg`, `.fold`) says the format; without one,
/// a text whose first non-blank character is `<` is read as SVG, anything else as FOLD.
pub fn load_text(text: &str, name: &str, triangulation: Triangulation) -> Result<Loaded, AppError> {
    let read = read_options(0, triangulation);
    let format =
        fold_io::Format::of(Path::new(name)).unwrap_or(if text.trim_start().starts_with('<') {
            fold_io::Format::Svg
        } else {
            fold_io::Format::Fold
        });
    let pattern = fold_io::read_str(text, format, name, &read)?;
    let mut l = mesh(
        name.to_string(),
        pattern,
        format == fold_io::Format::Svg,
        triangulation,
    )?;
    l.text = Some(text.to_string());
    Ok(l)
}

fn read_options(frame: usize, triangulation: Triangulation) -> ReadOptions {
    ReadOptions {
        fold: FoldReadOptions::DEFAULT.with_frame(frame),
        svg: fold_io::SvgReadOptions::DEFAULT
            .with_app_compatible(triangulation == Triangulation::App),
    }
}

/// Meshes a pattern read from `name` (an SVG's mesh options when `is_svg`).
fn mesh(
    name: String,
    pattern: CreasePattern,
    is_svg: bool,
    triangulation: Triangulation,
) -> Result<Loaded, AppError> {
    let mopts = if is_svg {
        MeshOptions::for_svg()
    } else {
        MeshOptions::for_fold()
    }
    .with_triangulation(triangulation);
    let mesh = build_mesh(&pattern, &mopts, &name).map_err(|e| AppError::input(e.to_string()))?;
    Ok(Loaded {
        name,
        path: None,
        text: None,
        pattern,
        mesh,
        triangulation,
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
        Model::new(&self.mesh, &ModelOptions::default())
            .map_err(|e| AppError::input(format!("{}: {e}", self.name)))
    }
}

/// Maps a solver error to the user's line: exit 3 for divergence, 4 for a device failure,
/// 1 otherwise.
pub fn solver_error(name: &str, e: SolverError) -> AppError {
    let code = match e {
        SolverError::Diverged { .. } => Exit::Diverged,
        SolverError::Device(_) => Exit::Gpu,
        _ => Exit::BadInput,
    };
    AppError::new(code, format!("{name}: {e}"))
}

/// How long to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Run {
    /// Exactly this many steps (0: the starting state).
    Steps(u64),
    /// Until converged or stagnated, at most `max_steps` steps and `max_seconds` seconds.
    UntilConverged {
        /// The step budget.
        max_steps: u64,
        /// The time budget, if any.
        max_seconds: Option<f64>,
    },
}

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunReport {
    /// Steps taken.
    pub steps: u64,
    /// Converged; for a fixed step count, true once the steps are taken (as before
    /// `stop_reason` existed: scripts read it as "finished").
    pub converged: bool,
    /// Why it stopped.
    pub stop_reason: StopReason,
    /// Seconds spent stepping.
    pub seconds: f64,
}

/// Drives `solver` through a [`Run`], calling `progress(steps_done, steps_planned)` between
/// batches (every `chunk` steps for a fixed count, every convergence check otherwise).
pub fn drive(
    solver: &mut dyn Solver,
    run: Run,
    chunk: u64,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RunReport, SolverError> {
    let t0 = std::time::Instant::now();
    let (steps, stop_reason) = match run {
        Run::Steps(n) => {
            let mut done = 0;
            while done < n {
                let k = (n - done).min(chunk.max(1));
                solver.step(k)?;
                done += k;
                progress(done, n);
            }
            (n, StopReason::Steps)
        }
        Run::UntilConverged {
            max_steps,
            max_seconds,
        } => {
            let crit = Convergence::DEFAULT
                .with_max_steps(max_steps)
                .with_max_seconds(max_seconds);
            let r = solver.until_converged_with(&crit, &mut |done| progress(done, max_steps))?;
            (r.steps, r.stop_reason)
        }
    };
    Ok(RunReport {
        steps,
        converged: matches!(stop_reason, StopReason::Converged | StopReason::Steps),
        stop_reason,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// What [`settle_explicit`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct SettleReport {
    /// Whether Newton converged (the solver then holds the settled state).
    pub converged: bool,
    /// Newton iterations taken.
    pub iterations: u64,
    /// The relative residual at the end.
    pub residual: f64,
    /// Seconds it took.
    pub seconds: f64,
    /// The fold-angle RMS error (degrees) of the state it started from.
    pub rms_before: f64,
}

/// Settles an explicit solver where it is: Newton's method
/// ([`bar_hinge::implicit::settle`]) from the solver's state to the static equilibrium
/// nearest it, with `contact` as the run had it (`None`: none), at most
/// [`bar_hinge::SETTLE_ITERATIONS`] iterations. Where it converges the solver is given the
/// settled state (at rest); where not, the solver keeps its own. `origami fold` settles
/// runs with contact that stagnate (their layers in contact hovering near a static
/// equilibrium) or run out of steps; the window's Settle button, any state.
pub fn settle_explicit(
    solver: &mut dyn Solver,
    contact: Option<bar_hinge::contact::ContactOptions>,
) -> Result<SettleReport, SolverError> {
    let t0 = std::time::Instant::now();
    let state = solver.read_state()?;
    let rms_before = solver.fold_angle_rms_error_deg()?;
    let s = bar_hinge::settle(
        solver.model(),
        solver.params(),
        contact,
        &state,
        bar_hinge::SETTLE_ITERATIONS,
    )?;
    if s.converged {
        solver.write_state(&s.state)?;
    }
    Ok(SettleReport {
        converged: s.converged,
        iterations: s.iterations,
        residual: s.residual,
        seconds: t0.elapsed().as_secs_f64(),
        rms_before,
    })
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
    // Per mesh vertex and edge now, as the vertices and edges written are the mesh's.
    cp.vertex_fixed = loaded.mesh.vertex_fixed.clone();
    cp.edge_fold_stiffness = loaded.mesh.edge_fold_stiffness.clone();
    cp.edge_fold_stage = loaded.mesh.edge_fold_stage.clone();
    cp.vertex_force = loaded.mesh.vertex_force.clone();
    cp.vertex_displacement = loaded.mesh.vertex_displacement.clone();
    cp.frame_classes = vec!["foldedForm".into()];
    cp.frame_attributes = vec!["3D".into()];
    cp.file_meta.insert(
        "file_creator".into(),
        serde_json::Value::from(format!("origami-rs {}", env!("CARGO_PKG_VERSION"))),
    );
    cp
}

/// The tolerance of [`intersecting_pairs`]: 1e-6 model radii, about 16 times the rounding
/// of an `f32` coordinate at radius 1, so that layers lying flat on each other (a
/// contact-free flat fold) do not count, and any real crossing does.
pub const INTERSECTION_TOLERANCE: f64 = 1e-6;

/// The pairs of vertex-disjoint triangles of `model` at `pos` that pass through each other
/// ([`bar_hinge::contact::intersect::intersecting_pairs`]).
pub fn intersecting_pairs(model: &Model, pos: &[glam::Vec3]) -> usize {
    let x: Vec<[f64; 3]> = pos.iter().map(|p| p.as_dvec3().to_array()).collect();
    bar_hinge::contact::intersect::intersecting_pairs(&x, &model.faces, INTERSECTION_TOLERANCE)
        .len()
}

/// The warning for contact on a folded rest state (a FOLD file's folded form without its
/// crease pattern) whose stacked layers lie within the thickness `contact.thickness` of
/// each other: contact leaves such pairs out, as neighbours on the paper, so those layers
/// may pass through each other ([`bar_hinge::contact::Contact::folded_rest_pairs`]).
/// `None` when there are none, as on every flat crease pattern. `name` is the file's.
pub fn folded_rest_warning(
    name: &str,
    model: &Model,
    contact: &bar_hinge::contact::ContactOptions,
) -> Option<String> {
    let c = bar_hinge::contact::Contact::new(
        model,
        bar_hinge::contact::Contact::barrier_of(contact, 1.0),
    );
    let pairs = c.folded_rest_pairs();
    let first = pairs.first()?;
    let n = first.nodes;
    let what = match first.kind {
        bar_hinge::contact::PairKind::VertexFace => format!(
            "vertex {} lies within it of the triangle of vertices {}, {}, {}",
            n[0], n[1], n[2], n[3]
        ),
        bar_hinge::contact::PairKind::EdgeEdge => format!(
            "the edge of vertices {}, {} lies within it of the edge of vertices {}, {}",
            n[0], n[1], n[2], n[3]
        ),
    };
    Some(format!(
        "{name}: with contact, {} pairs of layers lie within the thickness ({:.3e} input units) of each other in the file's own folded state, as stacked layers do (e.g. {what}): contact cannot tell them from neighbours on the paper and leaves them out, so these layers may pass through each other; fold the flat crease pattern instead, or give a state whose layers are at least the thickness apart",
        pairs.len(),
        contact.thickness / model.scale,
    ))
}

/// The pairs of vertex-disjoint triangles of a mesh as it was read (a folded FOLD file's own
/// 3D positions; 0 for a flat pattern) that pass through each other, with
/// [`INTERSECTION_TOLERANCE`] of the mesh's size.
pub fn mesh_intersecting_pairs(mesh: &Mesh) -> usize {
    let faces: Vec<[u32; 3]> = mesh.triangles.iter().map(|t| t.map(|i| i as u32)).collect();
    let Some((lo, hi)) = fold_io::bounding_box(&mesh.vertices) else {
        return 0;
    };
    let size = (0..3).map(|c| (hi[c] - lo[c]).powi(2)).sum::<f64>().sqrt();
    bar_hinge::contact::intersect::intersecting_pairs(
        &mesh.vertices,
        &faces,
        INTERSECTION_TOLERANCE * size.max(f64::MIN_POSITIVE),
    )
    .len()
}
