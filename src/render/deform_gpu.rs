//! The face deformation as a compute shader: the rig's tables are uploaded once, each frame
//! uploads 68 displacements and the rotations of its rigid parts and head, and one dispatch writes the deformed positions
//! into a storage buffer the renderer can draw from (or that `read_back` copies to the CPU).

use super::gpu::{GpuContext, RenderError};
use crate::face::FaceRig;
use crate::mpeg4::FapFrame;
use crate::mpeg4::fap::FAP_COUNT;
use wgpu::util::DeviceExt as _;

/// Rigid turns the shader holds: two eyeballs, the lower teeth and the tongue.
const MAX_TURNS: usize = 4;

/// The shader's `Frame` uniform.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameUniform {
    displacement: [[f32; 4]; FAP_COUNT],
    eye_rows: [[f32; 4]; 3 * MAX_TURNS],
    eye_centres: [[f32; 4]; MAX_TURNS],
    head_rows: [[f32; 4]; 3],
    head_pivot: [f32; 4],
    vertex_count: u32,
    _pad: [u32; 3],
}

/// A rig on the GPU.
pub struct GpuDeformer {
    pipeline: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
    frame: wgpu::Buffer,
    /// Deformed positions (vec4 per vertex), usable as a vertex or storage buffer.
    pub deformed: wgpu::Buffer,
    vertex_count: u32,
}

fn rows(m: [[f32; 3]; 3]) -> [[f32; 4]; 3] {
    m.map(|r| [r[0], r[1], r[2], 0.0])
}

impl GpuDeformer {
    /// Uploads a rig and builds the pipeline (shader validated by wgpu).
    pub fn new(gpu: &GpuContext, rig: &FaceRig) -> GpuDeformer {
        let t = rig.gpu_tables();
        let device = &gpu.device;
        let storage = |label: &str, bytes: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let rest: Vec<[f32; 4]> = t.rest.iter().map(|p| [p[0], p[1], p[2], 1.0]).collect();
        let influences: Vec<[u32; 2]> = if t.influences.is_empty() {
            vec![[0, 0]]
        } else {
            t.influences.iter().map(|(f, w)| [*f, w.to_bits()]).collect()
        };
        let rest_buf = storage("rest", bytemuck::cast_slice(&rest));
        let offsets_buf = storage("offsets", bytemuck::cast_slice(&t.offsets));
        let influences_buf = storage("influences", bytemuck::cast_slice(&influences));
        let eyes_buf = storage("eye_of_vertex", bytemuck::cast_slice(&t.eye_of_vertex));
        let frame = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let deformed = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("deformed"),
            size: (rest.len().max(1) * 16) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("deform.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/deform.wgsl").into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("deform"),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let layout = pipeline.get_bind_group_layout(0);
        fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
            wgpu::BindGroupEntry { binding, resource: buffer.as_entire_binding() }
        }
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("deform"),
            layout: &layout,
            entries: &[
                entry(0, &rest_buf),
                entry(1, &offsets_buf),
                entry(2, &influences_buf),
                entry(3, &eyes_buf),
                entry(4, &frame),
                entry(5, &deformed),
            ],
        });
        GpuDeformer { pipeline, bind_group, frame, deformed, vertex_count: rest.len() as u32 }
    }

    /// Records the deformation of `frame` (uploads its transforms, dispatches the shader).
    pub fn deform(&self, gpu: &GpuContext, rig: &FaceRig, frame: &FapFrame) {
        let t = rig.frame_transforms(frame);
        let identity = [[1.0f32, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut u = FrameUniform {
            displacement: t.displacement.map(|d| [d[0], d[1], d[2], 0.0]),
            eye_rows: [[0.0; 4]; 3 * MAX_TURNS],
            eye_centres: [[0.0; 4]; MAX_TURNS],
            head_rows: rows(t.head.0),
            head_pivot: [t.head.1[0], t.head.1[1], t.head.1[2], 0.0],
            vertex_count: self.vertex_count,
            _pad: [0; 3],
        };
        for k in 0..MAX_TURNS {
            let (m, c) = t.turns.get(k).copied().unwrap_or((identity, [0.0; 3]));
            let r = rows(m);
            u.eye_rows[3 * k..3 * k + 3].copy_from_slice(&r);
            u.eye_centres[k] = [c[0], c[1], c[2], 0.0];
        }
        gpu.queue.write_buffer(&self.frame, 0, bytemuck::bytes_of(&u));
        let mut encoder = gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("deform") });
        {
            let mut pass = encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("deform"), timestamp_writes: None });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.dispatch_workgroups(self.vertex_count.div_ceil(64), 1, 1);
        }
        gpu.queue.submit([encoder.finish()]);
    }

    /// Copies the deformed positions back to the CPU (tests, exports).
    pub fn read_back(&self, gpu: &GpuContext) -> Result<Vec<[f32; 3]>, RenderError> {
        let size = self.deformed.size();
        let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder =
            gpu.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
        encoder.copy_buffer_to_buffer(&self.deformed, 0, &staging, 0, size);
        gpu.queue.submit([encoder.finish()]);
        let bytes = gpu.read_mapped(&staging)?;
        let data: Vec<[f32; 4]> = bytes
            .chunks_exact(16)
            .map(|c| std::array::from_fn(|k| f32::from_le_bytes([c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]])))
            .collect();
        Ok(data.iter().take(self.vertex_count as usize).map(|p| [p[0], p[1], p[2]]).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::{FeaturePointMap, parse_obj};
    use crate::mpeg4::FapId;

    #[test]
    fn gpu_deformation_matches_the_cpu_reference() {
        let gpu = match GpuContext::new_headless() {
            Ok(g) => g,
            Err(e) => {
                crate::testing::skip(&format!("no GPU adapter, not even software Vulkan: {e}"));
                return;
            }
        };
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman");
        let obj = std::fs::read_to_string(dir.join("makehuman_head.obj")).unwrap();
        let mesh = parse_obj(&obj).unwrap();
        let map =
            FeaturePointMap::parse(&std::fs::read_to_string(dir.join("makehuman_head.fp.json")).unwrap()).unwrap();
        let rig = FaceRig::new(&mesh, &map).unwrap();
        let deformer = GpuDeformer::new(&gpu, &rig);
        let mut frame = FapFrame::NEUTRAL;
        for (n, v) in [
            (3u8, 700.0f32),
            (12, 200.0),
            (19, 1024.0),
            (23, 20_000.0),
            (26, -10_000.0),
            (31, 150.0),
            (48, 4000.0),
            (49, -3000.0),
            (50, 2000.0),
        ] {
            frame.set(FapId::new(n).unwrap(), v);
        }
        deformer.deform(&gpu, &rig, &frame);
        let gpu_positions = deformer.read_back(&gpu).unwrap();
        let mut cpu = Vec::new();
        rig.deform(&frame, &mut cpu);
        assert_eq!(gpu_positions.len(), cpu.len());
        let worst = gpu_positions
            .iter()
            .zip(&cpu)
            .map(|(g, c)| (0..3).map(|k| (g[k] - c[k]).abs()).fold(0.0f32, f32::max))
            .fold(0.0f32, f32::max);
        // Model units are decimetres here; 1e-5 dm is a micrometre.
        assert!(worst < 1e-5, "GPU and CPU differ by up to {worst} on {}", gpu.adapter_name);
    }
}
