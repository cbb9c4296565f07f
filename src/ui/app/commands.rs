//! The command table: every verb of the app by menu or shortcut ([`AppCommand`]), its label and
//! key, and how the app carries one out.

use super::*;

/// Everything the user can ask for by menu or shortcut (edits of the clip are
/// [`EditCommand`]s; these are the app's verbs around them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AppCommand {
    /// A new, empty clip.
    New,
    /// Open a clip.
    Open,
    /// Save.
    Save,
    /// Save under a new name.
    SaveAs,
    /// Close the window (asking about unsaved changes first).
    Quit,
    /// Undo the last edit.
    Undo,
    /// Redo.
    Redo,
    /// Play or pause.
    PlayPause,
    /// Stop and go to the start.
    Stop,
    /// One frame back.
    PreviousFrame,
    /// One frame on.
    NextFrame,
    /// Ten frames back.
    BackTen,
    /// Ten frames on.
    ForwardTen,
    /// To the first frame.
    ToStart,
    /// To the last frame.
    ToEnd,
    /// Loop the selected range (or stop looping).
    ToggleLoop,
    /// Zoom the timeline in.
    ZoomIn,
    /// Zoom the timeline out.
    ZoomOut,
    /// Fit the clip in the timeline.
    ZoomFit,
    /// Delete the selected item.
    Delete,
    /// Add an emotion episode at the playhead.
    AddEpisode,
    /// Key the curve editor's channel at the playhead, leaving the face as it is.
    KeyAtPlayhead,
    /// Copy the selected keys.
    CopyKeys,
    /// Paste the copied keys at the playhead.
    PasteKeys,
    /// The pose tool on or off: drag a point on the face to key the FAPs that move it.
    TogglePose,
    /// Import audio and lip-sync it.
    ImportAudio,
    /// Lip-sync the clip's audio again with a transcript, starting from the words its phoneme
    /// track was made from (`PhonemeTrack::words`: the words heard, or the transcript given).
    LipsyncAgain,
    /// Re-run recognition on the selected range.
    RelipsyncRange,
    /// Import a phoneme file.
    ImportPhonemes,
    /// Play a `.fap` file.
    ImportFap,
    /// Back from a `.fap` file to the clip.
    CloseFap,
    /// Export `.fap`.
    ExportFap,
    /// Export the phoneme track.
    ExportPhonemes,
    /// Export video or PNGs.
    ExportVideo,
    /// Export the animation for other tools (glTF, ARKit curves).
    ExportAnimation,
    /// Export the face baked into ARKit's 52 blendshapes, for any ARKit tool.
    ExportArkitHead,
    /// Load another face.
    LoadFace,
    /// Switch to the built-in head (`assets/faces/dynafex`).
    UseBuiltinHead,
    /// Assign the face's feature points by clicking its vertices.
    AssignFeaturePoints,
    /// Light or dark.
    ToggleTheme,
    /// Show or hide the script editor.
    ToggleScript,
    /// Show the keyboard shortcuts.
    ShowShortcuts,
}

impl AppCommand {
    /// The keyboard shortcut, if any.
    pub fn shortcut(self) -> Option<egui::KeyboardShortcut> {
        use egui::{Key, KeyboardShortcut as S, Modifiers as M};
        let cs = M::COMMAND | M::SHIFT;
        Some(match self {
            AppCommand::New => S::new(M::COMMAND, Key::N),
            AppCommand::Open => S::new(M::COMMAND, Key::O),
            AppCommand::Save => S::new(M::COMMAND, Key::S),
            AppCommand::SaveAs => S::new(cs, Key::S),
            AppCommand::Quit => S::new(M::COMMAND, Key::Q),
            AppCommand::Undo => S::new(M::COMMAND, Key::Z),
            AppCommand::Redo => S::new(cs, Key::Z),
            AppCommand::PlayPause => S::new(M::NONE, Key::Space),
            AppCommand::Stop => S::new(M::NONE, Key::Escape),
            AppCommand::PreviousFrame => S::new(M::NONE, Key::ArrowLeft),
            AppCommand::NextFrame => S::new(M::NONE, Key::ArrowRight),
            AppCommand::BackTen => S::new(M::SHIFT, Key::ArrowLeft),
            AppCommand::ForwardTen => S::new(M::SHIFT, Key::ArrowRight),
            AppCommand::ToStart => S::new(M::NONE, Key::Home),
            AppCommand::ToEnd => S::new(M::NONE, Key::End),
            AppCommand::ToggleLoop => S::new(M::NONE, Key::L),
            AppCommand::ZoomIn => S::new(M::NONE, Key::Plus),
            AppCommand::ZoomOut => S::new(M::NONE, Key::Minus),
            AppCommand::ZoomFit => S::new(M::NONE, Key::F),
            AppCommand::Delete => S::new(M::NONE, Key::Delete),
            AppCommand::AddEpisode => S::new(M::NONE, Key::E),
            AppCommand::KeyAtPlayhead => S::new(M::NONE, Key::K),
            AppCommand::CopyKeys => S::new(M::COMMAND, Key::C),
            AppCommand::PasteKeys => S::new(M::COMMAND, Key::V),
            AppCommand::TogglePose => S::new(M::NONE, Key::P),
            AppCommand::ImportAudio => S::new(M::COMMAND, Key::I),
            AppCommand::LipsyncAgain => S::new(cs, Key::I),
            AppCommand::ExportFap => S::new(M::COMMAND, Key::E),
            AppCommand::ToggleScript => S::new(M::COMMAND, Key::T),
            AppCommand::ShowShortcuts => S::new(M::NONE, Key::F1),
            _ => return None,
        })
    }

    /// Whether the shortcut is a plain key that a focused text field should get instead. Function
    /// keys type nothing, so F1 works while the script has the keyboard.
    fn is_plain_key(self) -> bool {
        use egui::Key;
        self.shortcut().is_some_and(|s| {
            let function_key = matches!(
                s.logical_key,
                Key::F1
                    | Key::F2
                    | Key::F3
                    | Key::F4
                    | Key::F5
                    | Key::F6
                    | Key::F7
                    | Key::F8
                    | Key::F9
                    | Key::F10
                    | Key::F11
                    | Key::F12
            );
            !function_key && (s.modifiers.is_none() || s.modifiers == egui::Modifiers::SHIFT)
        })
    }

    /// All commands, for the shortcut list.
    pub const ALL: [AppCommand; 42] = [
        AppCommand::New,
        AppCommand::Open,
        AppCommand::Save,
        AppCommand::SaveAs,
        AppCommand::Quit,
        AppCommand::Undo,
        AppCommand::Redo,
        AppCommand::PlayPause,
        AppCommand::Stop,
        AppCommand::PreviousFrame,
        AppCommand::NextFrame,
        AppCommand::BackTen,
        AppCommand::ForwardTen,
        AppCommand::ToStart,
        AppCommand::ToEnd,
        AppCommand::ToggleLoop,
        AppCommand::ZoomIn,
        AppCommand::ZoomOut,
        AppCommand::ZoomFit,
        AppCommand::Delete,
        AppCommand::AddEpisode,
        AppCommand::KeyAtPlayhead,
        AppCommand::CopyKeys,
        AppCommand::PasteKeys,
        AppCommand::TogglePose,
        AppCommand::ImportAudio,
        AppCommand::LipsyncAgain,
        AppCommand::RelipsyncRange,
        AppCommand::ImportPhonemes,
        AppCommand::ImportFap,
        AppCommand::CloseFap,
        AppCommand::ExportFap,
        AppCommand::ExportPhonemes,
        AppCommand::ExportVideo,
        AppCommand::ExportAnimation,
        AppCommand::ExportArkitHead,
        AppCommand::LoadFace,
        AppCommand::UseBuiltinHead,
        AppCommand::AssignFeaturePoints,
        AppCommand::ToggleTheme,
        AppCommand::ToggleScript,
        AppCommand::ShowShortcuts,
    ];

    /// What the command does, for menus and the shortcut list.
    pub fn label(self) -> &'static str {
        match self {
            AppCommand::New => "New",
            AppCommand::Open => "Open…",
            AppCommand::Save => "Save",
            AppCommand::SaveAs => "Save As…",
            AppCommand::Quit => "Quit",
            AppCommand::Undo => "Undo",
            AppCommand::Redo => "Redo",
            AppCommand::PlayPause => "Play/Pause",
            AppCommand::Stop => "Stop",
            AppCommand::PreviousFrame => "Previous frame",
            AppCommand::NextFrame => "Next frame",
            AppCommand::BackTen => "Back 10 frames",
            AppCommand::ForwardTen => "Forward 10 frames",
            AppCommand::ToStart => "To start",
            AppCommand::ToEnd => "To end",
            AppCommand::ToggleLoop => "Loop selected range",
            AppCommand::ZoomIn => "Zoom in",
            AppCommand::ZoomOut => "Zoom out",
            AppCommand::ZoomFit => "Fit clip",
            AppCommand::Delete => "Delete selected",
            AppCommand::AddEpisode => "Add episode at playhead",
            AppCommand::KeyAtPlayhead => "Key channel at playhead",
            AppCommand::CopyKeys => "Copy keys",
            AppCommand::PasteKeys => "Paste keys at playhead",
            AppCommand::TogglePose => "Pose tool",
            AppCommand::ImportAudio => "Import audio…",
            AppCommand::LipsyncAgain => "Lip-sync again with a transcript…",
            AppCommand::RelipsyncRange => "Re-run lip-sync on range",
            AppCommand::ImportPhonemes => "Import phonemes…",
            AppCommand::ImportFap => "Play FAP file…",
            AppCommand::CloseFap => "Back to clip",
            AppCommand::ExportFap => "Export FAP…",
            AppCommand::ExportPhonemes => "Export phonemes…",
            AppCommand::ExportVideo => "Export video/PNG…",
            AppCommand::ExportAnimation => "Export animation (glTF, ARKit curves)…",
            AppCommand::ExportArkitHead => "Export face as ARKit rig (GLB)…",
            AppCommand::LoadFace => "Load face…",
            AppCommand::UseBuiltinHead => "Use the built-in head",
            AppCommand::AssignFeaturePoints => "Assign feature points…",
            AppCommand::ToggleTheme => "Light/dark theme",
            AppCommand::ToggleScript => "Script editor",
            AppCommand::ShowShortcuts => "Keyboard shortcuts",
        }
    }
}

impl DynafexApp {
    /// Runs an app command.
    pub fn run(&mut self, command: AppCommand) {
        let fps = self.fps();
        let frame_secs = 1.0 / fps;
        // Every way to a frame (click, step, Home/End) lands on its start, so that the time
        // readout of a frame is one number.
        let step = |app: &mut DynafexApp, frames: f64| {
            app.transport.pause();
            let i = app.current_frame_index() as f64 + frames;
            app.transport.seek(i.max(0.0) * frame_secs);
        };
        match command {
            AppCommand::New => self.confirm_then(AfterConfirm::New),
            AppCommand::Open => self.open_dialog(FilePurpose::Open, ""),
            AppCommand::Save => self.save(),
            AppCommand::Quit => self.confirm_then(AfterConfirm::Quit),
            AppCommand::SaveAs => {
                let name = self
                    .doc
                    .path()
                    .and_then(Path::file_name)
                    .map_or_else(|| "clip.toml".to_string(), |n| n.to_string_lossy().into_owned());
                self.open_dialog(FilePurpose::SaveAs, &name);
            }
            AppCommand::Undo => {
                if let Err(e) = self.doc.undo() {
                    self.say(e.to_string());
                }
                self.refresh();
            }
            AppCommand::Redo => {
                if let Err(e) = self.doc.redo() {
                    self.say(e.to_string());
                }
                self.refresh();
            }
            AppCommand::PlayPause => {
                // Play on the last frame starts over, as playing at the clip's end does.
                if !self.transport.is_playing() && self.transport.position_secs() >= self.last_frame_secs() - 1e-9 {
                    self.transport.seek(0.0);
                }
                self.transport.toggle();
            }
            AppCommand::Stop => self.transport.stop(),
            AppCommand::PreviousFrame => step(self, -1.0),
            AppCommand::NextFrame => step(self, 1.0),
            AppCommand::BackTen => step(self, -10.0),
            AppCommand::ForwardTen => step(self, 10.0),
            AppCommand::ToStart => self.transport.seek(0.0),
            AppCommand::ToEnd => self.transport.seek(self.last_frame_secs()),
            AppCommand::ToggleLoop => {
                if self.transport.loop_secs().is_some() {
                    self.transport.set_loop(None);
                    self.say("Loop off");
                } else if let Some((a, b)) = self.timeline.range {
                    self.transport.set_loop(Some((a as f64 * frame_secs, b as f64 * frame_secs)));
                    self.transport.seek(a as f64 * frame_secs);
                    self.say(format!("Looping frames {a}..{b}"));
                } else {
                    self.say("Select a frame range first (shift-drag in the time ruler)");
                }
            }
            AppCommand::ZoomIn => self.timeline.zoom_about(self.transport.position_secs(), 1.25),
            AppCommand::ZoomOut => self.timeline.zoom_about(self.transport.position_secs(), 0.8),
            AppCommand::ZoomFit => self.fit_pending = true,
            AppCommand::Delete => self.delete_selection(),
            AppCommand::AddEpisode => {
                let t = self.transport.position_secs();
                let episode = Episode::at(crate::clip::EmotionSpec::Named("joy".into()), t, 0.3, 1.0, 0.5);
                let index = self.doc.clip().episodes.len();
                self.edit(EditCommand::AddEpisode { index, episode }, None);
                self.timeline.selection = Selection::Episode(index);
            }
            AppCommand::KeyAtPlayhead => self.key_at_playhead(),
            AppCommand::CopyKeys => match self.timeline.curve_editor.copy(self.doc.clip()) {
                Some((n, text)) => {
                    // On the system clipboard too: another window pastes them, and the window
                    // system sends Ctrl+V to the app only when the clipboard holds text.
                    if let Some(ctx) = &self.egui_ctx {
                        ctx.copy_text(text);
                    }
                    self.say(format!("Copied {n} keys"));
                }
                None => self.say("Select keys in the FAP curves row to copy"),
            },
            AppCommand::PasteKeys => self.paste_keys(),
            AppCommand::TogglePose => {
                self.pose.on = !self.pose.on;
                if self.pose.on {
                    self.say("Pose: drag a point on the face to key the FAPs that move it");
                }
            }
            AppCommand::ImportAudio => self.open_dialog(FilePurpose::ImportAudio, ""),
            AppCommand::LipsyncAgain => self.lipsync_again(),
            AppCommand::RelipsyncRange => self.relipsync_range(),
            AppCommand::ImportPhonemes => self.open_dialog(FilePurpose::ImportPhonemes, ""),
            AppCommand::ImportFap => self.open_dialog(FilePurpose::ImportFap, ""),
            AppCommand::CloseFap => {
                self.fap_playback = None;
                self.rebuild_transport();
            }
            AppCommand::ExportFap => {
                let name = format!("{}.fap", self.export_stem());
                self.open_dialog(FilePurpose::ExportFap, &name);
            }
            AppCommand::ExportPhonemes => {
                let name = format!("{}.tsv", self.export_stem());
                self.open_dialog(FilePurpose::ExportPhonemes, &name);
            }
            AppCommand::ExportVideo => {
                let name = format!("{}.mp4", self.export_stem());
                self.open_dialog(FilePurpose::ExportVideo, &name);
            }
            AppCommand::ExportAnimation => {
                let name = format!("{}.glb", self.export_stem());
                self.open_dialog(FilePurpose::ExportAnimation, &name);
            }
            AppCommand::ExportArkitHead => {
                let name = format!("{}_arkit.glb", self.face_stem());
                self.open_dialog(FilePurpose::ExportArkitHead, &name);
            }
            AppCommand::LoadFace => self.open_dialog(FilePurpose::LoadFace, ""),
            AppCommand::UseBuiltinHead => self.load_face_file(&crate::assets::builtin_head(false).0),
            AppCommand::AssignFeaturePoints => match (&self.fp_editor, &self.face_source) {
                (Some(_), _) => self.fp_editor = None,
                (None, Some((mesh, map))) => {
                    self.fp_editor = Some(crate::ui::fp_editor::FeaturePointEditor::new(mesh.clone(), map.clone()));
                    self.transport.pause();
                    self.say("Pick a feature point in the list, then click its vertex on the face");
                }
                (None, None) => self.say("Load a face first"),
            },
            AppCommand::ToggleTheme => {
                self.settings.theme = match self.settings.theme {
                    Theme::Dark => Theme::Light,
                    Theme::Light => Theme::Dark,
                };
            }
            AppCommand::ToggleScript => self.settings.show_script = !self.settings.show_script,
            AppCommand::ShowShortcuts => self.show_shortcuts = !self.show_shortcuts,
        }
    }

    /// The start of the clip's last frame: where To end lands and where playback that ran to the
    /// end rests, so that the time shown and the frame agree.
    pub(super) fn last_frame_secs(&self) -> f64 {
        let frame_secs = 1.0 / self.fps();
        ((self.duration_secs() / frame_secs - 1e-6).ceil().max(1.0) - 1.0) * frame_secs
    }

    pub(super) fn shortcuts(&mut self, ctx: &egui::Context) {
        let typing = ctx.memory(|m| m.focused().is_some()) && ctx.egui_wants_keyboard_input();
        let blocked = self.dialog.is_some()
            || self.confirm.is_some()
            || self.pending_import.is_some()
            || self.fit_offer.is_some();
        if blocked {
            return;
        }
        // Shortcuts with more modifiers first: egui matches Ctrl+Z inside Ctrl+Shift+Z.
        let mut commands: Vec<(AppCommand, egui::KeyboardShortcut)> =
            AppCommand::ALL.iter().filter_map(|c| c.shortcut().map(|s| (*c, s))).collect();
        commands.sort_by_key(|(_, s)| {
            std::cmp::Reverse(u8::from(s.modifiers.shift) + u8::from(s.modifiers.command || s.modifiers.ctrl))
        });
        for (command, shortcut) in commands {
            if typing && command.is_plain_key() {
                continue;
            }
            // Undo/redo and copy/paste while typing in the script go to the text field.
            if typing
                && matches!(command, AppCommand::Undo | AppCommand::Redo | AppCommand::CopyKeys | AppCommand::PasteKeys)
            {
                continue;
            }
            // Every press counts: presses queued in one frame (a slow frame, key repeat) each
            // run the command, so 13 presses of Right step 13 frames.
            let presses = ctx.input_mut(|i| i.count_and_consume_key(shortcut.modifiers, shortcut.logical_key));
            for _ in 0..presses {
                self.run(command);
            }
        }
        // The window system turns Ctrl+C and Ctrl+V into copy and paste events, not keys; a
        // paste brings the clipboard's text, which holds keys when they were copied as keys.
        if !typing {
            let events: Vec<egui::Event> = ctx.input(|i| {
                i.events.iter().filter(|e| matches!(e, egui::Event::Copy | egui::Event::Paste(_))).cloned().collect()
            });
            for event in events {
                match event {
                    egui::Event::Paste(text) => {
                        self.timeline.curve_editor.clipboard_from_text(&text);
                        self.run(AppCommand::PasteKeys);
                    }
                    _ => self.run(AppCommand::CopyKeys),
                }
            }
        }
    }

    /// Keys the curve editor's channel at the playhead (K).
    fn key_at_playhead(&mut self) {
        let t = self.transport.position_secs();
        let clip = self.doc.clip().clone();
        let frames = if self.base_frames.is_empty() { &self.frames } else { &self.base_frames };
        match self.timeline.curve_editor.key_at_playhead(&clip, frames, t) {
            Some(layers) => {
                self.edit(EditCommand::SetLayers(layers), None);
                self.timeline.selection = Selection::Keys;
            }
            None => self.say("Pick a channel to key first (Channel, in the timeline's toolbar)"),
        }
    }

    /// Pastes the copied keys at the playhead (Ctrl+V).
    fn paste_keys(&mut self) {
        let (t, duration) = (self.transport.position_secs(), self.duration_secs());
        let clip = self.doc.clip().clone();
        match self.timeline.curve_editor.paste(&clip, t, duration) {
            Some((layers, past)) => {
                self.edit(EditCommand::SetLayers(layers), None);
                self.timeline.selection = Selection::Keys;
                if past > 0 {
                    self.say(format!("{past} pasted keys would fall past the clip's end and were left out"));
                }
            }
            None => self.say("Copy keys first (select them in the FAP curves row, then Ctrl+C)"),
        }
    }

    pub(super) fn delete_selection(&mut self) {
        let clip = self.doc.clip().clone();
        let command = match self.timeline.selection {
            Selection::Episode(index) if index < clip.episodes.len() => Some(EditCommand::RemoveEpisode { index }),
            Selection::Phoneme(index) if index < self.doc.phonemes().len() => {
                let mut segs = self.doc.phonemes().to_vec();
                segs.remove(index);
                Some(EditCommand::SetPhonemes(edited_track(&clip.phonemes, segs)))
            }
            Selection::AffectKey(index) if index < clip.character.keys.len() => {
                let mut character = clip.character.clone();
                character.keys.remove(index);
                Some(EditCommand::SetCharacter(character))
            }
            Selection::ExtraBlink(index) if index < clip.nonverbal.extra_blinks_secs.len() => {
                let mut nv = clip.nonverbal.clone();
                nv.extra_blinks_secs.remove(index);
                Some(EditCommand::SetNonVerbal(nv))
            }
            Selection::Keys => self.timeline.curve_editor.delete_selected(&clip).map(EditCommand::SetLayers),
            Selection::AutoBlink(ms) => {
                let mut nv = clip.nonverbal.clone();
                nv.removed_blinks_secs.push(ms as f64 / 1000.0);
                Some(EditCommand::SetNonVerbal(nv))
            }
            _ => None,
        };
        if let Some(c) = command {
            self.edit(c, None);
            self.timeline.selection = Selection::None;
        }
    }
}
