//! Smoke (thesis ch. 12): a medium of Gaussian RBFs and voxelised meshes, lit by point lights
//! through an occlusion propagation volume, rendered by single scattering.
//!
//! The pipeline, stage by stage, each in its own module and each in an *as stated* and an
//! *exact* form:
//!
//! | stage | thesis | as stated | exact / reference |
//! | --- | --- | --- | --- |
//! | [`model`] | 12.2, eq. 12.1–12.7 | — | closed-form point, line and box integrals of Gaussians |
//! | [`scene`] | — | the TOML contract | — |
//! | [`inject`] | 12.3.2, Alg. 10 | [`inject::inject_alg10_as_stated`] | fixed sweep [`inject::inject`], dense [`inject::inject_dense`] |
//! | [`propagate`] | 12.3.4, eq. 12.8–12.9, Alg. 11–12 | literal / flag-aware, ping-pong or sweep | corrected variant |
//! | [`optical_depth`] | eq. 12.4 | — | DDA through the EV, closed-form erf for RBFs |
//!
//! Conventions (a contract): volumes are [`Grid3`]s over the scene's box, C-order
//! `[ix, iy, iz]`, half-open cells `[min + i·h, min + (i+1)·h)` with centres at
//! `min + (i + ½)·h`; the medium is truncated to the box (0 outside); optical depths are ∫ρ ds
//! in world units; scattering is isotropic with albedo 1 (eq. 12.5).

pub mod inject;
pub mod model;
pub mod optical_depth;
pub mod propagate;
pub mod scene;

pub use inject::{inject, Injection};
pub use model::{Light, Rbf};
pub use propagate::{propagate, propagate_all, propagate_pingpong, Method};
pub use scene::{InjectMode, Sampler, Scene};

use crate::error::{Error, Result};
use crate::grid::Grid3;
use std::path::Path;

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

/// The scene's extinction volume of the medium: the `volume.extinction` file if given (in
/// `layout`), else the RBFs injected with the scene's `[injection]` mode and tolerance.
/// Returns the EV and the injection's cut-off bound (0 for a file).
pub fn medium_volume(scene: &Scene, layout: Layout) -> Result<(Grid3<f64>, f64)> {
    let dims = scene.volume.extinction_resolution;
    match &scene.volume.extinction {
        Some(p) => Ok((read_volume(p, scene, dims, layout)?, 0.0)),
        None => {
            let inj = inject(
                &scene.rbfs,
                dims,
                scene.volume.min,
                scene.volume.max,
                scene.inject_mode,
                scene.inject_tolerance,
            );
            Ok((inj.ev, inj.cutoff_bound))
        }
    }
}
