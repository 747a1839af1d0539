//! Sums over Gaussians that skip the terms the running sum absorbs: the density ρ(x) = Σ ρᵢ(x)
//! and the optical depth τ(p, q) = Σ ∫ρᵢ of [`crate::smoke::model::density`] and
//! [`crate::smoke::optical_depth::exact_rbf`], bit for bit.
//!
//! Both sums are taken left to right over non-negative terms. When the running sum s is a
//! normal double and the next term x satisfies 0 ≤ x < ulp(s)/2, round-to-nearest gives
//! fl(s + x) = s, so that term changes nothing and need not be computed. A cheap rigorous upper
//! bound decides it without evaluating the exponential or the erf difference:
//! - density: ρᵢ(x) = cᵢ·e^{−aᵢ²‖x − bᵢ‖²};
//! - line integral over a segment at distance δ from bᵢ: ∫ρᵢ ≤ cᵢ·(√π/aᵢ)·e^{−aᵢ²δ²} (the
//!   perpendicular part e^{−a²d⊥²} times the Gaussian's integral along the line beyond the
//!   segment's nearest end, erfc(y) ≤ e^{−y²}).
//!
//! The term is skipped only when a²δ² exceeds ln(bound prefactor) − ln(ulp(s)/2) by 1 (a factor
//! e of slack over the computed terms' few-ulp rounding) and s ≥ 2⁻⁸⁰⁰ (far from subnormal
//! terms). Every other term is computed by the same function, on the same arguments, in the same
//! order as the plain sums (the line integrals by [`Rbf::line_integral`]'s operations, with the
//! segment's length and direction computed once per segment instead of once per term), so the
//! results are the same bits (tested against them on random media).

use crate::num::special::erf_diff_w;
use crate::smoke::model::{Rbf, SQRT_PI};
use crate::smoke::optical_depth::clip_to_box;
use glam::DVec3;

/// Smallest running sum at which terms are skipped (2⁻⁸⁰⁰).
const MIN_SUM: f64 = 1.5e-241;

/// A list of Gaussians with the logarithms of their bounds' prefactors, for the absorbed sums.
#[derive(Clone, Debug)]
pub struct AbsorbedSums {
    rbfs: Vec<Rbf>,
    /// ln cᵢ + 1, for ρᵢ.
    ln_point: Vec<f64>,
    /// ln(cᵢ·√π/aᵢ) + 1, for ∫ρᵢ.
    ln_line: Vec<f64>,
    /// aᵢ².
    a2: Vec<f64>,
    /// √π/(2aᵢ).
    half_norm: Vec<f64>,
}

/// ln(ulp(s)/2) for a normal s ≥ [`MIN_SUM`] (exact: a power of two).
#[inline]
fn ln_half_ulp(s: f64) -> f64 {
    let e = ((s.to_bits() >> 52) & 0x7ff) as i64 - 1023;
    (e - 53) as f64 * std::f64::consts::LN_2
}

impl AbsorbedSums {
    /// The Gaussians `rbfs`, in this order (the order of the sums).
    pub fn new(rbfs: Vec<Rbf>) -> Self {
        let ln_point = rbfs.iter().map(|r| libm::log(r.density) + 1.0).collect();
        let ln_line = rbfs
            .iter()
            .map(|r| libm::log(r.density * SQRT_PI / r.inverse_width) + 1.0)
            .collect();
        let a2 = rbfs
            .iter()
            .map(|r| r.inverse_width * r.inverse_width)
            .collect();
        let half_norm = rbfs
            .iter()
            .map(|r| SQRT_PI / (2.0 * r.inverse_width))
            .collect();
        AbsorbedSums {
            rbfs,
            ln_point,
            ln_line,
            a2,
            half_norm,
        }
    }

    /// The Gaussians, in order.
    pub fn rbfs(&self) -> &[Rbf] {
        &self.rbfs
    }

    /// ρ(x) = Σ ρᵢ(x): the bits of [`crate::smoke::model::density`] over the same list.
    pub fn density(&self, x: DVec3) -> f64 {
        let mut s = 0.0;
        for (i, r) in self.rbfs.iter().enumerate() {
            if s >= MIN_SUM {
                let e = self.a2[i] * (x - r.center).length_squared();
                if e > self.ln_point[i] - ln_half_ulp(s) {
                    continue;
                }
            }
            s += r.eval(x);
        }
        s
    }

    /// τ(p, q) = Σ ∫ρᵢ over the part of p → q inside the box `[min, max]`: the bits of
    /// [`crate::smoke::optical_depth::exact_rbf`] over the same list.
    pub fn optical_depth(&self, min: DVec3, max: DVec3, p: DVec3, q: DVec3) -> f64 {
        let Some((a, b)) = clip_to_box(min, max, p, q) else {
            return 0.0;
        };
        let v = b - a;
        let len = v.length();
        if !(len > 0.0) {
            // every term is 0 (see Rbf::line_integral)
            return 0.0;
        }
        let u = v / len;
        let mut t = 0.0;
        for (i, r) in self.rbfs.iter().enumerate() {
            if r.density == 0.0 {
                continue;
            }
            // Rbf::line_integral(a, b), with the segment's length and direction computed once
            let w = r.center - a;
            let tc = w.dot(u);
            let perp = w - tc * u;
            let d2 = perp.length_squared();
            if t >= MIN_SUM {
                let out = if tc < 0.0 {
                    -tc
                } else if tc > len {
                    tc - len
                } else {
                    0.0
                };
                let e = self.a2[i] * (d2 + out * out);
                if e > self.ln_line[i] - ln_half_ulp(t) {
                    continue;
                }
            }
            let ai = r.inverse_width;
            t += r.density
                * libm::exp(-self.a2[i] * d2)
                * self.half_norm[i]
                * erf_diff_w(-ai * tc, ai * len);
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::smoke::model::density;
    use crate::smoke::optical_depth::exact_rbf;

    /// Reference: the plain sums over the same list; random media of narrow and wide Gaussians
    /// with densities over 12 decades (and some zero), points and segments inside, across and
    /// outside the box, and zero-length segments.
    #[test]
    fn absorbed_sums_equal_the_plain_sums_bit_for_bit() {
        let mut g = crate::num::rng::Lcg(99);
        let (mn, mx) = (DVec3::splat(-1.0), DVec3::splat(1.0));
        let mut skipped_any = false;
        for case in 0..40 {
            let n = 1 + case * 25;
            let rbfs: Vec<Rbf> = (0..n)
                .map(|i| Rbf {
                    center: DVec3::new(g.range(-1.2, 1.2), g.range(-1.2, 1.2), g.range(-1.2, 1.2)),
                    density: if i % 7 == 3 {
                        0.0
                    } else {
                        libm::pow(10.0, g.range(-8.0, 4.0))
                    },
                    inverse_width: libm::pow(10.0, g.range(-0.5, 2.0)),
                })
                .collect();
            let sums = AbsorbedSums::new(rbfs.clone());
            let mut pt = || DVec3::new(g.range(-1.5, 1.5), g.range(-1.5, 1.5), g.range(-1.5, 1.5));
            for _ in 0..60 {
                let (x, p, q) = (pt(), pt(), pt());
                assert_eq!(
                    sums.density(x).to_bits(),
                    density(&rbfs, x).to_bits(),
                    "density, case {case}, x {x}"
                );
                assert_eq!(
                    sums.optical_depth(mn, mx, p, q).to_bits(),
                    exact_rbf(&rbfs, mn, mx, p, q).to_bits(),
                    "tau, case {case}, {p} -> {q}"
                );
                assert_eq!(
                    sums.optical_depth(mn, mx, p, p).to_bits(),
                    exact_rbf(&rbfs, mn, mx, p, p).to_bits()
                );
                // some terms must actually be skipped for the test to test the skipping
                let mut s = 0.0;
                for (i, r) in rbfs.iter().enumerate() {
                    if s >= MIN_SUM
                        && sums.a2[i] * (x - r.center).length_squared()
                            > sums.ln_point[i] - ln_half_ulp(s)
                    {
                        skipped_any = true;
                    }
                    s += r.eval(x);
                }
            }
        }
        assert!(skipped_any);
    }

    /// ln(ulp(s)/2) against the ulp computed by stepping to the next double.
    #[test]
    fn half_ulp_logarithm() {
        for s in [MIN_SUM, 1e-200, 3e-17, 0.7, 1.0, 1.5, 2.0, 123.456, 1e300] {
            let ulp = f64::from_bits(s.to_bits() + 1) - s;
            let want = libm::log(ulp / 2.0);
            assert!((ln_half_ulp(s) - want).abs() < 1e-9, "{s}");
        }
    }
}
