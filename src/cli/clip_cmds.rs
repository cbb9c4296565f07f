//! Commands on clips and emotions: `export-fap`, `emotion`, `info`, `check`.

use super::{Failure, fap_records, load_synth, write_out};
use crate::emotion::{Axis, EmotionVector, Hypercube, name_of, names, parse_name};
use crate::files::{read_text, write_atomic_with};
use crate::mpeg4::{FapFile, FapId, FapWriter};
use anyhow::{Context as _, anyhow};
use std::path::Path;

pub(super) fn export_fap(
    clip: &Path,
    output: &Path,
    frames: Option<(u64, u64)>,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    let (loaded, synth) = load_synth(clip)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    if let Some((a, _)) = frames
        && a >= synth.frame_count()
    {
        return Err(Failure::bad_input(anyhow!("frame {a} is past the clip's last frame {}", synth.frame_count() - 1)));
    }
    let name = if loaded.clip.name.is_empty() {
        clip.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "dynafex".into())
    } else {
        loaded.clip.name.clone()
    };
    let (a, b) = frames.unwrap_or((0, synth.frame_count()));
    let count = b.min(synth.frame_count()) - a;
    write_atomic_with(output, |w| {
        let mut writer = FapWriter::new(w, &name, synth.fps(), count)?;
        for rec in fap_records(&synth, frames) {
            writer.write(&rec)?;
        }
        writer.finish().map(|_| ())
    })
    .map_err(Failure::from)?;
    write_out(
        out,
        &format!(
            "wrote {} frames ({:.2} s at {} fps) to {}\n",
            count,
            count as f64 / synth.fps(),
            synth.fps(),
            output.display()
        ),
    )
}

pub(super) fn describe_vector(v: EmotionVector) -> String {
    let name = name_of(v);
    let mut s = format!("{name}\n");
    for axis in Axis::ALL {
        let a = v.get(axis);
        let family = axis.family(a >= 0.0);
        let (label, part) = match names::Band::of(a) {
            Some(band) => {
                (family.name().to_string(), format!("{} ({:?})", names::table1_name(family, band), band).to_lowercase())
            }
            None => (format!("{}/{}", axis.family(true).name(), axis.family(false).name()), "absent".to_string()),
        };
        s.push_str(&format!("  {} = {:>6.3}  {:<21} {}\n", axis.letter(), a, label, part));
    }
    s
}

pub(super) fn emotion(input: &[String], gamma: f64, list: bool, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    let cube = Hypercube::new(gamma).context("--gamma").map_err(Failure::bad_input)?;
    if list {
        let mut s = String::new();
        for n in names::all_names() {
            let v = parse_name(&n).map_err(|e| Failure::runtime(e.into()))?;
            s.push_str(&format!("{n:<28} {v}\n"));
        }
        return write_out(out, &s);
    }
    let numbers: Vec<Option<f64>> = input.iter().map(|s| s.parse::<f64>().ok()).collect();
    if numbers.iter().all(Option::is_some) {
        let values: Vec<f64> = numbers.into_iter().flatten().collect();
        let arr: [f64; 4] = values
            .as_slice()
            .try_into()
            .map_err(|_| Failure::bad_input(anyhow!("give 4 axis values x y z w, got {}", values.len())))?;
        let v = cube.vector(arr).map_err(|e| Failure::bad_input(e.into()))?;
        return write_out(out, &describe_vector(v));
    }
    let name = input.join(" ");
    let v = parse_name(&name).map_err(|e| Failure::bad_input(e.into()))?;
    let checked = cube.vector(v.axes().map(f64::from)).map_err(|e| Failure::bad_input(e.into()))?;
    let [x, y, z, w] = checked.axes();
    write_out(out, &format!("{x} {y} {z} {w}\n{}", describe_vector(checked)))
}

pub(super) fn info(path: &Path, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    let is_fap = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("fap"));
    if is_fap {
        let text = read_text(path)?;
        let f = FapFile::parse(&text).map_err(|e| Failure::bad_input(e.with_path(path).into()))?;
        let mut used = crate::mpeg4::FapMask::NONE;
        for r in &f.frames {
            used = used.union(r.frame.mask);
        }
        let mut s = format!(
            "{}: MPEG-4 FAP file '{}'\n  frames: {} at {} fps ({:.2} s)\n  FAPs used: {}\n",
            path.display(),
            f.name,
            f.frames.len(),
            f.fps,
            f.frames.len() as f64 / f.fps,
            used.count()
        );
        for fap in used.iter().filter(|f| !f.is_high_level()) {
            let (lo, hi) = f
                .frames
                .iter()
                .map(|r| r.frame.value(fap))
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
            s.push_str(&format!("    {:>2} {:<22} {:>8} .. {:<8}\n", fap.number(), fap.info().name, lo, hi));
        }
        if used.contains(FapId::VISEME) || used.contains(FapId::EXPRESSION) {
            s.push_str("  high-level FAPs present (viseme and/or expression)\n");
        }
        return write_out(out, &s);
    }
    let (loaded, synth) = load_synth(path)?;
    let c = &loaded.clip;
    let mut s = format!(
        "{}: DynaFeX clip '{}'\n  {} frames at {} fps ({:.2} s), beta {}, g {}, seed {}\n",
        path.display(),
        c.name,
        synth.frame_count(),
        c.fps,
        synth.duration_secs(),
        c.beta,
        c.gamma,
        c.seed
    );
    if let Some(audio) = loaded.audio_path() {
        let state = if audio.exists() { "found" } else { "MISSING" };
        s.push_str(&format!("  audio: {} ({state})\n", audio.display()));
    }
    s.push_str(&format!(
        "  character: personality {}, mood {}, environment {}, {} keys\n",
        c.character.personality.label(),
        c.character.mood.label(),
        c.character.environment.label(),
        c.character.keys.len()
    ));
    s.push_str(&format!("  episodes: {}\n", c.episodes.len()));
    for (i, e) in c.episodes.iter().enumerate() {
        let v = e.emotion.vector().map(|v| v.scaled(e.intensity as f32)).unwrap_or_default();
        let (start, _) = e.start_and_sustain(c.fps).unwrap_or((0.0, 0.0));
        let end = e.end_secs(c.fps).unwrap_or(start);
        s.push_str(&format!("    [{i}] {:>6.2}-{:<6.2} s  {}  {}\n", start, end, name_of(v), v));
    }
    s.push_str(&format!(
        "  phonemes: {} segments\n  blinks: {}\n",
        loaded.phonemes.len(),
        synth.blink_times_secs().len()
    ));
    s.push_str(&format!("  warnings: {}\n", loaded.warnings.len()));
    write_out(out, &s)
}

pub(super) fn check(path: &Path, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    let (loaded, _) = load_synth(path)?;
    let mut s = String::new();
    for w in &loaded.warnings {
        s.push_str(&format!("warning: {w}\n"));
    }
    s.push_str(&format!("{}: ok ({} warnings)\n", path.display(), loaded.warnings.len()));
    write_out(out, &s)
}
