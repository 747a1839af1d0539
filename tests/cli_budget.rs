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

/// Smoke scene: the budget lists the storage and arithmetic runs, and an OPV computed here in
/// emulated f32 + FMA through the library's stages (injection, light extinction, sweep — not
/// through `occlusion_volume_in`, which the command uses) is within the map under
/// `brume diff --budget`, while it differs from the f64 reference (so a zero tolerance rejects
/// it).
#[test]
fn smoke_budget_lists_arithmetic_runs_and_accepts_f32_fma_opv() {
    use brume::real::Gpu32;
    use brume::smoke::{
        extinction_volume, light_extinction, propagate, propagate_in, InjectMode, Layout, Method,
        Scene,
    };
    let scene_path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smoke/fig12_4_particles.toml");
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
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("budget.json")).unwrap()).unwrap();
    assert_eq!(summary["kind"], "smoke");
    let runs = summary["budget"]["runs"].to_string();
    for name in [
        "f32 EV and OPV",
        "f16 EV and OPV",
        "f32 arithmetic",
        "f32 + FMA",
        "f32 + FMA + f16 EV and OPV",
    ] {
        assert!(runs.contains(&format!("\"{name}\"")), "{name} in {runs}");
    }
    assert!(summary["arithmetic"].as_str().unwrap().contains("f32"));

    let mut scene = Scene::load(&scene_path).unwrap();
    scene.inject_mode = InjectMode::Point;
    let s = scene.lights[0].position;
    let ev = extinction_volume(&scene, Layout::Xyz).unwrap();
    let k = propagate::extinction_at(&light_extinction(&ev, s), scene.volume.occlusion_resolution);
    let gpu = propagate_in::<Gpu32<true, false>>(&k, s, Method::FlagAware).unwrap();
    let reference = propagate(&k, s, Method::FlagAware).unwrap();
    assert!(
        gpu.data != reference.data,
        "f32 arithmetic changes some cell"
    );
    let map = read_npy(&out.join("budget.npy")).unwrap();
    assert_eq!(map.shape, reference.dims.to_vec());
    let (a, b) = (dir.path().join("gpu.npy"), dir.path().join("ref.npy"));
    write_npy(&a, &gpu.dims, &gpu.data, Dtype::F64).unwrap();
    write_npy(&b, &reference.dims, &reference.data, Dtype::F64).unwrap();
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
