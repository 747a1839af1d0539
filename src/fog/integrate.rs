//! One ray-integration interface ([`RayIntegrator`]) and the reference integrators: [`Exact`]
//! (the fogmap's own spline), [`ExactLayers`] (the stored pyramid layers) and the naive
//! baseline [`FixedStep`].

use super::expint::{piece_integral, MAX_LEN};
use super::kernel::CellCache;
use super::model::{FogModel, Layer, Vertical};
use crate::error::{Error, Result};
use glam::DVec3;

/// A ray `origin + t·dir`, `t ∈ [0, t_max]`, `dir` of unit length, `t_max` possibly `+∞`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: DVec3,
    pub dir: DVec3,
    pub t_max: f64,
}

impl Ray {
    /// A ray from an origin, a direction of any non-zero finite length (normalised here) and
    /// `t_max ≥ 0` (world units along the ray, `+∞` allowed). `index` names the ray in errors.
    pub fn new(origin: DVec3, dir: DVec3, t_max: f64, index: usize) -> Result<Ray> {
        if !origin.is_finite() {
            return Err(Error::param(
                format!("ray {index} origin"),
                "three finite numbers",
                format!("{origin}"),
            ));
        }
        let len = dir.length();
        if !(len > 0.0 && len.is_finite()) {
            return Err(Error::param(
                format!("ray {index} direction"),
                "a finite non-zero vector",
                format!("{dir}"),
            ));
        }
        if !(t_max >= 0.0) {
            return Err(Error::param(
                format!("ray {index} t_max"),
                "a length ≥ 0 (inf allowed)",
                t_max,
            ));
        }
        let mut d = dir / len;
        // keep exact zeros exact (and −0.0 as is): normalisation of (0, 0, −3) is (0, 0, −1)
        for a in 0..3 {
            if dir[a] == 0.0 {
                d[a] = dir[a];
            }
        }
        Ok(Ray {
            origin,
            dir: d,
            t_max,
        })
    }

    /// Point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + t * self.dir
    }

    /// Rays from a K×7 array (origin xyz, direction xyz, t_max), as `brume fog optical-depth`
    /// reads them.
    pub fn from_rows(shape: &[usize], data: &[f64]) -> Result<Vec<Ray>> {
        if shape.len() != 2 || shape[1] != 7 {
            return Err(Error::Shape {
                what: "rays".into(),
                got: shape.to_vec(),
                expected: "K×7 (origin xyz, direction xyz, t_max)".into(),
            });
        }
        data.chunks_exact(7)
            .enumerate()
            .map(|(i, r)| {
                for (k, v) in r.iter().enumerate() {
                    if v.is_nan() || (k < 6 && !v.is_finite()) {
                        return Err(Error::NonFinite {
                            what: "rays".into(),
                            index: vec![i, k],
                            value: *v,
                        });
                    }
                }
                Ray::new(
                    DVec3::new(r[0], r[1], r[2]),
                    DVec3::new(r[3], r[4], r[5]),
                    r[6],
                    i,
                )
            })
            .collect()
    }

    /// The K×7 rows of a list of rays.
    pub fn to_rows(rays: &[Ray]) -> Vec<f64> {
        let mut v = Vec::with_capacity(rays.len() * 7);
        for r in rays {
            v.extend_from_slice(&[
                r.origin.x, r.origin.y, r.origin.z, r.dir.x, r.dir.y, r.dir.z, r.t_max,
            ]);
        }
        v
    }
}

/// Integrates the fog density along rays. Each implementation documents its error model.
pub trait RayIntegrator: Sync {
    /// Short name (`exact`, `fixed-step`, ...).
    fn name(&self) -> &str;
    /// Optical depth `∫_0^{t_max} ρ(origin + t·dir) dt` as this integrator computes it.
    fn optical_depth(&self, ray: &Ray) -> f64;
}

/// Exact integral of one layer times ρ^Y along a ray (see [`Exact`] for the error bound).
/// `origin` is the fog's world origin; the computation runs in fog-local coordinates.
pub fn layer_optical_depth(layer: &Layer, vertical: &Vertical, origin: [f64; 2], ray: &Ray) -> f64 {
    layer_optical_depth_range(
        layer,
        vertical,
        origin,
        ray,
        0.0,
        ray.t_max,
        |_, _, _, _| {},
    )
}

/// [`layer_optical_depth`] over `t ∈ [t0, t1]`, calling `visit(cell, t_enter, t_exit, integral)`
/// for each polynomial piece (used by `fog trace`).
pub fn layer_optical_depth_range(
    layer: &Layer,
    v: &Vertical,
    origin: [f64; 2],
    ray: &Ray,
    t0: f64,
    t1: f64,
    visit: impl FnMut([usize; 2], f64, f64, f64),
) -> f64 {
    layer_range_dispatch(layer, None, v, origin, ray, t0, t1, visit)
}

/// [`layer_optical_depth_range`] with the layer's [`CellCache`] (bit-identical results; the
/// cache only saves recomputing each cell's polynomial). `cache` must have been built from
/// `layer` ([`CellCache::build`]).
#[allow(clippy::too_many_arguments)]
fn layer_range_dispatch(
    layer: &Layer,
    cache: Option<&CellCache>,
    v: &Vertical,
    origin: [f64; 2],
    ray: &Ray,
    t0: f64,
    t1: f64,
    mut visit: impl FnMut([usize; 2], f64, f64, f64),
) -> f64 {
    use super::kernel::layer_range;
    // a cache is built from its layer by the integrator that holds both (and borrows the model
    // immutably), so it fits; the check stays in debug builds
    debug_assert!(cache.map_or(true, |c| c.fits(layer)));
    let w = &mut visit;
    let order = match cache {
        Some(c) => Some(c.order()),
        None => super::kernel::fast_order(layer),
    };
    match order {
        Some(1) => layer_range::<1, 1, _>(layer, cache, v, origin, ray, t0, t1, w),
        Some(2) => layer_range::<2, 3, _>(layer, cache, v, origin, ray, t0, t1, w),
        Some(3) => layer_range::<3, 5, _>(layer, cache, v, origin, ray, t0, t1, w),
        Some(4) => layer_range::<4, 7, _>(layer, cache, v, origin, ray, t0, t1, w),
        _ => layer_optical_depth_generic(layer, v, origin, ray, t0, t1, visit),
    }
}

/// The order-generic path of [`layer_optical_depth_range`] (orders above 4, or factors of
/// different orders): the same integral, without the carried vertical factor.
fn layer_optical_depth_generic(
    layer: &Layer,
    v: &Vertical,
    origin: [f64; 2],
    ray: &Ray,
    t0: f64,
    t1: f64,
    mut visit: impl FnMut([usize; 2], f64, f64, f64),
) -> f64 {
    let grid = layer.piece_grid();
    let p = [ray.origin.x - origin[0], ray.origin.z - origin[1]];
    let d = [ray.dir.x, ray.dir.z];
    // altitude relative to fog_y: yr(t) = y0r + dy·t
    let va = v.along(ray.origin.y, ray.dir.y);
    let (y0r, dy, t_split) = (va.y0r, va.dy, va.t_split);
    let expo = |t: f64| va.exponent(t);
    let mut q = [0.0; MAX_LEN];
    let mut sum = 0.0;
    for step in grid.traverse(p, d, t0, t1) {
        let (ta, tb) = (step.t_enter, step.t_exit);
        if !(tb > ta) {
            continue;
        }
        let local = |t: f64| -> [f64; 2] {
            [
                (p[0] + d[0] * t - grid.min[0]) / grid.cell[0] - step.cell[0] as f64,
                (p[1] + d[1] * t - grid.min[1]) / grid.cell[1] - step.cell[1] as f64,
            ]
        };
        let mut piece = |sa: f64, sb: f64| {
            let val = if sb.is_infinite() {
                infinite_piece(layer, step.cell, local(sa), v, y0r + dy * sa, dy, &mut q)
            } else {
                let n = layer.segment_poly(step.cell, local(sa), local(sb), &mut q);
                piece_integral(&q[..n], sb - sa, expo(sa), expo(sb))
            };
            visit(step.cell, sa, sb, val);
            sum += val;
        };
        if t_split > ta && t_split < tb {
            piece(ta, t_split);
            piece(t_split, tb);
        } else {
            piece(ta, tb);
        }
    }
    sum
}

/// A piece of infinite length: the ray does not move horizontally (or not measurably), so
/// ρ^XZ is the constant value at the piece's start; the vertical integral is
/// `e^{−λ|y_r|}/(λ|dy|)` when moving away from `fog_y`, infinite for γ = 1.
pub(crate) fn infinite_piece(
    layer: &Layer,
    cell: [usize; 2],
    a: [f64; 2],
    v: &Vertical,
    yr: f64,
    dy: f64,
    q: &mut [f64; MAX_LEN],
) -> f64 {
    let n = layer.segment_poly(cell, a, a, q);
    let c = if n > 0 { q[0] } else { 0.0 };
    if c == 0.0 {
        return 0.0;
    }
    let away = dy * yr >= 0.0 && dy != 0.0;
    if v.lambda > 0.0 && away {
        c * libm::exp(-v.lambda * yr.abs()) / (v.lambda * dy.abs())
    } else {
        c * f64::INFINITY
    }
}

/// The exact optical depth of the fog **as designed**: the fogmap's own spline S = Σ C·φφ
/// (whatever `levels` says) times ρ^Y, integrated piece by piece: the 2D DDA walks S's
/// polynomial cells, each cell's piece is split where the ray crosses `fog_y`, and
/// ∫(polynomial)·e^{affine} is computed by [`super::expint`] — stable for λ·Δ → 0 (γ → 1,
/// near-horizontal rays) and for steep γ; γ = 1, vertical rays (XZ projection a point) and
/// `t_max = ∞` are exact (∞ is returned where the true integral diverges). No slab, distance or
/// threshold culling applies.
///
/// Error bound (tested in tests/fog_exact.rs against an independent quadrature): with
/// `R = ∫|ρ| ds` along the segment, `D` the distance from the fog's origin to the ray's origin,
/// `h` the cell size and `n_c` the number of cells crossed,
/// - `|τ − τ*| ≤ 1e-12·R` for rays starting within a few fog widths of the fog (measured: a few
///   ε·R on the test rays);
/// - `|τ − τ*| ≤ 64·ε·(D/h + n_c)·R` in general: the ray is moved into fog-local coordinates
///   once (an absolute position error of ε·D), each cell crossing is recomputed from the cell
///   index (no accumulated drift), and each piece's polynomial×exponential integral carries a
///   few tens of ε relative to its own ∫|ρ| (see [`super::expint`]).
///
/// Construction: [`Exact::new`] precomputes each cell's polynomial (a per-cell cache, while the
/// integrator borrows the model immutably, so the cache cannot go stale); [`Exact::uncached`]
/// computes them as it goes (for one-off rays). Both give bit-identical results.
/// The fields are private so that a cache can never be paired with another model.
pub struct Exact<'a> {
    model: &'a FogModel,
    cache: Option<CellCache>,
}

impl<'a> Exact<'a> {
    /// The integrator with the spline's cell polynomials precomputed (none for orders above 4
    /// or layers of more than 2²⁴ cached values, which are computed on the fly).
    pub fn new(model: &'a FogModel) -> Exact<'a> {
        Exact {
            model,
            cache: CellCache::build(&model.spline),
        }
    }

    /// The integrator without a cache (cheaper to build, slower per ray; same results).
    pub fn uncached(model: &'a FogModel) -> Exact<'a> {
        Exact { model, cache: None }
    }

    /// The model it integrates.
    pub fn model(&self) -> &'a FogModel {
        self.model
    }
}

impl RayIntegrator for Exact<'_> {
    fn name(&self) -> &str {
        "exact"
    }
    fn optical_depth(&self, ray: &Ray) -> f64 {
        let m = self.model;
        let c = self.cache.as_ref();
        layer_range_dispatch(
            &m.spline,
            c,
            &m.vertical,
            m.origin,
            ray,
            0.0,
            ray.t_max,
            |_, _, _, _| {},
        )
    }
}

/// The exact optical depth of the **stored layers** (the pyramid, possibly truncated at its
/// borders) times ρ^Y: each layer integrated exactly over its own level's cells, as [`Exact`]
/// does for the spline, and the layers summed in a fixed order (coarsest first). Same error
/// bound as [`Exact`], with `R` the sum over layers of `∫|layer·ρ^Y|`. Constructed as [`Exact`]
/// is ([`ExactLayers::new`] with one cell cache per layer, or [`ExactLayers::uncached`]).
pub struct ExactLayers<'a> {
    model: &'a FogModel,
    caches: Vec<Option<CellCache>>,
}

impl<'a> ExactLayers<'a> {
    /// The integrator with every layer's cell polynomials precomputed.
    pub fn new(model: &'a FogModel) -> ExactLayers<'a> {
        ExactLayers {
            model,
            caches: model.layers.iter().map(CellCache::build).collect(),
        }
    }

    /// The integrator without caches (same results).
    pub fn uncached(model: &'a FogModel) -> ExactLayers<'a> {
        ExactLayers {
            model,
            caches: Vec::new(),
        }
    }

    /// The model it integrates.
    pub fn model(&self) -> &'a FogModel {
        self.model
    }
}

impl RayIntegrator for ExactLayers<'_> {
    fn name(&self) -> &str {
        "exact-layers"
    }
    fn optical_depth(&self, ray: &Ray) -> f64 {
        let m = self.model;
        m.layers
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let c = self.caches.get(i).and_then(|c| c.as_ref());
                layer_range_dispatch(
                    l,
                    c,
                    &m.vertical,
                    m.origin,
                    ray,
                    0.0,
                    ray.t_max,
                    |_, _, _, _| {},
                )
            })
            .sum()
    }
}

/// The ray's parameter interval inside the fog's horizontal bounding box and (when
/// `slab` is finite) the slab `|y − fog_y| ≤ slab`; `None` if it misses.
pub fn fog_interval(model: &FogModel, ray: &Ray, slab: f64) -> Option<(f64, f64)> {
    let b = model.bbox_xz();
    let mut lo = 0.0f64;
    let mut hi = ray.t_max;
    let axes = [
        (ray.origin.x, ray.dir.x, b[0][0], b[0][1]),
        (ray.origin.z, ray.dir.z, b[1][0], b[1][1]),
        (
            ray.origin.y,
            ray.dir.y,
            model.vertical.fog_y - slab,
            model.vertical.fog_y + slab,
        ),
    ];
    for (k, &(o, d, mn, mx)) in axes.iter().enumerate() {
        if k == 2 && !slab.is_finite() {
            continue;
        }
        if d == 0.0 {
            if !(o >= mn && o <= mx) {
                return None;
            }
            continue;
        }
        let (a, c) = ((mn - o) / d, (mx - o) / d);
        let (near, far) = if d > 0.0 { (a, c) } else { (c, a) };
        lo = lo.max(near);
        hi = hi.min(far);
    }
    if lo < hi {
        Some((lo, hi))
    } else {
        None
    }
}

/// Uniform midpoint-rule ray marching with step `step` — the naive baseline. The ray is clipped
/// to the fog's box and to the slab `|y − fog_y| ≤ slab` (derived from γ and a density tolerance
/// by [`slab_height`] when not given); the clipped range `[a, b]` is cut into
/// `⌈(b − a)/step⌉` equal sub-steps and ρ is sampled at their midpoints.
///
/// Error model: midpoint rule, `|τ − τ*| ≤ (b − a)·Δ²/24 · max|ρ''|` on smooth pieces plus
/// `O(Δ·max|ρ|)` per kink or jump of ρ (knot lines of the spline, `fog_y`, and every Haar cell
/// edge), plus the density cut off outside the slab. Ranges longer than `max_steps·step` use
/// `max_steps` sub-steps (the step grows, so the cost stays bounded).
pub struct FixedStep<'a> {
    pub model: &'a FogModel,
    pub step: f64,
    /// Half-height of the slab around `fog_y` outside which ρ is taken as 0.
    pub slab: f64,
    /// Upper bound on the number of samples per ray.
    pub max_steps: usize,
}

/// Half-height `H` of the slab outside which ρ^Y < `tol`: `γ^H = tol`, i.e.
/// `H = ln(tol)/ln(γ)`; `∞` for γ = 1.
pub fn slab_height(gamma: f64, tol: f64) -> f64 {
    if gamma >= 1.0 {
        f64::INFINITY
    } else {
        libm::log(tol) / libm::log(gamma)
    }
}

impl<'a> FixedStep<'a> {
    /// Validates the step; the slab defaults to a density tolerance of 1e-9.
    pub fn new(model: &'a FogModel, step: f64, slab: Option<f64>) -> Result<FixedStep<'a>> {
        if !(step > 0.0 && step.is_finite()) {
            return Err(Error::param("step", "a positive finite length", step));
        }
        let slab = slab.unwrap_or_else(|| slab_height(model.vertical.gamma, 1e-9));
        if !(slab > 0.0) {
            return Err(Error::param("slab", "a positive half-height", slab));
        }
        Ok(FixedStep {
            model,
            step,
            slab,
            max_steps: 1 << 20,
        })
    }
}

impl RayIntegrator for FixedStep<'_> {
    fn name(&self) -> &str {
        "fixed-step"
    }
    fn optical_depth(&self, ray: &Ray) -> f64 {
        let Some((a, b)) = fog_interval(self.model, ray, self.slab) else {
            return 0.0;
        };
        if !(b - a).is_finite() {
            // γ = 1 and a vertical ray of infinite length: sample the (constant) column
            let rho = self.model.density_xz(ray.origin.x, ray.origin.z);
            return if rho == 0.0 { 0.0 } else { rho * f64::INFINITY };
        }
        let n = (((b - a) / self.step).ceil() as usize).clamp(1, self.max_steps);
        let dt = (b - a) / n as f64;
        let mut sum = 0.0;
        for k in 0..n {
            let t = a + (k as f64 + 0.5) * dt;
            sum += self.model.density(ray.at(t));
        }
        sum * dt
    }
}

/// `∫_a^b ρ^Y(y(t)) dt` along a ray, in closed form (split where the ray crosses `fog_y`);
/// `b` finite.
pub fn vertical_integral(v: &Vertical, ray: &Ray, a: f64, b: f64) -> f64 {
    let va = v.along(ray.origin.y, ray.dir.y);
    let t_split = va.t_split;
    let expo = |t: f64| va.exponent(t);
    let one = [1.0];
    if t_split > a && t_split < b {
        piece_integral(&one, t_split - a, expo(a), 0.0)
            + piece_integral(&one, b - t_split, 0.0, expo(b))
    } else {
        piece_integral(&one, b - a, expo(a), expo(b))
    }
}
