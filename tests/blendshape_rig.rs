//! Blendshape rigs driven by FAP frames. The round trip: the built-in head baked into the 52
//! ARKit shapes (`export-head --arkit`), read back as a rig with no map (its feature points
//! found from what its shapes move), driven by the demo clip and compared with the FAP rig's
//! own frames.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

mod rigs;
mod validator;

use rigs::{arkit_glb, builtin, root};

use dynafex::face::{BlendRig, FaceRig, read_gltf_scene};
use dynafex::mpeg4::{FapFrame, FeaturePointId};
use dynafex::render::FaceView;

fn demo_frames() -> Vec<FapFrame> {
    let loaded = dynafex::clip::io::load_clip(&root().join("assets/demo/demo.toml")).unwrap();
    dynafex::synth::Synthesizer::new(&loaded.clip, &loaded.phonemes).unwrap().render()
}

#[test]
fn an_arkit_rig_finds_its_feature_points_from_its_shapes() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = read_gltf_scene(&arkit_glb(tmp.path())).unwrap();
    assert_eq!(scene.targets.len(), 52);
    let rig = BlendRig::new(&scene.mesh, scene.targets.clone(), None).unwrap();
    assert!(rig.missing.is_empty(), "{:?}", rig.missing);
    let (mesh, map) = builtin();
    let fapu = map.measure_fapu(&mesh).unwrap();
    // Each point found lies near the hand-placed one.
    let mut errors: Vec<(f32, String)> = Vec::new();
    for p in &rig.placements {
        let Some(&truth) = map.points.get(&p.point) else { continue };
        let a = scene.mesh.positions[p.vertex as usize];
        let b = mesh.positions[truth as usize];
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt() / fapu.ens0;
        errors.push((d, format!("{} ({})", p.point, p.how)));
    }
    errors.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (d, what) in &errors {
        eprintln!("{d:.3} ENS0  {what}");
    }
    let median = errors[errors.len() / 2].0;
    assert!(median < 0.15, "median {median:.3} ENS0");
    assert!(errors[0].0 < 0.45, "worst {:.3} ENS0 at {}", errors[0].0, errors[0].1);
    for (name, got, want) in [
        ("MW0", rig.fapu.mw0, fapu.mw0),
        ("ES0", rig.fapu.es0, fapu.es0),
        ("IRISD0", rig.fapu.irisd0, fapu.irisd0),
        ("ENS0", rig.fapu.ens0, fapu.ens0),
        ("MNS0", rig.fapu.mns0, fapu.mns0),
    ] {
        eprintln!("{name}: {got} against {want}");
        assert!((got / want - 1.0).abs() < 0.15, "{name}: {got} against {want}");
    }
    let chin = rig.placements.iter().find(|p| p.point == FeaturePointId { group: 2, index: 1 }).unwrap();
    assert!(chin.how.contains("jawOpen"));
}

/// The demo on the ARKit rig against the FAP rig: the mean vertex error and, with `with_best`,
/// the best any weights of the 52 shapes reach (a heavy fit to every vertex, the same whichever
/// points the rig has), both as a fraction of the FAP rig's mean vertex motion.
fn drive_error(use_map: bool, with_best: bool) -> (f64, Option<f64>) {
    let tmp = tempfile::tempdir().unwrap();
    let scene = read_gltf_scene(&arkit_glb(tmp.path())).unwrap();
    let (mesh, map) = builtin();
    let blend = BlendRig::new(&scene.mesh, scene.targets.clone(), use_map.then_some(&map)).unwrap();
    assert!(blend.watched.1 && blend.watched.0 > 500, "{:?}", blend.watched);
    let rig = FaceRig::from_blendshapes(&scene.mesh, blend);
    let fap_rig = FaceRig::new(&mesh, &map).unwrap();
    let frames = demo_frames();
    let fapu = map.measure_fapu(&mesh).unwrap();
    let (mut sum_err, mut sum_motion, mut worst) = (0.0f64, 0.0f64, 0.0f32);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    // The head's turn is the same rotation in both: compare the faces without it.
    for f in frames.iter().step_by(5) {
        let mut still = *f;
        for i in 47..50 {
            still.values[i] = 0.0;
        }
        fap_rig.deform(&still, &mut a);
        rig.deform(&still, &mut b);
        for ((p, q), r) in a.iter().zip(&b).zip(&mesh.positions) {
            let e = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            let m = ((p[0] - r[0]).powi(2) + (p[1] - r[1]).powi(2) + (p[2] - r[2]).powi(2)).sqrt();
            sum_err += f64::from(e);
            sum_motion += f64::from(m);
            worst = worst.max(e / fapu.mw0);
        }
    }
    let ratio = sum_err / sum_motion.max(1e-12);
    eprintln!("worst vertex {worst:.3} MW0");
    if !with_best {
        return (ratio, None);
    }
    // The best the 52 shapes can do: weights fitted to every vertex of the FAP rig's frame.
    let n = mesh.positions.len();
    let columns: Vec<Vec<f32>> = scene
        .targets
        .iter()
        .map(|t| {
            let mut c = vec![0.0f32; 3 * n];
            for (v, d) in &t.deltas {
                c[3 * *v as usize..3 * *v as usize + 3].copy_from_slice(d);
            }
            c
        })
        .collect();
    let mut best = dynafex::blendshape::BoundedSolver::new(&columns, &vec![1.0; 3 * n], 1e-6);
    let (mut best_err, mut w) = (0.0f64, Vec::new());
    for f in frames.iter().step_by(5) {
        let mut still = *f;
        for i in 47..50 {
            still.values[i] = 0.0;
        }
        fap_rig.deform(&still, &mut a);
        let target: Vec<f32> =
            a.iter().zip(&mesh.positions).flat_map(|(p, r)| [p[0] - r[0], p[1] - r[1], p[2] - r[2]]).collect();
        best.reset();
        best.solve(&target, &mut w);
        rig.deform_with_weights(&still, &w, &mut b);
        for (p, q) in a.iter().zip(&b) {
            best_err += f64::from(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt());
        }
    }
    (ratio, Some(best_err / sum_motion.max(1e-12)))
}

#[test]
fn the_arkit_rig_driven_by_the_demo_follows_the_fap_rig() {
    let (found, best) = drive_error(false, true);
    let best = best.unwrap_or(f64::INFINITY);
    let (mapped, _) = drive_error(true, false);
    eprintln!(
        "mean vertex error, as a share of the FAP rig's motion: {:.1}% with the points found, {:.1}% with the hand-made map; the best the 52 shapes allow {:.1}%",
        100.0 * found,
        100.0 * mapped,
        100.0 * best
    );
    // The demo's strong faces part the lips (FACS AU25: joy at 1.2, fear), which no ARKit
    // shape does alone (mouthUpperUp and mouthLowerDown come closest): the bounds allow it.
    assert!(best < 0.1, "the baked shapes span the demo's frames ({:.1}%)", 100.0 * best);
    assert!(mapped < 0.14, "with the map: {:.1}%", 100.0 * mapped);
    assert!(found < 0.25, "with the points found: {:.1}%", 100.0 * found);
}

fn dynafex(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_dynafex")).args(args).output().unwrap()
}

#[test]
fn a_rig_with_no_map_renders_and_exports_its_own_shapes_and_curves() {
    let tmp = tempfile::tempdir().unwrap();
    let rig = arkit_glb(tmp.path());
    let rig_s = rig.to_str().unwrap();
    let demo = root().join("assets/demo/demo.toml");
    let demo_s = demo.to_str().unwrap();
    let png = tmp.path().join("joy.png");
    let o = dynafex(&["face-render", rig_s, "--emotion", "joy", "--size", "128x128", "-o", png.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("a blendshape rig: 52 shapes"));
    let o = dynafex(&["face-info", rig_s]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let info = String::from_utf8_lossy(&o.stdout);
    assert!(info.contains("morph targets: 52 (52 ARKit-named)"), "{info}");
    assert!(info.contains("moved most by mouthSmileLeft") && info.contains("FAPU measured on them"), "{info}");
    let glb = tmp.path().join("on_rig.glb");
    let o = dynafex(&["export", demo_s, "--face", rig_s, "-o", glb.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    validator::validate(&[&glb, &rig]);
    let scene = read_gltf_scene(&glb).unwrap();
    assert_eq!(scene.targets.len(), 52, "the rig's own shapes");
    assert_eq!(scene.targets[17].name, "jawOpen");
    let csv = tmp.path().join("on_rig.csv");
    let o = dynafex(&["export", demo_s, "--face", rig_s, "-o", csv.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("solved on the rig"));
    let text = std::fs::read_to_string(&csv).unwrap();
    let jaw: f32 =
        text.lines().skip(1).map(|l| l.split(',').nth(2 + 17).unwrap().parse::<f32>().unwrap()).fold(0.0, f32::max);
    assert!(jaw > 0.2, "the jaw opens on the rig ({jaw})");
}

#[test]
fn a_glb_with_neither_map_nor_shapes_is_refused_clearly() {
    let tmp = tempfile::tempdir().unwrap();
    let (mesh, map) = builtin();
    let view = FaceView::new(&mesh, &map).unwrap();
    // A still GLB of the built-in head: no morph targets.
    let bare = tmp.path().join("bare.glb");
    std::fs::write(&bare, dynafex::export::gltf::glb_of_frames(&view, 25.0, "bare", &[FapFrame::NEUTRAL])).unwrap();
    let o = dynafex(&["face-render", bare.to_str().unwrap(), "-o", tmp.path().join("x.png").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bare.glb") && err.contains("no feature-point map"), "{err}");
}

#[test]
fn a_rig_without_eye_look_shapes_turns_its_eyeballs_as_rigid_parts() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = read_gltf_scene(&arkit_glb(tmp.path())).unwrap();
    let targets: Vec<_> = scene.targets.iter().filter(|t| !t.name.starts_with("eyeLook")).cloned().collect();
    let blend = BlendRig::new(&scene.mesh, targets, None).unwrap();
    assert!(!blend.eye_shapes);
    assert_eq!(blend.missing.iter().filter(|n| n.starts_with("eyeLook")).count(), 8);
    let view = FaceView::of_blendshapes(&scene.mesh, blend, None).unwrap();
    assert_eq!(view.rig.eyeballs().count(), 2, "the eye_l and eye_r groups turn");
    let mut look = FapFrame::NEUTRAL;
    look.values[22] = 40_000.0; // yaw_l_eyeball
    look.values[23] = 40_000.0;
    let (mut moved, mut rest) = (Vec::new(), Vec::new());
    view.rig.deform(&look, &mut moved);
    view.rig.deform(&FapFrame::NEUTRAL, &mut rest);
    let eye = view.rig.eyeballs().next().unwrap();
    let v = eye.vertices[0] as usize;
    assert!((moved[v][0] - rest[v][0]).abs() + (moved[v][2] - rest[v][2]).abs() > 1e-3, "the eyeball turned");
    // Exported, the eyeballs are nodes with rotation channels; the file validates.
    let frames: Vec<FapFrame> = (0..10).map(|k| if k % 2 == 0 { look } else { FapFrame::NEUTRAL }).collect();
    let glb = tmp.path().join("eyes.glb");
    std::fs::write(&glb, dynafex::export::gltf::glb_of_frames(&view, 25.0, "eyes", &frames)).unwrap();
    validator::validate(&[&glb]);
    let gltf = gltf::Gltf::from_slice(&std::fs::read(&glb).unwrap()).unwrap();
    let turned: Vec<String> = gltf
        .animations()
        .flat_map(|a| a.channels().collect::<Vec<_>>())
        .filter(|c| c.target().property() == gltf::animation::Property::Rotation)
        .filter_map(|c| c.target().node().name().map(str::to_string))
        .collect();
    assert!(turned.contains(&"eye_left".to_string()) && turned.contains(&"eye_right".to_string()), "{turned:?}");
}

#[test]
fn a_rig_with_shapes_of_its_own_is_placed_by_a_map_and_driven_through_its_shapes() {
    let tmp = tempfile::tempdir().unwrap();
    let rig = rigs::own_names_glb(tmp.path());
    let rig_s = rig.to_str().unwrap();
    let png = tmp.path().join("x.png");
    let png_s = png.to_str().unwrap();
    // With no map its shapes say nothing of where the face is: refused, saying what to give.
    let o = dynafex(&["face-render", rig_s, "--size", "64x64", "-o", png_s]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("own_names.glb") && err.contains("--map"), "{err}");
    // With the map, a blendshape rig of its 52 shapes.
    let map = rigs::builtin_map_path();
    let map_s = map.to_str().unwrap();
    let o = dynafex(&["face-render", rig_s, "--map", map_s, "--emotion", "joy", "--size", "64x64", "-o", png_s]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("a blendshape rig: 52 shapes, its feature points from"), "{said}");
    let glb = tmp.path().join("driven.glb");
    let demo = root().join("assets/demo/demo.toml");
    let o = dynafex(&["export", demo.to_str().unwrap(), "--face", rig_s, "--map", map_s, "-o", glb.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    validator::validate(&[&glb]);
    let scene = read_gltf_scene(&glb).unwrap();
    assert_eq!(scene.targets.len(), 52);
    assert_eq!(scene.targets[17].name, "shape_17", "the rig's own shapes, by their own names");
    // Its jaw shape (ARKit's jawOpen, index 17) opens with the demo's speech.
    let (_, map) = builtin();
    let own = read_gltf_scene(&rig).unwrap();
    let blend = BlendRig::new(&own.mesh, own.targets, Some(&map)).unwrap();
    let jaw = blend.weights_of_frames(&demo_frames()).iter().map(|w| w[17]).fold(0.0f32, f32::max);
    assert!(jaw > 0.2, "the jaw shape opens ({jaw})");
}

#[test]
fn the_makehuman_head_baked_to_arkit_is_found_again_with_no_map() {
    // Its jawOpen bake moves the lower lip three times as far as the chin: the chin is found
    // from the jaw's own motion below the lips, not the lips'.
    let tmp = tempfile::tempdir().unwrap();
    let glb = tmp.path().join("mh.glb");
    let head = rigs::root().join("assets/faces/makehuman/makehuman_head.obj");
    let bin = env!("CARGO_BIN_EXE_dynafex");
    let o = std::process::Command::new(bin)
        .arg("export-head")
        .arg(&head)
        .args(["--arkit", "-o"])
        .arg(&glb)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = std::process::Command::new(bin).arg("face-info").arg(&glb).output().unwrap();
    let info = String::from_utf8_lossy(&o.stdout);
    assert!(info.contains("as a blendshape rig: 27 feature points found"), "{info}");
    assert!(info.contains("2.1   vertex") && info.contains("the bottom of what jawOpen moves"), "{info}");
}

#[test]
fn keys_on_channels_a_rig_does_not_move_are_kept_and_named_in_a_warning() {
    let tmp = tempfile::tempdir().unwrap();
    let rig = arkit_glb(tmp.path());
    for f in ["demo.toml", "demo.wav", "demo.phonemes.tsv"] {
        std::fs::copy(root().join("assets/demo").join(f), tmp.path().join(f)).unwrap();
    }
    let clip = tmp.path().join("demo.toml");
    let clip_s = clip.to_str().unwrap();
    for channel in ["raise_l_ear", "raise_l_i_eyebrow"] {
        let o = dynafex(&["key", clip_s, "--layer", "hand", "--channel", channel, "--at", "1.0", "--value", "200"]);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // ARKit has no ear shapes: the ear's key is named, the brow's is not.
    let csv = tmp.path().join("on_rig.csv");
    let o = dynafex(&["export", clip_s, "--face", rig.to_str().unwrap(), "-o", csv.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("warning: layer 'hand': raise_l_ear: this face does not move it"), "{stderr}");
    assert!(!stderr.contains("raise_l_i_eyebrow"), "{stderr}");
    let text = std::fs::read_to_string(&clip).unwrap();
    assert!(text.contains("raise_l_ear"), "the key is kept in the clip");
    // The FAP rig of the built-in head moves its brows, jaw, eyeballs and head.
    let (mesh, map) = builtin();
    let moved = FaceRig::new(&mesh, &map).unwrap().moved_faps();
    for name in ["raise_l_i_eyebrow", "open_jaw", "yaw_l_eyeball", "head_pitch"] {
        assert!(moved[dynafex::mpeg4::FapId::from_name(name).unwrap().index()], "{name}");
    }
}
