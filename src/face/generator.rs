//! The built-in head, made by code: a signed-distance model of an adult head (cranium, face,
//! jaw, chin, cheeks, brow ridge, nose, lips, ears, neck, a mouth cavity behind a lip slit, eye
//! sockets behind almond-shaped lid openings), turned into a mesh by surface nets at a chosen
//! cell size, plus separate eyeballs, upper and lower teeth, a tongue and brows (hair strips
//! lying on the skin, groups `brow_l`/`brow_r`, moved with the skin under them). Every feature point is
//! placed from the model's own landmarks, so the map is known by construction and the neutral
//! face keeps MPEG-4's rules: gaze along +z, lids tangent to the iris (the lid gap is the iris
//! diameter), lips in contact (the slit is closed to 0.1 mm after meshing), teeth touching at
//! the bite line. `dynafex make-head` writes the OBJ and its `.fp.json`; the results are
//! committed under `assets/faces/dynafex/`.
//!
//! Units: the model is laid out in millimetres and written in decimetres (as the MakeHuman head
//! is), +y up, the face looking along +z, the face's left at +x.

use super::feature_map::FeaturePointMap;
use super::obj::{ObjGroup, ObjMesh};
use crate::mpeg4::FeaturePointId;
use glam::Vec3;
use std::collections::BTreeMap;

/// How fine the built-in head is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeadDensity {
    /// About 10,000 vertices: the everyday head.
    Standard,
    /// About 100,000 vertices: for close-ups and scale tests.
    High,
}

impl HeadDensity {
    /// Skin cell size in millimetres.
    fn cell_mm(self) -> f32 {
        match self {
            HeadDensity::Standard => 4.4,
            HeadDensity::High => 1.5,
        }
    }

    /// Eyeball rings and segments.
    fn eye_resolution(self) -> (usize, usize) {
        match self {
            HeadDensity::Standard => (16, 24),
            HeadDensity::High => (40, 64),
        }
    }

    /// Brow strip samples along and across.
    fn brow_resolution(self) -> (usize, usize) {
        match self {
            HeadDensity::Standard => (16, 4),
            HeadDensity::High => (48, 8),
        }
    }

    /// Cell size of the teeth in millimetres.
    fn teeth_cell_mm(self) -> f32 {
        match self {
            HeadDensity::Standard => 2.0,
            HeadDensity::High => 1.0,
        }
    }

    /// The file stem used for this density under `assets/faces/dynafex/`.
    pub fn file_stem(self) -> &'static str {
        match self {
            HeadDensity::Standard => "dynafex_head",
            HeadDensity::High => "dynafex_head_100k",
        }
    }
}

/// Approximate distance to an axis-aligned ellipsoid (exact on spheres, good near the surface).
fn ellipsoid(p: Vec3, c: impl Into<Vec3>, r: impl Into<Vec3>) -> f32 {
    let (c, r) = (c.into(), r.into());
    let q = (p - c) / r;
    let k0 = q.length();
    let k1 = (q / r).length();
    if k1 < 1e-9 { -r.min_element() } else { k0 * (k0 - 1.0) / k1 }
}

fn sphere(p: Vec3, c: Vec3, r: f32) -> f32 {
    (p - c).length() - r
}

fn capsule(p: Vec3, a: impl Into<Vec3>, b: impl Into<Vec3>, r: f32) -> f32 {
    let (a, b) = (a.into(), b.into());
    let (pa, ba) = (p - a, b - a);
    let h = (pa.dot(ba) / ba.dot(ba)).clamp(0.0, 1.0);
    (pa - ba * h).length() - r
}

/// Smooth union (polynomial smooth minimum) with blend radius `k`.
fn smin(a: f32, b: f32, k: f32) -> f32 {
    let h = (0.5 + 0.5 * (b - a) / k).clamp(0.0, 1.0);
    b + (a - b) * h - k * h * (1.0 - h)
}

/// Smooth subtraction of `b` from `a`.
fn smax(a: f32, b: f32, k: f32) -> f32 {
    -smin(-a, -b, k)
}

/// The head's landmarks in millimetres (the face's left at +x).
mod layout {
    /// Eyeball centre (left eye; the right mirrors it).
    pub const EYE: [f32; 3] = [32.0, 0.0, 57.0];
    /// Eyeball radius.
    pub const EYE_R: f32 = 12.0;
    /// Socket radius (the eyeball's room).
    pub const SOCKET_R: f32 = 13.0;
    /// The thinnest lid shell (outer radius minus the socket's), where the cells allow it.
    pub const LID_MIN_THICKNESS: f32 = 3.0;
    /// Half the lid opening's width.
    pub const APERTURE_HALF_W: f32 = 15.0;
    /// Half the lid gap at the pupil: the iris radius (lids tangent to the iris).
    pub const IRIS_R: f32 = 5.5;
    /// Height of the lip line (the slit between the lips).
    pub const LIP_Y: f32 = -62.0;
    /// Half the mouth's width at the slit.
    pub const MOUTH_HALF_W: f32 = 25.0;
    /// Centre and radii of the mouth's cavity.
    pub const CAVITY_C: [f32; 3] = [0.0, LIP_Y, 55.0];
    /// Radii of the mouth's cavity.
    pub const CAVITY_R: [f32; 3] = [23.0, 9.0, 22.0];
    /// Height of the bite line, where the teeth touch.
    pub const BITE_Y: f32 = -63.0;
    /// Bottom of the neck.
    pub const NECK_BOTTOM_Y: f32 = -150.0;
}

/// Centre height of the lid opening at `u` (outward from the eye's centre, mm): the outer corner
/// sits a little higher than the inner one.
fn aperture_centre_y(u: f32) -> f32 {
    0.07 * u
}

/// Half the lid gap at `u`.
fn aperture_half_height(u: f32) -> f32 {
    let t = (1.0 - (u / layout::APERTURE_HALF_W).powi(2)).max(0.0);
    layout::IRIS_R * t.powf(0.75)
}

/// What of the skin's shape depends on the cell size: the slit must be a little thicker than a
/// cell to come out open, and the lid shell at least a cell thick to come out whole.
#[derive(Clone, Copy)]
struct Shape {
    slit_half_mm: f32,
    lid_r_mm: f32,
}

impl Shape {
    fn for_cell(h: f32) -> Shape {
        Shape { slit_half_mm: 0.6 * h, lid_r_mm: layout::SOCKET_R + layout::LID_MIN_THICKNESS.max(h) }
    }
}

/// Signed distance to the skin (negative inside the flesh), in millimetres.
fn skin_sdf(p: Vec3, shape: Shape) -> f32 {
    use layout::*;
    let [x, y, z] = p.to_array();
    let ax = x.abs();
    let q = Vec3::new(ax, y, z);
    // Cranium and face.
    let mut d = ellipsoid(q, [0.0, 25.0, -10.0], [75.0, 92.0, 90.0]);
    d = smin(d, ellipsoid(q, [0.0, -30.0, 20.0], [57.0, 70.0, 61.0]), 22.0);
    d = smin(d, ellipsoid(q, [0.0, -62.0, 26.0], [51.0, 36.0, 50.0]), 16.0);
    d = smin(d, ellipsoid(q, [0.0, -84.0, 62.0], [20.0, 14.0, 16.0]), 10.0);
    d = smin(d, ellipsoid(q, [40.0, -16.0, 46.0], [22.0, 18.0, 18.0]), 16.0);
    d = smin(d, capsule(q, [0.0, 13.0, 64.0], [42.0, 13.0, 60.0], 8.0), 12.0);
    // Neck, cut flat at the bottom.
    d = smin(d, capsule(q, [0.0, -55.0, -12.0], [0.0, -200.0, -18.0], 50.0), 24.0);
    d = smax(d, NECK_BOTTOM_Y - y, 4.0);
    // Nose: bridge, tip, wings.
    let nose = smin(
        capsule(q, [0.0, 6.0, 71.0], [0.0, -26.0, 91.0], 5.5).min(ellipsoid(q, [0.0, -30.0, 90.5], [7.5, 7.5, 8.5])),
        ellipsoid(q, [11.5, -36.5, 81.0], [7.0, 5.5, 8.0]),
        3.0,
    );
    d = smin(d, nose, 6.0);
    // Nostrils.
    d = smax(d, -ellipsoid(q, [6.0, -40.5, 87.0], [3.0, 2.2, 4.5]), 1.0);
    // Lips.
    let lips =
        ellipsoid(q, [0.0, -56.5, 77.5], [25.0, 6.0, 7.5]).min(ellipsoid(q, [0.0, -67.5, 75.5], [23.0, 6.5, 7.5]));
    d = smin(d, lips, 4.0);
    // Ears, with a shallow bowl.
    let ear = ellipsoid(q, [73.0, 4.0, -8.0], [9.0, 30.0, 17.0]);
    d = smin(d, ear, 5.0);
    d = smax(d, -ellipsoid(q, [82.0, 0.0, -5.0], [5.0, 13.0, 8.0]), 2.0);
    // Lid shells over the eyes, the sockets inside them and the almond openings in front.
    let e = Vec3::from(EYE);
    d = smin(d, sphere(q, e, shape.lid_r_mm), 8.0);
    d = smax(d, -sphere(q, e, SOCKET_R), 1.0);
    let u = ax - e[0];
    let opening = (y - aperture_centre_y(u)).abs() - aperture_half_height(u);
    let opening = opening.max(u.abs() - APERTURE_HALF_W).max(e[2] - z);
    // Rounded margins: a sharp edge would come out of the cells as a staircase.
    d = smax(d, -opening, 1.2);
    // The mouth: a cavity behind the lips and the slit between them.
    d = smax(d, -ellipsoid(q, CAVITY_C, CAVITY_R), 3.0);
    d = d.max(-slit_sdf(p, shape.slit_half_mm));
    d
}

/// Signed distance to the slit between the lips: a slab about the lip line, as wide as the
/// mouth, from the cavity to the front.
fn slit_sdf(p: Vec3, half_mm: f32) -> f32 {
    let [x, y, z] = p.to_array();
    let across = ((x / layout::MOUTH_HALF_W).powi(2) + ((z - 76.0) / 46.0).powi(2)).sqrt() - 1.0;
    ((y - layout::LIP_Y).abs() - half_mm).max(across * layout::MOUTH_HALF_W)
}

/// `p` moved onto the skin along the distance field's gradient.
fn project_to_skin(p: Vec3, shape: Shape) -> Vec3 {
    let f = |q: Vec3| skin_sdf(q, shape);
    let mut p = p;
    for _ in 0..20 {
        let d = f(p);
        let g = gradient(&f, p, 0.05);
        let g2 = g.dot(g).max(1e-9);
        p -= d / g2 * g;
    }
    p
}

/// Brow centre line of the left brow at `s` in 0..1 (inner corner to outer corner): x and y in
/// millimetres, through the inner corner (15, 17), the top (31, 22) and the outer corner (48, 17),
/// clear of the upper lid (the skin within 0.3 ES0 of the pupil), which blinks move.
fn brow_line(s: f32) -> (f32, f32) {
    let x = 15.0 + 33.0 * s;
    let t = (x - 31.0) / if x < 31.0 { 16.0 } else { 17.0 };
    (x, 22.0 - 5.0 * t * t)
}

/// A brow: a strip of hair lying 0.6 mm over the skin along [`brow_line`], thickest at the inner
/// end and tapering outwards, mirrored for the right brow (`side` -1).
fn brow_strip(side: f32, along: usize, across: usize, shape: Shape) -> Mesh {
    let mut mesh = Mesh::default();
    let f = |q: Vec3| skin_sdf(q, shape);
    for i in 0..along {
        let s = i as f32 / (along - 1) as f32;
        let (x, y) = brow_line(s);
        let half = 3.6 * (1.0 - 0.75 * s * s) + 0.4;
        for j in 0..across {
            let v = 1.0 - 2.0 * j as f32 / (across - 1) as f32;
            let p = project_to_skin(Vec3::new(x * side, y + v * half, 100.0), shape);
            let g = gradient(&f, p, 0.05);
            let n = 1.0 / g.length().max(1e-9);
            mesh.positions.push(p + 0.6 * g * n);
        }
    }
    for i in 0..along - 1 {
        for j in 0..across - 1 {
            let at = |i: usize, j: usize| (i * across + j) as u32;
            let quad = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
            let (a, b, c) =
                (mesh.positions[quad[0] as usize], mesh.positions[quad[1] as usize], mesh.positions[quad[2] as usize]);
            let mut tris = [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]];
            if (b - a).cross(c - a).z < 0.0 {
                for t in &mut tris {
                    t.swap(1, 2);
                }
            }
            mesh.triangles.extend(tris);
        }
    }
    mesh
}

/// A triangle mesh in progress.
#[derive(Default)]
struct Mesh {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

/// Central-difference gradient of `f`.
fn gradient(f: &dyn Fn(Vec3) -> f32, p: Vec3, h: f32) -> Vec3 {
    let d = |k: usize| {
        let (mut a, mut b) = (p, p);
        a[k] += h;
        b[k] -= h;
        (f(a) - f(b)) / (2.0 * h)
    };
    Vec3::new(d(0), d(1), d(2))
}

/// Surface nets: one vertex per grid cell the surface crosses (the mean of its edge crossings,
/// then pulled onto the surface along the gradient), one quad per crossed grid edge, oriented
/// so that normals point out of the solid. The grid's y planes are offset by `y_phase` cells.
fn surface_nets(f: &dyn Fn(Vec3) -> f32, lo: impl Into<Vec3>, hi: impl Into<Vec3>, h: f32) -> Mesh {
    let (lo, hi) = (lo.into(), hi.into());
    let n = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / h).ceil() as usize + 1);
    let at = |i: usize, j: usize, k: usize| (k * n[1] + j) * n[0] + i;
    let point =
        |i: usize, j: usize, k: usize| Vec3::new(lo[0] + i as f32 * h, lo[1] + j as f32 * h, lo[2] + k as f32 * h);
    let mut values = vec![0f32; n[0] * n[1] * n[2]];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                values[at(i, j, k)] = f(point(i, j, k));
            }
        }
    }
    let cells = [n[0] - 1, n[1] - 1, n[2] - 1];
    let cell_at = |i: usize, j: usize, k: usize| (k * cells[1] + j) * cells[0] + i;
    let mut cell_vertex = vec![u32::MAX; cells[0] * cells[1] * cells[2]];
    let mut mesh = Mesh::default();
    const CORNERS: [[usize; 3]; 8] =
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1], [1, 1, 1]];
    const EDGES: [[usize; 2]; 12] =
        [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]];
    for k in 0..cells[2] {
        for j in 0..cells[1] {
            for i in 0..cells[0] {
                let v: Vec<f32> = CORNERS.iter().map(|c| values[at(i + c[0], j + c[1], k + c[2])]).collect();
                let inside = v.iter().filter(|x| **x < 0.0).count();
                if inside == 0 || inside == 8 {
                    continue;
                }
                let (mut sum, mut count) = (Vec3::ZERO, 0.0f32);
                for [a, b] in EDGES {
                    if (v[a] < 0.0) != (v[b] < 0.0) {
                        let t = v[a] / (v[a] - v[b]);
                        let (pa, pb) = (point(i + CORNERS[a][0], j + CORNERS[a][1], k + CORNERS[a][2]), {
                            let c = CORNERS[b];
                            point(i + c[0], j + c[1], k + c[2])
                        });
                        sum += pa + t * (pb - pa);
                        count += 1.0;
                    }
                }
                cell_vertex[cell_at(i, j, k)] = mesh.positions.len() as u32;
                mesh.positions.push(sum / count);
            }
        }
    }
    // Quads: each grid edge with a sign change joins the four cells around it.
    let mut quads: Vec<[u32; 4]> = Vec::new();
    for k in 1..cells[2] {
        for j in 1..cells[1] {
            for i in 1..cells[0] {
                let here = values[at(i, j, k)] < 0.0;
                let around = [
                    (values[at(i + 1, j, k)] < 0.0, [[0, 0, 0], [0, -1, 0], [0, -1, -1], [0, 0, -1]]),
                    (values[at(i, j + 1, k)] < 0.0, [[0, 0, 0], [0, 0, -1], [-1, 0, -1], [-1, 0, 0]]),
                    (values[at(i, j, k + 1)] < 0.0, [[0, 0, 0], [-1, 0, 0], [-1, -1, 0], [0, -1, 0]]),
                ];
                for (axis, (there, offsets)) in around.into_iter().enumerate() {
                    if here == there {
                        continue;
                    }
                    let quad = offsets.map(|o: [i32; 3]| {
                        let c = [i as i32 + o[0], j as i32 + o[1], k as i32 + o[2]];
                        cell_vertex[cell_at(c[0] as usize, c[1] as usize, c[2] as usize)]
                    });
                    if quad.contains(&u32::MAX) {
                        continue;
                    }
                    // Inside -> outside along +axis: the quad faces +axis.
                    let mut tris = [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]];
                    let pa = mesh.positions[quad[0] as usize];
                    let normal = (mesh.positions[quad[1] as usize] - pa).cross(mesh.positions[quad[2] as usize] - pa);
                    let facing = if here { normal[axis] } else { -normal[axis] };
                    if facing < 0.0 {
                        for t in &mut tris {
                            t.swap(1, 2);
                        }
                    }
                    mesh.triangles.extend(tris);
                    quads.push(quad);
                }
            }
        }
    }
    // Pull the vertices onto the surface, then even them out: each moves halfway to the mean
    // of its neighbours and back onto the surface (the cells' staircase along sharp features,
    // such as the lid margins, relaxes into smooth lines).
    let project = |p: &mut Vec3| {
        for _ in 0..3 {
            let d = f(*p);
            let g = gradient(f, *p, 0.05 * h);
            let g2 = g.dot(g);
            if g2 < 1e-12 {
                break;
            }
            let step = (d / g2).clamp(-0.5 * h, 0.5 * h);
            *p -= step * g;
        }
    };
    mesh.positions.iter_mut().for_each(project);
    // Neighbours along the quads' sides (not their diagonals, which would break the mirror
    // symmetry), each once.
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); mesh.positions.len()];
    for q in &quads {
        for k in 0..4 {
            let (a, b) = (q[k], q[(k + 1) % 4]);
            neighbours[a as usize].push(b);
            neighbours[b as usize].push(a);
        }
    }
    for ns in &mut neighbours {
        ns.sort_unstable();
        ns.dedup();
    }
    for _ in 0..RELAX_ROUNDS {
        let before = mesh.positions.clone();
        for (p, ns) in mesh.positions.iter_mut().zip(&neighbours) {
            if ns.is_empty() {
                continue;
            }
            let mut mean = Vec3::ZERO;
            for n in ns {
                mean += before[*n as usize] / ns.len() as f32;
            }
            *p += 0.5 * (mean - *p);
            project(p);
        }
    }
    // Every triangle faces out of the solid, checked against the field's gradient where the
    // triangle now lies (a quad's cell-average corners can misjudge a thin feature).
    for t in &mut mesh.triangles {
        let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
        let centroid = (a + b + c) / 3.0;
        if (b - a).cross(c - a).dot(gradient(f, centroid, 0.05 * h)) < 0.0 {
            t.swap(1, 2);
        }
    }
    mesh
}

/// Rounds of relaxing the vertices over the surface after meshing.
const RELAX_ROUNDS: usize = 3;

/// A UV sphere (ellipsoid) about `c` with radii `r`, poles along +z/-z; vertex 0 is the front pole.
fn uv_ellipsoid(c: impl Into<Vec3>, r: impl Into<Vec3>, rings: usize, segments: usize) -> Mesh {
    let (c, r) = (c.into(), r.into());
    let mut mesh = Mesh::default();
    mesh.positions.push(Vec3::new(c[0], c[1], c[2] + r[2]));
    for ring in 1..rings {
        let theta = std::f32::consts::PI * ring as f32 / rings as f32;
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            mesh.positions.push(Vec3::new(
                c[0] + r[0] * theta.sin() * phi.cos(),
                c[1] + r[1] * theta.sin() * phi.sin(),
                c[2] + r[2] * theta.cos(),
            ));
        }
    }
    mesh.positions.push(Vec3::new(c[0], c[1], c[2] - r[2]));
    let back = (mesh.positions.len() - 1) as u32;
    let at = |ring: usize, s: usize| (1 + (ring - 1) * segments + s % segments) as u32;
    for s in 0..segments {
        mesh.triangles.push([0, at(1, s), at(1, s + 1)]);
        mesh.triangles.push([back, at(rings - 1, s + 1), at(rings - 1, s)]);
        for ring in 1..rings - 1 {
            let (a, b, c2, d) = (at(ring, s), at(ring + 1, s), at(ring + 1, s + 1), at(ring, s + 1));
            mesh.triangles.push([a, b, c2]);
            mesh.triangles.push([a, c2, d]);
        }
    }
    mesh
}

/// Signed distance to one row of teeth: a rounded band along the dental arch (a parabola in
/// x-z, front at z = 72), `top`..`bottom` high, with a shallow notch between teeth.
fn teeth_sdf(p: Vec3, upper: bool) -> f32 {
    let [x, y, z] = p.to_array();
    let arch = |t: f32| [21.0 * t, 72.0 - 23.0 * t * t];
    // Nearest point of the arch, by a coarse search refined once.
    let mut best = (f32::INFINITY, 0.0f32);
    for s in 0..=40 {
        let t = -1.0 + s as f32 / 20.0;
        let a = arch(t);
        let d = (x - a[0]).hypot(z - a[1]);
        if d < best.0 {
            best = (d, t);
        }
    }
    for s in -10..=10 {
        let t = (best.1 + s as f32 * 0.005).clamp(-1.0, 1.0);
        let a = arch(t);
        let d = (x - a[0]).hypot(z - a[1]);
        if d < best.0 {
            best = (d, t);
        }
    }
    let (radial, t) = best;
    let (top, bottom) =
        if upper { (layout::BITE_Y + 10.0, layout::BITE_Y) } else { (layout::BITE_Y, layout::BITE_Y - 9.0) };
    let thickness = if upper { 2.6 } else { 2.3 };
    // The biting edge scalloped between teeth (about 7 mm apart at the front).
    let tooth = (t * 6.5 * std::f32::consts::PI).cos().abs();
    let notch = 0.6 * (1.0 - tooth.powf(0.3));
    let (top, bottom) = if upper { (top, bottom + notch) } else { (top - notch, bottom) };
    let mid = 0.5 * (top + bottom);
    let qx = radial - thickness;
    let qy = (y - mid).abs() - 0.5 * (top - bottom);
    let rounding = 0.8;
    let (ox, oy) = ((qx + rounding).max(0.0), (qy + rounding).max(0.0));
    ox.hypot(oy) + (qx + rounding).max(qy + rounding).min(0.0) - rounding
}

/// Appends `part` to `mesh` as group `name`; returns the offset of its first vertex.
fn append(out: &mut ObjMesh, part: Mesh, name: &str) -> u32 {
    let offset = out.positions.len() as u32;
    let first = out.triangles.len();
    out.positions.extend(part.positions.iter().map(|p| p.to_array()));
    out.triangles.extend(part.triangles.into_iter().map(|t| t.map(|v| v + offset)));
    out.groups.push(ObjGroup { name: name.to_string(), material: None, triangles: first..out.triangles.len() });
    offset
}

/// The built-in head: mesh (in decimetres) and its feature-point map.
pub fn generate_head(density: HeadDensity) -> (ObjMesh, FeaturePointMap) {
    use layout::*;
    let h = density.cell_mm();
    // Cells straddle the lip line, so the slit (a little more than a cell thick) leaves the
    // grid points either side of it outside the flesh and the two lips come out apart.
    let shape = Shape::for_cell(h);
    let slit_half = shape.slit_half_mm;
    let skin = move |p: Vec3| skin_sdf(p, shape);
    // Cells are centred on x = 0 too, so the mesh is symmetric and has vertices on the midline.
    let lo_y = LIP_Y - h * (((LIP_Y - NECK_BOTTOM_Y + 4.0) / h).ceil() + 0.5);
    let lo_x = -h * ((95.0 / h).ceil() + 0.5);
    let mut skin_mesh = surface_nets(&skin, [lo_x, lo_y, -112.0], [-lo_x, 125.0, 112.0], h);
    // Close the slit: its faces move to 0.05 mm either side of the lip line.
    let mut slit = Vec::new();
    for (v, p) in skin_mesh.positions.iter_mut().enumerate() {
        let off = p[1] - LIP_Y;
        if off.abs() <= slit_half * 1.05 && slit_sdf(Vec3::new(p[0], LIP_Y, p[2]), slit_half) < 0.5 * h {
            p[1] = LIP_Y + off.signum() * 0.05;
            slit.push(v as u32);
        }
    }
    // The mouth's cavity wall is a group of its own, so it is drawn as the dark inside of the
    // mouth (the lips' inner faces stay lips).
    let (cavity, skin_only): (Vec<[u32; 3]>, Vec<[u32; 3]>) = skin_mesh.triangles.iter().partition(|t| {
        let c = [0, 1, 2].map(|k| t.iter().map(|v| skin_mesh.positions[*v as usize][k]).sum::<f32>() / 3.0);
        ellipsoid(Vec3::new(c[0].abs(), c[1], c[2]), CAVITY_C, CAVITY_R) < 0.5 * h
    });
    let mut mesh = ObjMesh::default();
    let cavity_mesh = Mesh { positions: Vec::new(), triangles: cavity };
    append(&mut mesh, Mesh { positions: skin_mesh.positions, triangles: skin_only }, "head");
    let first = mesh.triangles.len();
    mesh.triangles.extend(cavity_mesh.triangles);
    mesh.groups.push(ObjGroup { name: "mouth_cavity".into(), material: None, triangles: first..mesh.triangles.len() });
    let (rings, segments) = density.eye_resolution();
    let mut eye_fronts = [0u32; 2];
    for (k, (side, name)) in [(1.0f32, "eye_l"), (-1.0, "eye_r")].into_iter().enumerate() {
        let c = [EYE[0] * side, EYE[1], EYE[2]];
        eye_fronts[k] = append(&mut mesh, uv_ellipsoid(c, [EYE_R; 3], rings, segments), name);
    }
    let th = density.teeth_cell_mm();
    for (upper, name) in [(true, "teeth_upper"), (false, "teeth_lower")] {
        let (lo, hi) = if upper {
            ([-30.0, BITE_Y - 2.0, 40.0], [30.0, BITE_Y + 12.0, 80.0])
        } else {
            ([-30.0, BITE_Y - 11.0, 40.0], [30.0, BITE_Y + 2.0, 80.0])
        };
        let part = surface_nets(&move |p| teeth_sdf(p, upper), lo, hi, th);
        append(&mut mesh, part, name);
    }
    let (tr, ts) = (rings.max(12) * 2 / 3, segments * 2 / 3);
    let tongue_first = append(&mut mesh, uv_ellipsoid([0.0, -68.5, 53.0], [16.0, 4.0, 17.0], tr, ts), "tongue");
    let (along, across) = density.brow_resolution();
    append(&mut mesh, brow_strip(1.0, along, across, shape), "brow_l");
    append(&mut mesh, brow_strip(-1.0, along, across, shape), "brow_r");
    // Two points inside the head, each a lone vertex: the top of the spine (7.1) and the hair
    // thickness over the top of the skull (11.5; this head is bald, so it sits just above).
    let spine = mesh.positions.len() as u32;
    mesh.positions.push([0.0, -58.0, -18.0]);
    let hair = mesh.positions.len() as u32;
    mesh.positions.push([0.0, 0.0, 0.0]);

    let map = place_feature_points(&mut mesh, &slit, eye_fronts, tongue_first, spine, hair, shape);
    for p in &mut mesh.positions {
        *p = p.map(|v| v * 0.01);
    }
    mesh.triangle_texcoords = vec![[None; 3]; mesh.triangles.len()];
    (mesh, map)
}

/// The feature points of the generated head, from its landmarks.
fn place_feature_points(
    mesh: &mut ObjMesh,
    slit: &[u32],
    eye_fronts: [u32; 2],
    tongue_first: u32,
    spine: u32,
    hair: u32,
    shape: Shape,
) -> FeaturePointMap {
    use layout::*;
    let group_range = |name: &str| {
        let vs = mesh.group_vertices(name);
        (vs.first().copied().unwrap_or(0), vs.last().copied().unwrap_or(0))
    };
    let skin_range = group_range("head");
    let teeth_upper = group_range("teeth_upper");
    let teeth_lower = group_range("teeth_lower");
    let tongue_range = group_range("tongue");
    let positions = mesh.positions.clone();
    let nearest = |range: (u32, u32), target: [f32; 3]| -> u32 {
        let target = Vec3::from(target);
        (range.0..=range.1)
            .min_by(|a, b| {
                let from = |v: u32| (Vec3::from(positions[v as usize]) - target).length();
                from(*a).total_cmp(&from(*b))
            })
            .unwrap_or(range.0)
    };
    // Skin points: the model's landmark pulled onto the skin surface, then the nearest vertex.
    let on_skin = |target: [f32; 3]| nearest(skin_range, project_to_skin(target.into(), shape).to_array());
    // The vertices of the closed slit (the skin comes first, so its numbers stand): the inner
    // lip contour is its front edge.
    let inner_lip = |upper: bool, x: f32| -> u32 {
        slit.iter()
            .copied()
            .filter(|v| (positions[*v as usize][1] > LIP_Y) == upper)
            .min_by(|a, b| {
                let score = |v: u32| {
                    let p = positions[v as usize];
                    (p[0] - x).abs() * 4.0 - p[2]
                };
                score(*a).total_cmp(&score(*b))
            })
            .unwrap_or(skin_range.0)
    };
    let corner = |side: f32| -> u32 {
        slit.iter()
            .copied()
            .max_by(|a, b| (positions[*a as usize][0] * side).total_cmp(&(positions[*b as usize][0] * side)))
            .unwrap_or(skin_range.0)
    };
    let mut points: BTreeMap<FeaturePointId, u32> = BTreeMap::new();
    let mut put = |g: u8, i: u8, v: u32| {
        points.insert(FeaturePointId { group: g, index: i }, v);
    };
    let corner_l = corner(1.0);
    let corner_x = positions[corner_l as usize][0];
    // Group 2: chin, inner lips, jaw.
    put(2, 1, on_skin([0.0, -102.0, 60.0]));
    put(2, 2, inner_lip(true, 0.0));
    put(2, 3, inner_lip(false, 0.0));
    put(2, 4, corner_l);
    put(2, 5, corner(-1.0));
    put(2, 6, inner_lip(true, 0.5 * corner_x));
    put(2, 7, inner_lip(true, -0.5 * corner_x));
    put(2, 8, inner_lip(false, 0.5 * corner_x));
    put(2, 9, inner_lip(false, -0.5 * corner_x));
    put(2, 10, on_skin([0.0, -86.0, 90.0]));
    put(2, 11, on_skin([17.0, -90.0, 78.0]));
    put(2, 12, on_skin([-17.0, -90.0, 78.0]));
    put(2, 13, on_skin([56.0, -70.0, 0.0]));
    put(2, 14, on_skin([-56.0, -70.0, 0.0]));
    // Group 3: eyes. Lid margins lie where the lid shell meets the opening.
    for (side, [upper_inner, lower_inner, pupil, outer, lower_outer, inner, upper_outer]) in
        [(1.0f32, [1u8, 3, 5, 7, 9, 11, 13]), (-1.0, [2, 4, 6, 12, 10, 8, 14])]
    {
        let ex = EYE[0] * side;
        let margin = |u: f32, up: bool| {
            let y = aperture_centre_y(u) + if up { 1.0 } else { -1.0 } * aperture_half_height(u);
            let r = shape.lid_r_mm;
            let z = EYE[2] + (r * r - u * u - y * y).max(0.0).sqrt();
            on_skin([ex + u * side, y, z - 1.0])
        };
        put(3, upper_inner, margin(0.0, true));
        put(3, lower_inner, margin(0.0, false));
        put(3, pupil, eye_fronts[usize::from(side < 0.0)]);
        let w = APERTURE_HALF_W;
        put(3, outer, margin(w * 0.97, true));
        put(3, inner, margin(-w * 0.97, true));
        put(3, lower_outer, margin(0.5 * w, false));
        put(3, upper_outer, margin(0.5 * w, true));
    }
    // Group 4: brows (on the brow ridge).
    for (side, [inner, top, outer]) in [(1.0f32, [1u8, 3, 5]), (-1.0, [2, 4, 6])] {
        for (id, s) in [(inner, 0.0), (top, 16.0 / 33.0), (outer, 1.0)] {
            let (x, y) = brow_line(s);
            put(4, id, on_skin([x * side, y, 100.0]));
        }
    }
    // Group 5: cheeks.
    put(5, 1, on_skin([38.0, -36.0, 80.0]));
    put(5, 2, on_skin([-38.0, -36.0, 80.0]));
    put(5, 3, on_skin([47.0, -14.0, 75.0]));
    put(5, 4, on_skin([-47.0, -14.0, 75.0]));
    // Group 6: tongue.
    let tongue_vs: Vec<u32> = (tongue_range.0..=tongue_range.1).collect();
    let extreme = |key: &dyn Fn([f32; 3]) -> f32| {
        tongue_vs.iter().copied().max_by(|a, b| key(positions[*a as usize]).total_cmp(&key(positions[*b as usize])))
    };
    put(6, 1, tongue_first);
    put(6, 2, extreme(&|p| p[1] - 0.3 * (p[2] - 53.0).abs() - 0.3 * p[0].abs()).unwrap_or(tongue_first));
    put(6, 3, extreme(&|p| p[0]).unwrap_or(tongue_first));
    put(6, 4, extreme(&|p| -p[0]).unwrap_or(tongue_first));
    // Group 7: top of the spine.
    put(7, 1, spine);
    // Group 8: outer lip contour (the lips' border with the skin).
    put(8, 1, on_skin([0.0, -50.0, 90.0]));
    put(8, 2, on_skin([0.0, -75.0, 88.0]));
    let corner_p = positions[corner_l as usize];
    put(8, 3, nearest(skin_range, [corner_p[0] + 1.0, LIP_Y, corner_p[2]]));
    put(8, 4, nearest(skin_range, [-corner_p[0] - 1.0, LIP_Y, corner_p[2]]));
    put(8, 5, on_skin([14.0, -51.0, 88.0]));
    put(8, 6, on_skin([-14.0, -51.0, 88.0]));
    put(8, 7, on_skin([13.0, -73.5, 86.0]));
    put(8, 8, on_skin([-13.0, -73.5, 86.0]));
    put(8, 9, on_skin([-6.0, -49.5, 90.0]));
    put(8, 10, on_skin([6.0, -49.5, 90.0]));
    // Group 9: nose and teeth.
    put(9, 1, on_skin([20.0, -36.0, 82.0]));
    put(9, 2, on_skin([-20.0, -36.0, 82.0]));
    put(9, 3, on_skin([0.0, -30.0, 110.0]));
    put(9, 4, on_skin([-8.0, -44.0, 88.0]));
    put(9, 5, on_skin([8.0, -44.0, 88.0]));
    put(9, 6, on_skin([-8.0, 6.0, 80.0]));
    put(9, 7, on_skin([8.0, 6.0, 80.0]));
    put(9, 8, nearest(teeth_upper, [0.0, BITE_Y + 10.0, 76.0]));
    put(9, 9, nearest(teeth_lower, [0.0, BITE_Y - 9.0, 76.0]));
    put(9, 10, nearest(teeth_upper, [0.0, BITE_Y, 76.0]));
    put(9, 11, nearest(teeth_lower, [0.0, BITE_Y, 76.0]));
    put(9, 12, on_skin([0.0, -12.0, 100.0]));
    put(9, 13, on_skin([7.0, -15.0, 95.0]));
    put(9, 14, on_skin([-7.0, -15.0, 95.0]));
    put(9, 15, on_skin([0.0, -44.0, 95.0]));
    // Group 10: ears.
    for (side, [top, back, lobe, lower_contact, upper_contact]) in
        [(1.0f32, [1u8, 3, 5, 7, 9]), (-1.0, [2, 4, 6, 8, 10])]
    {
        put(10, top, on_skin([75.0 * side, 40.0, -8.0]));
        put(10, back, on_skin([78.0 * side, 6.0, -30.0]));
        put(10, lobe, on_skin([76.0 * side, -30.0, -6.0]));
        put(10, lower_contact, on_skin([66.0 * side, -20.0, 2.0]));
        put(10, upper_contact, on_skin([68.0 * side, 28.0, -2.0]));
    }
    // Group 11: hair line and skull.
    put(11, 1, on_skin([0.0, 62.0, 85.0]));
    put(11, 2, on_skin([-44.0, 55.0, 65.0]));
    put(11, 3, on_skin([44.0, 55.0, 65.0]));
    let top = on_skin([0.0, 130.0, -8.0]);
    put(11, 4, top);
    put(11, 6, on_skin([0.0, 22.0, -120.0]));
    let top_p = positions[top as usize];
    mesh.positions[hair as usize] = [top_p[0], top_p[1] + 1.0, top_p[2]];
    put(11, 5, hair);
    FeaturePointMap { points, ..FeaturePointMap::default() }
}

#[cfg(test)]
mod tests;
