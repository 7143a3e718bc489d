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

    /// Waits until the GPU has finished everything submitted.
    pub fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Readback(e.to_string()))
    }
}
