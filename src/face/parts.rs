//! Parts: every vertex of a face belongs to one. Eyeballs, teeth and tongue come from the mesh's
//! groups or materials (names containing eye+l/r, teeth/tooth+upper/lower, tongue), else from
//! its loose pieces (`pieces`); loose pieces of no part take the part of the skin they ride. Skin vertices are split
//! by the face's landmarks: the upper and lower lips are the skin within 0.6 MW0 of the mouth
//! centre, above and below the lip line (the height of the inner lip corners 2.4/2.5); the jaw is
//! the skin below the lip line and in front of the ears; eyelids are the skin within 0.3 ES0 of
//! each pupil, above or below it. Each feature point lies on a part (`feature_point_part`): the
//! pupils on their eyeballs, the tongue's and the teeth's on theirs, the rest on the skin.

use super::feature_map::{FaceError, FeaturePointMap};
use super::obj::ObjMesh;
use super::pieces::{FoundPiece, PieceRole, classify_pieces, rider_anchors};
use crate::mpeg4::{FapuDistances, FeaturePointId};
use glam::Vec3;

/// Eyelids are the skin within this many ES0 of the pupil.
pub(super) const LID_RADIUS: f32 = 0.3;

/// What a vertex belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Part {
    /// Skin not in another part.
    Skin,
    /// Upper lip skin.
    UpperLip,
    /// Lower lip skin.
    LowerLip,
    /// Skin of the jaw and chin.
    Jaw,
    /// Upper eyelid, face's left / right.
    UpperLid(Side),
    /// Lower eyelid.
    LowerLid(Side),
    /// Eyeball.
    Eye(Side),
    /// Upper teeth.
    UpperTeeth,
    /// Lower teeth.
    LowerTeeth,
    /// Tongue.
    Tongue,
}

impl Part {
    /// The part's name in map files (see `feature_map::PART_NAMES`).
    pub fn name(self) -> &'static str {
        match self {
            Part::Skin => "skin",
            Part::UpperLip => "upper_lip",
            Part::LowerLip => "lower_lip",
            Part::Jaw => "jaw",
            Part::UpperLid(Side::Left) => "upper_lid_left",
            Part::UpperLid(Side::Right) => "upper_lid_right",
            Part::LowerLid(Side::Left) => "lower_lid_left",
            Part::LowerLid(Side::Right) => "lower_lid_right",
            Part::Eye(Side::Left) => "eye_left",
            Part::Eye(Side::Right) => "eye_right",
            Part::UpperTeeth => "upper_teeth",
            Part::LowerTeeth => "lower_teeth",
            Part::Tongue => "tongue",
        }
    }

    /// The part of a map-file name.
    pub fn from_name(name: &str) -> Option<Part> {
        use Side::{Left, Right};
        [
            Part::Skin,
            Part::UpperLip,
            Part::LowerLip,
            Part::Jaw,
            Part::UpperLid(Left),
            Part::UpperLid(Right),
            Part::LowerLid(Left),
            Part::LowerLid(Right),
            Part::Eye(Left),
            Part::Eye(Right),
            Part::UpperTeeth,
            Part::LowerTeeth,
            Part::Tongue,
        ]
        .into_iter()
        .find(|p| p.name() == name)
    }

    /// Whether the part is skin (any of it: lips, jaw, lids).
    pub fn is_skin(self) -> bool {
        matches!(self, Part::Skin | Part::UpperLip | Part::LowerLip | Part::Jaw | Part::UpperLid(_) | Part::LowerLid(_))
    }

    /// The part in words ("the tongue"), for messages.
    pub fn said(self) -> &'static str {
        match self {
            Part::Skin => "the skin",
            Part::UpperLip => "the upper lip",
            Part::LowerLip => "the lower lip",
            Part::Jaw => "the jaw",
            Part::UpperLid(Side::Left) => "the left upper lid",
            Part::UpperLid(Side::Right) => "the right upper lid",
            Part::LowerLid(Side::Left) => "the left lower lid",
            Part::LowerLid(Side::Right) => "the right lower lid",
            Part::Eye(Side::Left) => "the left eyeball",
            Part::Eye(Side::Right) => "the right eyeball",
            Part::UpperTeeth => "the upper teeth",
            Part::LowerTeeth => "the lower teeth",
            Part::Tongue => "the tongue",
        }
    }
}

/// Where a feature point lies on a face.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointPart {
    /// On this part: the pupils on their eyeballs, the tongue's points on the tongue, the
    /// teeth's on their row.
    On(Part),
    /// On the skin (any skin part: lips, jaw, lids).
    Skin,
    /// Anywhere: the top of the spine is inside the head, the hair's thickness above it.
    Anywhere,
}

impl PointPart {
    /// Whether a vertex of `part` is where the point may lie.
    pub fn admits(self, part: Part) -> bool {
        match self {
            PointPart::On(own) => part == own,
            PointPart::Skin => part.is_skin(),
            PointPart::Anywhere => true,
        }
    }

    /// The part in words ("the tongue", "the skin").
    pub fn said(self) -> &'static str {
        match self {
            PointPart::On(own) => own.said(),
            PointPart::Skin => "the skin",
            PointPart::Anywhere => "the mesh",
        }
    }
}

/// The part feature point `id` lies on (see [`PointPart`]).
pub fn feature_point_part(id: FeaturePointId) -> PointPart {
    match (id.group, id.index) {
        (3, 5) => PointPart::On(Part::Eye(Side::Left)),
        (3, 6) => PointPart::On(Part::Eye(Side::Right)),
        (6, _) => PointPart::On(Part::Tongue),
        (9, 8 | 10) => PointPart::On(Part::UpperTeeth),
        (9, 9 | 11) => PointPart::On(Part::LowerTeeth),
        (7, _) | (11, 5) => PointPart::Anywhere,
        _ => PointPart::Skin,
    }
}

/// The face's own left or right.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// +x.
    Left,
    /// -x.
    Right,
}

pub(super) fn fp(g: u8, i: u8) -> FeaturePointId {
    FeaturePointId { group: g, index: i }
}

/// The line between the lips: at each x, halfway between the inner upper and inner lower lip
/// contours (through the corners 2.4/2.5, the midpoints 2.6-2.9 and the middle 2.2/2.3), flat
/// beyond the corners. Real lips are not level (the middle sits lower than the corners), so one
/// height for the whole mouth would put the upper lip's middle on the wrong side.
#[derive(Clone, Debug)]
pub struct LipLine {
    points: Vec<(f32, f32)>,
}

impl LipLine {
    /// The line of `mesh` at rest, from the inner lip feature points of `map`.
    pub fn new(mesh: &ObjMesh, map: &FeaturePointMap) -> Result<LipLine, FaceError> {
        let p = |id| map.position(mesh, id);
        let mid = |a: [f32; 3], b: [f32; 3]| (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]));
        let mut points = vec![
            (p(fp(2, 5))?[0], p(fp(2, 5))?[1]),
            (p(fp(2, 4))?[0], p(fp(2, 4))?[1]),
            mid(p(fp(2, 2))?, p(fp(2, 3))?),
        ];
        for (upper, lower) in [(fp(2, 6), fp(2, 8)), (fp(2, 7), fp(2, 9))] {
            if let (Ok(a), Ok(b)) = (p(upper), p(lower)) {
                points.push(mid(a, b));
            }
        }
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(LipLine { points })
    }

    /// The line's height at `x`.
    pub fn y_at(&self, x: f32) -> f32 {
        let (Some(first), Some(last)) = (self.points.first(), self.points.last()) else { return 0.0 };
        if x <= first.0 {
            return first.1;
        }
        if x >= last.0 {
            return last.1;
        }
        let i = self.points.partition_point(|p| p.0 < x).max(1);
        let ((x0, y0), (x1, y1)) = (self.points[i - 1], self.points[i]);
        y0 + (x - x0) / (x1 - x0).max(1e-9) * (y1 - y0)
    }
}

/// The rigid part a group's name (or material's) says it is: eyes (eye, eyeball, sclera, iris,
/// cornea, pupil, but not lashes, brows or lids; `_r`, `.r`, `right` for the face's right, else
/// its left), teeth (upper unless
/// the name says lower or bottom) and the tongue. Other groups are skin, split by landmarks.
/// The name's first word that names a side decides it (a group's name comes before its
/// material's: "eye_r iris_mat").
pub fn group_part(name: &str) -> Option<Part> {
    let n = name.to_ascii_lowercase();
    let says = |word: &str, letter: char, full: &str| {
        word.contains(full)
            || word == letter.to_string()
            || ['_', '.', '-'].iter().any(|sep| word.ends_with(&format!("{sep}{letter}")))
            || word.contains(&format!("_{letter}_"))
    };
    let right = n
        .split_whitespace()
        .find_map(|w| if says(w, 'r', "right") { Some(true) } else { says(w, 'l', "left").then_some(false) })
        .unwrap_or(false);
    let side = if right { Side::Right } else { Side::Left };
    let near_the_eye = ["lash", "brow", "lid"].iter().any(|w| n.contains(w));
    if ["eye", "sclera", "iris", "cornea", "pupil"].iter().any(|w| n.contains(w)) && !near_the_eye {
        Some(Part::Eye(side))
    } else if n.contains("teeth") || n.contains("tooth") {
        Some(if n.contains("low") || n.contains("bottom") { Part::LowerTeeth } else { Part::UpperTeeth })
    } else if n.contains("tongue") {
        Some(Part::Tongue)
    } else {
        None
    }
}

/// The parts of a face: each vertex's, and the mesh's pieces with what each was found to be.
#[derive(Clone, Debug)]
pub struct FoundParts {
    /// The part of every vertex.
    pub parts: Vec<Part>,
    /// The mesh's connected pieces and their roles.
    pub pieces: Vec<FoundPiece>,
    /// (vertex, the skin vertex it rides) for the vertices of loose pieces that ride the skin.
    pub riders: Vec<(u32, u32)>,
}

/// The part of every vertex (see the module docs, and `pieces` for loose pieces).
pub fn derive_parts(mesh: &ObjMesh, map: &FeaturePointMap, fapu: &FapuDistances) -> Result<FoundParts, FaceError> {
    let mut parts = vec![Part::Skin; mesh.positions.len()];
    let mut named = vec![false; mesh.positions.len()];
    for g in &mesh.groups {
        if let Some(part) = group_part(&g.name) {
            for v in mesh.group_vertices(&g.name) {
                if let Some(slot) = parts.get_mut(v as usize) {
                    *slot = part;
                    named[v as usize] = true;
                }
            }
        }
    }
    let p = |id| map.position(mesh, id);
    let (corner_l, corner_r) = (p(fp(2, 4))?, p(fp(2, 5))?);
    let line = LipLine::new(mesh, map)?;
    let mouth_x = 0.5 * (corner_l[0] + corner_r[0]);
    let mouth = [mouth_x, line.y_at(mouth_x), 0.5 * (corner_l[2] + corner_r[2])];
    let pieces = classify_pieces(mesh, map, fapu, &line, mouth, &named);
    let mut rides = vec![false; mesh.positions.len()];
    for piece in &pieces {
        let part = match piece.role {
            PieceRole::Eyeball(side) => Part::Eye(side),
            PieceRole::Mouth(part) => part,
            PieceRole::Rider => {
                piece.vertices.iter().for_each(|v| rides[*v as usize] = true);
                continue;
            }
            PieceRole::Skin | PieceRole::Named => continue,
        };
        piece.vertices.iter().for_each(|v| parts[*v as usize] = part);
    }
    let chin = p(fp(2, 1))?;
    let ear_z =
        [fp(10, 1), fp(10, 2)].iter().filter_map(|id| p(*id).ok()).map(|e| e[2]).fold(f32::NEG_INFINITY, f32::max);
    let ear_z = if ear_z.is_finite() { ear_z } else { mouth[2] - fapu.mw0 * 2.0 };
    let pupils = [(Side::Left, p(fp(3, 5))?), (Side::Right, p(fp(3, 6))?)];
    for (v, part) in parts.iter_mut().enumerate() {
        if *part != Part::Skin || rides[v] {
            continue;
        }
        let x = mesh.positions[v];
        let lip_y = line.y_at(x[0]);
        if Vec3::from(x).distance(Vec3::from(mouth)) < 0.6 * fapu.mw0 && x[1] > chin[1] {
            *part = if x[1] >= lip_y { Part::UpperLip } else { Part::LowerLip };
            continue;
        }
        if x[1] < lip_y && x[2] > ear_z && x[1] > chin[1] - fapu.mns0 * 3.0 {
            *part = Part::Jaw;
            continue;
        }
        for (side, pupil) in pupils {
            if Vec3::from(x).distance(Vec3::from(pupil)) < LID_RADIUS * fapu.es0 {
                *part = if x[1] >= pupil[1] { Part::UpperLid(side) } else { Part::LowerLid(side) };
            }
        }
    }
    settle_lip_seam(mesh, &line, fapu, &mut parts);
    // A rider is whatever the skin under it is (a lash is lid, a brow is skin).
    let riders = rider_anchors(mesh, &pieces);
    for (v, anchor) in &riders {
        parts[*v as usize] = parts[*anchor as usize];
    }
    // Parts the map lists explicitly win over the derived ones.
    for (name, vertices) in &map.parts {
        let Some(part) = Part::from_name(name) else { continue };
        for v in vertices {
            if let Some(slot) = parts.get_mut(*v as usize) {
                *slot = part;
            }
        }
    }
    Ok(FoundParts { parts, pieces, riders })
}

/// Lips roll inward, so a vertex of the lower lip's inner surface can sit a hair above the lip
/// line (and one of the upper lip below it). Near the line, a lip vertex takes the side most of
/// its lip neighbours are on, so the cut where the mouth opens follows the mesh's own seam
/// instead of splitting a lip (which shows as a spike when the jaw drops).
fn settle_lip_seam(mesh: &ObjMesh, line: &LipLine, fapu: &FapuDistances, parts: &mut [Part]) {
    let band = 0.1 * fapu.mns0;
    let near: Vec<usize> = (0..parts.len())
        .filter(|&v| {
            matches!(parts[v], Part::UpperLip | Part::LowerLip)
                && mesh.positions.get(v).is_some_and(|x| (x[1] - line.y_at(x[0])).abs() < band)
        })
        .collect();
    if near.is_empty() {
        return;
    }
    let mut neighbours: std::collections::HashMap<usize, Vec<usize>> = near.iter().map(|v| (*v, Vec::new())).collect();
    for t in &mesh.triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (a, b) = (a as usize, b as usize);
            if let Some(n) = neighbours.get_mut(&a) {
                n.push(b);
            }
            if let Some(n) = neighbours.get_mut(&b) {
                n.push(a);
            }
        }
    }
    for _ in 0..3 {
        let mut changed = false;
        for v in &near {
            let Some(ns) = neighbours.get(v) else { continue };
            let count = |p: Part| ns.iter().filter(|n| parts.get(**n) == Some(&p)).count();
            let (upper, lower) = (count(Part::UpperLip), count(Part::LowerLip));
            let flip = match parts[*v] {
                Part::UpperLip if lower > upper => Some(Part::LowerLip),
                Part::LowerLip if upper > lower => Some(Part::UpperLip),
                _ => None,
            };
            if let Some(p) = flip {
                parts[*v] = p;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
}
