//! Lip-sync scored on a folder of recordings with their truth: every `sNN.wav` with an
//! `sNN.arpa.tsv` beside it (and `sNN.txt`, its transcript, for alignment), lip-synced and
//! scored in viseme space, pooled per folder ("set") and over all.

use std::path::{Path, PathBuf};

use super::lipsync::{LipsyncError, LipsyncOptions, lipsync_with};
use super::recognizer::Recognizer;
use crate::phonemes::eval::{Score, score};
use crate::phonemes::{PhonemeFormat, TimedPhone, import_phonemes};
use thiserror::Error;

/// Why a file could not be scored.
#[derive(Debug, Error)]
pub enum EvaluateError {
    /// The folder has no recording with its truth.
    #[error("{}: no sNN.wav with a sNN.arpa.tsv beside it", .0.display())]
    Empty(PathBuf),
    /// A folder could not be listed.
    #[error("cannot read {}: {source}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A truth or transcript file could not be read.
    #[error(transparent)]
    File(#[from] crate::files::FileError),
    /// A truth file is not a phoneme track.
    #[error("{0}")]
    Truth(crate::diagnostics::SourceError),
    /// A recording could not be decoded.
    #[error(transparent)]
    Audio(#[from] crate::audio::AudioError),
    /// The lip-sync failed.
    #[error(transparent)]
    Lipsync(#[from] LipsyncError),
}

/// One recording scored.
#[derive(Clone, Debug)]
pub struct Scored {
    /// Its path below the folder, without the extension.
    pub name: PathBuf,
    /// The folder it is in (its set).
    pub set: String,
    /// Against its truth.
    pub score: Score,
    /// The lip-sync's own time, decoding included.
    pub secs: f64,
    /// The recording's length.
    pub audio_secs: f64,
    /// What the lip-sync made.
    pub hypothesis: Vec<TimedPhone>,
}

/// The recordings under `dir` (at any depth) that have their truth beside them, in order.
pub fn recordings(dir: &Path) -> Result<Vec<PathBuf>, EvaluateError> {
    let mut wavs = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).map_err(|source| EvaluateError::Folder { path: d.clone(), source })?;
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "wav") && p.with_extension("arpa.tsv").exists() {
                wavs.push(p);
            }
        }
    }
    wavs.sort();
    if wavs.is_empty() {
        return Err(EvaluateError::Empty(dir.to_path_buf()));
    }
    Ok(wavs)
}

/// Lip-syncs `wav` on `recognizer` (with its transcript when `with_text`) and scores it
/// against its truth.
pub fn score_recording(
    recognizer: &Recognizer,
    dir: &Path,
    wav: &Path,
    with_text: bool,
    options: LipsyncOptions,
) -> Result<Scored, EvaluateError> {
    let truth_path = wav.with_extension("arpa.tsv");
    let truth_text = crate::files::read_text(&truth_path)?;
    let truth = import_phonemes(&truth_text, PhonemeFormat::Tsv, 100.0, None)
        .map_err(|e| EvaluateError::Truth(e.with_path(&truth_path)))?;
    let transcript = if with_text { Some(crate::files::read_text(&wav.with_extension("txt"))?) } else { None };
    let started = std::time::Instant::now();
    let samples = crate::audio::read_for_analysis(wav)?;
    let never = std::sync::atomic::AtomicBool::new(false);
    let hypothesis = lipsync_with(recognizer, &samples, transcript.as_deref(), options, &mut |_| {}, &never)?.phones;
    let secs = started.elapsed().as_secs_f64();
    let set = wav.parent().and_then(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(Scored {
        name: wav.strip_prefix(dir).unwrap_or(wav).with_extension(""),
        set,
        score: score(&truth, &hypothesis),
        secs,
        audio_secs: samples.len() as f64 / f64::from(crate::audio::ANALYSIS_RATE),
        hypothesis,
    })
}
