//! Kernels of the viscera engine over plain slices.
//!
//! This crate knows nothing of scenes: it sees flat `f32` slices (node vectors packed
//! as `x, y, z` triples, so node `i` occupies `3i..3i+3`) and `u32` index slices. The
//! engine (`viscera`) owns the data and calls these kernels.
//!
//! # Lane widths and twins
//! Every hot kernel is one generic function over the lane width `L: `[`Lanes`]:
//! `f32`, one element at a time (the scalar twin), or [`f32x8`], eight elements per
//! instruction (the SIMD twin), e.g. `project_tets::<f32>(…)` and
//! `project_tets::<f32x8>(…)`. Both widths perform the same IEEE operations in the same
//! order, so they give the same bits (`tests/tests/kernels_equal.rs` pins every pair).
//! The caller picks the width at one place (the core crate maps its `Kernels` setting
//! onto `f32` or `f32x8` in `constraints/sweep.rs`). Where the two widths need names of
//! their own (tests, benchmarks), the scalar one carries the bare name and the SIMD one
//! `_x8`.
//!
//! - in [`kernels`], [`per_spring_forces`] (with [`gather_per_node`]),
//!   [`project_tets`], [`project_strain_limits`], [`project_distances`] (Gauss–Seidel
//!   over the colours of at least `min_colour` constraints, `0` for all),
//!   [`predict_velocities`], [`predict_positions`], [`update_velocities`];
//! - in [`jacobi`], [`jacobi::jacobi_tets`], [`jacobi::jacobi_strain_limits`],
//!   [`jacobi::jacobi_distances`];
//! - in [`contacts`], [`contacts::project_sphere_pairs`],
//!   [`contacts::project_sphere_triangles`];
//! - in [`colouring`], the one greedy colouring, [`Colouring`].
//!
//! The functions of this file are the plain-loop scalar references (the spring law,
//! [`spring_force`], [`spring_forces`], [`maxwell_forces`] and the
//! `*_reference` integration steps), the oracles the kernels are tested against.
//!
//! # The spring law
//! A spring of rest length `l0` between nodes `i` and `j` has extension `e = l − l0` and
//! extension rate `ė = (v_j − v_i) · n`, `n = (x_j − x_i) / l`. Its elastic force
//! magnitude is cubic for small extension and linear beyond a threshold `e*`, with value
//! and slope continuous there:
//!
//! ```text
//! e* = sqrt(k2 / (3 k1))
//! f_el(e) = k1 e³                               |e| <= e*
//!         = sign(e) (k1 e*³ + k2 (|e| − e*))    |e| >  e*
//! ```
//!
//! `k1` is in N/m³, `k2` in N/m (the slope of the cubic at `e*` is `3 k1 e*² = k2`).
//! `k1 = 0` means the purely linear spring `f_el = k2 e`. A Kelvin–Voigt dashpot `b1`
//! (N·s/m) adds `f_v = b1 ė`. Node `i` is pushed by `+(f_el + f_v) n`, node `j` by
//! the opposite.

#![forbid(missing_docs)]
#![forbid(unsafe_code)]

pub mod colouring;
pub mod contacts;
pub mod jacobi;
pub mod kernels;
pub mod lanes;

pub use colouring::{Colouring, Within};
pub use contacts::{ContactConstants, ContactSet, MAX_PAIR_COLOURS};
pub use jacobi::{JacobiPlan, JacobiScratch, JACOBI_PIECE};
pub use kernels::{
    gather_per_node, node_factors, per_spring_forces, predict_positions, predict_velocities,
    project_distances, project_strain_limits, project_tets, update_velocities, NodeAdjacency,
    ProjectState, Slack, StrainOut, StrainSet, TetOut, TetSet, PARALLEL_COLOUR,
};
pub use lanes::{f32x8, Lanes};

/// Per-substep constants of the projections.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubstepConstants {
    /// Substep length Δt (s).
    pub dt: f32,
    /// `1 / Δt²` (1/s²).
    pub inv_dt2: f32,
}

/// Elastic force magnitude of the cubic-then-linear law (N) at extension `e` (m).
///
/// `k1` ≥ 0 (N/m³), `k2` ≥ 0 (N/m). Odd in `e`; `k1 = 0` gives `k2 e`; `k2 = 0` with
/// `k1 > 0` gives the pure cubic `k1 e³`.
#[inline]
#[must_use]
pub fn elastic_force(e: f32, k1: f32, k2: f32) -> f32 {
    if k1 <= 0.0 {
        return k2 * e;
    }
    if k2 <= 0.0 {
        return k1 * e * e * e;
    }
    let es = (k2 / (3.0 * k1)).sqrt();
    let a = e.abs();
    if a <= es {
        k1 * e * e * e
    } else {
        (k1 * es * es * es + k2 * (a - es)).copysign(e)
    }
}

/// Slope `d f_el / d e` (N/m) of [`elastic_force`] at extension `e`.
#[inline]
#[must_use]
pub fn elastic_slope(e: f32, k1: f32, k2: f32) -> f32 {
    if k1 <= 0.0 {
        return k2;
    }
    if k2 <= 0.0 {
        return 3.0 * k1 * e * e;
    }
    let es = (k2 / (3.0 * k1)).sqrt();
    if e.abs() <= es {
        3.0 * k1 * e * e
    } else {
        k2
    }
}

/// Read node `i`'s vector from a packed `x, y, z` slice.
#[inline]
#[must_use]
pub fn load3(v: &[f32], i: usize) -> [f32; 3] {
    [v[3 * i], v[3 * i + 1], v[3 * i + 2]]
}

/// Add `d` to node `i`'s vector in a packed `x, y, z` slice.
#[inline]
pub fn add3(v: &mut [f32], i: usize, d: [f32; 3]) {
    v[3 * i] += d[0];
    v[3 * i + 1] += d[1];
    v[3 * i + 2] += d[2];
}

/// Per-spring parameters as parallel slices (one entry per spring).
#[derive(Clone, Copy, Debug)]
pub struct SpringParams<'a> {
    /// First endpoint of each spring.
    pub a: &'a [u32],
    /// Second endpoint of each spring.
    pub b: &'a [u32],
    /// Rest length (m).
    pub rest: &'a [f32],
    /// Cubic coefficient `k1` (N/m³).
    pub k1: &'a [f32],
    /// Linear stiffness `k2` (N/m).
    pub k2: &'a [f32],
    /// Dashpot `b1` (N·s/m).
    pub b1: &'a [f32],
}

/// Spring force on the spring's first node (N), from packed positions `x` and
/// velocities `v`; the dashpot term is included when `dashpot` is true. A zero-length
/// spring gives zero force.
#[inline]
#[must_use]
pub fn spring_force(
    x: &[f32],
    v: &[f32],
    p: &SpringParams<'_>,
    s: usize,
    dashpot: bool,
) -> [f32; 3] {
    let (i, j) = (p.a[s] as usize, p.b[s] as usize);
    let (xi, xj) = (load3(x, i), load3(x, j));
    let d = [xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]];
    let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if l <= f32::MIN_POSITIVE {
        return [0.0; 3];
    }
    let n = [d[0] / l, d[1] / l, d[2] / l];
    let e = l - p.rest[s];
    let mut f = elastic_force(e, p.k1[s], p.k2[s]);
    if dashpot {
        let (vi, vj) = (load3(v, i), load3(v, j));
        let rate = (vj[0] - vi[0]) * n[0] + (vj[1] - vi[1]) * n[1] + (vj[2] - vi[2]) * n[2];
        f += p.b1[s] * rate;
    }
    [f * n[0], f * n[1], f * n[2]]
}

/// Accumulate every spring's force into `f` (packed per node, N): node `a` gets `+F`,
/// node `b` gets `−F`; the dashpot is included when `dashpot` is true (the explicit
/// dashpot mode). Serial scatter in spring order, hence deterministic.
pub fn spring_forces(x: &[f32], v: &[f32], p: &SpringParams<'_>, dashpot: bool, f: &mut [f32]) {
    for s in 0..p.a.len() {
        let fs = spring_force(x, v, p, s, dashpot);
        add3(f, p.a[s] as usize, fs);
        add3(f, p.b[s] as usize, [-fs[0], -fs[1], -fs[2]]);
    }
}

/// Maxwell branches (standard-linear-solid extension) of the springs `p.a`/`p.b`.
///
/// Each branch is a spring of stiffness `km` (N/m) in series with a dashpot `eta`
/// (N·s/m) with internal extension `q` (m): force `km (e − q)`, `eta q̇ = km (e − q)`.
/// `q` is advanced by backward Euler over `dt`, so any `dt` is stable:
/// `q ← (q + (dt km / eta) e) / (1 + dt km / eta)`. The branch force (evaluated with the
/// updated `q`) is added to `f` like a spring force. Branches with `km = 0` are skipped.
#[allow(clippy::too_many_arguments)]
pub fn maxwell_forces(
    x: &[f32],
    a: &[u32],
    b: &[u32],
    rest: &[f32],
    km: &[f32],
    eta: &[f32],
    q: &mut [f32],
    dt: f32,
    f: &mut [f32],
) {
    for s in 0..a.len() {
        if km[s] <= 0.0 {
            continue;
        }
        let (i, j) = (a[s] as usize, b[s] as usize);
        let (xi, xj) = (load3(x, i), load3(x, j));
        let d = [xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]];
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if l <= f32::MIN_POSITIVE {
            continue;
        }
        let e = l - rest[s];
        let r = if eta[s] > 0.0 {
            dt * km[s] / eta[s]
        } else {
            f32::INFINITY
        };
        q[s] = if r.is_finite() {
            (q[s] + r * e) / (1.0 + r)
        } else {
            e
        };
        let mag = km[s] * (e - q[s]) / l;
        let fs = [mag * d[0], mag * d[1], mag * d[2]];
        add3(f, i, fs);
        add3(f, j, [-fs[0], -fs[1], -fs[2]]);
    }
}

/// Velocity prediction with implicit node damping, for every node: the plain-loop
/// reference of [`predict_velocities`].
///
/// For node `i` with inverse mass `w` (1/kg), damping `b0` (N·s/m), force `f` (N) and
/// acceleration field `g` (m/s², applied to nodes with `w > 0` only):
///
/// ```text
/// v ← v / (1 + dt w b0) + dt (g + w f)
/// ```
///
/// The damping is backward Euler on the starting velocity (stable for any `b0`); the
/// force impulse is added after it. Damping the force impulse too, as in
/// `(v + dt (g + w f)) / (1 + dt w b0)`, would make a node whose load is carried by a
/// constraint settle short, at `1 / (1 + dt w b0)` of the true deflection: the
/// damping would act on a velocity that the constraint then cancels. Nodes with
/// `w = 0` keep their velocity.
pub fn predict_velocities_reference(
    v: &mut [f32],
    w: &[f32],
    b0: &[f32],
    f: &[f32],
    g: [f32; 3],
    dt: f32,
) {
    for (((vi, fi), &wi), &bi) in v.chunks_exact_mut(3).zip(f.chunks_exact(3)).zip(w).zip(b0) {
        if wi > 0.0 {
            let keep = 1.0 / (1.0 + dt * wi * bi);
            for ((vc, fc), gc) in vi.iter_mut().zip(fi).zip(g) {
                *vc = *vc * keep + dt * (gc + wi * fc);
            }
        }
    }
}

/// Position prediction: `x_prev ← x`, then `x ← x + dt v` for nodes with `w > 0` (the
/// plain-loop reference of [`predict_positions`]).
pub fn predict_positions_reference(
    x: &mut [f32],
    x_prev: &mut [f32],
    v: &[f32],
    w: &[f32],
    dt: f32,
) {
    x_prev.copy_from_slice(x);
    for ((xi, vi), &wi) in x.chunks_exact_mut(3).zip(v.chunks_exact(3)).zip(w) {
        if wi > 0.0 {
            for (xc, vc) in xi.iter_mut().zip(vi) {
                *xc += dt * vc;
            }
        }
    }
}

/// Velocity update at the end of a substep (the plain-loop reference of
/// [`update_velocities`]).
///
/// Nodes with `w > 0` keep their predicted velocity plus the constraint correction:
/// `v += (x − x_pred) / dt`, which equals `(x − x_prev) / dt` in exact arithmetic but,
/// unlike it, does not lose the velocity to cancellation in `f32` when `dt` is small
/// (a node no constraint moved keeps its velocity bit for bit). Nodes with `w = 0`
/// (pinned, kinematic) get `v = (x − x_prev) / dt`.
pub fn update_velocities_reference(
    x: &[f32],
    x_prev: &[f32],
    x_pred: &[f32],
    w: &[f32],
    v: &mut [f32],
    dt: f32,
) {
    let inv = 1.0 / dt;
    for (k, vk) in v.iter_mut().enumerate() {
        *vk = if w[k / 3] > 0.0 {
            *vk + (x[k] - x_pred[k]) * inv
        } else {
            (x[k] - x_prev[k]) * inv
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn law_is_c1_and_odd() {
        let (k1, k2) = (2.0e5_f32, 40.0_f32);
        let es = (k2 / (3.0 * k1)).sqrt();
        let h = es * 1e-3;
        let below = elastic_force(es - h, k1, k2);
        let above = elastic_force(es + h, k1, k2);
        let at = elastic_force(es, k1, k2);
        assert!((above - below) / (2.0 * h) - k2 < 0.01 * k2);
        assert!((at - k1 * es * es * es).abs() < 1e-6 * at);
        for e in [-3.0 * es, -0.5 * es, 0.2 * es, 4.0 * es] {
            assert_eq!(elastic_force(-e, k1, k2), -elastic_force(e, k1, k2));
        }
    }
}
