//! Praat TextGrid files (long and short text forms, as the Montreal Forced Aligner writes them):
//! the tokens of Praat's text format, the phones of one interval tier, and string quoting for
//! the writer.

use super::files::{TimedPhone, arpabet};
use crate::diagnostics::SourceError;

/// Quotes a TextGrid string (a double quote is written twice).
pub(super) fn praat_string(text: &str) -> String {
    format!("\"{}\"", text.replace('"', "\"\""))
}

/// A token of a Praat text file: a number or a string, with its line.
pub(super) enum PraatToken {
    Number(f64),
    Text(String),
}

pub(super) fn praat_tokens(text: &str) -> Result<Vec<(PraatToken, usize, usize)>, SourceError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let chars: Vec<char> = line.chars().collect();
        let mut k = 0;
        while k < chars.len() {
            let c = chars[k];
            if c == '"' {
                let col = k + 1;
                let mut s = String::new();
                k += 1;
                loop {
                    match chars.get(k) {
                        Some('"') if chars.get(k + 1) == Some(&'"') => {
                            s.push('"');
                            k += 2;
                        }
                        Some('"') => {
                            k += 1;
                            break;
                        }
                        Some(ch) => {
                            s.push(*ch);
                            k += 1;
                        }
                        None => {
                            return Err(SourceError::new(
                                n,
                                col,
                                "unterminated string (Praat strings may not span lines here)",
                            ));
                        }
                    }
                }
                out.push((PraatToken::Text(s), n, col));
            } else if c == '[' {
                // Long-form indices such as `item [1]:` are labels, not data.
                while k < chars.len() && chars[k] != ']' {
                    k += 1;
                }
                k += 1;
            } else if c == '!' {
                break; // comment to end of line
            } else if c.is_ascii_digit()
                || ((c == '-' || c == '.') && chars.get(k + 1).is_some_and(|d| d.is_ascii_digit() || *d == '.'))
            {
                let start = k;
                while k < chars.len() && (chars[k].is_ascii_alphanumeric() || matches!(chars[k], '.' | '-' | '+')) {
                    k += 1;
                }
                let tok: String = chars[start..k].iter().collect();
                let v = tok
                    .parse::<f64>()
                    .map_err(|_| SourceError::new(n, start + 1, format!("expected a number, found '{tok}'")))?;
                out.push((PraatToken::Number(v), n, start + 1));
            } else if c == '<' {
                let start = k;
                while k < chars.len() && chars[k] != '>' {
                    k += 1;
                }
                k += 1;
                let tok: String = chars[start..k.min(chars.len())].iter().collect();
                out.push((PraatToken::Text(tok), n, start + 1));
            } else if c.is_alphabetic() || c == '_' {
                // Labels of the long form (`xmin =`, `intervals: size =`, `class =`).
                while k < chars.len() && (chars[k].is_alphanumeric() || matches!(chars[k], '_' | '?')) {
                    k += 1;
                }
            } else {
                k += 1;
            }
        }
    }
    Ok(out)
}

pub(super) fn parse_textgrid(text: &str, tier: Option<&str>) -> Result<(Vec<TimedPhone>, Vec<usize>), SourceError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if !text.contains("TextGrid") {
        return Err(SourceError::new(1, 1, "not a Praat TextGrid (expected 'Object class = \"TextGrid\"')"));
    }
    let tokens = praat_tokens(text)?;
    let mut it = tokens.into_iter().peekable();
    let eof =
        |what: &str| SourceError::new(text.lines().count().max(1), 1, format!("truncated TextGrid: expected {what}"));
    // Header strings: "ooTextFile", "TextGrid".
    let mut strings_seen = 0;
    while let Some((PraatToken::Text(_), _, _)) = it.peek() {
        it.next();
        strings_seen += 1;
        if strings_seen == 2 {
            break;
        }
    }
    let num = |what: &str,
               it: &mut std::iter::Peekable<std::vec::IntoIter<(PraatToken, usize, usize)>>|
     -> Result<(f64, usize), SourceError> {
        match it.next() {
            Some((PraatToken::Number(v), line, _)) => Ok((v, line)),
            Some((PraatToken::Text(s), line, col)) => {
                Err(SourceError::new(line, col, format!("expected {what}, found \"{s}\"")))
            }
            None => Err(eof(what)),
        }
    };
    let _xmin = num("the TextGrid's xmin", &mut it)?;
    let _xmax = num("the TextGrid's xmax", &mut it)?;
    match it.next() {
        Some((PraatToken::Text(t), _, _)) if t == "<exists>" => {}
        Some((_, line, col)) => {
            return Err(SourceError::new(line, col, "expected <exists> (a TextGrid without tiers has no phones)"));
        }
        None => return Err(eof("<exists>")),
    }
    let (tier_count, _) = num("the number of tiers", &mut it)?;
    // The chosen tier's intervals, labels still raw: a fallback tier may be replaced by the
    // "phones" tier found later, and only the tier kept must hold known phones.
    type Raw = Vec<(f64, f64, String, usize)>;
    let mut best: Option<(String, Raw, bool)> = None;
    for _ in 0..(tier_count.max(0.0) as u64).min(10_000) {
        let (class, cline, ccol) = match it.next() {
            Some((PraatToken::Text(s), l, c)) => (s, l, c),
            Some((_, l, c)) => {
                return Err(SourceError::new(l, c, "expected a tier class (\"IntervalTier\" or \"TextTier\")"));
            }
            None => return Err(eof("a tier")),
        };
        let name = match it.next() {
            Some((PraatToken::Text(s), _, _)) => s,
            Some((_, l, c)) => return Err(SourceError::new(l, c, "expected a tier name")),
            None => return Err(eof("a tier name")),
        };
        let _ = num("the tier's xmin", &mut it)?;
        let _ = num("the tier's xmax", &mut it)?;
        let (count, _) = num("the number of intervals", &mut it)?;
        let interval = class == "IntervalTier";
        if !interval && class != "TextTier" {
            return Err(SourceError::new(cline, ccol, format!("unknown tier class \"{class}\"")));
        }
        let mut phones = Vec::new();
        let mut lines = Vec::new();
        for _ in 0..(count.max(0.0) as u64).min(10_000_000) {
            let (a, line) = num("an interval start", &mut it)?;
            let b = if interval { num("an interval end", &mut it)?.0 } else { a };
            let label = match it.next() {
                Some((PraatToken::Text(s), _, _)) => s,
                Some((_, l, c)) => return Err(SourceError::new(l, c, "expected an interval label")),
                None => return Err(eof("an interval label")),
            };
            if interval {
                phones.push((a, b, label, line));
            }
            lines.push(line);
        }
        if !interval {
            continue;
        }
        let wanted = match tier {
            Some(t) => name == t,
            None => matches!(name.to_ascii_lowercase().as_str(), "phones" | "phone" | "phonemes" | "phoneme"),
        };
        let take = wanted || (tier.is_none() && best.is_none());
        if take {
            best = Some((name, phones, wanted));
            if wanted {
                break;
            }
        }
    }
    match best {
        Some((name, raw, _)) => {
            let mut phones = Vec::with_capacity(raw.len());
            let mut lines = Vec::with_capacity(raw.len());
            for (a, b, label, line) in raw {
                let phone = arpabet(&label).ok_or_else(|| {
                    SourceError::new(line, 1, format!("unknown phone \"{label}\" in tier \"{name}\""))
                })?;
                phones.push(TimedPhone::new(a, b, phone));
                lines.push(line);
            }
            Ok((phones, lines))
        }
        None => Err(SourceError::new(
            1,
            1,
            match tier {
                Some(t) => format!("no interval tier named \"{t}\""),
                None => "no interval tier in the TextGrid".to_string(),
            },
        )),
    }
}
