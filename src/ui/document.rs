//! The open document: one clip, where it lives, its resolved phonemes and its undo history.
//! Every change goes through [`EditCommand`] (so undo, shortcuts, the script editor and tests
//! share one path) and bumps a revision that views use to know when to recompute. No egui here:
//! the document is tested on its own.

use std::path::{Path, PathBuf};

use crate::clip::command::EditError;
use crate::clip::io::{ClipError, resolve_phonemes, save_clip};
use crate::clip::model::PhonemeTrack;
use crate::clip::{Clip, EditCommand, History, PhonemeSegment, parse_clip};
use crate::files::read_text;

/// Why a document operation failed.
#[derive(Debug, thiserror::Error)]
pub enum DocumentError {
    /// Reading, parsing or writing the clip.
    #[error(transparent)]
    Clip(#[from] ClipError),
    /// An edit was refused.
    #[error(transparent)]
    Edit(#[from] EditError),
    /// Save with no file chosen yet.
    #[error("the clip has no file yet: use Save As")]
    Untitled,
}

/// A clip being edited.
pub struct Document {
    clip: Clip,
    path: Option<PathBuf>,
    phonemes: Vec<PhonemeSegment>,
    resolved_track: PhonemeTrack,
    history: History,
    revision: u64,
    /// The clip as last opened or saved: the document is dirty while the clip differs from it,
    /// so undoing every edit makes it clean again.
    saved_clip: Clip,
    /// Whether a change that no edit holds (a recovered autosave) is unsaved.
    forced_dirty: bool,
    /// Whether the clip differs from `saved_clip`, found when it changes.
    dirty: bool,
    /// Problems found while resolving the phoneme file (shown, not fatal).
    pub phoneme_error: Option<String>,
}

impl Document {
    /// A new, untitled clip: 25 fps, five seconds.
    pub fn untitled() -> Document {
        let mut clip = Clip::new(25.0);
        clip.name = "untitled".into();
        clip.duration_secs = Some(5.0);
        Document::from_clip(clip, None)
    }

    /// A document over a clip (as read from `path`, when given).
    pub fn from_clip(clip: Clip, path: Option<PathBuf>) -> Document {
        let mut doc = Document::unresolved(clip, path);
        doc.resolve();
        doc
    }

    fn unresolved(clip: Clip, path: Option<PathBuf>) -> Document {
        Document {
            resolved_track: clip.phonemes.clone(),
            saved_clip: clip.clone(),
            forced_dirty: false,
            dirty: false,
            clip,
            path,
            phonemes: Vec::new(),
            history: History::default(),
            revision: 0,
            phoneme_error: None,
        }
    }

    /// Opens a clip script (and its phoneme file: a broken one is an error here, located).
    pub fn open(path: &Path) -> Result<Document, DocumentError> {
        let text = read_text(path).map_err(ClipError::from)?;
        let parsed = parse_clip(&text)
            .map_err(|errs| ClipError::Invalid(errs.into_iter().map(|e| e.with_path(path)).collect()))?;
        let mut doc = Document::unresolved(parsed.clip, Some(path.to_path_buf()));
        doc.phonemes = resolve_phonemes(&doc.clip, &doc.dir())?;
        Ok(doc)
    }

    fn resolve(&mut self) {
        self.resolved_track = self.clip.phonemes.clone();
        match resolve_phonemes(&self.clip, &self.dir()) {
            Ok(p) => {
                self.phonemes = p;
                self.phoneme_error = None;
            }
            Err(e) => {
                self.phonemes = self.clip.phonemes.segments.clone();
                self.phoneme_error = Some(e.to_string());
            }
        }
    }

    /// The clip.
    pub fn clip(&self) -> &Clip {
        &self.clip
    }

    /// The phonemes in force (inline or from the clip's phoneme file).
    pub fn phonemes(&self) -> &[PhonemeSegment] {
        &self.phonemes
    }

    /// Where the clip is saved, if anywhere.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// The folder the clip's relative paths (audio, phonemes) are resolved against.
    pub fn dir(&self) -> PathBuf {
        self.path.as_deref().and_then(Path::parent).map_or_else(|| PathBuf::from("."), Path::to_path_buf)
    }

    /// The audio file, resolved.
    pub fn audio_path(&self) -> Option<PathBuf> {
        self.clip.audio.as_ref().map(|a| self.dir().join(a))
    }

    /// The face mesh the clip names, resolved.
    pub fn face_path(&self) -> Option<PathBuf> {
        self.clip.face.as_ref().map(|f| self.dir().join(f))
    }

    /// Counts every change, saved or not; views recompute when it moves.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Whether there are unsaved changes.
    pub fn is_dirty(&self) -> bool {
        self.dirty || self.forced_dirty
    }

    /// Marks the document changed without an edit (a recovered autosave).
    pub fn mark_dirty(&mut self) {
        self.revision += 1;
        self.forced_dirty = true;
    }

    fn mark_saved(&mut self) {
        self.saved_clip = self.clip.clone();
        self.forced_dirty = false;
        self.dirty = false;
    }

    /// The window title: the file name, with a star when unsaved.
    pub fn title(&self) -> String {
        let name = self
            .path
            .as_deref()
            .and_then(Path::file_name)
            .map_or_else(|| "untitled".to_string(), |n| n.to_string_lossy().into_owned());
        format!("{}{name}", if self.is_dirty() { "*" } else { "" })
    }

    fn changed(&mut self) {
        self.revision += 1;
        self.dirty = self.clip != self.saved_clip;
        if self.clip.phonemes != self.resolved_track {
            self.resolve();
        }
    }

    /// Applies one edit as one undo step.
    pub fn apply(&mut self, command: EditCommand) -> Result<(), DocumentError> {
        match self.history.apply(&mut self.clip, command) {
            Err(EditError::Unchanged) => Ok(()),
            other => {
                other?;
                self.changed();
                Ok(())
            }
        }
    }

    /// Applies one step of a drag; the steps of gesture `key` undo together until sealed.
    pub fn apply_gesture(&mut self, command: EditCommand, key: crate::clip::Gesture) -> Result<(), DocumentError> {
        match self.history.apply_gesture(&mut self.clip, command, key) {
            Err(EditError::Unchanged) => Ok(()),
            other => {
                other?;
                self.changed();
                Ok(())
            }
        }
    }

    /// Ends the current gesture (the mouse was released).
    pub fn seal(&mut self) {
        self.history.seal();
    }

    /// Undoes the last step.
    pub fn undo(&mut self) -> Result<(), DocumentError> {
        self.history.undo(&mut self.clip)?;
        self.changed();
        Ok(())
    }

    /// Redoes the last undone step.
    pub fn redo(&mut self) -> Result<(), DocumentError> {
        self.history.redo(&mut self.clip)?;
        self.changed();
        Ok(())
    }

    /// How many steps undo can take back.
    pub fn undo_len(&self) -> usize {
        self.history.undo_len()
    }

    /// Whether undo has something to do.
    pub fn can_undo(&self) -> bool {
        self.history.can_undo()
    }

    /// Whether redo has something to do.
    pub fn can_redo(&self) -> bool {
        self.history.can_redo()
    }

    /// Saves to the clip's file (atomically).
    pub fn save(&mut self) -> Result<(), DocumentError> {
        let path = self.path.clone().ok_or(DocumentError::Untitled)?;
        save_clip(&path, &self.clip)?;
        self.mark_saved();
        Ok(())
    }

    /// Saves to a new file. Relative paths in the clip are rewritten so they still name the
    /// same audio from the new folder, and a referenced phoneme file is inlined.
    pub fn save_as(&mut self, path: &Path) -> Result<(), DocumentError> {
        let new_dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let mut clip = self.clip.clone();
        if new_dir != self.dir() {
            if let Some(audio) = self.audio_path() {
                clip.audio = Some(relative_to(&audio, new_dir));
            }
            if let Some(face) = self.face_path() {
                clip.face = Some(relative_to(&face, new_dir));
            }
            if clip.phonemes.file.is_some() {
                clip.phonemes.file = None;
                clip.phonemes.segments = self.phonemes.clone();
            }
        }
        save_clip(path, &clip)?;
        if clip != self.clip {
            // The rewrite is an edit like any other (undoable).
            self.history.apply(&mut self.clip, EditCommand::ReplaceClip(Box::new(clip)))?;
        }
        self.path = Some(path.to_path_buf());
        self.changed();
        self.mark_saved();
        Ok(())
    }
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// A file (audio, face) as a clip in `dir` should name it: relative when it is inside `dir`,
/// else absolute.
pub fn relative_to(target: &Path, dir: &Path) -> String {
    let (target, dir) = (absolute(target), absolute(dir));
    target.strip_prefix(&dir).unwrap_or(&target).to_string_lossy().into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clip::{EmotionSpec, Episode};

    /// A scratch folder, removed when the test ends.
    fn scratch(name: &str) -> tempfile::TempDir {
        tempfile::Builder::new().prefix(&format!("dynafex-doc-{name}")).tempdir().unwrap()
    }

    #[test]
    fn edits_make_the_document_dirty_and_saving_makes_it_clean() {
        let scratch = scratch("dirty");
        let dir = scratch.path();
        let mut doc = Document::untitled();
        assert!(!doc.is_dirty());
        let ep = Episode::at(EmotionSpec::Named("joy".into()), 0.5, 0.2, 1.0, 0.3);
        doc.apply(EditCommand::AddEpisode { index: 0, episode: ep }).unwrap();
        assert!(doc.is_dirty());
        assert!(matches!(doc.save(), Err(DocumentError::Untitled)));
        doc.save_as(&dir.join("a.toml")).unwrap();
        assert!(!doc.is_dirty());
        assert_eq!(doc.title(), "a.toml");
        let back = Document::open(&dir.join("a.toml")).unwrap();
        assert_eq!(back.clip(), doc.clip());
        doc.undo().unwrap();
        assert!(doc.is_dirty());
        assert!(doc.clip().episodes.is_empty());
    }

    #[test]
    fn undoing_every_edit_since_the_save_makes_the_document_clean_again() {
        let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/demo.toml");
        let mut doc = Document::open(&demo).unwrap();
        let ep = Episode::at(EmotionSpec::Named("fear".into()), 1.0, 0.2, 1.0, 0.3);
        doc.apply(EditCommand::AddEpisode { index: 0, episode: ep }).unwrap();
        doc.apply(EditCommand::RemoveEpisode { index: 1 }).unwrap();
        assert!(doc.is_dirty());
        assert!(doc.title().starts_with('*'));
        doc.undo().unwrap();
        assert!(doc.is_dirty(), "one edit is still there");
        doc.undo().unwrap();
        assert!(!doc.is_dirty(), "every edit undone");
        assert_eq!(doc.title(), "demo.toml");
        doc.redo().unwrap();
        assert!(doc.is_dirty());
        // A recovered autosave is unsaved though no edit holds it.
        doc.undo().unwrap();
        doc.mark_dirty();
        assert!(doc.is_dirty());
    }

    #[test]
    fn the_demo_opens_with_its_phoneme_file_and_save_as_elsewhere_keeps_its_audio() {
        let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/demo.toml");
        let mut doc = Document::open(&demo).unwrap();
        assert!(doc.phonemes().len() > 20);
        let audio = doc.audio_path().unwrap();
        assert!(audio.exists());
        let scratch = scratch("saveas");
        let dir = scratch.path();
        doc.save_as(&dir.join("copy.toml")).unwrap();
        let copy = Document::open(&dir.join("copy.toml")).unwrap();
        assert_eq!(std::fs::canonicalize(copy.audio_path().unwrap()).unwrap(), std::fs::canonicalize(audio).unwrap());
        assert_eq!(copy.phonemes(), doc.phonemes());
    }

    #[test]
    fn a_broken_clip_file_is_a_located_error() {
        let scratch = scratch("broken");
        let dir = scratch.path();
        let p = dir.join("bad.toml");
        std::fs::write(&p, "format_version = 1\nfps = \"fast\"\n").unwrap();
        let e = Document::open(&p).err().unwrap().to_string();
        assert!(e.contains("bad.toml:2:"), "{e}");
    }
}
