//! The tests' deterministic pseudo-random numbers: Knuth's MMIX linear congruential generator,
//! top 53 bits of the state, so every platform draws the same stream and a randomised test is
//! reproducible from its seed.
#![allow(dead_code)]

use glam::DVec3;

/// The generator; the field is the state (the seed).
pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform in [0, 1), a multiple of 2⁻⁵³.
    pub fn f(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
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
