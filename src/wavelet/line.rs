//! One-dimensional Mallat steps (eq. 4.28 and its inverse) on batches of signals.
//!
//! Every kernel works on `w` interleaved signals ("lanes"): sample `i` of lane `t` is at
//! `x[i·w + t]`. A single signal is `w = 1`; the columns of a row-major 2D array are its rows
//! taken as lanes, so the axis-0 pass of the 2D transform streams contiguous rows.
//!
//! Error model (per step, relative to `max|x|`): FIR analysis ≤ (taps·ε + dropped)·Σ|a|;
//! recursive analysis ≤ (8m + 2·Σ_i 1/(1 − |r_i|))·ε·gain; synthesis ≤ (m + 1)·ε·(Σ|p| + Σ|q|).
//! The round-trip bound the tests assert is `16·ε·log2(n)·max|x|`.

use super::scalar::Scalar;
use crate::bspline::analysis::{AnalysisFilters, RecursiveAnalysis};

#[inline]
fn axpy<T: Scalar>(y: &mut [T], a: T, x: &[T]) {
    for (yi, &xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

fn to_t<T: Scalar>(v: &[f64], scale: f64) -> Vec<T> {
    v.iter().map(|&x| T::from_f64(x * scale)).collect()
}

/// Periodic analysis by the truncated FIR filters: `c_k = Σ_l a_{l−2k} x_{l mod n}`,
/// `d_k = Σ_l b_{l−2k} x_{l mod n}`, `k = 0..n/2`. Filters longer than `n` are folded modulo `n`
/// first (exact: the periodised infinite filter, to the truncation). `n` must be even.
pub fn analyze_periodic_fir<T: Scalar>(
    x: &[T],
    n: usize,
    w: usize,
    f: &AnalysisFilters,
    c: &mut [T],
    d: &mut [T],
) {
    let h = n / 2;
    let fold = |taps: &[f64], start: i64| -> Vec<T> {
        // compensated (Neumaier) accumulation: the folded taps are exact to one rounding
        let mut out = vec![(0.0f64, 0.0f64); n];
        for (i, &t) in taps.iter().enumerate() {
            let (s, c) = &mut out[(start + i as i64).rem_euclid(n as i64) as usize];
            let u = *s + t;
            *c += if s.abs() >= t.abs() {
                (*s - u) + t
            } else {
                (t - u) + *s
            };
            *s = u;
        }
        out.into_iter().map(|(s, c)| T::from_f64(s + c)).collect()
    };
    let fa = fold(&f.a, f.a_start);
    let fb = fold(&f.b, f.b_start);
    c[..h * w].fill(T::zero());
    d[..h * w].fill(T::zero());
    for k in 0..h {
        let (ck, dk) = (&mut c[k * w..(k + 1) * w], &mut d[k * w..(k + 1) * w]);
        for t in 0..n {
            let l = (2 * k + t) % n;
            let xl = &x[l * w..(l + 1) * w];
            if fa[t].to_f64() != 0.0 {
                axpy(ck, fa[t], xl);
            }
            if fb[t].to_f64() != 0.0 {
                axpy(dk, fb[t], xl);
            }
        }
    }
}

/// Number of terms of `Σ r^t` after which `|r|^t < ε/2`.
fn horizon(r: f64, eps: f64) -> usize {
    if r == 0.0 {
        return 1;
    }
    ((eps * 0.5).ln() / r.abs().ln()).ceil().max(1.0) as usize
}

/// `y ← y / ((1 − r z)(1 − r z^{−1}))` periodically on `h` samples of `w` lanes (in place):
/// the causal recursion `y_k = x_k + r y_{k−1}` then the anticausal `y_k = x_k + r y_{k+1}`,
/// each started from its exact periodic initial value `Σ_t r^t x_{∓t} / (1 − r^h)` (the sum cut
/// where `|r|^t < ε/2`).
fn periodic_pole_pair<T: Scalar>(y: &mut [T], h: usize, w: usize, r: f64, eps: f64, acc: &mut [T]) {
    let tmax = horizon(r, eps).min(h);
    let denom = T::from_f64(1.0 / (1.0 - libm::pow(r, h as f64)));
    let rt = T::from_f64(r);
    // causal
    acc.fill(T::zero());
    let mut rp = 1.0f64;
    for t in 0..tmax {
        let i = (h - t) % h;
        axpy(acc, T::from_f64(rp), &y[i * w..(i + 1) * w]);
        rp *= r;
    }
    for (a, v) in acc.iter().zip(y[..w].iter_mut()) {
        *v = *a * denom;
    }
    for k in 1..h {
        let (prev, cur) = y[(k - 1) * w..(k + 1) * w].split_at_mut(w);
        axpy(cur, rt, prev);
    }
    // anticausal
    acc.fill(T::zero());
    let mut rp = 1.0f64;
    for t in 0..tmax {
        let i = (h - 1 + t) % h;
        axpy(acc, T::from_f64(rp), &y[i * w..(i + 1) * w]);
        rp *= r;
    }
    for (a, v) in acc.iter().zip(y[(h - 1) * w..h * w].iter_mut()) {
        *v = *a * denom;
    }
    for k in (0..h.saturating_sub(1)).rev() {
        let (cur, next) = y[k * w..(k + 2) * w].split_at_mut(w);
        axpy(cur, rt, next);
    }
}

/// Periodic analysis by the recursive filter on the Euler–Frobenius roots (see
/// [`RecursiveAnalysis`]): short polyphase FIR filters, then `1/E` as a cascade of pole pairs,
/// then the shift by `m − 1`. Independent of [`analyze_periodic_fir`] (no `a_k`, `b_k`).
/// `n` must be even. `scratch` needs `n·w + w` elements.
pub fn analyze_periodic_rec<T: Scalar>(
    x: &[T],
    n: usize,
    w: usize,
    r: &RecursiveAnalysis,
    c: &mut [T],
    d: &mut [T],
    scratch: &mut Vec<T>,
) {
    let h = n / 2;
    scratch.clear();
    scratch.resize(n * w + w, T::zero());
    let (u, rest) = scratch.split_at_mut(h * w);
    let (v, acc) = rest.split_at_mut(h * w);
    let qo: Vec<T> = to_t(&r.qo, r.gain);
    let qe: Vec<T> = to_t(&r.qe, -r.gain);
    let pe: Vec<T> = to_t(&r.pe, r.gain);
    let po: Vec<T> = to_t(&r.po, -r.gain);
    // u_k = Σ_j qo_j ce_{k−j} − qe_j co_{k−j};  v_k = Σ_j pe_j co_{k−j} − po_j ce_{k−j}
    for k in 0..h {
        let uk = &mut u[k * w..(k + 1) * w];
        for (j, &t) in qo.iter().enumerate() {
            let i = (k + h * (j / h + 1) - j) % h;
            axpy(uk, t, &x[2 * i * w..(2 * i + 1) * w]);
        }
        for (j, &t) in qe.iter().enumerate() {
            let i = (k + h * (j / h + 1) - j) % h;
            axpy(uk, t, &x[(2 * i + 1) * w..(2 * i + 2) * w]);
        }
        let vk = &mut v[k * w..(k + 1) * w];
        for (j, &t) in pe.iter().enumerate() {
            let i = (k + h * (j / h + 1) - j) % h;
            axpy(vk, t, &x[(2 * i + 1) * w..(2 * i + 2) * w]);
        }
        for (j, &t) in po.iter().enumerate() {
            let i = (k + h * (j / h + 1) - j) % h;
            axpy(vk, t, &x[2 * i * w..(2 * i + 1) * w]);
        }
    }
    for &root in &r.roots {
        periodic_pole_pair(u, h, w, root, T::EPSILON, acc);
        periodic_pole_pair(v, h, w, root, T::EPSILON, acc);
    }
    for k in 0..h {
        let s = (k + r.shift) % h;
        c[k * w..(k + 1) * w].copy_from_slice(&u[s * w..(s + 1) * w]);
        d[k * w..(k + 1) * w].copy_from_slice(&v[s * w..(s + 1) * w]);
    }
}

/// Periodic synthesis: `out_l = Σ_k p_{l−2k} c_k + q_{l−2k} d_k`, indices modulo `2h`.
pub fn synthesize_periodic<T: Scalar>(
    c: &[T],
    d: &[T],
    h: usize,
    w: usize,
    p: &[f64],
    q: &[f64],
    out: &mut [T],
) {
    let n = 2 * h;
    let pt: Vec<T> = to_t(p, 1.0);
    let qt: Vec<T> = to_t(q, 1.0);
    out[..n * w].fill(T::zero());
    for k in 0..h {
        let ck = &c[k * w..(k + 1) * w];
        let dk = &d[k * w..(k + 1) * w];
        for (t, &pv) in pt.iter().enumerate() {
            let l = (2 * k + t) % n;
            axpy(&mut out[l * w..(l + 1) * w], pv, ck);
        }
        for (t, &qv) in qt.iter().enumerate() {
            let l = (2 * k + t) % n;
            axpy(&mut out[l * w..(l + 1) * w], qv, dk);
        }
    }
}

/// A finite run of translations `[lo, lo + len)` along one axis: array element `i` is the
/// coefficient of translation `lo + i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Span {
    pub lo: i64,
    pub len: usize,
}

impl Span {
    pub fn new(lo: i64, len: usize) -> Self {
        Span { lo, len }
    }
    pub fn hi(&self) -> i64 {
        self.lo + self.len as i64
    }
}

/// Zero-extended analysis of a finite signal `x` on translations `xs` (zero elsewhere): the
/// exact `c_k = Σ_l a_{l−2k} x_l` for `k ∈ cs` and `d_k = Σ_l b_{l−2k} x_l` for `k ∈ ds`
/// (exact up to the FIR truncation, whose dropped taps sum below ε).
pub fn analyze_zero<T: Scalar>(
    x: &[T],
    xs: Span,
    w: usize,
    f: &AnalysisFilters,
    cs: Span,
    c: &mut [T],
    ds: Span,
    d: &mut [T],
) {
    let one = |taps: &[f64], start: i64, span: Span, out: &mut [T]| {
        let tt: Vec<T> = to_t(taps, 1.0);
        out[..span.len * w].fill(T::zero());
        for i in 0..span.len {
            let k = span.lo + i as i64;
            let o = &mut out[i * w..(i + 1) * w];
            // l = 2k + start + t must lie in xs
            let t0 = (xs.lo - 2 * k - start).max(0);
            let t1 = (xs.hi() - 2 * k - start).min(tt.len() as i64);
            for t in t0..t1 {
                let li = (2 * k + start + t - xs.lo) as usize;
                axpy(o, tt[t as usize], &x[li * w..(li + 1) * w]);
            }
        }
    };
    one(&f.a, f.a_start, cs, c);
    one(&f.b, f.b_start, ds, d);
}

/// The translations where `Σ_k p_{l−2k} c_k + q_{l−2k} d_k` can be non-zero.
pub fn synthesis_span(cs: Span, ds: Span, m: usize) -> Span {
    let lo = (2 * cs.lo).min(2 * ds.lo);
    let hi_c = 2 * (cs.hi() - 1) + m as i64 + 1;
    let hi_d = 2 * (ds.hi() - 1) + 3 * m as i64 - 1;
    let hi = if cs.len == 0 {
        hi_d
    } else if ds.len == 0 {
        hi_c
    } else {
        hi_c.max(hi_d)
    };
    let lo = if cs.len == 0 {
        2 * ds.lo
    } else if ds.len == 0 {
        2 * cs.lo
    } else {
        lo
    };
    Span::new(lo, (hi - lo).max(0) as usize)
}

/// Zero-extended synthesis onto translations `os` (taps falling outside `os` are dropped; use
/// [`synthesis_span`] for the full support).
#[allow(clippy::too_many_arguments)]
pub fn synthesize_zero<T: Scalar>(
    c: &[T],
    cs: Span,
    d: &[T],
    ds: Span,
    w: usize,
    p: &[f64],
    q: &[f64],
    os: Span,
    out: &mut [T],
) {
    out[..os.len * w].fill(T::zero());
    let mut one = |x: &[T], xs: Span, taps: &[f64]| {
        let tt: Vec<T> = to_t(taps, 1.0);
        for i in 0..xs.len {
            let k = xs.lo + i as i64;
            let xk = &x[i * w..(i + 1) * w];
            for (t, &tv) in tt.iter().enumerate() {
                let l = 2 * k + t as i64 - os.lo;
                if l >= 0 && (l as usize) < os.len {
                    let l = l as usize;
                    axpy(&mut out[l * w..(l + 1) * w], tv, xk);
                }
            }
        }
    };
    one(c, cs, p);
    one(d, ds, q);
}
