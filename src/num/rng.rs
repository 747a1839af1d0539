//! The deterministic pseudo-random generators of brume's tests, benches and randomised checks,
//! so every platform draws the same stream and a randomised run is reproducible from its seed:
//!
//! - [`Lcg`]: Knuth's MMIX linear congruential generator, top 53 bits of the state. Not for
//!   statistics: successive draws are correlated in their low bits (only the top bits are used)
//!   and the period is 2⁶⁴.
//! - [`SplitMix64`]: Steele, Lea and Flood's SplitMix64 (a Weyl sequence through the
//!   [`splitmix64_mix`] finaliser), the patch tables' test-segment generator; the finaliser alone
//!   is the hash of the GPU emulation's jitter ([`crate::real::Gpu32`]).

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

/// The SplitMix64 finaliser, the output of [`SplitMix64`] for a state: defined beside the
/// arithmetic models that hash with it ([`crate::real::splitmix64_mix`]), which sit below `num`.
pub use crate::real::splitmix64_mix;

/// SplitMix64: the state advances by γ per draw and the output is its finaliser
/// ([`splitmix64_mix`] of the state before the advance).
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Advances the state and returns the next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let z = splitmix64_mix(self.0);
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z
    }
    /// Uniform in [0, 1), a multiple of 2⁻⁵³ (the top 53 bits).
    #[inline]
    pub fn f(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    #[inline]
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: the first outputs of SplitMix64 seeded with 1234567 as published with the
    /// generator (Vigna's `splitmix64.c`, used to seed xoshiro), and the draws' range.
    #[test]
    fn splitmix64_matches_the_published_stream() {
        let mut g = SplitMix64(1234567);
        let expect: [u64; 5] = [
            6457827717110365317,
            3203168211198807973,
            9817491932198370423,
            4593380528125082431,
            16408922859458223821,
        ];
        for e in expect {
            assert_eq!(g.next_u64(), e);
        }
        assert_eq!(splitmix64_mix(1234567), expect[0]);
        let mut g = SplitMix64(9);
        for _ in 0..1000 {
            let y = g.range(-2.0, 3.0);
            assert!((-2.0..3.0).contains(&y));
        }
    }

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
