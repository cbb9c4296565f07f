//! Files for every layer: text read within a size bound (a file larger than any of its kind is
//! refused before it is read) and writes that are atomic (a temporary file in the same folder,
//! synced, then renamed over the target), so that a crash leaves the old file or the new one.

use crate::diagnostics::SourceError;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Largest clip script or phoneme file read (text formats; anything bigger is not a clip).
pub const MAX_TEXT_BYTES: u64 = 64 * 1024 * 1024;

/// Errors of reading or writing a file.
#[derive(Debug, Error)]
pub enum FileError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is larger than any of its kind.
    #[error("{}: file is {bytes} bytes, more than the {limit}-byte limit for this kind of file", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        bytes: u64,
        /// The limit.
        limit: u64,
    },
    /// The file is not UTF-8 text (located where it stops being text).
    #[error("{0}")]
    NotText(SourceError),
}

impl FileError {
    /// Whether the file itself is at fault (too large, not text), not the system.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, FileError::Io { .. })
    }
}

/// Reads a text file of at most [`MAX_TEXT_BYTES`].
pub fn read_text(path: &Path) -> Result<String, FileError> {
    read_text_bounded(path, MAX_TEXT_BYTES)
}

/// Reads a text file of at most `max_bytes` (meshes are allowed more than scripts).
pub fn read_text_bounded(path: &Path, max_bytes: u64) -> Result<String, FileError> {
    let io = |source| FileError::Io { path: path.to_path_buf(), source };
    let bytes = std::fs::metadata(path).map_err(io)?.len();
    if bytes > max_bytes {
        return Err(FileError::TooLarge { path: path.to_path_buf(), bytes, limit: max_bytes });
    }
    let raw = std::fs::read(path).map_err(io)?;
    String::from_utf8(raw).map_err(|e| {
        let prefix = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let text = String::from_utf8_lossy(prefix);
        FileError::NotText(SourceError::at_offset(&text, text.len(), "the file is not UTF-8 text").with_path(path))
    })
}

/// Writes `contents` to `path` atomically: a temporary file in the same folder, flushed and
/// synced, then renamed over the target.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), FileError> {
    write_atomic_with(path, |w| w.write_all(contents))
}

/// Writes a file atomically by streaming into a buffered temporary file, then renaming it over
/// the target. On any error the temporary file is removed and the target is untouched.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), FileError> {
    let io = |source| FileError::Io { path: path.to_path_buf(), source };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        write(&mut w)?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// Creates a folder and its parents.
pub fn create_dir_all(dir: &Path) -> Result<(), FileError> {
    std::fs::create_dir_all(dir).map_err(|source| FileError::Io { path: dir.to_path_buf(), source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_atomic_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(read_text(&p).unwrap(), "two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_file_too_large_or_not_text_is_refused_as_bad_input() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.txt");
        std::fs::write(&p, b"ok\n\xff").unwrap();
        let e = read_text(&p).unwrap_err();
        assert!(e.is_bad_input() && e.to_string().contains("not UTF-8"), "{e}");
        let e = read_text_bounded(&p, 2).unwrap_err();
        assert!(e.is_bad_input() && e.to_string().contains("more than the 2-byte limit"), "{e}");
        assert!(!read_text(&dir.path().join("none")).unwrap_err().is_bad_input());
    }
}
