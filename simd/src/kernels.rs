//! The hot kernels, each written once over [`Lanes`] and public as that generic
//! function: the lane width is the type parameter, `f32` (one element at a time, the
//! scalar twin) or [`f32x8`](crate::f32x8) (eight per instruction, the SIMD twin), e.g.
//! `project_tets::<f32>(…)` and `project_tets::<f32x8>(…)`. The two give bit-identical
//! results (see [`crate::lanes`]).
//!
//! | kernel | what it does |
//! |---|---|
//! | [`per_spring_forces`] | the spring law per spring, into a per-spring buffer |
//! | [`project_tets`] | a Gauss–Seidel sweep of tet-volume constraints over the colours of at least `min_colour` |
//! | [`project_strain_limits`] | the same for strain limits, with the slack shortcut |
//! | [`project_distances`] | the same for bilateral distance constraints (spring constraints) |
//! | [`predict_velocities`], [`predict_positions`] | the prediction over packed arrays |
//! | [`update_velocities`] | the end-of-substep velocity update |
//!
//! Around them, width-free helpers: [`gather_per_node`] (per-spring values summed per
//! node), [`node_factors`] (the prediction's per-component factors), [`sum_shares`].
//! The Jacobi passes are in [`crate::jacobi`], the contact sweeps in
//! [`crate::contacts`], the colouring in [`crate::colouring`], all with the same
//! convention.
//!
//! # Chunks and padding lanes
//! A kernel walks its elements in chunks of `L::N` (1 or 8). A chunk shorter than
//! `L::N` — the tail of an array or of a colour — fills its padding lanes with a copy
//! of its first element: they compute finite, meaningless values that are never
//! written anywhere, so a padding lane is an exact no-op.
//!
//! # Colours
//! The constraint kernels ([`project_tets`], [`project_strain_limits`],
//! [`project_distances`]) receive their constraints sorted by colour (see
//! [`crate::Colouring`]), with `colours[c]..colours[c + 1]` the range of colour `c`:
//! no two constraints of a colour share a node. A chunk's lanes therefore touch
//! distinct nodes, so the chunk's corrections can be computed together from the
//! positions gathered at its start and written back lane by lane; the result equals
//! projecting the chunk's constraints one after the other (Gauss–Seidel in colour
//! order), which is what the scalar width does.
//!
//! # Per-element results gathered per node
//! Spring forces are computed per spring into a buffer ([`per_spring_forces`])
//! and then summed per node through a [`NodeAdjacency`] (a CSR list of each node's springs) by
//! [`gather_per_node`]: no scatter, no atomics, a fixed summation order per node, so
//! the sums do not depend on how the springs are split into chunks or across threads.

use crate::lanes::{Lanes, V3};
use crate::{SpringParams, SubstepConstants};

/// Which nodes each spring touches, inverted: for every node, its springs.
///
/// Entry `e` of `entries` (for `offsets[i] <= e < offsets[i + 1]`) names a spring of
/// node `i`: the spring index in the low 31 bits, and the top bit set when `i` is the
/// spring's second node `b` (whose share is the negated per-spring value).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct NodeAdjacency {
    /// Start of each node's entries; `n + 1` values.
    pub offsets: Vec<u32>,
    /// Spring index with the second-node flag in bit 31.
    pub entries: Vec<u32>,
}

/// Bit 31 of a [`NodeAdjacency`] entry: the node is the spring's second endpoint.
pub const SECOND_NODE: u32 = 1 << 31;

impl NodeAdjacency {
    /// The adjacency of `n` nodes and the springs `a[s]`–`b[s]`; within a node the
    /// springs are in increasing index order.
    ///
    /// # Panics
    /// If a spring names a node `>= n` or there are `2³¹` springs or more.
    #[must_use]
    pub fn build(n: usize, a: &[u32], b: &[u32]) -> Self {
        let mut adjacency = Self::default();
        adjacency.rebuild(n, a, b, &mut Vec::new());
        adjacency
    }

    /// [`NodeAdjacency::build`] into `self`, reusing its storage and `fill` (scratch):
    /// once the sizes have been reached it allocates nothing.
    ///
    /// # Panics
    /// As [`NodeAdjacency::build`].
    pub fn rebuild(&mut self, n: usize, a: &[u32], b: &[u32], fill: &mut Vec<u32>) {
        assert!(a.len() < SECOND_NODE as usize, "too many springs");
        let counts = &mut self.offsets;
        counts.clear();
        counts.resize(n + 1, 0);
        for (&i, &j) in a.iter().zip(b) {
            counts[i as usize + 1] += 1;
            counts[j as usize + 1] += 1;
        }
        for k in 0..n {
            counts[k + 1] += counts[k];
        }
        fill.clone_from(counts);
        let entries = &mut self.entries;
        entries.clear();
        entries.resize(2 * a.len(), 0);
        for (s, (&i, &j)) in a.iter().zip(b).enumerate() {
            entries[fill[i as usize] as usize] = s as u32;
            fill[i as usize] += 1;
            entries[fill[j as usize] as usize] = s as u32 | SECOND_NODE;
            fill[j as usize] += 1;
        }
    }

    /// Number of nodes.
    #[must_use]
    pub fn nodes(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
}

/// `out[i] = base[i] + Σ ± per_spring[s]` over node `i`'s springs (`+` at the first
/// node, `−` at the second), packed `x, y, z`; `base` empty means zero. Summed in
/// adjacency order, the same for every kernel width and thread split.
pub fn gather_per_node(adj: &NodeAdjacency, per_spring: &[f32], base: &[f32], out: &mut [f32]) {
    use rayon::prelude::*;
    let n = adj.nodes();
    if n >= PARALLEL_ARRAY {
        out[..3 * n]
            .par_chunks_mut(3 * PARALLEL_BLOCK)
            .enumerate()
            .for_each(|(b, o)| gather_range(adj, per_spring, base, b * PARALLEL_BLOCK, o));
    } else {
        gather_range(adj, per_spring, base, 0, &mut out[..3 * n]);
    }
}

/// [`gather_per_node`] for the nodes `first..first + out.len() / 3`.
fn gather_range(
    adj: &NodeAdjacency,
    per_spring: &[f32],
    base: &[f32],
    first: usize,
    out: &mut [f32],
) {
    for (r, o) in out.chunks_exact_mut(3).enumerate() {
        let i = first + r;
        let (lo, hi) = (adj.offsets[i] as usize, adj.offsets[i + 1] as usize);
        let b = if base.is_empty() {
            [0.0f32; 3]
        } else {
            [base[3 * i], base[3 * i + 1], base[3 * i + 2]]
        };
        let acc = sum_shares(&adj.entries[lo..hi], per_spring, b);
        o.copy_from_slice(&acc);
    }
}

/// `base + Σ ±per_spring[s]` over the adjacency `entries` of one node: the
/// entries at even positions summed into one accumulator and those at odd positions
/// into another (two dependency chains instead of one), then `base + (even + odd)`.
/// A fixed order, so the same bits for any caller.
#[inline]
#[must_use]
pub fn sum_shares(entries: &[u32], per_spring: &[f32], base: [f32; 3]) -> [f32; 3] {
    let share = |e: u32| {
        let s = (e & !SECOND_NODE) as usize;
        // The second node's share is the negation: flip the sign bit, no branch.
        let flip = e & SECOND_NODE;
        let f = &per_spring[3 * s..3 * s + 3];
        [
            f32::from_bits(f[0].to_bits() ^ flip),
            f32::from_bits(f[1].to_bits() ^ flip),
            f32::from_bits(f[2].to_bits() ^ flip),
        ]
    };
    let (mut even, mut odd) = ([0.0f32; 3], [0.0f32; 3]);
    let mut pairs = entries.chunks_exact(2);
    for p in &mut pairs {
        let (a, b) = (share(p[0]), share(p[1]));
        for c in 0..3 {
            even[c] += a[c];
            odd[c] += b[c];
        }
    }
    if let [last] = pairs.remainder() {
        let a = share(*last);
        for c in 0..3 {
            even[c] += a[c];
        }
    }
    [
        base[0] + (even[0] + odd[0]),
        base[1] + (even[1] + odd[1]),
        base[2] + (even[2] + odd[2]),
    ]
}

/// `dst[q] = src[q]` for `q < count`, element by element (a variable-length
/// `copy_from_slice` of a few bytes would call `memcpy`).
#[inline(always)]
pub(crate) fn put<T: Copy>(dst: &mut [T], src: &[T], count: usize) {
    for (d, s) in dst.iter_mut().zip(src).take(count) {
        *d = *s;
    }
}

/// The lane's element index: `start + k`, or `start` for a padding lane.
#[inline(always)]
pub(crate) fn lane_index(start: usize, count: usize, k: usize) -> usize {
    start + if k < count { k } else { 0 }
}

/// Store lanes `0..count` of `v` into the per-element packed buffer at `start`.
#[inline(always)]
fn store_packed<L: Lanes>(out: &mut [f32], start: usize, count: usize, v: V3<L>) {
    let u = v.unpack();
    for (k, uk) in u.iter().enumerate().take(count) {
        out[3 * (start + k)..3 * (start + k) + 3].copy_from_slice(uk);
    }
}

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
fn spring_chunk<L: Lanes>(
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
fn sub_params<'a>(p: &SpringParams<'a>, lo: usize, hi: usize) -> SpringParams<'a> {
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
fn xpbd_delta_lanes<L: Lanes>(c: L, lambda: L, wgrad2: L, at: L, gamma: L, gdx: L) -> L {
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
fn tet_compute<L: Lanes>(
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
fn tet_block<L: Lanes>(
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
fn tet_write(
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
fn colour_taken(ci: usize, len: usize, serial_from: usize, min: usize) -> bool {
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
fn strain_compute<L: Lanes, const BI: bool>(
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
fn strain_block<L: Lanes, const BI: bool>(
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
fn strain_write(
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

fn project_strain_limits_impl<L: Lanes, const BI: bool>(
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
fn store<L: Lanes>(out: &mut [f32], start: usize, count: usize, v: L) {
    put(&mut out[start..], &v.to_lanes(), count);
}

fn predict_velocities_impl<L: Lanes>(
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

fn predict_positions_impl<L: Lanes>(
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

fn update_velocities_impl<L: Lanes>(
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
