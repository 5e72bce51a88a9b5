//! # viscera
//!
//! A real-time soft-tissue engine: nonlinear viscoelastic mass-spring-dampers whose
//! forces feed the prediction of extended position-based dynamics (XPBD), which then
//! projects strain-limit, tet-volume, surface-volume, attachment and contact
//! constraints. The method is that of Xu, Lu & Liu (R. Soc. Open Sci. 2018); the model
//! as this crate defines it is written out in `docs/model.md` and, per piece, in the
//! module docs:
//!
//! - the spring law: [`viscera_simd`] (crate docs) and [`data`];
//! - the XPBD update and each constraint, contacts included: [`constraints`];
//! - collision geometry (spatial hash, closest points): [`geometry::collide`];
//! - the step: [`solver`];
//! - tools, grasping and force feedback: [`tool`] and [`world`];
//! - observables: [`world`];
//! - many worlds stepped in parallel: [`batch`];
//! - materials and their presets: [`material`] (per-spring constants) and [`tissue`]
//!   (physical units, mapped onto each mesh).
//!
//! ## Cargo features: the engine and the tooling
//!
//! With no features (the default), the crate is the engine alone: the modules above,
//! for a program that links viscera as a backend. Its dependency tree is
//! `viscera-simd`, `glam`, `bytemuck`, `thiserror` and `rayon` (with theirs). The
//! tooling is behind features, each named after what it enables; `tooling` turns all
//! of them on (the `viscera` command, the tests and the benches use it):
//!
//! | feature | enables | adds the dependencies |
//! |---|---|---|
//! | `io` | mesh files in and out (Gmsh, TetGen, VTK, OBJ, STL) and their summary: `io` | |
//! | `tetrahedralize` | filling a closed surface with tets: `geometry::tetrahedralize` | |
//! | `scene-file` | whole scenes described in TOML files: `scene_file` (turns on `io`) | `toml`, `serde` |
//! | `output` | files and pictures (VTK, ParaView series, the software rasteriser's PNG images): `output` | `png` |
//! | `scenes` | the embedded scenes (the default liver scene, the beam): `scenes` | |
//! | `scenes` and `scene-file` | one type for the embedded scenes and the scene files with their scripts: `scripted`, and [`batch`]'s `step_scenes` | |
//! | `experiments` | the seed's experiments: `experiments` (turns on `scenes`) | |
//! | `tooling` | all of the above | |
//!
//! A user guide (scenes in Rust and in files, bringing your own mesh, choosing
//! parameters, force feedback, outputs) is `docs/guide.md`; the scene-file format is
//! `docs/scene-format.md`, the C API `docs/c-api.md`.
//!
//! Layers, each using only those below it: [`data`] and [`geometry`] →
//! [`constraints`] → [`solver`] → [`tool`], [`builder`] and [`world`] → [`batch`]
//! (many worlds stepped in parallel). The tooling sits on top: `output`,
//! `experiments` and `scenes` on [`world`]; `io` uses only [`geometry`] and
//! [`data`], and `scene_file` builds on `io`, [`builder`] and [`world`]; `scripted`
//! (one type for the scenes with a script) on `scenes` and `scene_file`, and
//! `batch::step_scenes` on `scripted`.
//!
//! Units are SI throughout (m, kg, s, N).
//!
//! ```
//! use viscera::{geometry::procedural, Material, SceneBuilder};
//! use glam::Vec3;
//!
//! let mesh = procedural::box_tets(Vec3::ZERO, Vec3::splat(0.06), [3, 3, 3]);
//! let mut scene = SceneBuilder::new();
//! let cube = scene.solid("cube", &mesh, &Material::soft_tissue());
//! scene.pin_where(cube, |p| p.z < 1e-6);
//! let (mut world, _report) = scene.build().expect("valid scene");
//! for _ in 0..10 {
//!     world.step();
//! }
//! assert!(world.volume_ratio(0) > 0.95);
//! ```

pub mod batch;
pub mod builder;
pub mod constraints;
pub mod data;
#[cfg(feature = "experiments")]
pub mod experiments;
pub mod geometry;
#[cfg(feature = "io")]
pub mod io;
pub mod material;
pub mod names;
#[cfg(feature = "output")]
pub mod output;
#[cfg(feature = "scene-file")]
pub mod scene_file;
#[cfg(feature = "scenes")]
pub mod scenes;
#[cfg(all(feature = "scenes", feature = "scene-file"))]
pub mod scripted;
pub mod solver;
pub mod tissue;
pub mod tool;
pub mod world;

pub use builder::{
    BodyId, BodyMaterial, BuildError, BuildReport, Collision, ContactParams, SceneBuilder,
};
pub use data::{NodeId, NodeKind};
pub use glam;
pub use material::{Material, StrainLimit};
pub use solver::{
    Dashpot, Fault, FaultKind, Island, Kernels, Solver, SolverSettings, SpringMode,
    DEFAULT_MAX_SUBSTEPS, HYBRID_MIN_COLOUR, PARALLEL_ISLAND,
};
pub use tissue::{Elasticity, PronyTerm, SpringMapping, Tissue};
pub use tool::{ToolDesc, ToolId, ToolPart, ToolPose};
pub use world::{ContactStats, SleepParams, World, WorldError};
