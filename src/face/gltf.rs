//! glTF 2.0 meshes (`.glb`, or `.gltf` with its `.bin` beside it) read into the same
//! [`ObjMesh`] the rest of the face code uses. Vertices are numbered in document order: every
//! triangle primitive of every mesh of the default scene's nodes, depth first, each primitive's
//! vertices in its own order, with the node transforms applied. A feature-point map indexes that
//! numbering. Each primitive becomes a group named after its mesh (and the mesh's index), so
//! "teeth", "tongue" and "eye" meshes are recognised as for OBJ groups.

use std::path::Path;

use super::obj::{ObjGroup, ObjMesh};

/// Why a glTF file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    /// The file or a buffer could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Not valid glTF.
    #[error("{}: not a valid glTF 2.0 file: {message}", path.display())]
    Invalid {
        /// The file.
        path: std::path::PathBuf,
        /// What the parser said.
        message: String,
    },
    /// Something this reader does not handle.
    #[error("{}: {message}", path.display())]
    Unsupported {
        /// The file.
        path: std::path::PathBuf,
        /// What.
        message: String,
    },
}

/// The largest glTF file (and buffer) read: a face, not a city.
const MAX_BYTES: u64 = 512 << 20;

/// Reads a `.glb` or `.gltf` file.
pub fn read_gltf(path: &Path) -> Result<ObjMesh, GltfError> {
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| GltfError::Io { path: p, source }
    };
    let bytes = read_bounded(path).map_err(io(path))?;
    let gltf = gltf::Gltf::from_slice(&bytes)
        .map_err(|e| GltfError::Invalid { path: path.to_path_buf(), message: e.to_string() })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut buffers: Vec<Vec<u8>> = Vec::new();
    for buffer in gltf.buffers() {
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| GltfError::Invalid {
                path: path.to_path_buf(),
                message: "the binary chunk is missing".into(),
            })?,
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                return Err(GltfError::Unsupported {
                    path: path.to_path_buf(),
                    message: "buffers embedded as data: URIs are not supported; export as .glb or with a separate .bin"
                        .into(),
                });
            }
            gltf::buffer::Source::Uri(uri) => {
                let p = dir.join(uri);
                read_bounded(&p).map_err(io(&p))?
            }
        };
        if data.len() < buffer.length() {
            return Err(GltfError::Invalid {
                path: path.to_path_buf(),
                message: format!("buffer {} has {} bytes, {} declared", buffer.index(), data.len(), buffer.length()),
            });
        }
        buffers.push(data);
    }
    let mut mesh = ObjMesh::default();
    let scene = gltf.default_scene().or_else(|| gltf.scenes().next());
    let roots: Vec<gltf::Node> = match scene {
        Some(s) => s.nodes().collect(),
        None => gltf.nodes().collect(),
    };
    let identity = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];
    let mut stack: Vec<(gltf::Node, [[f32; 4]; 4])> = roots.into_iter().rev().map(|n| (n, identity)).collect();
    while let Some((node, parent)) = stack.pop() {
        let world = mul(parent, node.transform().matrix());
        if let Some(m) = node.mesh() {
            for primitive in m.primitives() {
                if primitive.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let reader = primitive.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
                let Some(positions) = reader.read_positions() else { continue };
                let base = mesh.positions.len() as u32;
                let count = positions.len() as u32;
                mesh.positions.extend(positions.map(|p| transform(world, p)));
                let indices: Vec<u32> = match reader.read_indices() {
                    Some(i) => i.into_u32().collect(),
                    None => (0..count).collect(),
                };
                if let Some(bad) = indices.iter().find(|i| **i >= count) {
                    return Err(GltfError::Invalid {
                        path: path.to_path_buf(),
                        message: format!("mesh {} indexes vertex {bad} of {count}", m.index()),
                    });
                }
                let first = mesh.triangles.len();
                for t in indices.chunks_exact(3) {
                    mesh.triangles.push([base + t[0], base + t[1], base + t[2]]);
                    mesh.triangle_texcoords.push([None; 3]);
                }
                let name = m.name().map_or_else(|| format!("mesh{}", m.index()), str::to_string);
                mesh.groups.push(ObjGroup { name, triangles: first..mesh.triangles.len() });
            }
        }
        for child in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((child, world));
        }
    }
    if mesh.triangles.is_empty() {
        return Err(GltfError::Unsupported {
            path: path.to_path_buf(),
            message: "no triangle meshes in the scene".into(),
        });
    }
    Ok(mesh)
}

fn read_bounded(path: &Path) -> std::io::Result<Vec<u8>> {
    let len = std::fs::metadata(path)?.len();
    if len > MAX_BYTES {
        return Err(std::io::Error::other(format!("{len} bytes, more than the {MAX_BYTES}-byte limit for a face")));
    }
    std::fs::read(path)
}

fn mul(a: [[f32; 4]; 4], b: [[f32; 4]; 4]) -> [[f32; 4]; 4] {
    // Column-major: (a b)[c][r] = sum_k a[k][r] b[c][k].
    std::array::from_fn(|c| std::array::from_fn(|r| (0..4).map(|k| a[k][r] * b[c][k]).sum()))
}

fn transform(m: [[f32; 4]; 4], p: [f32; 3]) -> [f32; 3] {
    std::array::from_fn(|r| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r])
}

/// Reads a face mesh by its extension: `.glb`/`.gltf` through glTF, anything else as OBJ.
pub fn read_mesh(path: &Path) -> Result<ObjMesh, String> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if ext == "glb" || ext == "gltf" {
        return read_gltf(path).map_err(|e| e.to_string());
    }
    let text = crate::clip::io::read_text_bounded(path, MAX_BYTES).map_err(|e| e.to_string())?;
    super::obj::parse_obj(&text).map_err(|e| e.with_path(path).to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A binary glTF holding one mesh, written by hand (positions f32, indices u32), with a
    /// node that moves it by `offset`.
    pub(crate) fn glb(positions: &[[f32; 3]], triangles: &[[u32; 3]], offset: [f32; 3]) -> Vec<u8> {
        let mut bin: Vec<u8> = positions.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
        let pos_len = bin.len();
        bin.extend(triangles.iter().flatten().flat_map(|i| i.to_le_bytes()));
        let idx_len = bin.len() - pos_len;
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for p in positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0,"translation":[{},{},{}]}}],"meshes":[{{"name":"head","primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],"buffers":[{{"byteLength":{}}}],"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{pos_len}}},{{"buffer":0,"byteOffset":{pos_len},"byteLength":{idx_len}}}],"accessors":[{{"bufferView":0,"componentType":5126,"count":{},"type":"VEC3","min":[{},{},{}],"max":[{},{},{}]}},{{"bufferView":1,"componentType":5125,"count":{},"type":"SCALAR"}}]}}"#,
            offset[0],
            offset[1],
            offset[2],
            bin.len(),
            positions.len(),
            lo[0],
            lo[1],
            lo[2],
            hi[0],
            hi[1],
            hi[2],
            triangles.len() * 3
        );
        let mut json = json.into_bytes();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend(b"glTF");
        out.extend(2u32.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        out.extend((json.len() as u32).to_le_bytes());
        out.extend(b"JSON");
        out.extend(&json);
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(&bin);
        out
    }

    #[test]
    fn the_makehuman_head_as_glb_reads_back_with_its_numbering_and_rigs_with_the_same_map() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman");
        let obj = read_mesh(&dir.join("makehuman_head.obj")).unwrap();
        let scratch = tempfile::tempdir().unwrap();
        let tmp = scratch.path();
        let path = tmp.join("head.glb");
        std::fs::write(&path, glb(&obj.positions, &obj.triangles, [0.0, 0.0, 0.0])).unwrap();
        let mesh = read_mesh(&path).unwrap();
        assert_eq!(mesh.positions, obj.positions);
        assert_eq!(mesh.triangles, obj.triangles);
        let map =
            crate::face::FeaturePointMap::parse(&std::fs::read_to_string(dir.join("makehuman_head.fp.json")).unwrap())
                .unwrap();
        assert_eq!(map.measure_fapu(&mesh).unwrap(), map.measure_fapu(&obj).unwrap());
        assert!(crate::face::FaceRig::new(&mesh, &map).is_ok());
    }

    #[test]
    fn node_transforms_apply_and_bad_files_are_clear_errors() {
        let scratch = tempfile::tempdir().unwrap();
        let tmp = scratch.path();
        let path = tmp.join("tri.glb");
        std::fs::write(&path, glb(&[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], &[[0, 1, 2]], [0.0, 0.0, 5.0]))
            .unwrap();
        let mesh = read_gltf(&path).unwrap();
        assert_eq!(mesh.positions[1], [1.0, 0.0, 5.0]);
        assert_eq!(mesh.groups[0].name, "head");
        let junk = tmp.join("junk.glb");
        std::fs::write(&junk, b"glTF\x02\0\0\0garbage").unwrap();
        let e = read_gltf(&junk).err().unwrap().to_string();
        assert!(e.contains("junk.glb") && e.contains("not a valid glTF"), "{e}");
        assert!(read_gltf(&tmp.join("missing.glb")).err().unwrap().to_string().contains("missing.glb"));
    }
}
