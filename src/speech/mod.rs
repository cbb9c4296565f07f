//! Speech analysis: timed phonemes from audio and text. Pure (no audio device, no UI): sound
//! comes decoded from the `audio` room and phones leave in the `phonemes` room's model.
//! Recognition and forced alignment through PocketSphinx (`sphinx`, `align`, `scoring`, `adapt`,
//! `refine`), the lip-sync job cut at pauses (`lipsync`, `chunks`) and text to speech (`tts`).

pub mod adapt;
pub mod align;
pub mod chunks;
pub mod lipsync;
pub mod refine;
pub mod scoring;
pub mod sphinx;
pub mod tts;
