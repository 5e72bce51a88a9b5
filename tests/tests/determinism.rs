//! Determinism: every embedded scene, stepped through its script, gives bit-identical
//! positions on one and two threads and on repeated runs (the scalar and SIMD kernels
//! are pinned equal in kernels_equal.rs and islands.rs); a golden hash of the final positions
//! of each scene is pinned, so a change to the numbers any scene computes is seen
//! (a deliberate change of the physics updates these constants in the same commit,
//! saying why). The scenes at their default sizes have no island of
//! [`viscera::PARALLEL_ISLAND`] elements, so the step runs them on one thread whatever
//! the pool; the cholecystectomy at 6500 nodes (liver and gallbladder each past it)
//! takes the parallel path, and the test checks that it does.

use viscera::scenes::{build_scene, SceneName};

/// FNV-1a (64-bit) over the bits of every coordinate.
fn hash(p: &[viscera::glam::Vec3]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in p {
        for c in v.to_array() {
            for b in c.to_bits().to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    h
}

fn run(name: SceneName, nodes: Option<usize>, frames: usize, threads: usize) -> u64 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| {
        let mut s = build_scene(name, nodes).expect("scene");
        if nodes.is_some() {
            assert!(
                s.world().system().parallel_islands,
                "{}: {} nodes should take the parallel island path",
                name.as_str(),
                s.world().nodes().len()
            );
        }
        for _ in 0..frames {
            s.advance();
        }
        assert!(s.world().positions().iter().all(|p| p.is_finite()));
        hash(s.world().positions())
    })
}

/// The pinned hashes (after the given frames of each scene's script, at the given
/// node count or the scene's default).
const GOLDEN: [(SceneName, Option<usize>, usize, u64); 4] = [
    (SceneName::Cholecystectomy, None, 120, 0x2cb4_1209_75e9_3d09),
    (SceneName::Liver, None, 60, 0x7567_3242_fea0_a5f1),
    (SceneName::Beam, None, 60, 0x7e21_b66e_4822_c377),
    (SceneName::Cholecystectomy, Some(6500), 30, 0),
];

#[test]
fn scenes_are_bit_identical_across_threads_and_runs() {
    for (name, nodes, frames, golden) in GOLDEN {
        let one = run(name, nodes, frames, 1);
        let two = run(name, nodes, frames, 2);
        let again = run(name, nodes, frames, 2);
        println!(
            "{} ({nodes:?} nodes): {one:#018x} (1 thread), {two:#018x} (2 threads)",
            name.as_str()
        );
        assert_eq!(one, two, "{}: 1 vs 2 threads", name.as_str());
        assert_eq!(two, again, "{}: repeated run", name.as_str());
        assert_eq!(one, golden, "{}: the golden hash", name.as_str());
    }
}
