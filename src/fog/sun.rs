//! Chapter 11: single scattering of a directional sun by the fog, as stated (eq. 11.3–11.6) and
//! an exact reference.
//!
//! Model (eq. 11.2, isotropic phase F = 1): `L(O) = T(O,P)·L(P) + β·J·∫_0^{|OP|} T(O,x(u))·
//! ρ(x(u))·T_sun(x(u))·V(x(u)) du`, with J the sun's radiance, `T_sun(x) = e^{−∫_0^∞ ρ(x + s·l) ds}`
//! the transmittance towards the sun (direction `l`), and V the geometric visibility of the sun
//! (a shadow ray against the scene's built-in surfaces, see below).
//! The sun is a **direction**: the thesis places it at a finite position only to aim its
//! shadow-map camera, and uses parallel rays. Surfaces: `L(P) = colour·V(P)·T_sun(P)` (the
//! colour is taken as the surface's lit radiance; the fog's shadow on it is `T_sun(P)`).
//!
//! - [`SunForm::Exact`]: T(O, x) and T_sun exact ([`super::Exact`] on the fogmap's spline), the
//!   outer integral by Gauss–Legendre (`nodes` per polynomial piece of the view ray). Error: the
//!   integrand is smooth on each piece except where the sun ray from x(u) crosses a knot line
//!   (T_sun is C^{m−1} there), so the quadrature converges algebraically; the test checks it
//!   against an independent fine midpoint rule to 1e-4.
//! - [`SunForm::Stated`] and [`SunForm::Corrected`]: what the thesis' renderer has — the stored
//!   layers (the decomposed pyramid when `levels > 0`, with eq. 8.19's culling when set by
//!   [`SunRenderer::with_culling`]) — in one traversal of the merged cells
//!   ([`SunRenderer::merged_cells`]: every layer's polynomial pieces along the view ray merged
//!   into one sorted list, split at fog_y; Δτ and κ of a merged cell summed over the layers active
//!   on it), each cell contributing `β·J·T_before·(1 − e^{−Δτ})·T_sun·V` at the cell's midpoint, with
//!   `T_sun = exp(−κ·η·I_Y)`, κ the cell's mean ρ^XZ along the view segment (eq. 11.5) and
//!   - Stated: `I_Y = (γ^{|fog_y − x_y|} − γ^{|fog_y − S_y|})/ln γ` with `S_y = +∞` for the sun
//!     above the fog (0 below), as printed — negative for γ < 1 (the sign error of 11.3), and
//!     `η = |Sx|/horizontal distance = 1/√(l_x² + l_z²)` (eq. 11.6, infinite for a vertical sun);
//!     γ = 1 gives an infinite I_Y (T_sun = 0);
//!   - Corrected: `I_Y = ∫_0^∞ ρ^Y(x + s·l) ds` (the path integral, exact, which already carries the
//!     inclination, so η = 1).
//!
//! Medium shadows on surfaces "by projection of the fogmap" (11.4): for the as-stated forms,
//! `T_sun(P) = exp(−ρ^XZ(Q)·η·I_Y(P))` with Q the point where the sun ray from P crosses fog_y
//! (P itself if it does not), i.e. the fogmap projected along l onto the surface; ρ^XZ is the sum
//! of the stored layers not culled at P's distance along the view ray.
//!
//! Geometry shadows (11.4 uses a shadow map of the whole scene): V is a shadow ray against the
//! scene's built-in surfaces (ground, boxes), for points in the fog and for surface points —
//! including G-buffer points P = O + depth·d, which are therefore shadowed by the built-in
//! geometry and by the medium (exact T_sun in the exact form, the projection above in the
//! as-stated forms). What a single-view G-buffer cannot give: its surfaces as *occluders*. A
//! colour + depth image holds only the surfaces the camera sees, with no thickness and nothing
//! behind or outside the view, so neither a shadow map from the sun nor a shadow ray against
//! them can be built (a screen-space depth march would guess thickness and miss off-screen
//! casters); G-buffer surfaces therefore cast no shadows, on the fog or on each other. A
//! pipeline that needs them must give its casters as built-in geometry.

use super::integrators::exact::Exact;
use super::kernel::LayerKernel;
use super::piece::vertical_integral;
use super::ray::Ray;
use super::ray_integrator::RayIntegrator;
use super::scene::Scene;
use crate::error::{Error, Result};
use glam::DVec3;

/// How the sun's transmittance and the in-scattering are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SunForm {
    /// The thesis' renderer as stated.
    Stated,
    /// Its errata fixed (the name `fixed` is accepted for it).
    Corrected,
    /// To f64 rounding.
    Exact,
}

impl SunForm {
    /// Parses `stated`, `fixed` (or `corrected`) or `exact`.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the parameter `sun` for any other name.
    pub fn parse(s: &str) -> Result<SunForm> {
        match s {
            "stated" => Ok(SunForm::Stated),
            "fixed" | "corrected" => Ok(SunForm::Corrected),
            "exact" => Ok(SunForm::Exact),
            _ => Err(Error::param("sun", "stated, fixed or exact", s)),
        }
    }
}

/// Sun single-scattering renderer for one scene.
pub struct SunRenderer<'a> {
    pub scene: &'a Scene,
    pub form: SunForm,
    /// Gauss–Legendre nodes per polynomial piece (exact form).
    pub nodes: usize,
    dir: DVec3,
    radiance: DVec3,
    gl: Vec<(f64, f64)>,
    culling: Option<super::integrators::Culling>,
}

impl<'a> SunRenderer<'a> {
    /// Needs a `[sun]` table in the scene.
    ///
    /// # Errors
    /// [`Error::Unsupported`] without a `[sun]` table; [`Error::Parameter`] (`nodes`) outside
    /// 1..=64.
    pub fn new(scene: &'a Scene, form: SunForm, nodes: usize) -> Result<SunRenderer<'a>> {
        let (dir, radiance) = scene.sun.ok_or_else(|| {
            Error::Unsupported(format!(
                "{}: sun lighting needs a [sun] table",
                scene.path.display()
            ))
        })?;
        if !(1..=64).contains(&nodes) {
            return Err(Error::param(
                "nodes",
                "1..=64 quadrature nodes per piece",
                nodes,
            ));
        }
        Ok(SunRenderer {
            scene,
            form,
            nodes,
            dir,
            radiance,
            gl: crate::num::quadrature::gauss_legendre_01(nodes),
            culling: None,
        })
    }

    /// Geometric visibility of the sun from `x`.
    pub fn visible(&self, x: DVec3) -> bool {
        self.scene
            .hit(
                x + self.dir * 1e-9 * (1.0 + x.length()),
                self.dir,
                f64::INFINITY,
            )
            .is_none()
    }

    /// Exact `T_sun(x)`.
    pub fn sun_transmittance_exact(&self, x: DVec3) -> f64 {
        let r = Ray {
            origin: x,
            dir: self.dir,
            t_max: f64::INFINITY,
        };
        libm::exp(-Exact::uncached(&self.scene.fog).optical_depth(&r))
    }

    /// `I_Y` and η of the as-stated forms at `x` (see the module documentation).
    fn stated_vertical(&self, x: DVec3) -> (f64, f64) {
        let v = &self.scene.fog.vertical;
        match self.form {
            SunForm::Stated => {
                let above = self.dir.y > 0.0;
                let g_far = if v.gamma < 1.0 || !above { 0.0 } else { 1.0 };
                let iy = if v.gamma >= 1.0 {
                    f64::INFINITY
                } else {
                    (v.eval(x.y) - g_far) / libm::log(v.gamma)
                };
                let horiz = (self.dir.x * self.dir.x + self.dir.z * self.dir.z).sqrt();
                (iy, 1.0 / horiz)
            }
            _ => {
                let r = Ray {
                    origin: x,
                    dir: self.dir,
                    t_max: f64::INFINITY,
                };
                let iy = if v.lambda == 0.0 {
                    f64::INFINITY
                } else {
                    vertical_integral_inf(v, &r)
                };
                (iy, 1.0)
            }
        }
    }

    /// Sets eq. 8.19's detail culling for the as-stated forms (levels `l ≥ 1` integrated only up
    /// to `d_ref·μ^l` along the view ray, as [`super::Layered`] does); the exact form ignores it.
    pub fn with_culling(mut self, culling: Option<super::integrators::Culling>) -> Self {
        self.culling = culling;
        self
    }

    /// The merged cells of the as-stated forms along `ray`: every stored layer's polynomial
    /// pieces (each layer up to its culling distance) merged into one sorted list of intervals,
    /// each with its optical depth `Δτ` (exact ρ^Y) and its ∫ρ^XZ (for κ) summed over the layers
    /// active on it. Intervals are `[a, b]` with `a < b`; `b` may be `+∞` (a ray that stops
    /// moving horizontally), where ∫ρ^XZ is not used.
    pub fn merged_cells(&self, ray: &Ray) -> Vec<(f64, f64, f64, f64)> {
        let fog = &self.scene.fog;
        let flat = super::model::Vertical {
            gamma: 1.0,
            lambda: 0.0,
            fog_y: fog.vertical.fog_y,
        };
        let noop = |_: [usize; 2], _: f64, _: f64, _: f64| {};
        // each active layer's end and the t-range its pieces cover
        let mut cuts = vec![0.0, ray.t_max];
        let mut active = Vec::with_capacity(fog.layers.len());
        for layer in &fog.layers {
            let end = match self.culling {
                Some(c) => ray.t_max.min(c.d_max(layer.level)),
                None => ray.t_max,
            };
            if !(end > 0.0) {
                continue;
            }
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            LayerKernel::new(layer, &flat, fog.origin).range(ray, 0.0, end, |_, a, b, _| {
                cuts.push(a);
                cuts.push(b);
                lo = lo.min(a);
                hi = hi.max(b);
            });
            if lo < hi {
                cuts.push(end);
                active.push((layer, lo, hi));
            }
        }
        // the fog_y crossing splits cells for the exact vertical factor
        let v = &fog.vertical;
        if ray.dir.y != 0.0 {
            let ts = (v.fog_y - ray.origin.y) / ray.dir.y;
            if ts > 0.0 && ts < ray.t_max {
                cuts.push(ts);
            }
        }
        cuts.retain(|t| *t >= 0.0 && *t <= ray.t_max);
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        let mut out = Vec::with_capacity(cuts.len());
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            if !(b > a) {
                continue;
            }
            let (mut dtau, mut xz) = (0.0, 0.0);
            let mut any = false;
            for &(layer, lo, hi) in &active {
                if b <= lo || a >= hi {
                    continue;
                }
                any = true;
                dtau += LayerKernel::new(layer, v, fog.origin).range(ray, a, b, noop);
                if b.is_finite() {
                    xz += LayerKernel::new(layer, &flat, fog.origin).range(ray, a, b, noop);
                }
            }
            if any {
                out.push((a, b, dtau, xz));
            }
        }
        out
    }

    /// Radiance, optical depth and transmittance along a ray ending at a surface of radiance
    /// (before sun shading) `surface`. The exact form integrates the fogmap's own spline (the
    /// fog as designed); the as-stated forms the stored layers with their culling (what the
    /// thesis' renderer has), so with `levels = 0` both see the same fog.
    pub fn shade(&self, ray: &Ray, surface: DVec3) -> (DVec3, f64, f64) {
        let s = self.scene;
        let fog = &s.fog;
        let mut tau = 0.0;
        let mut inscatter = 0.0;
        match self.form {
            SunForm::Exact => {
                let mut pieces: Vec<(f64, f64, f64)> = Vec::new();
                LayerKernel::of(fog, &fog.spline)
                    .range(ray, 0.0, ray.t_max, |_, a, b, v| pieces.push((a, b, v)));
                for &(a, b, dtau) in &pieces {
                    if b.is_finite() {
                        for &(x, w) in &self.gl {
                            let u = a + x * (b - a);
                            let p = ray.at(u);
                            let rho = fog.density(p);
                            if rho == 0.0 || !self.visible(p) {
                                continue;
                            }
                            let part =
                                LayerKernel::of(fog, &fog.spline).range(ray, a, u, |_, _, _, _| {});
                            inscatter += w
                                * (b - a)
                                * libm::exp(-(tau + part))
                                * rho
                                * self.sun_transmittance_exact(p);
                        }
                    }
                    tau += dtau;
                }
            }
            _ => {
                for (a, b, dtau, xz) in self.merged_cells(ray) {
                    if b.is_finite() {
                        let mid = ray.at(0.5 * (a + b));
                        if self.visible(mid) {
                            // κ: the cell's mean ρ^XZ along the view segment (eq. 11.5)
                            let kappa = xz / (b - a);
                            let (iy, eta) = self.stated_vertical(mid);
                            let t_sun = libm::exp(-kappa * eta * iy);
                            inscatter += libm::exp(-tau) * (-libm::expm1(-dtau)) * t_sun;
                        }
                    }
                    tau += dtau;
                }
            }
        }
        let t = libm::exp(-tau);
        let surf = if ray.t_max.is_finite() && surface != DVec3::ZERO {
            let p = ray.at(ray.t_max);
            let vis = if self.visible(p) { 1.0 } else { 0.0 };
            let ts = match self.form {
                SunForm::Exact => self.sun_transmittance_exact(p),
                _ => {
                    let v = &fog.vertical;
                    let q = if self.dir.y != 0.0 && (v.fog_y - p.y) / self.dir.y > 0.0 {
                        p + self.dir * ((v.fog_y - p.y) / self.dir.y)
                    } else {
                        p
                    };
                    let (iy, eta) = self.stated_vertical(p);
                    // the stored layers' ρ^XZ (the fogmap as the renderer holds it) projected,
                    // without the levels culled at the surface's distance
                    let (lx, lz) = (q.x - fog.origin[0], q.z - fog.origin[1]);
                    let xz: f64 = fog
                        .layers
                        .iter()
                        .filter(|l| self.culling.map_or(true, |c| c.d_max(l.level) >= ray.t_max))
                        .map(|l| l.eval(lx, lz))
                        .sum();
                    libm::exp(-xz * eta * iy)
                }
            };
            surface * vis * ts
        } else {
            surface
        };
        (t * surf + s.beta * inscatter * self.radiance, tau, t)
    }
}

/// `∫_0^∞ ρ^Y` along a ray (λ > 0): the part before `fog_y` (if the ray crosses it) plus the
/// closed-form tail `e^{−λ|y_r|}/(λ|dy|)`.
fn vertical_integral_inf(v: &super::model::Vertical, r: &Ray) -> f64 {
    let yr = r.origin.y - v.fog_y;
    let dy = r.dir.y;
    if dy == 0.0 {
        return f64::INFINITY;
    }
    let ts = -yr / dy;
    let (head, start) = if ts > 0.0 {
        (vertical_integral(v, r, 0.0, ts), 0.0)
    } else {
        (0.0, yr.abs())
    };
    head + libm::exp(-v.lambda * start) / (v.lambda * dy.abs())
}
