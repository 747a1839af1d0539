//! Smoke (thesis ch. 12): a medium of Gaussian RBFs and voxelised meshes, lit by point lights
//! through an occlusion propagation volume, rendered by single scattering.
//!
//! The pipeline in thesis order (12.3.1), stage by stage, each in its own module; the
//! functions of this file are the stages' library entry points, in that order:
//!
//! | stage | thesis | module | entry point |
//! | --- | --- | --- | --- |
//! | scene | — | [`scene`] (the TOML contract), [`model`] (eq. 12.1–12.7: RBFs, lights, closed-form integrals) | [`Scene::load`] |
//! | 1. inject | 12.3.2, Alg. 10 | [`inject`](mod@inject) | [`medium_volume`] |
//! | 1. voxelise | 12.3.3 | [`mesh`] (OBJ, checks, teapot), [`voxelise`] | [`extinction_volume`] |
//! | 2. EV | 12.3.1 | this file | [`ExtinctionVolume`], [`light_extinction`] |
//! | 3. propagate | 12.3.4, eq. 12.8–12.9, Alg. 11–12 | [`propagate`](mod@propagate) | [`occlusion_volumes`], [`occlusion_volume_in`] |
//! | optical depths | eq. 12.4 | [`optical_depth`], [`sampled`] | [`optical_depths`] |
//! | 4. render | 12.3.5, eq. 12.6, 12.10–12.12, Alg. 13 | [`render`] (one file per renderer), [`sampler`] | [`render::render_scene`], [`render::RenderMethod::build`] |
//!
//! [`pipeline`] re-runs only the stages a scene edit invalidates. Geometry (ray–box,
//! triangles, the triangle grid) lives in [`crate::geometry`]; numerics (erf differences,
//! Gauss–Kronrod) in [`crate::num`].
//!
//! Naming (the project's rule: **Stated** = the thesis' formula as written, **Corrected** = the
//! thesis' method with its errata fixed, **Exact** = to f64 rounding), per family:
//!
//! | family | Stated | Corrected | Exact | CLI names |
//! | --- | --- | --- | --- | --- |
//! | render ([`render::RenderMethod`]) | `Stated` | `Corrected` | `Exact` | `stated`, `corrected`, `exact` |
//! | propagation ([`Propagation`]) | `Stated` (flag-aware reading), `StatedLiteral` (Alg. 12 literally) | `Corrected` | — (the DDA, [`optical_depth::dda`]) | `opv`, `opv-literal`, `corrected` |
//! | optical depth ([`OpticalDepthMethod`]) | `Propagated(Stated / StatedLiteral)` | `Propagated(Corrected)` | `Dda` (of the EV), `Exact` (of the medium) | `opv`, `opv-literal`, `corrected`, `dda`, `exact` |
//! | voxelisation ([`voxelise::Mode`]) | `Slices` (three slice rasterisations, 12.3.3) | — | `Conservative` (exact triangle–box overlap) | `slices`, `conservative` |
//! | injection ([`inject`](mod@inject)) | [`inject::inject_stated`] (Alg. 10 as printed) | the fixed sweep [`inject::inject`] | [`inject::inject_dense`] (no cut-off) | — ([`InjectMode`] `point` / `average` picks the sampling) |
//!
//! Conventions (a contract): volumes are [`Grid3`]s over the scene's box, C-order
//! `[ix, iy, iz]`, half-open cells `[min + i·h, min + (i+1)·h)` with centres at
//! `min + (i + ½)·h`; the medium is truncated to the box (0 outside); optical depths are ∫ρ ds
//! in world units; scattering is isotropic with albedo 1 (eq. 12.5).

pub mod inject;
pub mod mesh;
pub mod model;
pub mod optical_depth;
pub mod pipeline;
pub mod propagate;
pub mod render;
pub mod sampled;
pub mod sampler;
pub mod scene;
mod teapot_data;
pub mod voxelise;

pub use inject::{inject, Injection};
pub use model::{Light, Rbf};
pub use optical_depth::OpticalDepthMethod;
pub use propagate::{propagate, propagate_all, propagate_in, propagate_pingpong, Propagation};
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

/// The extinction volume of 12.3.1 steps 1–2: the medium (injected or read from file) plus the
/// voxelised geometry, with the voxels' normals (the RGBA texture of 12.3.3, kept as separate
/// grids), all at `extinction_resolution`.
#[derive(Clone, Debug)]
pub struct ExtinctionVolume {
    /// The medium alone.
    pub medium: Grid3<f64>,
    /// The voxelised geometry's extinction (zero without meshes).
    pub geometry: Grid3<f64>,
    /// Unit surface normals of the geometry voxels (zero elsewhere).
    pub normal: Grid3<[f64; 3]>,
    /// medium + geometry: what light and view rays see.
    pub density: Grid3<f64>,
    /// The injection's cut-off bound (see [`Injection::cutoff_bound`]).
    pub cutoff_bound: f64,
    /// The scene's meshes, loaded and checked.
    pub meshes: Vec<mesh::Mesh>,
}

/// Builds the scene's [`ExtinctionVolume`]: the medium by [`medium_volume`], the meshes
/// voxelised conservatively (see [`voxelise`]).
pub fn extinction_volume(scene: &Scene, layout: Layout) -> Result<ExtinctionVolume> {
    extinction_volume_with(scene, layout, voxelise::Mode::Conservative)
}

/// [`extinction_volume`] with a chosen voxelisation mode.
pub fn extinction_volume_with(
    scene: &Scene,
    layout: Layout,
    mode: voxelise::Mode,
) -> Result<ExtinctionVolume> {
    let (medium, cutoff_bound) = medium_volume(scene, layout)?;
    let meshes = mesh::load_scene_meshes(scene)?;
    let dims = medium.dims;
    let vox = voxelise::voxelise_scene(scene, &meshes, dims, mode);
    let mut density = medium.clone();
    for (d, g) in density.data.iter_mut().zip(&vox.density.data) {
        *d += g;
    }
    Ok(ExtinctionVolume {
        medium,
        geometry: vox.density,
        normal: vox.normal,
        density,
        cutoff_bound,
        meshes,
    })
}

/// The extinction that light `s` sees, with 12.3.5.2's self-occlusion offset applied at the
/// propagation stage: a geometry voxel whose normal faces the light (n·(S − x) > 0) blocks
/// light one cell *behind* its surface — its extinction is moved to the cell containing
/// x − n⊙h (h the cell lengths), so the surface lying inside it can be lit — while a voxel whose
/// surface faces away from the light (n·(S − x) ≤ 0, the rear of a well-formed object) keeps
/// its extinction and stays shadowed. Voxels with no defined normal stay. Where several voxels
/// land in one cell the largest extinction is kept. The medium is untouched.
pub fn light_extinction(ev: &ExtinctionVolume, s: glam::DVec3) -> Grid3<f64> {
    if ev.geometry.data.iter().all(|&g| g == 0.0) {
        return ev.density.clone();
    }
    let g = &ev.geometry;
    let h = g.cell_size();
    let [_, ny, nz] = g.dims;
    let mut moved = vec![0.0f64; g.data.len()];
    for f in 0..g.data.len() {
        let k = g.data[f];
        if k == 0.0 {
            continue;
        }
        let (i, j, l) = (f / (ny * nz), (f / nz) % ny, f % nz);
        let x = g.cell_center(i, j, l);
        let n = glam::DVec3::from_array(ev.normal.data[f]);
        let target = if n != glam::DVec3::ZERO && n.dot(s - x) > 0.0 {
            g.cell_of(x - n * h).map(|[a, b, c]| g.index(a, b, c))
        } else {
            Some(f)
        };
        if let Some(t) = target {
            moved[t] = moved[t].max(k);
        }
    }
    let mut out = ev.medium.clone();
    for (d, m) in out.data.iter_mut().zip(&moved) {
        *d += m;
    }
    out
}

/// One occlusion volume per light at `occlusion_resolution` (12.3.4): the light's extinction
/// ([`light_extinction`]) read at the OPV's cells ([`propagate::extinction_at`]), then
/// propagated by `method` — by the single sweep, or by Algorithm 11's ping-pong passes when
/// `pingpong` (same bits). Lights in parallel; refuses, naming the light, a light outside the box.
///
/// `progress` is called once per finished light (from any worker thread, in no particular
/// order; [`crate::image::Progress`]): a front end's progress bar. The volumes do not depend on
/// it.
///
/// # Errors
/// A light outside the box, naming it.
pub fn occlusion_volumes(
    scene: &Scene,
    ev: &ExtinctionVolume,
    method: Propagation,
    pingpong: bool,
    progress: crate::image::Progress<'_>,
) -> Result<Vec<Grid3<f64>>> {
    use rayon::prelude::*;
    let dims = scene.volume.occlusion_resolution;
    let probe = scene.volume.grid([1, 1, 1], 0.0);
    for (i, l) in scene.lights.iter().enumerate() {
        propagate::light_cell(&probe, l.position)
            .map_err(|e| Error::Unsupported(format!("light[{i}]: {e}")))?;
    }
    scene
        .lights
        .par_iter()
        .map(|l| {
            let k = propagate::extinction_at(&light_extinction(ev, l.position), dims);
            let v = if pingpong {
                propagate_pingpong(&k, l.position, method).map(|r| r.0)
            } else {
                propagate(&k, l.position, method)
            };
            if let Some(p) = progress {
                p();
            }
            v
        })
        .collect()
}

/// The occlusion volume of light `light` as a GPU port computes it (for error budgets):
/// the EV point-sampled at cell centres and stored in `storage` (its medium, geometry and
/// density grids rounded to nearest even), the light's extinction ([`light_extinction`]) read
/// at the OPV's cells, the single sweep run in arithmetic `R` ([`propagate_in`]), and the OPV
/// stored in `storage`. With `R = f64` and `Dtype::F64` it is the as-stated oracle's OPV,
/// bit for bit. Refuses a light outside the box (naming why) and an unknown light index.
pub fn occlusion_volume_in<R: crate::real::Real>(
    scene: &Scene,
    light: usize,
    method: Propagation,
    storage: crate::io::Dtype,
) -> Result<Grid3<f64>> {
    let s = scene.light(light)?.position;
    let mut sc = scene.clone();
    sc.inject_mode = InjectMode::Point;
    let mut ev = extinction_volume(&sc, Layout::Xyz)?;
    for grid in [&mut ev.medium, &mut ev.geometry, &mut ev.density] {
        for v in grid.data.iter_mut() {
            *v = storage.round(*v);
        }
    }
    let k = propagate::extinction_at(&light_extinction(&ev, s), sc.volume.occlusion_resolution);
    let mut opv = propagate_in::<R>(&k, s, method)?;
    for v in opv.data.iter_mut() {
        *v = storage.round(*v);
    }
    Ok(opv)
}

/// Optical depths from each of `points` to light `light` by `method` (the contract of
/// `brume smoke optical-depth`; [`OpticalDepthMethod`] names in brackets):
/// - `opv` / `opv-literal` / `corrected` ([`OpticalDepthMethod::Propagated`]): the propagation (flag-aware as stated, literal as
///   stated, corrected) over the EV point-sampled at cell centres, read at the OPV cell
///   containing each point (a point outside the box is refused, naming its index);
/// - `dda` ([`OpticalDepthMethod::Dda`]): that same piecewise-constant EV (at `extinction_resolution`, geometry included)
///   integrated exactly along the segment by the 3D DDA;
/// - `exact` ([`OpticalDepthMethod::Exact`]): the continuous RBF medium in closed form ([`optical_depth::exact_rbf`]); when the
///   scene's medium comes from an extinction file, that volume as the scene's sampler
///   reconstructs it, integrated exactly ([`sampled::SampledMedium::optical_depth`]); a
///   segment crossing a mesh triangle is fully blocked (+∞).
///
/// # Errors
/// An unknown light index, a scene that cannot be prepared, a light outside the box, or (for
/// the propagated methods) a point outside the box.
pub fn optical_depths(
    scene: &Scene,
    layout: Layout,
    points: &[glam::DVec3],
    light: usize,
    method: OpticalDepthMethod,
) -> Result<Vec<f64>> {
    use rayon::prelude::*;
    let s = scene.light(light)?.position;
    let mut sc = scene.clone();
    sc.inject_mode = InjectMode::Point;
    match method {
        OpticalDepthMethod::Propagated(m) => {
            let ev = extinction_volume(&sc, layout)?;
            let k =
                propagate::extinction_at(&light_extinction(&ev, s), sc.volume.occlusion_resolution);
            let opv = propagate(&k, s, m)?;
            points
                .iter()
                .enumerate()
                .map(|(i, &p)| {
                    propagate::read_cell(&opv, p).ok_or_else(|| {
                        Error::param(
                            format!("points[{i}]"),
                            "a point inside the volume's box (the OPV is read at the cell containing it)",
                            p,
                        )
                    })
                })
                .collect()
        }
        OpticalDepthMethod::Dda => {
            let ev = extinction_volume(&sc, layout)?;
            Ok(points
                .par_iter()
                .map(|&p| optical_depth::dda(&ev.density, p, s))
                .collect())
        }
        OpticalDepthMethod::Exact => {
            let meshes = mesh::load_scene_meshes(scene)?;
            let grid = crate::geometry::TriGrid::new(&meshes);
            if scene.volume.extinction.is_some() {
                let (medium, _) = medium_volume(scene, layout)?;
                let med = sampled::SampledMedium::new(&medium, scene.sampler);
                return Ok(points
                    .par_iter()
                    .map(|&p| {
                        if grid.blocked(p, s) {
                            f64::INFINITY
                        } else {
                            med.optical_depth(p, s)
                        }
                    })
                    .collect());
            }
            Ok(points
                .par_iter()
                .map(|&p| {
                    if grid.blocked(p, s) {
                        f64::INFINITY
                    } else {
                        optical_depth::exact_rbf(
                            &scene.rbfs,
                            scene.volume.min,
                            scene.volume.max,
                            p,
                            s,
                        )
                    }
                })
                .collect())
        }
    }
}
