//! `manifest.json` of a stored pyramid: its types, built in memory from a pyramid
//! ([`pyramid_manifest`], [`packed_manifest`]), its text ([`Manifest::to_json`], the bytes the
//! store writes) and its validation ([`Manifest::from_value`]: schema version, basis and order).

use crate::bspline::BSpline;
use crate::error::{Error, Result};
use crate::io::{self, Dtype};
use crate::wavelet::rows_first::{Band, Packed};
use crate::wavelet::{Extension, Pyramid, Scalar, Transform};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The only schema version this build reads and writes.
pub const SCHEMA_VERSION: u32 = 1;

/// One layer's entry in the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerEntry {
    pub file: String,
    pub level: usize,
    pub kind: String,
    pub shape: Vec<usize>,
    pub offset: Vec<i64>,
}

/// `manifest.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub schema_version: u32,
    pub basis: String,
    pub m: usize,
    pub levels: usize,
    pub boundary: Extension,
    pub margin: usize,
    pub r: f64,
    #[serde(default)]
    pub r_inside: Option<f64>,
    /// `alternating` or `rows-first`.
    pub ordering: String,
    pub precision: Dtype,
    pub input_shape: Vec<usize>,
    /// Alternating ordering: every layer.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub layers: Vec<LayerEntry>,
    /// Rows-first ordering: the packed array's file and per-axis bands.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub packed: Option<PackedEntry>,
    /// Human-readable statement of the element convention.
    #[serde(default)]
    pub convention: String,
}

/// The packed array of the rows-first ordering.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PackedEntry {
    pub file: String,
    pub shape: Vec<usize>,
    /// `bands[axis]`: the axis packed `[c_0 | d_0 | … | d_{L−1}]`, coarsest first.
    pub bands: Vec<Vec<Band>>,
}

const CONVENTION: &str = "element [i][k] of a level-j layer of a map decomposed over L levels \
multiplies f(2^(j-L)*u1 - k - o1) * g(2^(j-L)*u0 - i - o0); f = the layer's axis-1 function \
(first in the kind's name), g = its axis-0 function, (o0, o1) = offset; u1, u0 = finest-level \
coordinates along axis 1 and axis 0; the map's own spline is sum C[i][k] N_m(u1-k) N_m(u0-i); \
periodic mode: functions periodised with period n*2^(j-L)";

fn base_manifest(
    t: &Transform,
    input_shape: &[usize],
    r: f64,
    r_inside: Option<f64>,
    ordering: &str,
    precision: Dtype,
) -> Manifest {
    Manifest {
        schema_version: SCHEMA_VERSION,
        basis: t.basis.name(),
        m: t.basis.order(),
        levels: t.levels,
        boundary: t.boundary,
        margin: t.margin.0,
        r,
        r_inside,
        ordering: ordering.into(),
        precision,
        input_shape: input_shape.to_vec(),
        layers: Vec::new(),
        packed: None,
        convention: CONVENTION.into(),
    }
}

/// The manifest of an alternating-ordering pyramid stored with residual `r` and its arrays in
/// `precision`: every layer listed under its file (`{stem}.npy`, [`crate::wavelet::Subband::file_stem`]),
/// `r_inside` the pyramid's. What [`super::write_pyramid`] writes, built without writing.
pub fn pyramid_manifest<T: Scalar>(p: &Pyramid<T>, r: f64, precision: Dtype) -> Manifest {
    let mut man = base_manifest(
        &p.transform,
        &p.input_shape,
        r,
        p.residual_inside,
        "alternating",
        precision,
    );
    man.layers = p
        .layers()
        .map(|layer| LayerEntry {
            file: format!("{}.npy", layer.file_stem()),
            level: layer.level,
            kind: layer.kind.name().into(),
            shape: layer.shape.clone(),
            offset: layer.offset.clone(),
        })
        .collect();
    man
}

/// The manifest of a rows-first decomposition stored with residual `r` (`packed.npy` in
/// `precision`): what [`super::write_packed`] writes, built without writing.
pub fn packed_manifest<T: Scalar>(p: &Packed<T>, r: f64, precision: Dtype) -> Manifest {
    let mut man = base_manifest(
        &p.transform,
        &p.input_shape,
        r,
        None,
        "rows-first",
        precision,
    );
    man.packed = Some(PackedEntry {
        file: "packed.npy".into(),
        shape: p.shape.clone(),
        bands: p.bands.clone(),
    });
    man
}

impl Manifest {
    /// The text of `manifest.json`: this manifest with the process' provenance block
    /// ([`io::provenance`], no input files), pretty-printed; the store writes exactly these
    /// bytes.
    ///
    /// # Errors
    /// [`Error::Unsupported`] when the manifest cannot be serialised.
    pub fn to_json(&self) -> Result<String> {
        let value = io::provenance::Provenance::new::<&str>(&[]).attach(self)?;
        serde_json::to_string_pretty(&value)
            .map_err(|e| Error::Unsupported(format!("cannot serialise JSON: {e}")))
    }

    /// Validates a manifest's JSON value (as read from `path`, which errors name): the known
    /// schema version, a known basis and its order `m`.
    ///
    /// # Errors
    /// [`Error::Key`] for an unknown or missing schema version, an unknown basis or an order
    /// that is not the basis'; [`Error::Format`] when the value is not a pyramid manifest.
    pub fn from_value(value: serde_json::Value, path: &Path) -> Result<Manifest> {
        match value.get("schema_version").and_then(|v| v.as_u64()) {
            Some(v) if v == SCHEMA_VERSION as u64 => {}
            Some(v) => {
                return Err(Error::Key {
                    path: path.to_path_buf(),
                    key: "schema_version".into(),
                    expected: format!(
                        "{SCHEMA_VERSION} (this build reads version {SCHEMA_VERSION} only; got {v})"
                    ),
                })
            }
            None => {
                return Err(Error::Key {
                    path: path.to_path_buf(),
                    key: "schema_version".into(),
                    expected: format!("the integer {SCHEMA_VERSION}"),
                })
            }
        }
        let man: Manifest = serde_json::from_value(value)
            .map_err(|e| Error::format(path, format!("not a brume pyramid manifest: {e}")))?;
        let basis = BSpline::parse(&man.basis).map_err(|_| Error::Key {
            path: path.to_path_buf(),
            key: "basis".into(),
            expected: "haar, linear, quadratic or bspline:M".into(),
        })?;
        if basis.order() != man.m {
            return Err(Error::Key {
                path: path.to_path_buf(),
                key: "m".into(),
                expected: format!(
                    "{} (the order of basis `{}`), got {}",
                    basis.order(),
                    man.basis,
                    man.m
                ),
            });
        }
        Ok(man)
    }
}
