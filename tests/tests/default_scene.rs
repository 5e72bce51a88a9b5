//! The embedded default scene builds at the seed's size, runs its script without
//! non-finite values, keeps its organs' volumes, and its supports carry its weight.

use viscera::glam::Vec3;
use viscera::scenes::DefaultScene;
use viscera::{NodeId, NodeKind};

#[test]
fn default_scene_runs_and_keeps_volume() {
    let mut scene = DefaultScene::new();
    let n = scene.world.nodes().len();
    assert!((550..=800).contains(&n), "about 650 nodes: {n}");
    let mut worst = 0.0_f64;
    for _ in 0..scene.frames {
        let t = scene.world.time() + f64::from(scene.world.settings().frame_dt);
        scene.drive(t);
        scene.world.step();
        for b in 0..2 {
            worst = worst.max((scene.world.volume_ratio(b) - 1.0).abs());
        }
    }
    assert!(scene.world.positions().iter().all(|p| p.is_finite()));
    println!("max volume error {:.3}%", 100.0 * worst);
    assert!(worst < 0.02, "volumes within 2%: {worst}");
    // The grasp moved the fundus: the attachments carry load.
    let pull: Vec3 = scene
        .grasp
        .iter()
        .map(|a| scene.world.attachment_force(*a))
        .sum();
    assert!(pull.length() > 1e-3, "grasp force {pull:?}");
}

#[test]
fn supports_carry_the_weight_at_rest() {
    // Without the grasp, once settled, the pinned nodes' reactions balance gravity on
    // every node of the scene: Σ reaction = −Σ m g.
    let mut scene = DefaultScene::new();
    for id in scene.grasp.clone() {
        scene
            .world
            .set_attachment_active(id, false)
            .expect("attachment exists");
    }
    for _ in 0..600 {
        scene.world.step();
    }
    let w = &scene.world;
    let nodes = w.nodes();
    for body in w.bodies() {
        let held: Vec<NodeId> = body
            .nodes
            .clone()
            .filter(|&i| nodes.kinds[i as usize] == NodeKind::Pinned)
            .map(NodeId)
            .collect();
        let reaction = w.reaction_force(&held);
        let weight: f32 = body
            .nodes
            .clone()
            .map(|i| nodes.masses[i as usize])
            .sum::<f32>()
            * 9.81;
        println!("{}: reaction {reaction:?}, weight {weight} N", body.name);
        assert!(
            (reaction.z - weight).abs() < 0.01 * weight,
            "{}: vertical reaction {} vs weight {weight}",
            body.name,
            reaction.z
        );
        assert!(reaction.x.abs() < 0.01 * weight && reaction.y.abs() < 0.01 * weight);
    }
    let _ = Vec3::ZERO;
}
