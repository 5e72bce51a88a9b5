//! The embedded scenes build by name at their default size and at a requested node
//! count (within 15 % of it), step without non-finite values, and do what their docs
//! say: the liver's pinned nodes stay put while its left lobe is pulled, the beam
//! sags, the cholecystectomy splits a request 450 : 200.

use viscera::scenes::{build_scene, liver, split_nodes, EmbeddedScene, SceneError, SceneName};
use viscera::{NodeId, NodeKind};

fn step(scene: &mut EmbeddedScene, frames: usize) {
    for _ in 0..frames {
        scene.advance();
    }
    assert!(
        scene.world().positions().iter().all(|p| p.is_finite()),
        "{}: non-finite positions",
        scene.name()
    );
}

fn within(actual: usize, requested: usize, tolerance: f64) -> bool {
    (actual as f64 / requested as f64 - 1.0).abs() <= tolerance
}

#[test]
fn names_parse_and_print() {
    for name in SceneName::ALL {
        assert_eq!(name.as_str().parse::<SceneName>(), Ok(name));
        assert_eq!(name.to_string(), name.as_str());
    }
    assert_eq!(SceneName::default(), SceneName::Cholecystectomy);
    assert!(matches!(
        "kidney".parse::<SceneName>(),
        Err(SceneError::UnknownName(_))
    ));
}

#[test]
fn every_scene_builds_at_its_default_and_a_requested_size() {
    for name in SceneName::ALL {
        let mut scene = build_scene(name, None).expect("default build");
        assert_eq!(scene.name(), name);
        let n = scene.tissue_nodes();
        assert!(
            within(n, name.default_nodes(), 0.15),
            "{name}: {n} nodes at the default {}",
            name.default_nodes()
        );
        step(&mut scene, 10);
        assert_eq!(scene.world().frame(), 10);
        for requested in [400, 2500] {
            let mut scene = build_scene(name, Some(requested)).expect("requested build");
            let n = scene.tissue_nodes();
            println!("{name}: {requested} requested, {n} built");
            assert!(
                within(n, requested, 0.15),
                "{name}: {n} nodes for {requested}"
            );
            step(&mut scene, 10);
        }
    }
}

#[test]
fn out_of_range_requests_are_errors() {
    for name in SceneName::ALL {
        let (min, max) = name.node_range();
        for n in [min - 1, max + 1] {
            assert!(
                matches!(
                    build_scene(name, Some(n)),
                    Err(SceneError::NodesOutOfRange { nodes, .. }) if nodes == n
                ),
                "{name}: {n} nodes"
            );
        }
    }
}

#[test]
fn cholecystectomy_splits_the_request() {
    assert_eq!(split_nodes(650), (450, 200));
    assert_eq!(split_nodes(1300), (900, 400));
    let EmbeddedScene::Cholecystectomy(s) =
        build_scene(SceneName::Cholecystectomy, Some(1300)).unwrap()
    else {
        panic!("not the cholecystectomy");
    };
    let b = s.world.bodies();
    let (l, g) = (b[0].node_count(), b[1].node_count());
    assert!(within(l, 900, 0.15) && within(g, 400, 0.15), "{l} + {g}");
}

#[test]
fn liver_pinned_nodes_stay_while_the_lobe_is_pulled() {
    let EmbeddedScene::Liver(mut s) = build_scene(SceneName::Liver, Some(1500)).unwrap() else {
        panic!("not the liver");
    };
    let kinds = &s.world.nodes().kinds;
    assert!(!s.pinned.is_empty() && !s.patch.is_empty());
    assert!(s
        .pinned
        .iter()
        .all(|n| kinds[n.0 as usize] == NodeKind::Pinned));
    assert!(s
        .patch
        .iter()
        .all(|n| kinds[n.0 as usize] == NodeKind::Dynamic));
    let start = s.world.positions().to_vec();
    let lobe_z = |w: &viscera::World, patch: &[NodeId]| {
        patch
            .iter()
            .map(|n| w.positions()[n.0 as usize].z)
            .sum::<f32>()
            / patch.len() as f32
    };
    let z0 = lobe_z(&s.world, &s.patch);
    // Frames 1–60: the pull ramps in over the first 0.5 s (30 frames), then holds.
    for f in 1..=60_u32 {
        let t = s.world.time() + f64::from(s.world.settings().frame_dt);
        s.drive(t);
        let total: glam::Vec3 = s
            .patch
            .iter()
            .map(|n| s.world.nodes().external_forces[n.0 as usize])
            .sum();
        let want = liver::LiverScene::pull_at(t);
        assert!(
            (total - want).length() < 1e-4,
            "frame {f}: {total} vs {want}"
        );
        if f >= 30 {
            assert!((total - liver::PULL).length() < 1e-4);
        }
        s.world.step();
    }
    let x = s.world.positions();
    assert!(x.iter().all(|p| p.is_finite()));
    for n in &s.pinned {
        let i = n.0 as usize;
        assert_eq!(
            x[i].to_array(),
            start[i].to_array(),
            "pinned node {i} moved"
        );
    }
    // The lobe's tip moves under gravity and the 1 N pull; the whole liver does not
    // fly off.
    let dz = lobe_z(&s.world, &s.patch) - z0;
    println!("left lobe tip moved {:.2} mm up", 1e3 * dz);
    let moved = dz.abs();
    assert!(moved > 1e-5 && moved < 0.05, "tip moved {moved} m");
}

#[test]
fn beam_sags_from_its_pinned_face() {
    let EmbeddedScene::Beam(mut s) = build_scene(SceneName::Beam, None).unwrap() else {
        panic!("not the beam");
    };
    assert_eq!(s.cells, [25, 4, 4]);
    assert_eq!(s.world.nodes().len(), 650);
    let start = s.world.positions().to_vec();
    for _ in 0..30 {
        s.drive(0.0);
        s.world.step();
    }
    let x = s.world.positions();
    for n in &s.pinned {
        assert_eq!(x[n.0 as usize].to_array(), start[n.0 as usize].to_array());
    }
    let sag = s.tip_sag();
    println!("tip sag after 0.5 s: {:.1} mm", 1e3 * sag);
    assert!(sag > 0.005, "the free end falls: {sag} m");
    assert!(s.world.volume_ratio(0) > 0.97 && s.world.volume_ratio(0) < 1.03);
}

#[test]
fn beam_cells_fit_large_requests() {
    use viscera::scenes::beam::beam_cells;
    for (n, cells) in [(650, [25, 4, 4]), (100_000, [136, 26, 26])] {
        assert_eq!(beam_cells(n), cells, "{n}");
    }
    for n in [100, 777, 5000, 33_333, 250_000, 1_000_000] {
        let [nx, ny, nz] = beam_cells(n);
        let count = ((nx + 1) * (ny + 1) * (nz + 1)) as usize;
        assert!(within(count, n, 0.03), "{n}: {count}");
    }
}
