//! The brow as one chain: how the raise FAPs of a brow (31/33/35 inner, middle, outer on the
//! left; 32/34/36 on the right) share the skin. Along the brow the three share each vertex as a
//! partition of unity (smooth hats between 4.1, 4.3 and 4.5), so raising all three by the same
//! value lifts the brow as one band, with no bump between its points and no cusp past its end;
//! across the midline the two inner raises hand over to each other. Away from the brow line the
//! weight falls off as a raised cosine, twice as far above (the forehead rises as a sheet) and
//! outwards as below (the lids).

use super::super::feature_map::FeaturePointMap;
use super::super::obj::ObjMesh;
use super::super::parts::fp;
use crate::face::smoothstep;

/// One side's brow: its three points' outward distance from the midline, height and depth.
#[derive(Clone, Copy, Debug)]
pub(super) struct BrowChain {
    midline_x: f32,
    /// +1 where the side lies at larger x.
    outward: f32,
    /// Inner, middle, outer: (outward distance, y, z).
    points: [(f32, f32, f32); 3],
}

impl BrowChain {
    /// The chain of the brow raise `fap_number` (31-36) belongs to, or `None` when the map
    /// lacks one of its points or the points are not in order from the midline outwards.
    pub(super) fn of(fap_number: u8, mesh: &ObjMesh, map: &FeaturePointMap) -> Option<BrowChain> {
        let left = fap_number % 2 == 1;
        let ids = if left { [fp(4, 1), fp(4, 3), fp(4, 5)] } else { [fp(4, 2), fp(4, 4), fp(4, 6)] };
        let midline_x = 0.5 * (map.position(mesh, fp(4, 1)).ok()?[0] + map.position(mesh, fp(4, 2)).ok()?[0]);
        let p = ids.map(|id| map.position(mesh, id).ok());
        let [Some(inner), Some(mid), Some(outer)] = p else { return None };
        let outward = (outer[0] - midline_x).signum();
        let s = |q: [f32; 3]| ((q[0] - midline_x) * outward, q[1], q[2]);
        let points = [s(inner), s(mid), s(outer)];
        let ordered = points[0].0 > 0.0 && points[1].0 > points[0].0 && points[2].0 > points[1].0;
        ordered.then_some(BrowChain { midline_x, outward, points })
    }

    /// The weight of the FAP's raise at `x`, within `radius` of the brow line.
    pub(super) fn weight(&self, fap_number: u8, x: &[f32; 3], radius: f32) -> f32 {
        let s = (x[0] - self.midline_x) * self.outward;
        let [(si, yi, zi), (sm, ym, zm), (so, yo, zo)] = self.points;
        let up_first = smoothstep((s - si) / (sm - si));
        let up_second = smoothstep((s - sm) / (so - sm));
        let share = match fap_number {
            // Inside the inner point the two inner raises hand over across the midline.
            31 | 32 if s < si => smoothstep((s + si) / (2.0 * si)),
            31 | 32 => 1.0 - up_first,
            33 | 34 => up_first - up_second,
            _ => up_second,
        };
        if share <= 0.0 {
            return 0.0;
        }
        // The brow line at s: its points joined, flat past the ends.
        let (y, z) = if s < sm {
            let t = ((s - si) / (sm - si)).clamp(0.0, 1.0);
            (yi + t * (ym - yi), zi + t * (zm - zi))
        } else {
            let t = ((s - sm) / (so - sm)).clamp(0.0, 1.0);
            (ym + t * (yo - ym), zm + t * (zo - zm))
        };
        // Past its outer end the raise reaches twice as far: the tail and the temple follow.
        let past_end = 0.5 * (s - so).max(0.0);
        let mut up = x[1] - y;
        if up > 0.0 {
            up *= 0.5;
        }
        // Depth counts half: the brow's tail wraps round the temple, away from the brow line's
        // depth, and must not be left behind (a hook at its end).
        let back = 0.5 * (x[2] - z);
        let d = (past_end * past_end + up * up + back * back).sqrt();
        if d >= radius {
            return 0.0;
        }
        share * 0.5 * (1.0 + (std::f32::consts::PI * d / radius).cos())
    }
}
