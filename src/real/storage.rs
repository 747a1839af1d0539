//! Storage precision: the f16 / f32 / f64 formats values are stored in (`.npy` files, GPU
//! textures) and the rounding a value undergoes when stored.
//!
//! The arithmetic a kernel runs in is [`super::Real`]; what a texture holds is a [`Dtype`]. A
//! GPU port's error budget combines both: a kernel in `Gpu32` reading textures whose values were
//! passed through [`Dtype::round`].

use crate::error::{Error, Result};

/// A storage precision: of an array in a file ([`crate::io::read_npy`]) or of a texture.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dtype {
    F16,
    F32,
    F64,
}

impl Dtype {
    /// Rounds `v` to this precision (round to nearest, ties to even) and back to f64.
    pub fn round(self, v: f64) -> f64 {
        match self {
            Dtype::F16 => half::f16::from_f64(v).to_f64(),
            Dtype::F32 => v as f32 as f64,
            Dtype::F64 => v,
        }
    }

    /// Rounds every value of `values` in place ([`Dtype::round`]).
    pub fn round_all(self, values: &mut [f64]) {
        for v in values.iter_mut() {
            *v = self.round(*v);
        }
    }

    /// Parses `f16`, `f32` or `f64`.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming `precision` for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "f16" => Ok(Dtype::F16),
            "f32" => Ok(Dtype::F32),
            "f64" => Ok(Dtype::F64),
            _ => Err(Error::param("precision", "f16, f32 or f64", s)),
        }
    }
}

/// How a store to a narrower float format rounds a value it cannot hold.
///
/// Measured on Mesa's lavapipe: `textureStore` to r16float / rgba16float rounds toward zero,
/// while `pack2x16float` and f16 storage buffers round to nearest even.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Rounding {
    /// IEEE round to nearest, ties to even ([`Dtype::round`]).
    #[default]
    NearestEven,
    /// Truncation: the representable value of largest magnitude not above |v|, same sign
    /// (a finite value beyond the format's range stores as its largest finite value).
    TowardZero,
}

/// A storage format and how a store to it rounds: what writing a value to a texture or
/// buffer of that format does to it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Store {
    pub dtype: Dtype,
    pub rounding: Rounding,
}

impl Store {
    /// `dtype` with round-to-nearest-even stores.
    pub const fn nearest(dtype: Dtype) -> Store {
        Store {
            dtype,
            rounding: Rounding::NearestEven,
        }
    }

    /// `v` as stored ([`Dtype::round_with`]).
    pub fn round(self, v: f64) -> f64 {
        self.dtype.round_with(v, self.rounding)
    }
}

impl Dtype {
    /// Rounds `v` to this precision with `rounding` and back to f64 (exact for f64). Toward
    /// zero: the nearest value, stepped one unit in the last place towards zero where it lies
    /// beyond `v` in magnitude — so ±∞ from an overflowing finite `v` becomes the largest finite
    /// value; NaN and ±∞ inputs are returned as the nearest rounding gives them.
    pub fn round_with(self, v: f64, rounding: Rounding) -> f64 {
        let r = self.round(v);
        if rounding == Rounding::NearestEven || !v.is_finite() || !(r.abs() > v.abs()) {
            return r;
        }
        match self {
            Dtype::F16 => {
                let b = half::f16::from_f64(v).to_bits();
                half::f16::from_bits(b - 1).to_f64()
            }
            Dtype::F32 => f32::from_bits((v as f32).to_bits() - 1) as f64,
            Dtype::F64 => v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_is_round_to_nearest_even() {
        // 1 + 2^-11 is halfway between two f16 values: ties to even gives 1
        assert_eq!(Dtype::F16.round(1.0 + 2f64.powi(-11)), 1.0);
        assert_eq!(
            Dtype::F16.round(1.0 + 3.0 * 2f64.powi(-11)),
            1.0 + 2f64.powi(-9)
        );
        assert_eq!(Dtype::F32.round(0.1), 0.1f32 as f64);
        assert_eq!(Dtype::F64.round(0.1), 0.1);
        let mut v = [0.1, 1.0 + 2f64.powi(-11)];
        Dtype::F16.round_all(&mut v);
        assert_eq!(v, [Dtype::F16.round(0.1), 1.0]);
        assert_eq!(Dtype::parse("f16").unwrap(), Dtype::F16);
        assert!(Dtype::parse("f8").is_err());
    }

    /// Toward zero against the f16 grid enumerated independently: the values of the format
    /// built from sign, exponent and mantissa fields, the largest not above |v|.
    #[test]
    fn toward_zero_is_truncation_on_the_f16_grid() {
        let mut grid: Vec<f64> = Vec::new();
        for e in 0..31i32 {
            for m in 0..1024i32 {
                let v = if e == 0 {
                    m as f64 * 2f64.powi(-24)
                } else {
                    (1.0 + m as f64 / 1024.0) * 2f64.powi(e - 15)
                };
                grid.push(v);
            }
        }
        let trunc = |v: f64| -> f64 {
            let a = v.abs();
            let i = grid.partition_point(|&g| g <= a);
            grid[i - 1].copysign(v)
        };
        let mut g = crate::num::rng::Lcg(7);
        for k in 0..20_000 {
            let v = match k % 4 {
                0 => g.range(-2.0, 2.0),
                1 => g.range(0.0, 70000.0),
                2 => g.range(-1e-6, 1e-6),
                _ => grid[(g.range(0.0, 1.0) * (grid.len() - 1) as f64) as usize],
            };
            let want = trunc(v);
            let got = Dtype::F16.round_with(v, Rounding::TowardZero);
            assert_eq!(got.to_bits(), want.to_bits(), "v = {v:e}");
        }
        // 1 + 3·2⁻¹² (the probe's value): nearest 1 + 2⁻¹⁰, toward zero 1
        let v = 1.0 + 3.0 * 2f64.powi(-12);
        assert_eq!(
            Dtype::F16.round_with(v, Rounding::NearestEven),
            1.0 + 2f64.powi(-10)
        );
        assert_eq!(Dtype::F16.round_with(v, Rounding::TowardZero), 1.0);
        assert_eq!(Dtype::F16.round_with(-v, Rounding::TowardZero), -1.0);
        // f32: 1 + 2⁻²³·0.75 truncates to 1, rounds to 1 + 2⁻²³
        let w = 1.0 + 0.75 * 2f64.powi(-23);
        assert_eq!(Dtype::F32.round_with(w, Rounding::TowardZero), 1.0);
        assert_eq!(
            Dtype::F32.round_with(w, Rounding::NearestEven),
            1.0 + 2f64.powi(-23)
        );
        assert_eq!(Dtype::F64.round_with(0.1, Rounding::TowardZero), 0.1);
        assert_eq!(Store::nearest(Dtype::F16).round(v), Dtype::F16.round(v));
    }
}
