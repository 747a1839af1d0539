//! The extinction volume (12.3.1 steps 1–2): the medium (injected, or read from an `.npy`
//! file in a [`Layout`], [`read_volume`]) plus the voxelised geometry with its normals, and the extinction one
//! light sees (12.3.5.2's self-occlusion offset).

use super::inject::inject;
use super::scene::Scene;
use super::store::{read_volume, Layout};
use super::{mesh, voxelise};
use crate::error::Result;
use crate::grid::Grid3;

/// The scene's extinction volume of the medium: the `volume.extinction` file if given (in
/// `layout`), else the RBFs injected with the scene's `[injection]` mode and tolerance.
/// Returns the EV and the injection's cut-off bound (0 for a file).
///
/// # Errors
/// [`read_volume`]'s errors when the scene names an extinction file.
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
    /// The injection's cut-off bound (see [`Injection::cutoff_bound`](super::inject::Injection::cutoff_bound)).
    pub cutoff_bound: f64,
    /// The scene's meshes, loaded and checked.
    pub meshes: Vec<mesh::Mesh>,
}

impl ExtinctionVolume {
    /// Combines the medium (with its injection's cut-off bound) and the voxelised geometry of
    /// `meshes`: `density = medium + geometry`, cell by cell.
    pub fn combine(
        medium: Grid3<f64>,
        cutoff_bound: f64,
        geometry: voxelise::Voxels,
        meshes: Vec<mesh::Mesh>,
    ) -> ExtinctionVolume {
        use rayon::prelude::*;
        let g = &geometry.density.data;
        let density = if g.len() == medium.data.len() {
            // cell by cell in parallel (each sum independent of the split), written straight
            // into the new volume
            Grid3 {
                dims: medium.dims,
                min: medium.min,
                max: medium.max,
                data: medium.data.par_iter().zip(g).map(|(m, g)| m + g).collect(),
            }
        } else {
            let mut density = medium.clone();
            for (d, g) in density.data.iter_mut().zip(g) {
                *d += g;
            }
            density
        };
        ExtinctionVolume {
            medium,
            geometry: geometry.density,
            normal: geometry.normal,
            density,
            cutoff_bound,
            meshes,
        }
    }
}

/// Builds the scene's [`ExtinctionVolume`]: the medium by [`medium_volume`], the meshes
/// voxelised conservatively (see [`voxelise`]).
///
/// # Errors
/// As [`extinction_volume_with`].
pub fn extinction_volume(scene: &Scene, layout: Layout) -> Result<ExtinctionVolume> {
    extinction_volume_with(scene, layout, voxelise::Mode::Conservative)
}

/// [`extinction_volume`] with a chosen voxelisation mode.
///
/// # Errors
/// [`crate::Error::Unsupported`] when the volume's grids (medium, geometry, combined density: 8 bytes a
/// cell each; normals: 24) would exceed the memory budget ([`crate::io::limits`]), checked
/// before anything is allocated; [`medium_volume`]'s and
/// [`crate::smoke::mesh::load_scene_meshes`]' errors.
pub fn extinction_volume_with(
    scene: &Scene,
    layout: Layout,
    mode: voxelise::Mode,
) -> Result<ExtinctionVolume> {
    let r = scene.volume.extinction_resolution;
    crate::io::check_allocation(
        &format!("the extinction volume of {r:?} cells (48 bytes a cell)"),
        (r[0] as u64)
            .checked_mul(r[1] as u64)
            .and_then(|n| n.checked_mul(r[2] as u64))
            .and_then(|n| n.checked_mul(48)),
    )?;
    let (medium, cutoff_bound) = medium_volume(scene, layout)?;
    let meshes = mesh::load_scene_meshes(scene)?;
    let dims = medium.dims;
    let vox = voxelise::voxelise_scene(scene, &meshes, dims, mode);
    Ok(ExtinctionVolume::combine(medium, cutoff_bound, vox, meshes))
}

/// The extinction that light `s` sees, with 12.3.5.2's self-occlusion offset applied at the
/// propagation stage: a geometry voxel whose normal faces the light (n·(S − x) > 0) blocks
/// light one cell *behind* its surface — its extinction is moved to the cell containing
/// x − n⊙h (h the cell lengths), so the surface lying inside it can be lit — while a voxel whose
/// surface faces away from the light (n·(S − x) ≤ 0, the rear of a well-formed object) keeps
/// its extinction and stays shadowed. Voxels with no defined normal stay. Where several voxels
/// land in one cell the largest extinction is kept. The medium is untouched.
pub fn light_extinction(ev: &ExtinctionVolume, s: glam::DVec3) -> Grid3<f64> {
    let mut out = Vec::new();
    light_extinction_into(ev, s, &mut Vec::new(), &mut out);
    Grid3 {
        dims: ev.density.dims,
        min: ev.density.min,
        max: ev.density.max,
        data: out,
    }
}

/// Whether [`light_extinction`] is the same for every light: the EV holds no geometry voxel,
/// so every light sees the combined density unchanged.
pub fn light_independent(ev: &ExtinctionVolume) -> bool {
    ev.geometry.data.iter().all(|&g| g == 0.0)
}

/// [`light_extinction`]'s values (C order, the EV's cells) into `out`, with `moved` as working
/// space: buffers a caller reuses from light to light. Both are resized to the EV's cell count
/// and fully overwritten, so the result has the same bits as [`light_extinction`]'s whatever
/// they held before.
pub fn light_extinction_into(
    ev: &ExtinctionVolume,
    s: glam::DVec3,
    moved: &mut Vec<f64>,
    out: &mut Vec<f64>,
) {
    out.clear();
    if light_independent(ev) {
        out.extend_from_slice(&ev.density.data);
        return;
    }
    let g = &ev.geometry;
    let h = g.cell_size();
    let [_, ny, nz] = g.dims;
    let n = g.data.len();
    if moved.capacity() < n {
        *moved = vec![0.0f64; n];
    } else {
        moved.clear();
        moved.resize(n, 0.0);
    }
    for f in 0..n {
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
    out.extend_from_slice(&ev.medium.data);
    for (d, m) in out.iter_mut().zip(moved.iter()) {
        *d += m;
    }
}
