//! # viewer: the `origami` binary
//!
//! The last stage, where the others meet: a headless command line for batch work and a
//! minimal interactive window. Subcommands (their flags are stable: scripts call them):
//!
//! * `origami info [INPUT] [--json]`: counts, bounding box, minimum triangle angle, fold stages,
//!   warnings.
//! * `origami fold [INPUT] [--percent P] [--steps N | --until-converged [--max-steps N]]
//!   [--solver auto|gpu|cpu] [stiffness and damping flags] [--frame K] [--out FILE]... [--json]`:
//!   fold and write `.fold`, `.svg`, `.obj`, `.stl` or `.png` by extension. `auto` takes a
//!   hardware GPU, and the CPU solver where the only adapter is a software one, where there
//!   is none, or where the model does not fit the GPU's buffers ([`backend::SolverChoice`]).
//! * `origami render [INPUT] --out image.png [fold flags] [--strain] [--size WxH]
//!   [--view front|back|iso|top]`: an offscreen wgpu render, no window needed.
//! * `origami animate [INPUT] --out FILE... [--frames N] [--from P --to Q] [--stages]
//!   [--steps-per-frame S]`: a fold recorded frame by frame, the state carried over, as
//!   multi-frame FOLD, GIF, glTF binary or PNG frames ([`animate`]).
//! * `origami sweep MANIFEST --out DIR [--jobs N] [--shard K/N] [--resume]`, `--dry-run` and
//!   `origami sweep --merge DIR`: many folds (the manifest's inputs × a grid of fold options)
//!   in this process, N at a time, or one shard of them for a scheduler's array job, into
//!   `DIR/results.jsonl` and `results.csv` ([`sweep`]).
//! * `origami view [INPUT] [--solver auto|gpu|cpu] [--screenshot-after N FILE]`: the window.
//!
//! With no INPUT, every subcommand uses the embedded 6×6 Miura-ori. Errors are one line on
//! stderr and a non-zero exit ([`app::Exit`]): 1 bad input, 2 bad usage, 3 the simulation
//! diverged, 4 no GPU adapter (or a GPU failure); never a panic.
//!
//! Modules: [`animate`] (frames, sequences and their writers), [`app`] (loading, driving a run, the folded result), [`backend`] (which solver),
//! [`export`] (writing results by extension, for the CLI and the window), [`render`] (camera
//! and drawing), [`cli`], [`stages`] (fold stages as crease targets), [`sweep`] (manifests,
//! runs, results), [`window`].
//!
//! On `wasm32` (the web page, `viewer/web`) the library builds without the command line,
//! sweeps, `animate`'s command and the winit window: what remains is loading ([`app::load_text`]
//! for a pattern given as text), the solvers' backend, exports to bytes, the renderer and
//! camera, fold stages, the animation writers (multi-frame FOLD, glTF, GIF), and the
//! window's panels and model ([`window::controls`],
//! [`window::scene`]), which the page shares with the desktop window.

pub mod animate;
pub mod app;
pub mod backend;
#[cfg(not(target_arch = "wasm32"))]
pub mod cli;
pub mod export;
pub mod render;
pub mod stages;
#[cfg(not(target_arch = "wasm32"))]
pub mod sweep;
pub mod window;

#[cfg(not(target_arch = "wasm32"))]
use clap::Parser;

/// Parses the arguments, runs, prints any error as one line, and returns the exit code.
#[cfg(not(target_arch = "wasm32"))]
pub fn main_with_args<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let runtime_dir = quiet_missing_runtime_dir();
    let code = run_with_args(args);
    if let Some(dir) = runtime_dir {
        let _ = std::fs::remove_dir_all(dir);
    }
    code
}

#[cfg(not(target_arch = "wasm32"))]
fn run_with_args<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    std::panic::set_hook(Box::new(|info| {
        eprintln!("origami: internal error (please report it): {info}");
    }));
    let cli = match cli::Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() {
                app::Exit::Usage
            } else {
                app::Exit::Ok
            };
            let _ = e.print();
            return code.code();
        }
    };
    match std::panic::catch_unwind(|| cli::run(cli)) {
        Ok(Ok(())) => app::Exit::Ok.code(),
        Ok(Err(e)) => {
            eprintln!("origami: error: {}", e.message);
            e.code.code()
        }
        Err(_) => app::Exit::Internal.code(),
    }
}

/// Without `XDG_RUNTIME_DIR` (a bare container or CI shell), the Wayland client library that
/// Vulkan drivers probe prints "error: XDG_RUNTIME_DIR is invalid or not set" on every run, even
/// headless ones that succeed. Give the process a private one (mode 0700, as the spec asks)
/// before any thread starts; it is removed at exit.
#[cfg(not(target_arch = "wasm32"))]
fn quiet_missing_runtime_dir() -> Option<std::path::PathBuf> {
    #[cfg(all(unix, not(target_os = "macos")))]
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("origami-runtime-{}", std::process::id()));
        if std::fs::create_dir_all(&dir).is_ok()
            && std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).is_ok()
        {
            // Single-threaded here: main_with_args runs this first.
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
            return Some(dir);
        }
    }
    None
}
