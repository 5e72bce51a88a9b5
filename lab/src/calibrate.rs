//! Calibration: viscera's material parameters fitted to the finite-element liver and
//! to the seed's viscoelastic (Prony series) curves.
//!
//! The seed paper leaves open how spring stiffnesses and constraint compliances relate
//! to physical material constants. This module answers it for one mesh resolution by
//! fitting, not by a formula: the parameters of each model are chosen so that its
//! settled shapes match the Mooney–Rivlin FEM solution of the same mesh under several
//! loads, and the time-dependent parameters so that its creep curve matches the
//! Prony series'. `viscera calibrate` runs it; the fitted values are shipped as
//! [`viscera::Material::liver_calibrated`]. `viscera calibrate --tissue` fits physical
//! constants instead (a tissue's shear and bulk moduli, mapped onto each mesh), and
//! checks them on another resolution (see below).
//!
//! # Static fit
//!
//! The set-up is the liver comparison's ([`crate::liver_fem`]): the procedural liver
//! of [`CalibrationConfig::nodes`] nodes, its right part fixed, a downward load shared
//! by the nodes of its left tip, no gravity. For each load fraction `a` of
//! [`CalibrationConfig::loads`] (default 5, 10 and 15 %) the FEM force `F_a` is searched
//! so that the FEM's largest displacement is `a` times the organ's largest dimension
//! `L`, and the FEM shape `X_a` is kept. A model with parameters `θ` is settled under
//! each `F_a` (from rest, as in the comparison) and scored by
//!
//! ```text
//! E(θ) = (1 / n_loads) Σ_a  mean over surface nodes |x_i(θ, F_a) − X_a,i|  /  L
//! ```
//!
//! the mean surface distance to the FEM relative to the organ size, averaged over the
//! loads; `Q_a` (the seed's sum of distances) is reported per load. `E` is minimised by
//! Nelder–Mead (the `argmin` crate) over the logarithms of the model's parameters,
//! [`CalibrationConfig::max_iterations`] iterations from a simplex of steps `ln 2`.
//! Each of the three models of the comparison gets all of its own parameters fitted
//! the same way, so the `Q` ratios compare models at their best, not against presets:
//!
//! | model | parameters `θ` (each a factor on the base value) |
//! |---|---|
//! | `method` | `k1`, `k2` (springs), the tet-volume compliance (base `1/κ_FEM`) |
//! | `pbd` | the edge compliance (base `1/k2` of the liver preset), the tet-volume compliance |
//! | `msd` | `k1`, `k2` |
//!
//! The stiffnesses of each model's base are its preset's times a first guess `s0`
//! (the scale that brings the preset's largest displacement to the FEM's under the
//! middle load if it went as `s^(−1/p)`, `p = 3` for the cubic springs and 1 for the
//! distance constraints, [`Variant::first_guess`]), so the simplex starts near the
//! answer. The runs use [`viscera::SpringMode::Constraint`] (the same equilibrium as
//! the explicit spring force, but stable at the fitted stiffness without raising the
//! substeps) at 8 substeps × 4 sweeps. Spring stiffnesses of a tet mesh depend on the
//! mesh resolution (a spring stands for the tissue around one edge), so the fitted
//! values hold for meshes of about the calibration's edge length (reported).
//!
//! After the fit, the fitted materials are scored on loads and a mesh outside it
//! ([`crate::held_out`]: a 12 and a 20 % load, a sideways and an oblique load, a mesh
//! of [`CalibrationConfig::held_out_nodes`] nodes), reported beside the fit error.
//!
//! # Physical-constants fit (`viscera calibrate --tissue`)
//!
//! The static fit's springs are per-edge constants: fitted on one mesh, they are a
//! different organ on another. [`calibrate_tissue`] fits the constants of a
//! [`viscera::Tissue`] instead, which the builder maps onto each mesh
//! (`viscera::tissue`): the springs carry the shear modulus,
//! `k_e = Σ_{t∋e} (5/2) μ V_t / l_e²`, and the tet volumes the rest of the bulk,
//! `κ_v = κ − 5μ/3` per tet. The parameters are the factors on
//! [`viscera::Tissue::liver`]'s small-strain moduli (`μ0 = 2 (c10 + c01) = 377.8 Pa`,
//! `κ = 100 μ0 = 37.78 kPa`, the FEM's own):
//!
//! ```text
//! θ = (f_μ, f_κ),   μ = f_μ μ0,   κ = f_κ κ0   (Elasticity::ShearBulk, tissue_with_factors)
//! ```
//!
//! on the same mesh, loads, FEM shapes, score `E(θ)` and Nelder–Mead over `ln θ` (from
//! `θ = (1, 1)`, simplex steps `ln 2`, [`CalibrationConfig::max_iterations`]) as the
//! static fit, in the same [`viscera::SpringMode::Constraint`] at 8 substeps × 4 sweeps
//! (the tissue's linear springs need nothing else). The runs settle the tissue's
//! elastic part ([`elastic_tissue`]): the FEM is elastic with the instantaneous
//! constants, and with its Prony series a tissue settles at the long-time modulus
//! `(1 − Σ g) μ`; the node damping is mass-proportional, [`TISSUE_MASS_DAMPING`], as
//! in the resolution study. A point with `κ < 5μ/3` (Poisson's ratio below 1/4, which
//! springs and volumes cannot carry) scores 1. The tissue has no toe strain
//! ([`viscera::Tissue::liver`]'s is 0, so a factor on it has no base), and the
//! Mooney–Rivlin's higher constants are not mapped: the fit has two parameters. The
//! fitted moduli are reported with `E = 9κμ / (3κ + μ)` and
//! `ν = (3κ − 2μ) / (2 (3κ + μ))`.
//!
//! Then the fitted tissue is scored on a mesh of another resolution, the held-out
//! check's ([`crate::held_out`], case `resolution N`: [`CalibrationConfig::held_out_nodes`]
//! nodes, a downward load whose FEM largest displacement is 10 % of `L`), beside
//! [`viscera::Tissue::liver`] unfitted, the per-spring
//! [`viscera::Material::liver_calibrated`], and the latter with its springs rescaled
//! to the mesh's edge ([`crate::held_out::edge_scaled`]). `Material::liver_calibrated`
//! is also rescored on the fit's own loads. The FEM reference itself changes with the
//! resolution (linear tets lock at `κ = 100 μ0`, `docs/tissue.md`), so no material of
//! fixed physical constants can match it at every resolution; the held-out error
//! measures how far the fit carries. There is no creep fit here: the tissue keeps the
//! seed's Prony series as it is (`viscera::tissue`, "Viscoelasticity").
//!
//! # Creep fit
//!
//! The seed's liver is viscoelastic with the Prony series
//! `G(t) / G0 = 1 − Σ_k g_k (1 − e^(−t / τ_k))`, `g = (0.235, 0.333)`,
//! `τ = (0.27, 0.03) s`. For a linear viscoelastic solid whose every modulus relaxes
//! by the same series, the displacement under a load history follows the same creep
//! law as a 1-D bar (the correspondence principle), so the reference curve is the
//! 1-D generalised Maxwell model driven by the load history `σ(t)`:
//!
//! ```text
//! σ = E∞ ε + Σ_k σ_k,     dσ_k/dt = g_k E0 dε/dt − σ_k / τ_k,    E∞ = E0 (1 − Σ g_k)
//! ⇒ dε/dt = (dσ/dt + Σ_k σ_k / τ_k) / E0
//! ```
//!
//! integrated by classical Runge–Kutta in `f64` ([`Prony::creep`]), normalised by its
//! long-time value `σ∞ / E∞`.
//!
//! The method's viscoelasticity lives in its springs (the constraints are elastic), so
//! the creep fit is a material test of one spring ([`creep_fit`]): a spring of the
//! mesh's mean edge length with the statically fitted law, one end pinned, the other a
//! point mass light enough that its oscillation period is a twentieth of the shortest
//! relaxation time ([`CREEP_SHORTEST_TIME`], so inertia is out of the curve), pulled
//! by the law's force at 10 % strain, ramped in over [`CalibrationConfig::creep_ramp`]
//! (the reference sees the same frame-wise load), [`CREEP_SUBSTEPS`] substeps per
//! frame in [`viscera::SpringMode::Constraint`]. Its extension over the law's static
//! extension is recorded every frame for [`CalibrationConfig::creep_seconds`] and
//! compared with the reference curve by the largest and the root-mean-square
//! difference. Two fits, each by Nelder–Mead on the root-mean-square difference:
//!
//! - **`b1` only** (the Kelvin–Voigt dashpot, what the shipped preset carries): from
//!   a retardation time `b1 / k2` at the geometric mean of the series' times. A
//!   dashpot in parallel with the spring cannot give the instantaneous compliance of
//!   the Prony solid (`1 − g1 − g2` = 43 % of the final creep appears at once), so this
//!   fit keeps a visible error, which is printed.
//! - **`b1` with a Maxwell branch** (`maxwell_stiffness`, `maxwell_viscosity`): a
//!   standard linear solid, which has that instantaneous compliance; it matches the
//!   two-term series closely. It is reported beside, not shipped: the branch is
//!   integrated explicitly, and at the fitted stiffness it needs more substeps.
//!
//! The node damping `b0` is a drag against the surroundings, not part of a material's
//! creep law; it is left at the preset's value.

use std::cell::RefCell;
use std::time::Instant;

use argmin::core::{CostFunction, Error as ArgminError, Executor};
use argmin::solver::neldermead::NelderMead;
use glam::Vec3;
use serde_json::{json, Value};
use viscera::{
    BodyMaterial, Elasticity, Material, NodeId, SceneBuilder, SolverSettings, SpringMode,
    StrainLimit, Tissue,
};
use viscera_fem::MooneyRivlin;

use crate::liver_fem::{self, Config as LiverConfig, Setup, Variant};

/// Substeps per 60 Hz frame of the one-spring creep test.
pub const CREEP_SUBSTEPS: u32 = 32;

/// The shortest time the creep test resolves (s): the node's oscillation period is a
/// twentieth of it.
pub const CREEP_SHORTEST_TIME: f64 = 0.03;

/// A Prony series of the relaxation modulus, `G(t)/G0 = 1 − Σ g_k (1 − e^(−t/τ_k))`.
#[derive(Clone, Debug, PartialEq)]
pub struct Prony {
    /// Relaxation fractions `g_k` (sum < 1).
    pub g: Vec<f64>,
    /// Relaxation times `τ_k` (s, > 0).
    pub tau: Vec<f64>,
}

impl Prony {
    /// The seed paper's liver: `g = (0.235, 0.333)`, `τ = (0.27, 0.03) s`.
    #[must_use]
    pub fn seed_liver() -> Self {
        Self {
            g: vec![0.235, 0.333],
            tau: vec![0.27, 0.03],
        }
    }

    /// Long-time over instantaneous modulus, `1 − Σ g_k`.
    #[must_use]
    pub fn long_time_ratio(&self) -> f64 {
        1.0 - self.g.iter().sum::<f64>()
    }

    /// The normalised creep of the 1-D generalised Maxwell solid under the load
    /// history `load(t)` (dimensionless, its long-time value 1), sampled at `times`
    /// (ascending, s): `ε(t) E∞ / load(∞)` with `E0 = 1`, integrated by RK4 with
    /// `steps_per_sample` steps between samples (and from 0 to the first). `load_end`
    /// is the load's final value.
    #[must_use]
    pub fn creep(
        &self,
        load: &dyn Fn(f64) -> f64,
        load_end: f64,
        times: &[f64],
        steps_per_sample: usize,
    ) -> Vec<f64> {
        let n = self.g.len();
        let e_inf = self.long_time_ratio();
        // State: ε, then σ_k.
        let rate = |y: &[f64], dsig: f64| -> Vec<f64> {
            let relax: f64 = (0..n).map(|k| y[1 + k] / self.tau[k]).sum();
            let de = dsig + relax;
            let mut d = vec![de; 1 + n];
            for k in 0..n {
                d[1 + k] = self.g[k] * de - y[1 + k] / self.tau[k];
            }
            d
        };
        let dload = |t: f64| {
            let h = 1e-7;
            (load(t + h) - load((t - h).max(0.0))) / (t + h - (t - h).max(0.0))
        };
        let mut y = vec![0.0; 1 + n];
        let mut t = 0.0;
        let mut out = Vec::with_capacity(times.len());
        let steps = steps_per_sample.max(1);
        for &target in times {
            let h = (target - t) / steps as f64;
            for _ in 0..steps {
                let k1 = rate(&y, dload(t));
                let y2: Vec<f64> = y.iter().zip(&k1).map(|(a, b)| a + 0.5 * h * b).collect();
                let k2 = rate(&y2, dload(t + 0.5 * h));
                let y3: Vec<f64> = y.iter().zip(&k2).map(|(a, b)| a + 0.5 * h * b).collect();
                let k3 = rate(&y3, dload(t + 0.5 * h));
                let y4: Vec<f64> = y.iter().zip(&k3).map(|(a, b)| a + h * b).collect();
                let k4 = rate(&y4, dload(t + h));
                for i in 0..=n {
                    y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
                t += h;
            }
            out.push(y[0] * e_inf / load_end);
        }
        out
    }
}

/// Settings of a calibration (see the [module docs](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationConfig {
    /// Requested node count of the procedural liver.
    pub nodes: usize,
    /// FEM largest displacements of the static loads, as fractions of the organ's
    /// largest dimension.
    pub loads: Vec<f64>,
    /// Nelder–Mead iterations per model.
    pub max_iterations: u64,
    /// Settling and FEM settings (the liver comparison's, with constraint springs).
    pub settle: LiverConfig,
    /// Length of the creep record (s).
    pub creep_seconds: f64,
    /// Ramp of the creep load (s).
    pub creep_ramp: f64,
    /// Nelder–Mead iterations of the creep fit.
    pub creep_iterations: u64,
    /// The viscoelastic reference.
    pub prony: Prony,
    /// Print one line per evaluation to standard error.
    pub verbose: bool,
    /// Node count of the held-out check's mesh of another resolution
    /// ([`crate::held_out`]); 0 skips the held-out check after the fit.
    pub held_out_nodes: usize,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            nodes: 650,
            loads: vec![0.05, 0.10, 0.15],
            max_iterations: 30,
            settle: LiverConfig {
                spring_mode: SpringMode::Constraint,
                max_stability: 0.0,
                fit: false,
                max_frames: 1200,
                ..LiverConfig::default()
            },
            creep_seconds: 1.5,
            creep_ramp: 0.01,
            creep_iterations: 15,
            prony: Prony::seed_liver(),
            verbose: false,
            held_out_nodes: 2000,
        }
    }
}

/// One static load of the calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct Load {
    /// Target FEM largest displacement over the organ's largest dimension.
    pub fraction: f64,
    /// The FEM force found (N).
    pub force_n: f64,
    /// The FEM's largest displacement (m).
    pub fem_max_displacement_m: f64,
}

/// One model's fit against the FEM.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelFit {
    /// `method`, `pbd` or `msd`.
    pub name: &'static str,
    /// Parameter names, in `theta` order.
    pub parameters: Vec<&'static str>,
    /// The fitted factors on the base values.
    pub factors: Vec<f64>,
    /// The fitted material.
    pub material: Material,
    /// `E` (mean surface distance over `L`, averaged over the loads) of the fit.
    pub error: f64,
    /// `E` of the starting point (the base values).
    pub start_error: f64,
    /// Per load: `Q` (m), mean and largest surface distance over `L`.
    pub per_load: Vec<[f64; 3]>,
    /// Objective evaluations (each one settling run per load).
    pub evaluations: usize,
    /// Whether every run of the fitted point settled.
    pub settled: bool,
    /// Wall time (s).
    pub seconds: f64,
}

/// The creep fit.
#[derive(Clone, Debug, PartialEq)]
pub struct CreepFit {
    /// Fitted spring dashpot `b1` (N·s/m) with no Maxwell branch (the shipped preset).
    pub b1: f32,
    /// The fit with a Maxwell branch: `b1` (N·s/m), Maxwell stiffness (N/m) and
    /// viscosity (N·s/m).
    pub maxwell: [f32; 3],
    /// Largest difference of the normalised curves (`b1` only).
    pub max_error: f64,
    /// Root-mean-square difference of the normalised curves (`b1` only).
    pub rms_error: f64,
    /// The same two with the Maxwell branch.
    pub maxwell_errors: [f64; 2],
    /// The same two for the material's own (unfitted) `b1` and Maxwell branch.
    pub preset_errors: [f64; 2],
    /// The test force (N): the law's force at 10 % strain.
    pub force_n: f32,
    /// Frame times (s), the reference curve, the `b1` fit's and the Maxwell fit's.
    pub curve: Vec<[f64; 4]>,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Wall time (s).
    pub seconds: f64,
}

/// Everything a calibration measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// Nodes, tets and surface nodes of the mesh.
    pub mesh: [usize; 3],
    /// Mean edge length (m) the spring stiffnesses hold for.
    pub mean_edge_m: f64,
    /// Largest dimension `L` (m).
    pub largest_dimension_m: f64,
    /// The loads.
    pub loads: Vec<Load>,
    /// Each model's first-guess stiffness scale `s0`, in [`Variant::ALL`] order.
    pub s0: Vec<f64>,
    /// The three models' fits.
    pub models: Vec<ModelFit>,
    /// The creep fit of the method's calibrated material.
    pub creep: CreepFit,
    /// The calibrated liver material (the method's static fit with the creep fit).
    pub liver: Material,
    /// Mean edge length of the default gallbladder mesh (m).
    pub gallbladder_edge_m: f64,
    /// The creep fit of the gallbladder preset's springs.
    pub gallbladder_creep: CreepFit,
    /// The gallbladder preset with its creep-fitted dashpot (its elastic part is the
    /// preset's: the FEM reference has no shell to fit it to).
    pub gallbladder: Material,
    /// The held-out check of the fitted materials (the calibrated liver for `method`):
    /// loads and a mesh outside the fit ([`crate::held_out`]); empty if skipped.
    pub held_out: Vec<crate::held_out::CaseResult>,
    /// Wall time (s).
    pub seconds: f64,
}

fn parameter_names(v: Variant) -> Vec<&'static str> {
    match v {
        Variant::Method => vec!["k1", "k2", "volume_compliance"],
        Variant::Pbd => vec!["edge_stiffness", "volume_compliance"],
        Variant::Msd => vec!["k1", "k2"],
    }
}

/// The material at factors `f` (one per parameter of `v`, in the order of the
/// calibration's report) on `base`: for `method` `k1`, `k2`, tet-volume compliance;
/// for `pbd` edge stiffness (the edge compliance over it), tet-volume compliance; for
/// `msd` `k1`, `k2`. Missing factors count as 1.
#[must_use]
pub fn apply_factors(v: Variant, base: &Material, f: &[f64]) -> Material {
    let f32s: Vec<f32> = (0..3)
        .map(|i| f.get(i).map_or(1.0, |&x| x as f32))
        .collect();
    match v {
        Variant::Method => Material {
            k1: base.k1 * f32s[0],
            k2: base.k2 * f32s[1],
            volume_compliance: base.volume_compliance.map(|c| c * f32s[2]),
            ..*base
        },
        Variant::Pbd => Material {
            strain_limit: base.strain_limit.map(|l| StrainLimit {
                compliance: l.compliance / f32s[0],
                ..l
            }),
            volume_compliance: base.volume_compliance.map(|c| c * f32s[1]),
            ..*base
        },
        Variant::Msd => Material {
            k1: base.k1 * f32s[0],
            k2: base.k2 * f32s[1],
            ..*base
        },
    }
}

/// The static problem: loads with their FEM shapes.
struct Statics<'a> {
    setup: &'a Setup,
    cfg: &'a LiverConfig,
    loads: Vec<(f64, Vec<[f64; 3]>)>,
}

/// What one evaluation of `E` measured.
struct Scored {
    error: f64,
    per_load: Vec<[f64; 3]>,
    settled: bool,
}

impl Statics<'_> {
    fn score(&self, m: &Material) -> Result<Scored, String> {
        self.score_runs(&|force| liver_fem::settle(self.setup, self.cfg, m, force))
    }

    /// [`Statics::score`] of a body material as given (a tissue mapped onto the mesh).
    fn score_body(&self, m: &BodyMaterial) -> Result<Scored, String> {
        self.score_runs(&|force| {
            liver_fem::settle_body(self.setup, self.cfg, m.clone(), force, liver_fem::DOWN)
        })
    }

    fn score_runs(
        &self,
        settle: &dyn Fn(f64) -> Result<liver_fem::Run, String>,
    ) -> Result<Scored, String> {
        let mut per_load = Vec::with_capacity(self.loads.len());
        let mut total = 0.0;
        let mut settled = true;
        for (force, reference) in &self.loads {
            let run = settle(*force)?;
            let (q, mean, max) = if run.finite {
                self.setup.measure(&run.positions, reference)
            } else {
                (f64::INFINITY, f64::INFINITY, f64::INFINITY)
            };
            settled &= run.settled;
            let l = self.setup.largest;
            per_load.push([q, mean / l, max / l]);
            // A run that blew up scores as a model that moved the whole organ.
            total += if (mean / l).is_finite() {
                mean / l
            } else {
                1.0
            };
        }
        Ok(Scored {
            error: total / self.loads.len() as f64,
            per_load,
            settled,
        })
    }
}

/// Nelder–Mead over `ln θ` with every evaluation recorded.
struct Objective<'a, F: Fn(&[f64]) -> Result<f64, String>> {
    f: &'a F,
    tried: RefCell<Vec<(Vec<f64>, f64)>>,
}

impl<F: Fn(&[f64]) -> Result<f64, String>> CostFunction for &Objective<'_, F> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, ArgminError> {
        let e = (self.f)(x).map_err(ArgminError::msg)?;
        self.tried.borrow_mut().push((x.clone(), e));
        Ok(e)
    }
}

/// Minimise `f` over `x` from `x0` with a simplex of steps `step`; returns the best
/// point seen and the number of evaluations.
fn nelder_mead(
    f: &dyn Fn(&[f64]) -> Result<f64, String>,
    x0: &[f64],
    step: f64,
    iterations: u64,
) -> Result<(Vec<f64>, f64, usize), String> {
    let mut simplex = vec![x0.to_vec()];
    for i in 0..x0.len() {
        let mut v = x0.to_vec();
        v[i] += step;
        simplex.push(v);
    }
    let objective = Objective {
        f: &f,
        tried: RefCell::new(Vec::new()),
    };
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-7)
        .map_err(|e| e.to_string())?;
    let result = Executor::new(&objective, solver)
        .configure(|s| s.max_iters(iterations))
        .run()
        .err()
        .map(|e| e.to_string());
    let tried = objective.tried.into_inner();
    if let Some(e) = result {
        if tried.is_empty() {
            return Err(e);
        }
    }
    let evaluations = tried.len();
    let (x, e) = tried
        .into_iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or("no evaluation")?;
    Ok((x, e, evaluations))
}

fn fit_model(
    statics: &Statics<'_>,
    v: Variant,
    s0: f64,
    kappa: f64,
    cfg: &CalibrationConfig,
) -> Result<ModelFit, String> {
    let t = Instant::now();
    // The base: the preset at the first-guess scale, tet volumes at the FEM's κ.
    let b = v.scaled(s0, kappa);
    let names = parameter_names(v);
    let f = |x: &[f64]| -> Result<f64, String> {
        let factors: Vec<f64> = x.iter().map(|v| v.exp()).collect();
        let m = apply_factors(v, &b, &factors);
        let s = statics.score(&m)?;
        if cfg.verbose {
            eprintln!("  {} {:?}: E = {:.5}", v.name(), factors, s.error);
        }
        Ok(s.error)
    };
    let x0 = vec![0.0; names.len()];
    let start_error = f(&x0)?;
    let (x, _, evaluations) = nelder_mead(&f, &x0, std::f64::consts::LN_2, cfg.max_iterations)?;
    let factors: Vec<f64> = x.iter().map(|v| v.exp()).collect();
    let material = apply_factors(v, &b, &factors);
    let s = statics.score(&material)?;
    Ok(ModelFit {
        name: v.name(),
        parameters: names,
        factors,
        material,
        error: s.error,
        start_error,
        per_load: s.per_load,
        evaluations: evaluations + 2,
        settled: s.settled,
        seconds: t.elapsed().as_secs_f64(),
    })
}

fn smooth_step(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

/// The static extension (m) of the cubic-then-linear law under force `f` (N), in
/// `f64`, written out again from the law's definition: `(f / k1)^(1/3)` up to
/// `e* = √(k2 / 3 k1)`, then the line `e* + (f − k1 e*³) / k2`.
#[must_use]
pub fn static_extension(k1: f64, k2: f64, f: f64) -> f64 {
    if k1 <= 0.0 {
        return f / k2;
    }
    let cubic = (f / k1).cbrt();
    if k2 <= 0.0 {
        return cubic;
    }
    let es = (k2 / (3.0 * k1)).sqrt();
    if cubic <= es {
        cubic
    } else {
        es + (f - k1 * es.powi(3)) / k2
    }
}

/// The one-spring creep test (see the [module docs](self)): the spring's extension
/// over its static extension, at the end of every frame for `frames` frames.
fn creep_spring(
    m: &Material,
    l0: f32,
    force: f32,
    ramp: f64,
    frames: usize,
) -> Result<Vec<f64>, String> {
    // The node's mass: the oscillation period of the stiffest state (law slope at the
    // static extension plus the Maxwell spring) a twentieth of the shortest
    // relaxation time, so inertia is out of the curve.
    let e_static = static_extension(f64::from(m.k1), f64::from(m.k2), f64::from(force));
    let (k1, k2) = (f64::from(m.k1), f64::from(m.k2));
    let on_cubic = k1 > 0.0 && (k2 <= 0.0 || e_static <= (k2 / (3.0 * k1)).sqrt());
    let slope = if on_cubic {
        3.0 * k1 * e_static * e_static
    } else {
        k2
    };
    let k = slope + f64::from(m.maxwell_stiffness);
    let omega = 2.0 * std::f64::consts::PI * 20.0 / CREEP_SHORTEST_TIME;
    let mass = (k / (omega * omega)) as f32;
    let material = Material {
        strain_limit: None,
        volume_compliance: None,
        b0: 0.0,
        ..*m
    };
    let mut scene = SceneBuilder::new();
    let positions = [Vec3::ZERO, Vec3::new(l0, 0.0, 0.0)];
    let body = scene.custom("spring", &positions, &[1.0, mass], &[[0, 1]], &material);
    scene.pin(body, &[0]);
    scene.settings(SolverSettings {
        frame_dt: 1.0 / 60.0,
        substeps: CREEP_SUBSTEPS,
        iterations: 4,
        gravity: Vec3::ZERO,
        spring_mode: SpringMode::Constraint,
        ..SolverSettings::default()
    });
    let (mut world, _) = scene.build().map_err(|e| e.to_string())?;
    let node = NodeId(1);
    let mut out = Vec::with_capacity(frames);
    for _ in 0..frames {
        let s = smooth_step(world.time() / ramp.max(1e-9));
        world
            .set_external_force(node, Vec3::new(force * s as f32, 0.0, 0.0))
            .map_err(|e| e.to_string())?;
        world.step();
        let e = f64::from(world.positions()[1].x - l0);
        if !e.is_finite() {
            return Err("the creep run went non-finite".into());
        }
        out.push(e / e_static);
    }
    Ok(out)
}

/// The frame-wise load the creep run applies (constant over each frame, set at its
/// start; normalised to 1), as a function of time, for the reference.
fn frame_load(ramp: f64) -> impl Fn(f64) -> f64 {
    move |t: f64| {
        let dt = 1.0 / 60.0;
        let k = (t / dt).floor();
        let now = smooth_step(k * dt / ramp.max(1e-9));
        let before = smooth_step((k - 1.0) * dt / ramp.max(1e-9));
        // The step at a frame's start smoothed over a hundredth of a frame so the
        // reference's load rate stays finite.
        let u = ((t - k * dt) / (0.01 * dt)).clamp(0.0, 1.0);
        if k <= 0.0 {
            now * u
        } else {
            before + (now - before) * u
        }
    }
}

/// The creep curves' differences: (largest, root mean square).
fn curve_errors(model: &[f64], reference: &[f64]) -> (f64, f64) {
    let (mut max, mut sq) = (0.0_f64, 0.0);
    for (a, b) in model.iter().zip(reference) {
        max = max.max((a - b).abs());
        sq += (a - b) * (a - b);
    }
    (max, (sq / model.len().max(1) as f64).sqrt())
}

/// The creep fit of `material`'s spring law on one spring of rest length `l0` (m)
/// (see the [module docs](self)).
///
/// # Errors
/// A description of what failed (a scene that did not build, a run that diverged).
pub fn creep_fit(
    cfg: &CalibrationConfig,
    material: &Material,
    l0: f32,
) -> Result<CreepFit, String> {
    let t = Instant::now();
    let frames = (cfg.creep_seconds * 60.0).round() as usize;
    let times: Vec<f64> = (1..=frames).map(|k| k as f64 / 60.0).collect();
    let load = frame_load(cfg.creep_ramp);
    let reference = cfg.prony.creep(&load, 1.0, &times, 400);
    // The force: the law's force at 10 % strain.
    let force = viscera_force(material, 0.1 * l0);
    let run = |m: &Material| -> Result<Vec<f64>, String> {
        creep_spring(m, l0, force, cfg.creep_ramp, frames)
    };
    let k2 = material.k2.max(1e-9);
    // Parameters: ln b1, ln (k_m / k2), ln τ_m.
    let with = |x: &[f64]| -> Material {
        let b1 = x[0].exp() as f32;
        if x.len() == 1 {
            return Material {
                b1,
                maxwell_stiffness: 0.0,
                ..*material
            };
        }
        let km = k2 * x[1].exp() as f32;
        Material {
            b1,
            maxwell_stiffness: km,
            maxwell_viscosity: km * x[2].exp() as f32,
            ..*material
        }
    };
    let mut evaluations = 0;
    // The material's own dashpot and Maxwell branch, unfitted.
    let preset = *material;
    let preset_curve = run(&Material {
        b1: preset.b1,
        maxwell_stiffness: preset.maxwell_stiffness,
        maxwell_viscosity: preset.maxwell_viscosity,
        ..*material
    })?;
    let preset_errors = curve_errors(&preset_curve, &reference);
    let mut fit = |x0: &[f64], what: &str| -> Result<(Vec<f64>, usize), String> {
        let f = |x: &[f64]| -> Result<f64, String> {
            let c = run(&with(x))?;
            let (max, rms) = curve_errors(&c, &reference);
            if cfg.verbose {
                let m = with(x);
                eprintln!(
                    "  creep {what}: b1 {:.5} k_m {:.3} eta {:.4}: max {max:.4} rms {rms:.4}",
                    m.b1, m.maxwell_stiffness, m.maxwell_viscosity
                );
            }
            Ok(rms)
        };
        let (x, _, n) = nelder_mead(&f, x0, 1.0, cfg.creep_iterations)?;
        evaluations += n;
        Ok((x, n))
    };
    // Starting points: a retardation time b1 / k2 at the geometric mean of the
    // series' times; a Maxwell branch holding the series' relaxing share at that time.
    let tau_mid = cfg.prony.tau.iter().copied().fold(0.0, f64::max).sqrt()
        * cfg
            .prony
            .tau
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .sqrt();
    let (kv, _) = fit(&[(f64::from(k2) * tau_mid).ln()], "b1 only")?;
    let g = 1.0 - cfg.prony.long_time_ratio();
    let (mx, _) = fit(&[kv[0], (g / (1.0 - g)).ln(), tau_mid.ln()], "b1 + maxwell")?;
    let kv_m = with(&kv);
    let mx_m = with(&mx);
    let kv_curve = run(&kv_m)?;
    let mx_curve = run(&mx_m)?;
    let (max, rms) = curve_errors(&kv_curve, &reference);
    let (mmax, mrms) = curve_errors(&mx_curve, &reference);
    Ok(CreepFit {
        b1: kv_m.b1,
        maxwell: [mx_m.b1, mx_m.maxwell_stiffness, mx_m.maxwell_viscosity],
        max_error: max,
        rms_error: rms,
        maxwell_errors: [mmax, mrms],
        preset_errors: [preset_errors.0, preset_errors.1],
        force_n: force,
        curve: times
            .iter()
            .enumerate()
            .map(|(k, &t)| [t, reference[k], kv_curve[k], mx_curve[k]])
            .collect(),
        evaluations,
        seconds: t.elapsed().as_secs_f64(),
    })
}

/// The law's force (N) at extension `e` (m), in `f64` from the definition.
fn viscera_force(m: &Material, e: f32) -> f32 {
    let (k1, k2, e) = (f64::from(m.k1), f64::from(m.k2), f64::from(e));
    let f = if k1 <= 0.0 {
        k2 * e
    } else if k2 <= 0.0 {
        k1 * e.powi(3)
    } else {
        let es = (k2 / (3.0 * k1)).sqrt();
        if e <= es {
            k1 * e.powi(3)
        } else {
            k1 * es.powi(3) + k2 * (e - es)
        }
    };
    f as f32
}

/// The static fit's measures of one `material` (the method's model: springs and
/// constraints as the material has them) against the FEM under each load of `cfg`:
/// per load `[Q (m), mean surface distance / L, largest / L]`, and whether every run
/// settled.
///
/// # Errors
/// A description of what failed: the configuration, an FEM solve, or a scene.
pub fn static_errors(
    cfg: &CalibrationConfig,
    material: &Material,
) -> Result<(Vec<[f64; 3]>, bool), String> {
    let settle = LiverConfig {
        nodes: cfg.nodes,
        verbose: false,
        ..cfg.settle.clone()
    };
    let setup = Setup::new(&settle)?;
    let mut loads = Vec::new();
    for &a in &cfg.loads {
        let c = LiverConfig {
            target_displacement: a,
            force: None,
            ..settle.clone()
        };
        let (force, shape, _) = liver_fem::fem_reference(&setup, &c)?;
        loads.push((force, shape));
    }
    let statics = Statics {
        setup: &setup,
        cfg: &settle,
        loads,
    };
    let s = statics.score(material)?;
    Ok((s.per_load, s.settled))
}

/// Runs the calibration (see the [module docs](self)).
///
/// # Errors
/// A description of what failed: the configuration, an FEM solve, or a scene.
pub fn calibrate(cfg: &CalibrationConfig) -> Result<Calibration, String> {
    let start = Instant::now();
    if cfg.loads.is_empty()
        || cfg
            .loads
            .iter()
            .any(|a| !(a.is_finite() && *a > 0.0 && *a < 0.5))
    {
        return Err("loads must be fractions in (0, 0.5)".into());
    }
    if !(cfg.creep_seconds.is_finite() && cfg.creep_seconds > 0.0 && cfg.creep_seconds <= 60.0) {
        return Err("creep_seconds must be in (0, 60]".into());
    }
    let settle = LiverConfig {
        nodes: cfg.nodes,
        verbose: false,
        ..cfg.settle.clone()
    };
    let setup = Setup::new(&settle)?;
    let kappa = MooneyRivlin::liver_default().bulk_modulus();
    let mut loads = Vec::new();
    let mut shapes = Vec::new();
    for &a in &cfg.loads {
        let c = LiverConfig {
            target_displacement: a,
            force: None,
            ..settle.clone()
        };
        let (force, shape, fem) = liver_fem::fem_reference(&setup, &c)?;
        if cfg.verbose {
            eprintln!(
                "FEM at {:.0} %: F = {force:.5} N, u_max {:.2} mm ({}; {:.1} s)",
                100.0 * a,
                1e3 * fem.max_displacement_m,
                fem.material,
                fem.seconds
            );
        }
        loads.push(Load {
            fraction: a,
            force_n: force,
            fem_max_displacement_m: fem.max_displacement_m,
        });
        shapes.push((force, shape));
    }
    // Each model's first guess s0, from its preset under the middle load.
    let mid = loads.len() / 2;
    let rest = setup.rest();
    let statics = Statics {
        setup: &setup,
        cfg: &settle,
        loads: shapes,
    };
    let mut models = Vec::new();
    let mut s0 = Vec::new();
    for v in Variant::ALL {
        let preset_run = liver_fem::settle(&setup, &settle, &v.preset(), loads[mid].force_n)?;
        let u_preset = preset_run
            .positions
            .iter()
            .zip(&rest)
            .map(|(p, r)| {
                ((p[0] - r[0]).powi(2) + (p[1] - r[1]).powi(2) + (p[2] - r[2]).powi(2)).sqrt()
            })
            .fold(0.0, f64::max);
        let s = v
            .first_guess(u_preset, loads[mid].fem_max_displacement_m)
            .exp();
        if cfg.verbose {
            eprintln!("fitting {} from s0 = {s:.3}", v.name());
        }
        models.push(fit_model(&statics, v, s, kappa, cfg)?);
        s0.push(s);
    }
    // Creep of the method's fitted spring law, one spring of the mesh's mean edge.
    let method = models[0].material;
    if cfg.verbose {
        eprintln!("fitting creep");
    }
    let creep = creep_fit(cfg, &method, setup.mean_edge as f32)?;
    let liver = Material {
        b1: creep.b1,
        ..method
    };
    // The gallbladder: its own springs, one of its default mesh's mean edge.
    let gb_mesh = viscera::geometry::procedural::gallbladder_default(Vec3::ZERO);
    let gb_edge = mean_edge(&gb_mesh);
    if cfg.verbose {
        eprintln!(
            "fitting the gallbladder's creep (mean edge {:.2} mm)",
            1e3 * gb_edge
        );
    }
    let gallbladder_creep = creep_fit(cfg, &Material::gallbladder(), gb_edge as f32)?;
    let gallbladder = Material {
        b1: gallbladder_creep.b1,
        ..Material::gallbladder()
    };
    // The fitted materials on loads and a mesh outside the fit.
    let mut held_out = Vec::new();
    if cfg.held_out_nodes > 0 {
        let fitted = [
            ("method", liver),
            ("pbd", models[1].material),
            ("msd", models[2].material),
        ];
        for c in crate::held_out::Case::held_out(cfg.nodes, cfg.held_out_nodes) {
            held_out.push(crate::held_out::score_case(
                &c,
                &fitted,
                Some(setup.mean_edge),
                cfg.verbose,
            )?);
        }
    }
    Ok(Calibration {
        mesh: [
            setup.mesh.positions.len(),
            setup.mesh.tets.len(),
            setup.surface.len(),
        ],
        mean_edge_m: setup.mean_edge,
        largest_dimension_m: setup.largest,
        loads,
        s0,
        models,
        creep,
        liver,
        gallbladder_edge_m: gb_edge,
        gallbladder_creep,
        gallbladder,
        held_out,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Mean edge length (m) of a triangle surface.
fn mean_edge(mesh: &viscera::geometry::TriMesh) -> f64 {
    let mut edges: Vec<[u32; 2]> = Vec::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.push([a.min(b), a.max(b)]);
        }
    }
    edges.sort_unstable();
    edges.dedup();
    edges
        .iter()
        .map(|&[a, b]| {
            f64::from((mesh.positions[b as usize] - mesh.positions[a as usize]).length())
        })
        .sum::<f64>()
        / edges.len().max(1) as f64
}

fn creep_json(c: &CreepFit) -> Value {
    json!({
        "force_n": c.force_n,
        "b1": c.b1,
        "max_error": c.max_error, "rms_error": c.rms_error,
        "maxwell": {"b1": c.maxwell[0], "stiffness": c.maxwell[1],
                    "viscosity": c.maxwell[2],
                    "max_error": c.maxwell_errors[0],
                    "rms_error": c.maxwell_errors[1]},
        "preset_max_error": c.preset_errors[0],
        "preset_rms_error": c.preset_errors[1],
        "evaluations": c.evaluations,
        "seconds": c.seconds,
    })
}

fn material_json(m: &Material) -> Value {
    json!({
        "density": m.density,
        "springs": m.springs,
        "k1": m.k1,
        "k2": m.k2,
        "b1": m.b1,
        "b0": m.b0,
        "strain_limit": m.strain_limit.map(|l| json!({
            "max_stretch": l.max_stretch,
            "max_compression": l.max_compression,
            "compliance": l.compliance,
        })),
        "volume_compliance": m.volume_compliance,
    })
}

impl Calibration {
    /// `Q` ratio of the method over `other` at load `k`.
    #[must_use]
    pub fn q_ratio(&self, other: &str, k: usize) -> f64 {
        let q = |name: &str| {
            self.models
                .iter()
                .find(|m| m.name == name)
                .and_then(|m| m.per_load.get(k))
                .map_or(f64::NAN, |p| p[0])
        };
        q("method") / q(other)
    }

    /// Everything as one JSON object.
    #[must_use]
    pub fn to_json(&self) -> Value {
        json!({
            "mesh": {"nodes": self.mesh[0], "tets": self.mesh[1], "surface_nodes": self.mesh[2],
                     "mean_edge_m": self.mean_edge_m, "largest_dimension_m": self.largest_dimension_m},
            "loads": self.loads.iter().map(|l| json!({
                "fraction": l.fraction, "force_n": l.force_n,
                "fem_max_displacement_m": l.fem_max_displacement_m})).collect::<Vec<_>>(),
            "s0": self.s0,
            "models": self.models.iter().map(|m| json!({
                "name": m.name,
                "parameters": m.parameters,
                "factors": m.factors,
                "material": material_json(&m.material),
                "error": m.error,
                "start_error": m.start_error,
                "per_load": m.per_load.iter().map(|p| json!({"q_m": p[0], "mean_rel": p[1], "max_rel": p[2]})).collect::<Vec<_>>(),
                "evaluations": m.evaluations,
                "settled": m.settled,
                "seconds": m.seconds,
            })).collect::<Vec<_>>(),
            "q_ratios": (0..self.loads.len()).map(|k| json!({
                "fraction": self.loads[k].fraction,
                "method_over_pbd": self.q_ratio("pbd", k),
                "method_over_msd": self.q_ratio("msd", k),
            })).collect::<Vec<_>>(),
            "creep": creep_json(&self.creep),
            "gallbladder_creep": creep_json(&self.gallbladder_creep),
            "gallbladder": material_json(&self.gallbladder),
            "gallbladder_edge_m": self.gallbladder_edge_m,
            "liver": material_json(&self.liver),
            "held_out": self.held_out.iter().map(crate::held_out::CaseResult::to_json).collect::<Vec<_>>(),
            "seconds": self.seconds,
        })
    }

    /// A readable report.
    #[must_use]
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "calibration on the procedural liver: {} nodes, {} tets, {} surface nodes, mean edge {:.2} mm, L = {:.3} m",
            self.mesh[0], self.mesh[1], self.mesh[2], 1e3 * self.mean_edge_m, self.largest_dimension_m
        );
        for l in &self.loads {
            let _ = writeln!(
                s,
                "  load {:>4.1} % of L: F = {:.5} N, FEM u_max {:.2} mm",
                100.0 * l.fraction,
                l.force_n,
                1e3 * l.fem_max_displacement_m
            );
        }
        let _ = writeln!(
            s,
            "  first-guess stiffness scales s0 (method, pbd, msd) = {:.3?}",
            self.s0
        );
        let _ = writeln!(
            s,
            "\nstatic fit (E = mean surface distance to the FEM over L, averaged over the loads):"
        );
        for m in &self.models {
            let params: Vec<String> = m
                .parameters
                .iter()
                .zip(&m.factors)
                .map(|(n, f)| format!("{n} x{f:.3}"))
                .collect();
            let _ = writeln!(
                s,
                "  {:<6} E {:.3} % (start {:.3} %), {} evaluations, {:.0} s, settled {}: {}",
                m.name,
                100.0 * m.error,
                100.0 * m.start_error,
                m.evaluations,
                m.seconds,
                if m.settled { "yes" } else { "no" },
                params.join(", ")
            );
            for (l, p) in self.loads.iter().zip(&m.per_load) {
                let _ = writeln!(
                    s,
                    "         at {:>4.1} %: Q {:.4} m, mean {:.3} %, max {:.3} % of L",
                    100.0 * l.fraction,
                    p[0],
                    100.0 * p[1],
                    100.0 * p[2]
                );
            }
        }
        let _ = writeln!(
            s,
            "\nQ ratios (each model at its own fit; seed 0.54 / 0.41):"
        );
        for (k, l) in self.loads.iter().enumerate() {
            let _ = writeln!(
                s,
                "  at {:>4.1} %: method / pbd {:.3}, method / msd {:.3}",
                100.0 * l.fraction,
                self.q_ratio("pbd", k),
                self.q_ratio("msd", k)
            );
        }
        for (what, c, preset_b1) in [
            ("liver (calibrated law)", &self.creep, Material::liver().b1),
            (
                "gallbladder (preset law)",
                &self.gallbladder_creep,
                Material::gallbladder().b1,
            ),
        ] {
            let _ = writeln!(
                s,
                "\ncreep of one {what} spring against the Prony series (extension over the static extension, {:.3e} N):",
                c.force_n
            );
            let _ = writeln!(
                s,
                "  b1 only:      b1 = {:.5} N s/m: max error {:.3}, rms {:.3} (the preset's b1 {:.3}: max {:.3}, rms {:.3})",
                c.b1, c.max_error, c.rms_error, preset_b1, c.preset_errors[0], c.preset_errors[1]
            );
            let _ = writeln!(
                s,
                "  with Maxwell: b1 = {:.5} N s/m, k_m = {:.3} N/m, eta = {:.4} N s/m: max error {:.3}, rms {:.3}",
                c.maxwell[0], c.maxwell[1], c.maxwell[2], c.maxwell_errors[0], c.maxwell_errors[1]
            );
        }
        let l = &self.liver;
        let _ = writeln!(
            s,
            "\ncalibrated liver: k1 = {:.6e} N/m^3, k2 = {:.6e} N/m, volume compliance = {:.6e} 1/Pa, b1 = {:.6e} N s/m ({:.0} s in all)",
            l.k1,
            l.k2,
            l.volume_compliance.unwrap_or(f32::NAN),
            l.b1,
            self.seconds
        );
        let _ = writeln!(
            s,
            "calibrated gallbladder: the preset with b1 = {:.6e} N s/m (mean edge {:.2} mm)",
            self.gallbladder.b1,
            1e3 * self.gallbladder_edge_m
        );
        if !self.held_out.is_empty() {
            let _ = writeln!(
                s,
                "\nheld-out check of the fitted materials (loads and a mesh outside the fit):"
            );
            s.push_str(&crate::held_out::summary(&self.held_out, &|n| {
                self.models
                    .iter()
                    .find(|m| m.name == n)
                    .map_or(f64::NAN, |m| m.error)
            }));
        }
        s
    }
}

/// Mass-proportional damping rate (1/s) of the tissue runs of the physical-constants
/// fit ([`calibrate_tissue`]): the resolution study's
/// ([`crate::resolution::ResolutionConfig::mass_damping`]). The equilibrium does not
/// depend on it.
pub const TISSUE_MASS_DAMPING: f32 = 5.0;

/// Names of the physical-constants fit's parameters, in `factors` order.
pub const TISSUE_PARAMETERS: [&str; 2] = ["shear_modulus", "bulk_modulus"];

/// `base` with its small-strain shear and bulk moduli times `factors`
/// (`[f_μ, f_κ]`, missing ones 1) as [`Elasticity::ShearBulk`]; everything else
/// (the Prony series, density, damping, toe strain, mapping) is `base`'s. Only the
/// small-strain moduli enter the mapping, so `factors = [1, 1]` maps to the same
/// springs and volumes as `base`.
#[must_use]
pub fn tissue_with_factors(base: &Tissue, factors: &[f64]) -> Tissue {
    let f = |i: usize| factors.get(i).copied().unwrap_or(1.0);
    Tissue {
        elasticity: Elasticity::ShearBulk {
            shear: (base.elasticity.shear_modulus() * f(0)) as f32,
            bulk: (base.elasticity.bulk_modulus() * f(1)) as f32,
        },
        ..base.clone()
    }
}

/// The elastic part of `tissue` that the physical-constants fit settles against the
/// FEM: its Prony series removed (the FEM is elastic with the instantaneous
/// constants, and the Prony branches relax to the long-time modulus at equilibrium)
/// and a mass-proportional damping of [`TISSUE_MASS_DAMPING`], as in the resolution
/// study.
#[must_use]
pub fn elastic_tissue(tissue: &Tissue) -> Tissue {
    Tissue {
        prony: Vec::new(),
        mass_damping: TISSUE_MASS_DAMPING,
        ..tissue.clone()
    }
}

/// The physical-constants fit (`viscera calibrate --tissue`, see the
/// [module docs](self)): a [`Tissue`]'s shear and bulk moduli fitted to the FEM, and
/// the fitted tissue and the per-spring [`Material::liver_calibrated`] scored on a
/// mesh of another resolution.
#[derive(Clone, Debug, PartialEq)]
pub struct TissueFit {
    /// Nodes, tets and surface nodes of the fit's mesh.
    pub mesh: [usize; 3],
    /// Mean edge length of the fit's mesh (m).
    pub mean_edge_m: f64,
    /// Largest dimension `L` (m).
    pub largest_dimension_m: f64,
    /// The loads.
    pub loads: Vec<Load>,
    /// Parameter names ([`TISSUE_PARAMETERS`]), in `factors` order.
    pub parameters: Vec<&'static str>,
    /// The fitted factors on [`Tissue::liver`]'s shear and bulk moduli.
    pub factors: Vec<f64>,
    /// The fitted tissue: [`Tissue::liver`] with the fitted moduli
    /// ([`tissue_with_factors`]); its Prony series is kept (the fit ran its elastic
    /// part, [`elastic_tissue`]).
    pub tissue: Tissue,
    /// Fitted small-strain shear modulus `μ` (Pa).
    pub shear_modulus_pa: f64,
    /// Fitted bulk modulus `κ` (Pa).
    pub bulk_modulus_pa: f64,
    /// Fitted Young's modulus `E = 9κμ / (3κ + μ)` (Pa).
    pub young_modulus_pa: f64,
    /// Fitted Poisson's ratio `ν = (3κ − 2μ) / (2 (3κ + μ))`.
    pub poisson_ratio: f64,
    /// `E` (mean surface distance over `L`, averaged over the loads) of the fit.
    pub error: f64,
    /// `E` of the starting point ([`Tissue::liver`]'s moduli).
    pub start_error: f64,
    /// Per load: `Q` (m), mean and largest surface distance over `L`.
    pub per_load: Vec<[f64; 3]>,
    /// Objective evaluations (each one settling run per load).
    pub evaluations: usize,
    /// Whether every run of the fitted point settled.
    pub settled: bool,
    /// `E` of the per-spring [`Material::liver_calibrated`] on the same loads.
    pub spring_error: f64,
    /// Its per-load measures, as `per_load`.
    pub spring_per_load: Vec<[f64; 3]>,
    /// The held-out mesh ([`CalibrationConfig::held_out_nodes`], a 10 % downward
    /// load, [`crate::held_out::Case::held_out`]'s resolution case) with the models
    /// `tissue` (fitted), `liver` ([`Tissue::liver`], elastic), `method`
    /// ([`Material::liver_calibrated`]) and `method/edge` (it rescaled to the mesh's
    /// edge, [`crate::held_out::edge_scaled`]); `None` if skipped.
    pub held_out: Option<crate::held_out::CaseResult>,
    /// Wall time (s).
    pub seconds: f64,
}

/// The physical-constants fit's measures of `tissue` (its elastic part,
/// [`elastic_tissue`], mapped onto the mesh) against the FEM under each load of
/// `cfg`: per load `[Q (m), mean surface distance / L, largest / L]`, and whether
/// every run settled.
///
/// # Errors
/// A description of what failed: the configuration, the tissue, an FEM solve, or a
/// scene.
pub fn tissue_static_errors(
    cfg: &CalibrationConfig,
    tissue: &Tissue,
) -> Result<(Vec<[f64; 3]>, bool), String> {
    let t = elastic_tissue(tissue);
    t.check()
        .map_err(|(f, v, r)| format!("tissue: {f} = {v} {r}"))?;
    let settle = LiverConfig {
        nodes: cfg.nodes,
        verbose: false,
        ..cfg.settle.clone()
    };
    let setup = Setup::new(&settle)?;
    let mut loads = Vec::new();
    for &a in &cfg.loads {
        let c = LiverConfig {
            target_displacement: a,
            force: None,
            ..settle.clone()
        };
        let (force, shape, _) = liver_fem::fem_reference(&setup, &c)?;
        loads.push((force, shape));
    }
    let statics = Statics {
        setup: &setup,
        cfg: &settle,
        loads,
    };
    let s = statics.score_body(&BodyMaterial::Tissue(t))?;
    Ok((s.per_load, s.settled))
}

/// Runs the physical-constants fit (see the [module docs](self)): Nelder–Mead over
/// `ln f_μ`, `ln f_κ` from [`Tissue::liver`]'s moduli, on `cfg`'s mesh, loads,
/// settling and iterations, then the held-out mesh of `cfg.held_out_nodes` nodes.
///
/// # Errors
/// A description of what failed: the configuration, an FEM solve, or a scene.
pub fn calibrate_tissue(cfg: &CalibrationConfig) -> Result<TissueFit, String> {
    let start = Instant::now();
    if cfg.loads.is_empty()
        || cfg
            .loads
            .iter()
            .any(|a| !(a.is_finite() && *a > 0.0 && *a < 0.5))
    {
        return Err("loads must be fractions in (0, 0.5)".into());
    }
    let settle = LiverConfig {
        nodes: cfg.nodes,
        verbose: false,
        ..cfg.settle.clone()
    };
    let setup = Setup::new(&settle)?;
    let mut loads = Vec::new();
    let mut shapes = Vec::new();
    for &a in &cfg.loads {
        let c = LiverConfig {
            target_displacement: a,
            force: None,
            ..settle.clone()
        };
        let (force, shape, fem) = liver_fem::fem_reference(&setup, &c)?;
        if cfg.verbose {
            eprintln!(
                "FEM at {:.0} %: F = {force:.5} N, u_max {:.2} mm ({}; {:.1} s)",
                100.0 * a,
                1e3 * fem.max_displacement_m,
                fem.material,
                fem.seconds
            );
        }
        loads.push(Load {
            fraction: a,
            force_n: force,
            fem_max_displacement_m: fem.max_displacement_m,
        });
        shapes.push((force, shape));
    }
    let statics = Statics {
        setup: &setup,
        cfg: &settle,
        loads: shapes,
    };
    let base = Tissue::liver();
    let f = |x: &[f64]| -> Result<f64, String> {
        let factors: Vec<f64> = x.iter().map(|v| v.exp()).collect();
        let t = elastic_tissue(&tissue_with_factors(&base, &factors));
        // Outside what springs and volumes can carry (κ < 5μ/3): scored as a model
        // that moved the whole organ, like a run that blew up.
        if t.check().is_err() {
            return Ok(1.0);
        }
        let s = statics.score_body(&BodyMaterial::Tissue(t))?;
        if cfg.verbose {
            eprintln!("  tissue {factors:?}: E = {:.5}", s.error);
        }
        Ok(s.error)
    };
    let x0 = vec![0.0; TISSUE_PARAMETERS.len()];
    let start_error = f(&x0)?;
    let (x, _, evaluations) = nelder_mead(&f, &x0, std::f64::consts::LN_2, cfg.max_iterations)?;
    let factors: Vec<f64> = x.iter().map(|v| v.exp()).collect();
    let tissue = tissue_with_factors(&base, &factors);
    let s = statics.score_body(&BodyMaterial::Tissue(elastic_tissue(&tissue)))?;
    let spring = statics.score(&Material::liver_calibrated())?;
    let held_out = if cfg.held_out_nodes > 0 {
        let case = crate::held_out::Case::held_out(cfg.nodes, cfg.held_out_nodes)
            .into_iter()
            .rfind(|c| c.nodes == cfg.held_out_nodes)
            .ok_or("no held-out resolution case")?;
        let fit_edge = setup.mean_edge;
        let fitted = elastic_tissue(&tissue);
        let liver = elastic_tissue(&Tissue::liver());
        Some(crate::held_out::score_case_with(
            &case,
            cfg.verbose,
            &|case_setup, case_settle| {
                let spring = |m: Material| {
                    BodyMaterial::Springs(Material {
                        b0: case_settle.node_damping,
                        b1: case_settle.spring_damping,
                        ..m
                    })
                };
                let calibrated = Material::liver_calibrated();
                vec![
                    ("tissue", BodyMaterial::Tissue(fitted.clone())),
                    ("liver", BodyMaterial::Tissue(liver.clone())),
                    ("method", spring(calibrated)),
                    (
                        crate::held_out::EDGE_SCALED,
                        spring(crate::held_out::edge_scaled(
                            &calibrated,
                            case_setup.mean_edge / fit_edge,
                        )),
                    ),
                ]
            },
        )?)
    } else {
        None
    };
    let e = &tissue.elasticity;
    Ok(TissueFit {
        mesh: [
            setup.mesh.positions.len(),
            setup.mesh.tets.len(),
            setup.surface.len(),
        ],
        mean_edge_m: setup.mean_edge,
        largest_dimension_m: setup.largest,
        loads,
        parameters: TISSUE_PARAMETERS.to_vec(),
        shear_modulus_pa: e.shear_modulus(),
        bulk_modulus_pa: e.bulk_modulus(),
        young_modulus_pa: e.young_modulus(),
        poisson_ratio: e.poisson_ratio(),
        factors,
        tissue,
        error: s.error,
        start_error,
        per_load: s.per_load,
        evaluations: evaluations + 2,
        settled: s.settled,
        spring_error: spring.error,
        spring_per_load: spring.per_load,
        held_out,
        seconds: start.elapsed().as_secs_f64(),
    })
}

impl TissueFit {
    /// Everything as one JSON object.
    #[must_use]
    pub fn to_json(&self) -> Value {
        let per_load = |v: &[[f64; 3]]| {
            v.iter()
                .map(|p| json!({"q_m": p[0], "mean_rel": p[1], "max_rel": p[2]}))
                .collect::<Vec<_>>()
        };
        let base = Tissue::liver().elasticity;
        json!({
            "mesh": {"nodes": self.mesh[0], "tets": self.mesh[1], "surface_nodes": self.mesh[2],
                     "mean_edge_m": self.mean_edge_m, "largest_dimension_m": self.largest_dimension_m},
            "loads": self.loads.iter().map(|l| json!({
                "fraction": l.fraction, "force_n": l.force_n,
                "fem_max_displacement_m": l.fem_max_displacement_m})).collect::<Vec<_>>(),
            "parameters": self.parameters,
            "factors": self.factors,
            "base": {"shear_modulus_pa": base.shear_modulus(), "bulk_modulus_pa": base.bulk_modulus(),
                     "young_modulus_pa": base.young_modulus(), "poisson_ratio": base.poisson_ratio()},
            "fitted": {"shear_modulus_pa": self.shear_modulus_pa, "bulk_modulus_pa": self.bulk_modulus_pa,
                       "young_modulus_pa": self.young_modulus_pa, "poisson_ratio": self.poisson_ratio},
            "error": self.error,
            "start_error": self.start_error,
            "per_load": per_load(&self.per_load),
            "evaluations": self.evaluations,
            "settled": self.settled,
            "liver_calibrated_error": self.spring_error,
            "liver_calibrated_per_load": per_load(&self.spring_per_load),
            "held_out": self.held_out.as_ref().map(crate::held_out::CaseResult::to_json),
            "seconds": self.seconds,
        })
    }

    /// A readable report.
    #[must_use]
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "physical-constants fit on the procedural liver: {} nodes, {} tets, {} surface nodes, mean edge {:.2} mm, L = {:.3} m",
            self.mesh[0], self.mesh[1], self.mesh[2], 1e3 * self.mean_edge_m, self.largest_dimension_m
        );
        for l in &self.loads {
            let _ = writeln!(
                s,
                "  load {:>4.1} % of L: F = {:.5} N, FEM u_max {:.2} mm",
                100.0 * l.fraction,
                l.force_n,
                1e3 * l.fem_max_displacement_m
            );
        }
        let b = Tissue::liver().elasticity;
        let _ = writeln!(
            s,
            "\nstart, Tissue::liver(): mu = {:.2} Pa, kappa = {:.1} Pa, E = {:.2} Pa, nu = {:.4}",
            b.shear_modulus(),
            b.bulk_modulus(),
            b.young_modulus(),
            b.poisson_ratio()
        );
        let _ = writeln!(
            s,
            "fitted tissue:         mu = {:.2} Pa, kappa = {:.1} Pa, E = {:.2} Pa, nu = {:.4} (factors mu x{:.4}, kappa x{:.4})",
            self.shear_modulus_pa,
            self.bulk_modulus_pa,
            self.young_modulus_pa,
            self.poisson_ratio,
            self.factors.first().copied().unwrap_or(f64::NAN),
            self.factors.get(1).copied().unwrap_or(f64::NAN)
        );
        let _ = writeln!(
            s,
            "\nstatic fit (E = mean surface distance to the FEM over L, averaged over the loads):"
        );
        let _ = writeln!(
            s,
            "  tissue E {:.3} % (start {:.3} %), {} evaluations, settled {}",
            100.0 * self.error,
            100.0 * self.start_error,
            self.evaluations,
            if self.settled { "yes" } else { "no" }
        );
        for (what, e, per) in [
            ("tissue", self.error, &self.per_load),
            (
                "Material::liver_calibrated",
                self.spring_error,
                &self.spring_per_load,
            ),
        ] {
            let _ = writeln!(s, "  {what}: E {:.3} %", 100.0 * e);
            for (l, p) in self.loads.iter().zip(per) {
                let _ = writeln!(
                    s,
                    "         at {:>4.1} %: Q {:.4} m, mean {:.3} %, max {:.3} % of L",
                    100.0 * l.fraction,
                    p[0],
                    100.0 * p[1],
                    100.0 * p[2]
                );
            }
        }
        if let Some(c) = &self.held_out {
            let _ = writeln!(
                s,
                "\nheld-out resolution: {} nodes (mean edge {:.2} mm), FEM u_max {:.2} mm = {:.2} % of L at F = {:.5} N",
                c.mesh[0],
                1e3 * c.mean_edge_m,
                1e3 * c.fem_max_displacement_m,
                100.0 * c.fem_max_displacement_m / c.largest_dimension_m,
                c.force_n
            );
            for sc in &c.scores {
                let _ = writeln!(
                    s,
                    "  {:<12} E {:.3} %, max {:.3} % of L, u_max / FEM's {:.3}{}",
                    sc.model,
                    100.0 * sc.mean_rel,
                    100.0 * sc.max_rel,
                    sc.displacement_ratio,
                    if sc.settled { "" } else { ", not settled" }
                );
            }
        }
        let _ = writeln!(s, "({:.0} s in all)", self.seconds);
        s
    }
}
