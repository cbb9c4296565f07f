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

/// Dark-light changes along a row of `img` through the middle of a row of squares.
fn changes_along_the_middle(img: &image::RgbaImage) -> usize {
    let y = img.height() / 2 + img.height() / 16;
    let light: Vec<bool> = (0..img.width()).map(|x| img.get_pixel(x, y)[1] > 128).collect();
    light.windows(2).filter(|w| w[0] != w[1]).count()
}

#[test]
fn a_texture_finer_than_the_mesh_is_drawn_per_pixel_on_an_obj_and_a_glb() {
    let gpu = match GpuContext::new_headless() {
        Ok(g) => g,
        Err(e) => return dynafex::testing::skip(&format!("no GPU adapter, not even software Vulkan: {e}")),
    };
    let tmp = tempfile::tempdir().unwrap();
    // A square of two triangles, its material a checkerboard of 8 x 8 squares.
    let checker = image::RgbaImage::from_fn(64, 64, |x, y| {
        image::Rgba(if (x / 8 + y / 8) % 2 == 0 { [250, 250, 250, 255] } else { [10, 10, 10, 255] })
    });
    checker.save(tmp.path().join("checker.png")).unwrap();
    std::fs::write(tmp.path().join("square.mtl"), "newmtl board\nKd 1 1 1\nmap_Kd checker.png\n").unwrap();
    let obj = "mtllib square.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n\
               vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl board\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";
    std::fs::write(tmp.path().join("square.obj"), obj).unwrap();
    let scene = dynafex::face::read_obj_scene(&tmp.path().join("square.obj")).unwrap();
    assert!(scene.notes.is_empty(), "{:?}", scene.notes);
    let mut renderer = FaceRenderer::new(&gpu, 256, 256);
    let textured = FaceView::unrigged_with(&scene.mesh, Vec::new(), scene.look.clone());
    let image = textured.render(&gpu, &mut renderer, &FapFrame::NEUTRAL).unwrap();
    // 8 squares across: 7 changes inside the square, and up to 3 more at its lit rims.
    let changes = changes_along_the_middle(&image);
    assert!((7..=10).contains(&changes), "the checkerboard drawn per pixel: {changes} changes");
    // The colours sampled at the four corners alone (what exports carry) show no board.
    let mut look = scene.look.unwrap();
    look.textures = None;
    let per_vertex = FaceView::unrigged_with(&scene.mesh, Vec::new(), Some(look));
    let flat = per_vertex.render(&gpu, &mut renderer, &FapFrame::NEUTRAL).unwrap();
    assert!(changes_along_the_middle(&flat) <= 4, "{}", changes_along_the_middle(&flat));
    // The same square as a GLB, the board its base colour texture.
    let glb = tmp.path().join("square.glb");
    let mut png = Vec::new();
    checker.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
    let mut b = dynafex::export::glb::GlbBuilder::default();
    use dynafex::export::glb::ViewKind;
    let position =
        b.floats(&[-1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 1.0, 1.0, 0.0, -1.0, 1.0, 0.0], 3, ViewKind::Vertices, true);
    let uv = b.floats(&[0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0], 2, ViewKind::Vertices, false);
    let indices = b.indices(&[0, 1, 2, 0, 2, 3]);
    let image = b.view(&png, ViewKind::Other);
    let doc = serde_json::json!({
        "asset": { "version": "2.0" },
        "scenes": [{ "nodes": [0] }], "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": position, "TEXCOORD_0": uv }, "indices": indices, "material": 0 }] }],
        "materials": [{ "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } } }],
        "textures": [{ "source": 0 }],
        "images": [{ "bufferView": image, "mimeType": "image/png" }],
    });
    std::fs::write(&glb, b.finish(doc)).unwrap();
    let scene = dynafex::face::read_gltf_scene(&glb).unwrap();
    let view = FaceView::unrigged_with(&scene.mesh, Vec::new(), scene.look);
    let image = view.render(&gpu, &mut renderer, &FapFrame::NEUTRAL).unwrap();
    assert!((7..=10).contains(&changes_along_the_middle(&image)), "{}", changes_along_the_middle(&image));
}

/// Per vertex, the crease shade of a bundled head posed by `faps`, and the head's mesh and map.
fn crease_shade(stem: &str, faps: &[(u8, f32)]) -> (Vec<f32>, dynafex::face::ObjMesh, FeaturePointMap) {
    let folder = if stem == "dynafex_head" { "dynafex" } else { "makehuman" };
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces").join(folder);
    let mesh = parse_obj(&std::fs::read_to_string(dir.join(format!("{stem}.obj"))).unwrap()).unwrap();
    let map = FeaturePointMap::parse(&std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))).unwrap()).unwrap();
    let rig = dynafex::face::FaceRig::new(&mesh, &map).unwrap();
    let folds = dynafex::render::folds::Folds::new(&mesh.positions, &mesh.triangles, &rig.parts);
    let mut frame = FapFrame::NEUTRAL;
    for &(n, v) in faps {
        frame.set(dynafex::mpeg4::FapId::new(n).unwrap(), v);
    }
    let mut positions = Vec::new();
    rig.deform(&frame, &mut positions);
    (folds.shade(&positions), mesh, map)
}

#[test]
fn skin_creases_only_where_and_while_the_muscles_act() {
    let fp = |group, index| dynafex::mpeg4::FeaturePointId { group, index };
    for stem in ["dynafex_head", "makehuman_head"] {
        let (rest, _, _) = crease_shade(stem, &[]);
        assert!(rest.iter().all(|s| *s == 1.0), "{stem}: the neutral face has no creases");
        let height = |mesh, map: &FeaturePointMap, id| map.position(mesh, id).unwrap()[1];
        // Raised brows (AU1+2) crease the forehead, above the brows, and nothing below the nose.
        let raise: Vec<(u8, f32)> = (31..=36).map(|n| (n, 300.0)).collect();
        let (shade, mesh, map) = crease_shade(stem, &raise);
        let (brow, nose) = (height(&mesh, &map, fp(4, 1)), height(&mesh, &map, fp(9, 3)));
        let darkest = (0..shade.len()).min_by(|a, b| shade[*a].total_cmp(&shade[*b])).unwrap();
        assert!(shade[darkest] < 0.92, "{stem}: raised brows crease the forehead ({})", shade[darkest]);
        assert!(mesh.positions[darkest][1] > brow, "{stem}: the deepest crease is above the brows");
        let below: Vec<usize> = (0..shade.len()).filter(|v| mesh.positions[*v][1] < nose).collect();
        assert!(below.iter().all(|v| shade[*v] == 1.0), "{stem}: nothing creases below the nose");
        // A smile with the cheeks raised (AU6+12) creases under the eyes, not the forehead.
        let smile = [(12, 156.0), (13, 156.0), (59, 300.0), (60, 300.0), (41, 400.0), (42, 400.0)];
        let (shade, mesh, map) = crease_shade(stem, &smile);
        let (pupil, brow) = (height(&mesh, &map, fp(3, 5)), height(&mesh, &map, fp(4, 3)));
        let darkest = (0..shade.len()).min_by(|a, b| shade[*a].total_cmp(&shade[*b])).unwrap();
        assert!(shade[darkest] < 0.92, "{stem}: a smile creases the cheeks ({})", shade[darkest]);
        assert!(mesh.positions[darkest][1] < pupil, "{stem}: the deepest crease is below the eyes");
        let forehead: Vec<usize> = (0..shade.len()).filter(|v| mesh.positions[*v][1] > brow).collect();
        assert!(forehead.iter().all(|v| shade[*v] == 1.0), "{stem}: the forehead stays smooth");
    }
}
