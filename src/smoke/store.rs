//! The on-disk smoke volumes (the interchange contract GPU harnesses and scripts read and
//! write): a volume named `NAME` is `NAME.npy` (one value per cell, in a [`Layout`] and a
//! storage precision) with its manifest `NAME.json` beside it; the shader-side packing of the
//! thesis is an RGBA f16 texture `NAME.npy` (`[iz, iy, ix, 4]`) with its `NAME.json`.
//!
//! ```json
//! { "schema_version": 1, "file": "extinction.npy",
//!   "box": { "min": [-1, -1, -1], "max": [1, 1, 1] }, "resolution": [32, 32, 32],
//!   "layout": "xyz", "shape": [32, 32, 32], "dtype": "f32",
//!   "cells": "cell (i, j, k) spans [min + i·h, min + (i+1)·h) on each axis, centre at min + (i + ½)·h",
//!   "cell_geometry": { "min": [-1, -1, -1], "cell_size": [0.0625, 0.0625, 0.0625],
//!                      "resolution_xyz": [32, 32, 32], "centre_offset": 0.5,
//!                      "axes": ["x", "y", "z"] },
//!   "channel": "extinction ρ per world unit ...", "extra": { ... }, "provenance": { ... } }
//! ```
//! `resolution` is `[nx, ny, nz]` whatever the layout; `shape` the file's (`xyz`:
//! `[nx, ny, nz]`, C-order `[ix, iy, iz]`; `zyx`: `[nz, ny, nx]`, a GPU 3D-texture readback);
//! `extra` what the writer records of how the volume was made. An RGBA texture's manifest has
//! `"layout": "gpu-rgba: ..."`, `"axes": ["z", "y", "x", "channel"]`, `"dtype": "f16"` and
//! `channels`, the meaning of each of the four (`"unused"` where none), instead of `channel`
//! and `extra`. Keys are written sorted. Every file is written through [`crate::io`] (atomically, checked outputs); a
//! volume read back ([`read_volume`]) is checked for its shape and finite, non-negative values.
//!
//! Every export of a smoke scene's data (volumes, textures and the ones to come) lives here.

use super::scene::Scene;
use crate::error::{Error, Result};
use crate::grid::Grid3;
use crate::io::{write_json, write_npy, Dtype};
use std::path::Path;

/// Version of the manifest written beside every volume and texture.
pub const SCHEMA_VERSION: u32 = 1;

/// Axis order of `.npy` volumes on disk.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// C-order `[ix, iy, iz]` (brume's own order).
    #[default]
    Xyz,
    /// `[iz, iy, ix]`, the order of a GPU 3D-texture readback.
    Zyx,
}

impl Layout {
    /// Parses a TOML/CLI name: `xyz` or `zyx`.
    ///
    /// # Errors
    /// A parameter error naming the accepted values for any other string.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "xyz" => Ok(Layout::Xyz),
            "zyx" => Ok(Layout::Zyx),
            _ => Err(Error::param("layout", "xyz or zyx", s)),
        }
    }

    /// The file shape of a volume of `dims = [nx, ny, nz]`.
    pub fn shape(self, dims: [usize; 3]) -> [usize; 3] {
        match self {
            Layout::Xyz => dims,
            Layout::Zyx => [dims[2], dims[1], dims[0]],
        }
    }

    /// Reorders C-order `[ix, iy, iz]` data into this layout.
    pub fn to_file(self, dims: [usize; 3], data: &[f64]) -> Vec<f64> {
        match self {
            Layout::Xyz => data.to_vec(),
            Layout::Zyx => transpose_xyz(dims, data),
        }
    }

    /// Reorders data in this layout into C-order `[ix, iy, iz]`.
    pub fn from_file(self, dims: [usize; 3], data: &[f64]) -> Vec<f64> {
        match self {
            Layout::Xyz => data.to_vec(),
            Layout::Zyx => transpose_xyz([dims[2], dims[1], dims[0]], data),
        }
    }
}

impl std::str::FromStr for Layout {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Layout::parse(s)
    }
}

/// `[a, b, c]` C-order → `[c, b, a]` C-order.
fn transpose_xyz(dims: [usize; 3], data: &[f64]) -> Vec<f64> {
    let [na, nb, nc] = dims;
    let mut out = vec![0.0; data.len()];
    for a in 0..na {
        for b in 0..nb {
            for c in 0..nc {
                out[(c * nb + b) * na + a] = data[(a * nb + b) * nc + c];
            }
        }
    }
    out
}

/// Reads an extinction volume `.npy` for `scene` (shape `extinction_resolution` in `layout`),
/// refusing a wrong shape, non-finite or negative values (naming the index).
///
/// # Errors
/// [`crate::io::read_npy`]'s errors; a shape error if the array is not the scene's
/// resolution in `layout`; a format error naming the index of a non-finite or negative value.
pub fn read_volume(
    path: &Path,
    scene: &Scene,
    dims: [usize; 3],
    layout: Layout,
) -> Result<Grid3<f64>> {
    let a = crate::io::read_npy(path)?;
    let want = layout.shape(dims);
    if a.shape != want {
        return Err(Error::Shape {
            what: path.display().to_string(),
            got: a.shape.clone(),
            expected: format!("{want:?} (layout {layout:?} of the scene's resolution {dims:?})"),
        });
    }
    crate::io::check_finite(&path.display().to_string(), &a.shape, &a.data)?;
    if let Some(i) = a.data.iter().position(|&v| v < 0.0) {
        return Err(Error::format(
            path,
            format!(
                "negative extinction {} at index {:?}; expected values ≥ 0",
                a.data[i],
                crate::io::unravel(i, &a.shape)
            ),
        ));
    }
    let mut g = scene.volume.grid(dims, 0.0);
    g.data = layout.from_file(dims, &a.data);
    Ok(g)
}

/// The scene's box as `{"min": [x, y, z], "max": [x, y, z]}`.
fn box_json(s: &Scene) -> serde_json::Value {
    serde_json::json!({"min": s.volume.min.to_array(), "max": s.volume.max.to_array()})
}

/// The grid of a volume as fields: cell (i, j, k) spans `[min + i·h, min + (i+1)·h)` per
/// axis, its centre at `min + (i + centre_offset)·h`; `axes` names the file's axes in order.
fn cell_geometry(scene: &Scene, dims: [usize; 3], layout: Layout) -> serde_json::Value {
    let (mn, mx) = (scene.volume.min, scene.volume.max);
    let h = [
        (mx.x - mn.x) / dims[0] as f64,
        (mx.y - mn.y) / dims[1] as f64,
        (mx.z - mn.z) / dims[2] as f64,
    ];
    serde_json::json!({
        "min": mn.to_array(),
        "cell_size": h,
        "resolution_xyz": dims,
        "centre_offset": 0.5,
        "axes": match layout {
            Layout::Xyz => ["x", "y", "z"],
            Layout::Zyx => ["z", "y", "x"],
        },
    })
}

/// Writes the volume `name` of `scene` (`dims = [nx, ny, nz]` cells, C-order `[ix, iy, iz]`
/// `data`) as `dir/name.npy` in `layout` and `dtype`, and its manifest `dir/name.json` (see the
/// module docs) recording `meaning` as its `channel` and `extra` as its `extra`.
///
/// # Errors
/// Those of [`write_npy`] and [`write_json`].
#[allow(clippy::too_many_arguments)]
pub fn write_volume(
    dir: &Path,
    name: &str,
    scene: &Scene,
    dims: [usize; 3],
    data: &[f64],
    layout: Layout,
    dtype: Dtype,
    meaning: &str,
    extra: serde_json::Value,
) -> Result<()> {
    let file = dir.join(format!("{name}.npy"));
    // C order is the xyz layout: written as it is, without a copy
    let reordered;
    let on_disk = if layout == Layout::Xyz {
        data
    } else {
        reordered = layout.to_file(dims, data);
        &reordered
    };
    write_npy(&file, &layout.shape(dims), on_disk, dtype)?;
    let manifest = serde_json::json!({
        "schema_version": SCHEMA_VERSION,
        "file": format!("{name}.npy"),
        "box": box_json(scene),
        "resolution": dims,
        "layout": layout,
        "shape": layout.shape(dims),
        "dtype": dtype,
        "cells": "cell (i, j, k) spans [min + i·h, min + (i+1)·h) on each axis, centre at min + (i + ½)·h",
        "cell_geometry": cell_geometry(scene, dims, layout),
        "channel": meaning,
        "extra": extra,
        "provenance": crate::io::provenance::Provenance::new(&[&scene.path]),
    });
    write_json(&dir.join(format!("{name}.json")), &manifest)?;
    Ok(())
}

/// Writes the RGBA f16 texture `name` (`dir/name.npy`, `[iz, iy, ix, 4]`) from up to four
/// C-order `[ix, iy, iz]` channels of `dims` cells (a missing one is 0), with its manifest
/// `dir/name.json` naming each channel's `meaning`.
///
/// # Errors
/// Those of [`write_npy`] and [`write_json`].
pub fn write_rgba(
    dir: &Path,
    name: &str,
    scene: &Scene,
    dims: [usize; 3],
    channels: [Option<&[f64]>; 4],
    meaning: [&str; 4],
) -> Result<()> {
    let [nx, ny, nz] = dims;
    let mut out = vec![0.0; nx * ny * nz * 4];
    for (c, ch) in channels.iter().enumerate() {
        if let Some(d) = ch {
            for i in 0..nx {
                for j in 0..ny {
                    for k in 0..nz {
                        out[((k * ny + j) * nx + i) * 4 + c] = d[(i * ny + j) * nz + k];
                    }
                }
            }
        }
    }
    let file = dir.join(format!("{name}.npy"));
    write_npy(&file, &[nz, ny, nx, 4], &out, Dtype::F16)?;
    write_json(
        &dir.join(format!("{name}.json")),
        &serde_json::json!({
            "schema_version": SCHEMA_VERSION,
            "file": format!("{name}.npy"),
            "box": box_json(scene),
            "resolution": dims,
            "layout": "gpu-rgba: [iz, iy, ix, channel], 16-bit float texels",
            "shape": [nz, ny, nx, 4],
            "axes": ["z", "y", "x", "channel"],
            "dtype": "f16",
            "channels": meaning,
            "cell_geometry": cell_geometry(scene, dims, Layout::Zyx),
            "provenance": crate::io::provenance::Provenance::new(&[&scene.path]),
        }),
    )?;
    Ok(())
}
