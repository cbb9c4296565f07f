//! The authored document: the `Clip` model, its TOML script form with located errors, the
//! validation and lints, file loading and atomic saving, the three-way merge of two edits, and the edit commands through which
//! every change to a clip goes.

pub mod command;
pub mod io;
pub mod layers;
pub mod merge;
pub mod model;
pub mod script;
pub mod validate;

pub use command::{EditCommand, Gesture, History};
pub use io::{LoadedClip, load_clip, save_clip};
pub use model::{Clip, EmotionSpec, Episode, PhonemeSegment};
pub use script::{parse_clip, write_clip};
