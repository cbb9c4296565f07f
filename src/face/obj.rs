//! Wavefront OBJ reading that keeps the file's vertex numbering: feature-point maps name
//! vertices by their index in the OBJ's `v` list, and tobj renumbers vertices per group (checked
//! on the MakeHuman head), so faces are read here directly. Reads `v`, `vt`, `f` (any of the
//! `v`, `v/vt`, `v//vn`, `v/vt/vn` forms, negative indices, polygons fanned into triangles),
//! `g`/`o` groups, `usemtl` materials (a run of one material is a group of its own, named after
//! it, so a head whose parts are materials has them as parts) and `mtllib`; other statements are
//! skipped. Errors give line and column; the size is bounded. `read_obj_scene` reads a file with
//! its `.mtl` libraries and colours each vertex by its material.

use crate::diagnostics::SourceError;

/// The largest OBJ accepted (a face, even a dense one, is far smaller).
pub const MAX_OBJ_BYTES: usize = 512 * 1024 * 1024;

/// A named group of triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjGroup {
    /// The `g` or `o` name ("default" before any), with the `usemtl` material after it when one
    /// is in use ("head teeth_lower"; the material alone when there is no group).
    pub name: String,
    /// The `usemtl` material of these triangles, if any.
    pub material: Option<String>,
    /// Indices into `ObjMesh::triangles`.
    pub triangles: std::ops::Range<usize>,
}

/// The geometry of an OBJ file, in the file's vertex numbering (0-based).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjMesh {
    /// Vertex positions, `v` lines in order.
    pub positions: Vec<[f32; 3]>,
    /// Texture coordinates, `vt` lines in order.
    pub texcoords: Vec<[f32; 2]>,
    /// Triangles as position indices.
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle corner, the texture coordinate index (when the face gave one).
    pub triangle_texcoords: Vec<[Option<u32>; 3]>,
    /// Groups, in file order; together they cover every triangle.
    pub groups: Vec<ObjGroup>,
    /// The material libraries the file names (`mtllib`), as written.
    pub material_libraries: Vec<String>,
}

fn floats<const N: usize>(line_no: usize, line: &str, fields: &[&str], what: &str) -> Result<[f32; N], SourceError> {
    let mut out = [0.0f32; N];
    for (k, slot) in out.iter_mut().enumerate() {
        let Some(tok) = fields.get(k + 1) else {
            return Err(SourceError::new(line_no, line.len() + 1, format!("{what} needs {N} numbers")));
        };
        let col = line.find(tok).map_or(1, |b| line[..b].chars().count() + 1);
        *slot = tok
            .parse::<f32>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| SourceError::new(line_no, col, format!("expected a number in {what}, found '{tok}'")))?;
    }
    Ok(out)
}

/// Resolves a 1-based (or negative, relative) OBJ index against `count` items.
fn resolve(index: &str, count: usize, line_no: usize, col: usize, what: &str) -> Result<u32, SourceError> {
    let i: i64 = index
        .parse()
        .map_err(|_| SourceError::new(line_no, col, format!("expected a {what} index, found '{index}'")))?;
    let resolved = if i > 0 { i - 1 } else { count as i64 + i };
    if i == 0 || resolved < 0 || resolved >= count as i64 {
        return Err(SourceError::new(
            line_no,
            col,
            format!("{what} index {i} does not exist ({count} defined so far)"),
        ));
    }
    Ok(resolved as u32)
}

/// A group's name: its `g`/`o` name, the material after it when one is in use.
fn group_label(group: &str, material: Option<&str>) -> String {
    match material {
        Some(m) if group == "default" => m.to_string(),
        Some(m) => format!("{group} {m}"),
        None => group.to_string(),
    }
}

/// Ends the run of triangles from `start` as a group (none when the run is empty).
fn close_group(mesh: &mut ObjMesh, group: &str, material: Option<&str>, start: usize) {
    if mesh.triangles.len() > start {
        mesh.groups.push(ObjGroup {
            name: group_label(group, material),
            material: material.map(str::to_string),
            triangles: start..mesh.triangles.len(),
        });
    }
}

/// The diffuse colours (`Kd`) and colour textures (`map_Kd`, as written) of a `.mtl` file's
/// materials, by name.
pub fn parse_mtl(text: &str) -> std::collections::HashMap<String, ([f32; 3], Option<String>)> {
    let mut out = std::collections::HashMap::new();
    let mut current: Option<String> = None;
    for raw in text.lines() {
        let line = raw.split('#').next().unwrap_or("");
        let fields: Vec<&str> = line.split_whitespace().collect();
        match (fields.first().copied(), &current) {
            (Some("newmtl"), _) => {
                let name = fields.get(1).map_or("default", |s| s).to_string();
                out.insert(name.clone(), ([0.8, 0.8, 0.8], None));
                current = Some(name);
            }
            (Some("Kd"), Some(name)) => {
                let v: Vec<f32> =
                    fields[1..].iter().filter_map(|t| t.parse().ok()).filter(|v: &f32| v.is_finite()).collect();
                if let (Some(entry), [r, g, b, ..]) = (out.get_mut(name), v.as_slice()) {
                    entry.0 = [r.clamp(0.0, 1.0), g.clamp(0.0, 1.0), b.clamp(0.0, 1.0)];
                }
            }
            (Some("map_Kd"), Some(name)) => {
                // The file name is the last field (options such as `-s 1 1 1` come first).
                if let (Some(entry), Some(file)) = (out.get_mut(name), fields.last().filter(|_| fields.len() > 1)) {
                    entry.1 = Some(file.to_string());
                }
            }
            _ => {}
        }
    }
    out
}

/// Parses OBJ text.
pub fn parse_obj(text: &str) -> Result<ObjMesh, SourceError> {
    if text.len() > MAX_OBJ_BYTES {
        return Err(SourceError::new(1, 1, format!("the file is larger than {MAX_OBJ_BYTES} bytes")));
    }
    let mut mesh = ObjMesh::default();
    let mut group_name = "default".to_string();
    let mut material: Option<String> = None;
    let mut group_start = 0usize;
    for (i, raw) in text.lines().enumerate() {
        let n = i + 1;
        let line = raw.split('#').next().unwrap_or("");
        let fields: Vec<&str> = line.split_whitespace().collect();
        let Some(&keyword) = fields.first() else { continue };
        match keyword {
            "v" => mesh.positions.push(floats::<3>(n, line, &fields, "a vertex")?),
            "vt" => {
                let uv = floats::<2>(n, line, &fields, "a texture coordinate")?;
                mesh.texcoords.push(uv);
            }
            "f" => {
                if fields.len() < 4 {
                    return Err(SourceError::new(
                        n,
                        1,
                        format!("a face needs at least 3 corners, found {}", fields.len() - 1),
                    ));
                }
                let mut corners = Vec::with_capacity(fields.len() - 1);
                for tok in &fields[1..] {
                    let col = line.find(tok).map_or(1, |b| line[..b].chars().count() + 1);
                    let mut parts = tok.split('/');
                    let v = resolve(parts.next().unwrap_or(""), mesh.positions.len(), n, col, "vertex")?;
                    let vt = match parts.next() {
                        Some(t) if !t.is_empty() => {
                            Some(resolve(t, mesh.texcoords.len(), n, col, "texture coordinate")?)
                        }
                        _ => None,
                    };
                    corners.push((v, vt));
                }
                for k in 1..corners.len() - 1 {
                    let (a, b, c) = (corners[0], corners[k], corners[k + 1]);
                    mesh.triangles.push([a.0, b.0, c.0]);
                    mesh.triangle_texcoords.push([a.1, b.1, c.1]);
                }
            }
            "g" | "o" | "usemtl" => {
                close_group(&mut mesh, &group_name, material.as_deref(), group_start);
                let value = fields.get(1).map_or("default", |s| s).to_string();
                if keyword == "usemtl" {
                    material = Some(value);
                } else {
                    group_name = value;
                }
                group_start = mesh.triangles.len();
            }
            "mtllib" => mesh.material_libraries.extend(fields[1..].iter().map(|s| s.to_string())),
            _ => {}
        }
    }
    close_group(&mut mesh, &group_name, material.as_deref(), group_start);
    if mesh.positions.is_empty() || mesh.triangles.is_empty() {
        return Err(SourceError::new(text.lines().count().max(1), 1, "the OBJ has no faces"));
    }
    Ok(mesh)
}

/// An OBJ file read with its materials.
#[derive(Clone, Debug)]
pub struct ObjScene {
    /// The mesh.
    pub mesh: ObjMesh,
    /// The materials' colours and textures; `None` when the file names no material library.
    pub look: Option<super::Look>,
    /// What of the file could not be read (a missing library or texture).
    pub notes: Vec<String>,
}

/// An OBJ and its materials: each vertex takes its triangles' material's `Kd` times its
/// `map_Kd` texture at the vertex's texture coordinate (OBJ's origin bottom left), and the
/// textured triangles keep their corners' coordinates to be drawn per pixel.
pub fn read_obj_scene(path: &std::path::Path) -> Result<ObjScene, String> {
    let mesh = super::gltf::read_mesh(path)?;
    let mut notes = Vec::new();
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    let mut materials = std::collections::HashMap::new();
    for lib in &mesh.material_libraries {
        match crate::files::read_text_bounded(&dir.join(lib), MAX_OBJ_BYTES as u64) {
            Ok(text) => materials.extend(parse_mtl(&text)),
            Err(e) => notes.push(format!("material library not read: {e}")),
        }
    }
    if materials.is_empty() {
        return Ok(ObjScene { mesh, look: None, notes });
    }
    // Each texture file read once: its index among the images, or `None` when unreadable.
    let mut slots: std::collections::HashMap<String, Option<u32>> = std::collections::HashMap::new();
    let mut images: Vec<image::RgbaImage> = Vec::new();
    let mut colours = vec![None; mesh.positions.len()];
    let mut textured = vec![None; mesh.triangles.len()];
    let mut done = vec![false; mesh.positions.len()];
    let corner_uv = |t: usize, c: usize| {
        mesh.triangle_texcoords.get(t).and_then(|tc| tc[c]).and_then(|i| mesh.texcoords.get(i as usize))
    };
    for group in &mesh.groups {
        let Some((kd, map)) = group.material.as_ref().and_then(|m| materials.get(m)) else { continue };
        let slot = map.as_ref().and_then(|file| {
            *slots.entry(file.clone()).or_insert_with(|| match super::gltf::read_texture(&dir.join(file)) {
                Ok(t) => {
                    images.push(t);
                    Some(images.len() as u32 - 1)
                }
                Err(e) => {
                    notes.push(format!("texture not read: {e}"));
                    None
                }
            })
        });
        for t in group.triangles.clone() {
            if let Some(image) = slot
                && let (Some(a), Some(b), Some(c)) = (corner_uv(t, 0), corner_uv(t, 1), corner_uv(t, 2))
            {
                let uv = [[a[0], 1.0 - a[1]], [b[0], 1.0 - b[1]], [c[0], 1.0 - c[1]]];
                textured[t] = Some(super::TexturedTriangle { image, uv, factor: [[kd[0], kd[1], kd[2], 1.0]; 3] });
            }
            for c in 0..3 {
                let v = mesh.triangles[t][c] as usize;
                if done[v] {
                    continue;
                }
                done[v] = true;
                let mut colour = [kd[0], kd[1], kd[2], 1.0];
                if let (Some(image), Some(uv)) = (slot, corner_uv(t, c)) {
                    let texel = super::gltf::sample_srgb(&images[image as usize], [uv[0], 1.0 - uv[1]]);
                    for k in 0..3 {
                        colour[k] *= texel[k];
                    }
                }
                colours[v] = Some(colour);
            }
        }
    }
    let textures = (!images.is_empty()).then(|| super::Textures::new(images, textured));
    Ok(ObjScene { mesh, look: Some(super::Look { colours, textures }), notes })
}

impl ObjMesh {
    /// Writes the mesh as OBJ text with `positions` in place of its own (same numbering,
    /// groups and texture coordinates), e.g. a deformed pose to inspect in a 3D tool.
    pub fn write_with_positions(&self, positions: &[[f32; 3]]) -> String {
        use std::fmt::Write as _;
        let mut out = String::from("# written by dynafex\n");
        for p in positions {
            let _ = writeln!(out, "v {} {} {}", p[0], p[1], p[2]);
        }
        for t in &self.texcoords {
            let _ = writeln!(out, "vt {} {}", t[0], t[1]);
        }
        for g in &self.groups {
            let _ = writeln!(out, "g {}", g.name);
            for k in g.triangles.clone() {
                out.push('f');
                for c in 0..3 {
                    let v = self.triangles[k][c] + 1;
                    match self.triangle_texcoords.get(k).and_then(|t| t[c]) {
                        Some(t) => {
                            let _ = write!(out, " {v}/{}", t + 1);
                        }
                        None => {
                            let _ = write!(out, " {v}");
                        }
                    }
                }
                out.push('\n');
            }
        }
        out
    }

    /// The mesh with every triangle cut into four at its edge midpoints: the original vertices
    /// keep their numbers (so a feature-point map still fits), the new ones follow, groups keep
    /// their triangles (four each). For scale tests of the rig and the renderer; texture
    /// coordinates are dropped.
    pub fn subdivided(&self) -> ObjMesh {
        let mut positions = self.positions.clone();
        let mut midpoint: std::collections::HashMap<(u32, u32), u32> = std::collections::HashMap::new();
        let mut mid = |a: u32, b: u32, positions: &mut Vec<[f32; 3]>| -> u32 {
            let key = (a.min(b), a.max(b));
            *midpoint.entry(key).or_insert_with(|| {
                let (p, q) = (positions[a as usize], positions[b as usize]);
                positions.push([0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]), 0.5 * (p[2] + q[2])]);
                (positions.len() - 1) as u32
            })
        };
        let mut triangles = Vec::with_capacity(self.triangles.len() * 4);
        for &[a, b, c] in &self.triangles {
            let (ab, bc, ca) = (mid(a, b, &mut positions), mid(b, c, &mut positions), mid(c, a, &mut positions));
            triangles.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        let groups = self
            .groups
            .iter()
            .map(|g| ObjGroup {
                name: g.name.clone(),
                material: g.material.clone(),
                triangles: g.triangles.start * 4..g.triangles.end * 4,
            })
            .collect();
        ObjMesh {
            positions,
            texcoords: Vec::new(),
            triangle_texcoords: vec![[None; 3]; triangles.len()],
            triangles,
            groups,
            material_libraries: self.material_libraries.clone(),
        }
    }

    /// The vertices a group's triangles use, sorted.
    pub fn group_vertices(&self, name: &str) -> Vec<u32> {
        let mut v: Vec<u32> = self
            .groups
            .iter()
            .filter(|g| g.name == name)
            .flat_map(|g| self.triangles[g.triangles.clone()].iter().flatten().copied())
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// Area-weighted vertex normals (OBJ normals are not trusted: many faces ship none).
    pub fn vertex_normals(&self) -> Vec<[f32; 3]> {
        let mut out = Vec::new();
        vertex_normals_into(&self.positions, &self.triangles, &mut out);
        out
    }
}

/// Area-weighted normals of `positions` over `triangles`, into `out` (resized; no other
/// allocation), unit length, +z where a vertex has no area around it.
pub fn vertex_normals_into(positions: &[[f32; 3]], triangles: &[[u32; 3]], out: &mut Vec<[f32; 3]>) {
    face_normal_sums(positions, triangles, |v| v, out);
    normalise(out);
}

/// Sums each triangle's area-weighted normal into the slot `slot` gives each of its corners.
fn face_normal_sums(
    positions: &[[f32; 3]],
    triangles: &[[u32; 3]],
    slot: impl Fn(usize) -> usize,
    out: &mut Vec<[f32; 3]>,
) {
    out.clear();
    out.resize(positions.len(), [0.0; 3]);
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
        for &i in t {
            let o = &mut out[slot(i as usize)];
            o[0] += n[0];
            o[1] += n[1];
            o[2] += n[2];
        }
    }
}

/// Unit length, +z where a sum is zero.
fn normalise(normals: &mut [[f32; 3]]) {
    for n in normals.iter_mut() {
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        *n = if len > 0.0 { [n[0] / len, n[1] / len, n[2] / len] } else { [0.0, 0.0, 1.0] };
    }
}

/// Per vertex, the first vertex at exactly its position, or `None` when all differ.
pub fn coincident_vertices(positions: &[[f32; 3]]) -> Option<Vec<u32>> {
    let mut first: std::collections::HashMap<[u32; 3], u32> = std::collections::HashMap::with_capacity(positions.len());
    let welds: Vec<u32> =
        positions.iter().enumerate().map(|(v, p)| *first.entry(p.map(f32::to_bits)).or_insert(v as u32)).collect();
    (first.len() < positions.len()).then_some(welds)
}

/// [`vertex_normals_into`], with vertices that still coincide with their first copy (`welds`,
/// from [`coincident_vertices`] at rest) given one normal: the area-weighted sum over all their
/// triangles. Copies that a deformation has moved apart (lips closed at rest, opened now) keep
/// their own.
pub fn welded_normals_into(positions: &[[f32; 3]], triangles: &[[u32; 3]], welds: &[u32], out: &mut Vec<[f32; 3]>) {
    let together = |v: usize| {
        let c = welds[v] as usize;
        c != v && positions[c] == positions[v]
    };
    face_normal_sums(positions, triangles, |v| if together(v) { welds[v] as usize } else { v }, out);
    normalise(out);
    // A first copy comes before its others (and is never a copy itself), so it is final here.
    for v in 0..positions.len() {
        if together(v) {
            out[v] = out[welds[v] as usize];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copies_of_a_vertex_share_one_normal_until_they_move_apart() {
        // Two triangles folded along x = 0, each with its own copies of the shared edge.
        let mut positions =
            vec![[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 1.0]];
        let triangles = [[0, 1, 2], [3, 5, 4]];
        let welds = coincident_vertices(&positions).unwrap();
        assert_eq!(welds, vec![0, 1, 2, 0, 1, 5]);
        let mut n = Vec::new();
        vertex_normals_into(&positions, &triangles, &mut n);
        assert_ne!(n[0], n[3], "split, each copy has its face's normal");
        welded_normals_into(&positions, &triangles, &welds, &mut n);
        assert_eq!(n[0], n[3], "welded, one normal");
        assert!(n[0][0].abs() < 1e-6, "the mean of the two faces");
        // Moved apart, each keeps its own.
        positions[3][2] -= 0.5;
        welded_normals_into(&positions, &triangles, &welds, &mut n);
        assert_ne!(n[0], n[3]);
        assert!(coincident_vertices(&positions[..3]).is_none());
    }

    #[test]
    fn subdividing_keeps_the_vertex_numbers_and_quadruples_the_triangles() {
        let m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\ng a\nf 1 2 3\ng b\nf 2 4 3\n").unwrap();
        let s = m.subdivided();
        assert_eq!(&s.positions[..4], &m.positions[..]);
        assert_eq!(s.positions.len(), 4 + 5, "one new vertex per edge (5 edges, one shared)");
        assert_eq!(s.triangles.len(), 8);
        assert_eq!(s.groups[1].triangles, 4..8);
        assert!(s.positions.contains(&[0.5, 0.5, 0.0]));
    }

    #[test]
    fn faces_keep_the_file_numbering_and_polygons_become_fans() {
        let obj =
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\ng quad\nf 1/1 2/2 3/3 4\ng tri\nf -4 -3 -1\n";
        let m = parse_obj(obj).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 1, 3]]);
        assert_eq!(m.triangle_texcoords[0], [Some(0), Some(1), Some(2)]);
        assert_eq!(m.groups.iter().map(|g| g.name.as_str()).collect::<Vec<_>>(), vec!["quad", "tri"]);
        assert_eq!(m.group_vertices("quad"), vec![0, 1, 2, 3]);
        let n = m.vertex_normals();
        assert!(n.iter().all(|v| (v[2] - 1.0).abs() < 1e-6), "{n:?}");
    }

    #[test]
    fn a_written_mesh_reads_back_the_same() {
        let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\ng quad\nf 1/1 2/2 3/3 4\n";
        let m = parse_obj(obj).unwrap();
        let again = parse_obj(&m.write_with_positions(&m.positions)).unwrap();
        assert_eq!(again, m);
    }

    #[test]
    fn bad_files_are_located() {
        let e = parse_obj("v 0 0 0\nv 1 x 0\n").unwrap_err();
        assert_eq!((e.line, e.column), (2, 5));
        let e = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").unwrap_err();
        assert_eq!((e.line, e.column), (4, 7));
        assert!(e.message.contains("does not exist"));
        assert!(parse_obj("v 0 0 0\n").unwrap_err().message.contains("no faces"));
        assert!(parse_obj("v 0 0 0\nv 1 0 0\nf 1 2\n").is_err());
    }
}
