//! A fog integrator's options as plain optional values (the command line's flags, Python's
//! keyword arguments and a sweep's held options, each converted into this one value) and their
//! mapping onto the typed [`Integrator`] recipe.

use super::{
    Culling, Integrator, IntegratorKind, LayeredOptions, PatchSource, VerticalForm, DEFAULT_PATCH_N,
};
use crate::error::{Error, Result};
use std::path::PathBuf;

/// An integrator's options as optional plain values, the way front ends receive them (by name,
/// each optional); each integrator reads the ones it needs, [`IntegratorOptions::integrator`]
/// maps a name and these values to the typed [`Integrator`] with the documented defaults.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IntegratorOptions {
    /// The fixed-step length (world units).
    pub step: Option<f64>,
    /// Eq. 8.11's form (`stated`, `fixed`, `exact`; default `fixed`).
    pub vertical: Option<String>,
    /// Eq. 8.19's reference distance (no culling when absent).
    pub d_ref: Option<f64>,
    /// Eq. 8.19's μ (default 1).
    pub mu: Option<f64>,
    /// Slab half-height (default: the scene's `fog.slab`, else derived from γ);
    /// `inf` disables the slab.
    pub slab: Option<f64>,
    /// Early termination below this transmittance.
    pub stop_transmittance: Option<f64>,
    /// Samples per cell axis of the in-memory patch table (default 8).
    pub patch_n: Option<usize>,
    /// Read the patch table from this EXR instead of building it.
    pub patch_table: Option<PathBuf>,
    /// The sparse / non-regular threshold d_ε (default 0).
    pub d_eps: Option<f64>,
}

impl IntegratorOptions {
    /// The integrator named `name` (an [`IntegratorKind`] spelling) with these options.
    ///
    /// # Errors
    /// [`Error::Parameter`] for an unknown name, `fixed-step` without `step`, `patch_table` with
    /// `patch_n` (layered-stated); those
    /// of [`IntegratorOptions::layered`].
    pub fn integrator(&self, name: &str) -> Result<Integrator> {
        let kind: IntegratorKind = name.parse()?;
        if kind == IntegratorKind::FixedStep {
            let step = self
                .step
                .ok_or_else(|| Error::param("step", "a step length for fixed-step", "none"))?;
            return Ok(Integrator::FixedStep { step });
        }
        let layered = match kind {
            IntegratorKind::Exact | IntegratorKind::ExactLayers => LayeredOptions::default(),
            _ => self.layered()?,
        };
        let patch = match (&self.patch_table, self.patch_n) {
            (Some(_), Some(_)) if kind == IntegratorKind::LayeredStated => {
                return Err(Error::param(
                    "patch_table",
                    "either patch_table or patch_n, not both",
                    "both",
                ))
            }
            (Some(p), None) => PatchSource::File(p.clone()),
            (_, n) => PatchSource::Build(n.unwrap_or(DEFAULT_PATCH_N)),
        };
        Integrator::with_options(kind, layered, patch, self.d_eps.unwrap_or(0.0))
    }

    /// The layered traversals' options these values select.
    ///
    /// # Errors
    /// [`Error::Parameter`] for an unknown `vertical`, or `mu` without `d_ref`; those of
    /// [`Culling::new`].
    pub fn layered(&self) -> Result<LayeredOptions> {
        let vertical = VerticalForm::parse(self.vertical.as_deref().unwrap_or("fixed"))?;
        if self.mu.is_some() && self.d_ref.is_none() {
            return Err(Error::param("mu", "to be given with d_ref", "mu alone"));
        }
        let culling = Culling::optional(self.d_ref, self.mu)?;
        Ok(LayeredOptions::new(
            vertical,
            culling,
            self.slab,
            self.stop_transmittance,
        ))
    }
}
