//! The `dynafex` binary end to end: outputs, files and exit codes (0 ok, 1 runtime, 2 bad input).
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn dynafex(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dynafex")).args(args).output().unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn demo() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/demo.toml").display().to_string()
}

/// Runs a render command; false (the test skipped, failing under CI) when no GPU adapter is
/// here, not even software Vulkan. It must succeed otherwise.
fn rendered(cmd: &mut Command) -> bool {
    let o = cmd.env("XDG_RUNTIME_DIR", std::env::temp_dir()).output().unwrap();
    if o.status.code() == Some(1) && stderr(&o).contains("no GPU adapter") {
        dynafex::testing::skip("no GPU adapter, not even software Vulkan");
        return false;
    }
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    true
}

fn scratch(name: &str) -> PathBuf {
    // Under target/tmp, emptied at each run, so test runs leave nothing in the system's /tmp.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn emotion_names_a_vector_and_gives_the_vector_of_a_name() {
    let o = dynafex(&["emotion", "0.8", "0", "1", "0"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(stdout(&o).starts_with("love\n"), "{}", stdout(&o));
    let o = dynafex(&["emotion", "-0.3", "-1.7", "0", "0.4"]);
    assert!(stdout(&o).contains("terror"), "{}", stdout(&o));
    let o = dynafex(&["emotion", "love"]);
    assert!(stdout(&o).starts_with("1 0 1 0\n"), "{}", stdout(&o));
    let o = dynafex(&["emotion", "mild", "contempt"]);
    assert!(stdout(&o).starts_with("0 0.5 -0.5 0\n"), "{}", stdout(&o));
}

#[test]
fn emotion_rejects_bad_input_with_exit_2() {
    let o = dynafex(&["emotion", "hunger"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown emotion"));
    let o = dynafex(&["emotion", "3", "0", "0", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("outside the hypercube"));
    let o = dynafex(&["emotion", "1", "0"]);
    assert_eq!(o.status.code(), Some(2));
    let o = dynafex(&["emotion", "--list"]);
    assert_eq!(stdout(&o).lines().count(), 97);
}

#[test]
fn export_fap_writes_a_readable_file_and_info_reads_it() {
    let dir = scratch("export");
    let out = dir.join("demo.fap");
    let o = dynafex(&["export-fap", &demo(), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("wrote 229 frames"));
    let o = dynafex(&["info", out.to_str().unwrap()]);
    assert!(stdout(&o).contains("frames: 229 at 25 fps"), "{}", stdout(&o));
    let part = dir.join("part.fap");
    let o = dynafex(&["export-fap", &demo(), "-o", part.to_str().unwrap(), "--frames", "10..20"]);
    assert_eq!(o.status.code(), Some(0));
    let text = std::fs::read_to_string(&part).unwrap();
    assert!(text.starts_with("2.1 demo 25 10\n"));
    assert!(text.lines().nth(2).unwrap().starts_with("10 "));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unwritable_output_is_a_runtime_error_and_leaves_no_file() {
    let o = dynafex(&["export-fap", &demo(), "-o", "/nonexistent-dir/out.fap"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("/nonexistent-dir/out.fap"), "{}", stderr(&o));
    assert!(!Path::new("/nonexistent-dir").exists());
}

#[test]
fn info_and_check_summarise_the_demo() {
    let o = dynafex(&["info", &demo()]);
    assert_eq!(o.status.code(), Some(0));
    let s = stdout(&o);
    assert!(s.contains("229 frames at 25 fps") && s.contains("episodes: 6") && s.contains("love"), "{s}");
    let o = dynafex(&["check", &demo()]);
    assert_eq!(o.status.code(), Some(0));
    assert!(stdout(&o).contains("ok (0 warnings)"));
}

#[test]
fn a_bad_clip_reports_file_line_column_and_exits_2() {
    let dir = scratch("bad");
    let clip = dir.join("bad.toml");
    std::fs::write(
        &clip,
        "format_version = 1\nfps = 25\n\n[[episodes]]\nemotion = \"joy\"\nstart_secs = 0.0\nsustain_secs = -1.0\n",
    )
    .unwrap();
    let o = dynafex(&["check", clip.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let expected = format!("{}:7:16: episodes[0].sustain_secs", clip.display());
    assert!(stderr(&o).contains(&expected), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_missing_file_is_a_runtime_error_and_a_bad_fap_file_is_bad_input() {
    let o = dynafex(&["info", "/nonexistent/clip.toml"]);
    assert_eq!(o.status.code(), Some(1));
    // The file and its cause, each said once.
    let said = stderr(&o);
    assert!(said.contains("/nonexistent/clip.toml"), "{said}");
    assert_eq!(said.matches("No such file").count(), 1, "{said}");
    let o = dynafex(&["lipsync", "/nonexistent/speech.wav", "-o", "/nonexistent/out.tsv"]);
    assert_eq!(o.status.code(), Some(1));
    let said = stderr(&o);
    assert!(said.contains("/nonexistent/speech.wav"), "{said}");
    assert_eq!(said.matches("No such file").count(), 1, "{said}");
    let dir = scratch("fap");
    let fap = dir.join("x.fap");
    std::fs::write(&fap, "2.1 x 25 3\n").unwrap();
    let o = dynafex(&["info", fap.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("x.fap:2:1: truncated"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_warning_is_printed_but_the_clip_still_checks() {
    let dir = scratch("warn");
    let clip = dir.join("unstable.toml");
    std::fs::write(
        &clip,
        "format_version = 1\nfps = 25\n\n[[episodes]]\nemotion = \"joy\"\nstart_secs = 0.0\nsustain_secs = 0.2\n\n[[episodes]]\nemotion = \"grief\"\nstart_secs = 0.3\nsustain_secs = 0.2\n",
    )
    .unwrap();
    let o = dynafex(&["check", clip.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    assert!(stdout(&o).contains("emotional instability"), "{}", stdout(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn help_is_available_everywhere() {
    for sub in
        [&["--help"][..], &["export-fap", "--help"], &["emotion", "--help"], &["info", "--help"], &["check", "--help"]]
    {
        let o = dynafex(sub);
        assert_eq!(o.status.code(), Some(0), "{sub:?}");
        assert!(stdout(&o).contains("Usage"));
    }
}

#[test]
fn phonemes_export_and_import_through_every_writable_format() {
    let dir = scratch("phonemes");
    for f in std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo")).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, dir.join(f.file_name().unwrap())).unwrap();
    }
    let clip = dir.join("demo.toml");
    for (ext, format) in [
        ("tsv", None),
        ("json", None),
        ("dat", None),
        ("xml", None),
        ("TextGrid", None),
        ("lab", None),
        ("tsv", Some("rhubarb-tsv")),
        ("json", Some("rhubarb-json")),
    ] {
        let track = dir.join(format!("track.{ext}"));
        let mut args = vec!["export-phonemes", clip.to_str().unwrap(), "-o", track.to_str().unwrap()];
        if let Some(f) = format {
            args.extend(["--format", f]);
        }
        let o = dynafex(&args);
        assert_eq!(o.status.code(), Some(0), "{ext}: {}", stderr(&o));
        let o = dynafex(&["import-phonemes", clip.to_str().unwrap(), track.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{ext}: {}", stderr(&o));
        assert!(stdout(&o).starts_with("put "), "{}", stdout(&o));
        let o = dynafex(&["check", clip.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{ext}: {}", stderr(&o));
    }
    let text = std::fs::read_to_string(&clip).unwrap();
    assert!(text.contains("alphabet = \"arpabet\"") && text.contains("segments = ["));
    let o = dynafex(&["export-phonemes", clip.to_str().unwrap(), "-o", "x.tsv", "--format", "papagayo"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("expected one of tsv, json"), "{}", stderr(&o));
    let bad = dir.join("bad.lab");
    std::fs::write(&bad, "0 100 sil\n100 x aa\n").unwrap();
    let o = dynafex(&["import-phonemes", clip.to_str().unwrap(), bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("bad.lab:2:5"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&clip).unwrap(), text, "a failed import leaves the clip as it was");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn say_makes_a_clip_that_checks_and_exports() {
    let probe = dynafex(&["say", "probe", "-o", scratch("say-probe").to_str().unwrap()]);
    if probe.status.code() == Some(1) && stderr(&probe).contains("not installed") {
        dynafex::testing::skip("espeak-ng is not installed");
        return;
    }
    let dir = scratch("say");
    let o = dynafex(&["say", "I love you, my friend.", "--emotion", "love", "-o", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let clip = dir.join("clip.toml");
    let o = dynafex(&["check", clip.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&clip).unwrap();
    assert!(text.contains("emotion = \"love\"") && text.contains("audio = \"speech.wav\""), "{text}");
    // The phoneme track keeps the words it says, for lip-syncing again.
    assert!(text.contains("words = \"I love you, my friend.\""), "{text}");
    let wav = std::fs::read(dir.join("speech.wav")).unwrap();
    assert!(wav.starts_with(b"RIFF") && wav.len() > 20_000);
    let fap = dir.join("clip.fap");
    let o = dynafex(&["export-fap", clip.to_str().unwrap(), "-o", fap.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // r-coloured vowels keep their R ("clear" is kl'i@3 and "source" s'o@s in espeak-ng's
    // en-us), the vowel taking 60% of the symbol's time.
    let o = dynafex(&["say", "The dark clear source.", "-o", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let tsv = dir.join("track.tsv");
    let o = dynafex(&["export-phonemes", clip.to_str().unwrap(), "-o", tsv.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows = read_track(&tsv);
    let phones: Vec<&str> = rows.iter().map(|r| r.2.as_str()).collect();
    let spoken = phones.join(" ");
    for word in ["D AA R K", "L IH R S", "S AO R S"] {
        assert!(spoken.contains(word), "{word} in {spoken}");
    }
    let at = phones.iter().position(|p| *p == "AA").unwrap();
    let ratio = (rows[at].1 - rows[at].0) / (rows[at + 1].1 - rows[at + 1].0);
    assert!((1.3..1.7).contains(&ratio), "AA / R {ratio}");
    let o = dynafex(&["say", "hello", "--emotion", "hunger", "-o", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let o = dynafex(&["say", "hello", "--voice", "xx-nope", "-o", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A phoneme TSV as (start, end, phone), neighbouring silences merged.
fn read_track(path: &Path) -> Vec<(f64, f64, String)> {
    let mut rows: Vec<(f64, f64, String)> = Vec::new();
    for line in std::fs::read_to_string(path).unwrap().lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        let (start, end) = (f[0].parse().unwrap(), f[1].parse().unwrap());
        match rows.last_mut() {
            Some(last) if last.2 == "SIL" && f[2] == "SIL" => last.1 = end,
            _ => rows.push((start, end, f[2].to_string())),
        }
    }
    rows
}

/// `dynafex say` is how the held-out sets' truth is made (scripts/make-heldout-set): spoken with
/// the dev set's voice, its tracks are the dev set's own espeak truth, phone for phone (r-coloured
/// vowels, linking r, glottal stops and all) and within 15 ms.
#[test]
fn say_reproduces_the_dev_sets_espeak_truth() {
    let dev = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/lipsync/espeak");
    let probe = dynafex(&["say", "probe", "-o", scratch("say-probe-dev").to_str().unwrap()]);
    if probe.status.code() == Some(1) && stderr(&probe).contains("not installed") {
        dynafex::testing::skip("espeak-ng is not installed");
        return;
    }
    let dir = scratch("say-dev");
    for n in 1..=10 {
        let truth = dev.join(format!("s{n:02}.arpa.tsv"));
        let text = std::fs::read_to_string(dev.join(format!("s{n:02}.txt"))).unwrap();
        let clip_dir = dir.join(format!("s{n:02}"));
        let o = dynafex(&["say", text.trim(), "--voice", "en-us", "-o", clip_dir.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let tsv = clip_dir.join("track.tsv");
        let clip = clip_dir.join("clip.toml");
        let o = dynafex(&["export-phonemes", clip.to_str().unwrap(), "-o", tsv.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let (ours, theirs) = (read_track(&tsv), read_track(&truth));
        let phones = |t: &[(f64, f64, String)]| t.iter().map(|r| r.2.clone()).collect::<Vec<_>>().join(" ");
        assert_eq!(phones(&ours), phones(&theirs), "s{n:02}: {text}");
        for (a, b) in ours.iter().zip(&theirs) {
            assert!((a.0 - b.0).abs() < 0.015, "s{n:02}: {} starts at {} against {}", a.2, a.0, b.0);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Whether a lip-sync command failed only because PocketSphinx is not installed here (never
/// acceptable in CI).
fn sphinx_missing(o: &std::process::Output) -> bool {
    let missing = o.status.code() == Some(1) && stderr(o).contains("not installed");
    if missing {
        dynafex::testing::skip("PocketSphinx is not installed");
    }
    missing
}

#[test]
fn lipsync_writes_a_tsv_covering_the_whole_file() {
    let wav = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/lipsync/espeak/s03.wav");
    let dir = scratch("lipsync");
    let out = dir.join("s03.tsv");
    let text = std::fs::read_to_string(wav.with_extension("txt")).unwrap();
    let o = dynafex(&["lipsync", wav.to_str().unwrap(), "--text", &text, "-o", out.to_str().unwrap()]);
    if sphinx_missing(&o) {
        return;
    }
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let tsv = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<Vec<&str>> = tsv.lines().map(|l| l.split('\t').collect()).collect();
    assert!(rows.iter().all(|r| r.len() == 3 && r[2].chars().all(|c| c.is_ascii_uppercase())), "{tsv}");
    assert_eq!(rows[0][0], "0.000");
    assert_eq!(rows.last().unwrap()[2], "SIL");
    // Without a transcript, adapted to the voice (the default) and not.
    for extra in [None, Some("--no-adapt")] {
        let mut args = vec!["lipsync", wav.to_str().unwrap(), "-o", out.to_str().unwrap()];
        args.extend(extra);
        let o = dynafex(&args);
        assert_eq!(o.status.code(), Some(0), "{extra:?}: {}", stderr(&o));
        let tsv = std::fs::read_to_string(&out).unwrap();
        assert!(tsv.lines().filter(|l| !l.ends_with("SIL")).count() > 10, "{extra:?}: {tsv}");
    }
    let o = dynafex(&["lipsync", "/nonexistent.wav", "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn lipsync_without_a_transcript_says_the_words_heard_and_writes_them_to_correct() {
    let wav = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/lipsync/festival_kal/s01.wav");
    let dir = scratch("lipsync-words");
    let (out, words) = (dir.join("s01.tsv"), dir.join("s01.txt"));
    let args = ["lipsync", wav.to_str().unwrap(), "-o", out.to_str().unwrap(), "--words-out", words.to_str().unwrap()];
    let o = dynafex(&args);
    if sphinx_missing(&o) {
        return;
    }
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let heard = std::fs::read_to_string(&words).unwrap();
    assert!(stdout(&o).contains(&format!("heard: {}", heard.trim())), "{}", stdout(&o));
    assert!(stdout(&o).contains("--text-file"), "{}", stdout(&o));
    // "The birch canoe slid on the smooth planks.": most of its words are heard.
    let truth = std::fs::read_to_string(wav.with_extension("txt")).unwrap().to_lowercase();
    let truth: Vec<&str> = truth.split(|c: char| !c.is_alphabetic()).filter(|w| !w.is_empty()).collect();
    let found = heard.split_whitespace().filter(|w| truth.contains(w)).count();
    assert!(found * 2 >= truth.len(), "heard {heard:?} for {truth:?}");
    // The file passes back as the transcript.
    let o = dynafex(&[
        "lipsync",
        wav.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--text-file",
        words.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stdout(&o).contains("heard:"), "{}", stdout(&o));
    // With a transcript there are no words heard to write.
    let o = dynafex(&[
        "lipsync",
        wav.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--text",
        "hi",
        "--words-out",
        "w.txt",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn lipsync_of_a_silent_file_is_silence_and_refuses_a_transcript() {
    let dir = scratch("lipsync-silent");
    let wav = dir.join("silent.wav");
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 16_000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(&wav, spec).unwrap();
    (0..32_000).for_each(|_| w.write_sample(0i16).unwrap());
    w.finalize().unwrap();
    let out = dir.join("silent.tsv");
    let o = dynafex(&["lipsync", wav.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "0.000\t2.000\tSIL\n");
    let o = dynafex(&["lipsync", wav.to_str().unwrap(), "--text", "hello", "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no sound"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn eval_lipsync_scores_a_folder_against_its_truth() {
    let dev = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/lipsync/festival_kal");
    let dir = scratch("eval-lipsync");
    let set = dir.join("voice");
    std::fs::create_dir_all(&set).unwrap();
    for ext in ["wav", "txt", "arpa.tsv"] {
        std::fs::copy(dev.join(format!("s02.{ext}")), set.join(format!("s02.{ext}"))).unwrap();
    }
    let saved = dir.join("hyp");
    let o = dynafex(&[
        "eval-lipsync",
        dir.to_str().unwrap(),
        "--mode",
        "transcript",
        "--per-file",
        "--save-hypotheses",
        saved.to_str().unwrap(),
    ]);
    if sphinx_missing(&o) {
        return;
    }
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // The saved hypothesis is a phoneme file that reads back, covering the whole sentence.
    let hyp_text = std::fs::read_to_string(saved.join("voice/s02.transcript.tsv")).unwrap();
    let hyp =
        dynafex::phonemes::import_phonemes(&hyp_text, dynafex::phonemes::PhonemeFormat::Tsv, 100.0, None).unwrap();
    assert!(hyp.iter().filter(|p| p.phone != "SIL").count() > 10, "{hyp_text}");
    let report = stdout(&o);
    let pooled = report.lines().find(|l| l.starts_with("| transcript | pooled | 1 |")).expect("a pooled row");
    let accuracy: f64 = pooled.split('|').nth(4).unwrap().trim().parse().unwrap();
    assert!(accuracy > 0.8, "{report}");
    assert!(report.lines().any(|l| l.starts_with("| transcript | voice/s02 |")), "{report}");
    // A wrong truth file is caught, with its name and line.
    std::fs::write(set.join("s02.arpa.tsv"), "0.0\tnot-a-time\tSIL\n").unwrap();
    let o = dynafex(&["eval-lipsync", dir.to_str().unwrap(), "--mode", "transcript"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("s02.arpa.tsv:1"), "{}", stderr(&o));
    let o = dynafex(&["eval-lipsync", set.join("nothing").to_str().unwrap()]);
    assert_ne!(o.status.code(), Some(0));
    let o = dynafex(&["eval-lipsync", dir.to_str().unwrap(), "--mode", "sometimes"]);
    assert_eq!(o.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn face_info_reads_the_makehuman_head_and_measures_its_fapu() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman");
    let obj = dir.join("makehuman_head.obj");
    let map = dir.join("makehuman_head.fp.json");
    let o = dynafex(&["face-info", obj.to_str().unwrap(), "--map", map.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s = stdout(&o);
    assert!(s.contains("5704 vertices") && s.contains("group eye_l"), "{s}");
    assert!(s.contains("ES0 0.6155") && s.contains("IRISD0 0.0917") && s.contains("MW0 0.5336"), "{s}");
    let bad = scratch("face").join("bad.json");
    std::fs::write(&bad, "{\"2.1\": 999999}").unwrap();
    let o = dynafex(&["face-info", obj.to_str().unwrap(), "--map", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("2.1 names vertex 999999"), "{}", stderr(&o));
}

#[test]
fn face_pose_with_an_emotion_moves_the_face_the_right_way() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman");
    let (obj, map) = (dir.join("makehuman_head.obj"), dir.join("makehuman_head.fp.json"));
    let out = scratch("pose");
    let pose = |args: &[&str], name: &str| {
        let path = out.join(name);
        let mut all =
            vec!["face-pose", obj.to_str().unwrap(), "--map", map.to_str().unwrap(), "-o", path.to_str().unwrap()];
        all.extend_from_slice(args);
        let o = dynafex(&all);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        dynafex::face::parse_obj(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    let neutral = pose(&["--faps", ""], "neutral.obj");
    let joy = pose(&["--emotion", "joy"], "joy.obj");
    let surprise = pose(&["--emotion", "surprise"], "surprise.obj");
    let fp = dynafex::face::FeaturePointMap::parse(&std::fs::read_to_string(&map).unwrap()).unwrap();
    let y = |m: &dynafex::face::ObjMesh, id: &str| m.positions[fp.points[&id.parse().unwrap()] as usize][1];
    assert!(y(&joy, "8.3") > y(&neutral, "8.3"), "joy raises the lip corners");
    assert!(y(&surprise, "4.3") > y(&neutral, "4.3"), "surprise raises the brows");
    assert!(y(&surprise, "2.1") < y(&neutral, "2.1"), "surprise drops the jaw");
    let o = dynafex(&[
        "face-pose",
        obj.to_str().unwrap(),
        "--map",
        map.to_str().unwrap(),
        "--faps",
        "3=x",
        "-o",
        "/tmp/never.obj",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn render_writes_a_png_per_frame_of_the_range() {
    let head = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman");
    let dir = scratch("render");
    if !rendered(
        Command::new(env!("CARGO_BIN_EXE_dynafex"))
            .args(["render", &demo(), "--face"])
            .arg(head.join("makehuman_head.obj"))
            .arg("--map")
            .arg(head.join("makehuman_head.fp.json"))
            .args(["--size", "64x64", "--frames", "10..13", "-o"])
            .arg(&dir),
    ) {
        return;
    }
    let mut names: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, vec!["frame_00010.png", "frame_00011.png", "frame_00012.png"]);
    let png = std::fs::read(dir.join("frame_00010.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A stream's or the container's duration as ffprobe reads it.
fn ffprobe_duration_secs(file: &Path, stream: Option<&str>) -> f64 {
    let mut cmd = Command::new("ffprobe");
    cmd.args(["-v", "error", "-of", "default=noprint_wrappers=1:nokey=1"]);
    match stream {
        Some(s) => cmd.args(["-select_streams", s, "-show_entries", "stream=duration"]),
        None => cmd.args(["-show_entries", "format=duration"]),
    };
    let o = cmd.arg(file).output().unwrap();
    assert!(o.status.success(), "ffprobe: {}", stderr(&o));
    stdout(&o).trim().parse().unwrap_or_else(|e| panic!("ffprobe said {:?}: {e}", stdout(&o)))
}

#[test]
fn an_mp4_of_a_clip_longer_than_its_audio_runs_the_clip_s_full_length() {
    if Command::new("ffmpeg").arg("-version").output().is_err()
        || Command::new("ffprobe").arg("-version").output().is_err()
    {
        dynafex::testing::skip("ffmpeg and ffprobe are not installed");
        return;
    }
    let dir = scratch("mp4-long");
    let demo_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo");
    std::fs::copy(demo_dir.join("demo.wav"), dir.join("demo.wav")).unwrap();
    std::fs::copy(demo_dir.join("demo.phonemes.tsv"), dir.join("demo.phonemes.tsv")).unwrap();
    // The demo's audio is 9.13 s long; the clip runs 2 s past it.
    let text = std::fs::read_to_string(demo_dir.join("demo.toml")).unwrap();
    let clip = dir.join("long.toml");
    std::fs::write(&clip, text.replacen("duration_secs = 9.134", "duration_secs = 11.134", 1)).unwrap();
    let mp4 = dir.join("long.mp4");
    if !rendered(
        Command::new(env!("CARGO_BIN_EXE_dynafex")).arg("render").arg(&clip).args(["--size", "64x64", "-o"]).arg(&mp4),
    ) {
        return;
    }
    assert!(!dir.join("long.partial.mp4").exists());
    // 279 frames at 25 fps: 11.16 s, the audio padded with silence to the same length.
    let frames_secs = 279.0 / 25.0;
    let video = ffprobe_duration_secs(&mp4, Some("v:0"));
    let audio = ffprobe_duration_secs(&mp4, Some("a:0"));
    let whole = ffprobe_duration_secs(&mp4, None);
    assert!((video - frames_secs).abs() < 0.05, "video {video} s, frames {frames_secs} s");
    assert!((audio - frames_secs).abs() < 0.1, "audio {audio} s, frames {frames_secs} s");
    assert!((whole - frames_secs).abs() < 0.1, "file {whole} s, frames {frames_secs} s");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn render_to_a_gif_needs_no_ffmpeg_and_keeps_every_frame_of_the_range() {
    use image::AnimationDecoder as _;
    let dir = scratch("gif");
    let gif = dir.join("demo.gif");
    // No --face: the bundled head.
    if !rendered(
        Command::new(env!("CARGO_BIN_EXE_dynafex"))
            .args(["render", &demo(), "--size", "96x96", "--frames", "20..25", "-o"])
            .arg(&gif)
            .env("PATH", "/nonexistent"),
    ) {
        return;
    }
    let decoder =
        image::codecs::gif::GifDecoder::new(std::io::BufReader::new(std::fs::File::open(&gif).unwrap())).unwrap();
    let frames = decoder.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), 5);
    assert_eq!(frames[0].buffer().dimensions(), (96, 96));
    // 25 fps is 4 hundredths of a second a frame.
    let (num, den) = frames[0].delay().numer_denom_ms();
    assert_eq!(num / den, 40);
    assert!(!dir.join("demo.partial.gif").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn face_rig_writes_a_map_with_parts_and_influences_that_loads_as_the_face_map() {
    let head = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman");
    let dir = scratch("face-rig");
    let rig = dir.join("head.fp.json");
    let o = Command::new(env!("CARGO_BIN_EXE_dynafex"))
        .arg("face-rig")
        .arg(head.join("makehuman_head.obj"))
        .arg("--map")
        .arg(head.join("makehuman_head.fp.json"))
        .arg("-o")
        .arg(&rig)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&rig).unwrap();
    assert!(text.contains("\"parts\"") && text.contains("\"upper_lip\"") && text.contains("\"influences\""));
    let posed = dir.join("posed.obj");
    let o = Command::new(env!("CARGO_BIN_EXE_dynafex"))
        .arg("face-pose")
        .arg(head.join("makehuman_head.obj"))
        .arg("--map")
        .arg(&rig)
        .args(["--faps", "3=600"])
        .arg("-o")
        .arg(&posed)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_editor_without_a_display_says_so_and_exits_1() {
    let o = Command::new(env!("CARGO_BIN_EXE_dynafex"))
        .arg("edit")
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .env("DYNAFEX_NO_AUDIO", "1")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("no display"), "{}", stderr(&o));
}

#[test]
fn make_head_writes_the_built_in_head_as_committed_and_refuses_an_unknown_density() {
    let dir = scratch("make-head");
    let o = dynafex(&["make-head", "-o", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("84 feature points"));
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/dynafex");
    for file in ["dynafex_head.obj", "dynafex_head.fp.json"] {
        let made = std::fs::read_to_string(dir.join(file)).unwrap();
        assert_eq!(made, std::fs::read_to_string(committed.join(file)).unwrap(), "{file} differs from assets/");
    }
    let o = dynafex(&[
        "face-info",
        dir.join("dynafex_head.obj").to_str().unwrap(),
        "--map",
        dir.join("dynafex_head.fp.json").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = dynafex(&["make-head", "--density", "huge", "-o", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--density huge"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_writes_a_glb_with_its_audio_and_arkit_curves() {
    let dir = scratch("export-engines");
    let glb = dir.join("demo.glb");
    let o = dynafex(&["export", &demo(), "-o", glb.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("229 frames"), "{}", stdout(&o));
    assert_eq!(&std::fs::read(&glb).unwrap()[..4], b"glTF");
    let wav = hound::WavReader::open(dir.join("demo.wav")).unwrap();
    let demo_wav = hound::WavReader::open(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/demo.wav")).unwrap();
    assert_eq!(wav.duration(), demo_wav.duration(), "the clip's whole audio beside the GLB");

    let csv = dir.join("demo.csv");
    let o = dynafex(&["export", &demo(), "-o", csv.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 229);
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let jaw = header.iter().position(|h| *h == "JawOpen").unwrap();
    let most_open =
        text.lines().skip(1).map(|l| l.split(',').nth(jaw).unwrap().parse::<f32>().unwrap()).fold(0.0f32, f32::max);
    assert!(most_open > 0.2, "the demo speaks: the jaw opens ({most_open})");

    let json = dir.join("demo.json");
    let o = dynafex(&["export", &demo(), "-o", json.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["numPoses"], 52);
    assert_eq!(v["numFrames"], 229);
    assert_eq!(v["weightMat"].as_array().unwrap().len(), 229);
}

#[test]
fn export_refuses_an_output_it_cannot_write_with_exit_2() {
    let dir = scratch("export-bad");
    let o = dynafex(&["export", &demo(), "-o", dir.join("demo.obj").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("use .glb"), "{}", stderr(&o));
    assert!(std::fs::read_dir(&dir).unwrap().next().is_none(), "nothing written");
}

#[test]
fn a_contact_sheet_at_several_intensities_has_a_row_each_and_bad_rows_are_refused() {
    let dir = scratch("intensities");
    let head = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman/makehuman_head.obj");
    let head = head.to_str().unwrap();
    let png = dir.join("sheet.png");
    let png_s = png.to_str().unwrap();
    let args = ["face-render", head, "--contact-sheet", "--intensities", "0.3,1", "--size", "48x48", "-o", png_s];
    let o = dynafex(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let sheet = image::open(&png).unwrap().to_rgba8();
    assert_eq!(sheet.dimensions(), (9 * 48, 2 * 48), "the neutral face and 8 emotions, a row per intensity");
    // The neutral tiles of both rows are the same face; joy at 1 is not the neutral face.
    let tile = |c: u32, r: u32| image::imageops::crop_imm(&sheet, c * 48, r * 48, 48, 48).to_image();
    assert_eq!(tile(0, 0), tile(0, 1));
    assert_ne!(tile(1, 1), tile(0, 1));
    for bad in ["0", "0.5,x", "4"] {
        let o = dynafex(&["face-render", head, "--contact-sheet", "--intensities", bad, "-o", png_s]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(stderr(&o).contains("--intensities"), "{bad}: {}", stderr(&o));
    }
}

#[test]
fn key_adds_moves_and_removes_keys_on_a_layer_and_refuses_bad_ones_leaving_the_clip_alone() {
    let dir = scratch("key");
    let demo_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo");
    for f in ["demo.toml", "demo.wav", "demo.phonemes.tsv"] {
        std::fs::copy(demo_dir.join(f), dir.join(f)).unwrap();
    }
    let clip = dir.join("demo.toml");
    let c = clip.to_str().unwrap();
    let key = |extra: &[&str]| {
        let mut args = vec!["key", c, "--layer", "brow", "--channel", "raise_l_i_eyebrow"];
        args.extend_from_slice(extra);
        dynafex(&args)
    };
    // One brow raised on one word: up at 1.2 s, back by 1.6 s.
    for extra in [
        &["--at", "1.0", "--value", "0"][..],
        &["--at", "1.2", "--value=180", "--interp", "bezier"],
        &["--at", "1.6", "--value", "0"],
    ] {
        let o = key(extra);
        assert_eq!(o.status.code(), Some(0), "{extra:?}: {}", stderr(&o));
    }
    // Negative numbers, both ways of writing them; a head nod on its own layer, as an override.
    let o = dynafex(&[
        "key",
        c,
        "--layer",
        "nod",
        "--mode",
        "override",
        "--channel",
        "head_pitch",
        "--at",
        "2.0",
        "--value",
        "-120",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = key(&["--at", "1.2", "--value=-40"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("moved the key"), "{}", stdout(&o));
    let info = stdout(&dynafex(&["info", c]));
    assert!(info.contains("layers: 2"), "{info}");
    assert!(info.contains("brow (additive, weight 1)"), "{info}");
    assert!(info.contains("nod (override, weight 1)"), "{info}");
    assert!(info.contains("raise_l_i_eyebrow      3 keys 1.00-1.60 s"), "{info}");
    let loaded = dynafex::clip::io::load_clip(&clip).unwrap().clip;
    let brow = &loaded.layers[0].curves[0].keys;
    assert_eq!((brow[1].time_secs, brow[1].value), (1.2, -40.0));
    assert_eq!(brow[1].interp, dynafex::clip::layers::Interp::Bezier, "a moved key keeps its interpolation");

    // Refused: the file stays byte for byte.
    let before = std::fs::read(&clip).unwrap();
    for (args, says) in [
        (
            vec!["key", c, "--layer", "brow", "--channel", "raise_eyebrowz", "--at", "1", "--value", "1"],
            "unknown channel",
        ),
        (vec!["key", c, "--layer", "brow", "--channel", "open_jaw", "--at", "99", "--value", "1"], "outside the clip"),
        (vec!["key", c, "--layer", "brow", "--channel", "open_jaw", "--at", "1", "--value", "nan"], "finite"),
        (
            vec![
                "key",
                c,
                "--layer",
                "brow",
                "--channel",
                "open_jaw",
                "--at",
                "1",
                "--value",
                "1",
                "--interp",
                "cubic",
            ],
            "not an interpolation",
        ),
        (vec!["key", c, "--layer", "brow", "--channel", "open_jaw", "--at", "3", "--remove"], "no key"),
    ] {
        let o = dynafex(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert_eq!(std::fs::read(&clip).unwrap(), before, "{args:?} left the clip alone");
    }

    // Exports carry the layers, or not, as --layers says.
    let fap_with = dir.join("with.fap");
    let fap_none = dir.join("none.fap");
    let fap_nod = dir.join("nod.fap");
    for (layers, out) in [("all", &fap_with), ("none", &fap_none), ("nod", &fap_nod)] {
        let o = dynafex(&["export-fap", c, "--layers", layers, "-o", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let frames = |p: &Path| dynafex::mpeg4::FapFile::parse(&std::fs::read_to_string(p).unwrap()).unwrap().frames;
    let (with, none, nod) = (frames(&fap_with), frames(&fap_none), frames(&fap_nod));
    let brow_fap = dynafex::mpeg4::FapId::from_name("raise_l_i_eyebrow").unwrap();
    let pitch = dynafex::mpeg4::FapId::from_name("head_pitch").unwrap();
    // Frame 30 is 1.2 s: the synthesis minus 40 (the .fap's integer precision).
    let (w, n) = (with[30].frame.value(brow_fap), none[30].frame.value(brow_fap));
    assert!((w - (n - 40.0)).abs() <= 1.0, "with {w}, without {n}");
    assert_eq!(nod[30].frame.value(brow_fap), n, "--layers nod leaves the brow layer out");
    assert_eq!(with[50].frame.value(pitch), -120.0, "the nod's override at 2.0 s");
    assert_eq!(nod[50].frame.value(pitch), -120.0);
    let o = dynafex(&["export-fap", c, "--layers", "brow,nope", "-o", fap_none.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no layer named nope"), "{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}
