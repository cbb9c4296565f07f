//! Colours and the light/dark theme: the one place raw colours are made. Emotions get
//! Plutchik's wheel colours, mixed by the weight of each axis.

use eframe::egui::{self, Color32};
use serde::{Deserialize, Serialize};

/// The UI theme.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Theme {
    /// Dark (the default: faces read best on dark grey).
    #[default]
    Dark,
    /// Light.
    Light,
}

impl Theme {
    /// Applies the theme to egui.
    pub fn apply(self, ctx: &egui::Context) {
        ctx.set_theme(match self {
            Theme::Dark => egui::Theme::Dark,
            Theme::Light => egui::Theme::Light,
        });
    }
}

/// Text and outlines drawn over a coloured fill (wheel petals, episode envelopes).
pub const ON_FILL: Color32 = Color32::BLACK;
/// Text and points drawn over a dark fill (labels in episode envelopes, curve points).
pub const ON_DARK: Color32 = Color32::WHITE;
/// The tint of the face's image in the viewport: none, drawn as rendered.
pub const IMAGE_TINT: Color32 = Color32::WHITE;
/// The timeline past the clip's end, shaded.
pub const PAST_THE_END: Color32 = Color32::from_black_alpha(60);
/// Affect keys on the timeline.
pub const AFFECT_KEY: Color32 = Color32::from_rgb(200, 170, 90);
/// Blinks on the timeline.
pub const BLINK: Color32 = Color32::from_gray(150);
/// The feature point the next click assigns, and the other assigned ones.
pub const FP_SELECTED: Color32 = Color32::from_rgb(255, 220, 0);
/// Selected keys and their handles in the curve editor.
pub const KEY_SELECTED: Color32 = Color32::from_rgb(255, 220, 0);
/// The pose tool's handles on the face.
pub const POSE_HANDLE: Color32 = Color32::from_rgb(120, 230, 160);
/// A feature point already assigned.
pub const FP_ASSIGNED: Color32 = Color32::from_rgb(80, 220, 255);

/// Plutchik's colours: positive then negative family of each axis (x joy/sadness, y
/// anger/fear, z trust/disgust, w surprise/anticipation). His wheel has trust and fear both
/// green; here fear is teal so that the two never read as one family.
pub const FAMILY_COLOURS: [[Color32; 2]; 4] = [
    [Color32::from_rgb(250, 205, 40), Color32::from_rgb(70, 110, 210)],
    [Color32::from_rgb(225, 45, 45), Color32::from_rgb(20, 140, 130)],
    [Color32::from_rgb(125, 200, 80), Color32::from_rgb(150, 80, 190)],
    [Color32::from_rgb(70, 180, 220), Color32::from_rgb(245, 125, 35)],
];

/// The colour of an emotion vector: the family colours weighted by |a|; grey when neutral.
pub fn emotion_colour(axes: [f64; 4]) -> Color32 {
    let total: f64 = axes.iter().map(|a| a.abs()).sum();
    if total < 1e-6 {
        return Color32::from_gray(140);
    }
    let mut rgb = [0.0f64; 3];
    for (axis, a) in axes.iter().enumerate() {
        let c = FAMILY_COLOURS[axis][usize::from(*a < 0.0)];
        let w = a.abs() / total;
        rgb[0] += w * f64::from(c.r());
        rgb[1] += w * f64::from(c.g());
        rgb[2] += w * f64::from(c.b());
    }
    Color32::from_rgb(rgb[0] as u8, rgb[1] as u8, rgb[2] as u8)
}

/// `colour` dark enough to read as text on a light background (unchanged on a dark one).
pub fn text_colour(colour: Color32, visuals: &egui::Visuals) -> Color32 {
    if visuals.dark_mode { colour } else { Color32::from_rgb(colour.r() / 2, colour.g() / 2, colour.b() / 2) }
}

/// The viewport's hint text, grey on the face's dark background in either theme.
pub const VIEWPORT_HINT: Color32 = Color32::from_gray(150);
/// Colour of the playhead.
pub const PLAYHEAD: Color32 = Color32::from_rgb(255, 90, 60);
/// Colour of a selected item's outline.
pub const SELECTION: Color32 = Color32::from_rgb(255, 255, 255);
/// Fill of a selected frame range.
pub const RANGE_FILL: Color32 = Color32::from_rgba_premultiplied(12, 24, 40, 50);
/// Waveform colour.
pub const WAVEFORM: Color32 = Color32::from_rgb(110, 170, 220);
/// Colours of the FAP curves, in order.
pub const CURVES: [Color32; 6] = [
    Color32::from_rgb(240, 110, 90),
    Color32::from_rgb(110, 200, 120),
    Color32::from_rgb(100, 160, 240),
    Color32::from_rgb(230, 190, 70),
    Color32::from_rgb(200, 120, 220),
    Color32::from_rgb(90, 210, 210),
];
/// Colour of a viseme class on the phoneme track, by class index (0 = silence).
pub fn viseme_colour(class: u8) -> Color32 {
    if class == 0 {
        return Color32::from_gray(70);
    }
    let hue = f32::from(class) / 15.0;
    egui::ecolor::Hsva::new(hue, 0.45, 0.6, 1.0).into()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hue_deg(c: Color32) -> f32 {
        let (r, g, b) = (f32::from(c.r()), f32::from(c.g()), f32::from(c.b()));
        let (max, min) = (r.max(g).max(b), r.min(g).min(b));
        let d = (max - min).max(1e-6);
        let h = if max == r {
            60.0 * ((g - b) / d)
        } else if max == g {
            120.0 + 60.0 * ((b - r) / d)
        } else {
            240.0 + 60.0 * ((r - g) / d)
        };
        h.rem_euclid(360.0)
    }

    #[test]
    fn the_eight_families_have_hues_apart() {
        let all: Vec<Color32> = FAMILY_COLOURS.iter().flatten().copied().collect();
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                let d = (hue_deg(*a) - hue_deg(*b)).abs();
                assert!(d.min(360.0 - d) >= 18.0, "{a:?} and {b:?}: {d} degrees");
            }
        }
        // Trust and fear, green on Plutchik's wheel, apart here.
        let d = (hue_deg(FAMILY_COLOURS[2][0]) - hue_deg(FAMILY_COLOURS[1][1])).abs();
        assert!(d >= 60.0, "{d}");
    }

    #[test]
    fn basic_emotions_take_their_family_colour_and_mixes_blend() {
        assert_eq!(emotion_colour([1.0, 0.0, 0.0, 0.0]), FAMILY_COLOURS[0][0]);
        assert_eq!(emotion_colour([0.0, -1.0, 0.0, 0.0]), FAMILY_COLOURS[1][1]);
        let love = emotion_colour([1.0, 0.0, 1.0, 0.0]);
        assert!(love != FAMILY_COLOURS[0][0] && love != FAMILY_COLOURS[2][0]);
    }
}
