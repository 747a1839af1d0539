//! Algorithm 9 as a device runs it ([`Layered::walk_device_in`]): the cells, the fog interval
//! and the table snapping in arithmetic `R` too.

use super::cell_functions::for_each_cell_function;
use super::{Layered, PatchEval};
use crate::fog::model::VerticalForm;
use crate::fog::ray::Ray;
use crate::num::exp_affine::exp_affine_integral_in;
use crate::real::Real;

impl Layered<'_> {
    /// The optical depth as a shader running Algorithm 9 entirely in arithmetic `R` computes it
    /// (the device traversal; compare [`Layered::walk_in`], which chooses the cells in f64):
    /// everything [`Layered::walk_in`] computes in `R`, and also
    /// - the ray's interval in the fog's box ∩ slab (`(bound − o)/d` per axis in `R`, the box
    ///   and slab bounds rounded to `R`, `t_max` rounded to `R`);
    /// - each level's entry and exit on its grid (the same slab test on the grid's box, whose
    ///   far face is `min + dims·h` in `R`), eq. 8.19's `d_max_l` rounded to `R`;
    /// - the DDA's choice of cells: the entry cell `floor((p + d·t_enter − min)/h)` (clamped to
    ///   the grid) or the boundary cell of the entry face, then the exit crossing times
    ///   `(min + (i + 1)·h − p)/d` (`(min + i·h − p)/d` for `d < 0`) from the cell index, the
    ///   axis (both at a tie) whose crossing is smallest steps — [`crate::grid::dda2`]'s
    ///   algorithm and half-open conventions on `R`'s values, so near a cell corner the
    ///   device may visit a diagonal neighbour the f64 walk skips (or skip one it visits);
    /// - the patch table's texel snapping `floor(u·(n − 1) + ½)` on the `R` coordinates
    ///   (`u·(n − 1) + ½` as one `mad`: fused or not with `R`), where the table reports its
    ///   samples ([`PatchLookup::samples`](super::PatchLookup::samples); otherwise the table
    ///   snaps the `R` coordinates in f64, as [`Layered::walk_in`] does).
    ///
    /// Every `a·b + c` a compiler may contract is a [`Real::mad`]: with `Gpu32<false, _>` two
    /// roundings (an unfused device), with `Gpu32<true, _>` one. Sums are accumulated in the
    /// traversal's order (levels, cells, layers, patch rows, patch columns).
    ///
    /// The sampled table only: with [`PatchEval::Exact`] (an oracle form, not a device method)
    /// or the exact vertical form this is [`Layered::walk_in`]. With `R = f64` the cells and
    /// snapping agree with [`Layered::walk`] except where f64 rounding decides differently
    /// between the two formulations (a corner or snapping tie within a few ulps), so it is not
    /// the oracle; the oracle is [`Layered::walk`].
    ///
    /// Error against [`Layered::walk`]: each cell's value carries a relative error of a few
    /// `R` ulps; in addition a snapping decision within `R`'s rounding of a tie may go the
    /// other way (a whole sample step of the table) and a corner within rounding may be
    /// crossed through the other diagonal neighbour (a segment of length within rounding,
    /// which snaps to equal samples and contributes 0 unless it also meets a snapping tie).
    /// Measured, not bounded a priori: that measurement is `brume budget`.
    pub fn walk_device_in<R: Real>(
        &self,
        ray: &Ray,
        mut visit: impl FnMut(usize, [i64; 2], f64, f64, f64),
    ) -> f64 {
        let table = match &self.patches {
            PatchEval::Table(t) if self.vertical != VerticalForm::Exact => t,
            _ => return self.walk_in::<R>(ray, visit),
        };
        let m = self.model;
        let v = &m.vertical;
        let r = R::from_f64;
        let (zero, one) = (R::zero(), r(1.0));
        let rmin = |x: R, y: R| if y < x { y } else { x };
        let rmax = |x: R, y: R| if y > x { y } else { x };
        let floor = |x: R| libm::floor(x.to_f64());
        let o = [r(ray.origin.x), r(ray.origin.z), r(ray.origin.y)];
        let dir = [r(ray.dir.x), r(ray.dir.z), r(ray.dir.y)];
        // the fog's box (x, z) and slab (y)
        let b = m.bbox_xz();
        let mut bounds = vec![(r(b[0][0]), r(b[0][1])), (r(b[1][0]), r(b[1][1]))];
        if self.slab.is_finite() {
            bounds.push((r(v.fog_y) - r(self.slab), r(v.fog_y) + r(self.slab)));
        }
        let (mut t0, mut t1) = (zero, r(ray.t_max));
        for (a, &(lo, hi)) in bounds.iter().enumerate() {
            if dir[a] == zero {
                if !(o[a] >= lo && o[a] <= hi) {
                    return 0.0;
                }
                continue;
            }
            let (ta, tb) = ((lo - o[a]) / dir[a], (hi - o[a]) / dir[a]);
            t0 = rmax(t0, rmin(ta, tb));
            t1 = rmin(t1, rmax(ta, tb));
        }
        if !(t0 < t1) {
            return 0.0;
        }
        let pr = [o[0] - r(m.origin[0]), o[1] - r(m.origin[1])];
        let dr = [dir[0], dir[1]];
        let y0r_r = o[2] - r(v.fog_y);
        let dy_r = dir[2];
        let lambda = r(v.lambda);
        let t_split_r = if dy_r != zero {
            -y0r_r / dy_r
        } else {
            r(f64::NAN)
        };
        let expo_r = |t: R| -> R {
            if lambda == zero || t == t_split_r {
                zero
            } else {
                -lambda * dy_r.mad(t, y0r_r).abs()
            }
        };
        let int_y = |a: R, b: R| -> R {
            if t_split_r > a && t_split_r < b {
                exp_affine_integral_in(t_split_r - a, expo_r(a), zero)
                    + exp_affine_integral_in(b - t_split_r, zero, expo_r(b))
            } else {
                exp_affine_integral_in(b - a, expo_r(a), expo_r(b))
            }
        };
        let n = table.samples();
        let snap = |u: R| -> f64 {
            match n {
                Some(n) => {
                    let k = floor(u.mad(r((n - 1) as f64), r(0.5)));
                    let k = if k.is_nan() || k <= 0.0 {
                        0.0
                    } else {
                        k.min((n - 1) as f64)
                    };
                    k / (n - 1) as f64
                }
                None => u.to_f64(),
            }
        };
        let mut total = zero;
        for g in &self.levels {
            let tl = match self.culling {
                Some(c) if g.level >= 1 => rmin(t1, r(c.d_max(g.level))),
                _ => t1,
            };
            if !(tl > t0) {
                continue;
            }
            let h = r(g.h);
            let mn = [r(g.grid.min[0]), r(g.grid.min[1])];
            let dims = [g.grid.dims[0] as i64, g.grid.dims[1] as i64];
            let (mut lo, mut hi, mut lo_axis) = (t0, tl, None);
            let mut miss = false;
            for a in 0..2 {
                let mx = r(dims[a] as f64).mad(h, mn[a]);
                if dr[a] == zero {
                    miss |= !(pr[a] >= mn[a] && pr[a] < mx);
                    continue;
                }
                let (ta, tb) = ((mn[a] - pr[a]) / dr[a], (mx - pr[a]) / dr[a]);
                let (near, far) = if dr[a] > zero { (ta, tb) } else { (tb, ta) };
                if near > lo {
                    lo = near;
                    lo_axis = Some(a);
                }
                if far < hi {
                    hi = far;
                }
            }
            if miss || !(lo < hi) || dims[0] == 0 || dims[1] == 0 {
                continue;
            }
            let mut cell = [0i64; 2];
            for a in 0..2 {
                cell[a] = if lo_axis == Some(a) {
                    if dr[a] > zero {
                        0
                    } else {
                        dims[a] - 1
                    }
                } else {
                    let u = floor((dr[a].mad(lo, pr[a]) - mn[a]) / h);
                    if u >= 0.0 {
                        (u as i64).min(dims[a] - 1)
                    } else {
                        0
                    }
                };
            }
            let crossing = |a: usize, i: i64| -> R {
                if dr[a] > zero {
                    (r((i + 1) as f64).mad(h, mn[a]) - pr[a]) / dr[a]
                } else if dr[a] < zero {
                    (r(i as f64).mad(h, mn[a]) - pr[a]) / dr[a]
                } else {
                    r(f64::INFINITY)
                }
            };
            let mut t = lo;
            for _ in 0..(dims[0] + dims[1] + 1) {
                let tc = [crossing(0, cell[0]), crossing(1, cell[1])];
                let t_next = rmin(tc[0], tc[1]);
                let last = t_next >= hi;
                let te = rmax(rmin(t_next, hi), t);
                if te > t {
                    let gc = [g.first[0] + cell[0], g.first[1] + cell[1]];
                    let gcr = [r(gc[0] as f64), r(gc[1] as f64)];
                    let unit = |t: R| -> [R; 2] {
                        [
                            dr[0].mad(t, pr[0]) / h - gcr[0],
                            dr[1].mad(t, pr[1]) / h - gcr[1],
                        ]
                    };
                    let (ua, ub) = (unit(t), unit(te));
                    let (ex, ez) = (ub[0] - ua[0], ub[1] - ua[1]);
                    let lu = ex.mad(ex, ez * ez).sqrt();
                    let mut val = zero;
                    if lu > zero {
                        let c01 = |x: R| rmin(rmax(x, zero), one);
                        let sa = [snap(c01(ua[0])), snap(c01(ua[1]))];
                        let sb = [snap(c01(ub[0])), snap(c01(ub[1]))];
                        let mut s = zero;
                        // an empty cell's terms all have c = 0: the loop would add nothing
                        let occupied = !self.skip
                            || g.occ
                                .as_ref()
                                .is_none_or(|o| o.occupied([cell[0] as usize, cell[1] as usize]));
                        for &li in g.layers.iter().filter(|_| occupied) {
                            for_each_cell_function(&m.layers[li], gc, |term| {
                                if term.c != 0.0 {
                                    let patch = table.lookup(term.psi, term.rx, term.rz, sa, sb);
                                    s = r(term.c).mad(r(patch), s);
                                }
                            });
                        }
                        val = s * ((te - t) / lu);
                    }
                    if val != zero {
                        val = match self.vertical {
                            VerticalForm::Stated => val * int_y(t, te),
                            _ => val * int_y(t, te) / (te - t),
                        };
                    }
                    visit(g.level, gc, t.to_f64(), te.to_f64(), val.to_f64());
                    total += val;
                    if let Some(s) = self.stop_tau {
                        if total.to_f64() >= s {
                            return total.to_f64();
                        }
                    }
                }
                if last {
                    break;
                }
                let mut out = false;
                for a in 0..2 {
                    if tc[a] <= t_next {
                        if dr[a] > zero {
                            if cell[a] + 1 >= dims[a] {
                                out = true;
                            } else {
                                cell[a] += 1;
                            }
                        } else if cell[a] == 0 {
                            out = true;
                        } else {
                            cell[a] -= 1;
                        }
                    }
                }
                if out {
                    break;
                }
                t = te;
            }
        }
        total.to_f64()
    }

    /// [`Layered::walk_device_in`]'s optical depth.
    pub fn optical_depth_device_in<R: Real>(&self, ray: &Ray) -> f64 {
        self.walk_device_in::<R>(ray, |_, _, _, _, _| {})
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Layered, PatchEval};
    use crate::fog::model::VerticalForm;
    use crate::real::Gpu32;

    fn scene16(basis: &str, levels: i64) -> crate::fog::Scene {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fog/scene16.toml");
        let mut desc: crate::fog::scene::SceneDesc = crate::io::read_toml(&path).unwrap();
        desc.fog.basis = crate::fog::scene::BasisDesc::Name(basis.into());
        desc.fog.levels = levels;
        crate::fog::Scene::from_desc(desc, &path).unwrap()
    }

    /// The device traversal in f64 picks the same cells and samples as the oracle's DDA and
    /// f64 snapping (an independent formulation: `Dda2` with its own clip): same optical depth
    /// to rounding on every camera ray; in f32 it differs from f64 (the model measures
    /// something) by f32 rounding, not by method.
    #[test]
    fn device_walk_in_f64_agrees_with_the_oracle_walk() {
        for (basis, levels) in [("linear", 0), ("quadratic", 2)] {
            let sc = scene16(basis, levels);
            let bs = crate::bspline::BSpline::new(sc.fog.order).unwrap();
            let table = crate::patch::PatchTable::build(&bs, 8).unwrap();
            let lay = Layered::new(
                &sc.fog,
                PatchEval::Table(std::sync::Arc::new(table)),
                VerticalForm::Corrected,
                None,
                crate::fog::clip::slab_height(sc.fog.vertical.gamma, 1e-9),
                None,
            )
            .unwrap();
            let rays = crate::fog::camera_rays(&sc).unwrap();
            let (mut nonzero, mut differ32) = (0, 0);
            for ray in &rays {
                let oracle = lay.walk(ray, |_, _, _, _, _| {});
                let dev = lay.optical_depth_device_in::<f64>(ray);
                assert!(
                    (dev - oracle).abs() <= 1e-12 * (1.0 + oracle.abs()),
                    "{basis} L{levels}: device {dev} vs oracle {oracle}"
                );
                let d32 = lay.optical_depth_device_in::<Gpu32<false, false>>(ray);
                assert!((d32 - oracle).abs() <= 1e-5 * (1.0 + oracle.abs()));
                nonzero += (oracle > 1e-3) as usize;
                differ32 += (d32 != oracle) as usize;
            }
            assert!(
                nonzero > rays.len() / 4 && differ32 > nonzero / 2,
                "{nonzero} {differ32}"
            );
        }
    }
}
