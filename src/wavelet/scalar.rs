//! The floating-point types the transform is generic over.
//!
//! [`Scalar`] is deliberately not a sub-trait of [`crate::real::Real`]: the transform runs in
//! native `f32` and `f64`, while `Real`'s models are f64 and the emulated [`crate::real::Gpu32`]
//! types. Making `f32` a `Real` would give it `exp`, `recip` and `mad` — a sixth, undocumented
//! arithmetic model beside [`crate::real::Arith`]'s five — and `Gpu32` lacks the `Default`,
//! `EPSILON` and `DTYPE` the transform needs; the two traits share only `from_f64`/`to_f64`.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Mul, Neg, Sub};

/// `f32` or `f64`. Filters are held in f64 and rounded once to `T` per call; every operation is
/// then carried out in `T`.
pub trait Scalar:
    Copy
    + Debug
    + Default
    + PartialOrd
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Neg<Output = Self>
    + AddAssign
{
    /// Unit roundoff ε of the type (2^-52 for f64, 2^-23 for f32).
    const EPSILON: f64;
    /// The `.npy` storage type of the type.
    const DTYPE: crate::io::Dtype;
    /// The largest finite value of the type, as f64.
    const MAX: f64;
    /// The smallest positive normal value of the type, as f64.
    const MIN_POSITIVE: f64;
    fn from_f64(v: f64) -> Self;
    fn to_f64(self) -> f64;
    #[inline]
    fn zero() -> Self {
        Self::default()
    }
}

impl Scalar for f64 {
    const EPSILON: f64 = f64::EPSILON;
    const DTYPE: crate::io::Dtype = crate::io::Dtype::F64;
    const MAX: f64 = f64::MAX;
    const MIN_POSITIVE: f64 = f64::MIN_POSITIVE;
    #[inline]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
}

impl Scalar for f32 {
    const EPSILON: f64 = f32::EPSILON as f64;
    const DTYPE: crate::io::Dtype = crate::io::Dtype::F32;
    const MAX: f64 = f32::MAX as f64;
    const MIN_POSITIVE: f64 = f32::MIN_POSITIVE as f64;
    #[inline]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self as f64
    }
}
