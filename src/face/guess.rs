//! Feature points guessed from a head's geometry alone (y up, facing +z), as a first placement
//! the user corrects. The eyeballs are the head's loose, nearly spherical pieces (a pupil at the
//! front of each); everything else is read off a front view of the head (a depth raster): the
//! symmetry plane, the lid margins where the eyeball shows, the midline profile (nose tip, the
//! bottom of the nose, the lips and where they meet, the chin), the line where the lips meet
//! followed sideways to the mouth's corners; the teeth and tongue
//! from the pieces inside the mouth; ears, hairline and jaw from the head's extremes and the
//! face's proportions (brows, cheeks, the nose's sides, the hairline). Each point says how it
//! was placed, and each lies on its part (`parts::feature_point_part`: the tongue's on the
//! tongue, the teeth's on their row, the others on the skin).

use std::collections::BTreeMap;

use super::feature_map::{FaceError, FeaturePointMap};
use super::nearest::VertexTree;
use super::obj::ObjMesh;
use super::parts::{Part, feature_point_part, fp};
use super::pieces::{bounds, connected_pieces, fit_sphere};
use crate::mpeg4::FeaturePointId;
use glam::Vec3;

/// A guess: the map, and per point how it was placed.
#[derive(Clone, Debug)]
pub struct Guess {
    /// The points placed.
    pub map: FeaturePointMap,
    /// How each was placed.
    pub how: BTreeMap<FeaturePointId, &'static str>,
    /// Points left out, and why.
    pub missing: Vec<(FeaturePointId, &'static str)>,
}

impl Guess {
    fn place(&mut self, id: FeaturePointId, vertex: u32, how: &'static str) {
        self.map.points.insert(id, vertex);
        self.how.insert(id, how);
    }
}

/// How deep (in ES0) the dip between the lips still is at the inner corners (2.4/2.5), and at
/// the outer ones (8.3/8.4).
const INNER_CORNER_DIP: f32 = 0.004;
/// See [`INNER_CORNER_DIP`].
const OUTER_CORNER_DIP: f32 = 0.0015;

/// Cells across the head's height in the front view.
const RASTER_CELLS: usize = 320;

/// The head seen from the front: per cell, the front-most surface's depth and piece.
struct FrontView {
    x0: f32,
    y0: f32,
    cell: f32,
    width: usize,
    height: usize,
    z: Vec<f32>,
    piece: Vec<u32>,
}

impl FrontView {
    fn new(mesh: &ObjMesh, piece_of: &[u32], lo: [f32; 3], hi: [f32; 3]) -> FrontView {
        let cell = (hi[1] - lo[1]).max(hi[0] - lo[0]).max(1e-12) / RASTER_CELLS as f32;
        let width = ((hi[0] - lo[0]) / cell).ceil() as usize + 1;
        let height = ((hi[1] - lo[1]) / cell).ceil() as usize + 1;
        let mut view = FrontView {
            x0: lo[0],
            y0: lo[1],
            cell,
            width,
            height,
            z: vec![f32::NEG_INFINITY; width * height],
            piece: vec![u32::MAX; width * height],
        };
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
            let p = piece_of[t[0] as usize];
            let (ix, iy) = (|x: f32| (x - view.x0) / cell, |y: f32| (y - view.y0) / cell);
            let (i0, i1) =
                (ix(a[0].min(b[0]).min(c[0])).floor().max(0.0) as usize, ix(a[0].max(b[0]).max(c[0])).ceil() as usize);
            let (j0, j1) =
                (iy(a[1].min(b[1]).min(c[1])).floor().max(0.0) as usize, iy(a[1].max(b[1]).max(c[1])).ceil() as usize);
            let det = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1]);
            if det.abs() < 1e-20 {
                continue;
            }
            for j in j0..=j1.min(height - 1) {
                for i in i0..=i1.min(width - 1) {
                    let (x, y) = (view.x0 + (i as f32 + 0.5) * cell, view.y0 + (j as f32 + 0.5) * cell);
                    let l0 = ((b[1] - c[1]) * (x - c[0]) + (c[0] - b[0]) * (y - c[1])) / det;
                    let l1 = ((c[1] - a[1]) * (x - c[0]) + (a[0] - c[0]) * (y - c[1])) / det;
                    let l2 = 1.0 - l0 - l1;
                    if l0 < -1e-4 || l1 < -1e-4 || l2 < -1e-4 {
                        continue;
                    }
                    let z = l0 * a[2] + l1 * b[2] + l2 * c[2];
                    let k = j * width + i;
                    if z > view.z[k] {
                        view.z[k] = z;
                        view.piece[k] = p;
                    }
                }
            }
        }
        view
    }

    fn index(&self, x: f32, y: f32) -> Option<usize> {
        let (i, j) = ((x - self.x0) / self.cell, (y - self.y0) / self.cell);
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.width && (j as usize) < self.height)
            .then(|| j as usize * self.width + i as usize)
    }

    /// The front surface at (x, y): its depth and piece.
    fn at(&self, x: f32, y: f32) -> Option<(f32, u32)> {
        let k = self.index(x, y)?;
        self.z[k].is_finite().then(|| (self.z[k], self.piece[k]))
    }

    fn point(&self, x: f32, y: f32) -> Option<[f32; 3]> {
        self.at(x, y).map(|(z, _)| [x, y, z])
    }

    /// The front profile down a column at x: (y, z) from `top` to `bottom`, one per cell,
    /// cells on `skin` only.
    fn column(&self, x: f32, top: f32, bottom: f32, skin: u32) -> Vec<(f32, f32)> {
        let mut out = Vec::new();
        let mut y = top;
        while y >= bottom {
            if let Some((z, p)) = self.at(x, y)
                && p == skin
            {
                out.push((y, z));
            }
            y -= self.cell;
        }
        out
    }
}

/// Guesses the feature points of `mesh` (see the module docs).
pub fn guess_feature_points(mesh: &ObjMesh) -> Result<Guess, FaceError> {
    let fail = |why: &str| FaceError::Rig(format!("cannot guess the feature points: {why}"));
    let pieces = connected_pieces(mesh);
    let Some(skin_piece) = pieces.first() else { return Err(fail("the mesh has no triangles")) };
    let mut piece_of = vec![u32::MAX; mesh.positions.len()];
    for (k, p) in pieces.iter().enumerate() {
        for v in p {
            piece_of[*v as usize] = k as u32;
        }
    }
    let skin_positions: Vec<[f32; 3]> = skin_piece.iter().map(|v| mesh.positions[*v as usize]).collect();
    let (lo, hi) = bounds(&skin_positions);
    let height = hi[1] - lo[1];
    let x_mid = 0.5 * (lo[0] + hi[0]);
    let view = FrontView::new(mesh, &piece_of, lo, hi);
    let skin_tree = VertexTree::of(&mesh.positions, skin_piece.iter().copied());
    let mut g = Guess { map: FeaturePointMap::default(), how: BTreeMap::new(), missing: Vec::new() };
    let put = |g: &mut Guess, id: FeaturePointId, tree: &VertexTree, p: [f32; 3], how: &'static str| {
        if let Some((v, _)) = tree.nearest(p) {
            g.place(id, v, how);
        }
    };
    let at = |g: &Guess, id: FeaturePointId| g.map.points.get(&id).map(|v| mesh.positions[*v as usize]);

    // Eyes: loose, nearly spherical pieces (concentric ones are one eye), a mirrored pair.
    let mut balls: Vec<([f32; 3], f32, Vec<usize>)> = Vec::new();
    for (k, piece) in pieces.iter().enumerate().skip(1) {
        let points: Vec<[f32; 3]> = piece.iter().map(|v| mesh.positions[*v as usize]).collect();
        let Some(fit) = fit_sphere(&points) else { continue };
        let (plo, phi) = bounds(&points);
        let solid = (0..3).all(|a| phi[a] - plo[a] > 0.25 * fit.radius);
        if fit.rms > 0.1 * fit.radius || !solid || fit.radius > 0.15 * height || fit.radius < 0.01 * height {
            continue;
        }
        match balls.iter_mut().find(|b| Vec3::from(b.0).distance(Vec3::from(fit.centre)) < 0.5 * fit.radius.max(b.1)) {
            Some(b) => b.2.push(k),
            None => balls.push((fit.centre, fit.radius, vec![k])),
        }
    }
    let pair = balls
        .iter()
        .enumerate()
        .filter(|(_, b)| b.0[0] > x_mid)
        .flat_map(|(i, l)| balls.iter().enumerate().filter(|(_, b)| b.0[0] < x_mid).map(move |(j, r)| (i, j, l, r)))
        .filter(|(_, _, l, r)| {
            let sym = ((l.0[0] - x_mid) + (r.0[0] - x_mid)).abs();
            sym < 0.5 * l.1 && (l.0[1] - r.0[1]).abs() < 0.5 * l.1 && (l.1 - r.1).abs() < 0.2 * l.1
        })
        .max_by(|a, b| (a.2.1 + a.3.1).total_cmp(&(b.2.1 + b.3.1)));
    let Some((_, _, left, right)) = pair else {
        return Err(fail("no eyeballs found (two loose, nearly spherical pieces mirrored across the face)"));
    };
    let (left, right) = (left.clone(), right.clone());
    let mut eyes = Vec::new();
    for (ball, pupil_id) in [(&left, fp(3, 5)), (&right, fp(3, 6))] {
        // The pupil: the eyeball's front-most vertex.
        let front = ball
            .2
            .iter()
            .flat_map(|k| pieces[*k].iter())
            .copied()
            .max_by(|a, b| mesh.positions[*a as usize][2].total_cmp(&mesh.positions[*b as usize][2]));
        if let Some(v) = front {
            g.place(pupil_id, v, "the front of a loose, nearly spherical piece (an eyeball)");
        }
        eyes.push((ball.0, ball.1, ball.2.clone()));
    }
    let (Some(pupil_l), Some(pupil_r)) = (at(&g, fp(3, 5)), at(&g, fp(3, 6))) else {
        return Err(fail("the eyeballs have no vertices"));
    };
    let es0 = pupil_l[0] - pupil_r[0];
    let eye_y = 0.5 * (pupil_l[1] + pupil_r[1]);

    // Lid margins: where the eyeball shows in the front view, its top and bottom at the pupil,
    // its corners; each placed on the skin vertex nearest that edge.
    let skin = 0u32;
    for (side, (centre, radius, ids)) in eyes.iter().enumerate() {
        let pupil = if side == 0 { pupil_l } else { pupil_r };
        let is_eye = |p: u32| ids.contains(&(p as usize));
        let shows = |x: f32, y: f32| view.at(x, y).is_some_and(|(_, p)| is_eye(p));
        let (up, down) = {
            let mut y = pupil[1];
            while shows(pupil[0], y) && y < centre[1] + 2.0 * radius {
                y += view.cell;
            }
            let top = y;
            let mut y = pupil[1];
            while shows(pupil[0], y) && y > centre[1] - 2.0 * radius {
                y -= view.cell;
            }
            (top, y)
        };
        // Sideways along the eye's middle height, to where the eyeball stops showing.
        let mid_y = 0.5 * (up + down);
        let reach = |dir: f32| {
            let mut x = pupil[0];
            let mut last = x;
            while (x - pupil[0]).abs() < 2.0 * radius {
                let any = (-6..=6).any(|k| shows(x, mid_y + k as f32 * view.cell));
                if any {
                    last = x;
                }
                x += dir * view.cell;
            }
            last
        };
        let (outer_x, inner_x) = if side == 0 { (reach(1.0), reach(-1.0)) } else { (reach(-1.0), reach(1.0)) };
        let corner_y = |x: f32| {
            // The middle of the visible eye at that column.
            let ys: Vec<f32> = (-12..=12).map(|k| mid_y + k as f32 * view.cell).filter(|y| shows(x, *y)).collect();
            if ys.is_empty() { mid_y } else { ys.iter().sum::<f32>() / ys.len() as f32 }
        };
        let (upper, lower, outer, inner, lower_outer, upper_outer) = if side == 0 {
            (fp(3, 1), fp(3, 3), fp(3, 7), fp(3, 11), fp(3, 9), fp(3, 13))
        } else {
            (fp(3, 2), fp(3, 4), fp(3, 12), fp(3, 8), fp(3, 10), fp(3, 14))
        };
        if let Some(p) = view.point(pupil[0], up) {
            put(&mut g, upper, &skin_tree, p, "the upper edge of where the eyeball shows, above the pupil");
        }
        if let Some(p) = view.point(pupil[0], down) {
            put(&mut g, lower, &skin_tree, p, "the lower edge of where the eyeball shows, below the pupil");
        }
        for (id, x) in [(outer, outer_x), (inner, inner_x)] {
            if let Some(p) = view.point(x, corner_y(x)) {
                put(&mut g, id, &skin_tree, p, "the corner of where the eyeball shows");
            }
        }
        // Halfway to the outer corner, the lid edges above and below.
        let half = 0.5 * (pupil[0] + outer_x);
        let ys: Vec<f32> = (-20..=20).map(|k| mid_y + k as f32 * view.cell).filter(|y| shows(half, *y)).collect();
        if let (Some(top), Some(bottom)) = (ys.last(), ys.first()) {
            if let Some(p) = view.point(half, top + view.cell) {
                put(&mut g, upper_outer, &skin_tree, p, "the upper lid's edge halfway to the outer corner");
            }
            if let Some(p) = view.point(half, bottom - view.cell) {
                put(&mut g, lower_outer, &skin_tree, p, "the lower lid's edge halfway to the outer corner");
            }
        }
    }

    // The midline profile, from the eyes down.
    let profile = view.column(x_mid, eye_y, lo[1], skin);
    let Some(&(tip_y, tip_z)) =
        profile.iter().filter(|(y, _)| *y < eye_y - 0.2 * es0).max_by(|a, b| a.1.total_cmp(&b.1))
    else {
        return Err(fail("no face below the eyes at the midline"));
    };
    put(&mut g, fp(9, 3), &skin_tree, [x_mid, tip_y, tip_z], "the front-most point of the midline below the eyes");
    // Below the tip: local extremes of the profile's depth.
    let below: Vec<(f32, f32)> = profile.iter().copied().filter(|(y, _)| *y < tip_y).collect();
    let smooth: Vec<(f32, f32)> = (0..below.len())
        .map(|i| {
            let w = &below[i.saturating_sub(1)..(i + 2).min(below.len())];
            (below[i].0, w.iter().map(|p| p.1).sum::<f32>() / w.len() as f32)
        })
        .collect();
    let extreme = |from: usize, max: bool| -> Option<usize> {
        (from.max(1)..smooth.len().saturating_sub(1)).find(|&i| {
            let (a, b, c) = (smooth[i - 1].1, smooth[i].1, smooth[i + 1].1);
            if max { b >= a && b > c } else { b <= a && b < c }
        })
    };
    let dip = extreme(0, false).ok_or_else(|| fail("no bottom of the nose in the midline profile"))?;
    let upper_lip = extreme(dip, true).ok_or_else(|| fail("no upper lip in the midline profile"))?;
    // The bottom of the nose: coming down the midline from the tip, the surface turns to face
    // down (the nose's underside), then forward again (the lip): where it is back within 45
    // degrees of forward. (A lip that slopes back has its deepest point lower down.)
    // Copies of a vertex an exporter split share a normal.
    let normals = match super::obj::coincident_vertices(&mesh.positions) {
        Some(welds) => {
            let mut out = Vec::new();
            super::obj::welded_normals_into(&mesh.positions, &mesh.triangles, &welds, &mut out);
            out
        }
        None => mesh.vertex_normals(),
    };
    let lip_y = smooth[upper_lip].0;
    let mut midline: Vec<u32> = skin_piece
        .iter()
        .copied()
        .filter(|v| {
            let p = mesh.positions[*v as usize];
            (p[0] - x_mid).abs() < 1.5 * view.cell
                && p[1] < tip_y
                && p[1] > lip_y
                && view.at(p[0], p[1]).is_some_and(|(z, _)| p[2] > z - 0.05 * es0)
        })
        .collect();
    midline.sort_by(|a, b| mesh.positions[*b as usize][1].total_cmp(&mesh.positions[*a as usize][1]));
    let mut facing_down = false;
    let mut turn = None;
    for v in &midline {
        let n = normals[*v as usize];
        if n[1] < -std::f32::consts::FRAC_1_SQRT_2 {
            facing_down = true;
        } else if facing_down && n[2] > -n[1] {
            turn = Some(*v);
            break;
        }
    }
    let subnasale_y = turn.map_or(smooth[dip].0, |v| mesh.positions[v as usize][1]);
    let stomion = extreme(upper_lip, false).ok_or_else(|| fail("no line between the lips"))?;
    let lower_lip = extreme(stomion, true).ok_or_else(|| fail("no lower lip in the midline profile"))?;
    let sulcus = extreme(lower_lip, false).unwrap_or(lower_lip);
    let chin = extreme(sulcus, true).unwrap_or(sulcus);
    let on_mid = |i: usize| [x_mid, smooth[i].0, below[i].1];
    match turn {
        Some(v) => {
            g.place(fp(9, 15), v, "below the nose tip, where the surface turns from facing down to facing forward");
        }
        None => put(&mut g, fp(9, 15), &skin_tree, on_mid(dip), "the deepest point of the profile below the nose tip"),
    }
    put(&mut g, fp(8, 1), &skin_tree, on_mid(upper_lip), "the upper lip's front-most point at the midline");
    put(&mut g, fp(8, 2), &skin_tree, on_mid(lower_lip), "the lower lip's front-most point at the midline");
    put(&mut g, fp(2, 10), &skin_tree, on_mid(chin), "the chin's front-most point at the midline");
    let st = on_mid(stomion);
    let half_cell = 0.5 * view.cell;
    // The lips' inner middles: either side of where they meet (or of the opening).
    let opening = |x: f32, y: f32, dir: f32| {
        let mut y = y;
        for _ in 0..40 {
            match view.at(x, y) {
                Some((_, p)) if p == skin => return y,
                _ => y += dir * view.cell,
            }
        }
        y
    };
    // Where the lips meet (or part): the front-most skin vertices at that height, the upper
    // lip's the higher (or more forward) and the lower lip's the lower.
    let (st_up, st_down) = (opening(x_mid, st[1] + half_cell, 1.0), opening(x_mid, st[1] - half_cell, -1.0));
    let lips_at = |x: f32, up: f32, down: f32| -> Vec<u32> {
        let z_front = view.at(x, up).map_or(st[2], |a| a.0).max(view.at(x, down).map_or(st[2], |a| a.0));
        skin_piece
            .iter()
            .copied()
            .filter(|v| {
                let p = mesh.positions[*v as usize];
                (p[0] - x).abs() < 1.5 * view.cell
                    && p[1] < up + 2.0 * view.cell
                    && p[1] > down - 2.0 * view.cell
                    && p[2] > z_front - 0.06 * es0
            })
            .collect()
    };
    let split_lips = |g: &mut Guess,
                      x: f32,
                      up: f32,
                      down: f32,
                      ids: (FeaturePointId, FeaturePointId),
                      how: (&'static str, &'static str)| {
        let near = lips_at(x, up, down);
        let key = |v: &u32| {
            let p = mesh.positions[*v as usize];
            p[1] + 0.5 * p[2]
        };
        let upper = near.iter().copied().max_by(|a, b| key(a).total_cmp(&key(b)));
        // Too few vertices there for two: the lower lip's is the skin vertex nearest below.
        let lower =
            near.iter().copied().filter(|v| Some(*v) != upper).min_by(|a, b| key(a).total_cmp(&key(b))).or_else(|| {
                let z = view.at(x, down).map_or(st[2], |a| a.0);
                skin_tree.nearest([x, down - view.cell, z]).map(|n| n.0).filter(|v| Some(*v) != upper)
            });
        for (id, v, how) in [(ids.0, upper, how.0), (ids.1, lower, how.1)] {
            if let Some(v) = v {
                g.place(id, v, how);
            }
        }
    };
    split_lips(
        &mut g,
        x_mid,
        st_up,
        st_down,
        (fp(2, 2), fp(2, 3)),
        ("the upper lip where the lips meet, at the midline", "the lower lip where the lips meet, at the midline"),
    );
    // The line where the lips meet, followed sideways until the dip between them fades.
    let dip_depth = |x: f32, y: f32| -> Option<(f32, f32, f32)> {
        let window = (0.12 * es0 / view.cell).ceil() as i32;
        let col: Vec<(f32, f32)> = (-window..=window)
            .filter_map(|k| {
                let yy = y + k as f32 * view.cell;
                view.at(x, yy).map(|(z, p)| (yy, if p == skin { z } else { f32::NEG_INFINITY }))
            })
            .collect();
        let (k, lowest) = col.iter().enumerate().min_by(|a, b| a.1.1.total_cmp(&b.1.1))?;
        let above = col[k..].iter().map(|c| c.1).fold(f32::NEG_INFINITY, f32::max);
        let below = col[..=k].iter().map(|c| c.1).fold(f32::NEG_INFINITY, f32::max);
        let depth = above.min(below) - lowest.1.max(f32::MIN);
        Some((lowest.0, depth, above.min(below)))
    };
    // The inner corners where the dip is still clear; the outer corners where any is left.
    let follow = |dir: f32, least_depth: f32| {
        let (mut x, mut y) = (x_mid, st[1]);
        let mut last = (x, y, st[2]);
        for _ in 0..(es0 / view.cell) as usize {
            x += dir * view.cell;
            let Some((yy, depth, lips_z)) = dip_depth(x, y) else { break };
            if depth.is_nan() || depth <= least_depth * es0 || (yy - y).abs() > 3.0 * view.cell {
                break;
            }
            y = yy;
            last = (x, y, lips_z);
        }
        last
    };
    let (corner_l, corner_r) = (follow(1.0, INNER_CORNER_DIP), follow(-1.0, INNER_CORNER_DIP));
    let (outer_l, outer_r) = (follow(1.0, OUTER_CORNER_DIP), follow(-1.0, OUTER_CORNER_DIP));
    // The corner's depth is the lips' there (the line between them may open into the mouth).
    for (id, c, how) in [
        (fp(2, 4), corner_l, "where the line between the lips fades out to the side"),
        (fp(2, 5), corner_r, "where the line between the lips fades out to the side"),
        (fp(8, 3), outer_l, "where the last of the line between the lips ends to the side"),
        (fp(8, 4), outer_r, "where the last of the line between the lips ends to the side"),
    ] {
        put(&mut g, id, &skin_tree, [c.0, c.1, c.2], how);
    }
    // Halfway to each corner: the inner lips either side of the line, and the outer lips'
    // front-most points above and below.
    for (c, inner_up, inner_down, outer_up, outer_down, bow) in [
        (corner_l, fp(2, 6), fp(2, 8), fp(8, 5), fp(8, 7), fp(8, 10)),
        (corner_r, fp(2, 7), fp(2, 9), fp(8, 6), fp(8, 8), fp(8, 9)),
    ] {
        let x = 0.5 * (x_mid + c.0);
        let y = dip_depth(x, 0.5 * (st[1] + c.1)).map_or(0.5 * (st[1] + c.1), |d| d.0);
        split_lips(
            &mut g,
            x,
            opening(x, y + half_cell, 1.0),
            opening(x, y - half_cell, -1.0),
            (inner_up, inner_down),
            (
                "the upper lip at the line between the lips, halfway to the corner",
                "the lower lip at the line between the lips, halfway to the corner",
            ),
        );
        let front_of = |x: f32, from: f32, to: f32| {
            view.column(x, from.max(to), from.min(to), skin).into_iter().max_by(|a, b| a.1.total_cmp(&b.1))
        };
        let up_lip_y = smooth[upper_lip].0;
        let low_lip_y = smooth[lower_lip].0;
        if let Some((yy, z)) = front_of(x, y, up_lip_y + 0.3 * (up_lip_y - y)) {
            put(&mut g, outer_up, &skin_tree, [x, yy, z], "the upper lip's front-most point halfway to the corner");
        }
        if let Some((yy, z)) = front_of(x, y, low_lip_y - 0.3 * (y - low_lip_y)) {
            put(&mut g, outer_down, &skin_tree, [x, yy, z], "the lower lip's front-most point halfway to the corner");
        }
        let bx = x_mid + 0.3 * (c.0 - x_mid);
        if let Some((yy, z)) = front_of(bx, y, up_lip_y + 0.3 * (up_lip_y - y)) {
            put(
                &mut g,
                bow,
                &skin_tree,
                [bx, yy, z],
                "the upper lip's front-most point a third of the way to the corner",
            );
        }
    }
    // The chin's bottom: past the chin's front, the midline's last point facing down and
    // forward (the extreme along (0, -1, 0.4)).
    let chin_front = on_mid(chin);
    let menton = skin_piece
        .iter()
        .map(|v| mesh.positions[*v as usize])
        .filter(|p| (p[0] - x_mid).abs() < 2.0 * view.cell && p[1] < chin_front[1] && p[2] > chin_front[2] - 0.6 * es0)
        .max_by(|a, b| (-a[1] + 0.4 * a[2]).total_cmp(&(-b[1] + 0.4 * b[2])));
    if let Some(p) = menton {
        put(&mut g, fp(2, 1), &skin_tree, p, "the chin's bottom: the midline's extreme down and forward");
    }

    // Everything else from the points found and the face's proportions (the bundled heads'
    // mean), each projected onto the front surface (or the head's extremes).
    let ens0 = eye_y - subnasale_y;
    let mouth_y = st[1];
    let mw0 = (outer_l.0 - outer_r.0).abs();
    let front = |g: &mut Guess, id: FeaturePointId, x: f32, y: f32, how: &'static str| {
        if let Some(p) = view.point(x, y) {
            put(g, id, &skin_tree, p, how);
        }
    };
    for (sign, ids) in [
        (
            1.0f32,
            [
                fp(4, 1),
                fp(4, 3),
                fp(4, 5),
                fp(5, 1),
                fp(5, 3),
                fp(9, 1),
                fp(9, 5),
                fp(9, 7),
                fp(9, 13),
                fp(2, 11),
                fp(11, 3),
            ],
        ),
        (
            -1.0,
            [
                fp(4, 2),
                fp(4, 4),
                fp(4, 6),
                fp(5, 2),
                fp(5, 4),
                fp(9, 2),
                fp(9, 4),
                fp(9, 6),
                fp(9, 14),
                fp(2, 12),
                fp(11, 2),
            ],
        ),
    ] {
        let x = |f: f32| x_mid + sign * f * es0;
        let y = |f: f32| eye_y + f * ens0;
        front(&mut g, ids[0], x(0.19), y(0.34), "the brow's inner end above the eye's inner corner (proportion)");
        front(&mut g, ids[1], x(0.53), y(0.45), "the brow's top above the pupil (proportion)");
        front(&mut g, ids[2], x(0.68), y(0.28), "the brow's outer end past the eye's corner (proportion)");
        front(&mut g, ids[3], x(0.53), y(-1.1), "the cheek below the pupil (proportion)");
        front(&mut g, ids[4], x(0.66), y(-0.5), "the cheek bone (proportion)");
        front(&mut g, ids[5], x(0.26), y(-0.88), "the nose's wing (proportion)");
        front(&mut g, ids[6], x(0.15), y(-0.97), "the nose's base beside its bottom (proportion)");
        front(&mut g, ids[7], x(0.1), y(0.1), "the nose's root by the inner eye corner (proportion)");
        front(&mut g, ids[8], x(0.08), y(-0.4), "the nose's bridge (proportion)");
        let chin_bottom_y = at(&g, fp(2, 1)).map_or(chin_front[1] - 0.3 * ens0, |p| p[1]);
        front(
            &mut g,
            ids[9],
            x(0.2),
            0.5 * (chin_front[1] + chin_bottom_y),
            "the chin's side, halfway down it (proportion)",
        );
        front(&mut g, ids[10], x(0.62), y(1.2), "the hairline's side (proportion)");
    }
    front(&mut g, fp(9, 12), x_mid, eye_y - 0.35 * ens0, "the nose's bridge at the midline (proportion)");
    front(&mut g, fp(11, 1), x_mid, eye_y + 1.45 * ens0, "the hairline at the midline (proportion)");
    // The head's extremes: top and back of the skull, the ears.
    let skin_points = || skin_piece.iter().map(|v| mesh.positions[*v as usize]);
    let mid = |p: &[f32; 3]| (p[0] - x_mid).abs() < 2.0 * view.cell;
    if let Some(p) = skin_points().filter(mid).max_by(|a, b| a[1].total_cmp(&b[1])) {
        put(&mut g, fp(11, 4), &skin_tree, p, "the skull's top at the midline");
    }
    if let Some(p) = skin_points()
        .filter(|p| mid(p) && p[1] > eye_y - ens0 && p[1] < eye_y + 2.0 * ens0)
        .min_by(|a, b| a[2].total_cmp(&b[2]))
    {
        put(&mut g, fp(11, 6), &skin_tree, p, "the skull's back at the midline");
    }
    for (sign, top, back, lobe, low_contact, up_contact, jaw) in [
        (1.0f32, fp(10, 1), fp(10, 3), fp(10, 5), fp(10, 7), fp(10, 9), fp(2, 13)),
        (-1.0, fp(10, 2), fp(10, 4), fp(10, 6), fp(10, 8), fp(10, 10), fp(2, 14)),
    ] {
        let side = |p: &[f32; 3]| sign * (p[0] - x_mid);
        let widest = skin_points()
            .filter(|p| p[1] > eye_y - 1.5 * ens0 && p[1] < eye_y + ens0)
            .map(|p| side(&p))
            .fold(0.0f32, f32::max);
        let ear: Vec<[f32; 3]> = skin_points()
            .filter(|p| side(p) > 0.85 * widest && p[1] > eye_y - 1.5 * ens0 && p[1] < eye_y + 1.5 * ens0)
            .collect();
        let pick = |key: &dyn Fn(&[f32; 3]) -> f32| ear.iter().copied().max_by(|a, b| key(a).total_cmp(&key(b)));
        if let Some(p) = pick(&|p| p[1]) {
            put(&mut g, top, &skin_tree, p, "the top of the ear (the head's widest part)");
        }
        if let Some(p) = pick(&|p| -p[2]) {
            put(&mut g, back, &skin_tree, p, "the back of the ear");
        }
        if let Some(p) = pick(&|p| -p[1]) {
            put(&mut g, lobe, &skin_tree, p, "the bottom of the ear lobe");
        }
        if let Some(p) = pick(&|p| -p[1] + p[2] - side(p)) {
            put(&mut g, low_contact, &skin_tree, p, "where the lobe meets the face");
        }
        if let Some(p) = pick(&|p| p[1] + p[2] - side(p)) {
            put(&mut g, up_contact, &skin_tree, p, "where the ear's top meets the face");
        }
        // The jaw's corner: a quarter of the way from the mouth down to the chin, the head's
        // outermost point there, no further back than the ear lobe.
        let jaw_y = mouth_y - 0.25 * (mouth_y - chin_front[1]);
        if let Some(l) = at(&g, lobe)
            && let Some(p) = skin_points()
                .filter(|p| (p[1] - jaw_y).abs() < 0.05 * ens0 && p[2] > l[2] - 0.1 * es0)
                .max_by(|a, b| side(a).total_cmp(&side(b)))
        {
            put(
                &mut g,
                jaw,
                &skin_tree,
                p,
                "the jaw's corner: the outermost point a quarter of the way down to the chin",
            );
        }
    }

    // The mouth's inside: teeth and tongue from the pieces a provisional map finds there.
    let provisional = g.map.clone();
    if let Ok(found) = provisional.measure_fapu(mesh).and_then(|f| super::parts::derive_parts(mesh, &provisional, &f)) {
        // The parts the file's names or the pieces inside the mouth give.
        let vertices_of = |part: Part| -> Vec<u32> {
            (0..found.parts.len() as u32).filter(|v| found.parts[*v as usize] == part).collect()
        };
        let of =
            |part: Part| -> Vec<[f32; 3]> { vertices_of(part).iter().map(|v| mesh.positions[*v as usize]).collect() };
        // A part's point goes on a vertex of that part: the nearest of any piece can be another's.
        let (upper_tree, lower_tree, tongue_tree) = (
            VertexTree::of(&mesh.positions, vertices_of(Part::UpperTeeth)),
            VertexTree::of(&mesh.positions, vertices_of(Part::LowerTeeth)),
            VertexTree::of(&mesh.positions, vertices_of(Part::Tongue)),
        );
        let near_mid = |p: &[f32; 3]| (p[0] - x_mid).abs() < 0.1 * mw0;
        let extreme = |points: &[[f32; 3]], key: &dyn Fn(&[f32; 3]) -> f32| {
            points.iter().copied().filter(near_mid).max_by(|a, b| key(a).total_cmp(&key(b)))
        };
        let upper = of(Part::UpperTeeth);
        let lower = of(Part::LowerTeeth);
        let front_band = |points: &[[f32; 3]]| {
            let z = points.iter().map(|p| p[2]).fold(f32::NEG_INFINITY, f32::max);
            points.iter().copied().filter(|p| p[2] > z - 0.05 * mw0).collect::<Vec<_>>()
        };
        let (uf, lf) = (front_band(&upper), front_band(&lower));
        for (id, points, tree, key, how) in [
            (
                fp(9, 8),
                &uf,
                &upper_tree,
                &(|p: &[f32; 3]| p[1]) as &dyn Fn(&[f32; 3]) -> f32,
                "the upper teeth's top at the front",
            ),
            (fp(9, 10), &uf, &upper_tree, &|p: &[f32; 3]| -p[1], "the upper teeth's bottom at the front"),
            (fp(9, 11), &lf, &lower_tree, &|p: &[f32; 3]| p[1], "the lower teeth's top at the front"),
            (fp(9, 9), &lf, &lower_tree, &|p: &[f32; 3]| -p[1], "the lower teeth's bottom at the front"),
        ] {
            if let Some(p) = extreme(points, key) {
                put(&mut g, id, tree, p, how);
            }
        }
        // Brows as loose pieces (riders) above the eyes: their ends and top, on the skin under
        // them (in place of the proportions).
        for (pupil, sign, ids) in
            [(pupil_l, 1.0f32, [fp(4, 1), fp(4, 3), fp(4, 5)]), (pupil_r, -1.0, [fp(4, 2), fp(4, 4), fp(4, 6)])]
        {
            let brow = found
                .pieces
                .iter()
                .filter(|p| p.role == super::pieces::PieceRole::Rider)
                .map(|p| p.vertices.iter().map(|v| mesh.positions[*v as usize]).collect::<Vec<_>>())
                .filter(|points| {
                    let c = super::pieces::centroid(points);
                    c[1] > pupil[1] && c[1] < pupil[1] + ens0 && (c[0] - pupil[0]).abs() < 0.4 * es0
                })
                .min_by(|a, b| {
                    let d = |p: &Vec<[f32; 3]>| Vec3::from(super::pieces::centroid(p)).distance(Vec3::from(pupil));
                    d(a).total_cmp(&d(b))
                });
            let Some(brow) = brow else { continue };
            let side = |p: &[f32; 3]| sign * (p[0] - x_mid);
            let pick = |key: &dyn Fn(&[f32; 3]) -> f32| brow.iter().copied().max_by(|a, b| key(a).total_cmp(&key(b)));
            let c = super::pieces::centroid(&brow);
            for (id, point, how) in [
                (ids[0], pick(&|p| -side(p)), "the inner end of the brow (a loose piece above the eye)"),
                (
                    ids[1],
                    pick(&|p| p[1] - 4.0 * (p[0] - c[0]).abs()),
                    "the top of the brow (a loose piece above the eye)",
                ),
                (ids[2], pick(&|p| side(p)), "the outer end of the brow (a loose piece above the eye)"),
            ] {
                if let Some(p) = point {
                    put(&mut g, id, &skin_tree, p, how);
                }
            }
        }
        let tongue = of(Part::Tongue);
        if !tongue.is_empty() {
            let c = super::pieces::centroid(&tongue);
            let tip = tongue.iter().copied().max_by(|a, b| a[2].total_cmp(&b[2]));
            if let Some(p) = tip {
                put(&mut g, fp(6, 1), &tongue_tree, p, "the tongue's front-most point");
            }
            put(&mut g, fp(6, 2), &tongue_tree, c, "the tongue's vertex nearest its centre");
            for (id, sign) in [(fp(6, 3), 1.0f32), (fp(6, 4), -1.0)] {
                if let Some(p) = tongue.iter().copied().max_by(|a, b| (sign * a[0]).total_cmp(&(sign * b[0]))) {
                    put(&mut g, id, &tongue_tree, p, "the tongue's side");
                }
            }
        }
    }
    for (id, why) in [
        (
            fp(7, 1),
            "the top of the spine is inside the head: place it by hand (the head turns about a point below the ears without it)",
        ),
        (fp(11, 5), "the hair's thickness needs hair"),
    ] {
        g.missing.push((id, why));
    }
    for f in crate::mpeg4::FEATURE_POINTS.iter() {
        if !g.map.points.contains_key(&f.id) && !g.missing.iter().any(|m| m.0 == f.id) {
            g.missing.push((f.id, "not found on this mesh"));
        }
    }
    settle_on_parts(mesh, &mut g);
    g.map = g.map.with_positions(mesh);
    Ok(g)
}

/// Moves every point that lies off its part (as the rig finds the parts with the guessed map)
/// onto that part's vertex nearest it: a point placed by proportion or a nearest vertex can land
/// on a neighbouring piece, and `face-check` flags it there.
fn settle_on_parts(mesh: &ObjMesh, g: &mut Guess) {
    let Ok(fapu) = g.map.measure_fapu(mesh) else { return };
    let Ok(found) = super::parts::derive_parts(mesh, &g.map, &fapu) else { return };
    let moves: Vec<(FeaturePointId, u32)> = g
        .map
        .points
        .iter()
        .filter_map(|(id, v)| {
            let belongs = feature_point_part(*id);
            if belongs.admits(*found.parts.get(*v as usize)?) {
                return None;
            }
            let fits = (0..found.parts.len() as u32).filter(|u| belongs.admits(found.parts[*u as usize]));
            let (to, _) = VertexTree::of(&mesh.positions, fits).nearest(*mesh.positions.get(*v as usize)?)?;
            Some((*id, to))
        })
        .collect();
    for (id, to) in moves {
        g.map.points.insert(id, to);
    }
}

/// The feature points `map` has no vertex for, by group then index.
pub fn unassigned(map: &FeaturePointMap) -> Vec<&'static crate::mpeg4::feature_points::FeaturePoint> {
    crate::mpeg4::FEATURE_POINTS.iter().filter(|f| !map.points.contains_key(&f.id)).collect()
}

/// How much of the set `map` places, as the editor and `face-guess` say it: "82 of 84 placed;
/// still unassigned: 7.1 (top of spine, ...), 11.5 (...)", or "all 84 placed".
pub fn placement_summary(map: &FeaturePointMap) -> String {
    let left = unassigned(map);
    let total = crate::mpeg4::FEATURE_POINTS.len();
    if left.is_empty() {
        return format!("all {total} placed");
    }
    let named: Vec<String> = left.iter().map(|f| format!("{} ({})", f.id, f.description)).collect();
    format!("{} of {total} placed; still unassigned: {}", total - left.len(), named.join(", "))
}

/// A guess measured against a hand-placed map of the same mesh.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// Per point both maps have: its distance in the hand map's ENS0.
    pub distances: Vec<(FeaturePointId, f32)>,
    /// Their median.
    pub median: f32,
    /// The worst, and its point.
    pub worst: (FeaturePointId, f32),
    /// Per FAPU distance: (name, guessed, hand-placed).
    pub fapu: Vec<(&'static str, f32, f32)>,
}

impl Comparison {
    /// The greatest relative FAPU error.
    pub fn worst_fapu(&self) -> (&'static str, f32) {
        self.fapu
            .iter()
            .map(|(n, g, h)| (*n, (g / h - 1.0).abs()))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or(("", 0.0))
    }
}

/// `guess` against `hand` on `mesh`.
pub fn compare(mesh: &ObjMesh, guess: &FeaturePointMap, hand: &FeaturePointMap) -> Result<Comparison, FaceError> {
    let hand_fapu = hand.measure_fapu(mesh)?;
    let mut distances: Vec<(FeaturePointId, f32)> = hand
        .points
        .iter()
        .filter_map(|(id, v)| {
            let g = guess.points.get(id)?;
            let (a, b) = (mesh.positions.get(*v as usize)?, mesh.positions.get(*g as usize)?);
            Some((*id, Vec3::from(*a).distance(Vec3::from(*b)) / hand_fapu.ens0))
        })
        .collect();
    distances.sort_by(|a, b| a.1.total_cmp(&b.1));
    let median = distances.get(distances.len() / 2).map_or(f32::INFINITY, |d| d.1);
    let worst = distances.last().copied().unwrap_or((fp(0, 0), f32::INFINITY));
    let fapu = match guess.measure_fapu(mesh) {
        Ok(g) => vec![
            ("ES0", g.es0, hand_fapu.es0),
            ("IRISD0", g.irisd0, hand_fapu.irisd0),
            ("ENS0", g.ens0, hand_fapu.ens0),
            ("MNS0", g.mns0, hand_fapu.mns0),
            ("MW0", g.mw0, hand_fapu.mw0),
        ],
        Err(_) => vec![("(the guess measures no FAPU)", f32::NAN, 1.0)],
    };
    distances.sort_by_key(|d| d.0);
    Ok(Comparison { distances, median, worst, fapu })
}
