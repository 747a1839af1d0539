//! Smoke (thesis ch. 12): `SmokeScene`, `optical_depths`, `occlusion_volume`, `render`.
//!
//! Each function mirrors a `brume smoke` command and its defaults (layout `xyz`, render method
//! `stated`, one sample per pixel, propagation `opv`).

use super::convert::{as_path, f64_array, image_to_py, out_f64};
use super::errors::{brume_err, to_py};
use crate::smoke::{self, Layout, Propagation, Scene};
use glam::DVec3;
use numpy::{PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

/// A smoke scene loaded from its TOML (`smoke::Scene::load`): volume, RBFs, meshes, lights,
/// camera.
#[pyclass(name = "SmokeScene", module = "brume", frozen)]
pub struct SmokeScene {
    pub scene: Arc<Scene>,
    path: PathBuf,
}

#[pymethods]
impl SmokeScene {
    /// Loads the smoke scene TOML at `path`; raises BrumeError naming the file and key.
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let p = path.clone();
        let scene = py.detach(move || Scene::load(&p)).map_err(to_py)?;
        Ok(SmokeScene {
            scene: Arc::new(scene),
            path,
        })
    }

    /// The TOML file the scene was loaded from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// The number of lights.
    #[getter]
    fn lights(&self) -> usize {
        self.scene.lights.len()
    }

    fn __repr__(&self) -> String {
        format!("SmokeScene({:?})", self.path.display().to_string())
    }
}

/// The scene in `x`: a `SmokeScene`, or the path of a smoke scene TOML (loaded now).
pub fn scene_arg(py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<Arc<Scene>> {
    if let Ok(s) = x.cast::<SmokeScene>() {
        return Ok(s.get().scene.clone());
    }
    let p = as_path(x).ok_or_else(|| {
        PyTypeError::new_err("scene: expected a brume.SmokeScene or the path of a smoke scene TOML")
    })?;
    Ok(Arc::new(py.detach(move || Scene::load(&p)).map_err(to_py)?))
}

/// Optical depth τ from light `light` to each of the K world points (a K×3 array) by `method`
/// (`opv`, `opv-literal`, `corrected`, `dda`, `exact`), as `brume smoke optical-depth`: a float64
/// array of K values.
#[pyfunction]
#[pyo3(signature = (scene, points, light, method, *, layout = "xyz", shard = None))]
pub fn optical_depths<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
    light: usize,
    method: &str,
    layout: &str,
    shard: Option<(usize, usize)>,
) -> PyResult<Bound<'py, PyAny>> {
    let part = shard.map(super::shard::shard_arg).transpose()?;
    let s = scene_arg(py, scene)?;
    let a = f64_array(points, "points")?;
    let ro = a.readonly();
    let shape = ro.shape().to_vec();
    if shape.len() != 2 || shape[1] != 3 {
        return Err(brume_err(format!(
            "points: expected a K×3 array of world points, got shape {shape:?}"
        )));
    }
    let data = ro
        .as_slice()
        .map_err(|e| brume_err(format!("points: {e}")))?;
    let taus = py
        .detach(|| -> crate::Result<Vec<f64>> {
            crate::io::check_finite("points", &shape, data)?;
            let layout = Layout::parse(layout)?;
            let pts: Vec<DVec3> = data
                .chunks(3)
                .map(|c| DVec3::new(c[0], c[1], c[2]))
                .collect();
            let m = smoke::OpticalDepthMethod::parse(method)?;
            let range = part.map_or(0..pts.len(), |p| p.range(pts.len()));
            let start = range.start;
            smoke::optical_depths(&s, layout, &pts[range], light, m)
                .map_err(|e| crate::shard::in_whole(e, 0, start))
        })
        .map_err(to_py)?;
    if let Some(p) = part {
        let keys = super::shard::scene_keys(scene)?;
        let keys = super::shard::array_key(keys, "points", data)
            .with("option.light", light)
            .with("option.method", method)
            .with("option.layout", layout);
        let total = data.len() / 3;
        let d =
            super::shard::depth_part(py, "smoke optical-depth", p, "points", total, taus, keys)?;
        return Ok(d.into_any());
    }
    out_f64(py, &[taus.len()], taus)
}

/// The occlusion (optical-depth) volume of light `light` by the propagation `method` (`opv`,
/// `opv-literal`, `corrected`), as `brume smoke propagate` writes `occlusion_{light}.npy`: a
/// float64 array of the OPV's resolution in `layout` (`xyz`: [nx, ny, nz]; `zyx`: [nz, ny, nx]).
#[pyfunction]
#[pyo3(signature = (scene, light = 0, method = "opv", *, pingpong = false, layout = "xyz"))]
pub fn occlusion_volume<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    light: usize,
    method: &str,
    pingpong: bool,
    layout: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let s = scene_arg(py, scene)?;
    let (shape, data) = py
        .detach(|| -> crate::Result<([usize; 3], Vec<f64>)> {
            let layout = Layout::parse(layout)?;
            let method = Propagation::parse(method)?;
            // the other lights do not enter a light's volume: propagate this one alone
            let mut one = (*s).clone();
            one.lights = vec![*s.light(light)?];
            let ev = smoke::extinction_volume(&one, layout)?;
            let vols = smoke::Propagator::new(method)
                .schedule(smoke::Schedule::pingpong(pingpong))
                .volumes(&smoke::SceneLights::new(&one, &ev)?, None)?;
            let v = &vols[0];
            Ok((layout.shape(v.dims), layout.to_file(v.dims, &v.data)))
        })
        .map_err(to_py)?;
    out_f64(py, &shape, data)
}

/// Renders the smoke scene from its camera (`brume smoke render`) by `method` (`stated`,
/// `corrected`, `exact`) with `spp` samples per pixel (a square number): the image dict
/// (`radiance` (H, W, 3) float64 and the named channels).
#[pyfunction]
#[pyo3(signature = (scene, method = "stated", *, spp = 1, layout = "xyz", shard = None))]
pub fn render<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    method: &str,
    spp: u32,
    layout: &str,
    shard: Option<(usize, usize)>,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let part = shard.map(super::shard::shard_arg).transpose()?;
    let s = scene_arg(py, scene)?;
    let n = (spp as f64).sqrt().round() as u32;
    if spp == 0 || n * n != spp || n > 64 {
        return Err(brume_err(format!(
            "parameter `spp`: expected a square number of samples per pixel (1, 4, 9, …, 4096), got {spp}"
        )));
    }
    let img = py
        .detach(|| -> crate::Result<(crate::image::Image, usize)> {
            let layout = Layout::parse(layout)?;
            let method = smoke::render::RenderMethod::parse(method)?;
            let renderer = method.build(&s, layout)?;
            let h = renderer.setup().camera.height as usize;
            let rows = part.map(|p| p.range(h));
            Ok((
                smoke::render::pixels::render_rows(renderer.as_ref(), n, rows, None),
                h,
            ))
        })
        .map_err(to_py)?;
    let (img, height) = img;
    if let Some(p) = part {
        img.check_finite()
            .map_err(|e| crate::shard::in_whole(e, 0, p.range(height).start))
            .map_err(to_py)?;
        let keys = super::shard::scene_keys(scene)?
            .with("option.method", method)
            .with("option.spp", spp)
            .with("option.layout", layout);
        return super::shard::image_part(py, "smoke render", p, height, true, img, keys);
    }
    image_to_py(py, img)
}
