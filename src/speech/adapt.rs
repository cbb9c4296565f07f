//! Speaker adaptation of the acoustic model: a global MLLR transform of its Gaussian means,
//! estimated from the audio alone, before anything is recognised. Every frame is shared among
//! all the model's Gaussians by likelihood (no transcript, no first pass), and the transform
//! that best maps the means to the frames, pulled towards no change, moves the whole model
//! towards this voice. Owns reading the model's Gaussians (Sphinx-3 binary files), the
//! statistics and the transform's estimate; the decoder applies it
//! ([`super::sphinx::Decoder::set_transform`]).

use std::path::Path;
use std::sync::Arc;
use thiserror::Error;
use wide::f32x8;

/// Errors reading the acoustic model.
#[derive(Debug, Error)]
pub enum AdaptError {
    /// A model file could not be read.
    #[error("cannot read the acoustic model file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// A model file is not in the expected format.
    #[error("the acoustic model file {path} is not in the expected format: {what}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        what: String,
    },
}

/// The Gaussians of an acoustic model (every codebook's), stream by stream.
pub struct Gaussians {
    /// Dimensions of each feature stream.
    pub stream_dims: Vec<usize>,
    /// Per stream: the Gaussians' means eight at a time, `[block of 8][dim]` (the last block
    /// padded), so that a block's values for every dimension lie together.
    means: Vec<Vec<f32x8>>,
    /// Per stream: half their inverse variances (the variances floored as the decoder floors
    /// them), as the means (0 in the padding).
    half_inv_vars: Vec<Vec<f32x8>>,
    /// Per stream: each Gaussian's log normaliser, -1/2 the sum of its log variances.
    log_norms: Vec<Vec<f32>>,
    /// Per stream: the log normalisers eight at a time (minus infinity in the padding).
    log_norm_lanes: Vec<Vec<f32x8>>,
    /// The means and inverse variances in double precision, for the estimate's sums; shared
    /// with the moved copies [`Gaussians::transformed`] makes, which keep the model's own.
    means64: Arc<Vec<Vec<f64>>>,
    inv_vars64: Arc<Vec<Vec<f64>>>,
}

/// The smallest variance used (PocketSphinx's default `-varfloor`).
pub(super) const VARIANCE_FLOOR: f32 = 1e-4;

/// A model's Gaussians as its files hold them: values laid out `[codebook][stream][density][dim]`.
pub(super) struct ModelParameters {
    pub n_codebooks: usize,
    pub stream_dims: Vec<usize>,
    pub n_density: usize,
    pub means: Vec<f32>,
    pub vars: Vec<f32>,
}

impl ModelParameters {
    /// The `means` and `variances` files of the model in `dir`, checked to match.
    pub fn read(dir: &Path) -> Result<ModelParameters, AdaptError> {
        let (n_codebooks, stream_dims, n_density, means) = read_gaussian_file(&dir.join("means"))?;
        let (v_cb, v_dims, v_density, vars) = read_gaussian_file(&dir.join("variances"))?;
        if (v_cb, &v_dims, v_density) != (n_codebooks, &stream_dims, n_density) {
            return Err(format_error(&dir.join("variances"), "its dimensions differ from the means'"));
        }
        Ok(ModelParameters { n_codebooks, stream_dims, n_density, means, vars })
    }
}

impl Gaussians {
    /// The Gaussians of the model in `dir` (its `means` and `variances`).
    pub fn read(dir: &Path) -> Result<Gaussians, AdaptError> {
        let p = ModelParameters::read(dir)?;
        Ok(Gaussians::from_parameters(p.n_codebooks, &p.stream_dims, p.n_density, &p.means, &p.vars))
    }

    /// Gaussians from values laid out as in the model files: `[codebook][stream][density][dim]`.
    pub fn from_parameters(
        n_codebooks: usize,
        stream_dims: &[usize],
        n_density: usize,
        means: &[f32],
        vars: &[f32],
    ) -> Gaussians {
        let means_in = means;
        let frame_dims: usize = stream_dims.iter().sum();
        let n = n_codebooks * n_density;
        let mut means: Vec<Vec<f32>> = stream_dims.iter().map(|&d| vec![0.0; d * n]).collect();
        let mut inv_vars: Vec<Vec<f32>> = stream_dims.iter().map(|&d| vec![0.0; d * n]).collect();
        let mut log_norms = vec![vec![0.0; n]; stream_dims.len()];
        for cb in 0..n_codebooks {
            let mut at = cb * n_density * frame_dims;
            for (k, &d) in stream_dims.iter().enumerate() {
                for m in 0..n_density {
                    let gauss = cb * n_density + m;
                    let mut log_norm = 0.0;
                    for i in 0..d {
                        let var = vars[at + i].max(VARIANCE_FLOOR);
                        means[k][i * n + gauss] = means_in[at + i];
                        inv_vars[k][i * n + gauss] = 1.0 / var;
                        log_norm -= 0.5 * var.ln();
                    }
                    log_norms[k][gauss] = log_norm;
                    at += d;
                }
            }
        }
        let widen = |v: &Vec<Vec<f32>>| Arc::new(v.iter().map(|s| s.iter().map(|x| f64::from(*x)).collect()).collect());
        let (means64, inv_vars64) = (widen(&means), widen(&inv_vars));
        Gaussians::laid_out(stream_dims.to_vec(), &means, &inv_vars, log_norms, means64, inv_vars64)
    }

    /// Gaussians from per-stream means and inverse variances laid out `[dim][gaussian]`.
    fn laid_out(
        stream_dims: Vec<usize>,
        means: &[Vec<f32>],
        inv_vars: &[Vec<f32>],
        log_norms: Vec<Vec<f32>>,
        means64: Arc<Vec<Vec<f64>>>,
        inv_vars64: Arc<Vec<Vec<f64>>>,
    ) -> Gaussians {
        let n = log_norms.first().map_or(0, Vec::len);
        let blocks = n.div_ceil(8);
        // `[block][dim]` lanes of `values` (`[dim][gaussian]`, d dimensions), `pad` past the end.
        let lanes = |values: &[f32], d: usize, pad: f32| -> Vec<f32x8> {
            let mut out = vec![[pad; 8]; blocks * d];
            for i in 0..d {
                for (g, &v) in values[i * n..(i + 1) * n].iter().enumerate() {
                    out[(g / 8) * d + i][g % 8] = v;
                }
            }
            out.into_iter().map(f32x8::new).collect()
        };
        Gaussians {
            means: means.iter().zip(&stream_dims).map(|(m, &d)| lanes(m, d, 0.0)).collect(),
            half_inv_vars: inv_vars
                .iter()
                .zip(&stream_dims)
                .map(|(v, &d)| lanes(&v.iter().map(|iv| 0.5 * iv).collect::<Vec<f32>>(), d, 0.0))
                .collect(),
            log_norm_lanes: log_norms.iter().map(|l| lanes(l, 1, f32::NEG_INFINITY)).collect(),
            log_norms,
            stream_dims,
            means64,
            inv_vars64,
        }
    }

    /// These Gaussians with their means moved by `mllr`, to score frames with; the
    /// double-precision values stay the unmoved model's (the estimate's sums are of those).
    pub fn transformed(&self, mllr: &Mllr) -> Gaussians {
        let n = self.count();
        let mut means: Vec<Vec<f32>> = self.stream_dims.iter().map(|&d| vec![0.0; d * n]).collect();
        let mut inv_vars = means.clone();
        let mut log_norms = self.log_norms.clone();
        for (k, &d) in self.stream_dims.iter().enumerate() {
            for i in 0..d {
                let h = mllr.h[k][i];
                for g in 0..n {
                    inv_vars[k][i * n + g] = (self.inv_vars64[k][i * n + g] / h) as f32;
                    log_norms[k][g] -= (0.5 * h.ln()) as f32;
                }
            }
        }
        // Each moved mean is b + the sum over j of A_ij mean_j, summed in order of j from the
        // float sum's start, Gaussian by Gaussian as one pass over each row of means.
        let start = std::iter::empty::<f64>().sum::<f64>();
        let mut sum = vec![0.0f64; n];
        for (k, &d) in self.stream_dims.iter().enumerate() {
            for i in 0..d {
                sum.fill(start);
                for j in 0..d {
                    let a = mllr.a[k][i][j];
                    for (s, mu) in sum.iter_mut().zip(&self.means64[k][j * n..(j + 1) * n]) {
                        *s += a * mu;
                    }
                }
                for (out, s) in means[k][i * n..(i + 1) * n].iter_mut().zip(&sum) {
                    *out = (mllr.b[k][i] + s) as f32;
                }
            }
        }
        Gaussians::laid_out(
            self.stream_dims.clone(),
            &means,
            &inv_vars,
            log_norms,
            Arc::clone(&self.means64),
            Arc::clone(&self.inv_vars64),
        )
    }

    /// Values a feature frame has (all streams).
    pub fn frame_dims(&self) -> usize {
        self.stream_dims.iter().sum()
    }

    /// Gaussians per stream.
    fn count(&self) -> usize {
        self.log_norms.first().map_or(0, Vec::len)
    }
}

pub(super) fn read(path: &Path) -> Result<Vec<u8>, AdaptError> {
    std::fs::read(path).map_err(|source| AdaptError::Io { path: path.display().to_string(), source })
}

pub(super) fn format_error(path: &Path, what: &str) -> AdaptError {
    AdaptError::Format { path: path.display().to_string(), what: what.to_string() }
}

/// Little-endian i32 at `at`.
fn int_at(bytes: &[u8], at: usize) -> Option<i32> {
    Some(i32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
}

/// A Sphinx-3 Gaussian parameter file (`means`, `variances`): its dimensions (codebooks,
/// streams, densities, stream lengths) and values.
fn read_gaussian_file(path: &Path) -> Result<(usize, Vec<usize>, usize, Vec<f32>), AdaptError> {
    let bytes = read(path)?;
    let bad = |what: &str| format_error(path, what);
    let marker = b"endhdr\n";
    let at = bytes.windows(marker.len()).position(|w| w == marker).ok_or_else(|| bad("no header end"))? + marker.len();
    if int_at(&bytes, at) != Some(0x1122_3344) {
        return Err(bad("not little-endian or no byte-order mark"));
    }
    let n_cb = int_at(&bytes, at + 4).ok_or_else(|| bad("truncated"))?;
    let n_stream = int_at(&bytes, at + 8).ok_or_else(|| bad("truncated"))?;
    let n_density = int_at(&bytes, at + 12).ok_or_else(|| bad("truncated"))?;
    if !(1..=10_000).contains(&n_cb) || !(1..=8).contains(&n_stream) || !(1..=100_000).contains(&n_density) {
        return Err(bad("implausible dimensions"));
    }
    let mut dims = Vec::new();
    for k in 0..n_stream as usize {
        let d = int_at(&bytes, at + 16 + 4 * k).ok_or_else(|| bad("truncated"))?;
        if !(1..=1000).contains(&d) {
            return Err(bad("implausible stream length"));
        }
        dims.push(d as usize);
    }
    let data_at = at + 16 + 4 * n_stream as usize;
    let total = int_at(&bytes, data_at).ok_or_else(|| bad("truncated"))? as usize;
    let expected = n_cb as usize * n_density as usize * dims.iter().sum::<usize>();
    if total != expected {
        return Err(bad("value count does not match the dimensions"));
    }
    let values = bytes
        .get(data_at + 4..data_at + 4 + 4 * total)
        .ok_or_else(|| bad("truncated"))?
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok((n_cb as usize, dims, n_density as usize, values))
}

/// A transform of every Gaussian, stream by stream: `mean' = A mean + b`, and each
/// dimension's variance scaled by `h`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mllr {
    /// Per stream: A, row by row.
    pub a: Vec<Vec<Vec<f64>>>,
    /// Per stream: b.
    pub b: Vec<Vec<f64>>,
    /// Per stream: the variances' scales.
    pub h: Vec<Vec<f64>>,
}

impl Mllr {
    /// The transform that changes nothing.
    pub fn identity(stream_dims: &[usize]) -> Mllr {
        Mllr {
            a: stream_dims
                .iter()
                .map(|&d| (0..d).map(|i| (0..d).map(|j| f64::from(i == j)).collect()).collect())
                .collect(),
            b: stream_dims.iter().map(|&d| vec![0.0; d]).collect(),
            h: stream_dims.iter().map(|&d| vec![1.0; d]).collect(),
        }
    }

    /// PocketSphinx's text form: one class, the streams, each with its A, b and variance
    /// scales.
    pub fn to_sphinx_text(&self) -> String {
        let mut s = format!("1\n{}\n", self.a.len());
        for ((a, b), h) in self.a.iter().zip(&self.b).zip(&self.h) {
            s.push_str(&format!("{}\n", b.len()));
            for row in a {
                let row: Vec<String> = row.iter().map(|x| format!("{x:.6}")).collect();
                s.push_str(&row.join(" "));
                s.push('\n');
            }
            let b: Vec<String> = b.iter().map(|x| format!("{x:.6}")).collect();
            s.push_str(&b.join(" "));
            s.push('\n');
            s.push_str(&h.iter().map(|x| format!("{x:.6}")).collect::<Vec<_>>().join(" "));
            s.push('\n');
        }
        s
    }
}

/// Estimates the transform that adapts `model` to `features` (`model.frame_dims()` values a
/// frame) by `rounds` rounds of expectation-maximisation: the first shares the frames among
/// the model's Gaussians as they are, each later one among the Gaussians moved by the
/// estimate before. `prior_frames` as in [`MllrStats::estimate`]; the frames are scored on up
/// to `threads` threads.
pub fn estimate_mllr(model: &Gaussians, features: &[f32], rounds: usize, prior_frames: f64, threads: usize) -> Mllr {
    let dims = model.frame_dims().max(1);
    let frames = features.len() / dims;
    let per_thread = frames.div_ceil(threads.max(1)).max(1) * dims;
    let mut mllr = Mllr::identity(&model.stream_dims);
    for round in 0..rounds {
        let moved;
        let scoring = if round == 0 {
            model
        } else {
            moved = model.transformed(&mllr);
            &moved
        };
        let mut stats = MllrStats::new(model);
        std::thread::scope(|scope| {
            let parts: Vec<_> = features[..frames * dims]
                .chunks(per_thread)
                .map(|part| {
                    scope.spawn(move || {
                        let mut part_stats = MllrStats::new(model);
                        part_stats.add(scoring, part);
                        part_stats
                    })
                })
                .collect();
            for part in parts {
                // A worker's panic is a bug here, not a voice without statistics.
                match part.join() {
                    Ok(part_stats) => stats.merge(&part_stats),
                    Err(panic) => std::panic::resume_unwind(panic),
                }
            }
        });
        mllr = stats.estimate(model, prior_frames, threads);
    }
    mllr
}

/// The dot product of `a` and `b`, summed in four lanes (which the compiler vectorises).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut lanes = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            lanes[l] += x[l] * y[l];
        }
    }
    lanes.iter().sum::<f64>() + tail
}

/// Solves `g x = rhs` for a small symmetric positive definite `g` (row-major, n by n) by
/// Cholesky; None when `g` is not positive definite.
fn solve_spd(g: &[f64], rhs: &[f64]) -> Option<Vec<f64>> {
    let n = rhs.len();
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let sum: f64 = g[i * n + j] - (0..j).map(|p| l[i * n + p] * l[j * n + p]).sum::<f64>();
            if i == j {
                if sum <= 1e-12 {
                    return None;
                }
                l[i * n + i] = sum.sqrt();
            } else {
                l[i * n + j] = sum / l[j * n + j];
            }
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        y[i] = (rhs[i] - (0..i).map(|p| l[i * n + p] * y[p]).sum::<f64>()) / l[i * n + i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        x[i] = (y[i] - (i + 1..n).map(|p| l[p * n + i] * x[p]).sum::<f64>()) / l[i * n + i];
    }
    Some(x)
}

/// What a global MLLR mean transform is estimated from: per stream, every Gaussian's
/// occupancy and its occupancy-weighted sum of feature frames.
#[derive(Clone, Debug)]
pub struct MllrStats {
    /// Per stream: `[gaussian]`.
    occupancy: Vec<Vec<f64>>,
    /// Per stream: `[gaussian][dim]`.
    sums: Vec<Vec<f64>>,
    /// Per stream: occupancy-weighted sums of squared frames, as `sums`.
    squares: Vec<Vec<f64>>,
    frames: usize,
}

/// Frames scored in one pass over a model's blocks of eight Gaussians, by [`MllrStats::add`]
/// and by the senone scorer: each block is read once for all of them.
pub(super) const FRAMES_AT_ONCE: usize = 4;

/// For each of [`FRAMES_AT_ONCE`] frames, `start` less the sum over the dimensions of
/// `(x - mean)^2 * weight`, for a block of eight Gaussians (`means` and `weights` one lane set
/// per dimension; `values` per dimension the frames' values side by side), summed dimension by
/// dimension in order.
#[inline]
pub(super) fn frames_against_block(
    start: f32x8,
    means: &[f32x8],
    weights: &[f32x8],
    values: &[[f32; FRAMES_AT_ONCE]],
) -> [f32x8; FRAMES_AT_ONCE] {
    let mut acc = [start; FRAMES_AT_ONCE];
    for ((&mean, &weight), x) in means.iter().zip(weights).zip(values) {
        for f in 0..FRAMES_AT_ONCE {
            let diff = f32x8::splat(x[f]) - mean;
            acc[f] -= (diff * diff) * weight;
        }
    }
    acc
}

/// A Gaussian's share of a frame below which it is left out of the statistics.
const MIN_SHARE: f32 = 1e-4;

impl MllrStats {
    /// Nothing gathered yet, for `model`.
    pub fn new(model: &Gaussians) -> MllrStats {
        MllrStats {
            occupancy: model.log_norms.iter().map(|l| vec![0.0; l.len()]).collect(),
            sums: model.stream_dims.iter().map(|&d| vec![0.0; d * model.count()]).collect(),
            squares: model.stream_dims.iter().map(|&d| vec![0.0; d * model.count()]).collect(),
            frames: 0,
        }
    }

    /// Frames gathered.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Gathers `features` (`model.frame_dims()` values a frame): in every stream, each frame is
    /// shared among all the Gaussians of `scoring` by their likelihoods. `scoring` is the model
    /// itself, or the model already moved by an earlier estimate (the statistics then belong
    /// to the unmoved model all the same: they are occupancies and sums of frames).
    pub fn add(&mut self, scoring: &Gaussians, features: &[f32]) {
        let model = scoring;
        let dims = model.frame_dims().max(1);
        let n = model.count();
        let blocks = n.div_ceil(8);
        let frames: Vec<&[f32]> = features.chunks_exact(dims).collect();
        // The likelihoods of a group of frames, frame by frame.
        let mut log_like = vec![f32x8::ZERO; FRAMES_AT_ONCE * blocks];
        let mut near: Vec<(usize, f32)> = Vec::new();
        self.frames += frames.len();
        // Stream by stream, so that one stream's Gaussians and sums stay in the cache while
        // every frame is gathered; a few frames at a time, so that each block of Gaussians is
        // read once for all of them.
        let mut stream_at = 0;
        for (k, &d) in model.stream_dims.iter().enumerate() {
            let mut values = vec![[0.0f32; FRAMES_AT_ONCE]; d];
            for group in frames.chunks(FRAMES_AT_ONCE) {
                for (f, frame) in group.iter().enumerate() {
                    for (i, v) in values.iter_mut().enumerate() {
                        v[f] = frame[stream_at + i];
                    }
                }
                let mut best_lanes = [f32x8::splat(f32::NEG_INFINITY); FRAMES_AT_ONCE];
                for block in 0..blocks {
                    // (diff * diff) * (iv / 2) rounds as (diff / 2 * diff) * iv did: halving is exact.
                    let acc = frames_against_block(
                        model.log_norm_lanes[k][block],
                        &model.means[k][block * d..(block + 1) * d],
                        &model.half_inv_vars[k][block * d..(block + 1) * d],
                        &values,
                    );
                    for (f, acc) in acc.iter().enumerate() {
                        log_like[f * blocks + block] = *acc;
                        best_lanes[f] = best_lanes[f].max(*acc);
                    }
                }
                for (f, frame) in group.iter().enumerate() {
                    let o = &frame[stream_at..stream_at + d];
                    let best = best_lanes[f].to_array().into_iter().fold(f32::NEG_INFINITY, f32::max);
                    // Only the Gaussians whose share can reach MIN_SHARE count.
                    let floor = best + MIN_SHARE.ln();
                    near.clear();
                    for (block, ll) in log_like[f * blocks..(f + 1) * blocks].iter().enumerate() {
                        let mut lanes = ll.simd_ge(f32x8::splat(floor)).to_bitmask();
                        let values = ll.to_array();
                        while lanes != 0 {
                            let lane = lanes.trailing_zeros() as usize;
                            lanes &= lanes - 1;
                            let g = block * 8 + lane;
                            if g < n {
                                near.push((g, (values[lane] - best).exp()));
                            }
                        }
                    }
                    let total: f32 = near.iter().map(|(_, share)| share).sum();
                    for &(g, share) in &near {
                        let gamma = share / total;
                        if gamma < MIN_SHARE {
                            continue;
                        }
                        self.occupancy[k][g] += f64::from(gamma);
                        for (sum, x) in self.sums[k][g * d..(g + 1) * d].iter_mut().zip(o) {
                            *sum += f64::from(gamma * x);
                        }
                        for (sq, x) in self.squares[k][g * d..(g + 1) * d].iter_mut().zip(o) {
                            *sq += f64::from(gamma * x * x);
                        }
                    }
                }
            }
            stream_at += d;
        }
    }

    /// Adds what `other` gathered (for the same model).
    pub fn merge(&mut self, other: &MllrStats) {
        for (a, b) in self.occupancy.iter_mut().flatten().zip(other.occupancy.iter().flatten()) {
            *a += b;
        }
        for (a, b) in self.sums.iter_mut().flatten().zip(other.sums.iter().flatten()) {
            *a += b;
        }
        for (a, b) in self.squares.iter_mut().flatten().zip(other.squares.iter().flatten()) {
            *a += b;
        }
        self.frames += other.frames;
    }

    /// The transform: each row of A and b is the weighted least-squares fit of the frames to
    /// the means it maps (the maximum-likelihood MLLR row for diagonal covariances), pulled
    /// towards the identity with the weight of `prior_frames` frames, so that little audio
    /// moves the model little; then each dimension's variance scale, the frames' spread about
    /// the moved means, pulled towards 1 the same way. The rows (one per stream and dimension,
    /// each independent of the others) are shared among up to `threads` threads.
    pub fn estimate(&self, model: &Gaussians, prior_frames: f64, threads: usize) -> Mllr {
        let mut mllr = Mllr::identity(&model.stream_dims);
        // (stream, dimension, the stream's total occupancy) for the streams with frames.
        let rows: Vec<(usize, usize, f64)> = (model.stream_dims.iter().enumerate())
            .map(|(k, &d)| (k, d, self.occupancy[k].iter().sum::<f64>()))
            .filter(|&(_, _, total)| total > 0.0)
            .flat_map(|(k, d, total)| (0..d).map(move |i| (k, i, total)))
            .collect();
        let per_thread = rows.len().div_ceil(threads.max(1)).max(1);
        let estimated: Vec<Row> = std::thread::scope(|scope| {
            let parts: Vec<_> = rows
                .chunks(per_thread)
                .map(|part| {
                    scope.spawn(move || {
                        part.iter()
                            .map(|&(k, i, total)| self.estimate_row(model, k, i, total, prior_frames))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            // A worker's panic is a bug here, not a row left unestimated.
            parts
                .into_iter()
                .flat_map(|part| part.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
                .collect()
        });
        for Row { stream: k, dim: i, mean, variance_scale } in estimated {
            if let Some((b, a)) = mean {
                mllr.b[k][i] = b;
                mllr.a[k][i] = a;
            }
            mllr.h[k][i] = variance_scale;
        }
        mllr
    }

    /// Row `i` of stream `k`'s transform, `total` the stream's occupancy (above 0).
    fn estimate_row(&self, model: &Gaussians, k: usize, i: usize, total: f64, prior_frames: f64) -> Row {
        let d = model.stream_dims[k];
        let occupancy = &self.occupancy[k];
        let n = d + 1; // unknowns [b_i, A_i0 .. A_i(d-1)], regressors [1, mean]
        let n_gauss = occupancy.len();
        let means = &model.means64[k];
        let mean = |j: usize| &means[j * n_gauss..(j + 1) * n_gauss];
        let mut weighted_means = vec![0.0f64; d * n_gauss];
        let ones = vec![1.0f64; n_gauss];
        // Row i weighs each Gaussian by its occupancy over its variance in dimension i.
        let inv_var = &model.inv_vars64[k][i * n_gauss..(i + 1) * n_gauss];
        let w: Vec<f64> = occupancy.iter().zip(inv_var).map(|(g, v)| g * v).collect();
        let wo: Vec<f64> = (0..n_gauss).map(|g| self.sums[k][g * d + i] * inv_var[g]).collect();
        for j in 0..d {
            for ((out, wg), m) in weighted_means[j * n_gauss..(j + 1) * n_gauss].iter_mut().zip(&w).zip(mean(j)) {
                *out = wg * m;
            }
        }
        let weighted = |j: usize| &weighted_means[j * n_gauss..(j + 1) * n_gauss];
        let mut g = vec![0.0f64; n * n];
        let mut rhs = vec![0.0f64; n];
        g[0] = dot(&w, &ones);
        rhs[0] = dot(&wo, &ones);
        for r in 1..n {
            g[r] = dot(weighted(r - 1), &ones);
            g[r * n] = g[r];
            rhs[r] = dot(&wo, mean(r - 1));
            for c in r..n {
                g[r * n + c] = dot(weighted(r - 1), mean(c - 1));
                g[c * n + r] = g[r * n + c];
            }
        }
        // The prior: `prior_frames` frames' worth of the data's own diagonal, for the
        // identity row (A_ii = 1, the rest 0).
        let scale = prior_frames / total;
        for r in 0..n {
            let w = scale * g[r * n + r].max(1e-6);
            g[r * n + r] += w;
            if r == i + 1 {
                rhs[r] += w;
            }
        }
        let solved = solve_spd(&g, &rhs).map(|x| (x[0], x[1..].to_vec()));
        // The variance's scale: the dimension's spread of the frames about the moved means, in
        // units of the model's variances, with `prior_frames` frames of no change.
        let identity: Vec<f64>;
        let (b, a) = match &solved {
            Some((b, a)) => (*b, a.as_slice()),
            None => {
                identity = (0..d).map(|j| if j == i { 1.0 } else { 0.0 }).collect();
                (0.0, identity.as_slice())
            }
        };
        let mut spread = 0.0;
        for (gauss, &gamma) in occupancy.iter().enumerate() {
            if gamma <= 0.0 {
                continue;
            }
            let moved: f64 = b + a.iter().enumerate().map(|(j, a)| a * mean(j)[gauss]).sum::<f64>();
            let (s1, s2) = (self.sums[k][gauss * d + i], self.squares[k][gauss * d + i]);
            spread += model.inv_vars64[k][i * n_gauss + gauss] * (s2 - 2.0 * moved * s1 + moved * moved * gamma);
        }
        let variance_scale = (spread.max(0.0) + prior_frames) / (total + prior_frames);
        Row { stream: k, dim: i, mean: solved, variance_scale }
    }
}

/// One row of an estimated transform ([`MllrStats::estimate`]).
struct Row {
    stream: usize,
    dim: usize,
    /// The offset and the row of A; None when the system cannot be solved (the row is then
    /// left as the identity's).
    mean: Option<(f64, Vec<f64>)>,
    /// The dimension's variance scale.
    variance_scale: f64,
}

#[cfg(test)]
mod tests;
