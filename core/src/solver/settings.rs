//! Solver settings.

use glam::Vec3;

/// How the spring dashpots `b1` are integrated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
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

/// Which implementation of the hot kernels the step uses.
///
/// Both walk the constraints in the same (coloured) order with the same arithmetic,
/// so they give bit-identical results; the scalar path is the reference the SIMD
/// path is tested against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Kernels {
    /// One element at a time.
    Scalar,
    /// Eight elements per instruction (`wide::f32x8`).
    #[default]
    Simd,
}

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
        }
    }
}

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

impl SolverSettings {
    /// Length of one substep (s).
    #[must_use]
    pub fn substep_dt(&self) -> f32 {
        self.frame_dt / self.substeps.max(1) as f32
    }

    /// Check every field.
    ///
    /// # Errors
    /// The first field out of range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(self.frame_dt.is_finite() && self.frame_dt > 0.0) {
            return Err(SettingsError {
                field: "frame_dt",
                value: f64::from(self.frame_dt),
                reason: "must be finite and > 0",
            });
        }
        if self.substeps == 0 || self.substeps > 100_000 {
            return Err(SettingsError {
                field: "substeps",
                value: f64::from(self.substeps),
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
