//! Icospheres and ellipsoids.
//!
//! # Construction
//!
//! The twelve vertices of a regular icosahedron are the cyclic permutations of
//! `(0, ±1, ±φ)` with `φ` the golden ratio; its edges are exactly the vertex pairs at
//! distance 2, and its twenty faces are the vertex triples that are pairwise at that
//! distance. We find the faces by that test instead of tabulating them, and wind each
//! so that its normal `(b − a) × (c − a)` points away from the centre (for a convex
//! solid centred at the origin that is the test `((b − a) × (c − a)) · a > 0`).
//!
//! One subdivision level splits every triangle into four by its edge midpoints. The
//! midpoint of an edge is created once and shared by both triangles on that edge (a
//! map keyed by the sorted vertex pair), so no vertex is duplicated; it is pushed
//! out to the unit sphere at once. The four children keep the parent's winding. With
//! `V₀ = 12, E₀ = 30, F₀ = 20`, each level maps `(V, E, F)` to `(V + E, 2E + 3F, 4F)`,
//! so after `s` levels `V = 10·4ˢ + 2` (12, 42, 162, 642, 2562, ...).
//!
//! The inscribed polyhedron underestimates the ball: its volume error shrinks roughly
//! by a factor four per level (it scales with the squared edge length).
//!
//! An ellipsoid is the unit icosphere scaled by its radii along the axes; a scaling by
//! positive factors keeps the winding outward.

use super::{sane_length, sane_point};
use crate::geometry::TriMesh;
use glam::Vec3;
use std::collections::HashMap;

/// Largest subdivision level accepted by [`icosphere`] and [`ellipsoid`]
/// (10 gives 10 485 762 vertices); larger requests are clamped to it.
pub const MAX_SUBDIVISIONS: u32 = 10;

/// The unit icosphere at the origin with `subdivisions` levels (clamped).
fn unit_icosphere(subdivisions: u32) -> TriMesh {
    let phi = (1.0 + 5.0f32.sqrt()) / 2.0;
    let mut positions = Vec::with_capacity(12);
    for (a, b) in [(1.0, phi), (-1.0, phi), (1.0, -phi), (-1.0, -phi)] {
        positions.push(Vec3::new(0.0, a, b));
        positions.push(Vec3::new(a, b, 0.0));
        positions.push(Vec3::new(b, 0.0, a));
    }
    let edge =
        |i: usize, j: usize| (positions[i].distance_squared(positions[j]) - 4.0).abs() < 1e-3;
    let mut triangles = Vec::with_capacity(20);
    for a in 0..12 {
        for b in a + 1..12 {
            for c in b + 1..12 {
                if edge(a, b) && edge(b, c) && edge(a, c) {
                    let [pa, pb, pc] = [a, b, c].map(|i| positions[i]);
                    let t = [a as u32, b as u32, c as u32];
                    let outward = (pb - pa).cross(pc - pa).dot(pa) > 0.0;
                    triangles.push(if outward { t } else { [t[0], t[2], t[1]] });
                }
            }
        }
    }
    for p in &mut positions {
        *p = p.normalize();
    }
    for _ in 0..subdivisions.min(MAX_SUBDIVISIONS) {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len() * 3 / 2);
        let mut midpoint = |a: u32, b: u32, pos: &mut Vec<Vec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let m = (pos[a as usize] + pos[b as usize]).normalize();
                pos.push(m);
                (pos.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(triangles.len() * 4);
        for &[a, b, c] in &triangles {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        triangles = next;
    }
    TriMesh {
        positions,
        triangles,
    }
}

/// A closed, outward-wound sphere surface of `radius` (m) around `center`: a regular
/// icosahedron subdivided `subdivisions` times, with `10·4ˢ + 2` shared vertices and
/// `20·4ˢ` triangles, all vertices exactly on the sphere.
///
/// Out-of-range input is clamped: `subdivisions` to at most [`MAX_SUBDIVISIONS`], a
/// non-finite or too small `radius` to [`MIN_LENGTH`](super::MIN_LENGTH), and
/// non-finite `center` components to 0.
#[must_use]
pub fn icosphere(center: Vec3, radius: f32, subdivisions: u32) -> TriMesh {
    ellipsoid(center, Vec3::splat(radius), subdivisions)
}

/// A closed, outward-wound ellipsoid surface with semi-axes `radii` (m) along x, y, z
/// around `center`: the unit [`icosphere`] with the same `subdivisions`, scaled.
///
/// Out-of-range input is clamped as for [`icosphere`], per radius component.
#[must_use]
pub fn ellipsoid(center: Vec3, radii: Vec3, subdivisions: u32) -> TriMesh {
    let center = sane_point(center);
    let r = Vec3::new(
        sane_length(radii.x),
        sane_length(radii.y),
        sane_length(radii.z),
    );
    let mut m = unit_icosphere(subdivisions);
    for p in &mut m.positions {
        *p = center + *p * r;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::super::check;
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn icosphere_topology_and_volume() {
        let (c, r) = (Vec3::new(0.1, -0.2, 0.3), 0.05f32);
        let exact = 4.0 / 3.0 * PI * f64::from(r).powi(3);
        let mut prev_err = f64::INFINITY;
        for s in 0..=5u32 {
            let m = icosphere(c, r, s);
            let t = &m.triangles;
            assert_eq!(m.positions.len(), 10 * 4usize.pow(s) + 2);
            assert_eq!(t.len(), 20 * 4usize.pow(s));
            assert!(check::closed_manifold_edges(t));
            assert!(check::consistently_wound(t));
            assert!(check::manifold_vertices(t));
            assert_eq!(check::euler(t), 2);
            assert!(check::min_vertex_distance(&m.positions) > 0.1 * r / 2f32.powi(s as i32));
            assert!(m.positions.iter().all(|p| (p.distance(c) - r).abs() < 1e-6));
            let v = m.volume();
            let err = (exact - v) / exact;
            println!(
                "icosphere s={s}: {} nodes, volume {v:.6e}, rel err {err:.5}",
                m.positions.len()
            );
            assert!(v > 0.0 && err > 0.0 && err < prev_err);
            if s >= 4 {
                assert!(err < 0.01);
            }
            prev_err = err;
        }
    }

    #[test]
    fn ellipsoid_volume() {
        let r = Vec3::new(0.03, 0.05, 0.02);
        let m = ellipsoid(Vec3::new(1.0, 2.0, 3.0), r, 4);
        let exact = 4.0 / 3.0 * PI * f64::from(r.x * r.y * r.z);
        let v = m.volume();
        println!(
            "ellipsoid s=4: volume {v:.6e}, exact {exact:.6e}, rel err {:.5}",
            (v - exact) / exact
        );
        assert!(((v - exact) / exact).abs() < 0.015);
        assert!(check::closed_manifold_edges(&m.triangles));
        assert!(check::consistently_wound(&m.triangles));
        let (lo, hi) = check::bbox(&m.positions);
        assert!((hi - lo - 2.0 * r).abs().max_element() < 1e-5);
    }

    #[test]
    fn bad_parameters_are_clamped() {
        let m = icosphere(Vec3::INFINITY, f32::NAN, 2);
        assert_eq!(m.positions.len(), 162);
        assert!(m.positions.iter().all(|p| p.is_finite()));
        let m = ellipsoid(Vec3::ZERO, Vec3::new(-1.0, 0.0, 1.0), 1);
        assert!(m.volume() > 0.0);
    }
}
