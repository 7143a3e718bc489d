//! The GPU solver: the model uploaded ([`GpuSolver::new`]), stepped in batches of recorded
//! dispatches, and driven through bar-hinge's [`Solver`] interface.

use crate::buffers::{bind_group, groups, pipeline, storage, to_gpu, to_model, vec4s};
use crate::error::GpuError;
use crate::layout::*;
use crate::stats::Stats;
use bar_hinge::{Model, Params, Probe, Solver, SolverError, State};
use glam::Vec3;
use wgpu::util::DeviceExt;

/// The GPU solver.
pub struct GpuSolver {
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    pub(crate) model: Model,
    pub(crate) params: Params,
    pub(crate) packed: Packed,
    pub(crate) fixed: Vec<bool>,
    pub(crate) steps: u64,
    pub(crate) batch: u64,
    pub(crate) uniform: wgpu::Buffer,
    pub(crate) pos: wgpu::Buffer,
    pub(crate) vel: wgpu::Buffer,
    pub(crate) theta: wgpu::Buffer,
    pub(crate) creases: wgpu::Buffer,
    /// Face forces (3 per face), then bar forces (1 per bar).
    pub(crate) elem_force: wgpu::Buffer,
    pub(crate) crease_force: wgpu::Buffer,
    pub(crate) node_range: wgpu::Buffer,
    pub(crate) node_items: wgpu::Buffer,
    pub(crate) partials: wgpu::Buffer,
    pub(crate) strain: wgpu::Buffer,
    pub(crate) elements: (wgpu::ComputePipeline, wgpu::BindGroup),
    pub(crate) nodes: (wgpu::ComputePipeline, wgpu::BindGroup),
    pub(crate) reduce: (wgpu::ComputePipeline, wgpu::BindGroup),
    /// Where the GPU renumbered the nodes: the positions in model order (for renderers) and
    /// the kernel that copies them there after every batch.
    pub(crate) published: Option<(wgpu::Buffer, wgpu::ComputePipeline, wgpu::BindGroup)>,
    /// `solver.wgsl`, compiled once (contact's pipelines come from it too).
    pub(crate) module: wgpu::ShaderModule,
    /// Self-contact, when on ([`GpuSolver::set_contact`]).
    pub(crate) contact: Option<crate::contact::GpuContact>,
    /// Where contact's pair search runs ([`GpuSolver::set_pair_search`]).
    pub(crate) pair_search: crate::contact::PairSearch,
}

impl GpuSolver {
    /// Whether `model` fits a device with `limits` ([`GpuError::TooLarge`] naming the buffer
    /// that does not): checked by [`Self::new`] before anything is packed or uploaded, and
    /// callable first by a caller that would rather keep the model for the CPU solver.
    pub fn check_fits(limits: &wgpu::Limits, model: &Model) -> Result<(), GpuError> {
        let (nf, nc, nb) = (model.faces.len(), model.creases.len(), model.bars.len());
        let sizes = [
            (
                "face and bar forces",
                nf as u64 * bytes::FACE_FORCE + nb as u64 * bytes::BAR_FORCE,
            ),
            ("crease forces", nc as u64 * bytes::CREASE_FORCE),
            ("creases", nc as u64 * bytes::CREASE),
            ("bars", nb as u64 * bytes::BAR),
            // The GPU's gather lists are the model's, item for item.
            (
                "node items",
                model.gather.items.len() as u64 * bytes::NODE_ITEM,
            ),
            ("positions", model.nodes() as u64 * bytes::VEC4),
        ];
        let cap = crate::buffers::binding_cap(limits);
        if let Some((what, bytes)) = sizes.iter().find(|(_, b)| *b > cap) {
            return Err(GpuError::TooLarge(format!(
                "its {what} take {bytes} bytes, over the device's limit of {cap} bytes for one storage buffer (use the CPU solver, or a GPU with larger limits)"
            )));
        }
        // The elements and nodes kernels bind 8 storage buffers: WebGPU's default limit.
        if limits.max_storage_buffers_per_shader_stage < 8 {
            return Err(GpuError::TooLarge(format!(
                "the device allows {} storage buffers per shader stage and the solver needs 8 (WebGPU's default)",
                limits.max_storage_buffers_per_shader_stage
            )));
        }
        Ok(())
    }

    /// Uploads the model at its starting state (velocities 0, θ as measured).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        model: Model,
        params: Params,
    ) -> Result<GpuSolver, GpuError> {
        params.validate().map_err(SolverError::from)?;
        Self::check_fits(&device.limits(), &model)?;
        let fixed = model.fixed.clone();
        let packed = pack(&model, &fixed);
        let (nf, nc, nb) = (model.faces.len(), model.creases.len(), model.bars.len());
        let gp = gpu_params(&model, &params);
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("params"),
            contents: bytemuck::bytes_of(&gp),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let none = wgpu::BufferUsages::empty();
        let pos = storage(
            device,
            "pos",
            bytemuck::cast_slice(&vec4s(&to_gpu(&model.rest, &packed.node_of))),
            // A renderer draws from it as a vertex buffer (`position_buffer`).
            wgpu::BufferUsages::VERTEX,
        );
        let vel = storage(
            device,
            "vel",
            bytemuck::cast_slice(&vec![[0f32; 4]; model.nodes()]),
            none,
        );
        let theta = storage(
            device,
            "theta",
            bytemuck::cast_slice(&to_gpu(
                &model.initial_theta(params.fold_percent),
                &packed.crease_of,
            )),
            none,
        );
        let bars = storage(device, "bars", bytemuck::cast_slice(&packed.bars), none);
        let creases = storage(
            device,
            "creases",
            bytemuck::cast_slice(&packed.creases),
            none,
        );
        let faces = storage(device, "faces", bytemuck::cast_slice(&packed.faces), none);
        let zeros = |n: usize| vec![[0f32; 4]; n];
        let elem_force = storage(
            device,
            "elem_force",
            bytemuck::cast_slice(&zeros(3 * nf + nb)),
            none,
        );
        let crease_force = storage(
            device,
            "crease_force",
            bytemuck::cast_slice(&zeros(2 * nc)),
            none,
        );
        let node_range = storage(
            device,
            "node_range",
            bytemuck::cast_slice(&packed.node_range),
            none,
        );
        let node_items = storage(
            device,
            "node_items",
            bytemuck::cast_slice(&packed.node_items),
            none,
        );
        let (gx, gy) = groups(model.nodes() as u32);
        let partials = storage(
            device,
            "partials",
            bytemuck::cast_slice(&vec![[0f32; 4]; (gx * gy) as usize]),
            none,
        );
        let strain = storage(
            device,
            "strain",
            bytemuck::cast_slice(&vec![0f32; model.nodes()]),
            none,
        );

        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("solver.wgsl"),
            source: wgpu::ShaderSource::Wgsl(crate::layout::SOLVER_WGSL.into()),
        });
        let make = |entry: &str, bindings: &[(u32, &wgpu::Buffer)]| {
            let p = pipeline(device, &module, entry);
            let bg = bind_group(device, entry, &p, bindings);
            (p, bg)
        };
        let elements = make(
            "elements",
            &[
                (binding::PARAMS, &uniform),
                (binding::POS, &pos),
                (binding::VEL, &vel),
                (binding::THETA, &theta),
                (binding::BARS, &bars),
                (binding::CREASES, &creases),
                (binding::FACES, &faces),
                (binding::ELEM_FORCE, &elem_force),
                (binding::CREASE_FORCE, &crease_force),
            ],
        );
        let nodes = make(
            "nodes",
            &[
                (binding::PARAMS, &uniform),
                (binding::POS, &pos),
                (binding::VEL, &vel),
                (binding::ELEM_FORCE, &elem_force),
                (binding::NODE_RANGE, &node_range),
                (binding::NODE_ITEMS, &node_items),
                (binding::CREASE_FORCE, &crease_force),
            ],
        );
        let reduce = make(
            "reduce",
            &[
                (binding::PARAMS, &uniform),
                (binding::POS, &pos),
                (binding::VEL, &vel),
                (binding::BARS, &bars),
                (binding::NODE_RANGE, &node_range),
                (binding::NODE_ITEMS, &node_items),
                (binding::PARTIALS, &partials),
                (binding::STRAIN, &strain),
            ],
        );
        let published = if packed.keeps_node_order() {
            None
        } else {
            let model_pos = storage(
                device,
                "model_pos",
                bytemuck::cast_slice(&vec4s(&model.rest)),
                wgpu::BufferUsages::VERTEX,
            );
            let node_at = storage(
                device,
                "node_at",
                bytemuck::cast_slice(&packed.node_at),
                none,
            );
            let (p, bg) = make(
                "publish",
                &[
                    (binding::PARAMS, &uniform),
                    (binding::POS, &pos),
                    (binding::MODEL_POS, &model_pos),
                    (binding::NODE_AT, &node_at),
                ],
            );
            Some((model_pos, p, bg))
        };
        Ok(GpuSolver {
            device: device.clone(),
            queue: queue.clone(),
            model,
            params,
            packed,
            fixed,
            steps: 0,
            batch: 1000,
            uniform,
            pos,
            vel,
            theta,
            creases,
            elem_force,
            crease_force,
            node_range,
            node_items,
            partials,
            strain,
            elements,
            nodes,
            reduce,
            published,
            module,
            contact: None,
            pair_search: crate::contact::PairSearch::Auto,
        })
    }

    /// How many steps one submission records (default 1,000; at least 1).
    pub fn set_batch(&mut self, steps: u64) {
        self.batch = steps.max(1);
    }

    /// The node positions as `vec4<f32>` (w = 0), model units, in model order: a renderer
    /// can draw from it with the mesh's own indices (it has `VERTEX` usage as well as
    /// `STORAGE`). Up to date after every batch of steps and
    /// every [`Self::write_state`] or [`Self::drag_node`].
    pub fn position_buffer(&self) -> &wgpu::Buffer {
        self.published.as_ref().map_or(&self.pos, |p| &p.0)
    }

    /// The GPU's node order: its node k is model node `node_order()[k]` (the identity where
    /// the model's order was kept; see `layout::Packed`).
    pub fn node_order(&self) -> &[u32] {
        &self.packed.node_of
    }

    /// Records the copy of the positions into model order, where there is one.
    pub(crate) fn encode_publish(&self, pass: &mut wgpu::ComputePass<'_>) {
        if let Some((_, pipeline, bind)) = &self.published {
            let (nx, ny) = groups(self.model.nodes() as u32);
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bind, &[]);
            pass.dispatch_workgroups(nx, ny, 1);
        }
    }

    pub(crate) fn publish(&self) {
        if self.published.is_some() {
            let mut enc = self.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                self.encode_publish(&mut pass);
            }
            self.queue.submit([enc.finish()]);
        }
    }

    /// Workgroups of the `elements` kernel: a thread per face, crease and bar index.
    pub(crate) fn element_groups(&self) -> (u32, u32) {
        let m = &self.model;
        groups(m.faces.len().max(m.creases.len()).max(m.bars.len()) as u32)
    }

    fn encode_steps(&self, pass: &mut wgpu::ComputePass<'_>, n: u64) {
        let (ex, ey) = self.element_groups();
        let (nx, ny) = groups(self.model.nodes() as u32);
        for _ in 0..n {
            if self.encode_contact_step(pass) {
                continue;
            }
            pass.set_pipeline(&self.elements.0);
            pass.set_bind_group(0, &self.elements.1, &[]);
            pass.dispatch_workgroups(ex, ey, 1);
            pass.set_pipeline(&self.nodes.0);
            pass.set_bind_group(0, &self.nodes.1, &[]);
            pass.dispatch_workgroups(nx, ny, 1);
        }
    }

    /// Records and submits `n` steps (`batch` per submission) without waiting for them or
    /// checking the result: for benchmarks and for callers that check later.
    pub fn submit_steps(&mut self, n: u64) {
        let mut left = n;
        while left > 0 {
            let k = left.min(self.batch);
            let mut enc = self.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                self.encode_steps(&mut pass, k);
                self.encode_publish(&mut pass);
            }
            self.queue.submit([enc.finish()]);
            left -= k;
            self.steps += k;
        }
    }

    fn check(&self, s: &Stats) -> Result<(), SolverError> {
        self.check_stats(self.steps, s)
    }
}

impl Solver for GpuSolver {
    fn model(&self) -> &Model {
        &self.model
    }

    fn params(&self) -> &Params {
        &self.params
    }

    /// One uniform upload; nothing is rebuilt.
    fn set_params(&mut self, params: Params) -> Result<(), SolverError> {
        params.validate()?;
        let old_fold = self.params.fold_stiffness as f64;
        self.params = params;
        let gp = gpu_params(&self.model, &params);
        self.queue
            .write_buffer(&self.uniform, 0, bytemuck::bytes_of(&gp));
        self.contact_follow_params(old_fold);
        Ok(())
    }

    fn set_crease_targets(&mut self, targets: &[f32]) -> Result<(), SolverError> {
        self.model.check_crease_targets(targets)?;
        self.model.crease_target = targets.to_vec();
        for (c, &i) in self.packed.creases.iter_mut().zip(&self.packed.crease_of) {
            c.goal = targets[i as usize];
        }
        self.queue
            .write_buffer(&self.creases, 0, bytemuck::cast_slice(&self.packed.creases));
        Ok(())
    }

    fn dt(&self) -> f32 {
        self.model.dt(&self.params)
    }

    fn steps(&self) -> u64 {
        self.steps
    }

    /// `batch` steps per submission, then one reduction on the GPU serves both the
    /// divergence check and the probe.
    fn advance(&mut self, n: u64) -> Result<Probe, SolverError> {
        if self.contact.is_some() {
            self.advance_contact(n)?;
        } else {
            self.submit_steps(n);
        }
        let s = self.stats()?;
        self.check(&s)?;
        Ok(s.probe())
    }

    fn probe(&self) -> Result<Probe, SolverError> {
        Ok(self.stats()?.probe())
    }

    fn read_state(&self) -> Result<State, SolverError> {
        Ok(State {
            pos: self.read_nodes(&self.pos)?,
            vel: self.read_nodes(&self.vel)?,
            theta: self.read_theta()?,
            steps: self.steps,
        })
    }

    fn write_state(&mut self, state: &State) -> Result<(), SolverError> {
        bar_hinge::check_state(&self.model, state)?;
        let of = &self.packed.node_of;
        self.queue.write_buffer(
            &self.pos,
            0,
            bytemuck::cast_slice(&vec4s(&to_gpu(&state.pos, of))),
        );
        self.queue.write_buffer(
            &self.vel,
            0,
            bytemuck::cast_slice(&vec4s(&to_gpu(&state.vel, of))),
        );
        if !state.theta.is_empty() {
            // (Zero-length writes are not allowed.)
            let theta = to_gpu(&state.theta, &self.packed.crease_of);
            self.queue
                .write_buffer(&self.theta, 0, bytemuck::cast_slice(&theta));
        }
        self.steps = state.steps;
        self.contact_state_written();
        self.publish();
        Ok(())
    }

    /// Computed on the GPU.
    fn node_strain(&self) -> Result<Vec<f32>, SolverError> {
        self.run_reduce();
        let raw = self.read(&self.strain, (self.model.nodes() * 4) as u64)?;
        Ok(to_model(
            bytemuck::cast_slice::<u8, f32>(&raw),
            &self.packed.node_of,
        ))
    }

    /// θ read back, the error summed on the CPU.
    fn fold_angle_rms_error_deg(&self) -> Result<f64, SolverError> {
        Ok(bar_hinge::metrics::fold_angle_rms_error_deg(
            &self.model,
            &self.read_theta()?,
            self.params.fold_percent,
        ))
    }

    fn set_fixed(&mut self, node: usize, fixed: bool) -> Result<(), SolverError> {
        if node >= self.fixed.len() {
            return Err(SolverError::BadNode(node));
        }
        self.fixed[node] = fixed || self.model.fixed[node];
        let k = self.packed.node_at[node] as usize;
        let mut r = self.packed.node_range[k];
        r.fixed = self.fixed[node] as u32;
        self.packed.node_range[k] = r;
        self.queue.write_buffer(
            &self.node_range,
            k as u64 * bytes::NODE_RANGE,
            bytemuck::bytes_of(&r),
        );
        Ok(())
    }

    fn drag_node(&mut self, node: usize, to: Vec3) -> Result<(), SolverError> {
        self.set_fixed(node, true)?;
        let k = self.packed.node_at[node] as usize;
        self.queue.write_buffer(
            &self.pos,
            k as u64 * bytes::VEC4,
            bytemuck::cast_slice(&[to.x, to.y, to.z, 0.0]),
        );
        self.queue.write_buffer(
            &self.vel,
            k as u64 * bytes::VEC4,
            bytemuck::cast_slice(&[0f32; 4]),
        );
        self.publish();
        Ok(())
    }
}
