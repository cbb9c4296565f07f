//! FAP-driven deformation on the CPU (the reference the GPU path will be checked against).
//!
//! Parts (`parts`) say what each vertex belongs to. Eyelid FAPs move the whole lid margin across the eye (tapering
//! to the corners) and fade to nothing at the edge of the lid, so a blink covers the eye without
//! tearing the skin around it.
//!
//! Influence. Each low-level FAP with a feature point moves the vertices of its parts within a
//! radius R of that point with the raised-cosine weight 0.5 (1 + cos(pi d / R)), so the feature
//! point itself moves by exactly FAP x FAPU along the FAP's direction (Xface's direction table,
//! mpeg4-fa.md 8.3). Opening the jaw (FAP 3) moves the jaw's skin and the lower lip, weighted by
//! height from the lip line (0) to the chin (1), and never drags the upper lip; it turns the
//! lower teeth (and the tongue, half as far) rigidly about the jaw's hinge, so that the chin's arc
//! matches the skin's travel. Thrusting and shifting it (FAPs 14, 15) move the same weights, the
//! teeth (1) and the tongue (0.5) included, forward and sideways. Eyeball yaw and pitch (23-26) turn the eye parts about their centres; head pitch,
//! yaw and roll (48-50) turn everything about the top of the spine (FP 7.1, or a point between
//! the ears and below them when the map lacks it). The table is a sparse list per FAP, one
//! matrix-vector product per frame; normals are recomputed after deformation. Loose pieces that
//! ride the skin (lashes, brows) take the weights of the skin vertex under them.

use super::blend_rig::BlendRig;
use super::feature_map::{FaceError, FeaturePointMap};
use super::obj::ObjMesh;
use super::parts::{LID_RADIUS, LipLine, fp, group_part};
pub use super::parts::{Part, Side, derive_parts};
use crate::mpeg4::fap::{FAP_COUNT, FapId};
use crate::mpeg4::{FapFrame, FapuDistances, FeaturePointId};
use glam::{Mat3, Vec3};

fn lid_radius(
    map: &FeaturePointMap,
    mesh: &ObjMesh,
    centre: [f32; 3],
    pupil: FeaturePointId,
    f: &FapuDistances,
) -> Option<f32> {
    let p = map.position(mesh, pupil).ok()?;
    Some((LID_RADIUS * f.es0 - Vec3::from(centre).distance(Vec3::from(p))).max(0.05 * f.es0))
}

/// Xface's direction of a positive FAP value (model axes: +x the face's left, +y up, +z out).
pub fn fap_direction(fap: u8) -> [f32; 3] {
    match fap {
        3 | 4 | 8 | 9 | 19 | 20 | 51 | 55 | 56 => [0.0, -1.0, 0.0],
        5 | 10..=13 | 18 | 21 | 22 | 31..=36 | 41 | 42 | 44 | 46 | 52 | 57..=60 | 63 | 65 | 66 => [0.0, 1.0, 0.0],
        6 | 39 | 53 | 61 | 67 => [1.0, 0.0, 0.0],
        7 | 15 | 40 | 43 | 54 | 62 | 64 | 68 => [-1.0, 0.0, 0.0],
        37 => [-1.0, 0.0, 0.0],
        38 => [1.0, 0.0, 0.0],
        14 | 16 | 17 | 27 | 28 | 45 => [0.0, 0.0, 1.0],
        _ => [0.0, 0.0, 0.0],
    }
}

/// The parts a FAP may move and its radius, as a multiple of a FAPU distance.
fn reach(fap: u8, f: &FapuDistances) -> Option<(&'static [Part], f32)> {
    use Part::*;
    const UPPER: &[Part] = &[UpperLip];
    const LOWER: &[Part] = &[LowerLip];
    const SKIN: &[Part] = &[Skin];
    const JAW: &[Part] = &[Jaw, LowerLip];
    Some(match fap {
        4 | 8 | 9 | 17 | 51 | 55 | 56 => (UPPER, 0.4 * f.mw0),
        5 | 10 | 11 | 16 | 52 | 57 | 58 => (LOWER, 0.4 * f.mw0),
        // The corners carry the cheeks along (no crease where the lips end).
        6 | 7 | 12 | 13 | 53 | 54 | 59 | 60 => (&[UpperLip, LowerLip, Skin, Jaw], 0.45 * f.mw0),
        18 => (JAW, 0.4 * f.mw0),
        19 => (&[UpperLid(Side::Left)], 0.35 * f.es0),
        20 => (&[UpperLid(Side::Right)], 0.35 * f.es0),
        21 => (&[LowerLid(Side::Left)], 0.35 * f.es0),
        22 => (&[LowerLid(Side::Right)], 0.35 * f.es0),
        // Brows lift the skin of the upper lids with them; lids never move the brows.
        31..=38 => (&[Skin, UpperLid(Side::Left), UpperLid(Side::Right)], 0.4 * f.es0),
        // Cheeks lift the lower lids with them (no crease where the lid meets the cheek) and
        // carry the lips' corners they reach (no spike where the lips meet a puffed cheek).
        39..=42 => (&[Skin, Jaw, UpperLip, LowerLip, LowerLid(Side::Left), LowerLid(Side::Right)], 0.45 * f.es0),
        43..=46 => (&[Tongue], 0.6 * f.mw0),
        // The nose's wings carry the top of the upper lip below them.
        61 | 62 | 64 => (&[Skin, UpperLip], 0.2 * f.ens0),
        // The tip rises with the whole lower nose: a small reach pinched a kink into the bridge.
        63 => (&[Skin, UpperLip], 0.45 * f.ens0),
        65..=68 => (SKIN, 0.35 * f.ens0),
        _ => return None,
    })
}

/// One FAP's effect: unit direction times model units per FAP unit, and the weighted vertices.
#[derive(Clone, Debug)]
struct Column {
    fap: usize,
    step: [f32; 3],
    vertices: Vec<(u32, f32)>,
}

/// A rigid part turned about a pivot: an eyeball by its yaw and pitch FAPs, the lower teeth
/// (and, half as far, the tongue) about the jaw's hinge by open_jaw.
#[derive(Clone, Debug)]
struct Turn {
    centre: [f32; 3],
    vertices: Vec<u32>,
    /// What it is.
    part: Part,
    /// FAP index and radians per FAP unit about +y (yaw) and about +x (pitch).
    yaw: (usize, f32),
    pitch: (usize, f32),
}

/// A mesh made MPEG-4 compliant: rest positions, influence table, rigid parts.
#[derive(Clone, Debug)]
pub struct FaceRig {
    rest: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    /// Per vertex, the first vertex at its rest position: an exporter splits vertices at seams
    /// (Blender's at every sharp face), and copies still together share one smooth normal.
    /// `None` when no two vertices coincide.
    welds: Option<Vec<u32>>,
    /// The part of each vertex.
    pub parts: Vec<Part>,
    columns: Vec<Column>,
    /// Per FAP index, the range its value is clamped to (lips stop at the teeth, skin never
    /// folds over: `limits`).
    limits: Vec<(f32, f32)>,
    turns: Vec<Turn>,
    head_pivot: [f32; 3],
    /// A blendshape rig's targets and solver, when the rig moves by its morph targets.
    blend: Option<Box<BlendRig>>,
}

/// The eyeballs: each eye part turns about its centre (the mean of its vertices) by its yaw
/// and pitch FAPs (23/25 left, 24/26 right).
fn eyeballs_of(mesh: &ObjMesh, parts: &[Part]) -> Vec<Turn> {
    let mut eyes = Vec::new();
    for (side, yaw, pitch) in [(Side::Left, 22, 24), (Side::Right, 23, 25)] {
        let vertices: Vec<u32> = (0..parts.len() as u32).filter(|v| parts[*v as usize] == Part::Eye(side)).collect();
        if vertices.is_empty() {
            continue;
        }
        let mut c = [0.0f32; 3];
        for v in &vertices {
            for (ck, pk) in c.iter_mut().zip(mesh.positions[*v as usize]) {
                *ck += pk;
            }
        }
        let centre = c.map(|x| x / vertices.len() as f32);
        let au = crate::mpeg4::fapu::AU_RAD;
        eyes.push(Turn { centre, vertices, part: Part::Eye(side), yaw: (yaw, au), pitch: (pitch, au) });
    }
    eyes
}

impl FaceRig {
    /// A rig that moves nothing (a mesh whose feature points are not assigned yet): it draws
    /// the neutral mesh, so feature points can be picked on it.
    pub fn unrigged(mesh: &ObjMesh) -> FaceRig {
        let n = mesh.positions.len().max(1) as f32;
        let sum = mesh.positions.iter().fold([0.0f32; 3], |a, p| [a[0] + p[0], a[1] + p[1], a[2] + p[2]]);
        FaceRig {
            rest: mesh.positions.clone(),
            triangles: mesh.triangles.clone(),
            welds: super::obj::coincident_vertices(&mesh.positions),
            parts: vec![Part::Skin; mesh.positions.len()],
            columns: Vec::new(),
            limits: vec![(f32::NEG_INFINITY, f32::INFINITY); FAP_COUNT],
            turns: Vec::new(),
            head_pivot: sum.map(|c| c / n),
            blend: None,
        }
    }

    /// Builds the rig of a mesh from its feature-point map (parts, FAPU, influence table).
    pub fn new(mesh: &ObjMesh, map: &FeaturePointMap) -> Result<FaceRig, FaceError> {
        map.validate(mesh)?;
        let fapu = map.measure_fapu(mesh)?;
        let found = derive_parts(mesh, map, &fapu)?;
        let parts = found.parts;
        let hinge = jaw_hinge(mesh, map, &fapu);
        let mut columns = Vec::new();
        let mut jaw: Option<Vec<(u32, f32)>> = None;
        for fap in FapId::all().filter(|f| !f.is_high_level()) {
            let n = fap.number();
            let Some(unit) = fap.info().unit else { continue };
            let dir = fap_direction(n);
            if dir == [0.0; 3] {
                continue;
            }
            let scale = fapu.unit_value(unit);
            let step = dir.map(|d| d * scale);
            // Opening, thrusting and shifting the jaw move the same bone: the jaw's weights.
            if matches!(n, 3 | 14 | 15) {
                if jaw.is_none() {
                    jaw = Some(jaw_weights(mesh, map, &parts)?);
                }
                let mut vertices = jaw.clone().unwrap_or_default();
                // Opening turns the lower teeth and tongue about the hinge (below) instead.
                if n == 3 && hinge.is_some() {
                    vertices.retain(|(v, _)| !matches!(parts[*v as usize], Part::LowerTeeth | Part::Tongue));
                }
                columns.push(Column { fap: fap.index(), step, vertices });
                continue;
            }
            if (19..=22).contains(&n) {
                continue; // eyelids turn about the eyeballs, below
            }
            let Some((allowed, radius)) = reach(n, &fapu) else { continue };
            let Some(point) = fap.info().feature_point_id() else {
                continue;
            };
            let Ok(centre) = map.position(mesh, point) else { continue };
            // A falloff needs a few edges to spread over: on a coarse mesh a small radius
            // (the nose's) would move the feature point alone, a spike.
            let radius = map.points.get(&point).map_or(radius, |v| radius.max(3.0 * mean_edge_at(mesh, *v)));
            // Eyelid regions end inside the lid part (a disc of LID_RADIUS ES0 about the pupil),
            // so the weight is zero where the lid meets the skin around it: no tear.
            let radius = match n {
                19 | 21 => lid_radius(map, mesh, centre, fp(3, 5), &fapu).unwrap_or(radius),
                20 | 22 => lid_radius(map, mesh, centre, fp(3, 6), &fapu).unwrap_or(radius),
                _ => radius,
            };
            // Brows pull the upper lid with them, and cheeks push the lower lid, less and less
            // towards the lid's edge: nothing moves at the height of the pupil, where the upper
            // lid meets the lower one (no seam out from the eye's corners).
            let pupil_y = match n {
                31 | 33 | 35 | 39 | 41 => map.position(mesh, fp(3, 5)).ok().map(|p| p[1]),
                32 | 34 | 36 | 40 | 42 => map.position(mesh, fp(3, 6)).ok().map(|p| p[1]),
                _ => None,
            };
            let lid_taper = |x: &[f32; 3]| match pupil_y {
                Some(py) if (x[1] - centre[1]) * (py - centre[1]) > 0.0 => {
                    super::smoothstep((x[1] - py) / (centre[1] - py))
                }
                _ => 1.0,
            };
            // Squeezing a brow (37, 38) draws its skin towards the midline, less and less near
            // it and not past it: the two sides meet in a soft furrow, not a seam.
            let mid_x = match (n, map.position(mesh, fp(4, 1)), map.position(mesh, fp(4, 2))) {
                (37 | 38, Ok(l), Ok(r)) => Some((0.5 * (l[0] + r[0]), 0.5 * (l[0] - r[0]).abs())),
                _ => None,
            };
            let midline_taper = |x: &[f32; 3]| match mid_x {
                Some((m, half)) if half > 0.0 => super::smoothstep((x[0] - m) * (centre[0] - m).signum() / half),
                _ => 1.0,
            };
            let chain = if (31..=36).contains(&n) { brow_chain::BrowChain::of(n, mesh, map) } else { None };
            let vertices: Vec<(u32, f32)> = mesh
                .positions
                .iter()
                .enumerate()
                .filter(|(v, _)| allowed.contains(&parts[*v]))
                .filter_map(|(v, x)| {
                    // The forehead rises as a sheet with the brows: above a brow the falloff
                    // reaches twice as far (no ridge under a strong raise); below it, where the
                    // lids are, it keeps its radius.
                    if let Some(chain) = &chain {
                        let w = chain.weight(n, x, radius) * lid_taper(x);
                        return (w > 1e-4).then_some((v as u32, w));
                    }
                    let d = if (31..=36).contains(&n) && x[1] > centre[1] {
                        let up = 0.5 * (x[1] - centre[1]);
                        ((x[0] - centre[0]).powi(2) + up * up + (x[2] - centre[2]).powi(2)).sqrt()
                    } else {
                        Vec3::from(*x).distance(Vec3::from(centre))
                    };
                    let w = 0.5 * (1.0 + (std::f32::consts::PI * d / radius).cos()) * lid_taper(x) * midline_taper(x);
                    (d < radius && w > 1e-4).then_some((v as u32, w))
                })
                .collect();
            if !vertices.is_empty() {
                columns.push(Column { fap: fap.index(), step, vertices });
            }
        }
        let mut turns = eyeballs_of(mesh, &parts);
        if let Some((centre, lever)) = hinge {
            // Radians per FAP unit: the chin travels the arc the skin below it translates.
            let per_unit = fapu.unit_value(crate::mpeg4::Fapu::Mns) / lever;
            for (part, share) in [(Part::LowerTeeth, 1.0), (Part::Tongue, 0.5)] {
                let vertices: Vec<u32> = (0..parts.len() as u32).filter(|v| parts[*v as usize] == part).collect();
                if !vertices.is_empty() {
                    turns.push(Turn { centre, vertices, part, yaw: (2, 0.0), pitch: (2, share * per_unit) });
                }
            }
        }
        // Eyelids: the margin (3.1-3.4) moves by FAP x IRISD; across the eye the whole margin
        // moves, tapering at the corners (3.7-3.12), and up the lid the weight fades to 0
        // at the edge of the lid part, so nothing tears where the lid meets the skin.
        for (fap_number, margin, pupil_fp, corners, side, upper) in [
            (19u8, fp(3, 1), fp(3, 5), [fp(3, 7), fp(3, 11)], Side::Left, true),
            (20, fp(3, 2), fp(3, 6), [fp(3, 8), fp(3, 12)], Side::Right, true),
            (21, fp(3, 3), fp(3, 5), [fp(3, 7), fp(3, 11)], Side::Left, false),
            (22, fp(3, 4), fp(3, 6), [fp(3, 8), fp(3, 12)], Side::Right, false),
        ] {
            let (Ok(m), Ok(pupil)) = (map.position(mesh, margin), map.position(mesh, pupil_fp)) else { continue };
            // Half the eye's width, from its corners when the map has them.
            let half_width = match (map.position(mesh, corners[0]), map.position(mesh, corners[1])) {
                (Ok(a), Ok(b)) => 0.5 * (a[0] - b[0]).abs(),
                _ => 0.2 * fapu.es0,
            };
            let part = if upper { Part::UpperLid(side) } else { Part::LowerLid(side) };
            let inner = Vec3::from(m).distance(Vec3::from(pupil));
            let edge = LID_RADIUS * fapu.es0;
            let rc = |t: f32| 0.5 * (1.0 + (std::f32::consts::PI * t.clamp(0.0, 1.0)).cos());
            let vertices: Vec<(u32, f32)> = mesh
                .positions
                .iter()
                .enumerate()
                .filter(|(v, _)| parts[*v] == part)
                .filter_map(|(v, x)| {
                    // Flat across 92% of the eye (a blink closes nearly to the corners), then down to 0.
                    let across = ((x[0] - m[0]).abs() - 0.92 * half_width).max(0.0) / (0.3 * half_width);
                    let away = (Vec3::from(*x).distance(Vec3::from(pupil)) - inner).max(0.0) / (edge - inner).max(1e-6);
                    let w = rc(across) * rc(away);
                    (w > 1e-4).then_some((v as u32, w))
                })
                .collect();
            let step = fap_direction(fap_number).map(|d| d * fapu.unit_value(crate::mpeg4::Fapu::Irisd));
            columns.push(Column { fap: fap_number as usize - 1, step, vertices });
        }
        ride_anchors(&mut columns, &found.riders, &mesh.triangles, mesh.positions.len());
        let riders: Vec<u32> = found.riders.iter().map(|(v, _)| *v).collect();
        // Hand-tuned influences from the map replace the computed ones, FAP by FAP.
        for (n, pairs) in &map.influences {
            let index = usize::from(*n) - 1;
            match columns.iter_mut().find(|c| c.fap == index) {
                Some(c) => c.vertices = pairs.clone(),
                None => {
                    let Some(unit) = FapId::new(*n).and_then(|f| f.info().unit) else { continue };
                    let step = fap_direction(*n).map(|d| d * fapu.unit_value(unit));
                    if step != [0.0; 3] {
                        columns.push(Column { fap: index, step, vertices: pairs.clone() });
                    }
                }
            }
        }
        let head_pivot = match map.position(mesh, fp(7, 1)) {
            Ok(p) => p,
            Err(_) => {
                let ears: Vec<[f32; 3]> =
                    [fp(10, 1), fp(10, 2)].iter().filter_map(|id| map.position(mesh, *id).ok()).collect();
                let chin = map.position(mesh, fp(2, 1))?;
                match ears.as_slice() {
                    [a, b] => [0.5 * (a[0] + b[0]), chin[1], 0.5 * (a[2] + b[2])],
                    _ => [chin[0], chin[1], chin[2] - fapu.mw0 * 2.0],
                }
            }
        };
        let limits = limits::combined(
            limits::teeth_limits(&mesh.positions, &parts, map, &columns),
            limits::fold_limits(&mesh.positions, &mesh.triangles, &parts, &columns, &riders),
        );
        Ok(FaceRig {
            rest: mesh.positions.clone(),
            triangles: mesh.triangles.clone(),
            welds: super::obj::coincident_vertices(&mesh.positions),
            parts,
            columns,
            limits,
            turns,
            head_pivot,
            blend: None,
        })
    }

    /// A blendshape rig: the mesh moves by its morph targets at the weights each frame's FAPs
    /// call for, and the head turns it about a pivot behind the jaw; parts come from group
    /// names (teeth, tongue, eyes), for drawing.
    pub fn from_blendshapes(mesh: &ObjMesh, blend: BlendRig) -> FaceRig {
        let mut parts = vec![Part::Skin; mesh.positions.len()];
        for g in &mesh.groups {
            if let Some(part) = group_part(&g.name) {
                for v in mesh.group_vertices(&g.name) {
                    if let Some(p) = parts.get_mut(v as usize) {
                        *p = part;
                    }
                }
            }
        }
        let map = blend.map();
        let chin = map.position(mesh, fp(2, 1)).unwrap_or([0.0; 3]);
        let head_pivot = [chin[0], chin[1], chin[2] - 2.0 * blend.fapu.mw0];
        // A rig with no eyeLook shapes turns its eyeballs (groups or materials named for eyes)
        // about their centres, as the FAP rig does.
        let turns = if blend.eye_shapes { Vec::new() } else { eyeballs_of(mesh, &parts) };
        FaceRig {
            rest: mesh.positions.clone(),
            triangles: mesh.triangles.clone(),
            welds: super::obj::coincident_vertices(&mesh.positions),
            parts,
            columns: Vec::new(),
            limits: vec![(f32::NEG_INFINITY, f32::INFINITY); FAP_COUNT],
            turns,
            head_pivot,
            blend: Some(Box::new(blend)),
        }
    }

    /// Per FAP index, whether this face moves anything by it: its displacement fields, its
    /// eyeballs' and jaw's turns and the head's turn, or for a blendshape rig, whether any of
    /// its shapes' weights answer to the FAP at either end of its range. A layer keying a FAP
    /// this face does not move is named in a warning rather than dropped.
    pub fn moved_faps(&self) -> Vec<bool> {
        let mut moved = vec![false; FAP_COUNT];
        if !self.is_rigged() {
            return moved;
        }
        // The head turns as a whole on every rig (47 to 49: pitch, yaw, roll).
        moved[47..=49].fill(true);
        match &self.blend {
            Some(b) => {
                let rest = b.weights(&FapFrame::NEUTRAL);
                for f in FapId::all().filter(|f| !f.is_high_level()) {
                    moved[f.index()] |= [1.0f32, -1.0].iter().any(|sign| {
                        let mut frame = FapFrame::NEUTRAL;
                        frame.values[f.index()] = sign * f.info().max_magnitude;
                        frame.mask.set(f, true);
                        b.weights(&frame).iter().zip(&rest).any(|(a, r)| (a - r).abs() > 1e-4)
                    });
                }
            }
            None => {
                for c in &self.columns {
                    moved[c.fap] = true;
                }
                for t in &self.turns {
                    moved[t.pitch.0] = true;
                    moved[t.yaw.0] |= t.yaw.1 != 0.0;
                }
            }
        }
        moved
    }

    /// Whether FAPs move it (false for [`FaceRig::unrigged`]).
    pub fn is_rigged(&self) -> bool {
        !self.columns.is_empty() || self.blend.is_some()
    }

    /// The blendshape rig, when this is one.
    pub fn blend(&self) -> Option<&BlendRig> {
        self.blend.as_deref()
    }

    /// The rig written out as a map: `map`'s feature points, every vertex's part (skin left
    /// out) and every FAP's influences, so a user can inspect and hand-tune them and load the
    /// result as the face's map.
    pub fn to_map(&self, map: &FeaturePointMap) -> FeaturePointMap {
        let mut parts: std::collections::BTreeMap<String, Vec<u32>> = std::collections::BTreeMap::new();
        for (v, part) in self.parts.iter().enumerate() {
            if *part != Part::Skin {
                parts.entry(part.name().to_string()).or_default().push(v as u32);
            }
        }
        let influences =
            self.columns.iter().filter_map(|c| u8::try_from(c.fap + 1).ok().map(|n| (n, c.vertices.clone()))).collect();
        FeaturePointMap {
            points: map.points.clone(),
            parts,
            influences,
            positions: map.positions.clone(),
            frame: map.frame,
        }
    }

    /// Rest (neutral) positions.
    pub fn rest(&self) -> &[[f32; 3]] {
        &self.rest
    }

    /// The rig as flat tables for a GPU: per vertex, its influences (FAP index, weight) in CSR
    /// form, and which rigid turn it moves with (0 none, 1 + index into [`Self::rigid_turns`]).
    pub fn gpu_tables(&self) -> GpuTables {
        let n = self.rest.len();
        let mut per_vertex: Vec<Vec<(u32, f32)>> = vec![Vec::new(); n];
        for c in &self.columns {
            for &(v, w) in &c.vertices {
                per_vertex[v as usize].push((c.fap as u32, w));
            }
        }
        let mut offsets = Vec::with_capacity(n + 1);
        let mut influences = Vec::new();
        offsets.push(0u32);
        for list in per_vertex {
            influences.extend(list);
            offsets.push(influences.len() as u32);
        }
        let mut eye_of_vertex = vec![0u32; n];
        for (k, e) in self.turns.iter().enumerate() {
            for &v in &e.vertices {
                eye_of_vertex[v as usize] = k as u32 + 1;
            }
        }
        GpuTables { rest: self.rest.clone(), offsets, influences, eye_of_vertex }
    }

    /// What one frame does, in the form a GPU applies it: a displacement per FAP, then the
    /// eyeballs' rotations about their centres, then the head's about its pivot (the order of
    /// [`Self::deform`]).
    pub fn frame_transforms(&self, frame: &FapFrame) -> FrameTransforms {
        let mut displacement = [[0.0f32; 3]; FAP_COUNT];
        for c in &self.columns {
            let v = self.limited(c.fap, frame.values[c.fap]);
            if v != 0.0 && frame.mask.contains_index(c.fap) {
                displacement[c.fap] = c.step.map(|s| s * v);
            }
        }
        let a = crate::mpeg4::fapu::AU_RAD;
        let turns = self
            .turns
            .iter()
            .map(|e| (rotation(0.0, frame.values[e.yaw.0] * e.yaw.1, frame.values[e.pitch.0] * e.pitch.1), e.centre))
            .collect();
        let head = rotation(frame.values[49] * a, frame.values[48] * a, frame.values[47] * a);
        FrameTransforms { displacement, turns, head: (head, self.head_pivot) }
    }

    /// `value` of FAP index `fap` within what this face allows (lips stop at the teeth).
    fn limited(&self, fap: usize, value: f32) -> f32 {
        let (lo, hi) = self.limits[fap];
        value.clamp(lo, hi)
    }

    /// The translation FAPs' displacement fields: the rig moves vertex v by
    /// `value x step x weight` for each FAP, so each field is exactly one morph target per sign.
    pub fn fap_fields(&self) -> impl Iterator<Item = FapField<'_>> {
        self.columns.iter().map(|c| FapField { fap_index: c.fap, step: c.step, vertices: &c.vertices })
    }

    /// `value` of FAP index `fap_index` within what this face allows (lips stop at the teeth),
    /// as [`Self::deform`] applies it.
    pub fn limited_value(&self, fap_index: usize, value: f32) -> f32 {
        self.limited(fap_index, value)
    }

    /// How each of `vertices` moves per unit of each translation FAP: (FAP index,
    /// displacement) lists, in the order given (one pass over the influence table; the jaw's
    /// turn of the lower teeth and tongue to first order).
    pub fn responses_of(&self, vertices: &[u32]) -> Vec<Vec<(usize, [f32; 3])>> {
        let slot: std::collections::HashMap<u32, usize> = vertices.iter().enumerate().map(|(k, v)| (*v, k)).collect();
        let mut out = vec![Vec::new(); vertices.len()];
        for c in &self.columns {
            for (v, w) in &c.vertices {
                if let Some(&k) = slot.get(v) {
                    out[k].push((c.fap, c.step.map(|s| s * w)));
                }
            }
        }
        // The jaw's rigid turns, to first order: a turn down about +x moves r by (0, -r.z, r.y).
        for e in self.turns.iter().filter(|e| matches!(e.part, Part::LowerTeeth | Part::Tongue)) {
            for v in &e.vertices {
                if let Some(&k) = slot.get(v) {
                    let r = Vec3::from(self.rest[*v as usize]) - Vec3::from(e.centre);
                    out[k].push((e.pitch.0, [0.0, -r.z * e.pitch.1, r.y * e.pitch.1]));
                }
            }
        }
        out
    }

    /// The rigid parts that turn about a pivot: the eyeballs (by their yaw and pitch FAPs),
    /// then the lower teeth and tongue (about the jaw's hinge, by open_jaw).
    pub fn rigid_turns(&self) -> impl Iterator<Item = RigidTurn<'_>> {
        self.turns.iter().map(|e| RigidTurn {
            centre: e.centre,
            vertices: &e.vertices,
            part: e.part,
            yaw_index: e.yaw.0,
            yaw_rad_per_unit: e.yaw.1,
            pitch_index: e.pitch.0,
            pitch_rad_per_unit: e.pitch.1,
        })
    }

    /// The eyeballs among [`Self::rigid_turns`].
    pub fn eyeballs(&self) -> impl Iterator<Item = RigidTurn<'_>> {
        self.rigid_turns().filter(|t| matches!(t.part, Part::Eye(_)))
    }

    /// The point the head turns about (FP 7.1, or its stand-in).
    pub fn head_pivot(&self) -> [f32; 3] {
        self.head_pivot
    }

    /// The mesh's triangles.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Number of (vertex, FAP) influences in the table.
    pub fn influence_count(&self) -> usize {
        self.columns.iter().map(|c| c.vertices.len()).sum()
    }

    /// Deformed positions for a frame into `out` (resized to the vertex count).
    pub fn deform(&self, frame: &FapFrame, out: &mut Vec<[f32; 3]>) {
        match &self.blend {
            Some(b) => {
                let w = b.weights(frame);
                self.deform_with_weights(frame, &w, out);
            }
            None => {
                self.translate(frame, out);
                self.turn(frame, out);
            }
        }
    }

    /// A blendshape rig's frame with its weights already solved (in order, for an export).
    pub fn deform_with_weights(&self, frame: &FapFrame, weights: &[f32], out: &mut Vec<[f32; 3]>) {
        match &self.blend {
            Some(b) => b.apply(&self.rest, weights, out),
            None => self.translate(frame, out),
        }
        self.turn(frame, out);
    }

    /// The translation FAPs' displacements (and the rest) into `out`.
    fn translate(&self, frame: &FapFrame, out: &mut Vec<[f32; 3]>) {
        out.clear();
        out.extend_from_slice(&self.rest);
        let values: &[f32; FAP_COUNT] = &frame.values;
        for c in &self.columns {
            let v = self.limited(c.fap, values[c.fap]);
            if v == 0.0 || !frame.mask.contains_index(c.fap) {
                continue;
            }
            let d = c.step.map(|s| s * v);
            for &(i, w) in &c.vertices {
                let p = &mut out[i as usize];
                p[0] += d[0] * w;
                p[1] += d[1] * w;
                p[2] += d[2] * w;
            }
        }
    }

    /// The rigid parts' (eyeballs, the jaw's teeth) and the head's rotations applied to `out`.
    fn turn(&self, frame: &FapFrame, out: &mut [[f32; 3]]) {
        let values: &[f32; FAP_COUNT] = &frame.values;
        for e in &self.turns {
            // Yaw about +y (positive: toward the face's left), pitch about +x (positive: down).
            let yaw = values[e.yaw.0] * e.yaw.1;
            let pitch = values[e.pitch.0] * e.pitch.1;
            if yaw == 0.0 && pitch == 0.0 {
                continue;
            }
            // Pitch down: +z turns toward -y. Yaw left: +z turns toward +x.
            let (pitch, yaw) = (Mat3::from_rotation_x(pitch), Mat3::from_rotation_y(yaw));
            let centre = Vec3::from(e.centre);
            for &i in &e.vertices {
                let r = Vec3::from(out[i as usize]) - centre;
                out[i as usize] = (centre + yaw * (pitch * r)).to_array();
            }
        }
        let (pitch, yaw, roll) = (values[47], values[48], values[49]);
        if pitch != 0.0 || yaw != 0.0 || roll != 0.0 {
            let a = crate::mpeg4::fapu::AU_RAD;
            // Roll toward the face's right: +y turns toward -x.
            let (pitch, yaw, roll) =
                (Mat3::from_rotation_x(pitch * a), Mat3::from_rotation_y(yaw * a), Mat3::from_rotation_z(roll * a));
            let c = Vec3::from(self.head_pivot);
            for p in out.iter_mut() {
                let r = Vec3::from(*p) - c;
                *p = (c + roll * (yaw * (pitch * r))).to_array();
            }
        }
    }

    /// Area-weighted normals of deformed positions.
    pub fn normals(&self, positions: &[[f32; 3]]) -> Vec<[f32; 3]> {
        let mut out = Vec::new();
        self.normals_into(positions, &mut out);
        out
    }

    /// Area-weighted normals of deformed positions into a reused buffer.
    pub fn normals_into(&self, positions: &[[f32; 3]], out: &mut Vec<[f32; 3]>) {
        match &self.welds {
            Some(welds) => super::obj::welded_normals_into(positions, &self.triangles, welds, out),
            None => super::obj::vertex_normals_into(positions, &self.triangles, out),
        }
    }
}

/// One translation FAP's effect on the mesh (see [`FaceRig::fap_fields`]).
#[derive(Clone, Copy, Debug)]
pub struct FapField<'a> {
    /// 0-based FAP index.
    pub fap_index: usize,
    /// Model units moved per FAP unit (direction times FAPU).
    pub step: [f32; 3],
    /// (vertex, weight) of every vertex it moves.
    pub vertices: &'a [(u32, f32)],
}

/// One rigid part of a rig that turns about a pivot (see [`FaceRig::rigid_turns`]).
#[derive(Clone, Copy, Debug)]
pub struct RigidTurn<'a> {
    /// The point it turns about.
    pub centre: [f32; 3],
    /// Its vertices.
    pub vertices: &'a [u32],
    /// What it is (an eye, the lower teeth, the tongue).
    pub part: Part,
    /// 0-based index of its yaw FAP.
    pub yaw_index: usize,
    /// Radians about +y per unit of it (0: it does not yaw).
    pub yaw_rad_per_unit: f32,
    /// 0-based index of its pitch FAP.
    pub pitch_index: usize,
    /// Radians about +x (down) per unit of it.
    pub pitch_rad_per_unit: f32,
}

impl RigidTurn<'_> {
    /// Its rotation for `frame` (pitch, then yaw).
    pub fn rotation(&self, frame: &FapFrame) -> glam::Quat {
        glam::Quat::from_rotation_y(frame.values[self.yaw_index] * self.yaw_rad_per_unit)
            * glam::Quat::from_rotation_x(frame.values[self.pitch_index] * self.pitch_rad_per_unit)
    }
}

/// Flat tables of a rig for a GPU (see [`FaceRig::gpu_tables`]).
#[derive(Clone, Debug)]
pub struct GpuTables {
    /// Rest positions.
    pub rest: Vec<[f32; 3]>,
    /// Vertex v's influences are `influences[offsets[v]..offsets[v + 1]]`.
    pub offsets: Vec<u32>,
    /// (FAP index, weight).
    pub influences: Vec<(u32, f32)>,
    /// 0, or 1 + the index of the eyeball the vertex turns with.
    pub eye_of_vertex: Vec<u32>,
}

/// Per-frame transforms (see [`FaceRig::frame_transforms`]); rotations are row-major 3x3.
#[derive(Clone, Debug)]
pub struct FrameTransforms {
    /// Displacement per FAP (model units).
    pub displacement: [[f32; 3]; FAP_COUNT],
    /// (rotation, centre) per rigid turn ([`FaceRig::rigid_turns`]'s order).
    pub turns: Vec<([[f32; 3]; 3], [f32; 3])>,
    /// (rotation, pivot) of the head.
    pub head: ([[f32; 3]; 3], [f32; 3]),
}

/// The rotation the CPU path applies as pitch (about +x, down), then yaw (about +y, toward the
/// face's left), then roll (about +z, toward its right), as one row-major matrix.
fn rotation(roll: f32, yaw: f32, pitch: f32) -> [[f32; 3]; 3] {
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    let (sr, cr) = roll.sin_cos();
    let rx = [[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]];
    let ry = [[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]];
    let rz = [[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]];
    let mul = |a: [[f32; 3]; 3], b: [[f32; 3]; 3]| {
        let mut m = [[0.0f32; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
            }
        }
        m
    };
    mul(rz, mul(ry, rx))
}

/// Loose pieces that ride the skin (lashes, brows) move as the skin under them does: each rider
/// takes its anchor's weight in every FAP's column, then the weights are smoothed along the
/// piece itself (neighbouring riders anchored to different skin vertices would otherwise move
/// unevenly: a jagged brow under a strong raise).
fn ride_anchors(columns: &mut [Column], riders: &[(u32, u32)], triangles: &[[u32; 3]], vertex_count: usize) {
    if riders.is_empty() {
        return;
    }
    let mut slot = vec![usize::MAX; vertex_count];
    for (k, (v, _)) in riders.iter().enumerate() {
        slot[*v as usize] = k;
    }
    // The riders' neighbours along their own pieces.
    let mut neighbours: Vec<Vec<usize>> = vec![Vec::new(); riders.len()];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (slot[t[k] as usize], slot[t[(k + 1) % 3] as usize]);
            if a != usize::MAX && b != usize::MAX {
                neighbours[a].push(b);
                neighbours[b].push(a);
            }
        }
    }
    let mut weight = vec![0.0f32; vertex_count];
    let mut rider_weight = vec![0.0f32; riders.len()];
    for c in columns.iter_mut() {
        for &(v, w) in &c.vertices {
            weight[v as usize] = w;
        }
        for (k, (_, a)) in riders.iter().enumerate() {
            rider_weight[k] = weight[*a as usize];
        }
        for _ in 0..RIDER_SMOOTHING {
            let previous = rider_weight.clone();
            for (k, n) in neighbours.iter().enumerate() {
                if !n.is_empty() {
                    let mean = n.iter().map(|j| previous[*j]).sum::<f32>() / n.len() as f32;
                    rider_weight[k] = 0.5 * (previous[k] + mean);
                }
            }
        }
        c.vertices.retain(|(v, _)| slot[*v as usize] == usize::MAX);
        c.vertices.extend(riders.iter().zip(&rider_weight).filter(|(_, w)| **w > 1e-4).map(|((v, _), w)| (*v, *w)));
        c.vertices.sort_by_key(|(v, _)| *v);
        for &(v, _) in &c.vertices {
            weight[v as usize] = 0.0;
        }
        for (_, a) in riders {
            weight[*a as usize] = 0.0;
        }
    }
}

/// Rounds of smoothing of the riders' weights along their pieces.
const RIDER_SMOOTHING: usize = 4;

/// The mean length of the edges at vertex `v`.
fn mean_edge_at(mesh: &ObjMesh, v: u32) -> f32 {
    let (mut sum, mut n) = (0.0f32, 0.0f32);
    for t in &mesh.triangles {
        if let Some(k) = t.iter().position(|x| *x == v) {
            for other in [t[(k + 1) % 3], t[(k + 2) % 3]] {
                if let (Some(a), Some(b)) = (mesh.positions.get(v as usize), mesh.positions.get(other as usize)) {
                    sum += Vec3::from(*a).distance(Vec3::from(*b));
                    n += 1.0;
                }
            }
        }
    }
    if n > 0.0 { sum / n } else { 0.0 }
}

/// The jaw's hinge: at the height of the bottom of the nose (where the jaw's joint sits, level
/// with the ear canal), just in front of the ears (or two mouth widths behind the chin without
/// them); and its distance from the chin in the mid-plane.
fn jaw_hinge(mesh: &ObjMesh, map: &FeaturePointMap, fapu: &FapuDistances) -> Option<([f32; 3], f32)> {
    let chin = map.position(mesh, fp(2, 1)).ok()?;
    let nose = map.position(mesh, fp(9, 15)).ok()?;
    let ears: Vec<[f32; 3]> = [fp(10, 1), fp(10, 2), fp(10, 5), fp(10, 6), fp(10, 7), fp(10, 8), fp(10, 9), fp(10, 10)]
        .iter()
        .filter_map(|id| map.position(mesh, *id).ok())
        .collect();
    let z = match ears.iter().map(|p| p[2]).fold(f32::NEG_INFINITY, f32::max) {
        front if front.is_finite() => front + 0.1 * fapu.mw0,
        _ => chin[2] - 2.0 * fapu.mw0,
    };
    let hinge = [chin[0], nose[1], z];
    let lever = ((chin[1] - hinge[1]).powi(2) + (chin[2] - hinge[2]).powi(2)).sqrt();
    (lever > 0.1 * fapu.mw0).then_some((hinge, lever))
}

/// open_jaw's weights: 0 at the lip line rising to 1 at the chin (smoothstep), on the jaw, the
/// lower lip, the lower teeth (1) and the tongue (0.5).
fn jaw_weights(mesh: &ObjMesh, map: &FeaturePointMap, parts: &[Part]) -> Result<Vec<(u32, f32)>, FaceError> {
    let line = LipLine::new(mesh, map)?;
    // Towards the ears (where the jaw part ends) the weight fades out over 0.4 MW0, so the
    // jaw's back edge does not tear from the skin behind it.
    let fapu = map.measure_fapu(mesh)?;
    let ear_z = [fp(10, 1), fp(10, 2)]
        .iter()
        .filter_map(|id| map.position(mesh, *id).ok())
        .map(|e| e[2])
        .fold(f32::NEG_INFINITY, f32::max);
    let back_fade = |z: f32| {
        if !ear_z.is_finite() {
            return 1.0;
        }
        super::smoothstep((z - ear_z) / (0.4 * fapu.mw0))
    };
    let chin_point = map.position(mesh, fp(2, 1))?;
    let chin = chin_point[1];
    let span = (line.y_at(chin_point[0]) - chin).max(1e-6);
    Ok(parts
        .iter()
        .enumerate()
        .filter_map(|(v, part)| {
            let w = match part {
                Part::LowerTeeth => 1.0,
                Part::Tongue => 0.5,
                Part::Jaw | Part::LowerLip => {
                    let x = mesh.positions[v];
                    let s = ((line.y_at(x[0]) - x[1]) / span).clamp(0.0, 1.0);
                    s * s * (3.0 - 2.0 * s) * back_fade(x[2])
                }
                _ => 0.0,
            };
            (w > 0.0).then_some((v as u32, w))
        })
        .collect())
}

mod brow_chain;
mod limits;
#[cfg(test)]
mod tests;
