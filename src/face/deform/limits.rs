//! How far each FAP may go on one face: deformation is linear in one FAP's value, so the
//! value at which something goes wrong is exact. Lips stop at the teeth; the skin a cheek or
//! brow FAP moves never folds over itself (a fold draws as a dark crease, a scar).

use super::super::feature_map::FeaturePointMap;
use super::{Column, Part, fp};
use crate::mpeg4::fap::FAP_COUNT;
use glam::DVec3;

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

/// The share of the value at which a triangle would turn over that a cheek or brow FAP may
/// reach: short of the fold, where a triangle stands on edge and shades as a crease.
const SHORT_OF_FOLD: f32 = 0.8;

/// The FAPs whose skin is kept from folding: brows and cheeks, whose wide falloffs end against
/// the lids. Lids (they close over the eye) and lips (they press together) are meant to fold;
/// the nose's wings move a few edges, which a limit would all but freeze.
fn fold_checked(fap_number: usize) -> bool {
    matches!(fap_number, 31..=42)
}

/// How far each cheek and brow FAP may go: [`SHORT_OF_FOLD`] of the value at which the first
/// triangle it moves turns over. A triangle's normal is quadratic in one FAP's value, so its
/// dot with the rest normal, |n0|^2 + a v + b v^2, says exactly where it turns. Skin
/// triangles only: loose pieces that ride the skin (`riders`: brows, lashes) follow the skin
/// under them, and lids and lips fold by design.
pub(super) fn fold_limits(
    rest: &[[f32; 3]],
    triangles: &[[u32; 3]],
    parts: &[Part],
    columns: &[Column],
    riders: &[u32],
) -> Vec<(f32, f32)> {
    let mut limits = vec![(f32::NEG_INFINITY, f32::INFINITY); FAP_COUNT];
    let mut rides = vec![false; rest.len()];
    for v in riders {
        if let Some(r) = rides.get_mut(*v as usize) {
            *r = true;
        }
    }
    let mut weight = vec![0.0f32; rest.len()];
    let at = |v: u32| rest.get(v as usize).map(|p| DVec3::from(p.map(f64::from)));
    for c in columns.iter().filter(|c| fold_checked(c.fap + 1)) {
        for &(v, w) in &c.vertices {
            if let Some(slot) = weight.get_mut(v as usize) {
                *slot = w;
            }
        }
        let step = DVec3::from(c.step.map(f64::from));
        let moved = |v: u32| f64::from(weight.get(v as usize).copied().unwrap_or(0.0));
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for t in triangles {
            let (w0, w1, w2) = (moved(t[0]), moved(t[1]), moved(t[2]));
            let skin = |v: &u32| {
                parts.get(*v as usize) == Some(&Part::Skin) && !rides.get(*v as usize).copied().unwrap_or(true)
            };
            if (w0 == w1 && w1 == w2) || !t.iter().all(skin) {
                continue; // moved as one (it turns nowhere), or not the skin's own
            }
            let (Some(p0), Some(p1), Some(p2)) = (at(t[0]), at(t[1]), at(t[2])) else { continue };
            let (e1, e2) = (p1 - p0, p2 - p0);
            let (d1, d2) = (step * (w1 - w0), step * (w2 - w0));
            let n0 = e1.cross(e2);
            let (c0, a, b) = (n0.dot(n0), n0.dot(e1.cross(d2)) + n0.dot(d1.cross(e2)), n0.dot(d1.cross(d2)));
            if c0 <= 0.0 {
                continue; // a degenerate triangle has no side to turn
            }
            // The roots of c0 + a v + b v^2 = 0 nearest zero on each side.
            let roots: Vec<f64> = if b.abs() < 1e-12 * c0 {
                if a == 0.0 { Vec::new() } else { vec![-c0 / a] }
            } else {
                let disc = a * a - 4.0 * b * c0;
                if disc < 0.0 {
                    Vec::new()
                } else {
                    vec![(-a + disc.sqrt()) / (2.0 * b), (-a - disc.sqrt()) / (2.0 * b)]
                }
            };
            for r in roots {
                if r > 0.0 {
                    hi = hi.min(r);
                } else if r < 0.0 {
                    lo = lo.max(r);
                }
            }
        }
        let share = f64::from(SHORT_OF_FOLD);
        limits[c.fap] = ((lo * share) as f32, (hi * share) as f32);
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
