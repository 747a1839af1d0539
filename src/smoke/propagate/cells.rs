//! Cell access around the propagation: the EV resampled at the OPV's cells, the light's cell, the OPV
//! read at a point.

use crate::error::{Error, Result};
use crate::grid::Grid3;
use glam::DVec3;

/// The EV read at the OPV's cells when the resolutions differ (12.3.6): each OPV cell takes the
/// value of the EV cell containing its centre (a nearest-texel fetch at the OPV texel centre).
/// Identical resolutions return the EV unchanged.
pub fn extinction_at(ev: &Grid3<f64>, dims: [usize; 3]) -> Grid3<f64> {
    if dims == ev.dims {
        return ev.clone();
    }
    let mut g = Grid3::filled(dims, ev.min, ev.max, 0.0);
    extinction_at_into(ev, dims, &mut g.data);
    g
}

/// [`extinction_at`]'s values (C order, `dims` cells over `ev`'s box) into `out`, a buffer a
/// caller reuses from light to light: resized and fully overwritten, the same bits as
/// [`extinction_at`]'s whatever it held before.
pub fn extinction_at_into(ev: &Grid3<f64>, dims: [usize; 3], out: &mut Vec<f64>) {
    out.clear();
    if dims == ev.dims {
        out.extend_from_slice(&ev.data);
        return;
    }
    let g = Grid3 {
        dims,
        min: ev.min,
        max: ev.max,
        data: Vec::<f64>::new(),
    };
    let [_, ny, nz] = dims;
    let n = dims[0] * ny * nz;
    out.extend((0..n).map(|f| {
        let c = g.cell_center(f / (ny * nz), (f / nz) % ny, f % nz);
        match ev.cell_of(c) {
            Some([i, j, k]) => ev.data[ev.index(i, j, k)],
            None => 0.0,
        }
    }));
}

/// The light's cell, or a refusal saying why propagation cannot start.
///
/// # Errors
/// An unsupported-operation error, naming the box and the exact alternatives, if
/// `light` is outside the box of `k`.
pub fn light_cell(k: &Grid3<f64>, light: DVec3) -> Result<[usize; 3]> {
    k.cell_of(light).ok_or_else(|| {
        Error::Unsupported(format!(
            "light at {light} is outside the occlusion volume [{}, {}): propagation starts from \
             the light's cell (Algorithm 11); use the exact methods (dda, exact) for lights \
             outside the box",
            k.min, k.max
        ))
    })
}

/// The OPV value at the cell containing `p` (the `opv` read of `smoke optical-depth`), or
/// `None` outside the box.
pub fn read_cell(opv: &Grid3<f64>, p: DVec3) -> Option<f64> {
    opv.cell_of(p).map(|[i, j, k]| opv.data[opv.index(i, j, k)])
}
