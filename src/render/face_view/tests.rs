use super::*;
use crate::face::parse_obj;
use crate::mpeg4::FapId;

/// The GPU and both bundled faces (the MakeHuman head and the built-in head), each ready to
/// draw; `None` without an adapter outside CI.
/// A bundled face by name, drawable, with its mesh and map.
type TestFace = (&'static str, FaceView, ObjMesh, FeaturePointMap);

fn setup() -> Option<(GpuContext, Vec<TestFace>)> {
    let gpu = match GpuContext::new_headless() {
        Ok(g) => g,
        Err(e) => {
            crate::testing::skip(&format!("no GPU adapter, not even software Vulkan: {e}"));
            return None;
        }
    };
    Some((gpu, bundled_faces()))
}

/// Both bundled faces, ready to draw.
fn bundled_faces() -> Vec<TestFace> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces");
    let mut faces = Vec::new();
    for (folder, stem) in [("makehuman", "makehuman_head"), ("dynafex", "dynafex_head")] {
        let dir = root.join(folder);
        let mesh = parse_obj(&std::fs::read_to_string(dir.join(format!("{stem}.obj"))).unwrap()).unwrap();
        let map =
            FeaturePointMap::parse(&std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))).unwrap()).unwrap();
        let view = FaceView::new(&mesh, &map).unwrap();
        faces.push((stem, view, mesh, map));
    }
    faces
}

#[test]
fn only_consistently_outward_groups_lose_their_back_faces() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/dynafex");
    let text = std::fs::read_to_string(dir.join("dynafex_head.obj")).unwrap();
    let mesh = parse_obj(&text).unwrap();
    let (order, culled) = outward_order(&mesh);
    assert_eq!(order.len(), mesh.triangles.len());
    let cavity = mesh.groups.iter().find(|g| g.name == "mouth_cavity").unwrap();
    // Everything but the mouth's inside (seen from within) is culled.
    assert_eq!(culled, mesh.triangles.len() - cavity.triangles.len());
    // The same mesh wound the other way round faces inwards: drawn from both sides.
    let mut flipped = mesh.clone();
    for t in &mut flipped.triangles {
        t.swap(1, 2);
    }
    let (_, culled) = outward_order(&flipped);
    assert_eq!(culled, cavity.triangles.len(), "only the cavity now faces away from the centre");
    // Mixed winding within a group: not culled.
    let mut mixed = mesh.clone();
    let head = mixed.groups.iter().find(|g| g.name == "head").unwrap().triangles.clone();
    for t in mixed.triangles[head].iter_mut().step_by(2) {
        t.swap(1, 2);
    }
    let (_, culled) = outward_order(&mixed);
    assert!(culled < mesh.triangles.len() / 2, "{culled}");
}

#[test]
fn the_teeth_of_both_bundled_heads_are_drawn_with_the_teeth_texture_and_brows_and_lashes_painted_where_missing() {
    for (folder, stem) in [("makehuman", "makehuman_head"), ("dynafex", "dynafex_head")] {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces").join(folder);
        let mesh = parse_obj(&std::fs::read_to_string(dir.join(format!("{stem}.obj"))).unwrap()).unwrap();
        let map =
            FeaturePointMap::parse(&std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))).unwrap()).unwrap();
        let view = FaceView::new(&mesh, &map).unwrap();
        let teeth =
            |t: &[u32; 3]| t.iter().all(|v| matches!(view.rig.parts[*v as usize], Part::UpperTeeth | Part::LowerTeeth));
        let draw = view.textured.as_ref().expect("a textured draw");
        let drawn_with = |image: u32| -> usize {
            draw.batches.iter().filter(|b| b.image == Some(image)).map(|b| b.triangles.len()).sum()
        };
        assert_eq!(drawn_with(0), view.triangles.iter().filter(|t| teeth(t)).count(), "{stem}");
        // MakeHuman has no brows: they are painted on its skin. The built-in head has its own.
        // Neither has lashes: both get them painted, last.
        let painted = stem == "makehuman_head";
        assert_eq!(draw.textures.images.len(), if painted { 3 } else { 2 }, "{stem}");
        if painted {
            assert!(drawn_with(1) > 20, "{stem}: brows painted over {} triangles", drawn_with(1));
        }
        let lashes = draw.textures.images.len() as u32 - 1;
        assert!(drawn_with(lashes) > 20, "{stem}: lashes painted over {} triangles", drawn_with(lashes));
        // Every drawn vertex is a mesh vertex, and the untextured ones keep their colours.
        assert!(draw.source.iter().all(|v| (*v as usize) < mesh.positions.len()));
    }
}

fn luma(img: &image::RgbaImage, x: f32, y: f32, r: i32) -> f32 {
    let mut sum = 0.0;
    let mut n = 0.0;
    for dy in -r..=r {
        for dx in -r..=r {
            let px = img.get_pixel((x as i32 + dx) as u32, (y as i32 + dy) as u32);
            sum += 0.3 * px[0] as f32 + 0.59 * px[1] as f32 + 0.11 * px[2] as f32;
            n += 1.0;
        }
    }
    sum / n
}

#[test]
fn a_blink_covers_the_pupil_and_an_open_jaw_darkens_the_mouth() {
    let Some((gpu, faces)) = setup() else { return };
    for (name, view, mesh, map) in faces {
        let mut renderer = FaceRenderer::new(&gpu, 256, 256);
        let neutral = view.render(&gpu, &mut renderer, &FapFrame::NEUTRAL).unwrap();
        let mut blink = FapFrame::NEUTRAL;
        blink.set(FapId::new(19).unwrap(), 1024.0);
        blink.set(FapId::new(20).unwrap(), 1024.0);
        let closed = view.render(&gpu, &mut renderer, &blink).unwrap();
        let pupil = map.position(&mesh, fp(3, 5)).unwrap();
        let (px, py) = view.camera.project(pupil, 256, 256);
        let (open_l, closed_l) = (luma(&neutral, px, py, 1), luma(&closed, px, py, 1));
        assert!(open_l < 110.0, "{name}: the open iris and pupil are dark: {open_l}");
        assert!(closed_l > open_l + 50.0, "{name}: the closed lid is skin: {open_l} -> {closed_l}");

        let mut jaw = FapFrame::NEUTRAL;
        jaw.set(FapId::new(3).unwrap(), 900.0);
        jaw.set(FapId::new(5).unwrap(), -500.0);
        jaw.set(FapId::new(52).unwrap(), -500.0);
        let open = view.render(&gpu, &mut renderer, &jaw).unwrap();
        // In the mouth's box (between the outer lip corners, from the top of the upper lip to the
        // chin boss) the inside of the mouth shows: dark cavity, or the red tongue (MakeHuman
        // has no cavity; its lips' inner sides keep the lips' colour).
        let (l, r) = (map.position(&mesh, fp(8, 3)).unwrap(), map.position(&mesh, fp(8, 4)).unwrap());
        let (top, low) = (map.position(&mesh, fp(8, 1)).unwrap(), map.position(&mesh, fp(2, 10)).unwrap());
        let (x0, y0) = view.camera.project([r[0], top[1], top[2]], 256, 256);
        let (x1, y1) = view.camera.project([l[0], low[1], top[2]], 256, 256);
        let mean = |img: &image::RgbaImage| {
            let (mut sum, mut n) = (0.0, 0.0);
            for y in y0.min(y1) as u32..=y0.max(y1) as u32 {
                for x in x0.min(x1) as u32..=x0.max(x1) as u32 {
                    let px = img.get_pixel(x, y);
                    let l = 0.3 * px[0] as f32 + 0.59 * px[1] as f32 + 0.11 * px[2] as f32;
                    let tongue = f32::from(px[0]) > 1.6 * f32::from(px[1]);
                    sum += if l < 70.0 || tongue { 1.0 } else { 0.0 };
                    n += 1.0;
                }
            }
            sum / n
        };
        let (shut, gaping) = (mean(&neutral), mean(&open));
        assert!(gaping > shut + 0.01, "{name}: the inside's share of the mouth box: {shut} -> {gaping}");
    }
}

#[test]
fn teeth_behind_closed_lips_are_in_shadow_and_lit_once_the_lips_part() {
    for (stem, view, _, _) in bundled_faces() {
        let teeth: std::collections::HashSet<u32> = view.teeth.rows.iter().flatten().copied().collect();
        let teeth_light = |frame: &FapFrame| {
            let d = view.deformed(frame);
            let source = |k: usize| view.textured.as_ref().map_or(k as u32, |t| t.source[k]);
            let lit: Vec<f32> = (0..d.colours.len())
                .filter(|k| teeth.contains(&source(*k)))
                .map(|k| d.colours[k][0] + d.colours[k][1] + d.colours[k][2])
                .collect();
            assert!(!lit.is_empty(), "{stem}: teeth drawn");
            lit.iter().sum::<f32>() / lit.len() as f32
        };
        let closed = teeth_light(&FapFrame::NEUTRAL);
        let mut open = FapFrame::NEUTRAL;
        open.set(FapId::new(3).unwrap(), 600.0);
        open.set(FapId::new(4).unwrap(), -300.0);
        let open = teeth_light(&open);
        assert!(closed < 0.5 * open, "{stem}: closed {closed} against open {open}");
    }
}

#[test]
fn raised_brows_line_the_forehead_above_them_and_nowhere_else() {
    for (stem, view, mesh, map) in bundled_faces() {
        let lines = view.forehead.as_ref().expect("both heads have brows");
        assert!(lines.at(&FapFrame::NEUTRAL).iter().all(|l| l[0] == 0.0), "{stem}: no lines at rest");
        let brow_top = (1..=6).map(|i| map.position(&mesh, fp(4, i)).unwrap()[1]).fold(f32::MIN, f32::max);
        // The left brow raised: lines on the left of the forehead only.
        let mut raised = FapFrame::NEUTRAL;
        for n in [31, 33, 35] {
            raised.set(FapId::new(n).unwrap(), 200.0);
        }
        let at = lines.at(&raised);
        let left = (map.position(&mesh, fp(4, 1)).unwrap()[0] - map.position(&mesh, fp(4, 2)).unwrap()[0]).signum();
        let centre = 0.5 * (map.position(&mesh, fp(4, 1)).unwrap()[0] + map.position(&mesh, fp(4, 2)).unwrap()[0]);
        let lined: Vec<usize> = (0..at.len()).filter(|v| at[*v][0] > 0.0).collect();
        assert!(lined.iter().any(|v| at[*v][0] > 0.5), "{stem}: deep lines on the left");
        for v in lined {
            let p = mesh.positions[v];
            assert!(p[1] > brow_top, "{stem}: vertex {v} lined below the brows");
            assert!((p[0] - centre) * left > 0.0, "{stem}: vertex {v} lined on the right");
            assert_eq!(view.rig.parts[v], Part::Skin, "{stem}: vertex {v}");
        }
    }
}
