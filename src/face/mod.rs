//! The MPEG-4 face, CPU side: meshes read with their vertex numbering intact, feature-point maps
//! that make any mesh MPEG-4 compliant, and FAPU measured on the neutral face. (The FAP influence
//! table, deformation and the built-in head are issue #3's next steps.) Pure: no GPU.

pub mod feature_map;
pub mod obj;

pub use feature_map::{FaceError, FeaturePointMap};
pub use obj::{ObjMesh, parse_obj};
