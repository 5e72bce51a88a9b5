//! Lumped masses add up to density × volume (solids) and density × thickness × area
//! (hollow bodies); XPBD constraint damping damps without moving the equilibrium; the
//! violation observable measures what it says.

use viscera::geometry::procedural::{box_tets, icosphere};
use viscera::glam::Vec3;
use viscera::{Material, SceneBuilder, SolverSettings};

#[test]
fn lumped_masses_match_density_times_volume_or_area() {
    let mesh = box_tets(Vec3::ZERO, Vec3::new(0.03, 0.02, 0.01), [6, 4, 2]);
    let m = Material::liver();
    let sphere = icosphere(Vec3::new(0.1, 0.0, 0.0), 0.02, 3);
    let h = Material::gallbladder();
    let mut s = SceneBuilder::new();
    s.solid("box", &mesh, &m);
    s.hollow("sac", &sphere, &h);
    let (world, _) = s.build().expect("valid");
    let masses = &world.nodes().masses;
    let total = |b: usize| -> f64 {
        world.bodies()[b]
            .nodes
            .clone()
            .map(|i| f64::from(masses[i as usize]))
            .sum()
    };
    let want_box = f64::from(m.density) * 0.03 * 0.02 * 0.01;
    let want_sac = f64::from(h.density) * f64::from(h.thickness) * sphere.area();
    println!(
        "box {:.6e} kg (want {want_box:.6e}), sac {:.6e} kg (want {want_sac:.6e})",
        total(0),
        total(1)
    );
    assert!((total(0) - want_box).abs() < 1e-5 * want_box);
    assert!((total(1) - want_sac).abs() < 1e-5 * want_sac);
    // Corner nodes of the box carry less than interior ones.
    assert!(masses[0] < masses[world.bodies()[0].nodes.end as usize / 2]);
}

fn bob() -> (Vec<f32>, f32) {
    let material = Material {
        b0: 0.0,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    };
    let mut scene = SceneBuilder::new();
    let b = scene.custom("bob", &[Vec3::ZERO], &[0.05], &[], &material);
    scene.attach(b, 0, Vec3::ZERO, 0.01);
    scene.settings(SolverSettings::default());
    let (mut world, _) = scene.build().expect("valid");
    let mut z = Vec::new();
    for _ in 0..240 {
        world.step();
        z.push(world.positions()[0].z);
    }
    let v = world.violations().attachment;
    (z, v)
}

#[test]
fn violation_reports_the_attachment_stretch() {
    let (z, v) = bob();
    let last = *z.last().unwrap();
    assert!(
        (v - last.abs()).abs() < 1e-6,
        "violation {v} vs distance {}",
        last.abs()
    );
}

#[test]
fn constraint_damping_damps_but_keeps_the_equilibrium() {
    // A cube's tet volumes and strain limits with and without constraint damping
    // (β chosen so that γ = α β / Δt is about 10 for the tets), sagging under gravity
    // onto its pinned base: the damped run has less kinetic energy early and the same
    // settled shape.
    let run = |beta: f32| {
        let mesh = box_tets(Vec3::ZERO, Vec3::splat(0.03), [3, 3, 3]);
        // Linear springs: the cubic law has no stiffness at rest, and a cube of them
        // has many equilibria under its own weight, so the paths would decide.
        let m = Material {
            k1: 0.0,
            b0: 0.001,
            b1: 0.0,
            constraint_damping: beta,
            ..Material::soft_tissue()
        };
        let mut s = SceneBuilder::new();
        let c = s.solid("cube", &mesh, &m);
        s.pin_where(c, |p| p.z < 1e-6);
        let (mut w, _) = s.build().expect("valid");
        let mut ke = 0.0;
        for f in 0..600 {
            w.step();
            if (10..60).contains(&f) {
                ke += w.kinetic_energy();
            }
        }
        let top = w.positions().iter().map(|p| p.z).fold(f32::MIN, f32::max);
        (ke, top)
    };
    let (ke0, top0) = run(0.0);
    let (ke1, top1) = run(2.0e7);
    println!("undamped: ke {ke0:.3e}, top {top0:.6}; damped: ke {ke1:.3e}, top {top1:.6}");
    assert!(ke1 < 0.9 * ke0, "damping removes energy: {ke1} vs {ke0}");
    assert!(
        (top1 - top0).abs() < 2e-4,
        "same settled height: {top1} vs {top0}"
    );
}
