//! CPU deformation speed (criterion): the bundled MakeHuman head (5,704 vertices) made compliant
//! from its feature-point map, deformed by a frame with jaw, lips, lids, brows, eyes and head all
//! active; then the same head subdivided once and twice (about 23k and 90k vertices) to show how
//! the cost grows with vertices x influences; then the built-in head at both densities (about
//! 12.6k and 102k vertices), on the CPU and on the GPU (lavapipe here). Throughput is reported
//! in frames. `rig_build`: making each head's rig from its map (parts and pieces found, the
//! influence table, the limits), what loading a head costs after reading it.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dynafex::face::{FaceRig, FeaturePointMap, parse_obj};
use dynafex::mpeg4::{FapFrame, FapId};
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/makehuman");
    let (Ok(obj), Ok(map)) = (
        std::fs::read_to_string(dir.join("makehuman_head.obj")),
        std::fs::read_to_string(dir.join("makehuman_head.fp.json")),
    ) else {
        eprintln!("assets/faces/makehuman is missing: nothing to measure");
        return;
    };
    let mesh = parse_obj(&obj).unwrap();
    let map = FeaturePointMap::parse(&map).unwrap();
    let rig = FaceRig::new(&mesh, &map).unwrap();
    let mut frame = FapFrame::NEUTRAL;
    for (n, v) in [
        (3u8, 500.0f32),
        (5, -200.0),
        (12, 150.0),
        (13, 150.0),
        (19, 600.0),
        (20, 600.0),
        (23, 5000.0),
        (31, 100.0),
        (48, 2000.0),
        (59, 200.0),
    ] {
        frame.set(FapId::new(n).unwrap(), v);
    }
    let mut out = Vec::new();
    let mut normals = Vec::new();
    let mut group = c.benchmark_group("deform");
    group.throughput(Throughput::Elements(1));
    group.bench_function("makehuman_5704_vertices", |b| {
        b.iter(|| {
            rig.deform(black_box(&frame), &mut out);
            black_box(&out);
        })
    });
    group.bench_function("makehuman_with_normals", |b| {
        b.iter(|| {
            rig.deform(black_box(&frame), &mut out);
            rig.normals_into(&out, &mut normals);
            black_box(&normals);
        })
    });
    // Scale: the same head subdivided (the map's vertices keep their numbers).
    let mut dense = mesh.clone();
    for _ in 0..2 {
        dense = dense.subdivided();
        let dense_rig = FaceRig::new(&dense, &map).unwrap();
        eprintln!("subdivided head: {} vertices, {} influences", dense.positions.len(), dense_rig.influence_count());
        group.bench_function(format!("makehuman_subdivided_{}_vertices", dense.positions.len()), |b| {
            b.iter(|| {
                dense_rig.deform(black_box(&frame), &mut out);
                black_box(&out);
            })
        });
    }
    eprintln!("head: {} vertices, {} influences", mesh.positions.len(), rig.influence_count());
    let gpu = dynafex::render::GpuContext::new_headless().map_err(|e| eprintln!("no GPU benchmark: {e}")).ok();
    let gpu_bench =
        |group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>, name: &str, rig: &FaceRig| {
            let Some(gpu) = &gpu else { return };
            let deformer = dynafex::render::GpuDeformer::new(gpu, rig);
            let adapter = gpu.adapter_name.split_whitespace().next().unwrap_or("adapter").to_string();
            group.bench_function(format!("gpu_{adapter}_{name}"), |b| {
                b.iter(|| {
                    deformer.deform(gpu, rig, black_box(&frame));
                    gpu.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
                })
            });
        };
    gpu_bench(&mut group, "makehuman", &rig);
    // The built-in head, both densities.
    let builtin = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces/dynafex");
    for stem in ["dynafex_head", "dynafex_head_100k"] {
        let (Ok(obj), Ok(map)) = (
            std::fs::read_to_string(builtin.join(format!("{stem}.obj"))),
            std::fs::read_to_string(builtin.join(format!("{stem}.fp.json"))),
        ) else {
            continue;
        };
        let mesh = parse_obj(&obj).unwrap();
        let head = FaceRig::new(&mesh, &FeaturePointMap::parse(&map).unwrap()).unwrap();
        eprintln!("{stem}: {} vertices, {} influences", mesh.positions.len(), head.influence_count());
        let name = format!("{stem}_{}_vertices", mesh.positions.len());
        group.bench_function(format!("cpu_{name}"), |b| {
            b.iter(|| {
                head.deform(black_box(&frame), &mut out);
                black_box(&out);
            })
        });
        group.bench_function(format!("cpu_{name}_with_normals"), |b| {
            b.iter(|| {
                head.deform(black_box(&frame), &mut out);
                head.normals_into(&out, &mut normals);
                black_box(&normals);
            })
        });
        gpu_bench(&mut group, &name, &head);
    }
    group.finish();
    let mut build = c.benchmark_group("rig_build");
    build.sample_size(10);
    let heads = [("makehuman", "makehuman_head"), ("dynafex", "dynafex_head"), ("dynafex", "dynafex_head_100k")];
    for (folder, stem) in heads {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/faces").join(folder);
        let (Ok(obj), Ok(map)) = (
            std::fs::read_to_string(dir.join(format!("{stem}.obj"))),
            std::fs::read_to_string(dir.join(format!("{stem}.fp.json"))),
        ) else {
            continue;
        };
        let (mesh, map) = (parse_obj(&obj).unwrap(), FeaturePointMap::parse(&map).unwrap());
        build.bench_function(format!("{stem}_{}_vertices", mesh.positions.len()), |b| {
            b.iter(|| black_box(FaceRig::new(black_box(&mesh), &map).unwrap()))
        });
    }
    build.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
