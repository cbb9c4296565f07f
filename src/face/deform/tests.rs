use super::*;
use crate::face::obj::parse_obj;
use std::path::Path;

/// A bundled face (in the repository: one that does not load fails the test).
fn load(folder: &str, stem: &str) -> (ObjMesh, FeaturePointMap, FaceRig) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces").join(folder);
    let mesh = parse_obj(&std::fs::read_to_string(dir.join(format!("{stem}.obj"))).unwrap()).unwrap();
    let map = FeaturePointMap::parse(&std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))).unwrap()).unwrap();
    let rig = FaceRig::new(&mesh, &map).unwrap();
    (mesh, map, rig)
}

fn rig() -> (ObjMesh, FeaturePointMap, FaceRig) {
    load("makehuman", "makehuman_head")
}

/// Both bundled faces: the MakeHuman head (a mesh made compliant by its map) and the
/// built-in head (made by `face::generator`).
fn rigs() -> Vec<(&'static str, ObjMesh, FeaturePointMap, FaceRig)> {
    [("makehuman", "makehuman_head"), ("dynafex", "dynafex_head")]
        .into_iter()
        .map(|(folder, stem)| {
            let (m, f, r) = load(folder, stem);
            (stem, m, f, r)
        })
        .collect()
}

#[test]
fn a_rig_written_as_a_map_loads_back_as_the_same_rig_and_hand_edits_take_effect() {
    let (mesh, map, rig) = rig();
    let written = rig.to_map(&map);
    assert!(written.parts.contains_key("upper_lip") && written.influences.contains_key(&3));
    let back = FeaturePointMap::parse(&written.to_json()).unwrap();
    // JSON keeps f32 weights exactly (shortest round-trip form).
    assert_eq!(back, written);
    let again = FaceRig::new(&mesh, &back).unwrap();
    let f = frame(&[(3, 800.0), (12, 300.0), (19, 900.0), (33, 200.0)]);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    rig.deform(&f, &mut a);
    again.deform(&f, &mut b);
    assert_eq!(a, b);
    // Hand edit: FAP 12 (raise left lip corner) moves only vertex 8.3 now.
    let corner = map.points[&"8.3".parse::<FeaturePointId>().unwrap()];
    let mut tuned = back.clone();
    tuned.influences.insert(12, vec![(corner, 1.0)]);
    let tuned_rig = FaceRig::new(&mesh, &tuned).unwrap();
    let mut c = Vec::new();
    tuned_rig.deform(&frame(&[(12, 300.0)]), &mut c);
    let moved: Vec<usize> = (0..c.len()).filter(|v| c[*v] != tuned_rig.rest()[*v]).collect();
    assert_eq!(moved, vec![corner as usize]);
    // A listed part wins over the derived one.
    let mut relabelled = back;
    relabelled.parts.insert("tongue".into(), vec![corner]);
    assert_eq!(FaceRig::new(&mesh, &relabelled).unwrap().parts[corner as usize], Part::Tongue);
}

#[test]
fn a_map_naming_a_missing_vertex_in_a_part_is_a_clear_error() {
    let (mesh, _, _) = rig();
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman/makehuman_head.fp.json"),
    )
    .unwrap();
    let text = text.trim_end().trim_end_matches('}').to_string() + ", \"parts\": {\"jaw\": [999999]}}";
    let map = FeaturePointMap::parse(&text).unwrap();
    let e = FaceRig::new(&mesh, &map).err().unwrap().to_string();
    assert!(e.contains("part jaw names vertex 999999"), "{e}");
    let bad = FeaturePointMap::parse("{\"parts\": {\"nose\": [1]}}").err().unwrap().to_string();
    assert!(bad.contains("unknown part \"nose\""), "{bad}");
}

#[test]
fn no_lip_vertex_near_the_lip_line_is_cut_off_from_its_own_lip() {
    for (name, mesh, _, rig) in rigs() {
        let mut neighbours = vec![Vec::new(); mesh.positions.len()];
        for t in &mesh.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                neighbours[a as usize].push(b as usize);
                neighbours[b as usize].push(a as usize);
            }
        }
        let mut lip = 0;
        for (v, part) in rig.parts.iter().enumerate() {
            let other = match part {
                Part::UpperLip => Part::LowerLip,
                Part::LowerLip => Part::UpperLip,
                _ => continue,
            };
            lip += 1;
            let same = neighbours[v].iter().filter(|n| rig.parts[**n] == *part).count();
            let across = neighbours[v].iter().filter(|n| rig.parts[**n] == other).count();
            // Such a vertex stays with one lip while its neighbours go with the other: a spike
            // when the mouth opens (vertex 523 of this head was one, before the seam settled).
            assert!(
                across <= same,
                "{name}: vertex {v} ({part:?}) has {across} neighbours on the other lip, {same} on its own"
            );
        }
        assert!(lip > 100, "{name}: {lip} lip vertices");
    }
}

fn frame(faps: &[(u8, f32)]) -> FapFrame {
    let mut f = FapFrame::NEUTRAL;
    for (n, v) in faps {
        f.set(FapId::new(*n).unwrap(), *v);
    }
    f
}

fn moved(rig: &FaceRig, map: &FeaturePointMap, f: &FapFrame, point: &str) -> [f32; 3] {
    let mut out = Vec::new();
    rig.deform(f, &mut out);
    let v = map.points[&point.parse::<FeaturePointId>().unwrap()] as usize;
    (Vec3::from(out[v]) - Vec3::from(rig.rest()[v])).to_array()
}

#[test]
fn the_neutral_frame_leaves_the_mesh_at_rest() {
    for (_, _, _, rig) in rigs() {
        let mut out = Vec::new();
        rig.deform(&FapFrame::NEUTRAL, &mut out);
        assert_eq!(out, rig.rest());
        assert!(rig.influence_count() > 1000);
    }
}

#[test]
fn opening_the_jaw_lowers_the_chin_by_its_fapu_and_leaves_the_upper_lip() {
    for (_name, mesh, map, rig) in rigs() {
        let fapu = map.measure_fapu(&mesh).unwrap();
        let f = frame(&[(3, 512.0)]);
        let chin = moved(&rig, &map, &f, "2.1");
        assert!((chin[1] + 0.5 * fapu.mns0).abs() < 1e-4, "{chin:?}");
        assert_eq!(moved(&rig, &map, &f, "2.2"), [0.0; 3], "the upper lip stays");
        assert!(moved(&rig, &map, &f, "2.3")[1] < 0.0, "the lower lip goes with the jaw");
    }
}

#[test]
fn closing_an_eyelid_moves_the_lid_not_the_brow() {
    for (_name, mesh, map, rig) in rigs() {
        let fapu = map.measure_fapu(&mesh).unwrap();
        let f = frame(&[(19, 1024.0)]);
        let lid = moved(&rig, &map, &f, "3.1");
        assert!((lid[1] + fapu.irisd0).abs() < 1e-4, "{lid:?} vs {}", fapu.irisd0);
        assert_eq!(moved(&rig, &map, &f, "4.3"), [0.0; 3]);
        assert_eq!(moved(&rig, &map, &f, "3.2"), [0.0; 3], "the other eye stays open");
    }
}

#[test]
fn a_smile_raises_the_lip_corners_and_eyes_turn_about_their_centres() {
    for (_name, _, map, rig) in rigs() {
        let smile = moved(&rig, &map, &frame(&[(12, 200.0), (59, 200.0)]), "8.3");
        assert!(smile[1] > 0.0);
        let look = frame(&[(23, 20_000.0)]); // 0.2 rad to the left
        let pupil = moved(&rig, &map, &look, "3.5");
        assert!(pupil[0] > 0.0, "{pupil:?}");
        let mut out = Vec::new();
        rig.deform(&look, &mut out);
        let e = &rig.turns[0];
        for &v in e.vertices.iter().take(50) {
            let (a, b) = (
                Vec3::from(rig.rest()[v as usize]).distance(Vec3::from(e.centre)),
                Vec3::from(out[v as usize]).distance(Vec3::from(e.centre)),
            );
            assert!((a - b).abs() < 1e-5, "rotation keeps the radius");
        }
    }
}

#[test]
fn at_the_extremes_of_every_fap_the_skin_does_not_tear_and_the_lips_stay_before_the_teeth() {
    for (name, mesh, map, rig) in rigs() {
        let skin = |v: u32| {
            !matches!(rig.parts[v as usize], Part::Eye(_) | Part::UpperTeeth | Part::LowerTeeth | Part::Tongue)
        };
        // The mouth and the eyes open between these parts: that is not a tear.
        let across_opening = |a: Part, b: Part| {
            let lower_side = |p: Part| matches!(p, Part::LowerLip | Part::Jaw);
            let lids = |a: Part, b: Part| matches!((a, b), (Part::UpperLid(s), Part::LowerLid(t)) if s == t);
            (a == Part::UpperLip && lower_side(b)) || (b == Part::UpperLip && lower_side(a)) || lids(a, b) || lids(b, a)
        };
        let mut edges: Vec<(u32, u32)> = mesh
            .triangles
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .filter(|(a, b)| skin(*a) && skin(*b) && !across_opening(rig.parts[*a as usize], rig.parts[*b as usize]))
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let mut neighbours = vec![Vec::new(); mesh.positions.len()];
        for &(a, b) in &edges {
            neighbours[a as usize].push(b as usize);
            neighbours[b as usize].push(a as usize);
        }
        let rest = rig.rest().to_vec();
        let at = |id: &str| map.points[&id.parse::<FeaturePointId>().unwrap()] as usize;
        // The front of each row of teeth (maps need not name 9.10/9.11).
        let front = |part: Part| {
            (0..rest.len()).filter(|v| rig.parts[*v] == part).max_by(|a, b| rest[*a][2].total_cmp(&rest[*b][2]))
        };
        let (Some(upper_teeth), Some(lower_teeth)) = (front(Part::UpperTeeth), front(Part::LowerTeeth)) else {
            panic!("{name}: no teeth")
        };
        let (upper_lip, lower_lip) = (at("2.2"), at("2.3"));
        let mut out = Vec::new();
        let mut worst = (0.0f32, 0u8);
        for fap in FapId::all().filter(|f| !f.is_high_level()) {
            let info = fap.info();
            let values: &[f32] = match info.directionality {
                crate::mpeg4::fap::Directionality::Bidirectional => &[1.0, -1.0],
                _ => &[1.0],
            };
            for sign in values {
                let mut f = FapFrame::NEUTRAL;
                f.set(fap, sign * info.max_magnitude);
                rig.deform(&f, &mut out);
                // A spike or a tear: a vertex whose movement is far from the mean of its
                // neighbours' (a smooth falloff keeps them close).
                let turned = (48..=50).contains(&info.number);
                let moved = |v: usize| Vec3::from(out[v]) - Vec3::from(rest[v]);
                let full = (0..rest.len()).map(|v| moved(v).length()).fold(0.0f32, f32::max);
                if full < 1e-6 || turned {
                    continue;
                }
                for (v, ns) in neighbours.iter().enumerate() {
                    if ns.is_empty() {
                        continue;
                    }
                    let mean = ns.iter().map(|n| moved(*n) / ns.len() as f32).sum::<Vec3>();
                    let off = (moved(v) - mean).length() / full;
                    if off > worst.0 {
                        worst = (off, info.number);
                    }
                }
                // Seen from the front, the inner lips stay in front of the teeth (head
                // turns, 48-50, move everything rigidly).
                let turned = (48..=50).contains(&info.number);
                assert!(
                    turned || (out[upper_lip][2] > out[upper_teeth][2] && out[lower_lip][2] > out[lower_teeth][2]),
                    "{name}: FAP {} at {}: the lips pass through the teeth",
                    info.number,
                    sign * info.max_magnitude
                );
            }
        }
        eprintln!("{name}: worst vertex off its neighbours by {:.2} of the FAP's movement (FAP {})", worst.0, worst.1);
        assert!(
            worst.0 < 0.5,
            "{name}: FAP {} makes a spike ({:.2} of its movement off the neighbours)",
            worst.1,
            worst.0
        );
    }
}

#[test]
fn deformed_normals_stay_unit_length() {
    for (_, _, _, rig) in rigs() {
        let mut out = Vec::new();
        rig.deform(&frame(&[(3, 800.0), (48, 5000.0)]), &mut out);
        let n = rig.normals(&out);
        assert!(n.iter().all(|v| (Vec3::from(*v).length() - 1.0).abs() < 1e-4));
    }
}

#[test]
fn opening_the_jaw_turns_the_lower_teeth_rigidly_about_the_hinge_down_and_back() {
    for (stem, mesh, _, rig) in rigs() {
        let teeth: Vec<u32> =
            (0..rig.parts.len() as u32).filter(|v| rig.parts[*v as usize] == Part::LowerTeeth).collect();
        assert!(!teeth.is_empty(), "{stem}");
        let mut out = Vec::new();
        rig.deform(&frame(&[(3, 520.0)]), &mut out);
        // Rigid: distances between the teeth's vertices kept.
        for pair in teeth.windows(2).step_by(7) {
            let (a, b) = (pair[0] as usize, pair[1] as usize);
            let (rest, now) = (
                Vec3::from(mesh.positions[a]).distance(Vec3::from(mesh.positions[b])),
                Vec3::from(out[a]).distance(Vec3::from(out[b])),
            );
            assert!((rest - now).abs() < 1e-5 * rest.max(1e-3), "{stem}: {rest} -> {now}");
        }
        // The front teeth move down, and back (a turn about a hinge behind and above them).
        let front = *teeth
            .iter()
            .max_by(|a, b| mesh.positions[**a as usize][2].total_cmp(&mesh.positions[**b as usize][2]))
            .unwrap();
        let (r, p) = (mesh.positions[front as usize], out[front as usize]);
        assert!(p[1] < r[1] - 1e-4 && p[2] < r[2], "{stem}: {r:?} -> {p:?}");
        // FAP 3's translation table leaves them to the turn; thrusting the jaw still moves them.
        let column = rig.fap_fields().find(|f| f.fap_index == 2).unwrap();
        assert!(!column.vertices.iter().any(|(v, _)| teeth.contains(v)));
        let thrust = rig.fap_fields().find(|f| f.fap_index == 13).unwrap();
        assert!(thrust.vertices.iter().any(|(v, _)| teeth.contains(v)));
        assert!(rig.rigid_turns().any(|t| t.part == Part::LowerTeeth));
    }
}

#[test]
fn a_strong_cheek_raise_bunches_the_skin_under_the_eye_without_folding_it_and_a_blink_still_closes() {
    for (name, mesh, _, rig) in rigs() {
        // Greta's joy lifts the cheeks by 400: on MakeHuman that folded the skin between the
        // cheek and the lower lid over (dark creases from the eye corners).
        let mut positions = Vec::new();
        rig.deform(&frame(&[(41, 400.0), (42, 400.0), (31, 300.0), (32, 300.0)]), &mut positions);
        let normal = |p: &[[f32; 3]], t: &[u32; 3]| {
            let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
            let (u, v) = ((Vec3::from(b) - Vec3::from(a)), (Vec3::from(c) - Vec3::from(a)));
            [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
        };
        let folded = mesh
            .triangles
            .iter()
            .filter(|t| t.iter().all(|v| rig.parts[*v as usize] == Part::Skin))
            .filter(|t| {
                let (n0, n1) = (normal(&mesh.positions, t), normal(&positions, t));
                n0[0] * n1[0] + n0[1] * n1[1] + n0[2] * n1[2] < 0.0
            })
            .count();
        assert_eq!(folded, 0, "{name}: skin triangles folded over by cheeks and brows");
        // The limit keeps each edge at a quarter of its length or more, and lids are not limited.
        let (lo, hi) = rig.limits[40];
        assert!(hi < 400.0 || name == "dynafex_head", "{name}: the cheek is limited: {lo}..{hi}");
        assert_eq!(rig.limits[18], (f32::NEG_INFINITY, f32::INFINITY), "{name}: a blink is never limited");
    }
}

#[test]
fn a_squeezed_brow_draws_its_skin_towards_the_midline_but_not_past_it() {
    for (name, mesh, map, rig) in rigs() {
        let (l, r) = (map.position(&mesh, fp(4, 1)).unwrap(), map.position(&mesh, fp(4, 2)).unwrap());
        let mid = 0.5 * (l[0] + r[0]);
        let mut positions = Vec::new();
        rig.deform(&frame(&[(37, 150.0)]), &mut positions);
        let moved = |v: usize| Vec3::from(positions[v]).distance(Vec3::from(mesh.positions[v]));
        let skin = |v: &usize| rig.parts[*v] == Part::Skin;
        let across = (0..mesh.positions.len()).filter(skin).filter(|v| mesh.positions[*v][0] < mid).map(moved);
        assert!(across.fold(0.0f32, f32::max) < 1e-6, "{name}: the left squeeze moves the right side");
        let inner = (0..mesh.positions.len()).min_by(|a, b| {
            Vec3::from(mesh.positions[*a])
                .distance(Vec3::from(l))
                .total_cmp(&Vec3::from(mesh.positions[*b]).distance(Vec3::from(l)))
        });
        assert!(moved(inner.unwrap()) > 0.0, "{name}: the inner brow moves");
    }
}
