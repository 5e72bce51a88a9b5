//! Islands: the independent parts of a scene.
//!
//! Two nodes are in the same island when a spring or an internal constraint (strain
//! limit, tet volume, surface volume) joins them, directly or through other nodes.
//! Nothing but contacts, attachments and planes acts across islands, so each island's
//! springs, dashpot solve, prediction and internal projection can run on its own
//! thread, and the coupling terms run after them in every iteration (see
//! [`super::System::step`]).
//!
//! # How the islands are found
//! Islands are contiguous ranges of node ids, so a thread gets a plain sub-slice of
//! every node array and no node id changes. Each element spans `[min, max]` of its
//! node ids; a sweep over the nodes that merges overlapping spans gives the smallest
//! ranges no element crosses (two organs built one after the other land in two
//! ranges; interleaved ones merge, which is correct, only less parallel). Ranges with
//! little work (a tool's nodes, loose nodes) are then merged with their neighbours until
//! each island holds at least [`MIN_ISLAND_ELEMENTS`] elements, so a scene is never cut
//! into pieces too small to be worth a thread. The partition depends only on the
//! scene, never on the thread count, and every island computes the same numbers
//! whether it runs alone or beside others.
//!
//! Inside an island, node indices are local (`global − first`).
//!
//! # Sleeping
//! With sleeping on ([`crate::World::set_sleeping`]), islands that touch (broad-phase
//! contact pairs between them, directly or through others) form a contact group for
//! the frame. A group whose islands have all been at rest for a number of frames (no
//! node faster than a threshold, no moving kinematic node, no Maxwell branch still
//! relaxing) falls asleep as a whole: the step skips its springs, solve and
//! projection, and the coupling phase treats its nodes as immovable (their recorded
//! impulses, and so the reaction and tool forces they carry, stay as they were). A
//! contact pair with an awake island found by the broad phase wakes a sleeping one,
//! as does any change from outside that concerns its nodes (a moved attachment target
//! or kinematic node, a load). Pairs between two sleeping islands are left out of
//! the frame.

use super::dashpot::{DashpotScratch, DashpotSplit};
use crate::constraints::{SpringConstraints, StrainLimits, SurfaceVolumes, TetVolumes};
use crate::data::Springs;
use std::ops::Range;

/// The fewest elements (springs plus internal constraints) an island is given when
/// small ranges are merged.
pub const MIN_ISLAND_ELEMENTS: usize = 512;

/// Elements with world node ids, as the builder makes them (before
/// [`partition`] splits them into islands).
#[derive(Clone, Debug, Default)]
pub struct Elements {
    /// Springs.
    pub springs: Springs,
    /// Strain limits.
    pub strain_limits: StrainLimits,
    /// Tet volumes.
    pub tet_volumes: TetVolumes,
    /// Surface volumes.
    pub surface_volumes: SurfaceVolumes,
}

/// Which island stages an island needs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IslandPlan {
    /// Spring pass.
    pub springs: bool,
    /// Maxwell branch pass.
    pub maxwell: bool,
    /// Spring dashpots (some spring has `b1 > 0`).
    pub dashpots: bool,
    /// Strain-limit projection.
    pub strain_limits: bool,
    /// Tet-volume projection.
    pub tet_volumes: bool,
    /// Surface-volume projection.
    pub surface_volumes: bool,
}

/// One island: the node range `first .. first + len` and the elements among its nodes,
/// in node indices local to the range.
#[derive(Clone, Debug, Default)]
pub struct Island {
    /// First world node id.
    pub first: u32,
    /// Number of nodes.
    pub len: u32,
    /// Springs (local node indices).
    pub springs: Springs,
    /// Strain limits (local node indices).
    pub strain_limits: StrainLimits,
    /// Tet volumes (local node indices).
    pub tet_volumes: TetVolumes,
    /// Surface volumes (local node indices).
    pub surface_volumes: SurfaceVolumes,
    /// The springs as constraints, for [`crate::SpringMode::Constraint`] (local node
    /// indices; made on the first step in that mode).
    pub spring_constraints: SpringConstraints,
    /// The node colouring and adjacency of [`crate::SpringMode::Vbd`] (made on the
    /// first step in that mode).
    pub block_descent: super::integrator::block_descent::BlockDescent,
    /// The node adjacency and scratch of [`crate::SpringMode::Newton`] (made on the
    /// first step in that mode).
    pub newton: super::integrator::newton::Newton,
    /// The stages it needs.
    pub plan: IslandPlan,
    /// Each node's springs (for gathering per-spring forces per node).
    pub spring_adjacency: viscera_simd::NodeAdjacency,
    /// Per-spring results, packed `x, y, z` per spring (scratch).
    pub per_spring: Vec<f32>,
    /// Scratch of the implicit dashpot solve.
    pub dashpot: DashpotScratch,
    /// Which dashpots are explicit and which implicit (made on the first frame and
    /// again when the mode or the substep length changes).
    pub dashpot_split: DashpotSplit,
    /// Asleep: the step leaves its nodes as they are (see
    /// [`crate::World::set_sleeping`]).
    pub asleep: bool,
    /// Frames in a row it has been at rest (while sleeping is on).
    pub still_frames: u32,
    /// Its contact group this frame: the lowest-numbered island it is joined to by
    /// broad-phase contact pairs, directly or through other islands (itself when
    /// it touches none). A group falls asleep only as a whole.
    pub group: u32,
    /// Sleep bookkeeping of the frame (whether it is at rest; on a group's first
    /// island, whether the whole group is at rest and whether it is ready to sleep).
    pub(crate) rest: bool,
    pub(crate) group_rest: bool,
    pub(crate) group_ready: bool,
}

impl Island {
    /// Its world node ids.
    #[must_use]
    pub fn nodes(&self) -> Range<usize> {
        self.first as usize..(self.first + self.len) as usize
    }

    /// Springs plus internal constraints.
    #[must_use]
    pub fn elements(&self) -> usize {
        self.springs.len()
            + self.strain_limits.len()
            + self.tet_volumes.len()
            + self.surface_volumes.len()
    }

    /// Remake the plan, colouring, adjacency and scratch sizes; `w` is the island's
    /// slice of inverse masses.
    pub fn refresh(&mut self, w: &[f32]) {
        let n = self.len as usize;
        self.plan = IslandPlan {
            springs: !self.springs.is_empty(),
            maxwell: self.springs.has_maxwell(),
            dashpots: self.springs.b1.iter().any(|&b| b > 0.0),
            strain_limits: !self.strain_limits.is_empty(),
            tet_volumes: !self.tet_volumes.is_empty(),
            surface_volumes: !self.surface_volumes.is_empty(),
        };
        self.strain_limits.colour(n);
        self.tet_volumes.colour(n);
        self.strain_limits.copy_masses(w);
        self.tet_volumes.copy_masses(w);
        self.spring_adjacency =
            viscera_simd::NodeAdjacency::build(n, &self.springs.a, &self.springs.b);
        self.per_spring.resize(3 * self.springs.len(), 0.0);
        self.dashpot.resize(n, self.springs.len());
        self.dashpot_split.made_for = None;
        self.spring_constraints.clear();
        self.block_descent.clear();
        self.newton.clear();
        self.asleep = false;
        self.still_frames = 0;
    }
}

/// Split `el` (world node ids, `n` nodes) into islands covering `0..n` in order.
///
/// Every element's nodes must be `< n` (the builder checks this first).
#[must_use]
pub fn partition(n: usize, el: Elements) -> Vec<Island> {
    // end[i]: the farthest node reached by an element whose lowest node is i.
    let mut end: Vec<u32> = (0..n as u32).collect();
    let mut span = |nodes: &mut dyn Iterator<Item = u32>| {
        let (mut lo, mut hi) = (u32::MAX, 0);
        for i in nodes {
            lo = lo.min(i);
            hi = hi.max(i);
        }
        if lo != u32::MAX {
            end[lo as usize] = end[lo as usize].max(hi);
        }
    };
    let sp = &el.springs;
    for s in 0..sp.len() {
        span(&mut [sp.a[s], sp.b[s]].into_iter());
    }
    let sl = &el.strain_limits;
    for s in 0..sl.len() {
        span(&mut [sl.a[s], sl.b[s]].into_iter());
    }
    for t in &el.tet_volumes.tets {
        span(&mut t.iter().copied());
    }
    let sv = &el.surface_volumes;
    for r in &sv.node_ranges {
        span(&mut sv.nodes[r.clone()].iter().copied());
    }
    // The smallest ranges no element crosses.
    let mut ranges: Vec<Range<u32>> = Vec::new();
    let (mut start, mut reach) = (0u32, 0u32);
    for i in 0..n as u32 {
        reach = reach.max(end[i as usize]);
        if reach == i {
            ranges.push(start..i + 1);
            start = i + 1;
        }
    }
    // Elements per range (by each element's lowest node).
    let mut range_of = vec![0u32; n];
    for (k, r) in ranges.iter().enumerate() {
        range_of[r.start as usize..r.end as usize].fill(k as u32);
    }
    let mut count = vec![0usize; ranges.len()];
    for s in 0..sp.len() {
        count[range_of[sp.a[s] as usize] as usize] += 1;
    }
    for s in 0..sl.len() {
        count[range_of[sl.a[s] as usize] as usize] += 1;
    }
    for t in &el.tet_volumes.tets {
        count[range_of[t[0] as usize] as usize] += 1;
    }
    for r in &sv.node_ranges {
        if let Some(&i) = sv.nodes.get(r.start) {
            count[range_of[i as usize] as usize] += 1;
        }
    }
    // Merge small neighbours: close an island once it holds enough elements; a small
    // remainder joins the island before it.
    let mut bounds: Vec<Range<u32>> = Vec::new();
    let (mut lo, mut acc) = (0u32, 0usize);
    for (r, &c) in ranges.iter().zip(&count) {
        acc += c;
        if acc >= MIN_ISLAND_ELEMENTS {
            bounds.push(lo..r.end);
            lo = r.end;
            acc = 0;
        }
    }
    if lo < n as u32 || bounds.is_empty() {
        match bounds.last_mut() {
            Some(last) if acc < MIN_ISLAND_ELEMENTS => last.end = n as u32,
            _ => bounds.push(lo..n as u32),
        }
    }
    let mut island_of = vec![0u32; n];
    let mut islands: Vec<Island> = bounds
        .iter()
        .enumerate()
        .map(|(k, r)| {
            island_of[r.start as usize..r.end as usize].fill(k as u32);
            Island {
                first: r.start,
                len: r.end - r.start,
                ..Island::default()
            }
        })
        .collect();
    let at = |i: u32| island_of[i as usize] as usize;
    for s in 0..sp.len() {
        let isl = &mut islands[at(sp.a[s])];
        let f = isl.first;
        isl.springs.push(
            sp.a[s] - f,
            sp.b[s] - f,
            sp.rest_lengths[s],
            sp.k1[s],
            sp.k2[s],
            sp.b1[s],
            (sp.maxwell_stiffness[s], sp.maxwell_viscosity[s]),
        );
        *isl.springs.maxwell_state.last_mut().expect("just pushed") = sp.maxwell_state[s];
    }
    for s in 0..sl.len() {
        let isl = &mut islands[at(sl.a[s])];
        let f = isl.first;
        isl.strain_limits.push(
            sl.a[s] - f,
            sl.b[s] - f,
            sl.rest_lengths[s],
            sl.max_stretch[s],
            sl.max_compression[s],
            sl.compliances[s],
            sl.dampings[s],
        );
    }
    let tv = &el.tet_volumes;
    for t in 0..tv.len() {
        let isl = &mut islands[at(tv.tets[t][0])];
        let f = isl.first;
        isl.tet_volumes.push(
            tv.tets[t].map(|i| i - f),
            tv.rest_shape[t],
            tv.rest_6v[t],
            tv.compliances[t],
            tv.dampings[t],
        );
    }
    for c in 0..sv.len() {
        let nodes = &sv.nodes[sv.node_ranges[c].clone()];
        let Some(&first_node) = nodes.first() else {
            continue;
        };
        let isl = &mut islands[at(first_node)];
        let f = isl.first;
        let local: Vec<u32> = nodes.iter().map(|&i| i - f).collect();
        isl.surface_volumes.push(
            &local,
            &sv.triangles[sv.triangle_ranges[c].clone()],
            sv.rest_6v[c],
            sv.pressures[c],
            sv.compliances[c],
            sv.dampings[c],
        );
    }
    islands
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain(el: &mut Elements, nodes: Range<u32>) {
        for i in nodes.start..nodes.end - 1 {
            el.springs.push(i, i + 1, 1.0, 0.0, 1.0, 0.0, (0.0, 0.0));
        }
    }

    #[test]
    fn separate_chains_become_separate_islands() {
        let mut el = Elements::default();
        chain(&mut el, 0..600);
        chain(&mut el, 600..1300);
        // Loose nodes 1300..1310 join the last island.
        let islands = partition(1310, el);
        let ranges: Vec<_> = islands.iter().map(Island::nodes).collect();
        assert_eq!(ranges, vec![0..600, 600..1310]);
        assert_eq!(islands[0].springs.len(), 599);
        assert_eq!(islands[1].springs.len(), 699);
        // Local indices.
        assert_eq!((islands[1].springs.a[0], islands[1].springs.b[0]), (0, 1));
    }

    #[test]
    fn a_crossing_element_merges_ranges_and_small_ones_merge() {
        let mut el = Elements::default();
        chain(&mut el, 0..600);
        chain(&mut el, 600..1300);
        el.strain_limits.push(10, 1200, 1.0, 0.1, 0.1, 0.0, 0.0);
        let islands = partition(1300, el);
        assert_eq!(islands.len(), 1);
        assert_eq!(islands[0].elements(), 599 + 699 + 1);
        // Only small pieces: one island.
        let mut el = Elements::default();
        chain(&mut el, 0..10);
        chain(&mut el, 10..20);
        let islands = partition(25, el);
        assert_eq!(
            islands.iter().map(Island::nodes).collect::<Vec<_>>(),
            vec![0..25]
        );
        // No nodes at all.
        let islands = partition(0, Elements::default());
        assert_eq!(islands.len(), 1);
        assert_eq!(islands[0].len, 0);
    }
}
