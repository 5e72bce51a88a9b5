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
//! 3. every λ set to zero, then `iterations` Gauss–Seidel sweeps over the constraint
//!    kinds the scene holds (strain limits, tet volumes, surface volumes,
//!    attachments, planes last so contacts win);
//! 4. `v ← (x − x_prev) / Δt`, computed as `v_pred + (x − x̃) / Δt` for dynamic nodes
//!    (the same in exact arithmetic, without the `f32` cancellation at small Δt).

use super::{Kernels, SolverSettings};
use crate::constraints::{
    Attachments, Colliders, Contacts, PairKind, Planes, StrainLimits, SubstepCtx, SurfaceVolumes,
    TetVolumes,
};
use crate::data::{Nodes, Springs};
use crate::geometry::collide::{Aabb, SpatialHash};
use glam::Vec3;

/// Which stages a system needs; built from what it holds.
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
    /// Spring arena.
    pub springs: Springs,
    /// Strain limits.
    pub strain_limits: StrainLimits,
    /// Tet volumes.
    pub tet_volumes: TetVolumes,
    /// Surface volumes.
    pub surface_volumes: SurfaceVolumes,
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
    /// Scratch of the implicit dashpot solve.
    pub dashpot: super::dashpot::DashpotScratch,
    /// Which dashpots are explicit and which implicit (made on the first frame and
    /// again when the mode or the substep length changes).
    pub dashpot_split: super::dashpot::DashpotSplit,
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
    /// Each node's springs (for gathering per-spring forces per node).
    pub spring_adjacency: viscera_simd::NodeAdjacency,
    /// Per-spring results, packed `x, y, z` per spring (scratch).
    pub per_spring: Vec<f32>,
    /// Per-component factors of the prediction (see [`viscera_simd::kernels::node_factors`]).
    pub node_factors: NodeFactors,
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

impl System {
    /// Recompute the plan from what the system holds.
    pub fn refresh_plan(&mut self) {
        self.plan = StepPlan {
            springs: !self.springs.is_empty(),
            maxwell: self.springs.has_maxwell(),
            dashpots: self.springs.b1.iter().any(|&b| b > 0.0),
            external_forces: self.nodes.external_forces.iter().any(|f| *f != Vec3::ZERO),
            kinematic: !self.kinematic_nodes.is_empty(),
            strain_limits: !self.strain_limits.is_empty(),
            tet_volumes: !self.tet_volumes.is_empty(),
            surface_volumes: !self.surface_volumes.is_empty(),
            attachments: self.attachments.active.iter().any(|&a| a),
            planes: !self.planes.is_empty(),
            contacts: !self.colliders.is_empty(),
        };
        let n = self.nodes.len();
        self.node_factors.made_for = None;
        self.strain_limits.colour(n);
        self.tet_volumes.colour(n);
        self.strain_limits.copy_masses(&self.nodes.inv_masses);
        self.tet_volumes.copy_masses(&self.nodes.inv_masses);
        self.spring_adjacency =
            viscera_simd::NodeAdjacency::build(n, &self.springs.a, &self.springs.b);
        self.per_spring.resize(3 * self.springs.len(), 0.0);
        self.kinematic_slot = vec![u32::MAX; self.nodes.len()];
        for (k, &i) in self.kinematic_nodes.iter().enumerate() {
            self.kinematic_slot[i as usize] = k as u32;
        }
        self.forces.resize(self.nodes.len(), Vec3::ZERO);
        self.predicted.resize(self.nodes.len(), Vec3::ZERO);
        self.impulses.resize(self.nodes.len(), Vec3::ZERO);
        self.dashpot.resize(self.nodes.len(), self.springs.len());
    }

    /// Advance one frame. Allocates nothing.
    pub fn step(&mut self, settings: &SolverSettings) {
        let n_sub = settings.substeps.max(1) as usize;
        let dt = settings.frame_dt / n_sub as f32;
        let ctx = SubstepCtx::new(dt);
        let plan = self.plan;
        let kernels = settings.kernels;
        if plan.kinematic {
            for (k, &i) in self.kinematic_nodes.iter().enumerate() {
                self.kinematic_start[k] = self.nodes.positions[i as usize];
            }
        }
        self.collision_seconds = 0.0;
        if plan.contacts {
            self.broad_phase(settings.frame_dt);
        }
        let g = settings.gravity.to_array();
        if plan.dashpots && self.dashpot_split.made_for != Some((settings.dashpot, dt)) {
            let w = &self.nodes.inv_masses;
            self.dashpot_split
                .make(&self.springs.params(), w, dt, settings.dashpot);
        }
        let implicit = plan.dashpots && !self.dashpot_split.a.is_empty();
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
        for s in 0..n_sub {
            {
                let x = bytemuck::cast_slice::<Vec3, f32>(&self.nodes.positions);
                let f = bytemuck::cast_slice_mut::<Vec3, f32>(&mut self.forces);
                let ext: &[f32] = if plan.external_forces {
                    bytemuck::cast_slice(&self.nodes.external_forces)
                } else {
                    &[]
                };
                if plan.springs {
                    let v = bytemuck::cast_slice::<Vec3, f32>(&self.nodes.velocities);
                    let mut p = self.springs.params();
                    if plan.dashpots {
                        p.b1 = &self.dashpot_split.b1_explicit;
                    }
                    let out = &mut self.per_spring;
                    match kernels {
                        Kernels::Scalar => {
                            viscera_simd::spring_forces_per_spring(x, v, &p, plan.dashpots, out);
                        }
                        Kernels::Simd => {
                            viscera_simd::spring_forces_per_spring_x8(x, v, &p, plan.dashpots, out);
                        }
                    }
                    viscera_simd::gather_per_node(&self.spring_adjacency, out, ext, f);
                } else if plan.external_forces {
                    f.copy_from_slice(ext);
                } else {
                    f.fill(0.0);
                }
                if plan.maxwell {
                    let sp = &mut self.springs;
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
            let nodes = &mut self.nodes;
            if implicit {
                super::dashpot::solve(
                    &nodes.positions,
                    &mut nodes.velocities,
                    &nodes.masses,
                    &nodes.inv_masses,
                    &self.dashpot_split.implicit_params(),
                    &self.dashpot_split.adjacency,
                    dt,
                    &mut self.dashpot,
                );
            }
            {
                let nf = &self.node_factors;
                let v = bytemuck::cast_slice_mut(&mut nodes.velocities);
                let f = bytemuck::cast_slice(&self.forces);
                let x = bytemuck::cast_slice_mut(&mut nodes.positions);
                let xp = bytemuck::cast_slice_mut(&mut nodes.prev_positions);
                match kernels {
                    Kernels::Scalar => {
                        viscera_simd::kernels::predict_velocities_lanes(
                            v, f, &nf.keep, &nf.w3, &nf.g3, dt,
                        );
                        viscera_simd::kernels::predict_positions_lanes(x, xp, v, &nf.w3, dt);
                    }
                    Kernels::Simd => {
                        viscera_simd::kernels::predict_velocities_x8(
                            v, f, &nf.keep, &nf.w3, &nf.g3, dt,
                        );
                        viscera_simd::kernels::predict_positions_x8(x, xp, v, &nf.w3, dt);
                    }
                }
            }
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
                &mut self.strain_limits,
                &mut self.tet_volumes,
                &mut self.surface_volumes,
                &mut self.attachments,
                &mut self.planes,
                &mut self.contacts,
            );
            let (x, xp, w) = (
                &mut nodes.positions,
                &nodes.prev_positions,
                &nodes.inv_masses,
            );
            // The last substep records the constraint impulses for the observables.
            let imp: &mut [Vec3] = if s + 1 == n_sub {
                self.impulses.fill(Vec3::ZERO);
                self.attachments.impulses.fill(Vec3::ZERO);
                &mut self.impulses
            } else {
                &mut []
            };
            let last_it = settings.iterations.saturating_sub(1);
            for it in 0..settings.iterations {
                if plan.strain_limits {
                    // The first sweep records each block's slack; later ones skip,
                    // exactly, the blocks that cannot have become active.
                    let reference: &[Vec3] = if self.no_strain_skip {
                        &[]
                    } else {
                        &self.predicted
                    };
                    self.strain_limits
                        .project(x, xp, w, &ctx, imp, kernels, reference, it == 0);
                }
                if plan.tet_volumes {
                    self.tet_volumes.project(x, xp, w, &ctx, imp, kernels);
                }
                if plan.surface_volumes {
                    self.surface_volumes.project(x, xp, w, &ctx, imp);
                }
                if plan.attachments {
                    self.attachments.project(x, xp, w, &ctx, imp);
                }
                if plan.contacts {
                    let t0 = std::time::Instant::now();
                    self.contacts
                        .project(&self.colliders, x, xp, w, &ctx, imp, it == last_it);
                    self.collision_seconds += t0.elapsed().as_secs_f64();
                }
                if plan.planes {
                    self.planes.project(x, w, &ctx, imp);
                }
            }
            {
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

    fn reset_lambdas(
        p: StepPlan,
        sl: &mut StrainLimits,
        tv: &mut TetVolumes,
        sv: &mut SurfaceVolumes,
        at: &mut Attachments,
        pl: &mut Planes,
        ct: &mut Contacts,
    ) {
        if p.strain_limits {
            sl.lambdas.fill(0.0);
        }
        if p.tet_volumes {
            tv.lambdas.fill(0.0);
        }
        if p.surface_volumes {
            sv.lambdas.fill(0.0);
        }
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
    pub fn internal_forces(&self, settings: &SolverSettings, out: &mut [Vec3]) {
        out.fill(Vec3::ZERO);
        let x = &self.nodes.positions;
        {
            let xf = bytemuck::cast_slice::<Vec3, f32>(x);
            let vf = bytemuck::cast_slice::<Vec3, f32>(&self.nodes.velocities);
            let of = bytemuck::cast_slice_mut::<Vec3, f32>(out);
            viscera_simd::spring_forces(xf, vf, &self.springs.params(), true, of);
        }
        let sp = &self.springs;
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
                out[i] += f;
                out[j] -= f;
            }
        }
        let dt = settings.substep_dt();
        let inv_dt2 = 1.0 / (dt * dt);
        for (o, i) in out.iter_mut().zip(&self.impulses) {
            *o += *i * inv_dt2;
        }
    }
}
