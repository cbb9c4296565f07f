//! The acoustic scores of the model's senones, computed here instead of inside PocketSphinx:
//! the same phonetically tied model (one codebook of Gaussians per base phone, each senone a
//! mixture over its phone's codebook), the same integer log arithmetic (sphinxbase's own
//! tables), written in PocketSphinx's senone dump format for `Decoder::decode_scores_from`. Owns
//! reading the model's mixture weights (`sendump`) and phone definitions (`mdef`), and the
//! scores. Only the codebooks of the phones a search can use are scored (a sentence's
//! alignment names about half of them; a long file's window of transcript nearly all), and
//! the frames are scored on several cores at once, where the decoder scores one frame at a
//! time on one.

use super::adapt::{
    AdaptError, FRAMES_AT_ONCE as GROUP_FRAMES, Mllr, ModelParameters, VARIANCE_FLOOR, format_error,
    frames_against_block, read,
};
use super::sphinx::LogMath;
use std::borrow::Cow;
use std::path::Path;
use std::sync::Arc;
use wide::{f32x8, i16x8};

/// The Gaussians kept per codebook and stream for a senone's score (PocketSphinx's `-topn`).
const TOP_N: usize = 4;

/// The Gaussians kept per codebook and stream for [`Mixture::Wide`]: more than the decoder's
/// four place boundaries better, and sixteen summed in floating point cost little more.
const WIDE_TOP_N: usize = 16;

// `write_scores_top` tells the two mixtures apart by their Gaussian counts.
const _: () = assert!(WIDE_TOP_N != TOP_N, "the wide mixture must keep a different number of Gaussians");

/// The scores' unit in nats (natural log): [`super::sphinx::SCORE_SHIFT`] bits of log base
/// [`super::sphinx::LOG_BASE`].
fn score_unit_nats() -> f64 {
    f64::from(1u32 << super::sphinx::SCORE_SHIFT) * super::sphinx::LOG_BASE.ln()
}

/// How a senone's score is made from its codebook's Gaussians.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mixture {
    /// As PocketSphinx scores it: the best [`TOP_N`] Gaussians per stream, log-added in its
    /// integer arithmetic, so that a search fed these scores finds what it finds scoring the
    /// audio itself.
    Decoder,
    /// More of the mixture: the best [`WIDE_TOP_N`] Gaussians per stream, their likelihoods
    /// summed in floating point. Closer to the model's true likelihood; for the aligner.
    Wide,
}

/// The worst a Gaussian's score may be below the frame's best, in shifted units
/// (PocketSphinx's `MAX_NEG_ASCR`).
const MAX_NEG_SCORE: i32 = 96;

/// The frames scored and written at a time by [`SenoneModel::write_scores`]: 0.16 s of audio
/// at the aligner's 200 frames a second, 330 KB of scores.
pub const BLOCK_FRAMES: usize = 32;

/// The score of a senone that was not computed (PocketSphinx's `SENSCR_DUMMY`).
const DUMMY_SCORE: i16 = 0x7fff;

/// A phonetically tied acoustic model, laid out for scoring.
pub struct SenoneModel {
    stream_dims: Vec<usize>,
    n_density: usize,
    n_codebooks: usize,
    n_senones: usize,
    /// Per stream: `[codebook][block of 8 densities][dim]` means.
    means: Vec<Vec<f32x8>>,
    /// Per stream: the same layout, `1 / (2 var)` in log units, as the decoder precomputes it.
    precisions: Vec<Vec<f32x8>>,
    /// Per stream: `[codebook][block of 8 densities]` log normalisers.
    dets: Vec<Vec<f32x8>>,
    /// The Gaussians as the model files hold them, for [`SenoneModel::adapted`].
    parameters: Arc<ModelParameters>,
    /// Per codebook: its senones.
    senones_of: Arc<Vec<Vec<u32>>>,
    /// Per codebook, stream and density: the mixture weights of its senones (negated logs in
    /// shifted units), in the order of `senones_of`, eight senones a lane (the last lane
    /// padded).
    weights: Arc<Vec<Vec<i16x8>>>,
    /// `weights` as linear factors, for [`Mixture::Wide`], made when first used.
    linear_weights: Arc<std::sync::OnceLock<Vec<Vec<f32x8>>>>,
    /// The senones of each phone and triphone.
    triphones: Arc<Triphones>,
    /// The base phones' names, by codebook.
    phone_names: Arc<Vec<String>>,
    /// The log-add table as its steps: `table[d]` is how many of these exceed `d` (the table
    /// falls from at most 8 to 0), so that a log-add needs no table lookup.
    add_steps: [i32; MAX_ADD_STEPS],
    mdef_path: String,
}

/// Which codebooks (base phones) a search can use.
#[derive(Clone, Debug, PartialEq)]
pub struct Codebooks {
    used: Vec<bool>,
    /// The senones of the used codebooks that are scored, by senone; None for all of them.
    senones: Option<Vec<bool>>,
}

impl Codebooks {
    /// How many are used.
    pub fn count(&self) -> usize {
        self.used.iter().filter(|u| **u).count()
    }

    /// How many codebooks the model has.
    pub fn len(&self) -> usize {
        self.used.len()
    }

    /// Whether the model has none.
    pub fn is_empty(&self) -> bool {
        self.used.is_empty()
    }

    /// How many senones are scored, of the `model`'s.
    pub fn senones(&self, model: &SenoneModel) -> usize {
        match &self.senones {
            Some(mask) => mask.iter().filter(|s| **s).count(),
            None => (0..model.n_codebooks).filter(|&c| self.used[c]).map(|c| model.senones_of[c].len()).sum(),
        }
    }
}

/// What is scored of one codebook: its senones that are wanted, and their mixture weights laid
/// out as [`SenoneModel`]'s (`weights`, and `linear` for [`Mixture::Wide`], else empty),
/// borrowed from the model when every senone is wanted.
struct Book<'a> {
    cb: usize,
    senones: Cow<'a, [u32]>,
    weights: Cow<'a, [i16x8]>,
    linear: Cow<'a, [f32x8]>,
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
fn read_mdef(path: &Path) -> Result<(Vec<String>, Vec<i32>, Triphones), AdaptError> {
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
        phones.push((ssid, [attr[0], attr[1], attr[2], attr[3]]));
    }
    // The senone sequences, after their count.
    if r.count(1 << 28)? != n_sseq * n_emit {
        return Err(format_error(path, "the senone sequences' count does not match"));
    }
    let sseq = r.take(n_sseq * n_emit * 2)?.to_vec();
    let mut triphones = Triphones {
        ci: phones[..n_ci.min(phones.len())].iter().map(|&(ssid, _)| ssid as u32).collect(),
        by_context: phones.iter().skip(n_ci).map(|&(ssid, attr)| ([attr[1], attr[2], attr[3]], ssid as u32)).collect(),
        sequences: sseq.chunks_exact(2).map(|b| u16::from_le_bytes([b[0], b[1]])).collect(),
        states: n_emit,
    };
    triphones.by_context.sort_unstable();
    let mut sen2cb = vec![-1i32; n_sen];
    for (p, &(ssid, attr)) in phones.iter().enumerate() {
        let ci = if p < n_ci { p } else { usize::from(attr[1]) };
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
    Ok((names, sen2cb, triphones))
}

/// The senones of the model's phones: of each base phone alone, and of each triphone (base,
/// left and right context, as base phone numbers) in any of its word positions.
#[derive(Debug, Default)]
struct Triphones {
    /// Each base phone's senone sequence.
    ci: Vec<u32>,
    /// Each triphone's context and senone sequence, sorted by context; a context appears once
    /// per word position.
    by_context: Vec<([u8; 3], u32)>,
    /// The senone sequences, `states` senones each.
    sequences: Vec<u16>,
    states: usize,
}

impl Triphones {
    /// The senones of a senone sequence.
    fn sequence(&self, id: u32) -> impl Iterator<Item = u32> + '_ {
        self.sequences.iter().skip(id as usize * self.states).take(self.states).map(|&s| u32::from(s))
    }

    /// The senones of base phone `base` alone.
    fn base(&self, base: usize) -> impl Iterator<Item = u32> + '_ {
        self.ci.get(base).into_iter().flat_map(|&id| self.sequence(id))
    }

    /// The senones of the triphone `[base, left, right]` in every word position it has.
    fn senones(&self, context: [u8; 3]) -> impl Iterator<Item = u32> + '_ {
        let from = self.by_context.partition_point(|(c, _)| *c < context);
        self.by_context[from..].iter().take_while(move |(c, _)| *c == context).flat_map(|&(_, id)| self.sequence(id))
    }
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

/// Per stream, values eight Gaussians at a time.
type Lanes = Vec<Vec<f32x8>>;

/// The Gaussians of `parameters` laid out for scoring (per stream: means and `1 / (2 var)` in
/// log units as `[codebook][block of 8 densities][dim]`, log normalisers as `[codebook][block]`),
/// moved by `mllr` first if given.
fn gaussian_lanes(parameters: &ModelParameters, mllr: Option<&Mllr>, math: &LogMath) -> (Lanes, Lanes, Lanes) {
    let ModelParameters { n_codebooks, ref stream_dims, n_density, means: ref means_in, vars: ref vars_in } =
        *parameters;
    let frame_dims: usize = stream_dims.iter().sum();
    let blocks = n_density / 8;
    let mut means: Vec<Vec<[f32; 8]>> = stream_dims.iter().map(|&d| vec![[0.0; 8]; n_codebooks * blocks * d]).collect();
    let mut precisions = means.clone();
    let mut dets: Vec<Vec<[f32; 8]>> = vec![vec![[0.0; 8]; n_codebooks * blocks]; stream_dims.len()];
    for cb in 0..n_codebooks {
        let mut at = cb * n_density * frame_dims;
        for (k, &d) in stream_dims.iter().enumerate() {
            for m in 0..n_density {
                let (block, lane) = (cb * blocks + m / 8, m % 8);
                let mut det = 0.0f32;
                for i in 0..d {
                    let (mean, var) = match mllr {
                        None => (means_in[at + i], vars_in[at + i].max(VARIANCE_FLOOR)),
                        Some(t) => {
                            let moved =
                                t.b[k][i] + (0..d).map(|j| t.a[k][i][j] * f64::from(means_in[at + j])).sum::<f64>();
                            (moved as f32, ((f64::from(vars_in[at + i]) * t.h[k][i]) as f32).max(VARIANCE_FLOOR))
                        }
                    };
                    means[k][block * d + i][lane] = mean;
                    det += math.log(1.0 / (f64::from(var) * 2.0 * std::f64::consts::PI).sqrt()) as f32;
                    precisions[k][block * d + i][lane] = math.ln_to_log(1.0 / (f64::from(var) * 2.0)) as f32;
                }
                dets[k][block][lane] = det;
                at += d;
            }
        }
    }
    let lanes =
        |v: Vec<Vec<[f32; 8]>>| -> Lanes { v.into_iter().map(|s| s.into_iter().map(f32x8::new).collect()).collect() };
    (lanes(means), lanes(precisions), lanes(dets))
}

impl SenoneModel {
    /// The model in `dir` (`means`, `variances`, `sendump`, `mdef`), its scores rounded by
    /// `math` as the decoder rounds them.
    pub fn read(dir: &Path, math: &LogMath) -> Result<SenoneModel, AdaptError> {
        let parameters = ModelParameters::read(dir)?;
        let (n_codebooks, n_density) = (parameters.n_codebooks, parameters.n_density);
        let stream_dims = parameters.stream_dims.clone();
        let mdef_path = dir.join("mdef");
        let (phone_names, sen2cb, triphones) = read_mdef(&mdef_path)?;
        if phone_names.len() != n_codebooks {
            return Err(format_error(&mdef_path, "not one codebook per base phone (not a tied-phone model)"));
        }
        let n_senones = sen2cb.len();
        if n_senones >= i16::MAX as usize {
            // The dump format counts a frame's senones in 16 bits.
            return Err(format_error(&mdef_path, "more senones than a senone dump can hold"));
        }
        let mixw = read_sendump(&dir.join("sendump"), stream_dims.len(), n_density, n_senones)?;
        if n_density % 8 != 0 {
            return Err(format_error(&dir.join("means"), "codebooks whose size is not a multiple of 8"));
        }
        let (means, precisions, dets) = gaussian_lanes(&parameters, None, math);
        let mut senones_of = vec![Vec::new(); n_codebooks];
        for (sen, &cb) in sen2cb.iter().enumerate() {
            if cb >= 0 {
                senones_of[cb as usize].push(sen as u32);
            }
        }
        let weights = senones_of
            .iter()
            .map(|senones| {
                let lanes = senones.len().div_ceil(8);
                let mut w = Vec::with_capacity(stream_dims.len() * n_density * lanes);
                for k in 0..stream_dims.len() {
                    for m in 0..n_density {
                        let row = &mixw[(k * n_density + m) * n_senones..][..n_senones];
                        for lane in senones.chunks(8) {
                            let mut v = [0i16; 8];
                            for (v, &s) in v.iter_mut().zip(lane) {
                                *v = i16::from(row[s as usize]);
                            }
                            w.push(i16x8::new(v));
                        }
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
            parameters: Arc::new(parameters),
            senones_of: Arc::new(senones_of),
            weights: Arc::new(weights),
            linear_weights: Arc::default(),
            phone_names: Arc::new(phone_names),
            triphones: Arc::new(triphones),
            add_steps: add_steps(&math.add_table())
                .ok_or_else(|| format_error(dir, "the log-add table is not a falling step table"))?,
            mdef_path: mdef_path.display().to_string(),
        })
    }

    /// This model with its Gaussians adapted to a voice by `mllr` as PocketSphinx adapts its
    /// own (`ps_update_mllr`): the means moved, the variances scaled and then floored. The
    /// mixture weights are shared.
    pub fn adapted(&self, mllr: &Mllr, math: &LogMath) -> SenoneModel {
        let (means, precisions, dets) = gaussian_lanes(&self.parameters, Some(mllr), math);
        SenoneModel {
            stream_dims: self.stream_dims.clone(),
            means,
            precisions,
            dets,
            parameters: Arc::clone(&self.parameters),
            senones_of: Arc::clone(&self.senones_of),
            weights: Arc::clone(&self.weights),
            linear_weights: Arc::clone(&self.linear_weights),
            phone_names: Arc::clone(&self.phone_names),
            triphones: Arc::clone(&self.triphones),
            mdef_path: self.mdef_path.clone(),
            ..*self
        }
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
        Codebooks { used: vec![true; self.n_codebooks], senones: None }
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
        Codebooks { used, senones: None }
    }

    /// The codebooks of the base phones of `contexts` (each `[base, left, right]`, ARPAbet
    /// names in any case, SIL for silence), with those of silence and the noise fillers; of the
    /// base phones' codebooks, only the senones that a search through these phones can reach
    /// are scored: those of each base phone alone, and of its triphones with these contexts,
    /// or silence instead of either, in any word position. That covers every phone that
    /// PocketSphinx's search takes for a phone in such a context, backing off as it does when
    /// the model lacks the triphone (`bin_mdef_phone_id_nearest`). A phone the model does not
    /// know is left out; an unknown context counts as silence.
    pub fn codebooks_in_contexts<'p>(&self, contexts: impl IntoIterator<Item = [&'p str; 3]>) -> Codebooks {
        let mut codebooks = self.codebooks_of([]);
        let mut mask = vec![false; self.n_senones];
        for (cb, used) in codebooks.used.iter().enumerate() {
            if *used {
                self.senones_of[cb].iter().for_each(|&s| mask[s as usize] = true);
            }
        }
        let id = |name: &str| self.phone_names.iter().position(|n| n.eq_ignore_ascii_case(name));
        let silence = id("SIL");
        for [base, left, right] in contexts {
            let Some(b) = id(base) else { continue };
            codebooks.used[b] = true;
            let mut mark = |senones: &mut dyn Iterator<Item = u32>| senones.for_each(|s| mask[s as usize] = true);
            mark(&mut self.triphones.base(b));
            let sides = |name: &str| [id(name).or(silence), silence];
            for l in sides(left).into_iter().flatten() {
                for r in sides(right).into_iter().flatten() {
                    let context = [b, l, r].map(|p| p as u8);
                    mark(&mut self.triphones.senones(context));
                }
            }
        }
        codebooks.senones = Some(mask);
        codebooks
    }

    /// The senone scores of `features` (`frame_dims()` values a frame) for the senones of
    /// `codebooks`, frame by frame on up to `threads` threads, in PocketSphinx's senone dump
    /// format, as one buffer ([`SenoneModel::write_scores`] into memory).
    #[cfg(test)]
    pub fn score_dump(&self, features: &[f32], codebooks: &Codebooks, mixture: Mixture, threads: usize) -> Vec<u8> {
        let mut dump = Vec::new();
        self.write_scores(features, codebooks, mixture, threads, &mut dump).expect("writing to memory does not fail");
        dump
    }

    /// Writes the senone scores of `features` (`frame_dims()` values a frame) for the senones
    /// of `codebooks` to `out` in PocketSphinx's senone dump format; the other senones are
    /// marked as not computed. Every frame holds every senone (2 bytes each): the decoder then
    /// reads a frame at once, where a frame of only the computed senones would be read score
    /// by score. Blocks of [`BLOCK_FRAMES`] frames are scored on up to `threads` threads and
    /// written in order as they are done, so that a reader (the decoder, `Decoder::decode_scores_from`) works
    /// on the first frames while the later ones are scored, and at most a few blocks are held
    /// at once. A write error ends the scoring and is returned.
    pub fn write_scores(
        &self,
        features: &[f32],
        codebooks: &Codebooks,
        mixture: Mixture,
        threads: usize,
        out: &mut dyn std::io::Write,
    ) -> std::io::Result<()> {
        match mixture {
            Mixture::Decoder => self.write_scores_top::<TOP_N>(features, codebooks, threads, out),
            Mixture::Wide => self.write_scores_top::<WIDE_TOP_N>(features, codebooks, threads, out),
        }
    }

    /// [`SenoneModel::write_scores`] from the best `N` Gaussians per codebook and stream:
    /// [`Mixture::Decoder`]'s arithmetic when `N` is [`TOP_N`], else [`Mixture::Wide`]'s.
    fn write_scores_top<const N: usize>(
        &self,
        features: &[f32],
        codebooks: &Codebooks,
        threads: usize,
        out: &mut dyn std::io::Write,
    ) -> std::io::Result<()> {
        let dims = self.frame_dims().max(1);
        let frames = features.len() / dims;
        let books = self.books(codebooks, N != TOP_N);
        let mut computed = vec![false; self.n_senones];
        for book in &books {
            for &sen in book.senones.iter() {
                computed[sen as usize] = true;
            }
        }
        let header = format!(
            "s3\nversion 0.1\nmdef_file {}\nn_sen {}\nlogbase {:.6}\nendhdr\n",
            self.mdef_path,
            self.n_senones,
            super::sphinx::LOG_BASE
        );
        out.write_all(header.as_bytes())?;
        out.write_all(&0x1122_3344u32.to_le_bytes())?;
        let record = 2 + 2 * self.n_senones;
        let blocks = frames.div_ceil(BLOCK_FRAMES);
        let threads = threads.clamp(1, 16).min(blocks.max(1));
        // Worker t scores blocks t, t + threads, ...; the blocks are taken from the workers in
        // turn, so they are written in order. Each worker runs at most two blocks ahead.
        std::thread::scope(|scope| {
            let receivers: Vec<_> = (0..threads)
                .map(|t| {
                    let (send, receive) = std::sync::mpsc::sync_channel::<Vec<u8>>(2);
                    let (books, computed) = (&books, &computed);
                    scope.spawn(move || {
                        let mut scores = vec![0i32; self.n_senones];
                        let mut work = FrameWork::<N>::default();
                        for block in (t..blocks).step_by(threads) {
                            let first = block * BLOCK_FRAMES;
                            let last = (first + BLOCK_FRAMES).min(frames);
                            let mut bytes = vec![0u8; (last - first) * record];
                            for (f, out) in (first..last).zip(bytes.chunks_exact_mut(record)) {
                                // The Gaussians are scored for a group of frames at once.
                                let in_group = (f - first) % GROUP_FRAMES;
                                if in_group == 0 {
                                    let group_end = (f + GROUP_FRAMES).min(last);
                                    self.group_block_scores(&features[f * dims..group_end * dims], books, &mut work);
                                }
                                let best = self.score_frame(in_group, books, &mut scores, &mut work);
                                out[..2].copy_from_slice(&(self.n_senones as i16).to_le_bytes());
                                for ((o, &s), &c) in out[2..].chunks_exact_mut(2).zip(&scores).zip(computed) {
                                    let s = if c {
                                        (s - best).clamp(0, i32::from(DUMMY_SCORE) - 1) as i16
                                    } else {
                                        DUMMY_SCORE
                                    };
                                    o.copy_from_slice(&s.to_le_bytes());
                                }
                            }
                            if send.send(bytes).is_err() {
                                return; // the writer stopped
                            }
                        }
                    });
                    receive
                })
                .collect();
            for block in 0..blocks {
                match receivers[block % threads].recv() {
                    Ok(bytes) => out.write_all(&bytes)?,
                    // A worker ended early: it panicked, and the scope passes that on.
                    Err(_) => break,
                }
            }
            // Dropping the receivers stops the workers if the writing stopped early.
            Ok(())
        })
    }

    /// What [`SenoneModel::write_scores`] scores of each codebook `codebooks` uses, with the
    /// linear weights when `wide`.
    fn books(&self, codebooks: &Codebooks, wide: bool) -> Vec<Book<'_>> {
        let n_rows = self.stream_dims.len() * self.n_density;
        (0..self.n_codebooks)
            .filter(|&cb| codebooks.used.get(cb) == Some(&true))
            .filter_map(|cb| {
                let all = &self.senones_of[cb];
                let Some(mask) = &codebooks.senones else {
                    let linear =
                        if wide { Cow::Borrowed(&self.linear_weights()[cb][..]) } else { Cow::Borrowed(&[][..]) };
                    return Some(Book {
                        cb,
                        senones: Cow::Borrowed(&all[..]),
                        weights: Cow::Borrowed(&self.weights[cb][..]),
                        linear,
                    });
                };
                let kept: Vec<usize> = (0..all.len()).filter(|&i| mask[all[i] as usize]).collect();
                if kept.is_empty() {
                    return None;
                }
                let (lanes_in, lanes) = (all.len().div_ceil(8), kept.len().div_ceil(8));
                let mut weights = Vec::with_capacity(n_rows * lanes);
                for row in self.weights[cb].chunks_exact(lanes_in) {
                    for lane in kept.chunks(8) {
                        let mut v = [0i16; 8];
                        for (v, &i) in v.iter_mut().zip(lane) {
                            *v = row[i / 8].to_array()[i % 8];
                        }
                        weights.push(i16x8::new(v));
                    }
                }
                let linear = if wide { weights.iter().map(|&w| self.linear_lane(w)).collect() } else { Vec::new() };
                let senones = kept.iter().map(|&i| all[i]).collect::<Vec<u32>>();
                Some(Book {
                    cb,
                    senones: Cow::Owned(senones),
                    weights: Cow::Owned(weights),
                    linear: Cow::Owned(linear),
                })
            })
            .collect()
    }

    /// The Gaussians' scores of every block of `books`' codebooks, in every stream, for the
    /// (at most [`GROUP_FRAMES`]) frames of `features`, into `work.group_scores` as
    /// `[frame][book][stream][block]`: each block of eight is read once for all the frames.
    /// Each score is summed dimension by dimension in the decoder's order, then truncated to an
    /// integer, as the decoder ranks them.
    fn group_block_scores<const N: usize>(&self, features: &[f32], books: &[Book], work: &mut FrameWork<N>) {
        let dims = self.frame_dims().max(1);
        let frames = (features.len() / dims).min(GROUP_FRAMES);
        let blocks = self.n_density / 8;
        let per_frame = books.len() * self.stream_dims.len() * blocks;
        // Every score the group's frames read is written below; only a change of size needs
        // the buffer touched first (clearing it would rewrite it all for every group).
        work.group_scores.resize(GROUP_FRAMES * per_frame, wide::i32x8::ZERO);
        // Per dimension, the frames' values side by side (frames past the last repeat it).
        let values: Vec<[f32; GROUP_FRAMES]> =
            (0..dims).map(|i| std::array::from_fn(|f| features[f.min(frames.saturating_sub(1)) * dims + i])).collect();
        for (a, book) in books.iter().enumerate() {
            let mut at = 0;
            for (k, &d) in self.stream_dims.iter().enumerate() {
                let values = &values[at..at + d];
                at += d;
                for b in 0..blocks {
                    let block = book.cb * blocks + b;
                    let acc = frames_against_block(
                        self.dets[k][block],
                        &self.means[k][block * d..][..d],
                        &self.precisions[k][block * d..][..d],
                        values,
                    );
                    let row = (a * self.stream_dims.len() + k) * blocks + b;
                    for (f, acc) in acc.iter().enumerate().take(frames) {
                        work.group_scores[f * per_frame + row] = acc.trunc_int();
                    }
                }
            }
        }
    }

    /// The scores of the senones of `books` for frame `in_group` of the group whose Gaussians
    /// [`SenoneModel::group_block_scores`] scored last, into `scores` (by senone; the others
    /// are left as they are); returns the best of them.
    fn score_frame<const N: usize>(
        &self,
        in_group: usize,
        books: &[Book],
        scores: &mut [i32],
        work: &mut FrameWork<N>,
    ) -> i32 {
        let n = self.n_density;
        let streams = self.stream_dims.len();
        let blocks = n / 8;
        let per_frame = books.len() * streams * blocks;
        // Per active codebook and stream: its best Gaussians (density, score), and per stream
        // the best of all, which the scores are counted down from.
        work.top.clear();
        let mut norms = vec![i32::MIN; streams];
        // Taken out while `work` lends its other buffers to the ranking, then put back.
        let group_scores = std::mem::take(&mut work.group_scores);
        for a in 0..books.len() {
            for (k, norm) in norms.iter_mut().enumerate() {
                let row = in_group * per_frame + (a * streams + k) * blocks;
                let rounded = &group_scores[row..row + blocks];
                let best = if N == TOP_N { Self::best_by_block(rounded) } else { Self::best_of_all(rounded, work) };
                let top = best.iter().map(|&(_, v)| v).max().unwrap_or(i32::MIN);
                *norm = (*norm).max(top >> super::sphinx::SCORE_SHIFT);
                work.top.push(best);
            }
        }
        work.group_scores = group_scores;
        if N != TOP_N {
            return self.wide_senone_scores(books, &norms, scores, work);
        }
        // Per senone and stream: the log-sum of its best Gaussians' scores plus their mixture
        // weights; the senone's score is the sum over the streams.
        let mut best_score = i32::MAX;
        let steps = self.add_steps.map(|s| i16x8::splat(s as i16));
        for (a, book) in books.iter().enumerate() {
            let senones = &book.senones;
            let lanes = senones.len().div_ceil(8);
            let weights = &book.weights;
            work.total.clear();
            work.total.resize(lanes, i16x8::ZERO);
            for (k, norm) in norms.iter().enumerate() {
                let best = &work.top[a * streams + k];
                let shifted =
                    |raw: i32| i16x8::splat((norm - (raw >> super::sphinx::SCORE_SHIFT)).min(MAX_NEG_SCORE) as i16);
                let row = |g: usize| &weights[(k * n + g) * lanes..][..lanes];
                work.density.clear();
                let first = shifted(best[0].1);
                work.density.extend(row(best[0].0).iter().map(|&w| w + first));
                for &(g, raw) in &best[1..] {
                    let score = shifted(raw);
                    for (fden, &w) in work.density.iter_mut().zip(row(g)) {
                        // The log-add: the better (lower) of the two, less the table's entry
                        // for their difference, counted as the table's steps above it (each
                        // true comparison is -1).
                        let value = w + score;
                        let low = fden.min(value);
                        let diff = fden.max(value) - low;
                        let mut out = low;
                        for &step in &steps {
                            out += diff.simd_lt(step);
                        }
                        *fden = out;
                    }
                }
                for (t, fden) in work.total.iter_mut().zip(&work.density) {
                    *t += *fden;
                }
            }
            for (lane, total) in senones.chunks(8).zip(&work.total) {
                for (&sen, &t) in lane.iter().zip(&total.to_array()) {
                    best_score = best_score.min(i32::from(t));
                    scores[sen as usize] = i32::from(t);
                }
            }
        }
        best_score
    }

    /// The best `N` Gaussians of a codebook in a stream from its blocks' scores, as the
    /// decoder picks them: best first, eight at a time, a block that cannot reach the best `N`
    /// so far skipped.
    fn best_by_block<const N: usize>(block_scores: &[wide::i32x8]) -> [(usize, i32); N] {
        let mut best = [(0usize, i32::MIN); N];
        for (b, &rounded) in block_scores.iter().enumerate() {
            if rounded.reduce_max() <= best[N - 1].1 {
                continue;
            }
            for (lane, &v) in rounded.to_array().iter().enumerate() {
                if v > best[N - 1].1 {
                    let mut j = N - 1;
                    while j > 0 && v > best[j - 1].1 {
                        best[j] = best[j - 1];
                        j -= 1;
                    }
                    best[j] = (b * 8 + lane, v);
                }
            }
        }
        best
    }

    /// The best `N` Gaussians of a codebook in a stream from its blocks' scores (unordered; of
    /// equal ones, the first). Each block's best is one of the scores, so with at least `N`
    /// blocks the worst of those is at most the `N`-th best score: only the scores from there
    /// up are ranked.
    fn best_of_all<const N: usize>(block_scores: &[wide::i32x8], work: &mut FrameWork<N>) -> [(usize, i32); N] {
        let mut floor = block_scores.iter().map(|s| s.reduce_max()).min().unwrap_or(i32::MAX);
        if block_scores.len() < N {
            floor = i32::MIN;
        }
        let candidates = &mut work.candidates;
        candidates.clear();
        for (b, scores) in block_scores.iter().enumerate() {
            let mut lanes = scores.simd_ge(wide::i32x8::splat(floor)).to_bitmask();
            let values = scores.to_array();
            while lanes != 0 {
                let lane = lanes.trailing_zeros() as usize;
                candidates.push((b * 8 + lane, values[lane]));
                lanes &= lanes - 1;
            }
        }
        if candidates.len() > N {
            work.ranked.clear();
            work.ranked.extend(candidates.iter().map(|&(_, v)| v));
            floor = *work.ranked.select_nth_unstable_by(N - 1, |a, b| b.cmp(a)).1;
        }
        let mut best = [(0usize, i32::MIN); N];
        for (slot, &candidate) in best.iter_mut().zip(candidates.iter().filter(|&&(_, v)| v >= floor)) {
            *slot = candidate;
        }
        best
    }

    /// The senone scores of [`Mixture::Wide`] from the best Gaussians that
    /// [`SenoneModel::score_frame`] found (`work.top`, per active codebook and stream, and the
    /// streams' best scores `norms`): per senone and stream, the likelihoods of its best
    /// Gaussians times their mixture weights, summed, as a score in the decoder's units; the
    /// senone's score is the sum over the streams. Returns the best score.
    fn wide_senone_scores<const N: usize>(
        &self,
        books: &[Book],
        norms: &[i32],
        scores: &mut [i32],
        work: &mut FrameWork<N>,
    ) -> i32 {
        let n = self.n_density;
        let streams = self.stream_dims.len();
        let unit = score_unit_nats() as f32;
        let mut best_score = i32::MAX;
        for (a, book) in books.iter().enumerate() {
            let senones = &book.senones;
            let lanes = senones.len().div_ceil(8);
            let weights = &book.linear;
            work.total_f32.clear();
            work.total_f32.resize(lanes, f32x8::ZERO);
            for (k, norm) in norms.iter().enumerate() {
                work.likelihood.clear();
                work.likelihood.resize(lanes, f32x8::ZERO);
                let top = &work.top[a * streams + k];
                // The Gaussians' likelihoods relative to the stream's best, eight at a time.
                let mut densities = [0.0f32; N];
                for (chunk, out) in top.chunks(8).zip(densities.chunks_mut(8)) {
                    let mut scores = [0.0f32; 8];
                    for (s, &(_, raw)) in scores.iter_mut().zip(chunk) {
                        *s = (norm - (raw >> super::sphinx::SCORE_SHIFT)).min(MAX_NEG_SCORE) as f32;
                    }
                    let exp = (f32x8::new(scores) * f32x8::splat(-unit)).exp().to_array();
                    out.copy_from_slice(&exp[..out.len()]);
                }
                for (&(g, _), &density) in top.iter().zip(&densities) {
                    let density = f32x8::splat(density);
                    for (l, &w) in work.likelihood.iter_mut().zip(&weights[(k * n + g) * lanes..][..lanes]) {
                        *l = w.mul_add(density, *l);
                    }
                }
                let to_units = f32x8::splat(-1.0 / unit);
                for (t, &l) in work.total_f32.iter_mut().zip(&work.likelihood) {
                    *t = l.ln().mul_add(to_units, *t);
                }
            }
            for (lane, total) in senones.chunks(8).zip(&work.total_f32) {
                for (&sen, &t) in lane.iter().zip(&total.round_int().to_array()) {
                    best_score = best_score.min(t);
                    scores[sen as usize] = t;
                }
            }
        }
        best_score
    }

    /// The mixture weights as linear factors, laid out as `weights`, made the first time they
    /// are asked for (only [`Mixture::Wide`] uses them).
    fn linear_weights(&self) -> &Vec<Vec<f32x8>> {
        self.linear_weights
            .get_or_init(|| self.weights.iter().map(|cb| cb.iter().map(|&w| self.linear_lane(w)).collect()).collect())
    }

    /// Eight mixture weights (negated logs in the scores' units) as linear factors.
    fn linear_lane(&self, weights: i16x8) -> f32x8 {
        let unit = score_unit_nats() as f32;
        f32x8::new(weights.to_array().map(|v| (-(f32::from(v)) * unit).exp()))
    }
}

/// The most steps a log-add table may have (its first entry, log(2) in shifted units, is 7).
const MAX_ADD_STEPS: usize = 8;

/// The steps of a log-add `table` that falls from `table[0]` (at most [`MAX_ADD_STEPS`]) to 0
/// and stays there: step k is the first `d` where the table drops below k + 1, unused steps
/// are 0. None for a table of another shape.
fn add_steps(table: &[u8; 256]) -> Option<[i32; MAX_ADD_STEPS]> {
    if usize::from(table[0]) > MAX_ADD_STEPS || table.windows(2).any(|w| w[1] > w[0]) || table[255] != 0 {
        return None;
    }
    let mut steps = [0i32; MAX_ADD_STEPS];
    for (k, step) in steps.iter_mut().enumerate().take(usize::from(table[0])) {
        *step = table.iter().position(|&v| usize::from(v) < k + 1)? as i32;
    }
    Some(steps)
}

/// Scratch space of [`SenoneModel::score_frame`], kept between frames.
struct FrameWork<const N: usize> {
    top: Vec<[(usize, i32); N]>,
    density: Vec<i16x8>,
    total: Vec<i16x8>,
    likelihood: Vec<f32x8>,
    total_f32: Vec<f32x8>,
    /// [`SenoneModel::group_block_scores`]'s scores.
    group_scores: Vec<wide::i32x8>,
    candidates: Vec<(usize, i32)>,
    ranked: Vec<i32>,
}

impl<const N: usize> Default for FrameWork<N> {
    fn default() -> Self {
        FrameWork {
            top: Vec::new(),
            density: Vec::new(),
            total: Vec::new(),
            likelihood: Vec::new(),
            total_f32: Vec::new(),
            group_scores: Vec::new(),
            candidates: Vec::new(),
            ranked: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests;
