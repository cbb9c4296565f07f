//! The MPEG-4 face, CPU side: meshes (OBJ, glTF) read with their vertex numbering intact,
//! feature-point maps that make any mesh MPEG-4 compliant, FAPU measured on the neutral face, the
//! parts and FAP influence table built from the map, and the CPU reference deformation. Pure: no
//! GPU (drawing is `render`'s).

pub mod align;
pub mod blend_rig;
pub mod check;
pub mod deform;
pub mod feature_map;
pub mod generator;
pub mod gltf;
pub mod guess;
pub mod look;
pub mod nearest;
pub mod obj;
pub mod parts;
pub mod pieces;

pub use blend_rig::{BlendRig, Placement};
pub use deform::{FaceRig, FapField, FrameTransforms, GpuTables, Part, RigidTurn, Side};
pub use feature_map::{FaceError, FeaturePointMap};
pub use gltf::{GltfScene, MorphTarget, read_gltf, read_gltf_scene, read_mesh};
pub use look::{Look, TexturedTriangle, Textures};
pub use obj::{ObjMesh, ObjScene, parse_obj, read_obj_scene};

/// 0 at or below 0, 1 at or above 1, flat at both ends: the falloff of every soft edge.
pub fn smoothstep(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}
