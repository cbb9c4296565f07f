//! The window around the face: menu bar, transport bar, status bar, the timeline and inspector
//! panels as the app wires them, and the dialogs.

use super::*;

/// `DYNAFEX_TIMING=1`: prints the first frame's time after launch and, once a second, the UI's
/// frame rate and its slowest frame (BENCHMARKS.md uses these).
#[derive(Debug, Default)]
pub(super) struct TimingLog {
    first_frame_done: bool,
    window_start: Option<Instant>,
    frames: u32,
    worst: Duration,
    last: Option<Instant>,
    pub(super) ui_time: Duration,
    pub(super) position_secs: f64,
}

impl TimingLog {
    pub(super) fn frame(&mut self, playing: bool) {
        let now = Instant::now();
        if !self.first_frame_done {
            self.first_frame_done = true;
            if let Some(t0) = LAUNCHED.get() {
                eprintln!("timing: first frame {:.0} ms after launch", now.duration_since(*t0).as_secs_f64() * 1e3);
            }
        }
        if let Some(last) = self.last {
            self.worst = self.worst.max(now.duration_since(last));
        }
        self.last = Some(now);
        self.frames += 1;
        let start = *self.window_start.get_or_insert(now);
        let span = now.duration_since(start);
        if span >= Duration::from_secs(1) {
            eprintln!(
                "timing: {:.1} fps, slowest frame {:.1} ms, building the UI {:.1} ms a frame{}, at {:.3} s ({:.3} s after launch)",
                f64::from(self.frames - 1) / span.as_secs_f64(),
                self.worst.as_secs_f64() * 1e3,
                self.ui_time.as_secs_f64() * 1e3 / f64::from(self.frames),
                if playing { " (playing)" } else { "" },
                self.position_secs,
                LAUNCHED.get().map_or(0.0, |t| t.elapsed().as_secs_f64()),
            );
            *self =
                TimingLog { first_frame_done: true, window_start: Some(now), last: Some(now), ..TimingLog::default() };
        }
    }
}

impl DynafexApp {
    pub(super) fn menu_ui(&mut self, ui: &mut egui::Ui) {
        let mut run = None;
        let item = |ui: &mut egui::Ui, c: AppCommand, enabled: bool, run: &mut Option<AppCommand>| {
            let mut b = egui::Button::new(c.label());
            if let Some(s) = c.shortcut() {
                b = b.shortcut_text(ui.ctx().format_shortcut(&s));
            }
            if ui.add_enabled(enabled, b).clicked() {
                *run = Some(c);
            }
        };
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                for c in [AppCommand::New, AppCommand::Open, AppCommand::Save, AppCommand::SaveAs] {
                    item(ui, c, true, &mut run);
                }
                ui.menu_button("Open recent", |ui| {
                    for p in self.settings.recent.clone() {
                        if ui.button(p.display().to_string()).clicked() {
                            self.confirm = None;
                            self.confirm_then(AfterConfirm::Open(p));
                        }
                    }
                });
                ui.separator();
                item(ui, AppCommand::ImportAudio, true, &mut run);
                item(ui, AppCommand::LipsyncAgain, self.audio.is_some(), &mut run);
                for c in [
                    AppCommand::ImportPhonemes,
                    AppCommand::ImportFap,
                    AppCommand::LoadFace,
                    AppCommand::UseBuiltinHead,
                    AppCommand::AssignFeaturePoints,
                ] {
                    item(ui, c, true, &mut run);
                }
                item(ui, AppCommand::CloseFap, self.fap_playback.is_some(), &mut run);
                ui.separator();
                for c in [
                    AppCommand::ExportFap,
                    AppCommand::ExportPhonemes,
                    AppCommand::ExportVideo,
                    AppCommand::ExportAnimation,
                    AppCommand::ExportArkitHead,
                ] {
                    item(ui, c, true, &mut run);
                }
                ui.separator();
                item(ui, AppCommand::Quit, true, &mut run);
            });
            ui.menu_button("Edit", |ui| {
                item(ui, AppCommand::Undo, self.doc.can_undo(), &mut run);
                item(ui, AppCommand::Redo, self.doc.can_redo(), &mut run);
                ui.separator();
                item(ui, AppCommand::AddEpisode, true, &mut run);
                item(ui, AppCommand::KeyAtPlayhead, self.timeline.curve_editor.channel.is_some(), &mut run);
                let keys = self.timeline.selection == Selection::Keys;
                item(ui, AppCommand::CopyKeys, keys, &mut run);
                item(ui, AppCommand::PasteKeys, true, &mut run);
                item(ui, AppCommand::TogglePose, true, &mut run);
                item(ui, AppCommand::Delete, self.timeline.selection != Selection::None, &mut run);
                item(ui, AppCommand::RelipsyncRange, self.timeline.range.is_some() && self.audio.is_some(), &mut run);
            });
            ui.menu_button("Playback", |ui| {
                for c in [
                    AppCommand::PlayPause,
                    AppCommand::Stop,
                    AppCommand::PreviousFrame,
                    AppCommand::NextFrame,
                    AppCommand::ToStart,
                    AppCommand::ToEnd,
                    AppCommand::ToggleLoop,
                ] {
                    item(ui, c, true, &mut run);
                }
            });
            ui.menu_button("View", |ui| {
                for c in [
                    AppCommand::ZoomIn,
                    AppCommand::ZoomOut,
                    AppCommand::ZoomFit,
                    AppCommand::ToggleScript,
                    AppCommand::ToggleTheme,
                ] {
                    item(ui, c, true, &mut run);
                }
                ui.checkbox(&mut self.settings.show_fps, "Show UI frame rate");
                ui.menu_button("Export size", |ui| {
                    for s in [(256, 256), (512, 512), (720, 720), (1024, 1024), (1280, 720), (1920, 1080)] {
                        if ui.radio(self.settings.export_size_px == s, format!("{}x{}", s.0, s.1)).clicked() {
                            self.settings.export_size_px = s;
                        }
                    }
                });
            });
            ui.menu_button("Help", |ui| item(ui, AppCommand::ShowShortcuts, true, &mut run));
        });
        if let Some(c) = run {
            self.run(c);
        }
    }

    pub(super) fn transport_ui(&mut self, ui: &mut egui::Ui) {
        let mut run = None;
        ui.horizontal(|ui| {
            let playing = self.transport.is_playing();
            if ui.button("|<").on_hover_text("To start (Home)").clicked() {
                run = Some(AppCommand::ToStart);
            }
            if ui.button("<").on_hover_text("Previous frame (Left)").clicked() {
                run = Some(AppCommand::PreviousFrame);
            }
            if ui
                .add(egui::Button::new(if playing { "Pause" } else { "Play" }).min_size(egui::vec2(64.0, 0.0)))
                .clicked()
            {
                run = Some(AppCommand::PlayPause);
            }
            if ui.button("Stop").clicked() {
                run = Some(AppCommand::Stop);
            }
            if ui.button(">").on_hover_text("Next frame (Right)").clicked() {
                run = Some(AppCommand::NextFrame);
            }
            if ui.button(">|").on_hover_text("To end (End)").clicked() {
                run = Some(AppCommand::ToEnd);
            }
            let looping = self.transport.loop_secs().is_some();
            if ui.selectable_label(looping, "Loop").on_hover_text("Loop the selected range (L)").clicked() {
                run = Some(AppCommand::ToggleLoop);
            }
            ui.separator();
            let t = self.transport.position_secs();
            let frame = self.current_frame_index();
            let total = self.fap_playback.as_ref().map_or(self.frames.len(), |f| f.frames.len());
            ui.monospace(format!("{t:7.3} s   frame {frame:>5} / {}", total.saturating_sub(1)));
            ui.separator();
            let mut speed = self.transport.speed();
            egui::ComboBox::from_label("speed").selected_text(format!("{speed}x")).width(60.0).show_ui(ui, |ui| {
                for s in [0.25, 0.5, 1.0, 1.5, 2.0] {
                    ui.selectable_value(&mut speed, s, format!("{s}x"));
                }
            });
            if speed != self.transport.speed() {
                self.transport.set_speed(speed);
            }
            ui.separator();
            match self.transport.clock_kind() {
                ClockKind::Audio => {
                    ui.label("Audio clock");
                }
                ClockKind::WallClock(why) => {
                    ui.colored_label(ui.visuals().warn_fg_color, format!("Wall clock: {why}"));
                }
            }
            if let Some(f) = &self.fap_playback {
                ui.separator();
                ui.colored_label(ui.visuals().warn_fg_color, format!("Playing FAP file '{}'", f.name));
                if ui.button("Back to clip").clicked() {
                    run = Some(AppCommand::CloseFap);
                }
            }
        });
        if let Some(c) = run {
            self.run(c);
        }
    }

    pub(super) fn status_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            if let Some(job) = &self.job {
                ui.label(&job.label);
                ui.add(egui::ProgressBar::new(job.progress).desired_width(160.0).show_percentage());
                if ui.button("Cancel").clicked() {
                    job.cancel();
                }
                ui.ctx().request_repaint_after(Duration::from_millis(100));
                ui.separator();
            }
            if !self.warnings.is_empty() {
                let warnings = &self.warnings;
                ui.colored_label(ui.visuals().warn_fg_color, format!("{} warning(s)", warnings.len())).on_hover_ui(
                    |ui| {
                        for w in warnings {
                            ui.label(format!("{}: {}", w.label(), w.message));
                        }
                    },
                );
                ui.separator();
            }
            for note in [&self.synth_error, &self.audio_error, &self.doc.phoneme_error].into_iter().flatten() {
                ui.colored_label(ui.visuals().error_fg_color, note);
                ui.separator();
            }
            if let Some(s) = &self.status {
                let colour = if s.error { ui.visuals().error_fg_color } else { ui.visuals().text_color() };
                if s.error || s.at.elapsed() < Duration::from_secs(8) {
                    ui.colored_label(colour, &s.text);
                }
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                if self.settings.show_fps {
                    ui.weak(format!("{:.0} fps", self.ui_fps()));
                }
                ui.weak(self.doc.title());
            });
        });
    }

    pub(super) fn ui_fps(&self) -> f64 {
        match (self.frame_times.front(), self.frame_times.back()) {
            (Some(a), Some(b)) if self.frame_times.len() > 1 => {
                (self.frame_times.len() - 1) as f64 / b.duration_since(*a).as_secs_f64().max(1e-9)
            }
            _ => 0.0,
        }
    }

    pub(super) fn timeline_toolbar_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            if ui.button("-").on_hover_text("Zoom out (-)").clicked() {
                self.run(AppCommand::ZoomOut);
            }
            if ui.button("+").on_hover_text("Zoom in (+)").clicked() {
                self.run(AppCommand::ZoomIn);
            }
            if ui.button("Fit").on_hover_text("Fit the clip (F)").clicked() {
                self.run(AppCommand::ZoomFit);
            }
            if ui.button("Add episode").on_hover_text("An emotion episode at the playhead (E)").clicked() {
                self.run(AppCommand::AddEpisode);
            }
            ui.separator();
            let labels = ui.label("Phonemes as");
            let mode = &mut self.timeline.view.phoneme_labels;
            egui::ComboBox::from_id_salt("phoneme labels")
                .selected_text(mode.name())
                .show_ui(ui, |ui| {
                    for m in crate::ui::timeline::PhonemeLabels::ALL {
                        ui.selectable_value(mode, m, m.name());
                    }
                })
                .response
                .labelled_by(labels.id);
            ui.separator();
            self.curve_tools_ui(ui);
            ui.separator();
            let watch_label = ui.label("Watch");
            let watched = &mut self.timeline.fap_curves;
            let filter = &mut self.timeline.curve_editor.watch_filter;
            egui::ComboBox::from_id_salt("watch curves")
                .selected_text(format!("{} FAPs", watched.len()))
                .show_ui(ui, |ui| {
                    ui.add(egui::TextEdit::singleline(filter).hint_text("search: name or number")).request_focus();
                    let needle = filter.trim().to_lowercase();
                    for fap in FapId::all().filter(|f| !f.is_high_level()) {
                        let label = format!("{} {}", fap.number(), fap.info().name);
                        if !label.to_lowercase().contains(&needle) {
                            continue;
                        }
                        let mut on = watched.contains(&fap);
                        if ui.checkbox(&mut on, label).changed() {
                            if on {
                                watched.push(fap);
                            } else {
                                watched.retain(|f| *f != fap);
                            }
                        }
                    }
                })
                .response
                .on_hover_text("The FAPs drawn in the curves row besides the layer's")
                .labelled_by(watch_label.id);
            if let Some((a, b)) = self.timeline.range {
                ui.separator();
                ui.label(format!("Range {a}..{b}"));
            }
        });
    }

    /// The curve editor's tools: the active layer (or a new one), the channel keys go on (a
    /// searchable list of the FAPs by name and number and the gaze), and Key at the playhead.
    fn curve_tools_ui(&mut self, ui: &mut egui::Ui) {
        let clip = self.doc.clip();
        let editor = &mut self.timeline.curve_editor;
        let active = editor.active(clip).map(|(_, l)| l.name.clone());
        let mut new_layer = false;
        let layer_label = ui.label("Layer");
        egui::ComboBox::from_id_salt("curve layer")
            .selected_text(active.as_deref().unwrap_or("none"))
            .show_ui(ui, |ui| {
                if ui.selectable_label(active.is_none(), "none").clicked() {
                    editor.layer = None;
                    editor.none_chosen = true;
                    editor.selected.clear();
                }
                for l in &clip.layers {
                    if ui.selectable_label(active.as_deref() == Some(l.name.as_str()), &l.name).clicked() {
                        editor.layer = Some(l.name.clone());
                        editor.none_chosen = false;
                        editor.selected.clear();
                    }
                }
                new_layer = ui.selectable_label(false, "New layer").clicked();
            })
            .response
            .labelled_by(layer_label.id);
        let channel_label = ui.label("Channel");
        egui::ComboBox::from_id_salt("curve channel")
            .selected_text(editor.channel.as_deref().unwrap_or("pick…"))
            .width(150.0)
            .show_ui(ui, |ui| {
                let search = ui.add(egui::TextEdit::singleline(&mut editor.filter).hint_text("search: name or number"));
                search.request_focus();
                let filter = editor.filter.trim().to_lowercase();
                let channels = FapId::all()
                    .filter(|f| !f.is_high_level())
                    .map(|f| (f.info().name.to_string(), format!("{} {}", f.number(), f.info().name)))
                    .chain(["gaze_yaw", "gaze_pitch"].map(|g| (g.to_string(), format!("gaze: {g}"))));
                for (name, label) in channels.filter(|(_, label)| label.to_lowercase().contains(&filter)) {
                    if ui.selectable_label(editor.channel.as_deref() == Some(name.as_str()), label).clicked() {
                        editor.channel = Some(name);
                    }
                }
            })
            .response
            .labelled_by(channel_label.id);
        if ui.button("Key").on_hover_text("Key the channel at the playhead (K)").clicked() {
            self.run(AppCommand::KeyAtPlayhead);
        }
        let mut posing = self.pose.on;
        if ui
            .checkbox(&mut posing, "Pose")
            .on_hover_text("Drag a point on the face to key the FAPs that move it (P)")
            .changed()
        {
            self.run(AppCommand::TogglePose);
        }
        if new_layer {
            let mut layers = self.doc.clip().layers.clone();
            let name = crate::clip::layers::new_layer_name(&layers);
            layers.push(crate::clip::layers::Layer::new(&name));
            self.timeline.curve_editor.layer = Some(name);
            self.timeline.curve_editor.none_chosen = false;
            self.timeline.curve_editor.selected.clear();
            self.edit(EditCommand::SetLayers(layers), None);
        }
    }

    pub(super) fn timeline_ui(&mut self, ui: &mut egui::Ui) {
        let playhead = self.transport.position_secs();
        if self.transport.is_playing() {
            self.timeline.follow(playhead, ui.available_width(), self.duration_secs());
        }
        if self.fit_pending {
            self.timeline.fit(self.duration_secs(), ui.available_width());
            self.fit_pending = false;
        }
        let duration_secs = self.duration_secs();
        let input = TimelineInput {
            clip: self.doc.clip(),
            phonemes: self.doc.phonemes(),
            peaks: self.audio.as_ref().map(|a| &a.peaks),
            frames: self.fap_playback.as_ref().map_or(&self.frames, |f| &f.frames),
            base_frames: if self.fap_playback.is_some() { &[] } else { &self.base_frames },
            emotions: if self.fap_playback.is_some() { &[] } else { &self.emotions },
            result_runs: if self.fap_playback.is_some() { &[] } else { &self.result_runs },
            blinks_secs: &self.blinks,
            playhead_secs: playhead,
            duration_secs,
            paint_background: self.fill_panels,
        };
        let timeline = &mut self.timeline;
        let actions = egui::ScrollArea::vertical().id_salt("timeline").show(ui, |ui| timeline.ui(ui, &input)).inner;
        for a in actions {
            match a {
                TimelineAction::Seek(t) => self.transport.seek(t),
                TimelineAction::Edit(c, g) => self.edit(*c, g),
            }
        }
    }

    pub(super) fn inspector_ui(&mut self, ui: &mut egui::Ui) {
        let input = InspectorInput {
            clip: self.doc.clip(),
            phonemes: self.doc.phonemes(),
            selection: self.timeline.selection,
            range: self.timeline.range,
            playhead_secs: self.transport.position_secs(),
            emotions: if self.fap_playback.is_some() { &[] } else { &self.emotions },
            keys: (self.timeline.curve_editor.layer.as_deref(), &self.timeline.curve_editor.selected),
            duration_secs: self.duration_secs(),
            unmoved: &crate::clip::layers::channels_not_moved(&self.doc.clip().layers, &self.moved_faps),
        };
        let actions = self.inspector.ui(ui, &input);
        for a in actions {
            match a {
                InspectorAction::Edit(c, g) => self.edit(*c, g),
                InspectorAction::Select(s) => self.timeline.selection = s,
                InspectorAction::ClearRange => self.timeline.range = None,
                InspectorAction::SelectKeys(keys) => self.timeline.curve_editor.selected = keys,
            }
        }
    }

    pub(super) fn dialogs_ui(&mut self, ctx: &egui::Context) {
        if let Some(dialog) = &mut self.dialog {
            let purpose = dialog.purpose;
            match dialog.ui(ctx) {
                DialogResult::Pending => {}
                DialogResult::Cancelled => self.dialog = None,
                DialogResult::Chosen(p) => {
                    self.dialog = None;
                    self.file_chosen(purpose, &p);
                }
            }
        }
        if let Some(then) = self.confirm.clone() {
            let mut choice = None;
            egui::Modal::new(egui::Id::unique("confirm")).show(ctx, |ui| {
                ui.heading("Unsaved changes");
                ui.label(format!("{} has changes that are not saved.", self.doc.title().trim_start_matches('*')));
                ui.horizontal(|ui| {
                    if ui.button("Save").clicked() {
                        choice = Some(0);
                    }
                    if ui.button("Discard").clicked() {
                        choice = Some(1);
                    }
                    if ui.button("Cancel").clicked() {
                        choice = Some(2);
                    }
                });
            });
            match choice {
                Some(0) => {
                    self.save();
                    self.confirm = None;
                    if !self.doc.is_dirty() {
                        self.do_after_confirm(then);
                    }
                }
                Some(1) => {
                    self.confirm = None;
                    self.do_after_confirm(then);
                }
                Some(_) => self.confirm = None,
                None => {}
            }
        }
        if let Some(p) = &mut self.pending_import {
            let mut go = None;
            egui::Modal::new(egui::Id::unique("import audio")).show(ctx, |ui| {
                ui.heading("Lip-sync audio");
                ui.label(p.audio.display().to_string());
                if p.prefilled {
                    ui.label("The words the phoneme track was made from are filled in: correct them, then lip-sync.");
                }
                let label = ui.label("Transcript (optional; with it the phonemes follow the words):");
                ui.add(egui::TextEdit::multiline(&mut p.transcript).desired_rows(3).desired_width(420.0))
                    .labelled_by(label.id);
                ui.horizontal(|ui| {
                    if ui.button("Lip-sync").clicked() {
                        go = Some(true);
                    }
                    if ui.button("Cancel").clicked() {
                        go = Some(false);
                    }
                });
            });
            if let Some(go) = go
                && let Some(p) = self.pending_import.take().filter(|_| go)
            {
                let transcript = (!p.transcript.trim().is_empty()).then(|| p.transcript.clone());
                let audio = p.audio.clone();
                let target = LipsyncTarget::Whole { audio: audio.clone(), transcript: transcript.clone() };
                self.start_job(Job::lipsync(self.recognizer.clone(), audio, transcript, target));
            }
        }
        if let Some(offer) = self.fit_offer {
            let mut fit = None;
            egui::Modal::new(egui::Id::unique("fit to speech")).show(ctx, |ui| {
                ui.heading("Fit the clip to the new speech?");
                ui.label(format!(
                    "The new speech lasts {:.2} s; the clip was {:.2} s long, its {} episode(s) timed to the old take.",
                    offer.new_secs,
                    offer.old_secs,
                    self.doc.clip().episodes.len()
                ));
                ui.label("Fitting moves and stretches the episodes, affect keys and blinks in proportion.");
                ui.horizontal(|ui| {
                    if ui.button("Fit clip to speech").clicked() {
                        fit = Some(true);
                    }
                    if ui.button("Keep as it is").clicked() {
                        fit = Some(false);
                    }
                });
            });
            if let Some(fit) = fit {
                self.fit_offer = None;
                if fit {
                    let fitted = self.doc.clip().stretched(offer.old_secs, offer.new_secs);
                    self.edit(EditCommand::ReplaceClip(Box::new(fitted)), None);
                    self.say(format!("The clip now lasts {:.2} s, as the speech does", offer.new_secs));
                }
            }
        }
        if !self.recovery.is_empty() {
            let r = &self.recovery[0];
            let what = r.original.as_ref().map_or_else(|| "an untitled clip".to_string(), |p| p.display().to_string());
            let mut choice = None;
            egui::Modal::new(egui::Id::unique("recovery")).show(ctx, |ui| {
                ui.heading("Recover unsaved changes?");
                ui.label(format!("DynaFeX did not close cleanly. Unsaved changes to {what} were autosaved."));
                ui.horizontal(|ui| {
                    if ui.button("Restore").clicked() {
                        choice = Some(true);
                    }
                    if ui.button("Discard").clicked() {
                        choice = Some(false);
                    }
                });
            });
            match choice {
                Some(true) => {
                    self.restore_recovery();
                    self.discard_recovery();
                }
                Some(false) => self.discard_recovery(),
                None => {}
            }
        }
        if self.show_shortcuts {
            let mut open = true;
            egui::Window::new("Keyboard shortcuts").open(&mut open).show(ctx, |ui| {
                egui::Grid::new("shortcuts").striped(true).show(ui, |ui| {
                    for c in AppCommand::ALL.iter() {
                        if let Some(s) = c.shortcut() {
                            ui.label(c.label());
                            ui.monospace(ctx.format_shortcut(&s));
                            ui.end_row();
                        }
                    }
                    ui.label("Orbit / zoom / reset the face");
                    ui.monospace("drag / wheel / double-click");
                    ui.end_row();
                    ui.label("Zoom / pan the timeline");
                    ui.monospace("Ctrl+wheel / wheel");
                    ui.end_row();
                    ui.label("Select a frame range");
                    ui.monospace("Shift+drag in the ruler");
                    ui.end_row();
                });
            });
            self.show_shortcuts = open;
        }
    }
}
