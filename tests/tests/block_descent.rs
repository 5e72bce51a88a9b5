//! Vertex block descent (`SpringMode::Vbd`, core/src/solver/integrator/block_descent.rs)
//! against independent references: backward Euler written out for one node (a linear
//! spring with its dashpot, and a Maxwell branch), the law's static extension, the
//! static sag of a hanging chain at one sweep of one substep per frame, and the
//! stiff cases the explicit springs cannot take (1 MPa tets and springs at 0.1 s
//! frames, a 1 ms haptic step); and bit identity on one and two threads. The last two
//! run for Newton's method (`SpringMode::Newton`, the same energy) as well.

use viscera::geometry::procedural::{box_tets, liver};
use viscera::glam::Vec3;
use viscera::{Material, SceneBuilder, SolverSettings, SpringMode, World};

const L0: f32 = 0.05; // m

fn spring_material(k1: f32, k2: f32, b1: f32) -> Material {
    Material {
        k1,
        k2,
        b1,
        b0: 0.0,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    }
}

fn vbd(substeps: u32, iterations: u32) -> SolverSettings {
    SolverSettings {
        substeps,
        iterations,
        gravity: Vec3::ZERO,
        spring_mode: SpringMode::Vbd,
        ..SolverSettings::default()
    }
}

/// One spring along x: node 0 pinned at the origin, node 1 of mass `m` free.
fn single(material: &Material, m: f32, settings: SolverSettings) -> World {
    let positions = [Vec3::ZERO, Vec3::new(L0, 0.0, 0.0)];
    let mut scene = SceneBuilder::new();
    let b = scene.custom("spring", &positions, &[1.0, m], &[[0, 1]], material);
    scene.pin(b, &[0]);
    scene.settings(settings);
    scene.build().expect("valid").0
}

/// Backward Euler on `m ẍ = F − k x − b1 ẋ − k_m (x − q)`, `η q̇ = k_m (x − q)` for
/// one node (f64): per substep of length `h`, with `r = h k_m / η` and
/// `k̂ = k_m / (1 + r)`,
/// `(m/h² + k + b1/h + k̂) x' = (m/h²)(x + h v) + (b1/h) x + F + k̂ q`,
/// `q' = (q + r x') / (1 + r)`, `v' = (x' − x)/h`. The extension after every frame.
#[allow(clippy::too_many_arguments)]
fn backward_euler(
    m: f64,
    k: f64,
    b1: f64,
    (km, eta): (f64, f64),
    force: f64,
    x0: f64,
    h: f64,
    substeps: usize,
    frames: usize,
) -> Vec<f64> {
    let (mut x, mut v, mut q) = (x0, 0.0, 0.0);
    let r = if km > 0.0 { h * km / eta } else { 0.0 };
    let kh = km / (1.0 + r);
    let mut out = Vec::with_capacity(frames);
    for _ in 0..frames {
        for _ in 0..substeps {
            let a = m / (h * h);
            let xn = (a * (x + h * v) + (b1 / h) * x + force + kh * q) / (a + k + b1 / h + kh);
            q = (q + r * xn) / (1.0 + r);
            v = (xn - x) / h;
            x = xn;
        }
        out.push(x);
    }
    out
}

/// A linear spring with a dashpot, released from 1 cm: one sweep per substep is
/// backward Euler exactly (the node's energy is quadratic along the spring, so one
/// Newton step solves it), to f32 rounding, at a substep 15 times past the explicit
/// bound.
#[test]
fn one_sweep_is_backward_euler_for_a_linear_spring() {
    let (m, k, b1) = (0.001_f64, 2000.0_f64, 0.01_f64);
    let settings = vbd(1, 1);
    let mut w = single(
        &spring_material(0.0, k as f32, b1 as f32),
        m as f32,
        settings,
    );
    let h = f64::from(settings.substep_dt());
    let past = h * (k / m).sqrt() / 2.0;
    println!("h ω / 2 = {past:.1} (the explicit bound is 1)");
    assert!(past > 10.0, "set-up: far past the explicit bound");
    w.set_positions(&[Vec3::ZERO, Vec3::new(L0 + 0.01, 0.0, 0.0)])
        .expect("two nodes");
    let want = backward_euler(m, k, b1, (0.0, 1.0), 0.0, 0.01, h, 1, 120);
    let mut worst = 0.0_f64;
    for r in &want {
        w.step();
        let x = f64::from(w.positions()[1].x) - f64::from(L0);
        worst = worst.max((x - r).abs());
    }
    println!("largest distance from backward Euler over 2 s: {worst:.2e} m");
    assert!(worst < 1e-7, "one sweep is backward Euler: {worst}");
    assert!(w.faults().is_empty());
}

/// A spring with a Maxwell branch under a constant force creeps as backward Euler on
/// the branch's internal state says, at eight substeps of one sweep.
#[test]
fn a_maxwell_branch_creeps_as_backward_euler() {
    let (m, k, km, eta, f) = (0.002_f64, 20.0_f64, 40.0_f64, 2.0_f64, 0.1_f64);
    let material = Material {
        maxwell_stiffness: km as f32,
        maxwell_viscosity: eta as f32,
        ..spring_material(0.0, k as f32, 0.0)
    };
    let settings = vbd(8, 1);
    let mut w = single(&material, m as f32, settings);
    let node = w.bodies()[0].node(1).expect("node 1");
    w.set_external_force(node, Vec3::new(f as f32, 0.0, 0.0))
        .expect("finite");
    let h = f64::from(settings.substep_dt());
    let want = backward_euler(m, k, 0.0, (km, eta), f, 0.0, h, 8, 180);
    let mut worst = 0.0_f64;
    for r in &want {
        w.step();
        let x = f64::from(w.positions()[1].x) - f64::from(L0);
        worst = worst.max((x - r).abs());
    }
    let end = want[want.len() - 1];
    println!(
        "extension after 3 s {:.4} mm (instantaneous {:.4} mm, long-term {:.4} mm); \
         largest distance from backward Euler {worst:.2e} m",
        1e3 * end,
        1e3 * f / (k + km),
        1e3 * f / k
    );
    assert!(end > 0.9 * f / k, "set-up: it has crept most of the way");
    assert!(
        worst < 1e-6 * f / k * 1e3,
        "backward Euler to rounding: {worst}"
    );
}

/// The law's static extension under a constant force, for a linear spring, a cubic
/// one below `e*` and one pulled into its linear branch, at one substep of one sweep
/// per frame.
#[test]
fn a_spring_settles_at_the_laws_extension_at_one_sweep_per_frame() {
    let (k1c, k2) = (2.0e5_f32, 10.0_f32);
    let es = (k2 / (3.0 * k1c)).sqrt();
    for (what, k1, f) in [
        ("linear", 0.0, 0.05),
        ("cubic below e*", k1c, k1c * (0.75 * es).powi(3)),
        ("cubic, linear branch", k1c, 0.0728),
    ] {
        let mut w = single(&spring_material(k1, k2, 0.2), 0.002, vbd(1, 1));
        let node = w.bodies()[0].node(1).expect("node 1");
        w.set_external_force(node, Vec3::new(f, 0.0, 0.0))
            .expect("finite");
        for _ in 0..1200 {
            w.step();
        }
        let (k1, k2, f) = (f64::from(k1), f64::from(k2), f64::from(f));
        let want = if k1 == 0.0 {
            f / k2
        } else {
            let es = (k2 / (3.0 * k1)).sqrt();
            if f <= k1 * es.powi(3) {
                (f / k1).cbrt()
            } else {
                es + (f - k1 * es.powi(3)) / k2
            }
        };
        let got = f64::from(w.positions()[1].x) - f64::from(L0);
        println!("{what}: e = {got:.7e} m, law {want:.7e} m");
        assert!(
            ((got - want) / want).abs() < 1e-4,
            "{what}: {got} vs {want}"
        );
    }
}

/// A chain of ten 1 g nodes on stiff linear springs (the substep 12 times past the
/// explicit bound) hanging from a pinned node, one substep of one sweep per frame:
/// it settles at the chain's static sag. The sweeps start from the motion without
/// gravity, so the equilibrium is their fixed point whatever their number; the
/// constraint mode at the same settings stops short of it (printed). Newton's method
/// (one iteration per frame, the same start) settles there too.
#[test]
fn a_stiff_chain_settles_at_its_static_sag_at_one_sweep_per_frame() {
    let k2 = 2.0e3_f32;
    let build = |mode: SpringMode| {
        let n = 10;
        let positions: Vec<Vec3> = (0..n)
            .map(|i| Vec3::new(0.0, 0.0, -0.01 * i as f32))
            .collect();
        let edges: Vec<[u32; 2]> = (0..n as u32 - 1).map(|i| [i, i + 1]).collect();
        let mut scene = SceneBuilder::new();
        let material = Material {
            b0: 0.01,
            ..spring_material(0.0, k2, 0.05)
        };
        let b = scene.custom("chain", &positions, &vec![0.001; n], &edges, &material);
        scene.pin(b, &[0]);
        scene.settings(SolverSettings {
            substeps: 1,
            iterations: 1,
            spring_mode: mode,
            max_substeps: 1,
            ..SolverSettings::default()
        });
        scene.build().expect("valid").0
    };
    let want: f64 = (1..10)
        .map(|i| f64::from(10 - i) * 0.001 * 9.81 / f64::from(k2))
        .sum();
    let mut sags = Vec::new();
    for mode in [SpringMode::Vbd, SpringMode::Constraint, SpringMode::Newton] {
        let mut w = build(mode);
        let top = w.positions()[9].z;
        for _ in 0..3000 {
            w.step();
        }
        let sag = f64::from(top - w.positions()[9].z);
        println!(
            "{mode:?}: sag {:.5} mm against {:.5} mm ({:+.3} %), kinetic energy {:.1e} J",
            1e3 * sag,
            1e3 * want,
            100.0 * (sag / want - 1.0),
            w.kinetic_energy()
        );
        assert!(w.faults().is_empty(), "{mode:?}: no fault");
        sags.push(sag);
    }
    let ratio = f64::from(k2 / 0.001).sqrt() / 60.0 / 2.0;
    println!("h ω / 2 of one spring: {ratio:.0}");
    assert!(ratio > 10.0, "set-up: far past the explicit bound");
    assert!(
        (sags[0] / want - 1.0).abs() < 1e-3,
        "vbd at the static sag: {} vs {want}",
        sags[0]
    );
    assert!(
        (sags[2] / want - 1.0).abs() < 1e-3,
        "newton at the static sag: {} vs {want}",
        sags[2]
    );
}

/// The procedural liver with 1 MPa springs (`k2` giving a 1 MPa modulus on its
/// edges) and 1 MPa tets, released from a 5 % stretch, stepped at 0.1 s frames of one
/// substep and at a 1 ms haptic step: no fault, finite, back at its rest shape (the
/// sag under its weight is microns at this stiffness) with its volume, at rest.
#[test]
fn stiff_tissue_at_long_and_haptic_steps_stays_stable() {
    let mesh = liver(Vec3::ZERO, 650);
    let mut edges: Vec<f32> = Vec::new();
    for t in &mesh.tets {
        for (a, b) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
            edges.push((mesh.positions[t[a] as usize] - mesh.positions[t[b] as usize]).length());
        }
    }
    let edge = edges.iter().sum::<f32>() / edges.len() as f32;
    let modulus = 1.0e6_f32; // Pa
    let material = Material {
        k1: 0.0,
        k2: modulus * edge, // N/m: E A / l with A ~ l²
        b1: 0.0,
        volume_compliance: Some(1.0 / modulus),
        ..Material::liver()
    };
    let x_min = mesh.positions.iter().map(|p| p.x).fold(f32::MAX, f32::min);
    let cases = [(0.1_f32, 100), (0.001, 2000)];
    for ((frame_dt, frames), (mode, iterations)) in cases
        .into_iter()
        .flat_map(|c| [(c, (SpringMode::Vbd, 4)), (c, (SpringMode::Newton, 2))])
    {
        let mut scene = SceneBuilder::new();
        let body = scene.solid("liver", &mesh, &material);
        scene.pin_where(body, |p| p.x < x_min + 0.03);
        scene.settings(SolverSettings {
            frame_dt,
            substeps: 1,
            iterations,
            spring_mode: mode,
            ..SolverSettings::default()
        });
        let (mut w, _) = scene.build().expect("valid");
        let stretched: Vec<Vec3> = mesh
            .positions
            .iter()
            .map(|p| {
                if p.x < x_min + 0.03 {
                    *p
                } else {
                    Vec3::new(x_min + 0.03 + 1.05 * (p.x - x_min - 0.03), p.y, p.z)
                }
            })
            .collect();
        w.set_positions(&stretched).expect("same count");
        let start = w.volume_ratio(0);
        let mut ke_max = 0.0_f64;
        for _ in 0..frames {
            w.step();
            ke_max = ke_max.max(w.kinetic_energy());
        }
        let off = w
            .positions()
            .iter()
            .zip(&mesh.positions)
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0, f32::max);
        let (vol, ke) = (w.volume_ratio(0), w.kinetic_energy());
        println!(
            "{mode:?}, frame {frame_dt} s: faults {}, volume ratio {start:.4} -> {vol:.6}, farthest node \
             from rest {:.3} mm, kinetic energy {ke:.2e} J (largest {ke_max:.2e} J)",
            w.fault_count(),
            1e3 * off
        );
        assert!((start - 1.0).abs() > 0.03, "set-up: stretched");
        assert!(w.faults().is_empty() && w.fault_count() == 0);
        assert!(w.positions().iter().all(|p| p.is_finite()));
        assert!((vol - 1.0).abs() < 1e-3, "volume kept: {vol}");
        assert!(off < 1e-3, "back at rest: {off} m");
        assert!(ke < 1e-4 * ke_max, "at rest: {ke} J");
    }
}

/// A box big enough that its colours are split over threads (and that Newton's
/// method computes on the pool): the same bits on one and on two threads.
#[test]
fn one_and_two_threads_give_the_same_bits() {
    let mesh = box_tets(Vec3::ZERO, Vec3::new(0.3, 0.3, 0.3), [36, 36, 36]);
    for mode in [SpringMode::Vbd, SpringMode::Newton] {
        same_bits_on_one_and_two_threads(&mesh, mode);
    }
}

fn same_bits_on_one_and_two_threads(mesh: &viscera::geometry::TetMesh, mode: SpringMode) {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let mut scene = SceneBuilder::new();
            let b = scene.solid("box", mesh, &Material::soft_tissue());
            scene.pin_where(b, |p| p.z < 1e-6);
            scene.settings(SolverSettings {
                substeps: 1,
                iterations: 2,
                spring_mode: mode,
                ..SolverSettings::default()
            });
            let (mut w, _) = scene.build().expect("valid");
            for _ in 0..3 {
                w.step();
            }
            w.positions().to_vec()
        })
    };
    let (one, two) = (run(1), run(2));
    let moved = one
        .iter()
        .zip(&mesh.positions)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f32::max);
    println!("{mode:?}: {} nodes, moved up to {moved:.2e} m", one.len());
    assert!(
        mode != SpringMode::Newton
            || mesh.tets.len() >= viscera::solver::integrator::newton::PARALLEL_ELEMENTS,
        "set-up: Newton's elements are computed on the pool"
    );
    assert!(moved > 1e-5, "set-up: it moves");
    assert!(
        one.iter()
            .zip(&two)
            .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits)),
        "bit-identical on one and two threads"
    );
}

/// The default scene in block descent over its whole 300 frames at `substeps` ×
/// `sweeps`: the gallbladder's largest volume error, the most contacts active at
/// once, and the faults reported.
fn default_scene_run(substeps: u32, sweeps: u32) -> (f64, usize, u64) {
    use viscera::scenes::DefaultScene;
    let mut sc = DefaultScene::new();
    let s = SolverSettings {
        spring_mode: SpringMode::Vbd,
        substeps,
        iterations: sweeps,
        ..*sc.world.settings()
    };
    sc.world.set_settings(s).expect("valid");
    let (mut worst, mut most_active) = (0.0_f64, 0);
    for f in 0..sc.frames {
        sc.drive((f + 1) as f64 / 60.0);
        sc.world.step();
        worst = worst.max((sc.world.volume_ratio(1) - 1.0).abs());
        most_active = most_active.max(sc.world.contact_stats().active);
    }
    (worst, most_active, sc.world.fault_count())
}

/// STABILITY.md, finding 11: with contacts and attachments as energies inside the
/// node steps ([`viscera::solver::integrator::block_descent::CONTACT_SHARE`]), the
/// default scene at 4 substeps of 2 sweeps keeps its gallbladder through the drag
/// and the clamp (explicit mode keeps its volume to 0.01 %, no contact active); with
/// projections only (`CONTACT_SHARE = 0`) the same run crumples it: volume off by up
/// to 39 %, 16 543 contacts active, 9 volume faults (the guard restores the island
/// each time it passes 50 %).
#[test]
fn default_scene_at_four_substeps_keeps_the_gallbladder() {
    let (worst, most_active, faults) = default_scene_run(4, 2);
    println!(
        "4 x 2: gallbladder volume off by up to {:.3} %, up to {most_active} contacts active, {faults} faults",
        100.0 * worst
    );
    assert!(worst < 0.01, "gallbladder volume kept to 1 %: {worst}");
    assert!(
        most_active < 50,
        "no crumpling: {most_active} contacts active"
    );
    assert_eq!(faults, 0);
}

/// STABILITY.md, finding 11: the table of settings (`cargo test --release -p
/// viscera-tests --test block_descent -- --ignored --nocapture`, about four minutes).
#[test]
#[ignore = "a table for STABILITY.md, finding 11 (minutes)"]
fn default_scene_settings_table() {
    for (sub, it) in [
        (1, 1),
        (1, 2),
        (1, 4),
        (2, 1),
        (2, 2),
        (2, 4),
        (2, 8),
        (3, 2),
        (3, 4),
        (4, 2),
        (5, 2),
        (6, 4),
        (8, 1),
        (8, 4),
    ] {
        let (worst, most, faults) = default_scene_run(sub, it);
        println!(
            "{sub} x {it}: gallbladder volume off by up to {:.3} %, {most} contacts active at most, {faults} faults",
            100.0 * worst
        );
    }
}
