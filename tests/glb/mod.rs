//! Reading a GLB's JSON where the `gltf` crate does not reach (it is built without extras).
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

/// The JSON chunk of a GLB.
pub fn json(bytes: &[u8]) -> serde_json::Value {
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&bytes[20..20 + json_len]).unwrap()
}

/// The first mesh's morph target names (`mesh.extras.targetNames`).
pub fn target_names(bytes: &[u8]) -> Vec<String> {
    json(bytes)["meshes"][0]["extras"]["targetNames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect()
}
