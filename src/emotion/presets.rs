//! Preset affective layers: Big Five (OCEAN) personality, Thayer mood (energy x tension),
//! environment (formal attenuates, intimate amplifies), a neutral layer and a custom layer of
//! four user warps. Each preset is a documented formula producing an `AffectivePattern`; the
//! serde form is what clip scripts write (`{ preset = "big-five", extraversion = 0.8 }`).
//!
//! Big Five, each trait in [0, 1] with 0.5 neutral, d = trait - 0.5, gains clamped to [0.2, 2]:
//! - x: joy gain 1 + 1.2 dE, sadness gain 1 + 1.2 dN (extraverts show joy, neurotics sadness);
//! - y: anger gain 1 + 1.2 dN - 1.2 dA, fear gain 1 + 1.4 dN;
//! - z: trust gain 1 + 1.2 dA, disgust gain 1 - 0.8 dA + 0.6 dN;
//! - w: surprise gain 1 + 1.2 dO, anticipation gain 1 + 1.2 dC.
//!
//! Thayer mood, energy e and tension t in [-1, 1] (tired..energetic, calm..tense):
//! - x: bias b = 0.3 e - 0.3 t (energetic-calm leans to joy, tired-tense to sadness);
//! - y: gain 1 + 0.4 t (tension sharpens anger and fear, calm softens them);
//! - z: bias b = -0.3 t (calm leans to trust, tension to disgust);
//! - w: gain 1 + 0.3 e (energy amplifies surprise and anticipation).
//!
//! Environment, level in [0, 1]: formal gain 1 - 0.6 level on every axis; intimate gain
//! 1 + 0.6 level.

use super::pattern::{AffectivePattern, AxisWarp, PatternError};
use serde::{Deserialize, Serialize};

fn half() -> f64 {
    0.5
}

fn in_range(what: &'static str, v: f64, lo: f64, hi: f64, expected: &'static str) -> Result<(), PatternError> {
    if !v.is_finite() {
        return Err(PatternError::NotFinite { what, value: v });
    }
    if v < lo || v > hi {
        return Err(PatternError::OutOfRange { what, value: v, expected });
    }
    Ok(())
}

/// One layer of a character's affective pattern.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "preset", rename_all = "kebab-case", deny_unknown_fields)]
pub enum AffectLayer {
    /// No warp.
    #[default]
    Neutral,
    /// Big Five personality; traits in [0, 1], 0.5 is average.
    BigFive {
        /// Openness to experience.
        #[serde(default = "half")]
        openness: f64,
        /// Conscientiousness.
        #[serde(default = "half")]
        conscientiousness: f64,
        /// Extraversion.
        #[serde(default = "half")]
        extraversion: f64,
        /// Agreeableness.
        #[serde(default = "half")]
        agreeableness: f64,
        /// Neuroticism.
        #[serde(default = "half")]
        neuroticism: f64,
    },
    /// Thayer's mood; both in [-1, 1].
    Thayer {
        /// Tired (-1) to energetic (+1).
        #[serde(default)]
        energy: f64,
        /// Calm (-1) to tense (+1).
        #[serde(default)]
        tension: f64,
    },
    /// A formal environment attenuates expression; level in [0, 1].
    Formal {
        /// How formal.
        level: f64,
    },
    /// An intimate environment amplifies expression; level in [0, 1].
    Intimate {
        /// How intimate.
        level: f64,
    },
    /// Four user warps.
    Custom {
        /// Joy/sadness warp.
        #[serde(default = "identity")]
        x: AxisWarp,
        /// Anger/fear warp.
        #[serde(default = "identity")]
        y: AxisWarp,
        /// Trust/disgust warp.
        #[serde(default = "identity")]
        z: AxisWarp,
        /// Surprise/anticipation warp.
        #[serde(default = "identity")]
        w: AxisWarp,
    },
}

fn identity() -> AxisWarp {
    AxisWarp::Identity
}

fn side(positive: f64, negative: f64) -> AxisWarp {
    AxisWarp::SideGain { positive: positive.clamp(0.2, 2.0), negative: negative.clamp(0.2, 2.0) }
}

impl AffectLayer {
    /// Whether this is the neutral layer.
    pub fn is_neutral(&self) -> bool {
        matches!(self, AffectLayer::Neutral)
    }

    /// A short label for summaries ("big-five", "thayer" ...).
    pub fn label(&self) -> &'static str {
        match self {
            AffectLayer::Neutral => "neutral",
            AffectLayer::BigFive { .. } => "big-five",
            AffectLayer::Thayer { .. } => "thayer",
            AffectLayer::Formal { .. } => "formal",
            AffectLayer::Intimate { .. } => "intimate",
            AffectLayer::Custom { .. } => "custom",
        }
    }

    /// The pattern of this layer, after checking its parameters.
    pub fn pattern(&self, gamma: f64) -> Result<AffectivePattern, PatternError> {
        let pattern = match self {
            AffectLayer::Neutral => AffectivePattern::identity(),
            AffectLayer::BigFive { openness, conscientiousness, extraversion, agreeableness, neuroticism } => {
                for (what, v) in [
                    ("openness", *openness),
                    ("conscientiousness", *conscientiousness),
                    ("extraversion", *extraversion),
                    ("agreeableness", *agreeableness),
                    ("neuroticism", *neuroticism),
                ] {
                    in_range(what, v, 0.0, 1.0, "a Big Five trait lies in [0, 1], 0.5 is average")?;
                }
                let (d_o, d_c, d_e, d_a, d_n) = (
                    openness - 0.5,
                    conscientiousness - 0.5,
                    extraversion - 0.5,
                    agreeableness - 0.5,
                    neuroticism - 0.5,
                );
                AffectivePattern {
                    axes: [
                        side(1.0 + 1.2 * d_e, 1.0 + 1.2 * d_n),
                        side(1.0 + 1.2 * d_n - 1.2 * d_a, 1.0 + 1.4 * d_n),
                        side(1.0 + 1.2 * d_a, 1.0 - 0.8 * d_a + 0.6 * d_n),
                        side(1.0 + 1.2 * d_o, 1.0 + 1.2 * d_c),
                    ],
                }
            }
            AffectLayer::Thayer { energy, tension } => {
                in_range("energy", *energy, -1.0, 1.0, "Thayer energy lies in [-1, 1] (tired to energetic)")?;
                in_range("tension", *tension, -1.0, 1.0, "Thayer tension lies in [-1, 1] (calm to tense)")?;
                AffectivePattern {
                    axes: [
                        AxisWarp::Bias { b: 0.3 * energy - 0.3 * tension },
                        AxisWarp::Gain { k: 1.0 + 0.4 * tension },
                        AxisWarp::Bias { b: -0.3 * tension },
                        AxisWarp::Gain { k: 1.0 + 0.3 * energy },
                    ],
                }
            }
            AffectLayer::Formal { level } => {
                in_range("level", *level, 0.0, 1.0, "an environment level lies in [0, 1]")?;
                AffectivePattern::uniform(AxisWarp::Gain { k: 1.0 - 0.6 * level })
            }
            AffectLayer::Intimate { level } => {
                in_range("level", *level, 0.0, 1.0, "an environment level lies in [0, 1]")?;
                AffectivePattern::uniform(AxisWarp::Gain { k: 1.0 + 0.6 * level })
            }
            AffectLayer::Custom { x, y, z, w } => {
                AffectivePattern { axes: [x.clone(), y.clone(), z.clone(), w.clone()] }
            }
        };
        pattern.validate(gamma).map_err(|(_, e)| e)?;
        Ok(pattern)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emotion::EmotionVector;

    #[test]
    fn an_extravert_shows_more_joy_and_a_neurotic_more_fear() {
        let extravert = AffectLayer::BigFive {
            openness: 0.5,
            conscientiousness: 0.5,
            extraversion: 0.9,
            agreeableness: 0.5,
            neuroticism: 0.5,
        }
        .pattern(2.0)
        .unwrap();
        let joy = EmotionVector([1.0, 0.0, 0.0, 0.0]);
        assert!(extravert.apply(joy, 2.0).axes()[0] > 1.3);
        let neurotic = AffectLayer::BigFive {
            openness: 0.5,
            conscientiousness: 0.5,
            extraversion: 0.5,
            agreeableness: 0.5,
            neuroticism: 1.0,
        }
        .pattern(2.0)
        .unwrap();
        assert!(neurotic.apply(EmotionVector([0.0, -1.0, 0.0, 0.0]), 2.0).axes()[1] < -1.5);
    }

    #[test]
    fn formal_attenuates_and_intimate_amplifies() {
        let u = EmotionVector([1.0, -0.5, 0.5, 0.2]);
        let formal = AffectLayer::Formal { level: 1.0 }.pattern(2.0).unwrap().apply(u, 2.0);
        let intimate = AffectLayer::Intimate { level: 1.0 }.pattern(2.0).unwrap().apply(u, 2.0);
        for i in 0..4 {
            assert!(formal.axes()[i].abs() < u.axes()[i].abs());
            assert!(intimate.axes()[i].abs() > u.axes()[i].abs());
        }
    }

    #[test]
    fn a_calm_energetic_mood_leans_to_joy_and_leaves_a_neutral_face_neutral() {
        let mood = AffectLayer::Thayer { energy: 1.0, tension: -1.0 }.pattern(2.0).unwrap();
        assert_eq!(mood.apply(EmotionVector::NEUTRAL, 2.0), EmotionVector::NEUTRAL);
        assert!(mood.apply(EmotionVector([1.0, 0.0, 0.0, 0.0]), 2.0).axes()[0] > 1.0, "joy felt more");
        assert!(mood.apply(EmotionVector([-1.0, 0.0, 0.0, 0.0]), 2.0).axes()[0] > -1.0, "sadness felt less");
        // A tense mood leans trust/disgust toward disgust, but adds none to an authored joy.
        let tense = AffectLayer::Thayer { energy: 0.0, tension: 1.0 }.pattern(2.0).unwrap();
        assert_eq!(tense.apply(EmotionVector([1.2, 0.0, 0.0, 0.0]), 2.0).axes()[2], 0.0);
    }

    #[test]
    fn out_of_range_parameters_are_rejected() {
        assert!(AffectLayer::Formal { level: 1.5 }.pattern(2.0).is_err());
        assert!(AffectLayer::Thayer { energy: f64::NAN, tension: 0.0 }.pattern(2.0).is_err());
        let bad = AffectLayer::Custom {
            x: AxisWarp::Curve { points: vec![[0.0, 1.0], [1.0, 0.0]] },
            y: AxisWarp::Identity,
            z: AxisWarp::Identity,
            w: AxisWarp::Identity,
        };
        assert!(matches!(bad.pattern(2.0), Err(PatternError::NotMonotonic { .. })));
    }
}
