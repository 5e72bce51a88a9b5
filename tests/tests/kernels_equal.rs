//! The SIMD kernels against their scalar twins: bit-identical results on random
//! inputs (padding lanes, zero-length springs, the three branches of the spring law
//! and unilateral limits included), the colouring's guarantee, and whole scenes
//! stepped with either kernel set.

use glam::Vec3;
use proptest::prelude::*;
use viscera::{Kernels, SolverSettings};
use viscera_simd as k;

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Random packed positions of `n` nodes in a 10 cm box, some pairs coincident.
fn positions(n: usize) -> impl Strategy<Value = Vec<f32>> {
    prop::collection::vec(-0.05f32..0.05, 3 * n)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn elastic_law_lanes_equal_scalar(e in -0.2f32..0.2, k1 in prop_oneof![Just(0.0f32), 0.0f32..1e6],
                                      k2 in prop_oneof![Just(0.0f32), 0.0f32..200.0]) {
        let s = k::elastic_force(e, k1, k2);
        let l = k::kernels::elastic_force_lanes::<f32>(e, k1, k2);
        prop_assert_eq!(s.to_bits(), l.to_bits());
        let v = k::kernels::elastic_force_lanes::<wide::f32x8>(
            wide::f32x8::splat(e), wide::f32x8::splat(k1), wide::f32x8::splat(k2));
        prop_assert_eq!(v.to_array()[5].to_bits(), s.to_bits());
    }

    #[test]
    fn spring_kernels_bit_identical(
        x in positions(12), v in positions(12),
        ends in prop::collection::vec((0u32..12, 0u32..12), 1..40),
        law in prop::collection::vec((0.0f32..0.06, prop_oneof![Just(0.0f32), 1.0f32..1e6],
                                      prop_oneof![Just(0.0f32), 1.0f32..100.0],
                                      prop_oneof![Just(0.0f32), 0.0f32..0.5]), 40),
        dashpot in any::<bool>(),
    ) {
        let m = ends.len();
        let a: Vec<u32> = ends.iter().map(|e| e.0).collect();
        let b: Vec<u32> = ends.iter().map(|e| e.1).collect();
        let rest: Vec<f32> = law[..m].iter().map(|l| l.0).collect();
        let k1: Vec<f32> = law[..m].iter().map(|l| l.1).collect();
        let k2: Vec<f32> = law[..m].iter().map(|l| l.2).collect();
        let b1: Vec<f32> = law[..m].iter().map(|l| l.3).collect();
        let p = k::SpringParams { a: &a, b: &b, rest: &rest, k1: &k1, k2: &k2, b1: &b1 };
        let (mut o1, mut o8) = (vec![0.0; 3 * m], vec![0.0; 3 * m]);
        k::spring_forces_per_spring(&x, &v, &p, dashpot, &mut o1);
        k::spring_forces_per_spring_x8(&x, &v, &p, dashpot, &mut o8);
        prop_assert_eq!(bits(&o1), bits(&o8));
        prop_assert!(o1.iter().all(|f| f.is_finite()));
        // The per-spring force is the documented scalar law on every spring.
        for s in 0..m {
            let f = k::spring_force(&x, &v, &p, s, dashpot);
            for c in 0..3 {
                prop_assert!((f[c] - o1[3 * s + c]).abs() <= 1e-5 * f[c].abs().max(1e-6));
            }
        }
    }

    #[test]
    fn constraint_kernels_bit_identical(
        x in positions(16),
        raw in prop::collection::vec([0u32..16, 0u32..16, 0u32..16, 0u32..16], 1..60),
        params in prop::collection::vec((0.5f32..1.5, prop_oneof![Just(0.0f32), 1e-9f32..1e-6],
                                         prop_oneof![Just(0.0f32), 0.0f32..10.0]), 60),
        w in prop::collection::vec(prop_oneof![Just(0.0f32), 1.0f32..1e4], 16),
        record in any::<bool>(), max_colours in 1usize..10,
    ) {
        let tets: Vec<[u32; 4]> = raw.clone();
        let m = tets.len();
        let col = k::Colouring::greedy(16, m, |e| &tets[e][..], max_colours);
        let tets: Vec<[u32; 4]> = col.order.iter().map(|&e| tets[e as usize]).collect();
        let rest: Vec<f32> = (0..m).map(|t| params[t].0 * 1e-5).collect();
        let alpha: Vec<f32> = (0..m).map(|t| params[t].1).collect();
        let beta: Vec<f32> = (0..m).map(|t| params[t].2).collect();
        let cw: [Vec<f32>; 4] = [0, 1, 2, 3].map(|c| tets.iter().map(|t| w[t[c] as usize]).collect());
        let set = k::TetSet { tets: &tets, rest_6v: &rest, alpha: &alpha, beta: &beta,
                              w: [&cw[0], &cw[1], &cw[2], &cw[3]],
                              colours: &col.colours, serial_from: col.serial_from };
        let xp: Vec<f32> = x.iter().map(|v| v * 0.9).collect();
        let cst = k::SubstepConstants { dt: 1e-3, inv_dt2: 1e6 };
        let run = |simd: bool| {
            let (mut xx, mut imp, mut lam) = (x.clone(), vec![0.0f32; if record { 48 } else { 0 }], vec![0.0f32; m]);
            for _ in 0..3 {
                let mut st = k::ProjectState { x: &mut xx, x_prev: &xp, w: &w, imp: &mut imp };
                if simd { k::project_tets_x8(&mut st, &set, &mut lam, &cst, &mut Vec::new()) }
                else { k::project_tets(&mut st, &set, &mut lam, &cst, &mut Vec::new()) }
            }
            (bits(&xx), bits(&imp), bits(&lam))
        };
        prop_assert_eq!(run(false), run(true));

        // Strain limits on the tets' first edges, rest lengths around the current ones
        // so that both bounds trigger.
        let pairs: Vec<[u32; 2]> = raw.iter().map(|t| [t[0], t[1]]).collect();
        let col = k::Colouring::greedy(16, m, |e| &pairs[e][..], max_colours);
        let a: Vec<u32> = col.order.iter().map(|&e| pairs[e as usize][0]).collect();
        let b: Vec<u32> = col.order.iter().map(|&e| pairs[e as usize][1]).collect();
        let rest: Vec<f32> = (0..m).map(|t| params[t].0 * 0.05).collect();
        let smax = vec![0.1f32; m];
        let smin = vec![0.2f32; m];
        let wa: Vec<f32> = a.iter().map(|&i| w[i as usize]).collect();
        let wb: Vec<f32> = b.iter().map(|&j| w[j as usize]).collect();
        let set = k::StrainSet { a: &a, b: &b, wa: &wa, wb: &wb, rest: &rest, max_stretch: &smax,
                                 max_compression: &smin, alpha: &alpha, beta: &beta,
                                 colours: &col.colours, serial_from: col.serial_from };
        // Three sweeps as in a substep: the first records the blocks' slacks, the
        // others skip by them (or, with `skip` off, record again and skip nothing).
        let run = |simd: bool, skip: bool| {
            let (mut xx, mut imp, mut lam) = (x.clone(), vec![0.0f32; if record { 48 } else { 0 }], vec![0.0f32; m]);
            let mut slack = vec![0.0f32; m];
            let reference = x.clone();
            for sweep in 0..3 {
                let moved = (0..16)
                    .map(|i| (0..3).map(|c| (xx[3 * i + c] - reference[3 * i + c]).powi(2)).sum::<f32>())
                    .fold(0.0f32, f32::max)
                    .sqrt();
                let first = sweep == 0 || !skip;
                let mut sl = k::Slack { reference: &reference, slack: &mut slack, record: first,
                                        moved: if first { 0.0 } else { moved }, eps: 1e-7 };
                let mut st = k::ProjectState { x: &mut xx, x_prev: &xp, w: &w, imp: &mut imp };
                if simd { k::project_strain_limits_x8(&mut st, &set, &mut lam, &cst, &mut Vec::new(), &mut sl) }
                else { k::project_strain_limits(&mut st, &set, &mut lam, &cst, &mut Vec::new(), &mut sl) }
            }
            (bits(&xx), bits(&imp), bits(&lam))
        };
        let reference = run(false, false);
        prop_assert_eq!(&reference, &run(true, false));
        prop_assert_eq!(&reference, &run(false, true));
        prop_assert_eq!(&reference, &run(true, true));
    }

    #[test]
    fn integration_kernels_bit_identical_to_reference(
        v in positions(13), f in positions(13), x in positions(13), xp in positions(13),
        w in prop::collection::vec(prop_oneof![Just(0.0f32), 1.0f32..1e5], 13),
        b0 in prop::collection::vec(0.0f32..0.1, 13), dt in 1e-5f32..0.05,
    ) {
        let g = [0.3, -1.0, -9.81];
        let n3 = 39;
        let (mut keep, mut w3, mut g3) = (vec![0.0; n3], vec![0.0; n3], vec![0.0; n3]);
        k::kernels::node_factors(&w, &b0, g, dt, &mut keep, &mut w3, &mut g3);
        let mut reference = v.clone();
        k::predict_velocities(&mut reference, &w, &b0, &f, g, dt);
        let (mut a, mut b) = (v.clone(), v.clone());
        k::kernels::predict_velocities_lanes(&mut a, &f, &keep, &w3, &g3, dt);
        k::kernels::predict_velocities_x8(&mut b, &f, &keep, &w3, &g3, dt);
        prop_assert_eq!(bits(&reference), bits(&a));
        prop_assert_eq!(bits(&a), bits(&b));

        let (mut xr, mut pr) = (x.clone(), vec![0.0; n3]);
        k::predict_positions(&mut xr, &mut pr, &v, &w, dt);
        let (mut xa, mut pa) = (x.clone(), vec![0.0; n3]);
        let (mut xb, mut pb) = (x.clone(), vec![0.0; n3]);
        k::kernels::predict_positions_lanes(&mut xa, &mut pa, &v, &w3, dt);
        k::kernels::predict_positions_x8(&mut xb, &mut pb, &v, &w3, dt);
        prop_assert_eq!(bits(&xr), bits(&xa));
        prop_assert_eq!(bits(&xa), bits(&xb));
        prop_assert_eq!(bits(&pr), bits(&pb));

        let mut vr = v.clone();
        k::update_velocities(&x, &xp, &f, &w, &mut vr, dt);
        let (mut va, mut vb) = (v.clone(), v.clone());
        k::kernels::update_velocities_lanes(&x, &xp, &f, &w3, &mut va, dt);
        k::kernels::update_velocities_x8(&x, &xp, &f, &w3, &mut vb, dt);
        prop_assert_eq!(bits(&vr), bits(&va));
        prop_assert_eq!(bits(&va), bits(&vb));
    }

    #[test]
    fn colouring_separates_nodes(
        n in 4usize..40,
        raw in prop::collection::vec([0u32..1000, 0u32..1000, 0u32..1000, 0u32..1000], 1..200),
        max_colours in 1usize..70,
    ) {
        let els: Vec<[u32; 4]> = raw.iter().map(|e| e.map(|i| i % n as u32)).collect();
        let c = k::Colouring::greedy(n, els.len(), |e| &els[e][..], max_colours);
        let mut seen = c.order.clone();
        seen.sort_unstable();
        prop_assert_eq!(seen, (0..els.len() as u32).collect::<Vec<_>>());
        prop_assert_eq!(*c.colours.last().unwrap() as usize, els.len());
        for (ci, w) in c.colours.windows(2).enumerate() {
            if ci >= c.serial_from {
                continue;
            }
            let mut used = vec![false; n];
            for &e in &c.order[w[0] as usize..w[1] as usize] {
                let mut mine = els[e as usize].to_vec();
                mine.sort_unstable();
                mine.dedup();
                for i in mine {
                    prop_assert!(!used[i as usize], "colour {} shares node {}", ci, i);
                    used[i as usize] = true;
                }
            }
        }
    }
}

/// A jittered box solid stepped a few frames with either kernel set, compared bit for
/// bit; then a whole cholecystectomy run.
#[test]
fn scenes_bit_identical_for_scalar_and_simd() {
    use viscera::geometry::procedural::box_tets;
    use viscera::{Material, SceneBuilder};
    let run = |kernels: Kernels| {
        let mesh = box_tets(Vec3::ZERO, Vec3::new(0.06, 0.03, 0.03), [6, 3, 3]);
        let mut scene = SceneBuilder::new();
        let m = Material {
            constraint_damping: 0.01,
            ..Material::liver()
        };
        let b = scene.solid("box", &mesh, &m);
        scene.pin_where(b, |p| p.x < 1e-6);
        scene.settings(SolverSettings {
            kernels,
            ..SolverSettings::default()
        });
        let (mut world, _) = scene.build().expect("valid");
        for _ in 0..30 {
            world.step();
        }
        world.positions().to_vec()
    };
    let (a, b) = (run(Kernels::Scalar), run(Kernels::Simd));
    assert!(a.iter().all(|p| p.is_finite()));
    let moved = a.iter().any(|p| p.z < -1e-4);
    assert!(moved, "the beam should sag");
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(
            p.to_array().map(f32::to_bits),
            q.to_array().map(f32::to_bits)
        );
    }

    let run_default = |kernels: Kernels| {
        let mut s = viscera::scenes::DefaultScene::new();
        let mut st = *s.world.settings();
        st.kernels = kernels;
        s.world.set_settings(st).expect("valid");
        for f in 0..120 {
            s.drive((f + 1) as f64 / 60.0);
            s.world.step();
        }
        s.world.positions().to_vec()
    };
    let (a, b) = (run_default(Kernels::Scalar), run_default(Kernels::Simd));
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(
            p.to_array().map(f32::to_bits),
            q.to_array().map(f32::to_bits)
        );
    }
}

/// A box large enough that every parallel path runs (colours of more than
/// `PARALLEL_COLOUR` constraints, more than `PARALLEL_ARRAY` springs and nodes), stepped
/// in a one-thread and a two-thread pool and with either kernel set: all four runs
/// bit-identical.
#[test]
fn bit_identical_for_one_and_two_threads() {
    use viscera::geometry::procedural::box_tets;
    use viscera::{Material, SceneBuilder};
    let run = |threads: usize, kernels: Kernels| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let mesh = box_tets(Vec3::ZERO, Vec3::new(0.3, 0.06, 0.06), [60, 12, 12]);
            let mut scene = SceneBuilder::new();
            let b = scene.solid("bar", &mesh, &Material::liver());
            scene.pin_where(b, |p| p.x < 1e-6);
            scene.settings(SolverSettings {
                kernels,
                substeps: 2,
                iterations: 2,
                ..SolverSettings::default()
            });
            let (mut world, _) = scene.build().expect("valid");
            let sys = world.system();
            assert!(sys.nodes.len() > k::kernels::PARALLEL_ARRAY);
            let widest = sys
                .tet_volumes
                .colours
                .windows(2)
                .map(|w| w[1] - w[0])
                .max()
                .unwrap_or(0) as usize;
            assert!(widest >= k::PARALLEL_COLOUR, "widest colour {widest}");
            for _ in 0..3 {
                world.step();
            }
            world.positions().to_vec()
        })
    };
    let reference = run(1, Kernels::Scalar);
    assert!(reference.iter().all(|p| p.is_finite()));
    for (threads, kernels) in [(2, Kernels::Scalar), (1, Kernels::Simd), (2, Kernels::Simd)] {
        let other = run(threads, kernels);
        for (p, q) in reference.iter().zip(&other) {
            assert_eq!(
                p.to_array().map(f32::to_bits),
                q.to_array().map(f32::to_bits),
                "{threads} threads, {kernels:?}"
            );
        }
    }
}

/// The step's exact shortcuts (skipping strain-limit blocks that cannot be active,
/// broad-phase group culling) change no bit of a cholecystectomy run: grasp, drag and
/// the organs pressed together included.
#[test]
fn shortcuts_are_exact() {
    let run = |on: bool| {
        let mut s = viscera::scenes::DefaultScene::new();
        s.world.set_shortcuts(on);
        for f in 0..240 {
            s.drive((f + 1) as f64 / 60.0);
            s.world.step();
        }
        s.world.positions().to_vec()
    };
    let (a, b) = (run(true), run(false));
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(
            p.to_array().map(f32::to_bits),
            q.to_array().map(f32::to_bits)
        );
    }
}
