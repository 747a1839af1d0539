//! Compensated summation.
//!
//! [`Neumaier`] keeps a running sum and its rounding error (Neumaier's variant of Kahan's
//! algorithm): the result of adding `x_1..x_n` in order is within `2ε·|Σx| + O(nε²)·Σ|x|` of the
//! exact sum, whatever the cancellation. Sequential by design: results depend only on the order
//! of the terms, never on threads.

/// Neumaier-compensated running sum, sequential.
#[derive(Clone, Copy, Debug, Default)]
pub struct Neumaier {
    s: f64,
    c: f64,
}

impl Neumaier {
    /// Adds one term.
    pub fn add(&mut self, x: f64) {
        let t = self.s + x;
        if self.s.abs() >= x.abs() {
            self.c += (self.s - t) + x;
        } else {
            self.c += (x - t) + self.s;
        }
        self.s = t;
    }

    /// The compensated sum so far.
    pub fn get(&self) -> f64 {
        self.s + self.c
    }
}

/// The Neumaier-compensated sum of `values`, in iteration order.
pub fn compensated_sum(values: impl IntoIterator<Item = f64>) -> f64 {
    let mut s = Neumaier::default();
    values.into_iter().for_each(|v| s.add(v));
    s.get()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: exact rational arithmetic by hand. 1e16 + 1 − 1e16 loses the 1 in plain f64
    /// summation; the compensated sum keeps it. The terms 1, 1e100, 1, −1e100 sum to 2 exactly.
    #[test]
    fn neumaier_recovers_terms_lost_to_cancellation() {
        assert_eq!(compensated_sum([1e16, 1.0, -1e16]), 1.0);
        assert_eq!([1e16, 1.0, -1e16].iter().sum::<f64>(), 0.0);
        assert_eq!(compensated_sum([1.0, 1e100, 1.0, -1e100]), 2.0);
        assert_eq!(compensated_sum(std::iter::empty()), 0.0);
    }

    /// Reference: exact rational arithmetic (Python `fractions`): 10⁶·fl(0.1) =
    /// 100000.0000000000055511…, whose nearest f64 is 100000 exactly; plain summation drifts
    /// by 1.3e-6.
    #[test]
    fn neumaier_error_is_within_two_ulps_on_a_long_sum() {
        let s = compensated_sum(std::iter::repeat(0.1).take(1_000_000));
        let exact = 100000.0;
        assert!((s - exact).abs() <= 2.0 * f64::EPSILON * exact, "{s}");
        let plain: f64 = std::iter::repeat(0.1).take(1_000_000).sum();
        assert!((plain - exact).abs() > 1e-7);
    }
}
