#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

use super::*;
use crate::face::obj::ObjGroup;
use crate::face::parts::derive_parts;
use crate::face::{FaceRig, read_mesh};
use crate::mpeg4::FapFrame;

fn bundled(folder: &str, stem: &str) -> (ObjMesh, FeaturePointMap) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces").join(folder);
    let mesh = read_mesh(&dir.join(format!("{stem}.obj"))).unwrap();
    let map = FeaturePointMap::parse(&std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))).unwrap()).unwrap();
    (mesh, map)
}

/// The mesh with its group names gone: one group, as a file that says nothing would give.
fn nameless(mesh: &ObjMesh) -> ObjMesh {
    let groups = vec![ObjGroup { name: "default".into(), material: None, triangles: 0..mesh.triangles.len() }];
    ObjMesh { groups, ..mesh.clone() }
}

/// A UV sphere's triangles and positions (rings from the top, the poles single vertices).
fn sphere(centre: [f32; 3], radius: f32, rings: u32, segments: u32) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let mut positions = vec![[centre[0], centre[1] + radius, centre[2]]];
    for r in 1..rings {
        let polar = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let a = std::f32::consts::TAU * s as f32 / segments as f32;
            let (x, z) = (polar.sin() * a.cos(), polar.sin() * a.sin());
            positions.push([centre[0] + radius * x, centre[1] + radius * polar.cos(), centre[2] + radius * z]);
        }
    }
    positions.push([centre[0], centre[1] - radius, centre[2]]);
    let ring = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
    let bottom = positions.len() as u32 - 1;
    let mut triangles = Vec::new();
    for s in 0..segments {
        triangles.push([0, ring(1, s + 1), ring(1, s)]);
        triangles.push([bottom, ring(rings - 1, s), ring(rings - 1, s + 1)]);
        for r in 1..rings - 1 {
            triangles.push([ring(r, s), ring(r, s + 1), ring(r + 1, s)]);
            triangles.push([ring(r, s + 1), ring(r + 1, s + 1), ring(r + 1, s)]);
        }
    }
    (positions, triangles)
}

/// `extra` (positions, triangles) appended to `mesh` as a piece of its own.
fn with_piece(mesh: &ObjMesh, extra: (Vec<[f32; 3]>, Vec<[u32; 3]>)) -> (ObjMesh, Vec<u32>) {
    let mut out = mesh.clone();
    let base = out.positions.len() as u32;
    out.positions.extend(extra.0.iter());
    out.triangles.extend(extra.1.iter().map(|t| t.map(|v| v + base)));
    out.groups = vec![ObjGroup { name: "default".into(), material: None, triangles: 0..out.triangles.len() }];
    out.triangle_texcoords.clear();
    (out, (base..base + extra.0.len() as u32).collect())
}

#[test]
fn pieces_are_connected_by_triangles_and_by_copies_of_a_vertex_at_one_position() {
    // Two triangles sharing no index but an edge's positions (a seam an exporter split), and one
    // apart; vertex 9 is in no triangle.
    let mut positions = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    positions.extend([[1.0, 1.0, 0.0], [5.0, 0.0, 0.0], [6.0, 0.0, 0.0], [5.0, 1.0, 0.0], [9.0, 9.0, 9.0]]);
    let mesh = ObjMesh { positions, triangles: vec![[0, 1, 2], [3, 5, 4], [6, 7, 8]], ..ObjMesh::default() };
    assert_eq!(connected_pieces(&mesh), vec![vec![0, 1, 2, 3, 4, 5], vec![6, 7, 8]]);
}

#[test]
fn a_sphere_is_fitted_from_a_cap_of_it_and_a_plane_has_none() {
    let (positions, _) = sphere([1.0, 2.0, 3.0], 0.5, 12, 16);
    // The front third of the ball, as a cornea or an eyeball's visible cap is modelled.
    let cap: Vec<[f32; 3]> = positions.into_iter().filter(|p| p[2] > 3.2).collect();
    let fit = fit_sphere(&cap).unwrap();
    assert!(
        Vec3::from(fit.centre).distance(Vec3::from([1.0, 2.0, 3.0])) < 1e-3 && (fit.radius - 0.5).abs() < 1e-3,
        "{fit:?}"
    );
    assert!(fit.rms < 1e-4);
    let plane: Vec<[f32; 3]> = (0..25).map(|k| [(k % 5) as f32, (k / 5) as f32, 0.0]).collect();
    assert!(fit_sphere(&plane).is_none());
}

#[test]
fn a_head_whose_file_names_nothing_has_its_eyes_teeth_and_tongue_found_from_its_pieces() {
    for (folder, stem) in [("makehuman", "makehuman_head"), ("dynafex", "dynafex_head")] {
        let (mesh, map) = bundled(folder, stem);
        let fapu = map.measure_fapu(&mesh).unwrap();
        let named = derive_parts(&mesh, &map, &fapu).unwrap();
        let found = derive_parts(&nameless(&mesh), &map, &fapu).unwrap();
        for part in [Part::Eye(Side::Left), Part::Eye(Side::Right), Part::UpperTeeth, Part::LowerTeeth, Part::Tongue] {
            let of = |f: &crate::face::parts::FoundParts| {
                (0..f.parts.len()).filter(|v| f.parts[*v] == part).collect::<Vec<_>>()
            };
            assert_eq!(of(&found), of(&named), "{stem}: {part:?}");
        }
        assert_eq!(found.parts, named.parts, "{stem}: every part as the names give it");
        let roles: Vec<PieceRole> = found.pieces.iter().map(|p| p.role).collect();
        assert!(roles.contains(&PieceRole::Eyeball(Side::Left)) && roles.contains(&PieceRole::Mouth(Part::Tongue)));
    }
}

#[test]
fn a_mouth_with_one_lower_piece_has_no_tongue_and_an_eye_sized_ball_away_from_the_eyes_is_no_eye() {
    let (mesh, map) = bundled("makehuman", "makehuman_head");
    let fapu = map.measure_fapu(&mesh).unwrap();
    // Drop the tongue's triangles: the lower row alone is the lower teeth.
    let tongue: std::collections::HashSet<u32> = mesh.group_vertices("tongue").into_iter().collect();
    let mut no_tongue = nameless(&mesh);
    no_tongue.triangles.retain(|t| !t.iter().any(|v| tongue.contains(v)));
    no_tongue.groups[0].triangles = 0..no_tongue.triangles.len();
    let found = derive_parts(&no_tongue, &map, &fapu).unwrap();
    assert!(!found.parts.contains(&Part::Tongue));
    assert_eq!(found.parts.iter().filter(|p| **p == Part::LowerTeeth).count(), 68);
    // A ball the size of an eye, a head's width above the eyes, rides the skin; it is no eye.
    let pupil = map.position(&mesh, fp(3, 5)).unwrap();
    let ball = sphere([pupil[0], pupil[1] + 0.9 * fapu.es0, pupil[2]], 0.15 * fapu.es0, 8, 12);
    let (with_ball, ball) = with_piece(&nameless(&mesh), ball);
    let found = derive_parts(&with_ball, &map, &fapu).unwrap();
    assert!(ball.iter().all(|v| !matches!(found.parts[*v as usize], Part::Eye(_))));
    assert_eq!(found.riders.len(), ball.len());
}

#[test]
fn lashes_ride_the_lid_under_them_and_close_with_it() {
    let (mesh, map) = bundled("makehuman", "makehuman_head");
    let fapu = map.measure_fapu(&mesh).unwrap();
    // A strip of lashes along the left upper lid margin (3.1), a little in front of it.
    let margin = map.position(&mesh, fp(3, 1)).unwrap();
    let (w, h) = (0.3 * fapu.es0, 0.02 * fapu.es0);
    let mut positions = Vec::new();
    for k in 0..=8 {
        let x = margin[0] - 0.5 * w + w * k as f32 / 8.0;
        positions.push([x, margin[1] + 0.005, margin[2] + 0.01]);
        positions.push([x, margin[1] + 0.005 + h, margin[2] + 0.03]);
    }
    let triangles =
        (0..8u32).flat_map(|k| [[2 * k, 2 * k + 2, 2 * k + 1], [2 * k + 1, 2 * k + 2, 2 * k + 3]]).collect();
    let (head, lashes) = with_piece(&mesh, (positions, triangles));
    let found = derive_parts(&head, &map, &fapu).unwrap();
    let rider = found.pieces.iter().find(|p| p.vertices == lashes).unwrap();
    assert_eq!(rider.role, PieceRole::Rider);
    let middle = lashes[8];
    assert_eq!(found.parts[middle as usize], Part::UpperLid(Side::Left));
    // A blink carries the lashes' middle down about as far as the lid vertex under it (the
    // riders' weights are smoothed along the strip).
    let anchor = found.riders.iter().find(|(v, _)| *v == middle).unwrap().1;
    let rig = FaceRig::new(&head, &map).unwrap();
    let mut frame = FapFrame::NEUTRAL;
    frame.set(crate::mpeg4::FapId::new(19).unwrap(), 1024.0);
    let mut out = Vec::new();
    rig.deform(&frame, &mut out);
    let drop = |v: u32| head.positions[v as usize][1] - out[v as usize][1];
    assert!(drop(anchor) > 0.5 * fapu.irisd0, "the lid moves: {}", drop(anchor));
    assert!((drop(middle) - drop(anchor)).abs() < 0.05 * drop(anchor), "{} vs {}", drop(middle), drop(anchor));
}
