//! The sweep itself: what to sweep ([`SweepConfig`]), the grid of settings, each point run and measured.

use super::*;

/// What to sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepConfig {
    /// The scenes, in report order.
    pub scenes: Vec<SweepScene>,
    /// Beam node count.
    pub beam_nodes: usize,
    /// Simulated time of a beam run (s).
    pub beam_seconds: f64,
    /// Simulated time of a creep run (s).
    pub creep_seconds: f64,
    /// Simulated time of a liver run (s; the last [`LIVER_WINDOW_FRAMES`] frames give
    /// the settled shape).
    pub liver_seconds: f64,
    /// Substep counts.
    pub substeps: Vec<u32>,
    /// Sweep counts.
    pub iterations: Vec<u32>,
    /// The liver's substep counts (`None`: `substeps`).
    pub liver_substeps: Option<Vec<u32>>,
    /// The liver's sweep counts (`None`: `iterations`).
    pub liver_iterations: Option<Vec<u32>>,
    /// Solver variants.
    pub solvers: Vec<Solver>,
    /// Spring modes.
    pub spring_modes: Vec<SpringMode>,
    /// The references' settings.
    pub reference: Reference,
    /// One line per point to standard error.
    pub verbose: bool,
}

impl Default for SweepConfig {
    fn default() -> Self {
        Self {
            scenes: SweepScene::ALL.to_vec(),
            beam_nodes: 650,
            beam_seconds: 2.0,
            creep_seconds: 1.5,
            liver_seconds: LIVER_SECONDS,
            substeps: vec![2, 4, 8, 16, 32],
            iterations: vec![1, 2, 4, 8],
            liver_substeps: None,
            liver_iterations: None,
            solvers: Solver::ALL.to_vec(),
            spring_modes: vec![SpringMode::Explicit, SpringMode::Constraint],
            reference: Reference::default(),
            verbose: false,
        }
    }
}

impl SweepConfig {
    /// The substep and sweep counts swept on `scene`.
    #[must_use]
    pub fn grid(&self, scene: SweepScene) -> (&[u32], &[u32]) {
        match scene {
            SweepScene::Liver => (
                self.liver_substeps.as_deref().unwrap_or(&self.substeps),
                self.liver_iterations.as_deref().unwrap_or(&self.iterations),
            ),
            _ => (&self.substeps, &self.iterations),
        }
    }

    /// Checks the configuration before anything runs.
    ///
    /// # Errors
    /// An empty list, a zero count, a non-positive or non-finite duration, a solver the
    /// engine does not have ([`apply_solver`]).
    pub fn validate(&self) -> Result<(), String> {
        if self.scenes.is_empty() {
            return Err("no scene to sweep".into());
        }
        if self.solvers.is_empty() || self.spring_modes.is_empty() {
            return Err("the solver and spring-mode lists must not be empty".into());
        }
        for &scene in &self.scenes {
            let (subs, its) = self.grid(scene);
            if subs.is_empty() || its.is_empty() {
                return Err(format!(
                    "{}: the substep and iteration lists must not be empty",
                    scene.name()
                ));
            }
            if subs.iter().chain(its).any(|&v| v == 0) {
                return Err(format!(
                    "{}: substeps and iterations must be >= 1",
                    scene.name()
                ));
            }
        }
        if self.reference.substeps == 0 || self.reference.iterations == 0 {
            return Err("the reference's substeps and iterations must be >= 1".into());
        }
        if self.scenes.contains(&SweepScene::Beam) && self.beam_nodes < 8 {
            return Err(format!(
                "beam node count {}: at least 8 are needed",
                self.beam_nodes
            ));
        }
        for (name, v) in [
            ("beam seconds", self.beam_seconds),
            ("creep seconds", self.creep_seconds),
            ("liver seconds", self.liver_seconds),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be finite and > 0 (got {v})"));
            }
        }
        for &s in &self.solvers {
            apply_solver(&mut SolverSettings::default(), s)?;
        }
        Ok(())
    }
}

/// A scene's reference run.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceRun {
    /// Scene name.
    pub scene: &'static str,
    /// Its measure (as [`Point::value`]).
    pub value: f64,
    /// Milliseconds per frame.
    pub ms_per_frame: f64,
    /// Liver only: the reference's own [`LiverCase::fem_error`] (the model's error at
    /// converged solver settings).
    pub fem_error: Option<f64>,
}

/// The sweep's result: every point, and the references.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// All points, scene by scene in the configuration's order.
    pub points: Vec<Point>,
    /// The references, in the same order.
    pub references: Vec<ReferenceRun>,
    /// The settings the references ran at.
    pub reference: Reference,
}

/// The error of a curve against its reference: the largest pointwise distance over
/// the reference's largest magnitude (both sampled at the same frames).
fn curve_error(curve: &[f64], reference: &[f64]) -> f64 {
    let scale = reference.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let worst = curve
        .iter()
        .zip(reference)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
    if worst.is_finite() {
        worst / scale.max(1e-12)
    } else {
        f64::INFINITY
    }
}

fn last(c: &[f64]) -> f64 {
    c.last().copied().unwrap_or(f64::NAN)
}

/// The settings grid of `scene`, spring mode by spring mode, solver by solver.
fn settings_of(cfg: &SweepConfig, scene: SweepScene) -> Vec<Setting> {
    let (subs, its) = cfg.grid(scene);
    let mut out = Vec::new();
    for &spring_mode in &cfg.spring_modes {
        for &solver in &cfg.solvers {
            for &substeps in subs {
                for &iterations in its {
                    out.push(Setting {
                        substeps,
                        iterations,
                        solver,
                        spring_mode,
                    });
                }
            }
        }
    }
    out
}

/// Run the sweep of `cfg`: every point of every scene, and the scenes' references.
/// `liver` is the liver case (needed when `cfg.scenes` holds [`SweepScene::Liver`]).
///
/// # Errors
/// An invalid configuration ([`SweepConfig::validate`]), a missing liver case, a
/// scene that does not build.
pub fn sweep(cfg: &SweepConfig, liver: Option<&LiverCase>) -> Result<Sweep, String> {
    cfg.validate()?;
    let r = Setting {
        substeps: cfg.reference.substeps,
        iterations: cfg.reference.iterations,
        solver: Solver::GaussSeidel,
        spring_mode: SpringMode::Explicit,
    };
    let mut out = Sweep {
        points: Vec::new(),
        references: Vec::new(),
        reference: cfg.reference,
    };
    for &scene in &cfg.scenes {
        let t = Instant::now();
        let before = out.points.len();
        match scene {
            SweepScene::Beam => {
                let reference = beam_run(cfg.beam_nodes, r, cfg.beam_seconds)?;
                let sag_ref = last(&reference.curve);
                out.references.push(ReferenceRun {
                    scene: scene.name(),
                    value: sag_ref,
                    ms_per_frame: reference.ms_per_frame,
                    fem_error: None,
                });
                for s in settings_of(cfg, scene) {
                    let b = beam_run(cfg.beam_nodes, s, cfg.beam_seconds)?;
                    let sag = last(&b.curve);
                    let error = if b.finite {
                        (sag - sag_ref).abs() / sag_ref.abs().max(1e-12)
                    } else {
                        f64::INFINITY
                    };
                    out.points
                        .push(point(scene, s, b.ms_per_frame, error, None, sag, b.finite));
                    report_point(cfg, out.points.last());
                }
            }
            SweepScene::CubeCreep => {
                let reference = creep_run(r, cfg.creep_seconds)?;
                out.references.push(ReferenceRun {
                    scene: scene.name(),
                    value: last(&reference.curve),
                    ms_per_frame: reference.ms_per_frame,
                    fem_error: None,
                });
                for s in settings_of(cfg, scene) {
                    let c = creep_run(s, cfg.creep_seconds)?;
                    let error = if c.finite {
                        curve_error(&c.curve, &reference.curve)
                    } else {
                        f64::INFINITY
                    };
                    let v = last(&c.curve);
                    out.points
                        .push(point(scene, s, c.ms_per_frame, error, None, v, c.finite));
                    report_point(cfg, out.points.last());
                }
            }
            SweepScene::Liver => {
                let case = liver.ok_or("the liver scene needs its LiverCase")?;
                let reference = case.method_run(r, cfg.liver_seconds)?;
                if !reference.finite {
                    return Err("the liver's reference run did not stay finite".into());
                }
                out.references.push(ReferenceRun {
                    scene: scene.name(),
                    value: reference.sag,
                    ms_per_frame: reference.ms_per_frame,
                    fem_error: Some(case.fem_error(&reference.positions)),
                });
                for s in settings_of(cfg, scene) {
                    let l = case.method_run(s, cfg.liver_seconds)?;
                    let (error, fem_error) = if l.finite {
                        (
                            case.shape_error(&l.positions, &reference.positions),
                            case.fem_error(&l.positions),
                        )
                    } else {
                        (f64::INFINITY, f64::INFINITY)
                    };
                    out.points.push(point(
                        scene,
                        s,
                        l.ms_per_frame,
                        error,
                        Some(fem_error),
                        l.sag,
                        l.finite,
                    ));
                    report_point(cfg, out.points.last());
                }
            }
        }
        if cfg.verbose {
            eprintln!(
                "  {}: reference and {} points in {:.1} s",
                scene.name(),
                out.points.len() - before,
                t.elapsed().as_secs_f64()
            );
        }
    }
    Ok(out)
}

fn point(
    scene: SweepScene,
    s: Setting,
    ms_per_frame: f64,
    error: f64,
    fem_error: Option<f64>,
    value: f64,
    finite: bool,
) -> Point {
    Point {
        scene: scene.name(),
        substeps: s.substeps,
        iterations: s.iterations,
        solver: s.solver.name(),
        spring_mode: s.spring_mode.name(),
        ms_per_frame,
        error,
        fem_error,
        value,
        finite,
    }
}

fn report_point(cfg: &SweepConfig, p: Option<&Point>) {
    if let (true, Some(p)) = (cfg.verbose, p) {
        eprintln!(
            "  {} {} {} {} x {}: {:.3} ms/frame, error {:.2e}",
            p.scene, p.solver, p.spring_mode, p.substeps, p.iterations, p.ms_per_frame, p.error
        );
    }
}

/// The points on the Pareto front of one scene (no other point is both faster and at
/// most as wrong), fastest first. Points with a non-finite error or time are left out.
#[must_use]
pub fn pareto<'a>(points: &'a [Point], scene: &str) -> Vec<&'a Point> {
    let mut p: Vec<&Point> = points
        .iter()
        .filter(|p| p.scene == scene && p.error.is_finite() && p.ms_per_frame.is_finite())
        .collect();
    p.sort_by(|a, b| {
        a.ms_per_frame
            .total_cmp(&b.ms_per_frame)
            .then(a.error.total_cmp(&b.error))
    });
    let mut front: Vec<&Point> = Vec::new();
    for q in p {
        if front.last().is_none_or(|f| q.error < f.error) {
            front.push(q);
        }
    }
    front
}

/// The fastest point of `scene` whose error is within `budget` (relative), if any.
#[must_use]
pub fn fastest_within<'a>(points: &'a [Point], scene: &str, budget: f64) -> Option<&'a Point> {
    points
        .iter()
        .filter(|p| p.scene == scene && p.error <= budget && p.ms_per_frame.is_finite())
        .min_by(|a, b| a.ms_per_frame.total_cmp(&b.ms_per_frame))
}

/// The fastest setting within an error budget on every scene at once.
#[derive(Clone, Debug, PartialEq)]
pub struct Overall<'a> {
    /// The setting's point in each scene, in the scenes' order.
    pub per_scene: Vec<&'a Point>,
    /// The sum of the scenes' milliseconds per frame (what ranks the settings).
    pub ms_per_frame: f64,
    /// The largest of the scenes' errors.
    pub error: f64,
}

/// The setting (substeps, sweeps, solver, spring mode) that is within `budget` on
/// every scene in `scenes` and has the least summed time per frame, if any.
#[must_use]
pub fn fastest_overall<'a>(
    points: &'a [Point],
    scenes: &[&str],
    budget: f64,
) -> Option<Overall<'a>> {
    let first = *scenes.first()?;
    let same = |a: &Point, b: &Point| {
        a.substeps == b.substeps
            && a.iterations == b.iterations
            && a.solver == b.solver
            && a.spring_mode == b.spring_mode
    };
    points
        .iter()
        .filter(|p| p.scene == first)
        .filter_map(|p| {
            let per: Option<Vec<&Point>> = scenes
                .iter()
                .map(|&s| points.iter().find(|q| q.scene == s && same(p, q)))
                .collect();
            let per = per?;
            per.iter()
                .all(|q| q.error <= budget && q.ms_per_frame.is_finite())
                .then(|| Overall {
                    ms_per_frame: per.iter().map(|q| q.ms_per_frame).sum(),
                    error: per.iter().map(|q| q.error).fold(0.0, f64::max),
                    per_scene: per,
                })
        })
        .min_by(|a, b| a.ms_per_frame.total_cmp(&b.ms_per_frame))
}
