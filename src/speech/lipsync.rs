//! Lip-sync of a whole file as a job: long audio is cut at pauses (`chunks`), each piece aligned
//! or recognised on its own (bounded work per decoder call), progress reported per piece, and a
//! cancel flag checked between pieces. With a transcript and several pieces, the transcript's
//! words are first shared out between the pieces: the words recognised in each piece are matched
//! to the transcript by edit distance, and each transcript word goes to the piece of its match
//! (unmatched words follow their neighbour).

use super::align::{align, recognize, recognize_words, transcript_words};
use super::chunks::split_at_pauses;
use super::phoneme_files::TimedPhone;
use super::sphinx::SphinxError;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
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

/// Lip-syncs 16 kHz mono samples, with or without a transcript.
pub fn lipsync(
    samples: &[f32],
    transcript: Option<&str>,
    progress: &mut dyn FnMut(Progress),
    cancel: &AtomicBool,
) -> Result<Vec<TimedPhone>, LipsyncError> {
    let total_secs = samples.len() as f64 / 16_000.0;
    let pieces = split_at_pauses(samples, PIECE_SECS);
    let words_per_piece: Option<Vec<Vec<String>>> = match transcript {
        Some(t) if pieces.len() > 1 => {
            let mut recognised = Vec::new();
            for (k, r) in pieces.iter().enumerate() {
                if cancel.load(Ordering::Relaxed) {
                    return Err(LipsyncError::Cancelled);
                }
                recognised.extend(recognize_words(&samples[r.clone()])?.into_iter().map(|w| (k, w)));
            }
            Some(share_words(&transcript_words(t), &recognised, pieces.len()))
        }
        _ => None,
    };
    let mut track: Vec<TimedPhone> = Vec::new();
    for (k, r) in pieces.iter().enumerate() {
        if cancel.load(Ordering::Relaxed) {
            return Err(LipsyncError::Cancelled);
        }
        let piece = &samples[r.clone()];
        let offset = r.start as f64 / 16_000.0;
        let phones = match (transcript, &words_per_piece) {
            (Some(t), None) => align(piece, t)?,
            (Some(_), Some(shares)) if !shares[k].is_empty() => {
                align(piece, &shares[k].join(" ")).or_else(|_| recognize(piece))?
            }
            _ => recognize(piece)?,
        };
        for p in phones {
            let p = TimedPhone { start_secs: p.start_secs + offset, end_secs: p.end_secs + offset, phone: p.phone };
            match track.last_mut() {
                Some(last) if last.phone == "SIL" && p.phone == "SIL" => last.end_secs = p.end_secs,
                _ => track.push(p),
            }
        }
        progress(Progress { done_secs: r.end as f64 / 16_000.0, total_secs });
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
