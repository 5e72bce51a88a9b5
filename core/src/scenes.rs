//! Embedded scenes: the laparoscopic cholecystectomy that `viscera run` steps.
//!
//! A liver-like solid (procedural tet mesh: springs, strain limits, tet volumes) and,
//! under its right lobe, a gallbladder-like hollow organ (closed surface: springs,
//! strain limits, a global volume), joined by a membrane: springs from every
//! gallbladder surface node within 16 mm of the liver to its nearest liver surface
//! node. The liver is held at its top and its back (the bare area against the
//! diaphragm and the coronary ligament), the gallbladder at its neck (the cystic
//! duct). Both organs collide through their
//! surfaces (triangles and vertex spheres) with each other and with a laparoscopic
//! grasper that follows a scripted path in the seed's three phases:
//!
//! - **rest** (0–1 s): the grasper waits above the fundus, jaws open;
//! - **drag** (1–3 s): it descends onto the fundus, closes (grasping it) and drags the
//!   gallbladder down and forward, away from the liver, stretching the membrane;
//! - **clamp** (3–5 s): it opens (releasing the fundus), moves over the gallbladder's
//!   body, closes on it and presses.

use crate::builder::{Collision, ContactParams};
use crate::geometry::procedural::{gallbladder, liver};
use crate::material::Material;
use crate::solver::SolverSettings;
use crate::tool::{ToolDesc, ToolId, ToolPose};
use crate::{BuildReport, SceneBuilder, World};
use glam::{Quat, Vec3};

/// Default liver node count.
pub const LIVER_NODES: usize = 450;
/// Default gallbladder node count.
pub const GALLBLADDER_NODES: usize = 200;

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
    /// build is covered by the tests.
    #[must_use]
    pub fn with_resolution(liver_nodes: usize, gallbladder_nodes: usize) -> Self {
        let lmesh = liver(Vec3::new(0.0, 0.0, 0.12), liver_nodes);
        let gmesh = gallbladder(Vec3::new(-0.02, 0.055, 0.09), gallbladder_nodes);
        let mut scene = SceneBuilder::new();
        let l = scene.solid("liver", &lmesh, &Material::liver());
        let g = scene.hollow("gallbladder", &gmesh, &Material::gallbladder());
        let (lmin, lmax) = bounds(&lmesh.positions);
        // The bare area and the coronary ligament: the liver's top and back are held
        // against the diaphragm.
        scene.pin_where(l, |p| {
            p.z > lmax.z - 0.02 || (p.y < lmin.y + 0.02 && p.z > lmin.z + 0.03)
        });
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
        scene.settings(SolverSettings {
            frame_dt: 1.0 / 60.0,
            substeps: 8,
            iterations: 4,
            ..SolverSettings::default()
        });
        let (world, report) = scene.build().expect("the default scene is valid");
        Self {
            world,
            tool,
            frames: 300,
            report,
            membrane_springs,
            fundus,
            body_point,
        }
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

    /// Set the grasper's pose for the frame that ends at time `t` (s).
    pub fn drive(&mut self, t: f64) {
        let pose = Self::pose_at(t, self.fundus, self.body_point);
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
