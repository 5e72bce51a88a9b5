//! `SceneBuilder`: a scene from numpy arrays (bodies, marks, loads, planes,
//! collisions, graspers, settings), then `build()`.

use crate::arrays;
use crate::errors::{guard, range, BuildError};
use crate::params::{body_material, pose_arg, PySettings};
use crate::world::{PyWorld, Source};
use pyo3::prelude::*;
use viscera::geometry::{TetMesh, TriMesh};
use viscera::{BodyId, Collision, ContactParams, SceneBuilder, ToolDesc};

/// A scene being recorded: add bodies from arrays, mark nodes, add loads, planes,
/// collisions and graspers, set the solver settings, then `build()` a `World`.
///
/// Bodies and tools share one numbering (a grasper's spheres form a body of their
/// own), in the order they are added; node indices given here are the body's own
/// (its mesh's order, from 0). The arrays are copied. Indices and values are checked
/// by `build()`, whose `BuildError` names the body and the element or node at fault
/// (`body 0 'box': tet 5 refers to node 99, but the body has 27 nodes`). Building
/// does not consume the builder: it can build again.
#[pyclass(module = "viscera", name = "SceneBuilder")]
pub struct PyBuilder {
    scene: SceneBuilder,
    bodies: u32,
}

impl PyBuilder {
    fn body(&self, body: i64, what: &str) -> PyResult<BodyId> {
        match u32::try_from(body) {
            Ok(b) if b < self.bodies => Ok(BodyId(b)),
            _ => Err(range(format!(
                "{what}: body {body} does not exist (the builder has {} bodies)",
                self.bodies
            ))),
        }
    }

    fn push(&mut self, id: BodyId) -> u32 {
        self.bodies += 1;
        id.0
    }
}

#[pymethods]
impl PyBuilder {
    #[new]
    fn new() -> Self {
        Self {
            scene: SceneBuilder::new(),
            bodies: 0,
        }
    }

    /// Add a solid body from a tet mesh: `nodes` an `(n, 3)` array of positions (m),
    /// `tets` an `(m, 4)` integer array of node indices (either orientation;
    /// negative tets are turned and reported in `World.warnings`). `material` is a
    /// `Material`, a `Tissue`, a preset name (`"liver"`, `"tissue:liver"`) or None
    /// (soft tissue). Returns the body's index.
    #[pyo3(signature = (nodes, tets, material = None, name = "solid"))]
    fn add_solid(
        &mut self,
        nodes: &Bound<'_, PyAny>,
        tets: &Bound<'_, PyAny>,
        material: Option<&Bound<'_, PyAny>>,
        name: &str,
    ) -> PyResult<u32> {
        guard(|| {
            let positions = arrays::points(nodes, "nodes")?;
            let tets = arrays::tuples::<4>(tets, "tets")?;
            let material = body_material(material)?;
            let mesh = TetMesh { positions, tets };
            let id = self.scene.solid(name, &mesh, material);
            Ok(self.push(id))
        })
    }

    /// Add a hollow body from a closed triangle surface: `nodes` `(n, 3)` (m),
    /// `triangles` `(m, 3)` node indices wound counter-clockwise seen from outside (a
    /// surface wound inward throughout is flipped and reported). Its mass is its area
    /// times the material's wall thickness times the density. Returns the body's
    /// index.
    #[pyo3(signature = (nodes, triangles, material = None, name = "hollow"))]
    fn add_hollow(
        &mut self,
        nodes: &Bound<'_, PyAny>,
        triangles: &Bound<'_, PyAny>,
        material: Option<&Bound<'_, PyAny>>,
        name: &str,
    ) -> PyResult<u32> {
        guard(|| {
            let positions = arrays::points(nodes, "nodes")?;
            let triangles = arrays::tuples::<3>(triangles, "triangles")?;
            let material = body_material(material)?;
            let mesh = TriMesh {
                positions,
                triangles,
            };
            let id = self.scene.hollow(name, &mesh, material);
            Ok(self.push(id))
        })
    }

    /// Pin nodes of `body` (its own indices, a 1-D integer array): they never move.
    fn pin(&mut self, body: i64, nodes: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| {
            let id = self.body(body, "pin")?;
            let nodes = arrays::index_list(nodes, "nodes")?;
            self.scene.pin(id, &nodes);
            Ok(())
        })
    }

    /// Mark nodes of `body` kinematic: the program moves them with
    /// `World.set_kinematic_target` (which takes world node ids:
    /// `World.body_node`).
    fn kinematic(&mut self, body: i64, nodes: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| {
            let id = self.body(body, "kinematic")?;
            let nodes = arrays::index_list(nodes, "nodes")?;
            self.scene.kinematic(id, &nodes);
            Ok(())
        })
    }

    /// A constant external force `force` (N, 3 floats) on node `node` of `body`;
    /// change it later with `World.set_external_force`.
    fn add_load(&mut self, body: i64, node: u32, force: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| {
            let id = self.body(body, "add_load")?;
            let f = arrays::vec3(force, "force")?;
            self.scene.load(id, node, f);
            Ok(())
        })
    }

    /// Set the lumped mass (kg, > 0) of node `node` of `body`.
    fn set_node_mass(&mut self, body: i64, node: u32, mass: f32) -> PyResult<()> {
        guard(|| {
            let id = self.body(body, "set_node_mass")?;
            self.scene.node_mass(id, node, mass);
            Ok(())
        })
    }

    /// A plane `normal · x = offset` (`normal` any non-zero length, normalised;
    /// `offset` in m) that every dynamic node stays above, with compliance
    /// `compliance` (m/N, 0 hard). Planes are numbered in the order they are added
    /// (`World.set_plane_offset`).
    #[pyo3(signature = (normal, offset, compliance = 0.0))]
    fn add_plane(
        &mut self,
        normal: &Bound<'_, PyAny>,
        offset: f32,
        compliance: f32,
    ) -> PyResult<()> {
        guard(|| {
            let n = arrays::vec3(normal, "normal")?;
            self.scene.plane(n, offset, compliance);
            Ok(())
        })
    }

    /// Make `body` collide through its outer surface (triangles, and its vertices as
    /// spheres of radius `thickness`, m, ≥ 0) with every other colliding body and
    /// with the tools.
    #[pyo3(signature = (body, thickness = 0.0))]
    fn collide_surface(&mut self, body: i64, thickness: f32) -> PyResult<()> {
        guard(|| {
            let id = self.body(body, "collide_surface")?;
            self.scene.collide(id, Collision::surface(thickness));
            Ok(())
        })
    }

    /// Contact compliance (m/N, 0 hard) and Coulomb friction coefficients (static ≥
    /// dynamic ≥ 0) for every contact of the scene (default: hard, frictionless).
    #[pyo3(signature = (compliance = 0.0, static_friction = 0.0, dynamic_friction = 0.0))]
    fn set_contact(
        &mut self,
        compliance: f32,
        static_friction: f32,
        dynamic_friction: f32,
    ) -> PyResult<()> {
        guard(|| {
            self.scene.contact_params(ContactParams {
                compliance,
                static_friction,
                dynamic_friction,
            });
            Ok(())
        })
    }

    /// Add a laparoscopic grasper at `pose` (a `Pose`, default the origin with the
    /// jaws open): a 5 mm shaft along the tool's +z from the hinge at the tool
    /// origin, two 20 mm jaws along -z, all kinematic spheres that collide with every
    /// colliding body. Closing the jaws below 0.15 rad grasps the tissue between
    /// them. Returns the tool's index (its spheres also take the next body index).
    #[pyo3(signature = (pose = None, name = "grasper"))]
    fn add_grasper(&mut self, pose: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<u32> {
        guard(|| {
            let pose = match pose {
                Some(p) => pose_arg(p, "pose")?,
                None => viscera::ToolPose::default(),
            };
            let tool = self.scene.tool(name, &ToolDesc::grasper(), pose);
            self.bodies += 1;
            Ok(tool.0)
        })
    }

    /// Replace the solver settings (checked now).
    fn set_settings(&mut self, settings: &PySettings) -> PyResult<()> {
        guard(|| {
            settings
                .inner
                .validate()
                .map_err(|e| crate::errors::invalid(e.to_string()))?;
            self.scene.settings(settings.inner);
            Ok(())
        })
    }

    /// Renumber each body's nodes in a spatial order when building (faster stepping
    /// of large scattered meshes). A body keeps its range of world node ids, but its
    /// mesh node `k` is no longer world node `first + k`: use `World.body_node`.
    #[pyo3(signature = (on = true))]
    fn renumber_nodes(&mut self, on: bool) -> PyResult<()> {
        guard(|| {
            self.scene.renumber_nodes(on);
            Ok(())
        })
    }

    /// Number of bodies added so far (tools included).
    #[getter]
    fn body_count(&self) -> u32 {
        self.bodies
    }

    /// Validate and build the scene into a new `World`. Raises `BuildError` with
    /// the engine's message on an invalid scene; the builder is left as it was.
    fn build(&self, py: Python<'_>) -> PyResult<PyWorld> {
        guard(|| {
            let scene = &self.scene;
            let built = py.detach(|| {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| scene.build()))
            });
            let (world, report) = match built {
                Ok(r) => r.map_err(|e| BuildError::new_err(e.to_string()))?,
                Err(p) => std::panic::resume_unwind(p),
            };
            Ok(PyWorld::new(Source::Built(world), &report))
        })
    }
}

/// Register the class.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyBuilder>()?;
    Ok(())
}
