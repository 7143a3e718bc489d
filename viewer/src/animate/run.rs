//! `origami animate`'s command and its drivers: recording a sequence and writing it.

use super::{fold_frames, gif, glb, Animation, OutputKind, Stages};
use crate::app::{self, AppError, Exit, Loaded, Run};
use crate::backend::{Backend, Method};
use crate::cli::{Console, FoldArgs, RenderArgs};
use crate::render::{self, Camera, Offscreen, Scene};
use bar_hinge::metrics;
use clap::Args;
use serde_json::json;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// How to animate.
#[derive(Args, Debug, Clone)]
pub struct AnimateArgs {
    /// Frames, the first and the last included (at least 1).
    #[arg(long, default_value_t = 60)]
    pub frames: usize,
    /// Fold percent of the first frame (0: flat).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub from: f32,
    /// Fold percent of the last frame (default: --percent, which defaults to 100).
    #[arg(long, allow_negative_numbers = true)]
    pub to: Option<f32>,
    /// Through the file's fold stages (origami:edges_foldStage, data-stage): stage 1, then 2,
    /// …, all at the --to percent, instead of --from → --to.
    #[arg(long)]
    pub stages: bool,
    /// Take this many steps per frame (Newton iterations with --method implicit) instead of
    /// stepping each frame to convergence.
    #[arg(long)]
    pub steps_per_frame: Option<u64>,
    /// Frames per second of the .gif and .glb.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
}

/// Steps the frames of `a` on the solver `fold` asks for (see the module doc).
pub fn record(
    l: &Loaded,
    fold: &FoldArgs,
    a: &AnimateArgs,
    console: Console,
) -> Result<Animation, AppError> {
    if a.frames == 0 {
        return Err(AppError::new(Exit::Usage, "--frames 0: give 1 or more"));
    }
    if fold.steps.is_some() {
        return Err(AppError::new(
            Exit::Usage,
            "--steps does not apply to animate: use --steps-per-frame N",
        ));
    }
    if fold.no_settle {
        return Err(AppError::new(
            Exit::Usage,
            "--no-settle does not apply to animate: its frames are the run's own states, never settled",
        ));
    }
    if !(a.fps.is_finite() && a.fps > 0.0 && a.fps <= 100.0) {
        return Err(AppError::new(
            Exit::Usage,
            format!("--fps {}: give 0 < fps <= 100", a.fps),
        ));
    }
    fold.check()?;
    let to = a.to.unwrap_or(fold.percent);
    for (name, p) in [("--from", a.from), ("--to", to)] {
        if !(p.is_finite() && (-100.0..=100.0).contains(&p)) {
            return Err(AppError::new(
                Exit::Usage,
                format!("{name} {p}: give a fold percent from -100 to 100"),
            ));
        }
    }
    let model = l.model()?;
    let schedule = if a.stages {
        Some(Stages::of(l, &model)?)
    } else {
        None
    };
    let full = model.crease_target.clone();
    let n = a.frames;
    let t = |i: usize| {
        if n == 1 {
            1.0
        } else {
            i as f64 / (n - 1) as f64
        }
    };
    let percent_of = |i: usize| match schedule {
        Some(_) => to,
        None => (a.from as f64 + (to - a.from) as f64 * t(i)) as f32,
    };
    // `fold.check()` validated the parameters; the percents are checked above.
    let mut params = fold.params().with_fold_percent(percent_of(0));
    let base = model.clone();
    let folded_rest = fold
        .contact_options(model.scale)
        .and_then(|c| crate::app::folded_rest_warning(&l.name, &model, &c));
    if let Some(w) = folded_rest.filter(|_| console == Console::Terminal) {
        eprintln!("origami: warning: {w}");
    }
    let mut backend = match fold.method {
        Method::Implicit => Backend::Implicit(Box::new(crate::cli::implicit_solver(
            fold, l, model, params,
        )?)),
        Method::Explicit => {
            let (b, note) = crate::cli::explicit_backend(fold, model, params, &l.name)?;
            if let Some(note) = note.filter(|_| console == Console::Terminal) {
                eprintln!("origami: {note}");
            }
            match fold.threads {
                Some(t) => b.with_threads(t),
                None => b,
            }
        }
    };
    let solver_name = backend.name();
    let run = match a.steps_per_frame {
        Some(s) => Run::Steps(s),
        None => Run::UntilConverged {
            max_steps: fold.max_steps,
            max_seconds: fold.max_seconds,
        },
    };
    let bar = progress(n, console);
    let mut out = Animation {
        model: base,
        states: Vec::with_capacity(n),
        percents: Vec::with_capacity(n),
        stage_positions: schedule.as_ref().map(|_| Vec::with_capacity(n)),
        steps: Vec::with_capacity(n),
        converged: Vec::with_capacity(n),
        seconds: 0.0,
        solver: solver_name,
    };
    for i in 0..n {
        let s = backend.solver_mut();
        let frame_err = |e| {
            let mut e = app::solver_error(&l.name, e);
            e.message = format!("frame {i}: {}", e.message);
            e
        };
        params = params.with_fold_percent(percent_of(i));
        s.set_params(params).map_err(frame_err)?;
        if let (Some(sch), Some(pos)) = (&schedule, out.stage_positions.as_mut()) {
            let at = sch.count() as f64 * t(i);
            s.set_crease_targets(&sch.targets(&full, at))
                .map_err(frame_err)?;
            pos.push(at);
        }
        let r = app::drive(s, run, 1000, &mut |_, _| {}).map_err(frame_err)?;
        out.seconds += r.seconds;
        out.steps.push(r.steps);
        out.converged.push(r.converged);
        out.percents.push(params.fold_percent);
        out.states.push(s.read_state().map_err(frame_err)?);
        if let Some(b) = &bar {
            b.inc(1);
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(out)
}

fn progress(n: usize, console: Console) -> Option<indicatif::ProgressBar> {
    if console != Console::Terminal || !std::io::stderr().is_terminal() {
        return None;
    }
    let b = indicatif::ProgressBar::new(n as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} frame {pos}/{len} [{elapsed_precise}]")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(b)
}

/// Seconds spent on each part of writing the outputs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WriteTimes {
    /// Rendering images (GIF, PNG frames).
    pub render: f64,
    /// Encoding and writing files.
    pub encode: f64,
}

/// Writes every output of the animation; images are seen by `camera`, or by one fitted to
/// every frame for `look.view` when `None`.
pub fn write(
    l: &Loaded,
    anim: &Animation,
    outputs: &[PathBuf],
    look: &RenderArgs,
    fps: f64,
    camera: Option<&Camera>,
) -> Result<WriteTimes, AppError> {
    let mut times = WriteTimes::default();
    let mut frames_rgba: Option<Vec<Vec<u8>>> = None;
    for path in outputs {
        let kind = OutputKind::of(path)?;
        let fail =
            |e: std::io::Error| AppError::input(format!("{}: cannot write: {e}", path.display()));
        match kind {
            OutputKind::Fold => {
                let t0 = std::time::Instant::now();
                let text = fold_frames::write(l, anim);
                std::fs::write(path, text).map_err(fail)?;
                times.encode += t0.elapsed().as_secs_f64();
            }
            OutputKind::Glb => {
                let t0 = std::time::Instant::now();
                let bytes = glb::write(l, anim, fps)
                    .map_err(|e| AppError::input(format!("{}: {e}", path.display())))?;
                std::fs::write(path, bytes).map_err(fail)?;
                times.encode += t0.elapsed().as_secs_f64();
            }
            OutputKind::Gif | OutputKind::PngFolder => {
                if frames_rgba.is_none() {
                    let t0 = std::time::Instant::now();
                    frames_rgba = Some(
                        render_frames(anim, &l.mesh.triangles, look, camera).map_err(|e| {
                            AppError::new(
                                Exit::Gpu,
                                format!("{}: cannot render: {e}", path.display()),
                            )
                        })?,
                    );
                    times.render += t0.elapsed().as_secs_f64();
                }
                let images = frames_rgba.as_deref().unwrap_or_default();
                let t0 = std::time::Instant::now();
                if kind == OutputKind::Gif {
                    let bytes = gif::encode(images, look.size, fps)
                        .map_err(|e| AppError::input(format!("{}: {e}", path.display())))?;
                    std::fs::write(path, bytes).map_err(fail)?;
                } else {
                    std::fs::create_dir_all(path).map_err(fail)?;
                    for (i, img) in images.iter().enumerate() {
                        let png = render::encode_png(img, look.size)
                            .map_err(|e| AppError::input(format!("{}: {e}", path.display())))?;
                        std::fs::write(path.join(format!("frame-{i:04}.png")), png)
                            .map_err(fail)?;
                    }
                }
                times.encode += t0.elapsed().as_secs_f64();
            }
        }
    }
    Ok(times)
}

/// Every frame rendered with one camera, fitted to all frames together (the model does not
/// jump about as it folds).
fn render_frames(
    anim: &Animation,
    triangles: &[[usize; 3]],
    look: &RenderArgs,
    camera: Option<&Camera>,
) -> Result<Vec<Vec<u8>>, render::RenderError> {
    let cam = match camera {
        Some(c) => *c,
        None => {
            let all: Vec<[f32; 3]> = anim
                .states
                .iter()
                .flat_map(|s| s.pos.iter().map(|p| p.to_array()))
                .collect();
            let mut c = Camera::for_view(look.view, &all);
            c.fit(&all, look.size.0 as f32 / look.size.1 as f32);
            c
        }
    };
    let mut r = Offscreen::new()?;
    anim.states
        .iter()
        .map(|s| {
            let positions: Vec<[f32; 3]> = s.pos.iter().map(|p| p.to_array()).collect();
            let strain = metrics::node_strain(&anim.model, &s.pos);
            let colors = render::vertex_colors(look.strain, &strain, look.strain_clip / 100.0);
            r.render(
                &Scene {
                    positions: &positions,
                    triangles,
                    colors: colors.as_deref(),
                    view: look.view,
                    size: look.size,
                },
                &cam,
            )
        })
        .collect()
}

/// `origami animate`: records, writes, and prints a summary (`--json`: one object).
pub fn command(
    input: Option<&Path>,
    fold: &FoldArgs,
    a: &AnimateArgs,
    look: &RenderArgs,
    outputs: &[PathBuf],
    json: bool,
) -> Result<(), AppError> {
    if outputs.is_empty() {
        return Err(AppError::new(
            Exit::Usage,
            "give at least one --out (.fold, .gif, .glb, or a folder ending in /)",
        ));
    }
    for o in outputs {
        OutputKind::of(o)?;
    }
    let l = app::load_with(input, fold.frame, fold.triangulation.into())?;
    let anim = record(&l, fold, a, Console::Terminal)?;
    let times = write(&l, &anim, outputs, look, a.fps, None)?;
    let steps: u64 = anim.steps.iter().sum();
    let unconverged: Vec<usize> = (0..anim.converged.len())
        .filter(|&i| !anim.converged[i])
        .collect();
    if !unconverged.is_empty() {
        eprintln!(
            "origami: warning: {}: {} of {} frames did not converge (frames {:?}…): raise --max-steps or give --steps-per-frame",
            l.name,
            unconverged.len(),
            anim.converged.len(),
            &unconverged[..unconverged.len().min(10)]
        );
    }
    if json {
        let v = json!({
            "file": l.name,
            "frames": anim.states.len(),
            "vertices": l.mesh.vertices.len(),
            "triangles": l.mesh.triangles.len(),
            "steps": steps,
            "steps_per_frame": anim.steps,
            "converged": unconverged.is_empty(),
            "percents": anim.percents,
            "stage_positions": anim.stage_positions,
            "solver": anim.solver,
            "seconds": anim.seconds,
            "render_seconds": times.render,
            "encode_seconds": times.encode,
            "outputs": outputs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        });
        println!("{v}");
    }
    Ok(())
}
