//! Cardinal B-splines `N_m` of any order and the semi-orthogonal B-spline wavelets `ψ_m`
//! (thesis 4.2–4.3, eq. 4.11–4.20).
//!
//! Conventions (used throughout brume, see `notes/errata.md`):
//! - `N_1` is the indicator of the half-open `[0, 1)`; `N_m = N_{m−1} ∗ N_1` (the convolution
//!   that eq. 4.13 means), supported on `[0, m]`, evaluated on half-open knot intervals
//!   `[k, k+1)` so `N_1(0) = 1` and `N_1(1) = 0`. Order `m` is degree `m − 1`: m = 1 Haar,
//!   2 linear, 3 quadratic.
//! - The thesis' unnormalised two-scale convention (eq. 4.16–4.19, 4.26–4.27): no √2 and no
//!   `2^{j/2}` factors. `p_k = 2^{1−m}·C(m, k)` for `0 ≤ k ≤ m` (so `Σ p_k = 2`),
//!   `N_m(x) = Σ_k p_k N_m(2x − k)`; `q_k = (−1)^k 2^{1−m} Σ_{l=0}^{m} C(m, l) N_{2m}(k + 1 − l)`
//!   for `0 ≤ k ≤ 3m − 2`, `ψ_m(x) = Σ_k q_k N_m(2x − k)`, supported on `[0, 2m − 1]`.
//!   (The orthonormal convention of PyWavelets and eq. 4.3/4.7 multiplies `p` by `1/√2`.)
//!
//! The analysis sequences `a_k`, `b_k` (eq. 4.31–4.37) live in [`analysis`].

use crate::error::{Error, Result};
use crate::num::poly::{PiecewisePoly, Poly};

pub mod analysis;

/// Highest order brume accepts.
pub const MAX_ORDER: usize = 16;

// The exact patch integrals take the order-`m` Gauss–Legendre rule from the cache, which must
// hold every order.
const _: () = assert!(MAX_ORDER <= crate::num::quadrature::MAX_CACHED_NODES);

/// The cardinal B-spline of order `m` and its semi-orthogonal wavelet.
#[derive(Clone, Debug, PartialEq)]
pub struct BSpline {
    m: usize,
    phi: PiecewisePoly,
    psi: PiecewisePoly,
    p: Vec<f64>,
    q: Vec<f64>,
}

/// Binomial coefficient as f64 (exact for the orders brume accepts).
fn binomial(n: usize, k: usize) -> f64 {
    if k > n {
        return 0.0;
    }
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Values `N_r(u + s)` for `s = 0..r` at one local abscissa `u ∈ [0, 1)`, by the recursion
/// `N_r(y) = (y·N_{r−1}(y) + (r − y)·N_{r−1}(y − 1)) / (r − 1)`, whose terms are all
/// non-negative: relative error ≤ 3·r·ε.
fn local_values(order: usize, u: f64) -> Vec<f64> {
    let mut v = vec![1.0];
    for r in 2..=order {
        let mut next = vec![0.0; r];
        for (s, slot) in next.iter_mut().enumerate() {
            let sf = s as f64;
            let left = if s < r - 1 { (u + sf) * v[s] } else { 0.0 };
            let right = if s >= 1 {
                (r as f64 - u - sf) * v[s - 1]
            } else {
                0.0
            };
            *slot = (left + right) / (r - 1) as f64;
        }
        v = next;
    }
    v
}

/// Evaluates `N_m(x)` on half-open knot intervals. Relative error ≤ 3·m·ε (all terms of the
/// recursion are non-negative).
pub fn n_eval(m: usize, x: f64) -> f64 {
    if !(x >= 0.0 && x < m as f64) {
        return 0.0;
    }
    let j = x.floor();
    let v = local_values(m, x - j);
    v[j as usize]
}

/// The polynomial pieces of `N_m` on `[k, k+1)`, `k = 0..m`, in the local variable `x − k`,
/// from the same recursion applied to polynomials. Coefficients are exact rationals rounded
/// once per operation: each carries a relative error ≤ 2·m²·ε.
fn phi_pieces(m: usize) -> PiecewisePoly {
    let mut v = vec![Poly::constant(1.0)];
    for r in 2..=m {
        let mut next = Vec::with_capacity(r);
        for s in 0..r {
            let sf = s as f64;
            let mut piece = Poly::default();
            if s < r - 1 {
                piece = v[s].mul(&Poly::new(vec![sf, 1.0]));
            }
            if s >= 1 {
                piece.add_scaled(1.0, &v[s - 1].mul(&Poly::new(vec![r as f64 - sf, -1.0])));
            }
            next.push(piece.scaled(1.0 / (r - 1) as f64));
        }
        v = next;
    }
    PiecewisePoly {
        breaks: (0..=m).map(|k| k as f64).collect(),
        pieces: v,
    }
}

impl BSpline {
    /// The B-spline of order `m` (1 ≤ m ≤ [`MAX_ORDER`]).
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the order unless `1 ≤ m ≤ MAX_ORDER`.
    pub fn new(m: usize) -> Result<Self> {
        if m == 0 || m > MAX_ORDER {
            return Err(Error::param("order m", format!("1 ≤ m ≤ {MAX_ORDER}"), m));
        }
        let phi = phi_pieces(m);
        let p: Vec<f64> = (0..=m)
            .map(|k| binomial(m, k) * libm::ldexp(1.0, 1 - m as i32))
            .collect();
        // q_k = (−1)^k 2^{1−m} Σ_l C(m, l) N_{2m}(k + 1 − l), eq. 4.18
        let q: Vec<f64> = (0..=3 * m - 2)
            .map(|k| {
                let s: f64 = (0..=m)
                    .map(|l| {
                        let x = k as f64 + 1.0 - l as f64;
                        binomial(m, l) * n_eval(2 * m, x)
                    })
                    .sum();
                let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                sign * libm::ldexp(s, 1 - m as i32)
            })
            .collect();
        // ψ on half intervals [s/2, (s+1)/2): Σ_k q_k N_m(2x − k), with v = 2x − s the local
        // variable of N_m's piece s − k; re-expressed in x − s/2, i.e. v = 2·(x − s/2).
        let halves = 2 * (2 * m - 1);
        let psi_pieces = (0..halves)
            .map(|s| {
                let mut piece = Poly::default();
                for (k, &qk) in q.iter().enumerate() {
                    if s >= k && s - k < m {
                        piece.add_scaled(qk, &phi.pieces[s - k]);
                    }
                }
                piece.compose_affine(0.0, 2.0)
            })
            .collect();
        let psi = PiecewisePoly {
            breaks: (0..=halves).map(|s| s as f64 * 0.5).collect(),
            pieces: psi_pieces,
        };
        Ok(BSpline { m, phi, psi, p, q })
    }

    /// Parses a basis name: `haar` (m = 1), `linear` (2), `quadratic` (3) or `bspline:M`.
    ///
    /// # Errors
    /// [`Error::Parameter`] for an unknown name or an order outside `1..=MAX_ORDER`.
    pub fn parse(name: &str) -> Result<Self> {
        let m = match name {
            "haar" => 1,
            "linear" => 2,
            "quadratic" => 3,
            _ => match name.strip_prefix("bspline:").map(str::parse::<usize>) {
                Some(Ok(m)) => m,
                _ => {
                    return Err(Error::param(
                        "basis",
                        "haar, linear, quadratic or bspline:M (1 ≤ M ≤ 16)",
                        name,
                    ))
                }
            },
        };
        BSpline::new(m)
    }

    /// The basis' canonical name (`haar`, `linear`, `quadratic` or `bspline:M`).
    pub fn name(&self) -> String {
        match self.m {
            1 => "haar".into(),
            2 => "linear".into(),
            3 => "quadratic".into(),
            m => format!("bspline:{m}"),
        }
    }

    /// The order `m` (degree `m − 1`).
    pub fn order(&self) -> usize {
        self.m
    }

    /// `N_m(x)`; relative error ≤ 3·m·ε.
    pub fn phi(&self, x: f64) -> f64 {
        n_eval(self.m, x)
    }

    /// `ψ_m(x) = Σ q_k N_m(2x − k)`; absolute error ≤ 3·m·ε·Σ|q_k|·max N_m.
    pub fn psi(&self, x: f64) -> f64 {
        let y = 2.0 * x;
        self.q
            .iter()
            .enumerate()
            .map(|(k, &qk)| qk * n_eval(self.m, y - k as f64))
            .sum()
    }

    /// `N_m` as polynomial pieces on the unit intervals `[k, k+1)` of its support `[0, m]`.
    pub fn phi_pieces(&self) -> &PiecewisePoly {
        &self.phi
    }

    /// `ψ_m` as polynomial pieces on the half intervals `[s/2, (s+1)/2)` of `[0, 2m − 1]`.
    pub fn psi_pieces(&self) -> &PiecewisePoly {
        &self.psi
    }

    /// Two-scale sequence `p_k`, `k = 0..=m` (eq. 4.16; Σ p_k = 2).
    pub fn p(&self) -> &[f64] {
        &self.p
    }

    /// Wavelet sequence `q_k`, `k = 0..=3m − 2` (eq. 4.18).
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Length of φ's support, `m`.
    pub fn phi_support(&self) -> usize {
        self.m
    }

    /// Length of ψ's support, `2m − 1`.
    pub fn psi_support(&self) -> usize {
        2 * self.m - 1
    }
}

/// The basis function along one axis: the scaling function φ = N_m or the wavelet ψ_m (one
/// factor of a 2D basis function φφ, φψ, ψφ, ψψ; see `patch::Product` and `wavelet::Kind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AxisFunction {
    Phi,
    Psi,
}

impl AxisFunction {
    /// Length of the factor's support in unit cells: `m` for φ, `2m − 1` for ψ.
    pub fn support(self, bs: &BSpline) -> usize {
        match self {
            AxisFunction::Phi => bs.phi_support(),
            AxisFunction::Psi => bs.psi_support(),
        }
    }

    /// Distance between the factor's knots: 1 for φ, ½ for ψ.
    pub fn knot_step(self) -> f64 {
        match self {
            AxisFunction::Phi => 1.0,
            AxisFunction::Psi => 0.5,
        }
    }

    /// Number of knot intervals per unit cell: 1 for φ, 2 for ψ.
    pub fn intervals_per_cell(self) -> i64 {
        match self {
            AxisFunction::Phi => 1,
            AxisFunction::Psi => 2,
        }
    }

    /// The factor's polynomial pieces, one per knot interval (see [`BSpline::phi_pieces`],
    /// [`BSpline::psi_pieces`]).
    pub fn pieces(self, bs: &BSpline) -> &PiecewisePoly {
        match self {
            AxisFunction::Phi => bs.phi_pieces(),
            AxisFunction::Psi => bs.psi_pieces(),
        }
    }

    /// Point value (half-open knot intervals), from [`BSpline::phi`] / [`BSpline::psi`].
    pub fn eval(self, bs: &BSpline, x: f64) -> f64 {
        match self {
            AxisFunction::Phi => bs.phi(x),
            AxisFunction::Psi => bs.psi(x),
        }
    }

    /// `max over pieces of Σ_j |c_j|·(2h)^j` with `c_j` the piece's coefficients in its local
    /// variable and `h` the knot step: bounds `Σ_k |a_k| Δ^k` for the piece composed with any
    /// affine map that keeps the argument inside the knot interval (used by the error bound).
    pub fn magnitude(self, bs: &BSpline) -> f64 {
        let h2 = 2.0 * self.knot_step();
        self.pieces(bs)
            .pieces
            .iter()
            .map(|p| {
                p.c.iter()
                    .rev()
                    .fold(0.0, |acc: f64, &c| acc * h2 + c.abs())
            })
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        (0..=n).map(move |i| lo + (hi - lo) * i as f64 / n as f64)
    }

    /// Reference: the closed forms of N_2 (hat) and N_3 (quadratic), written by hand.
    #[test]
    fn eval_and_pieces_match_closed_forms_m2_m3() {
        let n2 = |x: f64| {
            if (0.0..1.0).contains(&x) {
                x
            } else if (1.0..2.0).contains(&x) {
                2.0 - x
            } else {
                0.0
            }
        };
        let n3 = |x: f64| {
            if (0.0..1.0).contains(&x) {
                x * x / 2.0
            } else if (1.0..2.0).contains(&x) {
                (-2.0 * x * x + 6.0 * x - 3.0) / 2.0
            } else if (2.0..3.0).contains(&x) {
                (3.0 - x) * (3.0 - x) / 2.0
            } else {
                0.0
            }
        };
        let b2 = BSpline::new(2).unwrap();
        let b3 = BSpline::new(3).unwrap();
        for x in grid(-0.5, 3.5, 400) {
            assert!((b2.phi(x) - n2(x)).abs() <= 4e-16, "{x}");
            assert!((b2.phi_pieces().eval(x) - n2(x)).abs() <= 4e-16, "{x}");
            assert!((b3.phi(x) - n3(x)).abs() <= 1e-15, "{x}");
            assert!((b3.phi_pieces().eval(x) - n3(x)).abs() <= 1e-15, "{x}");
        }
        let b1 = BSpline::new(1).unwrap();
        assert_eq!(b1.phi(0.0), 1.0);
        assert_eq!(b1.phi(1.0), 0.0);
        assert_eq!(b1.phi(-0.0), 1.0);
    }

    /// Two independent evaluations (value recursion vs. expanded polynomial pieces) agree, for
    /// φ and ψ, m = 1..=6.
    #[test]
    fn recursion_eval_agrees_with_polynomial_pieces() {
        for m in 1..=6 {
            let b = BSpline::new(m).unwrap();
            for x in grid(-0.25, 2.0 * m as f64, 997) {
                assert!(
                    (b.phi(x) - b.phi_pieces().eval(x)).abs() <= 1e-14,
                    "m={m} x={x}"
                );
                assert!(
                    (b.psi(x) - b.psi_pieces().eval(x)).abs() <= 1e-13,
                    "m={m} x={x}"
                );
            }
        }
    }

    #[test]
    fn refinement_partition_of_unity_and_unit_integral() {
        for m in 1..=6 {
            let b = BSpline::new(m).unwrap();
            assert!((b.p().iter().sum::<f64>() - 2.0).abs() < 1e-15);
            assert!((b.phi_pieces().integral() - 1.0).abs() <= 1e-14, "m={m}");
            assert!(b.psi_pieces().integral().abs() <= 1e-13, "m={m}");
            for x in grid(-1.0, m as f64 + 1.0, 501) {
                let two_scale: f64 = b
                    .p()
                    .iter()
                    .enumerate()
                    .map(|(k, &pk)| pk * b.phi(2.0 * x - k as f64))
                    .sum();
                assert!((two_scale - b.phi(x)).abs() <= 1e-14, "m={m} x={x}");
                let unity: f64 = (-(m as i64) - 1..=m as i64 + 1)
                    .map(|k| b.phi(x - k as f64))
                    .sum();
                assert!((unity - 1.0).abs() <= 1e-14, "m={m} x={x}");
            }
        }
    }

    #[test]
    fn q_matches_published_sequences() {
        let q1 = BSpline::new(1).unwrap().q().to_vec();
        assert_eq!(q1, vec![1.0, -1.0]);
        let q2 = BSpline::new(2).unwrap().q().to_vec();
        let expected = [1.0, -6.0, 10.0, -6.0, 1.0].map(|v| v / 12.0);
        for (a, b) in q2.iter().zip(expected) {
            assert!((a - b).abs() <= 1e-16);
        }
        assert_eq!(q2.len(), 5);
    }

    /// Exact Gram integrals: ∫ ψ_m(x) N_m(x − k) dx = 0 for every integer k, computed piece by
    /// piece on the half intervals where both are polynomials.
    #[test]
    fn psi_is_orthogonal_to_every_scaling_function_of_its_level() {
        for m in 1..=6 {
            let b = BSpline::new(m).unwrap();
            let psi = b.psi_pieces();
            for k in -(m as i64)..(2 * m as i64) {
                let mut gram = 0.0;
                for s in 0..2 * (2 * m - 1) {
                    let a = s as f64 * 0.5;
                    let (pp, _) = psi.local_at(a).unwrap();
                    let Some((np, _)) = b.phi_pieces().local_at(a - k as f64) else {
                        continue;
                    };
                    gram += pp.mul(&np).integral(0.0, 0.5);
                }
                assert!(gram.abs() <= 1e-14, "m={m} k={k} gram={gram}");
            }
            // the test is not vacuous: ψ's own Gram integral is far from zero
            let self_gram: f64 = (0..2 * (2 * m - 1))
                .map(|s| {
                    let (pp, _) = psi.local_at(s as f64 * 0.5).unwrap();
                    pp.mul(&pp).integral(0.0, 0.5)
                })
                .sum();
            assert!(self_gram > 1e-6, "m={m}");
        }
    }

    #[test]
    fn parse_names() {
        assert_eq!(BSpline::parse("haar").unwrap().order(), 1);
        assert_eq!(BSpline::parse("quadratic").unwrap().order(), 3);
        assert_eq!(BSpline::parse("bspline:5").unwrap().order(), 5);
        assert!(BSpline::parse("bspline:0").is_err());
        assert!(BSpline::parse("bspline:x").is_err());
        assert!(BSpline::parse("cubic").is_err());
        assert_eq!(BSpline::parse("bspline:2").unwrap().name(), "linear");
    }
}
