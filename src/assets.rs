//! Where the bundled assets are: the demo clip, the MakeHuman head and the built-in head (made by
//! `face::generator`), beside the executable when installed, else in the source tree.

use std::path::{Path, PathBuf};

/// A file of the bundled assets: beside the executable (installed) or in the source tree.
pub fn bundled(relative: &str) -> PathBuf {
    let beside_exe = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(|d| d.join("assets").join(relative)))
        .filter(|p| p.exists());
    beside_exe.unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(relative))
}

/// Whether `path` lies inside the bundled assets (the installed application's files, or the
/// source tree's `assets/`): a place to read from, never to save into.
pub fn is_bundled(path: &Path) -> bool {
    let root = bundled("");
    let canonical = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| std::path::absolute(p).unwrap_or_default());
    canonical(path).starts_with(canonical(&root))
}

/// The bundled demo clip.
pub fn demo_clip() -> PathBuf {
    bundled("demo/demo.toml")
}

/// The bundled face: mesh and feature-point map.
pub fn bundled_face() -> (PathBuf, PathBuf) {
    (bundled("faces/makehuman/makehuman_head.obj"), bundled("faces/makehuman/makehuman_head.fp.json"))
}

/// The built-in head made by `dynafex make-head` (`face::generator`): mesh and feature-point
/// map, at the standard density (about 10k vertices) or the high one (about 100k).
pub fn builtin_head(high: bool) -> (PathBuf, PathBuf) {
    let stem = if high { "dynafex_head_100k" } else { "dynafex_head" };
    (bundled(&format!("faces/dynafex/{stem}.obj")), bundled(&format!("faces/dynafex/{stem}.fp.json")))
}
