//! Implicit Euler by Newton's method ([`crate::SpringMode::Newton`]): the same
//! substep energy as block descent, minimised over all the island's nodes at once.
//!
//! # The problem
//! Each substep's end positions minimise the backward-Euler energy `G(x)` of
//! [`super::block_descent`] (inertia about the prediction, the spring law, Maxwell
//! branches and dashpots, tet volumes and their damping, the contact and attachment
//! penalties): the two modes share its terms, their constants and their
//! per-substep preparation, and differ only in how `G` is driven down.
//!
//! # One sweep: one Newton iteration
//! At the current positions `x` every element gives its force and its stiffness,
//! assembled into the gradient `∇G` and a positive definite approximation `H` of the
//! Hessian (the one block descent uses for a node's block, now for all nodes
//! together):
//!
//! ```text
//! H = M/h² + Σ_s Aₛᵀ Kₛ Aₛ + Σ_t (1/α + β/h) ∇C ∇Cᵀ + Σ_contacts k ∇g ∇gᵀ + Σ_attachments k I
//! Kₛ = kₛ n nᵀ + max(fₛ/l, 0) (I − n nᵀ)         (Aₛ x = x_b − x_a)
//! ```
//!
//! (`kₛ` the law's slope plus `k̂` and `b1/h`; a tet's `C ∇²C` term and a spring's
//! transverse term under compression are left out, as in block descent, so `H` is
//! positive definite on the movable nodes). The step solves `H Δ = −∇G` by conjugate
//! gradients, preconditioned by `H`'s 3 × 3 diagonal blocks (which are exactly block
//! descent's node Hessians), from `Δ = 0` to a relative residual of [`CG_TOLERANCE`]
//! or [`MAX_CG_ITERATIONS`] iterations, with `H` applied element by element, never
//! assembled. Every conjugate-gradient iterate is a descent direction of the
//! quadratic model, so even a step cut off early lowers `G` to second order.
//!
//! A backtracking line search keeps it a descent method on `G` itself: the full step
//! `x + Δ` is taken when `G` does not rise (Armijo's condition with `c` =
//! [`ARMIJO`], plus a slack of [`ENERGY_SLACK`] of `|G|` for the f32 rounding of the
//! terms), else the step is halved, at most [`LINE_SEARCH_HALVINGS`] times, and
//! dropped (the iterate kept) if none of them does. Where block descent's node steps
//! carry a load one colour of nodes per sweep, this step moves every node at once, so
//! a stiff or fine mesh converges in a few iterations of `k` conjugate-gradient
//! products each.
//!
//! The strain limits, surface volumes, contacts and attachments are projected after
//! each iteration, and inverted tets repaired, exactly as after a block-descent sweep.
//!
//! # Threads
//! Elements are computed in fixed chunks side by side (on the rayon pool for islands
//! of at least [`PARALLEL_ELEMENTS`] elements), each writing only its own slot;
//! each node then gathers its elements' shares in a fixed order, and every dot
//! product and energy is summed per chunk in `f64` and the chunk sums added in order.
//! The result is the same on any number of threads.

use super::block_descent::{contact_term, law, Ctx, NodeContact, NodeSpring, CONTACT_SHARE};
use crate::constraints::six_volume_and_gradients;
use crate::solver::island::Island;
use crate::solver::step::Frame;
use crate::solver::views::Views;
use glam::{Mat3, Vec3};
use rayon::prelude::*;
use viscera_simd::kernels::SECOND_NODE;

/// Relative residual (preconditioned norm) at which the conjugate gradients of one
/// Newton iteration stop.
pub const CG_TOLERANCE: f32 = 1e-2;
/// Most conjugate-gradient iterations in one Newton iteration.
pub const MAX_CG_ITERATIONS: usize = 100;
/// Armijo's constant of the line search: a step `s Δ` is taken when
/// `G(x + s Δ) ≤ G(x) + ARMIJO s ∇G · Δ + ENERGY_SLACK |G(x)|`.
pub const ARMIJO: f64 = 1e-4;
/// The share of `|G|` the line search forgives for rounding (the energy's terms are
/// computed in f32).
pub const ENERGY_SLACK: f64 = 1e-6;
/// Most halvings of the step before the iteration gives it up.
pub const LINE_SEARCH_HALVINGS: u32 = 8;
/// Islands with at least this many springs plus tets compute on the rayon pool.
pub const PARALLEL_ELEMENTS: usize = 32768;
/// Elements (and nodes) per chunk.
const CHUNK: usize = 1024;

/// A spring's linearisation at the iterate.
#[derive(Clone, Copy, Debug, Default)]
struct SpringLin {
    /// Unit direction from `a` to `b` (zero for a spring of zero length).
    n: Vec3,
    /// `kₛ − t`: the stiffness along `n` beyond the isotropic part.
    along: f32,
    /// `t = max(f/l, 0)`, the transverse (isotropic) part.
    t: f32,
    /// The tension `f` (N; law, Maxwell branch and dashpot).
    f: f32,
    /// Its energy (J).
    energy: f32,
}

/// A tet's linearisation at the iterate.
#[derive(Clone, Copy, Debug, Default)]
struct TetLin {
    /// Gradients of `6V` at the four corners.
    g: [Vec3; 4],
    /// `1/α + β/h` (0 for a tet without energy).
    s: f32,
    /// `C/α + β Ċ`: the scalar that multiplies each corner's gradient in `∇G`.
    f: f32,
    /// Its energy (J).
    energy: f32,
    /// Inverted or flat (`6V ≤ 0`).
    bad: bool,
}

/// A penetrating contact's linearisation: up to four nodes, the gap's gradients, the
/// gap and the penalty stiffness.
#[derive(Clone, Copy, Debug, Default)]
struct ContactLin {
    nodes: [u32; 4],
    g: [Vec3; 4],
    count: u8,
    gap: f32,
    k: f32,
}

/// One island's Newton state (the node adjacency is made on the first step in the
/// mode; the rest is scratch reused every iteration).
#[derive(Clone, Debug, Default)]
pub struct Newton {
    /// Whether the adjacency is made.
    pub built: bool,
    /// Node `i`'s tets are `node_tets[tet_start[i] .. tet_start[i + 1]]`, each
    /// `4 t + c` with `c` the node's corner (its springs are the island's
    /// [`Island::spring_adjacency`]).
    tet_start: Vec<u32>,
    node_tets: Vec<u32>,
    /// Each spring's constants (as block descent stores them per node).
    records: Vec<NodeSpring>,
    springs: Vec<SpringLin>,
    tets: Vec<TetLin>,
    contacts: Vec<ContactLin>,
    /// The attachments' node, stiffness and target.
    attachments: Vec<(u32, f32, Vec3)>,
    /// Per spring, `Kₛ (p_a − p_b)` (scratch of the product).
    spring_u: Vec<Vec3>,
    /// Per tet, `s Σ ∇C · p` (scratch of the product).
    tet_c: Vec<f32>,
    /// Per node, the gradient `∇G` and the inverse of its diagonal block (zero on
    /// fixed nodes).
    blocks: Vec<(Vec3, Mat3)>,
    dx: Vec<Vec3>,
    r: Vec<Vec3>,
    z: Vec<Vec3>,
    p: Vec<Vec3>,
    ap: Vec<Vec3>,
    trial: Vec<Vec3>,
    partials: Vec<f64>,
    /// Conjugate-gradient iterations since the island was made.
    pub cg_iterations: u64,
    /// Newton iterations since the island was made.
    pub iterations: u64,
    /// Newton iterations whose line search took less than the full step.
    pub shortened: u64,
    /// Newton iterations whose line search found no step that lowers the energy.
    pub rejected: u64,
}

impl Newton {
    /// Forget the adjacency (the island's elements changed).
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    fn build(&mut self, springs: &crate::data::Springs, tets: &[[u32; 4]], n: usize) {
        let mut tet_start = vec![0u32; n + 1];
        for ids in tets {
            for &k in ids {
                tet_start[k as usize + 1] += 1;
            }
        }
        for k in 1..=n {
            tet_start[k] += tet_start[k - 1];
        }
        let mut fill = tet_start.clone();
        let mut node_tets = vec![0u32; 4 * tets.len()];
        for (t, ids) in tets.iter().enumerate() {
            for (c, &k) in ids.iter().enumerate() {
                node_tets[fill[k as usize] as usize] = 4 * t as u32 + c as u32;
                fill[k as usize] += 1;
            }
        }
        let records = (0..springs.len())
            .map(|s| NodeSpring::of(springs, s, springs.b[s]))
            .collect();
        *self = Self {
            built: true,
            records,
            tet_start,
            node_tets,
            ..Self::default()
        };
    }
}

/// Run `op(index, item)` over `v` in chunks, side by side when `par`.
fn each<T: Send>(v: &mut [T], par: bool, op: impl Fn(usize, &mut T) + Sync) {
    let run = |q: usize, c: &mut [T]| {
        for (k, e) in c.iter_mut().enumerate() {
            op(q * CHUNK + k, e);
        }
    };
    if par {
        v.par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(q, c)| run(q, c));
    } else {
        v.chunks_mut(CHUNK).enumerate().for_each(|(q, c)| run(q, c));
    }
}

/// `Σ_{i < n} term(i)` in `f64`, summed per chunk and the chunk sums in order (the
/// same on any number of threads).
fn sum(n: usize, par: bool, partials: &mut Vec<f64>, term: impl Fn(usize) -> f64 + Sync) -> f64 {
    partials.clear();
    partials.resize(n.div_ceil(CHUNK), 0.0);
    each(partials, par, |q, s| {
        let hi = ((q + 1) * CHUNK).min(n);
        *s = (q * CHUNK..hi).map(&term).sum();
    });
    partials.iter().sum()
}

#[inline]
fn dot(a: Vec3, b: Vec3) -> f64 {
    f64::from(a.x) * f64::from(b.x)
        + f64::from(a.y) * f64::from(b.y)
        + f64::from(a.z) * f64::from(b.z)
}

/// The spring law's energy `ψ(e)` (J), the integral of [`law`]'s tension.
#[inline]
fn law_energy(e: f32, s: &NodeSpring) -> f32 {
    if s.k1 <= 0.0 {
        return 0.5 * s.k2 * e * e;
    }
    let a = e.abs();
    if a <= s.e_star {
        0.25 * s.k1 * e * e * e * e
    } else {
        let es = s.e_star;
        let d = a - es;
        0.25 * s.k1 * es * es * es * es + (s.k1 * es * es * es) * d + 0.5 * s.k2 * d * d
    }
}

/// A spring's linearisation at positions `x` (`x0` the substep's start): the law,
/// the Maxwell branch and the dashpot.
#[inline]
fn spring_lin(c: &Ctx<'_>, rec: &NodeSpring, x: &[Vec3], s: usize) -> SpringLin {
    let isl = c.isl;
    let sp = &isl.springs;
    let (a, b) = (sp.a[s] as usize, sp.b[s] as usize);
    let rec = *rec;
    let d = x[b] - x[a];
    let l = d.length();
    if l <= f32::MIN_POSITIVE {
        return SpringLin::default();
    }
    let n = d / l;
    let e = l - rec.rest;
    let (mut f, mut k) = law(e, &rec);
    let mut energy = law_energy(e, &rec);
    if isl.plan.maxwell {
        let km = isl.block_descent.maxwell_k[s];
        let q = e - sp.maxwell_state[s];
        f += km * q;
        k += km;
        energy += 0.5 * km * q * q;
    }
    let t = (f / l).max(0.0);
    if isl.plan.dashpots {
        let b1 = rec.b1 * c.inv_h;
        let rate = n.dot((x[b] - c.x0[b]) - (x[a] - c.x0[a]));
        f += b1 * rate;
        k += b1;
        energy += 0.5 * b1 * rate * rate;
    }
    SpringLin {
        n,
        along: k - t,
        t,
        f,
        energy,
    }
}

/// A tet's linearisation at positions `x`.
#[inline]
fn tet_lin(c: &Ctx<'_>, x: &[Vec3], t: usize) -> TetLin {
    let isl = c.isl;
    let tv = &isl.tet_volumes;
    let a = isl.block_descent.alpha.get(t).copied().unwrap_or(0.0);
    let ids = tv.tets[t];
    let (v6, g) = six_volume_and_gradients(ids.map(|k| x[k as usize]));
    let bad = v6 <= 0.0;
    if a <= 0.0 {
        return TetLin {
            bad,
            ..TetLin::default()
        };
    }
    let inv_a = 1.0 / a;
    let cv = v6 - tv.rest_6v[t];
    let mut f = cv * inv_a;
    let mut s = inv_a;
    let mut energy = 0.5 * cv * cv * inv_a;
    let beta = tv.dampings[t];
    if beta > 0.0 {
        let mut rate = 0.0;
        for k in 0..4 {
            let q = ids[k] as usize;
            rate += g[k].dot(x[q] - c.x0[q]);
        }
        let bh = beta * c.inv_h;
        f += bh * rate;
        s += bh;
        energy += 0.5 * bh * rate * rate;
    }
    TetLin {
        g,
        s,
        f,
        energy,
        bad,
    }
}

/// The contacts' linearisations at `x`, one per penetrating pair.
fn contact_lins(c: &Ctx<'_>, x: &[Vec3], out: &mut Vec<ContactLin>) {
    out.clear();
    let bd = &c.isl.block_descent;
    for e in bd.node_contacts.iter().filter(|e| e.role == 0) {
        let Some((gap, g0, k)) = contact_term(c, bd.contact_cap, x, e) else {
            continue;
        };
        let count = if e.tri { 4 } else { 2 };
        let mut lin = ContactLin {
            nodes: [e.p, e.o[0], e.o[1], e.o[2]],
            count,
            gap,
            k,
            ..ContactLin::default()
        };
        lin.g[0] = g0;
        for j in 1..count as usize {
            let other = NodeContact {
                role: j as u8,
                ..*e
            };
            lin.g[j] = contact_term(c, bd.contact_cap, x, &other).map_or(Vec3::ZERO, |t| t.1);
        }
        out.push(lin);
    }
}

/// The inertia's, the contacts' and the attachments' energy at `x` (J).
fn node_energy(c: &Ctx<'_>, nw: &mut Newton, x: &[Vec3], par: bool) -> f64 {
    let w = c.w;
    let mut partials = std::mem::take(&mut nw.partials);
    let inertia = sum(x.len(), par, &mut partials, |i| {
        if w[i] > 0.0 {
            0.5 * f64::from(c.m[i] * c.inv_h2) * f64::from((x[i] - c.y[i]).length_squared())
        } else {
            0.0
        }
    });
    nw.partials = partials;
    let bd = &c.isl.block_descent;
    let contacts: f64 = bd
        .node_contacts
        .iter()
        .filter(|e| e.role == 0)
        .filter_map(|e| contact_term(c, bd.contact_cap, x, e))
        .map(|(g, _, k)| 0.5 * f64::from(k) * f64::from(g) * f64::from(g))
        .sum();
    let attach: f64 = nw
        .attachments
        .iter()
        .map(|&(i, k, t)| 0.5 * f64::from(k) * f64::from((x[i as usize] - t).length_squared()))
        .sum();
    inertia + contacts + attach
}

/// `G(x)` (J), without linearising.
fn energy(c: &Ctx<'_>, nw: &mut Newton, x: &[Vec3], par: bool) -> f64 {
    let isl = c.isl;
    let mut partials = std::mem::take(&mut nw.partials);
    let records = &nw.records;
    let springs = sum(isl.springs.len(), par, &mut partials, |s| {
        f64::from(spring_lin(c, &records[s], x, s).energy)
    });
    let tets = if isl.plan.tet_volumes {
        sum(isl.tet_volumes.len(), par, &mut partials, |t| {
            f64::from(tet_lin(c, x, t).energy)
        })
    } else {
        0.0
    };
    nw.partials = partials;
    springs + tets + node_energy(c, nw, x, par)
}

#[inline]
fn outer(a: Vec3, b: Vec3) -> Mat3 {
    Mat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Linearise at `x`: every element's share, then each node's gradient and inverse
/// diagonal block. Returns `G(x)` and whether some tet is inverted or flat.
fn linearise(c: &Ctx<'_>, nw: &mut Newton, x: &[Vec3], par: bool) -> (f64, bool) {
    let isl = c.isl;
    let n = x.len();
    let ns = isl.springs.len();
    let nt = if isl.plan.tet_volumes {
        isl.tet_volumes.len()
    } else {
        0
    };
    nw.springs.resize(ns, SpringLin::default());
    nw.spring_u.resize(ns, Vec3::ZERO);
    nw.tets.resize(nt, TetLin::default());
    nw.tet_c.resize(nt, 0.0);
    let records = &nw.records;
    each(&mut nw.springs, par, |s, out| {
        *out = spring_lin(c, &records[s], x, s)
    });
    each(&mut nw.tets, par, |t, out| *out = tet_lin(c, x, t));
    let mut partials = std::mem::take(&mut nw.partials);
    let springs = &nw.springs;
    let tets = &nw.tets;
    let elastic = sum(ns, par, &mut partials, |s| f64::from(springs[s].energy))
        + sum(nt, par, &mut partials, |t| f64::from(tets[t].energy));
    nw.partials = partials;
    let inverted = nw.tets.iter().any(|t| t.bad);
    let mut contacts = std::mem::take(&mut nw.contacts);
    contact_lins(c, x, &mut contacts);
    nw.contacts = contacts;
    nw.attachments.clear();
    let bd = &isl.block_descent;
    if !bd.node_attachments.is_empty() {
        for (slot, &i) in bd.order.iter().enumerate() {
            let (lo, hi) = (bd.attach_start[slot], bd.attach_start[slot + 1]);
            for e in &bd.node_attachments[lo as usize..hi as usize] {
                let k = (CONTACT_SHARE * c.m[i as usize] * c.inv_h2).min(e.cap);
                nw.attachments.push((i, k, e.target));
            }
        }
    }
    let g0 = elastic + node_energy(c, nw, x, par);
    // Gradient and diagonal blocks, node by node.
    nw.blocks.resize(n, (Vec3::ZERO, Mat3::ZERO));
    let (springs, tets) = (&nw.springs, &nw.tets);
    let adj = &isl.spring_adjacency;
    let (ts, ntt) = (&nw.tet_start, &nw.node_tets);
    each(&mut nw.blocks, par, |i, out| {
        let inertia = c.m[i] * c.inv_h2;
        let mut g = (x[i] - c.y[i]) * inertia;
        let mut h = Mat3::from_diagonal(Vec3::splat(inertia));
        for &e in &adj.entries[adj.offsets[i] as usize..adj.offsets[i + 1] as usize] {
            let l = springs[(e & !SECOND_NODE) as usize];
            if e & SECOND_NODE == 0 {
                g -= l.n * l.f;
            } else {
                g += l.n * l.f;
            }
            h += outer(l.n, l.n * l.along) + Mat3::from_diagonal(Vec3::splat(l.t));
        }
        for &e in &ntt[ts[i] as usize..ts[i + 1] as usize] {
            let (t, k) = ((e >> 2) as usize, (e & 3) as usize);
            let l = &tets[t];
            if l.s > 0.0 {
                g += l.g[k] * l.f;
                h += outer(l.g[k], l.g[k] * l.s);
            }
        }
        *out = (g, h);
    });
    for lin in &nw.contacts {
        for j in 0..lin.count as usize {
            let (i, gj) = (lin.nodes[j] as usize, lin.g[j]);
            let b = &mut nw.blocks[i];
            b.0 += gj * (lin.k * lin.gap);
            b.1 += outer(gj, gj * lin.k);
        }
    }
    for &(i, k, t) in &nw.attachments {
        let i = i as usize;
        let b = &mut nw.blocks[i];
        b.0 += (x[i] - t) * k;
        b.1 += Mat3::from_diagonal(Vec3::splat(k));
    }
    // Fixed nodes take no part; invert the movable nodes' blocks.
    each(&mut nw.blocks, par, |i, b| {
        let det = b.1.determinant();
        if c.w[i] <= 0.0 || !(det.is_finite() && det > 0.0) || !b.0.is_finite() {
            *b = (Vec3::ZERO, Mat3::ZERO);
        } else {
            b.1 = b.1.inverse();
        }
    });
    (g0, inverted)
}

/// `out = H p` on the movable nodes (zero on the fixed ones).
fn apply(c: &Ctx<'_>, nw: &mut Newton, p: &[Vec3], out: &mut [Vec3], par: bool) {
    let springs = &nw.springs;
    let sp = &c.isl.springs;
    each(&mut nw.spring_u, par, |s, u| {
        let l = springs[s];
        let d = p[sp.a[s] as usize] - p[sp.b[s] as usize];
        *u = l.n * (l.along * l.n.dot(d)) + d * l.t;
    });
    let tets = &nw.tets;
    let ids = &c.isl.tet_volumes.tets;
    each(&mut nw.tet_c, par, |t, cv| {
        let l = &tets[t];
        *cv = if l.s > 0.0 {
            let q = ids[t];
            l.s * (0..4).map(|k| l.g[k].dot(p[q[k] as usize])).sum::<f32>()
        } else {
            0.0
        };
    });
    let (su, tc) = (&nw.spring_u, &nw.tet_c);
    let adj = &c.isl.spring_adjacency;
    let (ts, nt) = (&nw.tet_start, &nw.node_tets);
    each(out, par, |i, y| {
        if c.w[i] <= 0.0 {
            *y = Vec3::ZERO;
            return;
        }
        let mut acc = p[i] * (c.m[i] * c.inv_h2);
        for &e in &adj.entries[adj.offsets[i] as usize..adj.offsets[i + 1] as usize] {
            let u = su[(e & !SECOND_NODE) as usize];
            if e & SECOND_NODE == 0 {
                acc += u;
            } else {
                acc -= u;
            }
        }
        for &e in &nt[ts[i] as usize..ts[i + 1] as usize] {
            let (t, k) = ((e >> 2) as usize, (e & 3) as usize);
            acc += tets[t].g[k] * tc[t];
        }
        *y = acc;
    });
    for lin in &nw.contacts {
        let n = lin.count as usize;
        let gp: f32 = (0..n).map(|j| lin.g[j].dot(p[lin.nodes[j] as usize])).sum();
        for j in 0..n {
            let i = lin.nodes[j] as usize;
            if c.w[i] > 0.0 {
                out[i] += lin.g[j] * (lin.k * gp);
            }
        }
    }
    for &(i, k, _) in &nw.attachments {
        let i = i as usize;
        if c.w[i] > 0.0 {
            out[i] += p[i] * k;
        }
    }
}

/// One Newton iteration on the island (see the module docs), then the repair of
/// inverted tets where one was seen or some tet is under repair.
pub(super) fn project(fr: &Frame, isl: &mut Island, vw: &mut Views<'_>) {
    let n = isl.len as usize;
    if !isl.newton.built {
        isl.newton.build(&isl.springs, &isl.tet_volumes.tets, n);
    }
    let mut nw = std::mem::take(&mut isl.newton);
    let par = isl.springs.len() + isl.tet_volumes.len() >= PARALLEL_ELEMENTS;
    let inverted = {
        let c = Ctx::new(isl, [vw.xp, vw.pred], [vw.m, vw.w], fr.dt);
        let x: &[Vec3] = vw.x;
        let (g0, inverted) = linearise(&c, &mut nw, x, par);
        let dx = solve(&c, &mut nw, par);
        if let Some(slope) = dx {
            line_search(&c, &mut nw, vw.x, g0, slope, par);
        }
        inverted
    };
    nw.iterations += 1;
    isl.newton = nw;
    let tv = &isl.tet_volumes;
    if isl.plan.tet_volumes && (inverted || tv.repairing.iter().any(|&r| r)) {
        isl.tet_volumes.repair(vw.x, vw.xp, vw.w);
    }
}

/// Preconditioned conjugate gradients on `H Δ = −∇G` into `nw.dx`; the directional
/// derivative `∇G · Δ` (negative), or `None` when there is nothing to do.
fn solve(c: &Ctx<'_>, nw: &mut Newton, par: bool) -> Option<f64> {
    let n = nw.blocks.len();
    let mut partials = std::mem::take(&mut nw.partials);
    let mut dx = std::mem::take(&mut nw.dx);
    let mut r = std::mem::take(&mut nw.r);
    let mut z = std::mem::take(&mut nw.z);
    let mut p = std::mem::take(&mut nw.p);
    let mut ap = std::mem::take(&mut nw.ap);
    // Only the step starts at zero; the others are written before they are read.
    dx.clear();
    dx.resize(n, Vec3::ZERO);
    for v in [&mut r, &mut z, &mut p, &mut ap] {
        v.resize(n, Vec3::ZERO);
    }
    let blocks = &nw.blocks;
    each(&mut r, par, |i, ri| *ri = -blocks[i].0);
    each(&mut z, par, |i, zi| *zi = blocks[i].1 * r[i]);
    p.copy_from_slice(&z);
    let mut rz = sum(n, par, &mut partials, |i| dot(r[i], z[i]));
    let mut iterations = 0;
    let tol = f64::from(CG_TOLERANCE) * f64::from(CG_TOLERANCE) * rz;
    if rz > tol && rz.is_finite() {
        while iterations < MAX_CG_ITERATIONS {
            iterations += 1;
            apply(c, nw, &p, &mut ap, par);
            let pap = sum(n, par, &mut partials, |i| dot(p[i], ap[i]));
            if !(pap > 0.0 && pap.is_finite()) {
                break;
            }
            let alpha = (rz / pap) as f32;
            each(&mut dx, par, |i, d| *d += p[i] * alpha);
            each(&mut r, par, |i, ri| *ri -= ap[i] * alpha);
            let blocks = &nw.blocks;
            each(&mut z, par, |i, zi| *zi = blocks[i].1 * r[i]);
            let rz_new = sum(n, par, &mut partials, |i| dot(r[i], z[i]));
            if !rz_new.is_finite() || rz_new <= tol {
                break;
            }
            let beta = (rz_new / rz) as f32;
            rz = rz_new;
            each(&mut p, par, |i, pi| *pi = z[i] + *pi * beta);
        }
    }
    let blocks = &nw.blocks;
    let slope = sum(n, par, &mut partials, |i| dot(blocks[i].0, dx[i]));
    nw.cg_iterations += iterations as u64;
    nw.partials = partials;
    let ok = slope < 0.0 && slope.is_finite();
    nw.dx = dx;
    nw.r = r;
    nw.z = z;
    nw.p = p;
    nw.ap = ap;
    ok.then_some(slope)
}

/// Take the longest of the steps `Δ, Δ/2, Δ/4, …` that satisfies Armijo's condition
/// (see the module docs), or none.
fn line_search(c: &Ctx<'_>, nw: &mut Newton, x: &mut [Vec3], g0: f64, slope: f64, par: bool) {
    let mut trial = std::mem::take(&mut nw.trial);
    trial.clear();
    trial.resize(x.len(), Vec3::ZERO);
    let mut s = 1.0f32;
    let slack = ENERGY_SLACK * g0.abs();
    let mut taken = false;
    for halving in 0..=LINE_SEARCH_HALVINGS {
        let dx = &nw.dx;
        let xs: &[Vec3] = x;
        each(&mut trial, par, |i, t| *t = xs[i] + dx[i] * s);
        let g = energy(c, nw, &trial, par);
        if g.is_finite() && g <= g0 + ARMIJO * f64::from(s) * slope + slack {
            if halving > 0 {
                nw.shortened += 1;
            }
            taken = true;
            break;
        }
        s *= 0.5;
    }
    if taken {
        x.copy_from_slice(&trial);
    } else {
        nw.rejected += 1;
    }
    nw.trial = trial;
}
