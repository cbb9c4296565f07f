//! Synthesis, the blending core: a clip becomes one `FapFrame` per frame. `Synthesizer::new`
//! compiles a validated clip once (episodes sorted and modulated, patterns built, phonemes turned
//! into a coarticulated viseme track, blink and gaze schedules drawn from the seed); after that
//! the frame at time t is a pure function of (clip, t):
//!
//! 1. u(t) = the episodes combined in H (emotion::dynamics), clamped to H;
//! 2. u~(t) = the affective pattern in force at t applied to u(t);
//! 3. emotion FAPs from the basic-emotion profiles (profiles), stage 1 of the blend;
//! 4. viseme FAPs from the coarticulated phoneme track (coarticulation), stage 2 with beta;
//! 5. blinks, gaze and head motion (nonverbal).

pub mod blend;
pub mod coarticulation;
mod felt;
pub mod layers;
pub mod nonverbal;
pub mod profiles;
pub mod simd;
pub mod viseme_profiles;

use crate::clip::model::{BlendRule, Clip, DerivedBlend, PhonemeSegment};
use crate::clip::validate::validate;
use crate::emotion::dynamics::{
    ReactionCurve, TimedEpisode, active_range, combine_range, dominant_axis, for_each_weight, modulation_factor,
};
use crate::emotion::pattern::CompiledPattern;
use crate::emotion::{EmotionVector, Hypercube};
use crate::mpeg4::fap::{FAP_COUNT, MOUTH_FAPS};
use crate::mpeg4::frame::FapFrame;
use crate::mpeg4::viseme::viseme_for;
use coarticulation::{CoarticulatedTrack, SpeechMouth};
use nonverbal::{NonVerbalCursor, NonVerbalSettings, NonVerbalTrack};
use profiles::ProfileBank;
use thiserror::Error;

pub use felt::{FrameEmotion, WarpStep};

/// Why a clip cannot be synthesised.
#[derive(Debug, Error, PartialEq)]
pub enum SynthError {
    /// The clip does not validate.
    #[error("the clip is not valid: {path}: {message}")]
    Invalid {
        /// Where.
        path: String,
        /// What.
        message: String,
    },
}

/// One layer's patterns over time: (time, pattern) keys, the first at time 0.
#[derive(Clone, Debug)]
struct LayerTrack {
    /// "personality", "mood" or "environment".
    name: &'static str,
    keys: Vec<(f32, CompiledPattern)>,
}

impl LayerTrack {
    fn is_identity(&self) -> bool {
        self.keys.iter().all(|(_, p)| p.is_identity())
    }

    fn apply(&self, u: EmotionVector, t: f32, gamma: f32) -> EmotionVector {
        let k = self.keys.partition_point(|(kt, _)| *kt <= t).saturating_sub(1);
        match (self.keys.get(k), self.keys.get(k + 1)) {
            (Some((t0, p0)), Some((t1, p1))) if t > *t0 => {
                p0.lerp_apply(p1, ((t - t0) / (t1 - t0)).clamp(0.0, 1.0), u, gamma)
            }
            (Some((_, p0)), _) => p0.apply(u, gamma),
            (None, _) => u,
        }
    }
}

/// The time-varying affective pattern: personality, then mood, then environment.
#[derive(Clone, Debug)]
struct AffectTimeline {
    layers: Vec<LayerTrack>,
}

impl AffectTimeline {
    fn new(clip: &Clip) -> Result<Self, SynthError> {
        let c = &clip.character;
        let invalid = |path: &str, e: crate::emotion::PatternError| SynthError::Invalid {
            path: path.into(),
            message: e.to_string(),
        };
        let mut layers = Vec::new();
        for (name, base, pick) in
            [("personality", &c.personality, 0usize), ("mood", &c.mood, 1), ("environment", &c.environment, 2)]
        {
            let mut keys =
                vec![(0.0f32, CompiledPattern::new(&base.pattern(clip.gamma).map_err(|e| invalid(name, e))?))];
            for key in &c.keys {
                let layer = [&key.personality, &key.mood, &key.environment][pick];
                if let Some(layer) = layer {
                    let p = CompiledPattern::new(&layer.pattern(clip.gamma).map_err(|e| invalid(name, e))?);
                    if key.time_secs <= 0.0 {
                        keys[0].1 = p;
                    } else {
                        keys.push((key.time_secs as f32, p));
                    }
                }
            }
            let track = LayerTrack { name, keys };
            if !track.is_identity() {
                layers.push(track);
            }
        }
        Ok(AffectTimeline { layers })
    }

    fn apply(&self, u: EmotionVector, t: f32, gamma: f32) -> EmotionVector {
        self.layers.iter().fold(u, |u, layer| layer.apply(u, t, gamma))
    }

    /// What each layer does to `u` at `t`, in order (the last step's `after` is `apply`'s result).
    fn steps(&self, u: EmotionVector, t: f32, gamma: f32) -> Vec<WarpStep> {
        let mut before = u;
        self.layers
            .iter()
            .map(|layer| {
                let after = layer.apply(before, t, gamma);
                let step = WarpStep { layer: layer.name, before, after };
                before = after;
                step
            })
            .collect()
    }
}

/// Cursors that make sequential sampling O(1) per frame. Any cursor gives the same frames.
#[derive(Clone, Debug, Default)]
pub struct FrameCursor {
    phoneme: usize,
    episodes: (usize, usize),
    nonverbal: NonVerbalCursor,
    layers: layers::LayerCursor,
}

/// A compiled clip that samples frames.
#[derive(Clone, Debug)]
pub struct Synthesizer {
    fps: f64,
    frame_count: u64,
    beta: f32,
    cube: Hypercube,
    transition_secs: f32,
    derived_blend: DerivedBlend,
    blend_rule: BlendRule,
    episodes: Vec<TimedEpisode>,
    longest_episode_secs: f32,
    affect: AffectTimeline,
    bank: ProfileBank,
    speech: CoarticulatedTrack,
    nonverbal: NonVerbalTrack,
    /// The channel layers over it all (the clip's `layers`, as picked).
    layers: layers::LayerStack,
    /// The jaw's and the lips' share of the visemes.
    articulation: layers::CompiledArticulation,
    /// Some phoneme has a strength of its own (the mouth is then clamped to its ranges).
    strengths: bool,
}

/// Everything computed for one frame, for inspection (the UI's curve view, tests).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameDetail {
    /// u(t), before the affective pattern.
    pub raw_emotion: EmotionVector,
    /// u~(t), after it.
    pub emotion: EmotionVector,
    /// The final frame.
    pub frame: FapFrame,
}

impl Synthesizer {
    /// Compiles a clip whose phoneme track is `phonemes` (the clip's inline segments or those of
    /// its phoneme file). Fails with the first validation error.
    pub fn new(clip: &Clip, phonemes: &[PhonemeSegment]) -> Result<Synthesizer, SynthError> {
        let report = validate(clip);
        if let Some(first) = report.errors.first() {
            return Err(SynthError::Invalid { path: first.path_text(), message: first.message.clone() });
        }
        let cube = Hypercube::new(clip.gamma)
            .map_err(|e| SynthError::Invalid { path: "gamma".into(), message: e.to_string() })?;
        let gamma = cube.gamma();
        let affect = AffectTimeline::new(clip)?;

        let mut episodes = Vec::with_capacity(clip.episodes.len());
        for (i, e) in clip.episodes.iter().enumerate() {
            let invalid = |m: String| SynthError::Invalid { path: format!("episodes[{i}]"), message: m };
            let (start, sustain) = e.start_and_sustain(clip.fps).ok_or_else(|| invalid("incomplete timing".into()))?;
            let target = e.emotion.vector().map_err(|err| invalid(err.to_string()))?.scaled(e.intensity as f32);
            let m = match dominant_axis(target) {
                Some(axis) => {
                    let mut only = [0.0f32; 4];
                    only[axis as usize] = target.get(axis);
                    let warped = affect.apply(EmotionVector(only), start as f32, gamma);
                    modulation_factor(target.get(axis), warped.get(axis))
                }
                None => 1.0,
            };
            episodes.push(TimedEpisode {
                start_secs: start as f32,
                curve: ReactionCurve {
                    onset_secs: e.onset_secs as f32,
                    sustain_secs: sustain as f32 * m,
                    decay_secs: e.decay_secs as f32 * m,
                    shape: e.shape,
                },
                target,
                mode: e.mode,
                source: i,
            });
        }
        episodes.sort_by(|a, b| a.start_secs.total_cmp(&b.start_secs));

        let alphabet = clip.phonemes.alphabet;
        let speech = CoarticulatedTrack::with_strengths(phonemes.iter().filter_map(|p| {
            let strength = clip.phonemes.strength_of(p) as f32;
            viseme_for(alphabet, p.phone()).map(|v| (p.start_secs() as f32, p.end_secs() as f32, v, strength))
        }));

        let strengths = speech.has_strengths();
        let content_end = episodes.iter().map(TimedEpisode::end_secs).fold(speech.end_secs(), f32::max) as f64;
        let duration = clip.duration_secs.unwrap_or(content_end).max(0.0);
        let frame_count = ((duration * clip.fps - 1e-6).ceil() as u64).max(1);

        let mut synth = Synthesizer {
            fps: clip.fps,
            frame_count,
            beta: clip.beta as f32,
            cube,
            transition_secs: clip.synthesis.transition_secs as f32,
            derived_blend: clip.synthesis.derived_blend,
            blend_rule: clip.synthesis.blend_rule,
            longest_episode_secs: episodes.iter().map(|e| e.curve.duration_secs()).fold(0.0, f32::max) + 1e-3,
            episodes,
            affect,
            bank: ProfileBank::new(),
            speech,
            nonverbal: NonVerbalTrack::default(),
            layers: layers::LayerStack::new(&clip.layers, &layers::LayerPick::Shown),
            articulation: layers::CompiledArticulation::new(&clip.articulation),
            strengths,
        };
        let nv = &clip.nonverbal;
        let settings = NonVerbalSettings {
            seed: clip.seed,
            blinks: nv.blinks,
            blink_rate_per_min: nv.blink_rate_per_min as f32,
            extra_blinks_secs: nv.extra_blinks_secs.iter().map(|t| *t as f32).collect(),
            removed_blinks_secs: nv.removed_blinks_secs.iter().map(|t| *t as f32).collect(),
            head_motion: nv.head_motion as f32,
            gaze: nv.gaze,
        };
        synth.nonverbal =
            NonVerbalTrack::new(&settings, (frame_count as f64 / clip.fps) as f32, |t| synth.emotion_at(t).1);
        Ok(synth)
    }

    /// The same synthesis carrying the layers `pick` chooses (an export's `--layers`).
    pub fn with_layers(mut self, clip: &Clip, pick: &layers::LayerPick) -> Synthesizer {
        self.layers = layers::LayerStack::new(&clip.layers, pick);
        self
    }

    /// Frames per second.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// Number of frames in the clip.
    pub fn frame_count(&self) -> u64 {
        self.frame_count
    }

    /// Length in seconds.
    pub fn duration_secs(&self) -> f64 {
        self.frame_count as f64 / self.fps
    }

    /// Time of a frame.
    pub fn frame_time_secs(&self, frame_index: u64) -> f64 {
        frame_index as f64 / self.fps
    }

    /// Blink start times (for the timeline).
    pub fn blink_times_secs(&self) -> &[f32] {
        self.nonverbal.blinks()
    }

    /// (u(t), u~(t)): the combined emotion before and after the affective pattern.
    pub fn emotion_at(&self, t_secs: f32) -> (EmotionVector, EmotionVector) {
        self.emotion_at_with(t_secs, &mut FrameCursor::default())
    }

    fn emotion_at_with(&self, t_secs: f32, cursor: &mut FrameCursor) -> (EmotionVector, EmotionVector) {
        active_range(&self.episodes, t_secs, self.longest_episode_secs, &mut cursor.episodes);
        let (from, upto) = cursor.episodes;
        let raw = self.cube.clamp(combine_range(&self.episodes[from..upto], t_secs, self.transition_secs));
        let warped = self.affect.apply(raw, t_secs, self.cube.gamma());
        (raw, warped)
    }

    /// Synthesises the frame at `t_secs` into `out`; returns (u(t), u~(t)).
    pub fn synthesize_into(
        &self,
        t_secs: f32,
        cursor: &mut FrameCursor,
        out: &mut FapFrame,
    ) -> (EmotionVector, EmotionVector) {
        let (raw, u) = self.emotion_at_with(t_secs, cursor);
        let present = self.bank.emotion_faps_into(u, self.derived_blend, &mut out.values);
        blend::stage1_in_place(present, out);
        let mut sampled = SpeechMouth::SILENT;
        let spoken = self.speech.sample_into(t_secs, &mut cursor.phoneme, &mut sampled);
        let articulated = spoken && (self.articulation.is_active() || self.strengths);
        if spoken && self.articulation.is_active() {
            self.articulation.scale_viseme(t_secs, &mut sampled.sum);
        }
        let mouth = spoken.then_some(&sampled);
        let speech_weight = mouth.map_or(0.0, SpeechMouth::speech_weight);
        match self.blend_rule {
            BlendRule::Paper => {
                let vis = mouth.filter(|m| m.in_speech).map(|m| {
                    let shape = m.shape();
                    let mut v = [0.0f32; FAP_COUNT];
                    for (k, &fap) in MOUTH_FAPS.iter().enumerate() {
                        v[fap as usize - 1] = shape[k];
                    }
                    v
                });
                *out = blend::stage2(out, vis.as_ref(), self.beta);
            }
            BlendRule::Smooth => {
                let strength = u.axes().iter().fold(0.0f32, |a, x| a.max(x.abs()));
                if let Some(m) = mouth {
                    blend::blend_mouth(out, &m.sum, m.inv_speech(), speech_weight, self.beta, strength);
                }
            }
        }
        if articulated {
            layers::CompiledArticulation::clamp_mouth(out);
        }
        self.nonverbal.apply(out, t_secs, u, speech_weight, &mut cursor.nonverbal);
        // Emotion FAPs come clamped and every blend is a convex combination of in-range values,
        // so only the FAPs non-verbal motion adds to (lids, eyes, head) can leave their range.
        self.bank.clamp_nonverbal(&mut out.values);
        // The animator's layers last, then the limits of each FAP they touch.
        if !self.layers.is_empty() {
            self.layers.apply_from(t_secs, out, &mut cursor.layers);
        }
        (raw, u)
    }

    /// The frame at `t_secs` with its intermediate values.
    pub fn detail_at(&self, t_secs: f32, cursor: &mut FrameCursor) -> FrameDetail {
        let mut frame = FapFrame::NEUTRAL;
        let (raw_emotion, emotion) = self.synthesize_into(t_secs, cursor, &mut frame);
        FrameDetail { raw_emotion, emotion, frame }
    }

    /// The frame at `t_secs`.
    pub fn frame_at(&self, t_secs: f32, cursor: &mut FrameCursor) -> FapFrame {
        let mut frame = FapFrame::NEUTRAL;
        self.synthesize_into(t_secs, cursor, &mut frame);
        frame
    }

    /// The frame with index `frame_index` (time = index / fps).
    pub fn frame(&self, frame_index: u64) -> FapFrame {
        self.frame_at(self.frame_time_secs(frame_index) as f32, &mut FrameCursor::default())
    }

    /// Every frame of the clip, in order, into `out` (cleared first).
    pub fn render_into(&self, out: &mut Vec<FapFrame>) {
        out.clear();
        out.reserve(self.frame_count as usize);
        let mut cursor = FrameCursor::default();
        // Each frame is written to the buffer once (no zero-fill first): long clips are bound by
        // memory traffic as much as by arithmetic.
        out.extend((0..self.frame_count).map(|i| {
            let mut frame = FapFrame::NEUTRAL;
            self.synthesize_into(self.frame_time_secs(i) as f32, &mut cursor, &mut frame);
            frame
        }));
    }

    /// Each frame's emotion and the episodes that make it, in frame order.
    pub fn emotion_track(&self) -> Vec<FrameEmotion> {
        let mut cursor = FrameCursor::default();
        (0..self.frame_count)
            .map(|i| {
                let t = self.frame_time_secs(i) as f32;
                let (authored, emotion) = self.emotion_at_with(t, &mut cursor);
                let warp = self.affect.steps(authored, t, self.cube.gamma());
                let (from, upto) = cursor.episodes;
                let mut felt = Vec::new();
                for_each_weight(&self.episodes[from..upto], t, self.transition_secs, |e, weight, envelope| {
                    // Ranked by how much the episode moves the face: weight times its strongest axis.
                    let strength = e.target.axes().iter().fold(0.0f32, |m, a| m.max(a.abs()));
                    if weight * strength > 1e-4 {
                        felt.push((e.source, weight * strength, weight / envelope));
                    }
                });
                felt.sort_by(|a, b| b.1.total_cmp(&a.1));
                let episodes = felt.into_iter().map(|(i, _, share)| (i, share)).collect();
                FrameEmotion { emotion, authored, warp, episodes }
            })
            .collect()
    }

    /// Every frame of the clip.
    pub fn render(&self) -> Vec<FapFrame> {
        let mut out = Vec::new();
        self.render_into(&mut out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clip::model::{EmotionSpec, Episode};
    use crate::mpeg4::FapId;

    fn fap(n: u8) -> usize {
        FapId::new(n).unwrap().index()
    }

    fn clip() -> Clip {
        let mut c = Clip::new(25.0);
        c.nonverbal.blinks = false;
        c.nonverbal.gaze = false;
        c.nonverbal.head_motion = 0.0;
        c
    }

    #[test]
    fn the_articulation_scales_the_visemes_jaw_and_lips_by_their_shares_and_keys() {
        use crate::clip::layers::Key;
        let doc =
            crate::clip::load_clip(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/demo.toml"))
                .unwrap();
        let mut c = clip();
        c.fps = 25.0;
        c.phonemes.alphabet = doc.clip.phonemes.alphabet;
        let phonemes = doc.phonemes;
        let frames = |c: &Clip| Synthesizer::new(c, &phonemes).unwrap().render();
        let plain = frames(&c);
        let (jaw, corner) = (fap(3), fap(6));
        let spoken: Vec<usize> = (0..plain.len()).filter(|&i| plain[i].values[jaw].abs() > 50.0).collect();
        assert!(spoken.len() > 20);
        c.articulation.jaw = 0.5;
        let soft = frames(&c);
        for &i in &spoken {
            assert!((soft[i].values[jaw] - 0.5 * plain[i].values[jaw]).abs() <= 1.0, "frame {i}: half the jaw");
            assert_eq!(soft[i].values[corner], plain[i].values[corner], "frame {i}: the lips as they were");
        }
        c.articulation.jaw = 1.0;
        c.articulation.lips = 0.0;
        let mumbled = frames(&c);
        assert!(spoken.iter().all(|&i| mumbled[i].values[jaw] == plain[i].values[jaw]));
        assert!(spoken.iter().all(|&i| mumbled[i].values[corner].abs() < 1e-3), "no lip motion at 0");
        // Keyed: full early, none from 5 s on.
        c.articulation.lips = 1.0;
        c.articulation.jaw_keys = vec![Key::new(4.0, 1.0), Key::new(5.0, 0.0)];
        let keyed = frames(&c);
        for &i in &spoken {
            let want = if i < 100 {
                plain[i].values[jaw]
            } else if i >= 125 {
                0.0
            } else {
                continue;
            };
            assert!((keyed[i].values[jaw] - want).abs() <= 1.0, "frame {i}");
        }
        // Past 1 the jaw opens wider, never past its limit.
        c.articulation.jaw_keys.clear();
        c.articulation.jaw = 3.0;
        let (_, hi) = crate::mpeg4::fap::plausible_range(FapId::new(3).unwrap());
        let strong = frames(&c);
        assert!(spoken.iter().all(|&i| strong[i].values[jaw] >= plain[i].values[jaw] && strong[i].values[jaw] <= hi));
    }

    #[test]
    fn joy_raises_the_lip_corners_during_its_sustain() {
        let mut c = clip();
        c.episodes.push(Episode::at(EmotionSpec::Named("joy".into()), 0.5, 0.2, 1.0, 0.3));
        let s = Synthesizer::new(&c, &[]).unwrap();
        assert_eq!(s.frame_count(), 50);
        assert_eq!(s.frame(0).values[fap(12)], 0.0);
        assert_eq!(s.frame(25).values[fap(12)], 156.0);
    }

    #[test]
    fn an_emotion_set_on_a_range_is_what_the_range_shows_and_the_track_says_so() {
        let mut c = clip();
        let mut grief = Episode::at(EmotionSpec::Named("grief".into()), 0.0, 0.1, 0.0, 0.1);
        grief.start_secs = None;
        grief.sustain_secs = None;
        grief.frames = Some([25, 75]);
        grief.mode = crate::emotion::EpisodeMode::Override;
        let surprise = Episode::at(EmotionSpec::Named("amazement".into()), 1.5, 0.1, 2.0, 0.2);
        c.episodes = vec![grief, surprise];
        let synth = Synthesizer::new(&c, &[]).unwrap();
        let track = synth.emotion_track();
        assert_eq!(track.len() as u64, synth.frame_count());
        // Frame 60 (2.4 s): inside the range and inside the later surprise.
        let f = &track[60];
        assert!(f.emotion.axes()[0] < -1.0 && f.emotion.axes()[3].abs() < 1e-6, "{f:?}");
        assert_eq!(f.lead(), Some(0));
        assert_eq!(f.episodes, [(0, 1.0)], "the surprise is covered there");
        // Past the range the surprise shapes the face, in full.
        let after = &track[90];
        assert_eq!(after.lead(), Some(1));
        assert!(after.emotion.axes()[3] > 1.0);
        assert!(track[10].episodes.is_empty() && track[10].emotion.axes() == [0.0; 4]);
        // The same emotions as the frames are made from.
        for (i, f) in track.iter().enumerate() {
            assert_eq!(f.emotion, synth.emotion_at(synth.frame_time_secs(i as u64) as f32).1);
        }
    }

    #[test]
    fn random_access_equals_sequential_rendering() {
        let mut c = Clip::new(25.0);
        c.seed = 11;
        c.episodes.push(Episode::at(EmotionSpec::Named("love".into()), 0.2, 0.3, 2.0, 0.5));
        let phonemes: Vec<PhonemeSegment> = ["SIL", "HH", "AH", "L", "OW", "SIL"]
            .iter()
            .enumerate()
            .map(|(i, p)| PhonemeSegment(i as f64 * 0.15, (i + 1) as f64 * 0.15, p.to_string()))
            .collect();
        let s = Synthesizer::new(&c, &phonemes).unwrap();
        let all = s.render();
        for i in (0..all.len()).rev() {
            assert_eq!(s.frame(i as u64), all[i], "frame {i}");
        }
    }

    #[test]
    fn the_affective_pattern_warps_the_emotion() {
        let mut c = clip();
        c.episodes.push(Episode::at(EmotionSpec::Named("joy".into()), 0.0, 0.1, 2.0, 0.1));
        c.character.environment = crate::emotion::AffectLayer::Formal { level: 1.0 };
        let s = Synthesizer::new(&c, &[]).unwrap();
        let (raw, warped) = s.emotion_at(1.0);
        assert_eq!(raw.axes()[0], 1.0);
        assert!((warped.axes()[0] - 0.4).abs() < 1e-5);
        // Attenuated emotions linger less: sustain x 0.5 (clamped), so it ends earlier.
        assert_eq!(s.emotion_at(1.3).0.axes()[0], 0.0);
    }
}
