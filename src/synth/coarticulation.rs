//! Coarticulation: how the viseme targets of neighbouring phonemes blend into one mouth shape at
//! each instant, with a dominance-function model in the spirit of Cohen and Massaro (1993).
//!
//! Each segment j has a target T_j (its viseme's mouth shape), a centre c_j and a hold
//! half-width h_j = max(0.3 (end - start), MIN_HOLD_SECS / 2): within c_j +- h_j its dominance is
//! at its peak alpha_v, so every phoneme, however short, shows its shape for a minimum time.
//! Outside, dominance falls as alpha_v exp(-theta d), d the distance beyond the hold, with a rate
//! theta_before for times before the segment (anticipation: rounding for u/w/ch starts early)
//! and theta_after after it (carry-over). The mouth is sum D_j T_j / sum D_j over the segment
//! under t and its three neighbours on each side. Bilabials and labiodentals (p b m f v) dominate
//! strongly so the lips really close; tongue consonants (t d k g n l) dominate weakly and take
//! their lip shape from the vowels around them.

use super::viseme_profiles::all_shapes;
use crate::mpeg4::viseme::{VISEME_COUNT, Viseme};
use wide::f32x8;

/// Every segment shows its shape for at least this long.
pub const MIN_HOLD_SECS: f32 = 0.06;

/// Neighbours considered on each side (the window of 7 fits one 8-lane vector).
const WINDOW: usize = 3;

/// (alpha, theta_before, theta_after) per viseme, rates in 1/s.
const DOMINANCE: [(f32, f32, f32); VISEME_COUNT] = [
    (0.6, 22.0, 22.0), // sil
    (5.0, 45.0, 45.0), // PP
    (3.0, 40.0, 40.0), // FF
    (1.5, 35.0, 35.0), // TH
    (0.8, 35.0, 35.0), // DD
    (0.6, 35.0, 35.0), // kk
    (2.0, 18.0, 30.0), // CH
    (1.2, 35.0, 35.0), // SS
    (0.8, 35.0, 35.0), // nn
    (1.5, 20.0, 30.0), // RR
    (1.2, 25.0, 25.0), // aa
    (1.0, 25.0, 25.0), // E
    (1.0, 25.0, 25.0), // ih
    (1.5, 15.0, 25.0), // oh
    (2.0, 12.0, 22.0), // ou
];

#[derive(Clone, Copy, Debug)]
struct Segment {
    start: f32,
    end: f32,
    centre: f32,
    hold: f32,
    alpha: f32,
    rate_before: f32,
    rate_after: f32,
    viseme: u8,
    /// The phoneme's articulation strength: its shape's share of the mouth is scaled by it.
    strength: f32,
}

/// A mouth shape padded to 32 lanes: four 8-lane vectors.
type Lanes = [f32x8; 4];

/// The mouth of speech at one instant, kept unnormalised so a caller scales it once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeechMouth {
    /// sum D_j T_j over the window (silence contributes no shape), in [`MOUTH_FAPS`] order,
    /// padded to 32 lanes.
    ///
    /// [`MOUTH_FAPS`]: crate::mpeg4::MOUTH_FAPS
    pub sum: [f32; 32],
    /// sum D_j over all segments of the window.
    pub den_all: f32,
    /// sum D_j over its non-silent segments.
    pub den_speech: f32,
    /// Whether the segment under t is a non-silent phoneme.
    pub in_speech: bool,
}

impl SpeechMouth {
    /// Nothing spoken.
    pub const SILENT: SpeechMouth = SpeechMouth { sum: [0.0; 32], den_all: 0.0, den_speech: 0.0, in_speech: false };

    /// 1 / sum D over all segments (0 when there is no dominance at all).
    pub fn inv_all(&self) -> f32 {
        if self.den_all > 0.0 { 1.0 / self.den_all } else { 0.0 }
    }

    /// 1 / sum D over speech segments (0 in silence).
    pub fn inv_speech(&self) -> f32 {
        if self.den_speech > 0.0 { 1.0 / self.den_speech } else { 0.0 }
    }

    /// Share of dominance held by speech, 0 (silence) ..= 1.
    pub fn speech_weight(&self) -> f32 {
        self.den_speech * self.inv_all()
    }

    /// The coarticulated shape including silence's pull to neutral (sum D T / sum D).
    pub fn shape(&self) -> [f32; 26] {
        let k = self.inv_all();
        std::array::from_fn(|i| self.sum[i] * k)
    }

    /// The shape over speech segments only (sum D T / sum over non-silent D).
    pub fn speech_shape(&self) -> [f32; 26] {
        let k = self.inv_speech();
        std::array::from_fn(|i| self.sum[i] * k)
    }
}

/// Lane masks: `LANE_MASKS[n]` keeps the first n of 8 lanes.
const LANE_MASKS: [[f32; 8]; 9] = {
    let mut m = [[0.0f32; 8]; 9];
    let mut n = 0;
    while n <= 8 {
        let mut k = 0;
        while k < n {
            m[n][k] = 1.0;
            k += 1;
        }
        n += 1;
    }
    m
};

/// The segments as columns, padded with 8 inert entries, so a window of 8 neighbours is one
/// contiguous load per field.
#[derive(Clone, Debug, Default)]
struct Columns {
    centre: Vec<f32>,
    hold: Vec<f32>,
    before: Vec<f32>,
    after: Vec<f32>,
    alpha: Vec<f32>,
    speech: Vec<f32>,
}

fn lanes_at(v: &[f32], at: usize) -> f32x8 {
    let mut lane = [0.0f32; 8];
    lane.copy_from_slice(&v[at..at + 8]);
    f32x8::from(lane)
}

/// A phoneme track compiled for fast sampling.
#[derive(Clone, Debug, Default)]
pub struct CoarticulatedTrack {
    segments: Vec<Segment>,
    columns: Columns,
    shapes: Vec<Lanes>,
}

impl CoarticulatedTrack {
    /// Compiles (start, end, viseme) segments, in time order.
    pub fn new(segments: impl IntoIterator<Item = (f32, f32, Viseme)>) -> Self {
        Self::with_strengths(segments.into_iter().map(|(a, b, v)| (a, b, v, 1.0)))
    }

    /// Compiles (start, end, viseme, strength) segments, in time order.
    pub fn with_strengths(segments: impl IntoIterator<Item = (f32, f32, Viseme, f32)>) -> Self {
        let segments = segments
            .into_iter()
            .map(|(start, end, v, strength)| {
                let (alpha, rate_before, rate_after) = DOMINANCE[v as usize];
                Segment {
                    start,
                    end,
                    centre: 0.5 * (start + end),
                    hold: (0.3 * (end - start)).max(0.5 * MIN_HOLD_SECS),
                    alpha,
                    rate_before,
                    rate_after,
                    viseme: v.number(),
                    strength,
                }
            })
            .collect();
        let shapes = all_shapes()
            .iter()
            .map(|s| {
                let mut padded = [0.0f32; 32];
                padded[..26].copy_from_slice(s);
                std::array::from_fn(|q| f32x8::from(&padded[8 * q..8 * q + 8]))
            })
            .collect();
        let segments: Vec<Segment> = segments;
        let pad = |f: &dyn Fn(&Segment) -> f32, fill: f32| -> Vec<f32> {
            segments.iter().map(f).chain(std::iter::repeat_n(fill, 8)).collect()
        };
        let columns = Columns {
            centre: pad(&|s| s.centre, 0.0),
            hold: pad(&|s| s.hold, f32::INFINITY),
            before: pad(&|s| s.rate_before, 0.0),
            after: pad(&|s| s.rate_after, 0.0),
            alpha: pad(&|s| s.alpha, 0.0),
            speech: pad(&|s| if s.viseme != 0 { 1.0 } else { 0.0 }, 0.0),
        };
        CoarticulatedTrack { segments, columns, shapes }
    }

    /// Whether any phoneme's strength is not 1 (the mouth then needs clamping to its ranges).
    pub fn has_strengths(&self) -> bool {
        self.segments.iter().any(|s| s.strength != 1.0)
    }

    /// Whether there are no segments.
    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }

    /// End of the last segment.
    pub fn end_secs(&self) -> f32 {
        self.segments.last().map_or(0.0, |s| s.end)
    }

    /// The index of the segment under `t` (or the nearest one), updating `cursor` so sequential
    /// sampling is O(1) per frame.
    fn locate(&self, t: f32, cursor: &mut usize) -> usize {
        let n = self.segments.len();
        let fits = |i: usize| self.segments[i].start <= t && (i + 1 >= n || self.segments[i + 1].start > t);
        let mut i = (*cursor).min(n - 1);
        if !fits(i) {
            i = if i + 1 < n && fits(i + 1) {
                i + 1
            } else {
                self.segments.partition_point(|s| s.start <= t).saturating_sub(1)
            };
        }
        *cursor = i;
        i
    }

    /// The mouth at `t`, or `None` when there is no track or `t` lies outside it.
    pub fn sample(&self, t: f32, cursor: &mut usize) -> Option<SpeechMouth> {
        let mut mouth = SpeechMouth::SILENT;
        self.sample_into(t, cursor, &mut mouth).then_some(mouth)
    }

    /// [`Self::sample`] into a caller's buffer; false when there is no track or `t` lies
    /// outside it (`out` is then unchanged).
    #[inline]
    pub fn sample_into(&self, t: f32, cursor: &mut usize, out: &mut SpeechMouth) -> bool {
        if self.segments.is_empty() {
            return false;
        }
        let (first, last) = (self.segments[0].start, self.end_secs());
        if t < first || t >= last {
            return false;
        }
        let i = self.locate(t, cursor);
        let lo = i.saturating_sub(WINDOW);
        let hi = (i + WINDOW + 1).min(self.segments.len());
        // Dominance of the (up to 7) neighbours in one 8-lane pass without branches (branches on
        // per-frame data mispredict and cost more than the arithmetic they would skip).
        let c = &self.columns;
        let offset = f32x8::splat(t) - lanes_at(&c.centre, lo);
        let d = (offset.abs() - lanes_at(&c.hold, lo)).max(f32x8::ZERO);
        let rate = offset.simd_lt(f32x8::ZERO).bitselect(lanes_at(&c.before, lo), lanes_at(&c.after, lo));
        // Past e^-9 (1.2e-4 of its peak) a neighbour moves the mouth by well under 0.1 FAPU:
        // weight 0.
        let exponent = (rate * d).min(f32x8::splat(10.0));
        let in_window = f32x8::from(LANE_MASKS[hi - lo]);
        let weights = lanes_at(&c.alpha, lo) * super::simd::exp_neg(exponent) * in_window;
        let dom = exponent.simd_gt(f32x8::splat(9.0)).bitselect(f32x8::ZERO, weights);
        let dom_speech = dom * lanes_at(&c.speech, lo);
        // Silence's shape is all zeros, so only the weights of speech lanes matter.
        let weights = dom_speech.to_array();
        let mut num: Lanes = [f32x8::ZERO; 4];
        for (s, &w) in self.segments[lo..hi].iter().zip(&weights) {
            let shape = &self.shapes[s.viseme as usize];
            let w = f32x8::splat(w * s.strength);
            for (n, x) in num.iter_mut().zip(shape) {
                *n += w * *x;
            }
        }
        for (q, n) in num.iter().enumerate() {
            out.sum[8 * q..8 * q + 8].copy_from_slice(&n.to_array());
        }
        out.den_all = dom.reduce_add();
        out.den_speech = dom_speech.reduce_add();
        out.in_speech = self.segments[i].viseme != 0 && t < self.segments[i].end;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::viseme_profiles::mouth_shape;

    fn track(list: &[(f32, f32, Viseme)]) -> CoarticulatedTrack {
        CoarticulatedTrack::new(list.iter().copied())
    }

    /// Inner-lip gap at the middle: -FAP 4 - FAP 5 (columns 1 and 2).
    fn gap(shape: &[f32; 26]) -> f32 {
        -shape[1] - shape[2]
    }

    #[test]
    fn a_bilabial_between_open_vowels_still_closes_the_lips() {
        let t = track(&[(0.0, 0.2, Viseme::AA), (0.2, 0.26, Viseme::PP), (0.26, 0.5, Viseme::AA)]);
        let mut c = 0;
        let m = t.sample(0.23, &mut c).unwrap();
        assert!(gap(&m.shape()) <= 0.0, "lips must touch during p: gap {}", gap(&m.shape()));
        let open = t.sample(0.1, &mut c).unwrap();
        assert!(gap(&open.shape()) > 0.8 * gap(mouth_shape(Viseme::AA)));
    }

    #[test]
    fn rounding_is_anticipated_across_a_consonant() {
        // "s-t-u": the protrusion of u (push_t_lip, column 14) begins during t.
        let t = track(&[(0.0, 0.1, Viseme::SS), (0.1, 0.16, Viseme::DD), (0.16, 0.4, Viseme::OU)]);
        let mut c = 0;
        let during_t = t.sample(0.13, &mut c).unwrap().shape()[14];
        assert!(during_t > 0.2 * mouth_shape(Viseme::OU)[14], "{during_t}");
    }

    #[test]
    fn motion_is_continuous_not_a_step_per_phoneme() {
        let t = track(&[(0.0, 0.15, Viseme::AA), (0.15, 0.3, Viseme::IH), (0.3, 0.45, Viseme::OU)]);
        let mut c = 0;
        let mut prev = t.sample(0.0, &mut c).unwrap().shape();
        for i in 1..450 {
            let now = t.sample(i as f32 * 0.001, &mut c).unwrap().shape();
            let jump = prev.iter().zip(&now).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
            assert!(jump < 15.0, "jump of {jump} FAPU in 1 ms at {}", i as f32 * 0.001);
            prev = now;
        }
    }

    #[test]
    fn silence_and_outside_the_track() {
        let t = track(&[(0.0, 1.0, Viseme::Sil), (1.0, 1.2, Viseme::AA), (1.2, 2.0, Viseme::Sil)]);
        let mut c = 0;
        let quiet = t.sample(0.3, &mut c).unwrap();
        assert!(!quiet.in_speech && quiet.speech_weight() < 0.01);
        let talking = t.sample(1.1, &mut c).unwrap();
        assert!(talking.in_speech && talking.speech_weight() > 0.5);
        assert!(t.sample(2.5, &mut c).is_none());
        assert!(CoarticulatedTrack::default().sample(0.0, &mut 0).is_none());
    }
}
