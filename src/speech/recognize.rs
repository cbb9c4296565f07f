//! Speech without a transcript: words recognised with the US English language model (on the
//! senone scores of an adapted voice), then aligned like a transcript; the phone recogniser as
//! the fallback; the voice estimate (MLLR) the recognition starts with.

use super::adapt::estimate_mllr;
use super::align::{Scoring, align, segments_to_track, to_i16};
use super::recognizer::{DECODER_SLOTS, Recognizer, Searcher, Worker, lock};
use super::scoring::{Mixture, SenoneModel};
use super::sphinx::{LogMath, ScoreDecoder, Segment, SphinxError};
use crate::phonemes::TimedPhone;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The word recogniser's dictionary: the CMU dictionary's entries for the words the language
/// model knows (79,000 of 134,000; the search skips the others anyway, so the words recognised
/// are the same), written once to the cache folder and read from there after: the recogniser
/// loads in about a quarter less time. Falls back to the whole dictionary when the file cannot
/// be made in `cache`.
pub(super) fn word_dictionary(cache: &Path, lm: &Path, dict: &Path) -> PathBuf {
    let stamp = |p: &Path| {
        std::fs::metadata(p).ok().map(|m| {
            let secs = m.modified().ok().and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok());
            format!("{}-{}", m.len(), secs.map_or(0, |d| d.as_secs()))
        })
    };
    let (Some(lm_stamp), Some(dict_stamp)) = (stamp(lm), stamp(dict)) else { return dict.to_path_buf() };
    let cached = cache.join(format!("lm-words-{lm_stamp}-{dict_stamp}.dict"));
    if cached.is_file() {
        return cached;
    }
    let made = (|| -> Option<()> {
        let known: std::collections::HashSet<String> =
            super::sphinx::language_model_words(lm).ok()?.into_iter().collect();
        let text = std::fs::read(dict).ok()?;
        let mut out = Vec::with_capacity(text.len() / 2);
        for line in text.split(|b| *b == b'\n') {
            let word = line.split(|b| b.is_ascii_whitespace()).next().unwrap_or_default();
            let base = word.split(|b| *b == b'(').next().unwrap_or_default();
            if std::str::from_utf8(base).is_ok_and(|w| known.contains(w)) {
                out.extend_from_slice(line);
                out.push(b'\n');
            }
        }
        if out.is_empty() {
            return None;
        }
        std::fs::create_dir_all(cached.parent()?).ok()?;
        crate::files::write_atomic(&cached, &out).ok()
    })();
    if made.is_some() { cached } else { dict.to_path_buf() }
}

/// Where derived model files are kept between runs: `$XDG_CACHE_HOME/dynafex`, else
/// `~/.cache/dynafex`, else the temporary folder.
pub(super) fn cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME").filter(|d| !d.is_empty()) {
        return PathBuf::from(d).join("dynafex");
    }
    match std::env::var_os("HOME").filter(|d| !d.is_empty()) {
        Some(home) => PathBuf::from(home).join(".cache").join("dynafex"),
        None => std::env::temp_dir().join("dynafex-cache"),
    }
}

/// One silence over `duration_secs`.
pub(super) fn silence_track(duration_secs: f64) -> Vec<TimedPhone> {
    vec![TimedPhone { start_secs: 0.0, end_secs: duration_secs, phone: "SIL".into() }]
}

/// Phone timings without a transcript, on the decoders of `worker`: the words are recognised
/// first, then their pronunciations aligned as if they were the transcript. When no word is
/// recognised (noise, another language) the allphone search labels the phones directly.
pub fn recognize(samples: &[f32], worker: Worker) -> Result<Vec<TimedPhone>, SphinxError> {
    recognize_with_words(samples, worker).map(|(track, _)| track)
}

/// [`recognize`], and the words heard, in order: none when the audio is silent or the phone
/// recogniser labelled it (no word was recognised, or their alignment failed).
pub fn recognize_with_words(samples: &[f32], worker: Worker) -> Result<(Vec<TimedPhone>, Vec<String>), SphinxError> {
    if super::chunks::is_silent(samples) {
        return Ok((silence_track(samples.len() as f64 / 16_000.0), Vec::new()));
    }
    let words = std::thread::scope(|scope| {
        // The aligner of the recognised words loads on the other core meanwhile.
        if !worker.recognizer.has_aligner(worker.slot) {
            scope.spawn(|| {
                let _ = worker.recognizer.aligner(false, worker.slot);
            });
        }
        recognize_words(samples, worker)
    })?;
    if !words.is_empty()
        && let Ok(track) = align(samples, &words.join(" "), worker)
    {
        return Ok((track, words));
    }
    Ok((recognize_phones(samples, worker)?, Vec::new()))
}

/// The words spoken in 16 kHz mono `samples` (US English language model), fillers dropped, from
/// the word recogniser of `worker`. It is fed senone scores computed on all cores
/// ([`SenoneModel::write_scores`], adapted to the worker's voice) while it searches; where the
/// model cannot be read that way, it scores the audio itself.
pub fn recognize_words(samples: &[f32], worker: Worker) -> Result<Vec<String>, SphinxError> {
    let pcm = to_i16(samples);
    let recognizer = worker.recognizer;
    let segments = match &mut *lock(recognizer.words(worker.slot)?) {
        Searcher::Scores(decoder) => {
            let adapted = worker.voice.and_then(|v| v.model.as_deref());
            let model = adapted.or(recognizer.senone_model()).ok_or_else(no_scoring_model)?;
            decode_words_from_scores(decoder, model, samples, &pcm)?
        }
        Searcher::Audio(decoder) => {
            recognizer.adapt(decoder, worker.voice)?;
            decoder.decode(&pcm)?
        }
    };
    Ok(segments
        .iter()
        .map(|s| s.word.split('(').next().unwrap_or("").to_string())
        .filter(|w| !w.is_empty() && !w.starts_with(['<', '[', '+']))
        .collect())
}

/// A decoder fed scores without the model that computes them: a recogniser's decoders are fed
/// scores only once the model has been read, so this is never met.
pub(super) fn no_scoring_model() -> SphinxError {
    SphinxError::NotInstalled("the acoustic model cannot be read for scoring".into())
}

/// Decodes `pcm` on the word recogniser `decoder` from the senone scores of `model` (every
/// codebook: the language model can reach every phone), computed on all cores while the
/// decoder searches: the same accuracy as the decoder scoring the audio itself, in two thirds of
/// the time.
pub(super) fn decode_words_from_scores(
    decoder: &mut ScoreDecoder,
    model: &SenoneModel,
    samples: &[f32],
    pcm: &[i16],
) -> Result<Vec<Segment>, SphinxError> {
    let features = decoder.features(pcm, model.frame_dims(), true)?;
    Scoring::new(model, features, model.all_codebooks(), Mixture::Decoder)
        .searching_sound_of(samples, 0.01)
        .decode(decoder)
}

/// Phone recognition with the allphone search and the phonetic language model, on the phone
/// recogniser of `worker`, adapted to its voice.
pub fn recognize_phones(samples: &[f32], worker: Worker) -> Result<Vec<TimedPhone>, SphinxError> {
    let mut decoder = lock(worker.recognizer.phones(worker.slot)?);
    worker.recognizer.adapt(&mut decoder, worker.voice)?;
    let segments = decoder.decode(&to_i16(samples))?;
    Ok(segments_to_track(&segments, samples.len() as f64 / 16_000.0))
}

/// A voice's adaptation of the acoustic model: an MLLR transform of its means and variances,
/// in PocketSphinx's text form, for the recognisers (100 frames a second). The aligners (200
/// frames a second, whose frame differences differ) are not adapted: a transform of their own
/// made the recognition after them worse.
#[derive(Clone)]
pub struct Voice {
    pub(super) transform: String,
    /// The senone model adapted the same way, for the word recogniser fed scores; None when
    /// the model cannot be read that way.
    pub(super) model: Option<Arc<SenoneModel>>,
}

impl std::fmt::Debug for Voice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Voice").field("transform", &self.transform).finish_non_exhaustive()
    }
}

/// What a [`Voice`] is estimated from: its audio's features as the recognisers' front end
/// computes them, frames one after another.
#[derive(Clone, Debug, Default)]
pub struct VoiceFeatures {
    frames: Vec<f32>,
}

impl VoiceFeatures {
    /// Adds the features of more audio of the same voice.
    pub fn extend(&mut self, other: &VoiceFeatures) {
        self.frames.extend_from_slice(&other.frames);
    }

    /// The voice, adapted from these features to `recognizer`'s acoustic model; None when they
    /// hold less than [`MIN_ADAPTATION_SECS`] of audio, or the model cannot be read.
    pub fn voice(&self, recognizer: &Recognizer) -> Option<Voice> {
        if self.frames.is_empty() {
            return None;
        }
        let model = recognizer.gaussians().ok()?;
        let secs = self.frames.len() as f64 / model.frame_dims() as f64 * 0.01;
        if secs < MIN_ADAPTATION_SECS {
            return None;
        }
        let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).min(DECODER_SLOTS);
        let mllr = estimate_mllr(model, &self.frames, ADAPTATION_ROUNDS, ADAPTATION_PRIOR_FRAMES, workers);
        let model = match recognizer.senone_model() {
            // A voice for a recogniser fed scores carries the model its scores come from.
            Some(m) => Some(Arc::new(m.adapted(&mllr, &LogMath::new().ok()?))),
            None => None,
        };
        Some(Voice { transform: mllr.to_sphinx_text(), model })
    }
}

/// The least audio a voice is adapted from: below it the transform would fit noise.
pub const MIN_ADAPTATION_SECS: f64 = 0.5;

/// How strongly a transform is pulled towards no change, in frames: a second of speech weighs
/// as much as the model.
pub(super) const ADAPTATION_PRIOR_FRAMES: f64 = 100.0;

/// Rounds of expectation-maximisation per estimate: a third gains little for a third more time.
pub(super) const ADAPTATION_ROUNDS: usize = 2;

/// The features of 16 kHz mono `samples` that a [`Voice`] is estimated from, computed by the
/// front end of `worker`'s word recogniser.
pub fn voice_features(samples: &[f32], worker: Worker) -> Result<VoiceFeatures, SphinxError> {
    let dims = worker.recognizer.gaussians()?.frame_dims();
    let frames = lock(worker.recognizer.words(worker.slot)?).features(&to_i16(samples), dims, false)?;
    Ok(VoiceFeatures { frames })
}
