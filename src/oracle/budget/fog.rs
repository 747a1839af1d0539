//! The fog budget: the `thesis` integrator (Algorithm 9, n = 8 patch table, eq. 8.11 fixed
//! form) over a set of rays, with (a) the patch table and/or the coefficient layers stored as
//! 16-bit floats (round to nearest even; the table is held in f32 otherwise), the traversal in
//! f64; (b) the traversal's arithmetic in emulated GPU f32 ([`crate::fog::Layered::walk_in`]
//! with [`crate::real::Gpu32`]): IEEE f32, with and without fused multiply-add, with and
//! without the vendor-bound fast `exp`/`rcp`/division, and f32 + FMA (± fast functions)
//! combined with the thesis' f16 table and coefficients. What stays f64 in the f32 runs is
//! listed at `walk_in`: the DDA's choice of cells (its crossing times are recomputed in f32)
//! and the table's texel snapping on the f32 coordinates. The table lookup is a nearest-texel
//! fetch, which has no filter weights.

use super::map::{measure, Budget, EmulatedRun};
use crate::error::{Error, Result};
use crate::fog::render::optical_depths;
use crate::fog::{Integrator, IntegratorKind, Layered, PatchEval, PatchSource, Ray, Scene};
use crate::real::{Arith, ArithFn, Dtype, Real};

/// What the fog budget measures, in words (budget.json's `quantity`).
pub const THESIS_FOG_QUANTITY: &str =
    "optical depth of each camera ray (row-major pixels), thesis integrator";

/// Which arithmetic the fog runs emulate, in words (budget.json's `arithmetic`).
pub const THESIS_FOG_ARITHMETIC: &str =
    "runs `f32 …`: the traversal (Algorithm 9) in emulated f32 (brume::real::Gpu32, IEEE \
     round to nearest, FMA fused with one rounding, fast exp/rcp/division within the \
     vendors' documented ulp bounds), the DDA's cell choice and the texel snapping in \
     f64; the storage-only runs: f64 arithmetic";

/// Storage precision of the `thesis` fog integrator's textures: the patch table (held in f32
/// unless rounded to f16: `F32` and `F64` are the same) and the coefficient layers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FogStorage {
    pub table: Dtype,
    pub coefficients: Dtype,
}

impl FogStorage {
    /// The oracle's storage: f32 table, f64 coefficients.
    pub const ORACLE: FogStorage = FogStorage {
        table: Dtype::F32,
        coefficients: Dtype::F64,
    };
    /// The thesis' storage: 16-bit floats throughout.
    pub const F16: FogStorage = FogStorage {
        table: Dtype::F16,
        coefficients: Dtype::F16,
    };
}

/// Optical depths of `rays` by the `thesis` fog integrator (Algorithm 9, default options: n = 8
/// patch table built in memory, eq. 8.11 fixed form, no culling, the scene's slab) with its
/// textures stored as `storage` and its traversal computed in arithmetic `R`
/// ([`crate::fog::Layered::walk_in`]). `thesis_fog_run::<f64>(…, FogStorage::ORACLE)` is
/// `fog::optical_depth` with the `thesis` integrator, bit for bit. Parallel over rays,
/// bit-identical for any thread count.
///
/// # Errors
/// Those of the scene's B-spline, the patch table's build and [`Layered::new`];
/// [`Error::Unsupported`] if the `thesis` integrator's defaults no longer build the table in
/// memory.
pub fn thesis_fog_run<R: Real>(
    scene: &Scene,
    rays: &[Ray],
    storage: FogStorage,
) -> Result<Vec<f64>> {
    let Integrator::LayeredStated(lo, PatchSource::Build(n)) =
        Integrator::with_defaults(IntegratorKind::LayeredStated)?
    else {
        return Err(Error::Unsupported(
            "the thesis integrator's default options changed; expected an in-memory table".into(),
        ));
    };
    let bs = crate::bspline::BSpline::new(scene.fog.order)?;
    let table = crate::patch::PatchTable::build(&bs, n)?.rounded(storage.table);
    let mut sc;
    let sc = if storage.coefficients == Dtype::F64 {
        scene
    } else {
        sc = scene.clone();
        for layer in sc.fog.layers.iter_mut() {
            storage.coefficients.round_all(&mut layer.coefs);
        }
        &sc
    };
    let layered = Layered::new(
        &sc.fog,
        PatchEval::Table(std::sync::Arc::new(table)),
        lo.vertical,
        lo.culling,
        lo.slab_for(sc),
        lo.stop_transmittance,
    )?;
    Ok(optical_depths(rays, &layered.in_arithmetic::<R>()))
}

/// [`thesis_fog_run`] in the arithmetic `arith` names ([`Arith::dispatch`]).
///
/// # Errors
/// Those of [`thesis_fog_run`].
pub fn thesis_fog_run_as(
    scene: &Scene,
    rays: &[Ray],
    storage: FogStorage,
    arith: Arith,
) -> Result<Vec<f64>> {
    struct Run<'a> {
        scene: &'a Scene,
        rays: &'a [Ray],
        storage: FogStorage,
    }
    impl ArithFn for Run<'_> {
        type Output = Result<Vec<f64>>;
        fn call<R: Real>(self) -> Result<Vec<f64>> {
            thesis_fog_run::<R>(self.scene, self.rays, self.storage)
        }
    }
    arith.dispatch(Run {
        scene,
        rays,
        storage,
    })
}

/// The emulated runs of [`thesis_fog`]: name, storage, arithmetic.
pub const THESIS_FOG_RUNS: [(&str, FogStorage, Arith); 9] = [
    (
        "f16 patch table",
        FogStorage {
            table: Dtype::F16,
            coefficients: Dtype::F64,
        },
        Arith::F64,
    ),
    (
        "f16 coefficients",
        FogStorage {
            table: Dtype::F32,
            coefficients: Dtype::F16,
        },
        Arith::F64,
    ),
    (
        "f16 patch table + f16 coefficients",
        FogStorage::F16,
        Arith::F64,
    ),
    ("f32 arithmetic", FogStorage::ORACLE, Arith::F32),
    ("f32 + FMA", FogStorage::ORACLE, Arith::F32Fma),
    (
        "f32 + fast exp/rcp/division",
        FogStorage::ORACLE,
        Arith::F32Approx,
    ),
    (
        "f32 + FMA + fast exp/rcp/division",
        FogStorage::ORACLE,
        Arith::F32FmaApprox,
    ),
    (
        "f32 + FMA + f16 table and coefficients",
        FogStorage::F16,
        Arith::F32Fma,
    ),
    (
        "f32 + FMA + fast exp/rcp/division + f16 table and coefficients",
        FogStorage::F16,
        Arith::F32FmaApprox,
    ),
];

/// The f64 reference (`thesis` integrator, [`FogStorage::ORACLE`]) and every run of
/// [`THESIS_FOG_RUNS`], calling `progress` after each of the `1 + THESIS_FOG_RUNS.len()`
/// computations.
///
/// # Errors
/// Those of [`thesis_fog_run`].
pub fn thesis_fog_runs(
    scene: &Scene,
    rays: &[Ray],
    progress: &mut dyn FnMut(),
) -> Result<(Vec<f64>, Vec<EmulatedRun>)> {
    let reference = thesis_fog_run::<f64>(scene, rays, FogStorage::ORACLE)?;
    progress();
    let mut runs = Vec::with_capacity(THESIS_FOG_RUNS.len());
    for (name, storage, arith) in THESIS_FOG_RUNS {
        runs.push(EmulatedRun {
            name: name.into(),
            values: thesis_fog_run_as(scene, rays, storage, arith)?,
        });
        progress();
    }
    Ok((reference, runs))
}

/// The error budget of a faithful GPU port of the `thesis` fog integrator on `rays`: the f64
/// optical depths (the as-stated method, what a port is diffed against) and the budget measured
/// from [`THESIS_FOG_RUNS`] with `safety` ([`measure`]). Use as
/// `compare(gpu, &reference, &[rays.len()], &tol, Some(&budget.map))`.
///
/// # Errors
/// Those of [`thesis_fog_run`] and [`measure`] (an infinite budget is refused).
pub fn thesis_fog(scene: &Scene, rays: &[Ray], safety: f64) -> Result<(Vec<f64>, Budget)> {
    let (reference, runs) = thesis_fog_runs(scene, rays, &mut || {})?;
    let b = measure(&reference, &[rays.len()], &runs, safety)?;
    Ok((reference, b))
}
