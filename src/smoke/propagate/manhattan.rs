//! The Manhattan-order propagation shell by shell: an independent test reference for the wavefront pass.

use super::cells::light_cell;
use super::gather::{manhattan, Gather};
use super::method::Propagation;
use crate::error::Result;
use crate::grid::Grid3;
use glam::DVec3;

/// The wavefront pass literally in order of Manhattan distance from the light's cell, shell by
/// shell. Same values, bit for bit, as [`Propagator::run`](super::Propagator::run) and
/// [`propagate_pingpong`](super::propagate_pingpong) (its shells
/// jump through memory, so [`Propagator::run`](super::Propagator::run) is the faster equivalent).
///
/// # Errors
/// [`light_cell`](super::light_cell)'s refusal of a light outside the box.
pub fn propagate_manhattan(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
) -> Result<Grid3<f64>> {
    let l = light_cell(k, light)?;
    let ctx = Gather::new(k, light, method);
    let [nx, ny, nz] = k.dims;
    let mut tau = Grid3::filled(k.dims, k.min, k.max, 0.0);
    tau.data[k.index(l[0], l[1], l[2])] = ctx.start(l);
    let dmax = [0, nx - 1]
        .iter()
        .flat_map(|&i| [0, ny - 1].map(move |j| (i, j)))
        .flat_map(|(i, j)| [0, nz - 1].map(move |kk| manhattan([i, j, kk], l)))
        .max()
        .unwrap_or(0);
    for d in 1..=dmax {
        let ilo = l[0].saturating_sub(d);
        let ihi = (l[0] + d).min(nx - 1);
        for i in ilo..=ihi {
            let di = i.abs_diff(l[0]);
            let r = d - di;
            let jlo = l[1].saturating_sub(r);
            let jhi = (l[1] + r).min(ny - 1);
            for j in jlo..=jhi {
                let rem = r - j.abs_diff(l[1]);
                let ks: [Option<usize>; 2] = if rem == 0 {
                    [Some(l[2]), None]
                } else {
                    [
                        l[2].checked_sub(rem),
                        if l[2] + rem < nz {
                            Some(l[2] + rem)
                        } else {
                            None
                        },
                    ]
                };
                for kk in ks.into_iter().flatten() {
                    let c = [i, j, kk];
                    let data = &tau.data;
                    let v = ctx.gather(
                        c,
                        |n| manhattan(n, l) < d,
                        |n| data[k.index(n[0], n[1], n[2])],
                    );
                    tau.data[k.index(i, j, kk)] = v;
                }
            }
        }
    }
    Ok(tau)
}
