//! Background jobs of the editor: lip-sync of imported audio (whole file, or a selected range
//! re-recognised) and video/PNG export. Each runs on a named thread, reports through a bounded
//! channel and stops when its cancel flag is set. No egui here.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};

use crate::clip::PhonemeSegment;
use crate::mpeg4::FapFrame;
use crate::phonemes::TimedPhone;
use crate::render::{FaceView, GpuContext};
use crate::speech::recognizer::Recognizer;

/// What a job reports.
#[derive(Debug)]
pub enum JobMessage {
    /// Fraction done, 0..=1.
    Progress(f32),
    /// Lip-sync finished: phones (times within the analysed audio) or an error.
    Lipsync(Result<crate::speech::lipsync::Lipsync, String>),
    /// Export finished: a summary or an error.
    Exported(Result<String, String>),
}

/// What a lip-sync result is for.
#[derive(Clone, Debug, PartialEq)]
pub enum LipsyncTarget {
    /// The whole track of this audio file (set as the clip's audio).
    Whole {
        /// The audio file.
        audio: PathBuf,
        /// The transcript it is aligned to; None to recognise the words.
        transcript: Option<String>,
    },
    /// Re-recognise `[start, end)` seconds, keeping the rest of the track.
    Range(f64, f64),
}

/// A running job.
pub struct Job {
    /// Shown in the status bar.
    pub label: String,
    /// Fraction done.
    pub progress: f32,
    /// What a lip-sync job's result is for.
    pub target: Option<LipsyncTarget>,
    cancel: Arc<AtomicBool>,
    messages: Receiver<JobMessage>,
}

impl Job {
    /// Asks the job to stop.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// The next message, if any, without waiting.
    pub fn poll(&mut self) -> Option<JobMessage> {
        let m = self.messages.try_recv().ok()?;
        if let JobMessage::Progress(p) = m {
            self.progress = p;
        }
        Some(m)
    }

    fn spawn(
        name: &str,
        label: String,
        target: Option<LipsyncTarget>,
        work: impl FnOnce(&SyncSender<JobMessage>, &AtomicBool) + Send + 'static,
    ) -> std::io::Result<Job> {
        let (tx, messages) = sync_channel(64);
        let cancel = Arc::new(AtomicBool::new(false));
        let flag = cancel.clone();
        std::thread::Builder::new().name(name.into()).spawn(move || work(&tx, &flag))?;
        Ok(Job { label, progress: 0.0, target, cancel, messages })
    }

    /// Lip-syncs `audio` (optionally only `[start, end)` seconds of it) with an optional
    /// transcript, on `recognizer`.
    pub fn lipsync(
        recognizer: Arc<Recognizer>,
        audio: PathBuf,
        transcript: Option<String>,
        target: LipsyncTarget,
    ) -> std::io::Result<Job> {
        let label =
            format!("Lip-sync {}", audio.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned()));
        let range = match &target {
            LipsyncTarget::Range(a, b) => Some((*a, *b)),
            LipsyncTarget::Whole { .. } => None,
        };
        Job::spawn("lipsync", label, Some(target), move |tx, cancel| {
            let result = (|| {
                recognizer.preload(transcript.is_some());
                let mut samples = crate::audio::read_for_analysis(&audio).map_err(|e| e.to_string())?;
                if let Some((a, b)) = range {
                    let rate = crate::audio::ANALYSIS_RATE as f64;
                    let (i, j) = ((a * rate) as usize, ((b * rate) as usize).min(samples.len()));
                    samples = samples.get(i..j).map(<[f32]>::to_vec).unwrap_or_default();
                }
                let mut report = |p: crate::speech::lipsync::Progress| {
                    tx.try_send(JobMessage::Progress((p.done_secs / p.total_secs.max(1e-9)) as f32)).ok();
                };
                crate::speech::lipsync::lipsync(&recognizer, &samples, transcript.as_deref(), &mut report, cancel)
                    .map_err(|e| e.to_string())
            })();
            tx.send(JobMessage::Lipsync(result)).ok();
        })
    }

    /// Exports the animation (`frames` from frame 0) as a GLB on `face`, or as ARKit curves.
    pub fn export_animation(
        face: Option<Arc<FaceView>>,
        frames: Vec<FapFrame>,
        fps: f64,
        name: String,
        output: PathBuf,
        audio: Option<PathBuf>,
    ) -> std::io::Result<Job> {
        let label = format!("Export {}", output.display());
        Job::spawn("export", label, None, move |tx, cancel| {
            let job = crate::export::animation::AnimationExport {
                face: face.as_deref(),
                frames: &frames,
                fps,
                name: &name,
                output: &output,
                audio: audio.as_deref(),
            };
            let mut progress = |p: f32| {
                tx.try_send(JobMessage::Progress(p)).ok();
            };
            let result =
                crate::export::animation::export_animation(&job, &mut progress, cancel).map_err(|e| e.to_string());
            tx.send(JobMessage::Exported(result)).ok();
        })
    }

    /// Bakes `face` (a FAP rig) into ARKit's 52 blendshapes and writes the GLB atomically.
    pub fn export_arkit_head(face: Arc<FaceView>, name: String, output: PathBuf) -> std::io::Result<Job> {
        let label = format!("Export {}", output.display());
        Job::spawn("export", label, None, move |tx, _cancel| {
            let bytes = crate::export::gltf::arkit_head_glb(&face, &name);
            let result = crate::files::write_atomic(&output, &bytes)
                .map(|()| {
                    format!(
                        "wrote {} (the face in ARKit's 52 blendshapes, {:.1} MB)",
                        output.display(),
                        bytes.len() as f64 / 1e6
                    )
                })
                .map_err(|e| e.to_string());
            tx.send(JobMessage::Exported(result)).ok();
        })
    }

    /// Exports `frames` (`first_frame` is the index of the first) as video or PNGs.
    pub fn export_video(
        face: Arc<FaceView>,
        frames: Vec<FapFrame>,
        first_frame: u64,
        fps: f64,
        size_px: (u32, u32),
        output: PathBuf,
        audio: Option<PathBuf>,
    ) -> std::io::Result<Job> {
        let label = format!("Export {}", output.display());
        Job::spawn("export", label, None, move |tx, cancel| {
            let result = (|| {
                let gpu = GpuContext::new_headless().map_err(|e| e.to_string())?;
                let job = crate::export::VideoExport {
                    face: &face,
                    size_px,
                    fps,
                    frames: (first_frame, first_frame + frames.len() as u64),
                    output: &output,
                    audio: audio.as_deref(),
                };
                let frame_at = |i: u64| frames.get((i - first_frame) as usize).cloned().unwrap_or(FapFrame::NEUTRAL);
                let mut progress = |done: u64, total: u64| {
                    tx.try_send(JobMessage::Progress(done as f32 / total.max(1) as f32)).ok();
                };
                crate::export::export_video(&job, &gpu, &frame_at, &mut progress, cancel).map_err(|e| e.to_string())?;
                Ok(format!("exported {} frames to {}", frames.len(), output.display()))
            })();
            tx.send(JobMessage::Exported(result)).ok();
        })
    }
}

/// The track after re-recognising `[start, end)`: segments outside stay, those crossing the
/// range are cut at its edges, and the new phones (timed from the range's start) fill it.
pub fn splice_phonemes(
    existing: &[PhonemeSegment],
    new: &[TimedPhone],
    (start, end): (f64, f64),
) -> Vec<PhonemeSegment> {
    let mut out: Vec<PhonemeSegment> = Vec::new();
    for s in existing.iter().filter(|s| s.0 < start) {
        out.push(PhonemeSegment(s.0, s.1.min(start), s.2.clone()));
    }
    for p in new {
        let (a, b) = ((start + p.start_secs).min(end), (start + p.end_secs).min(end));
        if b > a {
            out.push(PhonemeSegment(a, b, p.phone.clone()));
        }
    }
    for s in existing.iter().filter(|s| s.1 > end) {
        out.push(PhonemeSegment(s.0.max(end), s.1, s.2.clone()));
    }
    out.retain(|s| s.1 > s.0);
    out
}

/// Timed phones as clip phoneme segments.
pub fn segments_of(phones: &[TimedPhone]) -> Vec<PhonemeSegment> {
    phones.iter().map(|p| PhonemeSegment(p.start_secs, p.end_secs, p.phone.clone())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn phone(a: f64, b: f64, p: &str) -> TimedPhone {
        TimedPhone { start_secs: a, end_secs: b, phone: p.into() }
    }

    #[test]
    fn a_re_recognised_range_replaces_only_its_part_of_the_track() {
        let existing = vec![
            PhonemeSegment(0.0, 1.0, "SIL".into()),
            PhonemeSegment(1.0, 2.0, "AA".into()),
            PhonemeSegment(2.0, 3.0, "SIL".into()),
        ];
        let new = vec![phone(0.0, 0.4, "HH"), phone(0.4, 1.0, "IY")];
        let out = splice_phonemes(&existing, &new, (0.5, 1.5));
        let text: Vec<String> = out.iter().map(|s| format!("{:.1}-{:.1} {}", s.0, s.1, s.2)).collect();
        assert_eq!(text, ["0.0-0.5 SIL", "0.5-0.9 HH", "0.9-1.5 IY", "1.5-2.0 AA", "2.0-3.0 SIL"]);
    }
}
