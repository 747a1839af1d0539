//! The bit mixer of the emulation's jitter: a bijective 64-bit hash, so an emulated ulp offset
//! is a pure function of the argument's bits.

/// The SplitMix64 finaliser of `z + γ` (γ = 0x9e37_79b9_7f4a_7c15, the golden-ratio Weyl
/// increment): a bijective 64-bit mix, the output of SplitMix64 ([`crate::num::rng::SplitMix64`])
/// for the state `z + γ`.
#[inline]
pub fn splitmix64_mix(z: u64) -> u64 {
    let mut z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
