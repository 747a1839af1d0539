//! Rendering (12.3.5): the medium by ray marching, surfaces by Phong through the occlusion
//! volume, and the exact single-scattering reference of eq. 12.6 — built like the fog's
//! integrators: one [`Renderer`] trait, one type per renderer, [`RenderMethod`] as the recipe
//! and [`RenderMethod::build`] as the planner.
//!
//! | renderer | file | what |
//! | --- | --- | --- |
//! | [`StatedRenderer`] ([`RenderMethod::Stated`]) | [`stated`] | Algorithm 13 as printed, in any [`crate::real::Real`] |
//! | [`CorrectedRenderer`] ([`RenderMethod::Corrected`]) | [`corrected`] | the dimensionally consistent variant |
//! | [`ExactRenderer`] ([`RenderMethod::Exact`]) | [`exact`] | eq. 12.6 to a tolerance (RBFs in closed form, or the sampled volume) |
//!
//! and around them: [`Setup`] (the volumes every renderer reads, [`setup`]), the shared sample
//! loop ([`march`]), empty-space skipping ([`empty_space`]), RBF culling ([`cull`]), the GPU
//! emulation of the stated render ([`emulate`]) and traces ([`trace`]). Texture sampling lives
//! in [`crate::smoke::sampler`]; the image, its pixel loop and its writers in [`crate::image`].
//!
//! Phong (12.3.5.2): Ph = J ⊙ (k_d·max(n·l, 0) + k_s·max(r·v, 0)^shininess) with n the
//! geometric normal facing the viewer; the material's ambient term is added once, attenuated by
//! the camera transmittance.

pub mod corrected;
pub mod cull;
pub mod empty_space;
pub mod emulate;
pub mod exact;
pub mod march;
pub mod setup;
pub mod stated;
pub mod trace;

pub use crate::image::Image;
pub use corrected::CorrectedRenderer;
pub use cull::cull;
pub use empty_space::BRICK;
pub use emulate::{render_emulated, GpuEmulation};
pub use exact::ExactRenderer;
pub use setup::Setup;
pub use stated::StatedRenderer;
pub use trace::{trace_pixel, NoTrace, Step, TextTrace, Trace};

pub use crate::smoke::mesh::segment_blocked;
pub use crate::smoke::sampler::{sample, sample_in};

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::grid::Grid3;
use crate::image::{pixel_loop, Preview, Progress};
use crate::smoke::scene::Scene;
use crate::smoke::Layout;
use glam::DVec3;

/// Which renderer: the recipe [`RenderMethod::build`] turns into a [`Renderer`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenderMethod {
    /// Algorithm 13 as printed ([`StatedRenderer`]).
    Stated,
    /// The consistent variant ([`CorrectedRenderer`]).
    Corrected,
    /// Eq. 12.6 to a tolerance ([`ExactRenderer`]).
    Exact,
}

impl RenderMethod {
    /// Parses `stated`, `corrected` or `exact`.
    ///
    /// # Errors
    /// A parameter error naming the accepted values for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "stated" => Ok(RenderMethod::Stated),
            "corrected" => Ok(RenderMethod::Corrected),
            "exact" => Ok(RenderMethod::Exact),
            _ => Err(Error::param("method", "stated, corrected or exact", s)),
        }
    }

    /// Prepares `scene` ([`Setup::new`]) and builds this method's renderer over it
    /// ([`RenderMethod::build_from`]).
    ///
    /// # Errors
    /// The scene cannot be prepared, or a light lies outside the box (Stated, Corrected).
    pub fn build<'a>(self, scene: &'a Scene, layout: Layout) -> Result<Box<dyn Renderer + 'a>> {
        self.build_from(Setup::new(scene, layout)?)
    }

    /// Builds this method's renderer over a prepared `setup`: the stated renderer propagates
    /// the flag-aware OPVs, the corrected one the corrected OPVs, the exact one none.
    ///
    /// # Errors
    /// A light lies outside the box (Stated, Corrected).
    pub fn build_from(self, setup: Setup<'_>) -> Result<Box<dyn Renderer + '_>> {
        Ok(match self {
            RenderMethod::Stated => Box::new(StatedRenderer::new(setup)?),
            RenderMethod::Corrected => Box::new(CorrectedRenderer::new(setup)?),
            RenderMethod::Exact => Box::new(ExactRenderer::new(setup)),
        })
    }
}

impl std::str::FromStr for RenderMethod {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        RenderMethod::parse(s)
    }
}

/// A smoke renderer: the radiance along one view ray from the volumes of its [`Setup`].
pub trait Renderer: Sync {
    /// Which method this is.
    fn method(&self) -> RenderMethod;
    /// The volumes, camera and skipping counters it renders with.
    fn setup(&self) -> &Setup<'_>;
    /// The occlusion volumes it reads, one per light (empty for the exact renderer).
    fn occlusion(&self) -> &[Grid3<f64>] {
        &[]
    }
    /// Radiance along the ray o + t·d (|d| = 1).
    fn radiance(&self, o: DVec3, d: DVec3) -> [f64; 3];
    /// [`Renderer::radiance`] reporting each step to `trace` (the same bits; while the trace is
    /// active nothing is skipped as empty, so every step is listed).
    fn trace(&self, o: DVec3, d: DVec3, trace: &mut dyn Trace) -> [f64; 3];
    /// The ray interval outside which a render skips every sample as empty (`None`: the ray
    /// skips nothing; an empty interval: it skips every sample). For traces.
    fn would_skip(&self, _o: DVec3, _d: DVec3) -> Option<(f64, f64)> {
        None
    }
}

/// Renders the scene by `method` with `n`×`n` stratified samples per pixel (n = 1: pixel
/// centres). Pixels in parallel, each computed independently: bit-identical whatever the
/// thread count. See also [`render`], with the renderer already built.
///
/// # Errors
/// The scene cannot be prepared, or a light lies outside the box.
pub fn render_scene(scene: &Scene, layout: Layout, method: RenderMethod, n: u32) -> Result<Image> {
    let r = method.build(scene, layout)?;
    Ok(render(r.as_ref(), n, None))
}

/// Renders `renderer`'s camera view with `n`×`n` stratified samples per pixel (tone-mapped
/// preview), calling `progress` once per finished image row ([`Progress`]). The image does not
/// depend on it.
pub fn render(renderer: &dyn Renderer, n: u32, progress: Progress<'_>) -> Image {
    pixels(&renderer.setup().camera, n, progress, |o, d| {
        renderer.radiance(o, d)
    })
}

/// The smoke pixel: `radiance(o, d)` for each camera ray, `n`×`n` stratified samples averaged
/// per pixel, through [`pixel_loop`] (rows in parallel, `progress` after each).
pub(crate) fn pixels(
    cam: &Camera,
    n: u32,
    progress: Progress<'_>,
    radiance: impl Fn(DVec3, DVec3) -> [f64; 3] + Sync,
) -> Image {
    let (w, h) = (cam.width as usize, cam.height as usize);
    let offs = Camera::stratified_offsets(n);
    let pixel = |x: u32, y: u32| -> [f64; 3] {
        let mut acc = [0.0; 3];
        for &(ox, oy) in &offs {
            let d = cam.direction(x, y, ox, oy);
            let r = radiance(cam.position, d);
            for c in 0..3 {
                acc[c] += r[c];
            }
        }
        let k = offs.len() as f64;
        [acc[0] / k, acc[1] / k, acc[2] / k]
    };
    let rgb = pixel_loop(w, h, progress, |x, y| {
        DVec3::from_array(pixel(x as u32, y as u32))
    });
    Image::new(w, h, rgb, Preview::ToneMapped)
}
