//! The phoneme model: timed phones, every file format lip-sync tools exchange them in (read and
//! written), and the score of a track against its truth in viseme space. Core: speech
//! recognition produces these, clips and exports consume them.

pub mod eval;
pub mod files;
mod praat;

pub use files::{PhonemeFormat, TimedPhone, export_phonemes, import_phonemes};
