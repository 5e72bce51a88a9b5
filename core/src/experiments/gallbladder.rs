//! A gallbladder-like closed surface falling onto a plane and pressed by a second one
//! (the seed's figures 14 and 15).
//!
//! The procedural gallbladder (200 nodes, 90 mm long, 35 mm across the fundus) starts
//! 12.5 mm above a floor plane and falls under gravity. It lands and settles into a
//! sac about [`PRESS_FROM`] high; from 0.5 s to 1.5 s a press plane comes down from
//! [`PRESS_FROM`] to [`PRESS_TO`] above the floor and holds there to 2.5 s. Run with
//! the global surface-volume constraint and without it; the volume ratio, the sac's
//! height (its z extent) and the force the press plane carries are recorded.

use super::{Experiment, Param, Series};
use crate::geometry::procedural::gallbladder_default;
use crate::material::Material;
use crate::solver::SolverSettings;
use crate::{SceneBuilder, World};
use glam::Vec3;

/// Height of the press plane above the floor before it moves (m).
pub const PRESS_FROM: f32 = 0.030;
/// Height of the press plane above the floor at the end of its stroke (m).
pub const PRESS_TO: f32 = 0.010;
/// When the press starts and stops moving, and when the run ends (s).
const PRESS_START: f64 = 0.5;
const PRESS_END: f64 = 1.5;
const RUN_END: f64 = 2.5;

/// Force (N) plane `p` applied in the last substep of the last frame: its multipliers
/// `Σ λ` over the substep's squared length, along its normal.
fn plane_force(world: &World, p: usize) -> f64 {
    let planes = &world.system().planes;
    let n = planes.node_count;
    let sum: f64 = planes.lambdas[p * n..(p + 1) * n]
        .iter()
        .map(|&l| f64::from(l))
        .sum();
    let substeps = world.last_substeps().max(1);
    let dt = f64::from(world.settings().frame_dt) / f64::from(substeps);
    sum / (dt * dt)
}

/// The sac's height: the z extent of its nodes (m).
fn height(world: &World) -> f64 {
    let (lo, hi) = world
        .positions()
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.z), b.max(p.z)));
    f64::from(hi - lo)
}

/// One run: time, volume ratio, sac height and press force per frame.
struct Run {
    time: Vec<f64>,
    ratio: Vec<f64>,
    height: Vec<f64>,
    force: Vec<f64>,
    floor: Vec<f64>,
    press: Vec<f64>,
    /// The sac's weight (N).
    weight: f64,
}

fn run(global_volume: bool) -> Run {
    let mesh = gallbladder_default(Vec3::new(0.0, 0.0, 0.030));
    let mut material = Material::gallbladder();
    if !global_volume {
        material.volume_compliance = None;
    }
    let mut scene = SceneBuilder::new();
    scene.hollow("gallbladder", &mesh, &material);
    scene.plane(Vec3::Z, 0.0, 0.0);
    scene.plane(-Vec3::Z, -PRESS_FROM, 0.0);
    scene.settings(SolverSettings {
        frame_dt: 1.0 / 60.0,
        substeps: 8,
        iterations: 4,
        ..SolverSettings::default()
    });
    let (mut world, _) = scene.build().expect("the gallbladder scene is valid");
    let frame = f64::from(world.settings().frame_dt);
    let mut r = Run {
        time: vec![0.0],
        ratio: vec![1.0],
        height: vec![height(&world)],
        force: vec![0.0],
        floor: vec![0.0],
        weight: world
            .nodes()
            .masses
            .iter()
            .map(|&m| f64::from(m))
            .sum::<f64>()
            * 9.81,
        press: vec![f64::from(PRESS_FROM)],
    };
    for f in 1..=(RUN_END / frame).round() as usize {
        let time = f as f64 * frame;
        let s = ((time - PRESS_START) / (PRESS_END - PRESS_START)).clamp(0.0, 1.0);
        let top = f64::from(PRESS_FROM) + s * f64::from(PRESS_TO - PRESS_FROM);
        world
            .set_plane_offset(1, -top as f32)
            .expect("plane 1 exists");
        world.step();
        r.time.push(world.time());
        r.ratio.push(world.volume_ratio(0));
        r.height.push(height(&world));
        r.force.push(plane_force(&world, 1));
        r.floor.push(plane_force(&world, 0));
        r.press.push(top);
    }
    r
}

/// Largest `|V/V0 - 1|` from frame `from` on.
fn worst_from(ratio: &[f64], from: usize) -> f64 {
    ratio
        .iter()
        .skip(from)
        .map(|v| (v - 1.0).abs())
        .fold(0.0, f64::max)
}

/// The gallbladder-volume experiment.
///
/// Summary figures: the sac's settled and pressed heights (m) and the reduction; the
/// press force and the floor force at the end of the hold (N), and the sac's weight
/// (N); the first frame the press carries load (s); for each run the largest volume
/// error over the whole run and while pressed (from the first contact on).
#[must_use]
pub fn gallbladder_volume() -> Experiment {
    let mut ex = Experiment {
        name: "gallbladder-volume",
        ..Experiment::default()
    };
    let with = run(true);
    let without = run(false);
    // The press is in contact from the first frame it carries load.
    let contact = with
        .force
        .iter()
        .position(|f| *f > 0.0)
        .unwrap_or(with.force.len());
    let at = |r: &Run, t: f64| {
        r.time
            .iter()
            .position(|x| *x >= t - 1e-9)
            .unwrap_or(r.time.len() - 1)
    };
    let settled = with.height[at(&with, PRESS_START)];
    let last = with.time.len() - 1;
    let pressed = with.height[last];
    let reduction = 1.0 - pressed / settled;
    let (press, floor) = (with.force[last], with.floor[last]);
    let balance = (floor - press - with.weight).abs() / with.weight;
    let contact_time = with.time.get(contact).copied().unwrap_or(f64::NAN);
    let worst_with = worst_from(&with.ratio, contact);
    let worst_without = worst_from(&without.ratio, contact);
    ex.check(
        "the press plane presses the sac",
        press > 0.0 && reduction >= 0.25,
        format!(
            "press force {press:.4} N at the end of the hold (first load at {contact_time:.3} s); sac height {:.2} mm settled, {:.2} mm pressed ({:.1}% lower)",
            settled * 1e3,
            pressed * 1e3,
            100.0 * reduction
        ),
    );
    ex.check(
        "the plane forces balance the weight",
        balance < 0.02,
        format!(
            "floor {floor:.4} N - press {press:.4} N = {:.4} N against a weight of {:.4} N ({:.2}% off)",
            floor - press,
            with.weight,
            100.0 * balance
        ),
    );
    ex.check(
        "volume within 3% while pressed with the global volume constraint",
        worst_with < 0.03,
        format!(
            "max |V/V0 - 1| = {:.2}% from the first contact on ({:.2}% over the whole run, landing included)",
            100.0 * worst_with,
            100.0 * worst_from(&with.ratio, 0)
        ),
    );
    ex.check(
        "without it the volume is lost",
        worst_without > 0.03,
        format!(
            "max |V/V0 - 1| = {:.1}% over the same frames without the constraint (volume ratio {:.3} at the end)",
            100.0 * worst_without,
            without.ratio[without.ratio.len() - 1]
        ),
    );
    ex.summary = vec![
        ("settled_height".into(), settled),
        ("pressed_height".into(), pressed),
        ("height_reduction".into(), reduction),
        ("press_force".into(), press),
        ("floor_force".into(), floor),
        ("weight".into(), with.weight),
        ("first_contact_time".into(), contact_time),
        (
            "max_volume_error_pressed_with_global_volume".into(),
            worst_with,
        ),
        (
            "max_volume_error_with_global_volume".into(),
            worst_from(&with.ratio, 0),
        ),
        (
            "max_volume_error_pressed_without_global_volume".into(),
            worst_without,
        ),
        (
            "max_volume_error_without_global_volume".into(),
            worst_from(&without.ratio, 0),
        ),
        (
            "final_volume_ratio_with_global_volume".into(),
            with.ratio[last],
        ),
        (
            "final_volume_ratio_without_global_volume".into(),
            without.ratio[without.ratio.len() - 1],
        ),
    ];
    for (global, r) in [(true, with), (false, without)] {
        ex.series.push(Series {
            params: vec![("global_volume", Param::Bool(global))],
            columns: vec![
                ("time", r.time),
                ("volume_ratio", r.ratio),
                ("height", r.height),
                ("press_force", r.force),
                ("floor_force", r.floor),
                ("press_height", r.press),
            ],
        });
    }
    ex
}
