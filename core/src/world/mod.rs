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
//! `scene_file`, with the `scene-file` feature). Each call of [`World::step`] advances one frame of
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
use crate::solver::{Island, SolverSettings, System};
use crate::tissue::Tissue;
use crate::tool::{Tool, ToolId, ToolPart, ToolPose};
use glam::Vec3;
use std::ops::Range;

mod error;
mod inputs;
mod observe;
mod tools;

pub use error::WorldError;
pub use observe::{ContactStats, Violations};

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
    /// The material it was built with; for a body of a [`Tissue`], the tissue's
    /// body-level fields ([`Tissue::as_material`]: no spring constants, those are per
    /// edge in the arena).
    pub material: Material,
    /// The tissue it was built with, if it was built from one (its per-edge constants:
    /// [`crate::tissue::map_solid`], [`crate::tissue::map_surface`]).
    pub tissue: Option<Tissue>,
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
}
