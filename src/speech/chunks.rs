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

/// The level below which audio counts as silent throughout: no 10 ms frame louder than
/// -60 dBFS RMS (the dev set's noise floor; speech peaks 30-50 dB above it). PocketSphinx finds
/// phones in digital silence (all zeros: the log energies are degenerate), so silent audio is
/// not given to it.
const SILENT_RMS: f32 = 0.001;

/// Whether 16 kHz mono samples hold no sound at all (see [`SILENT_RMS`]).
pub fn is_silent(samples: &[f32]) -> bool {
    frame_rms(samples).iter().all(|e| *e < SILENT_RMS)
}

/// The frame energy below which a frame is pause: 40 dB below the loudest frame, and at
/// least [`SILENT_RMS`].
fn pause_level(rms: &[f32]) -> f32 {
    let loudest = rms.iter().fold(0.0f32, |m, x| m.max(*x));
    (loudest * 0.01).max(SILENT_RMS)
}

/// How much sound (not pause) 16 kHz mono samples hold before each 10 ms frame: entry k counts
/// the sound frames among the first k, so `sound[b / 160] - sound[a / 160]` is the sound
/// frames of `a..b`. A transcript's words are shared out by it: they are spoken in the sound,
/// not in the pauses.
pub fn sound_frames_before(samples: &[f32]) -> Vec<usize> {
    let rms = frame_rms(samples);
    frames_at_least_before(&rms, pause_level(&rms))
}

/// [`sound_frames_before`] for speech-level frames: at least 20 dB above the file's noise
/// floor (its 10th-percentile frame) and no more than 30 dB below its loudest frame. Steady
/// background noise, even 20 dB below the speech, does not count.
pub fn loud_frames_before(samples: &[f32]) -> Vec<usize> {
    let rms = frame_rms(samples);
    let mut sorted = rms.clone();
    sorted.sort_by(f32::total_cmp);
    let floor = sorted.get(sorted.len() / 10).copied().unwrap_or(0.0);
    let loudest = sorted.last().copied().unwrap_or(0.0);
    frames_at_least_before(&rms, (floor * 10.0).max(loudest * 0.03).max(SILENT_RMS))
}

/// Entry k: how many of the first k frames reach `level`.
fn frames_at_least_before(rms: &[f32], level: f32) -> Vec<usize> {
    let mut out = Vec::with_capacity(rms.len() + 1);
    out.push(0);
    for e in rms {
        out.push(out.last().copied().unwrap_or(0) + usize::from(*e >= level));
    }
    out
}

/// Where the sound of 16 kHz mono samples lies: from the start of the first 10 ms frame to the
/// end of the last one at or above the pause level (40 dB below the loudest frame, and at least
/// [`SILENT_RMS`]), in seconds; None when no frame reaches it.
pub fn sound_span_secs(samples: &[f32]) -> Option<(f64, f64)> {
    let rms = frame_rms(samples);
    let level = pause_level(&rms);
    let first = rms.iter().position(|e| *e >= level)?;
    let last = rms.iter().rposition(|e| *e >= level)?;
    let secs = |frame: usize| ((frame * FRAME).min(samples.len())) as f64 / 16_000.0;
    Some((secs(first), secs(last + 1)))
}

/// Pieces of at most `max_secs` (and at least a few seconds where pauses allow), covering the
/// samples contiguously, cut in pauses wherever there is one.
pub fn split_at_pauses(samples: &[f32], max_secs: f64) -> Vec<Range<usize>> {
    let max_frames = ((max_secs * 100.0) as usize).max(100);
    let rms = frame_rms(samples);
    if rms.len() <= max_frames {
        return std::iter::once(0..samples.len()).collect();
    }
    let quiet = pause_level(&rms);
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

    #[test]
    fn digital_silence_and_a_faint_floor_are_silent_speech_level_sound_is_not() {
        assert!(is_silent(&[0.0; 32_000]) && is_silent(&[]));
        let floor: Vec<f32> = (0..32_000).map(|i| if i % 2 == 0 { 0.0009 } else { -0.0009 }).collect();
        assert!(is_silent(&floor));
        let mut blip = vec![0.0f32; 32_000];
        blip[16_000..16_160].iter_mut().enumerate().for_each(|(i, x)| *x = if i % 2 == 0 { 0.01 } else { -0.01 });
        assert!(!is_silent(&blip), "one loud 10 ms frame is sound");
        let sound = sound_frames_before(&blip);
        assert_eq!((sound.len(), sound[100], sound[101], sound[200]), (201, 0, 1, 1));
        // Under steady noise 26 dB below the loud frame, only the loud frame is speech level.
        let noisy: Vec<f32> =
            blip.iter().enumerate().map(|(i, x)| x + if i % 2 == 0 { 0.0005 } else { -0.0005 }).collect();
        let loud = loud_frames_before(&noisy);
        assert_eq!((loud[100], loud[101], loud[200]), (0, 1, 1));
        assert_eq!(sound_frames_before(&noisy)[200], 1);
    }

    fn speech_with_pauses(seconds: &[(f64, bool)]) -> Vec<f32> {
        let mut out = Vec::new();
        for (secs, loud) in seconds {
            let n = (secs * 16_000.0) as usize;
            out.extend((0..n).map(|i| if *loud { (i as f32 * 0.05).sin() * 0.5 } else { 0.0 }));
        }
        out
    }

    #[test]
    fn the_sound_span_runs_from_the_first_to_the_last_frame_above_the_pause_level() {
        let s = speech_with_pauses(&[(0.5, false), (1.0, true), (0.25, false), (0.5, true), (0.8, false)]);
        let (start, end) = sound_span_secs(&s).unwrap();
        assert!((start - 0.5).abs() < 0.011 && (end - 2.25).abs() < 0.011, "{start} {end}");
        assert_eq!(sound_span_secs(&[0.0; 16_000]), None);
        assert_eq!(sound_span_secs(&[]), None);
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
