//! Difference metrics between an output `a` and a reference `b` (the `brume diff` report).
//!
//! Definitions (a contract; the JSON keys are the field names of [`Metrics`]):
//! - an element pair is *comparable* when both values are finite. A pair where exactly one value
//!   is non-finite, or both are but of different kinds (NaN, +∞, −∞), is a *NaN/Inf mismatch*,
//!   counted in `nan_mismatch_count` and excluded from every other metric. Equal non-finite pairs
//!   (NaN with NaN, +∞ with +∞) match and are excluded too.
//! - `max_abs` = max |a − b| and `max_abs_index` its C-order multi-index (first occurrence);
//!   `rms` = sqrt(mean (a − b)²); `rel_l2` = ‖a − b‖₂ / ‖b‖₂; `max_ulps_f32` = the largest
//!   distance in units in the last place after rounding both values to f32 (0 for equal values,
//!   counting across zero, so +0 and −0 are 0 apart); `psnr` = 20·log10(peak / rms) dB with
//!   `peak` the reference's maximum |b| unless given.
//! - an element is *over tolerance* when |a − b| > abs + rel·|b| + budget (budget = 0 without a
//!   budget map) and, when an ULP tolerance N is given, its f32 ULP distance also exceeds N. A
//!   NaN/Inf mismatch is always over tolerance. `within_tolerance` is true when no element is.
//!
//! Sums are accumulated in a fixed sequential order in f64 (compensated), so reports are
//! bit-identical across runs and thread counts.

use crate::num::sum::Neumaier;
use serde::Serialize;

/// Tolerances for [`compare`].
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Tolerance {
    pub abs: f64,
    pub rel: f64,
    pub ulps: Option<u64>,
    /// Peak for PSNR; `None`: the reference's max |b|.
    pub peak: Option<f64>,
}

impl Tolerance {
    /// Checks `abs` and `rel`: each a finite number ≥ 0 (a NaN tolerance would pass every
    /// comparison, an infinite one anything).
    ///
    /// # Errors
    /// [`crate::Error::Parameter`] naming `abs` or `rel` and its value.
    pub fn validate(&self) -> crate::Result<()> {
        for (name, v) in [("abs", self.abs), ("rel", self.rel)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(crate::Error::param(name, "a finite number ≥ 0", v));
            }
        }
        Ok(())
    }
}

/// The metrics of one comparison (one channel, or all elements).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    pub count: usize,
    pub max_abs: Option<f64>,
    pub max_abs_index: Vec<usize>,
    pub rms: Option<f64>,
    pub rel_l2: Option<f64>,
    pub max_ulps_f32: u64,
    pub psnr: Option<f64>,
    pub peak: Option<f64>,
    pub over_tolerance_count: usize,
    pub over_tolerance_fraction: f64,
    pub nan_mismatch_count: usize,
    pub within_tolerance: bool,
}

/// Maps an f32 to an integer whose order matches the float order, with +0 and −0 equal.
fn ordered(v: f32) -> i64 {
    let b = v.to_bits() as i32;
    if b < 0 {
        -((b & 0x7fff_ffff) as i64)
    } else {
        b as i64
    }
}

/// Distance in f32 units in the last place between `a` and `b`, after rounding both to f32.
pub fn ulps_f32(a: f64, b: f64) -> u64 {
    (ordered(a as f32) - ordered(b as f32)).unsigned_abs()
}

fn kind(v: f64) -> u8 {
    if v.is_nan() {
        0
    } else if v == f64::INFINITY {
        1
    } else {
        2
    }
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Relative RMS error `RMS(a − b) / RMS(b)` of `a` against the reference `b` over the elements
/// where `a` or `b` is non-zero (for optical depths: the rays that meet the medium); the absolute
/// RMS sum `sqrt(Σ(a − b)²)` when every such `b` is zero, and 0 when no element is non-zero.
/// This is the error measure of `brume demo` and `brume sweep`.
///
/// Sums are plain sequential f64 sums in index order (bit-identical across runs and thread
/// counts); relative rounding error of the result ≤ ~n·ε for n elements, far below any error it
/// measures. Non-finite elements propagate (callers filter them).
pub fn rel_rms(a: &[f64], b: &[f64]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (&x, &y) in a.iter().zip(b) {
        if x != 0.0 || y != 0.0 {
            num += (x - y) * (x - y);
            den += y * y;
        }
    }
    if den > 0.0 {
        (num / den).sqrt()
    } else {
        num.sqrt()
    }
}

/// Compares `a` against the reference `b`, both C-order over `shape`. `budget`, when given,
/// holds a per-element extra absolute tolerance (same length). Callers check the lengths.
pub fn compare(
    a: &[f64],
    b: &[f64],
    shape: &[usize],
    tol: &Tolerance,
    budget: Option<&[f64]>,
) -> Metrics {
    assert_eq!(a.len(), b.len(), "compare: callers check the shapes");
    let mut max_abs = -1.0f64;
    let mut max_at = 0usize;
    let (mut sq, mut ref_sq) = (Neumaier::default(), Neumaier::default());
    let mut peak = 0.0f64;
    let mut max_ulps = 0u64;
    let (mut over, mut nan_mm, mut n) = (0usize, 0usize, 0usize);
    for i in 0..a.len() {
        let (x, y) = (a[i], b[i]);
        if !(x.is_finite() && y.is_finite()) {
            let matched =
                !x.is_finite() && !y.is_finite() && kind(x) == kind(y) && (x.is_nan() || x == y);
            if !matched {
                nan_mm += 1;
                over += 1;
            }
            continue;
        }
        n += 1;
        let d = (x - y).abs();
        if d > max_abs {
            max_abs = d;
            max_at = i;
        }
        sq.add(d * d);
        ref_sq.add(y * y);
        peak = peak.max(y.abs());
        let u = ulps_f32(x, y);
        max_ulps = max_ulps.max(u);
        let limit = tol.abs + tol.rel * y.abs() + budget.map_or(0.0, |b| b[i]);
        let over_abs = d > limit;
        let over_ulps = tol.ulps.is_none_or(|nu| u > nu);
        if over_abs && over_ulps {
            over += 1;
        }
    }
    let rms = if n > 0 {
        (sq.get() / n as f64).sqrt()
    } else {
        0.0
    };
    let peak = tol.peak.unwrap_or(peak);
    let total = a.len();
    Metrics {
        count: total,
        max_abs: if n > 0 { finite(max_abs) } else { None },
        max_abs_index: if n > 0 {
            crate::io::unravel(max_at, shape)
        } else {
            vec![]
        },
        rms: finite(rms),
        rel_l2: finite((sq.get() / ref_sq.get()).sqrt()).or(if sq.get() == 0.0 {
            Some(0.0)
        } else {
            None
        }),
        max_ulps_f32: max_ulps,
        psnr: finite(20.0 * libm::log10(peak / rms)),
        peak: finite(peak),
        over_tolerance_count: over,
        over_tolerance_fraction: if total > 0 {
            over as f64 / total as f64
        } else {
            0.0
        },
        nan_mismatch_count: nan_mm,
        within_tolerance: over == 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ulps_count_across_zero_and_match_bit_steps() {
        assert_eq!(ulps_f32(1.0, 1.0), 0);
        assert_eq!(ulps_f32(0.0, -0.0), 0);
        let one = 1.0f32;
        let next = f32::from_bits(one.to_bits() + 3);
        assert_eq!(ulps_f32(next as f64, 1.0), 3);
        let tiny = f32::from_bits(1) as f64; // smallest subnormal
        assert_eq!(ulps_f32(tiny, -tiny), 2);
    }

    /// Reference: metrics computed by hand for a 2×2 example.
    #[test]
    fn metrics_of_a_hand_example() {
        let b = [1.0, 2.0, 3.0, 4.0];
        let a = [1.0, 2.5, 3.0, 3.0];
        let tol = Tolerance {
            abs: 0.6,
            ..Default::default()
        };
        let m = compare(&a, &b, &[2, 2], &tol, None);
        assert_eq!(m.max_abs, Some(1.0));
        assert_eq!(m.max_abs_index, vec![1, 1]);
        let rms = ((0.25 + 1.0) / 4.0f64).sqrt();
        assert!((m.rms.unwrap() - rms).abs() < 1e-16);
        assert!((m.rel_l2.unwrap() - (1.25f64 / 30.0).sqrt()).abs() < 1e-16);
        assert!((m.psnr.unwrap() - 20.0 * (4.0 / rms).log10()).abs() < 1e-12);
        assert_eq!(m.over_tolerance_count, 1);
        assert!(!m.within_tolerance);
        // the ULP gate: 2.5 vs 2 is 2^21 ulps apart, 3 vs 4 is 2^22
        let tol = Tolerance {
            abs: 0.0,
            ulps: Some(1 << 21),
            ..Default::default()
        };
        assert_eq!(compare(&a, &b, &[4], &tol, None).over_tolerance_count, 1);
        // a budget map lifts the tolerance element-wise
        let budget = [0.0, 0.0, 0.0, 1.0];
        let tol = Tolerance {
            abs: 0.5,
            ..Default::default()
        };
        assert!(compare(&a, &b, &[4], &tol, Some(&budget)).within_tolerance);
    }

    #[test]
    fn non_finite_pairs_are_counted_apart() {
        let b = [f64::NAN, f64::INFINITY, 1.0, f64::NEG_INFINITY, 2.0];
        let a = [f64::NAN, f64::INFINITY, f64::NAN, f64::INFINITY, 2.0];
        let m = compare(&a, &b, &[5], &Tolerance::default(), None);
        assert_eq!(m.nan_mismatch_count, 2);
        assert_eq!(m.over_tolerance_count, 2);
        assert_eq!(m.max_abs, Some(0.0));
        assert_eq!(m.rel_l2, Some(0.0));
        assert_eq!(m.psnr, None); // rms = 0: infinite PSNR is written as null
    }

    #[test]
    fn rel_rms_closed_forms_and_edges() {
        // a = 1.1·b on the non-zero elements: the error is exactly 10 % up to rounding; the
        // zero pairs (rays missing the medium) are ignored
        let b = [0.0, 1.0, 2.0, 0.0, 3.0];
        let a = [0.0, 1.1, 2.2, 0.0, 3.3];
        assert!((rel_rms(&a, &b) - 0.1).abs() < 1e-15);
        // an element non-zero in a only still counts: sqrt(1 / (1 + 4))
        let a2 = [1.0, 1.0, 2.0, 0.0, 3.0];
        assert!((rel_rms(&a2, &[0.0, 1.0, 2.0, 0.0, 3.0]) - (1.0f64 / 14.0).sqrt()).abs() < 1e-15);
        // a zero reference: the absolute RMS sum; all zero: 0
        assert_eq!(rel_rms(&[3.0, 4.0], &[0.0, 0.0]), 5.0);
        assert_eq!(rel_rms(&[0.0, 0.0], &[0.0, 0.0]), 0.0);
        assert_eq!(rel_rms(&[], &[]), 0.0);
    }
}
