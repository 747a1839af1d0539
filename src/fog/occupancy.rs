//! A coarse occupancy pyramid over a 2D grid of cells: which cells hold something, and for an
//! empty cell the largest aligned empty block around it and the bounding box of the occupied
//! cells — what lets a cell walk jump over empty stretches of a map.
//!
//! Level 0 is the grid itself; level `k` has one entry per aligned block of `2^k × 2^k` cells
//! (clipped at the grid's max faces), set when any cell of the block is occupied; the top level
//! is a single block covering the grid. Flags are stored as bits (a 4096² grid's level 0 takes
//! 2 MiB). Levels [`BOX_LEVEL`] to 16 also keep, per occupied block, the bounding box of its
//! occupied cells (8 bytes per block: a 4096² grid's boxes take 2.7 MiB), so that a walk can
//! leave a block whose occupied cells it provably misses. Building costs one pass over the
//! cells plus a third of that for the upper levels; a query reads the levels from the top down,
//! so the coarse (small, cache-resident) levels first, and stops at the first block it can
//! leave.

/// The occupancy pyramid of a grid of `dims` cells (axis 0, axis 1), cells row-major
/// (`cell[1]·dims[0] + cell[0]`).
#[derive(Clone, Debug)]
pub struct OccupancyPyramid {
    dims: [usize; 2],
    /// Per level `k`: its dimensions (`⌈dims/2^k⌉`) and one bit per block, row-major.
    levels: Vec<([usize; 2], Bits)>,
    /// Inclusive `(min, max)` cell indices of the occupied cells per axis; `None` if none is.
    bbox: Option<([usize; 2], [usize; 2])>,
    /// Per level `k` from [`BOX_LEVEL`] to 16 (`boxes[k - BOX_LEVEL]`): per block (row-major as
    /// the level's bits), the inclusive bounding box of its occupied cells as offsets from the
    /// block's first cell, `[lo0, lo1, hi0, hi1]` (unspecified for an empty block).
    boxes: Vec<Vec<[u16; 4]>>,
}

/// The finest level whose blocks keep the bounding box of their occupied cells.
pub const BOX_LEVEL: usize = 3;

/// Whether a cell walk standing in `cell`, moving along `dir` (`±1` or `0` per axis) and leaving
/// cell `i` along axis `a` at `exit(a, i)`, never again has a step of positive length in the
/// box `lo..=hi` (inclusive cell indices): in the walk's own crossing times, the stretch where
/// its index is in range along one axis ends no later than the stretch along the other begins.
///
/// Exact for any `exit` that is non-decreasing in the index along the motion (a walk consumes
/// each axis' crossings in order, so during a step `[t_a, t_b]` at index `c` along `a`,
/// `exit(a, c − dir) ≤ t_a` and `t_b ≤ exit(a, c)`): a step of positive length in the box would
/// lie in both stretches. With an approximate `exit`, an estimate of the same test.
#[inline(always)]
fn misses(
    cell: [usize; 2],
    dir: [i64; 2],
    lo: [usize; 2],
    hi: [usize; 2],
    exit: &impl Fn(usize, usize) -> f64,
) -> bool {
    let (mut start, mut end) = (f64::NEG_INFINITY, f64::INFINITY);
    for a in 0..2 {
        match dir[a] {
            1 => {
                if cell[a] > hi[a] {
                    return true;
                }
                if cell[a] < lo[a] {
                    start = start.max(exit(a, lo[a] - 1));
                }
                end = end.min(exit(a, hi[a]));
            }
            -1 => {
                if cell[a] < lo[a] {
                    return true;
                }
                if cell[a] > hi[a] {
                    start = start.max(exit(a, hi[a] + 1));
                }
                end = end.min(exit(a, lo[a]));
            }
            _ => {
                if cell[a] < lo[a] || cell[a] > hi[a] {
                    return true;
                }
            }
        }
    }
    end <= start
}

impl OccupancyPyramid {
    /// The pyramid of a grid of `dims` cells whose level-0 flags are `occupied` (row-major).
    /// `None` if `occupied` does not hold `dims[0]·dims[1]` flags.
    pub fn from_cells(dims: [usize; 2], occupied: Vec<bool>) -> Option<OccupancyPyramid> {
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
        let boxes = block_boxes(dims, &occupied, levels.len());
        Some(OccupancyPyramid {
            dims,
            levels,
            bbox,
            boxes,
        })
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
        self.first_level(cell, |_, _| false)
            .map(|k| self.block(cell, k))
    }

    /// The first level `k` from the top whose block around `cell` is empty or is accepted by
    /// `leave(k, block index)`; `None` if there is none (the cell is occupied).
    #[inline(always)]
    fn first_level(
        &self,
        cell: [usize; 2],
        mut leave: impl FnMut(usize, usize) -> bool,
    ) -> Option<usize> {
        let mut k = self.levels.len();
        loop {
            if k == 0 {
                return None;
            }
            k -= 1;
            let (d, flags) = &self.levels[k];
            let b = (cell[1] >> k) * d[0] + (cell[0] >> k);
            if !flags.get(b) || leave(k, b) {
                return Some(k);
            }
        }
    }

    /// The level-`k` block holding `cell`, as inclusive `(min, max)` cell indices per axis
    /// (clipped to the grid).
    #[inline(always)]
    fn block(&self, cell: [usize; 2], k: usize) -> ([usize; 2], [usize; 2]) {
        let lo = [(cell[0] >> k) << k, (cell[1] >> k) << k];
        let hi = [
            (lo[0] + (1 << k) - 1).min(self.dims[0] - 1),
            (lo[1] + (1 << k) - 1).min(self.dims[1] - 1),
        ];
        (lo, hi)
    }

    /// For an empty cell (inside the grid) that a cell walk stands in, a parameter up to which the
    /// walk crosses empty cells only: the largest exit crossing of an empty region holding `cell`
    /// that the query finds — the slab beyond the occupied cells' bounding box along an axis (`+∞`
    /// when the walk moves away from the box, or misses it, and for a grid without an occupied
    /// cell), the largest aligned empty block of the pyramid ([`OccupancyPyramid::empty_block`]),
    /// or a larger block whose occupied cells' bounding box the walk provably never enters. `None`
    /// if the cell is occupied.
    ///
    /// `dir[a]` is the walk's direction along axis `a` (`1`, `-1`, or `0`: never moves along
    /// it) and `exit(a, i)` the parameter at which it leaves cell `i` along `a` in that
    /// direction — the walk's own crossing expression, non-decreasing in the index along the
    /// motion, so that the result can be handed to its `advance_past`: every step whose exit
    /// crossing is `≤` the result lies in one of these regions, or has zero length. `estimate`
    /// is a cheap approximation of `exit` (or `exit` itself) that chooses which boxes are worth
    /// the exact test; it never decides a result.
    ///
    /// Reads the pyramid from the top down, so a cell in a large empty block costs a few reads
    /// of the small, cache-resident coarse levels — cheaper than [`OccupancyPyramid::occupied`] on
    /// a large grid; a walk that expects an occupied cell (it just left one) is better served by
    /// testing [`OccupancyPyramid::occupied`] first.
    #[inline(always)]
    pub fn empty_until(
        &self,
        cell: [usize; 2],
        dir: [i64; 2],
        exit: impl Fn(usize, usize) -> f64,
        estimate: impl Fn(usize, usize) -> f64,
    ) -> Option<f64> {
        let Some((blo, bhi)) = self.bbox else {
            return Some(f64::INFINITY);
        };
        let mut until = f64::NEG_INFINITY;
        for a in 0..2 {
            let t = if cell[a] < blo[a] {
                if dir[a] > 0 {
                    exit(a, blo[a] - 1)
                } else {
                    return Some(f64::INFINITY);
                }
            } else if cell[a] > bhi[a] {
                if dir[a] < 0 {
                    exit(a, bhi[a] + 1)
                } else {
                    return Some(f64::INFINITY);
                }
            } else {
                continue;
            };
            until = until.max(t);
        }
        if misses(cell, dir, blo, bhi, &estimate) && misses(cell, dir, blo, bhi, &exit) {
            return Some(f64::INFINITY);
        }
        // the block to leave: the largest empty one, or a larger one whose occupied cells the
        // walk misses
        let top = self.levels.len() - 1;
        let k = self.first_level(cell, |k, b| {
            // (the top block's box is the occupied cells' box, tested above)
            let boxes = k.checked_sub(BOX_LEVEL).and_then(|i| self.boxes.get(i));
            let Some(boxes) = boxes.filter(|_| k < top) else {
                return false;
            };
            let (q, first) = (boxes[b], self.block(cell, k).0);
            let lo = [first[0] + q[0] as usize, first[1] + q[1] as usize];
            let hi = [first[0] + q[2] as usize, first[1] + q[3] as usize];
            misses(cell, dir, lo, hi, &estimate) && misses(cell, dir, lo, hi, &exit)
        })?;
        let (lo, hi) = self.block(cell, k);
        let mut t = f64::INFINITY;
        for a in 0..2 {
            let last = match dir[a] {
                1 => hi[a],
                -1 => lo[a],
                _ => continue,
            };
            t = t.min(exit(a, last));
        }
        Some(until.max(t))
    }
}

/// The occupied cells' bounding box of every block of levels [`BOX_LEVEL`] to `min(16, top)`
/// (`OccupancyPyramid::boxes`), from the level-0 flags: one pass over the cells for the finest
/// level, then each level from the one below.
fn block_boxes(dims: [usize; 2], occupied: &[bool], levels: usize) -> Vec<Vec<[u16; 4]>> {
    let top = levels.saturating_sub(1).min(16);
    if top < BOX_LEVEL {
        return Vec::new();
    }
    const NONE: [u16; 4] = [u16::MAX, u16::MAX, 0, 0];
    let side = |k: usize| [dims[0].div_ceil(1 << k), dims[1].div_ceil(1 << k)];
    let mut out: Vec<Vec<[u16; 4]>> = Vec::new();
    let merge = |b: &mut [u16; 4], x: [usize; 2]| {
        b[0] = b[0].min(x[0] as u16);
        b[1] = b[1].min(x[1] as u16);
        b[2] = b[2].max(x[0] as u16);
        b[3] = b[3].max(x[1] as u16);
    };
    let k = BOX_LEVEL;
    let d = side(k);
    let mut first = vec![NONE; d[0] * d[1]];
    for z in 0..dims[1] {
        for (x, _) in occupied[z * dims[0]..][..dims[0]]
            .iter()
            .enumerate()
            .filter(|(_, &o)| o)
        {
            let b = &mut first[(z >> k) * d[0] + (x >> k)];
            merge(b, [x & ((1 << k) - 1), z & ((1 << k) - 1)]);
        }
    }
    out.push(first);
    for k in BOX_LEVEL + 1..=top {
        let (d, dp) = (side(k), side(k - 1));
        let mut next = vec![NONE; d[0] * d[1]];
        let prev = out.last().expect("the level below");
        for z in 0..dp[1] {
            for x in 0..dp[0] {
                let q = prev[z * dp[0] + x];
                if q[0] > q[2] {
                    continue;
                }
                // the child's offset inside its parent: 0 or half the parent's side
                let off = [(x & 1) << (k - 1), (z & 1) << (k - 1)];
                let b = &mut next[(z >> 1) * d[0] + (x >> 1)];
                merge(b, [off[0] + q[0] as usize, off[1] + q[1] as usize]);
                merge(b, [off[0] + q[2] as usize, off[1] + q[3] as usize]);
            }
        }
        out.push(next);
    }
    out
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
        let o = OccupancyPyramid::from_cells(dims, occ.clone()).unwrap();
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
        let empty = OccupancyPyramid::from_cells([5, 3], vec![false; 15]).unwrap();
        assert_eq!(empty.bbox(), None);
        assert_eq!(empty.empty_block([4, 2]), Some(([0, 0], [4, 2])));
        assert!(OccupancyPyramid::from_cells([5, 3], vec![false; 14]).is_none());
    }

    /// A random grid: a few clusters of occupied cells (or none), sometimes far apart.
    fn random_grid(rng: &mut crate::num::rng::Lcg) -> ([usize; 2], Vec<bool>) {
        let dims = [1 + (rng.f() * 90.0) as usize, 1 + (rng.f() * 90.0) as usize];
        let mut occ = vec![false; dims[0] * dims[1]];
        for _ in 0..(rng.f() * 5.0) as usize {
            let c = [
                (rng.f() * dims[0] as f64) as usize,
                (rng.f() * dims[1] as f64) as usize,
            ];
            let w = [1 + (rng.f() * 4.0) as usize, 1 + (rng.f() * 4.0) as usize];
            for z in c[1]..(c[1] + w[1]).min(dims[1]) {
                for x in c[0]..(c[0] + w[0]).min(dims[0]) {
                    occ[z * dims[0] + x] = rng.f() < 0.7;
                }
            }
        }
        (dims, occ)
    }

    #[test]
    fn block_boxes_against_brute_force() {
        let mut rng = crate::num::rng::Lcg(99);
        for _ in 0..200 {
            let (dims, occ) = random_grid(&mut rng);
            let o = OccupancyPyramid::from_cells(dims, occ.clone()).unwrap();
            for (i, boxes) in o.boxes.iter().enumerate() {
                let k = BOX_LEVEL + i;
                let side = [dims[0].div_ceil(1 << k), dims[1].div_ceil(1 << k)];
                assert_eq!(boxes.len(), side[0] * side[1]);
                for bz in 0..side[1] {
                    for bx in 0..side[0] {
                        let (x0, z0) = (bx << k, bz << k);
                        let mut want: Option<[usize; 4]> = None;
                        for z in z0..(z0 + (1 << k)).min(dims[1]) {
                            for x in x0..(x0 + (1 << k)).min(dims[0]) {
                                if occ[z * dims[0] + x] {
                                    let (dx, dz) = (x - x0, z - z0);
                                    want = Some(match want {
                                        None => [dx, dz, dx, dz],
                                        Some(w) => {
                                            [w[0].min(dx), w[1].min(dz), w[2].max(dx), w[3].max(dz)]
                                        }
                                    });
                                }
                            }
                        }
                        if let Some(w) = want {
                            let q = boxes[bz * side[0] + bx];
                            assert_eq!(q.map(usize::from), w, "level {k} block {bx},{bz}");
                        }
                    }
                }
            }
        }
    }

    /// Every step a walk would yield after an empty cell up to `empty_until`'s parameter, with
    /// either of the two walks' crossing expressions (and the estimate exact, close or
    /// worthless), lies in an empty cell or has zero length; and the query finds regions larger
    /// than the aligned empty blocks (so the box test is exercised).
    #[test]
    fn empty_until_covers_empty_cells_only() {
        use crate::grid::dda2::CellGrid2;
        let mut rng = crate::num::rng::Lcg(2024);
        let (mut queries, mut beyond_block) = (0usize, 0usize);
        for case in 0..400 {
            let (dims, occ) = random_grid(&mut rng);
            let o = OccupancyPyramid::from_cells(dims, occ.clone()).unwrap();
            let h = [0.5, 0.75];
            let grid = CellGrid2 {
                min: [-1.0, 2.0],
                cell: h,
                dims,
            };
            for r in 0..30 {
                // rays from around the grid, some through cell corners or just past them, some
                // axis-aligned
                let mut p = [
                    grid.min[0] + rng.range(-4.0, dims[0] as f64 + 4.0) * h[0],
                    grid.min[1] + rng.range(-4.0, dims[1] as f64 + 4.0) * h[1],
                ];
                let mut d = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
                match r % 5 {
                    0 => {
                        p = p.map(|x| x.round());
                        d = [[1.0, 1.0], [1.0, -1.0], [-2.0, 1.5], [3.0, 0.75]][case % 4];
                    }
                    1 => d[case % 2] = 0.0,
                    2 => {
                        // within rounding of a corner: steps of length ~1e-12 past it
                        p = p.map(|x| x.round() + rng.range(-1e-12, 1e-12));
                        d = [[1.0, 1.0], [1.0, -1.0], [-2.0, 1.5], [3.0, 0.75]][case % 4];
                    }
                    _ => {}
                }
                let dir = d.map(|x| (x > 0.0) as i64 - (x < 0.0) as i64);
                let steps: Vec<_> = grid.traverse(p, d, 0.0, f64::INFINITY).collect();
                let recip: Vec<_> = grid.traverse_fast(p, d, 0.0, f64::INFINITY).collect();
                let walk = grid.traverse(p, d, 0.0, f64::INFINITY);
                let walk_r = grid.traverse_fast(p, d, 0.0, f64::INFINITY);
                let exits: [&dyn Fn(usize, usize) -> f64; 2] =
                    [&|a, i| walk.crossing_at(a, i), &|a, i| {
                        walk_r.exit_crossing(a, i as i64)
                    }];
                for (w, list) in [&steps, &recip].into_iter().enumerate() {
                    let exit = exits[w];
                    let estimates: [&dyn Fn(usize, usize) -> f64; 3] = [
                        &|a, i| exit(a, i),
                        &|a, i| walk.crossing_estimate(a, i),
                        &|a, i| if (a + i) % 2 == 0 { -1e300 } else { 1e300 },
                    ];
                    for (j, s) in list.iter().enumerate() {
                        let empty = !occ[s.cell[1] * dims[0] + s.cell[0]];
                        let est = estimates[(j + r) % 3];
                        let got = o.empty_until(s.cell, dir, exit, est);
                        assert_eq!(got.is_some(), empty, "case {case} ray {r} step {j}");
                        let Some(tau) = got else { continue };
                        queries += 1;
                        for (k, t) in list[j..].iter().enumerate() {
                            if t.t_exit > tau {
                                break;
                            }
                            assert!(
                                !occ[t.cell[1] * dims[0] + t.cell[0]] || !(t.t_exit > t.t_enter),
                                "case {case} ray {r} walk {w}: step {} in occupied cell {:?} \
                                 before {tau}",
                                j + k,
                                t.cell
                            );
                        }
                        let (lo, hi) = o.empty_block(s.cell).unwrap();
                        let inside = |c: [usize; 2]| (0..2).all(|a| lo[a] <= c[a] && c[a] <= hi[a]);
                        if list[j..]
                            .iter()
                            .take_while(|t| t.t_exit <= tau)
                            .any(|t| !inside(t.cell))
                        {
                            beyond_block += 1;
                        }
                    }
                }
            }
        }
        assert!(
            queries > 50_000 && beyond_block > 5_000,
            "{queries} {beyond_block}"
        );
    }
}
