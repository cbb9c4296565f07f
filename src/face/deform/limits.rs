//! How far each FAP may go on one face: deformation is linear in one FAP's value, so the
//! value at which something goes wrong is exact. Lips stop at the teeth; the skin a cheek or
//! brow FAP moves never folds over itself (a fold draws as a dark crease, a scar).

use super::super::feature_map::FeaturePointMap;
use super::{Column, Part, fp};
use crate::mpeg4::fap::FAP_COUNT;

/// How far each FAP may go before it pushes an inner lip (2.2, 2.3) through the front of its
/// row of teeth: deformation is linear in one FAP's value, so the value at which the lip's
/// depth meets the teeth's (less a tenth of the neutral gap) is exact. Faces without teeth or
/// without the lip points get no limits.
pub(super) fn teeth_limits(
    rest: &[[f32; 3]],
    parts: &[Part],
    map: &FeaturePointMap,
    columns: &[Column],
) -> Vec<(f32, f32)> {
    let mut limits = vec![(f32::NEG_INFINITY, f32::INFINITY); FAP_COUNT];
    let front =
        |part: Part| (0..rest.len()).filter(|v| parts[*v] == part).max_by(|a, b| rest[*a][2].total_cmp(&rest[*b][2]));
    for (lip, teeth) in [(fp(2, 2), Part::UpperTeeth), (fp(2, 3), Part::LowerTeeth)] {
        let (Some(&lip), Some(teeth)) = (map.points.get(&lip), front(teeth)) else { continue };
        let Some(lip_rest) = rest.get(lip as usize) else { continue };
        let gap = lip_rest[2] - rest[teeth][2];
        if gap <= 0.0 {
            continue;
        }
        let allowed = 0.9 * gap;
        let mut relative = [0.0f32; FAP_COUNT];
        for c in columns {
            let weight = |i: u32| c.vertices.iter().find(|(v, _)| *v == i).map_or(0.0, |(_, w)| *w);
            relative[c.fap] += c.step[2] * (weight(lip) - weight(teeth as u32));
        }
        for (limit, r) in limits.iter_mut().zip(relative) {
            if r > 0.0 {
                limit.0 = limit.0.max(-allowed / r);
            } else if r < 0.0 {
                limit.1 = limit.1.min(allowed / -r);
            }
        }
    }
    limits
}

/// The share of its length along its rest direction that every edge keeps under a skin FAP
/// (a bunching short of a fold).
const KEPT_LENGTH: f32 = 0.25;

/// The FAPs whose skin is kept from folding: brows and cheeks, whose wide falloffs end against
/// the lids. Lids (they close over the eye) and lips (they press together) are meant to fold;
/// the nose's wings move a few edges, which a limit would all but freeze.
fn fold_checked(fap_number: usize) -> bool {
    matches!(fap_number, 31..=42)
}

/// How far each skin FAP may go before an edge it moves shrinks along its rest direction to
/// [`KEPT_LENGTH`] of its length: past that the triangles fold over.
pub(super) fn fold_limits(rest: &[[f32; 3]], triangles: &[[u32; 3]], columns: &[Column]) -> Vec<(f32, f32)> {
    let mut limits = vec![(f32::NEG_INFINITY, f32::INFINITY); FAP_COUNT];
    let mut edges: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let mut weight = vec![0.0f32; rest.len()];
    for c in columns.iter().filter(|c| fold_checked(c.fap + 1)) {
        for &(v, w) in &c.vertices {
            if let Some(slot) = weight.get_mut(v as usize) {
                *slot = w;
            }
        }
        let limit = &mut limits[c.fap];
        for &(a, b) in &edges {
            let (Some(&wa), Some(&wb), Some(pa), Some(pb)) =
                (weight.get(a as usize), weight.get(b as usize), rest.get(a as usize), rest.get(b as usize))
            else {
                continue;
            };
            if wa == wb {
                continue;
            }
            let e = [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]];
            let length2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
            // The edge's change per FAP unit, along the edge.
            let along = (wb - wa) * (c.step[0] * e[0] + c.step[1] * e[1] + c.step[2] * e[2]);
            let room = (1.0 - KEPT_LENGTH) * length2;
            if along < 0.0 {
                limit.1 = limit.1.min(room / -along);
            } else if along > 0.0 {
                limit.0 = limit.0.max(-room / along);
            }
        }
        for &(v, _) in &c.vertices {
            if let Some(slot) = weight.get_mut(v as usize) {
                *slot = 0.0;
            }
        }
    }
    limits
}

/// Both limits at once: the narrower range of each FAP.
pub(super) fn combined(a: Vec<(f32, f32)>, b: Vec<(f32, f32)>) -> Vec<(f32, f32)> {
    a.into_iter().zip(b).map(|(x, y)| (x.0.max(y.0), x.1.min(y.1))).collect()
}
