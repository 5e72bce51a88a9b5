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
//! - **beam** ([`SweepScene::Beam`]): the cantilever measurement scene
//!   ([`viscera::scenes::beam`], soft tissue, pinned at `x = 0`, under gravity), run
//!   for a fixed time; the measure is the free end's mean sag (m), the error
//!   `|sag − sag_ref| / |sag_ref|`.
//! - **cube creep** ([`SweepScene::CubeCreep`]): the creep experiment's cube
//!   ([`viscera::experiments::cube_scene`], `b1 = 1 N·s/m`) under a constant 0.15 N
//!   downward load on its top centre node; the measure is the node's displacement
//!   curve over 1.5 s, the error the largest distance between the curve and the
//!   reference curve (sampled at every frame) over the reference's largest
//!   displacement.
//! - **liver** ([`SweepScene::Liver`], [`LiverCase`]): the liver set-up of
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
pub enum SweepScene {
    /// The cantilever beam under gravity (sag error).
    Beam,
    /// The creep cube under a constant load (displacement-curve error).
    CubeCreep,
    /// The liver under load (settled-shape error against the converged run and the
    /// FEM).
    Liver,
}

impl SweepScene {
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

impl std::str::FromStr for SweepScene {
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

mod grid;
mod independence;
mod liver;
mod report;

pub use grid::*;
pub use independence::*;
pub use liver::*;
pub use report::*;
