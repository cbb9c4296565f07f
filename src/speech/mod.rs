//! Speech analysis: timed phonemes from audio and text. Pure (no audio device, no UI): sound
//! comes decoded from the `audio` room and phones leave in the `phonemes` room's model.
//! PocketSphinx (`sphinx`) with our own senone scorer (`scoring`) and voice adaptation (`adapt`);
//! text to phones (`lexicon`); forced alignment (`align`) and the rules after it (`boundaries`,
//! `refine`); recognition without a transcript (`recognize`); the decoders and model
//! a caller owns (`recognizer`); the lip-sync job cut at pauses
//! (`lipsync`, `chunks`) and its scoring on a folder of recordings (`evaluate`); text to speech
//! (`tts`).

pub mod adapt;
pub mod align;
mod boundaries;
pub mod chunks;
pub mod evaluate;
mod lexicon;
pub mod lipsync;
mod recognize;
pub mod recognizer;
pub mod refine;
pub mod scoring;
pub mod sphinx;
pub mod tts;
