//! Smoke sweeps: one accuracy knob of the optical depth to light 0 or of the render.
//!
//! - optical-depth knobs (`ev-resolution`, `opv-resolution`, `cutoff`, `storage`): τ to light 0
//!   at the cell centres of the scene's own OPV resolution (fixed whatever the knob), against
//!   `exact` (closed-form erf through the continuous RBF medium; points whose exact segment is
//!   blocked by a mesh, τ* = +∞, are left out) or `dda` (the exact 3D DDA through the scene's
//!   own f64 EV); timed: the whole pipeline (injection, voxelisation, propagation, reads);
//! - the render knob `step`: linear RGB of every pixel against the exact single-scattering
//!   renderer (eq. 12.6); timed: the whole render.
//!
//! Error everywhere: [`crate::oracle::rel_rms`].

use super::domain::{integer, number_where, one_of, positive, refused};
use super::plot::SweepPoint;
use super::timing::timed;
use crate::error::Result;
use crate::oracle::budget::{flat_rgb, stored_optical_depths};
use crate::oracle::rel_rms;
use crate::real::Dtype;
use crate::smoke::optical_depth::OpticalDepthMethod;
use crate::smoke::render::{render_scene, RenderMethod};
use crate::smoke::scene::{MAX_CELLS, MAX_SIDE};
use crate::smoke::{optical_depths, Layout, Propagation, Scene};
use glam::DVec3;

/// A smoke knob: what a sweep value sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SmokeKnob {
    /// `ev-resolution`: the extinction volume's cubic side N.
    EvResolution,
    /// `opv-resolution`: the occlusion propagation volume's cubic side N.
    OpvResolution,
    /// `cutoff`: the injection's density cut-off (`inject_tolerance`).
    Cutoff,
    /// `storage`: the EV and OPV storage precision, as bits (16, 32, 64; [`storage_dtype`]).
    Storage,
    /// `step`: the render's march step.
    Step,
}

/// The smoke knobs' names, as listed in errors.
pub const SMOKE_KNOBS: &str = "ev-resolution, opv-resolution, cutoff, storage, step";

impl SmokeKnob {
    /// Every knob, in [`SMOKE_KNOBS`] order.
    pub const ALL: [SmokeKnob; 5] = [
        SmokeKnob::EvResolution,
        SmokeKnob::OpvResolution,
        SmokeKnob::Cutoff,
        SmokeKnob::Storage,
        SmokeKnob::Step,
    ];

    /// The knob's name.
    pub fn name(self) -> &'static str {
        match self {
            SmokeKnob::EvResolution => "ev-resolution",
            SmokeKnob::OpvResolution => "opv-resolution",
            SmokeKnob::Cutoff => "cutoff",
            SmokeKnob::Storage => "storage",
            SmokeKnob::Step => "step",
        }
    }

    /// The knob named `s`, if any.
    pub fn from_name(s: &str) -> Option<SmokeKnob> {
        SmokeKnob::ALL.into_iter().find(|k| k.name() == s)
    }

    /// Whether the knob changes the injected extinction volume (so it needs an RBF medium and
    /// the `exact` reference).
    pub fn changes_ev(self) -> bool {
        matches!(self, SmokeKnob::EvResolution | SmokeKnob::Cutoff)
    }

    /// Sweep value `s` (as given) of this knob, checked against the knob's domain: the
    /// resolutions a cubic side N in 1..=[`MAX_SIDE`] with N³ ≤ [`MAX_CELLS`] cells; `cutoff` a
    /// finite density ≥ 0; `storage` `f16`, `f32` or `f64` (as bits, [`storage_dtype`]); `step`
    /// a positive finite number.
    ///
    /// # Errors
    /// [`crate::Error::Parameter`] (`values`) naming the knob and `s`.
    pub fn value(self, s: &str) -> Result<f64> {
        let knob = self.name();
        match self {
            SmokeKnob::EvResolution | SmokeKnob::OpvResolution => {
                let n = integer(knob, s, 1, MAX_SIDE)?;
                if (n as u128).pow(3) > MAX_CELLS as u128 {
                    return Err(refused(
                        knob,
                        &format!("a cubic side N with N³ ≤ {MAX_CELLS} cells"),
                        s,
                    ));
                }
                Ok(n as f64)
            }
            SmokeKnob::Cutoff => number_where(knob, s, "finite densities ≥ 0", |v| {
                v >= 0.0 && v.is_finite()
            }),
            SmokeKnob::Storage => one_of(
                knob,
                s,
                "f16, f32 or f64",
                &[("f16", 16.0), ("f32", 32.0), ("f64", 64.0)],
            ),
            SmokeKnob::Step => positive(knob, s),
        }
    }

    /// Every value of `labels` ([`SmokeKnob::value`]), checked before any work.
    ///
    /// # Errors
    /// Those of [`SmokeKnob::value`], for the first value refused.
    pub fn values(self, labels: &[String]) -> Result<Vec<f64>> {
        labels.iter().map(|s| self.value(s)).collect()
    }
}

/// The storage precision of `storage` knob value `bits` (16 → f16, 32 → f32, otherwise f64).
pub fn storage_dtype(bits: f64) -> Dtype {
    match bits as u32 {
        16 => Dtype::F16,
        32 => Dtype::F32,
        _ => Dtype::F64,
    }
}

/// The render sweep's reference: the exact single-scattering render (eq. 12.6), flat.
///
/// # Errors
/// Those of [`render_scene`].
pub fn render_reference(scene: &Scene) -> Result<Vec<f64>> {
    Ok(flat_rgb(&render_scene(
        scene,
        Layout::Xyz,
        RenderMethod::Exact,
        1,
    )?))
}

/// Runs the render `step` sweep with `method` (stated or corrected): for each value the scene's
/// step is set and the render run `repeats` times (median time kept), its error measured
/// against `reference` ([`render_reference`]). `progress(Some(label))` before each value,
/// `progress(None)` after each timed run.
///
/// # Errors
/// Those of [`render_scene`].
pub fn render_sweep(
    scene: &Scene,
    method: RenderMethod,
    reference: &[f64],
    values: &[f64],
    labels: &[String],
    repeats: usize,
    progress: &dyn Fn(Option<&str>),
) -> Result<Vec<SweepPoint>> {
    let mut points = Vec::with_capacity(values.len());
    for (s, &v) in labels.iter().zip(values) {
        let mut sc = scene.clone();
        sc.step = v;
        progress(Some(s));
        let (img, secs) = timed(repeats, &mut || progress(None), || {
            render_scene(&sc, Layout::Xyz, method, 1)
        })?;
        points.push(SweepPoint {
            value: v,
            seconds: secs,
            error: rel_rms(&flat_rgb(&img), reference),
        });
    }
    Ok(points)
}

/// The optical-depth sweep's points and reference: τ to light 0 at the cell centres of the
/// scene's OPV by `reference` (`exact` or `dda`, [`optical_depths`]).
///
/// # Errors
/// Those of [`optical_depths`].
pub fn depth_reference(scene: &Scene, reference: &str) -> Result<(Vec<DVec3>, Vec<f64>)> {
    let pts = scene
        .volume
        .grid(scene.volume.occlusion_resolution, 0.0)
        .cell_centers();
    let tau = optical_depths(
        scene,
        Layout::Xyz,
        &pts,
        0,
        OpticalDepthMethod::parse(reference)?,
    )?;
    Ok((pts, tau))
}

/// Runs an optical-depth sweep of `knob` with the propagation `method` at `points`: for each value the knob is set and τ to light 0 computed
/// `repeats` times (median time kept); the error is measured over the points where `keep` is
/// set, against `reference_kept` (the reference at those points). `progress(Some(label))`
/// before each value, `progress(None)` after each timed run.
///
/// # Errors
/// Those of [`optical_depths`] and [`stored_optical_depths`].
#[allow(clippy::too_many_arguments)]
pub fn depth_sweep(
    scene: &Scene,
    points: &[DVec3],
    keep: &[bool],
    reference_kept: &[f64],
    knob: SmokeKnob,
    method: Propagation,
    values: &[f64],
    labels: &[String],
    repeats: usize,
    progress: &dyn Fn(Option<&str>),
) -> Result<Vec<SweepPoint>> {
    let pick = |v: &[f64]| -> Vec<f64> {
        v.iter()
            .zip(keep)
            .filter(|(_, &k)| k)
            .map(|(&x, _)| x)
            .collect()
    };
    let mut out = Vec::with_capacity(values.len());
    for (s, &v) in labels.iter().zip(values) {
        let mut sc = scene.clone();
        progress(Some(s));
        let (tau, secs) = match knob {
            SmokeKnob::Storage => {
                let dt = storage_dtype(v);
                timed(repeats, &mut || progress(None), || {
                    stored_optical_depths(&sc, points, 0, method, dt)
                })?
            }
            _ => {
                match knob {
                    SmokeKnob::EvResolution => sc.volume.extinction_resolution = [v as usize; 3],
                    SmokeKnob::OpvResolution => sc.volume.occlusion_resolution = [v as usize; 3],
                    _ => sc.inject_tolerance = v,
                }
                timed(repeats, &mut || progress(None), || {
                    optical_depths(
                        &sc,
                        Layout::Xyz,
                        points,
                        0,
                        OpticalDepthMethod::Propagated(method),
                    )
                })?
            }
        };
        out.push(SweepPoint {
            value: v,
            seconds: secs,
            error: rel_rms(&pick(&tau), reference_kept),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knob_names_round_trip_and_storage_bits_map_to_dtypes() {
        let listed: Vec<&str> = SMOKE_KNOBS.split(", ").collect();
        for (k, name) in SmokeKnob::ALL.into_iter().zip(listed) {
            assert_eq!(k.name(), name);
            assert_eq!(SmokeKnob::from_name(name), Some(k));
        }
        assert_eq!(storage_dtype(16.0), Dtype::F16);
        assert_eq!(storage_dtype(32.0), Dtype::F32);
        assert_eq!(storage_dtype(64.0), Dtype::F64);
    }
}
