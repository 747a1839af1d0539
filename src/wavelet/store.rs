//! The on-disk pyramid: `manifest.json` plus one `.npy` per layer (the interchange contract
//! GPU crates and scripts read and write).
//!
//! ```json
//! { "schema_version": 1, "basis": "quadratic", "m": 3, "levels": 2, "boundary": "zero",
//!   "margin": 0, "r": 0.19, "r_inside": 0.02, "ordering": "alternating", "precision": "f64",
//!   "input_shape": [32, 32],
//!   "layers": [ { "file": "approx.npy", "level": 0, "kind": "phi_phi",
//!                 "shape": [10, 10], "offset": [-2, -2] },
//!               { "file": "detail_0_phi_psi.npy", "level": 0, "kind": "phi_psi", ... }, ... ] }
//! ```
//! Alternating ordering: `approx.npy` and `detail_{j}_{phi_psi|psi_phi|psi_psi}.npy` (1D:
//! `approx.npy`, `detail_{j}.npy`), `j = 0` the coarsest level. Element `[i][k]` of a level-`j`
//! layer multiplies `f(2^{j−L}·u1 − k − o1) · g(2^{j−L}·u0 − i − o0)` with `(o0, o1)` the
//! layer's `offset` (see [`crate::wavelet`]). Rows-first ordering: one `packed.npy` and
//! per-axis band tables ([`super::rows_first()`]). `r` is `max|C − reconstruction| / max|C|` over
//! the reconstruction's full support (zero mode: the truncation residual; periodic: the
//! measured rounding error of the round trip); `r_inside` the same over the map's samples.

use super::rows_first::{Band, Packed};
use super::{Extension, Filtering, Kind, Margin, Pyramid, Subband, Transform};
use crate::bspline::BSpline;
use crate::error::{Error, Result};
use crate::io::{self, Dtype};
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

/// Writes an alternating-ordering pyramid: one `.npy` per layer (in `precision`), then the
/// manifest. The folder is replaced as a whole or not at all ([`io::write_dir`]: written beside
/// `dir`, then swapped in), so an interrupted or failed write leaves the old pyramid intact and
/// never a mix of old and new layers.
///
/// # Errors
/// [`Error::Format`] when `dir` is refused by [`io::write_dir`] (a link, a file, a folder
/// holding other files or an input of a tracked run); [`Error::Io`] when a file cannot be
/// written; those of
/// [`io::write_npy`] and [`io::write_json`].
pub fn write_pyramid<T: super::Scalar>(
    dir: &Path,
    p: &Pyramid<T>,
    r: f64,
    precision: Dtype,
) -> Result<()> {
    io::write_dir(dir, |tmp| write_pyramid_files(tmp, p, r, precision))
}

fn write_pyramid_files<T: super::Scalar>(
    dir: &Path,
    p: &Pyramid<T>,
    r: f64,
    precision: Dtype,
) -> Result<()> {
    let mut man = write_layers(dir, p, precision)?;
    man.r = r;
    write_manifest(dir, &man)
}

/// Writes every layer of `p` into `dir`; returns the manifest listing them, its `r` still 0 and
/// its `r_inside` the pyramid's.
fn write_layers<T: super::Scalar>(
    dir: &Path,
    p: &Pyramid<T>,
    precision: Dtype,
) -> Result<Manifest> {
    let mut man = base_manifest(
        &p.transform,
        &p.input_shape,
        0.0,
        p.residual_inside,
        "alternating",
        precision,
    );
    for layer in p.layers() {
        let file = format!("{}.npy", layer.file_stem());
        io::write_npy_map(
            &dir.join(&file),
            &layer.shape,
            &layer.data,
            |v| v.to_f64(),
            precision,
        )?;
        man.layers.push(LayerEntry {
            file,
            level: layer.level,
            kind: layer.kind.name().into(),
            shape: layer.shape.clone(),
            offset: layer.offset.clone(),
        });
    }
    Ok(man)
}

fn write_manifest(dir: &Path, man: &Manifest) -> Result<()> {
    io::write_json(
        &dir.join("manifest.json"),
        &io::provenance::Provenance::new::<&str>(&[]).attach(man)?,
    )
}

/// [`write_pyramid`] of a pyramid given away, whose residual is measured only once its layers
/// are written: `residual` consumes the pyramid and returns `(r, r_inside)`, which the manifest
/// records; they are returned too. The same files as [`write_pyramid`] with those values.
///
/// # Errors
/// As [`write_pyramid`]; those of `residual` (then nothing is left at `dir`).
pub fn write_pyramid_then_residual<T: super::Scalar>(
    dir: &Path,
    p: Pyramid<T>,
    precision: Dtype,
    residual: impl FnOnce(Pyramid<T>) -> Result<(f64, f64)>,
) -> Result<(f64, f64)> {
    let mut out = (0.0, 0.0);
    io::write_dir(dir, |tmp| {
        let mut man = write_layers(tmp, &p, precision)?;
        let (r, r_inside) = residual(p)?;
        man.r = r;
        man.r_inside = Some(r_inside);
        out = (r, r_inside);
        write_manifest(tmp, &man)
    })?;
    Ok(out)
}

/// Writes a rows-first decomposition (`packed.npy` + manifest), replacing the folder as a
/// whole or not at all (as [`write_pyramid`]).
///
/// # Errors
/// As [`write_pyramid`].
pub fn write_packed<T: super::Scalar>(
    dir: &Path,
    p: &Packed<T>,
    r: f64,
    precision: Dtype,
) -> Result<()> {
    io::write_dir(dir, |tmp| write_packed_files(tmp, p, r, precision))
}

fn write_packed_files<T: super::Scalar>(
    dir: &Path,
    p: &Packed<T>,
    r: f64,
    precision: Dtype,
) -> Result<()> {
    let mut man = base_manifest(
        &p.transform,
        &p.input_shape,
        r,
        None,
        "rows-first",
        precision,
    );
    io::write_npy_map(
        &dir.join("packed.npy"),
        &p.shape,
        &p.data,
        |v| v.to_f64(),
        precision,
    )?;
    man.packed = Some(PackedEntry {
        file: "packed.npy".into(),
        shape: p.shape.clone(),
        bands: p.bands.clone(),
    });
    io::write_json(
        &dir.join("manifest.json"),
        &io::provenance::Provenance::new::<&str>(&[]).attach(&man)?,
    )
}

/// What a pyramid directory holds.
#[derive(Clone, Debug)]
pub enum Stored {
    Alternating(Pyramid<f64>),
    RowsFirst(Packed<f64>),
}

/// Reads and validates `manifest.json`: known schema version, consistent basis/m/levels.
///
/// # Errors
/// Those of [`io::read_json`]; [`Error::Format`] for an unknown schema version or an inconsistent
/// basis, order or level count.
pub fn read_manifest(dir: &Path) -> Result<Manifest> {
    let path = dir.join("manifest.json");
    let value: serde_json::Value = io::read_json(&path)?;
    match value.get("schema_version").and_then(|v| v.as_u64()) {
        Some(v) if v == SCHEMA_VERSION as u64 => {}
        Some(v) => {
            return Err(Error::Key {
                path,
                key: "schema_version".into(),
                expected: format!(
                    "{SCHEMA_VERSION} (this build reads version {SCHEMA_VERSION} only; got {v})"
                ),
            })
        }
        None => {
            return Err(Error::Key {
                path,
                key: "schema_version".into(),
                expected: format!("the integer {SCHEMA_VERSION}"),
            })
        }
    }
    let man: Manifest = serde_json::from_value(value)
        .map_err(|e| Error::format(&path, format!("not a brume pyramid manifest: {e}")))?;
    let basis = BSpline::parse(&man.basis).map_err(|_| Error::Key {
        path: path.clone(),
        key: "basis".into(),
        expected: "haar, linear, quadratic or bspline:M".into(),
    })?;
    if basis.order() != man.m {
        return Err(Error::Key {
            path,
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

fn transform_of(man: &Manifest) -> Result<Transform> {
    let basis = BSpline::new(man.m)?;
    Ok(Transform {
        basis,
        levels: man.levels,
        boundary: man.boundary,
        margin: Margin(man.margin),
        filtering: Filtering::Recursive,
    })
}

fn safe_file(dir: &Path, name: &str, manifest: &Path) -> Result<std::path::PathBuf> {
    let ok = !name.is_empty()
        && !name.contains('/')
        && !name.contains('\\')
        && name != "."
        && name != ".."
        && name.ends_with(".npy");
    if !ok {
        return Err(Error::Key {
            path: manifest.to_path_buf(),
            key: "file".into(),
            expected: format!("a plain .npy file name inside the directory, got `{name}`"),
        });
    }
    Ok(dir.join(name))
}

/// Reads the array a manifest entry names (a plain file inside `dir`), checking its shape
/// against the entry's and that every value is finite.
fn read_entry(dir: &Path, file: &str, shape: &[usize], mpath: &Path) -> Result<Vec<f64>> {
    let path = safe_file(dir, file, mpath)?;
    let a = io::read_npy(&path)?;
    if a.shape != shape {
        return Err(Error::Shape {
            what: format!("{} (manifest says {:?})", path.display(), shape),
            got: a.shape,
            expected: format!("{shape:?}"),
        });
    }
    io::check_finite(&path.display().to_string(), &a.shape, &a.data)?;
    Ok(a.data)
}

/// A pyramid's validation against the transform its manifest declares, as a manifest error.
fn declared<E: std::fmt::Display>(r: std::result::Result<(), E>, mpath: &Path) -> Result<()> {
    r.map_err(|e| {
        Error::format(
            mpath,
            format!("manifest does not match the transform it declares: {e}"),
        )
    })
}

/// Reads a pyramid directory, checking every array against the manifest and the manifest
/// against the transform it declares (layer set, shapes, offsets).
///
/// # Errors
/// Those of [`read_manifest`] and [`io::read_npy`]; [`Error::Format`] / [`Error::Shape`] when an
/// array disagrees with the manifest or the manifest with its transform.
pub fn read_pyramid(dir: &Path) -> Result<(Stored, Manifest)> {
    let man = read_manifest(dir)?;
    let mpath = dir.join("manifest.json");
    let t = transform_of(&man)?;
    for (axis, &n) in man.input_shape.iter().enumerate() {
        t.check_size(axis, n)
            .map_err(|e| Error::format(&mpath, format!("input_shape: {e}")))?;
    }
    match man.ordering.as_str() {
        "alternating" => {
            let dims = man.input_shape.len();
            let mut layers = Vec::new();
            for entry in &man.layers {
                let kind = Kind::parse(&entry.kind).ok_or_else(|| Error::Key {
                    path: mpath.clone(),
                    key: format!("layers[{}].kind", entry.file),
                    expected: "phi, psi, phi_phi, phi_psi, psi_phi or psi_psi".into(),
                })?;
                let data = read_entry(dir, &entry.file, &entry.shape, &mpath)?;
                if entry.offset.len() != entry.shape.len() || entry.shape.len() != dims {
                    return Err(Error::Key {
                        path: mpath.clone(),
                        key: format!("layers[{}].offset", entry.file),
                        expected: format!("{dims} offsets and {dims} dimensions"),
                    });
                }
                layers.push(Subband {
                    level: entry.level,
                    kind,
                    shape: entry.shape.clone(),
                    offset: entry.offset.clone(),
                    data,
                });
            }
            let approx_kind = if dims == 1 { Kind::Phi } else { Kind::PhiPhi };
            let pos = layers
                .iter()
                .position(|l| l.kind == approx_kind)
                .ok_or_else(|| Error::Key {
                    path: mpath.clone(),
                    key: "layers".into(),
                    expected: format!("an approximation layer of kind {}", approx_kind.name()),
                })?;
            let approx = layers.remove(pos);
            let p = Pyramid {
                transform: t,
                input_shape: man.input_shape.clone(),
                approx,
                details: layers,
                residual: (man.boundary == Extension::Zero).then_some(man.r),
                residual_inside: man.r_inside,
            };
            declared(p.validate(), &mpath)?;
            Ok((Stored::Alternating(p), man))
        }
        "rows-first" => {
            let entry = man.packed.clone().ok_or_else(|| Error::Key {
                path: mpath.clone(),
                key: "packed".into(),
                expected: "the packed array's entry (rows-first ordering)".into(),
            })?;
            let data = read_entry(dir, &entry.file, &entry.shape, &mpath)?;
            let p = Packed {
                transform: t,
                input_shape: man.input_shape.clone(),
                shape: entry.shape,
                bands: entry.bands,
                data,
            };
            declared(p.validate(), &mpath)?;
            Ok((Stored::RowsFirst(p), man))
        }
        other => Err(Error::Key {
            path: mpath,
            key: "ordering".into(),
            expected: format!("alternating or rows-first, got `{other}`"),
        }),
    }
}
