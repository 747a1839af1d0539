//! Periodic Mallat transform: round trips to the bound, the two independent periodic
//! implementations against each other, linearity, the integral, and the element convention.

use brume::num::rng::Lcg;

use brume::bspline::analysis::analysis_filters;
use brume::bspline::BSpline;
use brume::stress::wavelet::periodic_bound;
use brume::wavelet::{decompose_1d, decompose_2d, Extension, Filtering, Scalar, Transform};
use proptest::prelude::*;

fn max_abs<T: Scalar>(x: &[T]) -> f64 {
    x.iter().fold(0.0f64, |a, v| a.max(v.to_f64().abs()))
}

fn max_diff<T: Scalar>(x: &[T], y: &[T]) -> f64 {
    x.iter()
        .zip(y)
        .fold(0.0f64, |a, (u, v)| a.max((u.to_f64() - v.to_f64()).abs()))
}

/// The bound: 16·ε·log2(n)·max|x| (n the longest axis), for m ≤ 4.
fn bound<T: Scalar>(n: usize, x: &[T]) -> f64 {
    16.0 * T::EPSILON * (n as f64).log2().max(1.0) * max_abs(x)
}

/// m = 5, 6: the wavelet coefficients grow with m (Σ|b_k| does), and so does the rounding:
/// the documented bound is 4× the issue's.
fn bound_m<T: Scalar>(m: usize, n: usize, x: &[T]) -> f64 {
    bound(n, x) * if m <= 4 { 1.0 } else { 4.0 }
}

fn roundtrip_1d<T: Scalar>(m: usize, levels: usize, method: Filtering, x: &[T]) -> (f64, f64) {
    let t = Transform::new(BSpline::new(m).unwrap(), levels, Extension::Periodic)
        .with_filtering(method);
    let p = decompose_1d(&t, x).unwrap();
    let y = p.reconstruct();
    (max_diff(x, &y), bound_m(m, x.len(), x))
}

fn signal(seed: u64, n: usize, scale: f64) -> Vec<f64> {
    // the shared LCG (its first draw skipped, as this stream always did), spread over [−1, 1]
    let mut lcg = Lcg(seed);
    lcg.f();
    (0..n).map(|_| (lcg.f() * 2.0 - 1.0) * scale).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// Round trip, f64, m = 1..4, both periodic implementations, sizes 2^L·odd, any levels ≤ L,
    /// magnitudes 1e-300..1e300.
    #[test]
    fn periodic_roundtrip_f64_within_bound(
        m in 1usize..=4,
        l in 1usize..=7,
        odd in prop::sample::select(vec![1usize, 3, 5]),
        lev_frac in 0.0f64..1.0,
        exp in -300i32..=300,
        seed in any::<u64>(),
        fir in any::<bool>(),
    ) {
        let n = (1usize << l) * odd;
        let levels = 1 + ((l - 1) as f64 * lev_frac) as usize;
        let x = signal(seed, n, 10f64.powi(exp));
        let method = if fir { Filtering::Fir } else { Filtering::Recursive };
        let (err, b) = roundtrip_1d(m, levels, method, &x);
        prop_assert!(err <= b, "m={m} n={n} L={levels} {method:?} err={err:e} bound={b:e}");
    }

    /// 2D round trip (alternating ordering), rectangular, f64, magnitudes 1e-300..1e300.
    #[test]
    fn periodic_roundtrip_2d_rectangular_within_bound(
        m in 1usize..=4,
        l in 1usize..=4,
        o0 in 1usize..=3,
        o1 in 1usize..=3,
        exp in -300i32..=300,
        seed in any::<u64>(),
    ) {
        let shape = [(1usize << l) * o0, (1usize << (l - 1)) * o1 * 2];
        let x = signal(seed, shape[0] * shape[1], 10f64.powi(exp));
        let t = Transform::new(BSpline::new(m).unwrap(), l, Extension::Periodic);
        let p = decompose_2d(&t, &x, shape).unwrap();
        let y = p.reconstruct();
        let b = bound(shape[0].max(shape[1]), &x);
        prop_assert!(max_diff(&x, &y) <= b, "m={m} {shape:?} err={:e} bound={b:e}", max_diff(&x, &y));
    }

    /// The two periodic implementations agree coefficient by coefficient.
    /// Reference: the FIR form (a_k, b_k from eq. 4.31 with Cholesky c_l, no roots); the
    /// recursive form uses the Euler–Frobenius roots found by Newton and never forms a_k, b_k.
    /// Bound: [`fir_recursive_bound`].
    #[test]
    fn periodic_fir_agrees_with_recursive_filter(
        m in 1usize..=5,
        l in 1usize..=6,
        odd in prop::sample::select(vec![1usize, 3]),
        exp in -300i32..=300,
        seed in any::<u64>(),
    ) {
        let n = (1usize << l) * odd;
        let x = signal(seed, n, 10f64.powi(exp));
        fir_agrees_with_recursive(m, l, &x)?;
    }
}

/// The bound on `|recursive − FIR|` for any coefficient of an `L`-level periodic 1D
/// decomposition of order `m`: `2·B(m, L)·max|x|`, `B(m, L) = 64·ε·L·κ_m`
/// ([`periodic_bound`]).
///
/// Derivation: neither side is the reference of the other; each computes the exact
/// coefficients `c = A_L ⋯ A_1 x` with its own rounding. At level `j` a side's error is its
/// error on the level's input, amplified at most by the step's norm `α_m = Σ|a_k| + Σ|b_k|`,
/// plus the step's own rounding; `B(m, L)` (the documented coefficient bound of a periodic
/// transform against an exact projection, `κ_m ≥ α_m` covering the amplification, `64·ε` the
/// per-step rounding, `L` the levels) bounds each side's error against the exact `c`. By the
/// triangle inequality `|rec − fir| ≤ |rec − c| + |c − fir| ≤ 2·B(m, L)·max|x|`. The round-trip
/// bound `16·ε·log2(n)` is not one: it grows with `log2 n`, but for short periodic signals
/// (`n = 4`, `m = 5`) the whole filter wraps onto a few samples and the rounding does not
/// shrink with `n`.
///
/// The bound still catches a wrong filter: a tap off by a relative `δ` moves a coefficient by
/// `δ·|a_k|·max|x|` on a signal peaking under that tap, and `2·B(m, L) < 1e-10·max|a_k|` over
/// the property's range (`bound_is_far_below_a_perturbed_tap`): an error of 1e-10 in a leading
/// tap fails the property.
fn fir_recursive_bound(m: usize, levels: usize, x: &[f64]) -> f64 {
    2.0 * periodic_bound(m, levels, f64::EPSILON) * max_abs(x)
}

fn fir_agrees_with_recursive(m: usize, l: usize, x: &[f64]) -> Result<(), TestCaseError> {
    let n = x.len();
    let b = BSpline::new(m).unwrap();
    let t = Transform::new(b, l, Extension::Periodic);
    let pr = decompose_1d(&t.clone().with_filtering(Filtering::Recursive), x).unwrap();
    let pf = decompose_1d(&t.with_filtering(Filtering::Fir), x).unwrap();
    let bd = fir_recursive_bound(m, l, x);
    for (a, c) in pr.layers().zip(pf.layers()) {
        prop_assert_eq!(&a.shape, &c.shape);
        let e = max_diff(&a.data, &c.data);
        prop_assert!(
            e <= bd,
            "m={m} n={n} layer {} err={e:e} bound={bd:e}",
            a.file_stem()
        );
    }
    Ok(())
}

/// A case the old (round-trip) bound refused: m = 5, n = 4, two levels, 1.18× that bound on
/// the second layer; found by a sweep of 4000 seeds per (m, n).
#[test]
fn fir_agrees_with_recursive_short_periodic_regression() {
    let x = signal(1956u64.wrapping_mul(0x9E37_79B9_7F4A_7C15), 4, 1.0);
    let old = bound_m(5, 4, &x);
    let t = Transform::new(BSpline::new(5).unwrap(), 2, Extension::Periodic);
    let pr = decompose_1d(&t.clone().with_filtering(Filtering::Recursive), &x).unwrap();
    let pf = decompose_1d(&t.with_filtering(Filtering::Fir), &x).unwrap();
    let e = pr
        .layers()
        .zip(pf.layers())
        .fold(0.0f64, |a, (u, v)| a.max(max_diff(&u.data, &v.data)));
    assert!(
        e > old,
        "the regression case no longer exceeds the old bound: {e:e} ≤ {old:e}"
    );
    fir_agrees_with_recursive(5, 2, &x).unwrap();
}

/// The FIR/recursive bound is small enough to catch a leading filter tap off by a relative
/// 1e-10.
#[test]
fn bound_is_far_below_a_perturbed_tap() {
    for m in 1..=5 {
        let f = analysis_filters(m);
        let max_tap = f.a.iter().chain(&f.b).fold(0.0f64, |a, v| a.max(v.abs()));
        // the largest bound of the property (L = 6), for max|x| = 1
        let b = fir_recursive_bound(m, 6, &[1.0]);
        assert!(
            b < 1e-10 * max_tap,
            "m={m}: bound {b:e}, largest tap {max_tap:e}"
        );
    }
}

/// f32: the same bound with ε = 2^-23 (filters are rounded to f32 once, all arithmetic in f32).
#[test]
fn periodic_roundtrip_f32_within_bound() {
    for m in 1..=4 {
        for (n, levels) in [(2usize, 1usize), (8, 3), (48, 4), (256, 8), (1024, 10)] {
            for exp in [-30i32, -5, 0, 7, 30] {
                for method in [Filtering::Recursive, Filtering::Fir] {
                    let x: Vec<f32> = signal(n as u64 + m as u64, n, 10f64.powi(exp))
                        .into_iter()
                        .map(|v| v as f32)
                        .collect();
                    let (err, b) = roundtrip_1d(m, levels, method, &x);
                    assert!(
                        err <= b,
                        "m={m} n={n} exp={exp} {method:?} err={err:e} b={b:e}"
                    );
                }
            }
        }
    }
}

/// Constant, impulse and ramp signals, m = 1..4 (and m = 6), all levels.
#[test]
fn periodic_roundtrip_constant_impulse_ramp() {
    for m in [1, 2, 3, 4, 6] {
        for n in [2usize, 4, 16, 64, 96] {
            let levels = n.trailing_zeros() as usize;
            let constant = vec![3.5f64; n];
            let mut impulse = vec![0.0f64; n];
            impulse[n / 3] = 1e200;
            let ramp: Vec<f64> = (0..n).map(|i| i as f64 * 1e-250).collect();
            for x in [constant, impulse, ramp] {
                for method in [Filtering::Recursive, Filtering::Fir] {
                    let (err, b) = roundtrip_1d(m, levels, method, &x);
                    assert!(err <= b, "m={m} n={n} {method:?} err={err:e} b={b:e}");
                }
            }
        }
    }
}

/// A constant decomposes into a constant approximation and zero details (semi-orthogonal
/// wavelets have vanishing moments), and Σ approx · 2^L = Σ x (4.2.3.2: the approximation
/// carries the signal's integral), for random signals too.
#[test]
fn approximation_carries_the_integral() {
    for m in 1..=4 {
        let b = BSpline::new(m).unwrap();
        let x = signal(7, 96, 2.0);
        let t = Transform::new(b.clone(), 5, Extension::Periodic);
        let p = decompose_1d(&t, &x).unwrap();
        let sum_x: f64 = x.iter().sum();
        let sum_a: f64 = p.approx.data.iter().sum::<f64>() * 32.0;
        assert!((sum_x - sum_a).abs() <= 1e-13, "m={m} {sum_x} {sum_a}");
        let x2 = signal(8, 32 * 48, 1.0);
        let t2 = Transform::new(b.clone(), 4, Extension::Periodic);
        let p2 = decompose_2d(&t2, &x2, [32, 48]).unwrap();
        let s2: f64 = p2.approx.data.iter().sum::<f64>() * 256.0;
        assert!((x2.iter().sum::<f64>() - s2).abs() <= 1e-12, "m={m}");
        let c = vec![2.5f64; 64];
        let pc = decompose_1d(&Transform::new(b, 3, Extension::Periodic), &c).unwrap();
        for v in &pc.approx.data {
            assert!((v - 2.5).abs() <= 1e-14, "m={m}");
        }
        for l in &pc.details {
            assert!(max_abs(&l.data) <= 1e-14, "m={m}");
        }
    }
}

/// Linearity: D(αx + βy) = αD(x) + βD(y) to rounding.
#[test]
fn decomposition_is_linear() {
    for m in 1..=4 {
        let t = Transform::new(BSpline::new(m).unwrap(), 3, Extension::Periodic);
        let (x, y) = (signal(1, 16 * 24, 1.0), signal(2, 16 * 24, 1.0));
        let (al, be) = (0.75, -2.5);
        let z: Vec<f64> = x.iter().zip(&y).map(|(a, b)| al * a + be * b).collect();
        let (px, py, pz) = (
            decompose_2d(&t, &x, [16, 24]).unwrap(),
            decompose_2d(&t, &y, [16, 24]).unwrap(),
            decompose_2d(&t, &z, [16, 24]).unwrap(),
        );
        for ((a, b), c) in px.layers().zip(py.layers()).zip(pz.layers()) {
            for ((u, v), w) in a.data.iter().zip(&b.data).zip(&c.data) {
                assert!((al * u + be * v - w).abs() <= 1e-13, "m={m}");
            }
        }
    }
}

/// The element convention of the issue: evaluating every layer's functions at
/// f(2^{j−L}u1 − k − o1)·g(2^{j−L}u0 − i − o0), periodised, and summing gives back the map's own
/// spline Σ C[i][k] N_m(u1 − k) N_m(u0 − i) (reference: that sum, evaluated directly).
#[test]
fn pyramid_eval_reproduces_the_maps_spline_periodic() {
    for m in 1..=3 {
        let b = BSpline::new(m).unwrap();
        let shape = [16usize, 24];
        let x = signal(11, shape[0] * shape[1], 1.0);
        let t = Transform::new(b.clone(), 3, Extension::Periodic);
        let p = decompose_2d(&t, &x, shape).unwrap();
        for s in 0..40 {
            let u0 = (s as f64 * 0.37 + 0.11) % 16.0;
            let u1 = (s as f64 * 0.61 + 0.05) % 24.0;
            let mut want = 0.0;
            for i in 0..shape[0] {
                for k in 0..shape[1] {
                    // periodised: sum over wraps
                    for w0 in -1..=1i64 {
                        for w1 in -1..=1i64 {
                            let a = b.phi(u0 - i as f64 - (w0 * 16) as f64);
                            let c = b.phi(u1 - k as f64 - (w1 * 24) as f64);
                            want += x[i * shape[1] + k] * a * c;
                        }
                    }
                }
            }
            let got = p.eval(&[u0, u1]);
            assert!(
                (got - want).abs() <= 1e-12,
                "m={m} u=({u0},{u1}) {got} {want}"
            );
        }
    }
}

/// Bit-identical output with 1, 2 and 8 threads.
#[test]
fn deterministic_across_thread_counts() {
    let shape = [64usize, 304]; // 304 ≥ the kernels' parallel lane threshold
    let x = signal(5, shape[0] * shape[1], 1.0);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut out = Vec::new();
            for (m, boundary) in [
                (3, Extension::Periodic),
                (2, Extension::Zero),
                (1, Extension::Periodic),
            ] {
                let t = Transform::new(BSpline::new(m).unwrap(), 3, boundary);
                let p = decompose_2d(&t, &x, shape).unwrap();
                for l in p.layers() {
                    out.extend(l.data.iter().map(|v| v.to_bits()));
                }
                out.extend(p.reconstruct().iter().map(|v| v.to_bits()));
            }
            out
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(8));
}

/// Sizes that the periodic mode cannot decompose are refused with the sizes that would work.
#[test]
fn incompatible_size_names_working_sizes() {
    let t = Transform::new(BSpline::new(2).unwrap(), 3, Extension::Periodic);
    let e = decompose_1d(&t, &vec![1.0f64; 20]).unwrap_err().to_string();
    assert!(
        e.contains("multiple of 2^3 = 8") && e.contains("16 or 24"),
        "{e}"
    );
    let mut x = vec![1.0f64; 16];
    x[5] = f64::NAN;
    let e = decompose_1d(&t, &x).unwrap_err().to_string();
    assert!(e.contains("[5]"), "{e}");
    let e = decompose_2d(&t, &vec![0.0f64; 16 * 12], [16, 12])
        .unwrap_err()
        .to_string();
    assert!(e.contains("axis 1"), "{e}");
}
