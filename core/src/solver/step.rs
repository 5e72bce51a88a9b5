//! One frame of the method (docs/model.md, "One step").
//!
//! Once per frame, if the scene has colliders: the broad phase (spatial hash over
//! the primitives' boxes, inflated by how far a node can move in the frame) collects
//! the candidate contact pairs; their narrow phase runs in every iteration.
//!
//! Per substep of length Δt = frame_dt / substeps:
//! 1. spring forces `f_s` (and Maxwell branches) at the substep's start;
//! 2. the dashpots the [`super::Dashpot`] mode makes implicit (all of them in `Implicit`,
//!    those at nodes past the explicit bound in `Auto`, none in `Explicit`) act first
//!    on the substep's starting velocities by backward Euler (a conjugate-gradient
//!    solve, see [`super::dashpot`]) instead of inside `f_s`; then the prediction with
//!    implicit node damping `v ← v / (1 + Δt w b0) + Δt (g + w (f_s + f_ext))` and
//!    `x ← x + Δt v`;
//!    kinematic nodes and attachment targets move to their substep positions;
//! 3. every λ set to zero, then `iterations` sweeps over the constraint kinds the
//!    scene holds (strain limits, tet volumes, surface volumes, attachments, planes
//!    last so contacts win): Gauss–Seidel, or for the islands' own kinds Jacobi or
//!    hybrid passes as [`super::Solver`] says (see [`super`], "Solver variants");
//! 4. `v ← (x − x_prev) / Δt`, computed as `v_pred + (x − x̃) / Δt` for dynamic nodes
//!    (the same in exact arithmetic, without the `f32` cancellation at small Δt).
//!
//! In [`SpringMode::Constraint`] step 1 computes no spring force at all: it relaxes the
//! Maxwell states to the substep's starting extensions and sets each spring
//! constraint's compliance and target from them (the law's tangent plus the Maxwell
//! branch's backward-Euler stiffness); step 2 has no dashpot solve; and in step 3 every sweep
//! projects each island's spring constraints first, forward and then backward (a
//! symmetric sweep), before its strain limits (see
//! [`crate::constraints::spring_constraint`]).

use super::island::{Elements, Island};
use super::{Kernels, SolverSettings, SpringMode};
use crate::constraints::{Attachments, Colliders, Contacts, PairKind, Planes, SubstepCtx};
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
    /// ([`SpringMode::Constraint`]).
    pub lambda_spring_constraints: bool,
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

/// One island's share of the node arrays during a step (or all of them, before
/// [`Views::split`]).
struct Views<'a> {
    x: &'a mut [Vec3],
    xp: &'a mut [Vec3],
    v: &'a mut [Vec3],
    f: &'a mut [Vec3],
    /// Impulse recorder (empty when not recording).
    imp: &'a mut [Vec3],
    pred: &'a [Vec3],
    m: &'a [f32],
    w: &'a [f32],
    ext: &'a [Vec3],
    keep: &'a [f32],
    w3: &'a [f32],
    g3: &'a [f32],
}

fn split_mut<T>(s: &mut [T], k: usize) -> (&mut [T], &mut [T]) {
    if s.is_empty() {
        (Default::default(), Default::default())
    } else {
        s.split_at_mut(k)
    }
}

fn split_ref<T>(s: &[T], k: usize) -> (&[T], &[T]) {
    if s.is_empty() {
        (s, s)
    } else {
        s.split_at(k)
    }
}

impl<'a> Views<'a> {
    /// The first `k` nodes and the rest.
    fn split(self, k: usize) -> (Views<'a>, Views<'a>) {
        let (x0, x1) = split_mut(self.x, k);
        let (xp0, xp1) = split_mut(self.xp, k);
        let (v0, v1) = split_mut(self.v, k);
        let (f0, f1) = split_mut(self.f, k);
        let (i0, i1) = split_mut(self.imp, k);
        let (p0, p1) = split_ref(self.pred, k);
        let (m0, m1) = split_ref(self.m, k);
        let (w0, w1) = split_ref(self.w, k);
        let (e0, e1) = split_ref(self.ext, k);
        let (k0, k1) = split_ref(self.keep, 3 * k);
        let (a0, a1) = split_ref(self.w3, 3 * k);
        let (g0, g1) = split_ref(self.g3, 3 * k);
        (
            Views {
                x: x0,
                xp: xp0,
                v: v0,
                f: f0,
                imp: i0,
                pred: p0,
                m: m0,
                w: w0,
                ext: e0,
                keep: k0,
                w3: a0,
                g3: g0,
            },
            Views {
                x: x1,
                xp: xp1,
                v: v1,
                f: f1,
                imp: i1,
                pred: p1,
                m: m1,
                w: w1,
                ext: e1,
                keep: k1,
                w3: a1,
                g3: g1,
            },
        )
    }
}

/// Run `op` on every island with its share of the node arrays, the two halves of the
/// island list side by side on the rayon pool when `par` (an island's numbers do not
/// depend on which thread runs it, or on what runs beside it).
fn each_island<F>(islands: &mut [Island], views: Views<'_>, par: bool, op: &F)
where
    F: Fn(&mut Island, Views<'_>) + Sync,
{
    match islands.len() {
        0 => {}
        1 => op(&mut islands[0], views),
        n => {
            let mid = n / 2;
            let k = (islands[mid].first - islands[0].first) as usize;
            let (li, ri) = islands.split_at_mut(mid);
            let (lv, rv) = views.split(k);
            // Fork only when both halves have enough awake work to pay for it.
            let awake = |i: &[Island]| -> usize {
                i.iter().filter(|i| !i.asleep).map(Island::elements).sum()
            };
            if par && awake(li) >= PARALLEL_ISLAND && awake(ri) >= PARALLEL_ISLAND {
                rayon::join(
                    || each_island(li, lv, par, op),
                    || each_island(ri, rv, par, op),
                );
            } else {
                each_island(li, lv, par, op);
                each_island(ri, rv, par, op);
            }
        }
    }
}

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

    /// Put island `k` to sleep or wake it (its rest count starts again either way).
    pub fn set_island_asleep(&mut self, k: usize, asleep: bool) {
        let Some(isl) = self.islands.get_mut(k) else {
            return;
        };
        isl.still_frames = 0;
        if isl.asleep == asleep {
            return;
        }
        isl.asleep = asleep;
        let r = isl.nodes();
        self.frozen[r.clone()].fill(asleep);
        if asleep {
            self.asleep_count += 1;
            self.awake_w[r].fill(0.0);
        } else {
            self.asleep_count -= 1;
            self.awake_w[r.clone()].copy_from_slice(&self.nodes.inv_masses[r]);
        }
    }

    /// Wake the island of world node `i` (something from outside changed what acts
    /// on it: its energy check's quiet stretch ends too).
    pub fn wake_node(&mut self, i: usize) {
        let k = self.island_of(i);
        self.set_island_asleep(k, false);
        self.energy.drive(k);
    }

    /// Wake every island (and end every island's quiet stretch).
    pub fn wake_all(&mut self) {
        for k in 0..self.islands.len() {
            self.set_island_asleep(k, false);
        }
        self.energy.drive_all();
    }

    /// Whether every island is asleep (the step then has nothing to do).
    #[must_use]
    pub fn all_asleep(&self) -> bool {
        !self.islands.is_empty() && self.asleep_count == self.islands.len()
    }

    /// After the broad phase: wake every sleeping island that has a candidate pair
    /// with an awake one (repeatedly, since a woken island wakes its own sleeping
    /// neighbours), find the contact groups, and drop the pairs between sleeping
    /// islands.
    fn couple_islands(&mut self) {
        for (k, isl) in self.islands.iter_mut().enumerate() {
            isl.group = k as u32;
        }
        if self.islands.len() < 2 || self.contacts.is_empty() {
            return;
        }
        let mut pairs = std::mem::take(&mut self.pair_islands);
        pairs.clear();
        {
            let col = &self.colliders;
            let ct = &self.contacts;
            for k in 0..ct.len() {
                let na = col.sphere_nodes[ct.a[k] as usize];
                let nb = match ct.kinds[k] {
                    PairKind::SphereSphere => col.sphere_nodes[ct.b[k] as usize],
                    PairKind::SphereTriangle => col.triangles[ct.b[k] as usize][0],
                };
                pairs.push((
                    self.island_of(na as usize) as u32,
                    self.island_of(nb as usize) as u32,
                ));
            }
        }
        loop {
            let woken = pairs.iter().find_map(|&(a, b)| {
                let (sa, sb) = (
                    self.islands[a as usize].asleep,
                    self.islands[b as usize].asleep,
                );
                (a != b && sa != sb).then_some(if sa { a } else { b })
            });
            match woken {
                Some(k) => self.set_island_asleep(k as usize, false),
                None => break,
            }
        }
        // Contact groups: union of the islands joined by pairs (roots are the lowest
        // island of each group, so the result does not depend on the pair order).
        fn root(isl: &mut [Island], mut k: usize) -> usize {
            while isl[k].group as usize != k {
                let up = isl[k].group as usize;
                isl[k].group = isl[up].group;
                k = up;
            }
            k
        }
        for &(a, b) in &pairs {
            let (ra, rb) = (
                root(&mut self.islands, a as usize),
                root(&mut self.islands, b as usize),
            );
            if ra != rb {
                let (lo, hi) = (ra.min(rb), ra.max(rb));
                self.islands[hi].group = lo as u32;
            }
        }
        for k in 0..self.islands.len() {
            let r = root(&mut self.islands, k);
            self.islands[k].group = r as u32;
        }
        if self.asleep_count > 0 {
            let islands = &self.islands;
            let mut k = 0;
            self.contacts.retain(|_, _, _| {
                let (a, b) = pairs[k];
                k += 1;
                !(islands[a as usize].asleep && islands[b as usize].asleep)
            });
        }
        self.pair_islands = pairs;
    }

    /// Number of springs over all islands.
    #[must_use]
    pub fn spring_count(&self) -> usize {
        self.islands.iter().map(|i| i.springs.len()).sum()
    }

    /// The elements the broad phase's and the contacts' buffers have room for, all
    /// together. These are the step's only buffers sized by what a frame meets
    /// rather than by the scene: they grow (and keep their size) in a frame whose
    /// contact candidates outnumber any frame's before, and that is the only way a
    /// step allocates after its first frame (`tests/tests/no_alloc.rs`).
    #[must_use]
    pub fn contact_capacity(&self) -> usize {
        self.hash.capacity()
            + self.contacts.capacity()
            + self.sphere_boxes.capacity()
            + self.triangle_boxes.capacity()
    }

    /// Number of (strain-limit, tet-volume, surface-volume) constraints over all
    /// islands.
    #[must_use]
    pub fn internal_constraint_counts(&self) -> (usize, usize, usize) {
        self.islands.iter().fold((0, 0, 0), |(a, b, c), i| {
            (
                a + i.strain_limits.len(),
                b + i.tet_volumes.len(),
                c + i.surface_volumes.len(),
            )
        })
    }

    /// Most conjugate-gradient iterations any island's dashpot solve took in the last
    /// substep.
    #[must_use]
    pub fn dashpot_iterations(&self) -> usize {
        self.islands
            .iter()
            .map(|i| i.dashpot.last_iterations)
            .max()
            .unwrap_or(0)
    }

    /// Advance one frame. Allocates nothing.
    pub fn step(&mut self, settings: &SolverSettings) {
        let n_sub = settings.substeps.max(1) as usize;
        let dt = settings.frame_dt / n_sub as f32;
        self.lambda_dt = dt;
        self.lambda_spring_constraints = settings.spring_mode == SpringMode::Constraint;
        let ctx = SubstepCtx::new(dt);
        let plan = self.plan;
        let kernels = settings.kernels;
        let solver = settings.solver;
        let par = self.parallel_islands;
        if plan.kinematic {
            for (k, &i) in self.kinematic_nodes.iter().enumerate() {
                self.kinematic_start[k] = self.nodes.positions[i as usize];
            }
        }
        self.collision_seconds = 0.0;
        if plan.contacts {
            self.broad_phase(settings.frame_dt);
            self.couple_islands();
            let t0 = std::time::Instant::now();
            self.contacts.prepare(&self.colliders, self.nodes.len());
            self.collision_seconds += t0.elapsed().as_secs_f64();
        }
        // Which islands have contact candidates this frame (the tet repair is
        // suspended there, and the energy check ends their quiet stretch).
        self.in_contact.clear();
        self.in_contact.resize(self.islands.len(), false);
        if plan.contacts {
            let (col, ct) = (&self.colliders, &self.contacts);
            for k in 0..ct.len() {
                let na = col.sphere_nodes[ct.a[k] as usize];
                let nb = match ct.kinds[k] {
                    PairKind::SphereSphere => col.sphere_nodes[ct.b[k] as usize],
                    PairKind::SphereTriangle => col.triangles[ct.b[k] as usize][0],
                };
                for i in [na, nb] {
                    let k = self.island_of(i as usize);
                    self.in_contact[k] = true;
                }
            }
        }
        for (isl, &c) in self.islands.iter_mut().zip(&self.in_contact) {
            isl.tet_volumes.repair_suspended = c;
        }
        let g = settings.gravity.to_array();
        // In constraint mode the springs (law and dashpot) are projected, not forces.
        let spring_constraints = settings.spring_mode == SpringMode::Constraint;
        if plan.springs && spring_constraints {
            let w = &self.nodes.inv_masses;
            for isl in &mut self.islands {
                if isl.plan.springs && !isl.spring_constraints.built {
                    let n = isl.len as usize;
                    isl.spring_constraints
                        .build(&isl.springs, n, &w[isl.nodes()]);
                }
            }
        }
        if plan.dashpots && !spring_constraints {
            let w = &self.nodes.inv_masses;
            for isl in &mut self.islands {
                if isl.plan.dashpots && isl.dashpot_split.made_for != Some((settings.dashpot, dt)) {
                    let wi = &w[isl.nodes()];
                    isl.dashpot_split
                        .make(&isl.springs.params(), wi, dt, settings.dashpot);
                }
            }
        }
        if self.node_factors.made_for != Some((dt, g)) {
            let nf = &mut self.node_factors;
            let n3 = 3 * self.nodes.len();
            nf.keep.resize(n3, 0.0);
            nf.w3.resize(n3, 0.0);
            nf.g3.resize(n3, 0.0);
            viscera_simd::kernels::node_factors(
                &self.nodes.inv_masses,
                &self.nodes.damping,
                g,
                dt,
                &mut nf.keep,
                &mut nf.w3,
                &mut nf.g3,
            );
            nf.made_for = Some((dt, g));
        }
        // Phase 1 of a substep, per island: spring forces at the substep's start, the
        // implicit dashpots, the prediction.
        let predict = |isl: &mut Island, vw: Views<'_>| {
            if isl.asleep {
                return;
            }
            let p = isl.plan;
            {
                let x = bytemuck::cast_slice::<Vec3, f32>(vw.x);
                let f = bytemuck::cast_slice_mut::<Vec3, f32>(vw.f);
                let ext: &[f32] = if plan.external_forces {
                    bytemuck::cast_slice(vw.ext)
                } else {
                    &[]
                };
                if p.springs && !spring_constraints {
                    let v = bytemuck::cast_slice::<Vec3, f32>(vw.v);
                    let mut sp = isl.springs.params();
                    if p.dashpots {
                        sp.b1 = &isl.dashpot_split.b1_explicit;
                    }
                    let out = &mut isl.per_spring;
                    match kernels {
                        Kernels::Scalar => {
                            viscera_simd::spring_forces_per_spring(x, v, &sp, p.dashpots, out);
                        }
                        Kernels::Simd => {
                            viscera_simd::spring_forces_per_spring_x8(x, v, &sp, p.dashpots, out);
                        }
                    }
                    viscera_simd::gather_per_node(&isl.spring_adjacency, out, ext, f);
                } else if !ext.is_empty() {
                    f.copy_from_slice(ext);
                } else {
                    f.fill(0.0);
                }
                if p.springs && spring_constraints {
                    // The Maxwell branches go into the spring constraints (implicit).
                    let sp = &mut isl.springs;
                    if p.maxwell {
                        crate::constraints::spring_constraint::relax_maxwell(sp, vw.x, dt);
                    }
                    isl.spring_constraints
                        .update_compliances(vw.x, &sp.maxwell_state, dt);
                } else if p.maxwell {
                    let sp = &mut isl.springs;
                    viscera_simd::maxwell_forces(
                        x,
                        &sp.a,
                        &sp.b,
                        &sp.rest_lengths,
                        &sp.maxwell_stiffness,
                        &sp.maxwell_viscosity,
                        &mut sp.maxwell_state,
                        dt,
                        f,
                    );
                }
            }
            if p.dashpots && !spring_constraints && !isl.dashpot_split.a.is_empty() {
                super::dashpot::solve(
                    vw.x,
                    vw.v,
                    vw.m,
                    vw.w,
                    &isl.dashpot_split.implicit_params(),
                    &isl.dashpot_split.adjacency,
                    dt,
                    &mut isl.dashpot,
                );
            }
            let v = bytemuck::cast_slice_mut(vw.v);
            let f = bytemuck::cast_slice(vw.f);
            let x = bytemuck::cast_slice_mut(vw.x);
            let xp = bytemuck::cast_slice_mut(vw.xp);
            match kernels {
                Kernels::Scalar => {
                    viscera_simd::kernels::predict_velocities_lanes(
                        v, f, vw.keep, vw.w3, vw.g3, dt,
                    );
                    viscera_simd::kernels::predict_positions_lanes(x, xp, v, vw.w3, dt);
                }
                Kernels::Simd => {
                    viscera_simd::kernels::predict_velocities_x8(v, f, vw.keep, vw.w3, vw.g3, dt);
                    viscera_simd::kernels::predict_positions_x8(x, xp, v, vw.w3, dt);
                }
            }
        };
        let no_strain_skip = self.no_strain_skip;
        for s in 0..n_sub {
            each_island(
                &mut self.islands,
                Self::views(
                    &mut self.nodes,
                    &mut self.forces,
                    &mut [],
                    &self.predicted,
                    &self.node_factors,
                ),
                par,
                &predict,
            );
            let nodes = &mut self.nodes;
            if plan.kinematic {
                let t = (s + 1) as f32 / n_sub as f32;
                for (k, &i) in self.kinematic_nodes.iter().enumerate() {
                    nodes.positions[i as usize] =
                        self.kinematic_start[k].lerp(self.kinematic_targets[k], t);
                }
            }
            self.predicted.copy_from_slice(&nodes.positions);
            if plan.attachments {
                self.attachments.interpolate_targets(s, n_sub);
            }
            Self::reset_lambdas(
                plan,
                &mut self.attachments,
                &mut self.planes,
                &mut self.contacts,
            );
            // The last substep records the constraint impulses for the observables.
            let record = s + 1 == n_sub;
            if record {
                // A sleeping island keeps the impulses it last recorded.
                if self.asleep_count == 0 {
                    self.impulses.fill(Vec3::ZERO);
                    self.attachments.impulses.fill(Vec3::ZERO);
                } else {
                    for isl in self.islands.iter().filter(|i| !i.asleep) {
                        self.impulses[isl.nodes()].fill(Vec3::ZERO);
                    }
                    let a = &mut self.attachments;
                    for (imp, &i) in a.impulses.iter_mut().zip(&a.nodes) {
                        if !self.frozen[i as usize] {
                            *imp = Vec3::ZERO;
                        }
                    }
                }
            }
            let last_it = settings.iterations.saturating_sub(1);
            for it in 0..settings.iterations {
                // Each island's own constraints (strain limits, tet volumes, surface
                // volumes)...
                let project = |isl: &mut Island, vw: Views<'_>| {
                    if isl.asleep {
                        return;
                    }
                    let p = isl.plan;
                    let springs_here = spring_constraints && p.springs;
                    if it == 0 {
                        if springs_here {
                            isl.spring_constraints.limits.lambdas.fill(0.0);
                        }
                        isl.strain_limits.lambdas.fill(0.0);
                        isl.tet_volumes.lambdas.fill(0.0);
                        isl.surface_volumes.lambdas.fill(0.0);
                    }
                    if springs_here {
                        // The springs first (constraint mode): bilateral, never skipped.
                        isl.spring_constraints
                            .project(vw.x, vw.xp, vw.w, &ctx, vw.imp, kernels, solver);
                    }
                    if p.strain_limits {
                        // The first sweep records each block's slack; later ones skip,
                        // exactly, the blocks that cannot have become active.
                        let reference: &[Vec3] = if no_strain_skip { &[] } else { vw.pred };
                        isl.strain_limits.project(
                            vw.x,
                            vw.xp,
                            vw.w,
                            &ctx,
                            vw.imp,
                            kernels,
                            solver,
                            reference,
                            it == 0,
                        );
                    }
                    if p.tet_volumes {
                        isl.tet_volumes
                            .project(vw.x, vw.xp, vw.w, &ctx, vw.imp, kernels, solver);
                    }
                    if p.surface_volumes {
                        isl.surface_volumes.project(vw.x, vw.xp, vw.w, &ctx, vw.imp);
                    }
                };
                let imp: &mut [Vec3] = if record { &mut self.impulses } else { &mut [] };
                each_island(
                    &mut self.islands,
                    Self::views(
                        &mut self.nodes,
                        &mut self.forces,
                        imp,
                        &self.predicted,
                        &self.node_factors,
                    ),
                    par,
                    &project,
                );
                // ...then what couples them, in one thread (the nodes of sleeping
                // islands immovable).
                let (x, xp) = (&mut self.nodes.positions, &self.nodes.prev_positions);
                let w = if self.asleep_count > 0 {
                    &self.awake_w
                } else {
                    &self.nodes.inv_masses
                };
                let imp: &mut [Vec3] = if record { &mut self.impulses } else { &mut [] };
                if plan.attachments {
                    self.attachments.project(x, xp, w, &ctx, imp);
                }
                if plan.contacts {
                    let t0 = std::time::Instant::now();
                    self.contacts.project(
                        &self.colliders,
                        x,
                        xp,
                        w,
                        &ctx,
                        imp,
                        it == last_it,
                        kernels,
                    );
                    self.collision_seconds += t0.elapsed().as_secs_f64();
                }
                if plan.planes {
                    self.planes.project(x, w, &ctx, imp);
                }
            }
            {
                let nodes = &mut self.nodes;
                let (x, xp, xpred) = (
                    bytemuck::cast_slice(&nodes.positions),
                    bytemuck::cast_slice(&nodes.prev_positions),
                    bytemuck::cast_slice(&self.predicted),
                );
                let v = bytemuck::cast_slice_mut(&mut nodes.velocities);
                let w3 = &self.node_factors.w3;
                match kernels {
                    Kernels::Scalar => {
                        viscera_simd::kernels::update_velocities_lanes(x, xp, xpred, w3, v, dt);
                    }
                    Kernels::Simd => {
                        viscera_simd::kernels::update_velocities_x8(x, xp, xpred, w3, v, dt);
                    }
                }
            }
        }
        if plan.attachments {
            let a = &mut self.attachments;
            a.start_targets.copy_from_slice(&a.targets);
        }
    }

    /// All the node arrays as one [`Views`].
    fn views<'a>(
        nodes: &'a mut Nodes,
        forces: &'a mut [Vec3],
        imp: &'a mut [Vec3],
        pred: &'a [Vec3],
        nf: &'a NodeFactors,
    ) -> Views<'a> {
        Views {
            x: &mut nodes.positions,
            xp: &mut nodes.prev_positions,
            v: &mut nodes.velocities,
            f: forces,
            imp,
            pred,
            m: &nodes.masses,
            w: &nodes.inv_masses,
            ext: &nodes.external_forces,
            keep: &nf.keep,
            w3: &nf.w3,
            g3: &nf.g3,
        }
    }

    fn reset_lambdas(p: StepPlan, at: &mut Attachments, pl: &mut Planes, ct: &mut Contacts) {
        if p.attachments {
            at.lambdas.fill(0.0);
        }
        if p.planes {
            pl.lambdas.fill(0.0);
        }
        if p.contacts {
            ct.lambdas.fill(0.0);
        }
    }
    /// Candidate contact pairs for the coming frame: boxes of every primitive,
    /// inflated by how far its nodes can move in the frame (capped at 5 cm), through
    /// the spatial hash.
    pub fn broad_phase(&mut self, frame_dt: f32) {
        let start = std::time::Instant::now();
        let x = &self.nodes.positions;
        // How far node i may move this frame: its speed times the frame for dynamic
        // nodes, its step to the target for kinematic ones (plus a small slack); each
        // box is inflated by its own nodes' reach, so a pair closing in from both
        // sides is still found.
        let v = &self.nodes.velocities;
        let reach = |i: usize| -> f32 {
            let k = self.kinematic_slot[i];
            let r = if k != u32::MAX {
                (self.kinematic_targets[k as usize] - x[i]).length()
            } else {
                v[i].length() * frame_dt
            };
            r.min(0.05) + 1e-4
        };
        let col = &self.colliders;
        self.sphere_boxes.clear();
        for (&n, &r) in col.sphere_nodes.iter().zip(&col.sphere_radii) {
            let p = x[n as usize];
            let e = glam::Vec3::splat(r + reach(n as usize));
            self.sphere_boxes.push(Aabb {
                min: p - e,
                max: p + e,
            });
        }
        self.triangle_boxes.clear();
        for (t, &h) in col.triangles.iter().zip(&col.triangle_thickness) {
            let [a, b, c] = t.map(|k| x[k as usize]);
            let m = t.iter().map(|&k| reach(k as usize)).fold(0.0, f32::max);
            let e = glam::Vec3::splat(h + m);
            self.triangle_boxes.push(Aabb {
                min: a.min(b).min(c) - e,
                max: a.max(b).max(c) + e,
            });
        }
        // Cull by group: a primitive whose box meets no other group's box (and whose
        // group does not collide with itself) can be in no pair the filter accepts, so
        // it is left out of the hash (an empty box is skipped). The pairs found are the
        // same; the hash sees only the primitives near another body.
        let groups = col
            .sphere_groups
            .iter()
            .chain(&col.triangle_groups)
            .map(|&g| g as usize + 1)
            .max()
            .unwrap_or(0);
        self.group_boxes.clear();
        self.group_boxes.resize(groups, Aabb::EMPTY);
        for (b, &g) in self.sphere_boxes.iter().zip(&col.sphere_groups) {
            if let Some(gb) = self.group_boxes.get_mut(g as usize) {
                *gb = gb.union(*b);
            }
        }
        for (b, &g) in self.triangle_boxes.iter().zip(&col.triangle_groups) {
            if let Some(gb) = self.group_boxes.get_mut(g as usize) {
                *gb = gb.union(*b);
            }
        }
        let gb = &self.group_boxes;
        let near_other = |b: &Aabb, g: u32| -> bool {
            let g = g as usize;
            col.self_collision.get(g).copied().unwrap_or(false)
                || gb
                    .iter()
                    .enumerate()
                    .any(|(h, o)| h != g && o.is_valid() && o.overlaps(b))
        };
        let cull = !self.no_group_culling;
        for (b, &g) in self.sphere_boxes.iter_mut().zip(&col.sphere_groups) {
            if cull && !near_other(b, g) {
                *b = Aabb::EMPTY;
            }
        }
        for (b, &g) in self.triangle_boxes.iter_mut().zip(&col.triangle_groups) {
            if cull && !near_other(b, g) {
                *b = Aabb::EMPTY;
            }
        }
        self.contacts.clear();
        let pairs = self.hash.find_pairs(&self.sphere_boxes, |i, j| {
            col.spheres_may_touch(i as usize, j as usize)
        });
        for &(i, j) in pairs {
            self.contacts.push(PairKind::SphereSphere, i, j);
        }
        if !col.triangles.is_empty() {
            let pairs =
                self.hash
                    .find_pairs_between(&self.sphere_boxes, &self.triangle_boxes, |i, t| {
                        col.sphere_triangle_may_touch(i as usize, t as usize)
                    });
            for &(i, t) in pairs {
                self.contacts.push(PairKind::SphereTriangle, i, t);
            }
        }
        self.collision_seconds += start.elapsed().as_secs_f64();
    }

    /// Internal force on every node (N) at the current state: springs (and Maxwell
    /// branches, at their current internal state) plus the constraint forces of the
    /// last substep (the recorded impulses over Δt²). `out` is overwritten; it must have one entry
    /// per node.
    ///
    /// In [`SpringMode::Constraint`] the springs' law, dashpot and Maxwell branch are
    /// constraints, so their forces are in the recorded impulses and are not added
    /// again.
    pub fn internal_forces(&self, settings: &SolverSettings, out: &mut [Vec3]) {
        out.fill(Vec3::ZERO);
        let explicit_springs = settings.spring_mode == SpringMode::Explicit;
        for isl in &self.islands {
            let r = isl.nodes();
            let x = &self.nodes.positions[r.clone()];
            let o = &mut out[r.clone()];
            if explicit_springs {
                let xf = bytemuck::cast_slice::<Vec3, f32>(x);
                let vf = bytemuck::cast_slice::<Vec3, f32>(&self.nodes.velocities[r]);
                let of = bytemuck::cast_slice_mut::<Vec3, f32>(o);
                viscera_simd::spring_forces(xf, vf, &isl.springs.params(), true, of);
            }
            if !explicit_springs {
                // Constraint mode: the Maxwell branches are in the spring constraints.
                continue;
            }
            let sp = &isl.springs;
            for s in 0..sp.len() {
                let km = sp.maxwell_stiffness[s];
                if km <= 0.0 {
                    continue;
                }
                let (i, j) = (sp.a[s] as usize, sp.b[s] as usize);
                let d = x[j] - x[i];
                let l = d.length();
                if l > 0.0 {
                    let f = d / l * (km * (l - sp.rest_lengths[s] - sp.maxwell_state[s]));
                    o[i] += f;
                    o[j] -= f;
                }
            }
        }
        let dt = settings.substep_dt();
        let inv_dt2 = 1.0 / (dt * dt);
        for (o, i) in out.iter_mut().zip(&self.impulses) {
            *o += *i * inv_dt2;
        }
    }
}
