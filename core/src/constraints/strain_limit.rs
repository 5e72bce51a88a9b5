//! Strain limits: unilateral bounds on the length of a spring edge.
//!
//! For an edge `(a, b)` with rest length `l0`, stretch limit `s⁺` and compression
//! limit `s⁻` (fractions of `l0`), with `l = |x_b − x_a|`, `n = (x_b − x_a) / l`:
//!
//! ```text
//! over-stretch:    C = l − (1 + s⁺) l0 ≤ 0     (active when l > (1 + s⁺) l0, λ ≤ 0)
//! over-compression: C = l − (1 − s⁻) l0 ≥ 0     (active when l < (1 − s⁻) l0, λ ≥ 0)
//! ∇_b C = n,  ∇_a C = −n
//! ```
//!
//! The multiplier is clamped to its sign each iteration, so a limit that was pushed
//! earlier in the substep can let go again when the edge relaxes.

use super::{xpbd_delta, SubstepCtx};
use glam::Vec3;

/// Structure-of-arrays strain-limit storage.
#[derive(Clone, Debug, Default)]
pub struct StrainLimits {
    /// First node of each edge.
    pub a: Vec<u32>,
    /// Second node of each edge.
    pub b: Vec<u32>,
    /// Rest length (m).
    pub rest_lengths: Vec<f32>,
    /// Stretch limit `s⁺` (fraction of rest length, ≥ 0).
    pub max_stretch: Vec<f32>,
    /// Compression limit `s⁻` (fraction of rest length, in `[0, 1]`).
    pub max_compression: Vec<f32>,
    /// Compliance α (m/N).
    pub compliances: Vec<f32>,
    /// Damping β (N·s/m).
    pub dampings: Vec<f32>,
    /// Multiplier λ of the current substep (N·s²).
    pub lambdas: Vec<f32>,
}

impl StrainLimits {
    /// Number of limits.
    #[must_use]
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// Append a limit.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        a: u32,
        b: u32,
        rest: f32,
        s_max: f32,
        s_min: f32,
        alpha: f32,
        beta: f32,
    ) {
        self.a.push(a);
        self.b.push(b);
        self.rest_lengths.push(rest);
        self.max_stretch.push(s_max);
        self.max_compression.push(s_min);
        self.compliances.push(alpha);
        self.dampings.push(beta);
        self.lambdas.push(0.0);
    }

    /// The bound the edge is checked against and whether it is the upper one, or `None`
    /// when the edge is inside its band and carries no multiplier.
    #[inline]
    fn bound(&self, s: usize, l: f32) -> Option<(f32, bool)> {
        let l0 = self.rest_lengths[s];
        let hi = (1.0 + self.max_stretch[s]) * l0;
        let lo = (1.0 - self.max_compression[s]) * l0;
        let lam = self.lambdas[s];
        if l > hi || lam < 0.0 {
            Some((hi, true))
        } else if l < lo || lam > 0.0 {
            Some((lo, false))
        } else {
            None
        }
    }

    /// One Gauss–Seidel sweep over all limits.
    pub fn project(
        &mut self,
        x: &mut [Vec3],
        x_prev: &[Vec3],
        w: &[f32],
        ctx: &SubstepCtx,
        imp: &mut [Vec3],
    ) {
        for s in 0..self.a.len() {
            let (i, j) = (self.a[s] as usize, self.b[s] as usize);
            let d = x[j] - x[i];
            let l = d.length();
            if l <= f32::MIN_POSITIVE {
                continue;
            }
            let Some((bound, upper)) = self.bound(s, l) else {
                continue;
            };
            let n = d / l;
            let (wi, wj) = (w[i], w[j]);
            let (at, gamma) = ctx.alpha_gamma(self.compliances[s], self.dampings[s]);
            let gdx = if gamma > 0.0 {
                n.dot((x[j] - x_prev[j]) - (x[i] - x_prev[i]))
            } else {
                0.0
            };
            let lam = self.lambdas[s];
            let dl = xpbd_delta(l - bound, lam, wi + wj, at, gamma, gdx);
            let new = if upper {
                (lam + dl).min(0.0)
            } else {
                (lam + dl).max(0.0)
            };
            let dl = new - lam;
            self.lambdas[s] = new;
            x[i] -= n * (wi * dl);
            x[j] += n * (wj * dl);
            if !imp.is_empty() {
                imp[i] -= n * dl;
                imp[j] += n * dl;
            }
        }
    }
    /// Largest violation of any limit (m).
    #[must_use]
    pub fn max_violation(&self, x: &[Vec3]) -> f32 {
        let mut worst = 0.0_f32;
        for s in 0..self.a.len() {
            let l = (x[self.b[s] as usize] - x[self.a[s] as usize]).length();
            let l0 = self.rest_lengths[s];
            let over = l - (1.0 + self.max_stretch[s]) * l0;
            let under = (1.0 - self.max_compression[s]) * l0 - l;
            worst = worst.max(over).max(under);
        }
        worst
    }
}
