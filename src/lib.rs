//! DynaFeX: emotional, lip-synced talking heads on the MPEG-4 facial animation standard.
//!
//! The crate is a pipeline. [`emotion`] (the VeeM hypercube, names, affective patterns and
//! reaction dynamics) feeds [`synth`], which turns a [`clip`] into one [`mpeg4::FapFrame`] per
//! frame; [`mpeg4`] holds the standard's tables and the `.fap` format. [`cli`] is the edge that
//! reads files and reports errors. See ARCHITECTURE.md.

pub mod assets;
pub mod audio;
pub mod blendshape;
pub mod cli;
pub mod clip;
pub mod diagnostics;
pub mod emotion;
pub mod export;
pub mod face;
pub mod files;
pub mod mpeg4;
pub mod phonemes;
pub mod playback;
pub mod render;
pub mod speech;
pub mod synth;
pub mod testing;
pub mod ui;
