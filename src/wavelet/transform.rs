//! The parameters of a decomposition (thesis 4.4–4.5): the basis, the number of levels, the
//! boundary mode ([`Extension`], with the zero mode's [`Margin`]) and the periodic mode's
//! [`Filtering`]; which map sizes they accept and the translation span of every layer.

use super::grid2::{Filtering, PassMode};
use super::line::Span;
use crate::bspline::{AxisFunction, BSpline};
use crate::error::{Error, Result};

/// Boundary handling ([module docs](crate::wavelet)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Extension {
    Periodic,
    Zero,
}

impl Extension {
    /// `periodic` (or `periodization`, PyWavelets' name for the same non-redundant periodic
    /// mode) or `zero`.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming `boundary` for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "periodic" | "periodization" => Ok(Extension::Periodic),
            "zero" => Ok(Extension::Zero),
            _ => Err(Error::param(
                "boundary",
                "periodic (PyWavelets' periodization) or zero",
                s,
            )),
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            Extension::Periodic => "periodic",
            Extension::Zero => "zero",
        }
    }
}

/// Zero-extended mode: extra translations per side of every layer beyond the thesis' growth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Margin(pub usize);

/// Largest margin accepted.
pub const MAX_MARGIN: usize = 1 << 20;
/// Largest number of levels accepted.
pub const MAX_LEVELS: usize = 40;

/// The parameters of a decomposition.
#[derive(Clone, Debug, PartialEq)]
pub struct Transform {
    pub basis: BSpline,
    pub levels: usize,
    pub boundary: Extension,
    /// Zero mode only (ignored in periodic mode).
    pub margin: Margin,
    /// Periodic mode only.
    pub filtering: Filtering,
}

impl Transform {
    /// A transform of `basis` over `levels` levels, thesis growth, recursive periodic method.
    pub fn new(basis: BSpline, levels: usize, boundary: Extension) -> Self {
        Transform {
            basis,
            levels,
            boundary,
            margin: Margin(0),
            filtering: Filtering::Recursive,
        }
    }

    pub fn with_margin(mut self, k: usize) -> Self {
        self.margin = Margin(k);
        self
    }

    pub fn with_filtering(mut self, filtering: Filtering) -> Self {
        self.filtering = filtering;
        self
    }

    pub(super) fn mode(&self) -> PassMode {
        match self.boundary {
            Extension::Periodic => PassMode::Periodic(self.filtering),
            Extension::Zero => PassMode::Zero,
        }
    }

    /// Checks that an axis of `n` samples can be decomposed over the levels in this mode.
    ///
    /// # Errors
    /// [`Error::Parameter`] for more than [`MAX_LEVELS`] levels or a margin above [`MAX_MARGIN`];
    /// [`Error::Shape`] when `n` cannot be decomposed over the levels in this mode.
    pub fn check_size(&self, axis: usize, n: usize) -> Result<()> {
        let l = self.levels;
        if l > MAX_LEVELS {
            return Err(Error::param("levels", format!("at most {MAX_LEVELS}"), l));
        }
        if self.margin.0 > MAX_MARGIN {
            return Err(Error::param(
                "margin",
                format!("at most {MAX_MARGIN}"),
                self.margin.0,
            ));
        }
        if n == 0 {
            return Err(Error::Shape {
                what: format!("map axis {axis}"),
                got: vec![n],
                expected: "at least one sample".into(),
            });
        }
        match self.boundary {
            Extension::Periodic => {
                let unit = 1usize << l;
                if n % unit != 0 {
                    let below = n / unit * unit;
                    let above = below + unit;
                    let near = if below > 0 {
                        format!("{below} or {above}")
                    } else {
                        format!("{above}")
                    };
                    return Err(Error::Shape {
                        what: format!("map axis {axis} (periodic mode, {l} levels)"),
                        got: vec![n],
                        expected: format!(
                            "a multiple of 2^{l} = {unit} (nearest: {near}); or use at most {} levels, or boundary = zero",
                            n.trailing_zeros()
                        ),
                    });
                }
            }
            Extension::Zero => {
                let max_l = (usize::BITS - (n - 1).leading_zeros()) as usize; // ⌈log2 n⌉
                let max_l = if n == 1 { 0 } else { max_l };
                if l > max_l {
                    return Err(Error::Shape {
                        what: format!("map axis {axis} (zero mode, {l} levels)"),
                        got: vec![n],
                        expected: format!(
                            "at least 2^{} = {} samples ({n} samples allow at most {max_l} levels)",
                            l - 1,
                            1u64 << (l - 1)
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// The spans of the approximation (`AxisFunction::Phi`) or detail (`AxisFunction::Psi`)
    /// layers at level `j` along an axis of `n` samples (`j = levels` returns the input's
    /// `[0, n)`).
    pub fn span(&self, n: usize, j: usize, f: AxisFunction) -> Span {
        let l = self.levels;
        if j >= l {
            return Span::new(0, n);
        }
        match self.boundary {
            Extension::Periodic => Span::new(0, n >> (l - j)),
            Extension::Zero => {
                let m = self.basis.order() as i64;
                let k = self.margin.0 as i64;
                let nj = n.div_ceil(1usize << (l - j)) as i64;
                let len = (nj + m - 1 + 2 * k) as usize;
                // the same span for φ and ψ layers: of the placements tried, the one with the
                // smallest r for linear and quadratic (notes/errata.md)
                let _ = f;
                Span::new(-(m - 1) - k, len)
            }
        }
    }
}
