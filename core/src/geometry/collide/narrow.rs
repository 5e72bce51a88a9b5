//! Narrow phase: closest points and contacts of spheres against spheres, planes and
//! triangles.
//!
//! # Sign convention
//! Every contact reports a unit `normal` pointing from the other object (the second
//! sphere, the plane, the triangle) toward the sphere, and a `depth > 0` by which the
//! two overlap. For a sphere of centre `p` and radius `r` against a triangle whose
//! closest point to `p` is `q = Σ_k b_k x_k`, the engine's contact constraint is
//!
//! ```text
//! C = |p − q| − r ≥ 0,      ∇_p C = n,      ∇_{x_k} C = −b_k n,
//! ```
//!
//! with `n = (p − q)/|p − q|`, so `depth = −C`. A point against a triangle of
//! thickness `τ` is the same query with `r = τ` (plus the point's own radius, if any).
//!
//! # Closest point on a triangle
//! Write `e₁ = b − a`, `e₂ = c − a` and `n = e₁ × e₂` (so `|n|` is twice the area,
//! and `n` points toward the side from which `a, b, c` run counter-clockwise). The
//! plane of the triangle splits into seven regions by which part of the triangle is
//! nearest: three vertex regions, three edge regions and the face. They are told apart
//! with the six dot products of the two edges leaving `a` with `p − a`, `p − b` and
//! `p − c`:
//!
//! - vertex `a` when `p` lies behind `a` along both edges leaving it,
//!   `(b − a)·(p − a) ≤ 0` and `(c − a)·(p − a) ≤ 0`; likewise for `b` (edges toward
//!   `a` and `c`) and `c`;
//! - edge `ab` when `p` projects between `a` and `b` along `ab` and lies on the far
//!   side of the line `ab` from `c`. The side test is the sign of
//!   `v_c = n · ((a − p) × (b − p))`, which by Lagrange's identity is a 2 × 2
//!   determinant of the same dot products; `p` is outside across `ab` when `v_c ≤ 0`.
//!   The nearest point is then `a + t (b − a)` with `t = (p − a)·(b − a) / |b − a|²`.
//!   Edges `bc` and `ca` use `v_a` and `v_b` in the same way;
//! - the face otherwise. `v_a`, `v_b`, `v_c` are `n` dotted with twice the signed area
//!   vectors of the sub-triangles that the projection of `p` makes with each edge; they
//!   sum to `|n|²`, and the weights of the projection are `v_k / |n|²`.
//!
//! The weights `(w_a, w_b, w_c)` are non-negative and sum to 1 in every region, and
//! the point returned is `w_a a + w_b b + w_c c`: on the triangle by construction. The
//! arithmetic is done in f64 about the corner `a`; only the result is rounded to f32.
//!
//! # Degenerate triangles
//! When the triangle has (almost) no area, its edges still bound it, and the closest
//! point on the triangle is the closest point on one of its three edges. Each division
//! above is guarded (a vanishing denominator gives the edge's start, or sends the face
//! case to the edge search), so no region produces NaN from finite input. When
//! `|n|² ≤ 10⁻⁶ L⁴` (`L` the longest edge: a sliver whose height is below about
//! `10⁻³ L`), the closest points on the three edges are also computed, each as the
//! clamped projection onto its segment (a zero-length edge gives its start point), and
//! the nearest of all candidates wins, edges first on ties. For collinear corners the
//! result is the closest point on the segment the corners span; for coincident
//! corners, the corner.
//!
//! # Normals on the triangle
//! In the face region the normal is `±n/|n|`, the sign being that of `n · (p − a)`,
//! so a point exactly on the triangle gets `+n/|n|` (by winding). In the other regions
//! it is `(p − q)/|p − q|`, unless `|p − q|` is below `10⁻¹²` of the triangle's size
//! plus the distance of `p` from `a` (`p` on an edge or a corner, up to rounding): then
//! it is the face normal too, or, for a triangle without area, a fixed unit vector
//! perpendicular to its longest edge (`+z` when all three corners coincide).
//!
//! Non-finite input never panics: the contact functions return `None`, and
//! [`closest_point_on_triangle`] returns non-finite values.

use super::hash::Aabb;
use glam::{DVec3, Vec3};
use std::cmp::Ordering;

/// Below this `|n|² / L⁴` a triangle counts as a sliver and its edges are also tried.
const SLIVER: f64 = 1e-6;
/// Relative size below which `|p − q|` is too small to give a direction.
const DIRECTION_TOL: f64 = 1e-12;

/// A contact of a sphere with another sphere or with a plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Unit normal from the other object toward the sphere.
    pub normal: Vec3,
    /// Penetration depth, m (> 0).
    pub depth: f32,
}

/// A contact of a sphere with a triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriContact {
    /// Unit normal from the triangle toward the sphere centre.
    pub normal: Vec3,
    /// Penetration depth `r − |p − q|`, m (> 0).
    pub depth: f32,
    /// The closest point `q` of the triangle to the centre.
    pub point: Vec3,
    /// Barycentric weights of `q` on the corners `(a, b, c)`: non-negative, sum 1.
    pub weights: [f32; 3],
}

/// Closest point of a triangle, in f64 about the corner `a`.
#[derive(Clone, Copy, Debug)]
struct Closest {
    /// `q − a`.
    q: DVec3,
    w: [f64; 3],
    face: bool,
}

/// Clamped ratio `num / den` in `[0, 1]`, 0 when `den` is not positive.
#[inline]
fn ratio(num: f64, den: f64) -> f64 {
    if den > 0.0 {
        (num / den).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

#[inline]
fn vertex(k: usize, x: DVec3) -> Closest {
    let mut w = [0.0; 3];
    w[k] = 1.0;
    Closest {
        q: x,
        w,
        face: false,
    }
}

/// The seven-region search, everything relative to `a` (`p`, `b`, `c` here are
/// `p − a`, `b − a`, `c − a`).
fn voronoi(p: DVec3, b: DVec3, c: DVec3) -> Closest {
    let (ab, ac) = (b, c);
    // p − a = p.
    let d1 = ab.dot(p);
    let d2 = ac.dot(p);
    if d1 <= 0.0 && d2 <= 0.0 {
        return vertex(0, DVec3::ZERO);
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return vertex(1, b);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let t = ratio(d1, d1 - d3);
        return Closest {
            q: ab * t,
            w: [1.0 - t, t, 0.0],
            face: false,
        };
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return vertex(2, c);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let t = ratio(d2, d2 - d6);
        return Closest {
            q: ac * t,
            w: [1.0 - t, 0.0, t],
            face: false,
        };
    }
    let va = d3 * d6 - d5 * d4;
    let (along_b, before_c) = (d4 - d3, d5 - d6);
    if va <= 0.0 && along_b >= 0.0 && before_c >= 0.0 {
        let t = ratio(along_b, along_b + before_c);
        return Closest {
            q: b + (c - b) * t,
            w: [0.0, 1.0 - t, t],
            face: false,
        };
    }
    // Face: rounding may leave a weight slightly negative; clamp and renormalise so
    // the point stays on the triangle.
    let (wa, wb, wc) = (va.max(0.0), vb.max(0.0), vc.max(0.0));
    let s = wa + wb + wc;
    if s > 0.0 && s.is_finite() {
        let (wb, wc) = (wb / s, wc / s);
        Closest {
            q: ab * wb + ac * wc,
            w: [wa / s, wb, wc],
            face: true,
        }
    } else {
        edges(p, b, c)
    }
}

/// Closest point on the segment from `x` to `y` (a zero-length one gives `x`):
/// `(t, q, |p − q|²)`.
#[inline]
fn on_segment(p: DVec3, x: DVec3, y: DVec3) -> (f64, DVec3, f64) {
    let e = y - x;
    let t = ratio((p - x).dot(e), e.length_squared());
    let q = x + e * t;
    (t, q, (p - q).length_squared())
}

/// The nearest of the closest points on the three edges (relative to `a`).
fn edges(p: DVec3, b: DVec3, c: DVec3) -> Closest {
    let (t, q, d) = on_segment(p, DVec3::ZERO, b);
    let mut best = Closest {
        q,
        w: [1.0 - t, t, 0.0],
        face: false,
    };
    let mut best_d = d;
    let (t, q, d) = on_segment(p, b, c);
    if d < best_d {
        best = Closest {
            q,
            w: [0.0, 1.0 - t, t],
            face: false,
        };
        best_d = d;
    }
    let (t, q, d) = on_segment(p, c, DVec3::ZERO);
    if d < best_d {
        best = Closest {
            q,
            w: [t, 0.0, 1.0 - t],
            face: false,
        };
    }
    best
}

/// The closest point (relative to `a`), with `p − a`, `n = (b − a) × (c − a)` and the
/// longest squared edge.
fn closest_about_a(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Closest, DVec3, DVec3, f64) {
    let a = a.as_dvec3();
    let (p, b, c) = (p.as_dvec3() - a, b.as_dvec3() - a, c.as_dvec3() - a);
    let n = b.cross(c);
    let l2 = b
        .length_squared()
        .max(c.length_squared())
        .max((c - b).length_squared());
    let v = voronoi(p, b, c);
    if n.length_squared() > SLIVER * l2 * l2 {
        return (v, p, n, l2);
    }
    let e = edges(p, b, c);
    let best = if (p - e.q).length_squared() <= (p - v.q).length_squared() {
        e
    } else {
        v
    };
    (best, p, n, l2)
}

/// Closest point on the triangle `(a, b, c)` to `p`, with its barycentric weights
/// `(w_a, w_b, w_c)`: each `≥ 0`, summing to 1 (to rounding), and the point is
/// `w_a a + w_b b + w_c c`. Found by the seven-region method of the module docs;
/// degenerate triangles (collinear or coincident corners) give the closest point of
/// the segment or point they span, with finite weights. Non-finite input gives
/// non-finite output, without panicking.
#[must_use]
pub fn closest_point_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, [f32; 3]) {
    let (cl, _, _, _) = closest_about_a(p, a, b, c);
    let q = (a.as_dvec3() + cl.q).as_vec3();
    (q, cl.w.map(|w| w as f32))
}

/// Sphere–sphere contact of a sphere `(p, rp)` against a sphere `(q, rq)`: when
/// `|p − q| < rp + rq`, the normal `(p − q)/|p − q|` (from `q` toward `p`; `+z` when
/// the centres coincide) and depth `rp + rq − |p − q|`. Touching spheres (depth 0)
/// and non-finite input give `None`.
#[must_use]
pub fn sphere_sphere(p: Vec3, rp: f32, q: Vec3, rq: f32) -> Option<Contact> {
    let d = p.as_dvec3() - q.as_dvec3();
    let dist = d.length();
    let reach = f64::from(rp) + f64::from(rq);
    // Written as `dist < reach` so that a NaN anywhere gives no contact.
    (dist < reach).then(|| {
        let normal = if dist > 0.0 { d / dist } else { DVec3::Z };
        Contact {
            normal: normal.as_vec3(),
            depth: (reach - dist) as f32,
        }
    })
}

/// Sphere (or point) `(p, r)` against the plane `n · x = d`, `n` unit, the solid
/// being the side `n · x < d`: when `s = n · p − d < r`, the normal `n` and depth
/// `r − s` (larger than `r` once the centre is behind the plane). Touching (depth 0)
/// and non-finite input give `None`.
#[must_use]
pub fn sphere_plane(p: Vec3, r: f32, n: Vec3, d: f32) -> Option<Contact> {
    let s = f64::from(n.dot(p)) - f64::from(d);
    let r = f64::from(r);
    (s < r).then_some(Contact {
        normal: n,
        depth: (r - s) as f32,
    })
}

/// Sphere `(p, r)` against the triangle `(a, b, c)`: with `q` the triangle's closest
/// point to `p` ([`closest_point_on_triangle`]), a contact when `|p − q| < r`, with
/// the normal from the triangle toward `p` (the face normal `(b − a) × (c − a)`,
/// normalised, when `p` lies on the triangle; see the module docs for the rules),
/// depth `r − |p − q|`, the point `q` and its weights. For a point against a triangle
/// of thickness `τ`, pass `r = τ`. Touching (depth 0) and non-finite input give
/// `None`.
#[must_use]
pub fn sphere_triangle(p: Vec3, r: f32, a: Vec3, b: Vec3, c: Vec3) -> Option<TriContact> {
    let (cl, pa, n, l2) = closest_about_a(p, a, b, c);
    let r64 = f64::from(r);
    let n_len = n.length();
    let face_unit = (n_len > 0.0 && n_len.is_finite()).then(|| n / n_len);
    let (dist, normal) = match face_unit {
        Some(u) if cl.face => {
            let s = u.dot(pa);
            (s.abs(), if s >= 0.0 { Some(u) } else { Some(-u) })
        }
        _ => {
            let d = pa - cl.q;
            let dist = d.length();
            let tol = DIRECTION_TOL * (l2.sqrt() + pa.length());
            (dist, (dist > tol).then(|| d / dist))
        }
    };
    // Only `dist < r` makes a contact: touching, apart, or a NaN anywhere do not.
    let Some(Ordering::Less) = dist.partial_cmp(&r64) else {
        return None;
    };
    let normal = normal.or(face_unit).unwrap_or_else(|| {
        // No area: any direction perpendicular to the longest edge.
        let (b, c) = (b.as_dvec3() - a.as_dvec3(), c.as_dvec3() - a.as_dvec3());
        let longest = [b, c, c - b].into_iter().fold(DVec3::ZERO, |m, e| {
            if e.length_squared() > m.length_squared() {
                e
            } else {
                m
            }
        });
        longest
            .try_normalize()
            .map_or(DVec3::Z, |u| u.any_orthonormal_vector())
    });
    Some(TriContact {
        normal: normal.as_vec3(),
        depth: (r64 - dist) as f32,
        point: (a.as_dvec3() + cl.q).as_vec3(),
        weights: cl.w.map(|w| w as f32),
    })
}

/// The bounding box of a triangle (invalid if a corner is not finite).
#[inline]
#[must_use]
pub fn triangle_aabb(a: Vec3, b: Vec3, c: Vec3) -> Aabb {
    Aabb::from_points([a, b, c])
}

/// The bounding box of a sphere of centre `p` and radius `r ≥ 0` (a negative `r`
/// gives an empty, invalid box for a point-sized sphere).
#[inline]
#[must_use]
pub fn sphere_aabb(p: Vec3, r: f32) -> Aabb {
    Aabb::from_point(p).inflate(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: Vec3 = Vec3::new(0.0, 0.0, 0.0);
    const B: Vec3 = Vec3::new(1.0, 0.0, 0.0);
    const C: Vec3 = Vec3::new(0.0, 1.0, 0.0);

    fn close(x: Vec3, y: Vec3) -> bool {
        (x - y).length() < 1e-6
    }

    fn weights_ok(w: [f32; 3]) -> bool {
        w.iter().all(|&x| x >= 0.0) && (w.iter().sum::<f32>() - 1.0).abs() < 1e-6
    }

    #[test]
    fn seven_regions() {
        let cases: [(Vec3, Vec3, [f32; 3]); 7] = [
            (Vec3::new(-1.0, -1.0, 0.5), A, [1.0, 0.0, 0.0]),
            (Vec3::new(2.0, -0.5, 1.0), B, [0.0, 1.0, 0.0]),
            (Vec3::new(-0.5, 2.0, -1.0), C, [0.0, 0.0, 1.0]),
            (
                Vec3::new(0.5, -1.0, 0.3),
                Vec3::new(0.5, 0.0, 0.0),
                [0.5, 0.5, 0.0],
            ),
            (
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.5, 0.5, 0.0),
                [0.0, 0.5, 0.5],
            ),
            (
                Vec3::new(-1.0, 0.5, 2.0),
                Vec3::new(0.0, 0.5, 0.0),
                [0.5, 0.0, 0.5],
            ),
            (
                Vec3::new(0.25, 0.25, 3.0),
                Vec3::new(0.25, 0.25, 0.0),
                [0.5, 0.25, 0.25],
            ),
        ];
        for (p, q, w) in cases {
            let (got, gw) = closest_point_on_triangle(p, A, B, C);
            assert!(close(got, q), "p {p}: {got} vs {q}");
            for k in 0..3 {
                assert!((gw[k] - w[k]).abs() < 1e-6, "p {p}: {gw:?} vs {w:?}");
            }
            assert!(weights_ok(gw));
        }
    }

    #[test]
    fn degenerate_triangles() {
        // Collinear, c beyond b: the segment from a to c.
        let c = Vec3::new(3.0, 0.0, 0.0);
        for (p, want) in [
            (Vec3::new(2.0, 1.0, 0.0), Vec3::new(2.0, 0.0, 0.0)),
            (Vec3::new(-1.0, 1.0, 5.0), A),
            (Vec3::new(7.0, -1.0, 0.0), c),
            (Vec3::new(0.5, 0.0, 0.0), Vec3::new(0.5, 0.0, 0.0)),
        ] {
            let (q, w) = closest_point_on_triangle(p, A, B, c);
            assert!(close(q, want), "p {p}: {q} vs {want}");
            assert!(weights_ok(w), "{w:?}");
            assert!(close(A * w[0] + B * w[1] + c * w[2], q));
        }
        // Two coincident corners.
        let (q, w) = closest_point_on_triangle(Vec3::new(0.5, 2.0, 0.0), A, A, C);
        assert!(close(q, Vec3::new(0.0, 1.0, 0.0)) && weights_ok(w));
        let (q, w) = closest_point_on_triangle(Vec3::new(0.0, 0.3, 1.0), A, C, C);
        assert!(close(q, Vec3::new(0.0, 0.3, 0.0)) && weights_ok(w));
        // All three coincident.
        let x = Vec3::new(0.1, 0.2, 0.3);
        let (q, w) = closest_point_on_triangle(Vec3::new(5.0, -1.0, 2.0), x, x, x);
        assert!(close(q, x) && weights_ok(w));
    }

    #[test]
    fn non_finite_input_does_not_panic() {
        let nan = Vec3::new(f32::NAN, 0.0, 0.0);
        let inf = Vec3::new(f32::INFINITY, 0.0, 0.0);
        for p in [nan, inf, -inf] {
            let _ = closest_point_on_triangle(p, A, B, C);
            let _ = closest_point_on_triangle(A, p, B, C);
            assert!(sphere_triangle(p, 1.0, A, B, C).is_none());
            assert!(sphere_triangle(A, 1.0, A, p, C).is_none());
            assert!(sphere_sphere(p, 1.0, A, 1.0).is_none());
            assert!(sphere_plane(p, 1.0, Vec3::Z, 0.0).is_none());
        }
        assert!(sphere_sphere(A, f32::NAN, A, 1.0).is_none());
        assert!(sphere_triangle(A, f32::NAN, A, B, C).is_none());
        assert!(sphere_plane(A, 1.0, Vec3::Z, f32::NAN).is_none());
    }

    #[test]
    fn sphere_sphere_cases() {
        let c = sphere_sphere(Vec3::new(0.0, 0.0, 1.5), 1.0, Vec3::ZERO, 1.0).unwrap();
        assert!(close(c.normal, Vec3::Z) && (c.depth - 0.5).abs() < 1e-6);
        let c = sphere_sphere(Vec3::new(-0.3, 0.4, 0.0), 0.5, Vec3::ZERO, 0.25).unwrap();
        assert!(close(c.normal, Vec3::new(-0.6, 0.8, 0.0)));
        assert!((c.depth - 0.25).abs() < 1e-6);
        // Touching and apart.
        assert!(sphere_sphere(Vec3::new(2.0, 0.0, 0.0), 1.0, Vec3::ZERO, 1.0).is_none());
        assert!(sphere_sphere(Vec3::new(3.0, 0.0, 0.0), 1.0, Vec3::ZERO, 1.0).is_none());
        // Coincident centres.
        let c = sphere_sphere(Vec3::ONE, 0.1, Vec3::ONE, 0.2).unwrap();
        assert_eq!(c.normal, Vec3::Z);
        assert!((c.depth - 0.3).abs() < 1e-6);
        // Tiny offsets still give a unit normal.
        let c = sphere_sphere(Vec3::new(1e-30, 0.0, 0.0), 1.0, Vec3::ZERO, 1.0).unwrap();
        assert!(close(c.normal, Vec3::X));
    }

    #[test]
    fn sphere_plane_cases() {
        let c = sphere_plane(Vec3::new(3.0, 4.0, 0.25), 0.5, Vec3::Z, 0.0).unwrap();
        assert_eq!(c.normal, Vec3::Z);
        assert!((c.depth - 0.25).abs() < 1e-6);
        let n = Vec3::new(0.0, 0.6, 0.8);
        // n·p − d = 0.6·1 + 0.8·1 − 1 = 0.4; r = 0.5 → depth 0.1.
        let c = sphere_plane(Vec3::new(9.0, 1.0, 1.0), 0.5, n, 1.0).unwrap();
        assert!((c.depth - 0.1).abs() < 1e-6 && c.normal == n);
        // Centre behind the plane: depth r + distance behind.
        let c = sphere_plane(Vec3::new(0.0, 0.0, -2.0), 0.5, Vec3::Z, 0.0).unwrap();
        assert!((c.depth - 2.5).abs() < 1e-6);
        assert!(sphere_plane(Vec3::new(0.0, 0.0, 0.5), 0.5, Vec3::Z, 0.0).is_none());
        assert!(sphere_plane(Vec3::new(0.0, 0.0, 1.0), 0.5, Vec3::Z, 0.0).is_none());
        // A point (r = 0) below the plane.
        let c = sphere_plane(Vec3::new(0.0, 0.0, -0.01), 0.0, Vec3::Z, 0.0).unwrap();
        assert!((c.depth - 0.01).abs() < 1e-7);
    }

    #[test]
    fn sphere_triangle_cases() {
        // Above the face.
        let c = sphere_triangle(Vec3::new(0.25, 0.25, 0.1), 0.3, A, B, C).unwrap();
        assert!(close(c.normal, Vec3::Z) && (c.depth - 0.2).abs() < 1e-6);
        assert!(close(c.point, Vec3::new(0.25, 0.25, 0.0)));
        // Below the face: normal flips toward the sphere.
        let c = sphere_triangle(Vec3::new(0.25, 0.25, -0.1), 0.3, A, B, C).unwrap();
        assert!(close(c.normal, -Vec3::Z) && (c.depth - 0.2).abs() < 1e-6);
        // On the face: the winding normal (a, b, c counter-clockwise about +z).
        let c = sphere_triangle(Vec3::new(0.25, 0.25, 0.0), 0.3, A, B, C).unwrap();
        assert_eq!(c.normal, Vec3::Z);
        assert!((c.depth - 0.3).abs() < 1e-6);
        let c = sphere_triangle(Vec3::new(0.25, 0.25, 0.0), 0.3, A, C, B).unwrap();
        assert_eq!(c.normal, -Vec3::Z);
        // Near edge bc, outside, in plane: normal in plane away from the edge.
        let p = Vec3::new(0.6, 0.6, 0.0);
        let c = sphere_triangle(p, 0.2, A, B, C).unwrap();
        let s = std::f32::consts::FRAC_1_SQRT_2;
        assert!(close(c.normal, Vec3::new(s, s, 0.0)));
        assert!((c.depth - (0.2 - 0.1 * 2f32.sqrt())).abs() < 1e-6);
        assert!(close(c.point, Vec3::new(0.5, 0.5, 0.0)));
        assert!((c.weights[1] - 0.5).abs() < 1e-6 && (c.weights[2] - 0.5).abs() < 1e-6);
        // On an edge and at a corner: the face normal.
        let c = sphere_triangle(Vec3::new(0.5, 0.5, 0.0), 0.1, A, B, C).unwrap();
        assert!(close(c.normal, Vec3::Z));
        let c = sphere_triangle(B, 0.1, A, B, C).unwrap();
        assert!(close(c.normal, Vec3::Z) && c.weights == [0.0, 1.0, 0.0]);
        // Vertex region.
        let c = sphere_triangle(Vec3::new(-0.3, -0.4, 0.0), 1.0, A, B, C).unwrap();
        assert!(close(c.normal, Vec3::new(-0.6, -0.8, 0.0)) && (c.depth - 0.5).abs() < 1e-6);
        // Touching and apart.
        assert!(sphere_triangle(Vec3::new(0.25, 0.25, 0.5), 0.5, A, B, C).is_none());
        assert!(sphere_triangle(Vec3::new(0.25, 0.25, 2.0), 0.5, A, B, C).is_none());
        // Degenerate triangle with the centre on it: a unit normal, no NaN.
        let c = sphere_triangle(Vec3::new(0.5, 0.0, 0.0), 0.1, A, B, B).unwrap();
        assert!((c.normal.length() - 1.0).abs() < 1e-6 && c.normal.x.abs() < 1e-6);
        let c = sphere_triangle(A, 0.1, A, A, A).unwrap();
        assert_eq!(c.normal, Vec3::Z);
        assert!((c.depth - 0.1).abs() < 1e-7);
    }

    #[test]
    fn boxes() {
        let b = triangle_aabb(A, B, Vec3::new(0.0, 1.0, -2.0));
        assert_eq!(
            b,
            Aabb::new(Vec3::new(0.0, 0.0, -2.0), Vec3::new(1.0, 1.0, 0.0))
        );
        let s = sphere_aabb(Vec3::ONE, 0.5);
        assert_eq!(s, Aabb::new(Vec3::splat(0.5), Vec3::splat(1.5)));
        assert!(!sphere_aabb(Vec3::ONE, -0.5).is_valid());
        assert!(!triangle_aabb(A, B, Vec3::NAN).is_valid());
    }
}
