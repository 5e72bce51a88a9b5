//! Determinism: every embedded scene, stepped through its script, gives bit-identical
//! positions on one and two threads and on repeated runs (the scalar and SIMD kernels
//! are pinned equal in kernels_equal.rs and islands.rs); a golden hash of the final positions
//! of each scene is pinned, so a change to the numbers any scene computes is seen
//! (a deliberate change of the physics updates these constants in the same commit,
//! saying why). The scenes at their default sizes are too small for the step's
//! parallel passes, so they run on one thread whatever the pool; the cholecystectomy
//! at 6500 nodes has an island of more than 8192 springs
//! (`viscera_simd::kernels::PARALLEL_ARRAY`), past which the kernels and the implicit
//! dashpot solve run their blocks on the pool, and the test checks that it does.

use viscera::scenes::{build_scene, SceneName};

/// Array length from which the kernels and the implicit dashpot solve split their
/// passes into blocks on the rayon pool (`viscera_simd::kernels::PARALLEL_ARRAY`).
fn viscera_simd_parallel_array() -> usize {
    8192
}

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
            let springs = s.world().islands().iter().map(|i| i.springs.len()).max();
            assert!(
                springs >= Some(viscera_simd_parallel_array()),
                "{}: {springs:?} springs in the largest island, too few for the parallel passes",
                name.as_str()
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
    (SceneName::Cholecystectomy, None, 120, 0xfd9f_80ca_9f8e_fce6),
    (SceneName::Liver, None, 60, 0x4a28_3d45_7c6c_71c6),
    (SceneName::Beam, None, 60, 0x90ea_f807_f9e5_8066),
    (
        SceneName::Cholecystectomy,
        Some(6500),
        30,
        0xd9b5_ce6d_4dfd_3d7c,
    ),
];

#[test]
fn scenes_are_bit_identical_across_threads_and_runs() {
    let mut changed = Vec::new();
    for (name, nodes, frames, golden) in GOLDEN {
        let label = match nodes {
            Some(n) => format!("{} at {n} nodes", name.as_str()),
            None => name.as_str().to_string(),
        };
        let one = run(name, nodes, frames, 1);
        let two = run(name, nodes, frames, 2);
        let again = run(name, nodes, frames, 2);
        println!("{label}: {one:#018x} (1 thread), {two:#018x} (2 threads)");
        assert_eq!(one, two, "{label}: 1 vs 2 threads");
        assert_eq!(two, again, "{label}: repeated run");
        if one != golden {
            changed.push(format!("{label}: {one:#018x}, golden {golden:#018x}"));
        }
    }
    assert!(changed.is_empty(), "golden hashes differ: {changed:?}");
}

/// Two livers side by side, apart (two islands of more than
/// [`viscera::PARALLEL_ISLAND`] elements each, so the step runs the islands' work on
/// the pool at once), their tops pinned, under gravity: the final positions' hash
/// after `frames` frames on a pool of `threads`.
fn two_livers(frames: usize, threads: usize) -> u64 {
    use viscera::geometry::procedural::liver;
    use viscera::glam::Vec3;
    use viscera::{Material, SceneBuilder};
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| {
        let mut scene = SceneBuilder::new();
        for (k, name) in ["left", "right"].into_iter().enumerate() {
            let mesh = liver(Vec3::new(0.4 * k as f32, 0.0, 0.0), 1200);
            let top = mesh.positions.iter().map(|p| p.z).fold(f32::MIN, f32::max);
            let body = scene.solid(name, &mesh, &Material::liver());
            scene.pin_where(body, |p| p.z > top - 0.01);
        }
        let (mut world, _) = scene.build().expect("valid");
        let sys = world.system();
        let big = sys
            .islands
            .iter()
            .filter(|i| i.elements() >= viscera::PARALLEL_ISLAND)
            .count();
        assert!(
            big >= 2 && sys.parallel_islands,
            "{big} islands of {} elements or more: the islands would not run in parallel",
            viscera::PARALLEL_ISLAND
        );
        for _ in 0..frames {
            world.step();
        }
        assert_eq!(world.fault_count(), 0);
        hash(world.positions())
    })
}

#[test]
fn islands_stepped_in_parallel_are_bit_identical_across_threads_and_runs() {
    const GOLDEN: u64 = 0x1e9f_c132_bd37_5426;
    let one = two_livers(30, 1);
    let two = two_livers(30, 2);
    let again = two_livers(30, 2);
    println!("two livers: {one:#018x} (1 thread), {two:#018x} (2 threads)");
    assert_eq!(one, two, "1 vs 2 threads");
    assert_eq!(two, again, "repeated run");
    assert_eq!(one, GOLDEN, "golden hash: {one:#018x}");
}
