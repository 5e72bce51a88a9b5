//! Benchmark support for viscera: the scenes the benches step, built outside the
//! timed loops.
//!
//! The liver comparison, the calibration, the held-out check and the line plots live
//! in `viscera-lab` (shared with the `viscera` command); they are re-exported here
//! under their old paths.

pub use viscera_lab::{calibrate, held_out, liver_fem, plot, resolution};

pub mod sweep;

pub mod chole;

pub mod chart;

use glam::Vec3;
use viscera::experiments::{cube_material, cube_scene};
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

/// `n` free nodes (1 g each, 1 cm apart) falling under gravity: no springs, no
/// constraints, no colliders, so the step plan holds nothing but the prediction.
///
/// # Panics
/// Never for `n >= 1` (the scene is valid by construction).
#[must_use]
pub fn free_nodes(n: usize) -> World {
    let positions: Vec<Vec3> = (0..n)
        .map(|i| Vec3::new((i % 7) as f32, ((i / 7) % 7) as f32, (i / 49) as f32) * 0.01)
        .collect();
    let masses = vec![1e-3; n];
    let material = viscera::Material {
        springs: false,
        strain_limit: None,
        volume_compliance: None,
        ..viscera::Material::default()
    };
    let mut scene = viscera::SceneBuilder::new();
    scene.custom("free", &positions, &masses, &[], &material);
    scene.build().expect("valid").0
}

/// A liver-material box of about `cells.0 × cells.1 × cells.2` cells, its nodes in a
/// scattered (shuffled) order as meshing tools may write them, the x = 0 face pinned;
/// `renumber` asks the builder to renumber the nodes spatially.
///
/// # Panics
/// Never (the scene is valid by construction).
#[must_use]
pub fn shuffled_box(cells: [u32; 3], renumber: bool) -> World {
    let mesh = viscera::geometry::procedural::box_tets(
        Vec3::ZERO,
        Vec3::new(
            0.01 * cells[0] as f32,
            0.01 * cells[1] as f32,
            0.01 * cells[2] as f32,
        ),
        cells,
    );
    let shuffled = viscera_tests::shuffle_nodes(&mesh, 0x2545_F491_4F6C_DD1D);
    let mut scene = viscera::SceneBuilder::new();
    let b = scene.solid("box", &shuffled, &viscera::Material::liver());
    scene.pin_where(b, |p| p.x < 1e-6);
    scene.renumber_nodes(renumber);
    scene.build().expect("valid").0
}

/// Collision primitives for the broad-phase benchmark: `n` node spheres in a unit
/// cube, sized so that each overlaps about six others (the density of a mesh's
/// vertex spheres), plus `n` small triangles spread the same way.
#[must_use]
pub fn collision_boxes(
    n: usize,
    seed: u64,
) -> (Vec<viscera::geometry::collide::Aabb>, Vec<[Vec3; 3]>) {
    use viscera::geometry::collide::Aabb;
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut unit = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let s = (0.75 / n as f32).cbrt();
    let mut boxes = Vec::with_capacity(n);
    let mut tris = Vec::with_capacity(n);
    for _ in 0..n {
        let c = Vec3::new(unit(), unit(), unit());
        let h = 0.5 * s * (0.5 + unit());
        boxes.push(Aabb::new(c - Vec3::splat(h), c + Vec3::splat(h)));
        let d = Vec3::new(unit(), unit(), unit()) * s;
        tris.push([
            c,
            c + Vec3::new(s, 0.0, 0.0) + d * 0.1,
            c + Vec3::new(0.0, s, 0.0) - d * 0.1,
        ]);
    }
    (boxes, tris)
}

/// `count` liver-material boxes of `cells` cells each, in rows of four (4 cm apart
/// side by side, 8 cm apart in height) and each pinned at its x = 0 face, sagging
/// under gravity: `count` separate islands.
///
/// # Panics
/// Never (the scene is valid by construction).
#[must_use]
pub fn organ_row(count: usize, cells: [u32; 3]) -> World {
    let size = Vec3::new(0.12, 0.04, 0.04);
    let mut scene = viscera::SceneBuilder::new();
    for k in 0..count {
        let o = Vec3::new(0.0, (k % 4) as f32 * (size.y + 0.04), (k / 4) as f32 * 0.12);
        let mesh = viscera::geometry::procedural::box_tets(o, size, cells);
        let b = scene.solid(&format!("organ {k}"), &mesh, &viscera::Material::liver());
        scene.pin_where(b, |p| p.x < 1e-6);
    }
    scene.build().expect("valid").0
}
