//! The authored document: `Clip` and its parts, exactly as a clip script (TOML) spells them.
//! Serde field order is the canonical file order; `script` reads and writes it, `validate`
//! checks what serde cannot, `compile` (in `synth`) turns it into something fast to sample.

use crate::emotion::{AffectLayer, CurveShape, EmotionError, EmotionVector, EpisodeMode, parse_name};
use crate::mpeg4::PhoneAlphabet;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The clip format version this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;

fn default_beta() -> f64 {
    0.65
}
fn default_gamma() -> f64 {
    crate::emotion::DEFAULT_GAMMA
}
fn default_intensity() -> f64 {
    1.0
}
fn default_transition() -> f64 {
    0.4
}
fn default_instability() -> f64 {
    1.0
}
fn default_true() -> bool {
    true
}
fn default_blink_rate() -> f64 {
    17.0
}
fn default_one() -> f64 {
    1.0
}
fn default_onset() -> f64 {
    0.25
}
fn default_decay() -> f64 {
    0.5
}

/// A whole clip: settings, character, emotion episodes, phonemes and non-verbal settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Clip {
    /// Script format version; must be [`FORMAT_VERSION`].
    pub format_version: u32,
    /// A display name.
    #[serde(default)]
    pub name: String,
    /// Frames per second of the animation.
    pub fps: f64,
    /// Length; when absent, the end of the last episode or phoneme.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_secs: Option<f64>,
    /// Viseme weight beta of the second blend stage, 0..=1 (paper section 7).
    #[serde(default = "default_beta")]
    pub beta: f64,
    /// Hypercube bound g >= 1.
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// Seed of every random non-verbal motion.
    #[serde(default)]
    pub seed: u64,
    /// Audio file, relative to the clip file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub audio: Option<String>,
    /// Face mesh (OBJ, with its `NAME.fp.json` map beside it), relative to the clip file; the
    /// bundled head when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub face: Option<String>,
    /// How emotions and visemes are blended.
    #[serde(default)]
    pub synthesis: SynthesisSettings,
    /// The character's affective pattern.
    #[serde(default)]
    pub character: Character,
    /// Emotion episodes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub episodes: Vec<Episode>,
    /// The phoneme track.
    #[serde(default)]
    pub phonemes: PhonemeTrack,
    /// Blinks, head and gaze motion.
    #[serde(default)]
    pub nonverbal: NonVerbal,
    /// How strongly speech is articulated: the jaw's and the lips' share of the visemes.
    #[serde(default, skip_serializing_if = "super::layers::Articulation::is_default")]
    pub articulation: super::layers::Articulation,
    /// Channel layers keyed by hand over the synthesis, applied in order (`clip::layers`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub layers: Vec<super::layers::Layer>,
}

impl Clip {
    /// An empty clip at `fps` with default settings.
    pub fn new(fps: f64) -> Clip {
        Clip {
            format_version: FORMAT_VERSION,
            name: String::new(),
            fps,
            duration_secs: None,
            beta: default_beta(),
            gamma: default_gamma(),
            seed: 0,
            audio: None,
            face: None,
            synthesis: SynthesisSettings::default(),
            character: Character::default(),
            episodes: Vec::new(),
            phonemes: PhonemeTrack::default(),
            nonverbal: NonVerbal::default(),
            articulation: super::layers::Articulation::default(),
            layers: Vec::new(),
        }
    }
}

impl Clip {
    /// The clip retimed to last `new_secs` instead of `old_secs` (fitting it to new speech):
    /// every episode (start, onset, sustain, decay, or its frame range), affect key, hand-placed
    /// or removed blink and layer key moves and stretches by `new_secs / old_secs`, and the length
    /// is set to `new_secs`. The phoneme track is left as it is (it is the new speech).
    pub fn stretched(&self, old_secs: f64, new_secs: f64) -> Clip {
        let k = if old_secs > 0.0 && new_secs > 0.0 { new_secs / old_secs } else { 1.0 };
        let mut clip = self.clone();
        for e in &mut clip.episodes {
            e.start_secs = e.start_secs.map(|t| t * k);
            e.sustain_secs = e.sustain_secs.map(|t| t * k);
            e.frames = e.frames.map(|f| f.map(|i| (i as f64 * k).round() as u64));
            e.onset_secs *= k;
            e.decay_secs *= k;
        }
        for key in &mut clip.character.keys {
            key.time_secs *= k;
        }
        for t in clip.nonverbal.extra_blinks_secs.iter_mut().chain(&mut clip.nonverbal.removed_blinks_secs) {
            *t *= k;
        }
        // Keys made by hand move with what they were keyed to.
        for key in clip.articulation.jaw_keys.iter_mut().chain(&mut clip.articulation.lips_keys) {
            key.time_secs *= k;
        }
        for layer in &mut clip.layers {
            let curves = layer.curves.iter_mut().map(|c| &mut c.keys);
            for key in std::iter::once(&mut layer.weight_keys).chain(curves).flatten() {
                key.time_secs *= k;
                for handle in [&mut key.left, &mut key.right].into_iter().flatten() {
                    handle[0] *= k;
                }
            }
        }
        clip.duration_secs = Some(new_secs);
        clip
    }
}

/// How derived emotions combine into one FAP vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DerivedBlend {
    /// The paper's rule: the plain mean of the scaled profiles of every present axis.
    PaperMean,
    /// Each present axis weighted by its share of the total intensity: continuous when an axis
    /// fades in or out (the paper's mean halves the face the moment a second axis appears).
    #[default]
    IntensityWeighted,
}

/// The second-stage (emotion x viseme) rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BlendRule {
    /// Section 7 exactly: a mouth FAP is (1 - beta) emotion + beta viseme whenever any emotion
    /// is present and a phoneme is spoken, the viseme alone when no emotion is, the emotion alone
    /// in silence. The mouth jumps at every pause and at every emotion onset.
    Paper,
    /// The same rule made continuous (the default): the viseme's share fades with the speech
    /// share of the coarticulation and the emotion's share with its strength (full at 0.25), so
    /// steady speech blends exactly as `paper` does and nothing jumps.
    #[default]
    Smooth,
}

/// Blend settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthesisSettings {
    /// Derived-emotion rule.
    #[serde(default)]
    pub derived_blend: DerivedBlend,
    /// Emotion/viseme rule.
    #[serde(default)]
    pub blend_rule: BlendRule,
    /// Crossfade time between consecutive `blend` episodes.
    #[serde(default = "default_transition")]
    pub transition_secs: f64,
    /// Opposite families swapped faster than this are reported as instability.
    #[serde(default = "default_instability")]
    pub instability_secs: f64,
}

impl Default for SynthesisSettings {
    fn default() -> Self {
        SynthesisSettings {
            derived_blend: DerivedBlend::default(),
            blend_rule: BlendRule::default(),
            transition_secs: default_transition(),
            instability_secs: default_instability(),
        }
    }
}

/// The character's affective pattern: personality, then mood, then environment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Character {
    /// Personality layer (usually `big-five`).
    #[serde(default)]
    pub personality: AffectLayer,
    /// Mood layer (usually `thayer`).
    #[serde(default)]
    pub mood: AffectLayer,
    /// Environment layer (`formal`, `intimate`).
    #[serde(default)]
    pub environment: AffectLayer,
    /// Changes over time: each key sets some layers at a time; layers interpolate between keys.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub keys: Vec<AffectKey>,
}

/// A keyframe of the affective pattern.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AffectKey {
    /// When the layers given here are fully in force.
    pub time_secs: f64,
    /// New personality.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub personality: Option<AffectLayer>,
    /// New mood.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mood: Option<AffectLayer>,
    /// New environment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment: Option<AffectLayer>,
}

/// An emotion given by name or by vector.
#[derive(Clone, Debug, PartialEq)]
pub enum EmotionSpec {
    /// A name from Tables 1/2 or the composite grammar ("love with a hint of surprise").
    Named(String),
    /// A point (ax, ay, az, aw) of H.
    Vector([f64; 4]),
}

impl EmotionSpec {
    /// The vector (names use their canonical intensities). Range is checked by validation.
    pub fn vector(&self) -> Result<EmotionVector, EmotionError> {
        match self {
            EmotionSpec::Named(n) => parse_name(n),
            EmotionSpec::Vector(a) => Ok(EmotionVector(a.map(|x| x as f32))),
        }
    }

    /// The four values as given (names resolved).
    pub fn axes(&self) -> Result<[f64; 4], EmotionError> {
        match self {
            EmotionSpec::Named(n) => Ok(parse_name(n)?.axes().map(f64::from)),
            EmotionSpec::Vector(a) => Ok(*a),
        }
    }
}

impl Serialize for EmotionSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            EmotionSpec::Named(n) => s.serialize_str(n),
            EmotionSpec::Vector(a) => a.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for EmotionSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Name(String),
            Vector(Vec<f64>),
        }
        match Raw::deserialize(d).map_err(|_| {
            serde::de::Error::custom(
                "expected an emotion name (\"joy\", \"love\") or a vector of 4 numbers [x, y, z, w]",
            )
        })? {
            Raw::Name(n) => {
                parse_name(&n).map_err(serde::de::Error::custom)?;
                Ok(EmotionSpec::Named(n))
            }
            Raw::Vector(v) => {
                let arr: [f64; 4] = v.as_slice().try_into().map_err(|_| {
                    serde::de::Error::custom(format!("an emotion vector needs 4 numbers [x, y, z, w], got {}", v.len()))
                })?;
                Ok(EmotionSpec::Vector(arr))
            }
        }
    }
}

/// One emotion episode with its reaction curve. Timing is either `start_secs` + `sustain_secs`,
/// or a frame range `frames = [first, end)` whose span the curve fills.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Episode {
    /// Optional label shown on the timeline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// The emotion.
    pub emotion: EmotionSpec,
    /// Scales the emotion vector.
    #[serde(default = "default_intensity")]
    pub intensity: f64,
    /// Start time (with `sustain_secs`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_secs: Option<f64>,
    /// Frame range [first, end) (instead of `start_secs`/`sustain_secs`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames: Option<[u64; 2]>,
    /// Rise time.
    #[serde(default = "default_onset")]
    pub onset_secs: f64,
    /// Hold time (with `start_secs`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sustain_secs: Option<f64>,
    /// Fall time.
    #[serde(default = "default_decay")]
    pub decay_secs: f64,
    /// Ramp shape.
    #[serde(default)]
    pub shape: CurveShape,
    /// Blend with (replace) or add to the emotions before it.
    #[serde(default)]
    pub mode: EpisodeMode,
}

impl Episode {
    /// An episode of `emotion` starting at `start_secs`.
    pub fn at(emotion: EmotionSpec, start_secs: f64, onset_secs: f64, sustain_secs: f64, decay_secs: f64) -> Episode {
        Episode {
            label: None,
            emotion,
            intensity: 1.0,
            start_secs: Some(start_secs),
            frames: None,
            onset_secs,
            sustain_secs: Some(sustain_secs),
            decay_secs,
            shape: CurveShape::default(),
            mode: EpisodeMode::default(),
        }
    }

    /// (start, sustain) in seconds at `fps`, whichever timing form is used. `None` when the
    /// timing is incomplete (validation reports it).
    pub fn start_and_sustain(&self, fps: f64) -> Option<(f64, f64)> {
        match (self.start_secs, self.frames, self.sustain_secs) {
            (Some(start), None, Some(sustain)) => Some((start, sustain)),
            (None, Some([a, b]), None) => {
                let span = (b.saturating_sub(a)) as f64 / fps;
                Some((a as f64 / fps, (span - self.onset_secs - self.decay_secs).max(0.0)))
            }
            _ => None,
        }
    }

    /// End time in seconds.
    pub fn end_secs(&self, fps: f64) -> Option<f64> {
        self.start_and_sustain(fps).map(|(s, sus)| s + self.onset_secs + sus + self.decay_secs)
    }
}

/// One timed phoneme: `[start_secs, end_secs, "PHONE"]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhonemeSegment(pub f64, pub f64, pub String);

impl PhonemeSegment {
    /// Start.
    pub fn start_secs(&self) -> f64 {
        self.0
    }
    /// End.
    pub fn end_secs(&self) -> f64 {
        self.1
    }
    /// Symbol.
    pub fn phone(&self) -> &str {
        &self.2
    }
}

/// The phoneme track: inline segments or a referenced `start end phone` file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PhonemeTrack {
    /// Alphabet of the symbols.
    #[serde(default)]
    pub alphabet: PhoneAlphabet,
    /// A phoneme file relative to the clip (used when `segments` is empty).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// The words the track was made from: the transcript it was aligned to, the words the
    /// recogniser heard, or the text `dynafex say` spoke. Lip-syncing again starts from them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub words: Option<String>,
    /// Inline segments, in time order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segments: Vec<PhonemeSegment>,
    /// How hard single phonemes hit ("make this p hit harder"), each naming the phoneme under
    /// its time; kept when the track is lip-synced again or edited.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub strengths: Vec<PhonemeStrength>,
}

/// One phoneme's articulation strength: its viseme's share of the mouth times `strength`
/// (0 mumbles it, 1 as synthesised, up to [`crate::clip::layers::Articulation::MAX`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhonemeStrength {
    /// A time inside the phoneme (the editor writes its middle).
    pub time_secs: f64,
    /// The strength.
    pub strength: f64,
}

impl PhonemeTrack {
    /// The strength of the phoneme `segment` (1 when none is set).
    pub fn strength_of(&self, segment: &PhonemeSegment) -> f64 {
        self.strengths
            .iter()
            .rev()
            .find(|s| s.time_secs >= segment.start_secs() && s.time_secs < segment.end_secs())
            .map_or(1.0, |s| s.strength)
    }

    /// The track with phoneme `segment`'s strength set (1 takes the setting away).
    pub fn with_strength(&self, segment: &PhonemeSegment, strength: f64) -> PhonemeTrack {
        let mut track = self.clone();
        track.strengths.retain(|s| !(s.time_secs >= segment.start_secs() && s.time_secs < segment.end_secs()));
        if strength != 1.0 {
            let time_secs = 0.5 * (segment.start_secs() + segment.end_secs());
            let at = track.strengths.partition_point(|s| s.time_secs < time_secs);
            track.strengths.insert(at, PhonemeStrength { time_secs, strength });
        }
        track
    }
}

/// Non-verbal motion settings. All motion is deterministic from the clip's seed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NonVerbal {
    /// Automatic blinks.
    #[serde(default = "default_true")]
    pub blinks: bool,
    /// Mean blink rate of a calm face (people blink about 15-20 times a minute).
    #[serde(default = "default_blink_rate")]
    pub blink_rate_per_min: f64,
    /// Blinks added by hand.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra_blinks_secs: Vec<f64>,
    /// Automatic blinks removed by hand (any automatic blink within 0.2 s of one of these).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub removed_blinks_secs: Vec<f64>,
    /// Scale of the idle head motion (0 = still).
    #[serde(default = "default_one")]
    pub head_motion: f64,
    /// Gaze saccades.
    #[serde(default = "default_true")]
    pub gaze: bool,
}

impl Default for NonVerbal {
    fn default() -> Self {
        NonVerbal {
            blinks: true,
            blink_rate_per_min: default_blink_rate(),
            extra_blinks_secs: Vec::new(),
            removed_blinks_secs: Vec::new(),
            head_motion: 1.0,
            gaze: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clip_stretched_to_new_speech_keeps_its_episodes_in_proportion() {
        let mut clip = Clip::new(25.0);
        clip.episodes.push(Episode::at(EmotionSpec::Named("joy".into()), 1.0, 0.5, 2.0, 1.0));
        let mut framed = Episode::at(EmotionSpec::Named("fear".into()), 0.0, 0.2, 0.0, 0.2);
        (framed.start_secs, framed.sustain_secs, framed.frames) = (None, None, Some([100, 150]));
        clip.episodes.push(framed);
        clip.character.keys.push(AffectKey { time_secs: 4.0, personality: None, mood: None, environment: None });
        clip.nonverbal.extra_blinks_secs = vec![6.0];
        let mut hand = super::super::layers::Layer::new("hand");
        hand.set_key(
            "open_jaw",
            super::super::layers::Key { right: Some([0.2, 5.0]), ..super::super::layers::Key::new(6.0, 10.0) },
        );
        clip.layers.push(hand);
        let short = clip.stretched(8.0, 4.0);
        let key = &short.layers[0].curves[0].keys[0];
        assert_eq!((key.time_secs, key.value, key.right), (3.0, 10.0, Some([0.1, 5.0])), "layer keys move too");
        assert_eq!(short.duration_secs, Some(4.0));
        let e = &short.episodes[0];
        assert_eq!((e.start_secs, e.onset_secs, e.sustain_secs, e.decay_secs), (Some(0.5), 0.25, Some(1.0), 0.5));
        assert_eq!(short.episodes[1].frames, Some([50, 75]));
        assert_eq!(short.character.keys[0].time_secs, 2.0);
        assert_eq!(short.nonverbal.extra_blinks_secs, vec![3.0]);
        assert_eq!(clip.stretched(0.0, 4.0).episodes, clip.episodes, "no old length: nothing to scale by");
    }
}
