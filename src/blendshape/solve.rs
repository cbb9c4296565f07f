//! Blendshape weights from a target displacement: bounded least squares with a pull towards
//! the previous frame's weights, so curves stay smooth where the shapes overlap.
//!
//! Each frame minimises `|D (A w - f)|^2 + lambda |w - w_prev|^2` over `0 <= w <= 1`, where the
//! columns of A are the shapes' displacements (FAP values of a table, or feature-point moves of
//! a rig), D weighs the rows (one unit scale per FAP or axis) and f is the frame's target. The
//! normal matrix M = A^T D^2 A + lambda I is built once. The problem is strictly convex, so it
//! has one minimum; a primal active-set method finds it exactly: shapes held at 0 or 1, the rest
//! solved together (Cholesky of their block of M), a bound met on the way held, a held shape
//! whose gradient points inside released. Warm-started from the previous frame's active set,
//! a frame usually takes one or two solves of a few shapes.

/// A solver for one set of shapes. Cloning it is cheap (the matrices are shared), so each
/// still frame or export can start from a fresh copy.
#[derive(Clone, Debug)]
pub struct BoundedSolver {
    shapes: usize,
    rows: usize,
    m: std::sync::Arc<Matrices>,
    lambda: f64,
    previous: Vec<f64>,
    scratch: Scratch,
}

/// What a set of shapes fixes, built once.
#[derive(Debug)]
struct Matrices {
    /// Row-major shapes x shapes: A^T D^2 A + lambda I.
    normal: Vec<f64>,
    /// Row-major rows x shapes: (A^T D^2)^T, a row per target value.
    project: Vec<f64>,
}

/// Buffers reused from frame to frame.
#[derive(Clone, Debug, Default)]
struct Scratch {
    rhs: Vec<f64>,
    w: Vec<f64>,
    free: Vec<usize>,
    ones: Vec<usize>,
    nonzero: Vec<usize>,
    hold: Vec<Hold>,
    released: Vec<usize>,
    factor: Factor,
    b: Vec<f64>,
    x: Vec<f64>,
}

/// Where a shape's weight is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Hold {
    Free,
    Zero,
    One,
}

/// Gradients this close to 0 count as 0 (the KKT test), relative to M's diagonal.
const KKT_TOLERANCE: f64 = 1e-9;

impl BoundedSolver {
    /// `columns[k]` is shape k's displacement over the `rows`, `row_scale[r]` the weight of
    /// row r (D), `smoothing` the pull towards the previous frame relative to the mean
    /// diagonal of the normal matrix (a small positive number; 1e-3 leaves exact fits within
    /// about 0.1% of their weights).
    pub fn new(columns: &[Vec<f32>], row_scale: &[f32], smoothing: f32) -> BoundedSolver {
        let shapes = columns.len();
        let rows = row_scale.len();
        let at = |k: usize, r: usize| f64::from(columns[k].get(r).copied().unwrap_or(0.0));
        let mut project = vec![0.0f64; rows * shapes];
        for k in 0..shapes {
            for (r, d) in row_scale.iter().enumerate() {
                let d = f64::from(*d);
                project[r * shapes + k] = at(k, r) * d * d;
            }
        }
        let mut normal = vec![0.0f64; shapes * shapes];
        for i in 0..shapes {
            for j in 0..shapes {
                normal[i * shapes + j] = (0..rows).map(|r| project[r * shapes + i] * at(j, r)).sum();
            }
        }
        let mean_diag =
            if shapes == 0 { 1.0 } else { (0..shapes).map(|i| normal[i * shapes + i]).sum::<f64>() / shapes as f64 };
        let lambda = f64::from(smoothing.max(1e-9)) * mean_diag.max(1e-12);
        for i in 0..shapes {
            normal[i * shapes + i] += lambda;
        }
        BoundedSolver {
            shapes,
            rows,
            m: std::sync::Arc::new(Matrices { normal, project }),
            lambda,
            previous: vec![0.0; shapes],
            scratch: Scratch::default(),
        }
    }

    /// A solver whose target is not given row by row but as `inputs` (one vector per frame)
    /// that each row depends on linearly: row r's target is `through[r] . inputs`. The map is
    /// folded into the normal equations once, so a frame costs as much as its inputs, however
    /// many rows the fit watches.
    pub fn through(columns: &[Vec<f32>], row_scale: &[f32], smoothing: f32, through: &[Vec<f32>]) -> BoundedSolver {
        let mut solver = BoundedSolver::new(columns, row_scale, smoothing);
        let (n, m) = (solver.shapes, solver.rows);
        let inputs = through.first().map_or(0, Vec::len);
        let mut folded = vec![0.0f64; inputs * n];
        for (r, row) in through.iter().enumerate().take(m) {
            for (i, c) in row.iter().enumerate() {
                if *c == 0.0 {
                    continue;
                }
                let c = f64::from(*c);
                for k in 0..n {
                    folded[i * n + k] += solver.m.project[r * n + k] * c;
                }
            }
        }
        solver.m = std::sync::Arc::new(Matrices { normal: solver.m.normal.clone(), project: folded });
        solver.rows = inputs;
        solver
    }

    /// Number of shapes.
    pub fn shapes(&self) -> usize {
        self.shapes
    }

    /// Forgets the previous frame (a new clip starts from the neutral face).
    pub fn reset(&mut self) {
        self.previous.iter_mut().for_each(|w| *w = 0.0);
    }

    /// The weights for `target` (one value per row; missing rows read as 0), written to `out`
    /// (resized to the shape count) and remembered as the previous frame.
    pub fn solve(&mut self, target: &[f32], out: &mut Vec<f32>) {
        let n = self.shapes;
        let s = &mut self.scratch;
        // rhs = A^T D^2 f + lambda w_prev, a row of A^T D^2 per non-zero target value (a frame
        // moves a few of its rows).
        s.rhs.clear();
        s.rhs.extend(self.previous.iter().map(|w| self.lambda * w));
        for (r, &t) in target.iter().enumerate().take(self.rows) {
            if t != 0.0 {
                let t = f64::from(t);
                for (x, a) in s.rhs.iter_mut().zip(&self.m.project[r * n..(r + 1) * n]) {
                    *x += a * t;
                }
            }
        }
        s.w.clear();
        s.w.extend_from_slice(&self.previous);
        let mut hold = std::mem::take(&mut s.hold);
        hold.clear();
        hold.extend(s.w.iter().map(|&w| {
            if w <= 0.0 {
                Hold::Zero
            } else if w >= 1.0 {
                Hold::One
            } else {
                Hold::Free
            }
        }));
        let normal = &self.m.normal;
        // Each pass either holds one more shape or releases some; a strictly convex problem
        // needs few. The bound is a guard against rounding cycling between two sets.
        let mut first_check = true;
        s.released.clear();
        for _ in 0..4 * n + 8 {
            // The free shapes in the factor's order (kept from pass to pass and frame to frame,
            // so that a change of one shape costs a row, not a factorisation).
            s.factor.sync(normal, n, |i| hold[i] == Hold::Free);
            s.free.clone_from(&s.factor.order);
            let k = s.free.len();
            if k > 0 {
                // b = rhs_F - M_FB w_B: the held weights are 0 or 1, so only the ones count.
                s.ones.clear();
                s.ones.extend((0..n).filter(|&j| hold[j] == Hold::One));
                s.b.clear();
                for &i in &s.free {
                    let row = &normal[i * n..(i + 1) * n];
                    let held: f64 = s.ones.iter().map(|&j| row[j]).sum();
                    s.b.push(s.rhs[i] - held);
                }
                s.factor.solve(&s.b, &mut s.x);
                // Step from w_F towards x as far as the box allows.
                let mut step = 1.0f64;
                let mut blocking = None;
                for (a, &i) in s.free.iter().enumerate() {
                    let (w, x) = (s.w[i], s.x[a]);
                    if x < 0.0 && w - x > 0.0 {
                        let t = w / (w - x);
                        if t < step {
                            (step, blocking) = (t, Some((i, Hold::Zero)));
                        }
                    } else if x > 1.0 && x - w > 0.0 {
                        let t = (1.0 - w) / (x - w);
                        if t < step {
                            (step, blocking) = (t, Some((i, Hold::One)));
                        }
                    }
                }
                for (a, &i) in s.free.iter().enumerate() {
                    s.w[i] += step * (s.x[a] - s.w[i]);
                }
                if let Some((i, h)) = blocking {
                    s.w[i] = if h == Hold::Zero { 0.0 } else { 1.0 };
                    hold[i] = h;
                    continue;
                }
            }
            // At the subproblem's minimum: release the held shape whose gradient points
            // inside the box most steeply, if any.
            let mut release = None;
            let mut steepest = 0.0f64;
            s.nonzero.clear();
            s.nonzero.extend((0..n).filter(|&j| s.w[j] != 0.0));
            for i in 0..n {
                if hold[i] == Hold::Free {
                    continue;
                }
                let row = &normal[i * n..(i + 1) * n];
                let g = s.nonzero.iter().map(|&j| row[j] * s.w[j]).sum::<f64>() - s.rhs[i];
                let pull = if hold[i] == Hold::Zero { -g } else { g };
                if pull > KKT_TOLERANCE * normal[i * n + i] {
                    // The first check of a frame releases every such shape at once (the frame
                    // before held a set that is mostly right); later ones release the steepest
                    // only, so that the method cannot cycle.
                    if first_check {
                        s.released.push(i);
                    }
                    if pull > steepest {
                        (steepest, release) = (pull, Some(i));
                    }
                }
            }
            match release {
                Some(i) => {
                    hold[i] = Hold::Free;
                    for &j in &s.released {
                        hold[j] = Hold::Free;
                    }
                    s.released.clear();
                    first_check = false;
                }
                None => break,
            }
        }
        for w in s.w.iter_mut() {
            *w = w.clamp(0.0, 1.0);
        }
        s.hold = hold;
        self.previous.copy_from_slice(&s.w);
        out.clear();
        out.extend(s.w.iter().map(|w| *w as f32));
    }
}

/// The Cholesky factor L (lower triangular, rows of stride n) of the block of M on `order`'s
/// rows and columns, grown a row at a time: a block of an SPD matrix is SPD, and the factor of a
/// prefix of `order` is the prefix of the factor.
#[derive(Clone, Debug, Default)]
struct Factor {
    order: Vec<usize>,
    l: Vec<f64>,
    inv_diag: Vec<f64>,
    /// Scratch for `sync`.
    placed: Vec<bool>,
    pending: Vec<usize>,
}

impl Factor {
    /// Makes `order` the shapes for which `free` holds: the rows of the first shape no longer
    /// free onwards are dropped, then the free shapes missing are appended.
    fn sync(&mut self, m: &[f64], n: usize, free: impl Fn(usize) -> bool) {
        if self.l.len() != n * n {
            self.l = vec![0.0; n * n];
            self.inv_diag = vec![0.0; n];
            self.order.clear();
        }
        let keep = self.order.iter().position(|&i| !free(i)).unwrap_or(self.order.len());
        // Most passes find the set as it was.
        if keep == self.order.len() && (0..n).filter(|&i| free(i)).count() == keep {
            return;
        }
        self.placed.clear();
        self.placed.resize(n, false);
        for &i in &self.order[..keep] {
            self.placed[i] = true;
        }
        let mut pending = std::mem::take(&mut self.pending);
        pending.clear();
        pending.extend(self.order[keep..].iter().copied().filter(|&i| free(i)));
        self.order.truncate(keep);
        for &i in &pending {
            self.placed[i] = true;
        }
        pending.extend((0..n).filter(|&i| free(i) && !self.placed[i]));
        for &i in &pending {
            self.append(m, n, i);
        }
        self.pending = pending;
    }

    /// Adds shape `i` as the last row: l = L^-1 M[order, i], d = sqrt(M_ii - l.l).
    fn append(&mut self, m: &[f64], n: usize, i: usize) {
        let k = self.order.len();
        for c in 0..k {
            let dot: f64 = self.l[k * n..k * n + c].iter().zip(&self.l[c * n..c * n + c]).map(|(x, y)| x * y).sum();
            self.l[k * n + c] = (m[i * n + self.order[c]] - dot) * self.inv_diag[c];
        }
        let sq: f64 = self.l[k * n..k * n + k].iter().map(|x| x * x).sum();
        let d = (m[i * n + i] - sq).max(1e-300).sqrt();
        self.l[k * n + k] = d;
        self.inv_diag[k] = 1.0 / d;
        self.order.push(i);
    }

    /// Solves `L L^T x = b` (b and x in `order`).
    fn solve(&self, b: &[f64], x: &mut Vec<f64>) {
        let (k, n) = (self.order.len(), self.inv_diag.len());
        x.clear();
        x.extend_from_slice(b);
        for a in 0..k {
            let dot: f64 = self.l[a * n..a * n + a].iter().zip(&x[..a]).map(|(l, y)| l * y).sum();
            x[a] = (x[a] - dot) * self.inv_diag[a];
        }
        // L^T x = y by rows of L (contiguous): each x[a] found, its share taken from the rest.
        for a in (0..k).rev() {
            x[a] *= self.inv_diag[a];
            let xa = x[a];
            for (y, l) in x[..a].iter_mut().zip(&self.l[a * n..a * n + a]) {
                *y -= l * xa;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_combination_is_found_within_the_bounds() {
        let columns = vec![vec![1.0, 0.0, 0.0], vec![0.0, 1.0, 0.5], vec![0.0, 0.0, 1.0]];
        let mut s = BoundedSolver::new(&columns, &[1.0, 1.0, 1.0], 1e-6);
        let mut w = Vec::new();
        s.solve(&[0.3, 0.6, 0.3 + 0.2], &mut w);
        for (got, want) in w.iter().zip([0.3, 0.6, 0.2]) {
            assert!((got - want).abs() < 1e-3, "{w:?}");
        }
    }

    /// The objective of a frame with no previous weights.
    fn objective(columns: &[Vec<f32>], target: &[f32], lambda: f64, w: &[f64]) -> f64 {
        let fit: f64 = (0..target.len())
            .map(|r| {
                let y: f64 = columns.iter().zip(w).map(|(c, w)| f64::from(c[r]) * w).sum();
                (y - f64::from(target[r])).powi(2)
            })
            .sum();
        fit + lambda * w.iter().map(|x| x * x).sum::<f64>()
    }

    #[test]
    fn the_minimum_is_the_one_a_long_projected_descent_reaches() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f32 / (1u64 << 53) as f32 * 2.0 - 1.0
        };
        for _ in 0..60 {
            let (n, m) = (7, 9);
            let columns: Vec<Vec<f32>> = (0..n).map(|_| (0..m).map(|_| next()).collect()).collect();
            let target: Vec<f32> = (0..m).map(|_| 2.0 * next()).collect();
            let mut s = BoundedSolver::new(&columns, &vec![1.0; m], 1e-3);
            let mut w = Vec::new();
            s.solve(&target, &mut w);
            let got: Vec<f64> = w.iter().map(|x| f64::from(*x)).collect();
            // Reference: projected gradient descent, many small steps.
            let mut r = vec![0.0f64; n];
            let step = 0.5 / s.m.normal.iter().map(|x| x.abs()).sum::<f64>().max(1e-9) * n as f64;
            for _ in 0..10_000 {
                for i in 0..n {
                    let g: f64 = (0..n).map(|j| s.m.normal[i * n + j] * r[j]).sum::<f64>() - s.scratch.rhs[i];
                    r[i] = (r[i] - step * g).clamp(0.0, 1.0);
                }
            }
            let (a, b) = (objective(&columns, &target, s.lambda, &got), objective(&columns, &target, s.lambda, &r));
            assert!(a <= b + 1e-6 * (1.0 + b), "active set {a} against descent {b}");
        }
    }

    #[test]
    fn weights_stay_in_zero_to_one() {
        let columns = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let mut s = BoundedSolver::new(&columns, &[1.0, 1.0], 1e-6);
        let mut w = Vec::new();
        s.solve(&[2.0, -1.0], &mut w);
        assert_eq!(w, vec![1.0, 0.0]);
    }

    #[test]
    fn opposite_shapes_share_out_one_direction_each() {
        // Two shapes that undo each other: the pull keeps the one that is not needed at 0.
        let columns = vec![vec![1.0], vec![-1.0]];
        let mut s = BoundedSolver::new(&columns, &[1.0], 1e-3);
        let mut w = Vec::new();
        s.solve(&[-0.5], &mut w);
        assert!(w[0] < 1e-3 && (w[1] - 0.5).abs() < 2e-3, "{w:?}");
    }

    #[test]
    fn the_pull_smooths_between_frames_but_not_much() {
        let columns = vec![vec![1.0, 1.0], vec![1.0, -1.0], vec![1.0, 0.0]];
        let mut s = BoundedSolver::new(&columns, &[1.0, 1.0], 1e-3);
        let mut w = Vec::new();
        s.solve(&[0.8, 0.0], &mut w);
        let first = w.clone();
        s.solve(&[0.8, 0.0], &mut w);
        // Underdetermined: the second frame keeps the first one's split.
        for (a, b) in first.iter().zip(&w) {
            assert!((a - b).abs() < 1e-3);
        }
        let fit = |w: &[f32]| [w[0] + w[1] + w[2], w[0] - w[1]];
        let f = fit(&w);
        assert!((f[0] - 0.8).abs() < 5e-3 && f[1].abs() < 5e-3, "{f:?}");
    }
}
