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

/// The software adapter, a bundled face ready to draw and a 256x256 renderer; None where there
/// is no adapter (never on CI).
fn setup(folder: &str, stem: &str) -> Option<(GpuContext, FaceView, FaceRenderer)> {
    let gpu = match GpuContext::new_headless() {
        Ok(g) => g,
        Err(e) => {
            dynafex::testing::skip(&format!("no GPU adapter, not even software Vulkan: {e}"));
            return None;
        }
    };
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces").join(folder);
    let mesh = parse_obj(&std::fs::read_to_string(dir.join(format!("{stem}.obj"))).unwrap()).unwrap();
    let map = FeaturePointMap::parse(&std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))).unwrap()).unwrap();
    let view = FaceView::new(&mesh, &map).unwrap();
    let renderer = FaceRenderer::new(&gpu, 256, 256);
    Some((gpu, view, renderer))
}

fn render_face(folder: &str, stem: &str, frame: &FapFrame) -> Option<image::RgbaImage> {
    let (gpu, view, mut renderer) = setup(folder, stem)?;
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

#[test]
fn a_draft_image_differs_from_the_antialiased_one_only_at_edges() {
    let Some((gpu, view, mut renderer)) = setup("makehuman", "makehuman_head") else { return };
    let smooth = view.render(&gpu, &mut renderer, &FapFrame::NEUTRAL).unwrap();
    renderer.set_draft(true);
    let draft = view.render(&gpu, &mut renderer, &FapFrame::NEUTRAL).unwrap();
    renderer.set_draft(false);
    assert_eq!(view.render(&gpu, &mut renderer, &FapFrame::NEUTRAL).unwrap(), smooth, "back to 4x MSAA");
    let differing: Vec<(u32, u32)> = smooth
        .enumerate_pixels()
        .filter(|(x, y, p)| p.0.iter().zip(draft.get_pixel(*x, *y).0).any(|(a, b)| a.abs_diff(b) > 24))
        .map(|(x, y, _)| (x, y))
        .collect();
    assert!(!differing.is_empty(), "one sample gives harder edges than four");
    assert!(differing.len() < 256 * 256 / 50, "{} pixels differ", differing.len());
    // Every strongly differing pixel lies on an edge of the antialiased image: a neighbour
    // differs from it clearly.
    let on_edge = |x: u32, y: u32| {
        let p = smooth.get_pixel(x, y).0;
        [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)].iter().any(|(dx, dy)| {
            let (nx, ny) = (x as i32 + dx, y as i32 + dy);
            (0..256).contains(&nx)
                && (0..256).contains(&ny)
                && smooth.get_pixel(nx as u32, ny as u32).0.iter().zip(p).any(|(a, b)| a.abs_diff(b) > 12)
        })
    };
    let inside = differing.iter().filter(|(x, y)| !on_edge(*x, *y)).count();
    assert!(inside * 10 < differing.len(), "{inside} of {} differing pixels are not on an edge", differing.len());
}
