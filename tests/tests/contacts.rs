//! Contact response: a sphere dropped on a triangle surface comes to rest on it
//! (penetration under 1 % of its radius), a soft cube dropped on a plane rests without
//! sinking or jitter, and two bodies pressed together do not pass through each other.

use viscera::geometry::collide::closest_point_on_triangle;
use viscera::geometry::procedural::box_tets;
use viscera::glam::Vec3;
use viscera::{Collision, Material, SceneBuilder, SolverSettings};

fn floor(scene: &mut SceneBuilder) {
    // A pinned slab whose top face (z = 0) is the triangle surface.
    let slab = box_tets(
        Vec3::new(-0.05, -0.05, -0.01),
        Vec3::new(0.1, 0.1, 0.01),
        [5, 5, 1],
    );
    let b = scene.solid("floor", &slab, &Material::soft_tissue());
    scene.pin_where(b, |_| true);
    scene.collide(b, Collision::surface(0.0));
}

#[test]
fn sphere_rests_on_a_triangle_surface() {
    let r = 0.01_f32;
    let mut scene = SceneBuilder::new();
    floor(&mut scene);
    let m = Material {
        b0: 0.05,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    };
    // Off the triangles' vertices and edges on purpose: (7, 3) mm inside a cell.
    let ball = scene.custom("ball", &[Vec3::new(0.007, 0.003, 0.05)], &[0.01], &[], &m);
    scene.collide(ball, Collision::spheres(vec![(0, r)]));
    scene.settings(SolverSettings::default());
    let (mut world, _) = scene.build().expect("valid");
    let ball_node = world.bodies()[1].nodes.start as usize;
    let mut lowest = f32::MAX;
    for _ in 0..180 {
        world.step();
        lowest = lowest.min(world.positions()[ball_node].z);
    }
    let z = world.positions()[ball_node].z;
    let pen = r - z;
    println!(
        "rest height {z:.6} m (radius {r}), lowest {lowest:.6}, speed {:.2e}",
        world.nodes().velocities[ball_node].length()
    );
    assert!(
        pen.abs() < 0.01 * r,
        "rests on the surface: penetration {pen} m"
    );
    assert!(
        r - lowest < 0.01 * r,
        "never sank more than 1% of r: {}",
        r - lowest
    );
    assert!(
        world.nodes().velocities[ball_node].length() < 1e-3,
        "at rest"
    );
}

#[test]
fn soft_cube_rests_on_a_plane_without_sinking_or_jitter() {
    let mesh = box_tets(Vec3::new(-0.01, -0.01, 0.005), Vec3::splat(0.02), [4, 4, 4]);
    // Linear springs: the cubic law's zero stiffness at rest would keep the cube
    // creeping for seconds, which is not what this test is about.
    let soft = Material {
        k1: 0.0,
        k2: 20.0,
        b0: 0.02,
        ..Material::soft_tissue()
    };
    let mut scene = SceneBuilder::new();
    scene.solid("cube", &mesh, &soft);
    scene.plane(Vec3::Z, 0.0, 0.0);
    // Enough substeps for the 5 mm cells' explicit stability bound, with the
    // dashpots narrowing it (docs/model.md, section 6).
    scene.settings(SolverSettings {
        substeps: 48,
        ..SolverSettings::default()
    });
    let (mut world, report) = scene.build().expect("valid");
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    for _ in 0..240 {
        world.step();
    }
    let before = world.positions().to_vec();
    for _ in 0..30 {
        world.step();
    }
    let lowest = world
        .positions()
        .iter()
        .map(|p| p.z)
        .fold(f32::MAX, f32::min);
    let moved = world
        .positions()
        .iter()
        .zip(&before)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f32::max);
    println!("lowest z {lowest:.3e} m, largest motion over the last 0.5 s {moved:.3e} m");
    assert!(lowest > -1e-5, "does not sink into the plane: {lowest}");
    assert!(moved < 1e-4, "no jitter at rest: {moved} m");
}

#[test]
fn bodies_pressed_together_do_not_pass_through() {
    let soft = Material::soft_tissue();
    let lower = box_tets(
        Vec3::new(-0.02, -0.02, 0.0),
        Vec3::new(0.04, 0.04, 0.02),
        [4, 4, 2],
    );
    let upper = box_tets(
        Vec3::new(-0.01, -0.01, 0.0215),
        Vec3::new(0.02, 0.02, 0.02),
        [2, 2, 2],
    );
    let mut scene = SceneBuilder::new();
    let a = scene.solid("lower", &lower, &soft);
    scene.pin_where(a, |p| p.z < 1e-6);
    let b = scene.solid("upper", &upper, &soft);
    scene.collide(a, Collision::surface(0.001));
    scene.collide(b, Collision::surface(0.001));
    let top: Vec<u32> = (0..upper.positions.len() as u32)
        .filter(|&i| upper.positions[i as usize].z > 0.0415 - 1e-6)
        .collect();
    let ids: Vec<_> = top
        .iter()
        .map(|&i| scene.attach(b, i, upper.positions[i as usize], 0.0))
        .collect();
    let (mut world, _) = scene.build().expect("valid");
    let mut worst = 0.0_f32;
    for f in 1..=120 {
        // Press the upper body's top 15 mm down over 1 s, then hold.
        let d = 0.015 * (f as f32 / 60.0).min(1.0);
        for (k, &i) in top.iter().enumerate() {
            world
                .set_attachment_target(ids[k], upper.positions[i as usize] - Vec3::Z * d)
                .expect("exists");
        }
        world.step();
        worst = worst.max(world.contact_stats().max_penetration);
    }
    // Independently of the contact list: no node of the upper body lies inside the
    // lower body, by its signed distance to the lower body's surface (brute force).
    let x = world.positions();
    let (lb, ub) = (&world.bodies()[0], &world.bodies()[1]);
    let mut deepest_inside = 0.0_f32;
    for i in ub.nodes.clone() {
        let p = x[i as usize];
        let (mut best, mut signed) = (f32::MAX, 0.0_f32);
        for t in &lb.surface {
            let [a, b, c] = t.map(|k| x[k as usize]);
            let (q, _) = closest_point_on_triangle(p, a, b, c);
            let d = (p - q).length();
            if d < best {
                best = d;
                let n = (b - a).cross(c - a);
                signed = if (p - q).dot(n) < 0.0 { -d } else { d };
            }
        }
        deepest_inside = deepest_inside.max(-signed);
    }
    let lowest = ub
        .nodes
        .clone()
        .map(|i| x[i as usize].z)
        .fold(f32::MAX, f32::min);
    println!("deepest contact penetration {worst:.3e} m, deepest node inside {deepest_inside:.3e} m, lowest upper node {lowest:.4} m");
    assert!(worst < 0.002, "deepest penetration {worst} m");
    assert!(
        deepest_inside < 0.002,
        "no node of the upper body inside the lower one: {deepest_inside} m"
    );
    assert!(lowest > 0.005, "pressed in, not through: {lowest}");
}

#[test]
fn sphere_rests_on_a_plane_at_its_radius() {
    let r = 0.008_f32;
    let m = Material {
        b0: 0.05,
        strain_limit: None,
        volume_compliance: None,
        ..Material::soft_tissue()
    };
    let mut scene = SceneBuilder::new();
    let ball = scene.custom("ball", &[Vec3::new(0.0, 0.0, 0.03)], &[0.01], &[], &m);
    scene.collide(ball, Collision::spheres(vec![(0, r)]));
    scene.plane(Vec3::Z, 0.0, 0.0);
    let (mut world, _) = scene.build().expect("valid");
    for _ in 0..180 {
        world.step();
    }
    let z = world.positions()[0].z;
    println!("rest height {z:.6} m for radius {r}");
    assert!(
        (z - r).abs() < 0.01 * r,
        "sphere-plane contact at the radius: {z}"
    );
    assert!(world.violations().plane < 0.01 * r);
}

/// The broad phase's group culling (primitives far from every other body left out of
/// the hash) finds exactly the pairs the unculled hash finds, frame after frame of the
/// cholecystectomy script (tool contacts, the two organs pressed together).
#[test]
fn group_culling_finds_the_same_pairs() {
    let mut s = viscera::scenes::DefaultScene::new();
    let mut checked = 0;
    let mut nonempty = 0;
    for f in 0..300 {
        s.drive((f + 1) as f64 / 60.0);
        s.world.step();
        if f % 10 != 0 {
            continue;
        }
        let dt = s.world.settings().frame_dt;
        let mut on = s.world.system().clone();
        let mut off = on.clone();
        off.no_group_culling = true;
        on.broad_phase(dt);
        off.broad_phase(dt);
        let pairs = |c: &viscera::constraints::Contacts| {
            c.kinds
                .iter()
                .zip(&c.a)
                .zip(&c.b)
                .map(|((k, a), b)| (format!("{k:?}"), *a, *b))
                .collect::<Vec<_>>()
        };
        let (p_on, p_off) = (pairs(&on.contacts), pairs(&off.contacts));
        assert_eq!(p_on, p_off, "frame {f}");
        let culled = on.sphere_boxes.iter().filter(|b| !b.is_valid()).count();
        assert!(culled > 0, "frame {f}: nothing culled");
        nonempty += usize::from(!p_on.is_empty());
        checked += 1;
    }
    assert_eq!(checked, 30);
    assert!(nonempty > 5, "only {nonempty} frames with candidate pairs");
}
