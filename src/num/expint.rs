//! The numerical core of the exact fog integrators: the integral of a polynomial times an
//! exponential over one piece of a ray,
//!
//! `∫_0^1 q(σ) · exp(e₀ + (e₁ − e₀)·σ) dσ`, with `q(σ) = Σ_k q_k σ^k`,
//!
//! which is what the fog density ρ = ρ^XZ·ρ^Y becomes on a piece of ray that stays inside one
//! polynomial cell of ρ^XZ and on one side of `fog_y` (ρ^Y = γ^{|fog_y − y|} = e^{−λ|fog_y − y|},
//! λ = −ln γ, is then the exponential of an affine function of the ray parameter).
//!
//! Stability. The piece is always integrated in its decaying orientation (if the exponent grows,
//! σ ↦ 1 − σ is substituted and the larger end's exponential factored out), so every term is
//! bounded by the larger end's value. With `c = −|e₁ − e₀|`:
//! - `|c| ≤ 1` (γ → 1, short or near-horizontal pieces at any γ): the power series
//!   `∫_0^1 σ^k e^{cσ} dσ = Σ_n c^n / (n!·(n + k + 1))`, 22 terms, no cancellation;
//! - `1 < |c| ≤ 64`: the piece is cut into `⌈|c|⌉` sub-pieces, each re-expanded (Taylor shift)
//!   and integrated by the series with `|c| ≤ 1`;
//! - `|c| > 64` (steep γ): integration by parts, `Σ_k k!·q_k/|c|^{k+1}` (+ the far end's term,
//!   which carries `e^{c} < 2·10⁻²⁸`), whose terms decrease because `k!/|c|^k < 1` for the
//!   degrees brume uses (≤ 14).
//!
//! Error bound: with `Q = Σ_k |q_k|` (the monomial coefficients on the piece's own [0, 1]
//! parameter, which is how callers express it) the absolute error is below
//! `≈ 8·(deg + 2)·ε·Q·max(e^{e₀}, e^{e₁})·w` where `w = min(1, 1/|c|)·(1 + deg)` — i.e. a few
//! tens of ε relative to `∫|q|·e^{…}` whenever `q` is not dominated by cancelling coefficients
//! (true of B-spline pieces on a unit cell, whose coefficients are O(1)). Tested against
//! closed forms and composite Gauss–Legendre quadrature in `tests/fog_exact_kernel.rs`.

use crate::num::poly::compose_affine;

/// Largest polynomial length (degree + 1) the core accepts: ρ^XZ of order m has degree 2(m − 1).
pub const MAX_LEN: usize = 16;

/// `Σ_k q_k/(k+1)`-style series: `∫_0^1 q(σ) e^{cσ} dσ` for `|c| ≤ 1`.
#[inline]
fn series(q: &[f64], c: f64) -> f64 {
    // Σ_n c^n/n! · Σ_k q_k/(n+k+1). With |c| ≤ 1 the tail after the current term is below
    // |next term|·e·Σ|q_k|: stop once that is under 2⁻⁶⁰·Σ|q_k| (or at once for c = 0).
    let mut term = 1.0; // c^n / n!
    let mut sum = 0.0;
    for n in 0..22 {
        let mut inner = 0.0;
        for (k, &qk) in q.iter().enumerate() {
            inner += qk / (n + k + 1) as f64;
        }
        sum += term * inner;
        term *= c / (n + 1) as f64;
        if term.abs() * 2.72 <= 8.7e-19 {
            break;
        }
    }
    sum
}

/// `∫_0^1 q(σ) e^{cσ} dσ` for `c ≤ 0` (finite). See the module documentation.
///
/// Two codes of these regimes exist on purpose: this one, f64 only, is the exact integrators'
/// kernel for any polynomial `q` (its Taylor shifts go through
/// [`compose_affine`]); the as-stated Algorithm 9 only ever
/// integrates the constant `q = 1` (ρ^Y over a segment) and needs it in a shader's arithmetic,
/// so [`crate::num::exp_affine::exp_affine_integral_in`] writes that constant case over
/// [`crate::real::Real`], with a GPU's multiply-add (`Real::mad`) and its own `exp`. Its f64
/// instantiation performs the same operations in the same order as `piece_integral(&[1.0], …)`
/// and is tested bit-identical to it; one generic code would need a `Real` polynomial
/// composition and would tie the exact kernel's rounding to the emulated GPU's.
pub fn int_decay(q: &[f64], c: f64) -> f64 {
    debug_assert!(c <= 0.0);
    let n = q.len();
    if n == 0 {
        return 0.0;
    }
    let a = -c;
    if a <= 1.0 {
        return series(q, c);
    }
    if a <= 64.0 {
        let pieces = a.ceil() as usize;
        let delta = 1.0 / pieces as f64;
        let cd = c * delta;
        let mut buf = [0.0; MAX_LEN];
        let mut sum = 0.0;
        for i in 0..pieces {
            let s0 = i as f64 * delta;
            compose_affine(q, s0, delta, &mut buf[..n]);
            sum += libm::exp(c * s0) * delta * series(&buf[..n], cd);
        }
        return sum;
    }
    // integration by parts: ∫_0^1 q e^{cσ} = [e^{cσ} Σ_k (−1)^k q^{(k)}(σ)/c^{k+1}]_0^1
    let mut deriv = [0.0; MAX_LEN];
    deriv[..n].copy_from_slice(q);
    let mut at0 = 0.0;
    let mut at1 = 0.0;
    let mut scale = 1.0 / c; // (−1)^k / c^{k+1}
    for k in 0..n {
        let len = n - k;
        at0 += scale * deriv[0];
        let v1: f64 = deriv[..len].iter().sum();
        at1 += scale * v1;
        // differentiate
        for i in 0..len.saturating_sub(1) {
            deriv[i] = deriv[i + 1] * (i + 1) as f64;
        }
        scale *= -1.0 / c;
    }
    libm::exp(c) * at1 - at0
}

/// `len · ∫_0^1 q(σ) exp(e0 + (e1 − e0)σ) dσ`: the integral over a piece of length `len` of a
/// polynomial (in the piece's own parameter σ ∈ [0, 1]) times the exponential of an affine
/// function taking the values `e0`, `e1` (both ≤ 0 in the fog's use) at the ends. Error bound in
/// the module documentation.
pub fn piece_integral(q: &[f64], len: f64, e0: f64, e1: f64) -> f64 {
    if len == 0.0 || q.is_empty() {
        return 0.0;
    }
    if e1 <= e0 {
        len * libm::exp(e0) * int_decay(q, e1 - e0)
    } else {
        let n = q.len();
        let mut r = [0.0; MAX_LEN];
        compose_affine(q, 1.0, -1.0, &mut r[..n]);
        len * libm::exp(e1) * int_decay(&r[..n], e0 - e1)
    }
}

/// `1/n!` for `n < 40` (`n!` is exact in f64 up to 22!, so these are correctly rounded there;
/// beyond, the terms they scale are below 1e-22 of the sums they enter).
const INV_FACT: [f64; 40] = {
    let mut t = [0.0; 40];
    let mut f = 1.0f64;
    let mut n = 0;
    while n < 40 {
        if n > 0 {
            f *= n as f64;
        }
        t[n] = 1.0 / f;
        n += 1;
    }
    t
};

/// `k!` for `k < 8` (exact).
const FACT: [f64; 8] = [1.0, 1.0, 2.0, 6.0, 24.0, 120.0, 720.0, 5040.0];

/// Largest moment count [`exp_moments`] serves (ρ^XZ of order 4 has length 7).
pub const MOMENTS_MAX: usize = 7;

/// Taylor coefficients `1/(j + n)!`, `j < NT`, of `φ_n(x) = Σ_j x^j/(j + n)!` for `n < 8`.
const fn phi_taylor<const NT: usize>() -> [[f64; NT]; 8] {
    let mut t = [[0.0; NT]; 8];
    let mut n = 0;
    while n < 8 {
        let mut j = 0;
        while j < NT {
            t[n][j] = INV_FACT[j + n];
            j += 1;
        }
        n += 1;
    }
    t
}

/// `|x| ≤ 1/4`: 12 terms; the first omitted term is `x^12/(12 + n)! ≤ 4⁻¹²/15! < 3e-19·φ_n(x)`
/// for `n ≥ 3` (`φ_n(x) ≥ 1/n! − |x|/(n + 1)! > 0.9/n!`).
const PHI_A: [[f64; 12]; 8] = phi_taylor::<12>();
/// `1/4 < |x| ≤ 1`: 24 terms; the first omitted term is `≤ 1/27! < 1e-28·φ_3(x)`.
const PHI_B: [[f64; 24]; 8] = phi_taylor::<24>();

/// `Σ_{j<12} c_j x^j` by Estrin's scheme (pairs with x, pairs of pairs with x², then x⁴,
/// x⁸): a dependency chain of 4 multiply-adds (plus the squarings, in parallel) instead of
/// Horner's 11. Written out so that it compiles to straight-line code.
#[inline(always)]
fn estrin12(c: &[f64], x: f64) -> f64 {
    let (x2, p) = (x * x, |i: usize| c[i] + x * c[i + 1]);
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let q = |i: usize| p(i) + x2 * p(i + 2);
    (q(0) + x4 * q(4)) + x8 * q(8)
}

/// `Σ_{j<16} c_j x^j` by Estrin's scheme (depth 4).
#[inline(always)]
fn estrin16(c: &[f64], x: f64) -> f64 {
    let (x2, p) = (x * x, |i: usize| c[i] + x * c[i + 1]);
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let q = |i: usize| p(i) + x2 * p(i + 2);
    let (a0, a1) = (q(0) + x4 * q(4), q(8) + x4 * q(12));
    a0 + x8 * a1
}

/// `Σ_{j<24} c_j x^j`: [`estrin16`] of the first 16 plus `x^16` times the last 8 (Estrin).
#[inline(always)]
fn estrin24(c: &[f64], x: f64) -> f64 {
    let (x2, p) = (x * x, |i: usize| c[i] + x * c[i + 1]);
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let q = |i: usize| p(i) + x2 * p(i + 2);
    let hi = q(16) + x4 * q(20);
    estrin16(&c[..16], x) + (x8 * x8) * hi
}

/// The moments `J_k(c) = ∫_0^1 s^k e^{c(1 − s)} ds = k!·φ_{k+1}(c)`, `k < L`, and `e^c`, for
/// `|c| ≤ 1` (the φ-functions of exponential integrators, `φ_0 = e^x`,
/// `φ_k(x) = 1/k! + x·φ_{k+1}(x)`).
///
/// `∫_0^1 r(s)·e^{c(1 − s)} ds = Σ_k r_k·J_k(c)`: a polynomial given from a piece's **far** end
/// times the exponential normalised at that end, which is how the exact kernel integrates a
/// piece whose exponent changes by `c` along it.
///
/// Method: `φ_n`, `n = max(L, 3)`, by its Taylor series in Estrin form (12 terms for
/// `|c| ≤ 1/4`, 24 for `|c| ≤ 1`; truncation below 3e-19 relative), then the forward recurrence
/// `φ_{k} = 1/k! + c·φ_{k+1}` down to `φ_1` and `e^c = 1 + c·φ_1` (each step's multiplier
/// `|c·φ_{k+1}/φ_k| ≤ 0.6` for `|c| ≤ 1`, so rounding errors are damped, not amplified).
///
/// Error bound (tested in tests/fog_exact_kernel.rs against Gauss–Legendre quadrature and closed
/// forms at `c` = 0, subnormal, tiny, either side of the 1/4 switch and ±1): for `|c| ≤ 1`,
/// relative error of each `J_k` below `4(L + 3)·ε` (measured: 4.3ε at worst) and of `e^c`
/// below `8ε`. Returns `None` for `|c| > 1`, NaN, `L = 0` or `L > MOMENTS_MAX`.
pub fn exp_moments<const L: usize>(c: f64) -> Option<([f64; L], f64)> {
    if L == 0 || L > MOMENTS_MAX || !(c.abs() <= 1.0) {
        return None;
    }
    Some(exp_moments_unchecked::<L>(c))
}

/// [`exp_moments`] without the domain check (callers guarantee `|c| ≤ 1`, `1 ≤ L ≤ 7`).
#[inline(always)]
pub(crate) fn exp_moments_unchecked<const L: usize>(c: f64) -> ([f64; L], f64) {
    let n = if L > 3 { L } else { 3 };
    let mut phi = if c.abs() <= 0.25 {
        estrin12(&PHI_A[n], c)
    } else {
        estrin24(&PHI_B[n], c)
    };
    // phi = φ_k, k from n down to 1
    let mut j = [0.0; L];
    let mut k = n;
    loop {
        if k <= L {
            j[k - 1] = FACT[k - 1] * phi;
        }
        if k == 1 {
            break;
        }
        phi = INV_FACT[k - 1] + c * phi;
        k -= 1;
    }
    (j, 1.0 + c * phi)
}
