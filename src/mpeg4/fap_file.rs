//! The ASCII MPEG-4 FAP file (`.fap`, version 2.1): a header `2.1 name fps frames`, then per
//! frame a 68-entry mask line and a value line (frame number, then the values of the masked
//! FAPs; FAP 1 takes 4 integers, FAP 2 takes 6). The reader is lenient (comments anywhere, CRLF,
//! Greta's 69-entry masks, decimal values, versions 2.0-2.2); the writer is strict (version 2.1,
//! LF, 68 mask entries, integer values). Nothing is allocated from the header's frame count.

use super::fap::{FAP_COUNT, FapId};
use super::frame::{FapFrame, FapMask};
use crate::diagnostics::SourceError;
use std::fmt::Write as _;

/// The largest FAP value a file may hold, in FAP units: the plausible ranges stay within a few
/// thousand, so a larger value is a broken file, refused before it reaches the renderer.
pub const MAX_FAP_MAGNITUDE: f32 = 1.0e6;

/// FAP 1 fields: `viseme_select1 viseme_select2 viseme_blend viseme_def`.
pub type VisemeFields = [i32; 4];
/// FAP 2 fields: `select1 intensity1 select2 intensity2 init_face expression_def`.
pub type ExpressionFields = [i32; 6];

/// One frame of a `.fap` file.
#[derive(Clone, Debug, PartialEq)]
pub struct FapRecord {
    /// The frame number written on the value line.
    pub frame_number: u64,
    /// Mask and low-level values. The FAP 1/2 mask bits are set exactly when `viseme` /
    /// `expression` are present; their `values` slots stay 0.
    pub frame: FapFrame,
    /// FAP 1 when masked in.
    pub viseme: Option<VisemeFields>,
    /// FAP 2 when masked in.
    pub expression: Option<ExpressionFields>,
}

impl FapRecord {
    /// A record of low-level FAPs only: FAPs 1 and 2 are masked out, since a frame carrying them
    /// makes Xface skip every low-level FAP (see mpeg4-fa.md §5.3).
    pub fn low_level(frame_number: u64, frame: &FapFrame) -> FapRecord {
        let mut frame = *frame;
        frame.mask = frame.mask.without(FapId::VISEME).without(FapId::EXPRESSION);
        frame.values[0] = 0.0;
        frame.values[1] = 0.0;
        FapRecord { frame_number, frame, viseme: None, expression: None }
    }
}

/// A whole `.fap` file.
#[derive(Clone, Debug, PartialEq)]
pub struct FapFile {
    /// The name token of the header.
    pub name: String,
    /// Frames per second.
    pub fps: f64,
    /// The frames, in file order.
    pub frames: Vec<FapRecord>,
}

/// Splits a line into tokens with their 1-based columns, dropping a `#` comment.
fn tokens(line: &str) -> Vec<(usize, &str)> {
    let content = line.split('#').next().unwrap_or("");
    let mut out = Vec::new();
    // (byte offset, 1-based column) of the token being read; columns are counted as the line is
    // walked, so a line of any length costs time linear in it.
    let mut start: Option<(usize, usize)> = None;
    for (column, (i, c)) in content.char_indices().enumerate() {
        if c.is_whitespace() {
            if let Some((s, col)) = start.take() {
                out.push((col, &content[s..i]));
            }
        } else if start.is_none() {
            start = Some((i, column + 1));
        }
    }
    if let Some((s, col)) = start {
        out.push((col, &content[s..]));
    }
    out
}

/// The meaningful lines of a file: (1-based line number, tokens), comments and blanks skipped.
fn content_lines(text: &str) -> impl Iterator<Item = (usize, Vec<(usize, &str)>)> {
    text.lines().enumerate().map(|(i, l)| (i + 1, tokens(l))).filter(|(_, t)| !t.is_empty())
}

fn parse_int(line: usize, (col, tok): (usize, &str), what: &str) -> Result<i32, SourceError> {
    tok.parse::<i32>()
        .map_err(|_| SourceError::new(line, col, format!("expected an integer for {what}, found '{tok}'")))
}

impl FapFile {
    /// Parses a `.fap` file. Errors carry line and column; add the path with
    /// [`SourceError::with_path`].
    pub fn parse(text: &str) -> Result<FapFile, SourceError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines = content_lines(text);
        let Some((hline, header)) = lines.next() else {
            return Err(SourceError::new(1, 1, "empty FAP file: expected a header '2.1 name fps frames'"));
        };
        if header.len() < 4 {
            let col = header.last().map_or(1, |(c, t)| c + t.len());
            return Err(SourceError::new(hline, col, "header needs 4 fields: version name fps number_of_frames"));
        }
        let (vcol, version) = header[0];
        if !matches!(version, "2.0" | "2.1" | "2.2") {
            return Err(SourceError::new(
                hline,
                vcol,
                format!("unsupported FAP file version '{version}' (expected 2.0, 2.1 or 2.2)"),
            ));
        }
        let name = header[1].1.to_string();
        let (fcol, fps_tok) = header[2];
        let fps: f64 = fps_tok.parse().ok().filter(|f: &f64| f.is_finite() && *f > 0.0).ok_or_else(|| {
            SourceError::new(hline, fcol, format!("frame rate must be a positive number, found '{fps_tok}'"))
        })?;
        let (ncol, n_tok) = header[3];
        let declared: u64 = n_tok.parse().map_err(|_| {
            SourceError::new(hline, ncol, format!("number of frames must be a non-negative integer, found '{n_tok}'"))
        })?;
        if header.len() > 4 {
            let (c, t) = header[4];
            return Err(SourceError::new(hline, c, format!("unexpected '{t}' after the header's 4 fields")));
        }

        let mut frames: Vec<FapRecord> = Vec::new();
        let mut last_line = hline;
        while let Some((mline, mask_toks)) = lines.next() {
            if frames.len() as u64 >= declared {
                return Err(SourceError::new(
                    mline,
                    1,
                    format!("header declares {declared} frames but the file has more"),
                ));
            }
            if mask_toks.len() < FAP_COUNT {
                return Err(SourceError::new(
                    mline,
                    mask_toks.last().map_or(1, |(c, t)| c + t.len()),
                    format!("mask line has {} entries, expected {FAP_COUNT} (one 0 or 1 per FAP)", mask_toks.len()),
                ));
            }
            let mut flags = [false; FAP_COUNT];
            let mut extra_values = 0usize;
            for (i, &(col, tok)) in mask_toks.iter().enumerate() {
                let on = match tok {
                    "0" => false,
                    "1" => true,
                    _ => {
                        return Err(SourceError::new(
                            mline,
                            col,
                            format!("mask entries must be 0 or 1, found '{tok}'"),
                        ));
                    }
                };
                if i < FAP_COUNT {
                    flags[i] = on;
                } else if on {
                    // Greta writes a 69th, unused entry; a set extra flag carries one value we skip.
                    extra_values += 1;
                }
            }
            let mask = FapMask::from_flags(&flags);
            let Some((vline, vals)) = lines.next() else {
                return Err(SourceError::new(
                    mline + 1,
                    1,
                    format!("truncated file: frame {} has a mask line but no value line", frames.len()),
                ));
            };
            last_line = vline;
            let Some(&(ncol, ntok)) = vals.first() else {
                return Err(SourceError::new(vline, 1, "expected a frame number"));
            };
            let frame_number: u64 = ntok
                .parse::<u64>()
                .or_else(|_| {
                    ntok.parse::<f64>().ok().filter(|f| f.fract() == 0.0 && *f >= 0.0).map(|f| f as u64).ok_or(())
                })
                .map_err(|_| SourceError::new(vline, ncol, format!("expected a frame number, found '{ntok}'")))?;
            if let Some(prev) = frames.last()
                && frame_number <= prev.frame_number
            {
                return Err(SourceError::new(
                    vline,
                    ncol,
                    format!("frame numbers must increase: {frame_number} follows {}", prev.frame_number),
                ));
            }
            let needed: usize = mask
                .iter()
                .map(|f| match f.number() {
                    1 => 4,
                    2 => 6,
                    _ => 1,
                })
                .sum::<usize>()
                + extra_values;
            let values = &vals[1..];
            if values.len() != needed {
                let col = vals.last().map_or(1, |(c, t)| c + t.len());
                return Err(SourceError::new(
                    vline,
                    col,
                    format!(
                        "frame {frame_number}: the mask selects {} FAPs needing {needed} values, the line has {}",
                        mask.count(),
                        values.len()
                    ),
                ));
            }
            let mut frame = FapFrame { values: [0.0; FAP_COUNT], mask };
            let mut viseme = None;
            let mut expression = None;
            let mut k = 0;
            for fap in mask.iter() {
                match fap.number() {
                    1 => {
                        let mut f = [0; 4];
                        for slot in &mut f {
                            *slot = parse_int(vline, values[k], "a FAP 1 (viseme) field")?;
                            k += 1;
                        }
                        viseme = Some(f);
                    }
                    2 => {
                        let mut f = [0; 6];
                        for slot in &mut f {
                            *slot = parse_int(vline, values[k], "a FAP 2 (expression) field")?;
                            k += 1;
                        }
                        expression = Some(f);
                    }
                    _ => {
                        let (col, tok) = values[k];
                        let v: f32 = tok.parse().ok().filter(|v: &f32| v.is_finite()).ok_or_else(|| {
                            SourceError::new(vline, col, format!("expected a number for {fap}, found '{tok}'"))
                        })?;
                        if v.abs() > MAX_FAP_MAGNITUDE {
                            return Err(SourceError::new(
                                vline,
                                col,
                                format!("{fap} is {tok}: FAP values stay within ±{MAX_FAP_MAGNITUDE}"),
                            ));
                        }
                        frame.values[fap.index()] = v;
                        k += 1;
                    }
                }
            }
            frames.push(FapRecord { frame_number, frame, viseme, expression });
        }
        if (frames.len() as u64) < declared {
            return Err(SourceError::new(
                last_line + 1,
                1,
                format!("truncated file: header declares {declared} frames, found {}", frames.len()),
            ));
        }
        Ok(FapFile { name, fps, frames })
    }

    /// Writes the file in the strict form: version 2.1, LF line ends, 68 mask entries, integer
    /// values (rounded), FAP 1/2 fields when present. `parse(write())` gives back the same file
    /// whenever values are integers.
    pub fn write(&self) -> String {
        let mut out = String::with_capacity(64 + self.frames.len() * 400);
        write_header(&mut out, &self.name, self.fps, self.frames.len() as u64);
        for rec in &self.frames {
            write_record(&mut out, rec);
        }
        out
    }
}

/// Writes a `.fap` file frame by frame, so exporting a long clip never holds it all in memory.
/// The output is byte-for-byte what [`FapFile::write`] gives for the same frames.
pub struct FapWriter<W: std::io::Write> {
    inner: W,
    buf: String,
    declared: u64,
    written: u64,
}

impl<W: std::io::Write> FapWriter<W> {
    /// Starts a file that will hold exactly `frame_count` frames.
    pub fn new(mut inner: W, name: &str, fps: f64, frame_count: u64) -> std::io::Result<Self> {
        let mut buf = String::new();
        write_header(&mut buf, name, fps, frame_count);
        inner.write_all(buf.as_bytes())?;
        buf.clear();
        Ok(FapWriter { inner, buf, declared: frame_count, written: 0 })
    }

    /// Writes one frame.
    pub fn write(&mut self, rec: &FapRecord) -> std::io::Result<()> {
        self.buf.clear();
        write_record(&mut self.buf, rec);
        self.written += 1;
        self.inner.write_all(self.buf.as_bytes())
    }

    /// Flushes and returns the writer; fails if the frame count differs from the header's.
    pub fn finish(mut self) -> std::io::Result<W> {
        if self.written != self.declared {
            return Err(std::io::Error::other(format!(
                "FAP writer: header declares {} frames but {} were written",
                self.declared, self.written
            )));
        }
        self.inner.flush()?;
        Ok(self.inner)
    }
}

fn write_header(out: &mut String, name: &str, fps: f64, frame_count: u64) {
    let name = if name.is_empty() { "dynafex" } else { name };
    let name: String = name.chars().map(|c| if c.is_whitespace() || c == '#' { '_' } else { c }).collect();
    let _ = writeln!(out, "2.1 {} {} {}", name, format_fps(fps), frame_count);
}

fn format_fps(fps: f64) -> String {
    if fps.fract() == 0.0 { format!("{}", fps as i64) } else { format!("{fps}") }
}

fn write_record(out: &mut String, rec: &FapRecord) {
    let mut mask = rec.frame.mask;
    mask.set(FapId::VISEME, rec.viseme.is_some());
    mask.set(FapId::EXPRESSION, rec.expression.is_some());
    for i in 0..FAP_COUNT {
        if i > 0 {
            out.push(' ');
        }
        out.push(if mask.contains_index(i) { '1' } else { '0' });
    }
    out.push('\n');
    let _ = write!(out, "{}", rec.frame_number);
    for fap in mask.iter() {
        match fap.number() {
            1 => {
                for v in rec.viseme.unwrap_or_default() {
                    let _ = write!(out, " {v}");
                }
            }
            2 => {
                for v in rec.expression.unwrap_or_default() {
                    let _ = write!(out, " {v}");
                }
            }
            _ => {
                let v = rec.frame.values[fap.index()].round() as i64;
                let _ = write!(out, " {v}");
            }
        }
    }
    out.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mask_line(on: &[usize], n: usize) -> String {
        (1..=n).map(|i| if on.contains(&i) { "1" } else { "0" }).collect::<Vec<_>>().join(" ")
    }

    #[test]
    fn reads_comments_crlf_and_greta_masks() {
        let text = format!(
            "# made by hand\r\n2.1 test 25 2\r\n{}\r\n0 100 -20\r\n# between frames\r\n{} 0\r\n1 1 2 3 4 50 # trailing\r\n",
            mask_line(&[3, 19], 68),
            mask_line(&[1, 3], 68)
        );
        let f = FapFile::parse(&text).unwrap();
        assert_eq!(f.frames.len(), 2);
        assert_eq!(f.frames[0].frame.value(FapId::new(19).unwrap()), -20.0);
        assert_eq!(f.frames[1].viseme, Some([1, 2, 3, 4]));
        assert_eq!(f.frames[1].frame.value(FapId::new(3).unwrap()), 50.0);
    }

    #[test]
    fn writes_and_reads_back_exactly() {
        let text = format!("2.1 t 25 1\n{}\n0 1 2 3 4 5 6 -7\n", mask_line(&[2, 3], 68));
        let f = FapFile::parse(&text).unwrap();
        assert_eq!(f.frames[0].expression, Some([1, 2, 3, 4, 5, 6]));
        assert_eq!(f.frames[0].frame.value(FapId::new(3).unwrap()), -7.0);
        assert_eq!(f.write(), text);
    }

    #[test]
    fn the_streaming_writer_matches_the_whole_file_writer() {
        let text = format!("2.1 t 25 2\n{}\n0 5\n{}\n1 6\n", mask_line(&[3], 68), mask_line(&[3], 68));
        let f = FapFile::parse(&text).unwrap();
        let mut w = FapWriter::new(Vec::new(), "t", 25.0, 2).unwrap();
        for r in &f.frames {
            w.write(r).unwrap();
        }
        assert_eq!(String::from_utf8(w.finish().unwrap()).unwrap(), f.write());
        let short = FapWriter::new(Vec::new(), "t", 25.0, 3).unwrap();
        assert!(short.finish().is_err());
    }

    #[test]
    fn greta_69_entry_masks_are_read() {
        let text = format!("2.1 greta 25 1\n{}\n0 120\n", mask_line(&[3], 69));
        let f = FapFile::parse(&text).unwrap();
        assert_eq!(f.frames[0].frame.value(FapId::new(3).unwrap()), 120.0);
        let with_extra = format!("2.1 greta 25 1\n{}\n0 120 7\n", mask_line(&[3, 69], 69));
        assert_eq!(FapFile::parse(&with_extra).unwrap().frames[0].frame.value(FapId::new(3).unwrap()), 120.0);
    }

    #[test]
    fn truncated_files_and_bad_counts_are_located() {
        let e = FapFile::parse(&format!("2.1 t 25 2\n{}\n0 5\n", mask_line(&[3], 68))).unwrap_err();
        assert!(e.message.contains("truncated"), "{e}");
        let e = FapFile::parse(&format!("2.1 t 25 1\n{}\n0 5 6\n", mask_line(&[3], 68))).unwrap_err();
        assert_eq!((e.line, e.message.contains("needing 1 values")), (3, true), "{e}");
        let e = FapFile::parse("2.1 t 25 1\n1 0 1\n0\n").unwrap_err();
        assert_eq!(e.line, 2);
        let e = FapFile::parse("2.1 t x 1\n").unwrap_err();
        assert_eq!((e.line, e.column), (1, 7));
    }

    #[test]
    fn a_huge_declared_count_allocates_nothing_and_fails_cleanly() {
        let e = FapFile::parse("2.1 t 25 18446744073709551615\n").unwrap_err();
        assert!(e.message.contains("truncated"));
    }

    #[test]
    fn a_frame_line_of_megabytes_is_read_once_with_exact_columns() {
        // One mask line, then one value line of a million numbers: refused where the values run
        // past the mask's count, its column exact (columns are counted as the line is walked;
        // a count per token from the line's start made this quadratic: minutes for 6 MB).
        let mut text = String::from("2.1 long 25 1\n");
        text.push_str(&"1 ".repeat(FAP_COUNT));
        text.push_str("\n0 ");
        text.push_str(&"12 ".repeat(1_000_000));
        let e = FapFile::parse(&text).unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        // Columns stay exact across the long line: the error points just past its last value.
        assert_eq!(e.column, 2 + 3 * 1_000_000, "{e}");
    }
}
