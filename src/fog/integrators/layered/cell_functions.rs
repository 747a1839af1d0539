//! The basis functions of a layer overlapping a level cell (eq. 8.18's terms), and the piece
//! cells the exact-patch path integrates.

use crate::fog::model::{Layer, LayerExtension};

/// One basis function of a layer whose support covers a level cell: a term of eq. 8.18's sum
/// (its coefficient `d_{p−r,q−s}` and its patch `(r, s)`).
pub(super) struct CellFunction {
    /// `[x factor is ψ, z factor is ψ]`.
    pub(super) psi: [bool; 2],
    /// The patch of the function's support this cell is, along x and z.
    pub(super) rx: usize,
    pub(super) rz: usize,
    /// Coefficient indices `[row along z, column along x]` and the coefficient.
    pub(super) index: [usize; 2],
    pub(super) c: f64,
}

/// Calls `f` for every basis function of layer `l` whose support covers level cell `cell`, in
/// the traversal's fixed order (patch row `rz` outer, column `rx` inner); functions outside a
/// zero-mode layer are skipped.
pub(super) fn for_each_cell_function(l: &Layer, cell: [i64; 2], mut f: impl FnMut(CellFunction)) {
    let psi = [l.fx.per_unit == 2, l.fz.per_unit == 2];
    for rz in 0..l.fz.support() {
        let Some(i) = coef_index(l, 1, cell[1] - rz as i64) else {
            continue;
        };
        for rx in 0..l.fx.support() {
            let Some(j) = coef_index(l, 0, cell[0] - rx as i64) else {
                continue;
            };
            f(CellFunction {
                psi,
                rx,
                rz,
                index: [i, j],
                c: l.coefs[i * l.cols + j],
            });
        }
    }
}

/// Coefficient index along axis `a` (0 = x/cols, 1 = z/rows) of the basis function whose support
/// starts at level cell `start`, or `None` outside the layer (zero mode).
pub(super) fn coef_index(l: &Layer, a: usize, start: i64) -> Option<usize> {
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
pub(super) fn piece_cell(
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
