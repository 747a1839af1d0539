//! Headroom of a transform: maps near either end of the type's normal range are transformed
//! scaled by an exact power of two; error figures take a maximum that keeps NaN.

use super::scalar::Scalar;

/// Bits of headroom kept below the overflow threshold during a transform: the coefficients
/// and every intermediate sum of the transforms brume accepts stay below `2^HEADROOM_BITS ·
/// max|C|` (measured growth at m = 16, 40 levels: below 2^12).
pub const HEADROOM_BITS: i32 = 64;

/// The power of two `s` that brings `max_abs · 2^−s` within `2^HEADROOM_BITS` of neither end of
/// the type's normal range: `s > 0` near overflow, `s < 0` for maps of tiny (subnormal)
/// magnitude, 0 otherwise (and for 0 or non-finite `max_abs`). Scaling by `2^−s` is exact.
pub(crate) fn headroom_shift<T: Scalar>(max_abs: f64) -> i32 {
    if !(max_abs > 0.0 && max_abs.is_finite()) {
        return 0;
    }
    let hi = libm::ldexp(T::MAX, -HEADROOM_BITS);
    let lo = libm::ldexp(T::MIN_POSITIVE, HEADROOM_BITS);
    if max_abs > hi {
        libm::ilogb(max_abs) - libm::ilogb(hi) + 1
    } else if max_abs < lo {
        libm::ilogb(max_abs) - libm::ilogb(lo)
    } else {
        0
    }
}

/// `max(a, b)` that propagates NaN (`f64::max` drops it): an error figure that saw a NaN is NaN.
pub fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// `max |v|` over the values, NaN if any is NaN (0 for none).
pub fn nan_max_abs(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, |acc, v| nan_max(acc, v.abs()))
}
