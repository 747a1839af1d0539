//! The arithmetic models as values: [`Arith`] names f64 and the four [`Gpu32`] instantiations,
//! and [`Arith::dispatch`] runs a kernel generic over [`Real`] in the one named.

use super::{Gpu32, Real};

/// An arithmetic model a kernel can run in: the f64 oracle or emulated GPU f32 with or without
/// fused multiply-add and the vendor-bound fast `exp`/`rcp`/division.
///
/// [`Arith::name`] is [`Real::name`] of the model's type (`f64`, `f32`, `f32+fma`,
/// `f32+approx`, `f32+fma+approx`), and [`str::parse`] reads it back.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Arith {
    /// The oracle's f64 (`f64`).
    F64,
    /// Emulated f32, IEEE `exp`/division, no fused multiply-add (`Gpu32<false, false>`).
    F32,
    /// Emulated f32 with fused multiply-add (`Gpu32<true, false>`).
    F32Fma,
    /// Emulated f32 with the vendor-bound fast `exp`/`rcp`/division (`Gpu32<false, true>`).
    F32Approx,
    /// Both (`Gpu32<true, true>`).
    F32FmaApprox,
}

/// A computation generic over the arithmetic, called by [`Arith::dispatch`] with the type the
/// [`Arith`] names: the one place an arithmetic value becomes a `Gpu32<FMA, APPROX>` type.
pub trait ArithFn {
    /// What the computation returns.
    type Output;
    /// Runs the computation in arithmetic `R`.
    fn call<R: Real>(self) -> Self::Output;
}

impl Arith {
    /// Every model, the oracle first.
    pub const ALL: [Arith; 5] = [
        Arith::F64,
        Arith::F32,
        Arith::F32Fma,
        Arith::F32Approx,
        Arith::F32FmaApprox,
    ];

    /// Runs `f` in this arithmetic: `f.call::<f64>()` for [`Arith::F64`], `f.call::<Gpu32<FMA,
    /// APPROX>>()` for the others.
    pub fn dispatch<F: ArithFn>(self, f: F) -> F::Output {
        match self {
            Arith::F64 => f.call::<f64>(),
            Arith::F32 => f.call::<Gpu32<false, false>>(),
            Arith::F32Fma => f.call::<Gpu32<true, false>>(),
            Arith::F32Approx => f.call::<Gpu32<false, true>>(),
            Arith::F32FmaApprox => f.call::<Gpu32<true, true>>(),
        }
    }

    /// The model's name, [`Real::name`] of its type.
    pub fn name(self) -> &'static str {
        struct Name;
        impl ArithFn for Name {
            type Output = &'static str;
            fn call<R: Real>(self) -> &'static str {
                R::name()
            }
        }
        self.dispatch(Name)
    }

    /// Whether this is the f64 oracle.
    pub fn is_f64(self) -> bool {
        self == Arith::F64
    }
}

impl std::fmt::Display for Arith {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Arith {
    type Err = crate::Error;

    /// Parses a name of [`Arith::name`].
    ///
    /// # Errors
    /// [`crate::Error::Parameter`] naming `arithmetic` for any other string.
    fn from_str(s: &str) -> crate::Result<Arith> {
        Arith::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| {
                crate::Error::param(
                    "arithmetic",
                    "f64, f32, f32+fma, f32+approx or f32+fma+approx",
                    s,
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dispatch_picks_the_named_type_and_names_round_trip() {
        // the fused product of fma_rounds_once tells FMA apart; the fast exp tells APPROX apart
        struct Probe;
        impl ArithFn for Probe {
            type Output = (f64, f64);
            fn call<R: Real>(self) -> (f64, f64) {
                let a = R::from_f64((1.0 + f32::EPSILON) as f64);
                let b = R::from_f64((1.0 - f32::EPSILON) as f64);
                (
                    a.mad(b, R::from_f64(-1.0)).to_f64(),
                    R::from_f64(-3.7).exp().to_f64(),
                )
            }
        }
        let p = |a: Arith| a.dispatch(Probe);
        assert_eq!(
            p(Arith::F64),
            (
                <f64 as Real>::mad(1.0 + f32::EPSILON as f64, 1.0 - f32::EPSILON as f64, -1.0),
                libm::exp(-3.7)
            )
        );
        assert_eq!(p(Arith::F32).0, 0.0);
        assert_ne!(p(Arith::F32Fma).0, 0.0);
        assert_eq!(p(Arith::F32).1, Gpu32::<false, false>(-3.7).exp().0 as f64);
        assert_eq!(
            p(Arith::F32Approx).1,
            Gpu32::<false, true>(-3.7).exp().0 as f64
        );
        assert_eq!(
            p(Arith::F32FmaApprox),
            (p(Arith::F32Fma).0, p(Arith::F32Approx).1)
        );
        for a in Arith::ALL {
            assert_eq!(a.name().parse::<Arith>().unwrap(), a);
            assert_eq!(a.to_string(), a.name());
        }
        assert_eq!(Arith::F32FmaApprox.name(), "f32+fma+approx");
        assert!("f16".parse::<Arith>().is_err());
    }
}
