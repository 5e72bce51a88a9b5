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
    //! The colouring checked against its definition, written out plainly: each
    //! element, in element order, takes the lowest colour below `max_colours` that no
    //! earlier element sharing a node has taken (else the overflow colour); the
    //! result lists the colours in order, none empty, each colour's elements sorted as
    //! [`Within`] says and the overflow colour's in element order.
    use super::*;
    use proptest::prelude::*;
    use std::collections::HashSet;

    /// Each element's colour by the definition (`max` for the overflow colour).
    fn definition<const K: usize>(n: usize, els: &[[u32; K]], max: usize) -> Vec<usize> {
        let mut taken: Vec<HashSet<usize>> = vec![HashSet::new(); n];
        let mut out = Vec::with_capacity(els.len());
        for e in els {
            let c = (0..max)
                .find(|c| e.iter().all(|&i| !taken[i as usize].contains(c)))
                .unwrap_or(max);
            if c < max {
                for &i in e {
                    taken[i as usize].insert(c);
                }
            }
            out.push(c);
        }
        out
    }

    /// The colouring of `els` over `n` nodes (fresh, and into `reuse`, whose scratch
    /// held another problem) against the definition.
    fn check<const K: usize>(
        n: usize,
        els: &[[u32; K]],
        max_colours: usize,
        reuse: &mut Colouring,
    ) {
        let max = max_colours.clamp(1, 512);
        let colour = definition(n, els, max);
        let overflow = colour.contains(&max);
        let regular = colour
            .iter()
            .filter(|&&c| c < max)
            .max()
            .map_or(0, |c| c + 1);
        let mut expected_colours = vec![0u32];
        let mut expected_order = Vec::new();
        for c in (0..regular).chain(overflow.then_some(max)) {
            let mut members: Vec<u32> = (0..els.len() as u32)
                .filter(|&e| colour[e as usize] == c)
                .collect();
            expected_order.append(&mut members);
            expected_colours.push(expected_order.len() as u32);
        }
        let lowest = |e: u32| (els[e as usize].iter().min().copied(), e);
        for within in [Within::LowestNode, Within::Element] {
            let mut order = expected_order.clone();
            if within == Within::LowestNode {
                for c in 0..regular {
                    let r = expected_colours[c] as usize..expected_colours[c + 1] as usize;
                    order[r].sort_by_key(|&e| lowest(e));
                }
            }
            let fresh = if within == Within::LowestNode {
                Colouring::greedy(n, els.len(), |e| els[e], max_colours)
            } else {
                let mut f = Colouring::default();
                f.colour(n, els.len(), |e| els[e], max_colours, within);
                f
            };
            reuse.colour(n, els.len(), |e| els[e], max_colours, within);
            for got in [&fresh, &*reuse] {
                assert_eq!(got.order, order, "{within:?}");
                assert_eq!(got.colours, expected_colours, "{within:?}");
                assert_eq!(got.serial_from, regular, "{within:?}");
            }
        }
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
    fn lattice_meshes_colour_by_the_definition() {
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
        fn random_elements_colour_by_the_definition(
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
