//! Similarity fits: the scale, rotation and translation that best carry one set of points onto
//! another (Horn's quaternion solution), and onto a mesh whose vertices do not correspond by
//! number (iterated closest points from each of the 24 quarter-turn orientations), so a map
//! made on a head in centimetres, y-up, finds its points on the same head re-exported in
//! metres, z-up.

use glam::{DMat3, DQuat, DVec3};

use super::nearest::VertexTree;

/// x -> scale * rotation * x + translation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    /// Uniform scale.
    pub scale: f64,
    /// Rotation.
    pub rotation: DQuat,
    /// Translation (after scaling and turning).
    pub translation: DVec3,
}

impl Similarity {
    /// The identity.
    pub const IDENTITY: Similarity = Similarity { scale: 1.0, rotation: DQuat::IDENTITY, translation: DVec3::ZERO };

    /// `p` carried by it.
    pub fn apply(&self, p: [f32; 3]) -> [f32; 3] {
        let q = self.rotation * DVec3::from(p.map(f64::from)) * self.scale + self.translation;
        q.to_array().map(|c| c as f32)
    }

    /// The rotation's angle (degrees) and axis, for a note.
    pub fn turn_degrees(&self) -> (f64, DVec3) {
        let (axis, angle) = self.rotation.to_axis_angle();
        (angle.to_degrees(), axis)
    }
}

/// The similarity carrying `from[i]` onto `to[i]` with the least squared error, or `None` for
/// fewer than three pairs or points all at one place.
pub fn fit_pairs(from: &[DVec3], to: &[DVec3]) -> Option<Similarity> {
    let n = from.len().min(to.len());
    if n < 3 {
        return None;
    }
    let (ca, cb) = (from[..n].iter().sum::<DVec3>() / n as f64, to[..n].iter().sum::<DVec3>() / n as f64);
    let mut m = [[0.0f64; 3]; 3];
    let mut spread = 0.0;
    for (a, b) in from[..n].iter().zip(&to[..n]) {
        let (a, b) = (*a - ca, *b - cb);
        spread += a.length_squared();
        for (i, ai) in a.to_array().into_iter().enumerate() {
            for (j, bj) in b.to_array().into_iter().enumerate() {
                m[i][j] += ai * bj;
            }
        }
    }
    if spread <= 1e-24 {
        return None;
    }
    // Horn (1987): the rotation is the eigenvector of the largest eigenvalue of this matrix.
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = m;
    let k = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let q = top_eigenvector(k);
    let rotation = DQuat::from_xyzw(q[1], q[2], q[3], q[0]).normalize();
    let turned: f64 = from[..n].iter().zip(&to[..n]).map(|(a, b)| (rotation * (*a - ca)).dot(*b - cb)).sum();
    let scale = turned / spread;
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    Some(Similarity { scale, rotation, translation: cb - rotation * ca * scale })
}

/// The eigenvector of a symmetric 4x4 matrix's largest eigenvalue.
fn top_eigenvector(a: [[f64; 4]; 4]) -> [f64; 4] {
    let (values, v) = jacobi(a);
    let top = (0..4).max_by(|i, j| values[*i].total_cmp(&values[*j])).unwrap_or(0);
    [v[0][top], v[1][top], v[2][top], v[3][top]]
}

/// Eigenvalues and eigenvectors (the columns) of a symmetric matrix, by cyclic Jacobi rotations.
fn jacobi<const N: usize>(mut a: [[f64; N]; N]) -> ([f64; N], [[f64; N]; N]) {
    let mut v = [[0.0f64; N]; N];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _ in 0..50 {
        let off: f64 = (0..N)
            .flat_map(|i| (0..N).filter(move |j| *j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j].powi(2))
            .sum();
        if off < 1e-30 {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = if theta == 0.0 { 1.0 } else { theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt()) };
                let (c, s) = (1.0 / (t * t + 1.0).sqrt(), t / (t * t + 1.0).sqrt());
                for row in a.iter_mut() {
                    let (kp, kq) = (row[p], row[q]);
                    row[p] = c * kp - s * kq;
                    row[q] = s * kp + c * kq;
                }
                let (row_p, row_q) = (a[p], a[q]);
                for k in 0..N {
                    a[p][k] = c * row_p[k] - s * row_q[k];
                    a[q][k] = s * row_p[k] + c * row_q[k];
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    (std::array::from_fn(|i| a[i][i]), v)
}

/// Closest-point rounds from one start at most (each pairs every point and refits).
const MAX_ROUNDS: usize = 200;

/// The 48 matrices that take the axes to axes (signed permutations).
fn signed_permutations() -> Vec<DMat3> {
    let mut out = Vec::new();
    for perm in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
        for signs in 0..8 {
            let col = |k: usize| {
                let mut c = [0.0; 3];
                c[perm[k]] = if signs & (1 << k) == 0 { 1.0 } else { -1.0 };
                DVec3::from(c)
            };
            out.push(DMat3::from_cols(col(0), col(1), col(2)));
        }
    }
    out
}

/// The 24 rotations among them.
fn quarter_turns() -> Vec<DQuat> {
    signed_permutations().into_iter().filter(|m| m.determinant() > 0.0).map(|m| DQuat::from_mat3(&m)).collect()
}

/// A surface's own frame: its area-weighted centre, principal axes and the spread along each
/// (square roots of the second moments). Computed from triangles, so a re-export that splits
/// vertices at seams or renumbers them has the same frame, carried by whatever similarity moved
/// it; a saved map records it so the map can be laid on such a copy.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SurfaceFrame {
    /// Area-weighted centre.
    pub centre: [f64; 3],
    /// Principal axes (unit rows), largest spread first.
    pub axes: [[f64; 3]; 3],
    /// The spread along each axis.
    pub spread: [f64; 3],
}

/// The frame of the surface `triangles` make of `positions`, or `None` for one with no area.
pub fn surface_frame(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Option<SurfaceFrame> {
    let at = |v: u32| positions.get(v as usize).map(|p| DVec3::from(p.map(f64::from)));
    let (mut area, mut first) = (0.0f64, DVec3::ZERO);
    let mut second = DMat3::ZERO;
    for t in triangles {
        let (Some(a), Some(b), Some(c)) = (at(t[0]), at(t[1]), at(t[2])) else { continue };
        let w = 0.5 * (b - a).cross(c - a).length();
        let s = a + b + c;
        area += w;
        first += w * s / 3.0;
        // The exact second moment of a triangle: area / 12 (sum of v v^T + s s^T).
        let outer = |v: DVec3| DMat3::from_cols(v * v.x, v * v.y, v * v.z);
        second += (outer(a) + outer(b) + outer(c) + outer(s)) * (w / 12.0);
    }
    if area <= 0.0 || !area.is_finite() {
        return None;
    }
    let centre = first / area;
    let cov = second * (1.0 / area) - DMat3::from_cols(centre * centre.x, centre * centre.y, centre * centre.z);
    let c = cov.to_cols_array_2d();
    let (values, vectors) =
        jacobi([[c[0][0], c[1][0], c[2][0]], [c[0][1], c[1][1], c[2][1]], [c[0][2], c[1][2], c[2][2]]]);
    let mut order = [0usize, 1, 2];
    order.sort_by(|a, b| values[*b].total_cmp(&values[*a]));
    let axes = order.map(|k| [vectors[0][k], vectors[1][k], vectors[2][k]]);
    let spread = order.map(|k| values[k].max(0.0).sqrt());
    Some(SurfaceFrame { centre: centre.to_array(), axes, spread })
}

/// Starts for [`fit_to_mesh`] from a surface's frame on the mesh a map was made on (`old`) and
/// on this one (`new`): each way of pairing the axes (with signs) that is a rotation.
pub fn starts_from_frames(old: &SurfaceFrame, new: &SurfaceFrame) -> Vec<Similarity> {
    let size = |f: &SurfaceFrame| f.spread.iter().map(|s| s * s).sum::<f64>().sqrt();
    let scale = size(new) / size(old).max(1e-300);
    let rows = |f: &SurfaceFrame| DMat3::from_cols_array_2d(&f.axes).transpose();
    let (a_old, a_new) = (rows(old), rows(new));
    signed_permutations()
        .into_iter()
        .map(|pairing| a_new.transpose() * pairing * a_old)
        .filter(|r| r.determinant() > 0.0)
        .map(|r| {
            // Old frame coordinates -> (paired, signed) new frame coordinates -> mesh.
            let rotation = DQuat::from_mat3(&r).normalize();
            let translation = DVec3::from(new.centre) - rotation * DVec3::from(old.centre) * scale;
            Similarity { scale, rotation, translation }
        })
        .collect()
}

/// Starts for [`fit_to_mesh`] when no frame was recorded: each quarter turn, scaled and moved
/// so the points' box matches the mesh's.
pub fn starts_from_bounds(points: &[[f32; 3]], mesh_bounds: ([f32; 3], [f32; 3])) -> Vec<Similarity> {
    let (lo, hi) = (DVec3::from(mesh_bounds.0.map(f64::from)), DVec3::from(mesh_bounds.1.map(f64::from)));
    let (plo, phi) = points
        .iter()
        .map(|p| DVec3::from(p.map(f64::from)))
        .fold((DVec3::MAX, DVec3::MIN), |(a, b), p| (a.min(p), b.max(p)));
    let scale = (hi - lo).length() / (phi - plo).length().max(1e-30);
    quarter_turns()
        .into_iter()
        .map(|rotation| Similarity {
            scale,
            rotation,
            translation: 0.5 * (lo + hi) - rotation * (0.5 * (plo + phi)) * scale,
        })
        .collect()
}

/// The similarity that lays `points` on the mesh `tree` holds, and the median distance left
/// (mesh units): from each start, closest points are paired (the worst fifth left out) and the
/// similarity refitted until it settles; the best fit wins.
pub fn fit_to_mesh(points: &[[f32; 3]], tree: &VertexTree, starts: &[Similarity]) -> Option<(Similarity, f64)> {
    let from: Vec<DVec3> = points.iter().map(|p| DVec3::from(p.map(f64::from))).collect();
    if from.len() < 3 {
        return None;
    }
    let (plo, phi) = from.iter().fold((DVec3::MAX, DVec3::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
    let reach = (phi - plo).length().max(1e-30);
    let mut best: Option<(Similarity, f64)> = None;
    for start in starts {
        let mut s = *start;
        for _ in 0..MAX_ROUNDS {
            let mut pairs: Vec<(f64, DVec3, DVec3)> = Vec::with_capacity(from.len());
            for p in &from {
                let q = s.rotation * *p * s.scale + s.translation;
                let (_, at) = tree.nearest_vertex(q.to_array().map(|c| c as f32))?;
                let at = DVec3::from(at.map(f64::from));
                pairs.push(((at - q).length(), *p, at));
            }
            // The worst fifth (points the mesh lost, or far from the surface for now) sit out.
            pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
            pairs.truncate((pairs.len() * 4).div_ceil(5).max(3));
            let (a, b): (Vec<DVec3>, Vec<DVec3>) = pairs.iter().map(|(_, a, b)| (*a, *b)).unzip();
            let Some(next) = fit_pairs(&a, &b) else { break };
            let change = (next.scale / s.scale - 1.0).abs()
                + next.rotation.angle_between(s.rotation)
                + (next.translation - s.translation).length() / (s.scale * reach).max(1e-30);
            s = next;
            if change < 1e-9 {
                break;
            }
        }
        // The median after the last refit.
        let mut gaps: Vec<f64> = from
            .iter()
            .filter_map(|p| tree.nearest((s.rotation * *p * s.scale + s.translation).to_array().map(|c| c as f32)))
            .map(|(_, d)| f64::from(d))
            .collect();
        gaps.sort_by(f64::total_cmp);
        let Some(&median) = gaps.get(gaps.len() / 2) else { continue };
        if best.as_ref().is_none_or(|b| median < b.1) {
            best = Some((s, median));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_give_back_the_similarity_that_made_them() {
        let from: Vec<DVec3> =
            (0..20).map(|k| DVec3::new((k as f64).sin(), (k as f64 * 0.7).cos(), k as f64 * 0.1)).collect();
        let made = Similarity {
            scale: 0.01,
            rotation: DQuat::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 1.9),
            translation: DVec3::new(3.0, -1.0, 0.25),
        };
        let to: Vec<DVec3> = from.iter().map(|p| made.rotation * *p * made.scale + made.translation).collect();
        let fit = fit_pairs(&from, &to).unwrap();
        assert!((fit.scale - made.scale).abs() < 1e-12, "{fit:?}");
        assert!(fit.rotation.angle_between(made.rotation) < 1e-9);
        assert!((fit.translation - made.translation).length() < 1e-9);
        assert!(fit_pairs(&from[..2], &to[..2]).is_none());
        assert!(fit_pairs(&[DVec3::ONE; 5], &to[..5]).is_none(), "points at one place fix no rotation");
    }

    #[test]
    fn a_surface_frame_ignores_split_vertices_and_moves_with_its_surface() {
        // A box-like surface of distinct spreads: a 4 x 2 x 1 cuboid's twelve triangles.
        let c = |i: u32| {
            [if i & 1 == 0 { 0.0 } else { 4.0 }, if i & 2 == 0 { 0.0 } else { 2.0 }, if i & 4 == 0 { 0.0 } else { 1.0 }]
        };
        let positions: Vec<[f32; 3]> = (0..8).map(c).collect();
        let quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]];
        let triangles: Vec<[u32; 3]> = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        let frame = surface_frame(&positions, &triangles).unwrap();
        assert!(DVec3::from(frame.centre).distance(DVec3::new(2.0, 1.0, 0.5)) < 1e-9, "{frame:?}");
        assert!(
            frame.axes[0][0].abs() > 0.999 && frame.spread[0] > frame.spread[1] && frame.spread[1] > frame.spread[2]
        );
        // Every triangle with vertices of its own (an exporter's split): the same frame.
        let split: Vec<[f32; 3]> = triangles.iter().flat_map(|t| t.map(|v| positions[v as usize])).collect();
        let own: Vec<[u32; 3]> = (0..triangles.len() as u32).map(|k| [3 * k, 3 * k + 1, 3 * k + 2]).collect();
        let again = surface_frame(&split, &own).unwrap();
        assert!(
            (0..3).all(|k| (again.spread[k] - frame.spread[k]).abs() < 1e-9
                && (again.centre[k] - frame.centre[k]).abs() < 1e-9)
        );
        // Scaled and turned, the frame's starts include the similarity that did it.
        let made =
            Similarity { scale: 0.01, rotation: DQuat::from_rotation_y(0.3), translation: DVec3::new(1.0, 2.0, 3.0) };
        let moved: Vec<[f32; 3]> = positions.iter().map(|p| made.apply(*p)).collect();
        let other = surface_frame(&moved, &triangles).unwrap();
        let starts = starts_from_frames(&frame, &other);
        // (Within what f32 positions hold.)
        let near = |s: &Similarity| {
            s.rotation.angle_between(made.rotation) < 1e-4
                && (s.scale / 0.01 - 1.0).abs() < 1e-5
                && s.translation.distance(made.translation) < 1e-5
        };
        assert!(starts.iter().any(near), "{starts:?}");
    }

    #[test]
    fn there_are_24_quarter_turns_and_all_differ() {
        let turns = quarter_turns();
        assert_eq!(turns.len(), 24);
        for (i, a) in turns.iter().enumerate() {
            assert!(turns[i + 1..].iter().all(|b| a.angle_between(*b) > 0.1));
        }
    }
}
