//! The loaded pattern on the window's device: its solver, the buffers it is drawn from and
//! the edge lines by kind.

use super::controls::EDGE_KINDS;
use crate::app::{AppError, Loaded};
use crate::backend::{Backend, SolverChoice};
use crate::render::{MeshBuffers, Renderer};
use bar_hinge::Params;
use wgpu::util::DeviceExt;

/// The loaded pattern on the GPU: solver, buffers, what to draw.
pub struct Model3d {
    pub loaded: Loaded,
    pub backend: Backend,
    /// With the CPU solver: a buffer the positions are uploaded to each frame.
    pub upload: Option<wgpu::Buffer>,
    pub mesh: MeshBuffers,
    pub bind: wgpu::BindGroup,
    pub edge_lines: [(wgpu::Buffer, u32); 4],
    pub positions: Vec<[f32; 3]>,
    /// The pattern's fold stages (per-crease numbers or FOLD frames), for the timeline.
    pub stages: Option<crate::stages::Stages>,
    /// The model's full crease targets, before any stage.
    pub full_targets: Vec<f32>,
}

pub fn edge_kind(a: fold_io::Assignment) -> usize {
    use fold_io::Assignment::*;
    match a {
        Mountain => 0,
        Valley => 1,
        Flat | Join | Unassigned => 2,
        Border | Cut => 3,
    }
}

impl Model3d {
    /// Sets the crease targets at the stage timeline's `position` (0 flat … the stage count);
    /// nothing without stages. The error is the user's line.
    pub fn set_stage_position(&mut self, position: f32) -> Result<(), AppError> {
        let Some(stages) = &self.stages else {
            return Ok(());
        };
        let t = stages.targets(&self.full_targets, position as f64);
        self.backend
            .solver_mut()
            .set_crease_targets(&t)
            .map_err(|e| crate::app::solver_error(&self.loaded.name, e))
    }

    /// The buffer the node positions are drawn from: the GPU solver's own, or the upload
    /// buffer of a CPU solver.
    pub fn positions_buffer(&self) -> &wgpu::Buffer {
        match (self.backend.gpu(), &self.upload) {
            (Some(s), _) => s.position_buffer(),
            (None, Some(b)) => b,
            (None, None) => unreachable!("a CPU backend always has an upload buffer"),
        }
    }

    pub fn new(
        g: &GfxCore,
        loaded: Loaded,
        params: Params,
        implicit: bool,
        contact: Option<bar_hinge::contact::ContactOptions>,
    ) -> Result<Model3d, AppError> {
        let model = loaded.model()?;
        if let Some(w) =
            contact.and_then(|c| crate::app::folded_rest_warning(&loaded.name, &model, &c))
        {
            eprintln!("origami: warning: {w}");
        }
        let stages = crate::stages::Stages::of(&loaded, &model).ok();
        let full_targets = model.crease_target.clone();
        let (backend, note) = if implicit {
            // Newton on the CPU; the window solves a little each frame.
            let loads = bar_hinge::Loads::of_mesh(&loaded.mesh, &model);
            let err = |e| crate::app::solver_error(&loaded.name, e);
            let options = bar_hinge::ImplicitOptions::DEFAULT.with_contact(contact);
            let s = bar_hinge::ImplicitSolver::new(model, params, options)
                .map_err(err)?
                .with_loads(loads)
                .map_err(err)?;
            (Backend::Implicit(Box::new(s)), None)
        } else {
            // Contact on either explicit solver (as `origami fold --contact` does).
            let (mut backend, note) = Backend::on_device(
                g.solver,
                g.device,
                g.queue,
                g.info,
                model,
                params,
                &loaded.name,
            )?;
            backend.set_contact(contact, &loaded.name)?;
            (backend, note)
        };
        if let Some(note) = note {
            eprintln!("origami: {note}");
        }
        let n = backend.solver().model().nodes();
        let mesh = MeshBuffers::new(g.device, &loaded.mesh.triangles, n, None);
        let upload = match backend.gpu() {
            Some(_) => None,
            None => Some(g.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("positions"),
                size: (n.max(1) * 16) as u64,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })),
        };
        let bind = g.renderer.bind(g.device, g.camera_buf);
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
        let positions = backend
            .solver()
            .model()
            .rest
            .iter()
            .map(|p| p.to_array())
            .collect();
        Ok(Model3d {
            loaded,
            backend,
            upload,
            mesh,
            bind,
            edge_lines,
            positions,
            stages,
            full_targets,
        })
    }
}

/// The parts of Gfx a model needs to build its buffers.
pub struct GfxCore<'a> {
    pub device: &'a wgpu::Device,
    pub queue: &'a wgpu::Queue,
    pub info: &'a wgpu::AdapterInfo,
    pub solver: SolverChoice,
    pub renderer: &'a Renderer,
    pub camera_buf: &'a wgpu::Buffer,
}
