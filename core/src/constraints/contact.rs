//! Contacts: unilateral XPBD constraints between collision primitives.
//!
//! Primitives are **spheres** (a radius on a node: collision spheres of a solid organ,
//! the spheres of a tool, or the vertices of a surface with the surface's thickness as
//! radius) and **triangles** (surface triangles of an organ, with a thickness). Every
//! primitive belongs to a group (its body or tool); pairs inside one group are skipped
//! unless the group collides with itself. Two pair kinds cover every case:
//!
//! ```text
//! sphere p (radius r_p) – sphere q (radius r_q):
//!     C = |x_p − x_q| − (r_p + r_q) ≥ 0,   ∇_p = n, ∇_q = −n,  n = (x_p − x_q)/|x_p − x_q|
//! sphere p (radius r) – triangle (a, b, c) of thickness h:
//!     q(β) the closest point of the triangle, β its barycentric weights (clamped to
//!     edges and corners),  C = |x_p − q| − (r + h) ≥ 0,
//!     ∇_p = n,  ∇_k = −β_k n  (k = a, b, c),  n = (x_p − q)/|x_p − q|
//! ```
//!
//! Triangle–triangle contact is resolved as vertex–triangle pairs: the vertices of a
//! surface are spheres of that surface. Each iteration re-evaluates the geometry, so a
//! sphere sliding across a surface switches triangles within a substep. `λ ≥ 0`: a
//! contact pushes and never pulls.
//!
//! **Friction** (optional, Coulomb), once per substep in its last iteration: the
//! relative tangential motion of the contact over the substep, `δ_t`, is undone when
//! `|δ_t| / Σw|∇|² < μ_s λ_n` (static), otherwise reduced by `μ_k λ_n Σw|∇|²`
//! (dynamic), the positional form of Coulomb's law in XPBD. (Applied in every
//! iteration instead, the static test would see only what the previous iteration
//! left of `δ_t` and hold what should slide.)
//!
//! The candidate pairs come from the broad phase (a spatial hash, see
//! [`crate::geometry::collide`]) once per frame, with boxes inflated by how far a
//! primitive can move in a frame; the narrow phase runs in every iteration on those
//! candidates.

use super::{xpbd_delta, SubstepCtx};
use crate::geometry::collide::closest_point_on_triangle;
use glam::Vec3;

/// The kind of a candidate pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairKind {
    /// Sphere `a` against sphere `b`.
    SphereSphere,
    /// Sphere `a` against triangle `b`.
    SphereTriangle,
}

/// Collision primitives of a scene, structure of arrays.
#[derive(Clone, Debug, Default)]
pub struct Colliders {
    /// Node of each sphere.
    pub sphere_nodes: Vec<u32>,
    /// Radius of each sphere (m), ≥ 0.
    pub sphere_radii: Vec<f32>,
    /// Group (body or tool) of each sphere.
    pub sphere_groups: Vec<u32>,
    /// Corners of each triangle (outward winding).
    pub triangles: Vec<[u32; 3]>,
    /// Thickness (collision margin) of each triangle (m), ≥ 0.
    pub triangle_thickness: Vec<f32>,
    /// Group of each triangle.
    pub triangle_groups: Vec<u32>,
    /// Whether group `g` collides with itself.
    pub self_collision: Vec<bool>,
}

impl Colliders {
    /// Whether there is anything to collide.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.sphere_nodes.is_empty()
    }

    /// Whether spheres `i` and `j` may collide.
    #[must_use]
    pub fn spheres_may_touch(&self, i: usize, j: usize) -> bool {
        let (gi, gj) = (self.sphere_groups[i], self.sphere_groups[j]);
        (gi != gj
            || self
                .self_collision
                .get(gi as usize)
                .copied()
                .unwrap_or(false))
            && self.sphere_nodes[i] != self.sphere_nodes[j]
    }

    /// Whether sphere `i` and triangle `t` may collide (never a triangle's own corner).
    #[must_use]
    pub fn sphere_triangle_may_touch(&self, i: usize, t: usize) -> bool {
        let (gi, gt) = (self.sphere_groups[i], self.triangle_groups[t]);
        (gi != gt
            || self
                .self_collision
                .get(gi as usize)
                .copied()
                .unwrap_or(false))
            && !self.triangles[t].contains(&self.sphere_nodes[i])
    }
}

/// Contact constraints: the candidate pairs of the current frame and their multipliers.
#[derive(Clone, Debug, Default)]
pub struct Contacts {
    /// Kind of each candidate pair.
    pub kinds: Vec<PairKind>,
    /// First primitive (a sphere).
    pub a: Vec<u32>,
    /// Second primitive (a sphere or a triangle, by kind).
    pub b: Vec<u32>,
    /// Multiplier λ of the current substep (≥ 0).
    pub lambdas: Vec<f32>,
    /// Compliance α of every contact (m/N); 0 is a hard contact.
    pub compliance: f32,
    /// Static friction coefficient μ_s (≥ 0).
    pub static_friction: f32,
    /// Dynamic friction coefficient μ_k (≥ 0, at most μ_s).
    pub dynamic_friction: f32,
}

/// The geometry of one pair at positions `x`: `(C, n, weights)` where the corners'
/// gradients are `−w_k n`; `None` when the pair is degenerate (coincident points).
#[inline]
fn evaluate(
    col: &Colliders,
    kind: PairKind,
    a: usize,
    b: usize,
    x: &[Vec3],
) -> Option<(f32, Vec3, [u32; 3], [f32; 3])> {
    let p = x[col.sphere_nodes[a] as usize];
    match kind {
        PairKind::SphereSphere => {
            let nq = col.sphere_nodes[b];
            let d = p - x[nq as usize];
            let l = d.length();
            if l.is_nan() || l <= f32::MIN_POSITIVE {
                return None;
            }
            let c = l - (col.sphere_radii[a] + col.sphere_radii[b]);
            Some((c, d / l, [nq, nq, nq], [1.0, 0.0, 0.0]))
        }
        PairKind::SphereTriangle => {
            let tri = col.triangles[b];
            let [ta, tb, tc] = tri.map(|k| x[k as usize]);
            let (q, w) = closest_point_on_triangle(p, ta, tb, tc);
            let d = p - q;
            let l = d.length();
            let n = if l > 1e-9 {
                d / l
            } else {
                let f = (tb - ta).cross(tc - ta).normalize_or_zero();
                if f == Vec3::ZERO {
                    return None;
                }
                f
            };
            let c = l - (col.sphere_radii[a] + col.triangle_thickness[b]);
            Some((c, n, tri, w))
        }
    }
}

impl Contacts {
    /// Number of candidate pairs.
    #[must_use]
    pub fn len(&self) -> usize {
        self.kinds.len()
    }

    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.kinds.is_empty()
    }

    /// Forget the candidates (keeps the buffers).
    pub fn clear(&mut self) {
        self.kinds.clear();
        self.a.clear();
        self.b.clear();
        self.lambdas.clear();
    }

    /// Add a candidate pair.
    pub fn push(&mut self, kind: PairKind, a: u32, b: u32) {
        self.kinds.push(kind);
        self.a.push(a);
        self.b.push(b);
        self.lambdas.push(0.0);
    }

    /// One Gauss–Seidel sweep over the candidates; with `last` (the substep's last
    /// iteration) friction is applied too, once per substep, against the substep's
    /// whole tangential motion and the contact's whole normal multiplier.
    #[allow(clippy::too_many_arguments)]
    pub fn project(
        &mut self,
        col: &Colliders,
        x: &mut [Vec3],
        x_prev: &[Vec3],
        w: &[f32],
        ctx: &SubstepCtx,
        imp: &mut [Vec3],
        last: bool,
    ) {
        let (at, _) = ctx.alpha_gamma(self.compliance, 0.0);
        let friction = last && self.static_friction > 0.0;
        for k in 0..self.kinds.len() {
            let (a, b) = (self.a[k] as usize, self.b[k] as usize);
            let kind = self.kinds[k];
            let Some((c, n, corners, bw)) = evaluate(col, kind, a, b, x) else {
                continue;
            };
            let lam = self.lambdas[k];
            if c >= 0.0 && lam == 0.0 {
                continue;
            }
            let ip = col.sphere_nodes[a] as usize;
            let ncorner = if kind == PairKind::SphereSphere { 1 } else { 3 };
            let mut wsum = w[ip];
            for j in 0..ncorner {
                wsum += bw[j] * bw[j] * w[corners[j] as usize];
            }
            if wsum <= 0.0 {
                continue;
            }
            let dl = xpbd_delta(c, lam, wsum, at, 0.0, 0.0);
            let new = (lam + dl).max(0.0);
            let dl = new - lam;
            self.lambdas[k] = new;
            x[ip] += n * (w[ip] * dl);
            for j in 0..ncorner {
                let q = corners[j] as usize;
                x[q] -= n * (bw[j] * w[q] * dl);
            }
            if !imp.is_empty() {
                imp[ip] += n * dl;
                for j in 0..ncorner {
                    imp[corners[j] as usize] -= n * (bw[j] * dl);
                }
            }
            if friction && new > 0.0 {
                // Relative motion of the sphere against the contact point this substep.
                let mut rel = x[ip] - x_prev[ip];
                for j in 0..ncorner {
                    let q = corners[j] as usize;
                    rel -= (x[q] - x_prev[q]) * bw[j];
                }
                let tangential = rel - n * rel.dot(n);
                let len = tangential.length();
                if len <= f32::MIN_POSITIVE {
                    continue;
                }
                let lam_t = len / wsum;
                let scale = if lam_t < self.static_friction * new {
                    1.0
                } else {
                    (self.dynamic_friction * new / lam_t).min(1.0)
                };
                let t = tangential / len;
                let dlt = -lam_t * scale;
                x[ip] += t * (w[ip] * dlt);
                for j in 0..ncorner {
                    let q = corners[j] as usize;
                    x[q] -= t * (bw[j] * w[q] * dlt);
                }
                if !imp.is_empty() {
                    imp[ip] += t * dlt;
                    for j in 0..ncorner {
                        imp[corners[j] as usize] -= t * (bw[j] * dlt);
                    }
                }
            }
        }
    }

    /// Number of contacts carrying load (λ > 0).
    #[must_use]
    pub fn active(&self) -> usize {
        self.lambdas.iter().filter(|&&l| l > 0.0).count()
    }

    /// Deepest penetration among the candidates at positions `x` (m, ≥ 0).
    #[must_use]
    pub fn max_penetration(&self, col: &Colliders, x: &[Vec3]) -> f32 {
        (0..self.kinds.len())
            .filter_map(|k| {
                evaluate(
                    col,
                    self.kinds[k],
                    self.a[k] as usize,
                    self.b[k] as usize,
                    x,
                )
            })
            .map(|(c, ..)| -c)
            .fold(0.0, f32::max)
    }
}
