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

criterion_group!(benches, bench_step);
criterion_main!(benches);
