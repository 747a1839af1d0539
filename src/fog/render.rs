//! Per-pixel colour (eq. 8.6) and parallel rendering.
//!
//! `L(O) = T·L(P) + β·L_fog·(1 − T)` with `T = e^{−τ}` the transmittance and τ the optical depth
//! from the camera to the surface point P (the thesis writes τ for the transmittance, eq. 8.2;
//! brume's τ is always the optical depth). `1 − T` is computed as `−expm1(−τ)`.
//!
//! Rendering is parallel over image rows (rayon); every pixel is computed independently from its
//! own ray, so images are bit-identical whatever the number of threads.

use super::integrate::{Ray, RayIntegrator};
use super::scene::Scene;
use glam::DVec3;
use rayon::prelude::*;

/// A rendered image: linear radiance, optical depth and transmittance per pixel, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    /// Linear RGB radiance L(O), row-major.
    pub radiance: Vec<DVec3>,
    /// Optical depth τ = ∫ρ ds along each pixel's ray.
    pub optical_depth: Vec<f64>,
    /// Transmittance T = e^{−τ}.
    pub transmittance: Vec<f64>,
}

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
/// surface or the G-buffer depth).
pub fn render(scene: &Scene, integrator: &dyn RayIntegrator) -> Image {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let rows: Vec<Vec<(DVec3, f64, f64)>> = (0..h)
        .into_par_iter()
        .map(|y| {
            (0..w)
                .map(|x| {
                    let (ray, surf) = scene.pixel(x as u32, y as u32);
                    let tau = integrator.optical_depth(&ray);
                    let (l, t) = shade(scene.beta, scene.fog_color, tau, surf);
                    (l, tau, t)
                })
                .collect()
        })
        .collect();
    collect(w, h, rows.into_iter().flatten())
}

/// Renders the camera view lit by the scene's sun (chapter 11, [`super::sun`]); the surface
/// radiance is shaded by the sun's visibility and transmittance, the fog by single scattering.
pub fn render_sun(scene: &Scene, sun: &super::sun::SunRenderer) -> Image {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let rows: Vec<Vec<(DVec3, f64, f64)>> = (0..h)
        .into_par_iter()
        .map(|y| {
            (0..w)
                .map(|x| {
                    let (ray, surf) = scene.pixel(x as u32, y as u32);
                    sun.shade(&ray, surf)
                })
                .collect()
        })
        .collect();
    collect(w, h, rows.into_iter().flatten())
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
    collect(rays.len(), 1, px.into_iter())
}

fn collect(w: usize, h: usize, it: impl Iterator<Item = (DVec3, f64, f64)>) -> Image {
    let mut img = Image {
        width: w,
        height: h,
        radiance: Vec::with_capacity(w * h),
        optical_depth: Vec::with_capacity(w * h),
        transmittance: Vec::with_capacity(w * h),
    };
    for (l, tau, t) in it {
        img.radiance.push(l);
        img.optical_depth.push(tau);
        img.transmittance.push(t);
    }
    img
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

impl Image {
    /// Writes the image as EXR (channels R, G, B, optical_depth, transmittance; f32) and an 8-bit
    /// sRGB PNG preview of the radiance (clamped to [0, 1]) at `png` if given.
    pub fn write(&self, exr: &std::path::Path, png: Option<&std::path::Path>) -> crate::Result<()> {
        let ch = |f: &dyn Fn(usize) -> f64| -> Vec<f32> {
            (0..self.width * self.height).map(|i| f(i) as f32).collect()
        };
        let r = ch(&|i| self.radiance[i].x);
        let g = ch(&|i| self.radiance[i].y);
        let b = ch(&|i| self.radiance[i].z);
        let tau = ch(&|i| self.optical_depth[i]);
        let t = ch(&|i| self.transmittance[i]);
        crate::io::write_exr(
            exr,
            self.width,
            self.height,
            &[
                ("R", &r),
                ("G", &g),
                ("B", &b),
                ("optical_depth", &tau),
                ("transmittance", &t),
            ],
        )?;
        if let Some(p) = png {
            let srgb = |v: f64| -> u8 {
                let v = v.clamp(0.0, 1.0);
                let s = if v <= 0.0031308 {
                    12.92 * v
                } else {
                    1.055 * libm::pow(v, 1.0 / 2.4) - 0.055
                };
                (s * 255.0).round() as u8
            };
            let mut bytes = Vec::with_capacity(self.width * self.height * 3);
            for l in &self.radiance {
                bytes.extend_from_slice(&[srgb(l.x), srgb(l.y), srgb(l.z)]);
            }
            crate::io::write_png_rgb8(p, self.width, self.height, bytes)?;
        }
        Ok(())
    }
}
