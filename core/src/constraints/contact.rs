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

use super::sweep::{with_lanes, Kernels};
use super::SubstepCtx;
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
    /// The kernels' view of the pairs (made by [`Self::prepare`]).
    pub prepared: PreparedPairs,
}

/// The candidate pairs as the contact kernels read them: sphere–sphere pairs first,
/// then sphere–triangle pairs, each kind in colour order (the pair lists of
/// [`Contacts`] are reordered to match), with the scratch of the colouring.
#[derive(Clone, Debug, Default)]
pub struct PreparedPairs {
    /// Whether it matches the current pair list.
    pub valid: bool,
    /// Number of sphere–sphere pairs (they come first).
    pub sphere_pairs: usize,
    /// Node of each pair's sphere `a`.
    pub p: Vec<u32>,
    /// The other side's node (sphere–sphere, repeated) or triangle corners.
    pub other: Vec<[u32; 3]>,
    /// Contact distance `r_a + r_b` or `r + h` (m).
    pub reach: Vec<f32>,
    /// Colouring of the sphere–sphere pairs.
    pub sphere_colours: viscera_simd::Colouring,
    /// Colouring of the sphere–triangle pairs.
    pub triangle_colours: viscera_simd::Colouring,
    scratch_kinds: Vec<PairKind>,
    scratch_a: Vec<u32>,
    scratch_b: Vec<u32>,
}

impl Contacts {
    /// The elements the pair lists and their prepared view have room for, all
    /// together: it grows only in a frame with more pairs than any before
    /// (allocation accounting).
    #[must_use]
    pub fn capacity(&self) -> usize {
        let pp = &self.prepared;
        self.kinds.capacity()
            + self.a.capacity()
            + self.b.capacity()
            + self.lambdas.capacity()
            + pp.p.capacity()
            + pp.other.capacity()
            + pp.reach.capacity()
            + pp.sphere_colours.capacity()
            + pp.triangle_colours.capacity()
            + pp.scratch_kinds.capacity()
            + pp.scratch_a.capacity()
            + pp.scratch_b.capacity()
    }
}

/// The constraint value `C` of one pair at positions `x` (negative when it
/// penetrates; by distance alone, without the side test of the projection, see
/// [`viscera_simd::contacts`]); `None` when the pair is degenerate (coincident
/// points).
fn gap(col: &Colliders, kind: PairKind, a: usize, b: usize, x: &[Vec3]) -> Option<f32> {
    let p = x[col.sphere_nodes[a] as usize];
    match kind {
        PairKind::SphereSphere => {
            let l = (p - x[col.sphere_nodes[b] as usize]).length();
            (l > f32::MIN_POSITIVE).then(|| l - (col.sphere_radii[a] + col.sphere_radii[b]))
        }
        PairKind::SphereTriangle => {
            let [ta, tb, tc] = col.triangles[b].map(|k| x[k as usize]);
            let (q, _) = closest_point_on_triangle(p, ta, tb, tc);
            let l = (p - q).length();
            let face = (tb - ta).cross(tc - ta);
            if !(l > 1e-9 || face != Vec3::ZERO) {
                return None;
            }
            let signed = l;
            Some(signed - (col.sphere_radii[a] + col.triangle_thickness[b]))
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
        self.prepared.valid = false;
        self.kinds.clear();
        self.a.clear();
        self.b.clear();
        self.lambdas.clear();
    }

    /// Keep only the pairs for which `keep(kind, a, b)` holds (in order).
    pub fn retain(&mut self, mut keep: impl FnMut(PairKind, u32, u32) -> bool) {
        self.prepared.valid = false;
        let mut n = 0;
        for k in 0..self.kinds.len() {
            if keep(self.kinds[k], self.a[k], self.b[k]) {
                self.kinds[n] = self.kinds[k];
                self.a[n] = self.a[k];
                self.b[n] = self.b[k];
                self.lambdas[n] = self.lambdas[k];
                n += 1;
            }
        }
        self.kinds.truncate(n);
        self.a.truncate(n);
        self.b.truncate(n);
        self.lambdas.truncate(n);
    }

    /// Add a candidate pair.
    pub fn push(&mut self, kind: PairKind, a: u32, b: u32) {
        self.prepared.valid = false;
        self.kinds.push(kind);
        self.a.push(a);
        self.b.push(b);
        self.lambdas.push(0.0);
    }

    /// Reorder the pairs for the kernels (sphere–sphere first, then sphere–triangle,
    /// each in colour order; `n` is the node count) and make their view. Allocates
    /// nothing once the buffers have grown; [`Self::project`] calls it when the pair
    /// list changed.
    pub fn prepare(&mut self, col: &Colliders, n: usize) {
        let pp = &mut self.prepared;
        let m = self.kinds.len();
        let is_ss = |k: PairKind| k == PairKind::SphereSphere;
        // Stable split by kind.
        pp.scratch_kinds.clear();
        pp.scratch_a.clear();
        pp.scratch_b.clear();
        for want_ss in [true, false] {
            for k in 0..m {
                if is_ss(self.kinds[k]) == want_ss {
                    pp.scratch_kinds.push(self.kinds[k]);
                    pp.scratch_a.push(self.a[k]);
                    pp.scratch_b.push(self.b[k]);
                }
            }
        }
        let n_ss = pp.scratch_kinds.iter().filter(|&&k| is_ss(k)).count();
        let (sa, sb) = (&pp.scratch_a, &pp.scratch_b);
        let node = |i: u32| col.sphere_nodes[i as usize];
        use viscera_simd::{Within, MAX_PAIR_COLOURS};
        pp.sphere_colours.colour(
            n,
            n_ss,
            |e| [node(sa[e]), node(sb[e])],
            MAX_PAIR_COLOURS,
            Within::Element,
        );
        pp.triangle_colours.colour(
            n,
            m - n_ss,
            |e| {
                let t = col.triangles[sb[n_ss + e] as usize];
                [node(sa[n_ss + e]), t[0], t[1], t[2]]
            },
            MAX_PAIR_COLOURS,
            Within::Element,
        );
        pp.p.clear();
        pp.other.clear();
        pp.reach.clear();
        self.kinds.clear();
        self.a.clear();
        self.b.clear();
        let orders = [
            (0, &pp.sphere_colours.order),
            (n_ss, &pp.triangle_colours.order),
        ];
        for (base, order) in orders {
            for &e in order {
                let e = base + e as usize;
                let (kind, a, b) = (pp.scratch_kinds[e], pp.scratch_a[e], pp.scratch_b[e]);
                self.kinds.push(kind);
                self.a.push(a);
                self.b.push(b);
                pp.p.push(node(a));
                let ra = col.sphere_radii[a as usize];
                match kind {
                    PairKind::SphereSphere => {
                        let q = node(b);
                        pp.other.push([q, q, q]);
                        pp.reach.push(ra + col.sphere_radii[b as usize]);
                    }
                    PairKind::SphereTriangle => {
                        pp.other.push(col.triangles[b as usize]);
                        pp.reach.push(ra + col.triangle_thickness[b as usize]);
                    }
                }
            }
        }
        self.lambdas.clear();
        self.lambdas.resize(m, 0.0);
        pp.sphere_pairs = n_ss;
        pp.valid = true;
    }

    /// One Gauss–Seidel sweep over the candidates, colour by colour (see
    /// [`viscera_simd::contacts`]); with `last` (the substep's last iteration)
    /// friction is applied too, once per substep, against the substep's whole
    /// tangential motion and the contact's whole normal multiplier.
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
        kernels: Kernels,
    ) {
        if self.kinds.is_empty() {
            return;
        }
        if !self.prepared.valid {
            // The pair list changed since the last prepare (its multipliers restart
            // at zero, as at the start of a substep).
            self.prepare(col, x.len());
        }
        let (at, _) = ctx.alpha_gamma(self.compliance, 0.0);
        let k = viscera_simd::ContactConstants {
            alpha_tilde: at,
            friction: last && self.static_friction > 0.0,
            static_friction: self.static_friction,
            dynamic_friction: self.dynamic_friction,
        };
        let pp = &self.prepared;
        let ns = pp.sphere_pairs;
        let mut st = viscera_simd::ProjectState {
            x: bytemuck::cast_slice_mut(x),
            x_prev: bytemuck::cast_slice(x_prev),
            w,
            imp: bytemuck::cast_slice_mut(imp),
        };
        let (lam_s, lam_t) = self.lambdas.split_at_mut(ns);
        let ss = viscera_simd::ContactSet {
            p: &pp.p[..ns],
            other: &pp.other[..ns],
            reach: &pp.reach[..ns],
            colours: &pp.sphere_colours.colours,
            serial_from: pp.sphere_colours.serial_from,
        };
        let tri = viscera_simd::ContactSet {
            p: &pp.p[ns..],
            other: &pp.other[ns..],
            reach: &pp.reach[ns..],
            colours: &pp.triangle_colours.colours,
            serial_from: pp.triangle_colours.serial_from,
        };
        use viscera_simd::contacts as kc;
        with_lanes!(kernels, L => {
            kc::project_sphere_pairs::<L>(&mut st, &ss, lam_s, &k);
            kc::project_sphere_triangles::<L>(&mut st, &tri, lam_t, &k);
        });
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
                gap(
                    col,
                    self.kinds[k],
                    self.a[k] as usize,
                    self.b[k] as usize,
                    x,
                )
            })
            .map(|c| -c)
            .fold(0.0, f32::max)
    }
}
