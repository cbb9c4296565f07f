//! The face on screen: the face the clip asks for, loaded and rigged on the loader thread,
//! shown when ready, its failure said; the feature-point editor that rigs it again.

use super::*;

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
    /// Per FAP index, whether the face moves anything by it (measured on the loader thread: a
    /// blendshape rig's solver is asked about each FAP).
    pub moved_faps: Vec<bool>,
}

impl LoadedFace {
    fn new(
        mesh: Arc<crate::face::ObjMesh>,
        map: FeaturePointMap,
        view: FaceView,
        unrigged_because: Option<String>,
    ) -> LoadedFace {
        let moved_faps = view.rig.moved_faps();
        LoadedFace { mesh, map, view, unrigged_because, moved_faps }
    }
}

/// Reads a face and rigs it: by its map, or (a glTF with morph targets and no map) as a
/// blendshape rig. A mesh whose map is missing or incomplete still loads, unrigged, so its
/// feature points can be assigned in the app.
pub fn load_face(obj: &Path, map: &Path) -> Result<LoadedFace, String> {
    let given = map.exists().then_some(map);
    let why = match FaceView::open(obj, given) {
        Ok(opened) => {
            return Ok(LoadedFace::new(Arc::new(opened.mesh), opened.map, opened.view, None));
        }
        Err(why) => why,
    };
    let is_gltf = obj.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"));
    // A blendshape rig that its shapes alone cannot place keeps them until a map is assigned.
    let (mesh, targets, look) = if is_gltf {
        let scene = crate::face::read_gltf_scene(obj).map_err(|e| e.to_string())?;
        (Arc::new(scene.mesh), scene.targets, scene.look)
    } else {
        let scene = crate::face::read_obj_scene(obj)?;
        (Arc::new(scene.mesh), Vec::new(), scene.look)
    };
    if mesh.positions.is_empty() || mesh.triangles.is_empty() {
        return Err(format!("{}: the mesh has no triangles", obj.display()));
    }
    // What of the map there is (a partial one) is where the feature-point editor starts.
    let fp = crate::files::read_text(map).ok().and_then(|t| FeaturePointMap::parse(&t).ok()).unwrap_or_default();
    let view = FaceView::unrigged_with(&mesh, targets, look);
    Ok(LoadedFace::new(mesh, fp, view, Some(why)))
}

/// What the loader thread is doing, and what becomes of its result. Every face is read and
/// rigged there, so the UI thread never waits for one.
pub(super) enum FaceTask {
    /// The face the document asks for (at start, after undo, on a new clip).
    Wanted,
    /// A face file the user chose: the clip names it (`relative`) once it loads.
    FromFile {
        /// The file as chosen.
        path: PathBuf,
        /// As the clip will name it.
        relative: String,
    },
    /// The face rigged again by the feature-point editor's map.
    Rigged,
}

/// A face being loaded or rigged on its own thread.
pub(super) struct FaceLoader {
    task: FaceTask,
    result: Receiver<Result<LoadedFace, String>>,
}

impl DynafexApp {
    /// Waits (up to `timeout`) for the face loader (and the audio's) to finish; whether a face
    /// is shown.
    pub fn wait_for_face(&mut self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        while (self.face.is_none() || self.face_loader.is_some() || self.audio_loader.is_some())
            && Instant::now() < deadline
        {
            self.poll_face();
            self.poll_audio();
            std::thread::sleep(Duration::from_millis(10));
        }
        self.face.is_some()
    }

    /// Runs `work` on the face loader's thread (a newer task replaces an older one).
    fn start_face_task(&mut self, task: FaceTask, work: impl FnOnce() -> Result<LoadedFace, String> + Send + 'static) {
        let (tx, rx) = std::sync::mpsc::sync_channel(1);
        let ctx = self.egui_ctx.clone();
        let spawned = std::thread::Builder::new().name("face-loader".into()).spawn(move || {
            tx.send(work()).ok();
            if let Some(ctx) = ctx {
                ctx.request_repaint();
            }
        });
        match spawned {
            Ok(_) => {
                self.face_loader = Some(FaceLoader { task, result: rx });
                self.face_note = Some("Loading the face…".into());
            }
            Err(e) => self.fail(format!("Cannot start the face loader: {e}")),
        }
    }

    pub(super) fn poll_face(&mut self) {
        let Some(loader) = &self.face_loader else { return };
        let Ok(result) = loader.result.try_recv() else { return };
        let Some(FaceLoader { task, .. }) = self.face_loader.take() else { return };
        self.face_note = None;
        match (task, result) {
            (FaceTask::Wanted, Ok(face)) => {
                self.set_face(face);
                if let (Some(_), Some(t0)) = (&self.timing, LAUNCHED.get()) {
                    eprintln!("timing: face ready {:.0} ms after launch", t0.elapsed().as_secs_f64() * 1e3);
                }
            }
            (FaceTask::FromFile { path, relative }, Ok(face)) => {
                self.face_override = None;
                let obj = self.doc.dir().join(&relative);
                self.face_requested = Some((obj.clone(), obj.with_extension("fp.json")));
                let rigged = face.unrigged_because.is_none();
                self.set_face(face);
                self.edit(EditCommand::SetFace(Some(relative)), None);
                if rigged {
                    self.say(format!("Face {}", path.display()));
                }
            }
            (FaceTask::Rigged, Ok(face)) => {
                self.set_face(face);
                self.say("The face is rigged with the new map");
            }
            (FaceTask::Wanted, Err(e)) => {
                self.face_note = Some(format!("No face: {e}"));
                self.fail(format!("Cannot load the face: {e}"));
            }
            (FaceTask::FromFile { .. }, Err(e)) => self.fail(format!("Cannot load the face: {e}")),
            (FaceTask::Rigged, Err(e)) => self.fail(format!("Not rigged yet: {e}")),
        }
    }

    /// The face the document asks for: the command line's, the clip's, or the bundled head.
    pub(super) fn wanted_face(&self) -> (PathBuf, PathBuf) {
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
    pub(super) fn load_wanted_face(&mut self) {
        let wanted = self.wanted_face();
        if self.face_requested.as_ref() == Some(&wanted) {
            return;
        }
        self.face_requested = Some(wanted.clone());
        self.fp_editor = None;
        let (obj, map) = wanted;
        self.start_face_task(FaceTask::Wanted, move || load_face(&obj, &map));
    }

    /// Loads a face mesh (its `.fp.json` map beside it) on the loader thread; once it loads,
    /// the clip names it, as one undoable edit.
    pub(super) fn load_face_file(&mut self, path: &Path) {
        self.fp_editor = None;
        let relative = crate::ui::document::relative_to(path, &self.doc.dir());
        let path = path.to_path_buf();
        let task = FaceTask::FromFile { path: path.clone(), relative };
        self.start_face_task(task, move || load_face(&path, &path.with_extension("fp.json")));
    }

    pub(super) fn set_face(&mut self, face: LoadedFace) {
        if let Some(why) = &face.unrigged_because {
            self.fail(format!("The face is not rigged ({why}); use File > Assign feature points"));
        }
        self.face = Some(Arc::new(face.view));
        self.face_source = Some((face.mesh, face.map));
        self.face_note = None;
        self.moved_faps = face.moved_faps;
        let unmoved = crate::clip::layers::channels_not_moved(&self.doc.clip().layers, &self.moved_faps);
        if !unmoved.is_empty() {
            self.say(format!("Kept, but this face does not move: {}", unmoved.join(", ")));
        }
    }

    pub(super) fn fp_editor_ui(&mut self, ctx: &egui::Context) {
        let Some(editor) = &mut self.fp_editor else { return };
        match editor.window_ui(ctx) {
            crate::ui::fp_editor::EditorRequest::None => {}
            crate::ui::fp_editor::EditorRequest::Close => self.fp_editor = None,
            crate::ui::fp_editor::EditorRequest::Save => {
                // HEAD.fp.json beside HEAD.obj is where loading the head looks for its map.
                let map = self.face_requested.as_ref().map(|(_, map)| map.clone());
                let name = map
                    .as_deref()
                    .and_then(Path::file_name)
                    .map_or_else(|| "face.fp.json".to_string(), |n| n.to_string_lossy().into_owned());
                let dir = map
                    .as_deref()
                    .and_then(Path::parent)
                    .filter(|d| d.is_dir() && !crate::assets::is_bundled(d))
                    .map_or_else(|| self.dialog_dir(), Path::to_path_buf);
                self.dialog = Some(FileDialog::new(FilePurpose::SaveMap, &dir, &name));
            }
            crate::ui::fp_editor::EditorRequest::Guess => {
                match crate::face::guess::guess_feature_points(&editor.mesh) {
                    Ok(guess) => {
                        let before = editor.map.points.len();
                        for (id, v) in guess.map.points {
                            editor.map.points.entry(id).or_insert(v);
                        }
                        let placed = editor.map.points.len() - before;
                        let summary = crate::face::guess::placement_summary(&editor.map);
                        // The next click assigns the first point still unassigned.
                        let left = crate::face::guess::unassigned(&editor.map);
                        let next = match left.first() {
                            Some(f) => {
                                editor.selected = f.id;
                                "Click them on the face, then Apply"
                            }
                            None => "Check them, then Apply",
                        };
                        self.say(format!("Guessed {placed} feature points from the head's shape: {summary}. {next}"));
                    }
                    Err(e) => self.fail(e.to_string()),
                }
            }
            crate::ui::fp_editor::EditorRequest::Check => {
                editor.findings = Some(match (&self.face, &self.face_source) {
                    (Some(face), Some((mesh, map))) if face.rig.is_rigged() => {
                        let ranges = crate::synth::profiles::working_ranges();
                        let closed = crate::synth::viseme_profiles::viseme_frame(crate::mpeg4::Viseme::PP);
                        crate::face::check::check_face(mesh, map, &face.rig, &ranges, &closed)
                            .map(|r| (r.defects(), r.warnings()))
                            .map_err(|e| format!("Cannot check the face: {e}"))
                    }
                    _ => Err("Apply the map to the face first: the check runs on the rigged face".to_string()),
                });
            }
            crate::ui::fp_editor::EditorRequest::Apply => {
                let (mesh, map) = (editor.mesh.clone(), editor.map.clone());
                let face = self.face.clone();
                self.start_face_task(FaceTask::Rigged, move || {
                    let view = match &face {
                        Some(face) => face.rigged_again(&mesh, &map),
                        None => FaceView::new(&mesh, &map),
                    }
                    .map_err(|e| e.to_string())?;
                    Ok(LoadedFace::new(mesh, map, view, None))
                });
            }
        }
    }
}
