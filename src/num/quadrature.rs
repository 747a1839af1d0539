//! Quadrature rules: Gauss–Legendre on [0, 1] (with a cache of the rules of
//! 1..=[`MAX_CACHED_NODES`] nodes), the 8-point rule on [−1, 1] as a table, and adaptive Gauss–Kronrod (7/15) with its
//! panels.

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

/// The largest node count [`gauss_legendre_01_cached`] keeps. The exact B-spline patch
/// integrals take a rule of as many nodes as the spline's order, so the B-splines' highest
/// order is asserted at compile time not to exceed it.
pub const MAX_CACHED_NODES: usize = 16;

/// The Gauss–Legendre rules on [0, 1] ([`gauss_legendre_01`]) with k =
/// 1..=[`MAX_CACHED_NODES`] nodes, built once; `k` above the maximum gets the largest rule.
pub fn gauss_legendre_01_cached(k: usize) -> &'static [(f64, f64)] {
    static RULES: std::sync::OnceLock<Vec<Vec<(f64, f64)>>> = std::sync::OnceLock::new();
    let rules = RULES.get_or_init(|| (0..=MAX_CACHED_NODES).map(gauss_legendre_01).collect());
    &rules[k.min(MAX_CACHED_NODES)]
}

/// The 8-point Gauss–Legendre rule on [−1, 1] as (node, weight) for its four positive nodes,
/// ascending (the rule is symmetric: ±node share a weight). Kept as a table rather than derived
/// from [`gauss_legendre_01`]: that rule lives on [0, 1], and mapping its nodes back to
/// [−1, 1] (1 − 2x) is not exact in f64, and the computed rule is a few ulps off the
/// correctly rounded published values held here (nodes ≤ 4 ulp, the outermost weight 35 ulp,
/// 2.4e-16 absolute), so it cannot give these bits, which [`crate::num::special::erf_diff`] (and
/// through it every RBF integral, hence the golden fixtures) depends on. Tested to agree with
/// the computed rule within those bounds.
pub const GAUSS_LEGENDRE_8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_8, 0.362_683_783_378_362_0),
    (0.525_532_409_916_329_0, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
];

/// Kronrod nodes of the 15-point rule on [−1, 1] (positive half, descending; node 7 is 0).
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// Kronrod weights of [`XGK`]'s nodes.
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
/// Weights of the embedded 7-point Gauss rule at the odd Kronrod nodes (and 0).
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// Gauss–Kronrod 7/15 on [a, b]: (Kronrod estimate, |Kronrod − Gauss|). The Kronrod rule
/// integrates polynomials of degree ≤ 22 exactly (the embedded Gauss rule ≤ 13); the second
/// value is the usual (pessimistic) error estimate. See also [`adaptive_gk`].
pub fn gk15(f: &impl Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let fc = f(c);
    let mut k = WGK[7] * fc;
    let mut g = WG[3] * fc;
    for j in 0..7 {
        let x = h * XGK[j];
        let s = f(c - x) + f(c + x);
        k += WGK[j] * s;
        if j % 2 == 1 {
            g += WG[j / 2] * s;
        }
    }
    (k * h, ((k - g) * h).abs())
}

/// A panel of [`adaptive_gk_panels`]: `[a, b]`, its Kronrod estimate and |Kronrod − Gauss|.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Panel {
    pub a: f64,
    pub b: f64,
    pub value: f64,
    pub error: f64,
}

/// Globally adaptive Gauss–Kronrod over the initial `panels`: the panel of largest error is
/// bisected until Σ error ≤ tol·|I| (or `max_panels` is reached, or the error is 0, or the
/// worst panel can no longer be bisected in f64). Deterministic: ties go to the first panel.
/// See also [`adaptive_gk_panels`], which returns the panels.
pub fn adaptive_gk(
    f: &impl Fn(f64) -> f64,
    panels: &[(f64, f64)],
    tol: f64,
    max_panels: usize,
) -> f64 {
    adaptive_gk_panels(f, panels, tol, max_panels)
        .iter()
        .map(|p| p.value)
        .sum()
}

/// [`adaptive_gk`]'s final panels, in the order the refinement left them (their values
/// summed in this order give [`adaptive_gk`]'s result).
pub fn adaptive_gk_panels(
    f: &impl Fn(f64) -> f64,
    panels: &[(f64, f64)],
    tol: f64,
    max_panels: usize,
) -> Vec<Panel> {
    let mut list: Vec<Panel> = panels
        .iter()
        .map(|&(a, b)| {
            let (value, error) = gk15(f, a, b);
            Panel { a, b, value, error }
        })
        .collect();
    loop {
        let total: f64 = list.iter().map(|p| p.value).sum();
        let err: f64 = list.iter().map(|p| p.error).sum();
        if err <= tol * total.abs() || list.len() >= max_panels || err == 0.0 {
            return list;
        }
        let (wi, _) = list.iter().enumerate().fold((0, -1.0), |acc, (i, p)| {
            if p.error > acc.1 {
                (i, p.error)
            } else {
                acc
            }
        });
        let Panel { a, b, .. } = list[wi];
        let m = 0.5 * (a + b);
        if !(m > a && m < b) {
            return list;
        }
        let (v1, e1) = gk15(f, a, m);
        let (v2, e2) = gk15(f, m, b);
        list[wi] = Panel {
            a,
            b: m,
            value: v1,
            error: e1,
        };
        list.push(Panel {
            a: m,
            b,
            value: v2,
            error: e2,
        });
    }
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

    /// Reference: closed forms. The 15-point rule is exact for degree 22 and the adaptive rule
    /// reaches its tolerance on a peaked integrand (∫ dx/(x² + ε²) = atan(b/ε)/ε ...).
    #[test]
    fn gauss_kronrod_is_exact_for_polynomials_and_adaptive_reaches_tolerance() {
        for k in 0..=22 {
            let (v, _) = gk15(&|x: f64| x.powi(k), 0.0, 1.0);
            assert!((v - 1.0 / (k as f64 + 1.0)).abs() < 1e-15, "x^{k}: {v}");
        }
        // the embedded Gauss rule is exact to degree 13: the estimate vanishes there
        let (_, e) = gk15(&|x: f64| x.powi(13), -1.0, 2.0);
        assert!(e < 1e-12, "{e}");
        let eps = 1e-3;
        let f = |x: f64| 1.0 / (x * x + eps * eps);
        let exact = (libm::atan(1.0 / eps) - libm::atan(-0.5 / eps)) / eps;
        let tol = 1e-10;
        let panels = adaptive_gk_panels(&f, &[(-0.5, 1.0)], tol, 10_000);
        let v = adaptive_gk(&f, &[(-0.5, 1.0)], tol, 10_000);
        assert_eq!(v, panels.iter().map(|p| p.value).sum::<f64>());
        assert!(((v - exact) / exact).abs() < 10.0 * tol, "{v} vs {exact}");
        assert!(panels.windows(1).all(|p| p[0].a < p[0].b));
        // the panels tile the interval
        let mut s = panels.clone();
        s.sort_by(|a, b| a.a.total_cmp(&b.a));
        assert_eq!(s[0].a, -0.5);
        assert_eq!(s.last().unwrap().b, 1.0);
        assert!(s.windows(2).all(|w| w[0].b == w[1].a));
        // max_panels caps the refinement
        assert_eq!(adaptive_gk_panels(&f, &[(-0.5, 1.0)], 0.0, 7).len(), 7);
    }

    /// The table against the computed rule: x₀₁ = (1 − x)/2 for the node (exact in f64 for
    /// x ≥ ½), w₀₁ = w/2.
    #[test]
    fn the_8_point_table_matches_the_computed_rule() {
        let r = gauss_legendre_01(8);
        let ulp = |v: f64| f64::from_bits(v.to_bits() + 1) - v;
        for (i, &(x, w)) in GAUSS_LEGENDRE_8.iter().enumerate() {
            let (x01, w01) = r[3 - i];
            let (xm, wm) = (0.5 * (1.0 - x), 0.5 * w);
            let xr = 0.5 * (1.0 + x);
            eprintln!(
                "node {i}: {:.1} ulp, weight {:.1} ulp, mirrored node {:.1} ulp",
                (xm - x01).abs() / ulp(x01),
                (wm - w01).abs() / ulp(w01),
                (xr - r[4 + i].0).abs() / ulp(r[4 + i].0)
            );
            assert!(
                (xm - x01).abs() <= 8.0 * ulp(x01),
                "node {i}: {xm:e} vs {x01:e}"
            );
            // the computed weights are accurate to a few ε absolute (seen: 35 ulp, 2.4e-16, on
            // the outermost weight, where the table holds the correctly rounded value)
            assert!((wm - w01).abs() <= 4e-16, "weight {i}: {wm:e} vs {w01:e}");
            // the symmetric node maps to the mirrored one
            assert!((xr - r[4 + i].0).abs() <= 8.0 * ulp(r[4 + i].0));
        }
    }
}
