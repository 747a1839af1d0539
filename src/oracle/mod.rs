//! The oracle workflow: difference metrics, error budgets from emulated GPU arithmetic
//! ([`crate::real`]), and
//! run-time-against-error sweeps. Nothing here knows how a quantity was produced.

pub mod budget;
pub mod heatmap;
pub mod metrics;
pub mod sweep;

pub use metrics::{compare, rel_rms, ulps_f32, Metrics, Tolerance};
