//! Smoke (thesis ch. 12): a medium of Gaussian RBFs and voxelised meshes, lit by point lights
//! through an occlusion propagation volume, rendered by single scattering.
//!
//! The pipeline in thesis order (12.3.1), stage by stage, each in its own module, with the
//! stages' library entry points (re-exported here):
//!
//! | stage | thesis | module | entry point |
//! | --- | --- | --- | --- |
//! | scene | — | [`scene`] (the TOML contract), [`model`] (eq. 12.1–12.7: RBFs, lights, closed-form integrals) | [`Scene::load`] |
//! | 1. inject | 12.3.2, Alg. 10 | [`inject`](mod@inject) | [`medium_volume`] |
//! | 1. voxelise | 12.3.3 | [`mesh`] (OBJ, checks, teapot), [`voxelise`] | [`extinction_volume`] |
//! | 2. EV | 12.3.1 | [`extinction`] | [`ExtinctionVolume`], [`light_extinction`] |
//! | 3. propagate | 12.3.4, eq. 12.8–12.9, Alg. 11–12 | [`propagate`](mod@propagate) (the recipe [`Propagator`], its wavefront pass and multi-light driver), [`occlusion`] (a scene's lights) | [`Propagator::volumes`] over [`SceneLights`], [`occlusion_volume`] |
//! | optical depths | eq. 12.4 | [`optical_depth`], [`grid_medium`], [`occlusion`] | [`optical_depths`] |
//! | 4. render | 12.3.5, eq. 12.6, 12.10–12.12, Alg. 13 | [`render`] (one file per renderer), [`texture_sampler`] | [`render::render_scene`], [`render::RenderMethod::build`] |
//! | files | — | [`store`] (volumes and RGBA textures on disk, their manifests) | [`store::write_volume`], [`read_volume`] |
//!
//! [`pipeline`] re-runs only the stages a scene edit invalidates. Geometry (ray–box,
//! triangles, the triangle grid) lives in [`crate::geometry`]; numerics (erf differences,
//! Gauss–Kronrod) in [`crate::num`].
//!
//! Naming (the project's rule: **Stated** = the thesis' formula as written, **Corrected** = the
//! thesis' method with its errata fixed, **Exact** = to f64 rounding), per family:
//!
//! | family | Stated | Corrected | Exact | CLI names |
//! | --- | --- | --- | --- | --- |
//! | render ([`render::RenderMethod`]) | `Stated` | `Corrected` | `Exact` | `stated`, `corrected`, `exact` |
//! | propagation ([`Propagation`]) | `Stated` (flag-aware reading), `StatedLiteral` (Alg. 12 literally) | `Corrected` | — (the DDA, [`optical_depth::dda`]) | `opv`, `opv-literal`, `corrected` |
//! | optical depth ([`OpticalDepthMethod`]) | `Propagated(Stated / StatedLiteral)` | `Propagated(Corrected)` | `Dda` (of the EV), `Exact` (of the medium) | `opv`, `opv-literal`, `corrected`, `dda`, `exact` |
//! | voxelisation ([`voxelise::Mode`]) | `Slices` (three slice rasterisations, 12.3.3) | — | `Conservative` (exact triangle–box overlap) | `slices`, `conservative` |
//! | injection ([`inject`](mod@inject)) | [`inject::inject_stated`] (Alg. 10 as printed) | the fixed plane scan [`inject::inject`] | [`inject::inject_dense`] (no cut-off) | — ([`InjectMode`] `point` / `average` picks the sampling) |
//!
//! Conventions (a contract): volumes are [`Grid3`](crate::grid::Grid3)s over the scene's box, C-order
//! `[ix, iy, iz]`, half-open cells `[min + i·h, min + (i+1)·h)` with centres at
//! `min + (i + ½)·h`; the medium is truncated to the box (0 outside); optical depths are ∫ρ ds
//! in world units; scattering is isotropic with albedo 1 (eq. 12.5).

pub mod extinction;
pub mod grid_medium;
pub mod inject;
pub mod mesh;
pub mod model;
pub mod occlusion;
pub mod optical_depth;
pub mod pipeline;
pub mod propagate;
pub mod render;
pub mod scene;
pub mod store;
mod teapot_data;
pub mod texture_sampler;
pub mod voxelise;

pub use inject::{inject, Injection};
pub use model::{Light, Rbf};
pub use optical_depth::OpticalDepthMethod;
pub use propagate::{
    propagate_pingpong, Lights, Propagated, Propagation, Propagator, Schedule, Storage,
};
pub use scene::{InjectMode, Sampler, Scene};

pub use extinction::{
    extinction_volume, extinction_volume_with, light_extinction, light_extinction_into,
    light_independent, medium_volume, ExtinctionVolume,
};
pub use occlusion::{occlusion_volume, optical_depths, EvDevice, SceneLights};
pub use store::{read_volume, Layout};
