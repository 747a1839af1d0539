//! What every smoke renderer shares, prepared once per scene: the camera, the extinction
//! volume, the triangle grid (the G-buffer and shadow rays), the empty-space structures and
//! the skipping switches and counters; the box clip, the G-buffer lookup and Phong shading.

use super::empty_space::EmptySpaceGrid;
use crate::camera::Camera;
use crate::error::Result;
use crate::geometry::Aabb;
use crate::grid::Grid3;
use crate::grid::TriGrid;
use crate::smoke::extinction::{extinction_volume, ExtinctionVolume};
use crate::smoke::occlusion::SceneLights;
use crate::smoke::propagate::{Propagation, Propagator};
use crate::smoke::scene::Scene;
use crate::smoke::store::Layout;
use glam::DVec3;
use std::sync::atomic::{AtomicU64, Ordering};

/// The scene's volumes and acceleration structures as every renderer reads them (built by
/// [`Setup::new`]; a renderer is then built from it by [`super::RenderMethod::build_from`] (in the render module) or
/// one of the renderer types' `new`).
pub struct Setup<'a> {
    pub scene: &'a Scene,
    pub camera: Camera,
    pub ev: ExtinctionVolume,
    /// Ray acceleration over the scene's triangles.
    pub tris: TriGrid,
    /// Whether the Stated and Corrected marchers skip samples in empty space (default true;
    /// the images are the same bits either way, see [`super::empty_space`]).
    pub skip_empty: bool,
    /// Whether the marchers also jump over whole empty bricks (default true; the images are
    /// the same bits either way).
    pub skip_bricks: bool,
    /// Number of sample evaluations (one per march sample and light) skipped as empty, summed
    /// over every ray rendered: whole stretches of the ray outside the non-empty box, and
    /// single samples in cells whose neighbourhood is zero.
    pub skipped: AtomicU64,
    /// Number of brick jumps (each skipping one or more samples) made by the marchers.
    pub brick_jumps: AtomicU64,
    /// The empty space of the EV's density (read by Stated) and of its medium (Corrected).
    pub(super) density: EmptySpaceGrid,
    pub(super) medium: EmptySpaceGrid,
}

/// The G-buffer of one view ray: the first hit's distance, mesh and viewer-facing normal.
pub(super) type Hit = Option<(f64, usize, DVec3)>;

impl<'a> Setup<'a> {
    /// Builds the extinction volume ([`extinction_volume`]), the triangle grid and the
    /// empty-space structures of `scene`.
    ///
    /// # Errors
    /// The scene's camera, extinction file or meshes cannot be read or are invalid.
    pub fn new(scene: &'a Scene, layout: Layout) -> Result<Self> {
        let camera = scene.camera()?.clone();
        let ev = extinction_volume(scene, layout)?;
        let tris = TriGrid::new(&ev.meshes);
        let density = EmptySpaceGrid::of(&ev.density, &scene.lights);
        let medium = EmptySpaceGrid::of(&ev.medium, &scene.lights);
        Ok(Setup {
            scene,
            camera,
            ev,
            tris,
            skip_empty: true,
            skip_bricks: true,
            skipped: AtomicU64::new(0),
            brick_jumps: AtomicU64::new(0),
            density,
            medium,
        })
    }

    /// One OPV per light of the scene, propagated by `method` over this setup's extinction
    /// volume in wavefront order ([`Propagator::volumes`] over [`SceneLights`]).
    ///
    /// # Errors
    /// A light outside the box, naming it.
    pub(super) fn occlusion_volumes(&self, method: Propagation) -> Result<Vec<Grid3<f64>>> {
        Propagator::new(method).volumes(&SceneLights::new(self.scene, &self.ev)?, None)
    }

    /// Adds `n` to the skipped-sample counter (when non-zero).
    pub(super) fn count_skipped(&self, n: u64) {
        if n > 0 {
            self.skipped.fetch_add(n, Ordering::Relaxed);
        }
    }

    /// The ray's parameter interval inside the scene's box, within `[0, t_max]`.
    pub(super) fn box_clip(&self, o: DVec3, d: DVec3, t_max: f64) -> Option<(f64, f64)> {
        Aabb::new(self.scene.volume.min, self.scene.volume.max).clip(o, d, 0.0, t_max)
    }

    /// The G-buffer of the ray o + t·d: first hit's distance, mesh and viewer-facing normal.
    pub(super) fn first_hit(&self, o: DVec3, d: DVec3) -> Hit {
        self.tris
            .first_hit(o, d, 0.0, f64::INFINITY)
            .map(|(t, m, tri)| (t, m, self.tris.normal(m, tri, d)))
    }

    /// Phong (12.3.5.2) of light `light` at `p` on mesh `mesh`: J ⊙ (k_d·max(n·l, 0) +
    /// k_s·max(r·v, 0)^shininess), `n` the geometric normal facing the viewer, `v` towards it.
    pub(super) fn phong(
        &self,
        mesh: usize,
        p: DVec3,
        n: DVec3,
        v: DVec3,
        light: usize,
    ) -> [f64; 3] {
        let m = &self.ev.meshes[mesh].material;
        let l = self.scene.lights[light];
        let ld = (l.position - p).normalize_or_zero();
        let ndl = n.dot(ld);
        if !(ndl > 0.0) {
            return [0.0; 3];
        }
        let r = 2.0 * ndl * n - ld;
        let spec = libm::pow(r.dot(v).max(0.0), m.shininess);
        let mut out = [0.0; 3];
        for c in 0..3 {
            out[c] = l.intensity[c] * (m.diffuse[c] * ndl + m.specular[c] * spec);
        }
        out
    }
}
