//! Emulated GPU f32 whose `exp` errs by its whole bound in one direction ([`Gpu32ExpBiased`]):
//! the worst case of a device whose `exp` error has a systematic sign.

use super::gpu32::{expf_ulp_bound, step_ulps};
use super::{Gpu32, Real};
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// IEEE f32 arithmetic as [`Gpu32<FMA, false>`] (correctly rounded division and `sqrt`), except
/// that `exp(x)` is the correctly rounded value moved by [`device_exp_ulps`]`(x)` ulps, away
/// from zero when `UP`, towards zero otherwise.
///
/// Why: [`Gpu32`]'s fast `exp` moves each result by a pseudo-random number of ulps within the
/// bound, so over many cells of one ray the errors average out; a device whose `exp` errs with
/// the same sign for the arguments of one ray (measured on Mesa's lavapipe: the optical depth of
/// a faithful fog port above the unbiased model's by 3 f32 ulps, always upwards) accumulates
/// them. The two biased runs bound that accumulation to first order for sums of positive terms.
#[derive(Clone, Copy, Debug, Default, PartialEq, PartialOrd)]
pub struct Gpu32ExpBiased<const FMA: bool, const UP: bool>(pub f32);

/// The `exp` error a device model allows: the larger of 3 ulps (Mesa lavapipe, |x| ≤ 1,
/// measured) and the CUDA bound [`expf_ulp_bound`] (`2 + ⌊1.173·|x|⌋`, above lavapipe's
/// measured 59 ulps for 1 < |x| ≤ 80).
pub fn device_exp_ulps(x: f32) -> u64 {
    expf_ulp_bound(x).max(3)
}

macro_rules! op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const F: bool, const U: bool> $tr for Gpu32ExpBiased<F, U> {
            type Output = Self;
            #[inline]
            fn $f(self, o: Self) -> Self {
                Gpu32ExpBiased(self.0 $op o.0)
            }
        }
    };
}
op!(Add, add, +);
op!(Sub, sub, -);
op!(Mul, mul, *);
op!(Div, div, /);

impl<const F: bool, const U: bool> Neg for Gpu32ExpBiased<F, U> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Gpu32ExpBiased(-self.0)
    }
}

impl<const F: bool, const U: bool> AddAssign for Gpu32ExpBiased<F, U> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        self.0 += o.0;
    }
}

impl<const F: bool, const U: bool> Real for Gpu32ExpBiased<F, U> {
    #[inline]
    fn from_f64(v: f64) -> Self {
        Gpu32ExpBiased(v as f32)
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self.0 as f64
    }
    #[inline]
    fn mad(self, b: Self, c: Self) -> Self {
        Gpu32ExpBiased(Gpu32::<F, false>(self.0).mad(Gpu32(b.0), Gpu32(c.0)).0)
    }
    #[inline]
    fn exp(self) -> Self {
        let r = libm::exp(self.0 as f64) as f32;
        let k = device_exp_ulps(self.0) as i64;
        Gpu32ExpBiased(step_ulps(r, if U { k } else { -k }))
    }
    #[inline]
    fn recip(self) -> Self {
        Gpu32ExpBiased(1.0 / self.0)
    }
    #[inline]
    fn sqrt(self) -> Self {
        Gpu32ExpBiased(libm::sqrtf(self.0))
    }
    #[inline]
    fn abs(self) -> Self {
        Gpu32ExpBiased(self.0.abs())
    }
    fn name() -> &'static str {
        match (F, U) {
            (false, true) => "f32+exp-up",
            (false, false) => "f32+exp-down",
            (true, true) => "f32+fma+exp-up",
            (true, false) => "f32+fma+exp-down",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_moves_by_the_whole_bound_in_one_direction() {
        for i in 0..400 {
            let x = -20.0 + i as f32 * 0.05;
            let exact = libm::exp(x as f64) as f32;
            let k = device_exp_ulps(x) as i64;
            let (up, down) = (
                Gpu32ExpBiased::<false, true>(x).exp().0,
                Gpu32ExpBiased::<false, false>(x).exp().0,
            );
            assert_eq!(up.to_bits() as i64 - exact.to_bits() as i64, k, "x = {x}");
            assert_eq!(exact.to_bits() as i64 - down.to_bits() as i64, k, "x = {x}");
        }
        assert_eq!(device_exp_ulps(0.5), 3);
        assert_eq!(device_exp_ulps(-80.0), 95);
        // the rest is IEEE f32, unfused without FMA
        let (a, b) = (1.0 + f32::EPSILON, 1.0 - f32::EPSILON);
        let g = |v| Gpu32ExpBiased::<false, true>(v);
        assert_eq!(g(a).mad(g(b), g(-1.0)).0, 0.0);
        assert_eq!((g(1.0) / g(3.0)).0, 1.0f32 / 3.0);
    }
}
