//! One face image as the editor's viewport asks for it (criterion): deform on the CPU, draw with
//! the wgpu renderer (4x MSAA, and in draft mode with one sample) on the headless adapter (lavapipe where there is no GPU) and read
//! the pixels back, for both bundled heads at the viewport's size (600x380) and at a thumbnail
//! size (64x56), so the fixed per-image cost and the per-pixel cost can be told apart.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dynafex::face::{FeaturePointMap, parse_obj};
use dynafex::mpeg4::{FapFrame, FapId};
use dynafex::render::{FaceRenderer, FaceView, GpuContext};
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let gpu = match GpuContext::new_headless() {
        Ok(gpu) => gpu,
        Err(e) => {
            eprintln!("no adapter, nothing to measure: {e}");
            return;
        }
    };
    eprintln!("adapter: {}", gpu.adapter_name);
    let mut frame = FapFrame::NEUTRAL;
    for (n, v) in [(3u8, 500.0f32), (12, 150.0), (13, 150.0), (19, 300.0), (20, 300.0), (31, 100.0)] {
        frame.set(FapId::new(n).unwrap(), v);
    }
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces");
    let mut group = c.benchmark_group("face_image");
    group.throughput(Throughput::Elements(1));
    for (folder, stem) in [("makehuman", "makehuman_head"), ("dynafex", "dynafex_head")] {
        let (Ok(obj), Ok(map)) = (
            std::fs::read_to_string(assets.join(folder).join(format!("{stem}.obj"))),
            std::fs::read_to_string(assets.join(folder).join(format!("{stem}.fp.json"))),
        ) else {
            continue;
        };
        let view = FaceView::new(&parse_obj(&obj).unwrap(), &FeaturePointMap::parse(&map).unwrap()).unwrap();
        for (w, h) in [(600u32, 380u32), (64, 56)] {
            for draft in [false, true] {
                let mut renderer = FaceRenderer::new(&gpu, w, h);
                renderer.set_draft(draft);
                let mode = if draft { "draft" } else { "msaa4" };
                group.bench_function(format!("{stem}_{w}x{h}_{mode}"), |b| {
                    b.iter(|| black_box(view.render(&gpu, &mut renderer, black_box(&frame)).unwrap()))
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
