//! Per-pixel colour (eq. 8.6) and parallel rendering.
//!
//! `L(O) = T·L(P) + β·L_fog·(1 − T)` with `T = e^{−τ}` the transmittance and τ the optical depth
//! from the camera to the surface point P (the thesis writes τ for the transmittance, eq. 8.2;
//! brume's τ is always the optical depth). `1 − T` is computed as `−expm1(−τ)`.
//!
//! Rendering is parallel over image rows (rayon); every pixel is computed independently from its
//! own ray, so images are bit-identical whatever the number of threads.

use super::integrators::exact::layer_optical_depth_range;
use super::integrators::FixedStep;
use super::model::{FogModel, Layer};
use super::ray::Ray;
use super::ray_integrator::{RayIntegrator, TraceStep};
use super::scene::Scene;
use crate::image::{pixel_loop, Image, Preview, Progress};
use glam::DVec3;
use rayon::prelude::*;

/// The exact integrators step by step: every polynomial piece (cell, split at fog_y) of each of
/// `layers` in turn, with the piece's exact integral ([`layer_optical_depth_range`])
/// and the running sum. `layers = [model.spline]` traces [`super::Exact`], `model.layers`
/// [`super::ExactLayers`]; the last running sum equals their optical depth up to the order of
/// the additions (a few ε of `∫|ρ|`).
pub fn trace_exact(model: &FogModel, layers: &[Layer], ray: &Ray) -> Vec<TraceStep> {
    let mut out = Vec::new();
    let mut run = 0.0;
    for layer in layers {
        layer_optical_depth_range(
            layer,
            &model.vertical,
            model.origin,
            ray,
            0.0,
            ray.t_max,
            |cell, a, b, v| {
                run += v;
                out.push(TraceStep {
                    what: layer.name.clone(),
                    level: layer.level,
                    cell: [cell[0] as i64, cell[1] as i64],
                    t_enter: a,
                    t_exit: b,
                    coefficient: None,
                    density: None,
                    integral: v,
                    running_sum: run,
                });
            },
        );
    }
    out
}

/// [`super::FixedStep`] step by step: its clipped range `[a, b]` (fog box ∩ slab) cut into
/// `n = clamp(⌈(b − a)/step⌉, 1, max_steps)` equal sub-steps, ρ at each midpoint, the
/// contribution ρ·Δ and the running sum `(Σρ)·Δ` — the last one is FixedStep's optical depth bit
/// for bit (the same sum, multiplied by Δ at each step). A range of infinite length (γ = 1,
/// vertical ray) is one step with the column's constant density times ∞.
pub fn trace_fixed_step(f: &FixedStep, ray: &Ray) -> Vec<TraceStep> {
    let Some((a, b)) = super::clip::fog_interval(f.model, ray, f.slab) else {
        return Vec::new();
    };
    let step = |k: i64, ta: f64, tb: f64, rho: f64, v: f64, run: f64| TraceStep {
        what: "sample".into(),
        level: 0,
        cell: [k, 0],
        t_enter: ta,
        t_exit: tb,
        coefficient: None,
        density: Some(rho),
        integral: v,
        running_sum: run,
    };
    if !(b - a).is_finite() {
        let rho = f.model.density_xz(ray.origin.x, ray.origin.z);
        let v = if rho == 0.0 { 0.0 } else { rho * f64::INFINITY };
        return vec![step(0, a, b, rho, v, v)];
    }
    let n = (((b - a) / f.step).ceil() as usize).clamp(1, f.max_steps);
    let dt = (b - a) / n as f64;
    let mut out = Vec::with_capacity(n);
    let mut sum = 0.0;
    for k in 0..n {
        let t = a + (k as f64 + 0.5) * dt;
        let rho = f.model.density(ray.at(t));
        sum += rho;
        out.push(step(
            k as i64,
            a + k as f64 * dt,
            a + (k + 1) as f64 * dt,
            rho,
            rho * dt,
            sum * dt,
        ));
    }
    out
}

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
pub fn render(scene: &Scene, integrator: &dyn RayIntegrator, progress: Progress<'_>) -> Image {
    camera_view(scene, progress, |ray, surf| {
        let tau = integrator.optical_depth(ray);
        let (l, t) = shade(scene.beta, scene.fog_color, tau, surf);
        (l, tau, t)
    })
}

/// Renders the camera view lit by the scene's sun (chapter 11, [`super::sun`]); the surface
/// radiance is shaded by the sun's visibility and transmittance, the fog by single scattering.
/// `progress` as in [`render`].
pub fn render_sun(scene: &Scene, sun: &super::sun::SunRenderer, progress: Progress<'_>) -> Image {
    camera_view(scene, progress, |ray, surf| sun.shade(ray, surf))
}

/// The camera view's pixel loop: `pixel(ray, surface colour)` → (radiance, τ, transmittance)
/// for each pixel's ray, through [`pixel_loop`].
fn camera_view(
    scene: &Scene,
    progress: Progress<'_>,
    pixel: impl Fn(&Ray, DVec3) -> (DVec3, f64, f64) + Sync,
) -> Image {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let px = pixel_loop(w, h, progress, |x, y| {
        let (ray, surf) = scene.pixel(x as u32, y as u32);
        pixel(&ray, surf)
    });
    collect(w, h, px)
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
pub fn camera_rays(scene: &Scene) -> Vec<Ray> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut v = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            v.push(scene.pixel(x, y).0);
        }
    }
    v
}
