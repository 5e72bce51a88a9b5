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
        k::per_spring_forces::<f32>(&x, &v, &p, dashpot, &mut o1);
        k::per_spring_forces::<k::f32x8>(&x, &v, &p, dashpot, &mut o8);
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
                if simd { k::project_tets::<k::f32x8>(&mut st, &set, &mut lam, &cst, &mut Vec::new(), 0) }
                else { k::project_tets::<f32>(&mut st, &set, &mut lam, &cst, &mut Vec::new(), 0) }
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
                                 colours: &col.colours, serial_from: col.serial_from, backward: false };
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
                if simd { k::project_strain_limits::<k::f32x8>(&mut st, &set, &mut lam, &cst, &mut Vec::new(), &mut sl, 0) }
                else { k::project_strain_limits::<f32>(&mut st, &set, &mut lam, &cst, &mut Vec::new(), &mut sl, 0) }
            }
            (bits(&xx), bits(&imp), bits(&lam))
        };
        let reference = run(false, false);
        prop_assert_eq!(&reference, &run(true, false));
        prop_assert_eq!(&reference, &run(false, true));
        prop_assert_eq!(&reference, &run(true, true));

        // The spring constraints' symmetric sweep: the bilateral distance projection
        // forward then backward, scalar and eight-lane twins bit for bit.
        let symmetric = |simd: bool| {
            let (mut xx, mut imp, mut lam) = (x.clone(), vec![0.0f32; if record { 48 } else { 0 }], vec![0.0f32; m]);
            let mut slack = vec![0.0f32; m];
            for backward in [false, true] {
                let set = k::StrainSet { backward, ..set };
                let mut sl = k::Slack { reference: &[], slack: &mut slack, record: true, moved: 0.0, eps: 1e-7 };
                let mut st = k::ProjectState { x: &mut xx, x_prev: &xp, w: &w, imp: &mut imp };
                if simd { k::kernels::project_distances::<k::f32x8>(&mut st, &set, &mut lam, &cst, &mut Vec::new(), &mut sl, 0) }
                else { k::kernels::project_distances::<f32>(&mut st, &set, &mut lam, &cst, &mut Vec::new(), &mut sl, 0) }
            }
            (bits(&xx), bits(&imp), bits(&lam))
        };
        prop_assert_eq!(symmetric(false), symmetric(true));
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
        k::predict_velocities_reference(&mut reference, &w, &b0, &f, g, dt);
        let (mut a, mut b) = (v.clone(), v.clone());
        k::kernels::predict_velocities::<f32>(&mut a, &f, &keep, &w3, &g3, dt);
        k::kernels::predict_velocities::<k::f32x8>(&mut b, &f, &keep, &w3, &g3, dt);
        prop_assert_eq!(bits(&reference), bits(&a));
        prop_assert_eq!(bits(&a), bits(&b));

        let (mut xr, mut pr) = (x.clone(), vec![0.0; n3]);
        k::predict_positions_reference(&mut xr, &mut pr, &v, &w, dt);
        let (mut xa, mut pa) = (x.clone(), vec![0.0; n3]);
        let (mut xb, mut pb) = (x.clone(), vec![0.0; n3]);
        k::kernels::predict_positions::<f32>(&mut xa, &mut pa, &v, &w3, dt);
        k::kernels::predict_positions::<k::f32x8>(&mut xb, &mut pb, &v, &w3, dt);
        prop_assert_eq!(bits(&xr), bits(&xa));
        prop_assert_eq!(bits(&xa), bits(&xb));
        prop_assert_eq!(bits(&pr), bits(&pb));

        let mut vr = v.clone();
        k::update_velocities_reference(&x, &xp, &f, &w, &mut vr, dt);
        let (mut va, mut vb) = (v.clone(), v.clone());
        k::kernels::update_velocities::<f32>(&x, &xp, &f, &w3, &mut va, dt);
        k::kernels::update_velocities::<k::f32x8>(&x, &xp, &f, &w3, &mut vb, dt);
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
            assert_eq!(sys.islands.len(), 1);
            let widest = sys.islands[0]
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

/// Random contact pairs over `n` nodes, coloured as the engine colours them.
fn contact_pairs(
    n: u32,
    raw: &[(u32, u32, u32, u32, f32)],
    triangles: bool,
) -> (Vec<u32>, Vec<[u32; 3]>, Vec<f32>, k::Colouring) {
    // Distinct nodes within a pair (as the broad phase guarantees).
    let pairs: Vec<(u32, [u32; 3], f32)> = raw
        .iter()
        .filter_map(|&(p, a, b, c, r)| {
            let (p, a, b, c) = (p % n, a % n, b % n, c % n);
            let other = if triangles { [a, b, c] } else { [a, a, a] };
            let distinct = if triangles {
                p != a && p != b && p != c && a != b && b != c && a != c
            } else {
                p != a
            };
            distinct.then_some((p, other, r))
        })
        .collect();
    let mut col = k::Colouring::default();
    col.colour(
        n as usize,
        pairs.len(),
        |e| {
            let (p, o, _) = pairs[e];
            [p, o[0], o[1], o[2]]
        },
        k::MAX_PAIR_COLOURS,
        k::Within::Element,
    );
    let ord = |e: &u32| pairs[*e as usize];
    let p = col.order.iter().map(|e| ord(e).0).collect();
    let o = col.order.iter().map(|e| ord(e).1).collect();
    let r = col.order.iter().map(|e| ord(e).2).collect();
    (p, o, r, col)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Sphere–sphere and sphere–triangle kernels: the SIMD twin gives the scalar
    /// twin's bits (positions, multipliers, impulses), with and without friction,
    /// with immovable nodes, slivers and coincident points among the inputs.
    #[test]
    fn contact_kernels_bit_identical(
        x in positions(16),
        shift in positions(16),
        raw in prop::collection::vec((0u32..16, 0u32..16, 0u32..16, 0u32..16, 0.0f32..0.05), 1..60),
        pinned in prop::collection::vec(any::<bool>(), 16),
        triangles in any::<bool>(),
        friction in any::<bool>(),
        record in any::<bool>(),
        alpha in prop_oneof![Just(0.0f32), 1e-6f32..1e-2],
    ) {
        let (p, o, r, col) = contact_pairs(16, &raw, triangles);
        let set = k::ContactSet { p: &p, other: &o, reach: &r, colours: &col.colours, serial_from: col.serial_from };
        let w: Vec<f32> = pinned.iter().map(|&f| if f { 0.0 } else { 2.0 }).collect();
        // The substep started from x − shift / 10.
        let xp: Vec<f32> = x.iter().zip(&shift).map(|(a, s)| a - 0.1 * s).collect();
        let kc = k::ContactConstants {
            alpha_tilde: alpha * 3600.0,
            friction,
            static_friction: 0.4,
            dynamic_friction: 0.3,
        };
        let run = |simd: bool| {
            let mut xs = x.clone();
            let mut imp = if record { vec![0.0; 48] } else { Vec::new() };
            let mut lam = vec![0.0; p.len()];
            for _ in 0..3 {
                let mut st = k::ProjectState { x: &mut xs, x_prev: &xp, w: &w, imp: &mut imp };
                match (triangles, simd) {
                    (true, false) => k::contacts::project_sphere_triangles::<f32>(&mut st, &set, &mut lam, &kc),
                    (true, true) => k::contacts::project_sphere_triangles::<k::f32x8>(&mut st, &set, &mut lam, &kc),
                    (false, false) => k::contacts::project_sphere_pairs::<f32>(&mut st, &set, &mut lam, &kc),
                    (false, true) => k::contacts::project_sphere_pairs::<k::f32x8>(&mut st, &set, &mut lam, &kc),
                }
            }
            (xs, imp, lam)
        };
        let (a, b) = (run(false), run(true));
        prop_assert_eq!(bits(&a.0), bits(&b.0));
        prop_assert_eq!(bits(&a.1), bits(&b.1));
        prop_assert_eq!(bits(&a.2), bits(&b.2));
        prop_assert!(a.0.iter().all(|v| v.is_finite()));
        prop_assert!(a.2.iter().all(|&l| l >= 0.0 && l.is_finite()));
        // Immovable nodes stay put.
        for (i, &pin) in pinned.iter().enumerate() {
            if pin {
                prop_assert_eq!(&a.0[3 * i..3 * i + 3], &x[3 * i..3 * i + 3]);
            }
        }
    }

    /// The lane kernels' closest point of a triangle is the exact search's
    /// (`closest_point_on_triangle`, in f64) to f32 rounding, slivers included.
    #[test]
    fn lane_closest_point_matches_the_exact_search(
        p in prop::array::uniform3(-1.0f32..1.0),
        a in prop::array::uniform3(-1.0f32..1.0),
        b in prop::array::uniform3(-1.0f32..1.0),
        c in prop_oneof![prop::array::uniform3(-1.0f32..1.0), Just([0.3f32, 0.2, -0.1])],
        t in 0.0f32..1.0,
        sliver in any::<bool>(),
    ) {
        // A sliver: c on the segment ab.
        let c = if sliver { [0, 1, 2].map(|i| a[i] + t * (b[i] - a[i])) } else { c };
        let w = k::contacts::closest_weights_scalar(p, a, b, c);
        prop_assert!(w.iter().all(|&x| (-1e-6..=1.0 + 1e-6).contains(&x)), "{:?}", w);
        prop_assert!((w[0] + w[1] + w[2] - 1.0).abs() < 1e-5);
        let v = |q: [f32; 3]| Vec3::from_array(q);
        let q = v(a) * w[0] + v(b) * w[1] + v(c) * w[2];
        let (exact, _) = viscera::geometry::collide::closest_point_on_triangle(v(p), v(a), v(b), v(c));
        let (dq, de) = ((v(p) - q).length(), (v(p) - exact).length());
        prop_assert!(dq <= de + 2e-5, "lane point {q} at {dq}, exact {exact} at {de}");
    }
}

/// A sphere that passes through a triangle's face within one substep is pushed back
/// to the side it came from (a distance test alone would push it on through).
#[test]
fn a_sphere_through_a_face_is_pushed_back() {
    // Triangle in z = 0 (normal +z); the sphere started 1 mm above, is now 3 mm below.
    let start = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.2, 0.2, 0.001];
    let mut x = start;
    x[11] = -0.003;
    let w = [0.0, 0.0, 0.0, 1.0];
    let set = k::ContactSet {
        p: &[3],
        other: &[[0, 1, 2]],
        reach: &[0.002],
        colours: &[0, 1],
        serial_from: 1,
    };
    let kc = k::ContactConstants {
        alpha_tilde: 0.0,
        friction: false,
        static_friction: 0.0,
        dynamic_friction: 0.0,
    };
    for simd in [false, true] {
        let mut xs = x;
        let mut lam = [0.0];
        let mut st = k::ProjectState {
            x: &mut xs,
            x_prev: &start,
            w: &w,
            imp: &mut [],
        };
        if simd {
            k::contacts::project_sphere_triangles::<k::f32x8>(&mut st, &set, &mut lam, &kc);
        } else {
            k::contacts::project_sphere_triangles::<f32>(&mut st, &set, &mut lam, &kc);
        }
        assert!(
            (xs[11] - 0.002).abs() < 1e-7,
            "back on its side at the contact distance: z = {}",
            xs[11]
        );
    }
}
