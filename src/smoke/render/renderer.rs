//! The renderer abstraction: the [`Renderer`] trait every smoke renderer implements and
//! [`RenderMethod`], the recipe naming one (built by [`RenderMethod::build`]).

use super::setup::Setup;
use super::trace::Trace;
use crate::error::{Error, Result};
use crate::grid::Grid3;
use glam::DVec3;

/// Which renderer: the recipe [`RenderMethod::build`] turns into a [`Renderer`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenderMethod {
    /// Algorithm 13 as printed ([`StatedRenderer`](super::StatedRenderer)).
    Stated,
    /// The consistent variant ([`CorrectedRenderer`](super::CorrectedRenderer)).
    Corrected,
    /// Eq. 12.6 to a tolerance ([`ExactRenderer`](super::ExactRenderer)).
    Exact,
}

impl RenderMethod {
    /// Parses `stated`, `corrected` or `exact`.
    ///
    /// # Errors
    /// A parameter error naming the accepted values for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "stated" => Ok(RenderMethod::Stated),
            "corrected" => Ok(RenderMethod::Corrected),
            "exact" => Ok(RenderMethod::Exact),
            _ => Err(Error::param("method", "stated, corrected or exact", s)),
        }
    }
}

impl std::str::FromStr for RenderMethod {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        RenderMethod::parse(s)
    }
}

/// A smoke renderer: the radiance along one view ray from the volumes of its [`Setup`].
pub trait Renderer: Sync {
    /// Which method this is.
    fn method(&self) -> RenderMethod;
    /// The volumes, camera and skipping counters it renders with.
    fn setup(&self) -> &Setup<'_>;
    /// The occlusion volumes it reads, one per light (empty for the exact renderer).
    fn occlusion(&self) -> &[Grid3<f64>] {
        &[]
    }
    /// Radiance along the ray o + t·d (|d| = 1).
    fn radiance(&self, o: DVec3, d: DVec3) -> [f64; 3];
    /// [`Renderer::radiance`] reporting each step to `trace` (the same bits; while the trace is
    /// active nothing is skipped as empty, so every step is listed).
    fn trace(&self, o: DVec3, d: DVec3, trace: &mut dyn Trace) -> [f64; 3];
    /// The ray interval outside which a render skips every sample as empty (`None`: the ray
    /// skips nothing; an empty interval: it skips every sample). For traces.
    fn would_skip(&self, _o: DVec3, _d: DVec3) -> Option<(f64, f64)> {
        None
    }
}
