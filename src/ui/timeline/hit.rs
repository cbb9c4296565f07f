//! Hit-testing the timeline: which row, item and handle a point of it falls on.

use eframe::egui::{Pos2, Rect};

use super::{Axis, EpisodePart, HANDLE_PX, LaneLayout, TimelineInput, episode_knees};

/// Where the timeline's rows and lanes are this frame.
pub(super) struct Geometry<'a> {
    pub axis: Axis,
    pub ruler: Rect,
    pub phon: Rect,
    pub emo: Rect,
    pub affect: Rect,
    pub blink: Rect,
    /// Each episode's lane.
    pub lane_of: &'a [usize],
    pub layout: LaneLayout,
    pub fps: f64,
}

#[derive(Clone, Copy, Debug)]
pub(super) enum Row {
    Emotion,
    Phonemes,
    Affect,
    Blinks,
    Curves,
    Other,
}

#[derive(Clone, Copy, Debug)]
pub(super) enum Hit {
    Nothing,
    Ruler,
    Episode(usize, EpisodePart),
    Boundary(usize),
    Phoneme(usize),
    AffectKey(usize),
    ExtraBlink(usize),
    AutoBlink(f64),
    /// Key `.1` of curve `.0` of the active layer.
    CurveKey(usize, usize),
    /// A handle of that key.
    CurveHandle(usize, usize, super::Side),
    Empty(Row, f64),
}

/// What is under `p`.
pub(super) fn hit_at(g: &Geometry<'_>, input: &TimelineInput<'_>, p: Pos2) -> Hit {
    if p.x < g.axis.left {
        return Hit::Nothing;
    }
    let t = g.axis.t(p.x);
    if g.ruler.contains(p) {
        return Hit::Ruler;
    }
    if g.emo.contains(p) {
        for (i, e) in input.clip.episodes.iter().enumerate().rev() {
            let Some(k) = episode_knees(e, g.fps) else { continue };
            let lane = g.lane_of.get(i).copied().unwrap_or(0);
            let top = g.emo.top() + g.layout.top(lane);
            if p.y < top || p.y > top + g.layout.lane_px {
                continue;
            }
            let xs = k.map(|s| g.axis.x(s));
            let near = |x: f32| (p.x - x).abs() <= HANDLE_PX;
            let part = if near(xs[0]) {
                EpisodePart::Start
            } else if near(xs[3]) {
                EpisodePart::End
            } else if near(xs[1]) {
                EpisodePart::Onset
            } else if near(xs[2]) {
                EpisodePart::Decay
            } else if p.x > xs[0] && p.x < xs[3] {
                EpisodePart::Body
            } else {
                continue;
            };
            return Hit::Episode(i, part);
        }
        return Hit::Empty(Row::Emotion, t);
    }
    if g.phon.contains(p) {
        for (i, pair) in input.phonemes.windows(2).enumerate() {
            if (pair[0].1 - pair[1].0).abs() < 1e-6 && (p.x - g.axis.x(pair[0].1)).abs() <= HANDLE_PX {
                return Hit::Boundary(i);
            }
        }
        if let Some(i) = input.phonemes.iter().position(|s| t >= s.0 && t < s.1) {
            return Hit::Phoneme(i);
        }
        return Hit::Empty(Row::Phonemes, t);
    }
    if g.affect.contains(p) {
        if let Some(i) = input.clip.character.keys.iter().position(|k| (g.axis.x(k.time_secs) - p.x).abs() <= 7.0) {
            return Hit::AffectKey(i);
        }
        return Hit::Empty(Row::Affect, t);
    }
    if g.blink.contains(p) {
        if let Some(i) = input.clip.nonverbal.extra_blinks_secs.iter().position(|b| (g.axis.x(*b) - p.x).abs() <= 5.0) {
            return Hit::ExtraBlink(i);
        }
        if let Some(b) = input.blinks_secs.iter().find(|b| (g.axis.x(f64::from(**b)) - p.x).abs() <= 4.0) {
            return Hit::AutoBlink(f64::from(*b));
        }
        return Hit::Empty(Row::Blinks, t);
    }
    Hit::Empty(Row::Other, t)
}
