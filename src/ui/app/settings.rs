//! What the app keeps between runs ([`Settings`], in eframe's storage) and how it starts
//! ([`AppOptions`]).

use super::*;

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
    /// The folder the last file dialog chose in (where the next one starts when the clip has
    /// no folder of the user's own).
    pub last_dir: Option<PathBuf>,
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
            last_dir: None,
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
