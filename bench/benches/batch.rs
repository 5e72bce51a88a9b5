//! Criterion benchmark of the batch API: 64 independent small beam scenes (650 nodes
//! each, settled for 2 s so every iteration costs the same) stepped one frame per
//! iteration, serially and with `viscera::batch::step_all` in rayon's global pool.
//! The pool has one thread per core; set `RAYON_NUM_THREADS=T` to choose.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use viscera::scenes::{build_scene, SceneName};
use viscera::{batch, World};

/// Scenes per batch.
const COUNT: usize = 64;
/// Nodes per beam.
const NODES: usize = 650;

fn beams() -> Vec<World> {
    let mut scene = build_scene(SceneName::Beam, Some(NODES)).expect("the beam builds");
    for _ in 0..120 {
        scene.advance();
    }
    vec![scene.world().clone(); COUNT]
}

fn bench_batch(c: &mut Criterion) {
    let mut g = c.benchmark_group("batch");
    g.sample_size(20);
    g.throughput(Throughput::Elements(COUNT as u64));
    let mut worlds = beams();
    g.bench_function("64_beams_650_nodes/serial", |b| {
        b.iter(|| {
            for w in &mut worlds {
                w.step();
            }
            black_box(worlds[0].positions()[0]);
        });
    });
    let mut worlds = beams();
    let name = format!("64_beams_650_nodes/step_all_{}_threads", rayon_threads());
    g.bench_function(name, |b| {
        b.iter(|| {
            batch::step_all(&mut worlds);
            black_box(worlds[0].positions()[0]);
        });
    });
    g.finish();
}

/// Threads of rayon's global pool (what `RAYON_NUM_THREADS` or the core count gives).
fn rayon_threads() -> usize {
    std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from))
}

criterion_group!(benches, bench_batch);
criterion_main!(benches);
