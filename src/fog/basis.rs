//! One-dimensional factors of the fog's 2D basis functions (φ or ψ of order m) as polynomial
//! pieces on their knot intervals, in the form the fog integrators consume.
//!
//! A [`AxisPieces`] of support `[0, L)` with `per_unit` knot intervals per unit (1 for φ = N_m,
//! 2 for ψ_m) holds `L·per_unit` pieces; piece `p` covers `[p/per_unit, (p+1)/per_unit)` and is
//! stored as a polynomial in the interval's own local variable `a ∈ [0, 1)` (so its monomial
//! coefficients are O(1) and composition with a ray segment is well conditioned).

use crate::error::{Error, Result};

/// Largest B-spline order the fog integrators accept (ρ^XZ then has degree 2(m−1) ≤ 14 along a
/// segment, the core's limit).
pub const MAX_ORDER: usize = 8;

/// A 1D factor of a 2D basis function (φ or ψ, the [`crate::bspline::AxisFunction`] of one
/// axis) as polynomial pieces on its knot intervals.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisPieces {
    /// Knot intervals per unit length: 1 (φ) or 2 (ψ).
    pub per_unit: usize,
    /// Piece `p`: coefficients (ascending powers) in the local variable of knot interval `p`.
    pub pieces: Vec<Vec<f64>>,
}

impl AxisPieces {
    /// Support length in units.
    pub fn support(&self) -> usize {
        self.pieces.len() / self.per_unit
    }

    /// Value at `x` (function units), half-open knot intervals; 0 outside the support.
    pub fn eval(&self, x: f64) -> f64 {
        let s = x * self.per_unit as f64;
        let k = s.floor();
        if !(k >= 0.0) || k >= self.pieces.len() as f64 {
            return 0.0;
        }
        crate::num::poly::horner(&self.pieces[k as usize], s - k)
    }

    /// The scaling function φ = N_m (support [0, m)), one piece per unit interval, from
    /// [`crate::bspline::BSpline::phi_pieces`].
    ///
    /// # Errors
    /// [`Error::Parameter`] (`basis`) for an order outside 1..=[`MAX_ORDER`].
    pub fn phi(m: usize) -> Result<AxisPieces> {
        check_order(m)?;
        let b = crate::bspline::BSpline::new(m)?;
        Ok(AxisPieces::from_pieces(b.phi_pieces(), 1, m))
    }

    /// The wavelet ψ_m (support [0, 2m − 1)), two pieces per unit interval, from
    /// [`crate::bspline::BSpline::psi_pieces`] (pieces in `x − s/2` re-expressed in the half
    /// interval's own variable `a = 2·(x − s/2)`).
    ///
    /// # Errors
    /// [`Error::Parameter`] (`basis`) for an order outside 1..=[`MAX_ORDER`].
    pub fn psi(m: usize) -> Result<AxisPieces> {
        check_order(m)?;
        let b = crate::bspline::BSpline::new(m)?;
        Ok(AxisPieces::from_pieces(b.psi_pieces(), 2, m))
    }

    fn from_pieces(pp: &crate::num::poly::PiecewisePoly, per_unit: usize, m: usize) -> AxisPieces {
        let scale = 1.0 / per_unit as f64;
        let pieces = pp
            .pieces
            .iter()
            .map(|p| {
                let mut c = p.compose_affine(0.0, scale).c;
                c.resize(m, 0.0);
                c
            })
            .collect();
        AxisPieces { per_unit, pieces }
    }
}

/// Validates a B-spline order for the fog integrators.
///
/// # Errors
/// [`Error::Parameter`] (`basis`) for an order outside 1..=[`MAX_ORDER`].
pub fn check_order(m: usize) -> Result<()> {
    if m == 0 || m > MAX_ORDER {
        return Err(Error::param(
            "basis",
            format!("a B-spline order in 1..={MAX_ORDER} (1 = Haar, 2 = linear, 3 = quadratic)"),
            m,
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_and_quadratic_pieces_match_closed_forms() {
        let l = AxisPieces::phi(2).unwrap();
        assert_eq!(l.eval(0.5), 0.5);
        assert_eq!(l.eval(1.0), 1.0);
        assert_eq!(l.eval(1.5), 0.5);
        assert_eq!(l.eval(2.0), 0.0);
        let q = AxisPieces::phi(3).unwrap();
        // N_3(x) = x²/2 on [0,1), (−2x² + 6x − 3)/2 on [1,2), (3 − x)²/2 on [2,3)
        for &x in &[0.3, 1.2, 1.5, 2.7] {
            let e: f64 = if x < 1.0 {
                x * x / 2.0
            } else if x < 2.0 {
                (-2.0 * x * x + 6.0 * x - 3.0) / 2.0
            } else {
                (3.0 - x) * (3.0 - x) / 2.0
            };
            assert!((q.eval(x) - e).abs() < 1e-15);
        }
    }

    /// Reference: `BSpline::psi`, which sums q_k N_m(2x − k) pointwise (no pieces).
    #[test]
    fn psi_pieces_match_pointwise_two_scale_sum() {
        for m in 1..=4 {
            let f = AxisPieces::psi(m).unwrap();
            let b = crate::bspline::BSpline::new(m).unwrap();
            for i in -4..(2 * m as i32 - 1) * 40 + 4 {
                let x = i as f64 / 40.0 + 0.0123;
                assert!((f.eval(x) - b.psi(x)).abs() < 1e-13, "m={m} x={x}");
            }
        }
    }
}
