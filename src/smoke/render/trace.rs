//! Traces of one view ray: the renderers report each step to a [`Trace`] as a [`Step`]
//! (the arithmetic is the render's, bit for bit: a render passes [`NoTrace`], which records
//! nothing and lets the marchers skip empty space); [`TextTrace`] formats the steps as the text
//! of `smoke trace`, one line each ([`super::trace_pixel`] traces one pixel's centre ray).

use crate::smoke::scene::Sampler;
use std::fmt;

/// One recorded step of a renderer along a view ray (all values as the renderer computed
/// them, converted to f64).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// A sample of the stated march (Algorithm 13): its position, ρ, the density accumulator
    /// Σρ, the OPV's τ and the first channel's contribution ρ·J·|X − S|⁻²·e^{−Σρ − τ}.
    Stated {
        light: usize,
        step: u64,
        t: f64,
        pos: [f64; 3],
        rho: f64,
        density_acc: f64,
        occlusion: f64,
        contribution: f64,
    },
    /// A sample of the corrected march: ρ, τ_cam, τ_L and the first channel's contribution.
    Corrected {
        light: usize,
        step: u64,
        t: f64,
        pos: [f64; 3],
        rho: f64,
        tau_cam: f64,
        tau_light: f64,
        contribution: f64,
    },
    /// A piece of the view ray of the exact renderer over a sampled medium, with ∫ρ over it
    /// and the running τ_cam.
    ViewPiece {
        index: usize,
        ta: f64,
        tb: f64,
        integral: f64,
        tau_cam: f64,
    },
    /// The view ray's pieces in all.
    ViewRay {
        pieces: usize,
        t0: f64,
        t1: f64,
        sampler: Sampler,
    },
    /// A final panel of an exact in-scattering integral, in order along the ray: its t and θ
    /// ranges, ρ, τ_cam and τ_L at its midpoint, its contribution (first channel), error
    /// estimate and the running sum.
    Panel {
        light: usize,
        index: usize,
        t: (f64, f64),
        theta: (f64, f64),
        rho: f64,
        tau_cam: f64,
        tau_light: f64,
        contribution: f64,
        error: f64,
        running: f64,
    },
    /// An exact in-scattering integral (× J) over the ray inside the box: the Gaussians left
    /// after culling (`None` for a sampled medium), the light's closest approach and the
    /// number of panels.
    InScatter {
        light: usize,
        integral: f64,
        t0: f64,
        t1: f64,
        gaussians: Option<usize>,
        closest_t: f64,
        closest_distance: f64,
        panels: usize,
    },
    /// The exact surface term of one light at the hit.
    Surface {
        light: usize,
        t: f64,
        tau: f64,
        contribution: f64,
    },
}

impl fmt::Display for Step {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Step::Stated { light, step, t, pos, rho, density_acc, occlusion, contribution } => write!(
                f,
                "light {light} step {step} t {t:.6} pos {:.5} {:.5} {:.5} rho {rho:.6e} density_acc {density_acc:.6e} occlusion {occlusion:.6e} contribution {contribution:.6e}",
                pos[0], pos[1], pos[2]
            ),
            Step::Corrected { light, step, t, pos, rho, tau_cam, tau_light, contribution } => write!(
                f,
                "light {light} step {step} t {t:.6} pos {:.5} {:.5} {:.5} rho {rho:.6e} tau_cam {tau_cam:.6e} tau_light {tau_light:.6e} contribution {contribution:.6e}",
                pos[0], pos[1], pos[2]
            ),
            Step::ViewPiece { index, ta, tb, integral, tau_cam } => write!(
                f,
                "view piece {index} t [{ta:.6}, {tb:.6}] integral of rho {integral:.6e} tau_cam {tau_cam:.6e}"
            ),
            Step::ViewRay { pieces, t0, t1, sampler } => write!(
                f,
                "view ray: {pieces} pieces over t ∈ [{t0:.6}, {t1:.6}], sampler {sampler:?}"
            ),
            Step::Panel { light, index, t, theta, rho, tau_cam, tau_light, contribution, error, running } => write!(
                f,
                "light {light} panel {index} t [{:.6}, {:.6}] theta [{:.6}, {:.6}] mid rho {rho:.6e} tau_cam {tau_cam:.6e} tau_light {tau_light:.6e} contribution {contribution:.6e} error estimate {error:.3e} running {running:.6e}",
                t.0, t.1, theta.0, theta.1
            ),
            Step::InScatter { light, integral, t0, t1, gaussians, closest_t, closest_distance, panels } => match gaussians {
                Some(n) => write!(
                    f,
                    "light {light}: in-scattering {integral:.9e} × J over t ∈ [{t0:.6}, {t1:.6}], {n} Gaussians after culling, closest approach t = {closest_t:.6} at distance {closest_distance:.3e}, {panels} panels"
                ),
                None => write!(
                    f,
                    "light {light}: in-scattering {integral:.9e} × J over t ∈ [{t0:.6}, {t1:.6}], closest approach t = {closest_t:.6} at distance {closest_distance:.3e}, {panels} panels"
                ),
            },
            Step::Surface { light, t, tau, contribution } => write!(
                f,
                "light {light}: surface at t {t:.6} tau {tau:.6e} contribution {contribution:.6e}"
            ),
        }
    }
}

/// A recipient of a renderer's [`Step`]s.
pub trait Trace {
    /// Whether steps are recorded. While true the marchers march every sample (no empty-space
    /// skipping), so the trace lists every step; the radiance is the same bits either way.
    fn active(&self) -> bool {
        true
    }
    /// Records one step.
    fn record(&mut self, step: Step);
}

/// The trace of a render: records nothing, inactive.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoTrace;

impl Trace for NoTrace {
    #[inline]
    fn active(&self) -> bool {
        false
    }
    #[inline]
    fn record(&mut self, _: Step) {}
}

/// Records the steps as text, one line each (the format of `smoke trace`).
#[derive(Clone, Debug, Default)]
pub struct TextTrace {
    pub text: String,
}

impl TextTrace {
    /// Appends a free-form line.
    pub fn line(&mut self, line: impl fmt::Display) {
        use fmt::Write;
        let _ = writeln!(self.text, "{line}");
    }
}

impl Trace for TextTrace {
    fn record(&mut self, step: Step) {
        self.line(step);
    }
}

/// Records the steps in a list.
impl Trace for Vec<Step> {
    fn record(&mut self, step: Step) {
        self.push(step);
    }
}
