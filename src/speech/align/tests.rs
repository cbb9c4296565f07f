use super::*;
use crate::speech::lexicon::phone_dictionary;
use crate::speech::lexicon::{cmudict, write_cached};
use crate::speech::recognize::{cache_dir, decode_words_from_scores, word_dictionary};
use crate::speech::recognizer::tests::rec;
use crate::speech::sphinx::{Audio, AudioDecoder, MODEL_DIR, ScoreDecoder, Scores};
use std::path::PathBuf;

#[test]
fn derived_dictionaries_are_written_once_to_the_cache() {
    let scratch = tempfile::tempdir().unwrap();
    let cache = scratch.path().join("cache");
    let first = write_cached(&cache, "phones", "aa AA\n").unwrap();
    assert_eq!(std::fs::read_to_string(&first).unwrap(), "aa AA\n");
    // The same text finds the same file; other text gets its own.
    assert_eq!(write_cached(&cache, "phones", "aa AA\n").unwrap(), first);
    let other = write_cached(&cache, "phones", "iy IY\n").unwrap();
    assert_ne!(other, first);
    // A damaged file under the right name is written again.
    std::fs::write(&first, "aa").unwrap();
    assert_eq!(std::fs::read_to_string(write_cached(&cache, "phones", "aa AA\n").unwrap()).unwrap(), "aa AA\n");
    // Two dictionaries and no temporary files.
    assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 2);
}

#[test]
fn numbers_and_times_are_spelt_out() {
    assert_eq!(number_words(0), vec!["zero"]);
    assert_eq!(number_words(42), vec!["forty", "two"]);
    assert_eq!(number_words(1015), vec!["one", "thousand", "fifteen"]);
    assert_eq!(number_words(300_000), vec!["three", "hundred", "thousand"]);
    assert_eq!(
        transcript_words("Meet me at 7:15, bring 3 tickets!"),
        vec!["meet", "me", "at", "seven", "fifteen", "bring", "three", "tickets"]
    );
    assert_eq!(transcript_words("It's the 3rd time."), vec!["it's", "the", "three", "time"]);
    let paused = transcript_words_and_pauses("It snowed, rained (all day) -- and hailed at 7:15! \"Well\"?");
    let flagged: Vec<&str> = paused.iter().filter(|(_, p)| *p).map(|(w, _)| w.as_str()).collect();
    assert_eq!(flagged, vec!["snowed", "day", "fifteen", "well"]);
    assert_eq!(transcript_words("well-known"), vec!["well", "known"]);
}

#[test]
fn segments_become_a_contiguous_track() {
    let segs = vec![
        Segment { word: "sil".into(), start_frame: 0, end_frame: 29 },
        Segment { word: "hh".into(), start_frame: 30, end_frame: 35 },
        Segment { word: "(NULL)".into(), start_frame: 36, end_frame: 35 },
        Segment { word: "ay".into(), start_frame: 38, end_frame: 60 },
        Segment { word: "+NSN+".into(), start_frame: 61, end_frame: 70 },
    ];
    let track = segments_to_track(&segs, 0.8);
    let phones: Vec<&str> = track.iter().map(|p| p.phone.as_str()).collect();
    assert_eq!(phones, vec!["SIL", "HH", "SIL", "AY", "SIL"]);
    assert_eq!(track[0].start_secs, 0.0);
    assert!((track.last().unwrap().end_secs - 0.8).abs() < 1e-9);
    assert!(track.windows(2).all(|w| (w[0].end_secs - w[1].start_secs).abs() < 1e-9));
}

/// A sentence of the dev set's copy in tests/data/lipsync: audio, transcript, phone truth.
fn eval_file(name: &str) -> (Vec<f32>, String, Vec<TimedPhone>) {
    let base = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/lipsync").join(name);
    let samples = crate::audio::read_for_analysis(&base.with_extension("wav")).unwrap();
    let text = std::fs::read_to_string(base.with_extension("txt")).unwrap();
    let truth_text = std::fs::read_to_string(base.with_extension("arpa.tsv")).unwrap();
    let truth =
        crate::phonemes::import_phonemes(&truth_text, crate::phonemes::PhonemeFormat::Tsv, 100.0, None).unwrap();
    (samples, text, truth)
}

fn recogniser_or_skip() -> bool {
    if super::super::sphinx::available() {
        return true;
    }
    crate::testing::skip("PocketSphinx is not installed");
    false
}

/// The frames of a senone dump: per frame, every senone's score (None when not computed).
fn dump_frames(dump: &[u8], senones: usize) -> Vec<Vec<Option<i16>>> {
    let start = dump.windows(7).position(|w| w == b"endhdr\n").expect("a dump header") + 7 + 4;
    let record = 2 + 2 * senones;
    dump[start..]
        .chunks_exact(record)
        .map(|r| {
            assert_eq!(i16::from_le_bytes([r[0], r[1]]) as usize, senones, "a frame of every senone");
            r[2..].chunks_exact(2).map(|b| Some(i16::from_le_bytes([b[0], b[1]])).filter(|s| *s != 0x7fff)).collect()
        })
        .collect()
}

#[test]
fn what_a_decoder_did_before_does_not_change_what_it_makes_of_audio() {
    if !recogniser_or_skip() {
        return;
    }
    let ((first, _, _), (other, _, _)) = (eval_file("espeak/s04"), eval_file("festival_kal/s07"));
    let (first, other) = (to_i16(&first), to_i16(&other));
    let mut decoder = rec().new_word_decoder::<Audio>(&[]).unwrap();
    let dims = rec().gaussians().unwrap().frame_dims();
    let features = decoder.features(&first, dims, true).unwrap();
    let words = decoder.decode(&first).unwrap();
    // Other audio in between: the front end's noise estimate would carry it over.
    decoder.features(&other, dims, true).unwrap();
    decoder.decode(&other).unwrap();
    assert_eq!(decoder.features(&first, dims, true).unwrap(), features);
    assert_eq!(decoder.decode(&first).unwrap(), words);
}

#[test]
fn the_word_recogniser_fed_scores_finds_the_words_it_finds_in_the_audio() {
    if !recogniser_or_skip() {
        return;
    }
    let model = rec().senone_model().expect("the installed model reads as a tied-phone model");
    for name in ["espeak/s03", "festival_kal/s05"] {
        let (samples, text, _) = eval_file(name);
        let pcm = to_i16(&samples);
        let from_audio = rec().new_word_decoder::<Audio>(&[]).unwrap().decode(&pcm).unwrap();
        // With the phone-loop lookahead (the default `-pl_window`), which reads frames
        // again: the same words, at the same frames.
        let mut decoder = rec().new_word_decoder::<Scores>(&[]).unwrap();
        let features = decoder.features(&pcm, model.frame_dims(), true).unwrap();
        let whole = Scoring::new(model, features, model.all_codebooks(), Mixture::Decoder);
        assert_eq!(whole.decode(&mut decoder).unwrap(), from_audio, "{name}");
        // Searching only the sound and a little silence around it: the same words, in
        // audio time.
        let sound = decode_words_from_scores(&mut rec().new_word_decoder(&[]).unwrap(), model, &samples, &pcm).unwrap();
        let words = |segments: &[Segment]| -> Vec<String> {
            segments.iter().map(|s| s.word.clone()).filter(|w| !w.starts_with('<') && w != "<sil>").collect()
        };
        assert_eq!(words(&sound), words(&from_audio), "{name}");
        let (first_word, first_heard) =
            (sound.iter().find(|s| !s.word.starts_with('<')), from_audio.iter().find(|s| !s.word.starts_with('<')));
        let (Some(first_word), Some(first_heard)) = (first_word, first_heard) else { panic!("{name}: no words") };
        assert!(
            (first_word.start_frame - first_heard.start_frame).abs() <= 3,
            "{name}: {first_word:?} / {first_heard:?}"
        );
        // A lookahead longer than the frames the score stream keeps is an error, not a
        // search on the wrong frames.
        let mut far = rec().new_word_decoder(&[("-pl_window", "40")]).unwrap();
        let error = decode_words_from_scores(&mut far, model, &samples, &pcm).unwrap_err().to_string();
        assert!(error.contains("no longer kept"), "{error}");
        // Adapted to the voice: the adapted model's scores are those of the decoder adapted
        // the same way, and they give the sentence's words, mostly.
        let mut features = VoiceFeatures::default();
        features.extend(&voice_features(&samples, rec().worker(0)).unwrap());
        let voice = features.voice(rec()).expect("a sentence is enough to adapt to");
        let log_dir = tempfile::tempdir().unwrap();
        let log = log_dir.path().to_string_lossy().into_owned();
        // (Without the lookahead, which would log each frame twice.)
        let logging = [("-compallsen", "yes"), ("-senlogdir", &log), ("-pl_window", "0")];
        let mut adapted = rec().new_word_decoder::<Audio>(&logging).unwrap();
        adapted.set_transform(&voice.transform, &cache_dir()).unwrap();
        adapted.decode(&pcm).unwrap();
        let logged = std::fs::read_dir(log_dir.path()).unwrap().next().unwrap().unwrap().path();
        let theirs = dump_frames(&std::fs::read(&logged).unwrap(), model.senones());
        let voice_model = voice.model.as_deref().expect("the adapted model");
        let frames = rec().new_word_decoder::<Audio>(&[]).unwrap().features(&pcm, model.frame_dims(), true).unwrap();
        let ours =
            dump_frames(&voice_model.score_dump(&frames, &model.all_codebooks(), Mixture::Decoder, 2), model.senones());
        let (same, near, all) = agreement(&ours, &theirs);
        assert!(
            same as f64 >= 0.5 * all as f64 && near as f64 >= 0.99 * all as f64,
            "{name}: {same} / {near} of {all}"
        );
        let found =
            decode_words_from_scores(&mut rec().new_word_decoder(&[]).unwrap(), voice_model, &samples, &pcm).unwrap();
        let found: Vec<&str> = found.iter().map(|s| s.word.split('(').next().unwrap_or("")).collect();
        let said = transcript_words(&text);
        let right = said.iter().filter(|w| found.contains(&w.as_str())).count();
        assert!(right * 3 >= said.len() * 2, "{name}: {found:?} for {said:?}");
    }
}

/// How many of two score dumps' scores are the same, and within 2 units, of how many.
fn agreement(ours: &[Vec<Option<i16>>], theirs: &[Vec<Option<i16>>]) -> (usize, usize, usize) {
    assert_eq!(ours.len(), theirs.len(), "one frame each");
    let (mut same, mut near, mut all) = (0usize, 0usize, 0usize);
    for (a, b) in ours.iter().zip(theirs) {
        for (x, y) in a.iter().zip(b) {
            let (x, y) = (x.expect("every senone computed"), y.expect("every senone computed"));
            all += 1;
            same += usize::from(x == y);
            near += usize::from((i32::from(x) - i32::from(y)).abs() <= 2);
        }
    }
    (same, near, all)
}

#[test]
fn senone_scores_computed_here_match_the_decoders_own() {
    if !recogniser_or_skip() {
        return;
    }
    let (samples, text, _) = eval_file("espeak/s02");
    let model = rec().senone_model().expect("the installed model reads as a tied-phone model");
    let log_dir = tempfile::tempdir().unwrap();
    let dict = phone_dictionary().unwrap().to_string_lossy().into_owned();
    let log = log_dir.path().to_string_lossy().into_owned();
    // The aligner's configuration, every senone scored, and its scores logged.
    let mut decoder = AudioDecoder::new(&[
        ("-dict", &dict),
        ("-remove_silence", "no"),
        ("-samprate", "16000"),
        ("-frate", "200"),
        ("-pl_window", "0"),
        ("-compallsen", "yes"),
        ("-senlogdir", &log),
    ])
    .unwrap();
    let words = transcript_words_and_pauses(&text);
    let grammar = alignment_grammar(&words, words.len());
    decoder.set_jsgf("align", &grammar).unwrap();
    let pcm = to_i16(&samples);
    decoder.decode(&pcm).unwrap();
    // The features as another decoder's front end computes them (each utterance starts a
    // new stream, so any front end computes the same).
    let mut fresh =
        AudioDecoder::new(&[("-dict", &dict), ("-remove_silence", "no"), ("-samprate", "16000"), ("-frate", "200")])
            .unwrap();
    let features = fresh.features(&pcm, model.frame_dims(), true).unwrap();
    let logged = std::fs::read_dir(log_dir.path()).unwrap().next().unwrap().unwrap().path();
    let theirs = dump_frames(&std::fs::read(&logged).unwrap(), model.senones());
    let dump = model.score_dump(&features, &model.all_codebooks(), Mixture::Decoder, 2);
    let ours = dump_frames(&dump, model.senones());
    assert_eq!(
        ours.len(),
        theirs.len(),
        "one frame each, 200 a second ({} features)",
        features.len() / model.frame_dims()
    );
    // Most scores are the decoder's exactly, 99% within 2 (in units of 0.1 of the
    // natural log; a senone's scores span about 300 of them each frame).
    let (same, near, all) = agreement(&ours, &theirs);
    assert!(same as f64 >= 0.6 * all as f64, "{same} of {all} scores the same");
    assert!(near as f64 >= 0.99 * all as f64, "{near} of {all} scores within 2");
    // Decoded from these scores by the aligner, the alignment is the audio's.
    let options = [
        ("-dict", dict.as_str()),
        ("-remove_silence", "no"),
        ("-samprate", "16000"),
        ("-frate", "200"),
        ("-pl_window", "0"),
    ];
    let aligner = || {
        let mut d = ScoreDecoder::new(&options).unwrap();
        d.set_jsgf("align", &grammar).unwrap();
        d
    };
    let mut audio_aligner = AudioDecoder::new(&options).unwrap();
    audio_aligner.set_jsgf("align", &grammar).unwrap();
    let from_audio = audio_aligner.decode(&pcm).unwrap();
    assert!(from_audio.len() > 10);
    assert_eq!(aligner().decode_scores(model.senones(), &dump).unwrap(), from_audio);
    // Scores streamed while they are computed: the same; a writer that fails half way is
    // reported, and the decoder is not left waiting.
    let scored =
        |out: &mut dyn std::io::Write| model.write_scores(&features, &model.all_codebooks(), Mixture::Decoder, 2, out);
    assert_eq!(aligner().decode_scores_from(model.senones(), scored).unwrap(), from_audio);
    let half = |out: &mut dyn std::io::Write| {
        out.write_all(&dump[..dump.len() / 2])?;
        Err(std::io::Error::other("the scorer stopped"))
    };
    let stopped = aligner().decode_scores_from(model.senones(), half).unwrap_err().to_string();
    assert!(stopped.contains("the scorer stopped"), "{stopped}");
    // A program started while the scores are written does not hold up the decoder (scores
    // once came through a pipe, whose write end such a program inherited: the decoder
    // waited for it to exit, here 30 s, before its input ended).
    let mut child = None;
    let started = std::time::Instant::now();
    let with_child = aligner().decode_scores_from(model.senones(), |out| {
        child = Some(std::process::Command::new("sleep").arg("30").spawn().expect("sleep starts"));
        out.write_all(&dump)
    });
    let waited = started.elapsed();
    if let Some(mut c) = child {
        let _ = c.kill();
        let _ = c.wait();
    }
    assert_eq!(with_child.unwrap(), from_audio);
    assert!(waited < std::time::Duration::from_secs(20), "the decoder waited {waited:?} for a child");
    // Only the codebooks of the grammar's phones: the same alignment.
    let used = model.codebooks_of(grammar.split_whitespace().map(|t| t.trim_end_matches(WORD_END)));
    assert_ne!(used, model.all_codebooks());
    assert_eq!(
        aligner().decode_scores(model.senones(), &model.score_dump(&features, &used, Mixture::Decoder, 2)).unwrap(),
        from_audio
    );
    // Only the senones of the triphones the grammar can reach, a tenth of those: the same
    // alignment, scored either way.
    let reached = grammar_contexts(&grammar).expect("the grammar's phones and their neighbours");
    let reached = model.codebooks_in_contexts(reached.iter().map(|[b, l, r]| [b.as_str(), l, r]));
    assert!(reached.senones(model) * 5 < used.senones(model), "{} of {}", reached.senones(model), used.senones(model));
    assert_eq!(
        aligner().decode_scores(model.senones(), &model.score_dump(&features, &reached, Mixture::Decoder, 2)).unwrap(),
        from_audio
    );
    let wide = |codebooks: &Codebooks| {
        aligner().decode_scores(model.senones(), &model.score_dump(&features, codebooks, Mixture::Wide, 2)).unwrap()
    };
    assert_eq!(wide(&reached), wide(&used));
}

#[test]
fn the_grammar_names_each_phone_with_the_phones_that_can_come_before_and_after_it() {
    let words = vec![("up".to_string(), false), ("a".to_string(), false)];
    let contexts = grammar_contexts(&alignment_grammar(&words, 2)).unwrap();
    let has = |b: &str, l: &str, r: &str| contexts.contains(&[b.to_string(), l.to_string(), r.to_string()]);
    // "up" AH P, "a" AH or EY, with optional silence between and around them.
    assert!(has("AH", "SIL", "P") && has("P", "AH", "SIL"), "{contexts:?}");
    assert!(has("P", "AH", "AH") && has("P", "AH", "EY") && has("EY", "P", "SIL") && has("AH", "SIL", "SIL"));
    assert!(has("SIL", "P", "AH") && !has("AH", "AH", "P") && !has("EY", "AH", "SIL"));
    // A window of a longer transcript: the words after the first are optional, so the
    // first word may end the utterance.
    let window = grammar_contexts(&alignment_grammar(&words, 1)).unwrap();
    assert!(window.contains(&["P".to_string(), "AH".to_string(), "SIL".to_string()]));
    assert_eq!(grammar_contexts("#JSGF V1.0;\ngrammar g;\npublic <utterance> = ( a ;\n"), None);
    assert_eq!(grammar_contexts("no rule here"), None);
}

#[test]
fn alignment_follows_the_transcript_and_recognition_works_without_one() {
    if !recogniser_or_skip() {
        return;
    }
    let (samples, text, truth) = eval_file("festival_kal/s02");
    let aligned = align(&samples, &text, rec().worker(0)).unwrap();
    let s = crate::phonemes::eval::score(&truth, &aligned);
    assert!(s.accuracy() > 0.8, "aligned accuracy {}", s.accuracy());
    assert!(s.median_boundary_error_secs() < 0.03);
    let recognised = recognize(&samples, rec().worker(0)).unwrap();
    let r = crate::phonemes::eval::score(&truth, &recognised);
    assert!(r.accuracy() > 0.6, "recognised accuracy {}", r.accuracy());
    let phones = recognize_phones(&samples, rec().worker(0)).unwrap();
    assert!(crate::phonemes::eval::score(&truth, &phones).accuracy() > 0.5);
    // The track covers the whole file, contiguously.
    assert_eq!(aligned.first().map(|p| p.start_secs), Some(0.0));
    assert!((aligned.last().unwrap().end_secs - samples.len() as f64 / 16_000.0).abs() < 1e-6);
    assert!(aligned.windows(2).all(|w| (w[0].end_secs - w[1].start_secs).abs() < 1e-9));
}

#[test]
fn a_window_of_a_long_transcript_takes_the_words_its_audio_holds() {
    if !recogniser_or_skip() {
        return;
    }
    let (a, b, c) = (eval_file("festival_kal/s01"), eval_file("festival_kal/s02"), eval_file("festival_kal/s03"));
    // The audio of two sentences; the transcript of three, only the first one required.
    let samples: Vec<f32> = a.0.iter().chain(&b.0).copied().collect();
    let words = transcript_words_and_pauses(&format!("{} {} {}", a.1, b.1, c.1));
    let (first, second) = (transcript_words(&a.1).len(), transcript_words(&b.1).len());
    let (track, used) = align_window(&samples, &words, first, rec().worker(0)).unwrap();
    assert_eq!(used, first + second, "{track:?}");
    assert!((track.last().unwrap().end_secs - samples.len() as f64 / 16_000.0).abs() < 1e-6);
}

#[test]
fn a_transcript_with_unknown_words_and_numbers_still_aligns() {
    if !recogniser_or_skip() {
        return;
    }
    let (samples, _, _) = eval_file("espeak/s01");
    // Not what is said, but alignable: out-of-dictionary words get a pronunciation.
    let track = align(&samples, "The birchwoodx canoe slid on 2 smooth planks.", rec().worker(0)).unwrap();
    assert!(track.iter().filter(|p| p.phone != "SIL").count() > 15);
}

#[test]
fn short_silences_inside_an_utterance_go_to_their_neighbours() {
    let track = |spec: &[(f64, &str)]| -> Vec<TimedPhone> {
        spec.windows(2)
            .map(|w| TimedPhone { start_secs: w[0].0, end_secs: w[1].0, phone: w[0].1.to_string() })
            .collect()
    };
    let mut t = track(&[
        (0.0, "SIL"),
        (0.3, "EH"),
        (0.4, "P"), // "help | the": the closure after the P is the P's
        (0.45, "SIL"),
        (0.55, "DH"),
        (0.6, "IY"), // "tea | helps": the faint HH onset
        (0.7, "SIL"),
        (0.73, "HH"),
        (0.8, "OW"), // "hole | in": a glottal onset, shared
        (0.9, "SIL"),
        (0.92, "IH"),
        (1.0, "N"), // a real pause stays
        (1.1, "SIL"),
        (1.4, "AA"),
        (1.5, "SIL"),
        (1.8, "END"),
    ]);
    let mut kept = t.clone();
    let mut over_quiet = t.clone();
    absorb_short_silences(&mut t, MAX_ABSORBED_SILENCE_SECS, &[], &FrameEnergies::of(&[]));
    // Over audio that goes quiet from 0.9 to 0.92 s, the silence between OW and IH is a
    // pause and stays; the closure and the HH onset still go to their phones.
    let samples: Vec<f32> =
        (0..28_800).map(|k| if (14_400..14_720).contains(&k) { 0.0 } else { 0.5 * (k as f32 * 0.3).sin() }).collect();
    let energies = FrameEnergies::of(&samples);
    absorb_short_silences(&mut over_quiet, MAX_ABSORBED_SILENCE_SECS, &[], &energies);
    let phones: Vec<&str> = over_quiet.iter().map(|p| p.phone.as_str()).collect();
    assert_eq!(phones, vec!["SIL", "EH", "P", "DH", "IY", "HH", "OW", "SIL", "IH", "N", "SIL", "AA", "SIL"]);
    // A silence the punctuation expects (a `pau` segment over it) stays.
    absorb_short_silences(&mut kept, MAX_ABSORBED_SILENCE_SECS, &[(0.895, 0.925)], &FrameEnergies::of(&[]));
    assert!(kept.iter().any(|p| p.phone == "SIL" && (p.start_secs - 0.9).abs() < 1e-9), "{kept:?}");
    let phones: Vec<&str> = t.iter().map(|p| p.phone.as_str()).collect();
    assert_eq!(phones, vec!["SIL", "EH", "P", "DH", "IY", "HH", "OW", "IH", "N", "SIL", "AA", "SIL"]);
    assert!((t[2].end_secs - 0.55).abs() < 1e-9 && (t[5].start_secs - 0.7).abs() < 1e-9);
    assert!((t[6].end_secs - 0.91).abs() < 1e-9 && (t[7].start_secs - 0.91).abs() < 1e-9);
    assert!(t.windows(2).all(|w| (w[0].end_secs - w[1].start_secs).abs() < 1e-9));
    assert_eq!((t[0].start_secs, t.last().map(|p| p.end_secs)), (0.0, Some(1.8)));
}

#[test]
fn the_recogniser_dictionary_keeps_the_words_of_the_language_model_and_is_made_once() {
    if !super::super::sphinx::available() {
        return; // no PocketSphinx on this machine (CI installs it)
    }
    let cache = std::env::temp_dir().join(format!("dynafex-lm-words-{}", std::process::id()));
    let lm = PathBuf::from(format!("{MODEL_DIR}/en-us.lm.bin"));
    let dict = PathBuf::from(format!("{MODEL_DIR}/cmudict-en-us.dict"));
    let made = word_dictionary(&cache, &lm, &dict);
    assert!(made.starts_with(&cache), "{}", made.display());
    let written = std::fs::metadata(&made).and_then(|m| m.modified()).unwrap();
    assert_eq!(word_dictionary(&cache, &lm, &dict), made);
    assert_eq!(std::fs::metadata(&made).and_then(|m| m.modified()).unwrap(), written, "read, not made again");
    let known: std::collections::HashSet<String> =
        super::super::sphinx::language_model_words(&lm).unwrap().into_iter().collect();
    let text = std::fs::read_to_string(&made).unwrap();
    let full = std::fs::read_to_string(&dict).unwrap();
    let base = |l: &str| l.split_whitespace().next().unwrap_or("").split('(').next().unwrap_or("").to_string();
    assert!(text.lines().all(|l| known.contains(&base(l))));
    let kept = full.lines().filter(|l| known.contains(&base(l))).count();
    assert_eq!(text.lines().count(), kept);
    assert!(kept < full.lines().count() && text.lines().any(|l| l.starts_with("birch ")));
    // A cache folder that cannot be made falls back to the whole dictionary.
    let blocked = cache.join("lm-words-blocker");
    std::fs::write(&blocked, "a file, not a folder").unwrap();
    assert_eq!(word_dictionary(&blocked, &lm, &dict), dict);
    let _ = std::fs::remove_dir_all(&cache);
}

#[test]
fn a_dark_l_after_a_vowel_keeps_the_vowel_shape_longer() {
    let phone = TimedPhone::new;
    // "salt" then "loud": only the L between a vowel and a consonant is shortened.
    let mut t = vec![
        phone(0.0, 0.1, "S"),
        phone(0.1, 0.3, "AO"),
        phone(0.3, 0.4, "L"),
        phone(0.4, 0.5, "T"),
        phone(0.5, 0.6, "L"),
        phone(0.6, 0.7, "AW"),
        phone(0.7, 0.72, "L"),
        phone(0.72, 0.9, "SIL"),
    ];
    shorten_coda_laterals(&mut t, 0.045);
    assert!((t[1].end_secs - 0.355).abs() < 1e-9 && (t[2].start_secs - 0.355).abs() < 1e-9, "{t:?}");
    assert_eq!((t[4].start_secs, t[4].end_secs), (0.5, 0.6), "an onset L is left alone");
    assert_eq!((t[6].start_secs, t[6].end_secs), (0.7, 0.72), "a short L is left alone");
    assert!(t.windows(2).all(|w| (w[0].end_secs - w[1].start_secs).abs() < 1e-9));
}

#[test]
fn boundaries_of_some_kinds_move_a_little_and_never_take_over_a_phone() {
    let phone = TimedPhone::new;
    let mut track = vec![
        phone(0.0, 0.1, "SIL"),
        phone(0.1, 0.2, "R"),
        phone(0.2, 0.3, "EH"),
        phone(0.3, 0.36, "D"),
        phone(0.36, 0.4, "W"),
        phone(0.4, 0.404, "AH"),
        phone(0.404, 0.5, "S"),
        phone(0.5, 0.6, "IY"),
        phone(0.6, 0.606, "Z"),
        phone(0.606, 0.7, "AA"),
        phone(0.7, 0.8, "K"),
        phone(0.8, 0.9, "IY"),
        phone(0.9, 1.0, "R"),
    ];
    shift_boundaries_by_kind(&mut track);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
    // R into a vowel 5 ms later, a vowel into a D 8 ms earlier, K into a vowel 5 ms later, a
    // vowel into R 10 ms later.
    assert!(close(track[1].end_secs, 0.205) && close(track[2].start_secs, 0.205));
    assert!(close(track[2].end_secs, 0.292) && close(track[3].start_secs, 0.292));
    assert!(close(track[10].end_secs, 0.805) && close(track[11].start_secs, 0.805));
    assert!(close(track[11].end_secs, 0.91) && close(track[12].start_secs, 0.91));
    // A 4 ms vowel gives up at most half of itself, a 6 ms fricative too.
    assert!(close(track[4].end_secs, 0.402) && close(track[5].start_secs, 0.402));
    assert!(close(track[6].end_secs, 0.496) && close(track[7].start_secs, 0.496));
    assert!(close(track[8].end_secs, 0.603) && close(track[9].start_secs, 0.603));
    // Other boundaries (D W, AH S, IY Z, AA K) stay where they were.
    assert_eq!((track[3].end_secs, track[5].end_secs, track[7].end_secs, track[9].end_secs), (0.36, 0.404, 0.6, 0.7));
}

#[test]
fn a_silence_between_words_over_loud_audio_is_found_and_left_out_of_the_grammar() {
    // 200 frames a second: "cut" (k ah t_), a silence, "across" (ah k r ao s_), a silence.
    let seg = |word: &str, start_frame: i32, end_frame: i32| Segment { word: word.into(), start_frame, end_frame };
    let segments = [
        seg("sil", 0, 59),
        seg("k", 60, 69),
        seg("ah", 70, 89),
        seg("t_", 90, 99),
        seg("sil", 100, 139),
        seg("ah", 140, 149),
        seg("k", 150, 159),
        seg("r", 160, 169),
        seg("ao", 170, 189),
        seg("s_", 190, 209),
        seg("sil", 210, 269),
    ];
    // Speech from 0.3 s to 1.05 s, and a faint floor elsewhere.
    let audio = |loud_from: f64, loud_to: f64| -> Vec<f32> {
        (0..21_600)
            .map(|i| {
                let t = i as f64 / 16_000.0;
                let level = if (0.3..1.05).contains(&t) && !(loud_from..loud_to).contains(&t) { 0.3 } else { 0.001 };
                level * (i as f32 * 0.37).sin()
            })
            .collect()
    };
    // The silence at 0.5-0.7 s over sound is found, as the junction after word 0...
    assert_eq!(silences_over_sound(&segments, &FrameEnergies::of(&audio(0.0, 0.0))), vec![0]);
    // ...but not where the audio there is quiet, nor at either end of the utterance.
    assert!(silences_over_sound(&segments, &FrameEnergies::of(&audio(0.5, 0.7))).is_empty());
    // A pause the punctuation marks is never named (it is `pau`, not `sil`).
    let mut marked = segments.clone();
    marked[4].word = "pau".into();
    assert!(silences_over_sound(&marked, &FrameEnergies::of(&audio(0.0, 0.0))).is_empty());
    if cmudict().is_empty() {
        return; // no dictionary on this machine (CI installs pocketsphinx-en-us)
    }
    let words: Vec<(String, bool)> = [("cut", false), ("across", false), ("it", true), ("now", false)]
        .iter()
        .map(|(w, p)| (w.to_string(), *p))
        .collect();
    let g = alignment_grammar_without(&words, 4, &[0, 2, 3]);
    // No silence after "cut"; a pause after "it" and the end's silence stay.
    assert!(g.contains("( k ah t_ ) ( ah k r ao s_ )"), "{g}");
    assert!(g.contains("[ pau ]") && g.ends_with("[ sil ];\n"), "{g}");
    assert_eq!(alignment_grammar_without(&words, 4, &[]), alignment_grammar(&words, 4));
}

#[test]
fn a_vowel_between_two_silent_closures_is_not_taken_for_a_pause() {
    if !recogniser_or_skip() || !crate::speech::tts::available() {
        return;
    }
    // espeak-ng's m7 voice closes the T of "cut" and the K of "across" with exact zeros.
    let Ok(u) = crate::speech::tts::synthesize("A small creek cut across the field.", "en-us+m7", 0.3) else {
        return;
    };
    let mono: Vec<f32> = u.samples.iter().map(|x| *x as f32 / 32_768.0).collect();
    let samples = crate::audio::resample(&mono, u.sample_rate, 16_000);
    let track = align(&samples, "A small creek cut across the field.", rec().worker(0)).unwrap();
    let phones: Vec<&str> = track.iter().map(|p| p.phone.as_str()).collect();
    let cut = phones.windows(5).position(|w| w == ["K", "AH", "T", "AH", "K"]);
    assert!(cut.is_some(), "no silence between \"cut\" and \"across\": {track:?}");
}

#[test]
fn the_grammar_spells_out_alternative_pronunciations() {
    if cmudict().is_empty() {
        return; // no dictionary on this machine (CI installs pocketsphinx-en-us)
    }
    let words = |pauses: [bool; 3]| -> Vec<(String, bool)> {
        ["a", "birch", "canoe"].iter().zip(pauses).map(|(w, p)| (w.to_string(), p)).collect()
    };
    let g = alignment_grammar(&words([false, true, true]), 3);
    assert!(g.contains("( ah_ | ey_ ) [ sil ]") && g.contains("( b er ch_ ) [ pau ]"), "{g}");
    assert!(g.ends_with("[ sil ];\n"), "no pause is expected after the last word: {g}");
    let w = alignment_grammar(&words([false; 3]), 1);
    assert!(w.contains("( ah_ | ey_ ) [ sil ] [ ( b er ch_ ) [ sil ] [ ( k ah n uw_ ) [ sil ] ] ];"), "{w}");
}
