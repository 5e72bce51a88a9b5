//! Contact projection over a colour, eight pairs per instruction (the lane width
//! `f32x8`) or one at a time (`f32`), the same IEEE operations on every lane:
//! [`project_sphere_pairs`] and [`project_sphere_triangles`], generic over the lane
//! width as the kernels of [`crate::kernels`] are (e.g.
//! `project_sphere_pairs::<f32x8>(…)`).
//!
//! Two pair kinds, each a unilateral XPBD constraint `C ≥ 0` with `λ ≥ 0`:
//!
//! ```text
//! sphere p – sphere q:      C = |x_p − x_q| − (r_p + r_q),  ∇_p = n, ∇_q = −n
//! sphere p – triangle abc:  C = ±|x_p − q(β)| − (r + h),    ∇_p = n, ∇_k = −β_k n
//! ```
//!
//! with `q(β)` the closest point of the triangle (barycentric weights `β`, by the
//! seven-region test, each region's candidate computed and the first region that
//! holds selected; a sliver triangle also tries its three edges and keeps the nearer
//! point), `n` the unit vector from the contact point to the sphere's centre (the face
//! normal, toward the side the centre started the substep on, when the centre lies
//! on the triangle). A centre whose closest point is inside the face and which has
//! crossed the triangle's plane since the substep's start counts at a negative
//! distance with `n` flipped, so the contact pushes it back to the side it came from
//! instead of on through the body. A pair is projected when it
//! penetrates or already carries load; `Δλ = (−C − α̃λ) / (Σ w_k |∇_k|² + α̃)`, clamped
//! so `λ` stays `≥ 0`. With friction (the substep's last iteration), the relative
//! tangential motion over the substep is then undone when its multiplier
//! `|δ_t| / Σ w|∇|²` is below `μ_s λ` (static), otherwise reduced by `μ_k λ` (dynamic).
//!
//! Pairs are stored sorted by colour (no two pairs of a colour share a node; the
//! colour from `serial_from` on may, and is projected one pair at a time), so a
//! colour's pairs can be computed side by side and written back in any order. Lanes
//! of a block that are not projected (no penetration and no load, a degenerate pair,
//! immovable nodes) and padding lanes write nothing.

use crate::kernels::ProjectState;
use crate::lanes::{Lanes, V3};

/// Below this `|n|² / l⁴` (with `l²` the longest squared edge) a triangle counts as a
/// sliver and its edges are tried too.
const SLIVER: f32 = 1e-6;

/// Colours with fewer pairs than this are projected one pair at a time by both twins
/// (the lanes would be mostly padding).
pub const MIN_LANE_COLOUR: usize = 4;

/// Contact pairs of one kind in colour order, as the kernels read them.
#[derive(Debug, Clone, Copy)]
pub struct ContactSet<'a> {
    /// Node of each pair's sphere.
    pub p: &'a [u32],
    /// The other side: one node (sphere–sphere, the other three entries unused) or the
    /// triangle's three corners.
    pub other: &'a [[u32; 3]],
    /// `r_p + r_q` or `r + h` (m): the distance below which the pair penetrates.
    pub reach: &'a [f32],
    /// Colour ranges: colour `c` is `colours[c]..colours[c + 1]`.
    pub colours: &'a [u32],
    /// First colour whose pairs may share nodes (projected one at a time).
    pub serial_from: usize,
}

/// The constants of a contact sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactConstants {
    /// `α / Δt²` of every contact.
    pub alpha_tilde: f32,
    /// Apply friction in this sweep (the substep's last iteration, `μ_s > 0`).
    pub friction: bool,
    /// Static friction coefficient μ_s.
    pub static_friction: f32,
    /// Dynamic friction coefficient μ_k.
    pub dynamic_friction: f32,
}

/// `num / den` clamped to `[0, 1]`, 0 where `den` is not positive.
#[inline(always)]
fn ratio<L: Lanes>(num: L, den: L) -> L {
    let zero = L::splat(0.0);
    let t = (num / den).max_(zero).min_(L::splat(1.0));
    L::select(zero.lt(den), t, zero)
}

/// Closest point on the segment `x → y` to `p`: `(t, |p − q|²)` with
/// `q = x + t (y − x)`.
#[inline(always)]
fn on_segment<L: Lanes>(p: V3<L>, x: V3<L>, y: V3<L>) -> (L, L) {
    let e = y.minus(x);
    let t = ratio(p.minus(x).dot(e), e.dot(e));
    let d = p.minus(x.plus(e.scale(t)));
    (t, d.dot(d))
}

/// Weights `(β_a, β_b, β_c)` of the closest point of the triangle `(0, b, c)` to `p`
/// (everything relative to the corner `a`).
#[inline(always)]
fn closest_weights<L: Lanes>(p: V3<L>, b: V3<L>, c: V3<L>) -> [L; 3] {
    let zero = L::splat(0.0);
    let one = L::splat(1.0);
    let ge0 = |x: L| zero.le(x);
    let (ab, ac) = (b, c);
    let d1 = ab.dot(p);
    let d2 = ac.dot(p);
    let bp = p.minus(b);
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    let cp = p.minus(c);
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    let vc = d1 * d4 - d3 * d2;
    let vb = d5 * d2 - d1 * d6;
    let va = d3 * d6 - d5 * d4;
    // The nearest edge point (ties to the earlier edge): the fallback of a face with
    // no positive weight and of a sliver.
    let origin = V3(zero, zero, zero);
    let (ta, da) = on_segment(p, origin, b);
    let (tb, db) = on_segment(p, b, c);
    let (tc, dc) = on_segment(p, c, origin);
    let b_wins = db.lt(da);
    let e = [
        L::select(b_wins, zero, one - ta),
        L::select(b_wins, one - tb, ta),
        L::select(b_wins, tb, zero),
    ];
    let c_wins = dc.lt(L::select(b_wins, db, da));
    let e = [
        L::select(c_wins, tc, e[0]),
        L::select(c_wins, zero, e[1]),
        L::select(c_wins, one - tc, e[2]),
    ];
    // Face (the lowest priority), renormalised so rounding cannot leave the triangle.
    let (wa, wb, wc) = (va.max_(zero), vb.max_(zero), vc.max_(zero));
    let s = wa + wb + wc;
    let face_ok = L::and(zero.lt(s), s.lt(L::splat(f32::INFINITY)));
    let mut w = [
        L::select(face_ok, wa / s, e[0]),
        L::select(face_ok, wb / s, e[1]),
        L::select(face_ok, wc / s, e[2]),
    ];
    // Then the edge and vertex regions, lowest priority first, so that the first
    // region of the test that holds is the one kept.
    let t_bc = ratio(d4 - d3, (d4 - d3) + (d5 - d6));
    let t_ac = ratio(d2, d2 - d6);
    let t_ab = ratio(d1, d1 - d3);
    let regions = [
        (
            L::and(L::and(va.le(zero), ge0(d4 - d3)), ge0(d5 - d6)),
            [zero, one - t_bc, t_bc],
        ),
        (
            L::and(L::and(vb.le(zero), ge0(d2)), d6.le(zero)),
            [one - t_ac, zero, t_ac],
        ),
        (L::and(ge0(d6), d5.le(d6)), [zero, zero, one]),
        (
            L::and(L::and(vc.le(zero), ge0(d1)), d3.le(zero)),
            [one - t_ab, t_ab, zero],
        ),
        (L::and(d4.le(d3), ge0(d3)), [zero, one, zero]),
        (L::and(d1.le(zero), d2.le(zero)), [one, zero, zero]),
    ];
    for (m, r) in regions {
        w = [
            L::select(m, r[0], w[0]),
            L::select(m, r[1], w[1]),
            L::select(m, r[2], w[2]),
        ];
    }
    // A sliver (nearly collinear corners) also tries its edges and keeps the nearer.
    let n = ab.cross(ac);
    let bc = c.minus(b);
    let l2 = ab.dot(ab).max_(ac.dot(ac)).max_(bc.dot(bc));
    let sliver = n.dot(n).le(L::splat(SLIVER) * l2 * l2);
    let dist2 = |w: &[L; 3]| {
        let d = p.minus(b.scale(w[1]).plus(c.scale(w[2])));
        d.dot(d)
    };
    let take_edges = L::and(sliver, dist2(&e).le(dist2(&w)));
    [
        L::select(take_edges, e[0], w[0]),
        L::select(take_edges, e[1], w[1]),
        L::select(take_edges, e[2], w[2]),
    ]
}

/// The lanes of `m` as an array of flags (padding lanes past `N` false).
#[inline(always)]
fn flags<L: Lanes>(m: L::Mask) -> [bool; 8] {
    L::select(m, L::splat(1.0), L::splat(0.0))
        .to_lanes()
        .map(|v| v != 0.0)
}

/// Project the block of `count <= L::N` pairs at `start` (of kind `K` corners on the
/// other side: 1 for sphere–sphere, 3 for sphere–triangle) and write it back.
#[inline(always)]
#[allow(clippy::too_many_lines)]
fn contact_block<L: Lanes, const K: usize>(
    st: &mut ProjectState<'_>,
    set: &ContactSet<'_>,
    lambdas: &mut [f32],
    k: &ContactConstants,
    start: usize,
    count: usize,
) {
    let lane = |q: usize| start + if q < count { q } else { 0 };
    let zero = L::splat(0.0);
    let one = L::splat(1.0);
    let (x, xp) = (&*st.x, st.x_prev);
    let ip = |q: usize| set.p[lane(q)] as usize;
    let io = |q: usize, j: usize| set.other[lane(q)][j] as usize;
    let p = V3::<L>::gather(x, ip);
    let o: [V3<L>; K] = core::array::from_fn(|j| V3::<L>::gather(x, |q| io(q, j)));
    let mut wl = [0.0f32; 8];
    let mut wo = [[0.0f32; 8]; K];
    for q in 0..L::N {
        wl[q] = st.w[ip(q)];
        for (j, wj) in wo.iter_mut().enumerate() {
            wj[q] = st.w[io(q, j)];
        }
    }
    let w_p = L::load(&wl, 0, L::N);
    let w_o: [L; K] = core::array::from_fn(|j| L::load(&wo[j], 0, L::N));
    // Contact point, weights, normal.
    let (bw, d, face): ([L; K], V3<L>, V3<L>) = if K == 1 {
        let mut bw = [zero; K];
        bw[0] = one;
        (bw, p.minus(o[0]), V3(zero, zero, zero))
    } else {
        let a = o[0];
        let (pr, br, cr) = (p.minus(a), o[1 % K].minus(a), o[2 % K].minus(a));
        let w3 = closest_weights(pr, br, cr);
        let q = br.scale(w3[1]).plus(cr.scale(w3[2]));
        let bw: [L; K] = core::array::from_fn(|j| w3[j]);
        (bw, pr.minus(q), br.cross(cr))
    };
    let l = d.dot(d).sqrt();
    let (n, valid, signed) = if K == 1 {
        let ok = L::splat(f32::MIN_POSITIVE).lt(l);
        (d.scale(one / l), ok, l)
    } else {
        // A centre whose closest point lies inside the face and which is now on the
        // other side of the triangle's plane than at the substep's start has passed
        // through the face: it is pushed back to the side it came from (its distance
        // counts negative), not on through the body. Too close to give a direction:
        // the face normal, toward the starting side (none for a degenerate triangle:
        // the pair is skipped).
        let start_side = {
            let pa = V3::<L>::gather(xp, ip);
            let oa = V3::<L>::gather(xp, |q| io(q, 0));
            let ob = V3::<L>::gather(xp, |q| io(q, 1 % K));
            let oc = V3::<L>::gather(xp, |q| io(q, 2 % K));
            let f0 = ob.minus(oa).cross(oc.minus(oa));
            L::select(zero.le(pa.minus(oa).dot(f0)), one, -one)
        };
        let now_side = L::select(zero.le(d.dot(face)), one, -one);
        let inside = L::and(
            L::and(zero.lt(bw[0]), zero.lt(bw[1 % K])),
            zero.lt(bw[2 % K]),
        );
        let crossed = L::and(inside, (now_side * start_side).lt(zero));
        let sign = L::select(crossed, -one, one);
        let near = l.le(L::splat(1e-9));
        let fl = face.dot(face).sqrt();
        let dir = V3(
            L::select(near, face.0 * start_side, d.0 * sign),
            L::select(near, face.1 * start_side, d.1 * sign),
            L::select(near, face.2 * start_side, d.2 * sign),
        );
        let len = L::select(near, fl, l);
        (dir.scale(one / len), zero.lt(len), sign * l)
    };
    let n = V3(
        L::select(valid, n.0, zero),
        L::select(valid, n.1, zero),
        L::select(valid, n.2, zero),
    );
    let c = signed - L::load(set.reach, start, count);
    let lam = L::load(lambdas, start, count);
    let mut wsum = w_p;
    for j in 0..K {
        wsum = wsum + bw[j] * bw[j] * w_o[j];
    }
    let at = L::splat(k.alpha_tilde);
    let on = L::and(
        L::and(valid, zero.lt(wsum)),
        L::or(c.lt(zero), zero.lt(lam)),
    );
    let den = wsum + at;
    let raw = L::select(
        L::splat(f32::MIN_POSITIVE).lt(den),
        (-c - at * lam) / den,
        zero,
    );
    let new = L::select(on, (lam + raw).max_(zero), lam);
    let dl = new - lam;
    let mut p_new = p.plus(n.scale(w_p * dl));
    let mut o_new: [V3<L>; K] = core::array::from_fn(|j| o[j].minus(n.scale(bw[j] * w_o[j] * dl)));
    let mut imp_p = n.scale(dl);
    let mut imp_o: [V3<L>; K] = core::array::from_fn(|j| n.scale(bw[j] * dl).negated());
    if k.friction {
        let mut rel = p_new.minus(V3::<L>::gather(xp, ip));
        for j in 0..K {
            let prev = V3::<L>::gather(xp, |q| io(q, j));
            rel = rel.minus(o_new[j].minus(prev).scale(bw[j]));
        }
        let tang = rel.minus(n.scale(rel.dot(n)));
        let len = tang.dot(tang).sqrt();
        let fr = L::and(
            on,
            L::and(zero.lt(new), L::splat(f32::MIN_POSITIVE).lt(len)),
        );
        let lam_t = len / wsum;
        let scale = L::select(
            lam_t.lt(L::splat(k.static_friction) * new),
            one,
            (L::splat(k.dynamic_friction) * new / lam_t).min_(one),
        );
        let t = tang.scale(one / len);
        let dlt = L::select(fr, -lam_t * scale, zero);
        let t = V3(
            L::select(fr, t.0, zero),
            L::select(fr, t.1, zero),
            L::select(fr, t.2, zero),
        );
        p_new = p_new.plus(t.scale(w_p * dlt));
        imp_p = imp_p.plus(t.scale(dlt));
        for j in 0..K {
            o_new[j] = o_new[j].minus(t.scale(bw[j] * w_o[j] * dlt));
            imp_o[j] = imp_o[j].minus(t.scale(bw[j] * dlt));
        }
    }
    // Write back the projected lanes.
    let on = flags::<L>(on);
    let new = new.to_lanes();
    let (pn, on_) = (p_new.unpack(), o_new.map(|v| v.unpack()));
    let record = !st.imp.is_empty();
    let (ipn, ion) = (imp_p.unpack(), imp_o.map(|v| v.unpack()));
    for q in 0..count {
        lambdas[start + q] = new[q];
        if !on[q] {
            continue;
        }
        let i = ip(q);
        st.x[3 * i..3 * i + 3].copy_from_slice(&pn[q]);
        if record {
            for (c, v) in ipn[q].iter().enumerate() {
                st.imp[3 * i + c] += v;
            }
        }
        for j in 0..K {
            let i = io(q, j);
            st.x[3 * i..3 * i + 3].copy_from_slice(&on_[j][q]);
            if record {
                for (c, v) in ion[j][q].iter().enumerate() {
                    st.imp[3 * i + c] += v;
                }
            }
        }
    }
}

fn project_contacts_impl<L: Lanes, const K: usize>(
    st: &mut ProjectState<'_>,
    set: &ContactSet<'_>,
    lambdas: &mut [f32],
    k: &ContactConstants,
) {
    for (ci, c) in set.colours.windows(2).enumerate() {
        let (lo, hi) = (c[0] as usize, c[1] as usize);
        // The overflow colour, and colours too short to fill lanes (a tool sphere
        // against many triangles gives many colours of one or two pairs): one pair at
        // a time.
        if ci >= set.serial_from || hi - lo < MIN_LANE_COLOUR {
            for start in lo..hi {
                contact_block::<f32, K>(st, set, lambdas, k, start, 1);
            }
            continue;
        }
        let mut start = lo;
        while start < hi {
            let count = L::N.min(hi - start);
            contact_block::<L, K>(st, set, lambdas, k, start, count);
            start += count;
        }
    }
}

/// One sweep over sphere–sphere pairs (`other[k][0]` the second sphere's node), colour
/// by colour. `L` is the lane width (`f32` or `f32x8`: the same bits).
pub fn project_sphere_pairs<L: Lanes>(
    st: &mut ProjectState<'_>,
    set: &ContactSet<'_>,
    lambdas: &mut [f32],
    k: &ContactConstants,
) {
    project_contacts_impl::<L, 1>(st, set, lambdas, k);
}

/// One sweep over sphere–triangle pairs, colour by colour. `L` is the lane width
/// (`f32` or `f32x8`: the same bits).
pub fn project_sphere_triangles<L: Lanes>(
    st: &mut ProjectState<'_>,
    set: &ContactSet<'_>,
    lambdas: &mut [f32],
    k: &ContactConstants,
) {
    project_contacts_impl::<L, 3>(st, set, lambdas, k);
}

/// The closest point's weights of the triangle `(a, b, c)` to `p` by the lane
/// kernel's method, for one point (what the tests compare with the exact search).
#[must_use]
pub fn closest_weights_scalar(p: [f32; 3], a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> [f32; 3] {
    let v = |q: [f32; 3]| V3(q[0] - a[0], q[1] - a[1], q[2] - a[2]);
    closest_weights::<f32>(v(p), v(b), v(c))
}

/// The colours a contact colouring may use before its overflow colour (the pairs are
/// coloured by [`crate::Colouring::colour`] with [`crate::colouring::Within::Element`]).
pub const MAX_PAIR_COLOURS: usize = 64;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_penetrating_pair_is_resolved() {
        // Triangle in z = 0, sphere node 3 just below its middle, reach 0.01.
        let mut x = vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.2, 0.2, 0.005];
        let xp = x.clone();
        let w = vec![1.0, 1.0, 1.0, 1.0];
        let mut imp = Vec::new();
        let mut st = ProjectState {
            x: &mut x,
            x_prev: &xp,
            w: &w,
            imp: &mut imp,
        };
        let set = ContactSet {
            p: &[3],
            other: &[[0, 1, 2]],
            reach: &[0.01],
            colours: &[0, 1],
            serial_from: 1,
        };
        let k = ContactConstants {
            alpha_tilde: 0.0,
            friction: false,
            static_friction: 0.0,
            dynamic_friction: 0.0,
        };
        let mut lam = vec![0.0];
        project_sphere_triangles::<f32>(&mut st, &set, &mut lam, &k);
        println!("{x:?} {lam:?}");
        let c = x[11] - (x[2] * 0.6 + x[5] * 0.2 + x[8] * 0.2) - 0.01;
        assert!(c.abs() < 1e-6, "resolved: {c}");
        assert!(lam[0] > 0.0);
    }
}

#[cfg(test)]
mod colour_tests {
    use super::*;
    use crate::colouring::{Colouring, Within};

    #[test]
    fn colours_share_no_node() {
        let mut s = 99u64;
        let mut r = |n: u64| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % n) as u32
        };
        let pairs: Vec<[u32; 4]> = (0..3000)
            .map(|_| [r(200), r(200), r(200), r(200)])
            .collect();
        let mut c = Colouring::default();
        c.colour(
            200,
            pairs.len(),
            |e| pairs[e],
            MAX_PAIR_COLOURS,
            Within::Element,
        );
        let mut seen = vec![usize::MAX; 200];
        for (ci, w) in c.colours.windows(2).enumerate() {
            if ci >= c.serial_from {
                continue;
            }
            for &e in &c.order[w[0] as usize..w[1] as usize] {
                for &i in &pairs[e as usize] {
                    assert!(
                        seen[i as usize] != ci
                            || pairs[e as usize].iter().filter(|&&j| j == i).count() > 1,
                        "colour {ci} node {i}"
                    );
                    seen[i as usize] = ci;
                }
            }
        }
        let mut all: Vec<u32> = c.order.clone();
        all.sort_unstable();
        assert_eq!(all, (0..3000).collect::<Vec<_>>());
        println!(
            "{} colours, serial from {}",
            c.colours.len() - 1,
            c.serial_from
        );
    }
}
