//! The browser's side: the entry point, the functions `index.html` puts on `window`, file
//! downloads and the file picker.

use crate::page::{Page, SolverKind};
use wasm_bindgen::prelude::*;
use wasm_bindgen::JsCast;

/// Starts the page on the `<canvas id="origami">`: eframe's web runner, wgpu on WebGPU where
/// the browser gives an adapter and WebGL2 otherwise, the device opened with the adapter's
/// limits (the GPU solver fits WebGPU's defaults; the adapter's let larger models fit).
#[wasm_bindgen(start)]
pub fn start() {
    wasm_bindgen_futures::spawn_local(async {
        if let Err(e) = run().await {
            let line = format!("origami: the page could not start: {e:?}");
            web_sys::console::info_1(&line.clone().into());
            show_failure(&line);
        }
    });
}

async fn run() -> Result<(), JsValue> {
    let document = document()?;
    let canvas = document
        .get_element_by_id("origami")
        .ok_or("no <canvas id=\"origami\"> in the page")?
        .dyn_into::<web_sys::HtmlCanvasElement>()?;
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.device_descriptor = std::sync::Arc::new(|adapter: &wgpu::Adapter| {
        let limits = if adapter.get_info().backend == wgpu::Backend::Gl {
            wgpu::Limits::downlevel_webgl2_defaults()
        } else {
            adapter.limits()
        };
        wgpu::DeviceDescriptor {
            label: Some("origami"),
            required_limits: wgpu::Limits {
                max_texture_dimension_2d: limits.max_texture_dimension_2d.min(8192),
                ..limits
            },
            ..Default::default()
        }
    });
    let options = eframe::WebOptions {
        wgpu_options: egui_wgpu::WgpuConfiguration {
            wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup),
            ..Default::default()
        },
        // eframe listens for touchmove on the document, where Chrome makes listeners passive
        // and logs a console error for each preventDefault. The canvas's `touch-action: none`
        // (index.html) already keeps the browser from scrolling or zooming under a drag, so
        // pointer moves are left alone; everything else is kept from the page as eframe does.
        should_prevent_default: Box::new(|e| !matches!(e, egui::Event::PointerMoved(_))),
        ..Default::default()
    };
    eframe::WebRunner::new()
        .start(
            canvas,
            options,
            Box::new(|cc| {
                cc.egui_ctx.set_fonts(viewer::window::controls::fonts());
                let rs = cc
                    .wgpu_render_state
                    .as_ref()
                    .ok_or("eframe opened no wgpu device")?;
                let info = rs.adapter.get_info();
                let loaded = viewer::app::load(None, 0).map_err(|e| e.message)?;
                // The GPU solver where WebGPU has compute; the CPU otherwise (a note).
                let solver = if crate::page::has_compute(&info) {
                    SolverKind::Gpu
                } else {
                    SolverKind::Cpu
                };
                crate::page::info(&format!(
                    "origami: drawing with {} on {} ({:?})",
                    crate::page::backend_name(&info),
                    info.name,
                    info.device_type
                ));
                let page = Page::new(
                    rs.device.clone(),
                    rs.queue.clone(),
                    info,
                    rs.renderer.clone(),
                    loaded,
                    solver,
                )
                .map_err(|e| e.message)?;
                Ok(Box::new(App(page)))
            }),
        )
        .await
}

struct App(Page);

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.0.frame(ui);
    }
}

fn document() -> Result<web_sys::Document, JsValue> {
    Ok(web_sys::window()
        .and_then(|w| w.document())
        .ok_or("no document")?)
}

/// A line in the page where the canvas would be, when it cannot start.
fn show_failure(line: &str) {
    if let Some(el) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id("failure"))
    {
        el.set_text_content(Some(line));
    }
}

/// `window.origamiStatus()`: `{nodes, steps, global_error_percent, solver, backend, name,
/// message, grabbed}` of the last frame (`grabbed`: `{node, x, y}`, the vertex being pulled
/// and where it is drawn in CSS pixels from the canvas's corner, or `null`).
#[wasm_bindgen(js_name = origamiStatus)]
pub fn origami_status() -> JsValue {
    let s = crate::status();
    let o = js_sys::Object::new();
    let set = |k: &str, v: JsValue| {
        let _ = js_sys::Reflect::set(&o, &k.into(), &v);
    };
    set("nodes", (s.nodes as f64).into());
    set("steps", (s.steps as f64).into());
    set("global_error_percent", s.global_error_percent.into());
    set("solver", s.solver.into());
    set("backend", s.backend.into());
    set("name", s.name.into());
    set("message", s.message.into());
    let grabbed = match s.grabbed {
        Some((node, [x, y])) => {
            let g = js_sys::Object::new();
            let _ = js_sys::Reflect::set(&g, &"node".into(), &(node as f64).into());
            let _ = js_sys::Reflect::set(&g, &"x".into(), &(x as f64).into());
            let _ = js_sys::Reflect::set(&g, &"y".into(), &(y as f64).into());
            g.into()
        }
        None => JsValue::NULL,
    };
    set("grabbed", grabbed);
    o.into()
}

/// `window.origamiLoad(text, name)`: loads a FOLD or SVG given as text at the next frame
/// (`name`'s extension gives the format).
#[wasm_bindgen(js_name = origamiLoad)]
pub fn origami_load(text: String, name: String) {
    crate::queue_load(text, name);
}

/// `window.origamiExport(what)`: at the next frame, downloads the folded state (`fold`,
/// `obj`, `stl`, `png`), starts recording (`record:gif`, `record:glb`, `record:fold`) or
/// stops and downloads the recording (`record:stop`); anything else is refused in the page's
/// message.
#[wasm_bindgen(js_name = origamiExport)]
pub fn origami_export(ext: String) {
    crate::queue_export(ext);
}

/// `window.origamiSet(name, value)`: at the next frame, sets `fold_percent` (−100…100),
/// `playing` (1 plays, 0 pauses) or `pull` (1: a plain drag, one finger on a touch screen,
/// pulls the vertex under it; 0: it orbits), as the panel's controls do.
#[wasm_bindgen(js_name = origamiSet)]
pub fn origami_set(name: String, value: f64) {
    crate::queue_setting(name, value);
}

/// `window.origamiProject(node)`: where vertex `node` of the model (the numbering
/// `origamiStatus().grabbed` and the solver use) was drawn in the last frame, `{x, y}` in CSS pixels from the canvas's top
/// left corner, or `null` (no such vertex, or behind the camera).
#[wasm_bindgen(js_name = origamiProject)]
pub fn origami_project(node: usize) -> JsValue {
    match crate::project(node) {
        Some([x, y]) => {
            let o = js_sys::Object::new();
            let _ = js_sys::Reflect::set(&o, &"x".into(), &(x as f64).into());
            let _ = js_sys::Reflect::set(&o, &"y".into(), &(y as f64).into());
            o.into()
        }
        None => JsValue::NULL,
    }
}

/// Offers `bytes` as a download named `name`.
pub fn download(name: &str, bytes: &[u8]) {
    let r = (|| -> Result<(), JsValue> {
        let array = js_sys::Uint8Array::from(bytes);
        let parts = js_sys::Array::of1(&array);
        let blob = web_sys::Blob::new_with_u8_array_sequence(&parts)?;
        let url = web_sys::Url::create_object_url_with_blob(&blob)?;
        let document = document()?;
        let a = document
            .create_element("a")?
            .dyn_into::<web_sys::HtmlAnchorElement>()?;
        a.set_href(&url);
        a.set_download(name);
        a.click();
        web_sys::Url::revoke_object_url(&url)?;
        Ok(())
    })();
    if let Err(e) = r {
        crate::page::info(&format!("origami: {name} could not be downloaded: {e:?}"));
    }
}

/// Opens the browser's file picker; the file chosen is read as text and loaded at the next
/// frame.
pub fn pick_file() {
    let r = (|| -> Result<(), JsValue> {
        let document = document()?;
        let input = document
            .create_element("input")?
            .dyn_into::<web_sys::HtmlInputElement>()?;
        input.set_type("file");
        input.set_accept(".fold,.svg,.json");
        let picked = input.clone();
        let on_change = Closure::once(move || {
            let Some(file) = picked.files().and_then(|f| f.get(0)) else {
                return;
            };
            let name = file.name();
            wasm_bindgen_futures::spawn_local(async move {
                match wasm_bindgen_futures::JsFuture::from(file.text()).await {
                    Ok(text) => crate::queue_load(text.as_string().unwrap_or_default(), name),
                    Err(e) => crate::page::info(&format!("origami: {name}: {e:?}")),
                }
            });
        });
        input.set_onchange(Some(on_change.as_ref().unchecked_ref()));
        on_change.forget();
        input.click();
        Ok(())
    })();
    if let Err(e) = r {
        crate::page::info(&format!("origami: the file picker could not open: {e:?}"));
    }
}
