//! Run time against error for one accuracy knob: the knobs and what each sets, the references,
//! the timed runs, and the sweep's points, Pareto front, CSV and plot.
//!
//! For each value the knob is set, the as-stated method is run `repeats` times (the median
//! wall time is kept, [`timed`]) and its error measured with [`crate::oracle::rel_rms`] against
//! a reference computed once, outside the timed loop.
//!
//! | file | holds |
//! | --- | --- |
//! | `fog.rs` | [`fog::FogKnob`], [`fog::FogSweep`]: the fog knobs, their integrators, the runs |
//! | `smoke.rs` | [`smoke::SmokeKnob`]: the smoke optical-depth and render knobs, references, runs |
//! | `timing.rs` | [`timed`]: the median wall time of repeated runs |
//! | `plot.rs` | [`SweepPoint`], [`pareto_front`], [`write_csv`], `plot_png` (feature `plot`) |

mod domain;
pub mod fog;
mod plot;
pub mod smoke;
mod timing;

/// The sweep plot (PNG through plotters), with the `plot` feature (part of the default `cli`).
#[cfg(feature = "plot")]
pub use plot::plot_png;
pub use plot::{pareto_front, tick_label, write_csv, SweepPoint};
pub use timing::timed;
