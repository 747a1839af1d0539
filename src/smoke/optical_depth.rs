//! Exact optical-depth references τ(P, S) = ∫ρ ds along the segment P → S (eq. 12.4), in world
//! units, with the medium truncated to the volume's box:
//! - [`dda`]: through a piecewise-constant extinction volume, exact segment lengths per cell by
//!   the 3D DDA ([`crate::grid::dda3`]);
//! - [`exact_rbf`]: through the continuous RBF medium, each Gaussian's line integral over the
//!   part of the segment inside the box in closed form ([`Rbf::line_integral`]).
//!
//! Both give K·|P − S| for a constant medium to rounding (tests).

use super::model::Rbf;
use super::propagate::Propagation;
use crate::error::{Error, Result};
use crate::grid::dda3::{integrate_segment, GridGeom};
use crate::grid::Grid3;
use glam::DVec3;

/// How [`crate::smoke::optical_depths`] computes τ(P, S): the recipe of `brume smoke
/// optical-depth --method` (CLI names in [`OpticalDepthMethod::parse`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OpticalDepthMethod {
    /// Read from an occlusion volume propagated by this method (`opv`, `opv-literal`,
    /// `corrected`).
    Propagated(Propagation),
    /// The EV integrated exactly by the 3D DDA ([`dda`]; `dda`).
    Dda,
    /// The continuous medium integrated exactly ([`exact_rbf`], or the sampled volume;
    /// `exact`).
    Exact,
}

impl OpticalDepthMethod {
    /// Parses `opv`, `opv-literal`, `corrected` ([`Propagation::parse`]), `dda` or `exact`.
    ///
    /// # Errors
    /// A parameter error naming the accepted values for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "dda" => Ok(OpticalDepthMethod::Dda),
            "exact" => Ok(OpticalDepthMethod::Exact),
            _ => Propagation::parse(s)
                .map(OpticalDepthMethod::Propagated)
                .map_err(|_| {
                    Error::param("method", "opv, opv-literal, corrected, dda or exact", s)
                }),
        }
    }
}

impl std::str::FromStr for OpticalDepthMethod {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        OpticalDepthMethod::parse(s)
    }
}

/// τ(P, S) through the piecewise-constant EV, 0 outside its box.
///
/// Error bound: relative ≤ (cells crossed + 2)·2ε plus a few ulps of |P − S| per crossing times
/// the local extinction (the DDA's crossing error); i.e. ≲ 1e-13 relative on grids up to 512³.
pub fn dda(ev: &Grid3<f64>, p: DVec3, s: DVec3) -> f64 {
    let geom = GridGeom::of(ev);
    integrate_segment(geom, p, s, |c| ev.data[ev.index(c[0], c[1], c[2])])
}

/// The part of the segment `p → s` inside the box `[min, max]`, or `None`.
pub fn clip_to_box(min: DVec3, max: DVec3, p: DVec3, s: DVec3) -> Option<(DVec3, DVec3)> {
    let geom = GridGeom {
        dims: [1, 1, 1],
        min,
        max,
    };
    let d = s - p;
    let (t0, t1) = geom.clip(p, d, 0.0, 1.0)?;
    let a = if t0 == 0.0 { p } else { p + t0 * d };
    let b = if t1 == 1.0 { s } else { p + t1 * d };
    Some((a, b))
}

/// τ(P, S) through the continuous medium Σ cᵢe^{−aᵢ²‖x − bᵢ‖²} truncated to the box
/// `[min, max]`, in closed form (erf differences taken cancellation-free).
///
/// Error bound: relative ≤ ~1e-14 per Gaussian term (see [`Rbf::line_integral`]) plus the
/// summation's N·ε; no cut-off is applied. Cost O(N) per segment.
pub fn exact_rbf(rbfs: &[Rbf], min: DVec3, max: DVec3, p: DVec3, s: DVec3) -> f64 {
    let Some((a, b)) = clip_to_box(min, max, p, s) else {
        return 0.0;
    };
    let mut t = 0.0;
    for r in rbfs {
        t += r.line_integral(a, b);
    }
    t
}
