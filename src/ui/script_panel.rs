//! The script editor: the clip's text beside the timeline, one document in two views. Each
//! keystroke re-parses the text; a valid text that differs from the clip is applied as one
//! edit (undoable like any other), an invalid one shows its errors at line and column and is
//! kept as typed, with the keyboard. When the clip changes elsewhere (the timeline), the text is
//! rewritten, unless the user is in the middle of an invalid edit, which is never thrown away.
//! A text written from an older revision is never applied over the newer clip: it is merged
//! with the edits made since ([`merge_clips`]), and where both changed one value the user is
//! asked which to keep.

use eframe::egui;

use crate::clip::merge::{MergeError, merge_clips};
use crate::clip::{Clip, EditCommand, parse_clip, write_clip};
use crate::diagnostics::SourceError;

/// Width of the line-number margin.
const GUTTER_PX: f32 = 30.0;

/// The script editor's state.
#[derive(Debug, Default)]
pub struct ScriptPanel {
    text: String,
    errors: Vec<SourceError>,
    synced_revision: Option<u64>,
    /// The clip the text was last written from or applied as, and its revision: the base of a
    /// merge when the clip moved on while the text was invalid.
    base: Option<(u64, Clip)>,
    /// A valid text that does not merge with the clip's newer edits, waiting for the user.
    conflict: Option<(Box<Clip>, MergeError)>,
    /// Gesture key of typing (consecutive keystrokes merge into one undo step per pause).
    typing_gesture: u64,
    /// The table last scrolled to for the selection, so that it is scrolled to once.
    followed: Option<ScriptTable>,
}

/// A table of the script the selection names: the n-th `[[episodes]]` or `[[character.keys]]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScriptTable {
    /// An emotion episode, by index.
    Episode(usize),
    /// An affect key, by index.
    AffectKey(usize),
}

impl ScriptTable {
    fn header(self) -> (&'static str, usize) {
        match self {
            ScriptTable::Episode(i) => ("[[episodes]]", i),
            ScriptTable::AffectKey(i) => ("[[character.keys]]", i),
        }
    }
}

/// The 1-based lines `[first, last]` of a table in `text`: from its header to the line before
/// the next header.
pub fn table_lines(text: &str, table: ScriptTable) -> Option<(usize, usize)> {
    let (header, index) = table.header();
    let lines: Vec<&str> = text.lines().collect();
    let first = lines.iter().enumerate().filter(|(_, l)| l.trim() == header).nth(index)?.0;
    // Its own sub-tables (`[character.keys.mood]` under `[[character.keys]]`) belong to it.
    let own = format!("[{}.", header.trim_matches(|c| c == '[' || c == ']'));
    let next = lines[first + 1..]
        .iter()
        .position(|l| l.trim_start().starts_with('[') && !l.trim_start().starts_with(&own))
        .map_or(lines.len(), |n| first + 1 + n);
    let mut last = next;
    while last > first + 1 && lines[last - 1].trim().is_empty() {
        last -= 1;
    }
    Some((first + 1, last))
}

impl ScriptPanel {
    /// The text being edited.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The current parse errors.
    pub fn errors(&self) -> &[SourceError] {
        &self.errors
    }

    /// The value both the text and the clip changed, while the user is asked.
    pub fn conflict(&self) -> Option<&MergeError> {
        self.conflict.as_ref().map(|(_, e)| e)
    }

    /// Brings the text in line with the clip after an edit made elsewhere.
    pub fn sync(&mut self, clip: &Clip, revision: u64) {
        if self.synced_revision == Some(revision) {
            return;
        }
        if self.errors.is_empty() && self.conflict.is_none() {
            self.show(clip, revision);
        }
        self.synced_revision = Some(revision);
    }

    fn show(&mut self, clip: &Clip, revision: u64) {
        self.text = write_clip(clip);
        self.base = Some((revision, clip.clone()));
    }

    /// Replaces the text as if typed (for tests and scripts); returns the edit to apply.
    pub fn set_text(&mut self, text: &str, clip: &Clip, revision: u64) -> Option<EditCommand> {
        self.text = text.to_string();
        self.reparse(clip, revision)
    }

    /// Throws away an invalid or conflicting edit and shows the clip again.
    pub fn revert(&mut self, clip: &Clip, revision: u64) {
        self.errors.clear();
        self.conflict = None;
        self.show(clip, revision);
    }

    /// Resolves a conflict for the text: the clip as the text says, over the edits made since.
    pub fn use_text(&mut self) -> Option<EditCommand> {
        self.conflict.take().map(|(clip, _)| EditCommand::ReplaceClip(clip))
    }

    fn reparse(&mut self, clip: &Clip, revision: u64) -> Option<EditCommand> {
        let parsed = match parse_clip(&self.text) {
            Ok(parsed) => parsed.clip,
            Err(errors) => {
                self.errors = errors;
                return None;
            }
        };
        self.errors.clear();
        self.conflict = None;
        let wanted = match &self.base {
            Some((at, base)) if *at != revision => match merge_clips(base, &parsed, clip) {
                Ok(merged) => merged,
                Err(e) => {
                    self.conflict = Some((Box::new(parsed), e));
                    return None;
                }
            },
            _ => parsed,
        };
        (wanted != *clip).then(|| EditCommand::ReplaceClip(Box::new(wanted)))
    }

    /// Draws the editor; returns the edit to apply (a gesture key when typing continues). With
    /// `on_editor_colour` the panel is drawn over a window already cleared to the text area's
    /// colour (`extreme_bg_color`): only the header gets the panel's colour, and the text area
    /// paints no background of its own.
    /// `selected` is the table the timeline's selection names: it is scrolled to when it changes,
    /// and shaded. Lines are numbered; the lines with errors are marked.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        clip: &Clip,
        revision: u64,
        on_editor_colour: bool,
        selected: Option<ScriptTable>,
    ) -> Option<(EditCommand, u64)> {
        self.sync(clip, revision);
        let mut command = None;
        let header_background = ui.painter().add(egui::Shape::Noop);
        ui.horizontal(|ui| {
            if let Some((_, e)) = &self.conflict {
                ui.colored_label(ui.visuals().warn_fg_color, "Script: not applied")
                    .on_hover_text(format!("The clip was edited while this text was invalid, and {e}."));
            } else if self.errors.is_empty() {
                ui.label("Script");
            } else {
                ui.colored_label(
                    ui.visuals().error_fg_color,
                    format!("Script: {} error(s), not applied", self.errors.len()),
                );
                if ui.button("Revert").on_hover_text("Throw away the invalid text and show the clip").clicked() {
                    self.revert(clip, revision);
                }
            }
        });
        if let Some((_, e)) = &self.conflict {
            ui.label(format!("The clip was edited while this text was invalid, and {e}."));
            ui.horizontal(|ui| {
                if ui.button("Use the script").on_hover_text("Apply this text over the clip's newer edits").clicked() {
                    command = self.use_text().map(|c| (c, self.typing_gesture));
                }
                if ui.button("Keep the clip").on_hover_text("Throw away this text and show the clip").clicked() {
                    self.revert(clip, revision);
                }
            });
        }
        for e in self.errors.iter().take(4) {
            ui.colored_label(ui.visuals().error_fg_color, format!("{}:{}: {}", e.line, e.column, e.message));
        }
        let text_background = if on_editor_colour {
            let panel = ui.clip_rect();
            let header = egui::Rect::from_min_max(panel.min, egui::pos2(panel.max.x, ui.cursor().top()));
            ui.painter().set(header_background, egui::Shape::rect_filled(header, 0.0, ui.visuals().panel_fill));
            egui::Color32::TRANSPARENT
        } else {
            ui.visuals().extreme_bg_color
        };
        let error_lines: std::collections::HashSet<usize> = self.errors.iter().map(|e| e.line).collect();
        let selected_lines = selected.and_then(|t| table_lines(&self.text, t));
        let follow = selected != self.followed;
        self.followed = selected;
        egui::ScrollArea::vertical().id_salt("script scroll").auto_shrink([false, false]).show(ui, |ui| {
            let shading = ui.painter().add(egui::Shape::Noop);
            // A fixed id: the error lines above it come and go, and an id from its place would
            // change with them and take the keyboard away mid-edit.
            let editor = egui::TextEdit::multiline(&mut self.text)
                .id_salt("clip script text")
                .code_editor()
                .desired_width(f32::INFINITY)
                .desired_rows(30)
                .margin(egui::Margin { left: GUTTER_PX as i8, right: 4, top: 2, bottom: 2 })
                // Its background is painted under the shading below, not over it.
                .background_color(egui::Color32::TRANSPARENT);
            let output = editor.show(ui);
            let response = output.response.response;
            response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::MultilineTextInput, true, "Clip script"));
            // Line numbers in the margin, shading under the selected table and the lines in error.
            let (left, right) = (response.rect.left(), response.rect.right());
            let mut shades = vec![egui::Shape::rect_filled(response.rect, 2.0, text_background)];
            let mut selected_rect: Option<egui::Rect> = None;
            let (mut line, mut starts_line) = (1usize, true);
            let weak = ui.visuals().weak_text_color();
            let visible = ui.clip_rect();
            for row in &output.galley.rows {
                let r = row.rect().translate(output.galley_pos.to_vec2());
                let band = egui::Rect::from_x_y_ranges(left..=right, r.y_range());
                // Rows off screen are only counted (a long clip's script has thousands of lines);
                // the selected table's extent is still taken, so that it can be scrolled to.
                let on_screen = band.intersects(visible);
                let error = error_lines.contains(&line);
                if error && on_screen {
                    shades.push(egui::Shape::rect_filled(band, 0.0, ui.visuals().error_fg_color.gamma_multiply(0.25)));
                } else if !error && selected_lines.is_some_and(|(a, b)| (a..=b).contains(&line)) {
                    if on_screen {
                        let fill = ui.visuals().selection.bg_fill.gamma_multiply(0.35);
                        shades.push(egui::Shape::rect_filled(band, 0.0, fill));
                    }
                    selected_rect = Some(selected_rect.map_or(band, |s| s.union(band)));
                }
                if starts_line && on_screen {
                    ui.painter().text(
                        egui::pos2(left + GUTTER_PX - 6.0, r.center().y),
                        egui::Align2::RIGHT_CENTER,
                        line.to_string(),
                        egui::FontId::monospace(10.0),
                        if error { ui.visuals().error_fg_color } else { weak },
                    );
                }
                starts_line = row.ends_with_newline;
                line += usize::from(row.ends_with_newline);
            }
            ui.painter().set(shading, egui::Shape::Vec(shades));
            if follow && let Some(r) = selected_rect {
                ui.scroll_to_rect(r, Some(egui::Align::TOP));
            }
            if response.changed()
                && let Some(c) = self.reparse(clip, revision)
            {
                command = Some((c, self.typing_gesture));
            }
            if response.lost_focus() {
                self.typing_gesture += 1;
            }
        });
        command
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_valid_text_becomes_an_edit_and_an_invalid_one_is_kept_with_its_error() {
        let clip = Clip::new(25.0);
        let mut panel = ScriptPanel::default();
        panel.sync(&clip, 0);
        let changed = panel.text().replace("fps = 25.0", "fps = 30.0");
        let Some(EditCommand::ReplaceClip(new)) = panel.set_text(&changed, &clip, 0) else { panic!("no edit") };
        assert_eq!(new.fps, 30.0);
        let broken = panel.text().replace("fps = 30.0", "fps = \"fast\"");
        assert!(panel.set_text(&broken, &clip, 0).is_none());
        assert_eq!(panel.errors().len(), 1);
        assert!(panel.errors()[0].line > 1);
        // An edit elsewhere does not throw the invalid text away.
        panel.sync(&clip, 1);
        assert_eq!(panel.text(), broken);
        panel.revert(&clip, 1);
        assert!(panel.errors().is_empty());
        assert_eq!(panel.text(), write_clip(&clip));
    }

    #[test]
    fn a_selected_table_is_found_by_its_header_and_ends_before_the_next() {
        let text = "fps = 25.0\n\n[[episodes]]\nemotion = \"joy\"\n\n[[episodes]]\nemotion = \"fear\"\nintensity = 0.5\n\n[phonemes]\n";
        assert_eq!(table_lines(text, ScriptTable::Episode(0)), Some((3, 4)));
        assert_eq!(table_lines(text, ScriptTable::Episode(1)), Some((6, 8)));
        assert_eq!(table_lines(text, ScriptTable::Episode(2)), None);
        assert_eq!(table_lines(text, ScriptTable::AffectKey(0)), None);
        let keys =
            "[[character.keys]]\ntime_secs = 1.0\n[character.keys.mood]\npreset = \"calm\"\n\n[[character.keys]]\n";
        assert_eq!(table_lines(keys, ScriptTable::AffectKey(0)), Some((1, 4)));
    }

    #[test]
    fn a_text_older_than_the_clip_is_merged_and_a_clash_waits_for_the_user() {
        let base = Clip::new(25.0);
        let mut panel = ScriptPanel::default();
        panel.sync(&base, 0);
        let text = panel.text().to_string();
        assert!(panel.set_text(&format!("{text}[[broken"), &base, 0).is_none());
        // Meanwhile the clip is edited elsewhere.
        let mut newer = base.clone();
        newer.beta = 0.8;
        panel.sync(&newer, 1);
        // The fixed text changes fps: both changes are kept.
        let fixed = text.replace("fps = 25.0", "fps = 30.0");
        let Some(EditCommand::ReplaceClip(merged)) = panel.set_text(&fixed, &newer, 1) else { panic!("no edit") };
        assert_eq!((merged.fps, merged.beta), (30.0, 0.8));
        // Both changing beta: nothing applied until the user chooses.
        let mut panel = ScriptPanel::default();
        panel.sync(&base, 0);
        panel.set_text(&format!("{text}[[broken"), &base, 0);
        panel.sync(&newer, 1);
        let clash = text.replace("beta = 0.65", "beta = 0.2");
        assert_ne!(clash, text);
        assert!(panel.set_text(&clash, &newer, 1).is_none());
        assert_eq!(panel.conflict(), Some(&MergeError::Conflict { path: "beta".into() }));
        // Another edit elsewhere does not overwrite the text while the user is asked.
        panel.sync(&newer, 2);
        assert_eq!(panel.text(), clash);
        let Some(EditCommand::ReplaceClip(chosen)) = panel.use_text() else { panic!("no edit") };
        assert_eq!(chosen.beta, 0.2);
    }
}
