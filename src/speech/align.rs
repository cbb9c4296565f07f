//! Lip-sync from audio: timed ARPAbet phones from speech, with PocketSphinx.
//!
//! With a transcript: forced alignment. The words are normalised (numbers spelt out, "7:15" as
//! "seven fifteen"), each gets its CMU-dictionary pronunciations, or letter-to-sound from
//! espeak-ng when it is not in the dictionary, or a rough spelling-based guess without espeak;
//! a JSGF grammar whose words are single phones spells out the alternatives with optional silence
//! between words and at both ends, and the decoder finds the best path through it.
//! Without a transcript: the words are recognised with the US English language model and then
//! aligned like a transcript (the allphone search is the fallback). Both decode the whole utterance at once with `-remove_silence no`, so frames stay audio
//! time (shared/reference/speech.md).

use super::boundaries::{
    CLOSURE_PHONES, MAX_ABSORBED_SILENCE_SECS, MAX_CODA_L_SECS, absorb_short_silences, shift_boundaries_by_kind,
    shorten_coda_laterals,
};
pub use super::lexicon::{number_words, pronunciations, transcript_words, transcript_words_and_pauses};
use super::recognize::no_scoring_model;
pub(super) use super::recognize::silence_track;
pub use super::recognize::{
    MIN_ADAPTATION_SECS, Voice, VoiceFeatures, recognize, recognize_phones, recognize_with_words, recognize_words,
    voice_features,
};
pub use super::recognizer::{DECODER_SLOTS, Recognizer, Worker};
use super::recognizer::{Searcher, lock};
use super::refine::FrameEnergies;
use super::scoring::{Codebooks, Mixture, SenoneModel};
use super::sphinx::{ScoreDecoder, Segment, SphinxError};
use crate::mpeg4::viseme::{ARPABET, normalize_arpabet};
use crate::phonemes::TimedPhone;
use std::collections::HashMap;

/// Marks the last phone of a word in the alignment grammar (`t_` is T ending a word).
pub(super) const WORD_END: char = '_';

/// A decoder segment's phone without its word-end mark, and whether it ends a word.
fn segment_phone(word: &str) -> (String, bool) {
    match word.strip_suffix(WORD_END) {
        Some(phone) => (normalize_arpabet(phone), true),
        None => (normalize_arpabet(word), false),
    }
}

/// The JSGF grammar of a transcript's pronunciations (`words`, each with whether punctuation
/// marks a pause after it): optional silence between words, spelt `pau` where a pause is
/// marked and `sil` elsewhere, so the segments say which silences the transcript expects. Only
/// the first `required` words must be spoken; then as many of the rest, in order, as the audio
/// holds. Each word's last phone carries [`WORD_END`].
pub fn alignment_grammar(words: &[(String, bool)], required: usize) -> String {
    alignment_grammar_without(words, required, &[])
}

/// [`alignment_grammar`] with no silence allowed after the words numbered in `no_silence_after`
/// (where no pause is marked).
fn alignment_grammar_without(words: &[(String, bool)], required: usize, no_silence_after: &[usize]) -> String {
    let mut body = String::from("[ sil ]");
    for (k, (w, pause)) in words.iter().enumerate() {
        let alts: Vec<String> = pronunciations(w)
            .iter()
            .map(|p| {
                let mut phones: Vec<String> = p.iter().map(|x| x.to_lowercase()).collect();
                if let Some(last) = phones.last_mut() {
                    last.push(WORD_END);
                }
                phones.join(" ")
            })
            .collect();
        let inner = k + 1 < words.len();
        let silence = match (*pause, no_silence_after.contains(&k)) {
            (true, _) if inner => " [ pau ]",
            (false, true) if inner => "",
            _ => " [ sil ]",
        };
        let open = if k >= required { "[ " } else { "" };
        body.push_str(&format!(" {open}( {} ){silence}", alts.join(" | ")));
    }
    body.push_str(&" ]".repeat(words.len().saturating_sub(required)));
    format!("#JSGF V1.0;\ngrammar align;\npublic <utterance> = {body};\n")
}

/// Every phone of an [`alignment_grammar`] with the phones that can come before and after it
/// (SIL at either end), as `[phone, before, after]` in ARPAbet: the triphones its search can
/// use. None when the grammar's rule is not of the form `alignment_grammar` writes.
fn grammar_contexts(grammar: &str) -> Option<std::collections::HashSet<[String; 3]>> {
    /// A part of the rule: what it can start and end with (token numbers), and whether it can
    /// be empty; the pairs of tokens that can follow each other go to `follows`.
    struct Part {
        first: Vec<usize>,
        last: Vec<usize>,
        empty: bool,
    }
    fn alternatives(tokens: &[&str], at: &mut usize, follows: &mut Vec<(usize, usize)>) -> Option<Part> {
        let mut part = sequence(tokens, at, follows)?;
        while tokens.get(*at) == Some(&"|") {
            *at += 1;
            let next = sequence(tokens, at, follows)?;
            part.first.extend(next.first);
            part.last.extend(next.last);
            part.empty |= next.empty;
        }
        Some(part)
    }
    fn sequence(tokens: &[&str], at: &mut usize, follows: &mut Vec<(usize, usize)>) -> Option<Part> {
        let mut part = Part { first: Vec::new(), last: Vec::new(), empty: true };
        while let Some(&token) = tokens.get(*at) {
            let item = match token {
                "|" | ")" | "]" => break,
                "(" | "[" => {
                    *at += 1;
                    let mut inner = alternatives(tokens, at, follows)?;
                    let close = if token == "(" { ")" } else { "]" };
                    if tokens.get(*at) != Some(&close) {
                        return None;
                    }
                    *at += 1;
                    inner.empty |= token == "[";
                    inner
                }
                _ => {
                    *at += 1;
                    Part { first: vec![*at - 1], last: vec![*at - 1], empty: false }
                }
            };
            follows.extend(part.last.iter().flat_map(|&a| item.first.iter().map(move |&b| (a, b))));
            if part.empty {
                part.first.extend(&item.first);
            }
            part.last = if item.empty { [part.last, item.last].concat() } else { item.last };
            part.empty &= item.empty;
        }
        Some(part)
    }
    let body = grammar.split_once("public <utterance> =")?.1.trim_end().strip_suffix(';')?;
    let tokens: Vec<&str> = body.split_whitespace().collect();
    let mut follows = Vec::new();
    let mut at = 0;
    let whole = alternatives(&tokens, &mut at, &mut follows)?;
    if at != tokens.len() {
        return None;
    }
    let phone = |t: usize| match tokens[t] {
        "sil" | "pau" => "SIL".to_string(),
        word => normalize_arpabet(word.trim_end_matches(WORD_END)),
    };
    let mut before: HashMap<usize, Vec<String>> = HashMap::new();
    let mut after: HashMap<usize, Vec<String>> = HashMap::new();
    for &(a, b) in &follows {
        before.entry(b).or_default().push(phone(a));
        after.entry(a).or_default().push(phone(b));
    }
    whole.first.iter().for_each(|&t| before.entry(t).or_default().push("SIL".into()));
    whole.last.iter().for_each(|&t| after.entry(t).or_default().push("SIL".into()));
    let mut contexts = std::collections::HashSet::new();
    let silence = vec!["SIL".to_string()];
    for t in (0..tokens.len()).filter(|&t| !matches!(tokens[t], "(" | ")" | "[" | "]" | "|")) {
        for l in before.get(&t).unwrap_or(&silence) {
            for r in after.get(&t).unwrap_or(&silence) {
                contexts.insert([phone(t), l.clone(), r.clone()]);
            }
        }
    }
    Some(contexts)
}

pub(super) fn to_i16(samples: &[f32]) -> Vec<i16> {
    samples.iter().map(|x| (x.clamp(-1.0, 1.0) * 32767.0) as i16).collect()
}

/// Alignment decodes 200 frames a second (`-frate 200`) for finer boundaries.
const ALIGN_FRAME_SECS: f64 = 0.005;

/// Where a frame's boundary lies in audio time: frame k is a 25.6 ms analysis window starting at
/// k frames, so its content is centred half a window (12.8 ms) later.
const FRAME_CENTRE_OFFSET_SECS: f64 = 0.0128;

/// Where a decoder segment lies in audio time, for frames of `frame_secs` whose content is
/// centred `offset_secs` late (the first frame starts at 0).
fn segment_secs(s: &Segment, frame_secs: f64, offset_secs: f64) -> (f64, f64) {
    let time = |frame: i32| if frame <= 0 { 0.0 } else { frame as f64 * frame_secs + offset_secs };
    (time(s.start_frame), time(s.end_frame + 1))
}

/// The words (numbered in the grammar) after which the aligner put an optional silence over
/// sound: a `sil` between two words holding at least [`MIN_SILENCE_OVER_SOUND_SECS`] of audio
/// within [`SILENCE_OVER_SOUND_DB`] of the loudest: a voice that closes its stops with exact
/// zeros makes the aligner take a closure, burst and vowel for a pause.
fn silences_over_sound(segments: &[Segment], energies: &FrameEnergies) -> Vec<usize> {
    let mut words_done = 0;
    let mut junctions = Vec::new();
    for (i, s) in segments.iter().enumerate() {
        if segment_phone(&s.word).1 {
            words_done += 1;
        } else if s.word == "sil" && words_done > 0 && segments[i + 1..].iter().any(|s| segment_phone(&s.word).1) {
            let (start_secs, end_secs) = segment_secs(s, ALIGN_FRAME_SECS, FRAME_CENTRE_OFFSET_SECS);
            if energies.loud_secs(start_secs, end_secs, SILENCE_OVER_SOUND_DB) >= MIN_SILENCE_OVER_SOUND_SECS {
                junctions.push(words_done - 1);
            }
        }
    }
    junctions
}

/// How close to the loudest 5 ms frame (dB) audio under a silence is sound
/// ([`silences_over_sound`]).
const SILENCE_OVER_SOUND_DB: f32 = -20.0;

/// How much sound ([`SILENCE_OVER_SOUND_DB`]) makes a silence one over sound.
const MIN_SILENCE_OVER_SOUND_SECS: f64 = 0.02;

/// Turns decoder segments into a contiguous track over [0, duration]: phones as ARPAbet, noise
/// and fillers as SIL, gaps filled with SIL, neighbouring silences merged.
pub(super) fn segments_to_track(segments: &[Segment], duration_secs: f64) -> Vec<TimedPhone> {
    segments_to_track_at(segments, duration_secs, 0.01, 0.01)
}

/// [`segments_to_track`] for frames of `frame_secs` whose content is centred `offset_secs` late.
fn segments_to_track_at(
    segments: &[Segment],
    duration_secs: f64,
    frame_secs: f64,
    offset_secs: f64,
) -> Vec<TimedPhone> {
    let mut out: Vec<TimedPhone> = Vec::new();
    let mut push = |start: f64, end: f64, phone: &str| {
        if end - start < 1e-6 {
            return;
        }
        if let Some(last) = out.last_mut()
            && last.phone == phone
            && phone == "SIL"
        {
            last.end_secs = end;
            return;
        }
        out.push(TimedPhone { start_secs: start, end_secs: end, phone: phone.to_string() });
    };
    let mut t = 0.0;
    for s in segments {
        let (start, end) = segment_secs(s, frame_secs, offset_secs);
        let (start, end) = (start.min(duration_secs), end.min(duration_secs));
        if start > t {
            push(t, start, "SIL");
        }
        let (upper, _) = segment_phone(&s.word);
        let phone = if ARPABET.iter().any(|(p, _)| *p == upper) { upper } else { "SIL".to_string() };
        let start = start.max(t);
        push(start, end, &phone);
        t = t.max(end);
    }
    if t < duration_secs {
        push(t, duration_secs, "SIL");
    }
    out
}

/// Forced alignment of `transcript` to 16 kHz mono `samples`, on the aligners of `worker`.
pub fn align(samples: &[f32], transcript: &str, worker: Worker) -> Result<Vec<TimedPhone>, SphinxError> {
    let words = transcript_words_and_pauses(transcript);
    if words.is_empty() {
        return recognize(samples, worker);
    }
    Ok(align_window(samples, &words, words.len(), worker)?.0)
}

/// Forced alignment of the start of a long transcript: `words[..required]` (with their pause
/// marks) must be spoken in `samples`, then as many of the following words, in order, as the
/// audio holds. Returns the track and how many words it took.
pub fn align_window(
    samples: &[f32],
    words: &[(String, bool)],
    required: usize,
    worker: Worker,
) -> Result<(Vec<TimedPhone>, usize), SphinxError> {
    let duration = samples.len() as f64 / 16_000.0;
    if super::chunks::is_silent(samples) {
        if required == 0 {
            return Ok((silence_track(duration), 0));
        }
        return Err(SphinxError::NoSound);
    }
    let grammar = alignment_grammar(words, required.min(words.len()));
    let pcm = to_i16(samples);
    let model = worker.recognizer.senone_model();
    let mut scoring: Option<Scoring> = None;
    for wide in [false, true] {
        // The aligners are never adapted to a voice (see `Voice`).
        let mut aligner = lock(worker.recognizer.aligner(wide, worker.slot)?);
        // A search of the same name replaces the previous line's grammar.
        aligner.set_jsgf("align", &grammar)?;
        let mut segments = match &mut *aligner {
            Searcher::Scores(decoder) => {
                // The features are kept for the wide pass, which scores them again (it is rare,
                // and the scores are never all held at once).
                let scoring = match &mut scoring {
                    Some(scoring) => scoring,
                    None => {
                        let model = model.ok_or_else(no_scoring_model)?;
                        scoring.insert(grammar_scoring(decoder, model, samples, &pcm, &grammar)?)
                    }
                };
                scoring.decode(decoder)?
            }
            Searcher::Audio(decoder) => decoder.decode(&pcm)?,
        };
        let is_phone = |s: &Segment| {
            let (phone, _) = segment_phone(&s.word);
            phone != "SIL" && ARPABET.iter().any(|(p, _)| *p == phone)
        };
        if segments.iter().any(is_phone) || (required == 0 && !segments.is_empty()) {
            let energies = FrameEnergies::of(samples);
            // Silences the aligner put over sound are aligned again without them (rare); where
            // that fails, the first alignment stands.
            let over_sound = silences_over_sound(&segments, &energies);
            if !over_sound.is_empty() {
                let without = alignment_grammar_without(words, required.min(words.len()), &over_sound);
                let again = aligner.set_jsgf("align", &without).and_then(|()| match &mut *aligner {
                    Searcher::Scores(decoder) => {
                        let model = model.ok_or_else(no_scoring_model)?;
                        grammar_scoring(decoder, model, samples, &pcm, &without)?.decode(decoder)
                    }
                    Searcher::Audio(decoder) => decoder.decode(&pcm),
                });
                if let Ok(again) = again
                    && again.iter().any(is_phone)
                {
                    segments = again;
                }
            }
            let used = segments.iter().filter(|s| segment_phone(&s.word).1).count();
            let mut track = segments_to_track_at(&segments, duration, ALIGN_FRAME_SECS, FRAME_CENTRE_OFFSET_SECS);
            super::refine::refine_boundaries(&mut track, samples);
            // The pauses the transcript's punctuation expects stay pauses.
            let expected: Vec<(f64, f64)> = segments
                .iter()
                .filter(|s| s.word == "pau")
                .map(|s| segment_secs(s, ALIGN_FRAME_SECS, FRAME_CENTRE_OFFSET_SECS))
                .collect();
            absorb_short_silences(&mut track, MAX_ABSORBED_SILENCE_SECS, &expected, &energies);
            super::refine::release_stops_from_silence(
                &mut track,
                &energies,
                &CLOSURE_PHONES,
                &expected,
                MAX_ABSORBED_SILENCE_SECS,
            );
            shorten_coda_laterals(&mut track, MAX_CODA_L_SECS);
            shift_boundaries_by_kind(&mut track);
            super::refine::silence_quiet_tails(&mut track, &energies, &CLOSURE_PHONES);
            super::refine::trim_silences_to_sound(&mut track, &energies);
            return Ok((track, used));
        }
    }
    Err(SphinxError::Decode(format!(
        "the transcript ({} words) could not be aligned to {duration:.1} s of audio: does it match the speech? \
         If the audio holds only part of it, keep only the words that are spoken",
        words.len()
    )))
}

/// What the senone scores a decoder is fed are computed from: the model, the features of the
/// audio as the decoder's front end sees them, and the codebooks its search can use (an
/// alignment's grammar's phones, or every one for the word recogniser).
pub(super) struct Scoring<'m> {
    model: &'m SenoneModel,
    features: Vec<f32>,
    codebooks: Codebooks,
    mixture: Mixture,
    /// The frames searched: those of the sound, with some silence around it.
    searched: std::ops::Range<usize>,
}

impl<'m> Scoring<'m> {
    /// The scoring of every frame of `features`.
    pub(super) fn new(model: &'m SenoneModel, features: Vec<f32>, codebooks: Codebooks, mixture: Mixture) -> Self {
        let frames = features.len() / model.frame_dims().max(1);
        Scoring { model, features, codebooks, mixture, searched: 0..frames }
    }

    /// Leaves out of the search the silence before and after the sound of `samples` (whose
    /// features, frames of `frame_secs`, these are) beyond [`SEARCHED_SILENCE_SECS`].
    pub(super) fn searching_sound_of(mut self, samples: &[f32], frame_secs: f64) -> Self {
        if let Some((start_secs, end_secs)) = super::chunks::sound_span_secs(samples) {
            let first = ((start_secs - SEARCHED_SILENCE_SECS) / frame_secs).floor().max(0.0) as usize;
            let end = (((end_secs + SEARCHED_SILENCE_SECS) / frame_secs).ceil() as usize).min(self.searched.end);
            if first < end {
                self.searched = first..end;
            }
        }
        self
    }

    /// Decodes on `decoder` from the scores of the searched frames, computed on all cores while
    /// it searches ([`SenoneModel::write_scores`], [`ScoreDecoder::decode_scores_from`]); the
    /// segments' frames count from the start of the audio.
    pub(super) fn decode(&self, decoder: &mut ScoreDecoder) -> Result<Vec<Segment>, SphinxError> {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        let dims = self.model.frame_dims();
        let features = &self.features[self.searched.start * dims..self.searched.end * dims];
        let mut segments = decoder.decode_scores_from(self.model.senones(), |out| {
            self.model.write_scores(features, &self.codebooks, self.mixture, threads, out)
        })?;
        let first = self.searched.start as i32;
        for s in &mut segments {
            s.start_frame += first;
            s.end_frame += first;
        }
        Ok(segments)
    }
}

/// How much of the silence before and after the sound the fed-score searches take in (the word
/// recogniser's and the aligner's). The features are computed from the whole audio first, so the
/// cepstral mean stays that of the whole (trimming the audio itself changes it). A tenth of a
/// second keeps a margin for a faint first or last sound.
const SEARCHED_SILENCE_SECS: f64 = 0.1;

/// How an alignment to `grammar` of the audio `pcm` is scored outside `decoder`, with `model`.
fn grammar_scoring<'m>(
    decoder: &mut ScoreDecoder,
    model: &'m SenoneModel,
    samples: &[f32],
    pcm: &[i16],
    grammar: &str,
) -> Result<Scoring<'m>, SphinxError> {
    let codebooks = match grammar_contexts(grammar) {
        Some(contexts) => model.codebooks_in_contexts(contexts.iter().map(|[b, l, r]| [b.as_str(), l, r])),
        None => model.codebooks_of(grammar.split_whitespace().map(|t| t.trim_end_matches(WORD_END))),
    };
    let features = decoder.features(pcm, model.frame_dims(), true)?;
    let mixture = if codebooks.senones(model) <= WIDE_MAX_SENONES { Mixture::Wide } else { Mixture::Decoder };
    Ok(Scoring::new(model, features, codebooks, mixture).searching_sound_of(samples, ALIGN_FRAME_SECS))
}

/// The most senones an alignment scores with [`Mixture::Wide`]; with more, the decoder's own
/// mixture, which costs about a third as much a senone. A sentence's grammar reaches about 300
/// senones, a long file's window of transcript 1,300-1,700, where the decoder's mixture is as
/// accurate and faster.
const WIDE_MAX_SENONES: usize = 1000;

/// Forced alignment of as much of a transcript (`words`, with their pause marks) as the audio
/// holds: all of it when it fits, else the longest start of it that does (the script was pasted
/// whole, the take holds its first line). Returns the track and how many words it placed; when
/// not even a start fits, the error of the whole transcript.
pub fn align_as_much(
    samples: &[f32],
    words: &[(String, bool)],
    worker: Worker,
) -> Result<(Vec<TimedPhone>, usize), SphinxError> {
    if words.is_empty() {
        return Ok((recognize(samples, worker)?, 0));
    }
    match align_window(samples, words, words.len(), worker) {
        Err(SphinxError::Decode(whole)) => {
            align_window(samples, words, 1, worker).map_err(|_| SphinxError::Decode(whole))
        }
        result => result,
    }
}

#[cfg(test)]
mod tests;
