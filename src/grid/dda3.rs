//! The exact 3D digital differential analyser: the cells a segment or ray crosses in a regular
//! grid, each with the exact parameter interval spent inside it (Amanatides & Woo, with every
//! edge case handled inside the iterator).
//!
//! Geometry: an axis of `n` cells over `[min, max)` has cell length `h = (max − min)/n`; cell `i`
//! is the half-open `[min + i·h, min + (i+1)·h)` (the convention of [`crate::grid`]).
//!
//! The ray is `p(t) = origin + t·dir` for `t ∈ [t0, t1]` (`t1 = ∞` allowed; `dir` need not be unit
//! length, world lengths are `(t_b − t_a)·|dir|`). It is clipped to the box and every crossed cell
//! is yielded once, in order, with `(cell, t_a, t_b)`, `t_a < t_b`, consecutive intervals sharing
//! their end points exactly, the first starting at the clipped entry and the last ending at the
//! clipped exit. Hence Σ (t_b − t_a) equals the clipped length exactly up to the rounding of the
//! end points.
//!
//! Edge cases, all inside the iterator:
//! - a zero direction component (`0.0` or `−0.0`) never crosses a plane on that axis (its next
//!   crossing is at `t = ∞`); a ray lying in a cell face plane belongs to the + side cell (the
//!   half-open rule), a ray lying in the box's max face is outside the box;
//! - a ray leaving through an edge or a corner steps every tied axis at once, so cells touched
//!   in a single point are not yielded;
//! - zero-length segments (`t0 == t1`, zero `dir`) and segments missing the box yield nothing;
//!   non-finite inputs yield nothing;
//! - the loop is bounded by `nx + ny + nz` cells, the most a straight line can cross.
//!
//! Error bound: each crossing parameter is computed directly from its plane
//! (`t = (min + k·h − o)/d`, one rounding of each operation, never accumulated), so each interval
//! end is within a few ulps of the true crossing; a cell whose true interval is shorter than that
//! (a ray grazing a corner) may be given an interval of a few ulps or be skipped.

use glam::DVec3;

/// Placement of a regular grid: `dims` cells over the box `[min, max)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridGeom {
    pub dims: [usize; 3],
    pub min: DVec3,
    pub max: DVec3,
}

impl GridGeom {
    /// The placement of a [`crate::grid::Grid3`].
    pub fn of<T>(g: &crate::grid::Grid3<T>) -> Self {
        GridGeom {
            dims: g.dims,
            min: g.min,
            max: g.max,
        }
    }
    /// Cell lengths.
    pub fn cell_size(&self) -> DVec3 {
        (self.max - self.min)
            / DVec3::new(
                self.dims[0] as f64,
                self.dims[1] as f64,
                self.dims[2] as f64,
            )
    }
    /// Coordinate of plane `k` (0 ..= n) on axis `a`; plane `n` is `max` exactly.
    #[inline]
    pub fn plane(&self, a: usize, k: i64) -> f64 {
        if k as usize == self.dims[a] {
            self.max[a]
        } else {
            self.min[a] + k as f64 * ((self.max[a] - self.min[a]) / self.dims[a] as f64)
        }
    }
    /// The parameter interval of the ray inside the box `[min, max)` intersected with
    /// `[t0, t1]`, or `None` when empty or of zero length ([`crate::geometry::Aabb::clip`]).
    pub fn clip(&self, origin: DVec3, dir: DVec3, t0: f64, t1: f64) -> Option<(f64, f64)> {
        crate::geometry::Aabb::new(self.min, self.max).clip(origin, dir, t0, t1)
    }
}

/// Iterator over `(cell [ix, iy, iz], t_a, t_b)`; see the module documentation.
#[derive(Clone, Debug)]
pub struct Dda3 {
    geom: GridGeom,
    origin: DVec3,
    dir: DVec3,
    cell: [i64; 3],
    step: [i64; 3],
    t_next: [f64; 3],
    t: f64,
    t_end: f64,
    left: usize,
    done: bool,
}

impl Dda3 {
    /// Cells crossed by `origin + t·dir`, `t ∈ [t0, t1]` (`t1` may be `f64::INFINITY`).
    pub fn ray(geom: GridGeom, origin: DVec3, dir: DVec3, t0: f64, t1: f64) -> Self {
        let mut it = Dda3 {
            geom,
            origin,
            dir,
            cell: [0; 3],
            step: [0; 3],
            t_next: [f64::INFINITY; 3],
            t: 0.0,
            t_end: 0.0,
            left: 0,
            done: true,
        };
        if geom.dims.iter().any(|&n| n == 0) {
            return it;
        }
        let Some((lo, hi)) = geom.clip(origin, dir, t0, t1) else {
            return it;
        };
        it.t = lo;
        it.t_end = hi;
        it.done = false;
        it.left = geom.dims[0] + geom.dims[1] + geom.dims[2];
        let h = geom.cell_size();
        for a in 0..3 {
            let n = geom.dims[a] as i64;
            let p = origin[a] + lo * dir[a];
            let u = (p - geom.min[a]) / h[a];
            let c = if dir[a] > 0.0 || dir[a] == 0.0 {
                u.floor() as i64
            } else {
                u.ceil() as i64 - 1
            };
            // the entry point may be rounded a hair outside its cell; the crossing parameters
            // below are clamped so that intervals never run backwards
            it.cell[a] = c.clamp(0, n - 1);
            it.step[a] = if dir[a] > 0.0 {
                1
            } else if dir[a] < 0.0 {
                -1
            } else {
                0
            };
            it.t_next[a] = it.crossing(a);
        }
        it
    }

    /// Cells crossed by the segment from `p0` to `p1`, with `t ∈ [0, 1]` (world length of an
    /// interval: `(t_b − t_a)·|p1 − p0|`).
    pub fn segment(geom: GridGeom, p0: DVec3, p1: DVec3) -> Self {
        Self::ray(geom, p0, p1 - p0, 0.0, 1.0)
    }

    #[inline]
    fn crossing(&self, a: usize) -> f64 {
        match self.step[a] {
            0 => f64::INFINITY,
            s => {
                let k = if s > 0 {
                    self.cell[a] + 1
                } else {
                    self.cell[a]
                };
                let t = (self.geom.plane(a, k) - self.origin[a]) / self.dir[a];
                t.max(self.t)
            }
        }
    }
}

impl Iterator for Dda3 {
    type Item = ([usize; 3], f64, f64);

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            if self.left == 0 {
                self.done = true;
                return None;
            }
            self.left -= 1;
            let tn = self.t_next[0].min(self.t_next[1]).min(self.t_next[2]);
            let tb = tn.min(self.t_end);
            let cell = [
                self.cell[0] as usize,
                self.cell[1] as usize,
                self.cell[2] as usize,
            ];
            let ta = self.t;
            if tb >= self.t_end {
                self.done = true;
            } else {
                for a in 0..3 {
                    if self.t_next[a] == tn {
                        self.cell[a] += self.step[a];
                        if self.cell[a] < 0 || self.cell[a] >= self.geom.dims[a] as i64 {
                            self.done = true;
                        }
                    }
                }
                self.t = tb;
                if !self.done {
                    for a in 0..3 {
                        if self.t_next[a] == tn {
                            self.t_next[a] = self.crossing(a);
                        }
                    }
                }
            }
            if tb > ta {
                return Some((cell, ta, tb));
            }
        }
        None
    }
}

/// ∫ f ds along the segment `p0 → p1` through a piecewise-constant grid (`value(cell)` per
/// cell, 0 outside the box), in world length units, summed in crossing order.
///
/// Error bound: |error| ≤ (n_cells + 2)·ε·Σ|f|·len + |f|max·(few ulps of |p1 − p0|) per crossing,
/// i.e. relative ~1e-15 per crossed cell for ordinary grids.
pub fn integrate_segment(
    geom: GridGeom,
    p0: DVec3,
    p1: DVec3,
    mut value: impl FnMut([usize; 3]) -> f64,
) -> f64 {
    let len = (p1 - p0).length();
    if !(len > 0.0) {
        return 0.0;
    }
    let mut s = 0.0;
    for (c, ta, tb) in Dda3::segment(geom, p0, p1) {
        s += value(c) * ((tb - ta) * len);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(n: usize) -> GridGeom {
        GridGeom {
            dims: [n, n, n],
            min: DVec3::ZERO,
            max: DVec3::splat(n as f64),
        }
    }

    fn cells(it: Dda3) -> Vec<([usize; 3], f64, f64)> {
        it.collect()
    }

    #[test]
    fn axis_parallel_with_negative_zero_components() {
        let g = unit(4);
        let v = cells(Dda3::ray(
            g,
            DVec3::new(0.5, 1.5, 2.5),
            DVec3::new(1.0, -0.0, 0.0),
            0.0,
            f64::INFINITY,
        ));
        assert_eq!(v.len(), 4);
        for (i, (c, ta, tb)) in v.iter().enumerate() {
            assert_eq!(*c, [i, 1, 2]);
            assert_eq!(*tb - *ta, if i == 0 { 0.5 } else { 1.0 });
        }
        // backwards, starting outside
        let v = cells(Dda3::ray(
            g,
            DVec3::new(9.0, 0.5, 0.5),
            DVec3::new(-2.0, 0.0, -0.0),
            0.0,
            f64::INFINITY,
        ));
        let idx: Vec<usize> = v.iter().map(|c| c.0[0]).collect();
        assert_eq!(idx, vec![3, 2, 1, 0]);
        assert_eq!(v[0].1, 2.5);
        assert_eq!(v[3].2, 4.5);
    }

    #[test]
    fn rays_in_face_planes_take_the_plus_side_and_max_face_is_outside() {
        let g = unit(3);
        let v = cells(Dda3::ray(
            g,
            DVec3::new(-1.0, 1.0, 2.0),
            DVec3::X,
            0.0,
            f64::INFINITY,
        ));
        assert!(v.iter().all(|c| c.0[1] == 1 && c.0[2] == 2));
        assert_eq!(v.len(), 3);
        assert!(cells(Dda3::ray(
            g,
            DVec3::new(-1.0, 3.0, 1.0),
            DVec3::X,
            0.0,
            f64::INFINITY
        ))
        .is_empty());
    }

    #[test]
    fn body_diagonal_steps_through_corners_at_once() {
        let g = unit(5);
        let v = cells(Dda3::segment(g, DVec3::ZERO, DVec3::splat(5.0)));
        assert_eq!(v.len(), 5);
        for (i, (c, ta, tb)) in v.iter().enumerate() {
            assert_eq!(*c, [i, i, i]);
            assert!((tb - ta - 0.2).abs() < 1e-15);
        }
        // face diagonal backwards through edges
        let v = cells(Dda3::segment(
            g,
            DVec3::new(5.0, 5.0, 0.5),
            DVec3::new(0.0, 0.0, 0.5),
        ));
        let idx: Vec<[usize; 3]> = v.iter().map(|c| c.0).collect();
        assert_eq!(
            idx,
            vec![[4, 4, 0], [3, 3, 0], [2, 2, 0], [1, 1, 0], [0, 0, 0]]
        );
    }

    #[test]
    fn zero_length_non_finite_and_misses_yield_nothing() {
        let g = unit(2);
        let p = DVec3::new(0.5, 0.5, 0.5);
        assert!(cells(Dda3::segment(g, p, p)).is_empty());
        assert!(cells(Dda3::ray(g, p, DVec3::ZERO, 0.0, f64::INFINITY)).is_empty());
        assert!(cells(Dda3::ray(g, p, DVec3::new(f64::NAN, 0.0, 1.0), 0.0, 1.0)).is_empty());
        assert!(cells(Dda3::segment(
            g,
            DVec3::new(-1.0, 3.0, 0.5),
            DVec3::new(3.0, 3.5, 0.5)
        ))
        .is_empty());
        assert!(cells(Dda3::ray(g, p, DVec3::X, 1.0, 1.0)).is_empty());
    }

    #[test]
    fn lengths_sum_to_clipped_length_and_intervals_chain() {
        let g = GridGeom {
            dims: [7, 3, 11],
            min: DVec3::new(-1.0, 0.25, 2.0),
            max: DVec3::new(2.5, 1.0, 3.1),
        };
        let mut lcg = crate::num::rng::Lcg(12345);
        let mut rnd = || lcg.f();
        for _ in 0..500 {
            let p0 = g.min - 0.5 + DVec3::new(rnd(), rnd(), rnd()) * (g.max - g.min + 1.0);
            let p1 = g.min - 0.5 + DVec3::new(rnd(), rnd(), rnd()) * (g.max - g.min + 1.0);
            let v = cells(Dda3::segment(g, p0, p1));
            let clip = g.clip(p0, p1 - p0, 0.0, 1.0);
            match clip {
                None => assert!(v.is_empty()),
                Some((lo, hi)) => {
                    assert_eq!(v[0].1, lo);
                    assert_eq!(v.last().unwrap().2, hi);
                    for w in v.windows(2) {
                        assert_eq!(w[0].2, w[1].1);
                        let d: i64 = (0..3)
                            .map(|a| (w[0].0[a] as i64 - w[1].0[a] as i64).abs())
                            .sum();
                        assert!((1..=3).contains(&d));
                    }
                    assert!(v.len() <= 7 + 3 + 11);
                }
            }
        }
    }
}
