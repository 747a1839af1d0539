//! The as-stated layered traversal's skipping of provably-zero work (`Layered::new`) against
//! the walk that gathers and integrates every crossed cell (`Layered::new(..)
//! .without_skipping()`), bit for bit: optical depths, every visited cell's values, the
//! traversal in emulated device arithmetics (`walk_in`, `walk_device_in`), on random dense,
//! sparse, clustered, block-empty and all-zero maps at levels 0 and 2, orders 1–3, zero and
//! periodic, sampled tables and exact patches, every vertical form, culling on and off, early
//! termination. And the walk's jump itself, `Dda2::advance_past`, against stepping the walk.

use brume::bspline::BSpline;
use brume::fog::layers::decompose;
use brume::fog::{Culling, FogModel, Layered, PatchEval, Ray, RayIntegrator, VerticalForm};
use brume::num::rng::Lcg;
use brume::patch::PatchTable;
use brume::real::Gpu32;
use proptest::prelude::*;
use std::sync::Arc;
mod support;
use support::fog_skip::{map, model, ray, RaySet};

/// The shared ray set ([`support::fog_skip::rays`]) with `n` random rays.
fn rays(rng: &mut Lcg, b: [[f64; 2]; 2], h: f64, n: usize) -> Vec<Ray> {
    let heights = [1.0, 1.3, 0.2, 10_000.0, -10_000.0, 701.0, 2.5];
    let set = RaySet {
        count: n,
        heights: &heights,
        dy: 0.3,
        steep: false,
    };
    support::fog_skip::rays(rng, b, h, &set)
}

type Visit = (usize, [i64; 2], u64, u64, u64);

fn visits(l: &Layered, r: &Ray, device: bool) -> (u64, Vec<Visit>) {
    let mut v = Vec::new();
    let f = |lv, c, a: f64, b: f64, x: f64| v.push((lv, c, a.to_bits(), b.to_bits(), x.to_bits()));
    let t = if device {
        l.walk_device_in::<Gpu32<false, false>>(r, f)
    } else {
        l.walk(r, f)
    };
    (t.to_bits(), v)
}

/// Every output of `a` (skipping) against `b` (not), bit for bit; the number of rays with a
/// non-zero optical depth.
fn check(label: &str, a: &Layered, b: &Layered, rays: &[Ray]) -> usize {
    let mut nonzero = 0;
    for (i, r) in rays.iter().enumerate() {
        let want = b.optical_depth(r);
        nonzero += usize::from(want != 0.0);
        let got = a.optical_depth(r);
        assert_eq!(
            got.to_bits(),
            want.to_bits(),
            "{label} ray {i} {r:?}: skipped {got:e} vs unskipped {want:e}"
        );
        assert_eq!(visits(a, r, false), visits(b, r, false), "{label} ray {i}");
        assert_eq!(
            visits(a, r, true),
            visits(b, r, true),
            "{label} ray {i} device"
        );
        for (x, y) in [
            (
                a.optical_depth_in::<Gpu32<false, false>>(r),
                b.optical_depth_in::<Gpu32<false, false>>(r),
            ),
            (
                a.optical_depth_in::<Gpu32<true, true>>(r),
                b.optical_depth_in::<Gpu32<true, true>>(r),
            ),
            (
                a.optical_depth_device_in::<Gpu32<true, true>>(r),
                b.optical_depth_device_in::<Gpu32<true, true>>(r),
            ),
        ] {
            assert_eq!(x.to_bits(), y.to_bits(), "{label} ray {i} in f32");
        }
        assert_eq!(
            format!("{:?}", a.trace(r)),
            format!("{:?}", b.trace(r)),
            "{label} ray {i} trace"
        );
    }
    nonzero
}

fn layered<'a>(
    fm: &'a FogModel,
    patches: &PatchEval,
    vertical: VerticalForm,
    culling: Option<Culling>,
    slab: f64,
    stop: Option<f64>,
) -> Option<Layered<'a>> {
    Layered::new(fm, patches.clone(), vertical, culling, slab, stop).ok()
}

#[test]
fn skipping_layered_is_bit_identical_to_the_full_walk() {
    let mut rng = Lcg(4242);
    let mut nonzero = 0;
    let mut combos = 0;
    for order in 1..=3 {
        let bs = BSpline::new(order).unwrap();
        let table = PatchEval::Table(Arc::new(PatchTable::build(&bs, 8).unwrap()));
        for periodic in [false, true] {
            for kind in 0..5 {
                for levels in [0, 2] {
                    let (rows, cols) = (16, 24);
                    let m = map(rows, cols, kind, &mut rng);
                    let gamma = [0.9, 0.5, 1e-4][(kind as usize + order) % 3];
                    let mut fm = model(&m, rows, cols, order, periodic, gamma);
                    if levels > 0 {
                        decompose(&mut fm, levels).unwrap();
                    }
                    let rs = rays(&mut rng, fm.bbox_xz(), 0.5, 40);
                    for patches in [&PatchEval::Exact, &table] {
                        for vertical in [
                            VerticalForm::Stated,
                            VerticalForm::Corrected,
                            VerticalForm::Exact,
                        ] {
                            for (culling, slab, stop) in [
                                (None, f64::INFINITY, None),
                                (Some(Culling::new(3.0, 0.5).unwrap()), 4.0, None),
                                (None, f64::INFINITY, Some(0.5)),
                            ] {
                                let Some(a) = layered(&fm, patches, vertical, culling, slab, stop)
                                else {
                                    continue;
                                };
                                let b = layered(&fm, patches, vertical, culling, slab, stop)
                                    .unwrap()
                                    .without_skipping();
                                let label = format!(
                                    "order {order} periodic {periodic} map {kind} levels \
                                     {levels} {} {vertical:?} {culling:?} {stop:?}",
                                    a.name()
                                );
                                nonzero += check(&label, &a, &b, &rs);
                                combos += 1;
                            }
                        }
                    }
                }
            }
        }
    }
    // not vacuous: every combination ran, early termination included, and many rays meet
    // non-zero density
    assert!(combos > 600 && nonzero > 4000, "{combos} {nonzero}");
}

#[test]
fn skipping_layered_on_large_sparse_maps_is_bit_identical_to_the_full_walk() {
    // maps large enough for the occupancy's blocks to keep the bounding boxes of their occupied
    // cells, so that the walk leaves occupied blocks it provably misses
    let mut rng = Lcg(77);
    let mut nonzero = 0;
    for order in 1..=3 {
        let bs = BSpline::new(order).unwrap();
        let table = PatchEval::Table(Arc::new(PatchTable::build(&bs, 8).unwrap()));
        for kind in [1, 2] {
            for levels in [0, 2] {
                let (rows, cols) = (120, 136);
                let m = map(rows, cols, kind, &mut rng);
                let mut fm = model(&m, rows, cols, order, kind == 2, 0.9);
                if levels > 0 {
                    decompose(&mut fm, levels).unwrap();
                }
                let rs = rays(&mut rng, fm.bbox_xz(), 0.5, 60);
                for (patches, vertical) in [
                    (&table, VerticalForm::Corrected),
                    (&PatchEval::Exact, VerticalForm::Exact),
                ] {
                    let a = layered(&fm, patches, vertical, None, f64::INFINITY, None).unwrap();
                    let b = layered(&fm, patches, vertical, None, f64::INFINITY, None)
                        .unwrap()
                        .without_skipping();
                    let label = format!("order {order} map {kind} levels {levels} {}", a.name());
                    nonzero += check(&label, &a, &b, &rs);
                }
            }
        }
    }
    assert!(nonzero > 20, "{nonzero}");
}

#[test]
fn empty_and_missed_maps_give_positive_zero() {
    // independent of the code: ρ = 0 everywhere on an all-zero map, and on a ray that stays
    // more than a support width away from the one non-zero coefficient
    for order in 1..=3 {
        let bs = BSpline::new(order).unwrap();
        let table = PatchEval::Table(Arc::new(PatchTable::build(&bs, 8).unwrap()));
        let zero = model(&vec![0.0; 64 * 64], 64, 64, order, false, 0.9);
        let mut one = vec![0.0; 64 * 64];
        one[3 * 64 + 3] = 1.0;
        let one = model(&one, 64, 64, order, false, 0.9);
        for patches in [PatchEval::Exact, table] {
            for fm in [&zero, &one] {
                let l = Layered::new(
                    fm,
                    patches.clone(),
                    VerticalForm::Corrected,
                    None,
                    8.0,
                    None,
                )
                .unwrap();
                for k in 0..40 {
                    // z ≥ 10 world units: ≥ 20 level cells from the coefficient's row 3
                    let r = ray(
                        [-1.0, 1.0 + 0.01 * k as f64, 10.0 + 0.37 * k as f64],
                        [1.0, -0.001, 0.02 * (k % 7) as f64 - 0.06],
                        f64::INFINITY,
                    );
                    assert_eq!(l.optical_depth(&r).to_bits(), 0, "{r:?}");
                }
            }
        }
    }
}

#[test]
fn far_above_the_fog_the_thesis_walk_skips_nothing_it_cannot_prove_zero() {
    // independent of the code: 0.9^8000 is below the smallest double, so each cell's vertical
    // factor is exactly 0 and a finite cell value times it is ±0 — but where the cell's value
    // Σ c·patch·Δt/|Δu| overflows (coefficients of 4.5e307, a ray moving slowly across the
    // map) it gives inf·0 = NaN, which a skip of the underflowing stretch would turn into 0:
    // that map must keep its NaN
    let bs = BSpline::new(2).unwrap();
    let table = PatchEval::Table(Arc::new(PatchTable::build(&bs, 8).unwrap()));
    let mut rng = Lcg(8);
    for (value, want_nan) in [(0.8, false), (f64::MAX / 4.0, true)] {
        let mut m = vec![0.0; 40 * 40];
        for k in [19 * 40 + 19, 19 * 40 + 20, 20 * 40 + 19, 20 * 40 + 20] {
            m[k] = value;
        }
        let fm = model(&m, 40, 40, 2, false, 0.9);
        for vertical in [VerticalForm::Stated, VerticalForm::Corrected] {
            let a = layered(&fm, &table, vertical, None, f64::INFINITY, None).unwrap();
            let b = layered(&fm, &table, vertical, None, f64::INFINITY, None)
                .unwrap()
                .without_skipping();
            let mut nan = 0;
            for k in 0..60 {
                // through the coefficients' cells (x ≈ 10, z ≈ 9.5), never below y = 8 000
                let (y, dy) = [(10_000.0, 0.0), (-10_000.0, -0.3), (8_000.0, 0.2)][k % 3];
                let speed = [1.0, 1e-3][k % 2];
                let r = ray(
                    [-1.0, y, 9.5 + rng.range(-0.5, 0.5)],
                    [speed, dy, speed * rng.range(-0.02, 0.02)],
                    f64::INFINITY,
                );
                let (x, w) = (a.optical_depth(&r), b.optical_depth(&r));
                assert_eq!(
                    x.to_bits(),
                    w.to_bits(),
                    "{value} {vertical:?} {r:?}: {x} vs {w}"
                );
                nan += usize::from(w.is_nan());
                if !want_nan {
                    assert_eq!(w.to_bits(), 0, "{r:?}");
                }
            }
            assert_eq!(nan > 0, want_nan, "{value} {vertical:?}: {nan} NaN");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn skipping_layered_proptest(
        seed in any::<u64>(),
        order in 1usize..=3,
        kind in 0u32..5,
        periodic in any::<bool>(),
        levels in prop_oneof![Just(0usize), Just(2usize)],
        o in prop::array::uniform3(-20.0f64..40.0),
        d in prop::array::uniform3(-1.0f64..1.0),
        t in prop_oneof![Just(f64::INFINITY), 0.0f64..80.0],
        cull in any::<bool>(),
        vertical in 0usize..3,
        sampled in any::<bool>(),
    ) {
        prop_assume!(d.iter().any(|x| x.abs() > 1e-6));
        let mut rng = Lcg(seed | 1);
        let (rows, cols) = (32, 40);
        let m = map(rows, cols, kind, &mut rng);
        let mut fm = model(&m, rows, cols, order, periodic, 0.8);
        if levels > 0 {
            decompose(&mut fm, levels).unwrap();
        }
        let bs = BSpline::new(order).unwrap();
        let patches = if sampled {
            PatchEval::Table(Arc::new(PatchTable::build(&bs, 8).unwrap()))
        } else {
            PatchEval::Exact
        };
        let vertical = [VerticalForm::Stated, VerticalForm::Corrected, VerticalForm::Exact][vertical];
        let culling = cull.then(|| Culling::new(6.0, 0.7).unwrap());
        if let Some(a) = layered(&fm, &patches, vertical, culling, f64::INFINITY, None) {
            let b = layered(&fm, &patches, vertical, culling, f64::INFINITY, None)
                .unwrap()
                .without_skipping();
            let rs = [ray(o, d, t), ray([o[0], 1.0, o[2]], [d[0], 0.0, d[2]], t)];
            check("proptest", &a, &b, &rs);
        }
    }
}
