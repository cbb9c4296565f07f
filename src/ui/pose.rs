//! The pose tool: with Pose on, the viewport draws a handle on each feature point the
//! translation FAPs move (a lip corner, a brow, the chin); dragging one keys, at the playhead on
//! the active channel layer, the FAPs that move that point so that it follows the pointer. How
//! each FAP moves the point on screen is measured when the drag starts (the rig's linear
//! response, turned with the head and projected by the viewport's camera); the drag's travel is
//! then shared among those FAPs by damped least squares, so a point two FAPs move (a lip corner:
//! stretch and raise) goes where the pointer goes.

use std::sync::Arc;

use eframe::egui::{self, Pos2, Rect, Vec2};
use glam::Vec3;

use crate::face::FeaturePointMap;
use crate::mpeg4::{FapFrame, FapId, FeaturePointId};
use crate::render::{Camera, FaceView};

/// A feature point the pose tool can take hold of, where it is on screen this frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Handle {
    /// The feature point.
    pub point: FeaturePointId,
    /// Its vertex.
    pub vertex: u32,
    /// The FAPs that move it.
    pub faps: Vec<FapId>,
    /// Where it is drawn.
    pub at: Pos2,
}

/// A drag of a handle under way.
#[derive(Clone, Debug)]
pub struct PoseDrag {
    /// The handle held, as the drag began.
    pub handle: Handle,
    /// Pixels the point moves per unit of each of its FAPs (x, y), as the drag began.
    pub jacobian: Vec<[f32; 2]>,
    /// The pointer where the button went down.
    pub origin: Pos2,
}

/// The pose tool's state, kept by the app.
#[derive(Debug, Default)]
pub struct PoseTool {
    /// Whether the viewport poses rather than orbits.
    pub on: bool,
    /// The drag under way.
    pub drag: Option<PoseDrag>,
    /// Each posable point's vertex response to its FAPs, for the face it was measured on.
    responses: Option<(usize, Vec<Posable>)>,
}

/// A posable feature point: its vertex, and how that vertex moves per unit of each FAP moving it.
#[derive(Clone, Debug)]
struct Posable {
    point: FeaturePointId,
    vertex: u32,
    faps: Vec<(FapId, Vec3)>,
}

/// How close to a handle, in pixels, a press takes hold of it.
const GRAB_PX: f32 = 8.0;

/// The FAPs that move each feature point by translation (head and eyeball turns are keyed as
/// channels instead), grouped by point.
pub fn posable_points() -> Vec<(FeaturePointId, Vec<FapId>)> {
    let mut out: Vec<(FeaturePointId, Vec<FapId>)> = Vec::new();
    for f in FapId::all().filter(|f| !f.is_high_level()) {
        let turn = matches!(f.number(), 23..=26 | 48..=50);
        let Some(point) = f.info().feature_point_id().filter(|_| !turn) else { continue };
        match out.iter_mut().find(|(p, _)| *p == point) {
            Some((_, faps)) => faps.push(f),
            None => out.push((point, vec![f])),
        }
    }
    out
}

/// The FAP values that move a point by `d` pixels, given how it moves per unit of each
/// (`jacobian`): the least-squares answer nearest zero (damped, so a FAP that hardly moves the
/// point on screen is not driven to its limit).
pub fn solve(jacobian: &[[f32; 2]], d: Vec2) -> Vec<f32> {
    // J J^T, 2 x 2, and its damped inverse applied to d; then J^T times that.
    let (mut a, mut b, mut c) = (0.0f32, 0.0f32, 0.0f32);
    for [x, y] in jacobian {
        a += x * x;
        b += x * y;
        c += y * y;
    }
    let damping = 1e-3 * (a + c) + 1e-12;
    let (a, c) = (a + damping, c + damping);
    let det = a * c - b * b;
    if det.abs() < 1e-20 {
        return vec![0.0; jacobian.len()];
    }
    let w = [(c * d.x - b * d.y) / det, (a * d.y - b * d.x) / det];
    jacobian.iter().map(|[x, y]| x * w[0] + y * w[1]).collect()
}

/// Applies a row-major 3 x 3 matrix.
fn turn(m: &[[f32; 3]; 3], v: Vec3) -> Vec3 {
    Vec3::new(
        m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z,
        m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
        m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z,
    )
}

impl PoseTool {
    /// The posable points of `face` (measured once per face).
    fn posables(&mut self, face: &Arc<FaceView>, map: &FeaturePointMap) -> &[Posable] {
        let key = Arc::as_ptr(face) as usize;
        if self.responses.as_ref().is_none_or(|(k, _)| *k != key) {
            let points: Vec<(FeaturePointId, u32, Vec<FapId>)> = posable_points()
                .into_iter()
                .filter_map(|(p, faps)| map.points.get(&p).map(|v| (p, *v, faps)))
                .filter(|(_, v, _)| (*v as usize) < face.rig.rest().len())
                .collect();
            let vertices: Vec<u32> = points.iter().map(|(_, v, _)| *v).collect();
            let responses = face.rig.responses_of(&vertices);
            let posables = points
                .into_iter()
                .zip(responses)
                .map(|((point, vertex, faps), response)| Posable {
                    point,
                    vertex,
                    faps: faps
                        .into_iter()
                        .map(|f| {
                            let d = response.iter().filter(|(i, _)| *i == f.index()).map(|(_, d)| Vec3::from(*d)).sum();
                            (f, d)
                        })
                        .collect(),
                })
                .filter(|p: &Posable| p.faps.iter().any(|(_, d)| d.length_squared() > 0.0))
                .collect();
            self.responses = Some((key, posables));
        }
        self.responses.as_ref().map_or(&[], |(_, p)| p.as_slice())
    }

    /// Each posable point where `frame` puts it on screen, and how it moves there per unit of
    /// each of its FAPs.
    fn placed(
        &mut self,
        face: &Arc<FaceView>,
        map: &FeaturePointMap,
        frame: &FapFrame,
        camera: &Camera,
        rect: Rect,
    ) -> Vec<(Handle, Vec<[f32; 2]>)> {
        let head = face.rig.frame_transforms(frame).head;
        let rest = face.rig.rest();
        let (w, h) = (rect.width().round().max(1.0) as u32, rect.height().round().max(1.0) as u32);
        let screen = |p: Vec3| {
            let (x, y) = camera.project(p.to_array(), w, h);
            rect.min + Vec2::new(x, y)
        };
        let (m, pivot) = (head.0, Vec3::from(head.1));
        let posed = |p: Vec3| pivot + turn(&m, p - pivot);
        self.posables(face, map)
            .iter()
            .map(|p| {
                let mut at = Vec3::from(rest[p.vertex as usize]);
                for (f, d) in &p.faps {
                    at += *d * frame.values[f.index()];
                }
                let here = screen(posed(at));
                // Ten units of a FAP: a step the projection stays linear over.
                let jacobian = p
                    .faps
                    .iter()
                    .map(|(_, d)| {
                        let moved = screen(posed(at + *d * 10.0)) - here;
                        [moved.x / 10.0, moved.y / 10.0]
                    })
                    .collect();
                let faps = p.faps.iter().map(|(f, _)| *f).collect();
                (Handle { point: p.point, vertex: p.vertex, faps, at: here }, jacobian)
            })
            .collect()
    }

    /// The handles where `frame` puts them.
    pub fn handles(
        &mut self,
        face: &Arc<FaceView>,
        map: &FeaturePointMap,
        frame: &FapFrame,
        camera: &Camera,
        rect: Rect,
    ) -> Vec<Handle> {
        self.placed(face, map, frame, camera, rect).into_iter().map(|(h, _)| h).collect()
    }

    /// Starts a drag when `p` is on a handle; whether it was.
    pub fn begin(
        &mut self,
        (face, map): (&Arc<FaceView>, &FeaturePointMap),
        frame: &FapFrame,
        camera: &Camera,
        rect: Rect,
        p: Pos2,
    ) -> bool {
        let placed = self.placed(face, map, frame, camera, rect);
        let nearest = placed
            .into_iter()
            .filter(|(h, _)| h.at.distance(p) <= GRAB_PX)
            .min_by(|a, b| a.0.at.distance(p).total_cmp(&b.0.at.distance(p)));
        self.drag = nearest.map(|(handle, jacobian)| PoseDrag { handle, jacobian, origin: p });
        self.drag.is_some()
    }
}

/// Draws the handles (the one held filled).
pub fn paint(painter: &egui::Painter, handles: &[Handle], held: Option<FeaturePointId>) {
    for h in handles {
        let colour = super::theme::POSE_HANDLE;
        if Some(h.point) == held {
            painter.circle_filled(h.at, 5.0, colour);
        } else {
            painter.circle_stroke(h.at, 4.0, egui::Stroke::new(1.5, colour));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_two_faps_move_follows_the_pointer_and_one_fap_takes_its_share() {
        // A lip corner: stretch moves it 0.5 px a unit to the right, raise 0.4 px a unit up.
        let jacobian = [[0.5, 0.0], [0.0, -0.4]];
        let v = solve(&jacobian, Vec2::new(10.0, -8.0));
        assert!((v[0] - 20.0).abs() < 0.1 && (v[1] - 20.0).abs() < 0.1, "{v:?}");
        // One FAP that moves the point up only: a sideways drag keys nothing much.
        let v = solve(&[[0.0, -1.0]], Vec2::new(30.0, 0.0));
        assert!(v[0].abs() < 1e-3, "{v:?}");
        let v = solve(&[[0.0, -1.0]], Vec2::new(0.0, -12.0));
        assert!((v[0] - 12.0).abs() < 0.1, "{v:?}");
        assert_eq!(solve(&[], Vec2::new(1.0, 1.0)), Vec::<f32>::new());
    }

    #[test]
    fn the_brows_lip_corners_and_chin_are_posable_and_the_turns_are_not() {
        let points = posable_points();
        let faps_of = |p: &str| {
            let id: FeaturePointId = p.parse().unwrap();
            points.iter().find(|(q, _)| *q == id).map(|(_, f)| f.iter().map(|f| f.info().name).collect::<Vec<_>>())
        };
        assert_eq!(faps_of("4.1"), Some(vec!["raise_l_i_eyebrow", "squeeze_l_eyebrow"]));
        assert!(faps_of("2.1").is_some_and(|f| f.contains(&"open_jaw")));
        assert!(
            faps_of("8.3").is_some_and(|f| f.contains(&"stretch_l_cornerlip_o") && f.contains(&"raise_l_cornerlip_o"))
        );
        assert!(points.iter().all(|(_, f)| f.iter().all(|f| !matches!(f.number(), 23..=26 | 48..=50))));
    }
}
