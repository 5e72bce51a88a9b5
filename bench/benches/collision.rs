//! Criterion benchmarks of collision: the spatial-hash broad phase plus the
//! sphere–triangle narrow phase on its candidates, against the primitive count (1k to
//! 100k spheres and as many triangles), to show the growth is linear.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use viscera::geometry::collide::{closest_point_on_triangle, triangle_aabb, SpatialHash};
use viscera_bench::collision_boxes;

fn bench_collision(c: &mut Criterion) {
    let mut g = c.benchmark_group("collision");
    g.sample_size(20);
    for n in [1_000usize, 10_000, 100_000] {
        let (spheres, tris) = collision_boxes(n, 7);
        let tri_boxes: Vec<_> = tris
            .iter()
            .map(|t| triangle_aabb(t[0], t[1], t[2]))
            .collect();
        let mut hash = SpatialHash::new();
        // Warm up: the hash sizes its tables on the first call.
        let _ = hash
            .find_pairs_between(&spheres, &tri_boxes, |_, _| true)
            .len();
        g.throughput(Throughput::Elements(2 * n as u64));
        g.bench_with_input(BenchmarkId::new("broad_and_narrow", n), &n, |b, _| {
            b.iter(|| {
                let pairs = hash.find_pairs_between(&spheres, &tri_boxes, |_, _| true);
                let mut touching = 0usize;
                for &(i, t) in pairs {
                    let p = (spheres[i as usize].min + spheres[i as usize].max) * 0.5;
                    let r = 0.5 * (spheres[i as usize].max.x - spheres[i as usize].min.x);
                    let [a, b2, c2] = tris[t as usize];
                    let (q, _) = closest_point_on_triangle(p, a, b2, c2);
                    touching += usize::from((p - q).length() < r);
                }
                black_box(touching)
            });
        });
    }
    g.finish();
}

criterion_group!(benches, bench_collision);
criterion_main!(benches);
