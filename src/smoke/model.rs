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
    /// ρᵢ(x), with `libm::exp`. Relative error ≤ 2 ulp + the rounding of ‖x − b‖² (relative
    /// ε·a²‖x − b‖²) wherever `exp(−a²‖x − b‖²)` is a normal number. Where it underflows
    /// (or `a²`, `‖x − b‖²` overflow) while `c > 1`, the value is computed in the log domain,
    /// `exp(ln c − (a‖x − b‖)²)` with the distance scaled by a power of two: relative error
    /// ≤ 4 ulp + ε·(3·(a‖x − b‖)² + |ln c|) (≤ 1e−12 wherever the result is a normal number),
    /// so `c = 1e300, a²‖x − b‖² = 1100` gives 5.7e−178 instead of an early 0.
    #[inline]
    pub fn eval(&self, x: DVec3) -> f64 {
        let a = self.inverse_width;
        let v = libm::exp(-(a * a) * (x - self.center).length_squared());
        if v >= f64::MIN_POSITIVE || !(self.density > 1.0) {
            return self.density * v;
        }
        exp_log_domain(self.density, a, x - self.center)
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
    /// line and t_c the closest approach, the erf difference taken by [`crate::num::special::erf_diff`]
    /// (cancellation-free). The perpendicular distance is computed from the perpendicular vector
    /// (not ‖p−b‖² − t_c², which cancels). Relative error ≤ ~1e-14 (a few ulps per operation);
    /// where `e^{−a²d²}` underflows while `c > 1` the product `c·e^{−a²d²}` is formed in the
    /// log domain as in [`Rbf::eval`] (relative error ≤ ε·(3a²d² + |ln c|) + 1e−14).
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
        let g = libm::exp(-(a * a) * d2);
        let g = if g >= f64::MIN_POSITIVE || !(self.density > 1.0) {
            self.density * g
        } else {
            // the perpendicular factor underflows before the multiplication by c: log domain
            exp_log_domain(self.density, a, perp)
        };
        g * (SQRT_PI / (2.0 * a)) * crate::num::special::erf_diff_w(-a * tc, a * len)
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
                m *= crate::num::special::erf_diff_w(x0, a * w) * (SQRT_PI / (2.0 * a * w));
            } else {
                let d = lo[k] - self.center[k];
                m *= libm::exp(-(a * a) * d * d);
            }
        }
        m
    }
}

/// `c·exp(−(a·‖d‖)²)` as `exp(ln c − (a·‖d‖)²)`, `‖d‖` computed with `d` scaled by a power
/// of two (no overflow or underflow of the squares); `c > 0`.
fn exp_log_domain(c: f64, a: f64, d: DVec3) -> f64 {
    let big = d.abs().max_element();
    if big == 0.0 {
        return c;
    }
    let s = libm::ilogb(big);
    let ds = DVec3::new(
        libm::ldexp(d.x, -s),
        libm::ldexp(d.y, -s),
        libm::ldexp(d.z, -s),
    );
    let r = a * libm::ldexp(ds.length(), s);
    libm::exp(libm::log(c) - r * r)
}

pub use crate::num::special::SQRT_PI;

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
