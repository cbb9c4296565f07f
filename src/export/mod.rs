//! Exports: FAP frames to pixels on disk (a PNG sequence, or an MP4 through ffmpeg with the
//! clip's audio), with progress and cancel, shared by the CLI (`dynafex render`) and the
//! editor's export dialog. Depends on the core and `render`; knows nothing of egui.

pub mod fap;
pub mod video;

pub use video::{ExportError, VideoExport, export_video};
