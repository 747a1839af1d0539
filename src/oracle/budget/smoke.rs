//! The smoke budgets: the occlusion propagation volume (Algorithm 12's propagation, flag-aware as
//! stated) and the stated render (Algorithm 13), each run in emulated GPU storage and
//! arithmetic against the same kernel in f64.
//!
//! - [`opv_runs`]: one light's optical depth at every OPV cell centre
//!   ([`crate::smoke::occlusion_volume`]), with the extinction volume and/or the OPV stored
//!   as 16-bit or 32-bit floats ([`OPV_STORAGE_RUNS`]), and the propagation in emulated f32 with and
//!   without fused multiply-add, with FMA and fast division, and f32 + FMA combined with f16 EV
//!   and OPV storage, the thesis' texture format ([`OPV_ARITHMETIC_RUNS`]). Fast `exp`/`rcp` do
//!   not enter the OPV runs (the propagation divides but takes no exponential).
//! - [`render_runs`]: the stated render's radiance at every pixel
//!   ([`crate::smoke::render::render_emulated`]) with f32/f16 EV and OPV storage, the propagation in
//!   emulated f32 with/without FMA, 8-bit fixed-point trilinear filter weights (trilinear
//!   scenes), and those combined (march in f64); the march itself
//!   ([`crate::smoke::render::Prepared::stated_radiance_in`]) in emulated f32 with and without
//!   FMA, with and without the vendor-bound fast `exp`/`rcp`/division; and the thesis'
//!   configuration — f16 EV and OPV, 8-bit weights (trilinear scenes), propagation and march in f32 +
//!   FMA, with and without the fast functions. What stays f64 in the f32 marches is listed at
//!   `stated_radiance_in`: which samples are marched (box clip, empty-space skipping of samples
//!   that read +0), the G-buffer (first hit, normal) and the Phong factor (rounded to f32).
//! - Device runs ([`OPV_DEVICE_RUNS`], [`OPV_EXP_BIAS_RUNS`], the tail of [`render_run_list`]):
//!   what a real port on a real driver does beyond the above — the OPV stored and re-read at
//!   every pass of Algorithm 11 (not once at the end), 16-bit stores that round toward zero
//!   (`textureStore` to r16float on Mesa's lavapipe) as well as to nearest, unfused f32, the EV
//!   injected on the device in the same arithmetic, and the injection's `exp` at ± its fast
//!   bound everywhere. A port declares its configuration in a [`SmokeDevice`] (`brume budget
//!   --volumes/--store16/--filter`) and gets only the matching runs; undeclared, the budget
//!   is the superset. The injection's `exp` bias covers the argument evaluated in another
//!   order ([`crate::smoke::occlusion::injection_exp_bias_ulps`]).
//! - Ray runs (the end of [`render_run_list`]): a port computes its camera rays in f32; every
//!   ray tilted by [`RAY_ANGLE_BOUND`] along ±e₁ and ±e₂, or stretched by ±[`RAY_STRETCH_BOUND`]
//!   ([`crate::smoke::render::RayPerturbation`]), f64 volumes, the march in f32 with the fast
//!   functions. Not modelled: a driver reassociating the propagation's sums (the f32 runs'
//!   own rounding walks stand in for it), a march `exp` or Phong `pow` erring the same way
//!   over a range of arguments (notes/errata.md).

use super::map::EmulatedRun;
use crate::error::{Error, Result};
use crate::grid::Grid3;
use crate::real::{Arith, Dtype, Rounding, Store};
use crate::smoke::texture_sampler::FilterWeights;
use crate::smoke::{occlusion_volume, EvDevice, Propagation, Propagator, Scene, Storage};
use glam::DVec3;

/// What the render budget measures, in words (budget.json's `quantity`).
pub const RENDER_QUANTITY: &str =
    "linear radiance R, G, B of the stated render (Algorithm 13) at each pixel centre \
     ([height, width, 3]), all lights, EV point-sampled";

/// Which arithmetic the render runs emulate, in words (budget.json's `arithmetic`).
pub const RENDER_ARITHMETIC: &str =
    "runs `… march`: the march (sample positions, fetches, density accumulation, exp, \
     1/r², light/surface/ambient terms) in emulated f32 (brume::real::Gpu32, IEEE round \
     to nearest, FMA fused with one rounding, fast exp/rcp/division within the vendors' \
     documented ulp bounds), the choice of samples, the G-buffer and Phong in f64; the \
     other runs march in f64: EV and OPV stored in f32 or f16, the occlusion sweep in \
     emulated f32 with/without FMA, 8-bit fixed-point trilinear filter weights (only \
     for a trilinear scene: NVIDIA's 9-bit fixed point with 8 fractional bits), and \
     those combined; the runs `f16 + … sweep and march` / `… fast march` are the \
     thesis' configuration (f16 textures, 8-bit weights, everything in f32 + FMA); runs \
     `… per pass`: the OPV stored at every write of the sweep (Algorithm 11's ping-pong) and \
     the EV injected in the sweep's arithmetic, 16-bit stores rounding to nearest or \
     `toward zero` (textureStore to r16float on Mesa's lavapipe), the injection's exp at \
     ± its fast bound plus its argument's rounding in any order; runs `… rays tilted / \
     stretched / shrunk`: every camera ray's direction off by 2^-22 rad or 2^-22 in length \
     (a port generating its rays in f32), march in f32 + fast functions; a declared device (--volumes, --store16, --filter) keeps the runs of \
     its storage, rounding and filter weights only";

/// What the OPV budget measures, in words (budget.json's `quantity`).
pub const OPV_QUANTITY: &str =
    "optical depth to the light at each OPV cell ([nx, ny, nz]), flag-aware as-stated OPV";

/// What the OPV budget measures with given points, in words (budget.json's `quantity`).
pub const OPV_POINTS_QUANTITY: &str =
    "optical depth to the light at each given point ([K]), the flag-aware as-stated OPV read \
     at the cell containing the point";

/// Which arithmetic the OPV runs emulate, in words (budget.json's `arithmetic`).
pub const OPV_ARITHMETIC: &str = "runs `f32 arithmetic`, `f32 + FMA`, `f32 + FMA + fast division` and `f32 + FMA + f16 EV and OPV`: the sweep in \
     emulated f32 (brume::real::Gpu32, IEEE round to nearest, FMA fused with one \
     rounding, IEEE or fast division); the storage runs: f64 arithmetic; runs `… per pass`: \
     the OPV stored at every write of the propagation (Algorithm 11's ping-pong writing and \
     re-reading its volume every pass), runs `… toward zero`: 16-bit stores that truncate \
     (textureStore to r16float on Mesa's lavapipe); a declared device (--volumes, \
     --store16) keeps the runs of its storage and rounding only";

/// The optical depths to light `light` at `points` by the OPV as stated with `method`, with the
/// EV and the OPV stored in `dtype` ([`occlusion_volume`] in f64 arithmetic), read at the
/// cell containing each point. With `Dtype::F64` this is `smoke::optical_depths(…, method)`
/// exactly.
///
/// # Errors
/// Those of [`occlusion_volume`], and [`Error::Unsupported`] naming the first point outside
/// the volume's box.
pub fn stored_optical_depths(
    scene: &Scene,
    points: &[DVec3],
    light: usize,
    method: Propagation,
    dtype: Dtype,
) -> Result<Vec<f64>> {
    let store = Store::nearest(dtype);
    let propagator = Propagator::new(method).storage(Storage::Once(store));
    let opv = occlusion_volume(scene, light, propagator, EvDevice::stored(store))?;
    points
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            crate::smoke::propagate::read_cell(&opv, p).ok_or_else(|| {
                Error::Unsupported(format!("points[{i}] = {p} lies outside the volume's box"))
            })
        })
        .collect()
}

/// The storage-only runs of [`opv_runs`] (f64 arithmetic): name, EV and OPV storage.
pub const OPV_STORAGE_RUNS: [(&str, Dtype); 2] = [
    ("f32 EV and OPV", Dtype::F32),
    ("f16 EV and OPV", Dtype::F16),
];

/// The emulated-arithmetic runs of [`opv_runs`]: name, the propagation's arithmetic, EV and OPV
/// storage.
pub const OPV_ARITHMETIC_RUNS: [(&str, Arith, Dtype); 4] = [
    ("f32 arithmetic", Arith::F32, Dtype::F64),
    ("f32 + FMA", Arith::F32Fma, Dtype::F64),
    ("f32 + FMA + fast division", Arith::F32FmaApprox, Dtype::F64),
    ("f32 + FMA + f16 EV and OPV", Arith::F32Fma, Dtype::F16),
];

/// The device runs of [`opv_run_list`] beyond [`OPV_STORAGE_RUNS`] and
/// [`OPV_ARITHMETIC_RUNS`]: name, the propagation's arithmetic, the EV and OPV store, and whether the
/// OPV is stored at every write of the propagation (Algorithm 11's ping-pong writing its 16-bit
/// volume every pass and re-reading it) rather than once. The per-pass runs model a whole
/// device pipeline: the EV's medium is point-sampled in the run's arithmetic as well
/// ([`crate::smoke::occlusion::medium_in`]; with the fast `exp` of the approximate ones). `textureStore` to r16float rounds
/// toward zero on Mesa's lavapipe; `pack2x16float` and f16 buffers round to nearest; lavapipe's
/// f32 arithmetic is unfused (`Arith::F32`).
pub const OPV_DEVICE_RUNS: [(&str, Arith, Store, bool); 10] = [
    (
        "f32 EV and OPV per pass",
        Arith::F64,
        Store::nearest(Dtype::F32),
        true,
    ),
    (
        "f16 EV and OPV per pass",
        Arith::F64,
        Store::nearest(Dtype::F16),
        true,
    ),
    (
        "f16 EV and OPV, toward zero",
        Arith::F64,
        F16_TOWARD_ZERO,
        false,
    ),
    (
        "f16 EV and OPV per pass, toward zero",
        Arith::F64,
        F16_TOWARD_ZERO,
        true,
    ),
    (
        "f32 + FMA + f16 EV and OPV per pass",
        Arith::F32Fma,
        Store::nearest(Dtype::F16),
        true,
    ),
    (
        "f32 arithmetic + f16 EV and OPV per pass",
        Arith::F32,
        Store::nearest(Dtype::F16),
        true,
    ),
    (
        "f32 arithmetic + f16 EV and OPV per pass, toward zero",
        Arith::F32,
        F16_TOWARD_ZERO,
        true,
    ),
    (
        "f32 + fast exp/division + f32 EV and OPV per pass",
        Arith::F32Approx,
        Store::nearest(Dtype::F32),
        true,
    ),
    (
        "f32 + fast exp/division + f16 EV and OPV per pass",
        Arith::F32Approx,
        Store::nearest(Dtype::F16),
        true,
    ),
    (
        "f32 + fast exp/division + f16 EV and OPV per pass, toward zero",
        Arith::F32Approx,
        F16_TOWARD_ZERO,
        true,
    ),
];

/// Per-pass device runs with every exponential of the EV's injection at ± the fast-`exp` bound
/// ([`EvDevice::exp_bias`]): name, arithmetic, store, bias.
pub const OPV_EXP_BIAS_RUNS: [(&str, Arith, Store, i8); 2] = [
    (
        "f32 + fast division + exp at +bound + f32 EV and OPV per pass",
        Arith::F32Approx,
        Store::nearest(Dtype::F32),
        1,
    ),
    (
        "f32 + fast division + exp at −bound + f32 EV and OPV per pass",
        Arith::F32Approx,
        Store::nearest(Dtype::F32),
        -1,
    ),
];

const F16_TOWARD_ZERO: Store = Store {
    dtype: Dtype::F16,
    rounding: Rounding::TowardZero,
};

/// What a GPU port declares about its smoke volumes and its texture unit, for a budget as tight
/// as its configuration allows; a field left `None` is not declared, and the budget covers every
/// alternative (the default budget: the superset of runs, so that a faithful port of either
/// store path passes it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SmokeDevice {
    /// The EV and OPV storage format: [`Dtype::F16`] or [`Dtype::F32`].
    pub volumes: Option<Dtype>,
    /// How 16-bit stores round.
    pub store16: Option<Rounding>,
    /// The trilinear filter's weights (render budgets of trilinear scenes only).
    pub filter: Option<FilterWeights>,
}

impl SmokeDevice {
    /// Checks the declaration.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming `volumes` for an f64 storage format (a GPU texture holds
    /// f16 or f32).
    pub fn validate(&self) -> Result<()> {
        if self.volumes == Some(Dtype::F64) {
            return Err(Error::param("volumes", "f16 or f32", "f64"));
        }
        Ok(())
    }

    /// Whether a run storing the volumes in `store` belongs to this device's budget: f64
    /// storage (an arithmetic-only run) always; otherwise the declared format, and for 16
    /// bits the declared rounding.
    pub fn admits(&self, store: Store) -> bool {
        if store.dtype == Dtype::F64 {
            return true;
        }
        if self.volumes.is_some_and(|v| v != store.dtype) {
            return false;
        }
        !(store.dtype == Dtype::F16 && self.store16.is_some_and(|r| r != store.rounding))
    }

    /// Whether a render run with (`true`) or without 8-bit filter weights belongs to this
    /// device's budget.
    pub fn admits_filter(&self, filter8: bool) -> bool {
        match self.filter {
            None => true,
            Some(FilterWeights::Exact) => !filter8,
            Some(FilterWeights::Fixed8) => true,
        }
    }
}

/// One emulated OPV run: its name, the propagation's arithmetic, the EV and OPV store, per-pass
/// storage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpvRun {
    pub name: &'static str,
    pub arith: Arith,
    pub store: Store,
    pub per_pass: bool,
    /// The injection's `exp` bias ([`EvDevice::exp_bias`]).
    pub exp_bias: i8,
}

/// The OPV runs of `device`'s budget, in order: [`OPV_STORAGE_RUNS`], [`OPV_ARITHMETIC_RUNS`]
/// and [`OPV_DEVICE_RUNS`], each kept where [`SmokeDevice::admits`] its store.
pub fn opv_run_list(device: &SmokeDevice) -> Vec<OpvRun> {
    let biased = OPV_EXP_BIAS_RUNS
        .iter()
        .map(|&(name, arith, store, exp_bias)| OpvRun {
            name,
            arith,
            store,
            per_pass: true,
            exp_bias,
        });
    let storage = OPV_STORAGE_RUNS.iter().map(|&(name, dt)| OpvRun {
        name,
        arith: Arith::F64,
        store: Store::nearest(dt),
        per_pass: false,
        exp_bias: 0,
    });
    let arith = OPV_ARITHMETIC_RUNS.iter().map(|&(name, arith, dt)| OpvRun {
        name,
        arith,
        store: Store::nearest(dt),
        per_pass: false,
        exp_bias: 0,
    });
    let dev = OPV_DEVICE_RUNS
        .iter()
        .map(|&(name, arith, store, per_pass)| OpvRun {
            name,
            arith,
            store,
            per_pass,
            exp_bias: 0,
        });
    storage
        .chain(arith)
        .chain(dev)
        .chain(biased)
        .filter(|r| device.admits(r.store))
        .collect()
}

/// The OPV of light `light` by the flag-aware as-stated propagation ([`occlusion_volume`]) in the
/// arithmetic `arith` names ([`Arith::dispatch`]), EV and OPV stored in `storage`.
///
/// # Errors
/// Those of [`occlusion_volume`].
pub fn occlusion_volume_as(
    scene: &Scene,
    light: usize,
    storage: Dtype,
    arith: Arith,
) -> Result<Grid3<f64>> {
    occlusion_volume_run(scene, light, Store::nearest(storage), false, arith)
}

/// The OPV of light `light` by the flag-aware as-stated propagation in the arithmetic `arith` names,
/// EV and OPV stored through `store`, the OPV per pass or once
/// ([`occlusion_volume`]): [`occlusion_volume_device`] without an `exp` bias (a
/// per-pass run injects the EV in `arith` too).
///
/// # Errors
/// Those of [`occlusion_volume`].
pub fn occlusion_volume_run(
    scene: &Scene,
    light: usize,
    store: Store,
    per_pass: bool,
    arith: Arith,
) -> Result<Grid3<f64>> {
    occlusion_volume_device(
        scene,
        light,
        OpvRun {
            name: "",
            arith,
            store,
            per_pass,
            exp_bias: 0,
        },
    )
}

/// The OPV of one run of [`opv_run_list`] ([`occlusion_volume`] in the run's
/// arithmetic; per-pass runs inject the EV in that arithmetic too, with the run's `exp` bias).
///
/// # Errors
/// Those of [`occlusion_volume`].
pub fn occlusion_volume_device(scene: &Scene, light: usize, run: OpvRun) -> Result<Grid3<f64>> {
    let propagator = Propagator::new(Propagation::Stated)
        .arith(run.arith)
        .storage(if run.per_pass {
            Storage::PerWrite(run.store)
        } else {
            Storage::Once(run.store)
        });
    let device = EvDevice {
        store: run.store,
        inject_in_arith: run.per_pass,
        exp_bias: run.exp_bias,
    };
    occlusion_volume(scene, light, propagator, device)
}

/// The OPV budget's shape (the scene's OPV resolution), its f64 reference (the flag-aware
/// as-stated optical depth to light `light` at every OPV cell centre, C-order) and every run of
/// the default budget ([`opv_run_list`] of `SmokeDevice::default()`), calling `progress` after
/// each computation. It is [`opv_runs_for`] with the default device and no points.
///
/// # Errors
/// As [`opv_runs_for`].
pub fn opv_runs(
    scene: &Scene,
    light: usize,
    progress: &mut dyn FnMut(),
) -> Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    opv_runs_for(scene, light, &SmokeDevice::default(), None, progress)
}

/// The OPV budget of `device` ([`opv_run_list`]): its shape, f64 reference and runs, calling
/// `progress` after each of the `1 + opv_run_list(device).len()` computations. With `points`
/// (world points, the contract of `brume smoke optical-depth`) the budgeted quantity is the
/// OPV read at the cell containing each point, shape `[K]`; without, every OPV cell centre,
/// shape `[nx, ny, nz]`.
///
/// # Errors
/// [`Error::Parameter`] when the scene has no light `light` or `device` is invalid
/// ([`SmokeDevice::validate`]); [`Error::Unsupported`] naming the first point outside the
/// volume's box; those of [`occlusion_volume`], prefixed with the run's name.
pub fn opv_runs_for(
    scene: &Scene,
    light: usize,
    device: &SmokeDevice,
    points: Option<&[DVec3]>,
    progress: &mut dyn FnMut(),
) -> Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    scene.light(light)?;
    device.validate()?;
    let dims = scene.volume.occlusion_resolution;
    let centres;
    let (points, shape) = match points {
        Some(p) => (p, vec![p.len()]),
        None => {
            centres = scene.volume.grid(dims, 0.0).cell_centers();
            (&centres[..], dims.to_vec())
        }
    };
    let read = |opv: Grid3<f64>| -> Result<Vec<f64>> {
        points
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                crate::smoke::propagate::read_cell(&opv, p).ok_or_else(|| {
                    Error::Unsupported(format!("points[{i}] = {p} lies outside the volume's box"))
                })
            })
            .collect()
    };
    let reference = read(occlusion_volume(
        scene,
        light,
        Propagator::new(Propagation::Stated),
        EvDevice::ORACLE,
    )?)?;
    progress();
    let mut runs = Vec::new();
    for r in opv_run_list(device) {
        let opv = occlusion_volume_device(scene, light, r)
            .map_err(|e| Error::Unsupported(format!("emulated run `{}`: {e}", r.name)))?;
        runs.push(EmulatedRun {
            name: r.name.into(),
            values: read(opv)?,
        });
        progress();
    }
    Ok((shape, reference, runs))
}

/// The emulations of [`render_runs`] for `scene`, by name: storage, propagation and filter-weight
/// runs (march in f64), the march in each emulated arithmetic, and the thesis' configuration
/// with and without the fast functions. The 8-bit filter-weight runs only for a trilinear scene.
pub fn render_emulations(scene: &Scene) -> Vec<(&'static str, crate::smoke::render::GpuEmulation)> {
    use crate::real::Arith;
    use crate::smoke::render::GpuEmulation;
    let em = |storage, propagation, filter8, march| GpuEmulation {
        storage,
        propagation,
        filter8,
        march,
        ray: crate::smoke::render::RayPerturbation::NONE,
    };
    use Arith as M;
    let tri = scene.sampler == crate::smoke::Sampler::Trilinear;
    let mut list = vec![
        ("f32 EV and OPV", em(Dtype::F32, Arith::F64, false, M::F64)),
        ("f16 EV and OPV", em(Dtype::F16, Arith::F64, false, M::F64)),
        (
            "f32 sweep arithmetic",
            em(Dtype::F64, Arith::F32, false, M::F64),
        ),
        (
            "f32 + FMA sweep",
            em(Dtype::F64, Arith::F32Fma, false, M::F64),
        ),
    ];
    if tri {
        list.push((
            "8-bit filter weights",
            em(Dtype::F64, Arith::F64, true, M::F64),
        ));
        list.push((
            "f16 + f32 FMA sweep + 8-bit weights",
            em(Dtype::F16, Arith::F32Fma, true, M::F64),
        ));
    } else {
        list.push((
            "f16 + f32 FMA sweep",
            em(Dtype::F16, Arith::F32Fma, false, M::F64),
        ));
    }
    // the march itself in emulated GPU arithmetic (Prepared::stated_radiance_in)
    list.extend([
        ("f32 march", em(Dtype::F64, Arith::F64, false, M::F32)),
        (
            "f32 + FMA march",
            em(Dtype::F64, Arith::F64, false, M::F32Fma),
        ),
        (
            "f32 + fast exp/rcp march",
            em(Dtype::F64, Arith::F64, false, M::F32Approx),
        ),
        (
            "f32 + FMA + fast exp/rcp march",
            em(Dtype::F64, Arith::F64, false, M::F32FmaApprox),
        ),
    ]);
    // the thesis' configuration: f16 textures, 8-bit weights (trilinear scenes), everything
    // computed in f32 with FMA, with and without the fast functions
    let thesis = if tri {
        "f16 + 8-bit weights + f32 FMA sweep and march"
    } else {
        "f16 + f32 FMA sweep and march"
    };
    list.push((thesis, em(Dtype::F16, Arith::F32Fma, tri, M::F32Fma)));
    let thesis_fast = if tri {
        "f16 + 8-bit weights + f32 FMA sweep + FMA fast march"
    } else {
        "f16 + f32 FMA sweep + FMA fast march"
    };
    list.push((
        thesis_fast,
        em(Dtype::F16, Arith::F32Fma, tri, M::F32FmaApprox),
    ));
    list
}

/// A render's linear RGB as one vector: row-major pixels, R, G, B each (the layout of the
/// render budgets and sweeps).
pub(crate) fn flat_rgb(img: &crate::smoke::render::Image) -> Vec<f64> {
    img.radiance.iter().flat_map(|p| p.to_array()).collect()
}

/// One emulated render run: its name, the emulation, and the volume stores.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderRun {
    pub name: &'static str,
    pub em: crate::smoke::render::GpuEmulation,
    pub stores: crate::smoke::render::VolumeStores,
}

/// The angle, in radians, by which a port's camera-ray directions may differ from brume's
/// pixel-centre directions (`Camera::direction`): 2⁻²² = 4 f32 units of 2⁻²⁴. A direction
/// computed in f32 as normalize(f + s_x·r + s_y·u) from the camera's axes rounded to f32 errs
/// by a few units (axes rounded: ½ unit per component; s_x, s_y: about 3 units of tan(fov/2);
/// the sum and the normalisation's per-component products: 1–2 units); Mesa's lavapipe
/// measured 1.2 units on the fixtures' cameras (notes/errata.md). The render budget's
/// ray runs tilt every ray by this angle, one direction at a time.
pub const RAY_ANGLE_BOUND: f64 = 1.0 / (1u64 << 22) as f64;

/// How far from 1 the length of a port's f32 ray direction may be (relative), 2⁻²²: the
/// normalisation's own error (an `inverseSqrt` within 2 ulps, the products' rounding);
/// lavapipe measured 2.1 units of 2⁻²⁴. The samples o + (k·Δ)·d then lie k·Δ·(|d| − 1) off
/// along the ray.
pub const RAY_STRETCH_BOUND: f64 = 1.0 / (1u64 << 22) as f64;

/// The render runs of `device`'s budget for `scene`: [`render_emulations`] (volumes stored once,
/// round to nearest) and the device runs — f16 volumes stored per pass (nearest and toward zero),
/// alone and with the propagation and march in unfused f32 (lavapipe's arithmetic, ± fast `exp`), and
/// f32 volumes per pass with f32 or fast propagation and fast march (the propagation's arithmetic also
/// injects the EV of these per-pass runs, so a fast `exp` reaches ρ and, through Σρ, the
/// exponent of every sample), and the six ray runs (rays tilted or stretched by
/// [`RAY_ANGLE_BOUND`], [`RAY_STRETCH_BOUND`]; f64 volumes) — each kept where
/// [`SmokeDevice::admits`] its store and [`SmokeDevice::admits_filter`] its filter weights.
pub fn render_run_list(scene: &Scene, device: &SmokeDevice) -> Vec<RenderRun> {
    use crate::smoke::render::{GpuEmulation, RayPerturbation, VolumeStores};
    let em = |storage, propagation, march| GpuEmulation {
        storage,
        propagation,
        filter8: false,
        march,
        ray: RayPerturbation::NONE,
    };
    let st = |rounding, per_pass| VolumeStores {
        rounding,
        per_pass,
        exp_bias: 0,
    };
    let biased = |exp_bias| VolumeStores {
        rounding: Rounding::NearestEven,
        per_pass: true,
        exp_bias,
    };
    let (near, tz) = (Rounding::NearestEven, Rounding::TowardZero);
    let mut list: Vec<RenderRun> = render_emulations(scene)
        .into_iter()
        .map(|(name, em)| RenderRun {
            name,
            em,
            stores: VolumeStores::default(),
        })
        .collect();
    let (f16, f32_) = (Dtype::F16, Dtype::F32);
    for (name, e, s) in [
        (
            "f16 EV and OPV per pass",
            em(f16, Arith::F64, Arith::F64),
            st(near, true),
        ),
        (
            "f16 EV and OPV per pass, toward zero",
            em(f16, Arith::F64, Arith::F64),
            st(tz, true),
        ),
        (
            "f16 per pass + f32 sweep and march",
            em(f16, Arith::F32, Arith::F32),
            st(near, true),
        ),
        (
            "f16 per pass, toward zero + f32 sweep and march",
            em(f16, Arith::F32, Arith::F32),
            st(tz, true),
        ),
        (
            "f16 per pass, toward zero + f32 sweep + fast march",
            em(f16, Arith::F32, Arith::F32Approx),
            st(tz, true),
        ),
        (
            "f32 per pass + f32 sweep + fast march",
            em(f32_, Arith::F32, Arith::F32Approx),
            st(near, true),
        ),
        (
            "f32 per pass + fast sweep and march",
            em(f32_, Arith::F32Approx, Arith::F32Approx),
            st(near, true),
        ),
        (
            "f16 per pass, toward zero + fast sweep and march",
            em(f16, Arith::F32Approx, Arith::F32Approx),
            st(tz, true),
        ),
        (
            "f32 per pass + fast sweep and march, EV exp at +bound",
            em(f32_, Arith::F32Approx, Arith::F32Approx),
            biased(1),
        ),
        (
            "f32 per pass + fast sweep and march, EV exp at −bound",
            em(f32_, Arith::F32Approx, Arith::F32Approx),
            biased(-1),
        ),
    ] {
        list.push(RenderRun {
            name,
            em: e,
            stores: s,
        });
    }
    // rays generated in f32: each direction tilted by the angle bound along ±e₁ and ±e₂, or
    // stretched by the length bound (f64 volumes, admitted by every device; the march in f32
    // with the fast functions)
    let (a, l) = (RAY_ANGLE_BOUND, RAY_STRETCH_BOUND);
    for (name, across, stretch) in [
        ("f32 + fast march, rays tilted +e1", [a, 0.0], 0.0),
        ("f32 + fast march, rays tilted −e1", [-a, 0.0], 0.0),
        ("f32 + fast march, rays tilted +e2", [0.0, a], 0.0),
        ("f32 + fast march, rays tilted −e2", [0.0, -a], 0.0),
        ("f32 + fast march, rays stretched", [0.0, 0.0], l),
        ("f32 + fast march, rays shrunk", [0.0, 0.0], -l),
    ] {
        list.push(RenderRun {
            name,
            em: GpuEmulation {
                ray: RayPerturbation { across, stretch },
                ..em(Dtype::F64, Arith::F64, Arith::F32Approx)
            },
            stores: VolumeStores::default(),
        });
    }
    list.retain(|r| {
        device.admits(Store {
            dtype: r.em.storage,
            rounding: r.stores.rounding,
        }) && device.admits_filter(r.em.filter8)
    });
    list
}

/// brume's as-stated f64 render of `scene` (point injection; the render budget's reference):
/// linear RGB, row-major pixels ([`crate::smoke::render::GpuEmulation::ORACLE`]).
///
/// # Errors
/// Those of [`crate::smoke::render::render_emulated`].
pub fn render_reference(scene: &Scene) -> Result<Vec<f64>> {
    let img =
        crate::smoke::render::render_emulated(scene, crate::smoke::render::GpuEmulation::ORACLE)?;
    Ok(flat_rgb(&img))
}

/// The render budget's shape (`[height, width, 3]`), its f64 reference (the stated render of
/// the oracle, [`crate::smoke::render::GpuEmulation::ORACLE`], linear RGB in row-major pixel
/// order) and the run of every [`render_run_list`] of the default device, calling `progress`
/// after each render. It is [`render_runs_for`] with `SmokeDevice::default()`.
///
/// # Errors
/// As [`render_runs_for`].
pub fn render_runs(
    scene: &Scene,
    progress: &mut dyn FnMut(),
) -> Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    render_runs_for(scene, &SmokeDevice::default(), progress)
}

/// The render budget of `device` ([`render_run_list`]): shape, f64 reference and runs, calling
/// `progress` after each of the `1 + render_run_list(scene, device).len()` renders.
///
/// # Errors
/// [`SmokeDevice::validate`]'s; those of [`crate::smoke::render::render_emulated_with`]
/// (prefixed with the run's name) and [`Scene::camera`].
pub fn render_runs_for(
    scene: &Scene,
    device: &SmokeDevice,
    progress: &mut dyn FnMut(),
) -> Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    use crate::smoke::render::render_emulated_with;
    device.validate()?;
    let cam = scene.camera()?;
    let shape = vec![cam.height as usize, cam.width as usize, 3];
    let reference = render_reference(scene)
        .map_err(|e| Error::Unsupported(format!("run `f64 oracle`: {e}")))?;
    progress();
    let mut runs = Vec::new();
    for r in render_run_list(scene, device) {
        let img = render_emulated_with(scene, r.em, r.stores)
            .map_err(|e| Error::Unsupported(format!("run `{}`: {e}", r.name)))?;
        runs.push(EmulatedRun {
            name: r.name.into(),
            values: flat_rgb(&img),
        });
        progress();
    }
    Ok((shape, reference, runs))
}
