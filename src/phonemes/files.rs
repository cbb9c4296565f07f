//! Phoneme timing files: import from Rhubarb Lip Sync (TSV, JSON, XML), Papagayo/Moho switch
//! files (`.dat`, MohoSwitch1), Praat TextGrid (long and short text forms, as the Montreal Forced
//! Aligner writes them), HTK and festival label files (`.lab`) and plain `start end phone` TSV;
//! every format read is also written. Errors say the line and column; the caller adds the path.
//!
//! Phones come out in ARPAbet (upper case, `SIL` for silence). Rhubarb and Moho files carry
//! mouth shapes, not phonemes; each shape becomes a representative phone of its viseme:
//! Rhubarb A M, B T, C EH, D AA, E AO, F UW, G F, H L, X SIL; Preston Blair (Moho) AI AA, E EH,
//! etc T, FV F, L L, MBP M, O AO, rest SIL, U UW, WQ W.

use super::praat::{parse_textgrid, praat_string};
use crate::diagnostics::SourceError;
use crate::mpeg4::viseme::{PhoneAlphabet, Viseme, normalize_arpabet, viseme_for};
use std::fmt::Write as _;

/// The latest a phone may end: as long as the longest audio a clip takes (4 hours). A later
/// time is a broken file, and would size the clip's frames from it.
pub const MAX_TRACK_SECS: f64 = 4.0 * 3600.0;

/// One timed phone.
#[derive(Clone, Debug, PartialEq)]
pub struct TimedPhone {
    /// Start in seconds.
    pub start_secs: f64,
    /// End in seconds.
    pub end_secs: f64,
    /// The phone, ARPAbet upper case, `SIL` for silence.
    pub phone: String,
}

impl TimedPhone {
    /// A phone from `start_secs` to `end_secs`.
    pub fn new(start_secs: f64, end_secs: f64, phone: impl Into<String>) -> Self {
        TimedPhone { start_secs, end_secs, phone: phone.into() }
    }
}

/// The supported formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhonemeFormat {
    /// `start end phone`, tab or space separated.
    Tsv,
    /// Rhubarb's `start<TAB>shape` cues.
    RhubarbTsv,
    /// Rhubarb's JSON (`mouthCues`).
    RhubarbJson,
    /// Rhubarb's XML (`<mouthCue start end>`).
    RhubarbXml,
    /// Our JSON: `{"phonemes": [{"start": s, "end": s, "phone": "AA"}]}`.
    Json,
    /// Papagayo / Moho `MohoSwitch1` frame file.
    MohoDat,
    /// Praat TextGrid, long or short text form.
    TextGrid,
    /// HTK (`start end label`, 100 ns units) or festival (`end colour label` after a `#` line).
    Lab,
}

impl PhonemeFormat {
    /// The format a file name suggests; `None` for unknown extensions. `.tsv`/`.txt` and
    /// `.json` are refined by content in [`import_phonemes`].
    pub fn from_path(path: &std::path::Path) -> Option<PhonemeFormat> {
        let ext = path.extension()?.to_string_lossy().to_ascii_lowercase();
        Some(match ext.as_str() {
            "tsv" | "txt" => PhonemeFormat::Tsv,
            "json" => PhonemeFormat::Json,
            "xml" => PhonemeFormat::RhubarbXml,
            "dat" => PhonemeFormat::MohoDat,
            "textgrid" => PhonemeFormat::TextGrid,
            "lab" => PhonemeFormat::Lab,
            _ => return None,
        })
    }
}

impl PhonemeFormat {
    /// Every format with the name `--format` takes.
    pub const NAMES: [(&'static str, PhonemeFormat); 8] = [
        ("tsv", PhonemeFormat::Tsv),
        ("json", PhonemeFormat::Json),
        ("rhubarb-tsv", PhonemeFormat::RhubarbTsv),
        ("rhubarb-json", PhonemeFormat::RhubarbJson),
        ("rhubarb-xml", PhonemeFormat::RhubarbXml),
        ("moho", PhonemeFormat::MohoDat),
        ("textgrid", PhonemeFormat::TextGrid),
        ("lab", PhonemeFormat::Lab),
    ];

    /// A format by its `--format` name.
    pub fn from_name(name: &str) -> Option<PhonemeFormat> {
        Self::NAMES.iter().find(|(n, _)| n.eq_ignore_ascii_case(name)).map(|(_, f)| *f)
    }
}

/// Rhubarb's mouth shape for an ARPAbet phone (A closed MBP, B clenched consonants and EE, C open
/// EH/AE/AH, D wide AA, E rounded AO/ER, F puckered UW/OW/W, G F/V, H L, X rest); the inverse of
/// [`rhubarb_phone`] on its representatives.
pub fn rhubarb_shape(phone: &str) -> &'static str {
    match phone {
        "SIL" => "X",
        "M" | "B" | "P" => "A",
        "F" | "V" => "G",
        "L" => "H",
        "AA" | "AY" | "AW" => "D",
        "EH" | "AE" | "AH" | "EY" => "C",
        "AO" | "ER" | "OY" => "E",
        "UW" | "UH" | "OW" | "W" => "F",
        _ => "B",
    }
}

/// Rhubarb's cues of a track: (start, shape), a shape repeated by the next phone merged into one
/// cue, a gap between phones given to X, and X at the end.
fn rhubarb_cues(phones: &[TimedPhone]) -> Vec<(f64, f64, &'static str)> {
    let mut cues: Vec<(f64, f64, &'static str)> = Vec::new();
    for p in phones {
        let shape = rhubarb_shape(&p.phone);
        if let Some(&(_, end, _)) = cues.last()
            && p.start_secs > end + 1e-9
        {
            cues.push((end, p.start_secs, "X"));
        }
        match cues.last_mut() {
            Some(last) if last.2 == shape => last.1 = p.end_secs,
            _ => cues.push((p.start_secs, p.end_secs, shape)),
        }
    }
    cues
}

fn rhubarb_phone(shape: &str) -> Option<&'static str> {
    Some(match shape {
        "A" => "M",
        "B" => "T",
        "C" => "EH",
        "D" => "AA",
        "E" => "AO",
        "F" => "UW",
        "G" => "F",
        "H" => "L",
        "X" => "SIL",
        _ => return None,
    })
}

fn moho_phone(shape: &str) -> Option<&'static str> {
    Some(match shape {
        "AI" => "AA",
        "E" => "EH",
        "etc" => "T",
        "FV" => "F",
        "L" => "L",
        "MBP" => "M",
        "O" => "AO",
        "rest" => "SIL",
        "U" => "UW",
        "WQ" => "W",
        _ => return None,
    })
}

/// The Preston Blair (Moho) mouth of a viseme, for export.
pub fn moho_shape(v: Viseme) -> &'static str {
    match v {
        Viseme::Sil => "rest",
        Viseme::PP => "MBP",
        Viseme::FF => "FV",
        Viseme::NN => "L",
        Viseme::AA => "AI",
        Viseme::E | Viseme::IH => "E",
        Viseme::OH => "O",
        Viseme::OU => "U",
        Viseme::RR => "WQ",
        Viseme::TH | Viseme::DD | Viseme::KK | Viseme::CH | Viseme::SS => "etc",
    }
}

/// Normalises a phone of any common spelling to ARPAbet: stress digits dropped, upper case, and
/// the usual silence labels (`sil`, `sp`, `spn`, `pau`, `h#`, empty) to `SIL`.
pub(super) fn arpabet(label: &str) -> Option<String> {
    let t = label.trim();
    if t.is_empty() || matches!(t.to_ascii_lowercase().as_str(), "sil" | "sp" | "spn" | "pau" | "h#" | "#" | "<sil>") {
        return Some("SIL".into());
    }
    let n = normalize_arpabet(t);
    if viseme_for(PhoneAlphabet::Arpabet, &n).is_some() {
        return Some(n);
    }
    // festival's radio phone set adds ax and axr.
    match n.as_str() {
        "AX" => Some("AH".into()),
        "AXR" => Some("ER".into()),
        _ => None,
    }
}

fn col_of(line: &str, token: &str) -> usize {
    line.find(token).map_or(1, |b| line[..b].chars().count() + 1)
}

fn number(line_no: usize, line: &str, token: &str, what: &str) -> Result<f64, SourceError> {
    token
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| SourceError::new(line_no, col_of(line, token), format!("expected {what}, found '{token}'")))
}

fn content_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines().enumerate().map(|(i, l)| (i + 1, l)).filter(|(_, l)| {
        let t = l.trim();
        !t.is_empty() && !t.starts_with('#')
    })
}

/// Checks order and sanity of an imported track; `at` gives the line of each phone.
fn check_track(phones: &[TimedPhone], lines: &[usize]) -> Result<(), SourceError> {
    let mut prev_end = f64::NEG_INFINITY;
    for (p, &line) in phones.iter().zip(lines) {
        if !(p.start_secs.is_finite() && p.end_secs.is_finite()) || p.end_secs > MAX_TRACK_SECS {
            return Err(SourceError::new(
                line,
                1,
                format!(
                    "'{}' ends at {} s: a track runs at most {} hours",
                    p.phone,
                    p.end_secs,
                    MAX_TRACK_SECS / 3600.0
                ),
            ));
        }
        if p.start_secs < 0.0 || p.end_secs < p.start_secs {
            return Err(SourceError::new(
                line,
                1,
                format!(
                    "'{}' has times [{}, {}]: times must be >= 0 and end after start",
                    p.phone, p.start_secs, p.end_secs
                ),
            ));
        }
        if p.start_secs + 1e-6 < prev_end {
            return Err(SourceError::new(
                line,
                1,
                format!("'{}' starts at {} before the previous phone ends at {prev_end}", p.phone, p.start_secs),
            ));
        }
        prev_end = p.end_secs;
    }
    Ok(())
}

/// Turns (start, label) cues into phones that end where the next starts; the last ends at
/// `end` (or lasts `min_last` seconds).
fn cues_to_phones(cues: Vec<(f64, String, usize)>, end: Option<f64>) -> (Vec<TimedPhone>, Vec<usize>) {
    let mut phones = Vec::with_capacity(cues.len());
    let mut lines = Vec::with_capacity(cues.len());
    for (k, (start, phone, line)) in cues.iter().enumerate() {
        let stop = cues.get(k + 1).map(|c| c.0).or(end).unwrap_or(start + 0.1);
        phones.push(TimedPhone::new(*start, stop, phone.clone()));
        lines.push(*line);
    }
    (phones, lines)
}

/// One row of a `start end phone` file, the symbol as written.
#[derive(Clone, Debug, PartialEq)]
pub struct TsvRow<'a> {
    /// 1-based line.
    pub line: usize,
    /// 1-based column of the symbol.
    pub phone_column: usize,
    /// Start in seconds.
    pub start_secs: f64,
    /// End in seconds.
    pub end_secs: f64,
    /// The symbol.
    pub phone: &'a str,
}

/// The rows of a `start end phone` file (tabs or spaces, `#` comments, blank lines skipped);
/// symbols are returned as written, for the caller to check against its alphabet.
pub fn tsv_rows(text: &str) -> Result<Vec<TsvRow<'_>>, SourceError> {
    let mut rows = Vec::new();
    for (n, raw) in content_lines(text) {
        // A comment starts at a '#' that begins a field (espeak symbols such as "t#" contain one).
        let cut = raw.char_indices().find(|&(i, c)| c == '#' && (i == 0 || raw[..i].ends_with(char::is_whitespace)));
        let line = cut.map_or(raw, |(i, _)| &raw[..i]);
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() != 3 {
            return Err(SourceError::new(n, 1, format!("expected 'start end phone', found {} fields", f.len())));
        }
        let start_secs = number(n, line, f[0], "a start time in seconds")?;
        let end_secs = number(n, line, f[1], "an end time in seconds")?;
        rows.push(TsvRow { line: n, phone_column: col_of(line, f[2]), start_secs, end_secs, phone: f[2] });
    }
    Ok(rows)
}

fn parse_tsv(text: &str) -> Result<(Vec<TimedPhone>, Vec<usize>), SourceError> {
    let mut phones = Vec::new();
    let mut lines = Vec::new();
    for row in tsv_rows(text)? {
        let phone = arpabet(row.phone)
            .ok_or_else(|| SourceError::new(row.line, row.phone_column, format!("unknown phone '{}'", row.phone)))?;
        phones.push(TimedPhone::new(row.start_secs, row.end_secs, phone));
        lines.push(row.line);
    }
    Ok((phones, lines))
}

fn parse_rhubarb_tsv(text: &str) -> Result<(Vec<TimedPhone>, Vec<usize>), SourceError> {
    let mut cues = Vec::new();
    for (n, line) in content_lines(text) {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() != 2 {
            return Err(SourceError::new(n, 1, format!("expected 'start shape', found {} fields", f.len())));
        }
        let start = number(n, line, f[0], "a cue time in seconds")?;
        let phone = rhubarb_phone(f[1]).ok_or_else(|| {
            SourceError::new(
                n,
                col_of(line, f[1]),
                format!("unknown Rhubarb mouth shape '{}' (expected A-H or X)", f[1]),
            )
        })?;
        cues.push((start, phone.to_string(), n));
    }
    // Rhubarb ends with an X cue at the end of the audio; it gets a short tail.
    Ok(cues_to_phones(cues, None))
}

fn json_error(text: &str, e: &serde_json::Error) -> SourceError {
    let _ = text;
    SourceError::new(e.line().max(1), e.column().max(1), e.to_string())
}

fn parse_json(text: &str) -> Result<(Vec<TimedPhone>, Vec<usize>), SourceError> {
    #[derive(serde::Deserialize)]
    struct Cue {
        start: f64,
        end: f64,
        value: String,
    }
    #[derive(serde::Deserialize)]
    struct Phone {
        start: f64,
        end: f64,
        phone: String,
    }
    #[derive(serde::Deserialize)]
    #[serde(untagged)]
    enum Doc {
        Rhubarb {
            #[serde(rename = "mouthCues")]
            mouth_cues: Vec<Cue>,
        },
        Ours {
            phonemes: Vec<Phone>,
        },
    }
    let doc: Doc = serde_json::from_str(text).map_err(|e| json_error(text, &e))?;
    let mut phones = Vec::new();
    match doc {
        Doc::Rhubarb { mouth_cues } => {
            for c in mouth_cues {
                let p = rhubarb_phone(&c.value).ok_or_else(|| {
                    SourceError::new(1, 1, format!("unknown Rhubarb mouth shape '{}' (expected A-H or X)", c.value))
                })?;
                phones.push(TimedPhone::new(c.start, c.end, p));
            }
        }
        Doc::Ours { phonemes } => {
            for p in phonemes {
                let phone =
                    arpabet(&p.phone).ok_or_else(|| SourceError::new(1, 1, format!("unknown phone '{}'", p.phone)))?;
                phones.push(TimedPhone::new(p.start, p.end, phone));
            }
        }
    }
    let lines = vec![1; phones.len()];
    Ok((phones, lines))
}

fn parse_rhubarb_xml(text: &str) -> Result<(Vec<TimedPhone>, Vec<usize>), SourceError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let pos = e.pos();
        SourceError::new(pos.row as usize, pos.col as usize, e.to_string())
    })?;
    let mut phones = Vec::new();
    let mut lines = Vec::new();
    let mut seen_cues = false;
    for node in doc.descendants().filter(|n| n.has_tag_name("mouthCue")) {
        seen_cues = true;
        let pos = doc.text_pos_at(node.range().start);
        let (line, col) = (pos.row as usize, pos.col as usize);
        let attr = |name: &str| -> Result<f64, SourceError> {
            let v = node
                .attribute(name)
                .ok_or_else(|| SourceError::new(line, col, format!("<mouthCue> needs a '{name}' attribute")))?;
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| SourceError::new(line, col, format!("'{name}' must be a time in seconds, found '{v}'")))
        };
        let shape = node.text().unwrap_or("").trim();
        let phone = rhubarb_phone(shape).ok_or_else(|| {
            SourceError::new(line, col, format!("unknown Rhubarb mouth shape '{shape}' (expected A-H or X)"))
        })?;
        phones.push(TimedPhone::new(attr("start")?, attr("end")?, phone));
        lines.push(line);
    }
    if !seen_cues {
        return Err(SourceError::new(1, 1, "no <mouthCue> elements: not a Rhubarb XML file"));
    }
    Ok((phones, lines))
}

fn parse_moho(text: &str, fps: f64) -> Result<(Vec<TimedPhone>, Vec<usize>), SourceError> {
    let mut lines_iter = content_lines(text);
    match lines_iter.next() {
        Some((_, l)) if l.trim() == "MohoSwitch1" => {}
        Some((n, _)) => return Err(SourceError::new(n, 1, "a Moho switch file starts with 'MohoSwitch1'")),
        None => return Err(SourceError::new(1, 1, "empty file: expected 'MohoSwitch1'")),
    }
    let mut cues = Vec::new();
    for (n, line) in lines_iter {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() != 2 {
            return Err(SourceError::new(n, 1, format!("expected 'frame mouth', found {} fields", f.len())));
        }
        let frame: u64 = f[0].parse().map_err(|_| {
            SourceError::new(n, col_of(line, f[0]), format!("expected a frame number, found '{}'", f[0]))
        })?;
        let phone = moho_phone(f[1]).ok_or_else(|| {
            SourceError::new(
                n,
                col_of(line, f[1]),
                format!("unknown mouth '{}' (expected AI E etc FV L MBP O rest U WQ)", f[1]),
            )
        })?;
        // Moho frames count from 1.
        cues.push((frame.saturating_sub(1) as f64 / fps, phone.to_string(), n));
    }
    let last = cues.last().map(|c| c.0 + 1.0 / fps);
    Ok(cues_to_phones(cues, last))
}

fn parse_lab(text: &str) -> Result<(Vec<TimedPhone>, Vec<usize>), SourceError> {
    let festival = text.lines().any(|l| l.trim() == "#");
    let mut phones = Vec::new();
    let mut lines = Vec::new();
    if festival {
        let mut prev_end = 0.0;
        let mut in_body = false;
        for (i, line) in text.lines().enumerate() {
            let n = i + 1;
            if !in_body {
                in_body = line.trim() == "#";
                continue;
            }
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.is_empty() {
                continue;
            }
            if f.len() < 3 {
                return Err(SourceError::new(n, 1, format!("expected 'end colour label', found {} fields", f.len())));
            }
            let end = number(n, line, f[0], "an end time in seconds")?;
            let phone = arpabet(f[2])
                .ok_or_else(|| SourceError::new(n, col_of(line, f[2]), format!("unknown phone '{}'", f[2])))?;
            phones.push(TimedPhone::new(prev_end, end, phone));
            lines.push(n);
            prev_end = end;
        }
    } else {
        for (n, line) in content_lines(text) {
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.len() < 3 {
                return Err(SourceError::new(
                    n,
                    1,
                    format!("expected 'start end label' (HTK, 100 ns units), found {} fields", f.len()),
                ));
            }
            // HTK times are integers in 100 ns; decimals mean seconds (as some tools write).
            let divisor = if f[0].contains('.') || f[1].contains('.') { 1.0 } else { 1e7 };
            let start = number(n, line, f[0], "a start time")? / divisor;
            let end = number(n, line, f[1], "an end time")? / divisor;
            let phone = arpabet(f[2])
                .ok_or_else(|| SourceError::new(n, col_of(line, f[2]), format!("unknown phone '{}'", f[2])))?;
            phones.push(TimedPhone::new(start, end, phone));
            lines.push(n);
        }
    }
    Ok((phones, lines))
}

/// Reads a phoneme file. `fps` is the frame rate of Moho frame numbers (Papagayo's default is
/// 24); `tier` picks a TextGrid tier by name (default: "phones", else the first interval tier).
/// Adjacent phones with a gap get no filler; `SIL` is what the file says it is.
pub fn import_phonemes(
    text: &str,
    format: PhonemeFormat,
    fps: f64,
    tier: Option<&str>,
) -> Result<Vec<TimedPhone>, SourceError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let format = match format {
        // Two columns (time, shape) is Rhubarb's TSV; three is a phone list.
        PhonemeFormat::Tsv => match content_lines(text).next() {
            Some((_, l)) if l.split_whitespace().count() == 2 => PhonemeFormat::RhubarbTsv,
            _ => PhonemeFormat::Tsv,
        },
        other => other,
    };
    let (phones, lines) = match format {
        PhonemeFormat::Tsv => parse_tsv(text)?,
        PhonemeFormat::RhubarbTsv => parse_rhubarb_tsv(text)?,
        PhonemeFormat::RhubarbJson | PhonemeFormat::Json => parse_json(text)?,
        PhonemeFormat::RhubarbXml => parse_rhubarb_xml(text)?,
        PhonemeFormat::MohoDat => {
            if !(fps.is_finite() && fps > 0.0) {
                return Err(SourceError::new(1, 1, format!("a frame rate is needed to read Moho frames, got {fps}")));
            }
            parse_moho(text, fps)?
        }
        PhonemeFormat::TextGrid => parse_textgrid(text, tier)?,
        PhonemeFormat::Lab => parse_lab(text)?,
    };
    check_track(&phones, &lines)?;
    Ok(phones)
}

/// Seconds rounded to the millisecond, as the TSV writes them (`0.317`, not `0.31658999999`).
fn to_millis(secs: f64) -> f64 {
    (secs * 1000.0).round() / 1000.0
}

/// Writes a track in any format [`import_phonemes`] reads: TSV (`start_s<TAB>end_s<TAB>PHONE`),
/// our JSON, a Moho switch file at `fps`, Rhubarb's TSV, JSON and XML (mouth shapes A-H and X),
/// a Praat TextGrid (long text form, one "phones" tier) or an HTK label file.
pub fn export_phonemes(phones: &[TimedPhone], format: PhonemeFormat, fps: f64) -> Result<String, String> {
    let mut out = String::new();
    match format {
        PhonemeFormat::Tsv => {
            for p in phones {
                let _ = writeln!(out, "{:.3}\t{:.3}\t{}", p.start_secs, p.end_secs, p.phone);
            }
        }
        PhonemeFormat::Json => {
            #[derive(serde::Serialize)]
            struct Phone<'a> {
                start: f64,
                end: f64,
                phone: &'a str,
            }
            #[derive(serde::Serialize)]
            struct Doc<'a> {
                phonemes: Vec<Phone<'a>>,
            }
            let doc = Doc {
                phonemes: phones
                    .iter()
                    .map(|p| Phone { start: to_millis(p.start_secs), end: to_millis(p.end_secs), phone: &p.phone })
                    .collect(),
            };
            out = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?;
            out.push('\n');
        }
        PhonemeFormat::MohoDat => {
            if !(fps.is_finite() && fps > 0.0) {
                return Err(format!("a frame rate is needed to write Moho frames, got {fps}"));
            }
            out.push_str("MohoSwitch1\n");
            let mut last: Option<&str> = None;
            for p in phones {
                let v = viseme_for(PhoneAlphabet::Arpabet, &p.phone).unwrap_or(Viseme::Sil);
                let shape = moho_shape(v);
                if last != Some(shape) {
                    let _ = writeln!(out, "{} {}", (p.start_secs * fps).round() as u64 + 1, shape);
                    last = Some(shape);
                }
            }
        }
        PhonemeFormat::RhubarbTsv => {
            for (start, _, shape) in rhubarb_cues(phones) {
                let _ = writeln!(out, "{:.2}\t{shape}", start);
            }
            if let Some(last) = phones.last() {
                let _ = writeln!(out, "{:.2}\tX", last.end_secs);
            }
        }
        PhonemeFormat::RhubarbJson => {
            let cues: Vec<serde_json::Value> = rhubarb_cues(phones)
                .into_iter()
                .map(|(a, b, shape)| serde_json::json!({ "start": to_millis(a), "end": to_millis(b), "value": shape }))
                .collect();
            let duration = phones.last().map_or(0.0, |p| to_millis(p.end_secs));
            let doc = serde_json::json!({ "metadata": { "duration": duration }, "mouthCues": cues });
            out = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?;
            out.push('\n');
        }
        PhonemeFormat::RhubarbXml => {
            let duration = phones.last().map_or(0.0, |p| p.end_secs);
            let _ = writeln!(out, "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<rhubarbResult>");
            let _ = writeln!(out, "  <metadata>\n    <duration>{duration:.2}</duration>\n  </metadata>\n  <mouthCues>");
            for (a, b, shape) in rhubarb_cues(phones) {
                let _ = writeln!(out, "    <mouthCue start=\"{a:.2}\" end=\"{b:.2}\">{shape}</mouthCue>");
            }
            out.push_str("  </mouthCues>\n</rhubarbResult>\n");
        }
        PhonemeFormat::TextGrid => {
            // Praat's tiers cover their whole range: gaps become empty (silent) intervals.
            let mut intervals: Vec<(f64, f64, &str)> = Vec::new();
            let mut at = 0.0;
            for p in phones {
                if p.start_secs > at + 1e-9 {
                    intervals.push((at, p.start_secs, ""));
                }
                intervals.push((p.start_secs, p.end_secs, if p.phone == "SIL" { "" } else { p.phone.as_str() }));
                at = p.end_secs;
            }
            let _ = writeln!(out, "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n");
            let _ = writeln!(out, "xmin = 0\nxmax = {at}\ntiers? <exists>\nsize = 1\nitem []:");
            let _ = writeln!(out, "    item [1]:\n        class = \"IntervalTier\"\n        name = \"phones\"");
            let _ =
                writeln!(out, "        xmin = 0\n        xmax = {at}\n        intervals: size = {}", intervals.len());
            for (k, (a, b, text)) in intervals.iter().enumerate() {
                let _ = writeln!(out, "        intervals [{}]:", k + 1);
                let _ = writeln!(
                    out,
                    "            xmin = {a}\n            xmax = {b}\n            text = {}",
                    praat_string(text)
                );
            }
        }
        PhonemeFormat::Lab => {
            // HTK: integer times in 100 ns.
            for p in phones {
                let label = if p.phone == "SIL" { "sil" } else { p.phone.as_str() };
                let _ = writeln!(
                    out,
                    "{} {} {label}",
                    (p.start_secs * 1e7).round() as u64,
                    (p.end_secs * 1e7).round() as u64
                );
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
