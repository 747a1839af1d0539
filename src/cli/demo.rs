//! `brume demo`: the main job on built-in defaults. Runs the reference scenes end to end — a
//! Julia fogmap through the wavelet transform, the fog renderers, the smoke pipeline — writes
//! their images, pyramids, volumes and plots under the output folder, and prints a one-screen
//! report: every as-stated method's time and its error against the exact reference.

use super::global::Global;
use super::progress;
use brume::bspline::BSpline;
use brume::io::{write_npy, write_png_gray16, Dtype};
use brume::oracle::rel_rms;
use brume::oracle::sweep::{plot_png, write_csv, SweepPoint};
use brume::wavelet::{decompose_2d, store::write_pyramid, Extension, Transform};
use indicatif::ProgressBar;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder.
    #[arg(long, default_value = "brume-out")]
    pub out: PathBuf,
}

/// One line of the report.
struct Row {
    stage: &'static str,
    method: String,
    reference: String,
    seconds: f64,
    error: Option<f64>,
    what: &'static str,
}

fn timed<T>(f: impl FnOnce() -> anyhow::Result<T>) -> anyhow::Result<(T, f64)> {
    let t = Instant::now();
    let v = f()?;
    Ok((v, t.elapsed().as_secs_f64()))
}

/// Writes a signed layer as a 16-bit PNG, 0.5 = zero, scaled by its largest magnitude.
fn layer_png(path: &Path, rows: usize, cols: usize, data: &[f64]) -> anyhow::Result<()> {
    let m = data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let v: Vec<f64> = data
        .iter()
        .map(|&x| if m > 0.0 { 0.5 + 0.5 * x / m } else { 0.5 })
        .collect();
    write_png_gray16(path, cols, rows, &v)?;
    Ok(())
}

/// The demo's steps, each one tick of its progress bar: the fogmap, three wavelet bases, the
/// fog's exact reference, five fog integrators and five fixed-step sweep values, the smoke's
/// two optical-depth references, three propagation methods, the exact render and two renders.
const DEMO_STEPS: u64 = 1 + 3 + (1 + 5 + 5) + (2 + 3 + 1 + 2);

/// Starts step `name` on the demo's bar (the previous one is done).
fn step(pb: &ProgressBar, name: &str) {
    pb.set_message(name.to_string());
}

fn wavelets(
    pb: &ProgressBar,
    out: &Path,
    map: &[f64],
    n: usize,
    rows: &mut Vec<Row>,
) -> anyhow::Result<()> {
    let max = map.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for name in ["haar", "linear", "quadratic"] {
        step(pb, &format!("wavelets: {name} (ch. 4)"));
        let basis = BSpline::parse(name)?;
        let t = Transform::new(basis.clone(), 3, Extension::Periodic);
        let (p, secs) = timed(|| {
            let p = decompose_2d(&t, map, [n, n])?;
            Ok(p)
        })?;
        let (back, secs_r) = timed(|| Ok(p.reconstruct()))?;
        let err = back
            .iter()
            .zip(map)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
            / max;
        let dir = out.join("wavelet").join(name);
        write_pyramid(&dir, &p, 0.0, Dtype::F64)?;
        for l in p.layers() {
            layer_png(
                &dir.join(format!("{}.png", l.file_stem())),
                l.shape[0],
                l.shape[1],
                &l.data,
            )?;
        }
        rows.push(Row {
            stage: "wavelet",
            method: format!("{name} periodic, 3 levels, decompose + reconstruct"),
            reference: "the input map".into(),
            seconds: secs + secs_r,
            error: Some(err),
            what: "max |x − x̂| / max |x|",
        });
        // zero-extended: the thesis' growth, and the margin that brings r below 1e-6
        let tz = Transform::new(basis.clone(), 3, Extension::Zero);
        let (pz, secs) = timed(|| Ok(decompose_2d(&tz, map, [n, n])?))?;
        rows.push(Row {
            stage: "wavelet",
            method: format!("{name} zero-extended, thesis growth"),
            reference: "the fogmap's spline".into(),
            seconds: secs,
            error: pz.residual,
            what: "r = max |C − Ĉ| / max |C|",
        });
        if name != "haar" {
            let mut k = 2;
            loop {
                let tk = Transform::new(basis.clone(), 3, Extension::Zero).with_margin(k);
                let (pk, secs) = timed(|| Ok(decompose_2d(&tk, map, [n, n])?))?;
                let r = pk.residual.unwrap_or(0.0);
                if r <= 1e-6 || k >= 512 {
                    rows.push(Row {
                        stage: "wavelet",
                        method: format!("{name} zero-extended, margin {k}"),
                        reference: "the fogmap's spline".into(),
                        seconds: secs,
                        error: Some(r),
                        what: "r = max |C − Ĉ| / max |C|",
                    });
                    break;
                }
                k *= 2;
            }
        }
        pb.inc(1);
    }
    Ok(())
}

const FOG_SCENE: &str = r#"# brume demo: a 64×64 Julia fogmap as linear-B-spline fog, 3 decomposition levels.
background = [0.55, 0.65, 0.8]

[fog]
fogmap = "julia64.npy"
basis = "linear"
levels = 3
boundary = "zero"
origin = [0.0, 0.0]
cell_size = 0.25
gamma = 0.3
fog_y = 0.25
beta = 0.35
color = [0.85, 0.88, 0.92]

[camera]
position = [8.0, 7.0, 19.0]
target = [8.0, 0.0, 8.0]
up = [0.0, 1.0, 0.0]
fov = 55.0
resolution = [160, 100]

[ground]
y = 0.0
color = [0.3, 0.45, 0.25]

[[boxes]]
min = [6.5, 0.0, 6.5]
max = [8.0, 1.5, 8.0]
color = [0.7, 0.3, 0.2]
"#;

fn fog(pb: &ProgressBar, out: &Path, rows: &mut Vec<Row>) -> anyhow::Result<()> {
    use brume::fog::{Integrator, LayeredOptions, PatchSource, Scene, VerticalForm};
    let dir = out.join("fog");
    std::fs::create_dir_all(&dir)?;
    brume::io::write_bytes(&dir.join("scene.toml"), FOG_SCENE.as_bytes())?;
    let scene = Scene::load(&dir.join("scene.toml"))?;
    let rays = brume::fog::camera_rays(&scene);
    step(pb, "fog: exact reference");
    let (reference, secs) = timed(|| {
        Ok(brume::fog::optical_depth(
            &scene,
            &rays,
            &Integrator::Exact,
        )?)
    })?;
    let img = brume::fog::render_scene(&scene, &Integrator::Exact, None)?;
    img.write(&dir.join("exact.exr"), Some(&dir.join("exact.png")))?;
    rows.push(Row {
        stage: "fog",
        method: "exact (the fogmap's spline)".into(),
        reference: "—".into(),
        seconds: secs,
        error: None,
        what: "",
    });
    pb.inc(1);
    let stated = LayeredOptions::new(VerticalForm::Stated, None, None, None);
    let methods: Vec<(String, Integrator)> = vec![
        ("exact-layers".into(), Integrator::ExactLayers),
        (
            "exact-patch".into(),
            Integrator::LayeredCorrected(LayeredOptions::default()),
        ),
        (
            "thesis (Algorithm 9, n = 8)".into(),
            Integrator::LayeredStated(LayeredOptions::default(), PatchSource::Build(8)),
        ),
        (
            "thesis, eq. 8.11 as stated".into(),
            Integrator::LayeredStated(stated, PatchSource::Build(8)),
        ),
        ("fixed-step 0.05".into(), Integrator::fixed_step(0.05)?),
    ];
    for (name, integ) in methods {
        step(pb, &format!("fog: {name}"));
        let (tau, secs) = timed(|| Ok(brume::fog::optical_depth(&scene, &rays, &integ)?))?;
        rows.push(Row {
            stage: "fog",
            method: name.clone(),
            reference: "exact".into(),
            seconds: secs,
            error: Some(rel_rms(&tau, &reference)),
            what: "RMS(τ − τ*) / RMS(τ*)",
        });
        if name.starts_with("thesis (") {
            brume::fog::render_scene(&scene, &integ, None)?
                .write(&dir.join("thesis.exr"), Some(&dir.join("thesis.png")))?;
        }
        pb.inc(1);
    }
    // run time against error: the fixed-step march
    let mut pts = Vec::new();
    for step_len in [0.4, 0.2, 0.1, 0.05, 0.025] {
        step(pb, &format!("fog: fixed-step sweep, step {step_len}"));
        let (tau, secs) = timed(|| {
            Ok(brume::fog::optical_depth(
                &scene,
                &rays,
                &Integrator::FixedStep { step: step_len },
            )?)
        })?;
        pts.push(SweepPoint {
            value: step_len,
            seconds: secs,
            error: rel_rms(&tau, &reference),
        });
        pb.inc(1);
    }
    write_csv(&dir.join("sweep_fixed_step.csv"), "step", &pts)?;
    plot_png(
        &dir.join("sweep_fixed_step.png"),
        "fog: fixed-step march, time against error",
        "step",
        &pts,
    )?;
    Ok(())
}

const SMOKE_SCENE: &str = include_str!("../../fixtures/smoke/fig12_4_particles.toml");

fn smoke(pb: &ProgressBar, out: &Path, rows: &mut Vec<Row>) -> anyhow::Result<()> {
    use brume::smoke::{optical_depths, render::render_scene, render::RenderMethod, Layout, Scene};
    let dir = out.join("smoke");
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("fig12_4_particles.toml");
    brume::io::write_bytes(&path, SMOKE_SCENE.as_bytes())?;
    let scene = Scene::load(&path)?;
    // optical depth to light 0 at every OPV cell centre: propagation against the exact DDA
    let [nx, ny, nz] = scene.volume.occlusion_resolution;
    let points = scene
        .volume
        .grid(scene.volume.occlusion_resolution, 0.0)
        .cell_centers();
    step(pb, "smoke: optical depth, exact 3D DDA");
    let (dda, secs) = timed(|| {
        Ok(optical_depths(
            &scene,
            Layout::Xyz,
            &points,
            0,
            "dda".parse()?,
        )?)
    })?;
    pb.inc(1);
    rows.push(Row {
        stage: "smoke",
        method: "optical depth: exact 3D DDA through the EV".into(),
        reference: "—".into(),
        seconds: secs,
        error: None,
        what: "",
    });
    step(pb, "smoke: optical depth, closed-form erf");
    let (exact, secs) = timed(|| {
        Ok(optical_depths(
            &scene,
            Layout::Xyz,
            &points,
            0,
            "exact".parse()?,
        )?)
    })?;
    pb.inc(1);
    rows.push(Row {
        stage: "smoke",
        method: "optical depth: closed-form erf (continuous medium)".into(),
        reference: "—".into(),
        seconds: secs,
        error: None,
        what: "",
    });
    for (m, label) in [
        ("opv", "OPV as stated (flag-aware sweep)"),
        ("opv-literal", "OPV, Algorithm 12 literal"),
        ("corrected", "OPV, corrected step"),
    ] {
        step(pb, &format!("smoke: {label}"));
        let (t, secs) = timed(|| Ok(optical_depths(&scene, Layout::Xyz, &points, 0, m.parse()?)?))?;
        pb.inc(1);
        rows.push(Row {
            stage: "smoke",
            method: label.into(),
            reference: "dda".into(),
            seconds: secs,
            error: Some(rel_rms(&t, &dda)),
            what: "RMS(τ − τ*) / RMS(τ*)",
        });
        if m == "opv" {
            write_npy(&dir.join("opv_light0.npy"), &[nx, ny, nz], &t, Dtype::F32)?;
        }
    }
    rows.push(Row {
        stage: "smoke",
        method: "EV point-sampled (dda) vs continuous medium".into(),
        reference: "exact".into(),
        seconds: 0.0,
        error: Some(rel_rms(&dda, &exact)),
        what: "RMS(τ − τ*) / RMS(τ*)",
    });
    step(pb, "smoke: exact single-scattering reference");
    let (reference, secs) =
        timed(|| Ok(render_scene(&scene, Layout::Xyz, RenderMethod::Exact, 1)?))?;
    pb.inc(1);
    write_rgb(&dir.join("exact"), &reference)?;
    rows.push(Row {
        stage: "smoke",
        method: "render: exact single scattering (eq. 12.6)".into(),
        reference: "—".into(),
        seconds: secs,
        error: None,
        what: "",
    });
    let flat = |img: &brume::smoke::render::Image| -> Vec<f64> {
        img.radiance.iter().flat_map(|p| p.to_array()).collect()
    };
    for (m, label) in [
        (RenderMethod::Stated, "render: Algorithm 13 as stated"),
        (RenderMethod::Corrected, "render: consistent variant"),
    ] {
        step(pb, &format!("smoke: {label}"));
        let (img, secs) = timed(|| Ok(render_scene(&scene, Layout::Xyz, m, 1)?))?;
        pb.inc(1);
        write_rgb(
            &dir.join(if m == RenderMethod::Stated {
                "stated"
            } else {
                "corrected"
            }),
            &img,
        )?;
        rows.push(Row {
            stage: "smoke",
            method: label.into(),
            reference: "exact".into(),
            seconds: secs,
            error: Some(rel_rms(&flat(&img), &flat(&reference))),
            what: "RMS(L − L*) / RMS(L*)",
        });
    }
    Ok(())
}

fn write_rgb(stem: &Path, img: &brume::smoke::render::Image) -> anyhow::Result<()> {
    img.write(
        &stem.with_extension("exr"),
        Some(&stem.with_extension("png")),
    )?;
    Ok(())
}

pub fn run(a: Args, g: Global) -> anyhow::Result<u8> {
    let out = a.out;
    std::fs::create_dir_all(&out)?;
    let mut rows = Vec::new();
    let total = Instant::now();

    let pb = progress::bar(g, DEMO_STEPS, "demo");
    step(&pb, "fogmap: Julia set (ch. 10)");
    let p = brume::fogmap::JuliaParams::default();
    let ((map, n), secs) = timed(|| Ok((brume::fogmap::julia(&p)?, p.size[0])))?;
    let fog_dir = out.join("fog");
    std::fs::create_dir_all(&fog_dir)?;
    write_npy(&fog_dir.join("julia64.npy"), &[n, n], &map, Dtype::F64)?;
    write_png_gray16(&out.join("julia64.png"), n, n, &map)?;
    rows.push(Row {
        stage: "fogmap",
        method: format!("Julia c = {} + {}i, {n}×{n}", p.c.0, p.c.1),
        reference: "—".into(),
        seconds: secs,
        error: None,
        what: "",
    });
    pb.inc(1);
    wavelets(&pb, &out, &map, n, &mut rows)?;
    fog(&pb, &out, &mut rows)?;
    smoke(&pb, &out, &mut rows)?;
    debug_assert_eq!(pb.position(), DEMO_STEPS, "DEMO_STEPS counts every step");
    pb.finish_and_clear();

    if !g.quiet {
        println!(
            "brume demo — outputs under {}/ ({:.1} s in all)\n",
            out.display(),
            total.elapsed().as_secs_f64()
        );
        println!(
            "{:<8} {:<52} {:>10}  {:>11}  {:<20} {}",
            "stage", "method", "time (s)", "error", "against", "error measure"
        );
        for r in &rows {
            let e = r.error.map_or("".to_string(), |e| format!("{e:.3e}"));
            println!(
                "{:<8} {:<52} {:>10.4}  {:>11}  {:<20} {}",
                r.stage, r.method, r.seconds, e, r.reference, r.what
            );
        }
    }
    Ok(0)
}
