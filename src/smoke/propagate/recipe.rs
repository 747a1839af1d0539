//! The propagation recipe ([`Propagator`]): which method, in which order, in which arithmetic,
//! with which storage, skipping empty regions or not — and its runs for one light.

use super::method::Propagation;
use super::occupied_cells::OccupiedCells;
use super::pingpong::propagate_pingpong_progress;
use super::wavefront::wavefront_in;
use crate::error::{Error, Result};
use crate::grid::Grid3;
use crate::real::{Arith, ArithFn, Real, Store};
use glam::DVec3;

/// The order in which a [`Propagator`] visits the cells.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Schedule {
    /// One pass in wavefront order from the light's cell (Algorithm 11's result, O(cells)):
    /// see [`Propagator`].
    #[default]
    Wavefront,
    /// Algorithm 11's ping-pong passes over every cell, as a GPU runs them
    /// ([`propagate_pingpong`](super::propagate_pingpong); f64, no skipping): the same bits as
    /// [`Schedule::Wavefront`], O(cells × passes).
    PingPong,
}

impl Schedule {
    /// [`Schedule::PingPong`] when `pingpong`, else [`Schedule::Wavefront`].
    pub fn pingpong(pingpong: bool) -> Schedule {
        if pingpong {
            Schedule::PingPong
        } else {
            Schedule::Wavefront
        }
    }
}

/// How a [`Propagator`] stores the values it writes (the OPV's texture format on a GPU).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Storage {
    /// Every value as computed, widened exactly to f64.
    #[default]
    Unstored,
    /// The finished volume stored once ([`Store::round`] of every value).
    Once(Store),
    /// Every value stored as it is written, before any neighbour reads it: Algorithm 11's
    /// ping-pong on a GPU, whose passes write each newly reached cell to a texture of that
    /// format and whose later gathers read it back (12.3.6's 16-bit volumes), rather than one
    /// rounding of the finished volume.
    ///
    /// Error against the unstored propagation: each stored value carries its own rounding (≤ ½
    /// unit in the last place of the format, nearest; < 1 unit, toward zero, always towards 0)
    /// and inherits the stored errors of its neighbours through the normalised weights, so the
    /// absolute error at Manhattan distance M is at most Σ over the M + 1 stores on the way of
    /// their units — for f16 about (M + 1)·2⁻¹¹·τ relative (nearest: half that, and in
    /// practice a random walk); measured by `brume budget`.
    PerWrite(Store),
}

/// The propagation recipe (12.3.4, eq. 12.8–12.9, Algorithms 11–12): τ(X, S) from a light S to
/// every cell X of an extinction volume `k` at the OPV's resolution (see
/// [`extinction_at`](super::extinction_at)), by [`Propagation`] `method`, with
/// - the schedule ([`Schedule`]): by default one pass in wavefront order, O(cells), sequential
///   within a light (so trivially thread-independent);
/// - the arithmetic ([`Arith`], default f64): with [`Arith::F64`] the oracle; with the emulated
///   f32 models what a shader running the propagation computes (the extinction read from `k`
///   rounded to f32 at each fetch; box, light and cell lengths rounded to f32 once), with or
///   without fused multiply-add and fast division; the results are converted back to f64
///   exactly;
/// - the storage ([`Storage`], default none): of the finished volume, or at every write;
/// - empty-region skipping (default on): cells whose predecessor box — the box of cells
///   spanned by the light's cell and the cell — holds no medium are left at +0 without
///   computing their gather, changing no bit (an [`OccupiedCells`] table, built once per
///   extinction volume and shared by its lights).
///
/// [`Propagator::run`] propagates one light; [`Propagator::volumes`] and
/// [`Propagator::volumes_each`] drive many ([`Lights`](super::Lights)).
///
/// Error against the exact τ: the corrected method is exact to ~(Manhattan distance)·4ε
/// relative in a homogeneous medium and equals the DDA on the axes through a light at a cell
/// centre; the as-stated methods overestimate by up to √3 far from the light along body
/// diagonals, and by 2× next to it (tabulated in notes/benchmarks.md). Error of the f32 runs
/// against the f64 one: each gather rounds a handful of times, so the relative error grows at
/// most linearly with the Manhattan distance M from the light's cell; in a homogeneous medium
/// (closed form (M + 1)·K·h) it stays within (M + 2)·8·2⁻²⁴ relative for the as-stated methods
/// (tested, tests/smoke_propagate_real.rs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Propagator {
    pub(super) method: Propagation,
    pub(super) schedule: Schedule,
    pub(super) arith: Arith,
    pub(super) storage: Storage,
    pub(super) skip_empty: bool,
}

/// One light's propagation with its statistics ([`Propagator::run_counted`]).
#[derive(Clone, Debug)]
pub struct Propagated {
    /// τ(X, S) per cell.
    pub tau: Grid3<f64>,
    /// Cells whose gather was skipped because their predecessor box holds no medium.
    pub skipped: u64,
}

impl Propagator {
    /// `method` in wavefront order, in f64, unstored, skipping empty regions: the oracle.
    pub const fn new(method: Propagation) -> Propagator {
        Propagator {
            method,
            schedule: Schedule::Wavefront,
            arith: Arith::F64,
            storage: Storage::Unstored,
            skip_empty: true,
        }
    }

    /// This recipe visiting the cells in `schedule`'s order.
    pub const fn schedule(self, schedule: Schedule) -> Propagator {
        Propagator { schedule, ..self }
    }

    /// This recipe computing in arithmetic `arith`.
    pub const fn arith(self, arith: Arith) -> Propagator {
        Propagator { arith, ..self }
    }

    /// This recipe storing its values as `storage` says.
    pub const fn storage(self, storage: Storage) -> Propagator {
        Propagator { storage, ..self }
    }

    /// This recipe skipping empty regions (`true`) or computing every gather (`false`, the
    /// unskipped baseline; the same bits).
    pub const fn skip_empty(self, skip_empty: bool) -> Propagator {
        Propagator { skip_empty, ..self }
    }

    /// The propagation method.
    pub fn method(&self) -> Propagation {
        self.method
    }

    /// The arithmetic.
    pub fn arithmetic(&self) -> Arith {
        self.arith
    }

    /// τ(X, `light`) for every cell of `k`.
    ///
    /// # Errors
    /// An unsupported-operation error if `light` is outside the box of `k`
    /// ([`light_cell`](super::light_cell)); a parameter error (`schedule`) for the ping-pong
    /// schedule with an emulated arithmetic or per-write storage (the ping-pong runs in f64).
    pub fn run(&self, k: &Grid3<f64>, light: DVec3) -> Result<Grid3<f64>> {
        Ok(self.run_counted(k, light)?.tau)
    }

    /// [`Propagator::run`] with the number of skipped cells (0 when skipping is off, or for the
    /// ping-pong schedule).
    ///
    /// # Errors
    /// As [`Propagator::run`].
    pub fn run_counted(&self, k: &Grid3<f64>, light: DVec3) -> Result<Propagated> {
        let mut tau = Vec::new();
        let skipped = self.run_into(k, light, None, &mut tau)?;
        Ok(Propagated {
            tau: Grid3 {
                dims: k.dims,
                min: k.min,
                max: k.max,
                data: tau,
            },
            skipped,
        })
    }

    /// [`Propagator::run`] into `tau`, a buffer the caller reuses from light to light: on
    /// return `tau` holds the light's τ(X, S) per cell (resized to `k`'s cell count), the same
    /// bits as [`Propagator::run`]'s, whatever `tau` held before (every cell is written, the
    /// skipped ones with +0). When skipping, `shared` is `k`'s table ([`OccupiedCells::of`]),
    /// built once for the lights that see `k`, or `None` to build it here; without skipping it
    /// is not read. Returns the number of skipped cells.
    ///
    /// # Errors
    /// As [`Propagator::run`], and an unsupported-operation error if `shared` was built for a
    /// grid of other dims; `tau` is then left in an unspecified state.
    pub fn run_into(
        &self,
        k: &Grid3<f64>,
        light: DVec3,
        shared: Option<&OccupiedCells>,
        tau: &mut Vec<f64>,
    ) -> Result<u64> {
        let own;
        let table = match shared {
            Some(t) => Some(t),
            None => {
                own = self.table(k);
                own.as_ref()
            }
        };
        self.run_with(k, light, table, None, tau)
    }

    /// The [`OccupiedCells`] table this recipe reads for `k` (`None` when it does not skip).
    pub(super) fn table(&self, k: &Grid3<f64>) -> Option<OccupiedCells> {
        (self.skip_empty && self.schedule == Schedule::Wavefront)
            .then(|| OccupiedCells::of(k))
            .flatten()
    }

    /// The run of one light over `k` with `table` (built by [`Propagator::table`] for `k`, or
    /// shared between lights), calling `progress` after every ping-pong pass.
    pub(super) fn run_with(
        &self,
        k: &Grid3<f64>,
        light: DVec3,
        table: Option<&OccupiedCells>,
        progress: crate::image::Progress<'_>,
        tau: &mut Vec<f64>,
    ) -> Result<u64> {
        let skipped = match self.schedule {
            Schedule::PingPong => {
                if !self.arith.is_f64() || matches!(self.storage, Storage::PerWrite(_)) {
                    return Err(Error::param(
                        "schedule",
                        "the wavefront schedule for an emulated arithmetic or per-write \
                         storage (the ping-pong passes run in f64)",
                        "ping-pong",
                    ));
                }
                *tau = propagate_pingpong_progress(k, light, self.method, progress)?
                    .0
                    .data;
                0
            }
            Schedule::Wavefront => {
                let n = k.data.len();
                if tau.capacity() < n {
                    // a zeroed allocation, left untouched until the pass writes it
                    *tau = vec![0.0; n];
                } else {
                    tau.resize(n, 0.0);
                }
                let store = match self.storage {
                    Storage::PerWrite(s) => Some(s),
                    _ => None,
                };
                self.arith.dispatch(Pass {
                    k,
                    light,
                    method: self.method,
                    table: table.filter(|_| self.skip_empty),
                    store,
                    tau,
                })?
            }
        };
        if let Storage::Once(s) = self.storage {
            for v in tau.iter_mut() {
                *v = s.round(*v);
            }
        }
        Ok(skipped)
    }
}

/// The wavefront pass in the arithmetic [`Arith::dispatch`] picks.
struct Pass<'a> {
    k: &'a Grid3<f64>,
    light: DVec3,
    method: Propagation,
    table: Option<&'a OccupiedCells>,
    store: Option<Store>,
    tau: &'a mut [f64],
}

impl ArithFn for Pass<'_> {
    type Output = Result<u64>;
    fn call<R: Real>(self) -> Result<u64> {
        wavefront_in::<R>(
            self.k,
            self.light,
            self.method,
            self.table,
            self.store,
            self.tau,
        )
    }
}
