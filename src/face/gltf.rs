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

/// A morph target in the mesh's own vertex numbering.
#[derive(Clone, Debug, PartialEq)]
pub struct MorphTarget {
    /// Its name (`extras.targetNames`, else `MESH.targetK`).
    pub name: String,
    /// (vertex, displacement at weight 1) of every vertex it moves.
    pub deltas: Vec<(u32, [f32; 3])>,
}

/// Everything DynaFeX takes from a glTF file.
#[derive(Clone, Debug, Default)]
pub struct GltfScene {
    /// The triangles of every mesh of the scene, node transforms applied.
    pub mesh: ObjMesh,
    /// Morph targets, those of one name on several meshes merged (a face and its teeth that
    /// share a shape key); displacements turned by the node transforms.
    pub targets: Vec<MorphTarget>,
    /// The materials' look (base colour factor times vertex colours times base colour
    /// texture), when some primitive has a material or vertex colours.
    pub look: Option<super::Look>,
    /// What was read but is not used (skins, animations, textures), for the user.
    pub notices: Vec<String>,
}

/// Reads a `.glb` or `.gltf` file's triangles.
pub fn read_gltf(path: &Path) -> Result<ObjMesh, GltfError> {
    read_gltf_scene(path).map(|s| s.mesh)
}

/// The most vertices, triangles or target entries read from one file (a head, not a city).
const MAX_ELEMENTS: usize = 50_000_000;

/// Checks that every accessor's bytes lie inside its view and every view inside its buffer
/// (the parser checks references, not byte ranges).
fn check_ranges(gltf: &gltf::Gltf, buffers: &[Vec<u8>], path: &Path) -> Result<(), GltfError> {
    let invalid = |message: String| GltfError::Invalid { path: path.to_path_buf(), message };
    for view in gltf.views() {
        let have = buffers.get(view.buffer().index()).map_or(0, Vec::len);
        let end = view.offset().saturating_add(view.length());
        if end > have {
            return Err(invalid(format!("buffer view {} ends at byte {end}, past its buffer's {have}", view.index())));
        }
    }
    let check = |accessor: gltf::Accessor, view: Option<gltf::buffer::View>, offset: usize, size: usize| {
        let Some(view) = view else { return Ok(()) };
        let stride = view.stride().unwrap_or(size).max(size);
        let count = accessor.count();
        if count == 0 {
            return Err(invalid(format!("accessor {} has no elements", accessor.index())));
        }
        if count > MAX_ELEMENTS {
            return Err(invalid(format!("accessor {} claims {count} elements", accessor.index())));
        }
        let end = offset.checked_add((count - 1).saturating_mul(stride)).and_then(|e| e.checked_add(size));
        match end {
            Some(e) if e <= view.length() => Ok(()),
            _ => Err(invalid(format!(
                "accessor {} ({count} elements) runs past the end of buffer view {}",
                accessor.index(),
                view.index()
            ))),
        }
    };
    for accessor in gltf.accessors() {
        check(accessor.clone(), accessor.view(), accessor.offset(), accessor.size())?;
        if let Some(sparse) = accessor.sparse() {
            let n = sparse.count();
            if n > accessor.count() {
                return Err(invalid(format!("accessor {} has more sparse entries than elements", accessor.index())));
            }
            let indices = sparse.indices();
            let index_size = indices.index_type().size();
            let need = indices.offset() + n * index_size;
            if need > indices.view().length() {
                return Err(invalid(format!("accessor {}'s sparse indices run past their view", accessor.index())));
            }
            let values = sparse.values();
            if values.offset() + n * accessor.size() > values.view().length() {
                return Err(invalid(format!("accessor {}'s sparse values run past their view", accessor.index())));
            }
        }
    }
    Ok(())
}

/// Reads a `.glb` or `.gltf` file: triangles, morph targets, colours.
pub fn read_gltf_scene(path: &Path) -> Result<GltfScene, GltfError> {
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| GltfError::Io { path: p, source }
    };
    let invalid = |message: String| GltfError::Invalid { path: path.to_path_buf(), message };
    let bytes = read_bounded(path).map_err(io(path))?;
    // The gltf crate subtracts the header's size from the length the header claims unchecked
    // (a panic in a debug build, a wrap in a release one): a GLB claiming less is refused here.
    if let Some(claimed) = bytes.strip_prefix(b"glTF").and_then(|b| b.get(4..8))
        && let Ok(claimed) = <[u8; 4]>::try_from(claimed).map(u32::from_le_bytes)
        && claimed < 12
    {
        return Err(invalid(format!("the GLB header claims a length of {claimed} bytes, less than the header's 12")));
    }
    // The gltf crate's validation indexes some arrays unchecked (a POSITION accessor out of
    // range panics in 1.4.1): a panic while it reads the file is the file's error, not ours.
    let parsed = std::panic::catch_unwind(|| gltf::Gltf::from_slice(&bytes))
        .map_err(|_| invalid("the glTF's JSON refers to something it does not have (the gltf reader failed)".into()))?;
    let gltf = parsed.map_err(|e| GltfError::Invalid { path: path.to_path_buf(), message: e.to_string() })?;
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
    check_ranges(&gltf, &buffers, path)?;
    let mut scene = GltfScene::default();
    if gltf.skins().next().is_some() {
        scene
            .notices
            .push("its skins (skeletal rigging) are ignored: DynaFeX drives the mesh and its morph targets".into());
    }
    if gltf.animations().next().is_some() {
        scene.notices.push("its animations are ignored".into());
    }
    let mesh = &mut scene.mesh;
    let mut colours: Vec<Option<[f32; 4]>> = Vec::new();
    let mut coloured = false;
    let mut textured: Vec<Option<super::TexturedTriangle>> = Vec::new();
    // Each decoded image's slot among the look's images.
    let mut slots: std::collections::HashMap<usize, u32> = std::collections::HashMap::new();
    let mut look_images: Vec<image::RgbaImage> = Vec::new();
    let mut by_name: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    let default_scene = gltf.default_scene().or_else(|| gltf.scenes().next());
    let roots: Vec<gltf::Node> = match default_scene {
        Some(s) => s.nodes().collect(),
        None => gltf.nodes().filter(|n| !gltf.nodes().any(|p| p.children().any(|c| c.index() == n.index()))).collect(),
    };
    let mut stack: Vec<(gltf::Node, glam::Mat4)> = roots.into_iter().rev().map(|n| (n, glam::Mat4::IDENTITY)).collect();
    let mut visited = vec![false; gltf.nodes().len()];
    let mut shared: std::collections::HashMap<(usize, usize), u32> = std::collections::HashMap::new();
    let mut images: std::collections::HashMap<usize, Result<image::RgbaImage, String>> =
        std::collections::HashMap::new();
    while let Some((node, parent)) = stack.pop() {
        if std::mem::replace(&mut visited[node.index()], true) {
            return Err(invalid(format!(
                "node {} is reached twice: the node tree has a cycle or a shared subtree",
                node.index()
            )));
        }
        let world = parent * glam::Mat4::from_cols_array_2d(&node.transform().matrix());
        if !world.is_finite() {
            return Err(invalid(format!("node {}'s transform is not finite", node.index())));
        }
        if let Some(m) = node.mesh() {
            let names: Vec<String> = m
                .extras()
                .as_ref()
                .and_then(|raw| serde_json::from_str::<serde_json::Value>(raw.get()).ok())
                .and_then(|v| v.get("targetNames").and_then(|t| t.as_array()).cloned())
                .map(|a| a.iter().map(|n| n.as_str().unwrap_or_default().to_string()).collect())
                .unwrap_or_default();
            let mesh_name = m.name().map_or_else(|| format!("mesh{}", m.index()), str::to_string);
            let target_counts: Vec<usize> = m.primitives().map(|p| p.morph_targets().len()).collect();
            if target_counts.windows(2).any(|w| w[0] != w[1]) {
                return Err(invalid(format!(
                    "mesh {} ({mesh_name}): its primitives have different numbers of morph targets ({target_counts:?})",
                    m.index()
                )));
            }
            // A primitive's group: its material's name (a part's name in files DynaFeX and
            // most tools write), else its mesh's.
            let group_name =
                |p: &gltf::Primitive| p.material().name().map_or_else(|| mesh_name.clone(), str::to_string);
            for primitive in m.primitives() {
                if primitive.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let reader = primitive.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
                let Some(positions) = reader.read_positions() else { continue };
                let count = positions.len() as u32;
                // Primitives of one node that share their vertices (one POSITION accessor, as
                // DynaFeX writes one- and two-sided halves of a mesh) share them here too.
                let key = (node.index(), primitive.get(&gltf::Semantic::Positions).map_or(usize::MAX, |a| a.index()));
                // The gltf crate reaches `unreachable!` on indices that are not unsigned integers.
                if let Some(a) = primitive.indices()
                    && !matches!(
                        a.data_type(),
                        gltf::accessor::DataType::U8 | gltf::accessor::DataType::U16 | gltf::accessor::DataType::U32
                    )
                {
                    return Err(invalid(format!(
                        "mesh {}: its indices are {:?}, not unsigned integers",
                        m.index(),
                        a.data_type()
                    )));
                }
                let indices = reader.read_indices().map(|i| i.into_u32().collect());
                if let Some(&base) = shared.get(&key) {
                    push_triangles(mesh, indices, count, base, group_name(&primitive))
                        .map_err(|e| invalid(format!("mesh {} {e}", m.index())))?;
                    continue;
                }
                let base = mesh.positions.len() as u32;
                shared.insert(key, base);
                if mesh.positions.len() + count as usize > MAX_ELEMENTS {
                    return Err(invalid(format!("more than {MAX_ELEMENTS} vertices")));
                }
                for p in positions {
                    if p.iter().any(|c| !c.is_finite()) {
                        return Err(invalid(format!(
                            "mesh {} ({mesh_name}) has a vertex that is not finite",
                            m.index()
                        )));
                    }
                    mesh.positions.push(world.transform_point3(glam::Vec3::from(p)).to_array());
                }
                let first = mesh.triangles.len();
                push_triangles(mesh, indices, count, base, group_name(&primitive))
                    .map_err(|e| invalid(format!("mesh {} {e}", m.index())))?;
                // The look: base colour factor times vertex colours, times the texture.
                let material = primitive.material();
                let pbr = material.pbr_metallic_roughness();
                let factor = pbr.base_color_factor();
                let has_look = material.index().is_some() || reader.read_colors(0).is_some();
                coloured |= has_look;
                let mut vertex_colours: Vec<[f32; 4]> = match reader.read_colors(0) {
                    Some(c) => c.into_rgba_f32().map(|c| std::array::from_fn(|k| c[k] * factor[k])).collect(),
                    None => vec![factor; count as usize],
                };
                vertex_colours.resize(count as usize, factor);
                textured.resize(mesh.triangles.len(), None);
                // The base colour texture: sampled at each vertex, and kept per corner to be
                // drawn per pixel.
                if let Some(info) = pbr.base_color_texture()
                    && let Some(uvs) = reader.read_tex_coords(info.tex_coord())
                {
                    let uvs: Vec<[f32; 2]> = uvs.into_f32().collect();
                    let index = info.texture().source().index();
                    let decoded =
                        images.entry(index).or_insert_with(|| decode_image(&info.texture().source(), &buffers, dir));
                    if let Ok(image) = decoded
                        && uvs.len() == count as usize
                    {
                        let slot = *slots.entry(index).or_insert_with(|| {
                            look_images.push(image.clone());
                            look_images.len() as u32 - 1
                        });
                        for (slot_t, tri) in textured[first..].iter_mut().zip(&mesh.triangles[first..]) {
                            let local = tri.map(|v| (v - base) as usize);
                            *slot_t = Some(super::TexturedTriangle {
                                image: slot,
                                uv: local.map(|v| uvs[v]),
                                factor: local.map(|v| vertex_colours[v]),
                            });
                        }
                        for (c, uv) in vertex_colours.iter_mut().zip(&uvs) {
                            let t = sample_srgb(image, *uv);
                            for k in 0..4 {
                                c[k] *= t[k];
                            }
                        }
                    }
                }
                colours.extend(vertex_colours.into_iter().map(|c| has_look.then_some(c)));
                for (k, target) in reader.read_morph_targets().enumerate() {
                    let name = names
                        .get(k)
                        .filter(|n| !n.is_empty())
                        .cloned()
                        .unwrap_or_else(|| format!("{mesh_name}.target{k}"));
                    let slot = *by_name.entry(name.clone()).or_insert_with(|| {
                        scene.targets.push(MorphTarget { name, deltas: Vec::new() });
                        scene.targets.len() - 1
                    });
                    let Some(deltas) = target.0 else { continue };
                    for (v, d) in deltas.enumerate() {
                        if d.iter().any(|c| !c.is_finite()) {
                            return Err(invalid(format!("a morph target of mesh {} is not finite", m.index())));
                        }
                        if d != [0.0; 3] && v < count as usize {
                            // Displacements turn with the node, without its translation.
                            let t: [f32; 3] = world.transform_vector3(glam::Vec3::from(d)).to_array();
                            scene.targets[slot].deltas.push((base + v as u32, t));
                        }
                    }
                    if scene.targets[slot].deltas.len() > MAX_ELEMENTS {
                        return Err(invalid(format!("more than {MAX_ELEMENTS} morph target entries")));
                    }
                }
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
    if coloured {
        // Primitives that share another's vertices add triangles but no colours.
        colours.resize(mesh.positions.len(), None);
        textured.resize(mesh.triangles.len(), None);
        let textures = (!look_images.is_empty()).then(|| super::Textures::new(look_images, textured));
        scene.look = Some(super::Look { colours, textures });
    }
    for (index, image) in &images {
        if let Err(e) = image {
            scene.notices.push(format!("its image {index} could not be read ({e}); drawn without it"));
        }
    }
    Ok(scene)
}

/// A GLB file: the 12-byte header, the JSON chunk (padded with spaces) and the binary chunk
/// (padded with zeros), each 4-byte aligned.
pub fn glb_container(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let pad = |n: usize| (4 - n % 4) % 4;
    let (json_len, bin_len) = (json.len() + pad(json.len()), bin.len() + pad(bin.len()));
    let total = 12 + 8 + json_len + 8 + bin_len;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_len as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json);
    out.resize(out.len() + pad(json.len()), b' ');
    out.extend_from_slice(&(bin_len as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out.resize(out.len() + pad(bin.len()), 0);
    out
}

/// The largest texture decoded (pixels): a face's, not a film's.
const MAX_TEXTURE_PIXELS: u64 = 8192 * 8192;

/// An image of the file: in a buffer view, or a file beside it.
fn decode_image(image: &gltf::Image, buffers: &[Vec<u8>], dir: &Path) -> Result<image::RgbaImage, String> {
    let bytes: Vec<u8> = match image.source() {
        gltf::image::Source::View { view, .. } => {
            let data = buffers.get(view.buffer().index()).ok_or("its buffer is missing")?;
            data.get(view.offset()..view.offset() + view.length()).ok_or("its view runs past its buffer")?.to_vec()
        }
        gltf::image::Source::Uri { uri, .. } if uri.starts_with("data:") => {
            return Err("data: URIs are not read".into());
        }
        gltf::image::Source::Uri { uri, .. } => read_bounded(&dir.join(uri)).map_err(|e| e.to_string())?,
    };
    decode_bounded(&bytes)
}

/// An image file (PNG, JPEG) decoded, its size checked against the limit before its pixels are.
pub(super) fn decode_bounded(bytes: &[u8]) -> Result<image::RgbaImage, String> {
    let reader =
        image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format().map_err(|e| e.to_string())?;
    let (w, h) = reader.into_dimensions().map_err(|e| e.to_string())?;
    if u64::from(w) * u64::from(h) > MAX_TEXTURE_PIXELS {
        return Err(format!("{w}x{h} is larger than the {MAX_TEXTURE_PIXELS}-pixel limit"));
    }
    image::load_from_memory(bytes).map(|i| i.to_rgba8()).map_err(|e| e.to_string())
}

/// A texture file beside a mesh, read within the size bound and decoded.
pub(super) fn read_texture(path: &Path) -> Result<image::RgbaImage, String> {
    decode_bounded(&read_bounded(path).map_err(|e| format!("{}: {e}", path.display()))?)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The texture's colour at `uv` (glTF's origin top left, repeating), bilinear, sRGB texels made
/// linear.
pub(super) fn sample_srgb(image: &image::RgbaImage, uv: [f32; 2]) -> [f32; 4] {
    let (w, h) = (image.width().max(1), image.height().max(1));
    let x = uv[0].rem_euclid(1.0) * w as f32 - 0.5;
    let y = uv[1].rem_euclid(1.0) * h as f32 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let texel = |dx: f32, dy: f32| {
        let px = ((x0 + dx) as i64).rem_euclid(i64::from(w)) as u32;
        let py = ((y0 + dy) as i64).rem_euclid(i64::from(h)) as u32;
        let p = image.get_pixel(px, py).0;
        let lin = |c: u8| (f32::from(c) / 255.0).powf(2.2);
        [lin(p[0]), lin(p[1]), lin(p[2]), f32::from(p[3]) / 255.0]
    };
    let (a, b, c, d) = (texel(0.0, 0.0), texel(1.0, 0.0), texel(0.0, 1.0), texel(1.0, 1.0));
    std::array::from_fn(|k| (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy)
}

/// Appends a primitive's triangles (its indices, else its vertices in order) on its `count`
/// vertices from `base`, as one group named `name`; an index past its vertices is refused.
fn push_triangles(
    mesh: &mut ObjMesh,
    indices: Option<Vec<u32>>,
    count: u32,
    base: u32,
    name: String,
) -> Result<(), String> {
    let indices = indices.unwrap_or_else(|| (0..count).collect());
    if let Some(bad) = indices.iter().find(|i| **i >= count) {
        return Err(format!("indexes vertex {bad} of {count}"));
    }
    let first = mesh.triangles.len();
    for t in indices.chunks_exact(3) {
        mesh.triangles.push([base + t[0], base + t[1], base + t[2]]);
        mesh.triangle_texcoords.push([None; 3]);
    }
    mesh.groups.push(ObjGroup { name, material: None, triangles: first..mesh.triangles.len() });
    Ok(())
}

fn read_bounded(path: &Path) -> std::io::Result<Vec<u8>> {
    let len = std::fs::metadata(path)?.len();
    if len > MAX_BYTES {
        return Err(std::io::Error::other(format!("{len} bytes, more than the {MAX_BYTES}-byte limit for a face")));
    }
    std::fs::read(path)
}

/// Reads a face mesh by its extension: `.glb`/`.gltf` through glTF, anything else as OBJ.
pub fn read_mesh(path: &Path) -> Result<ObjMesh, String> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if ext == "glb" || ext == "gltf" {
        return read_gltf(path).map_err(|e| e.to_string());
    }
    let text = crate::files::read_text_bounded(path, MAX_BYTES).map_err(|e| e.to_string())?;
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
        glb_container(json.as_bytes(), &bin)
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

    /// A GLB of `doc` (buffers filled in) over `bin`.
    fn glb_of(mut doc: serde_json::Value, mut bin: Vec<u8>) -> Vec<u8> {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        doc["asset"] = serde_json::json!({ "version": "2.0" });
        if doc.get("buffers").is_none() {
            doc["buffers"] = serde_json::json!([{ "byteLength": bin.len() }]);
        }
        glb_container(doc.to_string().as_bytes(), &bin)
    }

    /// A triangle with one morph target, as a document to break.
    fn triangle_doc() -> (serde_json::Value, Vec<u8>) {
        let floats: [f32; 18] =
            [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let mut bin: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
        bin.extend([0u32, 1, 2].iter().flat_map(|i| i.to_le_bytes()));
        let doc = serde_json::json!({
            "scene": 0,
            "scenes": [{ "nodes": [0] }],
            "nodes": [{ "mesh": 0, "children": [] }],
            "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 }, "indices": 2, "targets": [{ "POSITION": 1 }] }],
                         "extras": { "targetNames": ["jawOpen"] } }],
            "bufferViews": [
                { "buffer": 0, "byteOffset": 0, "byteLength": 36 },
                { "buffer": 0, "byteOffset": 36, "byteLength": 36 },
                { "buffer": 0, "byteOffset": 72, "byteLength": 12 }
            ],
            "accessors": [
                { "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0] },
                { "bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": [0.0, 0.0, 0.5] },
                { "bufferView": 2, "componentType": 5125, "count": 3, "type": "SCALAR" }
            ]
        });
        (doc, bin)
    }

    #[test]
    fn morph_targets_are_read_with_their_names() {
        let tmp = tempfile::tempdir().unwrap();
        let (doc, bin) = triangle_doc();
        let path = tmp.path().join("t.glb");
        std::fs::write(&path, glb_of(doc, bin)).unwrap();
        let scene = read_gltf_scene(&path).unwrap();
        assert_eq!(scene.targets.len(), 1);
        assert_eq!(scene.targets[0].name, "jawOpen");
        assert_eq!(scene.targets[0].deltas, vec![(0, [0.0, 0.0, 0.5])]);
    }

    #[test]
    fn a_base_colour_texture_is_sampled_at_each_vertex_and_kept_for_each_corner() {
        let tmp = tempfile::tempdir().unwrap();
        let (mut doc, mut bin) = triangle_doc();
        // Texture coordinates on a 2x1 image, red on the left, blue on the right.
        let uv_at = bin.len();
        bin.extend([0.25f32, 0.5, 0.75, 0.5, 0.25, 0.5].iter().flat_map(|f| f.to_le_bytes()));
        let mut png = Vec::new();
        image::RgbaImage::from_raw(2, 1, vec![255, 0, 0, 255, 0, 0, 255, 255])
            .unwrap()
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        let png_at = bin.len();
        bin.extend(&png);
        doc["bufferViews"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({ "buffer": 0, "byteOffset": uv_at, "byteLength": 24 }));
        doc["bufferViews"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({ "buffer": 0, "byteOffset": png_at, "byteLength": png.len() }));
        doc["accessors"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({ "bufferView": 3, "componentType": 5126, "count": 3, "type": "VEC2" }));
        doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = serde_json::json!(3);
        doc["meshes"][0]["primitives"][0]["material"] = serde_json::json!(0);
        doc["materials"] = serde_json::json!([{ "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 }, "baseColorFactor": [1.0, 1.0, 0.5, 1.0] } }]);
        doc["textures"] = serde_json::json!([{ "source": 0 }]);
        doc["images"] = serde_json::json!([{ "bufferView": 4, "mimeType": "image/png" }]);
        let path = tmp.path().join("tex.glb");
        std::fs::write(&path, glb_of(doc, bin)).unwrap();
        let scene = read_gltf_scene(&path).unwrap();
        let look = scene.look.unwrap();
        let c = &look.colours;
        assert_eq!(c[0], Some([1.0, 0.0, 0.0, 1.0]), "red texel");
        assert_eq!(c[1], Some([0.0, 0.0, 0.5, 1.0]), "blue texel times the factor");
        let textures = look.textures.unwrap();
        assert_eq!((textures.images.len(), textures.images[0].dimensions()), (1, (2, 1)));
        let t = textures.triangles[0].unwrap();
        assert_eq!((t.image, t.uv), (0, [[0.25, 0.5], [0.75, 0.5], [0.25, 0.5]]));
        assert_eq!(t.factor, [[1.0, 1.0, 0.5, 1.0]; 3], "the factor without the texture");
    }

    #[test]
    fn broken_gltf_files_are_refused_with_what_is_wrong() {
        let tmp = tempfile::tempdir().unwrap();
        type Breaker = Box<dyn Fn(&mut serde_json::Value, &mut Vec<u8>)>;
        let cases: Vec<(&str, Breaker, &str)> = vec![
            (
                "cycle",
                Box::new(|d, _| d["nodes"] = serde_json::json!([{ "mesh": 0, "children": [1] }, { "children": [0] }])),
                "node",
            ),
            (
                "shared",
                Box::new(|d, _| {
                    d["nodes"] = serde_json::json!([{ "children": [1, 2] }, { "children": [3] }, { "children": [3] }, { "mesh": 0 }]);
                }),
                "reached twice",
            ),
            ("zero count", Box::new(|d, _| d["accessors"][0]["count"] = serde_json::json!(0)), ""),
            ("past the view", Box::new(|d, _| d["accessors"][0]["count"] = serde_json::json!(1000)), "past"),
            ("past the buffer", Box::new(|d, _| d["bufferViews"][0]["byteLength"] = serde_json::json!(100_000)), ""),
            (
                "claims more bytes",
                Box::new(|d, _| d["buffers"] = serde_json::json!([{ "byteLength": 1_000_000 }])),
                "bytes",
            ),
            (
                "target counts differ",
                Box::new(|d, _| {
                    let mut second = d["meshes"][0]["primitives"][0].clone();
                    second["targets"] = serde_json::json!([]);
                    d["meshes"][0]["primitives"].as_array_mut().unwrap().push(second);
                }),
                "different numbers of morph targets",
            ),
            ("not finite", Box::new(|_, b| b[0..4].copy_from_slice(&f32::NAN.to_le_bytes())), "not finite"),
            (
                "index past the vertices",
                Box::new(|_, b| b[80..84].copy_from_slice(&7u32.to_le_bytes())),
                "indexes vertex 7 of 3",
            ),
        ];
        for (name, break_it, says) in cases {
            let (mut doc, mut bin) = triangle_doc();
            break_it(&mut doc, &mut bin);
            let path = tmp.path().join(format!("{}.glb", name.replace(' ', "_")));
            std::fs::write(&path, glb_of(doc, bin)).unwrap();
            let e = read_gltf_scene(&path).err().unwrap_or_else(|| panic!("{name}: accepted")).to_string();
            assert!(e.contains(path.file_name().unwrap().to_str().unwrap()), "{name}: {e}");
            assert!(e.contains(says), "{name}: {e}");
        }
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
