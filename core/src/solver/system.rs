//! The state the solver advances ([`System`]), the stages it needs ([`StepPlan`]) and
//! the caches the prediction reuses ([`NodeFactors`]).
//!
//! The plan's flags are set here and only here: from what the system holds
//! ([`System::refresh_plan`]), and when an external force or an attachment is switched
//! on or off ([`System::set_external_force`], [`System::set_attachment_active`],
//! [`System::refresh_attachment_flag`]). A stage whose flag is off is never entered.

use super::bound::BoundRows;
use super::guard::Snapshot;
use super::island::{Elements, Island};
use crate::constraints::{Attachments, Colliders, Contacts, Planes};
use crate::data::Nodes;
use crate::geometry::collide::{Aabb, SpatialHash};
use glam::Vec3;

/// Which stages a system needs; built from what it holds (the island stages are on
/// when any island needs them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepPlan {
    /// Spring pass.
    pub springs: bool,
    /// Maxwell branch pass.
    pub maxwell: bool,
    /// Spring dashpots (some spring has `b1 > 0`).
    pub dashpots: bool,
    /// External forces present.
    pub external_forces: bool,
    /// Kinematic node interpolation.
    pub kinematic: bool,
    /// Strain-limit projection.
    pub strain_limits: bool,
    /// Tet-volume projection.
    pub tet_volumes: bool,
    /// Surface-volume projection.
    pub surface_volumes: bool,
    /// Attachment projection.
    pub attachments: bool,
    /// Plane contacts.
    pub planes: bool,
    /// Collision between primitives (broad phase, narrow phase, contacts).
    pub contacts: bool,
}

/// Everything the solver advances.
#[derive(Clone, Debug, Default)]
pub struct System {
    /// Node arena.
    pub nodes: Nodes,
    /// The islands, in node order, covering every node (see [`super::island`]).
    pub islands: Vec<Island>,
    /// Whether the islands' work runs on several threads (when at least two of them
    /// hold [`PARALLEL_ISLAND`] elements or more).
    pub parallel_islands: bool,
    /// Attachments.
    pub attachments: Attachments,
    /// Planes.
    pub planes: Planes,
    /// Kinematic nodes.
    pub kinematic_nodes: Vec<u32>,
    /// Their positions at the start of the current frame (m).
    pub kinematic_start: Vec<Vec3>,
    /// Their targets at the end of the current frame (m).
    pub kinematic_targets: Vec<Vec3>,
    /// Force scratch (N), one per node.
    pub forces: Vec<Vec3>,
    /// Predicted positions of the current substep, before projection (m).
    pub predicted: Vec<Vec3>,
    /// Constraint impulses `Σ ∇C Δλ` per node in the last substep of the last frame
    /// (N·s², i.e. force × Δt²).
    pub impulses: Vec<Vec3>,
    /// The stages to run.
    pub plan: StepPlan,
    /// Number of islands asleep.
    pub asleep_count: usize,
    /// Inverse masses with 0 on the nodes of sleeping islands (what the coupling phase
    /// uses while any island sleeps).
    pub awake_w: Vec<f32>,
    /// Whether each node's island is asleep.
    pub frozen: Vec<bool>,
    /// The islands of each contact pair's two primitives (scratch).
    pub pair_islands: Vec<(u32, u32)>,
    /// Collision primitives.
    pub colliders: Colliders,
    /// Contact candidates of the current frame.
    pub contacts: Contacts,
    /// Broad phase.
    pub hash: SpatialHash,
    /// Boxes of the spheres (broad-phase scratch).
    pub sphere_boxes: Vec<Aabb>,
    /// Boxes of the triangles (broad-phase scratch).
    pub triangle_boxes: Vec<Aabb>,
    /// Box of each collision group's primitives (broad-phase scratch).
    pub group_boxes: Vec<Aabb>,
    /// Switch off the exact skipping of strain-limit blocks that cannot be active (it
    /// never changes a result; the switch exists so a test can show that).
    pub no_strain_skip: bool,
    /// Switch off the broad phase's group culling (it never changes the pairs found;
    /// the switch exists so a test can show that).
    pub no_group_culling: bool,
    /// Wall-clock seconds spent on collision (broad phase and contact projection) in
    /// the last frame.
    pub collision_seconds: f64,
    /// Position of each node in `kinematic_nodes`, `u32::MAX` for other nodes.
    pub kinematic_slot: Vec<u32>,
    /// Per-component factors of the prediction (see [`viscera_simd::kernels::node_factors`]).
    pub node_factors: NodeFactors,
    /// The energy check's bookkeeping (see [`super::guard`]).
    pub energy: super::guard::EnergyWatch,
    /// Per island, whether it had contact candidates in the last frame stepped.
    pub in_contact: Vec<bool>,
    /// The substep (s) of the last frame stepped, whose last projection left the
    /// constraints' multipliers `λ` (0 before the first step): the energy check
    /// reads the constraints' forces `λ / Δt²` from them.
    pub lambda_dt: f32,
    /// Whether the last frame stepped solved the springs in the projection
    /// ([`super::SpringMode::Constraint`]).
    pub lambda_spring_constraints: bool,
    /// The frame's starting state, kept for fault containment (see [`super::guard`]).
    pub snapshot: Snapshot,
    /// Per-node row sums of the stability bound (scratch of adaptive substepping).
    pub bound_rows: BoundRows,
}

/// The expanded per-component node factors of the prediction, made for one substep
/// length and gravity (remade when either changes, and cleared when masses or
/// dampings change).
#[derive(Clone, Debug, Default)]
pub struct NodeFactors {
    /// The `(Δt, g)` they were made for.
    pub made_for: Option<(f32, [f32; 3])>,
    /// `1 / (1 + Δt w b0)` per component.
    pub keep: Vec<f32>,
    /// Inverse mass per component (0 for fixed nodes).
    pub w3: Vec<f32>,
    /// Gravity per component (0 for fixed nodes).
    pub g3: Vec<f32>,
}

/// Elements an island must hold to be given its own thread.
pub const PARALLEL_ISLAND: usize = 2048;

impl System {
    /// Make the system from its nodes and elements (world node ids): split the
    /// elements into islands, then [`Self::refresh_plan`].
    pub fn set_elements(&mut self, elements: Elements) {
        self.islands = super::island::partition(self.nodes.len(), elements);
        self.refresh_plan();
    }

    /// Recompute the plan (and each island's colouring, adjacency and scratch) from
    /// what the system holds.
    pub fn refresh_plan(&mut self) {
        let w = &self.nodes.inv_masses;
        for (k, isl) in self.islands.iter_mut().enumerate() {
            isl.refresh(&w[isl.nodes()]);
            isl.group = k as u32;
        }
        let any = |f: fn(&Island) -> bool| self.islands.iter().any(f);
        self.plan = StepPlan {
            springs: any(|i| i.plan.springs),
            maxwell: any(|i| i.plan.maxwell),
            dashpots: any(|i| i.plan.dashpots),
            external_forces: self.nodes.external_forces.iter().any(|f| *f != Vec3::ZERO),
            kinematic: !self.kinematic_nodes.is_empty(),
            strain_limits: any(|i| i.plan.strain_limits),
            tet_volumes: any(|i| i.plan.tet_volumes),
            surface_volumes: any(|i| i.plan.surface_volumes),
            attachments: self.attachments.active.iter().any(|&a| a),
            planes: !self.planes.is_empty(),
            contacts: !self.colliders.is_empty(),
        };
        self.parallel_islands = self
            .islands
            .iter()
            .filter(|i| i.elements() >= PARALLEL_ISLAND)
            .count()
            >= 2;
        let n = self.nodes.len();
        self.node_factors.made_for = None;
        self.kinematic_slot = vec![u32::MAX; n];
        for (k, &i) in self.kinematic_nodes.iter().enumerate() {
            self.kinematic_slot[i as usize] = k as u32;
        }
        self.forces.resize(n, Vec3::ZERO);
        self.predicted.resize(n, Vec3::ZERO);
        self.impulses.resize(n, Vec3::ZERO);
        self.asleep_count = 0;
        self.awake_w.clone_from(&self.nodes.inv_masses);
        self.frozen.clear();
        self.frozen.resize(n, false);
    }

    /// The island holding world node `i` (the last island for an id past the end).
    #[must_use]
    pub fn island_of(&self, i: usize) -> usize {
        self.islands
            .partition_point(|isl| (isl.first + isl.len) as usize <= i)
            .min(self.islands.len().saturating_sub(1))
    }

    /// Set node `i`'s external force (N) and the plan's flag with it: a non-zero
    /// force switches the stage on without a scan (setting many nodes' forces is
    /// then linear, not quadratic); only a zero one looks at the others to see
    /// whether it may switch it off.
    pub fn set_external_force(&mut self, i: usize, force: Vec3) {
        self.nodes.external_forces[i] = force;
        self.plan.external_forces =
            force != Vec3::ZERO || self.nodes.external_forces.iter().any(|f| *f != Vec3::ZERO);
    }

    /// Switch attachment `k` on or off. Its multiplier starts again from zero, and one
    /// switched on starts from where its target is now (no jump from an old frame).
    pub fn set_attachment_active(&mut self, k: usize, active: bool) {
        let a = &mut self.attachments;
        a.active[k] = active;
        a.lambdas[k] = 0.0;
        if active {
            a.start_targets[k] = a.targets[k];
        }
        self.refresh_attachment_flag();
    }

    /// Set the plan's attachment flag from the attachments that are active (after a
    /// grasp or a release changed them).
    pub fn refresh_attachment_flag(&mut self) {
        self.plan.attachments = self.attachments.active.iter().any(|&a| a);
    }
}
