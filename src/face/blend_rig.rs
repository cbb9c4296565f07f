//! A blendshape rig (a mesh with morph targets, ARKit-named or not) driven by FAP frames.
//!
//! Feature points. An ARKit-named rig says where its face is by what its shapes move: the
//! vertex `mouthSmileLeft` moves most is the left lip corner (8.3), `jawOpen`'s the chin (2.1),
//! `eyeBlinkLeft`'s the left upper lid (3.1), `eyeLookOutLeft`'s the left pupil (3.5), and so on
//! ([`ANCHORS`]); the rest (lower lids, the bottom of the nose, the lips' middles) are placed
//! from those and the mesh (the nearest vertex to where they must be). FAPU are measured on the
//! result. Any rig can instead come with a feature-point map.
//!
//! Weights. A frame's FAPs move its feature points (value x FAPU along the FAP's direction;
//! the lower lip rides the jaw as the FAP rig's jaw weights have it); the weights in [0, 1]
//! whose targets move the same vertices the same way are found by bounded least squares
//! (`blendshape::solve`), with rows for the eyeballs' FAPs through the ARKit table when the rig
//! has eyeLook shapes. The head turns the whole mesh about a pivot behind the jaw.

use std::collections::BTreeMap;

use super::deform::fap_direction;
use super::feature_map::{FaceError, FeaturePointMap};
use super::gltf::MorphTarget;
use super::nearest::VertexTree;
use super::obj::ObjMesh;
use super::parts::fp;
use crate::blendshape::{ARKIT_TABLE, BoundedSolver, arkit_index};
use crate::mpeg4::fap::FAP_COUNT;
use crate::mpeg4::{FapFrame, FapId, FapuDistances, FeaturePointId};

/// Feature points found as the vertex an ARKit shape moves most, on one side of the face
/// (+1 the face's left, -1 its right, 0 either).
const ANCHORS: &[((u8, u8), &str, i8)] = &[
    ((8, 3), "mouthSmileLeft", 1),
    ((8, 4), "mouthSmileRight", -1),
    ((3, 1), "eyeBlinkLeft", 1),
    ((3, 2), "eyeBlinkRight", -1),
    ((3, 5), "eyeLookOutLeft", 1),
    ((3, 6), "eyeLookOutRight", -1),
    ((4, 1), "browInnerUp", 1),
    ((4, 2), "browInnerUp", -1),
    ((4, 5), "browOuterUpLeft", 1),
    ((4, 6), "browOuterUpRight", -1),
    ((9, 1), "noseSneerLeft", 1),
    ((9, 2), "noseSneerRight", -1),
    ((5, 1), "cheekPuff", 1),
    ((5, 2), "cheekPuff", -1),
    ((5, 3), "cheekSquintLeft", 1),
    ((5, 4), "cheekSquintRight", -1),
    ((6, 1), "tongueOut", 0),
];

/// Shapes whose pull in the middle of the lips finds the lips' midpoints (upper, lower).
const UPPER_LIP: &[&str] = &["mouthShrugUpper", "mouthRollUpper", "mouthUpperUpLeft", "mouthUpperUpRight"];
const LOWER_LIP: &[&str] = &["mouthLowerDownLeft", "mouthLowerDownRight", "mouthShrugLower", "mouthRollLower"];

/// How a feature point was placed, for `face-info` and the user.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// The point.
    pub point: FeaturePointId,
    /// Its vertex.
    pub vertex: u32,
    /// How it was found ("moved most by mouthSmileLeft", "from the map", ...).
    pub how: String,
}

/// The most vertices (besides the feature points) the fit watches: enough to tell shapes apart
/// away from the feature points, few enough to build the solver quickly.
const MAX_WATCHED: usize = 1500;

/// A blendshape rig made to follow FAP frames.
#[derive(Clone, Debug)]
pub struct BlendRig {
    /// The rig's targets.
    pub targets: Vec<MorphTarget>,
    /// Where its feature points are, and how each was found.
    pub placements: Vec<Placement>,
    /// The ARKit shapes it lacks (empty for a rig that is not ARKit-named).
    pub missing: Vec<&'static str>,
    /// FAPU measured on it.
    pub fapu: FapuDistances,
    /// How many vertices the fit watches, and whether their motion is the FAP rig's (true) or
    /// the standard's definition at the feature points only (false).
    pub watched: (usize, bool),
    /// Whether eyeLook shapes turn its eyes (else its eyeball parts turn as rigid bodies).
    pub eye_shapes: bool,
    solver: BoundedSolver,
    /// Per FAP index, the range a value is clamped to before it is fitted (the FAP rig's
    /// limits: lips stop at the teeth).
    limits: Vec<(f32, f32)>,
}

/// The vertex of `target` moved furthest, among those `keep` accepts.
fn most_moved(target: &MorphTarget, keep: impl Fn(u32) -> bool) -> Option<(u32, f32)> {
    target
        .deltas
        .iter()
        .filter(|(v, _)| keep(*v))
        .map(|(v, d)| (*v, (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

fn nearest(tree: &VertexTree, p: [f32; 3]) -> u32 {
    tree.nearest(p).map_or(0, |(v, _)| v)
}

/// One watched quantity: a vertex's motion along an axis, or an eyeball FAP. `per_fap` is its
/// motion per unit of each FAP (it is linear in the FAPs).
struct Watch {
    per_fap: Vec<(usize, f32)>,
    /// Its value in each target at weight 1.
    per_target: Vec<f32>,
    scale: f32,
}

impl BlendRig {
    /// Places the feature points of an ARKit-named rig from its shapes (`map` instead when
    /// given: a rig whose target names are its own) and builds the solver.
    pub fn new(
        mesh: &ObjMesh,
        targets: Vec<MorphTarget>,
        map: Option<&FeaturePointMap>,
    ) -> Result<BlendRig, FaceError> {
        let arkit: Vec<Option<usize>> = targets.iter().map(|t| arkit_index(&t.name)).collect();
        let by_arkit = |name: &str| {
            let k = crate::blendshape::ARKIT_NAMES.iter().position(|n| *n == name)?;
            arkit.iter().position(|a| *a == Some(k)).map(|i| &targets[i])
        };
        let missing: Vec<&'static str> = if arkit.iter().any(Option::is_some) {
            crate::blendshape::ARKIT_NAMES.iter().copied().filter(|n| by_arkit(n).is_none()).collect()
        } else {
            Vec::new()
        };
        let placements = match map {
            Some(m) => {
                m.points.iter().map(|(p, v)| Placement { point: *p, vertex: *v, how: "from the map".into() }).collect()
            }
            None => place_points(mesh, &by_arkit)?,
        };
        let map = FeaturePointMap {
            points: placements.iter().map(|p| (p.point, p.vertex)).collect(),
            ..FeaturePointMap::default()
        };
        map.validate(mesh)?;
        let fapu = map.measure_fapu(mesh)?;
        // Per target, a dense displacement lookup over the vertices it moves.
        let n = mesh.positions.len();
        let mut moved_by: Vec<Vec<(usize, [f32; 3])>> = vec![Vec::new(); n];
        for (k, t) in targets.iter().enumerate() {
            for (v, d) in &t.deltas {
                if let Some(list) = moved_by.get_mut(*v as usize) {
                    list.push((k, *d));
                }
            }
        }
        let mut watches: Vec<Watch> = Vec::new();
        let mut point_vertices: std::collections::BTreeSet<u32> = map.points.values().copied().collect();
        let mut add_vertex = |v: u32, per_axis: [Vec<(usize, f32)>; 3], weight: f32| {
            for (axis, per_fap) in per_axis.into_iter().enumerate() {
                let mut per_target = vec![0.0f32; targets.len()];
                for (k, d) in &moved_by[v as usize] {
                    per_target[*k] = d[axis];
                }
                watches.push(Watch { per_fap, per_target, scale: weight / fapu.mw0 });
            }
        };
        let axes = |list: &[(usize, [f32; 3])]| -> [Vec<(usize, f32)>; 3] {
            std::array::from_fn(|a| list.iter().map(|(i, d)| (*i, d[a])).collect())
        };
        // What DynaFeX's FAP rig would do on this mesh, rigged by these points: the FAPs'
        // influences overlap (a lip point moves with its neighbours' FAPs too), so frames look
        // on the rig as on DynaFeX's own heads, and it says how every vertex moves, not only
        // the feature points. Without such a rig, each point moves by its own FAPs only (the
        // standard's definition).
        let eye_shapes = arkit.iter().flatten().any(|&k| (1..=4).contains(&k) || (8..=11).contains(&k));
        let limits;
        let watched;
        match super::deform::FaceRig::new(mesh, &map) {
            Ok(rig) => {
                limits =
                    (0..FAP_COUNT).map(|i| (rig.limited_value(i, f32::MIN), rig.limited_value(i, f32::MAX))).collect();
                // Without eyeLook shapes the eyeballs turn as rigid parts: no shape is fitted to
                // their motion, or they would turn twice.
                let on_eye = |v: u32| !eye_shapes && matches!(rig.parts.get(v as usize), Some(super::Part::Eye(_)));
                point_vertices.retain(|v| !on_eye(*v));
                let others: Vec<u32> = (0..n as u32)
                    .filter(|v| !moved_by[*v as usize].is_empty() && !point_vertices.contains(v) && !on_eye(*v))
                    .collect();
                let stride = others.len().div_ceil(MAX_WATCHED).max(1);
                let sample: Vec<u32> = others.into_iter().step_by(stride).collect();
                // Feature points count as much as all the other vertices together.
                let point_weight = (sample.len() as f32 / point_vertices.len().max(1) as f32).sqrt().max(1.0);
                let points: Vec<u32> = point_vertices.iter().copied().collect();
                for (v, response) in points.iter().zip(rig.responses_of(&points)) {
                    add_vertex(*v, axes(&response), point_weight);
                }
                for (v, response) in sample.iter().zip(rig.responses_of(&sample)) {
                    add_vertex(*v, axes(&response), 1.0);
                }
                watched = (point_vertices.len() + sample.len(), true);
            }
            Err(_) => {
                limits = vec![(f32::NEG_INFINITY, f32::INFINITY); FAP_COUNT];
                for (v, list) in standard_response(mesh, &map, &fapu) {
                    add_vertex(v, axes(&list), 1.0);
                }
                watched = (point_vertices.len(), false);
            }
        }
        // The eyeballs' FAPs, fitted through the ARKit table's eyeLook signatures.
        if eye_shapes {
            for i in 22..26 {
                let per_target = arkit.iter().map(|a| a.map_or(0.0, |k| ARKIT_TABLE[k].signature()[i])).collect();
                watches.push(Watch {
                    per_fap: vec![(i, 1.0)],
                    per_target,
                    scale: 1.0 / crate::mpeg4::fap::FAPS[i].max_magnitude,
                });
            }
        }
        let columns: Vec<Vec<f32>> =
            (0..targets.len()).map(|k| watches.iter().map(|w| w.per_target[k]).collect()).collect();
        let scale: Vec<f32> = watches.iter().map(|w| w.scale).collect();
        let mut inputs = vec![vec![0.0f32; FAP_COUNT]; watches.len()];
        for (row, w) in inputs.iter_mut().zip(&watches) {
            for (i, c) in &w.per_fap {
                row[*i] += c;
            }
        }
        let solver = BoundedSolver::through(&columns, &scale, 1e-3, &inputs);
        Ok(BlendRig { targets, placements, missing, fapu, watched, solver, limits, eye_shapes })
    }

    /// The feature points as a map (for drawing and for saving).
    pub fn map(&self) -> FeaturePointMap {
        FeaturePointMap { points: self.placements.iter().map(|p| (p.point, p.vertex)).collect(), ..Default::default() }
    }

    /// The frame's FAP values as the fit takes them (masked, within the rig's limits).
    fn input_of(&self, frame: &FapFrame) -> [f32; FAP_COUNT] {
        std::array::from_fn(|i| {
            if frame.mask.contains_index(i) { frame.values[i].clamp(self.limits[i].0, self.limits[i].1) } else { 0.0 }
        })
    }

    /// The weights of one frame on its own (no previous frame: what a still or a scrub shows).
    pub fn weights(&self, frame: &FapFrame) -> Vec<f32> {
        let mut solver = self.solver.clone();
        solver.reset();
        let mut w = Vec::new();
        solver.solve(&self.input_of(frame), &mut w);
        w
    }

    /// The weights of frames in order, each pulled a little towards the one before (exports).
    pub fn weights_of_frames(&self, frames: &[FapFrame]) -> Vec<Vec<f32>> {
        let mut solver = self.solver.clone();
        solver.reset();
        frames
            .iter()
            .map(|f| {
                let mut w = Vec::new();
                solver.solve(&self.input_of(f), &mut w);
                w
            })
            .collect()
    }

    /// `rest` moved by the targets at `weights`, into `out`.
    pub fn apply(&self, rest: &[[f32; 3]], weights: &[f32], out: &mut Vec<[f32; 3]>) {
        out.clear();
        out.extend_from_slice(rest);
        for (t, w) in self.targets.iter().zip(weights) {
            if *w == 0.0 {
                continue;
            }
            for (v, d) in &t.deltas {
                if let Some(p) = out.get_mut(*v as usize) {
                    for k in 0..3 {
                        p[k] += w * d[k];
                    }
                }
            }
        }
    }
}

/// A vertex's motion per unit of each FAP: (FAP index, displacement).
type Response = Vec<(usize, [f32; 3])>;

/// The standard's motion of each feature-point vertex per unit of each FAP: a FAP moves its
/// own point by FAPU along its direction; the lower lip and chin ride the jaw's FAPs (3, 14,
/// 15) by height from the lip line to the chin, as the FAP rig's jaw weights have it.
fn standard_response(mesh: &ObjMesh, map: &FeaturePointMap, fapu: &FapuDistances) -> Vec<(u32, Response)> {
    let at = |id: FeaturePointId| map.position(mesh, id).ok();
    let mut jaw: BTreeMap<FeaturePointId, f32> = BTreeMap::new();
    if let (Some(l), Some(r), Some(chin)) = (at(fp(8, 3)), at(fp(8, 4)), at(fp(2, 1))) {
        let line = 0.5 * (l[1] + r[1]);
        let span = (line - chin[1]).max(1e-6);
        for id in [fp(2, 3), fp(2, 8), fp(2, 9), fp(8, 2), fp(8, 7), fp(8, 8), fp(2, 10)] {
            if let Some(p) = at(id) {
                let s = ((line - p[1]) / span).clamp(0.0, 1.0);
                jaw.insert(id, s * s * (3.0 - 2.0 * s));
            }
        }
    }
    let mut per_point: BTreeMap<FeaturePointId, Vec<(usize, [f32; 3])>> = BTreeMap::new();
    for fap in FapId::all().filter(|f| !f.is_high_level()) {
        let info = fap.info();
        let (Some(unit), Some(point)) = (info.unit, info.feature_point_id()) else {
            continue;
        };
        let step = fap_direction(fap.number()).map(|d| d * fapu.unit_value(unit));
        per_point.entry(point).or_default().push((fap.index(), step));
        if matches!(fap.number(), 3 | 14 | 15) {
            for (id, share) in &jaw {
                per_point.entry(*id).or_default().push((fap.index(), step.map(|c| c * share)));
            }
        }
    }
    // Points on one vertex move by the mean of their motions.
    let mut on_vertex: BTreeMap<u32, Vec<FeaturePointId>> = BTreeMap::new();
    for (id, v) in &map.points {
        on_vertex.entry(*v).or_default().push(*id);
    }
    on_vertex
        .into_iter()
        .map(|(v, ids)| {
            let share = 1.0 / ids.len() as f32;
            let list = ids
                .iter()
                .flat_map(|id| per_point.get(id).cloned().unwrap_or_default())
                .map(|(i, d)| (i, d.map(|c| c * share)))
                .collect();
            (v, list)
        })
        .collect()
}

/// The feature points of an ARKit-named rig, from what its shapes move and the mesh.
fn place_points<'a>(
    mesh: &ObjMesh,
    by_arkit: &dyn Fn(&str) -> Option<&'a MorphTarget>,
) -> Result<Vec<Placement>, FaceError> {
    let need = |what: &str| {
        FaceError::Rig(format!(
            "the rig has no {what} shape to find its face by; give its feature points with a map (--map) or name its shapes as ARKit does"
        ))
    };
    let pos = |v: u32| mesh.positions.get(v as usize).copied().unwrap_or([0.0; 3]);
    let tree = VertexTree::all(&mesh.positions);
    let mut out: Vec<Placement> = Vec::new();
    let corner = |name: &str| by_arkit(name).and_then(|t| most_moved(t, |_| true)).map(|(v, _)| v);
    let (Some(left), Some(right)) = (corner("mouthSmileLeft"), corner("mouthSmileRight")) else {
        return Err(need("mouthSmileLeft/mouthSmileRight"));
    };
    // The midline: the mean x of what jawOpen moves, weighted by how far (a symmetric shape),
    // else halfway between the smile's corners (which a mesh's uneven vertices can skew).
    let centre_x = by_arkit("jawOpen")
        .and_then(|t| {
            let (mut sum, mut weight) = (0.0f64, 0.0f64);
            for (v, d) in &t.deltas {
                let w = f64::from((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
                sum += w * f64::from(pos(*v)[0]);
                weight += w;
            }
            (weight > 0.0).then(|| (sum / weight) as f32)
        })
        .unwrap_or(0.5 * (pos(left)[0] + pos(right)[0]));
    let mw0 = (pos(left)[0] - pos(right)[0]).abs().max(1e-6);
    let corner_y = 0.5 * (pos(left)[1] + pos(right)[1]);
    for &((g, i), shape, side) in ANCHORS {
        let Some(t) = by_arkit(shape) else { continue };
        let keep = |v: u32| {
            let x = pos(v)[0] - centre_x;
            // A sneer lifts the upper lip with the nose's wings: the wings are well above it.
            let height_ok = g != 9 || pos(v)[1] > corner_y + 0.35 * mw0;
            height_ok
                && match side {
                    1 => x > 0.05 * mw0,
                    -1 => x < -0.05 * mw0,
                    _ => true,
                }
        };
        let Some((_, full)) = most_moved(t, keep) else { continue };
        // A turn moves a ring of points as far (an eyeball's equator): the front one of those
        // moved nearly furthest.
        let front = t
            .deltas
            .iter()
            .filter(|(v, d)| keep(*v) && (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() >= 0.95 * full)
            .map(|(v, _)| *v)
            .max_by(|a, b| pos(*a)[2].total_cmp(&pos(*b)[2]));
        if let Some(v) = front {
            out.push(Placement { point: fp(g, i), vertex: v, how: format!("moved most by {shape}") });
        }
    }
    // The inner lip corners sit on the outer ones.
    for (inner, outer) in [(fp(2, 4), fp(8, 3)), (fp(2, 5), fp(8, 4))] {
        if let Some(v) = out.iter().find(|p| p.point == outer).map(|p| p.vertex) {
            out.push(Placement { point: inner, vertex: v, how: format!("the outer lip corner ({outer})") });
        }
    }
    let get = |out: &[Placement], id: FeaturePointId| out.iter().find(|p| p.point == id).map(|p| pos(p.vertex));
    if get(&out, fp(3, 1)).is_none() || get(&out, fp(3, 2)).is_none() {
        return Err(need("eyeBlinkLeft/eyeBlinkRight"));
    }
    // The lips' middles: the vertex near the midline the lip shapes move most, above and below
    // the corners.
    for (ids, shapes, above) in [([fp(8, 1), fp(2, 2)], UPPER_LIP, true), ([fp(8, 2), fp(2, 3)], LOWER_LIP, false)] {
        let near_mid = |v: u32| {
            let p = pos(v);
            (p[0] - centre_x).abs() < 0.12 * mw0 && if above { p[1] > corner_y } else { p[1] < corner_y }
        };
        let best = shapes
            .iter()
            .filter_map(|s| by_arkit(s).map(|t| (s, t)))
            .filter_map(|(s, t)| most_moved(t, near_mid).map(|(v, d)| (s, v, d)))
            .max_by(|a, b| a.2.total_cmp(&b.2));
        if let Some((shape, v, _)) = best {
            for id in ids {
                out.push(Placement { point: id, vertex: v, how: format!("moved most by {shape} at the midline") });
            }
        }
    }
    // The chin (2.1): the most forward point near the midline, well below the lower lip, that
    // jawOpen moves (the lower lip and teeth move as far or further, and the neck under the jaw
    // as far but further back).
    let jaw = by_arkit("jawOpen").ok_or_else(|| need("jawOpen"))?;
    let below = get(&out, fp(8, 2)).map_or(corner_y, |p| p[1]) - 0.3 * mw0;
    let under_lips = |v: u32| {
        let p = pos(v);
        (p[0] - centre_x).abs() < 0.1 * mw0 && p[1] < below
    };
    // How far jawOpen moves the jaw there (its lips may move further, by the lip shapes a bake
    // folds into it).
    let (_, full) = most_moved(jaw, under_lips).ok_or_else(|| need("jawOpen"))?;
    let candidates: Vec<u32> = jaw
        .deltas
        .iter()
        .filter(|(v, d)| under_lips(*v) && (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() > 0.3 * full)
        .map(|(v, _)| *v)
        .collect();
    let front = candidates.iter().map(|v| pos(*v)[2]).fold(f32::NEG_INFINITY, f32::max);
    // The bottom of the chin: the lowest of those near the front (the neck under the jaw lies
    // further back).
    let chin = candidates
        .iter()
        .copied()
        .filter(|v| pos(*v)[2] >= front - 0.35 * mw0)
        .min_by(|a, b| pos(*a)[1].total_cmp(&pos(*b)[1]))
        .ok_or_else(|| need("jawOpen"))?;
    out.push(Placement {
        point: fp(2, 1),
        vertex: chin,
        how: "the bottom of what jawOpen moves, below the lips".into(),
    });
    // The eyes: lid travel of a blink is the lid gap (IRISD0); pupils a little below the upper
    // lid when there are no eyeLook shapes; lower lids a lid gap below the upper ones.
    for (upper, lower, pupil, blink) in
        [(fp(3, 1), fp(3, 3), fp(3, 5), "eyeBlinkLeft"), (fp(3, 2), fp(3, 4), fp(3, 6), "eyeBlinkRight")]
    {
        let Some(u) = get(&out, upper) else { continue };
        let gap = by_arkit(blink).and_then(|t| most_moved(t, |_| true)).map_or(0.18 * mw0, |(_, d)| d);
        if get(&out, pupil).is_none() {
            let v = nearest(&tree, [u[0], u[1] - 0.5 * gap, u[2]]);
            out.push(Placement { point: pupil, vertex: v, how: format!("half {blink}'s travel below the upper lid") });
        }
        let v = nearest(&tree, [u[0], u[1] - gap, u[2]]);
        out.push(Placement { point: lower, vertex: v, how: format!("{blink}'s travel below the upper lid") });
    }
    // The bottom of the nose (9.15): between the nostrils, or a third of the way from the upper
    // lip to the pupils.
    let upper_lip = get(&out, fp(8, 1)).unwrap_or([centre_x, corner_y + 0.1 * mw0, pos(left)[2]]);
    let eyes_y = match (get(&out, fp(3, 5)), get(&out, fp(3, 6))) {
        (Some(a), Some(b)) => 0.5 * (a[1] + b[1]),
        _ => corner_y + 1.2 * mw0,
    };
    let nose = match (get(&out, fp(9, 1)), get(&out, fp(9, 2))) {
        (Some(a), Some(b)) => [centre_x, 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])],
        _ => [centre_x, upper_lip[1] + 0.3 * (eyes_y - upper_lip[1]), upper_lip[2] + 0.2 * mw0],
    };
    let (v, how) = (nearest(&tree, nose), "between the nostrils (or from the lips and eyes)");
    out.push(Placement { point: fp(9, 15), vertex: v, how: how.into() });
    if get(&out, fp(2, 2)).is_none() {
        let v = nearest(&tree, upper_lip);
        out.push(Placement { point: fp(2, 2), vertex: v, how: "above the lip corners at the midline".into() });
    }
    Ok(out)
}
