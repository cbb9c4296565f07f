use super::*;

/// sphinxbase's shifted log-add table, rebuilt from its definition: entry d is
/// log(1 + base^-(d << 10)) in units of 2^10, rounded.
fn formula_table() -> [u8; 256] {
    let unit = score_unit_nats();
    let mut t = [0u8; 256];
    for (d, v) in t.iter_mut().enumerate() {
        *v = ((1.0 + (-(d as f64) * unit).exp()).ln() / unit).round() as u8;
    }
    t
}

#[test]
fn the_log_add_steps_give_the_table() {
    let mut tables = vec![formula_table()];
    if let Ok(math) = LogMath::new() {
        assert_eq!(math.add_table(), tables[0], "sphinxbase's table is the formula's");
        tables.push(math.add_table());
    }
    for table in tables {
        let steps = add_steps(&table).expect("a falling table");
        for d in 0..400i32 {
            let expected = table.get(d as usize).copied().unwrap_or(0);
            let added: i32 = steps.iter().map(|&s| i32::from(d < s)).sum();
            assert_eq!(added, i32::from(expected), "d = {d}");
        }
    }
    let mut rising = formula_table();
    rising[5] = 7;
    assert_eq!(add_steps(&rising), None);
}

#[test]
fn model_files_of_the_wrong_kind_are_refused_with_the_file_named() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("mdef"), b"0.3\n42 n_base\n").unwrap();
    let err = read_mdef(&dir.path().join("mdef")).unwrap_err().to_string();
    assert!(err.contains("mdef") && err.contains("BMDF"), "{err}");
    std::fs::write(dir.path().join("mdef"), b"BMDF\x01\x00\x00\x00").unwrap();
    let err = read_mdef(&dir.path().join("mdef")).unwrap_err().to_string();
    assert!(err.contains("truncated"), "{err}");
    let err = read_sendump(&dir.path().join("sendump"), 3, 128, 10).unwrap_err().to_string();
    assert!(err.contains("sendump"), "{err}");
}

/// The installed acoustic model, read for scoring; None where PocketSphinx is not installed.
/// The installed PocketSphinx model; outside CI, `None` (skipped, and said) when it is not there.
fn installed_model() -> Option<SenoneModel> {
    let dir = Path::new(super::super::sphinx::MODEL_DIR).join("en-us");
    if !dir.is_dir() {
        crate::testing::skip(&format!("no PocketSphinx model at {}", dir.display()));
        return None;
    }
    let math = LogMath::new().expect("sphinxbase's log tables");
    Some(SenoneModel::read(&dir, &math).expect("the installed model"))
}

#[test]
fn the_installed_model_reads_with_a_codebook_per_phone() {
    let Some(model) = installed_model() else { return };
    assert_eq!(model.frame_dims(), 39);
    assert_eq!(model.senones(), 5126);
    assert_eq!(model.phone_names.len(), 42);
    assert!(model.senones_of.iter().all(|s| !s.is_empty()));
    assert_eq!(model.senones_of.iter().map(Vec::len).sum::<usize>(), 5126);
    let few = model.codebooks_of(["aa", "T"]);
    // AA, T, silence and the two noise phones.
    assert_eq!(few.count(), 5);
    assert_eq!(few.len(), 42);
}

#[test]
fn a_model_adapted_by_no_change_scores_as_the_model_and_a_shift_moves_the_scores() {
    let Some(model) = installed_model() else { return };
    let math = LogMath::new().unwrap();
    // Frames of a quiet voice: every value a little off the origin.
    let features: Vec<f32> = (0..20 * 39).map(|i| ((i * 7919) % 13) as f32 * 0.1 - 0.6).collect();
    let all = model.all_codebooks();
    let plain = model.score_dump(&features, &all, Mixture::Decoder, 2);
    let identity = Mllr::identity(&model.stream_dims);
    assert_eq!(model.adapted(&identity, &math).score_dump(&features, &all, Mixture::Decoder, 2), plain);
    // Means moved by b score the features moved by b as the model scores the features.
    let mut shifted = identity.clone();
    let shift = |i: usize| 0.25 * (i % 3) as f64;
    for (k, b) in shifted.b.iter_mut().enumerate() {
        for (i, b) in b.iter_mut().enumerate() {
            *b = shift(k * 13 + i);
        }
    }
    let moved: Vec<f32> = features.iter().enumerate().map(|(i, x)| x + shift(i % 39) as f32).collect();
    let adapted = model.adapted(&shifted, &math);
    assert_eq!(adapted.score_dump(&moved, &all, Mixture::Decoder, 2), plain);
    assert_ne!(adapted.score_dump(&features, &all, Mixture::Decoder, 2), plain);
}

/// A writer that takes `room` bytes, then fails as a closed pipe does.
struct ClosingPipe {
    room: usize,
    taken: usize,
}

impl std::io::Write for ClosingPipe {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.taken >= self.room {
            return Err(std::io::ErrorKind::BrokenPipe.into());
        }
        let n = buf.len().min(self.room - self.taken);
        self.taken += n;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn the_wide_mixture_scores_at_least_the_likelihood_of_the_decoders_best_four() {
    let Some(model) = installed_model() else { return };
    let frames = 40;
    let features: Vec<f32> =
        (0..frames * model.frame_dims()).map(|i| ((i * 7919) % 1000) as f32 / 200.0 - 2.5).collect();
    let codebooks = model.codebooks_of(["aa", "s", "m"]);
    let scores = |mixture| {
        let dump = model.score_dump(&features, &codebooks, mixture, 2);
        let record = 2 + 2 * model.senones();
        let body = &dump[dump.len() - frames * record..];
        body.chunks_exact(record)
            .map(|r| r[2..].chunks_exact(2).map(|b| i16::from_le_bytes([b[0], b[1]])).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    let (decoder, wide) = (scores(Mixture::Decoder), scores(Mixture::Wide));
    let (mut lower, mut all, mut difference) = (0, 0, 0i64);
    for (d, w) in decoder.iter().zip(&wide) {
        for (&d, &w) in d.iter().zip(w) {
            assert_eq!(d == DUMMY_SCORE, w == DUMMY_SCORE, "the same senones are computed");
            if d != DUMMY_SCORE {
                all += 1;
                lower += usize::from(w <= d);
                difference += i64::from(w) - i64::from(d);
            }
        }
    }
    // Scores count down from each frame's best; more of a mixture is a likelier senone,
    // and the more so the further it is from the best, so most senones score as well or
    // better, by a few units on average (a unit is 0.1 of the natural log).
    let mean = difference as f64 / all.max(1) as f64;
    assert!(all > 0 && lower * 10 >= all * 7, "{lower} of {all}");
    assert!((-40.0..=0.0).contains(&mean), "mean difference {mean}");
    assert_ne!(decoder, wide);
}

#[test]
fn contexts_select_the_senones_of_their_triphones_and_base_phones_only() {
    let Some(model) = installed_model() else { return };
    let one = model.codebooks_in_contexts([["T", "AA", "S"]]);
    let wider = model.codebooks_in_contexts([["T", "AA", "S"], ["T", "IY", "SIL"]]);
    let every = model.codebooks_of(["t"]);
    assert_eq!((one.count(), every.count()), (every.count(), wider.count()), "T, silence and the fillers");
    assert!(one.senones(&model) < wider.senones(&model) && wider.senones(&model) < every.senones(&model));
    let t = model.phone_names.iter().position(|n| n == "T").unwrap();
    let mask = one.senones.as_ref().unwrap();
    assert!(model.triphones.base(t).all(|s| mask[s as usize]), "the base phone's own senones");
    // A phone the model does not know adds nothing.
    assert_eq!(
        model.codebooks_in_contexts([["QQ", "AA", "S"]]).senones(&model),
        model.codebooks_in_contexts([]).senones(&model)
    );
}

#[test]
fn scores_are_written_in_frame_order_on_any_number_of_threads_and_stop_when_the_reader_does() {
    let Some(model) = installed_model() else { return };
    // Frames that differ from one to the next, over several blocks and a part block.
    let frames = 3 * BLOCK_FRAMES + 5;
    let features: Vec<f32> =
        (0..frames * model.frame_dims()).map(|i| ((i * 7919) % 1000) as f32 / 100.0 - 5.0).collect();
    let codebooks = model.codebooks_of(["aa", "s", "m"]);
    let one = model.score_dump(&features, &codebooks, Mixture::Decoder, 1);
    let record = 2 + 2 * model.senones();
    let header = one.len() - frames * record;
    assert!(one[..header].starts_with(b"s3\n") && one[..header].ends_with(&0x1122_3344u32.to_le_bytes()));
    assert_ne!(one[header..header + record], one[header + record..header + 2 * record], "frames differ");
    for threads in [2, 3, 16] {
        assert!(model.score_dump(&features, &codebooks, Mixture::Decoder, threads) == one, "{threads} threads");
    }
    // A reader that stops after two frames ends the scoring with its error.
    let mut pipe = ClosingPipe { room: header + 2 * record, taken: 0 };
    let error = model.write_scores(&features, &codebooks, Mixture::Decoder, 2, &mut pipe).unwrap_err();
    assert_eq!(error.kind(), std::io::ErrorKind::BrokenPipe);
}

#[test]
fn a_frames_scores_do_not_depend_on_the_frames_scored_beside_it() {
    let Some(model) = installed_model() else { return };
    // The Gaussians are scored GROUP_FRAMES frames at a time: each of 7 frames (a whole
    // group and a part one) scored alone must give the bytes it gets among the others.
    let dims = model.frame_dims();
    let frames = GROUP_FRAMES + 3;
    let features: Vec<f32> = (0..frames * dims).map(|i| ((i * 6007) % 1000) as f32 / 120.0 - 4.0).collect();
    let codebooks = model.codebooks_of(["iy", "t", "n"]);
    let record = 2 + 2 * model.senones();
    for mixture in [Mixture::Decoder, Mixture::Wide] {
        let together = model.score_dump(&features, &codebooks, mixture, 1);
        let header = together.len() - frames * record;
        for f in 0..frames {
            let alone = model.score_dump(&features[f * dims..(f + 1) * dims], &codebooks, mixture, 1);
            assert!(
                alone[header..] == together[header + f * record..header + (f + 1) * record],
                "frame {f}, {mixture:?}"
            );
        }
    }
}
