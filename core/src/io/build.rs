//! What every reader fills in: nodes keyed by the file's ids, elements as indices,
//! and the tally of skipped element types.

use super::text::{err, Result};
use super::{ImportOptions, Location, MeshFile};
use crate::geometry::measure::{check_closed, enclosed_volume, tets_volume};
use glam::Vec3;
use std::collections::{BTreeMap, HashMap};

/// How many items to reserve room for: the `count` a header gives, but no more than
/// the `remaining` bytes of input could hold at `min_bytes` bytes an item (so that a
/// lying header cannot make the reader allocate before it has seen the data).
pub(crate) fn capacity(count: u64, remaining: usize, min_bytes: usize) -> usize {
    let most = remaining / min_bytes.max(1);
    usize::try_from(count).map_or(most, |c| c.min(most))
}

/// File node id → index, without a map while the ids run on one by one from the
/// first (the usual case).
#[derive(Debug, Default)]
struct NodeIndex {
    first: u64,
    len: u64,
    /// Set once an id breaks the run; then it holds every id.
    map: Option<HashMap<u64, u32>>,
}

impl NodeIndex {
    /// Records `id` as index `len`; false if it is already there.
    fn insert(&mut self, id: u64) -> bool {
        let index = self.len;
        if self.map.is_none() {
            if index == 0 {
                self.first = id;
                self.len = 1;
                return true;
            }
            if self.first.checked_add(index) == Some(id) {
                self.len += 1;
                return true;
            }
            let map = (0..index)
                .map(|i| (self.first + i, i as u32))
                .collect::<HashMap<_, _>>();
            self.map = Some(map);
        }
        let Some(map) = self.map.as_mut() else {
            return false;
        };
        if map.contains_key(&id) {
            return false;
        }
        map.insert(id, index as u32);
        self.len += 1;
        true
    }

    fn get(&self, id: u64) -> Option<u32> {
        match &self.map {
            Some(map) => map.get(&id).copied(),
            None => {
                let i = id.checked_sub(self.first)?;
                (i < self.len).then_some(i as u32)
            }
        }
    }
}

/// A [`MeshFile`] being read.
#[derive(Debug)]
pub(crate) struct MeshBuilder {
    scale: f64,
    flip_inside_out: bool,
    positions: Vec<Vec3>,
    node_ids: Vec<u64>,
    index: NodeIndex,
    /// Tets read so far.
    pub tets: Vec<[u32; 4]>,
    /// Triangles read so far.
    pub triangles: Vec<[u32; 3]>,
    skipped: BTreeMap<String, usize>,
}

impl MeshBuilder {
    /// An empty mesh, refusing a scale that is not finite and positive.
    pub fn new(opts: &ImportOptions) -> Result<Self> {
        if !(opts.scale.is_finite() && opts.scale > 0.0) {
            return Err(err(
                Location::File,
                format!(
                    "the import scale must be finite and positive, not {}",
                    opts.scale
                ),
            ));
        }
        Ok(Self {
            scale: f64::from(opts.scale),
            flip_inside_out: opts.flip_inside_out,
            positions: Vec::new(),
            node_ids: Vec::new(),
            index: NodeIndex::default(),
            tets: Vec::new(),
            triangles: Vec::new(),
            skipped: BTreeMap::new(),
        })
    }

    /// The factor from file units to metres.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// A value read from a binary file, scaled to metres, if finite as an `f32`.
    pub fn scaled(&self, v: f64) -> Option<f32> {
        let s = if self.scale == 1.0 {
            v as f32
        } else {
            (v * self.scale) as f32
        };
        s.is_finite().then_some(s)
    }

    /// Reserves room for `n` more nodes.
    pub fn reserve_nodes(&mut self, n: usize) {
        self.positions.reserve(n);
        self.node_ids.reserve(n);
    }

    /// Nodes so far.
    pub fn node_count(&self) -> usize {
        self.positions.len()
    }

    /// Adds node `id` at `p` (already in metres and finite), refusing an id seen
    /// before.
    pub fn add_node(&mut self, id: u64, p: Vec3, at: Location) -> Result<()> {
        if self.positions.len() >= u32::MAX as usize {
            return Err(err(at, "more than 4294967295 nodes"));
        }
        if !self.index.insert(id) {
            return Err(err(at, format!("node {id} is defined twice")));
        }
        self.positions.push(p);
        self.node_ids.push(id);
        Ok(())
    }

    /// The index of node `id`, if defined.
    pub fn index_of(&self, id: u64) -> Option<u32> {
        self.index.get(id)
    }

    /// The index of node `id`, or an error saying that `element()` refers to a node
    /// that `source` does not define.
    pub fn resolve(
        &self,
        id: u64,
        at: Location,
        element: impl FnOnce() -> String,
        source: &str,
    ) -> Result<u32> {
        self.index_of(id).ok_or_else(|| {
            err(
                at,
                format!(
                    "{} refers to node {id}, which {source} does not define",
                    element()
                ),
            )
        })
    }

    /// Counts one skipped element of type `name`.
    pub fn skip(&mut self, name: &str) {
        self.skip_n(name, 1);
    }

    /// Counts `n` skipped elements of type `name`.
    pub fn skip_n(&mut self, name: &str, n: usize) {
        if n == 0 {
            return;
        }
        match self.skipped.get_mut(name) {
            Some(c) => *c = c.saturating_add(n),
            None => {
                self.skipped.insert(name.to_owned(), n);
            }
        }
    }

    /// The mesh read (turned the right way round if asked:
    /// [`ImportOptions::flip_inside_out`]).
    pub fn finish(mut self) -> MeshFile {
        if self.flip_inside_out {
            let x = &self.positions;
            for t in &mut self.tets {
                if tets_volume(x, &[*t]) < 0.0 {
                    t.swap(1, 2);
                }
            }
            if check_closed(&self.triangles).is_ok() && enclosed_volume(x, &self.triangles) < 0.0 {
                for t in &mut self.triangles {
                    t.swap(1, 2);
                }
            }
        }
        MeshFile {
            positions: self.positions,
            node_ids: self.node_ids,
            tets: self.tets,
            triangles: self.triangles,
            skipped: self.skipped.into_iter().collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_ids_contiguous_then_not() {
        let mut b = MeshBuilder::new(&ImportOptions::default()).unwrap();
        let at = Location::Line(1);
        for id in [5, 6, 7, 100, 8] {
            b.add_node(id, Vec3::ZERO, at).unwrap();
        }
        assert!(b.add_node(6, Vec3::ZERO, at).is_err());
        assert!(b.add_node(100, Vec3::ZERO, at).is_err());
        assert_eq!(b.index_of(5), Some(0));
        assert_eq!(b.index_of(100), Some(3));
        assert_eq!(b.index_of(8), Some(4));
        assert_eq!(b.index_of(9), None);
        assert_eq!(b.index_of(0), None);
        let mut b = MeshBuilder::new(&ImportOptions::default()).unwrap();
        b.add_node(u64::MAX, Vec3::ZERO, at).unwrap();
        b.add_node(0, Vec3::ZERO, at).unwrap();
        assert_eq!(b.index_of(0), Some(1));
        assert_eq!(b.index_of(u64::MAX), Some(0));
    }

    #[test]
    fn capacity_is_capped_by_input() {
        assert_eq!(capacity(u64::MAX, 100, 10), 10);
        assert_eq!(capacity(3, 100, 10), 3);
        assert_eq!(capacity(3, 100, 0), 3);
    }

    #[test]
    fn scale_is_checked() {
        for s in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert!(MeshBuilder::new(&ImportOptions {
                scale: s,
                ..ImportOptions::default()
            })
            .is_err());
        }
    }
}
