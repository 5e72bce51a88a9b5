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
//!
//! **Repair of inverted tets** (docs/model.md, "Recovery from inversion"). A tet whose
//! `6V` is at or below zero (inverted or flat) is put under repair: after each volume
//! sweep its free corners are moved onto its rest shape, rotated by the proper
//! rotation closest to its current deformation (per-tet shape matching, Müller et al.
//! 2005, with the rotation found by the iteration of Müller et al. 2016, which always
//! returns a rotation, never a reflection) and placed at its corners' mass-weighted
//! centre (at its pinned corners' centre when it has pinned corners). The tets under
//! repair leave it together, once each is positive and every corner of each is within
//! [`REPAIR_TOLERANCE`] of its rest size from its goal and has moved less than
//! [`REPAIR_REST_FRACTION`] of that over the substep (one at a time, an early one
//! would be bent again by its still-moving neighbours, with nothing to restore it:
//! the cubic law has no stiffness at rest). Tets that never invert are never touched.
//! The repair is suspended in a frame where the island has contact candidates (a tool
//! or another body pressing it) or carries loads on its nodes: there a tet is
//! inverted by what presses it, and moving its corners onto the rest shape throws
//! them through it (a grasper swept through the liver at 10 m/s turned the
//! gallbladder beside it inside out; random loads on a liver of soft springs spread
//! the repair to 359 of its 378 tets and collapsed it to 0.27 of its volume,
//! docs/model.md).

use super::sweep::{with_lanes, Kernels, Solver};
use super::SubstepCtx;
use glam::{Mat3, Quat, Vec3};

/// A tet leaves repair when every corner is within this fraction of the tet's rest
/// size (its largest corner distance from the rest centroid) from its goal.
pub const REPAIR_TOLERANCE: f32 = 1e-3;

/// ... and when no corner has moved more than this fraction of that tolerance over
/// the substep (so that they are not released moving).
pub const REPAIR_REST_FRACTION: f32 = 0.1;

/// Repair passes in a row with every tet under repair positive after which the
/// repair lets go even if some tet is not yet within [`REPAIR_TOLERANCE`] of its
/// goal: a tet whose goal its neighbours or pinned corners cannot reach would
/// otherwise hold the island rigid for ever.
pub const REPAIR_PATIENCE: u32 = 1000;

/// Iterations of the rotation extraction per repair projection (warm-started from the
/// tet's previous rotation).
pub const REPAIR_ROTATION_ITERATIONS: usize = 8;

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
    /// Colour ranges once coloured (empty before).
    pub colours: Vec<u32>,
    /// Inverse mass of each tet's corner `k`, `corner_w[k][t]` (a per-tet copy of the
    /// nodes' for the kernels; remade by [`Self::copy_masses`]).
    pub corner_w: [Vec<f32>; 4],
    /// Blocks of a colour computed in parallel (scratch).
    pub scratch: Vec<viscera_simd::TetOut>,
    /// First colour whose tets may share nodes (projected one at a time).
    pub serial_from: usize,
    /// The Jacobi pass of [`Solver::Jacobi`] and [`Solver::Hybrid`]
    /// (planned on first use).
    pub jacobi: super::JacobiPass,
    /// Rest positions of each tet's corners relative to its first corner (m).
    pub rest_shape: Vec<[Vec3; 4]>,
    /// Whether each tet is under repair (see the module docs).
    pub repairing: Vec<bool>,
    /// The rotation last found for each tet under repair (warm start).
    pub rotations: Vec<Quat>,
    /// Repair passes in a row in which every tet under repair was positive but not
    /// yet all within tolerance (see the module constant `REPAIR_PATIENCE`).
    pub positive_passes: u32,
    /// Whether the repair may act in the current frame: not while the island has
    /// contact candidates (set by the step; see the module docs).
    pub repair_suspended: bool,
}

/// Most colours before the overflow colour.
pub const MAX_COLOURS: usize = 64;

/// The proper rotation closest to `f` (Müller, Bender, Chentanez & Macklin 2016, "A
/// robust method to extract the rotational part of deformations"), iterated from
/// `q` (updated). Never a reflection, also for an inverted `f`.
#[must_use]
pub fn extract_rotation(f: Mat3, q: &mut Quat) -> Mat3 {
    for _ in 0..REPAIR_ROTATION_ITERATIONS {
        let r = Mat3::from_quat(*q);
        let omega = r.x_axis.cross(f.x_axis) + r.y_axis.cross(f.y_axis) + r.z_axis.cross(f.z_axis);
        let d = (r.x_axis.dot(f.x_axis) + r.y_axis.dot(f.y_axis) + r.z_axis.dot(f.z_axis)).abs();
        let omega = omega / (d + 1e-9);
        let angle = omega.length();
        if angle.is_nan() || angle <= 1e-9 || !angle.is_finite() {
            break;
        }
        *q = (Quat::from_axis_angle(omega / angle, angle) * *q).normalize();
    }
    Mat3::from_quat(*q)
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

    /// Append a constraint; `rest` holds the rest positions of its corners (m; only
    /// their differences are kept).
    pub fn push(&mut self, tet: [u32; 4], rest: [Vec3; 4], rest_6v: f32, alpha: f32, beta: f32) {
        self.tets.push(tet);
        self.rest_shape.push(rest.map(|p| p - rest[0]));
        self.repairing.push(false);
        self.rotations.push(Quat::IDENTITY);
        self.rest_6v.push(rest_6v);
        self.compliances.push(alpha);
        self.dampings.push(beta);
        self.lambdas.push(0.0);
        self.colours.clear();
    }

    /// Sort the tets by colour (see the module docs of [`crate::constraints`]); `n`
    /// is the number of nodes. Idempotent for an already coloured set.
    pub fn colour(&mut self, n: usize) {
        if self.colours.last().map(|&c| c as usize) == Some(self.len()) {
            return;
        }
        let c = viscera_simd::Colouring::greedy(n, self.len(), |e| &self.tets[e][..], MAX_COLOURS);
        let perm = |v: &[f32]| c.order.iter().map(|&k| v[k as usize]).collect::<Vec<_>>();
        self.rest_6v = perm(&self.rest_6v);
        self.compliances = perm(&self.compliances);
        self.dampings = perm(&self.dampings);
        self.lambdas = perm(&self.lambdas);
        self.tets = c.order.iter().map(|&k| self.tets[k as usize]).collect();
        self.rest_shape = c
            .order
            .iter()
            .map(|&k| self.rest_shape[k as usize])
            .collect();
        self.repairing = c
            .order
            .iter()
            .map(|&k| self.repairing[k as usize])
            .collect();
        self.rotations = c
            .order
            .iter()
            .map(|&k| self.rotations[k as usize])
            .collect();
        self.colours = c.colours;
        self.serial_from = c.serial_from;
        for v in &mut self.corner_w {
            v.clear();
        }
        self.jacobi.invalidate();
    }

    /// Copy the nodes' inverse masses `w` into the per-tet corner arrays (after
    /// colouring, and whenever masses change).
    pub fn copy_masses(&mut self, w: &[f32]) {
        for (k, v) in self.corner_w.iter_mut().enumerate() {
            v.clear();
            v.extend(self.tets.iter().map(|t| w[t[k] as usize]));
        }
        self.jacobi.invalidate();
    }

    /// Number of colours (after [`Self::colour`]).
    #[must_use]
    pub fn colour_count(&self) -> usize {
        self.colours.len().saturating_sub(1)
    }

    /// One sweep over all tets: for [`Solver::GaussSeidel`] colour by colour
    /// (an uncoloured set is swept one tet at a time in storage order); for
    /// [`Solver::Jacobi`] one Jacobi pass over every tet; for
    /// [`Solver::Hybrid`] the colours of at least [`super::HYBRID_MIN_COLOUR`]
    /// tets by Gauss–Seidel, then one Jacobi pass over the rest (see
    /// [`viscera_simd::jacobi`]). `w` holds the inverse masses of nodes `0..w.len()`.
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
    ) {
        if self.corner_w[0].len() != self.len() {
            self.copy_masses(w);
        }
        let whole = [0, self.len() as u32];
        let coloured = self.colours.last().map(|&c| c as usize) == Some(self.len());
        let set = viscera_simd::TetSet {
            tets: &self.tets,
            w: [
                &self.corner_w[0],
                &self.corner_w[1],
                &self.corner_w[2],
                &self.corner_w[3],
            ],
            rest_6v: &self.rest_6v,
            alpha: &self.compliances,
            beta: &self.dampings,
            colours: if coloured { &self.colours } else { &whole },
            serial_from: if coloured { self.serial_from } else { 0 },
        };
        let mut st = viscera_simd::ProjectState {
            x: bytemuck::cast_slice_mut(x),
            x_prev: bytemuck::cast_slice(x_prev),
            w,
            imp: bytemuck::cast_slice_mut(imp),
        };
        let k = ctx.constants();
        use super::sweep::{parts, Part};
        use viscera_simd::kernels as kn;
        let (lam, scratch) = (&mut self.lambdas, &mut self.scratch);
        for part in parts(solver, false).into_iter().flatten() {
            match part {
                Part::GaussSeidel { min_colour: min } => with_lanes!(kernels, L => {
                    kn::project_tets::<L>(&mut st, &set, lam, &k, scratch, min)
                }),
                Part::Jacobi => {
                    let jp = &mut self.jacobi;
                    if !jp.is_for(solver) {
                        let (colours, serial_from) = (set.colours, set.serial_from);
                        let ranges = super::sweep::jacobi_ranges(
                            solver,
                            colours,
                            serial_from,
                            self.tets.len(),
                        );
                        jp.plan = viscera_simd::JacobiPlan::tets(w.len(), &self.tets, w, &ranges);
                        jp.made_for = Some(solver);
                    }
                    let (plan, js) = (&jp.plan, &mut jp.scratch);
                    use viscera_simd::jacobi as jc;
                    with_lanes!(kernels, L => jc::jacobi_tets::<L>(&mut st, &set, lam, &k, plan, js))
                }
            }
        }
        self.repair(x, x_prev, w);
    }

    /// The repair pass (see the module docs): one tet at a time in storage order, the
    /// same for every kernel and solver.
    /// `x_prev` holds the positions at the substep's start.
    pub fn repair(&mut self, x: &mut [Vec3], x_prev: &[Vec3], w: &[f32]) {
        if self.repair_suspended {
            return;
        }
        let (mut any, mut all_within, mut all_positive) = (false, true, true);
        for t in 0..self.tets.len() {
            let ids = self.tets[t].map(|i| i as usize);
            let p = ids.map(|i| x[i]);
            let (v6, _) = six_volume_and_gradients(p);
            if !self.repairing[t] {
                if v6 > 0.0 || v6.is_nan() {
                    continue;
                }
                self.repairing[t] = true;
                self.rotations[t] = Quat::IDENTITY;
            }
            let q = self.rest_shape[t];
            let wk = ids.map(|i| w.get(i).copied().unwrap_or(0.0));
            let pinned = wk.iter().any(|&w| w <= 0.0);
            let mu = wk.map(|w| match (pinned, w > 0.0) {
                (true, true) => 0.0,
                (true, false) => 1.0,
                (false, _) => 1.0 / w,
            });
            let total: f32 = mu.iter().sum();
            let (mut c, mut c0) = (Vec3::ZERO, Vec3::ZERO);
            for k in 0..4 {
                c += mu[k] * p[k];
                c0 += mu[k] * q[k];
            }
            c /= total;
            c0 /= total;
            let pm = (p[0] + p[1] + p[2] + p[3]) * 0.25;
            let qm = (q[0] + q[1] + q[2] + q[3]) * 0.25;
            let (mut apq, mut aqq) = (Mat3::ZERO, Mat3::ZERO);
            for k in 0..4 {
                let (dp, dq) = (p[k] - pm, q[k] - qm);
                apq += Mat3::from_cols(dp * dq.x, dp * dq.y, dp * dq.z);
                aqq += Mat3::from_cols(dq * dq.x, dq * dq.y, dq * dq.z);
            }
            let f = apq * aqq.inverse();
            let r = extract_rotation(f, &mut self.rotations[t]);
            let size = q.iter().map(|&qk| (qk - qm).length()).fold(0.0, f32::max);
            let (mut worst, mut moved) = (0.0_f32, 0.0_f32);
            for k in 0..4 {
                let goal = c + r * (q[k] - c0);
                worst = worst.max((goal - p[k]).length());
                if let Some(&xp) = x_prev.get(ids[k]) {
                    moved = moved.max((goal - xp).length());
                }
                if wk[k] > 0.0 && goal.is_finite() {
                    x[ids[k]] = goal;
                }
            }
            any = true;
            let tol = REPAIR_TOLERANCE * size;
            all_within &= v6 > 0.0 && worst <= tol && moved <= REPAIR_REST_FRACTION * tol;
            all_positive &= v6 > 0.0;
        }
        if any && all_positive {
            self.positive_passes += 1;
        } else {
            self.positive_passes = 0;
        }
        if any && (all_within || (all_positive && self.positive_passes > REPAIR_PATIENCE)) {
            self.repairing.fill(false);
            self.positive_passes = 0;
        }
    }

    /// Number of tets under repair.
    #[must_use]
    pub fn repairing_count(&self) -> usize {
        self.repairing.iter().filter(|&&r| r).count()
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
