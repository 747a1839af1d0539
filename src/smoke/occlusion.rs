//! Occlusion volumes of a scene (12.3.4: one per light, by a [`Propagator`] over
//! [`SceneLights`]), the occlusion volume as a GPU port computes it ([`occlusion_volume`]), and
//! the optical depths of `brume smoke optical-depth` (eq. 12.4) by any [`OpticalDepthMethod`].

use super::extinction::ExtinctionVolume;
use super::extinction::{
    extinction_volume, light_extinction, light_extinction_into, light_independent, medium_volume,
};
use super::optical_depth::{self, OpticalDepthMethod};
use super::propagate::{self, Lights, Propagator};
use super::scene::{InjectMode, Scene};
use super::store::Layout;
use super::{grid_medium, mesh};
use crate::error::{Error, Result};
use crate::grid::Grid3;

/// A scene's lights over its extinction volume, for [`Propagator::volumes`] and
/// [`Propagator::volumes_each`] (12.3.4: one occlusion volume per light at
/// `occlusion_resolution`): each light's extinction ([`light_extinction`]) read at the OPV's
/// cells ([`propagate::extinction_at`]). When the EV holds no geometry
/// ([`light_independent`]) every light sees the same extinction: it is resampled, and its
/// [`propagate::OccupiedCells`] table built, once for all lights; otherwise each worker builds
/// a light's extinction in buffers it reuses from light to light (its moved geometry and
/// extinction at the EV's resolution, that extinction at the OPV's cells), every buffer fully
/// overwritten for each light.
pub struct SceneLights<'a> {
    scene: &'a Scene,
    ev: &'a ExtinctionVolume,
    dims: [usize; 3],
    shared: Option<std::borrow::Cow<'a, Grid3<f64>>>,
}

impl<'a> SceneLights<'a> {
    /// The lights of `scene` over `ev`.
    ///
    /// # Errors
    /// A light outside the box, naming it; [`Error::Unsupported`] when the volumes (per light:
    /// the output, the light's extinction at both resolutions and the ping-pong buffers, f64)
    /// would exceed the memory budget ([`crate::io::limits`]), checked before anything is
    /// allocated.
    pub fn new(scene: &'a Scene, ev: &'a ExtinctionVolume) -> Result<Self> {
        let dims = scene.volume.occlusion_resolution;
        let cells = |d: [usize; 3]| (d[0] as u64) * (d[1] as u64) * (d[2] as u64);
        let (opv, ev_cells) = (cells(dims), ev.density.data.len() as u64);
        crate::io::check_allocation(
            &format!(
                "{} occlusion volumes of {dims:?} cells (32 bytes an OPV cell and 8 an extinction cell, per light)",
                scene.lights.len()
            ),
            opv.checked_mul(32)
                .and_then(|b| b.checked_add(ev_cells.checked_mul(8)?))
                .and_then(|b| b.checked_mul(scene.lights.len() as u64)),
        )?;
        let probe = scene.volume.grid([1, 1, 1], 0.0);
        for (i, l) in scene.lights.iter().enumerate() {
            propagate::light_cell(&probe, l.position)
                .map_err(|e| Error::Unsupported(format!("light[{i}]: {e}")))?;
        }
        let shared = light_independent(ev).then(|| {
            if ev.density.dims == dims {
                std::borrow::Cow::Borrowed(&ev.density)
            } else {
                std::borrow::Cow::Owned(propagate::extinction_at(&ev.density, dims))
            }
        });
        Ok(SceneLights {
            scene,
            ev,
            dims,
            shared,
        })
    }
}

impl Lights for SceneLights<'_> {
    type Scratch = LightScratch;

    fn len(&self) -> usize {
        self.scene.lights.len()
    }

    fn position(&self, i: usize) -> glam::DVec3 {
        self.scene.lights[i].position
    }

    fn cells(&self) -> usize {
        self.dims.iter().product()
    }

    fn shared(&self) -> Option<&Grid3<f64>> {
        self.shared.as_deref()
    }

    fn extinction<'s>(&'s self, i: usize, scratch: &'s mut LightScratch) -> &'s Grid3<f64> {
        let s = self.scene.lights[i].position;
        let d = &self.ev.density;
        light_extinction_into(self.ev, s, &mut scratch.moved, &mut scratch.ext.data);
        (scratch.ext.dims, scratch.ext.min, scratch.ext.max) = (d.dims, d.min, d.max);
        if d.dims == self.dims {
            &scratch.ext
        } else {
            propagate::extinction_at_into(&scratch.ext, self.dims, &mut scratch.k.data);
            (scratch.k.dims, scratch.k.min, scratch.k.max) = (self.dims, d.min, d.max);
            &scratch.k
        }
    }
}

/// One worker's buffers for [`SceneLights`], reused from light to light: the light's
/// extinction and its moved geometry at the EV's resolution, and that extinction at the OPV's
/// cells.
pub struct LightScratch {
    moved: Vec<f64>,
    ext: Grid3<f64>,
    k: Grid3<f64>,
}

impl Default for LightScratch {
    fn default() -> Self {
        let empty = || Grid3 {
            dims: [0; 3],
            min: glam::DVec3::ZERO,
            max: glam::DVec3::ZERO,
            data: Vec::new(),
        };
        LightScratch {
            moved: Vec::new(),
            ext: empty(),
            k: empty(),
        }
    }
}

/// The occlusion volume of light `light` as a GPU port computes it (for error budgets): the
/// EV point-sampled at cell centres, its medium injected in `propagator`'s arithmetic when
/// `device.inject_in_arith` ([`medium_in`]), its grids (medium, geometry, density) stored
/// through `device.store` ([`crate::real::Store::round`]: its format and its rounding, e.g. a
/// 16-bit `textureStore` that truncates), the light's extinction ([`light_extinction`]) read
/// at the OPV's cells, then [`Propagator::run`] (its arithmetic, and its storage: the OPV stored
/// once when finished, or at every write of the propagation). With [`Propagator::new`] and
/// [`EvDevice::ORACLE`] it is the as-stated oracle's OPV, bit for bit.
///
/// # Errors
/// A parameter error for a light index out of range; [`extinction_volume`]'s errors;
/// [`Propagator::run`]'s refusal of a light outside the box.
pub fn occlusion_volume(
    scene: &Scene,
    light: usize,
    propagator: Propagator,
    device: EvDevice,
) -> Result<Grid3<f64>> {
    let s = scene.light(light)?.position;
    let mut sc = scene.clone();
    sc.inject_mode = InjectMode::Point;
    let mut ev = extinction_volume(&sc, Layout::Xyz)?;
    if device.inject_in_arith {
        struct Inject<'a, 'b> {
            scene: &'a Scene,
            ev: &'b mut ExtinctionVolume,
            bias: i8,
        }
        impl crate::real::ArithFn for Inject<'_, '_> {
            type Output = ();
            fn call<R: crate::real::Real>(self) {
                inject_ev_in::<R>(self.scene, self.ev, self.bias)
            }
        }
        propagator.arithmetic().dispatch(Inject {
            scene: &sc,
            ev: &mut ev,
            bias: device.exp_bias,
        });
    }
    let store = device.store;
    for grid in [&mut ev.medium, &mut ev.geometry, &mut ev.density] {
        for v in grid.data.iter_mut() {
            *v = store.round(*v);
        }
    }
    let k = propagate::extinction_at(&light_extinction(&ev, s), sc.volume.occlusion_resolution);
    propagator.run(&k, s)
}

/// What a GPU port's extinction volume goes through before the propagation, for
/// [`occlusion_volume`]: the store of its grids (format and rounding), and whether its medium
/// is point-sampled in the propagation's arithmetic ([`medium_in`]) rather than taken from
/// brume's f64 injection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EvDevice {
    /// The store of the EV's medium, geometry and density grids.
    pub store: crate::real::Store,
    /// Whether the medium is injected in the propagation's arithmetic ([`inject_ev_in`]).
    pub inject_in_arith: bool,
    /// With `inject_in_arith`: every exponential of the injection moved by this many times
    /// the vendors' fast-`exp` bound ([`crate::real::expf_ulp_bound`]) in f32 ulps (−1, 0 or 1:
    /// a device whose `exp` errs the same way everywhere; see [`medium_in`]).
    pub exp_bias: i8,
}

impl EvDevice {
    /// f64 storage, the f64 injection: the oracle.
    pub const ORACLE: EvDevice = EvDevice {
        store: crate::real::Store::nearest(crate::io::Dtype::F64),
        inject_in_arith: false,
        exp_bias: 0,
    };

    /// The EV stored through `store`, brume's f64 injection.
    pub const fn stored(store: crate::real::Store) -> EvDevice {
        EvDevice {
            store,
            ..EvDevice::ORACLE
        }
    }
}

/// Replaces `ev`'s medium by [`medium_in::<R>`] (with `exp_bias`) and its density by medium +
/// geometry (in `R`). Scenes whose medium comes from an extinction file keep it.
pub fn inject_ev_in<R: crate::real::Real>(scene: &Scene, ev: &mut ExtinctionVolume, exp_bias: i8) {
    if scene.volume.extinction.is_some() {
        return;
    }
    ev.medium = medium_in::<R>(scene, ev.medium.dims, exp_bias);
    for ((d, &m), &g) in ev
        .density
        .data
        .iter_mut()
        .zip(&ev.medium.data)
        .zip(&ev.geometry.data)
    {
        *d = (R::from_f64(m) + R::from_f64(g)).to_f64();
    }
}

/// How many f32 ulps (of the result) a device's `e = exp(arg)`, `arg = −(a·a)·|x − b|²`, may lie
/// from brume's f32 evaluation of the same term ([`medium_in`]), from the same f32 operands
/// `a` and `dᵢ = xᵢ − bᵢ`: the fast `exp`'s own bound ([`crate::real::expf_ulp_bound`]) plus
/// ⌈10·|arg|⌉ for the argument.
///
/// The argument: evaluated in any order of the three-term sum and of the product, with or
/// without fused multiply-adds, each evaluation is within γ₅ ≈ 5·2⁻²⁴ of the exact
/// −a²·Σdᵢ² relative (a term meets at most its square, two additions, a·a and the product),
/// so two evaluations differ by at most 10·2⁻²⁴·|arg| absolute, which moves e by that much
/// relative, less than 10·|arg| ulps of e (an ulp of e is more than 2⁻²⁴·e). Not covered: a
/// device computing the cell centre x or the difference x − b differently (for example with a
/// fused multiply-add in min + (i + ½)·h), which moves the argument by up to 2a²|d|·ulp(x).
pub fn injection_exp_bias_ulps(arg: f32) -> f64 {
    crate::real::expf_ulp_bound(arg) as f64 + (10.0 * f64::from(arg).abs()).ceil()
}

/// The RBF medium point-sampled at the cell centres of a `dims` grid over the scene's box as a
/// shader computes it (Algorithm 10's result), in arithmetic `R`: the centre
/// `min + (i + ½)·h` (box corner and cell length rounded to `R`), per RBF — in scene order,
/// those whose cut-off box (half-side √(ln(c/tol))/a, the injection's radius, tested in f64)
/// holds the centre — `c·exp(−a²·|x − b|²)` with `R::exp` (a fast `exp` within the vendors'
/// bound for the approximate arithmetics), summed in `R`. Error against brume's f64 injection:
/// a few `R` ulps per term plus the exp's, relative to each term.
///
/// `exp_bias` = ±1 moves every exponential by ± [`injection_exp_bias_ulps`] f32 ulps (0:
/// unchanged): a fast `exp`'s error is a pseudo-random offset per argument in
/// [`crate::real::Gpu32`], which a sum of many terms averages out, while a device's `exp` may
/// err the same way over a whole range of arguments, and a device may evaluate the argument
/// in another order. Rounding is monotone, so when every term of the device lies between the
/// two biased terms, so does its f32 sum in scene order, and (the propagation being monotone in
/// the extinction) the propagated τ up to the propagation's own rounding.
pub fn medium_in<R: crate::real::Real>(
    scene: &Scene,
    dims: [usize; 3],
    exp_bias: i8,
) -> Grid3<f64> {
    let g = scene.volume.grid(dims, 0.0);
    let tol = scene.inject_tolerance;
    let r = R::from_f64;
    let min = [0, 1, 2].map(|a| r(g.min[a]));
    let h = [0, 1, 2].map(|a| (r(g.max[a]) - min[a]) / r(dims[a] as f64));
    let rbfs: Vec<_> = scene
        .rbfs
        .iter()
        .filter_map(|p| p.cutoff_radius(tol).map(|rad| (p, rad)))
        .collect();
    let [_, ny, nz] = dims;
    let mut out = g.clone();
    for (f, v) in out.data.iter_mut().enumerate() {
        let c = [f / (ny * nz), (f / nz) % ny, f % nz];
        let x = [0, 1, 2].map(|a| r(c[a] as f64 + 0.5).mad(h[a], min[a]));
        let mut m = R::zero();
        for (p, rad) in &rbfs {
            let d = [0, 1, 2].map(|a| x[a] - r(p.center[a]));
            if !(0..3).all(|a| d[a].to_f64().abs() <= *rad) {
                continue;
            }
            let a = r(p.inverse_width);
            let d2 = d[2].mad(d[2], d[1].mad(d[1], d[0] * d[0]));
            let arg = -(a * a) * d2;
            let mut e = arg.exp();
            if exp_bias != 0 {
                let ev = e.to_f64();
                if ev > 0.0 && ev.is_finite() {
                    let ulp = 2f64.powi(libm::ilogb(ev) - 23);
                    let bound = injection_exp_bias_ulps(arg.to_f64() as f32);
                    e = r(ev + f64::from(exp_bias) * bound * ulp);
                }
            }
            m = r(p.density).mad(e, m);
        }
        *v = m.to_f64();
    }
    out
}

/// Optical depths from each of `points` to light `light` by `method` (the contract of
/// `brume smoke optical-depth`; [`OpticalDepthMethod`] names in brackets):
/// - `opv` / `opv-literal` / `corrected` ([`OpticalDepthMethod::Propagated`]): the propagation (flag-aware as stated, literal as
///   stated, corrected) over the EV point-sampled at cell centres, read at the OPV cell
///   containing each point (a point outside the box is refused, naming its index);
/// - `dda` ([`OpticalDepthMethod::Dda`]): that same piecewise-constant EV (at `extinction_resolution`, geometry included)
///   integrated exactly along the segment by the 3D DDA;
/// - `exact` ([`OpticalDepthMethod::Exact`]): the continuous RBF medium in closed form ([`optical_depth::exact_rbf`]); when the
///   scene's medium comes from an extinction file, that volume as the scene's sampler
///   reconstructs it, integrated exactly ([`grid_medium::SampledMedium::optical_depth`]); a
///   segment crossing a mesh triangle is fully blocked (+∞).
///
/// # Errors
/// An unknown light index, a scene that cannot be prepared, a light outside the box, or (for
/// the propagated methods) a point outside the box.
pub fn optical_depths(
    scene: &Scene,
    layout: Layout,
    points: &[glam::DVec3],
    light: usize,
    method: OpticalDepthMethod,
) -> Result<Vec<f64>> {
    use rayon::prelude::*;
    let s = scene.light(light)?.position;
    let mut sc = scene.clone();
    sc.inject_mode = InjectMode::Point;
    match method {
        OpticalDepthMethod::Propagated(m) => {
            let ev = extinction_volume(&sc, layout)?;
            let k =
                propagate::extinction_at(&light_extinction(&ev, s), sc.volume.occlusion_resolution);
            let opv = Propagator::new(m).run(&k, s)?;
            points
                .iter()
                .enumerate()
                .map(|(i, &p)| {
                    propagate::read_cell(&opv, p).ok_or_else(|| {
                        Error::param(
                            format!("points[{i}]"),
                            "a point inside the volume's box (the OPV is read at the cell containing it)",
                            p,
                        )
                    })
                })
                .collect()
        }
        OpticalDepthMethod::Dda => {
            let ev = extinction_volume(&sc, layout)?;
            Ok(points
                .par_iter()
                .map(|&p| optical_depth::dda(&ev.density, p, s))
                .collect())
        }
        OpticalDepthMethod::Exact => {
            let meshes = mesh::load_scene_meshes(scene)?;
            let grid = crate::grid::TriGrid::new(&meshes);
            if scene.volume.extinction.is_some() {
                let (medium, _) = medium_volume(scene, layout)?;
                let med = grid_medium::SampledMedium::new(&medium, scene.sampler);
                return Ok(points
                    .par_iter()
                    .map(|&p| {
                        if grid.blocked(p, s) {
                            f64::INFINITY
                        } else {
                            med.optical_depth(p, s)
                        }
                    })
                    .collect());
            }
            Ok(points
                .par_iter()
                .map(|&p| {
                    if grid.blocked(p, s) {
                        f64::INFINITY
                    } else {
                        optical_depth::exact_rbf(
                            &scene.rbfs,
                            scene.volume.min,
                            scene.volume.max,
                            p,
                            s,
                        )
                    }
                })
                .collect())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::injection_exp_bias_ulps;

    /// The argument part of [`injection_exp_bias_ulps`] against brute force: −(a·a)·Σdᵢ²
    /// evaluated in every order of the sum (unfused or with fused multiply-adds) and of the
    /// product, `exp` correctly rounded, each result within ⌈10·|arg|⌉ ulps of brume's
    /// unfused left-to-right order. The orders do differ, and by more than a quarter of the
    /// bound somewhere (|arg| > 1): the bound is not vacuous.
    #[test]
    fn argument_orders_stay_within_the_bias() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let perms = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ];
        let (mut worst_ratio, mut any_gap) = (0.0f64, false);
        for _ in 0..20_000 {
            let a = 1.0 + 9.0 * next();
            let d = [next() - 0.5, next() - 0.5, next() - 0.5].map(|v| v * 1.2);
            let e = |arg: f32| libm::exp(arg as f64) as f32;
            // brume's order (medium_in, unfused): ((d0² + d1²) + d2²), then −(a·a)·d2
            let base_d2 = (d[0] * d[0] + d[1] * d[1]) + d[2] * d[2];
            let base = -(a * a) * base_d2;
            if base < -80.0 {
                continue;
            }
            let eb = e(base);
            for p in perms {
                let q = p.map(|i| d[i]);
                let unfused = (q[0] * q[0] + q[1] * q[1]) + q[2] * q[2];
                let fused = q[2].mul_add(q[2], q[1].mul_add(q[1], q[0] * q[0]));
                for d2 in [unfused, fused] {
                    for arg in [-(a * a) * d2, -(a * (a * d2))] {
                        let gap = (e(arg).to_bits() as i64 - eb.to_bits() as i64).abs();
                        any_gap |= gap > 0;
                        let allowed = (10.0 * (base as f64).abs()).ceil();
                        let part = injection_exp_bias_ulps(base)
                            - crate::real::expf_ulp_bound(base) as f64;
                        assert_eq!(part, allowed);
                        assert!(
                            (gap as f64) <= allowed,
                            "a {a} d {d:?}: gap {gap} ulps > {allowed}"
                        );
                        if base.abs() > 1.0 {
                            worst_ratio = worst_ratio.max(gap as f64 / allowed);
                        }
                    }
                }
            }
        }
        assert!(
            any_gap,
            "no order changed the result: the test exercises nothing"
        );
        // measured 0.47: a bound of a quarter of this one would fail
        assert!(worst_ratio > 0.25, "largest gap / bound {worst_ratio}");
    }
}
