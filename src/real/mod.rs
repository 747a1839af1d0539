//! Scalar arithmetic models: the f64 oracle and emulated GPU f32.
//!
//! Kernels that a GPU port runs (propagation sweeps, ray marches) are written once, generic over
//! [`Real`]; run with `f64` they are the oracle's as-stated method, run with [`Gpu32`] they
//! compute what a faithful shader computes, and the difference is the error budget of
//! `brume budget`.
//!
//! GPU model (each a documented choice; see `notes/errata.md`, "Oracle workflow"):
//! - **f32 arithmetic**, IEEE round-to-nearest for `+ − ×`; `a·b + c` fused (one rounding,
//!   `libm::fmaf`, correctly rounded on every platform) when `FMA`, two roundings otherwise.
//! - **approximate transcendentals** when `APPROX`, at the accuracy GPU vendors document: CUDA's
//!   `__expf(x)` has a maximum error of `2 + floor(|1.173·x|)` ulp; `rcp.approx.f32` 1 ulp;
//!   division becomes `a · rcp(b)` (`__fdividef`, ≤ 2 ulp) (CUDA C++ Programming Guide,
//!   "Intrinsic Functions"; PTX ISA, `rcp.approx`). The emulation takes the f64 result rounded to
//!   f32 and moves it by a deterministic pseudo-random number of ulps within the bound (a hash of
//!   the argument's bits), so a budget covers errors of either sign without depending on one
//!   vendor's bit pattern. Without `APPROX`, `exp` is the f64 result rounded to f32 and division
//!   is IEEE.
//! - **storage precision** (f16/f32 textures) is separate from the arithmetic: [`Dtype::round`]
//!   rounds a stored value to the precision of the texture holding it.
//!
//! [`Arith`] names the five arithmetic models (f64 and the four `Gpu32` instantiations) as
//! values, for lists of emulated runs; [`Arith::dispatch`] turns one into the `Gpu32<FMA,
//! APPROX>` instantiation of a generic kernel, the only place that match is written.

mod arith;
mod biased;
mod gpu32;
mod mix;
mod storage;

pub use arith::{Arith, ArithFn};
pub use biased::{device_exp_ulps, Gpu32ExpBiased};
pub use gpu32::{expf_ulp_bound, Gpu32};
pub use mix::splitmix64_mix;
pub use storage::{Dtype, Rounding, Store};

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// The arithmetic a kernel runs in.
pub trait Real:
    Copy
    + Send
    + Sync
    + PartialOrd
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
{
    /// Converts (rounding to nearest) from f64.
    fn from_f64(v: f64) -> Self;
    /// Converts (exactly) to f64.
    fn to_f64(self) -> f64;
    /// `self·b + c`.
    fn mad(self, b: Self, c: Self) -> Self;
    /// `e^self`.
    fn exp(self) -> Self;
    /// `1/self`.
    fn recip(self) -> Self;
    /// Square root (IEEE, correctly rounded in every model).
    fn sqrt(self) -> Self;
    /// `|self|` (exact: clears the sign bit).
    fn abs(self) -> Self;
    /// A short name for reports (`f64`, `f32`, `f32+fma`, `f32+fma+approx`, …).
    fn name() -> &'static str;
    #[inline]
    fn zero() -> Self {
        Self::from_f64(0.0)
    }
}

impl Real for f64 {
    #[inline]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn mad(self, b: Self, c: Self) -> Self {
        self * b + c
    }
    #[inline]
    fn exp(self) -> Self {
        libm::exp(self)
    }
    #[inline]
    fn recip(self) -> Self {
        1.0 / self
    }
    #[inline]
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    #[inline]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    fn name() -> &'static str {
        "f64"
    }
}
