//! A third-party head whose parts are materials (`usemtl`, colours in its `.mtl`), as research
//! heads and exporters write them: its eyes, teeth and tongue are found from the materials, its
//! materials' colours are drawn, and `face-info` says what it found.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

use std::path::{Path, PathBuf};

use dynafex::face::{FeaturePointMap, Part, Side};
use dynafex::render::FaceView;

fn makehuman() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman")
}

/// The MakeHuman head with every `g NAME` line turned into `usemtl Material_NAME` (no groups
/// left), a `.mtl` colouring each material, and its map beside it.
fn materials_only_head(dir: &Path) -> PathBuf {
    let obj = std::fs::read_to_string(makehuman().join("makehuman_head.obj")).unwrap();
    let mut out = String::from("mtllib head.mtl\n");
    for line in obj.lines() {
        match line.strip_prefix("g ") {
            Some(name) => out.push_str(&format!("usemtl Material_{name}\n")),
            None => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    let path = dir.join("head.obj");
    std::fs::write(&path, out).unwrap();
    let mtl = "newmtl Material_head\nKd 0.8 0.6 0.5\n\
               newmtl Material_eye_l\nKd 0.9 0.9 0.9\nnewmtl Material_eye_r\nKd 0.9 0.9 0.9\n\
               newmtl Material_teeth_upper\nKd 1 1 0.9\nnewmtl Material_teeth_lower\nKd 1 1 0.9\n\
               newmtl Material_tongue\nKd 0.7 0.2 0.2\n";
    std::fs::write(dir.join("head.mtl"), mtl).unwrap();
    std::fs::copy(makehuman().join("makehuman_head.fp.json"), dir.join("head.fp.json")).unwrap();
    path
}

#[test]
fn a_head_whose_parts_are_materials_has_its_eyes_and_teeth_as_parts_and_their_colours() {
    let tmp = tempfile::tempdir().unwrap();
    let head = materials_only_head(tmp.path());
    let opened = FaceView::open(&head, None).unwrap();
    let names: Vec<&str> = opened.mesh.groups.iter().map(|g| g.name.as_str()).collect();
    assert!(names.contains(&"Material_eye_l") && names.contains(&"Material_teeth_lower"), "{names:?}");
    let parts = &opened.view.rig.parts;
    let count = |p: Part| parts.iter().filter(|q| **q == p).count();
    assert_eq!(count(Part::Eye(Side::Left)), 532);
    assert_eq!(count(Part::Eye(Side::Right)), 532);
    assert_eq!(count(Part::LowerTeeth), 68);
    assert_eq!(count(Part::Tongue), 226);
    // The same parts as the head with groups.
    let original = dynafex::face::read_mesh(&makehuman().join("makehuman_head.obj")).unwrap();
    let map =
        FeaturePointMap::parse(&std::fs::read_to_string(makehuman().join("makehuman_head.fp.json")).unwrap()).unwrap();
    let grouped = FaceView::new(&original, &map).unwrap();
    assert_eq!(&grouped.rig.parts, parts);
    // Its materials' colours are drawn: the eyes in the .mtl's white, the skin in its own colour.
    let eye = parts.iter().position(|p| *p == Part::Eye(Side::Left)).unwrap();
    let skin = parts.iter().position(|p| *p == Part::Skin).unwrap();
    let colours = opened.view.colours();
    assert!((colours[eye][0] - 0.9).abs() < 1e-6 && (colours[eye][2] - 0.9).abs() < 1e-6, "{:?}", colours[eye]);
    assert!((colours[skin][0] - 0.8).abs() < 1e-6 && (colours[skin][1] - 0.6).abs() < 1e-6, "{:?}", colours[skin]);
    // The eyeballs turn with FAPs 23-26.
    assert_eq!(opened.view.rig.eyeballs().count(), 2);
}

#[test]
fn face_info_lists_the_parts_found_and_how() {
    let tmp = tempfile::tempdir().unwrap();
    let head = materials_only_head(tmp.path());
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_dynafex"))
        .args(["face-info", head.to_str().unwrap(), "--map", tmp.path().join("head.fp.json").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let info = String::from_utf8_lossy(&o.stdout);
    assert!(info.contains("eye_left") && info.contains("its group (or material) Material_eye_l"), "{info}");
    assert!(info.contains("lower_teeth") && info.contains("Material_teeth_lower"), "{info}");
    assert!(info.contains("upper_lip") && info.contains("above or below the lip line"), "{info}");
}

#[test]
fn rigid_part_names_are_read_from_the_words_exporters_use() {
    use dynafex::face::parts::group_part;
    assert_eq!(group_part("Sclera_R"), Some(Part::Eye(Side::Right)));
    assert_eq!(group_part("iris.L"), Some(Part::Eye(Side::Left)));
    assert_eq!(group_part("EyeRight"), Some(Part::Eye(Side::Right)));
    assert_eq!(group_part("eyelashes"), None, "lashes are not the eyeball");
    assert_eq!(group_part("Eyebrow_L"), None);
    assert_eq!(group_part("head teeth_bottom"), Some(Part::LowerTeeth));
    assert_eq!(group_part("Tongue"), Some(Part::Tongue));
    assert_eq!(group_part("Skin"), None);
    // A group's name comes before its material's: the group's side holds.
    assert_eq!(group_part("eye_r shader_lambert"), Some(Part::Eye(Side::Right)));
    assert_eq!(group_part("eye_l Material_r"), Some(Part::Eye(Side::Left)));
    assert_eq!(group_part("EyeR eye_right_mat"), Some(Part::Eye(Side::Right)), "the material says it");
}

#[test]
fn a_head_whose_file_names_no_parts_has_them_found_from_its_pieces_and_face_info_says_so() {
    let tmp = tempfile::tempdir().unwrap();
    // The bundled head with every group line gone: one nameless mesh, as many exporters write.
    let obj = std::fs::read_to_string(makehuman().join("makehuman_head.obj")).unwrap();
    let bare: String = obj.lines().filter(|l| !l.starts_with("g ")).map(|l| format!("{l}\n")).collect();
    let head = tmp.path().join("bare.obj");
    std::fs::write(&head, bare).unwrap();
    std::fs::copy(makehuman().join("makehuman_head.fp.json"), tmp.path().join("bare.fp.json")).unwrap();
    let opened = FaceView::open(&head, None).unwrap();
    assert_eq!(opened.view.rig.eyeballs().count(), 2, "the eyeballs turn");
    let parts = &opened.view.rig.parts;
    assert_eq!(parts.iter().filter(|p| **p == Part::LowerTeeth).count(), 68);
    assert_eq!(parts.iter().filter(|p| **p == Part::Tongue).count(), 226);
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_dynafex"))
        .args(["face-info", head.to_str().unwrap(), "--map", tmp.path().join("bare.fp.json").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let info = String::from_utf8_lossy(&o.stdout);
    assert!(info.contains("eye_right") && info.contains("a loose, nearly spherical piece at the pupil"), "{info}");
    assert!(info.contains("tongue") && info.contains("at the midline behind the lower teeth"), "{info}");
    assert!(info.contains("upper_teeth") && info.contains("inside the mouth, above or below the lip line"), "{info}");
}
