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
    /// Partial sums, one per block of nodes.
    partials: Vec<[f64; 3]>,
    /// Iterations used by the last solve.
    pub last_iterations: usize,
}

/// Nodes per block of the solve's node loops. Every dot product is summed per block
/// and the block sums added in block order, whether the blocks run on one thread or
/// many, so the result does not depend on the thread count.
pub const NODE_BLOCK: usize = viscera_simd::kernels::PARALLEL_BLOCK;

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
        self.partials
            .resize(n.div_ceil(NODE_BLOCK).max(1), [0.0; 3]);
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

/// One block of nodes' slices of the solve's per-node arrays.
struct Block<'a> {
    first: usize,
    v: &'a mut [f32],
    r: &'a mut [f32],
    z: &'a mut [f32],
    p: &'a mut [f32],
    ap: &'a mut [f32],
    inv: &'a mut [f32],
}

/// The per-node arrays of a solve, walked block by block.
struct NodeArrays<'a> {
    v: &'a mut [f32],
    r: &'a mut [f32],
    z: &'a mut [f32],
    p: &'a mut [f32],
    ap: &'a mut [f32],
    inv: &'a mut [f32],
    partials: &'a mut [[f64; 3]],
    parallel: bool,
}

impl NodeArrays<'_> {
    /// Run `f` on every block (in parallel when the arrays are long) and return the
    /// sum, in block order, of the three partial sums it returns.
    fn blocks(&mut self, f: impl Fn(Block<'_>) -> [f64; 3] + Sync + Send) -> [f64; 3] {
        let b3 = 3 * NODE_BLOCK;
        if self.parallel {
            use rayon::prelude::*;
            self.v
                .par_chunks_mut(b3)
                .zip(self.r.par_chunks_mut(b3))
                .zip(self.z.par_chunks_mut(b3))
                .zip(self.p.par_chunks_mut(b3))
                .zip(self.ap.par_chunks_mut(b3))
                .zip(self.inv.par_chunks_mut(2 * b3))
                .zip(self.partials.par_iter_mut())
                .enumerate()
                .for_each(|(k, ((((((v, r), z), p), ap), inv), out))| {
                    let first = k * NODE_BLOCK;
                    *out = f(Block {
                        first,
                        v,
                        r,
                        z,
                        p,
                        ap,
                        inv,
                    });
                });
        } else {
            let it = self
                .v
                .chunks_mut(b3)
                .zip(self.r.chunks_mut(b3))
                .zip(self.z.chunks_mut(b3))
                .zip(self.p.chunks_mut(b3))
                .zip(self.ap.chunks_mut(b3))
                .zip(self.inv.chunks_mut(2 * b3))
                .zip(self.partials.iter_mut())
                .enumerate();
            for (k, ((((((v, r), z), p), ap), inv), out)) in it {
                let first = k * NODE_BLOCK;
                *out = f(Block {
                    first,
                    v,
                    r,
                    z,
                    p,
                    ap,
                    inv,
                });
            }
        }
        let mut total = [0.0_f64; 3];
        for part in self.partials.iter() {
            for c in 0..3 {
                total[c] += part[c];
            }
        }
        total
    }
}

/// Solve the dashpot step in place on the packed velocities `v`.
///
/// `adj` is the node adjacency of the springs in `springs`. Conjugate gradients on
/// `(M + D) u = M vⁿ` over the dynamic nodes, preconditioned by the inverse of each
/// node's 3×3 diagonal block `m I + Σ c n nᵀ` (block Jacobi), started from `u = vⁿ`,
/// stopped when the residual falls below [`TOLERANCE`] times the larger of `|M vⁿ|`
/// and the starting residual. The spring parts of the operator run in the chosen
/// kernels; the node loops are shared, so both kernels give the same bits. Scenes
/// with many nodes run the node loops block-parallel on the current rayon pool,
/// with the same result.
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
            viscera_simd::dashpot_setup_lanes(x, springs, dt, &mut s.dirs, &mut s.coef);
        }
        crate::Kernels::Simd => {
            viscera_simd::dashpot_setup_x8(x, springs, dt, &mut s.dirs, &mut s.coef);
        }
    }
    let m_springs = springs.a.len();
    let blocks = n.div_ceil(NODE_BLOCK).max(1);
    let mut arr = NodeArrays {
        v: &mut v[..3 * n],
        r: &mut s.r[..3 * n],
        z: &mut s.z[..3 * n],
        p: &mut s.p[..3 * n],
        ap: &mut s.ap[..3 * n],
        inv: &mut s.inv_block[..6 * n],
        partials: &mut s.partials[..blocks],
        parallel: n >= viscera_simd::kernels::PARALLEL_ARRAY,
    };
    let (dirs, coef) = (&s.dirs, &s.coef);
    // Inverse diagonal blocks (0 on fixed nodes, which keeps r, z and p 0 there).
    arr.blocks(|b| {
        for (r, bi) in b.inv.chunks_exact_mut(6).enumerate() {
            let i = b.first + r;
            if w[i] <= 0.0 {
                bi.fill(0.0);
                continue;
            }
            let m = masses[i];
            let (mut xx, mut yy, mut zz, mut xy, mut xz, mut yz) = (m, m, m, 0.0, 0.0, 0.0);
            let (lo, hi) = (adj.offsets[i] as usize, adj.offsets[i + 1] as usize);
            for &e in &adj.entries[lo..hi] {
                let sp = (e & !SECOND_NODE) as usize;
                let c = coef[sp];
                let d = [dirs[sp], dirs[m_springs + sp], dirs[2 * m_springs + sp]];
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
            bi[0] = c00 * inv;
            bi[1] = (xx * zz - xz * xz) * inv;
            bi[2] = (xx * yy - xy * xy) * inv;
            bi[3] = c01 * inv;
            bi[4] = c02 * inv;
            bi[5] = (xy * xz - xx * yz) * inv;
        }
        [0.0; 3]
    });
    // u₀ = vⁿ; r₀ = M vⁿ − (M + D) u₀ − D v_fixed = −(D vⁿ) on dynamic rows.
    per_spring(kernels, springs, dirs, coef, arr.v, &mut s.per_spring);
    let per: &[f32] = &s.per_spring;
    let [mv2, mut rr, mut rz] = arr.blocks(|b| {
        let mut acc = [0.0_f64; 3];
        for r in 0..b.v.len() / 3 {
            let (i, k) = (b.first + r, 3 * r);
            if w[i] <= 0.0 {
                b.r[k..k + 3].fill(0.0);
                b.z[k..k + 3].fill(0.0);
                b.p[k..k + 3].fill(0.0);
                continue;
            }
            let d = node_sum(adj, per, i);
            let res = [-d[0], -d[1], -d[2]];
            let z = block_apply(&b.inv[6 * r..6 * r + 6], &res);
            b.r[k..k + 3].copy_from_slice(&res);
            b.z[k..k + 3].copy_from_slice(&z);
            b.p[k..k + 3].copy_from_slice(&z);
            let m = masses[i];
            let mv = [m * b.v[k], m * b.v[k + 1], m * b.v[k + 2]];
            acc[0] += f64::from(mv[0] * mv[0] + mv[1] * mv[1] + mv[2] * mv[2]);
            acc[1] += f64::from(res[0] * res[0] + res[1] * res[1] + res[2] * res[2]);
            acc[2] += f64::from(res[0] * z[0] + res[1] * z[1] + res[2] * z[2]);
        }
        acc
    });
    let scale2 = mv2.max(rr).max(f64::MIN_POSITIVE);
    let tol2 = f64::from(TOLERANCE) * f64::from(TOLERANCE) * scale2;
    let mut it = 0;
    while it < MAX_ITERATIONS && rr > tol2 {
        per_spring(kernels, springs, dirs, coef, arr.p, &mut s.per_spring);
        let per: &[f32] = &s.per_spring;
        let [pap, _, _] = arr.blocks(|b| {
            let mut pap = 0.0_f64;
            for r in 0..b.v.len() / 3 {
                let (i, k) = (b.first + r, 3 * r);
                if w[i] <= 0.0 {
                    b.ap[k..k + 3].fill(0.0);
                    continue;
                }
                let d = node_sum(adj, per, i);
                let m = masses[i];
                let p = &b.p[k..k + 3];
                let ap = [m * p[0] + d[0], m * p[1] + d[1], m * p[2] + d[2]];
                pap += f64::from(p[0] * ap[0] + p[1] * ap[1] + p[2] * ap[2]);
                b.ap[k..k + 3].copy_from_slice(&ap);
            }
            [pap, 0.0, 0.0]
        });
        if pap <= 0.0 {
            break;
        }
        let alpha = (rz / pap) as f32;
        let [rz_new, rr_new, _] = arr.blocks(|b| {
            let (mut rz, mut rr) = (0.0_f64, 0.0_f64);
            for r in 0..b.v.len() / 3 {
                let k = 3 * r;
                let mut res = [0.0f32; 3];
                for c in 0..3 {
                    b.v[k + c] += alpha * b.p[k + c];
                    res[c] = b.r[k + c] - alpha * b.ap[k + c];
                }
                let z = block_apply(&b.inv[6 * r..6 * r + 6], &res);
                b.r[k..k + 3].copy_from_slice(&res);
                b.z[k..k + 3].copy_from_slice(&z);
                rz += f64::from(res[0] * z[0] + res[1] * z[1] + res[2] * z[2]);
                rr += f64::from(res[0] * res[0] + res[1] * res[1] + res[2] * res[2]);
            }
            [rz, rr, 0.0]
        });
        let beta = (rz_new / rz.max(f64::MIN_POSITIVE)) as f32;
        rz = rz_new;
        rr = rr_new;
        arr.blocks(|b| {
            for (p, z) in b.p.iter_mut().zip(b.z.iter()) {
                *p = *z + beta * *p;
            }
            [0.0; 3]
        });
        it += 1;
    }
    s.last_iterations = it;
}
