//! A face ready to draw: per-vertex colours from the rig's parts (skin, lips, teeth, tongue,
//! sclera with an iris and pupil around the pupil feature point, sized from IRISD0 as the
//! standard defines: the iris spans the neutral lid gap, the pupil a third of it; groups named
//! for brows in hair colour, a group named for the mouth as its dark inside) and a camera that frames the face from its feature points.

use super::face_renderer::{Batch, Camera, FaceRenderer, Surface};
use super::gpu::{GpuContext, RenderError};
use super::teeth::TeethLight;
use crate::face::{FaceError, FaceRig, FeaturePointMap, Look, ObjMesh, Part, Textures};
use crate::mpeg4::{FapFrame, FeaturePointId};

/// Mesh, rig, colours and camera of one face.
pub struct FaceView {
    /// The rig.
    pub rig: FaceRig,
    /// Triangles, those that may be back-face culled first.
    triangles: Vec<[u32; 3]>,
    /// How many of `triangles` face outwards consistently (see [`outward_order`]).
    culled: usize,
    /// The mesh's groups over `triangles` (their names and ranges, in that order).
    groups: Vec<(String, std::ops::Range<usize>)>,
    colours: Vec<[f32; 4]>,
    /// The look the file gave (its materials), kept for rigging it again.
    file_look: Option<Look>,
    /// The triangles again over vertices split where their texture coordinates differ, when
    /// the file has textures.
    textured: Option<TexturedDraw>,
    /// An unrigged blendshape rig's shapes, kept until a map rigs it.
    unrigged_targets: Vec<crate::face::MorphTarget>,
    /// The skin's creases, shaded where a frame bunches it (`None` unrigged).
    folds: Option<super::folds::Folds>,
    /// The lines raised brows draw across the forehead (`None` unrigged, or without brows).
    forehead: Option<super::folds::ForeheadLines>,
    /// How the teeth are lit each frame.
    teeth: TeethLight,
    /// The camera framing the face (renders and exports use it).
    pub camera: Camera,
    /// The camera framing the whole head above the neck (the editor opens on it).
    pub head_camera: Camera,
}

/// A camera on the part of the mesh above `lowest_y` (the head without the neck and shoulders
/// a bust may have), centred on `face`'s x and z, the front of the face inside the frame.
fn head_camera(mesh: &ObjMesh, face: [f32; 3], lowest_y: f32, fov_y: f32, background: [f32; 4]) -> Camera {
    let (mut lo_y, mut hi_y, mut half_w, mut front) = (f32::INFINITY, f32::NEG_INFINITY, 0f32, face[2]);
    for p in mesh.positions.iter().filter(|p| p[1] >= lowest_y) {
        lo_y = lo_y.min(p[1]);
        hi_y = hi_y.max(p[1]);
        half_w = half_w.max((p[0] - face[0]).abs());
        front = front.max(p[2]);
    }
    if hi_y.partial_cmp(&lo_y) != Some(std::cmp::Ordering::Greater) {
        return Camera { eye: [face[0], face[1], face[2] + 1.0], target: face, fov_y, background };
    }
    // Tall enough for the head, and for its width in a window about 1.5 times as wide as high.
    let height = (hi_y - lo_y).max(2.0 * half_w / 1.5) * 1.1;
    let target = [face[0], 0.5 * (lo_y + hi_y), face[2]];
    let distance = 0.5 * height / (0.5 * fov_y).tan() + (front - face[2]);
    Camera { eye: [target[0], target[1], target[2] + distance], target, fov_y, background }
}

/// Where `mesh`'s forehead lies, from the brows' points of `map`; None without them.
fn forehead_of(mesh: &ObjMesh, map: &FeaturePointMap, ens0: f32) -> Option<super::folds::Forehead> {
    let brows: Vec<[f32; 3]> = (1..=6).map(|i| map.position(mesh, fp(4, i))).collect::<Result<_, _>>().ok()?;
    let (inner_l, inner_r, outer_l, outer_r) = (brows[0], brows[1], brows[4], brows[5]);
    let centre_x = 0.5 * (inner_l[0] + inner_r[0]);
    Some(super::folds::Forehead {
        brow_top_y: brows.iter().map(|p| p[1]).fold(f32::NEG_INFINITY, f32::max),
        centre_x,
        half_width: 0.5 * (outer_l[0] - outer_r[0]).abs() * 1.05,
        spacing: 0.3 * ens0,
        front_z: brows.iter().map(|p| p[2]).fold(f32::INFINITY, f32::min) - 0.6 * ens0,
        left_x_sign: (inner_l[0] - centre_x).signum(),
    })
}

/// One frame's vertices for drawing.
struct Deformed {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    colours: Vec<[f32; 4]>,
    furrows: Vec<[f32; 2]>,
}

/// A textured face's draw: vertices split where the corners that share one differ in texture
/// or coordinates, each taking a mesh vertex's position and normal.
struct TexturedDraw {
    /// Per drawn vertex, the mesh vertex it is.
    source: Vec<u32>,
    /// Over the drawn vertices, in [`FaceView::triangles`]' order.
    triangles: Vec<[u32; 3]>,
    colours: Vec<[f32; 4]>,
    uvs: Vec<[f32; 2]>,
    /// Runs of triangles of one texture.
    batches: Vec<Batch>,
    textures: Textures,
}

/// The draw of `triangles` (the mesh's triangles in `order`) with `textures`, the untextured
/// corners coloured by `colours` and the textured ones by their factor with their image's sheen
/// (`sheens`, by image).
fn textured_draw(
    order: &[usize],
    triangles: &[[u32; 3]],
    colours: &[[f32; 4]],
    textures: &Textures,
    sheens: &[f32],
) -> TexturedDraw {
    let mut draw = TexturedDraw {
        source: Vec::new(),
        triangles: Vec::with_capacity(triangles.len()),
        colours: Vec::new(),
        uvs: Vec::new(),
        batches: Vec::new(),
        textures: textures.clone(),
    };
    let mut drawn: std::collections::HashMap<(u32, u32, [u32; 2], [u32; 4]), u32> = std::collections::HashMap::new();
    for (k, (&t, tri)) in order.iter().zip(triangles).enumerate() {
        let texture = textures.triangles.get(t).copied().flatten();
        let corners: [u32; 3] = std::array::from_fn(|c| {
            let v = tri[c];
            let (image, uv, colour) = match texture {
                Some(tt) => {
                    let f = tt.factor[c];
                    (
                        tt.image,
                        tt.uv[c],
                        [f[0], f[1], f[2], sheens.get(tt.image as usize).copied().unwrap_or(FILE_SHEEN)],
                    )
                }
                None => (u32::MAX, [0.0; 2], colours.get(v as usize).copied().unwrap_or([1.0; 4])),
            };
            let key = (v, image, uv.map(f32::to_bits), colour.map(f32::to_bits));
            *drawn.entry(key).or_insert_with(|| {
                draw.source.push(v);
                draw.uvs.push(uv);
                draw.colours.push(colour);
                draw.source.len() as u32 - 1
            })
        });
        draw.triangles.push(corners);
        let image = texture.map(|tt| tt.image);
        match draw.batches.last_mut() {
            Some(b) if b.image == image => b.triangles.end = k + 1,
            _ => draw.batches.push(Batch { triangles: k..k + 1, image }),
        }
    }
    draw
}

/// The file's textures; the teeth texture on the teeth the file gives no look; on a head with
/// no texture, painted lashes, and painted brows where it has no brows of its own. With each image's sheen; `None`
/// when nothing is textured.
fn with_cues(
    mesh: &ObjMesh,
    map: &FeaturePointMap,
    parts: &[Part],
    look: Option<&Look>,
    cues: Cues,
) -> Option<(Textures, Vec<f32>)> {
    let file = look.and_then(|l| l.textures.as_ref());
    let given: Vec<bool> = look.map_or_else(Vec::new, |l| l.colours.iter().map(Option::is_some).collect());
    let mut images: Vec<image::RgbaImage> = file.map_or_else(Vec::new, |t| t.images.to_vec());
    let mut sheens = vec![FILE_SHEEN; images.len()];
    let mut triangles: Vec<Option<crate::face::TexturedTriangle>> =
        file.map_or_else(|| vec![None; mesh.triangles.len()], |t| t.triangles.clone());
    // Adds an image and the triangles that sample it (found given the image's index), where
    // nothing else textures them.
    type Find<'a> = &'a dyn Fn(u32) -> Vec<Option<crate::face::TexturedTriangle>>;
    let mut add = |image: image::RgbaImage, sheen: f32, find: Find| {
        let found = find(images.len() as u32);
        if found.iter().any(Option::is_some) {
            for (t, f) in triangles.iter_mut().zip(found) {
                if t.is_none() {
                    *t = f;
                }
            }
            images.push(image);
            sheens.push(sheen);
        }
    };
    add(super::teeth::teeth_image(), TEETH_SHEEN, &|i| super::teeth::teeth_triangles(mesh, parts, &given, i));
    let srgb = |c: [f32; 4]| std::array::from_fn::<u8, 3, _>(|k| (srgb_encode(c[k]) * 255.0).round() as u8);
    if cues.paint_brows && file.is_none() {
        // Painted brows a little lighter than hair strips: drawn flat on the skin, full
        // strength reads as a frown.
        let painted: [f32; 4] = std::array::from_fn(|k| BROW[k] + 0.35 * (SKIN[k] - BROW[k]));
        let image = super::brows::brow_image(srgb(SKIN), srgb(painted));
        add(image, SKIN[3], &|i| super::brows::brow_triangles(mesh, map, parts, &given, cues.es0, i));
    }
    if file.is_none() {
        let image = super::lashes::lash_image(srgb(SKIN), srgb(LASH));
        add(image, SKIN[3], &|i| super::lashes::lash_triangles(mesh, map, parts, &given, cues.es0, i));
    }
    if images.is_empty() {
        return None;
    }
    Some((Textures::new(images, triangles), sheens))
}

/// What [`with_cues`] adds beyond the file's look.
#[derive(Clone, Copy)]
struct Cues {
    /// The head has no brows of its own.
    paint_brows: bool,
    es0: f32,
}

/// Linear to sRGB, as the texture sampler decodes it.
fn srgb_encode(linear: f32) -> f32 {
    let c = linear.clamp(0.0, 1.0);
    if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

/// Skin and brow hair (linear RGB, sheen).
const SKIN: [f32; 4] = [0.62, 0.38, 0.28, 0.0];
const BROW: [f32; 4] = [0.10, 0.065, 0.045, 0.0];
/// Lashes (linear RGB): nearly black.
const LASH: [f32; 4] = [0.018, 0.012, 0.01, 0.0];

/// The teeth's sheen: wet enamel.
const TEETH_SHEEN: f32 = 0.8;

/// How much darker the lips are where they meet.
const CONTACT_SHADOW: f32 = 0.35;

/// The mouth's dark inside (linear RGB, sheen): matte, so that the cavity seen edge-on at the
/// corners stays dark.
const INSIDE: [f32; 4] = [0.09, 0.02, 0.02, 0.0];

/// The sheen of a file's own colours: a little less matte than DynaFeX's skin.
const FILE_SHEEN: f32 = 0.2;

/// `colours` with each vertex that the file gives a colour taking it (with [`FILE_SHEEN`]).
fn with_file_colours(mut colours: Vec<[f32; 4]>, look: Option<&Look>) -> Vec<[f32; 4]> {
    for (c, given) in colours.iter_mut().zip(look.map_or(&[][..], |l| &l.colours)) {
        if let Some(g) = given {
            *c = [g[0], g[1], g[2], FILE_SHEEN];
        }
    }
    colours
}

fn fp(g: u8, i: u8) -> FeaturePointId {
    FeaturePointId { group: g, index: i }
}

impl FaceView {
    /// Rigs a mesh and prepares it for drawing.
    pub fn new(mesh: &ObjMesh, map: &FeaturePointMap) -> Result<FaceView, FaceError> {
        FaceView::with_rig(mesh, map, FaceRig::new(mesh, map)?, None)
    }

    /// A blendshape rig ready to draw: its feature points (found or given) frame it and colour
    /// its eyes and lips, unless the file gave colours of its own.
    pub fn of_blendshapes(
        mesh: &ObjMesh,
        blend: crate::face::BlendRig,
        look: Option<Look>,
    ) -> Result<FaceView, FaceError> {
        let map = blend.map();
        FaceView::with_rig(mesh, &map, FaceRig::from_blendshapes(mesh, blend), look)
    }

    /// A face drawn with `rig`; `look` (the file's materials: colours, textures) replaces the
    /// part colours when given.
    fn with_rig(
        mesh: &ObjMesh,
        map: &FeaturePointMap,
        rig: FaceRig,
        look: Option<Look>,
    ) -> Result<FaceView, FaceError> {
        let fapu = map.measure_fapu(mesh)?;
        let pupils = [map.position(mesh, fp(3, 5))?, map.position(mesh, fp(3, 6))?];
        let iris = 0.5 * fapu.irisd0;
        // The lips proper: inside the ellipse through the outer lip contour (8.1 above, 8.2
        // below, the corners 8.3/8.4 at the sides). Skin behind the lips inside the mouth is the
        // mouth's dark interior.
        let (top, bottom) = (map.position(mesh, fp(8, 1))?, map.position(mesh, fp(8, 2))?);
        let (corner_l, corner_r) = (map.position(mesh, fp(8, 3))?, map.position(mesh, fp(8, 4))?);
        let centre = [0.5 * (corner_l[0] + corner_r[0]), 0.5 * (top[1] + bottom[1]), 0.5 * (top[2] + bottom[2])];
        let (half_w, half_h) = (0.5 * (corner_l[0] - corner_r[0]).abs() * 1.05, 0.5 * (top[1] - bottom[1]).abs() * 1.1);
        // The lips' front curves back towards the corners with the face; behind that curve the
        // mouth darkens with depth, so the corners (just behind it) keep the lips' colour and
        // the cavity (deep) is dark. A flat depth made closed corners black.
        let front_z = map.position(mesh, fp(2, 2))?[2];
        let corner_back = (front_z - 0.5 * (corner_l[2] + corner_r[2])).max(0.0);
        let depth_dark = |p: &[f32; 3]| {
            let across = ((p[0] - centre[0]) / half_w).clamp(-1.0, 1.0);
            let behind = (front_z - corner_back * across * across - p[2]) / fapu.mns0.max(1e-6);
            crate::face::smoothstep((behind - 0.05) / 0.25)
        };
        // A group named for the mouth (its cavity) says exactly what is inside the mouth; without
        // one, the inside is the skin behind the lips' front well within their outline (not at
        // the corners, where the lips themselves curve back).
        let mouth_vertices: Option<std::collections::HashSet<usize>> = {
            let groups: Vec<&str> = mesh
                .groups
                .iter()
                .map(|g| g.name.as_str())
                .filter(|n| n.to_ascii_lowercase().contains("mouth"))
                .collect();
            (!groups.is_empty())
                .then(|| groups.iter().flat_map(|g| mesh.group_vertices(g)).map(|v| v as usize).collect())
        };
        let skin = SKIN;
        // Groups named for brows (hair strips lying on the skin) are drawn in hair colour.
        let brow = BROW;
        let brow_vertices: std::collections::HashSet<usize> = mesh
            .groups
            .iter()
            .filter(|g| g.name.to_ascii_lowercase().contains("brow"))
            .flat_map(|g| mesh.group_vertices(&g.name))
            .map(|v| v as usize)
            .collect();
        let lip_radius = |p: &[f32; 3]| ((p[0] - centre[0]) / half_w).powi(2) + ((p[1] - centre[1]) / half_h).powi(2);
        let in_lips = |p: &[f32; 3]| lip_radius(p) <= 1.0;
        // Lip colour fades into the skin over the outer quarter of the outline, so the border
        // follows the outline rather than the mesh's vertices.
        let lip = [0.50, 0.22, 0.19, 0.2];
        let lip_colour = |p: &[f32; 3]| {
            let w = crate::face::smoothstep((1.0 - lip_radius(p).sqrt()) / 0.25);
            std::array::from_fn::<f32, 4, _>(|k| skin[k] + w * (lip[k] - skin[k]))
        };
        // Where closed lips meet, each shades the other: darker towards the lip line.
        let lip_line = crate::face::parts::LipLine::new(mesh, map)?;
        let contact_band = 0.35 * half_h;
        let contact_shade = |c: [f32; 4], p: &[f32; 3]| {
            let t = (1.0 - (p[1] - lip_line.y_at(p[0])).abs() / contact_band).clamp(0.0, 1.0);
            let dark = 1.0 - CONTACT_SHADOW * t * t;
            [c[0] * dark, c[1] * dark, c[2] * dark, c[3]]
        };
        let from_parts: Vec<[f32; 4]> = rig
            .parts
            .iter()
            .zip(&mesh.positions)
            .enumerate()
            .map(|(v, (part, p))| match part {
                Part::Eye(side) => {
                    let c = pupils[usize::from(*side == crate::face::Side::Right)];
                    let d = ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt();
                    if d < iris / 3.0 {
                        [0.01, 0.01, 0.01, 1.0]
                    } else if d < iris {
                        [0.16, 0.08, 0.03, 1.0]
                    } else {
                        [0.75, 0.72, 0.68, 1.0]
                    }
                }
                Part::UpperTeeth | Part::LowerTeeth => [0.78, 0.74, 0.62, TEETH_SHEEN],
                Part::Tongue => [0.45, 0.10, 0.10, 0.6],
                Part::UpperLip | Part::LowerLip | Part::Jaw | Part::Skin
                    if mouth_vertices.as_ref().is_some_and(|m| m.contains(&v)) =>
                {
                    INSIDE
                }
                Part::UpperLip | Part::LowerLip | Part::Jaw | Part::Skin
                    if mouth_vertices.is_none() && lip_radius(p) <= 0.9 && depth_dark(p) > 0.0 =>
                {
                    let (w, lip) = (depth_dark(p), lip_colour(p));
                    contact_shade(std::array::from_fn(|k| lip[k] + w * (INSIDE[k] - lip[k])), p)
                }
                // Skin inside the outline is lip too: on a coarse mesh the lips' parts end in
                // steps.
                Part::UpperLip | Part::LowerLip | Part::Jaw | Part::Skin if in_lips(p) => {
                    contact_shade(lip_colour(p), p)
                }
                _ if brow_vertices.contains(&v) => brow,
                _ => skin,
            })
            .collect();
        let file_look = look.and_then(|l| l.fitted(mesh.positions.len(), mesh.triangles.len()));
        let colours = with_file_colours(from_parts, file_look.as_ref());
        let chin = map.position(mesh, fp(2, 1))?;
        let eyes_y = 0.5 * (pupils[0][1] + pupils[1][1]);
        let height = (eyes_y - chin[1]) * 2.1;
        let target = [0.5 * (pupils[0][0] + pupils[1][0]), eyes_y - 0.4 * (eyes_y - chin[1]), pupils[0][2]];
        let fov_y = 25f32.to_radians();
        let distance = 0.5 * height / (0.5 * fov_y).tan();
        let camera = Camera {
            eye: [target[0], target[1] + 0.05 * height, target[2] + distance],
            target,
            fov_y,
            background: [0.05, 0.06, 0.08, 1.0],
        };
        let head_camera = head_camera(mesh, target, chin[1] - 0.35 * (eyes_y - chin[1]), fov_y, camera.background);
        let (order, culled) = outward_order(mesh);
        let triangles: Vec<[u32; 3]> = order.iter().map(|&t| mesh.triangles[t]).collect();
        let groups = groups_in_order(mesh, &triangles);
        let cues = Cues { paint_brows: brow_vertices.is_empty(), es0: fapu.es0 };
        let textures = with_cues(mesh, map, &rig.parts, file_look.as_ref(), cues);
        let textured = textures.map(|(t, sheens)| textured_draw(&order, &triangles, &colours, &t, &sheens));
        let folds = Some(super::folds::Folds::new(&mesh.positions, &mesh.triangles, &rig.parts));
        let forehead = forehead_of(mesh, map, fapu.ens0)
            .map(|f| super::folds::ForeheadLines::new(&mesh.positions, &rig.parts, &f));
        let teeth = TeethLight::new(&rig.parts, map, &fapu);
        Ok(FaceView {
            rig,
            triangles,
            culled,
            colours,
            file_look,
            textured,
            unrigged_targets: Vec::new(),
            folds,
            forehead,
            teeth,
            camera,
            head_camera,
            groups,
        })
    }

    /// A mesh without a feature-point map, drawn in skin colour with a camera on its bounding
    /// box (for assigning its feature points).
    pub fn unrigged(mesh: &ObjMesh) -> FaceView {
        FaceView::unrigged_with(mesh, Vec::new(), None)
    }

    /// An unrigged mesh that keeps its morph targets and its file's look, so that a map
    /// assigned later ([`Self::rigged_again`]) makes it a blendshape rig in the same look.
    pub fn unrigged_with(mesh: &ObjMesh, targets: Vec<crate::face::MorphTarget>, look: Option<Look>) -> FaceView {
        let rig = FaceRig::unrigged(mesh);
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for p in &mesh.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if mesh.positions.is_empty() {
            (lo, hi) = ([-1.0; 3], [1.0; 3]);
        }
        let target = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
        let height = (hi[1] - lo[1]).max(hi[0] - lo[0]).max(1e-3) * 1.1;
        let fov_y = 25f32.to_radians();
        let distance = 0.5 * height / (0.5 * fov_y).tan() + 0.5 * (hi[2] - lo[2]);
        let camera = Camera {
            eye: [target[0], target[1], target[2] + distance],
            target,
            fov_y,
            background: [0.05, 0.06, 0.08, 1.0],
        };
        let file_look = look.and_then(|l| l.fitted(mesh.positions.len(), mesh.triangles.len()));
        let colours = with_file_colours(vec![SKIN; mesh.positions.len()], file_look.as_ref());
        let groups = groups_in_order(mesh, &mesh.triangles);
        let order: Vec<usize> = (0..mesh.triangles.len()).collect();
        let textured = file_look
            .as_ref()
            .and_then(|l| l.textures.as_ref())
            .map(|t| textured_draw(&order, &mesh.triangles, &colours, t, &vec![FILE_SHEEN; t.images.len()]));
        FaceView {
            rig,
            triangles: mesh.triangles.clone(),
            culled: 0,
            colours,
            file_look,
            textured,
            unrigged_targets: targets,
            folds: None,
            forehead: None,
            teeth: TeethLight::default(),
            camera,
            head_camera: camera,
            groups,
        }
    }

    /// The same face rigged by another map (the feature-point editor's Apply): a blendshape rig
    /// stays one, its shapes fitted at the new points; any other face becomes a FAP rig.
    pub fn rigged_again(&self, mesh: &ObjMesh, map: &FeaturePointMap) -> Result<FaceView, FaceError> {
        let targets = self.rig.blend().map_or(&self.unrigged_targets, |b| &b.targets);
        if targets.is_empty() {
            return FaceView::with_rig(mesh, map, FaceRig::new(mesh, map)?, self.file_look.clone());
        }
        let blend = crate::face::BlendRig::new(mesh, targets.clone(), Some(map))?;
        FaceView::of_blendshapes(mesh, blend, self.file_look.clone())
    }

    /// The triangles, and how many of the first ones face outwards (drawn one-sided).
    pub fn triangles(&self) -> (&[[u32; 3]], usize) {
        (&self.triangles, self.culled)
    }

    /// The mesh's groups over [`Self::triangles`]' order: names and triangle ranges.
    pub fn groups(&self) -> &[(String, std::ops::Range<usize>)] {
        &self.groups
    }

    /// Per-vertex colours (linear RGB, then the surface's sheen in the fourth channel).
    pub fn colours(&self) -> &[[f32; 4]] {
        &self.colours
    }

    /// Deforms the face by `frame` (CPU) and records its draw seen by `camera` into `encoder`;
    /// the image stays in the renderer for the editor's viewport.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        renderer: &mut FaceRenderer,
        camera: &Camera,
        frame: &FapFrame,
    ) {
        let d = self.deformed(frame);
        renderer.encode(device, queue, encoder, camera, &self.surface(&d));
    }

    /// The vertices deformed by `frame`, their normals and their colours with the skin's
    /// creases shaded, for drawing: a textured face's split vertices each take their mesh
    /// vertex's.
    fn deformed(&self, frame: &FapFrame) -> Deformed {
        let mut positions = Vec::new();
        self.rig.deform(frame, &mut positions);
        let mut normals = self.rig.normals(&positions);
        self.teeth.face_out(&mut normals, &positions);
        let mut shade = self.folds.as_ref().map(|f| f.shade(&positions));
        if let Some(shade) = &mut shade {
            self.teeth.shade(&positions, shade);
        }
        let creased = |colours: &[[f32; 4]], source: &dyn Fn(usize) -> usize| -> Vec<[f32; 4]> {
            let Some(shade) = &shade else { return colours.to_vec() };
            colours
                .iter()
                .enumerate()
                .map(|(k, c)| {
                    let s = shade.get(source(k)).copied().unwrap_or(1.0);
                    // Shaded skin and teeth shine less too: less light reaches them.
                    [c[0] * s, c[1] * s, c[2] * s, c[3] * s]
                })
                .collect()
        };
        let furrows = self.forehead.as_ref().map_or_else(Vec::new, |f| f.at(frame));
        match &self.textured {
            Some(t) => Deformed {
                colours: creased(&t.colours, &|k| t.source[k] as usize),
                positions: t.source.iter().map(|&v| positions[v as usize]).collect(),
                normals: t.source.iter().map(|&v| normals[v as usize]).collect(),
                furrows: if furrows.is_empty() {
                    furrows
                } else {
                    t.source.iter().map(|&v| furrows[v as usize]).collect()
                },
            },
            None => Deformed { colours: creased(&self.colours, &|k| k), positions, normals, furrows },
        }
    }

    /// What the renderer draws, over [`Self::deformed`]'s vertices.
    fn surface<'a>(&'a self, d: &'a Deformed) -> Surface<'a> {
        let (positions, normals, colours) = (&d.positions[..], &d.normals[..], &d.colours[..]);
        match &self.textured {
            Some(t) => Surface {
                triangles: &t.triangles,
                culled: self.culled,
                positions,
                normals,
                colours,
                uvs: &t.uvs,
                furrows: &d.furrows,
                batches: &t.batches,
                images: Some((t.textures.id, &t.textures.images)),
            },
            None => Surface {
                furrows: &d.furrows,
                ..Surface::plain(&self.triangles, self.culled, positions, normals, colours)
            },
        }
    }

    /// Deforms the face by `frame` (CPU) and draws it with its framing camera.
    pub fn render(
        &self,
        gpu: &GpuContext,
        renderer: &mut FaceRenderer,
        frame: &FapFrame,
    ) -> Result<image::RgbaImage, RenderError> {
        self.render_with_camera(gpu, renderer, frame, &self.camera)
    }

    /// Deforms the face by `frame` (CPU) and draws it seen by `camera`.
    pub fn render_with_camera(
        &self,
        gpu: &GpuContext,
        renderer: &mut FaceRenderer,
        frame: &FapFrame,
        camera: &Camera,
    ) -> Result<image::RgbaImage, RenderError> {
        let d = self.deformed(frame);
        renderer.render(gpu, camera, &self.surface(&d))
    }
}

/// A face file opened: the mesh, the feature-point map that rigs it (given, found beside it,
/// or found from a blendshape rig's shapes), the view, and what the user should know.
pub struct OpenedFace {
    /// The neutral mesh.
    pub mesh: ObjMesh,
    /// Its feature points.
    pub map: FeaturePointMap,
    /// Ready to draw.
    pub view: FaceView,
    /// How it was rigged, and what of the file is not used.
    pub notes: Vec<String>,
}

impl FaceView {
    /// Opens a face: a mesh with `map` (or `HEAD.fp.json` beside it) as an MPEG-4 FAP rig; a
    /// glTF with morph targets as a blendshape rig whose feature points the map gives, or with
    /// no map its ARKit-named shapes.
    pub fn open(path: &std::path::Path, map: Option<&std::path::Path>) -> Result<OpenedFace, String> {
        let is_gltf = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"));
        let beside = path.with_extension("fp.json");
        let map_path = map.map(std::path::Path::to_path_buf).or_else(|| beside.exists().then_some(beside));
        let (mesh, targets, look, mut notes) = if is_gltf {
            let scene = crate::face::read_gltf_scene(path).map_err(|e| e.to_string())?;
            (scene.mesh, scene.targets, scene.look, scene.notices)
        } else {
            let scene = crate::face::read_obj_scene(path)?;
            (scene.mesh, Vec::new(), scene.look, scene.notes)
        };
        if mesh.positions.is_empty() || mesh.triangles.is_empty() {
            return Err(format!("{}: the mesh has no triangles", path.display()));
        }
        let map = match &map_path {
            Some(m) => {
                let text = crate::files::read_text(m).map_err(|e| e.to_string())?;
                let map = FeaturePointMap::parse(&text).map_err(|e| format!("{}: {e}", m.display()))?;
                let (map, refound) = map.fitted_to(&mesh).map_err(|e| format!("{}: {e}", m.display()))?;
                notes.extend(refound);
                Some((m.clone(), map))
            }
            None => None,
        };
        match map {
            // A mesh without shapes of its own: DynaFeX's FAP rig moves its vertices.
            Some((m, map)) if targets.is_empty() => {
                let view = FaceRig::new(&mesh, &map)
                    .and_then(|rig| FaceView::with_rig(&mesh, &map, rig, look))
                    .map_err(|e| format!("{}: {e}", m.display()))?;
                notes.insert(0, format!("rigged by the feature-point map {}", m.display()));
                Ok(OpenedFace { mesh, map, view, notes })
            }
            None if targets.is_empty() => Err(format!(
                "{}: no feature-point map (give --map, or put {} beside it) and no morph targets to drive",
                path.display(),
                path.with_extension("fp.json").display()
            )),
            // A blendshape rig: its own shapes carry the frames, at the feature points the map
            // gives (a rig whose shapes are not ARKit's) or its ARKit shapes say.
            map => {
                let count = targets.len();
                let blend = crate::face::BlendRig::new(&mesh, targets, map.as_ref().map(|(_, m)| m))
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                let map = blend.map();
                notes.insert(
                    0,
                    match &map_path {
                        Some(m) => format!("a blendshape rig: {count} shapes, its feature points from {}", m.display()),
                        None => {
                            format!("a blendshape rig: {count} shapes, its feature points found from what they move")
                        }
                    },
                );
                if !blend.missing.is_empty() {
                    notes.push(format!("it lacks {} ARKit shapes: {}", blend.missing.len(), blend.missing.join(", ")));
                }
                let view =
                    FaceView::of_blendshapes(&mesh, blend, look).map_err(|e| format!("{}: {e}", path.display()))?;
                Ok(OpenedFace { mesh, map, view, notes })
            }
        }
    }
}

/// The groups of `mesh` over `triangles` (the mesh's triangles reordered group by group, as
/// [`outward_order`] does): runs of triangles of one group, named after it.
fn groups_in_order(mesh: &ObjMesh, triangles: &[[u32; 3]]) -> Vec<(String, std::ops::Range<usize>)> {
    let mut group_of: std::collections::HashMap<[u32; 3], usize> = std::collections::HashMap::new();
    for (g, group) in mesh.groups.iter().enumerate() {
        for t in &mesh.triangles[group.triangles.clone()] {
            group_of.entry(*t).or_insert(g);
        }
    }
    let mut out: Vec<(String, std::ops::Range<usize>)> = Vec::new();
    let mut last = usize::MAX;
    for (k, t) in triangles.iter().enumerate() {
        let g = group_of.get(t).copied().unwrap_or(usize::MAX);
        match out.last_mut() {
            Some((_, range)) if g == last => range.end = k + 1,
            _ => {
                let name = mesh.groups.get(g).map_or_else(|| "default".to_string(), |gr| gr.name.clone());
                out.push((name, k..k + 1));
            }
        }
        last = g;
    }
    out
}

/// The order to draw the mesh's triangles in (indices into them), those of its consistently
/// outward-facing groups first, and how
/// many those are. A group qualifies when nearly every edge (98%) two of its triangles share runs in
/// opposite directions in them (one winding throughout) and its normals point, on average, away
/// from the mesh's centre; anything else (a mouth cavity seen from inside, a mesh with mixed
/// winding) is drawn from both sides.
fn outward_order(mesh: &ObjMesh) -> (Vec<usize>, usize) {
    let n = mesh.positions.len().max(1) as f32;
    let centre = mesh.positions.iter().fold([0.0f32; 3], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n, a[2] + p[2] / n]);
    let at = |v: u32| mesh.positions.get(v as usize).copied().unwrap_or([0.0; 3]);
    let outward = |tris: &[[u32; 3]]| {
        let mut directed: std::collections::HashMap<(u32, u32), u32> = std::collections::HashMap::new();
        for t in tris {
            for k in 0..3 {
                *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        let (mut shared, mut same_way) = (0usize, 0usize);
        for (&(a, b), &count) in &directed {
            if a < b {
                let back = directed.get(&(b, a)).copied().unwrap_or(0);
                if count + back >= 2 {
                    shared += 1;
                    if count >= 2 || back >= 2 {
                        same_way += 1;
                    }
                }
            }
        }
        let facing: f32 = tris
            .iter()
            .map(|t| {
                let (a, b, c) = (at(t[0]), at(t[1]), at(t[2]));
                let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                let normal =
                    [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
                let away = [
                    (a[0] + b[0] + c[0]) / 3.0 - centre[0],
                    (a[1] + b[1] + c[1]) / 3.0 - centre[1],
                    (a[2] + b[2] + c[2]) / 3.0 - centre[2],
                ];
                normal[0] * away[0] + normal[1] * away[1] + normal[2] * away[2]
            })
            .sum();
        shared > 0 && same_way * 50 <= shared && facing > 0.0
    };
    let (mut first, mut rest) = (Vec::new(), Vec::new());
    for g in &mesh.groups {
        let range = g.triangles.clone();
        if outward(&mesh.triangles[range.clone()]) { first.extend(range) } else { rest.extend(range) }
    }
    if first.len() + rest.len() != mesh.triangles.len() {
        // Groups that do not cover the mesh: all of it from both sides.
        return ((0..mesh.triangles.len()).collect(), 0);
    }
    let culled = first.len();
    first.extend(rest);
    (first, culled)
}

#[cfg(test)]
mod tests;
