//! Organ-like test shapes with a requested node count: a liver (tets) and a
//! gallbladder (surface).
//!
//! # Liver
//!
//! The liver is an implicit solid meshed by [`implicit_tets`](super::implicit_tets).
//! In its local frame (metres, `center` at the origin) the large right lobe is an
//! ellipsoid centred at `x = −0.03` with semi-axes `(0.07, 0.07, 0.04)` and the
//! thinner left lobe one at `(0.05, 0.012, 0.006)` with semi-axes
//! `(0.052, 0.046, 0.02)`; the two are joined by a [`smooth_min`] of width 2 cm so the
//! isthmus between them is filleted. The union is then cut by a tilted plane (normal
//! `(0, 0.5, −1)` through `z = −0.03`) with a [`smooth_max`] of width 1 cm: the under
//! (visceral) side rises toward `+y`, so the organ is thickest (about 8 cm) at its
//! back (`−y`) and thins to a sharp front edge, the wedge profile of a real liver.
//! Overall it spans about 0.20 m (x) × 0.14 m (y) × 0.08 m (z); the right lobe is on
//! the `−x` side.
//!
//! The node count of the lattice mesh falls roughly as `cell⁻³`, so the cell edge is
//! found by the fixed-point update `cell ← cell · (n / target)^(1/3)` on cheap counts
//! (cell selection and clean-up only, no tets), started from the volume estimate;
//! if that has not landed within 2 % after a few steps, a fine scan of cell sizes
//! around the best one picks the closest count. Only the chosen lattice is turned
//! into tets. The snap moves nodes but never adds or removes them, so the count is
//! exact.
//!
//! # Gallbladder
//!
//! The gallbladder is a surface of revolution about the x axis whose meridian is a
//! "round cone": a circle of radius 17.5 mm (the fundus), a circle of radius 6 mm (the
//! neck) with centres 66.5 mm apart, and the straight line tangent to both. The line
//! meets the axis at an angle `φ` with `sin φ = (R₁ − R₂) / d` (its normal is
//! `(sin φ, cos φ)`, so it touches each circle at polar angle `π/2 − φ`), so the
//! meridian is a fundus arc of angle `π/2 + φ`, the segment of length `d cos φ`, and
//! a neck arc of angle `π/2 − φ`. It is C¹ and its x coordinate increases along it,
//! from the fundus pole to the neck pole 0.09 m away.
//!
//! Sampling it by arc length `s` with target edge `h`, there are `round(S / (0.866 h))`
//! ring intervals (the row height of equilateral triangles) and ring `k` of radius
//! `r_k` gets `max(3, round(2π r_k / h))` vertices, odd rings rotated by half a step.
//! Each pair of neighbouring rings is stitched by merging their vertices in order of
//! angle (a triangle with two vertices on the ring whose next vertex comes first), and
//! each pole is a fan. Every vertex is created once and every edge is shared by
//! exactly two triangles, so the surface is a closed, outward-wound sphere-like
//! manifold. The node count `2 + Σ m_k` is a cheap function of `h`, matched to the
//! target the same way as the liver's (with exponent 1/2).

use super::implicit::mesh_from_voxels;
use super::voxels::Voxels;
use super::{sane_point, sdf_ellipsoid, smooth_max, smooth_min};
use crate::geometry::{TetMesh, TriMesh};
use glam::Vec3;
use std::f32::consts::{PI, TAU};

/// Node count of [`liver_default`].
pub const LIVER_DEFAULT_NODES: usize = 450;

/// Node count of [`gallbladder_default`].
pub const GALLBLADDER_DEFAULT_NODES: usize = 200;

/// Range of node counts accepted by [`liver`] and [`gallbladder`]; requests outside
/// are clamped into it.
const NODE_RANGE: (usize, usize) = (100, 1_000_000);

/// Find a resolution `h` whose count is close to `target`, where the count falls like
/// `h^(−dim)`; `build` returns the count and the object for one `h`.
fn fit_resolution<T>(target: usize, h0: f32, dim: f32, build: impl Fn(f32) -> (usize, T)) -> T {
    let target = target as f32;
    let rel = |n: usize| (n as f32 / target - 1.0).abs();
    let (n, obj) = build(h0);
    let mut best = (rel(n), h0, obj);
    let mut h = h0;
    let mut n = n;
    for _ in 0..8 {
        if best.0 < 0.02 {
            return best.2;
        }
        let ratio = (n.max(1) as f32 / target).clamp(0.05, 20.0);
        h *= ratio.powf(1.0 / dim);
        let (m, obj) = build(h);
        n = m;
        if rel(m) < best.0 {
            best = (rel(m), h, obj);
        }
    }
    let center = best.1;
    for step in 1..=24 {
        if best.0 < 0.02 {
            break;
        }
        for sign in [-1.0, 1.0] {
            let h = center * (1.0 + sign * 0.004 * step as f32);
            let (m, obj) = build(h);
            if rel(m) < best.0 {
                best = (rel(m), h, obj);
            }
        }
    }
    best.2
}

/// Signed distance-like field of the liver in its local frame (see the module docs).
fn liver_sdf(p: Vec3) -> f32 {
    let right = sdf_ellipsoid(p, Vec3::new(-0.03, 0.0, 0.0), Vec3::new(0.07, 0.07, 0.04));
    let left = sdf_ellipsoid(
        p,
        Vec3::new(0.05, 0.012, 0.006),
        Vec3::new(0.052, 0.046, 0.02),
    );
    let lobes = smooth_min(right, left, 0.02);
    let n = Vec3::new(0.0, 0.5, -1.0).normalize();
    let under = n.dot(p - Vec3::new(0.0, 0.0, -0.03));
    smooth_max(lobes, under, 0.01)
}

/// A liver-like tet mesh centred near `center` (m) with about `target_nodes` nodes
/// (within ±15 %; within 5 % in the tests), built by
/// [`implicit_tets`](super::implicit_tets) with a fitted cell size.
///
/// Local axes: x left–right (big right lobe at `−x`, thin left lobe at `+x`, about
/// 0.20 m), y back–front (about 0.14 m, thin edge at `+y`), z down–up (about 0.08 m at
/// the thickest). All guarantees of `implicit_tets` hold (positive tets with
/// `6V ≥ MIN_TET_QUALITY · cell³`, one connected piece, closed manifold boundary).
/// A 100 000-node liver takes well under a second in an optimised build.
///
/// `target_nodes` is clamped into `100..=1_000_000`; non-finite `center` components
/// become 0.
#[must_use]
pub fn liver(center: Vec3, target_nodes: usize) -> TetMesh {
    let (vox, sdf) = liver_lattice(center, target_nodes);
    mesh_from_voxels(&vox, &sdf)
}

/// The fitted lattice and the world-frame field of [`liver`].
fn liver_lattice(center: Vec3, target_nodes: usize) -> (Voxels, impl Fn(Vec3) -> f32) {
    let target = target_nodes.clamp(NODE_RANGE.0, NODE_RANGE.1);
    let center = sane_point(center);
    let half = Vec3::new(0.115, 0.085, 0.055);
    let (lo, hi) = (center - half, center + half);
    let sdf = move |p: Vec3| liver_sdf(p - center);
    // Roughly one node per cell of the about 1.1 litre solid.
    let h0 = (1.1e-3 / target as f32).cbrt();
    let vox = fit_resolution(target, h0, 3.0, |h| {
        let v = Voxels::new(&sdf, lo, hi, h);
        (v.node_count(), v)
    });
    (vox, sdf)
}

/// [`liver`] with [`LIVER_DEFAULT_NODES`] (450) nodes.
#[must_use]
pub fn liver_default(center: Vec3) -> TetMesh {
    liver(center, LIVER_DEFAULT_NODES)
}

/// The gallbladder meridian: points `(x, r)` by arc length, x from 0 (fundus pole).
struct Meridian {
    r1: f32,
    r2: f32,
    phi: f32,
    d: f32,
    arc1: f32,
    line: f32,
    total: f32,
}

/// Gallbladder length, pole to pole (m).
const GB_LENGTH: f32 = 0.09;
/// Fundus radius (m).
const GB_FUNDUS_R: f32 = 0.0175;
/// Neck radius (m).
const GB_NECK_R: f32 = 0.006;

impl Meridian {
    fn new() -> Self {
        let (r1, r2) = (GB_FUNDUS_R, GB_NECK_R);
        let d = GB_LENGTH - r1 - r2;
        let phi = ((r1 - r2) / d).asin();
        let (arc1, line) = (r1 * (PI / 2.0 + phi), d * phi.cos());
        let total = arc1 + line + r2 * (PI / 2.0 - phi);
        Meridian {
            r1,
            r2,
            phi,
            d,
            arc1,
            line,
            total,
        }
    }

    /// `(x, r)` at arc length `s` from the fundus pole.
    fn at(&self, s: f32) -> (f32, f32) {
        let polar = |cx: f32, r: f32, a: f32| (cx + r * a.cos(), r * a.sin());
        if s < self.arc1 {
            polar(self.r1, self.r1, PI - s / self.r1)
        } else if s < self.arc1 + self.line {
            let (x0, r0) = polar(self.r1, self.r1, PI / 2.0 - self.phi);
            let t = s - self.arc1;
            (x0 + t * self.phi.cos(), r0 - t * self.phi.sin())
        } else {
            let a = PI / 2.0 - self.phi - (s - self.arc1 - self.line) / self.r2;
            polar(self.r1 + self.d, self.r2, a.max(0.0))
        }
    }

    /// Ring layout for edge length `h`: `(x, r, vertex count)` per ring.
    fn rings(&self, h: f32) -> Vec<(f32, f32, usize)> {
        let intervals = ((self.total / (0.866 * h)).round() as usize).clamp(2, 20_000);
        (1..intervals)
            .map(|k| {
                let (x, r) = self.at(self.total * k as f32 / intervals as f32);
                (x, r, ((TAU * r / h).round() as usize).clamp(3, 20_000))
            })
            .collect()
    }
}

/// Stitch ring `a` (lower x) to ring `b`: first vertex index, count and angular offset
/// (radians) of each; pushes outward-wound triangles.
fn stitch(a: (u32, usize, f32), b: (u32, usize, f32), tris: &mut Vec<[u32; 3]>) {
    let ((a0, ma, oa), (b0, mb, ob)) = (a, b);
    let (sa, sb) = (TAU / ma as f32, TAU / mb as f32);
    // Start ring b at its vertex nearest in angle to a's vertex 0.
    let mut j0 = ((oa - ob) / sb).round();
    let start_b = ob + j0 * sb;
    j0 = j0.rem_euclid(mb as f32);
    let (va, vb) = (
        |i: usize| a0 + (i % ma) as u32,
        |j: usize| b0 + ((j + j0 as usize) % mb) as u32,
    );
    let (mut i, mut j) = (0, 0);
    while i < ma || j < mb {
        let next_a = oa + (i + 1) as f32 * sa;
        let next_b = start_b + (j + 1) as f32 * sb;
        if j == mb || (i < ma && next_a <= next_b) {
            tris.push([va(i), va(i + 1), vb(j)]);
            i += 1;
        } else {
            tris.push([va(i), vb(j + 1), vb(j)]);
            j += 1;
        }
    }
}

/// A gallbladder-like closed surface centred at `center` (m) with about `target_nodes`
/// vertices (within ±15 %; within 2 % in practice).
///
/// A pear-shaped surface of revolution about the x axis, 0.09 m long: the rounded
/// fundus (diameter 0.035 m) is at `center.x − 0.045`, the neck (diameter 0.012 m) at
/// `center.x + 0.045`. Outward wound, manifold, no duplicate vertices; vertex 0 is the
/// fundus pole and the last vertex the neck pole.
///
/// `target_nodes` is clamped into `100..=1_000_000`; non-finite `center` components
/// become 0.
#[must_use]
pub fn gallbladder(center: Vec3, target_nodes: usize) -> TriMesh {
    let target = target_nodes.clamp(NODE_RANGE.0, NODE_RANGE.1);
    let center = sane_point(center);
    let mer = Meridian::new();
    // Area of the round cone, about 7.2e-3 m², at ~1.15 nodes per h².
    let h0 = (7.2e-3 * 1.15 / target as f32).sqrt();
    let rings = fit_resolution(target, h0, 2.0, |h| {
        let r = mer.rings(h);
        (2 + r.iter().map(|q| q.2).sum::<usize>(), r)
    });
    let base = center - Vec3::X * (GB_LENGTH / 2.0);
    let mut positions = vec![base];
    let mut ring_info = Vec::with_capacity(rings.len());
    for (k, &(x, r, m)) in rings.iter().enumerate() {
        let offset = if k % 2 == 1 { PI / m as f32 } else { 0.0 };
        ring_info.push((positions.len() as u32, m, offset));
        for i in 0..m {
            let a = offset + TAU * i as f32 / m as f32;
            positions.push(base + Vec3::new(x, r * a.cos(), r * a.sin()));
        }
    }
    let tip = positions.len() as u32;
    positions.push(base + Vec3::X * GB_LENGTH);
    let mut triangles = Vec::with_capacity(2 * positions.len());
    let (f0, fm, _) = ring_info[0];
    for j in 0..fm as u32 {
        triangles.push([0, f0 + (j + 1) % fm as u32, f0 + j]);
    }
    for w in ring_info.windows(2) {
        stitch(w[0], w[1], &mut triangles);
    }
    let &(l0, lm, _) = ring_info.last().unwrap_or(&(0, 0, 0.0));
    for i in 0..lm as u32 {
        triangles.push([l0 + i, l0 + (i + 1) % lm as u32, tip]);
    }
    TriMesh {
        positions,
        triangles,
    }
}

/// [`gallbladder`] with [`GALLBLADDER_DEFAULT_NODES`] (200) nodes.
#[must_use]
pub fn gallbladder_default(center: Vec3) -> TriMesh {
    gallbladder(center, GALLBLADDER_DEFAULT_NODES)
}

#[cfg(test)]
mod tests {
    use super::super::{check, MIN_TET_QUALITY};
    use super::*;

    fn check_liver(target: usize) {
        let c = Vec3::new(0.1, 0.2, -0.3);
        let t0 = std::time::Instant::now();
        let m = liver(c, target);
        let dt = t0.elapsed();
        let cell = liver_lattice(c, target).0.cell();
        let n = m.positions.len();
        let rel = n as f32 / target as f32 - 1.0;
        assert!(rel.abs() <= 0.15, "{n} nodes for {target}");
        let min6v = (0..m.tets.len())
            .map(|t| 6.0 * m.tet_volume(t))
            .fold(f32::INFINITY, f32::min);
        assert!(min6v >= 0.999 * MIN_TET_QUALITY * cell.powi(3));
        let comps = check::components(n, m.tets.iter().map(|t| t.to_vec()));
        assert_eq!(comps, 1);
        let b = m.boundary_triangles();
        assert!(check::closed_manifold_edges(&b) && check::manifold_vertices(&b));
        assert_eq!(check::euler(&b), 2);
        let (lo, hi) = check::bbox(&m.positions);
        let size = hi - lo;
        for (got, want) in size.to_array().into_iter().zip([0.20, 0.14, 0.08]) {
            assert!((got / want - 1.0).abs() < 0.2, "size {size}");
        }
        let off = (lo + hi) / 2.0 - c;
        assert!(off.abs().max_element() < 0.02, "bbox centre offset {off}");
        println!(
            "liver target {target}: {n} nodes ({:+.1} %), {} tets, volume {:.4e} m³, size {:.3} x {:.3} x {:.3} m (centre offset {off:.3}), \
             cell {cell:.4} m, min 6V/cell³ {:.3}, {dt:?}",
            100.0 * rel,
            m.tets.len(),
            m.volume(),
            size.x,
            size.y,
            size.z,
            min6v / cell.powi(3),
        );
    }

    #[test]
    fn liver_counts_and_shape() {
        for target in [100, 450, 2000, 10_000] {
            check_liver(target);
        }
        assert_eq!(
            liver_default(Vec3::ZERO).positions.len(),
            liver(Vec3::ZERO, 450).positions.len()
        );
    }

    /// About 0.1 s with the workspace's optimised test profile, ~8 s unoptimised.
    #[test]
    fn liver_100k() {
        check_liver(100_000);
    }

    fn check_gallbladder(target: usize) {
        let c = Vec3::new(-0.05, 0.02, 0.1);
        let m = gallbladder(c, target);
        let n = m.positions.len();
        let rel = n as f32 / target as f32 - 1.0;
        assert!(rel.abs() <= 0.15, "{n} nodes for {target}");
        let t = &m.triangles;
        assert!(check::closed_manifold_edges(t));
        assert!(check::consistently_wound(t));
        assert!(check::manifold_vertices(t));
        assert_eq!(check::euler(t), 2);
        let (lo, hi) = check::bbox(&m.positions);
        assert!((hi.x - lo.x - 0.09).abs() < 1e-4);
        assert!(((hi.y - lo.y) / 0.035 - 1.0).abs() < 0.05);
        let min_d = check::min_vertex_distance(&m.positions);
        let min_angle = check::min_angle_deg(&m.positions, t);
        // Exact volume of the round cone: two spherical caps plus a frustum.
        let mer = Meridian::new();
        let (r1, r2, phi, d) = (mer.r1, mer.r2, mer.phi, mer.d);
        let cap = |r: f32, height: f32| PI * height * height * (3.0 * r - height) / 3.0;
        let (a1, a2) = (r1 * phi.cos(), r2 * phi.cos());
        let frustum_len = d + (r2 - r1) * phi.sin();
        let exact = cap(r1, r1 * (1.0 + phi.sin()))
            + PI * frustum_len * (a1 * a1 + a1 * a2 + a2 * a2) / 3.0
            + cap(r2, r2 * (1.0 - phi.sin()));
        let v = m.volume() as f32;
        println!(
            "gallbladder target {target}: {n} nodes ({:+.1} %), {} tris, volume {v:.4e} (exact {exact:.4e}, {:+.2} %), \
             length {:.4} m, min angle {min_angle:.1}°, min vertex gap {min_d:.2e} m",
            100.0 * rel,
            t.len(),
            100.0 * (v / exact - 1.0),
            hi.x - lo.x
        );
        // The inscribed polyhedron loses volume at coarse resolution.
        let tol = if target >= 1000 { 0.02 } else { 0.25 };
        assert!(v > 0.0 && (v / exact - 1.0).abs() < tol);
        assert!(min_angle > 25.0);
        assert!(min_d > 1e-4 * (1e5 / target as f32).sqrt());
    }

    #[test]
    fn gallbladder_counts_and_shape() {
        for target in [100, 200, 1000, 5000, 20_000, 100_000] {
            check_gallbladder(target);
        }
        assert_eq!(
            gallbladder_default(Vec3::ZERO),
            gallbladder(Vec3::ZERO, 200)
        );
    }

    #[test]
    fn clamped_inputs() {
        let m = gallbladder(Vec3::NAN, 0);
        assert!((85..=115).contains(&m.positions.len()));
        assert!(m.positions.iter().all(|p| p.is_finite()));
        let m = liver(Vec3::NAN, 1);
        assert!((85..=115).contains(&m.positions.len()));
    }
}
