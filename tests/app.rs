//! The editor driven headless through egui_kittest, by its labels, as a user would: play and
//! pause, add an episode then undo, edit the script, break the script, save and load, recover
//! an autosave, and a screenshot of the whole window compared with a recorded one (rendered on
//! the software Vulkan adapter; `UPDATE_SNAPSHOTS=1` re-records).
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

mod rigs;

use std::path::{Path, PathBuf};
use std::time::Duration;

use dynafex::ui::{AppOptions, DynafexApp};
use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;

/// A copy of the demo clip (and its audio and phonemes) in a scratch folder.
fn scratch_demo(name: &str) -> (PathBuf, PathBuf) {
    // Under target/tmp, emptied at each run, so test runs leave nothing in the system's /tmp.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("app-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo");
    for f in ["demo.toml", "demo.wav", "demo.phonemes.tsv"] {
        std::fs::copy(demo.join(f), dir.join(f)).unwrap();
    }
    let autosave = dir.join("autosave");
    (dir.join("demo.toml"), autosave)
}

fn harness(clip: &Path, autosave: &Path, wgpu: bool) -> Harness<'static, DynafexApp> {
    harness_stepping(clip, autosave, wgpu, 0.25)
}

/// [`harness`] with frames `step_secs` apart (a double-click needs two clicks within 0.3 s).
fn harness_stepping(clip: &Path, autosave: &Path, wgpu: bool, step_secs: f32) -> Harness<'static, DynafexApp> {
    let options = AppOptions {
        clip: Some(clip.to_path_buf()),
        autosave_dir: Some(autosave.to_path_buf()),
        no_audio: true,
        fill_panels: true,
        ..Default::default()
    };
    let mut builder = Harness::builder().with_size([1280.0, 800.0]).with_max_steps(50).with_step_dt(step_secs);
    if wgpu {
        builder = builder.wgpu();
    }
    let mut h = builder.build_eframe(move |cc| DynafexApp::new(cc, options));
    assert!(h.state_mut().wait_for_face(Duration::from_secs(60)), "the bundled face loads");
    h.run_ok();
    h
}

/// Steps the app until `done` holds or `secs` have passed (background jobs finish meanwhile).
fn step_until(h: &mut Harness<'static, DynafexApp>, secs: u64, done: impl Fn(&DynafexApp) -> bool) {
    let deadline = std::time::Instant::now() + Duration::from_secs(secs);
    while !done(h.state()) && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
        h.step();
    }
}

/// Whether PocketSphinx is here for the lip-sync tests (CI must have it).
fn sphinx_present() -> bool {
    let present = dynafex::speech::sphinx::available();
    if !present {
        dynafex::testing::skip("PocketSphinx is not installed");
    }
    present
}

fn click_at(h: &Harness<'static, DynafexApp>, pos: egui::Pos2) {
    h.event(egui::Event::PointerMoved(pos));
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: Default::default(),
        });
    }
}

#[test]
fn play_pause_changes_the_state_and_space_toggles_it() {
    let (clip, autosave) = scratch_demo("play");
    let mut h = harness(&clip, &autosave, false);
    assert!(!h.state_mut().is_playing());
    h.get_by_label("Play").click();
    h.run_steps(3);
    assert!(h.state_mut().is_playing());
    std::thread::sleep(Duration::from_millis(120));
    h.run_steps(2);
    assert!(h.state().playhead_secs() > 0.05, "the playhead moves while playing");
    h.get_by_label("Pause").click();
    h.run_steps(2);
    assert!(!h.state_mut().is_playing());
    let at = h.state().playhead_secs();
    h.key_press(egui::Key::Space);
    h.run_steps(2);
    assert!(h.state_mut().is_playing());
    h.key_press(egui::Key::Space);
    h.run_steps(2);
    assert!(!h.state_mut().is_playing());
    assert!(h.state().playhead_secs() >= at);
    // Frame stepping with the arrow keys.
    let frame = h.state().current_frame_index();
    h.key_press(egui::Key::ArrowRight);
    h.run_steps(2);
    assert_eq!(h.state().current_frame_index(), frame + 1);
    h.key_press(egui::Key::ArrowLeft);
    h.run_steps(2);
    assert_eq!(h.state().current_frame_index(), frame);
}

#[test]
fn adding_an_episode_then_undo_restores_the_clip() {
    let (clip, autosave) = scratch_demo("undo");
    let mut h = harness(&clip, &autosave, false);
    let before = h.state().document().clip().clone();
    h.get_by_label("Add episode").click();
    h.run_steps(3);
    assert_eq!(h.state().document().clip().episodes.len(), before.episodes.len() + 1);
    assert!(h.state().document().is_dirty());
    // The new episode is selected and shown in the inspector.
    assert!(h.query_by_label_contains("Episode ").is_some());
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(3);
    assert_eq!(*h.state().document().clip(), before);
    h.key_press_modifiers(egui::Modifiers::COMMAND | egui::Modifiers::SHIFT, egui::Key::Z);
    h.run_steps(3);
    assert_eq!(h.state().document().clip().episodes.len(), before.episodes.len() + 1);
}

#[test]
fn editing_the_script_updates_the_timeline_and_an_invalid_script_shows_its_error() {
    let (clip, autosave) = scratch_demo("script");
    let mut h = harness(&clip, &autosave, false);
    let episodes = h.state().document().clip().episodes.len();
    let text = h.state().script().text().to_string();
    // Remove the first episode in the text.
    let start = text.find("[[episodes]]").unwrap();
    let next = start + 1 + text[start + 1..].find("[[episodes]]").unwrap();
    let edited = format!("{}{}", &text[..start], &text[next..]);
    let editor = h.get_by_label("Clip script");
    editor.focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    h.get_by_label("Clip script").type_text(&edited);
    h.run_steps(3);
    assert_eq!(h.state().document().clip().episodes.len(), episodes - 1, "the script edit reached the clip");
    assert!(h.state().script().errors().is_empty());
    // Now break it: the clip keeps its last valid state, the error shows its line and column.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    h.get_by_label("Clip script").type_text("format_version = 1\nfps = \"fast\"\n");
    h.run_steps(3);
    assert_eq!(h.state().document().clip().episodes.len(), episodes - 1);
    assert!(h.query_by_label_contains("not applied").is_some(), "the error is shown");
    assert!(h.query_by_label_contains("2:").is_some(), "at its line");
    assert_eq!(h.state().script().text(), "format_version = 1\nfps = \"fast\"\n", "the text is kept as typed");
    h.get_by_label("Revert").click();
    h.run_steps(2);
    assert!(h.state().script().errors().is_empty());
}

#[test]
fn saving_and_loading_gives_back_the_edited_clip() {
    let (clip, autosave) = scratch_demo("save");
    let mut h = harness(&clip, &autosave, false);
    h.get_by_label("Add episode").click();
    h.run_steps(2);
    h.state_mut().autosave_now();
    assert!(std::fs::read_dir(&autosave).unwrap().count() == 1, "an autosave exists while unsaved");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run_steps(2);
    assert!(!h.state().document().is_dirty());
    assert_eq!(std::fs::read_dir(&autosave).unwrap().count(), 0, "saving removes the autosave");
    let back = dynafex::ui::document::Document::open(&clip).unwrap();
    assert_eq!(back.clip(), h.state().document().clip());
    // Save As writes a second file that opens the same.
    let other = clip.with_file_name("copy.toml");
    h.state_mut().save_as(&other);
    let copy = dynafex::ui::document::Document::open(&other).unwrap();
    assert_eq!(copy.clip().episodes, back.clip().episodes);
}

#[test]
fn an_autosave_left_by_a_crash_is_offered_and_restored() {
    let (clip, autosave) = scratch_demo("recover");
    let mut crashed = dynafex::ui::document::Document::open(&clip).unwrap().clip().clone();
    crashed.episodes.truncate(1);
    // Written by a window whose process has ended, as a crash leaves it.
    let mut gone = std::process::Command::new("true").spawn().unwrap();
    gone.wait().unwrap();
    let left = dynafex::ui::autosave::write_for(&autosave, Some(&clip), &crashed, gone.id()).unwrap();
    let mut h = harness(&clip, &autosave, false);
    assert_eq!(h.state().pending_recoveries(), 1);
    assert!(h.query_by_label("Recover unsaved changes?").is_some());
    h.get_by_label("Restore").click();
    h.run_steps(3);
    assert_eq!(h.state().document().clip().episodes.len(), 1);
    assert!(h.state().document().is_dirty(), "restored changes still need saving");
    assert_eq!(h.state().pending_recoveries(), 0);
    assert!(!left.exists(), "the crashed window's file is not offered again");
}

#[test]
fn a_second_window_does_not_offer_the_first_ones_live_autosave() {
    let (clip, autosave) = scratch_demo("two-windows");
    let mut live = dynafex::ui::document::Document::open(&clip).unwrap().clip().clone();
    live.episodes.truncate(1);
    // The first window's autosave: its process (init stands in for it) is running.
    let first = dynafex::ui::autosave::write_for(&autosave, Some(&clip), &live, 1).unwrap();
    let mut h = harness(&clip, &autosave, false);
    assert_eq!(h.state().pending_recoveries(), 0);
    assert!(h.query_by_label("Recover unsaved changes?").is_none());
    // This window's edits and clean close leave the first window's work where it was.
    h.state_mut().run(dynafex::ui::AppCommand::AddEpisode);
    h.run_steps(2);
    h.state_mut().autosave_now();
    h.state_mut().save_as(&clip);
    assert!(first.exists(), "the first window's autosave is its own");
}

#[test]
fn a_frame_range_gets_its_emotion_from_the_inspector() {
    let (clip, autosave) = scratch_demo("range");
    let mut h = harness(&clip, &autosave, false);
    let before = h.state().document().clip().episodes.len();
    h.state_mut().select_range(Some((50, 100)));
    h.run_steps(2);
    h.get_by_label("Set emotion on range").click();
    h.run_steps(2);
    let clip_now = h.state().document().clip().clone();
    assert_eq!(clip_now.episodes.len(), before + 1);
    assert_eq!(clip_now.episodes.last().unwrap().frames, Some([50, 100]));
    // The same range again refines that episode instead of adding one.
    h.run_steps(1);
    assert!(h.query_by_label("Refine emotion on range").is_some());
}

#[test]
fn an_emotion_set_on_a_range_wins_over_an_episode_starting_inside_it() {
    let (clip, autosave) = scratch_demo("range-override");
    let mut h = harness(&clip, &autosave, false);
    // Frames 75..110 (3.0 s to 4.4 s): the demo's surprise starts inside, at 3.3 s.
    let surprise = h.state().document().clip().episodes.iter().position(|e| e.start_secs == Some(3.3)).unwrap();
    assert_eq!(h.state().frame_emotions()[100].lead(), Some(surprise));
    h.state_mut().select_range(Some((75, 110)));
    h.run_steps(2);
    h.get_by_label("Set emotion on range").click();
    h.run_steps(3);
    // The frames are re-derived off the UI thread; the window shows the old ones meanwhile.
    assert!(h.state_mut().wait_for_derived(Duration::from_secs(60)));
    let set = h.state().document().clip().episodes.len() - 1;
    assert_eq!(h.state().document().clip().episodes[set].mode, dynafex::emotion::EpisodeMode::Override);
    let f = &h.state().frame_emotions()[100];
    assert_eq!(f.lead(), Some(set), "the range's own emotion shapes its frames");
    // Joy as the character's pattern warps it; none of the surprise.
    let [x, _, _, w] = f.emotion.axes();
    assert!(x > 0.9 && w.abs() < 1e-6, "{f:?}");
    assert!(f.episodes.iter().all(|(i, share)| *i == set || *share < 1e-3), "{f:?}");
    // Past the range the surprise shows again.
    assert_eq!(h.state().frame_emotions()[112].lead(), Some(surprise));
}

#[test]
fn the_editor_window_matches_its_recorded_image() {
    if let Err(e) = dynafex::render::GpuContext::new_headless() {
        dynafex::testing::skip(&format!("no GPU adapter, not even software Vulkan: {e}"));
        return;
    }
    let (clip, autosave) = scratch_demo("snapshot");
    let mut h = harness(&clip, &autosave, true);
    h.state_mut().run(dynafex::ui::AppCommand::NextFrame);
    h.run_ok();
    // Text rendering and MSAA differ slightly between software rasterisers: a small share of
    // pixels may differ.
    let options = egui_kittest::SnapshotOptions::new().threshold(2.0).max_failed_pixels(4000);
    h.snapshot_options("editor_demo", &options);
}

#[test]
fn feature_points_are_assigned_by_clicking_the_face_and_saved_as_a_map() {
    let (clip, autosave) = scratch_demo("fp");
    let mut h = harness(&clip, &autosave, false);
    h.state_mut().run(dynafex::ui::AppCommand::AssignFeaturePoints);
    h.run_steps(2);
    assert!(h.query_by_label_contains("assigned. Pick a point").is_some(), "the feature-point window is open");
    // Choose the nose tip (9.3) in the list, then click the middle of the face.
    h.get_by_label("Find").focus();
    h.get_by_label("Find").type_text("9.3");
    h.run_steps(2);
    h.get_by_label_contains("9.3 ").click();
    h.run_steps(2);
    let centre = h.state().viewport_rect().center();
    click_at(&h, centre);
    h.run_steps(3);
    let status = h.state().status_text().unwrap_or_default().to_string();
    assert!(status.starts_with("vertex "), "a vertex was picked: {status}");
    let map_path = clip.with_file_name("face.fp.json");
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::SaveMap, &map_path);
    let saved = dynafex::face::FeaturePointMap::parse(&std::fs::read_to_string(&map_path).unwrap()).unwrap();
    let nose = saved.points.get(&dynafex::mpeg4::FeaturePointId { group: 9, index: 3 }).copied();
    assert_eq!(Some(status.trim_start_matches("vertex ").parse::<u32>().unwrap()), nose);
    assert!(saved.points.len() >= 72, "the bundled map's other points are kept");
}

#[test]
fn the_feature_point_window_checks_the_face_as_face_check_does() {
    let (clip, autosave) = scratch_demo("fp-check");
    let mut h = harness(&clip, &autosave, false);
    h.state_mut().run(dynafex::ui::AppCommand::AssignFeaturePoints);
    h.run_steps(2);
    h.get_by_label("Check face").click();
    h.run_steps(3);
    assert!(h.query_by_label_contains("Check: no defects").is_some(), "the bundled head passes the check");
}

/// A scratch copy of the demo clip in the app, its own audio being imported: the lip-sync
/// dialog is open. Returns the harness and the clip's path.
fn importing_the_demo_audio(name: &str) -> (Harness<'static, DynafexApp>, PathBuf) {
    let (clip, autosave) = scratch_demo(name);
    let mut h = harness(&clip, &autosave, false);
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::ImportAudio, &clip.with_file_name("demo.wav"));
    h.run_steps(2);
    (h, clip)
}

/// Clicks the dialog's Lip-sync and waits for the job's status line, which it returns.
fn lip_sync_and_wait(h: &mut Harness<'static, DynafexApp>) -> String {
    h.get_by_label("Lip-sync").click();
    h.run_steps(2);
    step_until(h, 120, |app| app.status_text().unwrap_or_default().starts_with("Lip-sync"));
    h.state().status_text().unwrap_or_default().to_string()
}

#[test]
fn imported_audio_is_lip_synced_in_the_background_and_fills_the_phoneme_track() {
    if !sphinx_present() {
        return;
    }
    let (mut h, _) = importing_the_demo_audio("lipsync");
    assert!(h.query_by_label("Lip-sync audio").is_some());
    h.get_by_label("Lip-sync").click();
    h.run_steps(2);
    step_until(&mut h, 120, |app| app.document().clip().phonemes.file.is_none());
    let clip_now = h.state().document().clip().clone();
    assert!(
        clip_now.phonemes.file.is_none(),
        "the recognised track replaced the file track: {:?}",
        h.state().status_text()
    );
    assert_eq!(clip_now.phonemes.alphabet, dynafex::mpeg4::PhoneAlphabet::Arpabet);
    assert!(clip_now.phonemes.segments.len() > 30, "{} phonemes", clip_now.phonemes.segments.len());
    assert_eq!(clip_now.audio.as_deref(), Some("demo.wav"));
    // One edit: undo gives the old track back.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    assert!(h.state().document().clip().phonemes.file.is_some());
}

#[test]
fn the_words_heard_are_offered_to_correct_and_lip_sync_again_with() {
    if !sphinx_present() {
        return;
    }
    let (mut h, clip) = importing_the_demo_audio("lipsync-again");
    let status = lip_sync_and_wait(&mut h);
    assert!(status.starts_with("Lip-sync done"), "{status}");
    // The demo says "Oh, hello there! I am so happy to see you. ..." (scripts/make-demo-clip.py).
    let heard = status.split("heard \"").nth(1).and_then(|rest| rest.split('"').next()).unwrap_or_default();
    assert!(heard.split_whitespace().count() >= 8, "{status}");
    assert!(status.contains("Lip-sync again with a transcript"), "{status}");
    // The track keeps the words it was made from, all of them.
    let kept = h.state().document().clip().phonemes.words.clone().unwrap_or_default();
    assert!(kept.starts_with(heard.trim_end_matches(" …")), "{kept:?} against {heard:?}");
    // The command opens the dialog with them filled in.
    h.state_mut().run(dynafex::ui::AppCommand::LipsyncAgain);
    h.run_steps(2);
    let hint = "The words the phoneme track was made from are filled in: correct them, then lip-sync.";
    assert!(h.query_by_label(hint).is_some());
    let field = h.get_by_label("Transcript (optional; with it the phonemes follow the words):");
    let filled = field.value().unwrap_or_default();
    assert_eq!(filled, kept);
    assert!(filled.starts_with(heard.trim_end_matches(" …")), "{filled:?} against {heard:?}");
    assert!(filled.split_whitespace().count() >= heard.split_whitespace().count());
    // A correction, then the alignment: the status no longer reports words heard.
    field.focus();
    field.type_text(" you");
    h.run_steps(2);
    h.get_by_label("Lip-sync").click();
    h.run_steps(2);
    step_until(&mut h, 120, |app| {
        app.status_text().is_some_and(|s| s.starts_with("Lip-sync done") && !s.contains("heard"))
    });
    let status = h.state().status_text().unwrap_or_default().to_string();
    assert!(status.starts_with("Lip-sync done") && !status.contains("heard"), "{status}");
    assert!(h.state().document().clip().phonemes.segments.len() > 30);
    // Now the track keeps the transcript given, and the dialog starts from it.
    let corrected = format!("{filled} you");
    assert_eq!(h.state().document().clip().phonemes.words.as_deref(), Some(corrected.as_str()));
    h.state_mut().run(dynafex::ui::AppCommand::LipsyncAgain);
    h.run_steps(2);
    assert!(h.query_by_label(hint).is_some());
    let field = h.get_by_label("Transcript (optional; with it the phonemes follow the words):");
    assert_eq!(field.value().unwrap_or_default(), corrected);
    // The words are saved with the clip, and undo takes them back with the track.
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run_steps(2);
    let saved = dynafex::clip::io::load_clip(&clip).unwrap();
    assert_eq!(saved.clip.phonemes.words.as_deref(), Some(corrected.as_str()));
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    assert_eq!(h.state().document().clip().phonemes.words, Some(kept));
}

#[test]
fn a_transcript_longer_than_the_audio_is_lip_synced_with_a_warning_in_the_status_bar() {
    if !sphinx_present() {
        return;
    }
    let (mut h, _) = importing_the_demo_audio("lipsync-script");
    // The demo's words (scripts/make-demo-clip.py), then a line that was never recorded.
    let script = "Oh, hello there! I am so happy to see you. Wait, what was that? I am scared. \
                  No, it is only you. I love you, my friend. And this line was never recorded.";
    let input = h.get_by_label("Transcript (optional; with it the phonemes follow the words):");
    input.focus();
    input.type_text(script);
    h.run_steps(2);
    let status = lip_sync_and_wait(&mut h);
    assert!(status.starts_with("Lip-sync done"), "{status}");
    // ("and" may find a place in the last breath.)
    assert!(status.contains("this line was never recorded) were not placed"), "{status}");
    assert!(h.state().document().clip().phonemes.segments.len() > 30);
}

#[test]
fn a_face_loaded_from_a_file_is_named_by_the_clip_and_a_mesh_without_a_map_loads_unrigged() {
    let (clip, autosave) = scratch_demo("face");
    let dir = clip.parent().unwrap().to_path_buf();
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman");
    std::fs::copy(bundled.join("makehuman_head.obj"), dir.join("head.obj")).unwrap();
    std::fs::copy(bundled.join("makehuman_head.fp.json"), dir.join("head.fp.json")).unwrap();
    std::fs::copy(bundled.join("makehuman_head.obj"), dir.join("bare.obj")).unwrap();
    let mut h = harness(&clip, &autosave, false);
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::LoadFace, &dir.join("head.obj"));
    // The face loads on the loader thread; the clip names it once it has.
    assert!(h.state_mut().wait_for_face(Duration::from_secs(60)));
    h.run_steps(2);
    assert_eq!(h.state().document().clip().face.as_deref(), Some("head.obj"));
    // A mesh with no map beside it still loads, so its points can be assigned.
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::LoadFace, &dir.join("bare.obj"));
    h.run_steps(2);
    assert!(h.state_mut().wait_for_face(Duration::from_secs(60)));
    h.run_steps(2);
    let status = h.state().status_text().unwrap_or_default().to_string();
    assert!(status.contains("not rigged"), "{status}");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    assert_eq!(h.state().document().clip().face.as_deref(), Some("head.obj"), "undo gives the previous face back");
}

#[test]
fn the_file_menu_switches_to_the_built_in_head_and_undo_switches_back() {
    let (clip, autosave) = scratch_demo("builtin-head");
    let mut h = harness(&clip, &autosave, false);
    let before = h.state().document().clip().face.clone();
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Use the built-in head").click();
    h.run_steps(2);
    assert!(h.state_mut().wait_for_face(Duration::from_secs(60)));
    h.run_steps(2);
    let face = h.state().document().clip().face.clone().unwrap_or_default();
    assert!(face.ends_with("dynafex_head.obj"), "{face}");
    let status = h.state().status_text().unwrap_or_default().to_string();
    assert!(status.contains("dynafex_head.obj"), "{status}");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    assert_eq!(h.state().document().clip().face, before, "undo gives the previous face back");
}

#[test]
fn a_selected_range_is_re_recognised_and_only_that_part_of_the_track_changes() {
    if !sphinx_present() {
        return;
    }
    let (clip, autosave) = scratch_demo("relipsync");
    let mut h = harness(&clip, &autosave, false);
    let before = h.state().document().phonemes().to_vec();
    // Frames 50..100 are 2 s to 4 s.
    h.state_mut().select_range(Some((50, 100)));
    h.state_mut().run(dynafex::ui::AppCommand::RelipsyncRange);
    step_until(&mut h, 120, |app| app.document().clip().phonemes.file.is_none());
    let after = h.state().document().phonemes().to_vec();
    assert!(h.state().document().clip().phonemes.file.is_none(), "{:?}", h.state().status_text());
    // Every segment wholly outside 2..4 s is still there with its times (its symbol now in
    // ARPAbet: the demo's track was in espeak's alphabet).
    for b in before.iter().filter(|s| s.end_secs() <= 2.0 || s.start_secs() >= 4.0) {
        assert!(
            after.iter().any(|a| a.start_secs() == b.start_secs() && a.end_secs() == b.end_secs()),
            "{b:?} was kept"
        );
    }
    assert!(after.iter().any(|s| s.start_secs() >= 2.0 && s.end_secs() <= 4.0 && s.phone() != "SIL"));
    // The track stays contiguous and ordered.
    assert!(after.windows(2).all(|w| w[0].end_secs() <= w[1].start_secs() + 1e-9));
}

#[test]
fn exporting_png_frames_runs_in_the_background_and_writes_every_frame_of_the_range() {
    if let Err(e) = dynafex::render::GpuContext::new_headless() {
        dynafex::testing::skip(&format!("no GPU adapter, not even software Vulkan: {e}"));
        return;
    }
    let (clip, autosave) = scratch_demo("export");
    let mut h = harness(&clip, &autosave, false);
    h.state_mut().select_range(Some((10, 13)));
    let out = clip.with_file_name("frames");
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::ExportVideo, &out);
    step_until(&mut h, 60, |app| app.status_text().unwrap_or_default().starts_with("exported"));
    assert!(
        h.state().status_text().unwrap_or_default().starts_with("exported 3 frames"),
        "{:?}",
        h.state().status_text()
    );
    for i in 10..13 {
        let img = image::open(out.join(format!("frame_{i:05}.png"))).unwrap();
        assert_eq!((img.width(), img.height()), (512, 512));
    }
    // A .fap export of the clip reads back with every frame.
    let fap = clip.with_file_name("demo.fap");
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::ExportFap, &fap);
    let file = dynafex::mpeg4::FapFile::parse(&std::fs::read_to_string(&fap).unwrap()).unwrap();
    assert_eq!(file.frames.len(), h.state().frames().len());
}

#[test]
fn the_light_theme_with_an_episode_selected_matches_its_recorded_image() {
    if let Err(e) = dynafex::render::GpuContext::new_headless() {
        dynafex::testing::skip(&format!("no GPU adapter, not even software Vulkan: {e}"));
        return;
    }
    let (clip, autosave) = scratch_demo("snapshot-light");
    let mut h = harness(&clip, &autosave, true);
    h.state_mut().run(dynafex::ui::AppCommand::ToggleTheme);
    h.state_mut().run(dynafex::ui::AppCommand::AddEpisode);
    h.run_ok();
    let options = egui_kittest::SnapshotOptions::new().threshold(2.0).max_failed_pixels(4000);
    h.snapshot_options("editor_light_episode", &options);
}

#[test]
fn a_new_clip_plays_and_a_broken_clip_on_the_command_line_opens_as_a_clear_error() {
    let (clip, autosave) = scratch_demo("new");
    let mut h = harness(&clip, &autosave, false);
    h.state_mut().run(dynafex::ui::AppCommand::New);
    h.run_steps(2);
    assert_eq!(h.state().document().title(), "untitled");
    assert!(h.state_mut().wait_for_derived(Duration::from_secs(60)));
    assert_eq!(h.state().frames().len(), 125, "five seconds at 25 fps");
    h.get_by_label("Add episode").click();
    h.run_steps(2);
    assert_eq!(h.state().document().clip().episodes.len(), 1);
    // Unsaved: New again asks first.
    h.state_mut().run(dynafex::ui::AppCommand::New);
    h.run_steps(2);
    assert!(h.query_by_label("Unsaved changes").is_some());
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    assert_eq!(h.state().document().clip().episodes.len(), 1, "cancel keeps the work");

    let broken = clip.with_file_name("broken.toml");
    std::fs::write(&broken, "format_version = 1\nfps = -3\n").unwrap();
    let h2 = harness(&broken, &autosave, false);
    let status = h2.state().status_text().unwrap_or_default().to_string();
    assert!(status.contains("broken.toml") && status.contains("fps"), "{status}");
    assert_eq!(h2.state().document().title(), "untitled");
}

#[test]
fn the_animation_exports_as_glb_and_arkit_curves_from_the_file_menu() {
    let (clip, autosave) = scratch_demo("export-animation");
    let mut h = harness(&clip, &autosave, false);
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label("Export animation (glTF, ARKit curves)…").click();
    h.run_steps(2);
    assert!(h.query_by_label_contains(".glb (glTF)").is_some(), "the export dialog opens");
    let glb = clip.with_file_name("demo.glb");
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::ExportAnimation, &glb);
    step_until(&mut h, 60, |app| app.status_text().unwrap_or_default().starts_with("wrote"));
    let status = h.state().status_text().unwrap_or_default().to_string();
    assert!(status.contains("demo.glb") && status.contains("demo.wav"), "{status}");
    assert_eq!(&std::fs::read(&glb).unwrap()[..4], b"glTF");
    let csv = clip.with_file_name("demo.csv");
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::ExportAnimation, &csv);
    step_until(&mut h, 60, |app| app.status_text().unwrap_or_default().contains("demo.csv"));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + h.state().frames().len());
}

#[test]
fn a_blendshape_rig_loads_as_the_face_with_no_map() {
    let (clip, autosave) = scratch_demo("rig-face");
    let dir = clip.parent().unwrap().to_path_buf();
    let heads = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/dynafex");
    let mesh = dynafex::face::read_mesh(&heads.join("dynafex_head.obj")).unwrap();
    let map =
        dynafex::face::FeaturePointMap::parse(&std::fs::read_to_string(heads.join("dynafex_head.fp.json")).unwrap())
            .unwrap();
    let view = dynafex::render::FaceView::new(&mesh, &map).unwrap();
    std::fs::write(dir.join("rig.glb"), dynafex::export::gltf::arkit_head_glb(&view, "rig")).unwrap();
    let mut h = harness(&clip, &autosave, false);
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::LoadFace, &dir.join("rig.glb"));
    assert!(h.state_mut().wait_for_face(Duration::from_secs(60)));
    h.run_steps(2);
    let status = h.state().status_text().unwrap_or_default().to_string();
    assert!(status.starts_with("Face") && status.contains("rig.glb"), "{status}");
    assert_eq!(h.state().document().clip().face.as_deref(), Some("rig.glb"));
}

#[test]
fn a_rig_with_shapes_of_its_own_is_rigged_in_the_editor_by_its_feature_points() {
    let (clip, autosave) = scratch_demo("own-rig");
    let dir = clip.parent().unwrap().to_path_buf();
    let rig = rigs::own_names_glb(&dir);
    // Its map lacks 9.15, which the FAPU need: the rig loads unrigged, its shapes kept.
    let mut map: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rigs::builtin_map_path()).unwrap()).unwrap();
    map.as_object_mut().unwrap().remove("9.15");
    std::fs::write(rig.with_extension("fp.json"), map.to_string()).unwrap();
    let mut h = harness(&clip, &autosave, false);
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::LoadFace, &rig);
    assert!(h.state_mut().wait_for_face(Duration::from_secs(60)));
    h.run_steps(2);
    let status = h.state().status_text().unwrap_or_default().to_string();
    assert!(status.contains("not rigged") && status.contains("9.15"), "{status}");
    assert!(h.state().face().unwrap().rig.blend().is_none());
    // Assign 9.15 by clicking the face, then Apply: a blendshape rig of the file's own shapes.
    h.state_mut().run(dynafex::ui::AppCommand::AssignFeaturePoints);
    h.run_steps(2);
    h.get_by_label("Find").focus();
    h.get_by_label("Find").type_text("9.15");
    h.run_steps(2);
    h.get_by_label_contains("9.15 ").click();
    h.run_steps(2);
    let centre = h.state().viewport_rect().center();
    click_at(&h, centre);
    h.run_steps(3);
    h.get_by_label("Apply to face").click();
    h.run_steps(2);
    assert!(h.state_mut().wait_for_face(Duration::from_secs(60)), "rigged on the loader thread");
    h.run_steps(2);
    let status = h.state().status_text().unwrap_or_default().to_string();
    assert!(status.contains("rigged with the new map"), "{status}");
    let blend = h.state().face().unwrap().rig.blend().expect("a blendshape rig");
    assert_eq!(blend.targets.len(), 52);
    assert_eq!(blend.targets[17].name, "shape_17");
}

#[test]
fn a_head_with_no_map_gets_its_feature_points_guessed_in_the_editor_and_rigged() {
    let (clip, autosave) = scratch_demo("guess");
    let dir = clip.parent().unwrap().to_path_buf();
    let head = dir.join("bare_head.obj");
    std::fs::copy(rigs::root().join("assets/faces/dynafex/dynafex_head.obj"), &head).unwrap();
    let mut h = harness(&clip, &autosave, false);
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::LoadFace, &head);
    assert!(h.state_mut().wait_for_face(Duration::from_secs(60)));
    h.run_steps(2);
    assert!(!h.state().face().unwrap().rig.is_rigged(), "no map: unrigged");
    h.state_mut().run(dynafex::ui::AppCommand::AssignFeaturePoints);
    h.run_steps(2);
    h.get_by_label("Guess feature points").click();
    h.run_steps(2);
    let status = h.state().status_text().unwrap_or_default().to_string();
    assert!(status.starts_with("Guessed 8") || status.starts_with("Guessed 7"), "{status}");
    // How many of the 84 are placed, and the ones left to click named (the spine's top, the hair).
    let guessed = status.split_whitespace().nth(1).unwrap_or_default();
    assert!(status.contains(&format!(": {guessed} of 84 placed; still unassigned: ")), "{status}");
    assert!(
        status.contains("7.1 (top of spine, centre of head rotation)")
            && status.contains("11.5 (hair thickness over 11.4)")
            && status.ends_with("Click them on the face, then Apply"),
        "{status}"
    );
    // The editor names them too, each a link to select it.
    assert!(h.query_by_label("Still unassigned:").is_some(), "the editor lists the unassigned points");
    assert!(h.query_by_label("7.1").is_some() && h.query_by_label("11.5").is_some(), "{status}");
    h.get_by_label("Apply to face").click();
    h.run_steps(2);
    assert!(h.state_mut().wait_for_face(Duration::from_secs(60)), "rigged on the loader thread");
    h.run_steps(2);
    assert!(h.state().face().unwrap().rig.is_rigged(), "{:?}", h.state().status_text());
    // Check face flags no guessed point off its part (the tongue's 6.2 once sat on the lip).
    h.get_by_label("Check face").click();
    h.run_steps(2);
    assert!(h.query_by_label_contains("Check: ").is_some(), "the check ran");
    let off: Vec<String> = h.query_all_by_label_contains(": place it on ").filter_map(|n| n.value()).collect();
    assert!(off.is_empty(), "{off:?}");
}

#[test]
fn the_face_exports_as_an_arkit_rig_from_the_file_menu() {
    let (clip, autosave) = scratch_demo("arkit-head");
    let mut h = harness(&clip, &autosave, false);
    assert!(h.state_mut().wait_for_face(Duration::from_secs(60)));
    h.state_mut().run(dynafex::ui::AppCommand::ExportArkitHead);
    h.run_steps(2);
    assert!(h.query_by_label_contains("ARKit rig").is_some(), "the export dialog opens");
    let glb = clip.with_file_name("head_arkit.glb");
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::ExportArkitHead, &glb);
    step_until(&mut h, 120, |app| app.status_text().unwrap_or_default().starts_with("wrote"));
    let status = h.state().status_text().unwrap_or_default().to_string();
    assert!(status.contains("head_arkit.glb") && status.contains("52 blendshapes"), "{status}");
    let scene = dynafex::face::read_gltf_scene(&glb).unwrap();
    assert_eq!(scene.targets.len(), 52);
    assert_eq!(scene.targets[17].name, "jawOpen");
}

/// A press and, some frames later, a release at one place, as a hand clicks.
fn press_release_at(h: &mut Harness<'static, DynafexApp>, pos: egui::Pos2) {
    h.event(egui::Event::PointerMoved(pos));
    h.run_steps(1);
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: Default::default(),
        });
        h.run_steps(2);
    }
}

/// A drag as a hand makes it: press at `from`, `steps` moves to `to`, release, with `held`
/// down throughout; `let_go_first` releases the modifiers one frame before the button.
fn drag_along(
    h: &mut Harness<'static, DynafexApp>,
    from: egui::Pos2,
    to: egui::Pos2,
    steps: u32,
    held: egui::Modifiers,
    let_go_first: bool,
) {
    let button = |pressed, pos| egui::Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed,
        modifiers: held,
    };
    h.event(egui::Event::PointerMoved(from));
    h.event(egui::Event::ModifiersChanged(held));
    h.run_steps(1);
    h.event(button(true, from));
    h.run_steps(1);
    for k in 1..=steps {
        h.event(egui::Event::PointerMoved(from + (to - from) * (k as f32 / steps as f32)));
        h.run_steps(1);
    }
    if let_go_first {
        h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
        h.run_steps(1);
    }
    h.event(button(false, to));
    h.event(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    h.run_steps(2);
}

#[test]
fn an_invalid_script_keeps_the_keyboard_and_a_timeline_edit_made_meanwhile_survives_the_fix() {
    let (clip, autosave) = scratch_demo("script-focus");
    let mut h = harness(&clip, &autosave, false);
    let episodes = h.state().document().clip().episodes.len();
    let text = h.state().script().text().to_string();
    h.get_by_label("Clip script").focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    h.get_by_label("Clip script").type_text(&format!("{text}[[broken"));
    h.run_steps(3);
    assert!(h.query_by_label_contains("not applied").is_some(), "the text is invalid");
    assert!(h.get_by_label("Clip script").is_focused(), "the script keeps the keyboard while invalid");
    // "e" is the Add episode shortcut: typed in the script it is text.
    h.key_press(egui::Key::E);
    h.get_by_label("Clip script").type_text("e");
    h.run_steps(3);
    assert_eq!(h.state().document().clip().episodes.len(), episodes, "no shortcut ran while typing");
    assert!(h.state().script().text().ends_with("[[brokene"), "{:?}", h.state().script().text());
    // An edit elsewhere while the text is invalid (the timeline's Add episode).
    h.state_mut().run(dynafex::ui::AppCommand::AddEpisode);
    h.run_steps(2);
    assert_eq!(h.state().document().clip().episodes.len(), episodes + 1);
    // The text is fixed, with a change of its own: both edits are kept.
    let name = &h.state().document().clip().name.clone();
    let fixed = text.replace(&format!("name = \"{name}\""), "name = \"renamed\"");
    assert_ne!(fixed, text);
    h.get_by_label("Clip script").focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    h.get_by_label("Clip script").type_text(&fixed);
    h.run_steps(3);
    let now = h.state().document().clip().clone();
    assert_eq!(now.name, "renamed", "the script's change is applied");
    assert_eq!(now.episodes.len(), episodes + 1, "the episode added meanwhile is not deleted");
}

#[test]
fn a_petal_click_on_the_wheel_is_one_undo_step_and_undo_reverts_it_with_the_episode_selected() {
    let (clip, autosave) = scratch_demo("wheel-undo");
    let mut h = harness(&clip, &autosave, false);
    h.get_by_label("Add episode").click();
    h.run_steps(3);
    let before = h.state().document().clip().clone();
    let selection = h.state().selection();
    let steps = h.state().document().undo_len();
    let wheel = h.get_by_label("Plutchik wheel").rect();
    // Trust's petal (top right) at the basic ring, radius / g.
    let radius = wheel.width() * 0.5 - 2.0;
    let a = std::f32::consts::TAU / 8.0;
    let at = wheel.center() + egui::vec2(a.sin(), -a.cos()) * radius * 0.5;
    press_release_at(&mut h, at);
    h.run_steps(2);
    let after = h.state().document().clip().clone();
    assert_ne!(after, before, "the click changed the emotion");
    let episode = after.episodes.iter().find(|e| !before.episodes.contains(e)).unwrap();
    assert_eq!(episode.emotion, dynafex::clip::EmotionSpec::Named("trust".into()), "the petal keeps its name");
    assert_eq!(h.state().document().undo_len(), steps + 1, "one click, one undo step");
    assert_eq!(h.state().selection(), selection, "the episode stays selected");
    assert_eq!(h.get_by_label("Name").value().as_deref(), Some("trust"), "the Name field shows it");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(3);
    assert_eq!(*h.state().document().clip(), before, "Ctrl+Z undoes the wheel change");
    h.key_press_modifiers(egui::Modifiers::COMMAND | egui::Modifiers::SHIFT, egui::Key::Z);
    h.run_steps(3);
    assert_eq!(*h.state().document().clip(), after);
    // Edit > Undo does the same.
    h.get_by_label("Edit").click();
    h.run_steps(2);
    h.get_by_label_contains("Undo").click();
    h.run_steps(3);
    assert_eq!(*h.state().document().clip(), before, "Edit > Undo undoes the wheel change");
}

/// Where a frame (at 25 fps) sits in the timeline's ruler.
fn ruler_point(h: &Harness<'static, DynafexApp>, frame: u64) -> egui::Pos2 {
    use dynafex::ui::timeline::{HEADER_WIDTH, RULER_HEIGHT};
    let rect = h.get_by_label_contains("Timeline at").rect();
    let view = h.state().timeline().view;
    let x = rect.left() + HEADER_WIDTH + ((frame as f64 / 25.0 - view.scroll_secs) as f32) * view.px_per_sec;
    egui::pos2(x, rect.top() + RULER_HEIGHT * 0.5)
}

#[test]
fn a_shift_drag_range_starts_at_the_frame_pressed_and_a_frame_reads_the_same_however_reached() {
    let (clip, autosave) = scratch_demo("range-drag");
    let mut h = harness(&clip, &autosave, false);
    let (from, to) = (ruler_point(&h, 50), ruler_point(&h, 80));
    drag_along(&mut h, from, to, 10, egui::Modifiers::SHIFT, false);
    assert_eq!(h.state().timeline().range, Some((50, 80)), "the range starts where the button went down");
    // A click in the ruler, a step each way and Home/End all land on a frame's start.
    let at = ruler_point(&h, 40);
    press_release_at(&mut h, at);
    let reads = |h: &Harness<'static, DynafexApp>| {
        let (t, f) = (h.state().playhead_secs(), h.state().current_frame_index());
        assert!((t - f as f64 / 25.0).abs() < 1e-9, "frame {f} reads {t} s");
        f
    };
    assert_eq!(reads(&h), 40);
    h.key_press(egui::Key::ArrowRight);
    h.run_steps(2);
    assert_eq!(reads(&h), 41);
    h.key_press(egui::Key::ArrowLeft);
    h.run_steps(2);
    assert_eq!(reads(&h), 40);
    h.key_press(egui::Key::End);
    h.run_steps(2);
    assert_eq!(reads(&h) as usize, h.state().frames().len() - 1);
    h.key_press(egui::Key::Home);
    h.run_steps(2);
    assert_eq!(reads(&h), 0);
}

#[test]
fn a_slider_dragged_with_shift_moves_a_tenth_as_fast_and_takes_a_typed_value() {
    let (clip, autosave) = scratch_demo("fine-slider");
    let mut h = harness(&clip, &autosave, false);
    h.get_by_label("Add episode").click();
    h.run_steps(3);
    let index = h.state().document().clip().episodes.len() - 1;
    let intensity = |h: &Harness<'static, DynafexApp>| h.state().document().clip().episodes[index].intensity;
    assert_eq!(intensity(&h), 1.0);
    // Bring the slider into view first (the scroll animates over a few frames).
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "x").scroll_to_me();
    h.run_steps(10);
    let rail = h.get_by_role_and_label(egui::accesskit::Role::Slider, "x").rect();
    // The knob of 1.0 on 0..2 sits mid-rail; drag it 40 px right with Shift held.
    let from = egui::pos2(rail.center().x, rail.center().y);
    // Shift let go before the button: the drag stays fine to its end.
    drag_along(&mut h, from, from + egui::vec2(40.0, 0.0), 8, egui::Modifiers::SHIFT, true);
    let fine = intensity(&h) - 1.0;
    // 40 px over a range of 2 (the whole range over 400 px) is 0.2; a tenth of it is 0.02.
    assert!((fine - 0.02).abs() < 0.005, "moved {fine}");
    // The value box beside the rail takes a typed value.
    type_beside(&mut h, rail, "1.25");
    assert_eq!(intensity(&h), 1.25);
}

/// Types `text` into the value box beside a slider's rail, as a hand does: click it, select
/// all, type, Enter.
fn type_beside(h: &mut Harness<'static, DynafexApp>, rail: egui::Rect, text: &str) {
    let value_box = h
        .get_all_by_role(egui::accesskit::Role::SpinButton)
        .map(|n| n.rect())
        .find(|r| (r.center().y - rail.center().y).abs() < 4.0 && r.left() >= rail.right())
        .unwrap();
    press_release_at(h, value_box.center());
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.event(egui::Event::Text(text.into()));
    h.run_steps(1);
    h.key_press(egui::Key::Enter);
    h.run_steps(3);
}

#[test]
fn the_phoneme_track_is_labelled_with_mouth_shapes_on_request() {
    let (clip, autosave) = scratch_demo("phoneme-labels");
    let mut h = harness(&clip, &autosave, false);
    use dynafex::ui::timeline::PhonemeLabels;
    assert_eq!(h.state().timeline().view.phoneme_labels, PhonemeLabels::Phones);
    h.get_by_label("Phonemes as").click();
    h.run_steps(2);
    h.get_by_label("mouth shapes").click();
    h.run_steps(2);
    assert_eq!(h.state().timeline().view.phoneme_labels, PhonemeLabels::MouthShapes);
}

#[test]
fn the_emotion_row_is_resized_by_its_edge_and_overlapping_episodes_narrow_their_lanes() {
    let (clip, autosave) = scratch_demo("lanes");
    let mut h = harness(&clip, &autosave, false);
    let before = h.state().timeline().view;
    // Three more episodes at the playhead: six lanes in a row made for three.
    for _ in 0..3 {
        h.key_press(egui::Key::E);
        h.run_steps(2);
    }
    assert_eq!(h.state().timeline().view.emotion_px, before.emotion_px, "the row keeps its height");
    // Drag the row's lower edge, among the row names, 60 px down.
    use dynafex::ui::timeline::{HEADER_WIDTH, RULER_HEIGHT};
    let rect = h.get_by_label_contains("Timeline at").rect();
    let edge_y = rect.top() + RULER_HEIGHT + 44.0 + 30.0 + before.emotion_px;
    let from = egui::pos2(rect.left() + HEADER_WIDTH * 0.5, edge_y);
    drag_along(&mut h, from, from + egui::vec2(0.0, 60.0), 6, egui::Modifiers::NONE, false);
    let after = h.state().timeline().view;
    assert!(
        (after.emotion_px - (before.emotion_px + 60.0)).abs() < 1.0,
        "{} -> {}",
        before.emotion_px,
        after.emotion_px
    );
    assert_eq!(after.curves_px, before.curves_px);
    assert_eq!(h.state().playhead_secs(), 0.0, "resizing is not scrubbing");
}

#[test]
fn the_inspector_keeps_its_width_whatever_the_axis_names() {
    let (clip, autosave) = scratch_demo("inspector-width");
    let mut h = harness(&clip, &autosave, false);
    h.get_by_label("Add episode").click();
    h.run_steps(3);
    let left = h.get_by_label("Plutchik wheel").rect().left();
    let index = h.state().document().clip().episodes.len() - 1;
    for v in [[0.0, -0.5, 0.0, 0.0], [0.0, 0.0, 0.0, -0.5], [-0.4, 0.4, -0.4, 0.4]] {
        let mut e = h.state().document().clip().episodes[index].clone();
        e.emotion = dynafex::clip::EmotionSpec::Vector(v);
        h.state_mut().edit(dynafex::clip::EditCommand::ReplaceEpisode { index, episode: e }, None);
        h.run_steps(3);
        // "apprehension", "anticipation": long names in a column of their own width.
        assert_eq!(h.get_by_label("Plutchik wheel").rect().left(), left, "{v:?}");
    }
}

#[test]
fn the_script_scrolls_to_the_episode_selected_in_the_timeline() {
    let (clip, autosave) = scratch_demo("script-follows");
    let mut h = harness(&clip, &autosave, false);
    let top = h.get_by_label("Clip script").rect().top();
    // The demo's last episode (love, from 7.4 s), clicked in its lane.
    let last = h.state().document().clip().episodes.len() - 1;
    let view = h.state().timeline().view;
    let rect = h.get_by_label_contains("Timeline at").rect();
    let x = rect.left() + dynafex::ui::timeline::HEADER_WIDTH + ((8.0 - view.scroll_secs) as f32) * view.px_per_sec;
    let lane_top = rect.top() + dynafex::ui::timeline::RULER_HEIGHT + 44.0 + 30.0;
    press_release_at(&mut h, egui::pos2(x, lane_top + 20.0));
    h.run_steps(3);
    assert_eq!(h.state().selection(), dynafex::ui::timeline::Selection::Episode(last));
    let scrolled = h.get_by_label("Clip script").rect().top();
    assert!(scrolled < top - 500.0, "the script moved up to the episode: {top} -> {scrolled}");
}

#[test]
fn f1_and_the_help_menu_open_the_keyboard_shortcuts() {
    let (clip, autosave) = scratch_demo("shortcuts");
    let mut h = harness(&clip, &autosave, false);
    assert!(h.query_by_label("Orbit / zoom / reset the face").is_none());
    h.key_press(egui::Key::F1);
    h.run_steps(2);
    assert!(h.state().shows_shortcuts());
    assert!(h.query_by_label("Orbit / zoom / reset the face").is_some(), "the window shows after F1");
    h.key_press(egui::Key::F1);
    h.run_steps(2);
    assert!(h.query_by_label("Orbit / zoom / reset the face").is_none(), "F1 again closes it");
    // With the script panel holding the keyboard (as after a click in it): F1 types nothing, so
    // it still opens the shortcuts.
    h.get_by_label("Clip script").focus();
    h.run_steps(1);
    h.key_press(egui::Key::F1);
    h.run_steps(2);
    assert!(h.query_by_label("Orbit / zoom / reset the face").is_some(), "F1 while the script has the keyboard");
    h.key_press(egui::Key::F1);
    h.run_steps(2);
    h.get_by_label("Help").click();
    h.run_steps(2);
    // The menu item reads "Keyboard shortcuts F1" (label and shortcut).
    h.get_by_label_contains("Keyboard shortcuts").click();
    h.run_steps(2);
    assert!(h.query_by_label("Orbit / zoom / reset the face").is_some(), "the window shows from the Help menu");
}

#[test]
fn quitting_asks_about_unsaved_changes_and_undoing_every_edit_leaves_nothing_unsaved() {
    let (clip, autosave) = scratch_demo("quit");
    let mut h = harness(&clip, &autosave, false);
    h.get_by_label("Add episode").click();
    h.run_steps(3);
    assert!(h.state().document().is_dirty());
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Q);
    h.run_steps(2);
    assert!(h.state().is_asking_to_save(), "Ctrl+Q with unsaved changes asks");
    assert!(!h.state().is_closing());
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    assert!(!h.state().is_asking_to_save() && !h.state().is_closing(), "Cancel keeps the window");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    assert!(!h.state().document().is_dirty(), "every edit undone: nothing unsaved");
    assert!(!h.state().document().title().starts_with('*'), "{}", h.state().document().title());
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Q);
    h.run_steps(2);
    assert!(h.state().is_closing(), "nothing unsaved: Ctrl+Q quits at once");
    // With changes, Discard quits.
    let mut h = harness(&clip, &autosave, false);
    h.get_by_label("Add episode").click();
    h.run_steps(3);
    h.get_by_label("File").click();
    h.run_steps(2);
    h.get_by_label_contains("Quit").click();
    h.run_steps(2);
    h.get_by_label("Discard").click();
    h.run_steps(2);
    assert!(h.state().is_closing());
}

#[test]
fn every_press_of_a_key_runs_its_command_even_when_presses_queue_in_one_frame() {
    let (clip, autosave) = scratch_demo("key-presses");
    let mut h = harness(&clip, &autosave, false);
    h.key_press(egui::Key::Home);
    h.run_steps(2);
    assert_eq!(h.state().current_frame_index(), 0);
    // A slow frame: 13 presses arrive before the app draws again.
    for _ in 0..13 {
        for pressed in [true, false] {
            h.event(egui::Event::Key {
                key: egui::Key::ArrowRight,
                physical_key: None,
                pressed,
                repeat: false,
                modifiers: Default::default(),
            });
        }
    }
    h.run_steps(1);
    assert_eq!(h.state().current_frame_index(), 13);
}

#[test]
fn playback_run_to_the_end_rests_on_the_last_frame_and_the_ruler_still_seeks() {
    let (clip, autosave) = scratch_demo("play-to-end");
    let mut h = harness(&clip, &autosave, false);
    let last = h.state().frames().len() as u64 - 1;
    h.key_press(egui::Key::End);
    h.run_steps(1);
    for _ in 0..6 {
        h.key_press(egui::Key::ArrowLeft);
    }
    h.run_steps(1);
    assert_eq!(h.state().current_frame_index(), last - 6);
    h.key_press(egui::Key::Space);
    h.run_steps(1);
    // Until the clock reaches the clip's end and stops (a loaded machine takes longer).
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    while h.state_mut().is_playing() && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
        h.step();
    }
    h.run_steps(3);
    assert!(!h.state_mut().is_playing(), "stopped at the end");
    let (t, f) = (h.state().playhead_secs(), h.state().current_frame_index());
    assert_eq!(f, last);
    assert!((t - f as f64 / 25.0).abs() < 1e-9, "frame {f} reads {t} s");
    let readout = format!("{t:7.3} s   frame {f:>5} / {last}");
    assert!(h.query_by_label(&readout).is_some(), "the transport reads {readout:?}");
    // The view followed the playhead no further than the clip: its end shows near the right edge.
    let timeline = h.get_by_label_contains("Timeline at").rect();
    let end_x = ruler_point(&h, last + 1).x;
    assert!(
        end_x <= timeline.right() && end_x >= timeline.right() - 0.1 * timeline.width(),
        "the end at {end_x} in {timeline:?}"
    );
    let at = ruler_point(&h, 50);
    press_release_at(&mut h, at);
    assert_eq!(h.state().current_frame_index(), 50, "a click in the ruler seeks");
    // Play from the last frame starts over.
    h.key_press(egui::Key::End);
    h.key_press(egui::Key::Space);
    h.run_steps(1);
    assert!(h.state().playhead_secs() < 1.0, "{}", h.state().playhead_secs());
}

#[test]
fn an_axis_slider_drags_at_a_pace_scaled_to_its_range() {
    let (clip, autosave) = scratch_demo("axis-slider");
    let mut h = harness(&clip, &autosave, false);
    h.get_by_label("Add episode").click();
    h.run_steps(3);
    let index = h.state().document().clip().episodes.len() - 1;
    let z = |h: &Harness<'static, DynafexApp>| h.state().document().clip().episodes[index].emotion.axes().unwrap()[2];
    assert_eq!(z(&h), 0.0);
    let rail = h.get_by_role_and_label(egui::accesskit::Role::Slider, "z trust / disgust").rect();
    // The knob of 0 on [-2, 2] sits mid-rail; 24 px right is 0.24 (the range over 400 px).
    let from = rail.center();
    drag_along(&mut h, from, from + egui::vec2(24.0, 0.0), 6, egui::Modifiers::NONE, false);
    assert!((z(&h) - 0.24).abs() < 0.02, "moved {}", z(&h));
    // Shift: a tenth as fast.
    let before = z(&h);
    let knob = h.get_by_role_and_label(egui::accesskit::Role::Slider, "z trust / disgust").rect().center();
    drag_along(&mut h, knob, knob + egui::vec2(-50.0, 0.0), 6, egui::Modifiers::SHIFT, false);
    assert!((z(&h) - (before - 0.05)).abs() < 0.01, "moved {} from {before}", z(&h));
}

#[test]
fn save_as_on_the_bundled_demo_starts_outside_the_installed_assets_and_a_map_is_saved_beside_its_head() {
    let (clip, autosave) = scratch_demo("dialog-dirs");
    let demo = dynafex::ui::app::demo_clip();
    let mut h = harness(&demo, &autosave, false);
    h.state_mut().run(dynafex::ui::AppCommand::SaveAs);
    h.run_steps(1);
    let path = h.state().dialog_path().unwrap();
    assert!(!dynafex::assets::is_bundled(&path), "Save As suggests {}", path.display());
    assert_eq!(path.parent().unwrap(), dynafex::ui::file_dialog::documents_dir(), "the user's documents");
    assert_eq!(path.file_name().unwrap(), "demo.toml");
    h.key_press(egui::Key::Escape);
    h.run_steps(1);
    // A folder chosen once is where the next dialog starts.
    let dir = clip.parent().unwrap().to_path_buf();
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::ExportFap, &dir.join("demo.fap"));
    h.run_steps(1);
    h.state_mut().run(dynafex::ui::AppCommand::SaveAs);
    h.run_steps(1);
    assert_eq!(h.state().dialog_path().unwrap(), std::path::absolute(dir.join("demo.toml")).unwrap());
    h.key_press(egui::Key::Escape);
    h.run_steps(1);
    // The feature-point map of a head is offered as HEAD.fp.json beside HEAD.obj, where loading
    // the head finds it again.
    let head = dir.join("my_head.obj");
    std::fs::copy(rigs::root().join("assets/faces/dynafex/dynafex_head.obj"), &head).unwrap();
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::LoadFace, &head);
    assert!(h.state_mut().wait_for_face(Duration::from_secs(60)));
    h.run_steps(2);
    h.state_mut().run(dynafex::ui::AppCommand::AssignFeaturePoints);
    h.run_steps(2);
    h.get_by_label("Save map…").click();
    h.run_steps(2);
    assert_eq!(h.state().dialog_path().unwrap(), std::path::absolute(dir.join("my_head.fp.json")).unwrap());
}

#[test]
fn the_inspector_says_what_the_character_makes_of_an_episode_s_emotion() {
    let (clip, autosave) = scratch_demo("warp-share");
    let mut h = harness(&clip, &autosave, false);
    // The demo's first line: joy, which the extravert feels more strongly.
    h.state_mut().select(dynafex::ui::timeline::Selection::Episode(0));
    h.run_steps(2);
    assert!(h.query_by_label_contains("On the face at its peak: ecstasy").is_some());
    assert!(h.query_by_label_contains("the character's personality strengthens joy").is_some());
    assert!(h.query_by_label_contains("The character's share of it:").is_some());
}

#[test]
fn automatic_blinks_stay_put_when_an_episode_changes() {
    let (clip, autosave) = scratch_demo("blinks-stay");
    let mut h = harness(&clip, &autosave, false);
    let before = h.state().blink_times_secs().to_vec();
    assert!(before.len() >= 2, "{before:?}");
    // The last episode, made stronger: blinks before it keep their times.
    let mut doc_clip = h.state().document().clip().clone();
    let last = doc_clip.episodes.len() - 1;
    let start = doc_clip.episodes[last].start_and_sustain(25.0).unwrap().0;
    doc_clip.episodes[last].intensity = 1.5;
    let episode = doc_clip.episodes[last].clone();
    h.state_mut().edit(dynafex::clip::EditCommand::ReplaceEpisode { index: last, episode }, None);
    h.state_mut().wait_for_derived(Duration::from_secs(30));
    h.run_steps(2);
    let after = h.state().blink_times_secs().to_vec();
    let early = |b: &[f32]| b.iter().copied().filter(|t| f64::from(*t) < start - 0.5).collect::<Vec<_>>();
    assert!(!early(&before).is_empty());
    assert_eq!(early(&after), early(&before), "blinks before the edited episode stay put");
}

#[test]
fn importing_a_shorter_take_offers_to_fit_the_clip_to_the_speech() {
    if !sphinx_present() {
        return;
    }
    let (clip, autosave) = scratch_demo("fit-speech");
    // The demo's first 3.5 s as a new take.
    let take = clip.with_file_name("take2.wav");
    let mut reader = hound::WavReader::open(clip.with_file_name("demo.wav")).unwrap();
    let spec = reader.spec();
    let keep = (3.5 * f64::from(spec.sample_rate)) as usize * usize::from(spec.channels);
    let samples: Vec<i16> = reader.samples::<i16>().take(keep).map(Result::unwrap).collect();
    let mut writer = hound::WavWriter::create(&take, spec).unwrap();
    for s in samples {
        writer.write_sample(s).unwrap();
    }
    writer.finalize().unwrap();
    let mut h = harness(&clip, &autosave, false);
    let before = h.state().document().clip().clone();
    h.state_mut().file_chosen(dynafex::ui::file_dialog::FilePurpose::ImportAudio, &take);
    h.run_steps(2);
    let status = lip_sync_and_wait(&mut h);
    assert!(status.starts_with("Lip-sync done"), "{status}");
    let (old_secs, new_secs) = h.state().fit_offer().expect("the clip is offered a fit to the new speech");
    h.run_steps(2);
    assert!((old_secs - 9.16).abs() < 0.05 && (new_secs - 3.5).abs() < 0.05, "{old_secs} -> {new_secs}");
    h.get_by_label("Fit clip to speech").click();
    h.run_steps(2);
    assert!(h.state().fit_offer().is_none());
    let fitted = h.state().document().clip().clone();
    assert_eq!(fitted.duration_secs, Some(new_secs));
    let k = new_secs / old_secs;
    for (a, b) in before.episodes.iter().zip(&fitted.episodes) {
        let (sa, sb) = (a.start_and_sustain(25.0).unwrap(), b.start_and_sustain(25.0).unwrap());
        // Within a frame: an episode timed in frames stays on whole frames.
        assert!((sb.0 - sa.0 * k).abs() <= 0.04 && (sb.1 - sa.1 * k).abs() <= 0.04, "{a:?} -> {b:?}");
    }
    assert_eq!(fitted.audio.as_deref(), Some("take2.wav"));
    // One undo takes the fit back and keeps the new take.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    assert_eq!(h.state().document().clip().episodes, before.episodes);
    assert_eq!(h.state().document().clip().audio.as_deref(), Some("take2.wav"));
}

#[test]
fn a_layer_is_muted_and_the_jaw_softened_from_the_inspector_each_one_undo_step() {
    use dynafex::clip::layers::{Key, Layer};
    let (clip, autosave) = scratch_demo("layers-panel");
    let mut h = harness(&clip, &autosave, false);
    let mut brow = Layer::new("brow");
    brow.set_key("raise_l_i_eyebrow", Key::new(1.2, 250.0));
    h.state_mut().edit(dynafex::clip::EditCommand::SetLayers(vec![brow]), None);
    h.state_mut().wait_for_derived(Duration::from_secs(30));
    h.run_steps(2);
    let brow_at_30 = |h: &Harness<'static, DynafexApp>| h.state().frames()[30].values[30];
    let raised = brow_at_30(&h);
    assert!(
        h.query_by_label_contains("raise_l_i_eyebrow: 1 key").is_some(),
        "the clip panel lists the layer's channels"
    );
    // The clip panel is long: bring the layer into view first (the scroll animates over a few
    // frames), as a hand scrolls to it.
    h.get_by_label("mute").scroll_to_me();
    h.run_steps(10);
    h.get_by_label("mute").click();
    h.run_steps(2);
    h.state_mut().wait_for_derived(Duration::from_secs(30));
    h.run_steps(2);
    assert!(h.state().document().clip().layers[0].mute);
    assert!(brow_at_30(&h) < raised - 200.0, "muted: the brow as synthesised");
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    assert!(!h.state().document().clip().layers[0].mute, "one undo step unmutes it");
    // The articulation's jaw share, typed into its box.
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "jaw").scroll_to_me();
    h.run_steps(10);
    let rail = h.get_by_role_and_label(egui::accesskit::Role::Slider, "jaw").rect();
    type_beside(&mut h, rail, "0.4");
    assert_eq!(h.state().document().clip().articulation.jaw, 0.4);
}

/// The demo with one additive layer "hand" raising the left inner brow: 0 at 1.0 s, 300 at
/// 1.3 s (Bezier) and 0 at 1.8 s.
fn with_brow_layer(name: &str) -> (Harness<'static, DynafexApp>, dynafex::clip::layers::Layer) {
    use dynafex::clip::layers::{Interp, Key, Layer};
    let (clip, autosave) = scratch_demo(name);
    let mut h = harness_stepping(&clip, &autosave, false, 0.05);
    let mut hand = Layer::new("hand");
    hand.set_key("raise_l_i_eyebrow", Key::new(1.0, 0.0));
    hand.set_key("raise_l_i_eyebrow", Key { interp: Interp::Bezier, ..Key::new(1.3, 300.0) });
    hand.set_key("raise_l_i_eyebrow", Key::new(1.8, 0.0));
    h.state_mut().edit(dynafex::clip::EditCommand::SetLayers(vec![hand.clone()]), None);
    h.state_mut().wait_for_derived(Duration::from_secs(30));
    h.run_steps(3);
    (h, hand)
}

/// Where the curves row drew a key of the active layer in the last frame.
fn drawn_key(h: &Harness<'static, DynafexApp>, channel: &str, t: f64) -> egui::Pos2 {
    let drawn = &h.state().timeline().curve_editor.drawn;
    drawn.iter().find(|(k, _)| k.channel == channel && (k.time_secs - t).abs() < 1e-6).map(|(_, p)| *p).unwrap_or_else(
        || {
            panic!(
                "no key of {channel} at {t} s drawn: {:?}",
                drawn.iter().map(|(k, _)| k.time_secs).collect::<Vec<_>>()
            )
        },
    )
}

fn layers_of(h: &Harness<'static, DynafexApp>) -> Vec<dynafex::clip::layers::Layer> {
    h.state().document().clip().layers.clone()
}

fn undo(h: &mut Harness<'static, DynafexApp>) {
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
}

#[test]
fn a_key_dragged_in_the_curves_row_moves_in_time_and_value_snapped_to_frames_as_one_undo_step() {
    use dynafex::clip::layers::Interp;
    let (mut h, hand) = with_brow_layer("curve-drag");
    assert_eq!(h.state().timeline().curve_editor.layer.as_deref(), Some("hand"), "the clip's layer is active");
    let peak = drawn_key(&h, "raise_l_i_eyebrow", 1.3);
    let px_per_sec = h.state().timeline().view.px_per_sec;
    // 0.2 s later (and a pixel, which the frame snap takes away) and 20 px up.
    drag_along(&mut h, peak, peak + egui::vec2(0.2 * px_per_sec + 1.0, -20.0), 8, egui::Modifiers::NONE, false);
    let keys = layers_of(&h)[0].curves[0].keys.clone();
    assert_eq!(keys.len(), 3);
    let on_frame = |t: f64| (t * 25.0 - (t * 25.0).round()).abs() < 1e-6;
    assert!(on_frame(keys[1].time_secs) && (keys[1].time_secs - 1.5).abs() < 0.03, "on a frame: {}", keys[1].time_secs);
    assert!(keys[1].value > 310.0, "raised: {}", keys[1].value);
    assert_eq!(keys[1].interp, Interp::Bezier, "a moved key keeps its interpolation");
    assert_eq!(h.state().selection(), dynafex::ui::timeline::Selection::Keys);
    assert_eq!(h.state().playhead_secs(), 0.0, "dragging a key is not scrubbing");
    // Alt frees the time from the frames.
    let moved = drawn_key(&h, "raise_l_i_eyebrow", keys[1].time_secs);
    drag_along(&mut h, moved, moved + egui::vec2(2.3 * px_per_sec / 25.0, 0.0), 4, egui::Modifiers::ALT, false);
    let t = layers_of(&h)[0].curves[0].keys[1].time_secs;
    assert!((t - keys[1].time_secs - 0.092).abs() < 0.01 && !on_frame(t), "off the frames with Alt: {t}");
    undo(&mut h);
    undo(&mut h);
    assert_eq!(layers_of(&h), vec![hand], "each drag was one undo step");
}

#[test]
fn keys_are_box_selected_scaled_copied_pasted_at_the_playhead_and_deleted() {
    let (mut h, hand) = with_brow_layer("curve-box");
    let (first, peak, last) = (
        drawn_key(&h, "raise_l_i_eyebrow", 1.0),
        drawn_key(&h, "raise_l_i_eyebrow", 1.3),
        drawn_key(&h, "raise_l_i_eyebrow", 1.8),
    );
    // A box from empty space around the three keys selects them.
    let (from, to) = (egui::pos2(first.x - 12.0, peak.y - 3.0), egui::pos2(last.x + 12.0, first.y + 8.0));
    drag_along(&mut h, from, to, 6, egui::Modifiers::NONE, false);
    assert_eq!(h.state().timeline().curve_editor.selected.len(), 3, "the box takes all three");
    assert_eq!(layers_of(&h), vec![hand.clone()], "selecting changes nothing");
    // Ctrl-drag the last key twice as far from the first: the three keys' times scale about it.
    let px_per_sec = h.state().timeline().view.px_per_sec;
    drag_along(&mut h, last, last + egui::vec2(0.8 * px_per_sec, 0.0), 8, egui::Modifiers::COMMAND, false);
    let times: Vec<f64> = layers_of(&h)[0].curves[0].keys.iter().map(|k| k.time_secs).collect();
    assert_eq!(times.len(), 3);
    assert!(
        (times[0] - 1.0).abs() < 1e-9 && (times[1] - 1.6).abs() < 0.041 && (times[2] - 2.6).abs() < 0.041,
        "{times:?}"
    );
    undo(&mut h);
    assert_eq!(layers_of(&h), vec![hand.clone()]);
    // Select the three again (the scaled keys' times are gone with the undo).
    drag_along(&mut h, from, to, 6, egui::Modifiers::NONE, false);
    assert_eq!(h.state().timeline().curve_editor.selected.len(), 3);
    // Copy, move the playhead to frame 125 (5 s), paste: the three keys again from there.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::C);
    h.run_steps(2);
    let at = ruler_point(&h, 125);
    press_release_at(&mut h, at);
    assert!((h.state().playhead_secs() - 5.0).abs() < 1e-9);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::V);
    h.run_steps(2);
    let keys = layers_of(&h)[0].curves[0].keys.clone();
    let pasted: Vec<(f64, f64)> =
        keys[3..].iter().map(|k| ((k.time_secs * 1000.0).round() / 1000.0, k.value)).collect();
    assert_eq!(pasted, vec![(5.0, 0.0), (5.3, 300.0), (5.8, 0.0)]);
    assert_eq!(keys[4].interp, hand.curves[0].keys[1].interp, "a pasted key keeps its interpolation");
    // Delete takes the pasted (now selected) keys away; one undo brings them back.
    h.key_press(egui::Key::Delete);
    h.run_steps(2);
    assert_eq!(layers_of(&h), vec![hand.clone()]);
    undo(&mut h);
    assert_eq!(layers_of(&h)[0].curves[0].keys.len(), 6);
}

#[test]
fn a_key_is_added_by_double_click_and_at_the_playhead_on_a_channel_found_by_search() {
    let (mut h, _) = with_brow_layer("curve-add");
    // Focus the brow channel by clicking its key, then double-click empty space at 3 s.
    let peak = drawn_key(&h, "raise_l_i_eyebrow", 1.3);
    press_release_at(&mut h, peak);
    let first = drawn_key(&h, "raise_l_i_eyebrow", 1.0);
    let px_per_sec = h.state().timeline().view.px_per_sec;
    let spot = egui::pos2(first.x + 2.0 * px_per_sec, first.y);
    h.event(egui::Event::PointerMoved(spot));
    // Long enough after the click on the key for the two clicks not to make a triple click.
    h.run_steps(12);
    // Two clicks, frames 0.05 s apart here: inside a double-click's 0.3 s.
    for pressed in [true, false, true, false] {
        h.event(egui::Event::PointerButton {
            pos: spot,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: Default::default(),
        });
        h.step();
    }
    h.run_steps(2);
    let keys = layers_of(&h)[0].curves[0].keys.clone();
    assert_eq!(keys.len(), 4, "double-click adds a key");
    assert!((keys[3].time_secs - 3.0).abs() < 1e-9, "at the time under the pointer: {}", keys[3].time_secs);
    assert!(keys[3].value.abs() < 10.0, "at the value under the pointer (the zero line): {}", keys[3].value);
    // Pick open_jaw from the searchable channel list and key it at the playhead (frame 50).
    let at = ruler_point(&h, 50);
    press_release_at(&mut h, at);
    h.get_by_label("Channel").click();
    h.run_steps(2);
    assert!(h.query_by_label("5 raise_b_midlip").is_some(), "the whole list before a search");
    h.event(egui::Event::Text("open_j".into()));
    h.run_steps(2);
    assert!(h.query_by_label("5 raise_b_midlip").is_none(), "the list is filtered");
    h.get_by_label("3 open_jaw").click();
    h.run_steps(2);
    assert_eq!(h.state().timeline().curve_editor.channel.as_deref(), Some("open_jaw"));
    h.key_press(egui::Key::K);
    h.run_steps(2);
    let layer = &layers_of(&h)[0];
    let jaw = layer.curve("open_jaw").expect("a curve on open_jaw");
    assert_eq!(jaw.keys.len(), 1);
    assert!((jaw.keys[0].time_secs - 2.0).abs() < 1e-9);
    assert_eq!(jaw.keys[0].value, 0.0, "an additive key at the playhead leaves the face as it is");
}

#[test]
fn the_inspector_edits_a_selected_key_s_value_and_interpolation_and_a_bezier_handle_drags() {
    use dynafex::clip::layers::Interp;
    let (mut h, _) = with_brow_layer("curve-inspector");
    let peak = drawn_key(&h, "raise_l_i_eyebrow", 1.3);
    press_release_at(&mut h, peak);
    assert!(h.query_by_label("Channel: raise_l_i_eyebrow").is_some(), "the inspector shows the key");
    // Type a value.
    let row = h.get_by_label("Value (FAPU)").rect();
    let value_box = h
        .get_all_by_role(egui::accesskit::Role::SpinButton)
        .map(|n| n.rect())
        .find(|r| (r.center().y - row.center().y).abs() < 6.0 && r.left() > row.left())
        .unwrap();
    press_release_at(&mut h, value_box.center());
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.event(egui::Event::Text("-150".into()));
    h.run_steps(1);
    h.key_press(egui::Key::Enter);
    h.run_steps(3);
    assert_eq!(layers_of(&h)[0].curves[0].keys[1].value, -150.0);
    // Drag the peak's right handle (a third of the way to the next key, flat) 30 px up.
    h.state_mut().wait_for_derived(Duration::from_secs(30));
    h.run_steps(2);
    let peak = drawn_key(&h, "raise_l_i_eyebrow", 1.3);
    let px_per_sec = h.state().timeline().view.px_per_sec;
    let handle = peak + egui::vec2(0.5 / 3.0 * px_per_sec, 0.0);
    drag_along(&mut h, handle, handle + egui::vec2(0.0, -30.0), 6, egui::Modifiers::NONE, false);
    let key = layers_of(&h)[0].curves[0].keys[1].clone();
    let [dt, dv] = key.right.expect("the handle is set");
    assert!((dt - 0.5 / 3.0).abs() < 0.02 && dv > 10.0, "handle {dt} s, {dv}");
    assert_eq!(key.time_secs, 1.3, "the key itself stays");
    // Interpolation from the inspector's list.
    h.get_by_label("Interpolation").click();
    h.run_steps(2);
    h.get_by_label("linear").click();
    h.run_steps(2);
    assert_eq!(layers_of(&h)[0].curves[0].keys[1].interp, Interp::Linear);
}

#[test]
fn a_phoneme_hits_harder_and_a_whispered_range_softens_the_jaw_from_the_inspector() {
    let (clip, autosave) = scratch_demo("articulation-range");
    let mut h = harness(&clip, &autosave, false);
    // The third phoneme's strength, typed into its slider's box.
    h.state_mut().select(dynafex::ui::timeline::Selection::Phoneme(2));
    h.run_steps(2);
    let rail = h.get_by_role_and_label(egui::accesskit::Role::Slider, "strength").rect();
    type_beside(&mut h, rail, "2");
    let segment = h.state().document().phonemes()[2].clone();
    assert_eq!(h.state().document().clip().phonemes.strength_of(&segment), 2.0, "kept on the phoneme track");
    // Frames 50..75 (2 s to 3 s) get a jaw share of 0.3.
    h.state_mut().select_range(Some((50, 75)));
    h.run_steps(2);
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "range jaw").scroll_to_me();
    h.run_steps(10);
    let rail = h.get_by_role_and_label(egui::accesskit::Role::Slider, "range jaw").rect();
    type_beside(&mut h, rail, "0.3");
    h.get_by_label("Set articulation on range").click();
    h.run_steps(2);
    let a = h.state().document().clip().articulation.clone();
    let keys: Vec<(f64, f64)> = a.jaw_keys.iter().map(|k| (k.time_secs, k.value)).collect();
    assert_eq!(keys, vec![(1.9, 1.0), (2.0, 0.3), (3.0, 0.3), (3.1, 1.0)], "eased in and out over 0.1 s");
    assert!(a.lips_keys.iter().all(|k| k.value == 1.0));
    undo(&mut h);
    assert!(h.state().document().clip().articulation.jaw_keys.is_empty(), "one undo step");
}

#[test]
fn keys_copied_as_clipboard_text_paste_into_another_clip_through_the_window_system_s_paste() {
    use dynafex::clip::layers::{Key, keys_to_text};
    let (clip, autosave) = scratch_demo("curve-clipboard");
    let mut h = harness(&clip, &autosave, false);
    assert!(layers_of(&h).is_empty());
    // What another window's Ctrl+C put on the clipboard: a brow raise, 0.3 s from its start.
    let text = keys_to_text(&[
        ("raise_l_i_eyebrow".to_string(), Key::new(0.0, 0.0)),
        ("raise_l_i_eyebrow".to_string(), Key::new(0.3, 200.0)),
    ]);
    let at = ruler_point(&h, 50);
    press_release_at(&mut h, at);
    h.event(egui::Event::Paste(text));
    h.run_steps(2);
    let layers = layers_of(&h);
    assert_eq!(layers.len(), 1, "a layer is made for them");
    let keys: Vec<(f64, f64)> = layers[0]
        .curve("raise_l_i_eyebrow")
        .unwrap()
        .keys
        .iter()
        .map(|k| ((k.time_secs * 1e6).round() / 1e6, k.value))
        .collect();
    assert_eq!(keys, vec![(2.0, 0.0), (2.3, 200.0)], "pasted at the playhead");
}

#[test]
fn dragging_a_brow_point_with_pose_on_keys_the_faps_that_move_it_so_that_it_follows_the_pointer() {
    let (clip, autosave) = scratch_demo("pose");
    let mut h = harness(&clip, &autosave, false);
    let at = ruler_point(&h, 30);
    press_release_at(&mut h, at);
    h.get_by_label("Pose").click();
    h.run_steps(2);
    let brow = |h: &mut Harness<'static, DynafexApp>| {
        h.state_mut().pose_handles().into_iter().find(|p| p.point.to_string() == "4.1").expect("the left inner brow")
    };
    let before = brow(&mut h);
    assert_eq!(
        before.faps.iter().map(|f| f.info().name).collect::<Vec<_>>(),
        ["raise_l_i_eyebrow", "squeeze_l_eyebrow"]
    );
    drag_along(&mut h, before.at, before.at + egui::vec2(0.0, -15.0), 6, egui::Modifiers::NONE, false);
    let layers = layers_of(&h);
    assert_eq!(layers.len(), 1, "a layer is made for the pose");
    let raise = layers[0].curve("raise_l_i_eyebrow").expect("the brow's raise is keyed");
    assert_eq!(raise.keys.len(), 1);
    assert!((raise.keys[0].time_secs - 1.2).abs() < 1e-9, "at the playhead: {}", raise.keys[0].time_secs);
    assert!(raise.keys[0].value > 20.0, "raised: {}", raise.keys[0].value);
    assert_eq!(h.state().playhead_secs(), 1.2, "posing is not scrubbing");
    // The face now puts the point where the pointer let go of it.
    h.state_mut().wait_for_derived(Duration::from_secs(30));
    h.run_steps(2);
    let after = brow(&mut h);
    assert!(
        (after.at.y - (before.at.y - 15.0)).abs() < 3.0 && (after.at.x - before.at.x).abs() < 3.0,
        "{:?} -> {:?}",
        before.at,
        after.at
    );
    undo(&mut h);
    assert!(layers_of(&h).is_empty(), "the drag was one undo step");
}

#[test]
fn a_face_that_does_not_move_a_keyed_channel_keeps_the_key_and_names_it() {
    use dynafex::clip::layers::{Key, Layer};
    let (clip, autosave) = scratch_demo("unmoved-channel");
    let dir = clip.parent().unwrap().to_path_buf();
    rigs::arkit_glb(&dir);
    let mut h = harness(&clip, &autosave, false);
    let mut hand = Layer::new("hand");
    hand.set_key("raise_l_ear", Key::new(1.0, 200.0));
    h.state_mut().edit(dynafex::clip::EditCommand::SetLayers(vec![hand.clone()]), None);
    h.run_steps(2);
    assert!(h.query_by_label("layer 'hand': raise_l_ear").is_none(), "the built-in head moves its ears");
    // ARKit's 52 shapes have none for the ears.
    h.state_mut().edit(dynafex::clip::EditCommand::SetFace(Some("arkit.glb".into())), None);
    h.run_steps(2);
    assert!(h.state_mut().wait_for_face(Duration::from_secs(60)), "the rig loads");
    h.run_steps(3);
    assert_eq!(
        h.get_all_by_label_contains("this face does not move").count(),
        2,
        "in the status bar and the inspector"
    );
    assert!(h.query_by_label("layer 'hand': raise_l_ear").is_some(), "the inspector names the key");
    assert_eq!(layers_of(&h), vec![hand], "and keeps it");
}
