//! Plane contacts: every dynamic node kept on the positive side of a plane.
//!
//! For the plane `n · x = d` (unit normal `n`), node `i` with radius `r_i` (its largest
//! collision sphere, 0 for a bare node: vertex–plane and sphere–plane contact in one)
//! has the unilateral constraint `C = n · x_i − d − r_i ≥ 0`, `∇_i C = n`, λ clamped
//! to `λ ≥ 0`, so the plane pushes and never pulls. One multiplier per (plane, node) pair is kept for the substep.

use super::{xpbd_delta, SubstepCtx};
use glam::Vec3;

/// Structure-of-arrays plane storage.
#[derive(Clone, Debug, Default)]
pub struct Planes {
    /// Unit normals, pointing to the allowed side.
    pub normals: Vec<Vec3>,
    /// Offsets `d` (m): the plane is `n · x = d`.
    pub offsets: Vec<f32>,
    /// Compliance α (m/N).
    pub compliances: Vec<f32>,
    /// Multipliers, `node_count` per plane, plane-major.
    pub lambdas: Vec<f32>,
    /// Number of nodes each plane acts on (all nodes of the world).
    pub node_count: usize,
    /// Radius of each node against the planes (m): its largest collision sphere, 0
    /// for a bare node; `node_count` entries.
    pub radii: Vec<f32>,
}

impl Planes {
    /// Number of planes.
    #[must_use]
    pub fn len(&self) -> usize {
        self.normals.len()
    }

    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.normals.is_empty()
    }

    /// Append a plane acting on `node_count` nodes.
    pub fn push(&mut self, normal: Vec3, offset: f32, alpha: f32, node_count: usize) {
        self.node_count = node_count;
        self.normals.push(normal.normalize());
        self.offsets.push(offset);
        self.compliances.push(alpha);
        self.lambdas.resize(self.lambdas.len() + node_count, 0.0);
        self.radii.resize(node_count, 0.0);
    }

    /// One sweep over every (plane, dynamic node) pair.
    pub fn project(&mut self, x: &mut [Vec3], w: &[f32], ctx: &SubstepCtx, imp: &mut [Vec3]) {
        let n_nodes = self.node_count;
        for p in 0..self.normals.len() {
            let (n, d) = (self.normals[p], self.offsets[p]);
            let (at, _) = ctx.alpha_gamma(self.compliances[p], 0.0);
            let lams = &mut self.lambdas[p * n_nodes..(p + 1) * n_nodes];
            for i in 0..n_nodes {
                if w[i] <= 0.0 {
                    continue;
                }
                let c = n.dot(x[i]) - d - self.radii[i];
                let lam = lams[i];
                if c >= 0.0 && lam == 0.0 {
                    continue;
                }
                let dl = xpbd_delta(c, lam, w[i], at, 0.0, 0.0);
                let new = (lam + dl).max(0.0);
                lams[i] = new;
                x[i] += n * (w[i] * (new - lam));
                if !imp.is_empty() {
                    imp[i] += n * (new - lam);
                }
            }
        }
    }
    /// Deepest penetration of a dynamic node below any plane (m).
    #[must_use]
    pub fn max_violation(&self, x: &[Vec3], w: &[f32]) -> f32 {
        let mut worst = 0.0_f32;
        for p in 0..self.normals.len() {
            for (i, (xi, &wi)) in x.iter().zip(w).enumerate() {
                if wi > 0.0 {
                    worst = worst.max(self.offsets[p] + self.radii[i] - self.normals[p].dot(*xi));
                }
            }
        }
        worst
    }
}
