//! Playback: the audio clock on the side of the pipeline. [`Transport`] plays a clip's audio
//! through rodio and reports the playing position, which picks the frame to show (the paper's
//! synchronisation loop); with no audio device, or no audio, it runs on the wall clock and says
//! so. The sample source ([`ClipSource`]) is an ordinary rodio `Source`, so tests pull samples
//! through rodio's mixer without a sound card. Depends on the core (`speech::Audio`) and rodio;
//! knows nothing of egui or wgpu.

pub mod source;
pub mod transport;

pub use source::{ClipSource, SharedClock};
pub use transport::{ClockKind, Transport, frame_index_at};
