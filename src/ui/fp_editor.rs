//! Making any mesh MPEG-4 compliant by hand: "Guess feature points" places the points not yet
//! assigned from the head's shape (`face::guess`); then pick a feature point from the list, click
//! its vertex on the neutral face, repeat; the markers show what is assigned. "Apply" rigs the face
//! with the new map (so the FAPs move it at once), "Save map" writes the `.fp.json` file (the
//! format of `shared/faces`). Picking is pure and tested: of the vertices within a few pixels of
//! the click, the one nearest the camera wins, so a click never lands on the back of the head.
//! Once some points are assigned, the ones still unassigned are named above the list.

use std::sync::Arc;

use eframe::egui;

use crate::face::{FeaturePointMap, ObjMesh};
use crate::mpeg4::{FEATURE_POINTS, FeaturePointId};
use crate::render::Camera;

const PICK_RADIUS_PX: f32 = 10.0;
/// The unassigned points named above the list; more are counted.
const UNASSIGNED_SHOWN: usize = 12;

/// What the editor asks the app to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EditorRequest {
    /// Nothing.
    None,
    /// Rig the face with the edited map.
    Apply,
    /// Save the map to a file.
    Save,
    /// Check the rigged face (`face-check`'s findings).
    Check,
    /// Place the points not yet assigned by guessing them from the geometry (`face-guess`).
    Guess,
    /// Leave the mode.
    Close,
}

/// A check's findings: (defects, warnings), or why it could not run.
pub type Findings = Result<(Vec<String>, Vec<String>), String>;

/// The feature-point assignment mode.
pub struct FeaturePointEditor {
    /// The neutral mesh.
    pub mesh: Arc<ObjMesh>,
    /// The map being edited.
    pub map: FeaturePointMap,
    /// The feature point the next click assigns.
    pub selected: FeaturePointId,
    filter: String,
    /// The last check's findings: (defects, warnings), or why it could not run.
    pub findings: Option<Findings>,
}

/// The vertex under a click at `click` (pixels in a `size`-pixel view seen by `camera`): of the
/// vertices within a few pixels, the nearest to the camera.
pub fn pick_vertex(positions: &[[f32; 3]], camera: &Camera, size: (f32, f32), click: (f32, f32)) -> Option<u32> {
    let (w, h) = (size.0.max(1.0) as u32, size.1.max(1.0) as u32);
    let eye = camera.eye;
    positions
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let (x, y) = camera.project(*p, w, h);
            let d2 = (x - click.0).powi(2) + (y - click.1).powi(2);
            let depth = (p[0] - eye[0]).powi(2) + (p[1] - eye[1]).powi(2) + (p[2] - eye[2]).powi(2);
            (d2 <= PICK_RADIUS_PX * PICK_RADIUS_PX && x.is_finite() && y.is_finite()).then_some((i, depth))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i as u32)
}

impl FeaturePointEditor {
    /// Starts editing `map` on `mesh`.
    pub fn new(mesh: Arc<ObjMesh>, map: FeaturePointMap) -> FeaturePointEditor {
        let selected = FEATURE_POINTS.first().map_or(FeaturePointId { group: 2, index: 1 }, |f| f.id);
        FeaturePointEditor { mesh, map, selected, filter: String::new(), findings: None }
    }

    /// Assigns the selected feature point to the vertex under `click` and moves on to the next
    /// feature point without a vertex. Returns the vertex.
    pub fn click(&mut self, camera: &Camera, size: (f32, f32), click: (f32, f32)) -> Option<u32> {
        let v = pick_vertex(&self.mesh.positions, camera, size, click)?;
        self.map.points.insert(self.selected, v);
        if let Some(next) = FEATURE_POINTS.iter().map(|f| f.id).find(|id| !self.map.points.contains_key(id)) {
            self.selected = next;
        }
        Some(v)
    }

    /// Draws the assigned points over the viewport (`rect`, seen by `camera`).
    pub fn overlay(&self, painter: &egui::Painter, rect: egui::Rect, camera: &Camera) {
        let (w, h) = (rect.width().max(1.0) as u32, rect.height().max(1.0) as u32);
        for (id, v) in &self.map.points {
            let Some(p) = self.mesh.positions.get(*v as usize) else { continue };
            let (x, y) = camera.project(*p, w, h);
            let at = rect.min + egui::vec2(x, y);
            let selected = *id == self.selected;
            let colour = if selected { super::theme::FP_SELECTED } else { super::theme::FP_ASSIGNED };
            painter.circle_filled(at, if selected { 4.5 } else { 3.0 }, colour);
            if selected || rect.width() > 500.0 {
                painter.text(
                    at + egui::vec2(5.0, -5.0),
                    egui::Align2::LEFT_BOTTOM,
                    id.to_string(),
                    egui::FontId::monospace(9.0),
                    colour,
                );
            }
        }
    }

    /// The points still unassigned once some are (after a guess, say), each a link that selects
    /// it: the ones left to click on the face.
    fn unassigned_ui(&mut self, ui: &mut egui::Ui) {
        let left = crate::face::guess::unassigned(&self.map);
        // With none assigned yet the whole list is the one below.
        if left.is_empty() || self.map.points.is_empty() {
            return;
        }
        ui.horizontal_wrapped(|ui| {
            ui.label("Still unassigned:");
            for f in left.iter().take(UNASSIGNED_SHOWN) {
                if ui.link(f.id.to_string()).on_hover_text(f.description).clicked() {
                    self.selected = f.id;
                }
            }
            if left.len() > UNASSIGNED_SHOWN {
                ui.label(format!("and {} more", left.len() - UNASSIGNED_SHOWN));
            }
        });
    }

    /// The editor's window.
    pub fn window_ui(&mut self, ctx: &egui::Context) -> EditorRequest {
        let mut request = EditorRequest::None;
        let mut open = true;
        egui::Window::new("Feature points").open(&mut open).default_pos([12.0, 64.0]).default_width(300.0).show(
            ctx,
            |ui| {
                ui.label(format!(
                    "{} of {} assigned. Pick a point, then click its vertex on the face.",
                    self.map.points.len(),
                    FEATURE_POINTS.len()
                ));
                self.unassigned_ui(ui);
                ui.horizontal(|ui| {
                    let l = ui.label("Find");
                    ui.text_edit_singleline(&mut self.filter).labelled_by(l.id);
                });
                egui::ScrollArea::vertical().max_height(240.0).show(ui, |ui| {
                    let filter = self.filter.trim().to_lowercase();
                    for f in FEATURE_POINTS.iter().filter(|f| {
                        filter.is_empty()
                            || f.id.to_string().contains(&filter)
                            || f.description.to_lowercase().contains(&filter)
                    }) {
                        let vertex = self.map.points.get(&f.id).map_or_else(|| "-".to_string(), |v| v.to_string());
                        let text = format!("{:<5} {:>6}  {}", f.id.to_string(), vertex, f.description);
                        if ui.selectable_label(self.selected == f.id, egui::RichText::new(text).monospace()).clicked() {
                            self.selected = f.id;
                        }
                    }
                });
                ui.horizontal(|ui| {
                    if ui
                        .button("Guess feature points")
                        .on_hover_text("Place every point not yet assigned from the head's shape, then correct them")
                        .clicked()
                    {
                        request = EditorRequest::Guess;
                    }
                    if ui.button("Unassign").clicked() {
                        self.map.points.remove(&self.selected);
                    }
                    if ui.button("Apply to face").clicked() {
                        request = EditorRequest::Apply;
                    }
                    if ui.button("Save map…").clicked() {
                        request = EditorRequest::Save;
                    }
                    if ui
                        .button("Check face")
                        .on_hover_text("Every FAP at its range's ends, lids and lips (as face-check)")
                        .clicked()
                    {
                        request = EditorRequest::Check;
                    }
                });
                match &self.findings {
                    None => {}
                    Some(Err(why)) => {
                        ui.colored_label(ui.visuals().warn_fg_color, why);
                    }
                    Some(Ok((defects, warnings))) => {
                        if defects.is_empty() {
                            ui.label(format!("Check: no defects ({} warnings)", warnings.len()));
                        } else {
                            ui.colored_label(ui.visuals().error_fg_color, format!("Check: {} defects", defects.len()));
                        }
                        egui::ScrollArea::vertical().id_salt("findings").max_height(160.0).show(ui, |ui| {
                            for d in defects {
                                ui.colored_label(ui.visuals().error_fg_color, d);
                            }
                            for w in warnings {
                                ui.label(w);
                            }
                        });
                    }
                }
            },
        );
        if !open {
            request = EditorRequest::Close;
        }
        request
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_click_picks_the_front_vertex_under_it() {
        let camera = Camera { eye: [0.0, 0.0, 10.0], target: [0.0, 0.0, 0.0], fov_y: 0.8, background: [0.0; 4] };
        // Two vertices on the view axis (front and back) and one off to the side.
        let positions = [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [2.0, 0.0, 0.0]];
        assert_eq!(pick_vertex(&positions, &camera, (400.0, 400.0), (200.0, 200.0)), Some(1));
        let (x, y) = camera.project(positions[2], 400, 400);
        assert_eq!(pick_vertex(&positions, &camera, (400.0, 400.0), (x + 3.0, y)), Some(2));
        assert_eq!(pick_vertex(&positions, &camera, (400.0, 400.0), (5.0, 5.0)), None);
    }

    #[test]
    fn clicking_assigns_the_selected_point_and_moves_to_the_next_unassigned_one() {
        let camera = Camera { eye: [0.0, 0.0, 10.0], target: [0.0, 0.0, 0.0], fov_y: 0.8, background: [0.0; 4] };
        let mesh = ObjMesh { positions: vec![[0.0, 0.0, 0.0]], ..ObjMesh::default() };
        let mut editor = FeaturePointEditor::new(Arc::new(mesh), FeaturePointMap::default());
        let first = editor.selected;
        assert_eq!(editor.click(&camera, (400.0, 400.0), (200.0, 200.0)), Some(0));
        assert_eq!(editor.map.points.get(&first), Some(&0));
        assert_ne!(editor.selected, first);
        let json = editor.map.to_json();
        assert_eq!(FeaturePointMap::parse(&json).unwrap(), editor.map);
    }
}
