//! A single nonlinear viscoelastic spring with a mass follows the ODE it stands for:
//! the engine's trajectory stays within 0.5 % of the amplitude of an RK4 reference (f64,
//! tiny step), in both dashpot modes.

use viscera::glam::Vec3;
use viscera::{Dashpot, Material, SceneBuilder, SolverSettings};
use viscera_tests::rk4_step;

const M: f64 = 0.01; // kg
const K2: f64 = 10.0; // N/m
const E_STAR: f64 = 0.004; // m
const B1: f64 = 0.02; // N s/m
const B0: f64 = 0.005; // N s/m
const L0: f64 = 0.05; // m
const X0: f64 = 0.012; // initial extension, m (past e*, so both ranges are crossed)

fn k1() -> f64 {
    K2 / (3.0 * E_STAR * E_STAR)
}

/// The elastic law written out again in f64 for the reference.
fn f_el(e: f64) -> f64 {
    if e.abs() <= E_STAR {
        k1() * e * e * e
    } else {
        e.signum() * (k1() * E_STAR.powi(3) + K2 * (e.abs() - E_STAR))
    }
}

/// Reference: node at x (extension) with velocity v; spring to a fixed anchor.
fn reference(t_end: f64, samples: &[f64]) -> Vec<f64> {
    let f = |_t: f64, y: &[f64; 2]| [y[1], (-f_el(y[0]) - B1 * y[1] - B0 * y[1]) / M];
    let h = 1e-6;
    let mut y = [X0, 0.0];
    let mut t = 0.0;
    let mut out = Vec::new();
    let mut next = 0;
    while t < t_end + 0.5 * h && next < samples.len() {
        if t >= samples[next] - 0.5 * h {
            out.push(y[0]);
            next += 1;
        }
        y = rk4_step(&f, t, &y, h);
        t += h;
    }
    out
}

fn engine(dashpot: Dashpot, frames: usize) -> (Vec<f64>, Vec<f64>) {
    let material = Material {
        k1: k1() as f32,
        k2: K2 as f32,
        b1: B1 as f32,
        b0: B0 as f32,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    };
    let positions = [Vec3::ZERO, Vec3::new(L0 as f32, 0.0, 0.0)];
    let mut scene = SceneBuilder::new();
    let b = scene.custom("spring", &positions, &[1.0, M as f32], &[[0, 1]], &material);
    scene.pin(b, &[0]);
    scene.settings(SolverSettings {
        frame_dt: 0.01,
        substeps: 100,
        iterations: 1,
        gravity: Vec3::ZERO,
        dashpot,
        ..SolverSettings::default()
    });
    let (mut world, _) = scene.build().expect("valid");
    world
        .set_positions(&[Vec3::ZERO, Vec3::new((L0 + X0) as f32, 0.0, 0.0)])
        .expect("two nodes");
    let (mut t, mut x) = (vec![0.0], vec![X0]);
    for _ in 0..frames {
        world.step();
        t.push(world.time());
        x.push(f64::from(world.positions()[1].x) - L0);
    }
    (t, x)
}

fn check(dashpot: Dashpot) {
    let (t, x) = engine(dashpot, 100);
    let r = reference(*t.last().unwrap(), &t);
    assert_eq!(r.len(), x.len());
    let worst = x
        .iter()
        .zip(&r)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let rel = worst / X0;
    println!(
        "{dashpot:?}: max |x - x_ref| = {:.3e} m = {:.3}% of the amplitude",
        worst,
        100.0 * rel
    );
    // The reference must have moved: it oscillates through both ranges of the law.
    let min_ref = r.iter().copied().fold(f64::MAX, f64::min);
    assert!(
        min_ref < -E_STAR * 0.5,
        "reference swings back past rest: {min_ref}"
    );
    assert!(
        rel < 0.005,
        "trajectory error {:.3}% of the amplitude",
        100.0 * rel
    );
}

#[test]
fn explicit_dashpot_matches_rk4() {
    check(Dashpot::Explicit);
}

#[test]
fn implicit_dashpot_matches_rk4() {
    check(Dashpot::Implicit);
}
