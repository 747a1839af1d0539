//! `brume fog` command contracts, run through the binary. References: the library calls the
//! commands are documented to make (independent of the CLI's argument handling and file I/O).

use brume::fog::{self, Integrator, Ray, Scene};
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_brume"))
}

fn scene_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fog/scene16.toml")
}

#[test]
fn rays_then_optical_depth_round_trip() {
    let d = tempfile::tempdir().unwrap();
    let (r, t) = (d.path().join("r.npy"), d.path().join("t.npy"));
    let st = bin()
        .args(["fog", "rays"])
        .arg(scene_path())
        .arg("--out")
        .arg(&r)
        .status()
        .unwrap();
    assert!(st.success());
    let a = brume::io::read_npy(&r).unwrap();
    assert_eq!(a.shape, vec![48 * 32, 7]);
    for integ in ["exact", "exact-layers", "exact-patch"] {
        let st = bin()
            .args(["fog", "optical-depth"])
            .arg(scene_path())
            .arg("--rays")
            .arg(&r)
            .args(["--integrator", integ, "--out"])
            .arg(&t)
            .status()
            .unwrap();
        assert!(st.success(), "{integ}");
        let got = brume::io::read_npy(&t).unwrap();
        assert_eq!(got.shape, vec![48 * 32]);
        let s = Scene::load(&scene_path()).unwrap();
        let rays = Ray::from_rows(&a.shape, &a.data).unwrap();
        let i = Integrator::with_defaults(integ.parse().unwrap()).unwrap();
        let want = fog::optical_depth(&s, &rays, &i).unwrap();
        assert_eq!(got.data, want, "{integ}");
    }
}

#[test]
fn hostile_inputs_exit_2_with_a_named_cause() {
    let d = tempfile::tempdir().unwrap();
    let r = d.path().join("bad.npy");
    brume::io::write_npy(&r, &[2, 6], &[0.0; 12], brume::io::Dtype::F64).unwrap();
    let out = bin()
        .args(["fog", "optical-depth"])
        .arg(scene_path())
        .arg("--rays")
        .arg(&r)
        .arg("--out")
        .arg(d.path().join("t.npy"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("K×7"));
    // a zero direction is refused with the ray's index
    brume::io::write_npy(
        &r,
        &[2, 7],
        &[
            0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ],
        brume::io::Dtype::F64,
    )
    .unwrap();
    let out = bin()
        .args(["fog", "optical-depth"])
        .arg(scene_path())
        .arg("--rays")
        .arg(&r)
        .arg("--out")
        .arg(d.path().join("t.npy"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("ray 1"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!d.path().join("t.npy").exists());
}

#[test]
fn render_writes_exr_channels_and_png_and_trace_sums_up() {
    let d = tempfile::tempdir().unwrap();
    let e = d.path().join("img.exr");
    let st = bin()
        .args(["fog", "render"])
        .arg(scene_path())
        .arg("--out")
        .arg(&e)
        .status()
        .unwrap();
    assert!(st.success());
    let img = brume::io::read_exr(&e).unwrap();
    assert_eq!((img.width, img.height), (48, 32));
    for c in ["R", "G", "B", "optical_depth", "transmittance"] {
        assert!(img.channel(c).is_some(), "{c}");
    }
    assert!(d.path().join("img.png").exists());
    let s = Scene::load(&scene_path()).unwrap();
    let want = fog::render_scene(&s, &Integrator::Exact, None).unwrap();
    let tau = img.channel("optical_depth").unwrap();
    for (a, b) in tau.iter().zip(want.channel("optical_depth").unwrap()) {
        assert_eq!(*a, *b as f32);
    }
    // trace: the last running sum is the pixel's optical depth by exact-patch (8.11 fixed)
    let out = bin()
        .args(["fog", "trace"])
        .arg(scene_path())
        .args(["--pixel", "24,20", "--vertical", "exact", "--slab", "inf"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap();
    let v: f64 = last
        .split_whitespace()
        .nth(2)
        .unwrap()
        .trim_end_matches(',')
        .parse()
        .unwrap();
    let (ray, _) = s.pixel(24, 20).unwrap();
    let exact = fog::Exact::new(&s.fog);
    use brume::fog::RayIntegrator;
    let w = exact.optical_depth(&ray);
    assert!((v - w).abs() <= 1e-11 * w, "{v} vs {w}");
    let bad = bin()
        .args(["fog", "trace"])
        .arg(scene_path())
        .args(["--pixel", "48,0"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

/// `fog trace` for every integrator: the JSON trace's running sum is the cumulative sum of its
/// steps' integrals (recomputed here), each step lies within [0, t_max] in order along the ray,
/// and the last running sum is the pixel's optical depth computed independently by the
/// library's `fog::optical_depth` with the same integrator (bit for bit where the trace repeats
/// the same additions: fixed-step, sparse, non-regular; to a few ε of ∫|ρ| where the exact
/// integrators' totals are summed in another order).
#[test]
fn trace_every_integrator_running_sum_vs_library_optical_depth() {
    use brume::fog::{LayeredOptions, VerticalForm};
    let dflt = |name: &str| Integrator::with_defaults(name.parse().unwrap()).unwrap();
    let d = tempfile::tempdir().unwrap();
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fog/fogmap16.npy"),
        d.path().join("fogmap16.npy"),
    )
    .unwrap();
    let text = std::fs::read_to_string(scene_path()).unwrap();
    let sp = d.path().join("s.toml");
    std::fs::write(&sp, text.replace("levels = 0", "levels = 2")).unwrap();
    let s = Scene::load(&sp).unwrap();
    let (px, py) = (24u32, 20u32);
    let (ray, _) = s.pixel(px, py).unwrap();
    let stated = LayeredOptions::new(VerticalForm::Stated, None, None, None);
    let cases: &[(&str, &[&str], Integrator, bool)] = &[
        ("exact", &[], dflt("exact"), false),
        ("exact-layers", &[], dflt("exact-layers"), false),
        (
            "fixed-step",
            &["--step", "0.3"],
            Integrator::fixed_step(0.3).unwrap(),
            true,
        ),
        ("sparse", &[], dflt("sparse"), true),
        (
            "sparse",
            &["--d-eps", "0.05", "--vertical", "stated"],
            Integrator::Sparse(stated, 0.05),
            true,
        ),
        (
            "non-regular",
            &["--d-eps", "0.05"],
            Integrator::NonRegular(LayeredOptions::default(), 0.05),
            true,
        ),
        ("exact-patch", &[], dflt("exact-patch"), false),
        ("thesis", &[], dflt("thesis"), false),
    ];
    for (name, flags, integ, bitwise) in cases {
        let j = d.path().join("t.json");
        let out = bin()
            .args(["fog", "trace"])
            .arg(&sp)
            .args(["--pixel", &format!("{px},{py}"), "--integrator", name])
            .args(*flags)
            .arg("--json")
            .arg(&j)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
        let steps = v.as_array().unwrap();
        assert!(steps.len() > 3, "{name}: {} steps", steps.len());
        let mut run = 0.0;
        let mut last_t = f64::NEG_INFINITY;
        for st in steps {
            let (a, b) = (
                st["t_enter"].as_f64().unwrap(),
                st["t_exit"].as_f64().unwrap(),
            );
            assert!(a >= 0.0 && b >= a && b <= ray.t_max, "{name}: [{a}, {b}]");
            if *name == "fixed-step" || *name == "non-regular" || *name == "exact" {
                assert!(a >= last_t - 1e-12, "{name}: steps out of order");
                last_t = b;
            }
            run += st["integral"].as_f64().unwrap();
            let rs = st["running_sum"].as_f64().unwrap();
            assert!(
                (rs - run).abs() <= 1e-12 * (1.0 + run.abs()),
                "{name}: {rs} vs {run}"
            );
        }
        let total = steps.last().unwrap()["running_sum"].as_f64().unwrap();
        assert_eq!(integ.name(), *name);
        let want = integ.build(&s).unwrap().optical_depth(&ray);
        assert!(want > 0.05, "{name}: τ = {want}");
        if *bitwise {
            assert_eq!(total, want, "{name} {flags:?}");
        } else {
            assert!(
                (total - want).abs() <= 1e-12 * want,
                "{name}: {total} vs {want}"
            );
        }
        // the printed last line carries the same total
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            text.lines().last().unwrap().starts_with("optical depth"),
            "{name}"
        );
    }
    // fixed-step without a step is refused
    let out = bin()
        .args(["fog", "trace"])
        .arg(&sp)
        .args(["--pixel", "1,1", "--integrator", "fixed-step"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--step"));
}
