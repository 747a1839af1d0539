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
//! The trait and the recipe live in [`renderer`], the image loop in [`pixels`]; around them:
//! [`Setup`] (the volumes every renderer reads, [`setup`]), the shared sample
//! loop ([`march`]), empty-space skipping ([`empty_space`]), RBF culling ([`cull`](mod@cull))
//! and the exact renderer's per-ray index ([`rbf_index`]), the GPU
//! emulation of the stated render ([`emulate`]) and traces ([`trace`]). Texture sampling lives
//! in [`crate::smoke::texture_sampler`]; the image, its pixel loop and its writers in [`crate::image`].
//!
//! Phong (12.3.5.2): Ph = J ⊙ (k_d·max(n·l, 0) + k_s·max(r·v, 0)^shininess) with n the
//! geometric normal facing the viewer; the material's ambient term is added once, attenuated by
//! the camera transmittance.

pub mod absorbed;
pub mod corrected;
pub mod cull;
pub mod empty_space;
pub mod emulate;
pub mod exact;
pub mod march;
pub mod pixels;
pub mod rbf_index;
pub mod renderer;
pub mod setup;
pub mod stated;
pub mod trace;

pub use crate::image::Image;
pub use corrected::CorrectedRenderer;
pub use cull::cull;
pub use empty_space::BRICK;
pub use emulate::{
    render_emulated, render_emulated_with, GpuEmulation, RayPerturbation, VolumeStores,
};
pub use exact::ExactRenderer;
pub use pixels::render;
pub use renderer::{RenderMethod, Renderer};
pub use setup::Setup;
pub use stated::StatedRenderer;
pub use trace::{NoTrace, Step, TextTrace, Trace};

pub use crate::smoke::mesh::segment_blocked;
pub use crate::smoke::texture_sampler::{sample, sample_in};

use crate::error::{Error, Result};
use crate::smoke::scene::Scene;
use crate::smoke::Layout;

impl RenderMethod {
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

/// Renders the scene by `method` with `n`×`n` stratified samples per pixel (n = 1: pixel
/// centres). Pixels in parallel, each computed independently: bit-identical whatever the
/// thread count. See also [`render`], with the renderer already built.
///
/// # Errors
/// The scene cannot be prepared, or a light lies outside the box.
pub fn render_scene(scene: &Scene, layout: Layout, method: RenderMethod, n: u32) -> Result<Image> {
    let r = method.build(scene, layout)?;
    let img = render(r.as_ref(), n, None);
    img.check_finite()?;
    Ok(img)
}

/// The march of one pixel's centre ray by `method`, step by step, as text: a header line, the
/// renderer's [`Step`]s, what a render would skip as empty space, and the radiance.
///
/// # Errors
/// The scene cannot be prepared ([`Setup::new`]), or the pixel lies outside the image.
pub fn trace_pixel(
    scene: &Scene,
    layout: Layout,
    method: RenderMethod,
    x: u32,
    y: u32,
) -> Result<String> {
    let r = method.build(scene, layout)?;
    let cam = &r.setup().camera;
    if x >= cam.width || y >= cam.height {
        return Err(Error::param(
            "pixel",
            format!("X in 0..{}, Y in 0..{}", cam.width, cam.height),
            format!("{x},{y}"),
        ));
    }
    let (o, d) = cam.pixel_ray(x, y);
    let mut log = TextTrace::default();
    log.line(format_args!(
        "pixel {x},{y} ray origin {o} direction {d} method {method:?} step {} sampler {:?}",
        scene.step, scene.sampler
    ));
    let rad = r.trace(o, d, &mut log);
    match r.would_skip(o, d) {
        Some((ta, tb)) if ta <= tb => log.line(format_args!(
            "empty space: a render skips the samples outside t ∈ [{ta:.6}, {tb:.6}] (ρ = 0 there), and inside it those whose cell has a zero neighbourhood"
        )),
        Some(_) => log.line("empty space: a render skips every sample of this ray (ρ = 0)"),
        None => {}
    }
    log.line(format_args!(
        "radiance R {:.9e} G {:.9e} B {:.9e}",
        rad[0], rad[1], rad[2]
    ));
    Ok(log.text)
}
