//! PocketSphinx (Debian's 0.8+5prealpha: `libpocketsphinx.so.3`, `libsphinxbase.so.3`, the
//! `pocketsphinx-en-us` model), loaded at run time behind a small safe wrapper: a `Decoder` built
//! from command-line style options, fed one utterance of 16 kHz mono audio (`AudioDecoder`) or
//! of senone scores (`ScoreDecoder`), giving timed segments.
//! Loading at run time keeps the crate building on machines without it.
#![allow(unsafe_code)] // FFI to PocketSphinx: every unsafe block states what it relies on.

use libloading::Library;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::sync::OnceLock;
use thiserror::Error;

/// Where Debian's package puts the US English model.
pub const MODEL_DIR: &str = "/usr/share/pocketsphinx/model/en-us";

/// Errors of the recogniser.
#[derive(Debug, Error)]
pub enum SphinxError {
    /// The library or model is missing.
    #[error(
        "PocketSphinx is not installed ({0}); install it with: sudo apt-get install libpocketsphinx3 pocketsphinx-en-us"
    )]
    NotInstalled(String),
    /// The options were refused.
    #[error("PocketSphinx refused its configuration: {0}")]
    Config(String),
    /// A grammar or search could not be set.
    #[error("PocketSphinx could not set up the search: {0}")]
    Search(String),
    /// Decoding failed.
    #[error("PocketSphinx failed to decode: {0}")]
    Decode(String),
    /// A transcript was given for audio without sound.
    #[error("the audio holds no sound (nothing louder than -60 dBFS): there is no speech to align the transcript to")]
    NoSound,
}

/// One recognised segment: a word of the search (a phone, in our searches) and its frames
/// (10 ms each, end inclusive).
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// The word.
    pub word: String,
    /// First frame.
    pub start_frame: i32,
    /// Last frame (inclusive).
    pub end_frame: i32,
}

struct Api {
    _sphinxbase: Library,
    _pocketsphinx: Library,
    ps_args: unsafe extern "C" fn() -> *const c_void,
    cmd_ln_parse_r: unsafe extern "C" fn(*mut c_void, *const c_void, i32, *mut *mut c_char, i32) -> *mut c_void,
    cmd_ln_free_r: unsafe extern "C" fn(*mut c_void) -> c_int,
    ps_init: unsafe extern "C" fn(*mut c_void) -> *mut c_void,
    ps_free: unsafe extern "C" fn(*mut c_void) -> c_int,
    ps_set_jsgf_string: unsafe extern "C" fn(*mut c_void, *const c_char, *const c_char) -> c_int,
    ps_set_search: unsafe extern "C" fn(*mut c_void, *const c_char) -> c_int,
    ps_start_utt: unsafe extern "C" fn(*mut c_void) -> c_int,
    ps_start_stream: unsafe extern "C" fn(*mut c_void) -> c_int,
    ps_process_raw: unsafe extern "C" fn(*mut c_void, *const i16, usize, c_int, c_int) -> c_int,
    ps_end_utt: unsafe extern "C" fn(*mut c_void) -> c_int,
    ps_seg_iter: unsafe extern "C" fn(*mut c_void) -> *mut c_void,
    ps_seg_next: unsafe extern "C" fn(*mut c_void) -> *mut c_void,
    ps_seg_word: unsafe extern "C" fn(*mut c_void) -> *const c_char,
    ps_seg_frames: unsafe extern "C" fn(*mut c_void, *mut c_int, *mut c_int),
    logmath_init: unsafe extern "C" fn(f64, c_int, c_int) -> *mut c_void,
    logmath_free: unsafe extern "C" fn(*mut c_void) -> c_int,
    logmath_log: unsafe extern "C" fn(*mut c_void, f64) -> c_int,
    logmath_ln_to_log: unsafe extern "C" fn(*mut c_void, f64) -> c_int,
    logmath_add: unsafe extern "C" fn(*mut c_void, c_int, c_int) -> c_int,
    ngram_model_read: unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *mut c_void) -> *mut c_void,
    ngram_model_get_counts: unsafe extern "C" fn(*mut c_void) -> *const u32,
    ngram_word: unsafe extern "C" fn(*mut c_void, i32) -> *const c_char,
    ngram_model_free: unsafe extern "C" fn(*mut c_void) -> c_int,
    ps_get_fe: unsafe extern "C" fn(*mut c_void) -> *mut c_void,
    ps_get_feat: unsafe extern "C" fn(*mut c_void) -> *mut c_void,
    fe_start_utt: unsafe extern "C" fn(*mut c_void) -> c_int,
    fe_start_stream: unsafe extern "C" fn(*mut c_void),
    fe_process_utt: unsafe extern "C" fn(*mut c_void, *const i16, usize, *mut *mut *mut f32, *mut i32) -> c_int,
    ckd_free_2d: unsafe extern "C" fn(*mut c_void),
    fe_end_utt: unsafe extern "C" fn(*mut c_void, *mut f32, *mut i32) -> c_int,
    fe_get_output_size: unsafe extern "C" fn(*mut c_void) -> c_int,
    feat_array_alloc: unsafe extern "C" fn(*mut c_void, i32) -> *mut *mut *mut f32,
    feat_array_free: unsafe extern "C" fn(*mut *mut *mut f32),
    feat_s2mfc2feat_live:
        unsafe extern "C" fn(*mut c_void, *mut *mut f32, *mut i32, i32, i32, *mut *mut *mut f32) -> i32,
    ps_mllr_read: unsafe extern "C" fn(*const c_char) -> *mut c_void,
    ps_update_mllr: unsafe extern "C" fn(*mut c_void, *mut c_void) -> *mut c_void,
    ps_decode_senscr: unsafe extern "C" fn(*mut c_void, *mut libc::FILE) -> c_int,
}

fn api() -> Result<&'static Api, SphinxError> {
    static API: OnceLock<Result<Api, String>> = OnceLock::new();
    API.get_or_init(|| {
        // SAFETY: loading the libraries runs their constructors only; each symbol is looked up
        // with the signature pocketsphinx.h / cmd_ln.h / err.h declare for it, and the function
        // pointers stay valid because the libraries are kept in the same struct.
        unsafe {
            let sphinxbase = Library::new("libsphinxbase.so.3").map_err(|e| e.to_string())?;
            let pocketsphinx = Library::new("libpocketsphinx.so.3").map_err(|e| e.to_string())?;
            macro_rules! sym {
                ($lib:expr, $name:literal) => {
                    *$lib.get(concat!($name, "\0").as_bytes()).map_err(|e| e.to_string())?
                };
            }
            let err_set_logfp: unsafe extern "C" fn(*mut c_void) -> *mut c_void = sym!(sphinxbase, "err_set_logfp");
            err_set_logfp(std::ptr::null_mut());
            let api = Api {
                ps_args: sym!(pocketsphinx, "ps_args"),
                cmd_ln_parse_r: sym!(sphinxbase, "cmd_ln_parse_r"),
                cmd_ln_free_r: sym!(sphinxbase, "cmd_ln_free_r"),
                ps_init: sym!(pocketsphinx, "ps_init"),
                ps_free: sym!(pocketsphinx, "ps_free"),
                ps_set_jsgf_string: sym!(pocketsphinx, "ps_set_jsgf_string"),
                ps_set_search: sym!(pocketsphinx, "ps_set_search"),
                ps_start_utt: sym!(pocketsphinx, "ps_start_utt"),
                ps_start_stream: sym!(pocketsphinx, "ps_start_stream"),
                ps_process_raw: sym!(pocketsphinx, "ps_process_raw"),
                ps_end_utt: sym!(pocketsphinx, "ps_end_utt"),
                ps_seg_iter: sym!(pocketsphinx, "ps_seg_iter"),
                ps_seg_next: sym!(pocketsphinx, "ps_seg_next"),
                ps_seg_word: sym!(pocketsphinx, "ps_seg_word"),
                ps_seg_frames: sym!(pocketsphinx, "ps_seg_frames"),
                logmath_init: sym!(sphinxbase, "logmath_init"),
                logmath_free: sym!(sphinxbase, "logmath_free"),
                logmath_log: sym!(sphinxbase, "logmath_log"),
                logmath_ln_to_log: sym!(sphinxbase, "logmath_ln_to_log"),
                logmath_add: sym!(sphinxbase, "logmath_add"),
                ngram_model_read: sym!(sphinxbase, "ngram_model_read"),
                ngram_model_get_counts: sym!(sphinxbase, "ngram_model_get_counts"),
                ngram_word: sym!(sphinxbase, "ngram_word"),
                ngram_model_free: sym!(sphinxbase, "ngram_model_free"),
                ps_get_fe: sym!(pocketsphinx, "ps_get_fe"),
                ps_get_feat: sym!(pocketsphinx, "ps_get_feat"),
                fe_start_utt: sym!(sphinxbase, "fe_start_utt"),
                fe_start_stream: sym!(sphinxbase, "fe_start_stream"),
                fe_process_utt: sym!(sphinxbase, "fe_process_utt"),
                ckd_free_2d: sym!(sphinxbase, "ckd_free_2d"),
                fe_end_utt: sym!(sphinxbase, "fe_end_utt"),
                fe_get_output_size: sym!(sphinxbase, "fe_get_output_size"),
                feat_array_alloc: sym!(sphinxbase, "feat_array_alloc"),
                feat_array_free: sym!(sphinxbase, "feat_array_free"),
                feat_s2mfc2feat_live: sym!(sphinxbase, "feat_s2mfc2feat_live"),
                ps_mllr_read: sym!(pocketsphinx, "ps_mllr_read"),
                ps_update_mllr: sym!(pocketsphinx, "ps_update_mllr"),
                ps_decode_senscr: sym!(pocketsphinx, "ps_decode_senscr"),
                _sphinxbase: sphinxbase,
                _pocketsphinx: pocketsphinx,
            };
            Ok(api)
        }
    })
    .as_ref()
    .map_err(|e| SphinxError::NotInstalled(e.clone()))
}

/// Whether the library and the model are present.
pub fn available() -> bool {
    api().is_ok() && std::path::Path::new(MODEL_DIR).join("en-us").is_dir()
}

/// The words of an n-gram language model file (its unigrams, `<s>` and `</s>` included).
pub fn language_model_words(path: &std::path::Path) -> Result<Vec<String>, SphinxError> {
    let api = api()?;
    let path_c = CString::new(path.to_string_lossy().as_bytes()).map_err(|e| SphinxError::Config(e.to_string()))?;
    // SAFETY: logmath_init and ngram_model_read get valid arguments (a NULL config is allowed,
    // 0 is NGRAM_AUTO); the model's word strings are copied before the model and the log table
    // are freed, each exactly once.
    unsafe {
        let lmath = (api.logmath_init)(1.0001, 0, 0);
        if lmath.is_null() {
            return Err(SphinxError::Config("cannot make a log table".into()));
        }
        let model = (api.ngram_model_read)(std::ptr::null_mut(), path_c.as_ptr(), 0, lmath);
        if model.is_null() {
            (api.logmath_free)(lmath);
            return Err(SphinxError::NotInstalled(format!("cannot read the language model {}", path.display())));
        }
        let counts = (api.ngram_model_get_counts)(model);
        let unigrams = if counts.is_null() { 0 } else { *counts };
        let mut words = Vec::with_capacity(unigrams as usize);
        for id in 0..unigrams.min(i32::MAX as u32) as i32 {
            let word = (api.ngram_word)(model, id);
            if !word.is_null() {
                words.push(CStr::from_ptr(word).to_string_lossy().into_owned());
            }
        }
        (api.ngram_model_free)(model);
        (api.logmath_free)(lmath);
        Ok(words)
    }
}

/// The integer log arithmetic of PocketSphinx's acoustic scores, from sphinxbase itself so that
/// scores computed outside the decoder round as the decoder's own do: logarithms in base
/// [`LOG_BASE`], and the 8-bit log-add table of scores shifted by [`SCORE_SHIFT`] bits.
pub struct LogMath {
    api: &'static Api,
    acoustic: *mut c_void,
    shifted: *mut c_void,
}

/// The log base of the acoustic scores (PocketSphinx's default `-logbase`).
pub const LOG_BASE: f64 = 1.0001;

/// How many bits senone scores are shifted down (PocketSphinx's `SENSCR_SHIFT`).
pub const SCORE_SHIFT: u32 = 10;

impl LogMath {
    /// sphinxbase's tables for [`LOG_BASE`], unshifted and shifted.
    pub fn new() -> Result<LogMath, SphinxError> {
        let api = api()?;
        // SAFETY: logmath_init takes plain values and returns an owned table (or NULL), freed
        // once in Drop.
        let (acoustic, shifted) =
            unsafe { ((api.logmath_init)(LOG_BASE, 0, 0), (api.logmath_init)(LOG_BASE, SCORE_SHIFT as c_int, 1)) };
        let math = LogMath { api, acoustic, shifted };
        if acoustic.is_null() || shifted.is_null() {
            return Err(SphinxError::Config("cannot make the log tables".into()));
        }
        Ok(math)
    }

    /// `log(p)` in the acoustic base, as an integer (`logmath_log`).
    pub fn log(&self, p: f64) -> i32 {
        // SAFETY: a live table and a plain value.
        unsafe { (self.api.logmath_log)(self.acoustic, p) }
    }

    /// A natural logarithm in the acoustic base, as an integer (`logmath_ln_to_log`).
    pub fn ln_to_log(&self, ln: f64) -> i32 {
        // SAFETY: a live table and a plain value.
        unsafe { (self.api.logmath_ln_to_log)(self.acoustic, ln) }
    }

    /// The shifted log-add table: entry `d` is what adding a score `d` worse adds to the
    /// better one (`log(1 + base^-d)`, in shifted units), for d below 256.
    pub fn add_table(&self) -> [u8; 256] {
        let mut table = [0u8; 256];
        for (d, entry) in table.iter_mut().enumerate() {
            // SAFETY: a live table and plain values.
            let sum = unsafe { (self.api.logmath_add)(self.shifted, 0, -(d as c_int)) };
            *entry = sum.clamp(0, 255) as u8;
        }
        table
    }
}

impl Drop for LogMath {
    fn drop(&mut self) {
        // SAFETY: each non-null table came from logmath_init and is freed once here.
        unsafe {
            if !self.acoustic.is_null() {
                (self.api.logmath_free)(self.acoustic);
            }
            if !self.shifted.is_null() {
                (self.api.logmath_free)(self.shifted);
            }
        }
    }
}

/// What a [`Decoder`] is fed: 16 kHz audio, scored by its own front end and acoustic model.
#[derive(Debug)]
pub enum Audio {}

/// What a [`Decoder`] is fed: senone scores computed outside it ([`super::scoring`]).
///
/// A decoder fed scores never decodes audio: PocketSphinx 0.8+5prealpha grows its feature
/// buffer for a long utterance of audio but not the table of frame positions that reading
/// scores writes into, so scores read after such an utterance would write past that table (a
/// heap corruption, seen as a crash). Reading scores grows both.
#[derive(Debug)]
pub enum Scores {}

/// A decoder fed audio.
pub type AudioDecoder = Decoder<Audio>;
/// A decoder fed senone scores.
pub type ScoreDecoder = Decoder<Scores>;

/// A configured decoder, fed one kind of input (`Input`: [`Audio`] or [`Scores`]). Used by one
/// thread at a time.
pub struct Decoder<Input> {
    api: &'static Api,
    config: *mut c_void,
    ps: *mut c_void,
    /// The MLLR transform in use (its text), None while the model's own means are.
    transform: Option<String>,
    input: std::marker::PhantomData<Input>,
}

// SAFETY: a decoder is used by one thread at a time (methods take &mut self); PocketSphinx keeps
// no thread-local state in it.
unsafe impl<Input> Send for Decoder<Input> {}

impl<Input> Decoder<Input> {
    /// A decoder from `-name value` options (the model path is added when absent).
    pub fn new(options: &[(&str, &str)]) -> Result<Decoder<Input>, SphinxError> {
        let api = api()?;
        if !std::path::Path::new(MODEL_DIR).join("en-us").is_dir() {
            return Err(SphinxError::NotInstalled(format!("no acoustic model in {MODEL_DIR}")));
        }
        let mut args: Vec<CString> = vec![CString::new("dynafex").map_err(|e| SphinxError::Config(e.to_string()))?];
        let mut add = |k: &str, v: &str| -> Result<(), SphinxError> {
            args.push(CString::new(k).map_err(|e| SphinxError::Config(e.to_string()))?);
            args.push(CString::new(v).map_err(|e| SphinxError::Config(e.to_string()))?);
            Ok(())
        };
        if !options.iter().any(|(k, _)| *k == "-hmm") {
            add("-hmm", &format!("{MODEL_DIR}/en-us"))?;
        }
        for (k, v) in options {
            add(k, v)?;
        }
        let mut argv: Vec<*mut c_char> = args.iter().map(|a| a.as_ptr() as *mut c_char).collect();
        // SAFETY: argv points at NUL-terminated strings that outlive the call (cmd_ln copies
        // them); ps_args returns the static option table.
        let config = unsafe {
            (api.cmd_ln_parse_r)(std::ptr::null_mut(), (api.ps_args)(), argv.len() as i32, argv.as_mut_ptr(), 1)
        };
        if config.is_null() {
            return Err(SphinxError::Config(format!("{options:?}")));
        }
        // SAFETY: config is a valid cmd_ln_t; ps_init takes its own reference.
        let ps = unsafe { (api.ps_init)(config) };
        if ps.is_null() {
            // SAFETY: config came from cmd_ln_parse_r and is freed once.
            unsafe { (api.cmd_ln_free_r)(config) };
            return Err(SphinxError::Config("ps_init failed (missing model files?)".into()));
        }
        Ok(Decoder { api, config, ps, transform: None, input: std::marker::PhantomData })
    }

    /// Adds a JSGF grammar search under `name` and makes it active.
    pub fn set_jsgf(&mut self, name: &str, jsgf: &str) -> Result<(), SphinxError> {
        let name_c = CString::new(name).map_err(|e| SphinxError::Search(e.to_string()))?;
        let jsgf_c = CString::new(jsgf).map_err(|e| SphinxError::Search(e.to_string()))?;
        // SAFETY: self.ps is a live decoder; the strings are NUL-terminated and copied.
        unsafe {
            if (self.api.ps_set_jsgf_string)(self.ps, name_c.as_ptr(), jsgf_c.as_ptr()) != 0 {
                return Err(SphinxError::Search("the grammar was refused".into()));
            }
            if (self.api.ps_set_search)(self.ps, name_c.as_ptr()) != 0 {
                return Err(SphinxError::Search(format!("cannot activate search {name}")));
            }
        }
        Ok(())
    }

    /// The best path's segments of the utterance decoded last.
    fn segments(&mut self) -> Result<Vec<Segment>, SphinxError> {
        let mut out = Vec::new();
        // SAFETY: self.ps is a live decoder; the segment iterator is walked to its end (which
        // frees it), and each word pointer is copied before the next call.
        unsafe {
            let mut seg = (self.api.ps_seg_iter)(self.ps);
            while !seg.is_null() {
                let word = (self.api.ps_seg_word)(seg);
                let word =
                    if word.is_null() { String::new() } else { CStr::from_ptr(word).to_string_lossy().into_owned() };
                let (mut sf, mut ef) = (0, 0);
                (self.api.ps_seg_frames)(seg, &mut sf, &mut ef);
                out.push(Segment { word, start_frame: sf, end_frame: ef });
                seg = (self.api.ps_seg_next)(seg);
            }
        }
        Ok(out)
    }
}

impl Decoder<Audio> {
    /// Decodes 16 kHz mono samples as one utterance and returns the best path's segments.
    pub fn decode(&mut self, samples: &[i16]) -> Result<Vec<Segment>, SphinxError> {
        // SAFETY: self.ps is a live decoder; `samples` is valid for its length during the call.
        unsafe {
            // A new stream: the front end's noise estimate starts afresh instead of carrying
            // over from the utterances decoded before, so that a result does not depend on them.
            if (self.api.ps_start_stream)(self.ps) < 0 || (self.api.ps_start_utt)(self.ps) < 0 {
                return Err(SphinxError::Decode("cannot start the utterance".into()));
            }
            if (self.api.ps_process_raw)(self.ps, samples.as_ptr(), samples.len(), 0, 1) < 0 {
                (self.api.ps_end_utt)(self.ps);
                return Err(SphinxError::Decode("processing the audio failed".into()));
            }
            if (self.api.ps_end_utt)(self.ps) < 0 {
                return Err(SphinxError::Decode("the utterance could not be ended".into()));
            }
        }
        self.segments()
    }
}

impl Decoder<Scores> {
    /// Decodes one utterance from its senone scores (PocketSphinx's senone dump format: a
    /// header, then per frame the active senones and their scores) instead of audio.
    #[cfg(test)]
    pub fn decode_scores(&mut self, senones: usize, dump: &[u8]) -> Result<Vec<Segment>, SphinxError> {
        self.decode_scores_from(senones, |out| out.write_all(dump))
    }

    /// Decodes one utterance from the senone scores `write` writes (PocketSphinx's senone dump
    /// format, every frame holding all `senones` scores) instead of audio, read while they are
    /// written (on a thread of their own): the decoder searches the first frames while the later
    /// ones are computed, and only the last few frames are kept ([`ScoreStream`], which also lets
    /// the phone-loop lookahead read frames again).
    pub fn decode_scores_from(
        &mut self,
        senones: usize,
        write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()> + Send,
    ) -> Result<Vec<Segment>, SphinxError> {
        let failed = |what: &str| SphinxError::Decode(format!("decoding the senone scores failed: {what}"));
        let (send, receive) = std::sync::mpsc::sync_channel::<Vec<u8>>(4);
        let stream = Box::into_raw(Box::new(ScoreStream::new(receive, senones)));
        let ps = self.ps;
        let decode_senscr = self.api.ps_decode_senscr;
        let ((frames, went_too_far), written) = std::thread::scope(|scope| {
            let writer = scope.spawn(move || write(&mut BlockWriter(send)));
            let functions = CookieFunctions {
                read: Some(score_stream_read),
                write: None,
                seek: Some(score_stream_seek),
                close: None,
            };
            // SAFETY: `stream` is a live ScoreStream, used only through the C stream until it is
            // closed and then freed once here; `buffer` outlives the C stream; ps_decode_senscr
            // starts and ends the utterance and only reads the stream. Freeing the ScoreStream
            // drops the channel's receiver, so that a writer still sending stops (BrokenPipe)
            // instead of waiting for ever.
            let mut buffer = vec![0u8; SCORE_BUFFER_BYTES];
            let decoded = unsafe {
                let fh = fopencookie(stream.cast(), c"r".as_ptr(), functions);
                let frames = if fh.is_null() {
                    -1
                } else {
                    let frames = if libc::setvbuf(fh, buffer.as_mut_ptr().cast(), libc::_IOFBF, buffer.len()) == 0 {
                        decode_senscr(ps, fh.cast())
                    } else {
                        -1
                    };
                    libc::fclose(fh);
                    frames
                };
                (frames, Box::from_raw(stream).failed)
            };
            (decoded, writer.join())
        });
        match written {
            Ok(Ok(())) => {}
            // The decoder stopped reading early: its own result says why.
            Ok(Err(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
            Ok(Err(e)) => return Err(failed(&e.to_string())),
            Err(panic) => std::panic::resume_unwind(panic),
        }
        if went_too_far {
            return Err(failed("PocketSphinx went back to a frame no longer kept"));
        }
        if frames < 0 {
            return Err(failed("PocketSphinx could not read them"));
        }
        self.segments()
    }
}

impl<Input> Decoder<Input> {
    /// The features the acoustic model scores, computed by the decoder's own front end from 16 kHz
    /// mono `samples` as one utterance: `dims` values a frame (cepstra after the utterance's mean
    /// is removed, then their first and second differences), frames one after the other.
    /// With `final_frame`, the samples left after the last whole frame make one more frame, as
    /// in the decoder's own front end; without it they are left out.
    pub fn features(&mut self, samples: &[i16], dims: usize, final_frame: bool) -> Result<Vec<f32>, SphinxError> {
        let failed = |what: &str| SphinxError::Decode(format!("computing the features failed: {what}"));
        // SAFETY: self.ps is a live decoder, so its front end and feature computer are valid;
        // fe_process_utt allocates the cepstra (freed once with ckd_free_2d), feat_array_alloc
        // the features (freed once with feat_array_free); both hold their frames contiguously
        // (one block behind the row pointers), `dims` values a frame for the features, which
        // the caller takes from the model's own dimensions; the cepstra are copied out (the
        // front end's output size a frame) before being freed, and fe_end_utt writes at most
        // one frame of that size; the row pointers handed to feat_s2mfc2feat_live point into
        // `cepstra`, which outlives the call.
        unsafe {
            let fe = (self.api.ps_get_fe)(self.ps);
            let fcb = (self.api.ps_get_feat)(self.ps);
            if fe.is_null() || fcb.is_null() {
                return Err(failed("no front end"));
            }
            // A new stream, as in `decode`.
            (self.api.fe_start_stream)(fe);
            if (self.api.fe_start_utt)(fe) < 0 {
                return Err(failed("cannot start"));
            }
            let mut cep: *mut *mut f32 = std::ptr::null_mut();
            let mut n_frames: i32 = 0;
            if (self.api.fe_process_utt)(fe, samples.as_ptr(), samples.len(), &mut cep, &mut n_frames) < 0 {
                if !cep.is_null() {
                    (self.api.ckd_free_2d)(cep.cast());
                }
                return Err(failed("front end"));
            }
            if cep.is_null() || n_frames <= 0 {
                if !cep.is_null() {
                    (self.api.ckd_free_2d)(cep.cast());
                }
                return Ok(Vec::new());
            }
            // The samples left over after the last whole frame make one more frame when the
            // utterance ends (the front end is ended either way).
            let ncep = usize::try_from((self.api.fe_get_output_size)(fe)).unwrap_or(0);
            let mut cepstra: Vec<f32> = std::slice::from_raw_parts(*cep, n_frames as usize * ncep).to_vec();
            (self.api.ckd_free_2d)(cep.cast());
            let mut last = vec![0.0f32; ncep];
            let mut n_last: i32 = 0;
            let ended = ncep > 0 && (self.api.fe_end_utt)(fe, last.as_mut_ptr(), &mut n_last) >= 0;
            if ended && n_last > 0 && final_frame {
                cepstra.extend_from_slice(&last);
            }
            let n_frames = (cepstra.len() / ncep.max(1)) as i32;
            let mut rows: Vec<*mut f32> = cepstra.chunks_exact_mut(ncep.max(1)).map(|r| r.as_mut_ptr()).collect();
            let feat = (self.api.feat_array_alloc)(fcb, n_frames);
            if feat.is_null() {
                return Err(failed("no memory"));
            }
            let mut n_in = n_frames;
            let n_out = (self.api.feat_s2mfc2feat_live)(fcb, rows.as_mut_ptr(), &mut n_in, 1, 1, feat);
            let out = if n_out > 0 {
                std::slice::from_raw_parts(*(*feat), n_out as usize * dims).to_vec()
            } else {
                Vec::new()
            };
            (self.api.feat_array_free)(feat);
            Ok(out)
        }
    }
}

impl Decoder<Audio> {
    /// The MLLR transform in use, as [`Decoder::set_transform`] got it; None while the model's
    /// own means are in use.
    pub fn transform(&self) -> Option<&str> {
        self.transform.as_deref()
    }

    /// Adapts the acoustic model's means with an MLLR transform in PocketSphinx's text form,
    /// replacing the one set before (the decoder reloads the model's means from its files and
    /// transforms them); nothing is done when it is the one in use. PocketSphinx reads a
    /// transform only from a file: it is written to `scratch_dir` for the moment of reading.
    pub fn set_transform(&mut self, text: &str, scratch_dir: &std::path::Path) -> Result<(), SphinxError> {
        if self.transform.as_deref() == Some(text) {
            return Ok(());
        }
        let failed = |e: std::io::Error| SphinxError::Config(format!("cannot write the MLLR transform: {e}"));
        std::fs::create_dir_all(scratch_dir).map_err(failed)?;
        let path = scratch_dir.join(format!("mllr-{}-{:p}.txt", std::process::id(), self.ps));
        std::fs::write(&path, text).map_err(failed)?;
        let path_c = CString::new(path.to_string_lossy().as_bytes()).map_err(|e| SphinxError::Config(e.to_string()));
        // SAFETY: self.ps is a live decoder; ps_update_mllr takes ownership of the transform
        // (it frees the one before), so it is not freed here.
        let set = path_c.and_then(|path_c| unsafe {
            let mllr = (self.api.ps_mllr_read)(path_c.as_ptr());
            if mllr.is_null() {
                return Err(SphinxError::Config("the MLLR transform could not be read".into()));
            }
            if (self.api.ps_update_mllr)(self.ps, mllr).is_null() {
                return Err(SphinxError::Config("the MLLR transform was refused".into()));
            }
            Ok(())
        });
        let _ = std::fs::remove_file(&path);
        set?;
        self.transform = Some(text.to_string());
        Ok(())
    }
}

/// The C stream PocketSphinx reads senone scores from ([`Decoder::decode_scores_from`]): the
/// bytes a writer thread sends, read in order, the last [`KEPT_FRAMES`] frames kept so that a
/// frame can be read again. PocketSphinx's phone-loop lookahead scores frames ahead of the search,
/// which then goes back to each frame: it notes the stream position after reading a frame
/// (`ftell`) and later seeks there (`fseek`) to read that frame again. In 0.8+5prealpha that
/// noted position is the end of the frame, not its start, so a plain file would give the next
/// frame's scores, and the reads after the seek would go on from there. Here every position
/// told is a token for the frame just read, and a seek to a token reads that frame again; the
/// reads after it go on where the frames in order left off.
///
/// A read never goes past the end of the header or of a frame, so the C library's buffer never
/// holds more than the frame being read, and it is empty (what is told is exact) whenever
/// PocketSphinx tells the position, which it does after whole frames. The tokens are multiples
/// of the buffer's size ([`SCORE_BUFFER_BYTES`], a power of two), so that glibc, which rounds a
/// seek down to a multiple of its buffer's size, seeks to them exactly.
struct ScoreStream {
    blocks: std::sync::mpsc::Receiver<Vec<u8>>,
    /// Bytes received and still kept; `kept[0]` is byte `kept_from` of the input.
    kept: Vec<u8>,
    kept_from: u64,
    /// Where the header ends (after `endhdr` and the byte-order mark), once it is known.
    header_bytes: Option<u64>,
    /// The next byte of the input to read in order.
    next: u64,
    /// A frame being read again: its next byte's offset in the input and the bytes left.
    again: Option<(u64, usize)>,
    /// The input offset at the end of what had been read in order when each token was told.
    tokens: std::collections::HashMap<i64, u64>,
    /// The last token told.
    last_token: i64,
    /// Bytes a frame takes (every senone's score and the count before them).
    record: u64,
    /// A seek that could not be answered: the input ends there (PocketSphinx takes a failed
    /// seek for granted and would read on from the wrong place), and the decode fails.
    failed: bool,
}

/// The size of the C library's buffer of a [`ScoreStream`]: a power of two, larger than a
/// frame (10 KB for the US English model).
const SCORE_BUFFER_BYTES: usize = 1 << 16;

/// Frames kept behind the last read, for PocketSphinx to read again: six times what its
/// phone-loop lookahead goes back (`-pl_window`, 5 by default); more only costs memory.
const KEPT_FRAMES: u64 = 32;

impl ScoreStream {
    fn new(blocks: std::sync::mpsc::Receiver<Vec<u8>>, senones: usize) -> ScoreStream {
        ScoreStream {
            blocks,
            kept: Vec::new(),
            kept_from: 0,
            header_bytes: None,
            next: 0,
            again: None,
            tokens: std::collections::HashMap::new(),
            last_token: 0,
            record: 2 + 2 * senones as u64,
            failed: false,
        }
    }

    /// Receives one more block; false at the end of the input.
    fn receive(&mut self) -> bool {
        match self.blocks.recv() {
            Ok(block) => {
                self.kept.extend_from_slice(&block);
                true
            }
            Err(_) => false, // the writer is done
        }
    }

    /// Where the part of the input holding byte `at` ends: the header, or a frame.
    fn part_end(&mut self, at: u64) -> u64 {
        const END: &[u8] = b"endhdr\n";
        while self.header_bytes.is_none() {
            // The header is read before anything is forgotten, so it starts `kept`.
            if let Some(i) = self.kept.windows(END.len()).position(|w| w == END) {
                self.header_bytes = Some((i + END.len() + 4) as u64);
            } else if !self.receive() {
                return u64::MAX; // no header: PocketSphinx refuses the input itself
            }
        }
        let header = self.header_bytes.unwrap_or(0);
        if at < header { header } else { header + ((at - header) / self.record + 1) * self.record }
    }

    /// Reads into `out`: the rest of a frame read again, else the input in order (waiting for
    /// the writer), never past the end of the header or of a frame. Returns the bytes read, 0
    /// at the end of the input.
    fn read(&mut self, out: &mut [u8]) -> usize {
        if self.failed {
            return 0;
        }
        if let Some((from, left)) = self.again {
            let start = from.saturating_sub(self.kept_from) as usize;
            let n = left.min(out.len()).min(self.kept.len().saturating_sub(start));
            out[..n].copy_from_slice(&self.kept[start..start + n]);
            self.again = (left > n && n > 0).then(|| (from + n as u64, left - n));
            return n;
        }
        let end = self.part_end(self.next);
        while self.next >= self.kept_from + self.kept.len() as u64 {
            if !self.receive() {
                return 0;
            }
        }
        let start = (self.next - self.kept_from) as usize;
        let n = out.len().min(self.kept.len() - start).min(end.saturating_sub(self.next) as usize);
        out[..n].copy_from_slice(&self.kept[start..start + n]);
        self.next += n as u64;
        // Forget what lies far enough behind, now and then.
        let keep = KEPT_FRAMES * self.record;
        if self.next - self.kept_from > 2 * keep {
            let forget_to = self.next - keep;
            self.kept.drain(..(forget_to - self.kept_from) as usize);
            self.kept_from = forget_to;
            self.tokens.retain(|_, end| *end >= forget_to);
        }
        n
    }

    /// Seeks: `SEEK_CUR` by 0 tells a new token for what has been read in order; `SEEK_SET` to
    /// a token reads again the frame that ended there. Anything else fails (None).
    fn seek(&mut self, offset: i64, whence: c_int) -> Option<i64> {
        match whence {
            libc::SEEK_CUR if offset == 0 => {
                self.last_token += SCORE_BUFFER_BYTES as i64;
                self.tokens.insert(self.last_token, self.next);
                Some(self.last_token)
            }
            libc::SEEK_SET => {
                let from = self.tokens.get(&offset).and_then(|end| end.checked_sub(self.record));
                let Some(from) = from.filter(|&f| f >= self.kept_from) else {
                    self.failed = true;
                    return None;
                };
                self.again = Some((from, self.record as usize));
                Some(offset)
            }
            _ => {
                self.failed = true;
                None
            }
        }
    }
}

/// glibc's `fopencookie` callbacks (`cookie_io_functions_t`).
#[repr(C)]
struct CookieFunctions {
    read: Option<unsafe extern "C" fn(*mut c_void, *mut c_char, usize) -> isize>,
    write: Option<unsafe extern "C" fn(*mut c_void, *const c_char, usize) -> isize>,
    seek: Option<unsafe extern "C" fn(*mut c_void, *mut i64, c_int) -> c_int>,
    close: Option<unsafe extern "C" fn(*mut c_void) -> c_int>,
}

unsafe extern "C" {
    fn fopencookie(cookie: *mut c_void, mode: *const c_char, functions: CookieFunctions) -> *mut libc::FILE;
}

/// SAFETY (both callbacks): `cookie` is the `ScoreStream` the stream was opened on, alive and
/// used by no one else until `fclose`; `buf` holds `size` bytes; `offset` is valid.
unsafe extern "C" fn score_stream_read(cookie: *mut c_void, buf: *mut c_char, size: usize) -> isize {
    let (stream, out) =
        unsafe { (&mut *cookie.cast::<ScoreStream>(), std::slice::from_raw_parts_mut(buf.cast::<u8>(), size)) };
    stream.read(out) as isize
}

unsafe extern "C" fn score_stream_seek(cookie: *mut c_void, offset: *mut i64, whence: c_int) -> c_int {
    let stream = unsafe { &mut *cookie.cast::<ScoreStream>() };
    match stream.seek(unsafe { *offset }, whence) {
        Some(at) => {
            unsafe { *offset = at };
            0
        }
        None => -1,
    }
}

/// The writer's end of a [`ScoreStream`]: each write goes over as one block; once the stream
/// is closed, writes fail with `BrokenPipe`.
struct BlockWriter(std::sync::mpsc::SyncSender<Vec<u8>>);

impl std::io::Write for BlockWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.send(buf.to_vec()).map_err(|_| std::io::ErrorKind::BrokenPipe)?;
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl<Input> Drop for Decoder<Input> {
    fn drop(&mut self) {
        // SAFETY: ps and config were created in `new` and are freed exactly once here.
        unsafe {
            (self.api.ps_free)(self.ps);
            (self.api.cmd_ln_free_r)(self.config);
        }
    }
}

#[cfg(test)]
mod tests;
