//! Background jobs (lip-sync of the clip or a range, exports): started, polled each frame, their
//! results applied as edits or said in the status bar.

use super::*;

/// A new take this much longer or shorter than the clip is offered a fit.
const FIT_OFFER_FROM_SECS: f64 = 0.1;

impl DynafexApp {
    pub(super) fn poll_job(&mut self) {
        let Some(job) = &mut self.job else { return };
        let mut finished = None;
        while let Some(m) = job.poll() {
            match m {
                JobMessage::Progress(_) => {}
                other => finished = Some(other),
            }
        }
        let Some(done) = finished else { return };
        let target = job.target.clone();
        self.job = None;
        match done {
            JobMessage::Lipsync(Ok(result)) => {
                let phones = &result.phones;
                let mut heard = None;
                let edit = match target {
                    Some(LipsyncTarget::Whole { audio, transcript }) => {
                        if !result.words_heard.is_empty() {
                            heard = Some(result.words_heard.join(" "));
                        }
                        let mut phonemes = inline_track(PhoneAlphabet::Arpabet, segments_of(phones));
                        // The words the track follows, kept with it for lip-syncing again.
                        phonemes.words = heard.clone().or(transcript).filter(|w| !w.trim().is_empty());
                        // Strengths set by hand stay on the phonemes now at their times.
                        phonemes.strengths = self.doc.clip().phonemes.strengths.clone();
                        Some(EditCommand::ApplyLipsync {
                            audio: Some(crate::ui::document::relative_to(&audio, &self.doc.dir())),
                            phonemes,
                            duration_secs: None,
                        })
                    }
                    Some(LipsyncTarget::Range(a, b)) => {
                        let current =
                            crate::clip::io::arpabet_phones(self.doc.clip().phonemes.alphabet, self.doc.phonemes());
                        let merged = splice_phonemes(&segments_of(&current), phones, (a, b));
                        // The words the track was made from stay with it.
                        Some(EditCommand::SetPhonemes(PhonemeTrack {
                            words: self.doc.clip().phonemes.words.clone(),
                            strengths: self.doc.clip().phonemes.strengths.clone(),
                            ..inline_track(PhoneAlphabet::Arpabet, merged)
                        }))
                    }
                    None => None,
                };
                let n = phones.len();
                // A new take (not the clip's own audio again): the clip's episodes were timed to
                // the old one.
                let new_take =
                    matches!(&edit, Some(EditCommand::ApplyLipsync { audio, .. }) if *audio != self.doc.clip().audio);
                let fit = new_take
                    .then(|| (self.duration_secs(), phones.last().map_or(0.0, |p| p.end_secs)))
                    .filter(|(old, new)| *new > 0.0 && (old - new).abs() >= FIT_OFFER_FROM_SECS);
                if let Some(edit) = edit {
                    self.edit(edit, None);
                }
                if let Some((old_secs, new_secs)) = fit {
                    self.fit_offer = Some(FitOffer { old_secs, new_secs });
                }
                let mut message = format!("Lip-sync done: {n} phonemes");
                if let Some(note) = result.note() {
                    message.push_str(&format!("; {note}"));
                }
                if let Some(heard) = heard {
                    message.push_str(&format!(
                        "; heard \"{}\" (File > {} to correct the words)",
                        shortened_words(&heard, 12),
                        AppCommand::LipsyncAgain.label()
                    ));
                }
                self.say(message);
            }
            JobMessage::Lipsync(Err(e)) => self.fail(format!("Lip-sync failed: {e}")),
            JobMessage::Exported(Ok(summary)) => self.say(summary),
            JobMessage::Exported(Err(e)) => self.fail(format!("Export failed: {e}")),
            JobMessage::Progress(_) => {}
        }
    }

    pub(super) fn start_job(&mut self, job: std::io::Result<Job>) {
        if self.job.is_some() {
            self.say("Another job is running; cancel it first");
            return;
        }
        match job {
            Ok(j) => self.job = Some(j),
            Err(e) => self.fail(format!("Cannot start the job: {e}")),
        }
    }

    /// Opens the lip-sync dialog for the clip's audio, its transcript filled in with the words
    /// its phoneme track was made from (the transcript of its last lip-sync, or the words heard),
    /// to correct and run again.
    pub(super) fn lipsync_again(&mut self) {
        let Some(audio) = self.audio.as_ref().map(|a| a.path.clone()) else {
            self.say("The clip has no audio to lip-sync");
            return;
        };
        let words = self.doc.clip().phonemes.words.clone();
        self.pending_import =
            Some(PendingImport { audio, prefilled: words.is_some(), transcript: words.unwrap_or_default() });
    }

    pub(super) fn relipsync_range(&mut self) {
        let Some((a, b)) = self.timeline.range else {
            self.say("Select a frame range first (shift-drag in the time ruler)");
            return;
        };
        let Some(audio) = self.audio.as_ref().map(|a| a.path.clone()) else {
            self.say("The clip has no audio to recognise");
            return;
        };
        let fps = self.fps();
        self.start_job(Job::lipsync(
            self.recognizer.clone(),
            audio,
            None,
            LipsyncTarget::Range(a as f64 / fps, b as f64 / fps),
        ));
    }
}
