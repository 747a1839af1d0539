//! `brume demo`: the main job on built-in defaults. Runs the reference scenes end to end — a
//! Julia fogmap through the wavelet transform, the fog renderers, the smoke pipeline — writes
//! their images, pyramids, volumes and plots under the output folder, and prints a one-screen
//! report: every as-stated method's time and its error against the exact reference.

use super::global::Global;
use super::progress;
use brume::bspline::BSpline;
use brume::image::Image;
use brume::io::{write_npy, write_png_gray16, Dtype};
use brume::oracle::figure::{fog_comparison, pyramid_figure, rgb_values, smoke_comparison};
use brume::oracle::rel_rms;
use brume::oracle::sweep::{plot_png, write_csv, SweepPoint};
use brume::wavelet::{decompose_2d, store::write_pyramid, Extension, Transform};
use indicatif::ProgressBar;
use std::path::{Path, PathBuf};
use std::time::Instant;

mod scenes;

use scenes::{
    CORNELL_BOX_OBJ, FOG_FIGURE_RESOLUTION, FOG_SCENE, FOG_TABLE_RESOLUTION, GLOW_SCENE,
    SMOKE_FIXTURE_RESOLUTION, SMOKE_SCENE, SMOKE_SQUARE_RESOLUTION, TEAPOT_SCENE,
};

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

/// Writes `figures/wavelet_<basis>.png`: the fogmap, then per level (coarsest first) the
/// approximation or the three detail layers ([`pyramid_figure`]).
fn wavelet_figure(
    out: &Path,
    basis: &str,
    map: &[f64],
    n: usize,
    p: &brume::wavelet::Pyramid<f64>,
) -> anyhow::Result<()> {
    let fig = pyramid_figure(
        &format!(
            "{basis} B-spline wavelets, {} levels, periodic (thesis ch. 4, 9.1.2): the {n}×{n} Julia fogmap and its pyramid",
            p.details.len() / 3
        ),
        &format!("fogmap {n}×{n}"),
        map,
        [n, n],
        p,
        &["Each layer in grey: 50 % = 0, black / white = −/+ its largest |coefficient| (the values are in the .npy files beside the PNGs).".to_string()],
    )?;
    fig.write_png(&out.join("figures").join(format!("wavelet_{basis}.png")))?;
    Ok(())
}

/// The demo's steps, each one tick of its progress bar: the fogmap, three wavelet bases, the
/// fog's exact reference, five fog integrators and five fixed-step sweep values, the smoke's
/// two optical-depth references, three propagation methods, the exact render and two renders,
/// and the exact, as-stated and consistent renders of the two further smoke figures.
const DEMO_STEPS: u64 = 1 + 3 + (1 + 5 + 5) + (2 + 3 + 1 + 2) + 2 * 3;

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
        wavelet_figure(out, name, map, n, &p)?;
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

fn fog(pb: &ProgressBar, out: &Path, rows: &mut Vec<Row>) -> anyhow::Result<()> {
    use brume::fog::{Integrator, LayeredOptions, PatchSource, Scene, VerticalForm};
    let dir = out.join("fog");
    std::fs::create_dir_all(&dir)?;
    brume::io::write_bytes(&dir.join("scene.toml"), FOG_SCENE.as_bytes())?;
    let figure_scene = Scene::load(&dir.join("scene.toml"))?;
    let table = FOG_SCENE.replace(FOG_FIGURE_RESOLUTION, FOG_TABLE_RESOLUTION);
    brume::io::write_bytes(&dir.join("scene_rays.toml"), table.as_bytes())?;
    let scene = Scene::load(&dir.join("scene_rays.toml"))?;
    let rays = brume::fog::camera_rays(&scene)?;
    step(pb, "fog: exact reference");
    let (reference, secs) = timed(|| {
        Ok(brume::fog::optical_depth(
            &scene,
            &rays,
            &Integrator::Exact,
        )?)
    })?;
    let img = brume::fog::render_scene(&figure_scene, &Integrator::Exact, None)?;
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
            let stated = brume::fog::render_scene(&figure_scene, &integ, None)?;
            stated.write(&dir.join("thesis.exr"), Some(&dir.join("thesis.png")))?;
            let fig = fog_comparison(
                "Julia fog over a ground plane (thesis ch. 8 and 10): exact | Algorithm 9 as stated | difference",
                &img,
                &stated,
                "Algorithm 9, n = 8 (as stated)",
                "64×64 Julia fogmap (ch. 10, ρ = (μ/N)² outside the set), linear B-splines, 3 levels, zero boundary; seen from above as in fig. 8.7 (A).".into(),
            )?;
            fig.write_png(&out.join("figures").join("fog_julia.png"))?;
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

fn smoke(pb: &ProgressBar, out: &Path, rows: &mut Vec<Row>) -> anyhow::Result<()> {
    use brume::smoke::{optical_depths, render::render_scene, render::RenderMethod, Layout, Scene};
    let dir = out.join("smoke");
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("fig12_4_particles.toml");
    let text = SMOKE_SCENE.replace(SMOKE_FIXTURE_RESOLUTION, "resolution = [240, 180]");
    brume::io::write_bytes(&path, text.as_bytes())?;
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
    let mut renders = Vec::with_capacity(2);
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
            error: Some(rel_rms(&rgb_values(&img), &rgb_values(&reference))),
            what: "RMS(L − L*) / RMS(L*)",
        });
        renders.push(img);
    }
    smoke_panel(
        out,
        "fig12_4_particles",
        "Thesis figure 12.4, particles lit by four sources",
        &scene,
        &reference,
        &renders[0],
        &renders[1],
    )?;
    Ok(())
}

/// Writes `figures/smoke_<stem>.png`: exact | Algorithm 13 as stated | difference, the caption
/// with the consistent variant's error too ([`smoke_comparison`]).
fn smoke_panel(
    out: &Path,
    stem: &str,
    title: &str,
    scene: &brume::smoke::Scene,
    exact: &Image,
    stated: &Image,
    corrected: &Image,
) -> anyhow::Result<()> {
    let fig = smoke_comparison(title, scene, exact, stated, corrected)?;
    fig.write_png(&out.join("figures").join(format!("smoke_{stem}.png")))?;
    Ok(())
}

/// Figures 12.6 and the teapot box: the exact and the as-stated renders and their panels.
fn smoke_figures(pb: &ProgressBar, out: &Path) -> anyhow::Result<()> {
    use brume::smoke::{render::render_scene, render::RenderMethod, Layout, Scene};
    let dir = out.join("smoke");
    brume::io::write_bytes(&dir.join("cornell_box.obj"), CORNELL_BOX_OBJ.as_bytes())?;
    for (stem, text, title) in [
        (
            "fig12_6_glow",
            GLOW_SCENE,
            "Figure 12.6: glow around a light in a thin fog",
        ),
        (
            "teapot_box",
            TEAPOT_SCENE,
            "Teapot in a box with smoke (thesis figures 12.7–12.9)",
        ),
    ] {
        let path = dir.join(format!("{stem}.toml"));
        let text = text.replace(SMOKE_SQUARE_RESOLUTION, "resolution = [200, 200]");
        brume::io::write_bytes(&path, text.as_bytes())?;
        let scene = Scene::load(&path)?;
        step(pb, &format!("smoke: {stem}, exact render"));
        let exact = render_scene(&scene, Layout::Xyz, RenderMethod::Exact, 1)?;
        pb.inc(1);
        step(pb, &format!("smoke: {stem}, as stated"));
        let stated = render_scene(&scene, Layout::Xyz, RenderMethod::Stated, 1)?;
        pb.inc(1);
        step(pb, &format!("smoke: {stem}, consistent variant"));
        let corrected = render_scene(&scene, Layout::Xyz, RenderMethod::Corrected, 1)?;
        pb.inc(1);
        write_rgb(&dir.join(format!("{stem}_exact")), &exact)?;
        write_rgb(&dir.join(format!("{stem}_stated")), &stated)?;
        write_rgb(&dir.join(format!("{stem}_corrected")), &corrected)?;
        smoke_panel(out, stem, title, &scene, &exact, &stated, &corrected)?;
    }
    Ok(())
}

fn write_rgb(stem: &Path, img: &Image) -> anyhow::Result<()> {
    img.write(
        &stem.with_extension("exr"),
        Some(&stem.with_extension("png")),
    )?;
    Ok(())
}

pub fn run(a: Args, g: Global) -> anyhow::Result<u8> {
    let out = a.out;
    // the folder and the sub-folders the demo fills, before any work
    brume::io::guard::check_output_folder(&out)?;
    for sub in ["fog", "smoke", "figures", "wavelet"] {
        brume::io::guard::check_output_folder(&out.join(sub))?;
    }
    std::fs::create_dir_all(&out)?;
    let mut rows = Vec::new();
    let total = Instant::now();

    let pb = progress::bar(g, DEMO_STEPS, "demo");
    step(&pb, "fogmap: Julia set (ch. 10)");
    // γ = 2 (the default 0.5 leaves escaping points at ρ ≈ 0.4): the fog's structure shows
    let p = brume::fogmap::JuliaParams {
        gamma: 2.0,
        ..Default::default()
    };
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
    smoke_figures(&pb, &out)?;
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
