//! Tet-volume constraints: one Gauss–Seidel sweep over their colours, and the shared
//! XPBD pieces of a projection ([`ProjectState`]).

use super::*;

/// Tet-volume constraints in colour order, as the kernels read them.
#[derive(Debug)]
pub struct TetSet<'a> {
    /// Corners of each tet.
    pub tets: &'a [[u32; 4]],
    /// Rest `6 V0` (m³).
    pub rest_6v: &'a [f32],
    /// Compliance α.
    pub alpha: &'a [f32],
    /// Damping β.
    pub beta: &'a [f32],
    /// Inverse mass of each tet's corner `k` (1/kg), `w[k][t]`: the node's, copied per
    /// tet so that the lanes load them in one go.
    pub w: [&'a [f32]; 4],
    /// Colour ranges: colour `c` is `colours[c]..colours[c + 1]`.
    pub colours: &'a [u32],
    /// First colour whose constraints may share nodes (projected one at a time).
    pub serial_from: usize,
}

/// Positions, previous positions, inverse masses and the impulse recorder of a
/// projection (all packed `x, y, z` per node except `w`, one per node; `imp` empty
/// records nothing).
#[derive(Debug)]
pub struct ProjectState<'a> {
    /// Positions (m), updated in place.
    pub x: &'a mut [f32],
    /// Positions at the substep's start (m).
    pub x_prev: &'a [f32],
    /// Inverse masses (1/kg).
    pub w: &'a [f32],
    /// Impulse recorder (`∇C Δλ` per node) or empty.
    pub imp: &'a mut [f32],
}

/// XPBD increment over lanes (see the core crate's `xpbd_delta`): 0 where the
/// denominator is not positive.
#[inline(always)]
pub(crate) fn xpbd_delta_lanes<L: Lanes>(c: L, lambda: L, wgrad2: L, at: L, gamma: L, gdx: L) -> L {
    let den = (L::splat(1.0) + gamma) * wgrad2 + at;
    let num = -c - at * lambda - gamma * gdx;
    L::select(
        L::splat(f32::MIN_POSITIVE).lt(den),
        num / den,
        L::splat(0.0),
    )
}

/// A block of up to eight projected tets: the corners' new positions, the impulse
/// increments `∇C Δλ` and the new multipliers, lane by lane, computed from the
/// positions at the block's start and written back afterwards.
#[derive(Clone, Copy, Debug, Default)]
pub struct TetOut {
    x: [[[f32; 3]; 8]; 4],
    imp: [[[f32; 3]; 8]; 4],
    lam: [f32; 8],
}

/// One chunk of tets solved in lanes: the corners' positions `p` at the chunk's start,
/// the gradients `g`, the inverse masses `w` the set gives the corners, the multiplier
/// increment `dl` and the new multiplier `lam`. Shared by the Gauss–Seidel and the
/// Jacobi kernels (which differ only in what they do with it).
pub(crate) struct TetSolved<L> {
    pub(crate) p: [V3<L>; 4],
    pub(crate) g: [V3<L>; 4],
    pub(crate) w: [L; 4],
    pub(crate) dl: L,
    pub(crate) lam: L,
}

/// Solve the `count <= L::N` tets at `start` from the positions in `ro` (padding lanes
/// repeat the tet at `start`).
#[inline(always)]
pub(crate) fn tet_solve<L: Lanes>(
    ro: &ReadState<'_>,
    set: &TetSet<'_>,
    lambdas: &[f32],
    k: &SubstepConstants,
    start: usize,
    count: usize,
) -> TetSolved<L> {
    let t = |q| lane_index(start, count, q);
    let id = |q: usize, c: usize| set.tets[t(q)][c] as usize;
    let x = ro.x;
    let p = [
        V3::<L>::gather(x, |q| id(q, 0)),
        V3::<L>::gather(x, |q| id(q, 1)),
        V3::<L>::gather(x, |q| id(q, 2)),
        V3::<L>::gather(x, |q| id(q, 3)),
    ];
    let (e1, e2, e3) = (p[1].minus(p[0]), p[2].minus(p[0]), p[3].minus(p[0]));
    let g1 = e2.cross(e3);
    let g2 = e3.cross(e1);
    let g3 = e1.cross(e2);
    let g = [g1.plus(g2).plus(g3).negated(), g1, g2, g3];
    let v6 = e1.dot(g1);
    let w = [
        L::load(set.w[0], start, count),
        L::load(set.w[1], start, count),
        L::load(set.w[2], start, count),
        L::load(set.w[3], start, count),
    ];
    let wg2 = w[0] * g[0].dot(g[0])
        + w[1] * g[1].dot(g[1])
        + w[2] * g[2].dot(g[2])
        + w[3] * g[3].dot(g[3]);
    let alpha = L::load(set.alpha, start, count);
    let beta = L::load(set.beta, start, count);
    let at = alpha * L::splat(k.inv_dt2);
    let gamma = alpha * beta / L::splat(k.dt);
    let zero = L::splat(0.0);
    let damped = zero.lt(gamma);
    let gdx = if L::any(damped) {
        let mut s = zero;
        for (c, (gc, pc)) in g.iter().zip(&p).enumerate() {
            let xp = V3::<L>::gather(ro.x_prev, |q| id(q, c));
            s = s + gc.dot(pc.minus(xp));
        }
        L::select(damped, s, zero)
    } else {
        zero
    };
    let lam = L::load(lambdas, start, count);
    let c = v6 - L::load(set.rest_6v, start, count);
    let dl = xpbd_delta_lanes(c, lam, wg2, at, gamma, gdx);
    TetSolved {
        p,
        g,
        w,
        dl,
        lam: lam + dl,
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn tet_compute<L: Lanes>(
    ro: &ReadState<'_>,
    set: &TetSet<'_>,
    lambdas: &[f32],
    k: &SubstepConstants,
    start: usize,
    count: usize,
    out: &mut TetOut,
    lane0: usize,
) {
    let TetSolved { p, g, w, dl, lam } = tet_solve::<L>(ro, set, lambdas, k, start, count);
    let new_lam = lam.to_lanes();
    put(&mut out.lam[lane0..], &new_lam, count);
    for c in 0..4 {
        let xn = p[c].plus(g[c].scale(w[c] * dl)).unpack();
        put(&mut out.x[c][lane0..], &xn, count);
        if ro.record {
            let gi = g[c].scale(dl).unpack();
            put(&mut out.imp[c][lane0..], &gi, count);
        }
    }
}

/// Compute the block of `count <= 8` tets at `start` with lanes of `L`.
#[inline(always)]
pub(crate) fn tet_block<L: Lanes>(
    ro: &ReadState<'_>,
    set: &TetSet<'_>,
    lambdas: &[f32],
    k: &SubstepConstants,
    start: usize,
    count: usize,
    out: &mut TetOut,
) {
    let mut s = 0;
    while s < count {
        let n = L::N.min(count - s);
        tet_compute::<L>(ro, set, lambdas, k, start + s, n, out, s);
        s += n;
    }
}

/// Write a computed block back: positions of movable corners, multipliers, impulses.
#[inline(always)]
pub(crate) fn tet_write(
    out: &TetOut,
    st: &mut ProjectState<'_>,
    set: &TetSet<'_>,
    lambdas: &mut [f32],
    start: usize,
    count: usize,
) {
    put(&mut lambdas[start..], &out.lam, count);
    let record = !st.imp.is_empty();
    for q in 0..count {
        let tet = set.tets[start + q];
        for (c, &i) in tet.iter().enumerate() {
            let i = i as usize;
            if st.w[i] > 0.0 {
                st.x[3 * i..3 * i + 3].copy_from_slice(&out.x[c][q]);
            }
            if record {
                let d = out.imp[c][q];
                st.imp[3 * i] += d[0];
                st.imp[3 * i + 1] += d[1];
                st.imp[3 * i + 2] += d[2];
            }
        }
    }
}

impl ProjectState<'_> {
    /// The read-only view the compute phase works from.
    #[inline(always)]
    pub(crate) fn view(&self) -> ReadState<'_> {
        ReadState {
            x: self.x,
            x_prev: self.x_prev,
            record: !self.imp.is_empty(),
        }
    }
}

/// Read-only view of a projection's state (what the compute phase may see).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ReadState<'a> {
    pub(crate) x: &'a [f32],
    pub(crate) x_prev: &'a [f32],
    pub(crate) record: bool,
}

/// Colours at least this long are computed block-parallel (rayon) before being
/// written back in order; shorter ones block by block on the calling thread. Either
/// way the result is the same bits: within a colour no two constraints share a node.
pub const PARALLEL_COLOUR: usize = 2048;

/// Whether colour `ci` (`len` constraints) is projected by a Gauss–Seidel sweep that
/// takes the colours of at least `min` constraints (`min = 0`: every colour, the
/// overflow colour included; `min > 0`: the overflow colour never).
#[inline(always)]
pub(crate) fn colour_taken(ci: usize, len: usize, serial_from: usize, min: usize) -> bool {
    min == 0 || (ci < serial_from && len >= min)
}

/// One Gauss–Seidel sweep of tet-volume constraints `C = 6V − 6V0` in colour order
/// (the maths is in the core crate's `constraints::tet_volume`), over the colours of at
/// least `min_colour` tets: `min_colour = 0` is the whole sweep, the overflow colour
/// included; a larger one leaves the overflow colour and the shorter colours for a
/// Jacobi pass (see [`crate::jacobi`]). `scratch` holds the blocks of a colour computed
/// in parallel (see [`PARALLEL_COLOUR`]); it grows once and is reused. `L` is the lane
/// width (`f32` or [`f32x8`](crate::f32x8): the same bits).
pub fn project_tets<L: Lanes>(
    st: &mut ProjectState<'_>,
    set: &TetSet<'_>,
    lambdas: &mut [f32],
    k: &SubstepConstants,
    scratch: &mut Vec<TetOut>,
    min_colour: usize,
) {
    use rayon::prelude::*;
    for (ci, c) in set.colours.windows(2).enumerate() {
        let (lo, hi) = (c[0] as usize, c[1] as usize);
        if !colour_taken(ci, hi - lo, set.serial_from, min_colour) {
            continue;
        }
        let mut out = TetOut::default();
        if ci >= set.serial_from {
            // The overflow colour may share nodes: one constraint at a time.
            for start in lo..hi {
                let ro = st.view();
                tet_block::<f32>(&ro, set, lambdas, k, start, 1, &mut out);
                tet_write(&out, st, set, lambdas, start, 1);
            }
            continue;
        }
        if hi - lo >= PARALLEL_COLOUR {
            let blocks = (hi - lo).div_ceil(8);
            if scratch.len() < blocks {
                scratch.resize(blocks, TetOut::default());
            }
            let ro = st.view();
            let lam: &[f32] = lambdas;
            scratch[..blocks]
                .par_iter_mut()
                .with_min_len(8)
                .enumerate()
                .for_each(|(b, out)| {
                    let start = lo + 8 * b;
                    tet_block::<L>(&ro, set, lam, k, start, 8.min(hi - start), out);
                });
            for (b, out) in scratch[..blocks].iter().enumerate() {
                let start = lo + 8 * b;
                tet_write(out, st, set, lambdas, start, 8.min(hi - start));
            }
            continue;
        }
        let mut start = lo;
        while start < hi {
            let count = 8.min(hi - start);
            let ro = st.view();
            tet_block::<L>(&ro, set, lambdas, k, start, count, &mut out);
            tet_write(&out, st, set, lambdas, start, count);
            start += count;
        }
    }
}
