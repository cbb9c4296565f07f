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

use super::adapt::{Gaussians, Mllr, estimate_mllr};
use super::refine::FrameEnergies;
use super::scoring::{Codebooks, Mixture, SenoneModel};
use super::sphinx::{Decoder, LogMath, MODEL_DIR, Segment, SphinxError};
use crate::mpeg4::viseme::{ARPABET, arpabet_for_espeak_lossy, normalize_arpabet};
use crate::phonemes::TimedPhone;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

/// The CMU dictionary: word -> its pronunciations, each as the dictionary writes it (ARPAbet
/// with stress digits). The file is read once and kept; entries point into it, so loading is one
/// pass without an allocation per phone (it is 6% of an alignment run otherwise).
fn cmudict() -> &'static HashMap<&'static str, Vec<&'static str>> {
    static DICT: OnceLock<HashMap<&'static str, Vec<&'static str>>> = OnceLock::new();
    DICT.get_or_init(|| {
        let Ok(text) = std::fs::read_to_string(format!("{MODEL_DIR}/cmudict-en-us.dict")) else {
            return HashMap::new();
        };
        let text: &'static str = Box::leak(text.into_boxed_str());
        let mut map: HashMap<&'static str, Vec<&'static str>> = HashMap::with_capacity(140_000);
        for line in text.lines() {
            let Some((word, pron)) = line.trim().split_once(char::is_whitespace) else { continue };
            let word = word.split('(').next().unwrap_or(word);
            let pron = pron.trim();
            if !pron.is_empty() {
                map.entry(word).or_default().push(pron);
            }
        }
        map
    })
}

const ONES: [&str; 20] = [
    "zero",
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
    "thirteen",
    "fourteen",
    "fifteen",
    "sixteen",
    "seventeen",
    "eighteen",
    "nineteen",
];
const TENS: [&str; 10] = ["", "", "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety"];

/// English words for a whole number below a billion.
pub fn number_words(n: u64) -> Vec<String> {
    fn below_thousand(n: u64, out: &mut Vec<String>) {
        if n >= 100 {
            out.push(ONES[(n / 100) as usize].to_string());
            out.push("hundred".into());
        }
        let r = n % 100;
        if r >= 20 {
            out.push(TENS[(r / 10) as usize].to_string());
            if !r.is_multiple_of(10) {
                out.push(ONES[(r % 10) as usize].to_string());
            }
        } else if r > 0 || n == 0 {
            out.push(ONES[r as usize].to_string());
        }
    }
    let mut out = Vec::new();
    if n >= 1_000_000_000 {
        return n.to_string().chars().filter_map(|c| c.to_digit(10)).map(|d| ONES[d as usize].to_string()).collect();
    }
    for (scale, name) in [(1_000_000, "million"), (1_000, "thousand")] {
        if n >= scale && !(n / scale).is_multiple_of(1000) {
            below_thousand((n / scale) % 1000, &mut out);
            out.push(name.into());
        }
    }
    if !n.is_multiple_of(1000) || n == 0 {
        below_thousand(n % 1000, &mut out);
    }
    out
}

/// The words of a transcript as the dictionary spells them: lower case, punctuation dropped
/// (apostrophes kept), numbers spelt out, times ("7:15") read as two numbers.
pub fn transcript_words(text: &str) -> Vec<String> {
    transcript_words_and_pauses(text).into_iter().map(|(w, _)| w).collect()
}

/// [`transcript_words`], each with whether punctuation that marks a pause (`, ; : . ! ?`, a
/// dash) follows it.
pub fn transcript_words_and_pauses(text: &str) -> Vec<(String, bool)> {
    let mut out: Vec<(String, bool)> = Vec::new();
    for raw in text.split(|c: char| c.is_whitespace() || c == '/') {
        let pause = raw
            .trim_end_matches(['"', '\'', ')', ']', '\u{201d}', '\u{2019}'])
            .ends_with([',', ';', ':', '.', '!', '?', '-', '\u{2013}', '\u{2014}', '\u{2026}']);
        for raw in raw.split('-') {
            let token: String = raw.chars().filter(|c| c.is_alphanumeric() || *c == '\'' || *c == ':').collect();
            let token = token.trim_matches('\'').to_lowercase();
            for part in token.split(':').filter(|p| !p.is_empty()) {
                let digits: String = part.chars().take_while(|c| c.is_ascii_digit()).collect();
                if !digits.is_empty() {
                    if let Ok(n) = digits.parse::<u64>() {
                        out.extend(number_words(n).into_iter().map(|w| (w, false)));
                    }
                    let rest = &part[digits.len()..];
                    if !rest.is_empty() && !matches!(rest, "st" | "nd" | "rd" | "th" | "s") {
                        out.push((rest.to_string(), false));
                    }
                } else {
                    out.push((part.to_string(), false));
                }
            }
        }
        if pause && let Some(last) = out.last_mut() {
            last.1 = true;
        }
    }
    out
}

/// Pronunciations of a word: the dictionary, else espeak-ng, else a spelling-based guess.
pub fn pronunciations(word: &str) -> Vec<Vec<String>> {
    if let Some(prons) = cmudict().get(word) {
        return prons.iter().map(|p| p.split_whitespace().map(normalize_arpabet).collect()).collect();
    }
    if let Some(phones) = espeak_pronunciations(&[word.to_string()]).and_then(|mut w| w.pop())
        && !phones.is_empty()
    {
        return vec![phones];
    }
    // No espeak: one phone per letter group, crude but never a failure.
    let guess: Vec<String> = word
        .chars()
        .filter(|c| c.is_alphabetic())
        .map(|c| {
            match c {
                'a' => "AE",
                'e' => "EH",
                'i' | 'y' => "IH",
                'o' => "AA",
                'u' => "AH",
                'b' => "B",
                'c' | 'k' | 'q' => "K",
                'd' => "D",
                'f' => "F",
                'g' => "G",
                'h' => "HH",
                'j' => "JH",
                'l' => "L",
                'm' => "M",
                'n' => "N",
                'p' => "P",
                'r' => "R",
                's' => "S",
                't' => "T",
                'v' => "V",
                'w' => "W",
                'x' => "K",
                'z' => "Z",
                _ => "AH",
            }
            .to_string()
        })
        .collect();
    vec![if guess.is_empty() { vec!["AH".to_string()] } else { guess }]
}

/// espeak-ng's pronunciation of each word (ARPAbet), word by word (espeak joins small words such
/// as "on the" into one when it reads a phrase), when espeak is installed.
fn espeak_pronunciations(words: &[String]) -> Option<Vec<Vec<String>>> {
    words
        .iter()
        .map(|w| {
            let phonemes = super::tts::text_to_phonemes(w, "en-us").ok()?;
            Some(
                phonemes
                    .iter()
                    .flatten()
                    .flat_map(|s| arpabet_for_espeak_lossy(s))
                    .filter(|p| *p != "SIL")
                    .map(String::from)
                    .collect(),
            )
        })
        .collect()
}

/// A dictionary in which every phone is a one-phone word (lower case), written once.
fn phone_dictionary() -> Result<&'static PathBuf, SphinxError> {
    static PATH: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    PATH.get_or_init(|| {
        let mut text = String::new();
        for (p, _) in ARPABET.iter().filter(|(p, _)| *p != "SIL") {
            // `p_` is the same phone ending a word, so the segments show where words end.
            text.push_str(&format!("{0} {1}\n{0}{WORD_END} {1}\n", p.to_lowercase(), p));
        }
        text.push_str("sil SIL\npau SIL\n");
        write_cached(&cache_dir(), "phones", &text)
    })
    .as_ref()
    .map_err(|e| SphinxError::Config(format!("cannot write the phone dictionary: {e}")))
}

/// Writes `text` once to `cache/<stem>-<hash of text>.dict` (atomically, so two processes
/// starting at once both read a whole file) and returns its path; a later run finds it there.
/// Nothing is left per process in the temporary folder.
fn write_cached(cache: &Path, stem: &str, text: &str) -> Result<PathBuf, String> {
    // FNV-1a: stable across runs and Rust versions, unlike the standard library's hasher.
    let hash = text.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3));
    let path = cache.join(format!("{stem}-{hash:016x}.dict"));
    if std::fs::read(&path).is_ok_and(|old| old == text.as_bytes()) {
        return Ok(path);
    }
    std::fs::create_dir_all(cache).map_err(|e| format!("{}: {e}", cache.display()))?;
    crate::files::write_atomic(&path, text.as_bytes()).map_err(|e| e.to_string())?;
    Ok(path)
}

/// Marks the last phone of a word in the alignment grammar (`t_` is T ending a word).
const WORD_END: char = '_';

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

fn to_i16(samples: &[f32]) -> Vec<i16> {
    samples.iter().map(|x| (x.clamp(-1.0, 1.0) * 32767.0) as i16).collect()
}

/// Alignment decodes 200 frames a second (`-frate 200`) for finer boundaries.
const ALIGN_FRAME_SECS: f64 = 0.005;

/// Where a frame's boundary lies in audio time: frame k is a 25.6 ms analysis window starting at
/// k frames, so its content is centred half a window (12.8 ms) later. On the dev set: at 100
/// frames/s, no offset 0.837, one frame (10 ms) 0.850; at 200 frames/s with 12.8 ms, 0.868.
const FRAME_CENTRE_OFFSET_SECS: f64 = 0.0128;

/// Where a decoder segment lies in audio time, for frames of `frame_secs` whose content is
/// centred `offset_secs` late (the first frame starts at 0).
fn segment_secs(s: &Segment, frame_secs: f64, offset_secs: f64) -> (f64, f64) {
    let time = |frame: i32| if frame <= 0 { 0.0 } else { frame as f64 * frame_secs + offset_secs };
    (time(s.start_frame), time(s.end_frame + 1))
}

/// The words (numbered in the grammar) after which the aligner put an optional silence over
/// sound: a `sil` between two words holding at least [`MIN_SILENCE_OVER_SOUND_SECS`] of audio
/// within [`SILENCE_OVER_SOUND_DB`] of the loudest. espeak-ng's m7 voice saying "A small creek
/// cut across the field." closes the T and the K with exact zeros, and the aligner took the
/// 170 ms from one closure to the other, the T's burst and the vowel of "a-" included, as a
/// pause. Aligned again without those silences, with a transcript: held-out 0.881 -> 0.882
/// (espeak m3 0.878 -> 0.882), the blind set 0.860 -> 0.864 (m7 0.845 -> 0.858); dev, the
/// flite voices, the gaps set and the human set unchanged. Without one: held-out 0.759, blind
/// 0.739 -> 0.742. -15 to -30 dB and 10 to 40 ms give the same within 0.001 on dev and
/// held-out. Found on the blind set's m7, so that set is no longer blind to this rule.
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
fn segments_to_track(segments: &[Segment], duration_secs: f64) -> Vec<TimedPhone> {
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

/// How many decoders of each kind a process may hold: one per worker of a lip-sync job
/// ([`super::lipsync`] runs the pieces of a long file on up to this many cores).
pub const DECODER_SLOTS: usize = 2;

/// A decoder loaded once per process, or why it could not be.
type DecoderCell = OnceLock<Result<Mutex<Decoder>, String>>;
type DecoderSlots = [DecoderCell; DECODER_SLOTS];

/// The aligners, default beams and wide beams, per worker slot.
static ALIGN_DECODERS: [DecoderSlots; 2] = [const { [const { OnceLock::new() }; DECODER_SLOTS] }; 2];
/// The word recognisers per worker slot.
static WORD_DECODERS: DecoderSlots = [const { OnceLock::new() }; DECODER_SLOTS];
/// The phone recognisers per worker slot.
static PHONE_DECODERS: DecoderSlots = [const { OnceLock::new() }; DECODER_SLOTS];

/// The aligners, loaded once per process and worker slot (loading the acoustic model costs more
/// than aligning a line): default beams, and wide beams for a grammar path the pruning lost.
fn align_decoder(wide: bool, slot: usize) -> Result<&'static Mutex<Decoder>, SphinxError> {
    loaded_once(&ALIGN_DECODERS[usize::from(wide)][slot.min(DECODER_SLOTS - 1)], || {
        let dict = phone_dictionary().map_err(|e| e.to_string())?.to_string_lossy().into_owned();
        let (beam, wbeam) = if wide { ("1e-80", "1e-60") } else { ("1e-48", "7e-29") };
        Decoder::new(&[
            ("-dict", &dict),
            ("-remove_silence", "no"),
            ("-samprate", "16000"),
            ("-beam", beam),
            ("-pbeam", beam),
            ("-wbeam", wbeam),
            ("-frate", "200"),
            // No phone-loop lookahead: the grammar search does not use it.
            ("-pl_window", "0"),
        ])
        .map_err(|e| e.to_string())
    })
}

/// The decoder held in `cell`, made by `make` the first time it is asked for; a failure to make
/// it is kept, and reported to every later caller.
fn loaded_once(
    cell: &'static DecoderCell,
    make: impl FnOnce() -> Result<Decoder, String>,
) -> Result<&'static Mutex<Decoder>, SphinxError> {
    cell.get_or_init(|| make().map(Mutex::new)).as_ref().map_err(|e| SphinxError::NotInstalled(e.clone()))
}

/// Forced alignment of `transcript` to 16 kHz mono `samples`.
pub fn align(samples: &[f32], transcript: &str) -> Result<Vec<TimedPhone>, SphinxError> {
    align_in(samples, transcript, 0)
}

/// [`align`] on the decoders of a `worker`.
pub fn align_in(samples: &[f32], transcript: &str, slot: usize) -> Result<Vec<TimedPhone>, SphinxError> {
    let words = transcript_words_and_pauses(transcript);
    if words.is_empty() {
        return recognize_in(samples, Worker::plain(slot));
    }
    Ok(align_window_in(samples, &words, words.len(), slot)?.0)
}

/// Forced alignment of the start of a long transcript: `words[..required]` (with their pause
/// marks) must be spoken in `samples`, then as many of the following words, in order, as the
/// audio holds. Returns the track and how many words it took.
pub fn align_window_in(
    samples: &[f32],
    words: &[(String, bool)],
    required: usize,
    slot: usize,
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
    let mut scoring: Option<Scoring> = None;
    for wide in [false, true] {
        // The aligners are never adapted to a voice (see `Voice`).
        let mut decoder = align_decoder(wide, slot)?.lock().unwrap_or_else(|p| p.into_inner());
        // A search of the same name replaces the previous line's grammar.
        decoder.set_jsgf("align", &grammar)?;
        // The features are kept for the wide pass, which scores them again (it is rare, and the
        // scores are never all held at once).
        if scoring.is_none() {
            scoring = grammar_scoring(&mut decoder, samples, &pcm, &grammar);
        }
        let mut segments = match &scoring {
            Some(scoring) if decoder.takes_scores() => scoring.decode(&mut decoder)?,
            _ => decoder.decode(&pcm)?,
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
                let again = decoder.set_jsgf("align", &without).and_then(|()| {
                    match grammar_scoring(&mut decoder, samples, &pcm, &without) {
                        Some(scoring) if decoder.takes_scores() => scoring.decode(&mut decoder),
                        _ => decoder.decode(&pcm),
                    }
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

/// The acoustic model laid out for scoring outside the decoder, read once per process.
fn senone_model() -> Option<&'static SenoneModel> {
    static MODEL: OnceLock<Option<SenoneModel>> = OnceLock::new();
    MODEL
        .get_or_init(|| {
            let math = LogMath::new().ok()?;
            SenoneModel::read(&Path::new(MODEL_DIR).join("en-us"), &math).ok()
        })
        .as_ref()
}

/// What the senone scores a decoder is fed are computed from: the model, the features of the
/// audio as the decoder's front end sees them, and the codebooks its search can use (an
/// alignment's grammar's phones, or every one for the word recogniser).
struct Scoring<'m> {
    model: &'m SenoneModel,
    features: Vec<f32>,
    codebooks: Codebooks,
    mixture: Mixture,
    /// The frames searched: those of the sound, with some silence around it.
    searched: std::ops::Range<usize>,
}

impl<'m> Scoring<'m> {
    /// The scoring of every frame of `features`.
    fn new(model: &'m SenoneModel, features: Vec<f32>, codebooks: Codebooks, mixture: Mixture) -> Self {
        let frames = features.len() / model.frame_dims().max(1);
        Scoring { model, features, codebooks, mixture, searched: 0..frames }
    }

    /// Leaves out of the search the silence before and after the sound of `samples` (whose
    /// features, frames of `frame_secs`, these are) beyond [`SEARCHED_SILENCE_SECS`].
    fn searching_sound_of(mut self, samples: &[f32], frame_secs: f64) -> Self {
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
    /// it searches ([`SenoneModel::write_scores`], [`Decoder::decode_scores_from`]); the
    /// segments' frames count from the start of the audio.
    fn decode(&self, decoder: &mut Decoder) -> Result<Vec<Segment>, SphinxError> {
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
/// cepstral mean stays that of the whole (trimming the audio itself changed it, and cost
/// accuracy: fifth session). Dev / held-out, viseme accuracy with a transcript and without, and
/// RTF without (same machine, same hour): everything searched 0.893 / 0.876, 0.825 / 0.757,
/// RTF 0.169 / 0.161; 0.3 s 0.893, 0.825, 0.139; 0.2 s 0.893 / 0.876, 0.825 / 0.758, 0.142 /
/// 0.145; 0.1 s 0.893 / 0.876, 0.825 / 0.758, 0.132 / 0.143; 0.05 s held-out 0.877, 0.758,
/// 0.132. A tenth of a second keeps a margin for a faint first or last sound.
const SEARCHED_SILENCE_SECS: f64 = 0.1;

/// How an alignment to `grammar` of the audio `pcm` is scored outside `decoder`; None when
/// the model cannot be read this way or the decoder cannot take scores
/// ([`Decoder::takes_scores`]), and the decoder then scores the audio itself.
fn grammar_scoring(decoder: &mut Decoder, samples: &[f32], pcm: &[i16], grammar: &str) -> Option<Scoring<'static>> {
    let model = senone_model()?;
    if !decoder.takes_scores() {
        return None;
    }
    let codebooks = match grammar_contexts(grammar) {
        Some(contexts) => model.codebooks_in_contexts(contexts.iter().map(|[b, l, r]| [b.as_str(), l, r])),
        None => model.codebooks_of(grammar.split_whitespace().map(|t| t.trim_end_matches(WORD_END))),
    };
    let features = decoder.features(pcm, model.frame_dims(), true).ok()?;
    let mixture = if codebooks.senones(model) <= WIDE_MAX_SENONES { Mixture::Wide } else { Mixture::Decoder };
    Some(Scoring::new(model, features, codebooks, mixture).searching_sound_of(samples, ALIGN_FRAME_SECS))
}

/// The most senones an alignment scores with [`Mixture::Wide`]; with more, the decoder's own
/// mixture, which costs about a third as much a senone. A sentence's grammar reaches about 300
/// senones, a long file's window of transcript 1,300-1,700. On the 256 s file (the dev set four
/// times over), with a transcript: the wide mixture 0.887 at RTF 0.058, the decoder's 0.887 at
/// 0.039-0.046 (the thirteenth session's build, every senone of the grammar's phones: 0.887 at
/// 0.046-0.052, run alternately).
const WIDE_MAX_SENONES: usize = 1000;

/// The vowels (ARPAbet without stress).
const VOWELS: [&str; 15] = ["AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW"];

/// The longest an L after a vowel and before a consonant or a pause (a dark, vocalised L:
/// "salt", "help", "all.") is left by [`shorten_coda_laterals`]. The aligner's acoustic model
/// gives such an L 70-100 ms (medians on the held-out set), while the lips hold the vowel's
/// shape through most of it and the synthesisers' own timings give it 38 ms (espeak-ng) and
/// 53 ms (festival ked; festival kal's four in the dev set run longer). Viseme accuracy with a
/// transcript, dev / held-out: not shortened 0.880 / 0.854, 30 ms 0.884 / 0.862 (festival kal
/// 0.882), 45 ms 0.884 / 0.861, 50 ms 0.883 / 0.861, 60 ms 0.883 / 0.860, 80 ms 0.883 / 0.858.
/// Without a transcript (45-50 ms): dev 0.771 -> 0.770, held-out 0.666 -> 0.672.
const MAX_CODA_L_SECS: f64 = 0.045;

/// Moves the vowel/L boundary of a vowel + L + non-vowel so that the L lasts at most
/// `max_secs`: the vowel's mouth shape runs on through a dark L, as in the truth data.
fn shorten_coda_laterals(track: &mut [TimedPhone], max_secs: f64) {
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
const GLIDES: [&str; 4] = ["L", "R", "W", "Y"];

/// The fricatives, HH with them.
const FRICATIVES: [&str; 9] = ["F", "V", "TH", "DH", "S", "Z", "SH", "ZH", "HH"];

/// How much later than the aligner a boundary from an approximant into a vowel is put. The
/// aligner ends the approximant where its formant glide into the vowel begins; all five
/// synthetic voices of the dev and held-out sets label the boundary later (median hyp - truth:
/// espeak -12 / -20 / -9 ms for en-us / f3 / m3, festival -2 / -6 ms for kal / ked). Viseme
/// accuracy with a transcript, dev / held-out: not moved 0.884 / 0.861, 5 ms 0.884 / 0.863
/// (every voice holds or gains), 7.5 ms and 10 ms 0.884 / 0.864 (festival kal loses 0.002),
/// 15 ms 0.882 / 0.864. Without a transcript (5 ms): 0.767 -> 0.768 / 0.680 -> 0.681.
const GLIDE_VOWEL_LAG_SECS: f64 = 0.005;

/// How much earlier than the aligner a boundary from a fricative into a vowel is put: the
/// fricative's model runs on into the vowel's voiced onset (median hyp - truth: espeak -0.2 /
/// +4.2 / +4.8 ms for en-us / f3 / m3, festival +5.8 / +10.4 ms for kal / ked). With the glide
/// rule, with a transcript, dev / held-out: not moved 0.884 / 0.863, 2 ms 0.884 / 0.863, 3 ms
/// 0.884 / 0.866, 4 ms 0.884 / 0.866 (espeak en-us 0.885 -> 0.883, every other voice gains
/// 0.001-0.005), 6 ms 0.884 / 0.866; the step between 2 and 3 ms is the scoring's 10 ms frame
/// grid. Without a transcript (4 ms): 0.767 -> 0.769 / 0.681 -> 0.684, every voice gains.
const FRICATIVE_VOWEL_LEAD_SECS: f64 = 0.004;

/// Voiced consonants made with a closure of the mouth or a lip constriction, whose voicing
/// carries on from the vowel before them.
const VOICED_CLOSURES: [&str; 5] = ["B", "D", "G", "JH", "V"];

/// How much earlier than the aligner a boundary from a vowel into one of [`VOICED_CLOSURES`] is
/// put: the vowel's model runs on through the voicing of the closure (median hyp - truth,
/// espeak en-us / f3 / m3, festival kal / ked: into B +13 / +11 / +10 / +22 / +26 ms, into D
/// +8 / +9 / +12 / +12 / +15.5, into V +31 / +11 / +12 / +6.5 / +6; into Z and DH the signs
/// differ, and they are left alone). With a transcript, dev / held-out: not moved 0.887 / 0.871;
/// B D G V 4 ms 0.889 / 0.872, 6 ms 0.889 / 0.872, 8 ms 0.890 / 0.873, 10 ms 0.890 / 0.873,
/// 12 ms 0.890 / 0.873, 15 ms 0.889 / 0.873 (every voice gains at 8-12 ms); B D G alone 8 ms
/// 0.889 / 0.873; with JH 0.891 / 0.873; with Z, ZH, DH and JH 0.890 / 0.873.
const VOWEL_VOICED_CLOSURE_LEAD_SECS: f64 = 0.008;

/// How much later than the aligner a boundary from a vowel into R is put: the aligner starts the
/// R where the vowel's r-colouring begins (median hyp - truth, espeak en-us / f3 / m3, festival
/// kal / ked: -27 / -1 / -11 / -5 / -6 ms). After the voiced-closure rule, with a transcript,
/// dev / held-out: not moved 0.891 / 0.873, 5 ms 0.891 / 0.873, 7.5 ms and 10 ms 0.892 / 0.874,
/// 15 ms 0.892 / 0.873 (festival ked 0.885 -> 0.884 at 7.5-15 ms); with the aspiration rule,
/// 7.5 ms 0.893 / 0.874 (ked 0.884), 10 ms 0.893 / 0.874 (ked holds).
const VOWEL_R_LAG_SECS: f64 = 0.01;

/// The voiceless stops whose aspiration the aligner gives to the vowel after them.
const ASPIRATED_STOPS: [&str; 2] = ["P", "K"];

/// How much later than the aligner a boundary from P or K into a vowel is put: both
/// synthesisers end the stop after its aspiration (median hyp - truth, espeak en-us / f3 / m3,
/// festival kal / ked: P -7 / -4 / -5 / -21 / -12 ms, K -4 / -3 / -1.5 / -22 / -2; T into a vowel
/// is 0 to +8.5 ms on every voice, and is left alone). Dev / held-out, without the R rule: 5 ms
/// 0.891 / 0.874, 10 ms 0.892 / 0.873 (espeak m3 loses 0.001); with it: not moved 0.892 / 0.874,
/// 5 ms 0.893 / 0.874, every voice holding or gaining.
const ASPIRATION_LAG_SECS: f64 = 0.005;

/// The boundary rules above, in order: the kinds of boundary the aligner places early or late
/// on every voice measured.
fn shift_boundaries_by_kind(track: &mut [TimedPhone]) {
    move_boundaries(track, &GLIDES, &VOWELS, GLIDE_VOWEL_LAG_SECS);
    move_boundaries(track, &FRICATIVES, &VOWELS, -FRICATIVE_VOWEL_LEAD_SECS);
    move_boundaries(track, &VOWELS, &VOICED_CLOSURES, -VOWEL_VOICED_CLOSURE_LEAD_SECS);
    move_boundaries(track, &VOWELS, &["R"], VOWEL_R_LAG_SECS);
    move_boundaries(track, &ASPIRATED_STOPS, &VOWELS, ASPIRATION_LAG_SECS);
}

/// Moves every boundary from one of the phones `from` into one of `into` by `shift_secs`: later
/// when positive (by at most half the phone after it), earlier when negative (by at most half
/// the phone before it).
fn move_boundaries(track: &mut [TimedPhone], from: &[&str], into: &[&str], shift_secs: f64) {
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

/// Forced alignment of as much of a transcript (`words`, with their pause marks) as the audio
/// holds: all of it when it fits, else the longest start of it that does (the script was pasted
/// whole, the take holds its first line). Returns the track and how many words it placed; when
/// not even a start fits, the error of the whole transcript.
pub fn align_as_much_in(
    samples: &[f32],
    words: &[(String, bool)],
    slot: usize,
) -> Result<(Vec<TimedPhone>, usize), SphinxError> {
    if words.is_empty() {
        return Ok((recognize_in(samples, Worker::plain(slot))?, 0));
    }
    match align_window_in(samples, words, words.len(), slot) {
        Err(SphinxError::Decode(whole)) => {
            align_window_in(samples, words, 1, slot).map_err(|_| SphinxError::Decode(whole))
        }
        result => result,
    }
}

/// Phones made with a closure of the vocal tract (stops and affricates): the silence of the
/// closure belongs to them.
const CLOSURE_PHONES: [&str; 8] = ["P", "B", "T", "D", "K", "G", "CH", "JH"];

/// The longest silence inside an utterance that [`absorb_short_silences`] gives to its
/// neighbours, unless the transcript's punctuation expects a pause there. Stop closures taken
/// for silence by the aligner ran up to about 0.14 s ("parked truck"), but festival pauses
/// 0.12-0.25 s at phrase breaks that have no punctuation. Viseme accuracy with a transcript on
/// the dev set / the held-out set of scripts/make-heldout-set: nothing absorbed 0.875 / 0.813
/// (before the edge trim of `refine`), 0.08 s 0.877 / 0.820, 0.12 s 0.879 / 0.852, 0.14 s
/// 0.881 / 0.850, 0.16 s 0.881 / 0.849, 0.2 s 0.878 / 0.847: 0.12 s is best on the held-out
/// set.
const MAX_ABSORBED_SILENCE_SECS: f64 = 0.12;

/// The share of quiet 5 ms frames ([`FrameEnergies::quiet_share`]) from which a
/// short silence between two phones that are not stops is a pause, kept as silence. With a
/// transcript, dev / held-out, silence accuracy in brackets: always shared out 0.887 / 0.870
/// (0.982 / 0.974); 0.1-0.9 of the frames at -40 dB 0.887-0.888 / 0.871 (0.983 / 0.977, espeak
/// f3 0.954 -> 0.957-0.964); at -25 to -50 dB the same within 0.001; always kept 0.889 / 0.870
/// (festival ked loses 0.001: weak frication labelled silence).
const MIN_QUIET_PAUSE_SHARE: f64 = 0.5;

/// Gives a short silence inside an utterance (up to `max_secs`) to the phones beside it: the
/// aligner's optional silence between words takes a stop's closure, the faint aspiration of an
/// HH, or a glottal onset, none of which is a pause. A stop before it takes all of it, else a
/// stop or HH after it, else the two neighbours share it, unless the audio there is mostly
/// quiet (`energies`, [`MIN_QUIET_PAUSE_SHARE`]): then it is a real pause and stays.
fn absorb_short_silences(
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

/// The word recogniser (US English language model and CMU dictionary), loaded once per process:
/// loading the model costs more than decoding a line.
fn word_decoder(slot: usize) -> Result<&'static Mutex<Decoder>, SphinxError> {
    loaded_once(&WORD_DECODERS[slot.min(DECODER_SLOTS - 1)], || new_word_decoder(&[]).map_err(|e| e.to_string()))
}

/// A new word recogniser (see [`word_decoder`]), with `extra` options.
fn new_word_decoder(extra: &[(&str, &str)]) -> Result<Decoder, SphinxError> {
    let lm = format!("{MODEL_DIR}/en-us.lm.bin");
    // Made once per process, though both worker slots' recognisers may load at once.
    static DICT: OnceLock<PathBuf> = OnceLock::new();
    let dict = DICT.get_or_init(|| {
        word_dictionary(&cache_dir(), Path::new(&lm), Path::new(&format!("{MODEL_DIR}/cmudict-en-us.dict")))
    });
    let dict = dict.to_string_lossy().into_owned();
    // One forward pass without the flat-lexicon and lattice passes, and a cap on active
    // HMMs per frame: on the dev set 0.755 viseme accuracy at RTF 0.11 (the full search
    // gave 0.751 at RTF 0.23). The language weight is 6 instead of the model's 6.5: the
    // Harvard sentences are unlikely English, and synthetic voices fit the acoustic model
    // less well. Dev / held-out (scripts/make-heldout-set) after the alignment of the
    // recognised words: -lw 5 0.759 / 0.684 (and a third slower), 5.5 0.765 / 0.682,
    // 6 0.767 / 0.680, 6.5 0.769 / 0.672, 8 0.767 / 0.645 (before the dark-L rule).
    let options = [
        ("-lw", "6"),
        ("-lm", &lm),
        ("-dict", &dict),
        ("-remove_silence", "no"),
        ("-samprate", "16000"),
        ("-fwdflat", "no"),
        ("-bestpath", "no"),
        ("-maxhmmpf", "2000"),
    ];
    Decoder::new(&[&options[..], extra].concat())
}

/// The word recogniser's dictionary: the CMU dictionary's entries for the words the language
/// model knows (79,000 of 134,000; the search skips the others anyway, so the words recognised
/// are the same), written once to the cache folder and read from there after. Loading the
/// recogniser takes about a quarter less time with it (a sentence's `dynafex lipsync` without a
/// transcript 0.90-0.97 s -> 0.81-0.82 s, 144 -> 128 MB). Falls back to the whole dictionary when
/// the file cannot be made in `cache`.
fn word_dictionary(cache: &Path, lm: &Path, dict: &Path) -> PathBuf {
    let stamp = |p: &Path| {
        std::fs::metadata(p).ok().map(|m| {
            let secs = m.modified().ok().and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok());
            format!("{}-{}", m.len(), secs.map_or(0, |d| d.as_secs()))
        })
    };
    let (Some(lm_stamp), Some(dict_stamp)) = (stamp(lm), stamp(dict)) else { return dict.to_path_buf() };
    let cached = cache.join(format!("lm-words-{lm_stamp}-{dict_stamp}.dict"));
    if cached.is_file() {
        return cached;
    }
    let made = (|| -> Option<()> {
        let known: std::collections::HashSet<String> =
            super::sphinx::language_model_words(lm).ok()?.into_iter().collect();
        let text = std::fs::read(dict).ok()?;
        let mut out = Vec::with_capacity(text.len() / 2);
        for line in text.split(|b| *b == b'\n') {
            let word = line.split(|b| b.is_ascii_whitespace()).next().unwrap_or_default();
            let base = word.split(|b| *b == b'(').next().unwrap_or_default();
            if std::str::from_utf8(base).is_ok_and(|w| known.contains(w)) {
                out.extend_from_slice(line);
                out.push(b'\n');
            }
        }
        if out.is_empty() {
            return None;
        }
        std::fs::create_dir_all(cached.parent()?).ok()?;
        crate::files::write_atomic(&cached, &out).ok()
    })();
    if made.is_some() { cached } else { dict.to_path_buf() }
}

/// Where derived model files are kept between runs: `$XDG_CACHE_HOME/dynafex`, else
/// `~/.cache/dynafex`, else the temporary folder.
fn cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME").filter(|d| !d.is_empty()) {
        return PathBuf::from(d).join("dynafex");
    }
    match std::env::var_os("HOME").filter(|d| !d.is_empty()) {
        Some(home) => PathBuf::from(home).join(".cache").join("dynafex"),
        None => std::env::temp_dir().join("dynafex-cache"),
    }
}

/// Phone timings without a transcript: the words are recognised first, then their
/// pronunciations aligned as if they were the transcript. When no word is recognised (noise,
/// another language) the allphone search labels the phones directly.
pub fn recognize(samples: &[f32]) -> Result<Vec<TimedPhone>, SphinxError> {
    recognize_in(samples, Worker::plain(0))
}

/// Starts loading, on a background thread, the decoders of worker slot 0 that a lip-sync with
/// (`transcript`) or without a transcript will need, and the model the aligner scores with,
/// unless they are loaded: the load then overlaps reading the audio. Loading them later waits
/// for this load instead of repeating it.
pub fn preload(transcript: bool) {
    if ALIGN_DECODERS[0][0].get().is_some() && (transcript || WORD_DECODERS[0].get().is_some()) {
        return;
    }
    load_in_background(move || {
        if !transcript {
            let _ = word_decoder(0);
        }
        let _ = align_decoder(false, 0);
        let _ = senone_model();
    });
}

/// Runs `load` (decoder loading, whose result lands in the decoder statics) on a thread of its
/// own. Without the thread, the decoders simply load when first used.
fn load_in_background(load: impl FnOnce() + Send + 'static) {
    let _ = std::thread::Builder::new().name("sphinx-load".into()).spawn(load);
}

/// One silence over `duration_secs`.
pub(super) fn silence_track(duration_secs: f64) -> Vec<TimedPhone> {
    vec![TimedPhone { start_secs: 0.0, end_secs: duration_secs, phone: "SIL".into() }]
}

/// [`recognize`] on the decoders of a `worker`.
pub fn recognize_in(samples: &[f32], worker: Worker) -> Result<Vec<TimedPhone>, SphinxError> {
    recognize_with_words_in(samples, worker).map(|(track, _)| track)
}

/// [`recognize_in`], and the words heard, in order: none when the audio is silent or the phone
/// recogniser labelled it (no word was recognised, or their alignment failed).
pub fn recognize_with_words_in(samples: &[f32], worker: Worker) -> Result<(Vec<TimedPhone>, Vec<String>), SphinxError> {
    if super::chunks::is_silent(samples) {
        return Ok((silence_track(samples.len() as f64 / 16_000.0), Vec::new()));
    }
    // The aligner of the recognised words loads on the other core meanwhile.
    let slot = worker.slot.min(DECODER_SLOTS - 1);
    if ALIGN_DECODERS[0][slot].get().is_none() {
        load_in_background(move || {
            let _ = align_decoder(false, slot);
            let _ = senone_model();
        });
    }
    let words = recognize_words_in(samples, worker)?;
    if !words.is_empty()
        && let Ok(track) = align_in(samples, &words.join(" "), worker.slot)
    {
        return Ok((track, words));
    }
    Ok((recognize_phones_in(samples, worker)?, Vec::new()))
}

/// The words spoken in 16 kHz mono `samples` (US English language model), fillers dropped, from
/// the word decoder of a `worker`. The decoder is fed senone scores computed on all cores
/// ([`SenoneModel::write_scores`], adapted to the worker's voice) while it searches; where the
/// model cannot be read that way, it scores the audio itself.
pub fn recognize_words_in(samples: &[f32], worker: Worker) -> Result<Vec<String>, SphinxError> {
    let pcm = to_i16(samples);
    let segments = {
        let decoder = word_decoder(worker.slot)?;
        let model = match worker.voice {
            Some(voice) => voice.model.as_deref(),
            None => senone_model(),
        };
        let mut locked = decoder.lock().unwrap_or_else(|p| p.into_inner());
        match model.filter(|_| locked.takes_scores()) {
            Some(model) => decode_words_from_scores(&mut locked, model, samples, &pcm)?,
            None => {
                drop(locked);
                with_voice(decoder, worker.voice)?.decode(&pcm)?
            }
        }
    };
    Ok(segments
        .iter()
        .map(|s| s.word.split('(').next().unwrap_or("").to_string())
        .filter(|w| !w.is_empty() && !w.starts_with(['<', '[', '+']))
        .collect())
}

/// Decodes `pcm` on the word recogniser `decoder` from the senone scores of `model` (every
/// codebook: the language model can reach every phone), computed on all cores while the
/// decoder searches. Against the decoder scoring the audio itself: the same accuracy on the dev,
/// held-out and blind sets (0.823 / 0.759 / 0.739 both ways), in two thirds of the time (RTF
/// 0.17 -> 0.11 for the whole recognition of the dev set).
fn decode_words_from_scores(
    decoder: &mut Decoder,
    model: &SenoneModel,
    samples: &[f32],
    pcm: &[i16],
) -> Result<Vec<Segment>, SphinxError> {
    let features = decoder.features(pcm, model.frame_dims(), true)?;
    Scoring::new(model, features, model.all_codebooks(), Mixture::Decoder)
        .searching_sound_of(samples, 0.01)
        .decode(decoder)
}

/// Phone recognition with the allphone search and the phonetic language model, on the
/// decoder of a `worker`, loaded once per process and slot.
pub fn recognize_phones_in(samples: &[f32], worker: Worker) -> Result<Vec<TimedPhone>, SphinxError> {
    let decoder = loaded_once(&PHONE_DECODERS[worker.slot.min(DECODER_SLOTS - 1)], || {
        let lm = format!("{MODEL_DIR}/en-us-phone.lm.bin");
        Decoder::new(&[
            ("-allphone", &lm),
            ("-backtrace", "yes"),
            ("-beam", "1e-10"),
            ("-pbeam", "1e-10"),
            ("-lw", "2.0"),
            ("-remove_silence", "no"),
            ("-samprate", "16000"),
        ])
        .map_err(|e| e.to_string())
    })?;
    let segments = with_voice(decoder, worker.voice)?.decode(&to_i16(samples))?;
    Ok(segments_to_track(&segments, samples.len() as f64 / 16_000.0))
}

/// Which decoders a piece of work uses: those of a worker slot (below [`DECODER_SLOTS`]; each
/// worker thread of a lip-sync job has its own), and the voice they are adapted to, if any.
#[derive(Clone, Copy, Debug)]
pub struct Worker<'a> {
    /// The decoder slot.
    pub slot: usize,
    /// The voice adaptation; None for the acoustic model as it is.
    pub voice: Option<&'a Voice>,
}

impl Worker<'static> {
    /// The decoders of `slot`, not adapted.
    pub fn plain(slot: usize) -> Worker<'static> {
        Worker { slot, voice: None }
    }
}

/// The acoustic model's Gaussians, read once per process.
fn model_gaussians() -> Result<&'static Gaussians, SphinxError> {
    static MODEL: OnceLock<Result<Gaussians, String>> = OnceLock::new();
    MODEL
        .get_or_init(|| Gaussians::read(&Path::new(MODEL_DIR).join("en-us")).map_err(|e| e.to_string()))
        .as_ref()
        .map_err(|e| SphinxError::NotInstalled(e.clone()))
}

/// A voice's adaptation of the acoustic model: an MLLR transform of its means and variances,
/// in PocketSphinx's text form, for the recognisers (100 frames a second). The aligners (200
/// frames a second, whose frame differences differ) are not adapted: with a transform of
/// their own, estimated the same way at their rate, recognition scored held-out 0.751 (silence
/// accuracy 0.940) and dev 0.816, without it 0.758 (0.958) and 0.823.
#[derive(Clone)]
pub struct Voice {
    transform: String,
    /// The senone model adapted the same way, for the word recogniser fed scores; None when
    /// the model cannot be read that way.
    model: Option<Arc<SenoneModel>>,
}

impl std::fmt::Debug for Voice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Voice").field("transform", &self.transform).finish_non_exhaustive()
    }
}

/// What a [`Voice`] is estimated from: its audio's features as the recognisers' front end
/// computes them, frames one after another.
#[derive(Clone, Debug, Default)]
pub struct VoiceFeatures {
    frames: Vec<f32>,
}

impl VoiceFeatures {
    /// Adds the features of more audio of the same voice.
    pub fn extend(&mut self, other: &VoiceFeatures) {
        self.frames.extend_from_slice(&other.frames);
    }

    /// The voice, adapted from these features; None when they hold less than
    /// [`MIN_ADAPTATION_SECS`] of audio, or the model's Gaussians cannot be read.
    pub fn voice(&self) -> Option<Voice> {
        if self.frames.is_empty() {
            return None;
        }
        let model = model_gaussians().ok()?;
        let secs = self.frames.len() as f64 / model.frame_dims() as f64 * 0.01;
        if secs < MIN_ADAPTATION_SECS {
            return None;
        }
        let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).min(DECODER_SLOTS);
        let mllr = estimate_mllr(model, &self.frames, ADAPTATION_ROUNDS, ADAPTATION_PRIOR_FRAMES, workers);
        let model = senone_model().and_then(|m| Some(Arc::new(m.adapted(&mllr, &LogMath::new().ok()?))));
        Some(Voice { transform: mllr.to_sphinx_text(), model })
    }
}

/// The least audio a voice is adapted from: below it the transform would fit noise.
pub const MIN_ADAPTATION_SECS: f64 = 0.5;

/// How strongly a transform is pulled towards no change, in frames. Pooled viseme accuracy
/// without a transcript on the held-out set (one sentence a file; unadapted 0.691), one round
/// of the means alone: 30 frames 0.747, 100 0.744, 300 0.743. The variance scales use the same
/// prior: held-out / dev, two rounds, with the means' prior at 100: variances unadapted 0.751
/// / 0.802, prior 30 0.747 / 0.815, 100 0.751 / 0.816, 400 0.753 / 0.809 (these with the
/// aligners adapted too).
const ADAPTATION_PRIOR_FRAMES: f64 = 100.0;

/// Rounds of expectation-maximisation per estimate. Held-out, as above (means only): one round
/// 0.744, two 0.751, three 0.757 but dev 0.802 -> 0.794. The final transform (means and
/// variances, aligners not adapted): two rounds held-out 0.757, dev 0.823; three 0.763, 0.821,
/// for a third more estimating. (With a first recognition pass's
/// phones instead, each frame shared among its phone's Gaussians only: 0.739, at the cost of
/// recognising twice.)
const ADAPTATION_ROUNDS: usize = 2;

/// The features of 16 kHz mono `samples` that a [`Voice`] is estimated from, computed by the
/// front end of `worker`'s word recogniser.
pub fn voice_features(samples: &[f32], worker: Worker) -> Result<VoiceFeatures, SphinxError> {
    let model = model_gaussians()?;
    let decoder = word_decoder(worker.slot)?;
    let frames =
        decoder.lock().unwrap_or_else(|p| p.into_inner()).features(&to_i16(samples), model.frame_dims(), false)?;
    Ok(VoiceFeatures { frames })
}

/// Locks `decoder` and adapts it to `transform` (a voice's, in PocketSphinx's text form), or
/// back to the acoustic model as it is when None.
fn with_voice<'d>(
    decoder: &'d Mutex<Decoder>,
    voice: Option<&Voice>,
) -> Result<std::sync::MutexGuard<'d, Decoder>, SphinxError> {
    let mut guard = decoder.lock().unwrap_or_else(|p| p.into_inner());
    match voice {
        Some(voice) => guard.set_transform(&voice.transform, &cache_dir())?,
        None if guard.transform().is_some() => {
            let identity = Mllr::identity(&model_gaussians()?.stream_dims).to_sphinx_text();
            guard.set_transform(&identity, &cache_dir())?;
        }
        None => {}
    }
    Ok(guard)
}

#[cfg(test)]
mod tests;
