//! What one frame's emotion is made of, for the editor's Result track and inspector: the
//! emotion the episodes author, what each layer of the character's affective pattern
//! (personality, mood, environment) moves it by, and the episodes felt. Pure data and words; the
//! synthesiser fills it in.

use crate::emotion::names::{ABSENT_BELOW, name_of};
use crate::emotion::{Axis, EmotionVector};

/// A move smaller than this on every axis is not worth a word.
const NOTABLE_MOVE: f32 = 0.05;

/// One layer of the affective pattern at one frame: the emotion before and after it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WarpStep {
    /// "personality", "mood" or "environment".
    pub layer: &'static str,
    /// The emotion the layer is applied to.
    pub before: EmotionVector,
    /// What it makes of it.
    pub after: EmotionVector,
}

impl WarpStep {
    /// The largest change on any axis.
    pub fn size(&self) -> f32 {
        (0..4).map(|j| (self.after.axes()[j] - self.before.axes()[j]).abs()).fold(0.0, f32::max)
    }

    /// The change in words, one phrase per axis it moves notably ("strengthens joy",
    /// "weakens fear", "moves it toward disgust"); empty when it changes nothing to speak of.
    pub fn phrases(&self) -> Vec<String> {
        let (b, a) = (self.before.axes(), self.after.axes());
        Axis::ALL
            .into_iter()
            .enumerate()
            .filter(|(j, _)| (a[*j] - b[*j]).abs() >= NOTABLE_MOVE)
            .map(|(j, axis)| {
                let was_present = b[j].abs() >= ABSENT_BELOW;
                if was_present && a[j].signum() == b[j].signum() {
                    let family = axis.family(b[j] > 0.0).name();
                    let verb = if a[j].abs() > b[j].abs() { "strengthens" } else { "weakens" };
                    format!("{verb} {family} ({:.2} to {:.2})", b[j].abs(), a[j].abs())
                } else {
                    let family = axis.family(a[j] > 0.0).name();
                    format!("moves it toward {family} ({:+.2})", a[j] - b[j])
                }
            })
            .collect()
    }
}

/// What one frame's emotion is made of.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameEmotion {
    /// u~(t): the emotion on the face, after the affective pattern.
    pub emotion: EmotionVector,
    /// u(t): the emotion the episodes author, before the affective pattern.
    pub authored: EmotionVector,
    /// The pattern's layers that are not the identity, in the order they apply.
    pub warp: Vec<WarpStep>,
    /// The episodes felt, by their index in the clip, with the share of each that shows
    /// (1 in full; less where a later blend or an override covers it), the one that moves the
    /// face most first.
    pub episodes: Vec<(usize, f32)>,
}

impl FrameEmotion {
    /// The episode that shapes the frame most, if any is felt.
    pub fn lead(&self) -> Option<usize> {
        self.episodes.first().map(|e| e.0)
    }

    /// How much of the emotion on the face the character's pattern makes, 0..=1: the size of
    /// its move against the size of the emotion shown (largest axis change over largest axis).
    pub fn warp_share(&self) -> f32 {
        let shown = self.emotion.axes().iter().fold(0.0f32, |m, a| m.max(a.abs()));
        let moved = (0..4).map(|j| (self.emotion.axes()[j] - self.authored.axes()[j]).abs()).fold(0.0, f32::max);
        if shown < 1e-6 { 0.0 } else { (moved / shown).min(1.0) }
    }

    /// Why the face shows something other than what was authored, in words: "authored joy
    /// (1.20); the character's personality strengthens joy (1.20 to 1.49)". `None` when the
    /// pattern changes nothing to speak of.
    pub fn warp_words(&self) -> Option<String> {
        let mut parts = Vec::new();
        for step in &self.warp {
            let phrases = step.phrases();
            if !phrases.is_empty() {
                parts.push(format!("the character's {} {}", step.layer, phrases.join(" and ")));
            }
        }
        if parts.is_empty() {
            return None;
        }
        let strength = self.authored.axes().iter().fold(0.0f32, |m, a| m.max(a.abs()));
        Some(format!("authored {} ({strength:.2}); {}", name_of(self.authored), parts.join("; ")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(layer: &'static str, before: [f32; 4], after: [f32; 4]) -> WarpStep {
        WarpStep { layer, before: EmotionVector(before), after: EmotionVector(after) }
    }

    #[test]
    fn a_warp_is_told_in_words_layer_by_layer() {
        let f = FrameEmotion {
            emotion: EmotionVector([1.5, 0.0, -0.2, 0.0]),
            authored: EmotionVector([1.2, 0.0, 0.0, 0.0]),
            warp: vec![
                step("personality", [1.2, 0.0, 0.0, 0.0], [1.5, 0.0, 0.0, 0.0]),
                step("mood", [1.5, 0.0, 0.0, 0.0], [1.5, 0.0, -0.2, 0.0]),
                step("environment", [1.5, 0.0, -0.2, 0.0], [1.5, 0.0, -0.2, 0.0]),
            ],
            episodes: vec![(0, 1.0)],
        };
        let words = f.warp_words().unwrap();
        assert!(words.starts_with("authored joy (1.20)"), "{words}");
        assert!(words.contains("the character's personality strengthens joy (1.20 to 1.50)"), "{words}");
        assert!(words.contains("the character's mood moves it toward disgust (-0.20)"), "{words}");
        assert!(!words.contains("environment"), "a layer that changes nothing is not named: {words}");
        assert!((f.warp_share() - 0.2).abs() < 1e-6, "{}", f.warp_share());
        let plain = FrameEmotion { warp: vec![], emotion: f.authored, ..f };
        assert_eq!(plain.warp_words(), None);
        assert_eq!(plain.warp_share(), 0.0);
    }
}
