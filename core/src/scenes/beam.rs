//! A cantilever beam: a measurement scene with a regular mesh of any size.
//!
//! A box of [`LENGTH`] × [`WIDTH`] × [`WIDTH`] (0.2 m × 0.04 m × 0.04 m) from
//! `(0, −0.02, −0.02)` m, meshed by [`box_tets`] with `nx × m × m` cells (six tets
//! each), its `x = 0` face pinned, under gravity `(0, 0, −9.81) m/s²`, released from
//! rest. The construction is that of the beam-volume experiment
//! ([`crate::experiments::beam_volume`]), twice as large in every direction.
//!
//! # Resolution
//!
//! The node count is `(nx + 1)(m + 1)²`. For a request `N`, every `m` in `1..=1024`
//! gets `nx = round(N / (m + 1)²) − 1` (clamped into `1..=1024`); among the choices
//! whose count is within 3 % of `N` the one whose cells are closest to cubes (smallest
//! `|ln(dx / dy)|`, `dx = LENGTH / nx`, `dy = WIDTH / m`) is taken, or the closest count
//! if none is within 3 %. 650 nodes are `25 × 4 × 4` cells, 100 000 nodes `136 × 26 ×
//! 26` (99 873 nodes).
//!
//! # Material
//!
//! [`Material::soft_tissue`] at every resolution, as the organ scenes keep their
//! materials: 1000 kg/m³, `k1 = 2e5 N/m³`, `k2 = 10 N/m` per spring (`e* ≈ 4.1 mm`),
//! `b1 = 0.05 N·s/m`, `b0 = 0.01 N·s/m` per node, strain limits ±50 %, tet volumes with
//! bulk modulus 20 kPa. Tissue this soft cannot carry a 0.2 m span: the beam droops
//! from its root (its free end settles about 0.29 m below its rest height at 650 nodes,
//! 1 to 2 s after release). With the spring parameters per element and the node masses
//! `∝ h³`, a finer mesh is softer and more heavily damped against its masses, so it
//! droops more slowly; in exchange the scene stays finite at any resolution at the
//! scene settings, where a material scaled to a resolution-independent modulus
//! (`k ∝ h`) runs far past the explicit springs' stability bound on fine meshes and
//! jitters. The beam-volume experiment's stiffer material (`k2 = 400 N/m`) diverges at
//! these settings already at 650 nodes. Settings: those of
//! [`scene_settings`] (60 frames/s, 8 substeps, 4 iterations).

use super::scene_settings;
use crate::geometry::procedural::{box_face_nodes, box_tets};
use crate::material::Material;
use crate::{BuildError, BuildReport, NodeId, SceneBuilder, World};
use glam::Vec3;

/// Default node count (650, the cholecystectomy's organ total).
pub const DEFAULT_NODES: usize = 650;

/// Length of the beam along `x` (m).
pub const LENGTH: f32 = 0.2;

/// Width and height of the beam (m).
pub const WIDTH: f32 = 0.04;

/// Cells `[nx, m, m]` of the beam with about `nodes` nodes (see the module docs).
#[must_use]
pub fn beam_cells(nodes: usize) -> [u32; 3] {
    let target = nodes.max(1) as f64;
    let mut best: Option<(bool, f64, [u32; 3])> = None;
    for m in 1..=1024_u32 {
        let layer = f64::from((m + 1) * (m + 1));
        if layer > 2.0 * target && m > 1 {
            break;
        }
        let nx = ((target / layer).round() - 1.0).clamp(1.0, 1024.0) as u32;
        let count = f64::from(nx + 1) * layer;
        let rel = (count / target - 1.0).abs();
        let aspect = (f64::from(LENGTH) / f64::from(nx) / (f64::from(WIDTH) / f64::from(m)))
            .ln()
            .abs();
        let close = rel <= 0.03;
        let score = if close { aspect } else { rel };
        let better = match best {
            None => true,
            Some((c, s, _)) => (close && !c) || (close == c && score < s),
        };
        if better {
            best = Some((close, score, [nx, m, m]));
        }
    }
    best.map_or([1, 1, 1], |b| b.2)
}

/// The cell size `h = (dx dy dz)^(1/3)` of the beam with `cells` cells (m).
#[must_use]
pub fn cell_size(cells: [u32; 3]) -> f32 {
    let [nx, ny, nz] = cells.map(|c| c.max(1) as f32);
    (LENGTH / nx * WIDTH / ny * WIDTH / nz).cbrt()
}

/// The cantilever scene (see the module docs).
#[derive(Clone, Debug)]
pub struct BeamScene {
    /// The world (one body, the beam).
    pub world: World,
    /// What the builder reported (warnings included).
    pub report: BuildReport,
    /// Frames of the scripted run (120, 2 s).
    pub frames: usize,
    /// Cells `[nx, ny, nz]` of the mesh.
    pub cells: [u32; 3],
    /// The pinned nodes (the `x = 0` face).
    pub pinned: Vec<NodeId>,
    /// The free end's nodes (the `x = LENGTH` face).
    pub tip: Vec<NodeId>,
}

impl BeamScene {
    /// The scene with [`DEFAULT_NODES`] nodes.
    ///
    /// # Panics
    /// Never: the default build is covered by the tests.
    #[must_use]
    pub fn new() -> Self {
        Self::with_nodes(DEFAULT_NODES).expect("the beam scene is valid")
    }

    /// The scene with about `nodes` nodes (see the module docs for the cells).
    ///
    /// # Errors
    /// What [`SceneBuilder::build`] reports.
    pub fn with_nodes(nodes: usize) -> Result<Self, BuildError> {
        let cells = beam_cells(nodes);
        let mesh = box_tets(
            Vec3::new(0.0, -0.5 * WIDTH, -0.5 * WIDTH),
            Vec3::new(LENGTH, WIDTH, WIDTH),
            cells,
        );
        let mut scene = SceneBuilder::new();
        let beam = scene.solid("beam", &mesh, &Material::soft_tissue());
        let pinned = box_face_nodes(cells, 0, false);
        scene.pin(beam, &pinned);
        scene.settings(scene_settings());
        let (world, report) = scene.build()?;
        Ok(Self {
            world,
            report,
            frames: 120,
            cells,
            pinned: pinned.into_iter().map(NodeId).collect(),
            tip: box_face_nodes(cells, 0, true)
                .into_iter()
                .map(NodeId)
                .collect(),
        })
    }

    /// How far the free end has sagged (m): its nodes' mean rest `z` minus their mean
    /// current `z` (positive downward).
    #[must_use]
    pub fn tip_sag(&self) -> f32 {
        let n = self.world.nodes();
        let sum: f32 = self
            .tip
            .iter()
            .map(|&i| n.rest_positions[i.0 as usize].z - n.positions[i.0 as usize].z)
            .sum();
        sum / self.tip.len().max(1) as f32
    }

    /// Nothing changes during the run: the beam has no inputs. (For symmetry with the
    /// other scenes' `drive`; `t` in s.)
    pub fn drive(&mut self, t: f64) {
        let _ = (self, t);
    }
}

impl Default for BeamScene {
    fn default() -> Self {
        Self::new()
    }
}
