//! The spring pass: the law's force per spring, in lanes.

use super::*;

/// The cubic-then-linear law over lanes; equal to [`crate::elastic_force`] on every
/// lane (all three branches are evaluated and the right one selected).
#[inline(always)]
pub fn elastic_force_lanes<L: Lanes>(e: L, k1: L, k2: L) -> L {
    let zero = L::splat(0.0);
    let lin = k2 * e;
    let cub = k1 * e * e * e;
    let es = (k2 / (L::splat(3.0) * k1)).sqrt();
    let a = e.abs();
    let tail = (k1 * es * es * es + k2 * (a - es)).copysign(e);
    let both = L::select(a.le(es), cub, tail);
    L::select(k1.le(zero), lin, L::select(k2.le(zero), cub, both))
}

#[inline(always)]
pub(crate) fn spring_chunk<L: Lanes>(
    x: &[f32],
    v: &[f32],
    p: &SpringParams<'_>,
    dashpot: bool,
    start: usize,
    count: usize,
    out: &mut [f32],
) {
    let s = |k| lane_index(start, count, k);
    let xi = V3::<L>::gather(x, |k| p.a[s(k)] as usize);
    let xj = V3::<L>::gather(x, |k| p.b[s(k)] as usize);
    let d = xj.minus(xi);
    let l = d.dot(d).sqrt();
    let valid = L::splat(f32::MIN_POSITIVE).lt(l);
    let n = V3(d.0 / l, d.1 / l, d.2 / l);
    let e = l - L::load(p.rest, start, count);
    let mut f = elastic_force_lanes(e, L::load(p.k1, start, count), L::load(p.k2, start, count));
    if dashpot {
        let vi = V3::<L>::gather(v, |k| p.a[s(k)] as usize);
        let vj = V3::<L>::gather(v, |k| p.b[s(k)] as usize);
        f = f + L::load(p.b1, start, count) * vj.minus(vi).dot(n);
    }
    let f = L::select(valid, f, L::splat(0.0));
    // A zero-length spring has n = NaN; its force is 0, not NaN · 0.
    let zero = L::splat(0.0);
    let fv = V3(
        L::select(valid, n.0 * f, zero),
        L::select(valid, n.1 * f, zero),
        L::select(valid, n.2 * f, zero),
    );
    store_packed(out, start, count, fv);
}

/// Springs (or nodes) per parallel task in the per-spring and per-node passes; arrays
/// shorter than [`PARALLEL_ARRAY`] run on the calling thread. Results do not depend
/// on either: every element is computed on its own.
pub const PARALLEL_BLOCK: usize = 1024;
/// Shortest array split across threads.
pub const PARALLEL_ARRAY: usize = 8192;

/// `p` restricted to springs `lo..hi`.
pub(crate) fn sub_params<'a>(p: &SpringParams<'a>, lo: usize, hi: usize) -> SpringParams<'a> {
    let cut = |v: &'a [f32]| if v.is_empty() { v } else { &v[lo..hi] };
    SpringParams {
        a: &p.a[lo..hi],
        b: &p.b[lo..hi],
        rest: cut(p.rest),
        k1: cut(p.k1),
        k2: cut(p.k2),
        b1: cut(p.b1),
    }
}

/// Per-spring force on each spring's first node (N), packed `x, y, z` per spring into
/// `out` (`3 × springs` values): the cubic-then-linear law plus, when `dashpot`, the
/// `b1` dashpot; 0 for a zero-length spring. `L` is the lane width (`f32` or
/// [`f32x8`](crate::f32x8): the same bits). Sum the result per node with [`gather_per_node`].
pub fn per_spring_forces<L: Lanes>(
    x: &[f32],
    v: &[f32],
    p: &SpringParams<'_>,
    dashpot: bool,
    out: &mut [f32],
) {
    use rayon::prelude::*;
    let n = p.a.len();
    if n >= PARALLEL_ARRAY {
        out[..3 * n]
            .par_chunks_mut(3 * PARALLEL_BLOCK)
            .enumerate()
            .for_each(|(b, o)| {
                let lo = b * PARALLEL_BLOCK;
                let sp = sub_params(p, lo, lo + o.len() / 3);
                per_spring_forces::<L>(x, v, &sp, dashpot, o);
            });
        return;
    }
    let mut start = 0;
    while start < n {
        let count = L::N.min(n - start);
        spring_chunk::<L>(x, v, p, dashpot, start, count, out);
        start += count;
    }
}
