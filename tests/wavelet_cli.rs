//! `brume wavelet ...` end to end: the directory contract, input formats, and bad input.

mod support;

use brume::io::{self, Dtype};
use std::ffi::OsStr;
use std::path::Path;

/// `brume wavelet decompose DIR/input --basis B --levels L --boundary BD extra… --out DIR/out`:
/// success and the output's text.
fn decompose(
    d: &Path,
    input: &str,
    [basis, levels, boundary]: [&str; 3],
    extra: &[&str],
    out: &str,
) -> (bool, String) {
    let (i, o) = (d.join(input), d.join(out));
    let mut args: Vec<&dyn AsRef<OsStr>> = vec![
        &"wavelet",
        &"decompose",
        &i,
        &"--basis",
        &basis,
        &"--levels",
        &levels,
        &"--boundary",
        &boundary,
    ];
    args.extend(extra.iter().map(|e| e as &dyn AsRef<OsStr>));
    args.extend([&"--out" as &dyn AsRef<OsStr>, &o]);
    let r = support::run(&args);
    (r.status.success(), support::text(&r))
}

/// `brume wavelet CMD DIR/input --out DIR/out` (reconstruct, deconstruct).
fn wavelet(d: &Path, cmd: &str, input: &str, out: &str) -> (bool, String) {
    let r = support::run(&[&"wavelet", &cmd, &d.join(input), &"--out", &d.join(out)]);
    (r.status.success(), support::text(&r))
}

fn map(n0: usize, n1: usize) -> Vec<f64> {
    (0..n0 * n1)
        .map(|i| ((i * 7919) % 101) as f64 / 100.0)
        .collect()
}

#[test]
fn decompose_reconstruct_npy_roundtrip_and_layout() {
    let d = tempfile::tempdir().unwrap();
    let x = map(16, 24);
    io::write_npy(&d.path().join("m.npy"), &[16, 24], &x, Dtype::F64).unwrap();
    let (ok, text) = decompose(
        d.path(),
        "m.npy",
        ["quadratic", "2", "periodic"],
        &[],
        "pyr",
    );
    assert!(ok, "{text}");
    let man: serde_json::Value = io::read_json(&d.path().join("pyr/manifest.json")).unwrap();
    assert_eq!(man["schema_version"], 1);
    assert_eq!(man["m"], 3);
    assert_eq!(man["ordering"], "alternating");
    let files: Vec<String> = man["layers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["file"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        files,
        [
            "approx.npy",
            "detail_0_phi_psi.npy",
            "detail_0_psi_phi.npy",
            "detail_0_psi_psi.npy",
            "detail_1_phi_psi.npy",
            "detail_1_psi_phi.npy",
            "detail_1_psi_psi.npy"
        ]
    );
    let a = io::read_npy(&d.path().join("pyr/detail_1_psi_phi.npy")).unwrap();
    assert_eq!(a.shape, vec![8, 12]);
    let (ok, text) = wavelet(d.path(), "reconstruct", "pyr", "r.npy");
    assert!(ok, "{text}");
    let r = io::read_npy(&d.path().join("r.npy")).unwrap();
    assert_eq!(r.shape, vec![16, 24]);
    let err = r
        .data
        .iter()
        .zip(&x)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(err <= 1e-14, "{err}");
    // deconstruct
    let (ok, text) = wavelet(d.path(), "deconstruct", "pyr", "dec");
    assert!(ok, "{text}");
    assert!(d.path().join("dec/p_det_2.npy").exists() && d.path().join("dec/p_app_0.npy").exists());
}

#[test]
fn zero_mode_manifest_records_r_and_offsets_f32_storage() {
    let d = tempfile::tempdir().unwrap();
    let x: Vec<f64> = vec![1.0; 16];
    io::write_npy(&d.path().join("c.npy"), &[16], &x, Dtype::F32).unwrap();
    let (ok, text) = decompose(
        d.path(),
        "c.npy",
        ["linear", "1", "zero"],
        &["--precision", "f32"],
        "z",
    );
    assert!(ok, "{text}");
    let man: serde_json::Value = io::read_json(&d.path().join("z/manifest.json")).unwrap();
    let r = man["r"].as_f64().unwrap();
    assert!(r > 0.1 && r < 0.3, "{r}");
    assert_eq!(man["layers"][0]["offset"], serde_json::json!([-1]));
    assert_eq!(man["layers"][1]["file"], "detail_0.npy");
    let a = io::read_npy(&d.path().join("z/approx.npy")).unwrap();
    assert_eq!(a.dtype, Dtype::F32);
    assert_eq!(a.shape, vec![9]);
    // --tolerance widens the margin until r ≤ tol
    let (ok, text) = decompose(
        d.path(),
        "c.npy",
        ["linear", "1", "zero"],
        &["--tolerance", "1e-9"],
        "z2",
    );
    assert!(ok, "{text}");
    let man: serde_json::Value = io::read_json(&d.path().join("z2/manifest.json")).unwrap();
    assert!(man["r"].as_f64().unwrap() <= 1e-9);
    assert!(man["margin"].as_u64().unwrap() >= 1);
}

#[test]
fn png_and_exr_inputs() {
    let d = tempfile::tempdir().unwrap();
    // 8-bit grayscale PNG: value = v / 255, row 0 = array row 0
    let mut img = image::GrayImage::new(8, 4);
    for (x, y, px) in img.enumerate_pixels_mut() {
        px.0 = [(x * 30 + y) as u8];
    }
    img.save(d.path().join("m.png")).unwrap();
    let (ok, text) = decompose(d.path(), "m.png", ["haar", "2", "periodic"], &[], "png");
    assert!(ok, "{text}");
    let a = io::read_npy(&d.path().join("png/approx.npy")).unwrap();
    // Haar approx over 4×4 blocks: the mean of v/255 over each block
    let mean0: f64 = (0..4)
        .flat_map(|y| (0..4).map(move |x| (x * 30 + y) as f64 / 255.0))
        .sum::<f64>()
        / 16.0;
    assert!((a.data[0] - mean0).abs() <= 1e-15, "{} {mean0}", a.data[0]);
    let vals: Vec<f32> = (0..32).map(|i| i as f32 * 0.25).collect();
    io::write_exr(&d.path().join("m.exr"), 8, 4, &[("Y", &vals)]).unwrap();
    let (ok, text) = decompose(d.path(), "m.exr", ["linear", "2", "periodic"], &[], "exr");
    assert!(ok, "{text}");
}

#[test]
fn bad_input_is_refused_with_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    let mut x = map(8, 8);
    x[3 * 8 + 5] = f64::NAN;
    io::write_npy(&d.path().join("nan.npy"), &[8, 8], &x, Dtype::F64).unwrap();
    let (ok, text) = decompose(d.path(), "nan.npy", ["haar", "1", "periodic"], &[], "o");
    assert!(!ok && text.contains("[3, 5]"), "{text}");
    io::write_npy(&d.path().join("m.npy"), &[12, 8], &map(12, 8), Dtype::F64).unwrap();
    let (ok, text) = decompose(d.path(), "m.npy", ["linear", "3", "periodic"], &[], "o");
    assert!(
        !ok && text.contains("multiple of 2^3 = 8") && text.contains("8 or 16"),
        "{text}"
    );
    std::fs::write(d.path().join("junk.npy"), b"not an npy").unwrap();
    let (ok, text) = decompose(d.path(), "junk.npy", ["haar", "1", "periodic"], &[], "o");
    assert!(!ok && text.contains("junk.npy"), "{text}");
    let (ok, text) = decompose(d.path(), "m.npy", ["cubic", "1", "periodic"], &[], "o");
    assert!(!ok && text.contains("basis"), "{text}");
    // a good pyramid, then corrupt it three ways
    let (ok, _) = decompose(d.path(), "m.npy", ["linear", "2", "periodic"], &[], "pyr");
    assert!(ok);
    let mpath = d.path().join("pyr/manifest.json");
    let good = std::fs::read_to_string(&mpath).unwrap();
    std::fs::write(
        &mpath,
        good.replace("\"schema_version\": 1", "\"schema_version\": 7"),
    )
    .unwrap();
    let (ok, text) = wavelet(d.path(), "reconstruct", "pyr", "r.npy");
    assert!(!ok && text.contains("schema_version"), "{text}");
    std::fs::write(&mpath, &good).unwrap();
    io::write_npy(
        &d.path().join("pyr/detail_1_psi_psi.npy"),
        &[3, 4],
        &[0.0; 12],
        Dtype::F64,
    )
    .unwrap();
    let (ok, text) = wavelet(d.path(), "reconstruct", "pyr", "r.npy");
    assert!(!ok && text.contains("detail_1_psi_psi"), "{text}");
    std::fs::remove_file(d.path().join("pyr/detail_1_psi_psi.npy")).unwrap();
    let (ok, text) = wavelet(d.path(), "reconstruct", "pyr", "r.npy");
    assert!(!ok && text.contains("detail_1_psi_psi"), "{text}");
    std::fs::write(
        &mpath,
        good.replace("\"offset\": [\n        0,", "\"offset\": [\n        -1,"),
    )
    .unwrap();
    io::write_npy(
        &d.path().join("pyr/detail_1_psi_psi.npy"),
        &[6, 4],
        &[0.0; 24],
        Dtype::F64,
    )
    .unwrap();
    let (ok, text) = wavelet(d.path(), "reconstruct", "pyr", "r.npy");
    assert!(!ok && text.contains("offset"), "{text}");
    assert!(!d.path().join("r.npy").exists(), "no output on failure");
    // rows-first pyramids are refused by commands that need per-level layers
    let (ok, _) = decompose(
        d.path(),
        "m.npy",
        ["linear", "2", "periodic"],
        &["--ordering", "rows-first"],
        "rf",
    );
    assert!(ok);
    let (ok, text) = wavelet(d.path(), "deconstruct", "rf", "x");
    assert!(!ok && text.contains("rows-first"), "{text}");
}

#[test]
fn periodization_names_the_periodic_mode() {
    // PyWavelets' name for brume's periodic mode: the same layers, bit for bit
    let d = tempfile::tempdir().unwrap();
    let x = map(16, 8);
    io::write_npy(&d.path().join("m.npy"), &[16, 8], &x, Dtype::F64).unwrap();
    for (mode, out) in [("periodic", "a"), ("periodization", "b")] {
        let (ok, text) = decompose(d.path(), "m.npy", ["linear", "2", mode], &[], out);
        assert!(ok, "{mode}: {text}");
    }
    let names: Vec<_> = std::fs::read_dir(d.path().join("a"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().ends_with(".npy"))
        .collect();
    assert!(names.len() > 3, "{names:?}");
    for n in names {
        let a = std::fs::read(d.path().join("a").join(&n)).unwrap();
        let b = std::fs::read(d.path().join("b").join(&n)).unwrap();
        assert_eq!(a, b, "{n:?}");
    }
    let (ok, text) = decompose(d.path(), "m.npy", ["linear", "2", "symmetric"], &[], "c");
    assert!(!ok && text.contains("periodization"), "{text}");
}
