//! `brume diff` end to end: exit codes, the JSON contract, and the error messages.

mod support;

use brume::io::{write_exr, write_npy, Dtype};
use support::{diff_code, read_json, run_code};

#[test]
fn diff_exit_codes_and_json_contract() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.npy");
    let b = dir.path().join("b.npy");
    write_npy(&a, &[2, 3], &[0.0, 1.0, 2.0, 3.0, 4.0, 5.5], Dtype::F32).unwrap();
    write_npy(&b, &[2, 3], &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0], Dtype::F64).unwrap();
    let json = dir.path().join("r.json");
    let heat = dir.path().join("h.png");
    run_code(
        1,
        &[
            &"diff",
            &a,
            &b,
            &"--abs",
            &"0.1",
            &"--json",
            &json,
            &"--heatmap",
            &heat,
        ],
    );
    let r = read_json(&json);
    for key in [
        "schema_version",
        "max_abs",
        "max_abs_index",
        "rms",
        "rel_l2",
        "max_ulps_f32",
        "psnr",
        "over_tolerance_count",
        "over_tolerance_fraction",
        "nan_mismatch_count",
        "within_tolerance",
    ] {
        assert!(r.get(key).is_some(), "missing {key}");
    }
    assert_eq!(r["max_abs"], 0.5);
    assert_eq!(r["max_abs_index"], serde_json::json!([1, 2]));
    assert_eq!(r["over_tolerance_count"], 1);
    assert_eq!(r["within_tolerance"], false);
    assert!(heat.exists());
    // within a looser tolerance: exit 0
    assert_eq!(diff_code(&a, &b, &[&"--rel", &"0.1"]), Some(0));
    // shapes that differ: exit 2, both shapes named
    let c = dir.path().join("c.npy");
    write_npy(&c, &[6], &[0.0; 6], Dtype::F64).unwrap();
    let err = run_code(2, &[&"diff", &a, &c]);
    assert!(err.contains("[2, 3]") && err.contains("[6]"), "{err}");
    // unreadable input: exit 2
    run_code(2, &[&"diff", &"missing.npy", &c]);
}

#[test]
fn diff_images_per_channel_and_channel_mismatch() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.exr");
    let b = dir.path().join("b.exr");
    let c = dir.path().join("c.exr");
    let r = [1.0f32, 2.0, 3.0, 4.0];
    let g = [0.0f32, 0.0, 0.0, 0.25];
    write_exr(&a, 2, 2, &[("R", &r), ("G", &g)]).unwrap();
    write_exr(&b, 2, 2, &[("R", &r), ("G", &[0.0; 4])]).unwrap();
    write_exr(&c, 2, 2, &[("R", &r)]).unwrap();
    let json = dir.path().join("r.json");
    assert_eq!(diff_code(&a, &b, &[&"--json", &json]), Some(1));
    let rep = read_json(&json);
    assert_eq!(rep["channels"]["R"]["max_abs"], 0.0);
    assert_eq!(rep["channels"]["G"]["max_abs"], 0.25);
    assert_eq!(
        rep["channels"]["G"]["max_abs_index"],
        serde_json::json!([1, 1])
    );
    assert_eq!(rep["max_abs_channel"], "G");
    // identical: ∞ → null
    assert_eq!(rep["channels"]["R"]["psnr"], serde_json::Value::Null);
    // selecting the identical channel only: within tolerance
    assert_eq!(diff_code(&a, &b, &[&"--channels", &"R"]), Some(0));
    assert!(run_code(2, &[&"diff", &a, &c]).contains("channels"));
}

/// Ten elements, three of which differ from the reference by 0.5, 0.2 and 0.05; the expected
/// verdicts are worked out by hand from idiff's rules (see `oracle::report`).
fn ten(dir: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let a = dir.join("a.npy");
    let b = dir.join("b.npy");
    let mut v = [1.0; 10];
    v[1] += 0.5;
    v[4] += 0.2;
    v[7] += 0.05;
    write_npy(&a, &[10], &v, Dtype::F64).unwrap();
    write_npy(&b, &[10], &[1.0; 10], Dtype::F64).unwrap();
    (a, b)
}

#[test]
fn diff_fail_percent_count_hard_fail_and_the_warning_tier() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = ten(dir.path());
    // two elements over 0.1: fail without an allowance
    assert_eq!(diff_code(&a, &b, &[&"--abs", &"0.1"]), Some(1));
    // 20 % of ten elements = 2 allowed: pass; 19 % = 1 allowed: fail
    assert_eq!(
        diff_code(&a, &b, &[&"--fail", &"0.1", &"--fail-percent", &"20"]),
        Some(0)
    );
    assert_eq!(
        diff_code(&a, &b, &[&"--abs", &"0.1", &"--fail-percent", &"19"]),
        Some(1)
    );
    assert_eq!(
        diff_code(&a, &b, &[&"--abs", &"0.1", &"--fail-count", &"2"]),
        Some(0)
    );
    // a hard limit beats the allowance
    assert_eq!(
        diff_code(
            &a,
            &b,
            &[
                &"--abs",
                &"0.1",
                &"--fail-count",
                &"2",
                &"--hard-fail",
                &"0.4"
            ]
        ),
        Some(1)
    );
    // the warning tier: within --abs 1 but three elements over --warn 0.01 → warn, exit 0
    let out = support::run_ok(&[
        &"diff", &a, &b, &"--abs", &"1", &"--warn", &"0.01", &"--json", &"-",
    ]);
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    assert_eq!(r["verdict"], "warn");
    assert_eq!(r["passed"], true);
    assert_eq!(r["warn_count"], 3);
    assert_eq!(r["criteria"]["warn_abs"], 0.01);
    assert_eq!(r["criteria"]["allowed_warnings"], 0);
    assert_eq!(r["criteria"]["allowed_failures"], 0);
    assert!((r["warn_fraction"].as_f64().unwrap() - 0.3).abs() < 1e-15);
    // the text report went to stderr
    assert!(support::stderr(&out).contains("verdict: WARN"));
    // the older keys keep their meaning
    assert_eq!(r["within_tolerance"], true);
    assert_eq!(r["over_tolerance_count"], 0);
    // 30 % warnings allowed: pass
    let out = support::run_ok(&[
        &"--quiet",
        &"diff",
        &a,
        &b,
        &"--abs",
        &"1",
        &"--warn-abs",
        &"0.01",
        &"--warn-percent",
        &"30",
        &"--json",
        &"-",
    ]);
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["verdict"], "pass");
    // no warning criterion: the tier is off (null), the verdict follows within_tolerance
    let json = dir.path().join("r.json");
    assert_eq!(
        diff_code(&a, &b, &[&"--abs", &"1", &"--json", &json]),
        Some(0)
    );
    let r = read_json(&json);
    assert_eq!(r["verdict"], "pass");
    assert_eq!(r["warn_count"], serde_json::Value::Null);
}

#[test]
fn diff_report_provenance_names_version_command_line_and_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = ten(dir.path());
    let json = dir.path().join("r.json");
    run_code(1, &[&"diff", &a, &b, &"--json", &json]);
    let r = read_json(&json);
    let p = &r["provenance"];
    assert_eq!(p["brume_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(p["producer"], "brume");
    let args: Vec<&str> = p["command_line"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(args[1], "diff");
    assert!(args.contains(&"--json"));
    assert_eq!(
        p["inputs"],
        serde_json::json!([a.display().to_string(), b.display().to_string()])
    );
    assert_eq!(r["schema_version"], 1);
}

#[test]
fn diff_options_and_budgets_are_validated() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = ten(dir.path());
    for (flag, value, name) in [
        ("--abs", "-1", "--abs"),
        ("--rel", "NaN", "--rel"),
        ("--fail-percent", "150", "--fail-percent"),
        ("--hard-fail", "inf", "--hard-fail"),
        ("--warn-rel", "-0.5", "--warn-rel"),
        ("--heatmap-max", "0", "--heatmap-max"),
    ] {
        let arg = format!("{flag}={value}");
        let err = run_code(2, &[&"diff", &a, &b, &arg]);
        assert!(err.contains(name) && err.contains(value), "{arg}: {err}");
    }
    // a budget with a negative or NaN element: exit 2, the index named
    let bud = dir.path().join("bud.npy");
    let mut v = [0.0; 10];
    v[6] = -1e-3;
    write_npy(&bud, &[10], &v, Dtype::F64).unwrap();
    let err = run_code(2, &[&"diff", &a, &b, &"--budget", &bud]);
    assert!(err.contains("[6]") && err.contains("bud.npy"), "{err}");
    v[6] = f64::NAN;
    write_npy(&bud, &[10], &v, Dtype::F64).unwrap();
    let err = run_code(2, &[&"diff", &a, &b, &"--budget", &bud]);
    assert!(err.contains("[6]") && err.contains("NaN"), "{err}");
    // a valid budget lifting the two large differences: within --abs 0.1
    let mut v = [0.0; 10];
    v[1] = 0.5;
    v[4] = 0.2;
    write_npy(&bud, &[10], &v, Dtype::F64).unwrap();
    assert_eq!(
        diff_code(&a, &b, &[&"--abs", &"0.1", &"--budget", &bud]),
        Some(0)
    );
}

#[test]
fn diff_heatmap_scale_legend_and_difference_images() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.exr");
    let b = dir.path().join("b.exr");
    let r = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0];
    let g = [0.0f32, 0.0, 0.0, 0.25, 0.0, -0.5];
    write_exr(&a, 3, 2, &[("R", &r), ("G", &g)]).unwrap();
    write_exr(&b, 3, 2, &[("R", &r), ("G", &[0.0; 6])]).unwrap();
    // the bare heatmap: one pixel per element, white at the fixed scale 0.25
    let bare = dir.path().join("bare.png");
    run_code(
        1,
        &[
            &"diff",
            &a,
            &b,
            &"--heatmap",
            &bare,
            &"--heatmap-max",
            &"0.25",
            &"--no-legend",
        ],
    );
    let f = brume::io::read_field(&bare).unwrap();
    assert_eq!(f.shape, vec![2, 3]);
    // pixel (1, 0): |Δ| = 0.25 = the scale → white; (1, 2): 0.5 saturates → white;
    // (0, 0): 0 → black
    for c in 0..3 {
        assert_eq!(f.channels[c].1[3], 1.0);
        assert_eq!(f.channels[c].1[5], 1.0);
        assert_eq!(f.channels[c].1[0], 0.0);
    }
    // automatic scale 0.5: 0.25 is half way, the ramp's 1.5/3 → (255, 128, 0)
    run_code(1, &[&"diff", &a, &b, &"--heatmap", &bare, &"--no-legend"]);
    let f = brume::io::read_field(&bare).unwrap();
    assert_eq!(f.channels[0].1[3], 1.0);
    assert_eq!((f.channels[1].1[3] * 255.0).round(), 128.0);
    assert_eq!(f.channels[2].1[3], 0.0);
    // with the legend: at least 480 pixels wide, taller than the magnified map
    let legend = dir.path().join("legend.png");
    run_code(1, &[&"diff", &a, &b, &"--heatmap", &legend]);
    let f = brume::io::read_field(&legend).unwrap();
    assert!(f.shape[1] >= 480 && f.shape[0] > 2 * 160, "{:?}", f.shape);
    // the float difference image: signed and absolute, EXR and npy
    let exr = dir.path().join("d.exr");
    run_code(1, &[&"diff", &a, &b, &"--diff-image", &exr, &"--signed"]);
    let d = brume::io::read_exr(&exr).unwrap();
    assert_eq!(d.channel("G").unwrap(), &[0.0, 0.0, 0.0, 0.25, 0.0, -0.5]);
    assert_eq!(d.channel("R").unwrap(), &[0.0; 6]);
    let npy = dir.path().join("d.npy");
    run_code(1, &[&"diff", &a, &b, &"--diff-image", &npy]);
    let d = brume::io::read_npy(&npy).unwrap();
    assert_eq!(d.shape, vec![2, 3, 2]);
    // channels in the inputs' order (EXR files list them sorted: G, R), absolute values
    assert_eq!(d.data[2 * 5], 0.5);
    assert_eq!(d.data[2 * 3], 0.25);
    // rank 1 arrays cannot be an EXR
    let x = dir.path().join("x.npy");
    write_npy(&x, &[3], &[1.0, 2.0, 3.0], Dtype::F64).unwrap();
    let err = run_code(2, &[&"diff", &x, &x, &"--diff-image", &exr]);
    assert!(err.contains("rank 2"), "{err}");
}
