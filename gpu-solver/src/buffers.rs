//! Small helpers for the solver's buffers: creating storage buffers, converting between the
//! model's order and the GPU's, and workgroup counts.

use crate::layout::WORKGROUP_SIZE;
use glam::Vec3;
use wgpu::util::DeviceExt;

/// `gpu` (in the GPU's order, `of[k]` the model index of entry k) in model order.
pub(crate) fn to_model<T: Copy + Default>(gpu: &[T], of: &[u32]) -> Vec<T> {
    let mut out = vec![T::default(); of.len()];
    for (&i, &v) in of.iter().zip(gpu) {
        out[i as usize] = v;
    }
    out
}

/// `model` (in model order) in the GPU's order.
pub(crate) fn to_gpu<T: Copy>(model: &[T], of: &[u32]) -> Vec<T> {
    of.iter().map(|&i| model[i as usize]).collect()
}

pub(crate) fn storage(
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

pub(crate) fn vec4s(v: &[Vec3]) -> Vec<[f32; 4]> {
    v.iter().map(|p| [p.x, p.y, p.z, 0.0]).collect()
}

/// The largest storage binding a device with `limits` takes: its binding limit or its
/// buffer limit, whichever is smaller.
pub(crate) fn binding_cap(limits: &wgpu::Limits) -> u64 {
    limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size)
}

/// Workgroup counts covering `n` threads, folded into y past the 65,535 limit of x.
pub(crate) fn groups(n: u32) -> (u32, u32) {
    let g = n.div_ceil(WORKGROUP_SIZE).max(1);
    if g <= 65_535 {
        (g, 1)
    } else {
        (65_535, g.div_ceil(65_535))
    }
}

/// The compute pipeline of `entry` in `module`, its layout taken from the shader.
pub(crate) fn pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    entry: &str,
) -> wgpu::ComputePipeline {
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: None,
        module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

/// A bind group for group 0 of `pipeline`: each buffer whole, at its binding.
pub(crate) fn bind_group(
    device: &wgpu::Device,
    label: &str,
    pipeline: &wgpu::ComputePipeline,
    bindings: &[(u32, &wgpu::Buffer)],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = bindings
        .iter()
        .map(|(b, buf)| wgpu::BindGroupEntry {
            binding: *b,
            resource: buf.as_entire_binding(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &entries,
    })
}
