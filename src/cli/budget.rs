//! `brume budget SCENE`: the error a faithful GPU implementation of the as-stated method should
//! expect, measured by emulation against the f64 run of the same method, as a per-element
//! tolerance map for `brume diff --budget`.
//!
//! The runs are the library's ([`brume::oracle::budget`]): fog scenes
//! [`brume::oracle::budget::fog_port_runs`] (the `thesis` integrator, Algorithm 9, over the
//! camera's rays or `--rays`, with the port's options and declared storage); smoke scenes [`brume::oracle::budget::opv_runs`] (one light's occlusion
//! volume at every OPV cell) or, with `--quantity render`,
//! [`brume::oracle::budget::render_runs`] (the stated render's radiance at every pixel). This
//! file picks the list, shows progress, and writes and prints the budget. The JSON's
//! `arithmetic` says which runs the budget covers.

use super::flag::with_flag;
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
    #[arg(allow_hyphen_values = true, long, default_value_t = 2.0)]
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
    #[command(flatten)]
    pub fog: FogArgs,
}

/// Fog: the rays and the port's declared options and storage.
#[derive(clap::Args, Debug, Default)]
pub struct FogArgs {
    /// Fog: budget these rays (a K×7 .npy, the `brume fog optical-depth --rays` contract;
    /// the budget's shape is [K]) instead of the camera's.
    #[arg(long)]
    pub rays: Option<PathBuf>,
    /// Fog: the storage of the port's patch table, f16 | f32 (with --coefficients; without
    /// both, every storage is budgeted).
    #[arg(long)]
    pub table: Option<String>,
    /// Fog: the storage of the port's coefficient textures, f16 | f32 | f64 (with --table).
    #[arg(long)]
    pub coefficients: Option<String>,
    /// Fog: eq. 8.19 reference distance d_ref of the port's culling (none when absent).
    #[arg(long, allow_hyphen_values = true)]
    pub d_ref: Option<f64>,
    /// Fog: eq. 8.19 μ in [0, 1] (default 1).
    #[arg(long, allow_hyphen_values = true)]
    pub mu: Option<f64>,
    /// Fog: slab half-height around fog_y (default: the scene's fog.slab, else derived from γ
    /// and a density tolerance of 1e-9); inf disables it.
    #[arg(long, allow_hyphen_values = true)]
    pub slab: Option<f64>,
    /// Fog: samples per cell axis of the port's patch table (default 8).
    #[arg(long)]
    pub patch_n: Option<usize>,
}

impl FogArgs {
    fn any(&self) -> bool {
        self.rays.is_some()
            || self.table.is_some()
            || self.coefficients.is_some()
            || self.d_ref.is_some()
            || self.mu.is_some()
            || self.slab.is_some()
            || self.patch_n.is_some()
    }

    /// The port these flags describe (the `thesis` integrator's options, parsed as `brume fog`
    /// parses them, and the declared storage).
    fn port(&self) -> anyhow::Result<brume::oracle::budget::FogPort> {
        use brume::oracle::budget::{FogPort, FogStorage};
        let opts = brume::fog::IntegratorOptions {
            d_ref: self.d_ref,
            mu: self.mu,
            slab: self.slab,
            patch_n: self.patch_n,
            ..Default::default()
        };
        let integ = opts.integrator("thesis").map_err(with_flag)?;
        let mut port = FogPort::thesis()?;
        match integ {
            brume::fog::Integrator::LayeredStated(options, brume::fog::PatchSource::Build(n)) => {
                port.options = options;
                port.patch_n = n;
            }
            other => anyhow::bail!("unexpected integrator for the fog budget: {other:?}"),
        }
        port.storage = match (&self.table, &self.coefficients) {
            (None, None) => None,
            (Some(t), Some(c)) => {
                let table = Dtype::parse(t).context("--table")?;
                if table == Dtype::F64 {
                    anyhow::bail!(
                        "--table: the patch table is stored as f16 or f32 (its texels are f32 \
                         values), got f64"
                    );
                }
                let coefficients = Dtype::parse(c).context("--coefficients")?;
                Some(FogStorage {
                    table,
                    coefficients,
                })
            }
            (Some(_), None) => anyhow::bail!(
                "--table declares the port's storage together with --coefficients; \
                 --coefficients is missing"
            ),
            (None, Some(_)) => anyhow::bail!(
                "--coefficients declares the port's storage together with --table; --table is \
                 missing"
            ),
        };
        Ok(port)
    }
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

/// The fog runs; for a declared storage also the walk-end floor of the map (`floor`).
fn fog(
    a: &Args,
    pb: &ProgressBar,
    floor: &mut Option<Vec<f64>>,
) -> anyhow::Result<(Vec<usize>, Vec<f64>, Vec<EmulatedRun>)> {
    let port = a.fog.port()?;
    let scene = brume::fog::Scene::load(&a.scene)?;
    let rays = match &a.fog.rays {
        Some(p) => {
            let arr = brume::io::read_npy(p).with_context(|| format!("--rays {}", p.display()))?;
            brume::fog::Ray::from_rows(&arr.shape, &arr.data)
                .with_context(|| format!("--rays: reading rays from {}", p.display()))?
        }
        None => brume::fog::camera_rays(&scene)?,
    };
    if rays.is_empty() {
        anyhow::bail!("--rays: the file holds no rays (K = 0)");
    }
    pb.set_length(1 + port.runs().len() as u64);
    let (reference, runs) =
        brume::oracle::budget::fog_port_runs(&scene, &rays, &port, &mut || pb.inc(1))
            .context("emulated runs of the thesis integrator")?;
    if port.storage.is_some() {
        *floor = Some(brume::oracle::budget::fog_walk_end_floor(
            &scene, &rays, &port,
        )?);
    }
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
        .map(brume::smoke::texture_sampler::FilterWeights::parse)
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
    brume::oracle::budget::check_safety(a.safety).map_err(with_flag)?;
    let kind = super::sweep::scene_kind(&a.scene)?;
    brume::io::guard::check_output_folder(&a.out)?;
    if kind != "fog" && a.fog.any() {
        anyhow::bail!(
            "--rays, --table, --coefficients, --d-ref, --mu, --slab and --patch-n apply to fog \
             scenes; {} is a {kind} scene",
            a.scene.display()
        );
    }
    let smoke_flags =
        a.volumes.is_some() || a.store16.is_some() || a.filter.is_some() || a.points.is_some();
    if kind == "fog" && smoke_flags {
        anyhow::bail!(
            "--volumes, --store16, --filter and --points apply to smoke scenes; {} is a fog scene",
            a.scene.display()
        );
    }
    let pb = super::progress::bar(g, 1, &format!("budget: emulated runs of the {kind} scene"));
    let mut floor = None;
    let (shape, reference, runs) = if kind == "fog" {
        fog(&a, &pb, &mut floor)?
    } else {
        smoke(&a, &pb)?
    };
    pb.finish_and_clear();
    let mut b = measure(&reference, &shape, &runs, a.safety)?;
    if let Some(f) = &floor {
        brume::oracle::budget::apply_floor(&mut b, f);
    }
    std::fs::create_dir_all(&a.out).with_context(|| a.out.display().to_string())?;
    write_npy(&a.out.join("budget.npy"), &shape, &b.map, Dtype::F64)?;
    let map_max = b
        .map
        .iter()
        .cloned()
        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
    use brume::oracle::budget as lib;
    let (quantity, arithmetic) = if kind == "fog" && a.fog.rays.is_some() {
        (lib::FOG_RAYS_QUANTITY, lib::THESIS_FOG_ARITHMETIC)
    } else if kind == "fog" {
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
        &brume::io::provenance::Provenance::new(
            &std::iter::once(&a.scene)
                .chain(a.fog.rays.as_ref())
                .collect::<Vec<_>>(),
        )
        .attach(&Summary {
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
