//! One island's share of the node arrays ([`Views`]) and running a stage on every
//! island ([`each_island`]), the islands side by side on the rayon pool when two or
//! more of them are large ([`PARALLEL_ISLAND`]).

use super::island::Island;
use super::system::{NodeFactors, PARALLEL_ISLAND};
use crate::data::Nodes;
use glam::Vec3;

/// One island's share of the node arrays during a step (or all of them, before
/// [`Views::split`]).
pub(super) struct Views<'a> {
    pub(super) x: &'a mut [Vec3],
    pub(super) xp: &'a mut [Vec3],
    pub(super) v: &'a mut [Vec3],
    pub(super) f: &'a mut [Vec3],
    /// Impulse recorder (empty when not recording).
    pub(super) imp: &'a mut [Vec3],
    pub(super) pred: &'a [Vec3],
    pub(super) m: &'a [f32],
    pub(super) w: &'a [f32],
    pub(super) ext: &'a [Vec3],
    pub(super) keep: &'a [f32],
    pub(super) w3: &'a [f32],
    pub(super) g3: &'a [f32],
}

fn split_mut<T>(s: &mut [T], k: usize) -> (&mut [T], &mut [T]) {
    if s.is_empty() {
        (Default::default(), Default::default())
    } else {
        s.split_at_mut(k)
    }
}

fn split_ref<T>(s: &[T], k: usize) -> (&[T], &[T]) {
    if s.is_empty() {
        (s, s)
    } else {
        s.split_at(k)
    }
}

impl<'a> Views<'a> {
    /// The first `k` nodes and the rest.
    pub(super) fn split(self, k: usize) -> (Views<'a>, Views<'a>) {
        let (x0, x1) = split_mut(self.x, k);
        let (xp0, xp1) = split_mut(self.xp, k);
        let (v0, v1) = split_mut(self.v, k);
        let (f0, f1) = split_mut(self.f, k);
        let (i0, i1) = split_mut(self.imp, k);
        let (p0, p1) = split_ref(self.pred, k);
        let (m0, m1) = split_ref(self.m, k);
        let (w0, w1) = split_ref(self.w, k);
        let (e0, e1) = split_ref(self.ext, k);
        let (k0, k1) = split_ref(self.keep, 3 * k);
        let (a0, a1) = split_ref(self.w3, 3 * k);
        let (g0, g1) = split_ref(self.g3, 3 * k);
        (
            Views {
                x: x0,
                xp: xp0,
                v: v0,
                f: f0,
                imp: i0,
                pred: p0,
                m: m0,
                w: w0,
                ext: e0,
                keep: k0,
                w3: a0,
                g3: g0,
            },
            Views {
                x: x1,
                xp: xp1,
                v: v1,
                f: f1,
                imp: i1,
                pred: p1,
                m: m1,
                w: w1,
                ext: e1,
                keep: k1,
                w3: a1,
                g3: g1,
            },
        )
    }
}

/// Run `op` on every island with its share of the node arrays, the two halves of the
/// island list side by side on the rayon pool when `par` (an island's numbers do not
/// depend on which thread runs it, or on what runs beside it).
pub(super) fn each_island<F>(islands: &mut [Island], views: Views<'_>, par: bool, op: &F)
where
    F: Fn(&mut Island, Views<'_>) + Sync,
{
    match islands.len() {
        0 => {}
        1 => op(&mut islands[0], views),
        n => {
            let mid = n / 2;
            let k = (islands[mid].first - islands[0].first) as usize;
            let (li, ri) = islands.split_at_mut(mid);
            let (lv, rv) = views.split(k);
            // Fork only when both halves have enough awake work to pay for it.
            let awake = |i: &[Island]| -> usize {
                i.iter().filter(|i| !i.asleep).map(Island::elements).sum()
            };
            if par && awake(li) >= PARALLEL_ISLAND && awake(ri) >= PARALLEL_ISLAND {
                rayon::join(
                    || each_island(li, lv, par, op),
                    || each_island(ri, rv, par, op),
                );
            } else {
                each_island(li, lv, par, op);
                each_island(ri, rv, par, op);
            }
        }
    }
}

impl<'a> Views<'a> {
    /// All the node arrays as one [`Views`].
    pub(super) fn all(
        nodes: &'a mut Nodes,
        forces: &'a mut [Vec3],
        imp: &'a mut [Vec3],
        pred: &'a [Vec3],
        nf: &'a NodeFactors,
    ) -> Self {
        Views {
            x: &mut nodes.positions,
            xp: &mut nodes.prev_positions,
            v: &mut nodes.velocities,
            f: forces,
            imp,
            pred,
            m: &nodes.masses,
            w: &nodes.inv_masses,
            ext: &nodes.external_forces,
            keep: &nf.keep,
            w3: &nf.w3,
            g3: &nf.g3,
        }
    }
}
