//! Shards from Python: the `shard=(i, n)` argument of `fog_render`, `fog_optical_depth`,
//! `render` and `optical_depths` computes shard `i` of `n` (the partition of
//! [`crate::shard::Shard::range`]: rows of a camera image, ranges of rays or points) and returns
//! it as a part, a dict holding the shard's values and its sidecar under `"shard"` (the keys of
//! a part's JSON sidecar, `output` empty); `merge(parts)` checks the parts are every shard of one
//! call ([`crate::shard::check_set`], naming a part by its position `parts[k]`) and returns what
//! the unsharded call returns, bit for bit. Parts are plain dicts of numpy arrays, strings and
//! numbers, so they pickle (a Dask or Ray worker returns them to the client).

use super::convert::{f64_array, image_to_py, json_to_py, out_f64};
use super::errors::{brume_err, to_py};
use crate::image::Image;
use crate::shard::{self, Fingerprint, PartMeta, Shard};
use numpy::PyArrayMethods;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};

/// The key of a part's optical depths.
const DEPTHS: &str = "optical_depth";

/// The shard `(i, n)` as a [`Shard`].
pub fn shard_arg(s: (usize, usize)) -> PyResult<Shard> {
    Shard::new(s.0, s.1).map_err(to_py)
}

/// The fingerprint keys of a scene argument: the hash of its TOML's bytes (a scene object's
/// `path`, or the path given).
pub fn scene_keys(scene: &Bound<'_, PyAny>) -> PyResult<Fingerprint> {
    let path: PathBuf = match scene.getattr("path") {
        Ok(p) => p.extract()?,
        Err(_) => scene.extract()?,
    };
    Fingerprint::new()
        .with_file("input.scene", &path)
        .map_err(to_py)
}

/// `keys` with the hash of an array argument's float64 bytes.
pub fn array_key(keys: Fingerprint, name: &str, data: &[f64]) -> Fingerprint {
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    keys.with(
        format!("input.{name}"),
        format!("fnv1a128:{}", shard::fnv1a_128(&bytes)),
    )
}

fn meta(
    command: &str,
    s: Shard,
    unit: &str,
    total: usize,
    item: &[usize],
    keys: Fingerprint,
) -> PartMeta {
    PartMeta::new(command, s, unit, total, Path::new(""), item, keys)
}

/// An image part: the image dict of the shard's rows (or pixels) and `"shard"`.
pub fn image_part<'py>(
    py: Python<'py>,
    command: &str,
    s: Shard,
    total: usize,
    by_rows: bool,
    img: Image,
    keys: Fingerprint,
) -> PyResult<Bound<'py, PyDict>> {
    let keys = shard::image_keys(keys, &img, by_rows);
    let unit = if by_rows { "rows" } else { "rays" };
    let m = meta(
        command,
        s,
        unit,
        total,
        &shard::image_item_shape(&img, by_rows),
        keys,
    );
    let d = image_to_py(py, img)?;
    d.set_item("shard", json_to_py(py, &m)?)?;
    Ok(d)
}

/// An optical-depth part: `{"optical_depth": array, "shard": sidecar}`.
pub fn depth_part<'py>(
    py: Python<'py>,
    command: &str,
    s: Shard,
    unit: &str,
    total: usize,
    tau: Vec<f64>,
    keys: Fingerprint,
) -> PyResult<Bound<'py, PyDict>> {
    let m = meta(command, s, unit, total, &[], keys);
    let d = PyDict::new(py);
    d.set_item(DEPTHS, out_f64(py, &[tau.len()], tau)?)?;
    d.set_item("shard", json_to_py(py, &m)?)?;
    Ok(d)
}

/// A part's values in item order, C order: the optical depths, or the image's pixels as
/// [`Image::to_hwc`] (radiance, then the channels named by the sidecar).
fn part_data(name: &str, part: &Bound<'_, PyDict>, m: &PartMeta) -> PyResult<Vec<f64>> {
    let get = |k: &str| -> PyResult<Vec<f64>> {
        let v = part
            .get_item(k)?
            .ok_or_else(|| brume_err(format!("{name}: no key `{k}`")))?;
        let a = f64_array(&v, &format!("{name}[{k:?}]"))?;
        let ro = a.readonly();
        Ok(ro
            .as_slice()
            .map_err(|e| brume_err(format!("{name}[{k:?}]: {e}")))?
            .to_vec())
    };
    if !m.command.ends_with("render") {
        return get(DEPTHS);
    }
    let channels = m
        .keys
        .get("image.channels")
        .ok_or_else(|| brume_err(format!("{name}: the sidecar has no image.channels key")))?;
    let rgb = get("radiance")?;
    let extra: Vec<Vec<f64>> = channels
        .split(',')
        .skip(3)
        .map(get)
        .collect::<PyResult<_>>()?;
    let n = rgb.len() / 3;
    if extra.iter().any(|c| c.len() != n) || rgb.len() != 3 * n {
        return Err(brume_err(format!(
            "{name}: the radiance and the channels {channels} do not have one value per pixel"
        )));
    }
    let mut v = Vec::with_capacity(n * (3 + extra.len()));
    for p in 0..n {
        v.extend_from_slice(&rgb[3 * p..3 * p + 3]);
        v.extend(extra.iter().map(|c| c[p]));
    }
    Ok(v)
}

/// Reassembles the parts returned by the `shard=(i, n)` calls of one call (all of its shards,
/// in any order) into what the call without `shard` returns: the image dict of a render, the
/// float64 array of optical depths.
///
/// Raises BrumeError naming the part (`parts[k]`) and the key for a part of another call (a
/// different scene, option, shard count), a shard given twice, or the missing shards.
#[pyfunction]
pub fn merge<'py>(py: Python<'py>, parts: Vec<Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyAny>> {
    let json = py.import("json")?;
    let mut names = Vec::with_capacity(parts.len());
    let mut read = Vec::with_capacity(parts.len());
    for (k, p) in parts.iter().enumerate() {
        let name = format!("parts[{k}]");
        let side = p
            .get_item("shard")?
            .ok_or_else(|| brume_err(format!("{name}: not a shard's part (no key `shard`)")))?;
        let text: String = json.call_method1("dumps", (side,))?.extract()?;
        let m: PartMeta = serde_json::from_str(&text)
            .map_err(|e| brume_err(format!("{name}[\"shard\"]: not a part's sidecar: {e}")))?;
        let data = part_data(&name, p, &m)?;
        names.push(PathBuf::from(name));
        read.push((m, data));
    }
    let merged = py
        .detach(|| shard::merge::merge_read(&names, read))
        .map_err(to_py)?;
    if merged.meta.command.ends_with("render") {
        let img = shard::merged_image(&merged).map_err(to_py)?;
        Ok(image_to_py(py, img)?.into_any())
    } else {
        out_f64(py, &[merged.meta.total], merged.data)
    }
}
