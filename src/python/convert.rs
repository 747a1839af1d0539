//! numpy arrays in and out, paths, JSON values and images as Python objects.
//!
//! Inputs: any array-like is taken through `numpy.ascontiguousarray(x, dtype=float64)`, which
//! returns a C-contiguous float64 array unchanged (no copy) and converts anything else once.
//! Outputs: brume's `Vec`s become numpy arrays without a copy (numpy takes ownership).

use crate::image::Image;
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{PyArray, PyArrayDyn};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::PathBuf;

/// A C-contiguous float64 view of `x` (zero-copy when `x` already is one).
pub fn f64_array<'py>(x: &Bound<'py, PyAny>, what: &str) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let py = x.py();
    let np = py.import("numpy")?;
    let kw = PyDict::new(py);
    kw.set_item("dtype", "float64")?;
    let a = np
        .call_method("ascontiguousarray", (x,), Some(&kw))
        .map_err(|e| PyTypeError::new_err(format!("{what}: expected a numeric array: {e}")))?;
    a.cast_into::<PyArrayDyn<f64>>()
        .map_err(|e| PyTypeError::new_err(format!("{what}: expected a float64 array: {e}")))
}

/// A new numpy array of `shape` owning `data` (row-major), no copy.
pub fn out_f64<'py>(
    py: Python<'py>,
    shape: &[usize],
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let a = ArrayD::from_shape_vec(IxDyn(shape), data)
        .map_err(|e| PyTypeError::new_err(format!("internal: array of shape {shape:?}: {e}")))?;
    Ok(PyArray::from_owned_array(py, a).into_any())
}

/// As [`out_f64`] in float32.
pub fn out_f32<'py>(
    py: Python<'py>,
    shape: &[usize],
    data: Vec<f32>,
) -> PyResult<Bound<'py, PyAny>> {
    let a = ArrayD::from_shape_vec(IxDyn(shape), data)
        .map_err(|e| PyTypeError::new_err(format!("internal: array of shape {shape:?}: {e}")))?;
    Ok(PyArray::from_owned_array(py, a).into_any())
}

/// The path in `x` (a `str` or an `os.PathLike`), or `None` for anything else.
pub fn as_path(x: &Bound<'_, PyAny>) -> Option<PathBuf> {
    if x.is_instance_of::<PyString>() || x.hasattr("__fspath__").unwrap_or(false) {
        x.extract::<PathBuf>().ok()
    } else {
        None
    }
}

/// A serialisable value as the Python object `json.loads` makes of its JSON text (dicts,
/// lists, floats, ints, strings, None): the same as reading the file the CLI writes.
pub fn json_to_py<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| PyTypeError::new_err(format!("internal: JSON: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// An image as a dict: `radiance` (H, W, 3) float64 linear RGB, and each named channel
/// (`optical_depth`, `transmittance`, ...) as an (H, W) float64 array. The CLI's EXR holds the
/// same values rounded to float32 (channels R, G, B and the names).
pub fn image_to_py<'py>(py: Python<'py>, img: Image) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (w, h) = (img.width, img.height);
    let rgb: Vec<f64> = img.radiance.iter().flat_map(|v| v.to_array()).collect();
    d.set_item("radiance", out_f64(py, &[h, w, 3], rgb)?)?;
    for c in img.channels {
        d.set_item(c.name, out_f64(py, &[h, w], c.data)?)?;
    }
    Ok(d)
}
