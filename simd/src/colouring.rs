//! Greedy colouring of constraints so that no two constraints of a colour share a node:
//! one algorithm ([`Colouring::colour`]) for every kind the sweeps colour — springs,
//! strain limits and tets once per build ([`Colouring::greedy`], within a colour by
//! lowest node), contact pairs every time the pair list changes (reusing the
//! scratch, within a colour in pair order).

/// How the elements of one colour are ordered (the overflow colour always keeps
/// element order: it is projected one element at a time, in order).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Within {
    /// By lowest node index, ties in element order, so that neighbouring lanes and
    /// blocks gather from nearby memory.
    LowestNode,
    /// In element order (stable).
    Element,
}

/// Greedy colouring of elements so that no two elements of a colour share a node.
///
/// `nodes(e)` lists element `e`'s nodes. Elements are taken in order and each gets
/// the lowest colour none of its nodes has yet; past `max_colours` colours the rest
/// go to one overflow colour, which [`Colouring::serial_from`] marks: its elements may
/// share nodes and must be projected one at a time (the kernels do so for either lane
/// width). The result is the permutation (`order[k]` is the element placed at
/// position `k`, sorted by colour and within a colour as [`Within`] says) and the
/// colour ranges; no colour is empty. It depends on nothing but the elements, so it
/// is the same for any thread count and kernel width.
///
/// The scratch is kept between calls of [`Colouring::colour`]: once the buffers have
/// grown to a problem's size, colouring it again allocates nothing (with
/// [`Within::Element`]; sorting by lowest node may allocate).
#[derive(Clone, Debug, Default)]
pub struct Colouring {
    /// `order[k]`: the element at sorted position `k`.
    pub order: Vec<u32>,
    /// Colour ranges (`colours[c]..colours[c + 1]`), one more entry than colours.
    pub colours: Vec<u32>,
    /// Index of the first colour whose elements may share nodes (the overflow
    /// colour), or `colours.len() - 1` when there is none.
    pub serial_from: usize,
    /// Per node, the colours taken there (bit `c % 64` of word `c / 64`); all zero
    /// between calls.
    used: Vec<u64>,
    /// Colour of each element.
    colour: Vec<u32>,
    /// Next free position of each colour while `order` is filled.
    fill: Vec<u32>,
}

/// Two colourings are equal when their results are (the scratch does not count).
impl PartialEq for Colouring {
    fn eq(&self, o: &Self) -> bool {
        self.order == o.order && self.colours == o.colours && self.serial_from == o.serial_from
    }
}

impl Eq for Colouring {}

impl Colouring {
    /// Colour `count` elements over `n` nodes with at most `max_colours` colours (see
    /// the type's docs), within a colour by lowest node: a fresh colouring.
    #[must_use]
    pub fn greedy<N: AsRef<[u32]>>(
        n: usize,
        count: usize,
        nodes: impl Fn(usize) -> N,
        max_colours: usize,
    ) -> Self {
        let mut c = Self::default();
        c.colour(n, count, nodes, max_colours, Within::LowestNode);
        c
    }

    /// Colour `count` elements over `n` nodes into `self`, at most `max_colours`
    /// colours (clamped to `1..=512`) before the overflow colour, each colour's
    /// elements ordered as `within` says (see the type's docs).
    pub fn colour<N: AsRef<[u32]>>(
        &mut self,
        n: usize,
        count: usize,
        nodes: impl Fn(usize) -> N,
        max_colours: usize,
        within: Within,
    ) {
        let max_colours = max_colours.clamp(1, 64 * 8);
        let words = max_colours.div_ceil(64);
        if self.used.len() < n * words {
            self.used.resize(n * words, 0);
        }
        let used = &mut self.used;
        self.colour.clear();
        let mut n_colours = 0usize;
        let mut overflow = false;
        for e in 0..count {
            let ns = nodes(e);
            let ns = ns.as_ref();
            let mut pick = None;
            'search: for wd in 0..words {
                let mut busy = 0u64;
                for &i in ns {
                    busy |= used[i as usize * words + wd];
                }
                let free = !busy;
                if free != 0 {
                    let c = wd * 64 + free.trailing_zeros() as usize;
                    if c < max_colours {
                        pick = Some(c);
                    }
                    break 'search;
                }
            }
            match pick {
                Some(c) => {
                    for &i in ns {
                        used[i as usize * words + c / 64] |= 1 << (c % 64);
                    }
                    self.colour.push(c as u32);
                    n_colours = n_colours.max(c + 1);
                }
                None => {
                    self.colour.push(max_colours as u32);
                    overflow = true;
                }
            }
        }
        // Leave the node flags clear for the next call.
        for e in 0..count {
            for &i in nodes(e).as_ref() {
                let i = i as usize * words;
                used[i..i + words].fill(0);
            }
        }
        // An element of colour `c` found colours `0..c` taken at its nodes, and one in
        // the overflow colour found all `max_colours`: no colour below the last is
        // empty.
        let total = if overflow { max_colours + 1 } else { n_colours };
        let starts = &mut self.colours;
        starts.clear();
        starts.resize(total + 1, 0);
        for &c in &self.colour {
            starts[c as usize + 1] += 1;
        }
        for c in 0..total {
            starts[c + 1] += starts[c];
        }
        self.fill.clone_from(starts);
        let order = &mut self.order;
        order.clear();
        order.resize(count, 0);
        for (e, &c) in self.colour.iter().enumerate() {
            order[self.fill[c as usize] as usize] = e as u32;
            self.fill[c as usize] += 1;
        }
        let colour_count = if overflow { total - 1 } else { total };
        if within == Within::LowestNode {
            for c in 0..colour_count {
                let (lo, hi) = (starts[c] as usize, starts[c + 1] as usize);
                order[lo..hi]
                    .sort_by_key(|&e| (nodes(e as usize).as_ref().iter().min().copied(), e));
            }
        }
        self.serial_from = colour_count;
    }

    /// The elements its buffers have room for, all together (allocation accounting).
    #[must_use]
    pub fn capacity(&self) -> usize {
        self.used.capacity()
            + self.colour.capacity()
            + self.fill.capacity()
            + self.order.capacity()
            + self.colours.capacity()
    }
}

#[cfg(test)]
mod tests {
    //! The two colourings this one replaced, verbatim, as its oracle: the same colours,
    //! ranges and order on random element sets and on lattice meshes.
    use super::*;
    use proptest::prelude::*;

    /// The former `kernels::Colouring::greedy` (springs, strain limits, tets).
    fn old_greedy<'a>(
        n: usize,
        count: usize,
        nodes: impl Fn(usize) -> &'a [u32],
        max_colours: usize,
    ) -> (Vec<u32>, Vec<u32>, usize) {
        let max_colours = max_colours.clamp(1, 64 * 8);
        let words = max_colours.div_ceil(64);
        let mut used = vec![0u64; n * words];
        let mut colour = vec![0u32; count];
        let mut n_colours = 0usize;
        let mut overflow = false;
        for (e, ce) in colour.iter_mut().enumerate() {
            let ns = nodes(e);
            let mut pick = None;
            'search: for wd in 0..words {
                let mut busy = 0u64;
                for &i in ns {
                    busy |= used[i as usize * words + wd];
                }
                let free = !busy;
                if free != 0 {
                    let c = wd * 64 + free.trailing_zeros() as usize;
                    if c < max_colours {
                        pick = Some(c);
                    }
                    break 'search;
                }
            }
            match pick {
                Some(c) => {
                    for &i in ns {
                        used[i as usize * words + c / 64] |= 1 << (c % 64);
                    }
                    *ce = c as u32;
                    n_colours = n_colours.max(c + 1);
                }
                None => {
                    *ce = max_colours as u32;
                    overflow = true;
                }
            }
        }
        let total = if overflow { max_colours + 1 } else { n_colours };
        let mut starts = vec![0u32; total + 1];
        for &c in &colour {
            starts[c as usize + 1] += 1;
        }
        for c in 0..total {
            starts[c + 1] += starts[c];
        }
        let mut fill = starts.clone();
        let mut order = vec![0u32; count];
        for (e, &c) in colour.iter().enumerate() {
            order[fill[c as usize] as usize] = e as u32;
            fill[c as usize] += 1;
        }
        let colour_count = if overflow { total - 1 } else { total };
        for c in 0..colour_count {
            let (lo, hi) = (starts[c] as usize, starts[c + 1] as usize);
            order[lo..hi].sort_by_key(|&e| (nodes(e as usize).iter().min().copied(), e));
        }
        (order, starts, colour_count)
    }

    /// The former `contacts::PairColouring::colour` (contact pairs, 64 colours).
    #[derive(Default)]
    struct OldPairColouring {
        used: Vec<u64>,
        colour: Vec<u8>,
        counts: Vec<u32>,
        order: Vec<u32>,
        colours: Vec<u32>,
        serial_from: usize,
    }

    impl OldPairColouring {
        fn colour<const K: usize>(
            &mut self,
            n: usize,
            m: usize,
            nodes: impl Fn(usize) -> [u32; K],
        ) {
            const OVERFLOW: usize = 64;
            if self.used.len() < n {
                self.used.resize(n, 0);
            }
            self.colour.clear();
            self.counts.clear();
            self.counts.resize(OVERFLOW + 2, 0);
            for e in 0..m {
                let ns = nodes(e);
                let taken = ns.iter().fold(0u64, |t, &i| t | self.used[i as usize]);
                let c = (!taken).trailing_zeros() as usize;
                if c < OVERFLOW {
                    for &i in &ns {
                        self.used[i as usize] |= 1 << c;
                    }
                }
                let c = c.min(OVERFLOW);
                self.colour.push(c as u8);
                self.counts[c + 1] += 1;
            }
            for e in 0..m {
                for &i in &nodes(e) {
                    self.used[i as usize] = 0;
                }
            }
            for c in 0..=OVERFLOW {
                self.counts[c + 1] += self.counts[c];
            }
            self.order.clear();
            self.order.resize(m, 0);
            let mut next: [u32; OVERFLOW + 1] = [0; OVERFLOW + 1];
            next.copy_from_slice(&self.counts[..=OVERFLOW]);
            for e in 0..m {
                let c = self.colour[e] as usize;
                self.order[next[c] as usize] = e as u32;
                next[c] += 1;
            }
            self.colours.clear();
            self.colours.push(0);
            self.serial_from = usize::MAX;
            for c in 0..=OVERFLOW {
                let end = self.counts[c + 1];
                if end > *self.colours.last().unwrap_or(&0) {
                    if c == OVERFLOW {
                        self.serial_from = self.colours.len() - 1;
                    }
                    self.colours.push(end);
                }
            }
            if self.serial_from == usize::MAX {
                self.serial_from = self.colours.len() - 1;
            }
        }
    }

    fn result(c: &Colouring) -> (Vec<u32>, Vec<u32>, usize) {
        (c.order.clone(), c.colours.clone(), c.serial_from)
    }

    /// Both old colourings against the new one on `els` over `n` nodes; `reuse` is
    /// coloured first with other elements (its scratch must not leak into the result).
    fn check<const K: usize>(
        n: usize,
        els: &[[u32; K]],
        max_colours: usize,
        reuse: &mut Colouring,
    ) {
        let new = Colouring::greedy(n, els.len(), |e| &els[e][..], max_colours);
        assert_eq!(
            result(&new),
            old_greedy(n, els.len(), |e| &els[e][..], max_colours)
        );
        reuse.colour(n, els.len(), |e| els[e], 64, Within::Element);
        let mut old = OldPairColouring::default();
        old.colour(n, els.len(), |e| els[e]);
        assert_eq!(result(reuse), (old.order, old.colours, old.serial_from));
    }

    /// The edges and the Freudenthal tets of an `a × b × c` node lattice.
    fn lattice(d: [u32; 3]) -> (usize, Vec<[u32; 2]>, Vec<[u32; 4]>) {
        let id = |x: u32, y: u32, z: u32| x + d[0] * (y + d[1] * z);
        let (mut edges, mut tets) = (Vec::new(), Vec::new());
        for z in 0..d[2] - 1 {
            for y in 0..d[1] - 1 {
                for x in 0..d[0] - 1 {
                    let c = |i: u32| id(x + (i & 1), y + ((i >> 1) & 1), z + (i >> 2));
                    for p in [
                        [1, 2, 4],
                        [1, 4, 2],
                        [2, 1, 4],
                        [2, 4, 1],
                        [4, 1, 2],
                        [4, 2, 1],
                    ] {
                        let (a, b) = (p[0], p[0] | p[1]);
                        tets.push([c(0), c(a), c(b), c(7)]);
                    }
                    for k in [1, 2, 4, 3, 5, 6, 7] {
                        edges.push([c(0), c(k)]);
                    }
                }
            }
        }
        ((d[0] * d[1] * d[2]) as usize, edges, tets)
    }

    #[test]
    fn lattice_meshes_colour_as_before() {
        let mut reuse = Colouring::default();
        for d in [[2, 2, 2], [4, 3, 3], [9, 9, 9], [20, 6, 6]] {
            let (n, edges, tets) = lattice(d);
            for max in [1, 3, 8, 64, 70, 600] {
                check(n, &edges, max, &mut reuse);
                check(n, &tets, max, &mut reuse);
            }
            // Reversed and shuffled input orders.
            let rev: Vec<[u32; 4]> = tets.iter().rev().copied().collect();
            check(n, &rev, 64, &mut reuse);
            let mut s = 7u64;
            let mut shuffled = tets.clone();
            for i in (1..shuffled.len()).rev() {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                shuffled.swap(i, (s % (i as u64 + 1)) as usize);
            }
            check(n, &shuffled, 64, &mut reuse);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

        #[test]
        fn random_elements_colour_as_before(
            n in 4usize..200,
            raw in prop::collection::vec(prop::array::uniform4(0u32..1000), 0..3000),
            max_colours in 0usize..600,
            pairs in any::<bool>(),
        ) {
            let mut reuse = Colouring::default();
            // Warm the scratch on a different problem first.
            reuse.colour(n, raw.len() / 2, |e| raw[e].map(|i| i % n as u32), 64, Within::Element);
            if pairs {
                let m = n as u32;
                let els: Vec<[u32; 2]> = raw.iter().map(|e| [e[0] % m, e[1] % m]).collect();
                check(n, &els, max_colours, &mut reuse);
            } else {
                let els: Vec<[u32; 4]> = raw.iter().map(|e| e.map(|i| i % n as u32)).collect();
                check(n, &els, max_colours, &mut reuse);
            }
        }
    }
}
