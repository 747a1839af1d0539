//! Scale-invariant normalisation of 3-vectors.

use glam::DVec3;

/// `v/|v|` for any finite non-zero `v`, whatever its magnitude: when the largest component lies
/// outside `[2^−500, 2^501)`, `v` is first scaled by an exact power of two bringing it to
/// `[1, 2)`, so neither the squares overflow nor do they lose digits to underflow. Inside that
/// range the result is bit for bit `v / v.length()` (the scaling would not change a bit).
/// Each component is within 2 ulp of the exact quotient (plus `2^−1074·2^s` for components
/// far smaller than the largest, which a scaling by `2^−s` pushes below the normal range).
/// Exact zeros stay exact zeros, with their sign. Returns `None` for a zero or non-finite `v`.
pub fn normalize(v: DVec3) -> Option<DVec3> {
    if !v.is_finite() || v == DVec3::ZERO {
        return None;
    }
    let big = v.abs().max_element();
    let shift = libm::ilogb(big);
    let w = if !(-500..=500).contains(&shift) {
        DVec3::new(
            libm::ldexp(v.x, -shift),
            libm::ldexp(v.y, -shift),
            libm::ldexp(v.z, -shift),
        )
    } else {
        v
    };
    let mut d = w / w.length();
    for a in 0..3 {
        if v[a] == 0.0 {
            d[a] = v[a];
        }
    }
    Some(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: the exact unit vectors (3, −4, 12)/13 and (1, 2, 2)/3 (rationals), scaled by
    /// powers of two from the smallest subnormal to near overflow.
    #[test]
    fn any_magnitude_normalises_to_the_exact_unit_vector() {
        for (v, den) in [([3.0, -4.0, 12.0], 13.0), ([1.0, 2.0, 2.0], 3.0)] {
            for k in [
                -1074, -1060, -1023, -600, -501, -500, 0, 500, 501, 1000, 1019,
            ] {
                let x = DVec3::new(
                    libm::ldexp(v[0], k),
                    libm::ldexp(v[1], k),
                    libm::ldexp(v[2], k),
                );
                let d = normalize(x).unwrap();
                for i in 0..3 {
                    let want: f64 = v[i] / den;
                    assert!(
                        (d[i] - want).abs() <= 2.0 * f64::EPSILON * want.abs(),
                        "k={k} {d} {want}"
                    );
                }
            }
        }
        assert_eq!(normalize(DVec3::ZERO), None);
        assert_eq!(normalize(DVec3::new(1.0, f64::INFINITY, 0.0)), None);
        let z = normalize(DVec3::new(0.0, -0.0, -3.0)).unwrap();
        assert_eq!(
            z.to_array().map(f64::to_bits),
            [0.0, -0.0, -1.0].map(f64::to_bits)
        );
    }
}
