//! Rigs for tests: the built-in head baked into ARKit's shapes, and the same rig with names of
//! its own (as a rig made by hand in Blender has), which only a map can place.
#![allow(dead_code, clippy::unwrap_used)] // each test file uses some of these

use std::path::{Path, PathBuf};

use dynafex::face::{FeaturePointMap, read_mesh};
use dynafex::render::FaceView;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The built-in head's mesh and map.
pub fn builtin() -> (dynafex::face::ObjMesh, FeaturePointMap) {
    let dir = root().join("assets/faces/dynafex");
    let mesh = read_mesh(&dir.join("dynafex_head.obj")).unwrap();
    let map = FeaturePointMap::parse(&std::fs::read_to_string(dir.join("dynafex_head.fp.json")).unwrap()).unwrap();
    (mesh, map)
}

/// The built-in head's map file.
pub fn builtin_map_path() -> PathBuf {
    root().join("assets/faces/dynafex/dynafex_head.fp.json")
}

/// The built-in head as an ARKit rig, written to `dir/arkit.glb`.
pub fn arkit_glb(dir: &Path) -> PathBuf {
    let (mesh, map) = builtin();
    let view = FaceView::new(&mesh, &map).unwrap();
    let path = dir.join("arkit.glb");
    std::fs::write(&path, dynafex::export::gltf::arkit_head_glb(&view, "builtin")).unwrap();
    path
}

/// The ARKit rig with its shapes renamed `shape_00`, `shape_01`, ... (the GLB's JSON rewritten,
/// its binary chunk kept), written to `dir/own_names.glb`.
pub fn own_names_glb(dir: &Path) -> PathBuf {
    let bytes = std::fs::read(arkit_glb(dir)).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let mut doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let names = doc["meshes"][0]["extras"]["targetNames"].as_array_mut().unwrap();
    for (k, name) in names.iter_mut().enumerate() {
        *name = serde_json::Value::String(format!("shape_{k:02}"));
    }
    let mut json = serde_json::to_vec(&doc).unwrap();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let bin = &bytes[20 + json_len..];
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + 8 + json.len() + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(bin);
    let path = dir.join("own_names.glb");
    std::fs::write(&path, out).unwrap();
    path
}
