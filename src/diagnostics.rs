//! Located errors for the text formats (clip scripts, `.fap`, phoneme files): a message with a
//! 1-based line and column, and the file path once the caller knows it. Displays as
//! `path:line:column: message`, the form editors and terminals make clickable.

use std::fmt;
use std::path::{Path, PathBuf};

/// An error at a place in a text file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SourceError {
    /// The file, when known.
    pub path: Option<PathBuf>,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (in characters).
    pub column: usize,
    /// What was wrong and what was expected.
    pub message: String,
}

impl SourceError {
    /// An error at a 1-based line and column.
    pub fn new(line: usize, column: usize, message: impl Into<String>) -> Self {
        SourceError { path: None, line, column, message: message.into() }
    }

    /// An error at a byte offset into `text`.
    pub fn at_offset(text: &str, offset: usize, message: impl Into<String>) -> Self {
        let (line, column) = line_column(text, offset);
        SourceError::new(line, column, message)
    }

    /// The same error, naming its file.
    pub fn with_path(mut self, path: &Path) -> Self {
        self.path = Some(path.to_path_buf());
        self
    }
}

impl fmt::Display for SourceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(path) = &self.path {
            write!(f, "{}:", path.display())?;
        }
        write!(f, "{}:{}: {}", self.line, self.column, self.message)
    }
}

impl std::error::Error for SourceError {}

/// 1-based (line, column) of a byte offset; offsets past the end point just after the last
/// character, and offsets inside a multi-byte character count that character.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or_else(|| {
        let mut o = offset;
        while !text.is_char_boundary(o) {
            o -= 1;
        }
        &text[..o]
    });
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_become_lines_and_columns() {
        let text = "ab\ncd\r\nef";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 4), (2, 2));
        assert_eq!(line_column(text, 7), (3, 1));
        assert_eq!(line_column(text, 100), (3, 3));
    }

    #[test]
    fn display_names_the_file_first() {
        let e = SourceError::new(3, 7, "expected a number").with_path(Path::new("clip.toml"));
        assert_eq!(e.to_string(), "clip.toml:3:7: expected a number");
    }
}
