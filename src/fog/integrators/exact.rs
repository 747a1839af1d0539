//! The exact integrators: [`Exact`] (the fogmap's own spline) and [`ExactLayers`] (the stored
//! pyramid layers), the per-layer exact integral [`layer_optical_depth_range`] they share with
//! the other integrators, and its kernel with the per-layer [`CellCache`].
//!
//! ## The kernel
//!
//! The hot loop of [`Exact`], [`ExactLayers`] and every caller of [`layer_optical_depth_range`],
//! specialised at compile time for the B-spline order `M` (1 to 4; higher orders take the
//! generic path, `layer_optical_depth_generic`).
//!
//! Per crossed polynomial cell it computes what the generic path computes — ρ^XZ restricted to
//! the cell composed with the ray's affine parametrisation (degree 2(M − 1) in the piece
//! parameter), times ρ^Y integrated in closed form — in this form, exact to rounding:
//! - **the cell's bivariate polynomial** `P(u, v) = Σ_{a,b<M} p_ba·u^a·v^b` in cell-local
//!   coordinates `(u, v) ∈ [0, 1)²` (`cell_poly`: `Σ_ij C_ij·X_j(u)·Z_i(v)` over the cell's
//!   overlapping coefficients, in a fixed order) is either read from a [`CellCache`] built once
//!   per integrator ([`Exact::new`], [`ExactLayers::new`]) or computed on the fly
//!   by the same function — so the two give bit-identical results; a cell with no non-zero
//!   coefficient is skipped before any polynomial work;
//! - a piece costs composing `P` with the ray line, started at the piece's **far** end and run
//!   backwards (`r(s) = P(exit − s·(exit − entry))`, `compose2`), and the moments
//!   `J_k(c) = ∫_0^1 s^k e^{c(1−s)} ds` of [`crate::num::expint::exp_moments`] (φ-functions by a
//!   12- or 24-term Estrin polynomial and a forward recurrence, no division, no libm call):
//!   `∫ piece = len·e^{e(t_a)}·Σ_k r_k·J_k(c)` with `c = de/dt·len` the exponent's change along
//!   the piece, and the same recurrence gives `e^c`;
//! - **each side of `fog_y` is traversed on its own** (ρ^Y's exponent is affine there), so a
//!   piece is exactly one step of the division-free DDA ([`crate::grid::dda2::Dda2Recip`])
//!   and the exponent's slope has one sign per side; consecutive regular pieces are taken in
//!   **pairs** whose moments are evaluated side by side (two independent dependency chains the
//!   CPU overlaps), then finished, visited and summed in order — the operations and their
//!   order per piece are those of one-at-a-time evaluation, so the results are the same bits;
//! - the vertical factor `e^{e(t)}` at a piece's start is **carried** from the previous piece
//!   as `e^{e(t_a)}·e^{c}` (`c` computed from the piece length: relative error 2ε independent
//!   of |e|); a libm `exp` re-anchors the carry at the first piece, after `fog_y`, after any
//!   piece with `|c| > 1` (which takes the sub-divided path of [`crate::num::expint`]), when the
//!   carried value falls below 1e-280, and every [`REANCHOR`] pieces. The carried factor's
//!   relative error stays below `≈ 8·REANCHOR·ε ≈ 256 ε ≈ 5.7e-14` (per piece: ≤ 6ε for `e^c`,
//!   worst at `|c| = 1`, plus the product's rounding), inside the `64·ε·(D/h + n_c)` term of
//!   [`Exact`]'s bound and inside `1e-12`.
//!
//! ## Skipping
//!
//! [`Exact::new`] and [`ExactLayers::new`] also skip work whose result is provably `±0`,
//! without changing a bit of the optical depth (tested against the full walk,
//! [`Exact::without_skipping`], in tests/fog_skip.rs). What a skipped piece would have done is
//! replayed exactly: it adds `±0` to a sum that starts at `+0` (so it is never `−0`, and adding
//! `±0` leaves every other value unchanged), and it drops the carried vertical factor (the next
//! piece re-anchors by `libm::exp`), which the skip also does; skipped pieces are not visited,
//! so skipping is only applied by `optical_depth`, never by `trace`. The walk resumes by
//! [`crate::grid::dda2::Dda2Recip::advance_past`], in the state stepping would have reached (the
//! same cells and crossing times, bit for bit).
//! - **Empty cells**: a cell none of whose overlapping coefficients is non-zero integrates to
//!   0 and drops the carry. An [`Occupancy`] pyramid over the layer's piece cells gives, at such
//!   a cell, the largest aligned empty block around it and the bounding box of the occupied
//!   cells (the support of the non-zero coefficients' `φ_{j,k}`, clipped exactly on the cells
//!   the walk crosses), and [`Occupancy::empty_until`] the exit of the largest empty region
//!   around it that it finds: the block, a larger block whose occupied cells' bounding box the
//!   walk provably never enters (tested in the walk's own crossing times), or where the ray
//!   enters the occupied cells' box (the walk ends if it moves away from the box or misses
//!   it). The walk jumps there. A ray's cost then grows with the occupied cells and the blocks
//!   it crosses near them, not with the map's width; a ray missing the support costs one cell.
//! - **Underflowing vertical factor**: where the exact exponent `−λ·|y0r + dy·t|` is below
//!   `−768` (`t ≤ t_lo` or `t ≥ t_hi`,
//!   [`crate::fog::model::VerticalAlong::underflow_window`]), the computed one is below `−746`:
//!   with `λ·|y0r| ≤ 1e15` (checked per ray), `exponent_exact`'s absolute error is at most
//!   `4λε|y0r| + 4ε|e| ≤ 0.45 + 4ε|e|`, and the rounding of `t_lo`, `t_hi` moves the exact
//!   exponent by at most `3ε·(768 + λ|y0r|) ≤ 0.34`. `libm::exp` returns exactly 0 below
//!   `−745.14`, so a piece there has `e^{e(t_a)} = 0` — the carry cannot supply it instead:
//!   a carried value is the last anchor's `exp` times at most 31 factors `e^c`, within
//!   `e^{±1}` of `e^{e(t_a)}` by the same bounds, so below `1e-280` before such a piece and
//!   already dropped — and the piece integrates to `len·0·Σ r_k J_k = ±0` (`|c| > 1` pieces
//!   and unbounded ones likewise: `0·(finite)`). The sums are finite because the layer's
//!   coefficients are bounded (`|C| ≤ 1e200`, factor pieces `≤ 1e6`: [`LayerSkip`]); layers
//!   beyond that skip no underflow. Pieces before `t_lo` come first on their side (nothing
//!   pending, carry fresh): the walk starts past them; a piece starting after `t_hi` ends its
//!   side; a range entirely outside `(t_lo, t_hi)` returns `+0` at once. A horizontal ray's
//!   exponent is `−λ·|y0r|` at every `t`, bit for bit, so it is skipped whole when that is
//!   below `−768`.
//!
//! Error of one piece: `r`'s coefficients come from `P`'s (O(Σ|C|) for B-spline pieces on a
//! unit cell) by at most `2M` rounded multiply-adds each; the moments are accurate to
//! `4(L + 3)·ε` relative, and every term of `Σ r_k·J_k` is bounded by `|r_k|·e^{max(0, c)}/(k+1)`
//! — a few tens of ε relative to `len·e^{…}·Σ|r_k|/(k+1)`, the same form as
//! [`crate::num::expint`]'s bound.

use crate::fog::model::{FogModel, Layer, Vertical};
use crate::fog::occupancy::Occupancy;
use crate::fog::piece::infinite_piece;
use crate::fog::ray::Ray;
use crate::fog::ray_integrator::{RayIntegrator, TraceStep};
use crate::num::expint::{exp_moments_unchecked, piece_integral, MAX_LEN};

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
    layer_range_dispatch(layer, None, None, v, origin, ray, t0, t1, visit)
}

/// [`layer_optical_depth_range`] with the layer's [`CellCache`] (bit-identical results; the
/// cache only saves recomputing each cell's polynomial) and its [`LayerSkip`] (bit-identical
/// results; skipped pieces are not visited, so `skip` is only given where `visit` ignores its
/// calls). Both must have been built from `layer` ([`CellCache::build`], [`LayerSkip::build`]).
#[allow(clippy::too_many_arguments)]
fn layer_range_dispatch(
    layer: &Layer,
    cache: Option<&CellCache>,
    skip: Option<&LayerSkip>,
    v: &Vertical,
    origin: [f64; 2],
    ray: &Ray,
    t0: f64,
    t1: f64,
    mut visit: impl FnMut([usize; 2], f64, f64, f64),
) -> f64 {
    // a cache is built from its layer by the integrator that holds both (and borrows the model
    // immutably), so it fits; the check stays in debug builds
    debug_assert!(cache.map_or(true, |c| c.fits(layer)));
    debug_assert!(skip.map_or(true, |s| s.fits(layer)));
    let w = &mut visit;
    let order = match cache {
        Some(c) => Some(c.order()),
        None => fast_order(layer),
    };
    match order {
        Some(1) => layer_range::<1, 1, _>(layer, cache, skip, v, origin, ray, t0, t1, w),
        Some(2) => layer_range::<2, 3, _>(layer, cache, skip, v, origin, ray, t0, t1, w),
        Some(3) => layer_range::<3, 5, _>(layer, cache, skip, v, origin, ray, t0, t1, w),
        Some(4) => layer_range::<4, 7, _>(layer, cache, skip, v, origin, ray, t0, t1, w),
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
    let expo = |t: f64| va.exponent_exact(t);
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

/// The exact optical depth of the fog **as designed**: the fogmap's own spline S = Σ C·φφ
/// (whatever `levels` says) times ρ^Y, integrated piece by piece: the 2D DDA walks S's
/// polynomial cells, each cell's piece is split where the ray crosses `fog_y`, and
/// ∫(polynomial)·e^{affine} is computed by [`crate::num::expint`] — stable for λ·Δ → 0 (γ → 1,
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
///   few tens of ε relative to its own ∫|ρ| (see [`crate::num::expint`]).
///
/// Construction: [`Exact::new`] precomputes each cell's polynomial (a per-cell cache, while the
/// integrator borrows the model immutably, so the cache cannot go stale) and what lets a ray
/// skip provably-zero work ([`LayerSkip`]: the cells of the map that are empty, as an occupancy
/// pyramid, and where the vertical factor underflows); [`Exact::uncached`] computes the
/// polynomials as it goes and skips nothing (for one-off rays); [`Exact::without_skipping`]
/// integrates every crossed cell. All give bit-identical results.
/// The fields are private so that a cache can never be paired with another model.
pub struct Exact<'a> {
    model: &'a FogModel,
    cache: Option<CellCache>,
    skip: Option<LayerSkip>,
}

impl<'a> Exact<'a> {
    /// The integrator with the spline's cell polynomials precomputed (none for orders above 4
    /// or layers of more than 2²⁴ cached values, which are computed on the fly).
    ///
    /// See also [`Exact::uncached`] (no cache, bit-identical results).
    pub fn new(model: &'a FogModel) -> Exact<'a> {
        Exact {
            model,
            cache: CellCache::build(&model.spline),
            skip: LayerSkip::build(&model.spline),
        }
    }

    /// The integrator without a cache and without skipping (cheaper to build, slower per ray;
    /// same results).
    ///
    /// See also [`Exact::new`] (cached, skipping).
    pub fn uncached(model: &'a FogModel) -> Exact<'a> {
        Exact {
            model,
            cache: None,
            skip: None,
        }
    }

    /// The same integrator walking every crossed cell (no [`LayerSkip`]): the reference the
    /// skipping walk is compared with, bit for bit.
    pub fn without_skipping(self) -> Exact<'a> {
        Exact { skip: None, ..self }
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
            self.skip.as_ref(),
            &m.vertical,
            m.origin,
            ray,
            0.0,
            ray.t_max,
            |_, _, _, _| {},
        )
    }
    fn trace(&self, ray: &Ray) -> Vec<TraceStep> {
        trace_layers(self.model, std::slice::from_ref(&self.model.spline), ray)
    }
}

/// The exact optical depth of the **stored layers** (the pyramid, possibly truncated at its
/// borders) times ρ^Y: each layer integrated exactly over its own level's cells, as [`Exact`]
/// does for the spline, and the layers summed in a fixed order (coarsest first). Same error
/// bound as [`Exact`], with `R` the sum over layers of `∫|layer·ρ^Y|`. Constructed as [`Exact`]
/// is ([`ExactLayers::new`] with one cell cache and one [`LayerSkip`] per layer,
/// [`ExactLayers::uncached`], [`ExactLayers::without_skipping`]).
pub struct ExactLayers<'a> {
    model: &'a FogModel,
    caches: Vec<Option<CellCache>>,
    skips: Vec<Option<LayerSkip>>,
}

impl<'a> ExactLayers<'a> {
    /// The integrator with every layer's cell polynomials precomputed.
    ///
    /// See also [`ExactLayers::uncached`] (no caches, bit-identical results).
    pub fn new(model: &'a FogModel) -> ExactLayers<'a> {
        ExactLayers {
            model,
            caches: model.layers.iter().map(CellCache::build).collect(),
            skips: model.layers.iter().map(LayerSkip::build).collect(),
        }
    }

    /// The integrator without caches and without skipping (same results).
    ///
    /// See also [`ExactLayers::new`] (cached, skipping).
    pub fn uncached(model: &'a FogModel) -> ExactLayers<'a> {
        ExactLayers {
            model,
            caches: Vec::new(),
            skips: Vec::new(),
        }
    }

    /// The same integrator walking every crossed cell of every layer (no [`LayerSkip`]).
    pub fn without_skipping(self) -> ExactLayers<'a> {
        ExactLayers {
            skips: Vec::new(),
            ..self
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
                let s = self.skips.get(i).and_then(|s| s.as_ref());
                layer_range_dispatch(
                    l,
                    c,
                    s,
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
    fn trace(&self, ray: &Ray) -> Vec<TraceStep> {
        trace_layers(self.model, &self.model.layers, ray)
    }
}

/// [`Exact`]'s and [`ExactLayers`]' [`RayIntegrator::trace`]: every polynomial piece (cell, split at fog_y) of each of
/// `layers` in turn, with the piece's exact integral ([`layer_optical_depth_range`])
/// and the running sum. `layers = [model.spline]` traces [`Exact`], `model.layers`
/// [`ExactLayers`]; the last running sum equals their optical depth up to the order of
/// the additions (a few ε of `∫|ρ|`).
fn trace_layers(model: &FogModel, layers: &[Layer], ray: &Ray) -> Vec<TraceStep> {
    let mut out = Vec::new();
    let mut run = 0.0;
    for layer in layers {
        layer_optical_depth_range(
            layer,
            &model.vertical,
            model.origin,
            ray,
            0.0,
            ray.t_max,
            |cell, a, b, v| {
                run += v;
                out.push(TraceStep::new(
                    layer.name.clone(),
                    layer.level,
                    [cell[0] as i64, cell[1] as i64],
                    (a, b),
                    v,
                    run,
                ));
            },
        );
    }
    out
}

/// Pieces after which the carried vertical factor is recomputed by a libm `exp`.
pub const REANCHOR: usize = 32;

/// Largest number of pieces of a factor (ψ of order 8: 2·(2·8 − 1)).
pub(crate) const MAX_PIECES: usize = 32;

/// Most `f64` values one layer's [`CellCache`] may hold (128 MiB); larger layers are
/// integrated with cell polynomials computed on the fly (same results, bit for bit).
pub const CACHE_MAX_VALUES: usize = 1 << 24;

/// The order `M` of the fast path for this layer, if it takes it: both factors of the same
/// order `1..=4`, with 1 or 2 pieces per unit and at most [`MAX_PIECES`] pieces.
pub(crate) fn fast_order(layer: &Layer) -> Option<usize> {
    let (mx, mz) = (layer.fx.pieces[0].len(), layer.fz.pieces[0].len());
    let fits = |f: &crate::fog::basis::AxisPieces, m: usize| {
        (f.per_unit == 1 || f.per_unit == 2)
            && f.pieces.len() <= MAX_PIECES
            && f.pieces.iter().all(|q| q.len() == m)
    };
    (mx == mz && (1..=4).contains(&mx) && fits(&layer.fx, mx) && fits(&layer.fz, mz)).then_some(mx)
}

/// `f(a + b·σ)` for a polynomial of `M` coefficients (ascending), by Horner on polynomials.
#[inline(always)]
fn compose<const M: usize>(f: &[f64; M], a: f64, b: f64) -> [f64; M] {
    let mut r = [0.0; M];
    r[0] = f[M - 1];
    for k in (0..M - 1).rev() {
        // r ← r·(a + bσ) + f_k; r has degree M − 2 − k before the product, so its new top
        // coefficient is r_{len−1}·b alone (no `0·a +`: equal up to the sign of a zero)
        let len = M - 1 - k;
        r[len] = r[len - 1] * b;
        let mut i = len - 1;
        while i > 0 {
            r[i] = r[i] * a + r[i - 1] * b;
            i -= 1;
        }
        r[0] = r[0] * a + f[k];
    }
    r
}

/// `P(u0 + du·s, v0 + dv·s)` as `L = 2M − 1` coefficients in `s`, for the bivariate
/// `P(u, v) = Σ_b v^b·Σ_a p[b][a]·u^a`: each `v`-row composed with the `u` line, then Horner in
/// `v` on polynomials.
#[inline(always)]
fn compose2<const M: usize, const L: usize>(
    p: &[[f64; M]; M],
    u0: f64,
    du: f64,
    v0: f64,
    dv: f64,
) -> [f64; L] {
    let mut q = [0.0; L];
    let top = compose::<M>(&p[M - 1], u0, du);
    q[..M].copy_from_slice(&top);
    for b in (0..M - 1).rev() {
        let row = compose::<M>(&p[b], u0, du);
        // q ← q·(v0 + dv·s) + row; q has degree (M − 1) + (M − 2 − b) before the product (its
        // new top coefficient is q_{len−1}·dv alone, as in `compose`)
        let len = 2 * M - 2 - b;
        q[len] = q[len - 1] * dv;
        let mut i = len - 1;
        while i > 0 {
            q[i] = q[i] * v0 + q[i - 1] * dv;
            i -= 1;
        }
        q[0] *= v0;
        for a in 0..M {
            q[a] += row[a];
        }
    }
    q
}

/// The (coefficient index, piece index) pairs of one axis' basis functions that are non-zero on
/// piece cell `cell` — [`Layer::contributors`] for `per_unit ∈ {1, 2}` with shifts instead of
/// integer divisions (`pu` pieces per unit, `np` pieces, `n` coefficients). Returns the count.
#[inline(always)]
fn gather(
    pu: usize,
    np: usize,
    n: usize,
    periodic: bool,
    cell: usize,
    out: &mut [(usize, usize); 2 * crate::fog::basis::MAX_ORDER],
) -> usize {
    let shift = pu - 1; // pu = 1 or 2
    let mut k = 0;
    let mut p = cell & shift;
    while p < np {
        // piece p of coefficient j covers piece cell j·pu + p
        if cell >= p {
            let j = (cell - p) >> shift;
            // periodic: cell < n·pu, so j < n already
            if j < n {
                out[k] = (j, p);
                k += 1;
            }
        } else if periodic {
            let mut back = (p - cell + shift) >> shift;
            while back >= n {
                back -= n;
            }
            out[k] = (if back == 0 { 0 } else { n - back }, p);
            k += 1;
        }
        p += pu;
    }
    k
}

/// One layer's factors in fixed-size storage, with what `cell_poly` needs.
struct LayerCtx<'l, const M: usize> {
    fx: [[f64; M]; MAX_PIECES],
    fz: [[f64; M]; MAX_PIECES],
    npx: usize,
    npz: usize,
    pux: usize,
    puz: usize,
    cols: usize,
    rows: usize,
    periodic: bool,
    coefs: &'l [f64],
}

impl<'l, const M: usize> LayerCtx<'l, M> {
    fn new(layer: &'l Layer) -> Self {
        let pieces = |f: &crate::fog::basis::AxisPieces| {
            let mut p = [[0.0; M]; MAX_PIECES];
            for (dst, src) in p.iter_mut().zip(&f.pieces) {
                dst.copy_from_slice(&src[..M]);
            }
            p
        };
        LayerCtx {
            fx: pieces(&layer.fx),
            fz: pieces(&layer.fz),
            npx: layer.fx.pieces.len(),
            npz: layer.fz.pieces.len(),
            pux: layer.fx.per_unit,
            puz: layer.fz.per_unit,
            cols: layer.cols,
            rows: layer.rows,
            periodic: layer.boundary == crate::fog::model::LayerExtension::Periodic,
            coefs: &layer.coefs,
        }
    }
}

/// The bivariate polynomial `P(u, v) = Σ_ij C_ij·X_j(u)·Z_i(v)` of piece cell `cell` as
/// `p[b][a]` (coefficient of `u^a·v^b`, cell-local `u, v ∈ [0, 1)`), summed over z rows then x
/// columns in gather order; `None` if every overlapping coefficient is 0.
#[inline(always)]
fn cell_poly<const M: usize>(ctx: &LayerCtx<M>, cell: [usize; 2]) -> Option<[[f64; M]; M]> {
    let mut xs = [(0usize, 0usize); 2 * crate::fog::basis::MAX_ORDER];
    let mut zs = [(0usize, 0usize); 2 * crate::fog::basis::MAX_ORDER];
    let nx = gather(ctx.pux, ctx.npx, ctx.cols, ctx.periodic, cell[0], &mut xs);
    let nz = gather(ctx.puz, ctx.npz, ctx.rows, ctx.periodic, cell[1], &mut zs);
    let mut p = [[0.0; M]; M];
    let mut any = false;
    for &(i, pz) in &zs[..nz] {
        let base = i * ctx.cols;
        // the row polynomial Σ_j C_ij X_j(u)
        let mut row = [0.0; M];
        let mut nonzero = false;
        for &(j, px) in &xs[..nx] {
            let c = ctx.coefs[base + j];
            if c != 0.0 {
                nonzero = true;
                for a in 0..M {
                    row[a] += c * ctx.fx[px][a];
                }
            }
        }
        if !nonzero {
            continue;
        }
        any = true;
        let z = &ctx.fz[pz];
        for b in 0..M {
            for a in 0..M {
                p[b][a] += z[b] * row[a];
            }
        }
    }
    any.then_some(p)
}

/// Each piece cell's bivariate polynomial (`cell_poly`) of one layer, computed once: what
/// [`Exact::new`] and [`ExactLayers::new`] build. It borrows nothing; the
/// integrators that hold it borrow their [`FogModel`] immutably, so the layer cannot
/// change while the cache is in use.
#[derive(Clone, Debug)]
pub struct CellCache {
    m: usize,
    dims: [usize; 2],
    /// `m²` values per cell, row-major cells (`cell[1]·dims[0] + cell[0]`).
    poly: Vec<f64>,
    /// Whether the cell has a non-zero coefficient.
    nonzero: Vec<bool>,
}

impl CellCache {
    /// The cache of `layer`, or `None` where the fast path does not apply (orders above 4,
    /// mixed orders) or it would exceed [`CACHE_MAX_VALUES`].
    pub fn build(layer: &Layer) -> Option<CellCache> {
        match fast_order(layer)? {
            1 => Self::build_m::<1>(layer),
            2 => Self::build_m::<2>(layer),
            3 => Self::build_m::<3>(layer),
            4 => Self::build_m::<4>(layer),
            _ => None,
        }
    }

    fn build_m<const M: usize>(layer: &Layer) -> Option<CellCache> {
        let dims = layer.piece_grid().dims;
        let cells = dims[0].checked_mul(dims[1])?;
        if cells.checked_mul(M * M)? > CACHE_MAX_VALUES {
            return None;
        }
        let ctx = LayerCtx::<M>::new(layer);
        let mut poly = vec![0.0; cells * M * M];
        let mut nonzero = vec![false; cells];
        for cz in 0..dims[1] {
            for cx in 0..dims[0] {
                let k = cz * dims[0] + cx;
                if let Some(p) = cell_poly::<M>(&ctx, [cx, cz]) {
                    nonzero[k] = true;
                    for (b, row) in p.iter().enumerate() {
                        poly[k * M * M + b * M..][..M].copy_from_slice(row);
                    }
                }
            }
        }
        Some(CellCache {
            m: M,
            dims,
            poly,
            nonzero,
        })
    }

    /// The order `M` it was built for.
    pub(crate) fn order(&self) -> usize {
        self.m
    }

    /// Whether this cache was built for `layer`'s order and piece grid.
    pub(crate) fn fits(&self, layer: &Layer) -> bool {
        fast_order(layer) == Some(self.m) && layer.piece_grid().dims == self.dims
    }

    #[inline(always)]
    fn get<const M: usize>(&self, cell: [usize; 2]) -> Option<[[f64; M]; M]> {
        let k = cell[1] * self.dims[0] + cell[0];
        if !self.nonzero[k] {
            return None;
        }
        let src = &self.poly[k * M * M..][..M * M];
        let mut p = [[0.0; M]; M];
        for b in 0..M {
            p[b].copy_from_slice(&src[b * M..][..M]);
        }
        Some(p)
    }
}

/// What the exact kernel may skip on one layer without changing a bit of its result (module
/// documentation, "Skipping"): the layer's empty piece cells as an [`Occupancy`] pyramid (a
/// cell is empty when every coefficient overlapping it is 0, exactly where `cell_poly` finds
/// no polynomial), and whether its coefficients are small enough (`|C| ≤ 1e200`, factor pieces
/// `≤ 1e6`) that every piece's polynomial part is finite, so that a piece whose vertical
/// factor underflows to 0 integrates to ±0. Built by [`Exact::new`] and [`ExactLayers::new`].
#[derive(Clone, Debug)]
pub struct LayerSkip {
    occupancy: Occupancy,
    underflow: bool,
}

impl LayerSkip {
    /// The skip data of `layer`, or `None` where the fast path does not apply
    /// ([`CellCache::build`]'s condition on the factors).
    pub fn build(layer: &Layer) -> Option<LayerSkip> {
        fast_order(layer)?;
        let dims = layer.piece_grid().dims;
        let periodic = layer.boundary == crate::fog::model::LayerExtension::Periodic;
        let (pux, npx, puz, npz) = (
            layer.fx.per_unit,
            layer.fx.pieces.len(),
            layer.fz.per_unit,
            layer.fz.pieces.len(),
        );
        let (cols, rows) = (layer.cols, layer.rows);
        if layer.coefs.len() != cols.checked_mul(rows)? {
            return None;
        }
        let nonzero: Vec<bool> = layer.coefs.iter().map(|&c| c != 0.0).collect();
        // separably, as `cell_poly` gathers: row i has a non-zero coefficient overlapping
        // piece column cx, then piece cell (cx, cz) has one in a row overlapping cz
        let mut buf = [(0usize, 0usize); 2 * crate::fog::basis::MAX_ORDER];
        let xs: Vec<Vec<usize>> = (0..dims[0])
            .map(|cx| {
                let n = gather(pux, npx, cols, periodic, cx, &mut buf);
                buf[..n].iter().map(|&(j, _)| j).collect()
            })
            .collect();
        let mut row_occ = vec![false; rows * dims[0]];
        for i in 0..rows {
            let c = &nonzero[i * cols..][..cols];
            if !c.iter().any(|&b| b) {
                continue;
            }
            for (cx, js) in xs.iter().enumerate() {
                row_occ[i * dims[0] + cx] = js.iter().any(|&j| c[j]);
            }
        }
        let mut occ = vec![false; dims[0].checked_mul(dims[1])?];
        for cz in 0..dims[1] {
            let n = gather(puz, npz, rows, periodic, cz, &mut buf);
            let out = &mut occ[cz * dims[0]..][..dims[0]];
            for &(i, _) in &buf[..n] {
                for (o, &r) in out.iter_mut().zip(&row_occ[i * dims[0]..][..dims[0]]) {
                    *o |= r;
                }
            }
        }
        let max_c = layer.coefs.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let max_f = [&layer.fx, &layer.fz]
            .iter()
            .flat_map(|f| f.pieces.iter().flatten())
            .fold(0.0f64, |m, c| m.max(c.abs()));
        Some(LayerSkip {
            occupancy: Occupancy::from_cells(dims, occ)?,
            underflow: max_c <= 1e200 && max_f <= 1e6,
        })
    }

    /// The layer's occupancy pyramid over its piece cells.
    pub fn occupancy(&self) -> &Occupancy {
        &self.occupancy
    }

    /// Whether this was built for `layer`'s piece grid.
    pub(crate) fn fits(&self, layer: &Layer) -> bool {
        layer.piece_grid().dims == self.occupancy.dims()
    }

    /// The parameter up to which the walk `it`, having just left cell `cell`, crosses empty
    /// cells only; `None` if `cell` is occupied ([`Occupancy::empty_until`]).
    #[inline(always)]
    fn empty_until(&self, it: &crate::grid::dda2::Dda2Recip, cell: [usize; 2]) -> Option<f64> {
        let dir = [it.direction(0), it.direction(1)];
        let exit = |a, i: usize| it.exit_crossing(a, i as i64);
        self.occupancy.empty_until(cell, dir, exit, exit)
    }
}

/// The carried vertical factor e^{e(t)} of the exact kernel (module documentation): valid at
/// the next piece's start while `n > 0`, re-anchored by `libm::exp` every [`REANCHOR`] pieces.
struct Carry {
    e: f64,
    n: usize,
    /// The position it is valid at (checked in debug builds only).
    t: f64,
}

impl Carry {
    /// Finishes two consecutive regular pieces, their moments evaluated side by side (pairs
    /// measured fastest on the equal-error bench; batches of 4 spilled registers and were
    /// ≈ 25 % slower), visiting and summing them in order.
    #[inline(always)]
    fn pair<const L: usize, F: FnMut([usize; 2], f64, f64, f64)>(
        &mut self,
        a: &Pending<L>,
        b: &Pending<L>,
        expo: &impl Fn(f64) -> f64,
        visit: &mut F,
        sum: &mut f64,
    ) {
        let ma = exp_moments_unchecked::<L>(a.c);
        let mb = exp_moments_unchecked::<L>(b.c);
        self.emit(a, ma, expo, visit, sum);
        self.emit(b, mb, expo, visit, sum);
    }

    /// Finishes one regular piece (a pair's first whose second never came).
    #[inline(always)]
    fn one<const L: usize, F: FnMut([usize; 2], f64, f64, f64)>(
        &mut self,
        a: &Pending<L>,
        expo: &impl Fn(f64) -> f64,
        visit: &mut F,
        sum: &mut f64,
    ) {
        self.emit(a, exp_moments_unchecked::<L>(a.c), expo, visit, sum);
    }

    /// The piece's integral from its moments `(J, e^c)` ([`Pending::finish`]), visited and
    /// added to `sum`.
    #[inline(always)]
    fn emit<const L: usize, F: FnMut([usize; 2], f64, f64, f64)>(
        &mut self,
        q: &Pending<L>,
        (mom, ec): ([f64; L], f64),
        expo: &impl Fn(f64) -> f64,
        visit: &mut F,
        sum: &mut f64,
    ) {
        let v = q.finish(&mom, ec, self, expo);
        visit(q.cell, q.sa, q.sb, v);
        *sum += v;
    }
}

/// A regular piece of the exact kernel waiting for its moments: ρ^XZ along it from the far end
/// (`r`), its length and the exponent's change `c` along it (`|c| ≤ 1`).
#[derive(Clone, Copy)]
struct Pending<const L: usize> {
    cell: [usize; 2],
    sa: f64,
    sb: f64,
    len: f64,
    c: f64,
    r: [f64; L],
}

impl<const L: usize> Pending<L> {
    const EMPTY: Pending<L> = Pending {
        cell: [0, 0],
        sa: 0.0,
        sb: 0.0,
        len: 0.0,
        c: 0.0,
        r: [0.0; L],
    };

    /// The piece's integral `len·e^{e(sa)}·Σ r_k J_k(c)` from its moments, advancing the carry.
    #[inline(always)]
    fn finish(
        &self,
        mom: &[f64; L],
        ec: f64,
        carry: &mut Carry,
        expo: &impl Fn(f64) -> f64,
    ) -> f64 {
        let ea = if carry.n > 0 && carry.n < REANCHOR {
            debug_assert!(carry.t == self.sa, "DDA steps are contiguous");
            carry.e
        } else {
            carry.n = 0;
            libm::exp(expo(self.sa))
        };
        let mut s = self.r[0] * mom[0];
        for k in 1..L {
            s += self.r[k] * mom[k];
        }
        let next = ea * ec;
        if next >= 1e-280 {
            carry.e = next;
            carry.n += 1;
            if cfg!(debug_assertions) {
                carry.t = self.sb;
            }
        } else {
            carry.n = 0;
        }
        self.len * ea * s
    }
}

/// The fast path of [`layer_optical_depth_range`] for order `M` (both
/// factors of `M` coefficients per piece); `L = 2M − 1` is the length of ρ^XZ along a segment.
/// `cache` and `skip`, when given, must be the layer's own ([`CellCache::fits`],
/// [`LayerSkip::fits`]); with `skip`, the pieces it skips are not visited.
#[allow(clippy::too_many_arguments)]
pub(crate) fn layer_range<const M: usize, const L: usize, F: FnMut([usize; 2], f64, f64, f64)>(
    layer: &Layer,
    cache: Option<&CellCache>,
    skip: Option<&LayerSkip>,
    v: &Vertical,
    origin: [f64; 2],
    ray: &Ray,
    t0: f64,
    t1: f64,
    visit: &mut F,
) -> f64 {
    debug_assert!(L == 2 * M - 1);
    debug_assert!(cache.map_or(true, |c| c.m == M));
    let grid = layer.piece_grid();
    let p = [ray.origin.x - origin[0], ray.origin.z - origin[1]];
    let d = [ray.dir.x, ray.dir.z];
    let along = v.along(ray.origin.y, ray.dir.y);
    let (y0r, dy, t_split) = (along.y0r, along.dy, along.t_split);
    let expo = |t: f64| along.exponent_exact(t);
    // pieces inside t ≤ t_lo or t ≥ t_hi integrate to ±0 and leave the carry dropped
    let (t_lo, t_hi) = match skip {
        Some(s) if s.underflow => along.underflow_window(),
        _ => (f64::NEG_INFINITY, f64::INFINITY),
    };
    if t1 <= t_lo || t0 >= t_hi {
        // every piece integrates to ±0, and a sum of zeros from +0 is +0
        return 0.0;
    }
    if skip.is_some_and(|s| s.occupancy.bbox().is_none()) {
        // no cell of the layer holds a non-zero coefficient: every piece integrates to 0
        return 0.0;
    }
    // consulted before computing a cell's polynomial (with a cache, its own test is as cheap)
    let occupancy = match cache {
        None => skip.map(|s| &s.occupancy),
        Some(_) => None,
    };
    // the ray in the piece grid's units (cell-local coordinate = pl − index + dl·t)
    let pl = [
        (p[0] - grid.min[0]) / grid.cell[0],
        (p[1] - grid.min[1]) / grid.cell[1],
    ];
    let dl = [d[0] / grid.cell[0], d[1] / grid.cell[1]];
    // slope of the exponent above and below fog_y (0 for γ = 1 or horizontal rays)
    let slope = if v.lambda == 0.0 || dy == 0.0 {
        0.0
    } else {
        -v.lambda * dy
    };
    // the factors in fixed-size storage, only where cell polynomials are computed on the fly,
    // built at the first cell that needs it
    let mut ctx: Option<LayerCtx<M>> = None;
    let mut qbuf = [0.0; MAX_LEN];
    let mut sum = 0.0;
    // ρ^Y's exponent is affine in t on each side of fog_y: each side is traversed on its own,
    // so a piece is exactly one DDA step and the exponent's slope has one sign per side
    let split = t_split > t0 && t_split < t1;
    let sides = [(t0, if split { t_split } else { t1 }), (t_split, t1)];
    for &(ra, rb) in &sides[..1 + split as usize] {
        // the side of fog_y: y0r + dy·t at an interior point (its sign is constant inside), or
        // for an unbounded side the direction the ray moves to
        let above = if rb.is_finite() {
            y0r + dy * (0.5 * ra + 0.5 * rb) >= 0.0
        } else if dy != 0.0 {
            dy > 0.0
        } else {
            y0r >= 0.0
        };
        let kappa = if above { slope } else { -slope };
        // carried e^{e(t)}: valid at the next piece's start when `carry.n > 0` (the DDA's
        // steps are contiguous, t_enter = the previous t_exit); restarts on each side
        let mut carry = Carry {
            e: 0.0,
            n: 0,
            t: f64::NAN,
        };
        // Regular pieces (finite, |c| ≤ 1, non-zero cell) go in pairs: the first waits in
        // `prev` (while `waiting`) so that the moments of two consecutive pieces are evaluated
        // side by side — two independent dependency chains the CPU overlaps — and both are then
        // finished, visited and summed in order (the same operations in the same order as one
        // at a time: bit-identical).
        let mut prev = Pending::<L>::EMPTY;
        let mut waiting = false;
        let mut walk = grid.traverse_recip(p, d, ra, rb);
        // the pieces before t_lo are zeros that drop the carry: at a side's start nothing is
        // pending and the carry is fresh, so skipping them changes nothing
        walk.advance_past(t_lo);
        // whether the walk just jumped (or starts): the next cell is then likely empty too
        let mut after_jump = true;
        while let Some(step) = walk.next() {
            let (sa, sb) = (step.t_enter, step.t_exit);
            if !(sb > sa) {
                continue;
            }
            if sa >= t_hi {
                // this piece and every later one integrate to ±0
                break;
            }
            let cell = step.cell;
            // after a jump, the pyramid from the top down first: on a large map cheaper than
            // the cache's or the level-0 bit's read (an empty cell for one is empty for the
            // others: `LayerSkip`)
            let empty_until = match skip {
                Some(s) if after_jump => s.empty_until(&walk, cell),
                _ => None,
            };
            let poly = match cache {
                _ if empty_until.is_some() => None,
                _ if occupancy.is_some_and(|o| !o.occupied(cell)) => None,
                Some(c) => c.get::<M>(cell),
                None => cell_poly::<M>(ctx.get_or_insert_with(|| LayerCtx::new(layer)), cell),
            };
            after_jump = false;
            // (through i64: the same value for any index < 2⁶³, one signed conversion instead of
            // the unsigned sequence x86-64 needs)
            let (cxf, czf) = (pl[0] - cell[0] as i64 as f64, pl[1] - cell[1] as i64 as f64);
            let local = |t: f64| -> [f64; 2] { [cxf + dl[0] * t, czf + dl[1] * t] };
            let len = sb - sa;
            // the exponent's change along the piece
            let c = kappa * len;
            let regular = sb.is_finite() & (c.abs() <= 1.0);
            if let (Some(poly), true) = (poly, regular) {
                // ρ^XZ from the far end backwards: r(s) = P(local(sb) − s·(ux, uz))
                let (ux, uz) = (dl[0] * len, dl[1] * len);
                let b = local(sb);
                let r = compose2::<M, L>(&poly, b[0], -ux, b[1], -uz);
                let q = Pending {
                    cell,
                    sa,
                    sb,
                    len,
                    c,
                    r,
                };
                if waiting {
                    carry.pair(&prev, &q, &expo, visit, &mut sum);
                } else {
                    prev = q;
                }
                waiting = !waiting;
                continue;
            }
            // an irregular piece: a pending one goes first
            if waiting {
                carry.one(&prev, &expo, visit, &mut sum);
                waiting = false;
            }
            carry.n = 0;
            let val = match poly {
                // ρ^XZ ≡ 0 on this cell: the piece integrates to 0 (the carry is dropped), and
                // so does every piece up to the end of the empty region around it
                None => {
                    if let Some(s) = skip {
                        let tau = empty_until.or_else(|| s.empty_until(&walk, cell));
                        walk.advance_past(tau.unwrap_or(f64::NEG_INFINITY));
                        after_jump = true;
                    }
                    0.0
                }
                Some(_) if sb.is_infinite() => {
                    infinite_piece(layer, cell, local(sa), v, y0r + dy * sa, dy, &mut qbuf)
                }
                Some(poly) => {
                    let (ux, uz) = (dl[0] * len, dl[1] * len);
                    let a = local(sa);
                    let q = compose2::<M, L>(&poly, a[0], ux, a[1], uz);
                    qbuf[..L].copy_from_slice(&q);
                    piece_integral(&qbuf[..L], len, expo(sa), expo(sb))
                }
            };
            visit(cell, sa, sb, val);
            sum += val;
        }
        if waiting {
            carry.one(&prev, &expo, visit, &mut sum);
        }
    }
    sum
}
