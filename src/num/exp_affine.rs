//! `∫ e^{affine}` over a segment in an arithmetic `R` ([`exp_affine_integral_in`]): the constant
//! case of [`crate::num::expint`], in an emulated shader's operations.

use crate::real::Real;

/// `len·∫_0^1 exp(e0 + (e1 − e0)·σ) dσ` in arithmetic `R`: the constant-polynomial case of
/// [`crate::num::expint::piece_integral`] (the integral of ρ^Y over a segment on one side of
/// `fog_y`), written over [`Real`] so a shader's arithmetic can be emulated. For `R = f64` it
/// performs the same operations in the same order as `piece_integral(&[1.0], len, e0, e1)` and
/// is bit-identical to it (tested); error bound: as [`crate::num::expint::piece_integral`]'s
/// with `Q = 1` and `R`'s ε.
///
/// Why a second code: [`crate::num::expint`] is the exact integrators' f64 kernel for any
/// polynomial; this is only its constant case, in the emulated shader's arithmetic (`R`'s `exp`
/// and multiply-add), so that the as-stated method's GPU error model is measured on the
/// operations a GPU port would perform (see [`crate::num::expint::int_decay`]).
pub fn exp_affine_integral_in<R: Real>(len: R, e0: R, e1: R) -> R {
    if len == R::zero() {
        return R::zero();
    }
    // integrate in the decaying orientation (the constant is its own reflection σ ↦ 1 − σ)
    let (hi, c) = if e1 <= e0 {
        (e0, e1 - e0)
    } else {
        (e1, e0 - e1)
    };
    len * hi.exp() * exp_decay_integral_in(c)
}

/// `∫_0^1 e^{cσ} dσ` for `c ≤ 0` in `R`, by [`crate::num::expint::int_decay`]'s three regimes
/// (series for |c| ≤ 1, ⌈|c|⌉ re-expanded sub-pieces up to 64, integration by parts beyond).
fn exp_decay_integral_in<R: Real>(c: R) -> R {
    let r = R::from_f64;
    let series = |c: R| -> R {
        let mut term = r(1.0);
        let mut sum = R::zero();
        for n in 0..22 {
            let inner = R::zero() + r(1.0) / r((n + 1) as f64);
            sum = term.mad(inner, sum);
            term = term * (c / r((n + 1) as f64));
            if term.abs().to_f64() * 2.72 <= 8.7e-19 {
                break;
            }
        }
        sum
    };
    let a = -c;
    if a <= r(1.0) {
        return series(c);
    }
    if a <= r(64.0) {
        let pieces = libm::ceil(a.to_f64()) as usize;
        let delta = r(1.0) / r(pieces as f64);
        let cd = c * delta;
        let mut sum = R::zero();
        for i in 0..pieces {
            let s0 = r(i as f64) * delta;
            sum = ((c * s0).exp() * delta).mad(series(cd), sum);
        }
        return sum;
    }
    let scale = r(1.0) / c;
    let at0 = R::zero() + scale * r(1.0);
    let at1 = R::zero() + scale * r(1.0);
    c.exp() * at1 - at0
}
