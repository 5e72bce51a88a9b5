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

use super::sweep::{with_lanes, Kernels, Solver};
use super::SubstepCtx;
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
    /// Colour ranges once coloured (empty before).
    pub colours: Vec<u32>,
    /// Inverse masses of each limit's first and second node (per-limit copies of the
    /// nodes' for the kernels; remade by [`Self::copy_masses`]).
    pub end_w: [Vec<f32>; 2],
    /// Blocks of a colour computed in parallel (scratch).
    pub scratch: Vec<viscera_simd::StrainOut>,
    /// Slack of each block of eight recorded by the first sweep of a substep (see
    /// [`viscera_simd::project_strain_limits`]); one entry per limit.
    pub slack: Vec<f32>,
    /// Longest upper bound `(1 + s⁺) l0` of any limit (m), set by [`Self::colour`].
    pub max_length: f32,
    /// First colour whose limits may share nodes (projected one at a time).
    pub serial_from: usize,
    /// The Jacobi pass of [`Solver::Jacobi`] and [`Solver::Hybrid`]
    /// (planned on first use).
    pub jacobi: super::JacobiPass,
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
        self.colours.clear();
    }

    /// Sort the limits by colour (see the module docs of [`crate::constraints`]);
    /// `n` is the number of nodes. Idempotent for an already coloured set.
    pub fn colour(&mut self, n: usize) {
        if self.colours.last().map(|&c| c as usize) == Some(self.len()) {
            return;
        }
        let pairs: Vec<[u32; 2]> = self.a.iter().zip(&self.b).map(|(&a, &b)| [a, b]).collect();
        let c = viscera_simd::Colouring::greedy(
            n,
            self.len(),
            |e| &pairs[e][..],
            super::tet_volume::MAX_COLOURS,
        );
        let permf = |v: &[f32]| c.order.iter().map(|&k| v[k as usize]).collect::<Vec<_>>();
        let permu = |v: &[u32]| c.order.iter().map(|&k| v[k as usize]).collect::<Vec<_>>();
        self.a = permu(&self.a);
        self.b = permu(&self.b);
        self.rest_lengths = permf(&self.rest_lengths);
        self.max_stretch = permf(&self.max_stretch);
        self.max_compression = permf(&self.max_compression);
        self.compliances = permf(&self.compliances);
        self.dampings = permf(&self.dampings);
        self.lambdas = permf(&self.lambdas);
        self.colours = c.colours;
        self.serial_from = c.serial_from;
        for v in &mut self.end_w {
            v.clear();
        }
        self.jacobi.invalidate();
        self.max_length = self
            .rest_lengths
            .iter()
            .zip(&self.max_stretch)
            .map(|(&l0, &s)| (1.0 + s) * l0)
            .fold(0.0, f32::max);
    }

    /// Copy the nodes' inverse masses `w` into the per-limit arrays (after colouring,
    /// and whenever masses change).
    pub fn copy_masses(&mut self, w: &[f32]) {
        let [wa, wb] = &mut self.end_w;
        wa.clear();
        wa.extend(self.a.iter().map(|&i| w[i as usize]));
        wb.clear();
        wb.extend(self.b.iter().map(|&j| w[j as usize]));
        self.jacobi.invalidate();
    }

    /// Number of colours (after [`Self::colour`]).
    #[must_use]
    pub fn colour_count(&self) -> usize {
        self.colours.len().saturating_sub(1)
    }

    /// One sweep over all limits: for [`Solver::GaussSeidel`] colour by colour
    /// (an uncoloured set is swept one limit at a time in storage order); for
    /// [`Solver::Jacobi`] one Jacobi pass over every limit; for
    /// [`Solver::Hybrid`] the colours of at least [`super::HYBRID_MIN_COLOUR`]
    /// limits by Gauss–Seidel, then one Jacobi pass over the rest (see
    /// [`viscera_simd::jacobi`]). `w` holds the inverse masses of nodes `0..w.len()`.
    ///
    /// `reference` holds the positions at the substep's first sweep (`first`): that
    /// sweep records each Gauss–Seidel block's slack, later ones skip — exactly — the
    /// blocks that cannot have become active since (see
    /// [`viscera_simd::project_strain_limits`]). An empty `reference` records and skips
    /// nothing. A Jacobi pass skips nothing.
    #[allow(clippy::too_many_arguments)]
    pub fn project(
        &mut self,
        x: &mut [Vec3],
        x_prev: &[Vec3],
        w: &[f32],
        ctx: &SubstepCtx,
        imp: &mut [Vec3],
        kernels: Kernels,
        solver: Solver,
        reference: &[Vec3],
        first: bool,
    ) {
        self.sweep(
            x, x_prev, w, ctx, imp, kernels, solver, reference, first, false, false,
        );
    }

    /// One sweep (as [`Self::project`] for `solver`) treating every limit as the
    /// bilateral compliant distance constraint `C = l − l0` (the bands are ignored and
    /// the multiplier is free of sign; see
    /// [`viscera_simd::kernels::project_distances`]). Nothing is skipped. This is how
    /// the spring constraints of [`crate::SpringMode::Constraint`] are projected.
    /// `backward` takes the Gauss–Seidel colours last to first
    /// ([`viscera_simd::StrainSet::backward`]; a Jacobi pass has no order).
    #[allow(clippy::too_many_arguments)]
    pub fn project_bilateral(
        &mut self,
        x: &mut [Vec3],
        x_prev: &[Vec3],
        w: &[f32],
        ctx: &SubstepCtx,
        imp: &mut [Vec3],
        kernels: Kernels,
        solver: Solver,
        backward: bool,
    ) {
        self.sweep(
            x,
            x_prev,
            w,
            ctx,
            imp,
            kernels,
            solver,
            &[],
            true,
            true,
            backward,
        );
    }

    #[allow(clippy::too_many_arguments)]
    fn sweep(
        &mut self,
        x: &mut [Vec3],
        x_prev: &[Vec3],
        w: &[f32],
        ctx: &SubstepCtx,
        imp: &mut [Vec3],
        kernels: Kernels,
        solver: Solver,
        reference: &[Vec3],
        first: bool,
        bilateral: bool,
        backward: bool,
    ) {
        if self.end_w[0].len() != self.len() {
            self.copy_masses(w);
        }
        let whole = [0, self.len() as u32];
        let coloured = self.colours.last().map(|&c| c as usize) == Some(self.len());
        let set = viscera_simd::StrainSet {
            a: &self.a,
            b: &self.b,
            wa: &self.end_w[0],
            wb: &self.end_w[1],
            rest: &self.rest_lengths,
            max_stretch: &self.max_stretch,
            max_compression: &self.max_compression,
            alpha: &self.compliances,
            beta: &self.dampings,
            colours: if coloured { &self.colours } else { &whole },
            serial_from: if coloured { self.serial_from } else { 0 },
            backward,
        };
        // A Jacobi sweep has no Gauss–Seidel blocks to record or skip.
        let use_slack = !reference.is_empty() && solver != Solver::Jacobi;
        let moved = if first || !use_slack {
            0.0
        } else {
            // A maximum is exact in any order, so the parallel reduction gives the same
            // bits as the serial one.
            let far = |x: &[Vec3], r: &[Vec3]| {
                x.iter()
                    .zip(r)
                    .map(|(a, b)| (*a - *b).length_squared())
                    .fold(0.0_f32, f32::max)
            };
            let block = viscera_simd::kernels::PARALLEL_BLOCK;
            if x.len() >= viscera_simd::kernels::PARALLEL_ARRAY {
                use rayon::prelude::*;
                x.par_chunks(block)
                    .zip(reference.par_chunks(block))
                    .map(|(a, b)| far(a, b))
                    .reduce(|| 0.0, f32::max)
                    .sqrt()
            } else {
                far(x, reference).sqrt()
            }
        };
        let mut st = viscera_simd::ProjectState {
            x: bytemuck::cast_slice_mut(x),
            x_prev: bytemuck::cast_slice(x_prev),
            w,
            imp: bytemuck::cast_slice_mut(imp),
        };
        let k = ctx.constants();
        self.slack.resize(self.a.len(), f32::NEG_INFINITY);
        let mut sl = viscera_simd::Slack {
            reference: bytemuck::cast_slice(reference),
            slack: &mut self.slack,
            // Without a reference every sweep records (so nothing is ever skipped).
            record: first || !use_slack,
            moved,
            eps: 1e-6 * self.max_length,
        };
        use super::sweep::{parts, Part};
        use viscera_simd::kernels as kn;
        let (lam, scratch) = (&mut self.lambdas, &mut self.scratch);
        for part in parts(solver, backward).into_iter().flatten() {
            match part {
                Part::GaussSeidel { min_colour: min } => with_lanes!(kernels, L => {
                    let (st, sl) = (&mut st, &mut sl);
                    if bilateral {
                        kn::project_distances::<L>(st, &set, lam, &k, scratch, sl, min);
                    } else {
                        kn::project_strain_limits::<L>(st, &set, lam, &k, scratch, sl, min);
                    }
                }),
                Part::Jacobi => {
                    let jp = &mut self.jacobi;
                    if !jp.is_for(solver) {
                        let (colours, serial_from) = (set.colours, set.serial_from);
                        let ranges =
                            super::sweep::jacobi_ranges(solver, colours, serial_from, self.a.len());
                        jp.plan =
                            viscera_simd::JacobiPlan::edges(w.len(), &self.a, &self.b, w, &ranges);
                        jp.made_for = Some(solver);
                    }
                    let (plan, js) = (&jp.plan, &mut jp.scratch);
                    use viscera_simd::jacobi as jc;
                    with_lanes!(kernels, L => {
                        if bilateral {
                            jc::jacobi_distances::<L>(&mut st, &set, lam, &k, plan, js);
                        } else {
                            jc::jacobi_strain_limits::<L>(&mut st, &set, lam, &k, plan, js);
                        }
                    })
                }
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
