//! Text to speech with exact phoneme timings, through the espeak-ng library loaded at run time
//! (`libespeak-ng.so.1`, Debian's `libespeak-ng1`): samples and `espeakEVENT_PHONEME` events are
//! collected from espeak's synchronous callback; a phoneme starts at its event's audio position
//! and ends at the next event (shared/reference/speech.md measured these to about 10 ms).
//! Loading at run time keeps the crate building where espeak-ng is absent; `say` then reports
//! how to install it.
#![allow(unsafe_code)] // FFI to espeak-ng: every unsafe block states what it relies on.

use libloading::{Library, Symbol};
use std::ffi::{CString, c_char, c_int, c_uint, c_void};
use std::sync::{Mutex, OnceLock};
use thiserror::Error;

/// Errors of speech synthesis.
#[derive(Debug, Error)]
pub enum TtsError {
    /// The library is not installed.
    #[error("espeak-ng is not installed ({0}); install it with: sudo apt-get install espeak-ng")]
    NotInstalled(String),
    /// espeak-ng refused to start.
    #[error("espeak-ng failed to initialise (is its data folder installed? package espeak-ng-data)")]
    InitFailed,
    /// No such voice.
    #[error("espeak-ng has no voice '{0}' (try en-us, en-gb, de, fr ...)")]
    UnknownVoice(String),
    /// The text is empty or has a NUL byte.
    #[error("nothing to say: {0}")]
    BadText(String),
    /// Synthesis returned an error code.
    #[error("espeak-ng synthesis failed with code {0}")]
    SynthFailed(i32),
}

/// Speech synthesised from text.
#[derive(Clone, Debug, PartialEq)]
pub struct Utterance {
    /// Mono 16-bit samples.
    pub samples: Vec<i16>,
    /// Sample rate in Hz.
    pub sample_rate: u32,
    /// (start, end, espeak phoneme symbol), covering the whole audio; pauses are `_`.
    pub phonemes: Vec<(f64, f64, String)>,
}

impl Utterance {
    /// The utterance's phonemes as timed ARPAbet phones. A symbol of two phones (an r-coloured
    /// vowel: `A@` AA R) gives the vowel 60% of its time and the glide the rest, as espeak's own
    /// timings of such vowels run; an r-coloured vowel followed by espeak's linking r ("four
    /// hours" f'o@r 'aU3z) is the vowel alone, the r being the R.
    pub fn arpabet_phones(&self) -> Vec<crate::phonemes::TimedPhone> {
        use crate::mpeg4::viseme::arpabet_for_espeak_lossy;
        let mapped: Vec<Vec<&str>> = self.phonemes.iter().map(|(_, _, sym)| arpabet_for_espeak_lossy(sym)).collect();
        let mut out = Vec::new();
        for (k, (a, b, _)) in self.phonemes.iter().enumerate() {
            let mut phones = mapped[k].clone();
            let linking_r = mapped.get(k + 1).is_some_and(|next| next == &["R"]);
            if linking_r && phones.len() == 2 && phones[1] == "R" {
                phones.truncate(1);
            }
            let ends: Vec<f64> = match phones.len() {
                2 => vec![a + 0.6 * (b - a), *b],
                n => (1..=n).map(|k| a + (b - a) * k as f64 / n as f64).collect(),
            };
            let mut start = *a;
            for (p, end) in phones.iter().zip(ends) {
                out.push(crate::phonemes::TimedPhone { start_secs: start, end_secs: end, phone: p.to_string() });
                start = end;
            }
        }
        out
    }

    /// Its length in seconds.
    pub fn duration_secs(&self) -> f64 {
        self.samples.len() as f64 / f64::from(self.sample_rate.max(1))
    }
}

#[repr(C)]
#[derive(Clone, Copy)]
union EventId {
    number: c_int,
    name: *const c_char,
    string: [c_char; 8],
}

/// espeak_EVENT as speak_lib.h lays it out.
#[repr(C)]
struct Event {
    kind: c_int,
    unique_identifier: c_uint,
    text_position: c_int,
    length: c_int,
    audio_position: c_int,
    sample: c_int,
    user_data: *mut c_void,
    id: EventId,
}

const AUDIO_OUTPUT_SYNCHRONOUS: c_int = 2;
const INITIALIZE_PHONEME_EVENTS: c_int = 0x0001;
const EVENT_LIST_TERMINATED: c_int = 0;
const EVENT_PHONEME: c_int = 7;
const POS_CHARACTER: c_int = 1;
const CHARS_UTF8: c_uint = 1;

type SynthCallback = unsafe extern "C" fn(*mut i16, c_int, *mut Event) -> c_int;

struct Collected {
    samples: Vec<i16>,
    events: Vec<(i32, String)>,
}

unsafe extern "C" fn on_synth(wav: *mut i16, count: c_int, events: *mut Event) -> c_int {
    if events.is_null() {
        return 0;
    }
    // SAFETY: espeak passes an event list terminated by EVENT_LIST_TERMINATED; its user_data is
    // the `Collected` pointer given to espeak_Synth by `synthesize`, alive and exclusively ours
    // for the whole synchronous call (the engine lock is held).
    unsafe {
        let first = &*events;
        let Some(state) = (first.user_data as *mut Collected).as_mut() else {
            return 0;
        };
        if !wav.is_null() && count > 0 {
            state.samples.extend_from_slice(std::slice::from_raw_parts(wav, count as usize));
        }
        let mut e = events;
        while (*e).kind != EVENT_LIST_TERMINATED {
            if (*e).kind == EVENT_PHONEME {
                let bytes: Vec<u8> = (*e).id.string.iter().take_while(|c| **c != 0).map(|c| *c as u8).collect();
                state.events.push(((*e).audio_position, String::from_utf8_lossy(&bytes).into_owned()));
            }
            e = e.add(1);
        }
    }
    0
}

struct Engine {
    lib: Library,
    sample_rate: u32,
}

fn engine() -> Result<&'static Mutex<Engine>, TtsError> {
    static ENGINE: OnceLock<Result<Mutex<Engine>, String>> = OnceLock::new();
    let slot = ENGINE.get_or_init(|| {
        // SAFETY: loading espeak-ng runs its (trivial) library constructors only.
        let lib = unsafe { Library::new("libespeak-ng.so.1") }.map_err(|e| e.to_string())?;
        // SAFETY: the symbol has this C signature in speak_lib.h; synchronous mode with phoneme
        // events and the default data path.
        let rate = unsafe {
            let init: Symbol<unsafe extern "C" fn(c_int, c_int, *const c_char, c_int) -> c_int> =
                lib.get(b"espeak_Initialize\0").map_err(|e| e.to_string())?;
            init(AUDIO_OUTPUT_SYNCHRONOUS, 0, std::ptr::null(), INITIALIZE_PHONEME_EVENTS)
        };
        if rate <= 0 {
            return Err("init".to_string());
        }
        // SAFETY: as above; the callback is a plain extern "C" fn that outlives the library.
        unsafe {
            let set: Symbol<unsafe extern "C" fn(SynthCallback)> =
                lib.get(b"espeak_SetSynthCallback\0").map_err(|e| e.to_string())?;
            set(on_synth);
        }
        Ok(Mutex::new(Engine { lib, sample_rate: rate as u32 }))
    });
    match slot {
        Ok(m) => Ok(m),
        Err(e) if e == "init" => Err(TtsError::InitFailed),
        Err(e) => Err(TtsError::NotInstalled(e.clone())),
    }
}

/// Whether espeak-ng can be loaded on this machine.
pub fn available() -> bool {
    engine().is_ok()
}

/// Speaks `text` with `voice` (espeak-ng voice name, e.g. "en-us"), padding `pad_secs` of
/// silence at both ends.
pub fn synthesize(text: &str, voice: &str, pad_secs: f64) -> Result<Utterance, TtsError> {
    if text.trim().is_empty() {
        return Err(TtsError::BadText("the text is empty".into()));
    }
    let c_text = CString::new(text).map_err(|_| TtsError::BadText("the text contains a NUL byte".into()))?;
    let c_voice = CString::new(voice).map_err(|_| TtsError::UnknownVoice(voice.into()))?;
    let engine = engine()?;
    // A poisoned lock only means another synthesis panicked; espeak's state is still usable.
    let guard = engine.lock().unwrap_or_else(|p| p.into_inner());
    let mut state = Collected { samples: Vec::new(), events: Vec::new() };
    // SAFETY: the symbols have these C signatures in speak_lib.h. espeak_Synth in synchronous
    // mode returns only after every callback ran, so `state` (passed as user_data) outlives its
    // use; the engine mutex keeps other threads out of espeak's global state meanwhile.
    let code = unsafe {
        let set_voice: Symbol<unsafe extern "C" fn(*const c_char) -> c_int> =
            guard.lib.get(b"espeak_SetVoiceByName\0").map_err(|e| TtsError::NotInstalled(e.to_string()))?;
        if set_voice(c_voice.as_ptr()) != 0 {
            return Err(TtsError::UnknownVoice(voice.into()));
        }
        type SynthFn = unsafe extern "C" fn(
            *const c_void,
            usize,
            c_uint,
            c_int,
            c_uint,
            c_uint,
            *mut c_uint,
            *mut c_void,
        ) -> c_int;
        let synth: Symbol<SynthFn> =
            guard.lib.get(b"espeak_Synth\0").map_err(|e| TtsError::NotInstalled(e.to_string()))?;
        let sync: Symbol<unsafe extern "C" fn() -> c_int> =
            guard.lib.get(b"espeak_Synchronize\0").map_err(|e| TtsError::NotInstalled(e.to_string()))?;
        let bytes = c_text.as_bytes_with_nul();
        let code = synth(
            bytes.as_ptr() as *const c_void,
            bytes.len(),
            0,
            POS_CHARACTER,
            0,
            CHARS_UTF8,
            std::ptr::null_mut(),
            &mut state as *mut Collected as *mut c_void,
        );
        sync();
        code
    };
    if code != 0 {
        return Err(TtsError::SynthFailed(code));
    }
    let rate = guard.sample_rate;
    drop(guard);
    let pad = (pad_secs.max(0.0) * rate as f64).round() as usize;
    let mut samples = vec![0i16; pad];
    samples.extend_from_slice(&state.samples);
    samples.extend(std::iter::repeat_n(0i16, pad));
    let total_secs = samples.len() as f64 / rate as f64;
    Ok(Utterance { sample_rate: rate, phonemes: phoneme_track(&state.events, pad_secs.max(0.0), total_secs), samples })
}

/// espeak-ng's pronunciation of each word of `text` as espeak phoneme symbols (no audio is
/// made: `espeak_TextToPhonemes` with a separator between phonemes).
pub fn text_to_phonemes(text: &str, voice: &str) -> Result<Vec<Vec<String>>, TtsError> {
    let c_text = CString::new(text).map_err(|_| TtsError::BadText("the text contains a NUL byte".into()))?;
    let c_voice = CString::new(voice).map_err(|_| TtsError::UnknownVoice(voice.into()))?;
    let engine = engine()?;
    let guard = engine.lock().unwrap_or_else(|p| p.into_inner());
    let mut words = Vec::new();
    // SAFETY: the symbols have these C signatures in speak_lib.h. espeak_TextToPhonemes advances
    // `ptr` through our NUL-terminated copy of the text (to NULL at the end) and returns a
    // pointer to its own buffer, copied before the next call; the engine mutex is held.
    unsafe {
        let set_voice: Symbol<unsafe extern "C" fn(*const c_char) -> c_int> =
            guard.lib.get(b"espeak_SetVoiceByName\0").map_err(|e| TtsError::NotInstalled(e.to_string()))?;
        if set_voice(c_voice.as_ptr()) != 0 {
            return Err(TtsError::UnknownVoice(voice.into()));
        }
        let to_phonemes: Symbol<unsafe extern "C" fn(*mut *const c_void, c_int, c_int) -> *const c_char> =
            guard.lib.get(b"espeak_TextToPhonemes\0").map_err(|e| TtsError::NotInstalled(e.to_string()))?;
        let mut ptr = c_text.as_ptr() as *const c_void;
        let separator = (b'|' as c_int) << 8;
        while !ptr.is_null() {
            let out = to_phonemes(&mut ptr, CHARS_UTF8 as c_int, separator);
            if out.is_null() {
                break;
            }
            let clause = std::ffi::CStr::from_ptr(out).to_string_lossy().into_owned();
            for word in clause.split_whitespace() {
                let phones: Vec<String> = word
                    .split('|')
                    .map(|p| p.trim_start_matches(['\'', ',']).to_string())
                    .filter(|p| !p.is_empty())
                    .collect();
                if !phones.is_empty() {
                    words.push(phones);
                }
            }
        }
    }
    Ok(words)
}

/// Turns (audio position ms, symbol) events into a track covering [0, total): each phoneme runs
/// to the next event; pauses and the padding are `_`.
fn phoneme_track(events: &[(i32, String)], pad_secs: f64, total_secs: f64) -> Vec<(f64, f64, String)> {
    let mut out: Vec<(f64, f64, String)> = Vec::new();
    let mut push = |a: f64, b: f64, s: &str| {
        let s = if s.trim().is_empty() || s.starts_with('_') { "_" } else { s.trim() };
        if b - a < 1e-4 {
            return;
        }
        match out.last_mut() {
            Some(last) if last.2 == "_" && s == "_" => last.1 = b,
            _ => out.push((a, b, s.to_string())),
        }
    };
    let mut start = 0.0;
    let mut symbol = "_".to_string();
    for (ms, sym) in events {
        let t = (pad_secs + *ms as f64 / 1000.0).min(total_secs);
        push(start, t.max(start), &symbol);
        start = t.max(start);
        symbol = sym.clone();
    }
    push(start, total_secs, &symbol);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_become_a_track_covering_the_audio() {
        let events = vec![(0, "h".to_string()), (60, "@".to_string()), (120, "_:".to_string()), (200, "l".to_string())];
        let track = phoneme_track(&events, 0.3, 1.0);
        assert_eq!(track.first().map(|p| (p.0, p.2.as_str())), Some((0.0, "_")));
        assert_eq!(track.last().map(|p| p.1), Some(1.0));
        assert!(track.windows(2).all(|w| (w[0].1 - w[1].0).abs() < 1e-12), "contiguous");
        assert_eq!(track.iter().map(|p| p.2.as_str()).collect::<Vec<_>>(), vec!["_", "h", "@", "_", "l"]);
    }

    #[test]
    fn synthesis_gives_audio_and_timed_phonemes_when_espeak_is_installed() {
        if !available() {
            crate::testing::skip("espeak-ng is not installed");
            return;
        }
        let u = synthesize("Hello there.", "en-us", 0.2).unwrap();
        assert!(u.sample_rate >= 16_000);
        let secs = u.samples.len() as f64 / u.sample_rate as f64;
        assert!((0.8..4.0).contains(&secs), "{secs} s");
        let spoken: Vec<&str> = u.phonemes.iter().map(|p| p.2.as_str()).filter(|p| *p != "_").collect();
        assert!(spoken.len() >= 5, "{spoken:?}");
        assert!(spoken.contains(&"h") && spoken.contains(&"l"), "{spoken:?}");
        // The first phoneme starts after the padding, where the audio gets loud.
        let first = u.phonemes.iter().find(|p| p.2 != "_").unwrap().0;
        assert!((0.2..0.35).contains(&first), "{first}");
        let rms = |a: f64, b: f64| {
            let (i, j) = ((a * u.sample_rate as f64) as usize, (b * u.sample_rate as f64) as usize);
            let s = &u.samples[i..j.min(u.samples.len())];
            (s.iter().map(|x| (*x as f64).powi(2)).sum::<f64>() / s.len().max(1) as f64).sqrt()
        };
        assert!(rms(0.0, 0.18) < 1.0 && rms(first, first + 0.3) > 300.0);
        assert!(matches!(synthesize("hi", "no-such-voice", 0.0), Err(TtsError::UnknownVoice(_))));
        let words = text_to_phonemes("the birch canoe", "en-us").unwrap();
        assert_eq!(words.len(), 3, "{words:?}");
        assert!(words[1].iter().any(|p| p == "b") && words[1].iter().any(|p| p == "tS"), "{words:?}");
        assert!(matches!(synthesize("  ", "en-us", 0.0), Err(TtsError::BadText(_))));
    }
}
