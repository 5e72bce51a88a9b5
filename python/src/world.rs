//! `World`: a built scene. Stepping (with the GIL released), reading state as numpy
//! arrays (copies), driving kinematic nodes, loads, planes and tools, the scripts of
//! the embedded scenes and scene files, faults and build warnings.
//!
//! The state sits behind a mutex shared with any `Batch` the world is in: a batch
//! steps its worlds on rayon's threads while the GIL is released, and a call on a
//! world from another Python thread meanwhile waits for it (with the GIL released).
//! A panic inside the engine poisons the world: every later call raises
//! `InternalError`, as the state may be half-changed.

use crate::arrays;
use crate::errors::{
    guard, invalid, panic_message, range, state, world_error, InternalError, SceneFileError,
};
use crate::params::{pose_arg, PyPose, PySettings};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Mutex, MutexGuard, TryLockError};
use viscera::glam::{DVec3, Vec3};
use viscera::scene_file;
use viscera::scenes::{build_scene, DefaultScene, SceneName, GALLBLADDER_NODES, LIVER_NODES};
use viscera::scripted::ScriptedScene;
use viscera::{BuildReport, NodeId, ToolId, World};

/// Where a world came from, and its script if any.
pub(crate) enum Source {
    /// From the builder: no script.
    Built(World),
    /// An embedded scene or a scene file, with its script.
    Scripted(ScriptedScene),
}

/// A world's state: the scene, the build's notes, and the poison flag.
pub(crate) struct State {
    pub(crate) src: Source,
    warnings: Vec<String>,
    /// Set while a change is under way; still set after a panic.
    pub(crate) poisoned: bool,
}

impl State {
    pub(crate) fn world(&self) -> &World {
        match &self.src {
            Source::Built(w) => w,
            Source::Scripted(s) => s.world(),
        }
    }

    pub(crate) fn world_mut(&mut self) -> &mut World {
        match &mut self.src {
            Source::Built(w) => w,
            Source::Scripted(s) => s.world_mut(),
        }
    }

    /// Whether the world has a script.
    pub(crate) fn scripted(&self) -> bool {
        matches!(self.src, Source::Scripted(_))
    }

    /// Step `n` frames: with the script (`advance`) or without.
    pub(crate) fn run(&mut self, n: u64, script: bool) -> Result<(), String> {
        if script {
            let Source::Scripted(s) = &mut self.src else {
                return Err(NO_SCRIPT.to_owned());
            };
            for _ in 0..n {
                s.advance();
            }
        } else {
            let w = self.world_mut();
            for _ in 0..n {
                w.step();
            }
        }
        Ok(())
    }
}

const NO_SCRIPT: &str = "the world was made by the builder: it has no script (step it with step())";

/// Lock a world's state, waiting (with the GIL released) while a batch steps it.
pub(crate) fn lock<'a>(py: Python<'_>, m: &'a Mutex<State>) -> PyResult<MutexGuard<'a, State>> {
    loop {
        match m.try_lock() {
            Ok(g) => return Ok(g),
            // A panic while locked is caught inside, so the mutex itself is never
            // poisoned in practice; the `poisoned` flag carries that.
            Err(TryLockError::Poisoned(p)) => return Ok(p.into_inner()),
            Err(TryLockError::WouldBlock) => py.detach(|| {
                drop(m.lock());
            }),
        }
    }
}

/// A built scene: the nodes, bodies, tools and solver settings, stepped a frame at a
/// time.
///
/// Made by `SceneBuilder.build()`, `World.default_scene()`, `World.embedded(name)`
/// or `World.from_scene_file(path)`. Node ids are world ids (`body_node` maps a
/// body's own index to one). Every array returned is a new copy the caller owns
/// (positions and vectors `float32` `(n, 3)`, indices `int64`): the world never
/// hands out a view into its memory, so nothing read goes stale or is changed under
/// the caller by a later step. Units SI throughout.
#[pyclass(module = "viscera", name = "World")]
pub struct PyWorld {
    pub(crate) state: Arc<Mutex<State>>,
}

impl PyWorld {
    pub(crate) fn new(src: Source, report: &BuildReport) -> Self {
        Self {
            state: Arc::new(Mutex::new(State {
                src,
                warnings: report.lines(),
                poisoned: false,
            })),
        }
    }

    /// Read the state.
    fn read<R>(&self, py: Python<'_>, f: impl FnOnce(&State) -> PyResult<R>) -> PyResult<R> {
        let g = lock(py, &self.state)?;
        if g.poisoned {
            return Err(poisoned());
        }
        guard(|| f(&g))
    }

    /// Change the state; a panic poisons it.
    fn change<R>(&self, py: Python<'_>, f: impl FnOnce(&mut State) -> PyResult<R>) -> PyResult<R> {
        let mut g = lock(py, &self.state)?;
        if g.poisoned {
            return Err(poisoned());
        }
        g.poisoned = true;
        let r = guard(|| f(&mut g));
        let panicked = r
            .as_ref()
            .is_err_and(|e| e.is_instance_of::<InternalError>(py));
        g.poisoned = panicked;
        r
    }

    /// Change the state with the GIL released (for stepping).
    fn change_detached<R: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut State) -> Result<R, String> + Send,
    ) -> PyResult<R> {
        let mut g = lock(py, &self.state)?;
        if g.poisoned {
            return Err(poisoned());
        }
        g.poisoned = true;
        let st: &mut State = &mut g;
        let r = py.detach(|| catch_unwind(AssertUnwindSafe(|| f(st))));
        match r {
            Ok(r) => {
                g.poisoned = false;
                r.map_err(state)
            }
            Err(p) => Err(InternalError::new_err(format!(
                "internal error (a panic in viscera, caught): {}",
                panic_message(p.as_ref())
            ))),
        }
    }
}

fn poisoned() -> PyErr {
    InternalError::new_err("the world was left unusable by an earlier panic: make a new one")
}

fn tool_id(w: &World, tool: i64) -> PyResult<ToolId> {
    let count = w.tools().len();
    match usize::try_from(tool) {
        Ok(t) if t < count => Ok(ToolId(t as u32)),
        _ => Err(range(format!(
            "tool {tool} does not exist (the world has {count} tools)"
        ))),
    }
}

fn body_of(w: &World, body: i64) -> PyResult<&viscera::world::Body> {
    let bodies = w.bodies();
    usize::try_from(body)
        .ok()
        .and_then(|b| bodies.get(b))
        .ok_or_else(|| {
            range(format!(
                "body {body} does not exist (the world has {} bodies)",
                bodies.len()
            ))
        })
}

fn node_id(w: &World, node: i64) -> PyResult<NodeId> {
    let n = w.nodes().len();
    match u32::try_from(node) {
        Ok(k) if (k as usize) < n => Ok(NodeId(k)),
        _ => Err(range(format!(
            "node {node} does not exist (the world has {n} nodes)"
        ))),
    }
}

fn name_list<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<String> = names.map(|n| format!("'{n}'")).collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

fn scene_file_of(st: &State) -> PyResult<&scene_file::LoadedScene> {
    match &st.src {
        Source::Scripted(ScriptedScene::File(s)) => Ok(s),
        _ => Err(state(
            "the world was not loaded from a scene file: it has no drives",
        )),
    }
}

/// A fault kind's name: the variant's, in snake case (`Runaway { .. }` is
/// `runaway`, `NonFinitePosition` `non_finite_position`). Read from the `Debug`
/// form, so that a kind the engine gains is named without a change here.
fn fault_kind(k: &viscera::FaultKind) -> String {
    let debug = format!("{k:?}");
    let variant = debug
        .split(|c: char| !c.is_ascii_alphanumeric())
        .next()
        .unwrap_or_default();
    let mut name = String::new();
    for (i, c) in variant.chars().enumerate() {
        if c.is_ascii_uppercase() {
            if i > 0 {
                name.push('_');
            }
            name.push(c.to_ascii_lowercase());
        } else {
            name.push(c);
        }
    }
    name
}

/// A force and a torque as two `(3,)` arrays.
type Wrench<'py> = (Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>);

/// Signed volume of a tet (m³), in f64.
fn tet_volume(p: &[Vec3], t: [u32; 4]) -> f64 {
    let a = p[t[0] as usize].as_dvec3();
    let e1: DVec3 = p[t[1] as usize].as_dvec3() - a;
    let e2: DVec3 = p[t[2] as usize].as_dvec3() - a;
    let e3: DVec3 = p[t[3] as usize].as_dvec3() - a;
    e1.dot(e2.cross(e3)) / 6.0
}

#[pymethods]
impl PyWorld {
    /// The embedded default scene: the laparoscopic cholecystectomy (a liver pinned
    /// at its ligaments, the gallbladder on it, a grasper that rests, drags the
    /// fundus and clamps), about `liver_nodes` and `gallbladder_nodes` nodes (each
    /// in 100..=1000000; `BuildError` otherwise). Its
    /// script moves the grasper: `advance()` plays it frame by frame, `step()` steps
    /// without it.
    #[staticmethod]
    #[pyo3(signature = (liver_nodes = LIVER_NODES, gallbladder_nodes = GALLBLADDER_NODES))]
    fn default_scene(
        py: Python<'_>,
        liver_nodes: usize,
        gallbladder_nodes: usize,
    ) -> PyResult<Self> {
        guard(|| {
            // The organ meshes clamp their node counts into this range: refuse what
            // would be clamped, as `World.embedded` does.
            let (min, max) = SceneName::Liver.node_range();
            for (what, n) in [
                ("liver_nodes", liver_nodes),
                ("gallbladder_nodes", gallbladder_nodes),
            ] {
                if !(min..=max).contains(&n) {
                    return Err(crate::errors::BuildError::new_err(format!(
                        "{what} = {n} is not in {min}..={max}"
                    )));
                }
            }
            let s = py
                .detach(|| DefaultScene::try_with_resolution(liver_nodes, gallbladder_nodes))
                .map_err(|e| crate::errors::BuildError::new_err(e.to_string()))?;
            let report = s.report.clone();
            Ok(Self::new(Source::Scripted(s.into()), &report))
        })
    }

    /// An embedded scene by name (`World.scene_names()`: `cholecystectomy`, `liver`,
    /// `beam`), with about `nodes` tissue nodes (None: the scene's default).
    #[staticmethod]
    #[pyo3(signature = (name, nodes = None))]
    fn embedded(py: Python<'_>, name: &str, nodes: Option<usize>) -> PyResult<Self> {
        guard(|| {
            let scene: SceneName = name
                .parse()
                .map_err(|e: viscera::scenes::SceneError| invalid(e.to_string()))?;
            let s = py
                .detach(|| build_scene(scene, nodes))
                .map_err(|e| crate::errors::BuildError::new_err(e.to_string()))?;
            let report = s.report().clone();
            Ok(Self::new(Source::Scripted(s.into()), &report))
        })
    }

    /// The names `World.embedded` accepts.
    #[staticmethod]
    fn scene_names() -> Vec<&'static str> {
        SceneName::ALL.iter().map(|s| s.as_str()).collect()
    }

    /// A scene file (TOML, docs/scene-format.md), built. Its script (tool paths,
    /// plane offsets, loads, node drives) is played by `advance()`. Raises
    /// `SceneFileError` naming the file and key on a bad file.
    #[staticmethod]
    fn from_scene_file(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Self> {
        guard(|| {
            let scene = py
                .detach(|| scene_file::load(&path).and_then(|f| f.build()))
                .map_err(|e| SceneFileError::new_err(e.to_string()))?;
            let report = scene.report.clone();
            Ok(Self::new(Source::Scripted(scene.into()), &report))
        })
    }

    /// A scene file's text (TOML), built; mesh paths are relative to `origin`'s
    /// folder (default: the current directory).
    #[staticmethod]
    #[pyo3(signature = (text, origin = std::path::PathBuf::from("scene.toml")))]
    fn from_scene_str(py: Python<'_>, text: &str, origin: std::path::PathBuf) -> PyResult<Self> {
        guard(|| {
            let scene = py
                .detach(|| scene_file::parse_str(text, &origin).and_then(|f| f.build()))
                .map_err(|e| SceneFileError::new_err(e.to_string()))?;
            let report = scene.report.clone();
            Ok(Self::new(Source::Scripted(scene.into()), &report))
        })
    }

    /// An independent copy of the world (state, script, settings).
    fn copy(&self, py: Python<'_>) -> PyResult<Self> {
        self.read(py, |st| {
            let src = match &st.src {
                Source::Built(w) => Source::Built(w.clone()),
                Source::Scripted(s) => Source::Scripted(s.clone()),
            };
            Ok(Self {
                state: Arc::new(Mutex::new(State {
                    src,
                    warnings: st.warnings.clone(),
                    poisoned: false,
                })),
            })
        })
    }

    /// Advance one frame of `settings.frame_dt` seconds, without the script (the
    /// GIL is released meanwhile). An island that blows up (a non-finite or runaway
    /// node) is put back to the frame's start and reported in `faults()`; no
    /// exception.
    fn step(&self, py: Python<'_>) -> PyResult<()> {
        self.change_detached(py, |st| st.run(1, false))
    }

    /// Advance `n` frames (as `n` calls of `step()`, with the GIL released).
    fn step_n(&self, py: Python<'_>, n: u64) -> PyResult<()> {
        self.change_detached(py, |st| st.run(n, false))
    }

    /// Play the script for `n` frames (default 1): set the script's inputs for the
    /// frame (tool poses, plane offsets, loads, drives), then step it. Raises
    /// `WrongStateError` for a world from the builder (it has no script).
    #[pyo3(signature = (n = 1))]
    fn advance(&self, py: Python<'_>, n: u64) -> PyResult<()> {
        self.change_detached(py, |st| st.run(n, true))
    }

    /// Whether the world has a script (embedded scenes and scene files).
    #[getter]
    fn scripted(&self, py: Python<'_>) -> PyResult<bool> {
        self.read(py, |st| Ok(matches!(st.src, Source::Scripted(_))))
    }

    /// Frames the scripted run lasts (a scene file's `settings.frames`, 300 for the
    /// default scene). `WrongStateError` for a world from the builder.
    #[getter]
    fn scene_frames(&self, py: Python<'_>) -> PyResult<usize> {
        self.read(py, |st| match &st.src {
            Source::Scripted(s) => Ok(s.frames()),
            Source::Built(_) => Err(state(NO_SCRIPT)),
        })
    }

    /// The default scene's scripted grasper pose at time `t` (s).
    fn scripted_pose(&self, py: Python<'_>, t: f64) -> PyResult<PyPose> {
        self.read(py, |st| {
            if !t.is_finite() {
                return Err(invalid(format!("t = {t} is not finite")));
            }
            let pose = match &st.src {
                Source::Scripted(s) if s.default_scene().is_some() => s.scripted_pose(t),
                _ => None,
            };
            pose.map(|p| PyPose::from(&p)).ok_or_else(|| {
                state("the world is not the default scene: it has no scripted poses (a scene file's are played by advance())")
            })
        })
    }

    /// Simulated time (s).
    #[getter]
    fn time(&self, py: Python<'_>) -> PyResult<f64> {
        self.read(py, |st| Ok(st.world().time()))
    }

    /// Frames stepped so far.
    #[getter]
    fn frame(&self, py: Python<'_>) -> PyResult<u64> {
        self.read(py, |st| Ok(st.world().frame()))
    }

    /// Kinetic energy of every node (J).
    fn kinetic_energy(&self, py: Python<'_>) -> PyResult<f64> {
        self.read(py, |st| Ok(st.world().kinetic_energy()))
    }

    /// Number of nodes (all bodies and tools).
    #[getter]
    fn node_count(&self, py: Python<'_>) -> PyResult<usize> {
        self.read(py, |st| Ok(st.world().nodes().len()))
    }

    /// Current positions, an `(n, 3)` float32 array (m): a copy.
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.read(py, |st| {
            Ok(arrays::flat3_array(py, st.world().nodes().positions_flat()))
        })
    }

    /// Current velocities, an `(n, 3)` float32 array (m/s): a copy.
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.read(py, |st| {
            Ok(arrays::flat3_array(
                py,
                st.world().nodes().velocities_flat(),
            ))
        })
    }

    /// Rest (build-time) positions, `(n, 3)` float32 (m): a copy.
    fn rest_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.read(py, |st| {
            Ok(arrays::vec3_array(py, &st.world().nodes().rest_positions))
        })
    }

    /// Set every node's position (an `(n, 3)` array, m, n = `node_count`) and zero
    /// the velocities.
    fn set_positions(&self, py: Python<'_>, positions: &Bound<'_, PyAny>) -> PyResult<()> {
        let p = arrays::points(positions, "positions")?;
        self.change(py, |st| {
            let n = st.world().nodes().len();
            if p.len() != n {
                return Err(invalid(format!(
                    "positions: {} rows, but the world has {n} nodes",
                    p.len()
                )));
            }
            st.world_mut().set_positions(&p).map_err(world_error)
        })
    }

    /// Number of bodies (tools included).
    #[getter]
    fn body_count(&self, py: Python<'_>) -> PyResult<usize> {
        self.read(py, |st| Ok(st.world().bodies().len()))
    }

    /// The bodies' names, in order.
    fn body_names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.read(py, |st| {
            Ok(st.world().bodies().iter().map(|b| b.name.clone()).collect())
        })
    }

    /// The index of the body called `name`; `OutOfRangeError` listing the names if
    /// none is.
    fn find_body(&self, py: Python<'_>, name: &str) -> PyResult<usize> {
        self.read(py, |st| {
            let bodies = st.world().bodies();
            bodies.iter().position(|b| b.name == name).ok_or_else(|| {
                range(format!(
                    "no body is called '{name}' (the bodies: {})",
                    name_list(bodies.iter().map(|b| b.name.as_str()))
                ))
            })
        })
    }

    /// A body's world node ids as `(first, count)`: they are
    /// `first..first + count`.
    fn body_nodes(&self, py: Python<'_>, body: i64) -> PyResult<(u32, u32)> {
        self.read(py, |st| {
            let b = body_of(st.world(), body)?;
            Ok((b.nodes.start, b.nodes.end - b.nodes.start))
        })
    }

    /// The world node id of node `local` of `body` (its mesh index).
    fn body_node(&self, py: Python<'_>, body: i64, local: i64) -> PyResult<u32> {
        self.read(py, |st| {
            let b = body_of(st.world(), body)?;
            u32::try_from(local)
                .ok()
                .and_then(|l| b.node(l))
                .map(|n| n.0)
                .ok_or_else(|| {
                    range(format!(
                        "body {body} '{}' has no node {local} (it has {})",
                        b.name,
                        b.node_count()
                    ))
                })
        })
    }

    /// A body's outer surface, `(t, 3)` int64 world node ids (a copy).
    fn body_surface<'py>(&self, py: Python<'py>, body: i64) -> PyResult<Bound<'py, PyArray2<i64>>> {
        self.read(py, |st| {
            Ok(arrays::tuple_array(py, &body_of(st.world(), body)?.surface))
        })
    }

    /// A solid body's tets, `(m, 4)` int64 world node ids, positively oriented (a
    /// copy; empty for hollow bodies).
    fn body_tets<'py>(&self, py: Python<'py>, body: i64) -> PyResult<Bound<'py, PyArray2<i64>>> {
        self.read(py, |st| {
            Ok(arrays::tuple_array(py, &body_of(st.world(), body)?.tets))
        })
    }

    /// A body's volume over its rest volume (the tets' sum for a solid, the
    /// enclosed volume for a hollow body).
    fn volume_ratio(&self, py: Python<'_>, body: i64) -> PyResult<f64> {
        self.read(py, |st| {
            body_of(st.world(), body)?;
            Ok(st.world().volume_ratio(body as usize))
        })
    }

    /// Each tet's volume over its rest volume for a solid body, a `(m,)` float64
    /// array in the order of `body_tets` (empty for hollow bodies).
    fn tet_volume_ratios<'py>(
        &self,
        py: Python<'py>,
        body: i64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.read(py, |st| {
            let w = st.world();
            let b = body_of(w, body)?;
            let now = &w.nodes().positions;
            let rest = &w.nodes().rest_positions;
            let r: Vec<f64> = b
                .tets
                .iter()
                .map(|&t| tet_volume(now, t) / tet_volume(rest, t))
                .collect();
            Ok(PyArray1::from_vec(py, r))
        })
    }

    /// Set where kinematic world node `node` must be at the end of the next frame
    /// (`target`, 3 floats, m); it moves there over the frame's substeps.
    /// `OutOfRangeError` for an unknown node, `WrongStateError` for one that is not
    /// kinematic.
    fn set_kinematic_target(
        &self,
        py: Python<'_>,
        node: i64,
        target: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let t = arrays::vec3(target, "target")?;
        self.change(py, |st| {
            let id = node_id(st.world(), node)?;
            st.world_mut()
                .set_kinematic_target(id, t)
                .map_err(world_error)
        })
    }

    /// `set_kinematic_target` for many nodes: `nodes` `(k,)` world ids, `targets`
    /// `(k, 3)`. All are checked before any is set.
    fn set_kinematic_targets(
        &self,
        py: Python<'_>,
        nodes: &Bound<'_, PyAny>,
        targets: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let ids = arrays::index_list(nodes, "nodes")?;
        let t = arrays::points(targets, "targets")?;
        if ids.len() != t.len() {
            return Err(invalid(format!(
                "nodes has {} entries but targets {} rows",
                ids.len(),
                t.len()
            )));
        }
        self.change(py, |st| {
            let w = st.world();
            for &k in &ids {
                let id = node_id(w, i64::from(k))?;
                if w.nodes().kinds[id.0 as usize] != viscera::NodeKind::Kinematic {
                    return Err(state(format!("node {k} is not kinematic")));
                }
            }
            let w = st.world_mut();
            for (&k, &p) in ids.iter().zip(&t) {
                w.set_kinematic_target(NodeId(k), p).map_err(world_error)?;
            }
            Ok(())
        })
    }

    /// Set the external force (N, 3 floats) on world node `node`, replacing the
    /// one before.
    fn set_external_force(
        &self,
        py: Python<'_>,
        node: i64,
        force: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let f = arrays::vec3(force, "force")?;
        self.change(py, |st| {
            let id = node_id(st.world(), node)?;
            st.world_mut()
                .set_external_force(id, f)
                .map_err(world_error)
        })
    }

    /// `set_external_force` for many nodes: `nodes` `(k,)`, `forces` `(k, 3)` (N).
    fn set_external_forces(
        &self,
        py: Python<'_>,
        nodes: &Bound<'_, PyAny>,
        forces: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let ids = arrays::index_list(nodes, "nodes")?;
        let f = arrays::points(forces, "forces")?;
        if ids.len() != f.len() {
            return Err(invalid(format!(
                "nodes has {} entries but forces {} rows",
                ids.len(),
                f.len()
            )));
        }
        self.change(py, |st| {
            for &k in &ids {
                node_id(st.world(), i64::from(k))?;
            }
            let w = st.world_mut();
            for (&k, &v) in ids.iter().zip(&f) {
                w.set_external_force(NodeId(k), v).map_err(world_error)?;
            }
            Ok(())
        })
    }

    /// The external forces on every node, `(n, 3)` float32 (N): a copy.
    fn external_forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.read(py, |st| {
            Ok(arrays::vec3_array(py, &st.world().nodes().external_forces))
        })
    }

    /// Move plane `plane` (in the order added) to `normal · x = offset` (m) from the
    /// next step on.
    fn set_plane_offset(&self, py: Python<'_>, plane: usize, offset: f32) -> PyResult<()> {
        self.change(py, |st| {
            st.world_mut()
                .set_plane_offset(plane, offset)
                .map_err(world_error)
        })
    }

    /// Number of tools.
    #[getter]
    fn tool_count(&self, py: Python<'_>) -> PyResult<usize> {
        self.read(py, |st| Ok(st.world().tools().len()))
    }

    /// The tools' names (a scene file's `[[tool]]` names, the builder's, or
    /// `grasper` in the default scene).
    fn tool_names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.read(py, |st| {
            Ok(st
                .world()
                .tool_names()
                .into_iter()
                .map(String::from)
                .collect())
        })
    }

    /// The index of the tool called `name`; `OutOfRangeError` listing the names.
    fn find_tool(&self, py: Python<'_>, name: &str) -> PyResult<usize> {
        self.read(py, |st| {
            let names = st.world().tool_names();
            names.iter().position(|n| *n == name).ok_or_else(|| {
                range(format!(
                    "no tool is called '{name}' (the tools: {})",
                    name_list(names.iter().copied())
                ))
            })
        })
    }

    /// The pose tool `tool` is moving to (the last one set).
    fn tool_pose(&self, py: Python<'_>, tool: i64) -> PyResult<PyPose> {
        self.read(py, |st| {
            let id = tool_id(st.world(), tool)?;
            Ok(PyPose::from(&st.world().tools()[id.0 as usize].pose))
        })
    }

    /// Set where `tool` must be at the end of the next frame (a `Pose` or
    /// `(position, rotation, opening)`); its spheres move there over the frame's
    /// substeps. Closing a grasper's jaws below 0.15 rad grasps the tissue between
    /// them; opening past 0.3 rad lets go.
    fn set_tool_pose(&self, py: Python<'_>, tool: i64, pose: &Bound<'_, PyAny>) -> PyResult<()> {
        let p = pose_arg(pose, "pose")?;
        self.change(py, |st| {
            let id = tool_id(st.world(), tool)?;
            st.world_mut().set_tool_pose(id, p).map_err(world_error)
        })
    }

    /// Set only the jaw opening (rad) of `tool`, keeping its position and rotation.
    fn set_jaw(&self, py: Python<'_>, tool: i64, opening: f32) -> PyResult<()> {
        if !opening.is_finite() {
            return Err(invalid(format!("opening = {opening} is not finite")));
        }
        self.change(py, |st| {
            let id = tool_id(st.world(), tool)?;
            let mut p = st.world().tools()[id.0 as usize].pose;
            p.opening = opening;
            st.world_mut().set_tool_pose(id, p).map_err(world_error)
        })
    }

    /// Close `tool`'s jaws (opening `opening`, default 0): it grasps the tissue
    /// between them at the next step.
    #[pyo3(signature = (tool, opening = 0.0))]
    fn grasp(&self, py: Python<'_>, tool: i64, opening: f32) -> PyResult<()> {
        self.set_jaw(py, tool, opening)
    }

    /// Open `tool`'s jaws (opening `opening`, default 0.6 rad): it lets go.
    #[pyo3(signature = (tool, opening = 0.6))]
    fn release(&self, py: Python<'_>, tool: i64, opening: f32) -> PyResult<()> {
        self.set_jaw(py, tool, opening)
    }

    /// Whether `tool`'s jaws hold tissue.
    fn tool_grasping(&self, py: Python<'_>, tool: i64) -> PyResult<bool> {
        self.read(py, |st| {
            let id = tool_id(st.world(), tool)?;
            Ok(st.world().tools()[id.0 as usize].grasping)
        })
    }

    /// Force feedback: `(force, torque)`, two `(3,)` float32 arrays: the force (N)
    /// and torque (N·m, about the tool's origin) the tissue exerted on `tool` over
    /// the last substep (contact on its spheres plus the pull of what it grasps).
    fn tool_wrench<'py>(&self, py: Python<'py>, tool: i64) -> PyResult<Wrench<'py>> {
        self.read(py, |st| {
            let id = tool_id(st.world(), tool)?;
            let (f, t) = st.world().tool_wrench(id);
            Ok((arrays::vec3_1d(py, f), arrays::vec3_1d(py, t)))
        })
    }

    /// Number of node drives (`[[body.drive]]`) of a scene-file world; 0 otherwise.
    #[getter]
    fn drive_count(&self, py: Python<'_>) -> PyResult<usize> {
        self.read(py, |st| {
            Ok(match &st.src {
                Source::Scripted(s) => s.drives().len(),
                Source::Built(_) => 0,
            })
        })
    }

    /// The drives' names (a scene-file world's; `BODY_drive_K` by default).
    fn drive_names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.read(py, |st| {
            Ok(match &st.src {
                Source::Scripted(s) => s.drives().iter().map(|d| d.name.clone()).collect(),
                Source::Built(_) => Vec::new(),
            })
        })
    }

    /// The index of the drive called `name` (a scene-file world).
    fn find_drive(&self, py: Python<'_>, name: &str) -> PyResult<usize> {
        self.read(py, |st| {
            let s = scene_file_of(st)?;
            s.drive_index(name).ok_or_else(|| {
                range(format!(
                    "no drive is called '{name}' (the drives: {})",
                    name_list(s.drives.iter().map(|d| d.name.as_str()))
                ))
            })
        })
    }

    /// The force (N, `(3,)` float32) drive `drive` applied to its nodes over the
    /// last step, summed (what a displacement-controlled rig's load cell reads).
    fn drive_force<'py>(
        &self,
        py: Python<'py>,
        drive: usize,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        self.read(py, |st| {
            let s = scene_file_of(st)?;
            let v = s.drive_force(drive).ok_or_else(|| {
                range(format!(
                    "drive {drive} does not exist (the scene has {} drives)",
                    s.drives.len()
                ))
            })?;
            Ok(arrays::vec3_1d(py, v))
        })
    }

    /// Every drive's force, `(d, 3)` float32 (N), in drive order (empty for a world
    /// that is not from a scene file).
    fn drive_forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.read(py, |st| {
            let v: Vec<Vec3> = match &st.src {
                Source::Scripted(s) => (0..s.drives().len())
                    .map(|k| s.drive_force(k).unwrap_or(Vec3::NAN))
                    .collect(),
                Source::Built(_) => Vec::new(),
            };
            Ok(arrays::vec3_array(py, &v))
        })
    }

    /// Islands restored by the fault check since the world was made.
    #[getter]
    fn fault_count(&self, py: Python<'_>) -> PyResult<u64> {
        self.read(py, |st| Ok(st.world().fault_count()))
    }

    /// The faults of the last frame (empty in a healthy frame): each an island that
    /// failed the check and was put back to the frame's start, as a dict with
    /// `island` (index), `frame`, `node` (its first failing world node), `kind`
    /// (`non_finite_position`, `non_finite_velocity`, `runaway`, `volume_runaway`,
    /// `energy_growth`) and `message` (the engine's sentence).
    fn faults<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.read(py, |st| {
            st.world()
                .faults()
                .iter()
                .map(|f| {
                    let d = PyDict::new(py);
                    d.set_item("island", f.island)?;
                    d.set_item("frame", f.frame)?;
                    d.set_item("node", f.node.0)?;
                    d.set_item("kind", fault_kind(&f.kind))?;
                    d.set_item("message", f.to_string())?;
                    Ok(d)
                })
                .collect()
        })
    }

    /// The build's notes (turned tets, flipped surfaces, warnings), one line each.
    #[getter]
    fn warnings(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.read(py, |st| Ok(st.warnings.clone()))
    }

    /// The solver settings (a copy: assign `world.settings = s` to change them).
    #[getter]
    fn settings(&self, py: Python<'_>) -> PyResult<PySettings> {
        self.read(py, |st| {
            Ok(PySettings {
                inner: *st.world().settings(),
            })
        })
    }

    /// Replace the solver settings from the next step on (checked; the old ones are
    /// kept on failure).
    #[setter]
    fn set_settings(&self, py: Python<'_>, settings: PySettings) -> PyResult<()> {
        self.change(py, |st| {
            st.world_mut()
                .set_settings(settings.inner)
                .map_err(world_error)
        })
    }

    /// Set the spring mode by name (`Settings.names("spring_mode")`), keeping the
    /// other settings.
    fn set_spring_mode(&self, py: Python<'_>, mode: &str) -> PyResult<()> {
        let m: viscera::SpringMode = mode
            .parse()
            .map_err(|e: viscera::names::UnknownName| invalid(e.to_string()))?;
        self.change(py, |st| {
            let s = viscera::SolverSettings {
                spring_mode: m,
                ..*st.world().settings()
            };
            st.world_mut().set_settings(s).map_err(world_error)
        })
    }

    /// For the tests of the panic guard only: panic inside a change of the world,
    /// which poisons it (every later call raises `InternalError`).
    fn _panic_for_tests(&self, py: Python<'_>) -> PyResult<()> {
        self.change(py, |_| panic!("a panic the tests asked for"))
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        self.read(py, |st| {
            let w = st.world();
            Ok(format!(
                "viscera.World({} nodes, {} bodies, {} tools, t = {} s)",
                w.nodes().len(),
                w.bodies().len(),
                w.tools().len(),
                w.time()
            ))
        })
    }
}

/// Register the class.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyWorld>()?;
    Ok(())
}
