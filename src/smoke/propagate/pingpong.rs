//! Algorithm 11 as a GPU runs it: ping-pong passes with visited flags, an independent test
//! reference for the wavefront pass.

use super::cells::light_cell;
use super::gather::Gather;
use super::method::Propagation;
use crate::error::Result;
use crate::grid::Grid3;
use glam::DVec3;
use rayon::prelude::*;

/// Algorithm 11 run as a GPU runs it: ping-pong passes over *every* cell, with per-light
/// visited flags, until a pass reaches no new cell. `method` is [`Propagation::StatedLiteral`],
/// [`Propagation::Stated`] or [`Propagation::Corrected`]. Returns the volume and the number of passes
/// (the largest Manhattan distance from the light's cell). Cost O(cells × passes); each pass is
/// parallel over x-slabs (disjoint outputs, so thread-independent).
///
/// # Errors
/// [`light_cell`](super::light_cell)'s refusal of a light outside the box.
pub fn propagate_pingpong(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
) -> Result<(Grid3<f64>, usize)> {
    propagate_pingpong_progress(k, light, method, None)
}

/// [`propagate_pingpong`], calling `progress` after every pass (at most `nx + ny + nz − 2`
/// passes, the last one reaching no new cell), so a long propagation shows it advancing.
///
/// # Errors
/// As [`propagate_pingpong`].
pub(super) fn propagate_pingpong_progress(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
    progress: crate::image::Progress<'_>,
) -> Result<(Grid3<f64>, usize)> {
    let l = light_cell(k, light)?;
    let ctx = Gather::new(k, light, method);
    let [_, ny, nz] = k.dims;
    let n = k.data.len();
    let mut read = vec![0.0; n];
    let mut read_flag = vec![false; n];
    let li = k.index(l[0], l[1], l[2]);
    read[li] = ctx.start(l);
    read_flag[li] = true;
    let mut write = vec![0.0; n];
    let mut write_flag = vec![false; n];
    let mut passes = 0;
    loop {
        let changed: usize = write
            .par_chunks_mut(ny * nz)
            .zip(write_flag.par_chunks_mut(ny * nz))
            .enumerate()
            .map(|(i, (wv, wf))| {
                let mut changed = 0;
                for j in 0..ny {
                    for kk in 0..nz {
                        let f = k.index(i, j, kk);
                        let o = j * nz + kk;
                        if read_flag[f] {
                            wv[o] = read[f];
                            wf[o] = true;
                            continue;
                        }
                        let c = [i, j, kk];
                        let vis = |m: [usize; 3]| read_flag[k.index(m[0], m[1], m[2])];
                        if ctx.reached(c, vis) {
                            wv[o] = ctx.gather(c, vis, |m| read[k.index(m[0], m[1], m[2])]);
                            wf[o] = true;
                            changed += 1;
                        } else {
                            wv[o] = 0.0;
                            wf[o] = false;
                        }
                    }
                }
                changed
            })
            .sum();
        std::mem::swap(&mut read, &mut write);
        std::mem::swap(&mut read_flag, &mut write_flag);
        if let Some(p) = progress {
            p();
        }
        if changed == 0 {
            break;
        }
        passes += 1;
    }
    let mut g = Grid3::filled(k.dims, k.min, k.max, 0.0);
    g.data = read;
    Ok((g, passes))
}
