//! Wavelets (thesis 4.4–4.5, 9.1.2) and fogmaps (ch. 10): `wavelet_decompose`,
//! `wavelet_reconstruct`, `fogmap_julia`.
//!
//! `wavelet_decompose` returns what `brume wavelet decompose` writes: the manifest (the same
//! JSON as the library's own writer writes, built in memory) and one array per layer keyed by its file
//! stem (`approx`, `detail_{j}_{kind}`), or `packed` for the rows-first ordering. With
//! `layout="pywt"` (Haar, periodic mode) it returns PyWavelets' `wavedec`/`wavedec2` list
//! instead: orthonormal coefficients, coarsest first.

use super::convert::{as_path, f64_array, out_f32, out_f64};
use super::errors::{brume_err, to_py};
use crate::bspline::BSpline;
use crate::fogmap::{self, JuliaParams};
use crate::io::{self, Dtype};
use crate::wavelet::map::{decompose_map, MapDecomposition, MapPyramid};
use crate::wavelet::store::{self, Stored};
use crate::wavelet::{Extension, Scalar, Subband, Transform};
use numpy::{PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::collections::HashMap;
use std::path::Path;

fn precision_arg(s: &str) -> PyResult<Dtype> {
    match s {
        "f32" => Ok(Dtype::F32),
        "f64" => Ok(Dtype::F64),
        other => Err(brume_err(format!(
            "parameter `precision`: expected f32 or f64, got {other}"
        ))),
    }
}

/// A layer's values as a numpy array in the pyramid's precision.
fn layer_array<'py, T: Scalar>(
    py: Python<'py>,
    shape: &[usize],
    data: &[T],
    precision: Dtype,
    scale: f64,
) -> PyResult<Bound<'py, PyAny>> {
    if precision == Dtype::F32 {
        out_f32(
            py,
            shape,
            data.iter().map(|v| (v.to_f64() * scale) as f32).collect(),
        )
    } else {
        out_f64(py, shape, data.iter().map(|v| v.to_f64() * scale).collect())
    }
}

/// PyWavelets' coefficient list of a periodic Haar pyramid: `[cA, cD_coarsest, ..., cD_finest]`
/// (1D) or `[cA, (cH, cV, cD), ...]` (2D), brume's unnormalised coefficients times
/// `2^{(L−j)/2}` (1D) or `2^{L−j}` (2D) at level `j` (the approximation at level 0); pywt's
/// `(cH, cV, cD)` are brume's `phi_psi`, `psi_phi`, `psi_psi`.
fn pywt_list<'py, T: Scalar>(
    py: Python<'py>,
    d: &MapDecomposition<T>,
    precision: Dtype,
) -> PyResult<Bound<'py, PyList>> {
    let p = match &d.pyramid {
        MapPyramid::Alternating(p) => p,
        MapPyramid::RowsFirst(_) => {
            return Err(brume_err(
                "parameter `layout`: pywt needs the alternating ordering (pywt's wavedec2 alternates rows and columns), got rows-first",
            ))
        }
    };
    let levels = d.transform.levels as i32;
    let two_d = p.input_shape.len() == 2;
    let scale = |j: usize| -> f64 {
        let e = levels - j as i32;
        if two_d {
            2f64.powi(e)
        } else {
            2f64.powi(e / 2)
                * if e % 2 == 1 {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                }
        }
    };
    let arr = |l: &Subband<T>| layer_array(py, &l.shape, &l.data, precision, scale(l.level));
    let out = PyList::empty(py);
    out.append(arr(&p.approx)?)?;
    if two_d {
        for chunk in p.details.chunks(3) {
            let t = PyTuple::new(py, [arr(&chunk[0])?, arr(&chunk[1])?, arr(&chunk[2])?])?;
            out.append(t)?;
        }
    } else {
        for l in &p.details {
            out.append(arr(l)?)?;
        }
    }
    Ok(out)
}

fn decompose_as<'py, T: Scalar>(
    py: Python<'py>,
    t: &Transform,
    x: &[f64],
    shape: &[usize],
    rows_first: bool,
    tolerance: Option<f64>,
    precision: Dtype,
    pywt: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let (d, manifest) = py
        .detach(|| -> crate::Result<_> {
            let d = decompose_map::<T>(t, x, shape, rows_first, tolerance)?;
            let m = if pywt {
                String::new()
            } else {
                d.manifest(precision).to_json()?
            };
            Ok((d, m))
        })
        .map_err(to_py)?;
    if pywt {
        return Ok(pywt_list(py, &d, precision)?.into_any());
    }
    let out = PyDict::new(py);
    out.set_item(
        "manifest",
        py.import("json")?.call_method1("loads", (manifest,))?,
    )?;
    match &d.pyramid {
        MapPyramid::Alternating(p) => {
            let layers = PyDict::new(py);
            for l in p.layers() {
                layers.set_item(
                    l.file_stem(),
                    layer_array(py, &l.shape, &l.data, precision, 1.0)?,
                )?;
            }
            out.set_item("layers", layers)?;
        }
        MapPyramid::RowsFirst(p) => {
            out.set_item(
                "packed",
                layer_array(py, &p.shape, &p.data, precision, 1.0)?,
            )?;
        }
    }
    Ok(out.into_any())
}

/// Decomposes a 1D or 2D map (`brume wavelet decompose`): `basis` haar, linear, quadratic or
/// bspline:M; `boundary` periodic (also `periodization`, PyWavelets' name) or zero; `margin` and `tolerance` (zero mode) as the CLI's;
/// `ordering` alternating or rows-first; `precision` f32 or f64 (the arithmetic and the arrays).
///
/// Returns `{"manifest": dict, "layers": {stem: array}}` (rows-first: `"packed"` instead of
/// `"layers"`), the manifest being the CLI's `manifest.json`. With `layout="pywt"`: PyWavelets'
/// `wavedec`/`wavedec2` coefficient list (Haar, `boundary="periodization"` only, pywt's mode of
/// that name; `"periodic"` is refused there, since pywt's `periodic` is another mode). `map` is an array or the path of a map file (.npy, PNG, EXR).
#[pyfunction]
#[pyo3(signature = (map, basis, levels, boundary, *, margin = None, tolerance = None,
    ordering = "alternating", precision = "f64", layout = "brume"))]
#[allow(clippy::too_many_arguments)]
pub fn wavelet_decompose<'py>(
    py: Python<'py>,
    map: &Bound<'py, PyAny>,
    basis: &str,
    levels: usize,
    boundary: &str,
    margin: Option<usize>,
    tolerance: Option<f64>,
    ordering: &str,
    precision: &str,
    layout: &str,
) -> PyResult<Bound<'py, PyAny>> {
    if layout == "pywt" && boundary == "periodic" {
        return Err(brume_err(
            "parameter `boundary`: with layout=\"pywt\", \"periodic\" would name PyWavelets' mode \"periodic\", a different, redundant periodic extension that brume does not implement; brume's periodic mode is PyWavelets' \"periodization\": pass boundary=\"periodization\"",
        ));
    }
    let basis = BSpline::parse(basis).map_err(to_py)?;
    let boundary = Extension::parse(boundary).map_err(to_py)?;
    let precision = precision_arg(precision)?;
    let rows_first = match ordering {
        "alternating" => false,
        "rows-first" => true,
        other => {
            return Err(brume_err(format!(
                "parameter `ordering`: expected alternating or rows-first, got {other}"
            )))
        }
    };
    let pywt = match layout {
        "brume" => false,
        "pywt" => true,
        other => {
            return Err(brume_err(format!(
                "parameter `layout`: expected brume or pywt, got {other}"
            )))
        }
    };
    if pywt && (basis.name() != "haar" || boundary != Extension::Periodic) {
        return Err(brume_err(format!(
            "parameter `layout`: pywt's layout and normalisation are PyWavelets' orthonormal Haar in periodization mode: expected basis haar with boundary periodic, got {} {}",
            basis.name(),
            boundary.name()
        )));
    }
    if boundary == Extension::Periodic && margin.is_some() {
        return Err(brume_err(
            "parameter `margin`: applies to boundary zero only (periodic mode has no margins)",
        ));
    }
    let t = Transform::new(basis, levels, boundary).with_margin(margin.unwrap_or(0));
    let (shape, data): (Vec<usize>, Vec<f64>);
    let arr;
    let ro;
    let x: &[f64] = if let Some(p) = as_path(map) {
        let m = py
            .detach(|| -> crate::Result<io::Array> {
                let m = io::read_map(&p)?;
                m.expect_rank(&p.display().to_string(), &[1, 2])?;
                Ok(m)
            })
            .map_err(to_py)?;
        shape = m.shape;
        data = m.data;
        &data
    } else {
        arr = f64_array(map, "map")?;
        ro = arr.readonly();
        shape = ro.shape().to_vec();
        if shape.is_empty() || shape.len() > 2 {
            return Err(brume_err(format!(
                "map: expected a 1D or 2D array, got shape {shape:?}"
            )));
        }
        ro.as_slice().map_err(|e| brume_err(format!("map: {e}")))?
    };
    if precision == Dtype::F32 {
        decompose_as::<f32>(py, &t, x, &shape, rows_first, tolerance, precision, pywt)
    } else {
        decompose_as::<f64>(py, &t, x, &shape, rows_first, tolerance, precision, pywt)
    }
}

/// The parts of a decomposition dict (as `wavelet_decompose` returns): the manifest's JSON value
/// and the arrays by the file name the manifest gives them (`{stem}.npy`, `packed.npy`), each
/// rounded to the manifest's precision as the store would hold it.
fn dict_parts(d: &Bound<'_, PyDict>) -> PyResult<(serde_json::Value, HashMap<String, io::Array>)> {
    let py = d.py();
    let man = d
        .get_item("manifest")?
        .ok_or_else(|| brume_err("pyramid: the dict has no key `manifest`"))?;
    let text: String = py
        .import("json")?
        .call_method1("dumps", (&man,))?
        .extract()?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| brume_err(format!("pyramid: manifest: {e}")))?;
    let precision = match value.get("precision").and_then(|v| v.as_str()) {
        Some("f32") => Dtype::F32,
        _ => Dtype::F64,
    };
    let mut arrays = HashMap::new();
    let mut add = |name: &str, a: &Bound<'_, PyAny>| -> PyResult<()> {
        let a = f64_array(a, name)?;
        let ro = a.readonly();
        let data = ro
            .as_slice()
            .map_err(|e| brume_err(format!("{name}: {e}")))?;
        let file = format!("{name}.npy");
        let stored = stored_as(&file, ro.shape(), data, precision).map_err(to_py)?;
        arrays.insert(file, stored);
        Ok(())
    };
    if let Some(layers) = d.get_item("layers")? {
        let layers = layers
            .cast::<PyDict>()
            .map_err(|_| brume_err("pyramid: `layers` must be a dict of arrays"))?;
        for (k, v) in layers.iter() {
            let name: String = k.extract()?;
            if name.contains(['/', '\\']) || name.starts_with('.') {
                return Err(brume_err(format!("pyramid: layer name `{name}`")));
            }
            add(&name, &v)?;
        }
    }
    if let Some(p) = d.get_item("packed")? {
        add("packed", &p)?;
    }
    Ok((value, arrays))
}

/// `data` as an array stored in `precision` holds it (rounded to nearest-even, as
/// [`io::write_npy`] writes and [`io::read_npy`] reads it back), refusing a finite value the
/// precision cannot hold as `write_npy` does.
fn stored_as(
    file: &str,
    shape: &[usize],
    data: &[f64],
    precision: Dtype,
) -> crate::Result<io::Array> {
    let mut out = Vec::with_capacity(data.len());
    for (i, &v) in data.iter().enumerate() {
        let x = precision.round(v);
        if v.is_finite() && !x.is_finite() {
            return Err(crate::Error::format(
                format!("pyramid/{file}"),
                format!(
                    "element {:?} = {v:e} exceeds the largest finite {precision:?} value; refusing to store it as infinity",
                    io::unravel(i, shape)
                ),
            ));
        }
        out.push(x);
    }
    io::Array::new(shape.to_vec(), out)
}

/// Reconstructs the map (`brume wavelet reconstruct`) from a pyramid folder's path or a dict as
/// `wavelet_decompose` returns: the map's shape, in the pyramid's precision. The pyramid is
/// validated as a folder is (layer set, shapes, offsets against the manifest's transform); a
/// dict is validated in memory, with errors naming its parts as the files of a folder `pyramid`.
#[pyfunction]
pub fn wavelet_reconstruct<'py>(
    py: Python<'py>,
    pyramid: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let reconstruct = |stored: &Stored| match stored {
        Stored::Alternating(p) => p.reconstruct(),
        Stored::RowsFirst(p) => p.reconstruct(),
    };
    let (data, man) = if let Some(dir) = as_path(pyramid) {
        py.detach(|| -> crate::Result<_> {
            let (stored, man) = store::read_pyramid(&dir)?;
            Ok((reconstruct(&stored), man))
        })
        .map_err(to_py)?
    } else {
        let d = pyramid.cast::<PyDict>().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(
                "pyramid: expected the path of a pyramid folder or a dict from wavelet_decompose",
            )
        })?;
        let (value, mut arrays) = dict_parts(d)?;
        py.detach(|| -> crate::Result<_> {
            let (stored, man) = store::pyramid_from_parts(value, Path::new("pyramid"), |file| {
                arrays.remove(file).ok_or_else(|| {
                    crate::Error::param(
                        "pyramid",
                        format!(
                            "an array `{}` (under `layers`, or `packed`) for the manifest's file `{file}`",
                            file.trim_end_matches(".npy")
                        ),
                        "a dict without it",
                    )
                })
            })?;
            Ok((reconstruct(&stored), man))
        })
        .map_err(to_py)?
    };
    if man.precision == Dtype::F32 {
        out_f32(
            py,
            &man.input_shape,
            data.iter().map(|&v| v as f32).collect(),
        )
    } else {
        out_f64(py, &man.input_shape, data)
    }
}

/// A Julia-set fogmap (`brume fogmap julia`): float64 (H, W), density 1 at stable points. The
/// defaults are the CLI's (c = −0.8+0.156i, window [−0.7, 0, −0.35, 0.35], 64 × 64, 64
/// iterations, bailout 256, γ = 0.5). With `frames` and `c_to`: a list of `frames` maps, c moving
/// linearly to `c_to`.
#[pyfunction]
#[pyo3(signature = (*, c = None, window = None, size = None, iterations = None, bailout = None,
    gamma = None, frames = None, c_to = None))]
#[allow(clippy::too_many_arguments)]
pub fn fogmap_julia<'py>(
    py: Python<'py>,
    c: Option<(f64, f64)>,
    window: Option<[f64; 4]>,
    size: Option<(usize, usize)>,
    iterations: Option<u32>,
    bailout: Option<f64>,
    gamma: Option<f64>,
    frames: Option<usize>,
    c_to: Option<(f64, f64)>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut p = JuliaParams::default();
    if let Some(c) = c {
        p.c = c;
    }
    if let Some(w) = window {
        p.window = w;
    }
    if let Some((w, h)) = size {
        p.size = [w, h];
    }
    if let Some(n) = iterations {
        p.iterations = n;
    }
    if let Some(r) = bailout {
        p.bailout = r;
    }
    if let Some(g) = gamma {
        p.gamma = g;
    }
    p.validate().map_err(to_py)?;
    let [w, h] = p.size;
    match (frames, c_to) {
        (None, None) => {
            let m = py.detach(|| fogmap::julia(&p)).map_err(to_py)?;
            out_f64(py, &[h, w], m)
        }
        (Some(k), Some(ct)) => {
            let maps = py
                .detach(|| fogmap::julia_animation(&p, ct, k))
                .map_err(to_py)?;
            let out = PyList::empty(py);
            for m in maps {
                out.append(out_f64(py, &[h, w], m)?)?;
            }
            Ok(out.into_any())
        }
        _ => Err(brume_err(
            "an animation needs both frames (K) and c_to (re, im)",
        )),
    }
}
