//! From a [`SceneFile`] to a world: meshes, selections, the builder calls, and the
//! scripted inputs a run applies frame by frame.

use super::error::{FieldPath, SceneFileError, Source};
use super::path::{DrivePath, Keyframe, OffsetPath, ToolPath};
use super::spec::{
    BodyKindSpec, BodySpec, OutputSpec, PhaseSpec, RelativeTo, SceneFile, Selection, ShapeSpec,
    ShapeType,
};
use super::validate::{self, find_body_material, find_material, rotation, R};
use crate::builder::{BuildError, BuildReport, Collision, ContactParams, SceneBuilder};
use crate::data::NodeId;
use crate::geometry::{procedural, TetMesh, TriMesh};
use crate::io::{load_mesh, ImportOptions};
use crate::tool::{ToolId, ToolPose};
use crate::world::World;
use crate::BodyId;
use glam::{Quat, Vec3};
use std::cell::OnceCell;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Frames a run lasts when `settings.frames` is not given.
pub const DEFAULT_FRAMES: usize = 120;

/// A ramped load term: (vector, divisor, ramp time s); it adds `vector s / divisor`.
type RampTerm = (Vec3, f32, f64);

/// A node whose external force a run sets each frame: the constant loads plus the
/// ramped ones at their current fraction.
#[derive(Clone, Debug, PartialEq)]
struct RampedNode {
    node: NodeId,
    /// The sum of its constant loads (N).
    base: Vec3,
    /// Ramped terms: (vector, divisor, ramp time s); the term is `vector s / divisor`.
    terms: Vec<RampTerm>,
}

/// A `[[body.drive]]` of a built scene: kinematic nodes moved along a scripted
/// displacement.
#[derive(Clone, Debug, PartialEq)]
pub struct Drive {
    /// Its name (given, or `BODY_drive_K`).
    pub name: String,
    /// The body its nodes belong to.
    pub body: BodyId,
    /// The driven world nodes (kinematic).
    pub nodes: Vec<NodeId>,
    /// Where each node starts (m), parallel to `nodes`: its position when the scene
    /// was built (the `initial` placement included).
    pub start: Vec<Vec3>,
    /// The displacement from `start` over time.
    pub path: DrivePath,
}

/// A built scene file: the world and what drives it.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// The scene's name ([`SceneFile::scene_name`]).
    pub name: String,
    /// Its description, if the file has one.
    pub description: Option<String>,
    /// The scene file's path.
    pub path: PathBuf,
    /// The world.
    pub world: World,
    /// What the builder reported (warnings included).
    pub report: BuildReport,
    /// The file's bodies by name, in file (and world) order; tools come after them in
    /// the world.
    pub bodies: Vec<(String, BodyId)>,
    /// The tools by name, in file order.
    pub tools: Vec<(String, ToolId)>,
    /// Each tool's scripted path, parallel to `tools`.
    pub tool_paths: Vec<ToolPath>,
    /// Scripted plane offsets: (plane index, path).
    pub plane_paths: Vec<(usize, OffsetPath)>,
    /// Frames a run lasts.
    pub frames: usize,
    /// Worker threads the file asks for, if any.
    pub threads: Option<usize>,
    /// The reporting phases (empty: one phase over the whole run).
    pub phases: Vec<PhaseSpec>,
    /// The outputs the file asks for.
    pub output: OutputSpec,
    /// Springs the `[[connect]]` tables made.
    pub connection_springs: usize,
    /// The node drives, in file order (body by body).
    pub drives: Vec<Drive>,
    ramped: Vec<RampedNode>,
}

fn smooth(t: f64, ramp: f64) -> f32 {
    let u = (t / ramp).clamp(0.0, 1.0) as f32;
    u * u * (3.0 - 2.0 * u)
}

impl LoadedScene {
    /// The body called `name`.
    #[must_use]
    pub fn body(&self, name: &str) -> Option<BodyId> {
        self.bodies.iter().find(|(n, _)| n == name).map(|b| b.1)
    }

    /// The tool called `name`.
    #[must_use]
    pub fn tool(&self, name: &str) -> Option<ToolId> {
        self.tools.iter().find(|(n, _)| n == name).map(|t| t.1)
    }

    /// Number of tissue bodies (the file's bodies; the tools' bodies follow them).
    #[must_use]
    pub fn tissue_bodies(&self) -> usize {
        self.bodies.len()
    }

    /// Number of tissue nodes (the tools' left out).
    #[must_use]
    pub fn tissue_nodes(&self) -> usize {
        self.world.bodies()[..self.tissue_bodies().min(self.world.bodies().len())]
            .iter()
            .map(crate::world::Body::node_count)
            .sum()
    }

    /// The drive called `name`: its index in [`Self::drives`].
    #[must_use]
    pub fn drive_index(&self, name: &str) -> Option<usize> {
        self.drives.iter().position(|d| d.name == name)
    }

    /// The force (N) drive `k` applies to its nodes to keep them on its path, summed
    /// over them ([`World::reaction_force`]): for a drive pressing into tissue it
    /// points into the tissue. `None` for an unknown index.
    #[must_use]
    pub fn drive_force(&self, k: usize) -> Option<Vec3> {
        self.drives
            .get(k)
            .map(|d| self.world.reaction_force(&d.nodes))
    }

    /// Drive `k`'s offset (m) at time `t` (s); `None` for an unknown index.
    #[must_use]
    pub fn drive_offset(&self, k: usize, t: f64) -> Option<Vec3> {
        self.drives.get(k).map(|d| d.path.offset_at(t))
    }

    /// Set the scripted inputs for the frame that ends at time `t` (s): each tool's
    /// pose from its keyframes, each scripted plane's offset, each ramped load, each
    /// drive's node targets.
    pub fn drive(&mut self, t: f64) {
        for (&(_, id), path) in self.tools.iter().zip(&self.tool_paths) {
            // The tool exists and the pose is finite (checked when building).
            let _ = self.world.set_tool_pose(id, path.pose_at(t));
        }
        for (p, path) in &self.plane_paths {
            if let Some(o) = path.offset_at(t) {
                let _ = self.world.set_plane_offset(*p, o);
            }
        }
        for r in &self.ramped {
            let mut f = r.base;
            for &(v, div, ramp) in &r.terms {
                f += v * smooth(t, ramp) / div;
            }
            let _ = self.world.set_external_force(r.node, f);
        }
        for d in &self.drives {
            let off = d.path.offset_at(t);
            for (&n, &x0) in d.nodes.iter().zip(&d.start) {
                // Kinematic and finite (checked when building).
                let _ = self.world.set_kinematic_target(n, x0 + off);
            }
        }
    }

    /// Drive the scene to the end of the next frame (`t = time + frame_dt`) and step
    /// that frame.
    pub fn advance(&mut self) {
        let t = self.world.time() + f64::from(self.world.settings().frame_dt);
        self.drive(t);
        self.world.step();
    }
}

/// A body's geometry, transformed to its place.
enum Geometry {
    Solid(TetMesh),
    Hollow(TriMesh),
    Custom {
        positions: Vec<Vec3>,
        masses: Vec<f32>,
        edges: Vec<[u32; 2]>,
    },
}

impl Geometry {
    fn positions(&self) -> &[Vec3] {
        match self {
            Self::Solid(m) => &m.positions,
            Self::Hollow(m) => &m.positions,
            Self::Custom { positions, .. } => positions,
        }
    }

    fn positions_mut(&mut self) -> &mut Vec<Vec3> {
        match self {
            Self::Solid(m) => &mut m.positions,
            Self::Hollow(m) => &mut m.positions,
            Self::Custom { positions, .. } => positions,
        }
    }

    /// Nodes on the outer surface, ascending.
    fn surface_nodes(&self) -> Vec<u32> {
        let mut v: Vec<u32> = match self {
            Self::Solid(m) => m.boundary_triangles().into_iter().flatten().collect(),
            Self::Hollow(m) => m.triangles.iter().flatten().copied().collect(),
            Self::Custom { positions, .. } => (0..positions.len() as u32).collect(),
        };
        v.sort_unstable();
        v.dedup();
        v
    }
}

/// A body's rest positions with what selections measure from.
struct Nodes<'a> {
    name: &'a str,
    positions: &'a [Vec3],
    lo: Vec3,
    hi: Vec3,
    geometry: &'a Geometry,
    /// The surface nodes, found when a selection first asks for them.
    surface: OnceCell<Vec<u32>>,
}

impl<'a> Nodes<'a> {
    fn new(name: &'a str, g: &'a Geometry) -> Self {
        let positions = g.positions();
        let (lo, hi) = positions.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(a, b), x| (a.min(*x), b.max(*x)),
        );
        Self {
            name,
            positions,
            lo,
            hi,
            geometry: g,
            surface: OnceCell::new(),
        }
    }

    fn count(&self) -> usize {
        self.positions.len()
    }

    fn check_node(&self, src: &Source, path: &FieldPath, n: u32) -> R<()> {
        if (n as usize) < self.count() {
            Ok(())
        } else {
            Err(src.error(
                path,
                format!(
                    "node {n} is out of range: body '{}' has {} nodes (0 to {})",
                    self.name,
                    self.count(),
                    self.count().saturating_sub(1)
                ),
            ))
        }
    }

    /// The nodes `s` selects, ascending.
    fn select(&self, src: &Source, path: &FieldPath, s: &Selection) -> R<Vec<u32>> {
        validate::check_selection(src, path, s)?;
        let n = self.count();
        let mut keep = vec![true; n];
        if let Some(list) = &s.nodes {
            let mut listed = vec![false; n];
            for (k, &i) in list.iter().enumerate() {
                self.check_node(src, &path.key("nodes").index(k), i)?;
                listed[i as usize] = true;
            }
            for (k, l) in keep.iter_mut().zip(listed) {
                *k &= l;
            }
        }
        for (key, below) in [("below", true), ("above", false)] {
            let bounds = if below { &s.below } else { &s.above };
            let Some(bounds) = bounds else { continue };
            for (i, b) in bounds.entries() {
                let bp = path.key(key).maybe_index(i);
                let a = b.axis.index();
                let threshold = match b.relative_to {
                    None => b.value,
                    Some(RelativeTo::Min) => self.lo[a] + b.value,
                    Some(RelativeTo::Max) => self.hi[a] + b.value,
                    Some(RelativeTo::Center) => 0.5 * (self.lo[a] + self.hi[a]) + b.value,
                    Some(RelativeTo::Node) => {
                        let node = b.node.unwrap_or(0);
                        self.check_node(src, &bp.key("node"), node)?;
                        self.positions[node as usize][a] + b.value
                    }
                };
                for (k, p) in keep.iter_mut().zip(self.positions) {
                    *k &= if below {
                        p[a] < threshold
                    } else {
                        p[a] > threshold
                    };
                }
            }
        }
        if let Some(b) = &s.inside {
            let (lo, hi) = (Vec3::from(b.min), Vec3::from(b.max));
            for (k, p) in keep.iter_mut().zip(self.positions) {
                *k &= p.cmpge(lo).all() && p.cmple(hi).all();
            }
        }
        if s.surface == Some(true) {
            let mut on = vec![false; n];
            for &i in self.surface.get_or_init(|| self.geometry.surface_nodes()) {
                on[i as usize] = true;
            }
            for (k, o) in keep.iter_mut().zip(on) {
                *k &= o;
            }
        }
        Ok((0..n as u32).filter(|&i| keep[i as usize]).collect())
    }

    /// The nodes of a table with `node` or `select` at `path` (a lone node, checked, or
    /// a selection that must select something; neither: none, which validation has
    /// already refused).
    fn node_or_select(
        &self,
        src: &Source,
        path: &FieldPath,
        node: Option<u32>,
        select: Option<&Selection>,
    ) -> R<Vec<u32>> {
        match (node, select) {
            (Some(n), _) => {
                self.check_node(src, &path.key("node"), n)?;
                Ok(vec![n])
            }
            (None, Some(s)) => {
                let v = self.select(src, &path.key("select"), s)?;
                if v.is_empty() {
                    return Err(self.nothing(src, &path.key("select")));
                }
                Ok(v)
            }
            (None, None) => Ok(Vec::new()),
        }
    }

    /// The union of the selections of a `pin` or `kinematic` key; each must select
    /// at least one node.
    fn select_union(
        &self,
        src: &Source,
        path: &FieldPath,
        sel: &super::spec::OneOrList<Selection>,
    ) -> R<Vec<u32>> {
        let mut all = Vec::new();
        for (i, s) in sel.entries() {
            let p = path.maybe_index(i);
            let nodes = self.select(src, &p, s)?;
            if nodes.is_empty() {
                return Err(self.nothing(src, &p));
            }
            all.extend(nodes);
        }
        all.sort_unstable();
        all.dedup();
        Ok(all)
    }

    fn nothing(&self, src: &Source, path: &FieldPath) -> SceneFileError {
        src.error(
            path,
            format!(
                "selects no node of body '{}' ({} nodes, rest positions from [{}, {}, {}] to [{}, {}, {}] m)",
                self.name,
                self.count(),
                self.lo.x,
                self.lo.y,
                self.lo.z,
                self.hi.x,
                self.hi.y,
                self.hi.z
            ),
        )
    }
}

fn shape_geometry(s: &ShapeSpec) -> Geometry {
    let center = s.center.map_or(Vec3::ZERO, Vec3::from);
    let v = |x: Option<[f32; 3]>| x.map_or(Vec3::ZERO, Vec3::from);
    match s.kind {
        ShapeType::Box => Geometry::Solid(procedural::box_tets(
            v(s.min),
            v(s.size),
            s.cells.unwrap_or([1; 3]),
        )),
        ShapeType::Liver => Geometry::Solid(procedural::liver(center, s.nodes.unwrap_or(100))),
        ShapeType::Gallbladder => {
            Geometry::Hollow(procedural::gallbladder(center, s.nodes.unwrap_or(100)))
        }
        ShapeType::Icosphere => Geometry::Hollow(procedural::icosphere(
            center,
            s.radius.unwrap_or(1.0),
            s.subdivisions.unwrap_or(0),
        )),
        ShapeType::Ellipsoid => Geometry::Hollow(procedural::ellipsoid(
            center,
            v(s.radii),
            s.subdivisions.unwrap_or(0),
        )),
        ShapeType::Points => Geometry::Custom {
            positions: s
                .positions
                .iter()
                .flatten()
                .map(|p| Vec3::from(*p))
                .collect(),
            masses: s.masses.clone().unwrap_or_default(),
            edges: s.edges.clone().unwrap_or_default(),
        },
    }
}

fn body_geometry(scene: &SceneFile, here: &FieldPath, b: &BodySpec) -> R<Geometry> {
    let src = &scene.source;
    let mut g = if let Some(s) = &b.shape {
        shape_geometry(s)
    } else {
        let rel = b.mesh.clone().unwrap_or_default();
        let file = if rel.is_absolute() {
            rel
        } else {
            src.path
                .parent()
                .map_or_else(|| rel.clone(), |dir| dir.join(&rel))
        };
        let opts = ImportOptions {
            scale: b.scale.unwrap_or(1.0),
            ..ImportOptions::default()
        };
        let mesh = load_mesh(&file, &opts)
            .map_err(|e| src.error(&here.key("mesh"), format!("cannot load the mesh: {e}")))?;
        match b.kind {
            BodyKindSpec::Solid => Geometry::Solid(mesh.tet_mesh().ok_or_else(|| {
                src.error(
                    &here.key("mesh"),
                    format!(
                        "{} holds no tetrahedra; a solid body needs a tet mesh",
                        file.display()
                    ),
                )
            })?),
            BodyKindSpec::Hollow => {
                let surface = mesh.surface();
                if surface.triangles.is_empty() {
                    return Err(src.error(
                        &here.key("mesh"),
                        format!("{} holds no triangles or tetrahedra", file.display()),
                    ));
                }
                Geometry::Hollow(surface)
            }
            BodyKindSpec::Custom => {
                return Err(src.error(&here.key("mesh"), "a custom body cannot take a mesh"))
            }
        }
    };
    let rot = match &b.rotate {
        Some(r) => Some(rotation(src, &here.key("rotate"), r)?),
        None => None,
    };
    let shift = b.translate.map(Vec3::from);
    if rot.is_some() || shift.is_some() {
        let q = rot.unwrap_or(Quat::IDENTITY);
        let t = shift.unwrap_or(Vec3::ZERO);
        for p in g.positions_mut() {
            *p = q * *p + t;
        }
    }
    Ok(g)
}

/// Where a builder error points: the body, plane, tool or setting it names.
fn build_error(scene: &SceneFile, e: &BuildError) -> SceneFileError {
    let root = FieldPath::root();
    let nb = scene.bodies.len();
    let body_path = |b: u32, field: Option<&str>| {
        let b = b as usize;
        if b < nb {
            let p = root.key("body").index(b);
            match field {
                Some(f) => p.key(f),
                None => p,
            }
        } else {
            root.key("tool").index(b - nb)
        }
    };
    let geometry_field = |b: u32| {
        scene
            .bodies
            .get(b as usize)
            .map(|s| if s.mesh.is_some() { "mesh" } else { "shape" })
    };
    let path = match e {
        BuildError::InvalidMaterial { body, .. } => body_path(*body, Some("material")),
        BuildError::EmptyBody { body, .. }
        | BuildError::NonFinitePosition { body, .. }
        | BuildError::IndexOutOfRange { body, .. }
        | BuildError::DuplicateNode { body, .. }
        | BuildError::ZeroLengthSpring { body, .. }
        | BuildError::DegenerateTet { body, .. }
        | BuildError::DegenerateTriangle { body, .. }
        | BuildError::UnusedNode { body, .. }
        | BuildError::OpenSurface { body, .. }
        | BuildError::NonManifoldSurface { body, .. }
        | BuildError::InconsistentWinding { body, .. } => body_path(*body, geometry_field(*body)),
        BuildError::InvalidMass { body, .. } => body_path(*body, Some("mass")),
        BuildError::NodeOutOfRange { body, .. } => body_path(*body, None),
        BuildError::BodyOutOfRange { .. } => root.clone(),
        BuildError::InvalidValue { what, .. } => {
            let number = |prefix: &str| {
                what.strip_prefix(prefix)
                    .and_then(|r| r.split_whitespace().next())
                    .and_then(|n| n.parse::<usize>().ok())
            };
            if let Some(n) = number("plane ") {
                root.key("plane").index(n)
            } else if what.starts_with("contact") {
                root.key("contact")
            } else if what.starts_with("connection") {
                root.key("connect")
            } else if what.starts_with("tool") {
                root.key("tool")
            } else if let Some(b) =
                number("collision of body ").or_else(|| number("collision sphere of body "))
            {
                body_path(b as u32, Some("collision"))
            } else {
                root.clone()
            }
        }
        BuildError::Settings(s) => root.key("settings").key(s.field),
    };
    scene.source.error(&path, e.to_string())
}

impl SceneFile {
    /// Build the scene: meshes made or read, selections resolved, everything handed
    /// to a [`SceneBuilder`], and the scripted inputs set for time 0.
    ///
    /// # Errors
    /// The first problem found, located at the field it comes from: an unknown name,
    /// a node index past a mesh's end, a selection that selects nothing, a mesh that
    /// cannot be read, or what the builder refuses.
    pub fn build(&self) -> Result<LoadedScene, SceneFileError> {
        validate::check(self)?;
        let src = &self.source;
        let root = FieldPath::root();
        let settings = validate::solver_settings(src, self.settings.as_ref())?;
        let mut builder = SceneBuilder::new();
        builder.settings(settings);
        if let Some(s) = &self.settings {
            builder.renumber_nodes(s.renumber_nodes.unwrap_or(false));
        }
        let mut geometries = Vec::with_capacity(self.bodies.len());
        for (i, b) in self.bodies.iter().enumerate() {
            geometries.push(body_geometry(self, &root.key("body").index(i), b)?);
        }
        let mut ids = Vec::with_capacity(self.bodies.len());
        for (i, (b, g)) in self.bodies.iter().zip(&geometries).enumerate() {
            let here = root.key("body").index(i);
            let material = match &b.material {
                Some(name) => find_body_material(self, &here.key("material"), name)?,
                None => crate::BodyMaterial::Springs(crate::Material::soft_tissue()),
            };
            let id = match g {
                Geometry::Solid(m) => builder.solid(&b.name, m, material),
                Geometry::Hollow(m) => builder.hollow(&b.name, m, material),
                Geometry::Custom {
                    positions,
                    masses,
                    edges,
                } => builder.custom(&b.name, positions, masses, edges, material),
            };
            ids.push(id);
        }
        // Drives: (name, body index, local nodes, path), resolved to world nodes after
        // the build.
        let mut pending_drives: Vec<(String, usize, Vec<u32>, DrivePath)> = Vec::new();
        // Per (body, local node): the constant loads' sum and the ramped terms.
        let mut loads: BTreeMap<(usize, u32), (Vec3, Vec<RampTerm>)> = BTreeMap::new();
        for (i, ((b, g), &id)) in self.bodies.iter().zip(&geometries).zip(&ids).enumerate() {
            let here = root.key("body").index(i);
            let nodes = Nodes::new(&b.name, g);
            let mut fixed = vec![false; nodes.count()];
            let mut pinned = vec![false; nodes.count()];
            if let Some(sel) = &b.pin {
                let pins = nodes.select_union(src, &here.key("pin"), sel)?;
                for &n in &pins {
                    fixed[n as usize] = true;
                    pinned[n as usize] = true;
                }
                builder.pin(id, &pins);
            }
            if let Some(sel) = &b.kinematic {
                let kin = nodes.select_union(src, &here.key("kinematic"), sel)?;
                for &n in &kin {
                    fixed[n as usize] = true;
                }
                builder.kinematic(id, &kin);
            }
            let mut driven = vec![false; nodes.count()];
            for (k, d) in b.drive.iter().enumerate() {
                let p = here.key("drive").index(k);
                let sel = nodes.node_or_select(src, &p, d.node, d.select.as_ref())?;
                let key = if d.node.is_some() { "node" } else { "select" };
                for &n in &sel {
                    if pinned[n as usize] {
                        return Err(src.error(
                            &p.key(key),
                            format!(
                                "node {n} of body '{}' is pinned; a driven node must not be pinned",
                                b.name
                            ),
                        ));
                    }
                    if driven[n as usize] {
                        return Err(src.error(
                            &p.key(key),
                            format!(
                                "node {n} of body '{}' is in an earlier drive; a node follows one drive",
                                b.name
                            ),
                        ));
                    }
                    driven[n as usize] = true;
                    fixed[n as usize] = true;
                }
                builder.kinematic(id, &sel);
                let path = DrivePath {
                    keyframes: d
                        .path
                        .iter()
                        .map(|key| (key.t, Vec3::from(key.offset), key.ease.unwrap_or_default()))
                        .collect(),
                };
                let name = d
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("{}_drive_{k}", b.name));
                pending_drives.push((name, i, sel, path));
            }
            for (k, l) in b.load.iter().enumerate() {
                let p = here.key("load").index(k);
                let targets = nodes.node_or_select(src, &p, l.node, l.select.as_ref())?;
                let (vector, divisor, targets) = if let Some(total) = l.total {
                    let free: Vec<u32> = targets
                        .into_iter()
                        .filter(|&n| !fixed[n as usize])
                        .collect();
                    if free.is_empty() {
                        return Err(src.error(
                            &p,
                            "the load's nodes are all pinned or kinematic: a total force needs free nodes to share it",
                        ));
                    }
                    (Vec3::from(total), free.len() as f32, free)
                } else {
                    (Vec3::from(l.force.unwrap_or_default()), 1.0, targets)
                };
                for n in targets {
                    match l.ramp {
                        None => {
                            let f = vector / divisor;
                            builder.load(id, n, f);
                            loads.entry((i, n)).or_default().0 += f;
                        }
                        Some(ramp) => {
                            loads
                                .entry((i, n))
                                .or_default()
                                .1
                                .push((vector, divisor, ramp));
                        }
                    }
                }
            }
            for (k, m) in b.mass.iter().enumerate() {
                nodes.check_node(src, &here.key("mass").index(k).key("node"), m.node)?;
                builder.node_mass(id, m.node, m.mass);
            }
            for (k, a) in b.attach.iter().enumerate() {
                nodes.check_node(src, &here.key("attach").index(k).key("node"), a.node)?;
                builder.attach(
                    id,
                    a.node,
                    Vec3::from(a.target),
                    a.compliance.unwrap_or(0.0),
                );
            }
            if let Some(c) = &b.collision {
                let p = here.key("collision");
                let mut col = match c.surface {
                    Some(t) => Collision::surface(t),
                    None => Collision::spheres(Vec::new()),
                };
                for (k, s) in c.spheres.iter().flatten().enumerate() {
                    nodes.check_node(src, &p.key("spheres").index(k).key("node"), s.node)?;
                    col.spheres.push((s.node, s.radius));
                }
                if let Some(v) = c.triangles {
                    col.triangles = v;
                }
                if let Some(v) = c.vertex_spheres {
                    col.vertex_spheres = v;
                }
                col.self_collision = c.self_collision.unwrap_or(false);
                builder.collide(id, col);
            }
        }
        for p in &self.planes {
            builder.plane(
                Vec3::from(p.normal),
                p.offset.unwrap_or(0.0),
                p.compliance.unwrap_or(0.0),
            );
        }
        if let Some(c) = &self.contact {
            builder.contact_params(ContactParams {
                compliance: c.compliance.unwrap_or(0.0),
                static_friction: c.static_friction.unwrap_or(0.0),
                dynamic_friction: c.dynamic_friction.unwrap_or(0.0),
            });
        }
        let mut connection_springs = 0;
        for (k, c) in self.connections.iter().enumerate() {
            let here = root.key("connect").index(k);
            let material = find_material(self, &here.key("material"), &c.material)?;
            let find = |key: &str, name: &str| {
                self.bodies
                    .iter()
                    .position(|b| b.name == name)
                    .ok_or_else(|| src.error(&here.key(key), format!("no body is called '{name}'")))
            };
            let (ia, ib) = (find("a", &c.a)?, find("b", &c.b)?);
            let (na, nb) = (
                Nodes::new(&self.bodies[ia].name, &geometries[ia]),
                Nodes::new(&self.bodies[ib].name, &geometries[ib]),
            );
            if let Some(pairs) = &c.pairs {
                for (j, &[a, b]) in pairs.iter().enumerate() {
                    na.check_node(src, &here.key("pairs").index(j).index(0), a)?;
                    nb.check_node(src, &here.key("pairs").index(j).index(1), b)?;
                    builder.connect(ids[ia], a, ids[ib], b, &material);
                    connection_springs += 1;
                }
            } else if let Some(near) = &c.nearest {
                let pick = |n: &Nodes<'_>, key: &str, s: &Option<Selection>| -> R<Vec<u32>> {
                    match s {
                        Some(s) => {
                            let v = n.select(src, &here.key(key), s)?;
                            if v.is_empty() {
                                Err(n.nothing(src, &here.key(key)))
                            } else {
                                Ok(v)
                            }
                        }
                        None => Ok((0..n.count() as u32).collect()),
                    }
                };
                let from = pick(&na, "a_nodes", &c.a_nodes)?;
                let to = pick(&nb, "b_nodes", &c.b_nodes)?;
                let before = connection_springs;
                for i in from {
                    let p = na.positions[i as usize];
                    let nearest = to
                        .iter()
                        .map(|&j| (nb.positions[j as usize].distance(p), j))
                        .min_by(|a, b| a.0.total_cmp(&b.0));
                    if let Some((d, j)) = nearest {
                        if d < near.max_distance {
                            builder.connect(ids[ia], i, ids[ib], j, &material);
                            connection_springs += 1;
                        }
                    }
                }
                if connection_springs == before {
                    return Err(src.error(
                        &here.key("nearest").key("max_distance"),
                        format!(
                            "no node of '{}' lies within {} m of a node of '{}'",
                            c.a, near.max_distance, c.b
                        ),
                    ));
                }
            }
        }
        let mut tools = Vec::with_capacity(self.tools.len());
        let mut tool_paths = Vec::with_capacity(self.tools.len());
        for (k, t) in self.tools.iter().enumerate() {
            let here = root.key("tool").index(k);
            let mut keyframes = Vec::with_capacity(t.path.len());
            for (j, key) in t.path.iter().enumerate() {
                let rot = match &key.rotation {
                    Some(r) => rotation(src, &here.key("path").index(j).key("rotation"), r)?,
                    None => Quat::IDENTITY,
                };
                keyframes.push(Keyframe {
                    t: key.t,
                    position: Vec3::from(key.position),
                    rotation: rot,
                    jaw: key.jaw.unwrap_or(ToolPose::default().opening),
                    ease: key.ease.unwrap_or_default(),
                });
            }
            let path = ToolPath { keyframes };
            let desc = validate::tool_desc(t);
            let id = builder.tool(&t.name, &desc, path.pose_at(0.0));
            tools.push((t.name.clone(), id));
            tool_paths.push(path);
        }
        let (mut world, report) = builder.build().map_err(|e| build_error(self, &e))?;
        // Starting positions other than the rest positions.
        if self.bodies.iter().any(|b| b.initial.is_some()) {
            let mut x = world.positions().to_vec();
            for ((b, g), id) in self.bodies.iter().zip(&geometries).zip(&ids) {
                let Some(init) = &b.initial else { continue };
                let scale = init.scale.map_or(Vec3::ONE, Vec3::from);
                let shift = init.translate.map_or(Vec3::ZERO, Vec3::from);
                let body = &world.bodies()[id.0 as usize];
                for (local, p) in g.positions().iter().enumerate() {
                    if let Some(n) = body.node(local as u32) {
                        x[n.0 as usize] = *p * scale + shift;
                    }
                }
            }
            world.set_positions(&x).map_err(|e| {
                src.error(
                    &root.key("body"),
                    format!("cannot place the initial positions: {e}"),
                )
            })?;
        }
        let drives: Vec<Drive> = pending_drives
            .into_iter()
            .filter_map(|(name, b, locals, path)| {
                let body = world.bodies().get(ids[b].0 as usize)?;
                let nodes: Vec<NodeId> = locals.iter().filter_map(|&l| body.node(l)).collect();
                let start = nodes
                    .iter()
                    .map(|n| world.positions()[n.0 as usize])
                    .collect();
                Some(Drive {
                    name,
                    body: ids[b],
                    nodes,
                    start,
                    path,
                })
            })
            .collect();
        // Only the nodes that carry a ramped load are set each frame.
        let ramped: Vec<RampedNode> = loads
            .into_iter()
            .filter(|(_, (_, terms))| !terms.is_empty())
            .filter_map(|((b, local), (base, terms))| {
                let node = world.bodies().get(ids[b].0 as usize)?.node(local)?;
                Some(RampedNode { node, base, terms })
            })
            .collect();
        let plane_paths = self
            .planes
            .iter()
            .enumerate()
            .filter(|(_, p)| !p.path.is_empty())
            .map(|(i, p)| {
                (
                    i,
                    OffsetPath {
                        keyframes: p.path.iter().map(|k| (k.t, k.offset)).collect(),
                    },
                )
            })
            .collect();
        let bodies: Vec<(String, BodyId)> = self
            .bodies
            .iter()
            .zip(&ids)
            .map(|(b, &id)| (b.name.clone(), id))
            .collect();
        let scene = LoadedScene {
            name: self.scene_name(),
            description: self.description.clone(),
            path: src.path.clone(),
            world,
            report,
            bodies,
            tools,
            tool_paths,
            plane_paths,
            frames: self
                .settings
                .as_ref()
                .and_then(|s| s.frames)
                .unwrap_or(DEFAULT_FRAMES),
            threads: self.settings.as_ref().and_then(|s| s.threads),
            phases: self.phases.clone(),
            output: self.output.clone().unwrap_or_default(),
            connection_springs,
            drives,
            ramped,
        };
        Ok(scene)
    }
}
