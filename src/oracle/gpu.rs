//! Emulated GPU arithmetic, for error budgets: what a faithful shader port computes differently
//! from the f64 oracle.
//!
//! Models (each a documented choice; see `notes/errata.md`, section "Oracle workflow"):
//! - **f32 arithmetic**, with or without fused multiply-add ([`GpuArith::mad`]); a fused
//!   multiply-add rounds once (`libm::fmaf`, correctly rounded on every platform).
//! - **approximate transcendentals** at the accuracy GPU vendors document: CUDA's `__expf(x)`
//!   has a maximum error of `2 + floor(|1.173·x|)` ulp, `rcp.approx.f32` (and `__fdividef`) 1 ulp
//!   (CUDA C++ Programming Guide, "Intrinsic Functions"; PTX ISA `rcp.approx`). The emulation
//!   takes the correctly rounded f32 result and moves it by a deterministic pseudo-random number
//!   of ulps within that bound (a hash of the argument's bits), so a budget covers errors of
//!   either sign without depending on one vendor's bit pattern.
//! - **16-bit float storage**: round to nearest, ties to even (`half`), as the thesis stores its
//!   volumes.
//! - **hardware filtering**: texel-centre convention (sample `i` sits at `(i + ½)/n`), clamp to
//!   edge, and linear weights quantised to 8 fractional bits (CUDA Programming Guide, "Linear
//!   Filtering": α is stored in 9-bit fixed point with 8 bits of fraction), rounded to nearest.

/// Which GPU arithmetic to emulate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct GpuArith {
    /// Fused multiply-add for `a·b + c`.
    pub fma: bool,
    /// Approximate `exp` and reciprocal at the documented vendor bound.
    pub approx: bool,
}

/// A 64-bit mix of the argument's bits (SplitMix64 finaliser): deterministic pseudo-randomness.
fn mix(bits: u64) -> u64 {
    let mut z = bits.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Moves `v` by `k` f32 ulps (toward +∞ for k > 0), saturating at ±∞ and never crossing zero.
fn step_ulps(v: f32, k: i64) -> f32 {
    if !v.is_finite() || v == 0.0 || k == 0 {
        return v;
    }
    let b = v.to_bits() as i64;
    let nb = if v > 0.0 {
        (b + k).max(1)
    } else {
        (b - k).max(0x8000_0001)
    };
    f32::from_bits(nb as u32)
}

/// Maximum ulp error the vendor documents for `__expf(x)`.
pub fn expf_ulp_bound(x: f32) -> u64 {
    2 + (1.173 * x.abs()).floor() as u64
}

impl GpuArith {
    /// `a·b + c` in f32: one rounding with FMA, two without.
    #[inline]
    pub fn mad(self, a: f32, b: f32, c: f32) -> f32 {
        if self.fma {
            libm::fmaf(a, b, c)
        } else {
            a * b + c
        }
    }

    /// `e^x` in f32: the f64 result rounded to f32 (correctly rounded but for double-rounding
    /// ties) or, with `approx`, within the documented `__expf`
    /// bound of it.
    pub fn exp(self, x: f32) -> f32 {
        let r = libm::exp(x as f64) as f32;
        if !self.approx {
            return r;
        }
        let bound = expf_ulp_bound(x) as i64;
        let k = (mix(x.to_bits() as u64) % (2 * bound as u64 + 1)) as i64 - bound;
        step_ulps(r, k)
    }

    /// `1/x` in f32: correctly rounded or, with `approx`, within 1 ulp.
    pub fn rcp(self, x: f32) -> f32 {
        let r = 1.0 / x;
        if !self.approx {
            return r;
        }
        let k = (mix(x.to_bits() as u64 ^ 0x5555) % 3) as i64 - 1;
        step_ulps(r, k)
    }
}

/// Rounds to IEEE binary16 (nearest, ties to even) and back.
#[inline]
pub fn store_f16(v: f64) -> f64 {
    half::f16::from_f64(v).to_f64()
}

/// A linear filter weight as hardware holds it: 8 fractional bits, rounded to nearest.
#[inline]
pub fn hw_weight(alpha: f64) -> f64 {
    (alpha * 256.0).round() / 256.0
}

/// How a 3D texture is sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Filter {
    /// The texel containing the point.
    Nearest,
    /// Trilinear between texel centres, exact weights.
    Linear,
    /// Trilinear with weights quantised as hardware does ([`hw_weight`]).
    LinearHw,
}

/// Samples a C-order `[nx, ny, nz]` texture at normalised coordinates `u ∈ [0, 1]³` with the
/// texel-centre convention and clamp-to-edge addressing, as a GPU sampler does.
pub fn sample3(data: &[f64], dims: [usize; 3], u: [f64; 3], filter: Filter) -> f64 {
    let at = |i: [usize; 3]| data[(i[0] * dims[1] + i[1]) * dims[2] + i[2]];
    match filter {
        Filter::Nearest => {
            let mut i = [0usize; 3];
            for a in 0..3 {
                let x = (u[a] * dims[a] as f64).floor();
                i[a] = x.clamp(0.0, (dims[a] - 1) as f64) as usize;
            }
            at(i)
        }
        Filter::Linear | Filter::LinearHw => {
            let mut i0 = [0usize; 3];
            let mut i1 = [0usize; 3];
            let mut w = [0.0; 3];
            for a in 0..3 {
                let x = u[a] * dims[a] as f64 - 0.5;
                let f = x.floor();
                let alpha = x - f;
                let max = (dims[a] - 1) as f64;
                i0[a] = f.clamp(0.0, max) as usize;
                i1[a] = (f + 1.0).clamp(0.0, max) as usize;
                w[a] = if filter == Filter::LinearHw {
                    hw_weight(alpha)
                } else {
                    alpha
                };
            }
            let mut acc = 0.0;
            for corner in 0..8 {
                let mut idx = [0usize; 3];
                let mut wt = 1.0;
                for a in 0..3 {
                    if corner >> a & 1 == 1 {
                        idx[a] = i1[a];
                        wt *= w[a];
                    } else {
                        idx[a] = i0[a];
                        wt *= 1.0 - w[a];
                    }
                }
                acc += wt * at(idx);
            }
            acc
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approx_exp_stays_within_the_documented_bound_and_varies() {
        let arith = GpuArith {
            fma: false,
            approx: true,
        };
        let mut moved = 0;
        for i in 0..2000 {
            let x = -20.0 + i as f32 * 0.02;
            let exact = libm::exp(x as f64) as f32;
            let u = crate::oracle::ulps_f32(arith.exp(x) as f64, exact as f64);
            assert!(u <= expf_ulp_bound(x), "x={x} u={u}");
            moved += (u > 0) as usize;
        }
        assert!(
            moved > 1000,
            "the emulation perturbs most results ({moved})"
        );
        let r = GpuArith {
            fma: true,
            approx: true,
        };
        for x in [0.1f32, 3.0, 1e-20, 7e30] {
            assert!(crate::oracle::ulps_f32(r.rcp(x) as f64, (1.0 / x) as f64) <= 1);
        }
    }

    #[test]
    fn fma_rounds_once() {
        // a·b = 1 − 2^-46 exactly; rounded to f32 it is 1, so without FMA the sum is 0
        let a = 1.0 + f32::EPSILON / 2.0f32.powi(0);
        let b = 1.0 - f32::EPSILON;
        let c = -1.0f32;
        let exact = (a as f64) * (b as f64) + c as f64;
        assert_eq!(
            GpuArith {
                fma: true,
                approx: false
            }
            .mad(a, b, c) as f64,
            exact as f32 as f64
        );
        assert_ne!(
            GpuArith {
                fma: false,
                approx: false
            }
            .mad(a, b, c) as f64,
            exact as f32 as f64
        );
    }

    /// Reference: a trilinear function is reproduced exactly by linear filtering between texel
    /// centres (away from the clamped border), and within 1/512 of the slope by 8-bit weights.
    #[test]
    fn trilinear_sampling_reproduces_linear_functions() {
        let dims = [4, 5, 6];
        let f = |x: f64, y: f64, z: f64| 1.0 + 2.0 * x + 3.0 * y - 0.5 * z;
        let mut data = vec![0.0; 120];
        for i in 0..4 {
            for j in 0..5 {
                for k in 0..6 {
                    data[(i * 5 + j) * 6 + k] = f(
                        (i as f64 + 0.5) / 4.0,
                        (j as f64 + 0.5) / 5.0,
                        (k as f64 + 0.5) / 6.0,
                    );
                }
            }
        }
        for &u in &[[0.3, 0.5, 0.6], [0.2, 0.8, 0.15], [0.5, 0.5, 0.5]] {
            let exact = f(u[0], u[1], u[2]);
            assert!((sample3(&data, dims, u, Filter::Linear) - exact).abs() < 1e-14);
            let hw = sample3(&data, dims, u, Filter::LinearHw);
            // weight error ≤ 1/512 per axis times the texel-to-texel step
            let bound = (2.0 / 4.0 + 3.0 / 5.0 + 0.5 / 6.0) / 512.0 + 1e-14;
            assert!((hw - exact).abs() <= bound, "{hw} vs {exact}");
        }
        assert_eq!(
            sample3(&data, dims, [0.0, 0.0, 0.0], Filter::Nearest),
            data[0]
        );
        assert_eq!(
            sample3(&data, dims, [1.0, 1.0, 1.0], Filter::Nearest),
            data[119]
        );
        assert_eq!(store_f16(1.0 + 1.0 / 4096.0), 1.0); // below half an f16 ulp: ties/rounds down
    }
}
