//! What the app derives from the document: the synthesiser and its frames, the result track,
//! the blinks, the lint warnings (built on the `derive` thread from each revision, so that an
//! edit never makes the UI wait: the last result stays on screen until the next is ready), the
//! transport over the clip's audio, and the frame on screen.

use std::sync::mpsc::{Sender, SyncSender};

use super::*;
use crate::clip::Clip;
use crate::clip::PhonemeSegment;
use crate::clip::validate::{Finding, validate};
use crate::synth::FrameEmotion;

/// Everything derived from one revision of the document. Built without egui.
pub struct Derived {
    /// The revision it was built from.
    pub revision: u64,
    /// The synthesiser, or why the clip does not synthesise.
    pub synth: Result<Synthesizer, String>,
    /// Every frame.
    pub frames: Vec<FapFrame>,
    /// Every frame without the channel layers (empty when the clip has none): the curve
    /// editor's faint synthesised curves.
    pub base_frames: Vec<FapFrame>,
    /// Each frame's emotion and the episodes that make it.
    pub emotions: Vec<FrameEmotion>,
    /// Those frames in runs of one emotion and one leading episode (the result track).
    pub result_runs: Vec<crate::ui::timeline::ResultRun>,
    /// Automatic blink times.
    pub blinks_secs: Vec<f32>,
    /// The clip's lint warnings.
    pub warnings: Vec<Finding>,
}

/// Builds what the app shows from one revision (the `derive` thread's work).
pub fn derive(revision: u64, clip: &Clip, phonemes: &[PhonemeSegment]) -> Derived {
    let warnings = validate(clip).warnings;
    match Synthesizer::new(clip, phonemes) {
        Ok(s) => {
            let emotions = s.emotion_track();
            let base_frames = if clip.layers.is_empty() {
                Vec::new()
            } else {
                s.clone().with_layers(clip, &crate::synth::layers::LayerPick::None).render()
            };
            Derived {
                revision,
                frames: s.render(),
                base_frames,
                result_runs: crate::ui::timeline::result_runs(&emotions),
                emotions,
                blinks_secs: s.blink_times_secs().to_vec(),
                synth: Ok(s),
                warnings,
            }
        }
        Err(e) => Derived {
            revision,
            synth: Err(e.to_string()),
            frames: Vec::new(),
            base_frames: Vec::new(),
            emotions: Vec::new(),
            result_runs: Vec::new(),
            blinks_secs: Vec::new(),
            warnings,
        },
    }
}

type Request = (u64, Box<Clip>, Vec<PhonemeSegment>);

/// The `derive` thread: takes the newest revision asked for (older requests still queued are
/// skipped) and sends back what it derived.
pub struct Deriver {
    requests: Sender<Request>,
    results: Receiver<Derived>,
    /// The newest revision asked for and not yet received.
    pending: Option<u64>,
}

impl Deriver {
    /// Starts the thread; `wake` is called when a result is ready (the UI repaints).
    pub fn start(wake: impl Fn() + Send + 'static) -> std::io::Result<Deriver> {
        let (requests, inbox) = std::sync::mpsc::channel::<Request>();
        let (outbox, results): (SyncSender<Derived>, _) = std::sync::mpsc::sync_channel(2);
        std::thread::Builder::new().name("derive".into()).spawn(move || {
            while let Ok(mut request) = inbox.recv() {
                while let Ok(newer) = inbox.try_recv() {
                    request = newer;
                }
                let (revision, clip, phonemes) = request;
                if outbox.send(derive(revision, &clip, &phonemes)).is_err() {
                    return;
                }
                wake();
            }
        })?;
        Ok(Deriver { requests, results, pending: None })
    }

    /// Asks for a revision to be derived.
    pub fn request(&mut self, revision: u64, clip: &Clip, phonemes: &[PhonemeSegment]) -> bool {
        let sent = self.requests.send((revision, Box::new(clip.clone()), phonemes.to_vec())).is_ok();
        if sent {
            self.pending = Some(revision);
        }
        sent
    }

    /// Whether a requested revision has not come back yet.
    pub fn is_pending(&self) -> bool {
        self.pending.is_some()
    }

    /// The newest result ready; with `wait`, waits up to that long for the pending one.
    pub fn take(&mut self, wait: Option<Duration>) -> Option<Derived> {
        let mut newest = None;
        if let Some(timeout) = wait {
            let deadline = Instant::now() + timeout;
            while self.pending.is_some() {
                let left = deadline.saturating_duration_since(Instant::now());
                match self.results.recv_timeout(left) {
                    Ok(d) => self.received(d, &mut newest),
                    Err(_) => break,
                }
            }
        }
        while let Ok(d) = self.results.try_recv() {
            self.received(d, &mut newest);
        }
        newest
    }

    fn received(&mut self, d: Derived, newest: &mut Option<Derived>) {
        if self.pending == Some(d.revision) {
            self.pending = None;
        }
        if newest.as_ref().is_none_or(|n: &Derived| d.revision >= n.revision) {
            *newest = Some(d);
        }
    }
}

impl DynafexApp {
    /// After a change: asks the `derive` thread for the new revision's frames, and reloads the
    /// audio when its file changed.
    pub(super) fn refresh(&mut self) {
        if self.synth_revision == Some(self.doc.revision()) {
            return;
        }
        self.synth_revision = Some(self.doc.revision());
        if self.doc.revision() != self.seen_revision {
            self.seen_revision = self.doc.revision();
            self.last_change = Instant::now();
        }
        let asked = match &mut self.deriver {
            Some(d) => d.request(self.doc.revision(), self.doc.clip(), self.doc.phonemes()),
            None => false,
        };
        if !asked {
            // No thread (it could not start): derive here rather than show nothing.
            let derived = derive(self.doc.revision(), self.doc.clip(), self.doc.phonemes());
            self.install(derived);
        }
        let audio_path = self.doc.audio_path();
        let have = self.audio_loader.as_ref().map(|(p, _)| p).or(self.audio.as_ref().map(|a| &a.path));
        if audio_path.as_ref() != have {
            self.audio = None;
            self.audio_error = None;
            self.audio_loader = None;
            if let Some(path) = audio_path {
                self.start_audio_loader(path);
            }
            self.rebuild_transport();
        }
        if self.egui_ctx.is_some() {
            self.load_wanted_face();
        }
    }

    /// Takes a derived revision when it is ready.
    pub(super) fn poll_derived(&mut self) {
        if let Some(d) = self.deriver.as_mut().and_then(|d| d.take(None)) {
            self.install(d);
        }
    }

    /// Waits (up to `timeout`) until the frames shown are those of the document's revision;
    /// exports call it, so that they never write the frames of an older revision.
    pub fn wait_for_derived(&mut self, timeout: Duration) -> bool {
        self.refresh();
        if let Some(d) = self.deriver.as_mut().and_then(|d| d.take(Some(timeout))) {
            self.install(d);
        }
        self.deriver.as_ref().is_none_or(|d| !d.is_pending())
    }

    /// Whether the frames shown are not yet those of the latest edit.
    pub(super) fn deriving(&self) -> bool {
        self.deriver.as_ref().is_some_and(Deriver::is_pending)
    }

    fn install(&mut self, d: Derived) {
        self.warnings = d.warnings;
        match d.synth {
            Ok(s) => {
                self.frames = d.frames;
                self.base_frames = d.base_frames;
                self.emotions = d.emotions;
                self.result_runs = d.result_runs;
                self.blinks = d.blinks_secs;
                self.synth = Some(s);
                self.synth_error = None;
            }
            Err(e) => self.synth_error = Some(e),
        }
        let duration = self.duration_secs();
        if (self.transport.duration_secs() - duration).abs() > 1e-9 {
            self.transport.set_duration_secs(duration);
        }
    }

    /// Decodes the clip's audio (and its waveform peaks) on its own thread, so that opening a
    /// long recording never stalls the UI; the transport takes it when it is ready.
    fn start_audio_loader(&mut self, path: PathBuf) {
        let (tx, rx) = std::sync::mpsc::sync_channel(1);
        let ctx = self.egui_ctx.clone();
        let file = path.clone();
        let spawned = std::thread::Builder::new().name("audio-loader".into()).spawn(move || {
            let decoded = read_audio(&file).map_err(|e| e.to_string()).map(|audio| {
                let peaks = peaks(&audio.to_mono(), audio.sample_rate, 200);
                ClipAudio { path: file, audio, peaks }
            });
            tx.send(decoded).ok();
            if let Some(ctx) = ctx {
                ctx.request_repaint();
            }
        });
        match spawned {
            Ok(_) => self.audio_loader = Some((path, rx)),
            Err(e) => self.audio_error = Some(format!("cannot start the audio loader: {e}")),
        }
    }

    /// Takes the decoded audio when it is ready.
    pub(super) fn poll_audio(&mut self) {
        let Some((_, rx)) = &self.audio_loader else { return };
        let Ok(result) = rx.try_recv() else { return };
        self.audio_loader = None;
        match result {
            Ok(audio) => self.audio = Some(audio),
            Err(e) => self.audio_error = Some(e),
        }
        self.rebuild_transport();
    }

    pub(super) fn duration_secs(&self) -> f64 {
        match &self.fap_playback {
            Some(f) => f.frames.len() as f64 / f.fps,
            None => self.synth.as_ref().map_or(0.0, Synthesizer::duration_secs),
        }
    }

    pub(super) fn rebuild_transport(&mut self) {
        let position = self.transport.position_secs();
        let playing = self.transport.is_playing();
        let duration = self.duration_secs();
        let audio = if self.fap_playback.is_some() { None } else { self.audio.as_ref().map(|a| &a.audio) };
        self.transport = if self.no_audio {
            Transport::wall_clock(duration, "audio is off".into())
        } else {
            Transport::new(audio, duration)
        };
        self.transport.seek(position);
        if playing {
            self.transport.play();
        }
    }

    pub(super) fn frame_on_screen(&self) -> FapFrame {
        let i = self.current_frame_index() as usize;
        let frames = self.fap_playback.as_ref().map_or(&self.frames, |f| &f.frames);
        frames.get(i).cloned().unwrap_or(FapFrame::NEUTRAL)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_derive_thread_gives_the_newest_revision_and_the_same_frames_as_here() {
        let clip = crate::ui::document::Document::open(&crate::assets::demo_clip()).unwrap();
        let mut deriver = Deriver::start(|| {}).unwrap();
        let mut older = clip.clip().clone();
        older.beta = 0.2;
        assert!(deriver.request(1, &older, clip.phonemes()));
        assert!(deriver.request(2, clip.clip(), clip.phonemes()));
        assert!(deriver.is_pending());
        let got = deriver.take(Some(Duration::from_secs(60))).unwrap();
        assert_eq!(got.revision, 2, "the newest revision asked for");
        assert!(!deriver.is_pending());
        let here = derive(2, clip.clip(), clip.phonemes());
        assert_eq!(got.frames, here.frames);
        assert_eq!(got.emotions, here.emotions);
        assert!(!got.frames.is_empty());
        // A clip that does not synthesise comes back as its error, not as a panic.
        let mut broken = clip.clip().clone();
        broken.fps = 0.0;
        deriver.request(3, &broken, clip.phonemes());
        let got = deriver.take(Some(Duration::from_secs(60))).unwrap();
        assert!(got.synth.is_err() && got.frames.is_empty());
    }
}
