//! The interactive window: winit for the window and input, egui for the controls, wgpu for
//! drawing. The solver runs on the window's own device, and the mesh is drawn from the GPU
//! solver's position buffer (no per-frame readback); with the CPU solver the positions are
//! uploaded each frame.
//!
//! Mouse: left-drag orbits, right-drag (or shift + left) pans, the wheel zooms; ctrl +
//! left-drag grabs the nearest vertex and drags it (held fixed while dragged). Open a file
//! with the Open… dialog (the desktop's, through the XDG portal or zenity), the path box, or
//! by dropping a `.fold` or `.svg` file on the window.

use crate::app::{self, AppError, Loaded};
use crate::backend::{Backend, SolverChoice};
use crate::render::{self, Camera, MeshBuffers, Renderer};
use bar_hinge::Params;
use glam::{Vec2, Vec3};
use std::path::PathBuf;
use std::sync::Arc;
use wgpu::util::DeviceExt;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::ModifiersState;
use winit::window::{Window, WindowId};

/// Opens the window on `input` (the embedded Miura-ori when `None`), stepping with `solver`
/// (see [`SolverChoice::Auto`]). With `screenshot` `(n, file)` it runs `n` frames, saves the
/// window's contents as a PNG and exits.
pub fn run(
    input: Option<PathBuf>,
    screenshot: Option<(u64, PathBuf)>,
    solver: SolverChoice,
) -> Result<(), AppError> {
    #[cfg(all(unix, not(target_os = "macos")))]
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        return Err(AppError::input(
            "no display (neither DISPLAY nor WAYLAND_DISPLAY is set): the window needs one; use `origami render --out image.png` or `origami fold --out result.fold` headless",
        ));
    }
    let loaded = app::load(input.as_deref(), 0)?;
    let event_loop = EventLoop::new().map_err(|e| {
        AppError::input(format!(
            "cannot open a window: {e}; use `origami render` or `origami fold` headless"
        ))
    })?;
    let mut handler = Handler {
        loaded: Some(loaded),
        screenshot,
        solver,
        gfx: None,
        error: None,
    };
    event_loop
        .run_app(&mut handler)
        .map_err(|e| AppError::input(format!("the window failed: {e}")))?;
    match handler.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

struct Handler {
    loaded: Option<Loaded>,
    screenshot: Option<(u64, PathBuf)>,
    solver: SolverChoice,
    gfx: Option<Gfx>,
    error: Option<AppError>,
}

/// What the controls edit.
struct Controls {
    params: Params,
    steps_per_frame: u32,
    playing: bool,
    strain: bool,
    strain_clip: f32,
    show_edges: [bool; 4],
    open_path: String,
    status: String,
}

struct Gfx {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    device: wgpu::Device,
    queue: wgpu::Queue,
    /// The adapter the window draws with (and the GPU solver runs on).
    info: wgpu::AdapterInfo,
    /// Which solver steps ([`Backend::on_device`] decides).
    solver: SolverChoice,
    renderer: Renderer,
    lines: wgpu::RenderPipeline,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    msaa: (wgpu::TextureView, wgpu::TextureView),
    camera: Camera,
    camera_buf: wgpu::Buffer,
    model: Model3d,
    controls: Controls,
    frames: u64,
    mouse: Vec2,
    dragging: Option<MouseButton>,
    grabbed: Option<usize>,
    modifiers: ModifiersState,
    last_tick: std::time::Instant,
    steps_since: u64,
    steps_per_second: f64,
    global_error: f32,
    shot_requested: bool,
    /// The 3D view's area in pixels (x, y, width, height): the window minus the panels.
    view_rect: [f32; 4],
}

/// The loaded pattern on the GPU: solver, buffers, what to draw.
struct Model3d {
    loaded: Loaded,
    backend: Backend,
    /// With the CPU solver: a buffer the positions are uploaded to each frame.
    upload: Option<wgpu::Buffer>,
    mesh: MeshBuffers,
    bind: wgpu::BindGroup,
    edge_lines: [(wgpu::Buffer, u32); 4],
    positions: Vec<[f32; 3]>,
}

const EDGE_KINDS: [&str; 4] = ["mountain", "valley", "facet", "border"];

fn edge_kind(a: fold_io::Assignment) -> usize {
    use fold_io::Assignment::*;
    match a {
        Mountain => 0,
        Valley => 1,
        Flat | Join | Unassigned => 2,
        Border | Cut => 3,
    }
}

impl Model3d {
    fn new(g: &GfxCore, loaded: Loaded, params: Params) -> Result<Model3d, AppError> {
        let model = loaded.model()?;
        let (backend, note) = Backend::on_device(
            g.solver,
            g.device,
            g.queue,
            g.info,
            model,
            params,
            &loaded.name,
        )?;
        if let Some(note) = note {
            eprintln!("origami: {note}");
        }
        let n = backend.model().nodes();
        let mesh = MeshBuffers::new(g.device, &loaded.mesh.triangles, n, None);
        let upload = match &backend {
            Backend::Gpu(..) => None,
            Backend::Cpu(_) => Some(g.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("positions"),
                size: (n.max(1) * 16) as u64,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })),
        };
        let positions_buf = match (&backend, &upload) {
            (Backend::Gpu(s, _), _) => s.position_buffer(),
            (_, Some(b)) => b,
            _ => unreachable!("a CPU backend always has an upload buffer"),
        };
        let bind = g
            .renderer
            .bind(g.device, g.camera_buf, positions_buf, &mesh.colors);
        let edge_lines = std::array::from_fn(|k| {
            let idx: Vec<u32> = loaded
                .mesh
                .edges
                .iter()
                .filter(|e| edge_kind(e.assignment) == k)
                .flat_map(|e| [e.vertices[0] as u32, e.vertices[1] as u32])
                .collect();
            let buf = g
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(EDGE_KINDS[k]),
                    contents: bytemuck::cast_slice(if idx.is_empty() { &[0u32, 0] } else { &idx }),
                    usage: wgpu::BufferUsages::INDEX,
                });
            (buf, idx.len() as u32)
        });
        let positions = backend.model().rest.iter().map(|p| p.to_array()).collect();
        Ok(Model3d {
            loaded,
            backend,
            upload,
            mesh,
            bind,
            edge_lines,
            positions,
        })
    }
}

/// The parts of Gfx a model needs to build its buffers.
struct GfxCore<'a> {
    device: &'a wgpu::Device,
    queue: &'a wgpu::Queue,
    info: &'a wgpu::AdapterInfo,
    solver: SolverChoice,
    renderer: &'a Renderer,
    camera_buf: &'a wgpu::Buffer,
}

fn line_pipeline(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
    layout: &wgpu::BindGroupLayout,
) -> wgpu::RenderPipeline {
    let module = device.create_shader_module(wgpu::include_wgsl!("lines.wgsl"));
    render::pipeline(
        device,
        &module,
        layout,
        format,
        wgpu::PrimitiveTopology::LineList,
        false,
    )
}

impl Gfx {
    fn new(
        event_loop: &ActiveEventLoop,
        loaded: Loaded,
        solver: SolverChoice,
    ) -> Result<Gfx, AppError> {
        let attrs = Window::default_attributes()
            .with_title(format!("origami — {}", loaded.name))
            .with_inner_size(winit::dpi::LogicalSize::new(1200.0, 800.0));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(|e| AppError::input(format!("cannot create a window: {e}")))?,
        );
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| AppError {
                message: format!("cannot draw in the window: {e}"),
                code: 4,
            })?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: Some(&surface),
            apply_limit_buckets: false,
        }))
        .map_err(|e| AppError { message: format!("no GPU adapter can draw in the window ({e}): install a Vulkan driver (mesa-vulkan-drivers) or use `origami render`"), code: 4 })?;
        let ctx = gpu_solver::GpuContext::from_adapter(adapter.clone()).map_err(|e| AppError {
            message: e.to_string(),
            code: 4,
        })?;
        let caps = surface.get_capabilities(&adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or(caps.formats.first().copied())
            .ok_or_else(|| AppError {
                message: "the window surface offers no format".into(),
                code: 4,
            })?;
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&ctx.device, &config);
        let renderer = Renderer::new(&ctx.device, format);
        let lines = line_pipeline(&ctx.device, format, renderer.layout());
        let camera_buf = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera"),
            size: std::mem::size_of::<render::CameraUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let egui_ctx = egui::Context::default();
        egui_ctx.set_fonts(fonts());
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            None,
        );
        let egui_renderer =
            egui_wgpu::Renderer::new(&ctx.device, format, egui_wgpu::RendererOptions::default());
        let params = Params::DEFAULT;
        let model = Model3d::new(
            &GfxCore {
                device: &ctx.device,
                queue: &ctx.queue,
                info: &ctx.info,
                solver,
                renderer: &renderer,
                camera_buf: &camera_buf,
            },
            loaded,
            params,
        )?;
        let mut camera = Camera::for_view(crate::cli::View::Iso, &model.positions);
        camera.fit(&model.positions, config.width as f32 / config.height as f32);
        let msaa = render::targets(&ctx.device, format, (config.width, config.height));
        let view_rect = [0.0, 0.0, config.width as f32, config.height as f32];
        Ok(Gfx {
            window,
            surface,
            config,
            device: ctx.device,
            queue: ctx.queue,
            info: ctx.info,
            solver,
            renderer,
            lines,
            egui_ctx,
            egui_state,
            egui_renderer,
            msaa,
            camera,
            camera_buf,
            model,
            controls: Controls {
                params,
                steps_per_frame: 100,
                playing: true,
                strain: false,
                strain_clip: 5.0,
                show_edges: [true, true, false, true],
                open_path: String::new(),
                status: String::new(),
            },
            frames: 0,
            mouse: Vec2::ZERO,
            dragging: None,
            grabbed: None,
            modifiers: ModifiersState::empty(),
            last_tick: std::time::Instant::now(),
            steps_since: 0,
            steps_per_second: 0.0,
            global_error: 0.0,
            shot_requested: false,
            view_rect,
        })
    }

    /// Loads a pattern (the embedded one for `None`) onto this window's device.
    fn load_model(&self, path: Option<&std::path::Path>) -> Result<Model3d, AppError> {
        let l = app::load(path, 0)?;
        let core = GfxCore {
            device: &self.device,
            queue: &self.queue,
            info: &self.info,
            solver: self.solver,
            renderer: &self.renderer,
            camera_buf: &self.camera_buf,
        };
        Model3d::new(&core, l, self.controls.params)
    }

    fn open(&mut self, path: PathBuf) {
        match self.load_model(Some(&path)) {
            Ok(m) => {
                self.window
                    .set_title(&format!("origami — {}", m.loaded.name));
                self.camera.fit(&m.positions, self.aspect());
                self.model = m;
                self.controls.status = format!("opened {}", path.display());
            }
            Err(e) => self.controls.status = e.message,
        }
    }

    fn aspect(&self) -> f32 {
        self.view_rect[2] / self.view_rect[3].max(1.0)
    }

    fn resize(&mut self, w: u32, h: u32) {
        if w == 0 || h == 0 {
            return;
        }
        self.config.width = w;
        self.config.height = h;
        self.surface.configure(&self.device, &self.config);
        self.msaa = render::targets(&self.device, self.config.format, (w, h));
    }

    fn reset(&mut self) {
        let name = self.model.loaded.name.clone();
        let path = (name != app::DEFAULT_NAME).then(|| PathBuf::from(name));
        match self.load_model(path.as_deref()) {
            Ok(m) => self.model = m,
            Err(e) => self.controls.status = e.message,
        }
    }

    fn step(&mut self, n: u64) {
        let name = self.model.loaded.name.clone();
        if let Err(e) = self.model.backend.step(n, &name) {
            self.controls.status = e.message;
            self.controls.playing = false;
            return;
        }
        self.steps_since += n;
    }

    /// Brings the CPU-side copy of the positions (picking, CPU drawing, strain) up to date.
    fn sync_positions(&mut self, need_strain: bool) {
        let cpu = matches!(self.model.backend, Backend::Cpu(_));
        if !(cpu || need_strain || self.grabbed.is_some() || self.frames.is_multiple_of(30)) {
            return;
        }
        if let Ok(state) = self.model.backend.state() {
            self.model.positions = state.pos.iter().map(|p| p.to_array()).collect();
            let strain = self.model.backend.strain(&state);
            self.global_error = 100.0 * strain.iter().sum::<f32>() / strain.len().max(1) as f32;
            if let Some(buf) = &self.model.upload {
                let v: Vec<[f32; 4]> = state.pos.iter().map(|p| [p.x, p.y, p.z, 0.0]).collect();
                self.queue.write_buffer(buf, 0, bytemuck::cast_slice(&v));
            }
            if need_strain {
                if let Some(c) =
                    render::vertex_colors(true, &strain, self.controls.strain_clip / 100.0)
                {
                    let v: Vec<[f32; 4]> = c.iter().map(|c| [c[0], c[1], c[2], 1.0]).collect();
                    self.queue
                        .write_buffer(&self.model.mesh.colors, 0, bytemuck::cast_slice(&v));
                }
            }
        }
    }

    fn screen_of(&self, p: Vec3) -> Option<Vec2> {
        let clip = self.camera.view_proj(self.aspect()) * p.extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let ndc = clip.truncate() / clip.w;
        let [x, y, w, h] = self.view_rect;
        Some(Vec2::new(
            x + (ndc.x + 1.0) / 2.0 * w,
            y + (1.0 - ndc.y) / 2.0 * h,
        ))
    }

    fn pick(&self, at: Vec2) -> Option<usize> {
        self.model
            .positions
            .iter()
            .enumerate()
            .filter_map(|(i, p)| {
                self.screen_of(Vec3::from(*p))
                    .map(|s| (i, (s - at).length()))
            })
            .filter(|(_, d)| *d < 15.0)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// Moves the grabbed vertex in the plane through it that faces the camera.
    fn drag_to(&mut self, at: Vec2) {
        let Some(node) = self.grabbed else { return };
        let p = Vec3::from(self.model.positions[node]);
        let Some(s) = self.screen_of(p) else { return };
        let d = at - s;
        let right = self.camera.up().cross(self.camera.dir).normalize_or_zero();
        let up = self.camera.dir.cross(right).normalize_or_zero();
        let world_per_px = 2.0 * self.camera.distance * (self.camera.fovy / 2.0).tan()
            / self.view_rect[3].max(1.0);
        let to = p + (right * d.x - up * d.y) * world_per_px;
        let name = self.model.loaded.name.clone();
        if self.model.backend.drag_node(node, to, &name).is_ok() {
            self.model.positions[node] = to.to_array();
        }
    }

    fn export(&mut self, ext: &str) {
        let base = if self.model.loaded.name == app::DEFAULT_NAME {
            PathBuf::from("miura")
        } else {
            PathBuf::from(&self.model.loaded.name).with_extension("")
        };
        let path = PathBuf::from(format!("{}-folded.{ext}", base.display()));
        let result = (|| -> Result<(), AppError> {
            let state = self.model.backend.state()?;
            let folded = app::folded_state(&self.model.loaded, self.model.backend.model(), &state);
            let bytes = match ext {
                "fold" => fold_io::write_fold(
                    &app::folded_pattern(&self.model.loaded, &folded, false),
                    &Default::default(),
                )
                .into_bytes(),
                "obj" => fold_io::write_obj(&folded).into_bytes(),
                "stl" => fold_io::write_stl(&folded, false),
                _ => {
                    let pos: Vec<[f32; 3]> = state.pos.iter().map(|p| p.to_array()).collect();
                    let strain = self.model.backend.strain(&state);
                    let colors = render::vertex_colors(
                        self.controls.strain,
                        &strain,
                        self.controls.strain_clip / 100.0,
                    );
                    let size = (self.config.width, self.config.height);
                    let img = render::render_offscreen(&render::Scene {
                        positions: &pos,
                        triangles: &self.model.loaded.mesh.triangles,
                        colors: colors.as_deref(),
                        view: crate::cli::View::Iso,
                        size,
                    })
                    .map_err(AppError::input)?;
                    render::encode_png(&img, size).map_err(AppError::input)?
                }
            };
            std::fs::write(&path, bytes)
                .map_err(|e| AppError::input(format!("{}: {e}", path.display())))
        })();
        self.controls.status = match result {
            Ok(()) => format!("wrote {}", path.display()),
            Err(e) => e.message,
        };
    }

    fn ui(&mut self, ui: &mut egui::Ui) -> Vec<Action> {
        let mut actions = Vec::new();
        let c = &mut self.controls;
        egui::Panel::left("controls").show(ui, |ui| {
            ui.heading("origami");
            ui.horizontal(|ui| {
                if ui
                    .button(if c.playing { "Pause" } else { "Play" })
                    .clicked()
                {
                    c.playing = !c.playing;
                }
                if ui.button("Step").clicked() {
                    actions.push(Action::Step);
                }
                if ui.button("Reset").clicked() {
                    actions.push(Action::Reset);
                }
            });
            let before = c.params;
            ui.add(egui::Slider::new(&mut c.params.fold_percent, -100.0..=100.0).text("fold %"));
            ui.separator();
            ui.add(egui::Slider::new(&mut c.params.axial_stiffness, 10.0..=100.0).text("axial EA"));
            ui.add(egui::Slider::new(&mut c.params.face_stiffness, 0.0..=5.0).text("face"));
            ui.add(egui::Slider::new(&mut c.params.fold_stiffness, 0.0..=3.0).text("fold"));
            ui.add(egui::Slider::new(&mut c.params.facet_stiffness, 0.0..=3.0).text("facet"));
            ui.add(egui::Slider::new(&mut c.params.damping, 0.01..=0.5).text("damping ζ"));
            ui.add(
                egui::Slider::new(&mut c.steps_per_frame, 1..=2000)
                    .logarithmic(true)
                    .text("steps/frame"),
            );
            if c.params != before {
                actions.push(Action::Params);
            }
            ui.separator();
            ui.horizontal(|ui| {
                ui.radio_value(&mut c.strain, false, "material");
                ui.radio_value(&mut c.strain, true, "strain");
            });
            if c.strain {
                ui.add(egui::Slider::new(&mut c.strain_clip, 0.1..=20.0).text("clip %"));
            }
            ui.label("edges");
            ui.horizontal_wrapped(|ui| {
                for (k, name) in EDGE_KINDS.iter().enumerate() {
                    ui.checkbox(&mut c.show_edges[k], *name);
                }
            });
            ui.separator();
            ui.horizontal(|ui| {
                ui.text_edit_singleline(&mut c.open_path);
                if ui.button("Open").clicked() && !c.open_path.trim().is_empty() {
                    actions.push(Action::Open(PathBuf::from(c.open_path.trim())));
                }
            });
            if ui.button("Open…").clicked() {
                actions.push(Action::Dialog);
            }
            ui.label("or drop a .fold / .svg file on the window");
            ui.horizontal(|ui| {
                for ext in ["fold", "obj", "stl", "png"] {
                    if ui
                        .button(format!("Export {}", ext.to_uppercase()))
                        .clicked()
                    {
                        actions.push(Action::Export(ext));
                    }
                }
            });
            ui.separator();
            ui.label("drag: orbit · right-drag: pan · wheel: zoom · ctrl-drag: pull a vertex");
            if !c.status.is_empty() {
                ui.colored_label(egui::Color32::from_rgb(160, 40, 40), &c.status);
            }
        });
        egui::Panel::bottom("status").show(ui, |ui| {
            ui.label(format!(
                "{} nodes · {:.0} steps/s · global error {:.3} % · {}",
                self.model.backend.model().nodes(),
                self.steps_per_second,
                self.global_error,
                self.model.backend.name()
            ));
        });
        let r = ui.available_rect_before_wrap();
        let ppp = ui.ctx().pixels_per_point();
        let rect = [
            r.min.x * ppp,
            r.min.y * ppp,
            (r.width() * ppp).max(1.0),
            (r.height() * ppp).max(1.0),
        ];
        if rect != self.view_rect {
            let first = self.frames <= 1;
            self.view_rect = rect;
            if first {
                let aspect = self.aspect();
                self.camera.fit(&self.model.positions, aspect);
            }
        }
        actions
    }

    fn frame(&mut self) -> Result<Option<Vec<u8>>, AppError> {
        let want_shot = self.shot_requested;
        if self.controls.playing {
            self.step(self.controls.steps_per_frame as u64);
        }
        self.sync_positions(self.controls.strain);
        self.frames += 1;
        let dt = self.last_tick.elapsed().as_secs_f64();
        if dt > 0.5 {
            self.steps_per_second = self.steps_since as f64 / dt;
            self.steps_since = 0;
            self.last_tick = std::time::Instant::now();
        }
        let raw = self.egui_state.take_egui_input(&self.window);
        let mut actions = Vec::new();
        let egui_ctx = self.egui_ctx.clone();
        let mut out = egui_ctx.run_ui(raw, |ui| actions = self.ui(ui));
        self.egui_state
            .handle_platform_output(&self.window, out.platform_output.clone());
        for a in actions {
            match a {
                Action::Step => self.step(1),
                Action::Reset => self.reset(),
                Action::Params => {
                    let name = self.model.loaded.name.clone();
                    if let Err(e) = self.model.backend.set_params(self.controls.params, &name) {
                        self.controls.status = e.message;
                    }
                }
                Action::Open(p) => self.open(p),
                Action::Dialog => match rfd::FileDialog::new()
                    .add_filter("crease pattern", &["fold", "svg"])
                    .pick_file()
                {
                    Some(p) => self.open(p),
                    None => {
                        self.controls.status =
                            "no file chosen (the dialog needs a desktop portal; type a path or drop a file instead)".into()
                    }
                },
                Action::Export(ext) => self.export(ext),
            }
        }
        let cam = self.camera.uniform(self.aspect(), self.controls.strain);
        self.queue
            .write_buffer(&self.camera_buf, 0, bytemuck::bytes_of(&cam));
        let ppp = out.pixels_per_point;
        let jobs = self.egui_ctx.tessellate(out.shapes, ppp);
        for (id, deltas) in out.textures_delta.set.drain() {
            for delta in deltas.iter() {
                self.egui_renderer
                    .update_texture(&self.device, &self.queue, id, delta);
            }
        }
        let to_free: Vec<egui::TextureId> = out.textures_delta.free.drain().collect();
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [self.config.width, self.config.height],
            pixels_per_point: ppp,
        };

        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            other => {
                self.surface.configure(&self.device, &self.config);
                if want_shot {
                    return Err(AppError {
                        message: format!("the window surface is unavailable ({other:?})"),
                        code: 4,
                    });
                }
                return Ok(None);
            }
        };
        let view = frame.texture.create_view(&Default::default());
        let shot_tex = want_shot.then(|| {
            render::capture_target(
                &self.device,
                self.config.format,
                (self.config.width, self.config.height),
            )
        });
        let shot_view = shot_tex
            .as_ref()
            .map(|t| t.create_view(&Default::default()));
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.egui_renderer
            .update_buffers(&self.device, &self.queue, &mut enc, &jobs, &screen);
        let targets: Vec<&wgpu::TextureView> =
            std::iter::once(&view).chain(shot_view.as_ref()).collect();
        for target in targets {
            {
                let mut pass = render::scene_pass(&mut enc, &self.msaa.0, &self.msaa.1, target);
                let [vx, vy, vw, vh] = self.view_rect;
                let (fw, fh) = (self.config.width as f32, self.config.height as f32);
                let (vx, vy) = (vx.clamp(0.0, fw - 1.0), vy.clamp(0.0, fh - 1.0));
                pass.set_viewport(vx, vy, vw.min(fw - vx), vh.min(fh - vy), 0.0, 1.0);
                self.renderer.draw(
                    &mut pass,
                    &self.model.bind,
                    &self.model.mesh.indices,
                    self.model.mesh.count,
                );
                pass.set_pipeline(&self.lines);
                pass.set_bind_group(0, &self.model.bind, &[]);
                for (k, (buf, count)) in self.model.edge_lines.iter().enumerate() {
                    if self.controls.show_edges[k] && *count > 0 {
                        pass.set_index_buffer(buf.slice(..), wgpu::IndexFormat::Uint32);
                        pass.draw_indexed(0..*count, 0, (k as u32)..(k as u32 + 1));
                    }
                }
            }
            let mut pass = enc
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: target,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Load,
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            self.egui_renderer.render(&mut pass, &jobs, &screen);
        }
        let (w, h) = (self.config.width, self.config.height);
        let readback = shot_tex
            .as_ref()
            .map(|tex| render::copy_to_readback(&self.device, &mut enc, tex, (w, h)));
        self.queue.submit([enc.finish()]);
        self.queue.present(frame);
        for id in &to_free {
            self.egui_renderer.free_texture(id);
        }
        match readback {
            None => Ok(None),
            Some((buf, row)) => {
                let mut px =
                    render::read_rows(&self.device, &buf, w, h, row).map_err(AppError::input)?;
                if matches!(
                    self.config.format,
                    wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
                ) {
                    for p in px.chunks_mut(4) {
                        p.swap(0, 2);
                    }
                }
                for p in px.chunks_mut(4) {
                    p[3] = 255;
                }
                Ok(Some(px))
            }
        }
    }
}

/// egui's usual fonts (Ubuntu Light for text, Hack for code), taken from the font crate
/// directly: the registry lacks the 0.38 release of egui's default-fonts feature.
fn fonts() -> egui::FontDefinitions {
    let mut f = egui::FontDefinitions::empty();
    f.font_data.insert(
        "ubuntu".into(),
        Arc::new(egui::FontData::from_static(
            epaint_default_fonts::UBUNTU_LIGHT,
        )),
    );
    f.font_data.insert(
        "hack".into(),
        Arc::new(egui::FontData::from_static(
            epaint_default_fonts::HACK_REGULAR,
        )),
    );
    f.families.insert(
        egui::FontFamily::Proportional,
        vec!["ubuntu".into(), "hack".into()],
    );
    f.families.insert(
        egui::FontFamily::Monospace,
        vec!["hack".into(), "ubuntu".into()],
    );
    f
}

enum Action {
    /// The desktop's file dialog (through the XDG portal).
    Dialog,
    Step,
    Reset,
    Params,
    Open(PathBuf),
    Export(&'static str),
}

impl ApplicationHandler for Handler {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        let Some(loaded) = self.loaded.take() else {
            return;
        };
        match Gfx::new(event_loop, loaded, self.solver) {
            Ok(g) => {
                g.window.request_redraw();
                self.gfx = Some(g);
            }
            Err(e) => {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(g) = self.gfx.as_mut() else { return };
        let consumed = g.egui_state.on_window_event(&g.window, &event).consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(s) => g.resize(s.width, s.height),
            WindowEvent::DroppedFile(p) => g.open(p),
            WindowEvent::ModifiersChanged(m) => g.modifiers = m.state(),
            WindowEvent::MouseInput { state, button, .. }
                if !consumed || state == ElementState::Released =>
            {
                match state {
                    ElementState::Pressed => {
                        if button == MouseButton::Left && g.modifiers.control_key() {
                            g.grabbed = g.pick(g.mouse);
                        }
                        g.dragging = Some(button);
                    }
                    ElementState::Released => {
                        if let Some(node) = g.grabbed.take() {
                            let name = g.model.loaded.name.clone();
                            let _ = g.model.backend.set_fixed(node, false, &name);
                        }
                        g.dragging = None;
                    }
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let at = Vec2::new(position.x as f32, position.y as f32);
                let d = at - g.mouse;
                g.mouse = at;
                if g.grabbed.is_some() {
                    g.drag_to(at);
                } else {
                    match g.dragging {
                        Some(MouseButton::Left) if !g.modifiers.shift_key() => {
                            g.camera.orbit(-d.x * 0.01, d.y * 0.01)
                        }
                        Some(MouseButton::Left)
                        | Some(MouseButton::Right)
                        | Some(MouseButton::Middle) => {
                            let right = g.camera.up().cross(g.camera.dir).normalize_or_zero();
                            let up = g.camera.dir.cross(right).normalize_or_zero();
                            let s = 2.0 * g.camera.distance * (g.camera.fovy / 2.0).tan()
                                / g.view_rect[3].max(1.0);
                            g.camera.center += (-right * d.x + up * d.y) * s;
                        }
                        _ => {}
                    }
                }
            }
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                let y = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                g.camera.distance *= (1.0 - 0.1 * y).clamp(0.5, 1.5);
            }
            WindowEvent::RedrawRequested => {
                let shot_at = self.screenshot.as_ref().map(|s| s.0.max(1));
                let want = shot_at.is_some_and(|n| g.frames + 1 >= n);
                match g.frame_with(want) {
                    Ok(Some(px)) => {
                        if let Some((_, file)) = &self.screenshot {
                            let size = (g.config.width, g.config.height);
                            let r = render::encode_png(&px, size)
                                .map_err(AppError::input)
                                .and_then(|png| {
                                    std::fs::write(file, png).map_err(|e| {
                                        AppError::input(format!("{}: {e}", file.display()))
                                    })
                                });
                            if let Err(e) = r {
                                self.error = Some(e);
                            }
                        }
                        event_loop.exit();
                        return;
                    }
                    Ok(None) => {}
                    Err(e) => {
                        self.error = Some(e);
                        event_loop.exit();
                        return;
                    }
                }
                g.window.request_redraw();
            }
            _ => {}
        }
    }
}

impl Gfx {
    fn frame_with(&mut self, screenshot: bool) -> Result<Option<Vec<u8>>, AppError> {
        self.shot_requested = screenshot;
        self.frame()
    }
}
