//! Incremental pipeline (12.4.1's static/dynamic split): each stage reruns only when its inputs
//! changed — the medium when the RBFs, the box, the resolution or the injection settings
//! change; the geometry (voxelisation) when the meshes or the grid change; a light's OPV when
//! that light moved or the medium or geometry changed. An empty extinction volume is not propagated
//! (its optical depths are exactly 0 for every method).
//!
//! Results are bit-identical to a fresh computation (tested): the cache only skips work.

use super::mesh::{load_scene_meshes, Mesh};
use super::scene::{InjectMode, MeshDesc, Scene, Volume};
use super::voxelise::{voxelise_scene, Mode, Voxels};
use super::{
    light_extinction, medium_volume, ExtinctionVolume, Layout, Propagation, Propagator, Rbf,
};
use crate::error::Result;
use crate::grid::Grid3;
use glam::DVec3;

type MediumKey = (Volume, Vec<Rbf>, InjectMode, f64, Layout);
type GeomKey = (Volume, Vec<MeshDesc>, Mode);

/// What an [`Pipeline::update`] recomputed.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Update {
    pub injected: bool,
    pub voxelised: bool,
    /// Indices of the lights whose OPV was recomputed.
    pub propagated: Vec<usize>,
}

/// Cached stages of one scene's pipeline.
pub struct Pipeline {
    pub method: Propagation,
    pub voxelisation: Mode,
    medium_key: Option<MediumKey>,
    geom_key: Option<GeomKey>,
    medium: Option<(Grid3<f64>, f64)>,
    geometry: Option<(Voxels, Vec<Mesh>)>,
    ev: Option<ExtinctionVolume>,
    lights: Vec<Option<DVec3>>,
    opvs: Vec<Grid3<f64>>,
}

impl Pipeline {
    pub fn new(method: Propagation, voxelisation: Mode) -> Self {
        Pipeline {
            method,
            voxelisation,
            medium_key: None,
            geom_key: None,
            medium: None,
            geometry: None,
            ev: None,
            lights: Vec::new(),
            opvs: Vec::new(),
        }
    }

    /// The current extinction volume (after an update).
    pub fn extinction(&self) -> Option<&ExtinctionVolume> {
        self.ev.as_ref()
    }

    /// The current occlusion volumes, one per light (after an update).
    pub fn occlusion(&self) -> &[Grid3<f64>] {
        &self.opvs
    }

    /// Brings every stage up to date with `scene`, recomputing only what changed.
    ///
    /// # Errors
    /// The errors of the stages it reruns: [`medium_volume`], [`load_scene_meshes`], and the
    /// refusal of a light outside the box ([`crate::smoke::propagate::light_cell`]).
    pub fn update(&mut self, scene: &Scene, layout: Layout) -> Result<Update> {
        let mut up = Update::default();
        let mk: MediumKey = (
            scene.volume.clone(),
            scene.rbfs.clone(),
            scene.inject_mode,
            scene.inject_tolerance,
            layout,
        );
        if self.medium_key.as_ref() != Some(&mk) {
            self.medium = Some(medium_volume(scene, layout)?);
            self.medium_key = Some(mk);
            up.injected = true;
        }
        let gk: GeomKey = (
            scene.volume.clone(),
            scene.meshes.clone(),
            self.voxelisation,
        );
        if self.geom_key.as_ref() != Some(&gk) {
            let meshes = load_scene_meshes(scene)?;
            let vox = voxelise_scene(
                scene,
                &meshes,
                scene.volume.extinction_resolution,
                self.voxelisation,
            );
            self.geometry = Some((vox, meshes));
            self.geom_key = Some(gk);
            up.voxelised = true;
        }
        if up.injected || up.voxelised || self.ev.is_none() {
            let (medium, cutoff_bound) = self.medium.clone().expect("medium computed above");
            let (vox, meshes) = self.geometry.clone().expect("geometry computed above");
            self.ev = Some(ExtinctionVolume::combine(medium, cutoff_bound, vox, meshes));
            self.lights.clear();
            self.opvs.clear();
        }
        let ev = self.ev.as_ref().expect("set above");
        let dims = scene.volume.occlusion_resolution;
        self.lights.resize(scene.lights.len(), None);
        self.opvs.resize(
            scene.lights.len(),
            Grid3::filled([1, 1, 1], DVec3::ZERO, DVec3::ONE, 0.0),
        );
        let empty = ev.density.data.iter().all(|&v| v == 0.0);
        for (i, l) in scene.lights.iter().enumerate() {
            if self.lights[i] == Some(l.position) && self.opvs[i].dims == dims {
                continue;
            }
            let k = super::propagate::extinction_at(&light_extinction(ev, l.position), dims);
            self.opvs[i] = if empty {
                super::propagate::light_cell(&k, l.position)?;
                Grid3::filled(dims, k.min, k.max, 0.0)
            } else {
                Propagator::new(self.method).run(&k, l.position)?
            };
            self.lights[i] = Some(l.position);
            up.propagated.push(i);
        }
        Ok(up)
    }
}
