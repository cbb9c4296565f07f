//! Generators of valid clips and `.fap` files shared by the property tests.
#![allow(clippy::unwrap_used)] // tests unwrap what they build themselves
#![allow(dead_code)]

use dynafex::clip::model::{AffectKey, BlendRule, DerivedBlend, PhonemeTrack};
use dynafex::clip::{Clip, EmotionSpec, Episode, PhonemeSegment};
use dynafex::emotion::{AffectLayer, AxisWarp, CurveShape, EpisodeMode};
use dynafex::mpeg4::{FapFile, FapFrame, FapMask, FapRecord};
use proptest::prelude::*;

fn tenth(max: u32) -> impl Strategy<Value = f64> {
    (0..=max).prop_map(|k| k as f64 / 10.0)
}

fn emotion() -> impl Strategy<Value = EmotionSpec> {
    prop_oneof![
        prop::sample::select(vec![
            "joy",
            "love",
            "serenity",
            "awe",
            "mild contempt",
            "love with a hint of surprise",
            "terror"
        ])
        .prop_map(|s| EmotionSpec::Named(s.to_string())),
        prop::array::uniform4(-10i32..=10).prop_map(|a| EmotionSpec::Vector(a.map(|x| x as f64 / 10.0))),
    ]
}

fn episode() -> impl Strategy<Value = Episode> {
    (emotion(), tenth(10), tenth(50), tenth(5), tenth(20), tenth(10), any::<bool>(), 0u8..3, any::<bool>()).prop_map(
        |(emotion, intensity, start, onset, sustain, decay, by_frames, shape, add)| {
            let mut e = Episode::at(emotion, start, onset, sustain, decay);
            e.intensity = intensity;
            e.shape = [CurveShape::Linear, CurveShape::Smoothstep, CurveShape::Exponential][shape as usize];
            e.mode = if add { EpisodeMode::Add } else { EpisodeMode::Blend };
            if by_frames {
                let first = (start * 25.0) as u64;
                e.start_secs = None;
                e.sustain_secs = None;
                e.frames = Some([first, first + ((onset + decay) * 25.0).ceil() as u64 + 10]);
            }
            e
        },
    )
}

fn layer() -> impl Strategy<Value = AffectLayer> {
    prop_oneof![
        Just(AffectLayer::Neutral),
        (tenth(10), tenth(10), tenth(10), tenth(10), tenth(10)).prop_map(|(o, c, e, a, n)| {
            AffectLayer::BigFive {
                openness: o,
                conscientiousness: c,
                extraversion: e,
                agreeableness: a,
                neuroticism: n,
            }
        }),
        (-10i32..=10, -10i32..=10)
            .prop_map(|(e, t)| AffectLayer::Thayer { energy: e as f64 / 10.0, tension: t as f64 / 10.0 }),
        tenth(10).prop_map(|level| AffectLayer::Formal { level }),
        tenth(10).prop_map(|level| AffectLayer::Intimate { level }),
        (1u32..30, 1u32..30).prop_map(|(k, p)| AffectLayer::Custom {
            x: AxisWarp::Gain { k: k as f64 / 10.0 },
            y: AxisWarp::Power { p: p as f64 / 10.0 },
            z: AxisWarp::Curve { points: vec![[-2.0, -2.0], [0.0, 0.3], [2.0, 2.0]] },
            w: AxisWarp::Bias { b: -0.5 },
        }),
    ]
}

/// Valid clips (g = 3 leaves room for every generated intensity).
pub fn clip() -> impl Strategy<Value = Clip> {
    (
        prop::collection::vec(episode(), 0..5),
        layer(),
        layer(),
        layer(),
        prop::collection::vec((1u32..90, layer()), 0..3),
        prop::collection::vec((1u32..4, prop::sample::select(vec!["SIL", "AA", "P", "UW", "S", "iy1", "ch"])), 0..12),
        any::<u64>(),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(|(episodes, personality, mood, environment, keys, phones, seed, smooth, weighted)| {
            let mut c = Clip::new(25.0);
            c.gamma = 3.0;
            c.seed = seed;
            c.synthesis.blend_rule = if smooth { BlendRule::Smooth } else { BlendRule::Paper };
            c.synthesis.derived_blend =
                if weighted { DerivedBlend::IntensityWeighted } else { DerivedBlend::PaperMean };
            c.episodes = episodes;
            c.character.personality = personality;
            c.character.mood = mood;
            c.character.environment = environment;
            let mut t = 0;
            c.character.keys = keys
                .into_iter()
                .map(|(dt, l)| {
                    t += dt;
                    AffectKey { time_secs: t as f64 / 10.0, personality: None, mood: Some(l), environment: None }
                })
                .collect();
            let mut at = 0.0;
            let segments = phones
                .into_iter()
                .map(|(d, p)| {
                    let s = PhonemeSegment(at, at + d as f64 / 10.0, p.to_string());
                    at += d as f64 / 10.0;
                    s
                })
                .collect();
            c.phonemes = PhonemeTrack { segments, ..PhonemeTrack::default() };
            c
        })
}

pub fn fap_file() -> impl Strategy<Value = FapFile> {
    let record = (prop::collection::vec(any::<bool>(), 68), prop::collection::vec(-2000i32..2000, 68), any::<bool>());
    (prop::collection::vec(record, 0..6), 1u32..120).prop_map(|(records, fps)| {
        let frames = records
            .into_iter()
            .enumerate()
            .map(|(i, (flags, values, high))| {
                let mut mask_flags = [false; 68];
                mask_flags.copy_from_slice(&flags);
                // Invariant of FapRecord: the FAP 1/2 mask bits say whether their fields exist.
                mask_flags[0] = high;
                mask_flags[1] = high;
                let mask = FapMask::from_flags(&mask_flags);
                let mut frame = FapFrame { values: [0.0; 68], mask };
                for f in mask.iter().filter(|f| !f.is_high_level()) {
                    frame.values[f.index()] = values[f.index()] as f32;
                }
                FapRecord {
                    frame_number: i as u64 * 2,
                    frame,
                    viseme: high.then_some([1, 10, 32, 0]),
                    expression: high.then_some([1, 63, 0, 0, 0, 0]),
                }
            })
            .collect();
        FapFile { name: "prop".into(), fps: fps as f64, frames }
    })
}
