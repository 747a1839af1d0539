//! The smoke budgets: the occlusion propagation volume (Algorithm 12's sweep, flag-aware as
//! stated) and the stated render (Algorithm 13), each run in emulated GPU storage and
//! arithmetic against the same kernel in f64.
//!
//! - [`opv_runs`]: one light's optical depth at every OPV cell centre
//!   ([`crate::smoke::occlusion_volume_in`]), with the extinction volume and/or the OPV stored
//!   as 16-bit or 32-bit floats ([`OPV_STORAGE_RUNS`]), and the sweep in emulated f32 with and
//!   without fused multiply-add, with FMA and fast division, and f32 + FMA combined with f16 EV
//!   and OPV storage, the thesis' texture format ([`OPV_ARITHMETIC_RUNS`]). Fast `exp`/`rcp` do
//!   not enter the OPV runs (the sweep divides but takes no exponential).
//! - [`render_runs`]: the stated render's radiance at every pixel
//!   ([`crate::smoke::render::render_emulated`]) with f32/f16 EV and OPV storage, the sweep in
//!   emulated f32 with/without FMA, 8-bit fixed-point trilinear filter weights (trilinear
//!   scenes), and those combined (march in f64); the march itself
//!   ([`crate::smoke::render::Prepared::stated_radiance_in`]) in emulated f32 with and without
//!   FMA, with and without the vendor-bound fast `exp`/`rcp`/division; and the thesis'
//!   configuration — f16 EV and OPV, 8-bit weights (trilinear scenes), sweep and march in f32 +
//!   FMA, with and without the fast functions. What stays f64 in the f32 marches is listed at
//!   `stated_radiance_in`: which samples are marched (box clip, empty-space skipping of samples
//!   that read +0), the G-buffer (first hit, normal) and the Phong factor (rounded to f32).

use super::map::EmulatedRun;
use crate::error::{Error, Result};
use crate::grid::Grid3;
use crate::real::{Arith, ArithFn, Dtype, Real};
use crate::smoke::{occlusion_volume_in, Propagation, Scene};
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
     thesis' configuration (f16 textures, 8-bit weights, everything in f32 + FMA)";

/// What the OPV budget measures, in words (budget.json's `quantity`).
pub const OPV_QUANTITY: &str =
    "optical depth to the light at each OPV cell ([nx, ny, nz]), flag-aware as-stated OPV";

/// Which arithmetic the OPV runs emulate, in words (budget.json's `arithmetic`).
pub const OPV_ARITHMETIC: &str = "runs `f32 arithmetic`, `f32 + FMA`, `f32 + FMA + fast division` and `f32 + FMA + f16 EV and OPV`: the sweep in \
     emulated f32 (brume::real::Gpu32, IEEE round to nearest, FMA fused with one \
     rounding, IEEE or fast division); the storage runs: f64 arithmetic";

/// The optical depths to light `light` at `points` by the OPV as stated with `method`, with the
/// EV and the OPV stored in `dtype` ([`occlusion_volume_in`] in f64 arithmetic), read at the
/// cell containing each point. With `Dtype::F64` this is `smoke::optical_depths(…, method)`
/// exactly.
///
/// # Errors
/// Those of [`occlusion_volume_in`], and [`Error::Unsupported`] naming the first point outside
/// the volume's box.
pub fn stored_optical_depths(
    scene: &Scene,
    points: &[DVec3],
    light: usize,
    method: Propagation,
    dtype: Dtype,
) -> Result<Vec<f64>> {
    let opv = occlusion_volume_in::<f64>(scene, light, method, dtype)?;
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

/// The emulated-arithmetic runs of [`opv_runs`]: name, the sweep's arithmetic, EV and OPV
/// storage.
pub const OPV_ARITHMETIC_RUNS: [(&str, Arith, Dtype); 4] = [
    ("f32 arithmetic", Arith::F32, Dtype::F64),
    ("f32 + FMA", Arith::F32Fma, Dtype::F64),
    ("f32 + FMA + fast division", Arith::F32FmaApprox, Dtype::F64),
    ("f32 + FMA + f16 EV and OPV", Arith::F32Fma, Dtype::F16),
];

/// The OPV of light `light` by the flag-aware as-stated sweep ([`occlusion_volume_in`]) in the
/// arithmetic `arith` names ([`Arith::dispatch`]), EV and OPV stored in `storage`.
///
/// # Errors
/// Those of [`occlusion_volume_in`].
pub fn occlusion_volume_as(
    scene: &Scene,
    light: usize,
    storage: Dtype,
    arith: Arith,
) -> Result<Grid3<f64>> {
    struct Opv<'a> {
        scene: &'a Scene,
        light: usize,
        storage: Dtype,
    }
    impl ArithFn for Opv<'_> {
        type Output = Result<Grid3<f64>>;
        fn call<R: Real>(self) -> Self::Output {
            occlusion_volume_in::<R>(self.scene, self.light, Propagation::Stated, self.storage)
        }
    }
    arith.dispatch(Opv {
        scene,
        light,
        storage,
    })
}

/// The OPV budget's shape (the scene's OPV resolution), its f64 reference (the flag-aware
/// as-stated optical depth to light `light` at every OPV cell centre, C-order) and every run of
/// [`OPV_STORAGE_RUNS`] and [`OPV_ARITHMETIC_RUNS`], calling `progress` after each of the
/// `1 + 2 + 4` computations.
///
/// # Errors
/// [`Error::Parameter`] when the scene has no light `light`; those of [`occlusion_volume_in`],
/// prefixed with the run's name for the emulated-arithmetic runs.
pub fn opv_runs(
    scene: &Scene,
    light: usize,
    progress: &mut dyn FnMut(),
) -> Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    scene.light(light)?;
    let dims = scene.volume.occlusion_resolution;
    let points = scene.volume.grid(dims, 0.0).cell_centers();
    let reference = stored_optical_depths(scene, &points, light, Propagation::Stated, Dtype::F64)?;
    progress();
    let mut runs = Vec::new();
    for (name, dt) in OPV_STORAGE_RUNS {
        let values = stored_optical_depths(scene, &points, light, Propagation::Stated, dt)?;
        runs.push(EmulatedRun {
            name: name.into(),
            values,
        });
        progress();
    }
    // emulated GPU arithmetic in the sweep (and, for the last, f16 storage as well)
    let read = |opv: Grid3<f64>| -> Result<Vec<f64>> {
        points
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                crate::smoke::propagate::read_cell(&opv, p).ok_or_else(|| {
                    Error::Unsupported(format!("OPV cell centre {i} = {p} outside the box"))
                })
            })
            .collect()
    };
    for (name, arith, storage) in OPV_ARITHMETIC_RUNS {
        let opv = occlusion_volume_as(scene, light, storage, arith)
            .map_err(|e| Error::Unsupported(format!("emulated run `{name}`: {e}")))?;
        runs.push(EmulatedRun {
            name: name.into(),
            values: read(opv)?,
        });
        progress();
    }
    Ok((dims.to_vec(), reference, runs))
}

/// The emulations of [`render_runs`] for `scene`, by name: storage, sweep and filter-weight
/// runs (march in f64), the march in each emulated arithmetic, and the thesis' configuration
/// with and without the fast functions. The 8-bit filter-weight runs only for a trilinear scene.
pub fn render_emulations(scene: &Scene) -> Vec<(&'static str, crate::smoke::render::GpuEmulation)> {
    use crate::real::Arith;
    use crate::smoke::render::GpuEmulation;
    let em = |storage, sweep, filter8, march| GpuEmulation {
        storage,
        sweep,
        filter8,
        march,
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

/// The render budget's shape (`[height, width, 3]`), its f64 reference (the stated render of
/// the oracle, [`crate::smoke::render::GpuEmulation::ORACLE`], linear RGB in row-major pixel
/// order) and the run of every [`render_emulations`], calling `progress` after each of the
/// `1 + render_emulations(scene).len()` renders.
///
/// # Errors
/// Those of [`crate::smoke::render::render_emulated`] (prefixed with the run's name) and
/// [`Scene::camera`].
pub fn render_runs(
    scene: &Scene,
    progress: &mut dyn FnMut(),
) -> Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    use crate::smoke::render::{render_emulated, GpuEmulation};
    let flat = |em: GpuEmulation, name: &str| -> Result<Vec<f64>> {
        let img = render_emulated(scene, em)
            .map_err(|e| Error::Unsupported(format!("run `{name}`: {e}")))?;
        Ok(flat_rgb(&img))
    };
    let cam = scene.camera()?;
    let shape = vec![cam.height as usize, cam.width as usize, 3];
    let reference = flat(GpuEmulation::ORACLE, "f64 oracle")?;
    progress();
    let mut runs = Vec::new();
    for (name, e) in render_emulations(scene) {
        runs.push(EmulatedRun {
            name: name.into(),
            values: flat(e, name)?,
        });
        progress();
    }
    Ok((shape, reference, runs))
}
