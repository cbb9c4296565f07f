//! The pose tool in the viewport: a press on a handle starts a drag (the playback pauses, the
//! camera holds still), each frame of it keys the FAPs that move the point at the playhead, as
//! one undo step, and the handles are drawn while Pose is on.

use super::*;
use crate::clip::layers::Key;
use crate::ui::pose;

impl DynafexApp {
    /// Whether the pose tool has the viewport (Pose on, no feature points being assigned).
    fn posing(&self) -> bool {
        self.pose.on && self.fp_editor.is_none() && self.fap_playback.is_none()
    }

    /// A press on a handle takes hold of it (before the viewport sees the press as an orbit).
    pub(super) fn pose_press(&mut self, ctx: &egui::Context, frame: &FapFrame) {
        let pressed = ctx.input(|i| i.pointer.primary_pressed().then(|| i.pointer.press_origin()).flatten());
        let (Some(p), true) = (pressed, self.posing()) else { return };
        let (Some(face), Some((_, map))) = (self.face.clone(), &self.face_source) else { return };
        if !self.viewport_rect.contains(p) {
            return;
        }
        let camera = self.settings.orbit.apply(&face.head_camera);
        if !self.pose.begin((&face, map), frame, &camera, self.viewport_rect, p) {
            return;
        }
        self.transport.pause();
        let t = self.current_frame_index() as f64 / self.fps();
        let clip = self.doc.clip().clone();
        let base = if self.base_frames.is_empty() { &self.frames } else { &self.base_frames };
        let faps = self.pose.drag.as_ref().map(|d| d.handle.faps.clone()).unwrap_or_default();
        let editor = &self.timeline.curve_editor;
        let start = faps.iter().map(|f| editor.value_at(&clip, base, f.info().name, t)).collect();
        self.pose_gesture = (self.pose_gesture.0 + 1, t, start);
        let names: Vec<&str> = faps.iter().map(|f| f.info().name).collect();
        self.say(format!("Posing {} at {t:.2} s", names.join(" and ")));
    }

    /// Keys the held point's FAPs to follow the pointer, and draws the handles.
    pub(super) fn pose_ui(&mut self, ui: &egui::Ui, response: &egui::Response, frame: &FapFrame) {
        if !self.posing() {
            self.pose.drag = None;
            return;
        }
        let (released, pointer) = ui.input(|i| (!i.pointer.primary_down(), i.pointer.latest_pos()));
        if let (Some(drag), Some(p)) = (self.pose.drag.clone(), pointer) {
            let values = pose::solve(&drag.jacobian, p - drag.origin);
            let (gesture, t, start) = self.pose_gesture.clone();
            let keys: Vec<(String, Key)> = drag
                .handle
                .faps
                .iter()
                .zip(values)
                .zip(start)
                .map(|((f, v), s)| (f.info().name.to_string(), Key::new(t, s + f64::from(v))))
                .collect();
            let clip = self.doc.clip().clone();
            if let Some(layers) = self.timeline.curve_editor.with_keys(&clip, &keys)
                && layers != clip.layers
            {
                self.edit(EditCommand::SetLayers(layers), Some(crate::clip::Gesture::Pose(gesture)));
                self.timeline.selection = Selection::Keys;
            }
        }
        if released {
            self.pose.drag = None;
        }
        let Some(face) = self.face.clone() else { return };
        let Some((_, map)) = &self.face_source else { return };
        let camera = self.settings.orbit.apply(&face.head_camera);
        let rect = response.rect;
        let handles = self.pose.handles(&face, map, frame, &camera, rect);
        let held = self.pose.drag.as_ref().map(|d| d.handle.point);
        pose::paint(&ui.painter_at(rect), &handles, held);
        ui.painter_at(rect).text(
            rect.left_top() + egui::vec2(8.0, 6.0),
            egui::Align2::LEFT_TOP,
            "Pose: drag a point to key the FAPs that move it at the playhead",
            egui::FontId::proportional(11.0),
            crate::ui::theme::VIEWPORT_HINT,
        );
    }

    /// Where the pose tool's handles are on screen (for tests and tools that find them).
    pub fn pose_handles(&mut self) -> Vec<pose::Handle> {
        let (Some(face), Some((_, map))) = (self.face.clone(), &self.face_source) else { return Vec::new() };
        let camera = self.settings.orbit.apply(&face.head_camera);
        let frame = self.frame_on_screen();
        self.pose.handles(&face, map, &frame, &camera, self.viewport_rect)
    }

    /// Turns the pose tool on or off (as the toolbar's Pose does).
    pub fn set_posing(&mut self, on: bool) {
        self.pose.on = on;
    }
}
