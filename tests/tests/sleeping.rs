//! A world at rest falls asleep, costs nothing while asleep, stays where it came to
//! rest (within what the never-sleeping run moves), and wakes on any change.

use viscera::geometry::procedural::box_tets;
use viscera::glam::Vec3;
use viscera::{Material, NodeId, SceneBuilder, SleepParams, World};

fn block() -> World {
    let mesh = box_tets(Vec3::ZERO, Vec3::new(0.04, 0.03, 0.03), [4, 3, 3]);
    let mut scene = SceneBuilder::new();
    let b = scene.solid("block", &mesh, &Material::liver());
    scene.pin_where(b, |p| p.z < 1e-6);
    scene.build().expect("valid").0
}

fn max_diff(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (*p - *q).length())
        .fold(0.0, f32::max)
}

#[test]
fn settles_sleeps_and_wakes() {
    let mut awake = block();
    let rest = awake.positions().to_vec();
    let mut sleepy = block();
    sleepy
        .set_sleeping(Some(SleepParams::default()))
        .expect("valid");
    let mut fell_asleep = None;
    for f in 0..900 {
        awake.step();
        sleepy.step();
        if fell_asleep.is_none() && sleepy.is_asleep() {
            fell_asleep = Some(f);
        }
    }
    let f = fell_asleep.expect("the block comes to rest and sleeps within 15 s");
    println!("asleep after {f} frames");
    assert!(f > 30, "it must first sag under gravity ({f})");
    // Asleep it only advances its clock.
    let frozen = sleepy.positions().to_vec();
    for _ in 0..60 {
        sleepy.step();
        awake.step();
    }
    assert_eq!(sleepy.positions(), &frozen[..]);
    assert_eq!(sleepy.time(), awake.time());
    // Where it sleeps is where the never-sleeping run gets to 16 s later, within 1 % of
    // the sag (what is left is the slow creep the default 0.1 mm/s threshold stops).
    let sag = max_diff(awake.positions(), &rest);
    let d = max_diff(awake.positions(), sleepy.positions());
    println!("sag {sag:e} m, asleep vs awake {d:e} m");
    assert!(sag > 1e-4, "the block sags ({sag})");
    assert!(d < 1e-2 * sag, "sleeping moved it {d} m of a {sag} m sag");
    // Setting the same force wakes nothing; a new one does, and the node moves.
    let top = awake.positions().len() as u32 - 1;
    sleepy
        .set_external_force(NodeId(top), Vec3::ZERO)
        .expect("node");
    assert!(sleepy.is_asleep());
    sleepy
        .set_external_force(NodeId(top), Vec3::new(0.0, 0.0, 0.05))
        .expect("node");
    assert!(!sleepy.is_asleep());
    let before = sleepy.positions()[top as usize];
    for _ in 0..10 {
        sleepy.step();
    }
    assert!((sleepy.positions()[top as usize] - before).length() > 1e-5);
    assert!(!sleepy.is_asleep());
}

#[test]
fn bad_sleep_parameters_are_refused() {
    let mut w = block();
    for p in [
        SleepParams {
            speed: 0.0,
            frames: 10,
        },
        SleepParams {
            speed: f32::NAN,
            frames: 10,
        },
        SleepParams {
            speed: 1e-3,
            frames: 0,
        },
    ] {
        assert!(w.set_sleeping(Some(p)).is_err(), "{p:?}");
    }
    assert!(!w.is_asleep());
}
