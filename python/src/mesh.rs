//! Mesh files in and out: `load_mesh` / `parse_mesh` (Gmsh `.msh`, TetGen, VTK
//! legacy `.vtk`, VTK XML `.vtu` / `.vtp`, `.obj`, `.stl`) into a `Mesh`, and
//! `save_mesh`, `write_vtu`, `write_vtp` out of arrays.

use crate::arrays;
use crate::errors::{guard, invalid, MeshError};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::PathBuf;
use viscera::geometry::{TetMesh, TriMesh};
use viscera::io::{self, ImportOptions, MeshFile, MeshFormat, VtkXmlEncoding};

/// What a mesh file holds, node indices renumbered `0..n` in file order: `positions`
/// `(n, 3)` float32 (m, after `scale`), `node_ids` the file's own ids `(n,)` uint64,
/// `tets` `(m, 4)` and `triangles` `(t, 3)` int64, and `skipped`, the elements of
/// other types the reader skipped as `(type name, count)`. Each attribute read is a
/// new copy.
#[pyclass(module = "viscera", name = "Mesh", frozen)]
pub struct PyMesh {
    inner: MeshFile,
}

#[pymethods]
impl PyMesh {
    /// Node positions, `(n, 3)` float32 (m).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        arrays::vec3_array(py, &self.inner.positions)
    }

    /// The file's id of each node, `(n,)` uint64.
    #[getter]
    fn node_ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_slice(py, &self.inner.node_ids)
    }

    /// Tetrahedra, `(m, 4)` int64 indices into `positions`, as the file orders their
    /// corners.
    #[getter]
    fn tets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        arrays::tuple_array(py, &self.inner.tets)
    }

    /// Triangles, `(t, 3)` int64 indices into `positions`.
    #[getter]
    fn triangles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        arrays::tuple_array(py, &self.inner.triangles)
    }

    /// Skipped elements as `(type name, count)`, sorted by name.
    #[getter]
    fn skipped(&self) -> Vec<(String, usize)> {
        self.inner.skipped.clone()
    }

    /// The surface triangles: the file's triangles if it holds any, otherwise the
    /// boundary of its tets, `(t, 3)` int64.
    fn surface<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i64>>> {
        guard(|| Ok(arrays::tuple_array(py, &self.inner.surface().triangles)))
    }

    fn __repr__(&self) -> String {
        format!(
            "viscera.Mesh({} nodes, {} tets, {} triangles)",
            self.inner.positions.len(),
            self.inner.tets.len(),
            self.inner.triangles.len()
        )
    }
}

fn options(scale: f32, flip_inside_out: bool) -> PyResult<ImportOptions> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(invalid(format!("scale = {scale} must be finite and > 0")));
    }
    Ok(ImportOptions {
        scale,
        flip_inside_out,
    })
}

/// Read the mesh at `path`, its format chosen by the extension (`.msh`, `.node` /
/// `.ele` / `.face`, `.vtk`, `.vtu`, `.vtp`, `.obj`, `.stl`). `scale` converts the
/// file's length unit to metres (0.001 for millimetres); `flip_inside_out` turns an
/// inward-wound closed surface (and negative tets) the right way round. Raises
/// `MeshError` naming the file and the line or byte at fault.
#[pyfunction]
#[pyo3(signature = (path, scale = 1.0, flip_inside_out = false))]
fn load_mesh(py: Python<'_>, path: PathBuf, scale: f32, flip_inside_out: bool) -> PyResult<PyMesh> {
    let opts = options(scale, flip_inside_out)?;
    guard(|| {
        let m = py
            .detach(|| io::load_mesh(&path, &opts))
            .map_err(|e| MeshError::new_err(e.to_string()))?;
        Ok(PyMesh { inner: m })
    })
}

/// The format names `parse_mesh` takes.
const FORMATS: [(&str, MeshFormat); 7] = [
    ("msh", MeshFormat::Gmsh),
    ("node", MeshFormat::TetGen),
    ("vtk", MeshFormat::VtkLegacy),
    ("vtu", MeshFormat::Vtu),
    ("vtp", MeshFormat::Vtp),
    ("obj", MeshFormat::Obj),
    ("stl", MeshFormat::Stl),
];

/// Read a mesh held in memory (`data`, bytes) in `format`: `"msh"`, `"node"` (a
/// TetGen `.node` file alone), `"vtk"`, `"vtu"`, `"vtp"`, `"obj"` or `"stl"`.
#[pyfunction]
#[pyo3(signature = (data, format, scale = 1.0, flip_inside_out = false))]
fn parse_mesh(
    py: Python<'_>,
    data: &Bound<'_, PyBytes>,
    format: &str,
    scale: f32,
    flip_inside_out: bool,
) -> PyResult<PyMesh> {
    let opts = options(scale, flip_inside_out)?;
    let fmt = FORMATS
        .iter()
        .find(|(n, _)| *n == format.trim_start_matches('.'))
        .map(|&(_, f)| f)
        .ok_or_else(|| {
            let known: Vec<&str> = FORMATS.iter().map(|(n, _)| *n).collect();
            invalid(format!(
                "unknown mesh format '{format}' (known: {})",
                known.join(", ")
            ))
        })?;
    let bytes = data.as_bytes().to_vec();
    guard(|| {
        let m = py
            .detach(|| io::parse_mesh(&bytes, fmt, &opts))
            .map_err(|e| MeshError::new_err(e.to_string()))?;
        Ok(PyMesh { inner: m })
    })
}

/// The encoding names of `write_vtu` and `write_vtp`.
const ENCODINGS: [(&str, VtkXmlEncoding); 5] = [
    ("ascii", VtkXmlEncoding::Ascii),
    ("binary", VtkXmlEncoding::Binary),
    ("binary_zlib", VtkXmlEncoding::BinaryZlib),
    ("appended", VtkXmlEncoding::Appended),
    ("appended_zlib", VtkXmlEncoding::AppendedZlib),
];

fn encoding(name: &str) -> PyResult<VtkXmlEncoding> {
    ENCODINGS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|&(_, e)| e)
        .ok_or_else(|| {
            let known: Vec<&str> = ENCODINGS.iter().map(|(n, _)| *n).collect();
            invalid(format!(
                "unknown VTK XML encoding '{name}' (known: {})",
                known.join(", ")
            ))
        })
}

/// Check indices against the node count (the writers need them in range).
fn check_indices<const K: usize>(v: &[[u32; K]], n: usize, what: &str) -> PyResult<()> {
    for (k, t) in v.iter().enumerate() {
        if let Some(&i) = t.iter().find(|&&i| i as usize >= n) {
            return Err(invalid(format!(
                "{what}: row {k} refers to node {i}, but there are {n} nodes"
            )));
        }
    }
    Ok(())
}

fn write_file(
    path: &PathBuf,
    f: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> PyResult<()> {
    let run = || -> std::io::Result<()> {
        let file = std::fs::File::create(path)?;
        let mut w = std::io::BufWriter::new(file);
        f(&mut w)?;
        std::io::Write::flush(&mut w)
    };
    run().map_err(|e| MeshError::new_err(format!("{}: {e}", path.display())))
}

/// Write a tet mesh as a VTK XML unstructured grid (`.vtu`): `positions` `(n, 3)`
/// (m), `tets` `(m, 4)`, `encoding` one of `"ascii"`, `"binary"`, `"binary_zlib"`
/// (default), `"appended"`, `"appended_zlib"`.
#[pyfunction]
#[pyo3(signature = (path, positions, tets, encoding = "binary_zlib"))]
fn write_vtu(
    path: PathBuf,
    positions: &Bound<'_, PyAny>,
    tets: &Bound<'_, PyAny>,
    encoding: &str,
) -> PyResult<()> {
    let enc = self::encoding(encoding)?;
    let positions = arrays::points(positions, "positions")?;
    let tets = arrays::tuples::<4>(tets, "tets")?;
    check_indices(&tets, positions.len(), "tets")?;
    guard(|| {
        let mesh = TetMesh { positions, tets };
        write_file(&path, |w| io::write_vtu(w, &mesh, enc))
    })
}

/// Write a triangle surface as VTK XML polydata (`.vtp`): `positions` `(n, 3)`
/// (m), `triangles` `(t, 3)`, `encoding` as for `write_vtu`.
#[pyfunction]
#[pyo3(signature = (path, positions, triangles, encoding = "binary_zlib"))]
fn write_vtp(
    path: PathBuf,
    positions: &Bound<'_, PyAny>,
    triangles: &Bound<'_, PyAny>,
    encoding: &str,
) -> PyResult<()> {
    let enc = self::encoding(encoding)?;
    let positions = arrays::points(positions, "positions")?;
    let triangles = arrays::tuples::<3>(triangles, "triangles")?;
    check_indices(&triangles, positions.len(), "triangles")?;
    guard(|| {
        let mesh = TriMesh {
            positions,
            triangles,
        };
        write_file(&path, |w| io::write_vtp(w, &mesh, enc))
    })
}

/// Write a mesh in the format of `path`'s extension (viscera's `save_mesh`): `.msh`
/// (Gmsh 2.2), `.vtk`, `.vtu`, `.vtp`, `.node` (TetGen, tets required), `.obj`,
/// `.stl`. Give `tets` `(m, 4)`, `triangles` `(t, 3)` or both over the same
/// `positions`.
#[pyfunction]
#[pyo3(signature = (path, positions, tets = None, triangles = None))]
fn save_mesh(
    path: PathBuf,
    positions: &Bound<'_, PyAny>,
    tets: Option<&Bound<'_, PyAny>>,
    triangles: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    let positions = arrays::points(positions, "positions")?;
    let tets = tets.map(|t| arrays::tuples::<4>(t, "tets")).transpose()?;
    let triangles = triangles
        .map(|t| arrays::tuples::<3>(t, "triangles"))
        .transpose()?
        .unwrap_or_default();
    if let Some(t) = &tets {
        check_indices(t, positions.len(), "tets")?;
    }
    check_indices(&triangles, positions.len(), "triangles")?;
    guard(|| {
        let tet_mesh = tets.map(|tets| TetMesh {
            positions: positions.clone(),
            tets,
        });
        let surface = TriMesh {
            positions,
            triangles,
        };
        io::save_mesh(&path, tet_mesh.as_ref(), &surface)
            .map_err(|e| MeshError::new_err(format!("{}: {e}", path.display())))
    })
}

/// Register the class and functions.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMesh>()?;
    m.add_function(wrap_pyfunction!(load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(parse_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(write_vtu, m)?)?;
    m.add_function(wrap_pyfunction!(write_vtp, m)?)?;
    m.add_function(wrap_pyfunction!(save_mesh, m)?)?;
    Ok(())
}
