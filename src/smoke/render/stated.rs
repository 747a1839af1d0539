//! The stated renderer: Algorithm 13 as printed (12.3.5), pinned down — for each light,
//! samples at t_k = k·Δ from the camera for k = 0 … ⌊D/Δ⌋, D the distance to the first surface
//! (or to the box's exit when the ray hits none); at each sample ρ is fetched from the EV and
//! *accumulated before* the exponential (density_accumulator += ρ), τ(X, S) fetched from the
//! flag-aware as-stated OPV, and radiance += ρ·J·|X − S|⁻²·e^{−Σρ − τ} — no Δ and no 1/(4π), as
//! written. The surface term adds e^{−Σρ − τ}·|X − S|⁻²·Phong with the *last sample's* τ and
//! attenuation, as written (12.12 asks for τ(P, S) and ‖S − P‖⁻²). Samples outside the box
//! contribute exactly 0 (ρ = 0 there), so the march starts at the first sample inside the box:
//! the result is the same bits. Eq. 12.10 is a back-to-front "over" operator,
//! L ← (1 − K)·L + K·L_in, i.e. ∫ with transmittance e^{−Σ K} per sample; Algorithm 13 marches
//! front to back and sums ρ·L_in·e^{−Σρ}: both are Riemann sums of eq. 12.6 missing Δ (a unit
//! step) and 1/(4π); they agree to first order in K only (notes/errata.md).

use super::march::{dist2, ray_at, v3};
use super::renderer::{RenderMethod, Renderer};
use super::setup::{Hit, Setup};
use super::trace::{NoTrace, Step, Trace};
use crate::error::Result;
use crate::grid::Grid3;
use crate::real::Real;
use crate::smoke::propagate::Propagation;
use crate::smoke::texture_sampler::sample_in;
use glam::DVec3;

/// Algorithm 13 as stated over the flag-aware as-stated OPVs (see the module documentation).
pub struct StatedRenderer<'a> {
    pub setup: Setup<'a>,
    /// One flag-aware OPV per light ([`crate::smoke::Propagator::volumes`] over [`crate::smoke::SceneLights`]).
    pub opv: Vec<Grid3<f64>>,
}

impl<'a> StatedRenderer<'a> {
    /// Propagates the flag-aware OPVs of `setup`'s scene.
    ///
    /// # Errors
    /// A light outside the box (see [`crate::smoke::SceneLights::new`]).
    pub fn new(setup: Setup<'a>) -> Result<Self> {
        let opv = setup.occlusion_volumes(Propagation::Stated)?;
        Ok(StatedRenderer { setup, opv })
    }

    /// The stated radiance (Algorithm 13) along one ray, marched in arithmetic `R`
    /// ([`crate::real`]): with `R = f64` the oracle's stated method, bit for bit (see also
    /// [`Renderer::radiance`], which it then equals); with [`crate::real::Gpu32`] what a shader
    /// marching in f32 computes, ± FMA, ± the vendor-bound fast `exp`/`rcp`/division. Only the
    /// stated renderer has it (the corrected renderer's OPVs are another propagation):
    ///
    /// ```compile_fail
    /// # fn f(r: &brume::smoke::render::CorrectedRenderer, o: glam::DVec3) {
    /// r.stated_radiance_in::<f64>(o, o);
    /// # }
    /// ```
    ///
    /// - in `R`: the ray's origin and direction (rounded once: a port's own f32 ray
    ///   generation errs more, which the render budget's ray runs cover by perturbing `d`
    ///   before this call, [`crate::smoke::render::RayPerturbation`]), the number of steps
    ///   ⌊D/Δ⌋ (D, the G-buffer depth, rounded to `R`), each sample's position o + (k·Δ)·d,
    ///   the EV and OPV fetches ([`sample_in`]: texel coordinates, lerps, texels rounded as
    ///   fetched), the density accumulator, e^{−Σρ − τ} (`R::exp`), 1/|X − S|² (`R::recip`),
    ///   ρ·J·att·e accumulated by `mad`, the surface term and the ambient term (`mad`), the
    ///   sum over lights;
    /// - not in `R`: which samples are marched — the box clip and the empty-space skipping,
    ///   decided in f64 on samples that read exactly +0 — the G-buffer (first hit, normal) and
    ///   the Phong factor J⊙(k_d·n·l + k_s·(r·v)^s) (computed in f64, rounded to `R`).
    ///
    /// Error of the f32 runs against the f64 one: a relative error of a few f32 ulps per sample
    /// and per operation, growing with the number of samples through the accumulated Σρ (an
    /// absolute error of ~ Σρ·2⁻²⁴ in the exponent), plus texel or weight steps where a
    /// rounded coordinate crosses a boundary and, rarely, one sample more or less where D/Δ is
    /// within an ulp of an integer; measured by `brume budget --quantity render`, not bounded
    /// a priori.
    pub fn stated_radiance_in<R: Real>(&self, o: DVec3, d: DVec3) -> [f64; 3] {
        self.stated_in::<R, _>(o, d, self.setup.first_hit(o, d), &mut NoTrace)
    }

    fn stated_in<R: Real, T: Trace + ?Sized>(
        &self,
        o: DVec3,
        d: DVec3,
        hit: Hit,
        trace: &mut T,
    ) -> [f64; 3] {
        let setup = &self.setup;
        let r = R::from_f64;
        let sc = setup.scene;
        let dt = sc.step;
        let depth = match hit {
            Some((t, ..)) => t,
            None => setup.box_clip(o, d, f64::INFINITY).map_or(0.0, |c| c.1),
        };
        let dtr = r(dt);
        let nb = (r(depth) / dtr).to_f64().floor() as u64;
        // samples outside the box add exactly 0 (ρ = 0 there): march only those inside
        let (k0, k1) = match setup.box_clip(o, d, f64::INFINITY) {
            Some((t0, t1)) => (
                ((t0 / dt).ceil() as u64).min(nb + 1),
                ((t1 / dt).floor() as u64 + 1).min(nb),
            ),
            None => (nb + 1, nb),
        };
        let tracing = trace.active();
        let (k0, k1) = setup.skip_range(&setup.density.live, o, d, k0, k1, tracing, |t| t / dt);
        let skip = setup.skip_empty && !tracing;
        let (or, dr) = (v3::<R>(o), v3::<R>(d));
        let pos = |k: u64| ray_at(or, dr, r(k as f64) * dtr);
        let mut skipped = 0u64;
        let mut px = [R::zero(); 3];
        for (li, light) in sc.lights.iter().enumerate() {
            let opv = &self.opv[li];
            let lp = v3::<R>(light.position);
            let j = light.intensity.map(r);
            let mut dens = R::zero();
            let mut rad = [R::zero(); 3];
            skipped += setup.march(
                (&setup.ev.density, &setup.density),
                &[lp],
                o,
                d,
                (k0, k1),
                skip,
                pos,
                |t| t / dt,
                |k, x| {
                    let rho = sample_in(&setup.ev.density, x, sc.sampler);
                    dens += rho;
                    let occ = sample_in(opv, x, sc.sampler);
                    let att = dist2(x, lp).recip();
                    let e = (-dens - occ).exp();
                    for c in 0..3 {
                        rad[c] = (rho * j[c] * att).mad(e, rad[c]);
                    }
                    if tracing {
                        let f = |v: R| v.to_f64();
                        trace.record(Step::Stated {
                            light: li,
                            step: k,
                            t: f(r(k as f64) * dtr),
                            pos: [f(x[0]), f(x[1]), f(x[2])],
                            rho: f(rho),
                            density_acc: f(dens),
                            occlusion: f(occ),
                            contribution: f(rho * j[0] * att * e),
                        });
                    }
                },
            );
            if let Some((_, mi, n)) = hit {
                // as written: the last sample's occlusion and attenuation
                let last = pos(nb);
                let occ = sample_in(opv, last, sc.sampler);
                let att = dist2(last, lp).recip();
                let p = o + depth * d;
                let ph = setup.phong(mi, p, n, -d, li);
                let e = (-dens - occ).exp();
                for c in 0..3 {
                    rad[c] = (e * att).mad(r(ph[c]), rad[c]);
                }
            }
            for c in 0..3 {
                px[c] += rad[c];
            }
        }
        setup.count_skipped(skipped);
        if let Some((_, mi, _)) = hit {
            let mut dens = R::zero();
            for k in k0..=k1 {
                dens += sample_in(&setup.ev.density, pos(k), sc.sampler);
            }
            let amb = setup.ev.meshes[mi].material.ambient;
            let e = (-dens).exp();
            for c in 0..3 {
                px[c] = r(amb[c]).mad(e, px[c]);
            }
        }
        px.map(R::to_f64)
    }
}

impl Renderer for StatedRenderer<'_> {
    fn method(&self) -> RenderMethod {
        RenderMethod::Stated
    }
    fn setup(&self) -> &Setup<'_> {
        &self.setup
    }
    fn occlusion(&self) -> &[Grid3<f64>] {
        &self.opv
    }
    fn radiance(&self, o: DVec3, d: DVec3) -> [f64; 3] {
        self.stated_in::<f64, _>(o, d, self.setup.first_hit(o, d), &mut NoTrace)
    }
    fn trace(&self, o: DVec3, d: DVec3, trace: &mut dyn Trace) -> [f64; 3] {
        self.stated_in::<f64, _>(o, d, self.setup.first_hit(o, d), trace)
    }
    fn would_skip(&self, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
        self.setup.would_skip(&self.setup.density.live, o, d)
    }
}
