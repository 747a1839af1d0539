//! Fog oracle (thesis chapters 8, 9 and 11): the model ρ = ρ^XZ·ρ^Y, scenes, the ray
//! integrators (exact references and the thesis' methods as stated) and the per-pixel colour.
//!
//! Library API, in one screen:
//! - [`Scene::load`] reads and validates a scene file ([`scene`] documents the TOML contract);
//! - [`Integrator`] names an integrator and its options, [`Integrator::build`] binds it to a
//!   scene into a [`RayIntegrator`];
//! - [`optical_depth`] integrates given rays (K values, world units), [`render`] renders the
//!   camera view and [`render_rays`] given rays, returning an [`Image`] (radiance, optical
//!   depth, transmittance).
//!
//! Each integrator states its error model in its doc comment; the exact ones ([`Exact`],
//! [`ExactLayers`]) are accurate to `1e-12·∫|ρ|ds` near the fog and
//! `64·ε·(D/h + cells crossed)·∫|ρ|ds` at distance D from the fog's origin.

pub mod basis;
pub mod expint;
pub mod integrate;
pub mod layers;
pub mod model;
pub mod render;
pub mod scene;

pub use integrate::{Exact, ExactLayers, FixedStep, Ray, RayIntegrator};
pub use model::{Boundary, FogModel, Layer, Vertical};
pub use render::{camera_rays, render, render_rays, shade, Image};
pub use scene::Scene;

use crate::error::{Error, Result};

/// Options of the integrators (the CLI's flags); each integrator reads the ones it needs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IntegratorOptions {
    /// `fixed-step`: the step length (world units).
    pub step: Option<f64>,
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
}

/// The integrator names `parse` accepts.
pub const INTEGRATOR_NAMES: &str = "exact, exact-layers, fixed-step";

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
            Integrator::Exact => Box::new(Exact { model: &scene.fog }),
            Integrator::ExactLayers => Box::new(ExactLayers { model: &scene.fog }),
            Integrator::FixedStep { step } => {
                Box::new(FixedStep::new(&scene.fog, *step, scene.slab)?)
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

/// Renders the scene's camera view with the chosen integrator (see [`render::render`]).
pub fn render_scene(scene: &Scene, integrator: &Integrator) -> Result<Image> {
    let i = integrator.build(scene)?;
    Ok(render::render(scene, i.as_ref()))
}

/// Renders given rays as a K×1 image with the chosen integrator (see [`render::render_rays`]).
pub fn render_given_rays(scene: &Scene, rays: &[Ray], integrator: &Integrator) -> Result<Image> {
    let i = integrator.build(scene)?;
    Ok(render::render_rays(scene, rays, i.as_ref()))
}
