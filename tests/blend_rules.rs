//! The paper's section 7 blend, case by case, through the whole synthesiser with the `paper`
//! rule: the emotion stage with 0, 1 or 2 vectors, and the three viseme/emotion rules with beta.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves

use dynafex::clip::model::{BlendRule, DerivedBlend};
use dynafex::clip::{Clip, EmotionSpec, Episode, PhonemeSegment};
use dynafex::emotion::Family;
use dynafex::mpeg4::{FapId, FapMask, Viseme};
use dynafex::synth::profiles::profile;
use dynafex::synth::viseme_profiles::viseme_faps;
use dynafex::synth::{FrameCursor, Synthesizer};

fn fap(n: u8) -> usize {
    FapId::new(n).unwrap().index()
}

fn quiet_clip(beta: f64) -> Clip {
    let mut c = Clip::new(25.0);
    c.beta = beta;
    c.synthesis.blend_rule = BlendRule::Paper;
    c.synthesis.derived_blend = DerivedBlend::PaperMean;
    c.nonverbal.blinks = false;
    c.nonverbal.gaze = false;
    c.nonverbal.head_motion = 0.0;
    c.duration_secs = Some(4.0);
    c
}

/// A long "aa" from 1 s to 3 s so its middle is the bare viseme target.
fn aa_track() -> Vec<PhonemeSegment> {
    vec![
        PhonemeSegment(0.0, 1.0, "SIL".into()),
        PhonemeSegment(1.0, 3.0, "AA".into()),
        PhonemeSegment(3.0, 4.0, "SIL".into()),
    ]
}

fn joy_from_zero() -> Episode {
    Episode::at(EmotionSpec::Named("joy".into()), 0.0, 0.01, 3.9, 0.01)
}

#[test]
fn no_emotion_and_no_viseme_leaves_the_mouth_masked_out() {
    let s = Synthesizer::new(&quiet_clip(0.65), &[]).unwrap();
    let f = s.frame_at(2.0, &mut FrameCursor::default());
    assert_eq!(f.mask.intersection(FapMask::mouth()), FapMask::NONE);
    assert!(!f.mask.contains(FapId::VISEME));
    assert!(f.values.iter().all(|v| *v == 0.0));
}

#[test]
fn one_emotion_vector_is_passed_through_with_all_faps_but_fap1() {
    let mut c = quiet_clip(0.65);
    c.episodes.push(joy_from_zero());
    let s = Synthesizer::new(&c, &[]).unwrap();
    let f = s.frame_at(2.0, &mut FrameCursor::default());
    assert_eq!(f.values.to_vec(), profile(Family::Joy).to_vec());
    assert_eq!(f.mask, FapMask::ALL.without(FapId::VISEME));
}

#[test]
fn two_emotion_vectors_are_averaged_with_faps_1_and_2_zero() {
    let mut c = quiet_clip(0.65);
    c.episodes.push(Episode::at(EmotionSpec::Named("love".into()), 0.0, 0.01, 3.9, 0.01));
    let s = Synthesizer::new(&c, &[]).unwrap();
    let f = s.frame_at(2.0, &mut FrameCursor::default());
    let (joy, trust) = (profile(Family::Joy), profile(Family::Trust));
    for i in 2..68 {
        assert!((f.values[i] - (joy[i] + trust[i]) / 2.0).abs() < 1e-3, "FAP {}", i + 1);
    }
    assert_eq!((f.values[0], f.values[1]), (0.0, 0.0));
}

#[test]
fn rule_1_without_a_viseme_the_emotion_drives_the_mouth() {
    let mut c = quiet_clip(0.65);
    c.episodes.push(joy_from_zero());
    let s = Synthesizer::new(&c, &aa_track()).unwrap();
    // 0.5 s is silence: no viseme vector, so the mouth FAPs are the emotion's.
    let f = s.frame_at(0.5, &mut FrameCursor::default());
    assert_eq!(f.values[fap(12)], profile(Family::Joy)[fap(12)]);
}

#[test]
fn rule_2_a_viseme_without_emotion_drives_the_mouth_alone() {
    let s = Synthesizer::new(&quiet_clip(0.65), &aa_track()).unwrap();
    let f = s.frame_at(2.0, &mut FrameCursor::default());
    let aa = viseme_faps(Viseme::AA);
    assert!((f.values[fap(3)] - aa[fap(3)]).abs() < 1.0, "{} vs {}", f.values[fap(3)], aa[fap(3)]);
    assert!(f.mask.contains(FapId::new(3).unwrap()));
}

#[test]
fn rule_3_emotion_and_viseme_blend_with_beta() {
    for beta in [0.0, 0.65, 1.0] {
        let mut c = quiet_clip(beta);
        c.episodes.push(joy_from_zero());
        let s = Synthesizer::new(&c, &aa_track()).unwrap();
        let f = s.frame_at(2.0, &mut FrameCursor::default());
        let (joy, aa) = (profile(Family::Joy), viseme_faps(Viseme::AA));
        for n in [3u8, 5, 12, 59] {
            let expected = (1.0 - beta as f32) * joy[fap(n)] + beta as f32 * aa[fap(n)];
            assert!(
                (f.values[fap(n)] - expected).abs() < 1.0,
                "beta {beta} FAP {n}: {} vs {expected}",
                f.values[fap(n)]
            );
        }
        // Outside the mouth the viseme mask is 0: the emotion stays whole.
        assert_eq!(f.values[fap(41)], joy[fap(41)]);
    }
}
