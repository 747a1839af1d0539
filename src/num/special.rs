//! Special functions: differences of the error function free of cancellation.

use crate::num::quadrature::GAUSS_LEGENDRE_8;

/// √π.
pub const SQRT_PI: f64 = 1.772_453_850_905_516;

/// erf(y) − erf(x), free of cancellation:
/// - for intervals short against the integrand's decay length, |y − x|·(1 + 2·max(|x|, |y|)) ≤ 1,
///   an 8-point Gauss–Legendre rule on (2/√π)·e^{−s²}, whose truncation error is below 1e-16
///   relative there;
/// - for x, y of one sign, a difference of erfc on the tail side (erfc has full relative
///   precision, so the difference of two tiny tails keeps its digits; the interval being long
///   against the decay length, erfc(y)/erfc(x) ≤ ~e^{−1} and at most ~2 bits cancel);
/// - otherwise erf(y) − erf(x) (the two terms add).
///
/// Relative error ≤ ~4 ulp for short intervals; elsewhere ≤ ~4 ulp of max(erfc) over the
/// difference, ≤ 1e-15 relative unless the interval is short *and* far in the tail.
pub fn erf_diff(x: f64, y: f64) -> f64 {
    erf_diff_w(x, y - x)
}

/// erf(x + w) − erf(x), with the interval's width `w` given exactly (so a short interval far
/// from 0 keeps its relative precision); see [`erf_diff`] for the branches and the bound.
pub fn erf_diff_w(x: f64, w: f64) -> f64 {
    if w == 0.0 {
        return 0.0;
    }
    let y = x + w;
    if x.is_finite() && y.is_finite() && w.abs() * (1.0 + 2.0 * x.abs().max(y.abs())) <= 1.0 {
        let m = x + 0.5 * w;
        let r = 0.5 * w;
        let mut s = 0.0;
        for &(node, weight) in &GAUSS_LEGENDRE_8 {
            let a = m - r * node;
            let b = m + r * node;
            s += weight * (libm::exp(-a * a) + libm::exp(-b * b));
        }
        return s * r * (2.0 / SQRT_PI);
    }
    if x >= 0.0 && y >= 0.0 {
        libm::erfc(x) - libm::erfc(y)
    } else if x <= 0.0 && y <= 0.0 {
        libm::erfc(-y) - libm::erfc(-x)
    } else {
        libm::erf(y) - libm::erf(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Composite Simpson of (2/√π)e^{−s²}: an independent, slowly converging reference.
    fn simpson(x: f64, y: f64, n: usize) -> f64 {
        let h = (y - x) / n as f64;
        let f = |s: f64| (2.0 / SQRT_PI) * (-s * s).exp();
        let mut acc = f(x) + f(y);
        for i in 1..n {
            acc += f(x + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        acc * h / 3.0
    }

    #[test]
    fn erf_diff_matches_simpson_everywhere_including_far_tails() {
        let cases = [
            (0.0, 0.3),
            (-0.2, 0.25),
            (1.0, 1.0 + 1e-9),
            (3.0, 3.4),
            (-2.0, 1.5),
            (0.5, 4.0),
            (6.0, 7.0),
            (-9.0, -6.5),
            (20.0, 20.4),
            (-26.0, -25.9),
        ];
        for (x, y) in cases {
            let r = simpson(x, y, 20000);
            let v = erf_diff(x, y);
            assert!(
                ((v - r) / r).abs() < 1e-12,
                "erf_diff({x}, {y}) = {v:e}, simpson {r:e}"
            );
            assert_eq!(erf_diff(y, x), -v);
        }
        // naive erf(7) − erf(6) is 0 in f64; ours is not
        assert!(libm::erf(7.0) - libm::erf(6.0) == 0.0);
        assert!(erf_diff(6.0, 7.0) > 2e-17);
    }
}
