//! Scene building: meshes and materials in, a validated [`World`] out.
//!
//! A [`SceneBuilder`] records bodies (solid tet meshes, hollow closed surfaces, or
//! custom point masses with edges), pins, kinematic nodes, loads, attachments, planes
//! and settings. [`SceneBuilder::build`] checks everything, then lays the bodies out in
//! the arenas: body `b`'s node `k` becomes world node `offset_b + k`.
//!
//! What a body becomes:
//! - **solid** (tet mesh): lumped masses `ρ V_t / 4` per tet corner; one spring per
//!   unique tet edge (if the material has springs); a strain limit on each such edge
//!   (if it has limits); a volume constraint per tet (if it has a volume compliance).
//! - **hollow** (closed triangle surface): masses `ρ h A_t / 3` per triangle corner (h
//!   the wall thickness); springs and strain limits on the unique triangle edges; one
//!   global volume constraint (if it has a volume compliance; the surface must then be
//!   closed, manifold and consistently wound; a surface wound inward is flipped).
//! - **custom**: the given point masses and edges (springs and strain limits as for a
//!   solid), for tests and special set-ups.
//!
//! Validation never panics; the first problem found is returned as a [`BuildError`]
//! naming the body and element, and changes made on the way (re-oriented tets,
//! flipped surfaces) are listed in the [`BuildReport`].

mod error;
mod validate;

pub use error::{BuildError, BuildReport, ElementKind};

use crate::constraints::AttachmentId;
use crate::data::NodeKind;
use crate::geometry::{TetMesh, TriMesh};
use crate::material::Material;
use crate::solver::{SolverSettings, System};
use crate::world::{Body, World};
use glam::Vec3;

/// Index of a body in a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct BodyId(pub u32);

#[derive(Clone, Debug)]
enum Shape {
    Solid(TetMesh),
    Hollow(TriMesh),
    Custom {
        positions: Vec<Vec3>,
        masses: Vec<f32>,
        edges: Vec<[u32; 2]>,
    },
}

#[derive(Clone, Debug)]
struct BodyDesc {
    name: String,
    shape: Shape,
    material: Material,
    pins: Vec<u32>,
    kinematic: Vec<u32>,
    loads: Vec<(u32, Vec3)>,
    masses: Vec<(u32, f32)>,
}

/// Records a scene, then validates and builds it.
#[derive(Clone, Debug, Default)]
pub struct SceneBuilder {
    bodies: Vec<BodyDesc>,
    attachments: Vec<(u32, u32, Vec3, f32)>,
    planes: Vec<(Vec3, f32, f32)>,
    settings: SolverSettings,
    /// Pins, kinematic marks, loads and mass overrides, applied to their bodies at
    /// build time (so a body may be referred to before it is added).
    marks: Vec<(u32, Mark)>,
}

#[derive(Clone, Debug)]
enum Mark {
    Pin(Vec<u32>),
    Kinematic(Vec<u32>),
    Load(u32, Vec3),
    Mass(u32, f32),
}

impl Mark {
    fn what(&self) -> &'static str {
        match self {
            Self::Pin(_) => "pin",
            Self::Kinematic(_) => "kinematic mark",
            Self::Load(..) => "load",
            Self::Mass(..) => "mass override",
        }
    }

    fn apply(&self, d: &mut BodyDesc) {
        match self {
            Self::Pin(n) => d.pins.extend_from_slice(n),
            Self::Kinematic(n) => d.kinematic.extend_from_slice(n),
            Self::Load(n, f) => d.loads.push((*n, *f)),
            Self::Mass(n, m) => d.masses.push((*n, *m)),
        }
    }
}

impl SceneBuilder {
    /// An empty scene with default settings.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    fn push_body(&mut self, name: &str, shape: Shape, material: &Material) -> BodyId {
        self.bodies.push(BodyDesc {
            name: name.to_owned(),
            shape,
            material: *material,
            pins: Vec::new(),
            kinematic: Vec::new(),
            loads: Vec::new(),
            masses: Vec::new(),
        });
        BodyId(self.bodies.len() as u32 - 1)
    }

    /// Add a solid body from a tet mesh.
    pub fn solid(&mut self, name: &str, mesh: &TetMesh, material: &Material) -> BodyId {
        self.push_body(name, Shape::Solid(mesh.clone()), material)
    }

    /// Add a hollow body from a closed triangle surface.
    pub fn hollow(&mut self, name: &str, mesh: &TriMesh, material: &Material) -> BodyId {
        self.push_body(name, Shape::Hollow(mesh.clone()), material)
    }

    /// Add a custom body: point masses (kg) joined by `edges` (springs and strain
    /// limits as the material says; no volume constraint).
    pub fn custom(
        &mut self,
        name: &str,
        positions: &[Vec3],
        masses: &[f32],
        edges: &[[u32; 2]],
        material: &Material,
    ) -> BodyId {
        let shape = Shape::Custom {
            positions: positions.to_vec(),
            masses: masses.to_vec(),
            edges: edges.to_vec(),
        };
        self.push_body(name, shape, material)
    }

    fn node_count(&self, body: BodyId) -> usize {
        self.bodies
            .get(body.0 as usize)
            .map_or(0, |b| match &b.shape {
                Shape::Solid(m) => m.positions.len(),
                Shape::Hollow(m) => m.positions.len(),
                Shape::Custom { positions, .. } => positions.len(),
            })
    }

    fn positions(&self, body: BodyId) -> &[Vec3] {
        self.bodies
            .get(body.0 as usize)
            .map_or(&[], |b| match &b.shape {
                Shape::Solid(m) => &m.positions,
                Shape::Hollow(m) => &m.positions,
                Shape::Custom { positions, .. } => positions,
            })
    }

    /// Pin nodes (body-local indices) of `body`. Unknown bodies or nodes are reported
    /// by [`build`](Self::build).
    pub fn pin(&mut self, body: BodyId, nodes: &[u32]) -> &mut Self {
        self.marks.push((body.0, Mark::Pin(nodes.to_vec())));
        self
    }

    /// Pin every node of `body` whose rest position satisfies `pred`; returns how many.
    pub fn pin_where(&mut self, body: BodyId, pred: impl Fn(Vec3) -> bool) -> usize {
        let sel: Vec<u32> = (0..self.node_count(body) as u32)
            .filter(|&i| pred(self.positions(body)[i as usize]))
            .collect();
        let n = sel.len();
        self.pin(body, &sel);
        n
    }

    /// Mark nodes of `body` kinematic: the caller moves them with
    /// [`World::set_kinematic_target`].
    pub fn kinematic(&mut self, body: BodyId, nodes: &[u32]) -> &mut Self {
        self.marks.push((body.0, Mark::Kinematic(nodes.to_vec())));
        self
    }

    /// A constant external force (N) on a node of `body` (changeable later with
    /// [`World::set_external_force`]).
    pub fn load(&mut self, body: BodyId, node: u32, force: Vec3) -> &mut Self {
        self.marks.push((body.0, Mark::Load(node, force)));
        self
    }

    /// Override the lumped mass (kg) of a node of `body`.
    pub fn node_mass(&mut self, body: BodyId, node: u32, mass: f32) -> &mut Self {
        self.marks.push((body.0, Mark::Mass(node, mass)));
        self
    }

    /// Attach a node of `body` to a target point with compliance `alpha` (m/N).
    /// Returns the attachment's id in the built world.
    pub fn attach(&mut self, body: BodyId, node: u32, target: Vec3, alpha: f32) -> AttachmentId {
        self.attachments.push((body.0, node, target, alpha));
        AttachmentId(self.attachments.len() as u32 - 1)
    }

    /// A plane `normal · x = offset` that every dynamic node stays above, with
    /// compliance `alpha` (m/N).
    pub fn plane(&mut self, normal: Vec3, offset: f32, alpha: f32) -> &mut Self {
        self.planes.push((normal, offset, alpha));
        self
    }

    /// Solver settings.
    pub fn settings(&mut self, settings: SolverSettings) -> &mut Self {
        self.settings = settings;
        self
    }

    /// Validate and build the world.
    ///
    /// # Errors
    /// The first problem found, naming the body and the element or node.
    pub fn build(&self) -> Result<(World, BuildReport), BuildError> {
        self.settings.validate()?;
        let mut descs = self.bodies.clone();
        for (body, mark) in &self.marks {
            let Some(d) = descs.get_mut(*body as usize) else {
                return Err(BuildError::BodyOutOfRange {
                    what: mark.what(),
                    body: *body,
                    body_count: self.bodies.len(),
                });
            };
            mark.apply(d);
        }
        let mut sys = System::default();
        let mut bodies = Vec::with_capacity(self.bodies.len());
        let mut report = BuildReport::default();
        for (b, desc) in descs.iter().enumerate() {
            let body = validate::add_body(&mut sys, b as u32, desc, &mut report)?;
            bodies.push(body);
        }
        for (n, (normal, offset, alpha)) in self.planes.iter().enumerate() {
            // Scale by the largest component first, so a huge but finite normal does
            // not overflow to an infinite length.
            let big = normal.abs().max_element();
            let unit = if big.is_finite() && big > 0.0 {
                (*normal / big).normalize_or_zero()
            } else {
                Vec3::ZERO
            };
            if !(unit != Vec3::ZERO && offset.is_finite()) {
                return Err(BuildError::InvalidValue {
                    what: format!("plane {n}"),
                    reason: "normal must be finite and non-zero, offset finite",
                });
            }
            if !(alpha.is_finite() && *alpha >= 0.0) {
                return Err(BuildError::InvalidValue {
                    what: format!("plane {n}"),
                    reason: "compliance must be finite and >= 0",
                });
            }
            sys.planes.push(unit, *offset, *alpha, sys.nodes.len());
        }
        for &(b, node, target, alpha) in &self.attachments {
            let Some(body) = bodies.get(b as usize) else {
                return Err(BuildError::BodyOutOfRange {
                    what: "attachment",
                    body: b,
                    body_count: bodies.len(),
                });
            };
            let body: &Body = body;
            let count = body.node_count();
            if node as usize >= count {
                return Err(BuildError::NodeOutOfRange {
                    body: b,
                    name: body.name.clone(),
                    what: "attachment",
                    node,
                    node_count: count,
                });
            }
            if !(target.is_finite() && alpha.is_finite() && alpha >= 0.0) {
                return Err(BuildError::InvalidValue {
                    what: format!("attachment of body {b} node {node}"),
                    reason: "target must be finite and compliance finite and >= 0",
                });
            }
            let g = body.nodes.start + node;
            if sys.nodes.kinds[g as usize] != NodeKind::Dynamic {
                report.warnings.push(format!(
                    "attachment of body {b} node {node}: the node is pinned or kinematic, the attachment has no effect"
                ));
            }
            sys.attachments.push(g, target, alpha, 0.0);
        }
        sys.refresh_plan();
        let world = World::new(sys, bodies, self.settings);
        report.warnings.extend(world.stability().warnings());
        Ok((world, report))
    }
}
