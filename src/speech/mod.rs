//! Speech analysis: timed phonemes and the file formats lip-sync tools exchange them in.
//! Pure: audio and text in, timed phones out (no audio device, no UI): audio decoding
//! (`audio`), recognition and forced alignment through PocketSphinx (`sphinx`, `align`,
//! `scoring`, `adapt`, `refine`), the lip-sync job cut at pauses (`lipsync`, `chunks`), the phoneme file formats
//! (`phoneme_files`), text to speech (`tts`) and the evaluation (`eval`).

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
