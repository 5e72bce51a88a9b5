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
pub(crate) fn gather_range(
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
pub(crate) fn store_packed<L: Lanes>(out: &mut [f32], start: usize, count: usize, v: V3<L>) {
    let u = v.unpack();
    for (k, uk) in u.iter().enumerate().take(count) {
        out[3 * (start + k)..3 * (start + k) + 3].copy_from_slice(uk);
    }
}

mod nodes;
mod springs;
mod strain;
mod tets;

pub use nodes::*;
pub use springs::*;
pub use strain::*;
pub use tets::*;
