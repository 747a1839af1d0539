//! Fog (thesis ch. 8, 9, 11): `FogScene`, `fog_rays`, `fog_optical_depth`, `fog_render`.
//!
//! Each function mirrors a `brume fog` command and its defaults: the integrator by name
//! (`exact` by default) and its options as keyword arguments, as `fog::IntegratorOptions`.

use super::convert::{as_path, f64_array, image_to_py, out_f64};
use super::errors::{brume_err, to_py};
use crate::fog::{self, IntegratorOptions, Ray, Scene};
use numpy::{PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

/// A fog scene loaded from its TOML (`fog::Scene::load`): the fogmap decomposed into the
/// model, the camera, the sun.
#[pyclass(name = "FogScene", module = "brume", frozen)]
pub struct FogScene {
    pub scene: Arc<Scene>,
    path: PathBuf,
}

#[pymethods]
impl FogScene {
    /// Loads the fog scene TOML at `path`; raises BrumeError naming the file and key.
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let p = path.clone();
        let scene = py.detach(move || Scene::load(&p)).map_err(to_py)?;
        Ok(FogScene {
            scene: Arc::new(scene),
            path,
        })
    }

    /// The TOML file the scene was loaded from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// The camera's image width in pixels (None for a scene without a `[camera]`).
    #[getter]
    fn width(&self) -> Option<u32> {
        self.scene.camera.as_ref().map(|c| c.width)
    }

    /// The camera's image height in pixels (None for a scene without a `[camera]`).
    #[getter]
    fn height(&self) -> Option<u32> {
        self.scene.camera.as_ref().map(|c| c.height)
    }

    fn __repr__(&self) -> String {
        format!("FogScene({:?})", self.path.display().to_string())
    }
}

/// The scene in `x`: a `FogScene`, or the path of a fog scene TOML (loaded now).
pub fn scene_arg(py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<Arc<Scene>> {
    if let Ok(s) = x.cast::<FogScene>() {
        return Ok(s.get().scene.clone());
    }
    let p = as_path(x).ok_or_else(|| {
        PyTypeError::new_err("scene: expected a brume.FogScene or the path of a fog scene TOML")
    })?;
    Ok(Arc::new(py.detach(move || Scene::load(&p)).map_err(to_py)?))
}

/// The K×7 rays array (origin xyz, direction xyz, t_max) as rays.
fn rays_arg(x: &Bound<'_, PyAny>) -> PyResult<Vec<Ray>> {
    let a = f64_array(x, "rays")?;
    let ro = a.readonly();
    let data = ro.as_slice().map_err(|e| brume_err(format!("rays: {e}")))?;
    Ray::from_rows(ro.shape(), data).map_err(to_py)
}

/// The integrator's keyword arguments as the library's options, converted here once for every
/// function taking them (`fog_optical_depth`, `fog_render`).
#[allow(clippy::too_many_arguments)]
fn options(
    step: Option<f64>,
    vertical: Option<String>,
    d_ref: Option<f64>,
    mu: Option<f64>,
    slab: Option<f64>,
    stop_transmittance: Option<f64>,
    patch_n: Option<usize>,
    patch_table: Option<PathBuf>,
    d_eps: Option<f64>,
) -> IntegratorOptions {
    IntegratorOptions {
        step,
        vertical,
        d_ref,
        mu,
        slab,
        stop_transmittance,
        patch_n,
        patch_table,
        d_eps,
    }
}

/// The camera's rays of `scene` as a K×7 float64 array (`brume fog rays`): one row per pixel,
/// row-major from the top-left, origin xyz, unit direction xyz, t_max.
#[pyfunction]
pub fn fog_rays<'py>(py: Python<'py>, scene: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let s = scene_arg(py, scene)?;
    let rays = py.detach(|| fog::camera_rays(&s)).map_err(to_py)?;
    let rows = Ray::to_rows(&rays);
    out_f64(py, &[rays.len(), 7], rows)
}

/// Optical depth along each of the K rays (a K×7 array) by the named integrator
/// (`brume fog optical-depth`): a float64 array of K values.
///
/// Raises BrumeError for an unknown integrator, a missing `step` for `fixed-step`, invalid rays.
#[pyfunction]
#[pyo3(signature = (scene, rays, integrator = "exact", *, step = None, vertical = None,
    d_ref = None, mu = None, slab = None, stop_transmittance = None, patch_n = None,
    patch_table = None, d_eps = None, shard = None))]
#[allow(clippy::too_many_arguments)]
pub fn fog_optical_depth<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    rays: &Bound<'py, PyAny>,
    integrator: &str,
    step: Option<f64>,
    vertical: Option<String>,
    d_ref: Option<f64>,
    mu: Option<f64>,
    slab: Option<f64>,
    stop_transmittance: Option<f64>,
    patch_n: Option<usize>,
    patch_table: Option<PathBuf>,
    d_eps: Option<f64>,
    shard: Option<(usize, usize)>,
) -> PyResult<Bound<'py, PyAny>> {
    let s = scene_arg(py, scene)?;
    let rays = rays_arg(rays)?;
    let opts = options(
        step,
        vertical,
        d_ref,
        mu,
        slab,
        stop_transmittance,
        patch_n,
        patch_table,
        d_eps,
    );
    let part = shard.map(super::shard::shard_arg).transpose()?;
    let range = part.map_or(0..rays.len(), |p| p.range(rays.len()));
    let tau = py
        .detach(|| {
            let integ = opts.integrator(integrator)?;
            let start = range.start;
            fog::optical_depth(&s, &rays[range], &integ)
                .map_err(|e| crate::shard::in_whole(e, 0, start))
        })
        .map_err(to_py)?;
    if let Some(p) = part {
        let keys = super::shard::scene_keys(scene)?;
        let keys = super::shard::array_key(keys, "rays", &Ray::to_rows(&rays))
            .with("option.integrator", integrator)
            .with_debug("option.options", &opts);
        let d =
            super::shard::depth_part(py, "fog optical-depth", p, "rays", rays.len(), tau, keys)?;
        return Ok(d.into_any());
    }
    out_f64(py, &[tau.len()], tau)
}

/// Renders `scene` (`brume fog render`): from the camera, or along the given K×7 `rays`, or with
/// the sun's single scattering (`sun` = a sun form, `sun_nodes` its quadrature nodes). Returns
/// the image dict (`radiance` (H, W, 3) and the named channels, float64).
#[pyfunction]
#[pyo3(signature = (scene, rays = None, integrator = "exact", *, sun = None, sun_nodes = 8,
    step = None, vertical = None, d_ref = None, mu = None, slab = None,
    stop_transmittance = None, patch_n = None, patch_table = None, d_eps = None, shard = None))]
#[allow(clippy::too_many_arguments)]
pub fn fog_render<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    rays: Option<&Bound<'py, PyAny>>,
    integrator: &str,
    sun: Option<String>,
    sun_nodes: usize,
    step: Option<f64>,
    vertical: Option<String>,
    d_ref: Option<f64>,
    mu: Option<f64>,
    slab: Option<f64>,
    stop_transmittance: Option<f64>,
    patch_n: Option<usize>,
    patch_table: Option<PathBuf>,
    d_eps: Option<f64>,
    shard: Option<(usize, usize)>,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let s = scene_arg(py, scene)?;
    let rays = rays.map(rays_arg).transpose()?;
    let part = shard.map(super::shard::shard_arg).transpose()?;
    let opts = options(
        step,
        vertical,
        d_ref,
        mu,
        slab,
        stop_transmittance,
        patch_n,
        patch_table,
        d_eps,
    );
    if rays.is_some() && sun.is_some() {
        return Err(brume_err(
            "sun renders the camera view: pass either rays or sun, not both",
        ));
    }
    let total = match (&rays, s.camera.as_ref()) {
        (Some(r), _) => r.len(),
        (None, Some(c)) => c.height as usize,
        (None, None) => 0,
    };
    // a shard's rows of the camera image, or its range of the rays
    let range = part.map(|p| p.range(total));
    let img = py
        .detach(|| -> crate::Result<crate::image::Image> {
            let integ = opts.integrator(integrator)?;
            match (&rays, &sun) {
                (_, Some(form)) => {
                    let form = fog::sun::SunForm::parse(form)?;
                    let culling = opts.layered()?.culling;
                    let r = fog::sun::SunRenderer::new(&s, form, sun_nodes)?.with_culling(culling);
                    fog::render::render_sun_rows(&s, &r, range.clone(), None)
                }
                (Some(r), None) => match &range {
                    Some(k) if !r.is_empty() => {
                        let built = integ.build(&s)?;
                        let img = fog::render::render_rays(&s, &r[k.clone()], built.as_ref());
                        img.check_finite()
                            .map_err(|e| crate::shard::in_whole(e, 1, k.start))?;
                        Ok(img)
                    }
                    _ => fog::render_given_rays(&s, r, &integ),
                },
                (None, None) => {
                    fog::render_scene_rows(&s, &integ, range.clone(), None).map_err(|e| {
                        crate::shard::in_whole(e, 0, range.as_ref().map_or(0, |r| r.start))
                    })
                }
            }
        })
        .map_err(to_py)?;
    if let Some(p) = part {
        let mut keys = super::shard::scene_keys(scene)?
            .with("option.integrator", integrator)
            .with_debug("option.options", &opts)
            .with_debug("option.sun", &sun)
            .with("option.sun_nodes", sun_nodes);
        if let Some(r) = &rays {
            keys = super::shard::array_key(keys, "rays", &Ray::to_rows(r));
        }
        return super::shard::image_part(py, "fog render", p, total, rays.is_none(), img, keys);
    }
    image_to_py(py, img)
}
