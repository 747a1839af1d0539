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
//!   [`VerticalForm::Exact`] and no culling/slab this equals
//!   [`Exact::layers`](super::Exact::layers) to rounding; with the other forms the difference *is*
//!   the error of eq. 8.11.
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
//! functions either patch path gathers there (an occupancy pyramid per level,
//! [`OccupancyPyramid`](crate::fog::occupancy::OccupancyPyramid), built once).
//! - **Every walk, every arithmetic** ([`Layered::walk_in`], [`Layered::walk_device_in`],
//!   traces): at an empty cell the sampled-table path does not gather terms — every term has
//!   `c = 0`, which the sum skips anyway, so the loop would add nothing. The exact-patch path
//!   sets the cell's integral to `+0` when the cell is finite and `|t| ≤ 1e140` at its ends
//!   and, for the exact vertical form, the exponents there are `≥ −1e300`: then each piece is
//!   `len·e^{e0}·∫0·e^{cσ} = ±0` (finite length, finite `c`), and their sum from `+0` is `+0`,
//!   which the full walk computes too. The cell's crossing times, visit and vertical factor
//!   (`+0` skips it) are unchanged.
//! - **Optical depth in f64** ([`RayIntegrator::optical_depth`]): at an empty cell the walk jumps
//!   to where the ray leaves the largest empty region around it that the level's occupancy finds
//!   ([`OccupancyPyramid::empty_until`](crate::fog::occupancy::OccupancyPyramid::empty_until): the
//!   largest aligned empty block, a larger block whose occupied cells' bounding box the walk
//!   provably never enters, the slab beyond the occupied cells' box; a level without an occupied
//!   cell is not walked), by [`crate::grid::dda2::Dda2::advance_past`] (the same cells and crossing
//!   times as stepping, bit for bit). Every step skipped is an empty cell or of zero length; with
//!   `|t| ≤ 1e140` over the level's range (so a table cell's scale `Δt/|Δu|` is finite, `|Δu| ≥
//!   2⁻⁵³⁷` when it is positive) and the exponent bound above, each would add `+0` to a sum that is
//!   never `−0`, and early termination cannot trigger on an unchanged sum. Skipped cells are not
//!   visited, so the jump is never taken by [`Layered::walk`]. A ray's cost then grows with the
//!   occupied cells and the blocks it crosses near them, not with the map's width.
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

mod cell_functions;
mod device;
mod layered_in;
mod level;
mod patch_lookup;
mod trace;
mod walk;

pub use layered_in::LayeredIn;
pub use patch_lookup::{PatchEval, PatchLookup};

use crate::error::{Error, Result};
use crate::fog::model::{FogModel, Layer, LayerExtension, VerticalForm};
use crate::fog::ray::Ray;
use crate::fog::ray_integrator::{RayIntegrator, TraceStep};
use crate::grid::dda2::CellGrid2;
use level::{level_occupancy, Level};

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
