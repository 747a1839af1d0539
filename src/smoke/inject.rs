//! Density injection (12.3.2, Algorithm 10): the RBFs sampled into the extinction volume (EV).
//!
//! brume's plane scan keeps Algorithm 10's structure — particles sorted once, a scan of the planes along z
//! slice by slice, each slice drawing the footprints ("bounding quads") of the particles that
//! touch it, additive blending — and fixes its two faults (notes/errata.md): particles are
//! sorted on their *first* slice (z − r) and kept in an active set until their *last* slice
//! (z + r), so a wide particle sorted behind a narrow one is never missed, and each slice is drawn
//! with its own bounds. [`inject_stated`] keeps the faults, for comparison.
//!
//! Cost grows with the particles' footprints (Σ cells within r of each centre, box-shaped), not
//! with particles × cells. Each Gaussian is cut off outside the axis-aligned box of half-side
//! r = √(ln(c/tol))/a, where its density is below `tol`; particles with c ≤ tol are skipped.
//!
//! Determinism: slices are computed in parallel into disjoint outputs; within a cell the
//! particles are added in the scan's order (sorted on first slice, ties by input index), which
//! does not depend on the thread count.

use super::model::{Rbf, SQRT_PI};
use super::scene::InjectMode;
use crate::grid::Grid3;
use glam::DVec3;
use rayon::prelude::*;

/// An injected extinction volume with its cut-off error bound.
#[derive(Clone, Debug)]
pub struct Injection {
    /// The EV: ρ per cell, C-order [ix, iy, iz].
    pub ev: Grid3<f64>,
    /// Upper bound of |EV − untruncated EV| over every cell: Σᵢ min(cᵢ, tol). A cell outside a
    /// particle's footprint lies wholly outside its cut-off radius (in sup norm, hence in
    /// Euclidean norm), where its density and its cell mean are below tol.
    pub cutoff_bound: f64,
    /// Number of (particle, cell) evaluations made: the footprint cost.
    pub evaluations: u64,
}

/// The cell index range `[lo, hi]` on one axis covered by the interval `[c − r, c + r]`: cells
/// whose centre lies in it (point mode) or that overlap it (average mode). `None` when empty.
fn axis_range(
    min: f64,
    h: f64,
    n: usize,
    c: f64,
    r: f64,
    mode: InjectMode,
) -> Option<(usize, usize)> {
    if !r.is_finite() {
        return Some((0, n - 1));
    }
    let (lo, hi) = match mode {
        InjectMode::Point => (
            ((c - r - min) / h - 0.5).ceil(),
            ((c + r - min) / h - 0.5).floor(),
        ),
        InjectMode::Average => (((c - r - min) / h).floor(), ((c + r - min) / h).floor()),
    };
    let lo = lo.max(0.0);
    let hi = hi.min(n as f64 - 1.0);
    if !(lo <= hi) {
        return None;
    }
    Some((lo as usize, hi as usize))
}

#[derive(Clone, Copy)]
struct Footprint {
    index: usize,
    lo: [usize; 3],
    hi: [usize; 3],
}

/// The cells of `g` within the cut-off radius `r` of particle `index` (centre `c`) on the
/// first `axes` axes (the others left at 0..=0), or `None` if it misses the grid on one of them.
fn footprint(
    g: &Grid3<f64>,
    h: DVec3,
    index: usize,
    c: DVec3,
    r: f64,
    axes: usize,
    mode: InjectMode,
) -> Option<Footprint> {
    let mut lo = [0; 3];
    let mut hi = [0; 3];
    let mut ok = true;
    for a in 0..axes {
        match axis_range(g.min[a], h[a], g.dims[a], c[a], r, mode) {
            Some((l, u)) => {
                lo[a] = l;
                hi[a] = u;
            }
            None => ok = false,
        }
    }
    ok.then_some(Footprint { index, lo, hi })
}

fn footprints(rbfs: &[Rbf], g: &Grid3<f64>, mode: InjectMode, tol: f64) -> Vec<Footprint> {
    let h = g.cell_size();
    let mut out = Vec::new();
    for (index, p) in rbfs.iter().enumerate() {
        let Some(r) = p.cutoff_radius(tol) else {
            continue;
        };
        if let Some(f) = footprint(g, h, index, p.center, r, 3, mode) {
            out.push(f);
        }
    }
    out
}

/// One factor of a separable Gaussian on axis `a` at cell `i`: the point value
/// e^{−a²(x_i − b)²} or the cell mean √π/(2ah)·[erf(a(x₁ − b)) − erf(a(x₀ − b))].
fn factor(p: &Rbf, g: &Grid3<f64>, h: DVec3, axis: usize, i: usize, mode: InjectMode) -> f64 {
    let a = p.inverse_width;
    let b = p.center[axis];
    match mode {
        InjectMode::Point => {
            let x = g.min[axis] + (i as f64 + 0.5) * h[axis];
            let d = x - b;
            libm::exp(-(a * a) * d * d)
        }
        InjectMode::Average => {
            let x0 = g.min[axis] + i as f64 * h[axis];
            let x1 = if i + 1 == g.dims[axis] {
                g.max[axis]
            } else {
                g.min[axis] + (i + 1) as f64 * h[axis]
            };
            crate::num::special::erf_diff_w(a * (x0 - b), a * (x1 - x0))
                * (SQRT_PI / (2.0 * a * (x1 - x0)))
        }
    }
}

/// Draws the footprints `list` (in order) into z-slice `s`, `buf` (an nx×ny buffer, row-major
/// [ix, iy], all +0 on entry); returns the evaluation count.
fn draw_slice(
    rbfs: &[Rbf],
    g: &Grid3<f64>,
    list: &[Footprint],
    s: usize,
    mode: InjectMode,
    buf: &mut [f64],
) -> u64 {
    let [_, ny, _] = g.dims;
    let h = g.cell_size();
    let mut evals = 0u64;
    let mut fy = Vec::new();
    for f in list {
        let p = &rbfs[f.index];
        let fz = p.density * factor(p, g, h, 2, s, mode);
        fy.clear();
        for j in f.lo[1]..=f.hi[1] {
            fy.push(fz * factor(p, g, h, 1, j, mode));
        }
        for i in f.lo[0]..=f.hi[0] {
            let fx = factor(p, g, h, 0, i, mode);
            let row = &mut buf[i * ny..(i + 1) * ny];
            for (k, j) in (f.lo[1]..=f.hi[1]).enumerate() {
                row[j] += fx * fy[k];
            }
        }
        evals += ((f.hi[0] - f.lo[0] + 1) * (f.hi[1] - f.lo[1] + 1)) as u64;
    }
    evals
}

/// Transposes the z-slices (`slices`: nz consecutive nx×ny blocks, each row-major [ix, iy])
/// into `g` (C-order [ix, iy, iz]), x-planes in parallel (a pure copy: every cell written
/// once, whatever the split).
fn scatter_slices(g: &mut Grid3<f64>, slices: &[f64]) {
    let [nx, ny, nz] = g.dims;
    debug_assert_eq!(slices.len(), nx * ny * nz);
    if ny * nz == 0 {
        return;
    }
    let slice = nx * ny;
    g.data
        .par_chunks_mut(ny * nz)
        .enumerate()
        .for_each(|(i, plane)| {
            for (j, row) in plane.chunks_exact_mut(nz).enumerate() {
                for (s, v) in row.iter_mut().enumerate() {
                    *v = slices[s * slice + i * ny + j];
                }
            }
        });
}

/// Injects `rbfs` into an EV of `dims` cells over `[min, max)` by the fixed plane scan.
///
/// Error bound: every cell is within [`Injection::cutoff_bound`] = Σ min(cᵢ, tol) of the
/// untruncated value, plus rounding (≤ ~4 ulp per particle term, summed in scan order).
/// `tol = 0` disables the cut-off (every particle covers every cell).
pub fn inject(
    rbfs: &[Rbf],
    dims: [usize; 3],
    min: DVec3,
    max: DVec3,
    mode: InjectMode,
    tol: f64,
) -> Injection {
    let mut g = Grid3::filled(dims, min, max, 0.0);
    let mut fps = footprints(rbfs, &g, mode, tol);
    // sort on the first slice touched (z − r), ties by input index: stable and thread-free
    fps.sort_by_key(|f| (f.lo[2], f.index));
    let nz = dims[2];
    let mut lists: Vec<Vec<Footprint>> = Vec::with_capacity(nz);
    let mut active: Vec<Footprint> = Vec::new();
    let mut next = 0;
    for s in 0..nz {
        while next < fps.len() && fps[next].lo[2] <= s {
            active.push(fps[next]);
            next += 1;
        }
        // active set keyed on the last slice touched (z + r)
        active.retain(|f| f.hi[2] >= s);
        lists.push(active.clone());
    }
    // the slices drawn side by side into one buffer (one allocation, not one per slice)
    let slice = dims[0] * dims[1];
    let mut slices = vec![0.0; slice * nz];
    let evaluations = if slice == 0 {
        0
    } else {
        slices
            .par_chunks_mut(slice)
            .zip(&lists)
            .enumerate()
            .map(|(s, (buf, list))| {
                // written before the blending reads it: one page fault a page, not a read
                // fault and then a write fault
                buf.fill(0.0);
                draw_slice(rbfs, &g, list, s, mode, buf)
            })
            .sum()
    };
    scatter_slices(&mut g, &slices);
    let cutoff_bound = rbfs.iter().map(|p| p.density.min(tol)).sum();
    Injection {
        ev: g,
        cutoff_bound,
        evaluations,
    }
}

/// Algorithm 10 exactly as printed (point samples): particles sorted on their *centre* z, a
/// "nearest" iterator advanced while the particle's near border (z − r) is below the slice's
/// upper bound and a "farthest" iterator advanced while its far border (z + r) is below the
/// lower bound, both bounds advanced by one slice *before* slice s is drawn, and the particles
/// from farthest to nearest drawn on slice s. Kept to show what the faults cost; use
/// [`inject`].
pub fn inject_stated(
    rbfs: &[Rbf],
    dims: [usize; 3],
    min: DVec3,
    max: DVec3,
    tol: f64,
) -> Grid3<f64> {
    let mode = InjectMode::Point;
    let mut g = Grid3::filled(dims, min, max, 0.0);
    let h = g.cell_size();
    let mut fps: Vec<(Footprint, f64, f64, f64)> = Vec::new();
    for (index, p) in rbfs.iter().enumerate() {
        let Some(r) = p.cutoff_radius(tol) else {
            continue;
        };
        if let Some(f) = footprint(&g, h, index, p.center, r, 2, mode) {
            fps.push((f, p.center[2], p.center[2] - r, p.center[2] + r));
        }
    }
    fps.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.index.cmp(&b.0.index)));
    let (mut nearest, mut farthest) = (0usize, 0usize);
    let mut z_lower = min[2];
    let mut z_upper = min[2] + h[2];
    let slice = dims[0] * dims[1];
    let mut slices = vec![0.0; slice * dims[2]];
    for s in 0..dims[2] {
        z_lower += h[2];
        z_upper += h[2];
        while nearest < fps.len() && fps[nearest].2 < z_upper {
            nearest += 1;
        }
        while farthest < fps.len() && fps[farthest].3 < z_lower {
            farthest += 1;
        }
        let list: Vec<Footprint> = if farthest < nearest {
            fps[farthest..nearest].iter().map(|f| f.0).collect()
        } else {
            Vec::new()
        };
        draw_slice(
            rbfs,
            &g,
            &list,
            s,
            mode,
            &mut slices[s * slice..(s + 1) * slice],
        );
    }
    scatter_slices(&mut g, &slices);
    g
}

/// The reference: every particle evaluated at every cell with no cut-off (O(particles × cells)),
/// point values by [`Rbf::eval`] or cell means by [`Rbf::box_average`] — independent of the
/// scan's bookkeeping and of its separable factorisation.
pub fn inject_dense(
    rbfs: &[Rbf],
    dims: [usize; 3],
    min: DVec3,
    max: DVec3,
    mode: InjectMode,
) -> Grid3<f64> {
    let mut g = Grid3::filled(dims, min, max, 0.0);
    let h = g.cell_size();
    let [_, ny, nz] = dims;
    let gg = &g;
    let data: Vec<f64> = (0..g.data.len())
        .into_par_iter()
        .map(|flat| {
            let (i, j, k) = (flat / (ny * nz), (flat / nz) % ny, flat % nz);
            let mut s = 0.0;
            for p in rbfs {
                s += match mode {
                    InjectMode::Point => p.eval(gg.cell_center(i, j, k)),
                    InjectMode::Average => {
                        let lo = gg.min + DVec3::new(i as f64, j as f64, k as f64) * h;
                        p.box_average(lo, lo + h)
                    }
                };
            }
            s
        })
        .collect();
    g.data = data;
    g
}
