//! Benchmark support for viscera: the scenes the benches step, built outside the
//! timed loops.

use viscera::experiments::{cube_material, cube_scene};
use viscera::glam::Vec3;
use viscera::scenes::DefaultScene;
use viscera::{SolverSettings, World};

/// The default scene after one second of its script (the grasp is moving).
#[must_use]
pub fn default_scene_warm() -> DefaultScene {
    let mut s = DefaultScene::new();
    for _ in 0..60 {
        let t = s.world.time() + f64::from(s.world.settings().frame_dt);
        s.drive(t);
        s.world.step();
    }
    s
}

/// The 60 mm experiment cube (343 nodes) under gravity, bottom pinned.
#[must_use]
pub fn cube_world() -> World {
    let settings = SolverSettings {
        gravity: Vec3::new(0.0, 0.0, -9.81),
        ..SolverSettings::default()
    };
    cube_scene(&cube_material(0.5), settings, false).0
}
