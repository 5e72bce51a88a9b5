//! The two spring modes (docs/model.md, "Spring modes"): springs as explicit forces
//! (the method's) and springs as compliant distance constraints inside the projection
//! (`SpringMode::Constraint`), each against an independent reference: the law's
//! static extension under a constant force, the energy of a damped free oscillation,
//! the static sag of a hanging chain, the explicit mode at the same settings, bit
//! identity across kernels and threads, and the default scene in the other mode.

use viscera::geometry::procedural::box_tets;
use viscera::glam::Vec3;
use viscera::{Kernels, Material, NodeId, SceneBuilder, SolverSettings, SpringMode, World};

const L0: f32 = 0.05; // m

fn spring_material(k1: f32, k2: f32, b1: f32, b0: f32) -> Material {
    Material {
        k1,
        k2,
        b1,
        b0,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    }
}

/// One spring along x: node 0 pinned at the origin, node 1 of mass `m` free, no
/// gravity.
fn single(mode: SpringMode, material: &Material, m: f32, substeps: u32) -> World {
    let positions = [Vec3::ZERO, Vec3::new(L0, 0.0, 0.0)];
    let mut scene = SceneBuilder::new();
    let b = scene.custom("spring", &positions, &[1.0, m], &[[0, 1]], material);
    scene.pin(b, &[0]);
    scene.settings(SolverSettings {
        frame_dt: 1.0 / 60.0,
        substeps,
        iterations: 4,
        gravity: Vec3::ZERO,
        spring_mode: mode,
        ..SolverSettings::default()
    });
    scene.build().expect("valid").0
}

/// The law's static extension under a force `f` (f64, written out again): the cubic
/// `(f / k1)^(1/3)` below `e*`, the line `e* + (f − k1 e*³) / k2` beyond, `f / k2` for
/// a linear spring.
fn static_extension(k1: f64, k2: f64, f: f64) -> f64 {
    if k1 == 0.0 {
        return f / k2;
    }
    let es = (k2 / (3.0 * k1)).sqrt();
    if f <= k1 * es.powi(3) {
        (f / k1).cbrt()
    } else {
        es + (f - k1 * es.powi(3)) / k2
    }
}

#[test]
fn explicit_is_the_default() {
    assert_eq!(SolverSettings::default().spring_mode, SpringMode::Explicit);
    let s = SolverSettings {
        spring_mode: SpringMode::Constraint,
        ..SolverSettings::default()
    };
    assert!(s.validate().is_ok());
    assert_ne!(s, SolverSettings::default());
}

/// A constant force F on the free node: both modes settle at the law's extension
/// within 1e-4, for a linear spring, a cubic one below `e*` and a cubic one pulled
/// into its linear branch. (The node weighs 2 g and a substep is 4.2 ms: where a
/// substep is much shorter than the spring's period, `k_s Δt² / m ≪ 1`, the constraint
/// mode's static balance stalls in f32 sooner, see docs/model.md.)
#[test]
fn single_spring_settles_at_the_laws_extension() {
    let (k1_cubic, k2) = (2.0e5_f32, 10.0_f32);
    let es = (k2 / (3.0 * k1_cubic)).sqrt();
    let cases = [
        ("linear", 0.0, 0.05),
        ("cubic below e*", k1_cubic, k1_cubic * (0.75 * es).powi(3)),
        ("cubic, linear branch", k1_cubic, 0.0728),
    ];
    for mode in [SpringMode::Explicit, SpringMode::Constraint] {
        for (what, k1, f) in cases {
            let mut w = single(mode, &spring_material(k1, k2, 0.2, 0.01), 0.002, 4);
            let node = w.bodies()[0].node(1).expect("node 1");
            w.set_external_force(node, Vec3::new(f, 0.0, 0.0))
                .expect("finite");
            for _ in 0..1200 {
                w.step();
            }
            let want = static_extension(f64::from(k1), f64::from(k2), f64::from(f));
            let got = f64::from(w.positions()[1].x) - f64::from(L0);
            let rel = (got - want) / want;
            println!("{mode:?}, {what}: F = {f:.4e} N, e = {got:.7e} m, law {want:.7e} m, rel {rel:+.2e}");
            match what {
                "cubic below e*" => assert!(want < f64::from(es), "set-up: below e*"),
                "cubic, linear branch" => assert!(want > 2.0 * f64::from(es), "set-up: past e*"),
                _ => {}
            }
            assert!(rel.abs() < 1e-4, "{mode:?}, {what}: {got} vs {want}");
            // The pinned node holds the spring: its reaction is −F (the spring force
            // comes from the explicit force or from the constraint's impulses).
            let r = w.reaction_force(&[NodeId(0)]);
            assert!(
                (r.x + f).abs() < 1e-3 * f && r.y.abs() < 1e-6 && r.z.abs() < 1e-6,
                "{mode:?}, {what}: reaction {r:?} vs {}",
                -f
            );
        }
    }
}

/// `½ m v² + ∫ f_el`: the free node's energy (J, f64).
fn spring_energy(w: &World, m: f64, k1: f64, k2: f64) -> f64 {
    let v = f64::from(w.nodes().velocities[1].length());
    let e = f64::from((w.positions()[1] - w.positions()[0]).length() - L0);
    let potential = if k1 == 0.0 {
        0.5 * k2 * e * e
    } else {
        let es = (k2 / (3.0 * k1)).sqrt();
        let a = e.abs();
        if a <= es {
            0.25 * k1 * a.powi(4)
        } else {
            0.25 * k1 * es.powi(4) + k1 * es.powi(3) * (a - es) + 0.5 * k2 * (a - es).powi(2)
        }
    };
    0.5 * m * v * v + potential
}

/// Backward Euler on `m ẍ = −k x − b1 ẋ` (f64), the scheme a linear spring constraint
/// with damping `β = b1` amounts to on one node: per substep of length `h`,
/// `(m/h² + k + b1/h) x' = (m/h²)(x + h v) + (b1/h) x`, `v' = (x' − x) / h`. Returns
/// the extension at the end of every frame of `substeps` substeps.
fn backward_euler(
    m: f64,
    k: f64,
    b1: f64,
    x0: f64,
    h: f64,
    substeps: usize,
    frames: usize,
) -> Vec<f64> {
    let (mut x, mut v) = (x0, 0.0);
    let mut out = Vec::with_capacity(frames);
    for _ in 0..frames {
        for _ in 0..substeps {
            let xn = ((m / (h * h)) * (x + h * v) + (b1 / h) * x) / (m / (h * h) + k + b1 / h);
            v = (xn - x) / h;
            x = xn;
        }
        out.push(x);
    }
    out
}

/// A lightly damped spring released from 1 cm: in constraint mode it swings, never
/// gains energy from one frame to the next, and comes to rest at its rest length. The
/// linear one follows backward Euler with the dashpot `b1` (so `β = b1` is the dashpot
/// `b1 ė`) to f32 rounding.
#[test]
fn damped_free_oscillation_never_gains_energy() {
    let (m, k2, b1) = (0.01_f64, 10.0_f64, 0.005_f64);
    for k1 in [0.0, 2.0e5] {
        let material = spring_material(k1 as f32, k2 as f32, b1 as f32, 0.0);
        let mut w = single(SpringMode::Constraint, &material, m as f32, 8);
        let x0 = [Vec3::ZERO, Vec3::new(L0 + 0.01, 0.0, 0.0)];
        w.set_positions(&x0).expect("two nodes");
        let e0 = spring_energy(&w, m, k1, k2);
        let (mut prev, mut worst_gain, mut swung) = (e0, 0.0_f64, false);
        let mut half_life = None;
        let h = f64::from(w.settings().substep_dt());
        let reference = backward_euler(m, k2, b1, 0.01, h, 8, 1800);
        let mut worst_ref = 0.0_f64;
        for frame in 1..=1800 {
            w.step();
            let x = f64::from(w.positions()[1].x) - f64::from(L0);
            worst_ref = worst_ref.max((x - reference[frame - 1]).abs());
            let e = spring_energy(&w, m, k1, k2);
            worst_gain = worst_gain.max((e - prev) / e0);
            prev = e;
            swung |= w.positions()[1].x < L0 - 0.002;
            if half_life.is_none() && e < 0.5 * e0 {
                half_life = Some(frame);
            }
        }
        let ext = w.positions()[1].x - L0;
        println!(
            "k1 = {k1}: energy {:.3e} of the start after 30 s, half gone by frame {half_life:?} \
             (the dashpot alone: frame {:.0}), largest frame-to-frame gain {worst_gain:.2e} of \
             the start, final extension {ext:.2e} m, largest distance from backward Euler \
             {worst_ref:.2e} m",
            prev / e0,
            60.0 * std::f64::consts::LN_2 * m / b1
        );
        if k1 == 0.0 {
            assert!(
                worst_ref < 2e-6,
                "linear: backward Euler to rounding: {worst_ref}"
            );
        }
        assert!(swung, "k1 = {k1}: it oscillates through rest");
        assert!(
            worst_gain <= 1e-6,
            "k1 = {k1}: energy grew by {worst_gain:.3e} of the start in a frame"
        );
        assert!(
            prev < 1e-3 * e0,
            "k1 = {k1}: it comes to rest: {}",
            prev / e0
        );
        assert!(w.positions().iter().all(|p| p.is_finite()));
        // At rest: the linear spring exactly at its rest length; the cubic one, whose
        // force vanishes to third order, within 1 mm.
        let tol = if k1 == 0.0 { 1e-5 } else { 1e-3 };
        assert!(ext.abs() < tol, "k1 = {k1}: settles at rest: {ext}");
    }
}

/// A chain of ten 1 g nodes hanging from a pinned top node on linear springs.
fn chain(mode: SpringMode, k2: f32, substeps: u32, iterations: u32) -> World {
    chain_law(mode, 0.0, k2, substeps, iterations)
}

/// The chain with the law `(k1, k2)`.
fn chain_law(mode: SpringMode, k1: f32, k2: f32, substeps: u32, iterations: u32) -> World {
    let n = 10;
    let positions: Vec<Vec3> = (0..n)
        .map(|i| Vec3::new(0.0, 0.0, -0.01 * i as f32))
        .collect();
    let edges: Vec<[u32; 2]> = (0..n as u32 - 1).map(|i| [i, i + 1]).collect();
    let mut scene = SceneBuilder::new();
    let b = scene.custom(
        "chain",
        &positions,
        &vec![0.001; n],
        &edges,
        &spring_material(k1, k2, 0.05, 0.001),
    );
    scene.pin(b, &[0]);
    scene.settings(SolverSettings {
        frame_dt: 1.0 / 60.0,
        substeps,
        iterations,
        spring_mode: mode,
        // The explicit scheme at the substep asked for: no adaptive substepping.
        max_substeps: 1,
        ..SolverSettings::default()
    });
    scene.build().expect("valid").0
}

/// Static sag of the chain's bottom node (m): spring `i` (from the top) carries the
/// `10 − i` nodes below it.
fn chain_sag(k2: f64) -> f64 {
    (1..10).map(|i| f64::from(10 - i) * 0.001 * 9.81 / k2).sum()
}

/// A chain on pure cubic springs (`k1 = 2e7 N/m³`, `k2 = 0`) at a substep past the
/// explicit bound at its hanging state: the explicit mode jitters or blows up, the
/// constraint mode (the law linearised at each substep's start) settles at the static
/// sag `Σ (T_i / k1)^(1/3)`.
#[test]
fn cubic_chain_in_constraint_mode_settles_at_the_laws_sag() {
    let (k1, substeps) = (2.0e7_f32, 2);
    let want: f64 = (1..10)
        .map(|i| (f64::from(10 - i) * 0.001 * 9.81 / f64::from(k1)).cbrt())
        .sum();
    // The explicit bound at the hanging state: the top spring's slope 3 k1 e².
    let e_top = (9.0 * 0.001 * 9.81 / f64::from(k1)).cbrt();
    let slope = 3.0 * f64::from(k1) * e_top * e_top;
    let dt = 1.0 / (60.0 * f64::from(substeps));
    let ratio = dt * dt * slope * 2000.0 / 4.0;
    println!("top spring slope {slope:.1} N/m, explicit ratio at the hanging state {ratio:.1}");
    assert!(ratio > 4.0, "set-up: past the explicit bound ({ratio})");
    let mut explicit = chain_law(SpringMode::Explicit, k1, 0.0, substeps, 400);
    let mut w = chain_law(SpringMode::Constraint, k1, 0.0, substeps, 400);
    let (mut ze, mut z) = (Vec::new(), Vec::new());
    for _ in 0..600 {
        explicit.step();
        w.step();
        ze.push(explicit.positions()[9].z);
        z.push(w.positions()[9].z);
    }
    let drift = |z: &[f32]| {
        z[540..]
            .iter()
            .map(|v| (v - z[599]).abs())
            .fold(0.0, f32::max)
    };
    let sag = -0.09 - f64::from(z[599]);
    let explicit_faults = explicit.fault_count();
    println!("explicit: {explicit_faults} faults contained");
    println!(
        "explicit: last-second drift {:.2e} m (finite: {}); constraint: drift {:.2e} m, \
         kinetic energy {:.2e} J, sag {:.4} mm (static {:.4} mm, {:+.2}%)",
        drift(&ze),
        ze.iter().all(|v| v.is_finite()),
        drift(&z),
        w.kinetic_energy(),
        1e3 * sag,
        1e3 * want,
        100.0 * (sag / want - 1.0)
    );
    // Past its bound the explicit mode runs away; the step's fault check contains it
    // (the chain is held at a restored state, reported as faults) rather than letting
    // it go non-finite.
    assert!(
        !ze.iter().all(|v| v.is_finite()) || drift(&ze) > 1e-5 || explicit_faults > 0,
        "explicit mode past its bound does not settle"
    );
    assert!(
        drift(&z) < 1e-7,
        "constraint mode settles: drift {}",
        drift(&z)
    );
    assert!(
        (sag / want - 1.0).abs() < 0.01,
        "at the law's static sag: {sag} vs {want}"
    );
}

/// Stiff springs at a substep five times past the explicit bound: the explicit mode
/// blows up, the constraint mode stays finite and settles (with converged sweeps,
/// at the chain's static sag).
#[test]
fn constraint_mode_is_stable_past_the_explicit_bound() {
    let k2 = 360.0;
    let substeps = 2;
    let mut explicit = chain(SpringMode::Explicit, k2, substeps, 4);
    let ratio = explicit.stability().elastic_worst;
    let dt_ratio = ratio.sqrt();
    println!(
        "substep {:.2} ms: explicit ratio {ratio:.2} (the substep is {dt_ratio:.2}x the bound's)",
        1e3 * explicit.settings().substep_dt()
    );
    assert!(
        dt_ratio >= 5.0 - 1e-3,
        "set-up: 5x past the bound: {dt_ratio}"
    );
    let mut blew_up_at = None;
    for frame in 1..=300 {
        explicit.step();
        let finite = explicit.positions().iter().all(|p| p.is_finite());
        let runaway = !finite || explicit.kinetic_energy() > 1.0 || !explicit.faults().is_empty();
        if blew_up_at.is_none() && runaway {
            blew_up_at = Some(frame);
        }
    }
    println!(
        "explicit: non-finite, kinetic energy above 1 J or a contained fault from frame \
         {blew_up_at:?}"
    );
    assert!(
        blew_up_at.is_some(),
        "explicit mode past its bound diverges"
    );

    // With adaptive substepping the explicit mode splits the frames itself and holds,
    // settling at the chain's static sag.
    let mut adaptive = chain(SpringMode::Explicit, k2, substeps, 4);
    adaptive
        .set_settings(SolverSettings {
            max_substeps: viscera::DEFAULT_MAX_SUBSTEPS,
            ..*adaptive.settings()
        })
        .expect("valid settings");
    let top = adaptive.positions()[9].z;
    for frame in 1..=300 {
        adaptive.step();
        assert!(
            adaptive.faults().is_empty() && adaptive.kinetic_energy() < 1.0,
            "frame {frame}: adaptive explicit mode ran away"
        );
    }
    let sag = f64::from(top - adaptive.positions()[9].z);
    let want = chain_sag(f64::from(k2));
    println!(
        "adaptive explicit: {} substeps per frame, sag {:.4} mm against {:.4} mm",
        adaptive.last_substeps(),
        1e3 * sag,
        1e3 * want
    );
    assert!(adaptive.last_substeps() > substeps);
    assert!(
        (sag / want - 1.0).abs() < 0.01,
        "at the static sag: {sag} vs {want}"
    );

    for iterations in [4, 400] {
        let mut w = chain(SpringMode::Constraint, k2, substeps, iterations);
        let mut z = Vec::new();
        for _ in 0..600 {
            w.step();
            z.push(w.positions()[9].z);
        }
        assert!(w.positions().iter().all(|p| p.is_finite()));
        let ke = w.kinetic_energy();
        // Settled: the bottom node still over the last second.
        let drift = z[540..]
            .iter()
            .map(|v| (v - z[599]).abs())
            .fold(0.0, f32::max);
        let sag = -0.09 - f64::from(z[599]);
        let want = chain_sag(f64::from(k2));
        println!(
            "constraint, {iterations} iterations: kinetic energy {ke:.2e} J, drift {drift:.1e} m, \
             sag {:.4} mm (static {:.4} mm, {:+.1}%)",
            1e3 * sag,
            1e3 * want,
            100.0 * (sag / want - 1.0)
        );
        assert!(ke < 1e-12, "settled: kinetic energy {ke}");
        assert!(drift < 1e-7, "settled: drift {drift}");
        if iterations >= 400 {
            assert!(
                (sag / want - 1.0).abs() < 0.01,
                "converged sweeps give the static sag: {sag} vs {want}"
            );
        }
        // The support carries the chain's weight, its own node's included (the
        // springs' share from the constraints' impulses).
        let r = w.reaction_force(&[NodeId(0)]);
        let weight = 10.0 * 0.001 * 9.81;
        assert!(
            (r.z - weight).abs() < 1e-3 * weight,
            "reaction {r:?} vs weight {weight}"
        );
    }
}

/// Two jittered liver boxes with Maxwell branches, strain limits, tet volumes and
/// constraint damping, about 2,100 nodes in two islands.
fn two_boxes(kernels: Kernels) -> World {
    let material = Material {
        constraint_damping: 0.01,
        maxwell_stiffness: 5.0,
        maxwell_viscosity: 0.5,
        ..Material::liver()
    };
    let mut scene = SceneBuilder::new();
    for (k, y) in [0.0_f32, 0.1].into_iter().enumerate() {
        let mesh = box_tets(
            Vec3::new(0.0, y, 0.0),
            Vec3::new(0.06, 0.04, 0.04),
            [12, 8, 8],
        );
        let b = scene.solid(&format!("box{k}"), &mesh, &material);
        scene.pin_where(b, |p| p.x < 1e-6);
    }
    scene.settings(SolverSettings {
        kernels,
        spring_mode: SpringMode::Constraint,
        ..SolverSettings::default()
    });
    let (mut w, _) = scene.build().expect("valid");
    let x: Vec<Vec3> = w
        .positions()
        .iter()
        .enumerate()
        .map(|(i, p)| *p + Vec3::new((i % 7) as f32 - 3.0, (i % 5) as f32 - 2.0, 0.0) * 2e-4)
        .collect();
    w.set_positions(&x).expect("same length");
    w
}

fn assert_same_bits(a: &[Vec3], b: &[Vec3], what: &str) {
    assert_eq!(a.len(), b.len());
    for (i, (p, q)) in a.iter().zip(b).enumerate() {
        assert_eq!(
            p.to_array().map(f32::to_bits),
            q.to_array().map(f32::to_bits),
            "{what}: node {i}"
        );
    }
}

/// Constraint mode with either kernel set, and in pools of one and two threads: the
/// same bits.
#[test]
fn constraint_mode_bit_identical_across_kernels_and_threads() {
    let run = |threads: usize, kernels: Kernels| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let mut w = two_boxes(kernels);
            let sys = w.system();
            assert_eq!(sys.islands.len(), 2);
            assert!(sys.parallel_islands, "the islands run side by side");
            for _ in 0..30 {
                w.step();
            }
            let n = w.nodes().len();
            let sys = w.system();
            assert!(sys
                .islands
                .iter()
                .all(|i| i.spring_constraints.len() == i.springs.len()));
            (n, w.positions().to_vec(), w.nodes().velocities.clone())
        })
    };
    let (n, x, v) = run(1, Kernels::Scalar);
    println!("{n} nodes");
    assert!((1900..=2300).contains(&n), "about 2k nodes: {n}");
    assert!(x.iter().all(|p| p.is_finite()));
    assert!(x.iter().any(|p| p.z < -1e-4), "the boxes sag");
    for (threads, kernels) in [(1, Kernels::Simd), (2, Kernels::Scalar), (2, Kernels::Simd)] {
        let (_, y, u) = run(threads, kernels);
        let what = format!("{threads} threads, {kernels:?}");
        assert_same_bits(&x, &y, &what);
        assert_same_bits(&v, &u, &what);
    }
}

/// A bar large enough that the spring constraints' long paths run (a colour of more
/// than `PARALLEL_COLOUR` constraints computed block-parallel, more than
/// `PARALLEL_ARRAY` compliances updated in parallel blocks): one and two threads,
/// either kernel set, the same bits.
#[test]
fn constraint_mode_parallel_paths_bit_identical() {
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
                spring_mode: SpringMode::Constraint,
                ..SolverSettings::default()
            });
            let (mut w, _) = scene.build().expect("valid");
            for _ in 0..3 {
                w.step();
            }
            let sc = &w.system().islands[0].spring_constraints;
            assert!(sc.len() >= viscera_simd::kernels::PARALLEL_ARRAY);
            let widest = sc
                .limits
                .colours
                .windows(2)
                .map(|c| c[1] - c[0])
                .max()
                .unwrap_or(0) as usize;
            assert!(
                widest >= viscera_simd::PARALLEL_COLOUR,
                "widest colour {widest}"
            );
            w.positions().to_vec()
        })
    };
    let reference = run(1, Kernels::Scalar);
    assert!(reference.iter().all(|p| p.is_finite()));
    for (threads, kernels) in [(2, Kernels::Scalar), (2, Kernels::Simd)] {
        assert_same_bits(
            &reference,
            &run(threads, kernels),
            &format!("{threads} threads, {kernels:?}"),
        );
    }
}

/// The cholecystectomy for 300 frames (rest, drag, clamp) in both modes: constraint
/// mode stays finite and close to where the explicit mode puts every node.
#[test]
fn default_scene_in_constraint_mode_stays_near_explicit() {
    let run = |mode: SpringMode| {
        let mut s = viscera::scenes::DefaultScene::new();
        let mut st = *s.world.settings();
        st.spring_mode = mode;
        s.world.set_settings(st).expect("valid");
        let mut worst_volume = 0.0_f64;
        let mut track = Vec::new();
        for f in 0..300 {
            s.drive((f + 1) as f64 / 60.0);
            s.world.step();
            for b in 0..2 {
                worst_volume = worst_volume.max((s.world.volume_ratio(b) - 1.0).abs());
            }
            if (f + 1) % 60 == 0 {
                track.push(s.world.positions().to_vec());
            }
        }
        (track, worst_volume)
    };
    let (explicit, vol_e) = run(SpringMode::Explicit);
    let (constraint, vol_c) = run(SpringMode::Constraint);
    let last = constraint.last().expect("frames");
    assert!(last.iter().all(|p| p.is_finite()));
    let mut worst = 0.0_f32;
    for (k, (a, b)) in explicit.iter().zip(&constraint).enumerate() {
        let (mut max, mut sum) = (0.0_f32, 0.0_f64);
        for (p, q) in a.iter().zip(b) {
            let d = (*p - *q).length();
            max = max.max(d);
            sum += f64::from(d);
        }
        println!(
            "frame {}: largest node distance {:.2} mm, mean {:.3} mm",
            60 * (k + 1),
            1e3 * max,
            1e3 * sum / a.len() as f64
        );
        worst = worst.max(max);
    }
    println!(
        "max volume error: explicit {:.3}%, constraint {:.3}%",
        100.0 * vol_e,
        100.0 * vol_c
    );
    assert!(worst < 0.01, "within a cm of explicit: {worst} m");
    assert!(vol_c < 0.03, "volumes within 3%: {vol_c}");
}

/// A spring held at a fixed extension between a pinned and a kinematic node, with a
/// Maxwell branch: in constraint mode its elastic part comes from the constraint's
/// impulses and the branch stays an explicit force, and the held node's reaction is
/// still the standard linear solid's `k e0 + k_m e0 exp(−t/τ)`.
#[test]
fn held_spring_with_maxwell_branch_in_constraint_mode() {
    let (k, km, eta) = (20.0_f32, 30.0_f32, 3.0_f32); // τ = 0.1 s
    let tau = f64::from(eta / km);
    let e0 = 0.01_f32;
    let material = Material {
        maxwell_stiffness: km,
        maxwell_viscosity: eta,
        ..spring_material(0.0, k, 0.0, 0.01)
    };
    let rest = [Vec3::ZERO, Vec3::new(L0, 0.0, 0.0)];
    let mut scene = SceneBuilder::new();
    let b = scene.custom("sls", &rest, &[0.01, 0.01], &[[0, 1]], &material);
    scene.pin(b, &[0]);
    scene.kinematic(b, &[1]);
    scene.settings(SolverSettings {
        frame_dt: 0.01,
        substeps: 50,
        iterations: 1,
        gravity: Vec3::ZERO,
        spring_mode: SpringMode::Constraint,
        ..SolverSettings::default()
    });
    let (mut world, _) = scene.build().expect("valid");
    let held = Vec3::new(L0 + e0, 0.0, 0.0);
    world.set_positions(&[Vec3::ZERO, held]).expect("two nodes");
    world
        .set_kinematic_target(NodeId(1), held)
        .expect("kinematic");
    let mut worst = 0.0_f64;
    for _ in 0..50 {
        world.step();
        let t = world.time();
        let f = f64::from(world.reaction_force(&[NodeId(1)]).x);
        let want = f64::from(k * e0) + f64::from(km * e0) * (-t / tau).exp();
        worst = worst.max((f - want).abs() / f64::from((k + km) * e0));
    }
    println!(
        "max relative error {:.4}% of the initial force",
        100.0 * worst
    );
    assert!(
        worst < 0.01,
        "relaxation curve off by {:.3}%",
        100.0 * worst
    );
}

/// A spring with a dashpot and no elastic law (`k1 = k2 = 0`): its constraint carries
/// the dashpot alone, so a constant force drives the free node at `F / b1`.
#[test]
fn dashpot_only_spring_in_constraint_mode() {
    let (b1, f) = (0.05_f32, 0.01_f32);
    let mut w = single(
        SpringMode::Constraint,
        &spring_material(0.0, 0.0, b1, 0.0),
        0.002,
        8,
    );
    let node = w.bodies()[0].node(1).expect("node 1");
    w.set_external_force(node, Vec3::new(f, 0.0, 0.0))
        .expect("finite");
    for _ in 0..30 {
        w.step();
    }
    let v = w.nodes().velocities[1];
    let want = f / b1;
    println!("drift speed {:.6} m/s, F / b1 = {want} m/s", v.x);
    assert!(w.positions().iter().all(|p| p.is_finite()));
    assert!((v.x - want).abs() < 1e-3 * want, "{v:?} vs {want}");
}

/// A spring whose law is next to nothing (a subnormal `k2`, found by the fuzzer: its
/// tangent's compliance overflowed `α̃` and the update became `∞ / ∞`) pulls on
/// nothing: the node under a constant force moves as a free mass, `F t² / (2 m)`.
#[test]
fn subnormal_spring_in_constraint_mode_is_a_free_mass() {
    let (f, m) = (0.01_f32, 0.002_f32);
    let mut w = single(
        SpringMode::Constraint,
        &spring_material(0.0, 2.2e-38, 0.0, 0.0),
        m,
        8,
    );
    let node = w.bodies()[0].node(1).expect("node 1");
    w.set_external_force(node, Vec3::new(f, 0.0, 0.0))
        .expect("finite");
    let frames = 30;
    for _ in 0..frames {
        w.step();
    }
    assert!(w.positions().iter().all(|p| p.is_finite()));
    let t = f64::from(frames) / 60.0;
    let want = f64::from(f) * t * t / (2.0 * f64::from(m));
    let got = f64::from(w.positions()[1].x - L0);
    println!("moved {got:.6} m, F t² / 2m = {want:.6} m");
    assert!((got - want).abs() < 0.01 * want, "{got} vs {want}");
}

/// The energy check reads a spring constraint's energy from the force it exerted,
/// not from its stretch. At one to three sweeps the stiff chain hangs far
/// lower than its static sag (8 to 23 times; the sweeps do not carry the load up), so its
/// stretch, counted as `C²/2α`, is far more energy than gravity gave it: counted that
/// way the check rolled the chain back in 598 of its 600 frames and it never moved.
/// Counted as the smaller of that and `α F²/2` with `F = λ/Δt²`, no frame faults and
/// the chain settles.
#[test]
fn the_energy_check_lets_an_unconverged_chain_settle() {
    for iterations in [1, 2, 3] {
        let mut w = chain(SpringMode::Constraint, 360.0, 2, iterations);
        for _ in 0..600 {
            w.step();
        }
        let ke = w.kinetic_energy();
        let sag = -0.09 - f64::from(w.positions()[9].z);
        println!(
            "{iterations} sweeps: {} faults, kinetic energy {ke:.2e} J, sag {:.2} mm (static {:.2} mm)",
            w.fault_count(),
            1e3 * sag,
            1e3 * chain_sag(360.0)
        );
        assert_eq!(w.fault_count(), 0, "{iterations} sweeps");
        assert!(ke < 1e-12, "{iterations} sweeps: kinetic energy {ke}");
        assert!(sag > 5.0 * chain_sag(360.0), "unconverged: {sag}");
    }
}
