//! The MPEG-4 face, CPU side: meshes read with their vertex numbering intact, feature-point maps
//! that make any mesh MPEG-4 compliant, FAPU measured on the neutral face, the parts and FAP
//! influence table built from the map, and the CPU reference deformation. (The built-in head,
//! the GPU path and rendering are issue #3's next steps.) Pure: no GPU.

pub mod deform;
pub mod feature_map;
pub mod obj;

pub use deform::{FaceRig, FrameTransforms, GpuTables, Part, Side};
pub use feature_map::{FaceError, FeaturePointMap};
pub use obj::{ObjMesh, parse_obj};
