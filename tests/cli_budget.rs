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

/// The `thesis` integrator with the command line's defaults (patch table n = 8, eq. 8.11 fixed,
/// no culling, the slab of γ at 1e-9) over `scene`, and its table: what `brume budget` and
/// `fog optical-depth --integrator thesis` use, built here from the library.
fn thesis_defaults(
    scene: &brume::fog::Scene,
) -> (brume::patch::PatchTable, brume::fog::Layered<'_>) {
    let bs = brume::bspline::BSpline::new(scene.fog.order).unwrap();
    let table = brume::patch::PatchTable::build(&bs, 8).unwrap();
    let lay = brume::fog::Layered::new(
        &scene.fog,
        brume::fog::PatchEval::Table(std::sync::Arc::new(table.clone())),
        brume::fog::VerticalForm::Corrected,
        None,
        brume::fog::clip::slab_height(scene.fog.vertical.gamma, 1e-9),
        None,
    )
    .unwrap();
    (table, lay)
}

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
    use brume::fog::{camera_rays, Scene};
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
    let (table, lay) = thesis_defaults(&scene);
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
/// `occlusion_volume`, which the command uses) in emulated f32 *without* FMA and *with* fast
/// division — a configuration the budget does not run — is within the map and errs no more
/// than the budget's own f32 runs, while the literal Algorithm 12 (unreached neighbours read 0)
/// is rejected.
#[test]
fn smoke_budget_accepts_an_unbudgeted_f32_configuration_and_rejects_literal_algorithm_12() {
    use brume::real::Arith;
    use brume::smoke::{
        extinction_volume, light_extinction, propagate, InjectMode, Layout, Propagation,
        Propagator, Scene,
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
    let gpu = Propagator::new(Propagation::Stated)
        .arith(Arith::F32Approx)
        .run(&k, s)
        .unwrap();
    let literal = Propagator::new(Propagation::StatedLiteral)
        .run(&k, s)
        .unwrap();
    let reference = Propagator::new(Propagation::Stated).run(&k, s).unwrap();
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

/// The declared-storage fog budget (`--table f32 --coefficients f32`): at most the undeclared
/// map at every ray (it runs a subset of the device configurations), tight enough that the
/// independent plain-f32 port (tests/support/f32_fog.rs) with a 16-bit table — the port that
/// claims 32 bits and uses 16 — is rejected, while the same port with its f32 table is
/// accepted (on the ray that grazes the fog thanks to the walk-end floor), and the undeclared
/// budget accepts both.
#[test]
fn fog_budget_declared_f32_storage_is_tight_and_within_the_default() {
    use brume::fog::{camera_rays, Scene};
    let scene_path = fixture("fog/scene16.toml");
    let dir = tempfile::tempdir().unwrap();
    let (dflt, decl) = (dir.path().join("default"), dir.path().join("declared"));
    run_ok(&[&"--quiet", &"budget", &scene_path, &"--out", &dflt]);
    run_ok(&[
        &"--quiet",
        &"budget",
        &scene_path,
        &"--table",
        &"f32",
        &"--coefficients",
        &"f32",
        &"--out",
        &decl,
    ]);
    let map_d = read_npy(&dflt.join("budget.npy")).unwrap();
    let map_f = read_npy(&decl.join("budget.npy")).unwrap();
    assert_eq!(map_d.shape, map_f.shape);
    for (i, (f, d)) in map_f.data.iter().zip(&map_d.data).enumerate() {
        assert!(f <= d, "ray {i}: declared {f:e} > default {d:e}");
    }
    let runs = read_json(&decl.join("budget.json"))["budget"]["runs"].to_string();
    assert!(
        !runs.contains("f16"),
        "a declared f32 budget runs no f16 storage: {runs}"
    );
    assert!(runs.contains("device f32 unfused, f32 table, f32 coefficients"));

    let scene = Scene::load(&scene_path).unwrap();
    let rays = camera_rays(&scene).unwrap();
    let (table, lay) = thesis_defaults(&scene);
    let table16 = table.rounded(brume::io::Dtype::F16);
    let reference: Vec<f64> = rays
        .iter()
        .map(|r| lay.walk(r, |_, _, _, _, _| {}))
        .collect();
    let port = |t: &brume::patch::PatchTable| -> Vec<f64> {
        rays.iter()
            .map(|r| support::f32_fog::ray_optical_depth(&scene, t, &lay, r, 0.0))
            .collect()
    };
    let (p32, p16) = (port(&table), port(&table16));
    let (a, b, c) = (
        dir.path().join("p32.npy"),
        dir.path().join("ref.npy"),
        dir.path().join("p16.npy"),
    );
    write_f64(&a, &[rays.len()], &p32);
    write_f64(&b, &[rays.len()], &reference);
    write_f64(&c, &[rays.len()], &p16);
    let (md, mf) = (dflt.join("budget.npy"), decl.join("budget.npy"));
    let by_default: [&dyn AsRef<OsStr>; 2] = [&"--budget", &md];
    let declared: [&dyn AsRef<OsStr>; 2] = [&"--budget", &mf];
    assert_eq!(
        diff_code(&a, &b, &declared),
        Some(0),
        "f32 port, declared f32"
    );
    assert_eq!(diff_code(&a, &b, &by_default), Some(0), "f32 port, default");
    assert_eq!(
        diff_code(&c, &b, &by_default),
        Some(0),
        "f16-table port, default"
    );
    assert_eq!(
        diff_code(&c, &b, &declared),
        Some(1),
        "a 16-bit table where the port declares 32 bits"
    );
}

/// `--rays`: the budget of given rays has shape [K] and, for the camera's own rays written by
/// `brume fog rays`, is the library's budget of those rays bit for bit; a subset of them (every 5th ray, one
/// given a finite t_max) is budgeted with the f64 optical depths `brume fog optical-depth
/// --integrator thesis` computes, and the plain-f32 port of those rays is within it.
#[test]
fn fog_budget_of_given_rays() {
    let scene_path = fixture("fog/scene16.toml");
    let dir = tempfile::tempdir().unwrap();
    let all = dir.path().join("rays.npy");
    run_ok(&[&"fog", &"rays", &scene_path, &"--out", &all]);
    let (cam, given) = (dir.path().join("cam"), dir.path().join("given"));
    run_ok(&[&"--quiet", &"budget", &scene_path, &"--out", &cam]);
    run_ok(&[
        &"--quiet",
        &"budget",
        &scene_path,
        &"--rays",
        &all,
        &"--out",
        &given,
    ]);
    // the rays read back are re-normalised (`Ray::new`), so the budget is the library's of
    // those rays, not bit for bit the camera's
    let scene0 = brume::fog::Scene::load(&scene_path).unwrap();
    let read =
        brume::fog::Ray::from_rows(&rows_shape(&all), &read_npy(&all).unwrap().data).unwrap();
    let (_, lib) = brume::oracle::budget::fog_port_budget(
        &scene0,
        &read,
        &brume::oracle::budget::FogPort::thesis().unwrap(),
        2.0,
    )
    .unwrap();
    assert_eq!(read_npy(&given.join("budget.npy")).unwrap().data, lib.map);
    let cam_map = read_npy(&cam.join("budget.npy")).unwrap().data;
    assert_eq!(cam_map.len(), lib.map.len());
    let s = read_json(&given.join("budget.json"));
    assert!(s["quantity"].as_str().unwrap().contains("given ray"));

    let rows = read_npy(&all).unwrap();
    let mut sub: Vec<f64> = rows
        .data
        .chunks(7)
        .step_by(5)
        .flat_map(|r| r.to_vec())
        .collect();
    let k = sub.len() / 7;
    sub[7 * (k / 2) + 6] = 9.5; // a ray ending inside the fog
    let subset = dir.path().join("sub.npy");
    write_f64(&subset, &[k, 7], &sub);
    let out = dir.path().join("subb");
    run_ok(&[
        &"--quiet",
        &"budget",
        &scene_path,
        &"--rays",
        &subset,
        &"--out",
        &out,
    ]);
    let map = read_npy(&out.join("budget.npy")).unwrap();
    assert_eq!(map.shape, vec![k]);
    assert_eq!(
        read_json(&out.join("budget.json"))["shape"],
        serde_json::json!([k])
    );
    let tau = dir.path().join("tau.npy");
    run_ok(&[
        &"fog",
        &"optical-depth",
        &scene_path,
        &"--rays",
        &subset,
        &"--integrator",
        &"thesis",
        &"--out",
        &tau,
    ]);
    let reference = read_npy(&tau).unwrap().data;
    let scene = brume::fog::Scene::load(&scene_path).unwrap();
    let rays = brume::fog::Ray::from_rows(&[k, 7], &sub).unwrap();
    let (table, lay) = thesis_defaults(&scene);
    let port: Vec<f64> = rays
        .iter()
        .map(|r| support::f32_fog::ray_optical_depth(&scene, &table, &lay, r, 0.0))
        .collect();
    assert!(reference.iter().filter(|v| **v > 1e-3).count() > k / 4);
    let (a, b) = (dir.path().join("p.npy"), dir.path().join("r.npy"));
    write_f64(&a, &[k], &port);
    write_f64(&b, &[k], &reference);
    let m = out.join("budget.npy");
    let budget: [&dyn AsRef<OsStr>; 2] = [&"--budget", &m];
    assert_eq!(diff_code(&a, &b, &budget), Some(0));
}

/// Hostile fog budget inputs: each refused with exit 2 and a message naming the flag or file.
#[test]
fn fog_budget_refuses_bad_rays_and_storage() {
    let scene = fixture("fog/scene16.toml");
    let dir = tempfile::tempdir().unwrap();
    let six = dir.path().join("six.npy");
    write_f64(
        &six,
        &[2, 6],
        &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
    );
    let nan = dir.path().join("nan.npy");
    write_f64(
        &nan,
        &[1, 7],
        &[8.0, 3.0, 24.0, 0.0, f64::NAN, -1.0, f64::INFINITY],
    );
    let empty = dir.path().join("empty.npy");
    write_f64(&empty, &[0, 7], &[]);
    let smoke = fixture("smoke/fig12_4_particles.toml");
    let missing = dir.path().join("missing.npy");
    let cases: Vec<(Vec<&dyn AsRef<OsStr>>, &str)> = vec![
        (vec![&"--rays", &six], "K×7"),
        (vec![&"--rays", &nan], "nan"),
        (vec![&"--rays", &empty], "no rays"),
        (vec![&"--rays", &missing], "missing.npy"),
        (
            vec![&"--table", &"f8", &"--coefficients", &"f32"],
            "--table",
        ),
        (
            vec![&"--table", &"f32", &"--coefficients", &"bf16"],
            "--coefficients",
        ),
        (
            vec![&"--table", &"f64", &"--coefficients", &"f32"],
            "f16 or f32",
        ),
        (vec![&"--table", &"f32"], "--coefficients is missing"),
        (vec![&"--coefficients", &"f32"], "--table is missing"),
        (vec![&"--mu", &"0.5"], "mu"),
        (vec![&"--d-ref=-1"], "d-ref"),
    ];
    for (extra, want) in cases {
        let out_dir = dir.path().join("o");
        let mut args: Vec<&dyn AsRef<OsStr>> = vec![&"budget", &scene, &"--out", &out_dir];
        args.extend(extra);
        let out = run(&args);
        let e = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{want}: {e}");
        assert!(
            e.to_lowercase().contains(&want.to_lowercase()),
            "want `{want}` in: {e}"
        );
    }
    let out = run(&[
        &"budget",
        &smoke,
        &"--table",
        &"f32",
        &"--coefficients",
        &"f32",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("apply to fog scenes"),
        "{}",
        stderr(&out)
    );
}

fn rows_shape(p: &std::path::Path) -> Vec<usize> {
    read_npy(p).unwrap().shape
}

/// An OPV port written here, independently of brume's sweep: Algorithm 11's ping-pong over
/// every cell with visited flags, flag-aware as stated, plain f32 arithmetic (unfused), the
/// 16-bit volume stored (rounded by `store16`) at every pass and re-read by the next — the
/// extinction from the library's stages (point injection, light extinction) stored the same
/// way. Returns the OPV, C-order.
fn independent_pingpong_f16(
    scene: &brume::smoke::Scene,
    light: usize,
    toward_zero: bool,
) -> Vec<f64> {
    use brume::smoke::{extinction_volume, light_extinction, InjectMode, Layout};
    let store = |v: f32| -> f32 {
        let n = half::f16::from_f32(v);
        if toward_zero && n.to_f32().abs() > v.abs() {
            half::f16::from_bits(n.to_bits() - 1).to_f32()
        } else {
            n.to_f32()
        }
    };
    let mut sc = scene.clone();
    sc.inject_mode = InjectMode::Point;
    let s = sc.lights[light].position;
    let mut ev = extinction_volume(&sc, Layout::Xyz).unwrap();
    for g in [&mut ev.medium, &mut ev.geometry, &mut ev.density] {
        for v in g.data.iter_mut() {
            *v = store(*v as f32) as f64;
        }
    }
    let k = light_extinction(&ev, s);
    let [nx, ny, nz] = k.dims;
    let idx = |c: [i64; 3]| ((c[0] as usize * ny) + c[1] as usize) * nz + c[2] as usize;
    let h = [0, 1, 2].map(|a| ((k.max[a] - k.min[a]) / k.dims[a] as f64) as f32);
    let centre = |c: [i64; 3], a: usize| k.min[a] as f32 + (c[a] as f32 + 0.5) * h[a];
    let sf = [s.x as f32, s.y as f32, s.z as f32];
    let lc: [i64; 3] = [0, 1, 2].map(|a| ((s[a] - k.min[a]) / (h[a] as f64)).floor() as i64);
    let dims = [nx as i64, ny as i64, nz as i64];
    let (mut tau, mut flag) = (vec![0f32; nx * ny * nz], vec![false; nx * ny * nz]);
    loop {
        let (mut t2, mut f2) = (tau.clone(), flag.clone());
        let mut changed = false;
        for x in 0..dims[0] {
            for y in 0..dims[1] {
                for z in 0..dims[2] {
                    let c = [x, y, z];
                    let i = idx(c);
                    if flag[i] {
                        continue;
                    }
                    let kk = k.data[i] as f32;
                    if c == lc {
                        t2[i] = store(kk * h[0]);
                        f2[i] = true;
                        changed = true;
                        continue;
                    }
                    let (mut ws, mut ts) = (0f32, 0f32);
                    for a in 0..3 {
                        for sign in [1i64, -1] {
                            let w = sign as f32 * (centre(c, a) - sf[a]);
                            let mut n = c;
                            n[a] -= sign;
                            if !(w > 0.0) || n[a] < 0 || n[a] >= dims[a] || !flag[idx(n)] {
                                continue;
                            }
                            ws += w;
                            ts += w * tau[idx(n)];
                        }
                    }
                    if ws > 0.0 {
                        t2[i] = store(kk * h[0] + ts / ws);
                        f2[i] = true;
                        changed = true;
                    }
                }
            }
        }
        tau = t2;
        flag = f2;
        if !changed {
            break;
        }
    }
    tau.iter().map(|&v| v as f64).collect()
}

/// The OPV budget with the port's declarations: each declared map lies within the default map
/// (the default covers every alternative), and an independent ping-pong with per-pass 16-bit
/// storage — rounding to nearest and toward zero — lies within the default map and within
/// the map of its own declaration; an f32 declaration's map is below the f16 one's wherever
/// the f16 map is non-zero, and rejects the per-pass f16 port (it is not an f32 port).
#[test]
fn smoke_budget_declarations_and_a_per_pass_f16_port() {
    let scene_path = fixture("smoke/fig12_4_particles.toml");
    let scene = brume::smoke::Scene::load(&scene_path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let budget = |name: &str, extra: &[&str]| -> Vec<f64> {
        let out = dir.path().join(name);
        let mut args: Vec<&dyn AsRef<OsStr>> =
            vec![&"--quiet", &"budget", &scene_path, &"--out", &out];
        for e in extra {
            args.push(e);
        }
        run_ok(&args);
        read_npy(&out.join("budget.npy")).unwrap().data
    };
    let default = budget("default", &[]);
    let near = budget("near", &["--volumes", "f16", "--store16", "nearest"]);
    let tz = budget("tz", &["--volumes", "f16", "--store16", "toward-zero"]);
    let f32m = budget("f32", &["--volumes", "f32"]);
    for (name, m) in [("nearest", &near), ("toward-zero", &tz), ("f32", &f32m)] {
        assert!(
            m.iter().zip(&default).all(|(a, b)| a <= b),
            "{name}: a declared map exceeds the default one"
        );
    }
    assert!(f32m
        .iter()
        .zip(&near)
        .filter(|(_, b)| **b > 0.0)
        .all(|(a, b)| a < b));
    let summary = read_json(&dir.path().join("tz/budget.json"));
    let runs = summary["budget"]["runs"].to_string();
    assert!(
        runs.contains("per pass, toward zero") && !runs.contains("\"f16 EV and OPV per pass\""),
        "{runs}"
    );

    let reference = brume::smoke::occlusion_volume(
        &scene,
        0,
        brume::smoke::Propagator::new(brume::smoke::Propagation::Stated),
        brume::smoke::EvDevice::ORACLE,
    )
    .unwrap()
    .data;
    let shape = scene.volume.occlusion_resolution.to_vec();
    let within = |port: &[f64], map: &[f64]| {
        brume::oracle::metrics::compare(
            port,
            &reference,
            &shape,
            &brume::oracle::metrics::Tolerance::default(),
            Some(map),
        )
        .over_tolerance_count
    };
    for (tz_port, own) in [(false, &near), (true, &tz)] {
        let port = independent_pingpong_f16(&scene, 0, tz_port);
        assert!(port != reference);
        assert_eq!(
            within(&port, &default),
            0,
            "toward zero {tz_port}: default map"
        );
        assert_eq!(
            within(&port, own),
            0,
            "toward zero {tz_port}: its declared map"
        );
        assert!(
            within(&port, &f32m) > 0,
            "toward zero {tz_port}: the f32 map accepts an f16 port"
        );
    }
}

/// `--points`: the OPV's optical depth at K given points, shape [K], with the reference of
/// `brume smoke optical-depth --method opv` at those points inside the map's reach (a point
/// at an OPV cell centre takes that cell's default-map value's reference); hostile inputs
/// refused with the file, index or flag named.
#[test]
fn smoke_budget_points_and_hostile_flags() {
    let scene_path = fixture("smoke/fig12_4_particles.toml");
    let dir = tempfile::tempdir().unwrap();
    let pts = dir.path().join("p.npy");
    let points = [
        0.1, 0.2, -0.3, -0.9, 0.95, 0.0, 0.5, -0.5, 0.25, 0.0, 0.0, 0.0,
    ];
    write_f64(&pts, &[4, 3], &points);
    let out = dir.path().join("b");
    run_ok(&[
        &"--quiet",
        &"budget",
        &scene_path,
        &"--points",
        &pts,
        &"--out",
        &out,
    ]);
    let map = read_npy(&out.join("budget.npy")).unwrap();
    assert_eq!(map.shape, vec![4]);
    assert!(
        map.data.iter().all(|v| v.is_finite() && *v > 0.0),
        "{:?}",
        map.data
    );
    let summary = read_json(&out.join("budget.json"));
    assert_eq!(summary["shape"], serde_json::json!([4]));
    assert!(summary["quantity"]
        .as_str()
        .unwrap()
        .contains("given point"));
    // the budget's runs, read at the points, against `smoke optical-depth --method opv`
    let od = dir.path().join("od.npy");
    run_ok(&[
        &"--quiet",
        &"smoke",
        &"optical-depth",
        &scene_path,
        &"--points",
        &pts,
        &"--light",
        &"0",
        &"--method",
        &"opv",
        &"--out",
        &od,
    ]);
    let reference = read_npy(&od).unwrap().data;
    let scene = brume::smoke::Scene::load(&scene_path).unwrap();
    let port = independent_pingpong_f16(&scene, 0, true);
    let g = scene.volume.grid(scene.volume.occlusion_resolution, 0.0);
    for (i, p) in points.chunks(3).enumerate() {
        let c = g.cell_of(glam::DVec3::new(p[0], p[1], p[2])).unwrap();
        let v = port[g.index(c[0], c[1], c[2])];
        assert!(
            (v - reference[i]).abs() <= map.data[i],
            "point {i}: {v} vs {}",
            reference[i]
        );
    }

    // hostile inputs
    let bad = dir.path().join("bad.npy");
    write_f64(&bad, &[2, 2], &[0.0; 4]);
    let o = run(&[&"budget", &scene_path, &"--points", &bad, &"--out", &out]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("K×3"), "{}", stderr(&o));
    let outside = dir.path().join("outside.npy");
    write_f64(&outside, &[2, 3], &[0.0, 0.0, 0.0, 3.0, 0.0, 0.0]);
    let o = run(&[
        &"budget",
        &scene_path,
        &"--points",
        &outside,
        &"--out",
        &out,
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("points[1]"), "{}", stderr(&o));
    let nan = dir.path().join("nan.npy");
    write_f64(&nan, &[1, 3], &[0.0, f64::NAN, 0.0]);
    let o = run(&[&"budget", &scene_path, &"--points", &nan, &"--out", &out]);
    assert_eq!(o.status.code(), Some(2));
    for args in [
        vec!["--volumes", "f64"],
        vec!["--store16", "up"],
        vec!["--filter", "9bit"],
        vec!["--filter", "exact"],
        vec!["--quantity", "render", "--points"],
    ] {
        let mut a: Vec<&dyn AsRef<OsStr>> = vec![&"budget", &scene_path, &"--out", &out];
        for x in &args {
            a.push(x);
        }
        if args.last() == Some(&"--points") {
            a.push(&pts);
        }
        let o = run(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        let flag = args[0].trim_start_matches("--");
        assert!(e.contains(flag) || e.contains("points"), "{args:?}: {e}");
    }
}
