//! Speed against error: solver settings swept on reference scenes, each point timed
//! and measured against a converged run of the same scene at far finer settings (and,
//! for the liver, against the FEM solution as well).
//!
//! # The swept dimensions
//! A point is a [`Setting`]: substeps per frame × projection sweeps per substep ×
//! solver variant ([`Solver`]) × spring mode (the seed's explicit spring force,
//! `explicit`, or the spring solved inside the projection, `constraint`; see
//! [`viscera::SpringMode`]). The solver variants are the engine's
//! ([`viscera::Solver`]): coloured Gauss–Seidel, Jacobi with mass-split averaging, and
//! the hybrid (Gauss–Seidel over long colours, one Jacobi pass for the short ones).
//!
//! # Scenes and their measures
//! - **beam** ([`Scene::Beam`]): the cantilever measurement scene
//!   ([`viscera::scenes::beam`], soft tissue, pinned at `x = 0`, under gravity), run
//!   for a fixed time; the measure is the free end's mean sag (m), the error
//!   `|sag − sag_ref| / |sag_ref|`.
//! - **cube creep** ([`Scene::CubeCreep`]): the creep experiment's cube
//!   ([`viscera::experiments::cube_scene`], `b1 = 1 N·s/m`) under a constant 0.15 N
//!   downward load on its top centre node; the measure is the node's displacement
//!   curve over 1.5 s, the error the largest distance between the curve and the
//!   reference curve (sampled at every frame) over the reference's largest
//!   displacement.
//! - **liver** ([`Scene::Liver`], [`LiverCase`]): the liver set-up of
//!   [`crate::liver_fem`] (the procedural liver centred at the origin, its right
//!   quarter fixed, a dead load along `−z` shared by the left lobe's tip, no gravity;
//!   the load is the one the FEM search gives, so that the FEM's largest displacement
//!   is 15 % of the organ's largest dimension), built with the untouched
//!   [`Material::liver`] preset (springs, strain limits, tet volumes, its own
//!   damping). The load is ramped in over 0.5 s and held; the measure is the settled
//!   shape, the node positions averaged over the run's last [`LIVER_WINDOW_FRAMES`]
//!   frames. The error is the mean distance of the **surface** nodes (the corners of
//!   the boundary triangles, the node set of the liver comparison's `Q`) to their
//!   settled positions in the reference run, over the organ's largest bounding-box
//!   extent; `fem_error` is the same mean distance to the FEM solution (solved once
//!   per [`LiverCase`]) over the same length. The point's `value` is the loaded tip's
//!   sag: the loaded nodes' mean downward displacement.
//!
//! The reference of each scene is the same scene at [`Reference`] settings (many
//! substeps and sweeps, explicit springs, Gauss–Seidel); the solver error of a point
//! is its distance to that run, so the model error (against the FEM) is kept apart.
//!
//! # Independence
//! The seed claims its results do not depend on the iteration count or the time step.
//! [`independence`] (the beam) and [`liver_independence`] measure the settled sag for
//! several iteration counts at a fixed step and for several substep lengths at a
//! fixed iteration count, for viscera's method and, beside it, for classic PBD (the
//! same mesh with hard distance constraints on its edges, no springs and no volume
//! constraints: its stiffness grows with the iteration count). The substep lengths
//! 1/30 … 1/480 s are frames of 1/30 s with 1, 2, 4, 8 and 16 substeps.

use std::time::Instant;

use viscera::experiments::{cube_material, cube_scene};
use viscera::glam::Vec3;
use viscera::scenes::beam::BeamScene;
use viscera::{Material, NodeId, SceneBuilder, SolverSettings, SpringMode, StrainLimit, World};

use crate::liver_fem::{self, fem_reference, smooth_step, FemReport, Setup};

// ---------------------------------------------------------------------------------
// The solver dimension.
// ---------------------------------------------------------------------------------

/// The solver variants the sweep crosses: the engine's own, with its names and parsing
/// ([`viscera::names`]).
pub use viscera::Solver;

/// Puts `solver` into `settings` (the wiring point of the solver dimension).
///
/// # Errors
/// None today; kept fallible so a variant an engine build lacks can be refused by
/// name.
pub fn apply_solver(settings: &mut SolverSettings, solver: Solver) -> Result<(), String> {
    settings.solver = solver;
    Ok(())
}

// ---------------------------------------------------------------------------------
// Settings, scenes and points.
// ---------------------------------------------------------------------------------

/// A solver setting of a sweep point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Setting {
    /// Substeps per frame.
    pub substeps: u32,
    /// Projection sweeps per substep.
    pub iterations: u32,
    /// Solver variant.
    pub solver: Solver,
    /// How the springs enter the step.
    pub spring_mode: SpringMode,
}

/// A reference scene of the sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Scene {
    /// The cantilever beam under gravity (sag error).
    Beam,
    /// The creep cube under a constant load (displacement-curve error).
    CubeCreep,
    /// The liver under load (settled-shape error against the converged run and the
    /// FEM).
    Liver,
}

impl Scene {
    /// All scenes, in report order.
    pub const ALL: [Self; 3] = [Self::Beam, Self::CubeCreep, Self::Liver];

    /// The name in the reports (`beam`, `cube_creep`, `liver`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Beam => "beam",
            Self::CubeCreep => "cube_creep",
            Self::Liver => "liver",
        }
    }
}

impl std::str::FromStr for Scene {
    type Err = String;

    /// `beam`, `cube_creep` (or `cube`, `creep`), `liver`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "beam" => Ok(Self::Beam),
            "cube_creep" | "cube-creep" | "cube" | "creep" => Ok(Self::CubeCreep),
            "liver" => Ok(Self::Liver),
            other => Err(format!(
                "unknown scene `{other}` (expected beam, cube_creep or liver)"
            )),
        }
    }
}

/// The converged settings a scene's reference runs at (explicit springs, coloured
/// Gauss–Seidel).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Reference {
    /// Substeps per frame.
    pub substeps: u32,
    /// Sweeps per substep.
    pub iterations: u32,
}

impl Default for Reference {
    /// 64 substeps of 0.26 ms, 16 sweeps each.
    fn default() -> Self {
        Self {
            substeps: 64,
            iterations: 16,
        }
    }
}

/// One measured point.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// Scene name (`beam`, `cube_creep`, `liver`).
    pub scene: &'static str,
    /// Substeps per frame.
    pub substeps: u32,
    /// Sweeps per substep.
    pub iterations: u32,
    /// Solver variant ([`Solver::name`]: `gauss_seidel` today).
    pub solver: &'static str,
    /// Spring mode ([`SpringMode::name`]).
    pub spring_mode: &'static str,
    /// Wall-clock milliseconds per frame (the whole run over its frames).
    pub ms_per_frame: f64,
    /// Relative error against the scene's converged reference (infinite for a run
    /// that did not stay finite).
    pub error: f64,
    /// Liver only: the same measure against the FEM solution.
    pub fem_error: Option<f64>,
    /// The scene's measure (beam: sag in m; cube: final displacement in m; liver: the
    /// loaded tip's settled sag in m).
    pub value: f64,
    /// Whether the run stayed finite.
    pub finite: bool,
}

/// What a scene run gives: the measure (a single value or a curve) and the time.
struct Run {
    curve: Vec<f64>,
    ms_per_frame: f64,
    finite: bool,
}

/// `base` with the substeps, sweeps, spring mode and solver of `s`, at exactly those
/// substeps (adaptive substepping off: each point is the setting it names).
fn settings_with(base: SolverSettings, s: Setting) -> Result<SolverSettings, String> {
    let mut st = SolverSettings {
        substeps: s.substeps,
        iterations: s.iterations,
        spring_mode: s.spring_mode,
        max_substeps: s.substeps,
        ..base
    };
    apply_solver(&mut st, s.solver)?;
    Ok(st)
}

fn all_finite(world: &World) -> bool {
    world.positions().iter().all(|p| p.is_finite())
}

/// Step `world` for `frames` frames, recording `measure` after each.
fn run(world: &mut World, frames: usize, measure: impl Fn(&World) -> f64) -> Run {
    let mut curve = Vec::with_capacity(frames);
    let t0 = Instant::now();
    for _ in 0..frames {
        world.step();
        curve.push(measure(world));
    }
    let ms = t0.elapsed().as_secs_f64() * 1e3 / frames.max(1) as f64;
    Run {
        curve,
        ms_per_frame: ms,
        finite: all_finite(world),
    }
}

/// The beam's free-end sag (m): mean rest `z` minus mean current `z` of `tip`.
fn beam_sag(w: &World, tip: &[NodeId]) -> f64 {
    let n = w.nodes();
    let sum: f32 = tip
        .iter()
        .map(|&i| n.rest_positions[i.0 as usize].z - n.positions[i.0 as usize].z)
        .sum();
    f64::from(sum / tip.len().max(1) as f32)
}

/// The beam scene at `nodes` nodes with setting `s` for `seconds`; its sag curve.
fn beam_run(nodes: usize, s: Setting, seconds: f64) -> Result<Run, String> {
    let mut b = BeamScene::with_nodes(nodes).map_err(|e| e.to_string())?;
    let st = settings_with(*b.world.settings(), s)?;
    b.world.set_settings(st).map_err(|e| e.to_string())?;
    let frames = (seconds / f64::from(st.frame_dt)).round() as usize;
    let tip = b.tip.clone();
    Ok(run(&mut b.world, frames, |w| beam_sag(w, &tip)))
}

/// Load on the creep cube's test node (N, downward).
pub const CREEP_LOAD: f32 = 0.15;

/// The creep cube with setting `s` over `seconds`; the test node's displacement curve.
fn creep_run(s: Setting, seconds: f64) -> Result<Run, String> {
    let settings = settings_with(viscera::experiments::cube_settings(), s)?;
    let (mut world, test) = cube_scene(&cube_material(1.0), settings, false);
    let z0 = world.positions()[test.0 as usize].z;
    world
        .set_external_force(test, Vec3::new(0.0, 0.0, -CREEP_LOAD))
        .map_err(|e| e.to_string())?;
    let frames = (seconds / f64::from(settings.frame_dt)).round() as usize;
    Ok(run(&mut world, frames, move |w| {
        f64::from(z0 - w.positions()[test.0 as usize].z)
    }))
}

// ---------------------------------------------------------------------------------
// The liver scene.
// ---------------------------------------------------------------------------------

/// Default requested node count of the sweep's liver (the mesh has 246 nodes, 738 tets).
pub const LIVER_NODES: usize = 250;
/// Default simulated time of a liver run (s): the 0.5 s ramp, then the held load.
pub const LIVER_SECONDS: f64 = 3.0;
/// Frames at the end of a liver run whose mean positions are its settled shape.
pub const LIVER_WINDOW_FRAMES: usize = 30;
/// Time over which the liver's load is ramped in (s).
pub const LIVER_RAMP_SECONDS: f64 = 0.5;

/// The liver under load, set up once: the mesh, its fixed and loaded nodes, the load
/// and the FEM solution under it (see the [module docs](self)).
pub struct LiverCase {
    setup: Setup,
    force: f64,
    fem: Vec<[f64; 3]>,
    fem_report: FemReport,
}

/// One settled liver run.
#[derive(Clone, Debug, PartialEq)]
pub struct LiverRun {
    /// Node positions averaged over the last window (m).
    pub positions: Vec<[f64; 3]>,
    /// The loaded nodes' mean downward displacement (m), over the same window.
    pub sag: f64,
    /// Wall-clock milliseconds per frame.
    pub ms_per_frame: f64,
    /// Whether every position stayed finite.
    pub finite: bool,
}

impl LiverCase {
    /// The liver of about `nodes` nodes: [`crate::liver_fem`]'s mesh, supports and
    /// load search (its default fractions and target), and the FEM solve under that
    /// load.
    ///
    /// # Errors
    /// A mesh too small for the supports, or an FEM that fails with both materials.
    pub fn new(nodes: usize) -> Result<Self, String> {
        if nodes < 20 {
            return Err(format!("liver node count {nodes}: at least 20 are needed"));
        }
        let cfg = liver_fem::Config {
            nodes,
            ..liver_fem::Config::default()
        };
        let setup = Setup::new(&cfg)?;
        let (force, fem, fem_report) = fem_reference(&setup, &cfg)?;
        Ok(Self {
            setup,
            force,
            fem,
            fem_report,
        })
    }

    /// Nodes of the mesh.
    #[must_use]
    pub fn nodes(&self) -> usize {
        self.setup.mesh.positions.len()
    }

    /// Tets of the mesh.
    #[must_use]
    pub fn tets(&self) -> usize {
        self.setup.mesh.tets.len()
    }

    /// Surface nodes (those the error averages over).
    #[must_use]
    pub fn surface_nodes(&self) -> usize {
        self.setup.surface.len()
    }

    /// The organ's largest bounding-box extent (m), the errors' length scale.
    #[must_use]
    pub fn largest_dimension_m(&self) -> f64 {
        self.setup.largest
    }

    /// Total load (N) along `−z`.
    #[must_use]
    pub fn force_n(&self) -> f64 {
        self.force
    }

    /// The FEM solve.
    #[must_use]
    pub fn fem(&self) -> &FemReport {
        &self.fem_report
    }

    /// The loaded tip's sag in the FEM solution (m).
    #[must_use]
    pub fn fem_sag(&self) -> f64 {
        self.sag_of(&self.fem)
    }

    /// Mean surface-node distance between two shapes over the largest dimension.
    #[must_use]
    pub fn shape_error(&self, a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
        self.setup.measure(a, b).1 / self.setup.largest
    }

    /// [`LiverCase::shape_error`] against the FEM solution.
    #[must_use]
    pub fn fem_error(&self, a: &[[f64; 3]]) -> f64 {
        self.shape_error(a, &self.fem)
    }

    fn sag_of(&self, positions: &[[f64; 3]]) -> f64 {
        let rest = &self.setup.mesh.positions;
        let l = &self.setup.loaded;
        l.iter()
            .map(|&i| f64::from(rest[i as usize].z) - positions[i as usize][2])
            .sum::<f64>()
            / l.len().max(1) as f64
    }

    /// The liver built with `material` and `settings` (its gravity is zeroed).
    ///
    /// # Errors
    /// What the scene builder reports.
    pub fn world(&self, material: &Material, settings: SolverSettings) -> Result<World, String> {
        let mut scene = SceneBuilder::new();
        let body = scene.solid("liver", &self.setup.mesh, material);
        scene.pin(body, &self.setup.fixed);
        scene.settings(SolverSettings {
            gravity: Vec3::ZERO,
            ..settings
        });
        Ok(scene.build().map_err(|e| e.to_string())?.0)
    }

    /// Ramps the load into `world` (built by [`LiverCase::world`]) over
    /// [`LIVER_RAMP_SECONDS`], holds it to `seconds`, and returns the mean shape of the
    /// last `window` frames.
    ///
    /// # Errors
    /// A load the world rejects (never for a world of this case).
    pub fn settle(
        &self,
        world: &mut World,
        seconds: f64,
        window: usize,
    ) -> Result<LiverRun, String> {
        let frame_dt = f64::from(world.settings().frame_dt);
        let frames = ((seconds / frame_dt).round() as usize).max(1);
        let window = window.clamp(1, frames);
        let per = Vec3::new(
            0.0,
            0.0,
            -(self.force / self.setup.loaded.len() as f64) as f32,
        );
        let n = world.nodes().len();
        let mut sum = vec![[0.0_f64; 3]; n];
        let mut applied = -1.0;
        let mut finite = true;
        let t0 = Instant::now();
        for f in 0..frames {
            let t = world.time() + frame_dt;
            let s = smooth_step(t / LIVER_RAMP_SECONDS);
            if s != applied {
                applied = s;
                for &i in &self.setup.loaded {
                    world
                        .set_external_force(NodeId(i), per * s)
                        .map_err(|e| e.to_string())?;
                }
            }
            world.step();
            if f + window >= frames {
                for (acc, p) in sum.iter_mut().zip(world.positions()) {
                    acc[0] += f64::from(p.x);
                    acc[1] += f64::from(p.y);
                    acc[2] += f64::from(p.z);
                }
            }
        }
        let ms_per_frame = t0.elapsed().as_secs_f64() * 1e3 / frames as f64;
        finite &= all_finite(world);
        let positions: Vec<[f64; 3]> = sum.iter().map(|a| a.map(|v| v / window as f64)).collect();
        finite &= positions.iter().flatten().all(|v| v.is_finite());
        Ok(LiverRun {
            sag: self.sag_of(&positions),
            positions,
            ms_per_frame,
            finite,
        })
    }

    /// [`Material::liver`] with setting `s`, settled for `seconds`.
    fn method_run(&self, s: Setting, seconds: f64) -> Result<LiverRun, String> {
        let st = settings_with(liver_base_settings(), s)?;
        let mut w = self.world(&Material::liver(), st)?;
        self.settle(&mut w, seconds, LIVER_WINDOW_FRAMES)
    }
}

/// The liver runs' base settings: 60 Hz frames, otherwise the defaults (no gravity is
/// added by [`LiverCase::world`]).
fn liver_base_settings() -> SolverSettings {
    SolverSettings {
        frame_dt: 1.0 / 60.0,
        gravity: Vec3::ZERO,
        ..SolverSettings::default()
    }
}

/// The classic-PBD counterpart of `material`: hard distance constraints on the edges
/// (a strain limit with a zero band and zero compliance), no springs, no volume
/// constraints, the same density and node damping.
#[must_use]
pub fn classic_pbd(material: Material) -> Material {
    Material {
        springs: false,
        strain_limit: Some(StrainLimit {
            max_stretch: 0.0,
            max_compression: 0.0,
            compliance: 0.0,
        }),
        volume_compliance: None,
        ..material
    }
}

// ---------------------------------------------------------------------------------
// The sweep.
// ---------------------------------------------------------------------------------

/// What to sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepConfig {
    /// The scenes, in report order.
    pub scenes: Vec<Scene>,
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
            scenes: Scene::ALL.to_vec(),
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
    pub fn grid(&self, scene: Scene) -> (&[u32], &[u32]) {
        match scene {
            Scene::Liver => (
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
        if self.scenes.contains(&Scene::Beam) && self.beam_nodes < 8 {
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
fn settings_of(cfg: &SweepConfig, scene: Scene) -> Vec<Setting> {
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
/// `liver` is the liver case (needed when `cfg.scenes` holds [`Scene::Liver`]).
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
            Scene::Beam => {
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
            Scene::CubeCreep => {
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
            Scene::Liver => {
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
    scene: Scene,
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

// ---------------------------------------------------------------------------------
// Independence.
// ---------------------------------------------------------------------------------

/// Which dimension an independence point varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Varied {
    /// The sweep count, at a fixed substep.
    Iterations,
    /// The substep length, at a fixed sweep count.
    TimeStep,
}

/// The settled sag of one independence point.
#[derive(Clone, Debug, PartialEq)]
pub struct IndependencePoint {
    /// `beam` or `liver`.
    pub scene: &'static str,
    /// `method` (viscera), `pbd` (classic PBD) or, for the liver, `xpbd` (see
    /// [`IndependenceConfig::liver_xpbd`]).
    pub model: &'static str,
    /// What this point varies.
    pub varied: Varied,
    /// Frame length (s).
    pub frame_dt: f32,
    /// Substeps per frame.
    pub substeps: u32,
    /// Sweeps per substep.
    pub iterations: u32,
    /// Settled sag (m): the beam's free end after the run; the liver's loaded tip,
    /// averaged over the run's last [`LIVER_WINDOW_FRAMES`] frames.
    pub sag: f64,
    /// Whether the run stayed finite.
    pub finite: bool,
}

impl IndependencePoint {
    /// The substep length (s).
    #[must_use]
    pub fn substep_dt(&self) -> f64 {
        f64::from(self.frame_dt) / f64::from(self.substeps.max(1))
    }
}

/// What the independence runs vary.
#[derive(Clone, Debug, PartialEq)]
pub struct IndependenceConfig {
    /// The sweep counts of the iteration runs.
    pub iterations: Vec<u32>,
    /// The iteration runs' frame length (s).
    pub iteration_frame_dt: f32,
    /// The iteration runs' substeps per frame.
    pub iteration_substeps: u32,
    /// The substep counts of the time-step runs.
    pub dt_substeps: Vec<u32>,
    /// The time-step runs' frame length (s).
    pub dt_frame_dt: f32,
    /// The time-step runs' sweeps per substep.
    pub dt_iterations: u32,
    /// Simulated time of every run (s).
    pub seconds: f64,
    /// Whether the liver runs also take the liver comparison's `pbd` variant (XPBD:
    /// compliant edge constraints and tet volumes, [`liver_fem::Variant::Pbd`]) as the
    /// model `xpbd`.
    pub liver_xpbd: bool,
}

impl Default for IndependenceConfig {
    /// Iterations 5, 10, 20, 50, 100 at 8 substeps of 1/60 s frames; substeps of 1/30,
    /// 1/60, 1/120, 1/240 and 1/480 s (frames of 1/30 s with 1, 2, 4, 8, 16 substeps)
    /// at 10 sweeps; 3 s runs; the liver's `xpbd` model too.
    fn default() -> Self {
        Self {
            iterations: vec![5, 10, 20, 50, 100],
            iteration_frame_dt: 1.0 / 60.0,
            iteration_substeps: 8,
            dt_substeps: vec![1, 2, 4, 8, 16],
            dt_frame_dt: 1.0 / 30.0,
            dt_iterations: 10,
            seconds: 3.0,
            liver_xpbd: true,
        }
    }
}

impl IndependenceConfig {
    fn cases(&self) -> Vec<(Varied, f32, u32, u32)> {
        self.iterations
            .iter()
            .map(|&i| {
                (
                    Varied::Iterations,
                    self.iteration_frame_dt,
                    self.iteration_substeps,
                    i,
                )
            })
            .chain(
                self.dt_substeps
                    .iter()
                    .map(|&s| (Varied::TimeStep, self.dt_frame_dt, s, self.dt_iterations)),
            )
            .collect()
    }

    fn validate(&self) -> Result<(), String> {
        if self
            .iterations
            .iter()
            .chain(&self.dt_substeps)
            .chain([&self.iteration_substeps, &self.dt_iterations])
            .any(|&v| v == 0)
        {
            return Err("independence: substeps and iterations must be >= 1".into());
        }
        if !(self.seconds.is_finite() && self.seconds > 0.0) {
            return Err("independence: the run time must be finite and > 0".into());
        }
        for dt in [self.iteration_frame_dt, self.dt_frame_dt] {
            if !(dt.is_finite() && dt > 0.0) {
                return Err("independence: frame lengths must be finite and > 0".into());
            }
        }
        Ok(())
    }
}

/// The classic-PBD beam: the beam scene's mesh and masses with hard distance
/// constraints on its edges ([`classic_pbd`] of the soft-tissue material).
fn pbd_beam(nodes: usize) -> Result<BeamScene, String> {
    use viscera::geometry::procedural::{box_face_nodes, box_tets};
    use viscera::scenes::beam::{beam_cells, LENGTH, WIDTH};
    let cells = beam_cells(nodes);
    let mesh = box_tets(
        Vec3::new(0.0, -0.5 * WIDTH, -0.5 * WIDTH),
        Vec3::new(LENGTH, WIDTH, WIDTH),
        cells,
    );
    let material = classic_pbd(Material::soft_tissue());
    let mut scene = SceneBuilder::new();
    let body = scene.solid("beam", &mesh, &material);
    let pinned = box_face_nodes(cells, 0, false);
    scene.pin(body, &pinned);
    scene.settings(viscera::scenes::scene_settings());
    let (world, report) = scene.build().map_err(|e| e.to_string())?;
    let ids = |v: Vec<u32>| v.into_iter().map(NodeId).collect();
    Ok(BeamScene {
        world,
        report,
        frames: 120,
        cells,
        pinned: ids(pinned),
        tip: ids(box_face_nodes(cells, 0, true)),
    })
}

/// The seed's independence claim on the beam of about `nodes` nodes (see the
/// [module docs](self)), for viscera's method and for classic PBD: the free end's sag
/// after `cfg.seconds`.
///
/// # Errors
/// An invalid configuration, a scene that does not build.
pub fn independence(
    nodes: usize,
    cfg: &IndependenceConfig,
) -> Result<Vec<IndependencePoint>, String> {
    cfg.validate()?;
    let mut out = Vec::new();
    for model in ["method", "pbd"] {
        for (varied, frame_dt, substeps, iterations) in cfg.cases() {
            let mut b = if model == "pbd" {
                pbd_beam(nodes)?
            } else {
                BeamScene::with_nodes(nodes).map_err(|e| e.to_string())?
            };
            let st = SolverSettings {
                frame_dt,
                substeps,
                iterations,
                ..*b.world.settings()
            };
            b.world.set_settings(st).map_err(|e| e.to_string())?;
            let frames = (cfg.seconds / f64::from(frame_dt)).round() as usize;
            for _ in 0..frames {
                b.world.step();
            }
            out.push(IndependencePoint {
                scene: "beam",
                model,
                varied,
                frame_dt,
                substeps,
                iterations,
                sag: f64::from(b.tip_sag()),
                finite: all_finite(&b.world),
            });
        }
    }
    Ok(out)
}

/// The seed's independence claim on the liver of `case`: the loaded tip's settled sag
/// ([`LiverCase::settle`] over `cfg.seconds`, the mean of its last 0.5 s) for
/// viscera's method ([`Material::liver`]), for classic PBD ([`classic_pbd`] of it)
/// and, with [`IndependenceConfig::liver_xpbd`], for the liver comparison's XPBD
/// variant (`xpbd`).
///
/// # Errors
/// An invalid configuration, a scene that does not build.
pub fn liver_independence(
    case: &LiverCase,
    cfg: &IndependenceConfig,
) -> Result<Vec<IndependencePoint>, String> {
    cfg.validate()?;
    let mut out = Vec::new();
    let models: &[&'static str] = if cfg.liver_xpbd {
        &["method", "pbd", "xpbd"]
    } else {
        &["method", "pbd"]
    };
    for &model in models {
        let material = match model {
            "pbd" => classic_pbd(Material::liver()),
            "xpbd" => liver_fem::Variant::Pbd.preset(),
            _ => Material::liver(),
        };
        for (varied, frame_dt, substeps, iterations) in cfg.cases() {
            let st = SolverSettings {
                frame_dt,
                substeps,
                iterations,
                ..liver_base_settings()
            };
            let mut w = case.world(&material, st)?;
            let window = ((0.5 / f64::from(frame_dt)).round() as usize).max(1);
            let r = case.settle(&mut w, cfg.seconds, window)?;
            out.push(IndependencePoint {
                scene: "liver",
                model,
                varied,
                frame_dt,
                substeps,
                iterations,
                sag: r.sag,
                finite: r.finite,
            });
        }
    }
    Ok(out)
}

/// The spread of the settled sag of one scene, model and varied dimension.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    /// Smallest sag (m).
    pub lo: f64,
    /// Largest sag (m).
    pub hi: f64,
    /// `(hi − lo) / max(|lo|, |hi|)`; infinite if a run did not stay finite.
    pub rel: f64,
    /// Points it covers.
    pub count: usize,
}

/// The spread of `scene`'s `model` over the points varying `varied`, if there are
/// any.
#[must_use]
pub fn spread(
    ind: &[IndependencePoint],
    scene: &str,
    model: &str,
    varied: Varied,
) -> Option<Spread> {
    let pts: Vec<&IndependencePoint> = ind
        .iter()
        .filter(|p| p.scene == scene && p.model == model && p.varied == varied)
        .collect();
    if pts.is_empty() {
        return None;
    }
    let (lo, hi) = pts.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
        (lo.min(p.sag), hi.max(p.sag))
    });
    let ok = pts.iter().all(|p| p.finite && p.sag.is_finite());
    Some(Spread {
        lo,
        hi,
        rel: if ok {
            (hi - lo) / lo.abs().max(hi.abs()).max(1e-12)
        } else {
            f64::INFINITY
        },
        count: pts.len(),
    })
}

// ---------------------------------------------------------------------------------
// Reports.
// ---------------------------------------------------------------------------------

/// The error budgets the report names the fastest setting for.
pub const BUDGETS: [f64; 3] = [0.01, 0.05, 0.1];

/// The scenes of a sweep, in its order.
#[must_use]
pub fn scene_names(s: &Sweep) -> Vec<&'static str> {
    s.references.iter().map(|r| r.scene).collect()
}

/// The sweep as CSV: a header line, then one line per point (`fem_error` empty
/// outside the liver; `inf` for runs that did not stay finite).
#[must_use]
pub fn csv(s: &Sweep) -> String {
    let mut out = String::from(
        "scene,substeps,iterations,solver,spring_mode,ms_per_frame,error,fem_error,value,finite,pareto\n",
    );
    let fronts: Vec<(&str, Vec<&Point>)> = scene_names(s)
        .into_iter()
        .map(|n| (n, pareto(&s.points, n)))
        .collect();
    for p in &s.points {
        let on = on_front(&fronts, p);
        out.push_str(&format!(
            "{},{},{},{},{},{:.4},{:.6e},{},{:.6e},{},{}\n",
            p.scene,
            p.substeps,
            p.iterations,
            p.solver,
            p.spring_mode,
            p.ms_per_frame,
            p.error,
            p.fem_error.map_or(String::new(), |e| format!("{e:.6e}")),
            p.value,
            p.finite,
            on
        ));
    }
    out
}

fn on_front(fronts: &[(&str, Vec<&Point>)], p: &Point) -> bool {
    fronts
        .iter()
        .filter(|(n, _)| *n == p.scene)
        .any(|(_, f)| f.iter().any(|q| std::ptr::eq(*q, p)))
}

fn setting_label(p: &Point) -> String {
    format!(
        "{} {} {} x {}",
        p.solver, p.spring_mode, p.substeps, p.iterations
    )
}

/// The sweep as a readable table: per scene its reference, every point (the Pareto
/// front marked), and the fastest setting per error budget; then the fastest setting
/// within each budget on all scenes at once.
#[must_use]
pub fn table(s: &Sweep) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    for r in &s.references {
        let _ = write!(
            out,
            "{}: reference ({} x {} explicit) measure {:.6} m at {:.2} ms per frame",
            r.scene, s.reference.substeps, s.reference.iterations, r.value, r.ms_per_frame
        );
        if let Some(e) = r.fem_error {
            let _ = write!(out, ", its error against the FEM {:.3} %", 100.0 * e);
        }
        out.push('\n');
        let liver = r.fem_error.is_some();
        let _ = writeln!(
            out,
            "  solver        spring mode  substeps  iterations  ms/frame     error{}  pareto",
            if liver { "  fem_error" } else { "" }
        );
        let front = pareto(&s.points, r.scene);
        for p in s.points.iter().filter(|p| p.scene == r.scene) {
            let on = front.iter().any(|f| std::ptr::eq(*f, p));
            let _ = writeln!(
                out,
                "  {:<12}  {:<11}  {:>8}  {:>10}  {:>8.3}  {:>8.2e}{}  {}",
                p.solver,
                p.spring_mode,
                p.substeps,
                p.iterations,
                p.ms_per_frame,
                p.error,
                p.fem_error
                    .map_or(String::new(), |e| format!("  {e:>9.2e}")),
                if on { "*" } else { "" }
            );
        }
        for b in BUDGETS {
            match fastest_within(&s.points, r.scene, b) {
                Some(p) => {
                    let _ = writeln!(
                        out,
                        "  fastest within {:>2.0} %: {}, {:.3} ms per frame (error {:.2e})",
                        100.0 * b,
                        setting_label(p),
                        p.ms_per_frame,
                        p.error
                    );
                }
                None => {
                    let _ = writeln!(out, "  fastest within {:>2.0} %: none", 100.0 * b);
                }
            }
        }
    }
    let names = scene_names(s);
    if names.len() > 1 {
        let _ = writeln!(out, "all scenes ({}):", names.join(", "));
        for b in BUDGETS {
            match fastest_overall(&s.points, &names, b) {
                Some(o) => {
                    let _ = writeln!(
                        out,
                        "  fastest within {:>2.0} % on every scene: {}, {:.3} ms per frame summed (largest error {:.2e})",
                        100.0 * b,
                        setting_label(o.per_scene[0]),
                        o.ms_per_frame,
                        o.error
                    );
                }
                None => {
                    let _ = writeln!(
                        out,
                        "  fastest within {:>2.0} % on every scene: none",
                        100.0 * b
                    );
                }
            }
        }
    }
    out
}

/// The independence runs as a readable table, with the spreads.
#[must_use]
pub fn independence_table(ind: &[IndependencePoint]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    for scene in ["beam", "liver"] {
        let pts: Vec<&IndependencePoint> = ind.iter().filter(|p| p.scene == scene).collect();
        if pts.is_empty() {
            continue;
        }
        let _ = writeln!(
            out,
            "independence, {scene} (settled sag, m; {}):",
            if scene == "beam" {
                "the free end after the run"
            } else {
                "the loaded tip, mean of the last 0.5 s"
            }
        );
        let _ = writeln!(
            out,
            "  model   varied       frame_dt  substeps  substep_dt  iterations       sag"
        );
        for p in pts {
            let _ = writeln!(
                out,
                "  {:<6}  {:<10}  {:>9.4}  {:>8}  {:>10.5}  {:>10}  {:>8.5}{}",
                p.model,
                match p.varied {
                    Varied::Iterations => "iterations",
                    Varied::TimeStep => "time step",
                },
                p.frame_dt,
                p.substeps,
                p.substep_dt(),
                p.iterations,
                p.sag,
                if p.finite { "" } else { " (non-finite)" }
            );
        }
        for model in ["method", "pbd", "xpbd"] {
            for (varied, what) in [
                (Varied::Iterations, "iterations"),
                (Varied::TimeStep, "time steps"),
            ] {
                if let Some(sp) = spread(ind, scene, model, varied) {
                    let _ = writeln!(
                        out,
                        "  {model}: sag across {what} {:.5}..{:.5} m ({:.2} % spread)",
                        sp.lo,
                        sp.hi,
                        100.0 * sp.rel
                    );
                }
            }
        }
    }
    out
}

/// A finite number as JSON, anything else as `null`.
fn num(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// One point as JSON.
fn point_json(p: &Point, pareto: bool) -> serde_json::Value {
    let mut v = serde_json::json!({
        "scene": p.scene,
        "substeps": p.substeps,
        "iterations": p.iterations,
        "solver": p.solver,
        "spring_mode": p.spring_mode,
        "ms_per_frame": num(p.ms_per_frame),
        "error": num(p.error),
        "value": num(p.value),
        "finite": p.finite,
        "pareto": pareto,
    });
    if let Some(e) = p.fem_error {
        v["fem_error"] = num(e);
    }
    v
}

/// The key of a substep length in the JSON (`"0.0333"` for 1/30 s).
#[must_use]
pub fn dt_key(dt: f64) -> String {
    format!("{dt:.4}")
}

/// `{"iterations": {"5": sag, …}, "dt": {"0.0333": sag, …}}` of one scene and model
/// (`null` for a run that did not stay finite).
fn independence_json(ind: &[IndependencePoint], scene: &str, model: &str) -> serde_json::Value {
    let mut its = serde_json::Map::new();
    let mut dts = serde_json::Map::new();
    for p in ind.iter().filter(|p| p.scene == scene && p.model == model) {
        let sag = if p.finite {
            num(p.sag)
        } else {
            serde_json::Value::Null
        };
        match p.varied {
            Varied::Iterations => its.insert(p.iterations.to_string(), sag),
            Varied::TimeStep => dts.insert(dt_key(p.substep_dt()), sag),
        };
    }
    let sp = |v| spread(ind, scene, model, v).map_or(serde_json::Value::Null, |s| num(s.rel));
    serde_json::json!({
        "iterations": its,
        "dt": dts,
        "spread": { "iterations": sp(Varied::Iterations), "dt": sp(Varied::TimeStep) },
    })
}

/// Everything `viscera-bench accuracy --json` prints (see `docs/accuracy.md`): `liver`
/// (the liver comparison, if it ran), `independence` (`iterations`, `dt`: viscera's
/// beam; `pbd`: classic PBD's beam; `liver`: the same for the liver, with its own
/// `pbd`), `points`, `fastest` (per budget: the setting within it on every scene),
/// `fastest_per_scene`, `pareto` and `references`.
#[must_use]
pub fn json(
    s: &Sweep,
    ind: &[IndependencePoint],
    liver: Option<&liver_fem::Report>,
    case: Option<&LiverCase>,
) -> serde_json::Value {
    let names = scene_names(s);
    let fronts: Vec<(&str, Vec<&Point>)> =
        names.iter().map(|&n| (n, pareto(&s.points, n))).collect();
    let pj = |p: &Point| point_json(p, on_front(&fronts, p));
    let mut fastest = serde_json::Map::new();
    let mut per_scene = serde_json::Map::new();
    for b in BUDGETS {
        let v = fastest_overall(&s.points, &names, b).map_or(serde_json::Value::Null, |o| {
            let p = o.per_scene[0];
            serde_json::json!({
                "scene": names.join("+"),
                "substeps": p.substeps,
                "iterations": p.iterations,
                "solver": p.solver,
                "spring_mode": p.spring_mode,
                "ms_per_frame": num(o.ms_per_frame),
                "error": num(o.error),
                "per_scene": o.per_scene.iter().map(|q| pj(q)).collect::<Vec<_>>(),
            })
        });
        fastest.insert(format!("{b}"), v);
    }
    for &n in &names {
        let mut per = serde_json::Map::new();
        for b in BUDGETS {
            per.insert(
                format!("{b}"),
                fastest_within(&s.points, n, b).map_or(serde_json::Value::Null, pj),
            );
        }
        per_scene.insert(n.to_string(), serde_json::Value::Object(per));
    }
    let mut independence = serde_json::Map::new();
    if ind.iter().any(|p| p.scene == "beam") {
        if let serde_json::Value::Object(m) = independence_json(ind, "beam", "method") {
            independence.extend(m);
        }
        independence.insert("pbd".into(), independence_json(ind, "beam", "pbd"));
    }
    if ind.iter().any(|p| p.scene == "liver") {
        let mut l = independence_json(ind, "liver", "method");
        l["pbd"] = independence_json(ind, "liver", "pbd");
        if ind.iter().any(|p| p.scene == "liver" && p.model == "xpbd") {
            l["xpbd"] = independence_json(ind, "liver", "xpbd");
        }
        independence.insert("liver".into(), l);
    }
    let mut out = serde_json::json!({
        "points": s.points.iter().map(pj).collect::<Vec<_>>(),
        "fastest": fastest,
        "fastest_per_scene": per_scene,
        "pareto": fronts.iter().map(|(n, f)| {
            (n.to_string(), serde_json::json!(f.iter().map(|p| pj(p)).collect::<Vec<_>>()))
        }).collect::<serde_json::Map<_, _>>(),
        "references": s.references.iter().map(|r| {
            let mut v = serde_json::json!({
                "scene": r.scene, "value": num(r.value), "ms_per_frame": num(r.ms_per_frame)
            });
            if let Some(e) = r.fem_error {
                v["fem_error"] = num(e);
            }
            v
        }).collect::<Vec<_>>(),
        "independence": independence,
    });
    if let Some(r) = liver {
        let method = r
            .variants
            .iter()
            .find(|v| v.name == "method" && v.fitted == r.config.fit);
        let q = |name: &str| {
            r.variants
                .iter()
                .find(|v| v.name == name && v.fitted == r.config.fit)
                .map_or(serde_json::Value::Null, |v| num(v.q_m))
        };
        out["liver"] = serde_json::json!({
            "q": { "method": q("method"), "pbd": q("pbd"), "msd": q("msd") },
            "mean_rel": method.map_or(serde_json::Value::Null, |m| num(m.mean_rel)),
            "max_rel": method.map_or(serde_json::Value::Null, |m| num(m.max_rel)),
            "fitted": r.config.fit,
            "ratios": {
                "method_over_pbd": num(r.ratios.method_over_pbd),
                "method_over_msd": num(r.ratios.method_over_msd),
            },
            "report": r.to_json(),
        });
    }
    if let Some(c) = case {
        out["liver_scene"] = serde_json::json!({
            "nodes": c.nodes(),
            "tets": c.tets(),
            "surface_nodes": c.surface_nodes(),
            "largest_dimension_m": c.largest_dimension_m(),
            "force_n": c.force_n(),
            "fem_material": c.fem().material,
            "fem_max_displacement_m": c.fem().max_displacement_m,
            "fem_tip_sag_m": c.fem_sag(),
        });
    }
    out
}
