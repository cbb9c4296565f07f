//! Speech analysis: timed phonemes and the file formats lip-sync tools exchange them in.
//! Pure: text in, timed phones out (no audio device, no UI). Audio decoding, recognition and
//! forced alignment will live here too.

pub mod adapt;
pub mod align;
pub mod audio;
pub mod chunks;
pub mod eval;
pub mod lipsync;
pub mod phoneme_files;
pub mod refine;
pub mod scoring;
pub mod sphinx;
pub mod tts;

pub use phoneme_files::{PhonemeFormat, TimedPhone, export_phonemes, import_phonemes};
