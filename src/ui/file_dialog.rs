//! An in-app file chooser (no desktop portal needed, so it works the same under Xvfb, in tests
//! and on any Linux desktop): a folder listing filtered by the purpose's extensions, a name
//! field, Up, and OK/Cancel. Enter accepts, Escape cancels.

use std::path::{Path, PathBuf};

use eframe::egui;

/// The user's documents folder (`XDG_DOCUMENTS_DIR`, else `~/Documents`), else the home
/// folder, else the working folder: where dialogs start with nothing better to go on.
pub fn documents_dir() -> PathBuf {
    let home = std::env::var_os("HOME").map(PathBuf::from);
    [std::env::var_os("XDG_DOCUMENTS_DIR").map(PathBuf::from), home.as_ref().map(|h| h.join("Documents")), home]
        .into_iter()
        .flatten()
        .find(|d| d.is_dir())
        .unwrap_or_else(|| std::env::current_dir().unwrap_or_else(|_| PathBuf::from(".")))
}

/// What the chosen path is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilePurpose {
    /// Open a clip script.
    Open,
    /// Save the clip under a new name.
    SaveAs,
    /// Import an audio file (and lip-sync it).
    ImportAudio,
    /// Import a phoneme file.
    ImportPhonemes,
    /// Play a `.fap` file.
    ImportFap,
    /// Export the clip as `.fap`.
    ExportFap,
    /// Export the phoneme track.
    ExportPhonemes,
    /// Export video (`.mp4`) or a PNG folder.
    ExportVideo,
    /// Export the animation: an animated GLB, or ARKit curves (Audio2Face JSON, Live Link CSV).
    ExportAnimation,
    /// Export the face baked into ARKit's 52 blendshapes (a GLB rig).
    ExportArkitHead,
    /// Load a face: an OBJ with a `.fp.json` map beside it.
    LoadFace,
    /// Save a feature-point map.
    SaveMap,
}

impl FilePurpose {
    /// The dialog title.
    pub fn title(self) -> &'static str {
        match self {
            FilePurpose::Open => "Open clip",
            FilePurpose::SaveAs => "Save clip as",
            FilePurpose::ImportAudio => "Import audio",
            FilePurpose::ImportPhonemes => "Import phonemes",
            FilePurpose::ImportFap => "Play a FAP file",
            FilePurpose::ExportFap => "Export FAP file",
            FilePurpose::ExportPhonemes => "Export phonemes",
            FilePurpose::ExportVideo => "Export video or PNG frames",
            FilePurpose::ExportAnimation => {
                "Export animation: .glb (glTF), .json (Audio2Face) or .csv (Live Link Face)"
            }
            FilePurpose::ExportArkitHead => {
                "Export the face as an ARKit rig: its FAP rig baked into the 52 blendshapes (.glb)"
            }
            FilePurpose::LoadFace => "Load face (OBJ or glTF, with NAME.fp.json beside it if it has one)",
            FilePurpose::SaveMap => "Save feature-point map",
        }
    }

    /// File extensions listed (lower case).
    pub fn extensions(self) -> &'static [&'static str] {
        match self {
            FilePurpose::Open | FilePurpose::SaveAs => &["toml"],
            FilePurpose::ImportAudio => &["wav", "mp3", "ogg", "oga", "opus", "flac"],
            FilePurpose::ImportPhonemes | FilePurpose::ExportPhonemes => {
                &["tsv", "txt", "json", "xml", "dat", "textgrid", "lab"]
            }
            FilePurpose::ImportFap | FilePurpose::ExportFap => &["fap"],
            FilePurpose::ExportVideo => &["mp4", "gif"],
            FilePurpose::ExportAnimation => &["glb", "json", "csv"],
            FilePurpose::ExportArkitHead => &["glb"],
            FilePurpose::LoadFace => &["obj", "glb", "gltf"],
            FilePurpose::SaveMap => &["json"],
        }
    }

    /// Whether the path may name a file that does not exist yet.
    pub fn creates(self) -> bool {
        matches!(
            self,
            FilePurpose::SaveAs
                | FilePurpose::ExportFap
                | FilePurpose::ExportPhonemes
                | FilePurpose::ExportVideo
                | FilePurpose::ExportAnimation
                | FilePurpose::ExportArkitHead
                | FilePurpose::SaveMap
        )
    }
}

/// The outcome of a frame of the dialog.
#[derive(Clone, Debug, PartialEq)]
pub enum DialogResult {
    /// Still open.
    Pending,
    /// Closed without a choice.
    Cancelled,
    /// A path was chosen.
    Chosen(PathBuf),
}

/// An open file dialog.
#[derive(Clone, Debug)]
pub struct FileDialog {
    /// Why it is open.
    pub purpose: FilePurpose,
    dir: PathBuf,
    name: String,
    entries: Vec<(String, bool)>,
    error: Option<String>,
}

impl FileDialog {
    /// A dialog in `dir` with `name` filled in.
    pub fn new(purpose: FilePurpose, dir: &Path, name: &str) -> FileDialog {
        let dir = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
        let mut d = FileDialog { purpose, dir, name: name.to_string(), entries: Vec::new(), error: None };
        d.list();
        d
    }

    fn list(&mut self) {
        self.entries.clear();
        match std::fs::read_dir(&self.dir) {
            Ok(read) => {
                let exts = self.purpose.extensions();
                let mut entries: Vec<(String, bool)> = read
                    .filter_map(Result::ok)
                    .filter_map(|e| {
                        let name = e.file_name().to_string_lossy().into_owned();
                        let is_dir = e.file_type().map(|t| t.is_dir()).unwrap_or(false);
                        let shown = !name.starts_with('.')
                            && (is_dir
                                || Path::new(&name)
                                    .extension()
                                    .is_some_and(|x| exts.contains(&x.to_string_lossy().to_lowercase().as_str())));
                        shown.then_some((name, is_dir))
                    })
                    .collect();
                entries.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.to_lowercase().cmp(&b.0.to_lowercase())));
                self.entries = entries;
                self.error = None;
            }
            Err(e) => self.error = Some(format!("cannot list {}: {e}", self.dir.display())),
        }
    }

    /// The folder shown.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The path the dialog would choose now.
    pub fn path(&self) -> PathBuf {
        let p = Path::new(&self.name);
        if p.is_absolute() { p.to_path_buf() } else { self.dir.join(p) }
    }

    fn accept(&mut self) -> DialogResult {
        let path = self.path();
        if self.name.trim().is_empty() {
            self.error = Some("type a file name".into());
            return DialogResult::Pending;
        }
        if path.is_dir() && self.purpose != FilePurpose::ExportVideo {
            self.dir = path;
            self.name.clear();
            self.list();
            return DialogResult::Pending;
        }
        if !self.purpose.creates() && !path.exists() {
            self.error = Some(format!("{} does not exist", path.display()));
            return DialogResult::Pending;
        }
        DialogResult::Chosen(path)
    }

    /// Shows the dialog.
    pub fn ui(&mut self, ctx: &egui::Context) -> DialogResult {
        let mut result = DialogResult::Pending;
        let modal = egui::Modal::new(egui::Id::unique("file dialog")).show(ctx, |ui| {
            ui.set_width(520.0);
            ui.heading(self.purpose.title());
            ui.horizontal(|ui| {
                if ui.button("Up").clicked()
                    && let Some(parent) = self.dir.parent()
                {
                    self.dir = parent.to_path_buf();
                    self.list();
                }
                ui.label(self.dir.display().to_string());
            });
            egui::ScrollArea::vertical().max_height(280.0).show(ui, |ui| {
                let entries = self.entries.clone();
                for (name, is_dir) in entries {
                    let label = if is_dir { format!("{name}/") } else { name.clone() };
                    let r = ui.selectable_label(self.name == name, label);
                    if r.clicked() {
                        if is_dir {
                            self.dir = self.dir.join(&name);
                            self.list();
                        } else {
                            self.name = name.clone();
                        }
                    }
                    if r.double_clicked() && !is_dir {
                        self.name = name;
                        result = self.accept();
                    }
                }
                if self.entries.is_empty() {
                    ui.weak("(no matching files)");
                }
            });
            ui.horizontal(|ui| {
                ui.label("Name");
                let r = ui.add(egui::TextEdit::singleline(&mut self.name).desired_width(360.0));
                if r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                    result = self.accept();
                }
            });
            if self.purpose == FilePurpose::ExportVideo {
                ui.weak("A name ending in .mp4 writes a video (needs ffmpeg), .gif an animated GIF; any other name, a folder of PNGs.");
            }
            if let Some(e) = &self.error {
                ui.colored_label(ui.visuals().error_fg_color, e);
            }
            ui.horizontal(|ui| {
                if ui.button("OK").clicked() {
                    result = self.accept();
                }
                if ui.button("Cancel").clicked() {
                    result = DialogResult::Cancelled;
                }
            });
        });
        if modal.should_close() && result == DialogResult::Pending {
            result = DialogResult::Cancelled;
        }
        result
    }
}
