//! Each piece cell's bivariate polynomial of one layer ([`CellCache`]), computed once by an
//! integrator or on the fly by the same function (`cell_poly`), and the condition of the fast
//! path (`fast_order`).

use crate::fog::model::Layer;

/// Largest number of pieces of a factor (ψ of order 8: 2·(2·8 − 1)).
pub(super) const MAX_PIECES: usize = 32;

/// Most `f64` values one layer's [`CellCache`] may hold (128 MiB); larger layers are
/// integrated with cell polynomials computed on the fly (same results, bit for bit).
pub const CACHE_MAX_VALUES: usize = 1 << 24;

/// The order `M` of the fast path for this layer, if it takes it: both factors of the same
/// order `1..=4`, with 1 or 2 pieces per unit and at most [`MAX_PIECES`] pieces.
pub(super) fn fast_order(layer: &Layer) -> Option<usize> {
    let (mx, mz) = (layer.fx.pieces[0].len(), layer.fz.pieces[0].len());
    let fits = |f: &crate::fog::basis::AxisPieces, m: usize| {
        (f.per_unit == 1 || f.per_unit == 2)
            && f.pieces.len() <= MAX_PIECES
            && f.pieces.iter().all(|q| q.len() == m)
    };
    (mx == mz && (1..=4).contains(&mx) && fits(&layer.fx, mx) && fits(&layer.fz, mz)).then_some(mx)
}

/// The (coefficient index, piece index) pairs of one axis' basis functions that are non-zero on
/// piece cell `cell` — [`Layer::contributors`] for `per_unit ∈ {1, 2}` with shifts instead of
/// integer divisions (`pu` pieces per unit, `np` pieces, `n` coefficients). Returns the count.
#[inline(always)]
pub(super) fn gather(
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
pub(super) struct LayerCtx<'l, const M: usize> {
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
    pub(super) fn new(layer: &'l Layer) -> Self {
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
pub(super) fn cell_poly<const M: usize>(
    ctx: &LayerCtx<M>,
    cell: [usize; 2],
) -> Option<[[f64; M]; M]> {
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
/// [`crate::fog::Exact::new`] and [`crate::fog::Exact::layers`] build. It borrows nothing; the
/// integrators that hold it borrow their [`crate::fog::FogModel`] immutably, so the layer cannot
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
    pub(super) fn get<const M: usize>(&self, cell: [usize; 2]) -> Option<[[f64; M]; M]> {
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
