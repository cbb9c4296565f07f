//! Imports run one way. A table says which room (a top-level module of `src`) may import which;
//! any other `crate::` import fails. The pure core imports no UI, GPU or audio-device crate, and
//! nothing below the shell names the UI or the CLI.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

/// The Rust files under `dir` (a room's folder, or a room that is one file), at any depth.
fn rust_files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let single = dir.with_extension("rs");
    if single.is_file() {
        return vec![single];
    }
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// Fails on any line of code (comments left out) in `rooms` that contains one of `banned`;
/// returns how many files it read.
fn banned_in(rooms: &[&str], banned: &[&str]) -> usize {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut checked = 0;
    for room in rooms {
        for path in rust_files(&src.join(room)) {
            let text = std::fs::read_to_string(&path).unwrap();
            for (n, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                for word in banned {
                    assert!(!code.contains(word), "{}:{} uses {word}", path.display(), n + 1);
                }
            }
            checked += 1;
        }
    }
    checked
}

const CORE: &[&str] =
    &["emotion", "mpeg4", "phonemes", "audio", "clip", "synth", "speech", "face", "blendshape", "files"];

#[test]
fn the_core_imports_no_egui_wgpu_or_rodio() {
    let checked = banned_in(CORE, &["egui", "eframe", "wgpu", "rodio", "winit"]);
    assert!(checked >= 50, "only {checked} files checked");
}

/// The renderer, the audio clock and the exporters depend on the core, never on the UI; and no
/// core or middle layer names the `ui` module.
#[test]
fn the_renderer_player_and_exporters_import_no_ui() {
    let rooms: Vec<&str> = CORE.iter().copied().chain(["render", "playback", "export"]).collect();
    let checked = banned_in(&rooms, &["egui", "eframe", "crate::ui::", "crate::cli::"]);
    assert!(checked >= 70, "only {checked} files checked");
}

/// Every room below the shell: what the editor may use.
const BELOW_THE_SHELL: &[&str] = &[
    "assets",
    "audio",
    "blendshape",
    "clip",
    "diagnostics",
    "emotion",
    "export",
    "face",
    "files",
    "mpeg4",
    "phonemes",
    "playback",
    "render",
    "speech",
    "synth",
];

/// Which room may import which: the pipeline (emotion -> clip -> synth -> FAP frames -> face ->
/// render -> pixels), the audio clock beside it (audio -> playback), speech making phonemes, the
/// exports at the end, and the shell (ui, cli) over all. `files` and `diagnostics` serve every
/// layer.
const ROOMS: &[(&str, &[&str])] = &[
    ("diagnostics", &[]),
    ("files", &["diagnostics"]),
    ("mpeg4", &["diagnostics"]),
    ("emotion", &[]),
    ("phonemes", &["diagnostics", "mpeg4"]),
    ("audio", &[]),
    ("blendshape", &["mpeg4"]),
    ("clip", &["diagnostics", "emotion", "files", "mpeg4", "phonemes"]),
    ("synth", &["clip", "emotion", "mpeg4"]),
    ("speech", &["audio", "diagnostics", "files", "mpeg4", "phonemes"]),
    ("face", &["blendshape", "diagnostics", "files", "mpeg4"]),
    ("render", &["diagnostics", "face", "files", "mpeg4"]),
    ("playback", &["audio"]),
    (
        "export",
        &["audio", "blendshape", "clip", "diagnostics", "face", "files", "mpeg4", "phonemes", "render", "synth"],
    ),
    ("assets", &[]),
    // The test-skip helper (`testing::skip`) serves every room's tests and imports nothing.
    ("testing", &[]),
    ("ui", BELOW_THE_SHELL),
    // The CLI may use every room the editor may, and opens the editor itself.
    ("cli", &["ui"]),
];

/// The rooms a line of code names: `crate::x`, also inside `crate::{x, y::z}`. (Rooms name each
/// other by `crate::` paths; a `super::` path stays inside its room.)
fn rooms_named(code: &str) -> Vec<String> {
    let first = |path: &str| {
        path.trim().split(|c: char| !c.is_ascii_alphanumeric() && c != '_').next().unwrap_or("").to_string()
    };
    let mut out = Vec::new();
    for part in code.split("crate::").skip(1) {
        if let Some(group) = part.strip_prefix('{') {
            // Top-level items of the group: split at commas outside nested braces.
            let (mut level, mut item) = (0, String::new());
            for c in group.chars() {
                match c {
                    '{' => level += 1,
                    '}' if level == 0 => break,
                    '}' => level -= 1,
                    ',' if level == 0 => {
                        out.push(first(&item));
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                item.push(c);
            }
            out.push(first(&item));
        } else {
            out.push(first(part));
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

#[test]
fn every_import_between_rooms_is_in_the_table() {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let files = rust_files(&src);
    let mut imports = 0;
    for path in &files {
        let rel = path.strip_prefix(&src).unwrap();
        let room = rel.components().next().unwrap().as_os_str().to_string_lossy().trim_end_matches(".rs").to_string();
        if room == "lib" || room == "main" {
            continue; // the crate root declares the rooms; the binary calls the CLI
        }
        let allowed = ROOMS
            .iter()
            .find(|(r, _)| *r == room)
            .unwrap_or_else(|| panic!("{}: room `{room}` is not in the table", path.display()))
            .1;
        let text = std::fs::read_to_string(path).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for named in rooms_named(code) {
                if named == room || named == "testing" {
                    continue;
                }
                assert!(
                    ROOMS.iter().any(|(r, _)| *r == named),
                    "{}:{} names `{named}`, which is not a room",
                    path.display(),
                    n + 1
                );
                let shell_too = room == "cli" && BELOW_THE_SHELL.contains(&named.as_str());
                assert!(
                    allowed.contains(&named.as_str()) || shell_too,
                    "{}:{}: `{room}` may not import `{named}`",
                    path.display(),
                    n + 1
                );
                imports += 1;
            }
        }
    }
    assert!(files.len() > 80 && imports > 300, "{} files, {imports} imports checked", files.len());
}

#[test]
fn the_import_reader_sees_groups() {
    assert_eq!(rooms_named("use crate::{clip::Clip, mpeg4::{FapFrame, FapId}};"), ["clip", "mpeg4"]);
    assert_eq!(rooms_named("let p = crate::face::Part::Skin; crate::files::read_text(p)"), ["face", "files"]);
    assert_eq!(rooms_named("use super::model::Clip;"), Vec::<String>::new());
}

/// The blendshape maths (the ARKit table, the solver) stands on the standard's tables alone:
/// faces and exports use it, it uses neither.
#[test]
fn blendshape_imports_only_mpeg4() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/blendshape");
    let mut checked = 0;
    for path in rust_files(&root) {
        let text = std::fs::read_to_string(&path).unwrap();
        let mut in_tests = path.ends_with("tests.rs");
        for (n, line) in text.lines().enumerate() {
            in_tests |= line.starts_with("#[cfg(test)]");
            let code = line.split("//").next().unwrap_or("");
            for part in code.split("crate::").skip(1) {
                let room = part.split(|c: char| !c.is_ascii_alphanumeric() && c != '_').next().unwrap_or("");
                let allowed = matches!(room, "mpeg4" | "blendshape") || (in_tests && matches!(room, "clip" | "synth"));
                assert!(allowed, "{}:{} imports crate::{room}", path.display(), n + 1);
            }
        }
        checked += 1;
    }
    assert!(checked >= 3, "only {checked} files checked");
}

/// Colours come from the theme: no other file of the editor makes a raw colour.
#[test]
fn the_editor_takes_its_colours_from_the_theme() {
    let ui = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/ui");
    let mut checked = 0;
    for path in rust_files(&ui).into_iter().filter(|p| !p.ends_with("theme.rs")) {
        let text = std::fs::read_to_string(&path).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for raw in
                ["Color32::from_", "Color32::BLACK", "Color32::WHITE", "Color32::RED", "Color32::GRAY", "Rgba::from"]
            {
                assert!(
                    !code.contains(raw),
                    "{}:{} makes a colour ({raw}); name it in theme.rs",
                    path.display(),
                    n + 1
                );
            }
        }
        checked += 1;
    }
    assert!(checked >= 15, "only {checked} files checked");
}
