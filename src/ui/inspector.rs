//! The inspector: edits whatever the timeline selected. For an episode: the four axis sliders
//! labelled with their families and the Table 1 name of the current value, the Plutchik wheel,
//! the live derived name, intensity, onset/sustain/decay and the curve shape. For a frame range:
//! set the emotion there (the paper's per-frame authoring). For an affect key or the character:
//! the affective pattern editor, with the warp curves drawn and the points of a custom curve
//! draggable (kept monotonic). For a phoneme: symbol, times, split, delete. Otherwise the clip's
//! settings. Every change is returned as an [`EditCommand`]; drags become one undo step.

use eframe::egui::{self, Pos2, Sense, Stroke, Vec2};

use super::timeline::{Selection, edited_track};
use super::{theme, wheel};
use crate::clip::layers::{Interp, KeyRef};
use crate::clip::model::{AffectKey, BlendRule, Character, DerivedBlend};
use crate::clip::{Clip, EditCommand, EmotionSpec, Episode, PhonemeSegment};
use crate::emotion::names::table1_name;
use crate::emotion::{AffectLayer, Axis, AxisWarp, Band, CurveShape, EmotionVector, EpisodeMode, name_of, parse_name};
use crate::mpeg4::viseme::viseme_for;

/// What the inspector asks for.
#[derive(Clone, Debug, PartialEq)]
pub enum InspectorAction {
    /// Change the clip (with a gesture key for drags).
    Edit(Box<EditCommand>, Option<crate::clip::Gesture>),
    /// Select something else.
    Select(Selection),
    /// Clear the frame range.
    ClearRange,
    /// Select these keys of the active layer (a key whose time was typed has a new name).
    SelectKeys(Vec<KeyRef>),
}

/// Inspector state between frames.
#[derive(Debug, Default)]
pub struct InspectorState {
    name_text: String,
    name_error: Option<String>,
    name_for: Option<usize>,
    /// The emotion the range tool paints.
    pub range_emotion: Option<EmotionSpec>,
    /// The jaw's and the lips' shares the range tool sets, and the range they were read for.
    range_articulation: Option<((u64, u64), f64, f64)>,
}

/// What the inspector reads.
pub struct InspectorInput<'a> {
    /// The clip.
    pub clip: &'a Clip,
    /// Phonemes in force.
    pub phonemes: &'a [PhonemeSegment],
    /// The selection.
    pub selection: Selection,
    /// The selected frame range.
    pub range: Option<(u64, u64)>,
    /// The playhead.
    pub playhead_secs: f64,
    /// Each frame's emotion on the face and what it is made of (the Result track's).
    pub emotions: &'a [crate::synth::FrameEmotion],
    /// The curve editor's active layer and its selected keys.
    pub keys: (Option<&'a str>, &'a [KeyRef]),
    /// Length of the clip.
    pub duration_secs: f64,
    /// The layers' channels the face on screen does not move ("layer 'NAME': CHANNEL").
    pub unmoved: &'a [String],
}

fn axis_label(axis: Axis) -> String {
    format!("{} {} / {}", axis.letter(), axis.family(true).name(), axis.family(false).name())
}

/// The Table 1 word for one axis value ("serenity", "joy", "ecstasy"; "-" when absent).
pub fn axis_value_name(axis: Axis, value: f64) -> &'static str {
    match Band::of(value.abs() as f32) {
        Some(band) => table1_name(axis.family(value >= 0.0), band),
        None => "-",
    }
}

/// A slider that never changes a value the user did not touch (egui's default clamps and
/// rounds to the shown decimals on every frame: a silent edit of a value read from the file).
/// A click on the rail places the value there; a drag moves it by the pointer's travel, scaled
/// to the range (the whole range over [`DRAG_SPAN_PX`], whatever the rail's width: a 72 px rail
/// would move 1.3 units for 24 px), and Shift moves it a tenth as fast. The value box beside it
/// takes a typed value.
fn slider(
    ui: &mut egui::Ui,
    value: &mut f64,
    range: std::ops::RangeInclusive<f64>,
    text: impl Into<egui::WidgetText>,
) -> egui::Response {
    let before = *value;
    let (lo, hi) = (*range.start(), *range.end());
    let response = ui.add(egui::Slider::new(value, range).clamping(egui::SliderClamping::Edits).text(text));
    // The value and the pointer's x where the button went down, whether Shift was held then
    // (a drag stays fine or not as it started, to the release frame, even if Shift is let go
    // first), and whether the pointer has moved far enough to be a drag.
    let id = response.id.with("drag start");
    let started = ui.data(|d| d.get_temp::<(f64, f32, bool, bool)>(id));
    let (shift, released) = ui.input(|i| (i.modifiers.shift_only(), i.pointer.any_released()));
    let origin = ui.input(|i| i.pointer.press_origin()).map(|p| p.x);
    match (started.or(origin.map(|x| (before, x, shift, false))), response.interact_pointer_pos()) {
        (Some((start, origin_x, fine, moved)), Some(at)) => {
            let moved = moved || (at.x - origin_x).abs() > CLICK_SLOP_PX;
            if moved {
                let per_px = (hi - lo) / DRAG_SPAN_PX * if fine { FINE } else { 1.0 };
                *value = (start + f64::from(at.x - origin_x) * per_px).clamp(lo, hi);
            } else if !released {
                // Held still: nothing yet; a release here is a click, which places the value.
                *value = start;
            }
            ui.data_mut(|d| d.insert_temp(id, (start, origin_x, fine, moved)));
        }
        _ => ui.data_mut(|d| d.remove::<(f64, f32, bool, bool)>(id)),
    }
    response
}

/// How far the pointer may move between press and release for a click (which places the value
/// under it) rather than a drag.
const CLICK_SLOP_PX: f32 = 3.0;

/// The pointer's travel that drags a slider across its whole range (so an axis of [-2, 2]
/// moves 0.01 a pixel).
const DRAG_SPAN_PX: f64 = 400.0;

/// What the face shows at the episode's peak, when the character's personality, mood or
/// environment make it something other than the episode's emotion: the warp in words and its
/// share of what shows.
fn on_the_face_ui(ui: &mut egui::Ui, input: &InspectorInput<'_>, index: usize, e: &Episode) {
    let fps = input.clip.fps;
    let Some((start, sustain)) = e.start_and_sustain(fps) else { return };
    let peak_secs = start + e.onset_secs + 0.5 * sustain;
    let Some(f) = input.emotions.get((peak_secs * fps).floor().max(0.0) as usize) else { return };
    if f.lead() != Some(index) {
        return;
    }
    let Some(why) = f.warp_words() else { return };
    ui.separator();
    ui.label(format!("On the face at its peak: {}", name_of(f.emotion)));
    ui.label(why);
    ui.label(format!("The character's share of it: {:.0}%", f.warp_share() * 100.0))
        .on_hover_text("How far the character's personality, mood and environment move the authored emotion, against the emotion shown");
}

/// A layer with more channels than this lists them folded in the clip panel.
const FOLDED_CHANNELS: usize = 8;

/// Width of the column of Table 1 names beside the axis sliders.
const NAME_COLUMN_PX: f32 = 64.0;

/// How much slower a slider moves with Shift held.
const FINE: f64 = 0.1;

/// Sliders for a vector of H; returns the new value when one moved.
fn axes_ui(ui: &mut egui::Ui, axes: [f64; 4], gamma: f64) -> Option<[f64; 4]> {
    let mut out = axes;
    let mut changed = false;
    egui::Grid::new("axes").num_columns(3).show(ui, |ui| {
        // Rails a little shorter than elsewhere: the three columns fit the inspector's width.
        ui.spacing_mut().slider_width = 72.0;
        // A value box wide enough for "-2.00", so a sign does not widen it either.
        ui.spacing_mut().interact_size.x = 52.0;
        for (i, axis) in Axis::ALL.into_iter().enumerate() {
            let label = ui.label(axis_label(axis));
            changed |= slider(ui, &mut out[i], -gamma..=gamma, "").labelled_by(label.id).changed();
            // The Table 1 name in a column of its own width, so that a long name ("apprehension")
            // does not widen the inspector.
            let name = axis_value_name(axis, out[i]);
            ui.add_sized([NAME_COLUMN_PX, ui.spacing().interact_size.y], egui::Label::new(name).truncate());
            ui.end_row();
        }
    });
    changed.then_some(out)
}

fn emotion_name(axes: [f64; 4]) -> String {
    name_of(EmotionVector(axes.map(|a| a as f32))).to_string()
}

impl InspectorState {
    /// Draws the inspector for the selection.
    pub fn ui(&mut self, ui: &mut egui::Ui, input: &InspectorInput<'_>) -> Vec<InspectorAction> {
        let mut actions = Vec::new();
        egui::ScrollArea::vertical().auto_shrink([false, false]).show(ui, |ui| {
            if let Some(range) = input.range {
                ui.push_id("range", |ui| self.range_ui(ui, input, range, &mut actions));
                ui.separator();
            }
            match input.selection {
                Selection::Episode(i) => match input.clip.episodes.get(i) {
                    Some(e) => {
                        ui.push_id("episode", |ui| self.episode_ui(ui, input.clip, i, e, &mut actions));
                        on_the_face_ui(ui, input, i, e);
                    }
                    None => clip_ui(ui, input, &mut actions),
                },
                Selection::Phoneme(i) => match input.phonemes.get(i) {
                    Some(p) => phoneme_ui(ui, input, i, p, &mut actions),
                    None => clip_ui(ui, input, &mut actions),
                },
                Selection::AffectKey(i) => match input.clip.character.keys.get(i) {
                    Some(k) => affect_key_ui(ui, input.clip, i, k, &mut actions),
                    None => clip_ui(ui, input, &mut actions),
                },
                Selection::ExtraBlink(i) => {
                    ui.heading("Blink");
                    if let Some(t) = input.clip.nonverbal.extra_blinks_secs.get(i) {
                        ui.label(format!("Placed by hand at {t:.2} s"));
                    }
                    if ui.button("Delete blink").clicked() {
                        let mut nv = input.clip.nonverbal.clone();
                        if i < nv.extra_blinks_secs.len() {
                            nv.extra_blinks_secs.remove(i);
                        }
                        actions.push(InspectorAction::Edit(Box::new(EditCommand::SetNonVerbal(nv)), None));
                        actions.push(InspectorAction::Select(Selection::None));
                    }
                }
                Selection::AutoBlink(ms) => {
                    ui.heading("Blink");
                    let t = ms as f64 / 1000.0;
                    ui.label(format!("Automatic, at {t:.2} s (from the clip's seed)"));
                    if ui.button("Remove blink").clicked() {
                        let mut nv = input.clip.nonverbal.clone();
                        nv.removed_blinks_secs.push(t);
                        actions.push(InspectorAction::Edit(Box::new(EditCommand::SetNonVerbal(nv)), None));
                        actions.push(InspectorAction::Select(Selection::None));
                    }
                }
                Selection::Keys => {
                    if !keys_ui(ui, input, &mut actions) {
                        clip_ui(ui, input, &mut actions);
                    }
                }
                Selection::None => clip_ui(ui, input, &mut actions),
            }
        });
        actions
    }

    fn range_ui(
        &mut self,
        ui: &mut egui::Ui,
        input: &InspectorInput<'_>,
        (a, b): (u64, u64),
        actions: &mut Vec<InspectorAction>,
    ) {
        let fps = input.clip.fps;
        ui.heading(format!("Frames {a}..{b}"));
        ui.label(format!("{:.2} s to {:.2} s", a as f64 / fps, b as f64 / fps));
        let gamma = input.clip.gamma;
        let mut spec = self.range_emotion.clone().unwrap_or_else(|| EmotionSpec::Named("joy".into()));
        let axes = spec.axes().unwrap_or([0.0; 4]);
        if let Some(v) = axes_ui(ui, axes, gamma) {
            spec = EmotionSpec::Vector(v);
        }
        let r = wheel::wheel_ui(ui, axes, gamma, 150.0);
        if let Some(picked) = wheel::picked(ui, &r) {
            spec = picked;
        }
        let axes = spec.axes().unwrap_or([0.0; 4]);
        self.range_emotion = Some(spec.clone());
        ui.label(format!("Emotion: {}", emotion_name(axes)));
        ui.horizontal(|ui| {
            // The existing episode on exactly this range is refined, not duplicated.
            let existing = input.clip.episodes.iter().position(|e| e.frames == Some([a, b]));
            let label = if existing.is_some() { "Refine emotion on range" } else { "Set emotion on range" };
            if ui.button(label).clicked() {
                let span = (b - a) as f64 / fps;
                let ramp = (span / 4.0).min(0.3);
                let episode = Episode {
                    label: None,
                    emotion: spec,
                    intensity: 1.0,
                    start_secs: None,
                    frames: Some([a, b]),
                    onset_secs: ramp,
                    sustain_secs: None,
                    decay_secs: ramp,
                    shape: CurveShape::default(),
                    // Per-frame authoring: what is set on the range is what the range shows.
                    mode: EpisodeMode::Override,
                };
                let (command, index) = match existing {
                    Some(index) => (EditCommand::ReplaceEpisode { index, episode }, index),
                    None => {
                        let index = input.clip.episodes.len();
                        (EditCommand::AddEpisode { index, episode }, index)
                    }
                };
                actions.push(InspectorAction::Edit(Box::new(command), None));
                actions.push(InspectorAction::Select(Selection::Episode(index)));
            }
            if ui.button("Clear range").clicked() {
                actions.push(InspectorAction::ClearRange);
            }
        });
        self.range_articulation_ui(ui, input, (a, b), actions);
    }

    /// The articulation of the selected range (JALI's jaw and lips axes for a whispered line,
    /// a shouted word): two shares, read from the clip at the range's start, and a button that
    /// keys them over the range with a short ease on each side.
    fn range_articulation_ui(
        &mut self,
        ui: &mut egui::Ui,
        input: &InspectorInput<'_>,
        (a, b): (u64, u64),
        actions: &mut Vec<InspectorAction>,
    ) {
        let clip = input.clip;
        let fps = clip.fps;
        let (start, end) = (a as f64 / fps, b as f64 / fps);
        let (mut jaw, mut lips) = match self.range_articulation {
            Some((range, jaw, lips)) if range == (a, b) => (jaw, lips),
            _ => {
                let now = crate::synth::layers::CompiledArticulation::new(&clip.articulation).at(start as f32);
                now.map_or((1.0, 1.0), |(j, l)| (f64::from(j), f64::from(l)))
            }
        };
        ui.separator();
        ui.label("Articulation on the range");
        let max = crate::clip::layers::Articulation::MAX;
        slider(ui, &mut jaw, 0.0..=max, "range jaw")
            .on_hover_text("The jaw's share of the visemes here: below 1 softer (a whisper), above 1 wider");
        slider(ui, &mut lips, 0.0..=max, "range lips").on_hover_text("The lips' share of the visemes here");
        self.range_articulation = Some(((a, b), jaw, lips));
        if ui.button("Set articulation on range").clicked() {
            let ramp = ((end - start) / 4.0).min(0.1);
            let articulation = crate::synth::layers::articulation_over_range(
                &clip.articulation,
                (start, end),
                (jaw, lips),
                ramp,
                input.duration_secs,
            );
            actions.push(InspectorAction::Edit(Box::new(EditCommand::SetArticulation(articulation)), None));
        }
    }

    fn episode_ui(
        &mut self,
        ui: &mut egui::Ui,
        clip: &Clip,
        index: usize,
        e: &Episode,
        actions: &mut Vec<InspectorAction>,
    ) {
        let gesture = Some(crate::clip::Gesture::EpisodeFields(index));
        let mut edited = e.clone();
        let gamma = clip.gamma;
        ui.heading(format!("Episode {}", index + 1));
        let axes = e.emotion.axes().unwrap_or([0.0; 4]);
        let felt = axes.map(|a| a * e.intensity);
        ui.label(
            egui::RichText::new(emotion_name(felt))
                .size(18.0)
                .color(theme::text_colour(theme::emotion_colour(felt), ui.visuals())),
        );
        let mut label = e.label.clone().unwrap_or_default();
        ui.horizontal(|ui| {
            let l = ui.label("Label");
            if ui.text_edit_singleline(&mut label).labelled_by(l.id).changed() {
                edited.label = (!label.is_empty()).then_some(label);
            }
        });
        // The emotion by name ("love", "terror", "joy with a hint of fear").
        if self.name_for != Some(index) {
            self.name_text = match &e.emotion {
                EmotionSpec::Named(n) => n.clone(),
                EmotionSpec::Vector(_) => String::new(),
            };
            self.name_error = None;
            self.name_for = Some(index);
        }
        ui.horizontal(|ui| {
            let l = ui.label("Name");
            let r =
                ui.add(egui::TextEdit::singleline(&mut self.name_text).hint_text(emotion_name(axes))).labelled_by(l.id);
            if r.lost_focus() || (r.changed() && parse_name(&self.name_text).is_ok()) {
                match parse_name(&self.name_text) {
                    Ok(_) => {
                        edited.emotion = EmotionSpec::Named(self.name_text.trim().to_string());
                        self.name_error = None;
                    }
                    Err(err) if !self.name_text.trim().is_empty() => self.name_error = Some(err.to_string()),
                    Err(_) => {}
                }
            }
        });
        if let Some(err) = &self.name_error {
            ui.colored_label(ui.visuals().error_fg_color, err);
        }
        if let Some(v) = axes_ui(ui, axes, gamma) {
            edited.emotion = EmotionSpec::Vector(v);
            self.name_for = None;
        }
        let r = wheel::wheel_ui(ui, axes, gamma, 170.0);
        if let Some(picked) = wheel::picked(ui, &r) {
            edited.emotion = picked;
            self.name_for = None;
        }
        egui::Grid::new("episode timing").num_columns(2).show(ui, |ui| {
            ui.label("Intensity");
            slider(ui, &mut edited.intensity, 0.0..=2.0, "x");
            ui.end_row();
            match (edited.start_secs, edited.frames) {
                (_, Some(mut fr)) => {
                    let l = ui.label("Frames");
                    ui.horizontal(|ui| {
                        let (lo, hi) = (fr[0], fr[1]);
                        ui.add(egui::DragValue::new(&mut fr[0]).range(0..=hi)).labelled_by(l.id);
                        ui.add(egui::DragValue::new(&mut fr[1]).range(lo..=u64::MAX)).labelled_by(l.id);
                    });
                    edited.frames = Some(fr);
                    ui.end_row();
                }
                (Some(mut s), None) => {
                    let l = ui.label("Start (s)");
                    ui.add(egui::DragValue::new(&mut s).range(0.0..=f64::MAX).speed(0.01).fixed_decimals(2))
                        .labelled_by(l.id);
                    edited.start_secs = Some(s);
                    ui.end_row();
                    let mut sus = edited.sustain_secs.unwrap_or(0.0);
                    let l = ui.label("Sustain (s)");
                    ui.add(egui::DragValue::new(&mut sus).range(0.0..=f64::MAX).speed(0.01).fixed_decimals(2))
                        .labelled_by(l.id);
                    edited.sustain_secs = Some(sus);
                    ui.end_row();
                }
                (None, None) => {}
            }
            let l = ui.label("Onset (s)");
            ui.add(egui::DragValue::new(&mut edited.onset_secs).range(0.0..=f64::MAX).speed(0.01).fixed_decimals(2))
                .labelled_by(l.id);
            ui.end_row();
            let l = ui.label("Decay (s)");
            ui.add(egui::DragValue::new(&mut edited.decay_secs).range(0.0..=f64::MAX).speed(0.01).fixed_decimals(2))
                .labelled_by(l.id);
            ui.end_row();
            let curve_label = ui.label("Curve");
            egui::ComboBox::from_id_salt("shape")
                .selected_text(format!("{:?}", edited.shape))
                .show_ui(ui, |ui| {
                    for s in [CurveShape::Linear, CurveShape::Smoothstep, CurveShape::Exponential] {
                        ui.selectable_value(&mut edited.shape, s, format!("{s:?}"));
                    }
                })
                .response
                .labelled_by(curve_label.id);
            ui.end_row();
            let mode_label = ui.label("Mode");
            egui::ComboBox::from_id_salt("mode")
                .selected_text(format!("{:?}", edited.mode))
                .show_ui(ui, |ui| {
                    for m in [EpisodeMode::Blend, EpisodeMode::Add, EpisodeMode::Override] {
                        ui.selectable_value(&mut edited.mode, m, format!("{m:?}"));
                    }
                })
                .response
                .labelled_by(mode_label.id);
            ui.end_row();
        });
        if edited != *e {
            actions
                .push(InspectorAction::Edit(Box::new(EditCommand::ReplaceEpisode { index, episode: edited }), gesture));
        }
        if ui.button("Delete episode").clicked() {
            actions.push(InspectorAction::Edit(Box::new(EditCommand::RemoveEpisode { index }), None));
            actions.push(InspectorAction::Select(Selection::None));
        }
    }
}

fn phoneme_ui(
    ui: &mut egui::Ui,
    input: &InspectorInput<'_>,
    index: usize,
    p: &PhonemeSegment,
    actions: &mut Vec<InspectorAction>,
) {
    let clip = input.clip;
    ui.heading(format!("Phoneme {}", index + 1));
    let mut segs = input.phonemes.to_vec();
    let mut phone = p.2.clone();
    let viseme = viseme_for(clip.phonemes.alphabet, &phone);
    ui.horizontal(|ui| {
        let l = ui.label("Symbol");
        if ui.text_edit_singleline(&mut phone).labelled_by(l.id).changed()
            && !phone.trim().is_empty()
            && let Some(s) = segs.get_mut(index)
        {
            s.2 = phone.trim().to_string();
        }
    });
    ui.label(match viseme {
        Some(v) => format!("Viseme {} ({})", v.number(), v.name()),
        None => format!("'{}' is not a {:?} phoneme", p.2, clip.phonemes.alphabet),
    });
    ui.label(format!("{:.3} s to {:.3} s", p.0, p.1));
    // How hard it hits: its viseme's share of the mouth, kept on the phoneme track.
    let before = clip.phonemes.strength_of(p);
    let mut strength = before;
    slider(ui, &mut strength, 0.0..=crate::clip::layers::Articulation::MAX, "strength")
        .on_hover_text("How hard this phoneme is articulated: 0 mumbles it, 1 as synthesised, more hits harder");
    if strength != before {
        actions.push(InspectorAction::Edit(
            Box::new(EditCommand::SetPhonemes(clip.phonemes.with_strength(p, strength))),
            Some(crate::clip::Gesture::PhonemeStrength(index)),
        ));
    }
    let mut remove = false;
    let mut split = false;
    ui.horizontal(|ui| {
        split = ui
            .add_enabled(
                input.playhead_secs > p.0 + 0.01 && input.playhead_secs < p.1 - 0.01,
                egui::Button::new("Split at playhead"),
            )
            .clicked();
        remove = ui.button("Delete phoneme").clicked();
    });
    if split {
        let t = input.playhead_secs;
        segs[index].1 = t;
        segs.insert(index + 1, PhonemeSegment(t, p.1, p.2.clone()));
    }
    if remove {
        segs.remove(index);
        actions.push(InspectorAction::Select(Selection::None));
    }
    if segs.as_slice() != input.phonemes {
        actions
            .push(InspectorAction::Edit(Box::new(EditCommand::SetPhonemes(edited_track(&clip.phonemes, segs))), None));
    }
}

fn affect_key_ui(ui: &mut egui::Ui, clip: &Clip, index: usize, key: &AffectKey, actions: &mut Vec<InspectorAction>) {
    ui.heading(format!("Affect key {}", index + 1));
    let mut k = key.clone();
    ui.horizontal(|ui| {
        let l = ui.label("Time (s)");
        ui.add(egui::DragValue::new(&mut k.time_secs).range(0.0..=f64::MAX).speed(0.01).fixed_decimals(2))
            .labelled_by(l.id);
    });
    for (name, slot, base) in [
        ("Personality", &mut k.personality, &clip.character.personality),
        ("Mood", &mut k.mood, &clip.character.mood),
        ("Environment", &mut k.environment, &clip.character.environment),
    ] {
        let mut on = slot.is_some();
        if ui.checkbox(&mut on, format!("Sets {}", name.to_lowercase())).changed() {
            *slot = on.then(|| base.clone());
        }
        if let Some(layer) = slot.as_mut() {
            ui.push_id(name, |ui| layer_ui(ui, name, layer, clip.gamma));
        }
    }
    if k != *key {
        let mut character = clip.character.clone();
        character.keys[index] = k;
        character.keys.sort_by(|a, b| a.time_secs.total_cmp(&b.time_secs));
        actions.push(InspectorAction::Edit(
            Box::new(EditCommand::SetCharacter(character)),
            Some(crate::clip::Gesture::AffectKeyFields(index)),
        ));
    }
    if ui.button("Delete key").clicked() {
        let mut character = clip.character.clone();
        character.keys.remove(index);
        actions.push(InspectorAction::Edit(Box::new(EditCommand::SetCharacter(character)), None));
        actions.push(InspectorAction::Select(Selection::None));
    }
}

/// The clip's settings and its character (shown when nothing is selected).
/// The articulation's two shares and the clip's channel layers: each layer's mode, weight, mute
/// and solo, and its channels with their keys (the keys themselves are made in the script or
/// with `dynafex key`). A keyed share or weight shows as keyed, not as a slider.
fn layers_ui(ui: &mut egui::Ui, clip: &Clip, actions: &mut Vec<InspectorAction>) {
    use crate::clip::layers::{Articulation, LayerMode};
    ui.separator();
    ui.heading("Articulation");
    let mut art = clip.articulation.clone();
    for (keys, value, what) in [(&art.jaw_keys, &mut art.jaw, "jaw"), (&art.lips_keys, &mut art.lips, "lips")] {
        if keys.is_empty() {
            slider(ui, value, 0.0..=Articulation::MAX, what)
                .on_hover_text("0 mumbled, 1 as synthesised, past 1 hyper-articulated");
        } else {
            ui.label(format!("{what}: keyed ({} keys)", keys.len()));
        }
    }
    if art != clip.articulation {
        actions.push(InspectorAction::Edit(
            Box::new(EditCommand::SetArticulation(art)),
            Some(crate::clip::Gesture::ClipSettings),
        ));
    }
    ui.separator();
    ui.heading("Channel layers");
    if clip.layers.is_empty() {
        ui.weak("None yet: key a channel with `dynafex key` or in the script ([[layers]]).");
        return;
    }
    let mut layers = clip.layers.clone();
    for (i, layer) in layers.iter_mut().enumerate() {
        ui.push_id(("layer", i), |ui| {
            ui.horizontal(|ui| {
                ui.strong(&layer.name);
                egui::ComboBox::from_id_salt("mode").selected_text(layer.mode.name()).show_ui(ui, |ui| {
                    for m in [LayerMode::Additive, LayerMode::Override] {
                        ui.selectable_value(&mut layer.mode, m, m.name());
                    }
                });
                ui.checkbox(&mut layer.mute, "mute");
                ui.checkbox(&mut layer.solo, "solo");
            });
            if layer.weight_keys.is_empty() {
                slider(ui, &mut layer.weight, 0.0..=1.0, "weight");
            } else {
                ui.label(format!("weight: keyed ({} keys)", layer.weight_keys.len()));
            }
            let list = |ui: &mut egui::Ui| {
                for curve in &layer.curves {
                    let n = curve.keys.len();
                    let (a, b) = (
                        curve.keys.first().map_or(0.0, |k| k.time_secs),
                        curve.keys.last().map_or(0.0, |k| k.time_secs),
                    );
                    ui.weak(format!("{}: {n} key{} {a:.2}-{b:.2} s", curve.channel, if n == 1 { "" } else { "s" }));
                }
            };
            // A long list folds (a layer on every FAP would be 68 lines each).
            if layer.curves.len() <= FOLDED_CHANNELS {
                list(ui);
            } else {
                egui::CollapsingHeader::new(format!("{} channels", layer.curves.len()))
                    .default_open(false)
                    .show(ui, list);
            }
        });
    }
    if layers != clip.layers {
        actions.push(InspectorAction::Edit(
            Box::new(EditCommand::SetLayers(layers)),
            Some(crate::clip::Gesture::ClipSettings),
        ));
    }
}

fn clip_ui(ui: &mut egui::Ui, input: &InspectorInput<'_>, actions: &mut Vec<InspectorAction>) {
    let clip = input.clip;
    ui.heading("Clip");
    let gesture = Some(crate::clip::Gesture::ClipSettings);
    let mut name = clip.name.clone();
    ui.horizontal(|ui| {
        let l = ui.label("Name");
        ui.text_edit_singleline(&mut name).labelled_by(l.id);
    });
    if name != clip.name {
        actions.push(InspectorAction::Edit(Box::new(EditCommand::SetName(name)), gesture));
    }
    let (mut beta, mut gamma, mut seed) = (clip.beta, clip.gamma, clip.seed);
    let mut synthesis = clip.synthesis.clone();
    let mut nv = clip.nonverbal.clone();
    ui.label(format!("{} frames/s", clip.fps));
    slider(ui, &mut beta, 0.0..=1.0, "viseme weight beta");
    slider(ui, &mut gamma, 1.0..=4.0, "hypercube bound g");
    ui.horizontal(|ui| {
        let l = ui.label("Seed");
        ui.add(egui::DragValue::new(&mut seed)).labelled_by(l.id);
    });
    egui::ComboBox::from_label("blend rule").selected_text(format!("{:?}", synthesis.blend_rule)).show_ui(ui, |ui| {
        ui.selectable_value(&mut synthesis.blend_rule, BlendRule::Smooth, "Smooth");
        ui.selectable_value(&mut synthesis.blend_rule, BlendRule::Paper, "Paper");
    });
    egui::ComboBox::from_label("derived blend").selected_text(format!("{:?}", synthesis.derived_blend)).show_ui(
        ui,
        |ui| {
            for d in [DerivedBlend::IntensityWeighted, DerivedBlend::PaperMean] {
                ui.selectable_value(&mut synthesis.derived_blend, d, format!("{d:?}"));
            }
        },
    );
    ui.checkbox(&mut nv.blinks, "automatic blinks");
    slider(ui, &mut nv.blink_rate_per_min, 1.0..=60.0, "blinks per minute");
    slider(ui, &mut nv.head_motion, 0.0..=3.0, "head motion");
    ui.checkbox(&mut nv.gaze, "gaze saccades");
    if beta != clip.beta {
        actions.push(InspectorAction::Edit(Box::new(EditCommand::SetBeta(beta)), gesture));
    }
    if gamma != clip.gamma {
        actions.push(InspectorAction::Edit(Box::new(EditCommand::SetGamma(gamma)), gesture));
    }
    if seed != clip.seed {
        actions.push(InspectorAction::Edit(Box::new(EditCommand::SetSeed(seed)), gesture));
    }
    if synthesis != clip.synthesis {
        actions.push(InspectorAction::Edit(Box::new(EditCommand::SetSynthesis(synthesis)), None));
    }
    if nv != clip.nonverbal {
        actions.push(InspectorAction::Edit(Box::new(EditCommand::SetNonVerbal(nv)), gesture));
    }
    layers_ui(ui, clip, actions);
    if !input.unmoved.is_empty() {
        ui.colored_label(ui.visuals().warn_fg_color, "Kept, but this face does not move:")
            .on_hover_text("The keys stay in the clip and in the exports; a face that moves these channels shows them");
        for channel in input.unmoved {
            ui.colored_label(ui.visuals().warn_fg_color, channel);
        }
    }
    ui.separator();
    ui.heading("Character");
    let mut character: Character = clip.character.clone();
    for (name, layer) in [
        ("Personality", &mut character.personality),
        ("Mood", &mut character.mood),
        ("Environment", &mut character.environment),
    ] {
        ui.push_id(name, |ui| layer_ui(ui, name, layer, clip.gamma));
    }
    if character != clip.character {
        actions.push(InspectorAction::Edit(Box::new(EditCommand::SetCharacter(character)), gesture));
    }
    ui.label("Double-click the Affect track to add a key that changes these over time.");
}

/// The selected keys of the active layer: for one key its channel, time and value (typed, or
/// dragged as one undo step), and every selected key's interpolation. False when none of them
/// is in the clip any more.
fn keys_ui(ui: &mut egui::Ui, input: &InspectorInput<'_>, actions: &mut Vec<InspectorAction>) -> bool {
    let clip = input.clip;
    let (Some(name), selected) = input.keys else { return false };
    let Some((li, layer)) = clip.layers.iter().enumerate().find(|(_, l)| l.name == name) else { return false };
    let keys: Vec<(KeyRef, crate::clip::layers::Key)> =
        selected.iter().filter_map(|r| layer.key(r).map(|k| (r.clone(), k.clone()))).collect();
    if keys.is_empty() {
        return false;
    }
    ui.heading(if keys.len() == 1 { "Key".to_string() } else { format!("{} keys", keys.len()) });
    ui.label(format!("Layer '{}' ({})", layer.name, layer.mode.name()));
    let mut to: Vec<(String, crate::clip::layers::Key)> =
        keys.iter().map(|(r, k)| (r.channel.clone(), k.clone())).collect();
    if let [(r, _)] = keys.as_slice() {
        let unit = if crate::clip::layers::Channel::parse(&r.channel).is_some() { "FAPU" } else { "" };
        ui.label(format!("Channel: {}", r.channel));
        egui::Grid::new("key fields").num_columns(2).show(ui, |ui| {
            let step = 1.0 / clip.fps;
            ui.label("Time (s)");
            ui.add(
                egui::DragValue::new(&mut to[0].1.time_secs)
                    .speed(step)
                    .range(0.0..=input.duration_secs)
                    .max_decimals(4),
            );
            ui.end_row();
            ui.label(format!("Value ({unit})"));
            ui.add(egui::DragValue::new(&mut to[0].1.value).speed(1.0).max_decimals(3));
            ui.end_row();
        });
    } else {
        let channels: std::collections::BTreeSet<&str> = keys.iter().map(|(r, _)| r.channel.as_str()).collect();
        ui.label(format!("On {}", channels.into_iter().collect::<Vec<_>>().join(", ")));
    }
    let first = keys[0].1.interp;
    let shown = if keys.iter().all(|(_, k)| k.interp == first) { first.name() } else { "mixed" };
    let interp_label = ui.label("Interpolation");
    egui::ComboBox::from_id_salt("key interp")
        .selected_text(shown)
        .show_ui(ui, |ui| {
            for i in Interp::ALL {
                if ui.selectable_label(shown == i.name(), i.name()).clicked() {
                    for (_, k) in &mut to {
                        k.interp = i;
                    }
                }
            }
        })
        .response
        .labelled_by(interp_label.id);
    ui.weak("Bezier keys show their handles in the curves row: drag them to shape the curve.");
    let changed = to.iter().zip(&keys).any(|((_, a), (_, b))| a != b);
    let from: Vec<KeyRef> = keys.iter().map(|(r, _)| r.clone()).collect();
    if changed && let Some(new) = layer.with_keys_replaced(&from, &to) {
        let mut layers = clip.layers.clone();
        layers[li] = new;
        actions.push(InspectorAction::Edit(
            Box::new(EditCommand::SetLayers(layers)),
            Some(crate::clip::Gesture::KeyFields),
        ));
        actions.push(InspectorAction::SelectKeys(
            to.iter().map(|(c, k)| KeyRef { channel: c.clone(), time_secs: k.time_secs }).collect(),
        ));
    }
    true
}

/// Editor of one affect layer: preset, parameters, and its warp curves.
fn layer_ui(ui: &mut egui::Ui, name: &str, layer: &mut AffectLayer, gamma: f64) {
    egui::CollapsingHeader::new(format!("{name}: {}", layer.label())).default_open(name != "Environment").show(
        ui,
        |ui| {
            let presets = [
                AffectLayer::Neutral,
                AffectLayer::BigFive {
                    openness: 0.5,
                    conscientiousness: 0.5,
                    extraversion: 0.5,
                    agreeableness: 0.5,
                    neuroticism: 0.5,
                },
                AffectLayer::Thayer { energy: 0.0, tension: 0.0 },
                AffectLayer::Formal { level: 0.5 },
                AffectLayer::Intimate { level: 0.5 },
                AffectLayer::Custom {
                    x: AxisWarp::Identity,
                    y: AxisWarp::Identity,
                    z: AxisWarp::Identity,
                    w: AxisWarp::Identity,
                },
            ];
            egui::ComboBox::from_label("preset").selected_text(layer.label()).show_ui(ui, |ui| {
                for p in presets {
                    if ui.selectable_label(layer.label() == p.label(), p.label()).clicked()
                        && layer.label() != p.label()
                    {
                        *layer = p;
                    }
                }
            });
            match layer {
                AffectLayer::Neutral => {}
                AffectLayer::BigFive { openness, conscientiousness, extraversion, agreeableness, neuroticism } => {
                    for (n, v) in [
                        ("openness", openness),
                        ("conscientiousness", conscientiousness),
                        ("extraversion", extraversion),
                        ("agreeableness", agreeableness),
                        ("neuroticism", neuroticism),
                    ] {
                        slider(ui, v, 0.0..=1.0, n);
                    }
                }
                AffectLayer::Thayer { energy, tension } => {
                    slider(ui, energy, -1.0..=1.0, "energy");
                    slider(ui, tension, -1.0..=1.0, "tension");
                }
                AffectLayer::Formal { level } | AffectLayer::Intimate { level } => {
                    slider(ui, level, 0.0..=1.0, "level");
                }
                AffectLayer::Custom { x, y, z, w } => {
                    for (axis, warp) in [(Axis::X, x), (Axis::Y, y), (Axis::Z, z), (Axis::W, w)] {
                        ui.push_id(axis.letter(), |ui| warp_ui(ui, axis, warp, gamma));
                    }
                }
            }
            warp_plot_ui(ui, layer, gamma);
        },
    );
}

/// Picks a custom warp's kind and parameters.
fn warp_ui(ui: &mut egui::Ui, axis: Axis, warp: &mut AxisWarp, gamma: f64) {
    ui.horizontal(|ui| {
        ui.label(axis_label(axis));
        let kind = match warp {
            AxisWarp::Identity => "identity",
            AxisWarp::Gain { .. } => "gain",
            AxisWarp::SideGain { .. } => "side gain",
            AxisWarp::Power { .. } => "power",
            AxisWarp::Bias { .. } => "bias",
            AxisWarp::Curve { .. } => "curve",
        };
        egui::ComboBox::from_label("warp").selected_text(kind).show_ui(ui, |ui| {
            let g = gamma;
            for (label, w) in [
                ("identity", AxisWarp::Identity),
                ("gain", AxisWarp::Gain { k: 1.0 }),
                ("side gain", AxisWarp::SideGain { positive: 1.0, negative: 1.0 }),
                ("power", AxisWarp::Power { p: 1.0 }),
                ("bias", AxisWarp::Bias { b: 0.0 }),
                ("curve", AxisWarp::Curve { points: vec![[-g, -g], [0.0, 0.0], [g, g]] }),
            ] {
                if ui.selectable_label(kind == label, label).clicked() && kind != label {
                    *warp = w;
                }
            }
        });
    });
    match warp {
        AxisWarp::Gain { k } => {
            slider(ui, k, 0.0..=3.0, "k");
        }
        AxisWarp::SideGain { positive, negative } => {
            slider(ui, positive, 0.0..=3.0, axis.family(true).name());
            slider(ui, negative, 0.0..=3.0, axis.family(false).name());
        }
        AxisWarp::Power { p } => {
            slider(ui, p, 0.2..=5.0, "p");
        }
        AxisWarp::Bias { b } => {
            slider(ui, b, -1.0..=1.0, "b");
        }
        AxisWarp::Curve { points } => curve_editor_ui(ui, points, gamma),
        AxisWarp::Identity => {}
    }
}

/// Keeps a curve monotonic after point `moved` changed: x strictly increasing, y
/// non-decreasing, all inside [-g, g].
pub fn make_monotonic(points: &mut [[f64; 2]], moved: usize, gamma: f64) {
    let n = points.len();
    if moved >= n {
        return;
    }
    let (lo_x, hi_x) = (
        if moved > 0 { points[moved - 1][0] + 0.01 } else { -gamma },
        if moved + 1 < n { points[moved + 1][0] - 0.01 } else { gamma },
    );
    let (lo_y, hi_y) = (
        if moved > 0 { points[moved - 1][1] } else { -gamma },
        if moved + 1 < n { points[moved + 1][1] } else { gamma },
    );
    points[moved][0] = points[moved][0].clamp(lo_x.min(hi_x), hi_x.max(lo_x));
    points[moved][1] = points[moved][1].clamp(lo_y.min(hi_y), hi_y.max(lo_y));
}

/// A square editor for a custom curve: drag points (kept monotonic), double-click to add one.
fn curve_editor_ui(ui: &mut egui::Ui, points: &mut Vec<[f64; 2]>, gamma: f64) {
    let size = 150.0;
    let (rect, response) = ui.allocate_exact_size(Vec2::splat(size), Sense::click_and_drag());
    let to_screen = |p: [f64; 2]| {
        Pos2::new(
            rect.left() + ((p[0] + gamma) / (2.0 * gamma)) as f32 * size,
            rect.bottom() - ((p[1] + gamma) / (2.0 * gamma)) as f32 * size,
        )
    };
    let from_screen = |p: Pos2| {
        [
            f64::from((p.x - rect.left()) / size) * 2.0 * gamma - gamma,
            f64::from((rect.bottom() - p.y) / size) * 2.0 * gamma - gamma,
        ]
    };
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, ui.visuals().extreme_bg_color);
    painter.line_segment(
        [to_screen([-gamma, -gamma]), to_screen([gamma, gamma])],
        Stroke::new(1.0, ui.visuals().weak_text_color()),
    );
    let line: Vec<Pos2> = points.iter().map(|p| to_screen(*p)).collect();
    painter.add(egui::Shape::line(line.clone(), Stroke::new(2.0, theme::CURVES[2])));
    let id = response.id.with("dragged point");
    if response.drag_started()
        && let Some(p) = response.interact_pointer_pos()
    {
        let nearest = line.iter().enumerate().min_by(|a, b| a.1.distance(p).total_cmp(&b.1.distance(p)));
        if let Some((i, q)) = nearest.filter(|(_, q)| q.distance(p) < 12.0) {
            let _ = q;
            ui.data_mut(|d| d.insert_temp(id, i));
        }
    }
    if response.dragged()
        && let (Some(i), Some(p)) = (ui.data(|d| d.get_temp::<usize>(id)), response.interact_pointer_pos())
        && let Some(pt) = points.get_mut(i)
    {
        *pt = from_screen(p);
        make_monotonic(points, i, gamma);
    }
    if response.drag_stopped() {
        ui.data_mut(|d| d.remove::<usize>(id));
    }
    if response.double_clicked()
        && let Some(p) = response.interact_pointer_pos()
    {
        let q = from_screen(p);
        let at = points.iter().position(|x| x[0] > q[0]).unwrap_or(points.len());
        points.insert(at, q);
        make_monotonic(points, at, gamma);
    }
    for p in &line {
        painter.circle_filled(*p, 4.0, super::theme::ON_DARK);
    }
}

/// Draws the four warps of a layer over [-g, g] (identity is the diagonal).
fn warp_plot_ui(ui: &mut egui::Ui, layer: &AffectLayer, gamma: f64) {
    let Ok(pattern) = layer.pattern(gamma) else {
        ui.colored_label(ui.visuals().error_fg_color, "these parameters do not make a monotonic warp");
        return;
    };
    let size = Vec2::new(ui.available_width().min(220.0), 90.0);
    let (rect, _) = ui.allocate_exact_size(size, Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, ui.visuals().extreme_bg_color);
    let g = gamma as f32;
    let to_screen = |a: f32, f: f32| {
        Pos2::new(rect.left() + (a + g) / (2.0 * g) * rect.width(), rect.bottom() - (f + g) / (2.0 * g) * rect.height())
    };
    painter.line_segment([to_screen(-g, -g), to_screen(g, g)], Stroke::new(1.0, ui.visuals().weak_text_color()));
    for (i, axis) in Axis::ALL.into_iter().enumerate() {
        let pts: Vec<Pos2> = (0..=40)
            .map(|k| {
                let a = -g + 2.0 * g * k as f32 / 40.0;
                to_screen(a, pattern.apply_axis(axis, a, g))
            })
            .collect();
        painter.add(egui::Shape::line(
            pts,
            Stroke::new(1.5, theme::emotion_colour(axis.family(true).unit_vector().map(f64::from))),
        ));
        painter.text(
            Pos2::new(rect.left() + 4.0 + i as f32 * 14.0, rect.top() + 8.0),
            egui::Align2::LEFT_CENTER,
            axis.letter().to_string(),
            egui::FontId::monospace(10.0),
            theme::emotion_colour(axis.family(true).unit_vector().map(f64::from)),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_values_are_named_from_table_1() {
        assert_eq!(axis_value_name(Axis::X, 0.4), "serenity");
        assert_eq!(axis_value_name(Axis::X, 1.0), "joy");
        assert_eq!(axis_value_name(Axis::X, -1.8), "grief");
        assert_eq!(axis_value_name(Axis::Y, 1.5), "rage");
        assert_eq!(axis_value_name(Axis::W, 0.0), "-");
    }

    #[test]
    fn a_dragged_curve_point_stays_monotonic() {
        let mut pts = vec![[-2.0, -2.0], [0.0, 0.0], [2.0, 2.0]];
        pts[1] = [3.0, -5.0];
        make_monotonic(&mut pts, 1, 2.0);
        assert!(pts[0][0] < pts[1][0] && pts[1][0] < pts[2][0]);
        assert!(pts[0][1] <= pts[1][1] && pts[1][1] <= pts[2][1]);
        let warp = AxisWarp::Curve { points: pts };
        assert!(warp.validate(2.0).is_ok());
    }
}
