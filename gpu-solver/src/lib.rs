//! # gpu-solver: the explicit bar-and-hinge solver in wgpu compute shaders
//!
//! The fourth stage: bar-hinge's [`Model`] packed into storage buffers (see [`layout`]) and
//! stepped by the WGSL kernels in `solver.wgsl`, two dispatches a step (every element's forces,
//! then every node's gather and integration), with no float atomics and no caps on how many
//! bars, creases or faces meet at a node. Many steps are recorded into one command encoder and
//! submitted together ([`GpuSolver::set_batch`]); parameters live in a uniform buffer, so
//! changing them rebuilds nothing. State comes back only when asked for.
//! [`GpuSolver::kernel_times`] times each kernel on the GPU with timestamp queries (where the
//! device has them), for finding which one falls short of the memory bandwidth.
//!
//! The kernels are twins of bar-hinge's CPU functions ([`bar_hinge::face_forces`],
//! [`bar_hinge::crease_forces`], [`bar_hinge::bar_force`], [`bar_hinge::node_force`]); the tests
//! compare each kernel with its twin and whole runs with the CPU solver.
//!
//! ## Order
//!
//! The buffers hold the model in the solver's own order ([`layout::Packed`]): nodes
//! renumbered as the CPU solver does where the input listed them scattered
//! ([`bar_hinge::order`]), elements sorted by their smallest node, so that neighbouring
//! threads read neighbouring memory. Every index the solver takes or returns is the model's;
//! [`GpuSolver::position_buffer`] is in model order too (a small `publish` kernel copies the
//! positions there after each batch, only where the order changed). On lavapipe a shuffled
//! 263,169-node Miura-ori went from 1,380 to 732 ns per node-step (grid order: 710).
//!
//! ## Limits
//!
//! The element forces live in three arrays (faces, creases, bars) and a crease takes 40
//! bytes, so that a million-node sheet fits storage bindings of 128 MiB (lavapipe's and
//! WebGPU's default limit). The `elements` kernel binds nine storage buffers, one over
//! WebGPU's default of eight: [`GpuContext`] opens its device with the adapter's own limits
//! (Vulkan, Metal and D3D12 adapters allow more), and [`GpuSolver::new`] refuses a device
//! that allows fewer, or a model that does not fit, with [`GpuError::TooLarge`] naming the
//! buffer.
//!
//! ## Adapters
//!
//! [`GpuContext::new`] honours `WGPU_BACKEND` (e.g. `vulkan`, `gl`) and `WGPU_ADAPTER_NAME`
//! (a case-insensitive part of the adapter's name) and reports the adapter it took. With no
//! adapter it says to install a Vulkan driver (Mesa's `mesa-vulkan-drivers` gives a software
//! one, lavapipe) or to use the CPU solver.
//!
//! ## Example
//!
//! ```no_run
//! use bar_hinge::{Model, ModelOptions, Params};
//! # let mesh: crease_mesh::Mesh = unimplemented!();
//! let ctx = gpu_solver::GpuContext::new().expect("a GPU adapter");
//! let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
//! let mut solver = gpu_solver::GpuSolver::new(&ctx.device, &ctx.queue, model, Params::DEFAULT).unwrap();
//! solver.step(10_000).unwrap();
//! let state = solver.read_state().unwrap();
//! println!("{} steps on {}", state.steps, ctx.info.name);
//! ```

pub mod layout;

use bar_hinge::{Convergence, ConvergenceReport, Model, Params, SolverError, State};
use glam::Vec3;
use layout::*;
use wgpu::util::DeviceExt;

/// Why the GPU solver could not run.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter matched.
    #[error("no GPU adapter found{0}: install a Vulkan driver (on Debian/Ubuntu, `apt-get install mesa-vulkan-drivers` gives a software one, lavapipe) or use the CPU solver (--solver cpu)")]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("the GPU adapter {adapter} refused a device: {why}")]
    Device {
        /// The adapter's name.
        adapter: String,
        /// What wgpu said.
        why: String,
    },
    /// The model needs more than the device allows.
    #[error("the model is too large for this GPU: {0}")]
    TooLarge(String),
    /// Reading back a buffer failed.
    #[error("reading back from the GPU failed: {0}")]
    Readback(String),
    /// The simulation diverged, or a parameter or node was bad.
    #[error(transparent)]
    Solver(#[from] SolverError),
}

/// A device, its queue and the adapter they came from.
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's description (name, backend, device type).
    pub info: wgpu::AdapterInfo,
}

impl GpuContext {
    /// Picks an adapter (honouring `WGPU_BACKEND` and `WGPU_ADAPTER_NAME`, preferring a
    /// discrete GPU) and opens a device with the adapter's own limits.
    pub fn new() -> Result<GpuContext, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        let wanted = std::env::var("WGPU_ADAPTER_NAME")
            .ok()
            .map(|s| s.to_lowercase());
        let mut candidates: Vec<wgpu::Adapter> = adapters
            .into_iter()
            .filter(|a| {
                wanted
                    .as_deref()
                    .is_none_or(|w| a.get_info().name.to_lowercase().contains(w))
            })
            .collect();
        let rank = |t: wgpu::DeviceType| match t {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu => 2,
            wgpu::DeviceType::Cpu => 3,
            wgpu::DeviceType::Other => 4,
        };
        candidates.sort_by_key(|a| rank(a.get_info().device_type));
        let Some(adapter) = candidates.into_iter().next() else {
            let filter = match (&wanted, std::env::var("WGPU_BACKEND")) {
                (Some(w), _) => format!(" matching WGPU_ADAPTER_NAME={w:?}"),
                (None, Ok(b)) => format!(" for WGPU_BACKEND={b:?}"),
                _ => String::new(),
            };
            return Err(GpuError::NoAdapter(filter));
        };
        Self::from_adapter(adapter)
    }

    /// Opens a device on a given adapter.
    pub fn from_adapter(adapter: wgpu::Adapter) -> Result<GpuContext, GpuError> {
        let info = adapter.get_info();
        let mut limits = adapter.limits();
        // Keep the texture limits modest so a window surface still works on small devices.
        limits.max_texture_dimension_2d = limits.max_texture_dimension_2d.min(16384);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("origami"),
            required_limits: limits,
            // Timestamps, where the adapter has them, for GpuSolver::kernel_times.
            required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device {
            adapter: info.name.clone(),
            why: e.to_string(),
        })?;
        Ok(GpuContext {
            device,
            queue,
            info,
        })
    }
}

/// GPU-side reductions of the state (sums over workgroups finished on the CPU).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    /// Σ ½ |v|².
    pub kinetic_energy: f64,
    /// max |v|.
    pub max_speed: f32,
    /// Mean node strain, percent (Origami Simulator's global error).
    pub global_error_percent: f32,
    /// max |p|, model radii.
    pub max_radius: f32,
    /// Whether every value was finite.
    pub finite: bool,
}

const WG: u32 = 256;

/// GPU time of each kernel, from timestamp queries ([`GpuSolver::kernel_times`]), with the
/// bytes each must move (every buffer it touches counted once, as in BENCHMARKS.md).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KernelTimes {
    /// Nanoseconds per `elements` dispatch.
    pub elements_ns: f64,
    /// Nanoseconds per `nodes` dispatch.
    pub nodes_ns: f64,
    /// Bytes an `elements` dispatch reads and writes.
    pub elements_bytes: u64,
    /// Bytes a `nodes` dispatch reads and writes.
    pub nodes_bytes: u64,
}

impl KernelTimes {
    /// Achieved bandwidth of the `elements` kernel, GB/s.
    pub fn elements_gb_per_s(&self) -> f64 {
        self.elements_bytes as f64 / self.elements_ns
    }
    /// Achieved bandwidth of the `nodes` kernel, GB/s.
    pub fn nodes_gb_per_s(&self) -> f64 {
        self.nodes_bytes as f64 / self.nodes_ns
    }
}

/// The element forces of one `elements` dispatch, read back (see [`GpuSolver::kernel_elements`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ElementForces {
    /// Per face, the forces on its three corners.
    pub face: Vec<[Vec3; 3]>,
    /// Per crease, the forces on p1, p2, p3, p4.
    pub crease: Vec<[Vec3; 4]>,
    /// Per bar, the force on its first node.
    pub bar: Vec<Vec3>,
    /// θ after the kernel.
    pub theta: Vec<f32>,
    /// The whole element-force array, laid out as [`Model::element_layout`] says.
    pub all: Vec<Vec3>,
}

/// The GPU solver.
pub struct GpuSolver {
    device: wgpu::Device,
    queue: wgpu::Queue,
    model: Model,
    params: Params,
    packed: Packed,
    fixed: Vec<bool>,
    steps: u64,
    batch: u64,
    uniform: wgpu::Buffer,
    pos: wgpu::Buffer,
    vel: wgpu::Buffer,
    theta: wgpu::Buffer,
    face_force: wgpu::Buffer,
    crease_force: wgpu::Buffer,
    bar_force: wgpu::Buffer,
    node_range: wgpu::Buffer,
    partials: wgpu::Buffer,
    strain: wgpu::Buffer,
    elements: (wgpu::ComputePipeline, wgpu::BindGroup),
    nodes: (wgpu::ComputePipeline, wgpu::BindGroup),
    reduce: (wgpu::ComputePipeline, wgpu::BindGroup),
    /// Where the GPU renumbered the nodes: the positions in model order (for renderers) and
    /// the kernel that copies them there after every batch.
    published: Option<(wgpu::Buffer, wgpu::ComputePipeline, wgpu::BindGroup)>,
}

/// `gpu` (in the GPU's order, `of[k]` the model index of entry k) in model order.
fn to_model<T: Copy + Default>(gpu: &[T], of: &[u32]) -> Vec<T> {
    let mut out = vec![T::default(); of.len()];
    for (&i, &v) in of.iter().zip(gpu) {
        out[i as usize] = v;
    }
    out
}

/// `model` (in model order) in the GPU's order.
fn to_gpu<T: Copy>(model: &[T], of: &[u32]) -> Vec<T> {
    of.iter().map(|&i| model[i as usize]).collect()
}

fn storage(
    device: &wgpu::Device,
    label: &str,
    bytes: &[u8],
    extra: wgpu::BufferUsages,
) -> wgpu::Buffer {
    // Zero-length bindings are invalid: pad empty arrays to one element of 16 bytes.
    let zero = [0u8; 16];
    let contents = if bytes.is_empty() { &zero[..] } else { bytes };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents,
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_DST
            | wgpu::BufferUsages::COPY_SRC
            | extra,
    })
}

fn vec4s(v: &[Vec3]) -> Vec<[f32; 4]> {
    v.iter().map(|p| [p.x, p.y, p.z, 0.0]).collect()
}

/// Workgroup counts covering `n` threads, folded into y past the 65,535 limit of x.
fn groups(n: u32) -> (u32, u32) {
    let g = n.div_ceil(WG).max(1);
    if g <= 65_535 {
        (g, 1)
    } else {
        (65_535, g.div_ceil(65_535))
    }
}

impl GpuSolver {
    /// Whether `model` fits a device with `limits` ([`GpuError::TooLarge`] naming the buffer
    /// that does not): checked by [`Self::new`] before anything is packed or uploaded, and
    /// callable first by a caller that would rather keep the model for the CPU solver.
    pub fn check_fits(limits: &wgpu::Limits, model: &Model) -> Result<(), GpuError> {
        let (nf, nc, nb) = (model.faces.len(), model.creases.len(), model.bars.len());
        let sizes = [
            ("face forces", nf as u64 * 48),
            ("crease forces", nc as u64 * 32),
            ("creases", nc as u64 * 40),
            ("bars", nb as u64 * 16),
            // The GPU's gather lists are the model's, item for item.
            ("node items", model.gather.items.len() as u64 * 4),
            ("positions", model.nodes() as u64 * 16),
        ];
        let cap = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        if let Some((what, bytes)) = sizes.iter().find(|(_, b)| *b > cap) {
            return Err(GpuError::TooLarge(format!(
                "its {what} take {bytes} bytes, over the device's limit of {cap} bytes for one storage buffer (use the CPU solver, or a GPU with larger limits)"
            )));
        }
        // The elements kernel binds 9 storage buffers (WebGPU's default limit is 8; Vulkan,
        // Metal and D3D12 adapters allow more, and GpuContext asks for the adapter's limits).
        if limits.max_storage_buffers_per_shader_stage < 9 {
            return Err(GpuError::TooLarge(format!(
                "the device allows {} storage buffers per shader stage and the solver needs 9: open it with the adapter's limits (GpuContext does)",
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
        params.validate().map_err(SolverError::BadParams)?;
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
            none,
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
        let face_force = storage(
            device,
            "face_force",
            bytemuck::cast_slice(&zeros(3 * nf)),
            none,
        );
        let crease_force = storage(
            device,
            "crease_force",
            bytemuck::cast_slice(&zeros(2 * nc)),
            none,
        );
        let bar_force = storage(device, "bar_force", bytemuck::cast_slice(&zeros(nb)), none);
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

        let module = device.create_shader_module(wgpu::include_wgsl!("solver.wgsl"));
        let make = |entry: &str, bindings: &[(u32, &wgpu::Buffer)]| {
            let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            });
            let entries: Vec<wgpu::BindGroupEntry> = bindings
                .iter()
                .map(|(b, buf)| wgpu::BindGroupEntry {
                    binding: *b,
                    resource: buf.as_entire_binding(),
                })
                .collect();
            let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(entry),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &entries,
            });
            (pipeline, bg)
        };
        let elements = make(
            "elements",
            &[
                (0, &uniform),
                (1, &pos),
                (2, &vel),
                (3, &theta),
                (4, &bars),
                (5, &creases),
                (6, &faces),
                (7, &face_force),
                (14, &crease_force),
                (15, &bar_force),
            ],
        );
        let nodes = make(
            "nodes",
            &[
                (0, &uniform),
                (1, &pos),
                (2, &vel),
                (7, &face_force),
                (8, &node_range),
                (9, &node_items),
                (14, &crease_force),
                (15, &bar_force),
            ],
        );
        let reduce = make(
            "reduce",
            &[
                (0, &uniform),
                (1, &pos),
                (2, &vel),
                (4, &bars),
                (8, &node_range),
                (9, &node_items),
                (10, &partials),
                (11, &strain),
            ],
        );
        let published = if packed.keeps_node_order() {
            None
        } else {
            let model_pos = storage(
                device,
                "model_pos",
                bytemuck::cast_slice(&vec4s(&model.rest)),
                none,
            );
            let node_at = storage(
                device,
                "node_at",
                bytemuck::cast_slice(&packed.node_at),
                none,
            );
            let (p, bg) = make(
                "publish",
                &[(0, &uniform), (1, &pos), (12, &model_pos), (13, &node_at)],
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
            face_force,
            crease_force,
            bar_force,
            node_range,
            partials,
            strain,
            elements,
            nodes,
            reduce,
            published,
        })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The parameters in force.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The time step.
    pub fn dt(&self) -> f32 {
        self.model.dt(&self.params)
    }

    /// How many steps one submission records (default 1,000; at least 1).
    pub fn set_batch(&mut self, steps: u64) {
        self.batch = steps.max(1);
    }

    /// The node positions as `vec4<f32>` (w = 0), model units, in model order: a renderer
    /// can draw from it with the mesh's own indices. Up to date after every batch of steps and
    /// every [`Self::write_state`] or [`Self::drag_node`].
    pub fn position_buffer(&self) -> &wgpu::Buffer {
        self.published.as_ref().map_or(&self.pos, |p| &p.0)
    }

    /// The GPU's node order: its node k is model node `node_order()[k]` (the identity where
    /// the model's order was kept; see [`layout::Packed`]).
    pub fn node_order(&self) -> &[u32] {
        &self.packed.node_of
    }

    /// Records the copy of the positions into model order, where there is one.
    fn encode_publish(&self, pass: &mut wgpu::ComputePass<'_>) {
        if let Some((_, pipeline, bind)) = &self.published {
            let (nx, ny) = groups(self.model.nodes() as u32);
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bind, &[]);
            pass.dispatch_workgroups(nx, ny, 1);
        }
    }

    fn publish(&self) {
        if self.published.is_some() {
            let mut enc = self.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                self.encode_publish(&mut pass);
            }
            self.queue.submit([enc.finish()]);
        }
    }

    /// Changes the parameters (one uniform upload).
    pub fn set_params(&mut self, params: Params) -> Result<(), GpuError> {
        params.validate().map_err(SolverError::BadParams)?;
        self.params = params;
        let gp = gpu_params(&self.model, &params);
        self.queue
            .write_buffer(&self.uniform, 0, bytemuck::bytes_of(&gp));
        Ok(())
    }

    /// Changes only the fold percent.
    pub fn set_fold_percent(&mut self, percent: f32) -> Result<(), GpuError> {
        self.set_params(self.params.with_fold_percent(percent))
    }

    /// Holds a node fixed or releases it (nodes fixed by the model stay fixed).
    pub fn set_fixed(&mut self, node: usize, fixed: bool) -> Result<(), GpuError> {
        if node >= self.fixed.len() {
            return Err(SolverError::BadNode(node).into());
        }
        self.fixed[node] = fixed || self.model.fixed[node];
        let k = self.packed.node_at[node] as usize;
        let mut r = self.packed.node_range[k];
        r.fixed = self.fixed[node] as u32;
        self.packed.node_range[k] = r;
        self.queue
            .write_buffer(&self.node_range, (k * 16) as u64, bytemuck::bytes_of(&r));
        Ok(())
    }

    /// Moves a node and holds it there (dragging) until [`Self::set_fixed`] releases it.
    pub fn drag_node(&mut self, node: usize, to: Vec3) -> Result<(), GpuError> {
        self.set_fixed(node, true)?;
        let k = self.packed.node_at[node] as usize;
        self.queue.write_buffer(
            &self.pos,
            (k * 16) as u64,
            bytemuck::cast_slice(&[to.x, to.y, to.z, 0.0]),
        );
        self.queue
            .write_buffer(&self.vel, (k * 16) as u64, bytemuck::cast_slice(&[0f32; 4]));
        self.publish();
        Ok(())
    }

    /// Workgroups of the `elements` kernel: a thread per face, crease and bar index.
    fn element_groups(&self) -> (u32, u32) {
        let m = &self.model;
        groups(m.faces.len().max(m.creases.len()).max(m.bars.len()) as u32)
    }

    fn encode_steps(&self, pass: &mut wgpu::ComputePass<'_>, n: u64) {
        let (ex, ey) = self.element_groups();
        let (nx, ny) = groups(self.model.nodes() as u32);
        for _ in 0..n {
            pass.set_pipeline(&self.elements.0);
            pass.set_bind_group(0, &self.elements.1, &[]);
            pass.dispatch_workgroups(ex, ey, 1);
            pass.set_pipeline(&self.nodes.0);
            pass.set_bind_group(0, &self.nodes.1, &[]);
            pass.dispatch_workgroups(nx, ny, 1);
        }
    }

    /// Takes `n` steps, `batch` per submission, then checks for divergence on the GPU.
    pub fn step(&mut self, n: u64) -> Result<(), GpuError> {
        self.submit_steps(n);
        let s = self.stats()?;
        self.check(&s)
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

    /// Waits until the GPU has finished everything submitted.
    pub fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Readback(e.to_string()))
    }

    fn check(&self, s: &Stats) -> Result<(), GpuError> {
        bar_hinge::divergence(
            self.steps,
            s.finite,
            s.max_radius,
            s.global_error_percent,
            self.model.min_bar(),
        )?;
        Ok(())
    }

    fn read(&self, buf: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>, GpuError> {
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: bytes.max(4),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(buf, 0, &staging, 0, bytes.max(4));
        self.queue.submit([enc.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let data = staging
            .get_mapped_range(..)
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .to_vec();
        staging.unmap();
        Ok(data[..bytes as usize].to_vec())
    }

    fn read_vec3(&self, buf: &wgpu::Buffer, n: usize) -> Result<Vec<Vec3>, GpuError> {
        let raw = self.read(buf, (n * 16) as u64)?;
        let f: &[[f32; 4]] = bytemuck::cast_slice(&raw);
        Ok(f.iter().map(|v| Vec3::new(v[0], v[1], v[2])).collect())
    }

    /// A per-node buffer of `vec4`s, in model order.
    fn read_nodes(&self, buf: &wgpu::Buffer) -> Result<Vec<Vec3>, GpuError> {
        let gpu = self.read_vec3(buf, self.model.nodes())?;
        Ok(to_model(&gpu, &self.packed.node_of))
    }

    /// θ, in model order.
    fn read_theta(&self) -> Result<Vec<f32>, GpuError> {
        let raw = self.read(&self.theta, (self.model.creases.len() * 4) as u64)?;
        Ok(to_model(
            bytemuck::cast_slice::<u8, f32>(&raw),
            &self.packed.crease_of,
        ))
    }

    /// Reads positions, velocities and θ back.
    pub fn read_state(&self) -> Result<State, GpuError> {
        Ok(State {
            pos: self.read_nodes(&self.pos)?,
            vel: self.read_nodes(&self.vel)?,
            theta: self.read_theta()?,
            steps: self.steps,
        })
    }

    /// Replaces the state on the GPU (model order, as [`Self::read_state`] gives it);
    /// refused ([`SolverError::BadState`]) unless it has one position and velocity per node
    /// and one θ per crease.
    pub fn write_state(&mut self, state: &State) -> Result<(), GpuError> {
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
        self.publish();
        Ok(())
    }

    fn run_reduce(&self) {
        let (gx, gy) = groups(self.model.nodes() as u32);
        let mut enc = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.reduce.0);
            pass.set_bind_group(0, &self.reduce.1, &[]);
            pass.dispatch_workgroups(gx, gy, 1);
        }
        self.queue.submit([enc.finish()]);
    }

    /// Kinetic energy, speed, global error and extent, reduced on the GPU.
    pub fn stats(&self) -> Result<Stats, GpuError> {
        self.run_reduce();
        let (gx, gy) = groups(self.model.nodes() as u32);
        let raw = self.read(&self.partials, (gx * gy * 16) as u64)?;
        let parts: &[[f32; 4]] = bytemuck::cast_slice(&raw);
        let mut s = Stats::default();
        let mut strain = 0.0f64;
        for p in parts {
            s.kinetic_energy += 0.5 * p[0] as f64;
            s.max_speed = s.max_speed.max(p[1]);
            strain += p[2] as f64;
            s.max_radius = s.max_radius.max(p[3]);
        }
        s.global_error_percent = (100.0 * strain / self.model.nodes().max(1) as f64) as f32;
        s.finite = s.kinetic_energy.is_finite()
            && strain.is_finite()
            && s.max_radius < 1e38
            && s.max_speed < 1e38;
        Ok(s)
    }

    /// Per-node strain (mean |ε| of its bars), computed on the GPU.
    pub fn node_strain(&self) -> Result<Vec<f32>, GpuError> {
        self.run_reduce();
        let raw = self.read(&self.strain, (self.model.nodes() * 4) as u64)?;
        Ok(to_model(
            bytemuck::cast_slice::<u8, f32>(&raw),
            &self.packed.node_of,
        ))
    }

    /// Steps until the CPU solver's criterion holds (checked on GPU reductions every
    /// `check_every` steps) or `max_steps` run out.
    pub fn until_converged(&mut self, crit: &Convergence) -> Result<ConvergenceReport, GpuError> {
        let start = self.steps;
        let mut calm = 0;
        let mut last = self.stats()?.global_error_percent;
        while self.steps - start < crit.max_steps {
            let n = crit
                .check_every
                .min(crit.max_steps - (self.steps - start))
                .max(1);
            // One reduction serves both the divergence check and the criterion.
            self.submit_steps(n);
            let s = self.stats()?;
            self.check(&s)?;
            if s.max_speed < crit.max_speed
                && (s.global_error_percent - last).abs() < crit.max_error_change
            {
                calm += 1;
                if calm >= crit.consecutive {
                    return Ok(ConvergenceReport {
                        steps: self.steps - start,
                        converged: true,
                    });
                }
            } else {
                calm = 0;
            }
            last = s.global_error_percent;
        }
        Ok(ConvergenceReport {
            steps: self.steps - start,
            converged: false,
        })
    }

    /// Runs the `elements` kernel alone once and reads its output back (for checking it
    /// against its CPU twins). θ on the GPU is updated as in a step; nothing moves.
    pub fn kernel_elements(&mut self) -> Result<ElementForces, GpuError> {
        let (ex, ey) = self.element_groups();
        let mut enc = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.elements.0);
            pass.set_bind_group(0, &self.elements.1, &[]);
            pass.dispatch_workgroups(ex, ey, 1);
        }
        self.queue.submit([enc.finish()]);
        let (nf, nc, nb) = (
            self.model.faces.len(),
            self.model.creases.len(),
            self.model.bars.len(),
        );
        let faces = self.read_vec3(&self.face_force, 3 * nf)?;
        let raw = self.read(&self.crease_force, (2 * nc * 16) as u64)?;
        let creases: &[[f32; 4]] = bytemuck::cast_slice(&raw);
        let bars = self.read_vec3(&self.bar_force, nb)?;
        // Back to the model's element order, the forces on p3 and p4 formed as the nodes
        // kernel forms them.
        let mut face = vec![[Vec3::ZERO; 3]; nf];
        for (k, &f) in self.packed.face_of.iter().enumerate() {
            face[f as usize] = [faces[3 * k], faces[3 * k + 1], faces[3 * k + 2]];
        }
        let mut crease = vec![[Vec3::ZERO; 4]; nc];
        for (k, &c) in self.packed.crease_of.iter().enumerate() {
            let (a, b) = (creases[2 * k], creases[2 * k + 1]);
            let (fa, fb) = (Vec3::from_slice(&a[..3]), Vec3::from_slice(&b[..3]));
            let (t1, t2) = (a[3], b[3]);
            crease[c as usize] = [
                fa,
                fb,
                -(fa * (1.0 - t1) + fb * (1.0 - t2)),
                -(fa * t1 + fb * t2),
            ];
        }
        let mut bar = vec![Vec3::ZERO; nb];
        for (k, &b) in self.packed.bar_of.iter().enumerate() {
            bar[b as usize] = bars[k];
        }
        let (cb, bb, len) = self.model.element_layout();
        let mut all = vec![Vec3::ZERO; len];
        for (f, c) in face.iter().enumerate() {
            all[3 * f..3 * f + 3].copy_from_slice(c);
        }
        for (c, r) in crease.iter().enumerate() {
            all[cb + 4 * c..cb + 4 * c + 4].copy_from_slice(r);
        }
        all[bb..].copy_from_slice(&bar);
        Ok(ElementForces {
            face,
            crease,
            bar,
            theta: self.read_theta()?,
            all,
        })
    }

    /// Times each kernel on the GPU: `dispatches` `elements` dispatches in one timed pass,
    /// then as many `nodes` dispatches in another, with timestamp queries. `None` where the
    /// device has no `TIMESTAMP_QUERY` ([`GpuContext`] asks for it where the adapter has it).
    /// The state is saved before and written back after, so a run goes on as if this had not
    /// happened.
    pub fn kernel_times(&mut self, dispatches: u32) -> Result<Option<KernelTimes>, GpuError> {
        if !self
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
        {
            return Ok(None);
        }
        let saved = self.read_state()?;
        let n = dispatches.max(1);
        let queries = self.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("kernel times"),
            ty: wgpu::QueryType::Timestamp,
            count: 4,
        });
        let resolved = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("kernel times"),
            size: 32,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        for (k, (kernel, (x, y))) in [
            (&self.elements, self.element_groups()),
            (&self.nodes, groups(self.model.nodes() as u32)),
        ]
        .into_iter()
        .enumerate()
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("timed"),
                timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                    query_set: &queries,
                    beginning_of_pass_write_index: Some(2 * k as u32),
                    end_of_pass_write_index: Some(2 * k as u32 + 1),
                }),
            });
            pass.set_pipeline(&kernel.0);
            pass.set_bind_group(0, &kernel.1, &[]);
            for _ in 0..n {
                pass.dispatch_workgroups(x, y, 1);
            }
        }
        enc.resolve_query_set(&queries, 0..4, &resolved, 0);
        self.queue.submit([enc.finish()]);
        let raw = self.read(&resolved, 32)?;
        let t: &[u64] = bytemuck::cast_slice(&raw);
        let tick = self.queue.get_timestamp_period() as f64;
        let per = |a: u64, b: u64| b.saturating_sub(a) as f64 * tick / n as f64;
        self.write_state(&saved)?;
        let m = &self.model;
        let (nn, nf, nc, nb) = (m.nodes(), m.faces.len(), m.creases.len(), m.bars.len());
        let (nn, nf, nc, nb) = (nn as u64, nf as u64, nc as u64, nb as u64);
        let forces = 48 * nf + 32 * nc + 16 * nb;
        Ok(Some(KernelTimes {
            elements_ns: per(t[0], t[1]),
            nodes_ns: per(t[2], t[3]),
            // Faces, creases (θ read and written), bars, positions and velocities read;
            // the forces written.
            elements_bytes: 32 * nf + 48 * nc + 16 * nb + 32 * nn + forces,
            // Ranges, items and forces read; positions and velocities read and written.
            nodes_bytes: 16 * nn + 4 * self.packed.node_items.len() as u64 + forces + 64 * nn,
        }))
    }

    /// Runs the `nodes` kernel alone once (gather the element forces in the buffer, integrate)
    /// and returns the new positions and velocities.
    pub fn kernel_nodes(&mut self) -> Result<(Vec<Vec3>, Vec<Vec3>), GpuError> {
        let (nx, ny) = groups(self.model.nodes() as u32);
        let mut enc = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.nodes.0);
            pass.set_bind_group(0, &self.nodes.1, &[]);
            pass.dispatch_workgroups(nx, ny, 1);
        }
        self.queue.submit([enc.finish()]);
        Ok((self.read_nodes(&self.pos)?, self.read_nodes(&self.vel)?))
    }
}
