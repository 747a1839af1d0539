//! 2D digital differential analyser: the cells of a regular 2D grid crossed by a ray, in order,
//! with the ray parameter at which the ray enters and leaves each (thesis 8.3.3, "we move cell by
//! cell").
//!
//! Conventions (a contract, shared with [`super`]): the grid has `dims = [n0, n1]` cells of size
//! `cell = [h0, h1]` (any positive world lengths, so a coarse level's larger cells are walked
//! as such), starting at `min`; cell `i` along an axis is the half-open interval
//! `[min + i·h, min + (i+1)·h)`. The ray is `p + t·d` for `t ∈ [t0, t1]` (`t1` may be `+∞`);
//! `d` need not be unit length, `t` is the caller's parameter.
//!
//! Every edge case is handled inside the iterator, not by its callers:
//! - a zero direction component (`0.0` or `-0.0`) never steps along that axis, and a ray lying
//!   on a cell face belongs to the cell on the face's + side (half-open cells); a ray on the
//!   grid's max face is outside the grid;
//! - a ray through a cell corner steps both axes at once (the diagonal neighbours it only touches
//!   are skipped; they would contribute zero length);
//! - a ray starting outside is clipped to the grid's box; one starting on the boundary begins in
//!   the boundary cell; a zero-length or empty range yields nothing; `t1 = ∞` ends where the
//!   ray leaves the grid;
//! - crossing times are recomputed from the cell index at each step (never accumulated), so no
//!   drift builds up over long rays, and the reported intervals are non-decreasing and tile
//!   `[t_enter, t_exit]` exactly (each interval starts where the previous one ended);
//! - the loop is bounded by `n0 + n1 + 1` steps, the most cells a straight line can cross.
//!
//! Precision: a crossing time carries an absolute error of about `ε·(|p| + |t·d|)/|d|` (the
//! crossing positions are computed in the grid's coordinates, so keep `p` near the grid: shift
//! it to the grid's frame before calling for rays starting far away).

/// A regular 2D grid of cells placed in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellGrid2 {
    /// World coordinates of the grid's min corner.
    pub min: [f64; 2],
    /// Cell lengths along the two axes (positive, finite).
    pub cell: [f64; 2],
    /// Number of cells along the two axes.
    pub dims: [usize; 2],
}

impl CellGrid2 {
    /// World coordinate of the max face along axis `a`.
    #[inline]
    pub fn max(&self, a: usize) -> f64 {
        self.min[a] + self.dims[a] as f64 * self.cell[a]
    }

    /// The parameter interval `[t_enter, t_exit]` of `p + t·d`, `t ∈ [t0, t1]`, inside the grid's
    /// half-open box, and the axis (if any) whose slab fixed `t_enter`; `None` if empty or of zero
    /// length.
    pub fn clip(
        &self,
        p: [f64; 2],
        d: [f64; 2],
        t0: f64,
        t1: f64,
    ) -> Option<(f64, f64, Option<usize>)> {
        if !(t0 <= t1) || self.dims[0] == 0 || self.dims[1] == 0 {
            return None;
        }
        let mut lo = t0;
        let mut hi = t1;
        let mut lo_axis = None;
        for a in 0..2 {
            let (mn, mx) = (self.min[a], self.max(a));
            if d[a] == 0.0 {
                // also catches -0.0: the ray never moves along this axis
                if !(p[a] >= mn && p[a] < mx) {
                    return None;
                }
                continue;
            }
            let (ta, tb) = ((mn - p[a]) / d[a], (mx - p[a]) / d[a]);
            let (near, far) = if d[a] > 0.0 { (ta, tb) } else { (tb, ta) };
            if near > lo {
                lo = near;
                lo_axis = Some(a);
            }
            if far < hi {
                hi = far;
            }
        }
        if lo < hi && lo.is_finite() {
            Some((lo, hi, lo_axis))
        } else {
            None
        }
    }

    /// Whether a traversal of `p + t·d` can start at all: positive finite cell sizes, a finite
    /// min corner, origin and direction (the input check both iterators here make first).
    #[inline(always)]
    fn accepts(&self, p: [f64; 2], d: [f64; 2]) -> bool {
        (0..2).all(|a| {
            self.cell[a] > 0.0
                && self.cell[a].is_finite()
                && self.min[a].is_finite()
                && p[a].is_finite()
                && d[a].is_finite()
        })
    }

    /// The cells crossed by `p + t·d` for `t ∈ [t0, t1]`, in order.
    pub fn traverse(&self, p: [f64; 2], d: [f64; 2], t0: f64, t1: f64) -> Dda2 {
        Dda2::new(*self, p, d, t0, t1)
    }
}

/// One cell crossed by the ray: its indices and the parameter interval spent in it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dda2Step {
    /// Cell indices along axes 0 and 1.
    pub cell: [usize; 2],
    /// Parameter where the ray enters the cell (the previous step's `t_exit`).
    pub t_enter: f64,
    /// Parameter where the ray leaves the cell (or the end of the range).
    pub t_exit: f64,
}

/// Iterator over the cells crossed by a ray; see the module documentation.
#[derive(Clone, Debug)]
pub struct Dda2 {
    grid: CellGrid2,
    p: [f64; 2],
    d: [f64; 2],
    cell: [usize; 2],
    t: f64,
    t_end: f64,
    /// Crossing parameters of the current cell's exit faces per axis ([`Dda2::crossing`]),
    /// recomputed from the cell index whenever that axis steps.
    tc: [f64; 2],
    /// `1/cell` and `1/d` per axis: only for estimates (the crossings divide).
    inv_cell: [f64; 2],
    inv_d: [f64; 2],
    steps_left: usize,
    done: bool,
}

impl Dda2 {
    /// Starts a traversal; see [`CellGrid2::traverse`].
    pub fn new(grid: CellGrid2, p: [f64; 2], d: [f64; 2], t0: f64, t1: f64) -> Dda2 {
        let mut it = Dda2 {
            grid,
            p,
            d,
            cell: [0, 0],
            t: 0.0,
            t_end: 0.0,
            tc: [f64::INFINITY; 2],
            inv_cell: [1.0 / grid.cell[0], 1.0 / grid.cell[1]],
            inv_d: [1.0 / d[0], 1.0 / d[1]],
            steps_left: grid.dims[0].saturating_add(grid.dims[1]).saturating_add(1),
            done: true,
        };
        if !grid.accepts(p, d) {
            return it;
        }
        let Some((lo, hi, lo_axis)) = grid.clip(p, d, t0, t1) else {
            return it;
        };
        for a in 0..2 {
            it.cell[a] = if lo_axis == Some(a) {
                // entered through this axis' slab face: exactly the boundary cell
                if d[a] > 0.0 {
                    0
                } else {
                    grid.dims[a] - 1
                }
            } else {
                let x = p[a] + d[a] * lo;
                let u = ((x - grid.min[a]) / grid.cell[a]).floor();
                if u >= 0.0 {
                    (u as usize).min(grid.dims[a] - 1)
                } else {
                    0
                }
            };
        }
        it.t = lo;
        it.t_end = hi;
        it.tc = [it.crossing(0), it.crossing(1)];
        it.done = false;
        it
    }

    /// Parameter at which the ray leaves the current cell through axis `a`'s faces (∞ if it
    /// never moves along `a`).
    #[inline]
    fn crossing(&self, a: usize) -> f64 {
        self.crossing_at(a, self.cell[a])
    }

    /// Parameter at which the ray leaves cell `index` along axis `a` in its direction of
    /// motion: the expression every step evaluates, so the same bits as the crossing the walk
    /// computes there; `+∞` along an axis it never moves along.
    #[inline]
    pub fn crossing_at(&self, a: usize, index: usize) -> f64 {
        let d = self.d[a];
        if d > 0.0 {
            let face = self.grid.min[a] + (index + 1) as f64 * self.grid.cell[a];
            (face - self.p[a]) / d
        } else if d < 0.0 {
            let face = self.grid.min[a] + index as f64 * self.grid.cell[a];
            (face - self.p[a]) / d
        } else {
            f64::INFINITY
        }
    }

    /// [`Dda2::crossing_at`] with the division by the direction replaced by a multiplication
    /// with its reciprocal: within 3ε relative of it (both round the same face offset), for
    /// choosing which exact crossings are worth computing.
    #[inline]
    pub fn crossing_estimate(&self, a: usize, index: usize) -> f64 {
        let d = self.d[a];
        if d > 0.0 {
            let face = self.grid.min[a] + (index + 1) as f64 * self.grid.cell[a];
            (face - self.p[a]) * self.inv_d[a]
        } else if d < 0.0 {
            let face = self.grid.min[a] + index as f64 * self.grid.cell[a];
            (face - self.p[a]) * self.inv_d[a]
        } else {
            f64::INFINITY
        }
    }

    /// The cell the walk stands in (the next step's cell unless [`Dda2::is_done`]).
    #[inline]
    pub fn cell(&self) -> [usize; 2] {
        self.cell
    }

    /// The next step's entry parameter (the last step's exit).
    #[inline]
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Whether the walk has ended (the next [`Iterator::next`] yields nothing).
    #[inline]
    pub fn is_done(&self) -> bool {
        self.done || self.steps_left == 0
    }

    /// Skips, exactly, the steps the walk would yield while their exit crossing is `≤ tau`:
    /// the walk is left in the state [`Iterator::next`] would have reached after yielding them
    /// (the same cell, crossing times and entry parameter, bit for bit), or ended if one of
    /// them would have been its last. Does nothing when the next step's crossing is after
    /// `tau` (or `tau` is NaN, or a crossing is).
    ///
    /// Why it is exact: a step crosses every pending face crossing equal to the smallest one,
    /// so the walk consumes each axis' non-decreasing crossing sequence in time order; after
    /// every crossing `≤ tau` is consumed, axis `a` stands at the first index whose crossing
    /// exceeds `tau` (`first_after`), the entry parameter is the running maximum of the
    /// previous one and the consumed crossings (clipped to the range's end), and the walk has
    /// ended iff one of them reached the range's end or an axis would have left the grid. The
    /// steps yielded in between are those whose exit crossing is `≤ tau`: each lies in the
    /// index box between the current cell and the resumed one.
    pub fn advance_past(&mut self, tau: f64) {
        let t_next = self.tc[0].min(self.tc[1]);
        if self.is_done() || !(t_next <= tau) || self.tc.iter().any(|t| t.is_nan()) {
            return;
        }
        let dirs = self.d.map(|d| (d > 0.0) as i64 - (d < 0.0) as i64);
        let stop = [0, 1].map(|a| {
            if dirs[a] > 0 {
                self.grid.dims[a] as i64 - 1
            } else {
                0
            }
        });
        // where the ray is at tau, in cells: the estimates the searches start from
        let guess = |a: usize| {
            ((self.p[a] + self.d[a] * tau - self.grid.min[a]) * self.inv_cell[a]).floor()
        };
        let Some((cell, tc, last, advanced)) = advance_axes(
            self.cell.map(|c| c as i64),
            dirs,
            stop,
            self.tc,
            tau,
            guess,
            |a, c| self.crossing_at(a, c as usize),
        ) else {
            self.done = true;
            return;
        };
        let cell = cell.map(|c| c as usize);
        if last >= self.t_end {
            self.done = true;
            return;
        }
        // each step advances at least one axis, so `steps_left` (n0 + n1 + 1 at the start)
        // never reaches 0 before the walk's natural end, with or without skips
        self.steps_left = self.steps_left.saturating_sub(advanced).max(1);
        self.cell = cell;
        self.t = last.min(self.t_end).max(self.t);
        self.tc = tc;
    }
}

/// Both walks' `advance_past` over the two axes: per moving axis (`inc[a] = ±1`; `0` never
/// moves), the first index from `cell[a]` towards `stop[a]` whose exit crossing `t(a, ·)`
/// exceeds `tau` ([`first_after`], started from `guess(a)`). Returns the new cells, their exit
/// crossings, the largest crossing consumed (`−∞` if none) and the number of cells advanced;
/// `None` if an axis would leave the grid (the walk ends).
#[inline(always)]
fn advance_axes(
    cell: [i64; 2],
    inc: [i64; 2],
    stop: [i64; 2],
    tc: [f64; 2],
    tau: f64,
    guess: impl Fn(usize) -> f64,
    t: impl Fn(usize, i64) -> f64,
) -> Option<([i64; 2], [f64; 2], f64, usize)> {
    let (mut out, mut out_tc) = (cell, tc);
    let mut last = f64::NEG_INFINITY;
    let mut advanced = 0usize;
    for a in 0..2 {
        if inc[a] == 0 {
            continue;
        }
        let (c, t_c, t_before) =
            first_after(cell[a], stop[a], inc[a], tc[a], tau, guess(a), |c| t(a, c))?;
        if c != cell[a] {
            if t_before > last {
                last = t_before;
            }
            advanced += (c - cell[a]).unsigned_abs() as usize;
        }
        out[a] = c;
        out_tc[a] = t_c;
    }
    Some((out, out_tc, last, advanced))
}

/// The search both walks' `advance_past` make along one axis: the first cell index `c` from
/// `from` towards `stop` (one step `inc = ±1` at a time) whose exit crossing `t(c)` is `> tau`,
/// with `t(c)` and `t(c − inc)` (`−∞` when `c = from`); `None` if even `t(stop) ≤ tau`.
/// `t_from` is `t(from)`, `guess` any estimate of `c` (a NaN or one out of range is clamped).
///
/// The crossings must be non-decreasing in the index along the motion (a correctly rounded,
/// monotone expression of the index): then the answer is found from the estimate by exact
/// comparisons only, each of the values returned being one `t` the caller would compute.
/// Costs two evaluations of `t` when the estimate is right, one more per cell it is off by;
/// none when `t_from > tau`.
#[inline(always)]
fn first_after(
    from: i64,
    stop: i64,
    inc: i64,
    t_from: f64,
    tau: f64,
    guess: f64,
    t: impl Fn(i64) -> f64,
) -> Option<(i64, f64, f64)> {
    if t_from > tau {
        return Some((from, t_from, f64::NEG_INFINITY));
    }
    if from == stop {
        return None;
    }
    // t(from) ≤ tau: the answer lies in (from, stop]
    let (lo, hi) = if inc > 0 {
        (from + 1, stop)
    } else {
        (stop, from - 1)
    };
    let mut c = if guess >= hi as f64 {
        hi
    } else if guess >= lo as f64 {
        guess as i64
    } else {
        lo
    };
    let mut t_c = t(c);
    while t_c <= tau {
        if c == stop {
            return None;
        }
        c += inc;
        t_c = t(c);
    }
    // t(c) > tau; step back while the previous crossing is after tau too
    loop {
        let b = c - inc;
        if b == from {
            return Some((c, t_c, t_from));
        }
        let t_b = t(b);
        if t_b <= tau {
            return Some((c, t_c, t_b));
        }
        c = b;
        t_c = t_b;
    }
}

impl Iterator for Dda2 {
    type Item = Dda2Step;

    #[inline]
    fn next(&mut self) -> Option<Dda2Step> {
        if self.done || self.steps_left == 0 {
            self.done = true;
            return None;
        }
        self.steps_left -= 1;
        let tc = self.tc;
        let t_next = tc[0].min(tc[1]);
        let t_exit = t_next.min(self.t_end).max(self.t);
        let step = Dda2Step {
            cell: self.cell,
            t_enter: self.t,
            t_exit,
        };
        if t_next >= self.t_end {
            self.done = true;
            return Some(step);
        }
        // advance every axis whose face is crossed at t_next (both at a corner)
        for a in 0..2 {
            if tc[a] <= t_next {
                if self.d[a] > 0.0 {
                    if self.cell[a] + 1 >= self.grid.dims[a] {
                        self.done = true;
                    } else {
                        self.cell[a] += 1;
                    }
                } else if self.cell[a] == 0 {
                    self.done = true;
                } else {
                    self.cell[a] -= 1;
                }
                self.tc[a] = self.crossing(a);
            }
        }
        self.t = t_exit;
        Some(step)
    }
}

/// The fast traversal: the cells crossed by a ray, like [`Dda2`] (the reference walk), with
/// crossing times computed without division (one add and one multiply each, from precomputed
/// reciprocals), within the bound below of [`Dda2`]'s: the walk of hot loops, the fog kernel
/// ([`crate::fog::kernel`], behind [`crate::fog::Exact`]) and its callers.
///
/// The ray is taken in the grid's cell units, `pl = (p − min)/h`, `dl = d/h` (the same
/// expressions, so the same bits, as a caller that evaluates cell-local coordinates
/// `pl − index + dl·t`). Per moving axis it precomputes `inv = 1/dl`, a face offset
/// `off = 1 − pl` (`d > 0`) or `−pl` (`d < 0`) and a step `±1` (Amanatides–Woo); the ray
/// leaves cell `i` along that axis at `t = (i + off)·inv` — one add and one multiply, always
/// recomputed from the index (never accumulated, so no drift). The same expression gives the
/// clipped range's entry (`i = −1` or `n`) and exit (`i = n − 1` or `0`), so a ray leaving
/// through a face ends exactly at that face's crossing and the steps tile `[t_enter, t_exit]`
/// exactly — which also makes the exit from the grid a case of the range's end (the last
/// cell's exit face is crossed at the clip's own exit time), so one test ends the walk. The
/// axis choice is branch-free: both axes' next crossings are computed and selected; only the
/// end of the range (and the step bound) branch.
///
/// Conventions and edge cases are [`Dda2`]'s (module documentation): half-open cells, a
/// `±0.0` component never steps (and the ray's position on that axis is tested against the
/// half-open box in world coordinates exactly as [`CellGrid2::clip`] does), a corner steps both
/// axes at once, `t1 = ∞` ends at the grid's exit, a zero-length or empty range yields nothing,
/// at most `n0 + n1 + 1` steps. One difference: a component with `|d/h|` so small that its
/// reciprocal overflows (`|d/h| < 2⁻¹⁰²⁴`) is treated as zero — the ray moves less than
/// `2⁻¹⁰²⁴·|t|` cells along it.
///
/// **Error bound.** Let `x = i + off` be the exact face offset in cell units of the crossing
/// `t* = x/dl` of the ray `(pl, dl)` as stored. The computed `fl(fl(i + fl(f − pl))·fl(1/dl))`
/// (`f ∈ {0, 1}`) differs from `t*` by at most `3.01·ε·|t*| + 2.01·ε·(|pl| + 1)/|dl|`
/// (`ε = 2⁻⁵³`; the second term is the rounding of `f − pl` and of `i + (f − pl)`, the
/// first of `1/dl` and of the product) — the same form as [`Dda2`]'s `ε·(|p| + |t·d|)/|d|`.
/// Against [`Dda2`] on the same world ray, a crossing time differs by at most
/// `8·ε·(|t| + (|pl| + |pl + dl·t| + 1)/|dl|)` (both iterators' errors, and the rounding of
/// `pl`, `dl` from world units; tested on random rays in tests/grid_dda2.rs). The cells are the
/// same, in the same order, except where two crossing times lie within that bound of each
/// other (a ray through, or within rounding of, a cell corner): there one iterator may visit a
/// diagonal neighbour for a parameter length within the bound that the other skips.
#[derive(Clone, Debug)]
pub struct Dda2Fast {
    cell: [i64; 2],
    inc: [i64; 2],
    stop: [i64; 2],
    off: [f64; 2],
    inv: [f64; 2],
    /// `d/h` per moving axis: only for estimates.
    dl: [f64; 2],
    t: f64,
    t_end: f64,
    tc: [f64; 2],
    steps_left: usize,
    done: bool,
}

impl Dda2Fast {
    /// Starts a traversal; see [`CellGrid2::traverse_fast`].
    pub fn new(grid: CellGrid2, p: [f64; 2], d: [f64; 2], t0: f64, t1: f64) -> Dda2Fast {
        let mut it = Dda2Fast {
            cell: [0, 0],
            inc: [0, 0],
            stop: [0, 0],
            off: [f64::INFINITY; 2],
            inv: [1.0; 2],
            dl: [0.0; 2],
            t: 0.0,
            t_end: 0.0,
            tc: [f64::INFINITY; 2],
            steps_left: grid.dims[0].saturating_add(grid.dims[1]).saturating_add(1),
            done: true,
        };
        let valid = grid.accepts(p, d) && grid.dims.iter().all(|&n| n > 0 && n < (1 << 52));
        if !valid || !(t0 <= t1) {
            return it;
        }
        let mut lo = t0;
        let mut hi = t1;
        let mut lo_axis = None;
        for a in 0..2 {
            let n = grid.dims[a] as i64;
            let pl = (p[a] - grid.min[a]) / grid.cell[a];
            let dl = d[a] / grid.cell[a];
            let inv = 1.0 / dl;
            if d[a] == 0.0 || !inv.is_finite() {
                // never moves along a: inside the half-open slab or nowhere (as `clip`)
                if !(p[a] >= grid.min[a] && p[a] < grid.max(a)) {
                    return it;
                }
                continue;
            }
            let (inc, stop, off, before, last) = if dl > 0.0 {
                (1, n - 1, 1.0 - pl, -1, n - 1)
            } else {
                (-1, 0, -pl, n, 0)
            };
            it.inc[a] = inc;
            it.stop[a] = stop;
            it.off[a] = off;
            it.inv[a] = inv;
            it.dl[a] = dl;
            let near = (before as f64 + off) * inv;
            let far = (last as f64 + off) * inv;
            if near > lo {
                lo = near;
                lo_axis = Some(a);
            }
            if far < hi {
                hi = far;
            }
        }
        if !(lo < hi && lo.is_finite()) {
            return it;
        }
        // the entry cell as `Dda2::new` finds it (written again in i64 here: sharing one
        // function measured 3–5 % slower on the equal-error bench, this being per ray)
        for a in 0..2 {
            let n = grid.dims[a] as i64;
            it.cell[a] = if lo_axis == Some(a) {
                // entered through this axis' slab face: exactly the boundary cell
                if it.inc[a] > 0 {
                    0
                } else {
                    n - 1
                }
            } else {
                let x = p[a] + d[a] * lo;
                let u = ((x - grid.min[a]) / grid.cell[a]).floor();
                if u >= 0.0 {
                    (u.min((n - 1) as f64)) as i64
                } else {
                    0
                }
            };
            if it.inc[a] != 0 {
                it.tc[a] = (it.cell[a] as f64 + it.off[a]) * it.inv[a];
            }
        }
        it.t = lo;
        it.t_end = hi;
        it.done = false;
        it
    }
}

impl Dda2Fast {
    /// The direction the walk moves along axis `a`: `1`, `-1`, or `0` (never steps along it).
    #[inline(always)]
    pub fn direction(&self, a: usize) -> i64 {
        self.inc[a]
    }

    /// The parameter at which the ray leaves cell `index` along axis `a` in its direction of
    /// motion, `(index + off)·inv` — the expression every step evaluates, so the same bits as
    /// the crossing the walk reports there; `+∞` along an axis it never moves along.
    #[inline(always)]
    pub fn exit_crossing(&self, a: usize, index: i64) -> f64 {
        if self.inc[a] == 0 {
            f64::INFINITY
        } else {
            (index as f64 + self.off[a]) * self.inv[a]
        }
    }

    /// Skips, exactly, the steps the walk would yield while their exit crossing is `≤ tau`: the
    /// walk is left in the state [`Iterator::next`] would have reached after yielding them (the
    /// same cell, crossing times and entry parameter, bit for bit), or ended if one of them
    /// would have been its last. Does nothing when the next step leaves after `tau` (or `tau`
    /// is NaN). O(1) plus a few comparisons, whatever the number of steps skipped. Inlined, so
    /// that a walk it is called on can stay in registers.
    ///
    /// Why it is exact: a step crosses every pending face crossing equal to the smallest one,
    /// so the walk consumes each axis' (non-decreasing) crossing sequence in time order; after
    /// every crossing `≤ tau` is consumed, axis `a` stands at the first index whose crossing
    /// exceeds `tau` (`first_after`), its entry parameter is the running maximum of the
    /// consumed crossings, and the walk has ended iff one of them reached the range's end (the
    /// last cell's exit is at least the end: [`Dda2Fast`]'s documentation).
    #[inline(always)]
    pub fn advance_past(&mut self, tau: f64) {
        let t_next = if self.tc[1] < self.tc[0] {
            self.tc[1]
        } else {
            self.tc[0]
        };
        if self.done || !(t_next <= tau) {
            return;
        }
        // (c + off)·inv > tau ⇔ c > tau·dl − off (inc = 1) or c < tau·dl − off (inc = −1)
        let guess = |a: usize| {
            let x = tau * self.dl[a] - self.off[a];
            if self.inc[a] > 0 {
                x.floor() + 1.0
            } else {
                x.ceil() - 1.0
            }
        };
        let Some((cell, tc, last, advanced)) = advance_axes(
            self.cell,
            self.inc,
            self.stop,
            self.tc,
            tau,
            guess,
            |a, c| self.exit_crossing(a, c),
        ) else {
            self.done = true;
            return;
        };
        let t = if last > self.t { last } else { self.t };
        if t >= self.t_end {
            self.done = true;
            return;
        }
        // each step advances at least one axis, so `steps_left` (n0 + n1 + 1 at the start)
        // never reaches 0 before the walk's natural end, with or without skips
        self.steps_left = self.steps_left.saturating_sub(advanced).max(1);
        self.cell = cell;
        self.t = t;
        self.tc = tc;
    }

    /// Whether the walk has ended (the next [`Iterator::next`] yields nothing).
    #[inline]
    pub fn is_done(&self) -> bool {
        self.done
    }
}

impl CellGrid2 {
    /// The cells crossed by `p + t·d` for `t ∈ [t0, t1]`, in order, by the division-free
    /// [`Dda2Fast`] (crossing times within its documented bound of [`Self::traverse`]'s).
    pub fn traverse_fast(&self, p: [f64; 2], d: [f64; 2], t0: f64, t1: f64) -> Dda2Fast {
        Dda2Fast::new(*self, p, d, t0, t1)
    }
}

impl Iterator for Dda2Fast {
    type Item = Dda2Step;

    #[inline]
    fn next(&mut self) -> Option<Dda2Step> {
        if self.done {
            return None;
        }
        let [tc0, tc1] = self.tc;
        // plain comparisons, not f64::min/max: no operand is NaN here (crossing times are
        // finite or +∞, the range finite), and they compile to single min/max instructions
        let t_next = if tc1 < tc0 { tc1 } else { tc0 };
        let t_exit = if self.t_end < t_next {
            self.t_end
        } else {
            t_next
        };
        let t_exit = if t_exit < self.t { self.t } else { t_exit };
        let step = Dda2Step {
            cell: [self.cell[0] as usize, self.cell[1] as usize],
            t_enter: self.t,
            t_exit,
        };
        self.t = t_exit;
        self.steps_left -= 1;
        let s0 = tc0 <= t_next;
        let s1 = tc1 <= t_next;
        // Leaving the grid needs no test of its own: the last cell's exit face along an axis is
        // crossed at `(stop + off)·inv`, the same expression (so the same bits) as that axis'
        // grid exit in `new`, and `t_end` is at most that — so `t_next ≥ t_end` there.
        debug_assert!(
            !((s0 & (self.cell[0] == self.stop[0])) | (s1 & (self.cell[1] == self.stop[1])))
                || t_next >= self.t_end,
            "the grid's exit is the range's end"
        );
        if (t_next >= self.t_end) | (self.steps_left == 0) {
            self.done = true;
            return Some(step);
        }
        // advance every axis whose face is crossed at t_next (both at a corner), by selects
        let c0 = self.cell[0] + (self.inc[0] & -(s0 as i64));
        let c1 = self.cell[1] + (self.inc[1] & -(s1 as i64));
        let n0 = (c0 as f64 + self.off[0]) * self.inv[0];
        let n1 = (c1 as f64 + self.off[1]) * self.inv[1];
        self.cell = [c0, c1];
        self.tc = [if s0 { n0 } else { tc0 }, if s1 { n1 } else { tc1 }];
        Some(step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(n: usize) -> CellGrid2 {
        CellGrid2 {
            min: [0.0, 0.0],
            cell: [1.0, 1.0],
            dims: [n, n],
        }
    }

    #[test]
    fn diagonal_through_corners_steps_both_axes() {
        let v: Vec<_> = unit(3)
            .traverse([0.0, 0.0], [1.0, 1.0], 0.0, f64::INFINITY)
            .collect();
        let cells: Vec<_> = v.iter().map(|s| s.cell).collect();
        assert_eq!(cells, vec![[0, 0], [1, 1], [2, 2]]);
        assert_eq!(v[2].t_exit, 3.0);
    }

    #[test]
    fn negative_zero_component_does_not_step() {
        let v: Vec<_> = unit(4)
            .traverse([0.5, 2.0], [1.0, -0.0], 0.0, 10.0)
            .collect();
        assert_eq!(v.len(), 4);
        assert!(v.iter().all(|s| s.cell[1] == 2));
    }

    #[test]
    fn crossing_estimate_is_within_three_ulps_of_the_crossing() {
        // (f − p)·fl(1/d) against fl((f − p)/d): two roundings against one, so at most
        // (1 + ε)² / (1 − ε) − 1 < 3ε relative
        let mut rng = crate::num::rng::Lcg(3);
        let grid = CellGrid2 {
            min: [-3.0, 1.5],
            cell: [0.25, 2.0],
            dims: [40, 17],
        };
        for _ in 0..2000 {
            let p = [rng.range(-20.0, 20.0), rng.range(-20.0, 40.0)];
            let d = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
            let w = grid.traverse(p, d, 0.0, f64::INFINITY);
            for a in 0..2 {
                for i in [0, 1, 7, 16] {
                    let (e, t) = (w.crossing_estimate(a, i), w.crossing_at(a, i));
                    assert!(
                        (e - t).abs() <= 3.0 * f64::EPSILON / 2.0 * t.abs(),
                        "{e} {t}"
                    );
                }
            }
        }
    }
}
