//! The stress matrix: hostile inputs, each run with viscera's method and with the
//! seed's conventional mass-spring model (springs only), and classified by what the
//! caller saw.
//!
//! # Cases
//! Unless a case says otherwise the body is a 6 × 4 × 4 cm box of 6 × 4 × 4 cells
//! (175 nodes, 576 tets), pinned on its `x = 0` face, with the soft-tissue material,
//! at the default settings (60 frames/s, 8 substeps, 4 sweeps, adaptive substepping
//! up to 512) but no gravity, pulled down by 0.02 N on its far corner during a
//! hostile phase, then released (the pull and any hostile load taken away) for a
//! second.
//!
//! | case | hostile input |
//! |---|---|
//! | `ordinary` | none: the box under the pull for 2 s, then released (the baseline the box cases are read against) |
//! | `dt_0.1s` | frames of 0.1 s with one substep (2 s, then 1 s released) |
//! | `stiffness_1pa` | a 1 Pa tissue: springs `k2 = 0.01 N/m` (1 Pa × 1 cm), `k1 = 0`, tet volumes at `κ = 1 Pa` (it cannot keep its volume under the pull, so its volume is not judged) |
//! | `stiffness_1e9pa` | a 1 GPa tissue: `k2 = 1e7 N/m`, `k1 = 0`, `κ = 1 GPa` |
//! | `compliance_0` | hard strain limits (±5 %) and hard tet volumes (compliance 0) |
//! | `masses_6_orders` | node masses from 1 mg to 1 kg: `10^(i mod 7 − 6)` kg for node `i` |
//! | `huge_load` | 1e9 N on the far corner for 10 frames, then removed (2 s released) |
//! | `inverted` | every node mirrored through the pinned face to `x → −0.5 x` (the body turned inside out), then released for 3 s |
//! | `all_pinned` | every node pinned |
//! | `one_tet` | a body of one tet, three nodes pinned, the fourth pulled |
//! | `coincident_nodes` | three nodes of the box moved onto the far corner (zero-length springs, degenerate tets) |
//! | `tool_yank_10m_s` | the cholecystectomy scene (gravity on); after 0.2 s the grasper jumps above the liver's `−x` end and sweeps at 10 m/s along x through the liver's top 5 mm, to 2 cm past its `+x` end, and stays there (1 s hostile, 1 s after) |
//!
//! Three models run each case: `method` (springs and constraints, the springs as
//! explicit forces: the defaults), `method-constraint` (the same, the springs solved
//! in the projection, [`crate::SpringMode::Constraint`]) and `msd`, the seed's
//! conventional mass-spring model: the same scene with the material's strain limits
//! and volume constraints removed. All three run under the same substep policy, the
//! scene's: its `substeps`, split further by adaptive substepping up to
//! `max_substeps` (512) wherever explicit springs are past their stability bound
//! ([`World::step`]). That applies to `method` and `msd`; `method-constraint` has no
//! explicit spring force to bound, so it keeps the scene's `substeps`.
//!
//! # Outcomes
//! Each frame the run records whether the step's fault check
//! ([`crate::solver::guard`]) rolled an island back, and [`classify`] reads that
//! record and the end state:
//! - **held**: no fault in any frame, and a sane end state.
//! - **recovered**: faults, but in no more than half of the frames and no more than
//!   half of the hostile phase's frames, none in the last quarter of the frames
//!   ([`CLEAN_TAIL`], rounded up to whole frames), and a sane end state.
//! - **failed**: anything else: a panic, a non-finite position or velocity handed to
//!   the caller, an end state that is not sane, a run rolled back in most of its
//!   frames or of its hostile frames (the guard then kept the body at its last good
//!   state instead of stepping the case: nothing was simulated), or a fault in the
//!   last quarter.
//!
//! The end state is *sane* when every position and velocity is finite, (where the
//! case keeps volume) every body's volume ratio is in `[0.5, 1.5]` (not collapsed,
//! not inverted), and every movable node is within [`RETURN_TOLERANCE`] (2 %) of the
//! scene's rest diagonal (the diagonal of the rest positions' bounding box, pinned
//! nodes included: 1.65 mm for the box) from its reference:
//! - the box cases pulled and released (`ordinary`, `dt_0.1s`, the stiffnesses,
//!   `compliance_0`, the masses): the same case, model and load history stepped at
//!   [`REFERENCE_SUBSTEP`] (64 substeps of a 1/60 s frame), where the physics has gone
//!   by the end. Not rest: the paper's cubic law has no stiffness at rest, so the
//!   released box creeps back over tens of seconds (the ordinary box is 18.4 mm from
//!   rest 1 s after the release, 5.8 mm after 30 s; with linear springs it is back in
//!   a second: `tests/tests/stress.rs`), and a rule against rest would fail the
//!   baseline itself;
//!   `one_tet` (pulled and released the same way) is judged so too;
//! - rest where the load goes away and the body must be back where it started:
//!   `huge_load` (rolled back, it never moved), `inverted` (the repair puts every tet
//!   back on its rest shape), `all_pinned`;
//! - where the case keeps a load on (the tool case: gravity, the grasper left 2 cm
//!   past the liver), the same model's scene stepped as many frames with the grasper
//!   left at its start pose (its static state under gravity, as far as that run has
//!   reached it).
//!
//! A scene the builder refuses (`coincident_nodes`: zero-length springs, which have
//! no direction to pull along) is reported apart as **refused**, with the builder's
//! error as the detail: nothing is stepped, so it is neither held nor failed. Refusing
//! is the right answer there, and the caller gets an error naming the nodes, never a
//! broken world.

use crate::geometry::procedural::box_tets;
use crate::geometry::TetMesh;
use crate::scenes::DefaultScene;
use crate::{Material, NodeId, SceneBuilder, SolverSettings, StrainLimit, ToolPose, World};
use glam::Vec3;

/// The case names, in report order.
pub const CASES: [&str; 12] = [
    "ordinary",
    "dt_0.1s",
    "stiffness_1pa",
    "stiffness_1e9pa",
    "compliance_0",
    "masses_6_orders",
    "huge_load",
    "inverted",
    "all_pinned",
    "one_tet",
    "coincident_nodes",
    "tool_yank_10m_s",
];

/// The model a case runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    /// viscera's method: springs and constraints, the springs as explicit forces
    /// (the default spring mode).
    Method,
    /// The method with the springs solved inside the projection
    /// ([`crate::SpringMode::Constraint`]).
    MethodConstraint,
    /// The method with vertex block descent ([`crate::SpringMode::Vbd`]).
    MethodVbd,
    /// The method with Newton's method on implicit Euler
    /// ([`crate::SpringMode::Newton`]).
    MethodNewton,
    /// The conventional mass-spring model: springs only.
    Msd,
}

impl Model {
    /// `method`, `method-constraint`, `method-vbd`, `method-newton` or `msd`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Method => "method",
            Self::MethodConstraint => "method-constraint",
            Self::MethodVbd => "method-vbd",
            Self::MethodNewton => "method-newton",
            Self::Msd => "msd",
        }
    }
}

/// How a case ended (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// No fault in any frame, and a sane end state.
    Held,
    /// Faults, then none in at least the last quarter of the frames
    /// ([`CLEAN_TAIL`]), rolled back in at most half of the frames (and of the
    /// hostile phase's), and a sane end state.
    Recovered,
    /// Anything else: a panic, a non-finite value reaching the caller, an end state
    /// that is not sane, rolled back in most frames, or a fault in the last quarter.
    Failed,
    /// The builder refused the scene with an error naming what is wrong: nothing was
    /// stepped. Not a run's outcome; see the [module docs](self) for why it is reported
    /// apart.
    Refused,
}

impl Outcome {
    /// `held`, `recovered`, `failed` or `refused`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Held => "held",
            Self::Recovered => "recovered",
            Self::Failed => "failed",
            Self::Refused => "refused",
        }
    }
}

/// The share of a run's frames, counted from its end, that must be free of faults for
/// a run with faults to count as [`Outcome::Recovered`]: a quarter.
pub const CLEAN_TAIL: f64 = 0.25;

/// How near its reference (rest, or the undisturbed run) a sane end state must be:
/// every movable node within this share of the scene's rest diagonal, 2 %.
pub const RETURN_TOLERANCE: f32 = 0.02;

/// What a run recorded: the input of [`classify`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RunRecord {
    /// Frames of the hostile phase (the run's first frames; 0 where the hostile input
    /// is the initial state).
    pub hostile_frames: usize,
    /// For each frame stepped, in order, whether the fault check
    /// ([`crate::solver::guard`]) restored an island in it.
    pub faulted: Vec<bool>,
    /// Why the run did not end in a sane state (or why it stopped early), `None`
    /// where it did.
    pub not_sane: Option<String>,
}

/// Classifies a run by the rules of the [module docs](self), with the reason in words.
///
/// Failed, in this order: the end state is not sane; rolled back in more than half of
/// the frames, or of the hostile phase's frames; a fault in the last
/// `⌈CLEAN_TAIL × frames⌉` frames. Otherwise held without a fault, recovered with one.
#[must_use]
pub fn classify(r: &RunRecord) -> (Outcome, String) {
    let n = r.faulted.len();
    let count = |f: &[bool]| f.iter().filter(|&&x| x).count();
    let total = count(&r.faulted);
    let h = r.hostile_frames.min(n);
    let hostile = count(&r.faulted[..h]);
    let rolled = if h > 0 && h < n {
        format!("rolled back in {total} of {n} frames ({hostile} of the {h} hostile ones)")
    } else {
        format!("rolled back in {total} of {n} frames")
    };
    if let Some(why) = &r.not_sane {
        return (Outcome::Failed, format!("{why}; {rolled}"));
    }
    if total == 0 {
        return (Outcome::Held, format!("no fault in {n} frames"));
    }
    if 2 * total > n || 2 * hostile > h {
        return (Outcome::Failed, format!("{rolled}: most of them"));
    }
    let tail = ((CLEAN_TAIL * n as f64).ceil() as usize).min(n);
    let last = r.faulted.iter().rposition(|&x| x).unwrap_or(0) + 1;
    if last > n - tail {
        return (
            Outcome::Failed,
            format!("{rolled}, the last at frame {last}: inside the last {tail} frames"),
        );
    }
    (
        Outcome::Recovered,
        format!(
            "{rolled}, none after frame {last} (the last {} frames clean)",
            n - last
        ),
    )
}

/// One case's result.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseResult {
    /// The case's name (one of [`CASES`]).
    pub name: &'static str,
    /// The model it ran.
    pub model: Model,
    /// How it ended.
    pub outcome: Outcome,
    /// What happened, in words and numbers.
    pub detail: String,
    /// The frames it stepped and which of them faulted (empty for a refused scene or
    /// a panic).
    pub record: RunRecord,
    /// The most substeps a frame took (adaptive substepping included).
    pub most_substeps: u32,
    /// The end state's largest node distance from its reference (m), where the run
    /// got that far.
    pub end_distance: Option<f32>,
    /// The distance the end state had to be within: [`RETURN_TOLERANCE`] × the
    /// scene's rest diagonal (m).
    pub tolerance: f32,
}

/// Runs every case with both models, method first.
#[must_use]
pub fn stress_matrix() -> Vec<CaseResult> {
    let mut out = Vec::new();
    for name in CASES {
        for model in [
            Model::Method,
            Model::MethodConstraint,
            Model::MethodVbd,
            Model::MethodNewton,
            Model::Msd,
        ] {
            out.push(run_case(name, model));
        }
    }
    out
}

/// The box of the cases, its pinned nodes and its far corner.
fn box_mesh() -> (TetMesh, Vec<u32>, u32) {
    let mesh = box_tets(Vec3::ZERO, Vec3::new(0.06, 0.04, 0.04), [6, 4, 4]);
    let pinned = (0..mesh.positions.len() as u32)
        .filter(|&i| mesh.positions[i as usize].x < 1e-4)
        .collect();
    let far = (0..mesh.positions.len() as u32)
        .max_by(|&i, &j| {
            let (p, q) = (mesh.positions[i as usize], mesh.positions[j as usize]);
            (p.x + p.y + p.z).total_cmp(&(q.x + q.y + q.z))
        })
        .unwrap_or(0);
    (mesh, pinned, far)
}

/// The ordinary case's load history on the box of the cases with `material` at
/// `settings` (gravity off): the box pulled by [`PULL`] on its far corner for 2 s, then
/// released for `release_seconds` (whole frames of `settings.frame_dt`). Returns the
/// world at the end, its faults included, or the builder's refusal.
///
/// # Errors
/// Where the builder refuses the material or the settings.
pub fn pulled_and_released(
    material: Material,
    settings: SolverSettings,
    release_seconds: f32,
) -> Result<World, String> {
    let hostile = (2.0 / settings.frame_dt).round() as usize;
    let mut p = box_plan(Model::Method, material, settings, |_, _, _| {}, hostile)?;
    p.release_frames = (release_seconds / settings.frame_dt).round() as usize;
    for k in 0..p.hostile_frames + p.release_frames {
        p.advance(k);
    }
    Ok(p.world)
}

fn for_model(m: Material, model: Model) -> Material {
    match model {
        Model::Method | Model::MethodConstraint | Model::MethodVbd | Model::MethodNewton => m,
        Model::Msd => Material {
            strain_limit: None,
            volume_compliance: None,
            ..m
        },
    }
}

/// What a case does to the world before a hostile frame (given its index).
type Drive = Box<dyn FnMut(&mut World, usize)>;

/// What a run is: a world and how to drive it.
struct Plan {
    world: World,
    hostile_frames: usize,
    release_frames: usize,
    /// Whether the body must end near its rest volume (not for a 1 Pa tissue, which
    /// cannot hold its shape under any load).
    keeps_volume: bool,
    /// Called before each hostile frame with the frame index.
    drive: Drive,
    /// Called once when the release phase starts.
    release: Box<dyn FnMut(&mut World)>,
    /// What the end state is measured against.
    reference: Reference,
}

/// What a case's end state must return to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reference {
    /// The rest positions: the case removes its load and the body is back at rest
    /// (an inversion undone, a load rolled back, a body of one tet).
    Rest,
    /// The same case (same model, material, load history and frames) stepped at
    /// [`REFERENCE_SUBSTEP`]: where the box's physics has gone by the end, since the
    /// paper's cubic law has no stiffness at rest and a released box creeps back to
    /// rest over tens of seconds (see the module docs).
    Converged,
    /// The same model's scene stepped as many frames with no hostile input: the case
    /// keeps a load (gravity) on.
    Undisturbed,
}

impl Plan {
    /// Step frame `k` (from 0) of the plan: the hostile input before each hostile
    /// frame, the release before the first frame after them.
    fn advance(&mut self, k: usize) {
        if k < self.hostile_frames {
            (self.drive)(&mut self.world, k);
        } else if k == self.hostile_frames {
            (self.release)(&mut self.world);
        }
        self.world.step();
    }
}

fn built(scene: &SceneBuilder) -> Result<World, String> {
    scene
        .build()
        .map(|(w, _)| w)
        .map_err(|e| format!("the builder refused it: {e}"))
}

/// The ordinary load of the box cases: 0.02 N downward on the far corner during the
/// hostile phase, taken away for the release.
pub const PULL: Vec3 = Vec3::new(0.0, 0.0, -0.02);

fn pulled(world: World, far: u32, hostile_frames: usize, release_frames: usize) -> Plan {
    Plan {
        world,
        hostile_frames,
        release_frames,
        keeps_volume: true,
        drive: Box::new(move |w, _| {
            let _ = w.set_external_force(NodeId(far), PULL);
        }),
        release: Box::new(move |w| {
            let _ = w.set_external_force(NodeId(far), Vec3::ZERO);
        }),
        reference: Reference::Rest,
    }
}

fn box_plan(
    model: Model,
    material: Material,
    settings: SolverSettings,
    edit: impl FnOnce(&mut SceneBuilder, crate::BodyId, &TetMesh),
    hostile_frames: usize,
) -> Result<Plan, String> {
    let (mesh, pinned, far) = box_mesh();
    let mut scene = SceneBuilder::new();
    let body = scene.solid("box", &mesh, &for_model(material, model));
    scene.pin(body, &pinned);
    scene.settings(SolverSettings {
        gravity: Vec3::ZERO,
        ..settings
    });
    edit(&mut scene, body, &mesh);
    let mut p = pulled(built(&scene)?, far, hostile_frames, 60);
    p.reference = Reference::Converged;
    Ok(p)
}

fn plan(name: &str, model: Model) -> Result<Plan, String> {
    let soft = Material::soft_tissue();
    let default = SolverSettings::default();
    match name {
        "ordinary" => box_plan(model, soft, default, |_, _, _| {}, 120),
        "dt_0.1s" => {
            let mut p = box_plan(
                model,
                soft,
                SolverSettings {
                    frame_dt: 0.1,
                    substeps: 1,
                    ..default
                },
                |_, _, _| {},
                20,
            )?;
            p.release_frames = 10;
            Ok(p)
        }
        "stiffness_1pa" => {
            let mut p = box_plan(
                model,
                Material {
                    k1: 0.0,
                    k2: 0.01,
                    volume_compliance: Some(1.0),
                    ..soft
                },
                default,
                |_, _, _| {},
                120,
            )?;
            p.keeps_volume = false;
            Ok(p)
        }
        "stiffness_1e9pa" => box_plan(
            model,
            Material {
                k1: 0.0,
                k2: 1e7,
                volume_compliance: Some(1e-9),
                ..soft
            },
            default,
            |_, _, _| {},
            60,
        ),
        "compliance_0" => box_plan(
            model,
            Material {
                strain_limit: Some(StrainLimit {
                    max_stretch: 0.05,
                    max_compression: 0.05,
                    compliance: 0.0,
                }),
                volume_compliance: Some(0.0),
                ..soft
            },
            default,
            |_, _, _| {},
            120,
        ),
        "masses_6_orders" => box_plan(
            model,
            soft,
            default,
            |s, b, mesh| {
                for i in 0..mesh.positions.len() as u32 {
                    s.node_mass(b, i, 10f32.powi((i % 7) as i32 - 6));
                }
            },
            120,
        ),
        "huge_load" => {
            let (_, _, far) = box_mesh();
            let mut p = box_plan(model, soft, default, |_, _, _| {}, 10)?;
            p.release_frames = 120;
            // Rolled back under the load (no model can step 1e9 N on one node), the
            // box has never moved: it must be at rest.
            p.reference = Reference::Rest;
            p.drive = Box::new(move |w, _| {
                let _ = w.set_external_force(NodeId(far), Vec3::new(0.0, 0.0, 1e9));
            });
            Ok(p)
        }
        "inverted" => {
            let mut p = box_plan(model, soft, default, |_, _, _| {}, 0)?;
            let pushed: Vec<Vec3> = p
                .world
                .positions()
                .iter()
                .map(|q| Vec3::new(-0.5 * q.x, q.y, q.z))
                .collect();
            p.world.set_positions(&pushed).map_err(|e| e.to_string())?;
            p.release_frames = 180;
            // Undone, the inversion leaves the body at rest (its repair puts every
            // tet back on its rest shape).
            p.reference = Reference::Rest;
            Ok(p)
        }
        "all_pinned" => {
            let (mesh, _, far) = box_mesh();
            let mut scene = SceneBuilder::new();
            let body = scene.solid("box", &mesh, &for_model(soft, model));
            let all: Vec<u32> = (0..mesh.positions.len() as u32).collect();
            scene.pin(body, &all);
            Ok(pulled(built(&scene)?, far, 60, 0))
        }
        "one_tet" => {
            let mesh = TetMesh {
                positions: vec![
                    Vec3::ZERO,
                    Vec3::new(0.02, 0.0, 0.0),
                    Vec3::new(0.0, 0.02, 0.0),
                    Vec3::new(0.0, 0.0, 0.02),
                ],
                tets: vec![[0, 1, 2, 3]],
            };
            let mut scene = SceneBuilder::new();
            let body = scene.solid("tet", &mesh, &for_model(soft, model));
            scene.pin(body, &[0, 1, 2]);
            // Pulled and released like the box, it creeps back under the cubic law.
            let mut p = pulled(built(&scene)?, 3, 120, 60);
            p.reference = Reference::Converged;
            Ok(p)
        }
        "coincident_nodes" => {
            let (mut mesh, pinned, far) = box_mesh();
            let p = mesh.positions[far as usize];
            // The far corner's neighbours along the axes collapse onto it.
            let near: Vec<usize> = (0..mesh.positions.len())
                .filter(|&i| {
                    let d = mesh.positions[i] - p;
                    i != far as usize && d.length() < 0.0101
                })
                .take(3)
                .collect();
            for i in near {
                mesh.positions[i] = p;
            }
            let mut scene = SceneBuilder::new();
            let body = scene.solid("box", &mesh, &for_model(soft, model));
            scene.pin(body, &pinned);
            Ok(pulled(built(&scene)?, far, 120, 60))
        }
        "tool_yank_10m_s" => {
            let world = if model == Model::Msd {
                msd_default_scene()?
            } else {
                DefaultScene::try_with_resolution(450, 200)
                    .map_err(|e| e.to_string())?
                    .world
            };
            let tool = crate::ToolId(0);
            let start = world.tools()[0].pose;
            // Across the liver's top: 5 mm below its highest point, from 2 cm beyond
            // its -x end to 2 cm beyond its +x end, along x.
            let liver = &world.bodies()[0];
            let (lo, hi) = (0..liver.node_count() as u32)
                .filter_map(|i| liver.node(i))
                .map(|n| world.positions()[n.0 as usize])
                .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                });
            let mid = 0.5 * (lo + hi);
            let from = Vec3::new(lo.x - 0.02, mid.y, hi.z - 0.005);
            let to = Vec3::new(hi.x + 0.02, mid.y, hi.z - 0.005);
            let speed = 10.0_f32;
            let dt = world.settings().frame_dt;
            Ok(Plan {
                world,
                hostile_frames: 60,
                release_frames: 60,
                keeps_volume: true,
                drive: Box::new(move |w, k| {
                    // Rest for 0.2 s, jump above the start of the path, then sweep.
                    let t = k as f32 * dt;
                    let pose = if t < 0.2 {
                        start
                    } else {
                        let s = ((t - 0.3).max(0.0) * speed / (to - from).length()).min(1.0);
                        let p = from + (to - from) * s;
                        ToolPose {
                            position: if t < 0.3 {
                                from + Vec3::new(0.0, 0.0, 0.05)
                            } else {
                                p
                            },
                            ..start
                        }
                    };
                    let _ = w.set_tool_pose(tool, pose);
                }),
                release: Box::new(|_| {}),
                reference: Reference::Undisturbed,
            })
        }
        other => Err(format!("no stress case named `{other}`")),
    }
}

/// The default scene's organs as the mass-spring model (strain limits and volumes
/// off), for the tool case.
fn msd_default_scene() -> Result<World, String> {
    let ds = DefaultScene::try_with_materials(
        450,
        200,
        &for_model(Material::liver(), Model::Msd),
        &for_model(Material::gallbladder(), Model::Msd),
    )
    .map_err(|e| e.to_string())?;
    Ok(ds.world)
}

/// The first node of `w` with a non-finite position or velocity.
fn non_finite(w: &World) -> Option<usize> {
    let n = w.nodes();
    n.positions
        .iter()
        .zip(&n.velocities)
        .position(|(p, v)| !p.is_finite() || !v.is_finite())
}

/// The largest distance of a movable node from its rest position, and the node.
fn excursion(w: &World) -> (f32, usize) {
    let n = w.nodes();
    let mut out = (0.0_f32, 0);
    for (i, (p, r)) in n.positions.iter().zip(&n.rest_positions).enumerate() {
        let d = (*p - *r).length();
        if n.inv_masses[i] > 0.0 && d > out.0 {
            out = (d, i);
        }
    }
    out
}

/// The end state's check: every body's volume ratio in `[0.5, 1.5]` (where the case
/// keeps volume; bodies with no volume skipped) and every movable node within `tolerance` of `reference`. Returns
/// the largest distance from the reference, or why the state is not sane.
fn end_check(
    w: &World,
    reference: &[Vec3],
    tolerance: f32,
    keeps_volume: bool,
) -> Result<f32, String> {
    if keeps_volume {
        for b in 0..w.bodies().len() {
            let r = w.volume_ratio(b);
            // NaN for a body with no volume of its own (custom bodies).
            if r.is_finite() && !(0.5..=1.5).contains(&r) {
                return Err(format!("body {b} ends with volume ratio {r:.3}"));
            }
        }
    }
    let n = w.nodes();
    let (mut far, mut node) = (0.0_f32, 0);
    for (i, (p, r)) in n.positions.iter().zip(reference).enumerate() {
        let d = (*p - *r).length();
        if n.inv_masses[i] > 0.0 && d > far {
            (far, node) = (d, i);
        }
    }
    if far > tolerance {
        Err(format!(
            "node {node} ends {:.2} mm from its reference, more than {:.2} mm",
            far * 1e3,
            tolerance * 1e3
        ))
    } else {
        Ok(far)
    }
}

/// Runs one case (see the [module docs](self)).
#[must_use]
pub fn run_case(name: &'static str, model: Model) -> CaseResult {
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_inner(name, model)));
    result.unwrap_or_else(|_| CaseResult {
        name,
        model,
        outcome: Outcome::Failed,
        detail: "the step panicked".to_string(),
        record: RunRecord::default(),
        most_substeps: 0,
        end_distance: None,
        tolerance: 0.0,
    })
}

/// The case's plan with the model's settings: `method-constraint` puts the springs
/// in the projection, `method-vbd` solves them by block descent, `method-newton` by
/// Newton's method; every model keeps the scene's substep policy (adaptive
/// substepping up to `max_substeps`).
fn plan_for(name: &str, model: Model) -> Result<Plan, String> {
    let mut p = plan(name, model)?;
    let mode = match model {
        Model::MethodConstraint => Some(crate::SpringMode::Constraint),
        Model::MethodVbd => Some(crate::SpringMode::Vbd),
        Model::MethodNewton => Some(crate::SpringMode::Newton),
        Model::Method | Model::Msd => None,
    };
    if let Some(spring_mode) = mode {
        let s = SolverSettings {
            spring_mode,
            ..*p.world.settings()
        };
        p.world.set_settings(s).map_err(|e| e.to_string())?;
    }
    Ok(p)
}

fn run_inner(name: &'static str, model: Model) -> CaseResult {
    let mut out = CaseResult {
        name,
        model,
        outcome: Outcome::Failed,
        detail: String::new(),
        record: RunRecord::default(),
        most_substeps: 0,
        end_distance: None,
        tolerance: 0.0,
    };
    let mut p = match plan_for(name, model) {
        Ok(p) => p,
        Err(e) => {
            if e.starts_with("the builder refused it") {
                out.outcome = Outcome::Refused;
            }
            out.detail = e;
            return out;
        }
    };
    let rest = p.world.nodes().rest_positions.clone();
    let (lo, hi) = rest
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    let diagonal = (hi - lo).length();
    let tolerance = RETURN_TOLERANCE * diagonal;
    let mut record = RunRecord {
        hostile_frames: p.hostile_frames,
        ..RunRecord::default()
    };
    let mut first_fault = None;
    let mut most_substeps = 0;
    // The largest excursion from rest at a frame's end: (distance, frame, node).
    let mut widest = (0.0_f32, 0, 0);
    let frames = p.hostile_frames + p.release_frames;
    for k in 0..frames {
        p.advance(k);
        most_substeps = most_substeps.max(p.world.last_substeps());
        record.faulted.push(!p.world.faults().is_empty());
        if first_fault.is_none() {
            if let Some(f) = p.world.faults().first() {
                first_fault = Some(f.to_string());
            }
        }
        if let Some(i) = non_finite(&p.world) {
            record.not_sane = Some(format!(
                "node {i} handed to the caller non-finite at frame {}",
                k + 1
            ));
            break;
        }
        let (d, i) = excursion(&p.world);
        if d > widest.0 {
            widest = (d, k + 1, i);
        }
    }
    let mut end = String::new();
    if record.not_sane.is_none() {
        let reference = match p.reference {
            Reference::Rest => Ok(rest),
            Reference::Undisturbed => undisturbed(name, model, frames),
            Reference::Converged => converged(name, model, frames),
        };
        match reference.and_then(|r| end_check(&p.world, &r, tolerance, p.keeps_volume)) {
            Ok(d) => {
                out.end_distance = Some(d);
                end = format!(
                    "; ends {:.2} mm from {} (limit {:.2} mm)",
                    d * 1e3,
                    match p.reference {
                        Reference::Rest => "rest",
                        Reference::Undisturbed => "the undisturbed run",
                        Reference::Converged => "the converged run",
                    },
                    tolerance * 1e3
                );
            }
            Err(why) => record.not_sane = Some(format!("after {frames} frames: {why}")),
        }
    }
    let (outcome, why) = classify(&record);
    let first = first_fault
        .map(|f| format!("; first fault: {f}"))
        .unwrap_or_default();
    CaseResult {
        outcome,
        detail: format!(
            "{why}{end}; widest {:.1} mm from rest (node {}, frame {}); at most {most_substeps} substeps a frame{first}",
            widest.0 * 1e3,
            widest.2,
            widest.1
        ),
        record,
        most_substeps,
        tolerance,
        ..out
    }
}

/// The end positions of the case's scene stepped `frames` frames with no hostile
/// input (the reference of a case that keeps a load on).
fn undisturbed(name: &str, model: Model, frames: usize) -> Result<Vec<Vec3>, String> {
    let mut p = plan_for(name, model)?;
    for _ in 0..frames {
        p.world.step();
    }
    if p.world.fault_count() > 0 {
        return Err(format!(
            "the undisturbed run had {} faults",
            p.world.fault_count()
        ));
    }
    Ok(p.world.positions().to_vec())
}

/// The substep of the converged reference runs, 1/3840 s (64 substeps of a 1/60 s
/// frame, 8 times the default's): the ordinary box's end state moves by at most 0.6 of
/// the 2 % tolerance from there to twice as many substeps (`tests/tests/stress.rs`,
/// `the_converged_reference_is_converged`). Finer is not better in f32: past about 128
/// substeps a frame the compliant tet volumes' corrections fall below the positions'
/// resolution and the run drifts away (STABILITY.md, finding 9).
pub const REFERENCE_SUBSTEP: f32 = 1.0 / 3840.0;

/// How close to converged a model's reference is required to be, as a share of the
/// tolerance: its end state may move by at most this much from [`REFERENCE_SUBSTEP`]
/// to half of it (`tests/tests/stress.rs`, `the_converged_reference_is_converged`).
/// 0.6 for every model but the two backward-Euler ones, `method-vbd` and `method-newton`, 0.9 for them: backward Euler is first order and
/// damps a mode of frequency `ω` at the rate `ω² Δt / 2`, so its ordinary box moved
/// 1.35 mm (0.82 of the tolerance) from 64 to 128 substeps a frame, and finer
/// references are worse in `f32` (its steps of `Δt² a` reach the positions'
/// resolution as the tet projections' do in finding 9: 8.0 mm from 128 to 256
/// substeps, 15.2 mm from 256 to 512).
#[must_use]
pub fn reference_share(model: Model) -> f32 {
    match model {
        Model::MethodVbd | Model::MethodNewton => 0.9,
        Model::Method | Model::MethodConstraint | Model::Msd => 0.6,
    }
}

/// The end positions of the case's plan stepped with the same load history at
/// `substep` (or finer), the same model, material and sweeps: the reference of a box
/// case. Faults in it are an error: a reference that had to be rolled back is none.
fn converged_at(
    name: &str,
    model: Model,
    frames: usize,
    substep: f32,
) -> Result<Vec<Vec3>, String> {
    let mut p = plan_for(name, model)?;
    let s = *p.world.settings();
    let substeps = (s.frame_dt / substep).ceil().max(1.0) as u32;
    p.world
        .set_settings(SolverSettings {
            substeps,
            max_substeps: s.max_substeps.max(substeps),
            ..s
        })
        .map_err(|e| e.to_string())?;
    for k in 0..frames {
        p.advance(k);
    }
    if p.world.fault_count() > 0 {
        return Err(format!(
            "the converged run ({substeps} substeps a frame) had {} faults",
            p.world.fault_count()
        ));
    }
    Ok(p.world.positions().to_vec())
}

fn converged(name: &str, model: Model, frames: usize) -> Result<Vec<Vec3>, String> {
    converged_at(name, model, frames, REFERENCE_SUBSTEP)
}

/// The largest node distance (m) between the end states of a case's converged
/// reference at `substep` and at half of it: how far the reference itself is from
/// converged. For `tests/tests/stress.rs`.
///
/// # Errors
/// Where the case has no plan or either run faults.
pub fn reference_spread(name: &str, model: Model, substep: f32) -> Result<f32, String> {
    let p = plan_for(name, model)?;
    let frames = p.hostile_frames + p.release_frames;
    let a = converged_at(name, model, frames, substep)?;
    let b = converged_at(name, model, frames, 0.5 * substep)?;
    Ok(a.iter()
        .zip(&b)
        .map(|(p, q)| (*p - *q).length())
        .fold(0.0, f32::max))
}
