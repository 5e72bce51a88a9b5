//! The cube experiments: nonlinearity, creep and stress relaxation.
//!
//! A 60 mm cube of 6 × 6 × 6 cells (each split into six tets), bottom face pinned, the
//! test point the centre node of the top face. Gravity is off: the tests isolate the
//! material's response to the load at the test point.
//!
//! The seed gives `k1 = 0.25, k2 = 10, b0 = 2, b1 = 1000` without units. The SI values
//! chosen here ([`cube_material`]) keep the seed's shapes: `k2 = 50 N/m` on 10 mm
//! edges is an effective modulus of a few kPa (soft tissue), and `k1` puts the
//! cubic-to-linear threshold at `e* = 4 mm`, inside the 20 mm stroke, so the curve is
//! visibly cubic first and linear after.

use super::{interp, Experiment, Param, Series};
use crate::geometry::procedural::{box_node_index, box_tets};
use crate::material::{Material, StrainLimit};
use crate::solver::SolverSettings;
use crate::{NodeId, SceneBuilder, World};
use glam::Vec3;

/// Cube edge (m).
pub const CUBE_EDGE: f32 = 0.06;
/// Cells per cube edge.
pub const CUBE_CELLS: u32 = 6;

/// The cube experiments' material with dashpot `b1` (N·s/m): 1000 kg/m³,
/// `k2 = 50 N/m`, `e* = 4 mm` (`k1 = k2 / (3 e*²) ≈ 1.04e6 N/m³`), `b0 = 0.02 N·s/m`,
/// strain limits ±50 %, tet volumes with bulk modulus 50 kPa.
#[must_use]
pub fn cube_material(b1: f32) -> Material {
    let k2 = 50.0;
    let e_star: f32 = 0.004;
    Material {
        density: 1000.0,
        thickness: 0.002,
        springs: true,
        k1: k2 / (3.0 * e_star * e_star),
        k2,
        b1,
        b0: 0.02,
        maxwell_stiffness: 0.0,
        maxwell_viscosity: 1.0,
        strain_limit: Some(StrainLimit {
            max_stretch: 0.5,
            max_compression: 0.5,
            compliance: 1.0 / (10.0 * k2),
        }),
        volume_compliance: Some(1.0 / 50.0e3),
        pressure: 1.0,
        constraint_damping: 0.0,
    }
}

/// Settings of the cube experiments: 60 frames per second, 16 substeps, 4 iterations,
/// no gravity.
#[must_use]
pub fn cube_settings() -> SolverSettings {
    SolverSettings {
        frame_dt: 1.0 / 60.0,
        substeps: 16,
        iterations: 4,
        gravity: Vec3::ZERO,
        ..SolverSettings::default()
    }
}

/// The cube scene: bottom face (z = 0) pinned; returns the world and the test node.
/// With `kinematic_test_point` the test node is driven by the caller.
///
/// # Panics
/// Never for the fixed mesh it builds (the build is checked by the tests).
#[must_use]
pub fn cube_scene(
    material: &Material,
    settings: SolverSettings,
    kinematic_test_point: bool,
) -> (World, NodeId) {
    let h = CUBE_EDGE / 2.0;
    let mesh = box_tets(
        Vec3::new(-h, -h, 0.0),
        Vec3::splat(CUBE_EDGE),
        [CUBE_CELLS; 3],
    );
    let c = CUBE_CELLS;
    let test = box_node_index([c; 3], c / 2, c / 2, c);
    let mut scene = SceneBuilder::new();
    let cube = scene.solid("cube", &mesh, material);
    scene.pin_where(cube, |p| p.z < 1e-6);
    if kinematic_test_point {
        scene.kinematic(cube, &[test]);
    }
    scene.settings(settings);
    let (world, _) = scene.build().expect("the cube scene is valid");
    (world, NodeId(test))
}

fn steps_for(seconds: f64, settings: &SolverSettings) -> usize {
    (seconds / f64::from(settings.frame_dt)).round() as usize
}

/// Strain limits carrying load in the last substep (nonzero multipliers).
fn active_limits(world: &World) -> usize {
    world
        .system()
        .islands
        .iter()
        .map(|i| {
            i.strain_limits
                .lambdas
                .iter()
                .filter(|l| **l != 0.0)
                .count()
        })
        .sum()
}

/// How far the nonlinearity experiment drives the test point (m): 33 mm, past the
/// cubic start into the near-linear part, short of about 34 mm where the elements
/// under the driven node are crushed and the force becomes erratic.
pub const NONLINEARITY_STROKE: f64 = 0.033;

/// One constant-speed drive of the test point down to [`NONLINEARITY_STROKE`]:
/// displacement (m), the driver's force (N) and the number of strain limits carrying
/// load, per frame.
fn drive_curve(material: &Material, speed: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let settings = cube_settings();
    let (mut world, test) = cube_scene(material, settings, true);
    let x0 = world.positions()[test.0 as usize];
    let (mut disp, mut force, mut active) = (vec![0.0], vec![0.0], vec![0.0]);
    // Enough frames to reach the stroke (the last one may stop short of a full frame).
    let frames =
        (NONLINEARITY_STROKE / speed / f64::from(settings.frame_dt) - 1e-6).ceil() as usize;
    for f in 1..=frames {
        let d = (speed * f as f64 * f64::from(settings.frame_dt)).min(NONLINEARITY_STROKE);
        world
            .set_kinematic_target(test, x0 - Vec3::Z * d as f32)
            .expect("test node is kinematic");
        world.step();
        disp.push(d);
        force.push(-f64::from(world.reaction_force(&[test]).z));
        active.push(active_limits(&world) as f64);
    }
    (disp, force, active)
}

/// The shape figures of a force-displacement curve: the secant slopes (N/m) over
/// 1-3 mm and 8-10 mm (the start) and over 29-31 mm and 31-33 mm (the middle).
/// The first millimetre is left out: it holds the dashpots' onset.
#[must_use]
pub fn nonlinearity_slopes(disp: &[f64], force: &[f64]) -> [f64; 4] {
    let s = |a: f64, b: f64| (interp(disp, force, b) - interp(disp, force, a)) / (b - a);
    [
        s(0.001, 0.003),
        s(0.008, 0.010),
        s(0.029, 0.031),
        s(0.031, 0.033),
    ]
}

/// Whether the slopes show the cubic start: the slope over 8-10 mm more than twice
/// the slope over 1-3 mm.
#[must_use]
pub fn cubic_start(slopes: &[f64; 4]) -> bool {
    slopes[1] > 2.0 * slopes[0]
}

/// Whether the slopes show the near-linear middle: the slopes over 29-31 mm and
/// 31-33 mm within 15 % of each other.
#[must_use]
pub fn linear_middle(slopes: &[f64; 4]) -> bool {
    slopes[2] > 0.0 && (slopes[3] / slopes[2] - 1.0).abs() < 0.15
}

/// Drive the test point down at constant speed to 33 mm, at 10, 20 and 40 mm/s; the
/// force the driver applies against the displacement. A fourth run, the control, is
/// the slowest drive with linear springs (`k1 = 0`, the same `k2`): the checks must
/// tell the law from it.
#[must_use]
pub fn nonlinearity() -> Experiment {
    let speeds = [0.01, 0.02, 0.04];
    let mut ex = Experiment {
        name: "nonlinearity",
        ..Experiment::default()
    };
    let material = cube_material(0.5);
    let mut curves = Vec::new();
    for &speed in &speeds {
        let (disp, force, active) = drive_curve(&material, speed);
        curves.push((disp.clone(), force.clone()));
        ex.series.push(Series {
            params: vec![
                ("speed", Param::Num(speed)),
                ("k1", Param::Num(f64::from(material.k1))),
                ("k2", Param::Num(f64::from(material.k2))),
            ],
            columns: vec![
                ("displacement", disp),
                ("force", force),
                ("active_strain_limits", active),
            ],
        });
    }
    // The linear control: k1 = 0 and the same k2, the law's own linear branch without
    // its cubic range.
    let at = |c: &(Vec<f64>, Vec<f64>), x: f64| interp(&c.0, &c.1, x);
    let mut linear = material;
    linear.k1 = 0.0;
    let (cd, cf, ca) = drive_curve(&linear, speeds[0]);
    let control_at_20 = interp(&cd, &cf, 0.020);
    let law = nonlinearity_slopes(&curves[0].0, &curves[0].1);
    let control = nonlinearity_slopes(&cd, &cf);
    let (d, f) = &curves[0];
    let first_limit = ex.series[0]
        .column("active_strain_limits")
        .and_then(|a| a.iter().position(|n| *n > 0.0))
        .map_or(f64::NAN, |k| d[k]);
    ex.series.push(Series {
        params: vec![
            ("speed", Param::Num(speeds[0])),
            ("k1", Param::Num(0.0)),
            ("k2", Param::Num(f64::from(linear.k2))),
        ],
        columns: vec![
            ("displacement", cd),
            ("force", cf),
            ("active_strain_limits", ca),
        ],
    });
    let mono = curves
        .iter()
        .all(|(_, f)| f.windows(2).all(|w| w[1] >= w[0] - 1e-9));
    ex.check(
        "force grows monotonically",
        mono,
        format!("{} curves", curves.len()),
    );
    ex.check(
        "nonlinear start (the cubic law)",
        cubic_start(&law),
        format!(
            "slope 8-10 mm = {:.2} N/m is {:.2} times the slope 1-3 mm = {:.2} N/m (needed: > 2)",
            law[1],
            law[1] / law[0],
            law[0]
        ),
    );
    ex.check(
        "near-linear middle",
        linear_middle(&law),
        format!(
            "slope 29-31 mm = {:.1} N/m, 31-33 mm = {:.1} N/m ({:+.1}%, needed: within 15%)",
            law[2],
            law[3],
            100.0 * (law[3] / law[2] - 1.0)
        ),
    );
    ex.check(
        "the linear control has no cubic start",
        !cubic_start(&control),
        format!(
            "k1 = 0, k2 = {:.2} N/m (force at 20 mm {:.4} N, the law's {:.4} N): slope 8-10 mm / 1-3 mm = {:.2}",
            linear.k2,
            control_at_20,
            at(&curves[0], 0.020),
            control[1] / control[0]
        ),
    );
    ex.check(
        "the strain limits engage within the stroke",
        first_limit.is_finite(),
        format!(
            "first strain limit carrying load at {:.1} mm",
            first_limit * 1e3
        ),
    );
    let at = |k: usize, x: f64| interp(&curves[k].0, &curves[k].1, x);
    let faster = (1..speeds.len())
        .all(|k| at(k, 0.005) > at(k - 1, 0.005) && at(k, 0.010) > at(k - 1, 0.010));
    ex.check(
        "faster drive needs more force",
        faster,
        format!(
            "force at 5 mm: {}; at 10 mm: {}",
            (0..speeds.len())
                .map(|k| format!("{:.4} N", at(k, 0.005)))
                .collect::<Vec<_>>()
                .join(" < "),
            (0..speeds.len())
                .map(|k| format!("{:.4} N", at(k, 0.010)))
                .collect::<Vec<_>>()
                .join(" < ")
        ),
    );
    ex.summary = vec![
        ("force_at_stroke_slowest".into(), *f.last().unwrap_or(&0.0)),
        (
            "force_at_stroke_fastest".into(),
            *curves[speeds.len() - 1].1.last().unwrap_or(&0.0),
        ),
        ("slope_1_3mm".into(), law[0]),
        ("slope_8_10mm".into(), law[1]),
        ("slope_29_31mm".into(), law[2]),
        ("slope_31_33mm".into(), law[3]),
        ("first_strain_limit_at".into(), first_limit),
        ("control_k2".into(), f64::from(linear.k2)),
        ("control_slope_1_3mm".into(), control[0]),
        ("control_slope_8_10mm".into(), control[1]),
        ("control_slope_29_31mm".into(), control[2]),
        ("control_slope_31_33mm".into(), control[3]),
        ("max_displacement".into(), *d.last().unwrap_or(&0.0)),
    ];
    ex
}

/// Constant downward force on the test point for several `b1`; displacement over time.
#[must_use]
pub fn creep() -> Experiment {
    let b1s = [0.3_f32, 1.0, 3.0];
    let load = 0.15_f32;
    let duration = 3.0;
    let mut ex = Experiment {
        name: "creep",
        ..Experiment::default()
    };
    let settings = cube_settings();
    let mut finals = Vec::new();
    let mut early = Vec::new();
    let mut settled = true;
    let mut details = Vec::new();
    for &b1 in &b1s {
        let (mut world, test) = cube_scene(&cube_material(b1), settings, false);
        let z0 = world.positions()[test.0 as usize].z;
        world
            .set_external_force(test, Vec3::new(0.0, 0.0, -load))
            .expect("node exists");
        let (mut time, mut disp) = (vec![0.0], vec![0.0]);
        for _ in 0..steps_for(duration, &settings) {
            world.step();
            time.push(world.time());
            disp.push(f64::from(z0 - world.positions()[test.0 as usize].z));
        }
        let last = *disp.last().unwrap_or(&0.0);
        let at90 = interp(&time, &disp, 0.9 * duration);
        let change = (last - at90).abs() / last.abs().max(1e-12);
        settled &= change < 0.02;
        details.push(format!("b1 = {b1}: last-10% change {:.2}%", 100.0 * change));
        finals.push(last);
        early.push(interp(&time, &disp, 0.1));
        ex.series.push(Series {
            params: vec![("b1", Param::Num(f64::from(b1)))],
            columns: vec![("time", time), ("displacement", disp)],
        });
    }
    ex.check("displacement settles", settled, details.join("; "));
    let ordered = early.windows(2).all(|w| w[1] < w[0]);
    ex.check(
        "larger b1 creeps slower",
        ordered,
        format!(
            "displacement at 0.1 s: {:?} mm",
            early
                .iter()
                .map(|d| (d * 1e4).round() / 10.0)
                .collect::<Vec<_>>()
        ),
    );
    let (lo, hi) = finals
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let spread = (hi - lo) / hi.abs().max(1e-12);
    ex.check(
        "settled displacements agree",
        spread < 0.05,
        format!(
            "spread {:.2}% (settled {:.3}..{:.3} mm)",
            100.0 * spread,
            lo * 1e3,
            hi * 1e3
        ),
    );
    ex.summary = vec![
        ("load".into(), f64::from(load)),
        ("settled_displacement".into(), hi),
        ("settled_spread".into(), spread),
    ];
    for (k, b1) in b1s.iter().enumerate() {
        ex.summary
            .push((format!("displacement_at_0.1s_b1_{b1}"), early[k]));
    }
    ex
}

/// The relaxation half-decay time of a force series held from `hold_start` (s) on:
/// the first sample after `hold_start` (the first held frame) is the baseline, the
/// last sample the asymptote, and the time to lose half of the difference is found
/// by linear interpolation between the two samples that bracket it. Returns the
/// baseline's index and the time (s; NaN if the force never gets there).
#[must_use]
pub fn half_decay(time: &[f64], force: &[f64], hold_start: f64) -> (usize, f64) {
    let half_frame = 0.5 * (time.get(1).copied().unwrap_or(0.0) - time[0]);
    let first = time
        .iter()
        .position(|t| *t > hold_start + half_frame)
        .unwrap_or(time.len() - 1);
    let end = *force.last().unwrap_or(&f64::NAN);
    let half = end + 0.5 * (force[first] - end);
    let t = (first + 1..force.len())
        .find(|&k| force[k] <= half)
        .map_or(f64::NAN, |k| {
            let (f0, f1) = (force[k - 1], force[k]);
            let s = (f0 - half) / (f0 - f1);
            time[k - 1] + s * (time[k] - time[k - 1])
        });
    (first, t - time[first])
}

/// Drive the test point to 20 mm over 0.5 s, hold 2 s; reaction force over time for
/// several `b1`.
#[must_use]
pub fn relaxation() -> Experiment {
    let b1s = [1.0_f32, 3.0, 10.0];
    let stroke = 0.020_f64;
    let (ramp, hold) = (0.5, 2.0);
    let mut ex = Experiment {
        name: "relaxation",
        ..Experiment::default()
    };
    let settings = cube_settings();
    let mut decays = true;
    let mut halves = Vec::new();
    let mut drops = Vec::new();
    let mut details = Vec::new();
    for &b1 in &b1s {
        let (mut world, test) = cube_scene(&cube_material(b1), settings, true);
        let x0 = world.positions()[test.0 as usize];
        let (mut time, mut force) = (vec![0.0], vec![0.0]);
        for _ in 0..steps_for(ramp + hold, &settings) {
            let t = world.time() + f64::from(settings.frame_dt);
            let d = stroke * (t / ramp).min(1.0);
            world
                .set_kinematic_target(test, x0 - Vec3::Z * d as f32)
                .expect("test node is kinematic");
            world.step();
            time.push(world.time());
            force.push(-f64::from(world.reaction_force(&[test]).z));
        }
        let f_hold = interp(&time, &force, ramp);
        let f_end = *force.last().unwrap_or(&0.0);
        // The dashpots unload at once when the driver stops (their rate drops with it);
        // what follows is the relaxation proper, the interior flowing to rest. Its
        // baseline is the first held frame, one frame after the drive stops.
        let (first, t_half) = half_decay(&time, &force, ramp);
        let f_first = force[first];
        let drop = 1.0 - f_end / f_first;
        decays &= drop > 0.05;
        drops.push((format!("hold_decay_b1_{b1}"), drop));
        details.push(format!(
            "b1 = {b1}: at the end of the push {f_hold:.4} N, first held frame {f_first:.4} N, end {f_end:.4} N ({:.1}% below the first held frame), half-decay time {t_half:.4} s",
            100.0 * drop
        ));
        halves.push(t_half);
        ex.series.push(Series {
            params: vec![("b1", Param::Num(f64::from(b1)))],
            columns: vec![("time", time), ("force", force)],
        });
    }
    ex.check(
        "force decays during the hold by more than 5%",
        decays,
        details.join("; "),
    );
    let slower = halves.windows(2).all(|w| w[1] > w[0]);
    ex.check(
        "decay slower for larger b1",
        slower,
        format!(
            "half-decay times {} s",
            halves
                .iter()
                .map(|h| format!("{h:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    );
    for (k, b1) in b1s.iter().enumerate() {
        ex.summary
            .push((format!("half_decay_time_b1_{b1}"), halves[k]));
    }
    ex.summary.extend(drops);
    ex
}
