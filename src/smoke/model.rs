//! The medium model of 12.2: Gaussian radial basis functions (eq. 12.1–12.2, 12.7) and point
//! lights, with the closed forms every exact path is built from.
//!
//! ρ(x) = Σᵢ cᵢ·exp(−aᵢ²‖x − bᵢ‖²): `c` is the peak density and `a` the inverse width (eq. 12.1
//! calls them the other way round, see notes/errata.md). Optical depths are ∫ρ ds in world units.

use glam::DVec3;

/// One Gaussian particle, ρ(x) = c·exp(−a²‖x − b‖²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rbf {
    /// b, the centre.
    pub center: DVec3,
    /// c ≥ 0, the peak density (extinction per world unit at the centre).
    pub density: f64,
    /// a > 0, the inverse width.
    pub inverse_width: f64,
}

/// A point light of radiant intensity J (per channel): irradiance J/r² at distance r.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    pub position: DVec3,
    pub intensity: [f64; 3],
}

impl Rbf {
    /// ρᵢ(x), with `libm::exp`. Relative error ≤ 2 ulp + the rounding of ‖x − b‖².
    #[inline]
    pub fn eval(&self, x: DVec3) -> f64 {
        let a = self.inverse_width;
        self.density * libm::exp(-(a * a) * (x - self.center).length_squared())
    }

    /// The radius beyond which this Gaussian is below `tol` (absolute density): √(ln(c/tol))/a,
    /// or `None` when c ≤ tol (the particle is below the tolerance everywhere).
    pub fn cutoff_radius(&self, tol: f64) -> Option<f64> {
        if !(self.density > tol) {
            return None;
        }
        if tol <= 0.0 {
            return Some(f64::INFINITY);
        }
        Some(libm::sqrt(libm::log(self.density / tol)) / self.inverse_width)
    }

    /// ∫ ρᵢ ds along the segment `p0 → p1` (world length), in closed form:
    /// c·e^{−a²d²}·√π/(2a)·[erf(a(t₁ − t_c)) − erf(a(t₀ − t_c))], d the distance from b to the
    /// line and t_c the closest approach, the erf difference taken by [`erf_diff`]
    /// (cancellation-free). The perpendicular distance is computed from the perpendicular vector
    /// (not ‖p−b‖² − t_c², which cancels). Relative error ≤ ~1e-14 (a few ulps per operation).
    pub fn line_integral(&self, p0: DVec3, p1: DVec3) -> f64 {
        let v = p1 - p0;
        let len = v.length();
        if !(len > 0.0) || self.density == 0.0 {
            return 0.0;
        }
        let u = v / len;
        let w = self.center - p0;
        let tc = w.dot(u);
        let perp = w - tc * u;
        let a = self.inverse_width;
        let d2 = perp.length_squared();
        self.density
            * libm::exp(-(a * a) * d2)
            * (SQRT_PI / (2.0 * a))
            * erf_diff_w(-a * tc, a * len)
    }

    /// The mean of ρᵢ over the axis-aligned box `[lo, hi]` (a product of three erf differences),
    /// exact to a few ulps per factor. Zero-thickness axes fall back to the point value on that
    /// axis.
    pub fn box_average(&self, lo: DVec3, hi: DVec3) -> f64 {
        let a = self.inverse_width;
        let mut m = self.density;
        for k in 0..3 {
            let w = hi[k] - lo[k];
            if w > 0.0 {
                let x0 = a * (lo[k] - self.center[k]);
                m *= erf_diff_w(x0, a * w) * (SQRT_PI / (2.0 * a * w));
            } else {
                let d = lo[k] - self.center[k];
                m *= libm::exp(-(a * a) * d * d);
            }
        }
        m
    }
}

/// √π.
pub const SQRT_PI: f64 = 1.772_453_850_905_516;

const GL8: [(f64, f64); 4] = [
    (0.183_434_642_495_649_8, 0.362_683_783_378_362_0),
    (0.525_532_409_916_329_0, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
];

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
        for &(node, weight) in &GL8 {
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

/// ρ(x) = Σ ρᵢ(x) over all particles, summed in their order (no cut-off).
pub fn density(rbfs: &[Rbf], x: DVec3) -> f64 {
    let mut s = 0.0;
    for r in rbfs {
        s += r.eval(x);
    }
    s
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

    #[test]
    fn line_integral_closed_form_matches_fine_quadrature() {
        let g = Rbf {
            center: DVec3::new(0.3, -0.2, 0.5),
            density: 2.5,
            inverse_width: 3.0,
        };
        let p0 = DVec3::new(-1.0, 0.1, 0.2);
        let p1 = DVec3::new(1.2, -0.4, 0.9);
        let n = 20000;
        let len = (p1 - p0).length();
        let mut s = 0.0;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            s += w * g.eval(p0 + t * (p1 - p0));
        }
        s *= len / n as f64 / 3.0;
        let v = g.line_integral(p0, p1);
        assert!(((v - s) / s).abs() < 1e-11, "{v} vs {s}");
        assert!(((g.line_integral(p1, p0) - v) / v).abs() < 1e-14);
        assert_eq!(g.line_integral(p0, p0), 0.0);
        // full line through the centre: c·√π/a
        let full = g.line_integral(g.center - DVec3::X * 100.0, g.center + DVec3::X * 100.0);
        assert!((full - 2.5 * SQRT_PI / 3.0).abs() < 1e-14);
    }

    #[test]
    fn box_average_matches_midpoint_sampling() {
        let g = Rbf {
            center: DVec3::new(0.1, 0.2, 0.3),
            density: 1.0,
            inverse_width: 2.0,
        };
        let lo = DVec3::new(0.0, -0.3, 0.4);
        let hi = DVec3::new(0.5, 0.1, 0.6);
        let n = 60;
        let mut s = 0.0;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let f = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) / n as f64;
                    s += g.eval(lo + f * (hi - lo));
                }
            }
        }
        s /= (n * n * n) as f64;
        // midpoint rule error ~ h²/24·f'' per axis: ~1e-5 relative here
        assert!(((g.box_average(lo, hi) - s) / s).abs() < 1e-4);
    }

    #[test]
    fn cutoff_radius_is_where_density_meets_tolerance() {
        let g = Rbf {
            center: DVec3::ZERO,
            density: 4.0,
            inverse_width: 0.5,
        };
        let r = g.cutoff_radius(1e-3).unwrap();
        let v = g.eval(DVec3::new(r, 0.0, 0.0));
        assert!((v - 1e-3).abs() < 1e-15);
        assert!(g.cutoff_radius(4.0).is_none());
    }
}
