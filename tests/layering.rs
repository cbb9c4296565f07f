//! The pure core (emotion, mpeg4, clip, synth, speech, face) imports no UI, GPU or audio-device crate.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

#[test]
fn the_core_imports_no_egui_wgpu_or_rodio() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut checked = 0;
    for dir in ["emotion", "mpeg4", "clip", "synth", "speech", "face", "blendshape"] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            let text = std::fs::read_to_string(&path).unwrap();
            for banned in ["egui", "eframe", "wgpu", "rodio", "winit"] {
                for (n, line) in text.lines().enumerate() {
                    let code = line.split("//").next().unwrap_or("");
                    assert!(!code.contains(banned), "{}:{} uses {banned}", path.display(), n + 1);
                }
            }
            checked += 1;
        }
    }
    assert!(checked >= 15, "only {checked} files checked");
}

/// The renderer, the audio clock and the exporters depend on the core, never on the UI; and no
/// core or middle layer names the `ui` module.
#[test]
fn the_renderer_player_and_exporters_import_no_ui() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut checked = 0;
    for dir in ["emotion", "mpeg4", "clip", "synth", "speech", "face", "blendshape", "render", "playback", "export"] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            let text = std::fs::read_to_string(&path).unwrap();
            for banned in ["egui", "eframe", "crate::ui::", "crate::cli::"] {
                for (n, line) in text.lines().enumerate() {
                    let code = line.split("//").next().unwrap_or("");
                    assert!(!code.contains(banned), "{}:{} uses {banned}", path.display(), n + 1);
                }
            }
            checked += 1;
        }
    }
    assert!(checked >= 22, "only {checked} files checked");
}

/// The blendshape maths (the ARKit table, the solver) stands on the standard's tables alone:
/// faces and exports use it, it uses neither.
#[test]
fn blendshape_imports_only_mpeg4() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/blendshape");
    let mut checked = 0;
    for entry in std::fs::read_dir(root).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let mut in_tests = false;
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
