//! Choosing an adapter and opening a device: [`GpuContext`].

use crate::error::GpuError;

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
            // Timestamps, where the adapter has them, for GpuSolver::kernel_times; 64-bit
            // floats in shaders, where it has them, for GpuCg.
            required_features: adapter.features()
                & (wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::SHADER_F64),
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
