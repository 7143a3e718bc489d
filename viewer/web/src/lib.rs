//! # origami-web: the viewer in a web browser
//!
//! The same crates as the desktop window (fold-io, crease-mesh, bar-hinge, gpu-solver and the
//! viewer's panels, camera and renderer), built for `wasm32-unknown-unknown` and run by
//! eframe's web runner on a `<canvas>`: wgpu draws on WebGPU where the browser gives an
//! adapter, on WebGL2 otherwise. `viewer/web/build.sh DIR` builds the static site (see the
//! README's "In a web browser").
//!
//! * The page starts folding the bundled 6×6 Miura-ori as soon as it loads.
//! * Solvers: the CPU solver on the page's one thread (no rayon threads in the browser: its
//!   pool falls back to the calling thread, the same bits), the implicit solver, and the GPU
//!   solver on WebGPU ([`page::SolverKind`]); a model the GPU cannot take, or a WebGL2-only
//!   browser, folds on the CPU with a note in the page and a `console.info`.
//! * Files: drop a `.fold` or `.svg` on the page, the "Open…" file picker, the examples
//!   menu; exports (FOLD, OBJ, STL, PNG) and recordings (GIF, glTF with a morph target per
//!   frame, multi-frame FOLD) are downloaded.
//! * For scripts and tests, `index.html` puts two functions on `window`:
//!   `origamiStatus()` returns `{nodes, steps, global_error_percent, solver, backend}`
//!   (`backend`: `webgpu`, `webgl2` or `cpu`, where the solver runs) and
//!   `origamiLoad(text, name)` loads a FOLD or SVG given as text (by `name`'s extension);
//!   `origamiExport(what)` does what the panel's buttons do: downloads the folded state
//!   (`fold`, `obj`, `stl`, `png`), or starts recording a state per frame (`record:gif`,
//!   `record:glb`, `record:fold`) and stops and downloads it (`record:stop`).
//!
//! Only the entry points are wasm32-only; the rest builds natively too (`cargo check` and the
//! unit tests of the page's logic run without a browser).

pub mod examples;
pub mod page;
#[cfg(target_arch = "wasm32")]
mod web;
#[cfg(target_arch = "wasm32")]
pub use web::{download, pick_file};

/// Outside the browser (the page's logic in native tests): writes the export into the current
/// directory.
#[cfg(not(target_arch = "wasm32"))]
pub fn download(name: &str, bytes: &[u8]) {
    if let Err(e) = std::fs::write(name, bytes) {
        page::info(&format!("origami: {name}: {e}"));
    }
}

/// Outside the browser there is no file picker: says so.
#[cfg(not(target_arch = "wasm32"))]
pub fn pick_file() {
    page::info("origami: the file picker is the browser's; pass a file to `origami view`");
}

use std::cell::RefCell;

/// What `origamiStatus()` reports, updated every frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Status {
    /// Nodes of the model folding.
    pub nodes: usize,
    /// Solver steps (Newton iterations for the implicit solver) since it was loaded.
    pub steps: u64,
    /// Mean strain over the nodes, per cent (Origami Simulator's "global error").
    pub global_error_percent: f64,
    /// `cpu`, `gpu` or `implicit`.
    pub solver: String,
    /// Where the solver runs: `webgpu`, `webgl2` (never: WebGL2 has no compute) or `cpu`.
    pub backend: String,
    /// The pattern's name.
    pub name: String,
    /// The last error or note shown in the page (empty: none).
    pub message: String,
}

thread_local! {
    /// Patterns handed over by `origamiLoad`, a drop or the file picker (text, name), or why
    /// one could not be read, for the next frame.
    pub(crate) static INBOX: RefCell<Vec<Result<(String, String), String>>> =
        const { RefCell::new(Vec::new()) };
    /// Exports asked for by `origamiExport` (`fold`, `obj`, `stl`, `png`), for the next frame.
    pub(crate) static EXPORTS: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
    /// The status of the last frame.
    pub(crate) static STATUS: RefCell<Status> = RefCell::new(Status::default());
}

/// Queues a pattern given as text for the page to load at its next frame.
pub fn queue_load(text: String, name: String) {
    INBOX.with(|i| i.borrow_mut().push(Ok((text, name))));
}

/// Queues an export (`fold`, `obj`, `stl`, `png`, `record:gif`, `record:glb`, `record:fold`,
/// `record:stop`): carried out at the next frame, as the panel's buttons do.
pub fn queue_export(ext: String) {
    EXPORTS.with(|e| e.borrow_mut().push(ext));
}

/// Reads a file dropped on the page (asynchronously in the browser) into the inbox.
pub fn read_dropped(f: egui::DroppedFileHandle) {
    let name = f
        .path()
        .file_name()
        .map_or("dropped file".into(), |n| n.to_string_lossy().into_owned());
    let take = move |bytes: Result<Vec<u8>, String>| {
        let item = match bytes {
            Ok(b) => String::from_utf8(b)
                .map(|t| (t, name.clone()))
                .map_err(|_| format!("{name}: not a text file (FOLD or SVG)")),
            Err(e) => Err(format!("{name}: {e}")),
        };
        INBOX.with(|i| i.borrow_mut().push(item));
    };
    #[cfg(target_arch = "wasm32")]
    wasm_bindgen_futures::spawn_local(async move { take(f.bytes_async().await) });
    #[cfg(not(target_arch = "wasm32"))]
    take(f.bytes());
}

/// The status of the last frame drawn.
pub fn status() -> Status {
    STATUS.with(|s| s.borrow().clone())
}
