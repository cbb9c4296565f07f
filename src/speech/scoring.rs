//! The acoustic scores of the model's senones, computed here instead of inside PocketSphinx:
//! the same phonetically tied model (one codebook of Gaussians per base phone, each senone a
//! mixture over its phone's codebook), the same integer log arithmetic (sphinxbase's own
//! tables), written in PocketSphinx's senone dump format for `Decoder::decode_scores`. Owns
//! reading the model's mixture weights (`sendump`) and phone definitions (`mdef`), and the
//! scores. Only the codebooks of the phones a search can use are scored: a forced alignment
//! needs a third to a half of them, and these frames are scored on several cores at once,
//! where the decoder scores one frame at a time on one.

use super::adapt::{AdaptError, read_gaussian_file};
use super::sphinx::LogMath;
use std::path::Path;

/// The Gaussians kept per codebook and stream for a senone's score (PocketSphinx's `-topn`).
const TOP_N: usize = 4;

/// The worst a Gaussian's score may be below the frame's best, in shifted units
/// (PocketSphinx's `MAX_NEG_ASCR`).
const MAX_NEG_SCORE: i32 = 96;

/// The score of a senone that was not computed (PocketSphinx's `SENSCR_DUMMY`).
const DUMMY_SCORE: i16 = 0x7fff;

/// The smallest variance used (PocketSphinx's default `-varfloor`).
const VARIANCE_FLOOR: f32 = 1e-4;

/// A phonetically tied acoustic model, laid out for scoring.
pub struct SenoneModel {
    stream_dims: Vec<usize>,
    n_density: usize,
    n_codebooks: usize,
    n_senones: usize,
    /// Per stream: `[codebook][dim][density]` means.
    means: Vec<Vec<f32>>,
    /// Per stream: the same layout, `1 / (2 var)` in log units, as the decoder precomputes it.
    precisions: Vec<Vec<f32>>,
    /// Per stream: `[codebook][density]` log normalisers.
    dets: Vec<Vec<f32>>,
    /// Per codebook: its senones.
    senones_of: Vec<Vec<u32>>,
    /// Per codebook, stream and density: the mixture weights of its senones (negated logs in
    /// shifted units), in the order of `senones_of`.
    weights: Vec<Vec<u8>>,
    /// The base phones' names, by codebook.
    phone_names: Vec<String>,
    add_table: [u8; 256],
    mdef_path: String,
}

/// Which codebooks (base phones) a search can use.
#[derive(Clone, Debug, PartialEq)]
pub struct Codebooks(Vec<bool>);

fn format_error(path: &Path, what: &str) -> AdaptError {
    AdaptError::Format { path: path.display().to_string(), what: what.to_string() }
}

fn read(path: &Path) -> Result<Vec<u8>, AdaptError> {
    std::fs::read(path).map_err(|source| AdaptError::Io { path: path.display().to_string(), source })
}

/// A little-endian reader over a model file, each failure naming the file.
struct Bytes<'a> {
    bytes: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl Bytes<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], AdaptError> {
        let out = self.bytes.get(self.at..self.at + n).ok_or_else(|| format_error(self.path, "truncated"))?;
        self.at += n;
        Ok(out)
    }
    fn i32(&mut self) -> Result<i32, AdaptError> {
        let b = self.take(4)?;
        Ok(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn count(&mut self, max: i32) -> Result<usize, AdaptError> {
        let n = self.i32()?;
        if !(0..=max).contains(&n) {
            return Err(format_error(self.path, "implausible count"));
        }
        Ok(n as usize)
    }
}

/// The binary phone definitions (`mdef`, "BMDF"): the base phones' names and, per senone, its
/// base phone (its codebook).
fn read_mdef(path: &Path) -> Result<(Vec<String>, Vec<i32>), AdaptError> {
    let bytes = read(path)?;
    let mut r = Bytes { bytes: &bytes, at: 0, path };
    if r.take(4)? != b"BMDF" {
        return Err(format_error(path, "not a binary model definition (BMDF), or not little-endian"));
    }
    let _version = r.i32()?;
    let description = r.count(1 << 20)?;
    r.take(description.div_ceil(4) * 4)?;
    let n_ci = r.count(255)?;
    let n_phone = r.count(1 << 24)?;
    let n_emit = r.count(16)?;
    let _n_ci_sen = r.i32()?;
    let n_sen = r.count(1 << 20)?;
    let _n_tmat = r.i32()?;
    let n_sseq = r.count(1 << 24)?;
    let _n_ctx = r.i32()?;
    let n_cd_tree = r.count(1 << 24)?;
    let _sil = r.i32()?;
    if n_emit == 0 {
        return Err(format_error(path, "phones with different numbers of states are not supported"));
    }
    let start = r.at;
    let mut names = Vec::with_capacity(n_ci);
    for _ in 0..n_ci {
        let end = bytes[r.at..].iter().position(|b| *b == 0).ok_or_else(|| format_error(path, "truncated"))?;
        names.push(String::from_utf8_lossy(&bytes[r.at..r.at + end]).into_owned());
        r.at += end + 1;
    }
    r.at = start + (r.at - start).div_ceil(4) * 4;
    r.take(n_cd_tree * 8)?;
    let mut phones = Vec::with_capacity(n_phone);
    for _ in 0..n_phone {
        let ssid = r.count(n_sseq as i32 - 1)?;
        let _tmat = r.i32()?;
        let attr = r.take(4)?;
        phones.push((ssid, attr[1]));
    }
    // The senone sequences, after their count.
    if r.count(1 << 28)? != n_sseq * n_emit {
        return Err(format_error(path, "the senone sequences' count does not match"));
    }
    let sseq = r.take(n_sseq * n_emit * 2)?.to_vec();
    let mut sen2cb = vec![-1i32; n_sen];
    for (p, &(ssid, base)) in phones.iter().enumerate() {
        let ci = if p < n_ci { p } else { usize::from(base) };
        if ci >= n_ci {
            return Err(format_error(path, "a triphone's base phone is out of range"));
        }
        for state in 0..n_emit {
            let at = (ssid * n_emit + state) * 2;
            let sen = usize::from(u16::from_le_bytes([sseq[at], sseq[at + 1]]));
            let slot = sen2cb.get_mut(sen).ok_or_else(|| format_error(path, "a senone is out of range"))?;
            if *slot == -1 {
                *slot = ci as i32;
            }
        }
    }
    Ok((names, sen2cb))
}

/// The 8-bit mixture weights (`sendump`): `[stream][density][senone]`.
fn read_sendump(path: &Path, n_streams: usize, n_density: usize, n_sen: usize) -> Result<Vec<u8>, AdaptError> {
    let bytes = read(path)?;
    let mut r = Bytes { bytes: &bytes, at: 0, path };
    let mut clusters = 0;
    let mut first = true;
    loop {
        let n = r.count(999)?;
        if n == 0 && !first {
            break;
        }
        let line = String::from_utf8_lossy(r.take(n)?).trim_end_matches('\0').to_string();
        if let Some(v) = line.strip_prefix("cluster_count ") {
            clusters = v.trim().parse().unwrap_or(0);
        }
        first = false;
    }
    if clusters != 0 {
        return Err(format_error(path, "clustered (4-bit) mixture weights are not supported"));
    }
    let rows = r.count(1 << 20)?;
    let cols = r.count(1 << 24)?;
    if rows != n_density || cols < n_sen {
        return Err(format_error(path, "its dimensions differ from the model's"));
    }
    let mut out = Vec::with_capacity(n_streams * n_density * n_sen);
    for _ in 0..n_streams * n_density {
        out.extend_from_slice(&r.take(cols)?[..n_sen]);
    }
    Ok(out)
}

impl SenoneModel {
    /// The model in `dir` (`means`, `variances`, `sendump`, `mdef`), its scores rounded by
    /// `math` as the decoder rounds them.
    pub fn read(dir: &Path, math: &LogMath) -> Result<SenoneModel, AdaptError> {
        let (n_codebooks, stream_dims, n_density, means_in) = read_gaussian_file(&dir.join("means"))?;
        let (v_cb, v_dims, v_density, vars_in) = read_gaussian_file(&dir.join("variances"))?;
        if (v_cb, &v_dims, v_density) != (n_codebooks, &stream_dims, n_density) {
            return Err(format_error(&dir.join("variances"), "its dimensions differ from the means'"));
        }
        let mdef_path = dir.join("mdef");
        let (phone_names, sen2cb) = read_mdef(&mdef_path)?;
        if phone_names.len() != n_codebooks {
            return Err(format_error(&mdef_path, "not one codebook per base phone (not a tied-phone model)"));
        }
        let n_senones = sen2cb.len();
        let mixw = read_sendump(&dir.join("sendump"), stream_dims.len(), n_density, n_senones)?;
        let frame_dims: usize = stream_dims.iter().sum();
        let mut means: Vec<Vec<f32>> = stream_dims.iter().map(|&d| vec![0.0; n_codebooks * d * n_density]).collect();
        let mut precisions = means.clone();
        let mut dets: Vec<Vec<f32>> = vec![vec![0.0; n_codebooks * n_density]; stream_dims.len()];
        for cb in 0..n_codebooks {
            let mut at = cb * n_density * frame_dims;
            for (k, &d) in stream_dims.iter().enumerate() {
                for m in 0..n_density {
                    let mut det = 0.0f32;
                    for i in 0..d {
                        let var = vars_in[at + i].max(VARIANCE_FLOOR);
                        let to = (cb * d + i) * n_density + m;
                        means[k][to] = means_in[at + i];
                        det += math.log(1.0 / (f64::from(var) * 2.0 * std::f64::consts::PI).sqrt()) as f32;
                        precisions[k][to] = math.ln_to_log(1.0 / (f64::from(var) * 2.0)) as f32;
                    }
                    dets[k][cb * n_density + m] = det;
                    at += d;
                }
            }
        }
        let mut senones_of = vec![Vec::new(); n_codebooks];
        for (sen, &cb) in sen2cb.iter().enumerate() {
            if cb >= 0 {
                senones_of[cb as usize].push(sen as u32);
            }
        }
        let weights = senones_of
            .iter()
            .map(|senones| {
                let mut w = Vec::with_capacity(stream_dims.len() * n_density * senones.len());
                for k in 0..stream_dims.len() {
                    for m in 0..n_density {
                        let row = &mixw[(k * n_density + m) * n_senones..][..n_senones];
                        w.extend(senones.iter().map(|&s| row[s as usize]));
                    }
                }
                w
            })
            .collect();
        Ok(SenoneModel {
            stream_dims,
            n_density,
            n_codebooks,
            n_senones,
            means,
            precisions,
            dets,
            senones_of,
            weights,
            phone_names,
            add_table: math.add_table(),
            mdef_path: mdef_path.display().to_string(),
        })
    }

    /// Values a feature frame has (all streams).
    pub fn frame_dims(&self) -> usize {
        self.stream_dims.iter().sum()
    }

    /// Senones of the model.
    pub fn senones(&self) -> usize {
        self.n_senones
    }

    /// Every codebook.
    pub fn all_codebooks(&self) -> Codebooks {
        Codebooks(vec![true; self.n_codebooks])
    }

    /// The codebooks of the base phones named in `phones` (ARPAbet, any case), with those of
    /// silence and the noise fillers (names starting with `+`), which every search may use.
    pub fn codebooks_of<'p>(&self, phones: impl IntoIterator<Item = &'p str>) -> Codebooks {
        let mut used: Vec<bool> = self.phone_names.iter().map(|n| n == "SIL" || n.starts_with('+')).collect();
        for p in phones {
            if let Some(i) = self.phone_names.iter().position(|n| n.eq_ignore_ascii_case(p)) {
                used[i] = true;
            }
        }
        Codebooks(used)
    }

    /// The senone scores of `features` (`frame_dims()` values a frame) for the senones of
    /// `codebooks`, frame by frame on up to `threads` threads, in PocketSphinx's senone dump
    /// format; the other senones are marked as not computed. Every frame holds every senone
    /// (2 bytes each): the decoder then reads a frame at once, where a frame of only the
    /// computed senones would be read score by score.
    pub fn score_dump(&self, features: &[f32], codebooks: &Codebooks, threads: usize) -> Vec<u8> {
        let dims = self.frame_dims().max(1);
        let frames = features.len() / dims;
        let active: Vec<usize> = (0..self.n_codebooks).filter(|&c| codebooks.0.get(c) == Some(&true)).collect();
        let mut computed = vec![false; self.n_senones];
        for &cb in &active {
            for &sen in &self.senones_of[cb] {
                computed[sen as usize] = true;
            }
        }
        let mut dump = format!(
            "s3\nversion 0.1\nmdef_file {}\nn_sen {}\nlogbase {:.6}\nendhdr\n",
            self.mdef_path,
            self.n_senones,
            super::sphinx::LOG_BASE
        )
        .into_bytes();
        dump.extend_from_slice(&0x1122_3344u32.to_le_bytes());
        let header = dump.len();
        let record = 2 + 2 * self.n_senones;
        dump.resize(header + frames * record, 0);
        let threads = threads.clamp(1, 16).min(frames.max(1));
        let per_thread = frames.div_ceil(threads).max(1);
        std::thread::scope(|scope| {
            for (t, chunk) in dump[header..].chunks_mut(per_thread * record).enumerate() {
                let active = &active;
                let computed = &computed;
                scope.spawn(move || {
                    let mut scores = vec![0i32; self.n_senones];
                    let mut work = FrameWork::default();
                    for (f, out) in chunk.chunks_mut(record).enumerate() {
                        let frame = &features[(t * per_thread + f) * dims..][..dims];
                        let best = self.score_frame(frame, active, &mut scores, &mut work);
                        out[..2].copy_from_slice(&(self.n_senones as i16).to_le_bytes());
                        for ((o, &s), &c) in out[2..].chunks_exact_mut(2).zip(&scores).zip(computed) {
                            let s =
                                if c { (s - best).clamp(0, i32::from(DUMMY_SCORE) - 1) as i16 } else { DUMMY_SCORE };
                            o.copy_from_slice(&s.to_le_bytes());
                        }
                    }
                });
            }
        });
        dump
    }

    /// One frame's scores of the senones of `active` codebooks, into `scores` (by senone; the
    /// others are left as they are); returns the best of them.
    fn score_frame(&self, frame: &[f32], active: &[usize], scores: &mut [i32], work: &mut FrameWork) -> i32 {
        let n = self.n_density;
        let streams = self.stream_dims.len();
        // Per active codebook and stream: its best Gaussians (density, score), and per stream
        // the best of all, which the scores are counted down from.
        work.top.clear();
        work.d.resize(n, 0.0);
        let mut norms = vec![i32::MIN; streams];
        for &cb in active {
            let mut at = 0;
            for (k, &dims) in self.stream_dims.iter().enumerate() {
                let obs = &frame[at..at + dims];
                at += dims;
                let d = &mut work.d;
                d.copy_from_slice(&self.dets[k][cb * n..(cb + 1) * n]);
                for (i, x) in obs.iter().enumerate() {
                    let base = (cb * dims + i) * n;
                    let (means, precisions) = (&self.means[k][base..base + n], &self.precisions[k][base..base + n]);
                    for ((d, m), p) in d.iter_mut().zip(means).zip(precisions) {
                        let diff = x - m;
                        *d -= (diff * diff) * p;
                    }
                }
                // The decoder truncates each score to an integer before ranking them.
                work.rounded.clear();
                work.rounded.extend(d.iter().map(|&v| v as i32));
                let mut best = [(0usize, i32::MIN); TOP_N];
                for (g, &v) in work.rounded.iter().enumerate() {
                    if v > best[TOP_N - 1].1 {
                        let mut j = TOP_N - 1;
                        while j > 0 && v > best[j - 1].1 {
                            best[j] = best[j - 1];
                            j -= 1;
                        }
                        best[j] = (g, v);
                    }
                }
                norms[k] = norms[k].max(best[0].1 >> super::sphinx::SCORE_SHIFT);
                work.top.push(best);
            }
        }
        // Per senone and stream: the log-sum of its best Gaussians' scores plus their mixture
        // weights; the senone's score is the sum over the streams.
        let mut best_score = i32::MAX;
        for (a, &cb) in active.iter().enumerate() {
            let senones = &self.senones_of[cb];
            let count = senones.len();
            let weights = &self.weights[cb];
            work.total.clear();
            work.total.resize(count, 0);
            for (k, norm) in norms.iter().enumerate() {
                let best = &work.top[a * streams + k];
                let shifted = |raw: i32| (norm - (raw >> super::sphinx::SCORE_SHIFT)).min(MAX_NEG_SCORE);
                let row = |g: usize| &weights[(k * n + g) * count..][..count];
                work.density.clear();
                let first = shifted(best[0].1);
                work.density.extend(row(best[0].0).iter().map(|&w| i32::from(w) + first));
                for &(g, raw) in &best[1..] {
                    let score = shifted(raw);
                    for (fden, &w) in work.density.iter_mut().zip(row(g)) {
                        let value = i32::from(w) + score;
                        let (diff, low) = if *fden > value { (*fden - value, value) } else { (value - *fden, *fden) };
                        *fden = low - i32::from(self.add_table[diff.min(255) as usize]);
                    }
                }
                for (t, fden) in work.total.iter_mut().zip(&work.density) {
                    *t += fden;
                }
            }
            for (&sen, &t) in senones.iter().zip(&work.total) {
                best_score = best_score.min(t);
                scores[sen as usize] = t;
            }
        }
        best_score
    }
}

/// Scratch space of [`SenoneModel::score_frame`], kept between frames.
#[derive(Default)]
struct FrameWork {
    d: Vec<f32>,
    rounded: Vec<i32>,
    top: Vec<[(usize, i32); TOP_N]>,
    density: Vec<i32>,
    total: Vec<i32>,
}
