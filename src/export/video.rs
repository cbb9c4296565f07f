//! Rendering frames to a PNG sequence, an MP4 video (through ffmpeg, with the clip's audio) or an
//! animated GIF (no ffmpeg needed). Every file appears whole: PNGs are written atomically, a video
//! or GIF goes to a `.partial.*` file beside the target and is renamed into place only when
//! complete; a cancel removes the partial file.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::mpeg4::FapFrame;
use crate::render::{FaceRenderer, FaceView, GpuContext, RenderError};

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The GPU side.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// ffmpeg could not run or failed.
    #[error("{0}")]
    Ffmpeg(String),
    /// A file could not be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Writing a file atomically.
    #[error(transparent)]
    File(#[from] crate::files::FileError),
    /// The clip's audio could not be read.
    #[error("cannot read the clip's audio: {0}")]
    Audio(String),
    /// An output this export cannot write.
    #[error("{}: {what}", path.display())]
    Unsupported {
        /// The output.
        path: PathBuf,
        /// What to do instead.
        what: String,
    },
    /// Stopped by the user.
    #[error("cancelled after {done} of {total} frames{}", if *.video { "; nothing was written" } else { "; the PNGs written so far are complete" })]
    Cancelled {
        /// Frames done.
        done: u64,
        /// Frames asked for.
        total: u64,
        /// Whether the target was a video.
        video: bool,
    },
}

/// What to export.
pub struct VideoExport<'a> {
    /// The face to draw.
    pub face: &'a FaceView,
    /// Image size in pixels.
    pub size_px: (u32, u32),
    /// Frames per second.
    pub fps: f64,
    /// Frame indices `[first, end)`.
    pub frames: (u64, u64),
    /// A folder (PNG sequence) or an `.mp4` file.
    pub output: &'a Path,
    /// Audio to mux into a video (from the first frame's time on).
    pub audio: Option<&'a Path>,
}

impl VideoExport<'_> {
    /// Whether the output is an MP4 file (written through ffmpeg).
    pub fn is_video(&self) -> bool {
        self.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("mp4"))
    }

    /// Whether the output is an animated GIF (written without ffmpeg; no sound).
    pub fn is_gif(&self) -> bool {
        self.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("gif"))
    }
}

/// Renders `frame_at(i)` for every frame of the range to the output; `progress(done, total)`
/// after each frame; stops when `cancel` is set.
pub fn export_video(
    job: &VideoExport<'_>,
    gpu: &GpuContext,
    frame_at: &dyn Fn(u64) -> FapFrame,
    progress: &mut dyn FnMut(u64, u64),
    cancel: &AtomicBool,
) -> Result<(), ExportError> {
    let (a, b) = job.frames;
    let total = b.saturating_sub(a);
    let (width, height) = job.size_px;
    let mut renderer = FaceRenderer::new(gpu, width, height);
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ExportError::Io { path, source }
    };
    if job.is_gif() {
        let tmp = job.output.with_extension("partial.gif");
        let file = std::fs::File::create(&tmp).map_err(io(&tmp))?;
        let result = (|| {
            let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(std::io::BufWriter::new(file), 10);
            let gif_error =
                |e: image::ImageError| ExportError::Io { path: tmp.clone(), source: std::io::Error::other(e) };
            encoder.set_repeat(image::codecs::gif::Repeat::Infinite).map_err(gif_error)?;
            // GIF delays are in hundredths of a second: keep the clip's timing on average.
            let mut shown_cs = 0u64;
            for (done, i) in (a..b).enumerate() {
                if cancel.load(Ordering::Relaxed) {
                    return Err(ExportError::Cancelled { done: done as u64, total, video: true });
                }
                let img = job.face.render(gpu, &mut renderer, &frame_at(i))?;
                let due_cs = ((done as f64 + 1.0) * 100.0 / job.fps).round() as u64;
                let delay = image::Delay::from_numer_denom_ms(((due_cs - shown_cs) * 10) as u32, 1);
                shown_cs = due_cs;
                encoder.encode_frame(image::Frame::from_parts(img, 0, 0, delay)).map_err(gif_error)?;
                progress(done as u64 + 1, total);
            }
            Ok(())
        })();
        if let Err(e) = result {
            std::fs::remove_file(&tmp).ok();
            return Err(e);
        }
        std::fs::rename(&tmp, job.output).map_err(io(job.output))?;
    } else if job.is_video() {
        let tmp = job.output.with_extension("partial.mp4");
        let mut cmd = std::process::Command::new("ffmpeg");
        cmd.args(["-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgba", "-s"])
            .arg(format!("{width}x{height}"))
            .arg("-r")
            .arg(job.fps.to_string())
            .args(["-i", "-"]);
        if let Some(audio) = job.audio {
            // The video runs the range's full length: audio that ends first is padded with
            // silence (apad) and audio that runs on is cut (-t); `-shortest` would end ffmpeg
            // with the audio while frames are still being written.
            let duration_secs = total as f64 / job.fps;
            cmd.arg("-ss")
                .arg(format!("{}", a as f64 / job.fps))
                .arg("-i")
                .arg(audio)
                .args(["-af", "apad", "-c:a", "aac", "-t"])
                .arg(format!("{duration_secs}"));
        }
        cmd.args(["-c:v", "libx264", "-pix_fmt", "yuv420p", "-movflags", "+faststart"]).arg(&tmp);
        let mut child = cmd.stdin(std::process::Stdio::piped()).spawn().map_err(|e| {
            ExportError::Ffmpeg(format!(
                "cannot run ffmpeg ({e}); install it (sudo apt-get install ffmpeg) or export a folder of PNGs"
            ))
        })?;
        let Some(mut stdin) = child.stdin.take() else {
            return Err(ExportError::Ffmpeg("ffmpeg has no input".into()));
        };
        for (done, i) in (a..b).enumerate() {
            if cancel.load(Ordering::Relaxed) {
                drop(stdin);
                child.kill().ok();
                child.wait().ok();
                std::fs::remove_file(&tmp).ok();
                return Err(ExportError::Cancelled { done: done as u64, total, video: true });
            }
            let img = job.face.render(gpu, &mut renderer, &frame_at(i))?;
            if let Err(e) = stdin.write_all(img.as_raw()) {
                child.wait().ok();
                std::fs::remove_file(&tmp).ok();
                return Err(ExportError::Ffmpeg(format!("ffmpeg stopped reading frames ({e})")));
            }
            progress(done as u64 + 1, total);
        }
        drop(stdin);
        let status = child.wait().map_err(io(&tmp))?;
        if !status.success() {
            std::fs::remove_file(&tmp).ok();
            return Err(ExportError::Ffmpeg(format!("ffmpeg failed ({status})")));
        }
        std::fs::rename(&tmp, job.output).map_err(io(job.output))?;
    } else {
        std::fs::create_dir_all(job.output).map_err(io(job.output))?;
        for (done, i) in (a..b).enumerate() {
            if cancel.load(Ordering::Relaxed) {
                return Err(ExportError::Cancelled { done: done as u64, total, video: false });
            }
            let img = job.face.render(gpu, &mut renderer, &frame_at(i))?;
            let mut png = Vec::new();
            image::DynamicImage::ImageRgba8(img)
                .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
                .map_err(|e| ExportError::Io { path: job.output.to_path_buf(), source: std::io::Error::other(e) })?;
            crate::files::write_atomic(&job.output.join(format!("frame_{i:05}.png")), &png)?;
            progress(done as u64 + 1, total);
        }
    }
    Ok(())
}
