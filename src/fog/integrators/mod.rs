//! The fog's ray integrators, one file each, and [`Integrator`], the recipe that names one with
//! its options and [`Integrator::build`]s it for a scene into a [`RayIntegrator`]:
//! - [`exact`]: [`Exact`] (the fogmap's own spline) and [`ExactLayers`] (the stored layers), to
//!   f64 rounding;
//! - [`fixed_step`]: [`FixedStep`], midpoint-rule marching (the naive baseline);
//! - [`layered`]: [`Layered`], Algorithm 9 (8.3), with exact patch integrals or the sampled
//!   patch tables;
//! - [`sparse`]: [`Sparse`], the sparse wavelet representation (9.2);
//! - [`non_regular`]: [`NonRegular`], the larger-cell traversal of 9.1.3.

pub mod exact;
pub mod fixed_step;
pub mod layered;
pub mod non_regular;
pub mod sparse;

pub use exact::{Exact, ExactLayers};
pub use fixed_step::FixedStep;
pub use layered::{Culling, Layered, PatchEval, PatchLookup, VerticalForm};
pub use non_regular::NonRegular;
pub use sparse::Sparse;

use super::clip::slab_height;
use super::ray_integrator::RayIntegrator;
use super::scene::Scene;
use crate::error::{Error, Result};

/// Options of the integrators (the CLI's flags); each integrator reads the ones it needs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IntegratorOptions {
    /// `fixed-step`: the step length (world units).
    pub step: Option<f64>,
    /// Layered integrators: the vertical form (`stated`, `fixed`, `exact`; default `fixed`).
    pub vertical: Option<String>,
    /// Layered integrators: eq. 8.19's reference distance (no culling when absent).
    pub d_ref: Option<f64>,
    /// Layered integrators: eq. 8.19's μ (default 1).
    pub mu: Option<f64>,
    /// As-stated integrators: slab half-height (default: the scene's `fog.slab`, else derived
    /// from γ with a density tolerance of 1e-9); `inf` disables the slab.
    pub slab: Option<f64>,
    /// Layered integrators: early termination below this transmittance.
    pub stop_transmittance: Option<f64>,
    /// `thesis`: samples per cell axis of the patch table built in memory (default 8).
    pub patch_n: Option<usize>,
    /// `thesis`: read the patch table from this EXR (`brume patch table` output or a GPU
    /// pipeline's own) instead of building it.
    pub patch_table: Option<std::path::PathBuf>,
    /// `sparse`: coefficients with |C| > d_ε are rendered (default 0).
    pub d_eps: Option<f64>,
}

/// Options of the layered traversal.
#[derive(Clone, Debug, PartialEq)]
pub struct LayeredOptions {
    pub vertical: VerticalForm,
    pub culling: Option<Culling>,
    pub slab: Option<f64>,
    pub stop_transmittance: Option<f64>,
}

/// Which integrator, with its options (as `--integrator NAME` and its flags select).
#[derive(Clone, Debug, PartialEq)]
pub enum Integrator {
    /// [`Exact`]: the fogmap's own spline, exactly.
    Exact,
    /// [`ExactLayers`]: the stored pyramid layers, exactly.
    ExactLayers,
    /// [`FixedStep`] with the given step length (world units).
    FixedStep { step: f64 },
    /// [`Layered`] with exact patch integrals (`exact-patch`): Algorithm 9 with the sampled
    /// table's approximation removed (corrected; with [`VerticalForm::Exact`] and no culling or
    /// slab it is exact).
    LayeredCorrected(LayeredOptions),
    /// [`Layered`] with the sampled patch table (`thesis`): Algorithm 9 as stated.
    LayeredStated(LayeredOptions, PatchSource),
    /// [`Sparse`] (9.2) with threshold d_ε.
    Sparse(LayeredOptions, f64),
    /// [`NonRegular`] (9.1.3) with threshold d_ε, over the scene's `fog.levels`.
    NonRegular(LayeredOptions, f64),
}

/// Where the `thesis` integrator's patch table comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum PatchSource {
    /// Built in memory with `n` samples per cell axis.
    Build(usize),
    /// Read from an EXR file.
    File(std::path::PathBuf),
}

/// The integrator names `parse` accepts.
pub const INTEGRATOR_NAMES: &str =
    "exact, exact-layers, fixed-step, exact-patch, thesis, sparse, non-regular";

impl Integrator {
    /// Parses a name with its options.
    pub fn parse(name: &str, o: &IntegratorOptions) -> Result<Integrator> {
        Ok(match name {
            "exact" => Integrator::Exact,
            "exact-layers" => Integrator::ExactLayers,
            "fixed-step" => Integrator::FixedStep {
                step: o.step.ok_or_else(|| {
                    Error::param("step", "a step length for fixed-step (--step)", "none")
                })?,
            },
            "exact-patch" => Integrator::LayeredCorrected(LayeredOptions::parse(o)?),
            "sparse" => Integrator::Sparse(LayeredOptions::parse(o)?, o.d_eps.unwrap_or(0.0)),
            "non-regular" => {
                Integrator::NonRegular(LayeredOptions::parse(o)?, o.d_eps.unwrap_or(0.0))
            }
            "thesis" => Integrator::LayeredStated(
                LayeredOptions::parse(o)?,
                match (&o.patch_table, o.patch_n) {
                    (Some(_), Some(_)) => {
                        return Err(Error::param(
                            "patch-table",
                            "either --patch-table or --patch-n, not both",
                            "both",
                        ))
                    }
                    (Some(p), None) => PatchSource::File(p.clone()),
                    (None, n) => PatchSource::Build(n.unwrap_or(8)),
                },
            ),
            _ => {
                return Err(Error::param(
                    "integrator",
                    format!("one of {INTEGRATOR_NAMES}"),
                    name,
                ))
            }
        })
    }

    /// Binds the integrator to a scene.
    pub fn build<'a>(&self, scene: &'a Scene) -> Result<Box<dyn RayIntegrator + 'a>> {
        Ok(match self {
            Integrator::Exact => Box::new(Exact::new(&scene.fog)),
            Integrator::ExactLayers => Box::new(ExactLayers::new(&scene.fog)),
            Integrator::FixedStep { step } => {
                Box::new(FixedStep::new(&scene.fog, *step, scene.slab)?)
            }
            Integrator::LayeredCorrected(o) => Box::new(Layered::new(
                &scene.fog,
                PatchEval::Exact,
                o.vertical,
                o.culling,
                o.slab_for(scene),
                o.stop_transmittance,
            )?),
            Integrator::Sparse(o, d_eps) => Box::new(Sparse::new(
                &scene.fog,
                *d_eps,
                o.vertical,
                o.slab_for(scene),
            )?),
            Integrator::NonRegular(o, d_eps) => Box::new(NonRegular::new(
                &scene.fog,
                scene.fog.levels,
                *d_eps,
                o.vertical,
                o.slab_for(scene),
            )?),
            Integrator::LayeredStated(o, src) => {
                let bs = crate::bspline::BSpline::new(scene.fog.order)?;
                let table = match src {
                    PatchSource::Build(n) => crate::patch::PatchTable::build(&bs, *n)?,
                    PatchSource::File(p) => crate::patch::PatchTable::read_exr(p, &bs)?,
                };
                Box::new(Layered::new(
                    &scene.fog,
                    PatchEval::Table(std::sync::Arc::new(table)),
                    o.vertical,
                    o.culling,
                    o.slab_for(scene),
                    o.stop_transmittance,
                )?)
            }
        })
    }
}

impl LayeredOptions {
    /// From the CLI-level options.
    pub fn parse(o: &IntegratorOptions) -> Result<LayeredOptions> {
        let vertical = VerticalForm::parse(o.vertical.as_deref().unwrap_or("fixed"))?;
        let culling = match o.d_ref {
            Some(d) => Some(Culling::new(d, o.mu.unwrap_or(1.0))?),
            None if o.mu.is_some() => {
                return Err(Error::param(
                    "mu",
                    "to be given with d_ref (--d-ref)",
                    "mu alone",
                ))
            }
            None => None,
        };
        Ok(LayeredOptions {
            vertical,
            culling,
            slab: o.slab,
            stop_transmittance: o.stop_transmittance,
        })
    }

    /// The slab half-height for a scene: the option, the scene's `fog.slab`, or derived from γ
    /// with a density tolerance of 1e-9.
    pub fn slab_for(&self, scene: &Scene) -> f64 {
        self.slab
            .or(scene.slab)
            .unwrap_or_else(|| slab_height(scene.fog.vertical.gamma, 1e-9))
    }
}
