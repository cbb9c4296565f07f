//! The app: wires the document, the synthesizer, the transport, the face and the panels. Each
//! frame it (1) runs shortcuts and menu commands ([`AppCommand`]), (2) re-synthesises the
//! frames when the document's revision moved, (3) asks the transport where playback is and
//! picks that frame (the audio is the clock), and (4) lays out the panels, applying what they
//! return as [`EditCommand`]s on the document. Autosave and background jobs are polled here.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use eframe::egui;

use super::autosave::{self, Recovery};
use super::document::Document;
use super::file_dialog::{DialogResult, FileDialog, FilePurpose};
use super::inspector::{InspectorAction, InspectorInput, InspectorState};
use super::jobs::{Job, JobMessage, LipsyncTarget, segments_of, splice_phonemes};
use super::script_panel::ScriptPanel;
use super::theme::Theme;
use super::timeline::{
    Selection, TimelineAction, TimelineInput, TimelineState, TimelineView, edited_track, inline_track,
};
use super::viewport::{self, Orbit};
use crate::audio::{Audio, Peaks, peaks, read_audio};
use crate::clip::model::PhonemeTrack;
use crate::clip::{EditCommand, Episode};
use crate::face::FeaturePointMap;
use crate::mpeg4::{FapFile, FapFrame, FapId, PhoneAlphabet};
use crate::playback::{ClockKind, Transport, frame_index_at};
use crate::render::FaceView;
use crate::synth::Synthesizer;

const SETTINGS_KEY: &str = "dynafex-settings";

/// When `run_app` was entered: the first-frame time is measured from here.
static LAUNCHED: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
const AUTOSAVE_DELAY: Duration = Duration::from_secs(2);

/// Everything the user can ask for by menu or shortcut (edits of the clip are
/// [`EditCommand`]s; these are the app's verbs around them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AppCommand {
    /// A new, empty clip.
    New,
    /// Open a clip.
    Open,
    /// Save.
    Save,
    /// Save under a new name.
    SaveAs,
    /// Undo the last edit.
    Undo,
    /// Redo.
    Redo,
    /// Play or pause.
    PlayPause,
    /// Stop and go to the start.
    Stop,
    /// One frame back.
    PreviousFrame,
    /// One frame on.
    NextFrame,
    /// Ten frames back.
    BackTen,
    /// Ten frames on.
    ForwardTen,
    /// To the first frame.
    ToStart,
    /// To the last frame.
    ToEnd,
    /// Loop the selected range (or stop looping).
    ToggleLoop,
    /// Zoom the timeline in.
    ZoomIn,
    /// Zoom the timeline out.
    ZoomOut,
    /// Fit the clip in the timeline.
    ZoomFit,
    /// Delete the selected item.
    Delete,
    /// Add an emotion episode at the playhead.
    AddEpisode,
    /// Import audio and lip-sync it.
    ImportAudio,
    /// Lip-sync the clip's audio again with a transcript, starting from the words its phoneme
    /// track was made from (`PhonemeTrack::words`: the words heard, or the transcript given).
    LipsyncAgain,
    /// Re-run recognition on the selected range.
    RelipsyncRange,
    /// Import a phoneme file.
    ImportPhonemes,
    /// Play a `.fap` file.
    ImportFap,
    /// Back from a `.fap` file to the clip.
    CloseFap,
    /// Export `.fap`.
    ExportFap,
    /// Export the phoneme track.
    ExportPhonemes,
    /// Export video or PNGs.
    ExportVideo,
    /// Export the animation for other tools (glTF, ARKit curves).
    ExportAnimation,
    /// Export the face baked into ARKit's 52 blendshapes, for any ARKit tool.
    ExportArkitHead,
    /// Load another face.
    LoadFace,
    /// Switch to the built-in head (`assets/faces/dynafex`).
    UseBuiltinHead,
    /// Assign the face's feature points by clicking its vertices.
    AssignFeaturePoints,
    /// Light or dark.
    ToggleTheme,
    /// Show or hide the script editor.
    ToggleScript,
    /// Show the keyboard shortcuts.
    ShowShortcuts,
}

impl AppCommand {
    /// The keyboard shortcut, if any.
    pub fn shortcut(self) -> Option<egui::KeyboardShortcut> {
        use egui::{Key, KeyboardShortcut as S, Modifiers as M};
        let cs = M::COMMAND | M::SHIFT;
        Some(match self {
            AppCommand::New => S::new(M::COMMAND, Key::N),
            AppCommand::Open => S::new(M::COMMAND, Key::O),
            AppCommand::Save => S::new(M::COMMAND, Key::S),
            AppCommand::SaveAs => S::new(cs, Key::S),
            AppCommand::Undo => S::new(M::COMMAND, Key::Z),
            AppCommand::Redo => S::new(cs, Key::Z),
            AppCommand::PlayPause => S::new(M::NONE, Key::Space),
            AppCommand::Stop => S::new(M::NONE, Key::Escape),
            AppCommand::PreviousFrame => S::new(M::NONE, Key::ArrowLeft),
            AppCommand::NextFrame => S::new(M::NONE, Key::ArrowRight),
            AppCommand::BackTen => S::new(M::SHIFT, Key::ArrowLeft),
            AppCommand::ForwardTen => S::new(M::SHIFT, Key::ArrowRight),
            AppCommand::ToStart => S::new(M::NONE, Key::Home),
            AppCommand::ToEnd => S::new(M::NONE, Key::End),
            AppCommand::ToggleLoop => S::new(M::NONE, Key::L),
            AppCommand::ZoomIn => S::new(M::NONE, Key::Plus),
            AppCommand::ZoomOut => S::new(M::NONE, Key::Minus),
            AppCommand::ZoomFit => S::new(M::NONE, Key::F),
            AppCommand::Delete => S::new(M::NONE, Key::Delete),
            AppCommand::AddEpisode => S::new(M::NONE, Key::E),
            AppCommand::ImportAudio => S::new(M::COMMAND, Key::I),
            AppCommand::LipsyncAgain => S::new(cs, Key::I),
            AppCommand::ExportFap => S::new(M::COMMAND, Key::E),
            AppCommand::ToggleScript => S::new(M::COMMAND, Key::T),
            AppCommand::ShowShortcuts => S::new(M::NONE, Key::F1),
            _ => return None,
        })
    }

    /// Whether the shortcut is a plain key that a focused text field should get instead.
    fn is_plain_key(self) -> bool {
        self.shortcut().is_some_and(|s| s.modifiers.is_none() || s.modifiers == egui::Modifiers::SHIFT)
    }

    /// All commands, for the shortcut list.
    pub const ALL: [AppCommand; 37] = [
        AppCommand::New,
        AppCommand::Open,
        AppCommand::Save,
        AppCommand::SaveAs,
        AppCommand::Undo,
        AppCommand::Redo,
        AppCommand::PlayPause,
        AppCommand::Stop,
        AppCommand::PreviousFrame,
        AppCommand::NextFrame,
        AppCommand::BackTen,
        AppCommand::ForwardTen,
        AppCommand::ToStart,
        AppCommand::ToEnd,
        AppCommand::ToggleLoop,
        AppCommand::ZoomIn,
        AppCommand::ZoomOut,
        AppCommand::ZoomFit,
        AppCommand::Delete,
        AppCommand::AddEpisode,
        AppCommand::ImportAudio,
        AppCommand::LipsyncAgain,
        AppCommand::RelipsyncRange,
        AppCommand::ImportPhonemes,
        AppCommand::ImportFap,
        AppCommand::CloseFap,
        AppCommand::ExportFap,
        AppCommand::ExportPhonemes,
        AppCommand::ExportVideo,
        AppCommand::ExportAnimation,
        AppCommand::ExportArkitHead,
        AppCommand::LoadFace,
        AppCommand::UseBuiltinHead,
        AppCommand::AssignFeaturePoints,
        AppCommand::ToggleTheme,
        AppCommand::ToggleScript,
        AppCommand::ShowShortcuts,
    ];

    /// What the command does, for menus and the shortcut list.
    pub fn label(self) -> &'static str {
        match self {
            AppCommand::New => "New",
            AppCommand::Open => "Open…",
            AppCommand::Save => "Save",
            AppCommand::SaveAs => "Save As…",
            AppCommand::Undo => "Undo",
            AppCommand::Redo => "Redo",
            AppCommand::PlayPause => "Play/Pause",
            AppCommand::Stop => "Stop",
            AppCommand::PreviousFrame => "Previous frame",
            AppCommand::NextFrame => "Next frame",
            AppCommand::BackTen => "Back 10 frames",
            AppCommand::ForwardTen => "Forward 10 frames",
            AppCommand::ToStart => "To start",
            AppCommand::ToEnd => "To end",
            AppCommand::ToggleLoop => "Loop selected range",
            AppCommand::ZoomIn => "Zoom in",
            AppCommand::ZoomOut => "Zoom out",
            AppCommand::ZoomFit => "Fit clip",
            AppCommand::Delete => "Delete selected",
            AppCommand::AddEpisode => "Add episode at playhead",
            AppCommand::ImportAudio => "Import audio…",
            AppCommand::LipsyncAgain => "Lip-sync again with a transcript…",
            AppCommand::RelipsyncRange => "Re-run lip-sync on range",
            AppCommand::ImportPhonemes => "Import phonemes…",
            AppCommand::ImportFap => "Play FAP file…",
            AppCommand::CloseFap => "Back to clip",
            AppCommand::ExportFap => "Export FAP…",
            AppCommand::ExportPhonemes => "Export phonemes…",
            AppCommand::ExportVideo => "Export video/PNG…",
            AppCommand::ExportAnimation => "Export animation (glTF, ARKit curves)…",
            AppCommand::ExportArkitHead => "Export face as ARKit rig (GLB)…",
            AppCommand::LoadFace => "Load face…",
            AppCommand::UseBuiltinHead => "Use the built-in head",
            AppCommand::AssignFeaturePoints => "Assign feature points…",
            AppCommand::ToggleTheme => "Light/dark theme",
            AppCommand::ToggleScript => "Script editor",
            AppCommand::ShowShortcuts => "Keyboard shortcuts",
        }
    }
}

/// Settings kept between runs (with eframe's storage).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Light or dark.
    pub theme: Theme,
    /// Recently opened clips, newest first.
    pub recent: Vec<PathBuf>,
    /// Whether the script editor is shown.
    pub show_script: bool,
    /// Timeline zoom and scroll.
    pub timeline: TimelineView,
    /// Viewport camera.
    pub orbit: Orbit,
    /// Export size.
    pub export_size_px: (u32, u32),
    /// Show the UI's frame rate in the status bar.
    pub show_fps: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            theme: Theme::Dark,
            recent: Vec::new(),
            show_script: true,
            timeline: TimelineView::default(),
            orbit: Orbit::default(),
            export_size_px: (512, 512),
            show_fps: false,
        }
    }
}

/// How the app starts.
#[derive(Clone, Debug, Default)]
pub struct AppOptions {
    /// The clip to open (else the bundled demo).
    pub clip: Option<PathBuf>,
    /// A face: OBJ and feature-point map (else the bundled head).
    pub face: Option<(PathBuf, PathBuf)>,
    /// Where autosaves go (else the data folder).
    pub autosave_dir: Option<PathBuf>,
    /// Start playing at once.
    pub play: bool,
    /// No audio device (tests).
    pub no_audio: bool,
    /// Paint the background of every panel. A window does not need it for the timeline, the
    /// script text and the viewport (eframe clears it to their colour, see `clear_color`); a
    /// renderer that clears to transparent, as egui_kittest's, does.
    pub fill_panels: bool,
}

pub use crate::assets::{bundled, bundled_face, demo_clip};

/// A face as loaded: the mesh and map it came from, and the view to draw.
pub struct LoadedFace {
    /// The neutral mesh.
    pub mesh: Arc<crate::face::ObjMesh>,
    /// Its feature-point map (empty when there was none).
    pub map: FeaturePointMap,
    /// The rigged face (or the bare mesh when the map is missing or incomplete).
    pub view: FaceView,
    /// Why the face is not rigged, when it is not.
    pub unrigged_because: Option<String>,
}

/// Reads a face and rigs it: by its map, or (a glTF with morph targets and no map) as a
/// blendshape rig. A mesh whose map is missing or incomplete still loads, unrigged, so its
/// feature points can be assigned in the app.
pub fn load_face(obj: &Path, map: &Path) -> Result<LoadedFace, String> {
    let given = map.exists().then_some(map);
    let why = match FaceView::open(obj, given) {
        Ok(opened) => {
            return Ok(LoadedFace {
                mesh: Arc::new(opened.mesh),
                map: opened.map,
                view: opened.view,
                unrigged_because: None,
            });
        }
        Err(why) => why,
    };
    let is_gltf = obj.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"));
    // A blendshape rig that its shapes alone cannot place keeps them until a map is assigned.
    let (mesh, targets, colours) = if is_gltf {
        let scene = crate::face::read_gltf_scene(obj).map_err(|e| e.to_string())?;
        (Arc::new(scene.mesh), scene.targets, scene.colours)
    } else {
        (Arc::new(crate::face::read_mesh(obj)?), Vec::new(), None)
    };
    if mesh.positions.is_empty() || mesh.triangles.is_empty() {
        return Err(format!("{}: the mesh has no triangles", obj.display()));
    }
    // What of the map there is (a partial one) is where the feature-point editor starts.
    let fp = crate::files::read_text(map).ok().and_then(|t| FeaturePointMap::parse(&t).ok()).unwrap_or_default();
    Ok(LoadedFace {
        view: FaceView::unrigged_with(&mesh, targets, colours),
        mesh,
        map: fp,
        unrigged_because: Some(why),
    })
}

/// A message in the status bar.
#[derive(Clone, Debug)]
struct Status {
    text: String,
    error: bool,
    at: Instant,
}

/// Decoded audio of the clip, for playback and the waveform.
struct ClipAudio {
    path: PathBuf,
    audio: Audio,
    peaks: Peaks,
}

/// The first `max` of `words` (separated by spaces), with an ellipsis when there are more.
fn shortened_words(words: &str, max: usize) -> String {
    let all: Vec<&str> = words.split_whitespace().collect();
    if all.len() <= max { all.join(" ") } else { format!("{} …", all[..max].join(" ")) }
}

/// An audio import waiting for its optional transcript.
struct PendingImport {
    audio: PathBuf,
    transcript: String,
    /// Whether the transcript holds the words of the clip's track, for the user to correct.
    prefilled: bool,
}

/// A `.fap` file being played instead of the clip.
struct FapPlayback {
    name: String,
    fps: f64,
    frames: Vec<FapFrame>,
}

/// `DYNAFEX_TIMING=1`: prints the first frame's time after launch and, once a second, the UI's
/// frame rate and its slowest frame (BENCHMARKS.md uses these).
#[derive(Debug, Default)]
struct TimingLog {
    first_frame_done: bool,
    window_start: Option<Instant>,
    frames: u32,
    worst: Duration,
    last: Option<Instant>,
    ui_time: Duration,
    position_secs: f64,
}

impl TimingLog {
    fn frame(&mut self, playing: bool) {
        let now = Instant::now();
        if !self.first_frame_done {
            self.first_frame_done = true;
            if let Some(t0) = LAUNCHED.get() {
                eprintln!("timing: first frame {:.0} ms after launch", now.duration_since(*t0).as_secs_f64() * 1e3);
            }
        }
        if let Some(last) = self.last {
            self.worst = self.worst.max(now.duration_since(last));
        }
        self.last = Some(now);
        self.frames += 1;
        let start = *self.window_start.get_or_insert(now);
        let span = now.duration_since(start);
        if span >= Duration::from_secs(1) {
            eprintln!(
                "timing: {:.1} fps, slowest frame {:.1} ms, building the UI {:.1} ms a frame{}, at {:.3} s ({:.3} s after launch)",
                f64::from(self.frames - 1) / span.as_secs_f64(),
                self.worst.as_secs_f64() * 1e3,
                self.ui_time.as_secs_f64() * 1e3 / f64::from(self.frames),
                if playing { " (playing)" } else { "" },
                self.position_secs,
                LAUNCHED.get().map_or(0.0, |t| t.elapsed().as_secs_f64()),
            );
            *self =
                TimingLog { first_frame_done: true, window_start: Some(now), last: Some(now), ..TimingLog::default() };
        }
    }
}

/// What to do once unsaved changes are dealt with.
#[derive(Clone, Debug, PartialEq)]
enum AfterConfirm {
    New,
    Open(PathBuf),
    Quit,
}

/// The DynaFeX editor and player.
pub struct DynafexApp {
    doc: Document,
    synth: Option<Synthesizer>,
    frames: Vec<FapFrame>,
    blinks: Vec<f32>,
    /// The clip's lint warnings, found when it last changed.
    warnings: Vec<crate::clip::validate::Finding>,
    synth_revision: Option<u64>,
    synth_error: Option<String>,
    audio: Option<ClipAudio>,
    audio_error: Option<String>,
    transport: Transport,
    no_audio: bool,
    face: Option<Arc<FaceView>>,
    face_note: Option<String>,
    face_loader: Option<Receiver<Result<LoadedFace, String>>>,
    face_source: Option<(Arc<crate::face::ObjMesh>, FeaturePointMap)>,
    fp_editor: Option<super::fp_editor::FeaturePointEditor>,
    viewport_rect: egui::Rect,
    egui_ctx: Option<egui::Context>,
    face_override: Option<(PathBuf, PathBuf)>,
    face_requested: Option<(PathBuf, PathBuf)>,
    viewport: viewport::ViewportBackend,
    timeline: TimelineState,
    inspector: InspectorState,
    script: ScriptPanel,
    settings: Settings,
    dialog: Option<FileDialog>,
    pending_import: Option<PendingImport>,
    confirm: Option<AfterConfirm>,
    recovery: Vec<Recovery>,
    job: Option<Job>,
    status: Option<Status>,
    autosave_dir: PathBuf,
    autosaved_revision: u64,
    last_change: Instant,
    seen_revision: u64,
    fap_playback: Option<FapPlayback>,
    show_shortcuts: bool,
    allow_close: bool,
    title: String,
    frame_times: std::collections::VecDeque<Instant>,
    timing: Option<TimingLog>,
    /// See [`AppOptions::fill_panels`].
    fill_panels: bool,
    fit_pending: bool,
}

impl DynafexApp {
    /// Builds the app (eframe's creation hook).
    pub fn new(cc: &eframe::CreationContext<'_>, options: AppOptions) -> DynafexApp {
        let settings: Settings = cc.storage.and_then(|s| eframe::get_value(s, SETTINGS_KEY)).unwrap_or_default();
        settings.theme.apply(&cc.egui_ctx);
        let backend = if viewport::install(cc.wgpu_render_state.as_ref()) {
            viewport::ViewportBackend::Callback
        } else {
            viewport::ViewportBackend::Unavailable("No GPU renderer to draw the face with".into())
        };
        let mut app = DynafexApp::bare(options.clone(), settings, backend);
        app.egui_ctx = Some(cc.egui_ctx.clone());
        app.face_override = options.face.clone();
        app.load_wanted_face();
        if options.play {
            app.transport.play();
        }
        app
    }

    /// The app without a window (tests build it through egui_kittest the same way).
    fn bare(options: AppOptions, settings: Settings, viewport: viewport::ViewportBackend) -> DynafexApp {
        let path = options.clip.clone().unwrap_or_else(demo_clip);
        let mut status = None;
        let doc = match Document::open(&path) {
            Ok(d) => d,
            Err(e) => {
                status = Some(Status { text: format!("Cannot open the clip: {e}"), error: true, at: Instant::now() });
                Document::untitled()
            }
        };
        let autosave_dir = options.autosave_dir.clone().unwrap_or_else(autosave::autosave_dir);
        let recovery = autosave::find(&autosave_dir);
        let mut app = DynafexApp {
            doc,
            synth: None,
            frames: Vec::new(),
            blinks: Vec::new(),
            warnings: Vec::new(),
            synth_revision: None,
            synth_error: None,
            audio: None,
            audio_error: None,
            transport: Transport::wall_clock(0.0, "starting".into()),
            no_audio: options.no_audio,
            face: None,
            face_note: None,
            face_loader: None,
            face_source: None,
            fp_editor: None,
            viewport_rect: egui::Rect::NOTHING,
            egui_ctx: None,
            face_override: None,
            face_requested: None,
            viewport,
            timeline: TimelineState::with_view(settings.timeline),
            inspector: InspectorState::default(),
            script: ScriptPanel::default(),
            dialog: None,
            pending_import: None,
            confirm: None,
            recovery,
            job: None,
            status,
            autosave_dir,
            autosaved_revision: 0,
            last_change: Instant::now(),
            seen_revision: 0,
            fap_playback: None,
            show_shortcuts: false,
            allow_close: false,
            title: String::new(),
            frame_times: std::collections::VecDeque::new(),
            timing: std::env::var_os("DYNAFEX_TIMING").map(|_| TimingLog::default()),
            fill_panels: options.fill_panels,
            fit_pending: true,
            settings,
        };
        app.remember_recent();
        app.refresh();
        app
    }

    /// Draws the face on its own thread with `gpu` (egui runs on OpenGL).
    pub fn use_threaded_viewport(&mut self, gpu: crate::render::GpuContext, ctx: egui::Context) {
        self.viewport = match super::threaded_viewport::ThreadedViewport::start(gpu, ctx) {
            Ok(t) => viewport::ViewportBackend::Threaded(Box::new(t)),
            Err(e) => viewport::ViewportBackend::Unavailable(format!("cannot start the viewport thread: {e}")),
        };
    }

    // ----- state the tests read -----

    /// The open document.
    pub fn document(&self) -> &Document {
        &self.doc
    }

    /// Whether playback is running.
    pub fn is_playing(&mut self) -> bool {
        self.transport.is_playing()
    }

    /// The playhead.
    pub fn playhead_secs(&self) -> f64 {
        self.transport.position_secs()
    }

    /// The frame on screen.
    pub fn current_frame_index(&self) -> u64 {
        frame_index_at(self.transport.position_secs(), self.fps(), self.frames.len() as u64)
    }

    /// The synthesized frames.
    pub fn frames(&self) -> &[FapFrame] {
        &self.frames
    }

    /// The script editor.
    pub fn script(&self) -> &ScriptPanel {
        &self.script
    }

    /// The last status message.
    pub fn status_text(&self) -> Option<&str> {
        self.status.as_ref().map(|s| s.text.as_str())
    }

    /// The timeline's selection.
    pub fn selection(&self) -> Selection {
        self.timeline.selection
    }

    /// Sets the timeline's frame range (as a shift-drag in the ruler does).
    pub fn select_range(&mut self, range: Option<(u64, u64)>) {
        self.timeline.range = range;
    }

    /// Autosaves found at start-up and not yet dealt with.
    pub fn pending_recoveries(&self) -> usize {
        self.recovery.len()
    }

    /// Where the face viewport is on screen.
    pub fn viewport_rect(&self) -> egui::Rect {
        self.viewport_rect
    }

    /// Whether the face is loaded.
    pub fn has_face(&self) -> bool {
        self.face.is_some()
    }

    /// The face on screen, when one is loaded.
    pub fn face(&self) -> Option<&FaceView> {
        self.face.as_deref()
    }

    /// Waits (up to `timeout`) for the face loader to finish; whether a face is shown.
    pub fn wait_for_face(&mut self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        while (self.face.is_none() || self.face_loader.is_some()) && Instant::now() < deadline {
            self.poll_face();
            std::thread::sleep(Duration::from_millis(10));
        }
        self.face.is_some()
    }

    fn fps(&self) -> f64 {
        self.fap_playback.as_ref().map_or(self.doc.clip().fps, |f| f.fps)
    }

    fn say(&mut self, text: impl Into<String>) {
        self.status = Some(Status { text: text.into(), error: false, at: Instant::now() });
    }

    fn fail(&mut self, text: impl Into<String>) {
        self.status = Some(Status { text: text.into(), error: true, at: Instant::now() });
    }

    fn remember_recent(&mut self) {
        if let Some(p) = self.doc.path() {
            let p = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
            self.settings.recent.retain(|r| *r != p);
            self.settings.recent.insert(0, p);
            self.settings.recent.truncate(8);
        }
    }

    // ----- the model -----

    /// Applies an edit to the document, reporting a refusal in the status bar.
    pub fn edit(&mut self, command: EditCommand, gesture: Option<u64>) {
        let result = match gesture {
            Some(key) => self.doc.apply_gesture(command, key),
            None => self.doc.apply(command),
        };
        if let Err(e) = result {
            self.fail(e.to_string());
        }
        self.refresh();
    }

    /// Re-synthesises after a change, reloads audio when its file changed.
    fn refresh(&mut self) {
        if self.synth_revision == Some(self.doc.revision()) {
            return;
        }
        self.synth_revision = Some(self.doc.revision());
        if self.doc.revision() != self.seen_revision {
            self.seen_revision = self.doc.revision();
            self.last_change = Instant::now();
        }
        self.warnings = crate::clip::validate::validate(self.doc.clip()).warnings;
        match Synthesizer::new(self.doc.clip(), self.doc.phonemes()) {
            Ok(s) => {
                self.frames = s.render();
                self.blinks = s.blink_times_secs().to_vec();
                self.synth = Some(s);
                self.synth_error = None;
            }
            Err(e) => self.synth_error = Some(e.to_string()),
        }
        let audio_path = self.doc.audio_path();
        if audio_path.as_ref() != self.audio.as_ref().map(|a| &a.path) {
            self.audio = None;
            self.audio_error = None;
            if let Some(path) = audio_path {
                match read_audio(&path) {
                    Ok(audio) => {
                        let p = peaks(&audio.to_mono(), audio.sample_rate, 200);
                        self.audio = Some(ClipAudio { path, audio, peaks: p });
                    }
                    Err(e) => self.audio_error = Some(e.to_string()),
                }
            }
            self.rebuild_transport();
        }
        if self.egui_ctx.is_some() {
            self.load_wanted_face();
        }
        let duration = self.duration_secs();
        if (self.transport.duration_secs() - duration).abs() > 1e-9 {
            self.transport.set_duration_secs(duration);
        }
    }

    fn duration_secs(&self) -> f64 {
        match &self.fap_playback {
            Some(f) => f.frames.len() as f64 / f.fps,
            None => self.synth.as_ref().map_or(0.0, Synthesizer::duration_secs),
        }
    }

    fn rebuild_transport(&mut self) {
        let position = self.transport.position_secs();
        let playing = self.transport.is_playing();
        let duration = self.duration_secs();
        let audio = if self.fap_playback.is_some() { None } else { self.audio.as_ref().map(|a| &a.audio) };
        self.transport = if self.no_audio {
            Transport::wall_clock(duration, "audio is off".into())
        } else {
            Transport::new(audio, duration)
        };
        self.transport.seek(position);
        if playing {
            self.transport.play();
        }
    }

    fn frame_on_screen(&self) -> FapFrame {
        let i = self.current_frame_index() as usize;
        let frames = self.fap_playback.as_ref().map_or(&self.frames, |f| &f.frames);
        frames.get(i).cloned().unwrap_or(FapFrame::NEUTRAL)
    }

    fn poll_face(&mut self) {
        if let Some(rx) = &self.face_loader
            && let Ok(result) = rx.try_recv()
        {
            self.face_loader = None;
            match result {
                Ok(face) => {
                    self.set_face(face);
                    if let (Some(_), Some(t0)) = (&self.timing, LAUNCHED.get()) {
                        eprintln!("timing: face ready {:.0} ms after launch", t0.elapsed().as_secs_f64() * 1e3);
                    }
                }
                Err(e) => {
                    self.face_note = Some(format!("No face: {e}"));
                    self.fail(format!("Cannot load the face: {e}"));
                }
            }
        }
    }

    /// The face the document asks for: the command line's, the clip's, or the bundled head.
    fn wanted_face(&self) -> (PathBuf, PathBuf) {
        if let Some(f) = &self.face_override {
            return f.clone();
        }
        match self.doc.face_path() {
            Some(obj) => {
                let map = obj.with_extension("fp.json");
                (obj, map)
            }
            None => bundled_face(),
        }
    }

    /// Starts loading the wanted face on its own thread, unless it is loaded or loading.
    fn load_wanted_face(&mut self) {
        let wanted = self.wanted_face();
        if self.face_requested.as_ref() == Some(&wanted) {
            return;
        }
        self.face_requested = Some(wanted.clone());
        self.fp_editor = None;
        let (obj, map) = wanted;
        let (tx, rx) = std::sync::mpsc::sync_channel(1);
        let ctx = self.egui_ctx.clone();
        let spawned = std::thread::Builder::new().name("face-loader".into()).spawn(move || {
            tx.send(load_face(&obj, &map)).ok();
            if let Some(ctx) = ctx {
                ctx.request_repaint();
            }
        });
        match spawned {
            Ok(_) => {
                self.face_loader = Some(rx);
                self.face_note = Some("Loading the face…".into());
            }
            Err(e) => self.face_note = Some(format!("cannot start the face loader: {e}")),
        }
    }

    /// Loads a face mesh (its `.fp.json` map beside it) and makes the clip name it, as one
    /// undoable edit. Loaded here once; the loader is told it has it.
    fn load_face_file(&mut self, path: &Path) {
        match load_face(path, &path.with_extension("fp.json")) {
            Ok(face) => {
                self.face_override = None;
                let relative = super::document::relative_to(path, &self.doc.dir());
                let obj = self.doc.dir().join(&relative);
                self.face_requested = Some((obj.clone(), obj.with_extension("fp.json")));
                self.face_loader = None;
                self.fp_editor = None;
                let rigged = face.unrigged_because.is_none();
                self.set_face(face);
                self.edit(EditCommand::SetFace(Some(relative)), None);
                if rigged {
                    self.say(format!("Face {}", path.display()));
                }
            }
            Err(e) => self.fail(format!("Cannot load the face: {e}")),
        }
    }

    fn set_face(&mut self, face: LoadedFace) {
        if let Some(why) = &face.unrigged_because {
            self.fail(format!("The face is not rigged ({why}); use File > Assign feature points"));
        }
        self.face = Some(Arc::new(face.view));
        self.face_source = Some((face.mesh, face.map));
        self.face_note = None;
    }

    fn poll_job(&mut self) {
        let Some(job) = &mut self.job else { return };
        let mut finished = None;
        while let Some(m) = job.poll() {
            match m {
                JobMessage::Progress(_) => {}
                other => finished = Some(other),
            }
        }
        let Some(done) = finished else { return };
        let target = job.target.clone();
        self.job = None;
        match done {
            JobMessage::Lipsync(Ok(result)) => {
                let phones = &result.phones;
                let mut clip = self.doc.clip().clone();
                let mut heard = None;
                match target {
                    Some(LipsyncTarget::Whole { audio, transcript }) => {
                        if !result.words_heard.is_empty() {
                            heard = Some(result.words_heard.join(" "));
                        }
                        clip.audio = Some(super::document::relative_to(&audio, &self.doc.dir()));
                        clip.phonemes = inline_track(PhoneAlphabet::Arpabet, segments_of(phones));
                        // The words the track follows, kept with it for lip-syncing again.
                        clip.phonemes.words = heard.clone().or(transcript).filter(|w| !w.trim().is_empty());
                        clip.duration_secs = None;
                    }
                    Some(LipsyncTarget::Range(a, b)) => {
                        let current =
                            crate::clip::io::arpabet_phones(self.doc.clip().phonemes.alphabet, self.doc.phonemes());
                        let merged = splice_phonemes(&segments_of(&current), phones, (a, b));
                        // The words the track was made from stay with it.
                        clip.phonemes = PhonemeTrack {
                            words: clip.phonemes.words.take(),
                            ..inline_track(PhoneAlphabet::Arpabet, merged)
                        };
                    }
                    None => {}
                }
                let n = phones.len();
                self.edit(EditCommand::ReplaceClip(Box::new(clip)), None);
                let mut message = format!("Lip-sync done: {n} phonemes");
                if let Some(note) = result.note() {
                    message.push_str(&format!("; {note}"));
                }
                if let Some(heard) = heard {
                    message.push_str(&format!(
                        "; heard \"{}\" (File > {} to correct the words)",
                        shortened_words(&heard, 12),
                        AppCommand::LipsyncAgain.label()
                    ));
                }
                self.say(message);
            }
            JobMessage::Lipsync(Err(e)) => self.fail(format!("Lip-sync failed: {e}")),
            JobMessage::Exported(Ok(summary)) => self.say(summary),
            JobMessage::Exported(Err(e)) => self.fail(format!("Export failed: {e}")),
            JobMessage::Progress(_) => {}
        }
    }

    fn autosave(&mut self) {
        if self.doc.is_dirty()
            && self.doc.revision() != self.autosaved_revision
            && self.last_change.elapsed() >= AUTOSAVE_DELAY
        {
            self.autosave_now();
        }
    }

    /// Writes the autosave now (the timer does this two seconds after the last change).
    pub fn autosave_now(&mut self) {
        match autosave::write(&self.autosave_dir, self.doc.path(), self.doc.clip()) {
            Ok(_) => self.autosaved_revision = self.doc.revision(),
            Err(e) => self.fail(format!("Autosave failed: {e}")),
        }
    }

    // ----- commands -----

    /// Runs an app command.
    pub fn run(&mut self, command: AppCommand) {
        let fps = self.fps();
        let frame_secs = 1.0 / fps;
        let step = |app: &mut DynafexApp, frames: f64| {
            app.transport.pause();
            let i = app.current_frame_index() as f64 + frames;
            app.transport.seek((i.max(0.0) + 0.5) * frame_secs);
        };
        match command {
            AppCommand::New => self.confirm_then(AfterConfirm::New),
            AppCommand::Open => self.open_dialog(FilePurpose::Open, ""),
            AppCommand::Save => self.save(),
            AppCommand::SaveAs => {
                let name = self
                    .doc
                    .path()
                    .and_then(Path::file_name)
                    .map_or_else(|| "clip.toml".to_string(), |n| n.to_string_lossy().into_owned());
                self.open_dialog(FilePurpose::SaveAs, &name);
            }
            AppCommand::Undo => {
                if let Err(e) = self.doc.undo() {
                    self.say(e.to_string());
                }
                self.refresh();
            }
            AppCommand::Redo => {
                if let Err(e) = self.doc.redo() {
                    self.say(e.to_string());
                }
                self.refresh();
            }
            AppCommand::PlayPause => self.transport.toggle(),
            AppCommand::Stop => self.transport.stop(),
            AppCommand::PreviousFrame => step(self, -1.0),
            AppCommand::NextFrame => step(self, 1.0),
            AppCommand::BackTen => step(self, -10.0),
            AppCommand::ForwardTen => step(self, 10.0),
            AppCommand::ToStart => self.transport.seek(0.0),
            AppCommand::ToEnd => self.transport.seek(self.duration_secs()),
            AppCommand::ToggleLoop => {
                if self.transport.loop_secs().is_some() {
                    self.transport.set_loop(None);
                    self.say("Loop off");
                } else if let Some((a, b)) = self.timeline.range {
                    self.transport.set_loop(Some((a as f64 * frame_secs, b as f64 * frame_secs)));
                    self.transport.seek(a as f64 * frame_secs);
                    self.say(format!("Looping frames {a}..{b}"));
                } else {
                    self.say("Select a frame range first (shift-drag in the time ruler)");
                }
            }
            AppCommand::ZoomIn => self.timeline.zoom_about(self.transport.position_secs(), 1.25),
            AppCommand::ZoomOut => self.timeline.zoom_about(self.transport.position_secs(), 0.8),
            AppCommand::ZoomFit => self.fit_pending = true,
            AppCommand::Delete => self.delete_selection(),
            AppCommand::AddEpisode => {
                let t = self.transport.position_secs();
                let episode = Episode::at(crate::clip::EmotionSpec::Named("joy".into()), t, 0.3, 1.0, 0.5);
                let index = self.doc.clip().episodes.len();
                self.edit(EditCommand::AddEpisode { index, episode }, None);
                self.timeline.selection = Selection::Episode(index);
            }
            AppCommand::ImportAudio => self.open_dialog(FilePurpose::ImportAudio, ""),
            AppCommand::LipsyncAgain => self.lipsync_again(),
            AppCommand::RelipsyncRange => self.relipsync_range(),
            AppCommand::ImportPhonemes => self.open_dialog(FilePurpose::ImportPhonemes, ""),
            AppCommand::ImportFap => self.open_dialog(FilePurpose::ImportFap, ""),
            AppCommand::CloseFap => {
                self.fap_playback = None;
                self.rebuild_transport();
            }
            AppCommand::ExportFap => {
                let name = format!("{}.fap", self.export_stem());
                self.open_dialog(FilePurpose::ExportFap, &name);
            }
            AppCommand::ExportPhonemes => {
                let name = format!("{}.tsv", self.export_stem());
                self.open_dialog(FilePurpose::ExportPhonemes, &name);
            }
            AppCommand::ExportVideo => {
                let name = format!("{}.mp4", self.export_stem());
                self.open_dialog(FilePurpose::ExportVideo, &name);
            }
            AppCommand::ExportAnimation => {
                let name = format!("{}.glb", self.export_stem());
                self.open_dialog(FilePurpose::ExportAnimation, &name);
            }
            AppCommand::ExportArkitHead => {
                let name = format!("{}_arkit.glb", self.face_stem());
                self.open_dialog(FilePurpose::ExportArkitHead, &name);
            }
            AppCommand::LoadFace => self.open_dialog(FilePurpose::LoadFace, ""),
            AppCommand::UseBuiltinHead => self.load_face_file(&crate::assets::builtin_head(false).0),
            AppCommand::AssignFeaturePoints => match (&self.fp_editor, &self.face_source) {
                (Some(_), _) => self.fp_editor = None,
                (None, Some((mesh, map))) => {
                    self.fp_editor = Some(super::fp_editor::FeaturePointEditor::new(mesh.clone(), map.clone()));
                    self.transport.pause();
                    self.say("Pick a feature point in the list, then click its vertex on the face");
                }
                (None, None) => self.say("Load a face first"),
            },
            AppCommand::ToggleTheme => {
                self.settings.theme = match self.settings.theme {
                    Theme::Dark => Theme::Light,
                    Theme::Light => Theme::Dark,
                };
            }
            AppCommand::ToggleScript => self.settings.show_script = !self.settings.show_script,
            AppCommand::ShowShortcuts => self.show_shortcuts = !self.show_shortcuts,
        }
    }

    fn export_stem(&self) -> String {
        self.doc.path().and_then(Path::file_stem).map_or_else(|| "clip".into(), |s| s.to_string_lossy().into_owned())
    }

    fn open_dialog(&mut self, purpose: FilePurpose, name: &str) {
        self.dialog = Some(FileDialog::new(purpose, &self.doc.dir(), name));
    }

    fn save(&mut self) {
        if self.doc.path().is_none() {
            self.run(AppCommand::SaveAs);
            return;
        }
        match self.doc.save() {
            Ok(()) => {
                autosave::discard(&self.autosave_dir, self.doc.path());
                self.say(format!("Saved {}", self.doc.path().map_or_else(String::new, |p| p.display().to_string())));
            }
            Err(e) => self.fail(format!("Save failed: {e}")),
        }
    }

    /// Saves to `path` (Save As), keeping the old file's autosave out of the way.
    pub fn save_as(&mut self, path: &Path) {
        let old = self.doc.path().map(Path::to_path_buf);
        match self.doc.save_as(path) {
            Ok(()) => {
                autosave::discard(&self.autosave_dir, old.as_deref());
                autosave::discard(&self.autosave_dir, Some(path));
                self.remember_recent();
                self.refresh();
                self.say(format!("Saved {}", path.display()));
            }
            Err(e) => self.fail(format!("Save failed: {e}")),
        }
    }

    /// Opens a clip (unsaved changes must have been dealt with).
    pub fn open(&mut self, path: &Path) {
        match Document::open(path) {
            Ok(doc) => {
                autosave::discard(&self.autosave_dir, self.doc.path());
                self.doc = doc;
                self.after_new_document();
                self.remember_recent();
                self.say(format!("Opened {}", path.display()));
            }
            Err(e) => self.fail(format!("Cannot open: {e}")),
        }
    }

    fn after_new_document(&mut self) {
        self.synth_revision = None;
        self.autosaved_revision = 0;
        self.seen_revision = self.doc.revision();
        self.timeline.selection = Selection::None;
        self.timeline.range = None;
        self.fap_playback = None;
        self.transport.stop();
        self.fit_pending = true;
        self.refresh();
    }

    fn confirm_then(&mut self, then: AfterConfirm) {
        if self.doc.is_dirty() {
            self.confirm = Some(then);
        } else {
            self.do_after_confirm(then);
        }
    }

    fn do_after_confirm(&mut self, then: AfterConfirm) {
        match then {
            AfterConfirm::New => {
                autosave::discard(&self.autosave_dir, self.doc.path());
                self.doc = Document::untitled();
                self.after_new_document();
            }
            AfterConfirm::Open(p) => self.open(&p),
            AfterConfirm::Quit => {
                autosave::discard(&self.autosave_dir, self.doc.path());
                self.allow_close = true;
            }
        }
    }

    fn delete_selection(&mut self) {
        let clip = self.doc.clip().clone();
        let command = match self.timeline.selection {
            Selection::Episode(index) if index < clip.episodes.len() => Some(EditCommand::RemoveEpisode { index }),
            Selection::Phoneme(index) if index < self.doc.phonemes().len() => {
                let mut segs = self.doc.phonemes().to_vec();
                segs.remove(index);
                Some(EditCommand::SetPhonemes(edited_track(&clip.phonemes, segs)))
            }
            Selection::AffectKey(index) if index < clip.character.keys.len() => {
                let mut character = clip.character.clone();
                character.keys.remove(index);
                Some(EditCommand::SetCharacter(character))
            }
            Selection::ExtraBlink(index) if index < clip.nonverbal.extra_blinks_secs.len() => {
                let mut nv = clip.nonverbal.clone();
                nv.extra_blinks_secs.remove(index);
                Some(EditCommand::SetNonVerbal(nv))
            }
            Selection::AutoBlink(ms) => {
                let mut nv = clip.nonverbal.clone();
                nv.removed_blinks_secs.push(ms as f64 / 1000.0);
                Some(EditCommand::SetNonVerbal(nv))
            }
            _ => None,
        };
        if let Some(c) = command {
            self.edit(c, None);
            self.timeline.selection = Selection::None;
        }
    }

    /// Opens the lip-sync dialog for the clip's audio, its transcript filled in with the words
    /// its phoneme track was made from (the transcript of its last lip-sync, or the words heard),
    /// to correct and run again.
    fn lipsync_again(&mut self) {
        let Some(audio) = self.audio.as_ref().map(|a| a.path.clone()) else {
            self.say("The clip has no audio to lip-sync");
            return;
        };
        let words = self.doc.clip().phonemes.words.clone();
        self.pending_import =
            Some(PendingImport { audio, prefilled: words.is_some(), transcript: words.unwrap_or_default() });
    }

    fn relipsync_range(&mut self) {
        let Some((a, b)) = self.timeline.range else {
            self.say("Select a frame range first (shift-drag in the time ruler)");
            return;
        };
        let Some(audio) = self.audio.as_ref().map(|a| a.path.clone()) else {
            self.say("The clip has no audio to recognise");
            return;
        };
        let fps = self.fps();
        self.start_job(Job::lipsync(audio, None, LipsyncTarget::Range(a as f64 / fps, b as f64 / fps)));
    }

    fn start_job(&mut self, job: std::io::Result<Job>) {
        if self.job.is_some() {
            self.say("Another job is running; cancel it first");
            return;
        }
        match job {
            Ok(j) => self.job = Some(j),
            Err(e) => self.fail(format!("Cannot start the job: {e}")),
        }
    }

    /// Acts on a chosen file.
    pub fn file_chosen(&mut self, purpose: FilePurpose, path: &Path) {
        match purpose {
            FilePurpose::Open => self.confirm_then(AfterConfirm::Open(path.to_path_buf())),
            FilePurpose::SaveAs => self.save_as(path),
            FilePurpose::ImportAudio => {
                self.pending_import =
                    Some(PendingImport { audio: path.to_path_buf(), transcript: String::new(), prefilled: false })
            }
            FilePurpose::ImportPhonemes => self.import_phonemes(path),
            FilePurpose::ImportFap => self.import_fap(path),
            FilePurpose::ExportFap => self.export_fap(path),
            FilePurpose::ExportPhonemes => self.export_phonemes(path),
            FilePurpose::ExportVideo => self.export_video(path),
            FilePurpose::ExportAnimation => self.export_animation(path),
            FilePurpose::ExportArkitHead => self.export_arkit_head(path),
            FilePurpose::LoadFace => self.load_face_file(path),
            FilePurpose::SaveMap => {
                if let Some(editor) = &self.fp_editor {
                    let n = editor.map.points.len();
                    // Saved with each point's position, so a re-export of the mesh finds them.
                    let map = editor.map.with_positions(&editor.mesh);
                    match crate::files::write_atomic(path, map.to_json().as_bytes()) {
                        Ok(()) => self.say(format!("Saved {n} feature points to {}", path.display())),
                        Err(e) => self.fail(format!("Cannot save the map: {e}")),
                    }
                }
            }
        }
    }

    fn import_phonemes(&mut self, path: &Path) {
        let Some(format) = crate::phonemes::PhonemeFormat::from_path(path) else {
            self.fail(format!("{}: unknown phoneme file type", path.display()));
            return;
        };
        let result = crate::files::read_text(path).map_err(|e| e.to_string()).and_then(|text| {
            crate::phonemes::import_phonemes(&text, format, self.doc.clip().fps, None)
                .map_err(|e| e.with_path(path).to_string())
        });
        match result {
            Ok(phones) => {
                let n = phones.len();
                self.edit(EditCommand::SetPhonemes(inline_track(PhoneAlphabet::Arpabet, segments_of(&phones))), None);
                self.say(format!("Imported {n} phonemes from {}", path.display()));
            }
            Err(e) => self.fail(e),
        }
    }

    fn import_fap(&mut self, path: &Path) {
        let result = crate::files::read_text(path)
            .map_err(|e| e.to_string())
            .and_then(|t| FapFile::parse(&t).map_err(|e| e.with_path(path).to_string()));
        match result {
            Ok(file) => {
                let frames: Vec<FapFrame> = file.frames.iter().map(|r| r.frame).collect();
                self.say(format!("Playing {} ({} frames)", path.display(), frames.len()));
                self.fap_playback = Some(FapPlayback { name: file.name.clone(), fps: file.fps, frames });
                self.rebuild_transport();
                self.transport.seek(0.0);
                self.fit_pending = true;
            }
            Err(e) => self.fail(e),
        }
    }

    fn export_fap(&mut self, path: &Path) {
        let Some(synth) = &self.synth else {
            self.fail("Nothing to export: the clip does not synthesise");
            return;
        };
        let name = if self.doc.clip().name.is_empty() { self.export_stem() } else { self.doc.clip().name.clone() };
        let file = crate::export::fap::fap_file_of(&name, synth, None);
        match crate::files::write_atomic(path, file.write().as_bytes()) {
            Ok(()) => self.say(format!("Exported {} frames to {}", file.frames.len(), path.display())),
            Err(e) => self.fail(format!("Export failed: {e}")),
        }
    }

    fn export_phonemes(&mut self, path: &Path) {
        let Some(format) = crate::phonemes::PhonemeFormat::from_path(path) else {
            self.fail(format!("{}: use .tsv, .json, .dat, .xml, .TextGrid or .lab", path.display()));
            return;
        };
        let phones = crate::clip::io::arpabet_phones(self.doc.clip().phonemes.alphabet, self.doc.phonemes());
        let result = crate::phonemes::export_phonemes(&phones, format, self.doc.clip().fps)
            .map_err(|e| e.to_string())
            .and_then(|text| crate::files::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string()));
        match result {
            Ok(()) => self.say(format!("Exported {} phonemes to {}", phones.len(), path.display())),
            Err(e) => self.fail(format!("Export failed: {e}")),
        }
    }

    fn export_video(&mut self, path: &Path) {
        let Some(face) = self.face.clone() else {
            self.fail("No face to render");
            return;
        };
        let (frames, first) = match self.timeline.range {
            Some((a, b)) => {
                let b = (b as usize).min(self.frames.len());
                (self.frames.get(a as usize..b).map(<[FapFrame]>::to_vec).unwrap_or_default(), a)
            }
            None => (self.frames.clone(), 0),
        };
        if frames.is_empty() {
            self.fail("No frames to export");
            return;
        }
        let audio = self.audio.as_ref().map(|a| a.path.clone());
        let job =
            Job::export_video(face, frames, first, self.fps(), self.settings.export_size_px, path.to_path_buf(), audio);
        self.start_job(job);
    }

    fn export_animation(&mut self, path: &Path) {
        if self.frames.is_empty() {
            self.fail("No frames to export");
            return;
        }
        let is_glb = crate::export::animation::AnimationFormat::from_path(path)
            == Some(crate::export::animation::AnimationFormat::Glb);
        let face = if is_glb {
            let Some(face) = self.face.clone() else {
                self.fail("No face to export");
                return;
            };
            Some(face)
        } else {
            None
        };
        let name = if self.doc.clip().name.is_empty() { self.export_stem() } else { self.doc.clip().name.clone() };
        let audio = self.audio.as_ref().map(|a| a.path.clone());
        let job = Job::export_animation(face, self.frames.clone(), self.fps(), name, path.to_path_buf(), audio);
        self.start_job(job);
    }

    fn export_arkit_head(&mut self, path: &Path) {
        let Some(face) = self.face.clone() else {
            self.fail("No face to export");
            return;
        };
        if face.rig.blend().is_some() {
            self.fail("The face is a blendshape rig already: File > Export animation writes it with its own shapes");
            return;
        }
        if !face.rig.is_rigged() {
            self.fail("The face is not rigged yet: assign its feature points first (File > Assign feature points)");
            return;
        }
        let job = Job::export_arkit_head(face, self.face_stem(), path.to_path_buf());
        self.start_job(job);
    }

    /// The face file's name without its extension ("head" for the built-in one).
    fn face_stem(&self) -> String {
        self.doc
            .clip()
            .face
            .as_deref()
            .and_then(|f| Path::new(f).file_stem())
            .map_or_else(|| "head".into(), |s| s.to_string_lossy().into_owned())
    }

    /// Restores the newest autosave found at start-up.
    pub fn restore_recovery(&mut self) {
        if self.recovery.is_empty() {
            return;
        }
        let r = self.recovery.remove(0);
        let mut doc = Document::from_clip(r.clip, r.original.clone());
        doc.mark_dirty();
        self.doc = doc;
        self.after_new_document();
        self.say("Restored unsaved changes; save to keep them");
    }

    /// Discards the autosaves found at start-up.
    pub fn discard_recovery(&mut self) {
        for r in self.recovery.drain(..) {
            std::fs::remove_file(&r.autosave).ok();
        }
    }

    // ----- frame -----

    fn shortcuts(&mut self, ctx: &egui::Context) {
        let typing = ctx.memory(|m| m.focused().is_some()) && ctx.egui_wants_keyboard_input();
        let blocked = self.dialog.is_some() || self.confirm.is_some() || self.pending_import.is_some();
        if blocked {
            return;
        }
        // Shortcuts with more modifiers first: egui matches Ctrl+Z inside Ctrl+Shift+Z.
        let mut commands: Vec<(AppCommand, egui::KeyboardShortcut)> =
            AppCommand::ALL.iter().filter_map(|c| c.shortcut().map(|s| (*c, s))).collect();
        commands.sort_by_key(|(_, s)| {
            std::cmp::Reverse(u8::from(s.modifiers.shift) + u8::from(s.modifiers.command || s.modifiers.ctrl))
        });
        for (command, shortcut) in commands {
            if typing && command.is_plain_key() {
                continue;
            }
            // Undo/redo while typing in the script go to the text field.
            if typing && matches!(command, AppCommand::Undo | AppCommand::Redo) {
                continue;
            }
            if ctx.input_mut(|i| i.consume_shortcut(&shortcut)) {
                self.run(command);
            }
        }
    }

    fn menu_ui(&mut self, ui: &mut egui::Ui) {
        let mut run = None;
        let item = |ui: &mut egui::Ui, c: AppCommand, enabled: bool, run: &mut Option<AppCommand>| {
            let mut b = egui::Button::new(c.label());
            if let Some(s) = c.shortcut() {
                b = b.shortcut_text(ui.ctx().format_shortcut(&s));
            }
            if ui.add_enabled(enabled, b).clicked() {
                *run = Some(c);
            }
        };
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                for c in [AppCommand::New, AppCommand::Open, AppCommand::Save, AppCommand::SaveAs] {
                    item(ui, c, true, &mut run);
                }
                ui.menu_button("Open recent", |ui| {
                    for p in self.settings.recent.clone() {
                        if ui.button(p.display().to_string()).clicked() {
                            self.confirm = None;
                            self.confirm_then(AfterConfirm::Open(p));
                        }
                    }
                });
                ui.separator();
                item(ui, AppCommand::ImportAudio, true, &mut run);
                item(ui, AppCommand::LipsyncAgain, self.audio.is_some(), &mut run);
                for c in [
                    AppCommand::ImportPhonemes,
                    AppCommand::ImportFap,
                    AppCommand::LoadFace,
                    AppCommand::UseBuiltinHead,
                    AppCommand::AssignFeaturePoints,
                ] {
                    item(ui, c, true, &mut run);
                }
                item(ui, AppCommand::CloseFap, self.fap_playback.is_some(), &mut run);
                ui.separator();
                for c in [
                    AppCommand::ExportFap,
                    AppCommand::ExportPhonemes,
                    AppCommand::ExportVideo,
                    AppCommand::ExportAnimation,
                    AppCommand::ExportArkitHead,
                ] {
                    item(ui, c, true, &mut run);
                }
            });
            ui.menu_button("Edit", |ui| {
                item(ui, AppCommand::Undo, self.doc.can_undo(), &mut run);
                item(ui, AppCommand::Redo, self.doc.can_redo(), &mut run);
                ui.separator();
                item(ui, AppCommand::AddEpisode, true, &mut run);
                item(ui, AppCommand::Delete, self.timeline.selection != Selection::None, &mut run);
                item(ui, AppCommand::RelipsyncRange, self.timeline.range.is_some() && self.audio.is_some(), &mut run);
            });
            ui.menu_button("Playback", |ui| {
                for c in [
                    AppCommand::PlayPause,
                    AppCommand::Stop,
                    AppCommand::PreviousFrame,
                    AppCommand::NextFrame,
                    AppCommand::ToStart,
                    AppCommand::ToEnd,
                    AppCommand::ToggleLoop,
                ] {
                    item(ui, c, true, &mut run);
                }
            });
            ui.menu_button("View", |ui| {
                for c in [
                    AppCommand::ZoomIn,
                    AppCommand::ZoomOut,
                    AppCommand::ZoomFit,
                    AppCommand::ToggleScript,
                    AppCommand::ToggleTheme,
                ] {
                    item(ui, c, true, &mut run);
                }
                ui.checkbox(&mut self.settings.show_fps, "Show UI frame rate");
                ui.menu_button("Export size", |ui| {
                    for s in [(256, 256), (512, 512), (720, 720), (1024, 1024), (1280, 720), (1920, 1080)] {
                        if ui.radio(self.settings.export_size_px == s, format!("{}x{}", s.0, s.1)).clicked() {
                            self.settings.export_size_px = s;
                        }
                    }
                });
            });
            ui.menu_button("Help", |ui| item(ui, AppCommand::ShowShortcuts, true, &mut run));
        });
        if let Some(c) = run {
            self.run(c);
        }
    }

    fn transport_ui(&mut self, ui: &mut egui::Ui) {
        let mut run = None;
        ui.horizontal(|ui| {
            let playing = self.transport.is_playing();
            if ui.button("|<").on_hover_text("To start (Home)").clicked() {
                run = Some(AppCommand::ToStart);
            }
            if ui.button("<").on_hover_text("Previous frame (Left)").clicked() {
                run = Some(AppCommand::PreviousFrame);
            }
            if ui
                .add(egui::Button::new(if playing { "Pause" } else { "Play" }).min_size(egui::vec2(64.0, 0.0)))
                .clicked()
            {
                run = Some(AppCommand::PlayPause);
            }
            if ui.button("Stop").clicked() {
                run = Some(AppCommand::Stop);
            }
            if ui.button(">").on_hover_text("Next frame (Right)").clicked() {
                run = Some(AppCommand::NextFrame);
            }
            if ui.button(">|").on_hover_text("To end (End)").clicked() {
                run = Some(AppCommand::ToEnd);
            }
            let looping = self.transport.loop_secs().is_some();
            if ui.selectable_label(looping, "Loop").on_hover_text("Loop the selected range (L)").clicked() {
                run = Some(AppCommand::ToggleLoop);
            }
            ui.separator();
            let t = self.transport.position_secs();
            let frame = self.current_frame_index();
            let total = self.fap_playback.as_ref().map_or(self.frames.len(), |f| f.frames.len());
            ui.monospace(format!("{t:7.3} s   frame {frame:>5} / {}", total.saturating_sub(1)));
            ui.separator();
            let mut speed = self.transport.speed();
            egui::ComboBox::from_label("speed").selected_text(format!("{speed}x")).width(60.0).show_ui(ui, |ui| {
                for s in [0.25, 0.5, 1.0, 1.5, 2.0] {
                    ui.selectable_value(&mut speed, s, format!("{s}x"));
                }
            });
            if speed != self.transport.speed() {
                self.transport.set_speed(speed);
            }
            ui.separator();
            match self.transport.clock_kind() {
                ClockKind::Audio => {
                    ui.label("Audio clock");
                }
                ClockKind::WallClock(why) => {
                    ui.colored_label(ui.visuals().warn_fg_color, format!("Wall clock: {why}"));
                }
            }
            if let Some(f) = &self.fap_playback {
                ui.separator();
                ui.colored_label(ui.visuals().warn_fg_color, format!("Playing FAP file '{}'", f.name));
                if ui.button("Back to clip").clicked() {
                    run = Some(AppCommand::CloseFap);
                }
            }
        });
        if let Some(c) = run {
            self.run(c);
        }
    }

    fn status_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            if let Some(job) = &self.job {
                ui.label(&job.label);
                ui.add(egui::ProgressBar::new(job.progress).desired_width(160.0).show_percentage());
                if ui.button("Cancel").clicked() {
                    job.cancel();
                }
                ui.ctx().request_repaint_after(Duration::from_millis(100));
                ui.separator();
            }
            if !self.warnings.is_empty() {
                let warnings = &self.warnings;
                ui.colored_label(ui.visuals().warn_fg_color, format!("{} warning(s)", warnings.len())).on_hover_ui(
                    |ui| {
                        for w in warnings {
                            ui.label(format!("{}: {}", w.path_text(), w.message));
                        }
                    },
                );
                ui.separator();
            }
            for note in [&self.synth_error, &self.audio_error, &self.doc.phoneme_error].into_iter().flatten() {
                ui.colored_label(ui.visuals().error_fg_color, note);
                ui.separator();
            }
            if let Some(s) = &self.status {
                let colour = if s.error { ui.visuals().error_fg_color } else { ui.visuals().text_color() };
                if s.error || s.at.elapsed() < Duration::from_secs(8) {
                    ui.colored_label(colour, &s.text);
                }
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                if self.settings.show_fps {
                    ui.weak(format!("{:.0} fps", self.ui_fps()));
                }
                ui.weak(self.doc.title());
            });
        });
    }

    fn ui_fps(&self) -> f64 {
        match (self.frame_times.front(), self.frame_times.back()) {
            (Some(a), Some(b)) if self.frame_times.len() > 1 => {
                (self.frame_times.len() - 1) as f64 / b.duration_since(*a).as_secs_f64().max(1e-9)
            }
            _ => 0.0,
        }
    }

    fn timeline_toolbar_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            if ui.button("-").on_hover_text("Zoom out (-)").clicked() {
                self.run(AppCommand::ZoomOut);
            }
            if ui.button("+").on_hover_text("Zoom in (+)").clicked() {
                self.run(AppCommand::ZoomIn);
            }
            if ui.button("Fit").on_hover_text("Fit the clip (F)").clicked() {
                self.run(AppCommand::ZoomFit);
            }
            if ui.button("Add episode").on_hover_text("An emotion episode at the playhead (E)").clicked() {
                self.run(AppCommand::AddEpisode);
            }
            ui.separator();
            let curves_label = ui.label("FAP curves:");
            let curves = self.timeline.fap_curves.clone();
            for (i, fap) in curves.iter().enumerate() {
                if ui.small_button(format!("{} x", fap.info().name)).clicked() {
                    self.timeline.fap_curves.remove(i);
                }
            }
            egui::ComboBox::from_id_salt("add curve")
                .selected_text("add…")
                .show_ui(ui, |ui| {
                    for fap in FapId::all().filter(|f| !f.is_high_level()) {
                        if ui.selectable_label(false, format!("{} {}", fap.number(), fap.info().name)).clicked()
                            && !self.timeline.fap_curves.contains(&fap)
                        {
                            self.timeline.fap_curves.push(fap);
                        }
                    }
                })
                .response
                .labelled_by(curves_label.id);
            if let Some((a, b)) = self.timeline.range {
                ui.separator();
                ui.label(format!("Range {a}..{b}"));
            }
        });
    }

    fn timeline_ui(&mut self, ui: &mut egui::Ui) {
        let playhead = self.transport.position_secs();
        if self.transport.is_playing() {
            self.timeline.follow(playhead, ui.available_width());
        }
        if self.fit_pending {
            self.timeline.fit(self.duration_secs(), ui.available_width());
            self.fit_pending = false;
        }
        let duration_secs = self.duration_secs();
        let input = TimelineInput {
            clip: self.doc.clip(),
            phonemes: self.doc.phonemes(),
            peaks: self.audio.as_ref().map(|a| &a.peaks),
            frames: self.fap_playback.as_ref().map_or(&self.frames, |f| &f.frames),
            blinks_secs: &self.blinks,
            playhead_secs: playhead,
            duration_secs,
            paint_background: self.fill_panels,
        };
        let timeline = &mut self.timeline;
        let actions = egui::ScrollArea::vertical().id_salt("timeline").show(ui, |ui| timeline.ui(ui, &input)).inner;
        for a in actions {
            match a {
                TimelineAction::Seek(t) => self.transport.seek(t),
                TimelineAction::Edit(c, g) => self.edit(*c, g.map(|k| k | (1 << 63))),
            }
        }
    }

    fn inspector_ui(&mut self, ui: &mut egui::Ui) {
        let input = InspectorInput {
            clip: self.doc.clip(),
            phonemes: self.doc.phonemes(),
            selection: self.timeline.selection,
            range: self.timeline.range,
            playhead_secs: self.transport.position_secs(),
        };
        let actions = self.inspector.ui(ui, &input);
        for a in actions {
            match a {
                InspectorAction::Edit(c, g) => self.edit(*c, g),
                InspectorAction::Select(s) => self.timeline.selection = s,
                InspectorAction::ClearRange => self.timeline.range = None,
            }
        }
    }

    fn fp_editor_ui(&mut self, ctx: &egui::Context) {
        let Some(editor) = &mut self.fp_editor else { return };
        match editor.window_ui(ctx) {
            super::fp_editor::EditorRequest::None => {}
            super::fp_editor::EditorRequest::Close => self.fp_editor = None,
            super::fp_editor::EditorRequest::Save => {
                let name = "face.fp.json".to_string();
                self.open_dialog(FilePurpose::SaveMap, &name);
            }
            super::fp_editor::EditorRequest::Apply => {
                let (mesh, map) = (editor.mesh.clone(), editor.map.clone());
                let rigged = match &self.face {
                    Some(face) => face.rigged_again(&mesh, &map),
                    None => FaceView::new(&mesh, &map),
                };
                match rigged {
                    Ok(view) => {
                        self.face = Some(Arc::new(view));
                        self.face_source = Some((mesh, map));
                        self.say("The face is rigged with the new map");
                    }
                    Err(e) => self.fail(format!("Not rigged yet: {e}")),
                }
            }
        }
    }

    fn dialogs_ui(&mut self, ctx: &egui::Context) {
        if let Some(dialog) = &mut self.dialog {
            let purpose = dialog.purpose;
            match dialog.ui(ctx) {
                DialogResult::Pending => {}
                DialogResult::Cancelled => self.dialog = None,
                DialogResult::Chosen(p) => {
                    self.dialog = None;
                    self.file_chosen(purpose, &p);
                }
            }
        }
        if let Some(then) = self.confirm.clone() {
            let mut choice = None;
            egui::Modal::new(egui::Id::unique("confirm")).show(ctx, |ui| {
                ui.heading("Unsaved changes");
                ui.label(format!("{} has changes that are not saved.", self.doc.title().trim_start_matches('*')));
                ui.horizontal(|ui| {
                    if ui.button("Save").clicked() {
                        choice = Some(0);
                    }
                    if ui.button("Discard").clicked() {
                        choice = Some(1);
                    }
                    if ui.button("Cancel").clicked() {
                        choice = Some(2);
                    }
                });
            });
            match choice {
                Some(0) => {
                    self.save();
                    self.confirm = None;
                    if !self.doc.is_dirty() {
                        self.do_after_confirm(then);
                    }
                }
                Some(1) => {
                    self.confirm = None;
                    self.do_after_confirm(then);
                }
                Some(_) => self.confirm = None,
                None => {}
            }
        }
        if let Some(p) = &mut self.pending_import {
            let mut go = None;
            egui::Modal::new(egui::Id::unique("import audio")).show(ctx, |ui| {
                ui.heading("Lip-sync audio");
                ui.label(p.audio.display().to_string());
                if p.prefilled {
                    ui.label("The words the phoneme track was made from are filled in: correct them, then lip-sync.");
                }
                let label = ui.label("Transcript (optional; with it the phonemes follow the words):");
                ui.add(egui::TextEdit::multiline(&mut p.transcript).desired_rows(3).desired_width(420.0))
                    .labelled_by(label.id);
                ui.horizontal(|ui| {
                    if ui.button("Lip-sync").clicked() {
                        go = Some(true);
                    }
                    if ui.button("Cancel").clicked() {
                        go = Some(false);
                    }
                });
            });
            if let Some(go) = go
                && let Some(p) = self.pending_import.take().filter(|_| go)
            {
                let transcript = (!p.transcript.trim().is_empty()).then(|| p.transcript.clone());
                let audio = p.audio.clone();
                let target = LipsyncTarget::Whole { audio: audio.clone(), transcript: transcript.clone() };
                self.start_job(Job::lipsync(audio, transcript, target));
            }
        }
        if !self.recovery.is_empty() {
            let r = &self.recovery[0];
            let what = r.original.as_ref().map_or_else(|| "an untitled clip".to_string(), |p| p.display().to_string());
            let mut choice = None;
            egui::Modal::new(egui::Id::unique("recovery")).show(ctx, |ui| {
                ui.heading("Recover unsaved changes?");
                ui.label(format!("DynaFeX did not close cleanly. Unsaved changes to {what} were autosaved."));
                ui.horizontal(|ui| {
                    if ui.button("Restore").clicked() {
                        choice = Some(true);
                    }
                    if ui.button("Discard").clicked() {
                        choice = Some(false);
                    }
                });
            });
            match choice {
                Some(true) => {
                    self.restore_recovery();
                    self.discard_recovery();
                }
                Some(false) => self.discard_recovery(),
                None => {}
            }
        }
        if self.show_shortcuts {
            let mut open = true;
            egui::Window::new("Keyboard shortcuts").open(&mut open).show(ctx, |ui| {
                egui::Grid::new("shortcuts").striped(true).show(ui, |ui| {
                    for c in AppCommand::ALL.iter() {
                        if let Some(s) = c.shortcut() {
                            ui.label(c.label());
                            ui.monospace(ctx.format_shortcut(&s));
                            ui.end_row();
                        }
                    }
                    ui.label("Orbit / zoom / reset the face");
                    ui.monospace("drag / wheel / double-click");
                    ui.end_row();
                    ui.label("Zoom / pan the timeline");
                    ui.monospace("Ctrl+wheel / wheel");
                    ui.end_row();
                    ui.label("Select a frame range");
                    ui.monospace("Shift+drag in the ruler");
                    ui.end_row();
                });
            });
            self.show_shortcuts = open;
        }
    }
}

impl eframe::App for DynafexApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        self.poll_face();
        self.poll_job();
        self.shortcuts(ctx);
        self.refresh();
        self.autosave();
        if !ctx.input(|i| i.pointer.any_down()) {
            self.doc.seal();
        }
        if self.transport.is_playing() || self.job.is_some() || self.face_loader.is_some() {
            ctx.request_repaint();
        } else if self.doc.is_dirty() && self.doc.revision() != self.autosaved_revision {
            ctx.request_repaint_after(AUTOSAVE_DELAY);
        }
        let title = format!("{} - DynaFeX", self.doc.title());
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
        if ctx.input(|i| i.viewport().close_requested()) && !self.allow_close && self.doc.is_dirty() {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.confirm = Some(AfterConfirm::Quit);
        }
        if self.allow_close {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        self.settings.theme.apply(ctx);
        let now = Instant::now();
        self.frame_times.push_back(now);
        while self.frame_times.len() > 60 {
            self.frame_times.pop_front();
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ui_started = Instant::now();
        let ctx = ui.ctx().clone();
        // In a window every pixel not painted is the clear colour (`clear_color`): the
        // timeline's background, its largest area, and the script's. So the timeline's tracks,
        // the script's text and the central panel (covered by the face's opaque image) paint no
        // background: on a software rasteriser every full-area fill costs frames per second
        // (BENCHMARKS.md). A renderer that clears to transparent (egui_kittest's) gets them
        // painted (`fill_panels`).
        let style = ctx.global_style();
        let side = egui::Frame::side_top_panel(&style);
        let (mut tracks, mut central) = (side, egui::Frame::central_panel(&style).inner_margin(0.0));
        if !self.fill_panels {
            tracks = tracks.fill(egui::Color32::TRANSPARENT);
            central = central.fill(egui::Color32::TRANSPARENT);
        }
        egui::Panel::top("menu").frame(side).show(ui, |ui| self.menu_ui(ui));
        egui::Panel::top("transport").frame(side).show(ui, |ui| self.transport_ui(ui));
        egui::Panel::bottom("status").frame(side).show(ui, |ui| self.status_ui(ui));
        egui::Panel::bottom("timeline")
            .frame(tracks)
            .resizable(true)
            .default_size(310.0)
            .show(ui, |ui| self.timeline_ui(ui));
        egui::Panel::bottom("timeline toolbar").frame(side).show(ui, |ui| self.timeline_toolbar_ui(ui));
        egui::Panel::right("inspector")
            .frame(side)
            .resizable(true)
            .default_size(330.0)
            .show(ui, |ui| self.inspector_ui(ui));
        if self.settings.show_script {
            egui::Panel::left("script").frame(tracks).resizable(true).default_size(340.0).show(ui, |ui| {
                let revision = self.doc.revision();
                if let Some((command, gesture)) = self.script.ui(ui, self.doc.clip(), revision, !self.fill_panels) {
                    self.edit(command, Some((1 << 61) + gesture));
                    // The text the user typed stays as typed.
                    self.script.sync(self.doc.clip(), self.doc.revision());
                }
            });
        }
        egui::CentralPanel::default().frame(central).show(ui, |ui| {
            // Feature points are assigned on the neutral face.
            let frame = if self.fp_editor.is_some() { FapFrame::NEUTRAL } else { self.frame_on_screen() };
            let face = self.face.clone();
            let (error, response) = viewport::viewport_ui(
                ui,
                face.as_ref(),
                &frame,
                &mut self.settings.orbit,
                &mut self.viewport,
                self.face_note.as_deref(),
                self.transport.is_playing(),
            );
            if let Some(e) = error {
                self.fail(format!("Drawing the face failed: {e}"));
            }
            self.viewport_rect = response.rect;
            if let (Some(editor), Some(face)) = (&mut self.fp_editor, &face) {
                let camera = self.settings.orbit.apply(&face.camera);
                let rect = response.rect;
                if response.clicked()
                    && let Some(p) = response.interact_pointer_pos()
                {
                    let at = p - rect.min;
                    match editor.click(&camera, (rect.width(), rect.height()), (at.x, at.y)) {
                        Some(v) => {
                            self.status = Some(Status { text: format!("vertex {v}"), error: false, at: Instant::now() })
                        }
                        None => {
                            self.status =
                                Some(Status { text: "no vertex there".into(), error: false, at: Instant::now() })
                        }
                    }
                }
                editor.overlay(&ui.painter_at(rect), rect, &camera);
            }
        });
        self.fp_editor_ui(&ctx);
        self.dialogs_ui(&ctx);
        if self.timing.is_some() {
            let playing = self.transport.is_playing();
            let position = self.transport.position_secs();
            if let Some(t) = &mut self.timing {
                t.ui_time += ui_started.elapsed();
                t.position_secs = position;
                t.frame(playing);
            }
            ctx.request_repaint();
        }
    }

    /// The timeline's background colour: the timeline, the script's text and the central panel
    /// are drawn without a background of their own.
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.extreme_bg_color.to_normalized_gamma_f32()
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        self.settings.timeline = self.timeline.view;
        eframe::set_value(storage, SETTINGS_KEY, &self.settings);
    }

    fn on_exit(&mut self, _gl: Option<&eframe::glow::Context>) {
        // A clean exit with nothing unsaved leaves no autosave behind.
        if !self.doc.is_dirty() {
            autosave::discard(&self.autosave_dir, self.doc.path());
        }
    }
}

/// Opens the editor window. Tries wgpu first, then OpenGL.
pub fn run_app(options: AppOptions) -> anyhow::Result<()> {
    LAUNCHED.get_or_init(Instant::now);
    let viewport = egui::ViewportBuilder::default()
        .with_title("DynaFeX")
        .with_app_id("dynafex")
        .with_inner_size([1280.0, 800.0])
        .with_min_inner_size([800.0, 500.0]);
    let native = |renderer| eframe::NativeOptions {
        viewport: viewport.clone(),
        renderer,
        persist_window: true,
        ..Default::default()
    };
    let build = |options: AppOptions, software: Option<crate::render::GpuContext>| -> eframe::AppCreator<'static> {
        Box::new(move |cc| {
            let mut app = DynafexApp::new(cc, options);
            if let Some(gpu) = software {
                app.use_threaded_viewport(gpu, cc.egui_ctx.clone());
            }
            Ok(Box::new(app))
        })
    };
    let no_display = |e: &eframe::Error| e.to_string().contains("DISPLAY");
    let display_error = |e: eframe::Error| {
        anyhow::anyhow!(
            "no display to open a window on ({e}). Run it on a desktop, or use the command line (dynafex --help)"
        )
    };
    // On a software rasteriser egui draws several times faster with OpenGL; the face is then drawn
    // on its own thread with wgpu. DYNAFEX_RENDERER=wgpu|glow overrides the choice.
    let choice = std::env::var("DYNAFEX_RENDERER").unwrap_or_default();
    let probe = match choice.as_str() {
        "wgpu" => None,
        _ => crate::render::GpuContext::new_headless().ok().filter(|g| choice == "glow" || g.is_software),
    };
    if let Some(gpu) = probe {
        // Dithering costs a noise function in every fragment; on a software rasteriser that is
        // time the UI needs (BENCHMARKS.md).
        let software = eframe::NativeOptions { dithering: false, ..native(eframe::Renderer::Glow) };
        return eframe::run_native("dynafex", software, build(options, Some(gpu))).map_err(|e| {
            if no_display(&e) { display_error(e) } else { anyhow::anyhow!("cannot open the window: {e}") }
        });
    }
    match eframe::run_native("dynafex", native(eframe::Renderer::Wgpu), build(options.clone(), None)) {
        Ok(()) => Ok(()),
        Err(e) if no_display(&e) => Err(display_error(e)),
        Err(wgpu_error) => {
            eprintln!("warning: wgpu failed ({wgpu_error}); trying OpenGL");
            let gpu = crate::render::GpuContext::new_headless().ok();
            eframe::run_native("dynafex", native(eframe::Renderer::Glow), build(options, gpu))
                .map_err(|e| anyhow::anyhow!("cannot open the window: {e} (wgpu: {wgpu_error})"))
        }
    }
}
