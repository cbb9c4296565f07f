//! A clip on an MPEG-4 face as one animated glTF binary (GLB) that Blender, three.js, Unity and
//! Unreal play: the face's mesh with one morph target per translation FAP and direction the clip
//! uses (exact, since the rig moves every vertex linearly in each such FAP), the eyeballs and
//! the head as nodes turned by rotation channels (FAPs 23-26 and 48-50), and one animation
//! sampled at the clip's frame rate. Vertex colours carry the face's look.

use glam::Quat;
use serde_json::{Value, json};

use super::glb::{GlbBuilder, ViewKind};
use crate::face::MorphTarget;
use crate::mpeg4::fap::Directionality;
use crate::mpeg4::fapu::AU_RAD;
use crate::mpeg4::{FapFrame, FapId};
use crate::render::FaceView;

/// The FAPs that turn the head (pitch, yaw, roll), 0-based.
const HEAD_PITCH: usize = 47;
const HEAD_YAW: usize = 48;
const HEAD_ROLL: usize = 49;

/// One morph target: a FAP in one direction, its delta the displacement at `reference_fapu`.
#[derive(Clone, Debug, PartialEq)]
pub struct FapTarget {
    /// 0-based FAP index.
    pub fap_index: usize,
    /// +1 or -1.
    pub sign: f32,
    /// The FAP value (in FAPU, in the target's direction) at which the target's weight is 1:
    /// the FAP's plausible magnitude, so weights stay in [0, 1].
    pub reference_fapu: f32,
    /// `open_jaw`, or `raise_b_midlip_neg` for a negative direction.
    pub name: String,
}

impl FapTarget {
    /// The target's weight for a FAP value (already limited by the rig).
    pub fn weight(&self, value_fapu: f32) -> f32 {
        (self.sign * value_fapu).max(0.0) / self.reference_fapu
    }
}

/// The morph targets of every translation FAP the rig moves, in both directions of a
/// bidirectional FAP.
pub fn fap_targets(face: &FaceView) -> Vec<FapTarget> {
    let mut out = Vec::new();
    for field in face.rig.fap_fields() {
        let Some(fap) = FapId::from_index(field.fap_index) else { continue };
        let info = fap.info();
        let signs: &[f32] = match info.directionality {
            Directionality::Unidirectional => &[1.0],
            Directionality::Bidirectional => &[1.0, -1.0],
            Directionality::HighLevel => &[],
        };
        for &sign in signs {
            let name = if sign > 0.0 { info.name.to_string() } else { format!("{}_neg", info.name) };
            out.push(FapTarget { fap_index: field.fap_index, sign, reference_fapu: info.max_magnitude, name });
        }
    }
    out
}

/// The rig's value of a frame's FAP, as the deformation applies it.
fn applied(face: &FaceView, frame: &FapFrame, fap_index: usize) -> f32 {
    if frame.mask.contains_index(fap_index) { face.rig.limited_value(fap_index, frame.values[fap_index]) } else { 0.0 }
}

/// The head's rotation in a frame: pitch, then yaw, then roll, as the rig turns it.
pub fn head_rotation(frame: &FapFrame) -> Quat {
    let v = |i: usize| frame.values[i] * AU_RAD;
    Quat::from_rotation_z(v(HEAD_ROLL)) * Quat::from_rotation_y(v(HEAD_YAW)) * Quat::from_rotation_x(v(HEAD_PITCH))
}

/// A sub-mesh: the source vertices it holds (local order) and its triangles in local indices,
/// in runs of one group and one sidedness (each a primitive, its material named after the group).
struct Piece {
    vertices: Vec<u32>,
    runs: Vec<Run>,
}

/// Triangles of one group, drawn from one side or both.
struct Run {
    group: String,
    double_sided: bool,
    indices: Vec<u32>,
}

impl Piece {
    fn new(vertices: Vec<u32>) -> Piece {
        Piece { vertices, runs: Vec::new() }
    }

    fn is_empty(&self) -> bool {
        self.runs.iter().all(|r| r.indices.is_empty())
    }
}

/// The face split into the part morph targets move (everything but the eyeballs, or everything
/// when `rigid_eyes` is off) and one rigid piece per eyeball; `local[v]` is vertex v's index in
/// its piece.
fn split(face: &FaceView, rigid_eyes: bool) -> (Vec<Piece>, Vec<u32>) {
    let n = face.rig.rest().len();
    let eyes: Vec<_> = if rigid_eyes { face.rig.rigid_turns().collect() } else { Vec::new() };
    let mut piece_of = vec![0usize; n];
    for (k, e) in eyes.iter().enumerate() {
        for &v in e.vertices {
            piece_of[v as usize] = k + 1;
        }
    }
    // A triangle joining an eyeball to the skin (not met in practice) stays with the skin, and
    // its eyeball vertices with it.
    let (triangles, culled) = face.triangles();
    for t in triangles {
        let p = piece_of[t[0] as usize];
        if t.iter().any(|v| piece_of[*v as usize] != p) {
            for v in t {
                piece_of[*v as usize] = 0;
            }
        }
    }
    let mut pieces: Vec<Piece> = (0..=eyes.len()).map(|_| Piece::new(Vec::new())).collect();
    let mut local = vec![0u32; n];
    for v in 0..n {
        let piece = &mut pieces[piece_of[v]];
        local[v] = piece.vertices.len() as u32;
        piece.vertices.push(v as u32);
    }
    for (group, range) in face.groups() {
        for k in range.clone() {
            let t = triangles[k];
            let piece = &mut pieces[piece_of[t[0] as usize]];
            let double_sided = k >= culled;
            let same = piece.runs.last().is_some_and(|r| r.group == *group && r.double_sided == double_sided);
            if !same {
                piece.runs.push(Run { group: group.clone(), double_sided, indices: Vec::new() });
            }
            if let Some(run) = piece.runs.last_mut() {
                run.indices.extend(t.iter().map(|v| local[*v as usize]));
            }
        }
    }
    (pieces, local)
}

/// The materials written: one per group and sidedness, named after the group (so that a
/// reader finds the face's parts again: teeth, tongue, eyes), white (vertex colours carry the
/// look).
#[derive(Default)]
struct Materials {
    list: Vec<(String, bool)>,
}

impl Materials {
    fn index(&mut self, group: &str, double_sided: bool) -> usize {
        let key = (group.to_string(), double_sided);
        match self.list.iter().position(|m| *m == key) {
            Some(i) => i,
            None => {
                self.list.push(key);
                self.list.len() - 1
            }
        }
    }

    fn json(&self) -> Value {
        Value::Array(
            self.list
                .iter()
                .map(|(name, double)| {
                    json!({
                        "name": name,
                        "pbrMetallicRoughness": { "baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.6 },
                        "doubleSided": double
                    })
                })
                .collect(),
        )
    }
}

/// Writes a piece's vertex attributes; returns the primitives' JSON (one per run).
fn primitives(
    glb: &mut GlbBuilder,
    materials: &mut Materials,
    face: &FaceView,
    normals: &[[f32; 3]],
    piece: &Piece,
    targets: &[Value],
    origin: [f32; 3],
) -> Vec<Value> {
    let rest = face.rig.rest();
    let colours = face.colours();
    let positions: Vec<f32> = piece
        .vertices
        .iter()
        .flat_map(|v| std::array::from_fn::<f32, 3, _>(|k| rest[*v as usize][k] - origin[k]))
        .collect();
    let normals: Vec<f32> = piece
        .vertices
        .iter()
        .flat_map(|v| {
            let n = normals[*v as usize];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            // A vertex of no triangle, or of degenerate ones only, still needs a unit normal.
            if len > 1e-12 { n.map(|c| c / len) } else { [0.0, 0.0, 1.0] }
        })
        .collect();
    let colours: Vec<f32> = piece.vertices.iter().flat_map(|v| colours[*v as usize][..3].to_vec()).collect();
    let position = glb.floats(&positions, 3, ViewKind::Vertices, true);
    let normal = glb.floats(&normals, 3, ViewKind::Vertices, false);
    let colour = glb.floats(&colours, 3, ViewKind::Vertices, false);
    let mut out = Vec::new();
    for run in &piece.runs {
        if run.indices.is_empty() {
            continue;
        }
        let material = materials.index(&run.group, run.double_sided);
        let accessor = glb.indices(&run.indices);
        let mut p = json!({
            "attributes": { "POSITION": position, "NORMAL": normal, "COLOR_0": colour },
            "indices": accessor,
            "material": material,
            "mode": 4
        });
        if !targets.is_empty() {
            p["targets"] = Value::Array(targets.to_vec());
        }
        out.push(p);
    }
    out
}

/// The channels of an animation, one sample a frame.
struct Animation<'a> {
    fps: f64,
    /// Per frame, one weight per target.
    weights: &'a [Vec<f32>],
    /// The head's rotation per frame (when it turns).
    head: Option<Vec<Quat>>,
    /// Per eyeball of the rig, its rotation per frame (when it turns).
    eyes: Vec<Option<Vec<Quat>>>,
}

/// Rotations worth a channel: some frame turns.
fn turning(qs: Vec<Quat>) -> Option<Vec<Quat>> {
    qs.iter().any(|q| *q != Quat::IDENTITY).then_some(qs)
}

/// The scene as a GLB: a node "head" (turning about the rig's head pivot) holding the face
/// with `targets` and, with `rigid_eyes`, a node per eyeball (turning about its centre).
fn scene_glb(
    face: &FaceView,
    name: &str,
    targets: &[MorphTarget],
    rigid_eyes: bool,
    animation: Option<&Animation>,
) -> Vec<u8> {
    let (pieces, local) = split(face, rigid_eyes);
    let normals = face.rig.normals(face.rig.rest());
    let mut glb = GlbBuilder::default();
    let mut materials = Materials::default();
    let body_count = pieces[0].vertices.len();
    let mut target_json = Vec::new();
    for t in targets {
        let mut entries: Vec<(u32, [f32; 3])> = t
            .deltas
            .iter()
            .filter(|(v, _)| pieces[0].vertices.get(local[*v as usize] as usize) == Some(v))
            .map(|&(v, d)| (local[v as usize], d))
            .collect();
        entries.sort_by_key(|e| e.0);
        entries.dedup_by_key(|e| e.0);
        target_json.push(json!({ "POSITION": glb.sparse_vec3(body_count, &entries) }));
    }
    let pivot = face.rig.head_pivot();
    let mut body = json!({
        "name": "face",
        "primitives": primitives(&mut glb, &mut materials, face, &normals, &pieces[0], &target_json, [0.0; 3]),
    });
    if !targets.is_empty() {
        body["weights"] = json!(vec![0.0; targets.len()]);
        body["extras"] = json!({ "targetNames": targets.iter().map(|t| t.name.clone()).collect::<Vec<_>>() });
    }
    let mut meshes = vec![body];
    // eye_left, eye_right, lower_teeth, tongue.
    let side = |e: &crate::face::RigidTurn| e.part.name();
    let mut nodes = vec![json!({ "name": "head", "translation": pivot, "children": [] })];
    nodes.push(json!({ "name": "face", "mesh": 0, "translation": pivot.map(|c| -c) }));
    let mut children = vec![1];
    let mut eye_nodes = Vec::new();
    let eyes: Vec<_> = if rigid_eyes { face.rig.rigid_turns().collect() } else { Vec::new() };
    for (k, e) in eyes.iter().enumerate() {
        let piece = &pieces[k + 1];
        if piece.is_empty() {
            continue;
        }
        let primitives = primitives(&mut glb, &mut materials, face, &normals, piece, &[], e.centre);
        meshes.push(json!({ "name": side(e), "primitives": primitives }));
        let turn = nodes.len();
        nodes.push(json!({
            "name": side(e),
            "translation": [e.centre[0] - pivot[0], e.centre[1] - pivot[1], e.centre[2] - pivot[2]],
            "children": [turn + 1]
        }));
        nodes.push(json!({ "name": format!("{}_mesh", side(e)), "mesh": meshes.len() - 1 }));
        children.push(turn);
        eye_nodes.push((turn, k));
    }
    nodes[0]["children"] = json!(children);
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    if let Some(anim) = animation.filter(|a| !a.weights.is_empty()) {
        let times: Vec<f32> = (0..anim.weights.len()).map(|i| (i as f64 / anim.fps) as f32).collect();
        let input = glb.floats(&times, 1, ViewKind::Other, true);
        let mut channel = |glb: &mut GlbBuilder, data: &[f32], n: usize, node: usize, path: &str| {
            let output = glb.floats(data, n, ViewKind::Other, false);
            samplers.push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
            channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": node, "path": path } }));
        };
        if !targets.is_empty() {
            let data: Vec<f32> = anim.weights.iter().flatten().copied().collect();
            channel(&mut glb, &data, 1, 1, "weights");
        }
        let quats = |qs: &[Quat]| -> Vec<f32> { qs.iter().flat_map(|q| q.normalize().to_array()).collect() };
        if let Some(head) = &anim.head {
            channel(&mut glb, &quats(head), 4, 0, "rotation");
        }
        for (node, k) in &eye_nodes {
            if let Some(Some(turns)) = anim.eyes.get(*k) {
                channel(&mut glb, &quats(turns), 4, *node, "rotation");
            }
        }
    }
    let mut document = json!({
        "asset": { "version": "2.0", "generator": concat!("DynaFeX ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "name": name, "nodes": [0] }],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials.json()
    });
    if !channels.is_empty() {
        document["animations"] = json!([{ "name": name, "samplers": samplers, "channels": channels }]);
    }
    glb.finish(document)
}

/// The GLB of `frames` (played at `fps`) on `face`: one morph target per translation FAP and
/// direction some frame uses, the eyeballs and the head turning on nodes.
pub fn glb_of_frames(face: &FaceView, fps: f64, name: &str, frames: &[FapFrame]) -> Vec<u8> {
    // A blendshape rig keeps its own targets, at the weights solved frame by frame.
    let eyes: Vec<Option<Vec<Quat>>> =
        face.rig.rigid_turns().map(|e| turning(frames.iter().map(|f| e.rotation(f)).collect())).collect();
    let head = turning(frames.iter().map(head_rotation).collect());
    if let Some(blend) = face.rig.blend() {
        let weights = blend.weights_of_frames(frames);
        let rigid_eyes = !eyes.is_empty();
        let animation = Animation { fps, weights: &weights, head, eyes };
        return scene_glb(face, name, &blend.targets, rigid_eyes, Some(&animation));
    }
    let all = fap_targets(face);
    let weights: Vec<Vec<f32>> =
        frames.iter().map(|f| all.iter().map(|t| t.weight(applied(face, f, t.fap_index))).collect()).collect();
    let used: Vec<usize> = (0..all.len()).filter(|&k| weights.iter().any(|w| w[k] > 0.0)).collect();
    let fields: Vec<_> = face.rig.fap_fields().collect();
    let targets: Vec<MorphTarget> = used
        .iter()
        .map(|&k| {
            let t = &all[k];
            let scale = t.sign * t.reference_fapu;
            let deltas = fields
                .iter()
                .find(|f| f.fap_index == t.fap_index)
                .map(|f| f.vertices.iter().map(|&(v, w)| (v, f.step.map(|s| s * scale * w))).collect())
                .unwrap_or_default();
            MorphTarget { name: t.name.clone(), deltas }
        })
        .collect();
    let used_weights: Vec<Vec<f32>> = weights.iter().map(|w| used.iter().map(|&k| w[k]).collect()).collect();
    let animation = Animation { fps, weights: &used_weights, head, eyes };
    scene_glb(face, name, &targets, true, Some(&animation))
}

/// The face's displacement by one pose of its FAP rig, as a morph target (vertices that move
/// less than a millionth of the head's size left out).
pub fn posed_target(face: &FaceView, name: &str, pose: &FapFrame) -> MorphTarget {
    let rest = face.rig.rest();
    let mut posed = Vec::new();
    face.rig.deform(pose, &mut posed);
    let (lo, hi) = rest.iter().fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p[1]), b.max(p[1])));
    let floor = 1e-6 * (hi - lo).max(1e-9);
    let deltas = rest
        .iter()
        .zip(&posed)
        .enumerate()
        .filter_map(|(v, (r, p))| {
            let d = [p[0] - r[0], p[1] - r[1], p[2] - r[2]];
            (d.iter().any(|c| c.abs() > floor)).then_some((v as u32, d))
        })
        .collect();
    MorphTarget { name: name.to_string(), deltas }
}

/// The face baked into the 52 ARKit blendshapes: each one its FAP rig posed by the shape's FAP
/// signature (`blendshape::arkit`), the eyeballs' turns included as displacements (as ARKit
/// heads carry their eyeLook shapes); no animation.
pub fn arkit_head_glb(face: &FaceView, name: &str) -> Vec<u8> {
    let targets: Vec<MorphTarget> = crate::blendshape::ARKIT_TABLE
        .iter()
        .map(|row| {
            let pose = FapFrame { values: row.signature(), mask: crate::mpeg4::FapMask::ALL };
            posed_target(face, row.name, &pose)
        })
        .collect();
    scene_glb(face, name, &targets, false, None)
}
