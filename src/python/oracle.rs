//! The oracle: `compare` (the report of `brume diff --json`), `budget` (the map of `brume
//! budget`), `read_field` (the files both read).

use super::convert::{as_path, f64_array, json_to_py, out_f64};
use super::errors::{brume_err, to_py};
use crate::io::provenance::Provenance;
use crate::io::{read_field as read_field_file, Field};
use crate::oracle::budget::{self as lib, measure};
use crate::oracle::{diff_report, Criteria, InputNames, Tolerance};
use numpy::{PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// `x` as a field: a path (read as `brume diff` reads it: EXR, PNG, .npy), an array (one
/// channel), or a dict of equally shaped arrays (one channel per key, in the dict's order, as
/// an image's channels).
fn field_arg(
    py: Python<'_>,
    x: &Bound<'_, PyAny>,
    what: &str,
    channels: &Option<Vec<String>>,
) -> PyResult<(Field, Option<PathBuf>)> {
    if let Some(p) = as_path(x) {
        let f = py
            .detach(|| -> crate::Result<Field> {
                let f = read_field_file(&p)?;
                match channels {
                    Some(c) => f.select(c, &p),
                    None => Ok(f),
                }
            })
            .map_err(to_py)?;
        return Ok((f, Some(p)));
    }
    let one = |a: &Bound<'_, PyAny>, name: &str| -> PyResult<(Vec<usize>, Vec<f64>)> {
        let a = f64_array(a, name)?;
        let ro = a.readonly();
        let data = ro
            .as_slice()
            .map_err(|e| brume_err(format!("{name}: {e}")))?;
        Ok((ro.shape().to_vec(), data.to_vec()))
    };
    let f = if let Ok(d) = x.cast::<PyDict>() {
        let mut shape: Option<Vec<usize>> = None;
        let mut chans = Vec::new();
        for (k, v) in d.iter() {
            let name: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("{what}: channel names must be str")))?;
            let (s, data) = one(&v, &format!("{what}[{name:?}]"))?;
            if let Some(s0) = &shape {
                if *s0 != s {
                    return Err(brume_err(format!(
                        "{what}: channel `{name}` has shape {s:?}, the first channel {s0:?}"
                    )));
                }
            }
            shape = Some(s);
            chans.push((name, data));
        }
        let shape = shape.ok_or_else(|| brume_err(format!("{what}: an empty dict")))?;
        let f = Field {
            shape,
            channels: chans,
        };
        match channels {
            Some(c) => f.select(c, std::path::Path::new(what)).map_err(to_py)?,
            None => f,
        }
    } else {
        let (shape, data) = one(x, what)?;
        Field {
            shape,
            channels: vec![(String::new(), data)],
        }
    };
    Ok((f, None))
}

/// Compares the output `a` against the reference `b` as `brume diff A B --json` does and returns
/// the same report (a dict: `schema_version`, `provenance`, `a`, `b`, `shape`, `tolerance`, the
/// metrics, `within_tolerance`, `verdict`, `passed`, `criteria`, `max_abs_channel`,
/// `channels`, ...). `a`, `b` and `budget` are paths (read as the CLI reads them; the report
/// names them), arrays, or dicts of channel arrays (the report then names them `a`, `b` and
/// `budget`). An element is over tolerance when |a − b| > abs + rel·|b| (+ the budget's value)
/// and, with `ulps`, its f32 ULP distance exceeds `ulps`. The pass criteria (`fail_percent`,
/// `fail_count`, `hard_fail`) and the warning tier (`warn_abs`, `warn_rel`, `warn_percent`,
/// `hard_warn`) are those of `brume diff`'s options of the same names.
///
/// Raises BrumeError when the inputs cannot be compared (shapes, channels, budget shape), a
/// criterion is negative or not finite, or the budget holds a NaN or negative value.
#[pyfunction]
#[pyo3(signature = (a, b, *, abs = 0.0, rel = 0.0, budget = None, ulps = None, peak = None,
    channels = None, fail_percent = None, fail_count = None, hard_fail = None, warn_abs = None,
    warn_rel = None, warn_percent = None, hard_warn = None))]
#[allow(clippy::too_many_arguments)]
pub fn compare<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
    abs: f64,
    rel: f64,
    budget: Option<&Bound<'py, PyAny>>,
    ulps: Option<u64>,
    peak: Option<f64>,
    channels: Option<Vec<String>>,
    fail_percent: Option<f64>,
    fail_count: Option<usize>,
    hard_fail: Option<f64>,
    warn_abs: Option<f64>,
    warn_rel: Option<f64>,
    warn_percent: Option<f64>,
    hard_warn: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let criteria = Criteria {
        tolerance: Tolerance {
            abs,
            rel,
            ulps,
            peak,
        },
        fail_percent,
        fail_count,
        hard_fail,
        warn_abs,
        warn_rel,
        warn_percent,
        hard_warn,
    };
    criteria.validate().map_err(to_py)?;
    let (fa, pa) = field_arg(py, a, "a", &channels)?;
    let (fb, pb) = field_arg(py, b, "b", &channels)?;
    let (fbud, pbud) = match budget {
        None => (None, None),
        Some(x) => {
            let (f, p) = field_arg(py, x, "budget", &None)?;
            (Some(f), p)
        }
    };
    let name = |p: &Option<PathBuf>, d: &str| {
        p.as_ref()
            .map_or(d.to_string(), |p| p.display().to_string())
    };
    let names = InputNames {
        a: name(&pa, "a"),
        b: name(&pb, "b"),
        budget: fbud.as_ref().map(|_| name(&pbud, "budget")),
    };
    let inputs: Vec<&PathBuf> = [&pa, &pb, &pbud].into_iter().flatten().collect();
    let report = py
        .detach(|| {
            diff_report(
                &fa,
                &fb,
                fbud.as_ref(),
                &criteria,
                names,
                Provenance::new(&inputs),
            )
        })
        .map_err(|e| brume_err(format!("cannot compare: {e}")))?;
    json_to_py(py, &report)
}

/// Reads an image (EXR, PNG) or array (.npy) file as `brume diff` does: an array (a single
/// channel) or a dict of channel name → array, in file order.
#[pyfunction]
pub fn read_field<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let f = py.detach(|| read_field_file(&path)).map_err(to_py)?;
    if f.channels.len() == 1 && f.channels[0].0.is_empty() {
        let (_, data) = f.channels.into_iter().next().expect("one channel");
        return out_f64(py, &f.shape, data);
    }
    let d = PyDict::new(py);
    for (name, data) in f.channels {
        d.set_item(name, out_f64(py, &f.shape, data)?)?;
    }
    Ok(d.into_any())
}

/// The error budget of `scene`'s as-stated method (`brume budget`): fog scenes the `thesis`
/// integrator over the camera's rays; smoke scenes `quantity="opv"` (light `light`'s occlusion
/// volume) or `"render"` (the stated render's radiance). Returns a dict: `map` (the per-element
/// tolerance, float64, the shape of the outputs, as `budget.npy`), and `kind`, `quantity`,
/// `shape`, `arithmetic`, `budget` (safety, rel_floor, runs) and `map_max` as `budget.json`
/// has them (`scene`: the path when a path was given, else None).
#[pyfunction]
#[pyo3(signature = (scene, *, safety = 2.0, light = 0, quantity = "opv"))]
pub fn budget<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    safety: f64,
    light: usize,
    quantity: &str,
) -> PyResult<Bound<'py, PyDict>> {
    use super::fog::FogScene;
    use super::smoke::SmokeScene;
    lib::check_safety(safety).map_err(to_py)?;
    if quantity != "opv" && quantity != "render" {
        return Err(brume_err(format!(
            "parameter `quantity`: expected opv or render, got {quantity}"
        )));
    }
    let path = as_path(scene);
    let is_fog = if scene.cast::<FogScene>().is_ok() {
        true
    } else if scene.cast::<SmokeScene>().is_ok() {
        false
    } else if let Some(p) = &path {
        let v: toml::Table = crate::io::read_toml(p).map_err(to_py)?;
        match (v.contains_key("fog"), v.contains_key("volume")) {
            (true, false) => true,
            (false, true) => false,
            _ => {
                return Err(brume_err(format!(
                    "{}: expected a fog scene (a [fog] table) or a smoke scene (a [volume] table), not both or neither",
                    p.display()
                )))
            }
        }
    } else {
        return Err(PyTypeError::new_err(
            "scene: expected a brume.FogScene, a brume.SmokeScene or the path of a scene TOML",
        ));
    };
    let (kind, shape, reference, runs, q, arithmetic) = if is_fog {
        let s = super::fog::scene_arg(py, scene)?;
        let (shape, reference, runs) = py
            .detach(|| -> crate::Result<_> {
                let rays = crate::fog::camera_rays(&s)?;
                let (reference, runs) = lib::thesis_fog_runs(&s, &rays, &mut || ())?;
                Ok((vec![rays.len()], reference, runs))
            })
            .map_err(to_py)?;
        let (q, a) = (lib::THESIS_FOG_QUANTITY, lib::THESIS_FOG_ARITHMETIC);
        ("fog", shape, reference, runs, q, a)
    } else {
        let s = super::smoke::scene_arg(py, scene)?;
        let render = quantity == "render";
        let (shape, reference, runs) = py
            .detach(|| {
                if render {
                    lib::render_runs(&s, &mut || ())
                } else {
                    lib::opv_runs(&s, light, &mut || ())
                }
            })
            .map_err(to_py)?;
        let (q, a) = if render {
            (lib::RENDER_QUANTITY, lib::RENDER_ARITHMETIC)
        } else {
            (lib::OPV_QUANTITY, lib::OPV_ARITHMETIC)
        };
        ("smoke", shape, reference, runs, q, a)
    };
    let b = py
        .detach(|| measure(&reference, &shape, &runs, safety))
        .map_err(to_py)?;
    let map_max = b
        .map
        .iter()
        .cloned()
        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
    let out = PyDict::new(py);
    out.set_item("scene", path.map(|p| p.display().to_string()))?;
    out.set_item("kind", kind)?;
    out.set_item("quantity", q)?;
    out.set_item("shape", shape.clone())?;
    out.set_item("arithmetic", arithmetic)?;
    out.set_item("budget", json_to_py(py, &b)?)?;
    out.set_item("map_max", map_max)?;
    out.set_item("map", out_f64(py, &shape, b.map)?)?;
    Ok(out)
}
