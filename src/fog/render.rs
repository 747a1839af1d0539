//! Per-pixel colour (eq. 8.6) and parallel rendering.
//!
//! `L(O) = T·L(P) + β·L_fog·(1 − T)` with `T = e^{−τ}` the transmittance and τ the optical depth
//! from the camera to the surface point P (the thesis writes τ for the transmittance, eq. 8.2;
//! brume's τ is always the optical depth). `1 − T` is computed as `−expm1(−τ)`.
//!
//! Rendering is parallel over image rows (rayon); every pixel is computed independently from its
//! own ray, so images are bit-identical whatever the number of threads.

use super::ray::Ray;
use super::ray_integrator::RayIntegrator;
use super::scene::Scene;
use crate::image::{pixel_loop_rows, Image, Preview, Progress};
use glam::DVec3;
use rayon::prelude::*;

/// The name of a fog [`Image`]'s optical-depth channel: τ = ∫ρ ds along each pixel's ray.
pub const OPTICAL_DEPTH: &str = "optical_depth";
/// The name of a fog [`Image`]'s transmittance channel: T = e^{−τ}.
pub const TRANSMITTANCE: &str = "transmittance";

/// Eq. 8.6: the pixel radiance from the optical depth and the surface radiance L(P).
#[inline]
pub fn shade(beta: f64, fog_color: DVec3, tau: f64, surface: DVec3) -> (DVec3, f64) {
    let t = libm::exp(-tau);
    let opacity = -libm::expm1(-tau);
    (t * surface + beta * opacity * fog_color, t)
}

/// Optical depths of `rays` by `integrator`, computed in parallel, in input order.
pub fn optical_depths(rays: &[Ray], integrator: &dyn RayIntegrator) -> Vec<f64> {
    rays.par_iter()
        .map(|r| integrator.optical_depth(r))
        .collect()
}

/// Renders the scene's camera view (one ray through each pixel centre, clipped at the first
/// surface or the G-buffer depth); `progress` is called once per finished row
/// ([`Progress`]), the image does not depend on it.
///
/// # Errors
/// Those of [`Scene::camera`].
pub fn render(
    scene: &Scene,
    integrator: &dyn RayIntegrator,
    progress: Progress<'_>,
) -> crate::Result<Image> {
    render_rows(scene, integrator, None, progress)
}

/// [`render`] of the image rows `rows` only (all rows for `None`): an image of the camera's
/// width and `rows.len()` rows whose pixels are those of [`render`], bit for bit (row
/// `rows.start` first). Rows beyond the camera's height are clamped away.
///
/// # Errors
/// Those of [`Scene::camera`].
pub fn render_rows(
    scene: &Scene,
    integrator: &dyn RayIntegrator,
    rows: Option<std::ops::Range<usize>>,
    progress: Progress<'_>,
) -> crate::Result<Image> {
    camera_view(scene, rows, progress, |ray, surf| {
        let tau = integrator.optical_depth(ray);
        let (l, t) = shade(scene.beta, scene.fog_color, tau, surf);
        (l, tau, t)
    })
}

/// Renders the camera view lit by the scene's sun (chapter 11, [`super::sun`]); the surface
/// radiance is shaded by the sun's visibility and transmittance, the fog by single scattering.
/// `progress` as in [`render`].
///
/// # Errors
/// Those of [`Scene::camera`].
pub fn render_sun(
    scene: &Scene,
    sun: &super::sun::SunRenderer,
    progress: Progress<'_>,
) -> crate::Result<Image> {
    render_sun_rows(scene, sun, None, progress)
}

/// [`render_sun`] of the image rows `rows` only (all rows for `None`), as [`render_rows`].
///
/// # Errors
/// Those of [`Scene::camera`].
pub fn render_sun_rows(
    scene: &Scene,
    sun: &super::sun::SunRenderer,
    rows: Option<std::ops::Range<usize>>,
    progress: Progress<'_>,
) -> crate::Result<Image> {
    camera_view(scene, rows, progress, |ray, surf| sun.shade(ray, surf))
}

/// The camera view's pixel loop: `pixel(ray, surface colour)` → (radiance, τ, transmittance)
/// for each pixel's ray of the rows `rows` (all for `None`), through [`pixel_loop_rows`].
fn camera_view(
    scene: &Scene,
    rows: Option<std::ops::Range<usize>>,
    progress: Progress<'_>,
    pixel: impl Fn(&Ray, DVec3) -> (DVec3, f64, f64) + Sync,
) -> crate::Result<Image> {
    let cam = scene.camera()?;
    let (w, h) = (cam.width as usize, cam.height as usize);
    let rows = rows.map_or(0..h, |r| r.start.min(h)..r.end.min(h));
    let n = rows.len();
    let px = pixel_loop_rows(w, rows, progress, |x, y| {
        let (ray, surf) = scene.pixel_of(cam, x as u32, y as u32);
        pixel(&ray, surf)
    });
    Ok(collect(w, n, px))
}

/// Renders given rays as a `K × 1` image: each ray ends at `min(t_max, first analytic surface)`,
/// L(P) is that surface's colour or the background (a G-buffer applies to camera pixels only).
pub fn render_rays(scene: &Scene, rays: &[Ray], integrator: &dyn RayIntegrator) -> Image {
    let px: Vec<(DVec3, f64, f64)> = rays
        .par_iter()
        .map(|r| {
            let (ray, surf) = scene.surface_ray(r.origin, r.dir, r.t_max);
            let tau = integrator.optical_depth(&ray);
            let (l, t) = shade(scene.beta, scene.fog_color, tau, surf);
            (l, tau, t)
        })
        .collect();
    collect(rays.len(), 1, px)
}

/// The fog image of per-pixel (radiance, τ, transmittance): R, G, B, [`OPTICAL_DEPTH`],
/// [`TRANSMITTANCE`], previewed clamped.
fn collect(w: usize, h: usize, px: Vec<(DVec3, f64, f64)>) -> Image {
    let radiance = px.iter().map(|p| p.0).collect();
    let tau = px.iter().map(|p| p.1).collect();
    let t = px.iter().map(|p| p.2).collect();
    Image::new(w, h, radiance, Preview::Clamp)
        .with_channel(OPTICAL_DEPTH, tau)
        .with_channel(TRANSMITTANCE, t)
}

/// The camera's rays as `brume fog rays` writes them: one per pixel, row-major from the top-left,
/// `t_max` at the first surface (or the G-buffer depth), `inf` if none.
///
/// # Errors
/// Those of [`Scene::camera`].
pub fn camera_rays(scene: &Scene) -> crate::Result<Vec<Ray>> {
    let cam = scene.camera()?;
    let (w, h) = (cam.width, cam.height);
    let mut v = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            v.push(scene.pixel_of(cam, x, y).0);
        }
    }
    Ok(v)
}
