//! The command line. Arguments are defined in `args` (clap), the commands grouped by area
//! (`clip_cmds`: clips, emotions and `.fap`; `speech_cmds`: phoneme files, `say`, lip-sync and
//! its evaluation; `face_cmds`: faces and rendering; `export_cmd`: animation and heads for other
//! tools). This module runs one, turns library errors into messages with context, and maps
//! failures to exit codes: 0 ok, 1 runtime error (I/O, synthesis), 2 bad input (invalid files or
//! arguments).

use crate::clip::io::{ClipError, LoadedClip, load_clip};
use crate::emotion::parse_name;
use crate::files::{FileError, read_text};
use crate::mpeg4::FapId;
use crate::speech::lipsync::LipsyncOptions;
use crate::synth::Synthesizer;
use anyhow::{Context as _, anyhow};
use clap::Parser;
use std::io::Write as _;
use std::path::{Path, PathBuf};

mod args;
mod clip_cmds;
mod export_cmd;
mod face_cmds;
mod speech_cmds;

pub use args::{Cli, Command, FaceArgs};
use clip_cmds::{check, emotion, export_fap, info};
use face_cmds::{face_check, face_guess, face_info, face_pose, face_render, face_rig, make_head, render_cmd};
use speech_cmds::{eval_lipsync_cmd, export_phonemes_cmd, import_phonemes_cmd, lipsync_cmd, say};

/// A failure with its exit code.
#[derive(Debug)]
pub struct Failure {
    /// 1 runtime, 2 bad input.
    pub code: i32,
    /// The error with its context.
    pub error: anyhow::Error,
}

impl Failure {
    fn bad_input(error: anyhow::Error) -> Self {
        Failure { code: 2, error }
    }
    fn runtime(error: anyhow::Error) -> Self {
        Failure { code: 1, error }
    }
}

impl From<ClipError> for Failure {
    fn from(e: ClipError) -> Self {
        match e {
            ClipError::File(e) => e.into(),
            ClipError::Invalid(_) => Failure::bad_input(e.into()),
        }
    }
}

impl From<FileError> for Failure {
    fn from(e: FileError) -> Self {
        if e.is_bad_input() { Failure::bad_input(e.into()) } else { Failure::runtime(e.into()) }
    }
}

/// Runs the CLI on the process arguments and returns the exit code.
pub fn main() -> i32 {
    let cli = Cli::parse();
    let command = cli.command.unwrap_or(Command::Edit { clip: None, face: None, map: None, play: false });
    let mut out = std::io::stdout().lock();
    match run(command, &mut out) {
        Ok(()) => 0,
        Err(f) => {
            let _ = out.flush();
            eprintln!("error: {}", error_chain(&f.error));
            f.code
        }
    }
}

/// An error and its causes on one line, `outer: cause: root`, leaving out a cause whose text
/// the message before it already ends with (the typed errors that name their file say their
/// cause themselves).
fn error_chain(error: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if line.is_empty() {
            line = text;
        } else if !line.ends_with(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
    }
    line
}

/// Runs one command, writing results to `out`.
pub fn run(command: Command, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    match command {
        Command::ExportFap { clip, output, frames, layers } => export_fap(&clip, &output, frames, &layers, out),
        Command::Key { clip, layer, mode, channel, at, value, interp, remove } => {
            let edit = clip_cmds::KeyEdit { layer, mode, channel, at_secs: at, value, interp, remove };
            clip_cmds::key(&clip, &edit, out)
        }
        Command::Emotion { input, gamma, list } => emotion(&input, gamma, list, out),
        Command::Info { file } => info(&file, out),
        Command::Check { clip } => check(&clip, out),
        Command::ImportPhonemes { clip, file, fps, tier } => {
            import_phonemes_cmd(&clip, &file, fps, tier.as_deref(), out)
        }
        Command::ExportPhonemes { clip, output, format } => export_phonemes_cmd(&clip, &output, format.as_deref(), out),
        Command::Say { text, output, emotion, intensity, voice } => {
            say(&text, &output, &emotion, intensity, &voice, out)
        }
        Command::Lipsync { audio, text, text_file, output, fps, no_adapt, words_out } => {
            let options = LipsyncOptions { adapt_to_voice: !no_adapt };
            let transcript = match (text, text_file) {
                (Some(t), _) => Some(t),
                (None, Some(f)) => Some(read_text(&f)?),
                (None, None) => None,
            };
            lipsync_cmd(&audio, transcript, &output, fps, words_out.as_deref(), options, out)
        }
        Command::EvalLipsync { dir, mode, per_file, save_hypotheses, no_adapt } => {
            let options = LipsyncOptions { adapt_to_voice: !no_adapt };
            eval_lipsync_cmd(&dir, &mode, per_file, save_hypotheses.as_deref(), options, out)
        }
        Command::FaceInfo { obj, map } => face_info(&obj, map.as_deref(), out),
        Command::FaceCheck { head, map, all } => face_check(&head, map.as_deref(), all, out),
        Command::FaceGuess { head, output, compare } => face_guess(&head, &output, compare.as_deref(), out),
        Command::Render { clip, output, face: FaceArgs { face, map }, size, frames, fap, layers } => {
            let (face, map) = face_of_clip(&clip, face, map)?;
            render_cmd(&clip, &output, &face, map.as_deref(), size, frames, fap.as_deref(), &layers, out)
        }
        Command::Export { clip, output, face: FaceArgs { face, map }, layers } => {
            let given = face.is_some();
            let face = face_of_clip(&clip, face, map)?;
            export_cmd::export(&clip, &output, face, given, &layers, out)
        }
        Command::FaceRig { obj, map, output } => face_rig(&obj, &map, &output, out),
        Command::ExportHead { head, map, arkit: _, output } => {
            let map = map.unwrap_or_else(|| head.with_extension("fp.json"));
            export_cmd::export_head(&head, &map, &output, out)
        }
        Command::MakeHead { density, output } => make_head(&density, &output, out),
        Command::Edit { clip, face, map, play } => {
            let options = crate::ui::AppOptions { clip, face: face.zip(map), play, ..Default::default() };
            crate::ui::run_app(options).map_err(Failure::runtime)
        }
        Command::FaceRender { obj, map, faps, emotion, contact_sheet, intensities, size, output } => {
            let sheet = match (contact_sheet, intensities) {
                (false, _) => None,
                (true, None) => Some(Sheet::Emotions),
                (true, Some(list)) => Some(Sheet::Intensities(parse_intensities(&list)?)),
            };
            face_render(&obj, map.as_deref(), &faps, emotion.as_deref(), sheet, size, &output, out)
        }
        Command::FacePose { obj, map, faps, emotion, clip, frame, output } => {
            let pose = match (emotion, clip) {
                (Some(e), _) => emotion_frame(&e)?,
                (None, Some(c)) => {
                    let (_, synth) = load_synth(&c)?;
                    if frame >= synth.frame_count() {
                        return Err(Failure::bad_input(anyhow!(
                            "frame {frame} is past the clip's last frame {}",
                            synth.frame_count() - 1
                        )));
                    }
                    synth.frame(frame)
                }
                (None, None) => crate::mpeg4::FapFrame::NEUTRAL,
            };
            face_pose(&obj, &map, &faps, pose, &output, out)
        }
        Command::Format { clip, output } => {
            let loaded = load_clip(&clip)?;
            let target = output.unwrap_or(clip);
            crate::clip::save_clip(&target, &loaded.clip)?;
            write_out(out, &format!("wrote {}\n", target.display()))
        }
    }
}

/// The face given (its map given or beside it), else the one the clip names (its map beside
/// it), else the bundled head.
fn face_of_clip(
    clip: &Path,
    face: Option<PathBuf>,
    map: Option<PathBuf>,
) -> Result<(PathBuf, Option<PathBuf>), Failure> {
    Ok(match face {
        Some(f) => (f, map),
        None => match load_clip(clip)?.clip.face {
            Some(f) => {
                let obj = clip.parent().unwrap_or(Path::new(".")).join(f);
                (obj, None)
            }
            None => {
                let (obj, map) = crate::assets::bundled_face();
                (obj, Some(map))
            }
        },
    })
}

/// Opens a face for drawing (see `FaceView::open`), its notes on standard error.
fn open_face(face: &Path, map: Option<&Path>) -> Result<crate::render::OpenedFace, Failure> {
    let opened = crate::render::FaceView::open(face, map).map_err(|e| Failure::bad_input(anyhow!(e)))?;
    for note in &opened.notes {
        eprintln!("note: {}: {note}", face.display());
    }
    Ok(opened)
}

/// Names, on standard error, the layers' channels a face does not move: the keys stay in the
/// clip (another face may move them), but this face will not show them.
fn warn_unmoved(layers: &[crate::clip::layers::Layer], view: &crate::render::FaceView) {
    for channel in crate::clip::layers::channels_not_moved(layers, &view.rig.moved_faps()) {
        eprintln!("warning: {channel}: this face does not move it (the keys are kept)");
    }
}

fn write_out(out: &mut dyn std::io::Write, text: &str) -> Result<(), Failure> {
    out.write_all(text.as_bytes()).context("could not write to standard output").map_err(Failure::runtime)
}

/// Loads and compiles a clip.
pub fn load_synth(path: &Path) -> Result<(LoadedClip, Synthesizer), Failure> {
    let loaded = load_clip(path)?;
    let synth = Synthesizer::new(&loaded.clip, &loaded.phonemes)
        .with_context(|| format!("cannot synthesise {}", path.display()))
        .map_err(Failure::bad_input)?;
    Ok((loaded, synth))
}

/// Loads and compiles a clip carrying the layers a `--layers` argument picks (`all`, `none` or
/// names); a name the clip lacks is bad input.
pub fn load_synth_layers(path: &Path, layers: &str) -> Result<(LoadedClip, Synthesizer), Failure> {
    use crate::synth::layers::LayerPick;
    let (loaded, synth) = load_synth(path)?;
    let pick = LayerPick::parse(layers);
    let missing = pick.missing(&loaded.clip.layers);
    if !missing.is_empty() {
        let have: Vec<&str> = loaded.clip.layers.iter().map(|l| l.name.as_str()).collect();
        return Err(Failure::bad_input(anyhow!(
            "--layers: {} has no layer named {} (its layers: {})",
            path.display(),
            missing.join(", "),
            if have.is_empty() { "none".to_string() } else { have.join(", ") }
        )));
    }
    let synth = synth.with_layers(&loaded.clip, &pick);
    Ok((loaded, synth))
}

pub use crate::export::fap::{fap_file_of, fap_records};

/// An `--emotion` argument: four numbers "x y z w", or any emotion name.
fn emotion_arg(emotion: &str) -> Result<crate::clip::EmotionSpec, Failure> {
    use crate::clip::EmotionSpec;
    let numbers: Vec<f64> = emotion.split_whitespace().filter_map(|s| s.parse().ok()).collect();
    if numbers.len() == 4 && emotion.split_whitespace().count() == 4 {
        return Ok(EmotionSpec::Vector([numbers[0], numbers[1], numbers[2], numbers[3]]));
    }
    parse_name(emotion).map_err(|e| Failure::bad_input(anyhow!("--emotion: {e}")))?;
    Ok(EmotionSpec::Named(emotion.trim().to_string()))
}

/// The FAP frame of an emotion alone (the clip machinery with one long episode, no speech, no
/// non-verbal motion), sampled in its sustain.
fn emotion_frame(emotion: &str) -> Result<crate::mpeg4::FapFrame, Failure> {
    use crate::clip::{Clip, Episode};
    let spec = emotion_arg(emotion)?;
    let mut clip = Clip::new(25.0);
    clip.nonverbal.blinks = false;
    clip.nonverbal.gaze = false;
    clip.nonverbal.head_motion = 0.0;
    clip.episodes.push(Episode::at(spec, 0.0, 0.01, 2.0, 0.01));
    let synth = Synthesizer::new(&clip, &[]).map_err(|e| Failure::bad_input(anyhow!("--emotion: {e}")))?;
    Ok(synth.frame(25))
}

/// A contact sheet's layout.
pub(crate) enum Sheet {
    /// The eight basic emotions at intensity 1, 4x2.
    Emotions,
    /// A row per intensity: the neutral face, then the eight.
    Intensities(Vec<f32>),
}

/// "0.3,0.6,1": intensities in (0, 3], at most 8.
fn parse_intensities(list: &str) -> Result<Vec<f32>, Failure> {
    let values: Vec<f32> = list
        .split(',')
        .map(|item| {
            item.trim().parse::<f32>().ok().filter(|a| *a > 0.0 && *a <= 3.0).ok_or_else(|| {
                Failure::bad_input(anyhow!("--intensities: '{}' is not an intensity in (0, 3]", item.trim()))
            })
        })
        .collect::<Result<_, _>>()?;
    if values.len() > 8 {
        return Err(Failure::bad_input(anyhow!("--intensities: at most 8 rows, got {}", values.len())));
    }
    Ok(values)
}

/// Adds "FAP=VALUE,..." settings to a frame.
fn apply_fap_list(frame: &mut crate::mpeg4::FapFrame, faps: &str) -> Result<(), Failure> {
    for item in faps.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let bad = || Failure::bad_input(anyhow!("--faps: '{item}' is not FAP=VALUE (e.g. 3=600)"));
        let (n, v) = item.split_once('=').ok_or_else(bad)?;
        let id = n.trim().parse::<u8>().ok().and_then(FapId::new).filter(|f| !f.is_high_level()).ok_or_else(bad)?;
        let v: f32 = v.trim().parse().ok().filter(|v: &f32| v.is_finite()).ok_or_else(bad)?;
        frame.set(id, v);
    }
    Ok(())
}

/// Reads a mesh and its feature-point map.
fn load_face(obj: &Path, map: &Path) -> Result<(crate::face::ObjMesh, crate::face::FeaturePointMap), Failure> {
    let mesh = crate::face::read_mesh(obj).map_err(|e| Failure::bad_input(anyhow!(e)))?;
    let fp = load_map(map, &mesh)?;
    Ok((mesh, fp))
}

/// Reads a feature-point map and fits it to `mesh` (a note when its points were found again).
fn load_map(map: &Path, mesh: &crate::face::ObjMesh) -> Result<crate::face::FeaturePointMap, Failure> {
    let fp = crate::face::FeaturePointMap::parse(&read_text(map)?)
        .map_err(|e| Failure::bad_input(anyhow!("{}: {e}", map.display())))?;
    let (fp, note) = fp.fitted_to(mesh).map_err(|e| Failure::bad_input(anyhow!("{}: {e}", map.display())))?;
    if let Some(note) = note {
        eprintln!("note: {}: {note}", map.display());
    }
    Ok(fp)
}
