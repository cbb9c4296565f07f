//! Lip-sync of a whole file as a job: long audio is cut at pauses (`chunks`), each piece aligned
//! or recognised on its own (bounded work per decoder call), the pieces shared between the cores
//! (one decoder slot per worker thread), progress reported per piece, and a cancel flag checked
//! between pieces. With a transcript and several pieces, the transcript's
//! words are first shared out between the pieces: the words recognised in each piece are matched
//! to the transcript by edit distance, and each transcript word goes to the piece of its match
//! (unmatched words follow their neighbour).

use super::align::{
    DECODER_SLOTS, align_in, recognize_in, recognize_words_in, transcript_words_and_pauses, words_with_pauses_text,
};
use super::chunks::split_at_pauses;
use super::phoneme_files::TimedPhone;
use super::sphinx::SphinxError;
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

/// How far a job is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Seconds of audio done.
    pub done_secs: f64,
    /// Seconds in all.
    pub total_secs: f64,
}

/// Shares transcript words out between pieces by matching them to the recognised words.
fn share_words(transcript: &[String], recognised: &[(usize, String)], pieces: usize) -> Vec<Vec<String>> {
    let (n, m) = (transcript.len(), recognised.len());
    let mut out = vec![Vec::new(); pieces];
    if m == 0 {
        // Nothing recognised: spread the words evenly.
        for (i, w) in transcript.iter().enumerate() {
            out[(i * pieces / n.max(1)).min(pieces - 1)].push(w.clone());
        }
        return out;
    }
    // Edit-distance table, then a backtrace pairing transcript words with recognised ones.
    let mut d = vec![vec![0u32; m + 1]; n + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i as u32;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j as u32;
    }
    for i in 1..=n {
        for j in 1..=m {
            let same = u32::from(transcript[i - 1] != recognised[j - 1].1);
            d[i][j] = (d[i - 1][j - 1] + same).min(d[i - 1][j] + 1).min(d[i][j - 1] + 1);
        }
    }
    let mut piece_of: Vec<Option<usize>> = vec![None; n];
    let (mut i, mut j) = (n, m);
    while i > 0 && j > 0 {
        let same = u32::from(transcript[i - 1] != recognised[j - 1].1);
        if d[i][j] == d[i - 1][j - 1] + same {
            piece_of[i - 1] = Some(recognised[j - 1].0);
            i -= 1;
            j -= 1;
        } else if d[i][j] == d[i - 1][j] + 1 {
            i -= 1;
        } else {
            j -= 1;
        }
    }
    // Unmatched words take the piece of the previous word (or the next, at the start).
    let first = piece_of.iter().flatten().next().copied().unwrap_or(0);
    let mut last = first;
    for (k, w) in transcript.iter().enumerate() {
        let p = piece_of[k].unwrap_or(last).max(last);
        last = p;
        out[p.min(pieces - 1)].push(w.clone());
    }
    out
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

/// Lip-syncs 16 kHz mono samples, with or without a transcript. The pieces of a long file run
/// on as many cores as there are decoder slots. Progress counts audio seconds done; with a
/// transcript and several pieces the words are first recognised piece by piece (to share the
/// transcript out), and each of the two passes counts for half.
pub fn lipsync(
    samples: &[f32],
    transcript: Option<&str>,
    progress: &mut dyn FnMut(Progress),
    cancel: &AtomicBool,
) -> Result<Vec<TimedPhone>, LipsyncError> {
    let total_secs = samples.len() as f64 / 16_000.0;
    let pieces = split_at_pauses(samples, PIECE_SECS);
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).min(pieces.len());
    let piece_secs = |k: usize| pieces[k].len() as f64 / 16_000.0;
    let two_passes = transcript.is_some() && pieces.len() > 1;
    let mut done_secs = 0.0;
    let mut report = |k: usize| {
        done_secs += if two_passes { piece_secs(k) / 2.0 } else { piece_secs(k) };
        progress(Progress { done_secs: done_secs.min(total_secs), total_secs });
    };
    let text_per_piece: Option<Vec<String>> = match transcript {
        Some(t) if two_passes => {
            let recognised = run_pieces(pieces.len(), workers, cancel, &mut report, |k, slot| {
                recognize_words_in(&samples[pieces[k].clone()], slot)
            })?;
            let recognised: Vec<(usize, String)> =
                recognised.into_iter().enumerate().flat_map(|(k, ws)| ws.into_iter().map(move |w| (k, w))).collect();
            let words = transcript_words_and_pauses(t);
            let plain: Vec<String> = words.iter().map(|(w, _)| w.clone()).collect();
            // Each piece gets a run of the transcript in order; its pause marks go with it.
            let mut marked = words.into_iter();
            let shares = share_words(&plain, &recognised, pieces.len());
            Some(
                shares
                    .into_iter()
                    .map(|share| words_with_pauses_text(&marked.by_ref().take(share.len()).collect::<Vec<_>>()))
                    .collect(),
            )
        }
        _ => None,
    };
    let phones = run_pieces(pieces.len(), workers, cancel, &mut report, |k, slot| {
        let piece = &samples[pieces[k].clone()];
        match (transcript, &text_per_piece) {
            (Some(t), None) => align_in(piece, t, slot),
            (Some(_), Some(texts)) if !texts[k].is_empty() => {
                align_in(piece, &texts[k], slot).or_else(|_| recognize_in(piece, slot))
            }
            _ => recognize_in(piece, slot),
        }
    })?;
    let mut track: Vec<TimedPhone> = Vec::new();
    for (k, piece_phones) in phones.into_iter().enumerate() {
        let offset = pieces[k].start as f64 / 16_000.0;
        for p in piece_phones {
            let p = TimedPhone { start_secs: p.start_secs + offset, end_secs: p.end_secs + offset, phone: p.phone };
            push_merging_silence(&mut track, p);
        }
    }
    Ok(track)
}

/// What a background job reports.
#[derive(Debug)]
pub enum JobEvent {
    /// Progress so far.
    Progress(Progress),
    /// The result; the last event.
    Done(Result<Vec<TimedPhone>, LipsyncError>),
}

/// A lip-sync running on its own thread ("lipsync"), reporting through a bounded channel.
pub struct LipsyncJob {
    /// Events, ending with `Done`.
    pub events: Receiver<JobEvent>,
    cancel: Arc<AtomicBool>,
}

impl LipsyncJob {
    /// Starts lip-syncing `samples` (16 kHz mono).
    pub fn spawn(samples: Vec<f32>, transcript: Option<String>) -> std::io::Result<LipsyncJob> {
        let (tx, events): (SyncSender<JobEvent>, _) = sync_channel(64);
        let cancel = Arc::new(AtomicBool::new(false));
        let flag = cancel.clone();
        std::thread::Builder::new().name("lipsync".into()).spawn(move || {
            let mut report = |p: Progress| {
                // Progress may be dropped when the receiver lags; the result never is.
                let _ = tx.try_send(JobEvent::Progress(p));
            };
            let result = lipsync(&samples, transcript.as_deref(), &mut report, &flag);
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

    fn words(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn transcript_words_follow_the_recognised_words_into_their_pieces() {
        let transcript = words("the birch canoe slid on the smooth planks glue the sheet to the dark blue background");
        let recognised: Vec<(usize, String)> = words("the birch canoe slid on a smooth plank")
            .into_iter()
            .map(|w| (0, w))
            .chain(words("glue the sheet to dark blue background").into_iter().map(|w| (1, w)))
            .collect();
        let shares = share_words(&transcript, &recognised, 2);
        assert_eq!(shares[0].join(" "), "the birch canoe slid on the smooth planks");
        assert_eq!(shares[1].join(" "), "glue the sheet to the dark blue background");
        let spread = share_words(&transcript, &[], 2);
        assert_eq!(spread[0].len() + spread[1].len(), transcript.len());
    }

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
        let r = lipsync(&vec![0.0; 16_000 * 40], None, &mut |_| {}, &flag);
        assert!(matches!(r, Err(LipsyncError::Cancelled)));
    }

    #[test]
    fn a_long_file_is_done_piece_by_piece_with_progress() {
        if !super::super::sphinx::available() {
            assert!(std::env::var_os("CI").is_none(), "PocketSphinx must be installed in CI");
            return;
        }
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/eval/lipsync/dev/festival_kal");
        if !dir.exists() {
            return;
        }
        // Twelve sentences back to back (about 35 s) with their transcripts.
        let mut samples = Vec::new();
        let mut text = String::new();
        for i in 1..=12 {
            let k = (i - 1) % 10 + 1;
            let base = dir.join(format!("s{k:02}"));
            samples.extend(crate::speech::audio::read_for_analysis(&base.with_extension("wav")).unwrap());
            text.push_str(&std::fs::read_to_string(base.with_extension("txt")).unwrap());
            text.push(' ');
        }
        let job = LipsyncJob::spawn(samples.clone(), Some(text)).unwrap();
        let mut updates = 0;
        let track = loop {
            match job.events.recv().unwrap() {
                JobEvent::Progress(p) => {
                    updates += 1;
                    assert!(p.done_secs <= p.total_secs + 1e-9);
                }
                JobEvent::Done(r) => break r.unwrap(),
            }
        };
        assert!(updates >= 2, "{updates} progress updates");
        let total = samples.len() as f64 / 16_000.0;
        assert!((track.last().unwrap().end_secs - total).abs() < 0.02);
        assert!(track.windows(2).all(|w| (w[0].end_secs - w[1].start_secs).abs() < 1e-6));
        assert!(track.iter().filter(|p| p.phone != "SIL").count() > 250);
    }
}
