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
