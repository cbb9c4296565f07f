//! The face viewport: the face issue's renderer drawn inside egui through an `egui_wgpu` paint
//! callback. `prepare` deforms and draws the face offscreen (MSAA, depth) with the renderer kept
//! in egui's callback resources; `paint` shows that image with a one-triangle blit in egui's own
//! pass. The UI side only hands over plain data: the face, a FAP frame and a camera. Orbit with
//! the left mouse button, zoom with the wheel, double-click to reset.

use std::sync::Arc;

use eframe::egui;
use eframe::egui_wgpu::{self, wgpu};

use crate::mpeg4::FapFrame;
use crate::render::{Camera, FaceRenderer, FaceView};

/// Orbit and zoom of the viewport camera around the face's framing camera.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Orbit {
    /// Turn about the vertical axis, radians.
    pub yaw: f32,
    /// Tilt, radians.
    pub pitch: f32,
    /// Distance factor (1 = the framing camera's).
    pub zoom: f32,
}

impl Default for Orbit {
    fn default() -> Self {
        Orbit { yaw: 0.0, pitch: 0.0, zoom: 1.0 }
    }
}

impl Orbit {
    /// The framing camera turned and moved by this orbit.
    pub fn apply(&self, base: &Camera) -> Camera {
        let d = [base.eye[0] - base.target[0], base.eye[1] - base.target[1], base.eye[2] - base.target[2]];
        let distance = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
        let r = distance * self.zoom.clamp(0.2, 5.0);
        let yaw = d[0].atan2(d[2]) + self.yaw;
        let pitch = ((d[1] / distance).clamp(-1.0, 1.0).asin() + self.pitch).clamp(-1.4, 1.4);
        let d = [r * pitch.cos() * yaw.sin(), r * pitch.sin(), r * pitch.cos() * yaw.cos()];
        Camera { eye: [base.target[0] + d[0], base.target[1] + d[1], base.target[2] + d[2]], ..*base }
    }
}

/// GPU state kept in egui's callback resources for the whole session.
struct ViewportResources {
    renderer: FaceRenderer,
    blit: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    bind_group: Option<(wgpu::BindGroup, (u32, u32))>,
}

/// Installs the viewport's pipelines into eframe's wgpu state. Returns false when the app runs
/// on another renderer (glow), where the viewport shows a note instead.
pub fn install(render_state: Option<&egui_wgpu::RenderState>) -> bool {
    let Some(rs) = render_state else { return false };
    let device = &rs.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("blit.wgsl"),
        source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/blit.wgsl").into()),
    });
    let layout = crate::render::gpu::sampled_texture_layout(device, "face image");
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("blit"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let fragment = if rs.target_format.is_srgb() { "fs_to_srgb_target" } else { "fs_copy" };
    let blit = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("blit"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some(fragment),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: rs.target_format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("face image"),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });
    let renderer = FaceRenderer::with_device(device, 64, 64);
    rs.renderer.write().callback_resources.insert(ViewportResources {
        renderer,
        blit,
        layout,
        sampler,
        bind_group: None,
    });
    true
}

/// One frame of the viewport: plain data only.
struct FaceCallback {
    face: Arc<FaceView>,
    frame: FapFrame,
    camera: Camera,
    size_px: (u32, u32),
}

impl egui_wgpu::CallbackTrait for FaceCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(res) = resources.get_mut::<ViewportResources>() else { return Vec::new() };
        res.renderer.resize(device, self.size_px.0, self.size_px.1);
        self.face.encode(device, queue, encoder, &mut res.renderer, &self.camera, &self.frame);
        let size = res.renderer.size();
        if res.bind_group.as_ref().is_none_or(|(_, s)| *s != size) {
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("face image"),
                layout: &res.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(res.renderer.image_view()),
                    },
                    wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&res.sampler) },
                ],
            });
            res.bind_group = Some((group, size));
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(res) = resources.get::<ViewportResources>() else { return };
        let Some((group, _)) = &res.bind_group else { return };
        pass.set_pipeline(&res.blit);
        pass.set_bind_group(0, group, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// How the viewport gets the face onto the screen.
pub enum ViewportBackend {
    /// egui runs on wgpu: the face is drawn in egui's pass by a paint callback.
    Callback,
    /// egui runs on OpenGL over a software rasteriser: the face is drawn on its own thread.
    Threaded(Box<super::threaded_viewport::ThreadedViewport>),
    /// No way to draw the face (and why).
    Unavailable(String),
}

/// Shows the face in the available space; orbit, zoom and reset act on `orbit`. Returns a
/// drawing error, if any, and the viewport's response (clicks pick feature points). While
/// `playing`, the software path draws the face in draft mode (one sample per pixel).
pub fn viewport_ui(
    ui: &mut egui::Ui,
    face: Option<&Arc<FaceView>>,
    frame: &FapFrame,
    orbit: &mut Orbit,
    backend: &mut ViewportBackend,
    note: Option<&str>,
    playing: bool,
) -> (Option<String>, egui::Response) {
    let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
    // The hint sits in the viewport's corner rather than in a tooltip that follows the pointer
    // over the toolbars around it.
    let hint = response.hovered() && !response.dragged() && face.is_some();
    if response.dragged() {
        let d = response.drag_delta();
        orbit.yaw -= d.x * 0.01;
        orbit.pitch = (orbit.pitch + d.y * 0.01).clamp(-1.2, 1.2);
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            orbit.zoom = (orbit.zoom * (-scroll * 0.002).exp()).clamp(0.2, 5.0);
        }
    }
    if response.double_clicked() {
        *orbit = Orbit::default();
    }
    let painter = ui.painter_at(rect);
    let error = match (face, backend) {
        (Some(face), ViewportBackend::Callback) => {
            let ppp = ui.ctx().pixels_per_point();
            let size_px = ((rect.width() * ppp).round().max(1.0) as u32, (rect.height() * ppp).round().max(1.0) as u32);
            let callback =
                FaceCallback { face: face.clone(), frame: *frame, camera: orbit.apply(&face.head_camera), size_px };
            painter.add(egui_wgpu::Callback::new_paint_callback(rect, callback));
            None
        }
        (Some(face), ViewportBackend::Threaded(threaded)) => {
            threaded.paint(ui, rect, face, frame, orbit.apply(&face.head_camera), playing)
        }
        (face, backend) => {
            painter.rect_filled(rect, 0.0, ui.visuals().extreme_bg_color);
            let text = match (face, backend) {
                (_, ViewportBackend::Unavailable(why)) => why.as_str(),
                _ => note.unwrap_or("No face loaded"),
            };
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                text,
                egui::FontId::proportional(14.0),
                ui.visuals().weak_text_color(),
            );
            None
        }
    };
    if hint {
        painter.text(
            rect.left_bottom() + egui::vec2(8.0, -6.0),
            egui::Align2::LEFT_BOTTOM,
            "Drag to orbit, scroll to zoom, double-click to reset",
            egui::FontId::proportional(11.0),
            super::theme::VIEWPORT_HINT,
        );
    }
    (error, response)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_orbit_is_the_framing_camera_and_yaw_keeps_the_distance() {
        let base = Camera { eye: [0.0, 0.0, 10.0], target: [0.0, 0.0, 0.0], fov_y: 0.5, background: [0.0; 4] };
        let same = Orbit::default().apply(&base);
        assert!(same.eye.iter().zip(base.eye).all(|(a, b)| (a - b).abs() < 1e-4), "{same:?}");
        let turned = Orbit { yaw: 1.0, pitch: 0.3, zoom: 1.0 }.apply(&base);
        let d = turned.eye.iter().map(|c| c * c).sum::<f32>().sqrt();
        assert!((d - 10.0).abs() < 1e-3, "{d}");
        assert!(turned.eye[0].abs() > 1.0 && turned.eye[1] > 0.5);
    }
}
