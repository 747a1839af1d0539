//! The one deterministic pseudo-random generator of brume's tests, benches and randomised
//! checks: Knuth's MMIX linear congruential generator, top 53 bits of the state, so every
//! platform draws the same stream and a randomised run is reproducible from its seed.
//!
//! Not for statistics: successive draws are correlated in their low bits (only the top bits are
//! used) and the period is 2⁶⁴.

use glam::DVec3;

/// The generator; the field is the state (the seed).
#[derive(Clone, Debug)]
pub struct Lcg(pub u64);

impl Lcg {
    /// Advances the state and returns it (all 64 bits; the low ones are weak).
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }
    /// Uniform in [0, 1), a multiple of 2⁻⁵³.
    pub fn f(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f()
    }
    /// Uniform in the box [lo, hi).
    pub fn v(&mut self, lo: DVec3, hi: DVec3) -> DVec3 {
        lo + DVec3::new(self.f(), self.f(), self.f()) * (hi - lo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: the recurrence evaluated by hand in u128 arithmetic (independent of
    /// `wrapping_*`), and the draws' range.
    #[test]
    fn lcg_follows_the_mmix_recurrence() {
        let mut g = Lcg(7);
        let mut s: u128 = 7;
        for _ in 0..1000 {
            s = (s * 6364136223846793005 + 1442695040888963407) % (1u128 << 64);
            assert_eq!(g.next_u64() as u128, s);
        }
        let mut g = Lcg(1);
        for _ in 0..1000 {
            let x = g.f();
            assert!((0.0..1.0).contains(&x));
            let y = g.range(-2.0, 3.0);
            assert!((-2.0..3.0).contains(&y));
        }
    }
}
