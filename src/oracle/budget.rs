//! Error budgets: the error a faithful GPU implementation should expect, measured by running an
//! as-stated kernel in emulated GPU arithmetic ([`crate::real::Gpu32`], f16 storage, hardware
//! filtering) against the same kernel in f64.
//!
//! The per-element tolerance map is
//! `map_i = safety × max(max over runs |emulated_i − f64_i|, rel_floor·|f64_i|)`, so `brume diff
//! --budget MAP` accepts a GPU output that errs no more than the worst emulated configuration
//! (times the safety factor) at every element. `rel_floor` is the largest relative L2 error
//! (‖emulated − f64‖₂/‖f64‖₂) among the runs: the per-element maximum alone is luck where
//! every run happens to round exactly (measured: an f32 configuration the smoke budget does not
//! run, no FMA with fast division, exceeded it at 2 of 32 768 OPV cells of fig. 12.4, by 1.2×
//! and 1.3×, both where the f16 runs rounded to the exact value); the floor gives every element
//! the typical relative error of the worst configuration.

use super::metrics::{compare, Metrics, Tolerance};
use crate::error::{Error, Result};
use crate::fog::render::optical_depths;
use crate::fog::{Integrator, IntegratorOptions, Layered, PatchEval, PatchSource, Ray, Scene};
use crate::io::Dtype;
use crate::real::{Gpu32, Real};
use serde::Serialize;

/// One emulated run of a kernel: its configuration's name and its outputs.
#[derive(Clone, Debug)]
pub struct EmulatedRun {
    pub name: String,
    pub values: Vec<f64>,
}

/// A measured budget.
#[derive(Clone, Debug, Serialize)]
pub struct Budget {
    /// Safety factor applied to the map.
    pub safety: f64,
    /// The relative floor (the largest relative L2 error among the runs; 0 without runs).
    pub rel_floor: f64,
    /// Per-element tolerance (same layout as the outputs).
    #[serde(skip)]
    pub map: Vec<f64>,
    /// Each configuration's metrics against the f64 run.
    pub runs: Vec<(String, Metrics)>,
}

/// Builds the budget of `runs` against the f64 `reference`, C-order over `shape`. Runs whose
/// length differs from the reference's are a caller error.
pub fn measure(reference: &[f64], shape: &[usize], runs: &[EmulatedRun], safety: f64) -> Budget {
    let mut map = vec![0.0f64; reference.len()];
    let mut out = Vec::with_capacity(runs.len());
    for r in runs {
        assert_eq!(
            r.values.len(),
            reference.len(),
            "budget: run {} has the wrong length",
            r.name
        );
        for (m, (&v, &b)) in map.iter_mut().zip(r.values.iter().zip(reference)) {
            let d = (v - b).abs();
            *m = if d.is_nan() { f64::INFINITY } else { m.max(d) };
        }
        out.push((
            r.name.clone(),
            compare(&r.values, reference, shape, &Tolerance::default(), None),
        ));
    }
    let rel_floor = out.iter().filter_map(|(_, m)| m.rel_l2).fold(0.0, f64::max);
    for (m, &b) in map.iter_mut().zip(reference) {
        *m = safety * m.max(rel_floor * b.abs());
    }
    Budget {
        safety,
        rel_floor,
        map,
        runs: out,
    }
}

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
pub fn thesis_fog_run<R: Real>(
    scene: &Scene,
    rays: &[Ray],
    storage: FogStorage,
) -> Result<Vec<f64>> {
    let opts = IntegratorOptions::default();
    let Integrator::LayeredStated(lo, PatchSource::Build(n)) = Integrator::parse("thesis", &opts)? else {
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
            for c in layer.coefs.iter_mut() {
                *c = storage.coefficients.round(*c);
            }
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

type FogRunFn = fn(&Scene, &[Ray], FogStorage) -> Result<Vec<f64>>;

/// The emulated runs of [`thesis_fog`]: name, storage, arithmetic.
pub const THESIS_FOG_RUNS: [(&str, FogStorage, FogRunFn); 9] = [
    (
        "f16 patch table",
        FogStorage {
            table: Dtype::F16,
            coefficients: Dtype::F64,
        },
        thesis_fog_run::<f64>,
    ),
    (
        "f16 coefficients",
        FogStorage {
            table: Dtype::F32,
            coefficients: Dtype::F16,
        },
        thesis_fog_run::<f64>,
    ),
    (
        "f16 patch table + f16 coefficients",
        FogStorage::F16,
        thesis_fog_run::<f64>,
    ),
    (
        "f32 arithmetic",
        FogStorage::ORACLE,
        thesis_fog_run::<Gpu32<false, false>>,
    ),
    (
        "f32 + FMA",
        FogStorage::ORACLE,
        thesis_fog_run::<Gpu32<true, false>>,
    ),
    (
        "f32 + fast exp/rcp/division",
        FogStorage::ORACLE,
        thesis_fog_run::<Gpu32<false, true>>,
    ),
    (
        "f32 + FMA + fast exp/rcp/division",
        FogStorage::ORACLE,
        thesis_fog_run::<Gpu32<true, true>>,
    ),
    (
        "f32 + FMA + f16 table and coefficients",
        FogStorage::F16,
        thesis_fog_run::<Gpu32<true, false>>,
    ),
    (
        "f32 + FMA + fast exp/rcp/division + f16 table and coefficients",
        FogStorage::F16,
        thesis_fog_run::<Gpu32<true, true>>,
    ),
];

/// The f64 reference (`thesis` integrator, [`FogStorage::ORACLE`]) and every run of
/// [`THESIS_FOG_RUNS`], calling `progress` after each of the `1 + THESIS_FOG_RUNS.len()`
/// computations.
pub fn thesis_fog_runs(
    scene: &Scene,
    rays: &[Ray],
    progress: &mut dyn FnMut(),
) -> Result<(Vec<f64>, Vec<EmulatedRun>)> {
    let reference = thesis_fog_run::<f64>(scene, rays, FogStorage::ORACLE)?;
    progress();
    let mut runs = Vec::with_capacity(THESIS_FOG_RUNS.len());
    for (name, storage, run) in THESIS_FOG_RUNS {
        runs.push(EmulatedRun {
            name: name.into(),
            values: run(scene, rays, storage)?,
        });
        progress();
    }
    Ok((reference, runs))
}

/// The error budget of a faithful GPU port of the `thesis` fog integrator on `rays`: the f64
/// optical depths (the as-stated method, what a port is diffed against) and the budget measured
/// from [`THESIS_FOG_RUNS`] with `safety` ([`measure`]). Use as
/// `compare(gpu, &reference, &[rays.len()], &tol, Some(&budget.map))`.
pub fn thesis_fog(scene: &Scene, rays: &[Ray], safety: f64) -> Result<(Vec<f64>, Budget)> {
    let (reference, runs) = thesis_fog_runs(scene, rays, &mut || {})?;
    let b = measure(&reference, &[rays.len()], &runs, safety);
    Ok((reference, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_is_the_scaled_worst_run() {
        let reference = [1.0, 2.0, 3.0];
        let runs = [
            EmulatedRun {
                name: "a".into(),
                values: vec![1.5, 2.0, 2.0],
            },
            EmulatedRun {
                name: "b".into(),
                values: vec![1.0, 2.25, 3.5],
            },
        ];
        let b = measure(&reference, &[3], &runs, 2.0);
        // relative L2: a = √(0.25 + 0 + 1)/√14, b = √(0 + 0.0625 + 0.25)/√14; the floor is a's
        let floor = (1.25f64 / 14.0).sqrt();
        assert_eq!(b.rel_floor, floor);
        // worst |Δ| per element: 0.5, 0.25, 1.0; floor·|ref|: 0.299, 0.598, 0.896
        assert_eq!(b.map, vec![1.0, 2.0 * (floor * 2.0), 2.0]);
        assert_eq!(b.runs[0].1.max_abs, Some(1.0));
        assert_eq!(b.runs[1].1.max_abs_index, vec![2]);
        // a diff against the reference with this map is within tolerance for both runs
        for r in &runs {
            assert!(
                compare(
                    &r.values,
                    &reference,
                    &[3],
                    &Tolerance::default(),
                    Some(&b.map)
                )
                .within_tolerance
            );
        }
    }
}
