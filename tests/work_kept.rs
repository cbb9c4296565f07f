//! Work is never lost: a writer killed at any moment leaves the old file or the new one, never a
//! mix; a full disk and a folder that cannot be written give a clear error, a non-zero exit and
//! no half-written file; the editor's document stays unsaved and dirty when its save fails.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("kept-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A copy of the demo clip with its audio and phonemes.
fn demo_in(dir: &Path) -> PathBuf {
    for f in ["demo.toml", "demo.wav", "demo.phonemes.tsv"] {
        std::fs::copy(root().join("assets/demo").join(f), dir.join(f)).unwrap();
    }
    dir.join("demo.toml")
}

fn dynafex(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dynafex"));
    c.args(args);
    c
}

/// splitmix64, for kill times that are the same on every run.
fn next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Runs `command` (which writes `target`) `times` times, killed at a moment spread over its
/// whole run; before each run `target` holds `old`. After each kill `target` must be `old` or
/// `new` (what an unkilled run writes), byte for byte.
fn killed_at_random(what: &str, target: &Path, old: &[u8], times: u32, command: impl Fn() -> Command) {
    std::fs::write(target, old).unwrap();
    let started = Instant::now();
    let status = command().status().unwrap();
    let full = started.elapsed();
    assert!(status.success(), "{what}: an unkilled run fails");
    let new = std::fs::read(target).unwrap();
    assert_ne!(new, old, "{what}: the run changes the file");
    let mut state = 0x5eed_u64 ^ u64::from(times);
    let (mut saw_old, mut saw_new) = (0, 0);
    for k in 0..times {
        std::fs::write(target, old).unwrap();
        let wait = full.mul_f64((next(&mut state) % 1000) as f64 / 1000.0 * 1.1);
        let mut child = command().spawn().unwrap();
        std::thread::sleep(wait);
        let _ = child.kill();
        child.wait().unwrap();
        let now = std::fs::read(target).unwrap();
        if now == old {
            saw_old += 1;
        } else if now == new {
            saw_new += 1;
        } else {
            panic!("{what}: killed after {wait:?} (run {k}), the file is neither the old nor the new one");
        }
    }
    eprintln!("{what}: {times} kills over {full:?}: {saw_old} left the old file, {saw_new} the new");
}

#[test]
fn a_clip_a_fap_and_an_export_killed_at_any_moment_leave_the_old_file_or_the_new() {
    let dir = scratch("kill");
    let clip = demo_in(&dir);
    // `format` rewrites the clip in its canonical form: the old file is the demo with a comment.
    let mut old_clip = std::fs::read(&clip).unwrap();
    old_clip.extend_from_slice(b"\n# written by hand\n");
    let c = clip.display().to_string();
    killed_at_random("format", &clip, &old_clip, 20, || dynafex(&["format", &c]));
    let fap = dir.join("out.fap");
    let f = fap.display().to_string();
    killed_at_random("export-fap", &fap, b"2.1 old 25 0\n", 20, || dynafex(&["export-fap", &c, "-o", &f]));
    let glb = dir.join("out.glb");
    let g = glb.display().to_string();
    killed_at_random("export .glb", &glb, b"not yet a glb", 12, || dynafex(&["export", &c, "-o", &g]));
}

/// A process whose files may grow to `bytes` at most (a full disk, as far as it can tell):
/// `prlimit` sets the limit, and SIGXFSZ is ignored so that a write past it fails with an error
/// instead of killing the process.
fn on_a_full_disk(bytes: u64, args: &[&str]) -> std::process::Output {
    let exe = env!("CARGO_BIN_EXE_dynafex");
    let script = format!("trap '' XFSZ; exec prlimit --fsize={bytes} \"$0\" \"$@\"");
    Command::new("bash").arg("-c").arg(script).arg(exe).args(args).output().unwrap()
}

#[test]
fn a_full_disk_and_a_folder_that_cannot_be_written_are_clear_errors_and_leave_no_file() {
    let dir = scratch("full");
    let clip = demo_in(&dir);
    let c = clip.display().to_string();
    let fap = dir.join("out.fap");
    let o = on_a_full_disk(4096, &["export-fap", &c, "-o", &fap.display().to_string()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "a runtime failure: {err}");
    assert!(err.contains("out.fap") && err.to_lowercase().contains("too large"), "{err}");
    assert!(!fap.exists(), "no half-written .fap");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "the temporary file is removed: {leftovers:?}");
    // The clip rewritten on a full disk stays as it was.
    let before = std::fs::read(&clip).unwrap();
    let o = on_a_full_disk(1024, &["format", &c]);
    assert_ne!(o.status.code(), Some(0));
    assert_eq!(std::fs::read(&clip).unwrap(), before, "the clip is untouched");
    // A folder that cannot be written, even by root: /proc.
    let o = dynafex(&["export-fap", &c, "-o", "/proc/dynafex-cannot-write/out.fap"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("/proc/dynafex-cannot-write/out.fap"), "the error names the file: {err}");
}

#[test]
fn a_document_whose_save_fails_stays_unsaved_and_dirty() {
    let dir = scratch("doc");
    let clip = demo_in(&dir);
    let mut doc = dynafex::ui::document::Document::open(&clip).unwrap();
    let mut edited = doc.clip().clone();
    edited.name = "edited".into();
    doc.apply(dynafex::clip::EditCommand::SetName(edited.name.clone())).unwrap();
    assert!(doc.is_dirty());
    let err = doc.save_as(Path::new("/proc/dynafex-cannot-write/clip.toml")).unwrap_err().to_string();
    assert!(err.contains("/proc/dynafex-cannot-write/clip.toml"), "{err}");
    assert!(doc.is_dirty(), "still unsaved");
    assert_eq!(doc.path(), Some(clip.as_path()), "still the file it was");
    assert_eq!(doc.clip().name, "edited", "the edit is kept");
    // Saving where it can then works, and only then is the document clean.
    doc.save().unwrap();
    assert!(!doc.is_dirty());
}
