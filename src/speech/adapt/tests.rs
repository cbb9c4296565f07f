use super::*;

#[test]
fn cholesky_solves_a_small_system() {
    let x = solve_spd(&[4.0, 2.0, 2.0, 3.0], &[2.0, 1.0]).unwrap();
    assert!((4.0 * x[0] + 2.0 * x[1] - 2.0).abs() < 1e-9 && (2.0 * x[0] + 3.0 * x[1] - 1.0).abs() < 1e-9);
    assert!(solve_spd(&[0.0], &[1.0]).is_none());
    assert!((dot(&[1.0, 2.0, 3.0, 4.0, 5.0], &[1.0, 1.0, 1.0, 1.0, 2.0]) - 20.0).abs() < 1e-12);
}

#[test]
fn the_statistics_are_those_of_every_frame_shared_among_every_gaussian_one_at_a_time() {
    // Three codebooks of three Gaussians (not a whole number of blocks of eight) in two
    // streams, and seven frames (not a whole number of groups): each frame's shares worked
    // out Gaussian by Gaussian, as the statistics were gathered before they were blocked,
    // must give the same sums to the bit.
    let (n_codebooks, stream_dims, n_density) = (3, [2usize, 3], 3);
    let frame_dims = 5;
    let wave = |k: usize, scale: f32| (k as f32 * 0.37).sin() * scale;
    let count = n_codebooks * n_density * frame_dims;
    let means: Vec<f32> = (0..count).map(|k| wave(k, 1.5)).collect();
    let vars: Vec<f32> = (0..count).map(|k| 0.3 + wave(k + 11, 0.25).abs()).collect();
    let model = Gaussians::from_parameters(n_codebooks, &stream_dims, n_density, &means, &vars);
    let features: Vec<f32> = (0..7 * frame_dims).map(|k| wave(k * 3 + 5, 1.2)).collect();
    let mut stats = MllrStats::new(&model);
    stats.add(&model, &features);
    let n = n_codebooks * n_density;
    let mut stream_at = 0;
    for (k, &d) in stream_dims.iter().enumerate() {
        let (mut occupancy, mut sums, mut squares) = (vec![0.0f64; n], vec![0.0f64; n * d], vec![0.0f64; n * d]);
        for frame in features.chunks_exact(frame_dims) {
            let o = &frame[stream_at..stream_at + d];
            // The model files' layout: [codebook][stream][density][dim].
            let at = |g: usize| (g / n_density) * n_density * frame_dims + stream_at * n_density + (g % n_density) * d;
            let log_like: Vec<f32> = (0..n)
                .map(|g| {
                    let mut ll = 0.0f32;
                    for i in 0..d {
                        ll -= 0.5 * vars[at(g) + i].max(VARIANCE_FLOOR).ln();
                    }
                    for i in 0..d {
                        let diff = o[i] - means[at(g) + i];
                        ll -= 0.5 * diff * diff * (1.0 / vars[at(g) + i].max(VARIANCE_FLOOR));
                    }
                    ll
                })
                .collect();
            let best = log_like.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let near: Vec<(usize, f32)> = (0..n)
                .filter(|&g| log_like[g] >= best + MIN_SHARE.ln())
                .map(|g| (g, (log_like[g] - best).exp()))
                .collect();
            let total: f32 = near.iter().map(|(_, share)| share).sum();
            for &(g, share) in &near {
                let gamma = share / total;
                if gamma >= MIN_SHARE {
                    occupancy[g] += f64::from(gamma);
                    for i in 0..d {
                        sums[g * d + i] += f64::from(gamma * o[i]);
                        squares[g * d + i] += f64::from(gamma * o[i] * o[i]);
                    }
                }
            }
        }
        assert_eq!(stats.occupancy[k], occupancy, "stream {k}");
        assert_eq!(stats.sums[k], sums, "stream {k}");
        assert_eq!(stats.squares[k], squares, "stream {k}");
        stream_at += d;
    }
    assert_eq!(stats.frames(), 7);
}

/// Two codebooks of four Gaussians in one 2-dimensional stream, on a grid 3 apart, each
/// with variance 0.05.
fn grid_model() -> Gaussians {
    let means: Vec<f32> =
        [[-3.0, -3.0], [-3.0, 0.0], [0.0, -3.0], [0.0, 0.0], [3.0, 3.0], [3.0, 0.0], [0.0, 3.0], [-3.0, 3.0]]
            .iter()
            .flatten()
            .copied()
            .collect();
    Gaussians::from_parameters(2, &[2], 4, &means, &[0.05; 16])
}

/// Frames around each of `model`'s Gaussians' means moved by `a` and `b`: 50 a Gaussian,
/// spread by a fixed pseudo-random sequence of standard deviation about 0.2.
fn frames_of_a_voice(a: [[f64; 2]; 2], b: [f64; 2]) -> Vec<f32> {
    let means = [[-3.0, -3.0], [-3.0, 0.0], [0.0, -3.0], [0.0, 0.0], [3.0, 3.0], [3.0, 0.0], [0.0, 3.0], [-3.0, 3.0]];
    let mut seed = 12345u64;
    let mut noise = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.7
    };
    let mut out = Vec::new();
    for m in means {
        for _ in 0..50 {
            for i in 0..2 {
                out.push((a[i][0] * m[0] + a[i][1] * m[1] + b[i] + noise()) as f32);
            }
        }
    }
    out
}

#[test]
fn the_transform_of_a_voice_is_recovered_from_its_frames_alone() {
    let model = grid_model();
    let (a, b) = ([[1.1, 0.1], [-0.05, 0.9]], [0.4, -0.3]);
    let frames = frames_of_a_voice(a, b);
    let mllr = estimate_mllr(&model, &frames, 2, 1.0, 2);
    for i in 0..2 {
        assert!((mllr.b[0][i] - b[i]).abs() < 0.05, "b {:?}", mllr.b);
        for (found, wanted) in mllr.a[0][i].iter().zip(a[i]) {
            assert!((found - wanted).abs() < 0.03, "A {:?}", mllr.a);
        }
    }
    // The frames spread less than the model's Gaussians: uniform noise 0.7 wide against
    // variance 0.05.
    let narrower = 0.7f64.powi(2) / 12.0 / 0.05;
    assert!(mllr.h[0].iter().all(|h| (h - narrower).abs() < 0.05), "h {:?}, {narrower}", mllr.h);
    // The voice the model was made from is left as it is.
    let same = estimate_mllr(&model, &frames_of_a_voice([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]), 2, 1.0, 1);
    for i in 0..2 {
        assert!(same.b[0][i].abs() < 0.03 && (same.a[0][i][i] - 1.0).abs() < 0.02, "{same:?}");
    }
    // Sharing the frames and the rows among threads changes nothing.
    assert_eq!(estimate_mllr(&model, &frames, 2, 1.0, 1), estimate_mllr(&model, &frames, 2, 1.0, 3));
    // A strong prior keeps the model where it is; no frames change nothing.
    let held = estimate_mllr(&model, &frames, 2, 1e6, 3);
    assert!((held.a[0][0][0] - 1.0).abs() < 0.01 && held.b[0][0].abs() < 0.01, "{held:?}");
    assert_eq!(estimate_mllr(&model, &[], 2, 100.0, 2), Mllr::identity(&[2]));
}

#[test]
fn the_sphinx_text_form_has_one_class_and_every_stream() {
    let text = Mllr::identity(&[2, 3]).to_sphinx_text();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(&lines[..3], &["1", "2", "2"]);
    assert_eq!(lines[3], "1.000000 0.000000");
    assert_eq!(lines.len(), 2 + (1 + 2 + 2) + (1 + 3 + 2));
    assert_eq!(lines.last(), Some(&"1.000000 1.000000 1.000000"));
}

#[test]
fn model_files_that_are_not_gaussians_are_refused_with_their_name() {
    let scratch = tempfile::tempdir().unwrap();
    let write = |name: &str, bytes: &[u8]| std::fs::write(scratch.path().join(name), bytes).unwrap();
    write("means", b"s3\nendhdr\n\x01\x02\x03\x04");
    let err = Gaussians::read(scratch.path()).err().unwrap().to_string();
    assert!(err.contains("means") && err.contains("byte-order"), "{err}");
    let mut truncated = b"s3\nendhdr\n".to_vec();
    for v in [0x1122_3344u32, 2, 1, 4, 2, 16] {
        truncated.extend_from_slice(&v.to_le_bytes());
    }
    write("means", &truncated);
    let err = Gaussians::read(scratch.path()).err().unwrap().to_string();
    assert!(err.contains("truncated"), "{err}");
    let err = Gaussians::read(&scratch.path().join("missing")).err().unwrap().to_string();
    assert!(err.contains("cannot read"), "{err}");
}

#[test]
fn the_installed_model_has_three_streams_of_thirteen() {
    let dir = Path::new(super::super::sphinx::MODEL_DIR).join("en-us");
    if !dir.join("means").exists() {
        crate::testing::skip(&format!("no PocketSphinx model at {}", dir.display()));
        return;
    }
    let model = Gaussians::read(&dir).unwrap();
    assert_eq!(model.stream_dims, vec![13, 13, 13]);
    assert_eq!(model.count(), 42 * 128);
}
