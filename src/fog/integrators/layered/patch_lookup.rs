//! Where a cell's basis-function integrals come from ([`PatchEval`]): exact, or a sampled
//! patch table ([`PatchLookup`]).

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
