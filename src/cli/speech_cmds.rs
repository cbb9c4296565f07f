//! Commands on phonemes and speech: `import-phonemes`, `export-phonemes`, `say`, `lipsync`,
//! `eval-lipsync`.

use super::{Failure, emotion_arg, write_out};
use crate::clip::io::load_clip;
use crate::files::{read_text, write_atomic_with};
use crate::speech::lipsync::LipsyncOptions;
use crate::synth::Synthesizer;
use anyhow::{Context as _, anyhow};
use std::path::Path;

pub(super) fn phoneme_format(path: &Path) -> Result<crate::phonemes::PhonemeFormat, Failure> {
    crate::phonemes::PhonemeFormat::from_path(path).ok_or_else(|| {
        Failure::bad_input(anyhow!(
            "{}: unknown phoneme file type (expected .tsv, .txt, .json, .xml, .dat, .TextGrid or .lab)",
            path.display()
        ))
    })
}

pub(super) fn import_phonemes_cmd(
    clip_path: &Path,
    file: &Path,
    fps: Option<f64>,
    tier: Option<&str>,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    use crate::clip::model::{PhonemeSegment, PhonemeTrack};
    use crate::clip::{EditCommand, History};
    let format = phoneme_format(file)?;
    let mut loaded = load_clip(clip_path)?;
    let text = read_text(file)?;
    let phones = crate::phonemes::import_phonemes(&text, format, fps.unwrap_or(loaded.clip.fps), tier)
        .map_err(|e| Failure::bad_input(e.with_path(file).into()))?;
    let track = PhonemeTrack {
        alphabet: crate::mpeg4::PhoneAlphabet::Arpabet,
        segments: phones.iter().map(|p| PhonemeSegment(p.start_secs, p.end_secs, p.phone.clone())).collect(),
        strengths: loaded.clip.phonemes.strengths.clone(),
        ..PhonemeTrack::default()
    };
    match History::default().apply(&mut loaded.clip, EditCommand::SetPhonemes(track)) {
        Ok(()) | Err(crate::clip::command::EditError::Unchanged) => {}
        Err(e) => {
            return Err(Failure::bad_input(anyhow::Error::new(e).context(format!(
                "cannot put {} into {}",
                file.display(),
                clip_path.display()
            ))));
        }
    }
    crate::clip::save_clip(clip_path, &loaded.clip)?;
    let end = phones.last().map_or(0.0, |p| p.end_secs);
    write_out(
        out,
        &format!("put {} phonemes ({end:.2} s) from {} into {}\n", phones.len(), file.display(), clip_path.display()),
    )
}

pub(super) fn export_phonemes_cmd(
    clip_path: &Path,
    output: &Path,
    format: Option<&str>,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    let format = match format {
        Some(name) => crate::phonemes::PhonemeFormat::from_name(name).ok_or_else(|| {
            let names: Vec<&str> = crate::phonemes::PhonemeFormat::NAMES.iter().map(|(n, _)| *n).collect();
            Failure::bad_input(anyhow!("unknown phoneme format '{name}' (expected one of {})", names.join(", ")))
        })?,
        None => phoneme_format(output)?,
    };
    let loaded = load_clip(clip_path)?;
    let phones = crate::clip::io::arpabet_phones(loaded.clip.phonemes.alphabet, &loaded.phonemes);
    let text = crate::phonemes::export_phonemes(&phones, format, loaded.clip.fps)
        .map_err(|e| Failure::bad_input(anyhow!(e)))?;
    crate::files::write_atomic(output, text.as_bytes())?;
    write_out(out, &format!("wrote {} phonemes to {}\n", phones.len(), output.display()))
}

pub(super) fn say(
    text: &str,
    dir: &Path,
    emotion: &str,
    intensity: f64,
    voice: &str,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    use crate::clip::model::{Clip, Episode, PhonemeSegment, PhonemeTrack};
    use crate::speech::tts::{TtsError, synthesize};
    let spec = emotion_arg(emotion)?;
    let utterance = synthesize(text, voice, 0.3).map_err(|e| match e {
        TtsError::BadText(_) | TtsError::UnknownVoice(_) => Failure::bad_input(e.into()),
        _ => Failure::runtime(e.into()),
    })?;
    let segments: Vec<PhonemeSegment> =
        utterance.arpabet_phones().into_iter().map(|p| PhonemeSegment(p.start_secs, p.end_secs, p.phone)).collect();
    let duration = utterance.duration_secs();
    let speech: Vec<&PhonemeSegment> = segments.iter().filter(|s| s.2 != "SIL").collect();
    let (first, last) = match (speech.first(), speech.last()) {
        (Some(f), Some(l)) => (f.0, l.1),
        _ => return Err(Failure::bad_input(anyhow!("espeak-ng produced no phonemes for {text:?}"))),
    };
    let mut clip = Clip::new(25.0);
    clip.name = short_name(text);
    clip.duration_secs = Some((duration * 1000.0).round() / 1000.0);
    clip.audio = Some("speech.wav".into());
    // FNV-1a of the text, kept within TOML's signed 64-bit integers.
    clip.seed = text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3)) >> 1;
    let start = (first - 0.2).max(0.0);
    let (onset, decay) = (0.3, 0.5);
    let sustain = (last + 0.3 - start - onset - decay).max(0.0);
    let mut episode = Episode::at(spec, round_ms(start), onset, round_ms(sustain), decay);
    episode.intensity = intensity;
    episode.label = Some(text.trim().to_string());
    clip.episodes.push(episode);
    clip.phonemes = PhonemeTrack {
        segments: segments.into_iter().map(|s| PhonemeSegment(round_ms(s.0), round_ms(s.1), s.2)).collect(),
        words: Some(text.trim().to_string()),
        ..PhonemeTrack::default()
    };
    // Check the clip synthesises before writing anything.
    Synthesizer::new(&clip, &clip.phonemes.segments)
        .with_context(|| format!("the clip made from {text:?} is not valid"))
        .map_err(Failure::bad_input)?;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create {}", dir.display()))
        .map_err(Failure::runtime)?;
    let wav = dir.join("speech.wav");
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: utterance.sample_rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    write_atomic_with(&wav, |w| {
        let mut writer = hound::WavWriter::new(w, spec).map_err(std::io::Error::other)?;
        for s in &utterance.samples {
            writer.write_sample(*s).map_err(std::io::Error::other)?;
        }
        writer.finalize().map_err(std::io::Error::other)
    })
    .map_err(Failure::from)?;
    let clip_path = dir.join("clip.toml");
    crate::clip::save_clip(&clip_path, &clip)?;
    write_out(
        out,
        &format!(
            "wrote {} and {} ({:.2} s, {} phonemes, {})\nexport it with: dynafex export-fap {} -o {}\n",
            clip_path.display(),
            wav.display(),
            duration,
            clip.phonemes.segments.len(),
            crate::emotion::name_of(clip.episodes[0].emotion.vector().unwrap_or_default().scaled(intensity as f32)),
            clip_path.display(),
            dir.join("clip.fap").display()
        ),
    )
}

/// The first words of a text, at most about 40 characters.
pub(super) fn short_name(text: &str) -> String {
    let mut name = String::new();
    for word in text.split_whitespace() {
        if !name.is_empty() && name.len() + word.len() > 40 {
            name.push_str(" ...");
            break;
        }
        if !name.is_empty() {
            name.push(' ');
        }
        name.push_str(word);
    }
    name
}

pub(super) fn round_ms(t: f64) -> f64 {
    (t * 1000.0).round() / 1000.0
}

pub(super) fn lipsync_failure(e: crate::speech::lipsync::LipsyncError) -> Failure {
    use crate::speech::lipsync::LipsyncError;
    use crate::speech::sphinx::SphinxError;
    match e {
        LipsyncError::Sphinx(SphinxError::NotInstalled(_)) | LipsyncError::Cancelled => Failure::runtime(e.into()),
        _ => Failure::bad_input(e.into()),
    }
}

pub(super) fn lipsync_cmd(
    audio: &Path,
    transcript: Option<String>,
    output: &Path,
    fps: f64,
    words_out: Option<&Path>,
    options: LipsyncOptions,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    let format = phoneme_format(output)?;
    let started = std::time::Instant::now();
    let recognizer = std::sync::Arc::new(crate::speech::recognizer::Recognizer::new());
    recognizer.preload(transcript.is_some());
    let samples = crate::audio::read_for_analysis(audio).map_err(|e| match e {
        crate::audio::AudioError::Io { .. } => Failure::runtime(e.into()),
        _ => Failure::bad_input(e.into()),
    })?;
    let secs = samples.len() as f64 / crate::audio::ANALYSIS_RATE as f64;
    // A background job with a progress bar (shown on a terminal only); Ctrl-C cancels it and
    // nothing is written.
    let job = crate::speech::lipsync::LipsyncJob::spawn(recognizer, samples, transcript, options)
        .context("cannot start the lip-sync thread")
        .map_err(Failure::runtime)?;
    let flag = job.cancel_flag();
    let _ = ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::Relaxed));
    let bar = indicatif::ProgressBar::new((secs * 1000.0) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {percent}% eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message("lip-sync");
    let result = loop {
        match job.events.recv() {
            Ok(crate::speech::lipsync::JobEvent::Progress(p)) => {
                bar.set_length((p.total_secs * 1000.0) as u64);
                bar.set_position((p.done_secs * 1000.0) as u64);
            }
            Ok(crate::speech::lipsync::JobEvent::Done(r)) => break r.map_err(lipsync_failure)?,
            Err(_) => return Err(Failure::runtime(anyhow!("the lip-sync thread stopped unexpectedly"))),
        }
    };
    bar.finish_and_clear();
    if let Some(note) = result.note() {
        eprintln!("warning: {note}");
    }
    let phones = result.phones;
    let text = crate::phonemes::export_phonemes(&phones, format, fps).map_err(|e| Failure::bad_input(anyhow!(e)))?;
    crate::files::write_atomic(output, text.as_bytes())?;
    let heard = result.words_heard.join(" ");
    if let Some(path) = words_out {
        let line = if heard.is_empty() { String::new() } else { format!("{heard}\n") };
        crate::files::write_atomic(path, line.as_bytes())?;
    }
    let rtf = started.elapsed().as_secs_f64() / secs.max(1e-9);
    let mut report =
        format!("wrote {} phonemes for {secs:.2} s of audio to {} (RTF {rtf:.3})\n", phones.len(), output.display());
    if !heard.is_empty() {
        let again = match words_out {
            Some(path) => format!("correct {} and run again with --text-file {0}", path.display()),
            None => "correct them and run again with --text".to_string(),
        };
        report.push_str(&format!("heard: {heard}\n({again} for phonemes that follow the words)\n"));
    }
    write_out(out, &report)
}

pub(super) fn eval_lipsync_cmd(
    dir: &Path,
    mode: &str,
    per_file: bool,
    save_hypotheses: Option<&Path>,
    options: LipsyncOptions,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    use crate::phonemes::eval::Score;
    let modes: Vec<bool> = match mode {
        "transcript" => vec![true],
        "recognition" => vec![false],
        "both" => vec![true, false],
        other => return Err(Failure::bad_input(anyhow!("--mode {other}: expected transcript, recognition or both"))),
    };
    let wavs = crate::speech::evaluate::recordings(dir).map_err(evaluate_failure)?;
    // One recogniser for every file, given them in order, so that the figures repeat.
    let recognizer = crate::speech::recognizer::Recognizer::new();
    let mut report = String::from(
        "| mode | set | files | viseme frame accuracy | silence accuracy | median boundary error (ms) | RTF |\n|---|---|---|---|---|---|---|\n",
    );
    let mut files_report = String::from(
        "| mode | file | viseme frame accuracy | silence accuracy | median boundary error (ms) | RTF |\n|---|---|---|---|---|---|\n",
    );
    let row = |s: &Score, secs: f64, audio_secs: f64| {
        format!(
            "{:.3} | {:.3} | {:.0} | {:.3}",
            s.accuracy(),
            s.silence_accuracy(),
            s.median_boundary_error_secs() * 1000.0,
            secs / audio_secs.max(1e-9)
        )
    };
    for with_text in modes {
        let mode_name = if with_text { "transcript" } else { "recognition" };
        let mut groups: std::collections::BTreeMap<String, (Score, f64, f64, usize)> = Default::default();
        for wav in &wavs {
            let scored = crate::speech::evaluate::score_recording(&recognizer, dir, wav, with_text, options)
                .map_err(evaluate_failure)?;
            let (s, elapsed, audio_secs, name, hyp) =
                (&scored.score, scored.secs, scored.audio_secs, &scored.name, &scored.hypothesis);
            if let Some(save_dir) = save_hypotheses {
                let path = save_dir.join(name).with_extension(format!("{mode_name}.tsv"));
                let text = crate::phonemes::export_phonemes(hyp, crate::phonemes::PhonemeFormat::Tsv, 100.0)
                    .map_err(|e| Failure::runtime(anyhow!(e)))?;
                if let Some(parent) = path.parent() {
                    std::fs::create_dir_all(parent)
                        .with_context(|| format!("cannot create {}", parent.display()))
                        .map_err(Failure::runtime)?;
                }
                crate::files::write_atomic(&path, text.as_bytes())?;
            }
            files_report.push_str(&format!("| {mode_name} | {} | {} |\n", name.display(), row(s, elapsed, audio_secs)));
            for key in [scored.set.clone(), "pooled".to_string()] {
                let g = groups.entry(key).or_default();
                g.0.add(s);
                g.1 += elapsed;
                g.2 += audio_secs;
                g.3 += 1;
            }
        }
        for (set, (s, secs, audio, files)) in &groups {
            report.push_str(&format!("| {mode_name} | {set} | {files} | {} |\n", row(s, *secs, *audio)));
        }
    }
    if per_file {
        report.push('\n');
        report.push_str(&files_report);
    }
    write_out(out, &report)
}

/// An evaluation's failure with its exit code: the folder's files at fault are bad input, the
/// recogniser's failure a runtime error.
fn evaluate_failure(e: crate::speech::evaluate::EvaluateError) -> Failure {
    use crate::speech::evaluate::EvaluateError;
    match e {
        EvaluateError::Lipsync(l) => lipsync_failure(l),
        EvaluateError::Folder { .. } => Failure::runtime(e.into()),
        EvaluateError::File(f) => f.into(),
        EvaluateError::Empty(_) | EvaluateError::Truth(_) | EvaluateError::Audio(_) => Failure::bad_input(e.into()),
    }
}
