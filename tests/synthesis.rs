//! Whole-clip synthesis: never NaN, always in range (property test over generated clips), the
//! demo clip's export matches the recorded `.fap` (re-record with UPDATE_SNAPSHOTS=1), and an
//! episode edit leaves the automatic blinks elsewhere where they were.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

mod common;

use dynafex::clip::{EmotionSpec, load_clip};
use dynafex::mpeg4::fap::plausible_range;
use dynafex::mpeg4::{FapFile, FapId};
use dynafex::synth::Synthesizer;
use proptest::prelude::*;
use std::path::Path;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn synthesis_never_yields_nan_and_stays_in_range(c in common::clip()) {
        let phonemes = c.phonemes.segments.clone();
        let s = Synthesizer::new(&c, &phonemes).map_err(|e| TestCaseError::fail(e.to_string()))?;
        for frame in s.render().iter().take(2000) {
            prop_assert!(frame.is_finite());
            for f in FapId::all() {
                let v = frame.value(f);
                let (lo, hi) = plausible_range(f);
                prop_assert!(v >= lo && v <= hi, "{} = {}", f, v);
                if !frame.mask.contains(f) {
                    prop_assert_eq!(v, 0.0);
                }
            }
        }
    }
}

#[test]
fn the_demo_export_matches_the_recording() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let loaded = load_clip(&root.join("assets/demo/demo.toml")).unwrap();
    let synth = Synthesizer::new(&loaded.clip, &loaded.phonemes).unwrap();
    let text = dynafex::cli::fap_file_of("demo", &synth, None).write();
    let recorded_path = root.join("tests/data/demo.fap");
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&recorded_path, &text).unwrap();
    }
    let recorded =
        std::fs::read_to_string(&recorded_path).expect("tests/data/demo.fap missing: run with UPDATE_SNAPSHOTS=1");
    if text != recorded {
        let line = text.lines().zip(recorded.lines()).position(|(a, b)| a != b).unwrap_or(0);
        panic!(
            "demo export differs from tests/data/demo.fap at line {} (re-record with UPDATE_SNAPSHOTS=1 if intended)",
            line + 1
        );
    }
    let parsed = FapFile::parse(&recorded).unwrap();
    assert_eq!(parsed.frames.len() as u64, synth.frame_count());
    assert_eq!(parsed.fps, 25.0);
}

#[test]
fn editing_one_episode_of_the_demo_keeps_the_blinks_outside_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let loaded = load_clip(&root.join("assets/demo/demo.toml")).unwrap();
    let mut clip = loaded.clip.clone();
    // A minute of clip so that many blinks follow the episodes.
    clip.duration_secs = Some(60.0);
    let before = Synthesizer::new(&clip, &loaded.phonemes).unwrap();
    let episode = &mut clip.episodes[0];
    episode.emotion = EmotionSpec::Named("fear".into());
    let (start, end) = (episode.start_secs.unwrap(), episode.end_secs(clip.fps).unwrap());
    let after = Synthesizer::new(&clip, &loaded.phonemes).unwrap();
    // The crossfade into and out of the episode is the only time around it that it touches.
    let margin = clip.synthesis.transition_secs + 0.05;
    let outside = |s: &Synthesizer| -> Vec<f32> {
        s.blink_times_secs()
            .iter()
            .copied()
            .filter(|t| !((start - margin) as f32..(end + margin) as f32).contains(t))
            .collect()
    };
    assert!(outside(&before).len() > 10, "{:?}", before.blink_times_secs());
    assert_eq!(outside(&after), outside(&before));
}

#[test]
fn one_phoneme_hits_harder_or_mumbles_by_its_strength_and_the_rest_stay_as_synthesised() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let loaded = load_clip(&root.join("assets/demo/demo.toml")).unwrap();
    let render = |clip: &dynafex::clip::Clip| Synthesizer::new(clip, &loaded.phonemes).unwrap().render();
    let plain = render(&loaded.clip);
    let jaw = FapId::from_name("open_jaw").unwrap().index();
    // The first open vowel: the jaw's widest phoneme, "a" in espeak's alphabet.
    let vowel =
        loaded.phonemes.iter().find(|p| p.phone() == "a" && p.end_secs() - p.start_secs() > 0.06).unwrap().clone();
    let centre = (0.5 * (vowel.start_secs() + vowel.end_secs()) * loaded.clip.fps).floor() as usize;
    let with = |strength: f64| {
        let mut clip = loaded.clip.clone();
        clip.phonemes = clip.phonemes.with_strength(&vowel, strength);
        assert_eq!(clip.phonemes.strength_of(&vowel), strength);
        render(&clip)
    };
    let (hard, mumbled) = (with(2.0), with(0.0));
    let open = |frames: &[dynafex::mpeg4::FapFrame]| frames[centre].values[jaw];
    assert!(open(&hard) > open(&plain) * 1.3, "harder: {} vs {}", open(&hard), open(&plain));
    assert!(open(&mumbled) < open(&plain) * 0.7, "mumbled: {} vs {}", open(&mumbled), open(&plain));
    let (lo, hi) = plausible_range(FapId::from_name("open_jaw").unwrap());
    assert!(hard.iter().all(|f| f.values[jaw] >= lo && f.values[jaw] <= hi), "kept in range");
    // Two seconds away the face is as synthesised.
    let far = centre + 50;
    assert_eq!(hard[far].values, plain[far].values);
    // The strength is written on the phoneme track, one line, and reads back.
    let mut clip = loaded.clip.clone();
    clip.phonemes = clip.phonemes.with_strength(&vowel, 2.0);
    let text = dynafex::clip::script::write_clip(&clip);
    assert!(text.contains("strengths = [\n    { time_secs = "), "{text}");
    let back = dynafex::clip::script::parse_clip(&text).unwrap().clip;
    assert_eq!(back.phonemes.strengths, clip.phonemes.strengths);
    assert_eq!(dynafex::clip::script::write_clip(&back), text, "canonical: the same text again");
    // Out of range, it is an error at its line.
    let bad = text.replace("strength = 2.0", "strength = 5.0");
    let errors = dynafex::clip::script::parse_clip(&bad).unwrap_err();
    let line = bad.lines().position(|l| l.contains("strength = 5.0")).unwrap() + 1;
    let message = errors.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n");
    assert!(message.contains("strength") && message.contains(&format!("{line}:")), "{message}");
}
