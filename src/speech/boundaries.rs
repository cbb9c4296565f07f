//! Rules after the aligner: phone boundaries moved by the kind of phones they join (glides lag,
//! fricatives lead, closures voice early), coda laterals shortened, and short silences between
//! words given to the phones beside them unless the audio there is quiet. The trials behind each
//! constant are in docs/benchmarks-history.md ("The rules after the aligner").

use super::refine::FrameEnergies;
use crate::phonemes::TimedPhone;

/// The vowels (ARPAbet without stress).
pub(super) const VOWELS: [&str; 15] =
    ["AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW"];

/// The longest an L after a vowel and before a consonant or a pause (a dark, vocalised L:
/// "salt", "help", "all.") is left by [`shorten_coda_laterals`]: the lips hold the vowel's
/// shape through most of it, while the acoustic model gives it 70-100 ms.
pub(super) const MAX_CODA_L_SECS: f64 = 0.045;

/// Moves the vowel/L boundary of a vowel + L + non-vowel so that the L lasts at most
/// `max_secs`: the vowel's mouth shape runs on through a dark L, as in the truth data.
pub(super) fn shorten_coda_laterals(track: &mut [TimedPhone], max_secs: f64) {
    let is_vowel = |p: &TimedPhone| VOWELS.contains(&p.phone.as_str());
    for i in 1..track.len().saturating_sub(1) {
        if track[i].phone == "L" && is_vowel(&track[i - 1]) && !is_vowel(&track[i + 1]) {
            let start_secs = track[i].end_secs - max_secs;
            if start_secs > track[i].start_secs {
                track[i].start_secs = start_secs;
                track[i - 1].end_secs = start_secs;
            }
        }
    }
}

/// The approximants (glides and liquids).
pub(super) const GLIDES: [&str; 4] = ["L", "R", "W", "Y"];

/// The fricatives, HH with them.
pub(super) const FRICATIVES: [&str; 9] = ["F", "V", "TH", "DH", "S", "Z", "SH", "ZH", "HH"];

/// How much later than the aligner a boundary from an approximant into a vowel is put: the
/// aligner ends the approximant where its glide into the vowel begins, every voice measured
/// labels it later.
pub(super) const GLIDE_VOWEL_LAG_SECS: f64 = 0.005;

/// How much earlier than the aligner a boundary from a fricative into a vowel is put: the
/// fricative's model runs on into the vowel's voiced onset.
pub(super) const FRICATIVE_VOWEL_LEAD_SECS: f64 = 0.004;

/// Voiced consonants made with a closure of the mouth or a lip constriction, whose voicing
/// carries on from the vowel before them.
pub(super) const VOICED_CLOSURES: [&str; 5] = ["B", "D", "G", "JH", "V"];

/// How much earlier than the aligner a boundary from a vowel into one of [`VOICED_CLOSURES`] is
/// put: the vowel's model runs on through the voicing of the closure.
pub(super) const VOWEL_VOICED_CLOSURE_LEAD_SECS: f64 = 0.008;

/// How much later than the aligner a boundary from a vowel into R is put: the aligner starts
/// the R where the vowel's r-colouring begins.
pub(super) const VOWEL_R_LAG_SECS: f64 = 0.01;

/// The voiceless stops whose aspiration the aligner gives to the vowel after them.
pub(super) const ASPIRATED_STOPS: [&str; 2] = ["P", "K"];

/// How much later than the aligner a boundary from P or K into a vowel is put: the stop ends
/// after its aspiration, which the aligner gives to the vowel.
pub(super) const ASPIRATION_LAG_SECS: f64 = 0.005;

/// The boundary rules above, in order: the kinds of boundary the aligner places early or late
/// on every voice measured.
pub(super) fn shift_boundaries_by_kind(track: &mut [TimedPhone]) {
    move_boundaries(track, &GLIDES, &VOWELS, GLIDE_VOWEL_LAG_SECS);
    move_boundaries(track, &FRICATIVES, &VOWELS, -FRICATIVE_VOWEL_LEAD_SECS);
    move_boundaries(track, &VOWELS, &VOICED_CLOSURES, -VOWEL_VOICED_CLOSURE_LEAD_SECS);
    move_boundaries(track, &VOWELS, &["R"], VOWEL_R_LAG_SECS);
    move_boundaries(track, &ASPIRATED_STOPS, &VOWELS, ASPIRATION_LAG_SECS);
}

/// Moves every boundary from one of the phones `from` into one of `into` by `shift_secs`: later
/// when positive (by at most half the phone after it), earlier when negative (by at most half
/// the phone before it).
pub(super) fn move_boundaries(track: &mut [TimedPhone], from: &[&str], into: &[&str], shift_secs: f64) {
    for i in 1..track.len() {
        if from.contains(&track[i - 1].phone.as_str()) && into.contains(&track[i].phone.as_str()) {
            let room = |p: &TimedPhone| 0.5 * (p.end_secs - p.start_secs);
            let shift =
                if shift_secs >= 0.0 { shift_secs.min(room(&track[i])) } else { shift_secs.max(-room(&track[i - 1])) };
            track[i - 1].end_secs += shift;
            track[i].start_secs += shift;
        }
    }
}

/// Phones made with a closure of the vocal tract (stops and affricates): the silence of the
/// closure belongs to them.
pub(super) const CLOSURE_PHONES: [&str; 8] = ["P", "B", "T", "D", "K", "G", "CH", "JH"];

/// The longest silence inside an utterance that [`absorb_short_silences`] gives to its
/// neighbours, unless the transcript's punctuation expects a pause there: stop closures taken
/// for silence run up to about 0.14 s, phrase breaks without punctuation 0.12-0.25 s.
pub(super) const MAX_ABSORBED_SILENCE_SECS: f64 = 0.12;

/// The share of quiet 5 ms frames ([`FrameEnergies::quiet_share`]) from which a short silence
/// between two phones that are not stops is a pause, kept as silence.
pub(super) const MIN_QUIET_PAUSE_SHARE: f64 = 0.5;

/// Gives a short silence inside an utterance (up to `max_secs`) to the phones beside it: the
/// aligner's optional silence between words takes a stop's closure, the faint aspiration of an
/// HH, or a glottal onset, none of which is a pause. A stop before it takes all of it, else a
/// stop or HH after it, else the two neighbours share it, unless the audio there is mostly
/// quiet (`energies`, [`MIN_QUIET_PAUSE_SHARE`]): then it is a real pause and stays.
pub(super) fn absorb_short_silences(
    track: &mut Vec<TimedPhone>,
    max_secs: f64,
    expected_pauses: &[(f64, f64)],
    energies: &FrameEnergies,
) {
    let is_stop = |p: &TimedPhone| CLOSURE_PHONES.contains(&p.phone.as_str());
    let mut i = 1;
    while i + 1 < track.len() {
        let sil = &track[i];
        let expected = expected_pauses.iter().any(|(a, b)| *a < sil.end_secs && *b > sil.start_secs);
        if sil.phone == "SIL" && sil.end_secs - sil.start_secs <= max_secs && !expected {
            let (start, end) = (sil.start_secs, sil.end_secs);
            if is_stop(&track[i - 1]) {
                track[i - 1].end_secs = end;
                track.remove(i);
                continue;
            }
            if is_stop(&track[i + 1]) || track[i + 1].phone == "HH" {
                track[i + 1].start_secs = start;
                track.remove(i);
                continue;
            }
            // Between two phones that are not stops, a silence the audio holds is a pause.
            if energies.quiet_share(start, end) >= MIN_QUIET_PAUSE_SHARE {
                i += 1;
                continue;
            }
            let mid = 0.5 * (start + end);
            track[i - 1].end_secs = mid;
            track[i + 1].start_secs = mid;
            track.remove(i);
            continue;
        }
        i += 1;
    }
}
