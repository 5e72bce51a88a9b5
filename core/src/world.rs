//! The world a caller steps and observes.
//!
//! # Observables
//! - **Reaction force** on a set of held nodes (pinned, kinematic or attached): the
//!   force the supports must apply to keep those nodes where they are, `−Σ (f_int +
//!   m g + f_ext)` over the nodes, with `f_int` the spring forces plus every
//!   constraint's `∇C λ / Δt²` from the last substep. Inertia of moving kinematic
//!   nodes is not included (they are massless to the solver).
//! - **Attachment force**: the force the tissue exerts on the holder of an attachment
//!   (what a tool would feel), `−∇C λ / Δt²`.
//! - **Volume** of a body (tet sum for solids, enclosed volume for hollow bodies) and
//!   its ratio to the rest volume.
//! - **Kinetic energy** `Σ ½ m v²` over dynamic nodes.
//! - **Constraint violation**, per kind.
//! - **Stability**: where the explicit spring pass stands against its stability bounds
//!   (`Δt² λ_max(M⁻¹K) < 4` elastic, `Δt λ_max(M⁻¹B) < 2` dashpot, with Gershgorin
//!   bounds of the eigenvalues: per node, the sum over its springs of
//!   `k (w_i + √(w_i w_j))`).
//!
//! # Stepping and reading back
//!
//! A [`World`] comes from [`crate::SceneBuilder::build`] (or a scene file,
//! [`crate::scene_file`]). Each call of [`World::step`] advances one frame of
//! `settings().frame_dt` seconds; between frames the caller changes the inputs
//! (kinematic targets, external forces, attachment targets, tool poses, plane offsets)
//! and reads the state: [`World::positions`] holds every node, bodies first in build
//! order, each body's nodes in the range [`Body::nodes`].
//!
//! ```
//! use viscera::geometry::procedural::box_tets;
//! use viscera::glam::Vec3;
//! use viscera::{Material, SceneBuilder};
//!
//! // A 10 cm × 2 cm × 2 cm cantilever, clamped at x = 0, sagging under gravity.
//! let mesh = box_tets(Vec3::new(0.0, -0.01, -0.01), Vec3::new(0.1, 0.02, 0.02), [5, 1, 1]);
//! let mut scene = SceneBuilder::new();
//! let beam = scene.solid("beam", &mesh, &Material::soft_tissue());
//! scene.pin_where(beam, |p| p.x < 1e-6);
//! let (mut world, _) = scene.build().unwrap();
//! for _ in 0..20 {
//!     world.step();
//! }
//! assert_eq!(world.frame(), 20);
//! assert!((world.time() - 20.0 / 60.0).abs() < 1e-6);
//! let body = &world.bodies()[0];
//! let tip = body.nodes.clone().map(|i| world.positions()[i as usize].z).fold(f32::MAX, f32::min);
//! assert!(tip < -0.011, "the free end sags: {tip} m");
//! assert!(world.faults().is_empty() && world.positions().iter().all(|p| p.is_finite()));
//! ```

use crate::constraints::AttachmentId;
use crate::data::{NodeId, NodeKind, Nodes};
use crate::material::Material;
use crate::solver::{Island, SettingsError, SolverSettings, System};
use crate::tool::{Tool, ToolId, ToolPart, ToolPose};
use glam::Vec3;
use std::ops::Range;

/// What kind of body.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BodyKind {
    /// A solid from a tet mesh.
    Solid,
    /// A hollow body from a closed surface.
    Hollow,
    /// Point masses and edges.
    Custom,
}

/// A built body: where its nodes and elements sit in the world's arenas.
#[derive(Clone, Debug)]
pub struct Body {
    /// Name given at build time.
    pub name: String,
    /// Kind.
    pub kind: BodyKind,
    /// World node ids of the body (contiguous).
    pub nodes: Range<u32>,
    /// World id of each of the body's nodes by its index in the body's mesh, when the
    /// nodes were renumbered ([`crate::SceneBuilder::renumber_nodes`]); empty when
    /// they keep the mesh order (`nodes.start + local`).
    pub local_to_world: Vec<u32>,
    /// Its tets in world node ids (solids), positively oriented.
    pub tets: Vec<[u32; 4]>,
    /// Its outer surface in world node ids (boundary of the tets, or the given surface).
    pub surface: Vec<[u32; 3]>,
    /// Rest volume (m³); 0 for custom bodies.
    pub rest_volume: f64,
    /// The material it was built with.
    pub material: Material,
}

impl Body {
    /// Number of nodes.
    #[must_use]
    pub fn node_count(&self) -> usize {
        (self.nodes.end - self.nodes.start) as usize
    }

    /// World id of the body's node `local`, if it exists.
    #[must_use]
    pub fn node(&self, local: u32) -> Option<NodeId> {
        if self.local_to_world.is_empty() {
            (local < self.nodes.end - self.nodes.start).then(|| NodeId(self.nodes.start + local))
        } else {
            self.local_to_world.get(local as usize).map(|&w| NodeId(w))
        }
    }
}

/// A reference to something that does not exist in the world.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// No such node.
    #[error("node {node} does not exist (the world has {count} nodes)")]
    NoSuchNode {
        /// The node.
        node: u32,
        /// Node count.
        count: usize,
    },
    /// The node is not kinematic.
    #[error("node {node} is not kinematic")]
    NotKinematic {
        /// The node.
        node: u32,
    },
    /// No such attachment.
    #[error("attachment {id} does not exist (the world has {count})")]
    NoSuchAttachment {
        /// The attachment.
        id: u32,
        /// Attachment count.
        count: usize,
    },
    /// A slice of the wrong length.
    #[error("{what}: expected {expected} entries, got {got}")]
    WrongLength {
        /// What was given.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// No such tool.
    #[error("tool {tool} does not exist (the world has {count})")]
    NoSuchTool {
        /// The tool.
        tool: u32,
        /// Tool count.
        count: usize,
    },
    /// No such plane.
    #[error("plane {plane} does not exist (the world has {count})")]
    NoSuchPlane {
        /// The plane.
        plane: usize,
        /// Plane count.
        count: usize,
    },
    /// A non-finite vector was given.
    #[error("{what} must be finite")]
    NonFinite {
        /// What was given.
        what: &'static str,
    },
    /// Bad settings.
    #[error(transparent)]
    Settings(#[from] SettingsError),
}

/// Contact statistics of the last frame (see [`World::contact_stats`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactStats {
    /// Candidate pairs from the broad phase.
    pub candidates: usize,
    /// Contacts that carried load in the last substep.
    pub active: usize,
    /// Deepest penetration among the candidates (m).
    pub max_penetration: f32,
    /// Wall-clock time of collision handling in the last frame: broad phase plus the
    /// contact projections (s).
    pub collision_seconds: f64,
}

/// Constraint violation per kind at the current state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Violations {
    /// Largest strain-limit violation (m).
    pub strain_limit: f32,
    /// Largest relative tet-volume error.
    pub tet_volume: f32,
    /// Largest relative surface-volume error.
    pub surface_volume: f32,
    /// Largest attachment distance (m).
    pub attachment: f32,
    /// Deepest plane penetration (m).
    pub plane: f32,
}

pub use crate::solver::{SleepParams, Stability};

/// A built scene: the arenas, the bodies and the settings.
#[derive(Clone, Debug)]
pub struct World {
    sys: System,
    bodies: Vec<Body>,
    tools: Vec<Tool>,
    settings: SolverSettings,
    time: f64,
    frame: u64,
    sleep: Option<SleepParams>,
    /// Fault containment: the last frame's faults, the count so far, the rest
    /// positions' bounding-box diagonal (m) and an override of the speed bound.
    /// Substeps the last frame took (adaptive substepping may raise them).
    last_substeps: u32,
    /// Substeps of the last frame that was stepped (the one whose last substep
    /// recorded the impulses the force read-outs divide by its `Δt²`).
    recorded_substeps: u32,
    /// The frame length of that frame (s).
    recorded_frame_dt: f32,
    faults: Vec<crate::solver::guard::Fault>,
    fault_count: u64,
    scene_diagonal: f32,
    fault_speed: Option<f32>,
    /// The energy check's growth factor (`None`: off).
    energy_growth: Option<f32>,
    /// A grasp's candidates, nearest first (reused; capacity for the largest grasp
    /// plus one, so a grasp allocates nothing).
    grasp_found: Vec<(f32, u32, ToolPart)>,
}

impl World {
    pub(crate) fn new(
        sys: System,
        bodies: Vec<Body>,
        tools: Vec<Tool>,
        settings: SolverSettings,
    ) -> Self {
        let (lo, hi) = sys
            .nodes
            .rest_positions
            .iter()
            .filter(|p| p.is_finite())
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
        let diagonal = if lo.x <= hi.x {
            (hi - lo).length()
        } else {
            0.0
        };
        let most_slots = tools.iter().map(|t| t.slots.len()).max().unwrap_or(0);
        Self {
            sys,
            bodies,
            tools,
            settings,
            time: 0.0,
            frame: 0,
            sleep: None,
            last_substeps: 0,
            recorded_substeps: settings.substeps.max(1),
            recorded_frame_dt: settings.frame_dt,
            faults: Vec::new(),
            fault_count: 0,
            scene_diagonal: diagonal,
            fault_speed: None,
            energy_growth: Some(crate::solver::guard::ENERGY_GROWTH),
            grasp_found: Vec::with_capacity(most_slots + 1),
        }
    }

    /// The speed (m/s) above which a movable node fails the check after a frame
    /// (see [`crate::solver::guard`]): what [`World::set_fault_speed`] set, or
    /// [`crate::solver::guard::SCENE_SIZES_PER_FRAME`] times the rest positions'
    /// bounding-box diagonal (at least 0.1 m) per frame.
    #[must_use]
    pub fn fault_speed(&self) -> f32 {
        self.fault_speed.unwrap_or_else(|| {
            crate::solver::guard::SCENE_SIZES_PER_FRAME * self.scene_diagonal.max(0.1)
                / self.settings.frame_dt
        })
    }

    /// Set the speed bound of the check (m/s, finite and > 0), or `None` for the one
    /// derived from the scene.
    ///
    /// # Errors
    /// [`WorldError::NonFinite`] for a bound that is not finite and positive; the
    /// bound is left as it was.
    pub fn set_fault_speed(&mut self, bound: Option<f32>) -> Result<(), WorldError> {
        if let Some(b) = bound {
            if !(b.is_finite() && b > 0.0) {
                return Err(WorldError::NonFinite {
                    what: "fault speed bound (finite and > 0)",
                });
            }
        }
        self.fault_speed = bound;
        Ok(())
    }

    /// The faults the last frame contained (empty in a healthy frame): each an island
    /// that failed the check and was restored to the frame's start (see
    /// [`crate::solver::guard`]).
    #[must_use]
    pub fn faults(&self) -> &[crate::solver::guard::Fault] {
        &self.faults
    }

    /// The energy check's growth factor `G` (see [`crate::solver::guard`], "Runaways
    /// that stay finite"), `None` when it is off.
    #[must_use]
    pub fn energy_guard(&self) -> Option<f32> {
        self.energy_growth
    }

    /// Set the energy check's growth factor: an island that nothing does work on
    /// fails when it gains more than `G − 1` times the energy it has had to spend
    /// (default [`crate::solver::guard::ENERGY_GROWTH`]); `None` switches the check
    /// off. Refused (nothing changes) unless `G` is finite and above 1.
    pub fn set_energy_guard(&mut self, growth: Option<f32>) -> Result<(), WorldError> {
        if let Some(g) = growth {
            if !(g.is_finite() && g > 1.0) {
                return Err(WorldError::NonFinite {
                    what: "energy guard growth factor (finite and > 1)",
                });
            }
        }
        self.energy_growth = growth;
        self.sys.energy.reset();
        Ok(())
    }

    /// Faults contained since the world was built.
    #[must_use]
    pub fn fault_count(&self) -> u64 {
        self.fault_count
    }

    /// Advance one frame of `settings().frame_dt` seconds.
    ///
    /// Sleeping islands (see [`World::set_sleeping`]) are skipped; a world whose
    /// islands all sleep only advances its clock: its state, the recorded impulses
    /// and the observables stay as they were.
    ///
    /// # Adaptive substepping
    ///
    /// With explicit springs the frame's `n = settings.substeps` substeps are first
    /// checked against the springs' stability bound at the current state, with the
    /// damping as the step applies it: per node, `h_i < 2 (1 + p_i)`, `h_i` the
    /// Gershgorin row of `Δt² W^½ K W^½` (each spring's tangent stiffness, or its
    /// tension `|f|/l` across it where that is larger, plus its Maxwell stiffness) and
    /// `p_i = q0_i q_d,i − c_e,i` what the node damping and the implicit dashpots leave
    /// of the velocity before the kick, less the explicit dashpots' share. Damping that
    /// acts before the kick narrows the bound, from `Δt² k/m < 4` undamped towards
    /// `< 2` (the derivation is in [`crate::solver::bound`] and docs/model.md). Where
    /// a node is past it, the frame takes the fewest substeps inside it (with the
    /// dashpots split anew at each count tried), at most `settings.max_substeps`
    /// ([`World::last_substeps`] tells how many it took). The count is the world's:
    /// an island that needs more substeps splits every island's frame. Tissue near
    /// rest sits in the springs' soft cubic range and rarely triggers it; a frame far
    /// longer than the scene's substep, or a tool stretching springs deep into their
    /// linear range, does. The estimate is taken at the frame's start, so a frame
    /// that stretches the springs from rest is caught from the next one on (fault
    /// containment, [`crate::solver::guard`], covers the first).
    pub fn step(&mut self) {
        self.time += f64::from(self.settings.frame_dt);
        self.frame += 1;
        self.faults.clear();
        let guards = crate::solver::FrameGuards {
            speed_bound: self.fault_speed(),
            energy_growth: self.energy_growth,
            sleep: self.sleep,
        };
        let report = self
            .sys
            .advance(&self.settings, guards, self.frame, &mut self.faults);
        self.last_substeps = report.substeps;
        if report.substeps > 0 {
            self.recorded_substeps = report.substeps;
            self.recorded_frame_dt = self.settings.frame_dt;
        }
        self.fault_count += report.restored as u64;
    }

    /// Substeps the last frame took: `settings().substeps`, or more where adaptive
    /// substepping split the frame further (see [`World::step`]); 0 before the first
    /// step and while every island sleeps.
    #[must_use]
    pub fn last_substeps(&self) -> u32 {
        self.last_substeps
    }

    /// Let each island fall asleep once it has come to rest with nothing touching it
    /// (`Some`), or never (`None`, the default); see [`crate::solver::island`]. A
    /// sleeping island costs the step next to nothing, and a world whose islands all
    /// sleep costs [`World::step`] next to nothing. A contact pair with an awake
    /// island wakes an island, as does any change from outside that concerns its nodes
    /// — a kinematic target, an external force, an attachment, a tool pose; changes
    /// that concern the whole world — positions, a plane, the settings, switching
    /// sleeping off — wake every island. An island with Maxwell branches never
    /// sleeps (their internal state keeps relaxing while the nodes are still).
    /// Sleeping stops slow creep a little early: choose `speed` well below the
    /// slowest motion that matters.
    ///
    /// # Errors
    /// A speed that is not finite and positive, or zero frames.
    pub fn set_sleeping(&mut self, params: Option<SleepParams>) -> Result<(), WorldError> {
        if let Some(p) = params {
            if !(p.speed.is_finite() && p.speed > 0.0) || p.frames == 0 {
                return Err(WorldError::NonFinite {
                    what: "sleep parameters (speed finite and > 0, frames > 0)",
                });
            }
        }
        self.sleep = params;
        self.wake();
        Ok(())
    }

    /// Switch the exact shortcuts of the step on (the default) or off: skipping the
    /// strain-limit blocks that cannot be active and leaving primitives far from every
    /// other body out of the broad phase. Neither changes a result; switching them off
    /// only makes the step slower, so that a test or a user can check that.
    pub fn set_shortcuts(&mut self, on: bool) {
        self.sys.no_strain_skip = !on;
        self.sys.no_group_culling = !on;
    }

    /// Whether every island is asleep.
    #[must_use]
    pub fn is_asleep(&self) -> bool {
        self.sys.all_asleep()
    }

    /// How many islands are asleep.
    #[must_use]
    pub fn islands_asleep(&self) -> usize {
        self.sys.asleep_count
    }

    /// Wake every island (a no-op for awake ones); each must be still for the full
    /// number of frames again before it sleeps.
    pub fn wake(&mut self) {
        self.sys.wake_all();
    }

    /// Wake the island of world node `i`.
    fn wake_node(&mut self, i: usize) {
        self.sys.wake_node(i);
    }

    /// Simulated time (s).
    #[must_use]
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Frames stepped.
    #[must_use]
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &SolverSettings {
        &self.settings
    }

    /// Replace the settings.
    ///
    /// # Errors
    /// If a field is out of range (the old settings are kept).
    pub fn set_settings(&mut self, settings: SolverSettings) -> Result<(), WorldError> {
        settings.validate()?;
        if settings != self.settings {
            self.wake();
        }
        self.settings = settings;
        Ok(())
    }

    /// The bodies.
    #[must_use]
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// The node arena.
    #[must_use]
    pub fn nodes(&self) -> &Nodes {
        &self.sys.nodes
    }

    /// The islands (see [`crate::solver::island`]): each holds its springs and
    /// internal constraints with node indices local to its range
    /// ([`Island::first`] plus the local index is the world node id).
    #[must_use]
    pub fn islands(&self) -> &[Island] {
        &self.sys.islands
    }

    /// Number of springs in the world.
    #[must_use]
    pub fn spring_count(&self) -> usize {
        self.sys.spring_count()
    }

    /// The whole solver state (arenas of every kind and the step plan).
    #[must_use]
    pub fn system(&self) -> &System {
        &self.sys
    }

    /// Current node positions (m).
    #[must_use]
    pub fn positions(&self) -> &[Vec3] {
        &self.sys.nodes.positions
    }

    fn check_node(&self, node: NodeId) -> Result<usize, WorldError> {
        let n = self.sys.nodes.len();
        if (node.0 as usize) < n {
            Ok(node.0 as usize)
        } else {
            Err(WorldError::NoSuchNode {
                node: node.0,
                count: n,
            })
        }
    }

    /// Set where a kinematic node must be at the end of the next frame (m); it moves
    /// there linearly over the frame's substeps.
    ///
    /// Kinematic nodes are marked with [`crate::SceneBuilder::kinematic`] (a tool's
    /// spheres are kinematic too, but move them with [`World::set_tool_pose`]). A
    /// target stays until it is changed, so a node set once stays there.
    ///
    /// ```
    /// use viscera::geometry::procedural::box_tets;
    /// use viscera::glam::Vec3;
    /// use viscera::{Material, NodeId, SceneBuilder, WorldError};
    ///
    /// // A 1 cm cube: bottom face (nodes 0..4) pinned, top face (4..8) kinematic.
    /// let mesh = box_tets(Vec3::ZERO, Vec3::splat(0.01), [1, 1, 1]);
    /// let mut scene = SceneBuilder::new();
    /// let cube = scene.solid("cube", &mesh, &Material::soft_tissue());
    /// scene.pin(cube, &[0, 1, 2, 3]).kinematic(cube, &[4, 5, 6, 7]);
    /// let (mut world, _) = scene.build().unwrap();
    ///
    /// // Lift the top face by 2 mm over one frame: a prescribed stretch.
    /// let top: Vec<NodeId> = (4..8).map(|k| world.bodies()[0].node(k).unwrap()).collect();
    /// for &n in &top {
    ///     let p = world.positions()[n.0 as usize];
    ///     world.set_kinematic_target(n, p + Vec3::new(0.0, 0.0, 0.002)).unwrap();
    /// }
    /// world.step();
    /// for &n in &top {
    ///     assert!((world.positions()[n.0 as usize].z - 0.012).abs() < 1e-6);
    /// }
    /// // The supports hold the stretched cube: the top face is pulled back down.
    /// assert!(world.reaction_force(&top).z > 0.0);
    /// // A dynamic node cannot be driven.
    /// let err = world.set_kinematic_target(NodeId(0), Vec3::ZERO).unwrap_err();
    /// assert!(matches!(err, WorldError::NotKinematic { node: 0 }));
    /// ```
    ///
    /// # Errors
    /// Unknown or non-kinematic node, or a non-finite target.
    pub fn set_kinematic_target(&mut self, node: NodeId, target: Vec3) -> Result<(), WorldError> {
        self.check_node(node)?;
        if !target.is_finite() {
            return Err(WorldError::NonFinite {
                what: "kinematic target",
            });
        }
        let k = self.sys.kinematic_slot[node.0 as usize];
        if k == u32::MAX {
            return Err(WorldError::NotKinematic { node: node.0 });
        }
        if self.sys.kinematic_targets[k as usize] != target {
            self.wake_node(node.0 as usize);
        }
        self.sys.kinematic_targets[k as usize] = target;
        Ok(())
    }

    /// Set the external force (N) on a node, replacing the previous one.
    ///
    /// The force stays until it is replaced (set `Vec3::ZERO` to remove it); it acts on
    /// dynamic nodes only. [`crate::SceneBuilder::load`] sets one at build time.
    ///
    /// ```
    /// use viscera::geometry::procedural::box_tets;
    /// use viscera::glam::Vec3;
    /// use viscera::{Material, NodeId, SceneBuilder, SolverSettings, WorldError};
    ///
    /// let mesh = box_tets(Vec3::ZERO, Vec3::splat(0.01), [1, 1, 1]);
    /// let mut scene = SceneBuilder::new();
    /// let cube = scene.solid("cube", &mesh, &Material::soft_tissue());
    /// scene.pin(cube, &[0, 1, 2, 3]); // the bottom face
    /// scene.settings(SolverSettings { gravity: Vec3::ZERO, ..SolverSettings::default() });
    /// let (mut world, _) = scene.build().unwrap();
    ///
    /// let corner = world.bodies()[0].node(7).unwrap(); // the top corner (1, 1, 1) cm
    /// world.set_external_force(corner, Vec3::new(0.0, 0.0, 0.05)).unwrap(); // 50 mN up
    /// for _ in 0..30 {
    ///     world.step();
    /// }
    /// let z = world.positions()[corner.0 as usize].z;
    /// assert!(z > 0.0105, "the corner is pulled up: {z} m");
    /// assert!(matches!(
    ///     world.set_external_force(NodeId(8), Vec3::X),
    ///     Err(WorldError::NoSuchNode { node: 8, count: 8 })
    /// ));
    /// ```
    ///
    /// # Errors
    /// Unknown node or non-finite force.
    pub fn set_external_force(&mut self, node: NodeId, force: Vec3) -> Result<(), WorldError> {
        let i = self.check_node(node)?;
        if !force.is_finite() {
            return Err(WorldError::NonFinite {
                what: "external force",
            });
        }
        if self.sys.nodes.external_forces[i] != force {
            self.wake_node(i);
        }
        self.sys.set_external_force(i, force);
        Ok(())
    }

    fn check_attachment(&self, id: AttachmentId) -> Result<usize, WorldError> {
        let n = self.sys.attachments.len();
        if (id.0 as usize) < n {
            Ok(id.0 as usize)
        } else {
            Err(WorldError::NoSuchAttachment { id: id.0, count: n })
        }
    }

    /// Set where an attachment's target must be at the end of the next frame (m).
    ///
    /// # Errors
    /// Unknown attachment or non-finite target.
    pub fn set_attachment_target(
        &mut self,
        id: AttachmentId,
        target: Vec3,
    ) -> Result<(), WorldError> {
        let k = self.check_attachment(id)?;
        if !target.is_finite() {
            return Err(WorldError::NonFinite {
                what: "attachment target",
            });
        }
        if self.sys.attachments.targets[k] != target {
            self.wake_node(self.sys.attachments.nodes[k] as usize);
        }
        self.sys.attachments.targets[k] = target;
        Ok(())
    }

    /// Switch an attachment on or off.
    ///
    /// # Errors
    /// Unknown attachment.
    pub fn set_attachment_active(
        &mut self,
        id: AttachmentId,
        active: bool,
    ) -> Result<(), WorldError> {
        let k = self.check_attachment(id)?;
        if self.sys.attachments.active[k] != active {
            self.wake_node(self.sys.attachments.nodes[k] as usize);
        }
        self.sys.set_attachment_active(k, active);
        Ok(())
    }

    /// The tools.
    #[must_use]
    pub fn tools(&self) -> &[Tool] {
        &self.tools
    }

    /// Set where tool `id` must be at the end of the next frame: its spheres move
    /// there over the frame's substeps. Closing the jaws below the grasp threshold
    /// grasps the tissue between them, opening them past the release threshold lets
    /// go (see [`crate::tool`]). A grasp event scans the nodes and may allocate; moving
    /// a tool does not.
    ///
    /// # Errors
    /// Unknown tool, a non-finite pose, a rotation that is not a unit quaternion (within
    /// 1e-3), or a pose that puts a sphere outside the f32 range (nothing changes then).
    pub fn set_tool_pose(&mut self, id: ToolId, pose: ToolPose) -> Result<(), WorldError> {
        let count = self.tools.len();
        let tool = self
            .tools
            .get_mut(id.0 as usize)
            .ok_or(WorldError::NoSuchTool { tool: id.0, count })?;
        // A rotation that is not a unit quaternion scales the tool by |q|², and a
        // finite but huge one puts its spheres at infinity (found by fuzzing).
        if !pose.is_finite() || (pose.rotation.length() - 1.0).abs() > 1e-3 {
            return Err(WorldError::NonFinite {
                what: "tool pose (finite, its rotation a unit quaternion within 1e-3)",
            });
        }
        if tool
            .desc
            .spheres
            .iter()
            .any(|s| !pose.transform(&tool.desc, s.part, s.local).is_finite())
        {
            return Err(WorldError::NonFinite {
                what: "tool pose (its spheres would lie outside the f32 range)",
            });
        }
        let changed = tool.pose != pose;
        tool.pose = pose;
        let sys = &mut self.sys;
        let found = &mut self.grasp_found;
        // Wake what the tool touches: its own nodes' island and those of the nodes it
        // held before this call and holds after it.
        let wake_held = |sys: &mut System, tool: &Tool| {
            for &slot in tool.slots.iter().take(tool.held.len()) {
                sys.wake_node(sys.attachments.nodes[slot.0 as usize] as usize);
            }
        };
        if changed {
            for &n in &tool.nodes {
                sys.wake_node(n as usize);
            }
            wake_held(sys, tool);
        }
        for (s, &n) in tool.desc.spheres.iter().zip(&tool.nodes) {
            let k = sys.kinematic_slot[n as usize] as usize;
            sys.kinematic_targets[k] = pose.transform(&tool.desc, s.part, s.local);
        }
        let grasped = !tool.grasping && pose.opening < tool.desc.grasp_below;
        if grasped {
            grasp(sys, tool, found);
        } else if tool.grasping && pose.opening > tool.desc.release_above {
            for &slot in &tool.slots {
                let k = slot.0 as usize;
                sys.attachments.active[k] = false;
                sys.attachments.lambdas[k] = 0.0;
            }
            tool.held.clear();
            tool.grasping = false;
        }
        for (k, &(part, local)) in tool.held.iter().enumerate() {
            let slot = tool.slots[k].0 as usize;
            sys.attachments.targets[slot] = pose.transform(&tool.desc, part, local);
        }
        if changed || grasped {
            wake_held(sys, tool);
        }
        sys.refresh_attachment_flag();
        Ok(())
    }

    /// Force (N) and torque (N·m, about the tool's origin) that the tissue exerts on
    /// tool `id` over the last substep: contact impulses on its spheres plus the pull
    /// of its grasp, over Δt². Zero for an unknown tool. Summed in f64 and saturated
    /// at ±`f32::MAX` per component, so it is always finite.
    ///
    /// This is what a haptic device renders (with the sign flipped if it should push
    /// the hand the way the tissue pushes the tool). It is the last substep's value,
    /// not a frame average; `docs/guide.md` discusses smoothing and haptic rates.
    ///
    /// ```
    /// use viscera::geometry::procedural::box_tets;
    /// use viscera::glam::{Quat, Vec3};
    /// use viscera::{Collision, Material, SceneBuilder, ToolDesc, ToolPose};
    ///
    /// // A 2 cm cube standing on its pinned bottom face; a grasper above it, jaws open.
    /// let mesh = box_tets(Vec3::new(-0.01, -0.01, 0.0), Vec3::splat(0.02), [2, 2, 2]);
    /// let mut scene = SceneBuilder::new();
    /// let cube = scene.solid("cube", &mesh, &Material::soft_tissue());
    /// scene.pin_where(cube, |p| p.z < 1e-6);
    /// scene.collide(cube, Collision::surface(0.0005));
    /// let pose = |z: f32, opening: f32| ToolPose {
    ///     position: Vec3::new(0.0, 0.0, z), // the hinge; the jaws point down (−z)
    ///     rotation: Quat::IDENTITY,
    ///     opening, // rad
    /// };
    /// let above = 0.02 + 0.022; // the open jaws' tips 2 mm above the top face
    /// let grasper = scene.tool("grasper", &ToolDesc::grasper(), pose(above, 0.6));
    /// let (mut world, _) = scene.build().unwrap();
    ///
    /// // Press 3 mm into the top face: the tissue pushes the tool up.
    /// for f in 1..=10 {
    ///     world.set_tool_pose(grasper, pose(above - 0.005 * f as f32 / 10.0, 0.6)).unwrap();
    ///     world.step();
    /// }
    /// let (force, _torque) = world.tool_wrench(grasper);
    /// assert!(force.z > 0.0, "pushed up: {force} N");
    ///
    /// // Close the jaws: they grasp the tissue between them.
    /// let low = above - 0.005;
    /// for f in 1..=10 {
    ///     world.set_tool_pose(grasper, pose(low, 0.6 * (1.0 - f as f32 / 10.0))).unwrap();
    ///     world.step();
    /// }
    /// assert!(world.tools()[grasper.0 as usize].grasping);
    ///
    /// // Pull up 1 cm: the held tissue, pinned below, pulls the tool down.
    /// for f in 1..=20 {
    ///     world.set_tool_pose(grasper, pose(low + 0.01 * f as f32 / 20.0, 0.0)).unwrap();
    ///     world.step();
    /// }
    /// let (force, _) = world.tool_wrench(grasper);
    /// assert!(force.z < 0.0, "pulled down: {force} N");
    /// ```
    #[must_use]
    pub fn tool_wrench(&self, id: ToolId) -> (Vec3, Vec3) {
        let Some(tool) = self.tools.get(id.0 as usize) else {
            return (Vec3::ZERO, Vec3::ZERO);
        };
        let dt = f64::from(self.recorded_dt());
        let inv_dt2 = 1.0 / (dt * dt);
        let x = &self.sys.nodes.positions;
        let o = tool.pose.position.as_dvec3();
        let (mut f, mut t) = (glam::DVec3::ZERO, glam::DVec3::ZERO);
        for &n in &tool.nodes {
            let fi = self.sys.impulses[n as usize].as_dvec3() * inv_dt2;
            f += fi;
            t += (x[n as usize].as_dvec3() - o).cross(fi);
        }
        for &slot in tool.slots.iter().take(tool.held.len()) {
            let fi = self.attachment_force(slot).as_dvec3();
            f += fi;
            t += (self.sys.attachments.substep_targets[slot.0 as usize].as_dvec3() - o).cross(fi);
        }
        let sat = |v: glam::DVec3| {
            let m = f64::from(f32::MAX);
            let c = |x: f64| if x.is_nan() { 0.0 } else { x.clamp(-m, m) };
            Vec3::new(c(v.x) as f32, c(v.y) as f32, c(v.z) as f32)
        };
        (sat(f), sat(t))
    }

    /// Contact statistics of the last frame: candidate pairs, contacts carrying load,
    /// deepest penetration (m) at the current positions, and the wall-clock time of
    /// collision handling (s).
    #[must_use]
    pub fn contact_stats(&self) -> ContactStats {
        let c = &self.sys.contacts;
        ContactStats {
            candidates: c.len(),
            active: c.active(),
            max_penetration: c.max_penetration(&self.sys.colliders, &self.sys.nodes.positions),
            collision_seconds: self.sys.collision_seconds,
        }
    }

    /// Place every node at `positions` (m) with zero velocity: a prescribed
    /// displacement of the whole scene (or a restored state). Pinned nodes move too.
    ///
    /// # Errors
    /// Wrong length or a non-finite position; nothing is changed then.
    pub fn set_positions(&mut self, positions: &[Vec3]) -> Result<(), WorldError> {
        let n = self.sys.nodes.len();
        if positions.len() != n {
            return Err(WorldError::WrongLength {
                what: "positions",
                expected: n,
                got: positions.len(),
            });
        }
        if !positions.iter().all(|p| p.is_finite()) {
            return Err(WorldError::NonFinite { what: "positions" });
        }
        self.wake();
        let nodes = &mut self.sys.nodes;
        nodes.positions.copy_from_slice(positions);
        nodes.prev_positions.copy_from_slice(positions);
        nodes.velocities.fill(Vec3::ZERO);
        for (k, &i) in self.sys.kinematic_nodes.iter().enumerate() {
            self.sys.kinematic_targets[k] = positions[i as usize];
        }
        Ok(())
    }

    /// Move plane `p` to `normal · x = offset` (m); it takes effect from the next
    /// step (a moving press).
    ///
    /// # Errors
    /// Unknown plane or non-finite offset.
    pub fn set_plane_offset(&mut self, p: usize, offset: f32) -> Result<(), WorldError> {
        if !offset.is_finite() {
            return Err(WorldError::NonFinite {
                what: "plane offset",
            });
        }
        let planes = &mut self.sys.planes;
        let count = planes.len();
        let slot = planes
            .offsets
            .get_mut(p)
            .ok_or(WorldError::NoSuchPlane { plane: p, count })?;
        if *slot != offset {
            *slot = offset;
            self.wake();
        }
        Ok(())
    }

    /// Internal force on every node (N): springs plus constraint forces of the last
    /// substep. `out` is resized to the node count.
    pub fn internal_forces(&self, out: &mut Vec<Vec3>) {
        out.resize(self.sys.nodes.len(), Vec3::ZERO);
        let recorded = SolverSettings {
            substeps: self.recorded_substeps,
            frame_dt: self.recorded_frame_dt,
            ..self.settings
        };
        self.sys.internal_forces(&recorded, out);
    }

    /// The substep length of the last frame stepped (s): the recorded impulses are
    /// that substep's, whatever adaptive substepping made of `settings().substeps`.
    fn recorded_dt(&self) -> f32 {
        self.recorded_frame_dt / self.recorded_substeps.max(1) as f32
    }

    /// Reaction force (N) the supports apply to hold `nodes` (see the module docs).
    /// Unknown node ids are ignored.
    #[must_use]
    pub fn reaction_force(&self, nodes: &[NodeId]) -> Vec3 {
        let mut f = Vec::new();
        self.internal_forces(&mut f);
        let n = &self.sys.nodes;
        let mut total = Vec3::ZERO;
        for id in nodes {
            let i = id.0 as usize;
            if i < n.len() {
                total -= f[i] + self.settings.gravity * n.masses[i] + n.external_forces[i];
            }
        }
        total
    }

    /// Force (N) the tissue exerts on the holder of attachment `id`; zero when inactive
    /// or unknown.
    #[must_use]
    pub fn attachment_force(&self, id: AttachmentId) -> Vec3 {
        let k = id.0 as usize;
        if k >= self.sys.attachments.len() {
            return Vec3::ZERO;
        }
        let dt = self.recorded_dt();
        -self.sys.attachments.force(k, 1.0 / (dt * dt))
    }

    /// Current volume (m³) of body `b`: tet sum for solids, enclosed volume for hollow
    /// bodies, 0 for custom bodies or an unknown index.
    #[must_use]
    pub fn body_volume(&self, b: usize) -> f64 {
        let Some(body) = self.bodies.get(b) else {
            return 0.0;
        };
        let x = &self.sys.nodes.positions;
        match body.kind {
            BodyKind::Solid => {
                body.tets
                    .iter()
                    .map(|t| {
                        let [a, bb, c, d] = t.map(|i| x[i as usize].as_dvec3());
                        (bb - a).cross(c - a).dot(d - a)
                    })
                    .sum::<f64>()
                    / 6.0
            }
            BodyKind::Hollow => {
                body.surface
                    .iter()
                    .map(|t| {
                        let [a, bb, c] = t.map(|i| x[i as usize].as_dvec3());
                        a.cross(bb).dot(c)
                    })
                    .sum::<f64>()
                    / 6.0
            }
            BodyKind::Custom => 0.0,
        }
    }

    /// Current volume over rest volume of body `b` (1 at rest; NaN for custom bodies).
    #[must_use]
    pub fn volume_ratio(&self, b: usize) -> f64 {
        self.body_volume(b) / self.bodies.get(b).map_or(f64::NAN, |x| x.rest_volume)
    }

    /// Kinetic energy `Σ ½ m v²` of the dynamic nodes (J).
    #[must_use]
    pub fn kinetic_energy(&self) -> f64 {
        let n = &self.sys.nodes;
        (0..n.len())
            .filter(|&i| n.kinds[i] == NodeKind::Dynamic)
            .map(|i| 0.5 * f64::from(n.masses[i]) * f64::from(n.velocities[i].length_squared()))
            .sum()
    }

    /// Constraint violation per kind at the current state.
    #[must_use]
    pub fn violations(&self) -> Violations {
        let x = &self.sys.nodes.positions;
        let worst = |f: &dyn Fn(&Island, &[Vec3]) -> f32| {
            self.sys
                .islands
                .iter()
                .map(|i| f(i, &x[i.nodes()]))
                .fold(0.0_f32, f32::max)
        };
        Violations {
            strain_limit: worst(&|i, x| i.strain_limits.max_violation(x)),
            tet_volume: worst(&|i, x| i.tet_volumes.max_violation(x)),
            surface_volume: worst(&|i, x| i.surface_volumes.max_violation(x)),
            attachment: self.sys.attachments.max_violation(x),
            plane: self.sys.planes.max_violation(x, &self.sys.nodes.inv_masses),
        }
    }

    /// Where the spring pass stands against its explicit stability bound at the
    /// current settings and state, with damping as the step applies it (see
    /// [`crate::solver::bound`]; in [`crate::SpringMode::Constraint`] only the
    /// Maxwell branches are explicit forces, so only they count).
    #[must_use]
    pub fn stability(&self) -> Stability {
        self.sys.stability(&self.settings)
    }
}

/// Attach the tissue near the jaws of `tool` to its jaws: the movable nodes within
/// `grasp_margin` of a jaw sphere, nearest first (ties by node id), as many as the
/// tool has slots. `found` is the reused candidate list (capacity for the slots plus
/// one, so nothing is allocated): a bounded insertion keeps the nearest, which is
/// what sorting every candidate and keeping the first would give.
fn grasp(sys: &mut System, tool: &mut Tool, found: &mut Vec<(f32, u32, ToolPart)>) {
    let x = &sys.nodes.positions;
    let keep = tool.slots.len();
    found.clear();
    for i in 0..sys.nodes.len() {
        if sys.nodes.inv_masses[i] <= 0.0 {
            continue;
        }
        let mut best: Option<(f32, ToolPart)> = None;
        for (k, sphere) in tool.desc.spheres.iter().enumerate() {
            if sphere.part == ToolPart::Shaft {
                continue;
            }
            let c = x[tool.nodes[k] as usize];
            let gap = (x[i] - c).length() - sphere.radius;
            if gap < tool.desc.grasp_margin && best.is_none_or(|(g, _)| gap < g) {
                best = Some((gap, sphere.part));
            }
        }
        let Some((gap, part)) = best else {
            continue;
        };
        // Nodes come in increasing order, so a tie in the gap goes after the ones
        // already kept, as a sort by (gap, node) would put it.
        let at = found.partition_point(|e| e.0.total_cmp(&gap).is_le());
        if at < keep {
            found.insert(at, (gap, i as u32, part));
            found.truncate(keep);
        }
    }
    tool.held.clear();
    for (k, &(_, node, part)) in found.iter().enumerate() {
        let slot = tool.slots[k].0 as usize;
        let p = x[node as usize];
        let a = &mut sys.attachments;
        a.nodes[slot] = node;
        a.targets[slot] = p;
        a.start_targets[slot] = p;
        a.substep_targets[slot] = p;
        a.lambdas[slot] = 0.0;
        a.active[slot] = true;
        tool.held
            .push((part, tool.pose.inverse_transform(&tool.desc, part, p)));
    }
    tool.grasping = !tool.held.is_empty();
}
