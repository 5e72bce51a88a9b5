//! The calibration checked on loads and a mesh it was not fitted to.
//!
//! [`crate::calibrate`] fits each model's parameters to the FEM liver of about 650
//! nodes under three downward loads (5, 10 and 15 % of the organ's largest dimension
//! `L`) and reports its error `E` on those same three. This module scores the fitted
//! parameters, unchanged, on cases outside the fit:
//!
//! | case | mesh | load (FEM largest displacement / `L`) | direction |
//! |---|---|---|---|
//! | `fit 5 %`, `fit 10 %`, `fit 15 %` | 650 nodes | 5, 10, 15 % | `−z` (the fit itself, rescored) |
//! | `magnitude 12 %` | 650 nodes | 12 % (between the fit's loads) | `−z` |
//! | `magnitude 20 %` | 650 nodes | 20 % (past them) | `−z` |
//! | `sideways` | 650 nodes | 10 % | `+y` |
//! | `oblique` | 650 nodes | 10 % | `(+x − z) / √2` (outward along the organ's long axis and down) |
//! | `resolution 2000` | 2000 nodes | 10 % | `−z` |
//!
//! Everything else is the fit's set-up ([`CalibrationConfig::default`]'s settling
//! settings, the same supports, the same loaded tip): for each case the FEM force along
//! the case's direction is searched so that the Mooney–Rivlin FEM's largest
//! displacement is the case's fraction of `L`, each model settles under that force
//! from rest, and its error is the fit's measure, the mean distance of the surface
//! nodes from their FEM positions over `L`.
//!
//! The models are the fit's three at their fitted parameters ([`fitted_materials`]):
//! `method` is the shipped [`Material::liver_calibrated`]; `pbd` and `msd` are not
//! shipped, so they are rebuilt as the fit builds them, each model's preset at its
//! first-guess stiffness scale `s0` ([`first_guess_scales`], recomputed: the runs are
//! deterministic) times the factors the calibration printed
//! ([`PBD_FACTORS`], [`MSD_FACTORS`], three significant digits).
//!
//! A spring of the method stands for the tissue around one edge, so on a mesh of
//! another resolution the same `k1`, `k2` are a different tissue: the `resolution`
//! case measures how far off that is, it does not expect the fit to hold there.

use std::time::Instant;

use serde_json::{json, Value};
use viscera::{BodyMaterial, Material};
use viscera_fem::MooneyRivlin;

use crate::calibrate::{apply_factors, CalibrationConfig};
use crate::liver_fem::{self, Config as LiverConfig, Setup, Variant, DOWN};

/// The `pbd` fit's factors (edge stiffness, tet-volume compliance) on its base, as the
/// calibration of 2026-12-12 printed them (docs/calibration.md).
pub const PBD_FACTORS: [f64; 2] = [1.28, 2.39];

/// The `msd` fit's factors (`k1`, `k2`) on its base, as the calibration of 2026-12-12
/// printed them (docs/calibration.md).
pub const MSD_FACTORS: [f64; 2] = [1.39, 0.356];

/// One case: a mesh, a load and its direction.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Short name.
    pub name: String,
    /// Whether the fit used this case (it is then the fit's own error, rescored).
    pub in_fit: bool,
    /// Requested node count of the procedural liver.
    pub nodes: usize,
    /// FEM largest displacement the force search aims at, over `L`.
    pub fraction: f64,
    /// Unit load direction.
    pub direction: [f64; 3],
}

impl Case {
    /// A case; `direction` is normalised.
    ///
    /// # Errors
    /// A fraction outside (0, 0.5), a direction that is zero or not finite, or fewer
    /// than 20 nodes.
    pub fn new(
        name: &str,
        in_fit: bool,
        nodes: usize,
        fraction: f64,
        direction: [f64; 3],
    ) -> Result<Self, String> {
        if !(fraction.is_finite() && fraction > 0.0 && fraction < 0.5) {
            return Err(format!(
                "case {name}: load fraction {fraction} must be in (0, 0.5)"
            ));
        }
        let n = direction.iter().map(|d| d * d).sum::<f64>().sqrt();
        if !(n.is_finite() && n > 0.0) {
            return Err(format!(
                "case {name}: load direction {direction:?} must be finite and non-zero"
            ));
        }
        if nodes < 20 {
            return Err(format!(
                "case {name}: {nodes} nodes, at least 20 are needed"
            ));
        }
        Ok(Self {
            name: name.to_string(),
            in_fit,
            nodes,
            fraction,
            direction: direction.map(|d| d / n),
        })
    }

    /// The fit's cases and the held-out ones of the [module docs](self).
    #[must_use]
    pub fn standard() -> Vec<Self> {
        let fit = CalibrationConfig::default();
        let mut cases: Vec<Self> = fit
            .loads
            .iter()
            .map(|&a| Self {
                name: format!("fit {:.0} %", 100.0 * a),
                in_fit: true,
                nodes: fit.nodes,
                fraction: a,
                direction: DOWN,
            })
            .collect();
        cases.extend(Self::held_out(fit.nodes, fit.held_out_nodes));
        cases
    }

    /// The held-out cases of the [module docs](self) for a fit on `nodes` nodes: a 12
    /// and a 20 % load, a sideways and an oblique one on that mesh, and a downward 10 %
    /// load on a mesh of `other_nodes` nodes.
    #[must_use]
    pub fn held_out(nodes: usize, other_nodes: usize) -> Vec<Self> {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let held = |name: &str, nodes, fraction, direction| Self {
            name: name.to_string(),
            in_fit: false,
            nodes,
            fraction,
            direction,
        };
        vec![
            held("magnitude 12 %", nodes, 0.12, DOWN),
            held("magnitude 20 %", nodes, 0.20, DOWN),
            held("sideways", nodes, 0.10, [0.0, 1.0, 0.0]),
            held("oblique", nodes, 0.10, [s, 0.0, -s]),
            held(
                &format!("resolution {other_nodes}"),
                other_nodes,
                0.10,
                DOWN,
            ),
        ]
    }
}

/// One model's score on one case.
#[derive(Clone, Debug, PartialEq)]
pub struct Score {
    /// `method`, `pbd` or `msd`.
    pub model: &'static str,
    /// The seed's `Q`: the sum of the surface nodes' distances to the FEM (m).
    pub q_m: f64,
    /// Mean surface distance over `L` (the fit's `E` for one load).
    pub mean_rel: f64,
    /// Largest surface distance over `L`.
    pub max_rel: f64,
    /// The model's largest node displacement over the FEM's (1: as stiff as the FEM
    /// at the most displaced node; above 1: softer).
    pub displacement_ratio: f64,
    /// Whether the run settled (and stayed finite).
    pub settled: bool,
    /// Frames run.
    pub frames: usize,
}

/// One case's FEM reference and the models' scores.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// Nodes, tets and surface nodes of the mesh.
    pub mesh: [usize; 3],
    /// Mean edge length (m).
    pub mean_edge_m: f64,
    /// Largest dimension `L` (m).
    pub largest_dimension_m: f64,
    /// The FEM force found (N).
    pub force_n: f64,
    /// The FEM's largest displacement (m).
    pub fem_max_displacement_m: f64,
    /// The FEM's mean displacement of the loaded nodes (m): the direction the tip
    /// moved in.
    pub fem_tip_displacement_m: [f64; 3],
    /// The FEM material used (Mooney–Rivlin, or the neo-Hookean fallback).
    pub fem_material: String,
    /// The undeformed shape's mean surface distance from the FEM's over `L`: what a
    /// model that did not move would score.
    pub rest_mean_rel: f64,
    /// One score per model.
    pub scores: Vec<Score>,
    /// Wall time (s).
    pub seconds: f64,
}

impl CaseResult {
    /// The case, its FEM reference and the scores as one JSON object.
    #[must_use]
    pub fn to_json(&self) -> Value {
        let c = self;
        json!({
            "name": c.case.name, "in_fit": c.case.in_fit,
            "nodes": c.mesh[0], "tets": c.mesh[1], "surface_nodes": c.mesh[2],
            "mean_edge_m": c.mean_edge_m, "largest_dimension_m": c.largest_dimension_m,
            "fraction": c.case.fraction, "direction": c.case.direction,
            "force_n": c.force_n, "fem_max_displacement_m": c.fem_max_displacement_m,
            "fem_tip_displacement_m": c.fem_tip_displacement_m,
            "fem_material": c.fem_material, "rest_mean_rel": c.rest_mean_rel,
            "scores": c.scores.iter().map(|s| json!({
                "model": s.model, "q_m": s.q_m, "mean_rel": s.mean_rel,
                "max_rel": s.max_rel, "displacement_ratio": s.displacement_ratio,
                "settled": s.settled, "frames": s.frames,
            })).collect::<Vec<_>>(),
            "seconds": c.seconds,
        })
    }

    /// The score of `model`, if it ran.
    #[must_use]
    pub fn score(&self, model: &str) -> Option<&Score> {
        self.scores.iter().find(|s| s.model == model)
    }
}

/// Everything the held-out check measured.
#[derive(Clone, Debug, PartialEq)]
pub struct HeldOut {
    /// The first-guess scales `s0` of `pbd` and `msd` on the fit's mesh.
    pub s0: [f64; 2],
    /// The fit mesh's mean edge (m).
    pub fit_edge_m: f64,
    /// The models and their materials.
    pub models: Vec<(&'static str, Material)>,
    /// One result per case.
    pub cases: Vec<CaseResult>,
    /// Wall time (s).
    pub seconds: f64,
}

/// The settling settings of the fit on a mesh of `nodes` nodes.
fn settle_config(nodes: usize) -> LiverConfig {
    LiverConfig {
        nodes,
        verbose: false,
        ..CalibrationConfig::default().settle
    }
}

/// The first-guess stiffness scales `s0` of `pbd` and `msd` that
/// [`crate::calibrate::calibrate`] starts from on the default (650-node) fit: each
/// preset settled under the FEM force of the middle fit load (10 %), and the scale
/// that would bring its largest displacement to the FEM's ([`Variant::first_guess`]);
/// and the fit mesh's mean edge (m).
///
/// # Errors
/// A description of what failed (an FEM solve or a scene).
pub fn first_guess_scales() -> Result<([f64; 2], f64), String> {
    let fit = CalibrationConfig::default();
    let settle = settle_config(fit.nodes);
    let setup = Setup::new(&settle)?;
    let mid = fit.loads[fit.loads.len() / 2];
    let c = LiverConfig {
        target_displacement: mid,
        force: None,
        ..settle.clone()
    };
    let (force, _, fem) = liver_fem::fem_reference(&setup, &c)?;
    let rest = setup.rest();
    let mut out = [0.0; 2];
    for (k, v) in [Variant::Pbd, Variant::Msd].into_iter().enumerate() {
        let run = liver_fem::settle(&setup, &settle, &v.preset(), force)?;
        let u = run
            .positions
            .iter()
            .zip(&rest)
            .map(|(p, r)| {
                ((p[0] - r[0]).powi(2) + (p[1] - r[1]).powi(2) + (p[2] - r[2]).powi(2)).sqrt()
            })
            .fold(0.0, f64::max);
        out[k] = v.first_guess(u, fem.max_displacement_m).exp();
    }
    Ok((out, setup.mean_edge))
}

/// The three models at their fitted parameters: the shipped
/// [`Material::liver_calibrated`] for `method`; for `pbd` and `msd` the preset at the
/// scale `s0` (`[pbd, msd]`, from [`first_guess_scales`]) with the tet volumes at the
/// FEM's bulk modulus, times [`PBD_FACTORS`] and [`MSD_FACTORS`], as the fit builds
/// them.
#[must_use]
pub fn fitted_materials(s0: [f64; 2]) -> Vec<(&'static str, Material)> {
    let kappa = MooneyRivlin::liver_default().bulk_modulus();
    vec![
        ("method", Material::liver_calibrated()),
        (
            "pbd",
            apply_factors(
                Variant::Pbd,
                &Variant::Pbd.scaled(s0[0], kappa),
                &PBD_FACTORS,
            ),
        ),
        (
            "msd",
            apply_factors(
                Variant::Msd,
                &Variant::Msd.scaled(s0[1], kappa),
                &MSD_FACTORS,
            ),
        ),
    ]
}

/// The name of the method's material rescaled to a mesh's edge ([`edge_scaled`]).
pub const EDGE_SCALED: &str = "method/edge";

/// `m` with its springs rescaled for a mesh whose mean edge is `ratio` times the
/// calibration mesh's, so that a lattice of such springs keeps its modulus: a spring of
/// rest length `l` at strain `ε` carries a stress of about `f / l²` with `f = k2 l ε`
/// on the linear branch and `k1 l³ ε³` on the cubic one, so the same tissue needs
/// `k2 ∝ l` and `k1 ∝ 1 / l` (which keeps the crossover strain `e* / l`). The
/// tet-volume compliance is per unit volume already and is kept.
#[must_use]
pub fn edge_scaled(m: &Material, ratio: f64) -> Material {
    Material {
        k1: (f64::from(m.k1) / ratio) as f32,
        k2: (f64::from(m.k2) * ratio) as f32,
        ..*m
    }
}

/// Scores each of `models` on `case` against the FEM (see the [module docs](self)).
/// With `fit_edge_m` (the calibration mesh's mean edge, m) and a case mesh whose mean
/// edge differs from it by more than 1 %, the `method` material rescaled to the case's
/// edge ([`edge_scaled`]) is scored too, as [`EDGE_SCALED`].
///
/// # Errors
/// A description of what failed: the case, an FEM solve or a scene.
pub fn score_case(
    case: &Case,
    models: &[(&'static str, Material)],
    fit_edge_m: Option<f64>,
    verbose: bool,
) -> Result<CaseResult, String> {
    score_case_with(case, verbose, &|setup, settle| {
        let mut models = models.to_vec();
        if let Some(l_fit) = fit_edge_m {
            let r = setup.mean_edge / l_fit;
            if (r - 1.0).abs() > 0.01 {
                if let Some((_, m)) = models.iter().find(|(n, _)| *n == "method") {
                    let scaled = edge_scaled(m, r);
                    models.push((EDGE_SCALED, scaled));
                }
            }
        }
        // The settling's damping, as `liver_fem::settle_along` sets it.
        models
            .into_iter()
            .map(|(n, m)| {
                (
                    n,
                    BodyMaterial::Springs(Material {
                        b0: settle.node_damping,
                        b1: settle.spring_damping,
                        ..m
                    }),
                )
            })
            .collect()
    })
}

/// What [`score_case_with`] settles on a case: given the case's mesh and settling
/// settings, the named body materials.
pub type CaseModels<'a> = dyn Fn(&Setup, &LiverConfig) -> Vec<(&'static str, BodyMaterial)> + 'a;

/// [`score_case`] of body materials made per case mesh: `models(setup, settle)` gives
/// the named materials to settle on the case's mesh, as they are (a [`Material`]'s
/// damping is not replaced by the settling's here; a [`viscera::Tissue`] is mapped
/// onto the mesh by the builder).
///
/// # Errors
/// A description of what failed: the case, an FEM solve or a scene.
pub fn score_case_with(
    case: &Case,
    verbose: bool,
    models: &CaseModels<'_>,
) -> Result<CaseResult, String> {
    let t = Instant::now();
    let case = Case::new(
        &case.name,
        case.in_fit,
        case.nodes,
        case.fraction,
        case.direction,
    )?;
    let settle = settle_config(case.nodes);
    let setup = Setup::new(&settle)?;
    let c = LiverConfig {
        target_displacement: case.fraction,
        force: None,
        ..settle.clone()
    };
    let (force, shape, fem) = liver_fem::fem_reference_along(&setup, &c, case.direction)
        .map_err(|e| format!("case {}: {e}", case.name))?;
    if verbose {
        eprintln!(
            "{}: {} nodes, FEM F = {force:.5} N, u_max {:.2} mm ({:.1} s)",
            case.name,
            setup.mesh.positions.len(),
            1e3 * fem.max_displacement_m,
            fem.seconds
        );
    }
    let l = setup.largest;
    let rest = setup.rest();
    let disp = |p: &[f64; 3], r: &[f64; 3]| [p[0] - r[0], p[1] - r[1], p[2] - r[2]];
    let norm = |d: [f64; 3]| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let u_max = |x: &[[f64; 3]]| {
        x.iter()
            .zip(&rest)
            .map(|(p, r)| norm(disp(p, r)))
            .fold(0.0, f64::max)
    };
    let mut tip = [0.0; 3];
    for &i in &setup.loaded {
        let d = disp(&shape[i as usize], &rest[i as usize]);
        for a in 0..3 {
            tip[a] += d[a] / setup.loaded.len() as f64;
        }
    }
    let rest_mean_rel = setup.measure(&rest, &shape).1 / l;
    let models = models(&setup, &settle);
    let mut scores = Vec::with_capacity(models.len());
    for (name, m) in &models {
        let run = liver_fem::settle_body(&setup, &settle, m.clone(), force, case.direction)
            .map_err(|e| format!("case {}, model {name}: {e}", case.name))?;
        let (q, mean, max) = if run.finite {
            setup.measure(&run.positions, &shape)
        } else {
            (f64::INFINITY, f64::INFINITY, f64::INFINITY)
        };
        let s = Score {
            model: name,
            q_m: q,
            mean_rel: mean / l,
            max_rel: max / l,
            displacement_ratio: if run.finite {
                u_max(&run.positions) / fem.max_displacement_m
            } else {
                f64::INFINITY
            },
            settled: run.settled && run.finite,
            frames: run.frames,
        };
        if verbose {
            eprintln!(
                "  {name}: mean {:.3} %, max {:.3} % of L, u_max / FEM's {:.3}, {} frames, settled {}",
                100.0 * s.mean_rel,
                100.0 * s.max_rel,
                s.displacement_ratio,
                s.frames,
                s.settled
            );
        }
        scores.push(s);
    }
    Ok(CaseResult {
        mesh: [
            setup.mesh.positions.len(),
            setup.mesh.tets.len(),
            setup.surface.len(),
        ],
        mean_edge_m: setup.mean_edge,
        largest_dimension_m: l,
        force_n: force,
        fem_max_displacement_m: fem.max_displacement_m,
        fem_tip_displacement_m: tip,
        fem_material: fem.material,
        rest_mean_rel,
        case,
        scores,
        seconds: t.elapsed().as_secs_f64(),
    })
}

/// Runs the held-out check on `cases` (see the [module docs](self)).
///
/// # Errors
/// A description of what failed: a case, an FEM solve or a scene.
pub fn held_out(cases: &[Case], verbose: bool) -> Result<HeldOut, String> {
    let t = Instant::now();
    if cases.is_empty() {
        return Err("no held-out cases".into());
    }
    let (s0, fit_edge) = first_guess_scales()?;
    if verbose {
        eprintln!("s0: pbd {:.4}, msd {:.4}", s0[0], s0[1]);
    }
    let models = fitted_materials(s0);
    let mut results = Vec::with_capacity(cases.len());
    for c in cases {
        results.push(score_case(c, &models, Some(fit_edge), verbose)?);
    }
    Ok(HeldOut {
        s0,
        fit_edge_m: fit_edge,
        models,
        cases: results,
        seconds: t.elapsed().as_secs_f64(),
    })
}

impl HeldOut {
    /// `model`'s mean error over the cases the fit used (its fit error `E`); NaN if
    /// there are none.
    #[must_use]
    pub fn fit_error(&self, model: &str) -> f64 {
        let v: Vec<f64> = self
            .cases
            .iter()
            .filter(|c| c.case.in_fit)
            .filter_map(|c| c.score(model).map(|s| s.mean_rel))
            .collect();
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    }

    /// Everything as one JSON object.
    #[must_use]
    pub fn to_json(&self) -> Value {
        json!({
            "s0": {"pbd": self.s0[0], "msd": self.s0[1]},
            "fit_mean_edge_m": self.fit_edge_m,
            "models": self.models.iter().map(|(n, m)| json!({
                "name": n, "k1": m.k1, "k2": m.k2, "springs": m.springs,
                "edge_compliance": m.strain_limit.map(|l| l.compliance),
                "volume_compliance": m.volume_compliance,
            })).collect::<Vec<_>>(),
            "fit_error": self.models.iter().map(|(n, _)| json!({
                "model": n, "mean_rel": self.fit_error(n)})).collect::<Vec<_>>(),
            "cases": self.cases.iter().map(CaseResult::to_json).collect::<Vec<_>>(),
            "seconds": self.seconds,
        })
    }

    /// A readable report: each case's FEM load and every model's errors, then `E` of
    /// each model by case beside its fit error.
    #[must_use]
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "held-out check: the fitted parameters, unchanged, against the Mooney-Rivlin FEM"
        );
        let _ = writeln!(
            s,
            "  (pbd and msd rebuilt from s0 = {:.4} / {:.4} and the calibration's printed factors; fit mesh mean edge {:.2} mm)",
            self.s0[0],
            self.s0[1],
            1e3 * self.fit_edge_m
        );
        let mut names: Vec<&str> = Vec::new();
        for c in &self.cases {
            for sc in &c.scores {
                if !names.contains(&sc.model) {
                    names.push(sc.model);
                }
            }
        }
        for c in &self.cases {
            let d = c.case.direction;
            let _ = writeln!(
                s,
                "\n{}{}: {} nodes (mean edge {:.2} mm, L = {:.4} m), load along ({:.3}, {:.3}, {:.3}): F = {:.5} N, FEM u_max {:.2} mm = {:.2} % of L, rest shape {:.3} % from the FEM",
                c.case.name,
                if c.case.in_fit { " (in the fit)" } else { " (held out)" },
                c.mesh[0],
                1e3 * c.mean_edge_m,
                c.largest_dimension_m,
                d[0],
                d[1],
                d[2],
                c.force_n,
                1e3 * c.fem_max_displacement_m,
                100.0 * c.fem_max_displacement_m / c.largest_dimension_m,
                100.0 * c.rest_mean_rel
            );
            for sc in &c.scores {
                let _ = writeln!(
                    s,
                    "  {:<12} E {:.3} %, max {:.3} % of L, Q {:.4} m, u_max / FEM's {:.3}, {} frames{}",
                    sc.model,
                    100.0 * sc.mean_rel,
                    100.0 * sc.max_rel,
                    sc.q_m,
                    sc.displacement_ratio,
                    sc.frames,
                    if sc.settled { "" } else { ", not settled" }
                );
            }
        }
        s.push_str(&summary(&self.cases, &|n| self.fit_error(n)));
        let _ = writeln!(s, "({:.0} s in all)", self.seconds);
        s
    }
}

/// The table of `E` (mean surface distance over `L`, %) by case and model, with each
/// model's `fit_error` (NaN: none) in the last row.
#[must_use]
pub fn summary(cases: &[CaseResult], fit_error: &dyn Fn(&str) -> f64) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let mut names: Vec<&str> = Vec::new();
    for c in cases {
        for sc in &c.scores {
            if !names.contains(&sc.model) {
                names.push(sc.model);
            }
        }
    }
    let _ = write!(
        s,
        "\nE (mean surface distance / L, %) by case\n  {:<28}",
        "case"
    );
    for n in &names {
        let _ = write!(s, " {n:>12}");
    }
    let _ = writeln!(s);
    let cell = |v: Option<f64>| match v {
        Some(v) if v.is_finite() => format!(" {:>12.3}", 100.0 * v),
        Some(_) => format!(" {:>12}", "inf"),
        None => format!(" {:>12}", "-"),
    };
    for c in cases {
        let name = format!(
            "{}{}",
            c.case.name,
            if c.case.in_fit { "" } else { " (held out)" }
        );
        let _ = write!(s, "  {name:<28}");
        for n in &names {
            s.push_str(&cell(c.score(n).map(|x| x.mean_rel)));
        }
        let _ = writeln!(s);
    }
    let _ = write!(s, "  {:<28}", "fit error E");
    for n in &names {
        let e = fit_error(n);
        s.push_str(&cell(e.is_finite().then_some(e)));
    }
    let _ = writeln!(s);
    s
}
