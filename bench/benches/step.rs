//! Criterion benchmarks of one frame of the solver on the default scene and on the
//! experiment cube (single thread, scalar kernels).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use viscera_bench::{cube_world, default_scene_warm};

fn bench_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("frame");
    let mut scene = default_scene_warm();
    let nodes = scene.world.nodes().len() as u64;
    g.throughput(Throughput::Elements(nodes));
    g.bench_function("default_scene", |b| {
        b.iter(|| {
            let t = scene.world.time() + f64::from(scene.world.settings().frame_dt);
            scene.drive(t);
            scene.world.step();
            black_box(scene.world.positions()[0]);
        });
    });
    let mut cube = cube_world();
    g.throughput(Throughput::Elements(cube.nodes().len() as u64));
    g.bench_function("cube_343_nodes", |b| {
        b.iter(|| {
            cube.step();
            black_box(cube.positions()[0]);
        });
    });
    g.finish();
}

/// A sleeping world against the same world awake, and a scene that holds nothing but
/// free nodes (every stage but the prediction skipped).
fn bench_skips(c: &mut Criterion) {
    let mut g = c.benchmark_group("skip");
    let mut asleep = cube_world();
    asleep
        .set_sleeping(Some(viscera::SleepParams::default()))
        .expect("valid");
    let mut awake = asleep.clone();
    for _ in 0..3000 {
        asleep.step();
        if asleep.is_asleep() {
            break;
        }
    }
    assert!(asleep.is_asleep(), "the cube settles");
    awake.set_sleeping(None).expect("valid");
    for _ in 0..60 {
        awake.step();
    }
    g.bench_function("cube_awake", |b| {
        b.iter(|| {
            awake.step();
            black_box(awake.positions()[0]);
        });
    });
    g.bench_function("cube_asleep", |b| {
        b.iter(|| {
            asleep.step();
            black_box(asleep.positions()[0]);
        });
    });
    let mut free = viscera_bench::free_nodes(343);
    g.throughput(Throughput::Elements(343));
    g.bench_function("free_nodes_343", |b| {
        b.iter(|| {
            free.step();
            black_box(free.positions()[0]);
        });
    });
    g.finish();
}

/// A 20k-node box with its nodes in a scattered order, stepped as given and renumbered.
fn bench_renumber(c: &mut Criterion) {
    let mut g = c.benchmark_group("renumber");
    g.sample_size(10);
    for (name, on) in [("shuffled_20k", false), ("renumbered_20k", true)] {
        let mut w = viscera_bench::shuffled_box([40, 20, 20], on);
        w.step();
        g.throughput(Throughput::Elements(w.nodes().len() as u64));
        g.bench_function(name, |b| {
            b.iter(|| {
                w.step();
                black_box(w.positions()[0]);
            });
        });
    }
    g.finish();
}

criterion_group!(benches, bench_step, bench_skips, bench_renumber);
criterion_main!(benches);
