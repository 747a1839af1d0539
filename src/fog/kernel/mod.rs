//! The fog kernel: the exact integral of one layer times ρ^Y along a ray, [`LayerKernel`] (the
//! layer with the fog's vertical profile and origin, and optionally the layer's [`CellCache`]
//! and [`LayerSkip`]). Every exact computation of the fog goes through it: the exact
//! integrators ([`crate::fog::Exact`], over the fogmap's spline or the stored layers), the
//! sparse and non-regular traversals' exact pieces, the sun's shading and `fog trace`.
//!
//! Files: this one holds the context and its order dispatch with the order-generic path;
//! `fast` the order-specialised path (below), [`cell_cache`] the per-cell polynomials and
//! [`skip`] what a ray may skip.
//!
//! ## The fast path
//!
//! The hot loop, specialised at compile time for the B-spline order `M` (1 to 4; higher orders
//! take the generic path).
//!
//! Per crossed polynomial cell it computes what the generic path computes — ρ^XZ restricted to
//! the cell composed with the ray's affine parametrisation (degree 2(M − 1) in the piece
//! parameter), times ρ^Y integrated in closed form — in this form, exact to rounding:
//! - **the cell's bivariate polynomial** `P(u, v) = Σ_{a,b<M} p_ba·u^a·v^b` in cell-local
//!   coordinates `(u, v) ∈ [0, 1)²` (`cell_poly`: `Σ_ij C_ij·X_j(u)·Z_i(v)` over the cell's
//!   overlapping coefficients, in a fixed order) is either read from a [`CellCache`] built once
//!   per integrator ([`crate::fog::Exact::new`], [`crate::fog::Exact::layers`]) or computed on
//!   the fly by the same function — so the two give bit-identical results; a cell with no non-zero
//!   coefficient is skipped before any polynomial work;
//! - a piece costs composing `P` with the ray line, started at the piece's **far** end and run
//!   backwards (`r(s) = P(exit − s·(exit − entry))`, `compose2`), and the moments
//!   `J_k(c) = ∫_0^1 s^k e^{c(1−s)} ds` of [`crate::num::expint::exp_moments`] (φ-functions by a
//!   12- or 24-term Estrin polynomial and a forward recurrence, no division, no libm call):
//!   `∫ piece = len·e^{e(t_a)}·Σ_k r_k·J_k(c)` with `c = de/dt·len` the exponent's change along
//!   the piece, and the same recurrence gives `e^c`;
//! - **each side of `fog_y` is traversed on its own** (ρ^Y's exponent is affine there), so a
//!   piece is exactly one step of the division-free DDA ([`crate::grid::dda2::Dda2Fast`])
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
//!   [`crate::fog::Exact`]'s bound and inside `1e-12`.
//!
//! ## Skipping
//!
//! With a [`LayerSkip`] ([`crate::fog::Exact::new`], [`crate::fog::Exact::layers`]) the kernel
//! skips work whose result is provably `±0`, without changing a bit of the optical depth (tested
//! against the full walk, [`crate::fog::Exact::without_skipping`], in tests/fog_skip.rs). What a
//! skipped piece would have done is replayed exactly: it adds `±0` to a sum that starts at `+0`
//! (so it is never `−0`, and adding `±0` leaves every other value unchanged), and it drops the
//! carried vertical factor (the next piece re-anchors by `libm::exp`), which the skip also does;
//! skipped pieces are not visited, so skipping is only applied by [`crate::fog::Exact`]'s
//! `optical_depth`, never by `trace`. The walk resumes by
//! [`crate::grid::dda2::Dda2Fast::advance_past`], in the state stepping would have reached (the
//! same cells and crossing times, bit for bit).
//! - **Empty cells**: a cell none of whose overlapping coefficients is non-zero integrates to 0 and
//!   drops the carry. An occupancy pyramid
//!   ([`OccupancyPyramid`](crate::fog::occupancy::OccupancyPyramid)) over the layer's piece cells
//!   gives, at such a cell, the largest aligned empty block around it and the bounding box of the
//!   occupied cells (the support of the non-zero coefficients' `φ_{j,k}`, clipped exactly on the
//!   cells the walk crosses), and
//!   [`OccupancyPyramid::empty_until`](crate::fog::occupancy::OccupancyPyramid::empty_until) the
//!   exit of the largest empty region around it that it finds: the block, a larger block whose
//!   occupied cells' bounding box the walk provably never enters (tested in the walk's own crossing
//!   times), or where the ray enters the occupied cells' box (the walk ends if it moves away from
//!   the box or misses it). The walk jumps there. A ray's cost then grows with the occupied cells
//!   and the blocks it crosses near them, not with the map's width; a ray missing the support costs
//!   one cell.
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

pub mod cell_cache;
mod fast;
pub mod skip;

pub use cell_cache::{CellCache, CACHE_MAX_VALUES};
pub use fast::REANCHOR;
pub use skip::LayerSkip;

use crate::fog::model::{FogModel, Layer, Vertical, VerticalAlong};
use crate::fog::piece::infinite_piece;
use crate::fog::ray::Ray;
use crate::num::expint::{piece_integral, MAX_LEN};
use cell_cache::fast_order;

/// A stretch `t ∈ [t0, t1]` of a ray in fog-local coordinates: what both paths of
/// [`LayerKernel::range`] walk.
#[derive(Clone, Copy)]
struct Span {
    /// The ray's horizontal origin relative to the fog's origin (x, z).
    p: [f64; 2],
    /// The ray's horizontal direction (x, z).
    d: [f64; 2],
    /// ρ^Y along the ray.
    along: VerticalAlong,
    t0: f64,
    t1: f64,
}

/// The exact integral of one layer times ρ^Y along rays (see [`crate::fog::Exact`] for the
/// error bound): the layer, the vertical profile and the fog's world origin (the computation
/// runs in fog-local coordinates), with the layer's [`CellCache`] and [`LayerSkip`] where an
/// integrator built them (bit-identical results either way).
#[derive(Clone, Copy)]
pub struct LayerKernel<'a> {
    layer: &'a Layer,
    vertical: &'a Vertical,
    origin: [f64; 2],
    cache: Option<&'a CellCache>,
    skip: Option<&'a LayerSkip>,
}

impl<'a> LayerKernel<'a> {
    /// The kernel of `layer` under the vertical profile `vertical`, in a fog whose world origin
    /// is `origin`; cell polynomials are computed as the walk goes and nothing is skipped.
    ///
    /// See also [`LayerKernel::of`] (a layer of a model, with the model's profile and origin).
    pub fn new(layer: &'a Layer, vertical: &'a Vertical, origin: [f64; 2]) -> LayerKernel<'a> {
        LayerKernel {
            layer,
            vertical,
            origin,
            cache: None,
            skip: None,
        }
    }

    /// The kernel of `layer` (the model's spline or one of its layers) with `model`'s vertical
    /// profile and origin.
    pub fn of(model: &'a FogModel, layer: &'a Layer) -> LayerKernel<'a> {
        LayerKernel::new(layer, &model.vertical, model.origin)
    }

    /// The same kernel with the layer's [`CellCache`] (bit-identical results; the cache only
    /// saves recomputing each cell's polynomial) and its [`LayerSkip`] (bit-identical results;
    /// skipped pieces are not visited, so `skip` is only given where the visits are ignored).
    /// Both must have been built from the kernel's layer ([`CellCache::build`],
    /// [`LayerSkip::build`]; checked in debug builds).
    pub(crate) fn with_prepared(
        self,
        cache: Option<&'a CellCache>,
        skip: Option<&'a LayerSkip>,
    ) -> LayerKernel<'a> {
        // a cache is built from its layer by the integrator that holds both (and borrows the
        // model immutably), so it fits; the check stays in debug builds
        debug_assert!(cache.is_none_or(|c| c.fits(self.layer)));
        debug_assert!(skip.is_none_or(|s| s.fits(self.layer)));
        LayerKernel {
            cache,
            skip,
            ..self
        }
    }

    /// The layer integrated.
    pub fn layer(&self) -> &'a Layer {
        self.layer
    }

    /// `∫ layer·ρ^Y ds` over the whole ray, `t ∈ [0, t_max]`.
    pub fn optical_depth(&self, ray: &Ray) -> f64 {
        self.range(ray, 0.0, ray.t_max, |_, _, _, _| {})
    }

    /// `∫ layer·ρ^Y ds` over `t ∈ [t0, t1]`, calling `visit(cell, t_enter, t_exit, integral)`
    /// for each polynomial piece (used by `fog trace`; pieces a [`LayerSkip`] skips are not
    /// visited).
    pub fn range(
        &self,
        ray: &Ray,
        t0: f64,
        t1: f64,
        mut visit: impl FnMut([usize; 2], f64, f64, f64),
    ) -> f64 {
        let w = &mut visit;
        let span = Span {
            p: [ray.origin.x - self.origin[0], ray.origin.z - self.origin[1]],
            d: [ray.dir.x, ray.dir.z],
            along: self.vertical.along(ray.origin.y, ray.dir.y),
            t0,
            t1,
        };
        let order = match self.cache {
            Some(c) => Some(c.order()),
            None => fast_order(self.layer),
        };
        match order {
            Some(1) => self.range_fast::<1, 1, _>(&span, w),
            Some(2) => self.range_fast::<2, 3, _>(&span, w),
            Some(3) => self.range_fast::<3, 5, _>(&span, w),
            Some(4) => self.range_fast::<4, 7, _>(&span, w),
            _ => self.range_generic(&span, w),
        }
    }

    /// The order-generic path of [`LayerKernel::range`] (orders above 4, or factors of
    /// different orders): the same integral, without the carried vertical factor.
    fn range_generic<F: FnMut([usize; 2], f64, f64, f64)>(
        &self,
        span: &Span,
        visit: &mut F,
    ) -> f64 {
        let (layer, v) = (self.layer, self.vertical);
        let grid = layer.piece_grid();
        let Span {
            p,
            d,
            along: va,
            t0,
            t1,
        } = *span;
        // altitude relative to fog_y: yr(t) = y0r + dy·t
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
}
