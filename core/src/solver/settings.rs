//! Solver settings.

use glam::Vec3;

/// How the spring dashpots `b1` are integrated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum Dashpot {
    /// Explicit where that is well inside its stability bound, implicit elsewhere: the
    /// springs at nodes whose explicit dashpot ratio exceeds
    /// [`AUTO_LIMIT`](crate::solver::dashpot::AUTO_LIMIT) go to the implicit solve, the
    /// rest stay in the explicit force. Stable for any `b1` and Δt, and the solve only
    /// costs where it is needed.
    #[default]
    Auto,
    /// Backward Euler on every dashpot over each substep, solved by conjugate gradients
    /// (see [`crate::solver::dashpot`]): stable for any `b1` and Δt.
    Implicit,
    /// The dashpot force `b1 ė` inside the explicit spring force, as in the seed. Only
    /// stable while `Δt b1 (w_i + w_j) < 2`.
    Explicit,
}

/// How the springs' elastic law and Kelvin–Voigt dashpot `b1` enter the step
/// (docs/model.md, "Spring modes").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum SpringMode {
    /// The method's own: the spring force is computed at the start of each substep and
    /// enters the prediction (the dashpots as the [`Dashpot`] mode says). Only
    /// conditionally stable in the elastic part (see [`crate::World::stability`]).
    #[default]
    Explicit,
    /// Each spring is a bilateral compliant distance constraint `C = |x_b − x_a| − l0`
    /// projected in every sweep before the strain limits, with compliance
    /// `α = 1 / k_s`, `k_s = f_el(e) / e` the law's secant stiffness at the substep's
    /// starting extension, and XPBD damping `β = b1` (see
    /// [`crate::constraints::spring_constraint`]). The spring pass adds no elastic or
    /// dashpot force and the dashpot solve is skipped ([`Dashpot`] has no effect);
    /// Maxwell branches stay explicit forces.
    Constraint,
    /// Vertex block descent (Chen et al. 2024): backward Euler on the springs' law,
    /// their dashpots and Maxwell branches and the tet volumes, minimised by one
    /// Newton step per node and sweep, Gauss–Seidel over a node colouring (see
    /// [`crate::solver::integrator::block_descent`]). Unconditionally stable: no
    /// adaptive substepping, [`Dashpot`] has no effect; strain limits, surface
    /// volumes, attachments and contacts stay projections after each sweep.
    Vbd,
    /// Implicit Euler by Newton's method: the same energy as [`SpringMode::Vbd`],
    /// each sweep one Newton iteration over all the island's nodes at once, its
    /// linear system solved by preconditioned conjugate gradients and its step
    /// chosen by a line search on the energy (see
    /// [`crate::solver::integrator::newton`]). Unconditionally stable, no adaptive
    /// substepping; the same projections after each iteration as block descent.
    Newton,
}

pub use crate::constraints::sweep::{Kernels, Solver, HYBRID_MIN_COLOUR};

crate::names::settings_names!(Dashpot, "dashpot mode", [Auto => "auto", Implicit => "implicit", Explicit => "explicit"]);
crate::names::settings_names!(SpringMode, "spring mode", [Explicit => "explicit", Constraint => "constraint", Vbd => "vbd", Newton => "newton"]);

/// How a frame is advanced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings {
    /// Frame length (s), > 0.
    pub frame_dt: f32,
    /// Substeps per frame, ≥ 1. Each substep runs the spring pass, the prediction and
    /// `iterations` projection sweeps.
    pub substeps: u32,
    /// Projection sweeps per substep, ≥ 1.
    pub iterations: u32,
    /// Gravity (m/s²) applied to every dynamic node.
    pub gravity: Vec3,
    /// How spring dashpots are integrated.
    pub dashpot: Dashpot,
    /// Scalar or SIMD kernels.
    pub kernels: Kernels,
    /// Springs as explicit forces (the default) or as constraints.
    pub spring_mode: SpringMode,
    /// Gauss–Seidel (the default), Jacobi or hybrid sweeps over the internal
    /// constraints.
    pub solver: Solver,
    /// Most substeps a frame may take when the step splits it further to keep the
    /// explicit springs inside their stability bound (adaptive substepping, see
    /// [`crate::World::step`]); a value at or below `substeps` turns adaptivity off.
    /// Default 512; in 1..=100000.
    pub max_substeps: u32,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            frame_dt: 1.0 / 60.0,
            substeps: 8,
            iterations: 4,
            gravity: Vec3::new(0.0, 0.0, -9.81),
            dashpot: Dashpot::Auto,
            kernels: Kernels::Simd,
            spring_mode: SpringMode::Explicit,
            solver: Solver::GaussSeidel,
            max_substeps: DEFAULT_MAX_SUBSTEPS,
        }
    }
}

/// [`SolverSettings::max_substeps`] by default.
pub const DEFAULT_MAX_SUBSTEPS: u32 = 512;

/// A solver setting out of its range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("solver setting `{field}` = {value} is invalid: {reason}")]
pub struct SettingsError {
    /// Name of the offending field.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What is required of it.
    pub reason: &'static str,
}

/// Shortest frame [`SolverSettings::validate`] accepts (s): a microsecond, a thousandth
/// of a haptic loop's period. Shorter frames only lose the positions' increments to
/// f32 rounding, and the forces read back (`λ / Δt²`) would overflow.
pub const MIN_FRAME_DT: f32 = 1e-6;
/// Longest frame [`SolverSettings::validate`] accepts (s).
pub const MAX_FRAME_DT: f32 = 1.0;

impl SolverSettings {
    /// Length of one substep (s).
    #[must_use]
    pub fn substep_dt(&self) -> f32 {
        self.frame_dt / self.substeps.max(1) as f32
    }

    /// Check every field (the enumerations, [`Dashpot`], [`Kernels`], [`SpringMode`]
    /// and [`Solver`], have no invalid values).
    ///
    /// # Errors
    /// The first field out of range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(MIN_FRAME_DT..=MAX_FRAME_DT).contains(&self.frame_dt) {
            return Err(SettingsError {
                field: "frame_dt",
                value: f64::from(self.frame_dt),
                reason: "must be in 1e-6..=1 s",
            });
        }
        if self.substeps == 0 || self.substeps > 100_000 {
            return Err(SettingsError {
                field: "substeps",
                value: f64::from(self.substeps),
                reason: "must be in 1..=100000",
            });
        }
        if self.max_substeps == 0 || self.max_substeps > 100_000 {
            return Err(SettingsError {
                field: "max_substeps",
                value: f64::from(self.max_substeps),
                reason: "must be in 1..=100000",
            });
        }
        if self.iterations == 0 || self.iterations > 100_000 {
            return Err(SettingsError {
                field: "iterations",
                value: f64::from(self.iterations),
                reason: "must be in 1..=100000",
            });
        }
        if !self.gravity.is_finite() {
            return Err(SettingsError {
                field: "gravity",
                value: f64::NAN,
                reason: "must be finite",
            });
        }
        Ok(())
    }
}
