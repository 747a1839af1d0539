//! One pyramid level of the traversal ([`Level`]: its layers and cell grid) and which of its
//! cells hold a coefficient (`level_occupancy`).

use super::cell_functions::coef_index;
use crate::fog::model::{Layer, LayerExtension};
use crate::fog::occupancy::OccupancyPyramid;
use crate::grid::dda2::CellGrid2;

/// The layers of one pyramid level and the level's cell grid (fog-local coordinates).
#[derive(Clone, Debug)]
pub(super) struct Level {
    pub(super) level: usize,
    pub(super) h: f64,
    /// Index of the grid's first cell along x and z, in level cells.
    pub(super) first: [i64; 2],
    pub(super) grid: CellGrid2,
    pub(super) layers: Vec<usize>,
    pub(super) half: [bool; 2],
    /// Which level cells hold a non-zero coefficient ([`level_occupancy`]); `None` where it
    /// could not be built.
    pub(super) occ: Option<OccupancyPyramid>,
}

/// Which cells of level `g`'s grid hold a non-zero (or non-finite) coefficient of one of the
/// level's layers among the basis functions the walk gathers there: those
/// `for_each_cell_function` visits (the sampled-table path) and those [`Layer::segment_poly`]
/// gathers on the cell's piece cells (the exact-patch path, `piece_cell`). Both sets are products
/// of one set of coefficient columns and one of rows; the cell is marked when a coefficient in the
/// product of the two paths' unions is non-zero (a superset of either path's, so an unmarked cell
/// is empty for both). Built separably: `O(rows·n_x·s + n_z·n_x·s)` per layer for `s` functions per
/// axis. `None` if a layer's coefficients do not fill `rows × cols`.
pub(super) fn level_occupancy(layers: &[Layer], g: &Level) -> Option<OccupancyPyramid> {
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
    OccupancyPyramid::from_cells(dims, occ)
}
