//! `brume budget SCENE`: the error a faithful GPU implementation of the as-stated method should
//! expect, measured by emulation against the f64 run of the same method, as a per-element
//! tolerance map for `brume diff --budget`.
//!
//! The runs are the library's ([`brume::oracle::budget`]): fog scenes
//! [`brume::oracle::budget::thesis_fog_runs`] (the `thesis` integrator, Algorithm 9, over the
//! camera's rays); smoke scenes [`brume::oracle::budget::opv_runs`] (one light's occlusion
//! volume at every OPV cell) or, with `--quantity render`,
//! [`brume::oracle::budget::render_runs`] (the stated render's radiance at every pixel). This
//! file picks the list, shows progress, and writes and prints the budget. The JSON's
//! `arithmetic` says which runs the budget covers.

use super::global::Global;
use anyhow::Context;
use brume::io::{write_json, write_npy, Dtype};
use brume::oracle::budget::{measure, EmulatedRun};
use indicatif::ProgressBar;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A fog scene (with a [fog] table) or a smoke scene (with a [volume] table).
    pub scene: PathBuf,
    /// Output folder: budget.npy (the per-element tolerance map) and budget.json (summary).
    #[arg(long, default_value = "brume-budget")]
    pub out: PathBuf,
    /// Factor applied to the worst emulated error at each element.
    #[arg(long, default_value_t = 2.0)]
    pub safety: f64,
    /// Smoke: the light whose occlusion volume is budgeted.
    #[arg(long, default_value_t = 0)]
    pub light: usize,
    /// Smoke: what is budgeted — `opv` (one light's occlusion volume at every OPV cell) or
    /// `render` (the stated render's linear radiance, [height, width, 3], all lights).
    #[arg(long, default_value = "opv", value_parser = ["opv", "render"])]
    pub quantity: String,
}

#[derive(serde::Serialize)]
struct Summary<'a> {
    schema_version: u32,
    scene: &'a std::path::Path,
    kind: &'static str,
    quantity: &'static str,
    shape: &'a [usize],
    arithmetic: &'static str,
    budget: &'a brume::oracle::budget::Budget,
    map_max: Option<f64>,
}

fn fog(a: &Args, pb: &ProgressBar) -> anyhow::Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    let scene = brume::fog::Scene::load(&a.scene)?;
    let rays = brume::fog::camera_rays(&scene);
    pb.set_length(1 + brume::oracle::budget::THESIS_FOG_RUNS.len() as u64);
    let (reference, runs) =
        brume::oracle::budget::thesis_fog_runs(&scene, &rays, &mut || pb.inc(1))
            .context("emulated runs of the thesis integrator")?;
    Ok((vec![rays.len()], reference, runs))
}

fn smoke(a: &Args, pb: &ProgressBar) -> anyhow::Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    use brume::oracle::budget::{
        opv_runs, render_emulations, render_runs, OPV_ARITHMETIC_RUNS, OPV_STORAGE_RUNS,
    };
    let scene = brume::smoke::Scene::load(&a.scene)?;
    if a.quantity == "render" {
        pb.set_length(1 + render_emulations(&scene).len() as u64);
        return Ok(render_runs(&scene, &mut || pb.inc(1))?);
    }
    pb.set_length(1 + (OPV_STORAGE_RUNS.len() + OPV_ARITHMETIC_RUNS.len()) as u64);
    Ok(opv_runs(&scene, a.light, &mut || pb.inc(1))?)
}

pub fn run(a: Args, g: Global) -> anyhow::Result<u8> {
    if !(a.safety >= 1.0 && a.safety.is_finite()) {
        anyhow::bail!("--safety must be a finite number ≥ 1, got {}", a.safety);
    }
    let kind = super::sweep::scene_kind(&a.scene)?;
    let pb = super::progress::bar(g, 1, &format!("budget: emulated runs of the {kind} scene"));
    let (shape, reference, runs) = if kind == "fog" {
        fog(&a, &pb)?
    } else {
        smoke(&a, &pb)?
    };
    pb.finish_and_clear();
    let b = measure(&reference, &shape, &runs, a.safety);
    std::fs::create_dir_all(&a.out).with_context(|| a.out.display().to_string())?;
    write_npy(&a.out.join("budget.npy"), &shape, &b.map, Dtype::F64)?;
    let map_max = b
        .map
        .iter()
        .cloned()
        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
    let (quantity, arithmetic) = if kind == "fog" {
        (
            "optical depth of each camera ray (row-major pixels), thesis integrator",
            "runs `f32 …`: the traversal (Algorithm 9) in emulated f32 (brume::real::Gpu32, IEEE \
             round to nearest, FMA fused with one rounding, fast exp/rcp/division within the \
             vendors' documented ulp bounds), the DDA's cell choice and the texel snapping in \
             f64; the storage-only runs: f64 arithmetic",
        )
    } else if a.quantity == "render" {
        (
            "linear radiance R, G, B of the stated render (Algorithm 13) at each pixel centre \
             ([height, width, 3]), all lights, EV point-sampled",
            "runs `… march`: the march (sample positions, fetches, density accumulation, exp, \
             1/r², light/surface/ambient terms) in emulated f32 (brume::real::Gpu32, IEEE round \
             to nearest, FMA fused with one rounding, fast exp/rcp/division within the vendors' \
             documented ulp bounds), the choice of samples, the G-buffer and Phong in f64; the \
             other runs march in f64: EV and OPV stored in f32 or f16, the occlusion sweep in \
             emulated f32 with/without FMA, 8-bit fixed-point trilinear filter weights (only \
             for a trilinear scene: NVIDIA's 9-bit fixed point with 8 fractional bits), and \
             those combined; the runs `f16 + … sweep and march` / `… fast march` are the \
             thesis' configuration (f16 textures, 8-bit weights, everything in f32 + FMA)",
        )
    } else {
        (
            "optical depth to the light at each OPV cell ([nx, ny, nz]), flag-aware as-stated OPV",
            "runs `f32 arithmetic`, `f32 + FMA`, `f32 + FMA + fast division` and `f32 + FMA + f16 EV and OPV`: the sweep in \
             emulated f32 (brume::real::Gpu32, IEEE round to nearest, FMA fused with one \
             rounding, IEEE or fast division); the storage runs: f64 arithmetic",
        )
    };
    write_json(
        &a.out.join("budget.json"),
        &Summary {
            schema_version: 1,
            scene: &a.scene,
            kind,
            quantity,
            shape: &shape,
            arithmetic,
            budget: &b,
            map_max,
        },
    )?;
    if !g.quiet {
        println!(
            "budget for {} ({kind}): {quantity}; safety ×{}",
            a.scene.display(),
            a.safety
        );
        let w = b
            .runs
            .iter()
            .map(|r| r.0.chars().count())
            .fold(12, usize::max);
        println!(
            "{:<w$} {:>12} {:>12} {:>12} {:>10}",
            "emulated run", "max |Δ|", "rms", "rel_l2", "max ulps"
        );
        for (name, m) in &b.runs {
            let f = |v: Option<f64>| v.map_or("—".into(), |x| format!("{x:.3e}"));
            println!(
                "{name:<w$} {:>12} {:>12} {:>12} {:>10}",
                f(m.max_abs),
                f(m.rms),
                f(m.rel_l2),
                m.max_ulps_f32
            );
        }
        println!(
            "relative floor {:.3e} (the largest rel_l2 above)",
            b.rel_floor
        );
        println!(
            "tolerance map: {} (max {:.3e}); use `brume diff GPU.npy REF.npy --budget` with it",
            a.out.join("budget.npy").display(),
            map_max.unwrap_or(0.0)
        );
    }
    Ok(0)
}
