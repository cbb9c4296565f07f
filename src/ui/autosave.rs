//! Crash recovery: the open clip is written, atomically, to the app's data folder a moment
//! after each change, with the path of the file it belongs to on its first line. Each editor
//! window has its own autosaves, named with its process id, so that a second window neither
//! offers nor deletes the live work of the first: only the autosaves of processes that are gone
//! are offered. A clean save or close removes it; if the app dies (kill -9), the next start
//! finds it and offers it back.
//! The folder is `$DYNAFEX_DATA_DIR`, else `$XDG_DATA_HOME/dynafex`, else
//! `~/.local/share/dynafex`. No egui here.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use crate::clip::io::ClipError;
use crate::clip::{Clip, parse_clip, write_clip};
use crate::files::{read_text, write_atomic};

const HEADER: &str = "# dynafex autosave of: ";

/// The app's data folder.
pub fn data_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("DYNAFEX_DATA_DIR") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_DATA_HOME").filter(|d| !d.is_empty()) {
        return PathBuf::from(d).join("dynafex");
    }
    let home = std::env::var_os("HOME").map_or_else(std::env::temp_dir, PathBuf::from);
    home.join(".local/share/dynafex")
}

/// Where autosaves go.
pub fn autosave_dir() -> PathBuf {
    data_dir().join("autosave")
}

/// The autosave file of the clip at `original` (or of an untitled clip) written by the editor
/// whose process id is `owner`.
pub fn autosave_path(dir: &Path, original: Option<&Path>, owner: u32) -> PathBuf {
    let stem = match original {
        None => "untitled".to_string(),
        Some(p) => {
            // FNV-1a of the absolute path: one autosave per clip file and window.
            let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
            let hash = abs
                .to_string_lossy()
                .bytes()
                .fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3));
            let stem = p.file_stem().map_or_else(|| "clip".into(), |s| s.to_string_lossy().into_owned());
            format!("{stem}-{hash:016x}")
        }
    };
    dir.join(format!("{stem}.pid{owner}.toml"))
}

/// The process id in an autosave's name (`None` for one written before names carried it).
fn owner_of(autosave: &Path) -> Option<u32> {
    let stem = autosave.file_stem()?.to_string_lossy().into_owned();
    stem.rsplit_once(".pid")?.1.parse().ok()
}

/// Whether the process `pid` is running (on Linux, by /proc; elsewhere every other process
/// counts as gone, and its autosaves are offered as before).
fn is_running(pid: u32) -> bool {
    pid == std::process::id() || (cfg!(target_os = "linux") && Path::new(&format!("/proc/{pid}")).exists())
}

/// Writes this window's autosave of `clip`.
pub fn write(dir: &Path, original: Option<&Path>, clip: &Clip) -> Result<PathBuf, ClipError> {
    write_for(dir, original, clip, std::process::id())
}

/// Writes the autosave of `clip` as the window of process `owner` would (tests write one of a
/// process that is gone, as a crash leaves it).
pub fn write_for(dir: &Path, original: Option<&Path>, clip: &Clip, owner: u32) -> Result<PathBuf, ClipError> {
    crate::files::create_dir_all(dir)?;
    let path = autosave_path(dir, original, owner);
    let original_text = original
        .map(|p| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf()).to_string_lossy().into_owned())
        .unwrap_or_default();
    let text = format!("{HEADER}{original_text}\n{}", write_clip(clip));
    write_atomic(&path, text.as_bytes())?;
    Ok(path)
}

/// Removes this window's autosave of the clip at `original` (after a clean save or close).
pub fn discard(dir: &Path, original: Option<&Path>) {
    // A missing autosave is the normal case.
    std::fs::remove_file(autosave_path(dir, original, std::process::id())).ok();
}

/// An autosave found at start-up.
#[derive(Clone, Debug)]
pub struct Recovery {
    /// The autosave file.
    pub autosave: PathBuf,
    /// The clip file it belongs to (`None`: an untitled clip).
    pub original: Option<PathBuf>,
    /// When it was written.
    pub modified: Option<SystemTime>,
    /// The recovered clip.
    pub clip: Clip,
}

/// The autosaves left by sessions that did not close cleanly (their process gone), newest first.
/// Unreadable ones are skipped (and left for the user to inspect).
pub fn find(dir: &Path) -> Vec<Recovery> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut found: Vec<Recovery> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        // Another window's live work is not a crash's.
        .filter(|p| !owner_of(p).is_some_and(is_running))
        .filter_map(|autosave| {
            let text = read_text(&autosave).ok()?;
            let first = text.lines().next()?;
            let original = first.strip_prefix(HEADER)?.trim();
            let clip = parse_clip(&text).ok()?.clip;
            let modified = std::fs::metadata(&autosave).and_then(|m| m.modified()).ok();
            Some(Recovery {
                original: (!original.is_empty()).then(|| PathBuf::from(original)),
                autosave,
                modified,
                clip,
            })
        })
        .collect();
    found.sort_by_key(|r| std::cmp::Reverse(r.modified));
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The id of a process that has ended.
    fn gone_pid() -> u32 {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        child.wait().unwrap();
        child.id()
    }

    #[test]
    fn a_crashed_windows_autosave_is_found_with_its_clip_and_original() {
        let scratch = tempfile::tempdir().unwrap();
        let dir = scratch.path().to_path_buf();
        let original = dir.join("scene.toml");
        let mut clip = Clip::new(30.0);
        clip.name = "recovered".into();
        let gone = gone_pid();
        write_for(&dir, Some(&original), &clip, gone).unwrap();
        write_for(&dir, None, &Clip::new(25.0), gone).unwrap();
        let found = find(&dir);
        assert_eq!(found.len(), 2);
        let r = found.iter().find(|r| r.original.is_some()).unwrap();
        assert_eq!(r.clip, clip);
        assert_eq!(r.original.as_deref(), Some(original.as_path()));
    }

    #[test]
    fn a_live_windows_autosave_is_neither_offered_nor_discarded_by_another() {
        let scratch = tempfile::tempdir().unwrap();
        let dir = scratch.path().to_path_buf();
        let original = dir.join("scene.toml");
        // A window that is running: the init process stands in for it.
        let live = write_for(&dir, Some(&original), &Clip::new(25.0), 1).unwrap();
        // This window's own autosave of the same clip is another file.
        let own = write(&dir, Some(&original), &Clip::new(30.0)).unwrap();
        assert_ne!(live, own);
        assert!(find(&dir).is_empty(), "neither the live window's nor this one's is a crash's");
        discard(&dir, Some(&original));
        assert!(!own.exists() && live.exists(), "discarding removes this window's only");
    }
}
