//! Stress cases of the B-spline machinery and Mallat's transform.
//!
//! References, all independent of the code under test:
//! - the Euler–Frobenius roots against `fixtures/stress/ef_roots.txt`, computed offline by
//!   mpmath at 80 digits from the exact rational coefficients (`fixtures/stress/ef_roots.py`);
//! - **exact projections**: a map synthesised from small integer coarse coefficients `c₀`
//!   with zero details, by this file's own periodic (or zero-extended) synthesis with the
//!   dyadic `p_k = C(m, k)/2^{m−1}` — every operation exact in f64 (checked: the sums stay
//!   below 2⁵³ ulps), scaled by a power of two to reach any magnitude. Its decomposition must
//!   return `c₀` and zero details; the error is `max|coefficient − exact| / max|c₀|`;
//! - round trips against the input itself (synthesis uses the closed-form `p`, `q`, not the
//!   analysis), for random maps of mixed magnitudes;
//! - the FIR analysis against the recursive filter: for m < 9 the taps come from the Cholesky
//!   `c_l` (no roots), an independent route; from m = 9 they are the recursive filter's impulse
//!   responses ([`analysis::FILTERS_FROM_ROOTS`]), so the comparison checks the periodic
//!   folding and the truncation only. Both are held to `2·α_m·B(m, L)`.
//!
//! The bound of a periodic transform of order `m` over `L` levels, relative to `max|x|`, is
//! `B(m, L) = 64·ε·L·κ_m` with `κ_m = (Σ|a_k| + Σ|b_k|)·(Σ|p_k| + Σ|q_k|)` (the norms of one
//! analysis and one synthesis step: a rounding error of ε per operation is amplified at most by
//! them), ε of the arithmetic; in 2D `2·α_m·B(m, L)` with `α_m = Σ|a_k| + Σ|b_k|` (the second
//! pass of a level amplifies the first pass' rounding).

use super::case::{max_err, Case, Extent};
use crate::bspline::{analysis, BSpline, MAX_ORDER};
use crate::num::rng::Lcg;
use crate::wavelet::{
    decompose_1d, decompose_2d, Extension, Filtering, Pyramid, Scalar, Transform,
};

const ROOTS: &str = include_str!("../../fixtures/stress/ef_roots.txt");

/// `κ_m` of the module documentation.
pub fn kappa(m: usize) -> f64 {
    let b = BSpline::new(m).expect("order in range");
    let f = analysis::analysis_filters(m);
    let an: f64 = f.a.iter().chain(&f.b).map(|v| v.abs()).sum();
    let syn: f64 = b.p().iter().chain(b.q()).map(|v| v.abs()).sum();
    an * syn
}

/// `α_m = Σ|a_k| + Σ|b_k|`, the norm of one analysis step: in 2D the rounding of the first
/// pass of a level is amplified by the second pass.
pub fn alpha(m: usize) -> f64 {
    let f = analysis::analysis_filters(m);
    f.a.iter().chain(&f.b).map(|v| v.abs()).sum()
}

/// `B(m, L)` of the module documentation for arithmetic of unit roundoff `eps`.
pub fn periodic_bound(m: usize, levels: usize, eps: f64) -> f64 {
    64.0 * eps * levels.max(1) as f64 * kappa(m)
}

fn p_taps(m: usize) -> Vec<f64> {
    (0..=m)
        .map(|k| {
            let c = (0..k).fold(1.0f64, |acc, i| acc * (m - i) as f64 / (i + 1) as f64);
            libm::ldexp(c, 1 - m as i32)
        })
        .collect()
}

/// One periodic synthesis step with zero details: `x_l = Σ_k p_{l−2k} c_{k mod h}`.
fn synth_periodic(c: &[f64], m: usize) -> Vec<f64> {
    let h = c.len();
    let p = p_taps(m);
    let mut x = vec![0.0; 2 * h];
    for (k, &ck) in c.iter().enumerate() {
        for (t, &pt) in p.iter().enumerate() {
            x[(2 * k + t) % (2 * h)] += pt * ck;
        }
    }
    x
}

/// Applies [`synth_periodic`] along both axes of a row-major `[r, s]` array.
fn synth_periodic_2d(c: &[f64], r: usize, s: usize, m: usize) -> Vec<f64> {
    let rows: Vec<f64> = c.chunks(s).flat_map(|row| synth_periodic(row, m)).collect();
    let s2 = 2 * s;
    let mut out = vec![0.0; 4 * r * s];
    for col in 0..s2 {
        let v: Vec<f64> = (0..r).map(|i| rows[i * s2 + col]).collect();
        for (i, x) in synth_periodic(&v, m).into_iter().enumerate() {
            out[i * s2 + col] = x;
        }
    }
    out
}

/// Small integers in [−8, 8], not all zero.
fn integers(rng: &mut Lcg, n: usize) -> Vec<f64> {
    let mut v: Vec<f64> = (0..n)
        .map(|_| (rng.next_u64() >> 60) as f64 - 8.0)
        .collect();
    v[0] = 7.0;
    v
}

/// Every value is an integer multiple of 2^{−L(m−1)} below 2⁵³ of those: the synthesis was
/// exact (no rounding happened), so the map is exactly `P^L c₀`.
fn exact_dyadic(x: &[f64], m: usize, levels: usize) -> bool {
    let unit = libm::ldexp(1.0, -((levels * (m - 1)) as i32));
    x.iter()
        .all(|&v| (v / unit).fract() == 0.0 && (v / unit).abs() < libm::ldexp(1.0, 53))
}

/// The coefficient error of a decomposition against `c₀` (approximation) and zero (details).
fn projection_error<T: Scalar>(p: &Pyramid<T>, c0: &[f64], scale: f64) -> f64 {
    let max_c = max_err(c0.iter().map(|v| (v * scale).abs()));
    let e_a = max_err(
        p.approx
            .data
            .iter()
            .zip(c0)
            .map(|(v, c)| super::case::rel_err(v.to_f64(), c * scale, max_c)),
    );
    let e_d = max_err(p.details.iter().flat_map(|l| {
        l.data
            .iter()
            .map(move |v| super::case::rel_err(v.to_f64(), 0.0, max_c))
    }));
    if p.approx.data.len() != c0.len() {
        return f64::NAN;
    }
    nan_or(e_a.max(e_d), e_a, e_d)
}

/// `v`, unless `a` or `b` is NaN.
fn nan_or(v: f64, a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        v
    }
}

fn roots_cases(out: &mut Vec<Case>) {
    for line in ROOTS.lines() {
        let mut it = line.split_whitespace();
        let m: usize = match it.next().and_then(|s| s.parse().ok()) {
            Some(m) => m,
            None => continue,
        };
        let want: Vec<f64> = it.filter_map(|s| s.parse().ok()).collect();
        let got = analysis::euler_frobenius_roots(m);
        let err = if got.len() != want.len() {
            f64::NAN
        } else {
            max_err(
                got.iter()
                    .zip(&want)
                    .map(|(g, w)| super::case::rel_err(*g, *w, w.abs())),
            )
        };
        out.push(Case::measured(
            "bspline",
            format!("Euler–Frobenius roots m = {m} (relative)"),
            err,
            128.0 * m as f64 * f64::EPSILON,
            "mpmath 80 digits from exact rationals (fixtures/stress/ef_roots.txt)",
        ));
    }
}

fn periodic_1d<T: Scalar>(
    out: &mut Vec<Case>,
    m: usize,
    levels: usize,
    exp2: i32,
    filtering: Filtering,
) {
    let family = if T::DTYPE == crate::io::Dtype::F64 {
        "wavelet periodic"
    } else {
        "wavelet periodic f32"
    };
    let h0 = 4usize;
    let mut rng = Lcg(0x5eed ^ (m as u64) << 8 ^ levels as u64);
    let c0 = integers(&mut rng, h0);
    let mut x = c0.clone();
    for _ in 0..levels {
        x = synth_periodic(&x, m);
    }
    let name = format!(
        "1D m = {m}, L = {levels}, n = {}, max|x| ≈ 2^{exp2}, {}",
        x.len(),
        match filtering {
            Filtering::Recursive => "recursive",
            Filtering::Fir => "FIR",
        }
    );
    let f32_exact = x.iter().all(|&v| (v as f32) as f64 == v);
    if !exact_dyadic(&x, m, levels) || (T::DTYPE != crate::io::Dtype::F64 && !f32_exact) {
        return; // the reference would not be exact: not a case
    }
    let scale = libm::ldexp(1.0, exp2 - 3);
    let xt: Vec<T> = x.iter().map(|&v| T::from_f64(v * scale)).collect();
    if xt.iter().zip(&x).any(|(a, &b)| a.to_f64() != b * scale) {
        return; // scaled below the type's precision: the reference would not be exact
    }
    let t = Transform::new(BSpline::new(m).unwrap(), levels, Extension::Periodic)
        .with_filtering(filtering);
    let bound = periodic_bound(m, levels, T::EPSILON);
    match decompose_1d(&t, &xt) {
        Ok(p) => {
            let e = projection_error(&p, &c0, scale);
            out.push(Case::measured(
                family,
                name.clone(),
                e,
                bound,
                "exact projection (own dyadic synthesis, exact in f64)",
            ));
            // round trip of the same map
            let rec = p.reconstruct();
            let mx = max_err(xt.iter().map(|v| v.to_f64().abs()));
            let e = max_err(
                rec.iter()
                    .zip(&xt)
                    .map(|(a, b)| super::case::rel_err(a.to_f64(), b.to_f64(), mx)),
            );
            out.push(Case::measured(
                family,
                format!("{name}, round trip"),
                e,
                bound,
                "the input map",
            ));
        }
        Err(e) => out.push(Case::unexpected(family, name, &e)),
    }
}

fn periodic_2d(out: &mut Vec<Case>, m: usize, levels: usize, exp2: i32) {
    let (r, s) = (2usize, 4usize);
    let mut rng = Lcg(0x2d ^ (m as u64) << 8 ^ levels as u64);
    let c0 = integers(&mut rng, r * s);
    let (mut x, mut rr, mut ss) = (c0.clone(), r, s);
    for _ in 0..levels {
        x = synth_periodic_2d(&x, rr, ss, m);
        rr *= 2;
        ss *= 2;
    }
    if !exact_dyadic(&x, 2 * m - 1, levels) {
        return;
    }
    let scale = libm::ldexp(1.0, exp2 - 3);
    let xs: Vec<f64> = x.iter().map(|v| v * scale).collect();
    if xs.iter().zip(&x).any(|(a, b)| a / scale != *b) {
        return;
    }
    let t = Transform::new(BSpline::new(m).unwrap(), levels, Extension::Periodic);
    let name = format!("2D m = {m}, L = {levels}, {rr}×{ss}, max|x| ≈ 2^{exp2}");
    match decompose_2d(&t, &xs, [rr, ss]) {
        Ok(p) => {
            let e = projection_error(&p, &c0, scale);
            out.push(Case::measured(
                "wavelet periodic",
                name,
                e,
                2.0 * alpha(m) * periodic_bound(m, levels, f64::EPSILON),
                "exact projection (own dyadic tensor synthesis)",
            ));
        }
        Err(e) => out.push(Case::unexpected("wavelet periodic", name, &e)),
    }
}

/// Random map of mixed magnitudes `u·10^k`, `k` uniform in `[lo, hi]`.
fn mixed(rng: &mut Lcg, n: usize, lo: i32, hi: i32) -> Vec<f64> {
    (0..n)
        .map(|_| {
            let k = lo + (rng.f() * (hi - lo + 1) as f64) as i32;
            rng.range(-1.0, 1.0) * libm::pow(10.0, k as f64)
        })
        .collect()
}

fn round_trip_mixed(out: &mut Vec<Case>, m: usize, lo: i32, hi: i32) {
    let mut rng = Lcg(0xabc ^ (m as u64) << 4);
    let x = mixed(&mut rng, 64, lo, hi);
    let t = Transform::new(BSpline::new(m).unwrap(), 3, Extension::Periodic);
    let name = format!("1D m = {m}, L = 3, mixed magnitudes 1e{lo}..1e{hi}, round trip");
    match decompose_1d(&t, &x) {
        Ok(p) => {
            let rec = p.reconstruct();
            let mx = max_err(x.iter().map(|v| v.abs()));
            let e = max_err(
                rec.iter()
                    .zip(&x)
                    .map(|(a, b)| super::case::rel_err(*a, *b, mx)),
            );
            out.push(Case::measured(
                "wavelet periodic",
                name,
                e,
                periodic_bound(m, 3, f64::EPSILON),
                "the input map (relative to max|x|)",
            ));
        }
        Err(e) => out.push(Case::unexpected("wavelet periodic", name, &e)),
    }
}

fn fir_vs_recursive(out: &mut Vec<Case>, m: usize) {
    let mut rng = Lcg(0xf1 ^ m as u64);
    let x: Vec<f64> = (0..128).map(|_| rng.range(-1.0, 1.0)).collect();
    let b = BSpline::new(m).unwrap();
    let t = Transform::new(b, 4, Extension::Periodic);
    let name = format!("1D m = {m}, L = 4, FIR vs recursive coefficients");
    match (
        decompose_1d(&t, &x),
        decompose_1d(&t.clone().with_filtering(Filtering::Fir), &x),
    ) {
        (Ok(a), Ok(f)) => {
            let e = max_err(
                a.layers()
                    .zip(f.layers())
                    .flat_map(|(la, lf)| la.data.iter().zip(&lf.data).map(|(u, v)| (u - v).abs())),
            );
            out.push(Case::measured(
                "wavelet periodic",
                name,
                e,
                2.0 * alpha(m) * periodic_bound(m, 4, f64::EPSILON),
                if m < analysis::FILTERS_FROM_ROOTS {
                    "FIR analysis (eq. 4.31 taps from the Cholesky c_l, no roots)"
                } else {
                    "FIR analysis (taps from the roots' impulse responses: checks folding and truncation only)"
                },
            ));
        }
        (Err(e), _) | (_, Err(e)) => out.push(Case::unexpected("wavelet periodic", name, &e)),
    }
}

/// Zero-extended: a map that is exactly the zero-extended synthesis of `c₀` (finite support)
/// has coefficients `c₀` and zero details; the transform truncates nothing of them.
fn zero_mode(out: &mut Vec<Case>, m: usize, levels: usize) {
    let mut rng = Lcg(0x2e70 ^ (m as u64) << 8 ^ levels as u64);
    let nc = 3usize;
    let c0 = integers(&mut rng, nc);
    // translations of c₀ at the coarsest level: [0, nc); the map covers [0, n)
    let p = p_taps(m);
    let mut x = c0.clone();
    for _ in 0..levels {
        let mut y = vec![0.0; 2 * x.len() + m];
        for (k, &ck) in x.iter().enumerate() {
            for (t, &pt) in p.iter().enumerate() {
                y[2 * k + t] += pt * ck;
            }
        }
        x = y;
    }
    if !exact_dyadic(&x, m, levels) {
        return;
    }
    let t = Transform::new(BSpline::new(m).unwrap(), levels, Extension::Zero);
    let name = format!("1D zero-extended m = {m}, L = {levels}, n = {}", x.len());
    match decompose_1d(&t, &x) {
        Ok(pyr) => {
            // the approximation spans [−(m−1), n_0 − 1]: c₀ sits at translations [0, nc)
            let lo = pyr.approx.offset[0];
            let max_c = max_err(c0.iter().map(|v| v.abs()));
            let e_a = max_err(pyr.approx.data.iter().enumerate().map(|(i, v)| {
                let k = lo + i as i64;
                let want = if k >= 0 && (k as usize) < nc {
                    c0[k as usize]
                } else {
                    0.0
                };
                super::case::rel_err(*v, want, max_c)
            }));
            let e_d = max_err(
                pyr.details
                    .iter()
                    .flat_map(|l| l.data.iter().map(|v| super::case::rel_err(*v, 0.0, max_c))),
            );
            out.push(Case::measured(
                "wavelet zero",
                name,
                nan_or(e_a.max(e_d), e_a, e_d),
                periodic_bound(m, levels, f64::EPSILON)
                    + 4.0 * levels as f64 * analysis::analysis_filters(m).dropped,
                "exact projection (own zero-extended dyadic synthesis)",
            ));
        }
        Err(e) => out.push(Case::unexpected("wavelet zero", name, &e)),
    }
}

/// A map whose true coefficients can exceed the largest double: either exact within the bound
/// (after the transform's power-of-two scaling) or refused naming `map magnitude`.
fn near_overflow(out: &mut Vec<Case>, m: usize) {
    let x: Vec<f64> = (0..16)
        .map(|i| if i % 2 == 0 { f64::MAX } else { -f64::MAX })
        .collect();
    let t = Transform::new(BSpline::new(m).unwrap(), 1, Extension::Periodic);
    let name = format!("1D m = {m}, L = 1, ±1.8e308 alternating");
    match decompose_1d(&t, &x) {
        Ok(p) => match p.try_reconstruct() {
            Ok(rec) => {
                let e = max_err(
                    rec.iter()
                        .zip(&x)
                        .map(|(a, b)| super::case::rel_err(*a, *b, f64::MAX)),
                );
                out.push(Case::measured(
                    "wavelet periodic",
                    format!("{name}, round trip"),
                    e,
                    periodic_bound(m, 1, f64::EPSILON),
                    "the input map",
                ));
            }
            Err(e) => out.push(Case::refusal(
                "wavelet periodic",
                format!("{name}, reconstruct"),
                Err::<(), _>(e),
                &["reconstructed map", "non-finite"],
            )),
        },
        Err(e) => out.push(Case::refusal(
            "wavelet periodic",
            name,
            Err::<(), _>(e),
            &["map magnitude"],
        )),
    }
}

fn refusals(out: &mut Vec<Case>) {
    out.push(Case::refusal(
        "bspline",
        "order m = 0",
        BSpline::new(0),
        &["order m", "16"],
    ));
    out.push(Case::refusal(
        "bspline",
        format!("order m = {}", MAX_ORDER + 1),
        BSpline::new(MAX_ORDER + 1),
        &["order m", "16"],
    ));
    let b = BSpline::new(2).unwrap();
    let x = vec![1.0; 64];
    out.push(Case::refusal(
        "wavelet periodic",
        "levels = 41",
        decompose_1d(&Transform::new(b.clone(), 41, Extension::Periodic), &x),
        &["levels", "40"],
    ));
    out.push(Case::refusal(
        "wavelet periodic",
        "n = 48 with 5 levels",
        decompose_1d(&Transform::new(b.clone(), 5, Extension::Periodic), &x[..48]),
        &["multiple of 2^5"],
    ));
    let mut y = x.clone();
    y[5] = f64::NAN;
    out.push(Case::refusal(
        "wavelet periodic",
        "a NaN sample",
        decompose_1d(&Transform::new(b.clone(), 2, Extension::Periodic), &y),
        &["non-finite", "[5]"],
    ));
    out.push(Case::refusal(
        "wavelet zero",
        "margin 2^20 + 1",
        decompose_1d(
            &Transform::new(b, 2, Extension::Zero).with_margin(crate::wavelet::MAX_MARGIN + 1),
            &x,
        ),
        &["margin"],
    ));
}

/// Every wavelet and B-spline case.
pub fn cases(extent: Extent) -> Vec<Case> {
    let mut out = Vec::new();
    roots_cases(&mut out);
    let orders: Vec<usize> = match extent {
        Extent::Quick => vec![1, 2, 3, 4, 6, 8, 9, 10, 11, 12, 14, 16],
        Extent::Full => (1..=MAX_ORDER).collect(),
    };
    let levels: &[usize] = match extent {
        Extent::Quick => &[1, 3],
        Extent::Full => &[1, 2, 3, 4, 6],
    };
    let exps: &[i32] = match extent {
        Extent::Quick => &[-1000, 0, 1020],
        Extent::Full => &[-1020, -1000, -500, 0, 500, 1000, 1020],
    };
    for &m in &orders {
        for &l in levels {
            for &e in exps {
                periodic_1d::<f64>(&mut out, m, l, e, Filtering::Recursive);
            }
            periodic_1d::<f64>(&mut out, m, l, 0, Filtering::Fir);
            for &e in &[-120, 0, 120] {
                periodic_1d::<f32>(&mut out, m, l, e, Filtering::Recursive);
            }
            periodic_2d(&mut out, m, l, 0);
        }
        periodic_2d(&mut out, m, 1, 1020);
        round_trip_mixed(&mut out, m, -300, 300);
        fir_vs_recursive(&mut out, m);
        zero_mode(&mut out, m, 2);
        near_overflow(&mut out, m);
    }
    refusals(&mut out);
    out
}
