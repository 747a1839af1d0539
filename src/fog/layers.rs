//! The fog's pyramid layers (eq. 8.12–8.13) from the wavelet decomposition of the fogmap.

use super::model::FogModel;
use crate::error::{Error, Result};

/// Replaces `fog.layers` by the `levels`-step decomposition of the fogmap.
pub fn decompose(fog: &mut FogModel, levels: usize) -> Result<()> {
    let _ = (fog, levels);
    Err(Error::Unsupported(
        "levels > 0 needs the wavelet pyramid, which this build does not have yet".into(),
    ))
}
