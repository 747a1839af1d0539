//! Fog sweeps: one accuracy knob of a layered or marching integrator against the exact
//! integral of the fogmap's spline, over the camera rays.
//!
//! Error: [`crate::oracle::rel_rms`] of the optical depths against [`Integrator::Exact`]'s.
//! Timed: the per-ray integration only ([`crate::fog::render::optical_depths`]); building the
//! integrator (e.g. the patch table) and re-decomposing the fogmap are precomputation.

use super::domain::{integer, number_where, positive};
use super::plot::SweepPoint;
use super::timing::timed;
use crate::error::{Error, Result};
use crate::fog::{Integrator, IntegratorOptions, Ray, Scene};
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

/// Largest patch-table n a sweep accepts, swept or held fixed (the table has (n²·support)²
/// texels).
pub const MAX_PATCH_N: usize = 256;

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

    /// Sweep value `s` (as given) of this knob, checked against the knob's domain: `patch-n` an
    /// integer in 1..=[`MAX_PATCH_N`]; `mu` a number in [0, 1] (eq. 8.19); `margin` an integer
    /// in 0..=[`crate::fog::scene::MAX_MARGIN`]; `d-eps` a finite threshold ≥ 0; `d-ref` and
    /// `step` positive finite numbers.
    ///
    /// # Errors
    /// [`Error::Parameter`] (`values`) naming the knob and `s`.
    pub fn value(self, s: &str) -> Result<f64> {
        let knob = self.name();
        match self {
            FogKnob::PatchN => integer(knob, s, 1, MAX_PATCH_N).map(|n| n as f64),
            FogKnob::Mu => number_where(knob, s, "numbers in [0, 1]", |v| (0.0..=1.0).contains(&v)),
            FogKnob::Margin => integer(knob, s, 0, crate::fog::scene::MAX_MARGIN).map(|n| n as f64),
            FogKnob::DEps => number_where(knob, s, "finite thresholds ≥ 0", |v| {
                v >= 0.0 && v.is_finite()
            }),
            FogKnob::DRef | FogKnob::Step => positive(knob, s),
        }
    }

    /// Every value of `labels` ([`FogKnob::value`]), checked before any work.
    ///
    /// # Errors
    /// Those of [`FogKnob::value`], for the first value refused.
    pub fn values(self, labels: &[String]) -> Result<Vec<f64>> {
        labels.iter().map(|s| self.value(s)).collect()
    }
}

/// A fog sweep: the knob, the integrator it runs ([`FogKnob::method`]) and the options held
/// fixed (eq. 8.19's d_ref and μ, the patch table's n; the others at their defaults, the
/// vertical form fixed).
#[derive(Clone, Debug)]
pub struct FogSweep<'a> {
    pub knob: FogKnob,
    pub method: &'a str,
    pub options: IntegratorOptions,
}

impl<'a> FogSweep<'a> {
    /// The sweep of `knob` by `method` with `options` held fixed, checked: `d_ref` is required
    /// for the `mu` knob, and `d_ref` and `mu` apply to the `mu` and `d-ref` knobs only;
    /// `patch_n` is in 1..=[`MAX_PATCH_N`], with the `thesis` method, and is not the swept knob;
    /// no other option is held.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the option refused.
    pub fn new(knob: FogKnob, method: &'a str, options: IntegratorOptions) -> Result<Self> {
        let o = &options;
        let held = [
            ("step", o.step.is_some()),
            ("vertical", o.vertical.is_some()),
            ("slab", o.slab.is_some()),
            ("stop_transmittance", o.stop_transmittance.is_some()),
            ("patch_table", o.patch_table.is_some()),
            ("d_eps", o.d_eps.is_some()),
        ];
        if let Some((name, _)) = held.into_iter().find(|&(_, given)| given) {
            return Err(Error::param(
                name,
                "none: a fog sweep holds only d_ref, mu and patch_n fixed",
                "a value",
            ));
        }
        let culled = matches!(knob, FogKnob::Mu | FogKnob::DRef);
        if knob == FogKnob::Mu && o.d_ref.is_none() {
            return Err(Error::param(
                "d_ref",
                "a fixed d_ref for knob mu (eq. 8.19 culls level l beyond d_ref·μ^l)",
                "none",
            ));
        }
        if !culled {
            if let Some((name, v)) = [("d_ref", o.d_ref), ("mu", o.mu)]
                .into_iter()
                .find_map(|(n, v)| v.map(|v| (n, v)))
            {
                return Err(Error::param(
                    name,
                    "none: d_ref and mu apply to the mu and d-ref knobs",
                    format!("{v} with knob {}", knob.name()),
                ));
            }
        }
        if let Some(n) = o.patch_n {
            if knob == FogKnob::PatchN {
                return Err(Error::param(
                    "patch_n",
                    "none while sweeping patch-n (the sweep's values set it)",
                    n,
                ));
            }
            if n == 0 || n > MAX_PATCH_N || method != "thesis" {
                return Err(Error::param(
                    "patch_n",
                    format!("an integer in 1..={MAX_PATCH_N}, with the thesis method"),
                    format!("{n} with method {method}"),
                ));
            }
        }
        Ok(FogSweep {
            knob,
            method,
            options,
        })
    }
}

impl FogSweep<'_> {
    /// The integrator at knob value `v` (`margin`: the integrator on the re-decomposed scene of
    /// [`FogSweep::scene_at`]): the held options with the knob's own set to `v`, mapped by
    /// [`IntegratorOptions::integrator`] (vertical form fixed).
    ///
    /// # Errors
    /// Those of [`IntegratorOptions::integrator`] for the method and these options.
    pub fn integrator(&self, v: f64) -> Result<Integrator> {
        let mut o = self.options.clone();
        match self.knob {
            FogKnob::Step => o.step = Some(v),
            FogKnob::Margin => {}
            FogKnob::DEps => o.d_eps = Some(v),
            FogKnob::PatchN => o.patch_n = Some(v as usize),
            FogKnob::Mu => o.mu = Some(v),
            FogKnob::DRef => o.d_ref = Some(v),
        }
        o.integrator(self.method)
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
                self.options.d_ref.unwrap_or(0.0)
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
                self.options.mu.unwrap_or(1.0)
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

    #[test]
    fn values_are_checked_against_each_knob_domain() {
        let v = |k: FogKnob, s: &str| k.value(s).map_err(|e| e.to_string());
        assert_eq!(v(FogKnob::PatchN, " 16"), Ok(16.0));
        assert!(v(FogKnob::PatchN, "0")
            .unwrap_err()
            .contains("knob patch-n"));
        assert!(v(FogKnob::Mu, "1.5").unwrap_err().contains("[0, 1]"));
        assert_eq!(v(FogKnob::Margin, "0"), Ok(0.0));
        assert!(v(FogKnob::Margin, "-1").unwrap_err().contains("`-1`"));
        assert!(v(FogKnob::DEps, "-0.5").unwrap_err().contains("≥ 0"));
        assert!(v(FogKnob::Step, "inf").unwrap_err().contains("positive"));
        let e = FogKnob::DRef
            .values(&["1".into(), "abc".into()])
            .unwrap_err();
        assert!(
            matches!(&e, Error::Parameter { name, .. } if name == "values"),
            "{e}"
        );
    }

    #[test]
    fn held_options_are_checked_and_the_integrators_are_the_knobs() {
        let opts = |d_ref, mu, patch_n| IntegratorOptions {
            d_ref,
            mu,
            patch_n,
            ..Default::default()
        };
        let name = |r: Result<FogSweep>| match r {
            Err(Error::Parameter { name, .. }) => name,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            name(FogSweep::new(FogKnob::Mu, "thesis", opts(None, None, None))),
            "d_ref"
        );
        assert_eq!(
            name(FogSweep::new(
                FogKnob::Step,
                "fixed-step",
                opts(None, Some(0.5), None)
            )),
            "mu"
        );
        assert_eq!(
            name(FogSweep::new(
                FogKnob::PatchN,
                "thesis",
                opts(None, None, Some(4))
            )),
            "patch_n"
        );
        assert_eq!(
            name(FogSweep::new(
                FogKnob::DEps,
                "sparse",
                opts(None, None, Some(4))
            )),
            "patch_n"
        );
        let slab = IntegratorOptions {
            slab: Some(1.0),
            ..Default::default()
        };
        assert_eq!(
            name(FogSweep::new(FogKnob::Step, "fixed-step", slab)),
            "slab"
        );

        // each knob's integrator: the method with the value set, vertical form fixed
        use crate::fog::{Culling, LayeredOptions, PatchSource, VerticalForm, DEFAULT_PATCH_N};
        let layered =
            |c: Option<Culling>| LayeredOptions::new(VerticalForm::Corrected, c, None, None);
        let sweep = |k, m, o| FogSweep::new(k, m, o).unwrap();
        let s = sweep(FogKnob::Step, "fixed-step", opts(None, None, None));
        assert_eq!(
            s.integrator(0.25).unwrap(),
            Integrator::FixedStep { step: 0.25 }
        );
        let s = sweep(FogKnob::PatchN, "thesis", opts(None, None, None));
        assert_eq!(
            s.integrator(4.0).unwrap(),
            Integrator::LayeredStated(layered(None), PatchSource::Build(4))
        );
        let s = sweep(FogKnob::Mu, "exact-patch", opts(Some(8.0), None, None));
        assert_eq!(
            s.integrator(0.5).unwrap(),
            Integrator::LayeredCorrected(layered(Some(Culling::new(8.0, 0.5).unwrap())))
        );
        let s = sweep(FogKnob::DRef, "thesis", opts(None, Some(0.5), Some(4)));
        assert_eq!(
            s.integrator(2.0).unwrap(),
            Integrator::LayeredStated(
                layered(Some(Culling::new(2.0, 0.5).unwrap())),
                PatchSource::Build(4)
            )
        );
        let s = sweep(FogKnob::DEps, "non-regular", opts(None, None, None));
        assert_eq!(
            s.integrator(0.125).unwrap(),
            Integrator::NonRegular(layered(None), 0.125)
        );
        let s = sweep(FogKnob::Margin, "exact-layers", opts(None, None, None));
        assert_eq!(s.integrator(3.0).unwrap(), Integrator::ExactLayers);
        let s = sweep(FogKnob::Margin, "thesis", opts(None, None, None));
        assert_eq!(
            s.integrator(3.0).unwrap(),
            Integrator::LayeredStated(layered(None), PatchSource::Build(DEFAULT_PATCH_N))
        );
    }
}
