//! Zero-extended mode: the reported residual r is the true residual (checked against a naive
//! second synthesis and against point evaluation of the map's spline), it falls as the margin
//! grows, and the offsets follow the element convention.

use brume::num::rng::Lcg;

use brume::bspline::BSpline;
use brume::wavelet::{decompose_1d, decompose_2d, AxisFunction, Extension, Kind, Transform};

fn signal(seed: u64, n: usize) -> Vec<f64> {
    let mut lcg = Lcg(seed);
    (0..n).map(|_| lcg.f()).collect()
}

/// A naive synthesis, written independently of brume's kernels: every coefficient's basis
/// function is expanded to finest-level φ coefficients by repeated two-scale refinement
/// (ψ_{j,k} → q at 2k on level j+1, then p-refinement), and all are summed into a HashMap.
fn naive_reconstruction_1d(
    b: &BSpline,
    levels: usize,
    layers: &[(usize, AxisFunction, i64, Vec<f64>)],
) -> std::collections::BTreeMap<i64, f64> {
    let mut out = std::collections::BTreeMap::new();
    for (level, f, offset, data) in layers {
        for (i, &v) in data.iter().enumerate() {
            let k = offset + i as i64;
            // vector of (translation, coefficient) at level+1
            let first = match f {
                AxisFunction::Phi => b.p(),
                AxisFunction::Psi => b.q(),
            };
            let mut cur: Vec<(i64, f64)> = first
                .iter()
                .enumerate()
                .map(|(t, &c)| (2 * k + t as i64, c * v))
                .collect();
            let mut lev = level + 1;
            while lev < levels {
                let mut next = std::collections::BTreeMap::new();
                for &(tr, c) in &cur {
                    for (t, &pv) in b.p().iter().enumerate() {
                        *next.entry(2 * tr + t as i64).or_insert(0.0) += c * pv;
                    }
                }
                cur = next.into_iter().collect();
                lev += 1;
            }
            if levels == 0 {
                cur = vec![(k, v)];
            }
            for (tr, c) in cur {
                *out.entry(tr).or_insert(0.0) += c;
            }
        }
    }
    out
}

#[test]
fn reported_r_is_the_true_residual_naive_synthesis_reference() {
    for m in 1..=4 {
        let b = BSpline::new(m).unwrap();
        for (n, levels, margin) in [
            (16usize, 1usize, 0usize),
            (37, 3, 0),
            (64, 4, 2),
            (20, 2, 5),
        ] {
            let x = signal(n as u64 * 7 + m as u64, n);
            let t = Transform::new(b.clone(), levels, Extension::Zero).with_margin(margin);
            let p = decompose_1d(&t, &x).unwrap();
            let mut layers = vec![(
                0usize,
                AxisFunction::Phi,
                p.approx.offset[0],
                p.approx.data.clone(),
            )];
            for l in &p.details {
                layers.push((l.level, AxisFunction::Psi, l.offset[0], l.data.clone()));
            }
            let rec = naive_reconstruction_1d(&b, levels, &layers);
            let max_c = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let mut r = 0.0f64;
            let lo = rec.keys().next().copied().unwrap_or(0).min(0);
            let hi = rec.keys().last().copied().unwrap_or(0).max(n as i64 - 1);
            for tr in lo..=hi {
                let orig = if tr >= 0 && (tr as usize) < n {
                    x[tr as usize]
                } else {
                    0.0
                };
                r = r.max((rec.get(&tr).copied().unwrap_or(0.0) - orig).abs());
            }
            r /= max_c;
            let got = p.residual.unwrap();
            assert!(
                (got - r).abs() <= 1e-13,
                "m={m} n={n} L={levels} K={margin} r={got} naive={r}"
            );
            if m == 1 {
                assert!(got <= 1e-15, "Haar has finite filters: r = {got}");
            }
        }
    }
}

#[test]
fn residual_falls_as_margin_grows() {
    for m in 2..=4 {
        let b = BSpline::new(m).unwrap();
        let x = vec![1.0f64; 16];
        let mut last = f64::INFINITY;
        for k in [0usize, 2, 4, 8, 16, 32] {
            let t = Transform::new(b.clone(), 1, Extension::Zero).with_margin(k);
            let r = decompose_1d(&t, &x).unwrap().residual.unwrap();
            assert!(r < last, "m={m} K={k} r={r} previous {last}");
            last = r;
        }
        let t = Transform::new(b.clone(), 1, Extension::Zero).with_margin(80);
        let r = decompose_1d(&t, &x).unwrap().residual.unwrap();
        assert!(r <= 1e-14, "m={m} wide margin r={r}");
        // 2D, several levels
        let x2 = signal(3, 24 * 20);
        let mut last = f64::INFINITY;
        for k in [0usize, 4, 16, 48] {
            let t = Transform::new(b.clone(), 2, Extension::Zero).with_margin(k);
            let r = decompose_2d(&t, &x2, [24, 20]).unwrap().residual.unwrap();
            assert!(
                r < last || r <= 1e-14,
                "2D m={m} K={k} r={r} previous {last}"
            );
            last = r;
        }
        assert!(last <= 1e-13, "2D m={m} r={last}");
    }
}

/// The thesis' growth (margin 0) on a constant 16-sample signal, one level: the residuals
/// recorded in notes/errata.md, pinned loosely (the numbers there come from this code; this
/// test guards against silently changing the placement).
#[test]
fn thesis_growth_residual_on_constant_signal() {
    let x = vec![1.0f64; 16];
    for (m, lo, hi) in [(2usize, 0.15, 0.3), (3, 0.15, 0.25)] {
        let t = Transform::new(BSpline::new(m).unwrap(), 1, Extension::Zero);
        let p = decompose_1d(&t, &x).unwrap();
        let r = p.residual.unwrap();
        assert!(r > lo && r < hi, "m={m} r={r}");
        assert_eq!(
            p.approx.shape,
            vec![8 + m - 1],
            "m - 1 extra coefficients per layer"
        );
        assert_eq!(p.approx.offset, vec![-(m as i64 - 1)]);
    }
}

/// Reference: the map's spline S(u) = Σ C[i][k] N(u1 − k) N(u0 − i) evaluated directly. The
/// pyramid's evaluation (element convention with the manifest offsets) differs from it by at most
/// r·max|C| (partition of unity), and matches it to rounding with a wide margin.
#[test]
fn pyramid_eval_matches_the_maps_spline_within_r() {
    for m in 1..=3 {
        let b = BSpline::new(m).unwrap();
        let shape = [12usize, 10];
        let x = signal(m as u64, 120);
        let s = |u0: f64, u1: f64| -> f64 {
            let mut v = 0.0;
            for i in 0..shape[0] {
                for k in 0..shape[1] {
                    v += x[i * shape[1] + k] * b.phi(u1 - k as f64) * b.phi(u0 - i as f64);
                }
            }
            v
        };
        for margin in [0usize, 60] {
            let t = Transform::new(b.clone(), 2, Extension::Zero).with_margin(margin);
            let p = decompose_2d(&t, &x, shape).unwrap();
            let r = p.residual.unwrap();
            for q in 0..60 {
                let u0 = -3.0 + (q as f64 * 0.377) % 18.0;
                let u1 = -3.0 + (q as f64 * 0.529) % 16.0;
                let (got, want) = (p.eval(&[u0, u1]), s(u0, u1));
                assert!(
                    (got - want).abs() <= r + 1e-13,
                    "m={m} K={margin} u=({u0},{u1}) {got} {want} r={r}"
                );
            }
            if margin == 60 {
                assert!(r <= 1e-13);
            }
        }
        // the layers carry the documented offsets
        let t = Transform::new(b.clone(), 2, Extension::Zero).with_margin(3);
        let p = decompose_2d(&t, &x, shape).unwrap();
        let l = p.detail(1, Kind::PsiPhi).unwrap();
        assert_eq!(l.offset, vec![-(m as i64 - 1) - 3, -(m as i64 - 1) - 3]);
        assert_eq!(l.shape, vec![6 + m - 1 + 6, 5 + m - 1 + 6]);
    }
}

#[test]
fn zero_mode_accepts_any_size_and_names_the_limit() {
    let b = BSpline::new(2).unwrap();
    for n in [1usize, 3, 7, 13] {
        let levels = (n as f64).log2().ceil() as usize;
        let t = Transform::new(b.clone(), levels, Extension::Zero);
        let x = signal(n as u64, n);
        let p = decompose_1d(&t, &x).unwrap();
        assert!(p.residual.unwrap() < 1.0);
    }
    let t = Transform::new(b, 3, Extension::Zero);
    let e = decompose_1d(&t, &[1.0, 2.0, 3.0]).unwrap_err().to_string();
    assert!(e.contains("at most 2 levels"), "{e}");
}

/// 1D zero mode: the pyramid's evaluation (element convention, manifest offsets) equals the
/// reconstruction's own spline Σ rec_l N(u − l) over its full support (reference: that sum,
/// from `reconstruct_full`), and with a wide margin the approximation carries the integral
/// Σ approx · 2^L = Σ C.
#[test]
fn zero_mode_1d_eval_and_integral() {
    for m in 1..=4 {
        let b = BSpline::new(m).unwrap();
        let x = signal(40 + m as u64, 45);
        let t = Transform::new(b.clone(), 3, Extension::Zero);
        let p = decompose_1d(&t, &x).unwrap();
        let full = p.reconstruct_full();
        for q in 0..80 {
            let u = -12.0 + q as f64 * 0.83;
            let want: f64 = (0..full.cols())
                .map(|k| full.data[k] * b.phi(u - (full.spans[1].lo + k as i64) as f64))
                .sum();
            assert!((p.eval(&[u]) - want).abs() <= 1e-13, "m={m} u={u}");
        }
        assert!(p.eval(&[1.0, 2.0]).is_nan());
        let wide = decompose_1d(&t.clone().with_margin(100), &x).unwrap();
        let s: f64 = wide.approx.data.iter().sum::<f64>() * 8.0;
        assert!((s - x.iter().sum::<f64>()).abs() <= 1e-12, "m={m} {s}");
    }
}
