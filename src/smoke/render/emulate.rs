//! GPU emulation of the stated render, for error budgets: what a GPU port of Algorithm 13
//! stores (EV and OPV in f32/f16), how it propagates the occlusion (emulated f32, ± FMA) and how it
//! marches ([`StatedRenderer::stated_radiance_in`] in emulated f32, ± FMA, ± fast math).

use super::pixels::pixels;
use super::setup::Setup;
use super::stated::StatedRenderer;
use crate::error::Result;
use crate::image::Image;
use crate::real::{Arith, ArithFn, Real};
use crate::smoke::scene::{InjectMode, Sampler, Scene};
use crate::smoke::{occlusion_volume, EvDevice, Layout, Propagation, Propagator, Storage};
use glam::DVec3;

/// What a GPU port of the stated renderer (Algorithm 13) does differently from the f64
/// oracle, for error budgets: the EV and OPV stored in `storage` (round to nearest
/// even), the occlusion propagation run in `propagation` arithmetic, with `filter8` a trilinear scene
/// sampled with 8-bit fixed-point filter weights ([`Sampler::Trilinear8`]; no effect on a
/// nearest scene), the march in `march` arithmetic ([`StatedRenderer::stated_radiance_in`])
/// along camera rays perturbed by `ray` (a port generating its rays in f32).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuEmulation {
    pub storage: crate::io::Dtype,
    /// The arithmetic of the occlusion propagation ([`crate::smoke::occlusion_volume`]).
    pub propagation: Arith,
    pub filter8: bool,
    /// The arithmetic of the stated march ([`StatedRenderer::stated_radiance_in`]).
    pub march: Arith,
    /// How each pixel-centre ray's direction is perturbed before the march.
    pub ray: RayPerturbation,
}

impl GpuEmulation {
    /// The oracle itself: f64 storage and arithmetic, exact filter weights, brume's rays.
    pub const ORACLE: GpuEmulation = GpuEmulation {
        storage: crate::io::Dtype::F64,
        propagation: Arith::F64,
        filter8: false,
        march: Arith::F64,
        ray: RayPerturbation::NONE,
    };
}

/// A perturbation of a camera ray's unit direction d, to first order the error of a port that
/// computes its ray directions in f32 (its own formula, its own rounding): d is tilted by
/// `across[0]` radians along e₁ and `across[1]` along e₂ — e₁ the camera's right axis made
/// orthogonal to d, e₂ = d × e₁ — then renormalised and scaled to the length 1 + `stretch`
/// (the samples o + (k·Δ)·d of the march move along the ray by k·Δ·stretch).
///
/// Valid for |across|, |stretch| ≪ 1 (the budget uses a few f32 ulps); [`RayPerturbation::NONE`]
/// returns d unchanged, bit for bit.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RayPerturbation {
    pub across: [f64; 2],
    pub stretch: f64,
}

impl RayPerturbation {
    /// No perturbation.
    pub const NONE: RayPerturbation = RayPerturbation {
        across: [0.0, 0.0],
        stretch: 0.0,
    };

    /// `d` (unit) perturbed, `right` the camera's right axis (unit, not parallel to `d`).
    pub fn apply(&self, d: DVec3, right: DVec3) -> DVec3 {
        if *self == RayPerturbation::NONE {
            return d;
        }
        let e1 = (right - right.dot(d) * d).normalize();
        let e2 = d.cross(e1);
        (d + self.across[0] * e1 + self.across[1] * e2).normalize() * (1.0 + self.stretch)
    }
}

/// How a GPU port's EV and OPV stores behave beyond their format ([`GpuEmulation::storage`]):
/// how a store rounds, and whether the occlusion propagation stores (and re-reads) its volume at
/// every write — Algorithm 11's ping-pong passes — or only once, when finished. The default is
/// round to nearest, stored once. With `per_pass` and a non-f64 propagation the EV's medium is also
/// point-sampled in the propagation's arithmetic ([`crate::smoke::occlusion::medium_in`]): the whole
/// device pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct VolumeStores {
    pub rounding: crate::real::Rounding,
    pub per_pass: bool,
    /// The injection's `exp` bias ([`crate::smoke::EvDevice::exp_bias`]).
    pub exp_bias: i8,
}

/// The stated render (pixel centres) of `scene` under `em`, the EV point-sampled at cell
/// centres whatever the scene's injection mode (as a GPU pipeline injects). With
/// [`GpuEmulation::ORACLE`] it is [`super::render_scene`]`(.., Stated, 1)` of that point-mode scene, bit
/// for bit (the OPVs are [`crate::smoke::occlusion_volume`]'s, which equal the oracle's at f64,
/// and the f64 march is the oracle's).
///
/// # Errors
/// The scene cannot be prepared, or a light lies outside the box.
pub fn render_emulated(scene: &Scene, em: GpuEmulation) -> Result<Image> {
    render_emulated_with(scene, em, VolumeStores::default())
}

/// [`render_emulated`] with the EV and OPV stores of `stores`: the EV's grids stored through
/// `em.storage` with `stores.rounding`, and each OPV by
/// [`crate::smoke::occlusion_volume`] (per pass or once). With the default
/// `stores` it is [`render_emulated`], bit for bit.
///
/// # Errors
/// As [`render_emulated`].
pub fn render_emulated_with(
    scene: &Scene,
    em: GpuEmulation,
    stores: VolumeStores,
) -> Result<Image> {
    let store = crate::real::Store {
        dtype: em.storage,
        rounding: stores.rounding,
    };
    let mut sc = scene.clone();
    sc.inject_mode = InjectMode::Point;
    if em.filter8 && sc.sampler == Sampler::Trilinear {
        sc.sampler = Sampler::Trilinear8;
    }
    let mut prep = StatedRenderer::new(Setup::new(&sc, Layout::Xyz)?)?;
    if em.storage != crate::io::Dtype::F64 || em.propagation != Arith::F64 {
        let ev = &mut prep.setup.ev;
        if stores.per_pass && em.propagation != Arith::F64 {
            // a device pipeline injects the EV in its own arithmetic too
            em.propagation.dispatch(Inject {
                scene: &sc,
                ev,
                bias: stores.exp_bias,
            });
        }
        for grid in [&mut ev.medium, &mut ev.geometry, &mut ev.density] {
            for v in grid.data.iter_mut() {
                *v = store.round(*v);
            }
        }
        let propagator = Propagator::new(Propagation::Stated)
            .arith(em.propagation)
            .storage(if stores.per_pass {
                Storage::PerWrite(store)
            } else {
                Storage::Once(store)
            });
        let device = EvDevice {
            store,
            inject_in_arith: stores.per_pass && em.propagation != Arith::F64,
            exp_bias: stores.exp_bias,
        };
        for i in 0..sc.lights.len() {
            prep.opv[i] = occlusion_volume(&sc, i, propagator, device)?;
        }
    }
    Ok(em.march.dispatch(March(&prep, em.ray)))
}

/// The EV's medium point-sampled in the arithmetic [`Arith::dispatch`] picks.
struct Inject<'a, 'b> {
    scene: &'a Scene,
    ev: &'b mut crate::smoke::extinction::ExtinctionVolume,
    bias: i8,
}

impl ArithFn for Inject<'_, '_> {
    type Output = ();
    fn call<R: Real>(self) {
        crate::smoke::occlusion::inject_ev_in::<R>(self.scene, self.ev, self.bias)
    }
}

/// The stated march of every pixel centre in the arithmetic [`Arith::dispatch`] picks, along
/// the rays perturbed as given (unperturbed at f64: the bits of [`super::render`], the same
/// `stated_in::<f64>`).
struct March<'a, 'b>(&'a StatedRenderer<'b>, RayPerturbation);

impl ArithFn for March<'_, '_> {
    type Output = Image;
    fn call<R: Real>(self) -> Image {
        let (prep, ray) = (self.0, self.1);
        let right = prep.setup.camera.right;
        pixels(&prep.setup.camera, 1, None, |o, d| {
            prep.stated_radiance_in::<R>(o, ray.apply(d, right))
        })
    }
}
