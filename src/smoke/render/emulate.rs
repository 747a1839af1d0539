//! GPU emulation of the stated render, for error budgets: what a GPU port of Algorithm 13
//! stores (EV and OPV in f32/f16), how it sweeps the occlusion (emulated f32, ± FMA) and how it
//! marches ([`StatedRenderer::stated_radiance_in`] in emulated f32, ± FMA, ± fast math).

use super::stated::StatedRenderer;
use super::{pixels, render, Image, Setup};
use crate::error::Result;
use crate::real::Real;
use crate::smoke::scene::{InjectMode, Sampler, Scene};
use crate::smoke::{occlusion_volume_in, Layout, Propagation};

/// The arithmetic of the occlusion sweep in [`render_emulated`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SweepArith {
    F64,
    /// Emulated f32, no fused multiply-add ([`crate::real::Gpu32`]).
    F32,
    /// Emulated f32 with fused multiply-add.
    F32Fma,
}

/// The arithmetic of the stated march in [`render_emulated`] ([`StatedRenderer::stated_radiance_in`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarchArith {
    F64,
    /// Emulated f32, IEEE `exp`/division, no fused multiply-add (`Gpu32<false, false>`).
    F32,
    /// Emulated f32 with fused multiply-add (`Gpu32<true, false>`).
    F32Fma,
    /// Emulated f32 with the vendor-bound fast `exp`/`rcp`/division (`Gpu32<false, true>`).
    F32Approx,
    /// Both (`Gpu32<true, true>`).
    F32FmaApprox,
}

/// What a GPU port of the stated renderer (Algorithm 13) does differently from the f64
/// oracle, for error budgets: the EV and OPV stored in `storage` (round to nearest
/// even), the occlusion sweep run in `sweep` arithmetic, with `filter8` a trilinear scene
/// sampled with 8-bit fixed-point filter weights ([`Sampler::Trilinear8`]; no effect on a
/// nearest scene), and the march in `march` arithmetic ([`StatedRenderer::stated_radiance_in`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuEmulation {
    pub storage: crate::io::Dtype,
    pub sweep: SweepArith,
    pub filter8: bool,
    pub march: MarchArith,
}

impl GpuEmulation {
    /// The oracle itself: f64 storage and arithmetic, exact filter weights.
    pub const ORACLE: GpuEmulation = GpuEmulation {
        storage: crate::io::Dtype::F64,
        sweep: SweepArith::F64,
        filter8: false,
        march: MarchArith::F64,
    };
}

/// The stated render (pixel centres) of `scene` under `em`, the EV point-sampled at cell
/// centres whatever the scene's injection mode (as a GPU pipeline injects). With
/// [`GpuEmulation::ORACLE`] it is [`super::render_scene`]`(.., Stated, 1)` of that point-mode scene, bit
/// for bit (the OPVs are [`occlusion_volume_in`]'s, which equal the oracle's at f64,
/// and the f64 march is the oracle's).
///
/// # Errors
/// The scene cannot be prepared, or a light lies outside the box.
pub fn render_emulated(scene: &Scene, em: GpuEmulation) -> Result<Image> {
    use crate::real::Gpu32;
    let mut sc = scene.clone();
    sc.inject_mode = InjectMode::Point;
    if em.filter8 && sc.sampler == Sampler::Trilinear {
        sc.sampler = Sampler::Trilinear8;
    }
    let mut prep = StatedRenderer::new(Setup::new(&sc, Layout::Xyz)?)?;
    if em.storage != crate::io::Dtype::F64 || em.sweep != SweepArith::F64 {
        let ev = &mut prep.setup.ev;
        for grid in [&mut ev.medium, &mut ev.geometry, &mut ev.density] {
            for v in grid.data.iter_mut() {
                *v = em.storage.round(*v);
            }
        }
        for i in 0..sc.lights.len() {
            let m = Propagation::Stated;
            prep.opv[i] = match em.sweep {
                SweepArith::F64 => occlusion_volume_in::<f64>(&sc, i, m, em.storage)?,
                SweepArith::F32 => {
                    occlusion_volume_in::<Gpu32<false, false>>(&sc, i, m, em.storage)?
                }
                SweepArith::F32Fma => {
                    occlusion_volume_in::<Gpu32<true, false>>(&sc, i, m, em.storage)?
                }
            };
        }
    }
    // the march in R
    fn marched<R: Real>(prep: &StatedRenderer) -> Image {
        pixels(&prep.setup.camera, 1, &|| {}, |o, d| {
            prep.stated_radiance_in::<R>(o, d)
        })
    }
    Ok(match em.march {
        MarchArith::F64 => render(&prep, 1, &|| {}),
        MarchArith::F32 => marched::<Gpu32<false, false>>(&prep),
        MarchArith::F32Fma => marched::<Gpu32<true, false>>(&prep),
        MarchArith::F32Approx => marched::<Gpu32<false, true>>(&prep),
        MarchArith::F32FmaApprox => marched::<Gpu32<true, true>>(&prep),
    })
}
