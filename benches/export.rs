//! Export speed (criterion): ARKit weights solved from FAP frames through the table (52 shapes;
//! goal at least 100,000 frames/s on one core), and a one-hour clip (90,000 frames at 25 fps,
//! the demo's frames repeated) made into an animated GLB on the bundled MakeHuman head (goal:
//! under 5 s), and a 100k-vertex ARKit rig loaded and rigged (goal: a large rig under 2 s).
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dynafex::blendshape::ArkitFromFaps;
use dynafex::clip::load_clip;
use dynafex::face::{FeaturePointMap, read_mesh};
use dynafex::mpeg4::FapFrame;
use dynafex::render::FaceView;
use dynafex::synth::Synthesizer;
use std::hint::black_box;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn demo_frames() -> Vec<FapFrame> {
    let loaded = load_clip(&root().join("assets/demo/demo.toml")).unwrap();
    Synthesizer::new(&loaded.clip, &loaded.phonemes).unwrap().render()
}

fn bench(c: &mut Criterion) {
    let demo = demo_frames();
    let mut group = c.benchmark_group("export");
    group.throughput(Throughput::Elements(demo.len() as u64));
    group.bench_function("arkit_solve_demo", |b| {
        let mut solver = ArkitFromFaps::new();
        let mut w = Vec::new();
        b.iter(|| {
            for f in &demo {
                solver.weights(black_box(f), &mut w);
            }
            black_box(&w);
        })
    });
    let hour: Vec<FapFrame> = demo.iter().cycle().take(90_000).copied().collect();
    let dir = root().join("assets/faces/makehuman");
    let mesh = read_mesh(&dir.join("makehuman_head.obj")).unwrap();
    let map = FeaturePointMap::parse(&std::fs::read_to_string(dir.join("makehuman_head.fp.json")).unwrap()).unwrap();
    let face = FaceView::new(&mesh, &map).unwrap();
    group.throughput(Throughput::Elements(hour.len() as u64));
    group.sample_size(10);
    group.bench_function("glb_one_hour", |b| {
        b.iter(|| black_box(dynafex::export::gltf::glb_of_frames(&face, 25.0, "hour", black_box(&hour))))
    });
    group.finish();

    // Loading a blendshape rig: the 100k-vertex built-in head baked into the 52 ARKit shapes,
    // read back (glTF, targets) and rigged (feature points found, solver built).
    let dir = root().join("assets/faces/dynafex");
    let mesh = read_mesh(&dir.join("dynafex_head_100k.obj")).unwrap();
    let map = FeaturePointMap::parse(&std::fs::read_to_string(dir.join("dynafex_head_100k.fp.json")).unwrap()).unwrap();
    let view = FaceView::new(&mesh, &map).unwrap();
    let tmp = std::env::temp_dir().join(format!("dynafex-bench-{}.glb", std::process::id()));
    std::fs::write(&tmp, dynafex::export::gltf::arkit_head_glb(&view, "big")).unwrap();
    // Weights solved on that rig, frame by frame (52 shapes, the pull towards the last frame).
    let rig = FaceView::open(&tmp, None).unwrap();
    let blend = rig.view.rig.blend().unwrap().clone();
    let mut group = c.benchmark_group("export");
    group.throughput(Throughput::Elements(demo.len() as u64));
    group.bench_function("rig_solve_demo", |b| b.iter(|| black_box(blend.weights_of_frames(black_box(&demo)))));
    group.finish();
    let mut group = c.benchmark_group("load");
    group.sample_size(10);
    group.bench_function("arkit_rig_100k", |b| {
        b.iter(|| black_box(FaceView::open(&tmp, None).unwrap().view.rig.rest().len()))
    });
    group.finish();
    std::fs::remove_file(&tmp).ok();
}

criterion_group!(benches, bench);
criterion_main!(benches);
