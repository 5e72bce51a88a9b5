//! Fault containment: an island driven into a runaway is restored to its last good
//! state every frame and reported, the step never hands out a non-finite value, and
//! the other islands compute exactly what they would have computed without it.

use viscera::geometry::procedural::box_tets;
use viscera::glam::Vec3;
use viscera::{FaultKind, Material, NodeId, SceneBuilder, SolverSettings, World};

/// Two boxes side by side, 10 cm apart, each pinned on its `x = min` face: two
/// islands (each large enough not to be merged with the other). `with_a` leaves the
/// first box out, so the second can be stepped alone.
fn boxes(with_a: bool) -> (World, Option<u32>) {
    let mut scene = SceneBuilder::new();
    let cells = [6, 4, 4];
    let size = Vec3::new(0.06, 0.04, 0.04);
    let mut a_node = None;
    for (k, x0) in [(0, 0.0_f32), (1, 0.1)] {
        if k == 0 && !with_a {
            continue;
        }
        let mesh = box_tets(Vec3::new(x0, 0.0, 0.0), size, cells);
        let pinned: Vec<u32> = (0..mesh.positions.len() as u32)
            .filter(|&i| mesh.positions[i as usize].x < x0 + 1e-4)
            .collect();
        let body = scene.solid(&format!("box{k}"), &mesh, &Material::soft_tissue());
        scene.pin(body, &pinned);
        if k == 0 {
            // The far corner of the first box.
            a_node = (0..mesh.positions.len() as u32).max_by(|&i, &j| {
                let (p, q) = (mesh.positions[i as usize], mesh.positions[j as usize]);
                (p.x + p.y + p.z).total_cmp(&(q.x + q.y + q.z))
            });
        }
    }
    scene.settings(SolverSettings::default());
    let (world, _) = scene.build().expect("valid scene");
    (world, a_node)
}

#[test]
fn a_runaway_island_is_restored_and_the_other_is_untouched() {
    let (mut w, a_node) = boxes(true);
    let (mut alone, _) = boxes(false);
    assert_eq!(w.islands().len(), 2, "two islands");
    let a_node = NodeId(a_node.expect("a node"));
    let b_first = w.islands()[1].first as usize;
    // A hostile load: 1e9 N on one corner of the first box.
    w.set_external_force(a_node, Vec3::new(0.0, 0.0, 1e9))
        .expect("finite force");
    let mut faults = 0;
    for frame in 1..=20u64 {
        w.step();
        alone.step();
        assert!(
            w.positions().iter().all(|p| p.is_finite()),
            "frame {frame}: a non-finite position reached the caller"
        );
        assert!(w.nodes().velocities.iter().all(|v| v.is_finite()));
        for f in w.faults() {
            assert_eq!(f.island, 0, "only the loaded island fails: {f}");
            assert_eq!(f.frame, frame);
            assert!(matches!(
                f.kind,
                FaultKind::Runaway { .. }
                    | FaultKind::NonFinitePosition
                    | FaultKind::NonFiniteVelocity
            ));
            println!("{f}");
        }
        faults += w.faults().len();
        // The second box is bit for bit the box stepped on its own.
        let b = &w.positions()[b_first..];
        assert_eq!(b.len(), alone.positions().len());
        for (p, q) in b.iter().zip(alone.positions()) {
            assert_eq!(
                p.to_array().map(f32::to_bits),
                q.to_array().map(f32::to_bits)
            );
        }
    }
    assert!(faults >= 1, "the runaway was caught");
    assert_eq!(w.fault_count(), faults as u64);
    // The restored island holds a state it had before the load: within the box's
    // size of its rest shape (the load is 1e9 N; any frame of it would be far away).
    let rest = &w.nodes().rest_positions;
    let worst = w.positions()[..b_first]
        .iter()
        .zip(rest)
        .map(|(p, r)| (*p - *r).length())
        .fold(0.0, f32::max);
    assert!(
        worst < 0.06,
        "restored island within its size of rest: {worst} m"
    );
}

#[test]
fn the_island_recovers_once_the_load_is_gone() {
    let (mut w, a_node) = boxes(true);
    let a_node = NodeId(a_node.expect("a node"));
    w.set_external_force(a_node, Vec3::new(0.0, 0.0, 1e9))
        .expect("finite force");
    for _ in 0..5 {
        w.step();
    }
    assert!(w.fault_count() >= 1);
    w.set_external_force(a_node, Vec3::ZERO).expect("finite");
    let before = w.fault_count();
    for _ in 0..120 {
        w.step();
    }
    assert_eq!(w.fault_count(), before, "no fault once the load is gone");
    // Both boxes settle under gravity as the one stepped alone does: the first box's
    // nodes end where the same box ends when it was never loaded.
    let (mut clean, _) = boxes(true);
    for _ in 0..125 {
        clean.step();
    }
    let worst = w
        .positions()
        .iter()
        .zip(clean.positions())
        .map(|(p, q)| (*p - *q).length())
        .fold(0.0, f32::max);
    println!("largest distance from the never-loaded run after 2 s: {worst:.2e} m");
    assert!(worst < 1e-3, "{worst}");
}

#[test]
fn the_speed_bound_comes_from_the_scene_and_can_be_set() {
    let (mut w, _) = boxes(true);
    // Rest positions span 0.16 x 0.04 x 0.04 m: diagonal 0.1697 m; 100 diagonals per
    // 1/60 s frame.
    let want = 100.0 * (0.16_f32 * 0.16 + 0.04 * 0.04 + 0.04 * 0.04).sqrt() * 60.0;
    assert!(
        (w.fault_speed() - want).abs() < 1e-3 * want,
        "{} vs {want}",
        w.fault_speed()
    );
    assert!(w.set_fault_speed(Some(f32::NAN)).is_err());
    assert!(w.set_fault_speed(Some(-1.0)).is_err());
    assert!(
        (w.fault_speed() - want).abs() < 1e-3 * want,
        "a refused bound changes nothing"
    );
    // A bound below gravity's first-frame speed fails the first frame.
    w.set_fault_speed(Some(1e-6)).expect("valid");
    w.step();
    assert_eq!(w.faults().len(), 2, "{:?}", w.faults());
    w.set_fault_speed(None).expect("valid");
    w.step();
    assert!(w.faults().is_empty());
}

/// A body blown up from inside: every node of a hollow gallbladder and of a solid
/// box pushed away from the body's centre by `force` (N).
fn blown_up(hollow: bool, force: f32) -> World {
    use viscera::geometry::procedural::gallbladder;
    let mut scene = SceneBuilder::new();
    let positions = if hollow {
        let mesh = gallbladder(Vec3::ZERO, 200);
        scene.hollow("gallbladder", &mesh, &Material::gallbladder());
        mesh.positions
    } else {
        let mesh = box_tets(Vec3::ZERO, Vec3::splat(0.04), [4, 4, 4]);
        scene.solid("box", &mesh, &Material::soft_tissue());
        mesh.positions
    };
    scene.settings(SolverSettings {
        gravity: Vec3::ZERO,
        spring_mode: viscera::SpringMode::Vbd,
        ..SolverSettings::default()
    });
    let (mut world, _) = scene.build().expect("valid scene");
    let centre = positions.iter().copied().sum::<Vec3>() / positions.len() as f32;
    for (i, p) in positions.iter().enumerate() {
        let out = (*p - centre).normalize_or_zero();
        world
            .set_external_force(NodeId(i as u32), out * force)
            .expect("finite force");
    }
    world
}

/// In block descent, a body whose volume runs away, slower than the speed bound, is
/// reported as a volume runaway (and restored) once its volume leaves half to one and
/// a half times its target: a hollow organ (its enclosed volume) and a solid (its
/// tets').
#[test]
fn a_volume_that_runs_away_is_reported() {
    for (hollow, force) in [(true, 20.0_f32), (false, 20.0)] {
        let mut w = blown_up(hollow, force);
        let mut first = None;
        let (mut largest, mut smallest) = (0.0_f64, f64::INFINITY);
        for frame in 1..=300u64 {
            w.step();
            let r = w.volume_ratio(0);
            largest = largest.max(r);
            smallest = smallest.min(r);
            if let Some(f) = w.faults().first() {
                println!("hollow {hollow}: {f}");
                first = Some((frame, f.kind));
                break;
            }
        }
        let (frame, kind) = first.unwrap_or_else(|| {
            panic!("hollow {hollow}: no fault in 300 frames (largest volume ratio {largest})")
        });
        // Blown out, the sac grows; the box's tets are pushed through themselves (the
        // repair is suspended under loads), so their signed sum falls instead.
        assert!(
            matches!(kind, viscera::FaultKind::VolumeRunaway { ratio, .. } if !(0.5..=1.5).contains(&ratio)),
            "hollow {hollow}: frame {frame}: {kind:?}"
        );
        assert!(
            (0.5 - 1e-6..=1.5 + 1e-6).contains(&smallest)
                && (0.5 - 1e-6..=1.5 + 1e-6).contains(&largest),
            "restored before the caller saw more: {smallest} to {largest}"
        );
    }
}
