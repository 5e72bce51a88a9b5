//! Recovery from an inverted state (the seed's figure 16).
//!
//! The cube (bottom pinned) is put by a prescribed displacement into an inverted,
//! compressed state: every node mirrored through the base and squashed to half
//! height (`z → −z/2`), so the top face sits 30 mm below the bottom face and every tet
//! has negative volume. Then it is released and the maximum node distance from rest
//! (over the cube edge, 60 mm) is tracked for 2 s. Run for the method (springs + constraints) and
//! for the conventional mass-spring model (springs only).

use super::cube::{cube_material, cube_settings, CUBE_CELLS, CUBE_EDGE};
use super::{Experiment, Param, Series};
use crate::geometry::procedural::box_tets;
use crate::material::Material;
use crate::SceneBuilder;
use glam::Vec3;

/// The recovery material: the cube material with `b1 = 0.05 N·s/m`, `b0 = 0.02 N·s/m`
/// and, unless `cubic`, linear springs (`k1 = 0`). The cubic range has no stiffness at
/// rest, so with it the last millimetres of the way back are slow (the residual
/// shrinks roughly like `t^-1/2`); the experiment reports that run's residual beside
/// the checked linear one.
#[must_use]
pub fn recovery_material(constraints: bool, cubic: bool) -> Material {
    let mut m = cube_material(0.05);
    m.b0 = 0.02;
    if !cubic {
        m.k1 = 0.0;
    }
    if !constraints {
        m.strain_limit = None;
        m.volume_compliance = None;
    }
    m
}

fn run(constraints: bool, cubic: bool) -> (Vec<f64>, Vec<f64>, f64) {
    let h = CUBE_EDGE / 2.0;
    let mesh = box_tets(
        Vec3::new(-h, -h, 0.0),
        Vec3::splat(CUBE_EDGE),
        [CUBE_CELLS; 3],
    );
    let mut scene = SceneBuilder::new();
    let cube = scene.solid("cube", &mesh, &recovery_material(constraints, cubic));
    scene.pin_where(cube, |p| p.z < 1e-6);
    scene.settings(cube_settings());
    let (mut world, _) = scene.build().expect("the recovery scene is valid");
    let frame = f64::from(world.settings().frame_dt);
    // The prescribed displacement: every node mirrored through the pinned base and
    // squashed to half height, so the top face sits 30 mm below the bottom one and
    // every tet is inverted.
    let pressed: Vec<Vec3> = mesh
        .positions
        .iter()
        .map(|p| Vec3::new(p.x, p.y, -0.5 * p.z))
        .collect();
    world.set_positions(&pressed).expect("same node count");
    let inverted = world.body_volume(0) / world.bodies()[0].rest_volume;
    let err = |w: &crate::World| {
        w.positions()
            .iter()
            .zip(&mesh.positions)
            .map(|(x, r)| f64::from((*x - *r).length()))
            .fold(0.0, f64::max)
            / f64::from(CUBE_EDGE)
    };
    let (mut t, mut e) = (vec![0.0], vec![err(&world)]);
    for f in 1..=(2.0 / frame).round() as usize {
        world.step();
        t.push(f as f64 * frame);
        e.push(err(&world));
    }
    (t, e, inverted)
}

/// The recovery experiment.
#[must_use]
pub fn recovery() -> Experiment {
    let mut ex = Experiment {
        name: "recovery",
        ..Experiment::default()
    };
    for (constraints, model) in [(true, "xpbd+msd"), (false, "msd")] {
        let (t, e, inverted) = run(constraints, false);
        let final_err = *e.last().unwrap_or(&f64::NAN);
        let recovered_at = t
            .iter()
            .zip(&e)
            .rev()
            .take_while(|(_, e)| **e <= 0.01)
            .last()
            .map_or(f64::NAN, |(t, _)| *t);
        ex.summary
            .push((format!("{model}_final_max_error"), final_err));
        ex.summary
            .push((format!("{model}_recovered_at"), recovered_at));
        ex.summary
            .push((format!("{model}_volume_ratio_when_released"), inverted));
        if constraints {
            ex.check(
                "method recovers within 2 s",
                final_err <= 0.01,
                format!(
                    "max error {:.3}% of the edge after 2 s (signed volume ratio when released {inverted:.2}); within 1% from t = {recovered_at:.2} s",
                    100.0 * final_err
                ),
            );
        }
        ex.series.push(Series {
            params: vec![("model", Param::Text(model.into()))],
            columns: vec![("time", t), ("max_error", e)],
        });
    }
    let (_, e, _) = run(true, true);
    ex.summary.push((
        "xpbd+msd_cubic_law_final_max_error".into(),
        *e.last().unwrap_or(&f64::NAN),
    ));
    ex
}
