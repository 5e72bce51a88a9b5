//! Strain limits and distance constraints (the spring constraints): one sweep over
//! their colours, forward or backward.

use super::*;

/// Strain limits in colour order, as the kernels read them.
#[derive(Debug)]
pub struct StrainSet<'a> {
    /// First node of each edge.
    pub a: &'a [u32],
    /// Second node.
    pub b: &'a [u32],
    /// Rest length (m).
    pub rest: &'a [f32],
    /// Stretch limit `s⁺`.
    pub max_stretch: &'a [f32],
    /// Compression limit `s⁻`.
    pub max_compression: &'a [f32],
    /// Compliance α.
    pub alpha: &'a [f32],
    /// Damping β.
    pub beta: &'a [f32],
    /// Inverse mass of each limit's first node (1/kg), copied per limit.
    pub wa: &'a [f32],
    /// Inverse mass of each limit's second node (1/kg).
    pub wb: &'a [f32],
    /// Colour ranges.
    pub colours: &'a [u32],
    /// First colour whose constraints may share nodes (projected one at a time).
    pub serial_from: usize,
    /// Sweep the colours last to first, and the overflow colour's constraints last to
    /// first: the reverse of the forward sweep. A forward sweep followed by a backward
    /// one is a symmetric Gauss–Seidel sweep (the core crate's
    /// `constraints::spring_constraint` says why the springs need one). Constraints
    /// within a colour share no node, so their order there does not change a bit.
    pub backward: bool,
}

/// A block of up to eight projected strain limits (see [`TetOut`]); `active` is 0
/// for a lane whose edge is inside its band (nothing to write).
#[derive(Clone, Copy, Debug, Default)]
pub struct StrainOut {
    xi: [[f32; 3]; 8],
    xj: [[f32; 3]; 8],
    imp: [[f32; 3]; 8],
    lam: [f32; 8],
    active: [bool; 8],
    /// Least slack of the block's limits (see [`project_strain_limits`]).
    slack: f32,
}

/// One chunk of strain limits solved in lanes: the end positions at the chunk's start,
/// the unit direction `n`, the inverse masses the set gives the ends, the increment
/// `dl` actually applied (after the sign clamp) and the new multiplier `lam`, and
/// which lanes are active. Shared by the Gauss–Seidel and the Jacobi kernels.
pub(crate) struct StrainSolved<L: Lanes> {
    pub(crate) xi: V3<L>,
    pub(crate) xj: V3<L>,
    pub(crate) n: V3<L>,
    pub(crate) wi: L,
    pub(crate) wj: L,
    pub(crate) dl: L,
    pub(crate) lam: L,
    pub(crate) active: L::Mask,
}

/// The first half of a strain-limit solve: lengths, multipliers and which lanes are
/// active (see [`strain_solve`]).
pub(crate) struct StrainHead<L: Lanes> {
    pub(crate) xi: V3<L>,
    pub(crate) xj: V3<L>,
    pub(crate) d: V3<L>,
    pub(crate) l: L,
    pub(crate) lam: L,
    pub(crate) upper: L::Mask,
    pub(crate) active: L::Mask,
    pub(crate) bound: L,
}

/// Gather the `count <= L::N` limits at `start` and decide which are active (past a
/// bound or holding a multiplier; in the bilateral form every edge of nonzero length);
/// `slack` is lowered to the least slack of the lanes (`−∞` in the bilateral form).
#[inline(always)]
pub(crate) fn strain_head<L: Lanes, const BI: bool>(
    ro: &ReadState<'_>,
    set: &StrainSet<'_>,
    lambdas: &[f32],
    start: usize,
    count: usize,
    slack: &mut f32,
) -> StrainHead<L> {
    let s = |q| lane_index(start, count, q);
    let x = ro.x;
    let xi = V3::<L>::gather(x, |q| set.a[s(q)] as usize);
    let xj = V3::<L>::gather(x, |q| set.b[s(q)] as usize);
    let d = xj.minus(xi);
    let l = d.dot(d).sqrt();
    let zero = L::splat(0.0);
    let l0 = L::load(set.rest, start, count);
    let one = L::splat(1.0);
    let lam = L::load(lambdas, start, count);
    let nonzero = L::splat(f32::MIN_POSITIVE).lt(l);
    let (upper, active, bound) = if BI {
        // Always active (a block is never skipped), towards the rest length.
        *slack = f32::NEG_INFINITY;
        (nonzero, nonzero, l0)
    } else {
        let hi = (one + L::load(set.max_stretch, start, count)) * l0;
        let lo = (one - L::load(set.max_compression, start, count)) * l0;
        let upper = L::or(hi.lt(l), lam.lt(zero));
        let lower = L::or(l.lt(lo), zero.lt(lam));
        let active = L::and(nonzero, L::or(upper, lower));
        // Slack: how far the edge is inside its band (−∞ when active or holding a
        // multiplier); a minimum, so exact and the same in any order.
        let band = (hi - l).min_(l - lo);
        let lanes = L::select(L::or(upper, lower), L::splat(f32::NEG_INFINITY), band).to_lanes();
        for &v in &lanes[..count] {
            *slack = slack.min(v);
        }
        (upper, active, L::select(upper, hi, lo))
    };
    StrainHead {
        xi,
        xj,
        d,
        l,
        lam,
        upper,
        active,
        bound,
    }
}

/// Solve the `count <= L::N` limits at `start` from the positions in `ro`; `None` when
/// no lane is active. `slack` is lowered to the least slack of the lanes (`−∞` in the
/// bilateral form).
///
/// `BI`: the bilateral distance form (see [`project_distances`]): every edge of
/// nonzero length is active with the target length `l0`, and the multiplier is not
/// clamped; the bands and the slack are not used.
#[inline(always)]
pub(crate) fn strain_solve<L: Lanes, const BI: bool>(
    ro: &ReadState<'_>,
    set: &StrainSet<'_>,
    lambdas: &[f32],
    k: &SubstepConstants,
    start: usize,
    count: usize,
    slack: &mut f32,
) -> Option<StrainSolved<L>> {
    let s = |q| lane_index(start, count, q);
    let StrainHead {
        xi,
        xj,
        d,
        l,
        lam,
        upper,
        active,
        bound,
    } = strain_head::<L, BI>(ro, set, lambdas, start, count, slack);
    let zero = L::splat(0.0);
    if !L::any(active) {
        return None;
    }
    let n = V3(d.0 / l, d.1 / l, d.2 / l);
    let wi = L::load(set.wa, start, count);
    let wj = L::load(set.wb, start, count);
    let alpha = L::load(set.alpha, start, count);
    let beta = L::load(set.beta, start, count);
    let at = alpha * L::splat(k.inv_dt2);
    let gamma = alpha * beta / L::splat(k.dt);
    let damped = zero.lt(gamma);
    let gdx = if L::any(damped) {
        let pi = V3::<L>::gather(ro.x_prev, |q| set.a[s(q)] as usize);
        let pj = V3::<L>::gather(ro.x_prev, |q| set.b[s(q)] as usize);
        L::select(damped, n.dot(xj.minus(pj).minus(xi.minus(pi))), zero)
    } else {
        zero
    };
    let dl = xpbd_delta_lanes(l - bound, lam, wi + wj, at, gamma, gdx);
    let sum = lam + dl;
    let (new_lam, dl) = if BI {
        (sum, dl)
    } else {
        let new_lam = L::select(upper, sum.min_(zero), sum.max_(zero));
        (new_lam, new_lam - lam)
    };
    Some(StrainSolved {
        xi,
        xj,
        n,
        wi,
        wj,
        dl,
        lam: new_lam,
        active,
    })
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn strain_compute<L: Lanes, const BI: bool>(
    ro: &ReadState<'_>,
    set: &StrainSet<'_>,
    lambdas: &[f32],
    k: &SubstepConstants,
    start: usize,
    count: usize,
    out: &mut StrainOut,
    lane0: usize,
) {
    let Some(StrainSolved {
        xi,
        xj,
        n,
        wi,
        wj,
        dl,
        lam: new_lam,
        active,
    }) = strain_solve::<L, BI>(ro, set, lambdas, k, start, count, &mut out.slack)
    else {
        out.active[lane0..lane0 + count].fill(false);
        return;
    };
    let (zero, one) = (L::splat(0.0), L::splat(1.0));
    let act = L::select(active, one, zero).to_lanes();
    for (o, &a) in out.active[lane0..lane0 + count].iter_mut().zip(&act) {
        *o = a != 0.0;
    }
    put(&mut out.lam[lane0..], &new_lam.to_lanes(), count);
    put(
        &mut out.xi[lane0..],
        &xi.minus(n.scale(wi * dl)).unpack(),
        count,
    );
    put(
        &mut out.xj[lane0..],
        &xj.plus(n.scale(wj * dl)).unpack(),
        count,
    );
    if ro.record {
        put(&mut out.imp[lane0..], &n.scale(dl).unpack(), count);
    }
}

#[inline(always)]
pub(crate) fn strain_block<L: Lanes, const BI: bool>(
    ro: &ReadState<'_>,
    set: &StrainSet<'_>,
    lambdas: &[f32],
    k: &SubstepConstants,
    start: usize,
    count: usize,
    out: &mut StrainOut,
) {
    let mut s = 0;
    while s < count {
        let n = L::N.min(count - s);
        strain_compute::<L, BI>(ro, set, lambdas, k, start + s, n, out, s);
        s += n;
    }
}

#[inline(always)]
/// Write a computed block back; returns the largest squared distance from
/// `reference` of a node it moved (0 when it moved none).
pub(crate) fn strain_write(
    out: &StrainOut,
    st: &mut ProjectState<'_>,
    set: &StrainSet<'_>,
    lambdas: &mut [f32],
    start: usize,
    count: usize,
    reference: &[f32],
) -> f32 {
    let record = !st.imp.is_empty();
    let mut moved = 0.0_f32;
    let mut dist2 = |i: usize, p: &[f32; 3]| {
        let d = [
            p[0] - reference[3 * i],
            p[1] - reference[3 * i + 1],
            p[2] - reference[3 * i + 2],
        ];
        moved = moved.max(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    };
    for q in 0..count {
        if !out.active[q] {
            continue;
        }
        let (i, j) = (set.a[start + q] as usize, set.b[start + q] as usize);
        lambdas[start + q] = out.lam[q];
        if st.w[i] > 0.0 {
            st.x[3 * i..3 * i + 3].copy_from_slice(&out.xi[q]);
            if !reference.is_empty() {
                dist2(i, &out.xi[q]);
            }
        }
        if st.w[j] > 0.0 {
            st.x[3 * j..3 * j + 3].copy_from_slice(&out.xj[q]);
            if !reference.is_empty() {
                dist2(j, &out.xj[q]);
            }
        }
        if record {
            for (c, dc) in out.imp[q].iter().enumerate() {
                st.imp[3 * i + c] -= dc;
                st.imp[3 * j + c] += dc;
            }
        }
    }
    moved
}

/// The per-block slack bookkeeping of a strain-limit sweep (see
/// [`project_strain_limits`]).
#[derive(Debug)]
pub struct Slack<'a> {
    /// Positions at the substep's first sweep (packed), the reference all moves are
    /// measured from.
    pub reference: &'a [f32],
    /// One entry per limit; a block's entry (at its first limit) holds a lower bound of
    /// its slack at the reference positions.
    pub slack: &'a mut [f32],
    /// Record the slacks (the first sweep) rather than skip by them.
    pub record: bool,
    /// Farthest any node is from the reference at the sweep's start (m): 0 for the
    /// first sweep; the sweep keeps it up to date as it moves nodes.
    pub moved: f32,
    /// Rounding margin (m) added to every skip test.
    pub eps: f32,
}

// Kept out of line: inlined into the engine's `StrainLimits::project`, where both the
// bilateral and the one-sided instantiation sit side by side, the spring constraints'
// sweep ran 10 % slower in constraint mode (BENCHMARKS.md, 2026-12-24 afternoon).
#[inline(never)]
pub(crate) fn project_strain_limits_impl<L: Lanes, const BI: bool>(
    st: &mut ProjectState<'_>,
    set: &StrainSet<'_>,
    lambdas: &mut [f32],
    k: &SubstepConstants,
    scratch: &mut Vec<StrainOut>,
    sl: &mut Slack<'_>,
    min: usize,
) {
    use rayon::prelude::*;
    let fresh = StrainOut {
        slack: f32::INFINITY,
        ..StrainOut::default()
    };
    let reference = sl.reference;
    let colours = set.colours.len().saturating_sub(1);
    for step in 0..colours {
        let ci = if set.backward {
            colours - 1 - step
        } else {
            step
        };
        let (lo, hi) = (set.colours[ci] as usize, set.colours[ci + 1] as usize);
        if !colour_taken(ci, hi - lo, set.serial_from, min) {
            continue;
        }
        // Within a colour no block moves another's nodes: the bound at the colour's
        // start holds for all of its blocks.
        let bound = 2.0 * sl.moved + sl.eps;
        let skip = |slack: &[f32], start: usize| !sl.record && slack[start] > bound;
        let mut moved2 = sl.moved * sl.moved;
        if ci >= set.serial_from {
            // The overflow colour may share nodes: one constraint at a time, the bound
            // kept up to date after each.
            for j in 0..hi - lo {
                let start = if set.backward { hi - 1 - j } else { lo + j };
                let bound = 2.0 * moved2.sqrt() + sl.eps;
                if !sl.record && sl.slack[start] > bound {
                    continue;
                }
                let mut out = fresh;
                let ro = st.view();
                strain_block::<f32, BI>(&ro, set, lambdas, k, start, 1, &mut out);
                let m = strain_write(&out, st, set, lambdas, start, 1, reference);
                if sl.record {
                    sl.slack[start] = out.slack - 2.0 * moved2.sqrt();
                }
                moved2 = moved2.max(m);
            }
            sl.moved = moved2.sqrt();
            continue;
        }
        if hi - lo >= PARALLEL_COLOUR {
            let blocks = (hi - lo).div_ceil(8);
            if scratch.len() < blocks {
                scratch.resize(blocks, fresh);
            }
            let ro = st.view();
            let lam: &[f32] = lambdas;
            let slk: &[f32] = sl.slack;
            scratch[..blocks]
                .par_iter_mut()
                .with_min_len(16)
                .enumerate()
                .for_each(|(b, out)| {
                    let start = lo + 8 * b;
                    *out = fresh;
                    if !skip(slk, start) {
                        strain_block::<L, BI>(&ro, set, lam, k, start, 8.min(hi - start), out);
                    }
                });
            for (b, out) in scratch[..blocks].iter().enumerate() {
                let start = lo + 8 * b;
                if skip(sl.slack, start) {
                    continue;
                }
                let m = strain_write(out, st, set, lambdas, start, 8.min(hi - start), reference);
                if sl.record {
                    sl.slack[start] = out.slack - 2.0 * sl.moved;
                }
                moved2 = moved2.max(m);
            }
            sl.moved = moved2.sqrt();
            continue;
        }
        let mut start = lo;
        while start < hi {
            let count = 8.min(hi - start);
            if !skip(sl.slack, start) {
                let mut out = fresh;
                let ro = st.view();
                strain_block::<L, BI>(&ro, set, lambdas, k, start, count, &mut out);
                let m = strain_write(&out, st, set, lambdas, start, count, reference);
                if sl.record {
                    sl.slack[start] = out.slack - 2.0 * sl.moved;
                }
                moved2 = moved2.max(m);
            }
            start += count;
        }
        sl.moved = moved2.sqrt();
    }
}

/// One Gauss–Seidel sweep of strain limits (unilateral bounds on edge length, the
/// multiplier clamped to its sign; the maths is in the core crate's
/// `constraints::strain_limit`) in colour order; `scratch` as for [`project_tets`].
///
/// The limits are taken in blocks of eight (fewer at the end of a colour). A block's
/// *slack* is how far its limits' lengths are inside their bands,
/// `min(l_max − l, l − l_min)` over the block, or `−∞` if one of them is active or
/// holds a multiplier. The recording sweep (the substep's first) projects every
/// block and stores, for each, its slack less twice the farthest any node had then
/// moved from the reference positions — a lower bound of its slack at the reference.
/// An edge's length changes by at most the sum of its two nodes' moves, so in a later
/// sweep a block whose bound exceeds twice the farthest move so far (plus the rounding
/// margin) cannot hold an active limit and is skipped: exactly the result of
/// projecting it. The sweep tracks the farthest move as it writes (colour by colour;
/// within a colour no block moves another's nodes), so the skips do not depend on the
/// width or the thread split.
///
/// Only the colours of at least `min_colour` limits are taken (`0`: every colour, the
/// overflow colour included; the rest are left for a Jacobi pass, see
/// [`crate::jacobi`]); the slack bookkeeping covers the blocks it projects. `L` is the
/// lane width (`f32` or [`f32x8`](crate::f32x8): the same bits).
pub fn project_strain_limits<L: Lanes>(
    st: &mut ProjectState<'_>,
    set: &StrainSet<'_>,
    lambdas: &mut [f32],
    k: &SubstepConstants,
    scratch: &mut Vec<StrainOut>,
    slack: &mut Slack<'_>,
    min_colour: usize,
) {
    project_strain_limits_impl::<L, false>(st, set, lambdas, k, scratch, slack, min_colour);
}

/// One Gauss–Seidel sweep of bilateral compliant distance constraints
/// `C = |x_b − x_a| − l0` (the core crate's spring constraints) over a [`StrainSet`]
/// in colour order: the strain-limit projection with every edge of nonzero length
/// active and its multiplier free of sign (a strain limit with zero bands clamps the
/// multiplier to the sign of the side it is on, which would cut a damping force that
/// opposes the elastic one). `max_stretch` and `max_compression` are not read. The
/// slack bookkeeping is kept (nothing is ever skipped: every block's slack is `−∞`);
/// pass a [`Slack`] with `record: true`. `min_colour` and `L` as for
/// [`project_strain_limits`].
pub fn project_distances<L: Lanes>(
    st: &mut ProjectState<'_>,
    set: &StrainSet<'_>,
    lambdas: &mut [f32],
    k: &SubstepConstants,
    scratch: &mut Vec<StrainOut>,
    slack: &mut Slack<'_>,
    min_colour: usize,
) {
    project_strain_limits_impl::<L, true>(st, set, lambdas, k, scratch, slack, min_colour);
}
