//! Fog oracle (thesis chapters 8, 9 and 11): the model ρ = ρ^XZ·ρ^Y, scenes, the ray
//! integrators (exact references and the thesis' methods as stated) and the per-pixel colour.
//!
//! Library API, in one screen:
//! - [`Scene::load`] reads and validates a scene file ([`scene`] documents the TOML contract);
//! - [`Integrator`] names an integrator and its options, [`Integrator::build`] binds it to a
//!   scene into a [`RayIntegrator`];
//! - [`optical_depth`] integrates given rays (K values, world units), [`render`] renders the
//!   camera view and [`render_rays`] given rays, returning an [`Image`](crate::image::Image)
//!   (radiance, optical depth, transmittance).
//!
//! Each integrator states its error model in its doc comment; the exact ones ([`Exact`],
//! [`ExactLayers`]) are accurate to `1e-12·∫|ρ|ds` near the fog and
//! `64·ε·(D/h + cells crossed)·∫|ρ|ds` at distance D from the fog's origin.

pub mod basis;
pub mod expint;
pub mod integrate;
mod kernel;
pub mod layers;
pub mod model;
pub mod nonregular;
pub mod render;
pub mod scene;
pub mod sparse;
pub mod sun;
pub mod thesis;

pub use integrate::{Exact, ExactLayers, FixedStep, Ray, RayIntegrator};
pub use model::{Boundary, FogModel, Layer, Vertical, VerticalAlong};
pub use nonregular::NonRegular;
pub use render::{camera_rays, render, render_rays, shade};
pub use scene::Scene;
pub use sparse::Sparse;
pub use thesis::{Culling, Layered, PatchEval, TraceCell, TraceTerm, VerticalForm};

use crate::error::{Error, Result};
use crate::image::Image;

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
    /// [`Layered`] with exact patch integrals (`exact-patch`).
    ExactPatch(LayeredOptions),
    /// [`Layered`] with the sampled patch table (`thesis`, Algorithm 9 as stated).
    Thesis(LayeredOptions, PatchSource),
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
            "exact-patch" => Integrator::ExactPatch(LayeredOptions::parse(o)?),
            "sparse" => Integrator::Sparse(LayeredOptions::parse(o)?, o.d_eps.unwrap_or(0.0)),
            "non-regular" => {
                Integrator::NonRegular(LayeredOptions::parse(o)?, o.d_eps.unwrap_or(0.0))
            }
            "thesis" => Integrator::Thesis(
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
            Integrator::ExactPatch(o) => Box::new(Layered::new(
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
            Integrator::Thesis(o, src) => {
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

/// Optical depths `∫_0^{t_max} ρ ds` of `rays` (world units) by the chosen integrator, in input
/// order, computed in parallel (bit-identical for any thread count). The exact integrators
/// integrate the whole segment: no slab, distance or threshold culling applies to them.
pub fn optical_depth(scene: &Scene, rays: &[Ray], integrator: &Integrator) -> Result<Vec<f64>> {
    let i = integrator.build(scene)?;
    Ok(render::optical_depths(rays, i.as_ref()))
}

/// Renders the scene's camera view with the chosen integrator (see [`render::render`]);
/// `progress` is called once per finished image row.
///
/// # Errors
/// If the integrator cannot be built for the scene ([`Integrator::build`]).
pub fn render_scene(
    scene: &Scene,
    integrator: &Integrator,
    progress: crate::image::Progress<'_>,
) -> Result<Image> {
    let i = integrator.build(scene)?;
    Ok(render::render(scene, i.as_ref(), progress))
}

/// Renders given rays as a K×1 image with the chosen integrator (see [`render::render_rays`]).
pub fn render_given_rays(scene: &Scene, rays: &[Ray], integrator: &Integrator) -> Result<Image> {
    let i = integrator.build(scene)?;
    Ok(render::render_rays(scene, rays, i.as_ref()))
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
            .unwrap_or_else(|| integrate::slab_height(scene.fog.vertical.gamma, 1e-9))
    }
}
