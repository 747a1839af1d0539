//! Numerical utilities shared by every algorithm family, each with its error bound and valid
//! range in its doc comment and unit tests beside it.
//!
//! | module | holds |
//! | --- | --- |
//! | [`poly`] | polynomials and piecewise polynomials: Horner evaluation, affine composition, exact integrals |
//! | [`expint`] | exponential moments: ∫ polynomial × exp(affine) over a piece, its φ-function moments |
//! | [`exp_affine`] | ∫ exp(affine) over a segment in an emulated arithmetic `R` |
//! | [`quadrature`] | Gauss–Legendre rules on [0, 1] (and their cache), adaptive Gauss–Kronrod |
//! | [`special`] | erf differences free of cancellation |
//! | [`sum`] | Neumaier-compensated sums |
//! | [`rng`] | the deterministic generator of tests, benches and randomised checks |
//! | [`unit`](mod@unit) | scale-invariant normalisation of vectors |

pub mod exp_affine;
pub mod expint;
pub mod poly;
pub mod quadrature;
pub mod rng;
pub mod special;
pub mod sum;
pub mod unit;
