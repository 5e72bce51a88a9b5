//! Embedded scenes: the laparoscopic cholecystectomy that `viscera run` steps by
//! default, and two single-body scenes for measuring the solver's speed against the
//! node count.
//!
//! | name | what | module |
//! |---|---|---|
//! | `cholecystectomy` | liver, gallbladder, the membrane between them, a grasper in three scripted phases | [`DefaultScene`] (this module) |
//! | `liver` | the liver-like solid alone, pinned at its ligaments, under gravity, its left lobe pulled | [`liver`] |
//! | `beam` | a 0.2 m × 0.04 m × 0.04 m cantilever pinned at `x = 0`, under gravity | [`beam`] |
//!
//! [`build_scene`] builds any of them by [`SceneName`] at a requested node count and
//! returns a [`EmbeddedScene`]: the [`World`] plus a per-frame [`EmbeddedScene::drive`] that sets the
//! scene's inputs (grasper pose, pull) for the frame that ends at a given time.
//!
//! # The cholecystectomy
//!
//! A liver-like solid (procedural tet mesh: springs, strain limits, tet volumes) and,
//! under its right lobe, a gallbladder-like hollow organ (closed surface: springs,
//! strain limits, a global volume), joined by a membrane: springs from every
//! gallbladder surface node within 16 mm of the liver to its nearest liver surface
//! node. The liver is held at its top and its back (the bare area against the
//! diaphragm and the coronary ligament, see [`pin_liver_ligaments`]), the gallbladder
//! at its neck (the cystic duct). Both organs collide through their
//! surfaces (triangles and vertex spheres) with each other and with a laparoscopic
//! grasper that follows a scripted path in the seed's three phases:
//!
//! - **rest** (0–1 s): the grasper waits above the fundus, jaws open;
//! - **drag** (1–3 s): it descends onto the fundus, closes (grasping it) and drags the
//!   gallbladder down and forward, away from the liver, stretching the membrane;
//! - **clamp** (3–5 s): it opens (releasing the fundus), moves over the gallbladder's
//!   body, closes on it and presses.

pub mod beam;
pub mod liver;

pub use beam::BeamScene;
pub use liver::LiverScene;

use crate::builder::{Collision, ContactParams};
use crate::geometry::procedural::{self, gallbladder};
use crate::geometry::TetMesh;
use crate::material::Material;
use crate::solver::SolverSettings;
use crate::tool::{ToolDesc, ToolId, ToolPose};
use crate::{BodyId, BuildError, BuildReport, SceneBuilder, World};
use glam::{Quat, Vec3};
use std::fmt;
use std::str::FromStr;

/// Default liver node count.
pub const LIVER_NODES: usize = 450;
/// Default gallbladder node count.
pub const GALLBLADDER_NODES: usize = 200;

/// Where the liver mesh is centred in every scene that has one (m).
pub const LIVER_CENTER: Vec3 = Vec3::new(0.0, 0.0, 0.12);

/// Where the gallbladder mesh is centred in the cholecystectomy (m).
pub const GALLBLADDER_CENTER: Vec3 = Vec3::new(-0.02, 0.055, 0.09);

/// Frame length of every embedded scene (s): 60 frames per second.
pub const FRAME_DT: f32 = 1.0 / 60.0;

/// The solver settings every embedded scene is built with: frames of [`FRAME_DT`],
/// 8 substeps of about 2.08 ms, 4 projection sweeps per substep, gravity
/// `(0, 0, −9.81) m/s²`, the default dashpot mode and kernels.
#[must_use]
pub fn scene_settings() -> SolverSettings {
    SolverSettings {
        frame_dt: FRAME_DT,
        substeps: 8,
        iterations: 4,
        ..SolverSettings::default()
    }
}

/// Pin the liver at its ligaments, as every scene with a liver does: the bare area
/// and the coronary ligament hold its top and its back against the diaphragm. With
/// `lo`, `hi` the corners of the mesh's bounding box (m), a node is pinned when its rest
/// position `p` has `p.z > hi.z − 0.02` (the top 2 cm) or `p.y < lo.y + 0.02` and
/// `p.z > lo.z + 0.03` (the back 2 cm, above the lowest 3 cm). Returns how many nodes
/// were pinned.
pub fn pin_liver_ligaments(scene: &mut SceneBuilder, liver: BodyId, mesh: &TetMesh) -> usize {
    let (lmin, lmax) = bounds(&mesh.positions);
    scene.pin_where(liver, |p| {
        p.z > lmax.z - 0.02 || (p.y < lmin.y + 0.02 && p.z > lmin.z + 0.03)
    })
}

/// A phase of the scripted run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Phase {
    /// Name.
    pub name: &'static str,
    /// Start time (s).
    pub start: f64,
    /// End time (s).
    pub end: f64,
}

/// The three phases of the script.
pub const PHASES: [Phase; 3] = [
    Phase {
        name: "rest",
        start: 0.0,
        end: 1.0,
    },
    Phase {
        name: "drag",
        start: 1.0,
        end: 3.0,
    },
    Phase {
        name: "clamp",
        start: 3.0,
        end: 5.0,
    },
];

/// The cholecystectomy scene with the script that drives its grasper.
#[derive(Clone, Debug)]
pub struct DefaultScene {
    /// The world.
    pub world: World,
    /// The grasper.
    pub tool: ToolId,
    /// Frames the scripted run lasts (5 s at 60 frames per second).
    pub frames: usize,
    /// What the builder reported (warnings included).
    pub report: BuildReport,
    /// Membrane springs between the organs.
    pub membrane_springs: usize,
    /// The fundus point the grasper takes in the drag phase (m).
    pub fundus: Vec3,
    /// The point on the gallbladder's body it clamps in the last phase (m).
    pub body_point: Vec3,
}

fn smooth(t: f64, a: f64, b: f64) -> f32 {
    let s = ((t - a) / (b - a)).clamp(0.0, 1.0) as f32;
    s * s * (3.0 - 2.0 * s)
}

impl DefaultScene {
    /// The scene at its default size (about 650 organ nodes).
    #[must_use]
    pub fn new() -> Self {
        Self::with_resolution(LIVER_NODES, GALLBLADDER_NODES)
    }

    /// The scene with about `liver_nodes` and `gallbladder_nodes` nodes.
    ///
    /// # Panics
    /// Never for node counts the procedural meshes accept (they clamp the rest); the
    /// build is covered by the tests. [`try_with_resolution`](Self::try_with_resolution)
    /// returns the build error instead.
    #[must_use]
    pub fn with_resolution(liver_nodes: usize, gallbladder_nodes: usize) -> Self {
        Self::try_with_resolution(liver_nodes, gallbladder_nodes)
            .expect("the default scene is valid")
    }

    /// [`with_resolution`](Self::with_resolution), returning the builder's error if
    /// the scene does not build.
    ///
    /// # Errors
    /// What [`SceneBuilder::build`] reports.
    pub fn try_with_resolution(
        liver_nodes: usize,
        gallbladder_nodes: usize,
    ) -> Result<Self, BuildError> {
        Self::try_with_materials(
            liver_nodes,
            gallbladder_nodes,
            &Material::liver(),
            &Material::gallbladder(),
        )
    }

    /// [`try_with_resolution`](Self::try_with_resolution) with other organ materials
    /// (the membrane keeps its own).
    ///
    /// # Errors
    /// What [`SceneBuilder::build`] reports.
    pub fn try_with_materials(
        liver_nodes: usize,
        gallbladder_nodes: usize,
        liver: &Material,
        gallbladder_material: &Material,
    ) -> Result<Self, BuildError> {
        let lmesh = procedural::liver(LIVER_CENTER, liver_nodes);
        let gmesh = gallbladder(GALLBLADDER_CENTER, gallbladder_nodes);
        let mut scene = SceneBuilder::new();
        let l = scene.solid("liver", &lmesh, liver);
        let g = scene.hollow("gallbladder", &gmesh, gallbladder_material);
        pin_liver_ligaments(&mut scene, l, &lmesh);
        let (gmin, gmax) = bounds(&gmesh.positions);
        scene.pin_where(g, |p| p.x > gmax.x - 0.008);
        // The membrane: gallbladder surface nodes near the liver's surface.
        let lsurf = {
            let mut v: Vec<u32> = lmesh.boundary_triangles().into_iter().flatten().collect();
            v.sort_unstable();
            v.dedup();
            v
        };
        let membrane = Material {
            k1: 0.0,
            k2: 2.0,
            b1: 0.01,
            ..Material::gallbladder()
        };
        let mut membrane_springs = 0;
        for (i, p) in gmesh.positions.iter().enumerate() {
            let nearest = lsurf
                .iter()
                .map(|&j| (lmesh.positions[j as usize].distance(*p), j))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((d, j)) = nearest {
                if d < 0.016 && p.z > gmesh.positions[0].z {
                    scene.connect(g, i as u32, l, j, &membrane);
                    membrane_springs += 1;
                }
            }
        }
        scene.collide(l, Collision::surface(0.0015));
        scene.collide(g, Collision::surface(0.0015));
        scene.contact_params(ContactParams {
            compliance: 0.0,
            static_friction: 0.4,
            dynamic_friction: 0.3,
        });
        // The grasper works from below: the bottom of the fundus, then of the body.
        let fundus = Vec3::new(gmin.x + 0.012, 0.055, gmin.z + 0.0005);
        let body_point = Vec3::new(-0.015, 0.055, gmin.z + 0.0005);
        let tool = scene.tool(
            "grasper",
            &ToolDesc::grasper(),
            Self::pose_at(0.0, fundus, body_point),
        );
        scene.settings(scene_settings());
        let (world, report) = scene.build()?;
        Ok(Self {
            world,
            tool,
            frames: 300,
            report,
            membrane_springs,
            fundus,
            body_point,
        })
    }

    /// The grasper's pose at time `t` (s) of the script. The grasper points up (its
    /// jaws toward +z), so it reaches the gallbladder from below, where nothing is in
    /// its way.
    #[must_use]
    pub fn pose_at(t: f64, fundus: Vec3, body_point: Vec3) -> ToolPose {
        let open = 0.6_f32;
        // The grasp point sits 14 mm beyond the hinge, where the jaws' tips are.
        let reach = Vec3::new(0.0, 0.0, -0.014);
        let above = Vec3::new(0.0, 0.0, -0.035);
        let fundus_hinge = fundus + reach;
        let drag_to = fundus_hinge + Vec3::new(-0.01, 0.03, -0.03);
        let body_hinge = body_point + reach;
        let (position, opening) = if t < 1.0 {
            (fundus_hinge + above, open)
        } else if t < 3.0 {
            let down = smooth(t, 1.0, 1.5);
            let close = smooth(t, 1.5, 1.7);
            let drag = smooth(t, 1.8, 3.0);
            let p = fundus_hinge + above * (1.0 - down);
            (p + (drag_to - fundus_hinge) * drag, open * (1.0 - close))
        } else {
            let release = smooth(t, 3.0, 3.2);
            let lift = smooth(t, 3.2, 3.5);
            let go = smooth(t, 3.5, 3.9);
            let descend = smooth(t, 3.9, 4.2);
            let close = smooth(t, 4.2, 4.4);
            let press = smooth(t, 4.4, 5.0);
            let top = drag_to + above * lift;
            let over = top + (body_hinge + above - top) * go;
            let p = over - above * descend + Vec3::new(0.0, 0.0, 0.003) * press;
            let opening = if t < 4.2 {
                open * release
            } else {
                open * (1.0 - close)
            };
            (p, opening)
        };
        ToolPose {
            position,
            rotation: Quat::from_rotation_x(std::f32::consts::PI),
            opening,
        }
    }

    /// The grasper's pose at time `t` (s) of this scene's script: [`pose_at`](Self::pose_at)
    /// with its [`fundus`](Self::fundus) and [`body_point`](Self::body_point).
    #[must_use]
    pub fn scripted_pose(&self, t: f64) -> ToolPose {
        Self::pose_at(t, self.fundus, self.body_point)
    }

    /// Set the grasper's pose for the frame that ends at time `t` (s).
    pub fn drive(&mut self, t: f64) {
        let pose = self.scripted_pose(t);
        // The tool id and the pose are valid by construction.
        let _ = self.world.set_tool_pose(self.tool, pose);
    }
}

impl Default for DefaultScene {
    fn default() -> Self {
        Self::new()
    }
}

fn bounds(p: &[Vec3]) -> (Vec3, Vec3) {
    p.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(a, b), x| (a.min(*x), b.max(*x)),
    )
}

/// The embedded scenes by name (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SceneName {
    /// The laparoscopic cholecystectomy ([`DefaultScene`]), `cholecystectomy`.
    #[default]
    Cholecystectomy,
    /// The liver alone, pinned and pulled ([`LiverScene`]), `liver`.
    Liver,
    /// The cantilever beam ([`BeamScene`]), `beam`.
    Beam,
}

impl SceneName {
    /// Every scene, in the order of the module docs.
    pub const ALL: [Self; 3] = [Self::Cholecystectomy, Self::Liver, Self::Beam];

    /// The name [`FromStr`] accepts and [`Display`](fmt::Display) prints.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Cholecystectomy => "cholecystectomy",
            Self::Liver => "liver",
            Self::Beam => "beam",
        }
    }

    /// The tissue node count the scene has when none is requested: 650 for each
    /// (the cholecystectomy's 450 liver and 200 gallbladder nodes).
    #[must_use]
    pub fn default_nodes(self) -> usize {
        match self {
            Self::Cholecystectomy => LIVER_NODES + GALLBLADDER_NODES,
            Self::Liver => liver::DEFAULT_NODES,
            Self::Beam => beam::DEFAULT_NODES,
        }
    }

    /// The tissue node counts [`build_scene`] accepts, inclusive: `100..=1_000_000`
    /// for the liver and the beam, `330..=1_000_000` for the cholecystectomy (whose
    /// gallbladder gets 200/650 of the request and needs at least 100 nodes).
    #[must_use]
    pub fn node_range(self) -> (usize, usize) {
        match self {
            Self::Cholecystectomy => (330, 1_000_000),
            Self::Liver | Self::Beam => (100, 1_000_000),
        }
    }
}

impl fmt::Display for SceneName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for SceneName {
    type Err = SceneError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|n| n.as_str() == s)
            .ok_or_else(|| SceneError::UnknownName(s.to_owned()))
    }
}

/// Why [`build_scene`] (or parsing a [`SceneName`]) failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// No scene has this name.
    #[error("unknown scene '{0}'; known: cholecystectomy, liver, beam")]
    UnknownName(String),
    /// The requested node count is outside [`SceneName::node_range`].
    #[error("scene '{scene}' takes {min} to {max} nodes, {nodes} requested")]
    NodesOutOfRange {
        /// The scene.
        scene: SceneName,
        /// The requested count.
        nodes: usize,
        /// Smallest accepted count.
        min: usize,
        /// Largest accepted count.
        max: usize,
    },
    /// The scene did not build.
    #[error(transparent)]
    Build(#[from] BuildError),
}

/// A built embedded scene: its world and what drives it.
#[derive(Clone, Debug)]
pub enum EmbeddedScene {
    /// The cholecystectomy.
    Cholecystectomy(DefaultScene),
    /// The liver alone.
    Liver(LiverScene),
    /// The cantilever beam.
    Beam(BeamScene),
}

impl EmbeddedScene {
    /// Which scene this is.
    #[must_use]
    pub fn name(&self) -> SceneName {
        match self {
            Self::Cholecystectomy(_) => SceneName::Cholecystectomy,
            Self::Liver(_) => SceneName::Liver,
            Self::Beam(_) => SceneName::Beam,
        }
    }

    /// The world.
    #[must_use]
    pub fn world(&self) -> &World {
        match self {
            Self::Cholecystectomy(s) => &s.world,
            Self::Liver(s) => &s.world,
            Self::Beam(s) => &s.world,
        }
    }

    /// The world, mutably (to change settings, loads, …).
    pub fn world_mut(&mut self) -> &mut World {
        match self {
            Self::Cholecystectomy(s) => &mut s.world,
            Self::Liver(s) => &mut s.world,
            Self::Beam(s) => &mut s.world,
        }
    }

    /// What the builder reported (warnings included).
    #[must_use]
    pub fn report(&self) -> &BuildReport {
        match self {
            Self::Cholecystectomy(s) => &s.report,
            Self::Liver(s) => &s.report,
            Self::Beam(s) => &s.report,
        }
    }

    /// Frames of the scene's scripted run (300, 5 s, for the cholecystectomy; 120,
    /// 2 s, for the others).
    #[must_use]
    pub fn frames(&self) -> usize {
        match self {
            Self::Cholecystectomy(s) => s.frames,
            Self::Liver(s) => s.frames,
            Self::Beam(s) => s.frames,
        }
    }

    /// How many of the world's bodies, counted from the first, are tissue (the
    /// others are tools): 2 for the cholecystectomy, 1 otherwise.
    #[must_use]
    pub fn tissue_bodies(&self) -> usize {
        match self {
            Self::Cholecystectomy(_) => 2,
            Self::Liver(_) | Self::Beam(_) => 1,
        }
    }

    /// Number of tissue nodes (the tools' nodes left out): what a requested node
    /// count is matched against.
    #[must_use]
    pub fn tissue_nodes(&self) -> usize {
        self.world().bodies()[..self.tissue_bodies()]
            .iter()
            .map(crate::world::Body::node_count)
            .sum()
    }

    /// The grasper, if the scene has one.
    #[must_use]
    pub fn tool(&self) -> Option<ToolId> {
        match self {
            Self::Cholecystectomy(s) => Some(s.tool),
            Self::Liver(_) | Self::Beam(_) => None,
        }
    }

    /// Set the scene's inputs for the frame that ends at time `t` (s): the grasper's
    /// pose ([`DefaultScene::drive`]), the pull's ramp ([`LiverScene::drive`]);
    /// nothing for the beam.
    pub fn drive(&mut self, t: f64) {
        match self {
            Self::Cholecystectomy(s) => s.drive(t),
            Self::Liver(s) => s.drive(t),
            Self::Beam(s) => s.drive(t),
        }
    }

    /// Drive the scene to the end of the next frame (`t = time + frame_dt`) and step
    /// that frame.
    pub fn advance(&mut self) {
        let w = self.world();
        let t = w.time() + f64::from(w.settings().frame_dt);
        self.drive(t);
        self.world_mut().step();
    }
}

/// Build scene `name` with about `nodes` tissue nodes (its
/// [`default_nodes`](SceneName::default_nodes) when `None`); the actual count is
/// [`EmbeddedScene::tissue_nodes`], within 15 % of the request. For the cholecystectomy the
/// request is split between the liver and the gallbladder in the default ratio
/// 450 : 200 (liver `round(450 N / 650)`, gallbladder the rest).
///
/// # Errors
/// A count outside [`SceneName::node_range`], or a failed build.
pub fn build_scene(name: SceneName, nodes: Option<usize>) -> Result<EmbeddedScene, SceneError> {
    let n = nodes.unwrap_or_else(|| name.default_nodes());
    let (min, max) = name.node_range();
    if !(min..=max).contains(&n) {
        return Err(SceneError::NodesOutOfRange {
            scene: name,
            nodes: n,
            min,
            max,
        });
    }
    Ok(match name {
        SceneName::Cholecystectomy => {
            let (l, g) = split_nodes(n);
            EmbeddedScene::Cholecystectomy(DefaultScene::try_with_resolution(l, g)?)
        }
        SceneName::Liver => EmbeddedScene::Liver(LiverScene::with_nodes(n)?),
        SceneName::Beam => EmbeddedScene::Beam(BeamScene::with_nodes(n)?),
    })
}

/// Split a cholecystectomy node count into (liver, gallbladder) in the ratio
/// [`LIVER_NODES`] : [`GALLBLADDER_NODES`] (450 : 200).
#[must_use]
pub fn split_nodes(nodes: usize) -> (usize, usize) {
    let total = LIVER_NODES + GALLBLADDER_NODES;
    let liver = (nodes * LIVER_NODES + total / 2) / total;
    (liver, nodes - liver)
}
