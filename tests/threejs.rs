//! three.js (npm `three`: GLTFLoader and AnimationMixer, run headless in Node by
//! tools/threejs-check/check.mjs) plays an exported GLB with the animator's hand as DynaFeX
//! means it: the clip of scripts/check-blender's "animator's hand" (a brow raised on one word,
//! a nod, a softer jaw on the last line), made with `dynafex key` and exported with
//! `dynafex export`. At keyframes and between them, every morph weight and node rotation
//! three.js poses equals our own reading of the GLB, interpolated as glTF says; and what it shows
//! against `--layers none` and the plain demo is the brow, the nod and the softer jaw.
//! scripts/test installs three under tools/threejs-check.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

mod glb;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

use dynafex::export::gltf::head_rotation;
use dynafex::mpeg4::{FapFrame, FapId};
use glam::{DQuat, EulerRot};
use serde_json::Value;

/// Three.js and our reading may differ by rounding only (both interpolate f32 samples in f64).
const TOLERANCE: f64 = 1e-5;
const FPS: f64 = 25.0;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the dynafex CLI, failing the test with its output when it fails.
fn dynafex(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_dynafex")).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "dynafex {}:\n{}{}",
        args.join(" "),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// What three.js poses at `times` (check.mjs's JSON), failing the test when three or Node is
/// missing, as the glTF-Validator's tests do: a check that passed by skipping would check nothing.
fn three(glb: &Path, times: &[f64]) -> Value {
    let dir = root().join("tools/threejs-check");
    assert!(
        dir.join("node_modules/three").exists(),
        "three.js is not installed: run scripts/test, or `npm ci` in {}",
        dir.display()
    );
    let out = Command::new("node")
        .arg(dir.join("check.mjs"))
        .arg(glb)
        .args(times.iter().map(|t| t.to_string()))
        .output()
        .unwrap_or_else(|e| panic!("cannot run node ({e}): run scripts/test, which installs Node.js"));
    assert!(out.status.success(), "three.js:\n{}", String::from_utf8_lossy(&out.stderr));
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["warnings"], serde_json::json!([]), "three.js warned on {}", glb.display());
    assert_eq!(json["frames"].as_array().unwrap().len(), times.len());
    json
}

/// Our own reading of an exported GLB (the `gltf` crate): the sample times, the face's target
/// names and weights per sample, and each turning node's rotation per sample, by node name.
struct Reading {
    times: Vec<f32>,
    names: Vec<String>,
    weights: Vec<Vec<f32>>,
    rotations: BTreeMap<String, Vec<DQuat>>,
}

fn read(bytes: &[u8]) -> Reading {
    let gltf = gltf::Gltf::from_slice(bytes).unwrap();
    let blob = gltf.blob.clone().unwrap();
    let names = glb::target_names(bytes);
    let mut reading = Reading { times: Vec::new(), names, weights: Vec::new(), rotations: BTreeMap::new() };
    let anim = gltf.animations().next().unwrap();
    for ch in anim.channels() {
        assert_eq!(ch.sampler().interpolation(), gltf::animation::Interpolation::Linear);
        let reader = ch.reader(|_| Some(blob.as_slice()));
        let times: Vec<f32> = reader.read_inputs().unwrap().collect();
        if reading.times.is_empty() {
            reading.times = times.clone();
        }
        assert_eq!(times, reading.times, "one sample a frame on every channel");
        let node = ch.target().node();
        match reader.read_outputs().unwrap() {
            gltf::animation::util::ReadOutputs::Rotations(r) => {
                let qs = r.into_f32().map(|q| DQuat::from_array(q.map(f64::from))).collect();
                reading.rotations.insert(node.name().unwrap().to_string(), qs);
            }
            gltf::animation::util::ReadOutputs::MorphTargetWeights(w) => {
                assert_eq!(node.mesh().unwrap().index(), 0, "the face's mesh carries the targets");
                let w: Vec<f32> = w.into_f32().collect();
                reading.weights = w.chunks(reading.names.len()).map(|c| c.to_vec()).collect();
            }
            _ => panic!("unexpected channel"),
        }
    }
    assert_eq!(reading.weights.len(), reading.times.len());
    reading
}

impl Reading {
    /// The samples either side of `t` and how far between them, as three.js's interpolants find
    /// them (t0 <= t < t1; held before the first sample and after the last).
    fn between(&self, t: f64) -> (usize, usize, f64) {
        let ts = &self.times;
        let i1 = ts.partition_point(|&s| f64::from(s) <= t);
        if i1 == 0 {
            return (0, 0, 0.0);
        }
        if i1 == ts.len() {
            return (i1 - 1, i1 - 1, 0.0);
        }
        let (t0, t1) = (f64::from(ts[i1 - 1]), f64::from(ts[i1]));
        (i1 - 1, i1, (t - t0) / (t1 - t0))
    }

    /// The target weights at `t`: linear between samples (glTF's LINEAR).
    fn weights_at(&self, t: f64) -> Vec<f64> {
        let (a, b, s) = self.between(t);
        self.weights[a]
            .iter()
            .zip(&self.weights[b])
            .map(|(x, y)| f64::from(*x) * (1.0 - s) + f64::from(*y) * s)
            .collect()
    }

    /// A node's rotation at `t`: spherical linear between samples (glTF's LINEAR on rotations).
    fn rotation_at(&self, node: &str, t: f64) -> DQuat {
        let (a, b, s) = self.between(t);
        let qs = &self.rotations[node];
        qs[a].slerp(qs[b], s)
    }
}

/// The same rotation whatever its sign: the distance of two unit quaternions as rotations.
fn quat_distance(a: DQuat, b: DQuat) -> f64 {
    (a - b).length().min((a + b).length())
}

/// Every morph mesh's weights in a frame of three.js's JSON, by target name (the face's
/// primitives, each a three.js mesh, must agree).
fn three_weights(frame: &Value) -> BTreeMap<String, f64> {
    let meshes = frame["meshes"].as_array().unwrap();
    assert!(!meshes.is_empty(), "three.js found no morph targets");
    let by_mesh: Vec<BTreeMap<String, f64>> = meshes
        .iter()
        .map(|m| m["influences"].as_object().unwrap().iter().map(|(k, v)| (k.clone(), v.as_f64().unwrap())).collect())
        .collect();
    for m in &by_mesh[1..] {
        assert_eq!(m, &by_mesh[0], "the face's primitives pose alike");
    }
    by_mesh[0].clone()
}

fn three_rotation(frame: &Value, node: &str) -> DQuat {
    let q: Vec<f64> =
        frame["nodes"][node]["quaternion"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    DQuat::from_slice(&q)
}

/// Compares three.js's pose at every time with our reading; returns the largest differences
/// (weights, rotations).
fn compare(glb: &Path, three: &Value, times: &[f64]) -> (f64, f64) {
    let ours = read(&std::fs::read(glb).unwrap());
    assert_eq!(three["three"], "188", "the three.js of tools/threejs-check's lock file");
    let clips = three["clips"].as_array().unwrap();
    assert_eq!(clips.len(), 1, "one animation");
    let last = f64::from(*ours.times.last().unwrap());
    assert!((clips[0]["duration"].as_f64().unwrap() - last).abs() < 1e-9, "the clip lasts to its last sample");
    let (mut worst_w, mut worst_q) = (0.0f64, 0.0f64);
    for (frame, &t) in three["frames"].as_array().unwrap().iter().zip(times) {
        let got = three_weights(frame);
        assert_eq!(
            got.keys().cloned().collect::<BTreeSet<_>>(),
            ours.names.iter().cloned().collect::<BTreeSet<_>>(),
            "three.js names the targets as the GLB does"
        );
        for (name, want) in ours.names.iter().zip(ours.weights_at(t)) {
            let d = (got[name] - want).abs();
            assert!(d <= TOLERANCE, "{}: {name} at {t} s: three.js {} against ours {want}", glb.display(), got[name]);
            worst_w = worst_w.max(d);
        }
        let animated: BTreeSet<String> = frame["nodes"].as_object().unwrap().keys().cloned().collect();
        assert_eq!(animated, ours.rotations.keys().cloned().collect(), "three.js turns the nodes the GLB turns");
        for node in ours.rotations.keys() {
            let (got, want) = (three_rotation(frame, node), ours.rotation_at(node, t));
            let d = quat_distance(got, want);
            assert!(d <= TOLERANCE, "{}: {node} at {t} s: three.js {got} against ours {want}", glb.display());
            worst_q = worst_q.max(d);
        }
    }
    (worst_w, worst_q)
}

/// A FAP's value as the weights of its targets say (`name` and `name_neg`), in FAPU.
fn fap_value(weights: &BTreeMap<String, f64>, fap: &str) -> f64 {
    let max = f64::from(FapId::from_name(fap).unwrap().info().max_magnitude);
    let w = |n: &str| weights.get(n).copied().unwrap_or(0.0);
    (w(fap) - w(&format!("{fap}_neg"))) * max
}

/// The head's (yaw about y, pitch about x, roll about z) in radians, as the exporter turns it.
fn head_angles(q: DQuat) -> (f64, f64, f64) {
    let (roll, yaw, pitch) = q.to_euler(EulerRot::ZYX);
    (yaw, pitch, roll)
}

#[test]
fn three_js_plays_the_animator_s_hand_a_brow_a_nod_and_a_softer_jaw() {
    // The clip as scripts/check-blender makes it: `dynafex key` for the brow and the nod, the
    // articulation's jaw keyed in the script.
    let work = Path::new(env!("CARGO_TARGET_TMPDIR")).join("threejs-hand");
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).unwrap();
    for f in ["demo.toml", "demo.wav", "demo.phonemes.tsv"] {
        std::fs::copy(root().join("assets/demo").join(f), work.join(f)).unwrap();
    }
    let clip = work.join("demo.toml");
    let c = clip.to_str().unwrap();
    for (t, v) in [("1.0", "0"), ("1.2", "250"), ("1.6", "0")] {
        dynafex(&["key", c, "--layer", "brow", "--channel", "raise_l_i_eyebrow", "--at", t, "--value", v]);
    }
    for (t, v) in [("2.0", "0"), ("2.25", "14000"), ("2.5", "-4000"), ("2.75", "0")] {
        let value = format!("--value={v}");
        dynafex(&["key", c, "--layer", "nod", "--mode", "override", "--channel", "head_pitch", "--at", t, &value]);
    }
    let mut text = std::fs::read_to_string(&clip).unwrap();
    text.push_str(
        "\n[articulation]\njaw_keys = [{ time_secs = 6.4, value = 1.0 }, { time_secs = 6.8, value = 0.3 }]\n",
    );
    std::fs::write(&clip, text).unwrap();
    let head = root().join("assets/faces/makehuman/makehuman_head");
    let (obj, map) = (head.with_extension("obj"), head.with_extension("fp.json"));
    let export = |from: &Path, name: &str, extra: &[&str]| {
        let out = work.join(name);
        let mut args = vec!["export", from.to_str().unwrap(), "-o", out.to_str().unwrap()];
        args.extend(["--face", obj.to_str().unwrap(), "--map", map.to_str().unwrap()]);
        args.extend(extra);
        dynafex(&args);
        out
    };
    let hand = export(&clip, "hand.glb", &[]);
    let none = export(&clip, "none.glb", &["--layers", "none"]);
    let plain = export(&root().join("assets/demo/demo.toml"), "plain.glb", &[]);

    // The Blender check's frames (30 56 62 175 200), times between samples (the nod's keys at
    // 2.25 and 2.5 s fall between frames), the clip's ends and past it, and every frame of the
    // last line.
    let mut times = vec![0.0, 0.5, 1.2, 1.21, 2.24, 2.25, 2.48, 2.5, 2.6, 6.0, 6.43, 7.0, 8.0, 9.12, 9.5];
    let line: Vec<f64> = (170..228).map(|k| k as f64 / FPS).collect();
    times.extend(&line);
    let at = |t: f64| times.iter().position(|x| *x == t).unwrap();
    let (h, n, p) = (three(&hand, &times), three(&none, &times), three(&plain, &times));
    for (glb, json) in [(&hand, &h), (&none, &n), (&plain, &p)] {
        let (w, q) = compare(glb, json, &times);
        eprintln!("{}: three.js against our reading: weights within {w:.1e}, rotations within {q:.1e}", glb.display());
    }
    let weights = |json: &Value, t: f64| three_weights(&json["frames"][at(t)]);
    let head_q = |json: &Value, t: f64| three_rotation(&json["frames"][at(t)], "head");

    // The brow: +250 FAPU on the left inner brow at its key, nothing on the right one, nothing
    // before the layer's first key.
    let brow = |json: &Value, t: f64, fap: &str| fap_value(&weights(json, t), fap);
    let raised = brow(&h, 1.2, "raise_l_i_eyebrow") - brow(&n, 1.2, "raise_l_i_eyebrow");
    eprintln!(
        "brow at 1.2 s: {:.2} FAPU with the layers, {:.2} without",
        brow(&h, 1.2, "raise_l_i_eyebrow"),
        brow(&n, 1.2, "raise_l_i_eyebrow")
    );
    assert!((raised - 250.0).abs() < 0.5, "three.js raises the left brow by {raised} FAPU");
    assert_eq!(brow(&h, 1.2, "raise_r_i_eyebrow"), brow(&n, 1.2, "raise_r_i_eyebrow"), "one brow");
    assert_eq!(brow(&h, 0.5, "raise_l_i_eyebrow"), brow(&n, 0.5, "raise_l_i_eyebrow"), "not before its key");

    // The nod: frame 56 (2.24 s) is a hundredth before the deepest key, 14000 AU (0.14 rad) down;
    // it overrides the pitch only, so yaw and roll stay the synthesis's.
    let (yaw_h, pitch_h, roll_h) = head_angles(head_q(&h, 2.24));
    let (yaw_n, pitch_n, roll_n) = head_angles(head_q(&n, 2.24));
    eprintln!("head pitch at 2.24 s: {pitch_h:.5} rad with the layers, {pitch_n:.5} without");
    assert!((pitch_h - 0.14).abs() < 1e-3, "three.js nods the head to {pitch_h} rad");
    assert!((pitch_h - pitch_n).abs() > 0.1, "the nod is the layer's, not the sway's");
    assert!((yaw_h - yaw_n).abs() < 1e-6 && (roll_h - roll_n).abs() < 1e-6, "the nod turns the pitch only");
    let (_, pitch_up, _) = head_angles(head_q(&h, 2.5));
    assert!((pitch_up + 0.04).abs() < 2e-3, "up at the second key (-4000 AU): {pitch_up} rad");
    // And at every frame checked, the head three.js turns is the one the synthesis makes.
    let loaded = dynafex::clip::io::load_clip(&clip).unwrap();
    let frames: Vec<FapFrame> = dynafex::synth::Synthesizer::new(&loaded.clip, &loaded.phonemes).unwrap().render();
    for &t in &times {
        let k = (t * FPS).round() as usize;
        if (k as f64 / FPS - t).abs() < 1e-9 {
            let want = head_rotation(&frames[k]).normalize().as_dquat();
            let d = quat_distance(head_q(&h, t), want);
            assert!(d < 1e-6, "frame {k}: three.js's head is {d} off the synthesis's");
        }
    }

    // The softer jaw: the articulation keyed down to 0.3 on the last line (also under
    // `--layers none`: the articulation is not a layer), as it was before 6.4 s.
    let jaw = |json: &Value| line.iter().map(|&t| weights(json, t)["open_jaw"]).sum::<f64>();
    let (soft, full, none_jaw) = (jaw(&h), jaw(&p), jaw(&n));
    eprintln!("open_jaw summed over frames 170-227: {soft:.4} with the articulation keyed, {full:.4} at 1");
    assert!(soft < 0.6 * full, "a softer jaw on the last line: {soft} against {full}");
    assert!((none_jaw - soft).abs() < 1e-9, "the articulation under --layers none too");
    assert_eq!(weights(&h, 6.0)["open_jaw"], weights(&p, 6.0)["open_jaw"], "the jaw as it was before its keys");
}
