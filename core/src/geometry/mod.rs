//! Geometry: plain mesh containers and procedural generators.
//!
//! Meshes here are pure data (positions in metres, `u32` element indices); they know
//! nothing of masses, springs or constraints. The scene builder turns them into bodies.

pub mod collide;
pub mod measure;
mod mesh;
pub mod procedural;
// Tooling: the `tetrahedralize` feature (or `tooling`).
#[cfg(feature = "tetrahedralize")]
pub mod tetrahedralize;

pub use mesh::{TetMesh, TriMesh};
