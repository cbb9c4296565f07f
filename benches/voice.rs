//! Speed of the voice estimate that recognition without a transcript starts with (criterion):
//! the MLLR transform of the acoustic model to the voice of the bundled demo clip's audio,
//! estimated from its features, and the scoring model moved by it (`VoiceFeatures::voice`).
//! Needs PocketSphinx and its English model (`scripts/setup.sh`); says so and measures nothing
//! without them.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dynafex::audio::read_for_analysis;
use dynafex::speech::align::{Recognizer, voice_features};
use std::hint::black_box;
use std::path::Path;

fn voice(c: &mut Criterion) {
    let wav = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/demo.wav");
    let samples = read_for_analysis(&wav).unwrap();
    let recognizer = Recognizer::new();
    let features = match voice_features(&samples, recognizer.worker(0)) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("voice bench skipped: {e}");
            return;
        }
    };
    let secs = samples.len() as f64 / 16_000.0;
    let mut group = c.benchmark_group("voice");
    group.sample_size(20);
    group.throughput(Throughput::Elements((secs * 100.0) as u64));
    group.bench_function(format!("estimate from {secs:.1} s"), |b| b.iter(|| black_box(features.voice(&recognizer))));
    group.finish();
}

criterion_group!(benches, voice);
criterion_main!(benches);
