//! Independence: the settled sag against the iteration count and the substep length, viscera beside classic PBD.

use super::*;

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
/// [module docs](crate::sweep)), for viscera's method and for classic PBD: the free end's sag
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
