//! The editor and player (egui/eframe): the outermost layer, wiring the document, the
//! synthesizer, the renderer and the transport into panels. Nothing below depends on it.

pub mod autosave;
pub mod document;
pub mod theme;
pub mod timeline;
pub mod viewport;
pub mod wheel;
