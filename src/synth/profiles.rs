//! FAP profiles of the eight basic emotions, built from FACS action units, and how intensity
//! and derived emotions turn them into one emotion FAP vector (paper sections 6-7).
//!
//! Sources. Each family is a FACS prototype ([`PROTOTYPES`]): joy, sadness, anger, fear,
//! surprise and disgust are EMFACS's prototypes of the six basic emotions (Ekman and Friesen;
//! the units per family as listed in Ekman, Friesen and Hager's FACS Investigator's Guide,
//! 2002), the MPEG-4 standard's descriptions deciding between its variants; trust and
//! anticipation have none, and are argued from Plutchik's descriptions (acceptance: a calm,
//! open face; anticipation: the focused, expectant look of vigilance). The units become FAPs
//! through `mpeg4::action_units` (Greta's AU library, with DynaFeX's AU9 and head units) and
//! Greta's combination rule. Values are in FAPU (AU for angles).
//!
//! Intensity. A prototype has a mild form and a full one. At intensity a the face is
//! a M + r(a) (F - M), r(a) = max(0, (a - 0.4) / 0.6): low intensities are the mild form scaled
//! down (subtle), and from 0.4 the units that make the expression unmistakable (the parted lips
//! of a broad smile, the bared teeth of anger, the dropped jaw of surprise) come in, all there at
//! 1. Above 1 both extrapolate, each FAP clamped to its plausible range (the FAP table's bounds).
//!
//! Derived emotions. `PaperMean`: the plain mean of the scaled profiles of every present axis
//! (the paper's rule for two; the same mean for three or four). `IntensityWeighted`: the sum of
//! the scaled profiles weighted by each axis' share |a_k| / sum |a| of the intensity, which equals
//! the mean for equal intensities and stays continuous as an axis fades in or out.

use crate::clip::model::DerivedBlend;
use crate::emotion::{EmotionVector, Family};
use crate::mpeg4::action_units::combine;
use crate::mpeg4::fap::{FAP_COUNT, FapId, plausible_range};
use wide::f32x8;

/// A family's face as FACS action units (number, intensity 0-1): its mild and its full form.
#[derive(Clone, Copy, Debug)]
pub struct Prototype {
    /// The family.
    pub family: Family,
    /// The units at low intensity, scaled by it.
    pub mild: &'static [(u8, f32)],
    /// The units at intensity 1.
    pub full: &'static [(u8, f32)],
    /// Where the units come from.
    pub source: &'static str,
}

/// The intensity from which a prototype's full form comes in.
pub const FULL_FROM: f32 = 0.4;

/// How much of the full form's difference from the mild one shows at intensity `a` (>= 0).
#[inline]
pub fn full_share(a: f32) -> f32 {
    ((a - FULL_FROM) / (1.0 - FULL_FROM)).max(0.0)
}

/// Trust and anticipation have one form: no published prototype says what strengthens them.
const TRUST: &[(u8, f32)] = &[(1, 0.2), (6, 0.3), (12, 0.4), (43, 0.1), (55, 0.4)];
const ANTICIPATION: &[(u8, f32)] = &[(4, 0.4), (7, 0.3), (24, 0.3), (54, 0.35)];

/// The eight prototypes.
pub static PROTOTYPES: [Prototype; 8] = [
    Prototype {
        family: Family::Joy,
        mild: &[(6, 1.0), (12, 1.0)],
        full: &[(6, 1.0), (12, 1.0), (25, 0.6), (10, 0.4)],
        source: "EMFACS happiness 6+12; a broad smile parts the lips over the upper teeth (25, a \
                 little 10), as the standard's joy: mouth open, corners pulled back",
    },
    Prototype {
        family: Family::Sadness,
        mild: &[(1, 1.0), (4, 1.0), (15, 1.0), (43, 0.15)],
        full: &[(1, 1.0), (4, 1.0), (15, 1.0), (17, 0.5), (43, 0.15), (54, 0.5), (64, 0.15)],
        source: "EMFACS sadness 1+4+15, with 17 at full; the standard's eyes slightly closed (43 \
                 slight); head and gaze lowered (54, 64)",
    },
    Prototype {
        family: Family::Anger,
        mild: &[(4, 0.8), (5, 0.3), (7, 0.3), (23, 1.0)],
        full: &[(4, 1.0), (5, 1.0), (7, 1.0), (10, 1.0), (23, 0.5), (25, 1.0)],
        source: "EMFACS anger 4+5+7+23 (lips pressed; Greta's intensities); at full \
                 4+5+7+10+23+25, the mouth opened to show the teeth (the standard's second form)",
    },
    Prototype {
        family: Family::Fear,
        mild: &[(1, 1.0), (2, 1.0), (4, 1.0), (5, 0.5), (20, 0.5)],
        full: &[(1, 1.0), (2, 1.0), (4, 1.0), (5, 1.0), (20, 1.0), (25, 1.0)],
        source: "EMFACS fear 1+2+4+5+20, with 25 at full (lips stretched apart)",
    },
    Prototype {
        family: Family::Disgust,
        mild: &[(9, 1.0), (15, 1.0)],
        full: &[(9, 1.0), (10, 1.0), (15, 1.0), (16, 0.5), (25, 0.5)],
        source: "EMFACS disgust 9+15+16 and 10+16+25: the nose wrinkled, the upper lip raised",
    },
    Prototype {
        family: Family::Surprise,
        mild: &[(1, 1.0), (2, 1.0), (5, 0.5)],
        full: &[(1, 1.0), (2, 1.0), (5, 1.0), (26, 1.0)],
        source: "EMFACS surprise 1+2+5B+26: brows raised, upper lids wide, the jaw dropped at full",
    },
    Prototype {
        family: Family::Trust,
        mild: TRUST,
        full: TRUST,
        source: "Plutchik's acceptance: a soft closed smile with a little warmth at the eyes \
                 (12, 6), relaxed lids (43 slight), inner brows lifted in attention (1), the \
                 head tilted (55)",
    },
    Prototype {
        family: Family::Anticipation,
        mild: ANTICIPATION,
        full: ANTICIPATION,
        source: "Plutchik's anticipation (vigilance): brows drawn down in concentration (4), \
                 lids narrowed (7), lips lightly pressed (24), the head lowered to look out \
                 from under the brows (54)",
    },
];

/// The prototype of a family.
pub fn prototype(family: Family) -> &'static Prototype {
    let k = match family {
        Family::Joy => 0,
        Family::Sadness => 1,
        Family::Anger => 2,
        Family::Fear => 3,
        Family::Disgust => 4,
        Family::Surprise => 5,
        Family::Trust => 6,
        Family::Anticipation => 7,
    };
    &PROTOTYPES[k]
}

/// The dense profile (68 values) of a family at intensity 1: its full form.
pub fn profile(family: Family) -> [f32; FAP_COUNT] {
    within_ranges(combine(prototype(family).full))
}

/// The dense mild form of a family (the face per unit of intensity below [`FULL_FROM`]).
pub fn mild_profile(family: Family) -> [f32; FAP_COUNT] {
    within_ranges(combine(prototype(family).mild))
}

/// Each FAP clamped to its plausible range: a few of Greta's rows go past the FAP table's
/// bounds at full intensity (AU7's lower lids).
fn within_ranges(mut v: [f32; FAP_COUNT]) -> [f32; FAP_COUNT] {
    for id in FapId::all() {
        let (lo, hi) = plausible_range(id);
        v[id.index()] = v[id.index()].clamp(lo, hi);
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
    // The face at any intensity up to 1 lies between 0, the mild form and the full one.
    for family in Family::ALL {
        for (k, (m, f)) in mild_profile(family).iter().zip(profile(family)).enumerate() {
            widen(k, *m);
            widen(k, f);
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
    /// The mild forms.
    profiles: [[Lanes; 2]; 4],
    /// Full minus mild, same index; `None` where a family has one form.
    fuller: [[Option<Lanes>; 2]; 4],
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
        let family = |axis: usize, side: usize| crate::emotion::Axis::ALL[axis].family(side == 0);
        let profiles =
            std::array::from_fn(|axis| std::array::from_fn(|side| to_lanes(&mild_profile(family(axis, side)))));
        let fuller = std::array::from_fn(|axis| {
            std::array::from_fn(|side| {
                let (mild, full) = (mild_profile(family(axis, side)), profile(family(axis, side)));
                (mild != full).then(|| to_lanes(&std::array::from_fn(|k| full[k] - mild[k])))
            })
        });
        let mut lo = [0.0; FAP_COUNT];
        let mut hi = [0.0; FAP_COUNT];
        for f in FapId::all() {
            (lo[f.index()], hi[f.index()]) = plausible_range(f);
        }
        ProfileBank { profiles, fuller, lo, hi }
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
        // Up to two terms an axis: its mild form and, above FULL_FROM, the step to the full one.
        let mut weights = [f32x8::ZERO; 8];
        let mut profiles: [&Lanes; 8] = [&self.profiles[0][0]; 8];
        let mut present = 0;
        let mut weight_sum = 0.0f32;
        let mut extrapolated = false;
        for (axis, &value) in a.iter().enumerate() {
            let m = value.abs();
            if m < PRESENT_FROM {
                continue;
            }
            extrapolated |= m > 1.0;
            let w = match blend {
                DerivedBlend::PaperMean => m / count as f32,
                DerivedBlend::IntensityWeighted => m * m / total,
            };
            weight_sum += w;
            let side = usize::from(value < 0.0);
            weights[present] = f32x8::splat(w);
            profiles[present] = &self.profiles[axis][side];
            present += 1;
            if let (Some(step), true) = (&self.fuller[axis][side], m > FULL_FROM) {
                // The axis' share of the blend (w / m) times how far its full form has come in.
                weights[present] = f32x8::splat(w / m * full_share(m));
                profiles[present] = step;
                present += 1;
            }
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
        // Every form lies inside the FAP ranges and every range holds 0; up to intensity 1 an
        // axis is (a - r) M + r F with r <= a, so a combination with weights summing to at most
        // 1 does too: only extrapolation needs the clamp (past 1 the full form's share r can
        // outgrow a, so even a small weight can leave a range).
        if extrapolated || weight_sum > 1.0 {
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
    fn extrapolated_axes_with_a_small_share_stay_inside_the_ranges() {
        // Past intensity 1 the full form's share r(a) outgrows a, so an extrapolated axis whose
        // weight is small (the paper's mean over several axes) could leave a FAP's range.
        let bank = ProfileBank::new();
        let mut out = [0.0; FAP_COUNT];
        for blend in [DerivedBlend::PaperMean, DerivedBlend::IntensityWeighted] {
            for i in 0..=40 {
                for j in -10..=10 {
                    for axis in 0..4 {
                        let mut u = [0.0f32, 0.0, 0.0, 0.0];
                        u[axis] = 1.0 + i as f32 * 0.05;
                        u[(axis + 2) % 4] = j as f32 * 0.1;
                        for sign in [1.0f32, -1.0] {
                            u[axis] = u[axis].abs() * sign;
                            bank.emotion_faps_into(EmotionVector(u), blend, &mut out);
                            for (f, v) in out.iter().enumerate() {
                                let (lo, hi) = crate::mpeg4::fap::plausible_range(FapId::from_index(f).unwrap());
                                assert!(*v >= lo && *v <= hi, "{u:?} {blend:?}: FAP {} = {v}", f + 1);
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn every_family_has_a_profile_with_no_high_level_faps_inside_the_ranges() {
        for f in Family::ALL {
            let p = prototype(f);
            assert_eq!(p.family, f);
            assert_eq!(PROTOTYPES.iter().filter(|p| p.family == f).count(), 1, "{f:?}: one prototype");
            for &(au, intensity) in p.mild.iter().chain(p.full) {
                assert!(crate::mpeg4::action_units::action_unit(au).is_some(), "{f:?}: no AU{au}");
                assert!((0.0..=1.0).contains(&intensity), "{f:?}: AU{au} x{intensity}");
            }
            for form in [mild_profile(f), profile(f)] {
                assert!(form.iter().filter(|v| **v != 0.0).count() >= 8, "{f:?}");
                for id in FapId::all() {
                    let v = form[id.index()];
                    let (lo, hi) = plausible_range(id);
                    assert!(v == 0.0 || (!id.is_high_level() && v >= lo && v <= hi), "{f:?} {id} = {v}");
                }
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
        assert_eq!(huge[fap(8)], plausible_range(FapId::new(8).unwrap()).0, "clamped to its range");
        let max = bank.emotion_faps(EmotionVector::from_family(Family::Joy, 3.0), DerivedBlend::PaperMean).unwrap();
        assert_eq!(max[fap(41)], 900.0, "1200 is clamped to lift_l_cheek's range");
        assert!(bank.emotion_faps(EmotionVector::NEUTRAL, DerivedBlend::PaperMean).is_none());
    }

    #[test]
    fn low_intensities_scale_the_mild_form_and_the_full_one_comes_in_by_one() {
        let bank = ProfileBank::new();
        let at = |f: Family, a: f32| {
            bank.emotion_faps(EmotionVector::from_family(f, a), DerivedBlend::IntensityWeighted).unwrap()
        };
        for f in Family::ALL {
            let (mild, full) = (mild_profile(f), profile(f));
            let subtle = at(f, 0.3);
            assert!(subtle.iter().zip(mild).all(|(v, m)| (v - 0.3 * m).abs() < 1e-3), "{f:?} at 0.3");
            let whole = at(f, 1.0);
            assert!(whole.iter().zip(full).all(|(v, m)| (v - m).abs() < 1e-3), "{f:?} at 1");
        }
        // Joy's lips part only above FULL_FROM: the lower lip (FAP 5) drops from 0.4 on.
        let lower_lip = |a: f32| at(Family::Joy, a)[fap(5)];
        assert!(lower_lip(0.4) > 0.0 && lower_lip(0.7) < lower_lip(0.4) && lower_lip(1.0) < lower_lip(0.7));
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
