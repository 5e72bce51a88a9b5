//! One frame of the method (docs/model.md, "One step"), stage by stage.
//!
//! [`System::advance`] is the frame as a world runs it: plan it, step it, check it,
//! let what is at rest sleep.
//!
//! 1. **Plan**: a snapshot of the state for fault containment ([`super::guard`]); the
//!    substep count, the frame's own or, with adaptive substepping, the fewest inside
//!    the explicit springs' stability bound ([`super::bound`]); the energy check's
//!    reference energy.
//! 2. **Step** ([`System::step`]), with `Δt = frame_dt / substeps`:
//!    1. *begin*: the kinematic nodes' start positions, the frame's constants;
//!    2. *collide*, if the scene has colliders: the broad phase, the islands it
//!       couples, the contact pairs prepared ([`super::collision`]);
//!    3. *prepare* the integrator (see [`super::integrator`]) and the prediction's
//!       per-node factors;
//!    4. per substep:
//!       - *predict*, per island: the integrator's forces at the substep's start (in
//!         [`SpringMode::Explicit`] the springs' forces, Maxwell branches and the
//!         implicit dashpot solve; in [`SpringMode::Constraint`] none, the spring
//!         constraints' compliances set instead), then
//!         `v ← v / (1 + Δt w b0) + Δt (g + w (f_s + f_ext))` and `x ← x + Δt v`;
//!       - *move targets*: kinematic nodes and attachment targets to their substep
//!         positions;
//!       - *project*: every λ set to zero, then `iterations` sweeps, each over every
//!         island's own constraints (the integrator's first, then strain limits, tet
//!         volumes, surface volumes; Gauss–Seidel, Jacobi or hybrid as
//!         [`super::Solver`] says, see [`super`], "Solver variants") and then, on one
//!         thread, what couples islands (attachments, contacts, planes last so
//!         contacts win); the last substep records the constraint impulses;
//!       - *finish*: `v ← (x − x_prev) / Δt`, computed as `v_pred + (x − x̃) / Δt` for
//!         dynamic nodes (the same in exact arithmetic, without the `f32`
//!         cancellation at small Δt);
//!    5. *end*: the attachments' targets become the next frame's start.
//! 3. **Check**: the energy check and fault containment; an island that failed is
//!    restored to the frame's start and reported ([`super::guard`]).
//! 4. **Sleep**: islands at rest long enough stop being stepped ([`super::sleep`]).

use super::guard::Fault;
use super::integrator;
use super::island::Island;
use super::sleep::SleepParams;
use super::system::{StepPlan, System};
use super::views::{each_island, Views};
use super::{Kernels, Solver, SolverSettings, SpringMode};
use crate::constraints::sweep::with_lanes;
use crate::constraints::SubstepCtx;
use glam::Vec3;

/// How a frame's checks are set (see [`super::guard`] and [`super::sleep`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameGuards {
    /// Speed (m/s) above which a movable node fails the check.
    pub speed_bound: f32,
    /// The energy check's growth factor (`None`: off).
    pub energy_growth: Option<f32>,
    /// When islands at rest fall asleep (`None`: never).
    pub sleep: Option<SleepParams>,
}

/// What a frame did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameReport {
    /// Substeps it took (0 when every island slept and nothing was stepped).
    pub substeps: u32,
    /// Islands the checks restored to the frame's start.
    pub restored: usize,
}

/// A frame's constants, fixed by its plan: what every stage reads.
#[derive(Clone, Copy, Debug)]
pub(super) struct Frame {
    /// Substeps.
    pub(super) substeps: usize,
    /// Substep length (s).
    pub(super) dt: f32,
    /// The projections' per-substep constants.
    pub(super) ctx: SubstepCtx,
    /// The stages the system needs.
    pub(super) plan: StepPlan,
    /// Scalar or SIMD kernels.
    pub(super) kernels: Kernels,
    /// The sweeps' solver variant.
    pub(super) solver: Solver,
    /// The integrator.
    pub(super) mode: SpringMode,
    /// Sweeps per substep.
    pub(super) iterations: u32,
    /// Whether the islands run side by side.
    pub(super) par: bool,
    /// The strain limits' exact skipping switched off.
    pub(super) no_strain_skip: bool,
}

impl System {
    /// One frame as a world runs it (see the module docs): plan, step, check, sleep.
    /// A system whose islands all sleep only reports zero substeps. The faults
    /// contained are appended to `faults`.
    pub fn advance(
        &mut self,
        settings: &SolverSettings,
        guards: FrameGuards,
        frame: u64,
        faults: &mut Vec<Fault>,
    ) -> FrameReport {
        if self.all_asleep() {
            self.collision_seconds = 0.0;
            return FrameReport::default();
        }
        // Plan.
        let mut snapshot = std::mem::take(&mut self.snapshot);
        self.snapshot(&mut snapshot);
        let mut run = *settings;
        run.substeps = self.substeps_needed(settings);
        let gravity = settings.gravity;
        if guards.energy_growth.is_some() {
            let mut watch = std::mem::take(&mut self.energy);
            watch.before_frame(self, gravity);
            self.energy = watch;
        }
        // Step.
        self.step(&run);
        // Check.
        let mut watch = std::mem::take(&mut self.energy);
        match guards.energy_growth {
            Some(g) => watch.check(self, gravity, f64::from(g)),
            None => watch.verdicts.clear(),
        }
        let restored = self.contain(
            &snapshot,
            guards.speed_bound,
            frame,
            &watch.verdicts,
            matches!(settings.spring_mode, SpringMode::Vbd | SpringMode::Newton),
            faults,
        );
        self.energy = watch;
        self.snapshot = snapshot;
        // Sleep.
        if let Some(p) = guards.sleep {
            self.sleep_pass(p);
        }
        FrameReport {
            substeps: run.substeps,
            restored,
        }
    }

    /// Advance one frame at exactly `settings.substeps` substeps, without the checks
    /// (see the module docs, stage 2). Allocates nothing once the contact buffers
    /// have grown to the scene's needs ([`System::contact_capacity`]).
    pub fn step(&mut self, settings: &SolverSettings) {
        let fr = self.begin_frame(settings);
        self.collide(settings.frame_dt);
        integrator::prepare(self, settings, fr.dt);
        self.refresh_node_factors(fr.dt, settings.gravity.to_array());
        for s in 0..fr.substeps {
            self.predict(&fr);
            self.move_targets(&fr, s);
            integrator::targets(self, fr.mode);
            let record = s + 1 == fr.substeps;
            self.start_projection(&fr, record);
            for it in 0..fr.iterations {
                self.project(&fr, it, record);
            }
            self.finish_substep(&fr);
        }
        self.end_frame(&fr);
    }

    /// The frame's constants; the kinematic nodes' start positions.
    fn begin_frame(&mut self, settings: &SolverSettings) -> Frame {
        let substeps = settings.substeps.max(1) as usize;
        let dt = settings.frame_dt / substeps as f32;
        self.lambda_dt = dt;
        self.lambda_spring_constraints = settings.spring_mode == SpringMode::Constraint;
        if self.plan.kinematic {
            for (k, &i) in self.kinematic_nodes.iter().enumerate() {
                self.kinematic_start[k] = self.nodes.positions[i as usize];
            }
        }
        Frame {
            substeps,
            dt,
            ctx: SubstepCtx::new(dt),
            plan: self.plan,
            kernels: settings.kernels,
            solver: settings.solver,
            mode: settings.spring_mode,
            iterations: settings.iterations,
            par: self.parallel_islands,
            no_strain_skip: self.no_strain_skip,
        }
    }

    /// The prediction's per-component factors for substep length `dt` and gravity
    /// `g` (remade only when either changed).
    fn refresh_node_factors(&mut self, dt: f32, g: [f32; 3]) {
        if self.node_factors.made_for == Some((dt, g)) {
            return;
        }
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

    /// Per awake island: the integrator's forces, then the prediction of velocities
    /// and positions.
    fn predict(&mut self, fr: &Frame) {
        let op = |isl: &mut Island, mut vw: Views<'_>| {
            if isl.asleep {
                return;
            }
            integrator::forces(fr, isl, &mut vw);
            let v = bytemuck::cast_slice_mut(vw.v);
            let f = bytemuck::cast_slice(vw.f);
            let x = bytemuck::cast_slice_mut(vw.x);
            let xp = bytemuck::cast_slice_mut(vw.xp);
            let dt = fr.dt;
            with_lanes!(fr.kernels, L => {
                viscera_simd::kernels::predict_velocities::<L>(v, f, vw.keep, vw.w3, vw.g3, dt);
                viscera_simd::kernels::predict_positions::<L>(x, xp, v, vw.w3, dt);
            });
        };
        let views = Views::all(
            &mut self.nodes,
            &mut self.forces,
            &mut [],
            &self.predicted,
            &self.node_factors,
        );
        each_island(&mut self.islands, views, fr.par, &op);
    }

    /// Kinematic nodes and attachment targets to substep `s`'s positions; the
    /// predicted positions kept for the velocity update.
    fn move_targets(&mut self, fr: &Frame, s: usize) {
        let nodes = &mut self.nodes;
        if fr.plan.kinematic {
            let t = (s + 1) as f32 / fr.substeps as f32;
            for (k, &i) in self.kinematic_nodes.iter().enumerate() {
                nodes.positions[i as usize] =
                    self.kinematic_start[k].lerp(self.kinematic_targets[k], t);
            }
        }
        self.predicted.copy_from_slice(&nodes.positions);
        if fr.plan.attachments {
            self.attachments.interpolate_targets(s, fr.substeps);
        }
    }

    /// The coupling constraints' multipliers to zero (the islands' own are reset in
    /// the first sweep); in the recording substep the impulses of the awake nodes
    /// too (a sleeping island keeps the impulses it last recorded).
    fn start_projection(&mut self, fr: &Frame, record: bool) {
        let p = fr.plan;
        if p.attachments {
            self.attachments.lambdas.fill(0.0);
        }
        if p.planes {
            self.planes.lambdas.fill(0.0);
        }
        if p.contacts {
            self.contacts.lambdas.fill(0.0);
        }
        if !record {
            return;
        }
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

    /// Sweep `it`: each awake island's own constraints, then what couples islands.
    fn project(&mut self, fr: &Frame, it: u32, record: bool) {
        let op = |isl: &mut Island, mut vw: Views<'_>| {
            if isl.asleep {
                return;
            }
            let p = isl.plan;
            if it == 0 {
                integrator::reset(fr, isl, &mut vw);
                isl.strain_limits.lambdas.fill(0.0);
                isl.tet_volumes.lambdas.fill(0.0);
                isl.surface_volumes.lambdas.fill(0.0);
            }
            integrator::project(fr, isl, &mut vw);
            let (ctx, kernels, solver) = (&fr.ctx, fr.kernels, fr.solver);
            if p.strain_limits {
                // The first sweep records each block's slack; later ones skip,
                // exactly, the blocks that cannot have become active.
                let reference: &[Vec3] = if fr.no_strain_skip { &[] } else { vw.pred };
                isl.strain_limits.project(
                    vw.x,
                    vw.xp,
                    vw.w,
                    ctx,
                    vw.imp,
                    kernels,
                    solver,
                    reference,
                    it == 0,
                );
            }
            if p.tet_volumes && !integrator::owns_tet_volumes(fr.mode) {
                isl.tet_volumes
                    .project(vw.x, vw.xp, vw.w, ctx, vw.imp, kernels, solver);
            }
            if p.surface_volumes {
                isl.surface_volumes.project(vw.x, vw.xp, vw.w, ctx, vw.imp);
            }
        };
        let imp: &mut [Vec3] = if record { &mut self.impulses } else { &mut [] };
        let views = Views::all(
            &mut self.nodes,
            &mut self.forces,
            imp,
            &self.predicted,
            &self.node_factors,
        );
        each_island(&mut self.islands, views, fr.par, &op);
        self.project_coupling(fr, it, record);
    }

    /// What couples islands, on one thread, with the nodes of sleeping islands
    /// immovable: attachments, contacts (timed into the collision time), planes.
    fn project_coupling(&mut self, fr: &Frame, it: u32, record: bool) {
        let p = fr.plan;
        let (x, xp) = (&mut self.nodes.positions, &self.nodes.prev_positions);
        let w = if self.asleep_count > 0 {
            &self.awake_w
        } else {
            &self.nodes.inv_masses
        };
        let imp: &mut [Vec3] = if record { &mut self.impulses } else { &mut [] };
        let ctx = &fr.ctx;
        if p.attachments {
            self.attachments.project(x, xp, w, ctx, imp);
        }
        if p.contacts {
            let t0 = std::time::Instant::now();
            let last = it + 1 == fr.iterations;
            self.contacts
                .project(&self.colliders, x, xp, w, ctx, imp, last, fr.kernels);
            self.collision_seconds += t0.elapsed().as_secs_f64();
        }
        if p.planes {
            self.planes.project(x, w, ctx, imp);
        }
    }

    /// The velocity update from the projected positions.
    fn finish_substep(&mut self, fr: &Frame) {
        let nodes = &mut self.nodes;
        let (x, xp, xpred) = (
            bytemuck::cast_slice(&nodes.positions),
            bytemuck::cast_slice(&nodes.prev_positions),
            bytemuck::cast_slice(&self.predicted),
        );
        let v = bytemuck::cast_slice_mut(&mut nodes.velocities);
        let w3 = &self.node_factors.w3;
        let dt = fr.dt;
        with_lanes!(fr.kernels, L => {
            viscera_simd::kernels::update_velocities::<L>(x, xp, xpred, w3, v, dt);
        });
    }

    /// The attachments' targets become the next frame's start.
    fn end_frame(&mut self, fr: &Frame) {
        if fr.plan.attachments {
            let a = &mut self.attachments;
            a.start_targets.copy_from_slice(&a.targets);
        }
    }
}
