//! `--integrator NAME` and the fog integrator's options as flags (`brume fog optical-depth`,
//! `render`, `trace`), converted once into the library's [`IntegratorOptions`].

use super::flag::with_flag;
use brume::fog::{Integrator, IntegratorOptions};
use std::path::PathBuf;

/// `--integrator NAME` and its options.
#[derive(clap::Args, Debug, Clone)]
pub struct IntegratorArgs {
    /// exact | exact-layers | fixed-step | exact-patch | thesis | sparse | non-regular
    #[arg(long, default_value = "exact")]
    pub integrator: String,
    /// fixed-step: step length in world units.
    #[arg(long, allow_hyphen_values = true)]
    pub step: Option<f64>,
    /// Layered integrators: eq. 8.11 form, stated | fixed | exact (default fixed).
    #[arg(long)]
    pub vertical: Option<String>,
    /// Layered integrators: eq. 8.19 reference distance d_ref (no culling when absent).
    #[arg(long, allow_hyphen_values = true)]
    pub d_ref: Option<f64>,
    /// Layered integrators: eq. 8.19 μ in [0, 1] (default 1).
    #[arg(long, allow_hyphen_values = true)]
    pub mu: Option<f64>,
    /// As-stated integrators: slab half-height around fog_y (default: the scene's fog.slab,
    /// else derived from γ and a density tolerance of 1e-9); inf disables it.
    #[arg(long, allow_hyphen_values = true)]
    pub slab: Option<f64>,
    /// Layered integrators: early termination below this transmittance (only for provably
    /// non-negative integrands).
    #[arg(long, allow_hyphen_values = true)]
    pub stop_transmittance: Option<f64>,
    /// thesis: samples per cell axis of the in-memory patch table (default 8).
    #[arg(long)]
    pub patch_n: Option<usize>,
    /// thesis: use this patch table EXR (brume patch table output, or a GPU pipeline's own).
    #[arg(long)]
    pub patch_table: Option<PathBuf>,
    /// sparse, non-regular: the threshold d_ε on coefficients (default 0).
    #[arg(long, allow_hyphen_values = true)]
    pub d_eps: Option<f64>,
}

impl IntegratorArgs {
    /// The integrator; a refused option is named by its flag too.
    pub fn build(&self) -> anyhow::Result<Integrator> {
        self.options()
            .integrator(&self.integrator)
            .map_err(with_flag)
    }

    /// The options as a shard's fingerprint keys, one per flag.
    pub fn keys(&self, k: brume::shard::Fingerprint) -> brume::shard::Fingerprint {
        k.with("option.integrator", &self.integrator)
            .with_debug("option.step", &self.step)
            .with_debug("option.vertical", &self.vertical)
            .with_debug("option.d_ref", &self.d_ref)
            .with_debug("option.mu", &self.mu)
            .with_debug("option.slab", &self.slab)
            .with_debug("option.stop_transmittance", &self.stop_transmittance)
            .with_debug("option.patch_n", &self.patch_n)
            .with_debug("option.patch_table", &self.patch_table)
            .with_debug("option.d_eps", &self.d_eps)
    }

    /// The options as the library's value, converted here once.
    pub fn options(&self) -> IntegratorOptions {
        IntegratorOptions {
            step: self.step,
            vertical: self.vertical.clone(),
            d_ref: self.d_ref,
            mu: self.mu,
            slab: self.slab,
            stop_transmittance: self.stop_transmittance,
            patch_n: self.patch_n,
            patch_table: self.patch_table.clone(),
            d_eps: self.d_eps,
        }
    }
}
