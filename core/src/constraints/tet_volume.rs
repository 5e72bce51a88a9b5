//! Tetrahedral volume constraints (solid organs).
//!
//! For a tet with corners `x1..x4` the constraint is `C = 6V − 6V0` with
//!
//! ```text
//! 6V = (x2 − x1) × (x3 − x1) · (x4 − x1)
//! ∇₂ = (x3 − x1) × (x4 − x1)
//! ∇₃ = (x4 − x1) × (x2 − x1)
//! ∇₄ = (x2 − x1) × (x3 − x1)
//! ∇₁ = −(∇₂ + ∇₃ + ∇₄)        (= (x4 − x2) × (x3 − x2))
//! ```
//!
//! The compliance of a tet is derived from a bulk modulus `κ` so that the constraint
//! energy `C² / (2α)` equals the volumetric energy `κ (V − V0)² / (2 V0)`:
//! `α = 36 V0 / κ`, i.e. `α = 36 V0 c` for a volume compliance `c = 1/κ` (1/Pa).

use super::{xpbd_delta, SubstepCtx};
use glam::Vec3;

/// Structure-of-arrays tet-volume storage.
#[derive(Clone, Debug, Default)]
pub struct TetVolumes {
    /// The four corners of each tet (positively oriented at rest).
    pub tets: Vec<[u32; 4]>,
    /// Rest value `6 V0` (m³), > 0.
    pub rest_6v: Vec<f32>,
    /// Compliance α (m⁶/J): `36 V0 / κ`.
    pub compliances: Vec<f32>,
    /// Damping β (J·s/m⁶, so that `α β` is a time).
    pub dampings: Vec<f32>,
    /// Multiplier λ of the current substep.
    pub lambdas: Vec<f32>,
}

/// `6V` and the four gradients of the tet with corners `p`.
#[inline]
#[must_use]
pub fn six_volume_and_gradients(p: [Vec3; 4]) -> (f32, [Vec3; 4]) {
    let (e1, e2, e3) = (p[1] - p[0], p[2] - p[0], p[3] - p[0]);
    let g1 = e2.cross(e3);
    let g2 = e3.cross(e1);
    let g3 = e1.cross(e2);
    (e1.dot(g1), [-(g1 + g2 + g3), g1, g2, g3])
}

impl TetVolumes {
    /// Number of tets.
    #[must_use]
    pub fn len(&self) -> usize {
        self.tets.len()
    }

    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.tets.is_empty()
    }

    /// Append a constraint.
    pub fn push(&mut self, tet: [u32; 4], rest_6v: f32, alpha: f32, beta: f32) {
        self.tets.push(tet);
        self.rest_6v.push(rest_6v);
        self.compliances.push(alpha);
        self.dampings.push(beta);
        self.lambdas.push(0.0);
    }

    /// One Gauss–Seidel sweep over all tets.
    pub fn project(
        &mut self,
        x: &mut [Vec3],
        x_prev: &[Vec3],
        w: &[f32],
        ctx: &SubstepCtx,
        imp: &mut [Vec3],
    ) {
        for t in 0..self.tets.len() {
            let ids = self.tets[t].map(|i| i as usize);
            let p = ids.map(|i| x[i]);
            let (v6, g) = six_volume_and_gradients(p);
            let ws = ids.map(|i| w[i]);
            let wg2: f32 = (0..4).map(|k| ws[k] * g[k].length_squared()).sum();
            let (at, gamma) = ctx.alpha_gamma(self.compliances[t], self.dampings[t]);
            let gdx = if gamma > 0.0 {
                (0..4).map(|k| g[k].dot(p[k] - x_prev[ids[k]])).sum()
            } else {
                0.0
            };
            let dl = xpbd_delta(v6 - self.rest_6v[t], self.lambdas[t], wg2, at, gamma, gdx);
            self.lambdas[t] += dl;
            for k in 0..4 {
                x[ids[k]] += g[k] * (ws[k] * dl);
            }
            if !imp.is_empty() {
                for k in 0..4 {
                    imp[ids[k]] += g[k] * dl;
                }
            }
        }
    }
    /// Largest relative volume error `|V − V0| / V0` of any tet.
    #[must_use]
    pub fn max_violation(&self, x: &[Vec3]) -> f32 {
        let mut worst = 0.0_f32;
        for t in 0..self.tets.len() {
            let (v6, _) = six_volume_and_gradients(self.tets[t].map(|i| x[i as usize]));
            worst = worst.max((v6 - self.rest_6v[t]).abs() / self.rest_6v[t]);
        }
        worst
    }
}
