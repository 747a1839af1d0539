//! The single sweep in Manhattan order from the light's cell (Algorithm 11's result in one
//! pass, O(cells)), with empty-region skipping, in any arithmetic [`Real`]; and its
//! multi-light drivers.

use super::cells::light_cell;
use super::gather::{manhattan, CtxR};
use super::method::Propagation;
use super::occupancy::Occupancy;
use crate::error::{Error, Result};
use crate::grid::Grid3;
use crate::real::{Real, Store};
use glam::DVec3;
use rayon::prelude::*;

/// The result of [`propagate_sweep`].
#[derive(Clone, Debug)]
pub struct Sweep {
    /// τ(X, S) per cell.
    pub tau: Grid3<f64>,
    /// Cells whose gather was skipped because their predecessor box holds no medium.
    pub skipped: u64,
}

/// τ(X, S) for every cell of `k` (the extinction at the OPV's resolution, see
/// [`extinction_at`](super::extinction_at)) by a single sweep: O(cells), sequential within a light (so trivially
/// thread-independent). `propagate(k, light, method)` is [`propagate_in::<f64>`](propagate_in).
///
/// Order: the eight octants around the light's cell (+ before − on each axis, the light's
/// planes in the + octants), each scanned outwards from the light, z fastest (contiguous in
/// memory). Each cell's gather reads only neighbours of smaller Manhattan distance (the
/// wavefront's "visited at an earlier step"), which lie towards the light on their axis and so
/// are already final: the order is equivalent to the Manhattan-distance order
/// ([`propagate_manhattan`](super::propagate_manhattan)) and the values equal [`propagate_pingpong`](super::propagate_pingpong)'s bit for bit (tests).
/// Empty regions are not swept (see [`propagate_sweep`]).
///
/// Error against the exact τ: the corrected method is exact to ~(Manhattan distance)·4ε
/// relative in a homogeneous medium and equals the DDA on the axes through a light at a cell
/// centre; the as-stated methods overestimate by up to √3 far from the light along body
/// diagonals, and by 2× next to it (tabulated in notes/benchmarks.md).
///
/// # Errors
/// As [`propagate_in`].
pub fn propagate(k: &Grid3<f64>, light: DVec3, method: Propagation) -> Result<Grid3<f64>> {
    propagate_in::<f64>(k, light, method)
}

/// [`propagate`] computed in arithmetic `R` (see [`crate::real`]): with `R = f64` it *is*
/// [`propagate`]; with [`crate::real::Gpu32`] it is what a shader running the sweep in f32
/// computes (the extinction read from `k` rounded to f32 at each fetch; box, light and cell
/// lengths rounded to f32 once), with or without fused multiply-add and fast division. The
/// results are converted back to f64 exactly. Storage rounding of the EV and OPV is separate
/// ([`crate::io::Dtype::round`]).
///
/// Error of the f32 runs against the f64 one: each gather rounds a handful of times, so the
/// relative error grows at most linearly with the Manhattan distance M from the light's cell;
/// in a homogeneous medium (closed form (M + 1)·K·h) it stays within (M + 2)·8·2⁻²⁴ relative
/// for the as-stated methods (tested, tests/smoke_propagate_real.rs).
///
/// # Errors
/// An unsupported-operation error if `light` is outside the box of `k`
/// ([`light_cell`]).
pub fn propagate_in<R: Real>(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
) -> Result<Grid3<f64>> {
    let occ = Occupancy::of(k);
    Ok(propagate_sweep::<R>(k, light, method, occ.as_ref())?.tau)
}

/// Whether a gather in `R` over `k` whose inputs are all ±0 is guaranteed to give +0: the
/// box, the light and the cell lengths are finite in `R`, four times the squared box diagonal
/// is finite (so every centre-to-light length and step is finite), and 0 divided by a quarter
/// of the smallest cell length is +0 (every weight sum is at least about half a cell length,
/// so no 0/0 and no 0·∞ from an approximate reciprocal).
fn zero_gathers_are_zero<R: Real>(k: &Grid3<f64>, light: DVec3) -> bool {
    let fin = |v: R| v.to_f64().is_finite();
    let mut diag2 = R::zero();
    let mut hmin = f64::INFINITY;
    for a in 0..3 {
        let (lo, hi, s) = (
            R::from_f64(k.min[a]),
            R::from_f64(k.max[a]),
            R::from_f64(light[a]),
        );
        let h = (hi - lo) / R::from_f64(k.dims[a] as f64);
        if !(fin(lo) && fin(hi) && fin(s) && fin(h)) {
            return false;
        }
        hmin = hmin.min(h.to_f64());
        diag2 = (hi - lo).mad(hi - lo, diag2);
    }
    let q = R::from_f64(hmin) * R::from_f64(0.25);
    fin(R::from_f64(4.0) * diag2) && (R::zero() / q).to_f64() == 0.0
}

/// The sweep of [`propagate_in`] with empty-region skipping made explicit: with `occupancy`
/// (built by [`Occupancy::of`] on `k`, shareable between lights) every cell X whose
/// *predecessor box* — the box of cells spanned by the light's cell L and X — holds no medium
/// is left at +0 without computing its gather; with `None` every cell is computed (the
/// unskipped baseline).
///
/// Why the skip changes no bit: a cell's gather reads only itself and neighbours of smaller
/// Manhattan distance, each one step towards L on its axis, hence inside X's predecessor box,
/// whose own predecessor boxes are inside X's. By induction over the sweep order, if X's box
/// holds only ±0 extinction then every value the gather reads is +0 (a skipped or computed
/// +0; L's own start K(L)·h may be −0, which reaches the sums as w·(−0) + (+0) = +0), and
/// `K·step + Σ w·τ / Σ w` is ±0·finite + (+0)/positive = +0 — provided the arithmetic keeps
/// those factors finite and non-zero, which `zero_gathers_are_zero` checks once per call
/// (skipping is off where it fails). L's cell is always computed. In each octant row (z
/// outwards from L) the empty boxes form a prefix, found by binary search on the table, so
/// skipped rows cost O(log n).
///
/// # Errors
/// [`light_cell`]'s refusal of a light outside the box; an unsupported-operation
/// error if `occupancy` was built for a grid of other dims.
pub fn propagate_sweep<R: Real>(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
    occupancy: Option<&Occupancy>,
) -> Result<Sweep> {
    sweep_stored::<R>(k, light, method, occupancy, None)
}

/// [`propagate_in`] with every value stored in `store` as it is written — Algorithm 11's
/// ping-pong on a GPU, whose passes write each newly reached cell to a texture of that format
/// and whose later gathers read it back (12.3.6's 16-bit volumes), rather than one rounding
/// of the finished volume. The light's start value and every gather's result pass through
/// [`Store::round`] before any neighbour reads them. Re-storing an already stored value (the
/// ping-pong's copy of visited cells) changes nothing for either [`crate::real::Rounding`],
/// so this single sweep equals the ping-pong with per-pass storage, value for value (a chain
/// is checked against the stored recurrence below; the GPU port's ping-pong, tests/gpu/smoke.rs,
/// meets the emulation's worst cell bit for bit).
///
/// Error against the unstored sweep: each stored value carries its own rounding (≤ ½ unit in
/// the last place of the format, nearest; < 1 unit, toward zero, always towards 0) and
/// inherits the stored errors of its neighbours through the normalised weights, so the
/// absolute error at Manhattan distance M is at most Σ over the M + 1 stores on the way of
/// their units — for f16 about (M + 1)·2⁻¹¹·τ relative (nearest: half that, and in practice
/// a random walk); measured by `brume budget`.
///
/// # Errors
/// As [`propagate_in`].
pub fn propagate_stored_in<R: Real>(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
    store: Store,
) -> Result<Grid3<f64>> {
    let occ = Occupancy::of(k);
    Ok(sweep_stored::<R>(k, light, method, occ.as_ref(), Some(store))?.tau)
}

/// The sweep of [`propagate_sweep`], each written value stored in `store` when given.
fn sweep_stored<R: Real>(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
    occupancy: Option<&Occupancy>,
    store: Option<Store>,
) -> Result<Sweep> {
    let mut tau = vec![R::zero(); k.data.len()];
    let skipped = sweep_core::<R>(k, light, method, occupancy, store, &mut tau)?;
    // exact widening; for f64 the collect reuses the allocation (same layout)
    Ok(Sweep {
        tau: Grid3 {
            dims: k.dims,
            min: k.min,
            max: k.max,
            data: tau.into_iter().map(Real::to_f64).collect(),
        },
        skipped,
    })
}

/// [`propagate_sweep`] in f64 into `tau`, a buffer the caller reuses from light to light: on
/// return `tau` holds the light's τ(X, S) per cell (resized to `k`'s cell count), the same bits
/// as [`propagate_sweep`]'s, whatever `tau` held before (every cell is written, the skipped
/// ones with +0). Returns the number of skipped cells.
///
/// # Errors
/// As [`propagate_sweep`]; `tau` is then left in an unspecified state.
pub fn propagate_sweep_into(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
    occupancy: Option<&Occupancy>,
    tau: &mut Vec<f64>,
) -> Result<u64> {
    let n = k.data.len();
    if tau.capacity() < n {
        // a zeroed allocation, left untouched until the sweep writes it
        *tau = vec![0.0; n];
    } else {
        tau.resize(n, 0.0);
    }
    sweep_core::<f64>(k, light, method, occupancy, None, tau)
}

/// The sweep itself, writing every cell of `tau` (its length: `k`'s cell count) exactly once,
/// so its previous contents do not matter; returns the skipped count.
fn sweep_core<R: Real>(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
    occupancy: Option<&Occupancy>,
    store: Option<Store>,
    tau: &mut [R],
) -> Result<u64> {
    debug_assert_eq!(tau.len(), k.data.len());
    let put = |v: R| -> R {
        match store {
            None => v,
            Some(s) => R::from_f64(s.round(v.to_f64())),
        }
    };
    let l = light_cell(k, light)?;
    if let Some(o) = occupancy {
        if o.dims() != k.dims {
            return Err(Error::Unsupported(format!(
                "occupancy table built for a {:?} grid, the extinction is {:?}",
                o.dims(),
                k.dims
            )));
        }
    }
    let occ = occupancy.filter(|_| zero_gathers_are_zero::<R>(k, light));
    let ctx = CtxR::<R>::new(k, light, method);
    let dims = k.dims;
    let li = k.index(l[0], l[1], l[2]);
    tau[li] = put(ctx.start(l));
    let mut skipped = 0u64;
    // per axis: the + range (light plane included) then the − range, both outwards
    let ranges =
        |a: usize| -> [Vec<usize>; 2] { [(l[a]..dims[a]).collect(), (0..l[a]).rev().collect()] };
    let (rx, ry, rz) = (ranges(0), ranges(1), ranges(2));
    for xs in &rx {
        for ys in &ry {
            for zs in &rz {
                for &i in xs {
                    for &j in ys {
                        // the prefix of this row whose predecessor boxes are empty
                        let first = match occ {
                            Some(o) if zs.first().is_some_and(|&z| o.box_empty(l, [i, j, z])) => {
                                zs.partition_point(|&kk| o.box_empty(l, [i, j, kk]))
                            }
                            Some(_) => 0,
                            None => 0,
                        };
                        let light_row = i == l[0] && j == l[1] && zs.first() == Some(&l[2]);
                        skipped += first as u64 - (light_row && first > 0) as u64;
                        // the skipped prefix is +0 (contiguous in memory, z fastest); the
                        // light's cell, first of its row, keeps its start value
                        if first > 0 {
                            let (a, b) = (zs[0], zs[first - 1]);
                            let row = &mut tau[k.index(i, j, a.min(b))..=k.index(i, j, a.max(b))];
                            // the light's row runs + from the light's cell: row[0]
                            row[light_row as usize..].fill(R::zero());
                        }
                        for &kk in &zs[first..] {
                            let c = [i, j, kk];
                            let d = manhattan(c, l);
                            if d == 0 {
                                continue;
                            }
                            let data = &*tau;
                            let v = ctx.gather(
                                c,
                                |n| manhattan(n, l) < d,
                                |n| data[k.index(n[0], n[1], n[2])],
                            );
                            tau[k.index(i, j, kk)] = put(v);
                        }
                    }
                }
            }
        }
    }
    Ok(skipped)
}

/// [`propagate`] for several lights, the lights in parallel (each light's sweep sequential),
/// results in light order.
///
/// # Errors
/// [`light_cell`]'s refusal, for the first light outside the box (checked before any
/// work).
pub fn propagate_all(
    k: &Grid3<f64>,
    lights: &[DVec3],
    method: Propagation,
) -> Result<Vec<Grid3<f64>>> {
    for &l in lights {
        light_cell(k, l)?;
    }
    let occ = Occupancy::of(k);
    lights
        .par_iter()
        .map(|&l| Ok(propagate_sweep::<f64>(k, l, method, occ.as_ref())?.tau))
        .collect()
}

/// [`propagate`] for many lights with f32 storage of the results, for large volumes: lights
/// are processed `concurrent` at a time (each sweep sequential, in parallel with the others),
/// each f64 result narrowed to f32 (round to nearest) as soon as it is done, so the peak
/// memory is about `concurrent` × 8 + lights × 4 + 4 (the shared [`Occupancy`] table) bytes per
/// cell on top of `k`. Results in
/// light order, bit-identical whatever the thread count.
///
/// # Errors
/// As [`propagate_all`].
pub fn propagate_lights_f32(
    k: &Grid3<f64>,
    lights: &[DVec3],
    method: Propagation,
    concurrent: usize,
) -> Result<Vec<Vec<f32>>> {
    for &l in lights {
        light_cell(k, l)?;
    }
    let occ = Occupancy::of(k);
    let mut out = Vec::with_capacity(lights.len());
    for group in lights.chunks(concurrent.max(1)) {
        let part: Result<Vec<Vec<f32>>> = group
            .par_iter()
            .map(|&l| {
                Ok(propagate_sweep::<f64>(k, l, method, occ.as_ref())?
                    .tau
                    .data
                    .iter()
                    .map(|&v| v as f32)
                    .collect())
            })
            .collect();
        out.extend(part?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::Dtype;
    use crate::real::Rounding;

    /// A 1D chain of unit cells, the light at the centre of cell 0: every cell has one
    /// positive-weight neighbour, with integer weight w = i, so the gather is exactly
    /// τᵢ = K + τᵢ₋₁ (w·τ/w is exact for an 11-bit τ and w < 64), and with per-pass storage
    /// τᵢ = store(K + τᵢ₋₁): the recurrence computed here with half's conversion and an
    /// independent truncation, against the sweep; the store once at the end differs.
    #[test]
    fn per_pass_storage_is_the_stored_recurrence_of_a_chain() {
        let n = 40;
        let k16 = half::f16::from_f64(0.1).to_f64();
        let mut k = Grid3::filled([n, 1, 1], DVec3::ZERO, DVec3::new(n as f64, 1.0, 1.0), k16);
        k.data[0] = k16;
        let s = DVec3::new(0.5, 0.5, 0.5);
        let near = |x: f64| half::f16::from_f64(x).to_f64();
        let trunc = |x: f64| {
            // the largest f16 ≤ x (x > 0): step down from the nearest when it is above
            let t = half::f16::from_f64(x);
            if t.to_f64() > x {
                half::f16::from_bits(t.to_bits() - 1).to_f64()
            } else {
                t.to_f64()
            }
        };
        for (rounding, round) in [
            (Rounding::NearestEven, &near as &dyn Fn(f64) -> f64),
            (Rounding::TowardZero, &trunc),
        ] {
            let store = Store {
                dtype: Dtype::F16,
                rounding,
            };
            let got = propagate_stored_in::<f64>(&k, s, Propagation::Stated, store).unwrap();
            let mut want = vec![round(k16)];
            for i in 1..n {
                want.push(round(k16 + want[i - 1]));
            }
            assert_eq!(got.data, want, "{rounding:?}");
            // one store of the unstored sweep is another volume (0.1 is not an f16)
            let once: Vec<f64> = propagate(&k, s, Propagation::Stated)
                .unwrap()
                .data
                .iter()
                .map(|&v| store.round(v))
                .collect();
            assert_ne!(once, want, "{rounding:?}");
        }
        // toward zero loses on every store: strictly below the nearest-even chain at the end
        let tz = propagate_stored_in::<f64>(
            &k,
            s,
            Propagation::Stated,
            Store {
                dtype: Dtype::F16,
                rounding: Rounding::TowardZero,
            },
        )
        .unwrap();
        let exact = (n as f64) * k16;
        assert!(tz.data[n - 1] < exact);
        // an f64 store is the unstored sweep, bit for bit
        let f64s =
            propagate_stored_in::<f64>(&k, s, Propagation::Stated, Store::nearest(Dtype::F64))
                .unwrap();
        assert_eq!(
            f64s.data,
            propagate(&k, s, Propagation::Stated).unwrap().data
        );
    }
}
