//! The app: wires the document, the synthesizer, the transport, the face and the panels. Each
//! frame it (1) runs shortcuts and menu commands ([`AppCommand`]), (2) re-synthesises the
//! frames when the document's revision moved, (3) asks the transport where playback is and
//! picks that frame (the audio is the clock), and (4) lays out the panels, applying what they
//! return as [`EditCommand`]s on the document. Autosave and background jobs are polled here.

mod background;
mod chrome;
mod commands;
mod derived;
mod face;
mod files;
mod posing;
mod settings;

use chrome::TimingLog;
pub use commands::AppCommand;
pub use face::{LoadedFace, load_face};
pub use settings::{AppOptions, Settings};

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
use super::script_panel::{ScriptPanel, ScriptTable};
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

pub use crate::assets::{bundled, bundled_face, demo_clip};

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

/// After new speech was imported: the clip's length before it and the new speech's, for the
/// offer to fit the clip (its episodes, affect keys and blinks) to the speech.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FitOffer {
    old_secs: f64,
    new_secs: f64,
}

/// A `.fap` file being played instead of the clip.
struct FapPlayback {
    name: String,
    fps: f64,
    frames: Vec<FapFrame>,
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
    /// The frames without the channel layers (empty when the clip has none).
    base_frames: Vec<FapFrame>,
    /// Each frame's emotion and the episodes that make it, for the result track.
    emotions: Vec<crate::synth::FrameEmotion>,
    /// Those frames in runs, for the result track.
    result_runs: Vec<crate::ui::timeline::ResultRun>,
    blinks: Vec<f32>,
    /// The clip's lint warnings, found when it last changed.
    warnings: Vec<crate::clip::validate::Finding>,
    synth_revision: Option<u64>,
    synth_error: Option<String>,
    /// The thread that synthesises each revision (none when it could not start).
    deriver: Option<derived::Deriver>,
    audio: Option<ClipAudio>,
    audio_error: Option<String>,
    /// The clip's audio being decoded on its own thread: its path and the result to come.
    audio_loader: Option<(PathBuf, Receiver<Result<ClipAudio, String>>)>,
    transport: Transport,
    no_audio: bool,
    face: Option<Arc<FaceView>>,
    face_note: Option<String>,
    face_loader: Option<face::FaceLoader>,
    face_source: Option<(Arc<crate::face::ObjMesh>, FeaturePointMap)>,
    fp_editor: Option<super::fp_editor::FeaturePointEditor>,
    /// Per FAP index, whether the face on screen moves anything by it (all, with no face).
    moved_faps: Vec<bool>,
    /// The pose tool: handles on the face that key the FAPs moving them.
    pose: super::pose::PoseTool,
    /// Each pose drag's gesture number, the time it keys and the values it started from.
    pose_gesture: (u64, f64, Vec<f64>),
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
    fit_offer: Option<FitOffer>,
    confirm: Option<AfterConfirm>,
    recovery: Vec<Recovery>,
    job: Option<Job>,
    /// The speech decoders, loaded by the first lip-sync and kept for the next.
    recognizer: Arc<crate::speech::recognizer::Recognizer>,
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
        let mut app = DynafexApp::bare(options.clone(), settings, backend, cc.egui_ctx.clone());
        app.egui_ctx = Some(cc.egui_ctx.clone());
        app.face_override = options.face.clone();
        app.load_wanted_face();
        if options.play {
            app.transport.play();
        }
        app
    }

    /// The app before its window is wired (tests build it through egui_kittest the same way);
    /// `ctx` is repainted when a revision's frames are ready.
    fn bare(
        options: AppOptions,
        settings: Settings,
        viewport: viewport::ViewportBackend,
        ctx: egui::Context,
    ) -> DynafexApp {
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
            base_frames: Vec::new(),
            emotions: Vec::new(),
            result_runs: Vec::new(),
            blinks: Vec::new(),
            warnings: Vec::new(),
            synth_revision: None,
            synth_error: None,
            deriver: derived::Deriver::start(move || ctx.request_repaint()).ok(),
            audio: None,
            audio_error: None,
            audio_loader: None,
            transport: Transport::wall_clock(0.0, "starting".into()),
            no_audio: options.no_audio,
            face: None,
            face_note: None,
            face_loader: None,
            face_source: None,
            fp_editor: None,
            moved_faps: vec![true; crate::mpeg4::fap::FAP_COUNT],
            pose: super::pose::PoseTool::default(),
            pose_gesture: (0, 0.0, Vec::new()),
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
            fit_offer: None,
            confirm: None,
            recovery,
            job: None,
            recognizer: Arc::default(),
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
        // The first revision is waited for: the window opens on the clip's frames.
        app.wait_for_derived(Duration::from_secs(60));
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

    /// Each frame's emotion and the episodes that make it (the result track).
    pub fn frame_emotions(&self) -> &[crate::synth::FrameEmotion] {
        &self.emotions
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

    /// The timeline: its view, selection and frame range.
    pub fn timeline(&self) -> &crate::ui::timeline::TimelineState {
        &self.timeline
    }

    /// Sets the timeline's frame range (as a shift-drag in the ruler does).
    pub fn select_range(&mut self, range: Option<(u64, u64)>) {
        self.timeline.range = range;
    }

    /// Autosaves found at start-up and not yet dealt with.
    pub fn pending_recoveries(&self) -> usize {
        self.recovery.len()
    }

    /// Whether the window is closing (Quit, with unsaved changes dealt with).
    pub fn is_closing(&self) -> bool {
        self.allow_close
    }

    /// Whether the unsaved-changes question is showing.
    pub fn is_asking_to_save(&self) -> bool {
        self.confirm.is_some()
    }

    /// The offer to fit the clip to newly imported speech: (the clip's length, the speech's).
    pub fn fit_offer(&self) -> Option<(f64, f64)> {
        self.fit_offer.map(|f| (f.old_secs, f.new_secs))
    }

    /// The path the open file dialog would choose now (its folder and the name filled in).
    pub fn dialog_path(&self) -> Option<PathBuf> {
        self.dialog.as_ref().map(FileDialog::path)
    }

    /// Selects an item of the timeline (as a click on it does).
    pub fn select(&mut self, selection: Selection) {
        self.timeline.selection = selection;
    }

    /// The automatic and hand-placed blinks' start times, as the Blinks row draws them.
    pub fn blink_times_secs(&self) -> &[f32] {
        &self.blinks
    }

    /// Whether the keyboard-shortcut window is open.
    pub fn shows_shortcuts(&self) -> bool {
        self.show_shortcuts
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
    pub fn edit(&mut self, command: EditCommand, gesture: Option<crate::clip::Gesture>) {
        let result = match gesture {
            Some(key) => self.doc.apply_gesture(command, key),
            None => self.doc.apply(command),
        };
        if let Err(e) = result {
            self.fail(e.to_string());
        }
        self.refresh();
    }
}

impl eframe::App for DynafexApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        self.poll_face();
        self.poll_audio();
        self.poll_job();
        self.poll_derived();
        self.shortcuts(ctx);
        self.refresh();
        // Playback that ran to the end rests on the last frame's start (the clock stops at the
        // clip's end, a frame later), so the time shown is the frame's.
        if !self.transport.is_playing() && self.transport.position_secs() > self.last_frame_secs() + 1e-9 {
            self.transport.seek(self.last_frame_secs());
        }
        self.autosave();
        if !ctx.input(|i| i.pointer.any_down()) {
            self.doc.seal();
        }
        if self.transport.is_playing()
            || self.job.is_some()
            || self.face_loader.is_some()
            || self.audio_loader.is_some()
            || self.deriving()
        {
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
            .default_size(350.0)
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
                let selected = match self.timeline.selection {
                    Selection::Episode(i) => Some(ScriptTable::Episode(i)),
                    Selection::AffectKey(i) => Some(ScriptTable::AffectKey(i)),
                    _ => None,
                };
                if let Some((command, gesture)) =
                    self.script.ui(ui, self.doc.clip(), revision, !self.fill_panels, selected)
                {
                    self.edit(command, Some(crate::clip::Gesture::ScriptTyping(gesture)));
                    // The text the user typed stays as typed.
                    self.script.sync(self.doc.clip(), self.doc.revision());
                }
            });
        }
        egui::CentralPanel::default().frame(central).show(ui, |ui| {
            // Feature points are assigned on the neutral face.
            let frame = if self.fp_editor.is_some() { FapFrame::NEUTRAL } else { self.frame_on_screen() };
            let face = self.face.clone();
            self.pose_press(ui.ctx(), &frame);
            // While a handle is held the camera stays where it is.
            let mut held_still = self.settings.orbit;
            let orbit = if self.pose.drag.is_some() { &mut held_still } else { &mut self.settings.orbit };
            let (error, response) = viewport::viewport_ui(
                ui,
                face.as_ref(),
                &frame,
                orbit,
                &mut self.viewport,
                self.face_note.as_deref(),
                self.transport.is_playing(),
            );
            if let Some(e) = error {
                self.fail(format!("Drawing the face failed: {e}"));
            }
            self.viewport_rect = response.rect;
            self.pose_ui(ui, &response, &frame);
            if let (Some(editor), Some(face)) = (&mut self.fp_editor, &face) {
                let camera = self.settings.orbit.apply(&face.head_camera);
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
