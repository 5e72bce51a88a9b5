//! Recovery from an inverted state (the seed's figure 16), with the paper's
//! cubic-then-linear law.
//!
//! A body with some nodes pinned is put by a prescribed displacement into a
//! degenerate state, released, and the largest node distance from rest (over the
//! body's size) is tracked for 2 s. The starts ([`RecoveryStart`]):
//!
//! - **mirrored** (the cube only): every node mirrored through the pinned base and
//!   squashed to half height (`z → −z/2`), so the top face sits 30 mm below the
//!   bottom face and every tet has negative volume;
//! - **flattened**: every free node moved along `z` onto one plane (the cube's pinned
//!   base `z = 0`; for the liver the horizontal plane through its centroid), so every
//!   tet with a free corner has zero or near-zero volume;
//! - **random**: every free node placed at a uniformly random point of the rest
//!   bounding box (a seeded generator, so the run is repeatable).
//!
//! The bodies ([`RecoveryBody`]): the cube of the cube experiments (60 mm, 6³ cells,
//! bottom pinned) with the experiments' law `k2 = 50 N/m`, `e* = 4 mm`
//! (`k1 ≈ 1.04e6 N/m³`), and the procedural liver of 450 nodes with
//! [`Material::liver`], pinned at its ligaments. Gravity is off: rest is the only
//! equilibrium. The method (springs + constraints) is run from every start, and the
//! conventional mass-spring model (springs only) from the mirrored cube.

use super::cube::{cube_material, cube_settings, CUBE_CELLS, CUBE_EDGE};
use super::{Experiment, Param, Series};
use crate::data::NodeKind;
use crate::geometry::procedural::{box_tets, liver_default};
use crate::material::Material;
use crate::scenes::{pin_liver_ligaments, scene_settings, LIVER_CENTER};
use crate::{SceneBuilder, World};
use glam::Vec3;

/// How long a run lasts after release (s).
pub const RECOVERY_SECONDS: f64 = 2.0;

/// The seeds of the random starts the experiment runs.
pub const RECOVERY_SEEDS: [u64; 3] = [1, 2, 3];

/// The body of a recovery run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecoveryBody {
    /// The 60 mm cube of the cube experiments, bottom face pinned.
    Cube,
    /// The procedural liver (450 nodes), pinned at its ligaments.
    Liver,
}

/// The displaced state a recovery run starts from (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecoveryStart {
    /// Mirrored through the pinned base and squashed to half height (`z → −z/2`).
    Mirrored,
    /// Every free node moved along `z` onto one plane.
    Flattened,
    /// Every free node at a random point of the rest bounding box (the seed).
    Random(u64),
}

impl RecoveryStart {
    /// A short label (`mirrored`, `flattened`, `random-SEED`).
    #[must_use]
    pub fn label(&self) -> String {
        match self {
            Self::Mirrored => "mirrored".into(),
            Self::Flattened => "flattened".into(),
            Self::Random(s) => format!("random-{s}"),
        }
    }
}

/// A recovery scene, already put into its start state.
#[derive(Clone, Debug)]
pub struct RecoveryScene {
    /// The world, at the start state with zero velocity.
    pub world: World,
    /// Rest position of every node (m).
    pub rest: Vec<Vec3>,
    /// The size errors are measured against (m): the cube's edge, the liver's longest
    /// bounding-box side.
    pub size: f32,
}

/// The recovery material: the cube material with `b1 = 0.05 N·s/m`, `b0 = 0.02 N·s/m`
/// and the cube experiments' cubic-then-linear law (`k2 = 50 N/m`, `e* = 4 mm`).
/// Without `constraints` the strain limits and tet volumes are removed (the
/// conventional mass-spring model).
#[must_use]
pub fn recovery_material(constraints: bool) -> Material {
    let mut m = cube_material(0.05);
    m.b0 = 0.02;
    if !constraints {
        m.strain_limit = None;
        m.volume_compliance = None;
    }
    m
}

/// A small repeatable generator (SplitMix64) for the random starts.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform number in `[0, 1)`.
fn unit(state: &mut u64) -> f32 {
    (splitmix(state) >> 40) as f32 / (1u64 << 24) as f32
}

/// The recovery scene of `body` from `start`; without `constraints` the body has no
/// strain limits or tet volumes (the conventional mass-spring model).
///
/// # Panics
/// Never for the fixed meshes it builds (the builds are checked by the tests).
#[must_use]
pub fn recovery_scene(
    body: RecoveryBody,
    start: RecoveryStart,
    constraints: bool,
) -> RecoveryScene {
    let mut scene = SceneBuilder::new();
    let (mesh, size) = match body {
        RecoveryBody::Cube => {
            let h = CUBE_EDGE / 2.0;
            let mesh = box_tets(
                Vec3::new(-h, -h, 0.0),
                Vec3::splat(CUBE_EDGE),
                [CUBE_CELLS; 3],
            );
            let b = scene.solid("cube", &mesh, &recovery_material(constraints));
            scene.pin_where(b, |p| p.z < 1e-6);
            scene.settings(cube_settings());
            (mesh, CUBE_EDGE)
        }
        RecoveryBody::Liver => {
            let mesh = liver_default(LIVER_CENTER);
            let mut m = Material::liver();
            if !constraints {
                m.strain_limit = None;
                m.volume_compliance = None;
            }
            let b = scene.solid("liver", &mesh, &m);
            pin_liver_ligaments(&mut scene, b, &mesh);
            let mut s = scene_settings();
            s.gravity = Vec3::ZERO;
            scene.settings(s);
            let (lo, hi) = bounds(&mesh.positions);
            (mesh, (hi - lo).max_element())
        }
    };
    let (mut world, _) = scene.build().expect("the recovery scene is valid");
    let rest = mesh.positions.clone();
    let free: Vec<bool> = world
        .nodes()
        .kinds
        .iter()
        .map(|k| *k == NodeKind::Dynamic)
        .collect();
    let (lo, hi) = bounds(&rest);
    let plane = match body {
        RecoveryBody::Cube => 0.0,
        RecoveryBody::Liver => rest.iter().map(|p| p.z).sum::<f32>() / rest.len() as f32,
    };
    let mut state = match start {
        RecoveryStart::Random(s) => s,
        _ => 0,
    };
    let placed: Vec<Vec3> = rest
        .iter()
        .zip(&free)
        .map(|(p, &f)| match start {
            RecoveryStart::Mirrored => Vec3::new(p.x, p.y, -0.5 * p.z),
            _ if !f => *p,
            RecoveryStart::Flattened => Vec3::new(p.x, p.y, plane),
            RecoveryStart::Random(_) => {
                let u = Vec3::new(unit(&mut state), unit(&mut state), unit(&mut state));
                lo + u * (hi - lo)
            }
        })
        .collect();
    world.set_positions(&placed).expect("same node count");
    RecoveryScene { world, rest, size }
}

fn bounds(p: &[Vec3]) -> (Vec3, Vec3) {
    p.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(a, b), q| (a.min(*q), b.max(*q)),
    )
}

/// Largest node distance from rest over the body's size.
#[must_use]
pub fn max_error(world: &World, rest: &[Vec3], size: f32) -> f64 {
    world
        .positions()
        .iter()
        .zip(rest)
        .map(|(x, r)| f64::from((*x - *r).length()))
        .fold(0.0, f64::max)
        / f64::from(size)
}

/// One run: times, errors, the signed volume ratio at release and the number of tets
/// not positive at the end.
fn run(body: RecoveryBody, start: RecoveryStart, constraints: bool) -> Run {
    let RecoveryScene {
        mut world,
        rest,
        size,
    } = recovery_scene(body, start, constraints);
    let frame = f64::from(world.settings().frame_dt);
    let released = world.body_volume(0) / world.bodies()[0].rest_volume;
    let (mut t, mut e) = (vec![0.0], vec![max_error(&world, &rest, size)]);
    for f in 1..=(RECOVERY_SECONDS / frame).round() as usize {
        world.step();
        t.push(f as f64 * frame);
        e.push(max_error(&world, &rest, size));
    }
    let x = world.positions();
    let not_positive = world.bodies()[0]
        .tets
        .iter()
        .filter(|t| {
            let p = t.map(|i| x[i as usize]);
            (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]) <= 0.0
        })
        .count();
    Run {
        t,
        e,
        released,
        not_positive,
    }
}

struct Run {
    t: Vec<f64>,
    e: Vec<f64>,
    released: f64,
    not_positive: usize,
}

impl Run {
    fn last(&self) -> f64 {
        *self.e.last().unwrap_or(&f64::NAN)
    }

    /// The time from which the error stays within 1 %.
    fn recovered_at(&self) -> f64 {
        self.t
            .iter()
            .zip(&self.e)
            .rev()
            .take_while(|(_, e)| **e <= 0.01)
            .last()
            .map_or(f64::NAN, |(t, _)| *t)
    }
}

/// The recovery experiment.
#[must_use]
pub fn recovery() -> Experiment {
    let mut ex = Experiment {
        name: "recovery",
        ..Experiment::default()
    };
    let mut cases = vec![
        (RecoveryBody::Cube, RecoveryStart::Mirrored, true),
        (RecoveryBody::Cube, RecoveryStart::Mirrored, false),
        (RecoveryBody::Cube, RecoveryStart::Flattened, true),
    ];
    for s in RECOVERY_SEEDS {
        cases.push((RecoveryBody::Cube, RecoveryStart::Random(s), true));
    }
    cases.push((RecoveryBody::Liver, RecoveryStart::Flattened, true));
    for s in RECOVERY_SEEDS {
        cases.push((RecoveryBody::Liver, RecoveryStart::Random(s), true));
    }
    for (body, start, constraints) in cases {
        let r = run(body, start, constraints);
        let model = if constraints { "xpbd+msd" } else { "msd" };
        let b = match body {
            RecoveryBody::Cube => "cube",
            RecoveryBody::Liver => "liver",
        };
        // The mirrored cube keeps the figure names it had before the other starts.
        let key = if (body, start) == (RecoveryBody::Cube, RecoveryStart::Mirrored) {
            model.to_string()
        } else {
            format!("{b}_{}_{model}", start.label())
        };
        ex.summary
            .push((format!("{key}_final_max_error"), r.last()));
        ex.summary
            .push((format!("{key}_recovered_at"), r.recovered_at()));
        ex.summary
            .push((format!("{key}_volume_ratio_when_released"), r.released));
        ex.summary.push((
            format!("{key}_tets_not_positive_at_end"),
            r.not_positive as f64,
        ));
        if constraints {
            ex.check(
                format!("{b} recovers from {} within 2 s", start.label()),
                r.last() <= 0.01,
                format!(
                    "max error {:.3}% of the size after 2 s (signed volume ratio when released {:.2}); within 1% from t = {:.2} s; {} tets not positive at the end",
                    100.0 * r.last(),
                    r.released,
                    r.recovered_at(),
                    r.not_positive
                ),
            );
        }
        ex.series.push(Series {
            params: vec![
                ("model", Param::Text(model.into())),
                ("body", Param::Text(b.into())),
                ("start", Param::Text(start.label())),
            ],
            columns: vec![("time", r.t), ("max_error", r.e)],
        });
    }
    ex
}
