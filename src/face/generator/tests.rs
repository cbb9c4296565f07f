use super::*;
use crate::mpeg4::feature_points::FEATURE_POINTS;

#[test]
fn the_standard_head_has_every_feature_point_and_meets_the_neutral_rules() {
    let (mesh, map) = generate_head(HeadDensity::Standard);
    assert!((8_000..14_000).contains(&mesh.positions.len()), "{} vertices", mesh.positions.len());
    assert_eq!(map.points.len(), FEATURE_POINTS.len());
    map.validate(&mesh).unwrap();
    let p = |g: u8, i: u8| map.position(&mesh, FeaturePointId { group: g, index: i }).unwrap();
    let fapu = map.measure_fapu(&mesh).unwrap();
    // Eye separation of an adult (about 64 mm), in decimetres.
    assert!((fapu.es0 - 0.64).abs() < 0.01, "ES0 {}", fapu.es0);
    // Lids tangent to the iris: the lid gap is the iris diameter.
    assert!((fapu.irisd0 - 0.11).abs() < 0.012, "IRISD0 {}", fapu.irisd0);
    // Lips in contact, teeth touching.
    assert!((p(2, 2)[1] - p(2, 3)[1]).abs() < 0.002, "{:?} {:?}", p(2, 2), p(2, 3));
    assert!((p(9, 10)[1] - p(9, 11)[1]).abs() < 0.03, "{:?} {:?}", p(9, 10), p(9, 11));
    // Gaze along +z: the pupils are the fronts of the eyeballs.
    assert!(p(3, 5)[2] > p(3, 7)[2] && (p(3, 5)[1] - p(3, 6)[1]).abs() < 1e-6);
    // Left and right mirror each other.
    for (l, r) in [((3, 5), (3, 6)), ((8, 3), (8, 4)), ((4, 3), (4, 4)), ((10, 1), (10, 2)), ((2, 13), (2, 14))] {
        let (a, b) = (p(l.0, l.1), p(r.0, r.1));
        assert!((a[0] + b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4 && (a[2] - b[2]).abs() < 1e-4, "{a:?} {b:?}");
    }
    // Every part the rig needs is there, with the groups' names it reads.
    for group in ["head", "eye_l", "eye_r", "teeth_upper", "teeth_lower", "tongue", "brow_l", "brow_r"] {
        assert!(!mesh.group_vertices(group).is_empty(), "{group}");
    }
}

#[test]
fn the_committed_heads_are_what_the_generator_makes() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/dynafex");
    let (mesh, map) = generate_head(HeadDensity::Standard);
    let stem = HeadDensity::Standard.file_stem();
    let text = std::fs::read_to_string(dir.join(format!("{stem}.obj"))).unwrap();
    let committed = crate::face::parse_obj(&text).unwrap();
    assert_eq!(committed.triangles, mesh.triangles, "run `dynafex make-head -o assets/faces/dynafex`");
    assert_eq!(committed.positions.len(), mesh.positions.len());
    for (a, b) in committed.positions.iter().zip(&mesh.positions) {
        assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-5), "{a:?} vs {b:?}");
    }
    let committed_map =
        FeaturePointMap::parse(&std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))).unwrap()).unwrap();
    assert_eq!(committed_map.points, map.points);
    // The dense head is big to make in a debug build; its size and map are checked.
    let stem = HeadDensity::High.file_stem();
    let text = std::fs::read_to_string(dir.join(format!("{stem}.obj"))).unwrap();
    let dense = crate::face::parse_obj(&text).unwrap();
    assert!((90_000..115_000).contains(&dense.positions.len()), "{}", dense.positions.len());
    let dense_map =
        FeaturePointMap::parse(&std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))).unwrap()).unwrap();
    assert_eq!(dense_map.points.len(), FEATURE_POINTS.len());
    crate::face::FaceRig::new(&dense, &dense_map).unwrap();
}
