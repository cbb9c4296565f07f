//! Upper lashes painted on a head that has none and no texture of its own: a band along each
//! upper lid's margin (inner corner 3.11, the margin's top 3.1, outer corner 3.7, and their
//! right-hand twins), dark at the margin and combed upwards in short strokes, longest towards
//! the outer corner. Drawn per pixel on the lid's skin, so it follows blinks and every lid FAP;
//! a lash line is much of what makes an eye read as an eye from across a room.

use super::brows::{along_and_above, front_line, lay_on, painted};
use crate::face::{FeaturePointMap, ObjMesh, Part, TexturedTriangle};
use crate::mpeg4::FeaturePointId;

const WIDTH: u32 = 256;
const HEIGHT: u32 = 32;

/// How high above the margin the band reaches, in ES0 (lashes about 5 mm long).
const BAND_HEIGHT: f32 = 0.08;
/// Where the margin lies across the texture (v; 0 is the band's top).
const MARGIN_V: f32 = 0.9;

/// The lash texture: u along the lid (0.05 inner corner, 0.95 outer), v across (0 the band's
/// top, [`MARGIN_V`] the margin), `lash` on `skin` (both sRGB).
pub fn lash_image(skin: [u8; 3], lash: [u8; 3]) -> image::RgbaImage {
    painted(WIDTH, HEIGHT, skin, lash, |u, v| {
        let along = ((u - 0.05) / 0.9).clamp(0.0, 1.0);
        // Fading in and out at the corners; longer lashes towards the outer corner.
        let ends = (along / 0.12).min((1.0 - along) / 0.08).clamp(0.0, 1.0);
        let length = 0.35 + 0.45 * along.powf(0.7);
        let up = (MARGIN_V - v) / MARGIN_V;
        let liner = ((0.3 - up.abs()) / 0.1).clamp(0.0, 1.0);
        let stroke = (0.5 + 0.5 * ((u * 70.0 + 0.6 * up) * std::f32::consts::TAU).sin()).powi(2);
        let lashes = if up > 0.0 && up < length { stroke * (1.0 - up / length).sqrt() } else { 0.0 };
        ((liner.max(lashes) * ends).clamp(0.0, 1.0), 1.0)
    })
}

/// Per mesh triangle, where the painted lashes lie on upper-lid skin the file gives no look
/// (`given`), as image `image`; `None` elsewhere.
pub fn lash_triangles(
    mesh: &ObjMesh,
    map: &FeaturePointMap,
    parts: &[Part],
    given: &[bool],
    es0: f32,
    image: u32,
) -> Vec<Option<TexturedTriangle>> {
    let mut out = vec![None; mesh.triangles.len()];
    let fp = |g, i| FeaturePointId { group: g, index: i };
    for (ids, side) in [
        ([fp(3, 11), fp(3, 1), fp(3, 7)], crate::face::Side::Left),
        ([fp(3, 12), fp(3, 2), fp(3, 8)], crate::face::Side::Right),
    ] {
        let Some(line) = front_line(mesh, map, ids) else { continue };
        let uv = |v: u32| -> Option<[f32; 2]> {
            let p = mesh.positions.get(v as usize)?;
            let ok = parts.get(v as usize) == Some(&Part::UpperLid(side))
                && !given.get(v as usize).copied().unwrap_or(false);
            let (along, above) = along_and_above(&line, [p[0], p[1]]);
            let (u, v) = (0.05 + 0.9 * along, MARGIN_V * (1.0 - above / (BAND_HEIGHT * es0)));
            (ok && (0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v)).then_some([u, v])
        };
        lay_on(mesh, image, uv, &mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lashes_lie_on_both_upper_lids_of_each_bundled_head_and_nowhere_else() {
        for (folder, stem) in [("makehuman", "makehuman_head"), ("dynafex", "dynafex_head")] {
            let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces").join(folder);
            let read = |ext: &str| std::fs::read_to_string(dir.join(format!("{stem}.{ext}"))).unwrap();
            let mesh = crate::face::parse_obj(&read("obj")).unwrap();
            let map = FeaturePointMap::parse(&read("fp.json")).unwrap();
            let rig = crate::face::FaceRig::new(&mesh, &map).unwrap();
            let es0 = map.measure_fapu(&mesh).unwrap().es0;
            let found = lash_triangles(&mesh, &map, &rig.parts, &[], es0, 0);
            for side in [crate::face::Side::Left, crate::face::Side::Right] {
                let on_lid =
                    |t: usize| mesh.triangles[t].iter().all(|v| rig.parts[*v as usize] == Part::UpperLid(side));
                let count = (0..found.len()).filter(|t| found[*t].is_some() && on_lid(*t)).count();
                assert!(count >= 10, "{stem}: {count} lash triangles on the {side:?} lid");
            }
            let elsewhere = (0..found.len())
                .filter(|t| found[*t].is_some())
                .filter(|t| mesh.triangles[*t].iter().any(|v| !matches!(rig.parts[*v as usize], Part::UpperLid(_))))
                .count();
            assert_eq!(elsewhere, 0, "{stem}: lashes only on the upper lids");
            // A file that gives the lids a look keeps it.
            let given = vec![true; mesh.positions.len()];
            assert!(lash_triangles(&mesh, &map, &rig.parts, &given, es0, 0).iter().all(Option::is_none));
        }
    }

    #[test]
    fn the_lash_texture_is_dark_at_the_margin_and_skin_above_and_at_the_corners() {
        let (skin, lash) = ([205, 164, 143], [30, 22, 18]);
        let image = lash_image(skin, lash);
        let margin = (MARGIN_V * HEIGHT as f32) as u32;
        assert!(image.get_pixel(WIDTH / 2, margin).0[0] < 80, "the lash line at the margin");
        assert_eq!(image.get_pixel(WIDTH / 2, 0).0[..3], skin, "skin at the band's top");
        assert_eq!(image.get_pixel(0, margin).0[..3], skin, "skin past the inner corner");
        assert_eq!(image.get_pixel(WIDTH - 1, margin).0[..3], skin, "skin past the outer corner");
    }
}
