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
//! closed forms and composite Gauss–Legendre quadrature in `tests/fog_core.rs`.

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

/// `q(a + b·τ)` as coefficients in τ (affine composition, exact up to rounding).
pub fn compose_affine(q: &[f64], a: f64, b: f64, out: &mut [f64]) {
    let n = q.len();
    for o in out.iter_mut().take(n) {
        *o = 0.0;
    }
    // Horner on polynomials: r ← r·(a + bτ) + q_k
    for k in (0..n).rev() {
        // multiply out[0..n-1-k] by (a + bτ)
        let len = n - 1 - k; // current length of r
        let mut carry = 0.0;
        for i in 0..=len {
            let cur = if i < len { out[i] } else { 0.0 };
            let new = cur * a + carry * b;
            carry = cur;
            out[i] = new;
        }
        out[0] += q[k];
    }
}

/// `∫_0^1 q(σ) e^{cσ} dσ` for `c ≤ 0` (finite). See the module documentation.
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

/// Horner evaluation of `Σ q_k x^k`.
#[inline]
pub fn horner(q: &[f64], x: f64) -> f64 {
    q.iter().rev().fold(0.0, |acc, &c| acc * x + c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_affine_matches_pointwise() {
        let q = [1.0, -2.0, 3.0, 0.5];
        let mut r = [0.0; 4];
        compose_affine(&q, 0.3, -1.7, &mut r);
        for &t in &[0.0, 0.25, 1.0, -2.0] {
            let a = horner(&q, 0.3 - 1.7 * t);
            let b = horner(&r, t);
            assert!((a - b).abs() < 1e-13, "{a} {b}");
        }
    }
}
