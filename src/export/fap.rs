//! FAP frames of a synthesised clip as `.fap` records and files (the CLI's `export-fap` and the
//! editor's export both write these).

use crate::mpeg4::{FapFile, FapRecord};
use crate::synth::{FrameCursor, Synthesizer};

/// The `.fap` records of frames A..B (end clipped to the clip), synthesised in order.
pub fn fap_records(synth: &Synthesizer, frames: Option<(u64, u64)>) -> impl Iterator<Item = FapRecord> + '_ {
    let (a, b) = frames.unwrap_or((0, synth.frame_count()));
    let b = b.min(synth.frame_count());
    let mut cursor = FrameCursor::default();
    (a..b).map(move |i| FapRecord::low_level(i, &synth.frame_at(synth.frame_time_secs(i) as f32, &mut cursor)))
}

/// The whole `.fap` file of a synthesised clip (low-level FAPs; frames A..B when given).
pub fn fap_file_of(name: &str, synth: &Synthesizer, frames: Option<(u64, u64)>) -> FapFile {
    FapFile { name: name.to_string(), fps: synth.fps(), frames: fap_records(synth, frames).collect() }
}
