//! Cutting long audio at pauses so recognition and alignment work on pieces of bounded size
//! (PocketSphinx decodes a whole piece at once; an hour in one piece would not fit, and the
//! aligner fails outright on long pieces). A pause is a run of 10 ms frames at least 40 dB below
//! the loudest frame of the file (or below -60 dBFS), lasting 0.2 s or more; pieces are cut in
//! the middle of the longest pause that keeps them under the limit.

use std::ops::Range;

/// Samples per analysis frame at 16 kHz (10 ms).
const FRAME: usize = 160;

/// Frame energies (RMS) of 16 kHz mono samples.
fn frame_rms(samples: &[f32]) -> Vec<f32> {
    samples.chunks(FRAME).map(|c| (c.iter().map(|x| x * x).sum::<f32>() / c.len().max(1) as f32).sqrt()).collect()
}

/// Pieces of at most `max_secs` (and at least a few seconds where pauses allow), covering the
/// samples contiguously, cut in pauses wherever there is one.
pub fn split_at_pauses(samples: &[f32], max_secs: f64) -> Vec<Range<usize>> {
    let max_frames = ((max_secs * 100.0) as usize).max(100);
    let rms = frame_rms(samples);
    if rms.len() <= max_frames {
        return std::iter::once(0..samples.len()).collect();
    }
    let loudest = rms.iter().fold(0.0f32, |m, x| m.max(*x));
    let quiet = (loudest * 0.01).max(0.001);
    // Candidate cut points: the middle of every pause of >= 20 frames, with its length.
    let mut pauses: Vec<(usize, usize)> = Vec::new();
    let mut run_start = None;
    for (i, e) in rms.iter().enumerate().chain(std::iter::once((rms.len(), &f32::INFINITY))) {
        match (run_start, *e < quiet) {
            (None, true) => run_start = Some(i),
            (Some(s), false) => {
                if i - s >= 20 {
                    pauses.push(((s + i) / 2, i - s));
                }
                run_start = None;
            }
            _ => {}
        }
    }
    let mut cuts = vec![0usize];
    let mut start = 0usize;
    while rms.len() - start > max_frames {
        let limit = start + max_frames;
        // The longest pause in the second half of the allowed window, else anywhere in it, else
        // a hard cut at the limit.
        let best = |from: usize| {
            pauses.iter().filter(|(m, _)| *m > from && *m <= limit).max_by_key(|(_, len)| *len).map(|(m, _)| *m)
        };
        let cut = best(start + max_frames / 2).or_else(|| best(start)).unwrap_or(limit);
        cuts.push(cut);
        start = cut;
    }
    cuts.push(rms.len());
    cuts.windows(2)
        .map(|w| (w[0] * FRAME).min(samples.len())..(w[1] * FRAME).min(samples.len()))
        .filter(|r| !r.is_empty())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn speech_with_pauses(seconds: &[(f64, bool)]) -> Vec<f32> {
        let mut out = Vec::new();
        for (secs, loud) in seconds {
            let n = (secs * 16_000.0) as usize;
            out.extend((0..n).map(|i| if *loud { (i as f32 * 0.05).sin() * 0.5 } else { 0.0 }));
        }
        out
    }

    #[test]
    fn short_audio_is_one_piece() {
        let s = speech_with_pauses(&[(3.0, true)]);
        assert_eq!(split_at_pauses(&s, 30.0), std::iter::once(0..s.len()).collect::<Vec<_>>());
    }

    #[test]
    fn long_audio_is_cut_in_its_pauses_and_covered_exactly() {
        let mut plan = Vec::new();
        for _ in 0..12 {
            plan.push((7.0, true));
            plan.push((0.6, false));
        }
        let s = speech_with_pauses(&plan);
        let pieces = split_at_pauses(&s, 30.0);
        assert!(pieces.len() >= 3);
        assert_eq!(pieces.first().unwrap().start, 0);
        assert_eq!(pieces.last().unwrap().end, s.len());
        assert!(pieces.windows(2).all(|w| w[0].end == w[1].start));
        for p in &pieces {
            assert!(p.len() <= 30 * 16_000);
            // Every cut lies in silence.
            if p.start > 0 {
                assert_eq!(s[p.start], 0.0);
            }
        }
    }

    #[test]
    fn audio_without_pauses_is_cut_hard_at_the_limit() {
        let s = speech_with_pauses(&[(75.0, true)]);
        let pieces = split_at_pauses(&s, 30.0);
        assert_eq!(pieces.len(), 3);
        assert_eq!(pieces[0].len(), 30 * 16_000);
    }
}
