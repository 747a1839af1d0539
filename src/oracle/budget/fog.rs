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
//!
//! The device runs ([`FogPort`], [`fog_port_runs`]) model a shader that does everything in
//! f32 ([`crate::fog::Layered::walk_device_in`]: also the fog interval, the DDA's choice of
//! cells and the texel snapping), unfused (two roundings per `a·b + c`, as Mesa's lavapipe
//! computes) or fused, with IEEE or vendor-bound fast `exp`/division, with the storage the
//! port declares ([`FogPort::storage`]) or, undeclared, every storage combination (the
//! superset). Without a declaration the runs are [`THESIS_FOG_RUNS`] followed by
//! [`FOG_DEVICE_RUNS`] and the biased-`exp` runs ([`FogArith`]) of f32 and f16 storage; with
//! one, the storage-only f64 run, the four device arithmetics and the two biased-`exp` runs of
//! that storage only, so that a port declaring f32 storage gets a budget at f32's level.

use super::map::{measure, Budget, EmulatedRun};
use crate::error::{Error, Result};
use crate::fog::render::optical_depths;
use crate::fog::{
    Integrator, IntegratorKind, Layered, LayeredOptions, PatchEval, PatchSource, Ray, Scene,
};
use crate::real::{Arith, ArithFn, Dtype, Real};

/// What the fog budget measures, in words (budget.json's `quantity`).
pub const THESIS_FOG_QUANTITY: &str =
    "optical depth of each camera ray (row-major pixels), thesis integrator";

/// Which arithmetic the fog runs emulate, in words (budget.json's `arithmetic`).
pub const THESIS_FOG_ARITHMETIC: &str =
    "runs `f32 …`: the traversal (Algorithm 9) in emulated f32 (brume::real::Gpu32, IEEE \
     round to nearest, FMA fused with one rounding, fast exp/rcp/division within the \
     vendors' documented ulp bounds), the DDA's cell choice and the texel snapping in \
     f64; runs `device …`: the same arithmetics with the fog interval, the DDA's cell \
     choice and the texel snapping in f32 too (unfused: two roundings per a·b + c); the \
     storage-only runs: f64 arithmetic";

/// What the fog budget measures for given rays (`brume budget --rays`), in words.
pub const FOG_RAYS_QUANTITY: &str =
    "optical depth of each given ray (the rows of the K×7 rays file), thesis integrator";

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

impl FogStorage {
    /// Short words for run names: `f16 table, f32 coefficients`.
    pub fn describe(&self) -> String {
        let w = |d: Dtype| match d {
            Dtype::F16 => "f16",
            Dtype::F32 => "f32",
            Dtype::F64 => "f64",
        };
        format!(
            "{} table, {} coefficients",
            w(self.table),
            w(self.coefficients)
        )
    }
}

/// The `thesis` fog integrator as a port runs it, for its budget: the layered options it uses
/// (eq. 8.11's form, eq. 8.19's culling, the slab), the patch table's samples per cell axis,
/// and the storage it declares (`None`: undeclared, the budget covers every storage).
#[derive(Clone, Debug, PartialEq)]
pub struct FogPort {
    pub options: LayeredOptions,
    pub patch_n: usize,
    pub storage: Option<FogStorage>,
}

impl FogPort {
    /// The `thesis` integrator's defaults (n = 8, eq. 8.11 fixed form, no culling, the scene's
    /// slab), storage undeclared: the port `brume budget` assumes without options.
    ///
    /// # Errors
    /// [`Error::Unsupported`] if the `thesis` integrator's defaults no longer build the table
    /// in memory.
    pub fn thesis() -> Result<FogPort> {
        let Integrator::LayeredStated(options, PatchSource::Build(patch_n)) =
            Integrator::with_defaults(IntegratorKind::LayeredStated)?
        else {
            return Err(Error::Unsupported(
                "the thesis integrator's default options changed; expected an in-memory table"
                    .into(),
            ));
        };
        Ok(FogPort {
            options,
            patch_n,
            storage: None,
        })
    }

    /// The emulated runs of this port's budget: name, storage, arithmetic, and whether the
    /// traversal is the device's ([`Layered::walk_device_in`]) or [`Layered::walk_in`]'s.
    /// Undeclared storage: [`THESIS_FOG_RUNS`], [`FOG_DEVICE_RUNS`], then the device traversal
    /// with `exp` biased up and down ([`FogArith::ExpUp`], [`FogArith::ExpDown`]) for f32 and
    /// for f16 storage. Declared storage `s`: the f64 run with storage `s` (unless `s` stores the
    /// table in f32 and the coefficients in f64, which is the reference itself), then the device
    /// traversal in each of the four f32 arithmetics and the two biased-`exp` ones, storage `s`.
    pub fn runs(&self) -> Vec<(String, FogStorage, FogArith, bool)> {
        let m = FogArith::Model;
        let biased = |s: FogStorage| {
            [FogArith::ExpUp, FogArith::ExpDown].map(|a| (a.run_name(s), s, a, true))
        };
        match self.storage {
            None => THESIS_FOG_RUNS
                .iter()
                .map(|&(n, s, a)| (n.to_string(), s, m(a), false))
                .chain(
                    FOG_DEVICE_RUNS
                        .iter()
                        .map(|&(s, a)| (m(a).run_name(s), s, m(a), true)),
                )
                .chain(biased(FogStorage {
                    table: Dtype::F32,
                    coefficients: Dtype::F32,
                }))
                .chain(biased(FogStorage::F16))
                .collect(),
            Some(s) => {
                let mut v = Vec::new();
                if s.table == Dtype::F16 || s.coefficients != Dtype::F64 {
                    v.push((
                        format!("storage only: {} (f64 arithmetic)", s.describe()),
                        s,
                        m(Arith::F64),
                        false,
                    ));
                }
                for a in [
                    Arith::F32,
                    Arith::F32Fma,
                    Arith::F32Approx,
                    Arith::F32FmaApprox,
                ] {
                    v.push((m(a).run_name(s), s, m(a), true));
                }
                v.extend(biased(s));
                v
            }
        }
    }
}

/// The arithmetic of one fog budget run: one of [`Arith`]'s models, or unfused f32 whose `exp`
/// errs by its whole bound upwards or downwards ([`crate::real::Gpu32ExpBiased`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FogArith {
    Model(Arith),
    ExpUp,
    ExpDown,
}

impl FogArith {
    fn run_name(self, s: FogStorage) -> String {
        let arith = match self {
            FogArith::Model(Arith::F64) => "f64",
            FogArith::Model(Arith::F32) => "f32 unfused",
            FogArith::Model(Arith::F32Fma) => "f32 + FMA",
            FogArith::Model(Arith::F32Approx) => "f32 unfused + fast exp/rcp/division",
            FogArith::Model(Arith::F32FmaApprox) => "f32 + FMA + fast exp/rcp/division",
            FogArith::ExpUp => "f32 unfused, exp biased up by its bound",
            FogArith::ExpDown => "f32 unfused, exp biased down by its bound",
        };
        format!("device {arith}, {}", s.describe())
    }
}

/// The device runs an undeclared budget adds to [`THESIS_FOG_RUNS`]
/// ([`Layered::walk_device_in`]): each storage combination of f16/f32 table and coefficients
/// in unfused f32 and in f32 + FMA + fast functions, and the f32 storage also with FMA alone
/// and fast functions alone.
pub const FOG_DEVICE_RUNS: [(FogStorage, Arith); 10] = {
    const fn st(table: Dtype, coefficients: Dtype) -> FogStorage {
        FogStorage {
            table,
            coefficients,
        }
    }
    let f32s = st(Dtype::F32, Dtype::F32);
    [
        (f32s, Arith::F32),
        (f32s, Arith::F32Fma),
        (f32s, Arith::F32Approx),
        (f32s, Arith::F32FmaApprox),
        (st(Dtype::F16, Dtype::F32), Arith::F32),
        (st(Dtype::F16, Dtype::F32), Arith::F32FmaApprox),
        (st(Dtype::F32, Dtype::F16), Arith::F32),
        (st(Dtype::F32, Dtype::F16), Arith::F32FmaApprox),
        (FogStorage::F16, Arith::F32),
        (FogStorage::F16, Arith::F32FmaApprox),
    ]
};

/// Optical depths of `rays` by the `thesis` integrator with `port`'s options (its storage
/// field ignored) and the f32 `table` (built for the scene's basis with `port.patch_n`
/// samples), the table and coefficients stored as `storage`, the traversal in arithmetic `R`:
/// [`Layered::walk_device_in`] when `device`, else [`Layered::walk_in`]. Parallel over rays,
/// bit-identical for any thread count.
///
/// # Errors
/// Those of [`Layered::new`].
pub fn fog_port_run_in<R: Real>(
    scene: &Scene,
    rays: &[Ray],
    port: &FogPort,
    table: &crate::patch::PatchTable,
    storage: FogStorage,
    device: bool,
) -> Result<Vec<f64>> {
    let table = table.rounded(storage.table);
    let sc = &*stored_coefficients(scene, storage);
    let lo = &port.options;
    let layered = Layered::new(
        &sc.fog,
        PatchEval::Table(std::sync::Arc::new(table)),
        lo.vertical,
        lo.culling,
        lo.slab_for(sc),
        lo.stop_transmittance,
    )?;
    Ok(if device {
        optical_depths(rays, &layered.in_device_arithmetic::<R>())
    } else {
        optical_depths(rays, &layered.in_arithmetic::<R>())
    })
}

/// The f64 reference of `port` (its options, [`FogStorage::ORACLE`], [`Layered::walk`]: what a
/// port is diffed against) and every run of [`FogPort::runs`], calling `progress` after each of
/// the `1 + port.runs().len()` computations.
///
/// # Errors
/// Those of the scene's B-spline, the patch table's build and [`Layered::new`].
pub fn fog_port_runs(
    scene: &Scene,
    rays: &[Ray],
    port: &FogPort,
    progress: &mut dyn FnMut(),
) -> Result<(Vec<f64>, Vec<EmulatedRun>)> {
    let bs = crate::bspline::BSpline::new(scene.fog.order)?;
    let table = crate::patch::PatchTable::build(&bs, port.patch_n)?;
    let reference = fog_port_run_in::<f64>(scene, rays, port, &table, FogStorage::ORACLE, false)?;
    progress();
    let mut runs = Vec::new();
    for (name, storage, arith, device) in port.runs() {
        struct Run<'a> {
            scene: &'a Scene,
            rays: &'a [Ray],
            port: &'a FogPort,
            table: &'a crate::patch::PatchTable,
            storage: FogStorage,
            device: bool,
        }
        impl ArithFn for Run<'_> {
            type Output = Result<Vec<f64>>;
            fn call<R: Real>(self) -> Result<Vec<f64>> {
                fog_port_run_in::<R>(
                    self.scene,
                    self.rays,
                    self.port,
                    self.table,
                    self.storage,
                    self.device,
                )
            }
        }
        let run = Run {
            scene,
            rays,
            port,
            table: &table,
            storage,
            device,
        };
        use crate::real::Gpu32ExpBiased;
        let values = match arith {
            FogArith::Model(a) => a.dispatch(run)?,
            FogArith::ExpUp => run.call::<Gpu32ExpBiased<false, true>>()?,
            FogArith::ExpDown => run.call::<Gpu32ExpBiased<false, false>>()?,
        };
        runs.push(EmulatedRun { name, values });
        progress();
    }
    Ok((reference, runs))
}

/// The part of a declared port's budget its runs cannot sample: where each level's walk starts
/// and ends. A port computes the ends of its walks (the fog's box ∩ slab, the level's grid, the
/// culling distance) in f32 in its own way, so its first and last segment per level may be
/// longer or shorter than any run's by about an f32 ulp of `t`, which changes the optical
/// depth by the cell's mean extinction times that shift: the runs' own shifts are comparable in
/// size but not in sign, and on a ray that only grazes the fog (one short segment) that term is
/// the whole error. Per ray: `Σ_levels (ρ̄_first·|t_first| + ρ̄_last·|t_last|)·2⁻²²` (two f32
/// ulps of each end parameter; `ρ̄ = value/(t_exit − t_enter)` of the f64 walk's first and last
/// non-empty cell of the level). A first-order estimate, not a bound.
///
/// # Errors
/// Those of [`fog_port_run_in`].
pub fn fog_walk_end_floor(scene: &Scene, rays: &[Ray], port: &FogPort) -> Result<Vec<f64>> {
    let bs = crate::bspline::BSpline::new(scene.fog.order)?;
    let table = crate::patch::PatchTable::build(&bs, port.patch_n)?;
    let lo = &port.options;
    let layered = Layered::new(
        &scene.fog,
        PatchEval::Table(std::sync::Arc::new(table)),
        lo.vertical,
        lo.culling,
        lo.slab_for(scene),
        lo.stop_transmittance,
    )?;
    use rayon::prelude::*;
    Ok(rays
        .par_iter()
        .map(|ray| {
            // per level: (first ρ̄·|t_enter|, last ρ̄·|t_exit|)
            let mut ends: Vec<(usize, f64, f64)> = Vec::new();
            layered.walk(ray, |level, _, ta, tb, v| {
                if !(tb > ta) || !tb.is_finite() {
                    return;
                }
                let rho = (v / (tb - ta)).abs();
                match ends.last_mut() {
                    Some(e) if e.0 == level => e.2 = rho * tb.abs(),
                    _ => ends.push((level, rho * ta.abs(), rho * tb.abs())),
                }
            });
            ends.iter().map(|e| e.1 + e.2).sum::<f64>() * 2f64.powi(-22)
        })
        .collect())
}

/// The error budget of a faithful GPU port `port` of the `thesis` fog integrator on `rays`: the
/// f64 optical depths and the budget measured from [`fog_port_runs`] with `safety`
/// ([`measure`]); for a declared storage the map is then raised to the walk-end floor
/// ([`fog_walk_end_floor`], [`apply_floor`]). Use as `compare(gpu, &reference,
/// &[rays.len()], &tol, Some(&budget.map))`.
///
/// # Errors
/// Those of [`fog_port_runs`] and [`measure`] (an infinite budget is refused).
pub fn fog_port_budget(
    scene: &Scene,
    rays: &[Ray],
    port: &FogPort,
    safety: f64,
) -> Result<(Vec<f64>, Budget)> {
    let (reference, runs) = fog_port_runs(scene, rays, port, &mut || {})?;
    let mut b = measure(&reference, &[rays.len()], &runs, safety)?;
    if port.storage.is_some() {
        apply_floor(&mut b, &fog_walk_end_floor(scene, rays, port)?);
    }
    Ok((reference, b))
}

/// Raises every element of `budget`'s map to at least `safety × floor` (the declared ports'
/// [`fog_walk_end_floor`]).
///
/// # Panics
/// If `floor`'s length differs from the map's.
pub fn apply_floor(budget: &mut Budget, floor: &[f64]) {
    assert_eq!(floor.len(), budget.map.len(), "floor and map lengths");
    for (m, f) in budget.map.iter_mut().zip(floor) {
        *m = m.max(budget.safety * f);
    }
}

/// Optical depths of `rays` by the `thesis` fog integrator (Algorithm 9, default options: n = 8
/// patch table built in memory, eq. 8.11 fixed form, no culling, the scene's slab) with its
/// textures stored as `storage` and its traversal computed in arithmetic `R`
/// ([`crate::fog::Layered::walk_in`]). `thesis_fog_run_in::<f64>(…, FogStorage::ORACLE)` is
/// `fog::optical_depth` with the `thesis` integrator, bit for bit. Parallel over rays,
/// bit-identical for any thread count.
///
/// # Errors
/// Those of the scene's B-spline, the patch table's build and [`Layered::new`];
/// [`Error::Unsupported`] if the `thesis` integrator's defaults no longer build the table in
/// memory.
pub fn thesis_fog_run_in<R: Real>(
    scene: &Scene,
    rays: &[Ray],
    storage: FogStorage,
) -> Result<Vec<f64>> {
    let port = FogPort::thesis()?;
    let bs = crate::bspline::BSpline::new(scene.fog.order)?;
    let table = crate::patch::PatchTable::build(&bs, port.patch_n)?;
    fog_port_run_in::<R>(scene, rays, &port, &table, storage, false)
}

/// [`thesis_fog_run_in`] in the arithmetic `arith` names ([`Arith::dispatch`]).
///
/// # Errors
/// Those of [`thesis_fog_run_in`].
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
            thesis_fog_run_in::<R>(self.scene, self.rays, self.storage)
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

/// The f64 reference (`thesis` integrator, [`FogStorage::ORACLE`]) and every run of the
/// undeclared default port ([`FogPort::thesis`], [`FogPort::runs`]: [`THESIS_FOG_RUNS`], then
/// the device runs), calling `progress` after each of the `1 + FogPort::thesis()?.runs().len()`
/// computations: [`fog_port_runs`] of [`FogPort::thesis`].
///
/// # Errors
/// Those of [`FogPort::thesis`] and [`fog_port_runs`].
pub fn thesis_fog_runs(
    scene: &Scene,
    rays: &[Ray],
    progress: &mut dyn FnMut(),
) -> Result<(Vec<f64>, Vec<EmulatedRun>)> {
    fog_port_runs(scene, rays, &FogPort::thesis()?, progress)
}

/// The error budget of a faithful GPU port of the `thesis` fog integrator on `rays`: the f64
/// optical depths (the as-stated method, what a port is diffed against) and the budget measured
/// from [`thesis_fog_runs`] with `safety` ([`measure`]). Use as
/// `compare(gpu, &reference, &[rays.len()], &tol, Some(&budget.map))`.
///
/// # Errors
/// Those of [`thesis_fog_run_in`] and [`measure`] (an infinite budget is refused).
pub fn thesis_fog(scene: &Scene, rays: &[Ray], safety: f64) -> Result<(Vec<f64>, Budget)> {
    let (reference, runs) = thesis_fog_runs(scene, rays, &mut || {})?;
    let b = measure(&reference, &[rays.len()], &runs, safety)?;
    Ok((reference, b))
}

/// `scene` with its coefficient layers stored as `storage.coefficients` (round to nearest
/// even); the scene itself, not a copy, for f64 storage.
fn stored_coefficients(scene: &Scene, storage: FogStorage) -> std::borrow::Cow<'_, Scene> {
    if storage.coefficients == Dtype::F64 {
        return std::borrow::Cow::Borrowed(scene);
    }
    let mut sc = scene.clone();
    for layer in sc.fog.layers.iter_mut() {
        storage.coefficients.round_all(&mut layer.coefs);
    }
    std::borrow::Cow::Owned(sc)
}
