//! The propagation methods ([`Propagation`]) and their CLI names.

use crate::error::{Error, Result};

/// Propagation method, named by the project's Stated / Corrected / Exact rule (the exact
/// reference is the DDA through the EV, [`crate::smoke::optical_depth::dda`]). CLI and
/// manifest names: `opv-literal`, `opv`, `corrected` (serialised as `literal`, `flag-aware`,
/// `corrected`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Propagation {
    /// Algorithm 12 as written, literally (unreached neighbours read 0, keep their weight).
    #[serde(rename = "literal")]
    StatedLiteral,
    /// As stated, gathering only from neighbours reached at an earlier step (the "flag-aware"
    /// reading of Algorithm 12; what the stated renderer reads).
    #[serde(rename = "flag-aware")]
    Stated,
    /// Flag-aware with the corrected step length: exact in a homogeneous medium.
    #[serde(rename = "corrected")]
    Corrected,
}

impl Propagation {
    /// Parses a CLI name: `opv` (Stated), `opv-literal` (StatedLiteral) or `corrected`.
    ///
    /// # Errors
    /// A parameter error naming the accepted values for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "opv" => Ok(Propagation::Stated),
            "opv-literal" => Ok(Propagation::StatedLiteral),
            "corrected" => Ok(Propagation::Corrected),
            _ => Err(Error::param("method", "opv, opv-literal or corrected", s)),
        }
    }

    /// The CLI name [`Propagation::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            Propagation::Stated => "opv",
            Propagation::StatedLiteral => "opv-literal",
            Propagation::Corrected => "corrected",
        }
    }
}

impl std::str::FromStr for Propagation {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Propagation::parse(s)
    }
}
