//! Tet meshes of implicit solids (signed distance-like functions).
//!
//! # Input
//!
//! The solid is `{p : sdf(p) < 0}` for a signed function that is negative inside,
//! positive outside and close to the Euclidean distance near its zero set (only the
//! sign is used to pick cells; the surface snap below needs a usable gradient).
//!
//! # Algorithm
//!
//! 1. **Lattice.** The box `[lo, hi]` is covered by `n = ceil((hi − lo) / cell)` cubic
//!    cells per axis, centred on the box.
//! 2. **Cell selection.** A cell is kept when the sdf at its centre is negative. This
//!    is the midpoint rule for the indicator function: the kept voxels enclose about
//!    the right volume (cells cut by the surface are kept or dropped roughly half the
//!    time), and every node of the voxel boundary lies within half a cell diagonal
//!    (`0.87 cell`) of the true surface, which the snap of step 5 then closes.
//! 3. **Clean-up.** Only the largest face-connected set of kept cells survives, so a
//!    shape that falls apart at this resolution gives one body. The set is then made
//!    *well composed*: wherever two kept cells meet only along an edge (a 2 × 2 block
//!    around a lattice edge with one diagonal kept and the other empty) or only at a
//!    corner (a 2 × 2 × 2 block holding just two opposite cells, or missing just two
//!    opposite cells), the empty cell with the smallest sdf in that block is added.
//!    Cells are only ever added, each next to a kept one, so this terminates, keeps
//!    the set connected, and leaves a boundary that is a closed 2-manifold: no edge
//!    or node of the surface is pinched.
//! 4. **Tets.** Every kept cell gets the six Kuhn tets of [`box_tets`](super::box_tets)
//!    (consistent diagonals, so the mesh is conforming). Only lattice points that are
//!    a corner of a kept cell become nodes, numbered compactly in lattice order (x
//!    fastest), so no node is without a tet. A node is on the boundary exactly when
//!    some of its eight surrounding cells is not kept.
//! 5. **Surface snap.** Each boundary node runs a few Newton steps on the sdf value,
//!    `x ← x − f(x) ∇f(x) / |∇f(x)|²`, with a central-difference gradient
//!    (step `0.02 cell`); the total move from the lattice point is capped at
//!    [`MAX_BOUNDARY_MOVE`] cells. The move is accepted only if every tet that
//!    contains the node keeps `6V ≥` [`MIN_TET_QUALITY`]` · cell³` (an undeformed Kuhn
//!    tet has `6V = cell³`); otherwise it is halved and retried up to four times, and
//!    the node stays where it was if none passes. Nodes move one at a time against
//!    the current positions of their neighbours, so every tet satisfies the bound
//!    after every accepted move, hence at the end. Two sweeps are made, so a node that
//!    was blocked by a not-yet-moved neighbour gets a second chance.
//!
//! The result is deterministic. Its cost is one sdf evaluation per lattice cell plus
//! a few dozen per boundary node.
//!
//! The quality bound is 0.2 rather than a looser 0.05: the tets it protects are the
//! ones with all four nodes on the surface (at convex staircase edges), which would
//! otherwise be flattened. On a sphere at `cell = r/8` the stricter bound costs only
//! 0.03 cell of RMS surface deviation (0.13 instead of 0.10) and 0.16 % of volume,
//! while with 0.05 about 4.5 % of the tets ended below `6V = 0.2 cell³`.

use super::voxels::Voxels;
use crate::geometry::TetMesh;
use glam::Vec3;

/// Quality bound of [`implicit_tets`]: after the surface snap every tet has
/// `6V ≥ MIN_TET_QUALITY · cell³` (an undeformed Kuhn tet has `6V = cell³`).
pub const MIN_TET_QUALITY: f32 = 0.2;

/// Largest distance, in cells, that [`implicit_tets`] moves a boundary node from its
/// lattice point.
pub const MAX_BOUNDARY_MOVE: f32 = 0.5;

/// Six times the signed volume of tet `t`.
fn six_volume(p: &[Vec3], t: [u32; 4]) -> f32 {
    let [a, b, c, d] = t.map(|i| p[i as usize]);
    (b - a).cross(c - a).dot(d - a)
}

/// Newton iteration on the sdf value from `x` (step 5); returns the end point.
fn newton(sdf: &impl Fn(Vec3) -> f32, mut x: Vec3, cell: f32) -> Vec3 {
    let h = 0.02 * cell;
    for _ in 0..4 {
        let f = sdf(x);
        let g = Vec3::new(
            sdf(x + Vec3::X * h) - sdf(x - Vec3::X * h),
            sdf(x + Vec3::Y * h) - sdf(x - Vec3::Y * h),
            sdf(x + Vec3::Z * h) - sdf(x - Vec3::Z * h),
        ) / (2.0 * h);
        let step = g * (f / g.length_squared());
        if !step.is_finite() {
            break;
        }
        x -= step.clamp_length_max(MAX_BOUNDARY_MOVE * cell);
        if step.length() < 1e-4 * cell {
            break;
        }
    }
    x
}

/// Move boundary nodes onto the zero set without breaking the quality bound.
fn snap_boundary(mesh: &mut TetMesh, boundary: &[bool], sdf: &impl Fn(Vec3) -> f32, cell: f32) {
    let nn = mesh.positions.len();
    let mut start = vec![0usize; nn + 1];
    for t in &mesh.tets {
        for &v in t {
            start[v as usize + 1] += 1;
        }
    }
    for v in 0..nn {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut incident = vec![0u32; start[nn]];
    for (ti, t) in mesh.tets.iter().enumerate() {
        for &v in t {
            incident[fill[v as usize]] = ti as u32;
            fill[v as usize] += 1;
        }
    }
    let bound = MIN_TET_QUALITY * cell * cell * cell;
    let max_move = MAX_BOUNDARY_MOVE * cell;
    let lattice = mesh.positions.clone();
    for _sweep in 0..2 {
        for v in (0..nn).filter(|&v| boundary[v]) {
            let current = mesh.positions[v];
            let target = newton(sdf, current, cell);
            let target = lattice[v] + (target - lattice[v]).clamp_length_max(max_move);
            if !target.is_finite() || target.distance(current) < 1e-4 * cell {
                continue;
            }
            let mut accepted = false;
            let mut t = 1.0;
            for _ in 0..5 {
                mesh.positions[v] = current + (target - current) * t;
                let ok = incident[start[v]..start[v + 1]]
                    .iter()
                    .all(|&ti| six_volume(&mesh.positions, mesh.tets[ti as usize]) >= bound);
                if ok {
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            if !accepted {
                mesh.positions[v] = current;
            }
        }
    }
}

/// A tet mesh of the solid `{p : sdf(p) < 0}` inside the box `[lo, hi]` (m), built on
/// a lattice of cubic cells of edge `cell` (m): Kuhn tets of the kept cells with the
/// boundary nodes snapped onto the zero level set (see the module docs for the rules).
///
/// Guarantees: every tet is positively oriented with `6V ≥ MIN_TET_QUALITY · cell³`;
/// the cells form one face-connected piece whose boundary is a closed 2-manifold; the
/// nodes are numbered compactly and each belongs to at least one tet. Interior nodes
/// stay on the lattice; boundary nodes move at most `MAX_BOUNDARY_MOVE · cell`.
///
/// The solid is cut off at the box; nodes on such cut faces are still pulled toward
/// the zero set (by at most `MAX_BOUNDARY_MOVE · cell`), so leave a margin of a cell or
/// two around the shape. If no cell centre is inside, the mesh is empty.
///
/// Out-of-range input is clamped: non-finite bound components become 0, bounds
/// beyond ±1e9 m are clamped, swapped bounds are reordered, a non-finite or too small
/// `cell` becomes [`MIN_LENGTH`](super::MIN_LENGTH), each axis has at least one cell,
/// and if the lattice would exceed 2²⁴ cells the cell edge is enlarged until it fits.
/// `NaN` sdf values count as outside.
#[must_use]
pub fn implicit_tets(sdf: impl Fn(Vec3) -> f32, lo: Vec3, hi: Vec3, cell: f32) -> TetMesh {
    mesh_from_voxels(&Voxels::new(&sdf, lo, hi, cell), &sdf)
}

/// Steps 4–5: the Kuhn tets of `vox` with the boundary snapped to the zero set of `sdf`.
pub(super) fn mesh_from_voxels(vox: &Voxels, sdf: &impl Fn(Vec3) -> f32) -> TetMesh {
    let (mut mesh, boundary) = vox.lattice_mesh();
    snap_boundary(&mut mesh, &boundary, sdf, vox.cell());
    mesh
}

#[cfg(test)]
mod tests {
    use super::super::check;
    use super::*;
    use std::f64::consts::PI;

    fn sphere_case(r: f32, cell: f32) -> (TetMesh, f64) {
        let c = Vec3::new(0.01, -0.02, 0.03);
        let sdf = |p: Vec3| p.distance(c) - r;
        let m = implicit_tets(
            sdf,
            c - Vec3::splat(1.2 * r),
            c + Vec3::splat(1.2 * r),
            cell,
        );
        let exact = 4.0 / 3.0 * PI * f64::from(r).powi(3);
        let bound = MIN_TET_QUALITY * cell.powi(3);
        let min6v = (0..m.tets.len())
            .map(|t| 6.0 * m.tet_volume(t))
            .fold(f32::INFINITY, f32::min);
        assert!(min6v >= bound * 0.999, "min 6V {min6v} < {bound}");
        let b = m.boundary_triangles();
        assert!(check::closed_manifold_edges(&b));
        assert!(check::consistently_wound(&b));
        assert!(check::manifold_vertices(&b));
        assert_eq!(check::euler(&b), 2);
        let mut used = vec![false; m.positions.len()];
        m.tets
            .iter()
            .flatten()
            .for_each(|&v| used[v as usize] = true);
        assert!(used.iter().all(|&u| u));
        let on_surface = b
            .iter()
            .flatten()
            .map(|&v| (m.positions[v as usize].distance(c) - r).abs())
            .fold(0.0f32, f32::max);
        let v = m.volume();
        println!(
            "sphere r={r} cell={cell}: {} nodes, {} tets, volume {v:.6e} vs {exact:.6e} \
             (rel err {:.4}), min 6V/cell³ {:.3}, max |sdf| on boundary {:.3} cell",
            m.positions.len(),
            m.tets.len(),
            (v - exact) / exact,
            min6v / cell.powi(3),
            on_surface / cell
        );
        (m, (v - exact) / exact)
    }

    #[test]
    fn sphere_volume_quality_and_closed_boundary() {
        let r = 0.05;
        let (_, err) = sphere_case(r, r / 8.0);
        assert!(err.abs() < 0.05);
        let (_, err_fine) = sphere_case(r, r / 16.0);
        assert!(err_fine.abs() < 0.02);
        let (m, _) = sphere_case(r, r / 2.0);
        assert!(!m.tets.is_empty());
    }

    #[test]
    fn largest_component_only() {
        // Two disjoint balls of different sizes: only the bigger one survives.
        let (a, b) = (Vec3::new(-0.05, 0.0, 0.0), Vec3::new(0.06, 0.0, 0.0));
        let sdf = |p: Vec3| (p.distance(a) - 0.04).min(p.distance(b) - 0.02);
        let lo = Vec3::new(-0.1, -0.05, -0.05);
        let m = implicit_tets(sdf, lo, -lo, 0.005);
        assert!(m.positions.iter().all(|p| p.x < 0.0));
        let comps = check::components(m.positions.len(), m.tets.iter().map(|t| t.to_vec()));
        assert_eq!(comps, 1);
    }

    /// Mesh of a hand-picked set of unit cells in `[0, 4]³` (sdf −0.5 in them, +0.5 out).
    fn cells_case(cells: &[[i32; 3]]) -> TetMesh {
        let sdf = |p: Vec3| {
            let c = p.floor().as_ivec3().to_array();
            if cells.contains(&c) {
                -0.5
            } else {
                0.5
            }
        };
        let m = implicit_tets(sdf, Vec3::ZERO, Vec3::splat(4.0), 1.0);
        let b = m.boundary_triangles();
        assert!(check::closed_manifold_edges(&b) && check::manifold_vertices(&b));
        assert!(check::consistently_wound(&b));
        assert!((0..m.tets.len()).all(|t| m.tet_volume(t) > 0.0));
        assert!(m.tets.len() > 6 * cells.len(), "repair added cells");
        m
    }

    #[test]
    fn manifold_repair() {
        // Edge-only contact between (0,0,0) and (1,1,0), joined through the layer above.
        cells_case(&[[0, 0, 0], [1, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1]]);
        // Corner-only contact between (1,1,1) and (2,2,2), joined by a path around.
        let path = [
            [1, 1, 1],
            [1, 1, 0],
            [2, 1, 0],
            [3, 1, 0],
            [3, 1, 1],
            [3, 1, 2],
            [3, 2, 2],
            [2, 2, 2],
        ];
        cells_case(&path);
    }

    #[test]
    fn degenerate_inputs() {
        let m = implicit_tets(
            |p: Vec3| p.length() - 1.0,
            Vec3::splat(2.0),
            Vec3::splat(3.0),
            0.1,
        );
        assert!(m.positions.is_empty() && m.tets.is_empty());
        let m = implicit_tets(|_| -1.0, Vec3::NAN, Vec3::splat(1e-5), f32::NAN);
        assert!(!m.tets.is_empty() && m.positions.iter().all(|p| p.is_finite()));
        assert_eq!(m.tets.len(), 6 * 1000);
        let m = implicit_tets(|_| f32::NAN, -Vec3::ONE, Vec3::ONE, 0.5);
        assert!(m.tets.is_empty());
    }
}
