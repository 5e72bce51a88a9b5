//! Recovery from inverted, flattened and scrambled states with the paper's
//! cubic-then-linear law (issue 13, section 3; the seed's figure 16).
//!
//! The reference is the rest shape itself: gravity is off and some nodes are pinned,
//! so rest is the only equilibrium. The error is the largest node distance from rest
//! (the stronger of max and mean) over the body's size, computed here from the
//! positions, 2 s after release.

use viscera::experiments::{recovery_scene, RecoveryBody, RecoveryStart, RECOVERY_SEEDS};

/// Largest node distance from rest over `size`, and how many tets are not positive.
fn state(world: &viscera::World, rest: &[viscera::glam::Vec3], size: f32) -> (f32, usize) {
    let x = world.positions();
    let err = x
        .iter()
        .zip(rest)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f32::max)
        / size;
    let bad = world.bodies()[0]
        .tets
        .iter()
        .filter(|t| {
            let p = t.map(|i| x[i as usize]);
            (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]) <= 0.0
        })
        .count();
    (err, bad)
}

/// Release `body` from `start` and assert it is within 1 % of its size after 2 s,
/// every tet positive; `far` is the least starting error the start must have.
fn recovers(body: RecoveryBody, start: RecoveryStart, far: f32) {
    let mut s = recovery_scene(body, start, true);
    let (e0, bad0) = state(&s.world, &s.rest, s.size);
    assert!(e0 >= far, "{body:?} {start:?} starts only {e0} from rest");
    let frames = (2.0 / s.world.settings().frame_dt).round() as usize;
    for _ in 0..frames {
        s.world.step();
    }
    let (e, bad) = state(&s.world, &s.rest, s.size);
    println!(
        "{body:?} {start:?}: start {:.1} % ({bad0} tets not positive), after 2 s {:.3} % ({bad} not positive)",
        100.0 * e0,
        100.0 * e
    );
    assert!(
        e <= 0.01 && bad == 0,
        "{body:?} from {start:?}: max node distance from rest {:.2} % of {} m after 2 s, {bad} tets not positive",
        100.0 * e,
        s.size
    );
}

#[test]
fn cube_recovers_from_mirrored_and_squashed() {
    recovers(RecoveryBody::Cube, RecoveryStart::Mirrored, 1.0);
}

#[test]
fn cube_recovers_from_flattened() {
    recovers(RecoveryBody::Cube, RecoveryStart::Flattened, 0.9);
}

#[test]
fn cube_recovers_from_random_placement() {
    for seed in RECOVERY_SEEDS {
        recovers(RecoveryBody::Cube, RecoveryStart::Random(seed), 0.5);
    }
}

#[test]
fn liver_recovers_from_flattened() {
    recovers(RecoveryBody::Liver, RecoveryStart::Flattened, 0.05);
}

#[test]
fn liver_recovers_from_random_placement() {
    for seed in RECOVERY_SEEDS {
        recovers(RecoveryBody::Liver, RecoveryStart::Random(seed), 0.3);
    }
}
