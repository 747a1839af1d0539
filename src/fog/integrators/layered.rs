//! The thesis' layered traversal (Algorithm 9, eq. 8.9–8.19): per pyramid level, a 2D
//! cell-by-cell walk over that level's cells (cell size `h_l`) from the entry to the exit point
//! of the fog's box ∩ slab, summing in each cell the `dx × dy` overlapping basis functions of
//! every layer of the level (eq. 8.18), with the vertical factor of eq. 8.11 (as stated, with its
//! dimensional fix, or exactly) and detail culling `d_max_l = d_ref·μ^l` (eq. 8.19, measured
//! along the ray from its origin, the camera; level-0 layers — approximation and coarsest
//! details — always kept).
//!
//! Two ways to get each cell's basis-function integrals:
//! - [`PatchEval::Exact`] (`exact-patch`): exact integrals of the overlapping pieces (the cell is
//!   split at ψ's half-knots, and at `fog_y` for the exact vertical form). With
//!   [`VerticalForm::Exact`] and no culling/slab this equals [`Exact::layers`](super::Exact::layers) to rounding;
//!   with the other forms the difference *is* the error of eq. 8.11.
//! - [`PatchEval::Table`] (`thesis`): the sampled patch tables of 8.3.2.2, looked up with the
//!   table's own snapping rule (see `crate::patch`).
//!
//! Error model: `exact-patch` with the exact vertical form: as [`Exact`](super::Exact). Eq. 8.11 as
//! stated multiplies `∫ρ^XZ dt` by `∫ρ^Y dt` over each cell segment — a length too many: its
//! result scales with the segment lengths (not even dimensionally an optical depth); the fixed
//! form uses the mean of ρ^Y over the segment, whose error is `O(λ·Δt)` relative per cell
//! (second order where ρ^XZ is locally constant). Slab truncation drops at most
//! `tol·∫ρ^XZ dt` outside `|y − fog_y| ≤ H`.
//!
//! Early termination (8.3.4) stops a ray once its running optical depth reaches
//! `−ln(T_stop)`. It is only offered where the integrand is provably non-negative — every layer a
//! φφ layer (B-splines are ≥ 0) with non-negative coefficients — because a later negative
//! contribution could otherwise lower the sum again; wavelet layers (ψ changes sign) never
//! qualify, and deconstructed (P_det) layers qualify only if their coefficients are ≥ 0, which
//! 8.3.4's claim ("each new cell will only add opacity") does not guarantee.
//!
//! ## Skipping
//!
//! [`Layered::new`] also skips work whose result is provably `+0`, without changing a bit of
//! any output (tested against [`Layered::without_skipping`] in tests/fog_skip_layered.rs). A
//! level cell is *empty* when no layer of the level has a non-zero coefficient among the basis
//! functions either patch path gathers there (an [`Occupancy`] pyramid per level, built once).
//! - **Every walk, every arithmetic** ([`Layered::walk_in`], [`Layered::walk_device_in`],
//!   traces): at an empty cell the sampled-table path does not gather terms — every term has
//!   `c = 0`, which the sum skips anyway, so the loop would add nothing. The exact-patch path
//!   sets the cell's integral to `+0` when the cell is finite and `|t| ≤ 1e140` at its ends
//!   and, for the exact vertical form, the exponents there are `≥ −1e300`: then each piece is
//!   `len·e^{e0}·∫0·e^{cσ} = ±0` (finite length, finite `c`), and their sum from `+0` is `+0`,
//!   which the full walk computes too. The cell's crossing times, visit and vertical factor
//!   (`+0` skips it) are unchanged.
//! - **Optical depth in f64** ([`RayIntegrator::optical_depth`]): at an empty cell the walk
//!   jumps to where the ray leaves the largest empty region around it that the level's
//!   occupancy finds ([`Occupancy::empty_until`]: the largest aligned empty block, a larger
//!   block whose occupied cells' bounding box the walk provably never enters, the slab beyond
//!   the occupied cells' box; a level without an occupied cell is not walked), by
//!   [`crate::grid::dda2::Dda2::advance_past`] (the same cells and crossing times as stepping,
//!   bit for bit). Every step skipped is an empty cell or of zero length; with
//!   `|t| ≤ 1e140` over the level's range (so a table cell's scale `Δt/|Δu|` is finite,
//!   `|Δu| ≥ 2⁻⁵³⁷` when it is positive) and the exponent bound above, each would add `+0` to
//!   a sum that is never `−0`, and early termination cannot trigger on an unchanged sum.
//!   Skipped cells are not visited, so the jump is never taken by [`Layered::walk`]. A ray's
//!   cost then grows with the occupied cells and the blocks it crosses near them, not with the
//!   map's width.
//! - **Underflowing vertical factor** (optical depth in f64, sampled table, stated or corrected
//!   form): where the exponent of ρ^Y is below −768 (`t ≤ t_lo` or `t ≥ t_hi`,
//!   [`crate::fog::model::VerticalAlong::underflow_window`]; its bound holds for the walk's
//!   exponent, which is [`crate::fog::model::VerticalAlong::exponent`] in f64) both ends of a
//!   cell's segment have `exp(e) = +0`, `fog_y` is not inside it, so `∫ρ^Y dt =
//!   len·0·∫e^{cσ} = +0` (finite exponents: `λ·(|y0r| + |dy|·|t|) < 1e300` is checked per
//!   level) and the cell adds `val·0 = ±0` (divided by `Δt` for the corrected form) — if `val`
//!   is finite: `|Σ c·patch| ≤ 1e6` in every cell (checked when built, from the largest
//!   coefficient per layer, the terms per cell and the table's largest texel,
//!   [`PatchLookup::magnitude`]) and the scale bound above keep `|val| < 1e308`. The walk then
//!   starts past `t_lo` and ends at `t_hi`; a level whose range lies outside `(t_lo, t_hi)` is
//!   not walked. Maps whose bound fails, the exact patches and the exact form skip no
//!   underflow.
//! - The R-arithmetic walks do not jump: their crossing times are recomputed in
//!   `R`, whose division may not be monotone (approximate reciprocals), so the closed form of
//!   the running maximum is not available there.

use crate::error::{Error, Result};
use crate::fog::clip::fog_interval;
use crate::fog::model::{FogModel, Layer, LayerExtension, VerticalForm};
use crate::fog::occupancy::Occupancy;
use crate::fog::piece::infinite_piece;
use crate::fog::ray::Ray;
use crate::fog::ray_integrator::{RayIntegrator, TraceStep, TraceTerm};
use crate::grid::dda2::CellGrid2;
use crate::num::exp_affine::exp_affine_integral_in;
use crate::num::expint::{piece_integral, MAX_LEN};
use crate::real::Real;

/// Detail culling of eq. 8.19: levels `l ≥ 1` are integrated only up to `d_ref·μ^l` along the ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Culling {
    pub d_ref: f64,
    pub mu: f64,
}

impl Culling {
    /// Validates `d_ref > 0` and `μ ∈ [0, 1]`.
    ///
    /// # Errors
    /// [`Error::Parameter`] (`d_ref`, `mu`) when either is out of range.
    ///
    /// See also [`Culling::optional`] (optional parts, μ defaulting to 1).
    pub fn new(d_ref: f64, mu: f64) -> Result<Culling> {
        if !(d_ref > 0.0) {
            return Err(Error::param("d_ref", "a positive distance", d_ref));
        }
        if !(0.0..=1.0).contains(&mu) {
            return Err(Error::param("mu", "a number in [0, 1]", mu));
        }
        Ok(Culling { d_ref, mu })
    }

    /// The culling of optional parts: none without `d_ref`, else [`Culling::new`] with μ
    /// defaulting to 1.
    ///
    /// # Errors
    /// Those of [`Culling::new`]; [`Error::Parameter`] (`mu`) for a μ without `d_ref`.
    pub fn optional(d_ref: Option<f64>, mu: Option<f64>) -> Result<Option<Culling>> {
        match d_ref {
            Some(d) => Ok(Some(Culling::new(d, mu.unwrap_or(1.0))?)),
            None if mu.is_some() => Err(Error::param("mu", "to be given with d_ref", "mu alone")),
            None => Ok(None),
        }
    }

    /// `d_max_l` (∞ for level 0).
    pub fn d_max(&self, level: usize) -> f64 {
        if level == 0 {
            f64::INFINITY
        } else {
            self.d_ref * libm::pow(self.mu, level as f64)
        }
    }
}

/// A sampled patch table: the integral, with respect to arc length in the function's own units,
/// of one 2D basis function restricted to the unit cell `(r, s)` of its support, between an
/// entry and an exit point given in that cell's unit coordinates, as the table returns it.
pub trait PatchLookup: Sync {
    /// `psi = [x factor is ψ, z factor is ψ]`; `r`, `s` the unit cell within the support along
    /// x and z; `a0`, `a1` the entry and exit points in `[0, 1]²`.
    fn lookup(&self, psi: [bool; 2], r: usize, s: usize, a0: [f64; 2], a1: [f64; 2]) -> f64;

    /// Samples per cell axis `n` of a table snapping to the positions `k/(n − 1)` (the thesis'
    /// layout), so that a caller can snap on its own and look up the sample exactly; `None`
    /// (the default) for a lookup without such samples.
    fn samples(&self) -> Option<usize> {
        None
    }

    /// A bound on `|lookup(..)|` over every patch and every pair of points of the unit cell,
    /// if the table knows one (the default: `None`). It lets the traversal skip cells whose
    /// vertical factor underflows (module documentation, "Skipping").
    fn magnitude(&self) -> Option<f64> {
        None
    }
}

/// Where each cell's basis-function integrals come from.
#[derive(Clone)]
pub enum PatchEval {
    /// Exact integrals of the polynomial pieces.
    Exact,
    /// A sampled table (the thesis' method).
    Table(std::sync::Arc<dyn PatchLookup + Send>),
}

/// The thesis' table ([`crate::patch::PatchTable`], its snapping rule and texel layout) as a
/// [`PatchLookup`]. A lookup the table refuses (a non-finite point) contributes 0.
impl PatchLookup for crate::patch::PatchTable {
    fn lookup(&self, psi: [bool; 2], r: usize, s: usize, a0: [f64; 2], a1: [f64; 2]) -> f64 {
        use crate::patch::{AxisFunction as F, Patch, Product};
        let f = |p: bool| if p { F::Psi } else { F::Phi };
        let patch = Patch {
            product: Product::from_factors(f(psi[0]), f(psi[1])),
            i: r,
            j: s,
        };
        crate::patch::PatchTable::lookup(
            self,
            patch,
            glam::DVec2::from_array(a0),
            glam::DVec2::from_array(a1),
        )
        .unwrap_or(0.0)
    }

    fn samples(&self) -> Option<usize> {
        Some(self.n())
    }

    /// The largest `|texel|` (a lookup returns one texel; non-finite texels give `None`).
    fn magnitude(&self) -> Option<f64> {
        let m = self
            .texels()
            .iter()
            .fold(0.0f64, |m, &t| m.max((t as f64).abs()));
        let finite = self.texels().iter().all(|t| t.is_finite());
        finite.then_some(m)
    }
}

/// The layers of one pyramid level and the level's cell grid (fog-local coordinates).
#[derive(Clone, Debug)]
struct Level {
    level: usize,
    h: f64,
    /// Index of the grid's first cell along x and z, in level cells.
    first: [i64; 2],
    grid: CellGrid2,
    layers: Vec<usize>,
    half: [bool; 2],
    /// Which level cells hold a non-zero coefficient ([`level_occupancy`]); `None` where it
    /// could not be built.
    occ: Option<Occupancy>,
}

/// The layered traversal of Algorithm 9; see the module documentation.
pub struct Layered<'a> {
    /// The fog traversed.
    model: &'a FogModel,
    pub vertical: VerticalForm,
    pub culling: Option<Culling>,
    /// Half-height of the slab around `fog_y` (∞: no slab).
    pub slab: f64,
    /// Early termination: stop once the optical depth reaches this value.
    pub stop_tau: Option<f64>,
    patches: PatchEval,
    levels: Vec<Level>,
    name: &'static str,
    /// Skip provably-zero work (module documentation, "Skipping").
    skip: bool,
    /// Whether every cell's `|Σ c·patch|` is provably `≤ 1e6`, so that a cell whose vertical
    /// factor underflows adds `±0` (module documentation, "Skipping").
    underflow: bool,
}

fn layer_cells(l: &Layer) -> ([i64; 2], [i64; 2]) {
    match l.boundary {
        LayerExtension::Periodic => ([0, 0], [l.cols as i64, l.rows as i64]),
        LayerExtension::Zero => (
            [l.off[0], l.off[1]],
            [
                l.off[0] + (l.cols - 1 + l.fx.support()) as i64,
                l.off[1] + (l.rows - 1 + l.fz.support()) as i64,
            ],
        ),
    }
}

impl<'a> Layered<'a> {
    /// A layered traversal over `model.layers`.
    ///
    /// # Errors
    /// [`Error::Parameter`] for a slab that is not positive (`slab`), a `stop_transmittance`
    /// outside (0, 1) or an out-of-range culling; [`Error::Unsupported`] for a sampled patch
    /// table with [`VerticalForm::Exact`] (the tables hold ∫ρ^XZ only) and for early
    /// termination over layers whose integrand may be negative.
    pub fn new(
        model: &'a FogModel,
        patches: PatchEval,
        vertical: VerticalForm,
        culling: Option<Culling>,
        slab: f64,
        stop_transmittance: Option<f64>,
    ) -> Result<Layered<'a>> {
        if !(slab > 0.0) {
            return Err(Error::param(
                "slab",
                "a positive half-height (inf allowed)",
                slab,
            ));
        }
        if matches!(patches, PatchEval::Table(_)) && vertical == VerticalForm::Exact {
            return Err(Error::Unsupported(
                "the sampled patch tables hold ∫ρ^XZ only: the sampled-table traversal takes \
                 the stated or corrected vertical form (exact patches offer the exact one)"
                    .into(),
            ));
        }
        let stop_tau = match stop_transmittance {
            None => None,
            Some(t) => {
                if !(t > 0.0 && t < 1.0) {
                    return Err(Error::param(
                        "stop_transmittance",
                        "a transmittance in (0, 1)",
                        t,
                    ));
                }
                if let Some(l) = model.layers.iter().find(|l| {
                    l.fx.per_unit != 1 || l.fz.per_unit != 1 || l.coefs.iter().any(|&c| c < 0.0)
                }) {
                    return Err(Error::Unsupported(format!(
                        "early termination needs a provably non-negative integrand; layer `{}` has \
                         negative coefficients or a sign-changing wavelet factor",
                        l.name
                    )));
                }
                Some(-libm::log(t))
            }
        };
        let mut levels: Vec<Level> = Vec::new();
        for (k, l) in model.layers.iter().enumerate() {
            let (lo, hi) = layer_cells(l);
            let half = [l.fx.per_unit == 2, l.fz.per_unit == 2];
            match levels.iter_mut().find(|g| g.level == l.level) {
                Some(g) => {
                    if g.h != l.h {
                        return Err(Error::Unsupported(format!(
                            "layer `{}`: level {} layers of different cell sizes",
                            l.name, l.level
                        )));
                    }
                    let (glo, ghi) = (
                        g.first,
                        [
                            g.first[0] + g.grid.dims[0] as i64,
                            g.first[1] + g.grid.dims[1] as i64,
                        ],
                    );
                    let nlo = [glo[0].min(lo[0]), glo[1].min(lo[1])];
                    let nhi = [ghi[0].max(hi[0]), ghi[1].max(hi[1])];
                    g.first = nlo;
                    g.grid.min = [nlo[0] as f64 * l.h, nlo[1] as f64 * l.h];
                    g.grid.dims = [(nhi[0] - nlo[0]) as usize, (nhi[1] - nlo[1]) as usize];
                    g.layers.push(k);
                    g.half = [g.half[0] || half[0], g.half[1] || half[1]];
                }
                None => levels.push(Level {
                    level: l.level,
                    h: l.h,
                    first: lo,
                    grid: CellGrid2 {
                        min: [lo[0] as f64 * l.h, lo[1] as f64 * l.h],
                        cell: [l.h, l.h],
                        dims: [(hi[0] - lo[0]) as usize, (hi[1] - lo[1]) as usize],
                    },
                    layers: vec![k],
                    half,
                    occ: None,
                }),
            }
        }
        levels.sort_by_key(|g| g.level);
        for g in &mut levels {
            g.occ = level_occupancy(&model.layers, g);
        }
        let name = match &patches {
            PatchEval::Exact => "exact-patch",
            PatchEval::Table(_) => "thesis",
        };
        let underflow = vertical != VerticalForm::Exact
            && match &patches {
                PatchEval::Table(t) => t.magnitude().is_some_and(|p| {
                    levels.iter().all(|g| {
                        let sum: f64 = g
                            .layers
                            .iter()
                            .map(|&li| {
                                let l = &model.layers[li];
                                let c = l
                                    .coefs
                                    .iter()
                                    .map(|c| {
                                        if c.is_finite() {
                                            c.abs()
                                        } else {
                                            f64::INFINITY
                                        }
                                    })
                                    .fold(0.0, f64::max);
                                c * (l.fx.support() * l.fz.support()) as f64
                            })
                            .sum();
                        sum * p <= 1e6
                    })
                }),
                PatchEval::Exact => false,
            };
        Ok(Layered {
            model,
            vertical,
            culling,
            slab,
            stop_tau,
            patches,
            levels,
            name,
            skip: true,
            underflow,
        })
    }

    /// The same traversal without skipping anything: every crossed cell gathers its terms and
    /// integrates (module documentation, "Skipping"); the same optical depths and visits, bit
    /// for bit — the reference the skipping is tested against.
    pub fn without_skipping(self) -> Layered<'a> {
        Layered {
            skip: false,
            ..self
        }
    }

    /// Number of pyramid levels traversed.
    pub fn level_count(&self) -> usize {
        self.levels.len()
    }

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
    fn walk_impl<R: Real>(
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
                                for_each_term(&m.layers[li], cell, |t| {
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

    /// [`Layered::optical_depth`](RayIntegrator::optical_depth) in arithmetic `R`
    /// ([`Layered::walk_in`]).
    pub fn optical_depth_in<R: Real>(&self, ray: &Ray) -> f64 {
        self.walk_in::<R>(ray, |_, _, _, _, _| {})
    }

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
    ///   samples ([`PatchLookup::samples`]; otherwise the table snaps the `R` coordinates in
    ///   f64, as [`Layered::walk_in`] does).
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
                            for_each_term(&m.layers[li], gc, |term| {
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

/// One basis function of a layer overlapping a level cell (eq. 8.18's `d_{p−r,q−s}` and its
/// patch `(r, s)`).
struct Term {
    /// `[x factor is ψ, z factor is ψ]`.
    psi: [bool; 2],
    /// The patch of the function's support this cell is, along x and z.
    rx: usize,
    rz: usize,
    /// Coefficient indices `[row along z, column along x]` and the coefficient.
    index: [usize; 2],
    c: f64,
}

/// Calls `f` for every basis function of layer `l` whose support covers level cell `cell`, in
/// the traversal's fixed order (patch row `rz` outer, column `rx` inner); functions outside a
/// zero-mode layer are skipped.
fn for_each_term(l: &Layer, cell: [i64; 2], mut f: impl FnMut(Term)) {
    let psi = [l.fx.per_unit == 2, l.fz.per_unit == 2];
    for rz in 0..l.fz.support() {
        let Some(i) = coef_index(l, 1, cell[1] - rz as i64) else {
            continue;
        };
        for rx in 0..l.fx.support() {
            let Some(j) = coef_index(l, 0, cell[0] - rx as i64) else {
                continue;
            };
            f(Term {
                psi,
                rx,
                rz,
                index: [i, j],
                c: l.coefs[i * l.cols + j],
            });
        }
    }
}

/// Which cells of level `g`'s grid hold a non-zero (or non-finite) coefficient of one of the
/// level's layers among the basis functions the walk gathers there: those [`for_each_term`]
/// visits (the sampled-table path) and those [`Layer::segment_poly`] gathers on the cell's
/// piece cells (the exact-patch path, [`piece_cell`]). Both sets are products of one set of
/// coefficient columns and one of rows; the cell is marked when a coefficient in the product
/// of the two paths' unions is non-zero (a superset of either path's, so an unmarked cell is
/// empty for both). Built separably: `O(rows·n_x·s + n_z·n_x·s)` per layer for `s` functions
/// per axis. `None` if a layer's coefficients do not fill `rows × cols`.
fn level_occupancy(layers: &[Layer], g: &Level) -> Option<Occupancy> {
    let dims = g.grid.dims;
    let mut occ = vec![false; dims[0].checked_mul(dims[1])?];
    for &li in &g.layers {
        let l = &layers[li];
        if l.coefs.len() != l.rows.checked_mul(l.cols)? {
            return None;
        }
        let pdims = l.piece_grid().dims;
        // per axis and level cell, the coefficient indices both paths may gather
        let axis = |a: usize| -> Vec<Vec<usize>> {
            let (f, n) = if a == 0 {
                (&l.fx, l.cols)
            } else {
                (&l.fz, l.rows)
            };
            let pu = f.per_unit as i64;
            let lfirst = match l.boundary {
                LayerExtension::Periodic => 0,
                LayerExtension::Zero => l.off[a],
            };
            (0..dims[a])
                .map(|c| {
                    let cell = g.first[a] + c as i64;
                    let mut js: Vec<usize> = (0..f.support())
                        .filter_map(|r| coef_index(l, a, cell - r as i64))
                        .collect();
                    for sub in 0..pu {
                        let idx = (cell - lfirst) * pu + sub;
                        if idx >= 0 && idx < pdims[a] as i64 {
                            l.contributors(f, n, idx as usize, |j, _| js.push(j));
                        }
                    }
                    js.sort_unstable();
                    js.dedup();
                    js
                })
                .collect()
        };
        let (xs, zs) = (axis(0), axis(1));
        // row i has a non-zero coefficient among the columns gathered at level column cx
        let mut row_any = vec![false; l.rows * dims[0]];
        for i in 0..l.rows {
            let row = &l.coefs[i * l.cols..][..l.cols];
            for (cx, js) in xs.iter().enumerate() {
                row_any[i * dims[0] + cx] = js.iter().any(|&j| row[j] != 0.0);
            }
        }
        for (cz, is) in zs.iter().enumerate() {
            let out = &mut occ[cz * dims[0]..][..dims[0]];
            for &i in is {
                let any = &row_any[i * dims[0]..][..dims[0]];
                for (o, &a) in out.iter_mut().zip(any) {
                    *o |= a;
                }
            }
        }
    }
    Occupancy::from_cells(dims, occ)
}

/// Coefficient index along axis `a` (0 = x/cols, 1 = z/rows) of the basis function whose support
/// starts at level cell `start`, or `None` outside the layer (zero mode).
fn coef_index(l: &Layer, a: usize, start: i64) -> Option<usize> {
    let n = if a == 0 { l.cols } else { l.rows } as i64;
    match l.boundary {
        LayerExtension::Periodic => Some(start.rem_euclid(n) as usize),
        LayerExtension::Zero => {
            let j = start - l.off[a];
            (j >= 0 && j < n).then_some(j as usize)
        }
    }
}

/// The layer's piece cell containing the level cell `cell`'s sub-piece whose midpoint (in the
/// level cell's unit coordinates) is `mid`, and the sub-piece's end points in that piece cell's
/// local coordinates; `None` outside the layer's piece grid.
fn piece_cell(
    l: &Layer,
    cell: [i64; 2],
    u0: [f64; 2],
    u1: [f64; 2],
    mid: [f64; 2],
) -> Option<([usize; 2], [f64; 2], [f64; 2])> {
    let g = l.piece_grid();
    let mut pc = [0usize; 2];
    let mut a0 = [0.0; 2];
    let mut a1 = [0.0; 2];
    for a in 0..2 {
        let pu = if a == 0 { l.fx.per_unit } else { l.fz.per_unit } as i64;
        let sub = if pu == 2 && mid[a] >= 0.5 { 1 } else { 0 };
        let first = match l.boundary {
            LayerExtension::Periodic => 0,
            LayerExtension::Zero => l.off[a],
        };
        let idx = (cell[a] - first) * pu + sub;
        if idx < 0 || idx >= g.dims[a] as i64 {
            return None;
        }
        pc[a] = idx as usize;
        a0[a] = u0[a] * pu as f64 - sub as f64;
        a1[a] = u1[a] * pu as f64 - sub as f64;
    }
    Some((pc, a0, a1))
}

impl RayIntegrator for Layered<'_> {
    fn name(&self) -> &str {
        self.name
    }
    fn optical_depth(&self, ray: &Ray) -> f64 {
        self.walk_impl::<f64>(ray, |_, _, _, _, _| {}, true)
    }
    fn trace(&self, ray: &Ray) -> Vec<TraceStep> {
        self.trace_cells(ray)
    }
}

/// A [`Layered`] traversal run in arithmetic `R` ([`Layered::walk_in`]) as a
/// [`RayIntegrator`], e.g. for [`crate::fog::render::optical_depths`] over many rays.
pub struct InArithmetic<'l, 'a, R> {
    layered: &'l Layered<'a>,
    /// [`Layered::walk_device_in`] instead of [`Layered::walk_in`].
    device: bool,
    arithmetic: std::marker::PhantomData<fn() -> R>,
}

impl<'a> Layered<'a> {
    /// This traversal in arithmetic `R` ([`Layered::walk_in`]: the cells chosen in f64).
    pub fn in_arithmetic<R: Real>(&self) -> InArithmetic<'_, 'a, R> {
        InArithmetic {
            layered: self,
            device: false,
            arithmetic: std::marker::PhantomData,
        }
    }

    /// This traversal as a device computes it in arithmetic `R` ([`Layered::walk_device_in`]:
    /// the cells, the fog interval and the table snapping in `R` too).
    pub fn in_device_arithmetic<R: Real>(&self) -> InArithmetic<'_, 'a, R> {
        InArithmetic {
            layered: self,
            device: true,
            arithmetic: std::marker::PhantomData,
        }
    }
}

impl<R: Real> RayIntegrator for InArithmetic<'_, '_, R> {
    fn name(&self) -> &str {
        self.layered.name
    }
    fn optical_depth(&self, ray: &Ray) -> f64 {
        if self.device {
            self.layered.optical_depth_device_in::<R>(ray)
        } else {
            self.layered.optical_depth_in::<R>(ray)
        }
    }
    /// The cells of [`Layered::walk_in`] (or [`Layered::walk_device_in`]) in `R` (interval,
    /// integral, running sum; no terms).
    fn trace(&self, ray: &Ray) -> Vec<TraceStep> {
        let mut out = Vec::new();
        let mut running = 0.0;
        let step = |level, cell, ta, tb, val: f64| {
            running += val;
            out.push(TraceStep::new(
                "cell".into(),
                level,
                cell,
                (ta, tb),
                val,
                running,
            ));
        };
        if self.device {
            self.layered.walk_device_in::<R>(ray, step);
        } else {
            self.layered.walk_in::<R>(ray, step);
        }
        out
    }
}

impl Layered<'_> {
    /// Algorithm 9 step by step ([`RayIntegrator::trace`]): every visited cell of every level
    /// with its entry and exit parameters, each overlapping basis function's coefficient and
    /// patch integral, the cell's integral and the running sum (whose last value is
    /// [`Layered::walk`]'s optical depth bit for bit).
    fn trace_cells(&self, ray: &Ray) -> Vec<TraceStep> {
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
                for_each_term(l, cell, |t| {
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

#[cfg(test)]
mod tests {
    use super::*;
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
