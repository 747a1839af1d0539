//! The sample loop shared by the Stated and Corrected marchers, generic over the arithmetic
//! [`Real`], with the empty-space skipping of [`super::empty_space`]; and the small vector
//! helpers the marchers compute in `R`.

use super::empty_space::{EmptySpace, EmptySpaceGrid};
use super::setup::Setup;
use crate::real::Real;
use glam::DVec3;
use std::sync::atomic::Ordering;

/// `p` rounded to `R`, component-wise.
pub(super) fn v3<R: Real>(p: DVec3) -> [R; 3] {
    [R::from_f64(p.x), R::from_f64(p.y), R::from_f64(p.z)]
}

/// `o + t·d` in `R` (`d·t + o` as `mad`; for f64 the bits of glam's `o + t * d`).
pub(super) fn ray_at<R: Real>(o: [R; 3], d: [R; 3], t: R) -> [R; 3] {
    [d[0].mad(t, o[0]), d[1].mad(t, o[1]), d[2].mad(t, o[2])]
}

/// `|a − b|²` in `R` (`z² + (y² + x²)` as `mad`s; for f64 the bits of glam's
/// `(a − b).length_squared()`, since IEEE addition commutes).
pub(super) fn dist2<R: Real>(a: [R; 3], b: [R; 3]) -> R {
    let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    z.mad(z, y.mad(y, x * x))
}

impl Setup<'_> {
    /// The march samples k ∈ [k0, k1] that may be non-zero, k_of(t) mapping a ray parameter to
    /// the (fractional) sample index; an empty range is returned as (k1 + 1, k1)… with k0 > k1.
    /// Counts the skipped samples; with `tracing` nothing is skipped (the trace lists every
    /// step) and a line elsewhere says what a render skips.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn skip_range(
        &self,
        live: &EmptySpace,
        o: DVec3,
        d: DVec3,
        k0: u64,
        k1: u64,
        tracing: bool,
        k_of: impl Fn(f64) -> f64,
    ) -> (u64, u64) {
        if !self.skip_empty || tracing || k0 > k1 {
            return (k0, k1);
        }
        let (a, b) = match live.live(o, d, &self.scene.lights) {
            None => return (k0, k1),
            Some(None) => (k1 + 1, k1),
            Some(Some((ta, tb))) => {
                let (fa, fb) = (k_of(ta).ceil(), k_of(tb).floor());
                if !(fa <= fb) || fb < k0 as f64 || fa > k1 as f64 {
                    (k1 + 1, k1)
                } else {
                    ((fa.max(k0 as f64) as u64).max(k0), (fb as u64).min(k1))
                }
            }
        };
        let kept = if a > b { 0 } else { b - a + 1 };
        let skipped = ((k1 - k0 + 1) - kept) * self.scene.lights.len() as u64;
        self.count_skipped(skipped);
        if a > b {
            (k1 + 1, k1)
        } else {
            (a, b)
        }
    }

    /// The sample loop shared by both marchers, in arithmetic `R`: calls `eval(k, x)` in order
    /// for the samples k ∈ [ka, kb] at x = `pos(k)` (computed in `R`) that may read non-zero,
    /// and returns how many it skipped. With `skip` (a render, not a trace) a sample is skipped
    /// when it reads +0 (outside the box, or in a cell whose two-cell neighbourhood is zero:
    /// the occupancy's zero footprint; the cell of `x` converted to f64 — the margin of two
    /// cells dwarfs `R`'s rounding) and 1/r² (in `R`) is finite for every one of `lights`
    /// (0·1/r² would be NaN at a light; the stated marcher multiplies by it); with
    /// `skip_bricks` a sample in an empty brick also skips every later sample up to the ray's
    /// exit from the brick, computed in f64 on the ray o + t·d (`k_of` maps a ray parameter to
    /// the fractional sample index). Skipped samples add +0 to every sum of the marchers, so
    /// the images are the same bits.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn march<R: Real>(
        &self,
        (g, occ): (&crate::grid::Grid3<f64>, &EmptySpaceGrid),
        lights: &[[R; 3]],
        o: DVec3,
        d: DVec3,
        (ka, kb): (u64, u64),
        skip: bool,
        pos: impl Fn(u64) -> [R; 3],
        k_of: impl Fn(f64) -> f64,
        mut eval: impl FnMut(u64, [R; 3]),
    ) -> u64 {
        let (zero, bricks) = (&occ.zero, &occ.bricks);
        let mut skipped = 0u64;
        let mut k = ka;
        while k <= kb {
            let x = pos(k);
            if skip {
                let cell = g.cell_of(DVec3::new(x[0].to_f64(), x[1].to_f64(), x[2].to_f64()));
                if self.skip_bricks {
                    if let Some(te) = cell.and_then(|c| bricks.exit(g, c, o, d)) {
                        let last = k_of(te).floor();
                        if last >= k as f64 {
                            let last = (last as u64).min(kb);
                            skipped += last - k + 1;
                            self.brick_jumps.fetch_add(1, Ordering::Relaxed);
                            k = last + 1;
                            continue;
                        }
                    }
                }
                let reads_zero = match cell {
                    None => true,
                    Some([i, j, kk]) => zero[g.index(i, j, kk)],
                };
                if reads_zero
                    && lights
                        .iter()
                        .all(|&l| dist2(x, l).recip().to_f64().is_finite())
                {
                    skipped += 1;
                    k += 1;
                    continue;
                }
            }
            eval(k, x);
            k += 1;
        }
        skipped
    }

    /// The ray interval outside which a render skips every sample as empty, read on `live`,
    /// for the trace: `None` when the ray may not skip, an empty interval (ta > tb) when every
    /// sample is skipped.
    pub(super) fn would_skip(&self, live: &EmptySpace, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
        match live.live(o, d, &self.scene.lights)? {
            None => Some((f64::INFINITY, f64::NEG_INFINITY)),
            Some(iv) => Some(iv),
        }
    }
}
