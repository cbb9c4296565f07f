//! Drawing a face offscreen: pipelines (`shaders/face.wgsl`) built once, 4x MSAA with a depth
//! buffer (one sample in draft mode, for playback on a software rasteriser), fed plain
//! per-frame data (positions, normals, colours, texture coordinates) and a camera; the result
//! is read back as an RGBA image, or left on the GPU for the editor's viewport. Vertex and
//! index buffers are kept between frames; a face's colour textures are uploaded once, with
//! their mip levels, and sampled per pixel.

use super::gpu::{GpuContext, RenderError};
use wgpu::util::DeviceExt as _;

const SAMPLES: u32 = 4;
const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// A perspective camera looking at `target` from `eye`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Where the camera is.
    pub eye: [f32; 3],
    /// What it looks at.
    pub target: [f32; 3],
    /// Vertical field of view in radians.
    pub fov_y: f32,
    /// Background colour (linear RGB, alpha).
    pub background: [f32; 4],
}

impl Camera {
    /// Column-major view-projection matrix (right-handed, +y up, depth 0..1 as WebGPU wants),
    /// the near and far planes a tenth and ten times the distance to the target.
    pub fn view_proj(&self, aspect: f32) -> [[f32; 4]; 4] {
        let (eye, target) = (glam::Vec3::from(self.eye), glam::Vec3::from(self.target));
        let view = glam::Mat4::look_at_rh(eye, target, glam::Vec3::Y);
        let distance = (target - eye).length();
        let proj = glam::Mat4::perspective_rh(self.fov_y, aspect, distance * 0.1, distance * 10.0);
        (proj * view).to_cols_array_2d()
    }

    /// Where a point lands in the image, in pixels from the top left.
    pub fn project(&self, p: [f32; 3], width: u32, height: u32) -> (f32, f32) {
        let m = glam::Mat4::from_cols_array_2d(&self.view_proj(width as f32 / height as f32));
        let ndc = m.project_point3(glam::Vec3::from(p));
        ((ndc.x * 0.5 + 0.5) * width as f32, (0.5 - ndc.y * 0.5) * height as f32)
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct CameraUniform {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    background: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    colour: [f32; 4],
    uv: [f32; 2],
    furrow: [f32; 2],
}

/// A run of triangles drawn with one texture (`None`: the vertex colours alone).
#[derive(Clone, Debug, PartialEq)]
pub struct Batch {
    /// Indices into [`Surface::triangles`].
    pub triangles: std::ops::Range<usize>,
    /// Index into [`Surface::images`].
    pub image: Option<u32>,
}

/// One frame's plain data to draw.
#[derive(Clone, Copy)]
pub struct Surface<'a> {
    /// Triangles; the first `culled` face outwards consistently and are drawn without their
    /// back faces, the rest from both sides.
    pub triangles: &'a [[u32; 3]],
    /// See `triangles`.
    pub culled: usize,
    /// Per vertex, where it is.
    pub positions: &'a [[f32; 3]],
    /// Per vertex, its normal.
    pub normals: &'a [[f32; 3]],
    /// Per vertex, linear RGB (times the texture where it has one) and the surface's sheen.
    pub colours: &'a [[f32; 4]],
    /// Per vertex, where it samples its texture; empty when nothing is textured.
    pub uvs: &'a [[f32; 2]],
    /// Per vertex, the depth of the lines drawn across the skin there and where the vertex lies
    /// across them (`folds::ForeheadLines`); empty for none.
    pub furrows: &'a [[f32; 2]],
    /// Runs of triangles and their textures; empty when nothing is textured.
    pub batches: &'a [Batch],
    /// The images the batches name (sRGB RGBA8), and an id that tells this set from others,
    /// so that it is uploaded once.
    pub images: Option<(u64, &'a [image::RgbaImage])>,
}

impl<'a> Surface<'a> {
    /// Untextured triangles with per-vertex colours.
    pub fn plain(
        triangles: &'a [[u32; 3]],
        culled: usize,
        positions: &'a [[f32; 3]],
        normals: &'a [[f32; 3]],
        colours: &'a [[f32; 4]],
    ) -> Self {
        Surface { triangles, culled, positions, normals, colours, uvs: &[], furrows: &[], batches: &[], images: None }
    }
}

/// The images of one face on the GPU, one bind group each.
struct Uploaded {
    id: u64,
    bind_groups: Vec<wgpu::BindGroup>,
}

/// A texture with its mip chain (each level half the last, averaged on the CPU), no larger
/// than the device allows.
fn upload_texture(device: &wgpu::Device, queue: &wgpu::Queue, image: &image::RgbaImage) -> wgpu::Texture {
    let max = device.limits().max_texture_dimension_2d.max(1);
    let mut level = if image.width() > max || image.height() > max {
        let scale = f64::from(max) / f64::from(image.width().max(image.height()));
        let (w, h) = ((f64::from(image.width()) * scale) as u32, (f64::from(image.height()) * scale) as u32);
        image::imageops::resize(image, w.max(1), h.max(1), image::imageops::FilterType::Triangle)
    } else {
        image.clone()
    };
    let (width, height) = (level.width().max(1), level.height().max(1));
    let levels = 32 - width.max(height).leading_zeros();
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("face texture"),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: levels,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for mip in 0..levels {
        if mip > 0 {
            let (w, h) = ((level.width() / 2).max(1), (level.height() / 2).max(1));
            level = image::imageops::resize(&level, w, h, image::imageops::FilterType::Triangle);
        }
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: mip,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            level.as_raw(),
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * level.width()), rows_per_image: None },
            wgpu::Extent3d { width: level.width(), height: level.height(), depth_or_array_layers: 1 },
        );
    }
    texture
}

/// Bytes of one image row in a readback buffer (wgpu wants rows padded to 256 bytes).
fn padded_row_bytes(width: u32) -> u32 {
    (width * 4).div_ceil(256) * 256
}

/// Render targets of one size: the MSAA colour and depth buffers, the resolved image and the
/// one-sample depth buffer that draft mode draws into the image with.
struct Targets {
    msaa: wgpu::TextureView,
    depth: wgpu::TextureView,
    draft_depth: wgpu::TextureView,
    resolve: wgpu::Texture,
    resolve_view: wgpu::TextureView,
    /// Where `render` copies the image to read it back (rows padded to 256 bytes).
    readback: wgpu::Buffer,
    width: u32,
    height: u32,
}

impl Targets {
    fn new(device: &wgpu::Device, width: u32, height: u32) -> Targets {
        let (width, height) = (width.max(1), height.max(1));
        let texture = |label: &str, format, samples, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let msaa = texture("msaa", COLOUR_FORMAT, SAMPLES, wgpu::TextureUsages::RENDER_ATTACHMENT)
            .create_view(&Default::default());
        let depth = texture("depth", DEPTH_FORMAT, SAMPLES, wgpu::TextureUsages::RENDER_ATTACHMENT)
            .create_view(&Default::default());
        let draft_depth = texture("draft depth", DEPTH_FORMAT, 1, wgpu::TextureUsages::RENDER_ATTACHMENT)
            .create_view(&Default::default());
        let resolve = texture(
            "resolve",
            COLOUR_FORMAT,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let resolve_view = resolve.create_view(&Default::default());
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("image readback"),
            size: u64::from(padded_row_bytes(width) * height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Targets { msaa, depth, draft_depth, resolve, resolve_view, readback, width, height }
    }
}

/// Vertex and index buffers kept between frames; re-created only when the mesh grows.
struct MeshBuffers {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    vertex_capacity: usize,
    index_capacity: usize,
    index_count: u32,
}

/// The face renderer: the pipeline is built once; each frame takes plain data (positions,
/// normals, colours, a camera). It draws offscreen, either read back as an image (exports) or
/// left in [`FaceRenderer::image_view`] for the editor's viewport to show.
pub struct FaceRenderer {
    pipeline: wgpu::RenderPipeline,
    two_sided: wgpu::RenderPipeline,
    /// The same two with one sample (draft mode).
    draft_pipeline: wgpu::RenderPipeline,
    draft_two_sided: wgpu::RenderPipeline,
    /// Draw with one sample instead of four: on a software rasteriser a frame costs less than
    /// half (BENCHMARKS.md), at the price of jagged edges.
    draft: bool,
    camera: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    texture_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    /// A white texel for what has no texture (made on the first frame, which has the queue).
    blank: Option<wgpu::BindGroup>,
    /// The last face's images.
    uploaded: Option<Uploaded>,
    targets: Targets,
    mesh: Option<MeshBuffers>,
}

impl FaceRenderer {
    /// A renderer drawing `width` x `height` images.
    pub fn new(gpu: &GpuContext, width: u32, height: u32) -> FaceRenderer {
        FaceRenderer::with_device(&gpu.device, width, height)
    }

    /// A renderer on any wgpu device (the editor passes egui's).
    pub fn with_device(device: &wgpu::Device, width: u32, height: u32) -> FaceRenderer {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("face.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/face.wgsl").into()),
        });
        let attributes =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x2, 4 => Float32x2];
        // One layout shared by both pipelines, so one bind group serves them.
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("face"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let texture_layout = super::gpu::sampled_texture_layout(device, "face texture");
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("face"),
            bind_group_layouts: &[Some(&bind_group_layout), Some(&texture_layout)],
            immediate_size: 0,
        });
        let make_pipeline = |cull_mode: Option<wgpu::Face>, samples: u32| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("face"),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &attributes,
                    })],
                },
                primitive: wgpu::PrimitiveState { cull_mode, ..Default::default() },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState { count: samples, ..Default::default() },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOUR_FORMAT,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        // Closed, outward-facing parts skip their back faces (on a software rasteriser, half the
        // triangle setup); the rest is drawn from both sides.
        let pipeline = make_pipeline(Some(wgpu::Face::Back), SAMPLES);
        let two_sided = make_pipeline(None, SAMPLES);
        let draft_pipeline = make_pipeline(Some(wgpu::Face::Back), 1);
        let draft_two_sided = make_pipeline(None, 1);
        let camera = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera"),
            size: std::mem::size_of::<CameraUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("face"),
            layout: &bind_group_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: camera.as_entire_binding() }],
        });
        let targets = Targets::new(device, width, height);
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("face texture"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        FaceRenderer {
            pipeline,
            two_sided,
            draft_pipeline,
            draft_two_sided,
            draft: false,
            camera,
            bind_group,
            texture_layout,
            sampler,
            blank: None,
            uploaded: None,
            targets,
            mesh: None,
        }
    }

    /// Draft mode: one sample per pixel instead of 4x MSAA (the editor uses it while playing on
    /// a software rasteriser, and draws the paused frame antialiased).
    pub fn set_draft(&mut self, draft: bool) {
        self.draft = draft;
    }

    /// The image size in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.targets.width, self.targets.height)
    }

    /// Changes the image size (the viewport was resized); a no-op at the same size.
    pub fn resize(&mut self, device: &wgpu::Device, width: u32, height: u32) {
        if (width.max(1), height.max(1)) != self.size() {
            self.targets = Targets::new(device, width, height);
        }
    }

    /// The last drawn image (`Rgba8Unorm`), for sampling in the viewport.
    pub fn image_view(&self) -> &wgpu::TextureView {
        &self.targets.resolve_view
    }

    /// A bind group sampling `texture` (all its mip levels).
    fn texture_bind_group(&self, device: &wgpu::Device, texture: &wgpu::Texture) -> wgpu::BindGroup {
        let view = texture.create_view(&Default::default());
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("face texture"),
            layout: &self.texture_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&self.sampler) },
            ],
        })
    }

    /// Uploads the white texel, and `images` unless they are the set already uploaded.
    fn upload_images(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        images: Option<(u64, &[image::RgbaImage])>,
    ) {
        if self.blank.is_none() {
            let white = image::RgbaImage::from_pixel(1, 1, image::Rgba([255; 4]));
            self.blank = Some(self.texture_bind_group(device, &upload_texture(device, queue, &white)));
        }
        if let Some((id, images)) = images
            && self.uploaded.as_ref().is_none_or(|u| u.id != id)
        {
            let bind_groups =
                images.iter().map(|i| self.texture_bind_group(device, &upload_texture(device, queue, i))).collect();
            self.uploaded = Some(Uploaded { id, bind_groups });
        }
    }

    /// Uploads one frame of plain data and records its draw into `encoder`.
    pub fn encode(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        camera: &Camera,
        surface: &Surface,
    ) {
        let Surface { triangles, culled, positions, normals, colours, uvs, furrows, .. } = *surface;
        self.upload_images(device, queue, surface.images);
        let vertices: Vec<Vertex> = positions
            .iter()
            .zip(normals)
            .zip(colours)
            .enumerate()
            .map(|(v, ((p, n), c))| Vertex {
                position: *p,
                normal: *n,
                colour: *c,
                uv: uvs.get(v).copied().unwrap_or_default(),
                furrow: furrows.get(v).copied().unwrap_or_default(),
            })
            .collect();
        let fits = self
            .mesh
            .as_ref()
            .is_some_and(|m| m.vertex_capacity >= vertices.len() && m.index_capacity >= triangles.len());
        if !fits {
            self.mesh = Some(MeshBuffers {
                vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("face vertices"),
                    contents: bytemuck::cast_slice(&vertices),
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                }),
                indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("face indices"),
                    contents: bytemuck::cast_slice(triangles),
                    usage: wgpu::BufferUsages::INDEX | wgpu::BufferUsages::COPY_DST,
                }),
                vertex_capacity: vertices.len(),
                index_capacity: triangles.len(),
                index_count: (triangles.len() * 3) as u32,
            });
        } else if let Some(mesh) = &mut self.mesh {
            queue.write_buffer(&mesh.vertices, 0, bytemuck::cast_slice(&vertices));
            queue.write_buffer(&mesh.indices, 0, bytemuck::cast_slice(triangles));
            mesh.index_count = (triangles.len() * 3) as u32;
        }
        let (width, height) = self.size();
        let u = CameraUniform {
            view_proj: camera.view_proj(width as f32 / height as f32),
            eye: [camera.eye[0], camera.eye[1], camera.eye[2], 1.0],
            background: camera.background,
        };
        queue.write_buffer(&self.camera, 0, bytemuck::bytes_of(&u));
        let [r, g, b, a] = camera.background.map(f64::from);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("face"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: if self.draft { &self.targets.resolve_view } else { &self.targets.msaa },
                depth_slice: None,
                resolve_target: if self.draft { None } else { Some(&self.targets.resolve_view) },
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a }),
                    // In draft mode the image itself is the attachment.
                    store: if self.draft { wgpu::StoreOp::Store } else { wgpu::StoreOp::Discard },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: if self.draft { &self.targets.draft_depth } else { &self.targets.depth },
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if let (Some(mesh), Some(blank)) = (&self.mesh, &self.blank) {
            let count = mesh.index_count as usize / 3;
            let split = culled.min(count);
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            let (culling, two_sided) = if self.draft {
                (&self.draft_pipeline, &self.draft_two_sided)
            } else {
                (&self.pipeline, &self.two_sided)
            };
            let all = [Batch { triangles: 0..count, image: None }];
            let batches = if surface.batches.is_empty() { &all[..] } else { surface.batches };
            let uploaded = self.uploaded.as_ref().filter(|u| surface.images.is_some_and(|(id, _)| id == u.id));
            for batch in batches {
                let texture =
                    batch.image.and_then(|i| uploaded.and_then(|u| u.bind_groups.get(i as usize))).unwrap_or(blank);
                pass.set_bind_group(1, texture, &[]);
                // The batch's one-sided part, then its two-sided part.
                let (start, end) = (batch.triangles.start.min(count), batch.triangles.end.min(count));
                for (range, pipeline) in [(start..end.min(split), culling), (start.max(split)..end, two_sided)] {
                    if !range.is_empty() {
                        pass.set_pipeline(pipeline);
                        pass.draw_indexed((range.start * 3) as u32..(range.end * 3) as u32, 0, 0..1);
                    }
                }
            }
        }
    }

    /// Draws a surface and reads the image back.
    pub fn render(
        &mut self,
        gpu: &GpuContext,
        camera: &Camera,
        surface: &Surface,
    ) -> Result<image::RgbaImage, RenderError> {
        let device = &gpu.device;
        let (width, height) = self.size();
        let bytes_per_row = padded_row_bytes(width);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("face") });
        self.encode(device, &gpu.queue, &mut encoder, camera, surface);
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.targets.resolve,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.targets.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(bytes_per_row),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        );
        gpu.queue.submit([encoder.finish()]);
        let view = gpu.read_mapped(&self.targets.readback)?;
        let mut pixels = Vec::with_capacity((width * height * 4) as usize);
        for row in 0..height {
            let start = (row * bytes_per_row) as usize;
            pixels.extend_from_slice(&view[start..start + (width * 4) as usize]);
        }
        image::RgbaImage::from_raw(width, height, pixels).ok_or_else(|| RenderError::Readback("image size".into()))
    }
}
