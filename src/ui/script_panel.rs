//! The script editor: the clip's text beside the timeline, one document in two views. Each
//! keystroke re-parses the text; a valid text that differs from the clip is applied as one
//! edit (undoable like any other), an invalid one shows its errors at line and column and is
//! kept as typed. When the clip changes elsewhere (the timeline), the text is rewritten, unless
//! the user is in the middle of an invalid edit, which is never thrown away.

use eframe::egui;

use crate::clip::{Clip, EditCommand, parse_clip, write_clip};
use crate::diagnostics::SourceError;

/// The script editor's state.
#[derive(Debug, Default)]
pub struct ScriptPanel {
    text: String,
    errors: Vec<SourceError>,
    synced_revision: Option<u64>,
    /// Gesture key of typing (consecutive keystrokes merge into one undo step per pause).
    typing_gesture: u64,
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

    /// Brings the text in line with the clip after an edit made elsewhere.
    pub fn sync(&mut self, clip: &Clip, revision: u64) {
        if self.synced_revision == Some(revision) {
            return;
        }
        if self.errors.is_empty() {
            self.text = write_clip(clip);
        }
        self.synced_revision = Some(revision);
    }

    /// Replaces the text as if typed (for tests and scripts); returns the edit to apply.
    pub fn set_text(&mut self, text: &str, clip: &Clip) -> Option<EditCommand> {
        self.text = text.to_string();
        self.reparse(clip)
    }

    /// Throws away an invalid edit and shows the clip again.
    pub fn revert(&mut self, clip: &Clip) {
        self.errors.clear();
        self.text = write_clip(clip);
    }

    fn reparse(&mut self, clip: &Clip) -> Option<EditCommand> {
        match parse_clip(&self.text) {
            Ok(parsed) => {
                self.errors.clear();
                (parsed.clip != *clip).then(|| EditCommand::ReplaceClip(Box::new(parsed.clip)))
            }
            Err(errors) => {
                self.errors = errors;
                None
            }
        }
    }

    /// Draws the editor; returns the edit to apply (a gesture key when typing continues). With
    /// `on_editor_colour` the panel is drawn over a window already cleared to the text area's
    /// colour (`extreme_bg_color`): only the header gets the panel's colour, and the text area
    /// paints no background of its own.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        clip: &Clip,
        revision: u64,
        on_editor_colour: bool,
    ) -> Option<(EditCommand, u64)> {
        self.sync(clip, revision);
        let mut command = None;
        let header_background = ui.painter().add(egui::Shape::Noop);
        ui.horizontal(|ui| {
            if self.errors.is_empty() {
                ui.label("Script");
            } else {
                ui.colored_label(
                    ui.visuals().error_fg_color,
                    format!("Script: {} error(s), not applied", self.errors.len()),
                );
                if ui.button("Revert").on_hover_text("Throw away the invalid text and show the clip").clicked() {
                    self.revert(clip);
                }
            }
        });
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
        egui::ScrollArea::vertical().id_salt("script scroll").auto_shrink([false, false]).show(ui, |ui| {
            let editor = egui::TextEdit::multiline(&mut self.text)
                .code_editor()
                .desired_width(f32::INFINITY)
                .desired_rows(30)
                .background_color(text_background);
            let response = ui.add(editor);
            response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::MultilineTextInput, true, "Clip script"));
            if response.changed()
                && let Some(c) = self.reparse(clip)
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
        let Some(EditCommand::ReplaceClip(new)) = panel.set_text(&changed, &clip) else { panic!("no edit") };
        assert_eq!(new.fps, 30.0);
        let broken = panel.text().replace("fps = 30.0", "fps = \"fast\"");
        assert!(panel.set_text(&broken, &clip).is_none());
        assert_eq!(panel.errors().len(), 1);
        assert!(panel.errors()[0].line > 1);
        // An edit elsewhere does not throw the invalid text away.
        panel.sync(&clip, 1);
        assert_eq!(panel.text(), broken);
        panel.revert(&clip);
        assert!(panel.errors().is_empty());
        assert_eq!(panel.text(), write_clip(&clip));
    }
}
