//! The exact renderer — eq. 12.6 to the tolerance `render.tolerance` (call it η). For pure-RBF
//! media: τ_cam and τ_L in closed form ([`crate::smoke::optical_depth::exact_rbf`]'s terms)
//! and mesh shadows by exact ray–triangle tests; the in-scattering integral split at each
//! light's closest approach and at the Gaussians' closest approaches, and integrated in
//! θ = atan((t − t_c)/d) (which absorbs the 1/r² peak of a light inside the medium:
//! dt/r² = dθ/d) by adaptive Gauss–Kronrod (7/15,
//! [`crate::num::quadrature::adaptive_gk_panels`]) to the relative tolerance η, from one
//! panel per piece and breaks at 16 Gaussians (two panels per piece and 32 Gaussians with the
//! naive and absorbed sums, whose bits stay those of the renderer before the index).
//!
//! Gaussians are culled per ray and light ([`super::cull::cull`], found through the scene's
//! [`CullIndex`], a hierarchy built once and shared by every pixel: the same lists bit for bit,
//! in O(log N) plus the Gaussians near the ray's light triangle) while the sum of their
//! bounds stays below η/10, an absolute bound on both the omitted ρ and the omitted τ of any
//! segment in the triangle (view segment, light). Over the K Gaussians kept, the sums at each
//! point of the view ray go through [`FanIndex`]: terms below ε = B/K are dropped (or replaced
//! within ε), found by bins along the view segment instead of by visiting all K, with
//! B_ρ = η/1000 for ρ and B = η/10 for each of τ_cam and τ_L; τ_cam reuses the completed
//! Gaussians' integrals through a prefix sum. So at every point |ρ̃ − ρ_K| ≤ B_ρ and
//! |τ̃ − τ_K| ≤ 2B (τ̃ = τ̃_cam + τ̃_L, ρ_K and τ_K the sums over the K kept Gaussians), and each
//! light's in-scattering integral I = ∫ρe^{−τ}/(4πr²) dt differs from the one over the kept
//! Gaussians by at most
//!
//! |Ĩ − I_K| ≤ B_ρ·e^{2B}·Γ + (e^{2B} − 1)·I_K, Γ = ∫dt/(4πr²) ≤ 1/(4·dist)
//!
//! (dist the light's distance to the view line), to which the quadrature's estimate
//! (≤ η·|I|) and the cull's share add. The first term is absolute: on a pixel fainter than
//! B_ρ·Γ the result is not within η relative (neither was the cull's share). With
//! [`ExactRenderer::naive`] every kept Gaussian is summed at every point (the reference the
//! bound is tested against); [`ExactRenderer::absorbed`] skips only the terms the running sums
//! absorb ([`super::absorbed`]: the naive bits). The results depend on the scene and the ray
//! alone, not on the number of threads.
//!
//! For scenes whose medium is an `[volume] extinction` array, the exact renderer integrates that
//! volume *as the scene's sampler reconstructs it* ([`crate::smoke::grid_medium`]): piecewise
//! constant per cell (nearest, by 3D DDA) or piecewise cubic along the ray in the cells of the
//! dual grid (trilinear, 2-point Gauss–Legendre, exact), for τ_cam and τ_L alike; the
//! in-scattering integral is broken at every piece of the view ray and at the light's closest
//! approach, and integrated in θ by the same adaptive Gauss–Kronrod (tested against a dense
//! composite Gauss–Legendre reference: ≤ 2× the tolerance). A trace lists the view ray's pieces
//! and every final panel (t and θ range, ρ, τ_cam, τ_L at its midpoint, contribution, error
//! estimate, running sum) for both media.

use super::absorbed::AbsorbedSums;
use super::cull::{cull, CullIndex};
use super::rbf_index::FanIndex;
use super::renderer::{RenderMethod, Renderer};
use super::setup::{Hit, Setup};
use super::trace::{NoTrace, Step, Trace};
use crate::num::quadrature::{adaptive_gk_panels, Panel};
use crate::smoke::grid_medium::{RayDepth, SampledMedium};
use crate::smoke::model::density;
use crate::smoke::optical_depth::exact_rbf;
use glam::DVec3;

/// Share of `render.tolerance` the cull may drop (an absolute bound on the omitted ρ and on the
/// omitted τ of one segment, [`cull`]).
const CULL_SHARE: f64 = 0.1;

/// Share of `render.tolerance` each of the optical depths τ_cam and τ_L may drop at one point
/// ([`FanIndex`]: an absolute bound on the dropped and replaced terms).
const DROP_SHARE_TAU: f64 = 0.1;

/// Share of `render.tolerance` the density ρ may drop at one point ([`FanIndex`]); smaller
/// than the optical depths' share because it is absolute where theirs acts relatively
/// (e^{−τ} changes by a factor e^{±δτ}).
const DROP_SHARE_RHO: f64 = 1e-3;

/// Exact single scattering (see the module documentation); needs no OPV.
pub struct ExactRenderer<'a> {
    pub setup: Setup<'a>,
    /// How the RBF sums along the view ray and to the light are taken.
    sums: Sums,
    /// The scene's Gaussians indexed for the cull (the same lists as [`cull`], bit for bit);
    /// `None`: [`cull`] over all of them.
    cull_index: Option<CullIndex>,
}

/// The RBF sums of an [`ExactRenderer`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Sums {
    /// Every culled Gaussian's term.
    Naive,
    /// The culled Gaussians' terms less those the running sums absorb ([`AbsorbedSums`]: the
    /// naive bits).
    Absorbed,
    /// The culled Gaussians' terms above ε = B/K ([`FanIndex`]; B = tolerance/1000 for ρ,
    /// tolerance/10 for τ_cam and τ_L, K the culled count).
    Indexed,
}

impl<'a> ExactRenderer<'a> {
    /// The exact renderer over `setup`: the culled Gaussians' sums through [`FanIndex`]
    /// (terms below (tolerance/10)/K dropped, K the culled count; the error bound is in the
    /// module documentation). See also [`ExactRenderer::naive`], its reference.
    pub fn new(setup: Setup<'a>) -> Self {
        let cull_index = Some(CullIndex::new(&setup.scene.rbfs));
        ExactRenderer {
            setup,
            sums: Sums::Indexed,
            cull_index,
        }
    }

    /// The exact renderer over `setup` with plain sums over every culled Gaussian at every
    /// point: the reference [`ExactRenderer::new`] is tested against (within the bound of the
    /// module documentation) and [`ExactRenderer::absorbed`] is tested against (bit for bit).
    pub fn naive(setup: Setup<'a>) -> Self {
        let cull_index = Some(CullIndex::new(&setup.scene.rbfs));
        ExactRenderer {
            setup,
            sums: Sums::Naive,
            cull_index,
        }
    }

    /// The exact renderer over `setup` with the culled Gaussians' sums skipping the terms their
    /// running sums absorb ([`AbsorbedSums`]): the bits of [`ExactRenderer::naive`].
    pub fn absorbed(setup: Setup<'a>) -> Self {
        let cull_index = Some(CullIndex::new(&setup.scene.rbfs));
        ExactRenderer {
            setup,
            sums: Sums::Absorbed,
            cull_index,
        }
    }

    /// The same renderer culling over every Gaussian for every ray and light ([`cull`]) instead
    /// of through the scene's [`CullIndex`]: the same lists, so the same bits (the reference
    /// the index is tested against).
    pub fn without_cull_index(self) -> Self {
        ExactRenderer {
            cull_index: None,
            ..self
        }
    }

    fn exact<T: Trace + ?Sized>(&self, o: DVec3, d: DVec3, hit: Hit, trace: &mut T) -> [f64; 3] {
        let setup = &self.setup;
        let sc = setup.scene;
        if sc.volume.extinction.is_some() {
            return self.exact_volume(o, d, hit, trace);
        }
        let (bmin, bmax) = (sc.volume.min, sc.volume.max);
        let tol = sc.render_tolerance;
        let t_hit = hit.map_or(f64::INFINITY, |h| h.0);
        let mut px = [0.0; 3];
        let clip = setup.box_clip(o, d, t_hit);
        // the medium's exact optical depth between two points (the surface terms')
        let tau = |a: DVec3, b: DVec3| exact_rbf(&sc.rbfs, bmin, bmax, a, b);
        for (li, light) in sc.lights.iter().enumerate() {
            let s = light.position;
            if let Some((t0, t1)) = clip {
                let a = o + t0 * d;
                let b = o + t1 * d;
                let rbfs = match &self.cull_index {
                    Some(ix) => ix.cull(&sc.rbfs, a, b, s, tol * CULL_SHARE),
                    None => cull(&sc.rbfs, a, b, s, tol * CULL_SHARE),
                };
                let mode = self.sums;
                let sums = (mode == Sums::Absorbed).then(|| AbsorbedSums::new(rbfs.clone()));
                let index = (mode == Sums::Indexed).then(|| {
                    FanIndex::new(
                        &rbfs,
                        (o, d),
                        (t0, t1),
                        s,
                        (bmin, bmax),
                        (tol * DROP_SHARE_RHO, tol * DROP_SHARE_TAU),
                    )
                });
                // ρ(x(t)), τ_cam(t) = τ(a, x(t)) and τ_L(t) = τ(x(t), s) over the culled list
                let rho_at = |t: f64| match (&index, &sums) {
                    (Some(ix), _) => ix.density(t),
                    (None, Some(sm)) => sm.density(o + t * d),
                    (None, None) => density(&rbfs, o + t * d),
                };
                let tcam = |t: f64| match (&index, &sums) {
                    (Some(ix), _) => ix.tau_cam(t),
                    (None, Some(sm)) => sm.optical_depth(bmin, bmax, a, o + t * d),
                    (None, None) => exact_rbf(&rbfs, bmin, bmax, a, o + t * d),
                };
                let tlight = |t: f64| match (&index, &sums) {
                    (Some(ix), _) => ix.tau_light(t),
                    (None, Some(sm)) => sm.optical_depth(bmin, bmax, o + t * d, s),
                    (None, None) => exact_rbf(&rbfs, bmin, bmax, o + t * d, s),
                };
                let f = |t: f64| -> f64 {
                    let rho = rho_at(t);
                    if rho == 0.0 {
                        return 0.0;
                    }
                    if setup.tris.blocked(o + t * d, s) {
                        return 0.0;
                    }
                    rho * libm::exp(-tcam(t) - tlight(t))
                };
                let (tc, dist) = closest_approach(o, d, s, bmin, bmax);
                let mut brk = vec![t0, t1];
                // break at the closest approaches of the Gaussians that dominate the ray: the
                // 16 (32 for the naive and absorbed sums) largest on-ray peaks c·e^{−a²d²}
                // within 1e-3 of the largest (the adaptive rule refines the rest)
                let mut peaks: Vec<(f64, f64)> = rbfs
                    .iter()
                    .filter_map(|r| {
                        let tb = (r.center - o).dot(d);
                        let dd = (r.center - o - tb * d).length_squared();
                        let w = r.inverse_width;
                        (tb > t0 && tb < t1).then(|| (r.density * libm::exp(-(w * w) * dd), tb))
                    })
                    .collect();
                peaks.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.total_cmp(&y.1)));
                let top = peaks.first().map_or(0.0, |p| p.0);
                for &(pk, tb) in peaks
                    .iter()
                    .take(if mode == Sums::Indexed { 16 } else { 32 })
                {
                    if pk >= 1e-3 * top {
                        brk.push(tb);
                    }
                }
                let per_piece = if mode == Sums::Indexed { 1 } else { 2 };
                let (integral, panels) = in_scatter((tc, dist), brk, per_piece, 600, tol, &f);
                let integral = integral / (4.0 * std::f64::consts::PI);
                for c in 0..3 {
                    px[c] += integral * light.intensity[c];
                }
                if trace.active() {
                    trace_panels(trace, li, (tc, dist), &panels, light.intensity[0], |t| {
                        (rho_at(t), tcam(t), tlight(t))
                    });
                    trace.record(Step::InScatter {
                        light: li,
                        integral,
                        t0,
                        t1,
                        gaussians: Some(rbfs.len()),
                        closest_t: tc,
                        closest_distance: dist,
                        panels: panels.len(),
                    });
                }
            }
            self.surface_light(o, d, hit, li, &tau, &mut px, trace);
        }
        self.ambient(o, d, hit, &tau, &mut px);
        px
    }

    /// Light `li`'s surface term of eq. 12.6 at the hit (if any), exact: the Phong term
    /// attenuated by e^{−τ(o, p) − τ(p, s)} over the distance² to the light, zero where a mesh
    /// blocks the light (tested from a point 1e-9 box diagonals off the surface); `tau(a, b)`
    /// is the medium's exact optical depth between two points. Added to `px`.
    #[allow(clippy::too_many_arguments)]
    fn surface_light<T: Trace + ?Sized>(
        &self,
        o: DVec3,
        d: DVec3,
        hit: Hit,
        li: usize,
        tau: impl Fn(DVec3, DVec3) -> f64,
        px: &mut [f64; 3],
        trace: &mut T,
    ) {
        let Some((t, mi, nrm)) = hit else { return };
        let setup = &self.setup;
        let (bmin, bmax) = (setup.scene.volume.min, setup.scene.volume.max);
        let s = setup.scene.lights[li].position;
        let p = o + t * d;
        let p_off = p + nrm * 1e-9 * (bmax - bmin).length();
        if setup.tris.blocked(p_off, s) {
            return;
        }
        let tau = tau(o, p) + tau(p, s);
        let ph = setup.phong(mi, p, nrm, -d, li);
        let w = libm::exp(-tau) / (p - s).length_squared();
        for c in 0..3 {
            px[c] += w * ph[c];
        }
        if trace.active() {
            trace.record(Step::Surface {
                light: li,
                t,
                tau,
                contribution: w * ph[0],
            });
        }
    }

    /// The ambient surface term at the hit (if any), exact: the material's ambient colour
    /// attenuated by e^{−τ(o, p)}. Added to `px`.
    fn ambient(
        &self,
        o: DVec3,
        d: DVec3,
        hit: Hit,
        tau: impl Fn(DVec3, DVec3) -> f64,
        px: &mut [f64; 3],
    ) {
        if let Some((t, mi, _)) = hit {
            let tau = tau(o, o + t * d);
            let amb = self.setup.ev.meshes[mi].material.ambient;
            for c in 0..3 {
                px[c] += amb[c] * libm::exp(-tau);
            }
        }
    }

    /// Eq. 12.6 for a medium given as an extinction volume, read through the scene's sampler
    /// ([`crate::smoke::grid_medium`]): τ_cam and τ_L exact for that reconstruction (piecewise
    /// constant or piecewise cubic along the ray), mesh shadows by exact ray–triangle tests, the
    /// in-scattering integral by [`in_scatter`] with breaks at every piece of the view ray (ρ
    /// is a polynomial inside each, discontinuous across them for nearest) and at the light's
    /// closest approach, to the relative tolerance `render.tolerance` (its error estimate;
    /// tested against dense Gauss–Legendre).
    fn exact_volume<T: Trace + ?Sized>(
        &self,
        o: DVec3,
        d: DVec3,
        hit: Hit,
        trace: &mut T,
    ) -> [f64; 3] {
        let setup = &self.setup;
        let sc = setup.scene;
        let (bmin, bmax) = (sc.volume.min, sc.volume.max);
        let med = SampledMedium::new(&setup.ev.medium, sc.sampler);
        let tau = |a: DVec3, b: DVec3| med.optical_depth(a, b);
        let t_hit = hit.map_or(f64::INFINITY, |h| h.0);
        let mut px = [0.0; 3];
        let ray = setup
            .box_clip(o, d, t_hit)
            .map(|(t0, t1)| (t0, t1, RayDepth::new(med, o, d, t0, t1)));
        if let (Some((t0, t1, ray)), true) = (&ray, trace.active()) {
            let mut run = 0.0;
            for (i, p) in ray.pieces().iter().enumerate() {
                run += p.integral;
                trace.record(Step::ViewPiece {
                    index: i,
                    ta: p.ta,
                    tb: p.tb,
                    integral: p.integral,
                    tau_cam: run,
                });
            }
            trace.record(Step::ViewRay {
                pieces: ray.pieces().len(),
                t0: *t0,
                t1: *t1,
                sampler: sc.sampler,
            });
        }
        for (li, light) in sc.lights.iter().enumerate() {
            let s = light.position;
            if let Some((t0, t1, ray)) = &ray {
                let f = |t: f64| -> f64 {
                    let x = o + t * d;
                    let rho = med.density(x);
                    if rho == 0.0 || setup.tris.blocked(x, s) {
                        return 0.0;
                    }
                    rho * libm::exp(-ray.at(t) - med.optical_depth(x, s))
                };
                let mut brk = vec![*t0, *t1];
                brk.extend(ray.pieces().iter().map(|p| p.ta));
                let max_panels = 600.max(8 * ray.pieces().len());
                let (integral, panels) = in_scatter(
                    closest_approach(o, d, s, bmin, bmax),
                    brk,
                    1,
                    max_panels,
                    sc.render_tolerance,
                    &f,
                );
                let integral = integral / (4.0 * std::f64::consts::PI);
                for c in 0..3 {
                    px[c] += integral * light.intensity[c];
                }
                if trace.active() {
                    let (tc, dist) = closest_approach(o, d, s, bmin, bmax);
                    trace_panels(trace, li, (tc, dist), &panels, light.intensity[0], |t| {
                        let x = o + t * d;
                        (med.density(x), ray.at(t), med.optical_depth(x, s))
                    });
                    trace.record(Step::InScatter {
                        light: li,
                        integral,
                        t0: *t0,
                        t1: *t1,
                        gaussians: None,
                        closest_t: tc,
                        closest_distance: dist,
                        panels: panels.len(),
                    });
                }
            }
            self.surface_light(o, d, hit, li, &tau, &mut px, trace);
        }
        self.ambient(o, d, hit, &tau, &mut px);
        px
    }
}

impl Renderer for ExactRenderer<'_> {
    fn method(&self) -> RenderMethod {
        RenderMethod::Exact
    }
    fn setup(&self) -> &Setup<'_> {
        &self.setup
    }
    fn radiance(&self, o: DVec3, d: DVec3) -> [f64; 3] {
        self.exact(o, d, self.setup.first_hit(o, d), &mut NoTrace)
    }
    fn trace(&self, o: DVec3, d: DVec3, trace: &mut dyn Trace) -> [f64; 3] {
        self.exact(o, d, self.setup.first_hit(o, d), trace)
    }
}

/// The light's closest approach to the ray o + t·d (|d| = 1): its parameter and its distance
/// to the line (at least 1e-9 × the box diagonal, so a light on the ray stays finite).
fn closest_approach(o: DVec3, d: DVec3, s: DVec3, bmin: DVec3, bmax: DVec3) -> (f64, f64) {
    let tc = (s - o).dot(d);
    let dist = (s - o - tc * d).length().max(1e-9 * (bmax - bmin).length());
    (tc, dist)
}

/// ∫ f(t)/r(t)² dt over [min brk, max brk] for a light whose closest approach to the ray
/// o + t·d (|d| = 1) is at t_c, at distance `dist` (r² = (t − t_c)² + dist², see
/// [`closest_approach`]): split at the breaks and at t_c (when inside),
/// `per_piece` panels per piece, in θ = atan((t − t_c)/dist) (dt/r² = dθ/dist absorbs the 1/r²
/// peak), by [`adaptive_gk_panels`] to the relative tolerance `tol` (its error estimate
/// Σ|Kronrod − Gauss| ≤ tol·|I|, or `max_panels`). Returns the integral and the final panels
/// (in θ), for traces.
#[allow(clippy::too_many_arguments)]
fn in_scatter(
    (tc, dist): (f64, f64),
    mut brk: Vec<f64>,
    per_piece: usize,
    max_panels: usize,
    tol: f64,
    f: &impl Fn(f64) -> f64,
) -> (f64, Vec<Panel>) {
    let (lo, hi) = brk
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    if tc > lo && tc < hi {
        brk.push(tc);
    }
    brk.sort_by(f64::total_cmp);
    brk.dedup();
    let g = |th: f64| f(tc + dist * libm::tan(th)) / dist;
    let th = |t: f64| libm::atan((t - tc) / dist);
    let mut panels: Vec<(f64, f64)> = Vec::new();
    for w in brk.windows(2) {
        if w[1] > w[0] {
            let (ta, tb) = (th(w[0]), th(w[1]));
            for q in 0..per_piece {
                let u0 = ta + (tb - ta) * q as f64 / per_piece as f64;
                let u1 = ta + (tb - ta) * (q + 1) as f64 / per_piece as f64;
                panels.push((u0, u1));
            }
        }
    }
    let list = adaptive_gk_panels(&g, &panels, tol, max_panels.max(panels.len()));
    let total = list.iter().map(|p| p.value).sum();
    (total, list)
}

/// The steps of an exact in-scattering integral for a trace: one [`Step::Panel`] per final panel,
/// in order along the ray, with its parameter interval (t and θ), the density and the optical
/// depths to the camera and to the light at its midpoint (`at(t)` → (ρ, τ_cam, τ_L)), its
/// contribution ∫ρ·e^{−τ}/(4π r²) dt × J (J the light's first channel), its error estimate and
/// the running sum.
fn trace_panels<T: Trace + ?Sized>(
    trace: &mut T,
    li: usize,
    (tc, dist): (f64, f64),
    panels: &[Panel],
    j: f64,
    at: impl Fn(f64) -> (f64, f64, f64),
) {
    let mut sorted = panels.to_vec();
    sorted.sort_by(|a, b| a.a.total_cmp(&b.a));
    let t_of = |th: f64| tc + dist * libm::tan(th);
    let k = j / (4.0 * std::f64::consts::PI);
    let mut run = 0.0;
    for (i, p) in sorted.iter().enumerate() {
        let c = p.value * k;
        run += c;
        let tm = t_of(0.5 * (p.a + p.b));
        let (rho, tcam, tl) = at(tm);
        trace.record(Step::Panel {
            light: li,
            index: i,
            t: (t_of(p.a), t_of(p.b)),
            theta: (p.a, p.b),
            rho,
            tau_cam: tcam,
            tau_light: tl,
            contribution: c,
            error: p.error * k,
            running: run,
        });
    }
}
