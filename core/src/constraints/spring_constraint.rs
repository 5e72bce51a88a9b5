//! Springs solved inside the projection ([`crate::SpringMode::Constraint`]).
//!
//! Each spring `(a, b)` with rest length `l0`, law `f_el` (`k1`, `k2`) and dashpot `b1`
//! becomes, for one substep, the bilateral compliant distance constraint of the law
//! linearised at the spring's extension `e0` at the substep's start:
//!
//! ```text
//! k_t = f_el'(e0)                       (the tangent stiffness, floored, see below)
//! l* = l0 + e0 − f_el(e0) / k_t         (the rest length of the tangent line)
//! C = |x_b − x_a| − l*,   ∇_b C = n,  ∇_a C = −n
//! α = 1 / k_t,            β = b1
//! ```
//!
//! Held at length `l`, the constraint pushes with `C / α = k_t (l − l*) = f_el(e0) +
//! k_t (e − e0)`: the law's own force at `e0` and its first-order change around it,
//! which is the compliance `1 / f_el'(e)` the design names, made exact at `e0` by the
//! shifted rest length. (The tangent alone, with `l0`, would push `f_el'(e0) e0`,
//! three times `k1 e0³` on the cubic branch; a secant `f_el(e0) / e0` is exact at `e0`
//! too but lags the law by a substep and jitters past about √3 times the explicit
//! step, which the tangent line measured here does not.) The compliance and `l*` are
//! remade from the new extension at every substep.
//!
//! The damping is the XPBD constraint damping with `β = b1`: `γ = α β / Δt`, and at
//! convergence `C + α̃ λ + γ ∇C·(x − x_prev) = 0`, so the force `λ / Δt²` along the
//! spring is `−(C / α + β ∇C·(x − x_prev) / Δt)`: the dashpot force is `b1` times the
//! rate of extension. (Units: `α` in m/N and `β` in N·s/m make `α β` a time, as the
//! update in [`crate::constraints`] requires.)
//!
//! A Maxwell branch (`k_m` in series with `η`, state `q`) is folded into the same
//! constraint by backward Euler over the substep: with `r = Δt k_m / η` it pushes
//! `k_m (e − q) / (1 + r)` at the end extension `e`, so the constraint's stiffness is
//! `k = k_t + k_m / (1 + r)`, `α = 1 / k`, and its target is
//! `l* = l0 + e0 − (f_el(e0) + k_m (e0 − q) / (1 + r)) / k`. The state is relaxed to the
//! extension at the start of every substep (`q ← (q + r e0) / (1 + r)`, see
//! [`relax_maxwell`]), which completes the previous substep's backward-Euler update.
//! An explicit branch beside damped spring constraints (the branch was the only
//! explicit force in this mode, and XPBD damping with `γ ≫ 1` leaves it almost no
//! velocity to work against) ran away from rest at one sweep (STABILITY.md, finding
//! 7); implicit, it cannot.
//!
//! Where the tangent vanishes:
//! - cubic law near rest (`f_el' = 3 k1 e0² → 0`): floored at [`STIFFNESS_FLOOR`] times
//!   the law's largest slope, `k2` (the slope at `e*`), or `3 k1 l0²` (the slope at
//!   100 % strain) for a pure cubic with `k2 = 0`;
//! - no elastic law (`k1 = k2 = 0`) but a dashpot: `k_t = STIFFNESS_FLOOR · b1 / Δt`, so
//!   the constraint carries the dashpot and next to nothing else;
//! - neither law nor dashpot: the spring exerts nothing and gets no constraint;
//! - a law or dashpot so weak that `α̃ = α / Δt²` would pass [`MAX_ALPHA_TILDE`]
//!   (a tangent of a subnormal `k2`, say, whose `α̃` overflows `f32` and turns the
//!   update into `∞ / ∞`): the compliance is capped at `MAX_ALPHA_TILDE Δt²`. A spring
//!   that soft moves its nodes by a fraction `w / α̃` of its error, nothing at any
//!   mass the builder accepts, and the cap keeps every term of the update finite.
//!
//! The constraints are stored, per island, in a [`StrainLimits`] with zero bands
//! (coloured once, when the mode is first used) and projected with
//! [`StrainLimits::project_bilateral`], every sweep, before the strain limits.
//!
//! Each Gauss–Seidel sweep over them is symmetric: the colours first to last, then
//! last to first. Linearised about rest, a substep with sweep operator `T` has
//! eigenvalues `s = μ ± √(μ² − μ)` for each eigenvalue `μ` of `T`; a one-sided
//! sweep's complex `μ` near 1 give `|s| > 1`, and a stiff sac of spring constraints
//! grew from rounding noise to 0.05 m/s at one sweep (STABILITY.md, finding 8). A
//! symmetric sweep's `μ` are real in `[0, 1]`, where `|s|² = μ ≤ 1` (docs/model.md,
//! "Why the springs' sweeps are symmetric").

use super::sweep::{Kernels, Solver};
use super::{StrainLimits, SubstepCtx};
use crate::data::Springs;
use glam::Vec3;

/// Fraction of a law's largest slope under which the tangent stiffness of a cubic law
/// is not allowed to fall (see the module docs).
pub const STIFFNESS_FLOOR: f32 = 1e-6;

/// The largest `α̃ = α / Δt²` (1/kg) a spring constraint is given (see the module
/// docs): a spring softer than `1 / (MAX_ALPHA_TILDE Δt²)` N/m is held at that.
pub const MAX_ALPHA_TILDE: f32 = 1e20;

/// The floor of the tangent stiffness for a spring (N/m): [`STIFFNESS_FLOOR`] times the
/// largest slope of its law (`k2`, or `3 k1 l0²` for a pure cubic); 0 for a linear law
/// or none.
#[must_use]
pub fn stiffness_floor(k1: f32, k2: f32, l0: f32) -> f32 {
    if k1 <= 0.0 {
        0.0
    } else if k2 > 0.0 {
        STIFFNESS_FLOOR * k2
    } else {
        STIFFNESS_FLOOR * 3.0 * k1 * l0 * l0
    }
}

/// The stiffness (N/m) a Maxwell branch `k_m`, `η` adds to its spring's constraint
/// over a substep `dt`: `k_m / (1 + Δt k_m / η)`, its backward-Euler response; 0 with
/// no branch or with `η = 0` (the branch then relaxes at once and carries nothing).
#[must_use]
pub fn maxwell_stiffness(km: f32, eta: f32, dt: f32) -> f32 {
    if km > 0.0 && eta > 0.0 {
        let r = dt * km / eta;
        if r.is_finite() {
            return km / (1.0 + r);
        }
    }
    0.0
}

/// Relax every Maxwell state of `springs` to the extensions at positions `x` (local
/// to the springs' island) over a substep `dt`: `q ← (q + r e) / (1 + r)`,
/// `r = Δt k_m / η` (`q = e` for `η = 0`), the update the explicit branch makes
/// ([`viscera_simd::maxwell_forces`]) without its force. In constraint mode this runs
/// at each substep's start, so it finishes the backward-Euler step of the substep
/// before, whose last positions these are.
pub fn relax_maxwell(springs: &mut Springs, x: &[Vec3], dt: f32) {
    for s in 0..springs.len() {
        let km = springs.maxwell_stiffness[s];
        if km <= 0.0 {
            continue;
        }
        let (i, j) = (springs.a[s] as usize, springs.b[s] as usize);
        let l = (x[j] - x[i]).length();
        if l <= f32::MIN_POSITIVE {
            continue;
        }
        let e = l - springs.rest_lengths[s];
        let eta = springs.maxwell_viscosity[s];
        let r = if eta > 0.0 {
            dt * km / eta
        } else {
            f32::INFINITY
        };
        let q = &mut springs.maxwell_state[s];
        *q = if r.is_finite() {
            (*q + r * e) / (1.0 + r)
        } else {
            e
        };
    }
}

/// The spring constraints of one island (see the module docs).
#[derive(Clone, Debug, Default)]
pub struct SpringConstraints {
    /// One bilateral distance constraint per spring that has a law or a dashpot: zero
    /// bands, the spring's rest length, compliance `1 / k_s` remade every substep,
    /// damping `b1`. Coloured, so the order is not the springs' order.
    pub limits: StrainLimits,
    /// The spring each constraint stands for (index into the island's springs).
    pub spring: Vec<u32>,
    /// `k1` of each constraint's spring (N/m³).
    pub k1: Vec<f32>,
    /// `k2` of each constraint's spring (N/m).
    pub k2: Vec<f32>,
    /// Floor of the tangent stiffness (N/m, see [`stiffness_floor`]).
    pub floor: Vec<f32>,
    /// The springs' own rest lengths `l0` (m; the projected target `l*` is remade
    /// from them every substep).
    pub l0: Vec<f32>,
    /// Maxwell stiffness `k_m` of each constraint's spring (N/m; 0: no branch).
    pub km: Vec<f32>,
    /// Maxwell viscosity `η` of each constraint's spring (N·s/m).
    pub eta: Vec<f32>,
    /// Whether the set was made for the island's current springs.
    pub built: bool,
}

impl SpringConstraints {
    /// Number of constraints.
    #[must_use]
    pub fn len(&self) -> usize {
        self.limits.len()
    }

    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.limits.is_empty()
    }

    /// Forget the set (it is made again on the next step in constraint mode).
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// Make the set from `springs` (node indices `< n`, inverse masses `w`): one
    /// constraint per spring with a law or a dashpot, coloured like the strain limits.
    pub fn build(&mut self, springs: &Springs, n: usize, w: &[f32]) {
        let keep: Vec<u32> = (0..springs.len())
            .filter(|&s| {
                springs.k1[s] > 0.0
                    || springs.k2[s] > 0.0
                    || springs.b1[s] > 0.0
                    || springs.maxwell_stiffness[s] > 0.0
            })
            .map(|s| s as u32)
            .collect();
        let pairs: Vec<[u32; 2]> = keep
            .iter()
            .map(|&s| [springs.a[s as usize], springs.b[s as usize]])
            .collect();
        let c = viscera_simd::Colouring::greedy(
            n,
            keep.len(),
            |e| &pairs[e][..],
            super::tet_volume::MAX_COLOURS,
        );
        *self = Self::default();
        for &k in &c.order {
            let s = keep[k as usize] as usize;
            let (k1, k2, l0) = (springs.k1[s], springs.k2[s], springs.rest_lengths[s]);
            self.limits
                .push(springs.a[s], springs.b[s], l0, 0.0, 0.0, 0.0, springs.b1[s]);
            self.spring.push(s as u32);
            self.k1.push(k1);
            self.k2.push(k2);
            self.floor.push(stiffness_floor(k1, k2, l0));
            self.l0.push(l0);
            self.km.push(springs.maxwell_stiffness[s]);
            self.eta.push(springs.maxwell_viscosity[s]);
        }
        let sl = &mut self.limits;
        sl.colours = c.colours;
        sl.serial_from = c.serial_from;
        sl.max_length = sl.rest_lengths.iter().copied().fold(0.0, f32::max);
        sl.copy_masses(w);
        self.built = true;
    }

    /// Set every compliance and target length from the extension at positions `x`
    /// (the substep's start) and the springs' Maxwell states `q` (already relaxed to
    /// `x` by [`relax_maxwell`]): `k = k_t(e0) + k_m / (1 + r)`, `α = 1 / k`,
    /// `l* = l0 + e0 − (f_el(e0) + k_m (e0 − q) / (1 + r)) / k`, `r = Δt k_m / η`, for a
    /// substep of length `dt` (s). The same numbers for any thread count: each
    /// constraint is computed on its own.
    pub fn update_compliances(&mut self, x: &[Vec3], q: &[f32], dt: f32) {
        let sl = &mut self.limits;
        let (a, b, beta) = (&sl.a, &sl.b, &sl.dampings);
        let (k1, k2, floor, l0) = (&self.k1, &self.k2, &self.floor, &self.l0);
        let (km, eta, spring) = (&self.km, &self.eta, &self.spring);
        // The softest tangent kept (N/m): α̃ stays at or under MAX_ALPHA_TILDE.
        let k_min = 1.0 / (MAX_ALPHA_TILDE * dt * dt);
        let one = |s: usize| -> (f32, f32) {
            let e = (x[b[s] as usize] - x[a[s] as usize]).length() - l0[s];
            let k = viscera_simd::elastic_slope(e, k1[s], k2[s]).max(floor[s]);
            // The Maxwell branch by backward Euler over the substep: stiffness
            // k_m / (1 + r) about the branch's state (0 with no branch, or η = 0).
            let k_mx = maxwell_stiffness(km[s], eta[s], dt);
            if k <= 0.0 && k_mx <= 0.0 {
                // No elastic law: the constraint carries only the dashpot.
                let k = (STIFFNESS_FLOOR * beta[s] / dt).max(k_min);
                return (1.0 / k, l0[s]);
            }
            let mut f = if k > 0.0 {
                viscera_simd::elastic_force(e, k1[s], k2[s])
            } else {
                0.0
            };
            let mut k = k.max(0.0);
            if k_mx > 0.0 {
                f += k_mx * (e - q[spring[s] as usize]);
                k += k_mx;
            }
            let k = k.max(k_min);
            let target = l0[s] + e - f / k;
            (1.0 / k, target)
        };
        let block = viscera_simd::kernels::PARALLEL_BLOCK;
        let (comp, rest) = (&mut sl.compliances, &mut sl.rest_lengths);
        if comp.len() >= viscera_simd::kernels::PARALLEL_ARRAY {
            use rayon::prelude::*;
            comp.par_chunks_mut(block)
                .zip(rest.par_chunks_mut(block))
                .enumerate()
                .for_each(|(c, (out, tgt))| {
                    for (q, (o, t)) in out.iter_mut().zip(tgt.iter_mut()).enumerate() {
                        (*o, *t) = one(c * block + q);
                    }
                });
        } else {
            for (s, (o, t)) in comp.iter_mut().zip(rest.iter_mut()).enumerate() {
                (*o, *t) = one(s);
            }
        }
    }

    /// One sweep over the constraints as `solver` says (see
    /// [`StrainLimits::project_bilateral`]): for Gauss–Seidel and the hybrid, a
    /// symmetric one, the colours first to last and then last to first (the module
    /// docs say why); for Jacobi, which has no order, one pass.
    #[allow(clippy::too_many_arguments)]
    pub fn project(
        &mut self,
        x: &mut [Vec3],
        x_prev: &[Vec3],
        w: &[f32],
        ctx: &SubstepCtx,
        imp: &mut [Vec3],
        kernels: Kernels,
        solver: Solver,
    ) {
        self.limits
            .project_bilateral(x, x_prev, w, ctx, imp, kernels, solver, false);
        if solver != Solver::Jacobi {
            self.limits
                .project_bilateral(x, x_prev, w, ctx, imp, kernels, solver, true);
        }
    }
}
