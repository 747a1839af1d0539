//! What the kernel may skip on one layer without changing a bit of its result ([`LayerSkip`];
//! [`super`]'s documentation, "Skipping").

use super::cell_cache::{fast_order, gather};
use crate::fog::model::Layer;
use crate::fog::occupancy::OccupancyPyramid;

/// What the exact kernel may skip on one layer without changing a bit of its result (module
/// documentation, "Skipping"): the layer's empty piece cells as an [`OccupancyPyramid`] (a
/// cell is empty when every coefficient overlapping it is 0, exactly where `cell_poly` finds
/// no polynomial), and whether its coefficients are small enough (`|C| ≤ 1e200`, factor pieces
/// `≤ 1e6`) that every piece's polynomial part is finite, so that a piece whose vertical
/// factor underflows to 0 integrates to ±0. Built by [`crate::fog::Exact::new`] and
/// [`crate::fog::Exact::layers`].
#[derive(Clone, Debug)]
pub struct LayerSkip {
    pub(super) occupancy: OccupancyPyramid,
    pub(super) underflow: bool,
}

impl LayerSkip {
    /// The skip data of `layer`, or `None` where the fast path does not apply
    /// ([`super::CellCache::build`]'s condition on the factors).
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
            occupancy: OccupancyPyramid::from_cells(dims, occ)?,
            underflow: max_c <= 1e200 && max_f <= 1e6,
        })
    }

    /// The layer's occupancy pyramid over its piece cells.
    pub fn occupancy(&self) -> &OccupancyPyramid {
        &self.occupancy
    }

    /// Whether this was built for `layer`'s piece grid.
    pub(crate) fn fits(&self, layer: &Layer) -> bool {
        layer.piece_grid().dims == self.occupancy.dims()
    }

    /// The parameter up to which the walk `it`, having just left cell `cell`, crosses empty
    /// cells only; `None` if `cell` is occupied ([`OccupancyPyramid::empty_until`]).
    #[inline(always)]
    pub(super) fn empty_until(
        &self,
        it: &crate::grid::dda2::Dda2Fast,
        cell: [usize; 2],
    ) -> Option<f64> {
        let dir = [it.direction(0), it.direction(1)];
        let exit = |a, i: usize| it.exit_crossing(a, i as i64);
        self.occupancy.empty_until(cell, dir, exit, exit)
    }
}
