//! The editor and player (egui/eframe): the outermost layer, wiring the document, the
//! synthesizer, the renderer and the transport into panels. Nothing below depends on it.

pub mod app;
pub mod autosave;
pub mod document;
pub mod file_dialog;
pub mod fp_editor;
pub mod inspector;
pub mod jobs;
pub mod pose;
pub mod script_panel;
pub mod theme;
pub mod threaded_viewport;
pub mod timeline;
pub mod viewport;
pub mod wheel;

pub use app::{AppCommand, AppOptions, DynafexApp, run_app};
