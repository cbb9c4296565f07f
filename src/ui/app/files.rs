//! File actions: open, save, imports and exports (each export on the export thread), autosave
//! and the recovery of one, the confirmation before work would be lost.

use super::*;

impl DynafexApp {
    pub(super) fn autosave(&mut self) {
        if self.doc.is_dirty()
            && self.doc.revision() != self.autosaved_revision
            && self.last_change.elapsed() >= AUTOSAVE_DELAY
        {
            self.autosave_now();
        }
    }

    /// Writes the autosave now (the timer does this two seconds after the last change).
    pub fn autosave_now(&mut self) {
        match autosave::write(&self.autosave_dir, self.doc.path(), self.doc.clip()) {
            Ok(_) => self.autosaved_revision = self.doc.revision(),
            Err(e) => self.fail(format!("Autosave failed: {e}")),
        }
    }

    pub(super) fn export_stem(&self) -> String {
        self.doc.path().and_then(Path::file_stem).map_or_else(|| "clip".into(), |s| s.to_string_lossy().into_owned())
    }

    pub(super) fn open_dialog(&mut self, purpose: FilePurpose, name: &str) {
        self.dialog = Some(FileDialog::new(purpose, &self.dialog_dir(), name));
    }

    /// Where a file dialog starts: the clip's folder when the clip is the user's own, else the
    /// last folder a dialog chose, else the user's documents; never the installed assets (the
    /// bundled demo's folder), which are the application's and may not be writable.
    pub(super) fn dialog_dir(&self) -> PathBuf {
        let usable = |d: &Path| d.is_dir() && !crate::assets::is_bundled(d);
        if self.doc.path().is_some() && usable(&self.doc.dir()) {
            return self.doc.dir();
        }
        match &self.settings.last_dir {
            Some(d) if usable(d) => d.clone(),
            _ => crate::ui::file_dialog::documents_dir(),
        }
    }

    pub(super) fn save(&mut self) {
        if self.doc.path().is_none() {
            self.run(AppCommand::SaveAs);
            return;
        }
        match self.doc.save() {
            Ok(()) => {
                autosave::discard(&self.autosave_dir, self.doc.path());
                self.say(format!("Saved {}", self.doc.path().map_or_else(String::new, |p| p.display().to_string())));
            }
            Err(e) => self.fail(format!("Save failed: {e}")),
        }
    }

    /// Saves to `path` (Save As), keeping the old file's autosave out of the way.
    pub fn save_as(&mut self, path: &Path) {
        let old = self.doc.path().map(Path::to_path_buf);
        match self.doc.save_as(path) {
            Ok(()) => {
                autosave::discard(&self.autosave_dir, old.as_deref());
                autosave::discard(&self.autosave_dir, Some(path));
                self.remember_recent();
                self.refresh();
                self.say(format!("Saved {}", path.display()));
            }
            Err(e) => self.fail(format!("Save failed: {e}")),
        }
    }

    /// Opens a clip (unsaved changes must have been dealt with).
    pub fn open(&mut self, path: &Path) {
        match Document::open(path) {
            Ok(doc) => {
                autosave::discard(&self.autosave_dir, self.doc.path());
                self.doc = doc;
                self.after_new_document();
                self.remember_recent();
                self.say(format!("Opened {}", path.display()));
            }
            Err(e) => self.fail(format!("Cannot open: {e}")),
        }
    }

    pub(super) fn after_new_document(&mut self) {
        self.synth_revision = None;
        self.autosaved_revision = 0;
        self.seen_revision = self.doc.revision();
        self.timeline.selection = Selection::None;
        self.timeline.range = None;
        self.fap_playback = None;
        self.transport.stop();
        self.fit_pending = true;
        self.fit_offer = None;
        self.refresh();
    }

    pub(super) fn confirm_then(&mut self, then: AfterConfirm) {
        if self.doc.is_dirty() {
            self.confirm = Some(then);
        } else {
            self.do_after_confirm(then);
        }
    }

    pub(super) fn do_after_confirm(&mut self, then: AfterConfirm) {
        match then {
            AfterConfirm::New => {
                autosave::discard(&self.autosave_dir, self.doc.path());
                self.doc = Document::untitled();
                self.after_new_document();
            }
            AfterConfirm::Open(p) => self.open(&p),
            AfterConfirm::Quit => {
                autosave::discard(&self.autosave_dir, self.doc.path());
                self.allow_close = true;
            }
        }
    }

    /// Acts on a chosen file.
    pub fn file_chosen(&mut self, purpose: FilePurpose, path: &Path) {
        if let Some(dir) = path.parent().filter(|d| d.is_dir()) {
            self.settings.last_dir = Some(std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf()));
        }
        match purpose {
            FilePurpose::Open => self.confirm_then(AfterConfirm::Open(path.to_path_buf())),
            FilePurpose::SaveAs => self.save_as(path),
            FilePurpose::ImportAudio => {
                self.pending_import =
                    Some(PendingImport { audio: path.to_path_buf(), transcript: String::new(), prefilled: false })
            }
            FilePurpose::ImportPhonemes => self.import_phonemes(path),
            FilePurpose::ImportFap => self.import_fap(path),
            FilePurpose::ExportFap => self.export_fap(path),
            FilePurpose::ExportPhonemes => self.export_phonemes(path),
            FilePurpose::ExportVideo => self.export_video(path),
            FilePurpose::ExportAnimation => self.export_animation(path),
            FilePurpose::ExportArkitHead => self.export_arkit_head(path),
            FilePurpose::LoadFace => self.load_face_file(path),
            FilePurpose::SaveMap => {
                if let Some(editor) = &self.fp_editor {
                    let n = editor.map.points.len();
                    // Saved with each point's position, so a re-export of the mesh finds them.
                    let map = editor.map.with_positions(&editor.mesh);
                    match crate::files::write_atomic(path, map.to_json().as_bytes()) {
                        Ok(()) => self.say(format!("Saved {n} feature points to {}", path.display())),
                        Err(e) => self.fail(format!("Cannot save the map: {e}")),
                    }
                }
            }
        }
    }

    pub(super) fn import_phonemes(&mut self, path: &Path) {
        let Some(format) = crate::phonemes::PhonemeFormat::from_path(path) else {
            self.fail(format!("{}: unknown phoneme file type", path.display()));
            return;
        };
        let result = crate::files::read_text(path).map_err(|e| e.to_string()).and_then(|text| {
            crate::phonemes::import_phonemes(&text, format, self.doc.clip().fps, None)
                .map_err(|e| e.with_path(path).to_string())
        });
        match result {
            Ok(phones) => {
                let n = phones.len();
                self.edit(EditCommand::SetPhonemes(inline_track(PhoneAlphabet::Arpabet, segments_of(&phones))), None);
                self.say(format!("Imported {n} phonemes from {}", path.display()));
            }
            Err(e) => self.fail(e),
        }
    }

    pub(super) fn import_fap(&mut self, path: &Path) {
        let result = crate::files::read_text(path)
            .map_err(|e| e.to_string())
            .and_then(|t| FapFile::parse(&t).map_err(|e| e.with_path(path).to_string()));
        match result {
            Ok(file) => {
                let frames: Vec<FapFrame> = file.frames.iter().map(|r| r.frame).collect();
                self.say(format!("Playing {} ({} frames)", path.display(), frames.len()));
                self.fap_playback = Some(FapPlayback { name: file.name.clone(), fps: file.fps, frames });
                self.rebuild_transport();
                self.transport.seek(0.0);
                self.fit_pending = true;
            }
            Err(e) => self.fail(e),
        }
    }

    pub(super) fn export_fap(&mut self, path: &Path) {
        self.wait_for_derived(Duration::from_secs(60));
        let Some(synth) = &self.synth else {
            self.fail("Nothing to export: the clip does not synthesise");
            return;
        };
        let name = if self.doc.clip().name.is_empty() { self.export_stem() } else { self.doc.clip().name.clone() };
        let file = crate::export::fap::fap_file_of(&name, synth, None);
        match crate::files::write_atomic(path, file.write().as_bytes()) {
            Ok(()) => self.say(format!("Exported {} frames to {}", file.frames.len(), path.display())),
            Err(e) => self.fail(format!("Export failed: {e}")),
        }
    }

    pub(super) fn export_phonemes(&mut self, path: &Path) {
        let Some(format) = crate::phonemes::PhonemeFormat::from_path(path) else {
            self.fail(format!("{}: use .tsv, .json, .dat, .xml, .TextGrid or .lab", path.display()));
            return;
        };
        let phones = crate::clip::io::arpabet_phones(self.doc.clip().phonemes.alphabet, self.doc.phonemes());
        let result = crate::phonemes::export_phonemes(&phones, format, self.doc.clip().fps)
            .map_err(|e| e.to_string())
            .and_then(|text| crate::files::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string()));
        match result {
            Ok(()) => self.say(format!("Exported {} phonemes to {}", phones.len(), path.display())),
            Err(e) => self.fail(format!("Export failed: {e}")),
        }
    }

    pub(super) fn export_video(&mut self, path: &Path) {
        self.wait_for_derived(Duration::from_secs(60));
        let Some(face) = self.face.clone() else {
            self.fail("No face to render");
            return;
        };
        let (frames, first) = match self.timeline.range {
            Some((a, b)) => {
                let b = (b as usize).min(self.frames.len());
                (self.frames.get(a as usize..b).map(<[FapFrame]>::to_vec).unwrap_or_default(), a)
            }
            None => (self.frames.clone(), 0),
        };
        if frames.is_empty() {
            self.fail("No frames to export");
            return;
        }
        let audio = self.audio.as_ref().map(|a| a.path.clone());
        let job =
            Job::export_video(face, frames, first, self.fps(), self.settings.export_size_px, path.to_path_buf(), audio);
        self.start_job(job);
    }

    pub(super) fn export_animation(&mut self, path: &Path) {
        self.wait_for_derived(Duration::from_secs(60));
        if self.frames.is_empty() {
            self.fail("No frames to export");
            return;
        }
        let is_glb = crate::export::animation::AnimationFormat::from_path(path)
            == Some(crate::export::animation::AnimationFormat::Glb);
        let face = if is_glb {
            let Some(face) = self.face.clone() else {
                self.fail("No face to export");
                return;
            };
            Some(face)
        } else {
            None
        };
        let name = if self.doc.clip().name.is_empty() { self.export_stem() } else { self.doc.clip().name.clone() };
        let audio = self.audio.as_ref().map(|a| a.path.clone());
        let job = Job::export_animation(face, self.frames.clone(), self.fps(), name, path.to_path_buf(), audio);
        self.start_job(job);
    }

    pub(super) fn export_arkit_head(&mut self, path: &Path) {
        let Some(face) = self.face.clone() else {
            self.fail("No face to export");
            return;
        };
        if face.rig.blend().is_some() {
            self.fail("The face is a blendshape rig already: File > Export animation writes it with its own shapes");
            return;
        }
        if !face.rig.is_rigged() {
            self.fail("The face is not rigged yet: assign its feature points first (File > Assign feature points)");
            return;
        }
        let job = Job::export_arkit_head(face, self.face_stem(), path.to_path_buf());
        self.start_job(job);
    }

    /// The face file's name without its extension ("head" for the built-in one).
    pub(super) fn face_stem(&self) -> String {
        self.doc
            .clip()
            .face
            .as_deref()
            .and_then(|f| Path::new(f).file_stem())
            .map_or_else(|| "head".into(), |s| s.to_string_lossy().into_owned())
    }

    /// Restores the newest autosave found at start-up.
    pub fn restore_recovery(&mut self) {
        if self.recovery.is_empty() {
            return;
        }
        let r = self.recovery.remove(0);
        // The work lives on in this window's document (and its autosave); the crashed window's
        // file would be offered again.
        std::fs::remove_file(&r.autosave).ok();
        let mut doc = Document::from_clip(r.clip, r.original.clone());
        doc.mark_dirty();
        self.doc = doc;
        self.after_new_document();
        self.say("Restored unsaved changes; save to keep them");
    }

    /// Discards the autosaves found at start-up.
    pub fn discard_recovery(&mut self) {
        for r in self.recovery.drain(..) {
            std::fs::remove_file(&r.autosave).ok();
        }
    }
}
