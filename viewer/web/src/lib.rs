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
//! * Touch: one finger orbits, two pan and pinch-zoom (egui's gestures); with "drag pulls a
//!   vertex" ticked ([`viewer::window::controls::Controls::pull`]) one finger pulls the
//!   vertex under it (within 30 CSS pixels), as ctrl-drag does with a mouse.
//! * For scripts and tests, the page puts these functions on `window`:
//!   `origamiStatus()` returns `{nodes, steps, global_error_percent, solver, backend, name,
//!   message, grabbed}` (`backend`: `webgpu`, `webgl2` or `cpu`, where the solver runs;
//!   `grabbed`: `{node, x, y}` while a vertex is pulled) and
//!   `origamiLoad(text, name)` loads a FOLD or SVG given as text (by `name`'s extension);
//!   `origamiExport(what)` does what the panel's buttons do: downloads the folded state
//!   (`fold`, `obj`, `stl`, `png`), or starts recording a state per frame (`record:gif`,
//!   `record:glb`, `record:fold`) and stops and downloads it (`record:stop`);
//!   `origamiSet(name, value)` sets `fold_percent`, `playing` or `pull`; `origamiProject(node)`
//!   says where a vertex was drawn (`{x, y}` in CSS pixels from the canvas's corner).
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
    /// The vertex being pulled, if one is, and where it is drawn (CSS pixels from the
    /// canvas's top left corner).
    pub grabbed: Option<(usize, [f32; 2])>,
}

thread_local! {
    /// Patterns handed over by `origamiLoad`, a drop or the file picker (text, name), or why
    /// one could not be read, for the next frame.
    pub(crate) static INBOX: RefCell<Vec<Result<(String, String), String>>> =
        const { RefCell::new(Vec::new()) };
    /// Exports asked for by `origamiExport` (`fold`, `obj`, `stl`, `png`), for the next frame.
    pub(crate) static EXPORTS: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
    /// Settings asked for by `origamiSet` (name, value), for the next frame.
    pub(crate) static SETTINGS: RefCell<Vec<(String, f64)>> = const { RefCell::new(Vec::new()) };
    /// The view as last drawn, for `origamiProject`.
    pub(crate) static VIEW: RefCell<View> = RefCell::new(View::default());
    /// The status of the last frame.
    pub(crate) static STATUS: RefCell<Status> = RefCell::new(Status::default());
}

/// The view as last drawn: the camera, the view's size in device pixels, its top left corner
/// in CSS pixels, device pixels per CSS pixel, and the node positions drawn.
#[derive(Clone, Debug, Default)]
pub struct View {
    pub camera: Option<viewer::render::Camera>,
    pub size: (u32, u32),
    pub corner: [f32; 2],
    pub ppp: f32,
    pub positions: Vec<[f32; 3]>,
}

impl View {
    /// Where `node` is drawn, CSS pixels from the canvas's top left corner; `None` for a node
    /// the model does not have or one behind the camera.
    pub fn project(&self, node: usize) -> Option<[f32; 2]> {
        let cam = self.camera.as_ref()?;
        let p = glam::Vec3::from(*self.positions.get(node)?);
        let s = cam.screen_of(p, [0.0, 0.0, self.size.0 as f32, self.size.1 as f32])?;
        Some([
            self.corner[0] + s.x / self.ppp,
            self.corner[1] + s.y / self.ppp,
        ])
    }
}

/// Where `node` was drawn in the last frame (CSS pixels from the canvas's corner).
pub fn project(node: usize) -> Option<[f32; 2]> {
    VIEW.with(|v| v.borrow().project(node))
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

/// Queues a setting (`fold_percent`, `playing`, `pull`), applied at the next frame as the
/// panel's controls would; an unknown name or a value out of range is refused in the page's
/// message.
pub fn queue_setting(name: String, value: f64) {
    SETTINGS.with(|e| e.borrow_mut().push((name, value)));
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
