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
    let body = inline_keys(&body);
    format!(
        "# DynaFeX clip script (format version {}). Times are in seconds unless a key says frames.\n{body}",
        clip.format_version
    )
}

/// The sections of the curves' keys (`[[layers.curves.keys]]`, `[[layers.weight_keys]]`), one
/// key a line as inline tables: `keys = [\n    { time_secs = 1.0, value = 120.0 },\n]`. Keys
/// are a curve's last field and weight keys come before any curve, so the array sits in its
/// own table.
fn inline_keys(body: &str) -> String {
    let mut out = String::with_capacity(body.len());
    let mut lines = body.lines().peekable();
    while let Some(line) = lines.next() {
        let field = match line {
            "[[layers.curves.keys]]" => "keys",
            "[[layers.weight_keys]]" => "weight_keys",
            "[[articulation.jaw_keys]]" => "jaw_keys",
            "[[articulation.lips_keys]]" => "lips_keys",
            "[[phonemes.strengths]]" => "strengths",
            _ => {
                out.push_str(line);
                out.push('\n');
                continue;
            }
        };
        // In the table it belongs to: no blank line before it.
        if out.ends_with("\n\n") {
            out.pop();
        }
        out.push_str(&format!("{field} = [\n"));
        let mut header = Some(line);
        while let Some(h) = header {
            let mut fields = Vec::new();
            while let Some(l) = lines.peek().filter(|l| !l.is_empty() && !l.starts_with('[')) {
                fields.push(l.to_string());
                lines.next();
            }
            out.push_str(&format!("    {{ {} }},\n", fields.join(", ")));
            // A blank line, then the same header again: the next key of this array.
            header = None;
            if lines.peek() == Some(&"") {
                let mut ahead = lines.clone();
                ahead.next();
                if ahead.peek() == Some(&h) {
                    lines.next();
                    lines.next();
                    header = Some(h);
                }
            }
        }
        out.push_str("]\n");
    }
    out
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

#[cfg(test)]
mod layer_tests {
    use super::*;
    use crate::clip::layers::{Interp, Key, Layer, LayerMode};

    fn with_layers() -> Clip {
        let mut clip = parse_clip("format_version = 1\nfps = 25\nduration_secs = 3.0\n").unwrap().clip;
        let mut hand = Layer::new("hand");
        hand.set_key("raise_l_i_eyebrow", Key::new(1.0, 0.0));
        hand.set_key(
            "raise_l_i_eyebrow",
            Key { interp: Interp::Bezier, right: Some([0.1, 0.0]), ..Key::new(1.2, 120.0) },
        );
        hand.set_key("head_pitch", Key::new(0.5, -3000.0));
        let mut whisper = Layer::new("whisper");
        whisper.mode = LayerMode::Override;
        whisper.weight_keys = vec![Key::new(0.0, 0.5), Key::new(2.0, 1.0)];
        whisper.set_key("open_jaw", Key { interp: Interp::Linear, ..Key::new(0.25, -120.5) });
        clip.layers = vec![hand, whisper];
        clip.articulation.lips = 1.5;
        clip.articulation.jaw_keys = vec![Key::new(0.5, 1.0), Key::new(1.0, 0.4)];
        clip.articulation.lips_keys = vec![Key::new(2.0, 1.2)];
        clip
    }

    #[test]
    fn layers_are_written_a_key_a_line_and_read_back_exactly() {
        let clip = with_layers();
        let text = write_clip(&clip);
        assert!(text.contains("keys = [\n    { time_secs = 1.0, value = 0.0, interp = \"auto\" },\n"), "{text}");
        assert!(text.contains("weight_keys = [\n    { time_secs = 0.0, value = 0.5"), "{text}");
        assert!(text.contains("[articulation]\njaw = 1.0\nlips = 1.5\njaw_keys = [\n"), "{text}");
        assert!(!text.contains("[[layers.curves.keys]]"), "{text}");
        let back = parse_clip(&text).unwrap().clip;
        assert_eq!(back, clip);
        assert_eq!(write_clip(&back), text, "canonical");
    }

    #[test]
    fn bad_layers_are_errors_at_their_line_and_column() {
        let text = write_clip(&with_layers());
        let located = |from: &str, to: &str| {
            let bad = text.replacen(from, to, 1);
            let e = parse_clip(&bad).expect_err(to);
            let line = bad.lines().position(|l| l.contains(to)).unwrap() + 1;
            (e[0].line, line, e[0].message.clone())
        };
        for (from, to, says) in [
            ("\"head_pitch\"", "\"head_pitchh\"", "unknown channel 'head_pitchh'"),
            ("time_secs = 0.5,", "time_secs = 9.5,", "outside the clip"),
            ("value = -3000.0", "value = nan", "finite"),
            ("time_secs = 1.2, value = 120.0", "time_secs = 1.0, value = 120.0", "two keys at 1 s"),
            ("value = 0.5", "value = 1.5", "weight key"),
            ("lips = 1.5", "lips = 4.5", "the lips' share must lie in [0, 3]"),
        ] {
            let (got, want, message) = located(from, to);
            assert_eq!(got, want, "{to}: {message}");
            assert!(message.contains(says), "{to}: {message}");
        }
        let weight = text.replacen("mode = \"override\"", "mode = \"override\"\nweight = 2.0", 1);
        let e = parse_clip(&weight).unwrap_err();
        assert!(e[0].message.contains("weight must lie in [0, 1]"), "{}", e[0]);
    }
}
