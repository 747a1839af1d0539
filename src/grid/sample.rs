//! Texture sampling as a GPU sampler does it: texel-centre convention (texel `i` of `n` sits at
//! normalised coordinate `(i + ½)/n`), clamp-to-edge addressing, nearest or trilinear
//! filtering, with linear weights exact or quantised like hardware (CUDA Programming Guide,
//! "Linear Filtering": the weight is held in 9-bit fixed point with 8 fractional bits; rounded
//! to nearest here, the hardware's rounding being undocumented).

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

/// A linear filter weight as hardware holds it: 8 fractional bits, rounded to nearest.
#[inline]
pub fn hw_weight(alpha: f64) -> f64 {
    (alpha * 256.0).round() / 256.0
}

/// Samples a C-order `[nx, ny, nz]` texture at normalised coordinates `u ∈ [0, 1]³`.
/// Exact for `Linear` on functions trilinear between texel centres (to rounding, a few ε times
/// the texel magnitudes); `LinearHw` adds at most `Σ_axes |Δ_axis| / 512`, `Δ` the difference
/// between neighbouring texels.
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

    /// Reference: a trilinear function is reproduced exactly by linear filtering between texel
    /// centres, and within the documented bound by 8-bit weights.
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
        // clamp to edge: outside the box reads the border texel's value
        assert!((sample3(&data, dims, [-1.0, 0.0, 0.0], Filter::Linear) - data[0]).abs() < 1e-15);
    }
}
