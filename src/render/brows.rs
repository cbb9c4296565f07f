//! Brows painted on a head that has none (a bald test head reads as a mannequin): a small
//! texture of a brow laid on the skin along each brow's feature points (4.1 inner corner, 4.3
//! top, 4.5 outer corner, and their right-hand twins), drawn per pixel, so it is sharp on a
//! coarse mesh and follows FAPs 31-38 with the skin. The texture is skin where it is not brow,
//! so the painted patch meets the untextured skin around it without a seam.

use crate::face::{FeaturePointMap, ObjMesh, Part, TexturedTriangle};
use crate::mpeg4::FeaturePointId;

const WIDTH: u32 = 256;
const HEIGHT: u32 = 64;

/// Half the painted box's height across the brow, in ES0.
const BOX_HALF: f32 = 0.14;

/// The brow texture: u along the brow (0.1 inner corner, 0.9 outer), v across (0 above, 1
/// below), thick at its inner end and thin at its tail, in `hair`, on `skin` (both sRGB).
pub fn brow_image(skin: [u8; 3], hair: [u8; 3]) -> image::RgbaImage {
    painted(WIDTH, HEIGHT, skin, hair, |u, v| {
        let along = ((u - 0.1) / 0.8).clamp(0.0, 1.0);
        let half = 0.15 * (1.0 - 0.55 * along.powf(1.5));
        let ends = ((u - 0.08) / 0.06).clamp(0.0, 1.0) * ((0.94 - u) / 0.08).clamp(0.0, 1.0);
        let inside = ((half - (v - 0.5).abs()) / 0.06).clamp(0.0, 1.0) * ends;
        // Hairs: fine strokes slanting out along the brow.
        let stroke = 0.85 + 0.15 * ((u * 90.0 + v * 14.0) * std::f32::consts::TAU).sin();
        (inside * inside * (3.0 - 2.0 * inside), stroke)
    })
}

/// An image of `ink` on `skin` (sRGB): at each texel's (u, v), `weight` gives how much ink
/// covers it and how dark the ink is there (a factor on `ink`).
pub(super) fn painted(
    width: u32,
    height: u32,
    skin: [u8; 3],
    ink: [u8; 3],
    weight: impl Fn(f32, f32) -> (f32, f32),
) -> image::RgbaImage {
    image::RgbaImage::from_fn(width, height, |x, y| {
        let (w, shade) = weight((x as f32 + 0.5) / width as f32, (y as f32 + 0.5) / height as f32);
        let c: [u8; 3] = std::array::from_fn(|k| {
            let ink = f32::from(ink[k]) * shade;
            (f32::from(skin[k]) + w * (ink - f32::from(skin[k]))).round().clamp(0.0, 255.0) as u8
        });
        image::Rgba([c[0], c[1], c[2], 255])
    })
}

/// Where `p` lies against a brow's line in the front view (inner corner, the top lowered to the
/// brow's middle, outer corner): how far along it (0 at the inner corner, 1 at the outer, by x)
/// and how far above its centre line. The line is an arch from corner to corner that peaks at
/// the top's height, rounded over it; its peak lies where the top is, but between 0.45 and 0.7
/// of the way, where brows peak: a map whose top sits near the outer corner would otherwise
/// bend the tail down in a hook.
pub(super) fn along_and_above(line: &[[f32; 2]; 3], p: [f32; 2]) -> (f32, f32) {
    let [inner, top, outer] = *line;
    let span = outer[0] - inner[0];
    let by_x = |x: f32| if span.abs() < 1e-9 { 0.0 } else { (x - inner[0]) / span };
    let along = by_x(p[0]);
    let peak = by_x(top[0]).clamp(0.45, 0.7);
    let chord = |t: f32| inner[1] + t * (outer[1] - inner[1]);
    let rise = top[1] - chord(peak);
    let t = along.clamp(0.0, 1.0);
    let bump = if t < peak {
        (std::f32::consts::FRAC_PI_2 * t / peak).sin()
    } else {
        (std::f32::consts::FRAC_PI_2 * (t - peak) / (1.0 - peak)).cos()
    };
    (along, p[1] - (chord(t) + rise * bump))
}

/// Per mesh triangle, where the painted brows lie on skin the file gives no look (`given`),
/// as image `image`; `None` elsewhere. Only skin (the upper lids' included) on the front of the
/// head, within the brows' boxes.
pub fn brow_triangles(
    mesh: &ObjMesh,
    map: &FeaturePointMap,
    parts: &[Part],
    given: &[bool],
    es0: f32,
    image: u32,
) -> Vec<Option<TexturedTriangle>> {
    let mut out = vec![None; mesh.triangles.len()];
    let fp = |g, i| FeaturePointId { group: g, index: i };
    let Ok(pupil) = map.position(mesh, fp(3, 5)) else { return out };
    for ids in [[fp(4, 1), fp(4, 3), fp(4, 5)], [fp(4, 2), fp(4, 4), fp(4, 6)]] {
        let Some([inner, top, outer]) = front_line(mesh, map, ids) else { continue };
        let line = [inner, [top[0], top[1] - 0.04 * es0], outer];
        let uv = |v: u32| -> Option<[f32; 2]> {
            let p = mesh.positions.get(v as usize)?;
            // The skin above the eye up to the brow may belong to the upper lid's part.
            let ok = matches!(parts.get(v as usize), Some(Part::Skin | Part::UpperLid(_)))
                && !given.get(v as usize).copied().unwrap_or(false)
                && p[2] > pupil[2] - 0.5 * es0;
            let (along, above) = along_and_above(&line, [p[0], p[1]]);
            let (u, v) = (0.1 + 0.8 * along, 0.5 - above / (2.0 * BOX_HALF * es0));
            (ok && (0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v)).then_some([u, v])
        };
        lay_on(mesh, image, uv, &mut out);
    }
    out
}

/// Three feature points seen from the front (x, y), when the map has them all.
pub(super) fn front_line(mesh: &ObjMesh, map: &FeaturePointMap, ids: [FeaturePointId; 3]) -> Option<[[f32; 2]; 3]> {
    let point = |id| map.position(mesh, id).ok().map(|p| [p[0], p[1]]);
    Some([point(ids[0])?, point(ids[1])?, point(ids[2])?])
}

/// Each triangle whose three corners `uv` places in the image drawn with `image` there.
pub(super) fn lay_on(
    mesh: &ObjMesh,
    image: u32,
    uv: impl Fn(u32) -> Option<[f32; 2]>,
    out: &mut [Option<TexturedTriangle>],
) {
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if let (Some(a), Some(b), Some(c)) = (uv(tri[0]), uv(tri[1]), uv(tri[2])) {
            out[t] = Some(TexturedTriangle { image, uv: [a, b, c], factor: [[1.0; 4]; 3] });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_brow_texture_is_skin_at_its_edges_and_hair_along_its_middle() {
        let (skin, hair) = ([205, 164, 143], [60, 45, 35]);
        let image = brow_image(skin, hair);
        for (x, y) in [(0, 0), (WIDTH - 1, HEIGHT / 2), (WIDTH / 2, 0), (WIDTH / 2, HEIGHT - 1)] {
            assert_eq!(image.get_pixel(x, y).0[..3], skin, "({x}, {y}) is skin");
        }
        let middle = image.get_pixel(WIDTH / 4, HEIGHT / 2).0;
        assert!(middle[0] < 90, "the brow's thick part is hair: {middle:?}");
    }

    #[test]
    fn a_point_is_placed_along_and_above_the_brow_line() {
        // The arch meets both corners and the top, and rounds over the top.
        let line = [[0.0, 0.0], [1.0, 0.5], [2.0, 0.0]];
        for (corner, along) in [([0.0, 0.0], 0.0), ([1.0, 0.5], 0.5), ([2.0, 0.0], 1.0)] {
            let (a, above) = along_and_above(&line, corner);
            assert!((a - along).abs() < 1e-4 && above.abs() < 1e-4, "{corner:?}: {a} {above}");
        }
        let (along, above) = along_and_above(&line, [1.5, 0.45]);
        assert!((along - 0.75).abs() < 1e-4 && (above - (0.45 - 0.5 * 0.5f32.sqrt())).abs() < 1e-4, "{above}");
        assert!(along_and_above(&line, [0.5, 0.1]).1 < 0.0, "below the arch");
        // The right brow runs the other way (inner to outer is -x): along still grows outwards.
        let right = [[0.0, 0.0], [-1.0, 0.5], [-2.0, 0.0]];
        let (along, above) = along_and_above(&right, [-1.5, 0.45]);
        assert!((along - 0.75).abs() < 1e-4 && (above - (0.45 - 0.5 * 0.5f32.sqrt())).abs() < 1e-4, "{above}");
        // A top near the outer corner peaks the arch at 0.7 of the way, not in a hook.
        let late = [[0.0, 0.0], [1.8, 0.5], [2.0, 0.0]];
        assert!(along_and_above(&late, [1.4, 0.5]).1.abs() < 1e-4, "the peak at 0.7");
    }
}
