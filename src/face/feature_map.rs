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
        Ok(FeaturePointMap { points, parts, influences })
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
        format!("{{\n{}\n}}\n", entries.join(",\n"))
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

    fn makehuman() -> Option<(ObjMesh, FeaturePointMap)> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman");
        let obj = std::fs::read_to_string(dir.join("makehuman_head.obj")).ok()?;
        let map = std::fs::read_to_string(dir.join("makehuman_head.fp.json")).ok()?;
        Some((parse_obj(&obj).unwrap(), FeaturePointMap::parse(&map).unwrap()))
    }

    #[test]
    fn the_makehuman_head_reads_with_its_groups_and_measures_its_published_fapu() {
        let Some((mesh, map)) = makehuman() else { return };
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
