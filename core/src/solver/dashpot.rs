//! The implicit dashpot solve (the default [`Dashpot::Implicit`](super::Dashpot) mode).
//!
//! The spring dashpots `b1` are integrated by backward Euler over the substep, from
//! the substep's starting velocities `vⁿ`:
//!
//! ```text
//! (M + D) u = M vⁿ        D u: Σ_springs dt b1 ((u_j − u_i)·n) n  (with signs, see
//!                          viscera_simd::dashpot_apply; the springs' directions
//!                          are set up once per solve)
//! ```
//!
//! restricted to the dynamic nodes; pinned and kinematic nodes keep their velocities,
//! which enter the right-hand side. `M + D` is symmetric positive definite, so the
//! system is solved by conjugate gradients with a Jacobi (mass plus dashpot diagonal)
//! preconditioner, to a relative residual of [`TOLERANCE`] or [`MAX_ITERATIONS`]
//! iterations. Unlike the explicit dashpot this is stable for any `b1` and Δt, and
//! unlike a single relaxation sweep its damping does not saturate: a larger `b1` keeps
//! slowing the flow, as the Kelvin–Voigt law says. Because it acts on the starting
//! velocities, it vanishes at rest and never shifts an equilibrium. All buffers are
//! preallocated; the solve allocates nothing.

// The solve walks five parallel arrays with one index; zipping them all would hide
// the algebra, so index loops are kept here on purpose.
#![allow(clippy::needless_range_loop)]

use viscera_simd::SpringParams;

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
pub const TOLERANCE: f32 = 1e-5;
/// Most conjugate-gradient iterations per substep.
pub const MAX_ITERATIONS: usize = 200;

/// Scratch of the dashpot solve, one packed `x, y, z` entry per node.
#[derive(Clone, Debug, Default)]
pub struct DashpotScratch {
    r: Vec<f32>,
    z: Vec<f32>,
    p: Vec<f32>,
    ap: Vec<f32>,
    diag: Vec<f32>,
    m3: Vec<f32>,
    mask: Vec<f32>,
    dirs: Vec<f32>,
    coef: Vec<f32>,
    /// Iterations used by the last solve.
    pub last_iterations: usize,
}

impl DashpotScratch {
    /// Size the buffers for `n` nodes and `springs` springs.
    pub fn resize(&mut self, n: usize, springs: usize) {
        for v in [
            &mut self.r,
            &mut self.z,
            &mut self.p,
            &mut self.ap,
            &mut self.diag,
            &mut self.m3,
            &mut self.mask,
        ] {
            v.resize(3 * n, 0.0);
        }
        self.dirs.resize(3 * springs, 0.0);
        self.coef.resize(springs, 0.0);
    }
}

/// Solve the dashpot step in place on the packed velocities `v`.
pub fn solve(
    x: &[f32],
    v: &mut [f32],
    masses: &[f32],
    w: &[f32],
    springs: &SpringParams<'_>,
    dt: f32,
    s: &mut DashpotScratch,
) {
    let n = w.len();
    let dynamic = |k: usize| w[k / 3] > 0.0;
    // The springs' directions and weights, once for the whole solve.
    viscera_simd::dashpot_setup(x, springs, dt, &mut s.dirs, &mut s.coef);
    let (sa, sb) = (springs.a, springs.b);
    // Right-hand side: M vⁿ on dynamic rows, minus D applied to the fixed nodes'
    // velocities.
    s.p.fill(0.0);
    for k in 0..3 * n {
        if !dynamic(k) {
            s.p[k] = v[k];
        }
    }
    s.ap.fill(0.0);
    viscera_simd::dashpot_apply(sa, sb, &s.dirs, &s.coef, &s.p, &mut s.ap);
    // Jacobi diagonal: m + Σ dt b1 n_c² over the node's springs.
    for k in 0..3 * n {
        s.diag[k] = masses[k / 3];
    }
    for sp in 0..sa.len() {
        let (i, j, c) = (sa[sp] as usize, sb[sp] as usize, s.coef[sp]);
        for a in 0..3 {
            let d = c * s.dirs[3 * sp + a] * s.dirs[3 * sp + a];
            s.diag[3 * i + a] += d;
            s.diag[3 * j + a] += d;
        }
    }
    // Initial guess u = vⁿ (dynamic rows); residual r = b − A u.
    for k in 0..3 * n {
        s.p[k] = if dynamic(k) { v[k] } else { 0.0 };
    }
    let mut bnorm2 = 0.0_f64;
    for k in 0..3 * n {
        if dynamic(k) {
            let b = masses[k / 3] * v[k] - s.ap[k];
            bnorm2 += f64::from(b) * f64::from(b);
            s.r[k] = b;
        } else {
            s.r[k] = 0.0;
        }
    }
    s.ap.fill(0.0);
    viscera_simd::dashpot_apply(sa, sb, &s.dirs, &s.coef, &s.p, &mut s.ap);
    for k in 0..3 * n {
        if dynamic(k) {
            s.r[k] -= masses[k / 3] * s.p[k] + s.ap[k];
        }
    }
    // From here on the loops are branch-free: `m3` is the mass per component and
    // `diag` holds the inverse Jacobi diagonal, both 0 on fixed rows, where r, z and p
    // stay 0 too. u lives in v (dynamic rows); p is the search direction.
    for k in 0..3 * n {
        let dynamic = dynamic(k);
        s.m3[k] = if dynamic { masses[k / 3] } else { 0.0 };
        s.mask[k] = if dynamic { 1.0 } else { 0.0 };
        s.diag[k] = if dynamic { 1.0 / s.diag[k] } else { 0.0 };
    }
    let tol2 = f64::from(TOLERANCE) * f64::from(TOLERANCE) * bnorm2.max(f64::MIN_POSITIVE);
    let (mut rz, mut rr) = (0.0_f64, 0.0_f64);
    for k in 0..3 * n {
        s.z[k] = s.r[k] * s.diag[k];
        s.p[k] = s.z[k];
        rz += f64::from(s.r[k]) * f64::from(s.z[k]);
        rr += f64::from(s.r[k]) * f64::from(s.r[k]);
    }
    let mut it = 0;
    while it < MAX_ITERATIONS && rr > tol2 {
        s.ap.fill(0.0);
        viscera_simd::dashpot_apply(sa, sb, &s.dirs, &s.coef, &s.p, &mut s.ap);
        let mut pap = 0.0_f64;
        for k in 0..3 * n {
            let ap = (s.ap[k] + s.m3[k] * s.p[k]) * s.mask[k];
            s.ap[k] = ap;
            pap += f64::from(s.p[k]) * f64::from(ap);
        }
        if pap <= 0.0 {
            break;
        }
        let alpha = (rz / pap) as f32;
        let (mut rz_new, mut rr_new) = (0.0_f64, 0.0_f64);
        for k in 0..3 * n {
            v[k] += alpha * s.p[k];
            let r = s.r[k] - alpha * s.ap[k];
            s.r[k] = r;
            let z = r * s.diag[k];
            s.z[k] = z;
            rz_new += f64::from(r) * f64::from(z);
            rr_new += f64::from(r) * f64::from(r);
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
