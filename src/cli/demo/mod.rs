//! `brume demo`: the main job on built-in defaults. Runs the reference scenes end to end — a
//! Julia fogmap through the wavelet transform, the fog renderers, the smoke pipeline — writes
//! their images, pyramids, volumes and plots under the output folder, and prints a one-screen
//! report: every as-stated method's time and its error against the exact reference.

use super::global::Global;
use super::progress;
use brume::bspline::BSpline;
use brume::image::{Image, Preview};
use brume::io::{write_npy, write_png_gray16, Dtype};
use brume::oracle::figure::{legend_below, panel, Picture};
use brume::oracle::heatmap::heatmap_scaled;
use brume::oracle::sweep::{plot_png, write_csv, SweepPoint};
use brume::oracle::{compare, rel_rms, Tolerance};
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

/// A signed layer as a grey picture: 50 % grey = 0, black and white = ∓ its largest |value|.
fn grey_tile(rows: usize, cols: usize, data: &[f64], side: usize) -> anyhow::Result<Picture> {
    let m = data.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let rgb = data
        .iter()
        .flat_map(|&x| {
            let g = if m > 0.0 { 0.5 + 0.5 * x / m } else { 0.5 };
            [(g.clamp(0.0, 1.0) * 255.0).round() as u8; 3]
        })
        .collect();
    let k = side.div_ceil(cols.max(1)).max(1);
    Ok(Picture::from_rgb(cols, rows, rgb)?.magnified(k))
}

/// Writes `figures/wavelet_<basis>.png`: the fogmap, then per level (coarsest first) the
/// approximation or the three detail layers, each magnified to about 160 pixels.
fn wavelet_figure(
    out: &Path,
    basis: &str,
    map: &[f64],
    n: usize,
    p: &brume::wavelet::Pyramid<f64>,
) -> anyhow::Result<()> {
    let side = 160;
    let fogmap = grey_tile(n, n, map, side)?;
    let approx = &p.approx;
    let a = grey_tile(approx.shape[0], approx.shape[1], &approx.data, side)?;
    let mut rows = vec![panel(
        &format!(
            "{basis} B-spline wavelets, {} levels, periodic (thesis ch. 4, 9.1.2): the {n}×{n} Julia fogmap and its pyramid",
            p.details.len() / 3
        ),
        &[
            (&format!("fogmap {n}×{n}"), &fogmap),
            (
                &format!("approximation {}×{}", approx.shape[0], approx.shape[1]),
                &a,
            ),
        ],
        &[],
    )];
    let mut levels: Vec<usize> = p.details.iter().map(|d| d.level).collect();
    levels.dedup();
    for level in levels {
        let tiles: Vec<(String, Picture)> = p
            .details
            .iter()
            .filter(|d| d.level == level)
            .map(|d| {
                let t = grey_tile(d.shape[0], d.shape[1], &d.data, side)?;
                Ok((
                    format!(
                        "level {level} {} {}×{}",
                        d.kind.name(),
                        d.shape[0],
                        d.shape[1]
                    ),
                    t,
                ))
            })
            .collect::<anyhow::Result<_>>()?;
        let refs: Vec<(&str, &Picture)> = tiles.iter().map(|(n, t)| (n.as_str(), t)).collect();
        rows.push(panel("", &refs, &[]));
    }
    rows.push(panel(
        "",
        &[],
        &["Each layer in grey: 50 % = 0, black / white = −/+ its largest |coefficient| (the values are in the .npy files beside the PNGs).".to_string()],
    ));
    stack(&rows).write_png(&out.join("figures").join(format!("wavelet_{basis}.png")))?;
    Ok(())
}

/// Pictures one under the other, left-aligned on white.
fn stack(pics: &[Picture]) -> Picture {
    let w = pics.iter().map(|p| p.width).max().unwrap_or(0);
    let h = pics.iter().map(|p| p.height).sum();
    let mut out = Picture::filled(w, h, brume::oracle::figure::WHITE);
    let mut y = 0;
    for p in pics {
        out.blit(0, y, p);
        y += p.height;
    }
    out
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

const FOG_SCENE: &str = r#"# brume demo: a 64×64 Julia fogmap (thesis ch. 10) as linear-B-spline fog, 3 decomposition
# levels, over a ground plane, seen from above as in the thesis' fig. 8.7 (A) and 10.1.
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
beta = 1.2
color = [0.85, 0.88, 0.92]

[camera]
position = [8.0, 13.0, 23.0]
target = [8.0, 0.0, 7.5]
up = [0.0, 1.0, 0.0]
fov = 50.0
resolution = [480, 300]

[ground]
y = 0.0
color = [0.1, 0.16, 0.09]

[[boxes]]
min = [6.5, 0.0, 6.5]
max = [8.0, 1.5, 8.0]
color = [0.7, 0.3, 0.2]
"#;

/// The resolution of the fog figure's camera, and of the camera whose rays the fog rows of the
/// report time (the same view, fewer rays).
const FOG_FIGURE_RESOLUTION: &str = "resolution = [480, 300]";
const FOG_TABLE_RESOLUTION: &str = "resolution = [160, 100]";

/// Largest |a − b| over R, G, B of each pixel (NaN where any channel's is).
fn radiance_difference(a: &Image, b: &Image) -> Vec<f64> {
    a.radiance
        .iter()
        .zip(&b.radiance)
        .map(|(p, q)| {
            let d = (*p - *q).abs();
            if d.is_nan() {
                f64::NAN
            } else {
                d.max_element()
            }
        })
        .collect()
}

/// RGB radiance of an image as one flat vector (R, G, B per pixel).
fn flat(img: &Image) -> Vec<f64> {
    img.radiance.iter().flat_map(|p| p.to_array()).collect()
}

/// The comparison panel of a reference and an approximation: exact | as stated | heatmap of
/// their largest per-channel radiance difference with its colour bar, each tile magnified by
/// the same whole factor to at least 400 pixels wide; `preview` is how both radiances are
/// shown, at the reference's exposure. The heatmap's white is the 99th percentile of the
/// differences (a point light's few pixels would otherwise leave the rest black); the caption
/// gives it and the errors.
fn comparison(
    title: &str,
    exact: &Image,
    stated: &Image,
    stated_name: &str,
    preview: Preview,
    mut caption: Vec<String>,
    after: Vec<String>,
) -> anyhow::Result<Picture> {
    let (w, h) = (exact.width, exact.height);
    let k = 400usize.div_ceil(w.max(1)).max(1);
    let scale = exact.tone_scale(preview);
    let a = Picture::from_rgb(w, h, exact.preview_scaled(preview, scale))?.magnified(k);
    let b = Picture::from_rgb(w, h, stated.preview_scaled(preview, scale))?.magnified(k);
    let d = radiance_difference(stated, exact);
    let mut sorted: Vec<f64> = d.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let p99 = sorted.get(sorted.len() * 99 / 100).copied().unwrap_or(0.0);
    let max = sorted.last().copied().unwrap_or(0.0);
    let white = if p99 > 0.0 { p99 } else { max };
    let (hw, hh, rgb, white) = heatmap_scaled(&d, &[h, w], Some(white))
        .ok_or_else(|| anyhow::anyhow!("a {w}×{h} image is a 2D field"))?;
    let heat = legend_below(
        &Picture::from_rgb(hw, hh, rgb)?.magnified(k),
        white,
        "|L − L*|, largest of R, G, B",
    );
    let m = compare(
        &flat(stated),
        &flat(exact),
        &[h, w, 3],
        &Tolerance::default(),
        None,
    );
    caption.push(format!(
        "{stated_name} against exact: RMS(L − L*) / RMS(L*) = {:.3e}, max |L − L*| = {:.3e} at pixel (x {}, y {}), PSNR {} dB.",
        rel_rms(&flat(stated), &flat(exact)),
        m.max_abs.unwrap_or(0.0),
        m.max_abs_index.get(1).copied().unwrap_or(0),
        m.max_abs_index.first().copied().unwrap_or(0),
        m.psnr.map_or("∞".to_string(), |p| format!("{p:.1}")),
    ));
    caption.push(format!(
        "Heatmap: white = the 99th percentile of |L − L*| = {white:.3e} (larger differences saturate); {w}×{h} pixels shown {k}× magnified."
    ));
    caption.extend(after);
    Ok(panel(
        title,
        &[
            ("exact (reference)", &a),
            (stated_name, &b),
            ("difference heatmap", &heat),
        ],
        &caption,
    ))
}

fn fog(pb: &ProgressBar, out: &Path, rows: &mut Vec<Row>) -> anyhow::Result<()> {
    use brume::fog::render::OPTICAL_DEPTH;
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
            let tau = |i: &Image| i.channel(OPTICAL_DEPTH).map(<[f64]>::to_vec);
            let tau_err = match (tau(&stated), tau(&img)) {
                (Some(t), Some(r)) => format!("{:.3e}", rel_rms(&t, &r)),
                _ => "—".into(),
            };
            let fig = comparison(
                "Julia fog over a ground plane (thesis ch. 8 and 10): exact | Algorithm 9 as stated | difference",
                &img,
                &stated,
                "Algorithm 9, n = 8 (as stated)",
                Preview::Clamp,
                vec![
                    "64×64 Julia fogmap (ch. 10, ρ = (μ/N)² outside the set), linear B-splines, 3 levels, zero boundary; seen from above as in fig. 8.7 (A).".into(),
                    format!("Optical depth of the as-stated integrator against exact: RMS(τ − τ*) / RMS(τ*) = {tau_err} over the {}×{} camera rays.", img.width, img.height),
                ],
                vec![],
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

const SMOKE_SCENE: &str = include_str!("../../fixtures/smoke/fig12_4_particles.toml");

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
            error: Some(rel_rms(&flat(&img), &flat(&reference))),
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

/// The fixture scenes' camera resolution line, replaced in the demo's copies.
const SMOKE_FIXTURE_RESOLUTION: &str = "resolution = [64, 48]";
const SMOKE_SQUARE_RESOLUTION: &str = "resolution = [48, 48]";
const GLOW_SCENE: &str = include_str!("../../fixtures/smoke/fig12_6_glow.toml");
const TEAPOT_SCENE: &str = include_str!("../../fixtures/smoke/teapot_box.toml");
const CORNELL_BOX_OBJ: &str = include_str!("../../fixtures/smoke/cornell_box.obj");

/// Writes `figures/smoke_<stem>.png`: exact | Algorithm 13 as stated | difference, the caption
/// with the consistent variant's error too.
fn smoke_panel(
    out: &Path,
    stem: &str,
    title: &str,
    scene: &brume::smoke::Scene,
    exact: &Image,
    stated: &Image,
    corrected: &Image,
) -> anyhow::Result<()> {
    let v = &scene.volume;
    let [ex, ey, ez] = v.extinction_resolution;
    let [ox, oy, oz] = v.occlusion_resolution;
    let fig = comparison(
        &format!("{title}: exact | Algorithm 13 as stated | difference"),
        exact,
        stated,
        "Algorithm 13 (as stated)",
        Preview::ToneMapped,
        vec![
            format!(
                "{} RBFs, {} light(s); EV {ex}×{ey}×{ez}, OPV {ox}×{oy}×{oz}, march step {}; exact = single scattering of eq. 12.6 in closed form.",
                scene.rbfs.len(),
                scene.lights.len(),
                scene.step
            ),
            "Both tone-mapped alike: v/(1 + v) at the exact image's 99th-percentile exposure.".into(),
        ],
        vec![format!(
            "The consistent variant (corrected OPV step, not shown) against exact: RMS(L − L*) / RMS(L*) = {:.3e}.",
            rel_rms(&flat(corrected), &flat(exact))
        )],
    )?;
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
