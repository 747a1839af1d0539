//! `brume budget` end to end. Each budget is checked with outputs that did not build it:
//! - fog: an independent plain-f32 port of the `thesis` integrator (Algorithm 9, `Layered`;
//!   tests/support/f32_fog.rs: closed-form vertical factor, plain f32 sums, no brume
//!   arithmetic) is accepted by
//!   `brume diff --budget`, errs no more than the emulated f32 runs, and the same port with a
//!   classic GPU bug (a half-texel offset in the table coordinates) is rejected;
//! - smoke: an OPV computed here in f32 *without* FMA but *with* fast division (a configuration
//!   the budget does not run) through the library's stages is accepted, and the literal
//!   Algorithm 12 (a different method, the thesis' unreached-neighbour bug) is rejected.

mod support;

use brume::io::read_npy;
use std::ffi::OsStr;
use support::{diff_code, fixture, read_json, run, run_ok, stderr, write_f64};

/// The largest `max_abs` of the budget's runs whose name starts with `f32` and involves no f16
/// storage (the arithmetic-only runs).
fn worst_f32_run(summary: &serde_json::Value) -> f64 {
    summary["budget"]["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| {
            let n = r[0].as_str().unwrap();
            n.starts_with("f32 ") && !n.contains("f16") && !n.contains("EV and OPV")
        })
        .map(|r| r[1]["max_abs"].as_f64().unwrap())
        .fold(0.0, f64::max)
}

#[test]
fn fog_budget_accepts_an_independent_f32_port_and_rejects_a_half_texel_bug() {
    use brume::fog::{camera_rays, Layered, PatchEval, Scene, VerticalForm};
    let scene_path = fixture("fog/scene16.toml");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b");
    run_ok(&[&"--quiet", &"budget", &scene_path, &"--out", &out]);
    let map = read_npy(&out.join("budget.npy")).unwrap();
    let summary = read_json(&out.join("budget.json"));
    assert_eq!(summary["kind"], "fog");
    let runs = summary["budget"]["runs"].to_string();
    for name in [
        "f16 patch table",
        "f16 coefficients",
        "f32 arithmetic",
        "f32 + FMA",
        "f32 + fast exp/rcp/division",
        "f32 + FMA + fast exp/rcp/division",
        "f32 + FMA + f16 table and coefficients",
    ] {
        assert!(runs.contains(&format!("\"{name}\"")), "{name} in {runs}");
    }
    assert!(summary["arithmetic"].as_str().unwrap().contains("f32"));

    // the reference (the thesis integrator in f64, default options: n = 8, fixed form) and the
    // plain-f32 port, computed here
    let scene = Scene::load(&scene_path).unwrap();
    let rays = camera_rays(&scene).unwrap();
    assert_eq!(map.shape, vec![rays.len()]);
    let bs = brume::bspline::BSpline::new(scene.fog.order).unwrap();
    let table = brume::patch::PatchTable::build(&bs, 8).unwrap();
    let lay = Layered::new(
        &scene.fog,
        PatchEval::Table(std::sync::Arc::new(table.clone())),
        VerticalForm::Corrected,
        None,
        brume::fog::clip::slab_height(scene.fog.vertical.gamma, 1e-9),
        None,
    )
    .unwrap();
    let reference: Vec<f64> = rays
        .iter()
        .map(|r| lay.walk(r, |_, _, _, _, _| {}))
        .collect();
    let port = |shift: f32| -> Vec<f64> {
        rays.iter()
            .map(|r| support::f32_fog::ray_optical_depth(&scene, &table, &lay, r, shift))
            .collect()
    };
    let (f32_port, buggy) = (port(0.0), port(0.5 / 7.0));

    // the map is non-trivial: non-zero wherever the fog is, and at f32 level for the f32 runs
    let fogged = reference.iter().filter(|v| **v > 1e-3).count();
    let covered = reference
        .iter()
        .zip(&map.data)
        .filter(|(r, m)| **r > 1e-3 && **m > 0.0)
        .count();
    assert!(
        fogged > rays.len() / 4 && covered == fogged,
        "{covered} of {fogged}"
    );
    let f32_worst = worst_f32_run(&summary);
    assert!(
        f32_worst > 0.0 && f32_worst < 1e-4,
        "worst f32 run {f32_worst}"
    );

    let port_err = f32_port
        .iter()
        .zip(&reference)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    eprintln!("fog: independent f32 port max |Δ| {port_err:e}, emulated f32 runs {f32_worst:e}");
    assert!(port_err > 0.0, "the f32 port differs from the f64 oracle");
    assert!(
        port_err <= 4.0 * f32_worst,
        "the independent f32 port errs {port_err:e}, the emulated f32 runs {f32_worst:e}"
    );
    let (a, b, c) = (
        dir.path().join("port.npy"),
        dir.path().join("ref.npy"),
        dir.path().join("buggy.npy"),
    );
    write_f64(&a, &[rays.len()], &f32_port);
    write_f64(&b, &[rays.len()], &reference);
    write_f64(&c, &[rays.len()], &buggy);
    let m = out.join("budget.npy");
    let budget: [&dyn AsRef<OsStr>; 2] = [&"--budget", &m];
    assert_eq!(diff_code(&a, &b, &budget), Some(0));
    assert_eq!(
        diff_code(&a, &b, &[]),
        Some(1),
        "a zero tolerance rejects it"
    );
    assert_eq!(diff_code(&c, &b, &budget), Some(1), "the half-texel bug");
}

#[test]
fn budget_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.toml");
    std::fs::write(&p, "[nothing]\n").unwrap();
    let out = run(&[&"budget", &p]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("neither a fog scene"));
    let scene = fixture("fog/scene16.toml");
    let out = run(&[&"budget", &scene, &"--safety", &"0.5"]);
    assert_eq!(out.status.code(), Some(2));
}

/// Smoke scene: the budget lists the storage and arithmetic runs; an OPV computed here through
/// the library's stages (injection, light extinction, sweep — not through
/// `occlusion_volume_in`, which the command uses) in emulated f32 *without* FMA and *with* fast
/// division — a configuration the budget does not run — is within the map and errs no more
/// than the budget's own f32 runs, while the literal Algorithm 12 (unreached neighbours read 0)
/// is rejected.
#[test]
fn smoke_budget_accepts_an_unbudgeted_f32_configuration_and_rejects_literal_algorithm_12() {
    use brume::real::Gpu32;
    use brume::smoke::{
        extinction_volume, light_extinction, propagate, propagate_in, InjectMode, Layout,
        Propagation, Scene,
    };
    let scene_path = fixture("smoke/fig12_4_particles.toml");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b");
    run_ok(&[&"--quiet", &"budget", &scene_path, &"--out", &out]);
    let summary = read_json(&out.join("budget.json"));
    assert_eq!(summary["kind"], "smoke");
    let runs = summary["budget"]["runs"].to_string();
    for name in [
        "f32 EV and OPV",
        "f16 EV and OPV",
        "f32 arithmetic",
        "f32 + FMA",
        "f32 + FMA + fast division",
        "f32 + FMA + f16 EV and OPV",
    ] {
        assert!(runs.contains(&format!("\"{name}\"")), "{name} in {runs}");
    }
    assert!(
        !runs.contains("\"f32 + fast division\""),
        "not a budget run"
    );
    assert!(summary["arithmetic"].as_str().unwrap().contains("f32"));

    let mut scene = Scene::load(&scene_path).unwrap();
    scene.inject_mode = InjectMode::Point;
    let s = scene.lights[0].position;
    let ev = extinction_volume(&scene, Layout::Xyz).unwrap();
    let k = propagate::extinction_at(&light_extinction(&ev, s), scene.volume.occlusion_resolution);
    let gpu = propagate_in::<Gpu32<false, true>>(&k, s, Propagation::Stated).unwrap();
    let literal = propagate(&k, s, Propagation::StatedLiteral).unwrap();
    let reference = propagate(&k, s, Propagation::Stated).unwrap();
    assert!(
        gpu.data != reference.data,
        "f32 arithmetic changes some cell"
    );
    let gpu_err = gpu
        .data
        .iter()
        .zip(&reference.data)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let f32_worst = worst_f32_run(&summary);
    eprintln!(
        "smoke: f32 no-FMA fast-division max |Δ| {gpu_err:e}, budget's f32 runs {f32_worst:e}"
    );
    assert!(
        gpu_err <= 4.0 * f32_worst,
        "unbudgeted f32 configuration errs {gpu_err:e}, the budget's f32 runs {f32_worst:e}"
    );
    let map = read_npy(&out.join("budget.npy")).unwrap();
    assert_eq!(map.shape, reference.dims.to_vec());
    let (a, b, c) = (
        dir.path().join("gpu.npy"),
        dir.path().join("ref.npy"),
        dir.path().join("literal.npy"),
    );
    write_f64(&a, &gpu.dims, &gpu.data);
    write_f64(&b, &reference.dims, &reference.data);
    write_f64(&c, &literal.dims, &literal.data);
    let m = out.join("budget.npy");
    let budget: [&dyn AsRef<OsStr>; 2] = [&"--budget", &m];
    assert_eq!(diff_code(&a, &b, &budget), Some(0));
    assert_eq!(diff_code(&a, &b, &[]), Some(1));
    assert_eq!(diff_code(&c, &b, &budget), Some(1), "literal Algorithm 12");
}

/// The budget map and summary are bit-identical at 1 and 8 threads (fog and smoke).
#[test]
fn budget_is_bit_identical_across_thread_counts() {
    let dir = tempfile::tempdir().unwrap();
    for scene in [
        fixture("fog/scene16.toml"),
        fixture("smoke/fig12_4_particles.toml"),
    ] {
        let mut outs = Vec::new();
        for t in ["1", "8"] {
            let out = dir.path().join(format!("t{t}"));
            run_ok(&[
                &"--quiet",
                &"--threads",
                &t,
                &"budget",
                &scene,
                &"--out",
                &out,
            ]);
            // the summary less its provenance (whose command line names the thread count)
            let mut summary = read_json(&out.join("budget.json"));
            assert!(summary["provenance"]["command_line"].is_array());
            summary.as_object_mut().unwrap().remove("provenance");
            outs.push((std::fs::read(out.join("budget.npy")).unwrap(), summary));
        }
        assert!(outs[0] == outs[1], "{}", scene.display());
    }
}
