//! Whole-clip synthesis speed (criterion): the demo clip, and a one-hour clip at 25 fps made by
//! repeating the demo's phonemes and episodes (90,000 frames). Throughput is reported in frames;
//! the goal is >= 5 million frames/s on one core (a 1-hour clip in under 20 ms).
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

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("synthesis");
    let mut frames = Vec::new();
    for (name, (clip, phonemes)) in [("demo_clip", demo()), ("one_hour_clip", one_hour())] {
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
