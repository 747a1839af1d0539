//! Empty-region skipping for the wavefront pass: the table of occupied cells ([`OccupiedCells`]).

use crate::grid::Grid3;
use rayon::prelude::*;

/// The occupied cells of a volume, for skipping empty regions in the wavefront pass
/// ([`Propagator`](super::Propagator)): a 3D
/// summed-area table of the cells whose value is not ±0 (a NaN counts as occupied), so the
/// number of occupied cells in any axis-aligned box of cells is read in O(1) (8 table reads,
/// inclusion–exclusion). Counts are held modulo 2³², exact for boxes of fewer than 2³² cells;
/// [`OccupiedCells::of`] declines volumes with 2³² cells or more.
#[derive(Clone, Debug)]
pub struct OccupiedCells {
    dims: [usize; 3],
    /// `(nx + 1)·(ny + 1)·(nz + 1)` prefix counts, C-order, a zero plane before each axis.
    sat: Vec<u32>,
}

impl OccupiedCells {
    /// The table of `k`'s non-zero cells (`None` for 2³² cells or more, or no cells).
    pub fn of(k: &Grid3<f64>) -> Option<OccupiedCells> {
        let [nx, ny, nz] = k.dims;
        if k.data.is_empty() || k.data.len() as u64 >= 1 << 32 {
            return None;
        }
        let (sy, sz) = (ny + 1, nz + 1);
        let plane = sy * sz;
        let mut sat = vec![0u32; (nx + 1) * plane];
        // per x-plane (in parallel: each plane's counts are its own): prefix along z, then y;
        // integer sums, so the result does not depend on the split
        sat[plane..]
            .par_chunks_mut(plane)
            .enumerate()
            .for_each(|(i, p)| {
                for j in 0..ny {
                    let base = k.index(i, j, 0);
                    let row = &mut p[(j + 1) * sz + 1..(j + 2) * sz];
                    let mut run = 0u32;
                    for (s, &v) in row.iter_mut().zip(&k.data[base..base + nz]) {
                        run += (v != 0.0) as u32;
                        *s = run;
                    }
                }
                // wrapping: counts modulo 2³²
                for j in 2..=ny {
                    let (prev, cur) = p.split_at_mut(j * sz);
                    for (c, &q) in cur[..sz].iter_mut().zip(&prev[(j - 1) * sz..]) {
                        *c = c.wrapping_add(q);
                    }
                }
            });
        // prefix along x, plane by plane
        for i in 2..=nx {
            let (prev, cur) = sat.split_at_mut(i * plane);
            for (c, &q) in cur[..plane].iter_mut().zip(&prev[(i - 1) * plane..]) {
                *c = c.wrapping_add(q);
            }
        }
        Some(OccupiedCells { dims: k.dims, sat })
    }

    /// The grid dimensions the table was built for.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Number of occupied cells in the box of cells `lo ..= hi` (inclusive on every axis;
    /// `lo ≤ hi < dims` required).
    pub fn count(&self, lo: [usize; 3], hi: [usize; 3]) -> u32 {
        let (sy, sz) = (self.dims[1] + 1, self.dims[2] + 1);
        let s = |i: usize, j: usize, kk: usize| self.sat[(i * sy + j) * sz + kk];
        let (a, b) = (lo, [hi[0] + 1, hi[1] + 1, hi[2] + 1]);
        s(b[0], b[1], b[2])
            .wrapping_sub(s(a[0], b[1], b[2]))
            .wrapping_sub(s(b[0], a[1], b[2]))
            .wrapping_sub(s(b[0], b[1], a[2]))
            .wrapping_add(s(a[0], a[1], b[2]))
            .wrapping_add(s(a[0], b[1], a[2]))
            .wrapping_add(s(b[0], a[1], a[2]))
            .wrapping_sub(s(a[0], a[1], a[2]))
    }

    /// Whether the box of cells spanned by cells `a` and `b` (in any order) holds no medium.
    #[inline]
    pub fn box_empty(&self, a: [usize; 3], b: [usize; 3]) -> bool {
        let lo = [0, 1, 2].map(|i| a[i].min(b[i]));
        let hi = [0, 1, 2].map(|i| a[i].max(b[i]));
        self.count(lo, hi) == 0
    }
}
