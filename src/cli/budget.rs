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
    /// Smoke: the port's EV and OPV storage format (`f16` or `f32`); without it the budget
    /// covers both.
    #[arg(long, value_parser = ["f16", "f32"])]
    pub volumes: Option<String>,
    /// Smoke: how the port's 16-bit stores round (`nearest` even, or `toward-zero`, as
    /// `textureStore` to r16float does on Mesa's lavapipe); without it the budget covers both.
    #[arg(long, value_parser = ["nearest", "toward-zero"])]
    pub store16: Option<String>,
    /// Smoke render: the texture unit's trilinear filter weights (`exact`, or `8bit` fixed
    /// point); without it the budget covers both.
    #[arg(long, value_parser = ["exact", "8bit"])]
    pub filter: Option<String>,
    /// Smoke OPV: K×3 world points (.npy, the `smoke optical-depth` contract); the budget is
    /// then for the OPV's optical depth to `--light` at the cell containing each point, shape [K].
    #[arg(long)]
    pub points: Option<PathBuf>,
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
    let rays = brume::fog::camera_rays(&scene)?;
    pb.set_length(1 + brume::oracle::budget::THESIS_FOG_RUNS.len() as u64);
    let (reference, runs) =
        brume::oracle::budget::thesis_fog_runs(&scene, &rays, &mut || pb.inc(1))
            .context("emulated runs of the thesis integrator")?;
    Ok((vec![rays.len()], reference, runs))
}

/// The smoke device a port declares with `--volumes`, `--store16` and `--filter`.
fn smoke_device(a: &Args) -> anyhow::Result<brume::oracle::budget::SmokeDevice> {
    use brume::real::Rounding;
    let volumes = a.volumes.as_deref().map(Dtype::parse).transpose()?;
    let store16 = match a.store16.as_deref() {
        None => None,
        Some("nearest") => Some(Rounding::NearestEven),
        Some("toward-zero") => Some(Rounding::TowardZero),
        Some(other) => anyhow::bail!("--store16: expected nearest or toward-zero, got {other}"),
    };
    let filter = a
        .filter
        .as_deref()
        .map(brume::smoke::sampler::FilterWeights::parse)
        .transpose()?;
    let d = brume::oracle::budget::SmokeDevice {
        volumes,
        store16,
        filter,
    };
    d.validate()?;
    Ok(d)
}

/// `--points`: a K×3 array of finite world points.
fn smoke_points(p: &std::path::Path) -> anyhow::Result<Vec<glam::DVec3>> {
    let pts = brume::io::read_npy(p)?;
    if pts.ndim() != 2 || pts.shape[1] != 3 {
        anyhow::bail!(
            "{}: expected a K×3 array of world points, got shape {:?}",
            p.display(),
            pts.shape
        );
    }
    if pts.shape[0] == 0 {
        anyhow::bail!(
            "{}: expected at least one point (K ≥ 1), got K = 0",
            p.display()
        );
    }
    brume::io::check_finite(&p.display().to_string(), &pts.shape, &pts.data)?;
    Ok(pts
        .data
        .chunks(3)
        .map(|c| glam::DVec3::new(c[0], c[1], c[2]))
        .collect())
}

fn smoke(a: &Args, pb: &ProgressBar) -> anyhow::Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    use brume::oracle::budget::{opv_run_list, opv_runs_for, render_run_list, render_runs_for};
    let scene = brume::smoke::Scene::load(&a.scene)?;
    let device = smoke_device(a)?;
    if a.quantity == "render" {
        if let Some(p) = &a.points {
            anyhow::bail!(
                "--points {}: points are budgeted for --quantity opv (the OPV's optical depths), not for the render",
                p.display()
            );
        }
        pb.set_length(1 + render_run_list(&scene, &device).len() as u64);
        return Ok(render_runs_for(&scene, &device, &mut || pb.inc(1))?);
    }
    if a.filter.is_some() {
        anyhow::bail!("--filter applies to --quantity render (the OPV budget samples no texture)");
    }
    let points = a.points.as_deref().map(smoke_points).transpose()?;
    pb.set_length(1 + opv_run_list(&device).len() as u64);
    Ok(
        opv_runs_for(&scene, a.light, &device, points.as_deref(), &mut || {
            pb.inc(1)
        })
        .with_context(|| match &a.points {
            Some(p) => format!("--points {}", p.display()),
            None => "OPV budget".into(),
        })?,
    )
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
    let b = measure(&reference, &shape, &runs, a.safety)?;
    std::fs::create_dir_all(&a.out).with_context(|| a.out.display().to_string())?;
    write_npy(&a.out.join("budget.npy"), &shape, &b.map, Dtype::F64)?;
    let map_max = b
        .map
        .iter()
        .cloned()
        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
    use brume::oracle::budget as lib;
    let (quantity, arithmetic) = if kind == "fog" {
        (lib::THESIS_FOG_QUANTITY, lib::THESIS_FOG_ARITHMETIC)
    } else if a.quantity == "render" {
        (lib::RENDER_QUANTITY, lib::RENDER_ARITHMETIC)
    } else if a.points.is_some() {
        (lib::OPV_POINTS_QUANTITY, lib::OPV_ARITHMETIC)
    } else {
        (lib::OPV_QUANTITY, lib::OPV_ARITHMETIC)
    };
    write_json(
        &a.out.join("budget.json"),
        &brume::io::provenance::Provenance::new(&[&a.scene]).attach(&Summary {
            schema_version: 1,
            scene: &a.scene,
            kind,
            quantity,
            shape: &shape,
            arithmetic,
            budget: &b,
            map_max,
        })?,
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
