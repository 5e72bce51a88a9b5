//! Stepping many worlds as a batch, in parallel, gives the same bits as stepping them
//! one by one.

use glam::Vec3;
use viscera::batch;
use viscera::scenes::{build_scene, EmbeddedScene, SceneName};
use viscera::scripted::ScriptedScene;
use viscera::{NodeId, World};

/// Six small beams, each with a different load on its free end.
fn worlds() -> Vec<World> {
    let EmbeddedScene::Beam(beam) = build_scene(SceneName::Beam, Some(300)).expect("beam") else {
        panic!("not the beam");
    };
    (0..6)
        .map(|k| {
            let mut w = beam.world.clone();
            let f = Vec3::new(0.002 * k as f32, -0.001 * k as f32, 0.01 - 0.004 * k as f32);
            for &n in &beam.tip {
                w.set_external_force(n, f).expect("tip node");
            }
            w
        })
        .collect()
}

fn assert_bit_equal(a: &[World], b: &[World]) {
    for (k, (wa, wb)) in a.iter().zip(b).enumerate() {
        assert_eq!(wa.frame(), wb.frame());
        for (i, (pa, pb)) in wa.positions().iter().zip(wb.positions()).enumerate() {
            assert!(
                pa.to_array().map(f32::to_bits) == pb.to_array().map(f32::to_bits),
                "world {k} node {i}: {pa} vs {pb}"
            );
        }
        for (va, vb) in wa.nodes().velocities.iter().zip(&wb.nodes().velocities) {
            assert!(va.to_array().map(f32::to_bits) == vb.to_array().map(f32::to_bits));
        }
    }
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

#[test]
fn batch_step_is_bit_identical_to_serial() {
    let mut serial = worlds();
    for w in &mut serial {
        for _ in 0..30 {
            w.step();
        }
    }
    let mut batched = worlds();
    pool(2).install(|| {
        for _ in 0..30 {
            batch::step_all(&mut batched);
        }
    });
    assert_bit_equal(&serial, &batched);
    // The loads differ, so the worlds do too.
    assert_ne!(serial[0].positions(), serial[5].positions());
}

#[test]
fn driven_batch_is_bit_identical_to_serial() {
    // A per-world, per-frame drive: a tip force that grows with time and world index.
    let drive = |k: usize, w: &mut World| {
        let t = (w.time() + f64::from(w.settings().frame_dt)) as f32;
        let f = Vec3::new(0.0, 0.0, -0.01 * t * (k + 1) as f32);
        w.set_external_force(NodeId(w.nodes().len() as u32 - 1), f)
            .expect("last node");
    };
    let mut serial = worlds();
    for (k, w) in serial.iter_mut().enumerate() {
        for _ in 0..30 {
            drive(k, w);
            w.step();
        }
    }
    let mut batched = worlds();
    pool(3).install(|| {
        for _ in 0..30 {
            batch::step_all_with(&mut batched, drive);
        }
    });
    assert_bit_equal(&serial, &batched);
}

#[test]
fn scene_batch_is_bit_identical_to_serial() {
    // Cholecystectomies (grasper driven by the script) and pulled livers.
    let make = || -> Vec<ScriptedScene> {
        [SceneName::Cholecystectomy, SceneName::Liver]
            .iter()
            .flat_map(|&n| {
                let s = ScriptedScene::from(build_scene(n, Some(400)).expect("scene"));
                [s.clone(), s]
            })
            .collect()
    };
    let mut serial = make();
    for s in &mut serial {
        for _ in 0..20 {
            s.advance();
        }
    }
    let mut batched = make();
    pool(2).install(|| {
        for _ in 0..20 {
            batch::step_scenes(&mut batched);
        }
    });
    let w = |v: &[ScriptedScene]| v.iter().map(|s| s.world().clone()).collect::<Vec<_>>();
    assert_bit_equal(&w(&serial), &w(&batched));
}
