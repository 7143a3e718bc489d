//! The interactive window: winit for the window and input, egui for the controls, wgpu for
//! drawing. The solver runs on the window's own device, and the mesh is drawn from the GPU
//! solver's position buffer (no per-frame readback); with the CPU solver the positions are
//! uploaded each frame.
//!
//! Mouse: left-drag orbits, right-drag (or shift + left) pans, the wheel zooms; ctrl +
//! left-drag grabs the nearest vertex and drags it (held fixed while dragged). Open a file
//! with the Open… dialog (the desktop's, through the XDG portal or zenity), the path box, or
//! by dropping a `.fold` or `.svg` file on the window.
//!
//! Files: `controls` (what the panels edit and the actions they ask for; shared with the web
//! page), `scene` (the loaded model on the device; shared with the web page), `record` (the record button's frames and how they are saved), `gfx` (surface, camera, input and the frame), this module (the event
//! loop).

pub mod controls;
#[cfg(not(target_arch = "wasm32"))]
mod gfx;
#[cfg(not(target_arch = "wasm32"))]
mod record;
pub mod scene;

#[cfg(not(target_arch = "wasm32"))]
mod desktop {
    use super::gfx::Gfx;
    use crate::app::{self, AppError, Loaded};
    use crate::backend::SolverChoice;
    use crate::render;
    use glam::Vec2;
    use std::path::PathBuf;
    use winit::application::ApplicationHandler;
    use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
    use winit::event_loop::{ActiveEventLoop, EventLoop};
    use winit::window::WindowId;

    /// Opens the window on `input` (the embedded Miura-ori when `None`), stepping with `solver`
    /// (see [`SolverChoice::Auto`]). With `screenshot` `(n, file)` it runs `n` frames, saves the
    /// window's contents as a PNG and exits. With `contact` `Some(thickness)` it starts with
    /// contact on, at that thickness in the input's units (`None`: the default thickness).
    pub fn run(
        input: Option<PathBuf>,
        screenshot: Option<(u64, PathBuf)>,
        solver: SolverChoice,
        triangulation: crease_mesh::Triangulation,
        contact: Option<Option<f64>>,
    ) -> Result<(), AppError> {
        #[cfg(all(unix, not(target_os = "macos")))]
        if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
            return Err(AppError::input(
            "no display (neither DISPLAY nor WAYLAND_DISPLAY is set): the window needs one; use `origami render --out image.png` or `origami fold --out result.fold` headless",
        ));
        }
        let loaded = app::load_with(input.as_deref(), 0, triangulation)?;
        let event_loop = EventLoop::new().map_err(|e| {
            AppError::input(format!(
                "cannot open a window: {e}; use `origami render` or `origami fold` headless"
            ))
        })?;
        let mut handler = Handler {
            loaded: Some(loaded),
            screenshot,
            solver,
            contact,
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
        contact: Option<Option<f64>>,
        gfx: Option<Gfx>,
        error: Option<AppError>,
    }

    impl ApplicationHandler for Handler {
        fn resumed(&mut self, event_loop: &ActiveEventLoop) {
            if self.gfx.is_some() {
                return;
            }
            let Some(loaded) = self.loaded.take() else {
                return;
            };
            match Gfx::new(event_loop, loaded, self.solver, self.contact) {
                Ok(g) => {
                    g.screen.window.request_redraw();
                    self.gfx = Some(g);
                }
                Err(e) => {
                    self.error = Some(e);
                    event_loop.exit();
                }
            }
        }

        fn window_event(
            &mut self,
            event_loop: &ActiveEventLoop,
            _id: WindowId,
            event: WindowEvent,
        ) {
            let Some(g) = self.gfx.as_mut() else { return };
            let consumed = g
                .egui
                .state
                .on_window_event(&g.screen.window, &event)
                .consumed;
            match event {
                WindowEvent::CloseRequested => event_loop.exit(),
                WindowEvent::Resized(s) => g.resize(s.width, s.height),
                WindowEvent::DroppedFile(p) => g.open(p),
                WindowEvent::ModifiersChanged(m) => g.input.modifiers = m.state(),
                WindowEvent::MouseInput { state, button, .. }
                    if !consumed || state == ElementState::Released =>
                {
                    match state {
                        ElementState::Pressed => {
                            if button == MouseButton::Left && g.input.modifiers.control_key() {
                                g.input.grabbed = g.pick(g.input.mouse);
                            }
                            g.input.dragging = Some(button);
                        }
                        ElementState::Released => {
                            if let Some(node) = g.input.grabbed.take() {
                                let _ = g.model.backend.solver_mut().set_fixed(node, false);
                            }
                            g.input.dragging = None;
                        }
                    }
                }
                WindowEvent::CursorMoved { position, .. } => {
                    let at = Vec2::new(position.x as f32, position.y as f32);
                    let d = at - g.input.mouse;
                    g.input.mouse = at;
                    if g.input.grabbed.is_some() {
                        g.drag_to(at);
                    } else {
                        match g.input.dragging {
                            Some(MouseButton::Left) if !g.input.modifiers.shift_key() => {
                                g.camera.orbit(-d.x * 0.01, d.y * 0.01)
                            }
                            Some(MouseButton::Left)
                            | Some(MouseButton::Right)
                            | Some(MouseButton::Middle) => g.camera.pan(d, g.view_rect[3]),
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
                                let size = (g.screen.config.width, g.screen.config.height);
                                let r = render::encode_png(&px, size)
                                    .map_err(|e| AppError::input(e.to_string()))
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
                    g.screen.window.request_redraw();
                }
                _ => {}
            }
        }
    }
}
#[cfg(not(target_arch = "wasm32"))]
pub use desktop::run;
