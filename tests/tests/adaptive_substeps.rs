//! Adaptive substepping (`World::step`, `SolverSettings::max_substeps`): the bound it
//! uses is the stability limit of the substep as written (`viscera::solver::bound`):
//! with `p = q0 q_d − Δt b_e/m` what the node damping, the implicit dashpot and the
//! explicit dashpot leave of the velocity before the kick, a substep is stable when
//! `|p| < 1` and `Δt² k / m < 2 (1 + p)`. It is checked here against the integrator
//! itself, over `Δt b/m` from 0.01 to 100 for each of the three dampings; the step
//! takes the fewest substeps inside that bound; scenes near rest never trigger it.

use viscera::glam::Vec3;
use viscera::scenes::{build_scene, SceneName};
use viscera::{Dashpot, Material, SceneBuilder, SolverSettings, World};

const M: f32 = 0.01; // kg
const K: f32 = 1000.0; // N/m
const B: f32 = 0.05; // N·s/m
const FRAME: f32 = 1.0 / 60.0;

/// One 10 g node on a 1000 N/m linear spring with a 0.05 N·s/m implicit dashpot,
/// the spring's other end pinned, no gravity; released 1 mm from rest.
fn oscillator(substeps: u32, max_substeps: u32) -> World {
    let material = Material {
        k1: 0.0,
        k2: K,
        b1: B,
        b0: 0.0,
        maxwell_stiffness: 0.0,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    };
    let mut scene = SceneBuilder::new();
    let body = scene.custom(
        "oscillator",
        &[Vec3::ZERO, Vec3::new(0.01, 0.0, 0.0)],
        &[M, M],
        &[[0, 1]],
        &material,
    );
    scene.pin(body, &[0]);
    scene.settings(SolverSettings {
        frame_dt: FRAME,
        substeps,
        gravity: Vec3::ZERO,
        dashpot: Dashpot::Implicit,
        max_substeps,
        ..SolverSettings::default()
    });
    let (mut world, _) = scene.build().expect("valid");
    world
        .set_positions(&[Vec3::ZERO, Vec3::new(0.011, 0.0, 0.0)])
        .expect("two nodes");
    // The growth of an unstable run is what is measured: no fault restores it.
    unguarded(&mut world);
    world
}

/// Switch off both fault checks (speed and energy growth), so what is measured is
/// the integrator's own growth.
fn unguarded(world: &mut World) {
    world
        .set_fault_speed(Some(f32::MAX))
        .expect("a valid bound");
    world.set_energy_guard(None).expect("off is valid");
}

/// The largest displacement from rest over the last 20 of `frames` frames (m).
fn late_amplitude(world: &mut World, frames: usize) -> f32 {
    let mut worst = 0.0_f32;
    for f in 0..frames {
        world.step();
        if f + 20 >= frames {
            let d = (world.positions()[1].x - 0.01).abs();
            worst = worst.max(if d.is_finite() { d } else { f32::INFINITY });
        }
    }
    worst
}

/// The fewest substeps per frame inside the one-mass bound, from the bound itself
/// (f64): `h n⁻² < 2 (1 + p)` with `h = Δt² k / m`, `p = 1 / (1 + c / n)` and
/// `c = Δt b / m` at one substep (an implicit dashpot).
fn fewest_stable_substeps() -> u32 {
    let dt = f64::from(FRAME);
    let (h, c) = (
        dt * dt * f64::from(K) / f64::from(M),
        dt * f64::from(B) / f64::from(M),
    );
    (1..)
        .find(|&n| {
            let n = f64::from(n);
            h / (n * n) < 2.0 * (1.0 + 1.0 / (1.0 + c / n))
        })
        .unwrap()
}

#[test]
fn the_one_mass_bound_is_where_the_integrator_turns_unstable() {
    let n = fewest_stable_substeps();
    assert_eq!(n, 3, "test set-up: Δt² k / m = 27.8 at one substep");
    // Without adaptivity: one substep fewer than the bound allows grows without
    // limit, the bound's count decays.
    let outside = late_amplitude(&mut oscillator(n - 1, 1), 120);
    let inside = late_amplitude(&mut oscillator(n, 1), 120);
    println!(
        "{} substeps: {outside:.3e} m, {n} substeps: {inside:.3e} m",
        n - 1
    );
    assert!(outside > 1.0, "past the bound it diverges: {outside} m");
    assert!(inside < 1e-3, "inside the bound it decays: {inside} m");
}

#[test]
fn adaptive_substepping_takes_the_fewest_stable_substeps() {
    let n = fewest_stable_substeps();
    let mut w = oscillator(1, viscera::DEFAULT_MAX_SUBSTEPS);
    assert_eq!(w.last_substeps(), 0, "nothing stepped yet");
    let amplitude = late_amplitude(&mut w, 120);
    assert_eq!(w.last_substeps(), n);
    assert!(amplitude < 1e-3, "it decays: {amplitude} m");
    // The limit caps it: at most 2 substeps is still unstable.
    let mut capped = oscillator(1, 2);
    let grows = late_amplitude(&mut capped, 120);
    assert_eq!(capped.last_substeps(), 2);
    assert!(grows > 1.0, "{grows} m");
}

#[test]
fn the_embedded_scenes_rarely_split_their_frames() {
    for name in [
        SceneName::Cholecystectomy,
        SceneName::Liver,
        SceneName::Beam,
    ] {
        let mut scene = build_scene(name, None).expect("builds");
        let n = scene.world().settings().substeps;
        let (mut split, mut most, frames) = (0, n, scene.frames());
        for _ in 0..frames {
            let t = scene.world().time() + f64::from(scene.world().settings().frame_dt);
            scene.drive(t);
            scene.world_mut().step();
            let taken = scene.world().last_substeps();
            assert!(taken >= n);
            if taken > n {
                split += 1;
                most = most.max(taken);
            }
            assert!(scene.world().faults().is_empty(), "{}", name.as_str());
        }
        println!(
            "{}: {split} of {frames} frames split (at most {most} substeps, {n} asked)",
            name.as_str()
        );
    }
}

/// How the one spring of [`damped`] is damped.
#[derive(Clone, Copy, Debug)]
enum Damping {
    /// Its dashpot `b1`, solved implicitly (`Dashpot::Implicit`).
    ImplicitDashpot,
    /// Its dashpot `b1`, as an explicit force (`Dashpot::Explicit`).
    ExplicitDashpot,
    /// Node damping `b0`.
    Node,
}

/// The issue's scene: node 0 pinned (1 kg), node 1 of 1 g on a linear spring, no
/// gravity, one substep and one sweep at 1/60 s unless `substeps` says otherwise;
/// `b` (N·s/m) damps it as `how` says; released 0.1 mm stretched.
fn damped(k: f32, b: f32, how: Damping, substeps: u32, max_substeps: u32) -> World {
    let material = Material {
        k1: 0.0,
        k2: k,
        b1: if matches!(how, Damping::Node) { 0.0 } else { b },
        b0: if matches!(how, Damping::Node) { b } else { 0.0 },
        maxwell_stiffness: 0.0,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    };
    let mut scene = SceneBuilder::new();
    let body = scene.custom(
        "one spring",
        &[Vec3::ZERO, Vec3::new(0.01, 0.0, 0.0)],
        &[1.0, 1e-3],
        &[[0, 1]],
        &material,
    );
    scene.pin(body, &[0]);
    scene.settings(SolverSettings {
        frame_dt: FRAME,
        substeps,
        iterations: 1,
        gravity: Vec3::ZERO,
        dashpot: if matches!(how, Damping::ExplicitDashpot) {
            Dashpot::Explicit
        } else {
            Dashpot::Implicit
        },
        max_substeps,
        ..SolverSettings::default()
    });
    let (mut world, _) = scene.build().expect("valid");
    world
        .set_positions(&[Vec3::ZERO, Vec3::new(0.0101, 0.0, 0.0)])
        .expect("two nodes");
    world
}

/// The spectral radius of one substep `[[1 − θ², p], [−θ², p]]` (f64).
fn radius(theta2: f64, p: f64) -> f64 {
    let (t, d) = (1.0 - theta2 + p, p);
    let disc = t * t - 4.0 * d;
    if disc >= 0.0 {
        ((t.abs() + disc.sqrt()) / 2.0).abs()
    } else {
        d.sqrt()
    }
}

/// `p` of the one-mass substep at `n` substeps for damping `c = Δt b / m` at one.
fn p_of(how: Damping, c: f64, n: u32) -> f64 {
    let c = c / f64::from(n);
    match how {
        Damping::ImplicitDashpot | Damping::Node => 1.0 / (1.0 + c),
        Damping::ExplicitDashpot => 1.0 - c,
    }
}

/// The amplitude (m) over the last 20 frames of a fixed-substep run long enough for
/// the predicted radius to grow or shrink the start by 1e3.
fn fixed_run_amplitude(k: f32, b: f32, how: Damping, n: u32, rho: f64) -> f32 {
    let mut w = damped(k, b, how, n, n);
    unguarded(&mut w);
    let substeps_needed = (3.0 * std::f64::consts::LN_10 / rho.ln().abs()).ceil();
    let frames = ((substeps_needed / f64::from(n)).ceil() as usize).clamp(40, 20_000);
    let mut worst = 0.0_f32;
    for f in 0..frames {
        w.step();
        if f + 20 >= frames {
            let d = (w.positions()[1].x - 0.01).abs();
            worst = worst.max(if d.is_finite() { d } else { f32::INFINITY });
        }
    }
    worst
}

#[test]
fn the_substeps_it_takes_are_the_fewest_that_decay_over_the_damping_range() {
    // k/m = 3e5 /s²: Δt² k/m = 83 at one substep, so every damping needs several.
    let (k, m) = (300.0_f32, 1e-3_f64);
    let dt = f64::from(FRAME);
    let theta2 = dt * dt * f64::from(k) / m;
    let ratios = [0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0];
    for how in [
        Damping::ImplicitDashpot,
        Damping::Node,
        Damping::ExplicitDashpot,
    ] {
        for c in ratios {
            let b = (c * m / dt) as f32;
            let mut w = damped(k, b, how, 1, viscera::DEFAULT_MAX_SUBSTEPS);
            w.step();
            let n = w.last_substeps();
            assert!(n > 1, "{how:?} Δt b/m = {c}: the frame needs splitting");
            let rho = |n: u32| radius(theta2 / f64::from(n * n), p_of(how, c, n));
            let (inside, outside) = (rho(n), rho(n - 1));
            let a_in = fixed_run_amplitude(k, b, how, n, inside);
            let a_out = fixed_run_amplitude(k, b, how, n - 1, outside);
            println!(
                "{how:?} Δt b/m = {c:>6}: takes {n:>3} substeps (radius {inside:.5}: {a_in:.2e} m); \
                 {} substeps: radius {outside:.5}, {a_out:.2e} m",
                n - 1
            );
            assert!(
                a_in < 1e-5,
                "{how:?} Δt b/m = {c}: at the {n} substeps it takes the spring decays ({a_in} m from 1e-4)"
            );
            assert!(
                a_out > 1e-3,
                "{how:?} Δt b/m = {c}: at one fewer ({}) it grows ({a_out} m from 1e-4)",
                n - 1
            );
        }
    }
}

#[test]
fn the_issue_scene_is_split_and_settles_for_both_dampings() {
    // The reproduction of issue 13: k2 = 12.96 N/m on a 1 g node, b1 = 0.6 or
    // b0 = 0.6 N·s/m (Δt b/m = 10 at one substep). One substep is past the damped
    // bound (Δt² k/m = 3.6 > 2 (1 + 1/11)); the old bound (4 + 2 Δt b/m) let it run.
    for how in [Damping::ImplicitDashpot, Damping::Node] {
        let mut w = damped(12.96, 0.6, how, 1, viscera::DEFAULT_MAX_SUBSTEPS);
        let mut worst = 0.0_f32;
        for _ in 0..40 {
            w.step();
            assert_eq!(w.last_substeps(), 2, "{how:?}");
            worst = worst.max((w.positions()[1].x - 0.01).abs());
        }
        assert!(w.faults().is_empty() && w.fault_count() == 0, "{how:?}");
        assert!(
            worst <= 1.0001e-4,
            "{how:?}: never past its start, {worst} m"
        );
        assert!(
            w.kinetic_energy() < 1e-12,
            "{how:?}: {} J",
            w.kinetic_energy()
        );
    }
}

/// Frames until the first fault, the largest displacement (m) before it and the
/// faults reported in `frames` frames.
fn run_to_fault(w: &mut World, frames: usize) -> (Option<usize>, f32, u64) {
    let (mut first, mut peak) = (None, 0.0_f32);
    for f in 1..=frames {
        w.step();
        if first.is_none() && !w.faults().is_empty() {
            println!("  first fault at frame {f}: {}", w.faults()[0]);
            first = Some(f);
        }
        if first.is_none() {
            peak = peak.max((w.positions()[1].x - 0.01).abs());
        }
    }
    (first, peak, w.fault_count())
}

#[test]
fn without_adaptive_substepping_the_runaway_is_caught_by_its_energy() {
    // The issue scene at one substep (adaptive substepping off): it grows 2.5-fold a
    // frame. The speed bound alone catches it when the node is already metres away;
    // the energy check catches it within a few frames, still near its anchor.
    for how in [Damping::ImplicitDashpot, Damping::Node] {
        let mut control = damped(12.96, 0.6, how, 1, 1);
        control.set_energy_guard(None).expect("off is valid");
        let (c_first, c_peak, _) = run_to_fault(&mut control, 40);
        let mut w = damped(12.96, 0.6, how, 1, 1);
        let (first, peak, count) = run_to_fault(&mut w, 40);
        println!("{how:?}: speed bound alone: first fault {c_first:?}, {c_peak:.2e} m before it; with the energy check: {first:?}, {peak:.2e} m, {count} faults");
        let first = first.unwrap_or_else(|| panic!("{how:?}: no fault"));
        assert!(matches!(
            w.faults().first().map(|f| f.kind),
            Some(viscera::FaultKind::EnergyGrowth { .. })
        ));
        assert!(
            c_first.is_none_or(|c| first < c),
            "{how:?}: earlier than the speed bound"
        );
        assert!(
            peak < 1e-3,
            "{how:?}: caught within 1 mm of its start ({peak} m)"
        );
        assert!(
            count >= 30,
            "{how:?}: reported every frame it would grow ({count})"
        );
    }
}

#[test]
fn a_slow_finite_runaway_is_reported_and_held() {
    // Just past the damped bound (Δt² k/m = 2.2 > 2 (1 + 1/11)): it grows by 2 % a
    // frame and stays far below the speed bound. Without the energy check nothing is
    // reported while it rings out to centimetres; with it, it is reported and held.
    let (k, b) = (7.92, 0.6);
    let mut control = damped(k, b, Damping::ImplicitDashpot, 1, 1);
    control.set_energy_guard(None).expect("off is valid");
    let (c_first, c_peak, c_count) = run_to_fault(&mut control, 400);
    println!("without the energy check: {c_count} faults, {c_peak:.3e} m");
    assert!(
        c_first.is_none() && c_count == 0,
        "the speed bound misses it"
    );
    assert!(c_peak > 0.01, "it grows past 1 cm ({c_peak} m)");
    let mut w = damped(k, b, Damping::ImplicitDashpot, 1, 1);
    let (first, peak, count) = run_to_fault(&mut w, 400);
    let worst = (w.positions()[1].x - 0.01).abs();
    println!("with it: first fault at {first:?}, {peak:.3e} m before it, {count} faults, {worst:.3e} m at the end");
    assert!(first.is_some(), "reported");
    assert!(
        peak < 5e-4 && worst < 5e-4,
        "held within 0.5 mm ({peak}, {worst} m)"
    );
}

/// The largest speed (m/s) of any movable node.
fn top_speed(w: &World) -> f32 {
    let n = w.nodes();
    n.velocities
        .iter()
        .zip(&n.inv_masses)
        .filter(|(_, &im)| im > 0.0)
        .map(|(v, _)| v.length())
        .fold(0.0, f32::max)
}

#[test]
fn the_liver_scene_jitters_at_its_fixed_substeps_and_settles_when_split() {
    // The embedded liver (light nodes, heavy implicit dashpots): past the damped
    // bound at its 8 substeps. Fixed at 8, its nodes ring at metres per second while
    // the load holds; with adaptive substepping they settle. The load is on for the
    // whole run (ramped in over 0.5 s); speeds are read from 1.5 s to 2 s.
    let mut top = Vec::new();
    for cap in [8, viscera::DEFAULT_MAX_SUBSTEPS] {
        let mut scene = build_scene(SceneName::Liver, None).expect("builds");
        let st = SolverSettings {
            max_substeps: cap,
            ..*scene.world().settings()
        };
        scene.world_mut().set_settings(st).expect("valid");
        let (mut worst, mut most) = (0.0_f32, 0);
        for f in 0..scene.frames() {
            let t = scene.world().time() + f64::from(scene.world().settings().frame_dt);
            scene.drive(t);
            scene.world_mut().step();
            most = most.max(scene.world().last_substeps());
            if f >= 90 {
                worst = worst.max(top_speed(scene.world()));
            }
        }
        println!(
            "max_substeps {cap}: top speed over 1.5-2 s {worst:.4} m/s, at most {most} substeps"
        );
        top.push(worst);
    }
    assert!(top[0] > 0.3, "fixed at 8 it jitters: {} m/s", top[0]);
    assert!(top[1] < 2e-3, "split, it settles: {} m/s", top[1]);
}
