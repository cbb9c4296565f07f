//! Whole-clip synthesis speed (criterion): the demo clip, and a one-hour clip at 25 fps made by
//! repeating the demo's phonemes and episodes (90,000 frames). Throughput is reported in frames;
//! the goal is >= 5 million frames/s on one core (a 1-hour clip in under 20 ms). With the hand's
//! heaviest load, the hour with 20 channel layers of 68 channels with 1,000 keys each, the goal
//! is >= 1 million frames/s.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dynafex::clip::{Clip, PhonemeSegment, load_clip};
use dynafex::synth::Synthesizer;
use std::hint::black_box;
use std::path::Path;

fn demo() -> (Clip, Vec<PhonemeSegment>) {
    let loaded = load_clip(&Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/demo.toml")).unwrap();
    (loaded.clip, loaded.phonemes)
}

/// The demo repeated back to back for an hour.
pub fn one_hour() -> (Clip, Vec<PhonemeSegment>) {
    let (clip, phonemes) = demo();
    let period = clip.duration_secs.unwrap();
    let reps = (3600.0 / period).ceil() as usize;
    let mut long = clip.clone();
    long.duration_secs = Some(3600.0);
    long.phonemes.file = None;
    long.episodes.clear();
    long.character.keys.clear();
    let mut track = Vec::new();
    for r in 0..reps {
        let offset = r as f64 * period;
        for e in &clip.episodes {
            let mut e = e.clone();
            if let Some(s) = e.start_secs.as_mut() {
                *s += offset;
            }
            if let Some([a, b]) = e.frames.as_mut() {
                let shift = (offset * clip.fps).round() as u64;
                *a += shift;
                *b += shift;
            }
            long.episodes.push(e);
        }
        track.extend(phonemes.iter().map(|p| PhonemeSegment(p.0 + offset, p.1 + offset, p.2.clone())));
    }
    (long, track)
}

/// Twenty layers (additive and override by turns) over every channel, 1,000 keys on each,
/// spread over the clip with every kind of interpolation.
fn with_layers((mut clip, phonemes): (Clip, Vec<PhonemeSegment>)) -> (Clip, Vec<PhonemeSegment>) {
    use dynafex::clip::layers::{Curve, Interp, Key, Layer, LayerMode};
    let length = clip.duration_secs.unwrap();
    let channels: Vec<String> = dynafex::mpeg4::FapId::all()
        .filter(|f| !f.is_high_level())
        .map(|f| f.info().name.to_string())
        .chain(["gaze_yaw".to_string(), "gaze_pitch".to_string()])
        .collect();
    assert_eq!(channels.len(), 68);
    clip.layers = (0..20)
        .map(|l| Layer {
            mode: if l % 2 == 0 { LayerMode::Additive } else { LayerMode::Override },
            weight: 0.5,
            curves: channels
                .iter()
                .enumerate()
                .map(|(c, channel)| Curve {
                    channel: channel.clone(),
                    keys: (0..1000)
                        .map(|k| Key {
                            interp: Interp::ALL[(k + c) % 4],
                            ..Key::new(length * (k as f64 + 0.5) / 1000.0, ((k * 37 + c * 11 + l) % 200) as f64 - 100.0)
                        })
                        .collect(),
                })
                .collect(),
            ..Layer::new(&format!("layer {l}"))
        })
        .collect();
    (clip, phonemes)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("synthesis");
    let mut frames = Vec::new();
    for (name, (clip, phonemes)) in
        [("demo_clip", demo()), ("one_hour_clip", one_hour()), ("one_hour_clip_20_layers", with_layers(one_hour()))]
    {
        let synth = Synthesizer::new(&clip, &phonemes).unwrap();
        group.throughput(Throughput::Elements(synth.frame_count()));
        group.bench_function(name, |b| {
            b.iter(|| {
                synth.render_into(&mut frames);
                black_box(&frames);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
