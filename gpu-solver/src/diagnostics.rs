//! Diagnostics: each kernel run alone and its output read back (for the CPU twins to check),
//! and each kernel timed with timestamp queries ([`KernelTimes`]).

use crate::buffers::groups;
use crate::error::GpuError;
use crate::solver::GpuSolver;
use bar_hinge::Solver;
use glam::Vec3;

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
    /// The whole element-force array, laid out as [`Model::element_layout`](bar_hinge::Model::element_layout) says.
    pub all: Vec<Vec3>,
}

impl GpuSolver {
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
        let elems = self.read_vec3(&self.elem_force, 3 * nf + nb)?;
        let (faces, bars) = elems.split_at(3 * nf);
        let raw = self.read(&self.crease_force, (2 * nc * 16) as u64)?;
        let creases: &[[f32; 4]] = bytemuck::cast_slice(&raw);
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
    /// device has no `TIMESTAMP_QUERY` ([`GpuContext`](crate::GpuContext) asks for it where the adapter has it).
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
