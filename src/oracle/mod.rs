//! The oracle workflow: difference metrics ([`metrics`], [`heatmap`]), the comparison report
//! with its pass criteria ([`report`]), pictures for people ([`figure`], in the embedded
//! [`font`]), error budgets from
//! emulated GPU storage and arithmetic ([`budget`], over [`crate::real`]) for the fog and smoke
//! as-stated kernels, and run-time-against-error sweeps of their accuracy knobs ([`sweep`]).
//! The metrics know nothing of how a quantity was produced; the budgets and sweeps run the
//! fog and smoke kernels themselves, so every oracle workflow of the CLI is a library call.

pub mod budget;
#[cfg(feature = "plot")]
pub mod figure;
#[cfg(feature = "plot")]
pub mod font;
pub mod heatmap;
pub mod metrics;
pub mod report;
pub mod sweep;

pub use metrics::{compare, rel_rms, ulps_f32, Metrics, Tolerance};
pub use report::{diff_report, Criteria, DiffReport, InputNames, Verdict};
