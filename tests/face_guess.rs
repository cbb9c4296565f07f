//! `face-guess`: feature points placed from a head's geometry land near the hand-placed ones on
//! every bundled head (the goal's figures are in BENCHMARKS.md; these bounds guard them), the
//! guess rigs the head, names in the file are not needed, and a head it cannot read is told why.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

use std::path::PathBuf;
use std::process::Command;

use dynafex::face::guess::{compare, guess_feature_points};
use dynafex::face::obj::ObjGroup;
use dynafex::face::{FaceRig, FeaturePointMap, Part, Side, read_mesh};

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
    assert!(
        stdout.contains(" of 84 placed; still unassigned: ")
            && stdout.contains("7.1 (top of spine, centre of head rotation)"),
        "{stdout}"
    );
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

/// The part each point of a part must lie on: the pupils on their eyeballs, the tongue's on
/// the tongue, the teeth's on their row.
fn part_of(id: dynafex::mpeg4::FeaturePointId) -> Option<Part> {
    Some(match (id.group, id.index) {
        (3, 5) => Part::Eye(Side::Left),
        (3, 6) => Part::Eye(Side::Right),
        (6, _) => Part::Tongue,
        (9, 8 | 10) => Part::UpperTeeth,
        (9, 9 | 11) => Part::LowerTeeth,
        _ => return None,
    })
}

/// The points of `map` off their parts, as the rig finds the parts.
fn off_their_parts(mesh: &dynafex::face::ObjMesh, map: &FeaturePointMap) -> Vec<String> {
    let rig = FaceRig::new(mesh, map).unwrap();
    map.points
        .iter()
        .filter_map(|(id, v)| {
            let on = rig.parts[*v as usize];
            match part_of(*id) {
                Some(part) if on != part => Some(format!("{id} on {} (not {})", on.name(), part.name())),
                // A skin point on an eyeball, a tooth or the tongue is off the skin.
                None if matches!(on, Part::Eye(_) | Part::UpperTeeth | Part::LowerTeeth | Part::Tongue)
                    && !matches!((id.group, id.index), (7, 1) | (11, 5)) =>
                {
                    Some(format!("{id} on {} (not the skin)", on.name()))
                }
                _ => None,
            }
        })
        .collect()
}

#[test]
fn every_guessed_point_of_a_part_lies_on_that_part() {
    for (folder, stem) in
        [("makehuman", "makehuman_head"), ("dynafex", "dynafex_head"), ("dynafex", "dynafex_head_100k")]
    {
        let (mesh, hand, _) = head(folder, stem);
        assert_eq!(off_their_parts(&mesh, &hand), Vec::<String>::new(), "{stem}: the hand-placed map");
        // As the file names its parts, and with no names (the parts found from the pieces).
        let nameless = dynafex::face::ObjMesh {
            groups: vec![ObjGroup { name: "default".into(), material: None, triangles: 0..mesh.triangles.len() }],
            ..mesh.clone()
        };
        for (how, mesh) in [("named", &mesh), ("nameless", &nameless)] {
            let guess = guess_feature_points(mesh).unwrap();
            assert_eq!(off_their_parts(mesh, &guess.map), Vec::<String>::new(), "{stem} ({how}): the guess");
            for id in [(6, 1), (6, 2), (6, 3), (6, 4), (9, 8), (9, 9), (9, 10), (9, 11)] {
                let id = dynafex::mpeg4::FeaturePointId { group: id.0, index: id.1 };
                assert!(guess.map.points.contains_key(&id), "{stem} ({how}): {id} guessed");
            }
        }
    }
}

#[test]
fn the_guess_says_how_many_of_the_84_are_placed_and_names_the_rest() {
    for (folder, stem) in [("makehuman", "makehuman_head"), ("dynafex", "dynafex_head")] {
        let (mesh, _, _) = head(folder, stem);
        let guess = guess_feature_points(&mesh).unwrap();
        // Said as the editor and face-guess say it: how many of the 84 are placed, and which not.
        let said = dynafex::face::guess::placement_summary(&guess.map);
        assert!(said.starts_with(&format!("{} of 84 placed; still unassigned: ", guess.map.points.len())), "{said}");
        assert!(said.contains("7.1 (top of spine, centre of head rotation)"), "{said}");
        assert!(said.contains("11.5 (hair thickness over 11.4)"), "{said}");
        let all = FeaturePointMap {
            points: dynafex::mpeg4::FEATURE_POINTS.iter().map(|f| (f.id, 0)).collect(),
            ..FeaturePointMap::default()
        };
        assert_eq!(dynafex::face::guess::placement_summary(&all), "all 84 placed");
    }
}
