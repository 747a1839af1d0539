//! The fog's ray integrators, one file each, and [`Integrator`], the recipe that names one with
//! its options and [`Integrator::build`]s it for a scene into a [`RayIntegrator`]:
//! - [`exact`]: [`Exact`] (the fogmap's own spline, or the stored layers), to f64 rounding;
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

pub use exact::Exact;
pub use fixed_step::FixedStep;
pub use layered::{Culling, Layered, PatchEval, PatchLookup};
pub use non_regular::NonRegular;
pub use sparse::Sparse;

use super::clip::slab_height;
use super::model::VerticalForm;
use super::ray_integrator::RayIntegrator;
use super::scene::Scene;
use crate::error::{Error, Result};

/// Options of the layered traversals ([`Layered`], [`Sparse`], [`NonRegular`]).
///
/// [`LayeredOptions::default`] is eq. 8.11's corrected vertical form, no culling, the scene's
/// slab and no early stop.
#[derive(Clone, Debug, PartialEq)]
pub struct LayeredOptions {
    /// Eq. 8.11's vertical factor.
    pub vertical: VerticalForm,
    /// Eq. 8.19's detail culling (none when absent).
    pub culling: Option<Culling>,
    /// The slab half-height around fog_y (default: [`LayeredOptions::slab_for`]); `inf`
    /// disables the slab.
    pub slab: Option<f64>,
    /// Early termination below this transmittance (8.3.4).
    pub stop_transmittance: Option<f64>,
}

impl Default for LayeredOptions {
    fn default() -> Self {
        LayeredOptions::new(VerticalForm::Corrected, None, None, None)
    }
}

/// Which integrator, with its options: the recipe that [`Integrator::build`] binds to a scene.
///
/// Stated / corrected / exact: [`Integrator::LayeredStated`] is Algorithm 9 as stated (with
/// [`VerticalForm::Stated`], literally), [`Integrator::LayeredCorrected`] the same method with
/// exact patch integrals, [`Integrator::Exact`] and [`Integrator::ExactLayers`] exact to f64
/// rounding.
#[derive(Clone, Debug, PartialEq)]
pub enum Integrator {
    /// [`Exact::new`]: the fogmap's own spline, exactly.
    Exact,
    /// [`Exact::layers`]: the stored pyramid layers, exactly.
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
///
/// [`PatchSource::default`] builds it with [`DEFAULT_PATCH_N`] samples per cell axis.
#[derive(Clone, Debug, PartialEq)]
pub enum PatchSource {
    /// Built in memory with `n` samples per cell axis.
    Build(usize),
    /// Read from an EXR file.
    File(std::path::PathBuf),
}

/// The patch table's default samples per cell axis.
pub const DEFAULT_PATCH_N: usize = 8;

impl Default for PatchSource {
    fn default() -> Self {
        PatchSource::Build(DEFAULT_PATCH_N)
    }
}

/// The integrators by name, without their options ([`Integrator::kind`]); parsed from and
/// printed as the names of [`INTEGRATOR_NAMES`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorKind {
    /// `exact`: [`Integrator::Exact`].
    Exact,
    /// `exact-layers`: [`Integrator::ExactLayers`].
    ExactLayers,
    /// `fixed-step`: [`Integrator::FixedStep`].
    FixedStep,
    /// `exact-patch`: [`Integrator::LayeredCorrected`].
    LayeredCorrected,
    /// `thesis`: [`Integrator::LayeredStated`].
    LayeredStated,
    /// `sparse`: [`Integrator::Sparse`].
    Sparse,
    /// `non-regular`: [`Integrator::NonRegular`].
    NonRegular,
}

/// The integrator names, in [`IntegratorKind::ALL`] order, as listed in errors.
pub const INTEGRATOR_NAMES: &str =
    "exact, exact-layers, fixed-step, exact-patch, thesis, sparse, non-regular";

impl IntegratorKind {
    /// Every kind, in [`INTEGRATOR_NAMES`] order.
    pub const ALL: [IntegratorKind; 7] = [
        IntegratorKind::Exact,
        IntegratorKind::ExactLayers,
        IntegratorKind::FixedStep,
        IntegratorKind::LayeredCorrected,
        IntegratorKind::LayeredStated,
        IntegratorKind::Sparse,
        IntegratorKind::NonRegular,
    ];

    /// The kind's name (`exact`, `exact-layers`, `fixed-step`, `exact-patch`, `thesis`,
    /// `sparse`, `non-regular`).
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Exact => "exact",
            IntegratorKind::ExactLayers => "exact-layers",
            IntegratorKind::FixedStep => "fixed-step",
            IntegratorKind::LayeredCorrected => "exact-patch",
            IntegratorKind::LayeredStated => "thesis",
            IntegratorKind::Sparse => "sparse",
            IntegratorKind::NonRegular => "non-regular",
        }
    }
}

impl std::str::FromStr for IntegratorKind {
    type Err = Error;

    /// # Errors
    /// [`Error::Parameter`] (`integrator`) for a name not in [`INTEGRATOR_NAMES`].
    fn from_str(name: &str) -> Result<IntegratorKind> {
        IntegratorKind::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| Error::param("integrator", format!("one of {INTEGRATOR_NAMES}"), name))
    }
}

impl Integrator {
    /// [`Integrator::FixedStep`] with step length `step` (world units).
    ///
    /// # Errors
    /// [`Error::Parameter`] (`step`) unless `step` is positive and finite.
    pub fn fixed_step(step: f64) -> Result<Integrator> {
        if !(step > 0.0 && step.is_finite()) {
            return Err(Error::param("step", "a positive finite length", step));
        }
        Ok(Integrator::FixedStep { step })
    }

    /// The integrator of `kind` with the layered traversals' options `layered`, the `thesis`
    /// patch table's source `patch` and the sparse / non-regular threshold `d_eps`; each kind
    /// takes the options it reads and ignores the others.
    ///
    /// # Errors
    /// [`Error::Parameter`] (`step`) for [`IntegratorKind::FixedStep`], which has no default step
    /// (see [`Integrator::fixed_step`]).
    pub fn with_options(
        kind: IntegratorKind,
        layered: LayeredOptions,
        patch: PatchSource,
        d_eps: f64,
    ) -> Result<Integrator> {
        Ok(match kind {
            IntegratorKind::Exact => Integrator::Exact,
            IntegratorKind::ExactLayers => Integrator::ExactLayers,
            IntegratorKind::FixedStep => {
                return Err(Error::param(
                    "step",
                    "a step length for fixed-step (Integrator::fixed_step)",
                    "none",
                ))
            }
            IntegratorKind::LayeredCorrected => Integrator::LayeredCorrected(layered),
            IntegratorKind::LayeredStated => Integrator::LayeredStated(layered, patch),
            IntegratorKind::Sparse => Integrator::Sparse(layered, d_eps),
            IntegratorKind::NonRegular => Integrator::NonRegular(layered, d_eps),
        })
    }

    /// The integrator of `kind` with default options ([`LayeredOptions::default`],
    /// [`PatchSource::default`], d_ε = 0).
    ///
    /// # Errors
    /// As [`Integrator::with_options`]: [`IntegratorKind::FixedStep`] needs a step.
    pub fn with_defaults(kind: IntegratorKind) -> Result<Integrator> {
        Integrator::with_options(kind, LayeredOptions::default(), PatchSource::default(), 0.0)
    }

    /// Which integrator this is, without its options.
    pub fn kind(&self) -> IntegratorKind {
        match self {
            Integrator::Exact => IntegratorKind::Exact,
            Integrator::ExactLayers => IntegratorKind::ExactLayers,
            Integrator::FixedStep { .. } => IntegratorKind::FixedStep,
            Integrator::LayeredCorrected(_) => IntegratorKind::LayeredCorrected,
            Integrator::LayeredStated(..) => IntegratorKind::LayeredStated,
            Integrator::Sparse(..) => IntegratorKind::Sparse,
            Integrator::NonRegular(..) => IntegratorKind::NonRegular,
        }
    }

    /// The integrator's name ([`IntegratorKind::name`]).
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// Binds the integrator to a scene.
    ///
    /// # Errors
    /// Those of the integrator's constructor ([`FixedStep::new`], [`Layered::new`],
    /// [`Sparse::new`], [`NonRegular::new`]) and, for [`Integrator::LayeredStated`], of the
    /// scene's B-spline and the patch table's build or read.
    pub fn build<'a>(&self, scene: &'a Scene) -> Result<Box<dyn RayIntegrator + 'a>> {
        Ok(match self {
            Integrator::Exact => Box::new(Exact::new(&scene.fog)),
            Integrator::ExactLayers => Box::new(Exact::layers(&scene.fog)),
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
    /// The options from their parts (validated when the integrator is built: the slab by
    /// [`Layered::new`] and its siblings, the culling by [`Culling::new`]).
    pub fn new(
        vertical: VerticalForm,
        culling: Option<Culling>,
        slab: Option<f64>,
        stop_transmittance: Option<f64>,
    ) -> LayeredOptions {
        LayeredOptions {
            vertical,
            culling,
            slab,
            stop_transmittance,
        }
    }

    /// The slab half-height for a scene: the option, the scene's `fog.slab`, or derived from γ
    /// with a density tolerance of 1e-9.
    pub fn slab_for(&self, scene: &Scene) -> f64 {
        self.slab
            .or(scene.slab)
            .unwrap_or_else(|| slab_height(scene.fog.vertical.gamma, 1e-9))
    }
}
