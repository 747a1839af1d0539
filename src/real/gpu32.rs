//! Emulated GPU f32 arithmetic ([`Gpu32`]): IEEE f32 with optional fused multiply-add and
//! vendor-bound fast transcendentals.

use super::mix::splitmix64_mix;
use super::Real;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// Emulated GPU f32 arithmetic: `FMA` fuses `mad`, `APPROX` uses fast `exp`/`rcp`/division.
#[derive(Clone, Copy, Debug, Default, PartialEq, PartialOrd)]
pub struct Gpu32<const FMA: bool, const APPROX: bool>(pub f32);

/// Moves `v` by `k` f32 ulps (away from zero for k > 0), never crossing zero or leaving the
/// finite range.
pub(super) fn step_ulps(v: f32, k: i64) -> f32 {
    if !v.is_finite() || v == 0.0 || k == 0 {
        return v;
    }
    let mag = (v.to_bits() & 0x7fff_ffff) as i64;
    let nm = (mag + k).clamp(1, 0x7f7f_ffff) as u32;
    f32::from_bits(nm | (v.to_bits() & 0x8000_0000))
}

/// A deterministic pseudo-random ulp offset in `[−bound, bound]` keyed by `bits` (the SplitMix64
/// finaliser of the bits, salted per function).
fn jitter(bits: u32, salt: u64, bound: u64) -> i64 {
    (splitmix64_mix(bits as u64 ^ salt) % (2 * bound + 1)) as i64 - bound as i64
}

/// Maximum ulp error the vendor documents for `__expf(x)`.
pub fn expf_ulp_bound(x: f32) -> u64 {
    2 + (1.173 * x.abs()).floor() as u64
}

macro_rules! gpu_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const F: bool, const A: bool> $tr for Gpu32<F, A> {
            type Output = Self;
            #[inline]
            fn $f(self, o: Self) -> Self {
                Gpu32(self.0 $op o.0)
            }
        }
    };
}
gpu_op!(Add, add, +);
gpu_op!(Sub, sub, -);
gpu_op!(Mul, mul, *);

impl<const F: bool, const A: bool> Div for Gpu32<F, A> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        if A {
            self * o.recip()
        } else {
            Gpu32(self.0 / o.0)
        }
    }
}

impl<const F: bool, const A: bool> Neg for Gpu32<F, A> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Gpu32(-self.0)
    }
}

impl<const F: bool, const A: bool> AddAssign for Gpu32<F, A> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        self.0 += o.0;
    }
}

impl<const F: bool, const A: bool> Real for Gpu32<F, A> {
    #[inline]
    fn from_f64(v: f64) -> Self {
        Gpu32(v as f32)
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self.0 as f64
    }
    #[inline]
    fn mad(self, b: Self, c: Self) -> Self {
        if F {
            Gpu32(libm::fmaf(self.0, b.0, c.0))
        } else {
            Gpu32(self.0 * b.0 + c.0)
        }
    }
    #[inline]
    fn exp(self) -> Self {
        let r = libm::exp(self.0 as f64) as f32;
        if A {
            Gpu32(step_ulps(
                r,
                jitter(self.0.to_bits(), 0, expf_ulp_bound(self.0)),
            ))
        } else {
            Gpu32(r)
        }
    }
    #[inline]
    fn recip(self) -> Self {
        let r = 1.0 / self.0;
        if A {
            Gpu32(step_ulps(r, jitter(self.0.to_bits(), 0x5555, 1)))
        } else {
            Gpu32(r)
        }
    }
    #[inline]
    fn sqrt(self) -> Self {
        Gpu32(libm::sqrtf(self.0))
    }
    #[inline]
    fn abs(self) -> Self {
        Gpu32(self.0.abs())
    }
    fn name() -> &'static str {
        match (F, A) {
            (false, false) => "f32",
            (true, false) => "f32+fma",
            (false, true) => "f32+approx",
            (true, true) => "f32+fma+approx",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f32, b: f32) -> u64 {
        crate::oracle::ulps_f32(a as f64, b as f64)
    }

    #[test]
    fn approx_exp_stays_within_the_documented_bound_and_varies() {
        let mut moved = 0;
        for i in 0..2000 {
            let x = -20.0 + i as f32 * 0.02;
            let exact = libm::exp(x as f64) as f32;
            let u = ulps(Gpu32::<false, true>(x).exp().0, exact);
            assert!(u <= expf_ulp_bound(x), "x={x} u={u}");
            moved += (u > 0) as usize;
            assert_eq!(Gpu32::<false, false>(x).exp().0, exact);
        }
        assert!(
            moved > 1000,
            "the emulation perturbs most results ({moved})"
        );
        for x in [0.1f32, 3.0, 1e-20, 7e30, -5.0] {
            assert!(ulps(Gpu32::<true, true>(x).recip().0, 1.0 / x) <= 1);
            // fast division: ≤ 2 ulp (1 from rcp, ½ + ½ from the rounded product)
            let q = (Gpu32::<false, true>(3.0) / Gpu32(x)).0;
            assert!(ulps(q, 3.0 / x) <= 2, "x={x}");
        }
    }

    #[test]
    fn fma_rounds_once() {
        // a·b = 1 − 2^-46 exactly; rounded to f32 it is 1, so without FMA the sum is 0
        let a = 1.0 + f32::EPSILON;
        let b = 1.0 - f32::EPSILON;
        let c = -1.0f32;
        let exact = ((a as f64) * (b as f64) + c as f64) as f32;
        assert_ne!(exact, 0.0);
        assert_eq!(Gpu32::<true, false>(a).mad(Gpu32(b), Gpu32(c)).0, exact);
        assert_eq!(Gpu32::<false, false>(a).mad(Gpu32(b), Gpu32(c)).0, 0.0);
        assert_eq!(<f64 as Real>::mad(2.0, 3.0, 1.0), 7.0);
    }
}
