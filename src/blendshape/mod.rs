//! Blendshapes: the bridge from FAP frames to the rigs and curves engines take. `arkit` holds
//! ARKit's 52 shapes and their FAP signatures (a table grounded in FACS); `solve` finds bounded
//! shape weights for a target. Pure core: no UI, GPU or audio device.

pub mod arkit;
pub mod solve;

pub use arkit::{ARKIT_NAMES, ARKIT_TABLE, arkit_index};
pub use solve::BoundedSolver;

use crate::mpeg4::FapFrame;
use crate::mpeg4::fap::{FAP_COUNT, FAPS};

/// The pull towards the previous frame (relative to the normal matrix's mean diagonal).
const TABLE_SMOOTHING: f32 = 1e-3;

/// ARKit weights of FAP frames through the table (no rig needed): each frame's FAPs, each
/// scaled by its plausible magnitude so that no unit dominates, fitted by the 52 shapes'
/// signatures.
#[derive(Clone, Debug)]
pub struct ArkitFromFaps {
    solver: BoundedSolver,
    scale: [f32; FAP_COUNT],
    target: Vec<f32>,
}

impl Default for ArkitFromFaps {
    fn default() -> Self {
        Self::new()
    }
}

impl ArkitFromFaps {
    /// The solver over the whole table.
    pub fn new() -> ArkitFromFaps {
        let columns: Vec<Vec<f32>> = ARKIT_TABLE.iter().map(|row| row.signature().to_vec()).collect();
        let scale: [f32; FAP_COUNT] =
            std::array::from_fn(|i| if FAPS[i].max_magnitude > 0.0 { 1.0 / FAPS[i].max_magnitude } else { 0.0 });
        ArkitFromFaps {
            solver: BoundedSolver::new(&columns, &scale, TABLE_SMOOTHING),
            scale,
            target: vec![0.0; FAP_COUNT],
        }
    }

    /// The 52 weights of one frame (frames in order: the previous one pulls).
    pub fn weights(&mut self, frame: &FapFrame, out: &mut Vec<f32>) {
        for (i, t) in self.target.iter_mut().enumerate() {
            *t = if frame.mask.contains_index(i) && self.scale[i] > 0.0 { frame.values[i] } else { 0.0 };
        }
        self.solver.solve(&self.target, out);
    }

    /// Every frame's weights, in order.
    pub fn curves(&mut self, frames: &[FapFrame]) -> Vec<Vec<f32>> {
        self.solver.reset();
        let mut w = Vec::new();
        frames
            .iter()
            .map(|f| {
                self.weights(f, &mut w);
                w.clone()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mpeg4::FapMask;

    fn frame_of(values: [f32; FAP_COUNT]) -> FapFrame {
        FapFrame { values, mask: FapMask::ALL }
    }

    #[test]
    fn a_shape_posed_through_its_own_signature_comes_back() {
        for (k, row) in ARKIT_TABLE.iter().enumerate() {
            let mut solver = ArkitFromFaps::new();
            let values = row.signature().map(|v| 0.6 * v);
            let w = solver.curves(&[frame_of(values)]).remove(0);
            // The fit itself is what must hold; shapes that overlap may share it out.
            let mut fitted = [0.0f32; FAP_COUNT];
            for (s, r) in w.iter().zip(ARKIT_TABLE.iter()) {
                for (f, v) in fitted.iter_mut().zip(r.signature()) {
                    *f += s * v;
                }
            }
            let err: f32 =
                (0..FAP_COUNT).map(|i| ((fitted[i] - values[i]) * solver.scale[i]).powi(2)).sum::<f32>().sqrt();
            let size: f32 = (0..FAP_COUNT).map(|i| (values[i] * solver.scale[i]).powi(2)).sum::<f32>().sqrt();
            assert!(err < 0.02 * size, "{}: residual {err} of {size}", row.name);
            assert!(w[k] > 0.3, "{}: its own weight {} ({w:?})", row.name, w[k]);
        }
    }

    #[test]
    fn the_neutral_face_has_no_weights() {
        let w = ArkitFromFaps::new().curves(&[FapFrame::NEUTRAL]).remove(0);
        assert!(w.iter().all(|x| *x == 0.0));
    }
}
