//! The implicit dashpot solve (the default [`Dashpot::Implicit`](super::Dashpot) mode).
//!
//! The spring dashpots `b1` are integrated by backward Euler over the substep, from
//! the substep's starting velocities `vⁿ`:
//!
//! ```text
//! (M + D) u = M vⁿ,   (D u)_a = −c ((u_b − u_a)·n) n,  (D u)_b = −(D u)_a
//! ```
//!
//! for every implicit dashpot `(a, b)` with unit direction `n` (fixed for the solve)
//! and weight `c = Δt b1`, restricted to the dynamic nodes; pinned and kinematic nodes
//! keep their velocities, which enter the right-hand side. `M + D` is symmetric
//! positive definite, so the system is solved by conjugate gradients, preconditioned
//! by the inverse of each node's 3×3 diagonal block `m I + Σ c n nᵀ`, to a relative
//! residual of [`TOLERANCE`] or [`MAX_ITERATIONS`]
//! iterations. Unlike the explicit dashpot this is stable for any `b1` and Δt, and
//! unlike a single relaxation sweep its damping does not saturate: a larger `b1` keeps
//! slowing the flow, as the Kelvin–Voigt law says. Because it acts on the starting
//! velocities, it vanishes at rest and never shifts an equilibrium. All buffers are
//! preallocated; the solve allocates nothing.

// The solve walks five parallel arrays with one index; zipping them all would hide
// the algebra, so index loops are kept here on purpose.
#![allow(clippy::needless_range_loop)]

use viscera_simd::kernels::SECOND_NODE;
use viscera_simd::{NodeAdjacency, SpringParams};

/// In the [`Dashpot::Auto`](super::Dashpot) mode, a node whose explicit dashpot
/// ratio `Δt Σ b1 (w_i + √(w_i w_j)) / 2` exceeds this has its springs' dashpots
/// solved implicitly; the others stay explicit, well inside their stability bound.
pub const AUTO_LIMIT: f32 = 0.5;

/// Which springs' dashpots are explicit and which go to the implicit solve.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DashpotSplit {
    /// The mode and substep length it was made for.
    pub made_for: Option<(super::Dashpot, f32)>,
    /// `b1` of each spring for the explicit force (0 where the dashpot is implicit).
    pub b1_explicit: Vec<f32>,
    /// First node of each implicit dashpot.
    pub a: Vec<u32>,
    /// Second node of each implicit dashpot.
    pub b: Vec<u32>,
    /// `b1` of each implicit dashpot (N·s/m).
    pub b1: Vec<f32>,
    /// Each node's implicit dashpots.
    pub adjacency: NodeAdjacency,
}

impl DashpotSplit {
    /// Split the springs' dashpots for `mode` at substep length `dt`.
    pub fn make(&mut self, springs: &SpringParams<'_>, w: &[f32], dt: f32, mode: super::Dashpot) {
        use super::Dashpot;
        let n = springs.a.len();
        self.made_for = Some((mode, dt));
        self.b1_explicit.clear();
        self.a.clear();
        self.b.clear();
        self.b1.clear();
        let mut stiff = vec![false; w.len()];
        if mode == Dashpot::Auto {
            let mut row = vec![0.0_f32; w.len()];
            for s in 0..n {
                let (i, j) = (springs.a[s] as usize, springs.b[s] as usize);
                let off = (w[i] * w[j]).sqrt();
                row[i] += (w[i] + off) * springs.b1[s];
                row[j] += (w[j] + off) * springs.b1[s];
            }
            for (st, r) in stiff.iter_mut().zip(&row) {
                *st = dt * r / 2.0 > AUTO_LIMIT;
            }
        }
        for s in 0..n {
            let (i, j, b1) = (springs.a[s], springs.b[s], springs.b1[s]);
            let implicit = b1 > 0.0
                && match mode {
                    Dashpot::Explicit => false,
                    Dashpot::Implicit => true,
                    Dashpot::Auto => stiff[i as usize] || stiff[j as usize],
                };
            if implicit {
                self.b1_explicit.push(0.0);
                self.a.push(i);
                self.b.push(j);
                self.b1.push(b1);
            } else {
                self.b1_explicit.push(b1);
            }
        }
        self.adjacency = NodeAdjacency::build(w.len(), &self.a, &self.b);
    }

    /// The implicit dashpots as kernel parameters (only `a`, `b` and `b1` are set).
    #[must_use]
    pub fn implicit_params(&self) -> SpringParams<'_> {
        SpringParams {
            a: &self.a,
            b: &self.b,
            rest: &[],
            k1: &[],
            k2: &[],
            b1: &self.b1,
        }
    }
}

/// Relative residual at which the solve stops.
pub const TOLERANCE: f32 = 1e-4;
/// Most conjugate-gradient iterations per substep.
pub const MAX_ITERATIONS: usize = 200;

/// Scratch of the dashpot solve, one packed `x, y, z` entry per node unless noted.
#[derive(Clone, Debug, Default)]
pub struct DashpotScratch {
    r: Vec<f32>,
    z: Vec<f32>,
    p: Vec<f32>,
    ap: Vec<f32>,
    /// Inverse 3×3 diagonal blocks, six values (xx, yy, zz, xy, xz, yz) per node.
    inv_block: Vec<f32>,
    dirs: Vec<f32>,
    coef: Vec<f32>,
    per_spring: Vec<f32>,
    /// Iterations used by the last solve.
    pub last_iterations: usize,
}

impl DashpotScratch {
    /// Size the buffers for `n` nodes and `springs` springs.
    pub fn resize(&mut self, n: usize, springs: usize) {
        for v in [&mut self.r, &mut self.z, &mut self.p, &mut self.ap] {
            v.resize(3 * n, 0.0);
        }
        self.inv_block.resize(6 * n, 0.0);
        self.dirs.resize(3 * springs, 0.0);
        self.coef.resize(springs, 0.0);
        self.per_spring.resize(3 * springs, 0.0);
    }
}

/// `D u` per spring (the first node's share) with the chosen kernels.
fn per_spring(
    k: crate::Kernels,
    sp: &SpringParams<'_>,
    dirs: &[f32],
    coef: &[f32],
    u: &[f32],
    out: &mut [f32],
) {
    match k {
        crate::Kernels::Scalar => viscera_simd::dashpot_per_spring(sp.a, sp.b, dirs, coef, u, out),
        crate::Kernels::Simd => viscera_simd::dashpot_per_spring_x8(sp.a, sp.b, dirs, coef, u, out),
    }
}

/// Sum of node `i`'s per-spring shares.
#[inline]
fn node_sum(adj: &NodeAdjacency, per: &[f32], i: usize) -> [f32; 3] {
    let (lo, hi) = (adj.offsets[i] as usize, adj.offsets[i + 1] as usize);
    viscera_simd::kernels::sum_shares(&adj.entries[lo..hi], per, [0.0; 3])
}

/// `z = B⁻¹ r` for a node's inverse block `b` (xx, yy, zz, xy, xz, yz).
#[inline]
fn block_apply(b: &[f32], r: &[f32]) -> [f32; 3] {
    [
        b[0] * r[0] + b[3] * r[1] + b[4] * r[2],
        b[3] * r[0] + b[1] * r[1] + b[5] * r[2],
        b[4] * r[0] + b[5] * r[1] + b[2] * r[2],
    ]
}

/// Solve the dashpot step in place on the packed velocities `v`.
///
/// `adj` is the node adjacency of the springs in `springs`. Conjugate gradients on
/// `(M + D) u = M vⁿ` over the dynamic nodes, preconditioned by the inverse of each
/// node's 3×3 diagonal block `m I + Σ c n nᵀ` (block Jacobi), started from `u = vⁿ`,
/// stopped when the residual falls below [`TOLERANCE`] times the larger of `|M vⁿ|`
/// and the starting residual. The spring parts of the operator run in the chosen
/// kernels; the node loops are shared, so both kernels give the same bits.
#[allow(clippy::too_many_arguments)]
pub fn solve(
    x: &[f32],
    v: &mut [f32],
    masses: &[f32],
    w: &[f32],
    springs: &SpringParams<'_>,
    adj: &NodeAdjacency,
    dt: f32,
    kernels: crate::Kernels,
    s: &mut DashpotScratch,
) {
    let n = w.len();
    match kernels {
        crate::Kernels::Scalar => {
            viscera_simd::dashpot_setup_lanes(x, springs, dt, &mut s.dirs, &mut s.coef)
        }
        crate::Kernels::Simd => {
            viscera_simd::dashpot_setup_x8(x, springs, dt, &mut s.dirs, &mut s.coef)
        }
    }
    let m_springs = springs.a.len();
    // Inverse diagonal blocks (0 on fixed nodes, which keeps r, z and p 0 there).
    for i in 0..n {
        let b = &mut s.inv_block[6 * i..6 * i + 6];
        if w[i] <= 0.0 {
            b.fill(0.0);
            continue;
        }
        let m = masses[i];
        let (mut xx, mut yy, mut zz, mut xy, mut xz, mut yz) = (m, m, m, 0.0, 0.0, 0.0);
        let (lo, hi) = (adj.offsets[i] as usize, adj.offsets[i + 1] as usize);
        for &e in &adj.entries[lo..hi] {
            let sp = (e & !SECOND_NODE) as usize;
            let c = s.coef[sp];
            let d = [
                s.dirs[sp],
                s.dirs[m_springs + sp],
                s.dirs[2 * m_springs + sp],
            ];
            xx += c * d[0] * d[0];
            yy += c * d[1] * d[1];
            zz += c * d[2] * d[2];
            xy += c * d[0] * d[1];
            xz += c * d[0] * d[2];
            yz += c * d[1] * d[2];
        }
        // Symmetric positive definite: invert by cofactors.
        let c00 = yy * zz - yz * yz;
        let c01 = xz * yz - xy * zz;
        let c02 = xy * yz - xz * yy;
        let det = xx * c00 + xy * c01 + xz * c02;
        let inv = 1.0 / det;
        b[0] = c00 * inv;
        b[1] = (xx * zz - xz * xz) * inv;
        b[2] = (xx * yy - xy * xy) * inv;
        b[3] = c01 * inv;
        b[4] = c02 * inv;
        b[5] = (xy * xz - xx * yz) * inv;
    }
    // u₀ = vⁿ; r₀ = M vⁿ − (M + D) u₀ − D v_fixed = −(D vⁿ) on dynamic rows.
    per_spring(kernels, springs, &s.dirs, &s.coef, v, &mut s.per_spring);
    let (mut mv2, mut rr, mut rz) = (0.0_f64, 0.0_f64, 0.0_f64);
    for i in 0..n {
        let k = 3 * i;
        if w[i] <= 0.0 {
            s.r[k..k + 3].fill(0.0);
            s.z[k..k + 3].fill(0.0);
            s.p[k..k + 3].fill(0.0);
            continue;
        }
        let d = node_sum(adj, &s.per_spring, i);
        let r = [-d[0], -d[1], -d[2]];
        let z = block_apply(&s.inv_block[6 * i..6 * i + 6], &r);
        s.r[k..k + 3].copy_from_slice(&r);
        s.z[k..k + 3].copy_from_slice(&z);
        s.p[k..k + 3].copy_from_slice(&z);
        let m = masses[i];
        let mv = [m * v[k], m * v[k + 1], m * v[k + 2]];
        mv2 += f64::from(mv[0] * mv[0] + mv[1] * mv[1] + mv[2] * mv[2]);
        rr += f64::from(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
        rz += f64::from(r[0] * z[0] + r[1] * z[1] + r[2] * z[2]);
    }
    let scale2 = mv2.max(rr).max(f64::MIN_POSITIVE);
    let tol2 = f64::from(TOLERANCE) * f64::from(TOLERANCE) * scale2;
    let mut it = 0;
    while it < MAX_ITERATIONS && rr > tol2 {
        per_spring(kernels, springs, &s.dirs, &s.coef, &s.p, &mut s.per_spring);
        let mut pap = 0.0_f64;
        for i in 0..n {
            let k = 3 * i;
            if w[i] <= 0.0 {
                s.ap[k..k + 3].fill(0.0);
                continue;
            }
            let d = node_sum(adj, &s.per_spring, i);
            let m = masses[i];
            let p = &s.p[k..k + 3];
            let ap = [m * p[0] + d[0], m * p[1] + d[1], m * p[2] + d[2]];
            pap += f64::from(p[0] * ap[0] + p[1] * ap[1] + p[2] * ap[2]);
            s.ap[k..k + 3].copy_from_slice(&ap);
        }
        if pap <= 0.0 {
            break;
        }
        let alpha = (rz / pap) as f32;
        let (mut rz_new, mut rr_new) = (0.0_f64, 0.0_f64);
        for i in 0..n {
            let k = 3 * i;
            let mut r = [0.0f32; 3];
            for c in 0..3 {
                v[k + c] += alpha * s.p[k + c];
                r[c] = s.r[k + c] - alpha * s.ap[k + c];
            }
            let z = block_apply(&s.inv_block[6 * i..6 * i + 6], &r);
            s.r[k..k + 3].copy_from_slice(&r);
            s.z[k..k + 3].copy_from_slice(&z);
            rz_new += f64::from(r[0] * z[0] + r[1] * z[1] + r[2] * z[2]);
            rr_new += f64::from(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
        }
        let beta = (rz_new / rz.max(f64::MIN_POSITIVE)) as f32;
        rz = rz_new;
        rr = rr_new;
        for k in 0..3 * n {
            s.p[k] = s.z[k] + beta * s.p[k];
        }
        it += 1;
    }
    s.last_iterations = it;
}
