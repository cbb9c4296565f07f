//! Text to phones for alignment: transcripts normalised to words (numbers spelt out, pauses
//! kept), each word's pronunciations from the CMU dictionary, else espeak-ng's letter-to-sound,
//! else a spelling-based guess; the dictionary files PocketSphinx reads, cached.

use super::align::WORD_END;
use super::recognize::cache_dir;
use super::sphinx::{MODEL_DIR, SphinxError};
use crate::mpeg4::viseme::{ARPABET, arpabet_for_espeak_lossy, normalize_arpabet};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The CMU dictionary: word -> its pronunciations, each as the dictionary writes it (ARPAbet
/// with stress digits). The file is read once and kept; entries point into it, so loading is one
/// pass without an allocation per phone (it is 6% of an alignment run otherwise).
pub(super) fn cmudict() -> &'static HashMap<&'static str, Vec<&'static str>> {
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

pub(super) const ONES: [&str; 20] = [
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
pub(super) const TENS: [&str; 10] =
    ["", "", "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety"];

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
pub(super) fn espeak_pronunciations(words: &[String]) -> Option<Vec<Vec<String>>> {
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
pub(super) fn phone_dictionary() -> Result<&'static PathBuf, SphinxError> {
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
pub(super) fn write_cached(cache: &Path, stem: &str, text: &str) -> Result<PathBuf, String> {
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
