//! FAP profiles of the eight basic emotions at intensity 1, and how intensity and derived
//! emotions turn them into one emotion FAP vector (paper sections 6-7).
//!
//! Sources. Joy, sadness, anger, fear, disgust and surprise are Greta's expressions (FACS action
//! units converted to FAPs with Greta's AU library and its max/min/sum rule; the peak values in
//! shared/reference/mpeg4-fa.md section 6.2), with the changes noted per profile. Trust and
//! anticipation have no published profile; they are designed here from how those faces look
//! (see their comments). Values are in FAPU (AU for angles).
//!
//! Intensity. A family at intensity a uses its profile times |a| (attenuation below 1,
//! extrapolation above), each FAP clamped to its plausible range (the FAP table's bounds).
//!
//! Derived emotions. `PaperMean`: the plain mean of the scaled profiles of every present axis
//! (the paper's rule for two; the same mean for three or four). `IntensityWeighted`: the sum of
//! the scaled profiles weighted by each axis' share |a_k| / sum |a| of the intensity, which equals
//! the mean for equal intensities and stays continuous as an axis fades in or out.

use crate::clip::model::DerivedBlend;
use crate::emotion::{EmotionVector, Family};
use crate::mpeg4::fap::{FAP_COUNT, FapId, plausible_range};
use wide::f32x8;

/// Greta's joy (AU6 cheek raiser + AU12 lip corner puller).
const JOY: &[(u8, f32)] = &[
    (4, -74.0),
    (5, 104.0),
    (6, 80.0),
    (7, 101.0),
    (8, -50.0),
    (9, -46.0),
    (10, 130.0),
    (11, 138.0),
    (12, 156.0),
    (13, 130.0),
    (21, 100.0),
    (22, 100.0),
    (39, -50.0),
    (40, -50.0),
    (41, 400.0),
    (42, 400.0),
    (51, 33.0),
    (52, 89.0),
    (53, 150.0),
    (54, 150.0),
    (57, 176.0),
    (58, 189.0),
    (59, 300.0),
    (60, 300.0),
];

/// Greta's sadness (AU1 + AU4 + AU15). Changed: FAP 53 is -20 like 54 (Greta's AU15 has
/// opposite signs there, a data slip); added upper lids 19/20 = 150 for the standard's
/// "eyes slightly closed" and head_pitch 48 = 4000 (a slight droop, 2.3 degrees).
const SADNESS: &[(u8, f32)] = &[
    (4, 9.0),
    (5, 18.0),
    (8, -50.0),
    (9, -50.0),
    (10, 100.0),
    (11, 100.0),
    (12, -220.0),
    (13, -220.0),
    (19, 150.0),
    (20, 150.0),
    (31, 175.0),
    (32, 175.0),
    (33, 55.0),
    (34, 55.0),
    (35, 50.0),
    (36, 50.0),
    (37, 150.0),
    (38, 150.0),
    (48, 4000.0),
    (51, 112.0),
    (52, 167.0),
    (53, -20.0),
    (54, -20.0),
    (55, 150.0),
    (56, 150.0),
    (57, 75.0),
    (58, 75.0),
    (59, -350.0),
    (60, -350.0),
];

/// Greta's anger (AU4 x0.8 + AU5 x0.3 + AU7 x0.3 + AU23), unchanged.
const ANGER: &[(u8, f32)] = &[
    (4, -10.0),
    (5, 162.0),
    (8, -290.0),
    (9, -290.0),
    (10, 182.0),
    (11, 182.0),
    (16, -170.0),
    (17, -330.0),
    (19, -96.0),
    (20, -96.0),
    (21, 195.0),
    (22, 195.0),
    (31, -156.0),
    (32, -156.0),
    (33, -156.0),
    (34, -156.0),
    (37, 120.0),
    (38, 120.0),
    (51, 50.0),
    (52, 330.0),
    (55, 200.0),
    (56, 200.0),
    (57, 609.0),
    (58, 609.0),
];

/// Greta's fear (AU1 + AU2 + AU4 + AU5 + AU20 x0.3 + AU26), unchanged.
const FEAR: &[(u8, f32)] = &[
    (3, 220.0),
    (4, -100.0),
    (5, -557.0),
    (6, 39.0),
    (7, 39.0),
    (8, -55.0),
    (9, -55.0),
    (10, -620.0),
    (11, -620.0),
    (18, 220.0),
    (19, -450.0),
    (20, -450.0),
    (31, 175.0),
    (32, 175.0),
    (33, 115.0),
    (34, 75.0),
    (35, 360.0),
    (36, 360.0),
    (37, 150.0),
    (38, 150.0),
    (41, 220.0),
    (42, 220.0),
    (51, -9.0),
    (52, -361.0),
    (53, 39.0),
    (54, 39.0),
    (55, 12.0),
    (56, 12.0),
    (57, -223.0),
    (58, -223.0),
    (61, 7.0),
    (62, 7.0),
];

/// Greta's disgust (AU6 x0.6 + AU15 + AU16; Greta's library lacks AU9, the nose wrinkler).
/// Changed: FAP 53 is -20 like 54; added an AU9 of our own from Xface's disgust.fap plateau
/// (brows 31-34 down, 37/38 squeeze, nostrils 61/62 = 50) plus raise_nose 63 = 120 and the upper
/// lip raised (4 = -150, 51 = -120, 55/56 = -100 replacing Greta's pull-down).
const DISGUST: &[(u8, f32)] = &[
    (4, -150.0),
    (5, -365.0),
    (8, -50.0),
    (9, -50.0),
    (10, -350.0),
    (11, -341.0),
    (12, -220.0),
    (13, -220.0),
    (16, 340.0),
    (21, 60.0),
    (22, 60.0),
    (31, -30.0),
    (32, -30.0),
    (33, -15.0),
    (34, -15.0),
    (37, 30.0),
    (38, 30.0),
    (39, -60.0),
    (40, -60.0),
    (41, 240.0),
    (42, 240.0),
    (51, -120.0),
    (52, -11.0),
    (53, -20.0),
    (54, -20.0),
    (55, -100.0),
    (56, -100.0),
    (57, -239.0),
    (58, -239.0),
    (59, -350.0),
    (60, -350.0),
    (61, 50.0),
    (62, 50.0),
    (63, 120.0),
];

/// Greta's surprise (AU1 + AU2 + AU5 + AU26), unchanged.
const SURPRISE: &[(u8, f32)] = &[
    (3, 220.0),
    (4, -100.0),
    (5, -557.0),
    (8, -55.0),
    (9, -55.0),
    (10, -620.0),
    (11, -620.0),
    (18, 220.0),
    (19, -450.0),
    (20, -450.0),
    (31, 370.0),
    (32, 370.0),
    (33, 310.0),
    (34, 270.0),
    (35, 360.0),
    (36, 360.0),
    (41, 220.0),
    (42, 220.0),
    (51, -24.0),
    (52, -400.0),
    (55, -12.0),
    (56, -12.0),
    (57, -433.0),
    (58, -433.0),
];

/// Trust (designed here): a calm, open, accepting face. A soft closed-mouth smile at about 40% of
/// joy's corners (12/13, 59/60, a little stretch 6/7, 53/54), relaxed upper lids (19/20 = 100,
/// slightly lowered), a slight lower-lid and cheek lift of genuine warmth (21/22, 41/42), inner
/// brows a touch raised as in attentive listening (31/32), and the head tilted a little
/// (head_roll 50 = 3500, 2 degrees), a familiar sign of openness.
const TRUST: &[(u8, f32)] = &[
    (6, 30.0),
    (7, 30.0),
    (12, 60.0),
    (13, 60.0),
    (19, 100.0),
    (20, 100.0),
    (21, 60.0),
    (22, 60.0),
    (31, 60.0),
    (32, 60.0),
    (33, 30.0),
    (34, 30.0),
    (41, 120.0),
    (42, 120.0),
    (50, 3500.0),
    (53, 40.0),
    (54, 40.0),
    (59, 80.0),
    (60, 80.0),
];

/// Anticipation (designed here): the focused, expectant look of vigilance. Brows lowered a
/// little and drawn together in concentration (31-34 down, 37/38 squeeze, about half of anger's),
/// lids narrowed (upper 19/20 = 120 down, lower 21/22 = 180 up, as AU7 does), lips lightly pressed
/// (4/5, 51/52) and pushed forward a touch (16/17), the head lowered slightly to look out from
/// under the brows (head_pitch 48 = 3000).
const ANTICIPATION: &[(u8, f32)] = &[
    (4, 40.0),
    (5, 60.0),
    (16, 60.0),
    (17, 60.0),
    (19, 120.0),
    (20, 120.0),
    (21, 180.0),
    (22, 180.0),
    (31, -80.0),
    (32, -80.0),
    (33, -40.0),
    (34, -40.0),
    (37, 80.0),
    (38, 80.0),
    (48, 3000.0),
    (51, 30.0),
    (52, 50.0),
];

/// The sparse profile of a family at intensity 1.
pub fn sparse_profile(family: Family) -> &'static [(u8, f32)] {
    match family {
        Family::Joy => JOY,
        Family::Sadness => SADNESS,
        Family::Anger => ANGER,
        Family::Fear => FEAR,
        Family::Disgust => DISGUST,
        Family::Surprise => SURPRISE,
        Family::Trust => TRUST,
        Family::Anticipation => ANTICIPATION,
    }
}

/// The dense profile (68 values) of a family at intensity 1.
pub fn profile(family: Family) -> [f32; FAP_COUNT] {
    let mut v = [0.0; FAP_COUNT];
    for &(fap, value) in sparse_profile(family) {
        v[fap as usize - 1] = value;
    }
    v
}

/// How far an animator turns the eyes: 30 degrees to a side (1e-5 rad units); synthesised
/// gaze stays within 12.
const GAZE_REACH_AU: f32 = 30.0 * 1745.33;

/// The values synthesis drives each FAP over (index: FAP number - 1): every emotion profile at
/// full intensity (the named emotion, "joy"; stronger ones extrapolate it), every viseme, blinks (upper lids to one iris) and gaze (to
/// [`GAZE_REACH_AU`]). A FAP synthesis never drives (tongue, ears, head turns, which are drawn apart) gets
/// a quarter of the table's range, for a check that it does not break the face.
pub fn working_ranges() -> [(f32, f32); FAP_COUNT] {
    let mut out = [(0.0f32, 0.0f32); FAP_COUNT];
    let mut widen = |k: usize, v: f32| out[k] = (out[k].0.min(v), out[k].1.max(v));
    for family in Family::ALL {
        for &(fap, value) in sparse_profile(family) {
            widen(fap as usize - 1, value);
        }
    }
    for v in crate::mpeg4::Viseme::ALL {
        for (k, value) in super::viseme_profiles::viseme_faps(v).iter().enumerate() {
            widen(k, *value);
        }
    }
    widen(18, 1024.0);
    widen(19, 1024.0);
    for fap in FapId::all() {
        let k = fap.index();
        let (lo, hi) = plausible_range(fap);
        if (23..=26).contains(&fap.number()) {
            out[k] = (-GAZE_REACH_AU, GAZE_REACH_AU);
        } else if out[k] == (0.0, 0.0) {
            out[k] = (0.25 * lo, 0.25 * hi);
        } else {
            out[k] = (out[k].0.max(lo), out[k].1.min(hi));
        }
    }
    out
}

/// 68 FAP values padded to 72 lanes: nine 8-lane vectors.
type Lanes = [f32x8; 9];

fn to_lanes(v: &[f32; FAP_COUNT]) -> Lanes {
    let mut padded = [0.0f32; 72];
    padded[..FAP_COUNT].copy_from_slice(v);
    std::array::from_fn(|q| f32x8::from(&padded[8 * q..8 * q + 8]))
}

/// Precomputed dense profiles and clamp ranges, for the per-frame path.
#[derive(Clone, Debug)]
pub struct ProfileBank {
    /// Index: [axis][0 = positive family, 1 = negative family]; 68 FAPs padded to 9 vectors.
    profiles: [[Lanes; 2]; 4],
    lo: [f32; FAP_COUNT],
    hi: [f32; FAP_COUNT],
}

impl Default for ProfileBank {
    fn default() -> Self {
        ProfileBank::new()
    }
}

/// Below this magnitude an axis contributes no emotion vector (the stage-1 "no input" case).
pub const PRESENT_FROM: f32 = 1e-3;

impl ProfileBank {
    /// Builds the bank from the built-in profiles.
    pub fn new() -> Self {
        let profiles = std::array::from_fn(|axis| {
            let axis = crate::emotion::Axis::ALL[axis];
            [to_lanes(&profile(axis.family(true))), to_lanes(&profile(axis.family(false)))]
        });
        let mut lo = [0.0; FAP_COUNT];
        let mut hi = [0.0; FAP_COUNT];
        for f in FapId::all() {
            (lo[f.index()], hi[f.index()]) = plausible_range(f);
        }
        ProfileBank { profiles, lo, hi }
    }

    /// Clamps each FAP into its plausible range.
    #[inline]
    pub fn clamp(&self, v: &mut [f32; FAP_COUNT]) {
        for ((x, lo), hi) in v.iter_mut().zip(&self.lo).zip(&self.hi) {
            // Compare-and-select rather than f32::clamp: the same for finite values, and it
            // vectorises (synthesis never produces NaN; a property test checks it).
            let y = if *x < *lo { *lo } else { *x };
            *x = if y > *hi { *hi } else { y };
        }
    }

    /// Clamps the FAPs that non-verbal motion moves: eyelids and eyeballs (19-26) and the head
    /// (48-50).
    #[inline]
    pub fn clamp_nonverbal(&self, v: &mut [f32; FAP_COUNT]) {
        for i in (18..26).chain(47..50) {
            let y = if v[i] < self.lo[i] { self.lo[i] } else { v[i] };
            v[i] = if y > self.hi[i] { self.hi[i] } else { y };
        }
    }

    /// The emotion FAP vector of u, or `None` when no axis is present (|a| < 1e-3).
    pub fn emotion_faps(&self, u: EmotionVector, blend: DerivedBlend) -> Option<[f32; FAP_COUNT]> {
        let mut out = [0.0f32; FAP_COUNT];
        self.emotion_faps_into(u, blend, &mut out).then_some(out)
    }

    /// Writes the emotion FAP vector of u into `out` and returns true, or returns false (and
    /// leaves `out` alone) when no axis is present.
    #[inline]
    pub fn emotion_faps_into(&self, u: EmotionVector, blend: DerivedBlend, out: &mut [f32; FAP_COUNT]) -> bool {
        let a = u.axes();
        let mut total = 0.0f32;
        let mut count = 0usize;
        for x in a {
            if x.abs() >= PRESENT_FROM {
                total += x.abs();
                count += 1;
            }
        }
        if count == 0 {
            return false;
        }
        // Present axes first, then one pass over the FAPs eight at a time (one accumulator
        // live, no spills), each chunk stored straight into the frame.
        let mut weights = [f32x8::ZERO; 4];
        let mut profiles: [&Lanes; 4] = [&self.profiles[0][0]; 4];
        let mut present = 0;
        let mut weight_sum = 0.0f32;
        for (axis, &value) in a.iter().enumerate() {
            let m = value.abs();
            if m < PRESENT_FROM {
                continue;
            }
            let w = match blend {
                DerivedBlend::PaperMean => m / count as f32,
                DerivedBlend::IntensityWeighted => m * m / total,
            };
            weight_sum += w;
            weights[present] = f32x8::splat(w);
            profiles[present] = &self.profiles[axis][usize::from(value < 0.0)];
            present += 1;
        }
        for q in 0..9 {
            let mut acc = f32x8::ZERO;
            for (w, p) in weights[..present].iter().zip(&profiles[..present]) {
                acc += *w * p[q];
            }
            let lanes = acc.to_array();
            let start = 8 * q;
            let end = (start + 8).min(FAP_COUNT);
            out[start..end].copy_from_slice(&lanes[..end - start]);
        }
        // Every profile lies inside the FAP ranges and every range holds 0, so a combination with
        // weights summing to at most 1 does too: only extrapolation needs the clamp.
        if weight_sum > 1.0 {
            self.clamp(out);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emotion::Axis;

    fn fap(n: u8) -> usize {
        n as usize - 1
    }

    #[test]
    fn every_family_has_a_profile_with_no_high_level_faps_inside_the_ranges() {
        for f in Family::ALL {
            let p = sparse_profile(f);
            assert!(p.len() >= 10, "{f:?}");
            for &(n, v) in p {
                let id = FapId::new(n).unwrap();
                assert!(!id.is_high_level());
                let (lo, hi) = plausible_range(id);
                assert!(v >= lo && v <= hi, "{f:?} {id} = {v}");
            }
        }
    }

    #[test]
    fn the_profiles_look_like_their_emotions() {
        assert!(profile(Family::Joy)[fap(12)] > 0.0, "joy raises the lip corners");
        assert!(profile(Family::Sadness)[fap(12)] < 0.0, "sadness lowers them");
        assert!(profile(Family::Surprise)[fap(31)] > 0.0 && profile(Family::Surprise)[fap(3)] > 0.0);
        assert!(profile(Family::Anger)[fap(31)] < 0.0, "anger lowers the brows");
        assert!(profile(Family::Fear)[fap(19)] < 0.0, "fear opens the eyes");
        assert!(profile(Family::Disgust)[fap(63)] > 0.0, "disgust wrinkles the nose");
        assert!(profile(Family::Trust)[fap(59)] > 0.0, "trust smiles softly");
        assert!(profile(Family::Anticipation)[fap(37)] > 0.0, "anticipation draws the brows together");
    }

    #[test]
    fn intensity_scales_and_extrapolation_is_clamped() {
        let bank = ProfileBank::new();
        let half = bank.emotion_faps(EmotionVector::from_family(Family::Joy, 0.5), DerivedBlend::PaperMean).unwrap();
        assert_eq!(half[fap(12)], 78.0);
        let huge = bank.emotion_faps(EmotionVector::from_family(Family::Anger, 2.0), DerivedBlend::PaperMean).unwrap();
        assert_eq!(huge[fap(8)], -580.0);
        let max = bank.emotion_faps(EmotionVector::from_family(Family::Joy, 3.0), DerivedBlend::PaperMean).unwrap();
        assert_eq!(max[fap(41)], 900.0, "1200 is clamped to lift_l_cheek's range");
        assert!(bank.emotion_faps(EmotionVector::NEUTRAL, DerivedBlend::PaperMean).is_none());
    }

    #[test]
    fn derived_emotions_mean_or_weight_the_profiles() {
        let bank = ProfileBank::new();
        let mut a = [0.0; 4];
        a[Axis::X as usize] = 1.0;
        a[Axis::Z as usize] = 1.0;
        let love = EmotionVector(a);
        let mean = bank.emotion_faps(love, DerivedBlend::PaperMean).unwrap();
        let weighted = bank.emotion_faps(love, DerivedBlend::IntensityWeighted).unwrap();
        let expected = (profile(Family::Joy)[fap(12)] + profile(Family::Trust)[fap(12)]) / 2.0;
        assert_eq!(mean[fap(12)], expected);
        assert_eq!(weighted[fap(12)], expected);
        // A faint second axis halves the face under the paper's mean but barely moves it weighted.
        let mut b = a;
        b[Axis::Z as usize] = 0.01;
        let faint = EmotionVector(b);
        let joy = profile(Family::Joy)[fap(12)];
        assert!(bank.emotion_faps(faint, DerivedBlend::PaperMean).unwrap()[fap(12)] < 0.51 * joy);
        assert!(bank.emotion_faps(faint, DerivedBlend::IntensityWeighted).unwrap()[fap(12)] > 0.98 * joy);
    }
}
