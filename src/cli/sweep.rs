//! `brume sweep SCENE --knob NAME --values V1,V2,… [--repeats R] [--out DIR]`: run time against
//! error for one accuracy knob of a fog or a smoke scene.
//!
//! For each value the knob is set, the as-stated method is run `R` times (the median wall time
//! is kept) and its error is measured against an exact reference computed once, outside the
//! timed loop. Writes `DIR/sweep_<knob>.csv` and `DIR/sweep_<knob>.png`
//! ([`brume::oracle::sweep`], Pareto front marked) and prints a table.
//!
//! Error measure everywhere: [`brume::oracle::rel_rms`], RMS(x − x*)/RMS(x*) over the elements
//! where either is non-zero.
//! - fog: τ over the camera rays (pixel centres) against `exact` (the fogmap's spline, exactly);
//!   timed: the per-ray integration only (integrator construction, e.g. the patch table build,
//!   is precomputation and is not timed);
//! - smoke optical-depth knobs: τ to light 0 at the cell centres of the scene's own OPV
//!   resolution (fixed whatever the knob), against `exact` (closed-form erf through the
//!   continuous RBF medium; points whose exact segment is blocked by a mesh, τ* = +∞, are left
//!   out and counted) or, with `--reference dda`, the exact 3D DDA through the scene's own f64 EV;
//!   timed: the whole pipeline (injection, voxelisation, propagation, reads);
//! - smoke render knobs: linear RGB of every pixel against the exact single-scattering renderer
//!   (eq. 12.6); timed: the whole render.

use super::{progress, Global};
use anyhow::{anyhow, bail, Context};
use brume::oracle::rel_rms;
use brume::oracle::sweep::{plot_png, write_csv, SweepPoint};
use indicatif::ProgressBar;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene file: a fog scene (with a `[fog]` table) or a smoke scene (with a `[volume]` table).
    pub scene: PathBuf,
    /// The knob. Fog: patch-n, mu, d-ref, step, margin (the decomposition's zero-extension
    /// margin K, zero boundary, needs levels ≥ 1), d-eps (the sparse / non-regular threshold).
    /// Smoke: ev-resolution, opv-resolution, cutoff, storage (optical depth to light 0),
    /// step (render).
    #[arg(long)]
    pub knob: String,
    /// Comma-separated values (storage: f16,f32,f64; resolutions: the cubic side N).
    #[arg(long, value_delimiter = ',', required = true, num_args = 1..)]
    pub values: Vec<String>,
    /// Runs per value; the median time is kept.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Output folder.
    #[arg(long, default_value = "brume-out")]
    pub out: PathBuf,
    /// The method swept. Fog mu/d-ref: thesis (default) or exact-patch; margin: thesis
    /// (default), exact-patch or exact-layers; d-eps: sparse (default) or non-regular. Smoke
    /// optical depth:
    /// opv (default, flag-aware as stated), opv-literal or corrected. Smoke render: stated
    /// (default, Algorithm 13) or corrected.
    #[arg(long)]
    pub method: Option<String>,
    /// Fog: eq. 8.19's d_ref held fixed while sweeping mu (required then).
    #[arg(long)]
    pub d_ref: Option<f64>,
    /// Fog: eq. 8.19's μ held fixed while sweeping d-ref (default 1).
    #[arg(long)]
    pub mu: Option<f64>,
    /// Fog: patch-table n of the thesis integrator while sweeping mu or d-ref (default 8).
    #[arg(long)]
    pub patch_n: Option<usize>,
    /// Fog: decompose the fogmap into this many levels instead of the scene's `fog.levels`
    /// (culling only acts on levels ≥ 1).
    #[arg(long)]
    pub levels: Option<usize>,
    /// Smoke optical-depth knobs: the reference, exact (default) or dda.
    #[arg(long)]
    pub reference: Option<String>,
}

/// The knobs of each scene kind, as listed in errors.
pub const FOG_KNOBS: &str = "patch-n, mu, d-ref, step, margin, d-eps";
pub const SMOKE_KNOBS: &str = "ev-resolution, opv-resolution, cutoff, storage, step";

/// Largest patch-table n accepted (the table has (n²·support)² texels).
const MAX_PATCH_N: usize = 256;
/// Largest number of repeats.
const MAX_REPEATS: usize = 1000;

/// Which kind of scene a file holds, from its top-level tables.
pub(super) fn scene_kind(path: &Path) -> anyhow::Result<&'static str> {
    let v: toml::Table = brume::io::read_toml(path)?;
    match (v.contains_key("fog"), v.contains_key("volume")) {
        (true, false) => Ok("fog"),
        (false, true) => Ok("smoke"),
        (true, true) => bail!(
            "{}: has both a [fog] and a [volume] table; expected a fog scene or a smoke scene",
            path.display()
        ),
        (false, false) => bail!(
            "{}: neither a fog scene (no [fog] table) nor a smoke scene (no [volume] table)",
            path.display()
        ),
    }
}

fn parse_f64(knob: &str, s: &str) -> anyhow::Result<f64> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| anyhow!("--values: `{s}` is not a number (knob {knob})"))
}

fn positive(knob: &str, s: &str) -> anyhow::Result<f64> {
    let v = parse_f64(knob, s)?;
    if !(v > 0.0 && v.is_finite()) {
        bail!("--values: knob {knob} expects positive finite numbers, got `{s}`");
    }
    Ok(v)
}

fn integer(knob: &str, s: &str, lo: usize, hi: usize) -> anyhow::Result<usize> {
    let v: usize = s
        .trim()
        .parse()
        .map_err(|_| anyhow!("--values: knob {knob} expects integers in {lo}..={hi}, got `{s}`"))?;
    if v < lo || v > hi {
        bail!("--values: knob {knob} expects integers in {lo}..={hi}, got `{s}`");
    }
    Ok(v)
}

/// Median of the wall times of `repeats` runs of `f`, and the output of the last run (every run
/// computes the same bits); `pb` advances by one after each run (outside the timed interval).
fn timed<T>(
    repeats: usize,
    pb: &ProgressBar,
    mut f: impl FnMut() -> anyhow::Result<T>,
) -> anyhow::Result<(T, f64)> {
    let mut times = Vec::with_capacity(repeats);
    let mut out = None;
    for _ in 0..repeats {
        let t = Instant::now();
        let v = f()?;
        times.push(t.elapsed().as_secs_f64());
        out = Some(v);
        pb.inc(1);
    }
    times.sort_by(f64::total_cmp);
    let n = times.len();
    let med = if n % 2 == 1 {
        times[n / 2]
    } else {
        0.5 * (times[n / 2 - 1] + times[n / 2])
    };
    Ok((out.expect("repeats ≥ 1"), med))
}

/// What a sweep measured, for the table and the files.
struct Sweep {
    title: String,
    method: String,
    reference: String,
    measure: String,
    labels: Vec<String>,
    points: Vec<SweepPoint>,
    notes: Vec<String>,
}

pub fn run(a: Args, g: Global) -> anyhow::Result<u8> {
    if a.repeats == 0 || a.repeats > MAX_REPEATS {
        bail!(
            "--repeats: expected an integer in 1..={MAX_REPEATS}, got {}",
            a.repeats
        );
    }
    if a.values.is_empty() || a.values.iter().any(|v| v.trim().is_empty()) {
        bail!("--values: expected a comma-separated list of values, with no empty entry");
    }
    let kind = scene_kind(&a.scene)?;
    let sweep = match kind {
        "fog" => fog(&a, g)?,
        _ => smoke(&a, g)?,
    };
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create the output folder {}", a.out.display()))?;
    let stem = format!("sweep_{}", a.knob);
    let csv = a.out.join(format!("{stem}.csv"));
    let png = a.out.join(format!("{stem}.png"));
    write_csv(&csv, &a.knob, &sweep.points)?;
    let plotted = match plot_png(&png, &sweep.title, &a.knob, &sweep.points) {
        Ok(()) => true,
        Err(e) => {
            eprintln!("warning: no plot written: {e}");
            false
        }
    };
    if !g.quiet {
        let front = brume::oracle::sweep::pareto_front(&sweep.points);
        println!("{}", sweep.title);
        println!("method: {}", sweep.method);
        println!("reference: {} (computed once, not timed)", sweep.reference);
        println!("error: {}", sweep.measure);
        for n in &sweep.notes {
            println!("note: {n}");
        }
        println!(
            "{:>14}  {:>14}  {:>12}  {}",
            a.knob,
            format!("median of {} (s)", a.repeats),
            "error",
            "Pareto front"
        );
        for ((p, l), f) in sweep.points.iter().zip(&sweep.labels).zip(front) {
            println!(
                "{:>14}  {:>14.4e}  {:>12.4e}  {}",
                l,
                p.seconds,
                p.error,
                if f { "*" } else { "" }
            );
        }
        println!(
            "wrote {}{}",
            csv.display(),
            if plotted {
                format!(" and {}", png.display())
            } else {
                String::new()
            }
        );
    }
    Ok(0)
}

// ---------------------------------------------------------------------------------------------
// fog

fn fog(a: &Args, g: Global) -> anyhow::Result<Sweep> {
    use brume::fog::{Integrator, IntegratorOptions, LayeredOptions, PatchSource, Scene};
    let knob = a.knob.as_str();
    match knob {
        "patch-n" | "mu" | "d-ref" | "step" | "margin" | "d-eps" => {}
        _ => bail!("unknown knob `{knob}` for a fog scene; fog knobs: {FOG_KNOBS}"),
    }
    if a.reference.is_some() {
        bail!("--reference applies to smoke scenes; the fog reference is always exact");
    }
    // validate every value before any work
    let values: Vec<f64> = match knob {
        "patch-n" => a
            .values
            .iter()
            .map(|s| integer(knob, s, 1, MAX_PATCH_N).map(|n| n as f64))
            .collect::<anyhow::Result<_>>()?,
        "mu" => a
            .values
            .iter()
            .map(|s| {
                let v = parse_f64(knob, s)?;
                if !(0.0..=1.0).contains(&v) {
                    bail!("--values: knob mu expects numbers in [0, 1], got `{s}`");
                }
                Ok(v)
            })
            .collect::<anyhow::Result<_>>()?,
        "margin" => a
            .values
            .iter()
            .map(|s| integer(knob, s, 0, brume::fog::scene::MAX_MARGIN).map(|n| n as f64))
            .collect::<anyhow::Result<_>>()?,
        "d-eps" => a
            .values
            .iter()
            .map(|s| {
                let v = parse_f64(knob, s)?;
                if !(v >= 0.0 && v.is_finite()) {
                    bail!("--values: knob d-eps expects finite thresholds ≥ 0, got `{s}`");
                }
                Ok(v)
            })
            .collect::<anyhow::Result<_>>()?,
        _ => a
            .values
            .iter()
            .map(|s| positive(knob, s))
            .collect::<anyhow::Result<_>>()?,
    };
    let method = match (knob, a.method.as_deref()) {
        ("step", None | Some("fixed-step")) => "fixed-step",
        ("patch-n", None | Some("thesis")) => "thesis",
        ("mu" | "d-ref", None | Some("thesis")) => "thesis",
        ("mu" | "d-ref", Some("exact-patch")) => "exact-patch",
        ("margin", None | Some("thesis")) => "thesis",
        ("margin", Some("exact-patch")) => "exact-patch",
        ("margin", Some("exact-layers")) => "exact-layers",
        ("d-eps", None | Some("sparse")) => "sparse",
        ("d-eps", Some("non-regular")) => "non-regular",
        (_, m) => bail!(
            "--method {} does not apply to fog knob {knob}",
            m.unwrap_or("(none)")
        ),
    };
    if knob == "mu" && a.d_ref.is_none() {
        bail!("knob mu needs a fixed --d-ref (eq. 8.19 culls level l beyond d_ref·μ^l)");
    }
    if knob != "mu" && knob != "d-ref" && (a.d_ref.is_some() || a.mu.is_some()) {
        bail!("--d-ref and --mu apply to the mu and d-ref knobs");
    }
    if knob == "patch-n" && a.patch_n.is_some() {
        bail!("--patch-n is the swept knob here; give its values with --values");
    }
    if let Some(n) = a.patch_n {
        if n == 0 || n > MAX_PATCH_N || method != "thesis" {
            bail!("--patch-n: expected an integer in 1..={MAX_PATCH_N}, with the thesis method");
        }
    }

    let mut scene = Scene::load(&a.scene)?;
    let mut notes = Vec::new();
    if let Some(l) = a.levels {
        if l > 16 {
            bail!("--levels: expected an integer in 0..=16, got {l}");
        }
        brume::fog::layers::decompose(&mut scene.fog, l)
            .with_context(|| format!("--levels {l}: cannot decompose the fogmap"))?;
    }
    if knob == "margin" {
        if scene.fog.boundary == brume::fog::Boundary::Periodic {
            bail!(
                "knob margin: {} has boundary = \"periodic\", whose layers have no zero \
                 extension; the margin applies to boundary = \"zero\"",
                a.scene.display()
            );
        }
        if scene.fog.levels == 0 {
            bail!(
                "knob margin needs decomposition levels (fog.levels = 0 renders the fogmap \
                 directly); use --levels"
            );
        }
        let side = scene.fog.spline.rows.max(scene.fog.spline.cols);
        if let Some(&k) = values
            .iter()
            .find(|&&k| side + 2 * k as usize > brume::fog::scene::MAX_FOGMAP_SIDE)
        {
            bail!(
                "--values: margin {k} is too large for this fogmap (longest side {side} plus \
                 twice the margin must be at most {})",
                brume::fog::scene::MAX_FOGMAP_SIDE
            );
        }
    }
    if knob == "d-eps" && method == "non-regular" && scene.fog.levels == 0 {
        bail!(
            "knob d-eps with --method non-regular needs decomposition levels (fog.levels ≥ 1); \
             use --levels"
        );
    }
    if (knob == "mu" || knob == "d-ref") && scene.fog.levels == 0 {
        notes.push(
            "the scene has no detail levels (fog.levels = 0): culling has nothing to cull; \
             use --levels"
                .into(),
        );
    }
    let rays = brume::fog::camera_rays(&scene);
    let pb = progress::spinner(g, "fog: exact reference");
    let reference = brume::fog::optical_depth(&scene, &rays, &Integrator::Exact)?;
    pb.finish_and_clear();
    let meet = reference.iter().filter(|&&t| t != 0.0).count();
    notes.push(format!(
        "{} camera rays, {meet} meeting the fog (exact τ ≠ 0), {} decomposition level(s)",
        rays.len(),
        scene.fog.levels
    ));

    let mut points = Vec::new();
    let mut labels = Vec::new();
    let pb = progress::bar(
        g,
        (values.len() * a.repeats) as u64,
        &format!("fog: {knob}"),
    );
    for (s, &v) in a.values.iter().zip(&values) {
        let mut o = IntegratorOptions {
            d_ref: a.d_ref,
            mu: a.mu,
            patch_n: a.patch_n,
            ..Default::default()
        };
        // the margin knob re-decomposes the fogmap (not timed: it is precomputation)
        let margin_scene;
        let sc = if knob == "margin" {
            let mut c = scene.clone();
            c.fog.margin = v as usize;
            let r = brume::fog::layers::decompose(&mut c.fog, scene.fog.levels)
                .with_context(|| format!("margin = {s}: cannot decompose the fogmap"))?;
            if let Some(r) = r {
                notes.push(format!(
                    "margin {}: decomposition residual r = {r:.3e}",
                    s.trim()
                ));
            }
            margin_scene = c;
            &margin_scene
        } else {
            &scene
        };
        let integ = match knob {
            "step" => Integrator::FixedStep { step: v },
            "margin" => Integrator::parse(method, &o)?,
            "d-eps" => {
                o.d_eps = Some(v);
                Integrator::parse(method, &o)?
            }
            "patch-n" => {
                Integrator::LayeredStated(LayeredOptions::parse(&o)?, PatchSource::Build(v as usize))
            }
            "mu" => {
                o.mu = Some(v);
                Integrator::parse(method, &o)?
            }
            _ => {
                o.d_ref = Some(v);
                Integrator::parse(method, &o)?
            }
        };
        pb.set_message(format!("fog: {knob} = {s}"));
        let built = integ.build(sc).with_context(|| format!("{knob} = {s}"))?;
        let (tau, secs) = timed(a.repeats, &pb, || {
            Ok(brume::fog::render::optical_depths(&rays, built.as_ref()))
        })?;
        points.push(SweepPoint {
            value: v,
            seconds: secs,
            error: rel_rms(&tau, &reference),
        });
        labels.push(s.trim().to_string());
    }
    pb.finish_and_clear();
    let method_desc = match knob {
        "step" => "fixed-step march (FixedStep), slab as the scene states".to_string(),
        "patch-n" => "thesis (Algorithm 9, sampled patch table of n samples per cell axis, \
                      vertical form fixed)"
            .to_string(),
        "mu" => format!(
            "{method}, eq. 8.19 culling with d_ref = {}",
            a.d_ref.unwrap_or(0.0)
        ),
        "margin" => format!(
            "{method} on the {}-level zero-mode decomposition with margin K (vertical form \
             fixed, no culling)",
            scene.fog.levels
        ),
        "d-eps" => format!(
            "{method} (thesis {}), coefficients |C| > d_ε kept, vertical form fixed",
            if method == "sparse" { "9.2" } else { "9.1.3" }
        ),
        _ => format!(
            "{method}, eq. 8.19 culling with μ = {}",
            a.mu.unwrap_or(1.0)
        ),
    };
    Ok(Sweep {
        title: format!("fog {}: {knob}, time against error", file_name(&a.scene)),
        method: method_desc,
        reference: "exact (the fogmap's spline integrated exactly)".into(),
        measure: "RMS(τ − τ*)/RMS(τ*) over the camera rays meeting the fog".into(),
        labels,
        points,
        notes,
    })
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

// ---------------------------------------------------------------------------------------------
// smoke

/// The optical depths to light `light` at `points` by the OPV as stated, with the EV and the OPV
/// stored in `dtype` ([`brume::smoke::occlusion_volume_in`] in f64 arithmetic), read at the cell
/// containing each point. With `Dtype::F64` this is `smoke::optical_depths(…, method)` exactly.
pub(super) fn stored_optical_depths(
    scene: &brume::smoke::Scene,
    points: &[glam::DVec3],
    light: usize,
    method: brume::smoke::Method,
    dtype: brume::io::Dtype,
) -> anyhow::Result<Vec<f64>> {
    let opv = brume::smoke::occlusion_volume_in::<f64>(scene, light, method, dtype)?;
    points
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            brume::smoke::propagate::read_cell(&opv, p)
                .ok_or_else(|| anyhow!("points[{i}] = {p} lies outside the volume's box"))
        })
        .collect()
}

fn smoke(a: &Args, g: Global) -> anyhow::Result<Sweep> {
    use brume::io::Dtype;
    use brume::smoke::render::{render_scene, RenderMethod};
    use brume::smoke::{optical_depths, Layout, Method, Scene};
    let knob = a.knob.as_str();
    match knob {
        "ev-resolution" | "opv-resolution" | "cutoff" | "storage" | "step" => {}
        _ => bail!("unknown knob `{knob}` for a smoke scene; smoke knobs: {SMOKE_KNOBS}"),
    }
    if a.d_ref.is_some() || a.mu.is_some() || a.patch_n.is_some() || a.levels.is_some() {
        bail!("--d-ref, --mu, --patch-n and --levels apply to fog scenes");
    }
    let scene = Scene::load(&a.scene)?;
    let max_side = brume::smoke::scene::MAX_SIDE;
    // validate every value before any work
    let values: Vec<f64> = match knob {
        "ev-resolution" | "opv-resolution" => a
            .values
            .iter()
            .map(|s| {
                let n = integer(knob, s, 1, max_side)?;
                brume::smoke::scene::check_resolution(&a.scene, knob, [n as i64; 3])?;
                Ok(n as f64)
            })
            .collect::<anyhow::Result<_>>()?,
        "cutoff" => a
            .values
            .iter()
            .map(|s| {
                let v = parse_f64(knob, s)?;
                if !(v >= 0.0 && v.is_finite()) {
                    bail!("--values: knob cutoff expects finite densities ≥ 0, got `{s}`");
                }
                Ok(v)
            })
            .collect::<anyhow::Result<_>>()?,
        "storage" => a
            .values
            .iter()
            .map(|s| match s.trim() {
                "f16" => Ok(16.0),
                "f32" => Ok(32.0),
                "f64" => Ok(64.0),
                _ => bail!("--values: knob storage expects f16, f32 or f64, got `{s}`"),
            })
            .collect::<anyhow::Result<_>>()?,
        _ => a
            .values
            .iter()
            .map(|s| positive(knob, s))
            .collect::<anyhow::Result<_>>()?,
    };
    if (knob == "ev-resolution" || knob == "cutoff") && scene.volume.extinction.is_some() {
        bail!(
            "knob {knob} changes the injected EV; this scene's medium is an extinction volume \
             file ({})",
            scene.volume.extinction.as_ref().unwrap().display()
        );
    }
    let mut notes = Vec::new();
    let mut points = Vec::new();
    let mut labels = Vec::new();

    if knob == "step" {
        if a.reference.is_some() {
            bail!("--reference applies to the optical-depth knobs; render error is against the exact renderer");
        }
        let m = match a.method.as_deref().unwrap_or("stated") {
            "stated" => RenderMethod::Stated,
            "corrected" => RenderMethod::Corrected,
            other => bail!("--method {other}: the render knob step takes stated or corrected"),
        };
        scene.camera()?;
        let flat = |img: &brume::smoke::render::Image| -> Vec<f64> {
            img.rgb.iter().flat_map(|p| p.iter().copied()).collect()
        };
        let pb = progress::spinner(g, "smoke: exact single-scattering reference");
        let reference = flat(&render_scene(&scene, Layout::Xyz, RenderMethod::Exact, 1)?);
        pb.finish_and_clear();
        let pb = progress::bar(g, (values.len() * a.repeats) as u64, "smoke: render step");
        for (s, &v) in a.values.iter().zip(&values) {
            let mut sc = scene.clone();
            sc.step = v;
            pb.set_message(format!("smoke: render step = {s}"));
            let (img, secs) = timed(a.repeats, &pb, || Ok(render_scene(&sc, Layout::Xyz, m, 1)?))?;
            points.push(SweepPoint {
                value: v,
                seconds: secs,
                error: rel_rms(&flat(&img), &reference),
            });
            labels.push(s.trim().to_string());
        }
        pb.finish_and_clear();
        if m == RenderMethod::Stated {
            notes.push(
                "Algorithm 13 as stated sums ρ·L_in without Δ or 1/(4π): its error is not \
                 expected to fall with the step (see --method corrected)"
                    .into(),
            );
        }
        return Ok(Sweep {
            title: format!(
                "smoke {}: render step, time against error",
                file_name(&a.scene)
            ),
            method: format!(
                "render {} (spp 1, sampler {:?})",
                if m == RenderMethod::Stated {
                    "Algorithm 13 as stated"
                } else {
                    "consistent variant"
                },
                scene.sampler
            ),
            reference: format!(
                "exact single scattering, eq. 12.6 (relative tolerance {:e})",
                scene.render_tolerance
            ),
            measure: "RMS(L − L*)/RMS(L*) over all pixels and channels".into(),
            labels,
            points,
            notes,
        });
    }

    // optical-depth knobs
    let (mname, method) = match a.method.as_deref().unwrap_or("opv") {
        "opv" => ("opv", Method::FlagAware),
        "opv-literal" => ("opv-literal", Method::Literal),
        "corrected" => ("corrected", Method::Corrected),
        other => {
            bail!("--method {other}: the optical-depth knobs take opv, opv-literal or corrected")
        }
    };
    let reference_name = a
        .reference
        .as_deref()
        .unwrap_or(if scene.volume.extinction.is_some() {
            "dda"
        } else {
            "exact"
        });
    match reference_name {
        "exact" => {
            if scene.volume.extinction.is_some() {
                bail!("--reference exact: this scene's medium is an extinction volume file; use --reference dda");
            }
        }
        "dda" => {
            if knob == "ev-resolution" || knob == "cutoff" {
                bail!("--reference dda: the dda reference integrates the scene's own EV, which knob {knob} changes; use --reference exact");
            }
        }
        other => bail!("--reference {other}: expected exact or dda"),
    }
    scene.light(0)?;
    let [nx, ny, nz] = scene.volume.occlusion_resolution;
    let pts = scene
        .volume
        .grid(scene.volume.occlusion_resolution, 0.0)
        .cell_centers();
    let pb = progress::spinner(g, &format!("smoke: {reference_name} reference"));
    let reference = optical_depths(&scene, Layout::Xyz, &pts, 0, reference_name)?;
    pb.finish_and_clear();
    let keep: Vec<bool> = reference.iter().map(|t| t.is_finite()).collect();
    let dropped = keep.iter().filter(|&&k| !k).count();
    notes.push(format!(
        "{} points (the cell centres of the scene's {nx}×{ny}×{nz} OPV){}",
        pts.len(),
        if dropped > 0 {
            format!(
                ", {dropped} left out: their segment to the light is blocked by a mesh (τ* = +∞)"
            )
        } else {
            String::new()
        }
    ));
    let pick = |v: &[f64]| -> Vec<f64> {
        v.iter()
            .zip(&keep)
            .filter(|(_, &k)| k)
            .map(|(&x, _)| x)
            .collect()
    };
    let ref_kept = pick(&reference);
    let pb = progress::bar(
        g,
        (values.len() * a.repeats) as u64,
        &format!("smoke: {knob}"),
    );
    for (s, &v) in a.values.iter().zip(&values) {
        let mut sc = scene.clone();
        pb.set_message(format!("smoke: {knob} = {s}"));
        let (tau, secs) = match knob {
            "storage" => {
                let dt = match v as u32 {
                    16 => Dtype::F16,
                    32 => Dtype::F32,
                    _ => Dtype::F64,
                };
                timed(a.repeats, &pb, || {
                    stored_optical_depths(&sc, &pts, 0, method, dt)
                })?
            }
            _ => {
                match knob {
                    "ev-resolution" => sc.volume.extinction_resolution = [v as usize; 3],
                    "opv-resolution" => sc.volume.occlusion_resolution = [v as usize; 3],
                    _ => sc.inject_tolerance = v,
                }
                timed(a.repeats, &pb, || {
                    Ok(optical_depths(&sc, Layout::Xyz, &pts, 0, mname)?)
                })?
            }
        };
        let err = rel_rms(&pick(&tau), &ref_kept);
        points.push(SweepPoint {
            value: v,
            seconds: secs,
            error: err,
        });
        labels.push(s.trim().to_string());
    }
    pb.finish_and_clear();
    if knob == "storage" {
        notes.push(
            "storage: EV and final OPV rounded (nearest even) to the stored precision; \
             propagation arithmetic in f64; CSV value = bits (16, 32, 64)"
                .into(),
        );
    }
    let res = |r: [usize; 3]| format!("{}×{}×{}", r[0], r[1], r[2]);
    Ok(Sweep {
        title: format!("smoke {}: {knob}, time against error", file_name(&a.scene)),
        method: format!(
            "optical depth to light 0 by {mname} (EV {}, OPV {}, cut-off {:e} unless swept)",
            res(scene.volume.extinction_resolution),
            res(scene.volume.occlusion_resolution),
            scene.inject_tolerance
        ),
        reference: if reference_name == "exact" {
            "exact (closed-form erf through the continuous RBF medium)".into()
        } else {
            "dda (exact 3D DDA through the scene's own f64 EV)".into()
        },
        measure: "RMS(τ − τ*)/RMS(τ*) over the points".into(),
        labels,
        points,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `timed` runs `f` `repeats` times, advances the bar once per run (the sweep's bar counts
    /// values × repeats), returns the last output, and stops at the first error.
    #[test]
    fn timed_advances_the_bar_once_per_repeat() {
        let pb = ProgressBar::hidden();
        pb.set_length(5);
        let mut calls = 0;
        let (v, secs) = timed(3, &pb, || {
            calls += 1;
            Ok(calls)
        })
        .unwrap();
        assert_eq!((v, calls, pb.position()), (3, 3, 3));
        assert!(secs >= 0.0);
        let r: anyhow::Result<((), f64)> = timed(2, &pb, || bail!("no"));
        assert!(r.is_err());
        assert_eq!(pb.position(), 3);
    }
}
