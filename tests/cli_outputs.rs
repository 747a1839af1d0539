//! Render outputs end to end: `.npy` renders with their layout sidecars (fog and smoke), the
//! provenance in EXR headers and JSON sidecars, and fog scenes without a `[camera]`.

mod support;

use std::path::Path;
use support::{fixture, read_json, run_code, run_ok};

/// The fixture fog scene and its fogmap copied into `dir`, with the `[camera]` table dropped
/// when `camera` is false.
fn fog_scene(dir: &Path, camera: bool) -> std::path::PathBuf {
    let text = std::fs::read_to_string(fixture("fog/scene16.toml")).unwrap();
    let text = if camera {
        text
    } else {
        let i = text.find("[camera]").unwrap();
        let j = text[i..].find("[ground]").unwrap() + i;
        format!("{}{}", &text[..i], &text[j..])
    };
    std::fs::copy(fixture("fog/fogmap16.npy"), dir.join("fogmap16.npy")).unwrap();
    let p = dir.join(if camera { "cam.toml" } else { "nocam.toml" });
    std::fs::write(&p, text).unwrap();
    p
}

/// Reference: the EXR render of the same scene, read back channel by channel (the .npy holds the
/// same f32 values, interleaved [H, W, C]).
#[test]
fn fog_render_as_npy_matches_the_exr_and_describes_its_layout() {
    let dir = tempfile::tempdir().unwrap();
    let scene = fog_scene(dir.path(), true);
    let exr = dir.path().join("r.exr");
    let npy = dir.path().join("r.npy");
    run_ok(&[&"--quiet", &"fog", &"render", &scene, &"--out", &exr]);
    run_ok(&[&"--quiet", &"fog", &"render", &scene, &"--out", &npy]);
    let e = brume::io::read_exr(&exr).unwrap();
    let a = brume::io::read_npy(&npy).unwrap();
    assert_eq!(a.shape, vec![32, 48, 5]);
    assert_eq!(a.dtype, brume::io::Dtype::F32);
    let side = read_json(&dir.path().join("r.json"));
    assert_eq!(side["schema_version"], 1);
    let names: Vec<String> = side["layout"]["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        names,
        ["R", "G", "B", "optical_depth", "transmittance"].map(String::from)
    );
    assert_eq!(side["layout"]["shape"], serde_json::json!([32, 48, 5]));
    assert_eq!(
        side["layout"]["axes"],
        serde_json::json!(["y", "x", "channel"])
    );
    assert_eq!(side["layout"]["dtype"], "f32");
    assert_eq!(side["layout"]["row0"], "top");
    assert_eq!(side["provenance"]["inputs"][0], scene.display().to_string());
    for (c, name) in names.iter().enumerate() {
        let ch = e.channel(name).unwrap();
        for i in 0..32 * 48 {
            assert_eq!(a.data[i * 5 + c], f64::from(ch[i]), "{name} at {i}");
        }
    }
    // f64 on request: the f32 values are the f64 ones rounded
    let npy64 = dir.path().join("r64.npy");
    run_ok(&[
        &"--quiet", &"fog", &"render", &scene, &"--out", &npy64, &"--dtype", &"f64",
    ]);
    let b = brume::io::read_npy(&npy64).unwrap();
    assert_eq!(b.dtype, brume::io::Dtype::F64);
    for (x, y) in a.data.iter().zip(&b.data) {
        assert_eq!(*x, *y as f32 as f64);
    }
    // the PNG preview is written beside either output
    assert!(dir.path().join("r.png").exists());
}

#[test]
fn smoke_render_as_npy_has_three_channels() {
    let dir = tempfile::tempdir().unwrap();
    let npy = dir.path().join("s.npy");
    run_ok(&[
        &"--quiet",
        &"smoke",
        &"render",
        &fixture("smoke/fig12_6_glow.toml"),
        &"--out",
        &npy,
    ]);
    let a = brume::io::read_npy(&npy).unwrap();
    assert_eq!(a.shape, vec![48, 48, 3]);
    let side = read_json(&dir.path().join("s.json"));
    assert_eq!(
        side["layout"]["channels"],
        serde_json::json!(["R", "G", "B"])
    );
    assert!(a.data.iter().all(|v| v.is_finite() && *v >= 0.0));
}

/// Reference: the exr crate's own header reader.
#[test]
fn exr_renders_carry_their_provenance() {
    let dir = tempfile::tempdir().unwrap();
    let scene = fog_scene(dir.path(), true);
    let exr = dir.path().join("r.exr");
    run_ok(&[&"--quiet", &"fog", &"render", &scene, &"--out", &exr]);
    let meta = exr::meta::MetaData::read_from_file(&exr, false).unwrap();
    let (_, v) = meta.headers[0]
        .own_attributes
        .other
        .iter()
        .find(|(k, _)| k.to_string() == "brume:provenance")
        .expect("a provenance attribute");
    let exr::meta::attribute::AttributeValue::Text(t) = v else {
        panic!("{v:?}")
    };
    let p: serde_json::Value = serde_json::from_str(&t.to_string()).unwrap();
    assert_eq!(p["brume_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(p["inputs"][0], scene.display().to_string());
    assert_eq!(p["command_line"][1], "--quiet");
    assert_eq!(p["command_line"][2], "fog");
}

/// A scene without `[camera]` gives optical depths of given rays (the same values as with the
/// camera: the camera plays no part in them), and a clear error when asked to render.
#[test]
fn fog_scenes_need_a_camera_only_to_render() {
    let dir = tempfile::tempdir().unwrap();
    let with = fog_scene(dir.path(), true);
    let without = fog_scene(dir.path(), false);
    let rays = dir.path().join("rays.npy");
    run_ok(&[&"--quiet", &"fog", &"rays", &with, &"--out", &rays]);
    let (t1, t2) = (dir.path().join("t1.npy"), dir.path().join("t2.npy"));
    for (s, t) in [(&with, &t1), (&without, &t2)] {
        run_ok(&[
            &"--quiet",
            &"fog",
            &"optical-depth",
            s,
            &"--rays",
            &rays,
            &"--out",
            t,
        ]);
    }
    let (a, b) = (
        brume::io::read_npy(&t1).unwrap(),
        brume::io::read_npy(&t2).unwrap(),
    );
    assert_eq!(a.data.len(), 48 * 32);
    assert!(a
        .data
        .iter()
        .zip(&b.data)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a.data.iter().any(|&v| v > 0.0));
    // rendering or making camera rays needs the camera: exit 2, the file and key named
    let out = dir.path().join("r.exr");
    let err = run_code(2, &[&"fog", &"render", &without, &"--out", &out]);
    assert!(
        err.contains("nocam.toml") && err.contains("camera"),
        "{err}"
    );
    let err = run_code(2, &[&"fog", &"rays", &without, &"--out", &rays]);
    assert!(err.contains("camera"), "{err}");
}
