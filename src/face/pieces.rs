//! Pieces: a mesh's connected parts (copies of a vertex at one position count as one vertex),
//! and what each loose piece is when the file's names say nothing. The skin is the piece that
//! holds most of the skin's feature points (any piece holding one is skin too); an eyeball is a
//! nearly spherical piece at a pupil; teeth and tongue are pieces inside the mouth (above the
//! lip line the upper teeth and gums, below it the lower ones, and the tongue when a narrower
//! piece sits at the midline behind the lower row); any other loose piece (lashes, brows, hair)
//! rides the skin under it.

use super::feature_map::FeaturePointMap;
use super::nearest::VertexTree;
use super::obj::ObjMesh;
use super::parts::{LipLine, Part, Side, fp};
use crate::mpeg4::{FapuDistances, FeaturePointId};
use glam::Vec3;

/// What a piece was found to be, and by which rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PieceRole {
    /// A piece of skin (it holds skin feature points); split by landmarks like the rest.
    Skin,
    /// A piece the file's group or material names already made a part.
    Named,
    /// A nearly spherical piece at the pupil: the eyeball (or its cornea or iris).
    Eyeball(Side),
    /// A piece inside the mouth: teeth or gums, or the tongue.
    Mouth(Part),
    /// A loose piece that moves with the skin under it (lashes, brows, hair).
    Rider,
}

impl PieceRole {
    /// How the rule reads in `face-info`.
    pub fn rule(self) -> &'static str {
        match self {
            PieceRole::Skin => "a piece holding skin feature points",
            PieceRole::Named => "its group (or material)",
            PieceRole::Eyeball(_) => "a loose, nearly spherical piece at the pupil",
            PieceRole::Mouth(Part::Tongue) => "a loose piece at the midline behind the lower teeth",
            PieceRole::Mouth(_) => "a loose piece inside the mouth, above or below the lip line",
            PieceRole::Rider => "a loose piece that rides the skin under it",
        }
    }
}

/// One connected piece of a mesh and what it was found to be.
#[derive(Clone, Debug)]
pub struct FoundPiece {
    /// Its vertices (ascending).
    pub vertices: Vec<u32>,
    /// What it is.
    pub role: PieceRole,
}

/// The mesh's connected pieces, largest first; vertices in no triangle belong to none.
pub fn connected_pieces(mesh: &ObjMesh) -> Vec<Vec<u32>> {
    let n = mesh.positions.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn root(parent: &mut [u32], mut v: u32) -> u32 {
        while parent[v as usize] != v {
            let up = parent[parent[v as usize] as usize];
            parent[v as usize] = up;
            v = up;
        }
        v
    }
    let join = |parent: &mut Vec<u32>, a: u32, b: u32| {
        let (ra, rb) = (root(parent, a), root(parent, b));
        if ra != rb {
            parent[ra.max(rb) as usize] = ra.min(rb);
        }
    };
    let mut used = vec![false; n];
    for t in &mesh.triangles {
        if t.iter().any(|v| *v as usize >= n) {
            continue;
        }
        join(&mut parent, t[0], t[1]);
        join(&mut parent, t[1], t[2]);
        for v in t {
            used[*v as usize] = true;
        }
    }
    // An exporter's seams split vertices: copies at one position are one vertex.
    if let Some(welds) = super::obj::coincident_vertices(&mesh.positions) {
        for (v, w) in welds.iter().enumerate() {
            if *w as usize != v && used[v] {
                join(&mut parent, v as u32, *w);
            }
        }
    }
    let mut by_root: std::collections::BTreeMap<u32, Vec<u32>> = std::collections::BTreeMap::new();
    for v in 0..n as u32 {
        if used[v as usize] {
            let r = root(&mut parent, v);
            by_root.entry(r).or_default().push(v);
        }
    }
    let mut pieces: Vec<Vec<u32>> = by_root.into_values().collect();
    pieces.sort_by_key(|p| std::cmp::Reverse(p.len()));
    pieces
}

/// A sphere fitted to points by least squares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereFit {
    /// Its centre.
    pub centre: [f32; 3],
    /// Its radius.
    pub radius: f32,
    /// The root-mean-square distance of the points from it.
    pub rms: f32,
}

/// The sphere nearest `points` (the algebraic fit |x|^2 = 2 c.x + d, solved in f64 about the
/// points' mean), or `None` for fewer than four points or points on a plane.
pub fn fit_sphere(points: &[[f32; 3]]) -> Option<SphereFit> {
    use glam::{DMat4, DVec3, DVec4};
    if points.len() < 4 {
        return None;
    }
    let mean = points.iter().fold(DVec3::ZERO, |a, p| a + DVec3::from(p.map(f64::from))) / points.len() as f64;
    let mut ata = DMat4::ZERO;
    let mut atb = DVec4::ZERO;
    for p in points {
        let x = DVec3::from(p.map(f64::from)) - mean;
        let row = DVec4::new(2.0 * x.x, 2.0 * x.y, 2.0 * x.z, 1.0);
        ata += DMat4::from_cols(row * row.x, row * row.y, row * row.z, row * row.w);
        atb += row * x.length_squared();
    }
    if ata.determinant().abs() < 1e-18 {
        return None;
    }
    let s = ata.inverse() * atb;
    let c = s.truncate();
    let r2 = s.w + c.length_squared();
    if r2.is_nan() || r2 <= 0.0 {
        return None;
    }
    let radius = r2.sqrt();
    let rms =
        (points.iter().map(|p| ((DVec3::from(p.map(f64::from)) - mean - c).length() - radius).powi(2)).sum::<f64>()
            / points.len() as f64)
            .sqrt();
    let centre = (mean + c).to_array().map(|v| v as f32);
    Some(SphereFit { centre, radius: radius as f32, rms: rms as f32 })
}

/// Feature points that lie off the skin: pupils (on the eyeballs), the tongue's, the top of the
/// spine, the teeth's and the hair's thickness.
fn on_skin(id: FeaturePointId) -> bool {
    !matches!((id.group, id.index), (3, 5 | 6) | (6, _) | (7, _) | (9, 8..=11) | (11, 5))
}

/// What each connected piece is (see the module docs). `named` marks the vertices the file's
/// names made a part; `mouth` is the centre of the mouth on the lip line.
pub fn classify_pieces(
    mesh: &ObjMesh,
    map: &FeaturePointMap,
    fapu: &FapuDistances,
    line: &LipLine,
    mouth: [f32; 3],
    named: &[bool],
) -> Vec<FoundPiece> {
    let pieces = connected_pieces(mesh);
    let pos = |v: u32| mesh.positions[v as usize];
    let mut piece_of = vec![usize::MAX; mesh.positions.len()];
    for (k, p) in pieces.iter().enumerate() {
        for v in p {
            piece_of[*v as usize] = k;
        }
    }
    let mut skin_points = vec![0usize; pieces.len()];
    for (id, v) in &map.points {
        if let Some(&k) = piece_of.get(*v as usize).filter(|k| **k != usize::MAX && on_skin(*id)) {
            skin_points[k] += 1;
        }
    }
    let main = (0..pieces.len()).max_by_key(|k| (skin_points[*k], pieces[*k].len()));
    let pupils: Vec<(Side, [f32; 3])> = [(Side::Left, fp(3, 5)), (Side::Right, fp(3, 6))]
        .into_iter()
        .filter_map(|(side, id)| map.position(mesh, id).ok().map(|p| (side, p)))
        .collect();
    let mut roles: Vec<PieceRole> = pieces
        .iter()
        .enumerate()
        .map(|(k, piece)| {
            if Some(k) == main || skin_points[k] > 0 {
                return PieceRole::Skin;
            }
            if piece.iter().any(|v| named.get(*v as usize) == Some(&true)) {
                return PieceRole::Named;
            }
            let points: Vec<[f32; 3]> = piece.iter().map(|v| pos(*v)).collect();
            if let Some(side) = eyeball_at(&points, &pupils, fapu) {
                return PieceRole::Eyeball(side);
            }
            if let Some(part) = inside_mouth(&points, line, mouth, fapu) {
                return PieceRole::Mouth(part);
            }
            PieceRole::Rider
        })
        .collect();
    find_tongue(&pieces, &mut roles, mesh, mouth, fapu);
    pieces.into_iter().zip(roles).map(|(vertices, role)| FoundPiece { vertices, role }).collect()
}

/// The eye whose pupil a piece is the eyeball of: it fits a sphere closely (the rms within a
/// tenth of the radius), is no larger than a real eyeball (radius under 0.4 ES0), is solid in
/// all three directions (an arc of lashes fits spheres too), and lies within 0.5 ES0 of a pupil.
fn eyeball_at(points: &[[f32; 3]], pupils: &[(Side, [f32; 3])], fapu: &FapuDistances) -> Option<Side> {
    let fit = fit_sphere(points)?;
    if fit.rms > 0.1 * fit.radius || fit.radius > 0.4 * fapu.es0 {
        return None;
    }
    let (lo, hi) = bounds(points);
    if (0..3).any(|k| hi[k] - lo[k] < 0.25 * fit.radius) {
        return None;
    }
    let (side, _) = pupils.iter().min_by(|a, b| {
        Vec3::from(fit.centre).distance(Vec3::from(a.1)).total_cmp(&Vec3::from(fit.centre).distance(Vec3::from(b.1)))
    })?;
    let pupil = pupils.iter().find(|p| p.0 == *side)?.1;
    points.iter().all(|p| Vec3::from(*p).distance(Vec3::from(pupil)) < 0.5 * fapu.es0).then_some(*side)
}

/// Teeth or gums, when a piece lies in the mouth: its centre within 0.7 MW0 of the mouth's and
/// behind it, all of it within 2 MW0 (a tongue is about that long); upper above the lip line, lower below it.
fn inside_mouth(points: &[[f32; 3]], line: &LipLine, mouth: [f32; 3], fapu: &FapuDistances) -> Option<Part> {
    let c = centroid(points);
    let near = (c[0] - mouth[0]).abs() < 0.7 * fapu.mw0 && (c[1] - mouth[1]).abs() < 0.7 * fapu.mw0;
    if !near || c[2] >= mouth[2] || points.iter().any(|p| Vec3::from(*p).distance(Vec3::from(mouth)) > 2.0 * fapu.mw0) {
        return None;
    }
    Some(if c[1] >= line.y_at(c[0]) { Part::UpperTeeth } else { Part::LowerTeeth })
}

/// Among the lower pieces in the mouth, the tongue: the bulkiest one other than the widest (the
/// lower row of teeth or gums) that is narrower than it, centred at the midline and behind its
/// centre. A mouth with one lower piece has no tongue of its own (it moves as the teeth do).
fn find_tongue(pieces: &[Vec<u32>], roles: &mut [PieceRole], mesh: &ObjMesh, mouth: [f32; 3], fapu: &FapuDistances) {
    let lower: Vec<usize> = (0..pieces.len()).filter(|k| roles[*k] == PieceRole::Mouth(Part::LowerTeeth)).collect();
    let shape = |k: usize| {
        let points: Vec<[f32; 3]> = pieces[k].iter().map(|v| mesh.positions[*v as usize]).collect();
        let (lo, hi) = bounds(&points);
        (centroid(&points), [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]])
    };
    let shapes: Vec<([f32; 3], [f32; 3])> = lower.iter().map(|k| shape(*k)).collect();
    let Some(widest) = (0..lower.len()).max_by(|a, b| shapes[*a].1[0].total_cmp(&shapes[*b].1[0])) else { return };
    let (row_centre, row_size) = shapes[widest];
    let tongue = (0..lower.len())
        .filter(|i| *i != widest)
        .filter(|i| {
            let (c, size) = shapes[*i];
            size[0] < 0.9 * row_size[0] && (c[0] - mouth[0]).abs() < 0.1 * fapu.mw0 && c[2] < row_centre[2]
        })
        .max_by(|a, b| {
            let volume = |i: usize| shapes[i].1.iter().product::<f32>();
            volume(*a).total_cmp(&volume(*b))
        });
    if let Some(i) = tongue {
        roles[lower[i]] = PieceRole::Mouth(Part::Tongue);
    }
}

/// For each vertex of a rider piece, the skin vertex it rides (the nearest vertex of a skin
/// piece), as (rider, anchor) pairs.
pub fn rider_anchors(mesh: &ObjMesh, pieces: &[FoundPiece]) -> Vec<(u32, u32)> {
    let skin = pieces.iter().filter(|p| p.role == PieceRole::Skin).flat_map(|p| p.vertices.iter().copied());
    let tree = VertexTree::of(&mesh.positions, skin);
    pieces
        .iter()
        .filter(|p| p.role == PieceRole::Rider)
        .flat_map(|p| p.vertices.iter())
        .filter_map(|v| tree.nearest(mesh.positions[*v as usize]).map(|(a, _)| (*v, a)))
        .collect()
}

/// The mean of the points.
pub(super) fn centroid(points: &[[f32; 3]]) -> [f32; 3] {
    let n = points.len().max(1) as f32;
    let s = points.iter().fold([0.0f32; 3], |a, p| [a[0] + p[0], a[1] + p[1], a[2] + p[2]]);
    s.map(|c| c / n)
}

/// The least and greatest corners of the points' box.
pub(super) fn bounds(points: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    points.iter().fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
        (std::array::from_fn(|k| lo[k].min(p[k])), std::array::from_fn(|k| hi[k].max(p[k])))
    })
}

#[cfg(test)]
mod tests;
