//! The command line: `export-fap`, `emotion`, `info`, `check`. Parses arguments with clap, turns
//! library errors into messages with context, and maps failures to exit codes: 0 ok, 1 runtime
//! error (I/O, synthesis), 2 bad input (invalid files or arguments).

use crate::clip::io::{ClipError, LoadedClip, load_clip};
use crate::emotion::{Axis, EmotionVector, Hypercube, name_of, names, parse_name};
use crate::files::{FileError, read_text, write_atomic_with};
use crate::mpeg4::{FapFile, FapId, FapWriter};
use crate::speech::lipsync::LipsyncOptions;
use crate::synth::Synthesizer;
use anyhow::{Context as _, anyhow};
use clap::{Parser, Subcommand};
use std::io::Write as _;
use std::path::{Path, PathBuf};

mod export_cmd;

/// DynaFeX: emotional, lip-synced MPEG-4 talking heads.
#[derive(Debug, Parser)]
#[command(name = "dynafex", version, about, long_about = None)]
pub struct Cli {
    /// What to do; without a command the editor opens on the bundled demo clip.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The face a clip is drawn or exported on.
#[derive(Debug, clap::Args)]
pub struct FaceArgs {
    /// The face mesh (OBJ or glTF; a GLB blendshape rig needs no map); the clip's face, else the
    /// bundled MakeHuman head, when not given.
    #[arg(long)]
    pub face: Option<PathBuf>,
    /// Its feature-point map (default: FACE with the extension .fp.json, when there).
    #[arg(long, requires = "face")]
    pub map: Option<PathBuf>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Synthesise a clip and write its frames as an MPEG-4 ASCII FAP file (version 2.1).
    ExportFap {
        /// The clip script (.toml).
        clip: PathBuf,
        /// Output .fap file (written atomically).
        #[arg(short, long)]
        output: PathBuf,
        /// Only frames A..B (end exclusive), e.g. 0..250.
        #[arg(long, value_parser = parse_range)]
        frames: Option<(u64, u64)>,
    },
    /// Name an emotion vector ("emotion 0.8 0 1 0") or give the vector of a name ("emotion love").
    #[command(allow_negative_numbers = true)]
    Emotion {
        /// Four axis values x y z w (joy/sadness, anger/fear, trust/disgust, surprise/anticipation),
        /// or an emotion name.
        #[arg(required_unless_present = "list", num_args = 1..)]
        input: Vec<String>,
        /// Hypercube bound g used to check the vector.
        #[arg(long, default_value_t = crate::emotion::DEFAULT_GAMMA)]
        gamma: f64,
        /// List every name of Tables 1 and 2 with its vector.
        #[arg(long)]
        list: bool,
    },
    /// Summarise a clip script or a .fap file.
    Info {
        /// A .toml clip or a .fap file.
        file: PathBuf,
    },
    /// Validate a clip: errors (exit 2) and lint warnings such as emotional instability.
    Check {
        /// The clip script.
        clip: PathBuf,
    },
    /// Put a phoneme track into a clip: Rhubarb TSV/JSON/XML, Papagayo/Moho .dat, Praat TextGrid
    /// (MFA), HTK/festival .lab or `start end phone` TSV. The clip is saved atomically.
    ImportPhonemes {
        /// The clip script to update.
        clip: PathBuf,
        /// The phoneme file (format from its extension).
        file: PathBuf,
        /// Frame rate of Moho frame numbers (default: the clip's fps).
        #[arg(long)]
        fps: Option<f64>,
        /// TextGrid tier to read (default: "phones", else the first interval tier).
        #[arg(long)]
        tier: Option<String>,
    },
    /// Write a clip's phoneme track in any format import-phonemes reads: TSV (start_s end_s
    /// PHONE), JSON, Moho .dat, Rhubarb TSV/JSON/XML, Praat TextGrid or HTK .lab.
    ExportPhonemes {
        /// The clip script.
        clip: PathBuf,
        /// Output file (written atomically); its extension picks the format unless --format does.
        #[arg(short, long)]
        output: PathBuf,
        /// tsv, json, rhubarb-tsv, rhubarb-json, rhubarb-xml, moho, textgrid or lab (Rhubarb's
        /// TSV and JSON share their extensions with ours, so they are asked for by name).
        #[arg(long)]
        format: Option<String>,
    },
    /// Make a talking-head clip from text with espeak-ng: DIR/clip.toml, DIR/speech.wav and exact
    /// phoneme timings, with an emotion over the whole line.
    Say {
        /// What to say.
        text: String,
        /// Output folder (created if missing).
        #[arg(short, long)]
        output: PathBuf,
        /// The emotion: a name ("joy", "mild love") or a vector "x y z w".
        #[arg(long, default_value = "serenity")]
        emotion: String,
        /// Scales the emotion.
        #[arg(long, default_value_t = 1.0)]
        intensity: f64,
        /// espeak-ng voice.
        #[arg(long, default_value = "en-us")]
        voice: String,
    },
    /// Timed phonemes from speech with PocketSphinx: forced alignment of a transcript, or word
    /// recognition then alignment without one. Writes TSV (start_s end_s PHONE), JSON or Moho .dat.
    Lipsync {
        /// WAV, MP3, Ogg Vorbis or FLAC.
        audio: PathBuf,
        /// The transcript.
        #[arg(long, conflicts_with = "text_file")]
        text: Option<String>,
        /// A file holding the transcript.
        #[arg(long)]
        text_file: Option<PathBuf>,
        /// Output .tsv, .json or .dat (written atomically).
        #[arg(short, long)]
        output: PathBuf,
        /// Frame rate of a .dat output.
        #[arg(long, default_value_t = 24.0)]
        fps: f64,
        /// Without a transcript, recognise with the acoustic model as it is, instead of adapting
        /// it to the voice first (a sixth less time on a sentence, less accurate).
        #[arg(long)]
        no_adapt: bool,
        /// Without a transcript, also write the words heard to this text file: a draft
        /// transcript to correct and pass back with --text-file, so that the phonemes follow
        /// the words.
        #[arg(long, conflicts_with_all = ["text", "text_file"])]
        words_out: Option<PathBuf>,
    },
    /// Score lip-sync against ground truth: every sNN.wav under DIR with sNN.arpa.tsv (and
    /// sNN.txt for the transcript mode). Prints frame accuracy in viseme space, silence accuracy,
    /// median boundary error and real-time factor.
    EvalLipsync {
        /// The evaluation folder.
        dir: PathBuf,
        /// transcript (forced alignment of sNN.txt), recognition (no transcript) or both.
        #[arg(long, default_value = "both")]
        mode: String,
        /// Also list every file's scores, to find the ones that go wrong.
        #[arg(long)]
        per_file: bool,
        /// Also write every hypothesis, as DIR/<set>/sNN.<mode>.tsv, to compare with its truth.
        #[arg(long, value_name = "DIR")]
        save_hypotheses: Option<PathBuf>,
        /// Recognise without adapting the acoustic model to each voice (see `lipsync --no-adapt`).
        #[arg(long)]
        no_adapt: bool,
    },
    /// Summarise a face mesh (OBJ) and, with its feature-point map, the FAPUs measured on it.
    FaceInfo {
        /// The face mesh (OBJ, or glTF: its morph targets, and how DynaFeX finds its face).
        obj: PathBuf,
        /// Feature-point map JSON (`{"2.1": vertex, ...}`).
        #[arg(long)]
        map: Option<PathBuf>,
    },
    /// Pose a face mesh with FAP values and write the deformed mesh as OBJ (to check a rig).
    FacePose {
        /// The OBJ file.
        obj: PathBuf,
        /// Its feature-point map.
        #[arg(long)]
        map: PathBuf,
        /// FAP values, e.g. "3=600,12=200,19=1024" (FAP number = value in FAPU).
        #[arg(long, default_value = "", required_unless_present_any = ["emotion", "clip"])]
        faps: String,
        /// Pose the face with an emotion instead: a name or "x y z w" (no speech, no motion).
        #[arg(long, conflicts_with = "clip")]
        emotion: Option<String>,
        /// Pose the face with a frame of a clip.
        #[arg(long)]
        clip: Option<PathBuf>,
        /// The clip's frame number.
        #[arg(long, default_value_t = 0)]
        frame: u64,
        /// Output OBJ (written atomically).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Render a face mesh posed by FAPs, an emotion or a clip frame to PNG (wgpu; software Vulkan
    /// works). `--contact-sheet` draws the eight basic emotions at intensity 1 instead.
    FaceRender {
        /// The face mesh (OBJ or glTF; a GLB blendshape rig needs no map).
        obj: PathBuf,
        /// Its feature-point map (default: OBJ with the extension .fp.json, when there).
        #[arg(long)]
        map: Option<PathBuf>,
        /// FAP values, e.g. "3=600,12=200".
        #[arg(long, default_value = "")]
        faps: String,
        /// An emotion name or "x y z w".
        #[arg(long)]
        emotion: Option<String>,
        /// The eight basic emotions in a 4x2 sheet.
        #[arg(long)]
        contact_sheet: bool,
        /// Image size, WxH.
        #[arg(long, default_value = "512x512", value_parser = parse_size)]
        size: (u32, u32),
        /// Output PNG (written atomically).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Render a clip to a PNG sequence (OUT is a folder) or an MP4 with the clip's audio (OUT ends
    /// in .mp4; needs ffmpeg on PATH), on a face mesh made compliant by its feature-point map.
    Render {
        /// The clip script.
        clip: PathBuf,
        /// Output folder for frame_00000.png ..., or a .mp4 file.
        #[arg(short, long)]
        output: PathBuf,
        /// The face to draw the clip on.
        #[command(flatten)]
        face: FaceArgs,
        /// Image size, WxH.
        #[arg(long, default_value = "512x512", value_parser = parse_size)]
        size: (u32, u32),
        /// Only frames A..B (end exclusive), so a render farm can split a clip.
        #[arg(long, value_parser = parse_range)]
        frames: Option<(u64, u64)>,
        /// Render this .fap file instead of synthesising the clip (its frame rate is used).
        #[arg(long)]
        fap: Option<PathBuf>,
    },
    /// Export a clip's animation for other tools, by OUT's extension: .glb (the face with a morph
    /// target per FAP direction, eyes and head as turning nodes, one animation; the clip's audio
    /// beside it as OUT.wav), .json (Audio2Face blendshape curves) or .csv (Live Link Face).
    Export {
        /// The clip script.
        clip: PathBuf,
        /// Output .glb, .json or .csv (written atomically).
        #[arg(short, long)]
        output: PathBuf,
        /// The face (.json and .csv curves are solved on it when it is a blendshape rig).
        #[command(flatten)]
        face: FaceArgs,
    },
    /// Bake an MPEG-4 face (its FAP rig) into the 52 ARKit blendshapes as a GLB, so that any
    /// ARKit tool (and DynaFeX, as a blendshape rig) can drive it.
    ExportHead {
        /// The face mesh (OBJ or glTF).
        head: PathBuf,
        /// Its feature-point map (default: HEAD with the extension .fp.json).
        #[arg(long)]
        map: Option<PathBuf>,
        /// Bake the ARKit shapes (the only kind of head export so far; required).
        #[arg(long, required = true)]
        arkit: bool,
        /// Output .glb (written atomically).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Write a face's whole rig as a map file: its feature points, the vertices of every part
    /// and the influences of every FAP, to inspect and hand-tune, then load as the face's map.
    FaceRig {
        /// The OBJ file.
        obj: PathBuf,
        /// Its feature-point map.
        #[arg(long)]
        map: PathBuf,
        /// Output map (.fp.json), written atomically.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Generate the built-in head (mesh and feature-point map) into a folder, as committed under
    /// assets/faces/dynafex/.
    MakeHead {
        /// Density: `standard` (about 10k vertices) or `high` (about 100k).
        #[arg(long, default_value = "standard")]
        density: String,
        /// Output folder; DIR/dynafex_head.obj and .fp.json (or dynafex_head_100k.*) are written.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Open the editor and player (on the bundled demo clip when no clip is given).
    Edit {
        /// The clip script to open.
        clip: Option<PathBuf>,
        /// A face mesh (OBJ) to show instead of the bundled head.
        #[arg(long, requires = "map")]
        face: Option<PathBuf>,
        /// Its feature-point map.
        #[arg(long, requires = "face")]
        map: Option<PathBuf>,
        /// Start playing at once.
        #[arg(long)]
        play: bool,
    },
    /// Rewrite a clip script in its canonical form (the form the app saves).
    Format {
        /// The clip script.
        clip: PathBuf,
        /// Write here instead of replacing the clip (atomically).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("'{s}' is not WxH"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("'{w}' is not a width"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("'{h}' is not a height"))?;
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return Err(format!("{w}x{h}: sizes run from 16 to 8192 pixels"));
    }
    Ok((w, h))
}

fn parse_range(s: &str) -> Result<(u64, u64), String> {
    let (a, b) = s.split_once("..").ok_or_else(|| format!("'{s}' is not a range A..B"))?;
    let a: u64 = a.trim().parse().map_err(|_| format!("'{a}' is not a frame number"))?;
    let b: u64 = b.trim().parse().map_err(|_| format!("'{b}' is not a frame number"))?;
    if b <= a {
        return Err(format!("range {a}..{b} is empty"));
    }
    Ok((a, b))
}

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
        Command::ExportFap { clip, output, frames } => export_fap(&clip, &output, frames, out),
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
        Command::Render { clip, output, face: FaceArgs { face, map }, size, frames, fap } => {
            let (face, map) = face_of_clip(&clip, face, map)?;
            render_cmd(&clip, &output, &face, map.as_deref(), size, frames, fap.as_deref(), out)
        }
        Command::Export { clip, output, face: FaceArgs { face, map } } => {
            let given = face.is_some();
            let face = face_of_clip(&clip, face, map)?;
            export_cmd::export(&clip, &output, face, given, out)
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
        Command::FaceRender { obj, map, faps, emotion, contact_sheet, size, output } => {
            face_render(&obj, map.as_deref(), &faps, emotion.as_deref(), contact_sheet, size, &output, out)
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

pub use crate::export::fap::{fap_file_of, fap_records};

fn export_fap(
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

fn describe_vector(v: EmotionVector) -> String {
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

fn emotion(input: &[String], gamma: f64, list: bool, out: &mut dyn std::io::Write) -> Result<(), Failure> {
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

fn info(path: &Path, out: &mut dyn std::io::Write) -> Result<(), Failure> {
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

fn check(path: &Path, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    let (loaded, _) = load_synth(path)?;
    let mut s = String::new();
    for w in &loaded.warnings {
        s.push_str(&format!("warning: {w}\n"));
    }
    s.push_str(&format!("{}: ok ({} warnings)\n", path.display(), loaded.warnings.len()));
    write_out(out, &s)
}

fn phoneme_format(path: &Path) -> Result<crate::phonemes::PhonemeFormat, Failure> {
    crate::phonemes::PhonemeFormat::from_path(path).ok_or_else(|| {
        Failure::bad_input(anyhow!(
            "{}: unknown phoneme file type (expected .tsv, .txt, .json, .xml, .dat, .TextGrid or .lab)",
            path.display()
        ))
    })
}

fn import_phonemes_cmd(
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

fn export_phonemes_cmd(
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

fn say(
    text: &str,
    dir: &Path,
    emotion: &str,
    intensity: f64,
    voice: &str,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    use crate::clip::model::{Clip, Episode, PhonemeSegment, PhonemeTrack};
    use crate::mpeg4::viseme::arpabet_for_espeak_lossy;
    use crate::speech::tts::{TtsError, synthesize};
    let spec = emotion_arg(emotion)?;
    let utterance = synthesize(text, voice, 0.3).map_err(|e| match e {
        TtsError::BadText(_) | TtsError::UnknownVoice(_) => Failure::bad_input(e.into()),
        _ => Failure::runtime(e.into()),
    })?;
    // espeak symbols to ARPAbet; a symbol of two phones (an r-coloured vowel: `A@` AA R) gives
    // the vowel 60% of its time and the glide the rest, as the dev set's espeak truth does
    // ("dark" AA 127 ms, R 85 ms). An r-coloured vowel followed by espeak's linking r ("four
    // hours" f'o@r 'aU3z) is the vowel alone, the r being the R, as in the dev set's truth.
    let mapped: Vec<Vec<&str>> = utterance.phonemes.iter().map(|(_, _, sym)| arpabet_for_espeak_lossy(sym)).collect();
    let mut segments = Vec::new();
    for (k, (a, b, _)) in utterance.phonemes.iter().enumerate() {
        let mut phones = mapped[k].clone();
        let linking_r = mapped.get(k + 1).is_some_and(|next| next == &["R"]);
        if linking_r && phones.len() == 2 && phones[1] == "R" {
            phones.truncate(1);
        }
        let ends: Vec<f64> = match phones.len() {
            2 => vec![a + 0.6 * (b - a), *b],
            n => (1..=n).map(|k| a + (b - a) * k as f64 / n as f64).collect(),
        };
        let mut start = *a;
        for (p, end) in phones.iter().zip(ends) {
            segments.push(PhonemeSegment(start, end, p.to_string()));
            start = end;
        }
    }
    let duration = utterance.samples.len() as f64 / utterance.sample_rate as f64;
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
fn short_name(text: &str) -> String {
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

fn round_ms(t: f64) -> f64 {
    (t * 1000.0).round() / 1000.0
}

fn lipsync_failure(e: crate::speech::lipsync::LipsyncError) -> Failure {
    use crate::speech::lipsync::LipsyncError;
    use crate::speech::sphinx::SphinxError;
    match e {
        LipsyncError::Sphinx(SphinxError::NotInstalled(_)) | LipsyncError::Cancelled => Failure::runtime(e.into()),
        _ => Failure::bad_input(e.into()),
    }
}

fn run_lipsync(
    samples: &[f32],
    transcript: Option<&str>,
    options: LipsyncOptions,
) -> Result<Vec<crate::phonemes::TimedPhone>, Failure> {
    let never = std::sync::atomic::AtomicBool::new(false);
    crate::speech::lipsync::lipsync_with(samples, transcript, options, &mut |_| {}, &never)
        .map(|l| l.phones)
        .map_err(lipsync_failure)
}

fn lipsync_cmd(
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
    crate::speech::align::preload(transcript.is_some());
    let samples = crate::audio::read_for_analysis(audio).map_err(|e| match e {
        crate::audio::AudioError::Io { .. } => Failure::runtime(e.into()),
        _ => Failure::bad_input(e.into()),
    })?;
    let secs = samples.len() as f64 / crate::audio::ANALYSIS_RATE as f64;
    // A background job with a progress bar (shown on a terminal only); Ctrl-C cancels it and
    // nothing is written.
    let job = crate::speech::lipsync::LipsyncJob::spawn(samples, transcript, options)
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

fn eval_lipsync_cmd(
    dir: &Path,
    mode: &str,
    per_file: bool,
    save_hypotheses: Option<&Path>,
    options: LipsyncOptions,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    use crate::phonemes::eval::{Score, score};
    let modes: Vec<bool> = match mode {
        "transcript" => vec![true],
        "recognition" => vec![false],
        "both" => vec![true, false],
        other => return Err(Failure::bad_input(anyhow!("--mode {other}: expected transcript, recognition or both"))),
    };
    let mut wavs = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries =
            std::fs::read_dir(&d).with_context(|| format!("cannot read {}", d.display())).map_err(Failure::runtime)?;
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "wav") {
                let truth = p.with_extension("arpa.tsv");
                if truth.exists() {
                    wavs.push(p);
                }
            }
        }
    }
    wavs.sort();
    if wavs.is_empty() {
        return Err(Failure::bad_input(anyhow!("{}: no sNN.wav with a sNN.arpa.tsv beside it", dir.display())));
    }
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
            let truth_text = read_text(&wav.with_extension("arpa.tsv"))?;
            let truth = crate::phonemes::import_phonemes(&truth_text, crate::phonemes::PhonemeFormat::Tsv, 100.0, None)
                .map_err(|e| Failure::bad_input(e.with_path(&wav.with_extension("arpa.tsv")).into()))?;
            let transcript = if with_text { Some(read_text(&wav.with_extension("txt"))?) } else { None };
            let started = std::time::Instant::now();
            let samples = crate::audio::read_for_analysis(wav).map_err(|e| Failure::bad_input(e.into()))?;
            let hyp = run_lipsync(&samples, transcript.as_deref(), options)?;
            let elapsed = started.elapsed().as_secs_f64();
            let s = score(&truth, &hyp);
            let audio_secs = samples.len() as f64 / 16_000.0;
            let name = wav.strip_prefix(dir).unwrap_or(wav).with_extension("");
            if let Some(save_dir) = save_hypotheses {
                let path = save_dir.join(&name).with_extension(format!("{mode_name}.tsv"));
                let text = crate::phonemes::export_phonemes(&hyp, crate::phonemes::PhonemeFormat::Tsv, 100.0)
                    .map_err(|e| Failure::runtime(anyhow!(e)))?;
                if let Some(parent) = path.parent() {
                    std::fs::create_dir_all(parent)
                        .with_context(|| format!("cannot create {}", parent.display()))
                        .map_err(Failure::runtime)?;
                }
                crate::files::write_atomic(&path, text.as_bytes())?;
            }
            files_report.push_str(&format!(
                "| {mode_name} | {} | {} |\n",
                name.display(),
                row(&s, elapsed, audio_secs)
            ));
            let set =
                wav.parent().and_then(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            for key in [set, "pooled".to_string()] {
                let g = groups.entry(key).or_default();
                g.0.add(&s);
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

fn face_info(obj: &Path, map: Option<&Path>, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    use crate::face::{FeaturePointMap, parse_obj};
    let is_gltf = obj.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"));
    let (mesh, scene) = if is_gltf {
        let scene = crate::face::read_gltf_scene(obj).map_err(|e| Failure::bad_input(e.into()))?;
        (scene.mesh.clone(), Some(scene))
    } else {
        let text = read_text(obj)?;
        (parse_obj(&text).map_err(|e| Failure::bad_input(e.with_path(obj).into()))?, None)
    };
    let mut s = format!("{}: {} vertices, {} triangles\n", obj.display(), mesh.positions.len(), mesh.triangles.len());
    for g in &mesh.groups {
        s.push_str(&format!(
            "  group {:<16} {:>6} triangles {:>6} vertices\n",
            g.name,
            g.triangles.len(),
            mesh.group_vertices(&g.name).len()
        ));
    }
    if let Some(map_path) = map {
        let map_text = read_text(map_path)?;
        let located = |e: crate::face::FaceError| match e {
            crate::face::FaceError::Map(se) => Failure::bad_input(se.with_path(map_path).into()),
            other => Failure::bad_input(anyhow!("{}: {other}", map_path.display())),
        };
        let fp = FeaturePointMap::parse(&map_text).map_err(located)?;
        fp.validate(&mesh).map_err(located)?;
        s.push_str(&format!("  feature points: {} of 84\n", fp.points.len()));
        let f = fp.measure_fapu(&mesh).map_err(located)?;
        s.push_str(&format!(
            "  FAPU reference distances: ES0 {:.4}  IRISD0 {:.4}  ENS0 {:.4}  MNS0 {:.4}  MW0 {:.4}\n",
            f.es0, f.irisd0, f.ens0, f.mns0, f.mw0
        ));
    }
    if let Some(scene) = scene {
        for n in &scene.notices {
            s.push_str(&format!("  note: {n}\n"));
        }
        if !scene.targets.is_empty() {
            let names: Vec<&str> = scene.targets.iter().map(|t| t.name.as_str()).collect();
            let arkit = names.iter().filter(|n| crate::blendshape::arkit_index(n).is_some()).count();
            s.push_str(&format!("  morph targets: {} ({arkit} ARKit-named)\n", names.len()));
            if map.is_none() {
                // What DynaFeX finds when it drives the file as a blendshape rig.
                match crate::face::BlendRig::new(&mesh, scene.targets.clone(), None) {
                    Ok(rig) => {
                        s.push_str(&format!("  as a blendshape rig: {} feature points found\n", rig.placements.len()));
                        for p in &rig.placements {
                            s.push_str(&format!("    {:<5} vertex {:>7}  {}\n", p.point.to_string(), p.vertex, p.how));
                        }
                        let f = rig.fapu;
                        s.push_str(&format!(
                            "  FAPU measured on them: ES0 {:.4}  IRISD0 {:.4}  ENS0 {:.4}  MNS0 {:.4}  MW0 {:.4}\n",
                            f.es0, f.irisd0, f.ens0, f.mns0, f.mw0
                        ));
                        if !rig.missing.is_empty() {
                            s.push_str(&format!("  ARKit shapes it lacks: {}\n", rig.missing.join(", ")));
                        }
                    }
                    Err(e) => s.push_str(&format!("  not drivable as a blendshape rig without a map: {e}\n")),
                }
            }
        }
    }
    write_out(out, &s)
}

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
    let fp = crate::face::FeaturePointMap::parse(&read_text(map)?)
        .map_err(|e| Failure::bad_input(anyhow!("{}: {e}", map.display())))?;
    let (fp, note) = fp.fitted_to(&mesh).map_err(|e| Failure::bad_input(anyhow!("{}: {e}", map.display())))?;
    if let Some(note) = note {
        eprintln!("note: {}: {note}", map.display());
    }
    Ok((mesh, fp))
}

#[allow(clippy::too_many_arguments)] // one per command-line option
fn face_render(
    obj: &Path,
    map: Option<&Path>,
    faps: &str,
    emotion: Option<&str>,
    contact_sheet: bool,
    (width, height): (u32, u32),
    output: &Path,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    use crate::render::{FaceRenderer, GpuContext};
    let view = open_face(obj, map)?.view;
    let gpu = GpuContext::new_headless().map_err(|e| Failure::runtime(e.into()))?;
    let mut renderer = FaceRenderer::new(&gpu, width, height);
    let image = if contact_sheet {
        let names = ["joy", "sadness", "anger", "fear", "disgust", "surprise", "trust", "anticipation"];
        let mut sheet = image::RgbaImage::new(width * 4, height * 2);
        for (k, name) in names.iter().enumerate() {
            let tile =
                view.render(&gpu, &mut renderer, &emotion_frame(name)?).map_err(|e| Failure::runtime(e.into()))?;
            image::imageops::overlay(&mut sheet, &tile, (k as u32 % 4 * width) as i64, (k as u32 / 4 * height) as i64);
        }
        sheet
    } else {
        let mut frame = match emotion {
            Some(e) => emotion_frame(e)?,
            None => crate::mpeg4::FapFrame::NEUTRAL,
        };
        apply_fap_list(&mut frame, faps)?;
        view.render(&gpu, &mut renderer, &frame).map_err(|e| Failure::runtime(e.into()))?
    };
    let mut png = Vec::new();
    image::DynamicImage::ImageRgba8(image)
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .context("encoding the PNG")
        .map_err(Failure::runtime)?;
    crate::files::write_atomic(output, &png)?;
    let what = if contact_sheet { "8 emotions" } else { "1 pose" };
    write_out(out, &format!("wrote {} ({what} on {})\n", output.display(), gpu.adapter_name))
}

fn make_head(density: &str, dir: &Path, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    use crate::face::generator::{HeadDensity, generate_head};
    let density = match density {
        "standard" => HeadDensity::Standard,
        "high" => HeadDensity::High,
        other => return Err(Failure::bad_input(anyhow!("--density {other}: expected standard or high"))),
    };
    let (mesh, map) = generate_head(density);
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create {}", dir.display()))
        .map_err(Failure::runtime)?;
    let obj = dir.join(format!("{}.obj", density.file_stem()));
    let fp = dir.join(format!("{}.fp.json", density.file_stem()));
    crate::files::write_atomic(&obj, mesh.write_with_positions(&mesh.positions).as_bytes())?;
    crate::files::write_atomic(&fp, map.to_json().as_bytes())?;
    write_out(
        out,
        &format!(
            "wrote {} ({} vertices, {} triangles) and {} ({} feature points)\n",
            obj.display(),
            mesh.positions.len(),
            mesh.triangles.len(),
            fp.display(),
            map.points.len()
        ),
    )
}

fn face_rig(obj: &Path, map: &Path, output: &Path, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    let (mesh, fp) = load_face(obj, map)?;
    let rig =
        crate::face::FaceRig::new(&mesh, &fp).map_err(|e| Failure::bad_input(anyhow!("{}: {e}", map.display())))?;
    let written = rig.to_map(&fp).with_positions(&mesh);
    crate::files::write_atomic(output, written.to_json().as_bytes())?;
    let influences: usize = written.influences.values().map(Vec::len).sum();
    write_out(
        out,
        &format!(
            "wrote {} feature points, {} parts and {} FAP columns ({influences} influences) to {}\n",
            written.points.len(),
            written.parts.len(),
            written.influences.len(),
            output.display()
        ),
    )
}

fn face_pose(
    obj: &Path,
    map: &Path,
    faps: &str,
    base: crate::mpeg4::FapFrame,
    output: &Path,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    use crate::face::FaceRig;
    let mut frame = base;
    apply_fap_list(&mut frame, faps)?;
    let (mesh, fp) = load_face(obj, map)?;
    let rig = FaceRig::new(&mesh, &fp).map_err(|e| Failure::bad_input(anyhow!("{}: {e}", map.display())))?;
    let mut posed = Vec::new();
    rig.deform(&frame, &mut posed);
    crate::files::write_atomic(output, mesh.write_with_positions(&posed).as_bytes())?;
    write_out(
        out,
        &format!(
            "wrote {} ({} FAPs set, {} influences in the rig)\n",
            output.display(),
            frame.mask.count(),
            rig.influence_count()
        ),
    )
}

#[allow(clippy::too_many_arguments)] // one per command-line option
fn render_cmd(
    clip: &Path,
    output: &Path,
    face: &Path,
    map: Option<&Path>,
    (width, height): (u32, u32),
    frames: Option<(u64, u64)>,
    fap: Option<&Path>,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    use crate::render::GpuContext;
    use std::sync::atomic::{AtomicBool, Ordering};
    let (loaded, synth) = load_synth(clip)?;
    // Frames come from the clip, or from a .fap file made by any MPEG-4 system.
    let fap_file = match fap {
        Some(p) => Some(FapFile::parse(&read_text(p)?).map_err(|e| Failure::bad_input(e.with_path(p).into()))?),
        None => None,
    };
    let (fps, total) = match &fap_file {
        Some(f) => (f.fps, f.frames.len() as u64),
        None => (synth.fps(), synth.frame_count()),
    };
    let (a, b) = frames.unwrap_or((0, total));
    let b = b.min(total);
    if a >= b {
        return Err(Failure::bad_input(anyhow!("no frames to render in {a}..{b} (the clip has {total})")));
    }
    let view = open_face(face, map)?.view;
    let gpu = GpuContext::new_headless().map_err(|e| Failure::runtime(e.into()))?;
    let cancel = std::sync::Arc::new(AtomicBool::new(false));
    let flag = cancel.clone();
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    let bar = indicatif::ProgressBar::new(b - a);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames, eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message("render");
    let frame_at = |i: u64| match &fap_file {
        Some(f) => f.frames[i as usize].frame,
        None => synth.frame(i),
    };
    let audio = loaded.audio_path().filter(|p| p.exists() && fap_file.is_none());
    let job = crate::export::VideoExport {
        face: &view,
        size_px: (width, height),
        fps,
        frames: (a, b),
        output,
        audio: audio.as_deref(),
    };
    crate::export::export_video(&job, &gpu, &frame_at, &mut |done, _| bar.set_position(done), &cancel)
        .map_err(|e| Failure::runtime(e.into()))?;
    bar.finish_and_clear();
    write_out(
        out,
        &format!("rendered frames {a}..{b} ({:.2} s at {fps} fps) to {}\n", (b - a) as f64 / fps, output.display()),
    )
}
