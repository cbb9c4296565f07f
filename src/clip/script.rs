//! The clip script: TOML text <-> `Clip`. Parsing reports syntax and type errors at their
//! line:column (toml's spans) and validation findings at the line:column of the value they name
//! (a path looked up in the spanned document). Writing produces the canonical form; writing a
//! clip that was read from canonical text gives back the identical text.

use super::model::Clip;
use super::validate::{Finding, PathPart, Report, validate};
use crate::diagnostics::SourceError;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// A parsed clip with its lint warnings, located.
#[derive(Clone, Debug)]
pub struct ParsedClip {
    /// The clip.
    pub clip: Clip,
    /// Warnings (the clip is usable).
    pub warnings: Vec<SourceError>,
}

/// Parses and validates a clip script. On failure returns every error found, located.
pub fn parse_clip(text: &str) -> Result<ParsedClip, Vec<SourceError>> {
    let clip: Clip = toml::from_str(text).map_err(|e| {
        let offset = e.span().map_or(0, |s| s.start);
        vec![SourceError::at_offset(text, offset, e.message().trim().to_string())]
    })?;
    let Report { errors, warnings } = validate(&clip);
    if !errors.is_empty() {
        return Err(locate_all(text, &errors));
    }
    Ok(ParsedClip { clip, warnings: locate_all(text, &warnings) })
}

/// Locates findings in the text they came from.
pub fn locate_all(text: &str, findings: &[Finding]) -> Vec<SourceError> {
    let doc = DeTable::parse(text).ok().map(|t| {
        let span = t.span();
        Spanned::new(span, DeValue::Table(t.into_inner()))
    });
    findings
        .iter()
        .map(|f| {
            let offset = doc.as_ref().map_or(0, |d| span_of(d, &f.path));
            SourceError::at_offset(text, offset, format!("{}: {}", f.path_text(), f.message))
        })
        .collect()
}

/// The byte offset of the deepest existing value on `path`.
fn span_of(doc: &Spanned<DeValue<'_>>, path: &[PathPart]) -> usize {
    let mut cur = doc;
    let mut best = cur.span().start;
    for part in path {
        let next = match part {
            PathPart::Key(k) => cur.get_ref().get(k.as_str()),
            PathPart::Index(i) => cur.get_ref().get(*i),
        };
        match next {
            Some(n) => {
                cur = n;
                best = n.span().start;
            }
            None => break,
        }
    }
    best
}

/// Writes the canonical script text of a clip.
pub fn write_clip(clip: &Clip) -> String {
    // Serialising plain data (strings, numbers, tables, arrays) to TOML cannot fail; the fallback
    // keeps this total without a panic path.
    let body = toml::to_string(clip).unwrap_or_else(|e| format!("# could not write clip: {e}\n"));
    // One phoneme segment per line keeps long tracks readable and diffable.
    let body: String = body
        .lines()
        .map(|line| match line.strip_prefix("segments = [[").and_then(|l| l.strip_suffix("]]")) {
            Some(inner) => {
                format!("segments = [\n    [{}],\n]\n", inner.split("], [").collect::<Vec<_>>().join("],\n    ["))
            }
            None => format!("{line}\n"),
        })
        .collect();
    format!(
        "# DynaFeX clip script (format version {}). Times are in seconds unless a key says frames.\n{body}",
        clip.format_version
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str =
        "format_version = 1\nfps = 25\n\n[[episodes]]\nemotion = \"joy\"\nstart_secs = 0.5\nsustain_secs = 1.0\n";

    #[test]
    fn a_minimal_script_parses_and_its_canonical_form_round_trips() {
        let parsed = parse_clip(MINIMAL).unwrap();
        assert_eq!(parsed.clip.episodes.len(), 1);
        let canonical = write_clip(&parsed.clip);
        let again = parse_clip(&canonical).unwrap();
        assert_eq!(again.clip, parsed.clip);
        assert_eq!(write_clip(&again.clip), canonical);
    }

    #[test]
    fn syntax_errors_are_located() {
        let e = parse_clip("format_version = 1\nfps = = 25\n").unwrap_err();
        assert_eq!(e[0].line, 2, "{}", e[0]);
    }

    #[test]
    fn unknown_emotions_are_located_at_the_value() {
        let text = MINIMAL.replace("\"joy\"", "\"hunger\"");
        let e = parse_clip(&text).unwrap_err();
        assert_eq!((e[0].line, e[0].column), (5, 11), "{}", e[0]);
        assert!(e[0].message.contains("unknown emotion"));
    }

    #[test]
    fn validation_errors_are_located_at_the_value() {
        let text = MINIMAL.replace("fps = 25", "fps = 25\nbeta = 1.5");
        let e = parse_clip(&text).unwrap_err();
        assert_eq!((e[0].line, e[0].column), (3, 8), "{}", e[0]);
        assert!(e[0].message.starts_with("beta"));
    }

    #[test]
    fn unknown_keys_are_rejected() {
        let e = parse_clip("format_version = 1\nfps = 25\nbetta = 0.5\n").unwrap_err();
        assert_eq!(e[0].line, 3);
        assert!(e[0].message.contains("betta"), "{}", e[0]);
    }
}
