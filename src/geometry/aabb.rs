//! Axis-aligned boxes and the slab clip of a ray against one.

use glam::DVec3;

/// The axis-aligned box `[min, max)` (half-open on every axis, like a grid's cells).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: DVec3,
    pub max: DVec3,
}

impl Aabb {
    /// The box `[min, max)`.
    pub fn new(min: DVec3, max: DVec3) -> Self {
        Aabb { min, max }
    }

    /// The parameter interval of the ray `origin + t·dir` inside the box intersected with
    /// `[t0, t1]`, or `None` when empty or of zero length (slab method; an axis the ray is
    /// parallel to keeps the ray iff `min ≤ origin < max` there). A non-finite origin or
    /// direction, a zero direction or a NaN bound gives `None`. The interval ends are the slab
    /// parameters `(plane − origin)/dir` as computed in f64 (no widening).
    pub fn clip(&self, origin: DVec3, dir: DVec3, t0: f64, t1: f64) -> Option<(f64, f64)> {
        if !origin.is_finite()
            || !dir.is_finite()
            || dir == DVec3::ZERO
            || t0.is_nan()
            || t1.is_nan()
        {
            return None;
        }
        let (mut lo, mut hi) = (t0, t1);
        for a in 0..3 {
            if dir[a] == 0.0 {
                if !(origin[a] >= self.min[a] && origin[a] < self.max[a]) {
                    return None;
                }
            } else {
                let ta = (self.min[a] - origin[a]) / dir[a];
                let tb = (self.max[a] - origin[a]) / dir[a];
                let (a0, a1) = if ta <= tb { (ta, tb) } else { (tb, ta) };
                lo = lo.max(a0);
                hi = hi.min(a1);
            }
        }
        if lo < hi && lo.is_finite() && hi.is_finite() {
            Some((lo, hi))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: brute-force membership of points along the ray, sampled densely.
    #[test]
    fn clip_matches_dense_point_membership() {
        let b = Aabb::new(DVec3::new(-1.0, 0.0, 0.5), DVec3::new(2.0, 1.0, 3.0));
        let inside = |p: DVec3| p.cmpge(b.min).all() && p.cmplt(b.max).all();
        let mut g = crate::num::rng::Lcg(7);
        for _ in 0..300 {
            let o = DVec3::new(g.range(-3.0, 4.0), g.range(-2.0, 3.0), g.range(-1.0, 5.0));
            let d = DVec3::new(g.range(-1.0, 1.0), g.range(-1.0, 1.0), g.range(-1.0, 1.0));
            let clip = b.clip(o, d, 0.0, 10.0);
            for k in 0..=2000 {
                let t = k as f64 * 0.005;
                let want = inside(o + t * d);
                let got = clip.is_some_and(|(lo, hi)| t > lo + 1e-9 && t < hi - 1e-9);
                if got {
                    assert!(want, "o {o} d {d} t {t} clip {clip:?}");
                }
                if want {
                    assert!(
                        clip.is_some_and(|(lo, hi)| t >= lo - 1e-9 && t <= hi + 1e-9),
                        "o {o} d {d} t {t} clip {clip:?}"
                    );
                }
            }
        }
        // parallel to an axis: kept iff inside that slab
        assert_eq!(
            b.clip(DVec3::new(0.0, 0.5, 0.0), DVec3::Z, 0.0, 9.0),
            Some((0.5, 3.0))
        );
        assert_eq!(b.clip(DVec3::new(0.0, 1.0, 0.0), DVec3::Z, 0.0, 9.0), None);
        assert_eq!(b.clip(DVec3::ZERO, DVec3::ZERO, 0.0, 1.0), None);
    }
}
