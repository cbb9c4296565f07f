//! `dynafex export`: a clip's animation for other tools (`export::animation`), the format from
//! the output's extension; the face is loaded only for a GLB.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use anyhow::anyhow;

use super::{Failure, load_face, open_face, write_out};
use crate::export::ExportError;
use crate::export::animation::{AnimationExport, AnimationFormat, export_animation};

/// Runs `dynafex export CLIP -o OUTPUT` on `face` (mesh, and its map when given): a GLB
/// always, curves only when the face was `given` (a blendshape rig the curves are solved on).
pub fn export(
    clip: &Path,
    output: &Path,
    (face, map): (PathBuf, Option<PathBuf>),
    given: bool,
    layers: &str,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    let Some(format) = AnimationFormat::from_path(output) else {
        return Err(Failure::bad_input(anyhow!(
            "{}: cannot tell what to export from its extension; use .glb (animated glTF), .json (Audio2Face curves) or .csv (Live Link Face curves)",
            output.display()
        )));
    };
    let (loaded, synth) = super::load_synth_layers(clip, layers)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    // A GLB needs a face; curves are solved on a face only when one was asked for.
    let view = match format {
        AnimationFormat::Glb => Some(open_face(&face, map.as_deref())?.view),
        _ if given => Some(open_face(&face, map.as_deref())?.view),
        _ => None,
    };
    if let Some(view) = &view {
        super::warn_unmoved(&loaded.clip.layers, view);
    }
    let frames = synth.render();
    let name = if loaded.clip.name.is_empty() { "dynafex".to_string() } else { loaded.clip.name.clone() };
    let audio = loaded.audio_path().filter(|p| p.exists());
    let job = AnimationExport {
        face: view.as_ref(),
        frames: &frames,
        fps: synth.fps(),
        name: &name,
        output,
        audio: audio.as_deref(),
    };
    let note = export_animation(&job, &mut |_| {}, &AtomicBool::new(false)).map_err(|e| match e {
        ExportError::Audio(_) | ExportError::Unsupported { .. } => Failure::bad_input(e.into()),
        _ => Failure::runtime(e.into()),
    })?;
    write_out(out, &format!("{note}\n"))
}

/// Runs `dynafex export-head HEAD --map MAP --arkit -o OUTPUT`.
pub fn export_head(head: &Path, map_path: &Path, output: &Path, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    if AnimationFormat::from_path(output) != Some(AnimationFormat::Glb) {
        return Err(Failure::bad_input(anyhow!("{}: a head is written as .glb", output.display())));
    }
    let (mesh, map) = load_face(head, map_path)?;
    let view = crate::render::FaceView::new(&mesh, &map)
        .map_err(|e| Failure::bad_input(anyhow!("{}: {e}", map_path.display())))?;
    let name = head.file_stem().map_or_else(|| "head".to_string(), |s| s.to_string_lossy().into_owned());
    let bytes = crate::export::gltf::arkit_head_glb(&view, &name);
    crate::files::write_atomic(output, &bytes)?;
    write_out(
        out,
        &format!(
            "wrote {} ({} vertices, the 52 ARKit blendshapes, {:.1} MB)\n",
            output.display(),
            mesh.positions.len(),
            bytes.len() as f64 / 1e6
        ),
    )
}
