//! The voxel stage of [`implicit_tets`](super::implicit_tets): lattice, cell selection,
//! largest component, well-composed repair and the Kuhn tets of the kept cells
//! (steps 1–4 of that module's algorithm, explained in `implicit.rs`).
//!
//! # Well-composed repair
//!
//! Around each lattice point the eight cells form a 2 × 2 × 2 block whose occupancy is
//! one byte (bit `dx + 2dy + 4dz` for cell `(i−1+dx, j−1+dy, k−1+dz)`). A block is
//! critical when one of its six 2 × 2 layers (the four cells around one lattice edge
//! at the point) holds exactly one diagonal pair, or when the block holds exactly two
//! opposite cells or misses exactly two opposite cells. A 256-entry table gives, for
//! each critical byte, the empty cells that may be added; the one with the smallest
//! sdf at its centre is added and the block is looked at again. Sets free of critical
//! blocks are "well composed", and their boundary is a 2-manifold. Cells outside the
//! lattice count as empty; the candidates of a critical block are always inside
//! it, because its kept cells already take both values of every coordinate in
//! which the candidates differ from them.

use super::{sane_length, sane_point};
use crate::geometry::TetMesh;
use glam::Vec3;

/// Largest lattice [`implicit_tets`](super::implicit_tets) builds; for more cells the
/// cell size is raised.
const MAX_LATTICE_CELLS: f64 = (1u64 << 24) as f64;

/// Largest absolute lattice coordinate (m); bounds beyond it are clamped.
const MAX_COORD: f32 = 1.0e9;

/// Kept cells of the lattice over a box, after selection and clean-up (steps 1–3).
pub(super) struct Voxels {
    origin: Vec3,
    cell: f32,
    n: [usize; 3],
    keep: Vec<bool>,
}

impl Voxels {
    /// Lattice, cell selection, largest component and well-composed repair.
    pub(super) fn new(sdf: &impl Fn(Vec3) -> f32, lo: Vec3, hi: Vec3, cell: f32) -> Self {
        let clamp = |v: Vec3| sane_point(v).clamp(Vec3::splat(-MAX_COORD), Vec3::splat(MAX_COORD));
        let (a, b) = (clamp(lo), clamp(hi));
        let (lo, hi) = (a.min(b), a.max(b));
        let ext = (hi - lo).as_dvec3();
        let mut cell = f64::from(sane_length(cell));
        let count = |c: f64| (ext / c).ceil().max(glam::DVec3::ONE);
        while count(cell).element_product() > MAX_LATTICE_CELLS {
            cell *= (count(cell).element_product() / MAX_LATTICE_CELLS).cbrt() * 1.001;
        }
        let nf = count(cell);
        let n = [nf.x as usize, nf.y as usize, nf.z as usize];
        let cell = cell as f32;
        let origin = (lo + hi) * 0.5 - nf.as_vec3() * (0.5 * cell);
        let mut values = Vec::with_capacity(n[0] * n[1] * n[2]);
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let c = Vec3::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5);
                    let v = sdf(origin + c * cell);
                    values.push(if v.is_nan() { f32::INFINITY } else { v });
                }
            }
        }
        let keep = values.iter().map(|&v| v < 0.0).collect();
        let mut vox = Voxels {
            origin,
            cell,
            n,
            keep,
        };
        vox.keep_largest_component();
        vox.make_well_composed(&values);
        vox
    }

    /// Linear index of cell `(i, j, k)`, or `None` outside the lattice.
    fn cell_index(&self, i: isize, j: isize, k: isize) -> Option<usize> {
        let [nx, ny, nz] = self.n.map(|v| v as isize);
        ((0..nx).contains(&i) && (0..ny).contains(&j) && (0..nz).contains(&k))
            .then(|| (i + nx * (j + ny * k)) as usize)
    }

    /// Cells around lattice point `(i, j, k)`: bit `dx + 2dy + 4dz` stands for cell
    /// `(i−1+dx, j−1+dy, k−1+dz)`. Returns the kept mask and the cell indices.
    fn around(&self, i: usize, j: usize, k: usize) -> (u8, [Option<usize>; 8]) {
        let mut occ = 0u8;
        let idx: [Option<usize>; 8] = std::array::from_fn(|b| {
            let (dx, dy, dz) = ((b & 1) as isize, ((b >> 1) & 1) as isize, (b >> 2) as isize);
            self.cell_index(
                i as isize - 1 + dx,
                j as isize - 1 + dy,
                k as isize - 1 + dz,
            )
        });
        for (b, c) in idx.iter().enumerate() {
            if c.is_some_and(|c| self.keep[c]) {
                occ |= 1 << b;
            }
        }
        (occ, idx)
    }

    /// Drop every kept cell outside the largest face-connected component.
    fn keep_largest_component(&mut self) {
        let [nx, ny, _] = self.n;
        let mut label = vec![u32::MAX; self.keep.len()];
        let (mut best, mut best_size, mut stack) = (u32::MAX, 0usize, Vec::new());
        for seed in 0..self.keep.len() {
            if !self.keep[seed] || label[seed] != u32::MAX {
                continue;
            }
            let id = seed as u32;
            label[seed] = id;
            stack.push(seed);
            let mut size = 0;
            while let Some(c) = stack.pop() {
                size += 1;
                let (i, j, k) = (c % nx, (c / nx) % ny, c / (nx * ny));
                let (i, j, k) = (i as isize, j as isize, k as isize);
                for (di, dj, dk) in [
                    (-1, 0, 0),
                    (1, 0, 0),
                    (0, -1, 0),
                    (0, 1, 0),
                    (0, 0, -1),
                    (0, 0, 1),
                ] {
                    if let Some(d) = self.cell_index(i + di, j + dj, k + dk) {
                        if self.keep[d] && label[d] == u32::MAX {
                            label[d] = id;
                            stack.push(d);
                        }
                    }
                }
            }
            if size > best_size {
                (best, best_size) = (id, size);
            }
        }
        for (k, l) in self.keep.iter_mut().zip(&label) {
            *k = *l == best && best != u32::MAX;
        }
    }

    /// Add cells until no edge- or corner-only contacts remain (step 3).
    fn make_well_composed(&mut self, values: &[f32]) {
        let table = critical_table();
        let [nx, ny, nz] = self.n;
        let mut changed = true;
        while changed {
            changed = false;
            for k in 0..=nz {
                for j in 0..=ny {
                    for i in 0..=nx {
                        loop {
                            let (occ, idx) = self.around(i, j, k);
                            let candidates = table[occ as usize];
                            if candidates == 0 {
                                break;
                            }
                            let pick = (0..8)
                                .filter(|b| candidates & (1 << b) != 0)
                                .filter_map(|b| idx[b])
                                .min_by(|&a, &b| values[a].total_cmp(&values[b]));
                            let Some(c) = pick else { break };
                            self.keep[c] = true;
                            changed = true;
                        }
                    }
                }
            }
        }
    }

    /// Map from lattice point to compact node index (`u32::MAX` when unused), and the
    /// boundary flag of each compact node.
    fn nodes(&self) -> (Vec<u32>, Vec<bool>) {
        let [nx, ny, nz] = self.n;
        let mut map = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
        let mut boundary = Vec::new();
        for k in 0..=nz {
            for j in 0..=ny {
                for i in 0..=nx {
                    let (occ, _) = self.around(i, j, k);
                    if occ == 0 {
                        map.push(u32::MAX);
                    } else {
                        map.push(boundary.len() as u32);
                        boundary.push(occ != 0xff);
                    }
                }
            }
        }
        (map, boundary)
    }

    /// Number of nodes the mesh of these cells will have.
    pub(super) fn node_count(&self) -> usize {
        self.nodes().1.len()
    }

    /// Edge of the lattice cells (m); may exceed the requested size (lattice cap).
    pub(super) fn cell(&self) -> f32 {
        self.cell
    }

    /// The Kuhn tets of the kept cells on the lattice (step 4), and the boundary flag
    /// of each node.
    pub(super) fn lattice_mesh(&self) -> (TetMesh, Vec<bool>) {
        let (map, boundary) = self.nodes();
        let [nx, ny, nz] = self.n;
        let node = |i: usize, j: usize, k: usize| map[i + (nx + 1) * (j + (ny + 1) * k)];
        let mut positions = Vec::with_capacity(boundary.len());
        for k in 0..=nz {
            for j in 0..=ny {
                for i in 0..=nx {
                    if node(i, j, k) != u32::MAX {
                        let l = Vec3::new(i as f32, j as f32, k as f32);
                        positions.push(self.origin + l * self.cell);
                    }
                }
            }
        }
        let mut tets = Vec::new();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    if !self.keep[i + nx * (j + ny * k)] {
                        continue;
                    }
                    let corner = |c: usize| node(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2));
                    tets.extend(super::boxes::KUHN_TETS.iter().map(|t| t.map(corner)));
                }
            }
        }
        (TetMesh { positions, tets }, boundary)
    }
}

/// For each 8-bit occupancy of a 2 × 2 × 2 block, the mask of empty cells one of which
/// must be filled to remove a critical (edge- or corner-only) contact; 0 if none.
fn critical_table() -> [u8; 256] {
    let mut table = [0u8; 256];
    for (occ, entry) in table.iter_mut().enumerate() {
        let bit = |b: usize| occ & (1 << b) != 0;
        // Edge contacts: the four cells sharing one lattice edge through the centre.
        'groups: for axis in 0..3 {
            for side in 0..2 {
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let cell = |a: usize, b: usize| (side << axis) | (a << u) | (b << v);
                let (c00, c10, c01, c11) = (cell(0, 0), cell(1, 0), cell(0, 1), cell(1, 1));
                let diag =
                    |p: usize, q: usize, r: usize, s: usize| bit(p) && bit(q) && !bit(r) && !bit(s);
                if diag(c00, c11, c10, c01) {
                    *entry = (1 << c10 | 1 << c01) as u8;
                    break 'groups;
                }
                if diag(c10, c01, c00, c11) {
                    *entry = (1 << c00 | 1 << c11) as u8;
                    break 'groups;
                }
            }
        }
        // Corner contacts: only two opposite cells kept, or only two opposite missing.
        for b in 0..4usize {
            let pair = (1usize << b) | (1 << (7 - b));
            if *entry == 0 && (occ == pair || occ == 0xff ^ pair) {
                *entry = !(occ as u8);
            }
        }
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_is_capped() {
        let v = Voxels::new(&|_| 1.0, Vec3::ZERO, Vec3::ONE, 1e-6);
        assert!(v.n.iter().product::<usize>() <= 1 << 24);
        assert!(v.cell() > 1e-6);
    }

    #[test]
    fn critical_table_cases() {
        let t = critical_table();
        assert_eq!(t[0], 0);
        assert_eq!(t[0xff], 0);
        assert_eq!(t[0b1000_0001], 0b0111_1110); // corner-only contact
        assert_eq!(t[0b0111_1110], 0b1000_0001); // corner-only hole
        assert_ne!(t[0b0000_1001], 0); // edge-only contact in the z = 0 layer
        assert_eq!(t[0b0000_0011], 0); // face contact is fine
        assert_eq!(t[0b0000_0001], 0);
    }
}
