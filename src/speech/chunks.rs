//! Cutting long audio at pauses so recognition and alignment work on pieces of bounded size
//! (PocketSphinx decodes a whole piece at once; an hour in one piece would not fit, and the
//! aligner fails outright on long pieces). A pause is a run of 10 ms frames at least 40 dB below
//! the loudest frame of the file (or below -60 dBFS), lasting 0.2 s or more; pieces are cut in
//! the middle of the longest pause that keeps them under the limit. A long pause (1.5 s or more)
//! is cut out of the speech around it and left as pieces of its own ([`pause_pieces`]): the
//! recogniser normalises a piece's cepstra by their mean, and a piece that is mostly pause
//! is recognised badly.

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

/// The shortest pause, in 10 ms frames, that [`split_at_pauses`] cuts out of the speech around
/// it, whatever the length of the audio (1.5 s: longer than the pauses between the sentences of
/// a read text).
const LONG_PAUSE_FRAMES: usize = 150;

/// How much of a long pause stays with the speech on either side of it, in 10 ms frames: as much
/// as the dev set's sentences have around them (0.3 s).
const KEPT_PAUSE_FRAMES: usize = 30;

/// The pauses of frame energies `rms`: (first frame, frames) of every run of at least 20 frames
/// below `quiet`.
fn pauses(rms: &[f32], quiet: f32) -> Vec<(usize, usize)> {
    let mut pauses = Vec::new();
    let mut run_start = None;
    for (i, e) in rms.iter().enumerate().chain(std::iter::once((rms.len(), &f32::INFINITY))) {
        match (run_start, *e < quiet) {
            (None, true) => run_start = Some(i),
            (Some(s), false) => {
                if i - s >= 20 {
                    pauses.push((s, i - s));
                }
                run_start = None;
            }
            _ => {}
        }
    }
    pauses
}

/// Pieces of at most `max_secs` (and at least a few seconds where pauses allow), covering the
/// samples contiguously, cut in pauses wherever there is one. Every pause of
/// [`LONG_PAUSE_FRAMES`] or more is cut out, [`KEPT_PAUSE_FRAMES`] from its ends, into pieces of
/// its own.
pub fn split_at_pauses(samples: &[f32], max_secs: f64) -> Vec<Range<usize>> {
    let max_frames = ((max_secs * 100.0) as usize).max(100);
    let rms = frame_rms(samples);
    let pauses = pauses(&rms, pause_level(&rms));
    // The stretches between long pauses' cuts, then each cut within at most `max_frames`.
    let mut bounds = vec![0usize];
    for &(first, frames) in pauses.iter().filter(|(_, frames)| *frames >= LONG_PAUSE_FRAMES) {
        let end = first + frames;
        if first > 0 {
            bounds.push(first + KEPT_PAUSE_FRAMES);
        }
        if end < rms.len() {
            bounds.push(end - KEPT_PAUSE_FRAMES);
        }
    }
    bounds.push(rms.len());
    bounds.dedup();
    // Candidate cut points: the middle of every pause, with its length.
    let middles: Vec<(usize, usize)> = pauses.iter().map(|&(first, frames)| (first + frames / 2, frames)).collect();
    let mut cuts = vec![0usize];
    for stretch in bounds.windows(2) {
        let mut start = stretch[0];
        while stretch[1] - start > max_frames {
            let limit = start + max_frames;
            // The longest pause in the second half of the allowed window, else anywhere in it,
            // else a hard cut at the limit.
            let best = |from: usize| {
                middles.iter().filter(|(m, _)| *m > from && *m <= limit).max_by_key(|(_, len)| *len).map(|(m, _)| *m)
            };
            let cut = best(start + max_frames / 2).or_else(|| best(start)).unwrap_or(limit);
            cuts.push(cut);
            start = cut;
        }
        cuts.push(stretch[1]);
    }
    cuts.dedup();
    cuts.windows(2)
        .map(|w| (w[0] * FRAME).min(samples.len())..(w[1] * FRAME).min(samples.len()))
        .filter(|r| !r.is_empty())
        .collect()
}

/// Which of `pieces` (of `samples`, as [`split_at_pauses`] cut them) are pause throughout: no
/// 10 ms frame reaches the file's pause level. Such a piece holds no speech by the file's own
/// measure, and is given silence without decoding it.
pub fn pause_pieces(samples: &[f32], pieces: &[Range<usize>]) -> Vec<bool> {
    let rms = frame_rms(samples);
    let quiet = pause_level(&rms);
    pieces
        .iter()
        .map(|p| {
            let frames = &rms[(p.start / FRAME).min(rms.len())..p.end.div_ceil(FRAME).min(rms.len())];
            frames.iter().all(|e| *e < quiet)
        })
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
    fn a_long_pause_is_cut_out_into_pieces_of_its_own_even_in_short_audio() {
        let secs = |samples: usize| samples as f64 / 16_000.0;
        // 5 s of sound, a 10 s pause, 5 s of sound: under the 30 s limit, still three pieces.
        let s = speech_with_pauses(&[(5.0, true), (10.0, false), (5.0, true)]);
        let pieces = split_at_pauses(&s, 30.0);
        let bounds: Vec<(f64, f64)> = pieces.iter().map(|p| (secs(p.start), secs(p.end))).collect();
        assert_eq!(bounds, vec![(0.0, 5.3), (5.3, 14.7), (14.7, 20.0)]);
        assert_eq!(pause_pieces(&s, &pieces), vec![false, true, false]);
        // A 70 s pause is cut at the limit too, and every piece of it is pause.
        let s = speech_with_pauses(&[(0.5, false), (5.0, true), (70.0, false), (5.0, true), (2.0, false)]);
        let pieces = split_at_pauses(&s, 30.0);
        assert!(pieces.windows(2).all(|w| w[0].end == w[1].start) && pieces.last().unwrap().end == s.len());
        assert!(pieces.iter().all(|p| p.len() <= 30 * 16_000));
        let pause = pause_pieces(&s, &pieces);
        assert_eq!(pause.iter().filter(|p| !**p).count(), 2, "{pieces:?}");
        // The speech pieces keep 0.3 s of the long pauses, and the short pause at the start.
        assert_eq!((secs(pieces[0].start), secs(pieces[0].end)), (0.0, 5.8));
        let last = &pieces[pause.iter().rposition(|p| !*p).unwrap()];
        assert_eq!((secs(last.start), secs(last.end)), (75.2, 80.8));
        // Pauses shorter than 1.5 s stay inside the pieces.
        let s = speech_with_pauses(&[(5.0, true), (1.4, false), (5.0, true)]);
        assert_eq!(split_at_pauses(&s, 30.0).len(), 1);
    }

    #[test]
    fn audio_without_pauses_is_cut_hard_at_the_limit() {
        let s = speech_with_pauses(&[(75.0, true)]);
        let pieces = split_at_pauses(&s, 30.0);
        assert_eq!(pieces.len(), 3);
        assert_eq!(pieces[0].len(), 30 * 16_000);
    }
}
