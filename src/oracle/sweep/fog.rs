//! Fog sweeps: one accuracy knob of a layered or marching integrator against the exact
//! integral of the fogmap's spline, over the camera rays.
//!
//! Error: [`crate::oracle::rel_rms`] of the optical depths against [`Integrator::Exact`]'s.
//! Timed: the per-ray integration only ([`crate::fog::render::optical_depths`]); building the
//! integrator (e.g. the patch table) and re-decomposing the fogmap are precomputation.

use super::plot::SweepPoint;
use super::timing::timed;
use crate::error::{Error, Result};
use crate::fog::{
    Culling, Integrator, IntegratorKind, LayeredOptions, PatchSource, Ray, Scene, VerticalForm,
    DEFAULT_PATCH_N,
};
use crate::oracle::rel_rms;

/// A fog knob: what a sweep value sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FogKnob {
    /// `patch-n`: samples per cell axis n of the `thesis` integrator's patch table (eq. 8.11's
    /// sampled table), vertical form fixed.
    PatchN,
    /// `mu`: eq. 8.19's level factor μ, culling level l beyond d_ref·μ^l (d_ref held fixed).
    Mu,
    /// `d-ref`: eq. 8.19's reference distance d_ref (μ held fixed, default 1).
    DRef,
    /// `step`: the step length of the fixed-step march.
    Step,
    /// `margin`: the zero-extension margin K of the decomposition (zero boundary, levels ≥ 1).
    Margin,
    /// `d-eps`: the coefficient threshold d_ε of the sparse (9.2) and non-regular (9.1.3)
    /// integrators, |C| > d_ε kept.
    DEps,
}

/// The fog knobs' names, as listed in errors.
pub const FOG_KNOBS: &str = "patch-n, mu, d-ref, step, margin, d-eps";

impl FogKnob {
    /// Every knob, in [`FOG_KNOBS`] order.
    pub const ALL: [FogKnob; 6] = [
        FogKnob::PatchN,
        FogKnob::Mu,
        FogKnob::DRef,
        FogKnob::Step,
        FogKnob::Margin,
        FogKnob::DEps,
    ];

    /// The knob's name (`patch-n`, `mu`, `d-ref`, `step`, `margin`, `d-eps`).
    pub fn name(self) -> &'static str {
        match self {
            FogKnob::PatchN => "patch-n",
            FogKnob::Mu => "mu",
            FogKnob::DRef => "d-ref",
            FogKnob::Step => "step",
            FogKnob::Margin => "margin",
            FogKnob::DEps => "d-eps",
        }
    }

    /// The knob named `s`, if any.
    pub fn from_name(s: &str) -> Option<FogKnob> {
        FogKnob::ALL.into_iter().find(|k| k.name() == s)
    }

    /// The integrator a sweep of this knob runs, given the requested one (`None`: the knob's
    /// default): `fixed-step` for `step`; `thesis` for `patch-n`; `thesis` (default) or
    /// `exact-patch` for `mu` and `d-ref`; `thesis` (default), `exact-patch` or `exact-layers`
    /// for `margin`; `sparse` (default) or `non-regular` for `d-eps`. `None` when the requested
    /// integrator does not apply to the knob.
    pub fn method(self, requested: Option<&str>) -> Option<&'static str> {
        Some(match (self, requested) {
            (FogKnob::Step, None | Some("fixed-step")) => "fixed-step",
            (FogKnob::PatchN, None | Some("thesis")) => "thesis",
            (FogKnob::Mu | FogKnob::DRef, None | Some("thesis")) => "thesis",
            (FogKnob::Mu | FogKnob::DRef, Some("exact-patch")) => "exact-patch",
            (FogKnob::Margin, None | Some("thesis")) => "thesis",
            (FogKnob::Margin, Some("exact-patch")) => "exact-patch",
            (FogKnob::Margin, Some("exact-layers")) => "exact-layers",
            (FogKnob::DEps, None | Some("sparse")) => "sparse",
            (FogKnob::DEps, Some("non-regular")) => "non-regular",
            _ => return None,
        })
    }
}

/// A fog sweep: the knob, the integrator it runs ([`FogKnob::method`]) and the options held
/// fixed (eq. 8.19's d_ref and μ, the patch table's n).
#[derive(Clone, Debug)]
pub struct FogSweep<'a> {
    pub knob: FogKnob,
    pub method: &'a str,
    pub d_ref: Option<f64>,
    pub mu: Option<f64>,
    pub patch_n: Option<usize>,
}

impl FogSweep<'_> {
    /// The integrator at knob value `v` (`margin`: the integrator on the re-decomposed scene of
    /// [`FogSweep::scene_at`]).
    ///
    /// # Errors
    /// [`Error::Parameter`] for a method that is not an integrator name ([`IntegratorKind`]) or is
    /// `fixed-step` outside the `step` knob; those of [`Culling::optional`].
    pub fn integrator(&self, v: f64) -> Result<Integrator> {
        let layered = |d_ref, mu| -> Result<LayeredOptions> {
            let culling = Culling::optional(d_ref, mu)?;
            Ok(LayeredOptions::new(
                VerticalForm::Corrected,
                culling,
                None,
                None,
            ))
        };
        let patch = PatchSource::Build(self.patch_n.unwrap_or(DEFAULT_PATCH_N));
        let with = |d_ref, mu, d_eps| -> Result<Integrator> {
            let kind = self.method.parse::<IntegratorKind>()?;
            Integrator::with_options(kind, layered(d_ref, mu)?, patch.clone(), d_eps)
        };
        Ok(match self.knob {
            FogKnob::Step => Integrator::FixedStep { step: v },
            FogKnob::Margin => with(self.d_ref, self.mu, 0.0)?,
            FogKnob::DEps => with(self.d_ref, self.mu, v)?,
            FogKnob::PatchN => Integrator::LayeredStated(
                layered(self.d_ref, self.mu)?,
                PatchSource::Build(v as usize),
            ),
            FogKnob::Mu => with(self.d_ref, Some(v), 0.0)?,
            FogKnob::DRef => with(Some(v), self.mu, 0.0)?,
        })
    }

    /// The scene at knob value `v`: for `margin` the fogmap re-decomposed with margin `v` (same
    /// levels) and the decomposition's residual; `None` for the other knobs (the scene as is).
    ///
    /// # Errors
    /// Those of [`crate::fog::layers::decompose`].
    pub fn scene_at(&self, scene: &Scene, v: f64) -> Result<Option<(Scene, Option<f64>)>> {
        if self.knob != FogKnob::Margin {
            return Ok(None);
        }
        let mut c = scene.clone();
        c.fog.margin = v as usize;
        let r = crate::fog::layers::decompose(&mut c.fog, scene.fog.levels)?;
        Ok(Some((c, r)))
    }

    /// What the sweep runs, in words, for `scene` (its decomposition levels).
    pub fn description(&self, scene: &Scene) -> String {
        let method = self.method;
        match self.knob {
            FogKnob::Step => "fixed-step march (FixedStep), slab as the scene states".to_string(),
            FogKnob::PatchN => "thesis (Algorithm 9, sampled patch table of n samples per cell \
                                axis, vertical form fixed)"
                .to_string(),
            FogKnob::Mu => format!(
                "{method}, eq. 8.19 culling with d_ref = {}",
                self.d_ref.unwrap_or(0.0)
            ),
            FogKnob::Margin => format!(
                "{method} on the {}-level zero-mode decomposition with margin K (vertical form \
                 fixed, no culling)",
                scene.fog.levels
            ),
            FogKnob::DEps => format!(
                "{method} (thesis {}), coefficients |C| > d_ε kept, vertical form fixed",
                if method == "sparse" { "9.2" } else { "9.1.3" }
            ),
            FogKnob::DRef => format!(
                "{method}, eq. 8.19 culling with μ = {}",
                self.mu.unwrap_or(1.0)
            ),
        }
    }

    /// Runs the sweep: for each value (`labels[i]` naming `values[i]`) the integrator is built
    /// and run `repeats` times over `rays` (median time kept), its error measured against
    /// `reference` (the exact optical depths of `rays`). `progress(Some(label))` is called
    /// before each value and `progress(None)` after each timed run; `notes` receives the
    /// margin decompositions' residuals.
    ///
    /// # Errors
    /// Those of [`FogSweep::integrator`], [`FogSweep::scene_at`] and the integrator's build,
    /// prefixed with the knob and the value's label.
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        &self,
        scene: &Scene,
        rays: &[Ray],
        reference: &[f64],
        values: &[f64],
        labels: &[String],
        repeats: usize,
        notes: &mut Vec<String>,
        progress: &dyn Fn(Option<&str>),
    ) -> Result<Vec<SweepPoint>> {
        let knob = self.knob.name();
        let mut points = Vec::with_capacity(values.len());
        for (s, &v) in labels.iter().zip(values) {
            // the margin knob re-decomposes the fogmap (not timed: it is precomputation)
            let margin_scene = self.scene_at(scene, v).map_err(|e| {
                Error::Unsupported(format!("margin = {s}: cannot decompose the fogmap: {e}"))
            })?;
            let sc = match &margin_scene {
                Some((c, r)) => {
                    if let Some(r) = r {
                        notes.push(format!(
                            "margin {}: decomposition residual r = {r:.3e}",
                            s.trim()
                        ));
                    }
                    c
                }
                None => scene,
            };
            let integ = self.integrator(v)?;
            progress(Some(s));
            let built = integ
                .build(sc)
                .map_err(|e| Error::Unsupported(format!("{knob} = {s}: {e}")))?;
            let (tau, secs) = timed(repeats, &mut || progress(None), || {
                Ok(crate::fog::render::optical_depths(rays, built.as_ref()))
            })?;
            points.push(SweepPoint {
                value: v,
                seconds: secs,
                error: rel_rms(&tau, reference),
            });
        }
        Ok(points)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knob_names_round_trip_and_methods_follow_the_table() {
        let listed: Vec<&str> = FOG_KNOBS.split(", ").collect();
        for (k, name) in FogKnob::ALL.into_iter().zip(listed) {
            assert_eq!(k.name(), name);
            assert_eq!(FogKnob::from_name(name), Some(k));
        }
        assert_eq!(FogKnob::from_name("levels"), None);
        assert_eq!(FogKnob::DEps.method(None), Some("sparse"));
        assert_eq!(
            FogKnob::Margin.method(Some("exact-layers")),
            Some("exact-layers")
        );
        assert_eq!(FogKnob::Step.method(Some("thesis")), None);
        assert_eq!(FogKnob::PatchN.method(Some("exact-patch")), None);
    }
}
