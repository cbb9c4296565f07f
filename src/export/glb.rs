//! A binary glTF 2.0 container (GLB) being filled: one buffer, its views and accessors, and the
//! JSON document around them. Knows the byte layout and the accessor rules the Khronos
//! validator checks (4-byte alignment, POSITION and animation inputs with exact min/max,
//! strictly increasing sparse indices); nothing about faces.

use serde_json::{Value, json};

/// glTF component types.
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
/// bufferView targets.
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// What a view holds, which decides its `target`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewKind {
    /// Vertex attributes.
    Vertices,
    /// Triangle indices.
    Indices,
    /// Anything else (animation, sparse data): no target.
    Other,
}

/// The GLB under construction.
#[derive(Default)]
pub struct GlbBuilder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

/// Component-wise min and max of `data` taken `n` at a time, as the f32s stored.
fn min_max(data: &[f32], n: usize) -> (Vec<f32>, Vec<f32>) {
    let mut lo = vec![f32::INFINITY; n];
    let mut hi = vec![f32::NEG_INFINITY; n];
    for chunk in data.chunks_exact(n) {
        for k in 0..n {
            lo[k] = lo[k].min(chunk[k]);
            hi[k] = hi[k].max(chunk[k]);
        }
    }
    (lo, hi)
}

fn type_name(n: usize) -> &'static str {
    match n {
        1 => "SCALAR",
        2 => "VEC2",
        3 => "VEC3",
        _ => "VEC4",
    }
}

impl GlbBuilder {
    /// Appends bytes as a new buffer view (4-byte aligned) and returns its index.
    pub fn view(&mut self, bytes: &[u8], kind: ViewKind) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut view = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        match kind {
            ViewKind::Vertices => view["target"] = json!(ARRAY_BUFFER),
            ViewKind::Indices => view["target"] = json!(ELEMENT_ARRAY_BUFFER),
            ViewKind::Other => {}
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(view);
        self.views.len() - 1
    }

    /// A float accessor of `n` components per element over a new view; `bounds` adds the exact
    /// min and max (required for POSITION and animation inputs).
    pub fn floats(&mut self, data: &[f32], n: usize, kind: ViewKind, bounds: bool) -> usize {
        let view = self.view(bytemuck::cast_slice(data), kind);
        let mut accessor =
            json!({ "bufferView": view, "componentType": FLOAT, "count": data.len() / n, "type": type_name(n) });
        if bounds {
            let (lo, hi) = min_max(data, n);
            accessor["min"] = json!(lo);
            accessor["max"] = json!(hi);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// A triangle index accessor.
    pub fn indices(&mut self, data: &[u32]) -> usize {
        let view = self.view(bytemuck::cast_slice(data), ViewKind::Indices);
        self.accessors
            .push(json!({ "bufferView": view, "componentType": UNSIGNED_INT, "count": data.len(), "type": "SCALAR" }));
        self.accessors.len() - 1
    }

    /// A VEC3 float accessor of `count` elements, zero but at `entries` (vertex, value), which
    /// must be sorted by vertex with no repeats. Stored sparse when that is smaller, dense
    /// otherwise; min and max are always given (morph target positions need them).
    pub fn sparse_vec3(&mut self, count: usize, entries: &[(u32, [f32; 3])]) -> usize {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for (_, v) in entries {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        if entries.len() < count {
            for k in 0..3 {
                lo[k] = lo[k].min(0.0);
                hi[k] = hi[k].max(0.0);
            }
        }
        if entries.is_empty() {
            (lo, hi) = ([0.0; 3], [0.0; 3]);
        }
        // A sparse entry costs 16 bytes (index and value), a dense one 12. A target that moves
        // nothing gets one zero entry: an accessor with no data at all is valid glTF, but some
        // readers (the gltf crate's among them) refuse it.
        let zero = [(0u32, [0.0f32; 3])];
        let entries = if entries.is_empty() && count > 0 { &zero[..] } else { entries };
        let accessor = if entries.len() * 16 < count * 12 {
            let idx: Vec<u32> = entries.iter().map(|(i, _)| *i).collect();
            let val: Vec<f32> = entries.iter().flat_map(|(_, v)| *v).collect();
            let idx_view = self.view(bytemuck::cast_slice(&idx), ViewKind::Other);
            let val_view = self.view(bytemuck::cast_slice(&val), ViewKind::Other);
            json!({
                "componentType": FLOAT, "count": count, "type": "VEC3", "min": lo, "max": hi,
                "sparse": {
                    "count": entries.len(),
                    "indices": { "bufferView": idx_view, "componentType": UNSIGNED_INT },
                    "values": { "bufferView": val_view }
                }
            })
        } else {
            let mut dense = vec![0.0f32; count * 3];
            for (i, v) in entries {
                dense[*i as usize * 3..*i as usize * 3 + 3].copy_from_slice(v);
            }
            let view = self.view(bytemuck::cast_slice(&dense), ViewKind::Vertices);
            json!({ "bufferView": view, "componentType": FLOAT, "count": count, "type": "VEC3", "min": lo, "max": hi })
        };
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// The GLB file: `document` (everything but buffers, views and accessors, which are filled
    /// in here) and the binary chunk.
    pub fn finish(mut self, mut document: Value) -> Vec<u8> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        document["buffers"] = json!([{ "byteLength": self.bin.len() }]);
        document["bufferViews"] = Value::Array(self.views);
        document["accessors"] = Value::Array(self.accessors);
        crate::face::gltf::glb_container(document.to_string().as_bytes(), &self.bin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_glb_has_its_header_chunks_and_aligned_views() {
        let mut b = GlbBuilder::default();
        let v = b.view(&[1, 2, 3], ViewKind::Other);
        let a = b.floats(&[0.0, 1.0, -2.0, 3.0, 4.0, 5.0], 3, ViewKind::Vertices, true);
        let bytes = b.finish(json!({ "asset": { "version": "2.0" } }));
        assert_eq!(&bytes[0..4], b"glTF");
        assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize, bytes.len());
        let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        assert_eq!(json_len % 4, 0);
        let doc: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
        assert_eq!((v, a), (0, 0));
        assert_eq!(doc["bufferViews"][1]["byteOffset"], 4, "the second view starts aligned");
        assert_eq!(doc["accessors"][0]["min"], json!([0.0, 1.0, -2.0]));
        assert_eq!(doc["accessors"][0]["max"], json!([3.0, 4.0, 5.0]));
        let bin_len = u32::from_le_bytes(bytes[20 + json_len..24 + json_len].try_into().unwrap()) as usize;
        assert_eq!(&bytes[24 + json_len..28 + json_len], b"BIN\0");
        assert_eq!(bin_len, 4 + 24);
    }

    #[test]
    fn sparse_targets_count_the_untouched_zeros_in_their_bounds() {
        let mut b = GlbBuilder::default();
        b.sparse_vec3(100, &[(3, [1.0, 2.0, 3.0]), (7, [0.5, 0.5, 0.5])]);
        b.sparse_vec3(2, &[(0, [1.0, 2.0, 3.0]), (1, [-1.0, 0.5, 4.0])]);
        let doc = b.accessors;
        assert_eq!(doc[0]["sparse"]["count"], 2);
        assert_eq!(doc[0]["min"], json!([0.0, 0.0, 0.0]));
        assert_eq!(doc[0]["max"], json!([1.0, 2.0, 3.0]));
        assert!(doc[1].get("sparse").is_none(), "every vertex moved: dense is smaller");
        assert_eq!(doc[1]["min"], json!([-1.0, 0.5, 3.0]));
        b = GlbBuilder::default();
        b.sparse_vec3(50, &[]);
        assert_eq!(b.accessors[0]["sparse"]["count"], 1, "a target that moves nothing still has data");
    }
}
