//! The seed paper's liver comparison against a finite-element reference.
//!
//! The seed paper loaded a liver on its left part with its right part held, let three
//! models settle (their method, plain PBD and a classic mass-spring model) and compared
//! each settled shape with an FEM (Mooney–Rivlin) solution on the same mesh by
//! `Q = Σ_surface nodes |x_model − x_FEM|`. This module builds the same comparison for
//! viscera; `docs/accuracy.md` describes it and records a run.
//!
//! # Set-up
//!
//! - **Mesh.** [`procedural::liver`] centred at the origin with [`Config::nodes`]
//!   nodes (the origin rather than the scenes' `LIVER_CENTER` keeps the `f32`
//!   coordinates small, so a node at rest has a velocity noise well under the settling
//!   threshold). The FEM mesh is [`Mesh::from_viscera`] of the same mesh: the same nodes
//!   and tets.
//! - **Supports.** The mesh's right lobe is on its `−x` side (see
//!   [`procedural::liver`]). The nodes with rest `x < x_min + fixed_fraction · Δx`
//!   (`Δx` the x extent, default 25 %) are fixed in both solvers.
//! - **Load.** The nodes of the left lobe's tip, rest `x > x_max − loaded_fraction · Δx`
//!   (default 20 %), share a total force `F` along `−z` equally. There is no gravity in
//!   either solver. Unless [`Config::force`] gives `F`, it is searched with the FEM so
//!   that the FEM's largest nodal displacement is [`Config::target_displacement`] (15 %)
//!   of the organ's largest dimension, to within 2 %.
//! - **FEM.** [`MooneyRivlin::liver_default`] (the seed's five constants,
//!   `κ = 100 μ0 = 37.78 kPa`), [`Config::fem_load_steps`] load steps, Newton to the
//!   solver's default tolerances. If it does not converge at the load, the neo-Hookean
//!   with the same small-strain moduli (`μ0 = 2 (c10 + c01)`, `κ`) is used instead and
//!   [`FemReport::material`] says so.
//! - **Viscera.** Each variant is built on the same mesh with the same supports and
//!   its builder's lumped masses, zero gravity, the default 60 Hz frame and
//!   [`Config::iterations`] (4) projection sweeps per substep. The substeps are
//!   [`Config::substeps`] (8, those of every embedded scene) or, where the springs
//!   would be past their explicit stability bound ([`Config::max_stability`] of
//!   `Stability::elastic_worst`, the Gershgorin bound with every spring at its linear
//!   slope `k2`), the count that brings them back to it: a stiffness scale `s` costs
//!   about `√s` times the substeps. The load is ramped in over [`Config::ramp_seconds`]
//!   by a smooth step, then held. From then on the frames are grouped in windows of
//!   [`Config::window_frames`] (60, one second); the run has settled when no dynamic
//!   node's window-mean position moved by more than [`Config::speed_threshold`]
//!   (1e-5 m/s) times the window's duration since the previous window, and stops
//!   there or at [`Config::max_frames`]. The settled shape is the last window's mean.
//!   (A criterion on the instantaneous speed is never met by some variants: their
//!   nodes keep a sub-frame jitter, reported as [`VariantReport::jitter`].)
//!   Damping: the node damping `b0` is [`Config::node_damping`] (the liver preset's
//!   0.005 N·s/m) and the spring dashpots are off ([`Config::spring_damping`] 0), in
//!   every variant. In viscera's step the static equilibrium depends on neither
//!   (docs/model.md, section 5); the dashpots' implicit solve would only cost time.
//!
//! # Variants
//!
//! | name | what | preset (unfitted) | fitted: the preset's… |
//! |---|---|---|---|
//! | `method` | springs (`k1`, `k2`) + strain limits + tet volumes | [`Material::liver`] untouched | `k1`, `k2` times `s`, tet volumes at the FEM's `κ` |
//! | `pbd` | no springs; every edge a compliant XPBD distance constraint (a strain limit with both bands 0) + tet volumes | edge compliance `1/k2` of the liver preset (0.05 m/N), its tet volumes (100 kPa) | edge compliance over `s`, tet volumes at the FEM's `κ` |
//! | `msd` | springs only: no strain limit, no volume | [`Material::liver`] less the constraints | `k1`, `k2` times `s` |
//!
//! Each variant's one stiffness scale `s` is fitted to the FEM by minimising `Q` over
//! `ln s`. Two runs first aim its largest displacement at the FEM's: one at the first
//! guess [`Variant::first_guess`] (from the preset's largest displacement, taking it
//! to go as `s^(−1/p)`), one at the same power law's correction from there; the
//! secant through the two (in `ln s`, `ln u`) gives a centre `x`, and a
//! golden-section search minimises `Q` over `ln s ∈ [x − ln 2, x + ln 2]`
//! ([`Config::fit_evaluations`] runs). Of all the runs, the settled one with the least
//! `Q` is kept. Each run settles from rest.
//!
//! # Measures
//!
//! Over the surface nodes (the corners of [`TetMesh::boundary_triangles`]): `Q` in
//! metres and in units of the mesh's mean edge length, and the mean and largest
//! distance to the FEM position over the organ's largest dimension. `rest_q_m` is `Q`
//! of the undeformed mesh: what a model that did nothing would score.

use std::time::Instant;

use glam::Vec3;
use serde_json::{json, Value};
use viscera::geometry::{procedural, TetMesh};
use viscera::{
    BodyMaterial, Material, NodeId, NodeKind, SceneBuilder, SolverSettings, StrainLimit, World,
};
use viscera_fem::{FemError, Mesh, MooneyRivlin, Problem, Solution, SolverOptions};

/// Half-width of the fit's golden-section interval in `ln s` (`ln 2`).
pub const FIT_STEP: f64 = std::f64::consts::LN_2;

/// The seed paper's `Q` ratio of its method over PBD (2.57 / 4.75).
pub const SEED_METHOD_OVER_PBD: f64 = 0.54;
/// The seed paper's `Q` ratio of its method over the mass-spring model (2.57 / 6.20).
pub const SEED_METHOD_OVER_MSD: f64 = 0.41;

/// Settings of the comparison (see the [module docs](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// Requested node count of the procedural liver (it lands within a few per cent).
    pub nodes: usize,
    /// Total load (N); `None` searches it with the FEM (see `target_displacement`).
    pub force: Option<f64>,
    /// FEM largest displacement the force search aims at, as a fraction of the organ's
    /// largest dimension.
    pub target_displacement: f64,
    /// Fixed nodes: rest `x < x_min + fixed_fraction · Δx`.
    pub fixed_fraction: f32,
    /// Loaded nodes: rest `x > x_max − loaded_fraction · Δx`.
    pub loaded_fraction: f32,
    /// Load steps of every FEM solve.
    pub fem_load_steps: u32,
    /// Whether to fit each variant's stiffness scale (otherwise only the presets run).
    pub fit: bool,
    /// Golden-section evaluations per fitted variant, after the two that aim the
    /// largest displacement.
    pub fit_evaluations: usize,
    /// Frame cap of one settling run.
    pub max_frames: usize,
    /// Settled: the drift speed between two consecutive windows is below this (m/s).
    pub speed_threshold: f32,
    /// Frames per window (after the ramp); the settled positions are the last
    /// window's mean.
    pub window_frames: usize,
    /// Time over which the load is ramped in (s).
    pub ramp_seconds: f64,
    /// Node damping `b0` (N·s/m) of every variant (equilibrium does not depend on it).
    pub node_damping: f32,
    /// Spring dashpot `b1` (N·s/m) of the variants with springs (equilibrium does not
    /// depend on it).
    pub spring_damping: f32,
    /// Substeps per 60 Hz frame, at least; more where the springs would be past
    /// `max_stability`.
    pub substeps: u32,
    /// Largest explicit-spring stability ratio allowed (`Stability::elastic_worst`, the
    /// Gershgorin bound with every spring at its linear slope); a variant past it gets
    /// the substep count that brings it to this. 0 keeps `substeps` whatever the ratio.
    pub max_stability: f32,
    /// Projection sweeps per substep.
    pub iterations: u32,
    /// Print one line per settling run to standard error.
    pub verbose: bool,
    /// How the springs enter the step (the equilibrium is the same in both modes;
    /// `Constraint` stays stable at stiff springs without extra substeps).
    pub spring_mode: viscera::SpringMode,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            nodes: 650,
            force: None,
            target_displacement: 0.15,
            fixed_fraction: 0.25,
            loaded_fraction: 0.20,
            fem_load_steps: 10,
            fit: true,
            fit_evaluations: 3,
            max_frames: 900,
            speed_threshold: 1e-5,
            window_frames: 60,
            ramp_seconds: 0.5,
            node_damping: 0.005,
            spring_damping: 0.0,
            substeps: 8,
            max_stability: 1.0,
            iterations: 4,
            verbose: false,
            spring_mode: viscera::SpringMode::Explicit,
        }
    }
}

/// The FEM reference solve that was used.
#[derive(Clone, Debug, PartialEq)]
pub struct FemReport {
    /// `"mooney-rivlin (seed liver)"` or the neo-Hookean fallback's description.
    pub material: String,
    /// Why the fallback was needed, if it was.
    pub fallback_reason: Option<String>,
    /// Largest nodal displacement (m).
    pub max_displacement_m: f64,
    /// The same over the organ's largest dimension.
    pub max_displacement_rel: f64,
    /// Load steps of the solve.
    pub load_steps: u32,
    /// Newton iterations of the solve, all load steps.
    pub iterations: u32,
    /// Relative residual of the returned state.
    pub relative_residual: f64,
    /// FEM solves made by the force search (the final one included).
    pub solves: usize,
    /// Wall time of all FEM solves (s).
    pub seconds: f64,
}

/// One viscera variant, settled.
#[derive(Clone, Debug, PartialEq)]
pub struct VariantReport {
    /// `method`, `pbd` or `msd`.
    pub name: String,
    /// Whether this is the fitted run (otherwise the preset).
    pub fitted: bool,
    /// Stiffness scale `s` relative to the variant's base (1 for a preset).
    pub fitted_scale: f64,
    /// `Σ_surface |x − x_FEM|` (m).
    pub q_m: f64,
    /// `q_m` over the mean edge length.
    pub q_edges: f64,
    /// Mean surface-node distance to the FEM over the largest dimension.
    pub mean_rel: f64,
    /// Largest surface-node distance to the FEM over the largest dimension.
    pub max_rel: f64,
    /// Largest nodal displacement from rest (m).
    pub max_displacement_m: f64,
    /// Frames of the reported run.
    pub frames: usize,
    /// Whether it met the settling criterion (otherwise it hit the frame cap).
    pub settled: bool,
    /// Drift speed of the last window (m/s): the largest distance a dynamic node's
    /// window-mean position moved from the previous window's, over the window's
    /// duration. What the settling criterion tests.
    pub drift: f64,
    /// Jitter of the last window (m): the largest diagonal of the box a dynamic node's
    /// frame-end positions spanned within it.
    pub jitter: f64,
    /// Largest instantaneous dynamic-node speed at the end (m/s); above `frame_speed`
    /// where light nodes jitter within a frame.
    pub final_speed: f32,
    /// Substeps per frame it ran with.
    pub substeps: u32,
    /// Whether every position is finite.
    pub finite: bool,
    /// Explicit-spring stability ratio with every spring at its linear slope (see
    /// `viscera::world::Stability::elastic_worst`; 0 without springs).
    pub stability_worst: f32,
    /// Settling runs made (1 for a preset).
    pub evaluations: usize,
    /// Wall time of all its runs (s).
    pub seconds: f64,
}

/// `Q` ratios of the method over the other two.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ratios {
    /// `Q_method / Q_pbd`.
    pub method_over_pbd: f64,
    /// `Q_method / Q_msd`.
    pub method_over_msd: f64,
}

/// Everything the comparison measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The configuration it ran with.
    pub config: Config,
    /// Nodes of the mesh.
    pub nodes: usize,
    /// Tets of the mesh.
    pub tets: usize,
    /// Unique edges (springs or distance constraints per variant).
    pub edges: usize,
    /// Surface nodes (those `Q` sums over).
    pub surface_nodes: usize,
    /// Fixed nodes.
    pub fixed_nodes: usize,
    /// Loaded nodes.
    pub loaded_nodes: usize,
    /// Mean rest edge length (m).
    pub mean_edge_m: f64,
    /// Largest bounding-box extent of the organ (m).
    pub largest_dimension_m: f64,
    /// Bounding box extents x, y, z (m).
    pub extent_m: [f64; 3],
    /// `x_min + fixed_fraction · Δx` (m): nodes below it are fixed.
    pub fixed_below_x: f64,
    /// `x_max − loaded_fraction · Δx` (m): nodes above it are loaded.
    pub loaded_above_x: f64,
    /// Total load (N) along `−z`.
    pub force_n: f64,
    /// The FEM solve.
    pub fem: FemReport,
    /// The variants: the presets, then (with fitting) the fitted ones.
    pub variants: Vec<VariantReport>,
    /// Ratios of the fitted runs (of the presets without fitting).
    pub ratios: Ratios,
    /// Ratios of the presets.
    pub preset_ratios: Ratios,
    /// `Q` of the undeformed mesh against the FEM (m).
    pub rest_q_m: f64,
    /// `rest_q_m` over the mean edge length.
    pub rest_q_edges: f64,
    /// Wall time of the whole comparison (s).
    pub seconds: f64,
}

/// The three viscera variants.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// Springs + strain limits + tet volumes.
    Method,
    /// Distance constraints + tet volumes, no springs.
    Pbd,
    /// Springs only.
    Msd,
}

impl Variant {
    /// All three, in report order.
    pub const ALL: [Self; 3] = [Self::Method, Self::Pbd, Self::Msd];

    /// Short name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Method => "method",
            Self::Pbd => "pbd",
            Self::Msd => "msd",
        }
    }

    /// The untouched preset (see the [module docs](self)).
    #[must_use]
    pub fn preset(self) -> Material {
        let liver = Material::liver();
        match self {
            Self::Method => liver,
            Self::Pbd => Material {
                springs: false,
                strain_limit: Some(StrainLimit {
                    max_stretch: 0.0,
                    max_compression: 0.0,
                    compliance: 1.0 / liver.k2,
                }),
                ..liver
            },
            Self::Msd => Material {
                strain_limit: None,
                volume_compliance: None,
                ..liver
            },
        }
    }

    /// The exponent `p` of the fit's first guess: the largest displacement is taken to
    /// go as `s^(−1/p)`, `p = 3` for the springs' cubic law and `p = 1` for the linear
    /// distance constraints.
    #[must_use]
    pub fn exponent(self) -> f64 {
        match self {
            Self::Pbd => 1.0,
            Self::Method | Self::Msd => 3.0,
        }
    }

    /// Where the fit starts (`ln s`): the scale that would bring the preset's largest
    /// displacement `u_preset` to the FEM's `u_fem` if the displacement went as
    /// `s^(−1/p)` ([`Variant::exponent`]); 0 where the preset gave nothing finite.
    #[must_use]
    pub fn first_guess(self, u_preset: f64, u_fem: f64) -> f64 {
        let x = self.exponent() * (u_preset / u_fem).ln();
        if x.is_finite() {
            x.clamp(-7.0, 9.0)
        } else {
            0.0
        }
    }

    /// The fitted material at stiffness scale `scale`, with tet volumes (where the
    /// variant has them) at bulk modulus `kappa` (Pa).
    #[must_use]
    pub fn scaled(self, scale: f64, kappa: f64) -> Material {
        let p = self.preset();
        let s = scale as f32;
        let volume = Some((1.0 / kappa) as f32);
        match self {
            Self::Method => Material {
                k1: p.k1 * s,
                k2: p.k2 * s,
                volume_compliance: volume,
                ..p
            },
            Self::Pbd => Material {
                strain_limit: p.strain_limit.map(|l| StrainLimit {
                    compliance: l.compliance / s,
                    ..l
                }),
                volume_compliance: volume,
                ..p
            },
            Self::Msd => Material {
                k1: p.k1 * s,
                k2: p.k2 * s,
                ..p
            },
        }
    }
}

/// The mesh, its node sets and the measures' scales (public for the bench crate: the
/// sweep's liver scene, `viscera_bench::sweep`, and the calibration,
/// [`crate::calibrate`], are built on it).
pub struct Setup {
    /// The procedural liver centred at the origin.
    pub mesh: TetMesh,
    /// The fixed nodes (the right part), ascending.
    pub fixed: Vec<u32>,
    /// The loaded nodes (the left lobe's tip), ascending.
    pub loaded: Vec<u32>,
    /// The surface nodes the measures run over, ascending.
    pub surface: Vec<u32>,
    edges: usize,
    pub(crate) mean_edge: f64,
    /// The organ's largest dimension (m).
    pub largest: f64,
    extent: [f64; 3],
    fixed_below: f32,
    loaded_above: f32,
}

impl Setup {
    /// The set-up of `cfg` (its mesh, supports and load region).
    ///
    /// # Errors
    /// If the fractions are outside `[0, 1)`, the regions overlap or hold too few nodes.
    pub fn new(cfg: &Config) -> Result<Self, String> {
        if !(0.0..1.0).contains(&cfg.fixed_fraction) || !(0.0..1.0).contains(&cfg.loaded_fraction) {
            return Err("fixed_fraction and loaded_fraction must be in [0, 1)".into());
        }
        let mesh = procedural::liver(Vec3::ZERO, cfg.nodes);
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for p in &mesh.positions {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let size = hi - lo;
        let fixed_below = lo.x + cfg.fixed_fraction * size.x;
        let loaded_above = hi.x - cfg.loaded_fraction * size.x;
        let select = |pred: &dyn Fn(Vec3) -> bool| -> Vec<u32> {
            (0..mesh.positions.len() as u32)
                .filter(|&i| pred(mesh.positions[i as usize]))
                .collect()
        };
        let fixed = select(&|p| p.x < fixed_below);
        let loaded = select(&|p| p.x > loaded_above);
        if fixed.len() < 3 || loaded.is_empty() {
            return Err(format!(
                "{} fixed and {} loaded nodes: too few",
                fixed.len(),
                loaded.len()
            ));
        }
        if loaded.iter().any(|i| fixed.binary_search(i).is_ok()) {
            return Err("the fixed and loaded regions overlap".into());
        }
        let mut surface: Vec<u32> = mesh.boundary_triangles().into_iter().flatten().collect();
        surface.sort_unstable();
        surface.dedup();
        let mut edges: Vec<[u32; 2]> = Vec::with_capacity(mesh.tets.len() * 6);
        for t in &mesh.tets {
            for a in 0..4 {
                for b in a + 1..4 {
                    edges.push([t[a].min(t[b]), t[a].max(t[b])]);
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        let mean_edge = edges
            .iter()
            .map(|&[i, j]| {
                f64::from((mesh.positions[j as usize] - mesh.positions[i as usize]).length())
            })
            .sum::<f64>()
            / edges.len() as f64;
        let extent = [f64::from(size.x), f64::from(size.y), f64::from(size.z)];
        Ok(Self {
            fixed,
            loaded,
            surface,
            edges: edges.len(),
            mean_edge,
            largest: extent.iter().copied().fold(0.0, f64::max),
            extent,
            fixed_below,
            loaded_above,
            mesh,
        })
    }

    /// `(Q, mean distance, largest distance)` over the surface nodes (m).
    pub fn measure(&self, positions: &[[f64; 3]], reference: &[[f64; 3]]) -> (f64, f64, f64) {
        let mut q = 0.0;
        let mut max = 0.0_f64;
        for &i in &self.surface {
            let (a, b) = (positions[i as usize], reference[i as usize]);
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            q += d;
            max = max.max(d);
        }
        (q, q / self.surface.len() as f64, max)
    }

    pub(crate) fn rest(&self) -> Vec<[f64; 3]> {
        widen(&self.mesh.positions)
    }
}

pub(crate) fn widen(p: &[Vec3]) -> Vec<[f64; 3]> {
    p.iter()
        .map(|p| [f64::from(p.x), f64::from(p.y), f64::from(p.z)])
        .collect()
}

pub(crate) fn max_norm(u: &[[f64; 3]]) -> f64 {
    u.iter()
        .map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
        .fold(0.0, f64::max)
}

/// The comparison's load direction, `−z`.
pub(crate) const DOWN: [f64; 3] = [0.0, 0.0, -1.0];

/// One FEM solve at total force `force` (N) along the unit vector `dir`.
fn fem_solve(
    setup: &Setup,
    material: viscera_fem::Material,
    force: f64,
    steps: u32,
    dir: [f64; 3],
) -> Result<Solution, FemError> {
    let mut problem = Problem::new(Mesh::from_viscera(&setup.mesh), material);
    problem.fix_nodes(setup.fixed.iter().copied());
    let per = force / setup.loaded.len() as f64;
    for &n in &setup.loaded {
        problem.add_nodal_force(n, dir.map(|d| d * per));
    }
    problem.solve(&SolverOptions::with_load_steps(steps))
}

/// The largest displacement (m) of one FEM solve of `material` at total force `force`
/// (N) along `−z`, in `steps` load steps.
pub(crate) fn fem_max_displacement(
    setup: &Setup,
    material: viscera_fem::Material,
    force: f64,
    steps: u32,
) -> Result<f64, String> {
    let sol = fem_solve(setup, material, force, steps, DOWN).map_err(|e| e.to_string())?;
    Ok(max_norm(&sol.displacements))
}

/// The FEM reference: the force (searched or given) and the solution.
///
/// # Errors
/// If the FEM does not converge with either material, or the force search fails.
pub fn fem_reference(
    setup: &Setup,
    cfg: &Config,
) -> Result<(f64, Vec<[f64; 3]>, FemReport), String> {
    fem_reference_along(setup, cfg, DOWN)
}

/// [`fem_reference`] with the load along the unit vector `dir` instead of `−z`.
pub(crate) fn fem_reference_along(
    setup: &Setup,
    cfg: &Config,
    dir: [f64; 3],
) -> Result<(f64, Vec<[f64; 3]>, FemReport), String> {
    let start = Instant::now();
    let mr = MooneyRivlin::liver_default();
    let mu0 = mr.initial_shear_modulus();
    let kappa = mr.bulk_modulus();
    let mut solves = 0;
    let mut attempt = |material: viscera_fem::Material| -> Result<(f64, Solution), FemError> {
        if let Some(force) = cfg.force {
            let sol = fem_solve(setup, material, force, cfg.fem_load_steps, dir)?;
            solves += 1;
            return Ok((force, sol));
        }
        // Search: u_max(F) is close to a power law, so iterate the secant in log-log
        // coordinates from a first guess (then its linear extrapolation).
        let target = cfg.target_displacement * setup.largest;
        let mut f = 0.05;
        let mut tried: Vec<(f64, f64)> = Vec::new();
        for _ in 0..8 {
            let sol = fem_solve(setup, material, f, cfg.fem_load_steps, dir)?;
            solves += 1;
            let u = max_norm(&sol.displacements);
            if (u / target - 1.0).abs() < 0.02 {
                return Ok((f, sol));
            }
            tried.push((f.ln(), u.ln()));
            let slope = match tried.as_slice() {
                [.., (f0, u0), (f1, u1)] if (f1 - f0).abs() > 1e-12 => {
                    ((u1 - u0) / (f1 - f0)).clamp(0.3, 3.0)
                }
                _ => 1.0,
            };
            f = (f.ln() + (target.ln() - u.ln()) / slope).exp();
        }
        Err(FemError::InvalidOption {
            option: "force search",
            value: f,
            requirement: "reaches the target displacement within 8 solves",
        })
    };
    let (material_name, fallback_reason, (force, sol)) = match attempt(mr.into()) {
        Ok(r) => (
            "mooney-rivlin (seed liver, kappa = 100 mu0)".to_string(),
            None,
            r,
        ),
        Err(e) => {
            // Neo-Hookean with the same small-strain moduli.
            let e_mod = 9.0 * kappa * mu0 / (3.0 * kappa + mu0);
            let nu = (3.0 * kappa - 2.0 * mu0) / (2.0 * (3.0 * kappa + mu0));
            let nh = viscera_fem::Material::neo_hookean(e_mod, nu).map_err(|e| e.to_string())?;
            let r = attempt(nh).map_err(|e2| {
                format!("FEM failed: Mooney-Rivlin: {e}; neo-Hookean fallback: {e2}")
            })?;
            (
                format!("neo-hookean (mu = {mu0:.1} Pa, kappa = {kappa:.0} Pa)"),
                Some(e.to_string()),
                r,
            )
        }
    };
    let u_max = max_norm(&sol.displacements);
    let report = FemReport {
        material: material_name,
        fallback_reason,
        max_displacement_m: u_max,
        max_displacement_rel: u_max / setup.largest,
        load_steps: sol.load_steps.len() as u32,
        iterations: sol.load_steps.iter().map(|s| s.iterations).sum(),
        relative_residual: sol.relative_residual,
        solves,
        seconds: start.elapsed().as_secs_f64(),
    };
    let deformed = sol.deformed_positions(&Mesh::from_viscera(&setup.mesh));
    Ok((force, deformed, report))
}

/// One settling run.
pub(crate) struct Run {
    pub(crate) positions: Vec<[f64; 3]>,
    pub(crate) frames: usize,
    pub(crate) settled: bool,
    /// Drift speed of the last window (m/s).
    drift: f64,
    /// Jitter of the last window (m).
    jitter: f64,
    /// Largest instantaneous node speed at the end (m/s).
    final_speed: f32,
    pub(crate) finite: bool,
    pub(crate) substeps: u32,
    stability_worst: f32,
}

/// The smooth ramp `3u² − 2u³` of `u` clamped to `[0, 1]`, the load's rise.
pub fn smooth_step(u: f64) -> f32 {
    let u = u.clamp(0.0, 1.0) as f32;
    u * u * (3.0 - 2.0 * u)
}

/// Builds `material` on the setup's mesh and settles it under the load.
pub(crate) fn settle(
    setup: &Setup,
    cfg: &Config,
    material: &Material,
    force: f64,
) -> Result<Run, String> {
    settle_along(setup, cfg, material, force, DOWN)
}

/// [`settle`] with the load along the unit vector `dir` instead of `−z`.
pub(crate) fn settle_along(
    setup: &Setup,
    cfg: &Config,
    material: &Material,
    force: f64,
    dir: [f64; 3],
) -> Result<Run, String> {
    let material = Material {
        b0: cfg.node_damping,
        b1: cfg.spring_damping,
        ..*material
    };
    settle_body(setup, cfg, BodyMaterial::Springs(material), force, dir)
}

/// [`settle_along`] of a body material as given (a [`Material`]'s damping is not
/// replaced by the config's here).
pub(crate) fn settle_body(
    setup: &Setup,
    cfg: &Config,
    material: BodyMaterial,
    force: f64,
    dir: [f64; 3],
) -> Result<Run, String> {
    let mut scene = SceneBuilder::new();
    let body = scene.solid("liver", &setup.mesh, material);
    scene.pin(body, &setup.fixed);
    let mut settings = SolverSettings {
        frame_dt: 1.0 / 60.0,
        substeps: cfg.substeps,
        iterations: cfg.iterations,
        gravity: Vec3::ZERO,
        spring_mode: cfg.spring_mode,
        ..SolverSettings::default()
    };
    scene.settings(settings);
    let (mut world, _) = scene.build().map_err(|e| e.to_string())?;
    // More substeps where the springs would be past their explicit stability bound
    // (the ratio falls as the square of the substep count).
    let ratio = world.stability().elastic_worst;
    if cfg.max_stability > 0.0 && ratio > cfg.max_stability {
        let factor = (ratio / cfg.max_stability).sqrt();
        settings.substeps = (cfg.substeps as f32 * factor).ceil() as u32;
        world.set_settings(settings).map_err(|e| e.to_string())?;
    }
    let stability_worst = world.stability().elastic_worst;
    let per = {
        let f = force / setup.loaded.len() as f64;
        Vec3::new(
            (dir[0] * f) as f32,
            (dir[1] * f) as f32,
            (dir[2] * f) as f32,
        )
    };
    let dynamic: Vec<usize> = (0..world.nodes().len())
        .filter(|&i| world.nodes().kinds[i] == NodeKind::Dynamic)
        .collect();
    let frame_dt = f64::from(settings.frame_dt);
    let window = cfg.window_frames.max(1);
    let n = world.nodes().len();
    let mut sum = vec![[0.0_f64; 3]; n];
    let mut lo = vec![[f64::INFINITY; 3]; n];
    let mut hi = vec![[f64::NEG_INFINITY; 3]; n];
    let mut in_window = 0;
    let mut mean: Option<Vec<[f64; 3]>> = None;
    let mut applied = -1.0;
    let mut frames = 0;
    let mut drift = f64::INFINITY;
    let mut jitter = f64::INFINITY;
    let mut settled = false;
    let mut finite = true;
    while frames < cfg.max_frames {
        let t = world.time() + frame_dt;
        let s = if cfg.ramp_seconds > 0.0 {
            smooth_step(t / cfg.ramp_seconds)
        } else {
            1.0
        };
        if s != applied {
            applied = s;
            for &n in &setup.loaded {
                world
                    .set_external_force(NodeId(n), per * s)
                    .map_err(|e| e.to_string())?;
            }
        }
        world.step();
        frames += 1;
        if !world.positions().iter().all(|p| p.is_finite()) {
            finite = false;
            break;
        }
        if s < 1.0 {
            continue;
        }
        // Windows of `window` frames once the load is complete: the window's mean
        // positions, and how far each node strayed from them.
        for (i, p) in world.positions().iter().enumerate() {
            for (a, v) in [p.x, p.y, p.z].into_iter().enumerate() {
                let v = f64::from(v);
                sum[i][a] += v;
                lo[i][a] = lo[i][a].min(v);
                hi[i][a] = hi[i][a].max(v);
            }
        }
        in_window += 1;
        if in_window < window {
            continue;
        }
        let m: Vec<[f64; 3]> = sum.iter().map(|s| s.map(|v| v / window as f64)).collect();
        jitter = dynamic
            .iter()
            .map(|&i| {
                let d = [0, 1, 2].map(|a| hi[i][a] - lo[i][a]);
                (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
            })
            .fold(0.0, f64::max);
        if let Some(prev) = &mean {
            drift = dynamic
                .iter()
                .map(|&i| {
                    let d = [0, 1, 2].map(|a| m[i][a] - prev[i][a]);
                    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
                })
                .fold(0.0, f64::max)
                / (window as f64 * frame_dt);
        }
        mean = Some(m);
        sum.iter_mut().for_each(|v| *v = [0.0; 3]);
        lo.iter_mut().for_each(|v| *v = [f64::INFINITY; 3]);
        hi.iter_mut().for_each(|v| *v = [f64::NEG_INFINITY; 3]);
        in_window = 0;
        if drift < f64::from(cfg.speed_threshold) {
            settled = true;
            break;
        }
    }
    let positions = match mean {
        Some(m) if finite => m,
        _ => widen(world.positions()),
    };
    Ok(Run {
        positions,
        frames,
        settled,
        drift,
        jitter,
        final_speed: max_speed(&world, &dynamic),
        finite,
        substeps: settings.substeps,
        stability_worst,
    })
}

fn max_speed(world: &World, dynamic: &[usize]) -> f32 {
    let v = &world.nodes().velocities;
    dynamic.iter().map(|&i| v[i].length()).fold(
        0.0,
        |m: f32, s| if s.is_nan() { f32::NAN } else { m.max(s) },
    )
}

/// A settled run measured against the reference.
pub(crate) struct Eval {
    pub(crate) run: Run,
    /// Largest nodal displacement from rest (m).
    pub(crate) umax: f64,
    pub(crate) q: f64,
    pub(crate) mean: f64,
    pub(crate) max: f64,
}

pub(crate) fn evaluate(
    setup: &Setup,
    cfg: &Config,
    material: &Material,
    force: f64,
    reference: &[[f64; 3]],
    label: &str,
) -> Result<Eval, String> {
    let t = Instant::now();
    let run = settle(setup, cfg, material, force)?;
    let (q, mean, max) = if run.finite {
        setup.measure(&run.positions, reference)
    } else {
        (f64::INFINITY, f64::INFINITY, f64::INFINITY)
    };
    let rest = setup.rest();
    let u: Vec<[f64; 3]> = run
        .positions
        .iter()
        .zip(&rest)
        .map(|(p, r)| [p[0] - r[0], p[1] - r[1], p[2] - r[2]])
        .collect();
    let umax = if run.finite {
        max_norm(&u)
    } else {
        f64::INFINITY
    };
    if cfg.verbose {
        eprintln!(
            "  {label}: Q {q:.4} m, umax {:.2} mm, {} frames x {} substeps, settled {}, drift {:.1e} m/s, jitter {:.1e} m, {:.2} s",
            1e3 * umax,
            run.frames,
            run.substeps,
            run.settled,
            run.drift,
            run.jitter,
            t.elapsed().as_secs_f64()
        );
    }
    Ok(Eval {
        run,
        umax,
        q,
        mean,
        max,
    })
}

/// Fits `x = ln s` (see the [module docs](self)): `eval(x)` settles the variant at
/// scale `s = exp(x)`. Two evaluations aim the largest displacement at `u_target`:
/// at `x0`, then at the correction of the power law `u ∝ s^(−1/p)` from there; the
/// secant through the two in `(ln s, ln u)` gives the centre `x_c` (within ±2 of
/// the second point), and `golden` golden-section evaluations minimise `Q` on
/// `[x_c − FIT_STEP, x_c + FIT_STEP]`. Returns the point kept (the least `Q` among
/// the settled runs, or among all if none settled), its evaluation and the number of
/// evaluations.
fn fit(
    mut eval: impl FnMut(f64) -> Result<Eval, String>,
    x0: f64,
    p: f64,
    u_target: f64,
    golden: usize,
) -> Result<(f64, Eval, usize), String> {
    let mut tried: Vec<(f64, Eval)> = Vec::new();
    let mut g = |x: f64, tried: &mut Vec<(f64, Eval)>| -> Result<f64, String> {
        let e = eval(x)?;
        let q = e.q;
        tried.push((x, e));
        Ok(q)
    };
    // Aim the largest displacement.
    g(x0, &mut tried)?;
    let u0 = tried[0].1.umax;
    let mut x1 = x0 + p * (u0 / u_target).ln();
    if !x1.is_finite() {
        x1 = x0;
    }
    let x1 = x1.clamp(x0 - 3.0, x0 + 3.0);
    g(x1, &mut tried)?;
    let u1 = tried[1].1.umax;
    let slope = (u1.ln() - u0.ln()) / (x1 - x0);
    let mut centre = if slope.is_finite() && slope < -0.05 {
        x1 + (u_target.ln() - u1.ln()) / slope
    } else {
        x1
    };
    if !centre.is_finite() {
        centre = x1;
    }
    let centre = centre.clamp(x1 - 2.0, x1 + 2.0);
    // Golden section on Q.
    let r = 0.618_033_988_749_894_9;
    let (mut a, mut c) = (centre - FIT_STEP, centre + FIT_STEP);
    if golden >= 1 {
        let mut xl = c - r * (c - a);
        let mut fl = g(xl, &mut tried)?;
        if golden >= 2 {
            let mut xr = a + r * (c - a);
            let mut fr = g(xr, &mut tried)?;
            for _ in 2..golden {
                if fl < fr {
                    (c, xr, fr) = (xr, xl, fl);
                    xl = c - r * (c - a);
                    fl = g(xl, &mut tried)?;
                } else {
                    (a, xl, fl) = (xl, xr, fr);
                    xr = a + r * (c - a);
                    fr = g(xr, &mut tried)?;
                }
            }
        }
    }
    let n = tried.len();
    let any_settled = tried.iter().any(|(_, e)| e.run.settled);
    let (x, e) = tried
        .into_iter()
        .filter(|(_, e)| e.run.settled || !any_settled)
        .min_by(|a, b| a.1.q.total_cmp(&b.1.q))
        .ok_or("no evaluation")?;
    Ok((x, e, n))
}

fn variant_report(
    setup: &Setup,
    variant: Variant,
    fitted: bool,
    scale: f64,
    e: &Eval,
    evaluations: usize,
    seconds: f64,
) -> VariantReport {
    VariantReport {
        name: variant.name().to_string(),
        fitted,
        fitted_scale: scale,
        q_m: e.q,
        q_edges: e.q / setup.mean_edge,
        mean_rel: e.mean / setup.largest,
        max_rel: e.max / setup.largest,
        max_displacement_m: e.umax,
        frames: e.run.frames,
        settled: e.run.settled,
        drift: e.run.drift,
        jitter: e.run.jitter,
        final_speed: e.run.final_speed,
        substeps: e.run.substeps,
        finite: e.run.finite,
        stability_worst: e.run.stability_worst,
        evaluations,
        seconds,
    }
}

fn ratios(v: &[VariantReport], fitted: bool) -> Ratios {
    let q = |name: &str| {
        v.iter()
            .find(|r| r.name == name && r.fitted == fitted)
            .map_or(f64::NAN, |r| r.q_m)
    };
    Ratios {
        method_over_pbd: q("method") / q("pbd"),
        method_over_msd: q("method") / q("msd"),
    }
}

/// Runs the comparison (see the [module docs](self)).
///
/// # Errors
/// A description of what failed: the configuration, the FEM (both materials), or a
/// viscera scene that did not build.
pub fn run(cfg: &Config) -> Result<Report, String> {
    let start = Instant::now();
    if cfg.substeps == 0 || cfg.iterations == 0 || cfg.max_frames == 0 {
        return Err("substeps, iterations and max_frames must be >= 1".into());
    }
    if cfg.force.is_some_and(|f| !(f.is_finite() && f > 0.0)) {
        return Err("the force must be finite and > 0".into());
    }
    if !(cfg.target_displacement.is_finite() && cfg.target_displacement > 0.0) {
        return Err("the target displacement must be finite and > 0".into());
    }
    let setup = Setup::new(cfg)?;
    let (force, reference, fem) = fem_reference(&setup, cfg)?;
    let kappa = MooneyRivlin::liver_default().bulk_modulus();
    let (rest_q, _, _) = setup.measure(&setup.rest(), &reference);
    let mut variants = Vec::new();
    for v in Variant::ALL {
        let t = Instant::now();
        let label = format!("{} preset", v.name());
        let e = evaluate(&setup, cfg, &v.preset(), force, &reference, &label)?;
        variants.push(variant_report(
            &setup,
            v,
            false,
            1.0,
            &e,
            1,
            t.elapsed().as_secs_f64(),
        ));
    }
    if cfg.fit {
        for (k, v) in Variant::ALL.into_iter().enumerate() {
            let t = Instant::now();
            let x0 = v.first_guess(variants[k].max_displacement_m, fem.max_displacement_m);
            let (x, e, n) = fit(
                |x| {
                    let label = format!("{} s = {:.4}", v.name(), x.exp());
                    let m = v.scaled(x.exp(), kappa);
                    evaluate(&setup, cfg, &m, force, &reference, &label)
                },
                x0,
                v.exponent(),
                fem.max_displacement_m,
                cfg.fit_evaluations,
            )?;
            variants.push(variant_report(
                &setup,
                v,
                true,
                x.exp(),
                &e,
                n,
                t.elapsed().as_secs_f64(),
            ));
        }
    }
    let preset_ratios = ratios(&variants, false);
    Ok(Report {
        config: cfg.clone(),
        nodes: setup.mesh.positions.len(),
        tets: setup.mesh.tets.len(),
        edges: setup.edges,
        surface_nodes: setup.surface.len(),
        fixed_nodes: setup.fixed.len(),
        loaded_nodes: setup.loaded.len(),
        mean_edge_m: setup.mean_edge,
        largest_dimension_m: setup.largest,
        extent_m: setup.extent,
        fixed_below_x: f64::from(setup.fixed_below),
        loaded_above_x: f64::from(setup.loaded_above),
        force_n: force,
        fem,
        ratios: if cfg.fit {
            ratios(&variants, true)
        } else {
            preset_ratios
        },
        preset_ratios,
        variants,
        rest_q_m: rest_q,
        rest_q_edges: rest_q / setup.mean_edge,
        seconds: start.elapsed().as_secs_f64(),
    })
}

impl Report {
    /// The report as one JSON object (the fields `docs/accuracy.md` lists).
    #[must_use]
    pub fn to_json(&self) -> Value {
        let variants: Vec<Value> = self
            .variants
            .iter()
            .map(|v| {
                json!({
                    "name": v.name,
                    "fitted": v.fitted,
                    "fitted_scale": v.fitted_scale,
                    "q_m": v.q_m,
                    "q_edges": v.q_edges,
                    "mean_rel": v.mean_rel,
                    "max_rel": v.max_rel,
                    "max_displacement_m": v.max_displacement_m,
                    "frames": v.frames,
                    "settled": v.settled,
                    "drift_m_s": v.drift,
                    "jitter_m": v.jitter,
                    "final_speed_m_s": v.final_speed,
                    "substeps": v.substeps,
                    "finite": v.finite,
                    "stability_worst": v.stability_worst,
                    "evaluations": v.evaluations,
                    "seconds": v.seconds,
                })
            })
            .collect();
        json!({
            "nodes": self.nodes,
            "tets": self.tets,
            "edges": self.edges,
            "surface_nodes": self.surface_nodes,
            "fixed_nodes": self.fixed_nodes,
            "loaded_nodes": self.loaded_nodes,
            "mean_edge_m": self.mean_edge_m,
            "largest_dimension_m": self.largest_dimension_m,
            "extent_m": self.extent_m,
            "fixed_below_x_m": self.fixed_below_x,
            "loaded_above_x_m": self.loaded_above_x,
            "force_n": self.force_n,
            "fem": {
                "material": self.fem.material,
                "fallback_reason": self.fem.fallback_reason,
                "max_displacement_m": self.fem.max_displacement_m,
                "max_displacement_rel": self.fem.max_displacement_rel,
                "load_steps": self.fem.load_steps,
                "iterations": self.fem.iterations,
                "relative_residual": self.fem.relative_residual,
                "solves": self.fem.solves,
                "seconds": self.fem.seconds,
            },
            "variants": variants,
            "ratios": {
                "method_over_pbd": self.ratios.method_over_pbd,
                "method_over_msd": self.ratios.method_over_msd,
                "seed_method_over_pbd": SEED_METHOD_OVER_PBD,
                "seed_method_over_msd": SEED_METHOD_OVER_MSD,
                "preset_method_over_pbd": self.preset_ratios.method_over_pbd,
                "preset_method_over_msd": self.preset_ratios.method_over_msd,
            },
            "rest_q_m": self.rest_q_m,
            "rest_q_edges": self.rest_q_edges,
            "settings": {
                "substeps": self.config.substeps,
                "iterations": self.config.iterations,
                "node_damping": self.config.node_damping,
                "speed_threshold_m_s": self.config.speed_threshold,
                "window_frames": self.config.window_frames,
                "max_frames": self.config.max_frames,
                "fit_evaluations": self.config.fit_evaluations,
            },
            "seconds": self.seconds,
        })
    }

    /// A readable table of the report.
    #[must_use]
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "liver: {} nodes, {} tets, {} edges, {} surface nodes; extent {:.3} x {:.3} x {:.3} m, mean edge {:.2} mm",
            self.nodes,
            self.tets,
            self.edges,
            self.surface_nodes,
            self.extent_m[0],
            self.extent_m[1],
            self.extent_m[2],
            1e3 * self.mean_edge_m
        );
        let _ = writeln!(
            s,
            "fixed: {} nodes with x < {:.4} m (right lobe); loaded: {} nodes with x > {:.4} m (left lobe), total {:.5} N along -z; no gravity",
            self.fixed_nodes, self.fixed_below_x, self.loaded_nodes, self.loaded_above_x, self.force_n
        );
        let _ = writeln!(
            s,
            "FEM: {}; {} load steps, {} Newton iterations, relative residual {:.1e}; max displacement {:.2} mm ({:.1} % of {:.3} m){}",
            self.fem.material,
            self.fem.load_steps,
            self.fem.iterations,
            self.fem.relative_residual,
            1e3 * self.fem.max_displacement_m,
            100.0 * self.fem.max_displacement_rel,
            self.largest_dimension_m,
            self.fem
                .fallback_reason
                .as_ref()
                .map_or(String::new(), |r| format!(" (Mooney-Rivlin failed: {r})"))
        );
        let _ = writeln!(
            s,
            "viscera: 60 Hz frames, at least {} substeps x {} iterations, b0 = {} N s/m, b1 = {} N s/m; settled when the {}-frame window mean drifts < {:.0e} m/s (cap {} frames)",
            self.config.substeps,
            self.config.iterations,
            self.config.node_damping,
            self.config.spring_damping,
            self.config.window_frames,
            self.config.speed_threshold,
            self.config.max_frames
        );
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "{:<8} {:<7} {:>9} {:>9} {:>8} {:>8} {:>8} {:>9} {:>6} {:>8} {:>5} {:>7}",
            "variant",
            "run",
            "scale",
            "Q (m)",
            "Q/edge",
            "mean %",
            "max %",
            "umax mm",
            "frames",
            "settled",
            "evals",
            "s"
        );
        let _ = writeln!(
            s,
            "{:<8} {:<7} {:>9} {:>9.4} {:>8.2} {:>8.3} {:>8.3} {:>9} {:>6} {:>8} {:>5} {:>7}",
            "rest",
            "-",
            "-",
            self.rest_q_m,
            self.rest_q_edges,
            100.0 * self.rest_q_m / self.surface_nodes as f64 / self.largest_dimension_m,
            "-",
            "0",
            "-",
            "-",
            "-",
            "-"
        );
        for v in &self.variants {
            let _ = writeln!(
                s,
                "{:<8} {:<7} {:>9.4} {:>9.4} {:>8.2} {:>8.3} {:>8.3} {:>9.2} {:>6} {:>8} {:>5} {:>7.2}",
                v.name,
                if v.fitted { "fitted" } else { "preset" },
                v.fitted_scale,
                v.q_m,
                v.q_edges,
                100.0 * v.mean_rel,
                100.0 * v.max_rel,
                1e3 * v.max_displacement_m,
                v.frames,
                if v.settled { "yes" } else { "NO" },
                v.evaluations,
                v.seconds
            );
        }
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "Q ratios{}: method/pbd {:.3} (seed {SEED_METHOD_OVER_PBD}), method/msd {:.3} (seed {SEED_METHOD_OVER_MSD})",
            if self.config.fit { " (fitted)" } else { " (presets)" },
            self.ratios.method_over_pbd,
            self.ratios.method_over_msd
        );
        if self.config.fit {
            let _ = writeln!(
                s,
                "Q ratios (presets): method/pbd {:.3}, method/msd {:.3}",
                self.preset_ratios.method_over_pbd, self.preset_ratios.method_over_msd
            );
        }
        let _ = writeln!(s, "total {:.1} s", self.seconds);
        s
    }
}
