//! numpy arrays in and out.
//!
//! Inputs are anything `numpy.asarray` takes (arrays of any float or integer dtype,
//! lists, tuples). Floats are converted to `float32`, the engine's precision; indices
//! must have an integer dtype (a float array of indices is refused rather than
//! truncated) and lie in `0..=u32::MAX`, the message naming the array and the first
//! bad entry. Outputs are new arrays the caller owns (copies): `float32` for
//! positions and vectors, `int64` for indices, `float64` for energies and ratios.

use crate::errors::invalid;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use viscera::glam::Vec3;

/// `numpy.asarray(obj)` and its dtype's kind letter (`f`, `i`, `u`, `b`, ...).
fn asarray<'py>(obj: &Bound<'py, PyAny>, what: &str) -> PyResult<(Bound<'py, PyAny>, char)> {
    let np = obj.py().import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj,))
        .map_err(|e| PyTypeError::new_err(format!("{what}: cannot be read as an array ({e})")))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    Ok((arr, kind.chars().next().unwrap_or('?')))
}

/// The shape of an array from `asarray`.
fn shape(arr: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
    arr.getattr("shape")?.extract()
}

/// Floats of any shape as `float32`, with their shape. Integer dtypes are accepted
/// (converted); booleans, strings, objects and complex numbers are not.
fn floats(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<f32>, Vec<usize>)> {
    let (arr, kind) = asarray(obj, what)?;
    if !matches!(kind, 'f' | 'i' | 'u') {
        let dt: String = arr.getattr("dtype")?.str()?.extract()?;
        return Err(PyTypeError::new_err(format!(
            "{what}: dtype {dt} is not a number type (give floats)"
        )));
    }
    let shape = shape(&arr)?;
    let arr = arr.call_method1("astype", ("float32",))?;
    let arr = arr.cast_into::<PyArrayDyn<f32>>().map_err(PyErr::from)?;
    let ro = arr.readonly();
    let v: Vec<f32> = ro.as_array().iter().copied().collect();
    Ok((v, shape))
}

/// Integers of any shape as `u32` (each checked to be in `0..=u32::MAX`), with their
/// shape. Only integer dtypes are accepted.
fn indices(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<u32>, Vec<usize>)> {
    let (arr, kind) = asarray(obj, what)?;
    let shape = shape(&arr)?;
    let size: usize = shape.iter().product();
    // An empty list reads as float64: an empty index array of any dtype is fine.
    if size == 0 {
        return Ok((Vec::new(), shape));
    }
    let values: Vec<i128> = match kind {
        'i' => {
            let a = arr.call_method1("astype", ("int64",))?;
            let a = a.cast_into::<PyArrayDyn<i64>>().map_err(PyErr::from)?;
            let ro = a.readonly();
            ro.as_array().iter().map(|&v| i128::from(v)).collect()
        }
        'u' => {
            let a = arr.call_method1("astype", ("uint64",))?;
            let a = a.cast_into::<PyArrayDyn<u64>>().map_err(PyErr::from)?;
            let ro = a.readonly();
            ro.as_array().iter().map(|&v| i128::from(v)).collect()
        }
        _ => {
            let dt: String = arr.getattr("dtype")?.str()?.extract()?;
            return Err(PyTypeError::new_err(format!(
                "{what}: dtype {dt} is not an integer type (node indices must be integers)"
            )));
        }
    };
    let mut out = Vec::with_capacity(values.len());
    for (k, &v) in values.iter().enumerate() {
        let Ok(u) = u32::try_from(v) else {
            return Err(invalid(format!(
                "{what}: entry {k} (flat) = {v} is not a node index (must be in 0..={})",
                u32::MAX
            )));
        };
        out.push(u);
    }
    Ok((out, shape))
}

/// A shape as `(a, b)` text.
fn shape_text(s: &[usize]) -> String {
    let parts: Vec<String> = s.iter().map(ToString::to_string).collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

/// Points from an `(n, 3)` array (m). An empty array of any shape is no points.
pub(crate) fn points(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Vec3>> {
    let (v, s) = floats(obj, what)?;
    if v.is_empty() {
        return Ok(Vec::new());
    }
    if s.len() != 2 || s[1] != 3 {
        return Err(invalid(format!(
            "{what}: shape {} is not (n, 3)",
            shape_text(&s)
        )));
    }
    Ok(v.chunks_exact(3).map(Vec3::from_slice).collect())
}

/// Index tuples from an `(m, K)` integer array. An empty array is none.
pub(crate) fn tuples<const K: usize>(
    obj: &Bound<'_, PyAny>,
    what: &str,
) -> PyResult<Vec<[u32; K]>> {
    let (v, s) = indices(obj, what)?;
    if v.is_empty() {
        return Ok(Vec::new());
    }
    if s.len() != 2 || s[1] != K {
        return Err(invalid(format!(
            "{what}: shape {} is not (m, {K})",
            shape_text(&s)
        )));
    }
    Ok(v.chunks_exact(K)
        .map(|c| std::array::from_fn(|k| c[k]))
        .collect())
}

/// A list of node indices from a 1-D integer array (or a single integer).
pub(crate) fn index_list(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<u32>> {
    let (v, s) = indices(obj, what)?;
    if s.len() > 1 {
        return Err(invalid(format!(
            "{what}: shape {} is not (k,)",
            shape_text(&s)
        )));
    }
    Ok(v)
}

/// One vector of 3 floats (a tuple, list or array of shape (3,)).
pub(crate) fn vec3(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec3> {
    let (v, s) = floats(obj, what)?;
    if s != [3] {
        return Err(invalid(format!(
            "{what}: shape {} is not (3,)",
            shape_text(&s)
        )));
    }
    Ok(Vec3::from_slice(&v))
}

/// `K` floats (a tuple, list or array of shape (K,)).
pub(crate) fn fixed<const K: usize>(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f32; K]> {
    let (v, s) = floats(obj, what)?;
    if s != [K] {
        return Err(invalid(format!(
            "{what}: shape {} is not ({K},)",
            shape_text(&s)
        )));
    }
    Ok(std::array::from_fn(|k| v[k]))
}

/// An `(n, 3)` `float32` array holding `v` (a copy).
pub(crate) fn vec3_array<'py>(py: Python<'py>, v: &[Vec3]) -> Bound<'py, PyArray2<f32>> {
    let flat: Vec<f32> = v.iter().flat_map(|p| p.to_array()).collect();
    Array2::from_shape_vec((v.len(), 3), flat)
        .expect("n * 3 floats")
        .into_pyarray(py)
}

/// An `(n, 3)` `float32` array from `3 n` floats (a copy).
pub(crate) fn flat3_array<'py>(py: Python<'py>, flat: &[f32]) -> Bound<'py, PyArray2<f32>> {
    Array2::from_shape_vec((flat.len() / 3, 3), flat.to_vec())
        .expect("n * 3 floats")
        .into_pyarray(py)
}

/// A `(3,)` `float32` array.
pub(crate) fn vec3_1d<'py>(py: Python<'py>, v: Vec3) -> Bound<'py, PyArray1<f32>> {
    PyArray1::from_slice(py, &v.to_array())
}

/// An `(m, K)` `int64` array of index tuples (a copy).
pub(crate) fn tuple_array<'py, const K: usize>(
    py: Python<'py>,
    v: &[[u32; K]],
) -> Bound<'py, PyArray2<i64>> {
    let flat: Vec<i64> = v.iter().flatten().map(|&i| i64::from(i)).collect();
    Array2::from_shape_vec((v.len(), K), flat)
        .expect("m * K indices")
        .into_pyarray(py)
}
