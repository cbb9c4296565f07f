//! The curve editor of the FAP curves row: the active channel layer's keyed curves drawn over
//! the face's final curves, with the synthesised ones (no layer) faint beneath, so the animator
//! sees what the hand changes. It owns the active layer and channel, the selected keys, the
//! value zoom and the key clipboard, hit-tests keys and Bezier handles, and turns gestures
//! (move, scale, box-select, handle drags, a key added, deleted or pasted) into new layers for
//! one [`EditCommand::SetLayers`] each. Each channel is drawn to its own scale (the largest
//! value it reaches fills the row), as Blender's normalised graph view does.

use eframe::egui::{Color32, Painter};

use super::*;
use crate::clip::layers::{
    Channel, Interp, Key, KeyRef, Layer, LayerMode, keys_from_text, keys_to_text, new_layer_name, same_time,
};
use crate::mpeg4::fap::FAP_COUNT;
use crate::synth::layers::CompiledCurve;

/// More channels than this in the row, and only the chosen one and the watched FAPs draw their
/// final and synthesised curves (the others their keys and keyed curve).
const BUSY_CHANNELS: usize = 8;

/// How close to a key or handle, in pixels, a press takes hold of it.
const GRAB_PX: f32 = 6.0;

/// The curve editor's state (kept by the timeline, so the clipboard outlives the clip).
#[derive(Debug)]
pub struct CurveEditor {
    /// The layer keys go to, by name.
    pub layer: Option<String>,
    /// The channel a new key goes on.
    pub channel: Option<String>,
    /// The selected keys of the active layer.
    pub selected: Vec<KeyRef>,
    /// The value axis' zoom: 1 fits each curve's largest value into the row.
    pub value_zoom: f32,
    /// The search text of the channel list.
    pub filter: String,
    /// The search text of the watched FAPs' list.
    pub watch_filter: String,
    /// The animator chose no layer: none is made active for them.
    pub none_chosen: bool,
    /// Copied keys: their channel, and their time from the first copied key.
    clipboard: Vec<(String, Key)>,
    /// Where each key of the active layer was drawn in the last frame (for tests and tools
    /// that find a key on screen).
    pub drawn: Vec<(KeyRef, Pos2)>,
    /// Each FAP's largest magnitude in the frames drawn, and which frames (their buffers'
    /// addresses and lengths: a new revision's frames are a new buffer).
    largest: Option<([usize; 4], [f32; FAP_COUNT])>,
    /// Each channel's scale, held still while a drag runs (a key dragged past the largest
    /// value would otherwise rescale the row under the pointer).
    frozen_spans: Option<Vec<(String, f32)>>,
}

impl Default for CurveEditor {
    fn default() -> Self {
        CurveEditor {
            layer: None,
            channel: None,
            selected: Vec::new(),
            value_zoom: 1.0,
            filter: String::new(),
            watch_filter: String::new(),
            none_chosen: false,
            clipboard: Vec::new(),
            drawn: Vec::new(),
            largest: None,
            frozen_spans: None,
        }
    }
}

/// Which handle of a Bezier key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The handle before the key.
    Left,
    /// The handle after it.
    Right,
}

/// One channel drawn in the row.
pub(super) struct Shown {
    pub channel: String,
    /// The FAP its final and synthesised curves are read from (the first it drives).
    pub fap: Option<FapId>,
    /// Its curve in the active layer, by index.
    pub curve: Option<usize>,
    /// The value at the row's edge (45% of its height from the middle).
    pub span: f32,
    pub colour: Color32,
}

/// Where the row's curves are this frame.
pub(super) struct Plot {
    pub rect: Rect,
    /// The left edge of the row names.
    pub header_left: f32,
    pub axis: Axis,
    pub shown: Vec<Shown>,
}

impl Plot {
    fn scale(&self, s: &Shown) -> f32 {
        self.rect.height() * 0.45 / s.span
    }

    /// The y of a value on a channel.
    pub fn y(&self, s: &Shown, v: f64) -> f32 {
        self.rect.center().y - v as f32 * self.scale(s)
    }

    /// The value at a y on a channel.
    pub fn value(&self, s: &Shown, y: f32) -> f64 {
        f64::from((self.rect.center().y - y) / self.scale(s))
    }

    fn key_pos(&self, s: &Shown, k: &Key) -> Pos2 {
        Pos2::new(self.axis.x(k.time_secs), self.y(s, k.value))
    }

    /// Where each key of `layer` is drawn.
    pub fn key_points(&self, layer: &Layer) -> Vec<(KeyRef, Pos2)> {
        let mut points = Vec::new();
        for s in &self.shown {
            for k in s.curve.and_then(|c| layer.curves.get(c)).into_iter().flat_map(|c| &c.keys) {
                points.push((KeyRef { channel: s.channel.clone(), time_secs: k.time_secs }, self.key_pos(s, k)));
            }
        }
        points
    }

    /// Where the Bezier handles of key `ki` of a curve are drawn: the left one when the key
    /// before it is Bezier, the right one when it is (a third of the way to the neighbour,
    /// flat, when the key has none).
    fn handles(&self, s: &Shown, keys: &[Key], ki: usize) -> [Option<Pos2>; 2] {
        let Some(k) = keys.get(ki) else { return [None, None] };
        let at = |[dt, dv]: [f64; 2]| Pos2::new(self.axis.x(k.time_secs + dt), self.y(s, k.value + dv));
        let left = (ki > 0 && keys[ki - 1].interp == Interp::Bezier)
            .then(|| at(k.left.unwrap_or([-(k.time_secs - keys[ki - 1].time_secs) / 3.0, 0.0])));
        let right = (k.interp == Interp::Bezier && ki + 1 < keys.len())
            .then(|| at(k.right.unwrap_or([(keys[ki + 1].time_secs - k.time_secs) / 3.0, 0.0])));
        [left, right]
    }
}

/// What a press in the curves row takes hold of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum CurveHit {
    /// Key `key` of curve `curve` of the active layer.
    Key { curve: usize, key: usize },
    /// A Bezier handle of a selected key.
    Handle { curve: usize, key: usize, side: Side },
}

impl CurveEditor {
    /// The active layer and its index, when it is still in the clip.
    pub fn active<'a>(&self, clip: &'a Clip) -> Option<(usize, &'a Layer)> {
        let name = self.layer.as_deref()?;
        clip.layers.iter().enumerate().find(|(_, l)| l.name == name)
    }

    /// Makes the clip's first layer active when none is (a clip opened with layers, an undo
    /// that took the active one away), unless the animator chose none.
    pub(super) fn keep_active(&mut self, clip: &Clip) {
        if self.active(clip).is_none() && !self.none_chosen {
            self.layer = clip.layers.first().map(|l| l.name.clone());
        }
    }

    /// The channels the row draws: the active layer's curves, the focused channel, then the
    /// watched FAPs (each once, however it is named).
    pub(super) fn plot(
        &mut self,
        watched: &[FapId],
        (rect, header_left): (Rect, f32),
        axis: Axis,
        input: &TimelineInput<'_>,
    ) -> Plot {
        let largest = self.largest_values(input);
        let layer = self.active(input.clip).map(|(_, l)| l);
        let mut names: Vec<(String, Option<usize>)> = Vec::new();
        let mut push = |name: String, curve: Option<usize>| {
            let channel = Channel::parse(&name);
            if !names.iter().any(|(n, _)| *n == name || (channel.is_some() && Channel::parse(n) == channel)) {
                names.push((name, curve));
            }
        };
        for (i, c) in layer.into_iter().flat_map(|l| l.curves.iter()).enumerate() {
            push(c.channel.clone(), Some(i));
        }
        if let Some(c) = &self.channel {
            push(c.clone(), None);
        }
        for f in watched {
            push(f.info().name.to_string(), None);
        }
        let shown = names
            .into_iter()
            .enumerate()
            .map(|(i, (channel, curve))| {
                let fap = Channel::parse(&channel).and_then(|c| c.faps().first().copied());
                let frozen = self.frozen_spans.as_ref().and_then(|s| s.iter().find(|(c, _)| *c == channel));
                let span = match frozen {
                    Some((_, s)) => *s,
                    None => {
                        let mut m = fap.map_or(0.0, |f| largest[f.index()]);
                        for k in curve.and_then(|c| layer?.curves.get(c)).into_iter().flat_map(|c| &c.keys) {
                            m = m.max(k.value.abs() as f32);
                        }
                        (m * 1.1).max(1.0) / self.value_zoom.max(1e-3)
                    }
                };
                Shown { channel, fap, curve, span, colour: theme::CURVES[i % theme::CURVES.len()] }
            })
            .collect();
        Plot { rect, header_left, axis, shown }
    }

    /// Each FAP's largest magnitude over the frames and the frames without layers, found once
    /// for each set of frames (not per frame drawn: an hour is 90,000 frames a FAP).
    fn largest_values(&mut self, input: &TimelineInput<'_>) -> [f32; FAP_COUNT] {
        let key = [
            input.frames.as_ptr() as usize,
            input.frames.len(),
            input.base_frames.as_ptr() as usize,
            input.base_frames.len(),
        ];
        match &self.largest {
            Some((k, largest)) if *k == key => *largest,
            _ => {
                let mut largest = [0.0f32; FAP_COUNT];
                for frame in input.frames.iter().chain(input.base_frames) {
                    for (m, v) in largest.iter_mut().zip(&frame.values) {
                        *m = m.max(v.abs());
                    }
                }
                self.largest = Some((key, largest));
                largest
            }
        }
    }

    /// Freezes each channel's scale for a drag (or lets it go again with `None`).
    pub(super) fn freeze(&mut self, plot: Option<&Plot>) {
        self.frozen_spans = plot.map(|p| p.shown.iter().map(|s| (s.channel.clone(), s.span)).collect());
    }

    /// Whether a key is selected.
    pub fn is_selected(&self, channel: &str, time_secs: f64) -> bool {
        self.selected.iter().any(|r| r.channel == channel && same_time(r.time_secs, time_secs))
    }

    /// Selects the keys whose points lie in `area` (added to `before`).
    pub(super) fn box_select(&mut self, plot: &Plot, layer: &Layer, area: Rect, before: &[KeyRef]) {
        let mut selected = before.to_vec();
        for s in &plot.shown {
            let Some(curve) = s.curve.and_then(|c| layer.curves.get(c)) else { continue };
            for k in &curve.keys {
                if area.contains(plot.key_pos(s, k))
                    && !selected.iter().any(|r| r.channel == s.channel && same_time(r.time_secs, k.time_secs))
                {
                    selected.push(KeyRef { channel: s.channel.clone(), time_secs: k.time_secs });
                }
            }
        }
        self.selected = selected;
    }

    /// The channel a new key goes on: the focused one, else the first drawn.
    pub(super) fn target_channel(&self, plot: &Plot) -> Option<String> {
        self.channel.clone().or_else(|| plot.shown.first().map(|s| s.channel.clone()))
    }

    /// The layers with a key of value `value` on `channel` at `time_secs` in the active layer
    /// (made, and made active, when there is none: "Layer 1", or the next free number).
    pub fn with_key(&mut self, clip: &Clip, channel: &str, key: Key) -> Vec<Layer> {
        let mut layers = clip.layers.clone();
        let index = match self.active(clip) {
            Some((i, _)) => i,
            None => {
                let name = new_layer_name(&layers);
                layers.push(Layer::new(&name));
                self.layer = Some(name);
                self.none_chosen = false;
                layers.len() - 1
            }
        };
        self.selected = vec![KeyRef { channel: channel.to_string(), time_secs: key.time_secs }];
        self.channel = Some(channel.to_string());
        layers[index].set_key(channel, key);
        layers
    }

    /// The layers with a key at the playhead on the focused channel that leaves the face as
    /// it is: the layer's own value there, or for a channel it has no key on yet, nothing
    /// added (additive) or the synthesised value (override). `None` without a channel.
    pub fn key_at_playhead(&mut self, clip: &Clip, base_frames: &[FapFrame], t_secs: f64) -> Option<Vec<Layer>> {
        let channel = self.channel.clone()?;
        let value = self.value_at(clip, base_frames, &channel, t_secs);
        Some(self.with_key(clip, &channel, Key::new(t_secs, value)))
    }

    /// The value a key on `channel` at `t_secs` in the active layer takes to leave the face as
    /// it is: the layer's own value there, or on a channel it has no key on, 0 (additive) or
    /// the synthesised value (override).
    pub fn value_at(&self, clip: &Clip, base_frames: &[FapFrame], channel: &str, t_secs: f64) -> f64 {
        let layer = self.active(clip).map(|(_, l)| l);
        match layer.and_then(|l| l.curve(channel)) {
            Some(c) => f64::from(CompiledCurve::new(&c.keys).value_at(t_secs as f32)),
            None if layer.is_some_and(|l| l.mode == LayerMode::Override) => {
                let fap = Channel::parse(channel).and_then(|c| c.faps().first().copied());
                let frame = base_frames.get((t_secs * clip.fps).floor().max(0.0) as usize);
                f64::from(fap.zip(frame).map_or(0.0, |(f, fr)| fr.values[f.index()]))
            }
            None => 0.0,
        }
    }

    /// The layers with `keys` set in the active layer (made when there is none), and those keys
    /// selected; `None` for no keys.
    pub fn with_keys(&mut self, clip: &Clip, keys: &[(String, Key)]) -> Option<Vec<Layer>> {
        let (channel, key) = keys.first()?;
        let mut layers = self.with_key(clip, channel, key.clone());
        let index = layers.iter().position(|l| Some(&l.name) == self.layer.as_ref())?;
        for (c, k) in &keys[1..] {
            layers[index].set_key(c, k.clone());
        }
        self.selected = keys.iter().map(|(c, k)| KeyRef { channel: c.clone(), time_secs: k.time_secs }).collect();
        Some(layers)
    }

    /// The layers without the selected keys (`None` when none is selected).
    pub fn delete_selected(&mut self, clip: &Clip) -> Option<Vec<Layer>> {
        let (index, layer) = self.active(clip)?;
        let present: Vec<KeyRef> = self.selected.iter().filter(|r| layer.key(r).is_some()).cloned().collect();
        if present.is_empty() {
            return None;
        }
        let mut layers = clip.layers.clone();
        layers[index] = layer.with_keys_replaced(&present, &[])?;
        self.selected.clear();
        Some(layers)
    }

    /// Copies the selected keys: how many, and the text for the system clipboard (`None` when
    /// no key is selected).
    pub fn copy(&mut self, clip: &Clip) -> Option<(usize, String)> {
        let (_, layer) = self.active(clip)?;
        let keys: Vec<(String, Key)> =
            self.selected.iter().filter_map(|r| layer.key(r).map(|k| (r.channel.clone(), k.clone()))).collect();
        let first = keys.iter().map(|(_, k)| k.time_secs).min_by(f64::total_cmp)?;
        self.clipboard = keys.into_iter().map(|(c, k)| (c, Key { time_secs: k.time_secs - first, ..k })).collect();
        Some((self.clipboard.len(), keys_to_text(&self.clipboard)))
    }

    /// Takes keys from the system clipboard's text (copied in another window, or before the
    /// app started); whether the text was keys.
    pub fn clipboard_from_text(&mut self, text: &str) -> bool {
        match keys_from_text(text) {
            Some(keys) => {
                self.clipboard = keys;
                true
            }
            None => false,
        }
    }

    /// The layers with the copied keys pasted at `t_secs` into the active layer (made when
    /// there is none): keys copied from one channel go on the focused channel, keys of several
    /// keep theirs. Keys that would land past the clip's end are left out; the second number
    /// says how many.
    pub fn paste(&mut self, clip: &Clip, t_secs: f64, duration_secs: f64) -> Option<(Vec<Layer>, usize)> {
        let first = self.clipboard.first()?.0.clone();
        let one_channel = self.clipboard.iter().all(|(c, _)| *c == first);
        let onto = |c: &String| if one_channel { self.channel.clone().unwrap_or_else(|| c.clone()) } else { c.clone() };
        let (fit, past): (Vec<_>, Vec<_>) = self
            .clipboard
            .iter()
            .map(|(c, k)| (onto(c), Key { time_secs: t_secs + k.time_secs, ..k.clone() }))
            .partition(|(_, k)| k.time_secs <= duration_secs + 1e-9);
        Some((self.with_keys(clip, &fit)?, past.len()))
    }

    /// The keys `selected` (of `original`, as the drag began) moved by `dt_secs` (each snapped by `snap`) and by `dy_px` on screen,
    /// or with `scale`, scaled in time about the earliest selected key and in value about 0 by
    /// the ratios the pointer's travel makes with the grabbed key's offsets from those.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn moved(
        &self,
        plot: &Plot,
        original: &Layer,
        (selected, grabbed): (&[KeyRef], &KeyRef),
        (t_from, t_to): (f64, f64),
        (y_from, y_to): (f32, f32),
        scale: bool,
        snap: impl Fn(f64) -> f64,
        duration_secs: f64,
    ) -> Option<(Layer, Vec<KeyRef>)> {
        let shown = |c: &str| plot.shown.iter().find(|s| s.channel == c);
        let keys: Vec<(KeyRef, Key)> =
            selected.iter().filter_map(|r| original.key(r).map(|k| (r.clone(), k.clone()))).collect();
        let pivot = keys.iter().map(|(_, k)| k.time_secs).fold(f64::INFINITY, f64::min);
        let grab_key = original.key(grabbed)?;
        let gs = shown(&grabbed.channel)?;
        // The grabbed key's own offsets set the ratios (a key on the pivot or at 0 scales nothing).
        let ratio = |from: f64, to: f64| if from.abs() > 1e-9 { to / from } else { 1.0 };
        let time_ratio = ratio(grab_key.time_secs - pivot, grab_key.time_secs - pivot + (t_to - t_from)).max(0.0);
        let dv = plot.value(gs, y_to) - plot.value(gs, y_from);
        let value_ratio = if grab_key.value.abs() > 1e-6 { ratio(grab_key.value, grab_key.value + dv) } else { 1.0 };
        let to: Vec<(String, Key)> = keys
            .iter()
            .filter_map(|(r, k)| {
                let s = shown(&r.channel)?;
                let (t, v) = if scale {
                    (pivot + (k.time_secs - pivot) * time_ratio, k.value * value_ratio)
                } else {
                    (k.time_secs + t_to - t_from, k.value + plot.value(s, y_to) - plot.value(s, y_from))
                };
                Some((r.channel.clone(), Key { time_secs: snap(t).clamp(0.0, duration_secs), value: v, ..k.clone() }))
            })
            .collect();
        let from: Vec<KeyRef> = keys.into_iter().map(|(r, _)| r).collect();
        let now = to.iter().map(|(c, k)| KeyRef { channel: c.clone(), time_secs: k.time_secs }).collect();
        Some((original.with_keys_replaced(&from, &to)?, now))
    }
}

/// What a press at `p` in the curves row takes hold of: a handle of the one selected key, else
/// the nearest key within [`GRAB_PX`].
pub(super) fn curve_hit(plot: &Plot, layer: Option<&Layer>, selected: &[KeyRef], p: Pos2) -> Option<CurveHit> {
    let layer = layer?;
    let near = |q: Pos2| q.distance(p) <= GRAB_PX;
    if let [one] = selected {
        for s in &plot.shown {
            let Some(ci) = s.curve.filter(|_| s.channel == one.channel) else { continue };
            let keys = &layer.curves[ci].keys;
            let Some(ki) = keys.iter().position(|k| same_time(k.time_secs, one.time_secs)) else { continue };
            let [left, right] = plot.handles(s, keys, ki);
            if left.is_some_and(near) {
                return Some(CurveHit::Handle { curve: ci, key: ki, side: Side::Left });
            }
            if right.is_some_and(near) {
                return Some(CurveHit::Handle { curve: ci, key: ki, side: Side::Right });
            }
        }
    }
    let mut best: Option<(f32, CurveHit)> = None;
    for s in &plot.shown {
        let Some(ci) = s.curve else { continue };
        for (ki, k) in layer.curves[ci].keys.iter().enumerate() {
            let d = plot.key_pos(s, k).distance(p);
            if d <= GRAB_PX && best.is_none_or(|(b, _)| d < b) {
                best = Some((d, CurveHit::Key { curve: ci, key: ki }));
            }
        }
    }
    best.map(|(_, h)| h)
}

/// A key's handle dragged to `p`: its offset from the key, kept on its side of it.
pub(super) fn with_handle(
    plot: &Plot,
    original: &Layer,
    curve: usize,
    key: usize,
    side: Side,
    p: Pos2,
) -> Option<Layer> {
    let s = plot.shown.iter().find(|s| s.curve == Some(curve))?;
    let mut layer = original.clone();
    let k = layer.curves.get_mut(curve)?.keys.get_mut(key)?;
    let dt = plot.axis.t(p.x) - k.time_secs;
    let dv = plot.value(s, p.y) - k.value;
    match side {
        Side::Left => k.left = Some([dt.min(0.0), dv]),
        Side::Right => k.right = Some([dt.max(0.0), dv]),
    }
    Some(layer)
}

/// One FAP of `frames` as a line, at most a low and a high point a pixel column (a long clip
/// zoomed out has far more frames than pixels), only the frames on screen.
fn frame_line(plot: &Plot, s: &Shown, frames: &[FapFrame], fps: f64) -> Vec<Pos2> {
    let Some(fap) = s.fap else { return Vec::new() };
    let (axis, idx) = (plot.axis, fap.index());
    let first = ((axis.t(plot.rect.left() - 20.0) * fps).floor().max(0.0) as usize).min(frames.len());
    let end = ((axis.t(plot.rect.right() + 20.0) * fps).ceil().max(0.0) as usize + 1).min(frames.len());
    let mut pts: Vec<Pos2> = Vec::new();
    let mut column: Option<(i64, f32, f32)> = None;
    let y = |v: f32| plot.y(s, f64::from(v));
    for (i, f) in frames[first..end].iter().enumerate() {
        let (x, v) = (axis.x((first + i) as f64 / fps), f.values[idx]);
        match column {
            Some((c, lo, hi)) if c == x.floor() as i64 => column = Some((c, lo.min(v), hi.max(v))),
            _ => {
                if let Some((c, lo, hi)) = column {
                    pts.push(Pos2::new(c as f32, y(lo)));
                    if hi != lo {
                        pts.push(Pos2::new(c as f32 + 0.5, y(hi)));
                    }
                }
                column = Some((x.floor() as i64, v, v));
            }
        }
    }
    if let Some((c, lo, hi)) = column {
        pts.push(Pos2::new(c as f32, y(lo)));
        pts.push(Pos2::new(c as f32 + 0.5, y(hi)));
    }
    pts
}

/// A key's mark: a diamond `r` px from its centre to each corner.
fn diamond(c: Pos2, r: f32, fill: Color32, stroke: Stroke) -> egui::Shape {
    let corners = [Vec2::new(0.0, -r), Vec2::new(r, 0.0), Vec2::new(0.0, r), Vec2::new(-r, 0.0)];
    egui::Shape::convex_polygon(corners.map(|d| c + d).to_vec(), fill, stroke)
}

impl TimelineState {
    /// Paints the curves row: a zero line, each channel's synthesised curve faint and its final
    /// curve, the active layer's keyed curves with their keys (the selected ones filled) and
    /// the selected key's Bezier handles, the box being dragged, and the channel names.
    pub(super) fn paint_curves(
        &self,
        painter: &Painter,
        content: &Painter,
        plot: &Plot,
        input: &TimelineInput<'_>,
        visuals: &egui::Visuals,
    ) {
        let fps = input.clip.fps;
        let rect = plot.rect;
        content.line_segment(
            [Pos2::new(rect.left(), rect.center().y), Pos2::new(rect.right(), rect.center().y)],
            Stroke::new(1.0, visuals.faint_bg_color),
        );
        let layer = self.curve_editor.active(input.clip).map(|(_, l)| l);
        let keys_selected = self.selection == Selection::Keys;
        // A layer keying many channels would bury its keys under two frame curves each (and
        // cost a software renderer most of a frame): past BUSY_CHANNELS, only the chosen
        // channel and the watched FAPs draw them.
        let busy = plot.shown.len() > BUSY_CHANNELS;
        for s in &plot.shown {
            let keyed = s.curve.and_then(|c| layer?.curves.get(c));
            let chosen = self.curve_editor.channel.as_deref() == Some(s.channel.as_str());
            let frame_curves = !busy || keyed.is_none() || chosen;
            // The others, in a busy row, draw lighter: a thinner curve, sampled every 4 px, and
            // keys as dots.
            let light = busy && !chosen;
            if frame_curves && !input.base_frames.is_empty() {
                content.add(egui::Shape::line(
                    frame_line(plot, s, input.base_frames, fps),
                    Stroke::new(1.0, s.colour.gamma_multiply(0.35)),
                ));
            }
            let final_width = if keyed.is_some() { 1.0 } else { 1.5 };
            if frame_curves {
                content
                    .add(egui::Shape::line(frame_line(plot, s, input.frames, fps), Stroke::new(final_width, s.colour)));
            }
            let (Some(curve), Some(layer)) = (keyed, layer) else { continue };
            // The layer's own curve, sampled every 2 px over its keys; an additive layer holds
            // its end values beyond them, drawn thin (an override lets the synthesis through).
            let compiled = CompiledCurve::new(&curve.keys);
            let Some((first, last)) = compiled.span_secs() else { continue };
            let (first_x, last_x) = (plot.axis.x(f64::from(first)), plot.axis.x(f64::from(last)));
            if layer.mode == LayerMode::Additive {
                let held = Stroke::new(1.0, s.colour.gamma_multiply(0.6));
                for (from, to, t) in [(rect.left(), first_x, first), (last_x, rect.right(), last)] {
                    if to > from {
                        let y = plot.y(s, f64::from(compiled.value_at(t)));
                        content.line_segment([Pos2::new(from, y), Pos2::new(to, y)], held);
                    }
                }
            }
            let (a, b) = (rect.left().max(first_x), rect.right().min(last_x));
            let (step, width) = if light { (4.0, 1.0) } else { (2.0, 2.0) };
            let mut pts = Vec::new();
            let mut x = a;
            while x < b + step {
                let x_at = x.min(b);
                pts.push(Pos2::new(x_at, plot.y(s, f64::from(compiled.value_at(plot.axis.t(x_at) as f32)))));
                x += step;
            }
            content.add(egui::Shape::line(pts, Stroke::new(width, s.colour)));
            for (ki, k) in curve.keys.iter().enumerate() {
                let p = plot.key_pos(s, k);
                if !content.clip_rect().expand(6.0).contains(p) {
                    continue;
                }
                let selected = keys_selected && self.curve_editor.is_selected(&s.channel, k.time_secs);
                let fill = if selected { theme::KEY_SELECTED } else { s.colour };
                if light && !selected {
                    content.rect_filled(Rect::from_center_size(p, Vec2::splat(3.0)), 0.0, fill);
                    continue;
                }
                content.add(diamond(p, 5.0, fill, Stroke::new(1.0, theme::ON_FILL)));
                if selected && self.curve_editor.selected.len() == 1 {
                    for h in plot.handles(s, &curve.keys, ki).into_iter().flatten() {
                        content.line_segment([p, h], Stroke::new(1.0, theme::KEY_SELECTED));
                        content.rect_filled(Rect::from_center_size(h, Vec2::splat(6.0)), 1.0, theme::KEY_SELECTED);
                    }
                }
            }
        }
        if let Some(Drag::BoxSelect { origin, now, .. }) = &self.drag {
            let area = Rect::from_two_pos(*origin, *now);
            content.rect_filled(area, 0.0, theme::KEY_SELECTED.gamma_multiply(0.12));
            content.rect_stroke(area, 0.0, Stroke::new(1.0, theme::KEY_SELECTED), StrokeKind::Inside);
        }
        // Channel names, each in its curve's colour; the keyed ones marked.
        let mut y = rect.top() + 22.0;
        if let Some(l) = layer {
            painter.text(
                Pos2::new(plot.header_left + 6.0, y),
                Align2::LEFT_CENTER,
                format!("{} ({})", l.name, l.mode.name()),
                FontId::proportional(10.0),
                visuals.text_color(),
            );
            y += 12.0;
        }
        for s in &plot.shown {
            if y > rect.bottom() - 4.0 {
                break;
            }
            if s.curve.is_some() {
                painter.add(diamond(Pos2::new(plot.header_left + 9.0, y), 3.5, s.colour, Stroke::NONE));
            }
            painter.text(
                Pos2::new(plot.header_left + 16.0, y),
                Align2::LEFT_CENTER,
                &s.channel,
                FontId::proportional(10.0),
                s.colour,
            );
            y += 12.0;
        }
    }
}
