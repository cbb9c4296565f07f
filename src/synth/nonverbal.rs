//! Non-verbal motion (paper section 5, g: (H, t) -> F): blinks, gaze saccades and idle head
//! motion, all deterministic from the clip's seed and modulated by the emotion.
//!
//! - Blinks: a schedule made once per clip by thinning seeded candidates. The candidates depend
//!   on the seed and the rate alone: gaps of 60 / (2.5 rate), the fastest any emotion blinks,
//!   times a uniform factor in [0.4, 1.6], at least 0.8 s. Each candidate draws its own uniform
//!   number and is a blink when that number is below factor x rate x (mean candidate gap) / 60,
//!   with the emotion's factor at the candidate's time: 1 + 0.6 fear + 0.3 anger + 0.2 sadness -
//!   0.4 surprise - 0.4 anticipation, clamped to [0.3, 2.5] (people blink more when anxious or
//!   aroused, less when staring or concentrating). So the rate is rate x factor on average,
//!   blinks are at least 0.8 s apart, and an emotion edit only adds or drops blinks where it
//!   changes the emotion: every other blink keeps its exact time. A blink closes in 80 ms, stays
//!   shut 40 ms and opens in 150 ms; the upper lid travels to meet the lower lid wherever the
//!   emotion put it.
//! - Gaze: fixations of mean 1.6 s (x 0.5 with fear, x 1.8 with anticipation), 60% of them back
//!   near the listener (within 2 degrees), the others within 7 degrees left/right and 4 up/down;
//!   sadness looks down. Saccades take 40 ms.
//! - Head: smooth value noise per axis (Catmull-Rom through seeded random knots 0.9 s apart for
//!   pitch, 1.3 s for yaw, 1.7 s for roll) of up to about 1.2 degrees pitch, 1.8 degrees yaw and
//!   0.7 degrees roll, times `head_motion`, times (1 + 0.6 arousal) with arousal =
//!   max(|y|, |w|, joy), plus up to 40% more while speaking.

use crate::emotion::EmotionVector;
use crate::mpeg4::fap::FapId;
use crate::mpeg4::frame::{FapFrame, FapMask};

/// SplitMix64: a tiny, fixed, well-distributed generator. Hand-written on purpose so a clip's
/// motion never changes when a dependency updates its algorithms.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed and a stream id (different motions use different streams).
    pub fn new(seed: u64, stream: u64) -> Self {
        SplitMix64(seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }
}

/// Blink timing.
pub const BLINK_CLOSE_SECS: f32 = 0.08;
/// Time fully closed.
pub const BLINK_HOLD_SECS: f32 = 0.04;
/// Time to open again.
pub const BLINK_OPEN_SECS: f32 = 0.15;
const BLINK_SECS: f32 = BLINK_CLOSE_SECS + BLINK_HOLD_SECS + BLINK_OPEN_SECS;
/// The shortest time between two automatic blinks (also between their candidates).
const MIN_BLINK_GAP_SECS: f32 = 0.8;
/// The largest [`blink_rate_factor`]: the candidates come this much faster than the calm rate.
const MAX_BLINK_RATE_FACTOR: f32 = 2.5;
const SACCADE_SECS: f32 = 0.04;

/// Smooth deterministic noise: a Catmull-Rom spline through random knots in [-amp, amp].
#[derive(Clone, Debug, Default)]
struct ValueNoise {
    knots: Vec<f32>,
    inv_spacing: f32,
}

impl ValueNoise {
    fn new(rng: &mut SplitMix64, spacing_secs: f32, amp: f32, duration_secs: f32) -> Self {
        let count = (duration_secs.max(0.0) / spacing_secs) as usize + 4;
        ValueNoise { knots: (0..count).map(|_| rng.range(-amp, amp)).collect(), inv_spacing: 1.0 / spacing_secs }
    }

    #[inline]
    fn at(&self, t: f32) -> f32 {
        let u = (t * self.inv_spacing).max(0.0);
        let i = u as usize;
        let f = u - i as f32;
        let last = self.knots.len().saturating_sub(1);
        let k = |j: usize| self.knots.get(j.min(last)).copied().unwrap_or(0.0);
        let (p0, p1, p2, p3) = (k(i.saturating_sub(1)), k(i), k(i + 1), k(i + 2));
        // Catmull-Rom: passes through the knots with continuous slope.
        0.5 * (2.0 * p1 + f * (p2 - p0 + f * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3 + f * (3.0 * (p1 - p2) + p3 - p0))))
    }
}

const fn fap_mask(numbers: &[u8]) -> FapMask {
    let mut m = FapMask::NONE;
    let mut k = 0;
    while k < numbers.len() {
        if let Some(id) = FapId::new(numbers[k]) {
            m = m.with(id);
        }
        k += 1;
    }
    m
}

/// The eyelids (FAPs 19-22): always driven, so a blink can close them.
const LID_MASK: FapMask = fap_mask(&[19, 20, 21, 22]);
/// The eyeballs' yaw and pitch (FAPs 23-26).
const EYE_MASK: FapMask = fap_mask(&[23, 24, 25, 26]);
/// Head pitch, yaw, roll (FAPs 48-50).
const HEAD_MASK: FapMask = fap_mask(&[48, 49, 50]);

/// Settings of the non-verbal generators (from the clip).
#[derive(Clone, Debug, PartialEq)]
pub struct NonVerbalSettings {
    /// Seed.
    pub seed: u64,
    /// Automatic blinks on.
    pub blinks: bool,
    /// Calm blink rate.
    pub blink_rate_per_min: f32,
    /// Hand-placed blinks.
    pub extra_blinks_secs: Vec<f32>,
    /// Automatic blinks to drop.
    pub removed_blinks_secs: Vec<f32>,
    /// Head sway scale.
    pub head_motion: f32,
    /// Saccades on.
    pub gaze: bool,
}

/// The blink-rate factor of an emotion (module docs).
pub fn blink_rate_factor(u: EmotionVector) -> f32 {
    let [x, y, _, w] = u.axes();
    (1.0 + 0.6 * (-y).max(0.0) + 0.3 * y.max(0.0) + 0.2 * (-x).max(0.0) - 0.4 * w.max(0.0) - 0.4 * (-w).max(0.0))
        .clamp(0.3, MAX_BLINK_RATE_FACTOR)
}

/// E[max(floor, mean U)] with U uniform in [0.4, 1.6]: the mean gap between blink candidates.
fn floored_mean_gap(mean: f32, floor: f32) -> f32 {
    let (lo, hi) = (0.4 * mean, 1.6 * mean);
    if floor <= lo {
        mean
    } else if floor >= hi {
        floor
    } else {
        (floor * (floor - lo) + 0.5 * (hi * hi - floor * floor)) / (hi - lo)
    }
}

/// Automatic blink times over [0, duration): seeded candidates kept with a probability set by
/// the emotion at each one alone (module docs), so no blink depends on the emotion elsewhere.
fn automatic_blinks(
    settings: &NonVerbalSettings,
    duration_secs: f32,
    emotion_at: impl Fn(f32) -> EmotionVector,
) -> Vec<f32> {
    let mut blinks = Vec::new();
    let on = settings.blinks && settings.blink_rate_per_min > 0.0;
    if !on {
        return blinks;
    }
    let mut rng = SplitMix64::new(settings.seed, 1);
    let fastest_mean = 60.0 / (settings.blink_rate_per_min * MAX_BLINK_RATE_FACTOR);
    // The chance a calm (factor 1) candidate is a blink: calm rate x mean candidate gap.
    let calm_keep = settings.blink_rate_per_min * floored_mean_gap(fastest_mean, MIN_BLINK_GAP_SECS) / 60.0;
    let mut t = rng.range(0.3, 1.0) * fastest_mean;
    while t < duration_secs {
        // Both numbers are drawn for every candidate, so later candidates never depend on this one.
        let keep = rng.unit();
        let gap = (fastest_mean * rng.range(0.4, 1.6)).max(MIN_BLINK_GAP_SECS);
        let removed = settings.removed_blinks_secs.iter().any(|r| (r - t).abs() < 0.2);
        if keep < calm_keep * blink_rate_factor(emotion_at(t)) && !removed {
            blinks.push(t);
        }
        t += gap;
    }
    blinks
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Fixation {
    start: f32,
    yaw_au: f32,
    pitch_au: f32,
}

/// The compiled non-verbal motion of one clip.
#[derive(Clone, Debug, Default)]
pub struct NonVerbalTrack {
    blink_starts: Vec<f32>,
    fixations: Vec<Fixation>,
    /// Head sway: one value-noise curve per axis (pitch, yaw, roll).
    head: [ValueNoise; 3],
    head_scale: f32,
}

/// Per-frame cursors for sequential sampling.
#[derive(Clone, Copy, Debug, Default)]
pub struct NonVerbalCursor {
    blink: usize,
    fixation: usize,
}

impl NonVerbalTrack {
    /// Builds the schedules over [0, duration) given the emotion over time.
    pub fn new(settings: &NonVerbalSettings, duration_secs: f32, emotion_at: impl Fn(f32) -> EmotionVector) -> Self {
        let mut blink_starts = automatic_blinks(settings, duration_secs, &emotion_at);
        blink_starts.extend(settings.extra_blinks_secs.iter().copied().filter(|t| t.is_finite()));
        blink_starts.sort_by(f32::total_cmp);
        blink_starts.dedup_by(|a, b| (*a - *b).abs() < BLINK_SECS * 0.5);

        let mut fixations = vec![Fixation { start: 0.0, yaw_au: 0.0, pitch_au: 0.0 }];
        if settings.gaze {
            let mut rng = SplitMix64::new(settings.seed, 2);
            let deg = 1745.33f32; // AU per degree (1e-5 rad units).
            let mut t = rng.range(0.5, 1.5) * 1.6;
            while t < duration_secs {
                let [x, y, _, w] = emotion_at(t).axes();
                let (yaw, pitch) = if rng.unit() < 0.6 {
                    (rng.range(-2.0, 2.0) * deg, rng.range(-1.5, 1.5) * deg)
                } else {
                    (rng.range(-7.0, 7.0) * deg, rng.range(-4.0, 4.0) * deg)
                };
                // Positive pitch looks down; sadness lowers the gaze by up to 8 degrees.
                let pitch = pitch + 8.0 * deg * (-x).clamp(0.0, 1.0);
                fixations.push(Fixation { start: t, yaw_au: yaw, pitch_au: pitch });
                let factor = (1.0 - 0.5 * (-y).clamp(0.0, 1.0)) * (1.0 + 0.8 * (-w).clamp(0.0, 1.0));
                t += rng.range(0.5, 1.5) * 1.6 * factor;
            }
        }

        let mut rng = SplitMix64::new(settings.seed, 3);
        let deg = 1745.33f32; // AU per degree
        let head = [(0.9f32, 1.2f32), (1.3, 1.8), (1.7, 0.7)]
            .map(|(spacing_secs, amp_deg)| ValueNoise::new(&mut rng, spacing_secs, amp_deg * deg, duration_secs));
        NonVerbalTrack { blink_starts, fixations, head, head_scale: settings.head_motion }
    }

    /// Blink start times.
    pub fn blinks(&self) -> &[f32] {
        &self.blink_starts
    }

    /// How closed the lids are from blinking at `t`, 0..=1.
    pub fn blink_closure(&self, t: f32, cursor: &mut NonVerbalCursor) -> f32 {
        let b = &self.blink_starts;
        if b.is_empty() {
            return 0.0;
        }
        let mut i = cursor.blink.min(b.len() - 1);
        if b[i] > t || (i + 1 < b.len() && b[i + 1] <= t) {
            i = b.partition_point(|s| *s <= t).saturating_sub(1);
        }
        cursor.blink = i;
        let local = t - b[i];
        if !(0.0..BLINK_SECS).contains(&local) {
            0.0
        } else if local < BLINK_CLOSE_SECS {
            let s = local / BLINK_CLOSE_SECS;
            s * s * (3.0 - 2.0 * s)
        } else if local < BLINK_CLOSE_SECS + BLINK_HOLD_SECS {
            1.0
        } else {
            let s = (local - BLINK_CLOSE_SECS - BLINK_HOLD_SECS) / BLINK_OPEN_SECS;
            1.0 - s * s * (3.0 - 2.0 * s)
        }
    }

    fn gaze(&self, t: f32, cursor: &mut NonVerbalCursor) -> (f32, f32) {
        let f = &self.fixations;
        let mut i = cursor.fixation.min(f.len() - 1);
        if f[i].start > t || (i + 1 < f.len() && f[i + 1].start <= t) {
            i = f.partition_point(|x| x.start <= t).saturating_sub(1);
        }
        cursor.fixation = i;
        let cur = f[i];
        let prev = if i > 0 { f[i - 1] } else { cur };
        let s = ((t - cur.start) / SACCADE_SECS).clamp(0.0, 1.0);
        let s = s * s * (3.0 - 2.0 * s);
        (prev.yaw_au + s * (cur.yaw_au - prev.yaw_au), prev.pitch_au + s * (cur.pitch_au - prev.pitch_au))
    }

    /// Adds blinks, gaze and head motion to a blended frame.
    pub fn apply(
        &self,
        frame: &mut FapFrame,
        t: f32,
        u: EmotionVector,
        speech_weight: f32,
        cursor: &mut NonVerbalCursor,
    ) {
        let closure = self.blink_closure(t, cursor);
        if closure > 0.0 {
            for (upper, lower) in [(18usize, 20usize), (19, 21)] {
                // FAPs 19/20 (upper lids) close onto 21/22 (lower lids): 1024 IRISD = one iris.
                let target = 1024.0 - frame.values[lower];
                frame.values[upper] += closure * (target - frame.values[upper]);
            }
        }
        let mut mask = LID_MASK;
        if !self.fixations.is_empty() {
            let (yaw, pitch) = self.gaze(t, cursor);
            // FAPs 23/24 yaw and 25/26 pitch of both eyes.
            frame.values[22] += yaw;
            frame.values[23] += yaw;
            frame.values[24] += pitch;
            frame.values[25] += pitch;
            mask = mask.union(EYE_MASK);
        }
        if self.head_scale > 0.0 {
            let [x, y, _, w] = u.axes();
            let arousal = y.abs().max(w.abs()).max(x.max(0.0)).min(2.0);
            let scale = self.head_scale * (1.0 + 0.6 * arousal) * (1.0 + 0.4 * speech_weight.clamp(0.0, 1.0));
            // FAPs 48-50: head pitch, yaw, roll.
            for (noise, i) in self.head.iter().zip(47..50) {
                frame.values[i] += scale * noise.at(t);
            }
            mask = mask.union(HEAD_MASK);
        }
        frame.mask = frame.mask.union(mask);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> NonVerbalSettings {
        NonVerbalSettings {
            seed: 7,
            blinks: true,
            blink_rate_per_min: 17.0,
            extra_blinks_secs: vec![],
            removed_blinks_secs: vec![],
            head_motion: 1.0,
            gaze: true,
        }
    }

    #[test]
    fn blink_rate_is_plausible_and_rises_with_fear() {
        let calm = NonVerbalTrack::new(&settings(), 600.0, |_| EmotionVector::NEUTRAL);
        let per_min = calm.blinks().len() as f32 / 10.0;
        assert!((12.0..=22.0).contains(&per_min), "{per_min} blinks/min");
        let afraid =
            NonVerbalTrack::new(&settings(), 600.0, |_| EmotionVector::from_family(crate::emotion::Family::Fear, 1.0));
        assert!(afraid.blinks().len() as f32 > 1.3 * calm.blinks().len() as f32);
    }

    #[test]
    fn the_same_seed_gives_the_same_motion_and_another_seed_does_not() {
        let a = NonVerbalTrack::new(&settings(), 60.0, |_| EmotionVector::NEUTRAL);
        let b = NonVerbalTrack::new(&settings(), 60.0, |_| EmotionVector::NEUTRAL);
        assert_eq!(a.blinks(), b.blinks());
        let mut other = settings();
        other.seed = 8;
        assert_ne!(NonVerbalTrack::new(&other, 60.0, |_| EmotionVector::NEUTRAL).blinks(), a.blinks());
    }

    #[test]
    fn a_blink_closes_the_upper_lid_onto_the_lower_lid() {
        let mut s = settings();
        s.blinks = false;
        s.extra_blinks_secs = vec![1.0];
        let track = NonVerbalTrack::new(&s, 5.0, |_| EmotionVector::NEUTRAL);
        let mut frame = FapFrame::NEUTRAL;
        frame.values[20] = 100.0; // lower left lid raised by the emotion
        let mut c = NonVerbalCursor::default();
        track.apply(&mut frame, 1.0 + BLINK_CLOSE_SECS + 0.01, EmotionVector::NEUTRAL, 0.0, &mut c);
        assert!((frame.values[18] + frame.values[20] - 1024.0).abs() < 1e-3);
        let mut open = FapFrame::NEUTRAL;
        track.apply(&mut open, 2.0, EmotionVector::NEUTRAL, 0.0, &mut c);
        assert_eq!(open.values[18], 0.0);
    }

    #[test]
    fn an_emotion_change_moves_no_automatic_blink_outside_the_time_it_covers() {
        use crate::emotion::Family;
        let (a, b) = (40.0, 55.0);
        for family in [Family::Fear, Family::Surprise, Family::Anger] {
            let mut changed = 0;
            for seed in [1, 7, 2026, 99] {
                let mut s = settings();
                s.seed = seed;
                let calm = NonVerbalTrack::new(&s, 120.0, |_| EmotionVector::NEUTRAL);
                let edited = NonVerbalTrack::new(&s, 120.0, |t| {
                    if (a..b).contains(&t) { EmotionVector::from_family(family, 1.0) } else { EmotionVector::NEUTRAL }
                });
                let outside = |track: &NonVerbalTrack| -> Vec<f32> {
                    track.blinks().iter().copied().filter(|t| !(a - 0.01..b + 0.01).contains(t)).collect()
                };
                assert_eq!(outside(&edited), outside(&calm), "seed {seed}, {family:?} on [{a}, {b})");
                changed += usize::from(edited.blinks() != calm.blinks());
            }
            // The edit does reach the blinks inside the time it covers.
            assert!(changed >= 2, "{family:?} changed the blinks of {changed} seeds");
        }
    }

    #[test]
    fn removed_blinks_are_dropped() {
        let all = NonVerbalTrack::new(&settings(), 30.0, |_| EmotionVector::NEUTRAL);
        let first = all.blinks()[0];
        let mut s = settings();
        s.removed_blinks_secs = vec![first];
        let fewer = NonVerbalTrack::new(&s, 30.0, |_| EmotionVector::NEUTRAL);
        assert!(!fewer.blinks().contains(&first));
        assert_eq!(fewer.blinks(), &all.blinks()[1..], "the other blinks stay put");
    }

    #[test]
    fn automatic_blinks_stay_apart_and_follow_the_rate_setting() {
        let fear = EmotionVector::from_family(crate::emotion::Family::Fear, 1.0);
        for rate in [5.0, 17.0, 40.0] {
            let mut s = settings();
            s.blink_rate_per_min = rate;
            let track = NonVerbalTrack::new(&s, 600.0, |t| if t < 300.0 { EmotionVector::NEUTRAL } else { fear });
            assert!(track.blinks().windows(2).all(|w| w[1] - w[0] >= MIN_BLINK_GAP_SECS - 1e-4), "{rate}/min");
            let calm = track.blinks().iter().filter(|t| **t < 300.0).count() as f32 / 5.0;
            assert!((calm / rate - 1.0).abs() < 0.25, "{calm} blinks/min calm at {rate}/min");
        }
    }
}
