//! Exports: FAP frames to files other tools read. Pixels on disk (a PNG sequence, or an MP4
//! through ffmpeg with the clip's audio), an animated glTF of the face (`gltf`, on `glb`), ARKit
//! curves (`curves`: Audio2Face JSON, Live Link Face CSV) and `.fap` records, shared by the CLI
//! and the editor's export dialog. Depends on the core and `render`; knows nothing of egui.

pub mod animation;
pub mod curves;
pub mod fap;
pub mod glb;
pub mod gltf;
pub mod video;

pub use video::{ExportError, VideoExport, export_video};
