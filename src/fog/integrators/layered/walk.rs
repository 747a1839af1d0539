//! Algorithm 9's walk ([`Layered::walk`], [`Layered::walk_in`]): the cells chosen in f64,
//! their integrals in arithmetic `R`.

use super::cell_functions::{for_each_cell_function, piece_cell};
use super::{Layered, PatchEval};
use crate::fog::clip::fog_interval;
use crate::fog::model::VerticalForm;
use crate::fog::piece::infinite_piece;
use crate::fog::ray::Ray;
use crate::num::exp_affine::exp_affine_integral_in;
use crate::num::expint::{piece_integral, MAX_LEN};
use crate::real::Real;

impl<'a> Layered<'a> {
    /// The optical depth, calling `visit` for every (level, cell, t_enter, t_exit, integral).
    /// This is [`Layered::walk_in::<f64>`](Layered::walk_in).
    pub fn walk(&self, ray: &Ray, visit: impl FnMut(usize, [i64; 2], f64, f64, f64)) -> f64 {
        self.walk_in::<f64>(ray, visit)
    }

    /// The optical depth computed in arithmetic `R` (see [`crate::real`]). With `R = f64` this
    /// *is* the oracle's traversal ([`Layered::walk`]); with [`crate::real::Gpu32`] it is what a
    /// shader running Algorithm 9 in f32 computes, with or without fused multiply-add and fast
    /// `exp`/`rcp`/division:
    /// - in `R`: the ray's origin relative to the fog and its direction (rounded once), each
    ///   cell's entry and exit parameters (the DDA's crossing times `(min + i·h − p)/d`,
    ///   recomputed in `R` from the cell index as the DDA computes them), the unit
    ///   coordinates `(p + d·t)/h − cell` of the entry and exit points, the segment's length
    ///   in cell units (`sqrt`), the clamp, the coefficients (rounded to `R` at each fetch), the
    ///   sum `Σ c·patch` (as `mad`), the scale to world units, the vertical factor of eq. 8.11
    ///   (its `exp` and divisions) and the running optical depth;
    /// - not in `R`: the choice of cells (the DDA's cell sequence and the fog's box ∩ slab are
    ///   computed in f64; the range's end is rounded to `R`), the patch table's texel snapping (done in f64 on the `R`-rounded
    ///   coordinates; the texel is the stored f32 value), and [`PatchEval::Exact`]'s polynomial
    ///   integrals (an oracle form, not a GPU method: computed in f64, its cell value rounded
    ///   to `R`).
    ///
    /// `visit` receives the `R` values converted to f64 (exactly). Storage precision (f16
    /// tables, coefficients) is separate: round the table ([`crate::patch::PatchTable::rounded`])
    /// and the layers' coefficients ([`crate::io::Dtype::round`]) before building.
    ///
    /// Error of the f32 runs against the f64 one: each cell's value carries a relative error of
    /// a few f32 ulps plus the table-snapping changes where an `R`-rounded coordinate crosses a
    /// snapping boundary (a whole texel step, first order in the table's `1/n`); measured, not
    /// bounded a priori — that measurement is `brume budget`.
    pub fn walk_in<R: Real>(
        &self,
        ray: &Ray,
        visit: impl FnMut(usize, [i64; 2], f64, f64, f64),
    ) -> f64 {
        self.walk_impl::<R>(ray, visit, false)
    }

    /// [`Layered::walk_in`]; with `jump` (only for `R = f64` and a `visit` that ignores its
    /// arguments: skipped cells are not visited) the walk also jumps over empty blocks of the
    /// levels' occupancy (module documentation, "Skipping").
    pub(super) fn walk_impl<R: Real>(
        &self,
        ray: &Ray,
        mut visit: impl FnMut(usize, [i64; 2], f64, f64, f64),
        jump: bool,
    ) -> f64 {
        let m = self.model;
        let Some((t0, t1)) = fog_interval(m, ray, self.slab) else {
            return 0.0;
        };
        let v = &m.vertical;
        let r = R::from_f64;
        // the traversal (cell choice) in f64
        let p = [ray.origin.x - m.origin[0], ray.origin.z - m.origin[1]];
        let d = [ray.dir.x, ray.dir.z];
        let va = v.along(ray.origin.y, ray.dir.y);
        let (y0r, dy, t_split) = (va.y0r, va.dy, va.t_split);
        let expo = |t: f64| va.exponent(t);
        // the same quantities in R (for R = f64 the very same values)
        let pr = [
            r(ray.origin.x) - r(m.origin[0]),
            r(ray.origin.z) - r(m.origin[1]),
        ];
        let dr = [r(ray.dir.x), r(ray.dir.z)];
        let y0r_r = r(ray.origin.y) - r(v.fog_y);
        let dy_r = r(dy);
        let lambda = r(v.lambda);
        let t_split_r = if dy_r != R::zero() {
            -y0r_r / dy_r
        } else {
            r(f64::NAN)
        };
        let expo_r = |t: R| -> R {
            if lambda == R::zero() || t == t_split_r {
                R::zero()
            } else {
                -lambda * dy_r.mad(t, y0r_r).abs()
            }
        };
        // ∫ρ^Y dt over [a, b] (closed form, split at fog_y)
        let int_y = |a: R, b: R| -> R {
            if t_split_r > a && t_split_r < b {
                exp_affine_integral_in(t_split_r - a, expo_r(a), R::zero())
                    + exp_affine_integral_in(b - t_split_r, R::zero(), expo_r(b))
            } else {
                exp_affine_integral_in(b - a, expo_r(a), expo_r(b))
            }
        };
        let mut q = [0.0; MAX_LEN];
        let mut total = R::zero();
        for g in &self.levels {
            let tl = match self.culling {
                Some(c) => t1.min(c.d_max(g.level)),
                None => t1,
            };
            if !(tl > t0) {
                continue;
            }
            let h = r(g.h);
            // the crossing times in R, recomputed from each step's cell index exactly as the
            // DDA does (face = min + (i + 1)·h, t = (face − p)/d; never accumulated), so that
            // for R = f64 they are the DDA's own values
            let Some((t_lo, t_end, _)) = g.grid.clip(p, d, t0, tl) else {
                continue;
            };
            let occ = if self.skip { g.occ.as_ref() } else { None };
            // an empty cell within this range integrates to +0 exactly (module documentation)
            let zero_ok = |ta: f64, tb: f64| {
                ta.abs() <= 1e140
                    && tb.abs() <= 1e140
                    && (self.vertical != VerticalForm::Exact
                        || (expo(ta) >= -1e300 && expo(tb) >= -1e300))
            };
            let jump = jump && occ.is_some() && zero_ok(t_lo, t_end);
            if jump && occ.is_some_and(|o| o.bbox().is_none()) {
                // no cell of the level holds a non-zero coefficient
                continue;
            }
            // where ρ^Y underflows, every cell adds ±0 (module documentation, "Skipping")
            let window = jump
                && self.underflow
                && v.lambda * (va.y0r.abs() + va.dy.abs() * t_lo.abs().max(t_end.abs())) < 1e300;
            let (u_lo, u_hi) = if window {
                va.underflow_window()
            } else {
                (f64::NEG_INFINITY, f64::INFINITY)
            };
            if t_end <= u_lo || t_lo >= u_hi {
                continue;
            }
            let dir = d.map(|x| (x > 0.0) as i64 - (x < 0.0) as i64);
            let mut after_occupied = false;
            let t_end_r = r(t_end);
            let grid_min = [r(g.grid.min[0]), r(g.grid.min[1])];
            let crossing = |a: usize, i: usize| -> R {
                if d[a] > 0.0 {
                    (grid_min[a] + r((i + 1) as f64) * h - pr[a]) / dr[a]
                } else if d[a] < 0.0 {
                    (grid_min[a] + r(i as f64) * h - pr[a]) / dr[a]
                } else {
                    r(f64::INFINITY)
                }
            };
            let rmin = |x: R, y: R| if y < x { y } else { x };
            let mut t_prev_r: Option<R> = None;
            let mut dda = g.grid.traverse(p, d, t0, tl);
            if u_lo > t_lo {
                dda.advance_past(u_lo);
                t_prev_r = Some(r(dda.t()));
            }
            while let Some(step) = dda.next() {
                let (ta, tb) = (step.t_enter, step.t_exit);
                if ta >= u_hi {
                    break;
                }
                let ta_r = t_prev_r.unwrap_or_else(|| r(ta));
                let t_next_r = rmin(crossing(0, step.cell[0]), crossing(1, step.cell[1]));
                let tb_r = rmin(t_next_r, t_end_r);
                let tb_r = if tb_r < ta_r { ta_r } else { tb_r };
                t_prev_r = Some(tb_r);
                let occupied = match occ {
                    None => true,
                    // after an occupied cell the next one is likely occupied too: its own bit
                    // first; after a jump (or at the start) the pyramid from the top down
                    Some(o) if jump && !(after_occupied && o.occupied(step.cell)) => {
                        let exit = |a, i| dda.crossing_at(a, i);
                        let estimate = |a, i| dda.crossing_estimate(a, i);
                        if let Some(tau) = o.empty_until(step.cell, dir, exit, estimate) {
                            // this cell and every step up to the empty region's exit add +0:
                            // resume where the walk leaves it (steps of zero length on the
                            // way only)
                            dda.advance_past(tau);
                            t_prev_r = Some(r(dda.t()));
                            after_occupied = false;
                            continue;
                        }
                        after_occupied = true;
                        true
                    }
                    Some(o) => o.occupied(step.cell),
                };
                if !(tb > ta) {
                    continue;
                }
                let cell = [
                    g.first[0] + step.cell[0] as i64,
                    g.first[1] + step.cell[1] as i64,
                ];
                let unit = |t: f64| -> [f64; 2] {
                    [
                        (p[0] + d[0] * t) / g.h - cell[0] as f64,
                        (p[1] + d[1] * t) / g.h - cell[1] as f64,
                    ]
                };
                let cell_r = [r(cell[0] as f64), r(cell[1] as f64)];
                let unit_r = |t: R| -> [R; 2] {
                    [
                        dr[0].mad(t, pr[0]) / h - cell_r[0],
                        dr[1].mad(t, pr[1]) / h - cell_r[1],
                    ]
                };
                let val = match &self.patches {
                    PatchEval::Exact if !occupied && tb.is_finite() && zero_ok(ta, tb) => R::zero(),
                    PatchEval::Exact => {
                        // breakpoints: ψ half-knots, and fog_y for the exact form
                        let mut br = [ta, tb, tb, tb, tb];
                        let mut nb = 1;
                        let (ua, ub) = (unit(ta), if tb.is_finite() { unit(tb) } else { unit(ta) });
                        for a in 0..2 {
                            if g.half[a] && (ua[a] - 0.5) * (ub[a] - 0.5) < 0.0 && tb.is_finite() {
                                br[nb] = ta + (0.5 - ua[a]) / (ub[a] - ua[a]) * (tb - ta);
                                nb += 1;
                            }
                        }
                        if self.vertical == VerticalForm::Exact && t_split > ta && t_split < tb {
                            br[nb] = t_split;
                            nb += 1;
                        }
                        br[nb] = tb;
                        nb += 1;
                        br[..nb].sort_by(|x, y| x.total_cmp(y));
                        let mut x_int = 0.0;
                        for w in br[..nb].windows(2) {
                            let (sa, sb) = (w[0], w[1]);
                            if !(sb > sa) {
                                continue;
                            }
                            let mid = if sb.is_finite() {
                                unit(0.5 * (sa + sb))
                            } else {
                                unit(sa)
                            };
                            for &li in &g.layers {
                                let l = &m.layers[li];
                                let Some((pc, a0, a1)) = piece_cell(
                                    l,
                                    cell,
                                    unit(sa),
                                    if sb.is_finite() { unit(sb) } else { unit(sa) },
                                    mid,
                                ) else {
                                    continue;
                                };
                                let contrib = if sb.is_infinite() {
                                    if self.vertical == VerticalForm::Exact {
                                        infinite_piece(l, pc, a0, v, y0r + dy * sa, dy, &mut q)
                                    } else {
                                        let n = l.segment_poly(pc, a0, a0, &mut q);
                                        if n > 0 && q[0] != 0.0 {
                                            q[0] * f64::INFINITY
                                        } else {
                                            0.0
                                        }
                                    }
                                } else {
                                    let n = l.segment_poly(pc, a0, a1, &mut q);
                                    if self.vertical == VerticalForm::Exact {
                                        piece_integral(&q[..n], sb - sa, expo(sa), expo(sb))
                                    } else {
                                        piece_integral(&q[..n], sb - sa, 0.0, 0.0)
                                    }
                                };
                                x_int += contrib;
                            }
                        }
                        r(x_int)
                    }
                    PatchEval::Table(table) => {
                        let (ua, ub) = (unit_r(ta_r), unit_r(tb_r));
                        let (ex, ez) = (ub[0] - ua[0], ub[1] - ua[1]);
                        let lu = ex.mad(ex, ez * ez).sqrt();
                        if !(lu > R::zero()) || !tb.is_finite() {
                            R::zero()
                        } else {
                            let (zero, one) = (R::zero(), r(1.0));
                            let c01 = |x: R| {
                                if x < zero {
                                    zero
                                } else if x > one {
                                    one
                                } else {
                                    x
                                }
                            };
                            let clamp = |u: [R; 2]| [c01(u[0]).to_f64(), c01(u[1]).to_f64()];
                            let (ua, ub) = (clamp(ua), clamp(ub));
                            let scale = (tb_r - ta_r) / lu;
                            let mut s = R::zero();
                            // an empty cell's terms all have c = 0: the loop would add nothing
                            for &li in g.layers.iter().filter(|_| occupied) {
                                for_each_cell_function(&m.layers[li], cell, |t| {
                                    if t.c != 0.0 {
                                        let patch = table.lookup(t.psi, t.rx, t.rz, ua, ub);
                                        s = r(t.c).mad(r(patch), s);
                                    }
                                });
                            }
                            s * scale
                        }
                    }
                };
                let val = match self.vertical {
                    VerticalForm::Exact => val,
                    VerticalForm::Stated => {
                        if val == R::zero() {
                            R::zero()
                        } else {
                            val * int_y(ta_r, tb_r)
                        }
                    }
                    VerticalForm::Corrected => {
                        if val == R::zero() {
                            R::zero()
                        } else if tb.is_finite() {
                            val * int_y(ta_r, tb_r) / (tb_r - ta_r)
                        } else {
                            val * r(v.eval(ray.origin.y + dy * ta))
                        }
                    }
                };
                visit(g.level, cell, ta_r.to_f64(), tb_r.to_f64(), val.to_f64());
                total += val;
                if let Some(s) = self.stop_tau {
                    if total.to_f64() >= s {
                        return total.to_f64();
                    }
                }
            }
        }
        total.to_f64()
    }

    /// [`Layered::optical_depth`](crate::fog::RayIntegrator::optical_depth) in arithmetic `R`
    /// ([`Layered::walk_in`]).
    pub fn optical_depth_in<R: Real>(&self, ray: &Ray) -> f64 {
        self.walk_in::<R>(ray, |_, _, _, _, _| {})
    }
}
