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
//!
//! # Example
//!
//! A 6 cm soft-tissue cube, its bottom face pinned, a 0.2 N sideways pull on one top
//! corner, resting on a floor it cannot pass, stepped for a quarter of a second:
//!
//! ```
//! use viscera::geometry::procedural::{box_node_index, box_tets};
//! use viscera::glam::Vec3;
//! use viscera::{Collision, Material, SceneBuilder, SolverSettings};
//!
//! let cells = [3, 3, 3];
//! let mesh = box_tets(Vec3::ZERO, Vec3::splat(0.06), cells);
//! let mut scene = SceneBuilder::new();
//! let cube = scene.solid("cube", &mesh, &Material::soft_tissue());
//! let pinned = scene.pin_where(cube, |p| p.z < 1e-6); // rest positions, m
//! assert_eq!(pinned, 16); // the 4 × 4 nodes of the bottom face
//! let corner = box_node_index(cells, 3, 3, 3); // the top corner at (6, 6, 6) cm
//! scene
//!     .load(cube, corner, Vec3::new(0.2, 0.0, 0.0)) // N
//!     .collide(cube, Collision::surface(0.001))
//!     .plane(Vec3::Z, 0.0, 0.0) // the floor z = 0, hard
//!     .settings(SolverSettings {
//!         substeps: 8,
//!         iterations: 4,
//!         ..SolverSettings::default() // 1/60 s frames, gravity along −z
//!     });
//! let (mut world, report) = scene.build().expect("a valid scene");
//! println!("{:?}", report.warnings); // e.g. a spring pass past its stability bound
//!
//! for _ in 0..15 {
//!     world.step();
//! }
//! let body = &world.bodies()[cube.0 as usize];
//! let moved = world.positions()[body.node(corner).unwrap().0 as usize];
//! assert!(moved.x > 0.06, "the corner is pulled along +x: {moved}");
//! assert!(world.positions()[0] == mesh.positions[0], "pinned nodes stay");
//! assert!((world.volume_ratio(0) - 1.0).abs() < 0.05);
//! assert!(world.faults().is_empty());
//! ```

mod collision;
mod error;
mod renumber;
mod validate;

pub use error::{BuildError, BuildReport, ElementKind};

use crate::constraints::AttachmentId;
use crate::data::NodeKind;
use crate::geometry::{TetMesh, TriMesh};
use crate::material::Material;
use crate::solver::{Elements, SolverSettings, System};
use crate::tissue::Tissue;
use crate::tool::{ToolDesc, ToolId, ToolPose};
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

/// What a body is made of: per-spring constants ([`Material`], applied to every spring
/// as given) or a tissue in physical units ([`Tissue`], mapped onto the body's mesh by
/// [`crate::tissue::map_solid`] or [`crate::tissue::map_surface`]). The body methods
/// of [`SceneBuilder`] take `&Material`, `&Tissue` or a `BodyMaterial` (only borrows
/// of the two convert, so a call reads the same for both).
#[derive(Clone, Debug, PartialEq)]
pub enum BodyMaterial {
    /// Per-spring constants.
    Springs(Material),
    /// A tissue in physical units.
    Tissue(Tissue),
}

impl From<&Material> for BodyMaterial {
    fn from(m: &Material) -> Self {
        Self::Springs(*m)
    }
}

impl From<&Tissue> for BodyMaterial {
    fn from(t: &Tissue) -> Self {
        Self::Tissue(t.clone())
    }
}

#[derive(Clone, Debug)]
struct BodyDesc {
    name: String,
    shape: Shape,
    material: BodyMaterial,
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
    renumber: bool,
    /// Pins, kinematic marks, loads and mass overrides, applied to their bodies at
    /// build time (so a body may be referred to before it is added).
    marks: Vec<(u32, Mark)>,
    /// Collision shapes per body.
    collisions: Vec<(u32, Collision)>,
    /// Tools: their body, description and starting pose.
    tools: Vec<(u32, ToolDesc, ToolPose)>,
    /// Springs between bodies: (body a, node a, body b, node b, material).
    connections: Vec<(u32, u32, u32, u32, Material)>,
    /// Contact compliance and friction.
    contact: ContactParams,
}

/// How a body collides.
#[derive(Clone, Debug, PartialEq)]
pub struct Collision {
    /// Use the body's outer surface triangles (boundary of its tets, or its surface).
    pub triangles: bool,
    /// Use the surface's vertices as spheres of radius `thickness` (how surfaces touch
    /// each other: vertex against triangle).
    pub vertex_spheres: bool,
    /// Collision margin (m) of the triangles and radius of the vertex spheres, ≥ 0.
    pub thickness: f32,
    /// Extra spheres: (body-local node, radius in m), e.g. a coarse set for a solid.
    pub spheres: Vec<(u32, f32)>,
    /// Whether the body collides with itself.
    pub self_collision: bool,
}

impl Collision {
    /// Collide through the surface: triangles, and the vertices as spheres of radius
    /// `thickness`.
    #[must_use]
    pub fn surface(thickness: f32) -> Self {
        Self {
            triangles: true,
            vertex_spheres: true,
            thickness,
            spheres: Vec::new(),
            self_collision: false,
        }
    }

    /// Collide through the given spheres only.
    #[must_use]
    pub fn spheres(spheres: Vec<(u32, f32)>) -> Self {
        Self {
            triangles: false,
            vertex_spheres: false,
            thickness: 0.0,
            spheres,
            self_collision: false,
        }
    }
}

/// Contact compliance and Coulomb friction, shared by every contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParams {
    /// Compliance (m/N), ≥ 0; 0 is a hard contact.
    pub compliance: f32,
    /// Static friction coefficient, ≥ 0 (0: no friction).
    pub static_friction: f32,
    /// Dynamic friction coefficient, in `[0, static_friction]`.
    pub dynamic_friction: f32,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            compliance: 0.0,
            static_friction: 0.0,
            dynamic_friction: 0.0,
        }
    }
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

    fn push_body(&mut self, name: &str, shape: Shape, material: BodyMaterial) -> BodyId {
        self.bodies.push(BodyDesc {
            name: name.to_owned(),
            shape,
            material,
            pins: Vec::new(),
            kinematic: Vec::new(),
            loads: Vec::new(),
            masses: Vec::new(),
        });
        BodyId(self.bodies.len() as u32 - 1)
    }

    /// Add a solid body from a tet mesh, of a [`Material`] or a [`Tissue`].
    pub fn solid(
        &mut self,
        name: &str,
        mesh: &TetMesh,
        material: impl Into<BodyMaterial>,
    ) -> BodyId {
        self.push_body(name, Shape::Solid(mesh.clone()), material.into())
    }

    /// Add a hollow body from a closed triangle surface, of a [`Material`] or a
    /// [`Tissue`] (a membrane of the tissue's wall thickness).
    pub fn hollow(
        &mut self,
        name: &str,
        mesh: &TriMesh,
        material: impl Into<BodyMaterial>,
    ) -> BodyId {
        self.push_body(name, Shape::Hollow(mesh.clone()), material.into())
    }

    /// Add a custom body: point masses (kg) joined by `edges` (springs and strain
    /// limits as the material says; no volume constraint). A [`Tissue`] has no
    /// elements to map its moduli from here: [`build`](Self::build) refuses a custom
    /// body of a tissue ([`BuildError::InvalidMaterial`], field `tissue`).
    pub fn custom(
        &mut self,
        name: &str,
        positions: &[Vec3],
        masses: &[f32],
        edges: &[[u32; 2]],
        material: impl Into<BodyMaterial>,
    ) -> BodyId {
        let shape = Shape::Custom {
            positions: positions.to_vec(),
            masses: masses.to_vec(),
            edges: edges.to_vec(),
        };
        self.push_body(name, shape, material.into())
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

    /// Make `body` collide (with other colliding bodies and tools).
    pub fn collide(&mut self, body: BodyId, collision: Collision) -> &mut Self {
        self.collisions.push((body.0, collision));
        self
    }

    /// Contact compliance and friction for the whole scene.
    pub fn contact_params(&mut self, params: ContactParams) -> &mut Self {
        self.contact = params;
        self
    }

    /// A spring between node `node_a` of `body_a` and node `node_b` of `body_b`, with
    /// the spring parameters (`k1`, `k2`, `b1`) of `material`: connective tissue such
    /// as the membrane between two organs.
    pub fn connect(
        &mut self,
        body_a: BodyId,
        node_a: u32,
        body_b: BodyId,
        node_b: u32,
        material: &Material,
    ) -> &mut Self {
        self.connections
            .push((body_a.0, node_a, body_b.0, node_b, *material));
        self
    }

    /// Add a tool at `pose`: its spheres become kinematic nodes of a body of its own
    /// that collides with every colliding body; move it with
    /// [`World::set_tool_pose`].
    pub fn tool(&mut self, name: &str, desc: &ToolDesc, pose: ToolPose) -> ToolId {
        let positions: Vec<Vec3> = desc
            .spheres
            .iter()
            .map(|s| pose.transform(desc, s.part, s.local))
            .collect();
        let masses = vec![1.0e-3; positions.len()];
        let material = Material {
            springs: false,
            strain_limit: None,
            volume_compliance: None,
            ..Material::soft_tissue()
        };
        let body = self.custom(name, &positions, &masses, &[], &material);
        let all: Vec<u32> = (0..positions.len() as u32).collect();
        self.kinematic(body, &all);
        let spheres = desc
            .spheres
            .iter()
            .enumerate()
            .map(|(i, s)| (i as u32, s.radius))
            .collect();
        self.collide(body, Collision::spheres(spheres));
        self.tools.push((body.0, desc.clone(), pose));
        ToolId(self.tools.len() as u32 - 1)
    }

    /// Solver settings.
    pub fn settings(&mut self, settings: SolverSettings) -> &mut Self {
        self.settings = settings;
        self
    }

    /// Renumber each body's nodes in a spatial (Morton) order at build time (default
    /// off), so that memory follows space: the kernels' gathers then hit the caches on
    /// large meshes with a scattered node order, as segmentation and meshing tools
    /// often write them. A body keeps its range of world ids; use
    /// [`crate::world::Body::node`] to find a mesh node's world id (positions and
    /// every per-node array are in world-id order).
    pub fn renumber_nodes(&mut self, on: bool) -> &mut Self {
        self.renumber = on;
        self
    }

    /// Validate and build the world.
    ///
    /// # Errors
    /// The first problem found, naming the body and the element or node.
    ///
    /// ```
    /// use viscera::geometry::procedural::box_tets;
    /// use viscera::glam::Vec3;
    /// use viscera::{BuildError, Material, SceneBuilder};
    ///
    /// let mesh = box_tets(Vec3::ZERO, Vec3::splat(0.01), [1, 1, 1]); // 8 nodes
    /// let mut scene = SceneBuilder::new();
    /// let cube = scene.solid("cube", &mesh, &Material::soft_tissue());
    /// scene.pin(cube, &[0, 8]); // node 8 does not exist
    /// let err = scene.build().unwrap_err();
    /// assert!(matches!(err, BuildError::NodeOutOfRange { .. }));
    /// println!("{err}"); // names the body, the node and the count
    /// ```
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
        let mut el = Elements::default();
        let mut bodies = Vec::with_capacity(self.bodies.len());
        let mut report = BuildReport::default();
        for (b, desc) in descs.iter().enumerate() {
            let body = validate::add_body(&mut sys, &mut el, b as u32, desc, &mut report)?;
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
        collision::add_connections(&sys, &mut el, &bodies, &self.connections)?;
        collision::add_colliders(&mut sys, &bodies, &self.collisions, self.contact)?;
        let mut tools = collision::add_tools(&mut sys, &bodies, &self.tools)?;
        if self.renumber {
            renumber::renumber(&mut sys, &mut el, &mut bodies, &mut tools);
        }
        sys.set_elements(el);
        let world = World::new(sys, bodies, tools, self.settings);
        report.warnings.extend(world.stability().warnings());
        Ok((world, report))
    }
}
