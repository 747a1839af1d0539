//! Polynomials with f64 coefficients, and piecewise polynomials on half-open intervals.
//!
//! The B-spline pieces ([`crate::bspline`]), the exact patch integrals ([`crate::patch`]) and the
//! exact fog integrators ([`crate::fog`]) all reduce to these: restrict a basis function to a
//! piece, compose it with the affine parametrisation of a ray, multiply, integrate.
//!
//! Error model: every operation is a short sum of products of the coefficients, so each result
//! carries a relative error of a few ε times the sum of the magnitudes of the terms involved
//! (Horner: ≤ 2·deg·ε·Σ|c_k||x|^k; integral on [t0, t1] ⊂ [0, 1]: ≤ (deg + 2)·ε·Σ|c_k|).

/// A polynomial `Σ c[k]·t^k`, lowest degree first. The zero polynomial has no coefficients.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Poly {
    pub c: Vec<f64>,
}

impl Poly {
    /// From coefficients, lowest degree first.
    pub fn new(c: Vec<f64>) -> Self {
        Poly { c }
    }

    /// The constant polynomial `v`.
    pub fn constant(v: f64) -> Self {
        Poly { c: vec![v] }
    }

    /// Degree (0 for constants and for the zero polynomial).
    pub fn degree(&self) -> usize {
        self.c.len().saturating_sub(1)
    }

    /// Horner evaluation ([`horner`]).
    #[inline]
    pub fn eval(&self, t: f64) -> f64 {
        horner(&self.c, t)
    }

    /// Product of two polynomials.
    pub fn mul(&self, o: &Poly) -> Poly {
        if self.c.is_empty() || o.c.is_empty() {
            return Poly::default();
        }
        let mut c = vec![0.0; self.c.len() + o.c.len() - 1];
        for (i, &a) in self.c.iter().enumerate() {
            for (j, &b) in o.c.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Poly { c }
    }

    /// `self + k·o`.
    pub fn add_scaled(&mut self, k: f64, o: &Poly) {
        if self.c.len() < o.c.len() {
            self.c.resize(o.c.len(), 0.0);
        }
        for (a, &b) in self.c.iter_mut().zip(&o.c) {
            *a += k * b;
        }
    }

    /// `k·self`.
    pub fn scaled(&self, k: f64) -> Poly {
        Poly {
            c: self.c.iter().map(|&v| v * k).collect(),
        }
    }

    /// The polynomial `t ↦ self(a + b·t)`, expanded by Horner's scheme on polynomials
    /// ([`compose_affine`]).
    pub fn compose_affine(&self, a: f64, b: f64) -> Poly {
        let mut c = vec![0.0; self.c.len()];
        compose_affine(&self.c, a, b, &mut c);
        Poly { c }
    }

    /// The antiderivative vanishing at 0.
    pub fn antiderivative(&self) -> Poly {
        let mut c = Vec::with_capacity(self.c.len() + 1);
        c.push(0.0);
        for (k, &v) in self.c.iter().enumerate() {
            c.push(v / (k as f64 + 1.0));
        }
        Poly { c }
    }

    /// The derivative.
    pub fn derivative(&self) -> Poly {
        Poly {
            c: self
                .c
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, &v)| v * k as f64)
                .collect(),
        }
    }

    /// Exact integral on `[t0, t1]` (to rounding: see the module's error model).
    pub fn integral(&self, t0: f64, t1: f64) -> f64 {
        let a = self.antiderivative();
        a.eval(t1) - a.eval(t0)
    }
}

/// A piecewise polynomial: piece `i` holds on the half-open interval `[breaks[i], breaks[i+1])`
/// as a polynomial in the local variable `x − breaks[i]`; it is zero outside
/// `[breaks[0], breaks[last])`.
#[derive(Clone, Debug, PartialEq)]
pub struct PiecewisePoly {
    pub breaks: Vec<f64>,
    pub pieces: Vec<Poly>,
}

impl PiecewisePoly {
    /// Support `[breaks[0], breaks[last])`.
    pub fn support(&self) -> (f64, f64) {
        (self.breaks[0], *self.breaks.last().unwrap())
    }

    /// Index of the piece containing `x` (half-open), or `None` outside the support.
    pub fn piece_index(&self, x: f64) -> Option<usize> {
        let (lo, hi) = self.support();
        if !(x >= lo && x < hi) {
            return None;
        }
        // breaks are sorted; the last i with breaks[i] <= x
        let i = self.breaks.partition_point(|&b| b <= x) - 1;
        Some(i.min(self.pieces.len() - 1))
    }

    /// Value at `x` (half-open pieces: at a break, the piece on its right).
    pub fn eval(&self, x: f64) -> f64 {
        match self.piece_index(x) {
            Some(i) => self.pieces[i].eval(x - self.breaks[i]),
            None => 0.0,
        }
    }

    /// The piece containing `x0` re-expressed as a polynomial in `x − x0`, with the piece's end
    /// (exclusive); `None` outside the support.
    pub fn local_at(&self, x0: f64) -> Option<(Poly, f64)> {
        let i = self.piece_index(x0)?;
        Some((
            self.pieces[i].compose_affine(x0 - self.breaks[i], 1.0),
            self.breaks[i + 1],
        ))
    }

    /// Exact integral over the whole support.
    pub fn integral(&self) -> f64 {
        self.pieces
            .iter()
            .enumerate()
            .map(|(i, p)| p.integral(0.0, self.breaks[i + 1] - self.breaks[i]))
            .sum()
    }
}

/// Horner evaluation of `Σ q_k x^k` (coefficients lowest degree first).
#[inline]
pub fn horner(q: &[f64], x: f64) -> f64 {
    q.iter().rev().fold(0.0, |acc, &c| acc * x + c)
}

/// `q(a + b·τ)` as coefficients in τ (affine composition, exact up to rounding), written to
/// `out[..q.len()]`; Horner's scheme on polynomials, `r ← r·(a + bτ) + q_k`. See also
/// [`Poly::compose_affine`] (the same, allocating).
///
/// # Panics
/// If `out` is shorter than `q`.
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

    #[test]
    fn horner_and_compose_affine_against_direct_sums() {
        // reference: Σ q_k x^k by powers, and the composition checked pointwise
        let q = [1.0, -2.0, 3.0, 0.5];
        let direct = |c: &[f64], x: f64| -> f64 {
            c.iter()
                .enumerate()
                .map(|(k, &v)| v * x.powi(k as i32))
                .sum()
        };
        for &x in &[0.0, 0.25, 1.0, -2.0, 3.5] {
            assert!((horner(&q, x) - direct(&q, x)).abs() <= 1e-13 * (1.0 + direct(&q, x).abs()));
        }
        let mut r = [0.0; 4];
        compose_affine(&q, 0.3, -1.7, &mut r);
        for &t in &[0.0, 0.25, 1.0, -2.0] {
            let (a, b) = (direct(&q, 0.3 - 1.7 * t), direct(&r, t));
            assert!((a - b).abs() < 1e-12, "{a} {b}");
        }
        assert_eq!(horner(&[], 2.0), 0.0);
    }

    #[test]
    fn compose_and_integrate_match_hand_expansion() {
        // p(t) = 1 + 2t + 3t^2; p(1 + 2s) = 1 + 2 + 4s + 3(1 + 4s + 4s^2) = 6 + 16s + 12s^2
        let p = Poly::new(vec![1.0, 2.0, 3.0]);
        assert_eq!(p.compose_affine(1.0, 2.0).c, vec![6.0, 16.0, 12.0]);
        // ∫_0^2 p = 2 + 4 + 8 = 14
        assert_eq!(p.integral(0.0, 2.0), 14.0);
        assert_eq!(
            p.mul(&Poly::new(vec![0.0, 1.0])).c,
            vec![0.0, 1.0, 2.0, 3.0]
        );
        assert_eq!(p.derivative().c, vec![2.0, 6.0]);
    }

    #[test]
    fn piecewise_is_half_open() {
        let f = PiecewisePoly {
            breaks: vec![0.0, 1.0, 2.0],
            pieces: vec![Poly::constant(1.0), Poly::constant(2.0)],
        };
        assert_eq!(f.eval(0.0), 1.0);
        assert_eq!(f.eval(1.0), 2.0);
        assert_eq!(f.eval(2.0), 0.0);
        assert_eq!(f.eval(-0.0), 1.0);
        assert_eq!(f.eval(f64::NAN), 0.0);
        assert_eq!(f.integral(), 3.0);
    }
}
