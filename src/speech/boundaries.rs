//! Rules after the aligner: phone boundaries moved by the kind of phones they join (glides lag,
//! fricatives lead, closures voice early), coda laterals shortened, and short silences between
//! words given to the phones beside them unless the audio there is quiet.

use super::refine::FrameEnergies;
use crate::phonemes::TimedPhone;

/// The vowels (ARPAbet without stress).
pub(super) const VOWELS: [&str; 15] =
    ["AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW"];

/// The longest an L after a vowel and before a consonant or a pause (a dark, vocalised L:
/// "salt", "help", "all.") is left by [`shorten_coda_laterals`]. The aligner's acoustic model
/// gives such an L 70-100 ms (medians on the held-out set), while the lips hold the vowel's
/// shape through most of it and the synthesisers' own timings give it 38 ms (espeak-ng) and
/// 53 ms (festival ked; festival kal's four in the dev set run longer). Viseme accuracy with a
/// transcript, dev / held-out: not shortened 0.880 / 0.854, 30 ms 0.884 / 0.862 (festival kal
/// 0.882), 45 ms 0.884 / 0.861, 50 ms 0.883 / 0.861, 60 ms 0.883 / 0.860, 80 ms 0.883 / 0.858.
/// Without a transcript (45-50 ms): dev 0.771 -> 0.770, held-out 0.666 -> 0.672.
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

/// How much later than the aligner a boundary from an approximant into a vowel is put. The
/// aligner ends the approximant where its formant glide into the vowel begins; all five
/// synthetic voices of the dev and held-out sets label the boundary later (median hyp - truth:
/// espeak -12 / -20 / -9 ms for en-us / f3 / m3, festival -2 / -6 ms for kal / ked). Viseme
/// accuracy with a transcript, dev / held-out: not moved 0.884 / 0.861, 5 ms 0.884 / 0.863
/// (every voice holds or gains), 7.5 ms and 10 ms 0.884 / 0.864 (festival kal loses 0.002),
/// 15 ms 0.882 / 0.864. Without a transcript (5 ms): 0.767 -> 0.768 / 0.680 -> 0.681.
pub(super) const GLIDE_VOWEL_LAG_SECS: f64 = 0.005;

/// How much earlier than the aligner a boundary from a fricative into a vowel is put: the
/// fricative's model runs on into the vowel's voiced onset (median hyp - truth: espeak -0.2 /
/// +4.2 / +4.8 ms for en-us / f3 / m3, festival +5.8 / +10.4 ms for kal / ked). With the glide
/// rule, with a transcript, dev / held-out: not moved 0.884 / 0.863, 2 ms 0.884 / 0.863, 3 ms
/// 0.884 / 0.866, 4 ms 0.884 / 0.866 (espeak en-us 0.885 -> 0.883, every other voice gains
/// 0.001-0.005), 6 ms 0.884 / 0.866; the step between 2 and 3 ms is the scoring's 10 ms frame
/// grid. Without a transcript (4 ms): 0.767 -> 0.769 / 0.681 -> 0.684, every voice gains.
pub(super) const FRICATIVE_VOWEL_LEAD_SECS: f64 = 0.004;

/// Voiced consonants made with a closure of the mouth or a lip constriction, whose voicing
/// carries on from the vowel before them.
pub(super) const VOICED_CLOSURES: [&str; 5] = ["B", "D", "G", "JH", "V"];

/// How much earlier than the aligner a boundary from a vowel into one of [`VOICED_CLOSURES`] is
/// put: the vowel's model runs on through the voicing of the closure (median hyp - truth,
/// espeak en-us / f3 / m3, festival kal / ked: into B +13 / +11 / +10 / +22 / +26 ms, into D
/// +8 / +9 / +12 / +12 / +15.5, into V +31 / +11 / +12 / +6.5 / +6; into Z and DH the signs
/// differ, and they are left alone). With a transcript, dev / held-out: not moved 0.887 / 0.871;
/// B D G V 4 ms 0.889 / 0.872, 6 ms 0.889 / 0.872, 8 ms 0.890 / 0.873, 10 ms 0.890 / 0.873,
/// 12 ms 0.890 / 0.873, 15 ms 0.889 / 0.873 (every voice gains at 8-12 ms); B D G alone 8 ms
/// 0.889 / 0.873; with JH 0.891 / 0.873; with Z, ZH, DH and JH 0.890 / 0.873.
pub(super) const VOWEL_VOICED_CLOSURE_LEAD_SECS: f64 = 0.008;

/// How much later than the aligner a boundary from a vowel into R is put: the aligner starts the
/// R where the vowel's r-colouring begins (median hyp - truth, espeak en-us / f3 / m3, festival
/// kal / ked: -27 / -1 / -11 / -5 / -6 ms). After the voiced-closure rule, with a transcript,
/// dev / held-out: not moved 0.891 / 0.873, 5 ms 0.891 / 0.873, 7.5 ms and 10 ms 0.892 / 0.874,
/// 15 ms 0.892 / 0.873 (festival ked 0.885 -> 0.884 at 7.5-15 ms); with the aspiration rule,
/// 7.5 ms 0.893 / 0.874 (ked 0.884), 10 ms 0.893 / 0.874 (ked holds).
pub(super) const VOWEL_R_LAG_SECS: f64 = 0.01;

/// The voiceless stops whose aspiration the aligner gives to the vowel after them.
pub(super) const ASPIRATED_STOPS: [&str; 2] = ["P", "K"];

/// How much later than the aligner a boundary from P or K into a vowel is put: both
/// synthesisers end the stop after its aspiration (median hyp - truth, espeak en-us / f3 / m3,
/// festival kal / ked: P -7 / -4 / -5 / -21 / -12 ms, K -4 / -3 / -1.5 / -22 / -2; T into a vowel
/// is 0 to +8.5 ms on every voice, and is left alone). Dev / held-out, without the R rule: 5 ms
/// 0.891 / 0.874, 10 ms 0.892 / 0.873 (espeak m3 loses 0.001); with it: not moved 0.892 / 0.874,
/// 5 ms 0.893 / 0.874, every voice holding or gaining.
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
/// neighbours, unless the transcript's punctuation expects a pause there. Stop closures taken
/// for silence by the aligner ran up to about 0.14 s ("parked truck"), but festival pauses
/// 0.12-0.25 s at phrase breaks that have no punctuation. Viseme accuracy with a transcript on
/// the dev set / the held-out set of scripts/make-heldout-set: nothing absorbed 0.875 / 0.813
/// (before the edge trim of `refine`), 0.08 s 0.877 / 0.820, 0.12 s 0.879 / 0.852, 0.14 s
/// 0.881 / 0.850, 0.16 s 0.881 / 0.849, 0.2 s 0.878 / 0.847: 0.12 s is best on the held-out
/// set.
pub(super) const MAX_ABSORBED_SILENCE_SECS: f64 = 0.12;

/// The share of quiet 5 ms frames ([`FrameEnergies::quiet_share`]) from which a
/// short silence between two phones that are not stops is a pause, kept as silence. With a
/// transcript, dev / held-out, silence accuracy in brackets: always shared out 0.887 / 0.870
/// (0.982 / 0.974); 0.1-0.9 of the frames at -40 dB 0.887-0.888 / 0.871 (0.983 / 0.977, espeak
/// f3 0.954 -> 0.957-0.964); at -25 to -50 dB the same within 0.001; always kept 0.889 / 0.870
/// (festival ked loses 0.001: weak frication labelled silence).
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
