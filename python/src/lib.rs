//! Python bindings of viscera: the `viscera._viscera` extension module (PyO3, numpy).
//!
//! The Python package `viscera` (python/viscera) re-exports everything here. By
//! concern:
//!
//! - `errors`: the exception classes and the guard that turns panics into them;
//! - `arrays`: numpy arrays in (checked shapes, dtypes, indices) and out;
//! - `params`: `Material`, `Tissue`, `Settings`, `Pose`;
//! - `builder`: `SceneBuilder`, scenes from arrays;
//! - `world`: `World`, stepping, reading state, driving nodes and tools;
//! - `batch`: `Batch`, many worlds stepped in parallel with the GIL released;
//! - `mesh`: mesh files in and out (`load_mesh`, `save_mesh`, `write_vtu`, ...).
//!
//! docs/python.md is the user's guide.

mod arrays;
mod batch;
mod builder;
mod errors;
mod mesh;
mod params;
mod world;

use pyo3::prelude::*;

/// The extension module: every class, function and exception of the package.
#[pymodule]
fn _viscera(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    errors::register(py, m)?;
    params::register(m)?;
    builder::register(m)?;
    world::register(m)?;
    batch::register(m)?;
    mesh::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
