//! What the app derives from the document: the synthesiser and its frames, the blinks, the
//! transport over the clip's audio, the frame on screen; rebuilt when the revision moves.

use super::*;

impl DynafexApp {
    /// Re-synthesises after a change, reloads audio when its file changed.
    pub(super) fn refresh(&mut self) {
        if self.synth_revision == Some(self.doc.revision()) {
            return;
        }
        self.synth_revision = Some(self.doc.revision());
        if self.doc.revision() != self.seen_revision {
            self.seen_revision = self.doc.revision();
            self.last_change = Instant::now();
        }
        self.warnings = crate::clip::validate::validate(self.doc.clip()).warnings;
        match Synthesizer::new(self.doc.clip(), self.doc.phonemes()) {
            Ok(s) => {
                self.frames = s.render();
                self.emotions = s.emotion_track();
                self.blinks = s.blink_times_secs().to_vec();
                self.synth = Some(s);
                self.synth_error = None;
            }
            Err(e) => self.synth_error = Some(e.to_string()),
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
