//! Commands on faces: `face-info`, `face-check`, `face-render`, `make-head`, `face-rig`, `face-pose`, `render`.

use super::{Failure, Sheet, apply_fap_list, emotion_frame, load_face, load_map, open_face, write_out};
use crate::files::read_text;
use crate::mpeg4::FapFile;
use anyhow::{Context as _, anyhow};
use std::path::Path;

pub(super) fn face_info(obj: &Path, map: Option<&Path>, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    use crate::face::{FeaturePointMap, parse_obj};
    let is_gltf = obj.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"));
    let (mesh, scene) = if is_gltf {
        let scene = crate::face::read_gltf_scene(obj).map_err(|e| Failure::bad_input(e.into()))?;
        (scene.mesh.clone(), Some(scene))
    } else {
        let text = read_text(obj)?;
        (parse_obj(&text).map_err(|e| Failure::bad_input(e.with_path(obj).into()))?, None)
    };
    let mut s = format!("{}: {} vertices, {} triangles\n", obj.display(), mesh.positions.len(), mesh.triangles.len());
    for g in &mesh.groups {
        s.push_str(&format!(
            "  group {:<16} {:>6} triangles {:>6} vertices\n",
            g.name,
            g.triangles.len(),
            mesh.group_vertices(&g.name).len()
        ));
    }
    if let Some(map_path) = map {
        let map_text = read_text(map_path)?;
        let located = |e: crate::face::FaceError| match e {
            crate::face::FaceError::Map(se) => Failure::bad_input(se.with_path(map_path).into()),
            other => Failure::bad_input(anyhow!("{}: {other}", map_path.display())),
        };
        let fp = FeaturePointMap::parse(&map_text).map_err(located)?;
        let (fp, note) = fp.fitted_to(&mesh).map_err(located)?;
        s.push_str(&format!("  feature points: {} of 84\n", fp.points.len()));
        if let Some(note) = note {
            s.push_str(&format!("  note: {note}\n"));
        }
        let f = fp.measure_fapu(&mesh).map_err(located)?;
        s.push_str(&format!(
            "  FAPU reference distances: ES0 {:.4}  IRISD0 {:.4}  ENS0 {:.4}  MNS0 {:.4}  MW0 {:.4}\n",
            f.es0, f.irisd0, f.ens0, f.mns0, f.mw0
        ));
        if let Ok(found) = crate::face::parts::derive_parts(&mesh, &fp, &f) {
            s.push_str(&parts_summary(&mesh, &found));
        }
    }
    if let Some(scene) = scene {
        for n in &scene.notices {
            s.push_str(&format!("  note: {n}\n"));
        }
        if !scene.targets.is_empty() {
            let names: Vec<&str> = scene.targets.iter().map(|t| t.name.as_str()).collect();
            let arkit = names.iter().filter(|n| crate::blendshape::arkit_index(n).is_some()).count();
            s.push_str(&format!("  morph targets: {} ({arkit} ARKit-named)\n", names.len()));
            if map.is_none() {
                // What DynaFeX finds when it drives the file as a blendshape rig.
                match crate::face::BlendRig::new(&mesh, scene.targets.clone(), None) {
                    Ok(rig) => {
                        s.push_str(&format!("  as a blendshape rig: {} feature points found\n", rig.placements.len()));
                        for p in &rig.placements {
                            s.push_str(&format!("    {:<5} vertex {:>7}  {}\n", p.point.to_string(), p.vertex, p.how));
                        }
                        let f = rig.fapu;
                        s.push_str(&format!(
                            "  FAPU measured on them: ES0 {:.4}  IRISD0 {:.4}  ENS0 {:.4}  MNS0 {:.4}  MW0 {:.4}\n",
                            f.es0, f.irisd0, f.ens0, f.mns0, f.mw0
                        ));
                        if !rig.missing.is_empty() {
                            s.push_str(&format!("  ARKit shapes it lacks: {}\n", rig.missing.join(", ")));
                        }
                    }
                    Err(e) => s.push_str(&format!("  not drivable as a blendshape rig without a map: {e}\n")),
                }
            }
        }
    }
    write_out(out, &s)
}

#[allow(clippy::too_many_arguments)] // one per command-line option
pub(super) fn face_render(
    obj: &Path,
    map: Option<&Path>,
    faps: &str,
    emotion: Option<&str>,
    sheet: Option<Sheet>,
    (width, height): (u32, u32),
    output: &Path,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    use crate::emotion::{EmotionVector, Family};
    use crate::render::{FaceRenderer, GpuContext};
    let view = open_face(obj, map)?.view;
    let gpu = GpuContext::new_headless().map_err(|e| Failure::runtime(e.into()))?;
    let mut renderer = FaceRenderer::new(&gpu, width, height);
    let families = [
        Family::Joy,
        Family::Sadness,
        Family::Anger,
        Family::Fear,
        Family::Disgust,
        Family::Surprise,
        Family::Trust,
        Family::Anticipation,
    ];
    // Columns, rows, and each tile's (column, row, frame).
    type Tiles = (u32, u32, Vec<(u32, u32, crate::mpeg4::FapFrame)>);
    let tiles: Option<Tiles> = match &sheet {
        None => None,
        Some(Sheet::Emotions) => {
            let frames =
                families.iter().enumerate().map(|(k, f)| Ok((k as u32 % 4, k as u32 / 4, emotion_frame(f.name())?)));
            Some((4, 2, frames.collect::<Result<_, Failure>>()?))
        }
        Some(Sheet::Intensities(rows)) => {
            let mut frames = Vec::new();
            for (row, &a) in rows.iter().enumerate() {
                frames.push((0, row as u32, crate::mpeg4::FapFrame::NEUTRAL));
                for (k, f) in families.iter().enumerate() {
                    let v = EmotionVector::from_family(*f, a).axes();
                    let spec = format!("{} {} {} {}", v[0], v[1], v[2], v[3]);
                    frames.push((k as u32 + 1, row as u32, emotion_frame(&spec)?));
                }
            }
            Some((9, rows.len() as u32, frames))
        }
    };
    let image = if let Some((columns, rows, frames)) = tiles {
        let mut sheet = image::RgbaImage::new(width * columns, height * rows);
        for (column, row, frame) in &frames {
            let tile = view.render(&gpu, &mut renderer, frame).map_err(|e| Failure::runtime(e.into()))?;
            image::imageops::overlay(&mut sheet, &tile, i64::from(column * width), i64::from(row * height));
        }
        sheet
    } else {
        let mut frame = match emotion {
            Some(e) => emotion_frame(e)?,
            None => crate::mpeg4::FapFrame::NEUTRAL,
        };
        apply_fap_list(&mut frame, faps)?;
        view.render(&gpu, &mut renderer, &frame).map_err(|e| Failure::runtime(e.into()))?
    };
    let mut png = Vec::new();
    image::DynamicImage::ImageRgba8(image)
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .context("encoding the PNG")
        .map_err(Failure::runtime)?;
    crate::files::write_atomic(output, &png)?;
    let what = match &sheet {
        None => "1 pose".to_string(),
        Some(Sheet::Emotions) => "8 emotions".to_string(),
        Some(Sheet::Intensities(rows)) => format!("the neutral face and 8 emotions at {} intensities", rows.len()),
    };
    write_out(out, &format!("wrote {} ({what} on {})\n", output.display(), gpu.adapter_name))
}

pub(super) fn make_head(density: &str, dir: &Path, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    use crate::face::generator::{HeadDensity, generate_head};
    let density = match density {
        "standard" => HeadDensity::Standard,
        "high" => HeadDensity::High,
        other => return Err(Failure::bad_input(anyhow!("--density {other}: expected standard or high"))),
    };
    let (mesh, map) = generate_head(density);
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create {}", dir.display()))
        .map_err(Failure::runtime)?;
    let obj = dir.join(format!("{}.obj", density.file_stem()));
    let fp = dir.join(format!("{}.fp.json", density.file_stem()));
    crate::files::write_atomic(&obj, mesh.write_with_positions(&mesh.positions).as_bytes())?;
    crate::files::write_atomic(&fp, map.to_json().as_bytes())?;
    write_out(
        out,
        &format!(
            "wrote {} ({} vertices, {} triangles) and {} ({} feature points)\n",
            obj.display(),
            mesh.positions.len(),
            mesh.triangles.len(),
            fp.display(),
            map.points.len()
        ),
    )
}

pub(super) fn face_rig(obj: &Path, map: &Path, output: &Path, out: &mut dyn std::io::Write) -> Result<(), Failure> {
    let (mesh, fp) = load_face(obj, map)?;
    let rig =
        crate::face::FaceRig::new(&mesh, &fp).map_err(|e| Failure::bad_input(anyhow!("{}: {e}", map.display())))?;
    let written = rig.to_map(&fp).with_positions(&mesh);
    crate::files::write_atomic(output, written.to_json().as_bytes())?;
    let influences: usize = written.influences.values().map(Vec::len).sum();
    write_out(
        out,
        &format!(
            "wrote {} feature points, {} parts and {} FAP columns ({influences} influences) to {}\n",
            written.points.len(),
            written.parts.len(),
            written.influences.len(),
            output.display()
        ),
    )
}

pub(super) fn face_pose(
    obj: &Path,
    map: &Path,
    faps: &str,
    base: crate::mpeg4::FapFrame,
    output: &Path,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    use crate::face::FaceRig;
    let mut frame = base;
    apply_fap_list(&mut frame, faps)?;
    let (mesh, fp) = load_face(obj, map)?;
    let rig = FaceRig::new(&mesh, &fp).map_err(|e| Failure::bad_input(anyhow!("{}: {e}", map.display())))?;
    let mut posed = Vec::new();
    rig.deform(&frame, &mut posed);
    crate::files::write_atomic(output, mesh.write_with_positions(&posed).as_bytes())?;
    write_out(
        out,
        &format!(
            "wrote {} ({} FAPs set, {} influences in the rig)\n",
            output.display(),
            frame.mask.count(),
            rig.influence_count()
        ),
    )
}

#[allow(clippy::too_many_arguments)] // one per command-line option
pub(super) fn render_cmd(
    clip: &Path,
    output: &Path,
    face: &Path,
    map: Option<&Path>,
    (width, height): (u32, u32),
    frames: Option<(u64, u64)>,
    fap: Option<&Path>,
    layers: &str,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    use crate::render::GpuContext;
    use std::sync::atomic::{AtomicBool, Ordering};
    let (loaded, synth) = super::load_synth_layers(clip, layers)?;
    // Frames come from the clip, or from a .fap file made by any MPEG-4 system.
    let fap_file = match fap {
        Some(p) => Some(FapFile::parse(&read_text(p)?).map_err(|e| Failure::bad_input(e.with_path(p).into()))?),
        None => None,
    };
    let (fps, total) = match &fap_file {
        Some(f) => (f.fps, f.frames.len() as u64),
        None => (synth.fps(), synth.frame_count()),
    };
    let (a, b) = frames.unwrap_or((0, total));
    let b = b.min(total);
    if a >= b {
        return Err(Failure::bad_input(anyhow!("no frames to render in {a}..{b} (the clip has {total})")));
    }
    let view = open_face(face, map)?.view;
    super::warn_unmoved(&loaded.clip.layers, &view);
    let gpu = GpuContext::new_headless().map_err(|e| Failure::runtime(e.into()))?;
    let cancel = std::sync::Arc::new(AtomicBool::new(false));
    let flag = cancel.clone();
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    let bar = indicatif::ProgressBar::new(b - a);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} frames, eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message("render");
    let frame_at = |i: u64| match &fap_file {
        Some(f) => f.frames[i as usize].frame,
        None => synth.frame(i),
    };
    let audio = loaded.audio_path().filter(|p| p.exists() && fap_file.is_none());
    let job = crate::export::VideoExport {
        face: &view,
        size_px: (width, height),
        fps,
        frames: (a, b),
        output,
        audio: audio.as_deref(),
    };
    crate::export::export_video(&job, &gpu, &frame_at, &mut |done, _| bar.set_position(done), &cancel)
        .map_err(|e| Failure::runtime(e.into()))?;
    bar.finish_and_clear();
    write_out(
        out,
        &format!("rendered frames {a}..{b} ({:.2} s at {fps} fps) to {}\n", (b - a) as f64 / fps, output.display()),
    )
}

/// `face-guess`: the guessed map written, how many of the 84 it places and which it leaves
/// unassigned, each point with how it was placed; with `compare`, the guess measured against a
/// hand-placed map (ENS0 distances, FAPU).
pub(super) fn face_guess(
    head: &Path,
    output: &Path,
    compare: Option<&Path>,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    let mesh = crate::face::read_mesh(head).map_err(|e| Failure::bad_input(anyhow!(e)))?;
    let guess = crate::face::guess::guess_feature_points(&mesh)
        .map_err(|e| Failure::bad_input(anyhow!("{}: {e}", head.display())))?;
    crate::files::write_atomic(output, guess.map.to_json().as_bytes())?;
    let mut s = format!(
        "{}: guessed {} of 84 feature points, written to {}\n  {}\n",
        head.display(),
        guess.map.points.len(),
        output.display(),
        crate::face::guess::placement_summary(&guess.map)
    );
    for (id, how) in &guess.how {
        s.push_str(&format!("  {:<5} vertex {:>7}  {how}\n", id.to_string(), guess.map.points[id]));
    }
    for (id, why) in &guess.missing {
        s.push_str(&format!("  {:<5} left out: {why}\n", id.to_string()));
    }
    if let Some(map_path) = compare {
        let hand = load_map(map_path, &mesh)?;
        let c = crate::face::guess::compare(&mesh, &guess.map, &hand)
            .map_err(|e| Failure::bad_input(anyhow!("{}: {e}", map_path.display())))?;
        s.push_str(&format!(
            "against {}: {} points, median {:.3} ENS0, worst {:.3} ENS0 ({})\n",
            map_path.display(),
            c.distances.len(),
            c.median,
            c.worst.1,
            c.worst.0
        ));
        for (name, g, h) in &c.fapu {
            s.push_str(&format!("  {name:<7} guessed {g:.4}  hand-placed {h:.4}  ({:+.1}%)\n", 100.0 * (g / h - 1.0)));
        }
        let far: Vec<String> = c.distances.iter().filter(|d| d.1 > 0.1).map(|(id, d)| format!("{id} {d:.2}")).collect();
        s.push_str(&format!("  over 0.1 ENS0: {}\n", if far.is_empty() { "none".to_string() } else { far.join(", ") }));
    }
    write_out(out, &s)
}

/// `face-check`: the findings of [`crate::face::check::check_face`], a line per FAP with one
/// (every FAP with `all`), then the lids and lips; exit 1 on a defect.
pub(super) fn face_check(
    head: &Path,
    map: Option<&Path>,
    all: bool,
    out: &mut dyn std::io::Write,
) -> Result<(), Failure> {
    let opened = open_face(head, map)?;
    if !opened.view.rig.is_rigged() {
        return Err(Failure::bad_input(anyhow!(
            "{}: the head has no feature points to check it by; give its map with --map (or make one in the editor)",
            head.display()
        )));
    }
    let closed = crate::synth::viseme_profiles::viseme_frame(crate::mpeg4::Viseme::PP);
    let ranges = crate::synth::profiles::working_ranges();
    let report = crate::face::check::check_face(&opened.mesh, &opened.map, &opened.view.rig, &ranges, &closed)
        .map_err(|e| Failure::bad_input(anyhow!("{}: {e}", head.display())))?;
    write_out(out, &check_report(head, &report, all))?;
    let defects = report.defects();
    if defects.is_empty() {
        Ok(())
    } else {
        Err(Failure::runtime(anyhow!("{}: {} defect(s) found (listed above)", head.display(), defects.len())))
    }
}

/// The report as `face-check` prints it.
pub fn check_report(head: &Path, report: &crate::face::check::FaceReport, all: bool) -> String {
    let mut s = format!(
        "{}: {} FAP settings checked (each FAP at the ends of the range animation drives it over)\n",
        head.display(),
        report.faps.len()
    );
    s.push_str("   FAP  value  point  stretch  folded  rigid  stray\n");
    let notable = |f: &&crate::face::check::FapCheck| {
        all || !f.defects.is_empty()
            || f.stretch > crate::face::check::MAX_STRETCH
            || f.folded_area > crate::face::check::FOLDED_AREA_WARNING
    };
    for f in report.faps.iter().filter(notable) {
        let point = f.point_motion.map_or("-".to_string(), |m| format!("{m:.2}"));
        let stray = f.stray.map_or("-".to_string(), |(_, s)| format!("{s:.2}"));
        s.push_str(&format!(
            "  {:>4} {:>6.0} {:>6} {:>8.2} {:>7} {:>6.3} {:>6}\n",
            f.fap, f.value, point, f.stretch, f.folded, f.rigid_strain, stray
        ));
    }
    let worst = report.faps.iter().max_by(|a, b| a.stretch.total_cmp(&b.stretch));
    if let Some(w) = worst {
        s.push_str(&format!(
            "  worst stretch: {:.2} times an edge's length, by FAP {} at {:.0}\n",
            w.stretch, w.fap, w.value
        ));
    }
    if !report.still.is_empty() {
        let list: Vec<String> = report.still.iter().map(u8::to_string).collect();
        s.push_str(&format!(
            "  FAPs that move nothing on this head: {} (DynaFeX does not model {})\n",
            list.join(", "),
            crate::face::check::NOT_MODELLED.map(|n| n.to_string()).join(", ")
        ));
    }
    for c in &report.closures {
        let gaps: Vec<String> = c.gaps.iter().map(|(at, g)| format!("{at} {g:.2}")).collect();
        s.push_str(&format!(
            "  {}: {} (gaps {})\n",
            c.what,
            if c.closed { "close" } else { "DO NOT CLOSE" },
            gaps.join(", ")
        ));
    }
    let warnings = report.warnings();
    if !warnings.is_empty() {
        s.push_str(&format!("  {} warning(s), worth a look:\n", warnings.len()));
        for w in warnings {
            s.push_str(&format!("    - {w}\n"));
        }
    }
    let defects = report.defects();
    if defects.is_empty() {
        s.push_str("  no defects found\n");
    } else {
        s.push_str(&format!("  {} defect(s):\n", defects.len()));
        for d in defects {
            s.push_str(&format!("    - {d}\n"));
        }
    }
    s
}

/// The parts found, each with its vertex count and how it was found, and the loose pieces that
/// ride the skin.
fn parts_summary(mesh: &crate::face::ObjMesh, found: &crate::face::parts::FoundParts) -> String {
    use crate::face::Part;
    use crate::face::pieces::PieceRole;
    let mut counts: std::collections::BTreeMap<&'static str, (usize, Part)> = std::collections::BTreeMap::new();
    for p in &found.parts {
        counts.entry(p.name()).or_insert((0, *p)).0 += 1;
    }
    let mut s = String::from("  parts:\n");
    for (name, (count, part)) in counts {
        let groups: Vec<&str> = mesh
            .groups
            .iter()
            .filter(|g| crate::face::parts::group_part(&g.name) == Some(part))
            .map(|g| g.name.as_str())
            .collect();
        let piece = found.pieces.iter().find(|p| match p.role {
            PieceRole::Eyeball(side) => part == Part::Eye(side),
            PieceRole::Mouth(q) => part == q,
            _ => false,
        });
        let how = match part {
            _ if !groups.is_empty() => format!("its group (or material) {}", groups.join(", ")),
            _ if piece.is_some() => piece.map_or("", |p| p.role.rule()).to_string(),
            Part::Skin => "the rest of the skin".to_string(),
            Part::UpperLip | Part::LowerLip => "skin near the mouth, above or below the lip line".to_string(),
            Part::Jaw => "skin below the lip line, in front of the ears".to_string(),
            Part::UpperLid(_) | Part::LowerLid(_) => "skin around the pupil, above or below it".to_string(),
            _ => "the feature points".to_string(),
        };
        s.push_str(&format!("    {name:<16} {count:>7} vertices  {how}\n"));
    }
    let riders = found.pieces.iter().filter(|p| p.role == PieceRole::Rider).count();
    if riders > 0 {
        s.push_str(&format!(
            "  {riders} loose piece{} ({} vertices) ride the skin under {} (lashes, brows, hair)\n",
            if riders == 1 { "" } else { "s" },
            found.riders.len(),
            if riders == 1 { "it" } else { "them" }
        ));
    }
    s
}
