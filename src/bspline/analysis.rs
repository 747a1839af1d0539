//! Analysis (decomposition) sequences `a_k`, `b_k` of the semi-orthogonal B-spline wavelets
//! (thesis eq. 4.28, 4.30–4.37), derived from the centred Euler–Frobenius polynomial.
//!
//! # Conventions
//! The thesis' unnormalised convention ([`crate::bspline`]): a level-`j` coefficient multiplies
//! `N_m(2^j x − k)`. Decomposition (eq. 4.28) is `c_{j−1,k} = Σ_l a_{l−2k} c_{j,l}`,
//! `d_{j−1,k} = Σ_l b_{l−2k} c_{j,l}`; reconstruction is
//! `c_{j,l} = Σ_k p_{l−2k} c_{j−1,k} + q_{l−2k} d_{j−1,k}`. Then `Σ a_k = 1`, `Σ b_k = 0`.
//!
//! The centred Euler–Frobenius polynomial of order `2m` is
//! `E(z) = Σ_{k=−(m−1)}^{m−1} N_{2m}(m + k) z^k` (palindromic, positive on the unit circle), and
//! `c_l` are the coefficients of its inverse Laurent series on the annulus containing the unit
//! circle (eq. 4.32, read with order `2m` and the centred polynomial). Eq. 4.31 then gives
//! `a_k = ½(−1)^{k+1} Σ_l q_{2m−1−k−2l} c_l` and `b_k = −½(−1)^{k+1} Σ_l p_{2m−1−k−2l} c_l`.
//! (With the non-centred `Σ N_{2m}(k) z^k` the same formulas return sequences shifted by `2m`
//! taps: see `notes/errata.md`.)
//!
//! The determinant of the synthesis polyphase matrix is `P_e(z)Q_o(z) − Q_e(z)P_o(z) =
//! −2 z^{m−1} E(z)` (checked in the tests), so the analysis is a short FIR filter followed by
//! `1/E(z)`, which factors over the `m − 1` roots `r_i ∈ (−1, 0)` of `E` inside the unit circle:
//! `1/E(z) = G · Π_i 1/((1 − r_i z)(1 − r_i z^{−1}))`, `G = Π_i(−r_i) / N_{2m}(2m − 1)`.
//! That is the recursive filter ([`RecursiveAnalysis`]) that makes the periodic transform fast.
//!
//! Two independent routes to the same sequences, checked against each other in the tests:
//! - [`inverse_euler_frobenius`]: `c_l` by banded Cholesky of the Toeplitz matrix of `E` (no roots);
//!   for `m = 2` and `m = 3` the thesis' closed forms eq. 4.33 and 4.34–4.37 ([`c_linear`],
//!   [`c_quadratic`]);
//! - [`euler_frobenius_roots`]: the roots, by Newton's method on `E` written in `w = z + 1/z`.

use super::BSpline;
use std::sync::OnceLock;

/// Coefficients `e_k = N_{2m}(m + k)`, `k = 0..m` (the centred Euler–Frobenius polynomial is
/// `e_0 + Σ_{k≥1} e_k (z^k + z^{−k})`). Each is exact to 6·m·ε relative.
pub fn euler_frobenius(m: usize) -> Vec<f64> {
    (0..m)
        .map(|k| super::n_eval(2 * m, (m + k) as f64))
        .collect()
}

/// Evaluates `E(e^{iω}) = e_0 + 2 Σ e_k cos(kω)` (real, ≥ E(−1) > 0).
pub fn ef_on_circle(e: &[f64], omega: f64) -> f64 {
    e[0] + 2.0
        * e.iter()
            .enumerate()
            .skip(1)
            .map(|(k, &v)| v * libm::cos(k as f64 * omega))
            .sum::<f64>()
}

/// `c_l`, `l = 0..=lmax` (symmetric: `c_{−l} = c_l`), the coefficients of `1/E(z)` (eq. 4.32),
/// as the central column of the inverse of the finite symmetric positive-definite banded
/// Toeplitz matrix `T_{ij} = e_{|i−j|}` of size `2L + 1`, `L = 2·lmax + 400`, by banded Cholesky
/// factorisation and substitution. The substitutions are the stable first-order-mode
/// recursions of the spectral factor, so the geometric tails come out with relative accuracy;
/// the truncation of `T` perturbs `c_l` by `O(|r_1|^{2(L − l)})` relative (negligible). Absolute
/// error ≤ 8·m·ε·|c_l| + 4·ε·c_0·|r_1|^l. This route uses no roots: it is the independent
/// reference for [`euler_frobenius_roots`] and the recursive filter.
pub fn inverse_euler_frobenius(m: usize, lmax: usize) -> Vec<f64> {
    let e = euler_frobenius(m);
    let half = 2 * lmax + 400;
    let n = 2 * half + 1;
    let bw = m - 1;
    // l[i][d] = L_{i, i−d}
    let mut l = vec![0.0f64; n * m];
    for i in 0..n {
        for d in (0..=bw.min(i)).rev() {
            let j = i - d;
            let mut s = e[d];
            // Σ_k L_ik L_jk over k in [max(i, j) − bw, j)
            let k0 = i.saturating_sub(bw);
            for k in k0..j {
                s -= l[i * m + (i - k)] * l[j * m + (j - k)];
            }
            if d == 0 {
                l[i * m] = s.sqrt();
            } else {
                l[i * m + d] = s / l[j * m];
            }
        }
    }
    // forward: L y = e_c
    let c = half;
    let mut y = vec![0.0f64; n];
    for i in c..n {
        let mut s = if i == c { 1.0 } else { 0.0 };
        for d in 1..=bw.min(i - c) {
            s -= l[i * m + d] * y[i - d];
        }
        y[i] = s / l[i * m];
    }
    // backward: Lᵀ x = y
    let mut x = vec![0.0f64; n];
    for i in (0..n).rev() {
        let mut s = y[i];
        for d in 1..=bw {
            if i + d < n {
                s -= l[(i + d) * m + d] * x[i + d];
            }
        }
        x[i] = s / l[i * m];
    }
    (0..=lmax).map(|k| x[c + k]).collect()
}

/// Thesis eq. 4.33: `c_{l,4} = (−1)^l √3 (2 − √3)^{|l|}` (m = 2).
pub fn c_linear(l: i64) -> f64 {
    let s3 = 3f64.sqrt();
    let sign = if l % 2 == 0 { 1.0 } else { -1.0 };
    sign * s3 * libm::pow(2.0 - s3, l.unsigned_abs() as f64)
}

/// Thesis eq. 4.34–4.37 (m = 3), with `β_1`, `γ_1` the roots inside the unit circle:
/// `c_{l,6} = 120/(α_1 − α_2) · (β_1^{|l|}/(β_1 − β_2) − γ_1^{|l|}/(γ_1 − γ_2))`.
pub fn c_quadratic(l: i64) -> f64 {
    let s = 105f64.sqrt();
    let (a1, a2) = (-13.0 + s, -13.0 - s);
    let b1 = 0.5 * (a1 + (a1 * a1 - 4.0).sqrt());
    let b2 = 0.5 * (a1 - (a1 * a1 - 4.0).sqrt());
    let g1 = 0.5 * (a2 + (a2 * a2 - 4.0).sqrt());
    let g2 = 0.5 * (a2 - (a2 * a2 - 4.0).sqrt());
    let n = l.unsigned_abs() as f64;
    120.0 / (a1 - a2) * (libm::pow(b1, n) / (b1 - b2) - libm::pow(g1, n) / (g1 - g2))
}

/// `p(z) = z^{m−1}·E(z) = Σ_{j=0}^{2m−2} e_{|j−(m−1)|} z^j` evaluated by compensated Horner
/// (Graillat–Langlois–Louvet: the error-free transformations `two_sum` / `two_prod` by fused
/// multiply–add), together with `p'(z)` by plain Horner. The value is as accurate as if computed
/// in twice the working precision, then rounded: `|p̂ − p| ≤ ε|p| + γ_{4n}²·Σ|e_j z^j|`.
fn ef_poly_compensated(e: &[f64], z: f64) -> (f64, f64) {
    let m = e.len();
    let coef = |j: usize| e[(j as i64 - (m as i64 - 1)).unsigned_abs() as usize];
    let deg = 2 * m - 2;
    let (mut s, mut c) = (coef(deg), 0.0f64);
    let mut dp = 0.0f64;
    for j in (0..deg).rev() {
        dp = dp * z + s;
        // s·z + coef(j) with its rounding errors
        let p = s * z;
        let pe = s.mul_add(z, -p);
        let t = p + coef(j);
        let bb = t - p;
        let se = (p - (t - bb)) + (coef(j) - bb);
        s = t;
        c = c * z + (pe + se);
    }
    (s + c, dp)
}

/// `E` rewritten as a polynomial in `w = z + 1/z` (coefficients lowest degree first, degree
/// `m − 1`), via `z^k + z^{−k} = D_k(w)`, `D_0 = 2`, `D_1 = w`, `D_{k+1} = w D_k − D_{k−1}`.
fn ef_in_w(m: usize) -> Vec<f64> {
    let e = euler_frobenius(m);
    let mut out = vec![0.0; m];
    out[0] = e[0];
    let mut d_prev = vec![2.0];
    let mut d = vec![0.0, 1.0];
    for (k, &ek) in e.iter().enumerate().skip(1) {
        for (i, &c) in d.iter().enumerate() {
            out[i] += ek * c;
        }
        if k + 1 < m {
            let mut next = vec![0.0; d.len() + 1];
            for (i, &c) in d.iter().enumerate() {
                next[i + 1] += c;
            }
            for (i, &c) in d_prev.iter().enumerate() {
                next[i] -= c;
            }
            d_prev = std::mem::replace(&mut d, next);
        }
    }
    out
}

fn horner_with_derivative(c: &[f64], x: f64) -> (f64, f64) {
    let (mut p, mut dp) = (0.0, 0.0);
    for &v in c.iter().rev() {
        dp = dp * x + p;
        p = p * x + v;
    }
    (p, dp)
}

/// The roots of [`euler_frobenius_roots`] for `m < FILTERS_FROM_ROOTS`, through `w`.
///
/// Method: `E` in `w = z + 1/z` is a real-rooted polynomial with all roots `< −2`; Newton's
/// method started left of every root (Cauchy's bound) converges monotonically to the leftmost
/// root, which is deflated; every root is then polished by Newton on the undeflated polynomial,
/// and mapped back by `r = 2 / (w − √(w² − 4))` (no cancellation). Relative error of each root
/// ≤ 64·m·ε (tested through `|E(r)|`, the closed forms and mpmath). From `m = 9` the
/// polynomial in `w` is too ill-conditioned (its coefficients grow like `4^m` while the roots
/// crowd near `w = −2`) and this route loses every digit: [`roots_in_z`] takes over there.
fn roots_in_w(m: usize) -> Vec<f64> {
    let full = ef_in_w(m);
    let mut poly = full.clone();
    let mut ws = Vec::with_capacity(m.saturating_sub(1));
    while poly.len() > 1 {
        let lead = *poly.last().unwrap();
        let bound = 1.0
            + poly[..poly.len() - 1]
                .iter()
                .map(|c| (c / lead).abs())
                .fold(0.0, f64::max);
        let mut x = -bound;
        for _ in 0..500 {
            let (p, dp) = horner_with_derivative(&poly, x);
            if dp == 0.0 {
                break;
            }
            let nx = x - p / dp;
            if !(nx > x) {
                break; // monotone convergence from the left has stalled: at the root
            }
            x = nx;
        }
        // polish on the undeflated polynomial
        for _ in 0..4 {
            let (p, dp) = horner_with_derivative(&full, x);
            if dp != 0.0 {
                x -= p / dp;
            }
        }
        ws.push(x);
        // deflate by (w − x): synthetic division
        let n = poly.len() - 1;
        let mut q = vec![0.0; n];
        let mut carry = 0.0;
        for i in (0..n).rev() {
            carry = poly[i + 1] + carry * x;
            q[i] = carry;
        }
        poly = q;
    }
    // leftmost w first gives the smallest |r| first; return the largest magnitude first
    ws.iter()
        .rev()
        .map(|&w| 2.0 / (w - (w * w - 4.0).sqrt()))
        .collect()
}

/// The `m − 1` roots of the centred Euler–Frobenius polynomial inside the unit circle, all real
/// in `(−1, 0)`, ordered from the largest magnitude down (`m = 2`: `√3 − 2`; `m = 3`: `β_1`,
/// `γ_1` of eq. 4.36–4.37). The other `m − 1` roots are their reciprocals.
///
/// Two routes, each where it is accurate: for `m < FILTERS_FROM_ROOTS`, Newton on `E` written
/// in `w = z + 1/z` (`roots_in_w`); from `m = FILTERS_FROM_ROOTS` on, Newton directly in `z`
/// (`roots_in_z`), where the polynomial in `w` is too ill-conditioned. Both are tested against
/// mpmath, and against each other where both are accurate.
pub fn euler_frobenius_roots(m: usize) -> Vec<f64> {
    if m < 2 {
        return Vec::new();
    }
    if m < FILTERS_FROM_ROOTS {
        roots_in_w(m)
    } else {
        roots_in_z(m)
    }
}

/// The roots of [`euler_frobenius_roots`] directly in `z`, accurate for every order.
///
/// Method: `p(z) = z^{m−1} E(z)` has `2m − 2` simple real negative roots, so Newton's method
/// started right of every root (`z = 0`, where `p = e_{m−1} > 0`) decreases monotonically to the
/// root nearest zero. That root is divided out by forward deflation (stable when the roots are
/// removed smallest magnitude first) and the next is found the same way; each root is then
/// polished by Newton on the undeflated `p` evaluated by compensated Horner
/// ([`ef_poly_compensated`]). The `m − 1` smallest roots are the ones inside the unit circle.
/// Valid for every order `1 ≤ m ≤ MAX_ORDER` (roots span `−0.86` to `−5e−10` at m = 16).
/// `|E(r)| ≤ 64·m·ε·Σ|terms|` (tested), and the relative error of each root is ≤ 128·m·ε
/// (tested against mpmath at 80 digits from the exact rational coefficients; the coefficients
/// `e_k` themselves carry 6·m·ε, which dominates).
fn roots_in_z(m: usize) -> Vec<f64> {
    let e = euler_frobenius(m);
    let deg = 2 * m - 2;
    // coefficients, highest degree first
    let mut poly: Vec<f64> = (0..=deg)
        .rev()
        .map(|j| e[(j as i64 - (m as i64 - 1)).unsigned_abs() as usize])
        .collect();
    let horner = |c: &[f64], x: f64| -> (f64, f64) {
        let (mut p, mut dp) = (0.0f64, 0.0f64);
        for &v in c {
            dp = dp * x + p;
            p = p * x + v;
        }
        (p, dp)
    };
    let mut roots = Vec::with_capacity(m - 1);
    let mut x = 0.0f64;
    for _ in 0..m - 1 {
        // monotone Newton from the right of every remaining root
        for _ in 0..2000 {
            let (p, dp) = horner(&poly, x);
            if p == 0.0 || dp == 0.0 {
                break;
            }
            let nx = x - p / dp;
            if !(nx < x) {
                break; // stalled: at the root to rounding
            }
            x = nx;
        }
        // polish on the undeflated polynomial (compensated evaluation)
        for _ in 0..6 {
            let (p, dp) = ef_poly_compensated(&e, x);
            if p == 0.0 || dp == 0.0 {
                break;
            }
            let nx = x - p / dp;
            if nx == x {
                break;
            }
            x = nx;
        }
        roots.push(x);
        // forward deflation by (z − x): synthetic division from the leading coefficient
        let mut q = Vec::with_capacity(poly.len() - 1);
        let mut carry = 0.0f64;
        for &c in &poly[..poly.len() - 1] {
            carry = carry * x + c;
            q.push(carry);
        }
        poly = q;
        // every remaining root lies left of x: Newton restarts from x
    }
    roots.reverse();
    roots
}

/// Truncated analysis filters: `a[i]` is `a_{a_start + i}`, `b[i]` is `b_{b_start + i}`.
#[derive(Clone, Debug, PartialEq)]
pub struct AnalysisFilters {
    pub m: usize,
    pub a: Vec<f64>,
    pub a_start: i64,
    pub b: Vec<f64>,
    pub b_start: i64,
    /// Σ|a_k| + Σ|b_k| over the taps dropped by the truncation (estimated from the computed
    /// sequences over a wider window): the truncation's contribution to the error of one
    /// decomposition step is ≤ `dropped · max|x|`.
    pub dropped: f64,
}

/// The analysis sequences `a_k`, `b_k` of eq. 4.31 for order `m`, from the Cholesky `c_l`
/// ([`inverse_euler_frobenius`], no roots involved), truncated symmetrically about their centres
/// where every dropped tap is below `ε/4 · max|a|` (for m = 1: exactly `{½, ½}`, `{½, −½}`;
/// m = 2: ≈ 2·56 taps, m = 3: ≈ 2·90, m = 4: ≈ 2·118). Each kept tap is exact to
/// ≈ 4·ε·max|a| absolute.
pub fn analysis_filters(m: usize) -> &'static AnalysisFilters {
    static CACHE: [OnceLock<AnalysisFilters>; super::MAX_ORDER + 1] =
        [const { OnceLock::new() }; super::MAX_ORDER + 1];
    CACHE[m.clamp(1, super::MAX_ORDER)]
        .get_or_init(|| compute_analysis_filters(m.clamp(1, super::MAX_ORDER)))
}

fn compute_analysis_filters(m: usize) -> AnalysisFilters {
    let b = BSpline::new(m).expect("order checked by caller");
    if m == 1 {
        return AnalysisFilters {
            m,
            a: vec![0.5, 0.5],
            a_start: 0,
            b: vec![0.5, -0.5],
            b_start: 0,
            dropped: 0.0,
        };
    }
    // decay per tap of a_k is |r_1|^{1/2}; size the computation from E(−1)/E(1) crudely by
    // computing generously and trimming.
    let half: i64 = 80 + 60 * m as i64;
    if m >= FILTERS_FROM_ROOTS {
        return filters_from_roots(m, half);
    }
    let lmax = (half as usize) / 2 + 2 * m + 2;
    let c = inverse_euler_frobenius(m, lmax);
    let cl = |l: i64| -> f64 { c.get(l.unsigned_abs() as usize).copied().unwrap_or(0.0) };
    let p = b.p();
    let q = b.q();
    let mm = m as i64;
    let seq = |k: i64, filt: &[f64], sign: f64| -> f64 {
        // Σ_l f_{2m−1−k−2l} c_l over the l where the index is in f's support [0, len)
        let len = filt.len() as i64;
        let lo = (2 * mm - 1 - k - (len - 1)).div_euclid(2) - 1;
        let hi = (2 * mm - 1 - k).div_euclid(2) + 1;
        let s = crate::num::sum::compensated_sum((lo..=hi).filter_map(|l| {
            let idx = 2 * mm - 1 - k - 2 * l;
            (idx >= 0 && idx < len).then(|| filt[idx as usize] * cl(l))
        }));
        let alt = if (k + 1).rem_euclid(2) == 0 {
            1.0
        } else {
            -1.0
        };
        sign * 0.5 * alt * s
    };
    // centres: a about m/2, b about (3m − 2)/2 (see module docs of crate::wavelet)
    let build = |filt: &[f64], sign: f64, centre2: i64| -> (Vec<f64>, i64, f64) {
        let ks: Vec<i64> = (centre2 / 2 - half..=centre2 / 2 + half).collect();
        let vals: Vec<f64> = ks.iter().map(|&k| seq(k, filt, sign)).collect();
        let max = vals.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let thr = f64::EPSILON / 4.0 * max;
        let first = vals.iter().position(|v| v.abs() > thr).unwrap();
        let last = vals.iter().rposition(|v| v.abs() > thr).unwrap();
        let dropped = vals[..first]
            .iter()
            .chain(&vals[last + 1..])
            .map(|v| v.abs())
            .sum();
        (vals[first..=last].to_vec(), ks[first], dropped)
    };
    let (a, a_start, da) = build(q, 1.0, mm);
    let (bb, b_start, db) = build(p, -1.0, 3 * mm - 2);
    AnalysisFilters {
        m,
        a,
        a_start,
        b: bb,
        b_start,
        dropped: da + db,
    }
}

/// From this order on, [`analysis_filters`] takes the taps from the recursive form (the impulse
/// responses of [`RecursiveAnalysis`]) instead of eq. 4.31's sums: those sums multiply the
/// alternating `q_k` (Σ|q_k| grows like 2^m) by `c_l` and cancel, losing up to 1e−6 relative at
/// m = 16, while the cascade on the roots keeps ≈ 4·ε·max|a| per tap. Below it, eq. 4.31 is
/// exact to a few ε and is kept (it is the roots-free reference the recursive filter is
/// checked against there).
pub const FILTERS_FROM_ROOTS: usize = 9;

/// `a_k`, `b_k` as the impulse responses of the recursive analysis on the infinite line: for an
/// impulse at sample `l0 ∈ {0, 1}`, `c_k = a_{l0 − 2k}` and `d_k = b_{l0 − 2k}`. The polyphase
/// FIR part is applied exactly (one tap), the cascade `1/E` by first-order causal then
/// anticausal recursions on a window of `±(half + 8m)` samples (truncation `|r_1|^{half}`,
/// far below ε).
fn filters_from_roots(m: usize, half: i64) -> AnalysisFilters {
    let r = recursive_analysis(m);
    let kk = half + 8 * m as i64;
    let len = (2 * kk + 1) as usize;
    // response of gain·z^{−(m−1)}·(1/E-cascade) to the short sequence `u` (indices 0..),
    // as a function of the output index k
    let respond = |u: &[f64]| -> Vec<f64> {
        let mut y = vec![0.0f64; len];
        for (i, &v) in u.iter().enumerate() {
            y[(kk as usize) + i] = v;
        }
        for &root in &r.roots {
            for k in 1..len {
                y[k] += root * y[k - 1];
            }
            for k in (0..len - 1).rev() {
                y[k] += root * y[k + 1];
            }
        }
        y.iter().map(|v| v * r.gain).collect()
    };
    let neg = |v: &[f64]| -> Vec<f64> { v.iter().map(|x| -x).collect() };
    // c: u = Q_o·C_e − Q_e·C_o; d: v = P_e·C_o − P_o·C_e
    let ca = [respond(&r.qo), respond(&neg(&r.qe))];
    let db = [respond(&neg(&r.po)), respond(&r.pe)];
    let s = r.shift as i64;
    // tap j from the responses: j = l0 − 2k with l0 = j mod 2, output index k + s
    let tap = |resp: &[Vec<f64>; 2], j: i64| -> f64 {
        let l0 = j.rem_euclid(2);
        let k = (l0 - j) / 2;
        let idx = kk + k + s;
        if idx >= 0 && (idx as usize) < len {
            resp[l0 as usize][idx as usize]
        } else {
            0.0
        }
    };
    let mm = m as i64;
    let build = |resp: &[Vec<f64>; 2], centre2: i64| -> (Vec<f64>, i64, f64) {
        let ks: Vec<i64> = (centre2 / 2 - half..=centre2 / 2 + half).collect();
        let vals: Vec<f64> = ks.iter().map(|&k| tap(resp, k)).collect();
        let max = vals.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let thr = f64::EPSILON / 4.0 * max;
        let first = vals.iter().position(|v| v.abs() > thr).unwrap_or(0);
        let last = vals.iter().rposition(|v| v.abs() > thr).unwrap_or(0);
        let dropped = vals[..first]
            .iter()
            .chain(&vals[last + 1..])
            .map(|v| v.abs())
            .sum();
        (vals[first..=last].to_vec(), ks[first], dropped)
    };
    let (a, a_start, da) = build(&ca, mm);
    let (b, b_start, db2) = build(&db, 3 * mm - 2);
    AnalysisFilters {
        m,
        a,
        a_start,
        b,
        b_start,
        dropped: da + db2,
    }
}

/// The recursive-filter form of one analysis step for order `m` (see the module docs):
/// `u = Q_o·C_e − Q_e·C_o`, `v = P_e·C_o − P_o·C_e` (short FIR filters on the even and odd
/// samples), then `c = −½ z^{−(m−1)} u / E(z)` and `d = −½ z^{−(m−1)} v / E(z)`, with `1/E`
/// applied as a cascade of first-order causal and anticausal recursions on the roots.
#[derive(Clone, Debug, PartialEq)]
pub struct RecursiveAnalysis {
    pub m: usize,
    /// `p_{2j}`, `p_{2j+1}`, `q_{2j}`, `q_{2j+1}`.
    pub pe: Vec<f64>,
    pub po: Vec<f64>,
    pub qe: Vec<f64>,
    pub qo: Vec<f64>,
    /// The roots of `E` inside the unit circle ([`euler_frobenius_roots`]).
    pub roots: Vec<f64>,
    /// `−½ · G`, `G = Π(−r_i) / N_{2m}(2m − 1)`: the overall gain of `−½/E`.
    pub gain: f64,
    /// The shift `m − 1`: `c_k = gain · (cascade u)_{k + m − 1}`.
    pub shift: usize,
}

/// The cached [`RecursiveAnalysis`] of order `m`.
pub fn recursive_analysis(m: usize) -> &'static RecursiveAnalysis {
    static CACHE: [OnceLock<RecursiveAnalysis>; super::MAX_ORDER + 1] =
        [const { OnceLock::new() }; super::MAX_ORDER + 1];
    let m = m.clamp(1, super::MAX_ORDER);
    CACHE[m].get_or_init(|| {
        let b = BSpline::new(m).expect("order in range");
        let split = |f: &[f64], parity: usize| -> Vec<f64> {
            f.iter().skip(parity).step_by(2).copied().collect()
        };
        let roots = euler_frobenius_roots(m);
        let e = euler_frobenius(m);
        let g = roots.iter().map(|r| -r).product::<f64>() / e[m - 1];
        RecursiveAnalysis {
            m,
            pe: split(b.p(), 0),
            po: split(b.p(), 1),
            qe: split(b.q(), 0),
            qo: split(b.q(), 1),
            roots,
            gain: -0.5 * g,
            shift: m - 1,
        }
    })
}

impl BSpline {
    /// The truncated analysis sequences `a_k`, `b_k` of this order (eq. 4.31; see
    /// [`analysis_filters`]).
    pub fn analysis(&self) -> &'static AnalysisFilters {
        analysis_filters(self.order())
    }

    /// The recursive-filter form of the analysis step (see [`recursive_analysis`]).
    pub fn recursive(&self) -> &'static RecursiveAnalysis {
        recursive_analysis(self.order())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: exact rational arithmetic done by hand for m = 3: N_6 at 3, 4, 5 is
    /// 66/120, 26/120, 1/120.
    #[test]
    fn euler_frobenius_m3_by_hand() {
        let e = euler_frobenius(3);
        let want = [66.0 / 120.0, 26.0 / 120.0, 1.0 / 120.0];
        for (a, b) in e.iter().zip(want) {
            assert!((a - b).abs() <= 1e-16);
        }
    }

    /// Roots vs. the thesis' closed forms (4.33's 2 − √3; 4.36–4.37's β_1, γ_1) and |E(r)| ≈ 0.
    #[test]
    fn roots_match_closed_forms_and_annihilate_e() {
        let r2 = euler_frobenius_roots(2);
        assert!((r2[0] - (3f64.sqrt() - 2.0)).abs() <= 4e-16, "{r2:?}");
        let r3 = euler_frobenius_roots(3);
        let s = 105f64.sqrt();
        let (a1, a2) = (-13.0 + s, -13.0 - s);
        let b1 = 0.5 * (a1 + (a1 * a1 - 4.0).sqrt());
        let g1 = 0.5 * (a2 + (a2 * a2 - 4.0).sqrt());
        assert!((r3[0] - b1).abs() <= 1e-15, "{r3:?} {b1}");
        assert!((r3[1] - g1).abs() <= 1e-13 * g1.abs(), "{r3:?} {g1}");
        for m in 2..=crate::bspline::MAX_ORDER {
            let roots = euler_frobenius_roots(m);
            assert_eq!(roots.len(), m - 1);
            let e = euler_frobenius(m);
            for &r in &roots {
                assert!(r > -1.0 && r < 0.0, "m={m} {roots:?}");
                // E(r)·r^{m−1} as an ordinary polynomial; compare with the sum of |terms|
                let (mut v, mut mag) = (0.0, 0.0);
                for k in -(m as i64 - 1)..=(m as i64 - 1) {
                    let t = e[k.unsigned_abs() as usize] * libm::pow(r, (k + m as i64 - 1) as f64);
                    v += t;
                    mag += t.abs();
                }
                assert!(
                    v.abs() <= 64.0 * m as f64 * f64::EPSILON * mag,
                    "m={m} r={r} v={v}"
                );
            }
        }
    }

    /// The two root routes agree where both are accurate (m < FILTERS_FROM_ROOTS), to the
    /// 128·m·ε each is held to against mpmath.
    #[test]
    fn root_routes_in_w_and_in_z_agree_below_the_switch() {
        for m in 2..FILTERS_FROM_ROOTS {
            let (w, z) = (roots_in_w(m), roots_in_z(m));
            assert_eq!(w.len(), z.len());
            for (a, b) in w.iter().zip(&z) {
                let rel = (a - b).abs() / b.abs();
                assert!(
                    rel <= 128.0 * m as f64 * f64::EPSILON,
                    "m={m} {a} {b} rel={rel}"
                );
            }
        }
    }

    /// Two independent routes: Cholesky c_l (reference-free linear algebra) vs. the thesis' closed
    /// forms 4.33 and 4.34–4.37.
    #[test]
    fn cholesky_c_matches_closed_forms_4_33_4_34() {
        let c2 = inverse_euler_frobenius(2, 40);
        for (l, &v) in c2.iter().enumerate() {
            assert!(
                (v - c_linear(l as i64)).abs() <= 8.0 * f64::EPSILON,
                "l={l}"
            );
        }
        let c3 = inverse_euler_frobenius(3, 40);
        for (l, &v) in c3.iter().enumerate() {
            assert!(
                (v - c_quadratic(l as i64)).abs() <= 16.0 * f64::EPSILON,
                "l={l}"
            );
        }
    }

    /// The polyphase determinant P_e Q_o − Q_e P_o equals −2 z^{m−1} E(z), computed from p, q.
    #[test]
    fn polyphase_determinant_is_minus_two_shifted_euler_frobenius() {
        for m in 1..=6 {
            let r = recursive_analysis(m);
            let conv = |x: &[f64], y: &[f64]| {
                let mut out = vec![0.0; x.len() + y.len() - 1];
                for (i, a) in x.iter().enumerate() {
                    for (j, b) in y.iter().enumerate() {
                        out[i + j] += a * b;
                    }
                }
                out
            };
            let a = conv(&r.pe, &r.qo);
            let b = conv(&r.qe, &r.po);
            let len = a.len().max(b.len());
            let e = euler_frobenius(m);
            for k in 0..len {
                let det = a.get(k).unwrap_or(&0.0) - b.get(k).unwrap_or(&0.0);
                let idx = k as i64 - (m as i64 - 1);
                let want = if idx.unsigned_abs() < m as u64 {
                    -2.0 * e[idx.unsigned_abs() as usize]
                } else {
                    0.0
                };
                assert!((det - want).abs() <= 1e-15, "m={m} k={k} {det} {want}");
            }
        }
    }

    /// Perfect reconstruction Σ_k p_{n−2k} a_{l−2k} + q_{n−2k} b_{l−2k} = δ_{nl}: an identity
    /// between the synthesis sequences (bspline, closed forms) and the analysis ones.
    #[test]
    fn analysis_filters_invert_synthesis() {
        for m in 1..=crate::bspline::MAX_ORDER {
            let f = analysis_filters(m);
            let b = BSpline::new(m).unwrap();
            let get = |v: &[f64], start: i64, k: i64| -> f64 {
                let i = k - start;
                if i >= 0 && (i as usize) < v.len() {
                    v[i as usize]
                } else {
                    0.0
                }
            };
            let sa: f64 = f.a.iter().sum();
            let sb: f64 = f.b.iter().sum();
            // m ≤ 6: 64ε; above, the slower decay of the taps (|r_1| → 0.86 at m = 16) leaves
            // more taps below the ε/4 cut: 128·m·ε
            let small = if m <= 6 {
                64.0 * f64::EPSILON
            } else {
                128.0 * m as f64 * f64::EPSILON
            };
            assert!((sa - 1.0).abs() <= small, "m={m} Σa={sa}");
            assert!(sb.abs() <= small, "m={m} Σb={sb}");
            assert!(f.dropped <= small, "m={m} dropped={}", f.dropped);
            // m ≤ 6: 64ε; above, the rounding of Σ p·a + q·b grows with the filters' norms
            let tol = if m <= 6 {
                64.0 * f64::EPSILON
            } else {
                let n1 = |v: &[f64]| v.iter().map(|x| x.abs()).sum::<f64>();
                64.0 * f64::EPSILON * (n1(b.p()) * n1(&f.a) + n1(b.q()) * n1(&f.b))
            };
            for n in -3i64..4 {
                for l in -3i64..4 {
                    let s: f64 = (-1200i64..1200)
                        .map(|k| {
                            get(b.p(), 0, n - 2 * k) * get(&f.a, f.a_start, l - 2 * k)
                                + get(b.q(), 0, n - 2 * k) * get(&f.b, f.b_start, l - 2 * k)
                        })
                        .sum();
                    let want = if n == l { 1.0 } else { 0.0 };
                    assert!((s - want).abs() <= tol, "m={m} n={n} l={l} s={s}");
                }
            }
        }
    }

    #[test]
    fn haar_and_linear_sequences() {
        let f = analysis_filters(1);
        assert_eq!(
            (f.a.clone(), f.b.clone()),
            (vec![0.5, 0.5], vec![0.5, -0.5])
        );
        let f2 = analysis_filters(2);
        // a_1 = ½(1/12)(... ) — reference: 4.31 with the closed form 4.33, by hand for k = 1:
        // a_1 = ½ Σ_l q_{2−2l} c_l = ½ (q_0 c_1 + q_2 c_0 + q_4 c_{−1}) = ½·(2 c_1 + 10 c_0)/12
        let want = 0.5 * (2.0 * c_linear(1) + 10.0 * c_linear(0)) / 12.0;
        assert!((f2.a[(1 - f2.a_start) as usize] - want).abs() <= 4e-16);
    }
}
