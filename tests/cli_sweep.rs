//! `brume sweep`: CSV contract, convergence, the error column against an independent
//! computation with the library, thread-count determinism, bad inputs.

mod support;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use support::{run_code, run_ok};

/// A small linear-B-spline fog over [0, 8)², seen from above and beside.
fn fog_scene(dir: &Path) -> PathBuf {
    let n = 8;
    let map: Vec<f64> = (0..n * n)
        .map(|k| {
            let (i, j) = ((k / n) as f64, (k % n) as f64);
            0.2 + 0.8 * ((i * 0.7).sin() * (j * 0.5).cos()).abs()
        })
        .collect();
    brume::io::write_npy(&dir.join("map.npy"), &[n, n], &map, brume::io::Dtype::F64).unwrap();
    let p = dir.join("fog.toml");
    std::fs::write(
        &p,
        r#"
[fog]
fogmap = "map.npy"
basis = "linear"
levels = 0
boundary = "zero"
origin = [0.0, 0.0]
cell_size = 1.0
gamma = 0.5
fog_y = 0.5

[camera]
position = [4.0, 2.0, 14.0]
target = [4.0, 0.0, 4.0]
up = [0.0, 1.0, 0.0]
fov = 50.0
resolution = [16, 12]

[ground]
y = 0.0
"#,
    )
    .unwrap();
    p
}

/// A small smoke scene: two Gaussians, one light, a 8³ volume.
fn smoke_scene(dir: &Path) -> PathBuf {
    let p = dir.join("smoke.toml");
    std::fs::write(
        &p,
        r#"
[volume]
min = [-1.0, -1.0, -1.0]
max = [1.0, 1.0, 1.0]
extinction_resolution = [8, 8, 8]
occlusion_resolution = [8, 8, 8]

[[rbf]]
center = [0.1, 0.0, -0.1]
density = 3.0
inverse_width = 3.0
[[rbf]]
center = [-0.3, 0.2, 0.2]
density = 2.0
inverse_width = 4.0

[[light]]
position = [0.6, 0.7, 0.5]
intensity = 1.0

[camera]
position = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = 40.0
resolution = [8, 6]

[render]
step = 0.1
"#,
    )
    .unwrap();
    p
}

struct Row {
    knob: String,
    value: f64,
    seconds: f64,
    error: f64,
    pareto: u8,
    error_text: String,
}

/// Runs a sweep that must succeed and returns its CSV rows.
fn sweep(scene: &Path, out: &Path, args: &[&str]) -> Vec<Row> {
    run_ok(&sweep_args(&[&"--quiet", &"sweep", &scene], args, &out));
    let knob = args[args.iter().position(|&a| a == "--knob").unwrap() + 1];
    let csv = std::fs::read_to_string(out.join(format!("sweep_{knob}.csv"))).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), "knob,value,seconds,error,pareto");
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 5, "{l}");
            Row {
                knob: f[0].into(),
                value: f[1].parse().unwrap(),
                seconds: f[2].parse().unwrap(),
                error: f[3].parse().unwrap(),
                pareto: f[4].parse().unwrap(),
                error_text: f[3].into(),
            }
        })
        .collect()
}

/// Runs a sweep that must fail with exit code 2 and returns its stderr.
fn sweep_fails(scene: &Path, out: &Path, args: &[&str]) -> String {
    run_code(2, &sweep_args(&[&"sweep", &scene], args, &out))
}

/// `head… args… --out OUT`.
fn sweep_args<'a>(
    head: &[&'a dyn AsRef<OsStr>],
    args: &'a [&'a str],
    out: &'a dyn AsRef<OsStr>,
) -> Vec<&'a dyn AsRef<OsStr>> {
    let mut v = head.to_vec();
    v.extend(args.iter().map(|a| a as &dyn AsRef<OsStr>));
    v.extend([&"--out" as &dyn AsRef<OsStr>, out]);
    v
}

/// Reference relative RMS, written out here (not brume::oracle::rel_rms): over the rays where
/// either optical depth is non-zero.
fn rel_rms_by_hand(a: &[f64], b: &[f64]) -> f64 {
    let mut num = 0.0;
    let mut den = 0.0;
    for i in 0..a.len() {
        if a[i] != 0.0 || b[i] != 0.0 {
            num += (a[i] - b[i]).powi(2);
            den += b[i].powi(2);
        }
    }
    (num / den).sqrt()
}

#[test]
fn fog_step_sweep_writes_csv_png_and_converges() {
    let d = tempfile::tempdir().unwrap();
    let scene = fog_scene(d.path());
    let rows = sweep(
        &scene,
        d.path(),
        &[
            "--knob",
            "step",
            "--values",
            "0.5,0.25,0.05",
            "--repeats",
            "1",
        ],
    );
    assert_eq!(rows.len(), 3);
    assert!(rows.iter().all(|r| r.knob == "step"));
    assert_eq!(
        rows.iter().map(|r| r.value).collect::<Vec<_>>(),
        [0.5, 0.25, 0.05]
    );
    assert!(rows
        .iter()
        .all(|r| r.seconds > 0.0 && r.error.is_finite() && r.pareto <= 1));
    // the fixed-step march converges to the exact integral: the finest step beats the coarsest
    assert!(
        rows[2].error < rows[0].error,
        "{} vs {}",
        rows[2].error,
        rows[0].error
    );
    assert!(rows[0].error > 0.0);
    // at least one point is on the Pareto front
    assert!(rows.iter().any(|r| r.pareto == 1));
    assert!(d.path().join("sweep_step.png").exists());
}

/// The CSV's error (the CLI: camera rays, exact reference, brume::oracle::rel_rms) against the
/// same error computed here with the library's integrators directly and a hand-written metric.
/// Independent of the CLI's scene handling, ray set and metric code.
#[test]
fn fog_step_error_cli_vs_library_fixedstep_against_exact() {
    use brume::fog::{optical_depth, Integrator, Scene};
    let d = tempfile::tempdir().unwrap();
    let path = fog_scene(d.path());
    let rows = sweep(
        &path,
        d.path(),
        &["--knob", "step", "--values", "0.3", "--repeats", "1"],
    );
    let scene = Scene::load(&path).unwrap();
    let rays = brume::fog::camera_rays(&scene).unwrap();
    let exact = optical_depth(&scene, &rays, &Integrator::Exact).unwrap();
    let tau = optical_depth(&scene, &rays, &Integrator::FixedStep { step: 0.3 }).unwrap();
    let want = rel_rms_by_hand(&tau, &exact);
    assert!(want > 0.0);
    assert!(
        (rows[0].error - want).abs() <= 1e-12 * want,
        "{} vs {want}",
        rows[0].error
    );
}

/// The patch-table n of the thesis integrator: as n grows the table's error falls.
#[test]
fn fog_patch_n_sweep_error_falls_with_n() {
    let d = tempfile::tempdir().unwrap();
    let scene = fog_scene(d.path());
    let rows = sweep(
        &scene,
        d.path(),
        &["--knob", "patch-n", "--values", "2,16", "--repeats", "1"],
    );
    assert_eq!(rows.len(), 2);
    assert!(
        rows[1].error < rows[0].error,
        "{} vs {}",
        rows[1].error,
        rows[0].error
    );
}

#[test]
fn sweep_error_column_is_identical_for_1_and_8_threads() {
    let d = tempfile::tempdir().unwrap();
    let fog = fog_scene(d.path());
    let smoke = smoke_scene(d.path());
    let cases: [(&Path, &[&str]); 5] = [
        (
            &fog,
            &["--knob", "step", "--values", "0.5,0.1", "--repeats", "1"],
        ),
        (
            &fog,
            &["--knob", "patch-n", "--values", "4", "--repeats", "1"],
        ),
        (
            &smoke,
            &[
                "--knob",
                "opv-resolution",
                "--values",
                "4,8",
                "--repeats",
                "1",
            ],
        ),
        (
            &smoke,
            &["--knob", "storage", "--values", "f16,f64", "--repeats", "1"],
        ),
        (
            &smoke,
            &[
                "--knob",
                "step",
                "--values",
                "0.2",
                "--method",
                "corrected",
                "--repeats",
                "1",
            ],
        ),
    ];
    for (scene, args) in cases {
        let mut cols = Vec::new();
        for t in ["1", "8"] {
            let out = d.path().join(format!("t{t}"));
            let mut a = args.to_vec();
            a.extend(["--threads", t]);
            let rows = sweep(scene, &out, &a);
            cols.push(rows.into_iter().map(|r| r.error_text).collect::<Vec<_>>());
        }
        assert_eq!(cols[0], cols[1], "{args:?}");
    }
}

/// Smoke optical depth: the CLI's error for opv-resolution at the scene's own N and for storage
/// f64 (the CLI's own rounding pipeline) against brume::smoke::optical_depths("opv") vs "exact"
/// computed here, with a hand-written metric. The reference is the closed-form erf integral.
#[test]
fn smoke_opv_error_cli_vs_library_opv_against_exact() {
    use brume::smoke::{optical_depths, Layout, Scene};
    let d = tempfile::tempdir().unwrap();
    let path = smoke_scene(d.path());
    let res = sweep(
        &path,
        d.path(),
        &[
            "--knob",
            "opv-resolution",
            "--values",
            "8",
            "--repeats",
            "1",
        ],
    );
    let st = sweep(
        &path,
        d.path(),
        &[
            "--knob",
            "storage",
            "--values",
            "f16,f32,f64",
            "--repeats",
            "1",
        ],
    );
    let scene = Scene::load(&path).unwrap();
    let g = scene.volume.grid([8, 8, 8], 0.0);
    let mut pts = Vec::new();
    for i in 0..8 {
        for j in 0..8 {
            for k in 0..8 {
                pts.push(g.cell_center(i, j, k));
            }
        }
    }
    let opv = optical_depths(&scene, Layout::Xyz, &pts, 0, "opv".parse().unwrap()).unwrap();
    let exact = optical_depths(&scene, Layout::Xyz, &pts, 0, "exact".parse().unwrap()).unwrap();
    let want = rel_rms_by_hand(&opv, &exact);
    assert!(want > 0.0);
    assert!((res[0].error - want).abs() <= 1e-12 * want);
    // storage f64 rounds nothing: its own pipeline gives the library's bits
    assert_eq!(st[2].value, 64.0);
    assert_eq!(st[2].error_text, res[0].error_text);
    // f16 storage changes the values (relative spacing 2^-11)
    assert!(st[0].error.is_finite() && st[0].error != st[2].error);
}

/// Render step with the consistent variant: second order in Δ, so the finest step beats the
/// coarsest against the exact single-scattering reference.
#[test]
fn smoke_render_step_corrected_converges() {
    let d = tempfile::tempdir().unwrap();
    let scene = smoke_scene(d.path());
    let rows = sweep(
        &scene,
        d.path(),
        &[
            "--knob",
            "step",
            "--values",
            "0.4,0.02",
            "--method",
            "corrected",
            "--repeats",
            "1",
        ],
    );
    assert_eq!(rows.len(), 2);
    assert!(
        rows[1].error < rows[0].error,
        "{} vs {}",
        rows[1].error,
        rows[0].error
    );
}

#[test]
fn sweep_bad_inputs_are_refused_with_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    let fog = fog_scene(d.path());
    let smoke = smoke_scene(d.path());
    let out = d.path().join("o");
    let e = sweep_fails(&fog, &out, &["--knob", "wobble", "--values", "1"]);
    assert!(
        e.contains("unknown knob") && e.contains("patch-n") && e.contains("d-ref"),
        "{e}"
    );
    let e = sweep_fails(&smoke, &out, &["--knob", "patch-n", "--values", "4"]);
    assert!(
        e.contains("unknown knob") && e.contains("opv-resolution"),
        "{e}"
    );
    let e = sweep_fails(&fog, &out, &["--knob", "step", "--values", "0.1,-1"]);
    assert!(e.contains("-1") && e.contains("positive"), "{e}");
    let e = sweep_fails(&fog, &out, &["--knob", "step", "--values", "abc"]);
    assert!(e.contains("abc"), "{e}");
    let e = sweep_fails(&fog, &out, &["--knob", "patch-n", "--values", "0"]);
    assert!(e.contains("patch-n"), "{e}");
    let e = sweep_fails(&fog, &out, &["--knob", "mu", "--values", "0.5"]);
    assert!(e.contains("--d-ref"), "{e}");
    let e = sweep_fails(
        &fog,
        &out,
        &["--knob", "mu", "--values", "1.5", "--d-ref", "4"],
    );
    assert!(e.contains("[0, 1]"), "{e}");
    let e = sweep_fails(
        &fog,
        &out,
        &["--knob", "step", "--values", "0.1", "--method", "thesis"],
    );
    assert!(e.contains("--method thesis"), "{e}");
    let e = sweep_fails(
        &smoke,
        &out,
        &["--knob", "cutoff", "--values", "1e-3", "--reference", "dda"],
    );
    assert!(e.contains("--reference dda"), "{e}");
    // the margin needs decomposition levels, and integers ≥ 0
    let e = sweep_fails(&fog, &out, &["--knob", "margin", "--values", "4"]);
    assert!(e.contains("margin") && e.contains("--levels"), "{e}");
    let e = sweep_fails(
        &fog,
        &out,
        &["--knob", "margin", "--values=-1", "--levels", "1"],
    );
    assert!(e.contains("margin") && e.contains("-1"), "{e}");
    let e = sweep_fails(
        &fog,
        &out,
        &[
            "--knob", "margin", "--values", "2", "--levels", "1", "--method", "sparse",
        ],
    );
    assert!(e.contains("--method sparse"), "{e}");
    let e = sweep_fails(&fog, &out, &["--knob", "d-eps", "--values", "0.1,-0.5"]);
    assert!(e.contains("d-eps") && e.contains("-0.5"), "{e}");
    let e = sweep_fails(
        &fog,
        &out,
        &[
            "--knob",
            "d-eps",
            "--values",
            "0",
            "--method",
            "non-regular",
        ],
    );
    assert!(e.contains("non-regular") && e.contains("--levels"), "{e}");
    let e = sweep_fails(&smoke, &out, &["--knob", "storage", "--values", "f8"]);
    assert!(e.contains("f16, f32 or f64"), "{e}");
    let e = sweep_fails(&smoke, &out, &["--knob", "ev-resolution", "--values", "0"]);
    assert!(e.contains("ev-resolution"), "{e}");
    let e = sweep_fails(
        &fog,
        &out,
        &["--knob", "step", "--values", "0.1", "--repeats", "0"],
    );
    assert!(e.contains("--repeats"), "{e}");
    // neither kind of scene
    let other = d.path().join("other.toml");
    std::fs::write(&other, "[camera]\nfov = 40.0\n").unwrap();
    let e = sweep_fails(&other, &out, &["--knob", "step", "--values", "0.1"]);
    assert!(
        e.contains("neither a fog scene") && e.contains("other.toml"),
        "{e}"
    );
    // not TOML at all, and a missing file
    std::fs::write(&other, "{{{").unwrap();
    sweep_fails(&other, &out, &["--knob", "step", "--values", "0.1"]);
    sweep_fails(
        &d.path().join("none.toml"),
        &out,
        &["--knob", "step", "--values", "0.1"],
    );
    assert!(!out.join("sweep_wobble.csv").exists());
}

/// The fog scene with `levels = 0` replaced by the given `[fog]` lines.
fn fog_scene_with(dir: &Path, fog_lines: &str) -> PathBuf {
    let p = fog_scene(dir);
    let text = std::fs::read_to_string(&p).unwrap();
    let q = dir.join("fog_with.toml");
    std::fs::write(&q, text.replace("levels = 0", fog_lines)).unwrap();
    q
}

/// Knob margin (the zero-extension margin K of the decomposition), method exact-layers: the CLI
/// re-decomposes the scene's fogmap per value; here each value is instead written into a scene
/// file as `fog.margin` and integrated with the library (ExactLayers against Exact, the
/// hand-written metric). Both must give the same error, and the error must fall with K (the
/// truncation residual r decays geometrically).
#[test]
fn fog_margin_sweep_cli_vs_library_exact_layers_with_scene_margin_key() {
    use brume::fog::{optical_depth, Integrator, Scene};
    let d = tempfile::tempdir().unwrap();
    let scene = fog_scene(d.path());
    let rows = sweep(
        &scene,
        d.path(),
        &[
            "--knob",
            "margin",
            "--values",
            "0,2,8",
            "--levels",
            "2",
            "--method",
            "exact-layers",
            "--repeats",
            "1",
        ],
    );
    assert_eq!(rows.len(), 3);
    for (row, k) in rows.iter().zip([0, 2, 8]) {
        assert_eq!(row.value, k as f64);
        let lib = Scene::load(&fog_scene_with(
            d.path(),
            &format!("levels = 2\nmargin = {k}"),
        ))
        .unwrap();
        let rays = brume::fog::camera_rays(&lib).unwrap();
        let exact = optical_depth(&lib, &rays, &Integrator::Exact).unwrap();
        let layers = optical_depth(&lib, &rays, &Integrator::ExactLayers).unwrap();
        let want = rel_rms_by_hand(&layers, &exact);
        assert!(
            (row.error - want).abs() <= 1e-9 * want + 1e-15,
            "K={k}: {} vs {want}",
            row.error
        );
    }
    assert!(rows[0].error > 1e-3, "{}", rows[0].error);
    assert!(rows[1].error < rows[0].error && rows[2].error < 1e-2 * rows[1].error);
}

/// Knob d-eps: at d_ε = 0 the CLI's error equals the library's Sparse (resp. NonRegular) against
/// Exact; a threshold above every coefficient drops them all, so τ = 0 on every ray and the
/// relative RMS is exactly 1 (a closed form, whatever the scene).
#[test]
fn fog_d_eps_sweep_cli_vs_library_and_all_dropped_gives_one() {
    use brume::fog::{optical_depth, Integrator, LayeredOptions, PatchSource, Scene};
    let d = tempfile::tempdir().unwrap();
    let scene = fog_scene(d.path());
    for method in ["sparse", "non-regular"] {
        let rows = sweep(
            &scene,
            d.path(),
            &[
                "--knob",
                "d-eps",
                "--values",
                "0,0.05,1e9",
                "--levels",
                "1",
                "--method",
                method,
                "--repeats",
                "1",
            ],
        );
        assert_eq!(rows.len(), 3);
        let lib = Scene::load(&fog_scene_with(d.path(), "levels = 1")).unwrap();
        let rays = brume::fog::camera_rays(&lib).unwrap();
        let exact = optical_depth(&lib, &rays, &Integrator::Exact).unwrap();
        for (row, eps) in rows.iter().zip([0.0, 0.05]) {
            let o = LayeredOptions::default();
            let integ =
                Integrator::with_options(method.parse().unwrap(), o, PatchSource::default(), eps)
                    .unwrap();
            let tau = optical_depth(&lib, &rays, &integ).unwrap();
            let want = rel_rms_by_hand(&tau, &exact);
            assert!(
                (row.error - want).abs() <= 1e-12 * want,
                "{method} d_eps={eps}: {} vs {want}",
                row.error
            );
        }
        if method == "sparse" {
            // every coefficient dropped: τ = 0 on every ray
            assert_eq!(rows[2].error, 1.0, "{method}");
        }
    }
}
