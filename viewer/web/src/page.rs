//! The page's app: the desktop window's panels ([`viewer::window::controls`]), its model on
//! the device ([`viewer::window::scene::Model3d`]) and its renderer ([`viewer::render`]),
//! driven by eframe instead of winit. The 3D view is rendered into a texture that egui
//! shows in the central area; nothing here blocks on the GPU (the browser cannot): the GPU
//! solver's state comes back through [`gpu_solver::PendingRead`], a PNG through a mapped
//! copy checked each frame.

use crate::Status;
use bar_hinge::{metrics, Params};
use glam::{Vec2, Vec3};
use std::sync::{Arc, Mutex};
use viewer::app::{self, AppError, Loaded};
use viewer::backend::SolverChoice;
use viewer::export::{self, ExportOptions};
use viewer::render::{self, Camera, Renderer};
use viewer::window::controls::{self, Action, Controls};
use viewer::window::scene::{GfxCore, Model3d};

/// Which explicit solver the page asks for (the implicit one is the panel's radio button).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverKind {
    /// The CPU solver on the page's thread.
    Cpu,
    /// The GPU solver, on WebGPU (falls back to the CPU with a note where it cannot run).
    Gpu,
}

/// What the page draws with and where its solver runs, as `origamiStatus()` names them.
pub fn backend_name(info: &wgpu::AdapterInfo) -> &'static str {
    match info.backend {
        wgpu::Backend::BrowserWebGpu => "webgpu",
        wgpu::Backend::Gl => "webgl2",
        _ => "native",
    }
}

/// Whether the GPU solver can run on this device: WebGPU (or a native adapter), not WebGL2,
/// which has no compute shaders.
pub fn has_compute(info: &wgpu::AdapterInfo) -> bool {
    info.backend != wgpu::Backend::Gl
}

/// The view's render targets and the egui texture that shows them.
struct Target {
    size: (u32, u32),
    color: wgpu::Texture,
    view: wgpu::TextureView,
    msaa: (wgpu::TextureView, wgpu::TextureView),
    id: egui::TextureId,
}

/// Images in flight to a download: `frames` renders of `size` copied into one buffer (each
/// `row × height` bytes, rows padded to wgpu's copy alignment), mapped without waiting.
struct FrameRead {
    buf: wgpu::Buffer,
    row: u32,
    size: (u32, u32),
    frames: usize,
    /// A GIF of the frames (a recording), else a PNG of the one frame (the view).
    gif: bool,
    mapped: Arc<Mutex<Option<bool>>>,
}

impl FrameRead {
    /// Maps `buf`, which the copies already submitted fill.
    fn start(buf: wgpu::Buffer, row: u32, size: (u32, u32), frames: usize, gif: bool) -> Self {
        let mapped = Arc::new(Mutex::new(None));
        let flag = mapped.clone();
        buf.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            if let Ok(mut m) = flag.lock() {
                *m = Some(r.is_ok());
            }
        });
        FrameRead {
            buf,
            row,
            size,
            frames,
            gif,
            mapped,
        }
    }
}

/// A GIF recording is rendered at most this wide (the view's aspect kept).
pub const GIF_WIDTH: u32 = 480;
/// At most this many frames of a recording go into its GIF (evenly spaced).
pub const GIF_FRAMES: usize = 240;

/// The page.
pub struct Page {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    egui_renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    renderer: Renderer,
    camera: Camera,
    camera_buf: wgpu::Buffer,
    controls: Controls,
    model: Model3d,
    /// The explicit solver asked for.
    solver: SolverKind,
    target: Option<Target>,
    /// The GPU solver's state on its way back.
    pending: Option<gpu_solver::PendingRead>,
    /// The last state known on the CPU side (the GPU solver's, as last read back).
    state: Option<bar_hinge::State>,
    global_error: f32,
    steps_per_second: f64,
    tick: (f64, u64),
    grabbed: Option<usize>,
    /// The view's top left corner in CSS pixels and the device pixels per CSS pixel, as last
    /// drawn.
    view_at: (egui::Pos2, f32),
    png: Option<FrameRead>,
    /// The recording in progress: its format (`glb`, `gif` or `fold`), and a state and fold percent
    /// per state read.
    recording: Option<(&'static str, Vec<bar_hinge::State>, Vec<f32>)>,
    /// A note on where the page could not do what was asked (a fallback), shown in the page.
    note: String,
    /// The loaded pattern's text and name, to fold it again (`None`: the bundled Miura-ori).
    source: Option<(String, String)>,
}

/// A recording stops (and is downloaded) by itself at this many frames, as the window's.
pub const MAX_RECORDED: usize = 600;

/// GPU errors and device loss reported by the device's callbacks, for the next frame.
static GPU_EVENTS: Mutex<Vec<String>> = Mutex::new(Vec::new());

fn gpu_event(line: String) {
    info(&format!("origami: {line}"));
    if let Ok(mut v) = GPU_EVENTS.lock() {
        v.push(line);
    }
}

/// Milliseconds on a monotonic clock (the page's `performance.now()`).
pub fn now_ms() -> f64 {
    #[cfg(target_arch = "wasm32")]
    {
        web_sys::window()
            .and_then(|w| w.performance())
            .map_or(0.0, |p| p.now())
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        use std::sync::OnceLock;
        static T0: OnceLock<std::time::Instant> = OnceLock::new();
        T0.get_or_init(std::time::Instant::now)
            .elapsed()
            .as_secs_f64()
            * 1e3
    }
}

/// An informational line for scripts reading the console (never an error).
pub fn info(line: &str) {
    #[cfg(target_arch = "wasm32")]
    web_sys::console::info_1(&line.into());
    #[cfg(not(target_arch = "wasm32"))]
    eprintln!("{line}");
}

impl Page {
    /// The page on eframe's device, folding `loaded` with `solver`.
    pub fn new(
        device: wgpu::Device,
        queue: wgpu::Queue,
        info: wgpu::AdapterInfo,
        egui_renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
        loaded: Loaded,
        solver: SolverKind,
    ) -> Result<Page, AppError> {
        // The device's errors and its loss, shown in the page (wgpu's default would panic).
        device.on_uncaptured_error(Arc::new(|e| gpu_event(format!("GPU error: {e}"))));
        device.set_device_lost_callback(|reason, why| {
            gpu_event(format!("the GPU device was lost ({reason:?}): {why}"))
        });
        let renderer = Renderer::new(&device, wgpu::TextureFormat::Rgba8Unorm);
        let camera_buf = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera"),
            size: std::mem::size_of::<render::CameraUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut controls = Controls::new(Params::DEFAULT);
        controls.web = true;
        controls.examples = crate::examples::EXAMPLES
            .iter()
            .map(|e| e.name.to_string())
            .collect();
        let mut note = String::new();
        let model = build(
            &device,
            &queue,
            &info,
            &renderer,
            &camera_buf,
            loaded,
            &controls,
            solver,
            &mut note,
        )?;
        let camera = Camera::for_view(render::View::Iso, &model.positions);
        Ok(Page {
            device,
            queue,
            info,
            egui_renderer,
            renderer,
            camera,
            camera_buf,
            controls,
            model,
            solver,
            target: None,
            pending: None,
            state: None,
            global_error: 0.0,
            steps_per_second: 0.0,
            tick: (now_ms(), 0),
            grabbed: None,
            view_at: (egui::Pos2::ZERO, 1.0),
            png: None,
            recording: None,
            note,
            source: None,
        })
    }

    /// The status `origamiStatus()` reports.
    pub fn status(&self) -> Status {
        let s = self.model.backend.solver();
        Status {
            nodes: s.model().nodes(),
            steps: s.steps(),
            global_error_percent: self.global_error as f64,
            solver: self.solver_name().into(),
            backend: if self.model.backend.gpu().is_some() {
                backend_name(&self.info).into()
            } else {
                "cpu".into()
            },
            name: self.model.loaded.name.clone(),
            message: if self.controls.status.is_empty() {
                self.note.clone()
            } else {
                self.controls.status.clone()
            },
            grabbed: self
                .grabbed
                .and_then(|node| Some((node, crate::project(node)?))),
        }
    }

    fn solver_name(&self) -> &'static str {
        if self.controls.implicit {
            "implicit"
        } else if self.model.backend.gpu().is_some() {
            "gpu"
        } else {
            "cpu"
        }
    }

    /// Loads a pattern given as text; on failure the message is shown and the model kept.
    pub fn load_text(&mut self, text: &str, name: &str) {
        match app::load_text(text, name, self.model.loaded.triangulation) {
            Ok(l) => {
                self.source = Some((text.to_string(), name.to_string()));
                self.replace(l, format!("opened {name}"));
            }
            Err(e) => self.controls.status = e.message,
        }
    }

    /// Folds `l` from the start, with the current controls.
    fn replace(&mut self, l: Loaded, done: String) {
        self.note.clear();
        // A recording belongs to its model.
        self.recording = None;
        self.controls.recorded = None;
        match build(
            &self.device,
            &self.queue,
            &self.info,
            &self.renderer,
            &self.camera_buf,
            l,
            &self.controls,
            self.solver,
            &mut self.note,
        ) {
            Ok(m) => {
                let aspect = self.aspect();
                self.camera.fit(&m.positions, aspect);
                self.model = m;
                self.pending = None;
                self.state = None;
                self.grabbed = None;
                self.global_error = 0.0;
                self.refresh_stage_controls();
                self.controls.status = done;
            }
            Err(e) => self.controls.status = e.message,
        }
    }

    fn aspect(&self) -> f32 {
        self.target
            .as_ref()
            .map_or(1.5, |t| t.size.0 as f32 / t.size.1.max(1) as f32)
    }

    /// Folds the pattern again from the flat sheet, with the controls as they are.
    fn reset(&mut self) {
        let l = match &self.source {
            Some((text, name)) => app::load_text(text, name, self.model.loaded.triangulation),
            None => app::load(None, 0),
        };
        let status = std::mem::take(&mut self.controls.status);
        match l {
            Ok(l) => self.replace(l, status),
            Err(e) => self.controls.status = e.message,
        }
    }

    fn refresh_stage_controls(&mut self) {
        self.controls.stage_count = self.model.stages.as_ref().map(|s| s.count());
        self.controls.stage_position = 0.0;
        self.set_stage_targets();
    }

    fn set_stage_targets(&mut self) {
        if let Err(e) = self.model.set_stage_position(self.controls.stage_position) {
            self.controls.status = e.message;
        }
    }

    /// Steps the solver: `n` explicit steps, or one Newton iteration.
    fn step(&mut self, n: u64) {
        let name = self.model.loaded.name.clone();
        let backend = &mut self.model.backend;
        let r = if self.controls.implicit {
            backend.solver_mut().advance(1).map(|_| 1)
        } else if let Some(g) = backend.gpu_mut() {
            // No blocking check here: the divergence rule runs on each state read back.
            g.submit_steps(n);
            Ok(n)
        } else {
            backend.solver_mut().step(n).map(|_| n)
        };
        match r {
            Ok(k) => self.tick.1 += k,
            Err(e) => {
                self.controls.status = app::solver_error(&name, e).message;
                self.controls.playing = false;
            }
        }
    }

    /// The GPU solver's frame, one batch in flight: when the last batch's state has come
    /// back (or none was asked for), the next batch of steps is submitted with a read of its
    /// result. A GPU slower than the frame rate (a software adapter) then sets the pace
    /// instead of queuing work without bound.
    fn gpu_frame(&mut self) {
        let Some(g) = self.model.backend.gpu() else {
            return;
        };
        if let Some(p) = &self.pending {
            match p.try_take(g) {
                None => return,
                Some(Err(e)) => {
                    self.controls.status = format!("{}: {e}", self.model.loaded.name);
                    self.controls.playing = false;
                }
                Some(Ok((state, stats))) => {
                    if let Err(e) = g.check_stats(state.steps, &stats) {
                        self.controls.status =
                            app::solver_error(&self.model.loaded.name, e).message;
                        self.controls.playing = false;
                    }
                    self.global_error = stats.global_error_percent;
                    self.take_state(state, false);
                }
            }
            self.pending = None;
        }
        if self.controls.playing {
            self.step(self.controls.steps_per_frame as u64);
        }
        self.pending = self.model.backend.gpu().map(|g| g.start_read());
    }

    /// The CPU solvers' frame: steps, then the state for drawing, picking and the error.
    fn cpu_frame(&mut self) {
        if self.controls.playing {
            self.step(self.controls.steps_per_frame as u64);
        }
        match self.model.backend.solver().read_state() {
            Ok(state) => self.take_state(state, true),
            Err(e) => self.controls.status = app::solver_error(&self.model.loaded.name, e).message,
        }
    }

    /// A state read: positions for picking, strain colours, the error; uploaded for drawing
    /// when the solver is on the CPU.
    fn take_state(&mut self, state: bar_hinge::State, upload: bool) {
        if self.grabbed.is_none() {
            self.model.positions = state.pos.iter().map(|p| p.to_array()).collect();
        }
        let strain = metrics::node_strain(self.model.backend.solver().model(), &state.pos);
        if upload {
            self.global_error = metrics::mean_percent(&strain);
        }
        if let Some(buf) = &self.model.upload {
            let v: Vec<[f32; 4]> = state.pos.iter().map(|p| [p.x, p.y, p.z, 0.0]).collect();
            self.queue.write_buffer(buf, 0, bytemuck::cast_slice(&v));
        }
        if self.controls.strain {
            let clip = self.controls.strain_clip / 100.0;
            if let Some(c) = render::vertex_colors(true, &strain, clip) {
                let v: Vec<[f32; 4]> = c.iter().map(|c| [c[0], c[1], c[2], 1.0]).collect();
                self.queue
                    .write_buffer(&self.model.mesh.colors, 0, bytemuck::cast_slice(&v));
            }
        }
        if let Some((_, states, percents)) = &mut self.recording {
            states.push(state.clone());
            percents.push(self.controls.params.fold_percent);
            self.controls.recorded = Some(states.len());
            if states.len() >= MAX_RECORDED {
                self.stop_recording();
            }
        }
        self.state = Some(state);
    }

    /// Starts recording a state per frame (per state read back, on the GPU).
    fn start_recording(&mut self, ext: &'static str) {
        self.recording = Some((ext, Vec::new(), Vec::new()));
        self.controls.recorded = Some(0);
    }

    /// Stops recording and downloads it: a glTF binary with a morph target per frame, or a
    /// multi-frame FOLD, by `origami animate`'s writers.
    fn stop_recording(&mut self) {
        self.controls.recorded = None;
        let Some((ext, states, percents)) = self.recording.take() else {
            return;
        };
        if states.is_empty() {
            self.controls.status = "nothing recorded".into();
            return;
        }
        if ext == "gif" {
            return self.start_gif(&states);
        }
        let n = states.len();
        let anim = viewer::animate::Animation {
            model: self.model.backend.solver().model().clone(),
            states,
            percents,
            stage_positions: None,
            steps: vec![0; n],
            converged: vec![true; n],
            seconds: 0.0,
            solver: self.solver_name().into(),
        };
        let l = &self.model.loaded;
        let bytes = match ext {
            "fold" => Ok(viewer::animate::fold_frames::write(l, &anim).into_bytes()),
            _ => viewer::animate::glb::write(l, &anim, 30.0),
        };
        let name = self.export_name(ext).replace("-folded.", "-recording.");
        match bytes {
            Ok(b) => {
                crate::download(&name, &b);
                self.controls.status = format!("downloaded {name} ({n} frames)");
            }
            Err(e) => self.controls.status = format!("{name}: {e}"),
        }
    }

    /// One frame's work and drawing.
    pub fn frame(&mut self, ui: &mut egui::Ui) {
        if let Some(e) = GPU_EVENTS
            .lock()
            .ok()
            .and_then(|mut v| v.drain(..).next_back())
        {
            self.controls.status = e;
        }
        for f in ui.input(|i| i.raw.dropped_files.clone()) {
            crate::read_dropped(f);
        }
        for item in crate::INBOX.with(|i| std::mem::take(&mut *i.borrow_mut())) {
            match item {
                Ok((text, name)) => self.load_text(&text, &name),
                Err(e) => self.controls.status = e,
            }
        }
        if self.model.backend.gpu().is_some() {
            self.gpu_frame();
        } else {
            self.cpu_frame();
        }
        let t = now_ms();
        if t - self.tick.0 > 500.0 {
            self.steps_per_second = self.tick.1 as f64 * 1e3 / (t - self.tick.0);
            self.tick = (t, 0);
        }
        let status_line = format!(
            "{} nodes · {:.0} {}/s · global error {:.3} % · {} solver{}, drawn with {}{}",
            self.model.backend.solver().model().nodes(),
            self.steps_per_second,
            if self.controls.implicit {
                "iterations"
            } else {
                "steps"
            },
            self.global_error,
            self.solver_name(),
            if self.model.backend.gpu().is_some() {
                " on WebGPU"
            } else {
                ""
            },
            backend_name(&self.info),
            if self.note.is_empty() {
                String::new()
            } else {
                format!(" · {}", self.note)
            },
        );
        let mut actions = controls::panels(ui, &mut self.controls, status_line);
        for what in crate::EXPORTS.with(|e| std::mem::take(&mut *e.borrow_mut())) {
            match what.as_str() {
                "fold" => actions.push(Action::Export("fold")),
                "obj" => actions.push(Action::Export("obj")),
                "stl" => actions.push(Action::Export("stl")),
                "png" => actions.push(Action::Export("png")),
                "record:glb" => actions.push(Action::Record("glb")),
                "record:fold" => actions.push(Action::Record("fold")),
                "record:gif" => actions.push(Action::Record("gif")),
                "record:stop" => actions.push(Action::StopRecording),
                _ => {
                    self.controls.status = format!(
                        "unknown export {what:?}: use fold, obj, stl, png, record:glb, record:gif, record:fold or record:stop"
                    )
                }
            }
        }
        for (name, value) in crate::SETTINGS.with(|e| std::mem::take(&mut *e.borrow_mut())) {
            self.set(&name, value, &mut actions);
        }
        self.solver_picker(ui, &mut actions);
        self.view(ui);
        self.apply(actions);
        self.finish_png();
        if let Some(t) = &self.target {
            crate::VIEW.with(|v| {
                let mut v = v.borrow_mut();
                v.camera = Some(self.camera);
                v.size = t.size;
                (v.corner, v.ppp) = ([self.view_at.0.x, self.view_at.0.y], self.view_at.1);
                v.positions.clone_from(&self.model.positions);
            });
        }
        crate::STATUS.with(|s| *s.borrow_mut() = self.status());
        ui.ctx().request_repaint();
    }

    /// A setting from `origamiSet`, as the panel's control would change it.
    fn set(&mut self, name: &str, value: f64, actions: &mut Vec<Action>) {
        let r = &Params::RANGES[5];
        let range = r.min as f64..=r.max as f64;
        match name {
            "fold_percent" if value.is_finite() && range.contains(&value) => {
                self.controls.params.fold_percent = value as f32;
                actions.push(Action::Params);
            }
            "playing" => self.controls.playing = value != 0.0,
            "pull" => self.controls.pull = value != 0.0,
            _ => {
                self.controls.status = format!(
                    "origamiSet: {name:?} = {value} is not a setting: use fold_percent (-100 to 100), playing (0 or 1) or pull (0 or 1)"
                )
            }
        }
    }

    /// The explicit solver's choice, over the view's top edge.
    fn solver_picker(&mut self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
        egui::Panel::top("solver").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.label("explicit solver:");
                let before = self.solver;
                ui.radio_value(&mut self.solver, SolverKind::Cpu, "CPU");
                ui.add_enabled_ui(has_compute(&self.info), |ui| {
                    ui.radio_value(&mut self.solver, SolverKind::Gpu, "GPU (WebGPU)")
                        .on_disabled_hover_text("this browser gave no WebGPU adapter");
                });
                if self.solver != before {
                    actions.push(Action::Reset);
                }
            });
        });
    }

    /// The 3D view: input, then the scene rendered into the texture egui shows.
    fn view(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        let ppp = ui.ctx().pixels_per_point();
        let size = (
            ((rect.width() * ppp) as u32).clamp(16, 8192),
            ((rect.height() * ppp) as u32).clamp(16, 8192),
        );
        let first = self.target.is_none();
        if self.target.as_ref().is_none_or(|t| t.size != size) {
            self.resize(size);
        }
        if first {
            let aspect = self.aspect();
            self.camera.fit(&self.model.positions, aspect);
        }
        self.view_at = (rect.min, ppp);
        let resp = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        let px = [0.0, 0.0, size.0 as f32, size.1 as f32];
        let to_px = |p: egui::Pos2| Vec2::new((p.x - rect.min.x) * ppp, (p.y - rect.min.y) * ppp);
        let (ctrl, shift) =
            ui.input(|i| (i.modifiers.command || i.modifiers.ctrl, i.modifiers.shift));
        if resp.drag_started_by(egui::PointerButton::Primary) && (ctrl || self.controls.pull) {
            // The vertex under the press, not under the pointer when egui decided that this
            // was a drag: on a busy machine that frame can come after the finger has moved
            // tens of pixels (the page test's pull failed so on a loaded host).
            let origin = ui.input(|i| i.pointer.press_origin());
            if let Some(at) = origin.or(resp.interact_pointer_pos()) {
                // A fingertip covers more than a mouse pointer: a wider reach in pull mode.
                let reach = if self.controls.pull { 30.0 } else { 15.0 } * ppp;
                self.grabbed = self
                    .camera
                    .pick(&self.model.positions, to_px(at), px, reach);
            }
        }
        if resp.dragged() {
            let d = Vec2::new(resp.drag_delta().x, resp.drag_delta().y) * ppp;
            if let Some(node) = self.grabbed {
                if let Some(at) = resp.interact_pointer_pos() {
                    let p = Vec3::from(self.model.positions[node]);
                    if let Some(to) = self.camera.drag_target(p, to_px(at), px) {
                        if self.model.backend.solver_mut().drag_node(node, to).is_ok() {
                            self.model.positions[node] = to.to_array();
                        }
                    }
                }
            } else if resp.dragged_by(egui::PointerButton::Primary) && !shift {
                self.camera.orbit(-d.x * 0.01, d.y * 0.01);
            } else {
                self.camera.pan(d, size.1 as f32);
            }
        }
        if resp.drag_stopped() {
            if let Some(node) = self.grabbed.take() {
                let _ = self.model.backend.solver_mut().set_fixed(node, false);
            }
        }
        if resp.hovered() {
            let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
            if scroll != 0.0 {
                self.camera.distance *= (1.0 - 0.1 * scroll / 40.0).clamp(0.5, 1.5);
            }
            if zoom != 1.0 {
                self.camera.distance /= zoom.clamp(0.5, 2.0);
            }
        }
        self.draw();
        if let Some(t) = &self.target {
            ui.painter().image(
                t.id,
                rect,
                egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                egui::Color32::WHITE,
            );
        }
    }

    fn resize(&mut self, size: (u32, u32)) {
        let format = wgpu::TextureFormat::Rgba8Unorm;
        let color = render::capture_target(&self.device, format, size);
        let view = color.create_view(&Default::default());
        let msaa = render::targets(&self.device, format, size);
        let mut r = self.egui_renderer.write();
        let id = match self.target.take() {
            Some(t) => {
                r.update_egui_texture_from_wgpu_texture(
                    &self.device,
                    &view,
                    wgpu::FilterMode::Linear,
                    t.id,
                );
                t.id
            }
            None => r.register_native_texture(&self.device, &view, wgpu::FilterMode::Linear),
        };
        self.target = Some(Target {
            size,
            color,
            view,
            msaa,
            id,
        });
    }

    /// Renders the scene into the view texture (submitted before egui draws the frame).
    fn draw(&mut self) {
        let Some(t) = &self.target else { return };
        let aspect = t.size.0 as f32 / t.size.1.max(1) as f32;
        let cam = self.camera.uniform(aspect, self.controls.strain);
        self.queue
            .write_buffer(&self.camera_buf, 0, bytemuck::bytes_of(&cam));
        let mut enc = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = render::scene_pass(&mut enc, &t.msaa.0, &t.msaa.1, &t.view);
            let positions = self.model.positions_buffer();
            self.renderer.draw_model(
                &mut pass,
                &self.model.bind,
                positions,
                &self.model.mesh,
                &self.model.edge_lines,
                self.controls.show_edges,
            );
        }
        self.queue.submit([enc.finish()]);
    }

    fn apply(&mut self, actions: Vec<Action>) {
        for a in actions {
            match a {
                Action::Step => self.step(1),
                // Newton on the CPU from the solver's state; the page reads a GPU solver's
                // state back asynchronously, so that one is not settled here.
                Action::Settle if self.model.backend.gpu().is_some() => {
                    self.controls.status =
                        "Settle works on the CPU solver: pick CPU above, then Settle".into()
                }
                Action::Settle => controls::settle(
                    &mut self.controls,
                    self.model.backend.solver_mut(),
                    &self.model.loaded.name,
                ),
                Action::Reset => self.reset(),
                Action::Params => {
                    let p = self.controls.params;
                    if let Err(e) = self.model.backend.solver_mut().set_params(p) {
                        self.controls.status =
                            app::solver_error(&self.model.loaded.name, e).message;
                    }
                }
                Action::Example(k) => {
                    let e = &crate::examples::EXAMPLES[k];
                    match crate::examples::load(e) {
                        Ok(l) => {
                            self.source = e.text.map(|t| (t.to_string(), e.file.to_string()));
                            self.replace(l, format!("opened the example {}", e.name));
                        }
                        Err(err) => self.controls.status = err.message,
                    }
                }
                Action::Dialog => crate::pick_file(),
                // The page has no path box (Controls::web).
                Action::Open(_) => {}
                Action::Export("png") => self.start_png(),
                Action::Export(ext) => self.export(ext),
                Action::Stage => self.set_stage_targets(),
                Action::Record(ext) => self.start_recording(ext),
                Action::StopRecording => self.stop_recording(),
            }
        }
    }

    /// The file name of an export.
    fn export_name(&self, ext: &str) -> String {
        let stem = if self.model.loaded.name == app::DEFAULT_NAME {
            "miura".to_string()
        } else {
            std::path::Path::new(&self.model.loaded.name)
                .file_stem()
                .map_or("pattern".into(), |s| s.to_string_lossy().into_owned())
        };
        format!("{stem}-folded.{ext}")
    }

    /// FOLD, OBJ or STL of the last state known, downloaded.
    fn export(&mut self, ext: &str) {
        let name = self.export_name(ext);
        let Some(state) = self.state.clone() else {
            self.controls.status = "no state read back yet: try again in a moment".into();
            return;
        };
        let solver = self.model.backend.solver();
        let strain = metrics::node_strain(solver.model(), &state.pos);
        let options = ExportOptions {
            strain: self.controls.strain,
            strain_clip: self.controls.strain_clip / 100.0,
            ..ExportOptions::DEFAULT
        };
        match export::encode(
            std::path::Path::new(&name),
            &self.model.loaded,
            solver.model(),
            &state,
            &strain,
            &options,
        ) {
            Ok(bytes) => {
                crate::download(&name, &bytes);
                self.controls.status = format!("downloaded {name}");
            }
            Err(e) => self.controls.status = e.message,
        }
    }

    /// Starts a PNG of the view: a copy into a buffer mapped without waiting.
    fn start_png(&mut self) {
        let Some(t) = &self.target else { return };
        if self.png.is_some() {
            self.controls.status = "an image is still on its way back: try again".into();
            return;
        }
        let mut enc = self.device.create_command_encoder(&Default::default());
        let (buf, row) = render::copy_to_readback(&self.device, &mut enc, &t.color, t.size);
        self.queue.submit([enc.finish()]);
        self.png = Some(FrameRead::start(buf, row, t.size, 1, false));
    }

    /// Renders a recording's states as the view sees them (at most [`GIF_WIDTH`] wide, at most
    /// [`GIF_FRAMES`] of them) into one buffer, a submission per frame, and maps it; the GIF is
    /// encoded and downloaded once it is mapped.
    fn start_gif(&mut self, states: &[bar_hinge::State]) {
        let Some(t) = &self.target else { return };
        if self.png.is_some() {
            self.controls.status = "an image is still on its way back: try again".into();
            return;
        }
        let k = (GIF_WIDTH as f32 / t.size.0 as f32).min(1.0);
        let size = (
            ((t.size.0 as f32 * k) as u32).max(16),
            ((t.size.1 as f32 * k) as u32).max(16),
        );
        let n = states.len().min(GIF_FRAMES);
        let pick = |i: usize| &states[i * (states.len() - 1) / (n - 1).max(1)];
        let format = wgpu::TextureFormat::Rgba8Unorm;
        let color = render::capture_target(&self.device, format, size);
        let view = color.create_view(&Default::default());
        let (msaa, depth) = render::targets(&self.device, format, size);
        let cam = self
            .camera
            .uniform(size.0 as f32 / size.1 as f32, self.controls.strain);
        let cam_buf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("gif camera"),
            size: std::mem::size_of::<render::CameraUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.queue
            .write_buffer(&cam_buf, 0, bytemuck::bytes_of(&cam));
        let bind = self.renderer.bind(&self.device, &cam_buf);
        let nodes = self.model.backend.solver().model().nodes();
        let positions = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("gif positions"),
            size: (nodes.max(1) * 16) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let row = render::padded_row(size.0);
        let image = row as u64 * size.1 as u64;
        let buf = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("gif frames"),
            size: image * n as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        for i in 0..n {
            let p: Vec<[f32; 4]> = pick(i).pos.iter().map(|p| [p.x, p.y, p.z, 0.0]).collect();
            self.queue
                .write_buffer(&positions, 0, bytemuck::cast_slice(&p));
            let mut enc = self.device.create_command_encoder(&Default::default());
            {
                let mut pass = render::scene_pass(&mut enc, &msaa, &depth, &view);
                self.renderer.draw_model(
                    &mut pass,
                    &bind,
                    &positions,
                    &self.model.mesh,
                    &self.model.edge_lines,
                    self.controls.show_edges,
                );
            }
            render::copy_image(&mut enc, &color, &buf, image * i as u64, size);
            self.queue.submit([enc.finish()]);
        }
        self.png = Some(FrameRead::start(buf, row, size, n, true));
        self.controls.status = format!("rendering {n} frames for the GIF");
    }

    /// Downloads the PNG, or encodes and downloads the GIF, once the copy is mapped.
    fn finish_png(&mut self) {
        let Some(p) = &self.png else { return };
        let _ = self.device.poll(wgpu::PollType::Poll);
        let Some(ok) = p.mapped.lock().ok().and_then(|m| *m) else {
            return;
        };
        let p = self.png.take().expect("checked");
        if !ok {
            self.controls.status = "the image could not be read back from the GPU".into();
            return;
        }
        let (w, h) = p.size;
        let image = p.row as usize * h as usize;
        let mut frames = vec![Vec::with_capacity((w * h * 4) as usize); p.frames];
        {
            let Ok(data) = p.buf.slice(..).get_mapped_range() else {
                self.controls.status = "the image could not be read back from the GPU".into();
                return;
            };
            for (k, px) in frames.iter_mut().enumerate() {
                for y in 0..h as usize {
                    let start = k * image + y * p.row as usize;
                    px.extend_from_slice(&data[start..start + w as usize * 4]);
                }
                for q in px.chunks_mut(4) {
                    q[3] = 255;
                }
            }
        }
        p.buf.unmap();
        if p.gif {
            let name = self.export_name("gif").replace("-folded.", "-recording.");
            match viewer::animate::gif::encode(&frames, p.size, 30.0) {
                Ok(gif) => {
                    crate::download(&name, &gif);
                    self.controls.status = format!("downloaded {name} ({} frames)", p.frames);
                }
                Err(e) => self.controls.status = format!("{name}: {e}"),
            }
            return;
        }
        let px = &frames[0];
        let name = self.export_name("png");
        match render::encode_png(px, p.size) {
            Ok(png) => {
                crate::download(&name, &png);
                self.controls.status = format!("downloaded {name}");
            }
            Err(e) => self.controls.status = format!("{name}: {e}"),
        }
    }
}

/// The model on the device with the solver the controls and `solver` ask for; where the GPU
/// solver cannot run (no compute, or the model does not fit), the CPU solver with `note`
/// saying why (also to the console, as information).
#[allow(clippy::too_many_arguments)]
fn build(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    info: &wgpu::AdapterInfo,
    renderer: &Renderer,
    camera_buf: &wgpu::Buffer,
    loaded: Loaded,
    controls: &Controls,
    solver: SolverKind,
    note: &mut String,
) -> Result<Model3d, AppError> {
    let mut choice = SolverChoice::Cpu;
    if solver == SolverKind::Gpu && !controls.implicit {
        if controls.contact_options().is_some() {
            // The GPU solver's contact reads its pair drift back after each batch, and the
            // page cannot wait for a read.
            *note = "contact folds on the CPU solver in the page".into();
        } else if !has_compute(info) {
            *note = "WebGL2 has no compute shaders: folding on the CPU".into();
        } else if let Err(e) = gpu_solver::GpuSolver::check_fits(&device.limits(), &loaded.model()?)
        {
            *note = format!("{}: {e}; folding on the CPU", loaded.name);
        } else {
            choice = SolverChoice::Gpu;
        }
    }
    if !note.is_empty() {
        self::info(&format!("origami: {note}"));
    }
    let core = GfxCore {
        device,
        queue,
        info,
        solver: choice,
        renderer,
        camera_buf,
    };
    Model3d::new(
        &core,
        loaded,
        controls.params,
        controls.implicit,
        controls.contact_options(),
    )
}
