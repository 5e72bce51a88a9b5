//! The implicit dashpot solve (the default [`Dashpot::Implicit`](super::Dashpot) mode).
//!
//! The spring dashpots `b1` are integrated by backward Euler over the substep, from
//! the substep's starting velocities `vⁿ`:
//!
//! ```text
//! (M + D) u = M vⁿ,   D = Jᵀ C J,   (J u)_s = n_s·(u_b − u_a),   C = diag(Δt b1)
//! ```
//!
//! for every implicit dashpot `s = (a, b)` with unit direction `n_s` (fixed for the
//! solve), restricted to the dynamic nodes; pinned and kinematic nodes keep their
//! velocities, which enter `J vⁿ`. The unknowns are not the velocities but the
//! dashpots' impulses `λ` (N·s): with `u = vⁿ − W Jᵀ λ` (`W = M⁻¹`, zero on fixed
//! nodes) the system becomes
//!
//! ```text
//! (C⁻¹ + J W Jᵀ) λ = J vⁿ
//! ```
//!
//! (the relation `λ = C J u`: each dashpot's impulse is `Δt b1` times its relative
//! velocity along `n` at the end of the substep). It is symmetric positive definite
//! and solved by conjugate gradients, preconditioned by its diagonal
//! `1/(Δt b1) + w_a + w_b` (Jacobi), to a relative residual of [`TOLERANCE`] or
//! [`MAX_ITERATIONS`] iterations, started from the previous substep's impulses
//! scaled by the factor that minimises the solve's energy along them (a warm start
//! that can only help: a stale one is scaled towards zero).
//!
//! Why impulses. Whatever iterate the solve stops at, the velocity change is a sum of
//! equal and opposite impulses `±λ_s n_s` along the springs, so linear and angular
//! momentum are conserved exactly (to f32 rounding), not to the tolerance; and from a
//! start `λ₀` with `Φ(λ₀) ≤ 0` every conjugate-gradient iterate has
//! `Φ(λ) = ½ λᵀ(C⁻¹ + J W Jᵀ)λ − λᵀ J vⁿ ≤ 0`, which is
//! `½|u|²_M − ½|vⁿ|²_M = Φ(λ) − ½ λᵀ C⁻¹ λ ≤ 0` (with the fixed nodes at rest;
//! moving kinematic nodes can feed energy in): the kinetic energy never grows,
//! however stiff the dashpots and however early the solve stops. So the step is
//! stable for any `b1` and Δt, and unlike a single relaxation sweep its damping does
//! not saturate: a larger `b1` keeps slowing the flow, as the Kelvin–Voigt law says.
//! (Solving for the velocities instead, as an earlier version did, leaves the
//! near-rigid modes to the last iterations: for `Δt b1 / m ≈ 2e4` they were the
//! momentum error and, in f32, a breakdown to NaN.) Because it acts on the starting
//! velocities, it vanishes at rest and never shifts an equilibrium. A breakdown
//! (non-positive curvature or a non-finite iterate, which finite input should never
//! give) keeps the last finite iterate and is counted in
//! [`DashpotScratch::breakdowns`]; it never writes a non-finite velocity. All buffers
//! are preallocated; the solve allocates nothing.
//!
//! # Layout
//! The per-dashpot state is one 32-byte record; node vectors are 16-byte
//! [`glam::Vec3A`] (one SSE register per node, one load per neighbour). Every spring
//! and node loop runs in fixed blocks of [`NODE_BLOCK`], in parallel on the current
//! rayon pool when the arrays are long, with dot products summed per block in `f64`
//! and the block sums added in block order, so the result does not depend on the
//! thread count. The same code runs under both [`crate::Kernels`] settings.

use glam::{Vec3, Vec3A};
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
    /// Scratch of [`DashpotSplit::make`] (kept so that remaking the split when
    /// adaptive substepping changes the substep length allocates nothing).
    stiff: Vec<bool>,
    row: Vec<f32>,
    fill: Vec<u32>,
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
        let (stiff, row) = (&mut self.stiff, &mut self.row);
        stiff.clear();
        stiff.resize(w.len(), false);
        if mode == Dashpot::Auto {
            row.clear();
            row.resize(w.len(), 0.0);
            for s in 0..n {
                let (i, j) = (springs.a[s] as usize, springs.b[s] as usize);
                let off = (w[i] * w[j]).sqrt();
                row[i] += (w[i] + off) * springs.b1[s];
                row[j] += (w[j] + off) * springs.b1[s];
            }
            for (st, r) in stiff.iter_mut().zip(row.iter()) {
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
        self.adjacency
            .rebuild(w.len(), &self.a, &self.b, &mut self.fill);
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

/// Relative residual at which the solve stops: the root-sum-square over the dashpots
/// of `n·(u_b − u_a) − λ/(Δt b1)` (the part of each dashpot's end-of-substep relative
/// velocity its impulse does not yet match), relative to that of the starting
/// relative velocities `n·(vⁿ_b − vⁿ_a)`.
pub const TOLERANCE: f32 = 1e-3;
/// Most conjugate-gradient iterations per substep.
pub const MAX_ITERATIONS: usize = 200;

/// The conjugate-gradient state of one implicit dashpot (32 bytes).
#[derive(Clone, Copy, Debug, Default)]
struct Cg {
    /// The impulse `λ` (N·s): `+λ n` on the first node, `−λ n` on the second.
    lam: f32,
    /// Residual.
    r: f32,
    /// Preconditioned residual.
    z: f32,
    /// Search direction.
    p: f32,
    /// The system matrix times `p` (or times `λ` during the warm start).
    ap: f32,
    /// Inverse of the diagonal `1/c + w_a + w_b`; 0 where the dashpot takes no part
    /// (no `b1`, zero length, or both nodes fixed).
    inv: f32,
    /// Compliance `1/c = 1/(Δt b1)` (0 where the dashpot takes no part).
    cinv: f32,
    /// Padding to 32 bytes.
    _pad: f32,
}

/// Scratch of the dashpot solve.
#[derive(Clone, Debug, Default)]
pub struct DashpotScratch {
    /// Per implicit dashpot: its solver state; `lam` is the next warm start.
    cg: Vec<Cg>,
    /// Per implicit dashpot: unit direction (0 where it takes no part).
    dir: Vec<Vec3A>,
    /// Per implicit dashpot: a spring-space value times the direction (the impulse it
    /// puts on the first node).
    per: Vec<Vec3A>,
    /// Per node: the velocity change `w Σ ±per` of those impulses.
    q: Vec<Vec3A>,
    /// Partial sums, one per block of springs.
    partials: Vec<[f64; 3]>,
    /// The number of dashpots whose impulses `cg[..].lam` hold from the last solve.
    warm: Option<usize>,
    /// Iterations used by the last solve.
    pub last_iterations: usize,
    /// Solves that broke down (non-positive or non-finite curvature, or a non-finite
    /// iterate) and kept their last finite iterate instead (no implicit damping if
    /// there was none). None in any scene the tests run.
    pub breakdowns: usize,
}

impl DashpotScratch {
    /// Forget the warm start: the next solve starts from zero impulses (after a
    /// restore, the last impulses belong to a state that is gone).
    pub fn clear_warm_start(&mut self) {
        self.warm = None;
    }
}

/// Nodes (or springs) per block of the solve's loops.
pub const NODE_BLOCK: usize = viscera_simd::kernels::PARALLEL_BLOCK;

impl DashpotScratch {
    /// Size the buffers for `n` nodes and `springs` springs.
    pub fn resize(&mut self, n: usize, springs: usize) {
        self.cg.resize(springs, Cg::default());
        self.dir.resize(springs, Vec3A::ZERO);
        self.per.resize(springs, Vec3A::ZERO);
        self.q.resize(n, Vec3A::ZERO);
        self.partials
            .resize(springs.div_ceil(NODE_BLOCK).max(1), [0.0; 3]);
        self.warm = None;
    }
}

/// Sum of node `i`'s per-spring shares (the second node's share is the negation),
/// two accumulators alternating, in adjacency order.
#[inline]
fn node_sum(adj: &NodeAdjacency, per: &[Vec3A], i: usize) -> Vec3A {
    let (lo, hi) = (adj.offsets[i] as usize, adj.offsets[i + 1] as usize);
    let share = |e: u32| {
        let f = per[(e & !SECOND_NODE) as usize];
        if e & SECOND_NODE == 0 {
            f
        } else {
            -f
        }
    };
    let entries = &adj.entries[lo..hi];
    let (mut even, mut odd) = (Vec3A::ZERO, Vec3A::ZERO);
    let mut pairs = entries.chunks_exact(2);
    for q in &mut pairs {
        even += share(q[0]);
        odd += share(q[1]);
    }
    if let [last] = pairs.remainder() {
        even += share(*last);
    }
    even + odd
}

/// The per-dashpot arrays of a solve, walked block by block.
struct Springs<'a> {
    cg: &'a mut [Cg],
    dir: &'a mut [Vec3A],
    per: &'a mut [Vec3A],
    partials: &'a mut [[f64; 3]],
}

impl Springs<'_> {
    /// Run `f(first, cg, dir, per)` on every block of dashpots (in parallel when the
    /// arrays are long) and return the sum, in block order, of the three partial sums
    /// it returns.
    fn pass(
        &mut self,
        f: impl Fn(usize, &mut [Cg], &mut [Vec3A], &mut [Vec3A]) -> [f64; 3] + Sync + Send,
    ) -> [f64; 3] {
        let bs = NODE_BLOCK;
        if self.cg.len() >= viscera_simd::kernels::PARALLEL_ARRAY {
            use rayon::prelude::*;
            self.cg
                .par_chunks_mut(bs)
                .zip(self.dir.par_chunks_mut(bs))
                .zip(self.per.par_chunks_mut(bs))
                .zip(self.partials.par_iter_mut())
                .enumerate()
                .for_each(|(k, (((c, d), p), out))| *out = f(k * bs, c, d, p));
        } else {
            let it = self
                .cg
                .chunks_mut(bs)
                .zip(self.dir.chunks_mut(bs))
                .zip(self.per.chunks_mut(bs))
                .zip(self.partials.iter_mut())
                .enumerate();
            for (k, (((c, d), p), out)) in it {
                *out = f(k * bs, c, d, p);
            }
        }
        let mut total = [0.0_f64; 3];
        for part in self.partials.iter() {
            for (t, q) in total.iter_mut().zip(part) {
                *t += q;
            }
        }
        total
    }
}

/// `q_i = w_i Σ ±per` on every node (the velocity change the impulses in `per` make;
/// zero on fixed nodes), block-parallel when long.
fn node_pass(adj: &NodeAdjacency, w: &[f32], per: &[Vec3A], q: &mut [Vec3A]) {
    let block = |lo: usize, out: &mut [Vec3A]| {
        for (k, o) in out.iter_mut().enumerate() {
            let i = lo + k;
            *o = if w[i] > 0.0 {
                node_sum(adj, per, i) * w[i]
            } else {
                Vec3A::ZERO
            };
        }
    };
    if q.len() >= viscera_simd::kernels::PARALLEL_ARRAY {
        use rayon::prelude::*;
        q.par_chunks_mut(NODE_BLOCK)
            .enumerate()
            .for_each(|(k, out)| block(k * NODE_BLOCK, out));
    } else {
        block(0, q);
    }
}

/// `(A y)_s = y_s / c_s − n_s·(q_b − q_a)` with `q` the velocity change of the
/// impulses `y n` (so `A = C⁻¹ + J W Jᵀ`; zero on dashpots that take no part).
#[inline]
fn apply(c: &Cg, y: f32, d: Vec3A, qa: Vec3A, qb: Vec3A) -> f32 {
    if c.inv > 0.0 {
        y * c.cinv - d.dot(qb - qa)
    } else {
        0.0
    }
}

/// Solve the dashpot step in place on the velocities `v`.
///
/// `adj` is the node adjacency of the springs in `springs`. Conjugate gradients on the
/// dashpots' impulses, `(C⁻¹ + J W Jᵀ) λ = J vⁿ`, preconditioned by its diagonal,
/// started from the previous impulses scaled to minimise the solve's energy, stopped
/// when the residual falls below [`TOLERANCE`] times `|J vⁿ|`; then
/// `v ← vⁿ − W Jᵀ λ`. `_masses` is unused (the inverse masses `w` carry the masses).
#[allow(clippy::too_many_arguments)]
pub fn solve(
    x: &[Vec3],
    v: &mut [Vec3],
    _masses: &[f32],
    w: &[f32],
    springs: &SpringParams<'_>,
    adj: &NodeAdjacency,
    dt: f32,
    s: &mut DashpotScratch,
) {
    let n = w.len();
    let m = springs.a.len();
    let (sa, sb, b1) = (springs.a, springs.b, springs.b1);
    let warm = s.warm == Some(m);
    let q = &mut s.q[..n];
    let mut sp = Springs {
        cg: &mut s.cg[..m],
        dir: &mut s.dir[..m],
        per: &mut s.per[..m],
        partials: &mut s.partials[..m.div_ceil(NODE_BLOCK)],
    };
    let vn: &[Vec3] = v;
    // Directions, compliances, the preconditioner and the right-hand side
    // `b = J vⁿ` (in `r`). Warm: `λ n` of the previous impulses (in `per`). Cold: the
    // zero start's preconditioned residual.
    let [bb, rz_cold, _] = sp.pass(|lo, cg, dir, per| {
        let mut acc = [0.0_f64; 3];
        for (k, ((c, d), pe)) in cg.iter_mut().zip(dir.iter_mut()).zip(per).enumerate() {
            let s = lo + k;
            let (i, j) = (sa[s] as usize, sb[s] as usize);
            let e = Vec3A::from(x[j] - x[i]);
            let l = e.length();
            let ww = w[i].max(0.0) + w[j].max(0.0);
            let coef = dt * b1[s];
            if coef > 0.0 && l > f32::MIN_POSITIVE && ww > 0.0 {
                *d = e / l;
                c.cinv = 1.0 / coef;
                c.inv = 1.0 / (c.cinv + ww);
                c.r = d.dot(Vec3A::from(vn[j]) - Vec3A::from(vn[i]));
            } else {
                *d = Vec3A::ZERO;
                c.cinv = 0.0;
                c.inv = 0.0;
                c.r = 0.0;
                c.lam = 0.0;
            }
            acc[0] += f64::from(c.r) * f64::from(c.r);
            c.p = 0.0;
            if warm {
                *pe = *d * c.lam;
            } else {
                c.lam = 0.0;
                c.z = c.inv * c.r;
                acc[1] += f64::from(c.r) * f64::from(c.z);
            }
        }
        acc
    });
    let mut rz = rz_cold;
    let mut rr = bb;
    if warm && bb > 0.0 {
        // λ₀ = α λ_prev with α = λᵀb / λᵀAλ, the minimiser of Φ along λ_prev (so
        // Φ(λ₀) = −(λᵀb)² / 2λᵀAλ ≤ 0 whatever λ_prev is).
        node_pass(adj, w, sp.per, q);
        let qq: &[Vec3A] = q;
        let [lb, lal, _] = sp.pass(|lo, cg, dir, _| {
            let mut acc = [0.0_f64; 3];
            for (k, (c, d)) in cg.iter_mut().zip(dir.iter()).enumerate() {
                let s = lo + k;
                let (i, j) = (sa[s] as usize, sb[s] as usize);
                c.ap = apply(c, c.lam, *d, qq[i], qq[j]);
                acc[0] += f64::from(c.lam) * f64::from(c.r);
                acc[1] += f64::from(c.lam) * f64::from(c.ap);
            }
            acc
        });
        let alpha = if lal > 0.0 && (lb / lal).is_finite() {
            (lb / lal) as f32
        } else {
            0.0
        };
        [rz, rr, _] = sp.pass(|_, cg, _, _| {
            let mut acc = [0.0_f64; 3];
            for c in cg.iter_mut() {
                c.lam *= alpha;
                c.r -= alpha * c.ap;
                c.z = c.inv * c.r;
                acc[0] += f64::from(c.r) * f64::from(c.z);
                acc[1] += f64::from(c.r) * f64::from(c.r);
            }
            acc
        });
    } else if warm {
        sp.pass(|_, cg, _, _| {
            for c in cg.iter_mut() {
                c.lam = 0.0;
                c.z = 0.0;
            }
            [0.0; 3]
        });
        rz = 0.0;
    }
    let tol2 = f64::from(TOLERANCE) * f64::from(TOLERANCE) * bb;
    let mut beta = 0.0_f32;
    let mut it = 0;
    let mut broke = false;
    while it < MAX_ITERATIONS && rr > tol2 {
        // p = z + β p, and its impulses on the first nodes.
        sp.pass(|_, cg, dir, per| {
            for ((c, d), pe) in cg.iter_mut().zip(dir.iter()).zip(per.iter_mut()) {
                c.p = c.z + beta * c.p;
                *pe = *d * c.p;
            }
            [0.0; 3]
        });
        node_pass(adj, w, sp.per, q);
        let qq: &[Vec3A] = q;
        let [pap, _, _] = sp.pass(|lo, cg, dir, _| {
            let mut acc = 0.0_f64;
            for (k, (c, d)) in cg.iter_mut().zip(dir.iter()).enumerate() {
                let s = lo + k;
                let (i, j) = (sa[s] as usize, sb[s] as usize);
                c.ap = apply(c, c.p, *d, qq[i], qq[j]);
                acc += f64::from(c.p) * f64::from(c.ap);
            }
            [acc, 0.0, 0.0]
        });
        let alpha = rz / pap;
        if !(pap > 0.0 && alpha.is_finite()) {
            broke = true;
            break;
        }
        let alpha = alpha as f32;
        let [rz_new, rr_new, lam2] = sp.pass(|_, cg, _, _| {
            let mut acc = [0.0_f64; 3];
            for c in cg.iter_mut() {
                c.lam += alpha * c.p;
                c.r -= alpha * c.ap;
                c.z = c.inv * c.r;
                acc[0] += f64::from(c.r) * f64::from(c.z);
                acc[1] += f64::from(c.r) * f64::from(c.r);
                acc[2] += f64::from(c.lam) * f64::from(c.lam);
            }
            acc
        });
        it += 1;
        if !(rz_new.is_finite() && rr_new.is_finite() && lam2.is_finite()) {
            // Undo the step (λ − αp is the last iterate) unless that is not finite either.
            let [back, _, _] = sp.pass(|_, cg, _, _| {
                let mut acc = 0.0_f64;
                for c in cg.iter_mut() {
                    c.lam -= alpha * c.p;
                    acc += f64::from(c.lam) * f64::from(c.lam);
                }
                [acc, 0.0, 0.0]
            });
            if !back.is_finite() {
                sp.pass(|_, cg, _, _| {
                    cg.iter_mut().for_each(|c| c.lam = 0.0);
                    [0.0; 3]
                });
            }
            broke = true;
            break;
        }
        beta = (rz_new / rz.max(f64::MIN_POSITIVE)) as f32;
        rz = rz_new;
        rr = rr_new;
    }
    // v ← vⁿ − W Jᵀ λ: each dashpot's impulse, equal and opposite on its two nodes.
    sp.pass(|_, cg, dir, per| {
        for ((c, d), pe) in cg.iter().zip(dir.iter()).zip(per.iter_mut()) {
            *pe = *d * c.lam;
        }
        [0.0; 3]
    });
    node_pass(adj, w, sp.per, q);
    for (vi, (qi, wi)) in v.iter_mut().zip(q.iter().zip(w)) {
        if *wi > 0.0 {
            *vi += Vec3::from(*qi);
        }
    }
    s.warm = Some(m);
    s.last_iterations = it;
    if broke {
        s.breakdowns += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (the crate has no `rand`).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn vec(&mut self, scale: f64) -> Vec3 {
            let mut c = || (scale * (2.0 * self.next() - 1.0)) as f32;
            Vec3::new(c(), c(), c())
        }
    }

    struct Case {
        x: Vec<Vec3>,
        v: Vec<Vec3>,
        m: Vec<f32>,
        w: Vec<f32>,
        a: Vec<u32>,
        b: Vec<u32>,
        b1: Vec<f32>,
        dt: f32,
    }

    /// `n` nodes in a 30 mm cloud, springs between every pair closer than 22 mm,
    /// masses `mass · [0.5, 1.5]`, `b1 · [0.5, 1.5]`; `fixed` nodes get `w = 0`.
    fn case(seed: u64, n: usize, mass: f64, b1: f64, dt: f32, fixed: &[usize]) -> Case {
        let mut g = Lcg(seed);
        let x: Vec<Vec3> = (0..n).map(|_| g.vec(0.015)).collect();
        let v: Vec<Vec3> = (0..n).map(|_| g.vec(0.1)).collect();
        let m: Vec<f32> = (0..n).map(|_| (mass * (0.5 + g.next())) as f32).collect();
        let w = (0..n)
            .map(|i| if fixed.contains(&i) { 0.0 } else { 1.0 / m[i] })
            .collect();
        let (mut a, mut b, mut bs) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            for j in i + 1..n {
                if (x[j] - x[i]).length() < 0.022 {
                    a.push(i as u32);
                    b.push(j as u32);
                    bs.push((b1 * (0.5 + g.next())) as f32);
                }
            }
        }
        Case {
            x,
            v,
            m,
            w,
            a,
            b,
            b1: bs,
            dt,
        }
    }

    fn run(c: &Case) -> (Vec<Vec3>, DashpotScratch) {
        let p = SpringParams {
            a: &c.a,
            b: &c.b,
            rest: &[],
            k1: &[],
            k2: &[],
            b1: &c.b1,
        };
        let adj = NodeAdjacency::build(c.x.len(), &c.a, &c.b);
        let mut s = DashpotScratch::default();
        s.resize(c.x.len(), c.a.len());
        let mut v = c.v.clone();
        solve(&c.x, &mut v, &c.m, &c.w, &p, &adj, c.dt, &mut s);
        (v, s)
    }

    /// The backward-Euler velocities by a dense f64 solve of `(M + D) u = M vⁿ` over
    /// the dynamic nodes (fixed nodes' velocities moved to the right-hand side),
    /// Gaussian elimination with partial pivoting: independent of the solve above.
    fn reference(c: &Case) -> Vec<[f64; 3]> {
        let n = c.x.len();
        let k = 3 * n;
        let mut a = vec![vec![0.0f64; k + 1]; k];
        let dynamic = |i: usize| c.w[i] > 0.0;
        for i in 0..n {
            for d in 0..3 {
                let vi = [c.v[i].x, c.v[i].y, c.v[i].z];
                if dynamic(i) {
                    a[3 * i + d][3 * i + d] = f64::from(c.m[i]);
                    a[3 * i + d][k] = f64::from(c.m[i]) * f64::from(vi[d]);
                } else {
                    a[3 * i + d][3 * i + d] = 1.0;
                    a[3 * i + d][k] = f64::from(vi[d]);
                }
            }
        }
        for s in 0..c.a.len() {
            let (i, j) = (c.a[s] as usize, c.b[s] as usize);
            let e = (c.x[j] - c.x[i]).as_dvec3();
            let nn = e / e.length();
            let nv = [nn.x, nn.y, nn.z];
            let cc = f64::from(c.dt) * f64::from(c.b1[s]);
            // Row of node p: + c n nᵀ (u_p − u_o).
            for (p, o) in [(i, j), (j, i)] {
                if !dynamic(p) {
                    continue;
                }
                for r in 0..3 {
                    for q in 0..3 {
                        let t = cc * nv[r] * nv[q];
                        a[3 * p + r][3 * p + q] += t;
                        a[3 * p + r][3 * o + q] -= t;
                    }
                }
            }
        }
        for col in 0..k {
            let piv = (col..k)
                .max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))
                .unwrap();
            a.swap(col, piv);
            let pivot_row = a[col].clone();
            for (row, r) in a.iter_mut().enumerate() {
                let f = r[col] / pivot_row[col];
                if row != col && f != 0.0 {
                    for (x, p) in r[col..].iter_mut().zip(&pivot_row[col..]) {
                        *x -= f * p;
                    }
                }
            }
        }
        (0..n)
            .map(|i| [0, 1, 2].map(|d| a[3 * i + d][k] / a[3 * i + d][3 * i + d]))
            .collect()
    }

    fn kinetic(m: &[f32], v: &[Vec3]) -> f64 {
        m.iter()
            .zip(v)
            .map(|(m, v)| 0.5 * f64::from(*m) * v.as_dvec3().length_squared())
            .sum()
    }

    /// Against the dense reference, from soft (`Δt b1 / m ≈ 0.02`) to very stiff
    /// (`≈ 2e5`) dashpots, with and without fixed (moving) nodes: the velocities are
    /// finite and agree to 1 % of the largest starting speed (5 % at `2e5` with fixed
    /// nodes, where the solve reaches [`MAX_ITERATIONS`] at 2.6 %), and without fixed nodes the
    /// kinetic energy does not grow.
    #[test]
    fn matches_dense_backward_euler() {
        for (seed, ratio) in [(1u64, 0.02), (2, 1.0), (3, 50.0), (4, 2e3), (5, 2e5)] {
            for fixed in [&[][..], &[0, 3][..]] {
                let c = case(seed, 24, 1e-3, ratio * 1e-3 / 0.004, 0.004, fixed);
                let (u, s) = run(&c);
                let r = reference(&c);
                let vmax = c.v.iter().map(|v| v.length()).fold(0.0, f32::max);
                let err = u
                    .iter()
                    .zip(&r)
                    .map(|(u, r)| (u.as_dvec3() - glam::DVec3::from_array(*r)).length())
                    .fold(0.0, f64::max);
                let (k0, k1) = (kinetic(&c.m, &c.v), kinetic(&c.m, &u));
                println!(
                    "ratio {ratio:e}, fixed {fixed:?}: {} dashpots, {} iterations, \
                     error {:.2e} of max speed, KE {k0:.3e} -> {k1:.3e}",
                    c.a.len(),
                    s.last_iterations,
                    err / f64::from(vmax)
                );
                assert!(u.iter().all(|u| u.is_finite()));
                // At 2e5 with fixed nodes the solve stops at its iteration cap.
                let allowed = if ratio > 1e4 && !fixed.is_empty() {
                    5e-2
                } else {
                    1e-2
                };
                assert!(err < allowed * f64::from(vmax), "error {err:e} m/s");
                // Moving fixed nodes can feed energy in; free ones cannot.
                assert!(
                    !fixed.is_empty() || k1 <= k0 * (1.0 + 1e-6),
                    "kinetic energy grew: {k0:e} -> {k1:e}"
                );
                assert_eq!(s.breakdowns, 0);
            }
        }
    }

    /// On a free set of nodes the solve conserves linear and angular momentum to f32
    /// rounding at any iteration count, stiff dashpots included.
    #[test]
    fn conserves_momentum() {
        for (seed, ratio) in [(11u64, 1.0), (12, 2e3), (13, 2e5)] {
            let c = case(seed, 24, 1e-3, ratio * 1e-3 / 0.004, 0.004, &[]);
            let (u, _) = run(&c);
            let lin = |v: &[Vec3]| {
                v.iter().zip(&c.m).fold(glam::DVec3::ZERO, |s, (v, m)| {
                    s + v.as_dvec3() * f64::from(*m)
                })
            };
            let ang = |v: &[Vec3]| {
                v.iter()
                    .zip(&c.m)
                    .zip(&c.x)
                    .fold(glam::DVec3::ZERO, |s, ((v, m), x)| {
                        s + x.as_dvec3().cross(v.as_dvec3()) * f64::from(*m)
                    })
            };
            let scale: f64 =
                c.v.iter()
                    .zip(&c.m)
                    .map(|(v, m)| f64::from(v.length() * m))
                    .sum();
            let dp = (lin(&u) - lin(&c.v)).length() / scale;
            let dl = (ang(&u) - ang(&c.v)).length() / (scale * 0.015);
            println!("ratio {ratio:e}: momentum {dp:.2e}, angular momentum {dl:.2e}");
            assert!(dp < 1e-6 && dl < 1e-6, "momentum {dp:e}, angular {dl:e}");
        }
    }
}
