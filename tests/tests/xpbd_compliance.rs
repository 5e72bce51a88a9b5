//! XPBD compliance: a mass hanging on a compliant attachment settles at extension
//! α·m·g, and the settled extension does not depend on iterations or substeps (λ is
//! kept across the iterations of a substep).

use viscera::glam::Vec3;
use viscera::{Material, SceneBuilder, SolverSettings};

const MASS: f32 = 0.05; // kg
const ALPHA: f32 = 0.01; // m/N: stiffness 100 N/m
const G: f32 = 9.81;

fn settled_extension(substeps: u32, iterations: u32) -> f32 {
    let material = Material {
        b0: 0.5,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    };
    let mut scene = SceneBuilder::new();
    let b = scene.custom("bob", &[Vec3::ZERO], &[MASS], &[], &material);
    scene.attach(b, 0, Vec3::ZERO, ALPHA);
    scene.settings(SolverSettings {
        frame_dt: 1.0 / 60.0,
        substeps,
        iterations,
        gravity: Vec3::new(0.0, 0.0, -G),
        ..SolverSettings::default()
    });
    let (mut world, _) = scene.build().expect("valid");
    for _ in 0..600 {
        world.step();
    }
    -world.positions()[0].z
}

#[test]
fn hanging_mass_settles_at_alpha_m_g() {
    let want = ALPHA * MASS * G;
    let got = settled_extension(4, 5);
    println!("extension {got:.6} m, alpha m g = {want:.6} m");
    assert!((got - want).abs() < 0.01 * want, "{got} vs {want}");
}

#[test]
fn extension_independent_of_iterations_and_substeps() {
    let base = settled_extension(4, 5);
    let many_iterations = settled_extension(4, 50);
    let double_substeps = settled_extension(8, 5);
    for (what, v) in [
        ("50 iterations", many_iterations),
        ("8 substeps", double_substeps),
    ] {
        let change = (v - base).abs() / base;
        println!("{what}: {v:.6} m ({:.4}% change)", 100.0 * change);
        assert!(change < 0.01, "{what}: {v} vs {base}");
    }
}

#[test]
fn reaction_force_carries_the_weight() {
    // The attachment holds the bob: the force on the holder is the bob's weight.
    let material = Material {
        b0: 0.5,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    };
    let mut scene = SceneBuilder::new();
    let b = scene.custom("bob", &[Vec3::ZERO], &[MASS], &[], &material);
    let a = scene.attach(b, 0, Vec3::ZERO, ALPHA);
    scene.settings(SolverSettings::default());
    let (mut world, _) = scene.build().expect("valid");
    for _ in 0..600 {
        world.step();
    }
    let f = world.attachment_force(a);
    let w = MASS * G;
    println!("holder force {f:?}, weight {w}");
    assert!(
        (f.z + w).abs() < 0.01 * w,
        "force on the holder points down with the weight"
    );
    assert!(f.x.abs() < 1e-6 && f.y.abs() < 1e-6);
}
