//! The default cholecystectomy against its own converged run: how far each solver
//! setting's organs are from where a run at far finer settings puts them, and what
//! a frame costs.
//!
//! # The measure
//! The scene is [`DefaultScene`] with its scripted grasper (rest, drag, clamp; 300
//! frames of 1/60 s). A run at setting `s` records the positions of every organ node
//! (the liver's and the gallbladder's, not the tool's) every
//! [`SAMPLE_EVERY`] frames. Its error at sample `k` is the mean distance of those
//! nodes to the reference run's at the same frame,
//!
//! ```text
//! e_k = (1/N) Σ_i |x_i(s, t_k) − x_i(ref, t_k)|
//! ```
//!
//! reported in mm as the mean over the samples and the largest one, and as the mean
//! over the organs' largest rest dimension `L` (the liver comparison's scale). The
//! reference is the explicit mode at [`REFERENCE_SUBSTEPS`] substeps of
//! [`REFERENCE_SWEEPS`] sweeps (adaptive substepping off), the converged settings of
//! the accuracy sweep: every setting, whatever its integrator, is measured against the
//! same converged solution of the same model. Its own resolution is reported as the
//! distance between it and the run at half its substeps.
//!
//! The time is the wall clock of the 300 frames over 300, on the calling thread's
//! rayon pool (pin it with `taskset` and `--threads 1` for one-thread figures).

use std::time::Instant;

use viscera::glam::Vec3;
use viscera::scenes::DefaultScene;
use viscera::{SolverSettings, SpringMode};

/// Frames between two recorded samples.
pub const SAMPLE_EVERY: usize = 10;

/// Substeps of the reference run.
pub const REFERENCE_SUBSTEPS: u32 = 64;

/// Sweeps per substep of the reference run.
pub const REFERENCE_SWEEPS: u32 = 16;

/// One solver setting of the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CholeSetting {
    /// Spring mode.
    pub mode: SpringMode,
    /// Substeps per frame (the most, with `adaptive`).
    pub substeps: u32,
    /// Sweeps per substep.
    pub sweeps: u32,
    /// The scene's own settings (adaptive substepping as shipped) instead of fixed
    /// substeps: the default run.
    pub default: bool,
}

impl CholeSetting {
    /// Fixed `substeps` × `sweeps` in `mode`.
    #[must_use]
    pub fn fixed(mode: SpringMode, substeps: u32, sweeps: u32) -> Self {
        Self {
            mode,
            substeps,
            sweeps,
            default: false,
        }
    }

    /// The scene as shipped (explicit, adaptive substepping).
    #[must_use]
    pub fn shipped() -> Self {
        Self {
            mode: SpringMode::Explicit,
            substeps: 0,
            sweeps: 0,
            default: true,
        }
    }

    /// A label such as `vbd 4x2` or `default (explicit, adaptive)`.
    #[must_use]
    pub fn label(&self) -> String {
        if self.default {
            "default (explicit, adaptive)".to_string()
        } else {
            format!("{} {}x{}", self.mode.name(), self.substeps, self.sweeps)
        }
    }
}

/// What one run recorded.
#[derive(Clone, Debug)]
pub struct CholeRun {
    /// Organ node positions at every sample (m).
    pub samples: Vec<Vec<Vec3>>,
    /// Wall-clock milliseconds per frame.
    pub ms_per_frame: f64,
    /// Mean substeps a frame took.
    pub mean_substeps: f64,
    /// Faults the run reported.
    pub faults: u64,
    /// Largest gallbladder volume error over the run (relative).
    pub volume_error: f64,
}

/// One measured setting.
#[derive(Clone, Debug)]
pub struct CholePoint {
    /// The setting.
    pub setting: CholeSetting,
    /// Wall-clock milliseconds per frame.
    pub ms_per_frame: f64,
    /// Mean substeps a frame took.
    pub mean_substeps: f64,
    /// Mean over the samples of the mean node distance to the reference (mm).
    pub mean_mm: f64,
    /// Largest sample's mean node distance to the reference (mm).
    pub max_mm: f64,
    /// `mean_mm` over the organs' largest rest dimension.
    pub relative: f64,
    /// Faults the run reported.
    pub faults: u64,
    /// Largest gallbladder volume error over the run (relative).
    pub volume_error: f64,
}

/// The scene's organ nodes (world ids of its bodies' nodes).
fn organ_nodes(sc: &DefaultScene) -> Vec<usize> {
    sc.world
        .bodies()
        .iter()
        .flat_map(|b| b.nodes.start as usize..b.nodes.end as usize)
        .collect()
}

/// Run the scripted scene at `s` and record it.
///
/// # Errors
/// The settings' validation error (a substep or sweep count of 0).
pub fn run(s: CholeSetting) -> Result<CholeRun, String> {
    let mut sc = DefaultScene::new();
    if !s.default {
        let base = *sc.world.settings();
        let st = SolverSettings {
            spring_mode: s.mode,
            substeps: s.substeps,
            max_substeps: s.substeps,
            iterations: s.sweeps,
            ..base
        };
        sc.world.set_settings(st).map_err(|e| e.to_string())?;
    }
    let nodes = organ_nodes(&sc);
    let mut samples = Vec::new();
    let mut substeps = 0u64;
    let mut volume_error = 0.0_f64;
    let gallbladder = sc
        .world
        .bodies()
        .iter()
        .position(|b| b.name == "gallbladder")
        .unwrap_or(1);
    let t0 = Instant::now();
    for f in 0..sc.frames {
        sc.drive((f + 1) as f64 / 60.0);
        sc.world.step();
        substeps += u64::from(sc.world.last_substeps());
        volume_error = volume_error.max((sc.world.volume_ratio(gallbladder) - 1.0).abs());
        if (f + 1) % SAMPLE_EVERY == 0 {
            let x = sc.world.positions();
            samples.push(nodes.iter().map(|&i| x[i]).collect());
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    Ok(CholeRun {
        samples,
        ms_per_frame: 1e3 * secs / sc.frames as f64,
        mean_substeps: substeps as f64 / sc.frames as f64,
        faults: sc.world.fault_count(),
        volume_error,
    })
}

/// Mean over samples and largest sample of the mean node distance between two runs
/// (m); infinite where a run is not finite.
#[must_use]
pub fn distance(a: &CholeRun, b: &CholeRun) -> (f64, f64) {
    let mut sum = 0.0;
    let mut max = 0.0_f64;
    for (sa, sb) in a.samples.iter().zip(&b.samples) {
        let d: f64 = sa
            .iter()
            .zip(sb)
            .map(|(p, q)| f64::from(p.distance(*q)))
            .sum::<f64>()
            / sa.len().max(1) as f64;
        let d = if d.is_finite() { d } else { f64::INFINITY };
        sum += d;
        max = max.max(d);
    }
    (sum / a.samples.len().max(1) as f64, max)
}

/// The organs' largest rest dimension (m).
#[must_use]
pub fn organ_size() -> f64 {
    let sc = DefaultScene::new();
    let x = sc.world.positions();
    let (lo, hi) = organ_nodes(&sc).iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(a, b), &i| (a.min(x[i]), b.max(x[i])),
    );
    f64::from((hi - lo).max_element())
}

/// The reference run and its resolution: the mean and largest distance (m) between
/// it and the explicit run at half its substeps.
///
/// # Errors
/// As [`run`].
pub fn reference() -> Result<(CholeRun, (f64, f64)), String> {
    let fine = run(CholeSetting::fixed(
        SpringMode::Explicit,
        REFERENCE_SUBSTEPS,
        REFERENCE_SWEEPS,
    ))?;
    let half = run(CholeSetting::fixed(
        SpringMode::Explicit,
        REFERENCE_SUBSTEPS / 2,
        REFERENCE_SWEEPS,
    ))?;
    let d = distance(&half, &fine);
    Ok((fine, d))
}

/// Measure each setting against `reference`.
///
/// # Errors
/// As [`run`].
pub fn measure(settings: &[CholeSetting], reference: &CholeRun) -> Result<Vec<CholePoint>, String> {
    let size = organ_size();
    settings
        .iter()
        .map(|&s| {
            let r = run(s)?;
            let (mean, max) = distance(&r, reference);
            Ok(CholePoint {
                setting: s,
                ms_per_frame: r.ms_per_frame,
                mean_substeps: r.mean_substeps,
                mean_mm: 1e3 * mean,
                max_mm: 1e3 * max,
                relative: mean / size,
                faults: r.faults,
                volume_error: r.volume_error,
            })
        })
        .collect()
}
