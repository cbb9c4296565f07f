//! Feature-point maps: which vertex of a mesh is each MPEG-4 feature point, as a JSON object
//! `{"2.1": 1621, "3.5": 4866, ...}` (the format of shared/faces), optionally with the vertex
//! sets of the face's parts (`"parts": {"upper_lip": [..], "jaw": [..]}`, overriding the ones
//! DynaFeX derives) and hand-tuned FAP influences (`"influences": {"3": [[vertex, weight], ..]}`,
//! replacing the computed column of that FAP) - `dynafex face-rig` writes both out so they can
//! be inspected and tuned. Also the FAPU measured on the
//! neutral mesh with the standard's single-axis distances (ES0 = 3.5.x - 3.6.x, IRISD0 =
//! 3.1.y - 3.3.y, ENS0 = 3.5.y - 9.15.y, MNS0 = 9.15.y - 2.2.y, MW0 = 8.3.x - 8.4.x).

use super::obj::ObjMesh;
use crate::diagnostics::SourceError;
use crate::mpeg4::{FapuDistances, FeaturePointId};
use glam::Vec3;
use std::collections::BTreeMap;
use thiserror::Error;

/// Errors of making a mesh MPEG-4 compliant.
#[derive(Debug, Error)]
pub enum FaceError {
    /// The map file is not valid.
    #[error("{0}")]
    Map(SourceError),
    /// A map entry names a vertex the mesh does not have.
    #[error("feature point {fp} names vertex {vertex}, but the mesh has {count} vertices")]
    NoSuchVertex {
        /// The point.
        fp: FeaturePointId,
        /// The vertex.
        vertex: u32,
        /// How many there are.
        count: usize,
    },
    /// A part set or influence names a vertex the mesh does not have.
    #[error("{what} names vertex {vertex}, but the mesh has {count} vertices")]
    NoSuchSetVertex {
        /// Which list.
        what: String,
        /// The vertex.
        vertex: u32,
        /// How many there are.
        count: usize,
    },
    /// A point needed for a FAPU is not in the map.
    #[error("feature point {0} is needed to measure the FAPUs but the map does not give it")]
    Missing(FeaturePointId),
    /// A FAPU distance comes out zero or negative.
    #[error("FAPU {name} measures {value} on this mesh: {hint}")]
    BadFapu {
        /// Which.
        name: &'static str,
        /// The value.
        value: f32,
        /// What to check.
        hint: &'static str,
    },
    /// A blendshape rig whose face cannot be found.
    #[error("{0}")]
    Rig(String),
}

/// The part names a map may give vertex sets for.
pub const PART_NAMES: [&str; 13] = [
    "skin",
    "upper_lip",
    "lower_lip",
    "jaw",
    "upper_lid_left",
    "upper_lid_right",
    "lower_lid_left",
    "lower_lid_right",
    "eye_left",
    "eye_right",
    "upper_teeth",
    "lower_teeth",
    "tongue",
];

/// Feature point -> vertex index, and optionally part vertex sets and FAP influences.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FeaturePointMap {
    /// The points given.
    pub points: BTreeMap<FeaturePointId, u32>,
    /// Vertex sets by part name (one of [`PART_NAMES`]); listed vertices take that part.
    pub parts: BTreeMap<String, Vec<u32>>,
    /// Hand-tuned influences by FAP number: (vertex, weight) pairs replacing the computed ones.
    pub influences: BTreeMap<u8, Vec<(u32, f32)>>,
    /// Where each point lay on the mesh the map was made on, so that it can be found again on
    /// a copy of that mesh numbered differently (a re-export).
    pub positions: BTreeMap<FeaturePointId, [f32; 3]>,
    /// The frame of the surface the map was made on, so that it can be laid on a copy in
    /// other units or axes (see [`super::align::SurfaceFrame`]).
    pub frame: Option<super::align::SurfaceFrame>,
}

impl FeaturePointMap {
    /// Parses the JSON map; unknown feature-point ids and non-integer vertices are errors with
    /// their line and column.
    pub fn parse(text: &str) -> Result<FeaturePointMap, FaceError> {
        let raw: BTreeMap<String, serde_json::Value> = serde_json::from_str(text)
            .map_err(|e| FaceError::Map(SourceError::new(e.line().max(1), e.column().max(1), e.to_string())))?;
        let locate = |key: &str, message: String| {
            let at = text.find(&format!("\"{key}\"")).unwrap_or(0);
            FaceError::Map(SourceError::at_offset(text, at, message))
        };
        let mut points = BTreeMap::new();
        let mut parts = BTreeMap::new();
        let mut influences = BTreeMap::new();
        let mut positions = BTreeMap::new();
        let mut frame = None;
        let vertex_of = |key: &str, v: &serde_json::Value| {
            v.as_u64()
                .filter(|v| *v <= u32::MAX as u64)
                .map(|v| v as u32)
                .ok_or_else(|| locate(key, format!("{key}: expected a vertex index, found {v}")))
        };
        for (key, value) in raw {
            if key == "parts" {
                let table = value
                    .as_object()
                    .ok_or_else(|| locate(&key, "parts: expected an object of vertex lists".into()))?;
                for (name, list) in table {
                    if !PART_NAMES.contains(&name.as_str()) {
                        return Err(locate(
                            name,
                            format!("unknown part {name:?}; parts are {}", PART_NAMES.join(", ")),
                        ));
                    }
                    let list = list
                        .as_array()
                        .ok_or_else(|| locate(name, format!("parts.{name}: expected a list of vertices")))?;
                    let vertices = list.iter().map(|v| vertex_of(name, v)).collect::<Result<Vec<u32>, _>>()?;
                    parts.insert(name.clone(), vertices);
                }
                continue;
            }
            if key == "frame" {
                let parsed = serde_json::from_value(value)
                    .map_err(|e| locate(&key, format!("frame: expected {{\"centre\", \"axes\", \"spread\"}}: {e}")))?;
                frame = Some(parsed);
                continue;
            }
            if key == "positions" {
                let table = value
                    .as_object()
                    .ok_or_else(|| locate(&key, "positions: expected an object of [x, y, z] by point".into()))?;
                for (point, xyz) in table {
                    let id: FeaturePointId = point.parse().map_err(|e: String| locate(point, e))?;
                    let bad = || locate(point, format!("positions.{point}: expected [x, y, z], found {xyz}"));
                    let list = xyz.as_array().filter(|l| l.len() == 3).ok_or_else(bad)?;
                    let mut p = [0.0f32; 3];
                    for (slot, c) in p.iter_mut().zip(list) {
                        *slot = c.as_f64().filter(|c| c.is_finite()).ok_or_else(bad)? as f32;
                    }
                    positions.insert(id, p);
                }
                continue;
            }
            if key == "influences" {
                let table = value
                    .as_object()
                    .ok_or_else(|| locate(&key, "influences: expected an object by FAP number".into()))?;
                for (fap, list) in table {
                    let n = fap.parse::<u8>().ok().filter(|n| (3..=68).contains(n)).ok_or_else(|| {
                        locate(fap, format!("influences: {fap:?} is not a low-level FAP number (3-68)"))
                    })?;
                    let list =
                        list.as_array().ok_or_else(|| locate(fap, format!("influences.{fap}: expected a list")))?;
                    let mut pairs = Vec::with_capacity(list.len());
                    for pair in list {
                        let bad =
                            || locate(fap, format!("influences.{fap}: expected [vertex, weight] pairs, found {pair}"));
                        let [v, w] = pair.as_array().map(Vec::as_slice).unwrap_or_default() else { return Err(bad()) };
                        let w = w.as_f64().filter(|w| w.is_finite()).ok_or_else(bad)?;
                        pairs.push((vertex_of(fap, v)?, w as f32));
                    }
                    influences.insert(n, pairs);
                }
                continue;
            }
            let id: FeaturePointId = key.parse().map_err(|e: String| locate(&key, e))?;
            let vertex = value
                .as_u64()
                .filter(|v| *v <= u32::MAX as u64)
                .ok_or_else(|| locate(&key, format!("feature point {key}: expected a vertex index, found {value}")))?;
            points.insert(id, vertex as u32);
        }
        Ok(FeaturePointMap { points, parts, influences, positions, frame })
    }

    /// Writes the map as JSON (points in standard order, then parts and influences if any).
    pub fn to_json(&self) -> String {
        let mut entries: Vec<String> = self.points.iter().map(|(id, v)| format!(" \"{id}\": {v}")).collect();
        let list = |v: &[u32]| v.iter().map(u32::to_string).collect::<Vec<_>>().join(", ");
        if !self.parts.is_empty() {
            let parts: Vec<String> =
                self.parts.iter().map(|(name, v)| format!("  \"{name}\": [{}]", list(v))).collect();
            entries.push(format!(" \"parts\": {{\n{}\n }}", parts.join(",\n")));
        }
        if !self.influences.is_empty() {
            let cols: Vec<String> = self
                .influences
                .iter()
                .map(|(n, pairs)| {
                    let pairs: Vec<String> = pairs.iter().map(|(v, w)| format!("[{v}, {w}]")).collect();
                    format!("  \"{n}\": [{}]", pairs.join(", "))
                })
                .collect();
            entries.push(format!(" \"influences\": {{\n{}\n }}", cols.join(",\n")));
        }
        if !self.positions.is_empty() {
            let rows: Vec<String> =
                self.positions.iter().map(|(id, p)| format!("  \"{id}\": [{}, {}, {}]", p[0], p[1], p[2])).collect();
            entries.push(format!(" \"positions\": {{\n{}\n }}", rows.join(",\n")));
        }
        if let Some(frame) = &self.frame
            && let Ok(text) = serde_json::to_string(frame)
        {
            entries.push(format!(" \"frame\": {text}"));
        }
        format!("{{\n{}\n}}\n", entries.join(",\n"))
    }

    /// The map with every point's position on `mesh` recorded (what a saved map carries).
    pub fn with_positions(&self, mesh: &ObjMesh) -> FeaturePointMap {
        let mut map = self.clone();
        map.positions =
            self.points.iter().filter_map(|(id, v)| mesh.positions.get(*v as usize).map(|p| (*id, *p))).collect();
        map.frame = super::align::surface_frame(&mesh.positions, &mesh.triangles);
        map
    }

    /// The map made to fit `mesh`: as it is when its vertices are where it says its points
    /// were; else (a copy of its mesh numbered differently) each point found again at the
    /// vertex nearest its recorded position, with a note saying so. A copy in other units or
    /// axes (centimetres y-up re-exported in metres z-up) is fitted first: the recorded points
    /// are carried by the similarity that lays them on the mesh. Refused when the points do not
    /// lie on this mesh (another head). Vertex sets and influences, which name vertices by
    /// number, do not carry over.
    pub fn fitted_to(&self, mesh: &ObjMesh) -> Result<(FeaturePointMap, Option<String>), FaceError> {
        let (lo, hi) = super::pieces::bounds(&mesh.positions);
        let size = ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt().max(1e-12);
        let fits = self.positions.is_empty()
            || self.positions.iter().all(|(id, p)| {
                self.points
                    .get(id)
                    .and_then(|v| mesh.positions.get(*v as usize))
                    .is_some_and(|q| Vec3::from(*p).distance(Vec3::from(*q)) <= 1e-5 * size)
            });
        if fits {
            self.validate(mesh)?;
            return Ok((self.clone(), None));
        }
        let tree = super::nearest::VertexTree::all(&mesh.positions);
        let median_gap = |positions: &BTreeMap<FeaturePointId, [f32; 3]>| {
            let mut gaps: Vec<f32> = positions.values().filter_map(|p| tree.nearest(*p)).map(|n| n.1 / size).collect();
            gaps.sort_by(f32::total_cmp);
            gaps.get(gaps.len() / 2).copied().unwrap_or(f32::INFINITY)
        };
        let mut positions = self.positions.clone();
        let mut fitted = None;
        let median = median_gap(&positions);
        if median > 0.005 {
            // Another head, or this one in other units or axes: a copy's points lie on it
            // exactly once fitted (within a thousandth of its size), another head's do not.
            let points: Vec<[f32; 3]> = positions.values().copied().collect();
            let starts = match (&self.frame, super::align::surface_frame(&mesh.positions, &mesh.triangles)) {
                (Some(old), Some(new)) => super::align::starts_from_frames(old, &new),
                _ => super::align::starts_from_bounds(&points, (lo, hi)),
            };
            if let Some((s, left)) = super::align::fit_to_mesh(&points, &tree, &starts)
                && left <= 0.001 * f64::from(size)
            {
                positions = positions.iter().map(|(id, p)| (*id, s.apply(*p))).collect();
                fitted = Some(s);
            }
            if fitted.is_none() {
                return Err(FaceError::Rig(format!(
                    "the map's feature points do not lie on this mesh, even scaled, turned and moved (the median is {:.1}% of the head's size from the nearest vertex): is it another head?",
                    100.0 * median
                )));
            }
        }
        let frame =
            if fitted.is_some() { super::align::surface_frame(&mesh.positions, &mesh.triangles) } else { self.frame };
        let mut map = FeaturePointMap { positions: positions.clone(), frame, ..FeaturePointMap::default() };
        let mut worst = 0.0f32;
        // A point with no vertex near it (a loose vertex an exporter dropped) is left out rather
        // than put on a wrong vertex: a point the rig needs then says so by name.
        let mut dropped = Vec::new();
        for (id, p) in &positions {
            let Some((v, gap)) = tree.nearest(*p) else { continue };
            let gap = gap / size;
            if gap > 0.01 {
                dropped.push(id.to_string());
            } else {
                worst = worst.max(gap);
                map.points.insert(*id, v);
            }
        }
        let how = match fitted {
            Some(s) => {
                let (degrees, axis) = s.turn_degrees();
                let turned = if degrees < 0.5 {
                    String::new()
                } else {
                    format!(", turned {degrees:.0} degrees about ({:.2}, {:.2}, {:.2})", axis.x, axis.y, axis.z)
                };
                format!(" after fitting the map to it (scaled by {:.4}{turned}, moved)", s.scale)
            }
            None => String::new(),
        };
        let note = format!(
            "the map's vertex numbers do not fit this mesh: {} feature points were found again by position{how} (worst {:.2}% of the head's size off){}{}",
            map.points.len(),
            100.0 * worst,
            if dropped.is_empty() {
                String::new()
            } else {
                let (has, was) = if dropped.len() == 1 { ("has", "it and was") } else { ("have", "them and were") };
                format!("; {} {has} no vertex near {was} left out", dropped.join(", "))
            },
            if self.parts.is_empty() && self.influences.is_empty() {
                ""
            } else {
                "; its vertex sets and influences were left out"
            }
        );
        Ok((map, Some(note)))
    }

    /// Checks every vertex exists in `mesh`.
    pub fn validate(&self, mesh: &ObjMesh) -> Result<(), FaceError> {
        let count = mesh.positions.len();
        for (fp, v) in &self.points {
            if *v as usize >= count {
                return Err(FaceError::NoSuchVertex { fp: *fp, vertex: *v, count });
            }
        }
        let listed = self.parts.iter().flat_map(|(name, vs)| vs.iter().map(move |v| (format!("part {name}"), *v)));
        let weighted = self
            .influences
            .iter()
            .flat_map(|(n, pairs)| pairs.iter().map(move |(v, _)| (format!("the influence of FAP {n}"), *v)));
        for (what, v) in listed.chain(weighted) {
            if v as usize >= count {
                return Err(FaceError::NoSuchSetVertex { what, vertex: v, count });
            }
        }
        Ok(())
    }

    /// The position of a feature point on `mesh`.
    pub fn position(&self, mesh: &ObjMesh, fp: FeaturePointId) -> Result<[f32; 3], FaceError> {
        let v = *self.points.get(&fp).ok_or(FaceError::Missing(fp))?;
        mesh.positions.get(v as usize).copied().ok_or(FaceError::NoSuchVertex {
            fp,
            vertex: v,
            count: mesh.positions.len(),
        })
    }

    /// Measures the five FAPU reference distances on the neutral mesh.
    pub fn measure_fapu(&self, mesh: &ObjMesh) -> Result<FapuDistances, FaceError> {
        let p = |g: u8, i: u8| self.position(mesh, FeaturePointId { group: g, index: i });
        let es0 = p(3, 5)?[0] - p(3, 6)?[0];
        let irisd0 = p(3, 1)?[1] - p(3, 3)?[1];
        let ens0 = p(3, 5)?[1] - p(9, 15)?[1];
        let mns0 = p(9, 15)?[1] - p(2, 2)?[1];
        let mw0 = p(8, 3)?[0] - p(8, 4)?[0];
        for (name, value, hint) in [
            ("ES0", es0, "3.5 (left pupil) must lie at larger x (the face's left) than 3.6"),
            ("IRISD0", irisd0, "3.1 (upper lid) must lie above 3.3 (lower lid) with the eyes open"),
            ("ENS0", ens0, "3.5 (pupil) must lie above 9.15 (bottom of the nose); is +y up?"),
            ("MNS0", mns0, "9.15 (bottom of the nose) must lie above 2.2 (inner upper lip)"),
            ("MW0", mw0, "8.3 (left lip corner) must lie at larger x than 8.4"),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(FaceError::BadFapu { name, value, hint });
            }
        }
        FapuDistances::new(irisd0, es0, ens0, mns0, mw0).map_err(|_| FaceError::BadFapu {
            name: "FAPU",
            value: 0.0,
            hint: "distances must be positive",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::obj::parse_obj;
    use std::path::Path;

    fn bundled(folder: &str, stem: &str) -> (ObjMesh, FeaturePointMap) {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces").join(folder);
        let mesh = parse_obj(&std::fs::read_to_string(dir.join(format!("{stem}.obj"))).unwrap()).unwrap();
        let map =
            FeaturePointMap::parse(&std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))).unwrap()).unwrap();
        (mesh, map)
    }

    #[test]
    fn a_map_with_positions_finds_its_points_on_a_renumbered_copy_and_refuses_another_head() {
        let (mesh, map) = bundled("makehuman", "makehuman_head");
        let saved = FeaturePointMap::parse(&map.with_positions(&mesh).to_json()).unwrap();
        assert_eq!(saved.positions.len(), map.points.len());
        // On its own mesh it fits as it is.
        let (same, note) = saved.fitted_to(&mesh).unwrap();
        assert!(note.is_none());
        assert_eq!(same.points, map.points);
        // The same mesh numbered backwards (as a re-export renumbers it).
        let n = mesh.positions.len() as u32;
        let mut copy = mesh.clone();
        copy.positions.reverse();
        for t in &mut copy.triangles {
            *t = t.map(|v| n - 1 - v);
        }
        let (found, note) = saved.fitted_to(&copy).unwrap();
        assert!(note.unwrap().contains("found again by position"));
        for (id, v) in &map.points {
            assert_eq!(copy.positions[found.points[id] as usize], mesh.positions[*v as usize], "{id}");
        }
        assert_eq!(found.measure_fapu(&copy).unwrap(), map.measure_fapu(&mesh).unwrap());
        // A point whose vertex the copy lost (far from every vertex left) is left out, named.
        let mut moved = saved.clone();
        let p = moved.positions.get_mut(&FeaturePointId { group: 9, index: 3 }).unwrap();
        p[2] += 10.0;
        let (found, note) = moved.fitted_to(&copy).unwrap();
        assert!(note.unwrap().contains("9.3 has no vertex near it and was left out"));
        assert!(!found.points.contains_key(&FeaturePointId { group: 9, index: 3 }));
        // Another head is not this one.
        let (other, _) = bundled("dynafex", "dynafex_head");
        let e = saved.fitted_to(&other).err().unwrap().to_string();
        assert!(e.contains("do not lie on this mesh"), "{e}");
    }

    #[test]
    fn a_map_is_fitted_to_its_head_in_other_units_and_axes_and_still_refuses_another_head() {
        let (mesh, map) = bundled("makehuman", "makehuman_head");
        let saved = FeaturePointMap::parse(&map.with_positions(&mesh).to_json()).unwrap();
        // The head as a re-export writes it: in metres (the OBJ is in decimetres), z-up (a
        // quarter turn about x), moved, and numbered backwards.
        let turn = glam::DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2);
        let moved = |p: [f32; 3]| {
            let q = turn * glam::DVec3::from(p.map(f64::from)) * 0.1 + glam::DVec3::new(0.3, -2.0, 0.05);
            q.to_array().map(|c| c as f32)
        };
        let n = mesh.positions.len() as u32;
        let mut copy = mesh.clone();
        copy.positions = mesh.positions.iter().rev().map(|p| moved(*p)).collect();
        for t in &mut copy.triangles {
            *t = t.map(|v| n - 1 - v);
        }
        let (found, note) = saved.fitted_to(&copy).unwrap();
        let note = note.unwrap();
        assert!(note.contains("after fitting the map to it (scaled by 0.1000, turned 90 degrees"), "{note}");
        for (id, v) in &map.points {
            assert_eq!(found.points[id], n - 1 - v, "{id}");
        }
        // The points it saves are where they are on this mesh now.
        let p = FeaturePointId { group: 2, index: 1 };
        assert_eq!(found.positions[&p], copy.positions[found.points[&p] as usize]);
        // A copy in centimetres with its axes kept (as a glTF reader gives it once its node
        // transform is applied) measures the same face, a hundredth the size.
        let mut metres = mesh.clone();
        metres.positions = mesh.positions.iter().map(|p| p.map(|c| 0.01 * c + 0.5)).collect();
        let (found, note) = saved.fitted_to(&metres).unwrap();
        assert!(note.unwrap().contains("scaled by 0.0100"));
        assert_eq!(found.points, map.points);
        let (a, b) = (found.measure_fapu(&metres).unwrap(), map.measure_fapu(&mesh).unwrap());
        assert!((a.mw0 / b.mw0 - 0.01).abs() < 1e-5 && (a.es0 / b.es0 - 0.01).abs() < 1e-5, "{a:?} {b:?}");
        // Another head, even scaled and turned to fit as well as it can, is not this one.
        let (other, _) = bundled("dynafex", "dynafex_head");
        let mut other_moved = other.clone();
        other_moved.positions = other.positions.iter().map(|p| moved(*p)).collect();
        for head in [&other, &other_moved] {
            let e = saved.fitted_to(head).err().unwrap().to_string();
            assert!(e.contains("even scaled, turned and moved"), "{e}");
        }
    }

    fn makehuman() -> (ObjMesh, FeaturePointMap) {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman");
        let obj = std::fs::read_to_string(dir.join("makehuman_head.obj")).unwrap();
        let map = std::fs::read_to_string(dir.join("makehuman_head.fp.json")).unwrap();
        (parse_obj(&obj).unwrap(), FeaturePointMap::parse(&map).unwrap())
    }

    #[test]
    fn the_makehuman_head_reads_with_its_groups_and_measures_its_published_fapu() {
        let (mesh, map) = makehuman();
        assert_eq!(mesh.positions.len(), 5704);
        let groups: Vec<&str> = mesh.groups.iter().map(|g| g.name.as_str()).collect();
        assert_eq!(groups, vec!["head", "teeth_upper", "teeth_lower", "tongue", "eye_l", "eye_r"]);
        assert_eq!(map.points.len(), 72);
        map.validate(&mesh).unwrap();
        // shared/faces/README.md gives these (decimetres).
        let f = map.measure_fapu(&mesh).unwrap();
        for (got, want) in [(f.es0, 0.6155), (f.irisd0, 0.0917), (f.ens0, 0.5215), (f.mns0, 0.1635), (f.mw0, 0.5336)] {
            assert!((got - want).abs() < 1e-4, "{got} vs {want}");
        }
        // The pupils lie on the eyeball groups.
        let left_eye = mesh.group_vertices("eye_l");
        assert!(left_eye.binary_search(&map.points[&"3.5".parse().unwrap()]).is_ok());
        assert_eq!(FeaturePointMap::parse(&map.to_json()).unwrap(), map);
    }

    #[test]
    fn bad_maps_say_which_point_is_wrong() {
        let mesh = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        let map = FeaturePointMap::parse("{\"2.1\": 7}").unwrap();
        assert!(matches!(map.validate(&mesh), Err(FaceError::NoSuchVertex { vertex: 7, .. })));
        let e = FeaturePointMap::parse("{\n \"2.1\": 1,\n \"12.1\": 2\n}").unwrap_err();
        assert!(e.to_string().starts_with("3:2:"), "{e}");
        assert!(matches!(FeaturePointMap::parse("{\"2.1\": -1}"), Err(FaceError::Map(_))));
        let flat = FeaturePointMap::parse(
            "{\"3.5\": 0, \"3.6\": 0, \"3.1\": 0, \"3.3\": 0, \"9.15\": 0, \"2.2\": 0, \"8.3\": 0, \"8.4\": 0}",
        )
        .unwrap();
        assert!(matches!(flat.measure_fapu(&mesh), Err(FaceError::BadFapu { name: "ES0", .. })));
        let missing = FeaturePointMap::parse("{\"3.5\": 1}").unwrap();
        assert!(matches!(missing.measure_fapu(&mesh), Err(FaceError::Missing(_))));
    }
}
