//! Structured box meshes: a lattice of cuboid cells, six tets per cell.
//!
//! # Lattice and numbering
//!
//! A box with `nx × ny × nz` cells has `(nx+1)(ny+1)(nz+1)` nodes on the lattice points
//! `(i, j, k)`, `0 ≤ i ≤ nx` etc., stored at index `i + (nx+1)(j + (ny+1)k)`: `i`
//! (the x direction) varies fastest, `k` (z) slowest.
//!
//! # Kuhn split
//!
//! In lattice units a cell is the cube `[0,1]³`; number its corners by the bit pattern
//! `dx + 2 dy + 4 dz`. For each of the 3! = 6 orderings `(a, b, c)` of the axes, the
//! points with `u_a ≥ u_b ≥ u_c` form a tet: its corners are the four points visited
//! when walking from corner 0 to corner 7 one axis at a time in that order. Every point
//! of the cube satisfies at least one ordering of its coordinates and almost every
//! point exactly one, so the six tets tile the cube, each with volume 1/6. All six
//! contain the main diagonal 0–7.
//!
//! On a square face of the cell (say `u_a = 1`) the tets cut the square along the
//! diagonal from its lowest to its highest corner. Because every cell uses the same
//! diagonal direction, the neighbour sharing that face cuts it identically, so the
//! triangles match across cells and the mesh is conforming. For the even orderings the
//! walk order already gives a positive orientation; for the odd ones the last two
//! vertices are swapped. Scaling the axes by positive factors keeps all of this, so cuboid cells
//! work the same way.

use super::{sane_length, sane_point};
use crate::geometry::TetMesh;
use glam::Vec3;

/// Largest cell count accepted per axis; more is clamped to this.
const MAX_CELLS_PER_AXIS: u32 = 1024;

/// The six Kuhn tets of the unit cell as corner numbers `dx + 2 dy + 4 dz`, each
/// positively oriented: for the axis order `(a, b, c)` the walk `0, e_a, e_a + e_b, 7`,
/// with the last two swapped for odd orders. Listed in lexicographic axis order.
pub(super) const KUHN_TETS: [[usize; 4]; 6] = [
    [0, 1, 3, 7], // x, y, z
    [0, 1, 7, 5], // x, z, y (swapped)
    [0, 2, 7, 3], // y, x, z (swapped)
    [0, 2, 6, 7], // y, z, x
    [0, 4, 5, 7], // z, x, y
    [0, 4, 7, 6], // z, y, x (swapped)
];

/// Cell counts clamped into `1..=1024` per axis, as [`box_tets`] uses them.
fn clamp_cells(cells: [u32; 3]) -> [u32; 3] {
    cells.map(|c| c.clamp(1, MAX_CELLS_PER_AXIS))
}

/// Index of lattice node `(i, j, k)` in a [`box_tets`] mesh with `cells` cells per axis:
/// `i + (nx+1)(j + (ny+1)k)`.
///
/// `cells` is clamped exactly as [`box_tets`] clamps it. The result is meaningful only
/// for `i ≤ nx`, `j ≤ ny`, `k ≤ nz`; other inputs give an unspecified (wrapped) value
/// rather than a panic.
#[must_use]
pub fn box_node_index(cells: [u32; 3], i: u32, j: u32, k: u32) -> u32 {
    let [nx, ny, _] = clamp_cells(cells);
    let row = (ny + 1).wrapping_mul(k).wrapping_add(j);
    (nx + 1).wrapping_mul(row).wrapping_add(i)
}

/// Indices of the nodes on one face of a [`box_tets`] box, in increasing order.
///
/// `axis` is 0 (x), 1 (y) or 2 (z) (larger values are clamped to 2); `max_side` picks the
/// face at `origin + size` along that axis, otherwise the face at `origin`. For example
/// `box_face_nodes(cells, 2, false)` lists the bottom nodes (`k = 0`, z = `origin.z`).
#[must_use]
pub fn box_face_nodes(cells: [u32; 3], axis: usize, max_side: bool) -> Vec<u32> {
    let n = clamp_cells(cells);
    let axis = axis.min(2);
    let fixed = if max_side { n[axis] } else { 0 };
    let mut out = Vec::new();
    for k in 0..=n[2] {
        for j in 0..=n[1] {
            for i in 0..=n[0] {
                if [i, j, k][axis] == fixed {
                    out.push(box_node_index(n, i, j, k));
                }
            }
        }
    }
    out
}

/// A box from `origin` to `origin + size` (m) split into `nx × ny × nz` cuboid cells,
/// six positively oriented Kuhn tets per cell (consistent diagonals, conforming).
///
/// Node `(i, j, k)` sits at `origin + size * (i/nx, j/ny, k/nz)` with index
/// [`box_node_index`]; cells are cubic when `size` is proportional to `cells`. Tets are
/// emitted cell by cell in the same i-fastest order, six per cell, in lexicographic
/// order of the axis walks (xyz, xzy, yxz, yzx, zxy, zyx); each starts at the cell's
/// lowest corner and has the highest corner as its third (odd walks) or fourth vertex.
///
/// Out-of-range input is clamped: each cell count into `1..=1024`, each size component
/// that is non-finite or below [`MIN_LENGTH`](super::MIN_LENGTH) to `MIN_LENGTH`, and
/// non-finite `origin` components to 0.
#[must_use]
pub fn box_tets(origin: Vec3, size: Vec3, cells: [u32; 3]) -> TetMesh {
    let n = clamp_cells(cells);
    let origin = sane_point(origin);
    let size = Vec3::new(
        sane_length(size.x),
        sane_length(size.y),
        sane_length(size.z),
    );
    let [nx, ny, nz] = n;
    let node_count = ((nx + 1) * (ny + 1) * (nz + 1)) as usize;
    let mut positions = Vec::with_capacity(node_count);
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                let f = Vec3::new(
                    i as f32 / nx as f32,
                    j as f32 / ny as f32,
                    k as f32 / nz as f32,
                );
                positions.push(origin + size * f);
            }
        }
    }
    let mut tets = Vec::with_capacity(6 * (nx * ny * nz) as usize);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let corner = |c: usize| {
                    let (dx, dy, dz) = ((c & 1) as u32, ((c >> 1) & 1) as u32, (c >> 2) as u32);
                    box_node_index(n, i + dx, j + dy, k + dz)
                };
                tets.extend(KUHN_TETS.iter().map(|t| t.map(corner)));
            }
        }
    }
    TetMesh { positions, tets }
}

#[cfg(test)]
mod tests {
    use super::super::check;
    use super::*;

    fn check_box(origin: Vec3, size: Vec3, cells: [u32; 3]) {
        let m = box_tets(origin, size, cells);
        let [nx, ny, nz] = cells.map(|c| c as usize);
        assert_eq!(m.positions.len(), (nx + 1) * (ny + 1) * (nz + 1));
        assert_eq!(m.tets.len(), 6 * nx * ny * nz);
        let cell_vol = f64::from(size.x * size.y * size.z) / (nx * ny * nz) as f64;
        for t in 0..m.tets.len() {
            let v = f64::from(m.tet_volume(t));
            assert!(v > 0.0, "tet {t} volume {v}");
            assert!((v - cell_vol / 6.0).abs() < 1e-4 * cell_vol, "tet {t}");
        }
        let expect = f64::from(size.x * size.y * size.z);
        let vol = m.volume();
        assert!((vol - expect).abs() <= 1e-5 * expect, "{vol} vs {expect}");
        let b = m.boundary_triangles();
        assert_eq!(b.len(), 4 * (nx * ny + ny * nz + nz * nx));
        assert!(check::closed_manifold_edges(&b));
        assert!(check::consistently_wound(&b));
        assert!(check::manifold_vertices(&b));
        assert_eq!(check::euler(&b), 2);
        // Boundary area equals the box's surface area.
        let s = crate::geometry::TriMesh {
            positions: m.positions.clone(),
            triangles: b.clone(),
        };
        let area = 2.0 * f64::from(size.x * size.y + size.y * size.z + size.z * size.x);
        assert!((s.area() - area).abs() < 1e-5 * area);
        println!(
            "box {cells:?}: {} nodes, {} tets, volume {vol:.6e} (exact {expect:.6e}), {} boundary tris",
            m.positions.len(),
            m.tets.len(),
            b.len()
        );
    }

    #[test]
    fn boxes_are_conforming_and_positive() {
        check_box(Vec3::ZERO, Vec3::ONE, [1, 1, 1]);
        check_box(
            Vec3::new(-0.1, 0.2, 0.3),
            Vec3::new(0.3, 0.2, 0.1),
            [3, 2, 1],
        );
        check_box(Vec3::splat(-0.05), Vec3::splat(0.1), [5, 6, 7]);
    }

    #[test]
    fn node_numbering_and_positions() {
        let cells = [3, 2, 4];
        let (o, s) = (Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.3, 0.2, 0.4));
        let m = box_tets(o, s, cells);
        for (i, j, k) in [(0, 0, 0), (3, 0, 0), (1, 2, 3), (3, 2, 4)] {
            let p = m.positions[box_node_index(cells, i, j, k) as usize];
            let want = o + Vec3::new(i as f32 * 0.1, j as f32 * 0.1, k as f32 * 0.1);
            assert!(p.distance(want) < 1e-6, "{p} vs {want}");
        }
        assert_eq!(box_node_index(cells, 1, 2, 3), 1 + 4 * (2 + 3 * 3));
        let top = box_face_nodes(cells, 2, true);
        assert_eq!(top.len(), 4 * 3);
        assert!(top
            .iter()
            .all(|&n| (m.positions[n as usize].z - 3.4).abs() < 1e-6));
        let left = box_face_nodes(cells, 0, false);
        assert_eq!(left.len(), 3 * 5);
        assert!(left
            .iter()
            .all(|&n| (m.positions[n as usize].x - 1.0).abs() < 1e-6));
    }

    #[test]
    fn bad_parameters_are_clamped() {
        let m = box_tets(Vec3::NAN, Vec3::new(f32::INFINITY, -1.0, 0.0), [0, 0, 0]);
        assert_eq!(m.positions.len(), 8);
        assert_eq!(m.tets.len(), 6);
        assert!(m.positions.iter().all(|p| p.is_finite()));
        assert!((0..6).all(|t| m.tet_volume(t) > 0.0));
        // Huge coordinates do not panic.
        let _ = box_node_index([u32::MAX; 3], u32::MAX, u32::MAX, u32::MAX);
    }
}
