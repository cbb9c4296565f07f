//! Commands on clips and emotions: `export-fap`, `emotion`, `info`, `check`, `key`.

use super::{Failure, fap_records, load_synth, load_synth_layers, write_out};
use crate::emotion::{Axis, EmotionVector, Hypercube, name_of, names, parse_name};
use crate::files::{read_text, write_atomic_with};
use crate::mpeg4::{FapFile, FapId, FapWriter};
use anyhow::{Context as _, anyhow};
use std::path::Path;

pub(super) fn export_fap(
    clip: &Path,
    output: &Path,
    frames: Option<(u64, u64)>,
    layers: &str,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    let (loaded, synth) = load_synth_layers(clip, layers)?;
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
    s.push_str(&format!("  layers: {}\n", c.layers.len()));
    for (i, l) in c.layers.iter().enumerate() {
        let weight = if l.weight_keys.is_empty() { format!("{}", l.weight) } else { "keyed".to_string() };
        let state = match (l.mute, l.solo) {
            (true, _) => ", muted",
            (false, true) => ", solo",
            _ => "",
        };
        s.push_str(&format!("    [{i}] {} ({}, weight {weight}{state})\n", l.name, l.mode.name()));
        for curve in &l.curves {
            let (a, b) =
                (curve.keys.first().map_or(0.0, |k| k.time_secs), curve.keys.last().map_or(0.0, |k| k.time_secs));
            let n = curve.keys.len();
            s.push_str(&format!(
                "        {:<22} {n} key{} {a:.2}-{b:.2} s\n",
                curve.channel,
                if n == 1 { "" } else { "s" }
            ));
        }
    }
    s.push_str(&format!("  warnings: {}\n", loaded.warnings.len()));
    write_out(out, &s)
}

/// What `dynafex key` is asked to do.
pub(super) struct KeyEdit {
    /// The layer's name.
    pub layer: String,
    /// Its mode, when given.
    pub mode: Option<String>,
    /// The channel's name.
    pub channel: String,
    /// When.
    pub at_secs: f64,
    /// The value (none with `remove`).
    pub value: Option<f64>,
    /// The interpolation's name, when given.
    pub interp: Option<String>,
    /// Remove the key instead.
    pub remove: bool,
}

/// Adds, moves or removes one key of a channel layer and rewrites the clip atomically; a
/// refused key (an unknown channel, a time outside the clip, a value that is not a number)
/// leaves the file as it was.
pub(super) fn key(path: &Path, edit: &KeyEdit, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    use crate::clip::layers::{Channel, Interp, Key, Layer, LayerMode};
    use crate::clip::{EditCommand, History};
    let bad = |m: String| Failure::bad_input(anyhow!(m));
    if Channel::parse(&edit.channel).is_none() {
        return Err(bad(format!(
            "--channel: unknown channel '{}': a FAP's standard name (open_jaw, raise_l_i_eyebrow, head_yaw ...), fapN, gaze_yaw or gaze_pitch",
            edit.channel
        )));
    }
    let mode = match edit.mode.as_deref() {
        None => None,
        Some("additive") => Some(LayerMode::Additive),
        Some("override") => Some(LayerMode::Override),
        Some(other) => return Err(bad(format!("--mode: '{other}' is not a mode: additive or override"))),
    };
    let interp = match edit.interp.as_deref() {
        None => None,
        Some(name) => Some(Interp::from_name(name).ok_or_else(|| {
            bad(format!("--interp: '{name}' is not an interpolation: constant, linear, bezier or auto"))
        })?),
    };
    if !edit.at_secs.is_finite() || edit.at_secs < 0.0 {
        return Err(bad(format!("--at: a key's time is a number of seconds from 0, got {}", edit.at_secs)));
    }
    if let Some(v) = edit.value.filter(|v| !v.is_finite()) {
        return Err(bad(format!("--value: a key's value must be a finite number, got {v}")));
    }
    let (mut loaded, synth) = load_synth(path)?;
    let length_secs = synth.duration_secs();
    if edit.at_secs > length_secs + 1e-9 {
        return Err(bad(format!("--at: {} s lies outside the clip, which runs 0-{length_secs:.3} s", edit.at_secs)));
    }
    let mut layers = loaded.clip.layers.clone();
    let index = match layers.iter().position(|l| l.name == edit.layer) {
        Some(i) => i,
        None if edit.remove => return Err(bad(format!("--layer: the clip has no layer named '{}'", edit.layer))),
        None => {
            layers.push(Layer::new(&edit.layer));
            layers.len() - 1
        }
    };
    let layer = &mut layers[index];
    if let Some(m) = mode {
        layer.mode = m;
    }
    let said = if edit.remove {
        if !layer.remove_key(&edit.channel, edit.at_secs) {
            return Err(bad(format!(
                "--remove: layer '{}' has no key on {} at {} s",
                edit.layer, edit.channel, edit.at_secs
            )));
        }
        format!("removed the key on {} at {} s from layer '{}'", edit.channel, edit.at_secs, edit.layer)
    } else {
        let value = edit.value.unwrap_or_default();
        let old = layer
            .curves
            .iter()
            .find(|c| c.channel == edit.channel)
            .and_then(|c| c.keys.iter().find(|k| crate::clip::layers::same_time(k.time_secs, edit.at_secs)));
        let key = match old {
            Some(k) => Key { value, interp: interp.unwrap_or(k.interp), ..k.clone() },
            None => Key { interp: interp.unwrap_or_default(), ..Key::new(edit.at_secs, value) },
        };
        let moved = old.is_some();
        layer.set_key(&edit.channel, key);
        format!(
            "{} {} = {value} at {} s on layer '{}'",
            if moved { "moved the key of" } else { "keyed" },
            edit.channel,
            edit.at_secs,
            edit.layer
        )
    };
    History::default()
        .apply(&mut loaded.clip, EditCommand::SetLayers(layers))
        .map_err(|e| Failure::bad_input(anyhow::Error::new(e).context(format!("cannot key {}", path.display()))))?;
    // The clip as it would be saved must still be valid; else the file stays as it was.
    let report = crate::clip::validate::validate(&loaded.clip);
    if let Some(first) = report.errors.first() {
        return Err(bad(format!("the key is refused: {}: {}", first.path_text(), first.message)));
    }
    crate::clip::save_clip(path, &loaded.clip)?;
    write_out(out, &format!("{said}\n"))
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
