//! The multi-light driver of [`Propagator`]: one volume per light, lights in parallel, over the
//! extinction each light sees ([`Lights`]), with per-worker buffers reused from light to light.

use super::cells::light_cell;
use super::occupied_cells::OccupiedCells;
use super::recipe::{Propagator, Schedule};
use crate::error::{Error, Result};
use crate::grid::Grid3;
use glam::DVec3;
use rayon::prelude::*;

/// What a multi-light propagation runs over: the lights, and the extinction at the OPV's cells each
/// one sees — one volume shared by every light, or one per light (a light that moves geometry
/// sees its own).
pub trait Lights: Sync {
    /// One worker's buffers for [`Lights::extinction`], reused from light to light.
    type Scratch: Default + Send;

    /// The number of lights.
    fn len(&self) -> usize;

    /// Whether there are no lights.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Light `i`'s position.
    fn position(&self, i: usize) -> DVec3;

    /// The number of cells of every light's extinction (the OPV's).
    fn cells(&self) -> usize;

    /// The extinction every light sees, when they all see the same one (its
    /// [`OccupiedCells`] table is then built once for all lights).
    fn shared(&self) -> Option<&Grid3<f64>>;

    /// Light `i`'s own extinction at the OPV's cells, built in `scratch` (called only when
    /// [`Lights::shared`] is `None`). Every buffer it reads must be fully overwritten, so the
    /// result does not depend on what `scratch` held.
    fn extinction<'s>(&'s self, i: usize, scratch: &'s mut Self::Scratch) -> &'s Grid3<f64>;
}

/// One extinction volume seen by every light ([`Lights`]).
#[derive(Clone, Copy, Debug)]
pub struct SharedExtinction<'a> {
    k: &'a Grid3<f64>,
    lights: &'a [DVec3],
}

impl<'a> SharedExtinction<'a> {
    /// The lights at `lights` over `k`.
    ///
    /// # Errors
    /// [`light_cell`]'s refusal, for the first light outside the box.
    pub fn new(k: &'a Grid3<f64>, lights: &'a [DVec3]) -> Result<Self> {
        for &l in lights {
            light_cell(k, l)?;
        }
        Ok(SharedExtinction { k, lights })
    }
}

impl Lights for SharedExtinction<'_> {
    type Scratch = ();

    fn len(&self) -> usize {
        self.lights.len()
    }

    fn position(&self, i: usize) -> DVec3 {
        self.lights[i]
    }

    fn cells(&self) -> usize {
        self.k.data.len()
    }

    fn shared(&self) -> Option<&Grid3<f64>> {
        Some(self.k)
    }

    fn extinction<'s>(&'s self, _: usize, _: &'s mut ()) -> &'s Grid3<f64> {
        self.k
    }
}

impl Propagator {
    /// One volume per light of `lights` ([`Propagator::run`] over the extinction the light
    /// sees), lights in parallel (each light's propagation sequential), results in light order.
    /// When the lights share their extinction its [`OccupiedCells`] table is built once.
    ///
    /// `progress` is called once per finished light in wavefront order, once per ping-pong
    /// pass with [`Schedule::PingPong`] (at most `nx + ny + nz − 2` passes a light), from any
    /// worker thread, in no particular order ([`crate::image::Progress`]): a front end's
    /// progress bar. The volumes do not depend on it.
    ///
    /// # Errors
    /// Those of [`Propagator::run`], for the first failing light in light order.
    pub fn volumes<L: Lights>(
        &self,
        lights: &L,
        progress: crate::image::Progress<'_>,
    ) -> Result<Vec<Grid3<f64>>> {
        let table = lights.shared().and_then(|k| self.table(k));
        let pool = ScratchPool::<L::Scratch>::default();
        (0..lights.len())
            .into_par_iter()
            .map(|i| {
                pool.with(|scratch| {
                    let tau = if self.schedule == Schedule::PingPong {
                        Vec::new()
                    } else {
                        vec![0.0; lights.cells()]
                    };
                    self.light_volume(lights, i, table.as_ref(), scratch, progress, tau)
                })
            })
            .collect()
    }

    /// [`Propagator::volumes`] handed one at a time to `each(light index, volume)`, on the
    /// worker thread that computed it, in no particular order, so that only one volume per
    /// worker thread is held at once: each worker keeps one set of buffers (those of
    /// [`Lights::extinction`], τ) and reuses it for every light it propagates. Every buffer is
    /// fully overwritten for each light, so the volume handed to `each` has the same bits as
    /// [`Propagator::volumes`]' entry for that light, whichever worker ran it and whatever it
    /// ran before. `progress` as in [`Propagator::volumes`].
    ///
    /// # Errors
    /// The first error in light order, of the propagation or of `each` (every light is still
    /// attempted).
    pub fn volumes_each<L: Lights, E>(
        &self,
        lights: &L,
        progress: crate::image::Progress<'_>,
        each: impl Fn(usize, &Grid3<f64>) -> std::result::Result<(), E> + Sync,
    ) -> std::result::Result<(), E>
    where
        E: From<Error> + Send,
    {
        let table = lights.shared().and_then(|k| self.table(k));
        let pool = ScratchPool::<L::Scratch>::default();
        let results: Vec<std::result::Result<(), E>> = (0..lights.len())
            .into_par_iter()
            .map(|i| {
                pool.with(|scratch| {
                    let tau = std::mem::take(&mut scratch.tau);
                    let v = self.light_volume(lights, i, table.as_ref(), scratch, progress, tau)?;
                    let r = each(i, &v);
                    if self.schedule != Schedule::PingPong {
                        scratch.tau = v.data;
                    }
                    r
                })
            })
            .collect();
        results.into_iter().collect()
    }

    /// Light `i`'s volume, its τ written into `tau` (any contents, reused); the light's own
    /// extinction (when not shared) built in `scratch`, its table with it.
    fn light_volume<L: Lights>(
        &self,
        lights: &L,
        i: usize,
        shared_table: Option<&OccupiedCells>,
        scratch: &mut Scratch<L::Scratch>,
        progress: crate::image::Progress<'_>,
        mut tau: Vec<f64>,
    ) -> Result<Grid3<f64>> {
        let s = lights.position(i);
        let own_table;
        let (k, table) = match lights.shared() {
            Some(k) => (k, shared_table),
            None => {
                let k = lights.extinction(i, &mut scratch.lights);
                own_table = self.table(k);
                (k, own_table.as_ref())
            }
        };
        self.run_with(k, s, table, progress, &mut tau)?;
        if self.schedule == Schedule::Wavefront {
            if let Some(p) = progress {
                p();
            }
        }
        Ok(Grid3 {
            dims: k.dims,
            min: k.min,
            max: k.max,
            data: tau,
        })
    }
}

/// One worker's buffers, reused from light to light: those of [`Lights::extinction`] and τ.
#[derive(Default)]
struct Scratch<S> {
    lights: S,
    tau: Vec<f64>,
}

/// The buffers of the lights being propagated: a worker takes a free set (or a new one) for
/// each light and gives it back after, so there are at most as many sets as lights run at
/// once.
struct ScratchPool<S>(std::sync::Mutex<Vec<Scratch<S>>>);

impl<S> Default for ScratchPool<S> {
    fn default() -> Self {
        ScratchPool(std::sync::Mutex::new(Vec::new()))
    }
}

impl<S: Default> ScratchPool<S> {
    fn with<T>(&self, f: impl FnOnce(&mut Scratch<S>) -> T) -> T {
        let lock = || self.0.lock().unwrap_or_else(|p| p.into_inner());
        let mut scratch = lock().pop().unwrap_or_default();
        let r = f(&mut scratch);
        lock().push(scratch);
        r
    }
}
