//! The face viewport on a software rasteriser: egui itself is drawn with OpenGL (egui_glow is
//! several times faster than egui_wgpu on llvmpipe), and the face is drawn on its own thread
//! ("viewport") with our wgpu renderer on a headless device, then shown as a texture. The UI
//! hands the newest request to the thread (an older one waiting is replaced, so the face never
//! lags behind), and shows the newest image the thread finished. While the clip plays the face
//! is drawn in the renderer's draft mode (one sample, less than half the cost on a software
//! rasteriser); the frame it stops on is drawn again antialiased.

use std::sync::{Arc, Condvar, Mutex};

use eframe::egui;

use crate::mpeg4::FapFrame;
use crate::render::{Camera, FaceRenderer, FaceView, GpuContext};

struct Request {
    face: Arc<FaceView>,
    frame: FapFrame,
    camera: Camera,
    size_px: (u32, u32),
    draft: bool,
}

#[derive(Default)]
struct Slots {
    request: Option<Request>,
    image: Option<egui::ColorImage>,
    error: Option<String>,
    quit: bool,
}

struct Shared {
    slots: Mutex<Slots>,
    wake: Condvar,
}

/// What a request draws: the face (by address), frame, camera, size in pixels, draft mode.
type RequestKey = (usize, FapFrame, Camera, (u32, u32), bool);

/// The threaded face viewport.
pub struct ThreadedViewport {
    shared: Arc<Shared>,
    texture: Option<egui::TextureHandle>,
    /// What was last asked for: the same frame, camera and size are not drawn twice (a 25 fps
    /// clip needs 25 faces a second however fast the UI repaints).
    last_asked: Option<RequestKey>,
}

impl ThreadedViewport {
    /// Starts the render thread on a headless device.
    pub fn start(gpu: GpuContext, ctx: egui::Context) -> std::io::Result<ThreadedViewport> {
        let shared = Arc::new(Shared { slots: Mutex::new(Slots::default()), wake: Condvar::new() });
        let worker = shared.clone();
        std::thread::Builder::new().name("viewport".into()).spawn(move || {
            let mut renderer: Option<FaceRenderer> = None;
            loop {
                let request = {
                    let Ok(mut slots) = worker.slots.lock() else { return };
                    while slots.request.is_none() && !slots.quit {
                        slots = match worker.wake.wait(slots) {
                            Ok(s) => s,
                            Err(_) => return,
                        };
                    }
                    if slots.quit {
                        return;
                    }
                    slots.request.take()
                };
                let Some(r) = request else { continue };
                let (w, h) = r.size_px;
                let renderer = renderer.get_or_insert_with(|| FaceRenderer::new(&gpu, w, h));
                renderer.resize(&gpu.device, w, h);
                renderer.set_draft(r.draft);
                let result = r.face.render_with_camera(&gpu, renderer, &r.frame, &r.camera);
                if let Ok(mut slots) = worker.slots.lock() {
                    match result {
                        Ok(img) => {
                            let size = [img.width() as usize, img.height() as usize];
                            slots.image = Some(egui::ColorImage::from_rgba_unmultiplied(size, img.as_raw()));
                        }
                        Err(e) => slots.error = Some(e.to_string()),
                    }
                }
                ctx.request_repaint();
            }
        })?;
        Ok(ThreadedViewport { shared, texture: None, last_asked: None })
    }

    /// Asks for a frame (replacing any request not started yet).
    fn request(&self, request: Request) {
        if let Ok(mut slots) = self.shared.slots.lock() {
            slots.request = Some(request);
            self.shared.wake.notify_one();
        }
    }

    /// Draws the newest finished image into `rect` (the background until there is one) and
    /// requests the next one; `draft` while the clip plays.
    pub fn paint(
        &mut self,
        ui: &mut egui::Ui,
        rect: egui::Rect,
        face: &Arc<FaceView>,
        frame: &FapFrame,
        camera: Camera,
        draft: bool,
    ) -> Option<String> {
        let ppp = ui.ctx().pixels_per_point();
        let size_px = ((rect.width() * ppp).round().max(1.0) as u32, (rect.height() * ppp).round().max(1.0) as u32);
        let key = (Arc::as_ptr(face) as usize, *frame, camera, size_px, draft);
        if self.last_asked.as_ref() != Some(&key) {
            self.last_asked = Some(key);
            self.request(Request { face: face.clone(), frame: *frame, camera, size_px, draft });
        }
        let (image, error) = match self.shared.slots.lock() {
            Ok(mut slots) => (slots.image.take(), slots.error.take()),
            Err(_) => (None, Some("the viewport thread stopped".into())),
        };
        if let Some(img) = image {
            match &mut self.texture {
                Some(t) => t.set(img, egui::TextureOptions::LINEAR),
                None => self.texture = Some(ui.ctx().load_texture("face", img, egui::TextureOptions::LINEAR)),
            }
        }
        // The image covers the whole rect (it is opaque), so the background is painted only
        // until the first image arrives: one fill less a frame for the rasteriser.
        match &self.texture {
            Some(t) => {
                let uv = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
                ui.painter_at(rect).image(t.id(), rect, uv, super::theme::IMAGE_TINT);
            }
            None => {
                ui.painter_at(rect).rect_filled(rect, 0.0, ui.visuals().extreme_bg_color);
            }
        }
        error
    }
}

impl Drop for ThreadedViewport {
    fn drop(&mut self) {
        if let Ok(mut slots) = self.shared.slots.lock() {
            slots.quit = true;
            self.shared.wake.notify_one();
        }
    }
}
