//! Sparse (9.2) against ExactLayers (reference: exact per-layer piece-grid integration, checked
//! against pointwise quadrature in fog_layered.rs): with d_ε = 0 and the exact vertical factor
//! they must agree to rounding; dropping coefficients is bounded by what was dropped.

mod fog_common;
use brume::fog::layers::decompose;
use brume::fog::{Boundary, ExactLayers, FogModel, RayIntegrator, Sparse, Vertical, VerticalForm};
use fog_common::*;

fn model(m: usize, b: Boundary) -> FogModel {
    let map = fogmap(8, 8, 3 + m as u64);
    let mut f = FogModel::from_fogmap(
        &map,
        8,
        8,
        m,
        b,
        [1.0, -1.0],
        0.8,
        Vertical::new(0.6, 0.1).unwrap(),
    )
    .unwrap();
    decompose(&mut f, 2).unwrap();
    f
}

fn rays(n: usize, seed: u64) -> Vec<brume::fog::Ray> {
    let mut r = Lcg(seed);
    (0..n)
        .map(|k| {
            let o = [r.range(-2.0, 9.0), r.range(-1.0, 1.5), r.range(-3.0, 7.0)];
            let d = if k % 3 == 0 {
                [1.0, -0.0, 0.0]
            } else {
                [r.range(-1.0, 1.0), r.range(-0.2, 0.2), r.range(-1.0, 1.0)]
            };
            ray(o, d, r.range(1.0, 15.0))
        })
        .collect()
}

#[test]
fn sparse_at_zero_threshold_equals_exact_layers() {
    for m in 1..=3 {
        for b in [Boundary::Zero, Boundary::Periodic] {
            let f = model(m, b);
            let e = ExactLayers::new(&f);
            let s = Sparse::new(&f, 0.0, VerticalForm::Exact, f64::INFINITY).unwrap();
            for r in rays(12, m as u64) {
                let (a, c) = (s.optical_depth(&r), e.optical_depth(&r));
                assert!(
                    (a - c).abs() <= 1e-12 * (1.0 + c.abs()),
                    "m={m} {b:?}: sparse {a} vs exact-layers {c}"
                );
            }
        }
    }
}

#[test]
fn sparse_threshold_equals_exact_layers_of_the_thresholded_pyramid() {
    // Reference: ExactLayers on a copy of the pyramid whose coefficients with |C| ≤ d_ε are set
    // to zero — what "only the coefficients above d_ε" means.
    for b in [Boundary::Zero, Boundary::Periodic] {
        let f = model(2, b);
        let d_eps = 0.05;
        let mut cut = f.clone();
        for l in &mut cut.layers {
            for c in &mut l.coefs {
                if c.abs() <= d_eps {
                    *c = 0.0;
                }
            }
        }
        let all = Sparse::new(&f, 0.0, VerticalForm::Exact, f64::INFINITY).unwrap();
        let some = Sparse::new(&f, d_eps, VerticalForm::Exact, f64::INFINITY).unwrap();
        assert!(some.len() < all.len());
        let e = ExactLayers::new(&cut);
        let full = ExactLayers::new(&f);
        let mut differs = false;
        for r in rays(12, 9) {
            let (a, c) = (some.optical_depth(&r), e.optical_depth(&r));
            assert!(
                (a - c).abs() <= 1e-12 * (1.0 + c.abs()),
                "{b:?}: {a} vs {c}"
            );
            differs |= (a - full.optical_depth(&r)).abs() > 1e-9;
        }
        assert!(differs, "the threshold must change something");
    }
}
