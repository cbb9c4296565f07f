//! Skin folds drawn by shading: where the FAPs bunch the skin up, it creases. Each frame, the
//! skin around a vertex is measured against its rest: the edges that shrink say how much it is
//! compressed, and a compressed vertex is shaded darker, as the crease's shadow. So the folds
//! appear only while the muscles act, where they act, on any head: the forehead under raised
//! brows (AU1/2), the glabella between drawn brows (AU4), the lower lids and the eye's outer
//! corners under a cheek raise (AU6), the cheeks above a smile's corners (AU12), the nose's
//! sides when it wrinkles (AU9). Raised brows also draw fine lines across the forehead
//! (`ForeheadLines`), per pixel, attached to the skin.

use crate::face::{Part, smoothstep};
use crate::mpeg4::{FapFrame, FapId};

/// The compression (the share an edge has shrunk by, averaged about a vertex) at which a crease
/// is at its darkest.
const FULL_CREASE: f32 = 0.22;
/// How much darker a crease at its darkest is.
const CREASE_DARKENING: f32 = 0.32;
/// Compression below this is left unshaded: the small bunching of any motion.
const CREASE_FROM: f32 = 0.03;

/// The skin's edges at rest, to measure each frame's compression against.
#[derive(Clone, Debug)]
pub struct Folds {
    /// (vertex, vertex, rest length) over each skin edge once.
    edges: Vec<(u32, u32, f32)>,
    vertices: usize,
}

impl Folds {
    /// The skin edges of `triangles` (edges between two skin or lip vertices).
    pub fn new(rest: &[[f32; 3]], triangles: &[[u32; 3]], parts: &[Part]) -> Folds {
        let creases =
            |v: u32| matches!(parts.get(v as usize), Some(Part::Skin | Part::UpperLid(_) | Part::LowerLid(_)));
        let mut edges: Vec<(u32, u32)> = triangles
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .filter(|&(a, b)| creases(a) && creases(b))
            .map(|(a, b)| (a.min(b), a.max(b)))
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let edges = edges
            .into_iter()
            .filter_map(|(a, b)| {
                let length = distance(rest.get(a as usize)?, rest.get(b as usize)?);
                (length > 0.0).then_some((a, b, length))
            })
            .collect();
        Folds { edges, vertices: rest.len() }
    }

    /// Per vertex, the factor its colour is multiplied by at `positions`: 1 where the skin is
    /// not compressed, down to 1 - [`CREASE_DARKENING`] in a full crease.
    pub fn shade(&self, positions: &[[f32; 3]]) -> Vec<f32> {
        let mut shrink = vec![0.0f32; self.vertices];
        let mut count = vec![0u16; self.vertices];
        for &(a, b, rest) in &self.edges {
            let (Some(p), Some(q)) = (positions.get(a as usize), positions.get(b as usize)) else { continue };
            let s = 1.0 - distance(p, q) / rest;
            for v in [a as usize, b as usize] {
                shrink[v] += s;
                count[v] = count[v].saturating_add(1);
            }
        }
        let mean: Vec<f32> =
            shrink.iter().zip(&count).map(|(s, &n)| if n == 0 { 0.0 } else { s / f32::from(n) }).collect();
        // Averaged once with the neighbours: a crease on a coarse mesh is a soft shadow, not a
        // dotted line along single vertices.
        let mut soft = mean.clone();
        for &(a, b, _) in &self.edges {
            soft[a as usize] += mean[b as usize];
            soft[b as usize] += mean[a as usize];
        }
        soft.iter()
            .zip(&count)
            .map(|(s, &n)| {
                if n == 0 {
                    return 1.0;
                }
                let c = s / (1.0 + f32::from(n));
                1.0 - CREASE_DARKENING * smoothstep((c - CREASE_FROM) / (FULL_CREASE - CREASE_FROM))
            })
            .collect()
    }
}

/// Where a face's forehead lies, for its lines (the mesh's units).
#[derive(Clone, Copy, Debug)]
pub struct Forehead {
    /// The top of the brows (the highest of 4.1-4.6).
    pub brow_top_y: f32,
    /// The face's middle (x).
    pub centre_x: f32,
    /// Half the brows' span (x).
    pub half_width: f32,
    /// The distance between two lines.
    pub spacing: f32,
    /// Skin behind this depth is not forehead (the sides and back of the head).
    pub front_z: f32,
    /// The sign of x on the face's left (the side of 4.1).
    pub left_x_sign: f32,
}

/// How many lines, above the brows.
const FOREHEAD_LINES: f32 = 3.0;
/// The mean raise of a side's brow (FAP units) at which its lines are at their deepest.
const FULL_LINES_RAISE: f32 = 150.0;
/// The first line's distance above the brows, in spacings.
const FIRST_LINE: f32 = 0.5;

/// Forehead lines (AU1/AU2): while a side's brow is raised, fine furrows across the forehead
/// above it. Each forehead vertex carries where it lies across the lines at rest, so the
/// shader's lines move with the skin; their depth follows the brow-raise FAPs.
#[derive(Clone, Debug)]
pub struct ForeheadLines {
    /// Per vertex: where it lies across the lines (in spacings), how far inside the forehead
    /// (0 off it, 1 well inside) and whether it is on the face's left.
    across: Vec<(f32, f32, bool)>,
}

impl ForeheadLines {
    /// The lines of a face at `rest` with `parts`; only skin lines.
    pub fn new(rest: &[[f32; 3]], parts: &[Part], forehead: &Forehead) -> ForeheadLines {
        let across = rest
            .iter()
            .zip(parts)
            .map(|(p, part)| {
                let u = (p[0] - forehead.centre_x) / forehead.half_width.max(1e-9);
                // The lines arc up a little towards the temples, as over the brows' arch.
                let phase = (p[1] - forehead.brow_top_y) / forehead.spacing.max(1e-9) - 0.35 * u * u;
                let rising = smoothstep((phase - 0.1) / (FIRST_LINE + 0.3));
                let falling = smoothstep((FOREHEAD_LINES + 0.5 - phase) / 1.0);
                let sideways = smoothstep((1.15 - u.abs()) / 0.35);
                let skin = *part == Part::Skin && p[2] > forehead.front_z;
                let reach = if skin { rising * falling * sideways } else { 0.0 };
                (phase - FIRST_LINE, reach, u * forehead.left_x_sign > 0.0)
            })
            .collect();
        ForeheadLines { across }
    }

    /// Per vertex, the lines' depth (0 none, 1 deepest) and where the vertex lies across them,
    /// for `frame`.
    pub fn at(&self, frame: &FapFrame) -> Vec<[f32; 2]> {
        let raise = |faps: [u8; 3]| {
            let sum: f32 = faps.iter().filter_map(|n| FapId::new(*n)).map(|f| frame.value(f)).sum();
            smoothstep(sum / 3.0 / FULL_LINES_RAISE)
        };
        let (left, right) = (raise([31, 33, 35]), raise([32, 34, 36]));
        // Most frames raise no brow: no lines, and nothing to hand the shader.
        if left == 0.0 && right == 0.0 {
            return Vec::new();
        }
        self.across.iter().map(|&(phase, reach, on_left)| [reach * if on_left { left } else { right }, phase]).collect()
    }
}

fn distance(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    glam::Vec3::from(*a).distance(glam::Vec3::from(*b))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strip of skin: two rows of vertices along x, joined by triangles.
    fn strip(n: usize) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let mut rest = Vec::new();
        for i in 0..n {
            rest.push([i as f32, 0.0, 0.0]);
            rest.push([i as f32, 1.0, 0.0]);
        }
        let mut triangles = Vec::new();
        for i in 0..n as u32 - 1 {
            triangles.push([2 * i, 2 * i + 2, 2 * i + 1]);
            triangles.push([2 * i + 1, 2 * i + 2, 2 * i + 3]);
        }
        (rest, triangles)
    }

    #[test]
    fn skin_at_rest_or_stretched_is_unshaded_and_bunched_skin_darkens() {
        let (rest, triangles) = strip(6);
        let folds = Folds::new(&rest, &triangles, &vec![Part::Skin; rest.len()]);
        assert!(folds.shade(&rest).iter().all(|s| *s == 1.0), "at rest");
        let stretched: Vec<[f32; 3]> = rest.iter().map(|p| [1.5 * p[0], p[1], p[2]]).collect();
        assert!(folds.shade(&stretched).iter().all(|s| *s == 1.0), "stretched");
        // The middle of the strip pushed together along x: its vertices darken, the ends less.
        let mut bunched = rest.clone();
        for p in &mut bunched {
            if (2.0..=3.0).contains(&p[0]) {
                p[0] = 2.0 + 0.4 * (p[0] - 2.0);
            } else if p[0] > 3.0 {
                p[0] -= 0.6;
            }
        }
        let shade = folds.shade(&bunched);
        assert!(shade[4..8].iter().all(|s| *s < 1.0 - 0.3 * CREASE_DARKENING), "{shade:?}");
        assert!(shade[0] == 1.0 && shade[10] == 1.0, "the ends do not crease: {shade:?}");
        assert!(shade.iter().all(|s| *s >= 1.0 - CREASE_DARKENING));
    }

    #[test]
    fn only_skin_creases() {
        let (rest, triangles) = strip(3);
        let folds = Folds::new(&rest, &triangles, &vec![Part::UpperTeeth; rest.len()]);
        let squashed: Vec<[f32; 3]> = rest.iter().map(|p| [0.3 * p[0], p[1], p[2]]).collect();
        assert!(folds.shade(&squashed).iter().all(|s| *s == 1.0));
    }
}
