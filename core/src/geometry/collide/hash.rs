//! Broad phase: a spatial hash over axis-aligned boxes.
//!
//! # What it answers
//! Given boxes `B_0 … B_{n−1}` (closed: a box contains its faces), find every index
//! pair `(i, j)`, `i < j`, with `B_i ∩ B_j ≠ ∅` for which a caller's filter agrees,
//! each pair once, sorted by `(i, j)`. Two boxes touching along a face, an edge or a
//! corner overlap. The two-set form pairs boxes of a set `A` with boxes of a set `B`
//! and reports `(i_A, j_B)` the same way. A box is *valid* when its six coordinates are
//! finite and `min ≤ max` on every axis; invalid boxes (NaN, infinite, inverted, the
//! empty box) are skipped and appear in no pair.
//!
//! # Cells
//! Space is cut into cubes of side `h` anchored at the lower corner `o` of the scene
//! (the union of the valid boxes). A coordinate `x` on axis `k` falls in the integer
//! cell coordinate `⌊(x − o_k)/h⌋`, evaluated in f64. The map is non-decreasing in
//! `x`, which is all the correctness argument below needs. A box covers the *block*
//! of cells from the cell of its lower corner to the cell of its upper corner, and two
//! boxes can overlap only if their blocks share a cell.
//!
//! # The table
//! Each (box, cell) incidence is stored once, in a table of `T` buckets, `T` the
//! power of two at or above the number of incidences (at least 16, so between one and
//! two buckets per incidence and so at least one per occupied cell). The bucket of a
//! cell `(x, y, z)` is found by multiplying each coordinate by a large prime, xoring
//! the three products, multiplying the result by the 64-bit golden-ratio constant and
//! keeping its top `log₂ T` bits. The table is a compressed array built by a counting
//! sort: count the incidences per bucket, turn the counts into offsets by a running
//! sum, then drop each incidence into its bucket's slot range. An incidence carries a
//! copy of its box, its cell's integer coordinates (two cells that share a bucket are
//! told apart by comparing coordinates, never by trusting the hash), and three bits
//! saying whether the cell is the first of the box's block along x, y and z.
//!
//! # Each pair once
//! Pairs are found by sweeping the buckets in order and, within a bucket, testing every
//! two incidences of the same cell (of different sets in the two-set query). Two
//! overlapping boxes share the cells of the block of their intersection, so they meet
//! in several cells; the pair is reported from one only: the cell holding the lower
//! corner `m = max(min_i, min_j)` of the intersection. As the cell map is monotone, the
//! cell of `m` is, per axis, the larger of the two boxes' first cells; so a shared
//! cell `c` holds `m` exactly when on every axis `c` is the first cell of at least one
//! of the two blocks, which the stored bits answer without arithmetic. The test (same
//! cell, owning cell, overlap) is evaluated without branches.
//!
//! # Boxes much larger than a cell
//! With `n` valid boxes in all, a box whose block has more than `n` cells is *large*:
//! it is not stored, and instead tested directly against every valid box (of the other
//! set, in the two-set query), `n` overlap tests being cheaper than more than `n`
//! incidences. A pair of two large boxes is reported from the lower index only (in the
//! two-set query, from the box of `A`), a pair of a large and a stored box from the
//! large one only, so pairs stay unique.
//!
//! # Order
//! The pairs found are put in `(i, j)` order by a counting sort on `i` (into a second
//! list kept for the purpose) followed by a sort of each run of equal `i` on `j`, or by
//! a plain in-place sort when there are few pairs. The result does not depend on the
//! hash, and is deterministic. The filter is called once per reported pair, before
//! sorting, so in no particular order.
//!
//! # Cell size
//! Let a box cost the number of cells of its block, or `n` for a large box. The cell
//! side starts at twice the median over the valid boxes of each box's longest side
//! (twice the mean if the median is zero), so that a typical box spans one or two cells
//! per axis and a few huge boxes do not coarsen the grid for all. It is raised to at
//! least `2⁻²⁴` times the scene's longest side (so no axis holds more than about `2²⁴`
//! cells and the integer coordinates never overflow); if it is still zero (every box
//! the same point) it is 1 m. Then it is doubled until the total cost is at most `8 n`
//! ([`SpatialHash::CELLS_PER_BOX`] per box on average), which also bounds the number
//! of large boxes by 8. Once `h` is at least twice the largest box side no box spans
//! more than two cells per axis (cost at most 8), so the doubling stops after a
//! bounded number of rounds (at most about 26); each round is one pass over the boxes
//! that stops as soon as the budget is exceeded. In the two-set query the cell size is
//! chosen from both sets together, and both are stored.
//!
//! # Cost and memory
//! Building is linear in the number of incidences (at most `8 n`). The sweep tests,
//! per cell, every two of its incidences, and each large box tests every box; for
//! boxes of bounded size ratio and bounded density this is linear in `n`, plus the
//! sort of the pairs (linear in their number and `n`, but for the runs). Each call
//! first makes sure its arrays can hold the worst case the budget allows for that many
//! boxes (48 B per incidence, up to 8 B per incidence for buckets, 8 B per box for the
//! median and the sort: at most about 460 B × `n` of address space, reserved once and
//! mostly never touched); later calls with as many boxes or fewer then allocate
//! nothing, except the two pair lists, which grow only when a call finds more pairs
//! than any call before.

use glam::{DVec3, Vec3, Vec3A};

/// The starting cell side, in units of the median longest box side.
const CELL_FACTOR: f64 = 2.0;
/// Lowest cell side, as a fraction of the scene's longest side: `2⁻²⁴`.
const MIN_CELL_FRACTION: f64 = 1.0 / 16_777_216.0;
/// More doublings than can ever be needed (about 26 are; see the module docs).
const MAX_DOUBLINGS: u32 = 64;
/// Fewest buckets in the table.
const MIN_BUCKETS: usize = 16;
/// Primes multiplying the three cell coordinates before they are xored.
const PRIME_X: u64 = 73_856_093;
const PRIME_Y: u64 = 19_349_663;
const PRIME_Z: u64 = 83_492_791;
/// `2⁶⁴ / φ`, the multiplicative-hashing constant that spreads the xored value.
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;
/// Most large boxes the budget allows.
const MAX_LARGE: usize = SpatialHash::CELLS_PER_BOX;

/// An axis-aligned box `[min, max]` (closed), in metres.
///
/// The box is *valid* ([`Aabb::is_valid`]) when all six coordinates are finite and
/// `min ≤ max` on every axis. Only valid boxes take part in the broad phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
}

impl Default for Aabb {
    /// The empty box, [`Aabb::EMPTY`].
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    /// The empty box (`min = +∞`, `max = −∞`): the identity of [`Aabb::union`],
    /// overlaps nothing and is not valid.
    pub const EMPTY: Self = Self {
        min: Vec3::INFINITY,
        max: Vec3::NEG_INFINITY,
    };

    /// The box with the given corners (not reordered: `min > max` on an axis makes an
    /// invalid box).
    #[inline]
    #[must_use]
    pub const fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    /// The box holding the single point `p`.
    #[inline]
    #[must_use]
    pub const fn from_point(p: Vec3) -> Self {
        Self { min: p, max: p }
    }

    /// The smallest box holding every point; [`Aabb::EMPTY`] for no points. A point
    /// with a NaN coordinate makes every coordinate of the result NaN, and an infinite
    /// one leaves an infinite coordinate, so either way the box is invalid.
    #[must_use]
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        points
            .into_iter()
            .fold(Self::EMPTY, |b, p| b.union(Self::from_point(p)))
    }

    /// The box grown by `r` on every side (shrunk for negative `r`; a NaN `r` gives
    /// NaN coordinates).
    #[inline]
    #[must_use]
    pub fn inflate(self, r: f32) -> Self {
        Self {
            min: self.min - Vec3::splat(r),
            max: self.max + Vec3::splat(r),
        }
    }

    /// The smallest box holding both; if either has a NaN coordinate, every
    /// coordinate of the result is NaN.
    #[inline]
    #[must_use]
    pub fn union(self, other: Self) -> Self {
        if self.min.is_nan() || self.max.is_nan() || other.min.is_nan() || other.max.is_nan() {
            return Self::new(Vec3::NAN, Vec3::NAN);
        }
        Self {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// Whether all coordinates are finite and `min ≤ max` on every axis.
    #[inline]
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.min.is_finite() && self.max.is_finite() && self.min.cmple(self.max).all()
    }

    /// Whether the two closed boxes share a point (touching counts). False when a
    /// coordinate is NaN; meaningless for invalid boxes, which the broad phase skips.
    #[inline]
    #[must_use]
    pub fn overlaps(&self, other: &Self) -> bool {
        self.min.cmple(other.max).all() && other.min.cmple(self.max).all()
    }

    /// Whether `p` lies in the closed box.
    #[inline]
    #[must_use]
    pub fn contains(&self, p: Vec3) -> bool {
        self.min.cmple(p).all() && p.cmple(self.max).all()
    }

    /// The side lengths `max − min`.
    #[inline]
    #[must_use]
    pub fn size(&self) -> Vec3 {
        self.max - self.min
    }
}

/// Set flag of an item (bit 31): clear for the first set, set for the second.
const SET_B: u32 = 1 << 31;
/// Bits 28–30 of an item: whether its cell is the first of its block along x, y, z.
const FIRST_X: u32 = 1 << 28;
const FIRST_ALL: u32 = 7 << 28;
/// Bits 0–27 of an item: the box index.
const INDEX: u32 = (1 << 28) - 1;

/// One (box, cell) incidence in the table, with a copy of its box so that a bucket
/// is read in one sweep.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Entry {
    min: Vec3A,
    max: Vec3A,
    cell: [i32; 3],
    /// Box index, [`FIRST_ALL`] flags, and [`SET_B`] for a box of the second set.
    item: u32,
}

impl Entry {
    /// Whether the pair `(self, other)`, both stored in one bucket, is reported from
    /// there: same cell, the cell owns the pair (for each axis, the cell is the first
    /// of one of the two blocks: then it holds the lower corner of the intersection),
    /// and the boxes overlap. Evaluated without branches.
    #[inline]
    fn reports(&self, other: &Self) -> bool {
        let same = u32::from(self.cell[0] == other.cell[0])
            & u32::from(self.cell[1] == other.cell[1])
            & u32::from(self.cell[2] == other.cell[2]);
        let owns = u32::from((self.item | other.item) & FIRST_ALL == FIRST_ALL);
        let overlap =
            u32::from((self.min.cmple(other.max) & other.min.cmple(self.max)).bitmask() == 7);
        same & owns & overlap != 0
    }
}

/// The cell map and bucket function of one call.
#[derive(Clone, Copy, Debug)]
struct Grid {
    origin: DVec3,
    inv: f64,
    /// `64 − log₂ T`.
    shift: u32,
    /// Blocks with more cells than this are large (the number of valid boxes).
    large: u64,
}

impl Grid {
    fn new(origin: DVec3, h: f64, large: u64) -> Self {
        Self {
            origin,
            inv: 1.0 / h,
            shift: 64 - MIN_BUCKETS.trailing_zeros(),
            large,
        }
    }

    /// Integer cell coordinate `⌊(x − o)/h⌋` of `x` on an axis anchored at `o`:
    /// truncation then a step down for negative non-integers, saturating at the ends
    /// of the `i32` range, so monotone in `x` and never failing.
    #[inline]
    fn coord(&self, x: f32, o: f64) -> i32 {
        let v = (f64::from(x) - o) * self.inv;
        let t = v as i32;
        t.saturating_sub(i32::from(f64::from(t) > v))
    }

    #[inline]
    fn cell(&self, p: Vec3) -> [i32; 3] {
        [
            self.coord(p.x, self.origin.x),
            self.coord(p.y, self.origin.y),
            self.coord(p.z, self.origin.z),
        ]
    }

    /// The block of a box, and whether it is large.
    #[inline]
    fn block(&self, b: &Aabb) -> ([i32; 3], [i32; 3], bool) {
        let (lo, hi) = (self.cell(b.min), self.cell(b.max));
        (lo, hi, block_cells(lo, hi) > self.large)
    }

    #[inline]
    fn bucket(&self, c: [i32; 3]) -> usize {
        let h = u64::from(c[0] as u32).wrapping_mul(PRIME_X)
            ^ u64::from(c[1] as u32).wrapping_mul(PRIME_Y)
            ^ u64::from(c[2] as u32).wrapping_mul(PRIME_Z);
        (h.wrapping_mul(GOLDEN) >> self.shift) as usize
    }
}

/// Number of cells in the block `lo..=hi` (saturating).
#[inline]
fn block_cells(lo: [i32; 3], hi: [i32; 3]) -> u64 {
    let side = |k: usize| (i64::from(hi[k]) - i64::from(lo[k]) + 1).max(0) as u64;
    side(0).saturating_mul(side(1)).saturating_mul(side(2))
}

/// Calls `f` on every cell of the block `lo..=hi`.
#[inline]
fn for_cells(lo: [i32; 3], hi: [i32; 3], mut f: impl FnMut([i32; 3])) {
    for z in lo[2]..=hi[2] {
        for y in lo[1]..=hi[1] {
            for x in lo[0]..=hi[0] {
                f([x, y, z]);
            }
        }
    }
}

/// The valid boxes of a set with their indices (at most [`SpatialHash::MAX_BOXES`]).
fn valid(boxes: &[Aabb]) -> impl Iterator<Item = (u32, &Aabb)> {
    boxes
        .iter()
        .take(SpatialHash::MAX_BOXES)
        .enumerate()
        .filter(|(_, b)| b.is_valid())
        .map(|(i, b)| (i as u32, b))
}

/// Cost of a set under `grid` (cells per stored box, `grid.large` per large box) and
/// its number of stored incidences, stopping early once the cost passes `limit`.
fn cost(grid: &Grid, boxes: &[Aabb], limit: u64) -> (u64, u64) {
    let (mut total, mut stored) = (0u64, 0u64);
    for (_, b) in valid(boxes) {
        let (lo, hi) = (grid.cell(b.min), grid.cell(b.max));
        let cells = block_cells(lo, hi);
        if cells > grid.large {
            total = total.saturating_add(grid.large);
        } else {
            total = total.saturating_add(cells);
            stored += cells;
        }
        if total > limit {
            break;
        }
    }
    (total, stored)
}

/// Table size for `incidences` entries.
#[inline]
fn bucket_count(incidences: usize) -> usize {
    incidences.max(MIN_BUCKETS).next_power_of_two()
}

/// Chooses the cell size for the union of `sets` (see the module docs), using
/// `sides` as scratch. Returns the grid, the cell side and the number of stored
/// incidences, or `None` without valid boxes.
fn choose_grid(sets: [&[Aabb]; 2], sides: &mut Vec<f32>) -> Option<(Grid, f64, usize)> {
    sides.clear();
    let mut sum = 0.0f64;
    let mut lo = DVec3::INFINITY;
    let mut hi = DVec3::NEG_INFINITY;
    for set in sets {
        for (_, b) in valid(set) {
            let (bmin, bmax) = (b.min.as_dvec3(), b.max.as_dvec3());
            let side = (bmax - bmin).max_element();
            sides.push(side as f32);
            sum += side;
            lo = lo.min(bmin);
            hi = hi.max(bmax);
        }
    }
    let n = sides.len();
    if n == 0 {
        return None;
    }
    let mid = n / 2;
    let (_, median, _) = sides.select_nth_unstable_by(mid, f32::total_cmp);
    let typical = CELL_FACTOR
        * if *median > 0.0 {
            f64::from(*median)
        } else {
            sum / n as f64
        };
    let extent = (hi - lo).max_element();
    let h = typical.max(extent * MIN_CELL_FRACTION);
    let mut h = if h > 0.0 && h.is_finite() { h } else { 1.0 };
    let budget = (SpatialHash::CELLS_PER_BOX * n) as u64;
    let mut grid = Grid::new(lo, h, n as u64);
    let mut stored = 0;
    for _ in 0..MAX_DOUBLINGS {
        grid = Grid::new(lo, h, n as u64);
        let (c0, s0) = cost(&grid, sets[0], budget);
        let (c1, s1) = cost(&grid, sets[1], budget.saturating_sub(c0));
        stored = s0.saturating_add(s1);
        if c0.saturating_add(c1) <= budget {
            break;
        }
        h *= 2.0;
    }
    Some((grid, h, stored.min(budget) as usize))
}

/// A reusable broad phase: a spatial hash rebuilt from scratch on every call.
///
/// All its storage lives in the struct and is reused across calls (see the module
/// docs for the cell size, the pair rule and what allocates).
///
/// ```
/// use viscera::geometry::collide::{Aabb, SpatialHash};
/// use glam::Vec3;
///
/// let boxes = [
///     Aabb::new(Vec3::ZERO, Vec3::ONE),
///     Aabb::new(Vec3::splat(0.5), Vec3::splat(2.0)),
///     Aabb::new(Vec3::splat(5.0), Vec3::splat(6.0)),
///     Aabb::new(Vec3::splat(1.0), Vec3::splat(5.0)),
/// ];
/// let mut hash = SpatialHash::new();
/// assert_eq!(hash.find_pairs(&boxes, |_, _| true), &[(0, 1), (0, 3), (1, 3), (2, 3)]);
/// assert_eq!(hash.find_pairs(&boxes, |i, _| i != 0), &[(1, 3), (2, 3)]);
/// ```
#[derive(Clone, Debug, Default)]
pub struct SpatialHash {
    /// Cell side of the last call, m (0 before any call or when it had no valid box).
    cell: f64,
    /// Bucket offsets: bucket `k` is `entries[starts[k]..starts[k + 1]]`.
    starts: Vec<u32>,
    /// The stored (box, cell) incidences, grouped by bucket, in each bucket those of
    /// the first set before those of the second.
    entries: Vec<Entry>,
    /// Large boxes, by index (with [`SET_B`] for the second set), sorted.
    large: Vec<u32>,
    /// Scratch for the median box side.
    sides: Vec<f32>,
    /// The pairs of the last call.
    pairs: Vec<(u32, u32)>,
    /// Scratch for sorting the pairs: a second pair list and per-box counts.
    spare: Vec<(u32, u32)>,
    counts: Vec<u32>,
}

impl SpatialHash {
    /// The cost budget per box: the cell side is doubled until the boxes cover at
    /// most this many cells each on average (a large box counting as many as there
    /// are boxes).
    pub const CELLS_PER_BOX: usize = 8;

    /// Boxes past this index in a set are ignored (`2²⁷`, so that an index fits the
    /// 28 bits an incidence keeps for it and every table offset fits a `u32`).
    pub const MAX_BOXES: usize = 1 << 27;

    /// An empty hash; the first call allocates.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// A hash whose tables already hold the worst case for `boxes` boxes, so that
    /// even the first call with that many boxes allocates only its pair lists.
    #[must_use]
    pub fn with_capacity(boxes: usize) -> Self {
        let mut s = Self::new();
        s.reserve(boxes);
        s
    }

    /// Makes room for the worst case the cell-size rule allows for `boxes` boxes in
    /// all (both sets together for [`SpatialHash::find_pairs_between`]).
    pub fn reserve(&mut self, boxes: usize) {
        fn at_least<T>(v: &mut Vec<T>, n: usize) {
            v.reserve_exact(n.saturating_sub(v.len()));
        }
        let boxes = boxes.min(2 * Self::MAX_BOXES);
        let budget = Self::CELLS_PER_BOX * boxes;
        at_least(&mut self.entries, budget);
        at_least(&mut self.starts, bucket_count(budget) + 1);
        at_least(&mut self.sides, boxes);
        at_least(&mut self.counts, boxes + 1);
        at_least(&mut self.large, MAX_LARGE);
    }

    /// The cell side the last call chose, m (0 before any call, or when the last call
    /// had no valid box).
    #[must_use]
    pub fn cell_size(&self) -> f32 {
        self.cell as f32
    }

    /// The elements its buffers have room for, all of them together: it grows only
    /// when a call needs more than any call before (allocation accounting).
    #[must_use]
    pub fn capacity(&self) -> usize {
        self.starts.capacity()
            + self.entries.capacity()
            + self.large.capacity()
            + self.sides.capacity()
            + self.pairs.capacity()
            + self.spare.capacity()
            + self.counts.capacity()
    }

    /// The pairs the last call found.
    #[must_use]
    pub fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs
    }

    /// Every pair `(i, j)`, `i < j`, of valid boxes that overlap (touching counts)
    /// and for which `filter(i, j)` is true, each once, sorted by `(i, j)`.
    ///
    /// `filter` is called only for overlapping pairs, once each, in no particular
    /// order.
    pub fn find_pairs(
        &mut self,
        boxes: &[Aabb],
        mut filter: impl FnMut(u32, u32) -> bool,
    ) -> &[(u32, u32)] {
        self.pairs.clear();
        self.reserve(boxes.len());
        let Some((grid, h, stored)) = choose_grid([boxes, &[]], &mut self.sides) else {
            self.clear_tables();
            return &self.pairs;
        };
        self.cell = h;
        self.build(grid, [boxes, &[]], stored);
        for w in self.starts.windows(2) {
            let bucket = &self.entries[w[0] as usize..w[1] as usize];
            for (k, x) in bucket.iter().enumerate() {
                for y in &bucket[k + 1..] {
                    if x.reports(y) {
                        let (xi, yi) = (x.item & INDEX, y.item & INDEX);
                        let (i, j) = (xi.min(yi), xi.max(yi));
                        if filter(i, j) {
                            self.pairs.push((i, j));
                        }
                    }
                }
            }
        }
        // Large boxes against every box.
        for &i in &self.large {
            let bi = &boxes[i as usize];
            for (j, bj) in valid(boxes) {
                if j == i || !bi.overlaps(bj) {
                    continue;
                }
                if j < i && self.large.binary_search(&j).is_ok() {
                    continue;
                }
                let (p, q) = (i.min(j), i.max(j));
                if filter(p, q) {
                    self.pairs.push((p, q));
                }
            }
        }
        self.sort_pairs(boxes.len());
        &self.pairs
    }

    /// Every pair `(i, j)` of a valid box `a[i]` and a valid box `b[j]` that overlap
    /// (touching counts) and for which `filter(i, j)` is true, each once, sorted by
    /// `(i, j)`. The cell size is chosen from both sets together.
    ///
    /// `filter` is called only for overlapping pairs, once each, in no particular
    /// order.
    pub fn find_pairs_between(
        &mut self,
        a: &[Aabb],
        b: &[Aabb],
        mut filter: impl FnMut(u32, u32) -> bool,
    ) -> &[(u32, u32)] {
        self.pairs.clear();
        self.reserve(a.len().saturating_add(b.len()));
        let Some((grid, h, stored)) = choose_grid([a, b], &mut self.sides) else {
            self.clear_tables();
            return &self.pairs;
        };
        self.cell = h;
        self.build(grid, [a, b], stored);
        for w in self.starts.windows(2) {
            let bucket = &self.entries[w[0] as usize..w[1] as usize];
            let split = bucket.partition_point(|e| e.item & SET_B == 0);
            let (from_a, from_b) = bucket.split_at(split);
            for x in from_a {
                for y in from_b {
                    if x.reports(y) {
                        let (i, j) = (x.item & INDEX, y.item & INDEX);
                        if filter(i, j) {
                            self.pairs.push((i, j));
                        }
                    }
                }
            }
        }
        // Large boxes of `a` against every box of `b`, large boxes of `b` against the
        // boxes of `a` that are not large.
        let split = self.large.partition_point(|&i| i & SET_B == 0);
        let (large_a, large_b) = self.large.split_at(split);
        for &i in large_a {
            let bi = &a[i as usize];
            for (j, bj) in valid(b) {
                if bi.overlaps(bj) && filter(i, j) {
                    self.pairs.push((i, j));
                }
            }
        }
        for &j in large_b {
            let j = j & !SET_B;
            let bj = &b[j as usize];
            for (i, bi) in valid(a) {
                if bi.overlaps(bj) && large_a.binary_search(&i).is_err() && filter(i, j) {
                    self.pairs.push((i, j));
                }
            }
        }
        self.sort_pairs(a.len());
        &self.pairs
    }

    /// Sorts the pairs by `(i, j)`, `i < n`: a counting sort on `i` into the spare
    /// list, then a sort of each (short) run of equal `i` by `j`.
    fn sort_pairs(&mut self, n: usize) {
        let n = n.min(Self::MAX_BOXES);
        // Keep the spare list as large as the pair list, whichever way this call sorts,
        // so that a later call with no more pairs never allocates.
        self.spare
            .reserve_exact(self.pairs.len().saturating_sub(self.spare.len()));
        if self.pairs.len() <= 64 || self.pairs.len() < n / 8 {
            self.pairs.sort_unstable();
            return;
        }
        self.counts.clear();
        self.counts.resize(n + 1, 0);
        for &(i, _) in &self.pairs {
            self.counts[i as usize + 1] += 1;
        }
        let mut sum = 0;
        for c in &mut self.counts {
            sum += *c;
            *c = sum;
        }
        // counts[i] is now the start of the run of i.
        self.spare.clear();
        self.spare.resize(self.pairs.len(), (0, 0));
        for &(i, j) in &self.pairs {
            let slot = &mut self.counts[i as usize];
            self.spare[*slot as usize] = (i, j);
            *slot += 1;
        }
        // counts[i] is now the end of the run of i.
        let mut start = 0;
        for &end in &self.counts[..n] {
            self.spare[start..end as usize].sort_unstable();
            start = end as usize;
        }
        std::mem::swap(&mut self.pairs, &mut self.spare);
    }

    fn clear_tables(&mut self) {
        self.cell = 0.0;
        self.entries.clear();
        self.starts.clear();
        self.large.clear();
    }

    /// Stores the `incidences` (box, cell) incidences of the boxes of both sets that
    /// are not large, and lists the large ones.
    fn build(&mut self, mut grid: Grid, sets: [&[Aabb]; 2], incidences: usize) {
        let t = bucket_count(incidences);
        grid.shift = 64 - t.trailing_zeros();
        self.large.clear();
        self.starts.clear();
        self.starts.resize(t + 1, 0);
        // Count per bucket.
        for (s, set) in sets.into_iter().enumerate() {
            let flag = if s == 0 { 0 } else { SET_B };
            for (i, b) in valid(set) {
                let (lo, hi, large) = grid.block(b);
                if large {
                    self.large.push(i | flag);
                    continue;
                }
                let starts = &mut self.starts;
                for_cells(lo, hi, |c| starts[grid.bucket(c)] += 1);
            }
        }
        // Inclusive running sum: starts[k] becomes the end of bucket k.
        let mut total = 0u32;
        for s in &mut self.starts[..t] {
            total += *s;
            *s = total;
        }
        self.starts[t] = total;
        // Fill each bucket from its end, the second set first, so that starts[k] ends
        // at the start of bucket k and each bucket lists the first set's boxes first.
        self.entries.clear();
        self.entries.resize(total as usize, Entry::default());
        for (s, set) in sets.into_iter().enumerate().rev() {
            let flag = if s == 0 { 0 } else { SET_B };
            for (i, b) in valid(set) {
                let (lo, hi, large) = grid.block(b);
                if large {
                    continue;
                }
                let (starts, entries) = (&mut self.starts, &mut self.entries);
                for_cells(lo, hi, |cell| {
                    let k = grid.bucket(cell);
                    starts[k] -= 1;
                    let first =
                        (0..3).fold(0, |f, a| f | (u32::from(cell[a] == lo[a]) * (FIRST_X << a)));
                    entries[starts[k] as usize] = Entry {
                        min: b.min.into(),
                        max: b.max.into(),
                        cell,
                        item: i | first | flag,
                    };
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(boxes: &[Aabb], filter: impl Fn(u32, u32) -> bool) -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                let (bi, bj) = (&boxes[i], &boxes[j]);
                if bi.is_valid() && bj.is_valid() && bi.overlaps(bj) && filter(i as u32, j as u32) {
                    out.push((i as u32, j as u32));
                }
            }
        }
        out
    }

    /// A small deterministic generator (SplitMix64).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        fn unit(&mut self) -> f32 {
            (self.next() >> 40) as f32 / (1u64 << 24) as f32
        }
        fn vec(&mut self) -> Vec3 {
            Vec3::new(self.unit(), self.unit(), self.unit())
        }
    }

    fn scene(n: usize, seed: u64, size: f32) -> Vec<Aabb> {
        let mut r = Rng(seed);
        (0..n)
            .map(|_| {
                let c = r.vec();
                let h = r.vec() * size;
                Aabb::new(c - h, c + h)
            })
            .collect()
    }

    #[test]
    fn aabb_helpers() {
        let b = Aabb::from_points([Vec3::new(1.0, -1.0, 0.0), Vec3::new(-1.0, 2.0, 3.0)]);
        assert_eq!(
            b,
            Aabb::new(Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, 2.0, 3.0))
        );
        assert!(b.is_valid());
        assert_eq!(b.size(), Vec3::new(2.0, 3.0, 3.0));
        assert!(b.contains(Vec3::ZERO));
        let g = b.inflate(0.5);
        assert_eq!(g.min, Vec3::new(-1.5, -1.5, -0.5));
        assert_eq!(g.max, Vec3::new(1.5, 2.5, 3.5));
        assert!(!Aabb::EMPTY.is_valid());
        assert!(!Aabb::from_points([]).is_valid());
        assert!(!Aabb::from_points([Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0)]).is_valid());
        assert!(!Aabb::from_points([Vec3::new(f32::NAN, 0.0, 0.0), Vec3::ONE]).is_valid());
        assert!(!Aabb::from_points([Vec3::ZERO, Vec3::new(0.0, f32::INFINITY, 0.0)]).is_valid());
        assert!(!Aabb::new(Vec3::ONE, Vec3::ZERO).is_valid());
        // Touching counts as overlapping.
        let u = Aabb::new(Vec3::ZERO, Vec3::ONE);
        let v = Aabb::new(Vec3::new(1.0, 0.0, 0.0), Vec3::new(2.0, 1.0, 1.0));
        let w = Aabb::new(Vec3::new(1.0 + 1e-6, 0.0, 0.0), Vec3::new(2.0, 1.0, 1.0));
        assert!(u.overlaps(&v) && v.overlaps(&u));
        assert!(!u.overlaps(&w));
    }

    #[test]
    fn empty_and_invalid_inputs() {
        let mut hash = SpatialHash::new();
        assert!(hash.find_pairs(&[], |_, _| true).is_empty());
        assert_eq!(hash.cell_size(), 0.0);
        let nan = Aabb::new(Vec3::NAN, Vec3::NAN);
        let boxes = [nan, Aabb::EMPTY, nan.inflate(1.0)];
        assert!(hash.find_pairs(&boxes, |_, _| true).is_empty());
        assert!(hash
            .find_pairs_between(&boxes, &boxes, |_, _| true)
            .is_empty());
        let good = Aabb::new(Vec3::ZERO, Vec3::ONE);
        let boxes = [good, nan, good, Aabb::EMPTY, good.inflate(f32::NAN), good];
        assert_eq!(
            hash.find_pairs(&boxes, |_, _| true),
            &[(0, 2), (0, 5), (2, 5)]
        );
        assert_eq!(
            hash.find_pairs_between(&boxes[..2], &boxes, |_, _| true),
            &[(0, 0), (0, 2), (0, 5)]
        );
        // Coordinates at the ends of the f32 range still work.
        let far = [
            Aabb::new(Vec3::splat(-f32::MAX), Vec3::splat(-f32::MAX)),
            Aabb::new(Vec3::splat(f32::MAX), Vec3::splat(f32::MAX)),
            Aabb::new(Vec3::splat(-f32::MAX), Vec3::splat(f32::MAX)),
            Aabb::new(Vec3::ZERO, Vec3::ZERO),
        ];
        assert_eq!(hash.find_pairs(&far, |_, _| true), brute(&far, |_, _| true));
        assert!(!hash.cell_size().is_nan());
    }

    #[test]
    fn coincident_points_and_touching_lattice() {
        let mut hash = SpatialHash::new();
        let same = vec![Aabb::from_point(Vec3::splat(0.25)); 5];
        assert_eq!(hash.find_pairs(&same, |_, _| true).len(), 10);
        assert_eq!(hash.cell_size(), 1.0);
        // Unit cubes on a lattice of step 1 touch their 26 neighbours.
        let mut lattice = Vec::new();
        for x in 0..4 {
            for y in 0..4 {
                for z in 0..4 {
                    let c = Vec3::new(x as f32, y as f32, z as f32);
                    lattice.push(Aabb::new(c, c + Vec3::ONE));
                }
            }
        }
        let got = hash.find_pairs(&lattice, |_, _| true).to_vec();
        assert_eq!(got, brute(&lattice, |_, _| true));
        // Per axis 10 ordered position pairs differ by at most one: (10³ − 64) / 2.
        assert_eq!(got.len(), 468);
    }

    #[test]
    fn one_huge_box_among_small_ones() {
        let mut boxes = scene(2000, 7, 0.004);
        boxes.push(Aabb::new(Vec3::splat(-10.0), Vec3::splat(10.0)));
        boxes.push(Aabb::new(
            Vec3::new(-50.0, 0.4, 0.4),
            Vec3::new(50.0, 0.41, 0.41),
        ));
        let mut hash = SpatialHash::new();
        let got = hash.find_pairs(&boxes, |_, _| true).to_vec();
        assert_eq!(got, brute(&boxes, |_, _| true));
        // The small boxes are not all thrown into one cell.
        assert!(hash.cell_size() < 1.0, "cell {}", hash.cell_size());
        assert!(hash.entries.len() <= SpatialHash::CELLS_PER_BOX * boxes.len());
    }

    #[test]
    fn between_matches_brute_force() {
        let a = scene(500, 1, 0.02);
        let b = scene(700, 2, 0.03);
        let mut hash = SpatialHash::new();
        let got = hash
            .find_pairs_between(&a, &b, |i, j| (i + j) % 3 != 0)
            .to_vec();
        let mut want = Vec::new();
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                if x.overlaps(y) && (i + j) % 3 != 0 {
                    want.push((i as u32, j as u32));
                }
            }
        }
        assert!(!want.is_empty());
        assert_eq!(got, want);
    }

    #[test]
    fn filter_sees_each_overlapping_pair_once() {
        let boxes = scene(800, 3, 0.03);
        let mut seen = Vec::new();
        let mut hash = SpatialHash::new();
        let n = hash
            .find_pairs(&boxes, |i, j| {
                seen.push((i, j));
                i % 2 == 0
            })
            .len();
        seen.sort_unstable();
        let all = brute(&boxes, |_, _| true);
        assert_eq!(seen, all);
        assert_eq!(n, all.iter().filter(|p| p.0 % 2 == 0).count());
    }

    #[test]
    fn capacities_do_not_change_after_warm_up() {
        let big = scene(3000, 11, 0.02);
        let mut hash = SpatialHash::new();
        let mut most = hash.find_pairs(&big, |_, _| true).len();
        assert!(most > 0);
        // The two pair lists trade places when sorting, so compare their capacities
        // as a set.
        let caps = |h: &SpatialHash| {
            let (p, q) = (h.pairs.capacity(), h.spare.capacity());
            [
                h.entries.capacity(),
                h.starts.capacity(),
                p.min(q),
                p.max(q),
                h.counts.capacity(),
                h.sides.capacity(),
                h.large.capacity(),
            ]
        };
        let mut before = caps(&hash);
        let mut check = |hash: &SpatialHash, found: usize, what: &str| {
            if found <= most {
                assert_eq!(caps(hash), before, "{what}");
            } else {
                // More pairs than ever: only the pair lists may grow.
                let now = caps(hash);
                assert_eq!(
                    [now[0], now[1], now[4], now[5], now[6]],
                    [before[0], before[1], before[4], before[5], before[6]],
                    "{what}"
                );
                most = found;
                before = now;
            }
        };
        for (n, size) in [
            (3000, 0.02),
            (1000, 0.05),
            (3000, 0.001),
            (10, 1.0),
            (2999, 0.03),
        ] {
            let s: Vec<Aabb> = if size == 0.02 {
                big[..n].to_vec()
            } else {
                scene(n, 5, size)
            };
            let found = hash.find_pairs(&s, |_, _| true).len();
            check(&hash, found, &format!("n = {n}, size = {size}"));
            let found = hash
                .find_pairs_between(&s[..n / 2], &s[n / 2..], |_, _| true)
                .len();
            check(&hash, found, &format!("between: n = {n}, size = {size}"));
            let found = hash.find_pairs(&s[..n / 3], |_, _| true).len();
            check(&hash, found, &format!("n = {}, size = {size}", n / 3));
        }
    }

    #[test]
    fn cell_size_follows_the_rule() {
        let mut hash = SpatialHash::new();
        // Boxes of similar size: twice the median longest side, or four times it.
        let boxes = scene(1001, 9, 0.05);
        hash.find_pairs(&boxes, |_, _| true);
        let mut sides: Vec<f32> = boxes.iter().map(|b| b.size().max_element()).collect();
        sides.sort_by(f32::total_cmp);
        let median = sides[500];
        let ratio = hash.cell_size() / median;
        assert!(
            (ratio - 2.0).abs() < 2e-5 || (ratio - 4.0).abs() < 4e-5,
            "cell {} median {median}",
            hash.cell_size()
        );
        assert!(hash.entries.len() <= SpatialHash::CELLS_PER_BOX * 1001);
        // More than half the boxes points: twice the mean instead.
        let mut mixed = vec![Aabb::from_point(Vec3::splat(0.5)); 6];
        mixed.extend([Aabb::new(Vec3::ZERO, Vec3::splat(0.6)); 4]);
        hash.find_pairs(&mixed, |_, _| true);
        assert!(
            (hash.cell_size() - 0.48).abs() < 1e-6,
            "{}",
            hash.cell_size()
        );
        assert!(hash.large.is_empty());
        assert_eq!(hash.pairs().len(), 45);
    }

    #[test]
    fn large_boxes_in_either_set() {
        let small = scene(600, 21, 0.01);
        let mut a = small[..300].to_vec();
        let mut b = small[300..].to_vec();
        let wall = Aabb::new(Vec3::new(-5.0, -5.0, 0.3), Vec3::new(5.0, 5.0, 0.31));
        let slab = Aabb::new(Vec3::new(0.2, -5.0, -5.0), Vec3::new(0.25, 5.0, 5.0));
        a.insert(17, wall);
        a.push(slab);
        b.insert(3, slab);
        b.push(wall);
        let mut hash = SpatialHash::new();
        let got = hash
            .find_pairs_between(&a, &b, |i, j| i != 17 || j % 2 == 0)
            .to_vec();
        assert!(!hash.large.is_empty());
        let mut want = Vec::new();
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                if x.overlaps(y) && (i != 17 || j % 2 == 0) {
                    want.push((i as u32, j as u32));
                }
            }
        }
        assert_eq!(got, want);
        let mut all = a.clone();
        all.extend(&b);
        let got = hash.find_pairs(&all, |_, _| true).to_vec();
        assert!(hash.large.len() >= 4 && hash.large.len() <= MAX_LARGE);
        assert_eq!(got, brute(&all, |_, _| true));
    }
}
