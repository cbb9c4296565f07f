//! The timeline's pure side: where an episode's corners are and how a drag reshapes it, phoneme
//! boundaries, the lanes episodes stack in, the result track's runs and the episodes each frame
//! covers, and the labels the tracks write. No painting here: `timeline` draws what these say.

use super::{EpisodePart, LANE_HEIGHT};
use crate::clip::model::PhonemeTrack;
use crate::clip::{Clip, EmotionSpec, Episode, PhonemeSegment};
use crate::emotion::names::name_of;
use crate::mpeg4::PhoneAlphabet;
use crate::mpeg4::viseme::viseme_for;
use crate::synth::FrameEmotion;

/// The narrowest an emotion lane gets before the lanes scroll instead.
pub const MIN_LANE_PX: f32 = 20.0;
/// Where the emotion lanes sit: their height, and how far they are scrolled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneLayout {
    /// Height of one lane.
    pub lane_px: f32,
    /// How far the lanes are scrolled up.
    pub scroll_px: f32,
}

impl LaneLayout {
    /// Lanes in a row `row_px` high: as tall as [`LANE_HEIGHT`] when they fit, narrower down to
    /// [`MIN_LANE_PX`], and then scrolled by `scroll_px` (kept in range).
    pub fn new(lane_count: usize, row_px: f32, scroll_px: f32) -> LaneLayout {
        let n = lane_count.max(1) as f32;
        let lane_px = (row_px / n).clamp(MIN_LANE_PX, LANE_HEIGHT);
        let overflow = (lane_px * n - row_px).max(0.0);
        LaneLayout { lane_px, scroll_px: scroll_px.clamp(0.0, overflow) }
    }

    /// The top of lane `lane` below the row's top.
    pub fn top(&self, lane: usize) -> f32 {
        lane as f32 * self.lane_px - self.scroll_px
    }
}

/// What the phoneme track writes on each phoneme.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum PhonemeLabels {
    /// The phone as the track has it (`tS`, `AH0`).
    #[default]
    Phones,
    /// Its MPEG-4 viseme (`CH`, `aa`).
    Visemes,
    /// Rhubarb's and the Hanna-Barbera mouth shapes animators draw (`A`..`H`, `X` at rest).
    MouthShapes,
}

impl PhonemeLabels {
    /// Every mode, in the order the toolbar offers them.
    pub const ALL: [PhonemeLabels; 3] = [PhonemeLabels::Phones, PhonemeLabels::Visemes, PhonemeLabels::MouthShapes];

    /// The mode's name in the toolbar.
    pub fn name(self) -> &'static str {
        match self {
            PhonemeLabels::Phones => "phones",
            PhonemeLabels::Visemes => "visemes",
            PhonemeLabels::MouthShapes => "mouth shapes",
        }
    }

    /// The label of one phone of `alphabet`.
    pub fn label(self, alphabet: PhoneAlphabet, phone: &str) -> String {
        match self {
            PhonemeLabels::Phones => phone.to_string(),
            PhonemeLabels::Visemes => viseme_for(alphabet, phone).map_or_else(|| "?".into(), |v| v.name().to_string()),
            PhonemeLabels::MouthShapes => {
                crate::phonemes::files::rhubarb_shape(&crate::clip::io::arpabet_phone(alphabet, phone)).to_string()
            }
        }
    }
}

/// Snaps a time to the nearest frame.
pub fn snap_secs(t: f64, fps: f64) -> f64 {
    (t * fps).round() / fps
}

/// Where an episode's corners are: start, end of onset, start of decay, end (seconds).
pub fn episode_knees(e: &Episode, fps: f64) -> Option<[f64; 4]> {
    let (start, sustain) = e.start_and_sustain(fps)?;
    Some([start, start + e.onset_secs, start + e.onset_secs + sustain, start + e.onset_secs + sustain + e.decay_secs])
}

/// The episode after dragging `part` to time `t` (the pointer started at `grab`). Frame-range
/// episodes stay frame ranges. Durations never go below zero.
pub fn drag_episode(original: &Episode, part: EpisodePart, grab: f64, t: f64, fps: f64) -> Episode {
    let mut e = original.clone();
    let Some([s, o, d, end]) = episode_knees(original, fps) else { return e };
    let frame = |x: f64| (x * fps).round().max(0.0) as u64;
    match part {
        EpisodePart::Body => {
            let shift = (t - grab).max(-s);
            match original.frames {
                Some([a, b]) => {
                    let df = (shift * fps).round() as i64;
                    e.frames = Some([(a as i64 + df).max(0) as u64, (b as i64 + df).max(0) as u64]);
                }
                None => e.start_secs = Some(s + shift),
            }
        }
        EpisodePart::Start => {
            let new_s = t.clamp(0.0, o);
            match original.frames {
                Some([_, b]) => {
                    e.frames = Some([frame(new_s).min(b), b]);
                }
                None => {
                    e.start_secs = Some(new_s);
                }
            }
            // The onset knee stays where it was when possible.
            e.onset_secs = (o - new_s).max(0.0);
        }
        EpisodePart::Onset => {
            let knee = t.clamp(s, d);
            e.onset_secs = knee - s;
            if original.frames.is_none() {
                e.sustain_secs = Some(d - knee);
            }
        }
        EpisodePart::Decay => {
            let knee = t.clamp(o, end);
            e.decay_secs = end - knee;
            if original.frames.is_none() {
                e.sustain_secs = Some(knee - o);
            }
        }
        EpisodePart::End => {
            let new_end = t.max(d);
            match original.frames {
                Some([a, _]) => {
                    let b = frame(new_end).max(a);
                    e.frames = Some([a, b]);
                    e.decay_secs = (b as f64 / fps - d).max(0.0);
                }
                None => e.decay_secs = new_end - d,
            }
        }
    }
    e
}

/// The phonemes after moving the boundary between segment `index` and the next to `t`
/// (kept inside both segments).
pub fn move_boundary(segments: &[PhonemeSegment], index: usize, t: f64) -> Vec<PhonemeSegment> {
    let mut out = segments.to_vec();
    if index + 1 >= out.len() {
        return out;
    }
    let lo = out[index].0 + 0.005;
    let hi = out[index + 1].1 - 0.005;
    if hi <= lo {
        return out;
    }
    let t = t.clamp(lo, hi);
    out[index].1 = t;
    out[index + 1].0 = t;
    out
}

/// A phoneme track holding `segments` inline (edits from the timeline always inline the track).
pub fn inline_track(alphabet: PhoneAlphabet, segments: Vec<PhonemeSegment>) -> PhonemeTrack {
    PhonemeTrack { alphabet, segments, ..PhonemeTrack::default() }
}

/// `track` after a hand edit gave it `segments`: inline, in the track's alphabet, and still
/// holding the words it was made from (a moved boundary does not change what was said).
pub fn edited_track(track: &PhonemeTrack, segments: Vec<PhonemeSegment>) -> PhonemeTrack {
    PhonemeTrack {
        words: track.words.clone(),
        strengths: track.strengths.clone(),
        ..inline_track(track.alphabet, segments)
    }
}

/// How much of its lane an episode's envelope fills: the square root of its strongest axis over
/// g, so that a mild emotion still shows and g fills the lane.
pub fn envelope_height(axes: [f64; 4], gamma: f64) -> f32 {
    let strongest = axes.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    ((strongest / gamma).clamp(0.0, 1.0).sqrt() as f32).max(0.15)
}

/// An episode's title on the timeline: its label with its emotion, or its emotion alone (the
/// name it was given when it has one and full intensity).
pub fn episode_title(e: &Episode) -> String {
    let axes = e.emotion.axes().unwrap_or([0.0; 4]).map(|a| a * e.intensity);
    let emotion = match &e.emotion {
        EmotionSpec::Named(n) if (e.intensity - 1.0).abs() < 1e-9 => n.clone(),
        _ => name_of(crate::emotion::EmotionVector(axes.map(|a| a as f32))).primary_text(),
    };
    match e.label.as_deref().filter(|l| !l.is_empty()) {
        Some(l) => format!("{l} ({emotion})"),
        None => emotion,
    }
}

/// A run of frames with one emotion name and one leading episode, for the result track.
#[derive(Clone, Debug, PartialEq)]
pub struct ResultRun {
    /// First frame.
    pub first: usize,
    /// One past the last frame.
    pub end: usize,
    /// The name of the emotion on the face ("neutral" when none).
    pub name: String,
    /// The mean emotion over the run.
    pub axes: [f64; 4],
    /// Its strongest axis.
    pub strength: f32,
    /// The episode that shapes the run most, by index in the clip.
    pub lead: Option<usize>,
}

/// Splits the frames into runs of one name and one leading episode.
pub fn result_runs(emotions: &[FrameEmotion]) -> Vec<ResultRun> {
    let mut runs: Vec<ResultRun> = Vec::new();
    let mut sum = [0.0f64; 4];
    for (i, f) in emotions.iter().enumerate() {
        let name = name_of(f.emotion).primary_text();
        let lead = f.lead();
        let a = f.emotion.axes().map(f64::from);
        match runs.last_mut() {
            Some(r) if r.name == name && r.lead == lead => {
                r.end = i + 1;
                for j in 0..4 {
                    sum[j] += a[j];
                }
            }
            _ => {
                if let Some(r) = runs.last_mut() {
                    finish_run(r, sum);
                }
                sum = a;
                runs.push(ResultRun { first: i, end: i + 1, name, axes: a, strength: 0.0, lead });
            }
        }
    }
    if let Some(r) = runs.last_mut() {
        finish_run(r, sum);
    }
    runs
}

fn finish_run(r: &mut ResultRun, sum: [f64; 4]) {
    let n = (r.end - r.first) as f64;
    r.axes = sum.map(|a| a / n);
    r.strength = r.axes.iter().fold(0.0f64, |m, a| m.max(a.abs())) as f32;
}

/// A run's label: its emotion and the episode that shapes it, counted from 1.
pub(super) fn run_label(run: &ResultRun) -> String {
    match run.lead {
        Some(i) => format!("{} (episode {})", run.name, i + 1),
        None => run.name.clone(),
    }
}

/// The result track's tooltip for one frame: the emotion, its intensity, what the character's
/// personality, mood and environment make of the authored emotion, and every episode felt.
pub fn frame_summary(frame: u64, f: &FrameEmotion, clip: &Clip) -> String {
    let strength = f.emotion.axes().iter().fold(0.0f32, |m, a| m.max(a.abs()));
    let mut text = format!("Frame {frame}: {} ({strength:.2})", name_of(f.emotion));
    // Why the face shows something other than what the episodes author.
    if let Some(why) = f.warp_words() {
        text.push_str(&format!("\n{why} ({:.0}% of it is the character's)", f.warp_share() * 100.0));
    }
    for (i, share) in &f.episodes {
        let mode = clip.episodes.get(*i).map_or(String::new(), |e| format!("{:?}", e.mode).to_lowercase());
        text.push_str(&format!("\nepisode {} ({mode}): {:.0}% shows", i + 1, share * 100.0));
    }
    text
}

/// The frame runs `[first, end)` inside episode `index`'s span (knees `k`) where less than half
/// of it shows: another episode covers it there.
pub fn covered_runs(emotions: &[FrameEmotion], index: usize, k: [f64; 4], fps: f64) -> Vec<(usize, usize)> {
    let (first, end) = (((k[0] * fps).ceil().max(0.0)) as usize, ((k[3] * fps).floor().max(0.0)) as usize);
    let mut out: Vec<(usize, usize)> = Vec::new();
    for (f, frame) in emotions.iter().enumerate().take(end).skip(first) {
        let share = frame.episodes.iter().find(|e| e.0 == index).map_or(0.0, |e| e.1);
        // The envelope's own rise and fall are not a cover.
        let inside = (f as f64 / fps) > k[0] + 0.5 / fps && (f as f64 / fps) < k[3] - 0.5 / fps;
        if share < 0.5 && inside {
            match out.last_mut() {
                Some(run) if run.1 == f => run.1 = f + 1,
                _ => out.push((f, f + 1)),
            }
        }
    }
    out
}

/// Assigns episodes to lanes so overlapping blocks stack.
pub(super) fn lanes(clip: &Clip) -> (Vec<usize>, usize) {
    let mut lane_end: Vec<f64> = Vec::new();
    let mut out = Vec::with_capacity(clip.episodes.len());
    for e in &clip.episodes {
        let Some([s, _, _, end]) = episode_knees(e, clip.fps) else {
            out.push(0);
            continue;
        };
        let lane = lane_end.iter().position(|&le| le <= s + 1e-9).unwrap_or(lane_end.len());
        if lane == lane_end.len() {
            lane_end.push(end);
        } else {
            lane_end[lane] = end;
        }
        out.push(lane);
    }
    let count = lane_end.len().max(2);
    (out, count)
}
