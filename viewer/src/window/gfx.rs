//! The window's graphics and state: surface, egui, camera, the loaded model, controls and
//! input; each frame steps the solver, runs the UI, carries out its actions and draws.

use super::controls::{self, Action, Controls};
use super::scene::{GfxCore, Model3d};
use crate::app::{self, AppError, Exit, Loaded};
use crate::backend::SolverChoice;
use crate::export::{self, ExportOptions};
use crate::render::{self, Camera, Renderer};
use bar_hinge::{metrics, Params};
use glam::{Vec2, Vec3};
use std::path::PathBuf;
use std::sync::Arc;
use winit::event::MouseButton;
use winit::event_loop::ActiveEventLoop;
use winit::keyboard::ModifiersState;
use winit::window::Window;

/// The mouse and keyboard state between events.
#[derive(Default)]
pub(super) struct Input {
    pub mouse: Vec2,
    pub dragging: Option<MouseButton>,
    /// The vertex being pulled (ctrl-drag).
    pub grabbed: Option<usize>,
    pub modifiers: ModifiersState,
}

/// What the status line shows, measured over about half a second.
pub(super) struct FrameStats {
    pub last_tick: std::time::Instant,
    pub steps_since: u64,
    pub steps_per_second: f64,
    pub global_error: f32,
}

/// egui's three parts: its context, its winit input state and its wgpu renderer.
pub(super) struct Egui {
    pub ctx: egui::Context,
    pub state: egui_winit::State,
    pub renderer: egui_wgpu::Renderer,
}

/// The window and what draws into it.
pub(super) struct Screen {
    pub window: Arc<Window>,
    pub surface: wgpu::Surface<'static>,
    pub config: wgpu::SurfaceConfiguration,
    /// Multisampled colour and depth targets of the surface's size.
    pub msaa: (wgpu::TextureView, wgpu::TextureView),
}

pub(super) struct Gfx {
    pub screen: Screen,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    /// The adapter the window draws with (and the GPU solver runs on).
    pub info: wgpu::AdapterInfo,
    /// Which solver steps ([`Backend::on_device`] decides).
    pub solver: SolverChoice,
    pub renderer: Renderer,
    pub egui: Egui,
    pub camera: Camera,
    pub camera_buf: wgpu::Buffer,
    pub model: Model3d,
    pub controls: Controls,
    pub frames: u64,
    pub input: Input,
    pub stats: FrameStats,
    pub shot_requested: bool,
    /// The 3D view's area in pixels (x, y, width, height): the window minus the panels.
    pub view_rect: [f32; 4],
    /// The record button's frames, while it is on.
    pub recording: Option<super::record::Recording>,
}

impl Gfx {
    pub fn new(
        event_loop: &ActiveEventLoop,
        loaded: Loaded,
        solver: SolverChoice,
        contact: Option<Option<f64>>,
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
            .map_err(|e| AppError::new(Exit::Gpu, format!("cannot draw in the window: {e}")))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: Some(&surface),
            apply_limit_buckets: false,
        }))
        .map_err(|e| AppError::new(Exit::Gpu, format!("no GPU adapter can draw in the window ({e}): install a Vulkan driver (mesa-vulkan-drivers) or use `origami render`")))?;
        let ctx = gpu_solver::GpuContext::from_adapter(adapter.clone())
            .map_err(|e| AppError::new(Exit::Gpu, e.to_string()))?;
        let caps = surface.get_capabilities(&adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or(caps.formats.first().copied())
            .ok_or_else(|| AppError::new(Exit::Gpu, "the window surface offers no format"))?;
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
        let camera_buf = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera"),
            size: std::mem::size_of::<render::CameraUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let egui_ctx = egui::Context::default();
        egui_ctx.set_fonts(controls::fonts());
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
        let mut controls = Controls::new(params);
        if let Some(h) = contact {
            // The thickness in input units becomes per cent of the radius (model units).
            controls.contact = true;
            if let Some(h) = h {
                controls.thickness_percent = 100.0 * h * loaded.model()?.scale;
            }
        }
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
            false,
            controls.contact_options(),
        )?;
        let mut camera = Camera::for_view(render::View::Iso, &model.positions);
        camera.fit(&model.positions, config.width as f32 / config.height as f32);
        let msaa = render::targets(&ctx.device, format, (config.width, config.height));
        let view_rect = [0.0, 0.0, config.width as f32, config.height as f32];
        let mut g = Gfx {
            screen: Screen {
                window,
                surface,
                config,
                msaa,
            },
            device: ctx.device,
            queue: ctx.queue,
            info: ctx.info,
            solver,
            renderer,
            egui: Egui {
                ctx: egui_ctx,
                state: egui_state,
                renderer: egui_renderer,
            },
            camera,
            camera_buf,
            model,
            controls,
            frames: 0,
            input: Input::default(),
            stats: FrameStats {
                last_tick: std::time::Instant::now(),
                steps_since: 0,
                steps_per_second: 0.0,
                global_error: 0.0,
            },
            shot_requested: false,
            view_rect,
            recording: None,
        };
        g.refresh_stage_controls();
        Ok(g)
    }

    /// Loads a pattern (the embedded one for `None`) onto this window's device.
    fn load_model(&self, path: Option<&std::path::Path>) -> Result<Model3d, AppError> {
        let l = app::load_with(path, 0, self.model.loaded.triangulation)?;
        let core = GfxCore {
            device: &self.device,
            queue: &self.queue,
            info: &self.info,
            solver: self.solver,
            renderer: &self.renderer,
            camera_buf: &self.camera_buf,
        };
        Model3d::new(
            &core,
            l,
            self.controls.params,
            self.controls.implicit,
            self.controls.contact_options(),
        )
    }

    /// The crease targets at the timeline's position.
    fn set_stage_targets(&mut self) {
        if let Err(e) = self.model.set_stage_position(self.controls.stage_position) {
            self.controls.status = e.message;
        }
    }

    fn start_recording(&mut self, ext: &'static str) {
        self.recording = Some(super::record::Recording::new(ext));
        self.controls.recorded = Some(0);
        self.controls.status = String::new();
    }

    fn stop_recording(&mut self) {
        self.controls.recorded = None;
        let Some(r) = self.recording.take() else {
            return;
        };
        let solver = self.model.backend.solver();
        // The GIF at the 3D view's size (at most 1024 wide), seen as the window sees it.
        let (w, h) = (self.view_rect[2].max(1.0), self.view_rect[3].max(1.0));
        let k = (1024.0 / w).min(1.0);
        let size = (((w * k) as u32).max(16), ((h * k) as u32).max(16));
        let strain = self.controls.strain.then_some(self.controls.strain_clip);
        let path = super::record::Recording::path_for(&self.model.loaded, r.ext);
        self.controls.status = match r.save(
            &path,
            &self.model.loaded,
            solver.model(),
            self.model.backend.name(),
            &self.camera,
            size,
            strain,
        ) {
            Ok(()) => format!("wrote {}", path.display()),
            Err(e) => e.message,
        };
    }

    /// Adds this frame to the recording, if one is on (and saves at its frame limit).
    fn record_frame(&mut self) {
        let Some(r) = self.recording.as_mut() else {
            return;
        };
        match self.model.backend.solver().read_state() {
            Ok(s) => r.push(s, self.controls.params.fold_percent),
            Err(e) => {
                self.controls.status = app::solver_error(&self.model.loaded.name, e).message;
                return self.stop_recording();
            }
        }
        self.controls.recorded = Some(r.states.len());
        if r.states.len() >= super::record::Recording::MAX_FRAMES {
            self.stop_recording();
        }
    }

    pub fn open(&mut self, path: PathBuf) {
        self.recording = None;
        self.controls.recorded = None;
        match self.load_model(Some(&path)) {
            Ok(m) => {
                self.screen
                    .window
                    .set_title(&format!("origami — {}", m.loaded.name));
                self.camera.fit(&m.positions, self.aspect());
                self.model = m;
                self.refresh_stage_controls();
                self.controls.status = format!("opened {}", path.display());
            }
            Err(e) => self.controls.status = e.message,
        }
    }

    fn aspect(&self) -> f32 {
        self.view_rect[2] / self.view_rect[3].max(1.0)
    }

    pub fn resize(&mut self, w: u32, h: u32) {
        if w == 0 || h == 0 {
            return;
        }
        self.screen.config.width = w;
        self.screen.config.height = h;
        self.screen
            .surface
            .configure(&self.device, &self.screen.config);
        self.screen.msaa = render::targets(&self.device, self.screen.config.format, (w, h));
    }

    fn reset(&mut self) {
        let path = self.model.loaded.path.clone();
        match self.load_model(path.as_deref()) {
            Ok(m) => {
                self.model = m;
                self.refresh_stage_controls();
            }
            Err(e) => self.controls.status = e.message,
        }
    }

    /// The timeline slider for the loaded model's stages (hidden without stages), at 0.
    fn refresh_stage_controls(&mut self) {
        self.controls.stage_count = self.model.stages.as_ref().map(|s| s.count());
        self.controls.stage_position = 0.0;
        self.set_stage_targets();
    }

    fn step(&mut self, n: u64) {
        if self.controls.implicit {
            return self.newton_within_budget();
        }
        if let Err(e) = self.model.backend.solver_mut().step(n) {
            self.controls.status = app::solver_error(&self.model.loaded.name, e).message;
            self.controls.playing = false;
            return;
        }
        self.stats.steps_since += n;
    }

    /// The implicit method's frame: Newton iterations one at a time until the equilibrium is
    /// reached or 12 ms have passed, so sliders and dragging stay interactive at any
    /// stiffness.
    fn newton_within_budget(&mut self) {
        let t0 = std::time::Instant::now();
        while t0.elapsed() < std::time::Duration::from_millis(12) {
            match self.model.backend.solver_mut().advance(1) {
                Ok(p) => {
                    self.stats.steps_since += 1;
                    if p.max_speed == 0.0 {
                        break;
                    }
                }
                Err(e) => {
                    self.controls.status = app::solver_error(&self.model.loaded.name, e).message;
                    self.controls.playing = false;
                    break;
                }
            }
        }
    }

    /// Brings the CPU-side copy of the positions (picking, CPU drawing, strain) up to date.
    fn sync_positions(&mut self, need_strain: bool) {
        let cpu = self.model.backend.gpu().is_none();
        if !(cpu || need_strain || self.input.grabbed.is_some() || self.frames.is_multiple_of(30)) {
            return;
        }
        if let Ok(state) = self.model.backend.solver().read_state() {
            self.model.positions = state.pos.iter().map(|p| p.to_array()).collect();
            let strain = metrics::node_strain(self.model.backend.solver().model(), &state.pos);
            self.stats.global_error = metrics::mean_percent(&strain);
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

    pub fn pick(&self, at: Vec2) -> Option<usize> {
        self.camera
            .pick(&self.model.positions, at, self.view_rect, 15.0)
    }

    /// Moves the grabbed vertex in the plane through it that faces the camera.
    pub fn drag_to(&mut self, at: Vec2) {
        let Some(node) = self.input.grabbed else {
            return;
        };
        let p = Vec3::from(self.model.positions[node]);
        let Some(to) = self.camera.drag_target(p, at, self.view_rect) else {
            return;
        };
        if self.model.backend.solver_mut().drag_node(node, to).is_ok() {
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
        let options = ExportOptions {
            strain: self.controls.strain,
            strain_clip: self.controls.strain_clip / 100.0,
            size: (self.screen.config.width, self.screen.config.height),
            ..ExportOptions::DEFAULT
        };
        let solver = self.model.backend.solver();
        let result = solver
            .read_state()
            .map_err(|e| app::solver_error(&self.model.loaded.name, e))
            .and_then(|state| {
                let strain = metrics::node_strain(solver.model(), &state.pos);
                export::write(
                    &path,
                    &self.model.loaded,
                    solver.model(),
                    &state,
                    &strain,
                    &options,
                )
            });
        self.controls.status = match result {
            Ok(()) => format!("wrote {}", path.display()),
            Err(e) => e.message,
        };
    }

    fn ui(&mut self, ui: &mut egui::Ui) -> Vec<Action> {
        let contact = match self.controls.contact_options() {
            Some(c) => format!(
                " · contact, thickness {:.2} % of radius",
                100.0 * c.thickness
            ),
            None => String::new(),
        };
        let status_line = format!(
            "{} nodes · {:.0} steps/s · global error {:.3} % · {}{contact}",
            self.model.backend.solver().model().nodes(),
            self.stats.steps_per_second,
            self.stats.global_error,
            self.model.backend.name()
        );
        let actions = controls::panels(ui, &mut self.controls, status_line);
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

    /// One frame: steps the solver, runs the UI, carries out what it asked for, draws; returns
    /// the window's pixels when a screenshot was requested.
    fn frame(&mut self) -> Result<Option<Vec<u8>>, AppError> {
        self.advance();
        let raw = self.egui.state.take_egui_input(&self.screen.window);
        let mut actions = Vec::new();
        let egui_ctx = self.egui.ctx.clone();
        let out = egui_ctx.run_ui(raw, |ui| actions = self.ui(ui));
        self.egui
            .state
            .handle_platform_output(&self.screen.window, out.platform_output.clone());
        self.apply(actions);
        self.draw(out)
    }

    /// The simulation's part of a frame: steps, positions for picking and drawing, stats.
    fn advance(&mut self) {
        if self.controls.playing {
            self.step(self.controls.steps_per_frame as u64);
        }
        self.record_frame();
        self.sync_positions(self.controls.strain);
        self.frames += 1;
        let dt = self.stats.last_tick.elapsed().as_secs_f64();
        if dt > 0.5 {
            self.stats.steps_per_second = self.stats.steps_since as f64 / dt;
            self.stats.steps_since = 0;
            self.stats.last_tick = std::time::Instant::now();
        }
    }

    /// Carries out the UI's actions.
    fn apply(&mut self, actions: Vec<Action>) {
        for a in actions {
            match a {
                Action::Step => self.step(1),
                Action::Settle => controls::settle(
                    &mut self.controls,
                    self.model.backend.solver_mut(),
                    &self.model.loaded.name,
                ),
                Action::Reset => self.reset(),
                Action::Params => {
                    let p = self.controls.params;
                    if let Err(e) = self.model.backend.solver_mut().set_params(p) {
                        self.controls.status = app::solver_error(&self.model.loaded.name, e).message;
                    }
                }
                Action::Open(p) => self.open(p),
                // The desktop window offers no examples menu (Controls::examples is empty).
                Action::Example(_) => {}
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
                Action::Stage => self.set_stage_targets(),
                Action::Record(ext) => self.start_recording(ext),
                Action::StopRecording => self.stop_recording(),
            }
        }
    }

    /// Draws the scene and the UI (and into a capture texture for a screenshot).
    fn draw(&mut self, mut out: egui::FullOutput) -> Result<Option<Vec<u8>>, AppError> {
        let want_shot = self.shot_requested;
        let cam = self.camera.uniform(self.aspect(), self.controls.strain);
        self.queue
            .write_buffer(&self.camera_buf, 0, bytemuck::bytes_of(&cam));
        let ppp = out.pixels_per_point;
        let jobs = self.egui.ctx.tessellate(out.shapes, ppp);
        for (id, deltas) in out.textures_delta.set.drain() {
            for delta in deltas.iter() {
                self.egui
                    .renderer
                    .update_texture(&self.device, &self.queue, id, delta);
            }
        }
        let to_free: Vec<egui::TextureId> = out.textures_delta.free.drain().collect();
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [self.screen.config.width, self.screen.config.height],
            pixels_per_point: ppp,
        };

        let frame = match self.screen.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            other => {
                self.screen
                    .surface
                    .configure(&self.device, &self.screen.config);
                if want_shot {
                    return Err(AppError::new(
                        Exit::Gpu,
                        format!("the window surface is unavailable ({other:?})"),
                    ));
                }
                return Ok(None);
            }
        };
        let view = frame.texture.create_view(&Default::default());
        let shot_tex = want_shot.then(|| {
            render::capture_target(
                &self.device,
                self.screen.config.format,
                (self.screen.config.width, self.screen.config.height),
            )
        });
        let shot_view = shot_tex
            .as_ref()
            .map(|t| t.create_view(&Default::default()));
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.egui
            .renderer
            .update_buffers(&self.device, &self.queue, &mut enc, &jobs, &screen);
        let targets: Vec<&wgpu::TextureView> =
            std::iter::once(&view).chain(shot_view.as_ref()).collect();
        for target in targets {
            {
                let mut pass =
                    render::scene_pass(&mut enc, &self.screen.msaa.0, &self.screen.msaa.1, target);
                let [vx, vy, vw, vh] = self.view_rect;
                let (fw, fh) = (
                    self.screen.config.width as f32,
                    self.screen.config.height as f32,
                );
                let (vx, vy) = (vx.clamp(0.0, fw - 1.0), vy.clamp(0.0, fh - 1.0));
                pass.set_viewport(vx, vy, vw.min(fw - vx), vh.min(fh - vy), 0.0, 1.0);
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
            self.egui.renderer.render(&mut pass, &jobs, &screen);
        }
        let (w, h) = (self.screen.config.width, self.screen.config.height);
        let readback = shot_tex
            .as_ref()
            .map(|tex| render::copy_to_readback(&self.device, &mut enc, tex, (w, h)));
        self.queue.submit([enc.finish()]);
        self.queue.present(frame);
        for id in &to_free {
            self.egui.renderer.free_texture(id);
        }
        match readback {
            None => Ok(None),
            Some((buf, row)) => {
                let mut px = render::read_rows(&self.device, &buf, w, h, row)
                    .map_err(|e| AppError::new(Exit::Gpu, e.to_string()))?;
                if matches!(
                    self.screen.config.format,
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

impl Gfx {
    pub fn frame_with(&mut self, screenshot: bool) -> Result<Option<Vec<u8>>, AppError> {
        self.shot_requested = screenshot;
        self.frame()
    }
}
