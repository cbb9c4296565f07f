//! `face-check` and `check_face`: the bundled heads pass; heads with the defects users meet
//! (no eyeballs, teeth a hand-tuned influence bends, a rig whose blink stops halfway) are told
//! what is wrong, with a non-zero exit.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

use std::path::{Path, PathBuf};
use std::process::Command;

use dynafex::face::check::check_face;
use dynafex::face::{BlendRig, FaceRig, FeaturePointMap, read_gltf_scene, read_mesh};

fn faces() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/faces")
}

fn face_check(head: &Path, map: Option<&Path>) -> (Option<i32>, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_dynafex"));
    cmd.arg("face-check").arg(head);
    if let Some(m) = map {
        cmd.arg("--map").arg(m);
    }
    let o = cmd.output().unwrap();
    (o.status.code(), format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr)))
}

fn closed_lips() -> dynafex::mpeg4::FapFrame {
    dynafex::synth::viseme_profiles::viseme_frame(dynafex::mpeg4::Viseme::PP)
}

#[test]
fn the_bundled_heads_pass_the_check() {
    for head in ["makehuman/makehuman_head.obj", "dynafex/dynafex_head.obj"] {
        let (code, out) = face_check(&faces().join(head), None);
        assert_eq!(code, Some(0), "{out}");
        assert!(
            out.contains("no defects found") && out.contains("left lids: close") && out.contains("lips: close"),
            "{out}"
        );
    }
}

#[test]
fn a_head_without_eyeballs_is_told_its_eyes_do_not_turn() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = faces().join("makehuman");
    // The eyes' triangles left out (their vertices stay, in no triangle).
    let obj = std::fs::read_to_string(dir.join("makehuman_head.obj")).unwrap();
    let mut out = String::new();
    let mut in_eye = false;
    for line in obj.lines() {
        if let Some(name) = line.strip_prefix("g ") {
            in_eye = name.starts_with("eye");
        }
        if !(in_eye && line.starts_with("f ")) {
            out.push_str(line);
            out.push('\n');
        }
    }
    let head = tmp.path().join("eyeless.obj");
    std::fs::write(&head, out).unwrap();
    let (code, out) = face_check(&head, Some(&dir.join("makehuman_head.fp.json")));
    assert_eq!(code, Some(1), "{out}");
    assert!(
        out.contains("FAP 23 yaw_l_eyeball at") && out.contains("moves nothing: this head does not animate it"),
        "{out}"
    );
}

#[test]
fn teeth_a_hand_tuned_influence_bends_are_a_defect() {
    let dir = faces().join("makehuman");
    let mesh = read_mesh(&dir.join("makehuman_head.obj")).unwrap();
    let mut map =
        FeaturePointMap::parse(&std::fs::read_to_string(dir.join("makehuman_head.fp.json")).unwrap()).unwrap();
    // Opening the jaw hand-tuned to move half the lower teeth, and the other half not at all.
    let teeth = mesh.group_vertices("teeth_lower");
    let rig = FaceRig::new(&mesh, &map).unwrap();
    let mut column: Vec<(u32, f32)> =
        rig.to_map(&map).influences[&3].iter().copied().filter(|(v, _)| !teeth.contains(v)).collect();
    column.extend(teeth.iter().filter(|v| mesh.positions[**v as usize][0] > 0.0).map(|v| (*v, 1.0)));
    map.influences.insert(3, column);
    let rig = FaceRig::new(&mesh, &map).unwrap();
    let report = check_face(&mesh, &map, &rig, &dynafex::synth::profiles::working_ranges(), &closed_lips()).unwrap();
    let defects = report.defects();
    assert!(defects.iter().any(|d| d.starts_with("FAP 3 open_jaw") && d.contains("bends a rigid part")), "{defects:?}");
}

#[test]
fn a_blendshape_rig_whose_blink_stops_halfway_or_whose_shape_is_misnamed_is_told_so() {
    let tmp = tempfile::tempdir().unwrap();
    let glb = tmp.path().join("arkit.glb");
    let o = Command::new(env!("CARGO_BIN_EXE_dynafex"))
        .args(["export-head", faces().join("dynafex/dynafex_head.obj").to_str().unwrap(), "--arkit", "-o"])
        .arg(&glb)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut scene = read_gltf_scene(&glb).unwrap();
    // As its own baked shapes it passes.
    let blend = BlendRig::new(&scene.mesh, scene.targets.clone(), None).unwrap();
    let map = blend.map();
    let rig = FaceRig::from_blendshapes(&scene.mesh, blend);
    let ranges = dynafex::synth::profiles::working_ranges();
    let report = check_face(&scene.mesh, &map, &rig, &ranges, &closed_lips()).unwrap();
    assert!(report.defects().is_empty(), "{:?}", report.defects());
    // A rig whose left blink shape stops halfway (a common fault of hand-made rigs).
    for t in &mut scene.targets {
        if t.name == "eyeBlinkLeft" {
            for (_, d) in &mut t.deltas {
                *d = d.map(|c| 0.5 * c);
            }
        }
    }
    let blend = BlendRig::new(&scene.mesh, scene.targets.clone(), None).unwrap();
    let map = blend.map();
    let rig = FaceRig::from_blendshapes(&scene.mesh, blend);
    let defects = check_face(&scene.mesh, &map, &rig, &ranges, &closed_lips()).unwrap().defects();
    assert!(defects.iter().any(|d| d.starts_with("the left lids do not close")), "{defects:?}");
    assert!(!defects.iter().any(|d| d.starts_with("the right lids")), "{defects:?}");
    // A misnamed shape: the left nose sneer that opens the jaw instead moves the chin far more
    // than the nose.
    let jaw = scene.targets.iter().find(|t| t.name == "jawOpen").map(|t| t.deltas.clone()).unwrap();
    for t in &mut scene.targets {
        if t.name == "noseSneerLeft" {
            t.deltas = jaw.clone();
        }
    }
    let blend = BlendRig::new(&scene.mesh, scene.targets.clone(), None).unwrap();
    let map = blend.map();
    let rig = FaceRig::from_blendshapes(&scene.mesh, blend);
    let defects = check_face(&scene.mesh, &map, &rig, &ranges, &closed_lips()).unwrap().defects();
    assert!(defects.iter().any(|d| d.contains("far from its point")), "{defects:?}");
}

#[test]
fn a_feature_point_off_its_part_is_a_defect_that_says_where_to_place_it() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = faces().join("makehuman");
    let mesh = read_mesh(&dir.join("makehuman_head.obj")).unwrap();
    let mut map =
        FeaturePointMap::parse(&std::fs::read_to_string(dir.join("makehuman_head.fp.json")).unwrap()).unwrap();
    // The tongue's centre (6.2) on the nose tip's vertex: skin, not tongue.
    let id = |s: &str| s.parse::<dynafex::mpeg4::FeaturePointId>().unwrap();
    let nose = map.points[&id("9.3")];
    map.points.insert(id("6.2"), nose);
    let map = map.with_positions(&mesh);
    let rig = FaceRig::new(&mesh, &map).unwrap();
    let report = check_face(&mesh, &map, &rig, &dynafex::synth::profiles::working_ranges(), &closed_lips()).unwrap();
    let defects = report.defects();
    let said =
        "feature point 6.2 (centre of the tongue body) lies on the skin, not on the tongue: place it on the tongue";
    assert!(defects.iter().any(|d| d == said), "{defects:?}");
    assert_eq!(report.off_their_parts.len(), 1, "{:?}", report.off_their_parts);
    // face-check prints it and exits 1.
    let moved = tmp.path().join("moved.fp.json");
    std::fs::write(&moved, map.to_json()).unwrap();
    let (code, out) = face_check(&dir.join("makehuman_head.obj"), Some(&moved));
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains(said), "{out}");
}
