//! Scoring lip-sync against ground truth, as `dynafex eval-lipsync` reports it: frame accuracy
//! at 100 frames/s in the 15-class MPEG-4 viseme space (frame i is labelled by the segment
//! covering (i + 0.5) / 100 s), accuracy on the frames that are silence in the truth, and the
//! median distance from each true phone boundary to the nearest hypothesised one.

use super::files::TimedPhone;
use crate::mpeg4::viseme::{PhoneAlphabet, Viseme, viseme_for};

/// Frame-level agreement of one hypothesis with its truth.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Score {
    /// Frames scored.
    pub frames: usize,
    /// Frames whose viseme class matches.
    pub correct: usize,
    /// Frames that are silence in the truth.
    pub silence_frames: usize,
    /// Of those, frames the hypothesis also calls silence.
    pub silence_correct: usize,
    /// Distance in seconds from each true boundary to the nearest hypothesised one.
    pub boundary_errors_secs: Vec<f64>,
}

impl Score {
    /// Adds another file's counts (pooled scoring).
    pub fn add(&mut self, other: &Score) {
        self.frames += other.frames;
        self.correct += other.correct;
        self.silence_frames += other.silence_frames;
        self.silence_correct += other.silence_correct;
        self.boundary_errors_secs.extend_from_slice(&other.boundary_errors_secs);
    }

    /// Viseme frame accuracy.
    pub fn accuracy(&self) -> f64 {
        self.correct as f64 / self.frames.max(1) as f64
    }

    /// Accuracy on silence frames.
    pub fn silence_accuracy(&self) -> f64 {
        self.silence_correct as f64 / self.silence_frames.max(1) as f64
    }

    /// Median boundary error in seconds.
    pub fn median_boundary_error_secs(&self) -> f64 {
        let mut v = self.boundary_errors_secs.clone();
        if v.is_empty() {
            return 0.0;
        }
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    }
}

fn viseme_at(track: &[TimedPhone], t: f64) -> Viseme {
    let i = track.partition_point(|p| p.start_secs <= t);
    match i.checked_sub(1).and_then(|k| track.get(k)) {
        Some(p) if t < p.end_secs => viseme_for(PhoneAlphabet::Arpabet, &p.phone).unwrap_or(Viseme::Sil),
        _ => Viseme::Sil,
    }
}

/// Scores `hyp` against `truth` over the truth's length.
pub fn score(truth: &[TimedPhone], hyp: &[TimedPhone]) -> Score {
    let end = truth.last().map_or(0.0, |p| p.end_secs);
    let frames = (end * 100.0).floor() as usize;
    let mut s = Score { frames, ..Score::default() };
    for i in 0..frames {
        let t = (i as f64 + 0.5) / 100.0;
        let (a, b) = (viseme_at(truth, t), viseme_at(hyp, t));
        s.correct += usize::from(a == b);
        if a == Viseme::Sil {
            s.silence_frames += 1;
            s.silence_correct += usize::from(b == Viseme::Sil);
        }
    }
    let hyp_bounds: Vec<f64> = hyp.iter().skip(1).map(|p| p.start_secs).collect();
    for p in truth.iter().skip(1) {
        let i = hyp_bounds.partition_point(|b| *b < p.start_secs);
        let near = [i.checked_sub(1), Some(i)]
            .into_iter()
            .flatten()
            .filter_map(|k| hyp_bounds.get(k))
            .map(|b| (b - p.start_secs).abs())
            .fold(f64::INFINITY, f64::min);
        if near.is_finite() {
            s.boundary_errors_secs.push(near);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(list: &[(f64, f64, &str)]) -> Vec<TimedPhone> {
        list.iter().map(|(a, b, p)| TimedPhone { start_secs: *a, end_secs: *b, phone: p.to_string() }).collect()
    }

    #[test]
    fn identical_tracks_score_one_and_a_shift_costs_frames() {
        let truth = track(&[(0.0, 0.3, "SIL"), (0.3, 0.5, "AA"), (0.5, 1.0, "SIL")]);
        let s = score(&truth, &truth);
        assert_eq!(
            (s.frames, s.accuracy(), s.silence_accuracy(), s.median_boundary_error_secs()),
            (100, 1.0, 1.0, 0.0)
        );
        let late = track(&[(0.0, 0.35, "SIL"), (0.35, 0.55, "AH"), (0.55, 1.0, "SIL")]);
        let s = score(&truth, &late);
        assert!((s.accuracy() - 0.9).abs() < 1e-9, "{}", s.accuracy());
        assert!((s.median_boundary_error_secs() - 0.05).abs() < 1e-9);
        // AA and AH share a viseme; the silence frames lost are the 5 between 0.5 and 0.55.
        assert_eq!(s.silence_frames - s.silence_correct, 5);
    }
}
