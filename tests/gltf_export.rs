//! The animated GLB export, checked by readers no one here wrote: the `gltf` crate reads it back
//! (accessors, sparse targets, node tree, animation samplers) and its evaluation at each frame
//! must equal the rig's own deformation; the Khronos glTF-Validator must find no error and no
//! warning (scripts/test installs it under tools/gltf-check).
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

mod glb;
mod validator;

use std::path::PathBuf;

use validator::validate;

use dynafex::face::{FeaturePointMap, read_mesh};
use dynafex::mpeg4::FapFrame;
use dynafex::render::FaceView;
use glam::{Mat4, Quat, Vec3};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn face(folder: &str, stem: &str) -> FaceView {
    let dir = root().join("assets/faces").join(folder);
    let mesh = read_mesh(&dir.join(format!("{stem}.obj"))).unwrap();
    let map = FeaturePointMap::parse(&std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))).unwrap()).unwrap();
    FaceView::new(&mesh, &map).unwrap()
}

fn demo_frames() -> (f64, Vec<FapFrame>) {
    let loaded = dynafex::clip::io::load_clip(&root().join("assets/demo/demo.toml")).unwrap();
    let synth = dynafex::synth::Synthesizer::new(&loaded.clip, &loaded.phonemes).unwrap();
    (synth.fps(), synth.render())
}

/// Every vertex of the GLB's scene at keyframe `k`, world space, with its rest position.
fn evaluate(bytes: &[u8], k: usize) -> Vec<(Vec3, Vec3)> {
    let gltf = gltf::Gltf::from_slice(bytes).unwrap();
    let blob = gltf.blob.clone().unwrap();
    let data = |_: gltf::Buffer| Some(blob.as_slice());
    // Animated values at keyframe k.
    let mut rotation: std::collections::HashMap<usize, Quat> = Default::default();
    let mut weights: std::collections::HashMap<usize, Vec<f32>> = Default::default();
    for anim in gltf.animations() {
        for ch in anim.channels() {
            let reader = ch.reader(data);
            let node = ch.target().node().index();
            let times: Vec<f32> = reader.read_inputs().unwrap().collect();
            match reader.read_outputs().unwrap() {
                gltf::animation::util::ReadOutputs::Rotations(r) => {
                    let q: Vec<[f32; 4]> = r.into_f32().collect();
                    assert_eq!(q.len(), times.len());
                    rotation.insert(node, Quat::from_array(q[k]));
                }
                gltf::animation::util::ReadOutputs::MorphTargetWeights(w) => {
                    let w: Vec<f32> = w.into_f32().collect();
                    let n = w.len() / times.len();
                    weights.insert(node, w[k * n..(k + 1) * n].to_vec());
                }
                _ => panic!("unexpected channel"),
            }
        }
    }
    let mut out = Vec::new();
    fn walk(
        node: gltf::Node,
        parent: Mat4,
        rotation: &std::collections::HashMap<usize, Quat>,
        weights: &std::collections::HashMap<usize, Vec<f32>>,
        blob: &[u8],
        out: &mut Vec<(Vec3, Vec3)>,
    ) {
        let (t, r, s) = node.transform().decomposed();
        let r = rotation.get(&node.index()).copied().unwrap_or(Quat::from_array(r));
        let world = parent * Mat4::from_scale_rotation_translation(Vec3::from(s), r, Vec3::from(t));
        if let Some(mesh) = node.mesh() {
            let w = weights.get(&node.index()).cloned().unwrap_or_default();
            // The primitives of a mesh share its vertices: read them once.
            if let Some(p) = mesh.primitives().next() {
                let reader = p.reader(|_| Some(blob));
                let rest: Vec<Vec3> = reader.read_positions().unwrap().map(Vec3::from).collect();
                let mut pos = rest.clone();
                for (j, target) in reader.read_morph_targets().enumerate() {
                    let (Some(deltas), _, _) = target else { continue };
                    for (p, d) in pos.iter_mut().zip(deltas) {
                        *p += w[j] * Vec3::from(d);
                    }
                }
                out.extend(
                    pos.iter().zip(&rest).map(|(p, r)| (world.transform_point3(*p), world.transform_point3(*r))),
                );
            }
        }
        for child in node.children() {
            walk(child, world, rotation, weights, blob, out);
        }
    }
    for node in gltf.default_scene().unwrap().nodes() {
        walk(node, Mat4::IDENTITY, &rotation, &weights, &blob, &mut out);
    }
    out
}

/// The GLB evaluated at several frames against the rig, vertex by vertex (matched by rest
/// position): within 1e-5 of the head's height.
fn check_exact(view: &FaceView, fps: f64, frames: &[FapFrame]) -> Vec<u8> {
    let bytes = dynafex::export::gltf::glb_of_frames(view, fps, "demo", frames);
    let rest = view.rig.rest();
    let (lo, hi) = rest.iter().fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p[1]), b.max(p[1])));
    let tolerance = 1e-5 * (hi - lo);
    // The GLB's vertex order: the face's (all but the rigid parts that turn: eyeballs, lower
    // teeth, tongue), then each of those.
    let eyes: Vec<Vec<u32>> = view.rig.rigid_turns().map(|e| e.vertices.to_vec()).collect();
    let in_eye: std::collections::HashSet<u32> = eyes.iter().flatten().copied().collect();
    let order: Vec<usize> = (0..rest.len() as u32)
        .filter(|v| !in_eye.contains(v))
        .chain(eyes.iter().flatten().copied())
        .map(|v| v as usize)
        .collect();
    // The frames where the head, an eye and the jaw turn or open furthest, and a few others.
    let argmax = |fap: usize| {
        (0..frames.len()).max_by(|a, b| frames[*a].values[fap].abs().total_cmp(&frames[*b].values[fap].abs())).unwrap()
    };
    let mut picks = vec![argmax(2), argmax(48), argmax(47), argmax(22), argmax(24), argmax(18), 0, frames.len() / 2];
    picks.sort();
    picks.dedup();
    assert!(frames[argmax(48)].values[48] != 0.0, "the demo turns its head");
    assert!(frames[argmax(22)].values[22] != 0.0, "the demo moves its eyes");
    for k in picks {
        let mut want = Vec::new();
        view.rig.deform(&frames[k], &mut want);
        let got = evaluate(&bytes, k);
        assert_eq!(got.len(), rest.len(), "the GLB holds every vertex once");
        let mut worst = 0.0f32;
        for (v, (p, _)) in order.iter().zip(&got) {
            worst = worst.max(p.distance(Vec3::from(want[*v])));
        }
        assert!(worst <= tolerance, "frame {k}: a vertex is {worst} off (tolerance {tolerance})");
    }
    bytes
}

#[test]
fn the_demo_clip_as_glb_plays_as_the_rig_does_and_validates() {
    let (fps, frames) = demo_frames();
    let tmp = tempfile::tempdir().unwrap();
    let mut paths = Vec::new();
    for (folder, stem) in [("makehuman", "makehuman_head"), ("dynafex", "dynafex_head")] {
        let view = face(folder, stem);
        let bytes = check_exact(&view, fps, &frames);
        let path = tmp.path().join(format!("{stem}.glb"));
        std::fs::write(&path, bytes).unwrap();
        paths.push(path);
    }
    // A still clip (one frame, nothing moving) is a valid GLB too: no animation, no targets.
    let view = face("dynafex", "dynafex_head");
    let still = tmp.path().join("still.glb");
    std::fs::write(&still, dynafex::export::gltf::glb_of_frames(&view, 25.0, "still", &[FapFrame::NEUTRAL])).unwrap();
    paths.push(still);
    validate(&paths.iter().map(|p| p.as_path()).collect::<Vec<_>>());
}

#[test]
fn targets_carry_fap_names_and_weights_stay_within_zero_to_one() {
    let (fps, frames) = demo_frames();
    let view = face("makehuman", "makehuman_head");
    let bytes = dynafex::export::gltf::glb_of_frames(&view, fps, "demo", &frames);
    let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
    let names = glb::target_names(&bytes);
    assert!(names.contains(&"open_jaw".to_string()), "{names:?}");
    assert!(names.iter().all(|n| n.trim_end_matches("_neg").chars().all(|c| c.is_ascii_lowercase() || c == '_')));
    let blob = gltf.blob.clone().unwrap();
    for anim in gltf.animations() {
        for ch in anim.channels() {
            if let gltf::animation::util::ReadOutputs::MorphTargetWeights(w) =
                ch.reader(|_| Some(blob.as_slice())).read_outputs().unwrap()
            {
                let w: Vec<f32> = w.into_f32().collect();
                assert_eq!(w.len(), frames.len() * names.len());
                assert!(w.iter().all(|x| (0.0..=1.0).contains(x)), "weights in [0, 1]");
            }
        }
    }
}

#[test]
fn the_animator_s_hand_reaches_the_glb_a_brow_a_nod_and_a_softer_jaw() {
    use dynafex::clip::layers::{Key, Layer, LayerMode};
    let loaded = dynafex::clip::io::load_clip(&root().join("assets/demo/demo.toml")).unwrap();
    let mut clip = loaded.clip.clone();
    let mut brow = Layer::new("brow");
    for (t, v) in [(1.0, 0.0), (1.2, 250.0), (1.6, 0.0)] {
        brow.set_key("raise_l_i_eyebrow", Key::new(t, v));
    }
    let mut nod = Layer { mode: LayerMode::Override, ..Layer::new("nod") };
    for (t, v) in [(2.0, 0.0), (2.25, 14000.0), (2.5, -4000.0), (2.75, 0.0)] {
        nod.set_key("head_pitch", Key::new(t, v));
    }
    clip.layers = vec![brow, nod];
    clip.articulation.jaw_keys = vec![Key::new(6.4, 1.0), Key::new(6.8, 0.3)];
    let synth = |c: &dynafex::clip::Clip| dynafex::synth::Synthesizer::new(c, &loaded.phonemes).unwrap().render();
    let (hand, plain) = (synth(&clip), synth(&loaded.clip));
    let value =
        |frames: &[FapFrame], k: usize, fap: &str| frames[k].value(dynafex::mpeg4::FapId::from_name(fap).unwrap());
    assert!(value(&hand, 30, "raise_l_i_eyebrow") > value(&plain, 30, "raise_l_i_eyebrow") + 200.0);
    assert_eq!(value(&hand, 30, "raise_r_i_eyebrow"), value(&plain, 30, "raise_r_i_eyebrow"), "one brow");
    // Frame 56 is 2.24 s, a hundredth before the nod's deepest key.
    assert!((value(&hand, 56, "head_pitch") - 14000.0).abs() < 100.0, "the nod overrides the head's sway");
    let jaw = |f: &[FapFrame]| (170..228).map(|k| value(f, k, "open_jaw").abs()).sum::<f32>();
    assert!(jaw(&hand) < 0.6 * jaw(&plain), "a softer jaw on the last line: {} against {}", jaw(&hand), jaw(&plain));
    // The GLB plays exactly what the rig does with the hand's frames, and validates.
    let view = face("makehuman", "makehuman_head");
    let bytes = check_exact(&view, 25.0, &hand);
    let nodded = evaluate(&bytes, 56);
    let still = evaluate(&dynafex::export::gltf::glb_of_frames(&view, 25.0, "demo", &plain), 56);
    let moved = nodded.iter().zip(&still).map(|(a, b)| a.0.distance(b.0)).fold(0.0f32, f32::max);
    assert!(moved > 0.01, "the nod turns the head in the GLB: {moved}");
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("hand.glb");
    std::fs::write(&path, bytes).unwrap();
    validate(&[path.as_path()]);
}
