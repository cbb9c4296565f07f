//! The command line's arguments (clap): every command, its options and their help.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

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
        /// Which channel layers the frames carry: `all` (as the editor shows them: unmuted, or
        /// only the soloed), `none` (the synthesis alone) or layer names, comma-separated.
        #[arg(long, default_value = "all")]
        layers: String,
    },
    /// Add or move a key on a channel layer (made on its first key), or remove one (--remove).
    /// The clip is rewritten atomically, and left untouched when the key is refused.
    #[command(allow_negative_numbers = true)]
    Key {
        /// The clip script.
        clip: PathBuf,
        /// The layer's name.
        #[arg(long)]
        layer: String,
        /// The layer's mode: additive (a new layer's default) or override.
        #[arg(long)]
        mode: Option<String>,
        /// The channel: a FAP's standard name (open_jaw, raise_l_i_eyebrow, head_yaw ...), fapN,
        /// gaze_yaw or gaze_pitch.
        #[arg(long)]
        channel: String,
        /// The key's time in seconds.
        #[arg(long)]
        at: f64,
        /// The key's value (FAPU for a FAP).
        #[arg(long, required_unless_present = "remove")]
        value: Option<f64>,
        /// How the curve runs from this key: constant, linear, bezier or auto (the default).
        #[arg(long)]
        interp: Option<String>,
        /// Remove the key at --at instead.
        #[arg(long, conflicts_with_all = ["value", "interp"])]
        remove: bool,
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
    /// Guess a head's 84 feature points from its geometry (y up, facing +z; eyeballs as loose
    /// pieces): a first placement to correct in the editor's feature-point window.
    FaceGuess {
        /// The head (OBJ, or glTF).
        head: PathBuf,
        /// The map to write (.fp.json, written atomically).
        #[arg(short, long)]
        output: PathBuf,
        /// A hand-placed map of the same head to measure the guess against.
        #[arg(long, value_name = "MAP")]
        compare: Option<PathBuf>,
    },
    /// Check a head before animating it: every FAP at its range's ends (stretch, folds, rigid
    /// parts, motion where it should be and nowhere else), and whether lids and lips close.
    /// Exits 1 when it finds a defect.
    FaceCheck {
        /// The head (OBJ, or glTF).
        head: PathBuf,
        /// Its feature-point map (default: HEAD.fp.json beside it).
        #[arg(long)]
        map: Option<PathBuf>,
        /// List every FAP checked, not only those with findings.
        #[arg(long)]
        all: bool,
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
    /// works). `--contact-sheet` draws the eight basic emotions at intensity 1 instead; with
    /// `--intensities`, one row per intensity: the neutral face, then the eight.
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
        /// With --contact-sheet: a row per intensity, e.g. "0.3,0.6,1", each the neutral face
        /// and joy, sadness, anger, fear, disgust, surprise, trust, anticipation.
        #[arg(long, requires = "contact_sheet")]
        intensities: Option<String>,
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
        /// Which channel layers the frames carry: `all` (as the editor shows them: unmuted, or
        /// only the soloed), `none` (the synthesis alone) or layer names, comma-separated.
        #[arg(long, default_value = "all")]
        layers: String,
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
        /// Which channel layers the frames carry: `all` (as the editor shows them: unmuted, or
        /// only the soloed), `none` (the synthesis alone) or layer names, comma-separated.
        #[arg(long, default_value = "all")]
        layers: String,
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

pub(super) fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("'{s}' is not WxH"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("'{w}' is not a width"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("'{h}' is not a height"))?;
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return Err(format!("{w}x{h}: sizes run from 16 to 8192 pixels"));
    }
    Ok((w, h))
}

pub(super) fn parse_range(s: &str) -> Result<(u64, u64), String> {
    let (a, b) = s.split_once("..").ok_or_else(|| format!("'{s}' is not a range A..B"))?;
    let a: u64 = a.trim().parse().map_err(|_| format!("'{a}' is not a frame number"))?;
    let b: u64 = b.trim().parse().map_err(|_| format!("'{b}' is not a frame number"))?;
    if b <= a {
        return Err(format!("range {a}..{b} is empty"));
    }
    Ok((a, b))
}
