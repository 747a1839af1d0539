//! Algorithm 11's result in one pass, O(cells): the propagation in *wavefront order* (every
//! cell after the cells of smaller Manhattan distance from the light's cell on its side), with
//! empty-region skipping, in any arithmetic [`Real`] — the kernel behind
//! [`Propagator`](super::Propagator).
//!
//! Order: the eight octants around the light's cell (+ before − on each axis, the light's
//! planes in the + octants), each scanned outwards from the light, z fastest (contiguous in
//! memory). Each cell's gather reads only neighbours of smaller Manhattan distance (the
//! wavefront's "visited at an earlier step"), which lie towards the light on their axis and so
//! are already final: the order is equivalent to the Manhattan-distance order
//! ([`propagate_manhattan`](super::propagate_manhattan)) and the values equal
//! [`propagate_pingpong`](super::propagate_pingpong)'s bit for bit (tests).
//!
//! Empty regions: with an [`OccupiedCells`] table of `k`, every cell X whose *predecessor box*
//! — the box of cells spanned by the light's cell L and X — holds no medium is left at +0
//! without computing its gather. Why the skip changes no bit: a cell's gather reads only itself
//! and neighbours of smaller Manhattan distance, each one step towards L on its axis, hence
//! inside X's predecessor box, whose own predecessor boxes are inside X's. By induction over
//! the order, if X's box holds only ±0 extinction then every value the gather reads is +0 (a
//! skipped or computed +0; L's own start K(L)·h may be −0, which reaches the sums as
//! w·(−0) + (+0) = +0), and `K·step + Σ w·τ / Σ w` is ±0·finite + (+0)/positive = +0 —
//! provided the arithmetic keeps those factors finite and non-zero, which
//! `zero_gathers_are_zero` checks once per call (skipping is off where it fails). L's cell is
//! always computed. In each octant row (z outwards from L) the empty boxes form a prefix, found
//! by binary search on the table, so skipped rows cost O(log n).
//!
//! Storage at every write (Algorithm 11's ping-pong on a GPU, whose passes write each newly
//! reached cell to a texture of that format and whose later gathers read it back): the light's
//! start value and every gather's result pass through [`Store::round`] before any neighbour
//! reads them. Re-storing an already stored value (the ping-pong's copy of visited cells)
//! changes nothing for either [`crate::real::Rounding`], so this single pass equals the
//! ping-pong with per-pass storage, value for value (a chain is checked against the stored
//! recurrence below; the GPU port's ping-pong, tests/gpu/smoke.rs, meets the emulation's worst
//! cell bit for bit).

use super::cells::light_cell;
use super::gather::{manhattan, GatherIn};
use super::method::Propagation;
use super::occupied_cells::OccupiedCells;
use crate::error::{Error, Result};
use crate::grid::Grid3;
use crate::real::{Real, Store};
use glam::DVec3;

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

/// The wavefront pass in arithmetic `R`, writing every cell of `tau` (its length: `k`'s cell
/// count) exactly once, so its previous contents do not matter; returns the number of cells
/// skipped (left at +0 without a gather) by `occupied`. Values are held in `tau` as f64 (an `R`
/// value widened exactly, read back exactly), each stored in `store` when given.
///
/// # Errors
/// [`light_cell`]'s refusal of a light outside the box; an unsupported-operation error if
/// `occupied` was built for a grid of other dims.
pub(super) fn wavefront_in<R: Real>(
    k: &Grid3<f64>,
    light: DVec3,
    method: Propagation,
    occupied: Option<&OccupiedCells>,
    store: Option<Store>,
    tau: &mut [f64],
) -> Result<u64> {
    debug_assert_eq!(tau.len(), k.data.len());
    let put = |v: R| -> f64 {
        match store {
            None => v.to_f64(),
            Some(s) => s.round(v.to_f64()),
        }
    };
    let l = light_cell(k, light)?;
    if let Some(o) = occupied {
        if o.dims() != k.dims {
            return Err(Error::Unsupported(format!(
                "occupancy table built for a {:?} grid, the extinction is {:?}",
                o.dims(),
                k.dims
            )));
        }
    }
    let occ = occupied.filter(|_| zero_gathers_are_zero::<R>(k, light));
    let gather = GatherIn::<R>::new(k, light, method);
    let dims = k.dims;
    let li = k.index(l[0], l[1], l[2]);
    tau[li] = put(gather.start(l));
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
                            row[light_row as usize..].fill(0.0);
                        }
                        for &kk in &zs[first..] {
                            let c = [i, j, kk];
                            let d = manhattan(c, l);
                            if d == 0 {
                                continue;
                            }
                            let data = &*tau;
                            let v = gather.gather(
                                c,
                                |n| manhattan(n, l) < d,
                                |n| R::from_f64(data[k.index(n[0], n[1], n[2])]),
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

#[cfg(test)]
mod tests {
    use super::super::{Propagator, Storage};
    use super::*;
    use crate::io::Dtype;
    use crate::real::Rounding;

    fn stored(k: &Grid3<f64>, s: DVec3, store: Store) -> Grid3<f64> {
        Propagator::new(Propagation::Stated)
            .storage(Storage::PerWrite(store))
            .run(k, s)
            .unwrap()
    }

    /// A 1D chain of unit cells, the light at the centre of cell 0: every cell has one
    /// positive-weight neighbour, with integer weight w = i, so the gather is exactly
    /// τᵢ = K + τᵢ₋₁ (w·τ/w is exact for an 11-bit τ and w < 64), and with per-pass storage
    /// τᵢ = store(K + τᵢ₋₁): the recurrence computed here with half's conversion and an
    /// independent truncation, against the per-write stored pass; the store once at the end differs.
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
            let got = stored(&k, s, store);
            let mut want = vec![round(k16)];
            for i in 1..n {
                want.push(round(k16 + want[i - 1]));
            }
            assert_eq!(got.data, want, "{rounding:?}");
            // one store of the unstored pass is another volume (0.1 is not an f16)
            let once: Vec<f64> = Propagator::new(Propagation::Stated)
                .run(&k, s)
                .unwrap()
                .data
                .iter()
                .map(|&v| store.round(v))
                .collect();
            assert_ne!(once, want, "{rounding:?}");
        }
        // toward zero loses on every store: strictly below the nearest-even chain at the end
        let tz = stored(
            &k,
            s,
            Store {
                dtype: Dtype::F16,
                rounding: Rounding::TowardZero,
            },
        );
        let exact = (n as f64) * k16;
        assert!(tz.data[n - 1] < exact);
        // an f64 store is the unstored pass, bit for bit
        let f64s = stored(&k, s, Store::nearest(Dtype::F64));
        assert_eq!(
            f64s.data,
            Propagator::new(Propagation::Stated)
                .run(&k, s)
                .unwrap()
                .data
        );
    }
}
