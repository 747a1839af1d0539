//! Occlusion volumes of a scene (12.3.4: one per light, by [`super::propagate`](mod@super::propagate)) and the optical
//! depths of `brume smoke optical-depth` (eq. 12.4) by any [`OpticalDepthMethod`].

use super::extinction::ExtinctionVolume;
use super::extinction::{
    extinction_volume, light_extinction, light_extinction_into, light_independent, medium_volume,
};
use super::optical_depth::{self, OpticalDepthMethod};
use super::propagate::{self, propagate, propagate_in, propagate_pingpong_progress, Propagation};
use super::scene::{InjectMode, Scene};
use super::store::Layout;
use super::{mesh, sampled};
use crate::error::{Error, Result};
use crate::grid::Grid3;

/// One occlusion volume per light at `occlusion_resolution` (12.3.4): the light's extinction
/// ([`light_extinction`]) read at the OPV's cells ([`propagate::extinction_at`]), then
/// propagated by `method` — by the single sweep, or by Algorithm 11's ping-pong passes when
/// `pingpong` (same bits). Lights in parallel; refuses, naming the light, a light outside the box.
/// When the EV holds no geometry ([`light_independent`]) every light sees the same extinction:
/// it is resampled, and its [`propagate::Occupancy`] table built, once for all lights.
///
/// `progress` is called once per finished light with the sweep, once per ping-pong pass with
/// `pingpong` (at most `nx + ny + nz − 2` passes a light), from any worker thread, in no
/// particular order ([`crate::image::Progress`]): a front end's progress bar. The volumes do not depend on
/// it.
///
/// See [`occlusion_volumes_each`] for the volumes one at a time, without holding them all.
///
/// # Errors
/// A light outside the box, naming it; [`Error::Unsupported`] when the volumes (per light: the
/// output, the light's extinction at both resolutions and the ping-pong buffers, f64) would
/// exceed the memory budget ([`crate::io::limits`]), checked before anything is allocated.
pub fn occlusion_volumes(
    scene: &Scene,
    ev: &ExtinctionVolume,
    method: Propagation,
    pingpong: bool,
    progress: crate::image::Progress<'_>,
) -> Result<Vec<Grid3<f64>>> {
    use rayon::prelude::*;
    let inputs = LightInputs::new(scene, ev)?;
    let pool = ScratchPool::default();
    (0..scene.lights.len())
        .into_par_iter()
        .map(|i| {
            pool.with(|scratch| {
                let tau = if pingpong {
                    Vec::new()
                } else {
                    vec![0.0; inputs.cells()]
                };
                inputs.run(i, scratch, method, pingpong, progress, tau)
            })
        })
        .collect()
}

/// [`occlusion_volumes`] handed one at a time to `each(light index, volume)`, on the worker
/// thread that computed it, in no particular order, so that only one volume per worker thread
/// is held at once: each worker keeps one set of buffers (the light's extinction at both
/// resolutions, τ) and reuses it for every light it propagates. Every buffer is fully
/// overwritten for each light, so the volume handed to `each` has the same bits as
/// [`occlusion_volumes`]' entry for that light, whichever worker ran it and whatever it ran
/// before. `progress` as in [`occlusion_volumes`].
///
/// # Errors
/// [`occlusion_volumes`]' refusals (converted into `E`), before any light is propagated;
/// otherwise the first error in light order, of the propagation or of `each` (every light is
/// still attempted).
pub fn occlusion_volumes_each<E>(
    scene: &Scene,
    ev: &ExtinctionVolume,
    method: Propagation,
    pingpong: bool,
    progress: crate::image::Progress<'_>,
    each: impl Fn(usize, &Grid3<f64>) -> std::result::Result<(), E> + Sync,
) -> std::result::Result<(), E>
where
    E: From<Error> + Send,
{
    use rayon::prelude::*;
    let inputs = LightInputs::new(scene, ev)?;
    let pool = ScratchPool::default();
    let results: Vec<std::result::Result<(), E>> = (0..scene.lights.len())
        .into_par_iter()
        .map(|i| {
            pool.with(|scratch| {
                let tau = std::mem::take(&mut scratch.tau);
                let v = inputs.run(i, scratch, method, pingpong, progress, tau)?;
                let r = each(i, &v);
                if !pingpong {
                    scratch.tau = v.data;
                }
                r
            })
        })
        .collect();
    results.into_iter().collect()
}

/// What every light's propagation reads, prepared once: the EV, the OPV's dims, and — when no
/// light moves geometry ([`light_independent`]) — the extinction at the OPV's cells shared by
/// all lights, with its occupancy table.
struct LightInputs<'a> {
    scene: &'a Scene,
    ev: &'a ExtinctionVolume,
    dims: [usize; 3],
    shared: Option<(
        std::borrow::Cow<'a, Grid3<f64>>,
        Option<propagate::Occupancy>,
    )>,
}

impl<'a> LightInputs<'a> {
    fn new(scene: &'a Scene, ev: &'a ExtinctionVolume) -> Result<Self> {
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
            let k = if ev.density.dims == dims {
                std::borrow::Cow::Borrowed(&ev.density)
            } else {
                std::borrow::Cow::Owned(propagate::extinction_at(&ev.density, dims))
            };
            let occ = propagate::Occupancy::of(&k);
            (k, occ)
        });
        Ok(LightInputs {
            scene,
            ev,
            dims,
            shared,
        })
    }

    fn cells(&self) -> usize {
        self.dims.iter().product()
    }

    /// Light `i`'s volume, its τ written into `tau` (any contents, reused) with the sweep; the
    /// light's own extinction (when not shared) built in `scratch`.
    fn run(
        &self,
        i: usize,
        scratch: &mut Scratch,
        method: Propagation,
        pingpong: bool,
        progress: crate::image::Progress<'_>,
        mut tau: Vec<f64>,
    ) -> Result<Grid3<f64>> {
        let s = self.scene.lights[i].position;
        let own_occ;
        let (k, occ) = match &self.shared {
            Some((k, occ)) => (&**k, occ.as_ref()),
            None => {
                let d = &self.ev.density;
                light_extinction_into(self.ev, s, &mut scratch.moved, &mut scratch.ext.data);
                (scratch.ext.dims, scratch.ext.min, scratch.ext.max) = (d.dims, d.min, d.max);
                let k = if d.dims == self.dims {
                    &scratch.ext
                } else {
                    propagate::extinction_at_into(&scratch.ext, self.dims, &mut scratch.k.data);
                    (scratch.k.dims, scratch.k.min, scratch.k.max) = (self.dims, d.min, d.max);
                    &scratch.k
                };
                own_occ = propagate::Occupancy::of(k);
                (k, own_occ.as_ref())
            }
        };
        if pingpong {
            return propagate_pingpong_progress(k, s, method, progress).map(|r| r.0);
        }
        propagate::propagate_sweep_into(k, s, method, occ, &mut tau)?;
        if let Some(p) = progress {
            p();
        }
        Ok(Grid3 {
            dims: k.dims,
            min: k.min,
            max: k.max,
            data: tau,
        })
    }
}

/// One worker's buffers for [`LightInputs::run`], reused from light to light: the light's
/// extinction and its moved geometry at the EV's resolution, that extinction at the OPV's
/// cells, and τ.
struct Scratch {
    moved: Vec<f64>,
    ext: Grid3<f64>,
    k: Grid3<f64>,
    tau: Vec<f64>,
}

impl Default for Scratch {
    fn default() -> Self {
        let empty = || Grid3 {
            dims: [0; 3],
            min: glam::DVec3::ZERO,
            max: glam::DVec3::ZERO,
            data: Vec::new(),
        };
        Scratch {
            moved: Vec::new(),
            ext: empty(),
            k: empty(),
            tau: Vec::new(),
        }
    }
}

/// The buffers of the lights being propagated: a worker takes a free set (or a new one) for
/// each light and gives it back after, so there are at most as many sets as lights run at
/// once.
#[derive(Default)]
struct ScratchPool(std::sync::Mutex<Vec<Scratch>>);

impl ScratchPool {
    fn with<T>(&self, f: impl FnOnce(&mut Scratch) -> T) -> T {
        let lock = || self.0.lock().unwrap_or_else(|p| p.into_inner());
        let mut scratch = lock().pop().unwrap_or_default();
        let r = f(&mut scratch);
        lock().push(scratch);
        r
    }
}

/// The occlusion volume of light `light` as a GPU port computes it (for error budgets):
/// the EV point-sampled at cell centres and stored in `storage` (its medium, geometry and
/// density grids rounded to nearest even), the light's extinction ([`light_extinction`]) read
/// at the OPV's cells, the single sweep run in arithmetic `R` ([`propagate_in`]), and the OPV
/// stored in `storage` once, when finished. With `R = f64` and `Dtype::F64` it is the
/// as-stated oracle's OPV, bit for bit. It is [`occlusion_volume_stored_in`] with
/// round-to-nearest stores, no per-pass storage and brume's injection (the same bits).
///
/// # Errors
/// A parameter error for a light index out of range; [`extinction_volume`]'s errors;
/// [`propagate_in`]'s refusal of a light outside the box.
pub fn occlusion_volume_in<R: crate::real::Real>(
    scene: &Scene,
    light: usize,
    method: Propagation,
    storage: crate::io::Dtype,
) -> Result<Grid3<f64>> {
    occlusion_volume_stored_in::<R>(
        scene,
        light,
        method,
        OpvDevice {
            store: crate::real::Store::nearest(storage),
            ..OpvDevice::ORACLE
        },
    )
}

/// What a GPU port's occlusion volume goes through beyond its arithmetic, for
/// [`occlusion_volume_stored_in`]: the store of its EV and OPV (format and rounding), whether
/// the OPV is stored at every write of the propagation (Algorithm 11's ping-pong, re-read by
/// the next pass) or once, and whether the EV's medium is point-sampled in the kernel's
/// arithmetic ([`medium_in`]) rather than taken from brume's f64 injection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OpvDevice {
    pub store: crate::real::Store,
    pub per_pass: bool,
    pub inject_in_arith: bool,
    /// With `inject_in_arith`: every exponential of the injection moved by this many times
    /// the vendors' fast-`exp` bound ([`crate::real::expf_ulp_bound`]) in f32 ulps (−1, 0 or 1:
    /// a device whose `exp` errs the same way everywhere; see [`medium_in`]).
    pub exp_bias: i8,
}

impl OpvDevice {
    /// f64 storage, one final store, the f64 injection: the oracle.
    pub const ORACLE: OpvDevice = OpvDevice {
        store: crate::real::Store::nearest(crate::io::Dtype::F64),
        per_pass: false,
        inject_in_arith: false,
        exp_bias: 0,
    };
}

/// [`occlusion_volume_in`] on `device`: the EV's grids stored through `device.store`
/// ([`crate::real::Store::round`]: its format and its rounding, e.g. a 16-bit `textureStore`
/// that truncates), the medium point-sampled in `R` when `device.inject_in_arith`, and the OPV
/// stored through `device.store` either once, when finished, or at every write of the
/// propagation ([`propagate::propagate_stored_in`]). With `R = f64` and
/// [`OpvDevice::ORACLE`] the oracle's OPV, bit for bit.
///
/// # Errors
/// As [`occlusion_volume_in`].
pub fn occlusion_volume_stored_in<R: crate::real::Real>(
    scene: &Scene,
    light: usize,
    method: Propagation,
    device: OpvDevice,
) -> Result<Grid3<f64>> {
    let s = scene.light(light)?.position;
    let mut sc = scene.clone();
    sc.inject_mode = InjectMode::Point;
    let mut ev = extinction_volume(&sc, Layout::Xyz)?;
    if device.inject_in_arith {
        inject_ev_in::<R>(&sc, &mut ev, device.exp_bias);
    }
    let store = device.store;
    for grid in [&mut ev.medium, &mut ev.geometry, &mut ev.density] {
        for v in grid.data.iter_mut() {
            *v = store.round(*v);
        }
    }
    let k = propagate::extinction_at(&light_extinction(&ev, s), sc.volume.occlusion_resolution);
    if device.per_pass {
        return propagate::propagate_stored_in::<R>(&k, s, method, store);
    }
    let mut opv = propagate_in::<R>(&k, s, method)?;
    for v in opv.data.iter_mut() {
        *v = store.round(*v);
    }
    Ok(opv)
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
///   reconstructs it, integrated exactly ([`sampled::SampledMedium::optical_depth`]); a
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
            let opv = propagate(&k, s, m)?;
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
            let grid = crate::geometry::TriGrid::new(&meshes);
            if scene.volume.extinction.is_some() {
                let (medium, _) = medium_volume(scene, layout)?;
                let med = sampled::SampledMedium::new(&medium, scene.sampler);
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
