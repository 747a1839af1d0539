//! The corrected renderer — the dimensionally consistent variant of Algorithm 13: the ray
//! inside the box, [t₀, t₁], cut into n = ⌈(t₁ − t₀)/Δ⌉ equal steps Δ' ≤ Δ sampled at their
//! midpoints; τ_cam at a sample = Δ'·(Σ previous ρ + ½ρ); in-scattering ρ·Δ'·J/(4π r²)·e^{−τ_cam −
//! τ_L}; τ_L from the corrected OPV; the surface term Phong·e^{−T(O,P) − τ(P,S)}/‖S − P‖² with τ
//! read at P. View rays read the medium alone (the G-buffer's surface ends the ray; geometry
//! voxels only block light — Algorithm 13, marching the full EV, lets a surface's own voxel
//! darken it by e^{−K_geom·Σ}). Second order in Δ for smooth media.

use super::march::ray_at;
use super::renderer::{RenderMethod, Renderer};
use super::setup::{Hit, Setup};
use super::trace::{NoTrace, Step, Trace};
use crate::error::Result;
use crate::grid::Grid3;
use crate::smoke::propagate::Propagation;
use crate::smoke::texture_sampler::sample;
use glam::DVec3;

/// The consistent variant over the corrected OPVs (see the module documentation).
pub struct CorrectedRenderer<'a> {
    pub setup: Setup<'a>,
    /// One corrected OPV per light ([`crate::smoke::Propagator::volumes`] over [`crate::smoke::SceneLights`]).
    pub opv: Vec<Grid3<f64>>,
}

impl<'a> CorrectedRenderer<'a> {
    /// Propagates the corrected OPVs of `setup`'s scene.
    ///
    /// # Errors
    /// A light outside the box (see [`crate::smoke::SceneLights::new`]).
    pub fn new(setup: Setup<'a>) -> Result<Self> {
        let opv = setup.occlusion_volumes(Propagation::Corrected)?;
        Ok(CorrectedRenderer { setup, opv })
    }

    fn corrected<T: Trace + ?Sized>(
        &self,
        o: DVec3,
        d: DVec3,
        hit: Hit,
        trace: &mut T,
    ) -> [f64; 3] {
        let setup = &self.setup;
        let sc = setup.scene;
        let t_hit = hit.map_or(f64::INFINITY, |h| h.0);
        let mut px = [0.0; 3];
        let mut t_cam = 0.0;
        if let Some((t0, t1)) = setup.box_clip(o, d, t_hit) {
            let n = ((t1 - t0) / sc.step).ceil().max(1.0) as u64;
            let dt = (t1 - t0) / n as f64;
            let mut acc = 0.0;
            let tracing = trace.active();
            // samples k sit at t0 + (k + ½)·Δ'
            let (ka, kb) = setup.skip_range(&setup.medium.live, o, d, 0, n - 1, tracing, |t| {
                (t - t0) / dt - 0.5
            });
            let skip = setup.skip_empty && !tracing;
            let lights: Vec<[f64; 3]> = sc.lights.iter().map(|l| l.position.to_array()).collect();
            let t_of = |k: u64| t0 + (k as f64 + 0.5) * dt;
            let (oa, da) = (o.to_array(), d.to_array());
            let skipped = setup.march(
                (&setup.ev.medium, &setup.medium),
                &lights,
                o,
                d,
                (ka, kb),
                skip,
                |k| ray_at(oa, da, t_of(k)),
                |t| (t - t0) / dt - 0.5,
                |k, x| {
                    let x = DVec3::from_array(x);
                    let t = t_of(k);
                    // the medium only: the surface ends the ray, its voxels only block light
                    let rho = sample(&setup.ev.medium, x, sc.sampler);
                    let tc = dt * (acc + 0.5 * rho);
                    for (li, light) in sc.lights.iter().enumerate() {
                        let occ = sample(&self.opv[li], x, sc.sampler);
                        let r2 = (x - light.position).length_squared();
                        let w = rho * dt / (4.0 * std::f64::consts::PI * r2) * libm::exp(-tc - occ);
                        for c in 0..3 {
                            px[c] += w * light.intensity[c];
                        }
                        if tracing {
                            trace.record(Step::Corrected {
                                light: li,
                                step: k,
                                t,
                                pos: x.to_array(),
                                rho,
                                tau_cam: tc,
                                tau_light: occ,
                                contribution: w * light.intensity[0],
                            });
                        }
                    }
                    acc += rho;
                },
            ) * sc.lights.len() as u64;
            t_cam = dt * acc;
            setup.count_skipped(skipped);
        }
        if let Some((t, mi, nrm)) = hit {
            let p = o + t * d;
            for (li, light) in sc.lights.iter().enumerate() {
                let occ = sample(&self.opv[li], p, sc.sampler);
                let ph = setup.phong(mi, p, nrm, -d, li);
                let w = libm::exp(-t_cam - occ) / (p - light.position).length_squared();
                for c in 0..3 {
                    px[c] += w * ph[c];
                }
            }
            let amb = setup.ev.meshes[mi].material.ambient;
            for c in 0..3 {
                px[c] += amb[c] * libm::exp(-t_cam);
            }
        }
        px
    }
}

impl Renderer for CorrectedRenderer<'_> {
    fn method(&self) -> RenderMethod {
        RenderMethod::Corrected
    }
    fn setup(&self) -> &Setup<'_> {
        &self.setup
    }
    fn occlusion(&self) -> &[Grid3<f64>] {
        &self.opv
    }
    fn radiance(&self, o: DVec3, d: DVec3) -> [f64; 3] {
        self.corrected(o, d, self.setup.first_hit(o, d), &mut NoTrace)
    }
    fn trace(&self, o: DVec3, d: DVec3, trace: &mut dyn Trace) -> [f64; 3] {
        self.corrected(o, d, self.setup.first_hit(o, d), trace)
    }
    fn would_skip(&self, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
        self.setup.would_skip(&self.setup.medium.live, o, d)
    }
}
