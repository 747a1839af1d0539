//! Thesis 9.2: rendering each significant coefficient separately.
//!
//! Every coefficient with `|C| > d_ε` of every stored layer becomes one item — its basis
//! function alone, over its support box (the thesis draws "the boundaries of its cell"; for
//! m ≥ 2 a coefficient's function covers its whole support, so the box is the support). For a
//! ray, each item's box is intersected with the ray inside the fog's box ∩ slab and clipped at
//! the surface (`t_max`), its function integrated over that interval, and the items summed in a
//! fixed order (layer order, then row-major), as additive blending would.
//!
//! The vertical factor is applied per item, over the item's own interval: as stated by 8.11, with
//! its dimensional fix, or exactly (see [`crate::fog::VerticalForm`]). Periodic layers contribute
//! each coefficient's translates that meet the period box.
//!
//! Error model: with `d_ε = 0` and the exact vertical form, equal to
//! [`Exact::layers`](super::Exact::layers) to rounding (tests/fog_sparse.rs); dropping coefficients
//! removes at most `Σ_dropped |C|·∫|f|` (at most `d_ε·∫Σ|f|`); the 8.11 forms are segmented by
//! supports, not by cells, so they differ from `thesis`/`exact-patch` under 8.11.
//!
//! Spatial index: a uniform grid of buckets (side h, the finest cell, doubled until at most 2^26
//! (bucket, item) registrations) lists the items whose closed support box touches each bucket; a
//! ray walks the buckets it crosses with the 2D DDA, gathers their items, sorts and dedups the
//! ids, and integrates only those, in item order — so it visits only items whose support it may
//! cross, and its sum is bit-identical to testing every item ([`Sparse::optical_depth_brute`],
//! tests/fog_sparse.rs). Cost per ray: buckets crossed + candidates·log(candidates) + one integral
//! per crossed item.

use crate::error::{Error, Result};
use crate::fog::clip::fog_interval;
use crate::fog::kernel::LayerKernel;
use crate::fog::model::{FogModel, Layer, LayerExtension, Vertical, VerticalForm};
use crate::fog::piece::vertical_integral;
use crate::fog::ray::Ray;
use crate::fog::ray_integrator::{RayIntegrator, TraceStep};
use crate::grid::dda2::CellGrid2;

/// Largest number of items accepted (refused before allocating).
pub const MAX_ITEMS: usize = 1 << 24;

/// The sparse integrator of 9.2.
pub struct Sparse<'a> {
    model: &'a FogModel,
    pub d_eps: f64,
    pub vertical: VerticalForm,
    pub slab: f64,
    items: Vec<(Layer, [f64; 4])>,
    index: Index,
}

/// The spatial index: a uniform grid of buckets over the items' support boxes (fog-local), each
/// bucket listing (CSR) the items whose closed support box touches it.
struct Index {
    grid: CellGrid2,
    start: Vec<u32>,
    ids: Vec<u32>,
}

/// Largest number of (bucket, item) registrations of the index; the bucket size doubles until
/// the index fits.
const MAX_REGISTRATIONS: usize = 1 << 26;

impl Index {
    /// Buckets of side `h` (doubled until the registrations fit) over the items' boxes.
    fn build(items: &[(Layer, [f64; 4])], h: f64) -> Index {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for (_, b) in items {
            lo = [lo[0].min(b[0]), lo[1].min(b[2])];
            hi = [hi[0].max(b[1]), hi[1].max(b[3])];
        }
        if items.is_empty() {
            return Index {
                grid: CellGrid2 {
                    min: [0.0; 2],
                    cell: [1.0; 2],
                    dims: [0, 0],
                },
                start: vec![0],
                ids: Vec::new(),
            };
        }
        let mut side = h;
        loop {
            let dims = [
                (((hi[0] - lo[0]) / side).ceil() as usize).max(1),
                (((hi[1] - lo[1]) / side).ceil() as usize).max(1),
            ];
            let grid = CellGrid2 {
                min: lo,
                cell: [side, side],
                dims,
            };
            let range = |b: &[f64; 4]| -> [usize; 4] {
                let f = |x: f64, a: usize| -> usize {
                    (((x - lo[a]) / side).floor().max(0.0) as usize).min(dims[a] - 1)
                };
                [f(b[0], 0), f(b[1], 0), f(b[2], 1), f(b[3], 1)]
            };
            let count: usize = items
                .iter()
                .map(|(_, b)| {
                    let r = range(b);
                    (r[1] - r[0] + 1) * (r[3] - r[2] + 1)
                })
                .sum();
            let buckets = dims[0].saturating_mul(dims[1]);
            if count > MAX_REGISTRATIONS || buckets > MAX_REGISTRATIONS {
                side *= 2.0;
                continue;
            }
            // CSR: counts, prefix sums, fill in item order (so each bucket lists ids ascending)
            let mut start = vec![0u32; buckets + 1];
            for (_, b) in items {
                let r = range(b);
                for z in r[2]..=r[3] {
                    for x in r[0]..=r[1] {
                        start[z * dims[0] + x + 1] += 1;
                    }
                }
            }
            for k in 0..buckets {
                start[k + 1] += start[k];
            }
            let mut fill = start.clone();
            let mut ids = vec![0u32; count];
            for (i, (_, b)) in items.iter().enumerate() {
                let r = range(b);
                for z in r[2]..=r[3] {
                    for x in r[0]..=r[1] {
                        let k = z * dims[0] + x;
                        ids[fill[k] as usize] = i as u32;
                        fill[k] += 1;
                    }
                }
            }
            return Index { grid, start, ids };
        }
    }
}

impl<'a> Sparse<'a> {
    /// Collects the coefficients with `|C| > d_eps` of `model.layers`.
    ///
    /// # Errors
    /// [`Error::Parameter`] for a negative or NaN `d_eps` or a slab that is not positive;
    /// [`Error::Unsupported`] beyond the bucket index's capacity.
    pub fn new(
        model: &'a FogModel,
        d_eps: f64,
        vertical: VerticalForm,
        slab: f64,
    ) -> Result<Sparse<'a>> {
        if !(d_eps >= 0.0) {
            return Err(Error::param("d_eps", "a threshold ≥ 0", d_eps));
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
                        LayerExtension::Zero => {
                            (vec![j as i64 + l.off[0]], vec![i as i64 + l.off[1]])
                        }
                        LayerExtension::Periodic => {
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
                                boundary: LayerExtension::Zero,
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
        let index = Index::build(&items, model.cell_size);
        Ok(Sparse {
            model,
            d_eps,
            vertical,
            slab,
            items,
            index,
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
    fn accumulate(
        &self,
        ray: &Ray,
        indexed: bool,
        mut visit: impl FnMut(&Layer, f64, f64, f64),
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
        // the candidates: every item (brute force), or those listed in the buckets the ray
        // crosses, in item order (the same additions in the same order as brute force)
        let mut cand: Vec<u32> = Vec::new();
        if indexed {
            let ix = &self.index;
            for step in ix.grid.traverse(p, d, t0, t1) {
                let k = step.cell[1] * ix.grid.dims[0] + step.cell[0];
                cand.extend_from_slice(&ix.ids[ix.start[k] as usize..ix.start[k + 1] as usize]);
            }
            cand.sort_unstable();
            cand.dedup();
        }
        let all = 0..self.items.len() as u32;
        let order: &mut dyn Iterator<Item = u32> = if indexed {
            &mut cand.iter().copied()
        } else {
            &mut all.into_iter()
        };
        let mut sum = 0.0;
        for id in order {
            let (item, b) = &self.items[id as usize];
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
                VerticalForm::Exact => LayerKernel::of(m, item).range(ray, lo, hi, noop),
                form => {
                    let x = LayerKernel::new(item, &flat, m.origin).range(ray, lo, hi, noop);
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

    /// The same optical depth without the spatial index: every item's box tested against the
    /// ray (the form before the index, kept for tests and benches). Equal to
    /// [`RayIntegrator::optical_depth`] bit for bit: the index only removes items whose box the
    /// ray does not cross, and the others are summed in the same order.
    pub fn optical_depth_brute(&self, ray: &Ray) -> f64 {
        self.accumulate(ray, false, |_, _, _, _| {})
    }

    /// The integration step by step (`fog trace`): one entry per item (significant coefficient,
    /// or periodic translate) whose support the ray crosses, in summation order, with its
    /// interval, coefficient, integral and the running sum — whose last value is
    /// [`RayIntegrator::optical_depth`] bit for bit (same additions in the same order).
    fn trace_steps(&self, ray: &Ray) -> Vec<TraceStep> {
        let mut out = Vec::new();
        let mut run = 0.0;
        self.accumulate(ray, true, |item, lo, hi, val| {
            run += val;
            out.push(TraceStep {
                coefficient: Some(item.coefs[0]),
                ..TraceStep::new(item.name.clone(), item.level, item.off, (lo, hi), val, run)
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
        self.accumulate(ray, true, |_, _, _, _| {})
    }
    fn trace(&self, ray: &Ray) -> Vec<TraceStep> {
        self.trace_steps(ray)
    }
}
