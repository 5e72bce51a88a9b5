//! The Maxwell branch relaxes as the standard linear solid says: a spring held at a
//! fixed extension carries `k e0 + k_m e0 exp(−t/τ)`, `τ = η / k_m`.

use viscera::glam::Vec3;
use viscera::{Material, NodeId, SceneBuilder, SolverSettings};

#[test]
fn held_spring_relaxes_exponentially() {
    let (k, km, eta) = (20.0_f32, 30.0_f32, 3.0_f32); // tau = 0.1 s
    let tau = f64::from(eta / km);
    let e0 = 0.01_f32;
    let material = Material {
        k1: 0.0,
        k2: k,
        b1: 0.0,
        maxwell_stiffness: km,
        maxwell_viscosity: eta,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    };
    let rest = [Vec3::ZERO, Vec3::new(0.05, 0.0, 0.0)];
    let mut scene = SceneBuilder::new();
    let b = scene.custom("sls", &rest, &[0.01, 0.01], &[[0, 1]], &material);
    scene.pin(b, &[0]);
    scene.kinematic(b, &[1]);
    scene.settings(SolverSettings {
        frame_dt: 0.01,
        substeps: 50,
        iterations: 1,
        gravity: Vec3::ZERO,
        ..SolverSettings::default()
    });
    let (mut world, _) = scene.build().expect("valid");
    // Step the extension on at t = 0: the branch starts unrelaxed (q = 0).
    let held = Vec3::new(0.05 + e0, 0.0, 0.0);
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
    println!("max relative error {:.4}%", 100.0 * worst);
    assert!(
        worst < 0.01,
        "relaxation curve off by {:.3}% of the initial force",
        100.0 * worst
    );
}
