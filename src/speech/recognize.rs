//! Speech without a transcript: words recognised with the US English language model (on the
//! senone scores of an adapted voice), then aligned like a transcript; the phone recogniser as
//! the fallback; the voice estimate (MLLR) the recognition starts with.

use super::adapt::{Gaussians, Mllr, estimate_mllr};
use super::align::{
    ALIGN_DECODERS, DECODER_SLOTS, PHONE_DECODERS, Scoring, WORD_DECODERS, align_decoder, align_in, loaded_once,
    segments_to_track, senone_model, to_i16,
};
use super::scoring::{Mixture, SenoneModel};
use super::sphinx::{Decoder, LogMath, MODEL_DIR, Segment, SphinxError};
use crate::phonemes::TimedPhone;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

/// The word recogniser (US English language model and CMU dictionary), loaded once per process:
/// loading the model costs more than decoding a line.
pub(super) fn word_decoder(slot: usize) -> Result<&'static Mutex<Decoder>, SphinxError> {
    loaded_once(&WORD_DECODERS[slot.min(DECODER_SLOTS - 1)], || new_word_decoder(&[]).map_err(|e| e.to_string()))
}

/// A new word recogniser (see [`word_decoder`]), with `extra` options.
pub(super) fn new_word_decoder(extra: &[(&str, &str)]) -> Result<Decoder, SphinxError> {
    let lm = format!("{MODEL_DIR}/en-us.lm.bin");
    // Made once per process, though both worker slots' recognisers may load at once.
    static DICT: OnceLock<PathBuf> = OnceLock::new();
    let dict = DICT.get_or_init(|| {
        word_dictionary(&cache_dir(), Path::new(&lm), Path::new(&format!("{MODEL_DIR}/cmudict-en-us.dict")))
    });
    let dict = dict.to_string_lossy().into_owned();
    // One forward pass without the flat-lexicon and lattice passes, and a cap on active
    // HMMs per frame: as accurate as the full search in half the time. The language weight is
    // 6 instead of the model's 6.5: unlikely sentences and unusual voices fit the models less.
    let options = [
        ("-lw", "6"),
        ("-lm", &lm),
        ("-dict", &dict),
        ("-remove_silence", "no"),
        ("-samprate", "16000"),
        ("-fwdflat", "no"),
        ("-bestpath", "no"),
        ("-maxhmmpf", "2000"),
    ];
    Decoder::new(&[&options[..], extra].concat())
}

/// The word recogniser's dictionary: the CMU dictionary's entries for the words the language
/// model knows (79,000 of 134,000; the search skips the others anyway, so the words recognised
/// are the same), written once to the cache folder and read from there after. Loading the
/// recogniser takes about a quarter less time with it (a sentence's `dynafex lipsync` without a
/// transcript 0.90-0.97 s -> 0.81-0.82 s, 144 -> 128 MB). Falls back to the whole dictionary when
/// the file cannot be made in `cache`.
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

/// Phone timings without a transcript: the words are recognised first, then their
/// pronunciations aligned as if they were the transcript. When no word is recognised (noise,
/// another language) the allphone search labels the phones directly.
pub fn recognize(samples: &[f32]) -> Result<Vec<TimedPhone>, SphinxError> {
    recognize_in(samples, Worker::plain(0))
}

/// Starts loading, on a background thread, the decoders of worker slot 0 that a lip-sync with
/// (`transcript`) or without a transcript will need, and the model the aligner scores with,
/// unless they are loaded: the load then overlaps reading the audio. Loading them later waits
/// for this load instead of repeating it.
pub fn preload(transcript: bool) {
    if ALIGN_DECODERS[0][0].get().is_some() && (transcript || WORD_DECODERS[0].get().is_some()) {
        return;
    }
    load_in_background(move || {
        if !transcript {
            let _ = word_decoder(0);
        }
        let _ = align_decoder(false, 0);
        let _ = senone_model();
    });
}

/// Runs `load` (decoder loading, whose result lands in the decoder statics) on a thread of its
/// own. Without the thread, the decoders simply load when first used.
pub(super) fn load_in_background(load: impl FnOnce() + Send + 'static) {
    let _ = std::thread::Builder::new().name("sphinx-load".into()).spawn(load);
}

/// One silence over `duration_secs`.
pub(super) fn silence_track(duration_secs: f64) -> Vec<TimedPhone> {
    vec![TimedPhone { start_secs: 0.0, end_secs: duration_secs, phone: "SIL".into() }]
}

/// [`recognize`] on the decoders of a `worker`.
pub fn recognize_in(samples: &[f32], worker: Worker) -> Result<Vec<TimedPhone>, SphinxError> {
    recognize_with_words_in(samples, worker).map(|(track, _)| track)
}

/// [`recognize_in`], and the words heard, in order: none when the audio is silent or the phone
/// recogniser labelled it (no word was recognised, or their alignment failed).
pub fn recognize_with_words_in(samples: &[f32], worker: Worker) -> Result<(Vec<TimedPhone>, Vec<String>), SphinxError> {
    if super::chunks::is_silent(samples) {
        return Ok((silence_track(samples.len() as f64 / 16_000.0), Vec::new()));
    }
    // The aligner of the recognised words loads on the other core meanwhile.
    let slot = worker.slot.min(DECODER_SLOTS - 1);
    if ALIGN_DECODERS[0][slot].get().is_none() {
        load_in_background(move || {
            let _ = align_decoder(false, slot);
            let _ = senone_model();
        });
    }
    let words = recognize_words_in(samples, worker)?;
    if !words.is_empty()
        && let Ok(track) = align_in(samples, &words.join(" "), worker.slot)
    {
        return Ok((track, words));
    }
    Ok((recognize_phones_in(samples, worker)?, Vec::new()))
}

/// The words spoken in 16 kHz mono `samples` (US English language model), fillers dropped, from
/// the word decoder of a `worker`. The decoder is fed senone scores computed on all cores
/// ([`SenoneModel::write_scores`], adapted to the worker's voice) while it searches; where the
/// model cannot be read that way, it scores the audio itself.
pub fn recognize_words_in(samples: &[f32], worker: Worker) -> Result<Vec<String>, SphinxError> {
    let pcm = to_i16(samples);
    let segments = {
        let decoder = word_decoder(worker.slot)?;
        let model = match worker.voice {
            Some(voice) => voice.model.as_deref(),
            None => senone_model(),
        };
        let mut locked = decoder.lock().unwrap_or_else(|p| p.into_inner());
        match model.filter(|_| locked.takes_scores()) {
            Some(model) => decode_words_from_scores(&mut locked, model, samples, &pcm)?,
            None => {
                drop(locked);
                with_voice(decoder, worker.voice)?.decode(&pcm)?
            }
        }
    };
    Ok(segments
        .iter()
        .map(|s| s.word.split('(').next().unwrap_or("").to_string())
        .filter(|w| !w.is_empty() && !w.starts_with(['<', '[', '+']))
        .collect())
}

/// Decodes `pcm` on the word recogniser `decoder` from the senone scores of `model` (every
/// codebook: the language model can reach every phone), computed on all cores while the
/// decoder searches: the same accuracy as the decoder scoring the audio itself, in two thirds of
/// the time.
pub(super) fn decode_words_from_scores(
    decoder: &mut Decoder,
    model: &SenoneModel,
    samples: &[f32],
    pcm: &[i16],
) -> Result<Vec<Segment>, SphinxError> {
    let features = decoder.features(pcm, model.frame_dims(), true)?;
    Scoring::new(model, features, model.all_codebooks(), Mixture::Decoder)
        .searching_sound_of(samples, 0.01)
        .decode(decoder)
}

/// Phone recognition with the allphone search and the phonetic language model, on the
/// decoder of a `worker`, loaded once per process and slot.
pub fn recognize_phones_in(samples: &[f32], worker: Worker) -> Result<Vec<TimedPhone>, SphinxError> {
    let decoder = loaded_once(&PHONE_DECODERS[worker.slot.min(DECODER_SLOTS - 1)], || {
        let lm = format!("{MODEL_DIR}/en-us-phone.lm.bin");
        Decoder::new(&[
            ("-allphone", &lm),
            ("-backtrace", "yes"),
            ("-beam", "1e-10"),
            ("-pbeam", "1e-10"),
            ("-lw", "2.0"),
            ("-remove_silence", "no"),
            ("-samprate", "16000"),
        ])
        .map_err(|e| e.to_string())
    })?;
    let segments = with_voice(decoder, worker.voice)?.decode(&to_i16(samples))?;
    Ok(segments_to_track(&segments, samples.len() as f64 / 16_000.0))
}

/// Which decoders a piece of work uses: those of a worker slot (below [`DECODER_SLOTS`]; each
/// worker thread of a lip-sync job has its own), and the voice they are adapted to, if any.
#[derive(Clone, Copy, Debug)]
pub struct Worker<'a> {
    /// The decoder slot.
    pub slot: usize,
    /// The voice adaptation; None for the acoustic model as it is.
    pub voice: Option<&'a Voice>,
}

impl Worker<'static> {
    /// The decoders of `slot`, not adapted.
    pub fn plain(slot: usize) -> Worker<'static> {
        Worker { slot, voice: None }
    }
}

/// The acoustic model's Gaussians, read once per process.
pub(super) fn model_gaussians() -> Result<&'static Gaussians, SphinxError> {
    static MODEL: OnceLock<Result<Gaussians, String>> = OnceLock::new();
    MODEL
        .get_or_init(|| Gaussians::read(&Path::new(MODEL_DIR).join("en-us")).map_err(|e| e.to_string()))
        .as_ref()
        .map_err(|e| SphinxError::NotInstalled(e.clone()))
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

    /// The voice, adapted from these features; None when they hold less than
    /// [`MIN_ADAPTATION_SECS`] of audio, or the model's Gaussians cannot be read.
    pub fn voice(&self) -> Option<Voice> {
        if self.frames.is_empty() {
            return None;
        }
        let model = model_gaussians().ok()?;
        let secs = self.frames.len() as f64 / model.frame_dims() as f64 * 0.01;
        if secs < MIN_ADAPTATION_SECS {
            return None;
        }
        let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).min(DECODER_SLOTS);
        let mllr = estimate_mllr(model, &self.frames, ADAPTATION_ROUNDS, ADAPTATION_PRIOR_FRAMES, workers);
        let model = senone_model().and_then(|m| Some(Arc::new(m.adapted(&mllr, &LogMath::new().ok()?))));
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
    let model = model_gaussians()?;
    let decoder = word_decoder(worker.slot)?;
    let frames =
        decoder.lock().unwrap_or_else(|p| p.into_inner()).features(&to_i16(samples), model.frame_dims(), false)?;
    Ok(VoiceFeatures { frames })
}

/// Locks `decoder` and adapts it to `transform` (a voice's, in PocketSphinx's text form), or
/// back to the acoustic model as it is when None.
pub(super) fn with_voice<'d>(
    decoder: &'d Mutex<Decoder>,
    voice: Option<&Voice>,
) -> Result<std::sync::MutexGuard<'d, Decoder>, SphinxError> {
    let mut guard = decoder.lock().unwrap_or_else(|p| p.into_inner());
    match voice {
        Some(voice) => guard.set_transform(&voice.transform, &cache_dir())?,
        None if guard.transform().is_some() => {
            let identity = Mllr::identity(&model_gaussians()?.stream_dims).to_sphinx_text();
            guard.set_transform(&identity, &cache_dir())?;
        }
        None => {}
    }
    Ok(guard)
}
