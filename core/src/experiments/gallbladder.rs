//! A gallbladder-like closed surface falling onto a plane and pressed by a second one.
//!
//! The procedural gallbladder (200 nodes, 90 mm long, 35 mm across the fundus) starts
//! 12.5 mm above a floor plane and falls under gravity; from 0.5 s to 1.5 s a press
//! plane comes down from 50 mm to 21 mm above the floor (60 % of the fundus
//! diameter) and holds there to 2 s. Run with the global surface-volume constraint and
//! without it; the volume ratio over time is recorded.

use super::{Experiment, Param, Series};
use crate::geometry::procedural::gallbladder_default;
use crate::material::Material;
use crate::solver::SolverSettings;
use crate::SceneBuilder;
use glam::Vec3;

fn run(global_volume: bool) -> (Vec<f64>, Vec<f64>, f64) {
    let mesh = gallbladder_default(Vec3::new(0.0, 0.0, 0.030));
    let mut material = Material::gallbladder();
    if !global_volume {
        material.volume_compliance = None;
    }
    let mut scene = SceneBuilder::new();
    scene.hollow("gallbladder", &mesh, &material);
    scene.plane(Vec3::Z, 0.0, 0.0);
    let (top0, top1) = (0.050_f32, 0.021_f32);
    scene.plane(-Vec3::Z, -top0, 0.0);
    scene.settings(SolverSettings {
        frame_dt: 1.0 / 60.0,
        substeps: 8,
        iterations: 4,
        ..SolverSettings::default()
    });
    let (mut world, _) = scene.build().expect("the gallbladder scene is valid");
    let (mut t, mut r) = (vec![0.0], vec![1.0]);
    let mut min_gap = f64::from(top0);
    for _ in 0..120 {
        let time = world.time() as f32 + world.settings().frame_dt;
        let s = ((time - 0.5) / 1.0).clamp(0.0, 1.0);
        let top = top0 + s * (top1 - top0);
        world.set_plane_offset(1, -top).expect("plane 1 exists");
        world.step();
        min_gap = min_gap.min(f64::from(top));
        t.push(world.time());
        r.push(world.volume_ratio(0));
    }
    (t, r, min_gap)
}

/// The gallbladder-volume experiment.
#[must_use]
pub fn gallbladder_volume() -> Experiment {
    let mut ex = Experiment {
        name: "gallbladder-volume",
        ..Experiment::default()
    };
    for global in [true, false] {
        let (t, r, gap) = run(global);
        let worst = r.iter().map(|v| (v - 1.0).abs()).fold(0.0, f64::max);
        let key = if global {
            "with_global_volume"
        } else {
            "without_global_volume"
        };
        ex.summary.push((format!("max_volume_error_{key}"), worst));
        ex.summary.push((
            format!("final_volume_ratio_{key}"),
            *r.last().unwrap_or(&f64::NAN),
        ));
        if global {
            ex.summary.push(("press_gap".into(), gap));
            ex.check(
                "volume within 3% with the global volume constraint",
                worst < 0.03,
                format!(
                    "max |V/V0 - 1| = {:.2}% (pressed to a {:.0} mm gap)",
                    100.0 * worst,
                    gap * 1e3
                ),
            );
        } else {
            ex.check(
                "without it the volume is lost",
                worst > 0.03,
                format!(
                    "max |V/V0 - 1| = {:.2}% without the constraint",
                    100.0 * worst
                ),
            );
        }
        ex.series.push(Series {
            params: vec![("global_volume", Param::Bool(global))],
            columns: vec![("time", t), ("volume_ratio", r)],
        });
    }
    ex
}
