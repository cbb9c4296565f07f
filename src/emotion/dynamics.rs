//! Emotion dynamics (paper section 5): the reaction curve r(t) of an episode (onset, sustain,
//! decay, with linear, smoothstep or exponential shapes), how overlapping episodes combine in H,
//! how consecutive emotions blend over a transition time, how an affective pattern modulates a
//! reaction, and the emotional-instability check.
//!
//! Combination. Episodes are ordered by start. An `add` episode contributes r_j(t) v_j. A `blend`
//! episode contributes r_j(t) v_j times the product over later, started `blend` episodes k of
//! (1 - c_k(t)), where c_k rises from 0 to 1 over the transition time after k starts (smoothstep)
//! and follows k's decay at its end. So a new emotion replaces the previous one over the
//! transition time, and the previous one returns if it outlasts the new one. `override` episodes
//! combine among themselves as blend episodes do, and come first: the others share only what the
//! overrides leave uncovered, (1 - c) over every override felt. The weighted vectors
//! are summed in H: opposite families on one axis cancel. The sum is clamped to H (it is computed,
//! not user input) and then warped by the affective pattern in force.
//!
//! Modulation. An emotion the character amplifies lingers: with d the dominant axis of the
//! episode and f the pattern at the episode's start, m = |f_d(a_d)| / |a_d| clamped to [0.5, 2]
//! multiplies the sustain and the decay. The onset, "usually very fast", is kept.

use super::vector::{Axis, EmotionVector};
use serde::{Deserialize, Serialize};

/// The shape of the onset and decay ramps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CurveShape {
    /// Straight ramps.
    Linear,
    /// 3s^2 - 2s^3: eases in and out.
    #[default]
    Smoothstep,
    /// 1 - e^(-5s), normalised: fast start, slow settle (the paper's fast onset).
    Exponential,
}

impl CurveShape {
    /// The ramp from 0 to 1 at s in [0, 1].
    #[inline]
    pub fn ramp(self, s: f32) -> f32 {
        let s = s.clamp(0.0, 1.0);
        match self {
            CurveShape::Linear => s,
            CurveShape::Smoothstep => s * s * (3.0 - 2.0 * s),
            CurveShape::Exponential => ((1.0 - (-5.0 * s).exp()) * EXP_RAMP_NORM).min(1.0),
        }
    }
}

/// 1 / (1 - e^-5), the normaliser of the exponential ramp.
const EXP_RAMP_NORM: f32 = 1.006_783_7;

/// Whether an episode replaces the current emotion or layers on it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EpisodeMode {
    /// Crossfade from the emotions before it over the transition time.
    #[default]
    Blend,
    /// Add to whatever else is felt.
    Add,
    /// Win over every other episode on its frames, before or after it (the paper's per-frame
    /// authoring: an emotion set on a range is what the range shows); overrides that overlap
    /// crossfade like blend episodes.
    Override,
}

/// r(t): onset, sustain and decay of one episode, times in seconds from its start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReactionCurve {
    /// Rise time.
    pub onset_secs: f32,
    /// Time at full intensity.
    pub sustain_secs: f32,
    /// Fall time.
    pub decay_secs: f32,
    /// Ramp shape.
    pub shape: CurveShape,
}

impl ReactionCurve {
    /// Total length.
    pub fn duration_secs(&self) -> f32 {
        self.onset_secs + self.sustain_secs + self.decay_secs
    }

    /// r at `t_secs` after the start: 0 outside, rising, 1, falling.
    #[inline]
    pub fn value(&self, t_secs: f32) -> f32 {
        if t_secs < 0.0 {
            return 0.0;
        }
        if t_secs < self.onset_secs {
            return self.shape.ramp(t_secs / self.onset_secs);
        }
        let t = t_secs - self.onset_secs;
        if t <= self.sustain_secs {
            return 1.0;
        }
        let t = t - self.sustain_secs;
        if t >= self.decay_secs {
            return 0.0;
        }
        1.0 - self.shape.ramp(t / self.decay_secs)
    }

    /// The decay envelope alone: 1 until the decay starts, then falling to 0.
    #[inline]
    pub fn decay_envelope(&self, t_secs: f32) -> f32 {
        let t = t_secs - self.onset_secs - self.sustain_secs;
        if t <= 0.0 {
            1.0
        } else if t >= self.decay_secs {
            0.0
        } else {
            1.0 - self.shape.ramp(t / self.decay_secs)
        }
    }
}

/// An episode ready for synthesis: where it starts, its curve, and its vector already scaled
/// by its intensity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimedEpisode {
    /// Start time.
    pub start_secs: f32,
    /// Reaction curve (already modulated by the affective pattern).
    pub curve: ReactionCurve,
    /// Intensity times emotion vector.
    pub target: EmotionVector,
    /// Blend, add or override.
    pub mode: EpisodeMode,
    /// The episode's index in its clip (episodes are sorted by start for synthesis).
    pub source: usize,
}

impl TimedEpisode {
    /// End time.
    pub fn end_secs(&self) -> f32 {
        self.start_secs + self.curve.duration_secs()
    }
}

/// The dominant axis of a vector (largest magnitude; `None` when all are zero).
pub fn dominant_axis(v: EmotionVector) -> Option<Axis> {
    let a = v.axes();
    let (i, m) =
        a.iter().enumerate().fold((0, 0.0f32), |best, (i, x)| if x.abs() > best.1 { (i, x.abs()) } else { best });
    (m > 0.0).then(|| Axis::ALL[i])
}

/// The sustain/decay factor m of the modulation rule (module docs), given the warped value of
/// the dominant axis.
pub fn modulation_factor(raw: f32, warped: f32) -> f32 {
    if raw.abs() < 1e-6 { 1.0 } else { (warped.abs() / raw.abs()).clamp(0.5, 2.0) }
}

/// The combined, un-warped state at `t_secs` of episodes sorted by start. `transition_secs` is
/// the crossfade time of blend episodes; `longest_secs` bounds every episode's duration, so only
/// episodes that can still be active are visited. Returns the raw sum (not yet clamped to H).
pub fn combine(episodes: &[TimedEpisode], t_secs: f32, transition_secs: f32, longest_secs: f32) -> [f32; 4] {
    let mut range = (0, 0);
    active_range(episodes, t_secs, longest_secs, &mut range);
    combine_range(&episodes[range.0..range.1], t_secs, transition_secs)
}

/// The indices [from, upto) of the episodes that can be active at `t_secs` (started, and started
/// less than `longest_secs` ago). `range` holds the previous answer: for increasing times it is
/// advanced in place, otherwise it is found again by binary search; either way the result is the
/// same.
#[inline]
pub fn active_range(episodes: &[TimedEpisode], t_secs: f32, longest_secs: f32, range: &mut (usize, usize)) {
    let n = episodes.len();
    let (mut from, mut upto) = *range;
    let oldest = t_secs - longest_secs;
    let valid = from <= upto
        && upto <= n
        && (from == 0 || episodes[from - 1].start_secs < oldest)
        && (upto == 0 || episodes[upto - 1].start_secs <= t_secs);
    if !valid {
        upto = episodes.partition_point(|e| e.start_secs <= t_secs);
        from = episodes[..upto].partition_point(|e| e.start_secs < oldest);
    } else {
        while upto < n && episodes[upto].start_secs <= t_secs {
            upto += 1;
        }
        while from < upto && episodes[from].start_secs < oldest {
            from += 1;
        }
    }
    *range = (from, upto);
}

/// [`combine`] over episodes already narrowed to those that can be active.
#[inline]
pub fn combine_range(episodes: &[TimedEpisode], t_secs: f32, transition_secs: f32) -> [f32; 4] {
    let mut sum = [0.0f32; 4];
    for_each_weight(episodes, t_secs, transition_secs, |e, weight, _| add_scaled(&mut sum, e.target, weight));
    sum
}

/// Calls `f(episode, weight, envelope)` for each episode felt at `t_secs`: the state is the sum
/// of weight times target, and weight / envelope is the share of the episode that shows (below
/// 1 where a later blend or an override covers it). Overrides are layered first; the other
/// episodes share what they leave.
#[inline]
pub fn for_each_weight(
    episodes: &[TimedEpisode],
    t_secs: f32,
    transition_secs: f32,
    mut f: impl FnMut(&TimedEpisode, f32, f32),
) {
    let over = |e: &TimedEpisode| e.mode == EpisodeMode::Override;
    let left = if episodes.iter().any(over) {
        layer(episodes.iter().filter(|e| over(e)), t_secs, transition_secs, 1.0, &mut f)
    } else {
        1.0
    };
    if left > 0.0 {
        layer(episodes.iter().filter(|e| !over(e)), t_secs, transition_secs, left, &mut f);
    }
}

/// One layer of episodes, latest first, sharing `keep` of the state; returns what is left
/// uncovered for the layers below.
#[inline]
fn layer<'a>(
    episodes: impl DoubleEndedIterator<Item = &'a TimedEpisode>,
    t_secs: f32,
    transition_secs: f32,
    mut keep: f32,
    f: &mut impl FnMut(&TimedEpisode, f32, f32),
) -> f32 {
    for e in episodes.rev() {
        let local = t_secs - e.start_secs;
        let r = e.curve.value(local);
        match e.mode {
            EpisodeMode::Add => {
                if r > 0.0 {
                    f(e, r, r);
                }
            }
            EpisodeMode::Blend | EpisodeMode::Override => {
                if r > 0.0 && keep > 0.0 {
                    f(e, r * keep, r);
                }
                if local < e.curve.duration_secs() {
                    let rise =
                        if transition_secs > 0.0 { CurveShape::Smoothstep.ramp(local / transition_secs) } else { 1.0 };
                    let cover = rise.min(e.curve.decay_envelope(local));
                    keep *= 1.0 - cover;
                }
            }
        }
    }
    keep
}

#[inline]
fn add_scaled(sum: &mut [f32; 4], v: EmotionVector, k: f32) {
    let a = v.axes();
    for i in 0..4 {
        sum[i] += a[i] * k;
    }
}

/// A swap between opposite families on one axis faster than a threshold.
#[derive(Clone, Debug, PartialEq)]
pub struct Instability {
    /// Index of the earlier episode (in the order given).
    pub first: usize,
    /// Index of the later episode.
    pub second: usize,
    /// The axis whose family flipped.
    pub axis: Axis,
    /// Seconds between their starts.
    pub gap_secs: f32,
}

/// Finds opposite families swapped within `threshold_secs` (paper section 4.2: a character
/// "cannot swap them frequently, otherwise ... emotional instability is established"). Input:
/// (start, vector) per episode; axes below 0.1 do not count.
pub fn find_instability(episodes: &[(f32, EmotionVector)], threshold_secs: f32) -> Vec<Instability> {
    let mut order: Vec<usize> = (0..episodes.len()).collect();
    order.sort_by(|&a, &b| episodes[a].0.total_cmp(&episodes[b].0));
    let mut out = Vec::new();
    for axis in Axis::ALL {
        let mut last: Option<(usize, f32)> = None;
        for &i in &order {
            let (start, v) = episodes[i];
            let a = v.get(axis);
            if a.abs() < 0.1 {
                continue;
            }
            if let Some((j, prev)) = last
                && prev.signum() != a.signum()
            {
                let gap = start - episodes[j].0;
                if gap < threshold_secs {
                    out.push(Instability { first: j, second: i, axis, gap_secs: gap });
                }
            }
            last = Some((i, a));
        }
    }
    out.sort_by_key(|x| (x.first, x.second));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(onset: f32, sustain: f32, decay: f32, shape: CurveShape) -> ReactionCurve {
        ReactionCurve { onset_secs: onset, sustain_secs: sustain, decay_secs: decay, shape }
    }

    fn ep(start: f32, v: [f32; 4], mode: EpisodeMode) -> TimedEpisode {
        TimedEpisode {
            start_secs: start,
            curve: curve(0.2, 1.0, 0.5, CurveShape::Linear),
            target: EmotionVector(v),
            mode,
            source: 0,
        }
    }

    #[test]
    fn the_reaction_curve_rises_holds_and_falls() {
        for shape in [CurveShape::Linear, CurveShape::Smoothstep, CurveShape::Exponential] {
            let c = curve(0.2, 1.0, 0.5, shape);
            assert_eq!(c.value(-0.1), 0.0);
            assert_eq!(c.value(0.0), 0.0);
            assert!(c.value(0.1) > 0.0 && c.value(0.1) < 1.0);
            assert_eq!(c.value(0.7), 1.0);
            assert!(c.value(1.45) < 1.0 && c.value(1.45) > 0.0);
            assert_eq!(c.value(1.7), 0.0);
        }
        assert!(CurveShape::Exponential.ramp(0.2) > CurveShape::Linear.ramp(0.2));
    }

    #[test]
    fn opposite_families_cancel_when_added() {
        let eps = [ep(0.0, [1.0, 0.0, 0.0, 0.0], EpisodeMode::Add), ep(0.0, [-1.0, 0.0, 0.0, 0.0], EpisodeMode::Add)];
        assert_eq!(combine(&eps, 0.5, 0.3, 10.0)[0], 0.0);
    }

    #[test]
    fn a_new_blend_episode_replaces_the_old_over_the_transition() {
        let eps =
            [ep(0.0, [1.0, 0.0, 0.0, 0.0], EpisodeMode::Blend), ep(0.6, [0.0, 0.0, 1.0, 0.0], EpisodeMode::Blend)];
        let before = combine(&eps, 0.55, 0.3, 10.0);
        assert_eq!(before, [1.0, 0.0, 0.0, 0.0]);
        let mid = combine(&eps, 0.75, 0.3, 10.0);
        assert!(mid[0] > 0.0 && mid[0] < 1.0 && mid[2] > 0.0);
        let after = combine(&eps, 1.0, 0.3, 10.0);
        assert_eq!(after[0], 0.0);
        assert_eq!(after[2], 1.0);
    }

    #[test]
    fn an_override_wins_over_a_blend_episode_that_starts_inside_it() {
        let mut grief = ep(0.0, [-1.5, 0.0, 0.0, 0.0], EpisodeMode::Override);
        grief.curve.sustain_secs = 3.0;
        let mut surprise = ep(1.0, [0.0, 0.0, 0.0, 1.5], EpisodeMode::Blend);
        surprise.source = 1;
        let eps = [grief, surprise];
        // Inside the override the later blend does not show; once the override has decayed it does.
        let inside = combine(&eps, 1.6, 0.3, 10.0);
        assert_eq!(inside, [-1.5, 0.0, 0.0, 0.0]);
        let mut shares = Vec::new();
        for_each_weight(&eps, 1.6, 0.3, |e, w, r| shares.push((e.source, w / r)));
        assert_eq!(shares, [(0, 1.0)], "the blend is fully covered");
        // Without the override, the blend takes over.
        let plain = [ep(0.0, [-1.5, 0.0, 0.0, 0.0], EpisodeMode::Blend), surprise];
        let mut plain = plain;
        plain[0].curve.sustain_secs = 3.0;
        assert_eq!(combine(&plain, 1.6, 0.3, 10.0)[0], 0.0);
        // Weights are the sum, for every mode.
        let mixed = [grief, surprise, ep(0.5, [0.0, 0.4, 0.0, 0.0], EpisodeMode::Add)];
        for t in [0.1f32, 0.7, 1.2, 3.9, 4.3] {
            let mut sum = [0.0f32; 4];
            for_each_weight(&mixed, t, 0.3, |e, w, _| add_scaled(&mut sum, e.target, w));
            assert_eq!(sum, combine(&mixed, t, 0.3, 10.0));
        }
    }

    #[test]
    fn the_active_range_cursor_agrees_with_binary_search() {
        let eps: Vec<TimedEpisode> =
            (0..50).map(|i| ep(i as f32 * 0.37, [1.0, 0.0, 0.0, 0.0], EpisodeMode::Add)).collect();
        let mut range = (0, 0);
        for k in (0..400).chain((0..400).rev()).chain([17, 3, 399, 0]) {
            let t = k as f32 * 0.05;
            active_range(&eps, t, 1.7, &mut range);
            let upto = eps.partition_point(|e| e.start_secs <= t);
            let from = eps[..upto].partition_point(|e| e.start_secs < t - 1.7);
            assert_eq!(range, (from, upto), "t = {t}");
        }
    }

    #[test]
    fn fast_swaps_of_opposite_families_are_reported() {
        let j = EmotionVector([1.0, 0.0, 0.0, 0.0]);
        let s = EmotionVector([-1.0, 0.0, 0.0, 0.0]);
        let found = find_instability(&[(0.0, j), (0.5, s), (3.0, j)], 1.0);
        assert_eq!(found, vec![Instability { first: 0, second: 1, axis: Axis::X, gap_secs: 0.5 }]);
    }

    #[test]
    fn modulation_is_clamped() {
        assert_eq!(modulation_factor(1.0, 3.0), 2.0);
        assert_eq!(modulation_factor(1.0, 0.1), 0.5);
        assert_eq!(modulation_factor(0.0, 0.0), 1.0);
    }
}
