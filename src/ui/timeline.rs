//! The multi-track timeline: a ruler with the playhead and the selected frame range, the audio
//! waveform, phonemes (coloured by viseme), emotion episodes (reaction-curve envelopes coloured
//! and named by their emotion, as tall as they are intense, dimmed where another episode
//! covers them, with handles), the result (the emotion on the face at each frame and the
//! episode that shapes it), affect keys, blinks and FAP curves of the final frames. It draws from plain inputs and returns [`TimelineAction`]s; the app turns edits into
//! [`EditCommand`]s on the document, so every timeline edit is undoable.
//!
//! Mouse: click or drag in the ruler to scrub, shift-drag to select a frame range; drag an
//! episode's body to move it, its edges and knees to change start, onset, decay and end; drag a
//! phoneme boundary; double-click an empty spot to add an episode, a key or a blink. Scroll
//! pans, Ctrl+scroll zooms. Times snap to frames (hold Alt to place freely).

use eframe::egui::{self, Align2, FontId, Pos2, Rect, Sense, Stroke, StrokeKind, Vec2};

use super::theme;
use crate::audio::Peaks;
use crate::clip::layers::{Key, KeyRef, Layer, same_time};
use crate::clip::model::AffectKey;
use crate::clip::{Clip, EditCommand, EmotionSpec, Episode, PhonemeSegment};
use crate::mpeg4::viseme::viseme_for;
use crate::mpeg4::{FapFrame, FapId};
use crate::synth::FrameEmotion;

/// Width of the row names left of the tracks.
pub const HEADER_WIDTH: f32 = 112.0;
/// Height of the time ruler, the top row.
pub const RULER_HEIGHT: f32 = 22.0;
const WAVE_HEIGHT: f32 = 44.0;
const PHONEME_HEIGHT: f32 = 30.0;
const LANE_HEIGHT: f32 = 30.0;
const RESULT_HEIGHT: f32 = 22.0;
const AFFECT_HEIGHT: f32 = 24.0;
const BLINK_HEIGHT: f32 = 22.0;
const CURVE_HEIGHT: f32 = 84.0;
const HANDLE_PX: f32 = 5.0;

/// What is selected in the timeline (and shown in the inspector).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Selection {
    /// Nothing.
    #[default]
    None,
    /// An emotion episode, by index.
    Episode(usize),
    /// A phoneme segment, by index.
    Phoneme(usize),
    /// An affect key, by index.
    AffectKey(usize),
    /// A hand-placed blink, by index into `extra_blinks_secs`.
    ExtraBlink(usize),
    /// An automatic blink, by its time in milliseconds.
    AutoBlink(u64),
    /// Keys of the active channel layer ([`CurveEditor::selected`]).
    Keys,
}

/// Which part of an episode a drag holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EpisodePart {
    /// The whole block.
    Body,
    /// The start edge (the end stays).
    Start,
    /// The knee where the onset ends.
    Onset,
    /// The knee where the decay begins.
    Decay,
    /// The end edge.
    End,
}

#[derive(Clone, Debug)]
enum Drag {
    Scrub,
    Range {
        anchor_frame: u64,
    },
    Episode {
        index: usize,
        part: EpisodePart,
        grab_secs: f64,
        original: Episode,
    },
    Boundary {
        index: usize,
        original: Vec<PhonemeSegment>,
    },
    AffectKey {
        index: usize,
        grab_secs: f64,
        original: AffectKey,
    },
    RowHeight {
        row: ResizableRow,
        start_px: f32,
        origin_y: f32,
    },
    /// Keys of the active layer held: moved, or scaled with Ctrl.
    Keys {
        layer: usize,
        original: Layer,
        grabbed: KeyRef,
        grab: Pos2,
        scale: bool,
        selected: Vec<KeyRef>,
    },
    /// A Bezier handle held.
    Handle {
        layer: usize,
        original: Layer,
        curve: usize,
        key: usize,
        side: Side,
    },
    /// A box drawn to select keys, added to `before`.
    BoxSelect {
        origin: Pos2,
        now: Pos2,
        before: Vec<KeyRef>,
    },
}

/// Zoom, scroll and how phonemes are labelled, persisted between runs.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TimelineView {
    /// Horizontal zoom.
    pub px_per_sec: f32,
    /// Time at the left edge.
    pub scroll_secs: f64,
    /// What the phoneme track writes on each phoneme.
    #[serde(default)]
    pub phoneme_labels: PhonemeLabels,
    /// Height of the emotion row (drag its lower edge among the row names): lanes narrow to
    /// fit it, down to [`MIN_LANE_PX`], and then scroll (the wheel over the row's name).
    #[serde(default = "default_emotion_px")]
    pub emotion_px: f32,
    /// Height of the FAP curves row, resized the same way.
    #[serde(default = "default_curves_px")]
    pub curves_px: f32,
}

fn default_emotion_px() -> f32 {
    3.0 * LANE_HEIGHT
}

fn default_curves_px() -> f32 {
    CURVE_HEIGHT
}

/// The range a resizable row's height keeps to.
const ROW_PX: std::ops::RangeInclusive<f32> = 30.0..=600.0;

/// The timeline rows a drag of their lower edge resizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ResizableRow {
    Emotion,
    Curves,
}

impl Default for TimelineView {
    fn default() -> Self {
        TimelineView {
            px_per_sec: 120.0,
            scroll_secs: 0.0,
            phoneme_labels: PhonemeLabels::Phones,
            emotion_px: default_emotion_px(),
            curves_px: default_curves_px(),
        }
    }
}

/// Timeline state kept by the app.
#[derive(Debug)]
pub struct TimelineState {
    /// Zoom and scroll.
    pub view: TimelineView,
    /// The selected item.
    pub selection: Selection,
    /// The selected frame range `[first, end)`.
    pub range: Option<(u64, u64)>,
    /// FAPs plotted in the curve track.
    pub fap_curves: Vec<FapId>,
    /// The curve editor of that track: the active layer, its selected keys, the clipboard.
    pub curve_editor: CurveEditor,
    drag: Option<Drag>,
    gesture_counter: u64,
    /// How far the emotion lanes are scrolled (see [`LaneLayout`]).
    lane_scroll_px: f32,
}

impl Default for TimelineState {
    fn default() -> Self {
        TimelineState {
            view: TimelineView::default(),
            selection: Selection::None,
            range: None,
            fap_curves: ["open_jaw", "stretch_l_cornerlip", "raise_l_i_eyebrow"]
                .iter()
                .filter_map(|n| FapId::from_name(n))
                .collect(),
            curve_editor: CurveEditor::default(),
            drag: None,
            gesture_counter: 0,
            lane_scroll_px: 0.0,
        }
    }
}

/// What the timeline reads.
pub struct TimelineInput<'a> {
    /// The clip.
    pub clip: &'a Clip,
    /// Its phonemes in force.
    pub phonemes: &'a [PhonemeSegment],
    /// Waveform peaks of the audio.
    pub peaks: Option<&'a Peaks>,
    /// The synthesized frames.
    pub frames: &'a [FapFrame],
    /// The frames as synthesised without the channel layers (empty when the clip has none):
    /// drawn faint under the keyed curves.
    pub base_frames: &'a [FapFrame],
    /// Each frame's emotion and the episodes that make it (empty while a FAP file plays).
    pub emotions: &'a [FrameEmotion],
    /// Those frames in runs of one emotion and one leading episode ([`result_runs`], made once
    /// per revision, not per frame drawn).
    pub result_runs: &'a [ResultRun],
    /// Automatic blink times.
    pub blinks_secs: &'a [f32],
    /// Where the playhead is.
    pub playhead_secs: f64,
    /// Length of the clip.
    pub duration_secs: f64,
    /// Paint the tracks' background (`extreme_bg_color`); a window already cleared to that
    /// colour does not need it.
    pub paint_background: bool,
}

/// What the user did.
#[derive(Clone, Debug, PartialEq)]
pub enum TimelineAction {
    /// Move the playhead.
    Seek(f64),
    /// Change the clip; a gesture key merges the steps of one drag into one undo step.
    Edit(Box<EditCommand>, Option<crate::clip::Gesture>),
}

/// The seconds a timeline `width_px` wide shows at a zoom.
fn visible_secs(px_per_sec: f32, width_px: f32) -> f64 {
    f64::from((width_px - HEADER_WIDTH).max(50.0) / px_per_sec)
}

/// Time to x and back.
#[derive(Clone, Copy)]
struct Axis {
    left: f32,
    px_per_sec: f32,
    scroll_secs: f64,
}

impl Axis {
    fn x(&self, t: f64) -> f32 {
        self.left + ((t - self.scroll_secs) as f32) * self.px_per_sec
    }
    fn t(&self, x: f32) -> f64 {
        self.scroll_secs + f64::from((x - self.left) / self.px_per_sec)
    }
}

impl TimelineState {
    /// A timeline at a saved zoom and scroll.
    pub fn with_view(view: TimelineView) -> TimelineState {
        TimelineState { view, ..TimelineState::default() }
    }

    /// Zooms about time `t` by `factor`.
    pub fn zoom_about(&mut self, t: f64, factor: f32) {
        let old = self.view.px_per_sec;
        let new = (old * factor).clamp(8.0, 4000.0);
        // Keep t under the same x.
        self.view.scroll_secs = t - (t - self.view.scroll_secs) * f64::from(old / new);
        self.view.scroll_secs = self.view.scroll_secs.max(0.0);
        self.view.px_per_sec = new;
    }

    /// Fits `duration_secs` into `width_px`.
    pub fn fit(&mut self, duration_secs: f64, width_px: f32) {
        let usable = (width_px - HEADER_WIDTH - 16.0).max(50.0);
        self.view.px_per_sec = (usable / duration_secs.max(0.5) as f32).clamp(8.0, 4000.0);
        self.view.scroll_secs = 0.0;
    }

    /// Keeps the playhead visible while playing, never scrolling past the clip's end.
    pub fn follow(&mut self, t: f64, width_px: f32, duration_secs: f64) {
        let visible = visible_secs(self.view.px_per_sec, width_px);
        if t < self.view.scroll_secs || t > self.view.scroll_secs + visible * 0.95 {
            self.view.scroll_secs = (t - visible * 0.1).max(0.0);
        }
        self.keep_in_clip(duration_secs, width_px);
    }

    /// Scrolls back so that the view shows no empty time past the clip's end beyond a margin
    /// (the end sits at 95% of the width at most): a view of empty time shows nothing to click.
    pub fn keep_in_clip(&mut self, duration_secs: f64, width_px: f32) {
        let visible = visible_secs(self.view.px_per_sec, width_px);
        let last = (duration_secs - visible * 0.95).max(0.0);
        self.view.scroll_secs = self.view.scroll_secs.clamp(0.0, last);
    }

    /// Draws the timeline and returns what the user did.
    pub fn ui(&mut self, ui: &mut egui::Ui, input: &TimelineInput<'_>) -> Vec<TimelineAction> {
        let mut actions = Vec::new();
        let clip = input.clip;
        let fps = clip.fps;
        self.curve_editor.keep_active(clip);
        let (lane_of, lane_count) = lanes(clip);
        self.view.emotion_px = self.view.emotion_px.clamp(*ROW_PX.start(), *ROW_PX.end());
        self.view.curves_px = self.view.curves_px.clamp(*ROW_PX.start(), *ROW_PX.end());
        let layout = LaneLayout::new(lane_count, self.view.emotion_px, self.lane_scroll_px);
        self.lane_scroll_px = layout.scroll_px;
        let rows: [(&str, f32); 8] = [
            ("Time", RULER_HEIGHT),
            ("Audio", WAVE_HEIGHT),
            ("Phonemes", PHONEME_HEIGHT),
            ("Emotion", self.view.emotion_px),
            ("Result", RESULT_HEIGHT),
            ("Affect", AFFECT_HEIGHT),
            ("Blinks", BLINK_HEIGHT),
            ("FAP curves", self.view.curves_px),
        ];
        let total_height: f32 = rows.iter().map(|r| r.1).sum();
        let (rect, response) =
            ui.allocate_exact_size(Vec2::new(ui.available_width(), total_height), Sense::click_and_drag());
        self.keep_in_clip(input.duration_secs, rect.width());
        let painter = ui.painter_at(rect);
        let visuals = ui.visuals().clone();
        if input.paint_background {
            painter.rect_filled(rect, 0.0, visuals.extreme_bg_color);
        }
        let axis = Axis {
            left: rect.left() + HEADER_WIDTH,
            px_per_sec: self.view.px_per_sec,
            scroll_secs: self.view.scroll_secs,
        };
        let content = Rect::from_min_max(Pos2::new(axis.left, rect.top()), rect.max);
        let mut row_rects = Vec::new();
        let mut y = rect.top();
        for (name, h) in rows {
            let r = Rect::from_min_size(Pos2::new(rect.left(), y), Vec2::new(rect.width(), h));
            painter.line_segment([r.left_bottom(), r.right_bottom()], Stroke::new(1.0, visuals.faint_bg_color));
            let label_y = if h > 40.0 { r.top() + 10.0 } else { r.center().y };
            painter.text(
                Pos2::new(r.left() + 6.0, label_y),
                Align2::LEFT_CENTER,
                name,
                FontId::proportional(12.0),
                visuals.text_color(),
            );
            row_rects.push(Rect::from_min_max(Pos2::new(axis.left, r.top()), r.max));
            y += h;
        }
        let [ruler, wave, phon, emo, result, affect, blink, curves] =
            [0, 1, 2, 3, 4, 5, 6, 7].map(|i| row_rects.get(i).copied().unwrap_or(rect));
        let rows = Rows { rect, content, ruler, wave, phon, emo, result, affect, blink };
        let plot = self.curve_editor.plot(&self.fap_curves, (curves, rect.left()), axis, input);
        self.curve_editor.drawn = self.curve_editor.active(clip).map(|(_, l)| plot.key_points(l)).unwrap_or_default();
        self.paint(ui, &painter, &rows, axis, (&lane_of, lane_count, layout), (input, &plot));

        // Input.
        let (modifiers, scroll, zoom_delta) = ui.input(|i| (i.modifiers, i.smooth_scroll_delta, i.zoom_delta()));
        let snap = |t: f64| if modifiers.alt { t.max(0.0) } else { snap_secs(t.max(0.0), fps) };
        // The lower edges of the resizable rows, among the row names.
        let row_edge = |p: Pos2| -> Option<ResizableRow> {
            if p.x >= axis.left {
                return None;
            }
            let near = |y: f32| (p.y - y).abs() <= 4.0;
            if near(emo.bottom()) {
                Some(ResizableRow::Emotion)
            } else if near(curves.bottom()) {
                Some(ResizableRow::Curves)
            } else {
                None
            }
        };
        if response.hovered()
            && let Some(p) = response.hover_pos()
            && p.x < axis.left
            && emo.y_range().contains(p.y)
            && scroll.y != 0.0
        {
            self.lane_scroll_px = LaneLayout::new(lane_count, emo.height(), self.lane_scroll_px - scroll.y).scroll_px;
        } else if response.hovered()
            && let Some(p) = response.hover_pos()
            && p.x < axis.left
            && curves.y_range().contains(p.y)
            && scroll.y != 0.0
        {
            // The wheel over the curves row's names zooms its value axis.
            let zoom = self.curve_editor.value_zoom * (scroll.y * 0.005).exp();
            self.curve_editor.value_zoom = zoom.clamp(0.05, 50.0);
        } else if response.hovered()
            && let Some(p) = response.hover_pos()
        {
            if modifiers.ctrl || modifiers.command || zoom_delta != 1.0 {
                let factor = if zoom_delta != 1.0 { zoom_delta } else { (scroll.y * 0.005).exp() };
                if factor != 1.0 {
                    self.zoom_about(axis.t(p.x), factor);
                }
            } else if scroll != Vec2::ZERO {
                let d = if scroll.x != 0.0 { scroll.x } else { scroll.y };
                self.view.scroll_secs = (self.view.scroll_secs - f64::from(d / self.view.px_per_sec)).max(0.0);
            }
        }
        let geometry = Geometry { axis, ruler, phon, emo, affect, blink, lane_of: &lane_of, layout, fps };
        let active = self.curve_editor.active(clip);
        let selected_keys = self.curve_editor.selected.clone();
        let hit = |p: Pos2| -> Hit {
            if p.x >= axis.left && curves.contains(p) {
                return match curve_hit(&plot, active.map(|(_, l)| l), &selected_keys, p) {
                    Some(CurveHit::Key { curve, key }) => Hit::CurveKey(curve, key),
                    Some(CurveHit::Handle { curve, key, side }) => Hit::CurveHandle(curve, key, side),
                    None => Hit::Empty(Row::Curves, axis.t(p.x)),
                };
            }
            hit_at(&geometry, input, p)
        };
        let key_ref = |curve: usize, key: usize| -> Option<KeyRef> {
            let c = active?.1.curves.get(curve)?;
            Some(KeyRef { channel: c.channel.clone(), time_secs: c.keys.get(key)?.time_secs })
        };

        if let Some(p) = response.hover_pos()
            && result.contains(p)
            && let Some(f) = input.emotions.get((axis.t(p.x) * fps).floor().max(0.0) as usize)
        {
            let frame = (axis.t(p.x) * fps).floor().max(0.0) as u64;
            let text = frame_summary(frame, f, clip);
            response.clone().on_hover_text_at_pointer(text);
        }
        if let Some(p) = response.hover_pos()
            && (row_edge(p).is_some() || matches!(self.drag, Some(Drag::RowHeight { .. })))
        {
            ui.ctx().set_cursor_icon(egui::CursorIcon::ResizeVertical);
        }
        if let Some(p) = response.hover_pos() {
            let cursor = match hit(p) {
                Hit::Episode(_, EpisodePart::Body) | Hit::AffectKey(_) | Hit::CurveKey(..) => {
                    Some(egui::CursorIcon::Grab)
                }
                Hit::CurveHandle(..) => Some(egui::CursorIcon::Crosshair),
                Hit::Episode(..) | Hit::Boundary(_) => Some(egui::CursorIcon::ResizeHorizontal),
                _ => None,
            };
            if let Some(c) = cursor {
                ui.ctx().set_cursor_icon(c);
            }
        }

        if response.drag_started()
            && let Some(p) = response.interact_pointer_pos()
        {
            let t = axis.t(p.x);
            let origin = ui.input(|i| i.pointer.press_origin()).unwrap_or(p);
            let edge = row_edge(origin).map(|row| Drag::RowHeight {
                row,
                start_px: if row == ResizableRow::Emotion { self.view.emotion_px } else { self.view.curves_px },
                origin_y: origin.y,
            });
            self.drag = edge.or_else(|| match hit(origin) {
                Hit::Ruler if modifiers.shift => {
                    // From where the button went down, not where the drag was recognised.
                    let origin = ui.input(|i| i.pointer.press_origin()).unwrap_or(p);
                    let f = (snap(axis.t(origin.x)) * fps).round() as u64;
                    self.range = Some((f, f + 1));
                    Some(Drag::Range { anchor_frame: f })
                }
                Hit::Episode(index, part) => {
                    self.selection = Selection::Episode(index);
                    clip.episodes.get(index).map(|e| Drag::Episode { index, part, grab_secs: t, original: e.clone() })
                }
                Hit::Boundary(index) => Some(Drag::Boundary { index, original: input.phonemes.to_vec() }),
                Hit::AffectKey(index) => {
                    self.selection = Selection::AffectKey(index);
                    clip.character.keys.get(index).map(|k| Drag::AffectKey { index, grab_secs: t, original: k.clone() })
                }
                Hit::CurveKey(curve, key) => {
                    let (layer, original) = active?;
                    let grabbed = key_ref(curve, key)?;
                    let editor = &mut self.curve_editor;
                    if self.selection != Selection::Keys {
                        editor.selected.clear();
                    }
                    if !editor.is_selected(&grabbed.channel, grabbed.time_secs) {
                        if !modifiers.shift {
                            editor.selected.clear();
                        }
                        editor.selected.push(grabbed.clone());
                    }
                    editor.channel = Some(grabbed.channel.clone());
                    self.selection = Selection::Keys;
                    let scale = modifiers.ctrl || modifiers.command;
                    let selected = editor.selected.clone();
                    Some(Drag::Keys { layer, original: original.clone(), grabbed, grab: origin, scale, selected })
                }
                Hit::CurveHandle(curve, key, side) => {
                    let (layer, original) = active?;
                    Some(Drag::Handle { layer, original: original.clone(), curve, key, side })
                }
                Hit::Empty(Row::Curves, _) if active.is_some() => {
                    let before = if modifiers.shift && self.selection == Selection::Keys {
                        self.curve_editor.selected.clone()
                    } else {
                        Vec::new()
                    };
                    Some(Drag::BoxSelect { origin, now: p, before })
                }
                _ => Some(Drag::Scrub),
            });
            if matches!(
                self.drag,
                Some(
                    Drag::Episode { .. }
                        | Drag::Boundary { .. }
                        | Drag::AffectKey { .. }
                        | Drag::Keys { .. }
                        | Drag::Handle { .. }
                )
            ) {
                self.gesture_counter += 1;
            }
            if matches!(self.drag, Some(Drag::Keys { .. } | Drag::Handle { .. })) {
                self.curve_editor.freeze(Some(&plot));
            }
        }
        if let (Some(drag), Some(p)) = (self.drag.clone(), response.interact_pointer_pos()) {
            let t = axis.t(p.x);
            let gesture = Some(crate::clip::Gesture::TimelineDrag(self.gesture_counter));
            match drag {
                Drag::Scrub => actions.push(TimelineAction::Seek(snap(t))),
                Drag::RowHeight { row, start_px, origin_y } => {
                    let px = (start_px + p.y - origin_y).clamp(*ROW_PX.start(), *ROW_PX.end());
                    match row {
                        ResizableRow::Emotion => self.view.emotion_px = px,
                        ResizableRow::Curves => self.view.curves_px = px,
                    }
                }
                Drag::Range { anchor_frame } => {
                    let f = (snap(t) * fps).round().max(0.0) as u64;
                    self.range = Some((anchor_frame.min(f), anchor_frame.max(f).max(anchor_frame.min(f) + 1)));
                }
                Drag::Episode { index, part, grab_secs, original } => {
                    let moved = drag_episode(&original, part, snap(grab_secs), snap(t), fps);
                    if clip.episodes.get(index) != Some(&moved) {
                        actions.push(TimelineAction::Edit(
                            Box::new(EditCommand::ReplaceEpisode { index, episode: moved }),
                            gesture,
                        ));
                    }
                }
                Drag::Boundary { index, original } => {
                    let moved = move_boundary(&original, index, snap(t));
                    if moved.as_slice() != input.phonemes {
                        let track = edited_track(&clip.phonemes, moved);
                        actions.push(TimelineAction::Edit(Box::new(EditCommand::SetPhonemes(track)), gesture));
                    }
                }
                Drag::Keys { layer, original, grabbed, grab, scale, selected } => {
                    let moved = self.curve_editor.moved(
                        &plot,
                        &original,
                        (&selected, &grabbed),
                        (axis.t(grab.x), t),
                        (grab.y, p.y),
                        scale,
                        snap,
                        input.duration_secs,
                    );
                    if let Some((moved, now)) = moved {
                        self.curve_editor.selected = now;
                        push_layer(&mut actions, clip, layer, moved, gesture);
                    }
                }
                Drag::Handle { layer, original, curve, key, side } => {
                    if let Some(moved) = with_handle(&plot, &original, curve, key, side, p) {
                        push_layer(&mut actions, clip, layer, moved, gesture);
                    }
                }
                Drag::BoxSelect { origin, before, .. } => {
                    if let Some((_, layer)) = active {
                        self.curve_editor.box_select(&plot, layer, Rect::from_two_pos(origin, p), &before);
                        self.selection = Selection::Keys;
                    }
                    self.drag = Some(Drag::BoxSelect { origin, now: p, before });
                }
                Drag::AffectKey { index, grab_secs, original } => {
                    let mut character = clip.character.clone();
                    if let Some(k) = character.keys.get_mut(index) {
                        k.time_secs = snap(original.time_secs + t - grab_secs).max(0.0);
                        if *k != clip.character.keys[index] {
                            character.keys.sort_by(|a, b| a.time_secs.total_cmp(&b.time_secs));
                            actions.push(TimelineAction::Edit(Box::new(EditCommand::SetCharacter(character)), gesture));
                        }
                    }
                }
            }
        }
        if response.drag_stopped() {
            self.drag = None;
            self.curve_editor.freeze(None);
        }
        if response.clicked()
            && let Some(p) = response.interact_pointer_pos()
        {
            let t = axis.t(p.x);
            match hit(p) {
                Hit::Ruler if !modifiers.shift => {
                    self.range = None;
                    actions.push(TimelineAction::Seek(snap(t)));
                }
                Hit::Episode(i, _) => self.selection = Selection::Episode(i),
                Hit::Phoneme(i) => self.selection = Selection::Phoneme(i),
                Hit::AffectKey(i) => self.selection = Selection::AffectKey(i),
                Hit::ExtraBlink(i) => self.selection = Selection::ExtraBlink(i),
                Hit::AutoBlink(b) => self.selection = Selection::AutoBlink((b * 1000.0).round() as u64),
                Hit::CurveKey(curve, key) => {
                    if let Some(r) = key_ref(curve, key) {
                        let editor = &mut self.curve_editor;
                        if self.selection != Selection::Keys || !modifiers.shift {
                            editor.selected.clear();
                        }
                        if editor.is_selected(&r.channel, r.time_secs) {
                            editor
                                .selected
                                .retain(|s| !(s.channel == r.channel && same_time(s.time_secs, r.time_secs)));
                        } else {
                            editor.channel = Some(r.channel.clone());
                            editor.selected.push(r);
                        }
                        self.selection = Selection::Keys;
                    }
                }
                Hit::Empty(..) | Hit::Boundary(_) => {
                    self.curve_editor.selected.clear();
                    self.selection = Selection::None;
                    actions.push(TimelineAction::Seek(snap(t)));
                }
                _ => {}
            }
        }
        if response.double_clicked()
            && let Some(p) = response.interact_pointer_pos()
            && let Hit::Empty(row, t) = hit(p)
        {
            let t = snap(t);
            match row {
                Row::Emotion => {
                    let episode = Episode::at(EmotionSpec::Named("joy".into()), t, 0.3, 1.0, 0.5);
                    actions.push(TimelineAction::Edit(
                        Box::new(EditCommand::AddEpisode { index: clip.episodes.len(), episode }),
                        None,
                    ));
                    self.selection = Selection::Episode(clip.episodes.len());
                }
                Row::Affect => {
                    let mut character = clip.character.clone();
                    character.keys.push(AffectKey {
                        time_secs: t,
                        personality: None,
                        mood: Some(clip.character.mood.clone()),
                        environment: None,
                    });
                    character.keys.sort_by(|a, b| a.time_secs.total_cmp(&b.time_secs));
                    actions.push(TimelineAction::Edit(Box::new(EditCommand::SetCharacter(character)), None));
                }
                Row::Blinks => {
                    let mut nv = clip.nonverbal.clone();
                    nv.extra_blinks_secs.push(t);
                    nv.extra_blinks_secs.sort_by(f64::total_cmp);
                    actions.push(TimelineAction::Edit(Box::new(EditCommand::SetNonVerbal(nv)), None));
                }
                Row::Curves => {
                    let channel = self.curve_editor.target_channel(&plot);
                    if let Some(s) = channel.and_then(|c| plot.shown.iter().find(|s| s.channel == c)) {
                        let key = Key::new(t.min(input.duration_secs), plot.value(s, p.y));
                        let layers = self.curve_editor.with_key(clip, &s.channel, key);
                        actions.push(TimelineAction::Edit(Box::new(EditCommand::SetLayers(layers)), None));
                        self.selection = Selection::Keys;
                    }
                }
                Row::Phonemes | Row::Other => {}
            }
        }
        // Accessibility: the timeline announces itself and the playhead.
        response.widget_info(|| {
            egui::WidgetInfo::labeled(egui::Role::Canvas, true, format!("Timeline at {:.2} s", input.playhead_secs))
        });
        actions
    }
}

/// Puts a changed layer in place of layer `index` as an edit of one gesture.
fn push_layer(
    actions: &mut Vec<TimelineAction>,
    clip: &Clip,
    index: usize,
    layer: Layer,
    gesture: Option<crate::clip::Gesture>,
) {
    if clip.layers.get(index).is_some_and(|l| *l != layer) {
        let mut layers = clip.layers.clone();
        layers[index] = layer;
        actions.push(TimelineAction::Edit(Box::new(EditCommand::SetLayers(layers)), gesture));
    }
}

mod curves;
mod hit;
mod layout;
mod paint;
pub use curves::{CurveEditor, Side};
use curves::{CurveHit, curve_hit, with_handle};
use hit::{Geometry, Hit, Row, hit_at};
pub use layout::{
    LaneLayout, MIN_LANE_PX, PhonemeLabels, ResultRun, covered_runs, drag_episode, edited_track, envelope_height,
    episode_knees, episode_title, frame_summary, inline_track, move_boundary, result_runs, snap_secs,
};
use layout::{lanes, run_label};
use paint::Rows;

#[cfg(test)]
mod tests;
