//! The stress suite behind `brume stress`: every algorithm pushed to the ends of its accepted
//! range (orders, sizes, magnitudes from subnormal to near overflow, extreme geometry) and each
//! case compared with an independent reference — a closed form, an exact construction, a second
//! implementation, or values computed offline in arbitrary precision (mpmath, the scripts and
//! their output under `fixtures/stress/`). Inputs outside the documented range must be refused
//! with an error naming the parameter; a case passes when its error is finite and within its
//! stated bound, or when it is refused as documented.
//!
//! One file per algorithm family: [`wavelet`] (B-spline roots, periodic and zero-extended
//! transforms), [`fog`] (ray normalisation, the exact integrator over γ, cell sizes, magnitudes
//! and geometry), [`smoke`] (RBF densities and line integrals), [`scene`] (scene-file values at
//! their limits). [`Report`] is the table. [`fuzz`] is the mutation fuzzer of every parser and
//! file entry point (`brume stress --fuzz N`).

pub mod fog;
pub mod fuzz;
pub mod scene;
pub mod smoke;
pub mod wavelet;

mod case;

pub use case::{max_err, rel_err, Case, Extent, Outcome, Report};

/// Runs every family's cases; `progress` is called with each family's name as it starts.
/// Deterministic: the same table (bit for bit in every figure) whatever the thread count.
pub fn run(extent: Extent, progress: &mut dyn FnMut(&str)) -> Report {
    let mut r = Report::default();
    progress("bspline and wavelet");
    r.cases.extend(wavelet::cases(extent));
    progress("fog");
    r.cases.extend(fog::cases(extent));
    progress("smoke");
    r.cases.extend(smoke::cases(extent));
    progress("scene files");
    r.cases.extend(scene::cases(extent));
    r
}
