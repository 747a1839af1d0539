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

//!
//! The manifest is built in memory ([`pyramid_manifest`], [`packed_manifest`]; its text
//! [`Manifest::to_json`]) and a stored pyramid is validated from its parts in memory
//! ([`pyramid_from_parts`]), so a front end holding a pyramid in memory needs no folder; the
//! writers and [`read_pyramid`] use the same builders and validator. A deconstruction (9.1.2.4)
//! is stored the same way ([`write_deconstruction`]).

mod deconstruction;
mod manifest;

pub use deconstruction::{
    deconstruction_manifest, write_deconstruction, DeconstructionManifest, DECONSTRUCTION_CONTENT,
};
pub use manifest::{
    packed_manifest, pyramid_manifest, LayerEntry, Manifest, PackedEntry, SCHEMA_VERSION,
};

use super::rows_first::Packed;
use super::{Extension, Filtering, Kind, Margin, Pyramid, Subband, Transform};
use crate::bspline::BSpline;
use crate::error::{Error, Result};
use crate::io::{self, Dtype};
use std::path::Path;

/// Writes an alternating-ordering pyramid: one `.npy` per layer (in `precision`), then the
/// manifest ([`pyramid_manifest`]). The folder is replaced as a whole or not at all
/// ([`io::write_dir`]: written beside `dir`, then swapped in), so an interrupted or failed write
/// leaves the old pyramid intact and never a mix of old and new layers.
///
/// # Errors
/// [`Error::Format`] when `dir` is refused by [`io::write_dir`] (a link, a file, a folder
/// holding other files or an input of a tracked run); [`Error::Io`] when a file cannot be
/// written; those of [`io::write_npy`] and [`Manifest::to_json`].
pub fn write_pyramid<T: super::Scalar>(
    dir: &Path,
    p: &Pyramid<T>,
    r: f64,
    precision: Dtype,
) -> Result<()> {
    io::write_dir(dir, |tmp| {
        let man = write_layers(tmp, p, r, precision)?;
        write_manifest(tmp, &man)
    })
}

/// Writes every layer of `p` into `dir`; returns their manifest ([`pyramid_manifest`] with `r`).
fn write_layers<T: super::Scalar>(
    dir: &Path,
    p: &Pyramid<T>,
    r: f64,
    precision: Dtype,
) -> Result<Manifest> {
    let man = pyramid_manifest(p, r, precision);
    for (layer, entry) in p.layers().zip(&man.layers) {
        write_array(dir, &entry.file, &layer.shape, &layer.data, precision)?;
    }
    Ok(man)
}

/// Writes one array of a pyramid, `dir/file`, in `precision` (without an f64 copy).
fn write_array<T: super::Scalar>(
    dir: &Path,
    file: &str,
    shape: &[usize],
    data: &[T],
    precision: Dtype,
) -> Result<()> {
    io::write_npy_map(&dir.join(file), shape, data, |v| v.to_f64(), precision)
}

/// Writes `manifest.json` ([`Manifest::to_json`]'s bytes) into `dir`.
fn write_manifest(dir: &Path, man: &Manifest) -> Result<()> {
    io::write_bytes(&dir.join("manifest.json"), man.to_json()?.as_bytes())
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
        let mut man = write_layers(tmp, &p, 0.0, precision)?;
        let (r, r_inside) = residual(p)?;
        man.r = r;
        man.r_inside = Some(r_inside);
        out = (r, r_inside);
        write_manifest(tmp, &man)
    })?;
    Ok(out)
}

/// Writes a rows-first decomposition (`packed.npy` + manifest, [`packed_manifest`]), replacing
/// the folder as a whole or not at all (as [`write_pyramid`]).
///
/// # Errors
/// As [`write_pyramid`].
pub fn write_packed<T: super::Scalar>(
    dir: &Path,
    p: &Packed<T>,
    r: f64,
    precision: Dtype,
) -> Result<()> {
    io::write_dir(dir, |tmp| {
        let man = packed_manifest(p, r, precision);
        write_array(tmp, "packed.npy", &p.shape, &p.data, precision)?;
        write_manifest(tmp, &man)
    })
}

/// What a pyramid directory holds.
#[derive(Clone, Debug)]
pub enum Stored {
    Alternating(Pyramid<f64>),
    RowsFirst(Packed<f64>),
}

/// Reads and validates `manifest.json` ([`Manifest::from_value`]).
///
/// # Errors
/// Those of [`io::read_json`] and [`Manifest::from_value`].
pub fn read_manifest(dir: &Path) -> Result<Manifest> {
    let path = dir.join("manifest.json");
    let value: serde_json::Value = io::read_json(&path)?;
    Manifest::from_value(value, &path)
}

/// Reads a pyramid directory: [`pyramid_from_parts`] of its `manifest.json` and the `.npy`
/// files it names.
///
/// # Errors
/// Those of [`io::read_json`], [`io::read_npy`] and [`pyramid_from_parts`].
pub fn read_pyramid(dir: &Path) -> Result<(Stored, Manifest)> {
    let value: serde_json::Value = io::read_json(&dir.join("manifest.json"))?;
    pyramid_from_parts(value, dir, |file| io::read_npy(&dir.join(file)))
}

/// Validates a stored pyramid given as its parts, without reading anything: the manifest's JSON
/// value ([`Manifest::from_value`]) and `array`, which returns the array of a file the manifest
/// names (a plain `.npy` file name, checked before `array` is asked). Every array is checked
/// against its entry (shape, finite values) and the manifest against the transform it declares
/// (sizes, layer set, shapes, offsets). Errors name the parts as files of a folder `origin`
/// (`origin/manifest.json`, `origin/FILE`).
///
/// # Errors
/// Those of [`Manifest::from_value`] and `array`; [`Error::Format`], [`Error::Key`],
/// [`Error::Shape`] or [`Error::NonFinite`] when an array disagrees with the manifest or the
/// manifest with its transform.
pub fn pyramid_from_parts(
    manifest: serde_json::Value,
    origin: &Path,
    mut array: impl FnMut(&str) -> Result<io::Array>,
) -> Result<(Stored, Manifest)> {
    let mpath = origin.join("manifest.json");
    let man = Manifest::from_value(manifest, &mpath)?;
    let t = transform_of(&man)?;
    for (axis, &n) in man.input_shape.iter().enumerate() {
        t.check_size(axis, n)
            .map_err(|e| Error::format(&mpath, format!("input_shape: {e}")))?;
    }
    let mut entry_data = |file: &str, shape: &[usize]| -> Result<Vec<f64>> {
        let path = safe_file(origin, file, &mpath)?;
        checked_entry(&path, array(file)?, shape)
    };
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
                let data = entry_data(&entry.file, &entry.shape)?;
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
            let data = entry_data(&entry.file, &entry.shape)?;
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

/// The values of an array a manifest entry names (`path`, as errors name it), checked against
/// the entry's shape and for finite values.
fn checked_entry(path: &Path, a: io::Array, shape: &[usize]) -> Result<Vec<f64>> {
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
