//! Boundary refinement after forced alignment: each phone boundary the aligner placed moves
//! toward the strongest spectral change near it, when there is a clear one. The aligner's
//! boundaries are on a 5 ms grid and biased differently per voice (BENCHMARKS.md); the audio
//! itself says where the spectrum changes (the trials behind each constant are in
//! docs/benchmarks-history.md, "The rules after the aligner"). Then the track is squared with the audio's energy: the quiet
//! end of a phone becomes silence ([`silence_quiet_tails`]), a stop's release left inside a
//! silence goes back to the stop ([`release_stops_from_silence`]), and silences give way to
//! sound at their edges ([`trim_silences_to_sound`]). Pure: no decoder involved.

use crate::phonemes::TimedPhone;
use rustfft::{FftPlanner, num_complex::Complex};

/// Hop of the change curve.
const HOP_SECS: f64 = 0.0025;

/// Log band energies every [`HOP_SECS`] of 16 kHz mono samples (20 ms Hann windows, 24 bands
/// spaced on a mel-like scale).
fn band_energies(samples: &[f32]) -> Vec<[f32; 24]> {
    let window = 320usize;
    let hop = (HOP_SECS * 16_000.0) as usize;
    let n_fft = 512usize;
    let fft = FftPlanner::<f32>::new().plan_fft_forward(n_fft);
    let hann: Vec<f32> =
        (0..window).map(|i| 0.5 - 0.5 * (2.0 * std::f32::consts::PI * i as f32 / window as f32).cos()).collect();
    let mel = |f: f32| 2595.0 * (1.0 + f / 700.0).log10();
    let (lo, hi) = (mel(100.0), mel(7000.0));
    let edges: Vec<usize> = (0..=24)
        .map(|b| {
            let m = lo + (hi - lo) * b as f32 / 24.0;
            let f = 700.0 * (10f32.powf(m / 2595.0) - 1.0);
            ((f / 16_000.0 * n_fft as f32) as usize).clamp(1, n_fft / 2)
        })
        .collect();
    let frames = samples.len().saturating_sub(window) / hop + 1;
    let mut buf = vec![Complex::new(0.0f32, 0.0); n_fft];
    let mut out = Vec::with_capacity(frames);
    for k in 0..frames {
        let start = k * hop;
        for (i, c) in buf.iter_mut().enumerate() {
            let x = if i < window { samples.get(start + i).copied().unwrap_or(0.0) * hann[i] } else { 0.0 };
            *c = Complex::new(x, 0.0);
        }
        fft.process(&mut buf);
        let mut bands = [0.0f32; 24];
        for (b, band) in bands.iter_mut().enumerate() {
            let (a, z) = (edges[b], edges[b + 1].max(edges[b] + 1));
            let e: f32 = buf[a..z].iter().map(|c| c.norm_sqr()).sum::<f32>() / (z - a) as f32;
            *band = (e + 1e-9).ln();
        }
        out.push(bands);
    }
    out
}

/// How far from the aligner's boundary a spectral change is looked for.
const RADIUS_SECS: f64 = 0.020;
/// How much stronger than at the aligner's boundary the change must be to move it: a clear
/// change only.
const PROMINENCE: f32 = 2.0;
/// Frames averaged on each side of a candidate (4 x 2.5 ms).
const SPAN_FRAMES: usize = 4;
/// How far toward the change a boundary moves (1 = all the way): the aligner's own placement
/// keeps some weight.
const PULL: f64 = 0.7;
/// Where a boundary goes relative to the change: the change curve peaks at the frame whose
/// window starts at the step, and voices label a boundary at it or up to 10 ms after it.
const LABEL_LAG_SECS: f64 = 0.010;
/// No phone is left shorter than this by a move.
const MIN_PHONE_SECS: f64 = 0.015;

/// Refines the boundaries of `track` (contiguous, as the aligner returns it) against the 16 kHz
/// mono `samples` it was aligned to; returns how many boundaries moved.
pub fn refine_boundaries(track: &mut [TimedPhone], samples: &[f32]) -> usize {
    refine(track, samples, RADIUS_SECS, PROMINENCE, SPAN_FRAMES, PULL)
}

/// Moves each boundary between two phones `pull` of the way to the strongest spectral change
/// within `radius_secs` of it, when that change stands `prominence` times above the change at
/// the aligner's boundary; the change at a frame compares the mean log band energies of the
/// `span` frames before and after it.
fn refine(
    track: &mut [TimedPhone],
    samples: &[f32],
    radius_secs: f64,
    prominence: f32,
    span: usize,
    pull: f64,
) -> usize {
    let bands = band_energies(samples);
    if bands.len() < 2 * span + 2 {
        return 0;
    }
    // change[k]: distance between the mean bands of the frames before k and from k on; it peaks
    // where frame k's window starts at the change.
    let centre = LABEL_LAG_SECS;
    let mut change = vec![0.0f32; bands.len()];
    for k in span..bands.len() - span {
        let mut difference = [0.0f32; 24];
        for j in 0..span {
            for (d, (after, before)) in difference.iter_mut().zip(bands[k + j].iter().zip(&bands[k - 1 - j])) {
                *d += (after - before) / span as f32;
            }
        }
        change[k] = difference.iter().map(|d| d * d).sum::<f32>().sqrt();
    }
    let frame_of = |t: f64| (((t - centre) / HOP_SECS).round().max(0.0) as usize).min(change.len() - 1);
    let time_of = |k: usize| k as f64 * HOP_SECS + centre;
    let radius = (radius_secs / HOP_SECS).round() as usize;
    let mut moved = 0;
    for i in 1..track.len() {
        let b = track[i].start_secs;
        let lo_t = track[i - 1].start_secs + MIN_PHONE_SECS;
        let hi_t = track[i].end_secs - MIN_PHONE_SECS;
        if hi_t <= lo_t {
            continue;
        }
        let k0 = frame_of(b);
        let (a, z) = (k0.saturating_sub(radius), (k0 + radius).min(change.len() - 1));
        let best =
            (a..=z).filter(|k| (lo_t..=hi_t).contains(&time_of(*k))).max_by(|x, y| change[*x].total_cmp(&change[*y]));
        if let Some(k) = best
            && change[k] > prominence * change[k0]
        {
            let t = b + pull * (time_of(k) - b);
            track[i - 1].end_secs = t;
            track[i].start_secs = t;
            moved += 1;
        }
    }
    moved
}

/// The energy of the 5 ms frames of 16 kHz mono audio, measured once for the rules that square
/// a track with it ([`silence_quiet_tails`], [`release_stops_from_silence`],
/// [`trim_silences_to_sound`], and the aligner's choice of which silences to keep).
pub struct FrameEnergies {
    energy: Vec<f32>,
    loudest: f32,
}

impl FrameEnergies {
    /// Length of a frame.
    pub const FRAME_SECS: f64 = 0.005;
    const FRAME_SAMPLES: usize = 80;

    /// Measures `samples` (16 kHz mono).
    pub fn of(samples: &[f32]) -> Self {
        let energy: Vec<f32> = samples
            .chunks(Self::FRAME_SAMPLES)
            .map(|c| c.iter().map(|x| x * x).sum::<f32>() / c.len().max(1) as f32)
            .collect();
        let loudest = energy.iter().fold(0.0f32, |m, e| m.max(*e));
        FrameEnergies { energy, loudest }
    }

    /// Whether frame `frame` is within `db` (negative) of the loudest frame. Silent audio has
    /// no loud frame, and no frame past the end is loud.
    fn is_loud(&self, frame: usize, db: f32) -> bool {
        self.loudest > 0.0 && self.energy.get(frame).is_some_and(|e| *e >= self.loudest * 10f32.powf(db / 10.0))
    }

    /// Whether frame `frame` exists and lies more than `db` (negative) below the loudest frame.
    fn is_quiet(&self, frame: usize, db: f32) -> bool {
        self.loudest > 0.0 && frame < self.energy.len() && !self.is_loud(frame, db)
    }

    /// The frame holding time `t`.
    fn frame_at(t: f64) -> usize {
        (t / Self::FRAME_SECS) as usize
    }

    /// How long the frames from `start_secs` to `end_secs` within `db` (negative) of the
    /// loudest frame last together, in seconds.
    pub fn loud_secs(&self, start_secs: f64, end_secs: f64, db: f32) -> f64 {
        Self::frames_between(start_secs, end_secs).filter(|f| self.is_loud(*f, db)).count() as f64 * Self::FRAME_SECS
    }

    /// The share of frames from `start_secs` to `end_secs` that are quiet ([`QUIET_DB`]).
    pub fn quiet_share(&self, start_secs: f64, end_secs: f64) -> f64 {
        let frames = Self::frames_between(start_secs, end_secs);
        let count = frames.len();
        let quiet = frames.filter(|f| self.is_quiet(*f, QUIET_DB)).count();
        quiet as f64 / count.max(1) as f64
    }

    /// The frames from `start_secs` to `end_secs`, each end rounded to the nearest frame.
    fn frames_between(start_secs: f64, end_secs: f64) -> std::ops::Range<usize> {
        (start_secs / Self::FRAME_SECS).round() as usize..(end_secs / Self::FRAME_SECS).round() as usize
    }
}

/// A 5 ms frame this close to the loudest frame of the audio (in dB) carries sound.
const SOUND_DB: f32 = -35.0;
/// The most a silence's end moves in [`trim_silences_to_sound`]: the faint edge of a phone, not a
/// word.
const MAX_SHIFT_SECS: f64 = 0.1;

/// Shrinks each silence of the track from both ends while the audio there still carries sound
/// ([`SOUND_DB`]), giving that time to the phone beside it, by at most [`MAX_SHIFT_SECS`]: the
/// aligner's silence model takes the faint tail of an utterance-final phone and the weak start
/// of an initial one.
pub fn trim_silences_to_sound(track: &mut [TimedPhone], energies: &FrameEnergies) {
    let max_shift = MAX_SHIFT_SECS;
    let frame_secs = FrameEnergies::FRAME_SECS;
    let sound_at = |t: f64| energies.is_loud(FrameEnergies::frame_at(t), SOUND_DB);
    for i in 0..track.len() {
        if track[i].phone != "SIL" {
            continue;
        }
        // The end that follows a phone: push it later while there is sound.
        if i > 0 {
            let start = track[i].start_secs;
            let mut t = start;
            while t + frame_secs <= track[i].end_secs && t - start < max_shift && sound_at(t + 0.5 * frame_secs) {
                t += frame_secs;
            }
            if t > start {
                track[i].start_secs = t;
                track[i - 1].end_secs = t;
            }
        }
        if i + 1 < track.len() {
            let end = track[i].end_secs;
            let mut t = end;
            while t - frame_secs >= track[i].start_secs && end - t < max_shift && sound_at(t - 0.5 * frame_secs) {
                t -= frame_secs;
            }
            if t < end {
                track[i].end_secs = t;
                track[i + 1].start_secs = t;
            }
        }
    }
}

/// A 5 ms frame this far below the loudest frame of the audio (in dB) is quiet for
/// [`silence_quiet_tails`].
const QUIET_DB: f32 = -40.0;
/// The shortest quiet end of a phone that [`silence_quiet_tails`] turns into silence: a pause,
/// not a stop's closure.
const MIN_QUIET_TAIL_SECS: f64 = 0.05;
/// What a phone keeps of itself in [`silence_quiet_tails`], however quiet.
const MIN_KEPT_SECS: f64 = 0.03;

/// Turns the end of a phone into silence where the audio has gone quiet ([`QUIET_DB`]) for at
/// least [`MIN_QUIET_TAIL_SECS`]: the aligner runs a phone on through a pause (festival's ked
/// voice pauses after "flame" in "Smoky fires lack flame and heat.", and the M took the 0.2 s
/// of silence). A phone in `spared`, or before one, keeps its quiet: the silent closure of a
/// stop belongs to the stop.
pub fn silence_quiet_tails(track: &mut Vec<TimedPhone>, energies: &FrameEnergies, spared: &[&str]) {
    let frame_secs = FrameEnergies::FRAME_SECS;
    let quiet_at = |t: f64| energies.is_quiet(FrameEnergies::frame_at(t), QUIET_DB);
    let mut i = 0;
    while i < track.len() {
        let p = &track[i];
        let before_spared = track.get(i + 1).is_some_and(|n| spared.contains(&n.phone.as_str()));
        if p.phone == "SIL" || spared.contains(&p.phone.as_str()) || before_spared {
            i += 1;
            continue;
        }
        let (start, end) = (p.start_secs, p.end_secs);
        let mut t = end;
        while t - frame_secs >= start + MIN_KEPT_SECS && quiet_at(t - 0.5 * frame_secs) {
            t -= frame_secs;
        }
        if end - t >= MIN_QUIET_TAIL_SECS {
            track[i].end_secs = t;
            match track.get_mut(i + 1) {
                Some(next) if next.phone == "SIL" => next.start_secs = t,
                _ => track.insert(i + 1, TimedPhone { start_secs: t, end_secs: end, phone: "SIL".into() }),
            }
        }
        i += 1;
    }
}

/// The shortest quiet closure before a stop's release in [`release_stops_from_silence`].
const MIN_CLOSURE_SECS: f64 = 0.015;
/// The shortest and longest run of sound that [`release_stops_from_silence`] takes for a
/// stop's release; a longer one is speech the aligner lost, not a burst.
const RELEASE_SECS: (f64, f64) = (0.015, 0.08);

/// Gives a stop the release the aligner left inside the silence after it: where a stop is
/// followed by a silence that is quiet ([`QUIET_DB`]) for at least [`MIN_CLOSURE_SECS`] and
/// then carries a short run of sound ([`RELEASE_SECS`]), the stop runs on over its closure to
/// the end of that burst. espeak-ng's "get back" came out as a 15 ms T at the vowel's end, then
/// 0.12 s of "silence" holding the T's closure and its 50 ms release. When another stop follows
/// within `max_closure_secs` of the burst, the silence between them is a closure too and goes to
/// the released stop. Silences in `expected_pauses` (from the transcript's punctuation) are left
/// alone: sound there is the next word's onset.
pub fn release_stops_from_silence(
    track: &mut Vec<TimedPhone>,
    energies: &FrameEnergies,
    stops: &[&str],
    expected_pauses: &[(f64, f64)],
    max_closure_secs: f64,
) {
    let frame_secs = FrameEnergies::FRAME_SECS;
    let loud = |frame: usize| energies.is_loud(frame, QUIET_DB);
    let mut i = 1;
    while i < track.len() {
        let (sil, before) = (&track[i], &track[i - 1]);
        let expected = expected_pauses.iter().any(|(a, b)| *a < sil.end_secs && *b > sil.start_secs);
        if sil.phone != "SIL" || !stops.contains(&before.phone.as_str()) || expected {
            i += 1;
            continue;
        }
        let first = (sil.start_secs / frame_secs).ceil() as usize;
        let last = (sil.end_secs / frame_secs).floor() as usize;
        let Some(onset) = (first..last).find(|f| loud(*f)) else {
            i += 1;
            continue;
        };
        let offset = (onset..last).find(|f| !loud(*f)).unwrap_or(last);
        let closure = onset as f64 * frame_secs - sil.start_secs;
        let release = (offset - onset) as f64 * frame_secs;
        if closure >= MIN_CLOSURE_SECS && (RELEASE_SECS.0..=RELEASE_SECS.1).contains(&release) {
            let mut end = offset as f64 * frame_secs;
            let next_is_stop = track.get(i + 1).is_some_and(|n| stops.contains(&n.phone.as_str()));
            if next_is_stop && track[i].end_secs - end <= max_closure_secs {
                end = track[i].end_secs;
            }
            track[i - 1].end_secs = end;
            if end >= track[i].end_secs - 1e-9 {
                track.remove(i);
                continue;
            }
            track[i].start_secs = end;
        }
        i += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 16 kHz audio of (seconds, amplitude) stretches of a sine advancing `step` radians a sample.
    fn stretches(spec: &[(f64, f32)], step: f32) -> Vec<f32> {
        let mut samples = Vec::new();
        for &(secs, amp) in spec {
            let n = (secs * 16_000.0) as usize;
            samples.extend((0..n).map(|k| amp * (k as f32 * step).sin()));
        }
        samples
    }

    #[test]
    fn a_stop_takes_back_the_release_left_inside_the_silence_after_it() {
        // A vowel to 0.2 s, a closure of exact zeros to 0.25 s, a 50 ms burst, zeros to 0.33 s,
        // then the next sound.
        let samples = stretches(&[(0.2, 0.5), (0.05, 0.0), (0.05, 0.1), (0.03, 0.0), (0.2, 0.5)], 1.3);
        let aligned = vec![phone(0.0, 0.19, "EH"), phone(0.19, 0.205, "T"), phone(0.205, 0.33, "SIL")];
        let with = |next: &str| {
            let mut t = aligned.clone();
            t.push(phone(0.33, 0.53, next));
            t
        };
        // Before a vowel the silence after the burst stays.
        let mut track = with("AE");
        release_stops_from_silence(&mut track, &FrameEnergies::of(&samples), &["T", "B"], &[], 0.12);
        assert_eq!(track.len(), 4, "{track:?}");
        assert!((track[1].end_secs - 0.3).abs() < 0.006 && track[2].start_secs == track[1].end_secs, "{track:?}");
        // Before another stop it is that stop's closure too, and goes to the released one.
        let mut track = with("B");
        release_stops_from_silence(&mut track, &FrameEnergies::of(&samples), &["T", "B"], &[], 0.12);
        assert_eq!(track.iter().map(|p| p.phone.as_str()).collect::<Vec<_>>(), ["EH", "T", "B"]);
        assert_eq!(track[1].end_secs, 0.33);
        // A pause the punctuation expects, a phone that is not a stop, or sound right at the
        // silence's start (no closure) change nothing.
        for (mut track, pauses) in [
            (with("AE"), vec![(0.21, 0.32)]),
            (
                {
                    let mut t = with("AE");
                    t[1].phone = "N".into();
                    t
                },
                vec![],
            ),
            (
                {
                    let mut t = with("AE");
                    t[1].end_secs = 0.25;
                    t[2].start_secs = 0.25;
                    t
                },
                vec![],
            ),
        ] {
            let before = track.clone();
            release_stops_from_silence(&mut track, &FrameEnergies::of(&samples), &["T", "B"], &pauses, 0.12);
            assert_eq!(track, before);
        }
    }

    #[test]
    fn a_phone_run_on_through_a_pause_gives_the_pause_to_silence_but_a_stop_keeps_its_closure() {
        // 0.2 s loud, 0.2 s near-silent (60 dB down), 0.2 s loud, 0.04 s near-silent, 0.2 s loud.
        let samples = stretches(&[(0.2, 0.5), (0.2, 0.0005), (0.2, 0.5), (0.04, 0.0005), (0.2, 0.5)], 0.3);
        let track =
            vec![phone(0.0, 0.4, "M"), phone(0.4, 0.6, "AE"), phone(0.6, 0.84, "N"), phone(0.84, 0.84 + 0.2, "D")];
        let mut quiet_m = track.clone();
        silence_quiet_tails(&mut quiet_m, &FrameEnergies::of(&samples), &["D"]);
        assert_eq!(quiet_m.len(), 5, "{quiet_m:?}");
        assert_eq!((quiet_m[1].phone.as_str(), quiet_m[2].phone.as_str()), ("SIL", "AE"));
        assert!((quiet_m[0].end_secs - 0.2).abs() < 0.006 && quiet_m[1].end_secs == 0.4, "{quiet_m:?}");
        // The N before the stop keeps its 40 ms of quiet (and it is too short anyway).
        assert_eq!(&quiet_m[3..], &track[2..]);
        // A pause already labelled silence grows back to the phone's quiet end.
        let mut with_sil = vec![phone(0.0, 0.3, "M"), phone(0.3, 0.4, "SIL"), phone(0.4, 0.6, "AE")];
        silence_quiet_tails(&mut with_sil, &FrameEnergies::of(&samples), &[]);
        assert_eq!(with_sil.len(), 3);
        assert!(
            (with_sil[0].end_secs - 0.2).abs() < 0.006 && (with_sil[1].start_secs - with_sil[0].end_secs).abs() < 1e-12
        );
    }

    #[test]
    fn silence_gives_way_to_sound_at_its_edges_by_at_most_the_limit() {
        // 0.3 s quiet, 0.5 s tone, 0.5 s quiet; the track ends the tone 60 ms early and starts
        // it 40 ms late, and a second silence starts 200 ms before the tone ends.
        let mut samples = vec![0.0001f32; 4800];
        samples.extend((0..8000).map(|i| (i as f32 * 0.2).sin() * 0.5));
        samples.extend(vec![0.0001f32; 8000]);
        let mut track = vec![phone(0.0, 0.34, "SIL"), phone(0.34, 0.74, "AA"), phone(0.74, 1.3, "SIL")];
        trim_silences_to_sound(&mut track, &FrameEnergies::of(&samples));
        assert!((track[1].start_secs - 0.3).abs() < 0.006, "{track:?}");
        assert!((track[1].end_secs - 0.8).abs() < 0.006, "{track:?}");
        assert_eq!((track[0].end_secs, track[2].start_secs), (track[1].start_secs, track[1].end_secs));
        let mut early = vec![phone(0.0, 0.3, "SIL"), phone(0.3, 0.6, "AA"), phone(0.6, 1.3, "SIL")];
        trim_silences_to_sound(&mut early, &FrameEnergies::of(&samples));
        assert!((early[1].end_secs - 0.7).abs() < 1e-6, "moved by at most 0.1 s: {early:?}");
    }

    fn tone(freq_hz: f32, secs: f32) -> Vec<f32> {
        (0..(secs * 16_000.0) as usize)
            .map(|i| 0.3 * (2.0 * std::f32::consts::PI * freq_hz * i as f32 / 16_000.0).sin())
            .collect()
    }

    fn phone(start_secs: f64, end_secs: f64, phone: &str) -> TimedPhone {
        TimedPhone::new(start_secs, end_secs, phone)
    }

    #[test]
    fn a_boundary_moves_toward_a_sharp_spectral_change_and_one_in_steady_sound_stays() {
        // 300 Hz for 0.5 s, then 3 kHz for 0.5 s: the spectrum changes at exactly 0.5 s.
        let mut samples = tone(300.0, 0.5);
        samples.extend(tone(3000.0, 0.5));
        // The aligner put the change 15 ms late, and a boundary inside the steady 3 kHz part.
        let mut track = vec![phone(0.0, 0.515, "AA"), phone(0.515, 0.75, "S"), phone(0.75, 1.0, "S")];
        let moved = refine_boundaries(&mut track, &samples);
        assert_eq!(moved, 1, "{track:?}");
        let expected = 0.515 + PULL * (0.5 + LABEL_LAG_SECS - 0.515);
        assert!((track[0].end_secs - expected).abs() < 0.004, "{}", track[0].end_secs);
        assert_eq!(track[0].end_secs, track[1].start_secs, "the track stays contiguous");
        assert_eq!(track[1].end_secs, 0.75);
    }

    #[test]
    fn no_phone_is_squeezed_below_its_minimum_and_short_input_is_left_alone() {
        let mut samples = tone(300.0, 0.5);
        samples.extend(tone(3000.0, 0.5));
        // The change lies inside a phone that is too short to give way.
        let mut track = vec![phone(0.0, 0.49, "AA"), phone(0.49, 0.505, "T"), phone(0.505, 1.0, "S")];
        refine_boundaries(&mut track, &samples);
        for p in &track {
            assert!(p.end_secs - p.start_secs >= MIN_PHONE_SECS - 1e-9, "{p:?}");
        }
        let mut tiny = vec![phone(0.0, 0.01, "SIL")];
        assert_eq!(refine_boundaries(&mut tiny, &[0.0; 10]), 0);
    }
}
