//! Splitting linear volume cells (hexahedra, wedges, pyramids) into tets and quads
//! into triangles, the same way in every reader.
//!
//! # The split
//! A cell is split by *pulling* from its corner with the smallest global node index
//! `v`: every face that does not hold `v` is cut into triangles, and each triangle
//! with `v` makes a tet. A quad face is cut along the diagonal through its own
//! smallest-index corner. The faces that do hold `v` are then cut along the diagonal
//! through `v`, which is again their smallest-index corner, so every quad face in a
//! mesh is cut along the diagonal through its smallest-index corner whichever cell
//! it is seen from: neighbouring cells (hex against hex, hex against wedge or
//! pyramid) get matching triangles on the face they share, and the tets conform.
//!
//! For a convex cell every such tet has positive volume `(x1 − x0) × (x2 − x0) ·
//! (x3 − x0)` when the cell's corners are ordered the right way round (VTK's order
//! for a hexahedron and a pyramid: the base `0 1 2 3` wound so that its normal points
//! into the cell, towards the top `4 5 6 7` or the apex `4`). A hexahedron gives 6
//! tets, a wedge 3, a pyramid 2, and their volumes add up to the cell's (for a cell
//! with planar faces). A cell with a repeated node (a hexahedron collapsed into a
//! wedge, as some writers store one) loses the tets that would be flat.

/// A cell shape: its outward faces as lists of corners (counter-clockwise seen from
/// outside), in the corner order that the readers bring cells to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// 8 corners: the base `0 1 2 3` (normal towards the top) and the top `4 5 6 7`
    /// above it, `i + 4` above `i` (VTK type 12, Gmsh type 5).
    Hex,
    /// 6 corners: the base triangle `0 1 2` (normal towards the top) and the top
    /// `3 4 5`, `i + 3` above `i` (Gmsh type 6; VTK's wedge has its base the other
    /// way round, see [`vtk_wedge`]).
    Wedge,
    /// 5 corners: the base `0 1 2 3` (normal towards the apex) and the apex `4` (VTK
    /// type 14, Gmsh type 7).
    Pyramid,
}

const HEX_FACES: [&[usize]; 6] = [
    &[0, 3, 2, 1],
    &[4, 5, 6, 7],
    &[0, 1, 5, 4],
    &[1, 2, 6, 5],
    &[2, 3, 7, 6],
    &[3, 0, 4, 7],
];
const WEDGE_FACES: [&[usize]; 5] = [
    &[0, 2, 1],
    &[3, 4, 5],
    &[0, 1, 4, 3],
    &[1, 2, 5, 4],
    &[2, 0, 3, 5],
];
const PYRAMID_FACES: [&[usize]; 5] = [
    &[0, 3, 2, 1],
    &[0, 1, 4],
    &[1, 2, 4],
    &[2, 3, 4],
    &[3, 0, 4],
];

impl Shape {
    /// The number of corners.
    #[must_use]
    pub fn corners(self) -> usize {
        match self {
            Self::Hex => 8,
            Self::Wedge => 6,
            Self::Pyramid => 5,
        }
    }

    fn faces(self) -> &'static [&'static [usize]] {
        match self {
            Self::Hex => &HEX_FACES,
            Self::Wedge => &WEDGE_FACES,
            Self::Pyramid => &PYRAMID_FACES,
        }
    }
}

/// A VTK wedge (type 13) in the corner order of [`Shape::Wedge`]: VTK winds the base
/// `0 1 2` with its normal pointing away from the top `3 4 5`, so the top becomes the
/// base. A slice of another length than 6 gives zeros (which split to nothing).
#[must_use]
pub fn vtk_wedge(c: &[u32]) -> [u32; 6] {
    match *c {
        [a, b, cc, d, e, f] => [d, e, f, a, b, cc],
        _ => [0; 6],
    }
}

/// The two triangles of a quad `a b c d` (as wound), cut along the diagonal through
/// its smallest-index corner.
#[must_use]
pub fn split_quad([a, b, c, d]: [u32; 4]) -> [[u32; 3]; 2] {
    let m = a.min(b).min(c).min(d);
    if m == a || m == c {
        [[a, b, c], [a, c, d]]
    } else {
        [[b, c, d], [b, d, a]]
    }
}

/// Splits a cell of `shape` with corners `c` (global node indices, `shape.corners()`
/// of them; otherwise nothing is added) into tets (see the [module docs](self)),
/// appending them to `out`.
pub fn split_cell(shape: Shape, c: &[u32], out: &mut Vec<[u32; 4]>) {
    if c.len() != shape.corners() {
        return;
    }
    let Some(&v) = c.iter().min() else { return };
    for face in shape.faces() {
        let g: Vec<u32> = face.iter().filter_map(|&k| c.get(k).copied()).collect();
        if g.contains(&v) {
            continue;
        }
        let tris: Vec<[u32; 3]> = match *g.as_slice() {
            [a, b, cc] => vec![[a, b, cc]],
            [a, b, cc, d] => split_quad([a, b, cc, d]).to_vec(),
            _ => Vec::new(),
        };
        for [p, q, r] in tris {
            let t = [p, r, q, v];
            let distinct = (0..4).all(|i| (i + 1..4).all(|j| t[i] != t[j]));
            if distinct {
                out.push(t);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::measure::tets_volume;
    use glam::Vec3;

    fn cube() -> Vec<Vec3> {
        [
            [0., 0., 0.],
            [1., 0., 0.],
            [1., 1., 0.],
            [0., 1., 0.],
            [0., 0., 1.],
            [1., 0., 1.],
            [1., 1., 1.],
            [0., 1., 1.],
        ]
        .map(Vec3::from_array)
        .to_vec()
    }

    #[test]
    fn every_numbering_of_a_cube_gives_six_positive_tets() {
        let x = cube();
        // Relabel the cube's corners by every rotation of the index order.
        for shift in 0..8u32 {
            let perm: Vec<u32> = (0..8).map(|i| (i * 3 + shift) % 8).collect();
            let mut pos = vec![Vec3::ZERO; 8];
            for (i, &p) in perm.iter().enumerate() {
                pos[p as usize] = x[i];
            }
            let mut tets = Vec::new();
            split_cell(Shape::Hex, &perm, &mut tets);
            assert_eq!(tets.len(), 6);
            for t in &tets {
                assert!(tets_volume(&pos, &[*t]) > 0.0, "{t:?}");
            }
            assert!((tets_volume(&pos, &tets) - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn wedge_and_pyramid() {
        let x = cube();
        let mut tets = Vec::new();
        split_cell(Shape::Wedge, &[0, 1, 3, 4, 5, 7], &mut tets);
        assert_eq!(tets.len(), 3);
        assert!((tets_volume(&x, &tets) - 0.5).abs() < 1e-6);
        let mut x = x;
        x.push(Vec3::new(0.5, 0.5, 1.0));
        let mut tets = Vec::new();
        split_cell(Shape::Pyramid, &[3, 0, 1, 2, 8], &mut tets);
        assert_eq!(tets.len(), 2);
        assert!(tets.iter().all(|t| tets_volume(&x, &[*t]) > 0.0));
        assert!((tets_volume(&x, &tets) - 1.0 / 3.0).abs() < 1e-6);
    }
}
