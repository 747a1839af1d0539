//! The naive baseline: uniform midpoint-rule ray marching.

use crate::error::{Error, Result};
use crate::fog::clip::{fog_interval, slab_height};
use crate::fog::model::FogModel;
use crate::fog::ray::Ray;
use crate::fog::ray_integrator::{RayIntegrator, TraceStep};

/// Uniform midpoint-rule ray marching with step `step` — the naive baseline. The ray is clipped
/// to the fog's box and to the slab `|y − fog_y| ≤ slab` (derived from γ and a density tolerance
/// by [`slab_height`] when not given); the clipped range `[a, b]` is cut into
/// `⌈(b − a)/step⌉` equal sub-steps and ρ is sampled at their midpoints.
///
/// Error model: midpoint rule, `|τ − τ*| ≤ (b − a)·Δ²/24 · max|ρ''|` on smooth pieces plus
/// `O(Δ·max|ρ|)` per kink or jump of ρ (knot lines of the spline, `fog_y`, and every Haar cell
/// edge), plus the density cut off outside the slab. Ranges longer than `max_steps·step` use
/// `max_steps` sub-steps (the step grows, so the cost stays bounded).
pub struct FixedStep<'a> {
    pub model: &'a FogModel,
    pub step: f64,
    /// Half-height of the slab around `fog_y` outside which ρ is taken as 0.
    pub slab: f64,
    /// Upper bound on the number of samples per ray.
    pub max_steps: usize,
}

impl<'a> FixedStep<'a> {
    /// Validates the step; the slab defaults to a density tolerance of 1e-9.
    ///
    /// # Errors
    /// [`Error::Parameter`] unless `step` is positive and finite (`step`) and the slab positive
    /// (`slab`).
    ///
    /// See also [`Integrator::fixed_step`](super::Integrator::fixed_step), the recipe's
    /// checked constructor.
    pub fn new(model: &'a FogModel, step: f64, slab: Option<f64>) -> Result<FixedStep<'a>> {
        if !(step > 0.0 && step.is_finite()) {
            return Err(Error::param("step", "a positive finite length", step));
        }
        let slab = slab.unwrap_or_else(|| slab_height(model.vertical.gamma, 1e-9));
        if !(slab > 0.0) {
            return Err(Error::param("slab", "a positive half-height", slab));
        }
        Ok(FixedStep {
            model,
            step,
            slab,
            max_steps: 1 << 20,
        })
    }
}

impl RayIntegrator for FixedStep<'_> {
    fn name(&self) -> &str {
        "fixed-step"
    }
    fn optical_depth(&self, ray: &Ray) -> f64 {
        let Some((a, b)) = fog_interval(self.model, ray, self.slab) else {
            return 0.0;
        };
        if !(b - a).is_finite() {
            // γ = 1 and a vertical ray of infinite length: sample the (constant) column
            let rho = self.model.density_xz(ray.origin.x, ray.origin.z);
            return if rho == 0.0 { 0.0 } else { rho * f64::INFINITY };
        }
        let n = (((b - a) / self.step).ceil() as usize).clamp(1, self.max_steps);
        let dt = (b - a) / n as f64;
        let mut sum = 0.0;
        for k in 0..n {
            let t = a + (k as f64 + 0.5) * dt;
            sum += self.model.density(ray.at(t));
        }
        sum * dt
    }
    fn trace(&self, ray: &Ray) -> Vec<TraceStep> {
        trace(self, ray)
    }
}

/// [`FixedStep`]'s [`RayIntegrator::trace`]: its clipped range `[a, b]` (fog box ∩ slab) cut into
/// `n = clamp(⌈(b − a)/step⌉, 1, max_steps)` equal sub-steps, ρ at each midpoint, the
/// contribution ρ·Δ and the running sum `(Σρ)·Δ` — the last one is FixedStep's optical depth bit
/// for bit (the same sum, multiplied by Δ at each step). A range of infinite length (γ = 1,
/// vertical ray) is one step with the column's constant density times ∞.
fn trace(f: &FixedStep, ray: &Ray) -> Vec<TraceStep> {
    let Some((a, b)) = fog_interval(f.model, ray, f.slab) else {
        return Vec::new();
    };
    let step = |k: i64, ta: f64, tb: f64, rho: f64, v: f64, run: f64| TraceStep {
        density: Some(rho),
        ..TraceStep::new("sample".into(), 0, [k, 0], (ta, tb), v, run)
    };
    if !(b - a).is_finite() {
        let rho = f.model.density_xz(ray.origin.x, ray.origin.z);
        let v = if rho == 0.0 { 0.0 } else { rho * f64::INFINITY };
        return vec![step(0, a, b, rho, v, v)];
    }
    let n = (((b - a) / f.step).ceil() as usize).clamp(1, f.max_steps);
    let dt = (b - a) / n as f64;
    let mut out = Vec::with_capacity(n);
    let mut sum = 0.0;
    for k in 0..n {
        let t = a + (k as f64 + 0.5) * dt;
        let rho = f.model.density(ray.at(t));
        sum += rho;
        out.push(step(
            k as i64,
            a + k as f64 * dt,
            a + (k + 1) as f64 * dt,
            rho,
            rho * dt,
            sum * dt,
        ));
    }
    out
}
