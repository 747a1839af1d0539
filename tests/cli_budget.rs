//! `brume budget` end to end: the tolerance map it writes accepts an output stored in 16-bit
//! floats (computed here through the library, independently of the command) under
//! `brume diff --budget`, while a zero tolerance rejects it.

use brume::fog::{camera_rays, optical_depth, Integrator, IntegratorOptions, Scene};
use brume::io::{read_npy, write_npy, Dtype};
use std::path::Path;
use std::process::Command;

fn brume() -> Command {
    Command::new(env!("CARGO_BIN_EXE_brume"))
}

#[test]
fn budget_map_accepts_f16_coefficients_and_diff_uses_it() {
    let scene_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fog/scene16.toml");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b");
    let st = brume()
        .args(["--quiet", "budget"])
        .arg(&scene_path)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let map = read_npy(&out.join("budget.npy")).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("budget.json")).unwrap()).unwrap();
    assert_eq!(summary["kind"], "fog");
    assert!(summary["budget"]["runs"].as_array().unwrap().len() >= 2);

    // the reference and a GPU-like output, computed through the library
    let scene = Scene::load(&scene_path).unwrap();
    let rays = camera_rays(&scene);
    assert_eq!(map.shape, vec![rays.len()]);
    let thesis = Integrator::parse("thesis", &IntegratorOptions::default()).unwrap();
    let reference = optical_depth(&scene, &rays, &thesis).unwrap();
    let mut f16 = scene.clone();
    for layer in f16.fog.layers.iter_mut() {
        for c in layer.coefs.iter_mut() {
            *c = half::f16::from_f64(*c).to_f64();
        }
    }
    let gpu = optical_depth(&f16, &rays, &thesis).unwrap();
    assert!(
        gpu != reference,
        "16-bit storage changes some optical depth"
    );
    let (a, b) = (dir.path().join("gpu.npy"), dir.path().join("ref.npy"));
    write_npy(&a, &[gpu.len()], &gpu, Dtype::F64).unwrap();
    write_npy(&b, &[reference.len()], &reference, Dtype::F64).unwrap();
    let within = brume()
        .args(["--quiet", "diff"])
        .arg(&a)
        .arg(&b)
        .arg("--budget")
        .arg(out.join("budget.npy"))
        .status()
        .unwrap();
    assert_eq!(within.code(), Some(0));
    let strict = brume()
        .args(["--quiet", "diff"])
        .arg(&a)
        .arg(&b)
        .status()
        .unwrap();
    assert_eq!(strict.code(), Some(1));
}

#[test]
fn budget_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.toml");
    std::fs::write(&p, "[nothing]\n").unwrap();
    let out = brume().arg("budget").arg(&p).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("neither a fog scene"));
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fog/scene16.toml");
    let out = brume()
        .arg("budget")
        .arg(&scene)
        .args(["--safety", "0.5"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}
