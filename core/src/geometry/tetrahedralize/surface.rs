//! The input surface: validation, orientation fix, and a uniform grid over its
//! triangles for closest-point queries.

use super::TetrahedralizeError;
use crate::geometry::TriMesh;
use glam::DVec3;
use std::cmp::Ordering;

/// `x > y`, false when either is NaN.
fn gt(x: f64, y: f64) -> bool {
    x.partial_cmp(&y) == Some(Ordering::Greater)
}

/// A validated closed, consistently and outward oriented surface in f64.
pub(super) struct Surface {
    /// Node positions (all input nodes, also those no triangle uses).
    pub p: Vec<DVec3>,
    /// Triangles, outward wound (flipped from the input if it was wound inward).
    pub tris: Vec<[u32; 3]>,
    /// Whether the input winding was reversed.
    pub flipped: bool,
    /// Enclosed volume (m³), positive.
    pub volume: f64,
    /// Area (m²).
    pub area: f64,
    /// Integral of the mean curvature over the surface (m), `½ Σ |e| θ_e` over the
    /// edges with exterior dihedral angle `θ_e` (positive where convex).
    pub mean_curvature: f64,
    /// Bounding box of the nodes the triangles use.
    pub lo: DVec3,
    /// See `lo`.
    pub hi: DVec3,
}

/// Validate `mesh` (see the module docs of `tetrahedralize` for the rules).
pub(super) fn validate(mesh: &TriMesh) -> Result<Surface, TetrahedralizeError> {
    let n = mesh.positions.len();
    if n == 0 || mesh.triangles.is_empty() {
        return Err(TetrahedralizeError::EmptySurface {
            nodes: n,
            triangles: mesh.triangles.len(),
        });
    }
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(TetrahedralizeError::NonFinitePosition { node: i });
    }
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for (k, &i) in tri.iter().enumerate() {
            if i as usize >= n {
                return Err(TetrahedralizeError::IndexOutOfRange {
                    triangle: t,
                    node: i,
                    node_count: n,
                });
            }
            if tri[..k].contains(&i) {
                return Err(TetrahedralizeError::RepeatedNode {
                    triangle: t,
                    node: i,
                });
            }
        }
    }
    check_closed(&mesh.triangles)?;
    let p: Vec<DVec3> = mesh.positions.iter().map(|v| v.as_dvec3()).collect();
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for &i in mesh.triangles.iter().flatten() {
        lo = lo.min(p[i as usize]);
        hi = hi.max(p[i as usize]);
    }
    // Signed volume and area about the box centre (less cancellation).
    let c = (lo + hi) * 0.5;
    let mut volume = 0.0;
    let mut area = 0.0;
    for t in &mesh.triangles {
        let [a, b, cc] = t.map(|i| p[i as usize] - c);
        volume += a.cross(b).dot(cc) / 6.0;
        area += 0.5 * (b - a).cross(cc - a).length();
    }
    let diag = (hi - lo).length();
    if !gt(volume.abs(), 1e-9 * diag * diag * diag) {
        return Err(TetrahedralizeError::ZeroVolume { volume });
    }
    let mut tris = mesh.triangles.clone();
    let flipped = volume < 0.0;
    if flipped {
        for t in &mut tris {
            t.swap(1, 2);
        }
        volume = -volume;
    }
    let mean_curvature = mean_curvature(&p, &tris);
    Ok(Surface {
        p,
        tris,
        flipped,
        volume,
        area,
        mean_curvature,
        lo,
        hi,
    })
}

/// `½ Σ |e| θ_e` of a closed, consistently oriented surface.
fn mean_curvature(p: &[DVec3], tris: &[[u32; 3]]) -> f64 {
    let normal = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| p[i as usize]);
        (b - a).cross(c - a).normalize_or_zero()
    };
    // Directed edge → triangle.
    let mut by_edge: Vec<(u32, u32, u32)> = Vec::with_capacity(tris.len() * 3);
    for (t, tri) in tris.iter().enumerate() {
        for k in 0..3 {
            by_edge.push((tri[k], tri[(k + 1) % 3], t as u32));
        }
    }
    by_edge.sort_unstable();
    let mut sum = 0.0;
    for &(a, b, t) in &by_edge {
        if a > b {
            continue;
        }
        let Ok(k) = by_edge.binary_search_by(|e| (e.0, e.1).cmp(&(b, a))) else {
            continue;
        };
        let (n1, n2) = (
            normal(&tris[t as usize]),
            normal(&tris[by_edge[k].2 as usize]),
        );
        let e = p[b as usize] - p[a as usize];
        let theta = n1.cross(n2).dot(e.normalize_or_zero()).atan2(n1.dot(n2));
        sum += e.length() * theta;
    }
    0.5 * sum
}

/// Every undirected edge in exactly two triangles, traversed in opposite directions
/// ([`crate::geometry::measure::check_closed`]), as the tetrahedralizer's error.
fn check_closed(tris: &[[u32; 3]]) -> Result<(), TetrahedralizeError> {
    use crate::geometry::measure::SurfaceDefect;
    crate::geometry::measure::check_closed(tris).map_err(|d| match d {
        SurfaceDefect::EdgeCount { edge, triangles } => {
            TetrahedralizeError::NotClosed { edge, triangles }
        }
        SurfaceDefect::SameDirection {
            edge, triangles, ..
        } => TetrahedralizeError::InconsistentOrientation { edge, triangles },
    })
}

/// Closest point of the segment `[a, b]` to `p`.
fn closest_on_segment(p: DVec3, a: DVec3, b: DVec3) -> DVec3 {
    let d = b - a;
    let l2 = d.length_squared();
    if !gt(l2, 0.0) {
        return a;
    }
    let t = ((p - a).dot(d) / l2).clamp(0.0, 1.0);
    a + d * t
}

/// Closest point of the triangle `(a, b, c)` to `p` (Ericson's region method; a
/// degenerate triangle falls back to its edges).
pub(super) fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let ab = b - a;
    let ac = c - a;
    let n2 = ab.cross(ac).length_squared();
    let scale = ab.length_squared().max(ac.length_squared());
    if !gt(n2, 1e-24 * scale * scale) {
        return edges_closest(p, a, b, c);
    }
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return a + ab * v;
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return a + ac * w;
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return b + (c - b) * w;
    }
    let denom = 1.0 / (va + vb + vc);
    let q = a + ab * (vb * denom) + ac * (vc * denom);
    if q.is_finite() {
        q
    } else {
        edges_closest(p, a, b, c)
    }
}

fn edges_closest(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let mut best = closest_on_segment(p, a, b);
    for q in [closest_on_segment(p, b, c), closest_on_segment(p, c, a)] {
        if q.distance_squared(p) < best.distance_squared(p) {
            best = q;
        }
    }
    best
}

/// A uniform grid of cubic cells over a box; each cell lists the triangles that come
/// within its half diagonal (plus a small slack) of its centre, so every point of a
/// cell within the slack of a triangle finds that triangle in its own cell.
pub(super) struct TriGrid {
    origin: DVec3,
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl TriGrid {
    /// A grid with cell edge `cell` over `dims` cells from `origin`.
    pub fn new(s: &Surface, origin: DVec3, cell: f64, dims: [usize; 3]) -> Self {
        let half_diag = 0.5 * 3f64.sqrt() * cell;
        let reach = half_diag + 0.01 * cell;
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for (t, tri) in s.tris.iter().enumerate() {
            let [a, b, c] = tri.map(|i| s.p[i as usize]);
            let lo = a.min(b).min(c);
            let hi = a.max(b).max(c);
            let (i0, i1) = (
                Self::index_of(origin, cell, dims, lo),
                Self::index_of(origin, cell, dims, hi),
            );
            for k in i0[2]..=i1[2] {
                for j in i0[1]..=i1[1] {
                    for i in i0[0]..=i1[0] {
                        let centre =
                            origin + (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * cell;
                        let q = closest_on_triangle(centre, a, b, c);
                        if q.distance(centre) <= reach {
                            pairs.push(((i + dims[0] * (j + dims[1] * k)) as u32, t as u32));
                        }
                    }
                }
            }
        }
        let cells = dims[0] * dims[1] * dims[2];
        let mut start = vec![0u32; cells + 1];
        for &(c, _) in &pairs {
            start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; pairs.len()];
        for &(c, t) in &pairs {
            items[fill[c as usize] as usize] = t;
            fill[c as usize] += 1;
        }
        Self {
            origin,
            cell,
            dims,
            start,
            items,
        }
    }

    /// Number of cells the triangles' bounding boxes cover (what building the grid
    /// costs), saturating.
    pub fn work(s: &Surface, origin: DVec3, cell: f64, dims: [usize; 3]) -> u64 {
        s.tris.iter().fold(0u64, |acc, tri| {
            let [a, b, c] = tri.map(|i| s.p[i as usize]);
            let i0 = Self::index_of(origin, cell, dims, a.min(b).min(c));
            let i1 = Self::index_of(origin, cell, dims, a.max(b).max(c));
            let n = (0..3).fold(1u64, |m, k| m * (i1[k] - i0[k] + 1) as u64);
            acc.saturating_add(n)
        })
    }

    /// Cell coordinates of `p`, clamped into the grid.
    fn index_of(origin: DVec3, cell: f64, dims: [usize; 3], p: DVec3) -> [usize; 3] {
        let f = (p - origin) / cell;
        let c = |x: f64, n: usize| {
            if x.is_nan() || x < 0.0 {
                0
            } else {
                (x as usize).min(n - 1)
            }
        };
        [c(f.x, dims[0]), c(f.y, dims[1]), c(f.z, dims[2])]
    }

    fn cell_items(&self, i: usize, j: usize, k: usize) -> &[u32] {
        let c = i + self.dims[0] * (j + self.dims[1] * k);
        &self.items[self.start[c] as usize..self.start[c + 1] as usize]
    }

    /// Whether `p` is within `tol` of the surface (`tol` at most a hundredth of a cell).
    pub fn near(&self, s: &Surface, p: DVec3, tol: f64) -> bool {
        let [i, j, k] = Self::index_of(self.origin, self.cell, self.dims, p);
        self.cell_items(i, j, k).iter().any(|&t| {
            let [a, b, c] = s.tris[t as usize].map(|v| s.p[v as usize]);
            closest_on_triangle(p, a, b, c).distance(p) <= tol
        })
    }

    /// The closest point of the surface to `p`.
    pub fn closest(&self, s: &Surface, p: DVec3) -> DVec3 {
        let c = Self::index_of(self.origin, self.cell, self.dims, p);
        let mut best = (f64::INFINITY, p);
        let max_r = self.dims.iter().copied().max().unwrap_or(1);
        for r in 0..=max_r {
            let lo = c.map(|x| x.saturating_sub(r));
            let hi = [0, 1, 2].map(|a| (c[a] + r).min(self.dims[a] - 1));
            for k in lo[2]..=hi[2] {
                for j in lo[1]..=hi[1] {
                    for i in lo[0]..=hi[0] {
                        let ring = [i.abs_diff(c[0]), j.abs_diff(c[1]), k.abs_diff(c[2])];
                        if ring.iter().copied().max() != Some(r) {
                            continue;
                        }
                        for &t in self.cell_items(i, j, k) {
                            let [a, b, cc] = s.tris[t as usize].map(|v| s.p[v as usize]);
                            let q = closest_on_triangle(p, a, b, cc);
                            let d = q.distance_squared(p);
                            if d < best.0 {
                                best = (d, q);
                            }
                        }
                    }
                }
            }
            let reach = r as f64 * self.cell;
            if best.0 <= reach * reach {
                break;
            }
        }
        if best.0.is_finite() {
            best.1
        } else {
            // Only if no cell lists a triangle, which a validated surface inside the
            // grid cannot give; search every triangle.
            s.tris
                .iter()
                .map(|t| {
                    let [a, b, cc] = t.map(|v| s.p[v as usize]);
                    closest_on_triangle(p, a, b, cc)
                })
                .min_by(|x, y| x.distance_squared(p).total_cmp(&y.distance_squared(p)))
                .unwrap_or(p)
        }
    }
}

/// Parameter `t ∈ [0, 1]` of the first crossing of the segment `a + t (b − a)` with
/// triangle `(p, q, r)` (Möller–Trumbore, edges included up to a relative `1e-9`).
fn segment_triangle(a: DVec3, b: DVec3, p: DVec3, q: DVec3, r: DVec3) -> Option<f64> {
    let d = b - a;
    let e1 = q - p;
    let e2 = r - p;
    let pv = d.cross(e2);
    let det = e1.dot(pv);
    let scale = d.length() * e1.length() * e2.length();
    if !gt(det.abs(), 1e-14 * scale) {
        return None;
    }
    let inv = 1.0 / det;
    let s = a - p;
    let u = s.dot(pv) * inv;
    let qv = s.cross(e1);
    let v = d.dot(qv) * inv;
    let t = e2.dot(qv) * inv;
    let tol = 1e-9;
    if u >= -tol && v >= -tol && u + v <= 1.0 + tol && (-tol..=1.0 + tol).contains(&t) {
        Some(t.clamp(0.0, 1.0))
    } else {
        None
    }
}

impl TriGrid {
    /// Parameter `t ∈ [0, 1]` of the crossing of segment `a → b` with the surface
    /// nearest `a`, if one is found.
    pub fn first_crossing(&self, s: &Surface, a: DVec3, b: DVec3) -> Option<f64> {
        let i0 = Self::index_of(self.origin, self.cell, self.dims, a.min(b));
        let i1 = Self::index_of(self.origin, self.cell, self.dims, a.max(b));
        let mut best: Option<f64> = None;
        for k in i0[2]..=i1[2] {
            for j in i0[1]..=i1[1] {
                for i in i0[0]..=i1[0] {
                    for &t in self.cell_items(i, j, k) {
                        let [p, q, r] = s.tris[t as usize].map(|v| s.p[v as usize]);
                        if let Some(x) = segment_triangle(a, b, p, q, r) {
                            if best.is_none_or(|y| x < y) {
                                best = Some(x);
                            }
                        }
                    }
                }
            }
        }
        best
    }
}
