//! A coarse occupancy pyramid over a 2D grid of cells: which cells hold something, and for an
//! empty cell the largest aligned empty block around it and the bounding box of the occupied
//! cells — what lets a cell walk jump over empty stretches of a map.
//!
//! Level 0 is the grid itself; level `k` has one entry per aligned block of `2^k × 2^k` cells
//! (clipped at the grid's max faces), set when any cell of the block is occupied; the top level
//! is a single block covering the grid. Flags are stored as bits (a 4096² grid's level 0 takes
//! 2 MiB). Building costs one pass over the cells plus a third of that for the upper levels; a
//! query for the largest empty block reads the levels from the top down, so the coarse (small,
//! cache-resident) levels first, and stops at the first empty one.

/// The occupancy pyramid of a grid of `dims` cells (axis 0, axis 1), cells row-major
/// (`cell[1]·dims[0] + cell[0]`).
#[derive(Clone, Debug)]
pub struct Occupancy {
    dims: [usize; 2],
    /// Per level `k`: its dimensions (`⌈dims/2^k⌉`) and one bit per block, row-major.
    levels: Vec<([usize; 2], Bits)>,
    /// Inclusive `(min, max)` cell indices of the occupied cells per axis; `None` if none is.
    bbox: Option<([usize; 2], [usize; 2])>,
}

impl Occupancy {
    /// The pyramid of a grid of `dims` cells whose level-0 flags are `occupied` (row-major).
    /// `None` if `occupied` does not hold `dims[0]·dims[1]` flags.
    pub fn from_cells(dims: [usize; 2], occupied: Vec<bool>) -> Option<Occupancy> {
        if dims[0].checked_mul(dims[1])? != occupied.len() {
            return None;
        }
        let mut bbox: Option<([usize; 2], [usize; 2])> = None;
        for z in 0..dims[1] {
            let row = &occupied[z * dims[0]..][..dims[0]];
            let (Some(x0), Some(x1)) = (row.iter().position(|&o| o), row.iter().rposition(|&o| o))
            else {
                continue;
            };
            bbox = Some(match bbox {
                None => ([x0, z], [x1, z]),
                Some((lo, hi)) => ([lo[0].min(x0), lo[1]], [hi[0].max(x1), z]),
            });
        }
        let mut level0 = Bits::new(occupied.len());
        for (k, _) in occupied.iter().enumerate().filter(|(_, &o)| o) {
            level0.set(k);
        }
        let mut levels = vec![(dims, level0)];
        loop {
            let (d, prev) = levels.last().expect("level 0 is there");
            if d[0] <= 1 && d[1] <= 1 {
                break;
            }
            let nd = [d[0].div_ceil(2), d[1].div_ceil(2)];
            let mut next = Bits::new(nd[0] * nd[1]);
            for z in 0..d[1] {
                for x in 0..d[0] {
                    if prev.get(z * d[0] + x) {
                        next.set((z / 2) * nd[0] + x / 2);
                    }
                }
            }
            levels.push((nd, next));
        }
        Some(Occupancy { dims, levels, bbox })
    }

    /// The grid's dimensions.
    pub fn dims(&self) -> [usize; 2] {
        self.dims
    }

    /// Whether cell `cell` (inside the grid) is occupied.
    #[inline]
    pub fn occupied(&self, cell: [usize; 2]) -> bool {
        self.levels[0].1.get(cell[1] * self.dims[0] + cell[0])
    }

    /// Inclusive `(min, max)` indices of the occupied cells per axis, `None` if the grid is
    /// empty.
    #[inline]
    pub fn bbox(&self) -> Option<([usize; 2], [usize; 2])> {
        self.bbox
    }

    /// For an empty cell (inside the grid), the largest aligned empty block of the pyramid that
    /// contains it, as inclusive `(min, max)` cell indices per axis (clipped to the grid);
    /// `None` if the cell is occupied.
    #[inline]
    pub fn empty_block(&self, cell: [usize; 2]) -> Option<([usize; 2], [usize; 2])> {
        // a block is empty only if every block it contains is: the first empty level from the
        // top is the largest
        let mut k = self.levels.len();
        loop {
            if k == 0 {
                return None;
            }
            k -= 1;
            let (d, flags) = &self.levels[k];
            if !flags.get((cell[1] >> k) * d[0] + (cell[0] >> k)) {
                break;
            }
        }
        let lo = [(cell[0] >> k) << k, (cell[1] >> k) << k];
        let hi = [
            (lo[0] + (1 << k) - 1).min(self.dims[0] - 1),
            (lo[1] + (1 << k) - 1).min(self.dims[1] - 1),
        ];
        Some((lo, hi))
    }
}

/// A fixed-length bit set.
#[derive(Clone, Debug)]
struct Bits(Vec<u64>);

impl Bits {
    fn new(n: usize) -> Bits {
        Bits(vec![0; n.div_ceil(64)])
    }

    #[inline]
    fn set(&mut self, k: usize) {
        self.0[k >> 6] |= 1 << (k & 63);
    }

    #[inline]
    fn get(&self, k: usize) -> bool {
        self.0[k >> 6] >> (k & 63) & 1 != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_and_bbox_against_brute_force() {
        let dims = [13, 7];
        let mut occ = vec![false; 13 * 7];
        for &(x, z) in &[(2, 1), (9, 5), (12, 6)] {
            occ[z * 13 + x] = true;
        }
        let o = Occupancy::from_cells(dims, occ.clone()).unwrap();
        assert_eq!(o.bbox(), Some(([2, 1], [12, 6])));
        for z in 0..7 {
            for x in 0..13 {
                match o.empty_block([x, z]) {
                    None => assert!(occ[z * 13 + x]),
                    Some((lo, hi)) => {
                        assert!(lo[0] <= x && x <= hi[0] && lo[1] <= z && z <= hi[1]);
                        let side = hi[0] - lo[0] + 1;
                        // aligned, and every cell of it empty (brute force)
                        assert_eq!(lo[0] % side.next_power_of_two(), 0);
                        for zz in lo[1]..=hi[1] {
                            for xx in lo[0]..=hi[0] {
                                assert!(!occ[zz * 13 + xx], "cell {xx},{zz} in block");
                            }
                        }
                    }
                }
            }
        }
        let empty = Occupancy::from_cells([5, 3], vec![false; 15]).unwrap();
        assert_eq!(empty.bbox(), None);
        assert_eq!(empty.empty_block([4, 2]), Some(([0, 0], [4, 2])));
        assert!(Occupancy::from_cells([5, 3], vec![false; 14]).is_none());
    }
}
