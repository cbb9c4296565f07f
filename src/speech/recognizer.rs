//! The recogniser's loaded state, owned by its caller: the PocketSphinx decoders of each worker
//! slot, the acoustic model laid out for scoring, and its Gaussians, each loaded the first time
//! it is asked for (loading the acoustic model costs more than aligning a line). The app holds
//! one for its whole run, a command line one per command; nothing of it is process-wide.

use super::adapt::{Gaussians, Mllr};
use super::lexicon::phone_dictionary;
use super::recognize::{Voice, cache_dir, word_dictionary};
use super::scoring::SenoneModel;
use super::sphinx::{AudioDecoder, Decoder, LogMath, MODEL_DIR, ScoreDecoder, SphinxError};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};

/// How many decoders of each kind a recogniser may hold: one per worker of a lip-sync job
/// ([`super::lipsync`] runs the pieces of a long file on up to this many cores).
pub const DECODER_SLOTS: usize = 2;

/// Something loaded once, or why it could not be (kept, and reported to every later caller).
type Loaded<T> = OnceLock<Result<T, String>>;

/// The decoders of one worker slot.
#[derive(Default)]
struct Slot {
    /// The aligners: default beams, and wide beams for a grammar path the pruning lost.
    aligners: [Loaded<Mutex<Searcher>>; 2],
    /// The word recogniser (US English language model, CMU dictionary).
    words: Loaded<Mutex<Searcher>>,
    /// The phone recogniser (allphone search, phonetic language model).
    phones: Loaded<Mutex<AudioDecoder>>,
}

/// The speech recogniser: its decoders per worker slot (below [`DECODER_SLOTS`]) and the
/// acoustic model they share, loaded as they are first used. A decoder's result depends a
/// little (a few ms at boundaries) on what it decoded before, so a caller that wants the same
/// result for the same work keeps one recogniser and gives it the work in the same order.
#[derive(Default)]
pub struct Recognizer {
    slots: [Slot; DECODER_SLOTS],
    senone_model: OnceLock<Option<SenoneModel>>,
    gaussians: Loaded<Gaussians>,
    word_dictionary: OnceLock<PathBuf>,
}

impl std::fmt::Debug for Recognizer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recognizer").field("model_loaded", &self.senone_model.get().is_some()).finish_non_exhaustive()
    }
}

/// An aligner or the word recogniser: fed senone scores computed outside it when the acoustic
/// model reads as a [`SenoneModel`] (faster, on all cores), else fed the audio.
pub(super) enum Searcher {
    Scores(ScoreDecoder),
    Audio(AudioDecoder),
}

impl Searcher {
    /// Adds a JSGF grammar search under `name` and makes it active.
    pub(super) fn set_jsgf(&mut self, name: &str, jsgf: &str) -> Result<(), SphinxError> {
        match self {
            Searcher::Scores(d) => d.set_jsgf(name, jsgf),
            Searcher::Audio(d) => d.set_jsgf(name, jsgf),
        }
    }

    /// The features its front end computes ([`Decoder::features`]).
    pub(super) fn features(
        &mut self,
        samples: &[i16],
        dims: usize,
        final_frame: bool,
    ) -> Result<Vec<f32>, SphinxError> {
        match self {
            Searcher::Scores(d) => d.features(samples, dims, final_frame),
            Searcher::Audio(d) => d.features(samples, dims, final_frame),
        }
    }
}

/// Locks a decoder; one that panicked while held is still usable (each utterance starts afresh).
pub(super) fn lock<T>(decoder: &Mutex<T>) -> MutexGuard<'_, T> {
    decoder.lock().unwrap_or_else(|p| p.into_inner())
}

/// The value in `cell`, made by `make` the first time it is asked for.
fn loaded<T>(cell: &Loaded<T>, make: impl FnOnce() -> Result<T, String>) -> Result<&T, SphinxError> {
    cell.get_or_init(make).as_ref().map_err(|e| SphinxError::NotInstalled(e.clone()))
}

impl Recognizer {
    /// A recogniser with nothing loaded yet.
    pub fn new() -> Recognizer {
        Recognizer::default()
    }

    /// The decoders of worker `slot` (the last slot for any beyond it), not adapted to a voice.
    pub fn worker(&self, slot: usize) -> Worker<'_> {
        Worker { recognizer: self, slot: slot.min(DECODER_SLOTS - 1), voice: None }
    }

    /// Starts loading, on a background thread, the decoders of worker slot 0 that a lip-sync
    /// with (`transcript`) or without a transcript will need, and the model the aligner scores
    /// with, unless they are loaded: the load then overlaps reading the audio. Asking for them
    /// meanwhile waits for this load instead of repeating it.
    pub fn preload(self: &Arc<Self>, transcript: bool) {
        let slot = &self.slots[0];
        if slot.aligners[0].get().is_some() && (transcript || slot.words.get().is_some()) {
            return;
        }
        let recognizer = Arc::clone(self);
        // Without the thread, the decoders simply load when first used.
        let _ = std::thread::Builder::new().name("sphinx-load".into()).spawn(move || {
            if !transcript {
                let _ = recognizer.words(0);
            }
            let _ = recognizer.aligner(false, 0);
        });
    }

    /// Whether slot `slot`'s default aligner is loaded (or failed to load).
    pub(super) fn has_aligner(&self, slot: usize) -> bool {
        self.slots[slot.min(DECODER_SLOTS - 1)].aligners[0].get().is_some()
    }

    /// A new decoder of the kind this recogniser's aligners and word recogniser are: fed
    /// scores when the model reads as a [`SenoneModel`].
    fn searcher(&self, options: &[(&str, &str)]) -> Result<Searcher, SphinxError> {
        Ok(match self.senone_model() {
            Some(_) => Searcher::Scores(Decoder::new(options)?),
            None => Searcher::Audio(Decoder::new(options)?),
        })
    }

    /// Worker `slot`'s aligner, default beams or `wide` ones.
    pub(super) fn aligner(&self, wide: bool, slot: usize) -> Result<&Mutex<Searcher>, SphinxError> {
        loaded(&self.slots[slot.min(DECODER_SLOTS - 1)].aligners[usize::from(wide)], || {
            let dict = phone_dictionary().map_err(|e| e.to_string())?.to_string_lossy().into_owned();
            let (beam, wbeam) = if wide { ("1e-80", "1e-60") } else { ("1e-48", "7e-29") };
            self.searcher(&[
                ("-dict", &dict),
                ("-remove_silence", "no"),
                ("-samprate", "16000"),
                ("-beam", beam),
                ("-pbeam", beam),
                ("-wbeam", wbeam),
                ("-frate", "200"),
                // No phone-loop lookahead: the grammar search does not use it.
                ("-pl_window", "0"),
            ])
            .map(Mutex::new)
            .map_err(|e| e.to_string())
        })
    }

    /// Worker `slot`'s word recogniser.
    pub(super) fn words(&self, slot: usize) -> Result<&Mutex<Searcher>, SphinxError> {
        loaded(&self.slots[slot.min(DECODER_SLOTS - 1)].words, || {
            let options = self.word_options();
            let options: Vec<(&str, &str)> = options.iter().map(|(k, v)| (*k, v.as_str())).collect();
            self.searcher(&options).map(Mutex::new).map_err(|e| e.to_string())
        })
    }

    /// A new word recogniser fed `Input`, with the options of [`Recognizer::words`] and `extra`.
    #[cfg(test)]
    pub(super) fn new_word_decoder<Input>(&self, extra: &[(&str, &str)]) -> Result<Decoder<Input>, SphinxError> {
        let options = self.word_options();
        let options: Vec<(&str, &str)> = options.iter().map(|(k, v)| (*k, v.as_str())).collect();
        Decoder::new(&[&options[..], extra].concat())
    }

    /// The word recogniser's options. One forward pass without the flat-lexicon and lattice
    /// passes, and a cap on active HMMs per frame: as accurate as the full search in half the
    /// time. The language weight is 6 instead of the model's 6.5: unlikely sentences and
    /// unusual voices fit the models less.
    fn word_options(&self) -> [(&'static str, String); 8] {
        let lm = format!("{MODEL_DIR}/en-us.lm.bin");
        // Made once, though both worker slots' recognisers may load at once.
        let dict = self.word_dictionary.get_or_init(|| {
            word_dictionary(&cache_dir(), Path::new(&lm), Path::new(&format!("{MODEL_DIR}/cmudict-en-us.dict")))
        });
        [
            ("-lw", "6".into()),
            ("-lm", lm),
            ("-dict", dict.to_string_lossy().into_owned()),
            ("-remove_silence", "no".into()),
            ("-samprate", "16000".into()),
            ("-fwdflat", "no".into()),
            ("-bestpath", "no".into()),
            ("-maxhmmpf", "2000".into()),
        ]
    }

    /// Worker `slot`'s phone recogniser, fed audio.
    pub(super) fn phones(&self, slot: usize) -> Result<&Mutex<AudioDecoder>, SphinxError> {
        loaded(&self.slots[slot.min(DECODER_SLOTS - 1)].phones, || {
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
            .map(Mutex::new)
            .map_err(|e| e.to_string())
        })
    }

    /// The acoustic model laid out for scoring outside the decoders; None when it cannot be
    /// read that way (the decoders then score the audio themselves).
    pub(super) fn senone_model(&self) -> Option<&SenoneModel> {
        self.senone_model
            .get_or_init(|| {
                let math = LogMath::new().ok()?;
                SenoneModel::read(&Path::new(MODEL_DIR).join("en-us"), &math).ok()
            })
            .as_ref()
    }

    /// The acoustic model's Gaussians, for voice adaptation.
    pub(super) fn gaussians(&self) -> Result<&Gaussians, SphinxError> {
        loaded(&self.gaussians, || Gaussians::read(&Path::new(MODEL_DIR).join("en-us")).map_err(|e| e.to_string()))
    }

    /// Adapts the audio decoder `decoder` to `voice`, or back to the acoustic model as it is
    /// when None.
    pub(super) fn adapt(&self, decoder: &mut AudioDecoder, voice: Option<&Voice>) -> Result<(), SphinxError> {
        match voice {
            Some(voice) => decoder.set_transform(&voice.transform, &cache_dir()),
            None if decoder.transform().is_some() => {
                let identity = Mllr::identity(&self.gaussians()?.stream_dims).to_sphinx_text();
                decoder.set_transform(&identity, &cache_dir())
            }
            None => Ok(()),
        }
    }
}

/// Which decoders a piece of work uses: those of a worker slot of a [`Recognizer`] (each
/// worker thread of a lip-sync job has its own), and the voice the recognisers are adapted to,
/// if any. The aligners are never adapted (see [`Voice`]).
#[derive(Clone, Copy, Debug)]
pub struct Worker<'a> {
    /// Whose decoders.
    pub recognizer: &'a Recognizer,
    /// The decoder slot, below [`DECODER_SLOTS`].
    pub slot: usize,
    /// The voice adaptation; None for the acoustic model as it is.
    pub voice: Option<&'a Voice>,
}

impl<'a> Worker<'a> {
    /// The same decoders, their recognisers adapted to `voice`.
    pub fn adapted_to(self, voice: Option<&'a Voice>) -> Worker<'a> {
        Worker { voice, ..self }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::Recognizer;
    use std::sync::{Arc, OnceLock};

    /// The recogniser the unit tests share: its decoders load once per test binary.
    pub(crate) fn shared_recognizer() -> Arc<Recognizer> {
        static SHARED: OnceLock<Arc<Recognizer>> = OnceLock::new();
        SHARED.get_or_init(|| Arc::new(Recognizer::new())).clone()
    }

    /// [`shared_recognizer`], borrowed.
    pub(crate) fn rec() -> &'static Recognizer {
        static SHARED: OnceLock<Arc<Recognizer>> = OnceLock::new();
        SHARED.get_or_init(shared_recognizer)
    }
}
