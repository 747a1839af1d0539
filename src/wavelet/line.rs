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

/// Dot product with eight interleaved partial sums (a fixed order: deterministic).
#[inline]
fn dot<T: Scalar>(a: &[T], b: &[T]) -> T {
    let mut acc = [T::zero(); 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    let mut tail = T::zero();
    for (x, y) in ra.iter().zip(rb) {
        tail += *x * *y;
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])) + tail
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
    // (offset mod n, tap) pairs, taps longer than n folded with compensated sums
    let fold = |taps: &[f64], start: i64| -> Vec<(usize, T)> {
        let mut out = vec![(0.0f64, 0.0f64, false); n];
        for (i, &t) in taps.iter().enumerate() {
            let (s, c, used) = &mut out[(start + i as i64).rem_euclid(n as i64) as usize];
            let u = *s + t;
            *c += if s.abs() >= t.abs() {
                (*s - u) + t
            } else {
                (t - u) + *s
            };
            *s = u;
            *used = true;
        }
        out.into_iter()
            .enumerate()
            .filter(|(_, v)| v.2)
            .map(|(o, (s, c, _))| (o, T::from_f64(s + c)))
            .collect()
    };
    let fa = fold(&f.a, f.a_start);
    let fb = fold(&f.b, f.b_start);
    if w == 1 {
        for k in 0..h {
            let (mut ca, mut da) = (T::zero(), T::zero());
            for &(o, t) in &fa {
                ca += t * x[(2 * k + o) % n];
            }
            for &(o, t) in &fb {
                da += t * x[(2 * k + o) % n];
            }
            c[k] = ca;
            d[k] = da;
        }
        return;
    }
    c[..h * w].fill(T::zero());
    d[..h * w].fill(T::zero());
    for k in 0..h {
        let (ck, dk) = (&mut c[k * w..(k + 1) * w], &mut d[k * w..(k + 1) * w]);
        for &(o, t) in &fa {
            let l = (2 * k + o) % n;
            axpy(ck, t, &x[l * w..(l + 1) * w]);
        }
        for &(o, t) in &fb {
            let l = (2 * k + o) % n;
            axpy(dk, t, &x[l * w..(l + 1) * w]);
        }
    }
}

/// Number of terms of `Σ r^t` after which `|r|^t < ε/2`.
fn horizon(r: f64, eps: f64) -> usize {
    if r == 0.0 {
        return 1;
    }
    (libm::log(eps * 0.5) / libm::log(r.abs())).ceil().max(1.0) as usize
}

/// Lane counts from which a kernel splits its rows over rayon.
const PAR_LANES: usize = 256;

/// `y ← y / ((1 − r z)(1 − r z^{−1}))` periodically on `h` samples of `w` lanes (in place):
/// the causal recursion `y_k = x_k + r y_{k−1}` then the anticausal `y_k = x_k + r y_{k+1}`,
/// each started from its exact periodic initial value `Σ_t r^t x_{∓t} / (1 − r^h)` (the sum cut
/// where `|r|^t < ε/2`).
fn periodic_pole_pair<T: Scalar>(y: &mut [T], h: usize, w: usize, r: f64, eps: f64) {
    let tmax = horizon(r, eps).min(h);
    let denom = T::from_f64(1.0 / (1.0 - libm::pow(r, h as f64)));
    let rt = T::from_f64(r);
    if w == 1 {
        let mut acc = T::zero();
        let mut rp = T::from_f64(1.0);
        for t in 0..tmax {
            acc += rp * y[(h - t) % h];
            rp = rp * rt;
        }
        y[0] = acc * denom;
        for k in 1..h {
            y[k] = y[k] + rt * y[k - 1];
        }
        let mut acc = T::zero();
        let mut rp = T::from_f64(1.0);
        for t in 0..tmax {
            acc += rp * y[(h - 1 + t) % h];
            rp = rp * rt;
        }
        y[h - 1] = acc * denom;
        for k in (0..h - 1).rev() {
            y[k] = y[k] + rt * y[k + 1];
        }
        return;
    }
    let mut acc = vec![T::zero(); w];
    let mut rp = 1.0f64;
    for t in 0..tmax {
        let i = (h - t) % h;
        axpy(&mut acc, T::from_f64(rp), &y[i * w..(i + 1) * w]);
        rp *= r;
    }
    for (a, v) in acc.iter().zip(y[..w].iter_mut()) {
        *v = *a * denom;
    }
    for k in 1..h {
        let (prev, cur) = y[(k - 1) * w..(k + 1) * w].split_at_mut(w);
        axpy(cur, rt, prev);
    }
    acc.fill(T::zero());
    let mut rp = 1.0f64;
    for t in 0..tmax {
        let i = (h - 1 + t) % h;
        axpy(&mut acc, T::from_f64(rp), &y[i * w..(i + 1) * w]);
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

/// [`periodic_pole_pair`] on two single signals of the same length at once (two independent
/// recursion chains interleaved; the arithmetic of each is unchanged).
fn periodic_pole_pair_x2<T: Scalar>(y: &mut [T], z: &mut [T], r: f64, eps: f64) {
    let h = y.len();
    let tmax = horizon(r, eps).min(h);
    let denom = T::from_f64(1.0 / (1.0 - libm::pow(r, h as f64)));
    let rt = T::from_f64(r);
    let init = |v: &[T], forward: bool| -> T {
        let mut acc = T::zero();
        let mut rp = T::from_f64(1.0);
        for t in 0..tmax {
            let i = if forward {
                (h - t) % h
            } else {
                (h - 1 + t) % h
            };
            acc += rp * v[i];
            rp = rp * rt;
        }
        acc * denom
    };
    let (y0, z0) = (init(y, true), init(z, true));
    y[0] = y0;
    z[0] = z0;
    for k in 1..h {
        y[k] = y[k] + rt * y[k - 1];
        z[k] = z[k] + rt * z[k - 1];
    }
    let (y1, z1) = (init(y, false), init(z, false));
    y[h - 1] = y1;
    z[h - 1] = z1;
    for k in (0..h - 1).rev() {
        y[k] = y[k] + rt * y[k + 1];
        z[k] = z[k] + rt * z[k + 1];
    }
}

/// Periodic analysis by the recursive filter on the Euler–Frobenius roots (see
/// [`RecursiveAnalysis`]): short polyphase FIR filters (with the shift by `m − 1` folded into
/// their indices, since periodic filters commute with shifts), then `1/E` as a cascade of
/// pole pairs applied in place. Independent of [`analyze_periodic_fir`] (no `a_k`, `b_k`).
/// `n` must be even.
pub fn analyze_periodic_rec<T: Scalar>(
    x: &[T],
    n: usize,
    w: usize,
    r: &RecursiveAnalysis,
    c: &mut [T],
    d: &mut [T],
) {
    let h = n / 2;
    // c_k = Σ_j qo_j ce_{k+s−j} − qe_j co_{k+s−j};  d_k = Σ_j pe_j co_{k+s−j} − po_j ce_{k+s−j}
    // as lists of (tap, j, parity) for c and d
    let mut tc: Vec<(T, usize, usize)> = Vec::new();
    let mut td: Vec<(T, usize, usize)> = Vec::new();
    for (j, &v) in r.qo.iter().enumerate() {
        tc.push((T::from_f64(v * r.gain), j, 0));
    }
    for (j, &v) in r.qe.iter().enumerate() {
        tc.push((T::from_f64(-v * r.gain), j, 1));
    }
    for (j, &v) in r.pe.iter().enumerate() {
        td.push((T::from_f64(v * r.gain), j, 1));
    }
    for (j, &v) in r.po.iter().enumerate() {
        td.push((T::from_f64(-v * r.gain), j, 0));
    }
    let s = r.shift;
    // source sample index for output k and tap (j, parity)
    let src = |k: usize, j: usize, par: usize| -> usize {
        let i = (k + s + h - j % h) % h;
        2 * i + par
    };
    let fir = |k: usize, out: &mut [T], taps: &[(T, usize, usize)]| {
        out.fill(T::zero());
        for &(t, j, par) in taps {
            let i = src(k, j, par);
            axpy(out, t, &x[i * w..(i + 1) * w]);
        }
    };
    if w == 1 {
        // interior outputs (every source index k + s − j in [0, h)) index directly
        let jmax = tc.iter().chain(&td).map(|t| t.1).max().unwrap_or(0);
        for k in 0..h {
            let (mut a, mut b) = (T::zero(), T::zero());
            let base = k + s;
            if base >= jmax && base < h {
                for &(t, j, par) in &tc {
                    a += t * x[2 * (base - j) + par];
                }
                for &(t, j, par) in &td {
                    b += t * x[2 * (base - j) + par];
                }
            } else {
                for &(t, j, par) in &tc {
                    a += t * x[src(k, j, par)];
                }
                for &(t, j, par) in &td {
                    b += t * x[src(k, j, par)];
                }
            }
            c[k] = a;
            d[k] = b;
        }
        for &root in &r.roots {
            periodic_pole_pair_x2(&mut c[..h], &mut d[..h], root, T::EPSILON);
        }
        return;
    } else if w >= PAR_LANES {
        use rayon::prelude::*;
        c[..h * w]
            .par_chunks_mut(w)
            .zip(d[..h * w].par_chunks_mut(w))
            .enumerate()
            .for_each(|(k, (ck, dk))| {
                fir(k, ck, &tc);
                fir(k, dk, &td);
            });
    } else {
        for k in 0..h {
            fir(k, &mut c[k * w..(k + 1) * w], &tc);
            fir(k, &mut d[k * w..(k + 1) * w], &td);
        }
    }
    let (cc, dd) = (&mut c[..h * w], &mut d[..h * w]);
    let cascade = |y: &mut [T]| {
        for &root in &r.roots {
            periodic_pole_pair(y, h, w, root, T::EPSILON);
        }
    };
    if w >= PAR_LANES {
        rayon::join(|| cascade(cc), || cascade(dd));
    } else {
        cascade(cc);
        cascade(dd);
    }
}

/// Periodic synthesis: `out_l = Σ_k p_{l−2k} c_k + q_{l−2k} d_k`, indices modulo `2h`
/// (gathered per output sample: `t ≡ l (mod 2)`, `k = (l − t)/2 mod h`).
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
    let kidx = |l: usize, t: usize| -> usize {
        ((l as i64 - t as i64).div_euclid(2)).rem_euclid(h as i64) as usize
    };
    if w == 1 {
        let tmax = pt.len().max(qt.len());
        for (l, o) in out[..n].iter_mut().enumerate() {
            let mut acc = T::zero();
            if l >= tmax {
                let mut t = l % 2;
                while t < pt.len() {
                    acc += pt[t] * c[(l - t) / 2];
                    t += 2;
                }
                let mut t = l % 2;
                while t < qt.len() {
                    acc += qt[t] * d[(l - t) / 2];
                    t += 2;
                }
                *o = acc;
                continue;
            }
            let mut t = l % 2;
            while t < pt.len() {
                acc += pt[t] * c[kidx(l, t)];
                t += 2;
            }
            let mut t = l % 2;
            while t < qt.len() {
                acc += qt[t] * d[kidx(l, t)];
                t += 2;
            }
            *o = acc;
        }
        return;
    }
    let row = |l: usize, o: &mut [T]| {
        o.fill(T::zero());
        let mut t = l % 2;
        while t < pt.len() {
            let k = kidx(l, t);
            axpy(o, pt[t], &c[k * w..(k + 1) * w]);
            t += 2;
        }
        let mut t = l % 2;
        while t < qt.len() {
            let k = kidx(l, t);
            axpy(o, qt[t], &d[k * w..(k + 1) * w]);
            t += 2;
        }
    };
    if w >= PAR_LANES {
        use rayon::prelude::*;
        out[..n * w]
            .par_chunks_mut(w)
            .enumerate()
            .for_each(|(l, o)| row(l, o));
    } else {
        for l in 0..n {
            row(l, &mut out[l * w..(l + 1) * w]);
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
            // l = 2k + start + t must lie in xs
            let t0 = (xs.lo - 2 * k - start).max(0);
            let t1 = (xs.hi() - 2 * k - start).min(tt.len() as i64);
            if w == 1 {
                if t1 > t0 {
                    let l0 = (2 * k + start + t0 - xs.lo) as usize;
                    let n = (t1 - t0) as usize;
                    out[i] = dot(&tt[t0 as usize..t1 as usize], &x[l0..l0 + n]);
                }
                continue;
            }
            let o = &mut out[i * w..(i + 1) * w];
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
            if w == 1 {
                let v = x[i];
                let base = 2 * k - os.lo;
                if base >= 0 && base as usize + tt.len() <= os.len {
                    let b = base as usize;
                    for (o, &tv) in out[b..b + tt.len()].iter_mut().zip(&tt) {
                        *o += tv * v;
                    }
                    continue;
                }
            }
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
