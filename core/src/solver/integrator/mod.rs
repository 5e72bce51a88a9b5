//! How the springs enter a substep: the integrator seam.
//!
//! The choice is [`SpringMode`], one per world ([`super::SolverSettings::spring_mode`]).
//! Everything in a frame that depends on it goes through the functions of this module,
//! each a `match` on the mode that hands over to the integrator's own file:
//!
//! | stage | [`SpringMode::Explicit`] ([`explicit`]) | [`SpringMode::Constraint`] ([`constraint`]) | [`SpringMode::Vbd`] ([`block_descent`]) |
//! |---|---|---|---|
//! | `prepare`, once a frame | split the dashpots between the explicit force and the implicit solve for the substep length | build the spring constraints (once) | colour the nodes, make their adjacency (once) |
//! | `forces`, each substep's prediction | the law's force, Maxwell forces, the implicit dashpot solve on the starting velocities | no spring force; Maxwell states relaxed and the constraints' compliances set from the starting extensions | no spring force; Maxwell states relaxed, their backward-Euler stiffnesses set |
//! | `reset`, first sweep | nothing | the spring constraints' multipliers to zero | the starting guess (the prediction less the substep's accelerations) |
//! | `project`, each sweep | nothing | the spring constraints, a symmetric sweep, before the island's strain limits | one Newton step per node, colour by colour, then the repair of inverted tets |
//! | `owns_tet_volumes` | no | no | yes: the tets are energies, their projection is skipped |
//! | `internal_forces`, read-outs | the law's and the Maxwell branches' forces at the current state | nothing (their forces are in the recorded impulses) | the law's, the Maxwell branches' and the tets' forces at the current state |
//! | `explicit_slopes`, stability | the law's slope now and at worst | only the Maxwell branches (nothing else is explicit) | nothing (nothing is explicit) |
//!
//! [`SpringMode::Newton`] ([`newton`]) shares every stage with block descent except
//! `project`: there each sweep is one Newton iteration on the same energy over all
//! the island's nodes at once (conjugate gradients, then a line search).
//!
//! The rest of a substep (external forces, node damping, the prediction itself, the
//! other constraints, the velocity update) is the same for every integrator and lives
//! in [`super::step`].
//!
//! # Adding an integrator
//! A new [`SpringMode`] variant, its file beside [`explicit`] and [`constraint`] with
//! the functions the table names, one arm in each function of this module, and its
//! per-island state in [`super::Island`]. Nothing else in the step needs to know.

pub mod block_descent;
pub mod constraint;
pub mod explicit;
pub mod newton;

use super::bound::Slope;
use super::island::Island;
use super::step::Frame;
use super::system::System;
use super::views::Views;
use super::{SolverSettings, SpringMode};
use glam::Vec3;

/// Once a frame, before its first substep, at substep length `dt`.
pub(super) fn prepare(sys: &mut System, settings: &SolverSettings, dt: f32) {
    match settings.spring_mode {
        SpringMode::Explicit => explicit::prepare(sys, settings.dashpot, dt),
        SpringMode::Constraint => constraint::prepare(sys),
        SpringMode::Vbd | SpringMode::Newton => block_descent::prepare(sys),
    }
}

/// Each substep, after the attachments' targets moved to the substep's.
pub(super) fn targets(sys: &mut System, mode: SpringMode) {
    if matches!(mode, SpringMode::Vbd | SpringMode::Newton) {
        block_descent::targets(sys);
    }
}

/// At the start of a substep, on an awake island: the forces the prediction kicks
/// with, written to `vw.f` (the island's external forces included), and whatever the
/// integrator does to the starting velocities before the kick.
pub(super) fn forces(fr: &Frame, isl: &mut Island, vw: &mut Views<'_>) {
    match fr.mode {
        SpringMode::Explicit => explicit::forces(fr, isl, vw),
        SpringMode::Constraint => constraint::forces(fr, isl, vw),
        SpringMode::Vbd | SpringMode::Newton => block_descent::forces(fr, isl, vw),
    }
}

/// At the first sweep of a substep: the integrator's own multipliers back to zero,
/// or its starting guess made.
pub(super) fn reset(fr: &Frame, isl: &mut Island, vw: &mut Views<'_>) {
    match fr.mode {
        SpringMode::Explicit => {}
        SpringMode::Constraint => constraint::reset(isl),
        SpringMode::Vbd | SpringMode::Newton => block_descent::reset(fr, vw),
    }
}

/// In every sweep, first among an island's constraints: the integrator's own
/// projection.
pub(super) fn project(fr: &Frame, isl: &mut Island, vw: &mut Views<'_>) {
    match fr.mode {
        SpringMode::Explicit => {}
        SpringMode::Constraint => constraint::project(fr, isl, vw),
        SpringMode::Vbd => block_descent::project(fr, isl, vw),
        SpringMode::Newton => newton::project(fr, isl, vw),
    }
}

/// Whether the integrator holds the tet volumes itself (as energies), so that the
/// sweep's own tet-volume projection is skipped.
pub(super) fn owns_tet_volumes(mode: SpringMode) -> bool {
    matches!(mode, SpringMode::Vbd | SpringMode::Newton)
}

/// The springs' share of the internal force on the island's nodes (N), added to `out`
/// (the island's slice), at positions `x` and velocities `v` (the island's slices).
pub(super) fn internal_forces(
    mode: SpringMode,
    isl: &Island,
    x: &[Vec3],
    v: &[Vec3],
    out: &mut [Vec3],
) {
    match mode {
        SpringMode::Explicit => explicit::internal_forces(isl, x, v, out),
        SpringMode::Constraint => {}
        SpringMode::Vbd | SpringMode::Newton => block_descent::internal_forces(isl, x, v, out),
    }
}

/// Which stiffness the springs count with in the explicit stability bound, now and
/// at worst (see [`super::bound`]), and whether adaptive substepping applies.
pub(super) fn explicit_slopes(mode: SpringMode) -> (Slope, Slope, bool) {
    match mode {
        SpringMode::Explicit => (Slope::Current, Slope::Worst, true),
        SpringMode::Constraint => (Slope::MaxwellOnly, Slope::MaxwellOnly, false),
        SpringMode::Vbd | SpringMode::Newton => (Slope::Implicit, Slope::Implicit, false),
    }
}
