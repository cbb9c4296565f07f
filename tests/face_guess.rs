//! `face-guess`: feature points placed from a head's geometry land near the hand-placed ones on
//! every bundled head (the goal's figures are in BENCHMARKS.md; these bounds guard them), the
//! guess rigs the head, names in the file are not needed, and a head it cannot read is told why.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

use std::path::PathBuf;
use std::process::Command;

use dynafex::face::guess::{compare, guess_feature_points};
use dynafex::face::obj::ObjGroup;
use dynafex::face::{FaceRig, FeaturePointMap, read_mesh};

fn head(folder: &str, stem: &str) -> (dynafex::face::ObjMesh, FeaturePointMap, PathBuf) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/faces").join(folder);
    let mesh = read_mesh(&dir.join(format!("{stem}.obj"))).unwrap();
    let map = FeaturePointMap::parse(&std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))).unwrap()).unwrap();
    (mesh, map, dir.join(format!("{stem}.obj")))
}

#[test]
fn the_guess_lands_near_the_hand_placed_points_and_rigs_each_bundled_head() {
    for (folder, stem) in [("makehuman", "makehuman_head"), ("dynafex", "dynafex_head")] {
        let (mesh, hand, _) = head(folder, stem);
        let guess = guess_feature_points(&mesh).unwrap();
        assert!(guess.map.points.len() >= 80, "{stem}: {} points", guess.map.points.len());
        let c = compare(&mesh, &guess.map, &hand).unwrap();
        assert!(c.median < 0.13, "{stem}: median {} ENS0", c.median);
        // The pupils and lids exactly; every FAPU within 12% (the goal is 5%: BENCHMARKS.md).
        let (name, error) = c.worst_fapu();
        assert!(error < 0.12, "{stem}: {name} off by {:.1}%", 100.0 * error);
        for (name, g, h) in &c.fapu[..2] {
            assert!((g / h - 1.0).abs() < 0.01, "{stem}: {name} {g} vs {h}");
        }
        FaceRig::new(&mesh, &guess.map).unwrap();
        // Names are not needed: the same head with no groups gets the same guess.
        let nameless = dynafex::face::ObjMesh {
            groups: vec![ObjGroup { name: "default".into(), material: None, triangles: 0..mesh.triangles.len() }],
            ..mesh.clone()
        };
        assert_eq!(guess_feature_points(&nameless).unwrap().map.points, guess.map.points, "{stem}");
    }
}

#[test]
fn a_head_without_eyeballs_is_told_what_the_guess_needs() {
    let (mut mesh, _, _) = head("makehuman", "makehuman_head");
    let eyes: std::collections::HashSet<u32> =
        mesh.group_vertices("eye_l").into_iter().chain(mesh.group_vertices("eye_r")).collect();
    mesh.triangles.retain(|t| !t.iter().any(|v| eyes.contains(v)));
    let e = guess_feature_points(&mesh).err().unwrap().to_string();
    assert!(e.contains("no eyeballs found"), "{e}");
}

#[test]
fn face_guess_writes_a_map_and_measures_it_against_the_hand_placed_one() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, _, obj) = head("makehuman", "makehuman_head");
    let out = tmp.path().join("guess.fp.json");
    let o = Command::new(env!("CARGO_BIN_EXE_dynafex"))
        .arg("face-guess")
        .arg(&obj)
        .arg("-o")
        .arg(&out)
        .arg("--compare")
        .arg(obj.with_extension("fp.json"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("9.3   vertex") && stdout.contains("the front-most point of the midline"), "{stdout}");
    assert!(stdout.contains("7.1   left out: the top of the spine is inside the head"), "{stdout}");
    assert!(stdout.contains("median") && stdout.contains("MW0"), "{stdout}");
    let saved = FeaturePointMap::parse(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(saved.positions.len(), saved.points.len(), "saved with positions");
    assert!(saved.frame.is_some());
    // A head it cannot read exits with an error that says why.
    let bad = tmp.path().join("flat.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let o =
        Command::new(env!("CARGO_BIN_EXE_dynafex")).arg("face-guess").arg(&bad).arg("-o").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot guess the feature points"));
}
