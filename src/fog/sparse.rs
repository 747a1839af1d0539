//! Thesis 9.2: rendering each significant coefficient separately.
//!
//! Every coefficient with `|C| > d_ε` of every stored layer becomes one item — its basis
//! function alone, over its support box (the thesis draws "the boundaries of its cell"; for
//! m ≥ 2 a coefficient's function covers its whole support, so the box is the support). For a
//! ray, each item's box is intersected with the ray inside the fog's box ∩ slab and clipped at
//! the surface (`t_max`), its function integrated over that interval, and the items summed in a
//! fixed order (layer order, then row-major), as additive blending would.
//!
//! The vertical factor is applied per item, over the item's own interval: as stated by 8.11,
//! with its dimensional fix, or exactly (see [`super::VerticalForm`]). Periodic layers contribute
//! each coefficient's translates that meet the period box.
//!
//! Error model: with `d_ε = 0` and the exact vertical form, equal to [`super::ExactLayers`] to
//! rounding (tests/fog_sparse.rs); dropping coefficients removes at most
//! `Σ_dropped |C|·∫|f|` (at most `d_ε·∫Σ|f|`); the 8.11 forms are segmented by supports, not by
//! cells, so they differ from `thesis`/`exact-patch` under 8.11. Cost: one box test per item per
//! ray (no spatial index: this is a reference, not a fast path).

use super::integrate::{
    fog_interval, layer_optical_depth_range, vertical_integral, Ray, RayIntegrator,
};
use super::model::{Boundary, FogModel, Layer, Vertical};
use super::thesis::VerticalForm;
use crate::error::{Error, Result};

/// Largest number of items accepted (refused before allocating).
pub const MAX_ITEMS: usize = 1 << 24;

/// The sparse integrator of 9.2.
pub struct Sparse<'a> {
    model: &'a FogModel,
    pub d_eps: f64,
    pub vertical: VerticalForm,
    pub slab: f64,
    items: Vec<(Layer, [f64; 4])>,
}

impl<'a> Sparse<'a> {
    /// Collects the coefficients with `|C| > d_eps` of `model.layers`.
    pub fn new(
        model: &'a FogModel,
        d_eps: f64,
        vertical: VerticalForm,
        slab: f64,
    ) -> Result<Sparse<'a>> {
        if !(d_eps >= 0.0) {
            return Err(Error::param("d-eps", "a threshold ≥ 0", d_eps));
        }
        if !(slab > 0.0) {
            return Err(Error::param(
                "slab",
                "a positive half-height (inf allowed)",
                slab,
            ));
        }
        let count: usize = model
            .layers
            .iter()
            .map(|l| l.coefs.iter().filter(|c| c.abs() > d_eps).count())
            .sum();
        if count.saturating_mul(4) > MAX_ITEMS {
            return Err(Error::Unsupported(format!(
                "sparse: {count} significant coefficients (limit {})",
                MAX_ITEMS / 4
            )));
        }
        let mut items = Vec::with_capacity(count);
        for l in &model.layers {
            let (lx, lz) = (l.fx.support() as i64, l.fz.support() as i64);
            for i in 0..l.rows {
                for j in 0..l.cols {
                    let c = l.coefs[i * l.cols + j];
                    if !(c.abs() > d_eps) {
                        continue;
                    }
                    let (bx, bz): (Vec<i64>, Vec<i64>) = match l.boundary {
                        Boundary::Zero => (vec![j as i64 + l.off[0]], vec![i as i64 + l.off[1]]),
                        Boundary::Periodic => {
                            let (nx, nz) = (l.cols as i64, l.rows as i64);
                            let tx = (-(lx + nx - 1) / nx..=0)
                                .map(|k| j as i64 + k * nx)
                                .filter(|s| s + lx > 0)
                                .collect();
                            let tz = (-(lz + nz - 1) / nz..=0)
                                .map(|k| i as i64 + k * nz)
                                .filter(|s| s + lz > 0)
                                .collect();
                            (tx, tz)
                        }
                    };
                    for &sx in &bx {
                        for &sz in &bz {
                            let item = Layer {
                                name: format!("{}[{i},{j}]", l.name),
                                level: l.level,
                                h: l.h,
                                rows: 1,
                                cols: 1,
                                coefs: vec![c],
                                off: [sx, sz],
                                fx: l.fx.clone(),
                                fz: l.fz.clone(),
                                boundary: Boundary::Zero,
                            };
                            let b = [
                                sx as f64 * l.h,
                                (sx + lx) as f64 * l.h,
                                sz as f64 * l.h,
                                (sz + lz) as f64 * l.h,
                            ];
                            items.push((item, b));
                        }
                    }
                }
            }
        }
        Ok(Sparse {
            model,
            d_eps,
            vertical,
            slab,
            items,
        })
    }

    /// Number of items (significant coefficients and their periodic translates).
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether no coefficient is above the threshold.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

impl Sparse<'_> {
    /// Integrates `ray` item by item in the fixed order, calling
    /// `visit(item, [x0, z0] support origin in level cells, t_enter, t_exit, integral)` for each
    /// item whose support the ray crosses; returns the sum (the optical depth).
    fn accumulate(&self, ray: &Ray, mut visit: impl FnMut(&Layer, f64, f64, f64)) -> f64 {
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
        let mut sum = 0.0;
        for (item, b) in &self.items {
            let (mut lo, mut hi) = (t0, t1);
            let mut hit = true;
            for (a, (mn, mx)) in [(b[0], b[1]), (b[2], b[3])].into_iter().enumerate() {
                if d[a] == 0.0 {
                    if !(p[a] >= mn && p[a] < mx) {
                        hit = false;
                    }
                } else {
                    let (u, v) = ((mn - p[a]) / d[a], (mx - p[a]) / d[a]);
                    lo = lo.max(u.min(v));
                    hi = hi.min(u.max(v));
                }
            }
            if !hit || !(hi > lo) {
                continue;
            }
            let noop = |_: [usize; 2], _: f64, _: f64, _: f64| {};
            let val = match self.vertical {
                VerticalForm::Exact => {
                    layer_optical_depth_range(item, &m.vertical, m.origin, ray, lo, hi, noop)
                }
                form => {
                    let x = layer_optical_depth_range(item, &flat, m.origin, ray, lo, hi, noop);
                    if x == 0.0 {
                        0.0
                    } else {
                        let y = vertical_integral(&m.vertical, ray, lo, hi);
                        if form == VerticalForm::Stated {
                            x * y
                        } else {
                            x * y / (hi - lo)
                        }
                    }
                }
            };
            visit(item, lo, hi, val);
            sum += val;
        }
        sum
    }

    /// The integration step by step (`fog trace`): one entry per item (significant coefficient,
    /// or periodic translate) whose support the ray crosses, in summation order, with its
    /// interval, coefficient, integral and the running sum — whose last value is
    /// [`RayIntegrator::optical_depth`] bit for bit (same additions in the same order).
    pub fn trace(&self, ray: &Ray) -> Vec<super::render::TraceStep> {
        let mut out = Vec::new();
        let mut run = 0.0;
        self.accumulate(ray, |item, lo, hi, val| {
            run += val;
            out.push(super::render::TraceStep {
                what: item.name.clone(),
                level: item.level,
                cell: item.off,
                t_enter: lo,
                t_exit: hi,
                coefficient: Some(item.coefs[0]),
                density: None,
                integral: val,
                running_sum: run,
            });
        });
        out
    }
}

impl RayIntegrator for Sparse<'_> {
    fn name(&self) -> &str {
        "sparse"
    }
    fn optical_depth(&self, ray: &Ray) -> f64 {
        self.accumulate(ray, |_, _, _, _| {})
    }
}
