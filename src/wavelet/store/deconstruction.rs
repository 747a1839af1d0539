//! The on-disk deconstruction (thesis 9.1.2.4): `manifest.json` plus `p_det_{j}.npy` and
//! `p_app_{j}.npy` for `j = 0..=L`, every layer a φφ (1D: φ) layer with the element convention
//! of [`crate::wavelet`].
//!
//! ```json
//! { "schema_version": 1, "content": "deconstruction (thesis 9.1.2.4): ...", "basis": "linear",
//!   "m": 2, "levels": 2, "boundary": "periodic", "margin": 0, "r": 1e-16, "precision": "f64",
//!   "input_shape": [16, 16],
//!   "p_det": [ { "file": "p_det_0.npy", "level": 0, "kind": "phi_phi", "shape": [4, 4],
//!                "offset": [0, 0] }, ... ],
//!   "p_app": [ { "file": "p_app_0.npy", ... }, ... ], "convention": "..." }
//! ```
//! The transform's fields, `r` and `precision` are those of the pyramid deconstructed.

use super::manifest::{LayerEntry, Manifest, SCHEMA_VERSION};
use crate::error::Result;
use crate::io::{self, Dtype};
use crate::wavelet::deconstruct::Deconstruction;
use crate::wavelet::{Extension, Subband};
use serde::Serialize;
use std::path::Path;

/// The manifest's `content`: what the two pyramids hold.
pub const DECONSTRUCTION_CONTENT: &str = "deconstruction (thesis 9.1.2.4): p_det[j] = level-j phi coefficients of the details of level j-1 (p_det[0] = approximation); p_app[j] = p_app[j-1] refined + p_det[j]";

const CONVENTION: &str = "element [i][k] of a level-j layer multiplies phi(2^(j-L)*u1 - k - o1) * phi(2^(j-L)*u0 - i - o0)";

/// `manifest.json` of a deconstruction.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DeconstructionManifest {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// [`DECONSTRUCTION_CONTENT`].
    pub content: &'static str,
    /// The deconstructed pyramid's basis name.
    pub basis: String,
    /// Its order.
    pub m: usize,
    /// Its number of levels `L`.
    pub levels: usize,
    /// Its boundary mode.
    pub boundary: Extension,
    /// Its zero-mode margin.
    pub margin: usize,
    /// Its residual `r`.
    pub r: f64,
    /// The precision of the stored arrays (the pyramid's).
    pub precision: Dtype,
    /// The shape of the decomposed map.
    pub input_shape: Vec<usize>,
    /// `P_det`, level 0 first (`p_det_{j}.npy`).
    pub p_det: Vec<LayerEntry>,
    /// `P_app`, level 0 first (`p_app_{j}.npy`).
    pub p_app: Vec<LayerEntry>,
    /// The element convention of every layer.
    pub convention: &'static str,
}

fn entries(layers: &[Subband<f64>], prefix: &str) -> Vec<LayerEntry> {
    layers
        .iter()
        .map(|l| LayerEntry {
            file: format!("{prefix}_{}.npy", l.level),
            level: l.level,
            kind: l.kind.name().into(),
            shape: l.shape.clone(),
            offset: l.offset.clone(),
        })
        .collect()
}

/// The manifest of `d`, the deconstruction of the pyramid stored with manifest `man`: what
/// [`write_deconstruction`] writes, built without writing.
pub fn deconstruction_manifest(d: &Deconstruction<f64>, man: &Manifest) -> DeconstructionManifest {
    DeconstructionManifest {
        schema_version: SCHEMA_VERSION,
        content: DECONSTRUCTION_CONTENT,
        basis: man.basis.clone(),
        m: man.m,
        levels: man.levels,
        boundary: man.boundary,
        margin: man.margin,
        r: man.r,
        precision: man.precision,
        input_shape: man.input_shape.clone(),
        p_det: entries(&d.p_det, "p_det"),
        p_app: entries(&d.p_app, "p_app"),
        convention: CONVENTION,
    }
}

/// Writes `d`, the deconstruction of the pyramid stored at `source` with manifest `man`, into
/// the folder `out`: every layer in the pyramid's precision, then the manifest
/// ([`deconstruction_manifest`], with a provenance block naming `source`). The folder is
/// replaced as a whole or not at all ([`io::write_dir`]), like a pyramid.
///
/// # Errors
/// Those of [`io::write_dir`], [`io::write_npy`] and [`io::write_json`].
pub fn write_deconstruction(
    out: &Path,
    d: &Deconstruction<f64>,
    man: &Manifest,
    source: &Path,
) -> Result<()> {
    let m = deconstruction_manifest(d, man);
    io::write_dir(out, |tmp| {
        for (layers, list) in [(&d.p_det, &m.p_det), (&d.p_app, &m.p_app)] {
            for (l, entry) in layers.iter().zip(list) {
                io::write_npy(&tmp.join(&entry.file), &l.shape, &l.data, man.precision)?;
            }
        }
        io::write_json(
            &tmp.join("manifest.json"),
            &io::provenance::Provenance::new(&[source]).attach(&m)?,
        )
    })
}
