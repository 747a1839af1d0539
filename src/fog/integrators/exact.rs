//! The exact integrator [`Exact`]: the fog kernel ([`crate::fog::kernel`]) over one layer (the
//! fogmap's own spline) or over the stored pyramid layers, summed.

use crate::fog::kernel::{CellCache, LayerKernel, LayerSkip};
use crate::fog::model::{FogModel, Layer};
use crate::fog::ray::Ray;
use crate::fog::ray_integrator::{RayIntegrator, TraceStep};

/// The exact optical depth of the fog, over one of two sets of layers:
/// - **as designed** ([`Exact::new`], `exact`): the fogmap's own spline S = Σ C·φφ (whatever
///   `levels` says) times ρ^Y;
/// - **as stored** ([`Exact::layers`], `exact-layers`): the stored pyramid layers (possibly
///   truncated at their borders) times ρ^Y, each layer integrated exactly over its own level's
///   cells and the layers summed in a fixed order (coarsest first).
///
/// Each layer is integrated piece by piece by the fog kernel ([`LayerKernel`]): the 2D DDA
/// walks the layer's polynomial cells, each cell's piece is split where the ray crosses
/// `fog_y`, and ∫(polynomial)·e^{affine} is computed by [`crate::num::expint`] — stable for
/// λ·Δ → 0 (γ → 1, near-horizontal rays) and for steep γ; γ = 1, vertical rays (XZ projection a
/// point) and `t_max = ∞` are exact (∞ is returned where the true integral diverges). No slab,
/// distance or threshold culling applies.
///
/// Error bound (tested in tests/fog_exact.rs against an independent quadrature): with
/// `R = ∫|ρ| ds` along the segment (over the stored layers: the sum over layers of
/// `∫|layer·ρ^Y|`), `D` the distance from the fog's origin to the ray's origin, `h` the cell
/// size and `n_c` the number of cells crossed,
/// - `|τ − τ*| ≤ 1e-12·R` for rays starting within a few fog widths of the fog (measured: a few
///   ε·R on the test rays);
/// - `|τ − τ*| ≤ 64·ε·(D/h + n_c)·R` in general: the ray is moved into fog-local coordinates
///   once (an absolute position error of ε·D), each cell crossing is recomputed from the cell
///   index (no accumulated drift), and each piece's polynomial×exponential integral carries a
///   few tens of ε relative to its own ∫|ρ| (see [`crate::num::expint`]).
///
/// Construction: [`Exact::new`] and [`Exact::layers`] precompute each layer's cell polynomials
/// ([`CellCache`], while the integrator borrows the model immutably, so a cache cannot go
/// stale) and what lets a ray skip provably-zero work ([`LayerSkip`]: the cells of the map that
/// are empty, as an occupancy pyramid, and where the vertical factor underflows);
/// [`Exact::uncached`] and [`Exact::layers_uncached`] compute the polynomials as they go and
/// skip nothing (for one-off rays); [`Exact::without_skipping`] integrates every crossed cell.
/// All give bit-identical results. The fields are private so that a cache can never be paired
/// with another model.
pub struct Exact<'a> {
    model: &'a FogModel,
    /// `[model.spline]` or `model.layers`.
    layers: &'a [Layer],
    /// One per layer, or none (computed on the fly).
    caches: Vec<Option<CellCache>>,
    /// One per layer, or none (nothing skipped).
    skips: Vec<Option<LayerSkip>>,
    name: &'static str,
}

impl<'a> Exact<'a> {
    /// The integrator of the fogmap's spline with its cell polynomials precomputed (none for
    /// orders above 4 or layers of more than [`crate::fog::kernel::CACHE_MAX_VALUES`] cached
    /// values, which are computed on the fly).
    ///
    /// See also [`Exact::uncached`] (no cache, bit-identical results), [`Exact::layers`] (the
    /// stored layers).
    pub fn new(model: &'a FogModel) -> Exact<'a> {
        Exact::prepared(model, std::slice::from_ref(&model.spline), "exact")
    }

    /// The integrator of the fogmap's spline without a cache and without skipping (cheaper to
    /// build, slower per ray; same results).
    ///
    /// See also [`Exact::new`] (cached, skipping).
    pub fn uncached(model: &'a FogModel) -> Exact<'a> {
        Exact::bare(model, std::slice::from_ref(&model.spline), "exact")
    }

    /// The integrator of the stored layers, each layer's cell polynomials precomputed (one
    /// [`CellCache`] and one [`LayerSkip`] per layer).
    ///
    /// See also [`Exact::layers_uncached`] (no caches, bit-identical results).
    pub fn layers(model: &'a FogModel) -> Exact<'a> {
        Exact::prepared(model, &model.layers, "exact-layers")
    }

    /// The integrator of the stored layers without caches and without skipping (same results).
    ///
    /// See also [`Exact::layers`] (cached, skipping).
    pub fn layers_uncached(model: &'a FogModel) -> Exact<'a> {
        Exact::bare(model, &model.layers, "exact-layers")
    }

    fn prepared(model: &'a FogModel, layers: &'a [Layer], name: &'static str) -> Exact<'a> {
        Exact {
            caches: layers.iter().map(CellCache::build).collect(),
            skips: layers.iter().map(LayerSkip::build).collect(),
            ..Exact::bare(model, layers, name)
        }
    }

    fn bare(model: &'a FogModel, layers: &'a [Layer], name: &'static str) -> Exact<'a> {
        Exact {
            model,
            layers,
            caches: Vec::new(),
            skips: Vec::new(),
            name,
        }
    }

    /// The same integrator walking every crossed cell of every layer (no [`LayerSkip`]): the
    /// reference the skipping walk is compared with, bit for bit.
    pub fn without_skipping(self) -> Exact<'a> {
        Exact {
            skips: Vec::new(),
            ..self
        }
    }

    /// The model it integrates.
    pub fn model(&self) -> &'a FogModel {
        self.model
    }
}

impl RayIntegrator for Exact<'_> {
    fn name(&self) -> &str {
        self.name
    }
    fn optical_depth(&self, ray: &Ray) -> f64 {
        // a sum of one value is that value, bit for bit (the sum starts at −0)
        self.layers
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let c = self.caches.get(i).and_then(|c| c.as_ref());
                let s = self.skips.get(i).and_then(|s| s.as_ref());
                LayerKernel::of(self.model, l)
                    .with_prepared(c, s)
                    .optical_depth(ray)
            })
            .sum()
    }
    /// Every polynomial piece (cell, split at fog_y) of each layer in turn, with the piece's
    /// exact integral ([`LayerKernel::range`]) and the running sum; the last running sum equals
    /// the optical depth up to the order of the additions (a few ε of `∫|ρ|`).
    fn trace(&self, ray: &Ray) -> Vec<TraceStep> {
        let mut out = Vec::new();
        let mut run = 0.0;
        for layer in self.layers {
            LayerKernel::of(self.model, layer).range(ray, 0.0, ray.t_max, |cell, a, b, v| {
                run += v;
                out.push(TraceStep::new(
                    layer.name.clone(),
                    layer.level,
                    [cell[0] as i64, cell[1] as i64],
                    (a, b),
                    v,
                    run,
                ));
            });
        }
        out
    }
}
