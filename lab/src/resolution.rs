//! The resolution study: does a material mean the same organ at every mesh size?
//!
//! The procedural liver ([`viscera::geometry::procedural::liver`]) is built at several
//! node counts (default about 650, 2.5k and 10k). Supports and load are those of
//! [`crate::liver_fem`]: the right part (rest `x` in the lowest 25 % of the extent)
//! fixed, the left tip (the highest 20 %) sharing one total force along `−z`, no
//! gravity. The force is found once, at the coarsest mesh, so that the FEM's largest
//! displacement is [`ResolutionConfig::target_displacement`] (10 %) of the organ's
//! largest dimension, and the same total force is applied at every resolution.
//!
//! Per resolution: the FEM reference (`viscera-fem`, the seed's Mooney–Rivlin liver,
//! `κ = 37.78 kPa`, on the same mesh) and viscera settled (as
//! [`crate::liver_fem`] settles: smooth ramp, windowed drift criterion) with
//!
//! - [`Tissue::liver`], elastic part only (its Prony series removed: the FEM
//!   reference is elastic with the instantaneous constants, and the series would only
//!   slow the settling), mass-proportional damping [`ResolutionConfig::mass_damping`];
//! - [`Material::liver_calibrated`], today's per-spring constants fitted at 650 nodes,
//!   the config's node damping, dashpots off.
//!
//! Both run in [`SpringMode::Constraint`] at the config's substeps and iterations. Each
//! row reports the largest nodal displacement of each, its relative error against the
//! FEM, and the spread across resolutions, `max/min − 1` of the largest displacements.

use std::time::Instant;

use serde_json::{json, Value};
use viscera::{BodyMaterial, Material, SpringMode, Tissue};

use crate::liver_fem::{self, max_norm, Config, Setup, DOWN};

/// Settings of the study.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolutionConfig {
    /// Requested node counts, coarsest first (the force is set at the first).
    pub nodes: Vec<usize>,
    /// FEM largest displacement at the first resolution over the organ's largest
    /// dimension.
    pub target_displacement: f64,
    /// How the tissue's spring constants are made from the tets.
    pub mapping: viscera::SpringMapping,
    /// Diagnostic: `Some(ν)` replaces the liver by a compressible tissue
    /// (`Elasticity::Young` with the liver's `μ0` and Poisson's ratio `ν`) and the
    /// reference by the neo-Hookean FEM of the same moduli (the force is still set by
    /// the Mooney–Rivlin search at the coarsest mesh).
    pub poisson: Option<f64>,
    /// Meshes above this node count get no FEM solve (their FEM columns are NaN);
    /// the force still comes from the first mesh's.
    pub fem_max_nodes: usize,
    /// Mass-proportional damping rate (1/s) of the tissue runs (the equilibrium does
    /// not depend on it).
    pub mass_damping: f32,
    /// The comparison's settings (supports, settling, substeps, iterations, FEM load
    /// steps); its `nodes` and `force` are set per resolution.
    pub base: Config,
}

impl Default for ResolutionConfig {
    fn default() -> Self {
        Self {
            nodes: vec![650, 2500, 10_000],
            target_displacement: 0.10,
            mapping: viscera::SpringMapping::VolumeWeighted,
            poisson: None,
            fem_max_nodes: usize::MAX,
            mass_damping: 5.0,
            base: Config {
                fit: false,
                spring_mode: SpringMode::Constraint,
                max_stability: 0.0,
                max_frames: 1800,
                ..Config::default()
            },
        }
    }
}

/// One model settled on one mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelRow {
    /// Largest nodal displacement (m).
    pub max_displacement_m: f64,
    /// Its error relative to the FEM's.
    pub relative_error: f64,
    /// Whether the run met the settling criterion.
    pub settled: bool,
    /// Frames run.
    pub frames: usize,
    /// Wall time (s).
    pub seconds: f64,
}

/// One resolution.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Node count of the mesh.
    pub nodes: usize,
    /// Tet count.
    pub tets: usize,
    /// Mean edge length (m).
    pub mean_edge_m: f64,
    /// FEM largest displacement (m).
    pub fem_max_displacement_m: f64,
    /// FEM wall time (s).
    pub fem_seconds: f64,
    /// FEM material actually used (Mooney–Rivlin, or the fallback).
    pub fem_material: String,
    /// Largest displacement (m) of the neo-Hookean FEM with the same small-strain
    /// moduli (`μ0 = 377.8 Pa`, `κ = 37.78 kPa`): what the Mooney–Rivlin's higher
    /// constants add, told apart from the mesh.
    pub fem_neo_hookean_m: f64,
    /// [`Tissue::liver`] (elastic).
    pub tissue: ModelRow,
    /// [`Material::liver_calibrated`].
    pub calibrated: ModelRow,
}

/// The study's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Total force (N) along `−z`, the same at every resolution.
    pub force_n: f64,
    /// The organ's largest dimension at the first resolution (m).
    pub largest_m: f64,
    /// Per resolution, coarsest first.
    pub rows: Vec<Row>,
    /// `max/min − 1` of the FEM's largest displacements.
    pub fem_spread: f64,
    /// The same for the tissue runs.
    pub tissue_spread: f64,
    /// The same for the calibrated material.
    pub calibrated_spread: f64,
}

fn spread(v: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
    hi / lo - 1.0
}

fn model(
    setup: &Setup,
    cfg: &Config,
    material: BodyMaterial,
    force: f64,
    fem_u: f64,
) -> Result<ModelRow, String> {
    let t = Instant::now();
    let run = liver_fem::settle_body(setup, cfg, material, force, DOWN)?;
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
    Ok(ModelRow {
        max_displacement_m: umax,
        relative_error: umax / fem_u - 1.0,
        settled: run.settled,
        frames: run.frames,
        seconds: t.elapsed().as_secs_f64(),
    })
}

/// Run the study.
///
/// # Errors
/// If a set-up, an FEM solve or a build fails.
pub fn run(cfg: &ResolutionConfig, verbose: bool) -> Result<Report, String> {
    let mut tissue = Tissue {
        prony: Vec::new(),
        mass_damping: cfg.mass_damping,
        mapping: cfg.mapping,
        ..Tissue::liver()
    };
    if let Some(nu) = cfg.poisson {
        let mu0 = tissue.elasticity.shear_modulus();
        tissue.elasticity = viscera::Elasticity::Young {
            young: (2.0 * mu0 * (1.0 + nu)) as f32,
            poisson: nu as f32,
        };
    }
    let calibrated = Material {
        b0: cfg.base.node_damping,
        b1: cfg.base.spring_damping,
        ..Material::liver_calibrated()
    };
    let mut force = None;
    let mut largest = 0.0;
    let mut rows = Vec::new();
    for &n in &cfg.nodes {
        let c = Config {
            nodes: n,
            force,
            target_displacement: cfg.target_displacement,
            ..cfg.base.clone()
        };
        let setup = Setup::new(&c)?;
        let with_fem = setup.mesh.positions.len() <= cfg.fem_max_nodes || force.is_none();
        let (f, fem_u, fem_seconds, fem_material) = if with_fem {
            let (f, _, fem) = liver_fem::fem_reference(&setup, &c)?;
            (f, fem.max_displacement_m, fem.seconds, fem.material)
        } else {
            (
                force.unwrap_or(0.0),
                f64::NAN,
                0.0,
                "not solved".to_string(),
            )
        };
        if force.is_none() {
            force = Some(f);
            largest = setup.largest;
        }
        let mut fem_u = fem_u;
        let mu0 = tissue.elasticity.shear_modulus();
        let kappa = tissue.elasticity.bulk_modulus();
        let nh = viscera_fem::Material::neo_hookean(
            9.0 * kappa * mu0 / (3.0 * kappa + mu0),
            (3.0 * kappa - 2.0 * mu0) / (2.0 * (3.0 * kappa + mu0)),
        )
        .map_err(|e| e.to_string())?;
        let nh_u = if with_fem {
            liver_fem::fem_max_displacement(&setup, nh, f, c.fem_load_steps)?
        } else {
            f64::NAN
        };
        if cfg.poisson.is_some() {
            fem_u = nh_u;
        }
        if verbose {
            eprintln!(
                "{} nodes: FEM {:.2} mm in {:.1} s ({}); neo-Hookean {:.2} mm",
                setup.mesh.positions.len(),
                1e3 * fem_u,
                fem_seconds,
                fem_material,
                1e3 * nh_u
            );
        }
        let t = model(&setup, &c, BodyMaterial::Tissue(tissue.clone()), f, fem_u)?;
        let m = model(&setup, &c, BodyMaterial::Springs(calibrated), f, fem_u)?;
        if verbose {
            eprintln!(
                "  tissue {:.2} mm ({:+.1} %, settled {}, {:.1} s); calibrated {:.2} mm ({:+.1} %, settled {}, {:.1} s)",
                1e3 * t.max_displacement_m,
                100.0 * t.relative_error,
                t.settled,
                t.seconds,
                1e3 * m.max_displacement_m,
                100.0 * m.relative_error,
                m.settled,
                m.seconds
            );
        }
        rows.push(Row {
            nodes: setup.mesh.positions.len(),
            tets: setup.mesh.tets.len(),
            mean_edge_m: setup.mean_edge,
            fem_max_displacement_m: fem_u,
            fem_seconds,
            fem_material,
            fem_neo_hookean_m: nh_u,
            tissue: t,
            calibrated: m,
        });
    }
    Ok(Report {
        force_n: force.unwrap_or(0.0),
        largest_m: largest,
        fem_spread: spread(rows.iter().map(|r| r.fem_max_displacement_m)),
        tissue_spread: spread(rows.iter().map(|r| r.tissue.max_displacement_m)),
        calibrated_spread: spread(rows.iter().map(|r| r.calibrated.max_displacement_m)),
        rows,
    })
}

fn model_json(m: &ModelRow) -> Value {
    json!({
        "max_displacement_m": m.max_displacement_m,
        "relative_error": m.relative_error,
        "settled": m.settled,
        "frames": m.frames,
        "seconds": m.seconds,
    })
}

impl Report {
    /// The report as JSON.
    #[must_use]
    pub fn to_json(&self) -> Value {
        json!({
            "force_n": self.force_n,
            "largest_m": self.largest_m,
            "fem_spread": self.fem_spread,
            "tissue_spread": self.tissue_spread,
            "calibrated_spread": self.calibrated_spread,
            "rows": self.rows.iter().map(|r| json!({
                "nodes": r.nodes,
                "tets": r.tets,
                "mean_edge_m": r.mean_edge_m,
                "fem_max_displacement_m": r.fem_max_displacement_m,
                "fem_seconds": r.fem_seconds,
                "fem_material": r.fem_material,
                "fem_neo_hookean_max_displacement_m": r.fem_neo_hookean_m,
                "tissue_vs_neo_hookean": r.tissue.max_displacement_m / r.fem_neo_hookean_m - 1.0,
                "tissue_liver": model_json(&r.tissue),
                "material_liver_calibrated": model_json(&r.calibrated),
            })).collect::<Vec<_>>(),
        })
    }

    /// The report as a text table.
    #[must_use]
    pub fn table(&self) -> String {
        let mut s = format!(
            "resolution study: total force {:.4} N along -z, organ {:.3} m\n\
             {:>6} {:>6} {:>8} | {:>9} {:>6} {:>8} | {:>9} {:>8} {:>7} {:>3} | {:>9} {:>8} {:>3}\n",
            self.force_n,
            self.largest_m,
            "nodes",
            "edge",
            "tets",
            "FEM mm",
            "FEM s",
            "NH mm",
            "Tissue mm",
            "err %",
            "vsNH %",
            "ok",
            "Calib mm",
            "err %",
            "ok"
        );
        for r in &self.rows {
            s += &format!(
                "{:>6} {:>4.1}mm {:>8} | {:>9.3} {:>6.1} {:>8.3} | {:>9.3} {:>+8.2} {:>+7.2} {:>3} | {:>9.3} {:>+8.2} {:>3}\n",
                r.nodes,
                1e3 * r.mean_edge_m,
                r.tets,
                1e3 * r.fem_max_displacement_m,
                r.fem_seconds,
                1e3 * r.fem_neo_hookean_m,
                1e3 * r.tissue.max_displacement_m,
                100.0 * r.tissue.relative_error,
                100.0 * (r.tissue.max_displacement_m / r.fem_neo_hookean_m - 1.0),
                if r.tissue.settled { "y" } else { "n" },
                1e3 * r.calibrated.max_displacement_m,
                100.0 * r.calibrated.relative_error,
                if r.calibrated.settled { "y" } else { "n" },
            );
        }
        s += &format!(
            "spread (max/min - 1): FEM {:.2} %, Tissue::liver {:.2} %, Material::liver_calibrated {:.2} %\n",
            100.0 * self.fem_spread,
            100.0 * self.tissue_spread,
            100.0 * self.calibrated_spread
        );
        s
    }
}
