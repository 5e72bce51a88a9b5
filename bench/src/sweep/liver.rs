//! The liver scene of the sweep: the liver comparison's set-up, its reference and its measure.

use super::*;

/// Default requested node count of the sweep's liver (the mesh has 246 nodes, 738 tets).
pub const LIVER_NODES: usize = 250;
/// Default simulated time of a liver run (s): the 0.5 s ramp, then the held load.
pub const LIVER_SECONDS: f64 = 3.0;
/// Frames at the end of a liver run whose mean positions are its settled shape.
pub const LIVER_WINDOW_FRAMES: usize = 30;
/// Time over which the liver's load is ramped in (s).
pub const LIVER_RAMP_SECONDS: f64 = 0.5;

/// The liver under load, set up once: the mesh, its fixed and loaded nodes, the load
/// and the FEM solution under it (see the [module docs](crate::sweep)).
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
    pub(super) fn method_run(&self, s: Setting, seconds: f64) -> Result<LiverRun, String> {
        let st = settings_with(liver_base_settings(), s)?;
        let mut w = self.world(&Material::liver(), st)?;
        self.settle(&mut w, seconds, LIVER_WINDOW_FRAMES)
    }
}

/// The liver runs' base settings: 60 Hz frames, otherwise the defaults (no gravity is
/// added by [`LiverCase::world`]).
pub(super) fn liver_base_settings() -> SolverSettings {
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
