//! wgpu: the GPU side of the pipeline. A headless `GpuContext` (software Vulkan or GL where
//! there is no GPU), and the face deformation as a compute shader (`shaders/deform.wgsl`) fed by
//! the CPU rig's tables. Depends on the core (`face`, `mpeg4`); nothing in the core depends on it.

pub mod brows;
pub mod deform_gpu;
pub mod face_renderer;
pub mod face_view;
pub mod folds;
pub mod gpu;
pub mod lashes;
pub mod teeth;

pub use deform_gpu::GpuDeformer;
pub use face_renderer::{Camera, FaceRenderer};
pub use face_view::{FaceView, OpenedFace};
pub use gpu::{GpuContext, RenderError};
