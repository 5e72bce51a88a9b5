//! Coulomb friction on contacts: a sphere on a 20° incline stays put when μ_s exceeds
//! tan 20°, and slides with the analytical acceleration g (sin θ − μ_k cos θ) when it
//! does not (frictionless: g sin θ).

use viscera::geometry::procedural::box_tets;
use viscera::glam::{Quat, Vec3};
use viscera::{Collision, ContactParams, Material, SceneBuilder, SolverSettings};

const THETA: f32 = 20.0 * std::f32::consts::PI / 180.0;
const R: f32 = 0.005;

/// Distance travelled down the slope after `seconds`, from rest.
fn slide(mu_s: f32, mu_k: f32, seconds: f32) -> f32 {
    let rot = Quat::from_rotation_y(THETA);
    let mut slab = box_tets(
        Vec3::new(-0.3, -0.05, -0.01),
        Vec3::new(0.6, 0.1, 0.01),
        [12, 2, 1],
    );
    for p in &mut slab.positions {
        *p = rot * *p;
    }
    let up = rot * Vec3::Z;
    let mut scene = SceneBuilder::new();
    let floor = scene.solid("incline", &slab, &Material::soft_tissue());
    scene.pin_where(floor, |_| true);
    scene.collide(floor, Collision::surface(0.0));
    let m = Material {
        b0: 0.0,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    };
    // On the surface, off the triangles' edges.
    let start = rot * Vec3::new(0.013, 0.007, 0.0) + up * R;
    let ball = scene.custom("ball", &[start], &[0.01], &[], &m);
    scene.collide(ball, Collision::spheres(vec![(0, R)]));
    scene.contact_params(ContactParams {
        compliance: 0.0,
        static_friction: mu_s,
        dynamic_friction: mu_k,
    });
    scene.settings(SolverSettings {
        frame_dt: 1.0 / 600.0,
        substeps: 2,
        iterations: 4,
        ..SolverSettings::default()
    });
    let (mut world, _) = scene.build().expect("valid");
    let node = world.bodies()[1].nodes.start as usize;
    for _ in 0..(seconds * 600.0).round() as usize {
        world.step();
    }
    let down = rot * Vec3::X; // x of the incline's frame: +x points downhill for +θ about y
    (world.positions()[node] - start).dot(down)
}

#[test]
fn static_friction_holds_on_the_incline() {
    let s = slide(0.6, 0.5, 0.3);
    println!(
        "moved {s:.3e} m in 0.3 s with mu_s = 0.6 > tan 20° = {:.3}",
        THETA.tan()
    );
    assert!(s.abs() < 1e-4, "held by static friction: {s}");
}

#[test]
fn sliding_matches_the_analytical_acceleration() {
    let g = 9.81_f32;
    for (mu_s, mu_k) in [(0.0_f32, 0.0_f32), (0.25, 0.2)] {
        let t = 0.2;
        let s = slide(mu_s, mu_k, t);
        let a = 2.0 * s / (t * t);
        let want = g * (THETA.sin() - mu_k * THETA.cos());
        println!("mu_k = {mu_k}: acceleration {a:.3} m/s², analytical {want:.3} m/s²");
        assert!(
            (a - want).abs() < 0.05 * want,
            "mu_k = {mu_k}: {a} vs {want}"
        );
    }
}
