//! The `origami` command line: `info`, `fold`, `render`, `animate`, `sweep`, `view`.

use crate::app::{self, AppError, Exit, Run, TriangulationArg};
use crate::backend::{Backend, Method, SolverChoice};
use crate::export::{self, ExportOptions};
pub use crate::render::View;
use bar_hinge::{metrics, Params, Solver, StopReason};
use clap::{Args, Parser, Subcommand};
use serde_json::{json, Value};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// Fold crease patterns (FOLD or SVG) with the bar-and-hinge model of Origami Simulator.
#[derive(Parser, Debug)]
#[command(name = "origami", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Counts, bounding box, minimum triangle angle and warnings of a pattern.
    Info {
        /// A .fold or .svg file (default: the embedded Miura-ori).
        input: Option<PathBuf>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// FOLD frame to read.
        #[arg(long, default_value_t = 0)]
        frame: usize,
        /// Whose rules mesh the pattern: delaunay (this project's) or app (Origami
        /// Simulator's, for the app's own mesh).
        #[arg(long, value_enum, default_value_t = TriangulationArg::Delaunay)]
        triangulation: TriangulationArg,
    },
    /// Fold a pattern and write the result (.fold, .svg, .obj, .stl, .png by extension).
    Fold {
        /// A .fold or .svg file (default: the embedded Miura-ori).
        input: Option<PathBuf>,
        #[command(flatten)]
        fold: FoldArgs,
        /// Output file; repeat for several. The format follows the extension.
        #[arg(long = "out", value_name = "FILE")]
        out: Vec<PathBuf>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Write added triangulation edges as FOLD 1.2's `J` instead of `F`.
        #[arg(long)]
        facets_as_join: bool,
        /// Write double-sided STL (each triangle twice, reversed).
        #[arg(long)]
        stl_double_sided: bool,
    },
    /// Render the folded state to a PNG, headless.
    Render {
        /// A .fold or .svg file (default: the embedded Miura-ori).
        input: Option<PathBuf>,
        #[command(flatten)]
        fold: FoldArgs,
        /// The PNG to write.
        #[arg(long = "out", value_name = "FILE")]
        out: PathBuf,
        #[command(flatten)]
        look: RenderArgs,
    },
    /// Record a fold frame by frame (P % → Q %, or through the fold stages) as a
    /// multi-frame FOLD, an animated GIF, a glTF binary or PNG frames.
    Animate {
        /// A .fold or .svg file (default: the embedded Miura-ori).
        input: Option<PathBuf>,
        #[command(flatten)]
        fold: FoldArgs,
        #[command(flatten)]
        anim: crate::animate::AnimateArgs,
        #[command(flatten)]
        look: RenderArgs,
        /// Output: .fold, .gif, .glb, or a folder ending in / for PNG frames; repeat for
        /// several.
        #[arg(long = "out", value_name = "FILE", required = true)]
        out: Vec<PathBuf>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Run many folds from a JSON manifest (inputs × a grid of fold options), N at a time or
    /// one shard of them, into one results table.
    Sweep {
        /// The manifest: {"inputs": [...], "grid": {...}, "options": {...}, "outputs": [...]}.
        #[arg(required_unless_present = "merge")]
        manifest: Option<PathBuf>,
        /// The folder for the runs' outputs (DIR/runs/) and the results.
        #[arg(long = "out", value_name = "DIR", required_unless_present_any = ["merge", "dry_run"])]
        out: Option<PathBuf>,
        /// Runs at a time (default: the cores; each run uses one thread).
        #[arg(long)]
        jobs: Option<usize>,
        /// Only the runs with index ≡ K (mod N), into DIR/results-K.jsonl (an array job's
        /// task: --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT).
        #[arg(long, value_name = "K/N", value_parser = crate::sweep::parse_shard)]
        shard: Option<(usize, usize)>,
        /// Skip the runs whose result line (and outputs) exist; run the rest.
        #[arg(long)]
        resume: bool,
        /// Check the manifest and print its runs (one JSON line each: index, input, params,
        /// name), running none: how many tasks an array job needs.
        #[arg(long, conflicts_with_all = ["out", "jobs", "shard", "resume"])]
        dry_run: bool,
        /// Join DIR/results-*.jsonl into DIR/results.jsonl and DIR/results.csv.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["manifest", "out", "jobs", "shard", "resume", "dry_run"])]
        merge: Option<PathBuf>,
    },
    /// Open the interactive viewer.
    View {
        /// A .fold or .svg file (default: the embedded Miura-ori).
        input: Option<PathBuf>,
        /// Run this many frames, save the window's contents as a PNG and exit.
        #[arg(long, num_args = 2, value_names = ["N", "FILE"])]
        screenshot_after: Vec<String>,
        /// auto: the GPU solver on the window's adapter unless that is a software one
        /// (lavapipe), where the CPU solver is faster; gpu / cpu: that one.
        #[arg(long, value_enum, default_value_t = SolverChoice::Auto)]
        solver: SolverChoice,
        /// Whose rules mesh the pattern (and every file opened in the window): delaunay
        /// (this project's) or app (Origami Simulator's).
        #[arg(long, value_enum, default_value_t = TriangulationArg::Delaunay)]
        triangulation: TriangulationArg,
        /// Start with self-contact on (the window's "contact" box; on either explicit
        /// solver).
        #[arg(long)]
        contact: bool,
        /// With --contact: the sheet thickness, in the input's length units (default 0.25 %
        /// of the pattern's radius; the window's slider shows it in per cent of the radius).
        #[arg(long, allow_negative_numbers = true, value_name = "X")]
        thickness: Option<f64>,
    },
}

/// How to fold.
#[derive(Args, Debug, Clone)]
pub struct FoldArgs {
    /// Fold percent, −100 … 100 (e.g. 50 or 62.5).
    #[arg(long, default_value_t = 100.0, allow_negative_numbers = true)]
    pub percent: f32,
    /// Take exactly N steps (0 writes the starting state).
    #[arg(long, conflicts_with = "until_converged")]
    pub steps: Option<u64>,
    /// Step until converged (the default), at most --max-steps.
    #[arg(long)]
    pub until_converged: bool,
    /// Step budget for --until-converged.
    #[arg(long, default_value_t = 200_000)]
    pub max_steps: u64,
    /// Time budget for --until-converged, seconds of stepping (a warning, not an error, when
    /// it runs out).
    #[arg(long, conflicts_with = "steps", allow_negative_numbers = true)]
    pub max_seconds: Option<f64>,
    /// auto: a hardware GPU when there is one, else the CPU (a software adapter such as
    /// lavapipe is slower than the CPU solver; --solver gpu takes it anyway).
    #[arg(long, value_enum, default_value_t = SolverChoice::Auto)]
    pub solver: SolverChoice,
    /// Axial stiffness EA (default 20).
    #[arg(long, allow_negative_numbers = true)]
    pub axial_stiffness: Option<f32>,
    /// Face stiffness (default 0.2).
    #[arg(long, allow_negative_numbers = true)]
    pub face_stiffness: Option<f32>,
    /// Fold (mountain/valley) crease stiffness (default 0.7).
    #[arg(long, allow_negative_numbers = true)]
    pub fold_stiffness: Option<f32>,
    /// Facet crease stiffness (default 0.7).
    #[arg(long, allow_negative_numbers = true)]
    pub facet_stiffness: Option<f32>,
    /// Damping ratio ζ (default 0.45).
    #[arg(long, allow_negative_numbers = true)]
    pub damping: Option<f32>,
    /// FOLD frame to read.
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// Whose rules mesh the pattern: delaunay (this project's: well-shaped triangles, holes)
    /// or app (Origami Simulator's, so that a file gives the app's own mesh).
    #[arg(long, value_enum, default_value_t = TriangulationArg::Delaunay)]
    pub triangulation: TriangulationArg,
    /// explicit: Origami Simulator's dynamics; implicit: Newton's method on the energy
    /// (stiff and rigid sheets in tens of iterations; with --solver gpu its conjugate
    /// gradients run on the GPU).
    #[arg(long, value_enum, default_value_t = Method::Explicit)]
    pub method: Method,
    /// Implicit: Newton iterations over all increments (default 1,000).
    #[arg(long)]
    pub max_iterations: Option<u32>,
    /// Implicit: fold along a dynamic path of backward-Euler steps of at most H model time
    /// units, then settle at the static equilibrium (default: the quasi-static continuation).
    #[arg(long)]
    pub time_step: Option<f64>,
    /// Implicit: ramp the file's loads (origami:vertices_force, origami:vertices_displacement)
    /// over N increments (default 1).
    #[arg(long)]
    pub load_steps: Option<u32>,
    /// Implicit: the linear solver of each Newton step: direct (sparse Cholesky; the
    /// default on the CPU) or cg (matrix-free block-Jacobi preconditioned conjugate
    /// gradients; what --solver gpu runs, on the GPU).
    #[arg(long, value_enum)]
    pub linear: Option<Linear>,
    /// Implicit: write the load–displacement curve, one JSON object per load increment.
    #[arg(long, value_name = "FILE.jsonl")]
    pub curve: Option<PathBuf>,
    /// CPU solver threads (default: every core; `origami sweep` runs each fold on one).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Self-contact: layers never pass through each other (a barrier between elements
    /// closer than the thickness; every step limited by continuous collision detection).
    /// Either method, and either explicit solver (`--solver cpu|gpu`).
    #[arg(long)]
    pub contact: bool,
    /// With --contact: the sheet thickness, in the input's length units (default 0.25 % of
    /// the pattern's radius; 0 turns contact off).
    #[arg(long, allow_negative_numbers = true, value_name = "X")]
    pub thickness: Option<f64>,
    /// With --contact on the GPU solver: where the contact pairs are searched (the same list
    /// either way). auto: in compute shaders, unless the adapter is a software one such as
    /// lavapipe, where the CPU's search is faster.
    #[arg(long, value_enum, default_value_t = PairSearchArg::Auto)]
    pub pair_search: PairSearchArg,
    /// With --contact, explicit: keep the last state of a run that stagnates (layers in
    /// contact hovering) or runs out of --max-steps instead of settling it to the static
    /// equilibrium by Newton's method from there (the default).
    #[arg(long)]
    pub no_settle: bool,
}

/// Where the GPU solver searches its contact pairs (`gpu_solver::PairSearch`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PairSearchArg {
    /// In compute shaders, unless the adapter is a software one.
    Auto,
    /// In compute shaders.
    Gpu,
    /// On the CPU, at positions read back.
    Cpu,
}

impl From<PairSearchArg> for gpu_solver::PairSearch {
    fn from(a: PairSearchArg) -> Self {
        match a {
            PairSearchArg::Auto => gpu_solver::PairSearch::Auto,
            PairSearchArg::Gpu => gpu_solver::PairSearch::Gpu,
            PairSearchArg::Cpu => gpu_solver::PairSearch::Cpu,
        }
    }
}

impl FoldArgs {
    /// The contact these options ask for, in model units (`scale`: the model's
    /// normalisation): `None` without `--contact` or with `--thickness 0`.
    pub fn contact_options(&self, scale: f64) -> Option<bar_hinge::contact::ContactOptions> {
        let o = bar_hinge::contact::ContactOptions::DEFAULT;
        match (self.contact, self.thickness) {
            (false, _) => None,
            (true, Some(0.0)) => None,
            (true, Some(h)) => Some(o.with_thickness(h * scale)),
            (true, None) => Some(o),
        }
    }

    /// The solver parameters these options give (defaults where not given).
    pub fn params(&self) -> Params {
        let mut p = Params::DEFAULT.with_fold_percent(self.percent);
        let given = [
            self.axial_stiffness,
            self.face_stiffness,
            self.fold_stiffness,
            self.facet_stiffness,
            self.damping,
        ];
        // In the order of Params::RANGES (fold percent last, set above).
        for (v, x) in p.values_mut().into_iter().zip(given) {
            if let Some(x) = x {
                *v = x;
            }
        }
        p
    }

    /// Refuses what no run could do (a bad number, an option of the other method), before
    /// any work: the fold command and each run of a sweep check this first.
    pub fn check(&self) -> Result<(), AppError> {
        self.check_values()?;
        if self.method == Method::Explicit
            && (self.curve.is_some() || self.load_steps.is_some() || self.time_step.is_some())
        {
            return Err(AppError::new(
                Exit::Usage,
                "--curve, --load-steps and --time-step belong to --method implicit",
            ));
        }
        if self.method == Method::Implicit
            && self.solver == SolverChoice::Gpu
            && self.linear == Some(Linear::Direct)
        {
            return Err(AppError::new(
                Exit::Usage,
                "--method implicit --solver gpu runs conjugate gradients on the GPU (the direct solve is CPU-only): drop --linear direct, or use --solver cpu",
            ));
        }
        if self.thickness.is_some() && !self.contact {
            return Err(AppError::new(
                Exit::Usage,
                "--thickness belongs to --contact",
            ));
        }
        if self.no_settle && (self.method == Method::Implicit || !self.contact) {
            return Err(AppError::new(
                Exit::Usage,
                "--no-settle belongs to --contact with the explicit method (only its runs are settled)",
            ));
        }
        if self.method == Method::Explicit && self.linear.is_some() {
            return Err(AppError::new(
                Exit::Usage,
                "--linear belongs to --method implicit",
            ));
        }
        Ok(())
    }

    /// The part of [`FoldArgs::check`] that looks at each value alone (a sweep names the
    /// manifest entry at fault with it).
    pub fn check_values(&self) -> Result<(), AppError> {
        self.run()?;
        self.params()
            .validate()
            .map_err(|e| AppError::input(format!("invalid parameter: {e}")))?;
        if let Some(h) = self.time_step {
            if !(h.is_finite() && h > 0.0) {
                return Err(AppError::new(
                    Exit::Usage,
                    format!("--time-step {h}: give a time step > 0"),
                ));
            }
        }
        if let Some(h) = self.thickness {
            if !(h.is_finite() && h >= 0.0) {
                return Err(AppError::new(
                    Exit::Usage,
                    format!("--thickness {h}: give a thickness >= 0 (0 turns contact off)"),
                ));
            }
        }
        if self.threads == Some(0) {
            return Err(AppError::new(Exit::Usage, "--threads 0: give 1 or more"));
        }
        Ok(())
    }

    fn run(&self) -> Result<Run, AppError> {
        if let Some(s) = self.max_seconds {
            if !(s.is_finite() && s >= 0.0) {
                return Err(AppError::new(
                    Exit::Usage,
                    format!("--max-seconds {s}: give a number of seconds >= 0"),
                ));
            }
        }
        Ok(match self.steps {
            Some(n) => Run::Steps(n),
            None => Run::UntilConverged {
                max_steps: self.max_steps,
                max_seconds: self.max_seconds,
            },
        })
    }
}

/// The implicit method's linear solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Linear {
    /// Sparse Cholesky, its symbolic analysis once per model.
    Direct,
    /// Preconditioned conjugate gradients to a relative residual of 1e-10.
    Cg,
}

/// How a render looks.
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// Colour by strain (blue → red at --strain-clip) instead of the paper's colours.
    #[arg(long)]
    pub strain: bool,
    /// Strain that maps to red, percent.
    #[arg(long, default_value_t = 5.0)]
    pub strain_clip: f32,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1024x768", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Camera.
    #[arg(long, value_enum, default_value_t = View::Iso)]
    pub view: View,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?} is not WIDTHxHEIGHT (e.g. 1024x768)"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("bad width in {s:?}"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height in {s:?}"))?;
    if w == 0 || h == 0 || w > 8192 || h > 8192 {
        return Err(format!("{s:?}: width and height must be 1 … 8192"));
    }
    Ok((w, h))
}

/// Runs a parsed command; returns the process exit code.
pub fn run(cli: Cli) -> Result<(), AppError> {
    match cli.command {
        Command::Info {
            input,
            json,
            frame,
            triangulation,
        } => info(input.as_deref(), json, frame, triangulation.into()),
        Command::Fold {
            input,
            fold,
            out,
            json,
            facets_as_join,
            stl_double_sided,
        } => {
            let options = ExportOptions {
                facets_as_join,
                stl_double_sided,
                ..ExportOptions::DEFAULT
            };
            fold_cmd(input.as_deref(), &fold, &out, &options, json)
        }
        Command::Render {
            input,
            fold,
            out,
            look,
        } => {
            let options = ExportOptions {
                strain: look.strain,
                strain_clip: look.strain_clip / 100.0,
                size: look.size,
                view: look.view,
                ..ExportOptions::DEFAULT
            };
            fold_cmd(input.as_deref(), &fold, &[out], &options, false)
        }
        Command::Animate {
            input,
            fold,
            anim,
            look,
            out,
            json,
        } => crate::animate::command(input.as_deref(), &fold, &anim, &look, &out, json),
        Command::Sweep {
            manifest,
            out,
            jobs,
            shard,
            resume,
            dry_run,
            merge,
        } => match (merge, manifest, out) {
            (Some(dir), _, _) => crate::sweep::merge(&dir),
            (None, Some(manifest), _) if dry_run => crate::sweep::dry_run(&manifest),
            (None, Some(manifest), Some(out)) => {
                if jobs == Some(0) {
                    return Err(AppError::new(Exit::Usage, "--jobs 0: give 1 or more"));
                }
                let o = crate::sweep::SweepOptions {
                    jobs: jobs.unwrap_or_else(crate::sweep::default_jobs),
                    shard,
                    resume,
                };
                crate::sweep::sweep(&manifest, &out, &o)
            }
            _ => Err(AppError::new(
                Exit::Usage,
                "origami sweep MANIFEST --out DIR, or origami sweep --merge DIR",
            )),
        },
        Command::View {
            input,
            screenshot_after,
            solver,
            triangulation,
            contact,
            thickness,
        } => {
            let contact = match (contact, thickness) {
                (false, None) => None,
                (false, Some(_)) => {
                    return Err(AppError::new(
                        Exit::Usage,
                        "--thickness belongs to --contact",
                    ))
                }
                (true, Some(h)) if !(h.is_finite() && h > 0.0) => {
                    return Err(AppError::new(
                        Exit::Usage,
                        format!("--thickness {h}: give a thickness > 0 (the window's box turns contact off)"),
                    ))
                }
                (true, h) => Some(h),
            };
            let shot = match screenshot_after.as_slice() {
                [] => None,
                [n, file] => Some((
                    n.parse::<u64>().map_err(|_| {
                        AppError::input(format!("--screenshot-after: {n:?} is not a frame count"))
                    })?,
                    PathBuf::from(file),
                )),
                _ => return Err(AppError::input("--screenshot-after takes N FILE")),
            };
            crate::window::run(input, shot, solver, triangulation.into(), contact)
        }
    }
}

fn info(
    input: Option<&Path>,
    json: bool,
    frame: usize,
    triangulation: crease_mesh::Triangulation,
) -> Result<(), AppError> {
    let l = app::load_with(input, frame, triangulation)?;
    let cp = &l.pattern;
    let r = &l.mesh.report;
    let counts = cp.count_by_assignment();
    let by: serde_json::Map<String, Value> = fold_io::Assignment::ALL
        .iter()
        .zip(counts)
        .filter(|(_, n)| *n > 0)
        .map(|(a, n)| (a.letter().to_string(), Value::from(n)))
        .collect();
    let (lo, hi) = cp.bounding_box().unwrap_or(([0.0; 3], [0.0; 3]));
    let warnings = l.warnings();
    // Fold stages: the most any edge names (stages are numbered 1 … K without gaps).
    let stages = cp
        .edge_fold_stage
        .iter()
        .flatten()
        .max()
        .copied()
        .unwrap_or(0);
    if json {
        let v = json!({
            "file": l.name,
            "vertices": cp.vertices.len(),
            "edges": cp.edges.len(),
            "edges_by_assignment": by,
            "faces": r.faces,
            "triangles": l.mesh.triangles.len(),
            "mesh_vertices": l.mesh.vertices.len(),
            "mesh_edges": l.mesh.edges.len(),
            "facet_creases_added": r.facet_creases_added,
            "vertices_merged": r.vertices_merged,
            "crossings_split": r.crossings_split,
            "t_junctions_split": r.t_junctions_split,
            "zero_length_edges_dropped": r.zero_length_edges_dropped,
            "duplicate_edges_dropped": r.duplicate_edges_dropped,
            "isolated_vertices_dropped": r.isolated_vertices_dropped,
            "holes": r.holes,
            "components": r.components,
            "cut_vertices_duplicated": r.cut_vertices_duplicated,
            "fold_stages": stages,
            "edges_off_paper": r.edges_off_paper,
            "min_triangle_angle_deg": r.min_triangle_angle_deg,
            "bbox": {"min": lo, "max": hi},
            "intersecting_pairs": app::mesh_intersecting_pairs(&l.mesh),
            "frames": frame,
            "warnings": warnings,
        });
        println!("{v}");
    } else {
        println!("{}", l.name);
        println!(
            "  vertices {}, edges {} ({}), faces given {}",
            cp.vertices.len(),
            cp.edges.len(),
            by.iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", "),
            cp.faces.len()
        );
        println!("  bbox min {:?} max {:?}", lo, hi);
        println!(
            "  mesh: {} vertices, {} edges, {} triangles from {} faces ({} holes, {} components)",
            l.mesh.vertices.len(),
            l.mesh.edges.len(),
            l.mesh.triangles.len(),
            r.faces,
            r.holes,
            r.components
        );
        println!("  cleanup: {} vertices merged, {} crossings and {} T-junctions split, {} zero-length and {} duplicate edges dropped, {} isolated vertices dropped",
            r.vertices_merged, r.crossings_split, r.t_junctions_split, r.zero_length_edges_dropped, r.duplicate_edges_dropped, r.isolated_vertices_dropped);
        println!(
            "  facet creases added {}, cut vertices duplicated {}, minimum triangle angle {:.2}°",
            r.facet_creases_added, r.cut_vertices_duplicated, r.min_triangle_angle_deg
        );
        if stages > 0 {
            println!("  fold stages: {stages} (origami animate --stages)");
        }
        for w in &warnings {
            println!("  warning: {w}");
        }
    }
    Ok(())
}

fn fold_cmd(
    input: Option<&Path>,
    args: &FoldArgs,
    outputs: &[PathBuf],
    options: &ExportOptions,
    json: bool,
) -> Result<(), AppError> {
    let v = fold(input, args, outputs, options, Console::Terminal)?;
    if json {
        println!("{v}");
    }
    Ok(())
}

/// Above this many nodes `origami fold` says before settling that it is settling (the
/// Newton iterations of `BoxPleatPyramid.fold`, 2,704 nodes, took about a minute).
const SETTLE_NOTE_NODES: usize = 1000;

/// Why an explicit run stopped short of converging, as its warning says it (`None` when it
/// converged or took the steps asked for). With contact, a stagnated run says what usually
/// causes it: layers pressed together keep jittering in the explicit step (the barrier is
/// far stiffer than its time step can integrate; BENCHMARKS.md, "Contact"), which the
/// implicit method does not. (Such a run, like one out of steps, is settled by Newton's
/// method unless `--no-settle`: this warning is for a kept explicit state.)
fn stop_warning(reason: StopReason, contact: bool) -> Option<String> {
    match reason {
        StopReason::Stagnated if contact => Some(
            "stopped improving (stagnated): with --contact, layers pressed together keep a small jitter in the explicit step; `--method implicit` folds to a static equilibrium with contact".to_string(),
        ),
        StopReason::Stagnated => Some("stopped improving (stagnated)".to_string()),
        StopReason::MaxSteps => {
            Some("ran out of steps (raise --max-steps, or raise the damping)".to_string())
        }
        StopReason::MaxSeconds => Some("ran out of time (raise --max-seconds)".to_string()),
        StopReason::Converged | StopReason::Steps => None,
    }
}

/// Where a fold's notes, warnings and progress go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Console {
    /// stderr (and a progress bar when stderr is a terminal): `origami fold`.
    Terminal,
    /// Nowhere: the warnings are in the returned object (a run of `origami sweep`).
    Quiet,
}

/// Folds `input` as `origami fold` does: checks, loads, solves, writes `outputs`, and returns
/// the object `--json` prints.
pub fn fold(
    input: Option<&Path>,
    args: &FoldArgs,
    outputs: &[PathBuf],
    options: &ExportOptions,
    console: Console,
) -> Result<Value, AppError> {
    let loud = console == Console::Terminal;
    // Check the outputs' formats and the arguments before any work.
    for f in outputs {
        export::check_format(f)?;
    }
    args.check()?;
    let run = args.run()?;
    let params = args.params();
    let l = app::load_with(input, args.frame, args.triangulation.into())?;
    let model = l.model()?;
    let contact_options = args.contact_options(model.scale);
    let contact = contact_options.is_some();
    let mut warnings = l.warnings();
    if let Some(w) = contact_options.and_then(|c| app::folded_rest_warning(&l.name, &model, &c)) {
        if loud {
            eprintln!("origami: warning: {w}");
        }
        warnings.push(w);
    }
    let (mut backend, report, implicit) = match args.method {
        Method::Implicit => {
            let (b, r, i) = implicit_run(args, &l, model, params, run)?;
            warnings.extend(i.warnings.iter().cloned());
            for n in i.notes.iter().filter(|_| loud) {
                eprintln!("origami: note: {n}");
            }
            (b, r, Some(i))
        }
        Method::Explicit => {
            let (mut backend, note) = explicit_backend(args, model, params, &l.name)?;
            if let Some(t) = args.threads {
                backend = backend.with_threads(t);
            }
            if let Some(note) = note.filter(|_| loud) {
                eprintln!("origami: {note}");
            }
            let bar = progress_bar(&run).filter(|_| loud);
            let report = app::drive(backend.solver_mut(), run, 1000, &mut |done, total| {
                if let Some(b) = &bar {
                    b.set_length(total);
                    b.set_position(done);
                }
            })
            .map_err(|e| app::solver_error(&l.name, e))?;
            if let Some(b) = bar {
                b.finish_and_clear();
            }
            (backend, report, None)
        }
    };
    // An explicit run with contact that hovers, or runs out of steps (the crane creeps on
    // for 372,000), is settled to its static equilibrium; one out of time is not (settling
    // would overrun the time asked for).
    let settled = match contact_options {
        Some(c)
            if implicit.is_none()
                && matches!(
                    report.stop_reason,
                    StopReason::Stagnated | StopReason::MaxSteps
                )
                && !args.no_settle =>
        {
            let how = match report.stop_reason {
                StopReason::Stagnated => {
                    format!(
                        "stagnated after {} steps (layers in contact jitter)",
                        report.steps
                    )
                }
                _ => format!("ran out of its {} steps", report.steps),
            };
            // A large model's Newton iterations take a while: say what is going on.
            if loud && backend.solver().model().nodes() > SETTLE_NOTE_NODES {
                eprintln!(
                    "origami: note: {}: the explicit run {how}; settling it by Newton's method (at most {} iterations; --no-settle skips this)",
                    l.name,
                    bar_hinge::SETTLE_ITERATIONS
                );
            }
            let s = app::settle_explicit(backend.solver_mut(), Some(c))
                .map_err(|e| app::solver_error(&l.name, e))?;
            if s.converged && loud {
                eprintln!(
                    "origami: note: {}: the explicit run {how}; settled to the static equilibrium from there in {} Newton iterations ({:.2} s)",
                    l.name, s.iterations, s.seconds
                );
            }
            Some(s)
        }
        _ => None,
    };
    let settled_ok = settled.as_ref().is_some_and(|s| s.converged);
    for w in implicit.iter().flat_map(|i| &i.warnings).filter(|_| loud) {
        eprintln!("origami: warning: {w}");
    }
    let why = match (&implicit, &settled) {
        (Some(_), _) => None,
        (None, Some(s)) if s.converged => None,
        (None, Some(s)) => stop_warning(report.stop_reason, contact).map(|w| {
            format!(
                "{w} (settling by Newton's method from there did not converge in {} iterations, relative residual {:.2e}: the explicit run's state is kept)",
                s.iterations, s.residual
            )
        }),
        (None, None) => stop_warning(report.stop_reason, contact),
    };
    if let Some(why) = why {
        let w = format!(
            "{}: not converged after {} steps: {why}",
            l.name, report.steps
        );
        if loud {
            eprintln!("origami: warning: {w}");
        }
        warnings.push(w);
    }
    let solver = backend.solver();
    let err = |e| app::solver_error(&l.name, e);
    let state = solver.read_state().map_err(err)?;
    let model = solver.model();
    let strain = metrics::node_strain(model, &state.pos);
    for f in outputs {
        export::write(f, &l, model, &state, &strain, options)?;
    }
    let mut v = json!({
        "file": l.name,
        "vertices": l.mesh.vertices.len(),
        "edges": l.mesh.edges.len(),
        "faces": l.mesh.report.faces,
        "triangles": l.mesh.triangles.len(),
        "beams": model.bars.len(),
        "creases": model.creases.len(),
        "steps": report.steps,
        "converged": report.converged || settled_ok,
        "stop_reason": if settled_ok { "settled" } else { report.stop_reason.as_str() },
        "solver": backend.name(),
        "dt": solver.dt(),
        "seconds": report.seconds,
        "steps_per_second": if report.seconds > 0.0 { report.steps as f64 / report.seconds } else { 0.0 },
        "global_error_percent": metrics::mean_percent(&strain),
        "max_strain": strain.iter().copied().fold(0.0f32, f32::max),
        "fold_angle_rms_error_deg": metrics::fold_angle_rms_error_deg(model, &state.theta, params.fold_percent),
        "kinetic_energy": metrics::kinetic_energy(&state.vel),
        "warnings": warnings,
        "method": match args.method { Method::Explicit => "explicit", Method::Implicit => "implicit" },
    });
    if let Backend::Cpu(s) = &backend {
        v["kernels"] = json!(s.kernels().name());
    }
    if let Some(s) = &settled {
        v["settle_converged"] = json!(s.converged);
        v["settle_iterations"] = json!(s.iterations);
        v["settle_residual"] = json!(s.residual);
        v["settle_seconds"] = json!(s.seconds);
        v["fold_angle_rms_error_deg_before_settle"] = json!(s.rms_before);
    }
    if let Some(i) = &implicit {
        v["iterations"] = json!(i.iterations);
        v["increments"] = json!(i.increments);
        v["linear_iterations"] = json!(i.linear_iterations);
        v["residual"] = json!(i.residual);
        v["line_search_cuts"] = json!(i.line_search_cuts);
        v["energy"] = json!(i.energy);
    }
    if let Some(c) = contact_options {
        let s = model.scale;
        v["thickness"] = json!(c.thickness / s);
        if let Some(i) = &implicit {
            v["contact_pairs"] = json!(i.contact_pairs);
            v["min_distance"] = json!(if i.min_distance.is_finite() {
                Some(i.min_distance / s)
            } else {
                None
            });
            v["contact_limited_steps"] = json!(i.contact_limited_steps);
        } else {
            let x: Vec<[f64; 3]> = state.pos.iter().map(|p| p.as_dvec3().to_array()).collect();
            let c = bar_hinge::contact::Contact::new(
                model,
                bar_hinge::contact::Contact::barrier_of(&c, params.fold_stiffness as f64),
            );
            let pairs = c.pairs(&x, None, c.barrier.thickness);
            let d = c.min_distance(&x, &pairs);
            v["contact_pairs"] = json!(pairs.len());
            v["min_distance"] = json!(if d.is_finite() { Some(d / s) } else { None });
            v["pair_search"] = json!(match backend.gpu() {
                Some(g) if g.pair_search_on_gpu() => "gpu",
                _ => "cpu",
            });
        }
    }
    v["intersecting_pairs"] = json!(crate::app::intersecting_pairs(model, &state.pos));
    Ok(v)
}

/// The explicit solver these options ask for ([`Backend::new`]), with contact when
/// `--contact` asks for it (on either solver).
pub fn explicit_backend(
    args: &FoldArgs,
    model: bar_hinge::Model,
    params: Params,
    name: &str,
) -> Result<(Backend, Option<String>), AppError> {
    let contact = args.contact_options(model.scale);
    let (mut backend, note) = Backend::new(args.solver, model, params, name)?;
    if let Backend::Gpu(s, _) = &mut backend {
        s.set_pair_search(args.pair_search.into());
    }
    backend.set_contact(contact, name)?;
    Ok((backend, note))
}

/// The implicit solver these options ask for, with the file's loads.
pub fn implicit_solver(
    args: &FoldArgs,
    l: &app::Loaded,
    model: bar_hinge::Model,
    params: Params,
) -> Result<bar_hinge::ImplicitSolver, AppError> {
    let mut o = bar_hinge::ImplicitOptions::DEFAULT.with_time_step(args.time_step);
    if let Some(n) = args.max_iterations {
        o = o.with_max_iterations(n.max(1));
    }
    if let Some(n) = args.load_steps {
        o = o.with_load_steps(n);
    }
    if args.linear == Some(Linear::Cg) {
        o = o.with_linear(bar_hinge::LinearSolver::CG);
    }
    o = o.with_contact(args.contact_options(model.scale));
    let loads = bar_hinge::Loads::of_mesh(&l.mesh, &model);
    let err = |e| app::solver_error(&l.name, e);
    let s = bar_hinge::ImplicitSolver::new(model, params, o)
        .map_err(err)?
        .with_loads(loads)
        .map_err(err)?;
    if args.solver != SolverChoice::Gpu {
        // Auto stays on the CPU: its sparse Cholesky beats conjugate gradients anywhere
        // measured (BENCHMARKS.md).
        return Ok(s);
    }
    let gpu_error = |e| crate::backend::gpu_error(&l.name, e);
    let ctx = gpu_solver::GpuContext::new().map_err(gpu_error)?;
    let cg = gpu_solver::GpuCg::new(&ctx.device, &ctx.queue).map_err(gpu_error)?;
    Ok(s.with_cg_backend(ctx.info.name.clone(), cg.into_backend()))
}

fn implicit_run(
    args: &FoldArgs,
    l: &app::Loaded,
    model: bar_hinge::Model,
    params: Params,
    run: Run,
) -> Result<(Backend, app::RunReport, bar_hinge::ImplicitReport), AppError> {
    let scale = model.scale;
    let err = |e| app::solver_error(&l.name, e);
    let t0 = std::time::Instant::now();
    let mut s = implicit_solver(args, l, model, params)?;
    if let Run::Steps(n) = run {
        // A fixed count: that many Newton iterations at the target, no continuation.
        s.advance(n).map_err(err)?;
    } else {
        s.solve().map_err(err)?;
    }
    let seconds = t0.elapsed().as_secs_f64();
    let mut r = s.report().clone();
    if let Run::Steps(_) = run {
        // `advance` stops early at equilibrium: the iterations it took, not the cap.
        r.iterations = s.steps();
    }
    if let Some(path) = &args.curve {
        let mut text = String::new();
        for c in &r.curve {
            text.push_str(
                &json!({
                    "load_factor": c.load_factor,
                    "energy": c.energy,
                    "displacement": c.displacement / scale,
                    "reaction": c.reaction,
                })
                .to_string(),
            );
            text.push('\n');
        }
        if r.curve.is_empty() {
            r.warnings.push(format!(
                "{}: the file has no loads (origami:vertices_force, origami:vertices_displacement): {} is empty",
                l.name,
                path.display()
            ));
        }
        std::fs::write(path, text)
            .map_err(|e| AppError::input(format!("{}: cannot write: {e}", path.display())))?;
    }
    let report = app::RunReport {
        steps: r.iterations,
        converged: r.converged,
        stop_reason: if matches!(run, Run::Steps(_)) {
            StopReason::Steps
        } else if r.converged {
            StopReason::Converged
        } else {
            StopReason::MaxSteps
        },
        seconds,
    };
    Ok((Backend::Implicit(Box::new(s)), report, r))
}

fn progress_bar(run: &Run) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let total = match run {
        Run::Steps(n) => *n,
        Run::UntilConverged { max_steps, .. } => *max_steps,
    };
    let b = indicatif::ProgressBar::new(total);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} {pos}/{len} steps {per_sec} [{elapsed_precise}]",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stagnated_contact_run_points_to_the_implicit_method() {
        let with = stop_warning(StopReason::Stagnated, true).unwrap();
        assert!(with.contains("stagnated") && with.contains("--method implicit"));
        let without = stop_warning(StopReason::Stagnated, false).unwrap();
        assert!(without.contains("stagnated") && !without.contains("--method implicit"));
        // Only stagnation gets the hint; a finished run has no warning either way.
        for contact in [false, true] {
            assert_eq!(stop_warning(StopReason::Converged, contact), None);
            assert_eq!(stop_warning(StopReason::Steps, contact), None);
            assert!(!stop_warning(StopReason::MaxSteps, contact)
                .unwrap()
                .contains("--method implicit"));
        }
    }
}
