//! Sparse (9.2) against Exact::layers (reference: exact per-layer piece-grid integration, checked
//! against pointwise quadrature in fog_layered.rs): with d_ε = 0 and the exact vertical factor
//! they must agree to rounding; dropping coefficients is bounded by what was dropped.

mod support;
use brume::fog::layers::decompose;
use brume::fog::{Exact, FogModel, LayerExtension, RayIntegrator, Sparse, Vertical, VerticalForm};
use support::fog::*;

fn model(m: usize, b: LayerExtension) -> FogModel {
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
        for b in [LayerExtension::Zero, LayerExtension::Periodic] {
            let f = model(m, b);
            let e = Exact::layers(&f);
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
    // Reference: Exact::layers on a copy of the pyramid whose coefficients with |C| ≤ d_ε are set
    // to zero — what "only the coefficients above d_ε" means.
    for b in [LayerExtension::Zero, LayerExtension::Periodic] {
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
        let e = Exact::layers(&cut);
        let full = Exact::layers(&f);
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

/// The spatial index (`optical_depth`) against testing every item's box (`optical_depth_brute`,
/// the form before the index): the index only drops items whose support the ray cannot cross
/// and keeps the others in item order, so the sums are bit-identical — on random rays and on
/// edge cases (axis-parallel with ±0.0 components, along support edges and bucket edges,
/// through corners, reversed, starting inside or on the boundary, zero length, t_max = ∞),
/// Haar to quadratic, zero and periodic, 3 levels, d_ε = 0 and > 0, all three vertical forms.
#[test]
fn spatial_index_equals_brute_force_bitwise_on_edge_rays() {
    let mut rays = Vec::new();
    for (o, dir, t) in [
        ([-3.0, 0.2, 2.0], [1.0, 0.0, -0.0], 40.0),
        ([-3.0, 0.2, 3.0], [1.0, 0.0, 0.0], 40.0),
        ([-3.0, 0.2, 7.0], [1.0, 0.0, 0.0], f64::INFINITY),
        ([4.5, 0.2, -5.0], [-0.0, 0.1, 1.0], 40.0),
        ([0.5, 0.3, -1.0], [1.0, 0.0, 1.0], 40.0),
        ([16.5, 0.3, 15.0], [-1.0, 0.0, -1.0], 40.0),
        ([6.1, 0.4, 5.2], [0.3, -0.05, -0.8], 9.0),
        ([6.1, 0.4, 5.2], [0.3, -0.05, -0.8], 0.0),
        ([6.1, 0.4, 5.2], [0.0, 1.0, 0.0], f64::INFINITY),
        ([-2.0, 0.3, -3.0], [2.0, 0.0, 1.0], 60.0),
    ] {
        rays.push(ray(o, dir, t));
    }
    let mut r = Lcg(9);
    for _ in 0..60 {
        let o = [r.range(-6.0, 22.0), r.range(-1.0, 1.5), r.range(-6.0, 20.0)];
        let d = [r.range(-1.0, 1.0), r.range(-0.2, 0.2), r.range(-1.0, 1.0)];
        rays.push(ray(o, d, r.range(0.5, 40.0)));
    }
    let mut some = 0usize;
    for m in 1..=3 {
        for b in [LayerExtension::Zero, LayerExtension::Periodic] {
            let map = fogmap(16, 16, 20 + m as u64);
            let mut f = FogModel::from_fogmap(
                &map,
                16,
                16,
                m,
                b,
                [0.5, -1.0],
                1.0,
                Vertical::new(0.6, 0.1).unwrap(),
            )
            .unwrap();
            decompose(&mut f, 3).unwrap();
            for (eps, form) in [
                (0.0, VerticalForm::Exact),
                (0.05, VerticalForm::Corrected),
                (0.02, VerticalForm::Stated),
            ] {
                let s = Sparse::new(&f, eps, form, f64::INFINITY).unwrap();
                for (k, ray) in rays.iter().enumerate() {
                    let (a, c) = (s.optical_depth(ray), s.optical_depth_brute(ray));
                    assert_eq!(
                        a.to_bits(),
                        c.to_bits(),
                        "m={m} {b:?} ε={eps} ray {k}: indexed {a} vs brute {c}"
                    );
                    some += (a != 0.0) as usize;
                }
            }
        }
    }
    assert!(some > 500, "{some} non-zero rays");
}
