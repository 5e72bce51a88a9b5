//! Jacobi passes over tet volumes, strain limits and distance constraints: every
//! constraint of a pass is solved from the same positions, and each node then moves by
//! the mean of the corrections its constraints computed for it.
//!
//! # The update
//! A pass takes a set `P` of constraints of one kind (all of an island's constraints of
//! that kind, or the short colours and the overflow colour of a hybrid sweep) and the
//! positions `x` at its start. Let `n_k` be the number of constraints of `P` acting on
//! node `k`: for tets and distance constraints, which always act, its degree in the
//! pass (fixed by the plan); for strain limits, those at `k` that are active at the
//! pass's start (past a bound or holding a multiplier), counted afresh in every pass
//! (an inactive limit pushes nothing, and counting the dozen or so slack limits at a
//! node would shrink an active one's step as much). Each constraint `c ∈ P` is
//! solved with its nodes' masses *split* among the constraints that act on them, i.e.
//! with the inverse masses `n_k w_k`:
//!
//! ```text
//! Δλ_c = (−C_c(x) − α̃ λ_c − γ ∇C_c·(x − x_prev)) / ((1 + γ) Σ_k n_k w_k |∇_k C_c|² + α̃)
//! λ_c ← λ_c + Δλ_c                      (clamped to its sign for a strain limit)
//! δ_{c,k} = n_k w_k ∇_k C_c Δλ_c        (the correction c computes for node k)
//! x_k ← x_k + (1 / n_k) Σ_{c ∋ k} δ_{c,k}  = x_k + w_k Σ_{c ∋ k} ∇_k C_c Δλ_c
//! ```
//!
//! The node moves by the average of its corrections, as in the constraint averaging of
//! Macklin et al. ("Unified particle physics for real-time applications", 2014); the
//! split masses (Tonge et al.'s "mass splitting", 2012) make that average equal to the
//! plain sum of the impulses `∇_k C_c Δλ_c` times `w_k`. This is what keeps the
//! multipliers consistent with the positions: over a substep the node has moved by
//! `w_k Σ_c ∇_k C_c λ_c`, as in Gauss–Seidel, so the fixed point `C + α̃ λ = 0` (with
//! damping, `C + α̃ λ + γ ∇C·(x − x_prev) = 0`) is the one Gauss–Seidel converges to,
//! and the recorded impulses `Σ_c ∇_k C_c Δλ_c` are exactly the pushes that moved the
//! nodes (and, at a node that cannot move, the reaction it carries). Averaging with the
//! unsplit masses instead would leave each `λ` up to `n_k` times the push that actually
//! moved its nodes: a compliant constraint would settle as if `n` times softer.
//!
//! The pass is a convergent iteration on the multipliers: with `J` the constraints'
//! gradients and `W` the inverse masses, `J W Jᵀ ⪯ diag(Σ_k n_k w_k |∇_k C_c|²)` (for
//! the gradients `v_c` at one node, `|Σ_c y_c v_c|² ≤ n_k Σ_c y_c² |v_c|²`), so the
//! split-mass denominator never under-estimates the coupling, and the update never
//! overshoots the linearised problem. It converges more slowly per pass than
//! Gauss–Seidel, by a factor of about the node degree where the constraints pull the same
//! way.
//!
//! # Layout, lanes and threads
//! A [`JacobiPlan`] (made once per constraint set and subset) cuts the pass into
//! *pieces* of at most [`JACOBI_PIECE`] consecutive constraints, and gives every
//! constraint fixed *slots* in a scratch buffer: four (one per corner) for a tet, one
//! for an edge (the impulse on its second node; the first gets its negation). Phase 1
//! solves the pieces, eight constraints per instruction with the lane width `f32x8` or one
//! at a time with `f32` (the same IEEE operations per lane; padding lanes compute
//! on a copy of a chunk's first constraint and write nothing), writing each
//! constraint's new multiplier and slot impulses and nothing else: no constraint sees
//! another's correction, so no colouring is needed. (A strain-limit pass first finds
//! every limit's activity, in lanes, sums it per node and sets the split masses; a
//! chunk of limits none of which is active then skips its solve.) Phase 2 writes the
//! multipliers back. Phase 3 sums each touched node's slots through a CSR list (node → its slots,
//! in increasing slot order, summed by [`crate::kernels::sum_shares`]) and moves the
//! node. The pieces and the CSR order depend only on the constraints, so the result is
//! the same bits for either width and any thread count: phase 1 (and the activity
//! pass) runs its pieces on the rayon pool when the pass holds at least
//! [`PARALLEL_COLOUR`] constraints, phase 3 (and the activity sums) takes blocks of
//! [`PARALLEL_BLOCK`] nodes in parallel when it touches at least [`PARALLEL_ARRAY`]
//! nodes; neither changes a bit.
//!
//! The passes, generic over the lane width as the kernels of [`crate::kernels`] are:
//! [`jacobi_tets`], [`jacobi_strain_limits`], [`jacobi_distances`] (e.g.
//! `jacobi_tets::<f32x8>(…)`).

use crate::kernels::{
    put, strain_head, strain_solve, sum_shares, tet_solve, ProjectState, ReadState, StrainSet,
    TetSet, PARALLEL_ARRAY, PARALLEL_BLOCK, PARALLEL_COLOUR, SECOND_NODE,
};
use crate::lanes::{Lanes, V3};
use crate::SubstepConstants;
use std::ops::Range;

/// Most constraints in one piece of a Jacobi pass (a multiple of eight, so that only a
/// piece's last chunk can be short).
pub const JACOBI_PIECE: usize = 256;

/// The fixed layout of one Jacobi pass (see the module docs): its pieces, the slots of
/// its constraints, the nodes it touches with their slots, and the split inverse masses.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JacobiPlan {
    /// Pieces `[lo, hi)` of constraint indices (into the whole set), in order; piece
    /// `p`'s constraint `lo + q` owns the slots from `slots_per × (p × JACOBI_PIECE + q)`.
    pub pieces: Vec<[u32; 2]>,
    /// Slots per constraint: 4 for tets (one per corner), 1 for edges.
    pub slots_per: usize,
    /// The nodes the pass touches, ascending.
    pub nodes: Vec<u32>,
    /// Start of each touched node's entries in `entries`; one more than `nodes`.
    pub offsets: Vec<u32>,
    /// Slot indices, per touched node in increasing order; [`SECOND_NODE`] set where
    /// the node takes the slot's negation (an edge's first node).
    pub entries: Vec<u32>,
    /// Split inverse masses `n_k w_k` of each constraint's corners with `n_k` the node's
    /// degree in the pass, `w[c][t]` (one entry per constraint of the whole set, 0
    /// outside the pass; unused corners empty).
    pub w: [Vec<f32>; 4],
    /// For edges, the index into `nodes` of each edge's first and second node
    /// (`u32::MAX` outside the pass), for the active counts of a strain-limit pass.
    /// Empty for tets.
    pub local: [Vec<u32>; 2],
    /// Constraints in the pass.
    pub len: usize,
}

impl JacobiPlan {
    /// The plan of a pass over the tets in `ranges` (indices into `tets`), for nodes
    /// `0..n` with inverse masses `w`.
    ///
    /// # Panics
    /// If a range or a tet's node is out of bounds.
    #[must_use]
    pub fn tets(n: usize, tets: &[[u32; 4]], w: &[f32], ranges: &[Range<usize>]) -> Self {
        Self::build(
            n,
            tets.len(),
            w,
            ranges,
            4,
            |t, c| tets[t][c],
            |s, c| 4 * s + c as u32,
        )
    }

    /// The plan of a pass over the edges `a[t]`–`b[t]` in `ranges`, for nodes `0..n`
    /// with inverse masses `w`.
    ///
    /// # Panics
    /// If a range or an edge's node is out of bounds.
    #[must_use]
    pub fn edges(n: usize, a: &[u32], b: &[u32], w: &[f32], ranges: &[Range<usize>]) -> Self {
        Self::build(
            n,
            a.len(),
            w,
            ranges,
            2,
            |t, c| if c == 0 { a[t] } else { b[t] },
            |s, c| if c == 0 { s | SECOND_NODE } else { s },
        )
    }

    /// Whether the pass holds no constraint.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn build(
        n: usize,
        total: usize,
        w: &[f32],
        ranges: &[Range<usize>],
        corners: usize,
        node: impl Fn(usize, usize) -> u32,
        entry: impl Fn(u32, usize) -> u32,
    ) -> Self {
        let mut pieces = Vec::new();
        for r in ranges {
            let mut lo = r.start;
            while lo < r.end {
                let hi = (lo + JACOBI_PIECE).min(r.end);
                pieces.push([lo as u32, hi as u32]);
                lo = hi;
            }
        }
        let mut degree = vec![0u32; n];
        for p in &pieces {
            for t in p[0] as usize..p[1] as usize {
                for c in 0..corners {
                    degree[node(t, c) as usize] += 1;
                }
            }
        }
        let nodes: Vec<u32> = (0..n as u32).filter(|&i| degree[i as usize] > 0).collect();
        let mut local = vec![u32::MAX; n];
        let mut offsets = Vec::with_capacity(nodes.len() + 1);
        offsets.push(0u32);
        for (r, &i) in nodes.iter().enumerate() {
            local[i as usize] = r as u32;
            offsets.push(offsets[r] + degree[i as usize]);
        }
        let mut fill: Vec<u32> = offsets[..nodes.len()].to_vec();
        let mut entries = vec![0u32; offsets[nodes.len()] as usize];
        let mut split: [Vec<f32>; 4] = Default::default();
        for s in split.iter_mut().take(corners) {
            *s = vec![0.0; total];
        }
        let slots_per = if corners == 4 { 4 } else { 1 };
        let mut ends: [Vec<u32>; 2] = Default::default();
        if corners == 2 {
            for e in &mut ends {
                *e = vec![u32::MAX; total];
            }
        }
        for (p, piece) in pieces.iter().enumerate() {
            for t in piece[0] as usize..piece[1] as usize {
                let s = (p * JACOBI_PIECE + t - piece[0] as usize) as u32;
                for (c, sc) in split.iter_mut().enumerate().take(corners) {
                    let i = node(t, c) as usize;
                    let r = local[i] as usize;
                    entries[fill[r] as usize] = entry(s, c);
                    fill[r] += 1;
                    sc[t] = degree[i] as f32 * w[i];
                    if let Some(e) = ends.get_mut(c).filter(|e| !e.is_empty()) {
                        e[t] = r as u32;
                    }
                }
            }
        }
        Self {
            local: ends,
            len: pieces.iter().map(|p| (p[1] - p[0]) as usize).sum(),
            pieces,
            slots_per,
            nodes,
            offsets,
            entries,
            w: split,
        }
    }
}

/// Scratch of a Jacobi pass (grows once, then reused).
#[derive(Clone, Debug, Default)]
pub struct JacobiScratch {
    /// The buffers of the three phases.
    pub pass: PassScratch,
    /// Strain limits: whether each slot's limit is active at the pass's start (1 or 0).
    pub active: Vec<f32>,
    /// Strain limits: the active limits at each touched node.
    pub counts: Vec<f32>,
    /// Strain limits: the split inverse masses of each limit's two nodes for this pass
    /// (indexed like the set).
    pub split: [Vec<f32>; 2],
}

/// The buffers of a pass's solve, multiplier and gather phases.
#[derive(Clone, Debug, Default)]
pub struct PassScratch {
    /// Slot impulses, packed `x, y, z` per slot.
    pub slots: Vec<f32>,
    /// New multipliers, [`JACOBI_PIECE`] per piece.
    pub lam: Vec<f32>,
    /// Per touched node sums (the parallel gather).
    pub sums: Vec<f32>,
}

/// Grow `v` to at least `n` entries (it never shrinks, so a warm pass allocates
/// nothing).
fn grow(v: &mut Vec<f32>, n: usize) {
    if v.len() < n {
        v.resize(n, 0.0);
    }
}

/// The three phases of a pass (see the module docs); `piece` solves the constraints
/// `lo..hi` into their slots and new multipliers.
fn run_pass<F>(
    st: &mut ProjectState<'_>,
    lambdas: &mut [f32],
    plan: &JacobiPlan,
    scratch: &mut PassScratch,
    piece: F,
) where
    F: Fn(&ReadState<'_>, &[f32], usize, &mut [f32], &mut [f32]) + Sync,
{
    use rayon::prelude::*;
    let np = plan.pieces.len();
    if np == 0 {
        return;
    }
    let per = 3 * plan.slots_per * JACOBI_PIECE;
    grow(&mut scratch.slots, np * per);
    grow(&mut scratch.lam, np * JACOBI_PIECE);
    {
        let ro = st.view();
        let lam_in: &[f32] = lambdas;
        let slots = &mut scratch.slots[..np * per];
        let lam = &mut scratch.lam[..np * JACOBI_PIECE];
        if plan.len >= PARALLEL_COLOUR && np > 1 {
            slots
                .par_chunks_mut(per)
                .zip(lam.par_chunks_mut(JACOBI_PIECE))
                .enumerate()
                .for_each(|(p, (s, l))| piece(&ro, lam_in, p, s, l));
        } else {
            for (p, (s, l)) in slots
                .chunks_mut(per)
                .zip(lam.chunks_mut(JACOBI_PIECE))
                .enumerate()
            {
                piece(&ro, lam_in, p, s, l);
            }
        }
    }
    for (p, l) in plan.pieces.iter().zip(scratch.lam.chunks(JACOBI_PIECE)) {
        let (lo, hi) = (p[0] as usize, p[1] as usize);
        lambdas[lo..hi].copy_from_slice(&l[..hi - lo]);
    }
    gather(plan, &scratch.slots, &mut scratch.sums, st);
}

/// `out[r] = Σ slot[e]` over each touched node's entries (their scalar values, sign
/// flags ignored), in fixed blocks across the pool when long.
fn sum_per_node(plan: &JacobiPlan, per_slot: &[f32], out: &mut [f32]) {
    use rayon::prelude::*;
    let one = |r: usize| {
        let (lo, hi) = (plan.offsets[r] as usize, plan.offsets[r + 1] as usize);
        plan.entries[lo..hi]
            .iter()
            .map(|&e| per_slot[(e & !SECOND_NODE) as usize])
            .fold(0.0f32, |a, b| a + b)
    };
    if out.len() >= PARALLEL_ARRAY {
        out.par_chunks_mut(PARALLEL_BLOCK)
            .enumerate()
            .for_each(|(b, o)| {
                for (q, v) in o.iter_mut().enumerate() {
                    *v = one(b * PARALLEL_BLOCK + q);
                }
            });
    } else {
        for (r, v) in out.iter_mut().enumerate() {
            *v = one(r);
        }
    }
}

/// Phase 3: every touched node moves by `w_k` times the sum of its slots, and records
/// that sum as its impulse.
fn gather(plan: &JacobiPlan, slots: &[f32], sums: &mut Vec<f32>, st: &mut ProjectState<'_>) {
    use rayon::prelude::*;
    let m = plan.nodes.len();
    let record = !st.imp.is_empty();
    let sum = |r: usize| {
        let (lo, hi) = (plan.offsets[r] as usize, plan.offsets[r + 1] as usize);
        sum_shares(&plan.entries[lo..hi], slots, [0.0; 3])
    };
    let mut apply = |i: usize, s: &[f32]| {
        let wi = st.w[i];
        if wi > 0.0 {
            for (x, d) in st.x[3 * i..3 * i + 3].iter_mut().zip(s) {
                *x += wi * d;
            }
        }
        if record {
            for (p, d) in st.imp[3 * i..3 * i + 3].iter_mut().zip(s) {
                *p += d;
            }
        }
    };
    if m >= PARALLEL_ARRAY {
        grow(sums, 3 * m);
        sums[..3 * m]
            .par_chunks_mut(3 * PARALLEL_BLOCK)
            .enumerate()
            .for_each(|(b, o)| {
                for (q, oq) in o.chunks_exact_mut(3).enumerate() {
                    oq.copy_from_slice(&sum(b * PARALLEL_BLOCK + q));
                }
            });
        for (r, &i) in plan.nodes.iter().enumerate() {
            apply(i as usize, &sums[3 * r..3 * r + 3]);
        }
    } else {
        for (r, &i) in plan.nodes.iter().enumerate() {
            apply(i as usize, &sum(r));
        }
    }
}

/// Solve the tets `lo..hi` (a piece) into their slots and new multipliers.
#[allow(clippy::too_many_arguments)]
fn tet_piece<L: Lanes>(
    ro: &ReadState<'_>,
    set: &TetSet<'_>,
    lambdas: &[f32],
    k: &SubstepConstants,
    lo: usize,
    hi: usize,
    slots: &mut [f32],
    lam: &mut [f32],
) {
    let mut start = lo;
    while start < hi {
        let count = L::N.min(hi - start);
        let s = tet_solve::<L>(ro, set, lambdas, k, start, count);
        let q0 = start - lo;
        put(&mut lam[q0..], &s.lam.to_lanes(), count);
        for c in 0..4 {
            let imp = s.g[c].scale(s.dl).unpack();
            for (q, v) in imp.iter().enumerate().take(count) {
                let o = 3 * (4 * (q0 + q) + c);
                slots[o..o + 3].copy_from_slice(v);
            }
        }
        start += count;
    }
}

/// One Jacobi pass over the tet-volume constraints of `plan` (made by
/// [`JacobiPlan::tets`] for `set.tets`; see the module docs). `set.w` is not read (the
/// plan's split masses are used), nor are the colours. `L` is the lane width (`f32` or
/// `f32x8`: the same bits).
pub fn jacobi_tets<L: Lanes>(
    st: &mut ProjectState<'_>,
    set: &TetSet<'_>,
    lambdas: &mut [f32],
    k: &SubstepConstants,
    plan: &JacobiPlan,
    scratch: &mut JacobiScratch,
) {
    if plan.is_empty() {
        return;
    }
    let split = TetSet {
        tets: set.tets,
        rest_6v: set.rest_6v,
        alpha: set.alpha,
        beta: set.beta,
        w: [&plan.w[0], &plan.w[1], &plan.w[2], &plan.w[3]],
        colours: set.colours,
        serial_from: set.serial_from,
    };
    run_pass(
        st,
        lambdas,
        plan,
        &mut scratch.pass,
        |ro, lam_in, p, s, l| {
            let [lo, hi] = plan.pieces[p].map(|v| v as usize);
            tet_piece::<L>(ro, &split, lam_in, k, lo, hi, s, l);
        },
    );
}

/// Solve the edges `lo..hi` (a piece) into their slots and new multipliers; an
/// inactive limit gives a zero impulse and keeps its multiplier. `active` (the piece's
/// activity flags, or empty) lets a chunk with no active limit skip the solve, which
/// would find the same.
#[allow(clippy::too_many_arguments)]
fn strain_piece<L: Lanes, const BI: bool>(
    ro: &ReadState<'_>,
    set: &StrainSet<'_>,
    lambdas: &[f32],
    k: &SubstepConstants,
    lo: usize,
    hi: usize,
    slots: &mut [f32],
    lam: &mut [f32],
    active: &[f32],
) {
    let mut start = lo;
    while start < hi {
        let count = L::N.min(hi - start);
        let q0 = start - lo;
        let mut slack = f32::INFINITY;
        let idle = !active.is_empty() && active[q0..q0 + count].iter().all(|&a| a == 0.0);
        let solved = if idle {
            None
        } else {
            strain_solve::<L, BI>(ro, set, lambdas, k, start, count, &mut slack)
        };
        match solved {
            None => {
                slots[3 * q0..3 * (q0 + count)].fill(0.0);
                lam[q0..q0 + count].copy_from_slice(&lambdas[start..start + count]);
            }
            Some(s) => {
                let zero = L::splat(0.0);
                let v = s.n.scale(s.dl);
                let v = V3(
                    L::select(s.active, v.0, zero),
                    L::select(s.active, v.1, zero),
                    L::select(s.active, v.2, zero),
                );
                let l = L::select(s.active, s.lam, L::load(lambdas, start, count));
                put(&mut lam[q0..], &l.to_lanes(), count);
                for (q, vq) in v.unpack().iter().enumerate().take(count) {
                    slots[3 * (q0 + q)..3 * (q0 + q) + 3].copy_from_slice(vq);
                }
            }
        }
        start += count;
    }
}

/// The activity of every limit of the pass at its start (1 or 0 per slot), the active
/// limits at every touched node, and the split masses they give each limit's ends.
fn strain_counts<L: Lanes>(
    st: &ProjectState<'_>,
    set: &StrainSet<'_>,
    lambdas: &[f32],
    plan: &JacobiPlan,
    scratch: &mut JacobiScratch,
) {
    use rayon::prelude::*;
    let np = plan.pieces.len();
    grow(&mut scratch.active, np * JACOBI_PIECE);
    let ro = st.view();
    let piece = |p: usize, act: &mut [f32]| {
        let [lo, hi] = plan.pieces[p].map(|v| v as usize);
        let mut start = lo;
        while start < hi {
            let count = L::N.min(hi - start);
            let mut slack = f32::INFINITY;
            let h = strain_head::<L, false>(&ro, set, lambdas, start, count, &mut slack);
            let flags = L::select(h.active, L::splat(1.0), L::splat(0.0)).to_lanes();
            put(&mut act[start - lo..], &flags, count);
            start += count;
        }
    };
    let active = &mut scratch.active[..np * JACOBI_PIECE];
    if plan.len >= PARALLEL_COLOUR && np > 1 {
        active
            .par_chunks_mut(JACOBI_PIECE)
            .enumerate()
            .for_each(|(p, a)| piece(p, a));
    } else {
        for (p, a) in active.chunks_mut(JACOBI_PIECE).enumerate() {
            piece(p, a);
        }
    }
    let m = plan.nodes.len();
    grow(&mut scratch.counts, m);
    sum_per_node(plan, &scratch.active, &mut scratch.counts[..m]);
    let len = set.a.len();
    let counts = &scratch.counts;
    let w = st.w;
    let [sa, sb] = &mut scratch.split;
    grow(sa, len);
    grow(sb, len);
    let ends = |t0: usize, oa: &mut [f32], ob: &mut [f32]| {
        for (q, (va, vb)) in oa.iter_mut().zip(ob.iter_mut()).enumerate() {
            let t = t0 + q;
            let (la, lb) = (plan.local[0][t], plan.local[1][t]);
            if la != u32::MAX {
                *va = counts[la as usize] * w[set.a[t] as usize];
                *vb = counts[lb as usize] * w[set.b[t] as usize];
            }
        }
    };
    if len >= PARALLEL_ARRAY {
        sa[..len]
            .par_chunks_mut(PARALLEL_BLOCK)
            .zip(sb[..len].par_chunks_mut(PARALLEL_BLOCK))
            .enumerate()
            .for_each(|(b, (oa, ob))| ends(b * PARALLEL_BLOCK, oa, ob));
    } else {
        ends(0, &mut sa[..len], &mut sb[..len]);
    }
}

fn jacobi_strain_impl<L: Lanes, const BI: bool>(
    st: &mut ProjectState<'_>,
    set: &StrainSet<'_>,
    lambdas: &mut [f32],
    k: &SubstepConstants,
    plan: &JacobiPlan,
    scratch: &mut JacobiScratch,
) {
    if plan.is_empty() {
        return;
    }
    // A strain limit's nodes are split among the limits active at them (counted afresh
    // for every pass); a distance constraint is always active, so the plan's degrees
    // are its counts.
    if !BI {
        strain_counts::<L>(st, set, lambdas, plan, scratch);
    }
    let (wa, wb, active): (&[f32], &[f32], &[f32]) = if BI {
        (&plan.w[0], &plan.w[1], &[])
    } else {
        (&scratch.split[0], &scratch.split[1], &scratch.active)
    };
    let split = StrainSet {
        a: set.a,
        b: set.b,
        rest: set.rest,
        max_stretch: set.max_stretch,
        max_compression: set.max_compression,
        alpha: set.alpha,
        beta: set.beta,
        wa,
        wb,
        colours: set.colours,
        serial_from: set.serial_from,
        backward: false,
    };
    run_pass(
        st,
        lambdas,
        plan,
        &mut scratch.pass,
        |ro, lam_in, p, s, l| {
            let [lo, hi] = plan.pieces[p].map(|v| v as usize);
            let act = if active.is_empty() {
                active
            } else {
                &active[p * JACOBI_PIECE..(p + 1) * JACOBI_PIECE]
            };
            strain_piece::<L, BI>(ro, &split, lam_in, k, lo, hi, s, l, act);
        },
    );
}

/// One Jacobi pass over the strain limits of `plan` (made by [`JacobiPlan::edges`] for
/// `set.a`, `set.b`; see the module docs): each limit solved as in
/// [`crate::project_strain_limits`] but with the split masses and from the positions at
/// the pass's start, its multiplier clamped to its sign. Nothing is skipped. `set.wa`,
/// `set.wb` and the colours are not read. `L` is the lane width (`f32` or `f32x8`: the
/// same bits).
pub fn jacobi_strain_limits<L: Lanes>(
    st: &mut ProjectState<'_>,
    set: &StrainSet<'_>,
    lambdas: &mut [f32],
    k: &SubstepConstants,
    plan: &JacobiPlan,
    scratch: &mut JacobiScratch,
) {
    jacobi_strain_impl::<L, false>(st, set, lambdas, k, plan, scratch);
}

/// One Jacobi pass over bilateral distance constraints (the bilateral form of
/// [`jacobi_strain_limits`], as [`crate::kernels::project_distances`] is of the
/// strain-limit sweep). `L` as for [`jacobi_strain_limits`].
pub fn jacobi_distances<L: Lanes>(
    st: &mut ProjectState<'_>,
    set: &StrainSet<'_>,
    lambdas: &mut [f32],
    k: &SubstepConstants,
    plan: &JacobiPlan,
    scratch: &mut JacobiScratch,
) {
    jacobi_strain_impl::<L, true>(st, set, lambdas, k, plan, scratch);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colouring::Colouring;
    use proptest::prelude::*;
    use wide::f32x8;

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// One range over all `len` constraints.
    fn whole(len: usize) -> Vec<Range<usize>> {
        std::iter::once(0..len).collect()
    }

    /// A constraint of the f64 reference: its nodes, gradients, value, compliance,
    /// damping and the sign its multiplier is clamped to (0: none; NaN: inactive).
    type Reference = (Vec<u32>, Vec<[f64; 3]>, f64, f64, f64, f64);

    const CST: SubstepConstants = SubstepConstants {
        dt: 1e-3,
        inv_dt2: 1e6,
    };

    /// The ranges a pass takes: everything, or (a hybrid's) the colours shorter than
    /// `min` and the overflow colour.
    fn ranges(col: &Colouring, len: usize, min: usize) -> Vec<Range<usize>> {
        if min == 0 {
            return whole(len);
        }
        col.colours
            .windows(2)
            .enumerate()
            .filter(|&(ci, c)| ci >= col.serial_from || ((c[1] - c[0]) as usize) < min)
            .map(|(_, c)| c[0] as usize..c[1] as usize)
            .collect()
    }

    struct Tets {
        tets: Vec<[u32; 4]>,
        rest: Vec<f32>,
        alpha: Vec<f32>,
        beta: Vec<f32>,
        col: Colouring,
    }

    impl Tets {
        fn new(raw: &[[u32; 4]], params: &[(f32, f32, f32)], n: usize, rest_scale: f32) -> Self {
            let m = raw.len();
            let col = Colouring::greedy(n, m, |e| &raw[e][..], 3);
            let tets: Vec<[u32; 4]> = col.order.iter().map(|&e| raw[e as usize]).collect();
            Self {
                tets,
                rest: (0..m).map(|t| params[t].0 * rest_scale).collect(),
                alpha: (0..m).map(|t| params[t].1).collect(),
                beta: (0..m).map(|t| params[t].2).collect(),
                col,
            }
        }

        fn set(&self) -> TetSet<'_> {
            TetSet {
                tets: &self.tets,
                rest_6v: &self.rest,
                alpha: &self.alpha,
                beta: &self.beta,
                w: [&[], &[], &[], &[]],
                colours: &self.col.colours,
                serial_from: self.col.serial_from,
            }
        }
    }

    /// `passes` Jacobi passes over the tets of `plan`: positions, impulses, multipliers.
    #[allow(clippy::too_many_arguments)]
    fn run_tets(
        t: &Tets,
        plan: &JacobiPlan,
        x: &[f32],
        xp: &[f32],
        w: &[f32],
        record: bool,
        simd: bool,
        passes: usize,
    ) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let (mut xx, mut lam) = (x.to_vec(), vec![0.0f32; t.tets.len()]);
        let mut imp = vec![0.0f32; if record { x.len() } else { 0 }];
        let mut scratch = JacobiScratch::default();
        for _ in 0..passes {
            let mut st = ProjectState {
                x: &mut xx,
                x_prev: xp,
                w,
                imp: &mut imp,
            };
            if simd {
                jacobi_tets::<f32x8>(&mut st, &t.set(), &mut lam, &CST, plan, &mut scratch);
            } else {
                jacobi_tets::<f32>(&mut st, &t.set(), &mut lam, &CST, plan, &mut scratch);
            }
        }
        (xx, imp, lam)
    }

    struct Edges {
        a: Vec<u32>,
        b: Vec<u32>,
        rest: Vec<f32>,
        smax: Vec<f32>,
        smin: Vec<f32>,
        alpha: Vec<f32>,
        beta: Vec<f32>,
        col: Colouring,
    }

    impl Edges {
        fn new(
            pairs: &[[u32; 2]],
            rest: impl Fn(usize, u32, u32) -> f32,
            params: &[(f32, f32, f32)],
            n: usize,
        ) -> Self {
            let m = pairs.len();
            let col = Colouring::greedy(n, m, |e| &pairs[e][..], 3);
            let a: Vec<u32> = col.order.iter().map(|&e| pairs[e as usize][0]).collect();
            let b: Vec<u32> = col.order.iter().map(|&e| pairs[e as usize][1]).collect();
            Self {
                rest: (0..m).map(|t| rest(t, a[t], b[t])).collect(),
                smax: vec![0.1; m],
                smin: vec![0.2; m],
                alpha: (0..m).map(|t| params[t].1).collect(),
                beta: (0..m).map(|t| params[t].2).collect(),
                a,
                b,
                col,
            }
        }

        fn set(&self) -> StrainSet<'_> {
            StrainSet {
                a: &self.a,
                b: &self.b,
                wa: &[],
                wb: &[],
                rest: &self.rest,
                max_stretch: &self.smax,
                max_compression: &self.smin,
                alpha: &self.alpha,
                beta: &self.beta,
                colours: &self.col.colours,
                serial_from: self.col.serial_from,
                backward: false,
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn run_edges(
        e: &Edges,
        plan: &JacobiPlan,
        x: &[f32],
        xp: &[f32],
        w: &[f32],
        record: bool,
        simd: bool,
        bilateral: bool,
        passes: usize,
    ) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let (mut xx, mut lam) = (x.to_vec(), vec![0.0f32; e.a.len()]);
        let mut imp = vec![0.0f32; if record { x.len() } else { 0 }];
        let mut scratch = JacobiScratch::default();
        for _ in 0..passes {
            let mut st = ProjectState {
                x: &mut xx,
                x_prev: xp,
                w,
                imp: &mut imp,
            };
            let (set, l, s) = (&e.set(), &mut lam, &mut scratch);
            match (simd, bilateral) {
                (false, false) => jacobi_strain_limits::<f32>(&mut st, set, l, &CST, plan, s),
                (true, false) => jacobi_strain_limits::<f32x8>(&mut st, set, l, &CST, plan, s),
                (false, true) => jacobi_distances::<f32>(&mut st, set, l, &CST, plan, s),
                (true, true) => jacobi_distances::<f32x8>(&mut st, set, l, &CST, plan, s),
            }
        }
        (xx, imp, lam)
    }

    fn to_bits3(r: &(Vec<f32>, Vec<f32>, Vec<f32>)) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
        (bits(&r.0), bits(&r.1), bits(&r.2))
    }

    fn positions(n: usize) -> impl Strategy<Value = Vec<f32>> {
        prop::collection::vec(-0.05f32..0.05, 3 * n)
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

        /// The eight-lane Jacobi kernels give the scalar twins' bits: positions,
        /// impulses and multipliers over three passes, for a whole set or a hybrid's
        /// short colours, with immovable nodes, damping, both strain-limit bounds and
        /// the bilateral form.
        #[test]
        fn jacobi_lanes_equal_scalar(
            x in positions(16),
            raw in prop::collection::vec([0u32..16, 0u32..16, 0u32..16, 0u32..16], 1..60),
            params in prop::collection::vec((0.5f32..1.5, prop_oneof![Just(0.0f32), 1e-9f32..1e-6],
                                             prop_oneof![Just(0.0f32), 0.0f32..10.0]), 60),
            w in prop::collection::vec(prop_oneof![Just(0.0f32), 1.0f32..1e4], 16),
            record in any::<bool>(), min in prop_oneof![Just(0usize), 1usize..12],
        ) {
            let n = 16;
            let xp: Vec<f32> = x.iter().map(|v| v * 0.9).collect();
            let t = Tets::new(&raw, &params, n, 1e-5);
            let plan = JacobiPlan::tets(n, &t.tets, &w, &ranges(&t.col, t.tets.len(), min));
            let s = run_tets(&t, &plan, &x, &xp, &w, record, false, 3);
            let v = run_tets(&t, &plan, &x, &xp, &w, record, true, 3);
            prop_assert_eq!(to_bits3(&s), to_bits3(&v));
            prop_assert!(s.0.iter().all(|p| p.is_finite()));

            let pairs: Vec<[u32; 2]> = raw.iter().map(|t| [t[0], t[1]]).collect();
            let e = Edges::new(&pairs, |k, _, _| params[k].0 * 0.05, &params, n);
            let plan = JacobiPlan::edges(n, &e.a, &e.b, &w, &ranges(&e.col, e.a.len(), min));
            for bilateral in [false, true] {
                let s = run_edges(&e, &plan, &x, &xp, &w, record, false, bilateral, 3);
                let v = run_edges(&e, &plan, &x, &xp, &w, record, true, bilateral, 3);
                prop_assert_eq!(to_bits3(&s), to_bits3(&v));
            }
        }

        /// One pass against the update written out again in f64 (mass-split
        /// denominator, every constraint from the starting positions, each node moved
        /// by `w` times its summed impulses), on jittered lattice positions.
        #[test]
        fn jacobi_pass_is_the_documented_update(
            jitter in prop::collection::vec(-0.002f32..0.002, 3 * 27),
            raw in prop::collection::vec([0u32..27, 0u32..27, 0u32..27, 0u32..27], 1..40),
            params in prop::collection::vec((0.5f32..1.5, prop_oneof![Just(0.0f32), 1e-12f32..1e-9],
                                             prop_oneof![Just(0.0f32), 0.0f32..100.0]), 40),
            w in prop::collection::vec(prop_oneof![Just(0.0f32), 100.0f32..1e4], 27),
            kind in 0usize..3,
        ) {
            let n = 27;
            let x: Vec<f32> = (0..3 * n)
                .map(|k| 0.01 * [(k / 3) % 3, (k / 9) % 3, k / 27][k % 3] as f32 + jitter[k])
                .collect();
            let xp: Vec<f32> = x.iter().map(|v| v * 0.99).collect();
            let p = |i: u32| [0, 1, 2].map(|c| f64::from(x[3 * i as usize + c]));
            let pp = |i: u32| [0, 1, 2].map(|c| f64::from(xp[3 * i as usize + c]));
            let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            let cross = |a: [f64; 3], b: [f64; 3]| {
                [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
            };
            let (at_s, dt) = (f64::from(CST.inv_dt2), f64::from(CST.dt));
            let mut imp = vec![0.0f64; 3 * n];
            let mut lam_ref = Vec::new();
            // Each constraint as (nodes, gradients, C, α, β, clamp sign (0: none)).
            let mut cons: Vec<Reference> = Vec::new();
            let got = if kind == 0 {
                let t = Tets::new(&raw, &params, n, 1e-6);
                for (k, tet) in t.tets.iter().enumerate() {
                    let q = tet.map(p);
                    let (e1, e2, e3) = (sub(q[1], q[0]), sub(q[2], q[0]), sub(q[3], q[0]));
                    let (g1, g2, g3) = (cross(e2, e3), cross(e3, e1), cross(e1, e2));
                    let g0 = [0, 1, 2].map(|c| -(g1[c] + g2[c] + g3[c]));
                    let c = dot(e1, g1) - f64::from(t.rest[k]);
                    cons.push((tet.to_vec(), vec![g0, g1, g2, g3], c,
                               f64::from(t.alpha[k]), f64::from(t.beta[k]), 0.0));
                }
                let plan = JacobiPlan::tets(n, &t.tets, &w, &whole(t.tets.len()));
                run_tets(&t, &plan, &x, &xp, &w, true, false, 1)
            } else {
                // Rest lengths making each limit clearly stretched, slack or compressed
                // (or, bilateral, pulled towards rest).
                let pairs: Vec<[u32; 2]> = raw.iter().filter(|t| t[0] != t[1]).map(|t| [t[0], t[1]]).collect();
                prop_assume!(!pairs.is_empty());
                let len = |a: u32, b: u32| dot(sub(p(b), p(a)), sub(p(b), p(a))).sqrt();
                let bilateral = kind == 2;
                // (Never exactly at rest: with an immovable pair and a tiny compliance
                // the update `−C / α̃` of `C ≈ 0` is all rounding.)
                let f = if bilateral { [0.5, 0.8, 2.0] } else { [0.5, 1.0, 2.0] };
                let e = Edges::new(&pairs, |k, a, b| (len(a, b) * f[k % 3]) as f32, &params, n);
                for k in 0..e.a.len() {
                    let (a, b) = (e.a[k], e.b[k]);
                    let d = sub(p(b), p(a));
                    let l = dot(d, d).sqrt();
                    let nn = d.map(|v| v / l);
                    let l0 = f64::from(e.rest[k]);
                    let (c, sign) = if bilateral {
                        (l - l0, 0.0)
                    } else if l > 1.1 * l0 {
                        (l - 1.1 * l0, -1.0)
                    } else if l < 0.8 * l0 {
                        (l - 0.8 * l0, 1.0)
                    } else {
                        (0.0, f64::NAN)
                    };
                    cons.push((vec![a, b], vec![nn.map(|v| -v), nn], c,
                               f64::from(e.alpha[k]), f64::from(e.beta[k]), sign));
                }
                let plan = JacobiPlan::edges(n, &e.a, &e.b, &w, &whole(e.a.len()));
                run_edges(&e, &plan, &x, &xp, &w, true, false, bilateral, 1)
            };
            // Each node's mass split among the constraints acting on it (a slack strain
            // limit does not).
            let mut degree = vec![0.0f64; n];
            for c in cons.iter().filter(|c| !c.5.is_nan()) {
                for &i in &c.0 {
                    degree[i as usize] += 1.0;
                }
            }
            for (nodes, g, c, alpha, beta, sign) in &cons {
                if sign.is_nan() {
                    lam_ref.push(0.0);
                    continue;
                }
                let wg2: f64 = nodes.iter().zip(g)
                    .map(|(&i, gk)| degree[i as usize] * f64::from(w[i as usize]) * dot(*gk, *gk)).sum();
                let gdx: f64 = nodes.iter().zip(g).map(|(&i, gk)| dot(*gk, sub(p(i), pp(i)))).sum();
                let (at, gamma) = (alpha * at_s, alpha * beta / dt);
                let den = (1.0 + gamma) * wg2 + at;
                let mut dl = if den > f64::from(f32::MIN_POSITIVE) { (-c - gamma * gdx) / den } else { 0.0 };
                if *sign < 0.0 { dl = dl.min(0.0) } else if *sign > 0.0 { dl = dl.max(0.0) }
                lam_ref.push(dl);
                for (&i, gk) in nodes.iter().zip(g) {
                    for k in 0..3 {
                        imp[3 * i as usize + k] += gk[k] * dl;
                    }
                }
            }
            let scale = imp.iter().map(|v| v.abs()).fold(1e-30, f64::max);
            let lscale = lam_ref.iter().map(|v: &f64| v.abs()).fold(1e-30, f64::max);
            for (i, &wi) in w.iter().enumerate() {
                for k in 0..3 {
                    let j = 3 * i + k;
                    let dx = f64::from(got.0[j]) - f64::from(x[j]);
                    let want = f64::from(wi) * imp[j];
                    prop_assert!((f64::from(got.1[j]) - imp[j]).abs() <= 1e-3 * scale,
                                 "impulse {}: {} vs {}", j, got.1[j], imp[j]);
                    prop_assert!((dx - want).abs() <= 1e-3 * scale * f64::from(wi) + 1e-7,
                                 "move {}: {} vs {}", j, dx, want);
                }
            }
            for (k, l) in lam_ref.iter().enumerate() {
                prop_assert!((f64::from(got.2[k]) - l).abs() <= 1e-3 * lscale, "λ {}: {} vs {}", k, got.2[k], l);
            }
        }
    }

    /// A pass long enough for both parallel phases (the pieces on the pool, the
    /// gather in blocks) gives the same bits on one and two threads and either width.
    #[test]
    fn long_passes_do_not_depend_on_threads() {
        let n = PARALLEL_ARRAY + 1000;
        let x: Vec<f32> = (0..3 * n)
            .map(|k| {
                0.01 * (k / 3) as f32 * [1.0, 0.3, -0.2][k % 3] + 1e-3 * ((k * 7919) % 13) as f32
            })
            .collect();
        let xp: Vec<f32> = x.iter().map(|v| v * 0.999).collect();
        let w: Vec<f32> = (0..n)
            .map(|i| if i % 97 == 0 { 0.0 } else { 1e3 })
            .collect();
        let raw: Vec<[u32; 4]> = (0..n as u32 - 3)
            .map(|i| [i, i + 1, i + 2, i + 3])
            .collect();
        let params: Vec<(f32, f32, f32)> = (0..n).map(|k| (1.0, 1e-9, (k % 3) as f32)).collect();
        let t = Tets::new(&raw, &params, n, 1e-6);
        let pairs: Vec<[u32; 2]> = (0..n as u32 - 1).map(|i| [i, i + 1]).collect();
        let e = Edges::new(&pairs, |k, _, _| 0.005 * (1 + k % 3) as f32, &params, n);
        let pool = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool")
        };
        for min in [0, usize::MAX] {
            let tp = JacobiPlan::tets(n, &t.tets, &w, &ranges(&t.col, t.tets.len(), min));
            let ep = JacobiPlan::edges(n, &e.a, &e.b, &w, &ranges(&e.col, e.a.len(), min));
            assert!(tp.len >= PARALLEL_COLOUR && tp.nodes.len() >= PARALLEL_ARRAY);
            assert!(ep.len >= PARALLEL_COLOUR && ep.nodes.len() >= PARALLEL_ARRAY);
            let all = |threads: usize, simd: bool| {
                pool(threads).install(|| {
                    let mut r = vec![to_bits3(&run_tets(&t, &tp, &x, &xp, &w, true, simd, 2))];
                    for bilateral in [false, true] {
                        r.push(to_bits3(&run_edges(
                            &e, &ep, &x, &xp, &w, true, simd, bilateral, 2,
                        )));
                    }
                    r
                })
            };
            let reference = all(1, false);
            assert_eq!(reference, all(2, false), "two threads, scalar");
            assert_eq!(reference, all(2, true), "two threads, eight lanes");
            assert_eq!(reference, all(1, true), "one thread, eight lanes");
        }
    }
}
