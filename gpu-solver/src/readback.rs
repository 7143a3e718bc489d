//! Reading the GPU's buffers back: raw copies through a staging buffer, the state in model
//! order, and the GPU-side reductions ([`crate::Stats`]).

use crate::buffers::{groups, to_model};
use crate::error::GpuError;
use crate::solver::GpuSolver;
use crate::stats::Stats;
use glam::Vec3;

/// Maps a staging buffer that a submitted copy writes, waits for it, and returns its bytes
/// (the buffer unmapped again).
pub(crate) fn read_mapped(device: &wgpu::Device, buf: &wgpu::Buffer) -> Result<Vec<u8>, GpuError> {
    let (tx, rx) = std::sync::mpsc::channel();
    buf.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| GpuError::Readback(e.to_string()))?;
    rx.recv()
        .map_err(|e| GpuError::Readback(e.to_string()))?
        .map_err(|e| GpuError::Readback(e.to_string()))?;
    let data = buf
        .get_mapped_range(..)
        .map_err(|e| GpuError::Readback(e.to_string()))?
        .to_vec();
    buf.unmap();
    Ok(data)
}

impl GpuSolver {
    pub(crate) fn read(&self, buf: &wgpu::Buffer, bytes: u64) -> Result<Vec<u8>, GpuError> {
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: bytes.max(4),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(buf, 0, &staging, 0, bytes.max(4));
        self.queue.submit([enc.finish()]);
        let data = read_mapped(&self.device, &staging)?;
        Ok(data[..bytes as usize].to_vec())
    }

    pub(crate) fn read_vec3(&self, buf: &wgpu::Buffer, n: usize) -> Result<Vec<Vec3>, GpuError> {
        let raw = self.read(buf, (n * 16) as u64)?;
        let f: &[[f32; 4]] = bytemuck::cast_slice(&raw);
        Ok(f.iter().map(|v| Vec3::new(v[0], v[1], v[2])).collect())
    }

    /// A per-node buffer of `vec4`s, in model order.
    pub(crate) fn read_nodes(&self, buf: &wgpu::Buffer) -> Result<Vec<Vec3>, GpuError> {
        let gpu = self.read_vec3(buf, self.model.nodes())?;
        Ok(to_model(&gpu, &self.packed.node_of))
    }

    /// θ, in model order.
    pub(crate) fn read_theta(&self) -> Result<Vec<f32>, GpuError> {
        let raw = self.read(&self.theta, (self.model.creases.len() * 4) as u64)?;
        Ok(to_model(
            bytemuck::cast_slice::<u8, f32>(&raw),
            &self.packed.crease_of,
        ))
    }

    pub(crate) fn run_reduce(&self) {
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
        Ok(self.stats_of(bytemuck::cast_slice(&raw)))
    }

    /// The stats from the reduction's partial sums (one `vec4` per workgroup).
    fn stats_of(&self, parts: &[[f32; 4]]) -> Stats {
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
        s
    }

    /// Starts reading the state and the stats back without waiting for them: the reduction
    /// runs, then one copy of positions, velocities, θ and the partial sums into a staging
    /// buffer that is mapped when the GPU gets there. [`PendingRead::try_take`] returns them
    /// once mapped. For callers that must not block: a web page, where nothing may wait on
    /// the GPU and the browser maps buffers between frames.
    pub fn start_read(&self) -> PendingRead {
        self.run_reduce();
        let n = self.model.nodes() as u64;
        let (gx, gy) = groups(n as u32);
        let nodes = (n * 16).max(16);
        let theta = (self.model.creases.len() as u64 * 4).max(4);
        let parts = (gx * gy) as u64 * 16;
        // Each piece at a multiple of 16 bytes (copies need multiples of 4).
        let at = [0, nodes, 2 * nodes, 2 * nodes + theta.next_multiple_of(16)];
        let size = at[3] + parts;
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("pending read"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(&self.pos, 0, &staging, at[0], nodes);
        enc.copy_buffer_to_buffer(&self.vel, 0, &staging, at[1], nodes);
        enc.copy_buffer_to_buffer(&self.theta, 0, &staging, at[2], theta);
        enc.copy_buffer_to_buffer(&self.partials, 0, &staging, at[3], parts);
        self.queue.submit([enc.finish()]);
        let mapped = std::sync::Arc::new(std::sync::Mutex::new(None));
        let flag = mapped.clone();
        staging.map_async(wgpu::MapMode::Read, .., move |r| {
            if let Ok(mut m) = flag.lock() {
                *m = Some(r.map_err(|e| e.to_string()));
            }
        });
        PendingRead {
            staging,
            at,
            steps: self.steps,
            mapped,
        }
    }
}

/// A read of the state and stats in flight ([`GpuSolver::start_read`]).
pub struct PendingRead {
    staging: wgpu::Buffer,
    /// Where positions, velocities, θ and the partial sums start in the staging buffer.
    at: [u64; 4],
    /// The solver's step count when the read was started.
    steps: u64,
    mapped: std::sync::Arc<std::sync::Mutex<Option<Result<(), String>>>>,
}

impl PendingRead {
    /// The state (model order) and stats at the time of [`GpuSolver::start_read`], once the
    /// buffer is mapped; `None` while it is not yet. Polls the device without waiting (a
    /// browser maps it on its own). Ask `solver` again after it has been answered and the
    /// answer is the same bits.
    pub fn try_take(
        &self,
        solver: &GpuSolver,
    ) -> Option<Result<(bar_hinge::State, Stats), GpuError>> {
        let _ = solver.device.poll(wgpu::PollType::Poll);
        let done = self.mapped.lock().ok()?.clone()?;
        Some(done.map_err(GpuError::Readback).and_then(|()| {
            let data = self
                .staging
                .get_mapped_range(..)
                .map_err(|e| GpuError::Readback(e.to_string()))?
                .to_vec();
            let n = solver.model.nodes();
            let nodes = |at: u64| -> Vec<Vec3> {
                let f: &[[f32; 4]] = bytemuck::cast_slice(&data[at as usize..at as usize + n * 16]);
                let gpu: Vec<Vec3> = f.iter().map(|v| Vec3::new(v[0], v[1], v[2])).collect();
                to_model(&gpu, &solver.packed.node_of)
            };
            let nc = solver.model.creases.len();
            let theta: &[f32] =
                bytemuck::cast_slice(&data[self.at[2] as usize..self.at[2] as usize + nc * 4]);
            let parts: &[[f32; 4]] = bytemuck::cast_slice(&data[self.at[3] as usize..]);
            let state = bar_hinge::State {
                pos: nodes(self.at[0]),
                vel: nodes(self.at[1]),
                theta: to_model(theta, &solver.packed.crease_of),
                steps: self.steps,
            };
            Ok((state, solver.stats_of(parts)))
        }))
    }
}

impl GpuSolver {
    /// Checks stats read by [`PendingRead`] as [`Solver::advance`](bar_hinge::Solver) does
    /// its own: [`bar_hinge::divergence`]'s rule at the step count they were read at.
    pub fn check_stats(&self, steps: u64, s: &Stats) -> Result<(), bar_hinge::SolverError> {
        bar_hinge::divergence(
            steps,
            s.finite,
            s.max_radius,
            s.global_error_percent,
            self.model.min_bar(),
        )?;
        Ok(())
    }

    /// Waits until the GPU has finished everything submitted.
    pub fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Readback(e.to_string()))
    }
}
