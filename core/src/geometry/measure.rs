//! Measures of meshes written once: a tet's signed volume, the volume a closed
//! surface encloses, and the check that a triangle set is a closed, consistently
//! wound surface. The builder, the observables, the outputs and the
//! tetrahedralizer all use these.

use glam::Vec3;

/// Signed volume of the tet with corners `p` (m³): `(b − a) × (c − a) · (d − a) / 6`,
/// positive for a positively oriented tet.
#[must_use]
pub fn tet_volume(p: [Vec3; 4]) -> f32 {
    (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]) / 6.0
}

/// Signed volume (m³) enclosed by the triangles `tris` over positions `x`, by the
/// divergence theorem, `Σ a · (b × c) / 6` summed in `f64`: positive for an outward
/// wound closed surface.
///
/// # Panics
/// If a triangle refers to a position outside `x`.
#[must_use]
pub fn enclosed_volume(x: &[Vec3], tris: &[[u32; 3]]) -> f64 {
    tris.iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| x[i as usize].as_dvec3());
            a.cross(b).dot(c)
        })
        .sum::<f64>()
        / 6.0
}

/// Sum of the signed volumes (m³) of the tets `tets` over positions `x`, each
/// computed and summed in `f64`.
///
/// # Panics
/// If a tet refers to a position outside `x`.
#[must_use]
pub fn tets_volume(x: &[Vec3], tets: &[[u32; 4]]) -> f64 {
    tets.iter()
        .map(|t| {
            let [a, b, c, d] = t.map(|i| x[i as usize].as_dvec3());
            (b - a).cross(c - a).dot(d - a)
        })
        .sum::<f64>()
        / 6.0
}

/// Why a triangle set is not a closed, consistently wound surface (the first defect
/// in the order of the edges' lower, then higher node).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceDefect {
    /// The edge lies in `triangles` triangles, not two: 1 is a hole's rim, more is
    /// non-manifold. `edge` is (lower node, higher node).
    EdgeCount {
        /// The edge, lower node first.
        edge: [u32; 2],
        /// How many triangles hold it.
        triangles: usize,
    },
    /// Two triangles traverse the edge in the same direction (their windings
    /// disagree).
    SameDirection {
        /// The edge, lower node first.
        edge: [u32; 2],
        /// The two triangles, lower index first.
        triangles: [usize; 2],
        /// Whether both run from the lower node to the higher.
        forward: bool,
    },
}

/// Check that every undirected edge of `tris` lies in exactly two triangles that
/// traverse it in opposite directions.
///
/// # Errors
/// The first edge that does not ([`SurfaceDefect`]).
pub fn check_closed(tris: &[[u32; 3]]) -> Result<(), SurfaceDefect> {
    // (min, max, triangle, forward)
    let mut half: Vec<(u32, u32, usize, bool)> = Vec::with_capacity(tris.len() * 3);
    for (t, tri) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            half.push((a.min(b), a.max(b), t, a < b));
        }
    }
    half.sort_unstable();
    let mut i = 0;
    while i < half.len() {
        let mut j = i + 1;
        while j < half.len() && half[j].0 == half[i].0 && half[j].1 == half[i].1 {
            j += 1;
        }
        let edge = [half[i].0, half[i].1];
        if j - i != 2 {
            return Err(SurfaceDefect::EdgeCount {
                edge,
                triangles: j - i,
            });
        }
        if half[i].3 == half[i + 1].3 {
            return Err(SurfaceDefect::SameDirection {
                edge,
                triangles: [half[i].2, half[i + 1].2],
                forward: half[i].3,
            });
        }
        i = j;
    }
    Ok(())
}

/// The elements' unique undirected edges `[min, max]`, sorted (the order the builder
/// lays the springs out in).
#[must_use]
pub fn unique_edges<const N: usize>(elems: &[[u32; N]]) -> Vec<[u32; 2]> {
    let mut edges = Vec::with_capacity(elems.len() * N * (N - 1) / 2);
    for el in elems {
        for a in 0..N {
            for b in a + 1..N {
                let (i, j) = (el[a], el[b]);
                edges.push([i.min(j), i.max(j)]);
            }
        }
    }
    edges.sort_unstable();
    edges.dedup();
    edges
}
