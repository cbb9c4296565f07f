//! Lip-sync of a whole file as a job: long audio is cut at pauses (`chunks`), each piece aligned
//! or recognised on its own (bounded work per decoder call), the pieces shared between the cores
//! (one decoder slot per worker thread), progress reported per piece, and a cancel flag checked
//! between pieces. With a transcript and several pieces, the pieces are aligned in order, each
//! taking the next words of the transcript, as many as its audio holds (`align_windows`).

use super::align::{
    DECODER_SLOTS, Recognizer, VoiceFeatures, Worker, align_as_much, align_window, recognize, recognize_phones,
    recognize_with_words, silence_track, transcript_words_and_pauses, voice_features,
};
use super::chunks::{loud_frames_before, pause_pieces, sound_frames_before, split_at_pauses};
use super::sphinx::SphinxError;
use crate::phonemes::TimedPhone;
use std::ops::Range;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, channel, sync_channel};
use thiserror::Error;

/// The longest piece decoded at once.
pub const PIECE_SECS: f64 = 30.0;

/// Errors of a lip-sync job.
#[derive(Debug, Error)]
pub enum LipsyncError {
    /// The recogniser failed or is missing.
    #[error(transparent)]
    Sphinx(#[from] SphinxError),
    /// The job was cancelled.
    #[error("lip-sync cancelled")]
    Cancelled,
}

/// What a lip-sync made: the track, and the transcript's words it could not place.
#[derive(Clone, Debug, PartialEq)]
pub struct Lipsync {
    /// Timed phones over the whole audio.
    pub phones: Vec<TimedPhone>,
    /// Without a transcript, the words the recogniser heard, in order: a draft transcript for
    /// the user to correct and lip-sync again with (the phones then follow the words). Empty
    /// with a transcript, and over audio that only the phone recogniser could label.
    pub words_heard: Vec<String>,
    /// The end of the transcript that the audio does not hold (empty when all of it was
    /// placed, and without a transcript).
    pub words_left_out: Vec<String>,
    /// Stretches (start, end seconds) of speech that a transcript does not explain: left
    /// silent though the audio is loud there, or held as one phone for longer than speech holds
    /// one. Speech the transcript may be missing.
    pub unscripted_sound: Vec<(f64, f64)>,
}

/// Longer than any phone of the 80 dev and held-out sentences aligned with their transcripts
/// (the longest: 0.37 s) by a wide margin; an aligner given too few words holds one phone over
/// the rest of the speech ("The birch canoe" for the whole of s01: its AH lasts 1.06 s).
const MAX_PLAUSIBLE_PHONE_SECS: f64 = 0.6;

/// The shortest silence of an aligned track that [`unscripted_sound`] looks into.
const UNSCRIPTED_MIN_SECS: f64 = 0.5;

/// The silences of an aligned `track` that last [`UNSCRIPTED_MIN_SECS`] or more and are loud
/// like speech ([`loud_frames_before`]) in at least 30% of their 10 ms frames. None of the 80
/// sentences of the dev and held-out sets, aligned with their transcripts, has one.
fn unscripted_sound(track: &[TimedPhone], samples: &[f32]) -> Vec<(f64, f64)> {
    let sound_before = loud_frames_before(samples);
    let frame = |secs: f64| ((secs * 100.0).round() as usize).min(sound_before.len() - 1);
    let loud = |p: &TimedPhone| {
        let (a, b) = (frame(p.start_secs), frame(p.end_secs));
        10 * (sound_before[b] - sound_before[a]) >= 3 * (b - a)
    };
    track
        .iter()
        .filter(|p| {
            let secs = p.end_secs - p.start_secs;
            if p.phone == "SIL" { secs >= UNSCRIPTED_MIN_SECS && loud(p) } else { secs > MAX_PLAUSIBLE_PHONE_SECS }
        })
        .map(|p| (p.start_secs, p.end_secs))
        .collect()
}

impl Lipsync {
    /// A warning for the user when the transcript and the audio do not cover each other: part
    /// of the transcript was left out, or sound was left silent.
    pub fn note(&self) -> Option<String> {
        let mut notes = Vec::new();
        let n = self.words_left_out.len();
        if n > 0 {
            let shown: Vec<&str> = self.words_left_out.iter().take(6).map(String::as_str).collect();
            let more = if n > shown.len() { " ..." } else { "" };
            notes.push(format!(
                "the audio ends before the transcript does: its last {n} word{} ({}{more}) were not placed",
                if n == 1 { "" } else { "s" },
                shown.join(" ")
            ));
        }
        if !self.unscripted_sound.is_empty() {
            let secs: f64 = self.unscripted_sound.iter().map(|(a, b)| b - a).sum();
            let at: Vec<String> =
                self.unscripted_sound.iter().take(3).map(|(a, b)| format!("{a:.1}-{b:.1} s")).collect();
            let more = if self.unscripted_sound.len() > 3 { ", ..." } else { "" };
            notes.push(format!(
                "{secs:.1} s of speech ({}{more}) is not explained by the transcript (left silent, or one phone held over it): is part of the transcript missing?",
                at.join(", ")
            ));
        }
        (!notes.is_empty()).then(|| notes.join("; "))
    }
}

/// How far a job is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Seconds of audio done.
    pub done_secs: f64,
    /// Seconds in all.
    pub total_secs: f64,
}

/// Runs `work(piece, slot)` for every piece on up to `workers` threads, each with its own
/// decoder slot, and returns the results in piece order. `on_done(piece)` is called on the
/// calling thread as pieces finish. Stops at the first error (of the pieces that ran, the
/// earliest one's error is returned) or when `cancel` is set.
fn run_pieces<T: Send>(
    pieces: usize,
    workers: usize,
    cancel: &AtomicBool,
    on_done: &mut dyn FnMut(usize),
    work: impl Fn(usize, usize) -> Result<T, SphinxError> + Sync,
) -> Result<Vec<T>, LipsyncError> {
    if pieces == 0 {
        return Ok(Vec::new());
    }
    let failed = AtomicBool::new(false);
    let mut results: Vec<Option<Result<T, SphinxError>>> = (0..pieces).map(|_| None).collect();
    let workers = workers.clamp(1, DECODER_SLOTS);
    std::thread::scope(|scope| {
        let (tx, rx) = channel();
        for slot in 0..workers {
            let (tx, failed, work) = (tx.clone(), &failed, &work);
            scope.spawn(move || {
                // Worker `slot` takes every `workers`-th piece, in order, so each decoder sees
                // the same pieces in the same order on every run: a decoder's result depends a
                // little (a few ms at boundaries) on what it decoded before.
                for k in (slot..pieces).step_by(workers) {
                    if cancel.load(Ordering::Relaxed) || failed.load(Ordering::Relaxed) {
                        break;
                    }
                    let result = work(k, slot);
                    if result.is_err() {
                        failed.store(true, Ordering::Relaxed);
                    }
                    if tx.send((k, result)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (k, result) in rx {
            if result.is_ok() {
                on_done(k);
            }
            results[k] = Some(result);
        }
    });
    let mut out = Vec::with_capacity(pieces);
    for result in results {
        match result {
            Some(Ok(v)) => out.push(v),
            Some(Err(e)) => return Err(e.into()),
            None if failed.load(Ordering::Relaxed) => continue, // the error is in a later piece
            None => return Err(LipsyncError::Cancelled),
        }
    }
    if out.len() < pieces {
        return Err(LipsyncError::Cancelled);
    }
    Ok(out)
}

/// Appends a phone, merging it into the last one when both are silence.
fn push_merging_silence(track: &mut Vec<TimedPhone>, p: TimedPhone) {
    match track.last_mut() {
        Some(last) if last.phone == "SIL" && p.phone == "SIL" => last.end_secs = p.end_secs,
        _ => track.push(p),
    }
}

/// How a lip-sync runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LipsyncOptions {
    /// Without a transcript: adapt the acoustic model to the voice (an MLLR transform
    /// estimated from the first [`ADAPTATION_SECS`] of audio, [`super::adapt`]) before
    /// recognising: more accurate on unusual voices, for about a fifth more time.
    pub adapt_to_voice: bool,
}

impl Default for LipsyncOptions {
    fn default() -> Self {
        LipsyncOptions { adapt_to_voice: true }
    }
}

/// How much of the audio's start a voice is adapted from: far more than the transform needs
/// (a sentence of 2-3 s already gives most of the gain), little work next to recognising it.
pub const ADAPTATION_SECS: f64 = 60.0;

/// Lip-syncs 16 kHz mono samples on `recognizer`, with or without a transcript, with the
/// default options.
pub fn lipsync(
    recognizer: &Recognizer,
    samples: &[f32],
    transcript: Option<&str>,
    progress: &mut dyn FnMut(Progress),
    cancel: &AtomicBool,
) -> Result<Lipsync, LipsyncError> {
    lipsync_with(recognizer, samples, transcript, LipsyncOptions::default(), progress, cancel)
}

/// Lip-syncs 16 kHz mono samples on `recognizer`, with or without a transcript. Without one, the voice is
/// measured on the first pieces, then the pieces of a long file are recognised on as many
/// cores as there are decoder slots; with one, they are aligned in order on one core. Progress
/// counts audio seconds done.
pub fn lipsync_with(
    recognizer: &Recognizer,
    samples: &[f32],
    transcript: Option<&str>,
    options: LipsyncOptions,
    progress: &mut dyn FnMut(Progress),
    cancel: &AtomicBool,
) -> Result<Lipsync, LipsyncError> {
    let total_secs = samples.len() as f64 / 16_000.0;
    let pieces = split_at_pauses(samples, PIECE_SECS);
    // Long pauses, cut out into pieces of their own, and silent audio are silence without
    // decoding (a silent piece is pause throughout).
    let pause = pause_pieces(samples, &pieces);
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).min(pieces.len());
    let piece_secs = |k: usize| pieces[k].len() as f64 / 16_000.0;
    // The pieces the voice is measured on.
    let first_pieces = if transcript.is_none() && options.adapt_to_voice {
        pieces.iter().take_while(|p| p.start as f64 / 16_000.0 < ADAPTATION_SECS).count()
    } else {
        0
    };
    let mut done_secs = 0.0;
    let mut report = |k: usize| {
        done_secs += piece_secs(k);
        progress(Progress { done_secs: done_secs.min(total_secs), total_secs });
    };
    if let Some(t) = transcript {
        let words = transcript_words_and_pauses(t);
        let (phones, placed) = if pieces.len() > 1 {
            align_windows(recognizer.worker(0), samples, &pieces, &pause, &words, cancel, &mut report)?
        } else {
            if cancel.load(Ordering::Relaxed) {
                return Err(LipsyncError::Cancelled);
            }
            let (phones, placed) = align_as_much(samples, &words, recognizer.worker(0))?;
            report(0);
            (vec![phones], placed)
        };
        let words_left_out = words.get(placed..).unwrap_or_default().iter().map(|(w, _)| w.clone()).collect();
        let phones = join_pieces(&pieces, phones);
        let unscripted_sound = unscripted_sound(&phones, samples);
        return Ok(Lipsync { phones, words_heard: Vec::new(), words_left_out, unscripted_sound });
    }
    let recognise = |k: usize, worker: Worker| {
        let audio = &samples[pieces[k].clone()];
        if pause[k] {
            return Ok((silence_track(piece_secs(k)), Vec::new()));
        }
        let (track, words) = recognize_with_words(audio, worker)?;
        Ok((fill_unrecognised_speech(track, audio, worker), words))
    };
    let mut features = VoiceFeatures::default();
    // A voice whose features cannot be computed is recognised as it is; pause pieces (whose
    // features are degenerate when silent) say nothing about it.
    let measured = run_pieces(first_pieces, workers, cancel, &mut |_| {}, |k, slot| {
        let audio = &samples[pieces[k].clone()];
        Ok(if pause[k] { None } else { voice_features(audio, recognizer.worker(slot)).ok() })
    })?;
    for piece in measured.into_iter().flatten() {
        features.extend(&piece);
    }
    let voice = features.voice(recognizer);
    let recognised = run_pieces(pieces.len(), workers, cancel, &mut report, |k, slot| {
        recognise(k, recognizer.worker(slot).adapted_to(voice.as_ref()))
    })?;
    let (phones, words): (Vec<_>, Vec<_>) = recognised.into_iter().unzip();
    Ok(Lipsync {
        phones: join_pieces(&pieces, phones),
        words_heard: words.concat(),
        words_left_out: Vec::new(),
        unscripted_sound: Vec::new(),
    })
}

/// Gives phones to the speech the word recogniser left out: where a recognised track is silent
/// over loud audio, or holds one phone too long ([`unscripted_sound`]), the phone recogniser
/// labels that stretch instead. espeak-ng's m7 voice saying "The set of china hit the floor
/// with a crash." came out as the one word "we're" and 1.5 s of silence over the speech.
fn fill_unrecognised_speech(track: Vec<TimedPhone>, samples: &[f32], worker: Worker) -> Vec<TimedPhone> {
    let stretches = unscripted_sound(&track, samples);
    if stretches.is_empty() {
        return track;
    }
    let mut out: Vec<TimedPhone> = Vec::with_capacity(track.len());
    for p in track {
        if !stretches.contains(&(p.start_secs, p.end_secs)) {
            push_merging_silence(&mut out, p);
            continue;
        }
        let (a, b) = ((p.start_secs * 16_000.0) as usize, ((p.end_secs * 16_000.0) as usize).min(samples.len()));
        // A stretch the phone recogniser cannot decode keeps what the word recogniser gave.
        let Ok(phones) = recognize_phones(&samples[a..b], worker) else {
            push_merging_silence(&mut out, p);
            continue;
        };
        for q in phones {
            let q = TimedPhone {
                start_secs: (q.start_secs + p.start_secs).min(p.end_secs),
                end_secs: (q.end_secs + p.start_secs).min(p.end_secs),
                phone: q.phone,
            };
            if q.end_secs > q.start_secs {
                push_merging_silence(&mut out, q);
            }
        }
        // The stretch ends where the phone did, whatever the phone recogniser's rounding.
        if let Some(last) = out.last_mut() {
            last.end_secs = p.end_secs;
        }
    }
    out
}

/// The tracks of the pieces as one track over the whole audio.
fn join_pieces(pieces: &[Range<usize>], phones: Vec<Vec<TimedPhone>>) -> Vec<TimedPhone> {
    let mut track: Vec<TimedPhone> = Vec::new();
    for (piece, piece_phones) in pieces.iter().zip(phones) {
        let offset = piece.start as f64 / 16_000.0;
        for p in piece_phones {
            let p = TimedPhone { start_secs: p.start_secs + offset, end_secs: p.end_secs + offset, phone: p.phone };
            push_merging_silence(&mut track, p);
        }
    }
    track
}

/// Aligns a long transcript piece by piece, in order: each piece must take the words its
/// share of the remaining audio's sound suggests, at least half of them, and may take up to
/// half as many again and a few more, the aligner deciding where the piece's speech ends; the
/// next piece starts at the first word not taken. One decoder, one pass over the audio. A
/// silent piece, or a long pause (`pause`), takes no words; a piece that cannot be aligned is
/// recognised instead and takes its estimated share of words; the last piece with sound takes
/// as many of the rest as it holds. Returns the pieces' tracks and how many words were placed.
fn align_windows(
    worker: Worker,
    samples: &[f32],
    pieces: &[Range<usize>],
    pause: &[bool],
    words: &[(String, bool)],
    cancel: &AtomicBool,
    report: &mut dyn FnMut(usize),
) -> Result<(Vec<Vec<TimedPhone>>, usize), LipsyncError> {
    let mut out = Vec::with_capacity(pieces.len());
    let mut next = 0usize;
    let sound_before = sound_frames_before(samples);
    let sound = |from: usize, to: usize| {
        let at = |sample: usize| sound_before[(sample / 160).min(sound_before.len() - 1)];
        at(to).saturating_sub(at(from))
    };
    for (k, piece) in pieces.iter().enumerate() {
        if cancel.load(Ordering::Relaxed) {
            return Err(LipsyncError::Cancelled);
        }
        let audio = &samples[piece.clone()];
        if pause[k] {
            // A silent stretch, or a long pause, takes none of the words.
            out.push(silence_track(audio.len() as f64 / 16_000.0));
            report(k);
            continue;
        }
        let left = &words[next.min(words.len())..];
        // The last piece with sound takes the rest of the words.
        let last = pause[k + 1..].iter().all(|p| *p);
        // The words are shared out by sound, not by time: a long silence takes none.
        let remaining_sound = sound(piece.start, samples.len()).max(1) as f64;
        let expected = left.len() as f64 * sound(piece.start, piece.end) as f64 / remaining_sound;
        let (required, window) = if last {
            (left.len(), left.len())
        } else {
            ((expected * 0.5) as usize, ((expected * 1.5).ceil() as usize + 4).min(left.len()))
        };
        let phones = if window == 0 {
            recognize(audio, worker)?
        } else {
            let aligned = if last {
                align_as_much(audio, left, worker)
            } else {
                align_window(audio, &left[..window], required.min(window), worker)
            };
            match aligned {
                Ok((phones, used)) => {
                    next += used;
                    phones
                }
                Err(_) => {
                    next += expected.round() as usize;
                    recognize(audio, worker)?
                }
            }
        };
        out.push(phones);
        report(k);
    }
    Ok((out, next.min(words.len())))
}

/// What a background job reports.
#[derive(Debug)]
pub enum JobEvent {
    /// Progress so far.
    Progress(Progress),
    /// The result; the last event.
    Done(Result<Lipsync, LipsyncError>),
}

/// A lip-sync running on its own thread ("lipsync"), reporting through a bounded channel.
pub struct LipsyncJob {
    /// Events, ending with `Done`.
    pub events: Receiver<JobEvent>,
    cancel: Arc<AtomicBool>,
}

impl LipsyncJob {
    /// Starts lip-syncing `samples` (16 kHz mono) on `recognizer`.
    pub fn spawn(
        recognizer: Arc<Recognizer>,
        samples: Vec<f32>,
        transcript: Option<String>,
        options: LipsyncOptions,
    ) -> std::io::Result<LipsyncJob> {
        let (tx, events): (SyncSender<JobEvent>, _) = sync_channel(64);
        let cancel = Arc::new(AtomicBool::new(false));
        let flag = cancel.clone();
        std::thread::Builder::new().name("lipsync".into()).spawn(move || {
            let mut report = |p: Progress| {
                // Progress may be dropped when the receiver lags; the result never is.
                let _ = tx.try_send(JobEvent::Progress(p));
            };
            let result = lipsync_with(&recognizer, &samples, transcript.as_deref(), options, &mut report, &flag);
            let _ = tx.send(JobEvent::Done(result));
        })?;
        Ok(LipsyncJob { events, cancel })
    }

    /// Asks the job to stop at the next piece.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// The cancel flag, for a signal handler.
    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        self.cancel.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::speech::recognizer::tests::{rec, shared_recognizer};

    #[test]
    fn pieces_run_on_two_workers_come_back_in_order_and_stop_at_an_error() {
        let never = AtomicBool::new(false);
        let mut finished = Vec::new();
        let slots = std::sync::Mutex::new(std::collections::BTreeSet::new());
        let out = run_pieces(7, 2, &never, &mut |k| finished.push(k), |k, slot| {
            slots.lock().unwrap().insert(slot);
            std::thread::sleep(std::time::Duration::from_millis(((7 - k) * 3) as u64));
            Ok(k * 10)
        })
        .unwrap();
        assert_eq!(out, vec![0, 10, 20, 30, 40, 50, 60]);
        finished.sort_unstable();
        assert_eq!(finished, (0..7).collect::<Vec<_>>());
        assert_eq!(slots.into_inner().unwrap().into_iter().collect::<Vec<_>>(), vec![0, 1]);
        let failing = run_pieces(6, 2, &never, &mut |_| {}, |k, _| {
            if k >= 3 { Err(SphinxError::Decode(format!("piece {k}"))) } else { Ok(k) }
        });
        // The other worker may stop before or after its own failing piece: either error is fine,
        // a success is not.
        assert!(
            matches!(failing, Err(LipsyncError::Sphinx(SphinxError::Decode(m))) if m == "piece 3" || m == "piece 4")
        );
        let cancelled = AtomicBool::new(true);
        assert!(matches!(run_pieces(3, 2, &cancelled, &mut |_| {}, |k, _| Ok(k)), Err(LipsyncError::Cancelled)));
    }

    #[test]
    fn a_cancelled_job_stops_with_cancelled() {
        let flag = AtomicBool::new(true);
        let r = lipsync(rec(), &vec![0.0; 16_000 * 40], None, &mut |_| {}, &flag);
        assert!(matches!(r, Err(LipsyncError::Cancelled)));
    }

    /// The dev set's festival voice (its copy in tests/data/lipsync), when PocketSphinx is
    /// installed (CI must have it).
    fn festival_dev_set() -> Option<std::path::PathBuf> {
        if !super::super::sphinx::available() {
            crate::testing::skip("PocketSphinx is not installed");
            return None;
        }
        Some(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/lipsync/festival_kal"))
    }

    #[test]
    fn adapting_to_an_unusual_voice_recognises_it_better_and_leaves_the_decoders_as_they_were() {
        let Some(festival) = festival_dev_set() else { return };
        let dir = festival.with_file_name("espeak");
        let samples = crate::audio::read_for_analysis(&dir.join("s03.wav")).unwrap();
        let truth_text = std::fs::read_to_string(dir.join("s03.arpa.tsv")).unwrap();
        let truth =
            crate::phonemes::import_phonemes(&truth_text, crate::phonemes::PhonemeFormat::Tsv, 100.0, None).unwrap();
        let never = AtomicBool::new(false);
        let plain = LipsyncOptions { adapt_to_voice: false };
        let accuracy = |options: LipsyncOptions| {
            let track = lipsync_with(rec(), &samples, None, options, &mut |_| {}, &never).unwrap().phones;
            crate::phonemes::eval::score(&truth, &track).accuracy()
        };
        let before = accuracy(plain);
        let adapted = accuracy(LipsyncOptions::default());
        // espeak's formant voice is far from the model's speakers: 0.53 as it is, 0.76 adapted.
        assert!(adapted > before + 0.15, "adapted {adapted:.3}, as it is {before:.3}");
        // The decoders are shared: after an adapted job, a plain one scores as before (a
        // decoder's history moves boundaries by a few ms at most).
        let after = accuracy(plain);
        assert!((after - before).abs() < 0.01, "as it is: {before:.3} before, {after:.3} after");
    }

    #[test]
    fn speech_the_word_recogniser_left_silent_gets_phones_from_the_phone_recogniser() {
        let Some(dir) = festival_dev_set() else { return };
        let samples = crate::audio::read_for_analysis(&dir.join("s01.wav")).unwrap();
        let secs = samples.len() as f64 / 16_000.0;
        // As if only the first word had been recognised: the rest of the sentence is silent.
        let track = vec![
            TimedPhone::new(0.0, 0.3, "SIL"),
            TimedPhone::new(0.3, 0.4, "DH"),
            TimedPhone::new(0.4, 0.45, "AH"),
            TimedPhone::new(0.45, secs, "SIL"),
        ];
        let filled = fill_unrecognised_speech(track.clone(), &samples, rec().worker(0));
        assert_eq!(&filled[..3], &track[..3]);
        let spoken = filled.iter().skip(3).filter(|p| p.phone != "SIL").count();
        assert!(spoken > 15, "{filled:?}");
        assert!(filled.windows(2).all(|w| (w[0].end_secs - w[1].start_secs).abs() < 1e-9), "{filled:?}");
        assert_eq!(filled.last().map(|p| p.end_secs), Some(secs));
        // A track that explains the speech is left as it is.
        let recognised = lipsync(rec(), &samples, None, &mut |_| {}, &AtomicBool::new(false)).unwrap().phones;
        assert_eq!(fill_unrecognised_speech(recognised.clone(), &samples, rec().worker(0)), recognised);
    }

    #[test]
    fn silent_audio_is_silence_and_a_silent_stretch_takes_no_words() {
        let never = AtomicBool::new(false);
        let silence = vec![0.0f32; 32_000];
        let track = lipsync(rec(), &silence, None, &mut |_| {}, &never).unwrap().phones;
        assert_eq!(track, vec![TimedPhone { start_secs: 0.0, end_secs: 2.0, phone: "SIL".into() }]);
        let err = lipsync(rec(), &silence, Some("hello"), &mut |_| {}, &never).unwrap_err();
        assert!(err.to_string().contains("no sound"), "{err}");
        let Some(dir) = festival_dev_set() else { return };
        // Three sentences, 65 s of digital silence (a piece of its own), three more sentences.
        let mut samples = Vec::new();
        let mut text = String::new();
        let mut gap = 0.0..0.0;
        for k in 1..=6 {
            if k == 4 {
                let start = samples.len() as f64 / 16_000.0;
                samples.extend(std::iter::repeat_n(0.0f32, 16_000 * 65));
                gap = start..samples.len() as f64 / 16_000.0;
            }
            let base = dir.join(format!("s{k:02}"));
            samples.extend(crate::audio::read_for_analysis(&base.with_extension("wav")).unwrap());
            text.push_str(&std::fs::read_to_string(base.with_extension("txt")).unwrap());
            text.push(' ');
        }
        let track = lipsync(rec(), &samples, Some(&text), &mut |_| {}, &never).unwrap().phones;
        let spoken = |range: std::ops::Range<f64>| {
            track.iter().filter(|p| p.phone != "SIL" && p.start_secs >= range.start && p.end_secs <= range.end).count()
        };
        assert_eq!(spoken(gap.start + 0.5..gap.end - 0.5), 0, "no words in the silence");
        let total = samples.len() as f64 / 16_000.0;
        let (before, after) = (spoken(0.0..gap.start + 0.5), spoken(gap.end - 0.5..total));
        // Both halves keep their words (the truth has 77 and 71 phones), none left in the gap.
        assert!(before > 60 && after > 60, "{before} phones before the gap, {after} after");
    }

    #[test]
    fn the_words_heard_in_every_piece_come_back_in_order() {
        let Some(dir) = festival_dev_set() else { return };
        // Two sentences 65 s apart: the long pause is a piece (or two) of its own.
        let read = |k: usize| crate::audio::read_for_analysis(&dir.join(format!("s{k:02}.wav"))).unwrap();
        let mut samples = read(1);
        samples.extend(std::iter::repeat_n(0.0f32, 16_000 * 65));
        samples.extend(read(2));
        let never = AtomicBool::new(false);
        let result = lipsync(rec(), &samples, None, &mut |_| {}, &never).unwrap();
        let heard = result.words_heard.join(" ");
        // "The birch canoe slid on the smooth planks." and "Glue the sheet to the dark blue
        // background." (heard alone as "the birch canoe slid on those with blanks" and "blew
        // the shade to the dark blue background").
        let (first, second) = (heard.find("birch canoe"), heard.find("dark blue background"));
        assert!(first.is_some() && second.is_some() && first < second, "{heard}");
        // With a transcript, nothing is heard.
        let text = "The birch canoe slid on the smooth planks. Glue the sheet to the dark blue background.";
        assert!(lipsync(rec(), &samples, Some(text), &mut |_| {}, &never).unwrap().words_heard.is_empty());
    }

    #[test]
    fn a_transcript_and_audio_that_do_not_cover_each_other_are_placed_as_far_as_they_go_and_named() {
        let Some(dir) = festival_dev_set() else { return };
        let read = |name: &str, ext: &str| std::fs::read_to_string(dir.join(name).with_extension(ext)).unwrap();
        let samples = crate::audio::read_for_analysis(&dir.join("s01.wav")).unwrap();
        // The first line was recorded; the script goes on with the second.
        let script = format!("{} {}", read("s01", "txt"), read("s02", "txt"));
        let never = AtomicBool::new(false);
        let result = lipsync(rec(), &samples, Some(&script), &mut |_| {}, &never).unwrap();
        let second = crate::speech::align::transcript_words(&read("s02", "txt"));
        assert_eq!(result.words_left_out, second, "exactly the unspoken line is left out");
        let note = result.note().unwrap();
        assert!(note.contains("last 8 words") && note.contains("(glue the sheet to the dark ...)"), "{note}");
        let truth = crate::phonemes::import_phonemes(
            &read("s01", "arpa.tsv"),
            crate::phonemes::PhonemeFormat::Tsv,
            100.0,
            None,
        )
        .unwrap();
        let accuracy = crate::phonemes::eval::score(&truth, &result.phones).accuracy();
        assert!(accuracy > 0.85, "the spoken line is aligned as well as alone: {accuracy}");
        let whole = lipsync(rec(), &samples, Some(&read("s01", "txt")), &mut |_| {}, &never).unwrap();
        assert!(whole.words_left_out.is_empty() && whole.note().is_none());
        // The other way round: the transcript holds only part of what is said, and the aligner
        // leaves the rest silent ("smooth planks") or holds one phone over it ("The birch canoe").
        for part in ["smooth planks", "The birch canoe"] {
            let partial = lipsync(rec(), &samples, Some(part), &mut |_| {}, &never).unwrap();
            assert!(partial.words_left_out.is_empty());
            let unscripted: f64 = partial.unscripted_sound.iter().map(|(a, b)| b - a).sum();
            assert!(unscripted > 0.6, "{part}: {:?}", partial.unscripted_sound);
            assert!(partial.note().is_some_and(|n| n.contains("is not explained by the transcript")));
        }
    }

    #[test]
    fn a_long_file_is_done_piece_by_piece_with_progress() {
        let Some(dir) = festival_dev_set() else { return };
        // Twelve sentences back to back (about 35 s) with their transcripts and their truth.
        let mut samples = Vec::new();
        let mut text = String::new();
        let mut truth = Vec::new();
        for i in 1..=12 {
            let k = (i - 1) % 10 + 1;
            let base = dir.join(format!("s{k:02}"));
            let offset = samples.len() as f64 / 16_000.0;
            samples.extend(crate::audio::read_for_analysis(&base.with_extension("wav")).unwrap());
            text.push_str(&std::fs::read_to_string(base.with_extension("txt")).unwrap());
            text.push(' ');
            let tsv = std::fs::read_to_string(base.with_extension("arpa.tsv")).unwrap();
            for p in crate::phonemes::import_phonemes(&tsv, crate::phonemes::PhonemeFormat::Tsv, 100.0, None).unwrap() {
                push_merging_silence(
                    &mut truth,
                    TimedPhone { start_secs: p.start_secs + offset, end_secs: p.end_secs + offset, ..p },
                );
            }
        }
        let job =
            LipsyncJob::spawn(shared_recognizer(), samples.clone(), Some(text), LipsyncOptions::default()).unwrap();
        let mut updates = 0;
        let track = loop {
            match job.events.recv().unwrap() {
                JobEvent::Progress(p) => {
                    updates += 1;
                    assert!(p.done_secs <= p.total_secs + 1e-9);
                }
                JobEvent::Done(r) => break r.unwrap().phones,
            }
        };
        assert!(updates >= 2, "{updates} progress updates");
        let total = samples.len() as f64 / 16_000.0;
        assert!((track.last().unwrap().end_secs - total).abs() < 0.02);
        assert!(track.windows(2).all(|w| (w[0].end_secs - w[1].start_secs).abs() < 1e-6));
        assert!(track.iter().filter(|p| p.phone != "SIL").count() > 250);
        // Each piece took its own words: as accurate as the sentences one by one (0.89).
        let accuracy = crate::phonemes::eval::score(&truth, &track).accuracy();
        assert!(accuracy > 0.85, "accuracy {accuracy}");
    }
}
