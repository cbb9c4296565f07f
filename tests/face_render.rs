//! The rendered face against recorded images: the neutral face of the bundled head, its joy
//! pose and the built-in head's neutral face, drawn offscreen on the software adapter, compared
//! per pixel with a tolerance (text-free images, so the bound is tight). `UPDATE_SNAPSHOTS=1`
//! re-records.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

use dynafex::face::{FeaturePointMap, parse_obj};
use dynafex::mpeg4::FapFrame;
use dynafex::render::{FaceRenderer, FaceView, GpuContext};

fn render(frame: &FapFrame) -> Option<image::RgbaImage> {
    render_face("makehuman", "makehuman_head", frame)
}

fn render_face(folder: &str, stem: &str, frame: &FapFrame) -> Option<image::RgbaImage> {
    let gpu = match GpuContext::new_headless() {
        Ok(g) => g,
        Err(e) => {
            assert!(std::env::var_os("CI").is_none(), "CI installs software Vulkan: {e}");
            return None;
        }
    };
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces").join(folder);
    let mesh = parse_obj(&std::fs::read_to_string(dir.join(format!("{stem}.obj"))).unwrap()).unwrap();
    let map = FeaturePointMap::parse(&std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))).unwrap()).unwrap();
    let view = FaceView::new(&mesh, &map).unwrap();
    let mut renderer = FaceRenderer::new(&gpu, 256, 256);
    Some(view.render(&gpu, &mut renderer, frame).unwrap())
}

fn options() -> egui_kittest::SnapshotOptions {
    // Rasterisers differ a little at silhouette edges (MSAA resolve): a few hundred pixels.
    egui_kittest::SnapshotOptions::new().threshold(1.0).max_failed_pixels(300)
}

#[test]
fn the_neutral_face_matches_its_recorded_image() {
    let Some(img) = render(&FapFrame::NEUTRAL) else { return };
    egui_kittest::image_snapshot_options(&img, "face_neutral", &options());
}

#[test]
fn the_built_in_head_matches_its_recorded_image() {
    let Some(img) = render_face("dynafex", "dynafex_head", &FapFrame::NEUTRAL) else { return };
    egui_kittest::image_snapshot_options(&img, "face_builtin_neutral", &options());
}

#[test]
fn the_joy_pose_matches_its_recorded_image() {
    let synth_frame = {
        let clip = dynafex::clip::parse_clip(
            "format_version = 1\nfps = 25\nduration_secs = 2\n[nonverbal]\nblinks = false\ngaze = false\nhead_motion = 0\n\n[[episodes]]\nemotion = \"joy\"\nstart_secs = 0\nonset_secs = 0.2\nsustain_secs = 1.5\n",
        )
        .unwrap()
        .clip;
        dynafex::synth::Synthesizer::new(&clip, &[]).unwrap().frame(25)
    };
    let Some(img) = render(&synth_frame) else { return };
    egui_kittest::image_snapshot_options(&img, "face_joy", &options());
}
