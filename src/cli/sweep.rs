//! `brume sweep SCENE --knob NAME --values V1,V2,… [--repeats R] [--out DIR]`: run time against
//! error for one accuracy knob of a fog or a smoke scene.
//!
//! For each value the knob is set, the as-stated method is run `R` times (the median wall time
//! is kept) and its error is measured against an exact reference computed once, outside the
//! timed loop. Writes `DIR/sweep_<knob>.csv` and `DIR/sweep_<knob>.png`
//! ([`brume::oracle::sweep`], Pareto front marked) and prints a table.
//!
//! The knobs, what they set, the references and the runs are the library's:
//! [`brume::oracle::sweep::fog`] and [`brume::oracle::sweep::smoke`], and so are the knobs'
//! domains and the options a fog sweep holds fixed. This file parses the flags, checks the
//! scene-dependent preconditions, shows progress and prints.

use super::flag::with_flag;
use super::global::Global;
use super::progress;
use anyhow::{bail, Context};
use brume::fog::IntegratorOptions;
use brume::oracle::sweep::fog::{FogKnob, FogSweep, FOG_KNOBS};
use brume::oracle::sweep::smoke::{SmokeKnob, SMOKE_KNOBS};
use brume::oracle::sweep::{plot_png, write_csv, SweepPoint};
use indicatif::ProgressBar;
use std::path::{Path, PathBuf};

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
    #[arg(long, allow_hyphen_values = true)]
    pub d_ref: Option<f64>,
    /// Fog: eq. 8.19's μ held fixed while sweeping d-ref (default 1).
    #[arg(long, allow_hyphen_values = true)]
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
    /// Sweep points (the values); each shard computes the reference again.
    #[command(flatten)]
    pub shard: super::shard::ShardArg,
}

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

/// A progress callback for the library's sweeps: `Some(label)` before each value (the bar's
/// message), `None` after each timed run (the bar advances).
fn ticker<'a>(pb: &'a ProgressBar, what: &'a str) -> impl Fn(Option<&str>) + 'a {
    move |m| match m {
        Some(s) => pb.set_message(format!("{what} = {s}")),
        None => pb.inc(1),
    }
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
    let stem = format!("sweep_{}", a.knob);
    let csv = a.out.join(format!("{stem}.csv"));
    let png = a.out.join(format!("{stem}.png"));
    brume::io::guard::check_output_folder(&a.out)?;
    if let Some(sh) = a.shard.get()? {
        return sweep_shard(a, g, sh, kind, &csv);
    }
    let sweep = match kind {
        "fog" => fog(&a, g)?,
        _ => smoke(&a, g)?,
    };
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create the output folder {}", a.out.display()))?;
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

/// `sweep --shard`: the shard's values swept (the reference computed again) and written as a
/// part of the CSV `csv`: one item per value, (value, seconds, error).
fn sweep_shard(
    mut a: Args,
    g: Global,
    sh: brume::shard::Shard,
    kind: &str,
    csv: &Path,
) -> anyhow::Result<u8> {
    let all = a.values.clone();
    let r = sh.range(all.len());
    let keys = super::shard::input_keys(&[("scene", &a.scene)])?
        .with("option.knob", &a.knob)
        .with("option.values", all.join(","))
        .with("option.repeats", a.repeats)
        .with_debug("option.method", &a.method)
        .with_debug("option.d_ref", &a.d_ref)
        .with_debug("option.mu", &a.mu)
        .with_debug("option.patch_n", &a.patch_n)
        .with_debug("option.levels", &a.levels)
        .with_debug("option.reference", &a.reference);
    // the plot's title (the one the single run gives it), known before any work so that an
    // empty shard has it too
    let name = file_name(&a.scene);
    let title = match (kind, a.knob.as_str()) {
        ("fog", knob) => format!("fog {name}: {knob}, time against error"),
        (_, "step") => format!("smoke {name}: render step, time against error"),
        (_, knob) => format!("smoke {name}: {knob}, time against error"),
    };
    let keys = keys.with("sweep.knob", &a.knob).with("sweep.title", &title);
    let points = if r.is_empty() {
        Vec::new()
    } else {
        a.values = all[r].to_vec();
        let s = match kind {
            "fog" => fog(&a, g)?,
            _ => smoke(&a, g)?,
        };
        if s.title != title {
            bail!("internal: sweep title `{}` expected `{title}`", s.title);
        }
        s.points
    };
    let data: Vec<f64> = points
        .iter()
        .flat_map(|p| [p.value, p.seconds, p.error])
        .collect();
    let meta = brume::shard::PartMeta::new("sweep", sh, "sweep points", all.len(), csv, &[3], keys);
    super::shard::write(g, &meta, &data, &[&a.scene])
}

/// Writes a merged sweep: the CSV at `csv` and its plot beside it (`.png`).
pub(super) fn write_merged(m: &brume::shard::Merged, csv: &Path, g: Global) -> anyhow::Result<()> {
    let knob = m.key("sweep.knob")?;
    let points: Vec<SweepPoint> = m
        .data
        .chunks(3)
        .map(|c| SweepPoint {
            value: c[0],
            seconds: c[1],
            error: c[2],
        })
        .collect();
    write_csv(csv, knob, &points)?;
    let title = m.key("sweep.title")?.to_string();
    let png = csv.with_extension("png");
    if let Err(e) = plot_png(&png, &title, knob, &points) {
        if !g.quiet {
            eprintln!("warning: no plot written: {e}");
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// fog

fn fog(a: &Args, g: Global) -> anyhow::Result<Sweep> {
    use brume::fog::{Integrator, Scene};
    let knob = a.knob.as_str();
    let Some(fk) = FogKnob::from_name(knob) else {
        bail!("unknown knob `{knob}` for a fog scene; fog knobs: {FOG_KNOBS}")
    };
    if a.reference.is_some() {
        bail!("--reference applies to smoke scenes; the fog reference is always exact");
    }
    // validate every value before any work
    let values = fk.values(&a.values).map_err(with_flag)?;
    let Some(method) = fk.method(a.method.as_deref()) else {
        bail!(
            "--method {} does not apply to fog knob {knob}",
            a.method.as_deref().unwrap_or("(none)")
        )
    };
    let held = IntegratorOptions {
        d_ref: a.d_ref,
        mu: a.mu,
        patch_n: a.patch_n,
        ..Default::default()
    };
    let sweep = FogSweep::new(fk, method, held).map_err(with_flag)?;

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
        if scene.fog.boundary == brume::fog::LayerExtension::Periodic {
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
    let rays = brume::fog::camera_rays(&scene)?;
    let pb = progress::spinner(g, "fog: exact reference");
    let reference = brume::fog::optical_depth(&scene, &rays, &Integrator::Exact)?;
    pb.finish_and_clear();
    let meet = reference.iter().filter(|&&t| t != 0.0).count();
    notes.push(format!(
        "{} camera rays, {meet} meeting the fog (exact τ ≠ 0), {} decomposition level(s)",
        rays.len(),
        scene.fog.levels
    ));

    let labels: Vec<String> = a.values.iter().map(|s| s.trim().to_string()).collect();
    let raw: Vec<String> = a.values.clone();
    let pb = progress::bar(
        g,
        (values.len() * a.repeats) as u64,
        &format!("fog: {knob}"),
    );
    let what = format!("fog: {knob}");
    let points = sweep.run(
        &scene,
        &rays,
        &reference,
        &values,
        &raw,
        a.repeats,
        &mut notes,
        &ticker(&pb, &what),
    )?;
    pb.finish_and_clear();
    let method_desc = sweep.description(&scene);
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

fn smoke(a: &Args, g: Global) -> anyhow::Result<Sweep> {
    use brume::oracle::sweep::smoke as lib;
    use brume::smoke::render::RenderMethod;
    use brume::smoke::Scene;
    let knob = a.knob.as_str();
    let Some(sk) = SmokeKnob::from_name(knob) else {
        bail!("unknown knob `{knob}` for a smoke scene; smoke knobs: {SMOKE_KNOBS}")
    };
    if a.d_ref.is_some() || a.mu.is_some() || a.patch_n.is_some() || a.levels.is_some() {
        bail!("--d-ref, --mu, --patch-n and --levels apply to fog scenes");
    }
    let scene = Scene::load(&a.scene)?;
    // validate every value before any work
    let values = sk.values(&a.values).map_err(with_flag)?;
    if sk.changes_ev() && scene.volume.extinction.is_some() {
        bail!(
            "knob {knob} changes the injected EV; this scene's medium is an extinction volume \
             file ({})",
            scene.volume.extinction.as_ref().unwrap().display()
        );
    }
    let mut notes = Vec::new();
    let labels: Vec<String> = a.values.iter().map(|s| s.trim().to_string()).collect();

    if sk == SmokeKnob::Step {
        if a.reference.is_some() {
            bail!("--reference applies to the optical-depth knobs; render error is against the exact renderer");
        }
        let m = match a.method.as_deref().unwrap_or("stated") {
            "stated" => RenderMethod::Stated,
            "corrected" => RenderMethod::Corrected,
            other => bail!("--method {other}: the render knob step takes stated or corrected"),
        };
        scene.camera()?;
        let pb = progress::spinner(g, "smoke: exact single-scattering reference");
        let reference = lib::render_reference(&scene)?;
        pb.finish_and_clear();
        let pb = progress::bar(g, (values.len() * a.repeats) as u64, "smoke: render step");
        let points = lib::render_sweep(
            &scene,
            m,
            &reference,
            &values,
            &a.values,
            a.repeats,
            &ticker(&pb, "smoke: render step"),
        )?;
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
    let other = a.method.as_deref().unwrap_or("opv");
    let Ok(method) = brume::smoke::Propagation::parse(other) else {
        bail!("--method {other}: the optical-depth knobs take opv, opv-literal or corrected")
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
            if sk.changes_ev() {
                bail!("--reference dda: the dda reference integrates the scene's own EV, which knob {knob} changes; use --reference exact");
            }
        }
        other => bail!("--reference {other}: expected exact or dda"),
    }
    scene.light(0)?;
    let [nx, ny, nz] = scene.volume.occlusion_resolution;
    let pb = progress::spinner(g, &format!("smoke: {reference_name} reference"));
    let (pts, reference) = lib::depth_reference(&scene, reference_name)?;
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
    let what = format!("smoke: {knob}");
    let points = lib::depth_sweep(
        &scene,
        &pts,
        &keep,
        &ref_kept,
        sk,
        method,
        &values,
        &a.values,
        a.repeats,
        &ticker(&pb, &what),
    )?;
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
            "optical depth to light 0 by {} (EV {}, OPV {}, cut-off {:e} unless swept)",
            method.name(),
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
