//! Clip files on disk: loading a script and the phoneme file it references (with located
//! errors and a size bound), and saving atomically (write a temporary file beside the target,
//! flush it, rename it over the target) so a crash never leaves a half-written clip.

use super::model::{Clip, PhonemeSegment};
use super::script::{parse_clip, write_clip};
use super::validate::segment_problem;
use crate::diagnostics::SourceError;
use crate::files::{FileError, read_text, write_atomic};
use crate::mpeg4::PhoneAlphabet;
use crate::phonemes::{PhonemeFormat, import_phonemes};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Errors of loading or saving a clip.
#[derive(Debug, Error)]
pub enum ClipError {
    /// The file could not be read or written, or is not a text file of a clip's size.
    #[error(transparent)]
    File(#[from] FileError),
    /// The script or its phoneme file has errors (all of them, located).
    #[error("{}", format_errors(.0))]
    Invalid(Vec<SourceError>),
}

fn format_errors(errors: &[SourceError]) -> String {
    errors.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n")
}

/// A clip read from disk, with its phonemes resolved.
#[derive(Clone, Debug)]
pub struct LoadedClip {
    /// The clip as written in the script.
    pub clip: Clip,
    /// Where it was read from.
    pub path: PathBuf,
    /// The phoneme track: inline segments or the referenced file's.
    pub phonemes: Vec<PhonemeSegment>,
    /// Lint warnings, located.
    pub warnings: Vec<SourceError>,
}

impl LoadedClip {
    /// The folder relative paths in the clip are resolved against.
    pub fn dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new("."))
    }

    /// The audio file, resolved.
    pub fn audio_path(&self) -> Option<PathBuf> {
        self.clip.audio.as_ref().map(|a| self.dir().join(a))
    }
}

/// Loads a clip script and its phoneme file.
pub fn load_clip(path: &Path) -> Result<LoadedClip, ClipError> {
    let text = read_text(path)?;
    let parsed =
        parse_clip(&text).map_err(|errs| ClipError::Invalid(errs.into_iter().map(|e| e.with_path(path)).collect()))?;
    let clip = parsed.clip;
    let phonemes = resolve_phonemes(&clip, path.parent().unwrap_or(Path::new(".")))?;
    let warnings = parsed.warnings.into_iter().map(|w| w.with_path(path)).collect();
    Ok(LoadedClip { clip, path: path.to_path_buf(), phonemes, warnings })
}

/// The clip's phonemes: its inline segments, or those of the phoneme file it names (relative
/// to `dir`, the clip's folder).
pub fn resolve_phonemes(clip: &Clip, dir: &Path) -> Result<Vec<PhonemeSegment>, ClipError> {
    Ok(match &clip.phonemes.file {
        Some(file) => {
            let ppath = dir.join(file);
            let ptext = read_text(&ppath)?;
            let located = |e: SourceError| ClipError::Invalid(vec![e.with_path(&ppath)]);
            match (clip.phonemes.alphabet, PhonemeFormat::from_path(&ppath)) {
                // ARPAbet tracks may come in any format lip-sync tools write (at the clip's fps
                // for Moho frame numbers); espeak and festival symbols in plain TSV.
                (PhoneAlphabet::Arpabet, Some(format)) => import_phonemes(&ptext, format, clip.fps, None)
                    .map_err(located)?
                    .into_iter()
                    .map(|p| PhonemeSegment(p.start_secs, p.end_secs, p.phone))
                    .collect(),
                _ => parse_phoneme_tsv(&ptext, clip.phonemes.alphabet).map_err(located)?,
            }
        }
        None => clip.phonemes.segments.clone(),
    })
}

/// A track's phonemes in ARPAbet (as exports write them): festival's silences become `SIL`,
/// espeak symbols map to their ARPAbet phone (the first, for r-coloured vowels).
pub fn arpabet_phones(alphabet: PhoneAlphabet, segments: &[PhonemeSegment]) -> Vec<crate::phonemes::TimedPhone> {
    segments
        .iter()
        .map(|p| crate::phonemes::TimedPhone {
            start_secs: p.start_secs(),
            end_secs: p.end_secs(),
            phone: arpabet_phone(alphabet, p.phone()),
        })
        .collect()
}

/// One phone of `alphabet` in ARPAbet, as [`arpabet_phones`] writes it.
pub fn arpabet_phone(alphabet: PhoneAlphabet, phone: &str) -> String {
    use crate::mpeg4::viseme::{arpabet_for_espeak, normalize_arpabet};
    match alphabet {
        PhoneAlphabet::Arpabet => normalize_arpabet(phone),
        PhoneAlphabet::Festival => match phone.trim() {
            "pau" | "h#" | "#" | "brth" => "SIL".to_string(),
            "ax" => "AH".to_string(),
            "axr" => "ER".to_string(),
            other => normalize_arpabet(other),
        },
        PhoneAlphabet::Espeak => {
            arpabet_for_espeak(phone).and_then(|v| v.first().map(|s| s.to_string())).unwrap_or_else(|| "SIL".into())
        }
    }
}

/// Parses a plain `start end phone` phoneme file (tabs or spaces, `#` comments).
pub fn parse_phoneme_tsv(text: &str, alphabet: PhoneAlphabet) -> Result<Vec<PhonemeSegment>, SourceError> {
    let mut out: Vec<PhonemeSegment> = Vec::new();
    for row in crate::phonemes::files::tsv_rows(text)? {
        let prev_end = out.last().map_or(f64::NEG_INFINITY, |s| s.1);
        if let Some(msg) = segment_problem(alphabet, row.start_secs, row.end_secs, row.phone, prev_end) {
            return Err(SourceError::new(row.line, 1, msg));
        }
        out.push(PhonemeSegment(row.start_secs, row.end_secs, row.phone.to_string()));
    }
    Ok(out)
}

/// Saves a clip script atomically.
pub fn save_clip(path: &Path, clip: &Clip) -> Result<(), ClipError> {
    Ok(write_atomic(path, write_clip(clip).as_bytes())?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phoneme_files_parse_with_located_errors() {
        let ok = parse_phoneme_tsv("# t\n0.0\t0.1\tSIL\n0.1 0.2 HH\n", PhoneAlphabet::Arpabet).unwrap();
        assert_eq!(ok.len(), 2);
        let e = parse_phoneme_tsv("0.0 0.1 SIL\n0.1 x AA\n", PhoneAlphabet::Arpabet).unwrap_err();
        assert_eq!((e.line, e.column), (2, 5));
        let e = parse_phoneme_tsv("0.0 0.1 SIL\n0.05 0.2 QQ\n", PhoneAlphabet::Arpabet).unwrap_err();
        assert_eq!(e.line, 2);
    }

    #[test]
    fn atomic_save_replaces_the_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("dynafex-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("c.toml");
        save_clip(&p, &Clip::new(25.0)).unwrap();
        save_clip(&p, &Clip::new(30.0)).unwrap();
        let loaded = load_clip(&p).unwrap();
        assert_eq!(loaded.clip.fps, 30.0);
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
