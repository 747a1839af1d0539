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
}
