//! Quadrature rules: Gauss–Legendre on [0, 1] (with a cache of the rules of 1..=MAX_ORDER
//! nodes).

/// The `n`-point Gauss–Legendre rule on `[0, 1]` as (node, weight) pairs, nodes ascending: it
/// integrates polynomials of degree ≤ 2n − 1 exactly. Nodes by Newton's iteration on the Legendre
/// polynomial P_n from Chebyshev-like starting points, with `libm` (bit-identical everywhere);
/// nodes and weights are accurate to a few ε for n ≤ 64.
pub fn gauss_legendre_01(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = libm::cos(std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5));
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let step = p1 / dp;
                x -= step;
                if step.abs() <= 1e-16 {
                    break;
                }
            }
            (0.5 * (1.0 - x), 1.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// The Gauss–Legendre rules on [0, 1] ([`gauss_legendre_01`]) with k =
/// 1..=[`crate::bspline::MAX_ORDER`] nodes, built once; `k` above the maximum gets the largest
/// rule.
pub fn gauss_legendre_01_cached(k: usize) -> &'static [(f64, f64)] {
    static RULES: std::sync::OnceLock<Vec<Vec<(f64, f64)>>> = std::sync::OnceLock::new();
    let rules = RULES.get_or_init(|| {
        (0..=crate::bspline::MAX_ORDER)
            .map(gauss_legendre_01)
            .collect()
    });
    &rules[k.min(crate::bspline::MAX_ORDER)]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: ∫_0^1 t^k dt = 1/(k + 1), exact for k ≤ 2n − 1; the 3-point rule's published
    /// nodes ½ ± √(3/5)/2.
    #[test]
    fn gauss_legendre_integrates_monomials_exactly() {
        for n in 1..=16 {
            let r = gauss_legendre_01(n);
            assert!(r.windows(2).all(|w| w[0].0 < w[1].0));
            for k in 0..2 * n {
                let q: f64 = r.iter().map(|&(x, w)| w * x.powi(k as i32)).sum();
                assert!((q - 1.0 / (k as f64 + 1.0)).abs() < 1e-14, "n={n} k={k}");
            }
        }
        let r = gauss_legendre_01(3);
        assert!((r[0].0 - (0.5 - 0.6f64.sqrt() / 2.0)).abs() < 1e-15);
        assert!((r[1].1 - 4.0 / 9.0).abs() < 1e-15);
    }
}
