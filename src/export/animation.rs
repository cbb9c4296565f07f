//! The animation itself for other tools, chosen by the output's extension: an animated GLB of
//! the face (`gltf`; the clip's audio written beside it as a WAV, since glTF carries none),
//! Audio2Face blendshape JSON or Live Link Face CSV (`curves`, ARKit weights through the FAP
//! table). One entry point for the CLI's `dynafex export` and the editor's export job.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use super::ExportError;
use super::curves::{Curves, a2f_json, live_link_csv};
use crate::blendshape::{ARKIT_NAMES, ArkitFromFaps};
use crate::mpeg4::FapFrame;
use crate::render::FaceView;

/// The kinds of animation file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AnimationFormat {
    /// Animated glTF binary.
    Glb,
    /// Audio2Face blendshape JSON.
    A2fJson,
    /// Live Link Face CSV.
    LiveLinkCsv,
}

impl AnimationFormat {
    /// The format an output's extension names (`.glb`, `.json`, `.csv`).
    pub fn from_path(path: &Path) -> Option<AnimationFormat> {
        let ext = path.extension()?.to_string_lossy().to_ascii_lowercase();
        Some(match ext.as_str() {
            "glb" => AnimationFormat::Glb,
            "json" => AnimationFormat::A2fJson,
            "csv" => AnimationFormat::LiveLinkCsv,
            _ => return None,
        })
    }
}

/// What to export.
pub struct AnimationExport<'a> {
    /// The face (a GLB needs one; curves do not).
    pub face: Option<&'a FaceView>,
    /// The frames, from frame 0.
    pub frames: &'a [FapFrame],
    /// Frames per second.
    pub fps: f64,
    /// The clip's name (the GLB's scene and animation).
    pub name: &'a str,
    /// A `.glb`, `.json` or `.csv` file.
    pub output: &'a Path,
    /// The clip's audio (written beside a GLB, named in the Audio2Face JSON).
    pub audio: Option<&'a Path>,
}

/// The clip's audio as a 16-bit WAV at `path`.
fn write_wav(path: &Path, source: &Path) -> Result<(), ExportError> {
    let audio = crate::audio::read_audio(source).map_err(|e| ExportError::Audio(e.to_string()))?;
    let spec = hound::WavSpec {
        channels: audio.channels,
        sample_rate: audio.sample_rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    crate::files::write_atomic_with(path, |w| {
        let mut writer = hound::WavWriter::new(w, spec).map_err(std::io::Error::other)?;
        for s in &audio.samples {
            writer.write_sample((s.clamp(-1.0, 1.0) * 32767.0).round() as i16).map_err(std::io::Error::other)?;
        }
        writer.finalize().map_err(std::io::Error::other)
    })?;
    Ok(())
}

/// The WAV a GLB's audio goes to: beside it, with its stem.
pub fn audio_beside(output: &Path) -> PathBuf {
    output.with_extension("wav")
}

/// Writes the animation; `progress(fraction)` as it goes, stopping (nothing written) when
/// `cancel` is set. Returns a one-line summary of what was written.
pub fn export_animation(
    job: &AnimationExport<'_>,
    progress: &mut dyn FnMut(f32),
    cancel: &AtomicBool,
) -> Result<String, ExportError> {
    let format = AnimationFormat::from_path(job.output).ok_or_else(|| ExportError::Unsupported {
        path: job.output.to_path_buf(),
        what: "use .glb (animated glTF), .json (Audio2Face curves) or .csv (Live Link Face curves)".into(),
    })?;
    let total = job.frames.len() as u64;
    let stopped = |done: u64| ExportError::Cancelled { done, total, video: true };
    let seconds = job.frames.len() as f64 / job.fps;
    match format {
        AnimationFormat::Glb => {
            let face = job.face.ok_or_else(|| ExportError::Unsupported {
                path: job.output.to_path_buf(),
                what: "a GLB needs a face".into(),
            })?;
            let bytes = super::gltf::glb_of_frames(face, job.fps, job.name, job.frames);
            progress(0.8);
            if cancel.load(Ordering::Relaxed) {
                return Err(stopped(total));
            }
            crate::files::write_atomic(job.output, &bytes)?;
            let mut note = format!(
                "wrote {} ({} frames, {seconds:.2} s at {} fps, {:.1} MB)",
                job.output.display(),
                total,
                job.fps,
                bytes.len() as f64 / 1e6
            );
            if let Some(source) = job.audio {
                let wav = audio_beside(job.output);
                write_wav(&wav, source)?;
                note.push_str(&format!(" and its audio {}", wav.display()));
            }
            progress(1.0);
            Ok(note)
        }
        AnimationFormat::A2fJson | AnimationFormat::LiveLinkCsv => {
            // Solved on the rig when the face is a blendshape rig (its own shape names), else
            // through the ARKit table.
            let rig = job.face.and_then(|f| f.rig.blend());
            let (names, weights): (Vec<&str>, Vec<Vec<f32>>) = match rig {
                Some(rig) => {
                    if cancel.load(Ordering::Relaxed) {
                        return Err(stopped(0));
                    }
                    (rig.targets.iter().map(|t| t.name.as_str()).collect(), rig.weights_of_frames(job.frames))
                }
                None => {
                    let mut solver = ArkitFromFaps::new();
                    let mut weights = Vec::with_capacity(job.frames.len());
                    let mut w = Vec::new();
                    for (i, f) in job.frames.iter().enumerate() {
                        if i % 1024 == 0 {
                            if cancel.load(Ordering::Relaxed) {
                                return Err(stopped(i as u64));
                            }
                            progress(0.9 * i as f32 / job.frames.len().max(1) as f32);
                        }
                        solver.weights(f, &mut w);
                        weights.push(w.clone());
                    }
                    (ARKIT_NAMES.to_vec(), weights)
                }
            };
            let text = if format == AnimationFormat::A2fJson {
                let track = job.audio.map(|p| p.display().to_string()).unwrap_or_default();
                a2f_json(&Curves { names: &names, fps: job.fps, weights: &weights }, &track)
            } else {
                // Live Link takes the 52 ARKit curves in ARKit's order: a rig's ARKit-named
                // shapes go to their columns, the shapes it lacks stay at 0.
                let slots: Vec<Option<usize>> = names.iter().map(|n| crate::blendshape::arkit_index(n)).collect();
                if rig.is_some() && slots.iter().all(Option::is_none) {
                    return Err(ExportError::Unsupported {
                        path: job.output.to_path_buf(),
                        what: "Live Link Face CSV carries ARKit's 52 curves, and this rig has no ARKit-named shapes; export .json (its own shapes) instead".into(),
                    });
                }
                let arkit: Vec<Vec<f32>> = weights
                    .iter()
                    .map(|w| {
                        let mut row = vec![0.0f32; ARKIT_NAMES.len()];
                        for (x, slot) in w.iter().zip(&slots) {
                            if let Some(k) = slot {
                                row[*k] = *x;
                            }
                        }
                        row
                    })
                    .collect();
                live_link_csv(job.fps, &arkit, job.frames)
            };
            crate::files::write_atomic(job.output, text.as_bytes())?;
            progress(1.0);
            Ok(format!(
                "wrote {} ({} curves{}, {} frames, {seconds:.2} s at {} fps)",
                job.output.display(),
                if format == AnimationFormat::LiveLinkCsv { ARKIT_NAMES.len() } else { names.len() },
                if rig.is_some() { " solved on the rig" } else { " through the ARKit table" },
                total,
                job.fps
            ))
        }
    }
}
