//! The 15 MPEG-4 viseme classes (0 = silence, 1..=14 the visemes of FAP 1) and the maps from
//! phoneme symbols (ARPAbet, espeak-ng, festival) to them. Owns symbol normalisation; the FAP
//! shapes of the visemes belong to `synth::viseme_profiles`.

use std::fmt;
use std::str::FromStr;

/// An MPEG-4 viseme (`viseme_select` value 0..=14).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Viseme {
    /// 0: silence, neutral mouth.
    Sil = 0,
    /// 1: p, b, m (lips pressed).
    PP,
    /// 2: f, v (lower lip under the upper teeth).
    FF,
    /// 3: th, dh (tongue between the teeth).
    TH,
    /// 4: t, d.
    DD,
    /// 5: k, g (and ng, hh in the scoring map).
    KK,
    /// 6: ch, jh, sh (and zh).
    CH,
    /// 7: s, z.
    SS,
    /// 8: n, l.
    NN,
    /// 9: r (and er).
    RR,
    /// 10: open vowel as in "car".
    AA,
    /// 11: mid front vowel as in "bed".
    E,
    /// 12: close front vowel as in "tip".
    IH,
    /// 13: rounded open vowel as in "top".
    OH,
    /// 14: rounded close vowel as in "book".
    OU,
}

/// Number of viseme classes including silence.
pub const VISEME_COUNT: usize = 15;

impl Viseme {
    /// All 15 classes in `viseme_select` order.
    pub const ALL: [Viseme; VISEME_COUNT] = [
        Viseme::Sil,
        Viseme::PP,
        Viseme::FF,
        Viseme::TH,
        Viseme::DD,
        Viseme::KK,
        Viseme::CH,
        Viseme::SS,
        Viseme::NN,
        Viseme::RR,
        Viseme::AA,
        Viseme::E,
        Viseme::IH,
        Viseme::OH,
        Viseme::OU,
    ];

    /// The `viseme_select` number.
    pub fn number(self) -> u8 {
        self as u8
    }

    /// From a `viseme_select` number.
    pub fn from_number(n: u8) -> Option<Viseme> {
        Viseme::ALL.get(n as usize).copied()
    }

    /// The name visage|SDK and the standard's tables use.
    pub fn name(self) -> &'static str {
        ["sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou"][self as usize]
    }
}

impl fmt::Display for Viseme {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The phoneme alphabet of a phoneme track.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PhoneAlphabet {
    /// CMU ARPAbet, upper or lower case, stress digits allowed (`AH0`); `SIL` for silence.
    #[default]
    Arpabet,
    /// espeak-ng's en phoneme mnemonics (`tS`, `@`, `aI`, `A@` ...).
    Espeak,
    /// festival's radio phone set (lower-case ARPAbet, `pau` and `h#` for silence).
    Festival,
}

impl FromStr for PhoneAlphabet {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "arpabet" => Ok(PhoneAlphabet::Arpabet),
            "espeak" | "espeak-ng" => Ok(PhoneAlphabet::Espeak),
            "festival" => Ok(PhoneAlphabet::Festival),
            _ => Err(format!("unknown phoneme alphabet '{s}' (expected arpabet, espeak or festival)")),
        }
    }
}

/// The ARPAbet phones (no stress digits) and their viseme, as in the lip-sync scoring map.
pub static ARPABET: [(&str, Viseme); 40] = [
    ("SIL", Viseme::Sil),
    ("P", Viseme::PP),
    ("B", Viseme::PP),
    ("M", Viseme::PP),
    ("F", Viseme::FF),
    ("V", Viseme::FF),
    ("TH", Viseme::TH),
    ("DH", Viseme::TH),
    ("T", Viseme::DD),
    ("D", Viseme::DD),
    ("K", Viseme::KK),
    ("G", Viseme::KK),
    ("NG", Viseme::KK),
    ("HH", Viseme::KK),
    ("CH", Viseme::CH),
    ("JH", Viseme::CH),
    ("SH", Viseme::CH),
    ("ZH", Viseme::CH),
    ("S", Viseme::SS),
    ("Z", Viseme::SS),
    ("N", Viseme::NN),
    ("L", Viseme::NN),
    ("R", Viseme::RR),
    ("ER", Viseme::RR),
    ("AA", Viseme::AA),
    ("AE", Viseme::AA),
    ("AH", Viseme::AA),
    ("AY", Viseme::AA),
    ("AW", Viseme::AA),
    ("EH", Viseme::E),
    ("EY", Viseme::E),
    ("IH", Viseme::IH),
    ("IY", Viseme::IH),
    ("Y", Viseme::IH),
    ("AO", Viseme::OH),
    ("OW", Viseme::OH),
    ("OY", Viseme::OH),
    ("UH", Viseme::OU),
    ("UW", Viseme::OU),
    ("W", Viseme::OU),
];

/// espeak-ng en symbols to ARPAbet. r-coloured vowels are a vowel plus R (the first phone
/// carries the viseme), as espeak's own IPA spells them (`i@3` ɪɹ, `o@` oːɹ, `aI3` aɪɚ);
/// `i@` and `aI@` are a vowel plus schwa (iə, aɪə), `@L` a schwa and L, `n-` a syllabic N.
pub static ESPEAK_TO_ARPABET: [(&str, &[&str]); 65] = [
    ("_", &["SIL"]),
    ("p", &["P"]),
    ("b", &["B"]),
    ("m", &["M"]),
    ("f", &["F"]),
    ("v", &["V"]),
    ("T", &["TH"]),
    ("D", &["DH"]),
    ("t", &["T"]),
    ("d", &["D"]),
    ("t#", &["T"]),
    ("?", &["T"]),
    ("k", &["K"]),
    ("g", &["G"]),
    ("N", &["NG"]),
    ("h", &["HH"]),
    ("tS", &["CH"]),
    ("dZ", &["JH"]),
    ("S", &["SH"]),
    ("Z", &["ZH"]),
    ("s", &["S"]),
    ("z", &["Z"]),
    ("n", &["N"]),
    ("n-", &["N"]),
    ("m-", &["M"]),
    ("x", &["K"]),
    ("l", &["L"]),
    ("r", &["R"]),
    ("r-", &["R"]),
    ("j", &["Y"]),
    ("w", &["W"]),
    ("a", &["AE"]),
    ("aa", &["AA"]),
    ("A:", &["AA"]),
    ("A", &["AA"]),
    ("A@", &["AA", "R"]),
    ("aI", &["AY"]),
    ("aI3", &["AY", "ER"]),
    ("aI@", &["AY", "AH"]),
    ("aU", &["AW"]),
    ("aU3", &["AW", "ER"]),
    ("@", &["AH"]),
    ("@L", &["AH", "L"]),
    ("@2", &["AH"]),
    ("@5", &["AH"]),
    ("a#", &["AH"]),
    ("V", &["AH"]),
    ("3:", &["ER"]),
    ("3", &["ER"]),
    ("E", &["EH"]),
    ("e@", &["EH", "R"]),
    ("eI", &["EY"]),
    ("i", &["IY"]),
    ("i:", &["IY"]),
    ("I", &["IH"]),
    ("I2", &["IH"]),
    ("i@", &["IY", "AH"]),
    ("i@3", &["IH", "R"]),
    ("0", &["AA"]),
    ("O:", &["AO"]),
    ("O@", &["AO", "R"]),
    ("o@", &["AO", "R"]),
    ("oU", &["OW"]),
    ("OI", &["OY"]),
    ("U@", &["UH", "R"]),
];

/// espeak-ng symbols not in the main table (rare vowels), mapped to ARPAbet.
static ESPEAK_EXTRA: [(&str, &str); 4] = [("u:", "UW"), ("U", "UH"), ("O", "AO"), ("IR", "IH")];

/// Strips stress digits and upper-cases an ARPAbet symbol (`ah0` -> `AH`).
pub fn normalize_arpabet(symbol: &str) -> String {
    symbol.trim().trim_end_matches(|c: char| c.is_ascii_digit()).to_ascii_uppercase()
}

/// The viseme of an ARPAbet phone (any case, stress digits allowed). `SP`, `PAU` and an empty
/// symbol count as silence.
pub fn viseme_for_arpabet(symbol: &str) -> Option<Viseme> {
    let s = normalize_arpabet(symbol);
    if s.is_empty() || s == "SP" || s == "PAU" || s == "SILENCE" {
        return Some(Viseme::Sil);
    }
    ARPABET.iter().find(|(p, _)| *p == s).map(|(_, v)| *v)
}

/// The ARPAbet phones of an espeak-ng symbol (stress marks `'` and `,` are ignored).
pub fn arpabet_for_espeak(symbol: &str) -> Option<Vec<&'static str>> {
    let s = symbol.trim().trim_start_matches(['\'', ',']);
    if s.is_empty() {
        return Some(vec!["SIL"]);
    }
    if let Some((_, phones)) = ESPEAK_TO_ARPABET.iter().find(|(e, _)| *e == s) {
        return Some(phones.to_vec());
    }
    ESPEAK_EXTRA.iter().find(|(e, _)| *e == s).map(|(_, a)| vec![*a])
}

/// ARPAbet for any espeak-ng symbol, never failing: the table first, then the symbol without
/// stress, length and variant marks, then by its first letter (vowels to their nearest ARPAbet
/// vowel, anything else to T, a neutral tongue consonant). espeak emits more symbols than any
/// table lists (language variants, rare vowels), and text to speech must not fail on one.
pub fn arpabet_for_espeak_lossy(symbol: &str) -> Vec<&'static str> {
    if let Some(p) = arpabet_for_espeak(symbol) {
        return p;
    }
    let core: String = symbol
        .trim()
        .trim_start_matches(['\'', ','])
        .trim_end_matches(|c: char| c == ':' || c == '#' || c == '/' || c.is_ascii_digit())
        .to_string();
    if let Some(p) = arpabet_for_espeak(&core) {
        return p;
    }
    let phone = match core.chars().next() {
        None | Some('_') => "SIL",
        Some('a' | 'A') => "AA",
        Some('e' | 'E') => "EH",
        Some('i' | 'I' | 'y' | 'Y') => "IH",
        Some('o' | 'O' | '0') => "AO",
        Some('u' | 'U') => "UH",
        Some('@' | '3' | 'V') => "AH",
        Some(_) => "T",
    };
    vec![phone]
}

/// The viseme of a symbol in any supported alphabet.
pub fn viseme_for(alphabet: PhoneAlphabet, symbol: &str) -> Option<Viseme> {
    match alphabet {
        PhoneAlphabet::Arpabet => viseme_for_arpabet(symbol),
        PhoneAlphabet::Festival => match symbol.trim() {
            "pau" | "h#" | "#" | "brth" => Some(Viseme::Sil),
            // festival's radio set adds ax (schwa) and axr (r-coloured schwa) to ARPAbet.
            "ax" => Some(Viseme::AA),
            "axr" => Some(Viseme::RR),
            other => viseme_for_arpabet(other),
        },
        PhoneAlphabet::Espeak => arpabet_for_espeak(symbol).and_then(|p| p.first().and_then(|a| viseme_for_arpabet(a))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_arpabet_phone_has_a_viseme_and_all_14_visemes_are_reached() {
        let mut seen = [false; VISEME_COUNT];
        for (p, v) in ARPABET {
            assert_eq!(viseme_for_arpabet(p), Some(v));
            seen[v as usize] = true;
        }
        assert!(seen.iter().all(|s| *s));
    }

    #[test]
    fn stress_digits_and_case_are_ignored() {
        assert_eq!(viseme_for_arpabet("ah0"), Some(Viseme::AA));
        assert_eq!(viseme_for_arpabet("UW1"), Some(Viseme::OU));
        assert_eq!(viseme_for_arpabet("QQ"), None);
    }

    #[test]
    fn espeak_and_festival_symbols_map_through_arpabet() {
        assert_eq!(viseme_for(PhoneAlphabet::Espeak, "tS"), Some(Viseme::CH));
        assert_eq!(viseme_for(PhoneAlphabet::Espeak, "'aI"), Some(Viseme::AA));
        assert_eq!(arpabet_for_espeak("A@"), Some(vec!["AA", "R"]));
        assert_eq!(viseme_for(PhoneAlphabet::Festival, "pau"), Some(Viseme::Sil));
        assert_eq!(viseme_for(PhoneAlphabet::Festival, "dh"), Some(Viseme::TH));
        for (_, phones) in ESPEAK_TO_ARPABET {
            for p in phones {
                assert!(viseme_for_arpabet(p).is_some(), "{p}");
            }
        }
    }

    #[test]
    fn unknown_espeak_symbols_still_get_a_phone() {
        assert_eq!(arpabet_for_espeak_lossy("A@"), vec!["AA", "R"]);
        assert_eq!(arpabet_for_espeak_lossy("'i:"), vec!["IY"]);
        assert_eq!(arpabet_for_espeak_lossy("aU@"), vec!["AA"]);
        assert_eq!(arpabet_for_espeak_lossy("l/"), vec!["L"]);
        assert_eq!(arpabet_for_espeak_lossy("q"), vec!["T"]);
        for p in ["a:", "e#", "o@2", "_!", "?"] {
            assert!(arpabet_for_espeak_lossy(p).iter().all(|a| viseme_for_arpabet(a).is_some()), "{p}");
        }
    }

    #[test]
    fn r_coloured_and_syllabic_espeak_symbols_keep_every_sound() {
        // As espeak-ng's en-us IPA spells them: "clear" kl'i@3 (ɪɹ), "source" s'o@s (oːɹ),
        // "fires" f'aI3z (aɪɚ), "hours" 'aU3z (aʊɚ), "assyrian" ...r'i@n (iə), "violets"
        // v'aI@l... (aɪə), "able" 'eIb@L (əl), "button" b'V?n- (n̩).
        let expected: [(&str, &[&str]); 8] = [
            ("i@3", &["IH", "R"]),
            ("o@", &["AO", "R"]),
            ("aI3", &["AY", "ER"]),
            ("aU3", &["AW", "ER"]),
            ("i@", &["IY", "AH"]),
            ("aI@", &["AY", "AH"]),
            ("@L", &["AH", "L"]),
            ("n-", &["N"]),
        ];
        for (symbol, phones) in expected {
            assert_eq!(arpabet_for_espeak_lossy(&format!("'{symbol}")), phones.to_vec(), "{symbol}");
        }
    }

    #[test]
    fn viseme_numbers_round_trip() {
        for v in Viseme::ALL {
            assert_eq!(Viseme::from_number(v.number()), Some(v));
        }
        assert_eq!(Viseme::from_number(15), None);
    }
}
