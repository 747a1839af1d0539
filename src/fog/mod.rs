//! Fog oracle (thesis chapters 8, 9 and 11): the model ρ = ρ^XZ·ρ^Y, scenes, the ray
//! integrators (exact references and the thesis' methods as stated) and the per-pixel colour.
//!
//! Library API, in one screen:
//! - [`Scene::load`] reads and validates a scene file ([`scene`] documents the TOML contract);
//! - [`Integrator`] names an integrator and its options, [`Integrator::build`] binds it to a
//!   scene into a [`RayIntegrator`];
//! - [`optical_depth`] integrates given rays (K values, world units), [`render()`] renders the
//!   camera view and [`render_rays`] given rays, returning an [`Image`]
//!   (radiance, optical depth, transmittance).
//!
//! Each integrator states its error model in its doc comment; the exact one ([`Exact`], over
//! the spline or the stored layers) is accurate to `1e-12·∫|ρ|ds` near the fog and
//! `64·ε·(D/h + cells crossed)·∫|ρ|ds` at distance D from the fog's origin.

pub mod basis;
pub mod clip;
pub mod integrators;
pub mod kernel;
pub mod layers;
pub mod model;
pub mod occupancy;
pub mod options;
pub mod piece;
pub mod ray;
pub mod ray_integrator;
pub mod render;
pub mod scene;
pub mod sun;

pub use integrators::{
    Culling, Exact, FixedStep, Integrator, IntegratorKind, Layered, LayeredOptions, NonRegular,
    PatchEval, PatchSource, Sparse, DEFAULT_PATCH_N, INTEGRATOR_NAMES,
};
pub use model::{FogModel, Layer, LayerExtension, Vertical, VerticalAlong, VerticalForm};
pub use options::IntegratorOptions;
pub use ray::Ray;
pub use ray_integrator::{RayIntegrator, TraceStep, TraceTerm};
pub use render::{camera_rays, render, render_rays, shade};
pub use scene::Scene;

use crate::error::{Error, Result};
use crate::image::Image;

/// Optical depths `∫_0^{t_max} ρ ds` of `rays` (world units) by the chosen integrator, in input
/// order, computed in parallel (bit-identical for any thread count). The exact integrators
/// integrate the whole segment: no slab, distance or threshold culling applies to them.
///
/// # Errors
/// If the integrator cannot be built for the scene ([`Integrator::build`]).
pub fn optical_depth(scene: &Scene, rays: &[Ray], integrator: &Integrator) -> Result<Vec<f64>> {
    let i = integrator.build(scene)?;
    let tau = render::optical_depths(rays, i.as_ref());
    check_optical_depths(rays, &tau)?;
    Ok(tau)
}

/// Checks optical depths computed along `rays`: NaN is never valid, and `+∞` only along a ray of
/// infinite `t_max` (where the integral can diverge); along a finite ray of a finite fog the
/// true value is finite, so `∞` means it overflowed the double range.
///
/// # Errors
/// [`Error::NonFinite`] naming the ray's index.
pub fn check_optical_depths(rays: &[Ray], tau: &[f64]) -> Result<()> {
    for (i, (r, &t)) in rays.iter().zip(tau).enumerate() {
        if t.is_nan() || t == f64::NEG_INFINITY || (t == f64::INFINITY && r.t_max.is_finite()) {
            return Err(Error::NonFinite {
                what: "optical depth of ray (NaN, or beyond the double range along a finite ray)"
                    .into(),
                index: vec![i],
                value: t,
            });
        }
    }
    Ok(())
}

/// Renders the scene's camera view with the chosen integrator (see [`render::render`]);
/// `progress` is called once per finished image row.
///
/// # Errors
/// If the integrator cannot be built for the scene ([`Integrator::build`]); if the scene has no
/// camera ([`Scene::camera`]).
pub fn render_scene(
    scene: &Scene,
    integrator: &Integrator,
    progress: crate::image::Progress<'_>,
) -> Result<Image> {
    render_scene_rows(scene, integrator, None, progress)
}

/// [`render_scene`] of the image rows `rows` only (all rows for `None`): the same pixels, bit
/// for bit ([`render::render_rows`]).
///
/// # Errors
/// As [`render_scene`].
pub fn render_scene_rows(
    scene: &Scene,
    integrator: &Integrator,
    rows: Option<std::ops::Range<usize>>,
    progress: crate::image::Progress<'_>,
) -> Result<Image> {
    let i = integrator.build(scene)?;
    let img = render::render_rows(scene, i.as_ref(), rows, progress)?;
    img.check_finite()?;
    Ok(img)
}

/// Renders given rays as a K×1 image with the chosen integrator (see [`render::render_rays`]).
///
/// # Errors
/// [`crate::Error::Parameter`] for an empty `rays` (an image has at least one pixel); if the
/// integrator cannot be built for the scene ([`Integrator::build`]).
pub fn render_given_rays(scene: &Scene, rays: &[Ray], integrator: &Integrator) -> Result<Image> {
    if rays.is_empty() {
        return Err(crate::Error::param(
            "rays",
            "at least one ray (the image is K×1)",
            "0 rays",
        ));
    }
    let i = integrator.build(scene)?;
    let img = render::render_rays(scene, rays, i.as_ref());
    img.check_finite()?;
    Ok(img)
}
