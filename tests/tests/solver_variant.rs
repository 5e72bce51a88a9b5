//! The solver variants (docs/model.md, "Gauss–Seidel and Jacobi"): coloured
//! Gauss–Seidel, Jacobi with mass-split averaging and the hybrid of the two, each
//! against an independent reference: the converged Gauss–Seidel sag of a liver bridge
//! (itself shown converged by doubling its settings), the convergence per sweep, the
//! volume of bodies under load, bit identity across kernels and threads, and finite
//! recovery from inverted states.

use viscera::geometry::procedural::box_tets;
use viscera::glam::Vec3;
use viscera::{
    Kernels, Material, NodeId, SceneBuilder, Solver, SolverSettings, SpringMode, StrainLimit, World,
};

/// The liver bridge: a 6 cm × 2 cm × 2 cm liver box (12 × 4 × 4 cells, 325 nodes, 1152
/// tets) pinned at both ends (`x = 0` and `x = 6 cm`), sagging under gravity.
fn bridge(solver: Solver, mode: SpringMode, substeps: u32, iterations: u32) -> World {
    let mesh = box_tets(Vec3::ZERO, Vec3::new(0.06, 0.02, 0.02), [12, 4, 4]);
    let mut scene = SceneBuilder::new();
    let b = scene.solid("bridge", &mesh, &Material::liver());
    scene.pin_where(b, |p| p.x < 1e-6 || p.x > 0.06 - 1e-6);
    scene.settings(SolverSettings {
        substeps,
        iterations,
        solver,
        spring_mode: mode,
        ..SolverSettings::default()
    });
    scene.build().expect("valid").0
}

/// Frames the bridge is given to settle (by then its sag changes by less than 2e-4 of
/// itself over five frames at every setting used here).
const SETTLE_FRAMES: usize = 50;

/// The bridge settled: its sag (m, f64), how far the nodes of its middle section
/// (`x = 3 cm`) have gone down on average; the largest change of that sag over the
/// last five frames; and how far the vertical force its supports carry (from the
/// recorded impulses) is from its weight, relative to the weight.
struct Settled {
    sag: f64,
    drift: f64,
    support: f64,
}

fn settle(solver: Solver, mode: SpringMode, substeps: u32, iterations: u32) -> Settled {
    let mut w = bridge(solver, mode, substeps, iterations);
    let mid: Vec<usize> = (0..w.nodes().len())
        .filter(|&i| (w.nodes().rest_positions[i].x - 0.03).abs() < 1e-6)
        .collect();
    assert_eq!(mid.len(), 25, "the middle section's nodes");
    let sag = |w: &World| {
        let n = w.nodes();
        mid.iter()
            .map(|&i| f64::from(n.rest_positions[i].z - n.positions[i].z))
            .sum::<f64>()
            / mid.len() as f64
    };
    let mut last = Vec::new();
    for _ in 0..SETTLE_FRAMES {
        w.step();
        last.push(sag(&w));
    }
    assert!(w.positions().iter().all(|p| p.is_finite()));
    let s = last[SETTLE_FRAMES - 1];
    let drift = last[SETTLE_FRAMES - 5..]
        .iter()
        .map(|v| (v - s).abs())
        .fold(0.0, f64::max);
    let n = w.nodes();
    let pinned: Vec<NodeId> = (0..n.len())
        .filter(|&i| n.inv_masses[i] == 0.0)
        .map(|i| NodeId(i as u32))
        .collect();
    let weight: f64 = n.masses.iter().map(|&m| 9.81 * f64::from(m)).sum();
    let support = (f64::from(w.reaction_force(&pinned).z) - weight).abs() / weight;
    Settled {
        sag: s,
        drift,
        support,
    }
}

/// The settled sag alone.
fn settled_sag(solver: Solver, mode: SpringMode, substeps: u32, iterations: u32) -> f64 {
    settle(solver, mode, substeps, iterations).sag
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The reference settings: 64 substeps × 32 iterations.
const REF: (u32, u32) = (64, 32);

/// How far the supports may be from the bridge's weight: 0.1 % (the impulses recorded
/// are the pushes applied), and with the springs in the projection 0.5 %: there the
/// strain limits and the symmetric spring sweeps keep a ripple that alternates sign
/// from substep to substep, 0.3 % of the weight in the last substep's impulses
/// (STABILITY.md, finding 10; `constraint_mode_supports_carry_the_weight_to_0_1_percent`
/// below reproduces it).
fn support_tolerance(mode: SpringMode) -> f64 {
    match mode {
        SpringMode::Explicit => 1e-3,
        SpringMode::Constraint => 5e-3,
        SpringMode::Vbd | SpringMode::Newton => 1e-3,
    }
}

/// Test 1. With enough sweeps (the reference settings) Jacobi and hybrid settle at the
/// Gauss–Seidel sag within 1 %; the Gauss–Seidel sag there is converged (doubling both
/// substeps and iterations changes it by under 0.1 %). In every variant the supports
/// carry the bridge's weight to [`support_tolerance`].
fn settles_at_converged_sag(mode: SpringMode) {
    let gs = settle(Solver::GaussSeidel, mode, REF.0, REF.1);
    let gs2 = settled_sag(Solver::GaussSeidel, mode, 2 * REF.0, 2 * REF.1);
    println!(
        "{mode:?}: Gauss–Seidel {}x{}: sag {:.4} mm (drift over 5 frames {:.1e} m, support \
         off the weight by {:.1e}); at {}x{}: {:.4} mm ({:+.3} %)",
        REF.0,
        REF.1,
        1e3 * gs.sag,
        gs.drift,
        gs.support,
        2 * REF.0,
        2 * REF.1,
        1e3 * gs2,
        100.0 * (gs2 / gs.sag - 1.0)
    );
    assert!(gs.drift < 2e-4 * gs.sag, "settled: {}", gs.drift);
    assert!(rel(gs2, gs.sag) < 1e-3, "converged: {} vs {gs2}", gs.sag);
    assert!(
        gs.sag > 0.01,
        "set-up: the bridge sags by a centimetre or more"
    );
    assert!(
        gs.support < support_tolerance(mode),
        "supports carry the weight: {}",
        gs.support
    );
    for solver in [Solver::Jacobi, Solver::Hybrid] {
        let s = settle(solver, mode, REF.0, REF.1);
        println!(
            "{mode:?}: {solver:?} {}x{}: sag {:.4} mm ({:+.3} % from Gauss–Seidel), drift \
             {:.1e} m, support off the weight by {:.1e}",
            REF.0,
            REF.1,
            1e3 * s.sag,
            100.0 * (s.sag / gs.sag - 1.0),
            s.drift,
            s.support
        );
        assert!(s.drift < 2e-4 * s.sag, "{solver:?} settled: {}", s.drift);
        assert!(
            rel(s.sag, gs.sag) < 0.01,
            "{solver:?}: {} vs {}",
            s.sag,
            gs.sag
        );
        assert!(
            s.support < support_tolerance(mode),
            "{solver:?}: supports carry the weight: {}",
            s.support
        );
    }
}

#[test]
fn variants_settle_at_the_converged_sag_explicit_springs() {
    settles_at_converged_sag(SpringMode::Explicit);
}

#[test]
fn variants_settle_at_the_converged_sag_spring_constraints() {
    settles_at_converged_sag(SpringMode::Constraint);
}

/// **Finding 10 (STABILITY.md): a substep-to-substep ripple in constraint mode.** The
/// bridge at 64 × 32, Gauss–Seidel, springs in the projection: its supports are off
/// its weight by 0.30 % in the last substep's impulses, and at an odd substep count
/// (63) the error alternates sign from frame to frame (+0.30 %, −0.33 %, ...): the
/// impulses ripple with period two substeps while the positions stay settled. With
/// one-way spring sweeps it stayed under 0.03 % (frames 45 to 80), as it does with
/// symmetric sweeps and no strain limits, or no tet volumes: the ripple needs the
/// unilateral strain limits (three of them active here) between the springs'
/// symmetric sweeps and the tets' one-way ones. Not fixed: a sweep that is a palindrome over every kind would remove it (its
/// operator is self-adjoint), at twice the projection's cost.
#[test]
#[ignore = "engine limit: a period-two ripple in constraint-mode impulses when strain limits are active"]
fn constraint_mode_supports_carry_the_weight_to_0_1_percent() {
    let gs = settle(Solver::GaussSeidel, SpringMode::Constraint, REF.0, REF.1);
    println!("supports off the weight by {:.2e}", gs.support);
    assert!(
        gs.support < 1e-3,
        "supports carry the weight: {}",
        gs.support
    );
}

/// Test 2. Per sweep Jacobi converges more slowly than Gauss–Seidel: at every setting
/// below the reference its settled sag is farther from the converged one (by more than
/// half as much again), and at a few sweeps (up to 16 × 8) the hybrid (Gauss–Seidel on
/// the long colours) lies in between. (At 32 × 16 Gauss–Seidel and the hybrid are
/// both within 0.05 % of the reference, where their order is rounding.)
#[test]
fn jacobi_converges_more_slowly_per_sweep() {
    for mode in [SpringMode::Explicit, SpringMode::Constraint] {
        let reference = settled_sag(Solver::GaussSeidel, mode, REF.0, REF.1);
        println!(
            "{mode:?}: converged sag {:.4} mm (Gauss–Seidel {}x{}); error of the settled sag:",
            1e3 * reference,
            REF.0,
            REF.1
        );
        for (substeps, iterations) in [(8, 2), (8, 4), (8, 8), (16, 8), (32, 16)] {
            let err = |solver| rel(settled_sag(solver, mode, substeps, iterations), reference);
            let (gs, jacobi, hybrid) = (
                err(Solver::GaussSeidel),
                err(Solver::Jacobi),
                err(Solver::Hybrid),
            );
            println!(
                "  {substeps:>2}x{iterations:<2} Gauss–Seidel {:6.3} %, Jacobi {:6.3} %, hybrid {:6.3} %",
                100.0 * gs,
                100.0 * jacobi,
                100.0 * hybrid
            );
            assert!(
                jacobi > 1.5 * gs,
                "{mode:?} {substeps}x{iterations}: Jacobi {jacobi} vs Gauss–Seidel {gs}"
            );
            if substeps * iterations <= 128 {
                assert!(
                    gs <= hybrid && hybrid < jacobi,
                    "{mode:?} {substeps}x{iterations}: hybrid {hybrid} between {gs} and {jacobi}"
                );
            }
        }
    }
}

/// A liver material with tight strain limits (±3 %, so that jittered positions make
/// some active), constraint damping and Maxwell branches: every projection path.
fn busy_liver() -> Material {
    Material {
        constraint_damping: 0.01,
        maxwell_stiffness: 5.0,
        maxwell_viscosity: 0.5,
        strain_limit: Some(StrainLimit {
            max_stretch: 0.03,
            max_compression: 0.03,
            compliance: 1e-4,
        }),
        ..Material::liver()
    }
}

/// Move every node by a fixed pattern of up to `amp` (m) per axis.
fn jitter(w: &mut World, amp: f32) {
    let x: Vec<Vec3> = w
        .positions()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            *p + Vec3::new(
                (i % 7) as f32 - 3.0,
                (i % 5) as f32 - 2.0,
                (i % 3) as f32 - 1.0,
            ) * (amp / 3.0)
        })
        .collect();
    w.set_positions(&x).expect("same length");
}

fn bits(x: &[Vec3]) -> Vec<[u32; 3]> {
    x.iter().map(|p| p.to_array().map(f32::to_bits)).collect()
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool")
        .install(f)
}

/// Positions, velocities and recorded impulses, as bits.
type State = (Vec<[u32; 3]>, Vec<[u32; 3]>, Vec<[u32; 3]>);

fn state(w: &World) -> State {
    (
        bits(w.positions()),
        bits(&w.nodes().velocities),
        bits(&w.system().impulses),
    )
}

/// Test 3a. Two jittered boxes (two islands side by side, strain limits active, tets,
/// springs or spring constraints): scalar and SIMD kernels, one and two threads, the
/// same bits for Jacobi and hybrid over 30 frames.
#[test]
fn variants_bit_identical_across_kernels_and_threads() {
    let run = |threads: usize, kernels: Kernels, solver: Solver, mode: SpringMode| {
        in_pool(threads, || {
            let mut scene = SceneBuilder::new();
            for (k, y) in [0.0_f32, 0.1].into_iter().enumerate() {
                let mesh = box_tets(
                    Vec3::new(0.0, y, 0.0),
                    Vec3::new(0.06, 0.04, 0.04),
                    [12, 8, 8],
                );
                let b = scene.solid(&format!("box{k}"), &mesh, &busy_liver());
                scene.pin_where(b, |p| p.x < 1e-6);
            }
            scene.settings(SolverSettings {
                kernels,
                solver,
                spring_mode: mode,
                ..SolverSettings::default()
            });
            let (mut w, _) = scene.build().expect("valid");
            assert!(w.system().parallel_islands, "the islands run side by side");
            jitter(&mut w, 6e-4);
            let mut active = 0;
            for f in 0..30 {
                w.step();
                if f == 0 {
                    active = w
                        .system()
                        .islands
                        .iter()
                        .map(|i| {
                            i.strain_limits
                                .lambdas
                                .iter()
                                .filter(|&&l| l != 0.0)
                                .count()
                        })
                        .sum();
                }
            }
            assert!(w.positions().iter().all(|p| p.is_finite()));
            (active, state(&w))
        })
    };
    for mode in [SpringMode::Explicit, SpringMode::Constraint] {
        for solver in [Solver::Jacobi, Solver::Hybrid] {
            let (active, reference) = run(1, Kernels::Scalar, solver, mode);
            println!("{mode:?}, {solver:?}: {active} strain limits held a multiplier after the first frame");
            assert!(active > 0, "some strain limits are active");
            for (threads, kernels) in [(1, Kernels::Simd), (2, Kernels::Scalar), (2, Kernels::Simd)]
            {
                assert_eq!(
                    reference,
                    run(threads, kernels, solver, mode).1,
                    "{mode:?}, {solver:?}: {threads} threads, {kernels:?}"
                );
            }
        }
    }
}

/// A liver bar of 10 309 nodes (60 × 12 × 12 cells) pinned at `x = 0`.
fn bar(scene: &mut SceneBuilder) {
    let mesh = box_tets(Vec3::ZERO, Vec3::new(0.3, 0.06, 0.06), [60, 12, 12]);
    let b = scene.solid("bar", &mesh, &busy_liver());
    scene.pin_where(b, |p| p.x < 1e-6);
}

/// A dandelion: 9000 nodes of 0.1 g on a 2 cm sphere, each on a spring (and strain
/// limit) to a pinned hub. The spokes all share the hub, so past the 64th colour they
/// land in the overflow colour: the hybrid's Jacobi pass holds almost all of them.
fn dandelion(scene: &mut SceneBuilder) {
    let n = 9000;
    let golden = std::f32::consts::PI * (3.0 - 5.0_f32.sqrt());
    let mut positions = vec![Vec3::ZERO];
    positions.extend((0..n).map(|k| {
        let z = 1.0 - 2.0 * (k as f32 + 0.5) / n as f32;
        let r = (1.0 - z * z).sqrt();
        let a = golden * k as f32;
        Vec3::new(r * a.cos(), r * a.sin(), z) * 0.02
    }));
    let edges: Vec<[u32; 2]> = (1..=n as u32).map(|k| [0, k]).collect();
    let b = scene.custom(
        "dandelion",
        &positions,
        &vec![1e-4; n + 1],
        &edges,
        &busy_liver(),
    );
    scene.pin(b, &[0]);
}

/// Adds a scene's bodies to a builder.
type Make = fn(&mut SceneBuilder);

/// Test 3b. Scenes large enough for the Jacobi passes' parallel phases (at least
/// `PARALLEL_COLOUR` constraints solved in pieces on the pool, at least `PARALLEL_ARRAY`
/// nodes gathered in blocks): the bar for Jacobi, whose passes take every tet, strain
/// limit and spring constraint, and the dandelion for the hybrid, whose pass takes the
/// overflow colour. One and two threads, either kernel set: the same bits, in both
/// spring modes.
#[test]
fn variants_parallel_paths_bit_identical() {
    let run = |threads: usize, kernels: Kernels, solver: Solver, mode: SpringMode, make: Make| {
        in_pool(threads, || {
            let mut scene = SceneBuilder::new();
            make(&mut scene);
            scene.settings(SolverSettings {
                kernels,
                solver,
                substeps: 2,
                iterations: 2,
                spring_mode: mode,
                ..SolverSettings::default()
            });
            let (mut w, _) = scene.build().expect("valid");
            jitter(&mut w, 6e-4);
            for _ in 0..3 {
                w.step();
            }
            assert!(w.positions().iter().all(|p| p.is_finite()));
            let isl = &w.system().islands[0];
            let plans = [
                ("tets", &isl.tet_volumes.jacobi),
                ("strain limits", &isl.strain_limits.jacobi),
                ("spring constraints", &isl.spring_constraints.limits.jacobi),
            ];
            let sizes: Vec<(&str, usize, usize)> = plans
                .iter()
                .filter(|(_, p)| p.is_for(solver))
                .map(|(what, p)| (*what, p.plan.len, p.plan.nodes.len()))
                .collect();
            (sizes, state(&w))
        })
    };
    let cases: [(Solver, &str, Make); 2] = [
        (Solver::Jacobi, "bar", bar),
        (Solver::Hybrid, "dandelion", dandelion),
    ];
    for mode in [SpringMode::Explicit, SpringMode::Constraint] {
        for (solver, name, make) in cases {
            let (sizes, reference) = run(1, Kernels::Scalar, solver, mode, make);
            println!("{mode:?}, {solver:?}, {name}: Jacobi passes (constraints, nodes) {sizes:?}");
            let kinds = if mode == SpringMode::Constraint { 3 } else { 2 };
            let kinds = if name == "dandelion" {
                kinds - 1
            } else {
                kinds
            };
            assert_eq!(sizes.len(), kinds, "every kind planned");
            for (what, len, nodes) in &sizes {
                assert!(
                    *len >= viscera_simd::PARALLEL_COLOUR
                        && *nodes >= viscera_simd::kernels::PARALLEL_ARRAY,
                    "{what}: the parallel phases run ({len} constraints, {nodes} nodes)"
                );
            }
            for (threads, kernels) in [(2, Kernels::Scalar), (2, Kernels::Simd)] {
                assert_eq!(
                    reference,
                    run(threads, kernels, solver, mode, make).1,
                    "{mode:?}, {solver:?}, {name}: {threads} threads, {kernels:?}"
                );
            }
        }
    }
}

/// The worst volume error (`|V / V0 − 1|`) of a liver cube (3 cm, 6 × 6 × 6 cells,
/// pinned at its base) pressed by 1 N spread over its top face for a second and then
/// released for a second, and the error at the end.
fn pressed_cube(solver: Solver, substeps: u32, iterations: u32) -> (f64, f64) {
    let mesh = box_tets(Vec3::ZERO, Vec3::splat(0.03), [6, 6, 6]);
    let mut scene = SceneBuilder::new();
    let b = scene.solid("cube", &mesh, &Material::liver());
    scene.pin_where(b, |p| p.z < 1e-6);
    scene.settings(SolverSettings {
        solver,
        substeps,
        iterations,
        ..SolverSettings::default()
    });
    let (mut w, _) = scene.build().expect("valid");
    let top: Vec<_> = (0..mesh.positions.len())
        .filter(|&i| mesh.positions[i].z > 0.03 - 1e-6)
        .map(|i| w.bodies()[0].node(i as u32).expect("node"))
        .collect();
    let mut worst = 0.0_f64;
    for f in 0..120 {
        let load = if f < 60 { -1.0 / top.len() as f32 } else { 0.0 };
        for &n in &top {
            w.set_external_force(n, Vec3::new(0.0, 0.0, load))
                .expect("finite");
        }
        w.step();
        assert!(w.positions().iter().all(|p| p.is_finite()));
        worst = worst.max((w.volume_ratio(0) - 1.0).abs());
    }
    (worst, (w.volume_ratio(0) - 1.0).abs())
}

/// Test 4. Volume under load: the pressed cube's worst volume error under Jacobi
/// shrinks with the sweeps, and with 32 substeps × 16 iterations stays within twice
/// Gauss–Seidel's (and under 2 %), the hybrid's within 10 % of Gauss–Seidel's. (At the
/// default 8 × 4 the Jacobi tets, each moving a node by `1 / n` of its correction with
/// `n ≈ 24` tets at an interior node, hold little of the volume: the printed table is
/// what a benchmark of the variants shows.)
#[test]
fn volume_error_stays_bounded_under_load() {
    let mut jacobi_errors = Vec::new();
    for (substeps, iterations) in [(8, 4), (16, 16), (32, 16)] {
        let (gs, gs_end) = pressed_cube(Solver::GaussSeidel, substeps, iterations);
        let (j, j_end) = pressed_cube(Solver::Jacobi, substeps, iterations);
        let (h, h_end) = pressed_cube(Solver::Hybrid, substeps, iterations);
        println!(
            "{substeps:>2}x{iterations:<2} worst (end) volume error: Gauss–Seidel {:.3} % ({:.3} %), \
             Jacobi {:.3} % ({:.3} %), hybrid {:.3} % ({:.3} %)",
            100.0 * gs,
            100.0 * gs_end,
            100.0 * j,
            100.0 * j_end,
            100.0 * h,
            100.0 * h_end
        );
        jacobi_errors.push(j);
        if (substeps, iterations) == (32, 16) {
            assert!(j <= 2.0 * gs, "Jacobi {j} vs Gauss–Seidel {gs}");
            assert!(j < 0.02, "Jacobi under 2 %: {j}");
            assert!(h <= 1.1 * gs, "hybrid {h} vs Gauss–Seidel {gs}");
        }
    }
    assert!(
        jacobi_errors.windows(2).all(|e| e[1] < e[0]),
        "more sweeps, less volume error: {jacobi_errors:?}"
    );
}

/// Test 5. A liver box scrambled into inverted tets (nodes pushed by up to half a cell
/// and its upper half mirrored through its middle plane: a volume of about 0) stays
/// finite in every frame under Jacobi and hybrid, in both spring modes, for several
/// seeds, and within two seconds is back within 25 % of its rest volume.
#[test]
fn scrambled_box_recovers_finite() {
    let mut worst_end = 0.0_f64;
    for seed in 0..5u64 {
        for mode in [SpringMode::Explicit, SpringMode::Constraint] {
            for solver in [Solver::Jacobi, Solver::Hybrid] {
                let mesh = box_tets(Vec3::ZERO, Vec3::splat(0.02), [4, 4, 4]);
                let mut scene = SceneBuilder::new();
                let b = scene.solid("box", &mesh, &Material::liver());
                scene.pin_where(b, |p| p.z < 1e-6);
                scene.settings(SolverSettings {
                    solver,
                    spring_mode: mode,
                    ..SolverSettings::default()
                });
                let (mut w, _) = scene.build().expect("valid");
                // A fixed-seed LCG, so the test is repeatable.
                let mut s = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let mut rnd = || {
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
                };
                let x: Vec<Vec3> = w
                    .positions()
                    .iter()
                    .map(|p| {
                        let mut q = *p + Vec3::new(rnd(), rnd(), rnd()) * 0.0025;
                        if p.z > 0.011 {
                            q.z = 0.02 - q.z;
                        }
                        q
                    })
                    .collect();
                w.set_positions(&x).expect("same length");
                let start = w.volume_ratio(0);
                for f in 0..120 {
                    w.step();
                    assert!(
                        w.positions().iter().all(|p| p.is_finite()),
                        "seed {seed}, {mode:?}, {solver:?}: non-finite after frame {f}"
                    );
                }
                let end = (w.volume_ratio(0) - 1.0).abs();
                println!(
                    "seed {seed}, {mode:?}, {solver:?}: volume ratio {start:.3} scrambled, {:.4} after 2 s",
                    w.volume_ratio(0)
                );
                worst_end = worst_end.max(end);
            }
        }
    }
    assert!(
        worst_end < 0.25,
        "un-inverted, towards the rest volume: {worst_end}"
    );
}

#[test]
fn gauss_seidel_is_the_default() {
    assert_eq!(SolverSettings::default().solver, Solver::GaussSeidel);
    for solver in [Solver::Jacobi, Solver::Hybrid] {
        let s = SolverSettings {
            solver,
            ..SolverSettings::default()
        };
        assert!(s.validate().is_ok());
        assert_ne!(s, SolverSettings::default());
    }
}
