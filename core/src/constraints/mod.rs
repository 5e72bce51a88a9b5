//! XPBD constraints, one file per kind, sharing the update in [`xpbd_delta`].
//!
//! # The XPBD update
//! A constraint `C(x) = 0` (or `C(x) ≥ 0` / `≤ 0` for unilateral ones) with compliance
//! `α` (the inverse of its stiffness; 0 is a hard constraint) and Lagrange multiplier
//! `λ` is projected by
//!
//! ```text
//! α̃ = α / Δt²
//! Δλ = (−C(x) − α̃ λ) / (Σ_k w_k |∇_k C|² + α̃)
//! Δx_k = w_k ∇_k C Δλ,   λ ← λ + Δλ
//! ```
//!
//! `λ` is set to zero at the start of every substep and kept across the iterations of
//! that substep. (Resetting it every iteration instead turns the compliant update into
//! plain PBD, whose stiffness grows with the iteration count.) With constraint damping
//! `β` (units of time × stiffness, so that `α β` is a time), `γ = α β / Δt` and
//!
//! ```text
//! Δλ = (−C − α̃ λ − γ ∇C·(x − x_prev)) / ((1 + γ) Σ_k w_k |∇_k C|² + α̃)
//! ```
//!
//! The force the constraint exerts on node `k` during the substep is
//! `∇_k C λ / Δt²` (N). Every `project` takes an impulse recorder `imp`: when it is
//! not empty (the solver passes it in the last substep of a frame), each projection
//! adds `∇_k C Δλ` — with the gradient it actually used — to `imp[k]`, so the
//! reaction forces the observables report are exactly the pushes the constraints
//! gave, and balance the loads at equilibrium. An empty `imp` records nothing.
//!
//! # Colours
//! Tet volumes and strain limits are the bulk of the constraints. At build time they
//! are greedily coloured (no two constraints of a colour share a node; see
//! [`viscera_simd::Colouring`]) and stored sorted by colour, and a sweep projects them
//! colour by colour, eight at a time in SIMD lanes ([`Kernels::Simd`]) or one
//! at a time ([`Kernels::Scalar`]) — Gauss–Seidel in colour order, the same
//! numbers either way. Constraints beyond the 64th colour go to an overflow colour
//! projected one at a time.
//!
//! # Solver variants
//! Which of these sweeps runs is the [`Solver`] setting: the coloured
//! Gauss–Seidel sweep above, a Jacobi pass over every constraint of the kind
//! ([`viscera_simd::jacobi`]), or the Gauss–Seidel sweep over the long colours followed
//! by a Jacobi pass over the rest ([`HYBRID_MIN_COLOUR`]). The variants, the kernel
//! choice and the order of a sweep's parts are [`sweep`]'s, in one place for every
//! kind. The [`JacobiPass`] of
//! each coloured set is planned on its first use in a variant and kept until the
//! colouring, the masses or the variant change.

mod attachment;
mod contact;
mod plane;
pub mod spring_constraint;
mod strain_limit;
mod surface_volume;
pub mod sweep;
mod tet_volume;

pub use attachment::{AttachmentId, Attachments};
pub use contact::{Colliders, Contacts, PairKind};
pub use plane::Planes;
pub use spring_constraint::SpringConstraints;
pub use strain_limit::StrainLimits;
pub use surface_volume::SurfaceVolumes;
pub use sweep::{Kernels, Solver, HYBRID_MIN_COLOUR};
pub use tet_volume::{six_volume_and_gradients, TetVolumes};

/// The XPBD multiplier increment `Δλ` of one constraint.
///
/// `c`: constraint value; `lambda`: its multiplier so far this substep; `wgrad2`:
/// `Σ w_k |∇_k C|²`; `alpha_tilde`: `α / Δt²`; `gamma`: `α β / Δt` (0 without damping);
/// `grad_dx`: `∇C · (x − x_prev)` (ignored when `gamma` is 0). Returns 0 when the
/// denominator vanishes (every node of the constraint immovable and `α = 0`).
#[inline]
#[must_use]
pub fn xpbd_delta(
    c: f32,
    lambda: f32,
    wgrad2: f32,
    alpha_tilde: f32,
    gamma: f32,
    grad_dx: f32,
) -> f32 {
    let den = (1.0 + gamma) * wgrad2 + alpha_tilde;
    if den <= f32::MIN_POSITIVE {
        return 0.0;
    }
    (-c - alpha_tilde * lambda - gamma * grad_dx) / den
}

/// The Jacobi pass of one coloured constraint set: its plan (which constraints, their
/// slots, the split masses) for one solver variant, and its scratch.
#[derive(Clone, Debug, Default)]
pub struct JacobiPass {
    /// The variant the plan was made for (`None`: not made, or out of date).
    pub made_for: Option<Solver>,
    /// The plan.
    pub plan: viscera_simd::JacobiPlan,
    /// Scratch of the pass.
    pub scratch: viscera_simd::JacobiScratch,
}

impl JacobiPass {
    /// Mark the plan out of date (the colouring or the masses changed).
    pub fn invalidate(&mut self) {
        self.made_for = None;
    }

    /// Whether the plan is the one for `solver`.
    #[must_use]
    pub fn is_for(&self, solver: Solver) -> bool {
        self.made_for == Some(solver)
    }
}

/// Per-substep constants shared by every projection.
#[derive(Clone, Copy, Debug)]
pub struct SubstepCtx {
    /// Substep length Δt (s).
    pub dt: f32,
    /// `1 / Δt²` (1/s²).
    pub inv_dt2: f32,
}

impl SubstepCtx {
    /// Constants for a substep of length `dt`.
    #[must_use]
    pub fn new(dt: f32) -> Self {
        Self {
            dt,
            inv_dt2: 1.0 / (dt * dt),
        }
    }

    /// The same constants in the form the kernels take.
    #[must_use]
    pub fn constants(&self) -> viscera_simd::SubstepConstants {
        viscera_simd::SubstepConstants {
            dt: self.dt,
            inv_dt2: self.inv_dt2,
        }
    }

    /// `α̃` and `γ` for compliance `alpha` and damping `beta`.
    #[inline]
    #[must_use]
    pub fn alpha_gamma(&self, alpha: f32, beta: f32) -> (f32, f32) {
        (alpha * self.inv_dt2, alpha * beta / self.dt)
    }
}
