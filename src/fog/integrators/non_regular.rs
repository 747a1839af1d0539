//! Thesis 9.1.3: the non-regular grid built from the deconstructed pyramid (P_det, P_app) with
//! threshold d_ε, and its traversal by larger cells.
//!
//! Definition (a contract, and brume's generalisation of the thesis' Haar construction to any
//! order m): cells are aligned to the fog's origin; the level-j cell `c` covers the
//! `2^{L−j} × 2^{L−j}` finest cells below it. A level-j cell may stand for its finest cells when
//! no *significant* P_det coefficient (`|d| > d_ε`) of any finer level `k > j` has a support
//! (m × m level-k cells) overlapping it; each finest cell takes the coarsest level whose cell
//! qualifies. Inside a level-j cell the density is then `P_app_j`'s spline (one polynomial per
//! level-j cell). For Haar (m = 1) this is exactly the thesis' rule — supports are the cells, and
//! a coarse cell replaces its four children only when all of them can be coarsened — and the cell
//! value is the P_app coefficient. Because qualification is inherited by sub-cells, the levels
//! form a quadtree. With `d_ε = 0` every cell whose finer details are all exactly zero uses the
//! coarser P_app, which equals the full spline there, so the grid integrates to the fogmap's
//! spline up to the decomposition's round trip (and r in zero mode): it equals `exact-layers`.
//!
//! Traversal by larger cells (the thesis' saving): from the finest cell where the ray enters the
//! grid, each step crosses one whole larger cell — its exit parameter from the larger cell's
//! faces, the next cell found across the exit face (both axes at a corner) from the finest grid's
//! crossing parameters — and integrates it once, exactly (polynomial × exponential) or with eq.
//! 8.11's forms per larger cell. The thesis links neighbouring cells in a graph; brume finds the
//! neighbour from the per-finest-cell level map instead (O(1) per step), so a ray costs one step
//! and one integral per larger cell crossed. The intervals are those of the reference walk
//! ([`NonRegular::optical_depth_finest_walk`]: the finest DDA with consecutive finest cells of one
//! larger cell merged — a straight line never re-enters a convex cell), computed with the same
//! crossing formula, so both give the same bits (tests/fog_non_regular.rs; measured speed-up in
//! notes/benchmarks.md).

use crate::error::{Error, Result};
use crate::fog::clip::fog_interval;
use crate::fog::kernel::LayerKernel;
use crate::fog::model::{FogModel, Layer, LayerExtension, Vertical, VerticalForm};
use crate::fog::piece::vertical_integral;
use crate::fog::ray::Ray;
use crate::fog::ray_integrator::{RayIntegrator, TraceStep};
use crate::grid::dda2::CellGrid2;
use crate::num::expint::{piece_integral, MAX_LEN};

/// The non-regular grid and its integrator.
pub struct NonRegular<'a> {
    model: &'a FogModel,
    pub d_eps: f64,
    pub vertical: VerticalForm,
    pub slab: f64,
    levels: usize,
    app: Vec<Layer>,
    /// Each P_app layer's piece grid.
    app_grid: Vec<CellGrid2>,
    /// Finest grid (fog-local), its first cell index, and each finest cell's level.
    fine: CellGrid2,
    first: [i64; 2],
    level_of: Vec<u8>,
}

impl<'a> NonRegular<'a> {
    /// Builds the grid from the `levels`-step deconstruction of the fogmap.
    ///
    /// # Errors
    /// [`Error::Parameter`] for a negative or NaN `d_eps` or `levels` outside 1..=16; those of
    /// [`crate::fog::layers::deconstructed`]; [`Error::Unsupported`] for a grid above 2^26
    /// cells.
    pub fn new(
        model: &'a FogModel,
        levels: usize,
        d_eps: f64,
        vertical: VerticalForm,
        slab: f64,
    ) -> Result<NonRegular<'a>> {
        if !(d_eps >= 0.0) {
            return Err(Error::param("d_eps", "a threshold ≥ 0", d_eps));
        }
        if levels == 0 || levels > 16 {
            return Err(Error::param(
                "levels",
                "1..=16 decomposition levels for the non-regular grid (fog.levels)",
                levels,
            ));
        }
        let (det, app) = crate::fog::layers::deconstructed(model, levels)?;
        let l = levels;
        let finest = &app[l];
        let g = finest.piece_grid();
        let first = match finest.boundary {
            LayerExtension::Periodic => [0, 0],
            LayerExtension::Zero => finest.off,
        };
        let dims = g.dims;
        if dims[0].saturating_mul(dims[1]) > 1 << 26 {
            return Err(Error::Unsupported(
                "non-regular grid larger than 2^26 cells".into(),
            ));
        }
        let periodic = model.boundary == LayerExtension::Periodic;
        // per level k: the level-k cell range covering the fine grid
        let range = |k: usize| -> ([i64; 2], [usize; 2]) {
            let s = (l - k) as u32;
            let lo = [first[0].div_euclid(1 << s), first[1].div_euclid(1 << s)];
            let hi = [
                (first[0] + dims[0] as i64 - 1).div_euclid(1 << s),
                (first[1] + dims[1] as i64 - 1).div_euclid(1 << s),
            ];
            (
                lo,
                [(hi[0] - lo[0] + 1) as usize, (hi[1] - lo[1] + 1) as usize],
            )
        };
        // u[j][cell]: some significant P_det_k, k > j, overlaps the level-j cell
        let mut u: Vec<Vec<bool>> = (0..=l)
            .map(|k| vec![false; range(k).1[0] * range(k).1[1]])
            .collect();
        for j in (0..l).rev() {
            let k = j + 1;
            let (klo, kn) = range(k);
            // S_k: significant P_det_k supports, marked on level-k cells
            let mut s = vec![false; kn[0] * kn[1]];
            let d = &det[k];
            let m = model.order as i64;
            for a in 0..d.rows {
                for b in 0..d.cols {
                    if !(d.coefs[a * d.cols + b].abs() > d_eps) {
                        continue;
                    }
                    for dz in 0..m {
                        for dx in 0..m {
                            let (mut cx, mut cz) =
                                (b as i64 + d.off[0] + dx, a as i64 + d.off[1] + dz);
                            if periodic {
                                cx = cx.rem_euclid(d.cols as i64);
                                cz = cz.rem_euclid(d.rows as i64);
                            }
                            let (ix, iz) = (cx - klo[0], cz - klo[1]);
                            if ix >= 0 && iz >= 0 && (ix as usize) < kn[0] && (iz as usize) < kn[1]
                            {
                                s[iz as usize * kn[0] + ix as usize] = true;
                            }
                        }
                    }
                }
            }
            let (jlo, jn) = range(j);
            let mut uj = vec![false; jn[0] * jn[1]];
            for iz in 0..kn[1] {
                for ix in 0..kn[0] {
                    let c = iz * kn[0] + ix;
                    if s[c] || u[k][c] {
                        let (px, pz) = (
                            (ix as i64 + klo[0]).div_euclid(2) - jlo[0],
                            (iz as i64 + klo[1]).div_euclid(2) - jlo[1],
                        );
                        uj[pz as usize * jn[0] + px as usize] = true;
                    }
                }
            }
            u[j] = uj;
        }
        let mut level_of = vec![l as u8; dims[0] * dims[1]];
        for fz in 0..dims[1] {
            for fx in 0..dims[0] {
                let (gx, gz) = (first[0] + fx as i64, first[1] + fz as i64);
                for j in 0..=l {
                    let (lo, n) = range(j);
                    let s = (l - j) as u32;
                    let (cx, cz) = (gx.div_euclid(1 << s) - lo[0], gz.div_euclid(1 << s) - lo[1]);
                    if !u[j][cz as usize * n[0] + cx as usize] {
                        level_of[fz * dims[0] + fx] = j as u8;
                        break;
                    }
                }
            }
        }
        Ok(NonRegular {
            model,
            d_eps,
            vertical,
            slab,
            levels,
            app_grid: app.iter().map(Layer::piece_grid).collect(),
            app,
            fine: g,
            first,
            level_of,
        })
    }

    /// The level used at fog-local world position `(x, z)` (half-open cells), `None` outside
    /// the grid.
    pub fn level_at(&self, x: f64, z: f64) -> Option<usize> {
        let u = ((x - self.fine.min[0]) / self.fine.cell[0]).floor();
        let v = ((z - self.fine.min[1]) / self.fine.cell[1]).floor();
        if !(u >= 0.0 && v >= 0.0 && u < self.fine.dims[0] as f64 && v < self.fine.dims[1] as f64) {
            return None;
        }
        Some(self.level_of[v as usize * self.fine.dims[0] + u as usize] as usize)
    }

    /// Number of finest cells per level (index = level), a measure of the grid's coarsening.
    pub fn cells_per_level(&self) -> Vec<usize> {
        let mut v = vec![0; self.levels + 1];
        for &j in &self.level_of {
            v[j as usize] += 1;
        }
        v
    }
}

impl NonRegular<'_> {
    /// The level of finest cell `c` and the index of its larger cell at that level (in level
    /// cells from the fog's origin).
    #[inline]
    fn block_of(&self, c: [usize; 2]) -> (usize, [i64; 2]) {
        let j = self.level_of[c[1] * self.fine.dims[0] + c[0]] as usize;
        let s = (self.levels - j) as u32;
        (
            j,
            [
                (self.first[0] + c[0] as i64).div_euclid(1 << s),
                (self.first[1] + c[1] as i64).div_euclid(1 << s),
            ],
        )
    }

    /// Crossing parameter of the finest grid's face `k` along axis `a` (the DDA's formula, so
    /// block exits are bit-identical to the finest walk's).
    #[inline]
    fn face_t(&self, a: usize, k: i64, p: [f64; 2], d: [f64; 2]) -> f64 {
        (self.fine.min[a] + k as f64 * self.fine.cell[a] - p[a]) / d[a]
    }

    /// The larger-cell traversal of 9.1.3: from the cell where the ray enters the grid (found by
    /// the finest DDA's first step), each step jumps a whole larger cell — exit parameter from
    /// the block's faces, next finest cell across the exit face (both axes at a corner), its
    /// position along the face from the same crossing parameters the finest DDA compares — so
    /// the intervals are those of the finest walk merged, with one step per larger cell instead
    /// of one per finest cell. Calls `visit(level, block, t_enter, t_exit)`. Bounded by the
    /// number of finest cells a line can cross.
    fn walk_blocks(
        &self,
        p: [f64; 2],
        d: [f64; 2],
        t0: f64,
        t1: f64,
        mut visit: impl FnMut(usize, [i64; 2], f64, f64),
    ) {
        let g = &self.fine;
        let Some((_, t_end, _)) = g.clip(p, d, t0, t1) else {
            return;
        };
        let Some(first) = g.traverse(p, d, t0, t1).next() else {
            return;
        };
        let dims = [g.dims[0] as i64, g.dims[1] as i64];
        let mut c = [first.cell[0] as i64, first.cell[1] as i64];
        let mut t = first.t_enter;
        for _ in 0..g.dims[0] + g.dims[1] + 1 {
            let (j, blk) = self.block_of([c[0] as usize, c[1] as usize]);
            let size = 1i64 << (self.levels - j);
            let mut lo = [0i64; 2];
            let mut hi = [0i64; 2];
            let mut tc = [f64::INFINITY; 2];
            for a in 0..2 {
                lo[a] = (blk[a] * size - self.first[a]).max(0);
                hi[a] = (blk[a] * size - self.first[a] + size - 1).min(dims[a] - 1);
                if d[a] > 0.0 {
                    tc[a] = self.face_t(a, hi[a] + 1, p, d);
                } else if d[a] < 0.0 {
                    tc[a] = self.face_t(a, lo[a], p, d);
                }
            }
            let t_next = tc[0].min(tc[1]);
            let t_exit = t_next.min(t_end).max(t);
            visit(j, blk, t, t_exit);
            if t_next >= t_end {
                return;
            }
            let mut stepped = [false; 2];
            for a in 0..2 {
                if tc[a] <= t_next {
                    stepped[a] = true;
                    c[a] = if d[a] > 0.0 { hi[a] + 1 } else { lo[a] - 1 };
                    if c[a] < 0 || c[a] >= dims[a] {
                        return;
                    }
                }
            }
            for b in 0..2 {
                if stepped[b] || d[b] == 0.0 {
                    continue;
                }
                // the finest cell along b at t_next, as the finest DDA would hold it
                let x = p[b] + d[b] * t_next;
                let mut k = (((x - g.min[b]) / g.cell[b]).floor() as i64).clamp(lo[b], hi[b]);
                if d[b] > 0.0 {
                    while k < hi[b] && self.face_t(b, k + 1, p, d) <= t_next {
                        k += 1;
                    }
                    while k > lo[b] && self.face_t(b, k, p, d) > t_next {
                        k -= 1;
                    }
                } else {
                    while k > lo[b] && self.face_t(b, k, p, d) <= t_next {
                        k -= 1;
                    }
                    while k < hi[b] && self.face_t(b, k + 1, p, d) > t_next {
                        k += 1;
                    }
                }
                c[b] = k;
            }
            t = t_exit;
        }
    }

    /// Integrates `ray` larger cell by larger cell, calling
    /// `visit(level, cell index at that level, t_enter, t_exit, integral)`; returns the sum.
    fn accumulate(
        &self,
        ray: &Ray,
        finest: bool,
        mut visit: impl FnMut(usize, [i64; 2], f64, f64, f64),
    ) -> f64 {
        let m = self.model;
        let Some((t0, t1)) = fog_interval(m, ray, self.slab) else {
            return 0.0;
        };
        let p = [ray.origin.x - m.origin[0], ray.origin.z - m.origin[1]];
        let d = [ray.dir.x, ray.dir.z];
        let flat = Vertical {
            gamma: 1.0,
            lambda: 0.0,
            fog_y: m.vertical.fog_y,
        };
        // ρ^Y's exponent along the ray, split where it crosses fog_y (as the exact kernel does)
        let v = &m.vertical;
        let va = v.along(ray.origin.y, ray.dir.y);
        let t_split = va.t_split;
        let expo = |t: f64| va.exponent(t);
        let mut q = [0.0; MAX_LEN];
        // one larger cell: a single polynomial piece of P_app_j, integrated directly (no DDA)
        let mut integrate = |j: usize, blk: [i64; 2], a: f64, b: f64| -> f64 {
            let layer = &self.app[j];
            let g = &self.app_grid[j];
            if !b.is_finite() {
                // the ray stops moving horizontally: the general path handles the infinite piece
                let noop = |_: [usize; 2], _: f64, _: f64, _: f64| {};
                let vv = if self.vertical == VerticalForm::Exact {
                    v
                } else {
                    &flat
                };
                return LayerKernel::new(layer, vv, m.origin).range(ray, a, b, noop);
            }
            let c = match layer.boundary {
                LayerExtension::Zero => [blk[0] - layer.off[0], blk[1] - layer.off[1]],
                LayerExtension::Periodic => blk,
            };
            if c[0] < 0 || c[1] < 0 || c[0] >= g.dims[0] as i64 || c[1] >= g.dims[1] as i64 {
                return 0.0;
            }
            let cell = [c[0] as usize, c[1] as usize];
            let local = |t: f64| -> [f64; 2] {
                [
                    (p[0] + d[0] * t - g.min[0]) / g.cell[0] - c[0] as f64,
                    (p[1] + d[1] * t - g.min[1]) / g.cell[1] - c[1] as f64,
                ]
            };
            let mut piece = |sa: f64, sb: f64, exact: bool| -> f64 {
                let n = layer.segment_poly(cell, local(sa), local(sb), &mut q);
                if exact {
                    piece_integral(&q[..n], sb - sa, expo(sa), expo(sb))
                } else {
                    piece_integral(&q[..n], sb - sa, 0.0, 0.0)
                }
            };
            let exact = self.vertical == VerticalForm::Exact;
            let x = if t_split > a && t_split < b {
                piece(a, t_split, exact) + piece(t_split, b, exact)
            } else {
                piece(a, b, exact)
            };
            match self.vertical {
                VerticalForm::Exact => x,
                form => {
                    if x == 0.0 {
                        x
                    } else {
                        let y = vertical_integral(v, ray, a, b);
                        if form == VerticalForm::Stated {
                            x * y
                        } else {
                            x * y / (b - a)
                        }
                    }
                }
            }
        };
        let mut sum = 0.0;
        if !finest {
            self.walk_blocks(p, d, t0, t1, |j, blk, ta, tb| {
                let v = integrate(j, blk, ta, tb);
                visit(j, blk, ta, tb, v);
                sum += v;
            });
            return sum;
        }
        // reference walk: every finest cell, consecutive cells of one larger cell merged
        let mut cur: Option<(usize, [i64; 2], f64, f64)> = None;
        for step in self.fine.traverse(p, d, t0, t1) {
            let (j, blk) = self.block_of(step.cell);
            match cur {
                Some((cj, cb, ta, _)) if cj == j && cb == blk => {
                    cur = Some((cj, cb, ta, step.t_exit))
                }
                _ => {
                    if let Some((cj, cb, ta, tb)) = cur {
                        let v = integrate(cj, cb, ta, tb);
                        visit(cj, cb, ta, tb, v);
                        sum += v;
                    }
                    cur = Some((j, blk, step.t_enter, step.t_exit));
                }
            }
        }
        if let Some((cj, cb, ta, tb)) = cur {
            let v = integrate(cj, cb, ta, tb);
            visit(cj, cb, ta, tb, v);
            sum += v;
        }
        sum
    }

    /// The same optical depth by the reference walk over every finest cell (consecutive cells of
    /// one larger cell merged before integrating): the form before the larger-cell traversal,
    /// kept for tests and benches; equal to [`RayIntegrator::optical_depth`] (the same
    /// intervals, bit for bit on the tested rays).
    pub fn optical_depth_finest_walk(&self, ray: &Ray) -> f64 {
        self.accumulate(ray, true, |_, _, _, _, _| {})
    }

    /// The integration step by step (`fog trace`): one entry per larger cell crossed (its level,
    /// its index in that level's cells from the fog's origin, entry and exit parameters, its
    /// integral of P_app's spline and the running sum — whose last value is
    /// [`RayIntegrator::optical_depth`] bit for bit).
    fn trace_steps(&self, ray: &Ray) -> Vec<TraceStep> {
        let mut out = Vec::new();
        let mut run = 0.0;
        self.accumulate(ray, false, |j, cell, ta, tb, v| {
            run += v;
            out.push(TraceStep::new(
                self.app[j].name.clone(),
                j,
                cell,
                (ta, tb),
                v,
                run,
            ));
        });
        out
    }
}

impl RayIntegrator for NonRegular<'_> {
    fn name(&self) -> &str {
        "non-regular"
    }
    fn optical_depth(&self, ray: &Ray) -> f64 {
        self.accumulate(ray, false, |_, _, _, _, _| {})
    }
    fn trace(&self, ray: &Ray) -> Vec<TraceStep> {
        self.trace_steps(ray)
    }
}
