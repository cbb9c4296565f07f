//! A rigged head checked before anyone animates it: every low-level FAP at the ends of the
//! range animation drives it over (the worst triangle stretch, triangles folded over, rigid parts that bent, whether it
//! moved its feature point and nothing far from it), whether the lids and the lips close, and
//! whether each feature point lies on its part (`parts::feature_point_part`: the tongue's on the
//! tongue). What `face-check` prints and the feature-point editor shows.

use super::deform::{FaceRig, Part};
use super::feature_map::{FaceError, FeaturePointMap};
use super::obj::ObjMesh;
use super::parts::{PointPart, feature_point_part, fp};
use crate::mpeg4::fap::{FAP_COUNT, FapId};
use crate::mpeg4::{FapFrame, FapuDistances, FeaturePointId};
use glam::Vec3;

/// An edge longer than this many times its rest length is reported (a warning: creases and the
/// mouth's inside stretch that far in good rigs).
pub const MAX_STRETCH: f32 = 4.0;
/// Triangles turned over, as a fraction of the area a FAP moves: above the first a crease is
/// reported (the bundled heads fold 1-8% at the ends of some FAPs: a crease at the lid's
/// corner, a nostril's dent), above the second the fold is a defect.
pub const FOLDED_AREA_WARNING: f32 = 0.01;
/// See [`FOLDED_AREA_WARNING`].
pub const MAX_FOLDED_AREA: f32 = 0.1;
/// The FAPs DynaFeX's rig does not model (eyeball thrust, pupils, tongue roll): moving nothing
/// is no defect of a head.
pub const NOT_MODELLED: [u8; 5] = [27, 28, 29, 30, 47];
/// A rigid part's edges may change length by this fraction at most.
pub const MAX_RIGID_STRAIN: f32 = 0.01;
/// Motion far from a FAP's region, as a fraction of its feature point's, that is a defect.
pub const MAX_STRAY: f32 = 0.15;
/// Stray motion that is a defect even on a blendshape rig: a misnamed shape moves skin far away
/// several times as much as its point. A well-made shape carries its whole action unit (a nose
/// sneer lifts the upper lip about as far as it wrinkles the nose).
pub const GROSS_BLEND_STRAY: f32 = 1.5;
/// A FAP that moves its point by less than this fraction of its value has no effect to speak of.
pub const MIN_POINT_MOTION: f32 = 0.2;
/// Lids and lips are closed when their gap is under this fraction of IRISD0 / MNS0.
pub const CLOSED_GAP: f32 = 0.15;

/// One FAP at one end of its range.
#[derive(Clone, Debug, PartialEq)]
pub struct FapCheck {
    /// The FAP number.
    pub fap: u8,
    /// Its value (after the face's own limits, such as lips stopping at the teeth).
    pub value: f32,
    /// Its feature point's motion over what the value asks for (1 = exactly), `None` for the
    /// FAPs that turn (eyeballs) or have no point on this face.
    pub point_motion: Option<f32>,
    /// The greatest ratio of an edge's length to its rest length.
    pub stretch: f32,
    /// Triangles that turned over.
    pub folded: usize,
    /// Their rest area over the rest area of the triangles the FAP moves.
    pub folded_area: f32,
    /// The greatest strain of an edge of a rigid part (eyes, teeth).
    pub rigid_strain: f32,
    /// The vertex that moved most outside the FAP's region, and its motion over the point's.
    pub stray: Option<(u32, f32)>,
    /// What is wrong, in words (empty when nothing is).
    pub defects: Vec<String>,
    /// What is worth a look but no defect (see [`FaceReport::warnings`]).
    pub warnings: Vec<String>,
}

/// Whether a pair of contours closes.
#[derive(Clone, Debug, PartialEq)]
pub struct Closure {
    /// What closes ("left lids", "lips").
    pub what: String,
    /// The gap left at each place checked (its name, and the gap in the unit's fraction).
    pub gaps: Vec<(String, f32)>,
    /// Whether every gap is closed.
    pub closed: bool,
}

/// All the findings.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceReport {
    /// Per FAP and end of its range.
    pub faps: Vec<FapCheck>,
    /// Lids and lips.
    pub closures: Vec<Closure>,
    /// The FAPs that move nothing on this head.
    pub still: Vec<u8>,
    /// Feature points off the part they mark, in words (a defect each).
    pub off_their_parts: Vec<String>,
}

impl FaceReport {
    /// What is worth a look but is no defect: edges stretched past [`MAX_STRETCH`], creases
    /// past [`FOLDED_AREA_WARNING`], and a blendshape rig's FAPs that its shapes cannot isolate.
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        for f in &self.faps {
            out.extend(f.warnings.iter().cloned());
            if f.stretch > MAX_STRETCH {
                out.push(format!(
                    "FAP {} at {:.0} stretches an edge to {:.1} times its length",
                    f.fap, f.value, f.stretch
                ));
            }
            if f.folded_area > FOLDED_AREA_WARNING && f.folded_area <= MAX_FOLDED_AREA {
                out.push(format!(
                    "FAP {} at {:.0} folds {} triangles over ({:.1}% of the skin it moves): a crease",
                    f.fap,
                    f.value,
                    f.folded,
                    100.0 * f.folded_area
                ));
            }
        }
        out
    }

    /// Every defect, one line each.
    pub fn defects(&self) -> Vec<String> {
        let mut out = self.off_their_parts.clone();
        out.extend(self.faps.iter().flat_map(|f| f.defects.iter().cloned()));
        out.extend(self.closures.iter().filter(|c| !c.closed).map(|c| {
            let gaps: Vec<String> = c.gaps.iter().map(|(at, g)| format!("{at} {g:.2}")).collect();
            format!("the {} do not close (gaps left: {})", c.what, gaps.join(", "))
        }));
        out
    }
}

/// The rest and deformed state compared.
struct Compare<'a> {
    rest: &'a [[f32; 3]],
    triangles: &'a [[u32; 3]],
    rigid: Vec<bool>,
    rest_normals: Vec<[f32; 3]>,
}

fn normal(p: &[[f32; 3]], t: &[u32; 3]) -> [f32; 3] {
    let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
    let (u, v) = ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
    [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
}

impl Compare<'_> {
    /// The worst stretch of a deformable edge, the folded triangles (count, and area over the
    /// moved area) and the worst rigid strain.
    fn measure(&self, posed: &[[f32; 3]]) -> Measured {
        let (mut stretch, mut folded, mut strain) = (1.0f32, 0usize, 0.0f32);
        let (mut folded_area, mut moved_area) = (0.0f32, 0.0f32);
        for (t, n0) in self.triangles.iter().zip(&self.rest_normals) {
            let rest_area = (n0[0] * n0[0] + n0[1] * n0[1] + n0[2] * n0[2]).sqrt();
            if t.iter().any(|v| posed[*v as usize] != self.rest[*v as usize]) {
                moved_area += rest_area;
            }
            let rigid = self.rigid[t[0] as usize] && self.rigid[t[1] as usize] && self.rigid[t[2] as usize];
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let r = Vec3::from(self.rest[a as usize]).distance(Vec3::from(self.rest[b as usize]));
                if r <= 0.0 {
                    continue;
                }
                let ratio = Vec3::from(posed[a as usize]).distance(Vec3::from(posed[b as usize])) / r;
                if rigid {
                    strain = strain.max((ratio - 1.0).abs());
                } else {
                    stretch = stretch.max(ratio);
                }
            }
            let n = normal(posed, t);
            // A triangle that turned over (against its rest normal).
            if rest_area > 0.0 && n[0] * n0[0] + n[1] * n0[1] + n[2] * n0[2] < -0.01 * rest_area * rest_area {
                folded += 1;
                folded_area += rest_area;
            }
        }
        Measured { stretch, folded, folded_area: folded_area / moved_area.max(1e-30), rigid_strain: strain }
    }
}

struct Measured {
    stretch: f32,
    folded: usize,
    folded_area: f32,
    rigid_strain: f32,
}

impl Compare<'_> {
    /// Triangles joining the upper lip to the lower lip (or jaw) in front of the teeth that the
    /// posed face stretches to twice their size: skin drawn across the mouth's opening.
    fn spanning_the_mouth(&self, parts: &[Part], front_z: f32, posed: &[[f32; 3]]) -> usize {
        let upper = |v: u32| parts[v as usize] == Part::UpperLip;
        let lower = |v: u32| matches!(parts[v as usize], Part::LowerLip | Part::Jaw);
        self.triangles
            .iter()
            .filter(|t| t.iter().any(|v| upper(*v)) && t.iter().any(|v| lower(*v)))
            .filter(|t| t.iter().all(|v| self.rest[*v as usize][2] > front_z))
            .filter(|t| {
                [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])].iter().any(|(a, b)| {
                    let r = Vec3::from(self.rest[*a as usize]).distance(Vec3::from(self.rest[*b as usize]));
                    r > 0.0 && Vec3::from(posed[*a as usize]).distance(Vec3::from(posed[*b as usize])) > 2.0 * r
                })
            })
            .count()
    }
}

/// How far from its feature point a FAP may move the face (its region), or `None` where it
/// may move anything (the head turning) or its region is its parts (eyeballs, tongue).
fn region_radius(fap: FapId, f: &FapuDistances) -> Option<f32> {
    Some(match fap.info().group {
        2 => 1.6 * f.mw0,
        8 => 1.0 * f.mw0,
        3 => 0.7 * f.es0,
        4 => 1.2 * f.es0,
        5 => 0.9 * f.es0,
        6 => return None,
        9 => 0.7 * f.ens0,
        10 => 0.6 * f.es0,
        _ => return None,
    })
}

/// Checks `rig` (made from `mesh` and `map`) FAP by FAP at the ends of `ranges` (by FAP
/// index), its lids (a blink) and its lips (`closed_lips`: the frame of the p/b/m viseme).
pub fn check_face(
    mesh: &ObjMesh,
    map: &FeaturePointMap,
    rig: &FaceRig,
    ranges: &[(f32, f32); FAP_COUNT],
    closed_lips: &FapFrame,
) -> Result<FaceReport, FaceError> {
    let fapu = map.measure_fapu(mesh)?;
    let rest = rig.rest();
    let rigid: Vec<bool> =
        rig.parts.iter().map(|p| matches!(p, Part::Eye(_) | Part::UpperTeeth | Part::LowerTeeth)).collect();
    let compare = Compare {
        rest,
        triangles: rig.triangles(),
        rest_normals: rig.triangles().iter().map(|t| normal(rest, t)).collect(),
        rigid,
    };
    let mouth_y = [fp(8, 1), fp(2, 2)]
        .iter()
        .filter_map(|id| map.position(mesh, *id).ok())
        .map(|p| p[1])
        .fold(f32::NEG_INFINITY, f32::max);
    // The front of the teeth (or the mouth's corners): lip skin in front of it is outside.
    let front_z = (0..rest.len())
        .filter(|v| matches!(rig.parts[*v], Part::UpperTeeth | Part::LowerTeeth))
        .map(|v| rest[v][2])
        .fold(f32::NEG_INFINITY, f32::max);
    let front_z = if front_z.is_finite() {
        front_z
    } else {
        [fp(2, 4), fp(2, 5)].iter().filter_map(|id| map.position(mesh, *id).ok()).map(|p| p[2]).fold(f32::MAX, f32::min)
    };
    let mut posed = Vec::new();
    let mut faps = Vec::new();
    let mut still = Vec::new();
    for fap in FapId::all().filter(|f| !f.is_high_level() && !(48..=50).contains(&f.number())) {
        let info = fap.info();
        let (lo, hi) = ranges[fap.index()];
        let ends: Vec<f32> = [lo, hi].into_iter().filter(|v| *v != 0.0).collect();
        let point = info.feature_point_id();
        let turns = (23..=26).contains(&fap.number());
        let jaw = matches!(fap.number(), 3 | 14 | 15);
        for end in ends {
            let value = rig.limited_value(fap.index(), end);
            let mut frame = FapFrame::NEUTRAL;
            frame.set(fap, value);
            rig.deform(&frame, &mut posed);
            // A FAP that moves nothing is one this head (or DynaFeX's rig) does not animate:
            // listed, not a defect.
            if posed.iter().zip(rest).all(|(p, r)| p == r) {
                if !still.contains(&fap.number()) {
                    still.push(fap.number());
                }
                // A blendshape rig animates what its shapes can (ARKit's have no ears).
                if !NOT_MODELLED.contains(&fap.number()) && rig.blend().is_none() {
                    let defects = vec![format!(
                        "FAP {} {} at {value:.0} moves nothing: this head does not animate it",
                        fap.number(),
                        info.name
                    )];
                    faps.push(FapCheck {
                        fap: fap.number(),
                        value,
                        point_motion: None,
                        stretch: 1.0,
                        folded: 0,
                        folded_area: 0.0,
                        rigid_strain: 0.0,
                        stray: None,
                        defects,
                        warnings: Vec::new(),
                    });
                }
                continue;
            }
            let Measured { stretch, folded, folded_area, rigid_strain } = compare.measure(&posed);
            let (mut defects, mut notes) = (Vec::new(), Vec::new());
            // A blendshape rig cannot isolate every FAP (its shapes move wider regions, and
            // linear eye shapes shrink a turning eyeball a little): what would be a defect of a
            // FAP rig is a warning there, unless it is gross (a misnamed shape).
            let blend = rig.blend().is_some();
            let name = format!("FAP {} {} at {value:.0}", fap.number(), info.name);
            let moved = |v: u32| Vec3::from(rest[v as usize]).distance(Vec3::from(posed[v as usize]));
            let at = point.and_then(|p| map.points.get(&p).copied()).filter(|v| (*v as usize) < rest.len());
            let expected = info.unit.map(|u| fapu.unit_value(u) * value.abs()).unwrap_or(0.0);
            let point_motion = match at {
                Some(v) if !turns && expected > 0.0 => Some(moved(v) / expected),
                _ => None,
            };
            if let Some(m) = point_motion
                && m < MIN_POINT_MOTION
                && value != 0.0
            {
                let list = if blend { &mut notes } else { &mut defects };
                list.push(format!(
                    "{name} moves its point {} by {:.0}% of its value",
                    point.map_or(String::new(), |p| p.to_string()),
                    100.0 * m
                ));
            }
            let reach = at.map(&moved).unwrap_or(0.0);
            // The jaw moves everything below the mouth.
            let below_mouth = |u: u32| jaw && rest[u as usize][1] < mouth_y;
            let stray = match (region_radius(fap, &fapu), at) {
                (Some(radius), Some(v)) if reach > 0.0 => {
                    let centre = rest[v as usize];
                    (0..rest.len() as u32)
                        .filter(|u| {
                            Vec3::from(rest[*u as usize]).distance(Vec3::from(centre)) > radius && !below_mouth(*u)
                        })
                        .map(|u| (u, moved(u) / reach))
                        .max_by(|a, b| a.1.total_cmp(&b.1))
                }
                _ => None,
            };
            if let Some((u, s)) = stray
                && s > MAX_STRAY
            {
                let list = if blend && s <= GROSS_BLEND_STRAY { &mut notes } else { &mut defects };
                list.push(format!(
                    "{name} moves vertex {u}, far from its point, by {:.0}% of the point's motion",
                    100.0 * s
                ));
            }
            if folded_area > MAX_FOLDED_AREA {
                defects.push(format!(
                    "{name} folds {folded} triangles over ({:.1}% of the skin it moves)",
                    100.0 * folded_area
                ));
            }
            if jaw && end > 0.0 {
                let spanning = compare.spanning_the_mouth(&rig.parts, front_z, &posed);
                if spanning > 0 {
                    defects.push(format!("{name} stretches {spanning} triangles of skin across the mouth's opening"));
                }
            }
            if rigid_strain > MAX_RIGID_STRAIN {
                let list = if blend && rigid_strain <= 5.0 * MAX_RIGID_STRAIN { &mut notes } else { &mut defects };
                list.push(format!("{name} bends a rigid part (an edge changes by {:.1}%)", 100.0 * rigid_strain));
            }
            faps.push(FapCheck {
                fap: fap.number(),
                value,
                point_motion,
                stretch,
                folded,
                folded_area,
                rigid_strain,
                stray,
                defects,
                warnings: notes,
            });
        }
    }
    let closures = closures(map, rig, &fapu, closed_lips, &mut posed);
    Ok(FaceReport { faps, closures, still, off_their_parts: off_their_parts(map, &rig.parts) })
}

/// The feature points of `map` that lie off their part (`parts`: each vertex's, as the rig
/// found them), where the mesh has that part: a tongue point on the lip moves with the lip.
pub fn off_their_parts(map: &FeaturePointMap, parts: &[Part]) -> Vec<String> {
    map.points
        .iter()
        .filter_map(|(id, v)| {
            let on = *parts.get(*v as usize)?;
            let belongs = feature_point_part(*id);
            let present = match belongs {
                PointPart::On(own) => parts.contains(&own),
                PointPart::Skin | PointPart::Anywhere => true,
            };
            if !present || belongs.admits(on) {
                return None;
            }
            let what = crate::mpeg4::FEATURE_POINTS.iter().find(|f| f.id == *id).map_or("", |f| f.description);
            let part = belongs.said();
            Some(format!("feature point {id} ({what}) lies on {}, not on {part}: place it on {part}", on.said()))
        })
        .collect()
}

/// The lids closed by a blink (upper lids down one iris, FAPs 19/20 at 1024) and the lips by
/// `closed_lips`: the gaps left between their contours' points.
fn closures(
    map: &FeaturePointMap,
    rig: &FaceRig,
    fapu: &FapuDistances,
    closed_lips: &FapFrame,
    posed: &mut Vec<[f32; 3]>,
) -> Vec<Closure> {
    let mut out = Vec::new();
    let mut gap_of = |what: &str, frame: &FapFrame, pairs: &[(&str, FeaturePointId, FeaturePointId)], unit: f32| {
        rig.deform(frame, posed);
        let gaps: Vec<(String, f32)> = pairs
            .iter()
            .filter_map(|(name, a, b)| {
                let (a, b) = (map.points.get(a)?, map.points.get(b)?);
                let (pa, pb) = (posed.get(*a as usize)?, posed.get(*b as usize)?);
                // Signed: pressed together (the upper past the lower) is closed too.
                Some((name.to_string(), (pa[1] - pb[1]) / unit))
            })
            .collect();
        if !gaps.is_empty() {
            let closed = gaps.iter().all(|(_, g)| *g < CLOSED_GAP);
            out.push(Closure { what: what.to_string(), gaps, closed });
        }
    };
    let mut blink = FapFrame::NEUTRAL;
    for n in [19, 20] {
        if let Some(f) = FapId::new(n) {
            blink.set(f, 1024.0);
        }
    }
    gap_of("left lids", &blink, &[("middle", fp(3, 1), fp(3, 3)), ("outer", fp(3, 13), fp(3, 9))], fapu.irisd0);
    gap_of("right lids", &blink, &[("middle", fp(3, 2), fp(3, 4)), ("outer", fp(3, 14), fp(3, 10))], fapu.irisd0);
    gap_of(
        "lips",
        closed_lips,
        &[("middle", fp(2, 2), fp(2, 3)), ("left", fp(2, 6), fp(2, 8)), ("right", fp(2, 7), fp(2, 9))],
        fapu.mns0,
    );
    out
}
