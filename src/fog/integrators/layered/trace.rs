//! Algorithm 9 step by step (the [`crate::fog::RayIntegrator::trace`] of [`Layered`]): each
//! visited cell with its terms.

use super::cell_functions::for_each_cell_function;
use super::{Layered, PatchEval};
use crate::fog::ray::Ray;
use crate::fog::ray_integrator::{TraceStep, TraceTerm};

impl Layered<'_> {
    /// Algorithm 9 step by step ([`crate::fog::RayIntegrator::trace`]): every visited cell of
    /// every level with its entry and exit parameters, each overlapping basis function's
    /// coefficient and patch integral, the cell's integral and the running sum (whose last value is
    /// [`Layered::walk`]'s optical depth bit for bit).
    pub(super) fn trace_cells(&self, ray: &Ray) -> Vec<TraceStep> {
        let m = self.model;
        let bs = crate::bspline::BSpline::new(m.order).ok();
        let mut out: Vec<TraceStep> = Vec::new();
        let mut running = 0.0;
        let p = [ray.origin.x - m.origin[0], ray.origin.z - m.origin[1]];
        let d = [ray.dir.x, ray.dir.z];
        self.walk(ray, |level, cell, ta, tb, val| {
            running += val;
            let g = self
                .levels
                .iter()
                .find(|g| g.level == level)
                .expect("traced level exists");
            let unit = |t: f64| {
                let t = if t.is_finite() { t } else { ta };
                [
                    (p[0] + d[0] * t) / g.h - cell[0] as f64,
                    (p[1] + d[1] * t) / g.h - cell[1] as f64,
                ]
            };
            let (ua, ub) = (unit(ta), unit(tb));
            let mut terms = Vec::new();
            for &li in &g.layers {
                let l = &m.layers[li];
                for_each_cell_function(l, cell, |t| {
                    let (psi, rx, rz) = (t.psi, t.rx, t.rz);
                    let pi = match &self.patches {
                        PatchEval::Table(tab) => tab.lookup(psi, rx, rz, ua, ub),
                        PatchEval::Exact => {
                            use crate::patch::{AxisFunction as F, Product};
                            let f = |q: bool| if q { F::Psi } else { F::Phi };
                            let prod = Product::from_factors(f(psi[0]), f(psi[1]));
                            let o = glam::DVec2::new(rx as f64, rz as f64);
                            bs.as_ref()
                                .and_then(|b| {
                                    crate::patch::segment_integral(
                                        b,
                                        prod,
                                        o + glam::DVec2::from_array(ua),
                                        o + glam::DVec2::from_array(ub),
                                        Some((rx as i64, rz as i64)),
                                    )
                                    .ok()
                                })
                                .unwrap_or(f64::NAN)
                        }
                    };
                    terms.push(TraceTerm {
                        layer: l.name.clone(),
                        index: t.index,
                        coefficient: t.c,
                        patch: [rx, rz],
                        patch_integral: pi,
                    });
                });
            }
            out.push(TraceStep {
                entry: Some(ua),
                exit: Some(ub),
                terms,
                ..TraceStep::new("cell".into(), level, cell, (ta, tb), val, running)
            });
        });
        out
    }
}
