//! Teeth drawn as teeth: a small texture of separate teeth (ivory crowns, dark gaps between
//! them, the gum's edge and a greyer biting edge) laid along each row's arch, so an open mouth
//! shows a row of teeth rather than one white slab. Used where the file gives the teeth no
//! look of its own. Each frame the teeth are lit as their arch, and shaded by the lips: behind
//! lips barely apart they are in the mouth's shadow.

use crate::face::{FeaturePointMap, ObjMesh, Part, TexturedTriangle};
use crate::mpeg4::{FapuDistances, FeaturePointId};

/// Teeth across the texture, so across the visible arch.
const TEETH_ACROSS: u32 = 14;
/// Texture size in pixels.
const WIDTH: u32 = 1024;
const HEIGHT: u32 = 128;

/// The teeth texture: `TEETH_ACROSS` crowns side by side, the gum at the top (v = 0) and the
/// biting edge at the bottom (v = 1).
pub fn teeth_image() -> image::RgbaImage {
    let tooth = WIDTH as f32 / TEETH_ACROSS as f32;
    image::RgbaImage::from_fn(WIDTH, HEIGHT, |x, y| {
        let across = (x as f32 + 0.5) / tooth;
        let t = across.fract();
        let v = (y as f32 + 0.5) / HEIGHT as f32;
        // Distance to the gap between two teeth, in tooth widths; the gap widens towards the
        // biting edge, where crowns round off.
        let to_gap = t.min(1.0 - t);
        let gap = 0.06 + 0.08 * v * v;
        let mix = |a: [f32; 3], b: [f32; 3], w: f32| std::array::from_fn::<f32, 3, _>(|k| a[k] + (b[k] - a[k]) * w);
        let ivory = [236.0, 229.0, 212.0];
        let mut c = mix([222.0, 214.0, 196.0], ivory, (v / 0.35).clamp(0.0, 1.0));
        // A greyer, translucent biting edge.
        c = mix(c, [196.0, 198.0, 200.0], ((v - 0.82) / 0.18).clamp(0.0, 1.0));
        // The crown darkens into the gap.
        let shade = (to_gap / gap).clamp(0.0, 1.0);
        c = mix([130.0, 110.0, 96.0], c, shade * shade * (3.0 - 2.0 * shade));
        // The gum's edge along the top, scalloped over each crown.
        let gum_line = 0.10 + 0.08 * (1.0 - (std::f32::consts::PI * t).sin());
        c = mix(c, [176.0, 92.0, 92.0], ((gum_line - v) / 0.03).clamp(0.0, 1.0));
        image::Rgba([c[0] as u8, c[1] as u8, c[2] as u8, 255])
    })
}

/// Per mesh triangle of the teeth that the file does not colour (`given[v]` says which
/// vertices it does), where it samples [`teeth_image`] as image `image`: u along the row's
/// arch by angle about the arch's centre, v from the gum down (up, for the lower row) to the
/// biting edge.
pub fn teeth_triangles(mesh: &ObjMesh, parts: &[Part], given: &[bool], image: u32) -> Vec<Option<TexturedTriangle>> {
    let mut out = vec![None; mesh.triangles.len()];
    for (part, gum_up) in [(Part::UpperTeeth, true), (Part::LowerTeeth, false)] {
        let vertices: Vec<usize> = (0..mesh.positions.len()).filter(|v| parts.get(*v) == Some(&part)).collect();
        if vertices.len() < 3 {
            continue;
        }
        let at = |v: usize| mesh.positions[v];
        let n = vertices.len() as f32;
        let cx = vertices.iter().map(|v| at(*v)[0]).sum::<f32>() / n;
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for v in &vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(at(*v)[k]);
                hi[k] = hi[k].max(at(*v)[k]);
            }
        }
        // The arch's centre: behind the front teeth by the row's half width, so the front of
        // the row spans a half turn.
        let cz = hi[2] - 0.5 * (hi[0] - lo[0]);
        let angle = |p: [f32; 3]| (p[0] - cx).atan2(p[2] - cz);
        let (a_lo, a_hi) = vertices.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), v| {
            let a = angle(at(*v));
            (l.min(a), h.max(a))
        });
        let (span, height) = ((a_hi - a_lo).max(1e-6), (hi[1] - lo[1]).max(1e-6));
        let uv = |v: u32| {
            let p = at(v as usize);
            let from_gum = if gum_up { hi[1] - p[1] } else { p[1] - lo[1] };
            // Short of the image's top and bottom rows: the sampler repeats, and the incisal
            // edge would blend with the gum's row.
            [(angle(p) - a_lo) / span, (from_gum / height).clamp(0.03, 0.97)]
        };
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let ours = tri
                .iter()
                .all(|v| parts.get(*v as usize) == Some(&part) && !given.get(*v as usize).copied().unwrap_or(false));
            if ours {
                out[t] = Some(TexturedTriangle { image, uv: tri.map(uv), factor: [[1.0; 4]; 3] });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_teeth_texture_has_dark_gaps_between_light_crowns_and_a_gum_edge() {
        let image = teeth_image();
        let tooth = WIDTH / TEETH_ACROSS;
        let luma = |x: u32, y: u32| {
            let p = image.get_pixel(x, y);
            0.3 * f32::from(p[0]) + 0.59 * f32::from(p[1]) + 0.11 * f32::from(p[2])
        };
        let middle = HEIGHT / 2;
        assert!(luma(tooth / 2, middle) > 200.0, "a crown is light");
        assert!(luma(tooth, middle) < 120.0, "the gap between two teeth is dark");
        let top = image.get_pixel(tooth / 2, 1);
        assert!(top[0] > top[1] + 50, "the gum's edge is pink: {top:?}");
    }
}

/// How lit the teeth are behind closed lips.
const TEETH_SHADOW: f32 = 0.12;
/// The gap between the lips, in MNS0, from which the teeth are fully lit.
const TEETH_LIT_GAP_MNS: f32 = 0.25;

/// How a face's teeth are lit each frame.
#[derive(Clone, Debug, Default)]
pub struct TeethLight {
    /// The upper and lower teeth's vertices.
    pub rows: [Vec<u32>; 2],
    /// The inner lips' middles (2.2, 2.3) and the gap between them from which the teeth are
    /// fully lit.
    lip_gap: Option<([u32; 2], f32)>,
}

impl TeethLight {
    /// The teeth of a face whose vertices are `parts`, its lips found by `map`.
    pub fn new(parts: &[Part], map: &FeaturePointMap, fapu: &FapuDistances) -> TeethLight {
        let rows = [Part::UpperTeeth, Part::LowerTeeth]
            .map(|row| (0..parts.len() as u32).filter(|v| parts[*v as usize] == row).collect());
        let point = |index| map.points.get(&FeaturePointId { group: 2, index }).copied();
        let lip_gap = point(2).zip(point(3)).map(|(upper, lower)| ([upper, lower], TEETH_LIT_GAP_MNS * fapu.mns0));
        TeethLight { rows, lip_gap }
    }

    /// The teeth lit as the arch they stand in, each normal pointing out from the arch's
    /// centre: a head's teeth are often a coarse strip whose faces tilt (MakeHuman's upper row
    /// faces the floor), and teeth shaded by that strip read as a grey slab.
    pub fn face_out(&self, normals: &mut [[f32; 3]], positions: &[[f32; 3]]) {
        for row in self.rows.iter().filter(|r| !r.is_empty()) {
            let at = |v: u32| glam::Vec3::from(positions[v as usize]);
            let centre = row.iter().map(|&v| at(v)).sum::<glam::Vec3>() / row.len() as f32;
            for &v in row {
                let out = (at(v) - centre) * glam::Vec3::new(1.0, 0.0, 1.0);
                if out.length() > 0.0 {
                    normals[v as usize] = out.normalize().to_array();
                }
            }
        }
    }

    /// Multiplies the teeth's `shade` by how far the lips at `positions` let light in.
    pub fn shade(&self, positions: &[[f32; 3]], shade: &mut [f32]) {
        let Some(([upper, lower], lit_gap)) = self.lip_gap else { return };
        let gap = positions
            .get(upper as usize)
            .zip(positions.get(lower as usize))
            .map_or(lit_gap, |(a, b)| (a[1] - b[1]).max(0.0));
        let light = TEETH_SHADOW + (1.0 - TEETH_SHADOW) * crate::face::smoothstep(gap / lit_gap.max(1e-9));
        for &v in self.rows.iter().flatten() {
            if let Some(s) = shade.get_mut(v as usize) {
                *s *= light;
            }
        }
    }
}
