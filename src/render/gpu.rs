//! A headless wgpu device: any adapter wgpu finds (on a machine without a GPU, Mesa's lavapipe
//! Vulkan or llvmpipe GL), or a clear error saying what to install.

use thiserror::Error;

/// Errors of the GPU layer.
#[derive(Debug, Error)]
pub enum RenderError {
    /// No adapter at all.
    #[error(
        "no GPU adapter found ({0}); on a machine without a GPU install software Vulkan: sudo apt-get install mesa-vulkan-drivers libvulkan1"
    )]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("the GPU adapter refused a device: {0}")]
    NoDevice(String),
    /// Reading results back failed.
    #[error("reading from the GPU failed: {0}")]
    Readback(String),
}

/// A device and its queue.
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What the adapter is ("llvmpipe (LLVM ...)", a GPU's name).
    pub adapter_name: String,
    /// Whether the adapter is a software rasteriser running on the CPU.
    pub is_software: bool,
}

impl GpuContext {
    /// Opens the default adapter without a window (WGPU_BACKEND picks a backend).
    pub fn new_headless() -> Result<GpuContext, RenderError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
            .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let (adapter_name, is_software) = (info.name, info.device_type == wgpu::DeviceType::Cpu);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default()))
            .map_err(|e| RenderError::NoDevice(e.to_string()))?;
        Ok(GpuContext { device, queue, adapter_name, is_software })
    }
}

impl GpuContext {
    /// Waits for the submitted work, maps a MAP_READ buffer and returns its bytes (then unmaps).
    pub fn read_mapped(&self, buffer: &wgpu::Buffer) -> Result<Vec<u8>, RenderError> {
        let (tx, rx) = std::sync::mpsc::channel();
        buffer.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        let failed = |e: &dyn std::fmt::Display| RenderError::Readback(e.to_string());
        self.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| failed(&e))?;
        rx.recv().map_err(|e| failed(&e))?.map_err(|e| failed(&e))?;
        let bytes = buffer.get_mapped_range(..).map_err(|e| failed(&e))?.to_vec();
        buffer.unmap();
        Ok(bytes)
    }
}

/// A bind group layout of one filterable 2D texture (binding 0) and its sampler (binding 1),
/// read by fragment shaders: the face's colour textures, the viewport's blit.
pub fn sampled_texture_layout(device: &wgpu::Device, label: &str) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: true },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                count: None,
            },
        ],
    })
}
