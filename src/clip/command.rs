//! Edit commands: the one path by which a clip changes, so undo/redo, keyboard shortcuts,
//! scripts and tests share it. Applying a command returns its inverse; `History` keeps the undo
//! and redo stacks and refuses an edit that would make the clip invalid.

use super::model::{Character, Clip, Episode, NonVerbal, PhonemeTrack, SynthesisSettings};
use super::validate::validate;
use thiserror::Error;

/// One edit of a clip.
#[derive(Clone, Debug, PartialEq)]
pub enum EditCommand {
    /// Insert an episode at `index` (clamped to the end).
    AddEpisode {
        /// Position.
        index: usize,
        /// The episode.
        episode: Episode,
    },
    /// Remove the episode at `index`.
    RemoveEpisode {
        /// Position.
        index: usize,
    },
    /// Replace the episode at `index`.
    ReplaceEpisode {
        /// Position.
        index: usize,
        /// The new episode.
        episode: Episode,
    },
    /// Set beta.
    SetBeta(f64),
    /// Set g.
    SetGamma(f64),
    /// Set the frame rate.
    SetFps(f64),
    /// Set the seed.
    SetSeed(u64),
    /// Replace the phoneme track.
    SetPhonemes(PhonemeTrack),
    /// Replace the character.
    SetCharacter(Character),
    /// Replace the non-verbal settings.
    SetNonVerbal(NonVerbal),
    /// Replace the channel layers (a key added, moved or removed; a layer's settings).
    SetLayers(Vec<super::layers::Layer>),
    /// Replace the articulation (the jaw's and the lips' share of the visemes).
    SetArticulation(super::layers::Articulation),
    /// Set the clip's length (`None`: the end of its last episode or phoneme).
    SetDuration(Option<f64>),
    /// Set the audio file (relative to the clip file).
    SetAudio(Option<String>),
    /// Set the face mesh (relative to the clip file).
    SetFace(Option<String>),
    /// Set the blend settings.
    SetSynthesis(SynthesisSettings),
    /// Rename the clip.
    SetName(String),
    /// A lip-sync of the clip's audio: the audio it was made from, its phoneme track, and the
    /// clip's length reset to follow the track (`None`), in one undo step.
    ApplyLipsync {
        /// The audio file (relative to the clip file).
        audio: Option<String>,
        /// The recognised or aligned track.
        phonemes: PhonemeTrack,
        /// The clip's length.
        duration_secs: Option<f64>,
    },
    /// Replace the whole clip (the script editor applying a valid text, a save rewriting its
    /// paths for a new folder).
    ReplaceClip(Box<Clip>),
}

/// Why an edit was refused.
#[derive(Debug, Error, PartialEq)]
pub enum EditError {
    /// The index names no episode.
    #[error("there is no episode {index} (the clip has {count})")]
    NoSuchEpisode {
        /// Asked for.
        index: usize,
        /// How many there are.
        count: usize,
    },
    /// The edit would make the clip invalid.
    #[error("edit refused: {0}")]
    Invalid(String),
    /// The edit changes nothing (not an error for the user; nothing is recorded).
    #[error("nothing changed")]
    Unchanged,
    /// Nothing to undo or redo.
    #[error("nothing to {0}")]
    Empty(&'static str),
}

impl EditCommand {
    /// Applies the command and returns the command that undoes it.
    pub fn apply(self, clip: &mut Clip) -> Result<EditCommand, EditError> {
        let missing = |index: usize, clip: &Clip| EditError::NoSuchEpisode { index, count: clip.episodes.len() };
        Ok(match self {
            EditCommand::AddEpisode { index, episode } => {
                let index = index.min(clip.episodes.len());
                clip.episodes.insert(index, episode);
                EditCommand::RemoveEpisode { index }
            }
            EditCommand::RemoveEpisode { index } => {
                if index >= clip.episodes.len() {
                    return Err(missing(index, clip));
                }
                let episode = clip.episodes.remove(index);
                EditCommand::AddEpisode { index, episode }
            }
            EditCommand::ReplaceEpisode { index, episode } => {
                let slot = clip.episodes.get_mut(index).ok_or(EditError::NoSuchEpisode { index, count: 0 })?;
                let old = std::mem::replace(slot, episode);
                EditCommand::ReplaceEpisode { index, episode: old }
            }
            EditCommand::SetBeta(v) => EditCommand::SetBeta(std::mem::replace(&mut clip.beta, v)),
            EditCommand::SetGamma(v) => EditCommand::SetGamma(std::mem::replace(&mut clip.gamma, v)),
            EditCommand::SetFps(v) => EditCommand::SetFps(std::mem::replace(&mut clip.fps, v)),
            EditCommand::SetSeed(v) => EditCommand::SetSeed(std::mem::replace(&mut clip.seed, v)),
            EditCommand::SetPhonemes(p) => EditCommand::SetPhonemes(std::mem::replace(&mut clip.phonemes, p)),
            EditCommand::SetCharacter(c) => EditCommand::SetCharacter(std::mem::replace(&mut clip.character, c)),
            EditCommand::SetNonVerbal(n) => EditCommand::SetNonVerbal(std::mem::replace(&mut clip.nonverbal, n)),
            EditCommand::SetLayers(l) => EditCommand::SetLayers(std::mem::replace(&mut clip.layers, l)),
            EditCommand::SetArticulation(a) => {
                EditCommand::SetArticulation(std::mem::replace(&mut clip.articulation, a))
            }
            EditCommand::SetDuration(d) => EditCommand::SetDuration(std::mem::replace(&mut clip.duration_secs, d)),
            EditCommand::SetAudio(a) => EditCommand::SetAudio(std::mem::replace(&mut clip.audio, a)),
            EditCommand::SetFace(f) => EditCommand::SetFace(std::mem::replace(&mut clip.face, f)),
            EditCommand::SetSynthesis(s) => EditCommand::SetSynthesis(std::mem::replace(&mut clip.synthesis, s)),
            EditCommand::SetName(n) => EditCommand::SetName(std::mem::replace(&mut clip.name, n)),
            EditCommand::ApplyLipsync { audio, phonemes, duration_secs } => EditCommand::ApplyLipsync {
                audio: std::mem::replace(&mut clip.audio, audio),
                phonemes: std::mem::replace(&mut clip.phonemes, phonemes),
                duration_secs: std::mem::replace(&mut clip.duration_secs, duration_secs),
            },
            EditCommand::ReplaceClip(c) => EditCommand::ReplaceClip(Box::new(std::mem::replace(clip, *c))),
        })
    }
}

/// What a run of edits that undo as one step belongs to: the steps of one drag, of editing one
/// item's fields, of one stretch of typing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Gesture {
    /// One drag on the timeline (each drag numbered anew).
    TimelineDrag(u64),
    /// The fields of one episode in the inspector.
    EpisodeFields(usize),
    /// The fields of one affect key in the inspector.
    AffectKeyFields(usize),
    /// The clip's own settings in the inspector.
    ClipSettings,
    /// The fields of the selected curve keys in the inspector.
    KeyFields,
    /// One drag of the pose tool in the viewport (each drag numbered anew).
    Pose(u64),
    /// The strength of one phoneme in the inspector.
    PhonemeStrength(usize),
    /// One stretch of typing in the script panel (numbered anew after a pause).
    ScriptTyping(u64),
}

/// Undo and redo stacks over one clip.
#[derive(Debug, Default)]
pub struct History {
    undo: Vec<EditCommand>,
    redo: Vec<EditCommand>,
    /// The gesture (a drag) whose edits merge into the last undo step, until sealed.
    open_gesture: Option<Gesture>,
}

impl History {
    /// Applies an edit if the result is valid; on refusal the clip is unchanged.
    pub fn apply(&mut self, clip: &mut Clip, command: EditCommand) -> Result<(), EditError> {
        self.open_gesture = None;
        self.apply_checked(clip, command, false)
    }

    /// Applies one step of a continuous gesture (a drag): all the steps of gesture `key` until
    /// [`History::seal`] become one undo step, so undo puts back what was there before the drag.
    pub fn apply_gesture(&mut self, clip: &mut Clip, command: EditCommand, key: Gesture) -> Result<(), EditError> {
        let merge = self.open_gesture == Some(key) && !self.undo.is_empty();
        self.apply_checked(clip, command, merge)?;
        self.open_gesture = Some(key);
        Ok(())
    }

    /// Ends the open gesture: the next edit is a new undo step.
    pub fn seal(&mut self) {
        self.open_gesture = None;
    }

    /// How many steps can be undone.
    pub fn undo_len(&self) -> usize {
        self.undo.len()
    }

    fn apply_checked(&mut self, clip: &mut Clip, command: EditCommand, merge: bool) -> Result<(), EditError> {
        let before = clip.clone();
        let inverse = command.apply(clip)?;
        if *clip == before {
            // Nothing changed: no undo step, and the document stays clean.
            return Err(EditError::Unchanged);
        }
        let report = validate(clip);
        if let Some(first) = report.errors.first() {
            let message = format!("{}: {}", first.path_text(), first.message);
            // The inverse of a successful edit always applies.
            let _ = inverse.apply(clip);
            return Err(EditError::Invalid(message));
        }
        if !merge {
            self.undo.push(inverse);
        }
        self.redo.clear();
        Ok(())
    }

    /// Undoes the last edit.
    pub fn undo(&mut self, clip: &mut Clip) -> Result<(), EditError> {
        self.open_gesture = None;
        let cmd = self.undo.pop().ok_or(EditError::Empty("undo"))?;
        self.redo.push(cmd.apply(clip)?);
        Ok(())
    }

    /// Redoes the last undone edit.
    pub fn redo(&mut self, clip: &mut Clip) -> Result<(), EditError> {
        self.open_gesture = None;
        let cmd = self.redo.pop().ok_or(EditError::Empty("redo"))?;
        self.undo.push(cmd.apply(clip)?);
        Ok(())
    }

    /// Whether there is something to undo.
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// Whether there is something to redo.
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clip::model::{EmotionSpec, PhonemeSegment};

    #[test]
    fn adding_an_episode_then_undoing_restores_the_clip() {
        let mut clip = Clip::new(25.0);
        let before = clip.clone();
        let mut h = History::default();
        let ep = Episode::at(EmotionSpec::Named("joy".into()), 0.0, 0.2, 1.0, 0.3);
        h.apply(&mut clip, EditCommand::AddEpisode { index: 0, episode: ep }).unwrap();
        assert_eq!(clip.episodes.len(), 1);
        h.undo(&mut clip).unwrap();
        assert_eq!(clip, before);
        h.redo(&mut clip).unwrap();
        assert_eq!(clip.episodes.len(), 1);
        assert_eq!(h.redo(&mut clip), Err(EditError::Empty("redo")));
    }

    #[test]
    fn the_steps_of_one_drag_undo_as_one_and_a_new_gesture_starts_a_new_step() {
        let mut clip = Clip::new(25.0);
        let mut h = History::default();
        for beta in [0.5, 0.4, 0.3] {
            h.apply_gesture(&mut clip, EditCommand::SetBeta(beta), Gesture::ClipSettings).unwrap();
        }
        h.seal();
        h.apply_gesture(&mut clip, EditCommand::SetBeta(0.2), Gesture::ClipSettings).unwrap();
        assert_eq!(h.undo_len(), 2);
        h.undo(&mut clip).unwrap();
        assert_eq!(clip.beta, 0.3);
        h.undo(&mut clip).unwrap();
        assert_eq!(clip.beta, 0.65);
    }

    #[test]
    fn an_invalid_edit_is_refused_and_changes_nothing() {
        let mut clip = Clip::new(25.0);
        let mut h = History::default();
        assert!(matches!(h.apply(&mut clip, EditCommand::SetBeta(2.0)), Err(EditError::Invalid(_))));
        assert_eq!(clip.beta, 0.65);
        assert!(!h.can_undo());
    }

    #[test]
    fn a_rename_and_a_lip_sync_result_are_one_undo_step_each() {
        let mut clip = Clip::new(25.0);
        clip.duration_secs = Some(3.0);
        let before = clip.clone();
        let mut h = History::default();
        h.apply(&mut clip, EditCommand::SetName("take 2".into())).unwrap();
        let track = PhonemeTrack {
            segments: vec![PhonemeSegment(0.0, 0.5, "SIL".into()), PhonemeSegment(0.5, 0.8, "AA".into())],
            words: Some("ah".into()),
            ..Default::default()
        };
        let lipsync =
            EditCommand::ApplyLipsync { audio: Some("take2.wav".into()), phonemes: track.clone(), duration_secs: None };
        h.apply(&mut clip, lipsync).unwrap();
        assert_eq!(
            (clip.name.as_str(), clip.audio.as_deref(), clip.duration_secs),
            ("take 2", Some("take2.wav"), None)
        );
        assert_eq!(clip.phonemes, track);
        assert_eq!(h.undo_len(), 2);
        h.undo(&mut clip).unwrap();
        assert_eq!((clip.audio.clone(), clip.duration_secs, clip.name.as_str()), (None, Some(3.0), "take 2"));
        h.undo(&mut clip).unwrap();
        assert_eq!(clip, before);
    }
}
