//! The explicit springs' stability bound, as the step is written, and the substep
//! count adaptive substepping derives from it (docs/model.md, "The explicit bound").
//!
//! # One mass
//! One substep of length `Δt` on a mass `m` at extension `x` of a spring of stiffness
//! `k` (its other end fixed), with node damping `b0`, a dashpot `b` solved implicitly
//! or explicitly, runs in this order: the spring and explicit dashpot force at the
//! starting state; the implicit dashpot by backward Euler on the starting velocity,
//! `v ← v / (1 + Δt b/m)`; the node damping, also by backward Euler,
//! `v ← v / (1 + Δt b0/m)`; then the kick and the drift. Together
//!
//! ```text
//! v' = p v − Δt (k/m) x,      x' = x + Δt v',
//! p  = q0 q_d − Δt b_e/m,     q0 = 1 / (1 + Δt b0/m),   q_d = 1 / (1 + Δt b_i/m)
//! ```
//!
//! with `b_i` the implicit and `b_e` the explicit dashpot (one of them is zero). In
//! the variables `(x, Δt v)` the substep is the matrix `[[1 − θ², p], [−θ², p]]`,
//! `θ² = Δt² k/m`: trace `1 − θ² + p`, determinant `p`. Both roots of
//! `z² − (1 − θ² + p) z + p` lie inside the unit circle (Jury's conditions) exactly
//! when
//!
//! ```text
//! |p| < 1   and   θ² < 2 (1 + p).
//! ```
//!
//! Undamped (`p = 1`) this is the familiar `θ² < 4`. Damping that acts before the kick
//! *narrows* it: as `Δt b/m` grows, `p → 0` and the bound falls to `θ² < 2`; an
//! explicit dashpot pushes `p` below zero and the bound further down, and past
//! `Δt b_e/m = 1 + q0 q_d` the dashpot diverges on its own.
//!
//! # A mesh
//! Over a mesh the node rows of the mass-weighted matrices are bounded by
//! Gershgorin's theorem with the weights `w_i + √(w_i w_j)` (`w` the inverse masses),
//! node by node:
//!
//! - `h_i = Δt² Σ_j (w_i + √(w_i w_j)) max(k_ij + k_m,ij, |f_ij| / l_ij)`: each
//!   spring's 3 × 3 block is `k n nᵀ + (f/l)(I − n nᵀ)` (its tangent stiffness along
//!   the spring, its tension across it), of norm `max(k, |f|/l)`; `k_ij` is the
//!   law's slope at the current extension (`3 k1 e²` in the cubic range, `k2` past it)
//!   and `k_m` the Maxwell branch's stiffness;
//! - `p_i = q0_i q_d,i − c_e,i` with `q0_i = 1 / (1 + Δt w_i b0_i)`,
//!   `q_d,i = 1 / (1 + Δt Σ_j (w_i + √(w_i w_j)) b_ij)` over the dashpots solved
//!   implicitly at this substep length and `c_e,i = Δt Σ_j (w_i + √(w_i w_j)) b_ij`
//!   over the explicit ones.
//!
//! A substep is inside the bound when every movable node has `h_i < 2 (1 + p_i)` and
//! `p_i > −1`. The largest damping row and the largest stiffness row are taken at the
//! same node, which is exact for one mass and for modes where the dashpots are
//! proportional to the stiffness (as the presets make them); across a mesh whose
//! stiff and damped parts lie at different nodes it is the usual local estimate, and
//! fault containment ([`super::guard`]) catches what it misses. The transverse part
//! (`|f|/l`) is damped only by `b0`; taking it with `p_i` errs on the safe side.
//!
//! # The substep count
//! `h` falls as `Δt²`, `q0` and `q_d` rise and `c_e` falls as `Δt` shrinks, so the
//! condition holds from some substep count on. [`substeps_needed`] checks the
//! frame's own count first (one pass over the springs, the common case) and
//! otherwise doubles it until the condition holds, then bisects between the last
//! count that failed and the first that held: the result is the fewest substeps
//! inside the bound, at most the settings' `max_substeps`. At each count the
//! dashpots are split between explicit and implicit as the step would split them at
//! that substep length ([`super::Dashpot`]).

use super::dashpot::AUTO_LIMIT;
use super::system::System;
use super::{Dashpot, Island, SolverSettings};
use glam::Vec3;

/// Per-node row sums that do not depend on the substep length (reused scratch).
#[derive(Clone, Debug, Default)]
pub struct BoundRows {
    /// `Σ_j (w_i + √(w_i w_j)) max(k + k_m, |f| / l)` (1/s²).
    pub stiffness: Vec<f32>,
    /// `Σ_j (w_i + √(w_i w_j)) b1_ij` (1/s), also the `Auto` split's row.
    pub dashpot: Vec<f32>,
    /// `w_i b0_i` (1/s).
    pub node_damping: Vec<f32>,
    /// Per-substep scratch: implicit and explicit dashpot rows.
    implicit: Vec<f32>,
    explicit: Vec<f32>,
}

/// Where one substep length stands against the bound: the largest `h_i / (2 (1 + p_i))`
/// over the movable nodes (inside the bound below 1; infinite where `p_i ≤ −1`), and
/// the largest explicit-dashpot ratio `c_e,i / (1 + q0_i q_d,i)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BoundRatio {
    /// Spring stiffness against its damped bound.
    pub elastic: f32,
    /// Explicit dashpots against their own bound.
    pub dashpot: f32,
}

impl BoundRatio {
    /// Whether the substep is inside the bound.
    #[must_use]
    pub fn inside(&self) -> bool {
        self.elastic < 1.0 && self.dashpot < 1.0
    }
}

/// Which stiffness each spring counts with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slope {
    /// The law's slope at the current extension, and the tension across the spring.
    Current,
    /// The law's largest slope, `k2` (where the scene stands once its springs reach
    /// their linear range), and the tension across the spring.
    Worst,
    /// No spring stiffness (constraint mode: only Maxwell branches stay explicit).
    MaxwellOnly,
    /// Nothing of the springs (block descent: the law, dashpots and Maxwell branches
    /// are all implicit).
    Implicit,
}

impl BoundRows {
    /// Fill the rows for `isl` at positions `x` (the island's own slice), inverse
    /// masses `w` and node dampings `b0` (the island's slices).
    pub fn fill(&mut self, isl: &Island, x: &[Vec3], w: &[f32], b0: &[f32], slope: Slope) {
        let sp = &isl.springs;
        let n = w.len();
        for v in [
            &mut self.stiffness,
            &mut self.dashpot,
            &mut self.node_damping,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        for (d, (&wi, &b)) in self.node_damping.iter_mut().zip(w.iter().zip(b0)) {
            *d = wi * b;
        }
        let dashpots = !matches!(slope, Slope::MaxwellOnly | Slope::Implicit);
        let maxwell = if slope == Slope::Implicit { 0.0 } else { 1.0 };
        for s in 0..sp.len() {
            let (i, j) = (sp.a[s] as usize, sp.b[s] as usize);
            let l = (x[j] - x[i]).length();
            let e = l - sp.rest_lengths[s];
            let (k1, k2) = (sp.k1[s], sp.k2[s]);
            let axial = match slope {
                Slope::Current => viscera_simd::elastic_slope(e, k1, k2),
                Slope::Worst => {
                    if k1 > 0.0 && k2 <= 0.0 {
                        viscera_simd::elastic_slope(e, k1, k2)
                    } else {
                        k2
                    }
                }
                Slope::MaxwellOnly | Slope::Implicit => 0.0,
            } + maxwell * sp.maxwell_stiffness[s];
            let across = if dashpots && l > 0.0 {
                viscera_simd::elastic_force(e, k1, k2).abs() / l
            } else {
                0.0
            };
            let k = axial.max(across);
            let m = (w[i] * w[j]).sqrt();
            self.stiffness[i] += (w[i] + m) * k;
            self.stiffness[j] += (w[j] + m) * k;
            if dashpots {
                self.dashpot[i] += (w[i] + m) * sp.b1[s];
                self.dashpot[j] += (w[j] + m) * sp.b1[s];
            }
        }
    }

    /// The ratio at substep length `dt` with the dashpots split by `mode` as the step
    /// splits them (see [`super::dashpot::DashpotSplit`]).
    pub fn ratio(&mut self, isl: &Island, w: &[f32], dt: f32, mode: Dashpot) -> BoundRatio {
        let sp = &isl.springs;
        let n = w.len();
        self.implicit.clear();
        self.implicit.resize(n, 0.0);
        self.explicit.clear();
        self.explicit.resize(n, 0.0);
        let any_dashpot = self.dashpot.iter().any(|&b| b > 0.0);
        if any_dashpot {
            let stiff = |q: usize| dt * self.dashpot[q] / 2.0 > AUTO_LIMIT;
            for s in 0..sp.len() {
                let (i, j, b1) = (sp.a[s] as usize, sp.b[s] as usize, sp.b1[s]);
                if b1 <= 0.0 {
                    continue;
                }
                let implicit = match mode {
                    Dashpot::Explicit => false,
                    Dashpot::Implicit => true,
                    Dashpot::Auto => stiff(i) || stiff(j),
                };
                let m = (w[i] * w[j]).sqrt();
                let rows = if implicit {
                    &mut self.implicit
                } else {
                    &mut self.explicit
                };
                rows[i] += (w[i] + m) * b1;
                rows[j] += (w[j] + m) * b1;
            }
        }
        let mut r = BoundRatio::default();
        for (i, &wi) in w.iter().enumerate() {
            if wi <= 0.0 {
                continue;
            }
            let (dt, h) = (f64::from(dt), f64::from(self.stiffness[i]));
            let q0 = 1.0 / (1.0 + dt * f64::from(self.node_damping[i]));
            let qd = 1.0 / (1.0 + dt * f64::from(self.implicit[i]));
            let ce = dt * f64::from(self.explicit[i]);
            let p = q0 * qd - ce;
            let dash = ce / (1.0 + q0 * qd);
            let elastic = if p <= -1.0 {
                f64::INFINITY
            } else {
                dt * dt * h / (2.0 * (1.0 + p))
            };
            r.elastic = r.elastic.max(elastic as f32);
            r.dashpot = r.dashpot.max(dash as f32);
        }
        r
    }
}

/// The fewest substeps per frame of `frame_dt`, from `substeps` up to `max_substeps`,
/// at which every island in `islands` (with positions `x`, inverse masses `w` and node
/// dampings `b0`, whole-world arrays) is inside the bound at the current state (see
/// the module docs). Asleep islands and islands without springs do not count.
#[allow(clippy::too_many_arguments)]
pub fn substeps_needed(
    islands: &[Island],
    x: &[Vec3],
    w: &[f32],
    b0: &[f32],
    frame_dt: f32,
    substeps: u32,
    max_substeps: u32,
    mode: Dashpot,
    rows: &mut BoundRows,
) -> u32 {
    let base = substeps.max(1);
    let mut needed = base;
    for isl in islands {
        if isl.asleep || isl.springs.is_empty() {
            continue;
        }
        let r = isl.nodes();
        let (x, w, b0) = (&x[r.clone()], &w[r.clone()], &b0[r]);
        rows.fill(isl, x, w, b0, Slope::Current);
        let ok =
            |n: u32, rows: &mut BoundRows| rows.ratio(isl, w, frame_dt / n as f32, mode).inside();
        // Counts below `needed` are already ruled out by an earlier island.
        let lo0 = needed;
        if ok(lo0, rows) {
            continue;
        }
        // Double until inside (or at the cap), then bisect: `lo` fails, `hi` holds.
        let (mut lo, mut hi) = (lo0, lo0);
        loop {
            if hi >= max_substeps {
                hi = max_substeps;
                break;
            }
            hi = hi.saturating_mul(2).min(max_substeps);
            if ok(hi, rows) {
                break;
            }
            lo = hi;
        }
        if lo == hi {
            // The cap itself fails: take the cap.
            needed = hi;
            continue;
        }
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if ok(mid, rows) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        needed = hi;
    }
    needed
}

/// Where the explicit spring pass stands against its stability bound (ratios; above 1
/// means past the bound, where the spring pass alone would diverge and the constraints
/// have to hold the body). The bound is the one of the module docs: per node,
/// `h_i < 2 (1 + p_i)` with `h_i` the Gershgorin row of `Δt² W^½ K W^½` and `p_i`
/// what the node damping and the dashpots leave of the velocity before the kick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stability {
    /// `max_i h_i / (2 (1 + p_i))` with each spring at its slope at the current state
    /// (plus `k_m`) and its tension across it.
    pub elastic: f32,
    /// The same with every spring at the largest slope of its law (`k2 + k_m`): where
    /// the scene stands once its springs reach their linear range.
    pub elastic_worst: f32,
    /// `max_i c_e,i / (1 + q0_i q_d,i)`: the dashpots that stay explicit in the
    /// current mode (all in `Explicit`, none in `Implicit`, those at nodes inside
    /// [`AUTO_LIMIT`] in `Auto`) against their own bound.
    pub dashpot: f32,
}

impl Stability {
    /// Warnings for ratios above 1.
    #[must_use]
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.elastic_worst > 1.0 {
            w.push(format!(
                "springs in their linear range would be {:.2}x past the explicit stability bound (dt^2 lambda_max(M^-1 K) < 2 (1 + p), p what the damping leaves of the velocity; {:.2}x at the current state): adaptive substepping will split such frames (settings.max_substeps), or raise substeps",
                self.elastic_worst, self.elastic
            ));
        }
        if self.dashpot > 1.0 {
            w.push(format!(
                "explicit spring dashpots are {:.2}x past their stability bound (dt max_i sum b1 (wi + sqrt(wi wj)) < 1 + q): raise substeps or use dashpot = \"auto\"",
                self.dashpot
            ));
        }
        w
    }
}

impl System {
    /// The substeps the coming frame takes under `settings`: `settings.substeps`, or,
    /// with adaptive substepping on (`max_substeps > substeps`) and an integrator
    /// whose springs are explicit, the fewest from there up to `max_substeps` at which
    /// the springs stay inside the bound at the current state ([`substeps_needed`]).
    pub fn substeps_needed(&mut self, settings: &SolverSettings) -> u32 {
        let st = settings;
        let (_, _, adaptive) = super::integrator::explicit_slopes(st.spring_mode);
        if !(st.max_substeps > st.substeps && self.plan.springs && adaptive) {
            return st.substeps;
        }
        let n = &self.nodes;
        substeps_needed(
            &self.islands,
            &n.positions,
            &n.inv_masses,
            &n.damping,
            st.frame_dt,
            st.substeps,
            st.max_substeps,
            st.dashpot,
            &mut self.bound_rows,
        )
    }

    /// Where the spring pass stands against its explicit stability bound under
    /// `settings` at the current state, with damping as the step applies it (in
    /// [`super::SpringMode::Constraint`] only the Maxwell branches are explicit
    /// forces, so only they count). The rows are the same [`BoundRows::fill`] that
    /// adaptive substepping uses.
    #[must_use]
    pub fn stability(&self, settings: &SolverSettings) -> Stability {
        let dt = settings.substep_dt();
        let mode = settings.dashpot;
        let (now, worst, _) = super::integrator::explicit_slopes(settings.spring_mode);
        let mut s = Stability::default();
        let mut rows = BoundRows::default();
        let n = &self.nodes;
        for isl in &self.islands {
            if isl.springs.is_empty() {
                continue;
            }
            let r = isl.nodes();
            let (x, w, b0) = (
                &n.positions[r.clone()],
                &n.inv_masses[r.clone()],
                &n.damping[r],
            );
            rows.fill(isl, x, w, b0, now);
            let a = rows.ratio(isl, w, dt, mode);
            rows.fill(isl, x, w, b0, worst);
            let b = rows.ratio(isl, w, dt, mode);
            s.elastic = s.elastic.max(a.elastic);
            s.dashpot = s.dashpot.max(a.dashpot);
            s.elastic_worst = s.elastic_worst.max(b.elastic);
        }
        s
    }
}
