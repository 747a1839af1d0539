//! Empty-region skipping for the sweep: the occupancy table ([`Occupancy`]).

use crate::grid::Grid3;

/// Occupancy of a volume for skipping empty regions in the sweep ([`propagate_sweep`](super::propagate_sweep)): a 3D
/// summed-area table of the cells whose value is not ±0 (a NaN counts as occupied), so the
/// number of occupied cells in any axis-aligned box of cells is read in O(1) (8 table reads,
/// inclusion–exclusion). Counts are held modulo 2³², exact for boxes of fewer than 2³² cells;
/// [`Occupancy::of`] declines volumes with 2³² cells or more.
#[derive(Clone, Debug)]
pub struct Occupancy {
    dims: [usize; 3],
    /// `(nx + 1)·(ny + 1)·(nz + 1)` prefix counts, C-order, a zero plane before each axis.
    sat: Vec<u32>,
}

impl Occupancy {
    /// The table of `k`'s non-zero cells (`None` for 2³² cells or more, or no cells).
    pub fn of(k: &Grid3<f64>) -> Option<Occupancy> {
        let [nx, ny, nz] = k.dims;
        if k.data.is_empty() || k.data.len() as u64 >= 1 << 32 {
            return None;
        }
        let (sy, sz) = (ny + 1, nz + 1);
        let mut sat = vec![0u32; (nx + 1) * sy * sz];
        let at = |i: usize, j: usize, kk: usize| (i * sy + j) * sz + kk;
        for i in 0..nx {
            for j in 0..ny {
                let base = k.index(i, j, 0);
                let mut run = 0u32;
                for kk in 0..nz {
                    run += (k.data[base + kk] != 0.0) as u32;
                    sat[at(i + 1, j + 1, kk + 1)] = run;
                }
            }
        }
        // prefix along y, then x (wrapping: counts modulo 2³²)
        for i in 1..=nx {
            for j in 2..=ny {
                for kk in 1..=nz {
                    sat[at(i, j, kk)] = sat[at(i, j, kk)].wrapping_add(sat[at(i, j - 1, kk)]);
                }
            }
        }
        for i in 2..=nx {
            for j in 1..=ny {
                for kk in 1..=nz {
                    sat[at(i, j, kk)] = sat[at(i, j, kk)].wrapping_add(sat[at(i - 1, j, kk)]);
                }
            }
        }
        Some(Occupancy { dims: k.dims, sat })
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
