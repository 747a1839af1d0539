//! The two 2D orderings of thesis 4.5.2 and deconstruction (9.1.2).

use brume::num::rng::Lcg;

use brume::bspline::BSpline;
use brume::wavelet::{decompose_2d, rows_first, Extension, Kind, Transform};

fn signal(seed: u64, n: usize) -> Vec<f64> {
    let mut lcg = Lcg(seed);
    (0..n).map(|_| lcg.f() - 0.5).collect()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

/// Both orderings reconstruct exactly (each is its own reference: the input).
#[test]
fn rows_first_roundtrip_periodic_and_zero() {
    for m in 1..=3 {
        let shape = [32usize, 24];
        let x = signal(m as u64, 32 * 24);
        for (boundary, margin, tol) in [
            (Extension::Periodic, 0, 1e-13),
            (Extension::Zero, 60, 1e-13),
        ] {
            let t = Transform::new(BSpline::new(m).unwrap(), 3, boundary).with_margin(margin);
            let p = rows_first(&t, &x, shape).unwrap();
            if boundary == Extension::Periodic {
                assert_eq!(p.shape, shape.to_vec());
            }
            assert!(max_diff(&p.reconstruct(), &x) <= tol, "m={m} {boundary:?}");
        }
    }
}

/// The thesis' claim that both orderings give "the same result", checked block by block.
/// Holds: the approximation, the three level-0 layers, and ψψ at every level. Fails: the
/// alternating φψ/ψφ layers of levels ≥ 1 (rows-first has mixed-level products instead).
#[test]
fn orderings_agree_on_approx_level0_and_psipsi_only() {
    for m in 1..=3 {
        let shape = [32usize, 32];
        let x = signal(10 + m as u64, 32 * 32);
        let t = Transform::new(BSpline::new(m).unwrap(), 3, Extension::Periodic);
        let alt = decompose_2d(&t, &x, shape).unwrap();
        let rf = rows_first(&t, &x, shape).unwrap();
        // bands: 0 = c_0, 1 + j = d_j
        assert!(
            max_diff(&rf.block(0, 0), &alt.approx.data) <= 1e-14,
            "approx m={m}"
        );
        assert!(max_diff(&rf.block(1, 0), &alt.detail(0, Kind::PhiPsi).unwrap().data) <= 1e-14);
        assert!(max_diff(&rf.block(0, 1), &alt.detail(0, Kind::PsiPhi).unwrap().data) <= 1e-14);
        for j in 0..3 {
            let a = &alt.detail(j, Kind::PsiPsi).unwrap().data;
            assert!(
                max_diff(&rf.block(1 + j, 1 + j), a) <= 1e-14,
                "ψψ level {j} m={m}"
            );
        }
        // level 1 φψ (φ_1 along axis 1 × ψ_1 along axis 0) has no rows-first block of its size
        // and kind; the rows-first block (d_1 along axis 0, d_0 along axis 1) is a different
        // quantity: ψ_1 × ψ_0.
        let phipsi1 = &alt.detail(1, Kind::PhiPsi).unwrap().data;
        assert_eq!(phipsi1.len(), 8 * 8);
        let mixed = rf.block(2, 1);
        assert_eq!(mixed.len(), 8 * 4);
        // the map's energy at level 1 lives in different coefficients: not a relabelling
        let e_alt: f64 = phipsi1.iter().map(|v| v * v).sum();
        let e_mixed: f64 = mixed.iter().map(|v| v * v).sum();
        assert!((e_alt - e_mixed).abs() > 1e-6 * e_alt.max(e_mixed), "m={m}");
    }
}

/// Σ P_det (refined to the finest level) = the reconstruction; P_app's last level is the
/// reconstruction; P_app_0 = P_det_0 = the approximation. Reference: the map (periodic) and
/// Pyramid::reconstruct_full (zero), both computed by the Mallat synthesis, not by the
/// two-scale conversions of 9.6–9.9.
#[test]
fn deconstruction_sums_back_to_the_map() {
    for m in 1..=4 {
        let b = BSpline::new(m).unwrap();
        let shape = [16usize, 24];
        let x = signal(20 + m as u64, 16 * 24);
        for boundary in [Extension::Periodic, Extension::Zero] {
            let t = Transform::new(b.clone(), 3, boundary);
            let p = decompose_2d(&t, &x, shape).unwrap();
            let d = p.deconstruct();
            assert_eq!(d.p_det.len(), 4);
            assert_eq!(d.p_det[0].data, p.approx.data);
            let periodic = boundary == Extension::Periodic;
            let sum = d.sum_det(b.p(), periodic);
            let full = p.reconstruct_full();
            let emb = sum.embed(full.spans);
            assert!(
                max_diff(&emb.data, &full.data) <= 1e-13,
                "m={m} {boundary:?}"
            );
            let last = d.p_app.last().unwrap();
            let lc = brume::wavelet::grid2::Coeffs {
                spans: [
                    brume::wavelet::Span::new(last.offset[0], last.shape[0]),
                    brume::wavelet::Span::new(last.offset[1], last.shape[1]),
                ],
                data: last.data.clone(),
            };
            assert!(max_diff(&lc.embed(full.spans).data, &full.data) <= 1e-13);
            if periodic {
                assert!(max_diff(&full.data, &x) <= 1e-13);
                assert_eq!(last.shape, shape.to_vec());
            }
        }
    }
}

/// 1D deconstruction against eq. 9.6 evaluated by hand for one detail coefficient: a single
/// ψ_{0,k} becomes q_{n−2k} at level 1 (d_{j+1,n} = Σ_l d_{j,l} q_{n−2l}).
#[test]
fn deconstruction_1d_single_wavelet_is_q() {
    for m in 1..=3 {
        let b = BSpline::new(m).unwrap();
        // build a pyramid whose only non-zero coefficient is d_{0,1}
        let t = Transform::new(b.clone(), 1, Extension::Periodic);
        let x = vec![0.0f64; 32];
        let mut p = brume::wavelet::decompose_1d(&t, &x).unwrap();
        p.details[0].data[1] = 1.0;
        let d = p.deconstruct();
        let l1 = &d.p_det[1].data;
        for (n, &v) in l1.iter().enumerate() {
            let idx = n as i64 - 2;
            let want = if idx >= 0 && (idx as usize) < b.q().len() {
                b.q()[idx as usize]
            } else {
                0.0
            };
            assert!((v - want).abs() <= 1e-16, "m={m} n={n}");
        }
    }
}
