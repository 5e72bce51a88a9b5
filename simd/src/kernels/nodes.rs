//! Per-node passes: the prediction's factors, the prediction of velocities and
//! positions, the velocity update.

use super::*;

/// Per-component node factors of the prediction for substep `dt`, expanded so the
/// integration kernels stream over packed `x, y, z` arrays: for component `k` of node
/// `i = k / 3` with inverse mass `w` and damping `b0`,
/// `keep[k] = 1 / (1 + dt w b0)`, `w3[k] = w`, `g3[k] = g[k % 3]` for movable nodes
/// (`w > 0`), and `keep = 1, w3 = 0, g3 = 0` for the others.
pub fn node_factors(
    w: &[f32],
    b0: &[f32],
    g: [f32; 3],
    dt: f32,
    keep: &mut [f32],
    w3: &mut [f32],
    g3: &mut [f32],
) {
    for (i, (&wi, &bi)) in w.iter().zip(b0).enumerate() {
        let moving = wi > 0.0;
        let kp = if moving {
            1.0 / (1.0 + dt * wi * bi)
        } else {
            1.0
        };
        for c in 0..3 {
            keep[3 * i + c] = kp;
            w3[3 * i + c] = if moving { wi } else { 0.0 };
            g3[3 * i + c] = if moving { g[c] } else { 0.0 };
        }
    }
}

#[inline(always)]
pub(crate) fn store<L: Lanes>(out: &mut [f32], start: usize, count: usize, v: L) {
    put(&mut out[start..], &v.to_lanes(), count);
}

pub(crate) fn predict_velocities_impl<L: Lanes>(
    v: &mut [f32],
    f: &[f32],
    keep: &[f32],
    w3: &[f32],
    g3: &[f32],
    dt: f32,
) {
    let n = v.len();
    let (zero, dtl) = (L::splat(0.0), L::splat(dt));
    let mut s = 0;
    while s < n {
        let c = L::N.min(n - s);
        let vv = L::load(v, s, c);
        let w = L::load(w3, s, c);
        let new = vv * L::load(keep, s, c) + dtl * (L::load(g3, s, c) + w * L::load(f, s, c));
        store(v, s, c, L::select(zero.lt(w), new, vv));
        s += c;
    }
}

/// Velocity prediction `v ← v / (1 + dt w b0) + dt (g + w f)` on movable nodes, over
/// packed arrays with the factors of [`node_factors`]; the same numbers as
/// [`crate::predict_velocities_reference`]. Elementwise, so split in fixed blocks
/// across the pool when long (the same bits). `L` is the lane width (`f32` or
/// [`f32x8`](crate::f32x8): the same bits).
pub fn predict_velocities<L: Lanes>(
    v: &mut [f32],
    f: &[f32],
    keep: &[f32],
    w3: &[f32],
    g3: &[f32],
    dt: f32,
) {
    use rayon::prelude::*;
    let b = 3 * PARALLEL_BLOCK;
    if v.len() >= 3 * PARALLEL_ARRAY {
        v.par_chunks_mut(b).enumerate().for_each(|(k, vc)| {
            let r = k * b..k * b + vc.len();
            predict_velocities_impl::<L>(
                vc,
                &f[r.clone()],
                &keep[r.clone()],
                &w3[r.clone()],
                &g3[r],
                dt,
            );
        });
    } else {
        predict_velocities_impl::<L>(v, f, keep, w3, g3, dt);
    }
}

pub(crate) fn predict_positions_impl<L: Lanes>(
    x: &mut [f32],
    x_prev: &mut [f32],
    v: &[f32],
    w3: &[f32],
    dt: f32,
) {
    x_prev.copy_from_slice(x);
    let n = x.len();
    let (zero, dtl) = (L::splat(0.0), L::splat(dt));
    let mut s = 0;
    while s < n {
        let c = L::N.min(n - s);
        let xx = L::load(x, s, c);
        let new = xx + dtl * L::load(v, s, c);
        store(x, s, c, L::select(zero.lt(L::load(w3, s, c)), new, xx));
        s += c;
    }
}

/// Position prediction `x_prev ← x`, `x ← x + dt v` on movable nodes (`w3 > 0`); the
/// same numbers as [`crate::predict_positions_reference`]. Split in fixed blocks across
/// the pool when long. `L` is the lane width (`f32` or [`f32x8`](crate::f32x8): the same bits).
pub fn predict_positions<L: Lanes>(
    x: &mut [f32],
    x_prev: &mut [f32],
    v: &[f32],
    w3: &[f32],
    dt: f32,
) {
    use rayon::prelude::*;
    let b = 3 * PARALLEL_BLOCK;
    if x.len() >= 3 * PARALLEL_ARRAY {
        x.par_chunks_mut(b)
            .zip(x_prev.par_chunks_mut(b))
            .enumerate()
            .for_each(|(k, (xc, pc))| {
                let r = k * b..k * b + xc.len();
                predict_positions_impl::<L>(xc, pc, &v[r.clone()], &w3[r], dt);
            });
    } else {
        predict_positions_impl::<L>(x, x_prev, v, w3, dt);
    }
}

pub(crate) fn update_velocities_impl<L: Lanes>(
    x: &[f32],
    x_prev: &[f32],
    x_pred: &[f32],
    w3: &[f32],
    v: &mut [f32],
    dt: f32,
) {
    let n = v.len();
    let (zero, inv) = (L::splat(0.0), L::splat(1.0 / dt));
    let mut s = 0;
    while s < n {
        let c = L::N.min(n - s);
        let xx = L::load(x, s, c);
        let moving = L::load(v, s, c) + (xx - L::load(x_pred, s, c)) * inv;
        let fixed = (xx - L::load(x_prev, s, c)) * inv;
        store(
            v,
            s,
            c,
            L::select(zero.lt(L::load(w3, s, c)), moving, fixed),
        );
        s += c;
    }
}

/// End-of-substep velocities: `v + (x − x_pred) / dt` on movable nodes,
/// `(x − x_prev) / dt` on the others; the same numbers as
/// [`crate::update_velocities_reference`]. Split in fixed blocks across the pool when
/// long. `L` is the lane width (`f32` or [`f32x8`](crate::f32x8): the same bits).
pub fn update_velocities<L: Lanes>(
    x: &[f32],
    x_prev: &[f32],
    x_pred: &[f32],
    w3: &[f32],
    v: &mut [f32],
    dt: f32,
) {
    use rayon::prelude::*;
    let b = 3 * PARALLEL_BLOCK;
    if v.len() >= 3 * PARALLEL_ARRAY {
        v.par_chunks_mut(b).enumerate().for_each(|(k, vc)| {
            let r = k * b..k * b + vc.len();
            update_velocities_impl::<L>(
                &x[r.clone()],
                &x_prev[r.clone()],
                &x_pred[r.clone()],
                &w3[r],
                vc,
                dt,
            );
        });
    } else {
        update_velocities_impl::<L>(x, x_prev, x_pred, w3, v, dt);
    }
}
