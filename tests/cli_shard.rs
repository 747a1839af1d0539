//! `--shard I/N` and `brume merge`: every batch command run as N separate processes, one shard
//! each, then merged, against one process running the whole job (the reference: the unsharded
//! command, whose output the merge must reproduce bit for bit), at several N including N larger
//! than the work; the merge's refusals of missing, duplicate and mismatched parts; `--shard
//! auto` from the batch engines' variables.

mod support;

use std::path::{Path, PathBuf};
use support::{fixture, run, run_code, run_ok, write_f64};

type Arg<'a> = &'a dyn AsRef<std::ffi::OsStr>;

/// `brume --quiet ARGS… --out OUT`: the unsharded reference run.
fn run_one(args: &[Arg], out: &Path) {
    let mut a: Vec<Arg> = vec![&"--quiet"];
    a.extend_from_slice(args);
    a.extend_from_slice(&[&"--out", &out]);
    run_ok(&a);
}

/// Runs `brume --quiet ARGS… --out OUT --shard i/n` for every i (separate processes) and
/// returns the sidecars' paths (from the naming contract OUT.shard-IIII-of-NNNN.json).
fn run_shards(args: &[Arg], out: &Path, n: usize) -> Vec<PathBuf> {
    run_shards_named(args, out, out, n)
}

/// [`run_shards`] with `--out OUT` and the parts named after `named` (a folder output names
/// its parts after the file it holds).
fn run_shards_named(args: &[Arg], out: &Path, named: &Path, n: usize) -> Vec<PathBuf> {
    let mut parts = Vec::new();
    for i in 0..n {
        let s = format!("{i}/{n}");
        let mut a: Vec<Arg> = vec![&"--quiet"];
        a.extend_from_slice(args);
        a.extend_from_slice(&[&"--out", &out, &"--shard", &s]);
        run_ok(&a);
        let out = named;
        let w = n.to_string().len().max(4);
        let json = PathBuf::from(format!("{}.shard-{i:0w$}-of-{n:0w$}.json", out.display()));
        assert!(json.exists(), "{} missing", json.display());
        assert!(json.with_extension("npy").exists());
        parts.push(json);
    }
    parts
}

/// `brume --quiet merge PARTS… [--out OUT]`.
fn merge(parts: &[PathBuf], out: Option<&Path>) {
    let mut a: Vec<Arg> = vec![&"--quiet", &"merge"];
    for p in parts {
        a.push(p);
    }
    if let Some(o) = out {
        a.push(&"--out");
        a.push(&*Box::leak(Box::new(o.to_path_buf())));
    }
    run_ok(&a);
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Two renders alike: the EXR files hold the same channels with the same f32 bits (the headers
/// differ only in the provenance attribute, the command line that wrote them), and their PNG
/// previews (beside them) are the same bytes.
fn same_render(a: &Path, b: &Path) {
    let (x, y) = (
        brume::io::read_exr(a).unwrap(),
        brume::io::read_exr(b).unwrap(),
    );
    assert_eq!((x.width, x.height), (y.width, y.height));
    assert_eq!(x.channels.len(), y.channels.len());
    for ((n, u), (m, v)) in x.channels.iter().zip(&y.channels) {
        assert_eq!(n, m);
        let ub: Vec<u32> = u.iter().map(|f| f.to_bits()).collect();
        let vb: Vec<u32> = v.iter().map(|f| f.to_bits()).collect();
        assert!(
            ub == vb,
            "{}: channel {n} differs from {}",
            b.display(),
            a.display()
        );
    }
    assert!(
        bytes(&a.with_extension("png")) == bytes(&b.with_extension("png")),
        "{}: preview differs from {}",
        b.display(),
        a.display()
    );
}

/// Two `.npy` JSON sidecars agree on everything but the provenance block.
fn same_sidecar(a: &Path, b: &Path) {
    let mut x = support::read_json(a);
    let mut y = support::read_json(b);
    x.as_object_mut().unwrap().remove("provenance");
    y.as_object_mut().unwrap().remove("provenance");
    assert_eq!(x, y);
}

fn scene16() -> PathBuf {
    fixture("fog/scene16.toml")
}

#[test]
fn fog_render_merged_equals_one_run_at_several_shard_counts() {
    let d = tempfile::tempdir().unwrap();
    let one = d.path().join("one.exr");
    let s = scene16();
    run_one(&[&"fog", &"render", &s], &one);
    // 32 rows: one shard, uneven shards, one row each, more shards than rows
    for n in [1usize, 3, 7, 32, 45] {
        let dir = d.path().join(format!("n{n}"));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("img.exr");
        let parts = run_shards(&[&"fog", &"render", &s], &out, n);
        merge(&parts, None);
        same_render(&one, &out);
    }
    // the layered integrator and an .npy output (f64), with its sidecar
    let one = d.path().join("one.npy");
    let args: [Arg; 7] = [
        &"fog",
        &"render",
        &s,
        &"--integrator",
        &"thesis",
        &"--dtype",
        &"f64",
    ];
    run_one(&args, &one);
    let out = d.path().join("sharded.npy");
    let parts = run_shards(&args, &out, 5);
    merge(&parts, None);
    assert_eq!(bytes(&one), bytes(&out));
    assert_eq!(
        bytes(&one.with_extension("png")),
        bytes(&out.with_extension("png"))
    );
    same_sidecar(&one.with_extension("json"), &out.with_extension("json"));
}

#[test]
fn fog_sun_render_merged_equals_one_run() {
    let d = tempfile::tempdir().unwrap();
    let s = scene16();
    let toml = std::fs::read_to_string(&s).unwrap().replace(
        "fogmap = \"fogmap16.npy\"",
        &format!(
            "fogmap = {:?}",
            fixture("fog/fogmap16.npy").display().to_string()
        ),
    ) + "\n[sun]\ndirection = [0.3, 1.0, 0.2]\ncolor = [1.0, 0.9, 0.8]\n";
    let scene = d.path().join("sun.toml");
    std::fs::write(&scene, toml).unwrap();
    let one = d.path().join("one.exr");
    let base: [Arg; 5] = [&"fog", &"render", &scene, &"--sun", &"exact"];
    let mut a: Vec<Arg> = vec![&"--quiet"];
    a.extend_from_slice(&base);
    a.extend_from_slice(&[&"--out", &one]);
    let o = run(&a);
    if !o.status.success() {
        // a scene this test wrote wrongly would show here, not pass silently
        panic!("{}", support::stderr(&o));
    }
    let out = d.path().join("img.exr");
    let parts = run_shards(&base, &out, 4);
    merge(&parts, None);
    same_render(&one, &out);
}

/// 11 rays of the scene's camera (a K×7 array), as a file.
fn some_rays(dir: &Path) -> PathBuf {
    let all = dir.join("all_rays.npy");
    run_ok(&[&"--quiet", &"fog", &"rays", &scene16(), &"--out", &all]);
    let a = brume::io::read_npy(&all).unwrap();
    let pick: Vec<f64> = (0..11)
        .flat_map(|i| a.data[(i * 139) * 7..(i * 139) * 7 + 7].to_vec())
        .collect();
    let p = dir.join("rays.npy");
    write_f64(&p, &[11, 7], &pick);
    p
}

#[test]
fn fog_rays_optical_depths_and_ray_renders_merge_by_ray_ranges() {
    let d = tempfile::tempdir().unwrap();
    let s = scene16();
    let rays = some_rays(d.path());
    // fog rays: 1536 rays
    let one = d.path().join("rays_one.npy");
    run_one(&[&"fog", &"rays", &s], &one);
    for n in [2usize, 2000] {
        let out = d.path().join(format!("rays_{n}.npy"));
        let parts = run_shards(&[&"fog", &"rays", &s], &out, n);
        merge(&parts, None);
        assert_eq!(bytes(&one), bytes(&out), "fog rays N={n}");
    }
    // optical depths of the 11 rays
    for integ in ["exact", "thesis"] {
        let one = d.path().join(format!("tau_{integ}.npy"));
        let args: [Arg; 7] = [
            &"fog",
            &"optical-depth",
            &s,
            &"--rays",
            &rays,
            &"--integrator",
            &integ,
        ];
        run_one(&args, &one);
        for n in [1usize, 3, 11, 16] {
            let out = d.path().join(format!("tau_{integ}_{n}.npy"));
            let parts = run_shards(&args, &out, n);
            merge(&parts, None);
            assert_eq!(bytes(&one), bytes(&out), "{integ} N={n}");
        }
    }
    // a render of the 11 rays (a K×1 image)
    let one = d.path().join("r_one.exr");
    let args: [Arg; 5] = [&"fog", &"render", &s, &"--rays", &rays];
    run_one(&args, &one);
    for n in [4usize, 13] {
        let out = d.path().join(format!("r_{n}.exr"));
        let parts = run_shards(&args, &out, n);
        merge(&parts, None);
        same_render(&one, &out);
    }
}

const SMOKE: &str = r#"
[volume]
min = [-1, -1, -1]
max = [1, 1, 1]
extinction_resolution = [12, 10, 8]
occlusion_resolution = [6, 5, 4]
[[rbf]]
center = [0.1, 0, 0]
density = 3.0
inverse_width = 3.0
[[rbf]]
center = [-0.3, 0.2, 0.1]
density = 2.0
inverse_width = 5.0
[[light]]
position = [0.05, 0.6, 0.1]
intensity = 1
[camera]
position = [0, 0, 3]
target = [0, 0, 0]
up = [0, 1, 0]
fov = 40
resolution = [7, 5]
"#;

#[test]
fn smoke_render_and_optical_depths_merged_equal_one_run() {
    let d = tempfile::tempdir().unwrap();
    let scene = d.path().join("smoke.toml");
    std::fs::write(&scene, SMOKE).unwrap();
    // the tone-mapped preview depends on the whole image: the merge recomputes it
    for method in ["stated", "exact"] {
        let one = d.path().join(format!("{method}.exr"));
        let args: [Arg; 5] = [&"smoke", &"render", &scene, &"--method", &method];
        run_one(&args, &one);
        for n in [1usize, 2, 5, 9] {
            let out = d.path().join(format!("{method}_{n}.exr"));
            let parts = run_shards(&args, &out, n);
            merge(&parts, None);
            same_render(&one, &out);
        }
    }
    let pts = d.path().join("pts.npy");
    let p: Vec<f64> = (0..7)
        .flat_map(|i| {
            let t = i as f64 / 7.0;
            [0.8 * t - 0.4, 0.3 - 0.5 * t, 0.6 * t - 0.2]
        })
        .collect();
    write_f64(&pts, &[7, 3], &p);
    for method in ["exact", "opv", "dda"] {
        let one = d.path().join(format!("od_{method}.npy"));
        let args: [Arg; 9] = [
            &"smoke",
            &"optical-depth",
            &scene,
            &"--points",
            &pts,
            &"--light",
            &"0",
            &"--method",
            &method,
        ];
        run_one(&args, &one);
        for n in [2usize, 7, 10] {
            let out = d.path().join(format!("od_{method}_{n}.npy"));
            let parts = run_shards(&args, &out, n);
            merge(&parts, None);
            assert_eq!(bytes(&one), bytes(&out), "{method} N={n}");
        }
    }
}

#[test]
fn julia_frames_merged_equal_one_run() {
    let d = tempfile::tempdir().unwrap();
    for ext in ["npy", "png"] {
        let one = d.path().join(format!("one/f.{ext}"));
        std::fs::create_dir_all(one.parent().unwrap()).unwrap();
        let args: [Arg; 10] = [
            &"fogmap",
            &"julia",
            &"--size",
            &"16,12",
            &"--iterations",
            &"40",
            &"--frames",
            &"5",
            &"--c-to",
            &"-0.7,0.27",
        ];
        run_one(&args, &one);
        for n in [2usize, 5, 8] {
            let dir = d.path().join(format!("{ext}{n}"));
            std::fs::create_dir_all(&dir).unwrap();
            let out = dir.join(format!("f.{ext}"));
            let parts = run_shards(&args, &out, n);
            merge(&parts, None);
            for f in 0..5 {
                let name = format!("f_{f:03}.{ext}");
                assert_eq!(
                    bytes(&d.path().join("one").join(&name)),
                    bytes(&dir.join(&name)),
                    "{name} N={n}"
                );
            }
            assert!(!dir.join(format!("f_005.{ext}")).exists());
        }
    }
    // a single map has no frames to split
    let e = run_code(
        2,
        &[
            &"fogmap",
            &"julia",
            &"--out",
            &d.path().join("m.npy"),
            &"--shard",
            &"0/2",
        ],
    );
    assert!(e.contains("--shard") && e.contains("--frames"), "{e}");
}

/// A sweep CSV's rows without the timing columns (seconds, and the Pareto front they decide):
/// the knob, the value and the error, which do not depend on the machine's load.
fn sweep_rows(csv: &Path) -> Vec<String> {
    std::fs::read_to_string(csv)
        .unwrap()
        .lines()
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            format!("{},{},{}", c[0], c[1], c[3])
        })
        .collect()
}

#[test]
fn sweep_points_merged_equal_one_run_but_for_the_timings() {
    let d = tempfile::tempdir().unwrap();
    let s = scene16();
    let base: [Arg; 8] = [
        &"sweep",
        &s,
        &"--knob",
        &"step",
        &"--values",
        &"0.5,0.25,0.125",
        &"--repeats",
        &"1",
    ];
    let one = d.path().join("one");
    run_one(&base, &one);
    let want = sweep_rows(&one.join("sweep_step.csv"));
    assert_eq!(want.len(), 4);
    for n in [2usize, 5] {
        let dir = d.path().join(format!("n{n}"));
        let csv = dir.join("sweep_step.csv");
        let parts = run_shards_named(&base, &dir, &csv, n);
        merge(&parts, None);
        assert_eq!(sweep_rows(&csv), want, "N={n}");
        assert!(dir.join("sweep_step.png").exists());
    }
}

#[test]
fn merge_refuses_missing_duplicate_and_mismatched_parts_by_name() {
    let d = tempfile::tempdir().unwrap();
    let s = scene16();
    let rays = some_rays(d.path());
    let out = d.path().join("tau.npy");
    let base: [Arg; 7] = [
        &"fog",
        &"optical-depth",
        &s,
        &"--rays",
        &rays,
        &"--out",
        &out,
    ];
    let parts = run_shards(&base[..5], &out, 3);
    let name = |p: &PathBuf| p.file_name().unwrap().to_string_lossy().into_owned();
    // missing: named by the part's file name
    let e = run_code(2, &[&"merge", &parts[0], &parts[2]]);
    assert!(
        e.contains("1 of the 3 shards") && e.contains(&name(&parts[1])),
        "{e}"
    );
    assert!(!out.exists());
    // duplicate: both names
    let e = run_code(2, &[&"merge", &parts[0], &parts[1], &parts[1], &parts[2]]);
    assert!(e.contains("shard 1/3 given twice"), "{e}");
    // mismatched option: the part and the key
    let mut a: Vec<Arg> = vec![&"--quiet"];
    a.extend_from_slice(&base);
    a.extend_from_slice(&[&"--integrator", &"thesis", &"--shard", &"1/3"]);
    run_ok(&a);
    let e = run_code(2, &[&"merge", &parts[0], &parts[1], &parts[2]]);
    assert!(
        e.contains(&name(&parts[1]))
            && e.contains("keys.option.integrator")
            && e.contains("thesis"),
        "{e}"
    );
    // mismatched input: the scene's bytes changed between shards
    let s2 = d.path().join("scene.toml");
    std::fs::write(
        &s2,
        std::fs::read_to_string(&s).unwrap().replace(
            "fogmap = \"fogmap16.npy\"",
            &format!(
                "fogmap = {:?}",
                fixture("fog/fogmap16.npy").display().to_string()
            ),
        ),
    )
    .unwrap();
    run_ok(&[
        &"--quiet",
        &"fog",
        &"optical-depth",
        &s2,
        &"--rays",
        &rays,
        &"--out",
        &out,
        &"--shard",
        &"1/3",
    ]);
    let e = run_code(2, &[&"merge", &parts[0], &parts[1], &parts[2]]);
    assert!(
        e.contains(&name(&parts[1])) && e.contains("keys.input.scene"),
        "{e}"
    );
    // another shard count
    run_ok(&base_with(&base, "1/2"));
    let half = PathBuf::from(format!("{}.shard-0001-of-0002.json", out.display()));
    let e = run_code(2, &[&"merge", &parts[0], &half, &parts[2]]);
    assert!(e.contains(&name(&half)) && e.contains("shard.count"), "{e}");
    // an edited sidecar: its digest no longer matches its keys
    run_ok(&base_with(&base, "1/3"));
    let mut j = support::read_json(&parts[1]);
    j["keys"]["option.integrator"] = "thesis".into();
    std::fs::write(&parts[1], serde_json::to_string(&j).unwrap()).unwrap();
    let e = run_code(2, &[&"merge", &parts[0], &parts[1], &parts[2]]);
    assert!(
        e.contains(&name(&parts[1])) && e.contains("`fingerprint`"),
        "{e}"
    );
    // a file that is not a part
    let e = run_code(2, &[&"merge", &rays]);
    assert!(e.contains("rays.json"), "{e}");
    // after all that, the true set still merges
    run_ok(&base_with(&base, "1/3"));
    run_ok(&[&"--quiet", &"merge", &parts[0], &parts[1], &parts[2]]);
    assert!(out.exists());
}

/// `--quiet BASE… --shard SHARD`.
fn base_with<'a>(base: &[Arg<'a>], shard: &'a str) -> Vec<Arg<'a>> {
    let mut a: Vec<Arg> = vec![&"--quiet"];
    a.extend_from_slice(base);
    a.push(&"--shard");
    a.push(Box::leak(Box::new(shard.to_string())));
    a
}

#[test]
fn shard_values_are_refused_naming_the_flag() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("x.exr");
    for bad in [
        "0/0",
        "3/2",
        "-1/2",
        "1/0",
        "a/b",
        "2",
        "0/99999999999999999999999",
        "0/1000001",
    ] {
        let e = run_code(
            2,
            &[
                &"fog",
                &"render",
                &scene16(),
                &"--out",
                &out,
                &"--shard",
                &bad,
            ],
        );
        assert!(e.contains("--shard"), "{bad}: {e}");
    }
    assert!(!out.exists());
}

/// Runs `brume --quiet fog optical-depth … --shard auto` with `env` and returns its output.
fn auto(env: &[(&str, &str)], rays: &Path, out: &Path) -> std::process::Output {
    let mut c = support::brume();
    c.args(["--quiet", "fog", "optical-depth"])
        .arg(scene16())
        .arg("--rays")
        .arg(rays)
        .arg("--out")
        .arg(out)
        .args(["--shard", "auto"]);
    for v in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_STEP",
        "JOB_COMPLETION_INDEX",
        "BRUME_SHARD_COUNT",
        "BRUME_SHARD_INDEX",
    ] {
        c.env_remove(v);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

#[test]
fn shard_auto_reads_slurm_and_kubernetes_variables() {
    let d = tempfile::tempdir().unwrap();
    let rays = some_rays(d.path());
    let one = d.path().join("one.npy");
    run_ok(&[
        &"--quiet",
        &"fog",
        &"optical-depth",
        &scene16(),
        &"--rays",
        &rays,
        &"--out",
        &one,
    ]);
    // Slurm, --array=1-3 (ids from 1): shards 0, 1, 2 of 3
    let out = d.path().join("slurm.npy");
    let mut parts = Vec::new();
    for id in ["1", "2", "3"] {
        let o = auto(
            &[
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ],
            &rays,
            &out,
        );
        assert!(o.status.success(), "{}", support::stderr(&o));
        let i: usize = id.parse::<usize>().unwrap() - 1;
        parts.push(PathBuf::from(format!(
            "{}.shard-{i:04}-of-0003.json",
            out.display()
        )));
    }
    merge(&parts, None);
    assert_eq!(bytes(&one), bytes(&out));
    // Kubernetes Indexed Job: the index, the count from BRUME_SHARD_COUNT
    let out = d.path().join("k8s.npy");
    let mut parts = Vec::new();
    for i in 0..4 {
        let id = i.to_string();
        let o = auto(
            &[("JOB_COMPLETION_INDEX", &id), ("BRUME_SHARD_COUNT", "4")],
            &rays,
            &out,
        );
        assert!(o.status.success(), "{}", support::stderr(&o));
        parts.push(PathBuf::from(format!(
            "{}.shard-{i:04}-of-0004.json",
            out.display()
        )));
    }
    merge(&parts, Some(&d.path().join("k8s_merged.npy")));
    assert_eq!(bytes(&one), bytes(&d.path().join("k8s_merged.npy")));
    // refusals name the variable; nothing is written
    let x = d.path().join("x.npy");
    for (env, var) in [
        (vec![("JOB_COMPLETION_INDEX", "1")], "BRUME_SHARD_COUNT"),
        (vec![("SLURM_ARRAY_TASK_ID", "1")], "SLURM_ARRAY_TASK_COUNT"),
        (
            vec![
                ("SLURM_ARRAY_TASK_ID", "x"),
                ("SLURM_ARRAY_TASK_COUNT", "2"),
            ],
            "SLURM_ARRAY_TASK_ID",
        ),
        (vec![], "SLURM_ARRAY_TASK_ID"),
    ] {
        let o = auto(&env, &rays, &x);
        assert_eq!(o.status.code(), Some(2));
        let e = support::stderr(&o);
        assert!(
            e.contains("--shard auto") && e.contains(var),
            "{env:?}: {e}"
        );
    }
    // without --shard auto the variables are ignored: the whole run's output
    let mut c = support::brume();
    c.args(["--quiet", "fog", "optical-depth"])
        .arg(scene16())
        .arg("--rays")
        .arg(&rays)
        .arg("--out")
        .arg(&x)
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "3");
    assert!(c.output().unwrap().status.success());
    assert_eq!(bytes(&one), bytes(&x));
}

#[test]
fn hostile_sidecars_are_refused_without_a_panic() {
    let d = tempfile::tempdir().unwrap();
    let rays = some_rays(d.path());
    let out = d.path().join("tau.npy");
    let base: [Arg; 7] = [
        &"fog",
        &"optical-depth",
        &scene16(),
        &"--rays",
        &rays,
        &"--out",
        &out,
    ];
    let parts = run_shards(&base[..5], &out, 2);
    let good = support::read_json(&parts[1]);
    type Edit = fn(&mut serde_json::Value);
    let edits: [(&str, Edit); 12] = [
        ("shard", |j| j["shard"]["count"] = 0.into()),
        ("shard", |j| j["shard"]["index"] = 7.into()),
        ("count", |j| j["shard"]["count"] = (-1).into()),
        ("start", |j| j["start"] = 0.into()),
        ("total", |j| j["total"] = u64::MAX.into()),
        ("payload", |j| j["payload"]["dtype"] = "f32".into()),
        ("payload.file", |j| {
            j["payload"]["file"] = "../tau.npy".into()
        }),
        ("payload", |j| j["payload"]["shape"] = serde_json::json!([])),
        ("schema_version", |j| j["schema_version"] = 99.into()),
        ("producer", |j| j["producer"] = "someone".into()),
        ("keys", |j| j["keys"] = "x".into()),
        ("missing field", |j| {
            j.as_object_mut().unwrap().remove("unit");
        }),
    ];
    for (what, edit) in edits {
        let mut j = good.clone();
        edit(&mut j);
        std::fs::write(&parts[1], serde_json::to_string(&j).unwrap()).unwrap();
        let o = run(&[&"--quiet", &"merge", &parts[0], &parts[1]]);
        assert_eq!(o.status.code(), Some(2), "{what}: {}", support::stderr(&o));
        let e = support::stderr(&o);
        assert!(
            e.contains(&*parts[1].file_name().unwrap().to_string_lossy()),
            "{what}: {e}"
        );
    }
    // a data file name that names no file: the sidecar and its key in the message
    for v in ["", ".", ".."] {
        let mut j = good.clone();
        j["payload"]["file"] = v.into();
        std::fs::write(&parts[1], serde_json::to_string(&j).unwrap()).unwrap();
        let e = run_code(2, &[&"merge", &parts[0], &parts[1]]);
        let name = parts[1].file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            e.contains(&name) && e.contains("payload.file"),
            "{v:?}: {e}"
        );
    }
    // a part whose data file does not hold its payload's shape
    std::fs::write(&parts[1], serde_json::to_string(&good).unwrap()).unwrap();
    write_f64(&parts[1].with_extension("npy"), &[2], &[1.0, 2.0]);
    let e = run_code(2, &[&"merge", &parts[0], &parts[1]]);
    assert!(e.contains("payload") || e.contains("shape"), "{e}");
    assert!(!out.exists());
}

#[test]
fn a_shards_error_names_the_item_as_the_single_run_does() {
    let d = tempfile::tempdir().unwrap();
    let scene = d.path().join("smoke.toml");
    std::fs::write(&scene, SMOKE).unwrap();
    // point 5 of 7 lies outside the box: the propagated method refuses it by index
    let mut p: Vec<f64> = (0..7)
        .flat_map(|i| [0.1 * i as f64 - 0.3, 0.0, 0.1])
        .collect();
    p[5 * 3] = 3.0;
    let pts = d.path().join("pts.npy");
    write_f64(&pts, &[7, 3], &p);
    let out = d.path().join("od.npy");
    let args = |shard: Option<&str>| -> Vec<String> {
        let mut v: Vec<String> = ["smoke", "optical-depth"].map(String::from).to_vec();
        v.push(scene.display().to_string());
        v.extend(["--points".into(), pts.display().to_string()]);
        v.extend(["--light", "0", "--method", "opv", "--out"].map(String::from));
        v.push(out.display().to_string());
        if let Some(s) = shard {
            v.extend(["--shard".into(), s.into()]);
        }
        v
    };
    let one = args(None);
    let e1 = run_code(
        2,
        &one.iter()
            .map(|x| x as &dyn AsRef<std::ffi::OsStr>)
            .collect::<Vec<_>>(),
    );
    assert!(e1.contains("points[5]"), "{e1}");
    // shard 1/2 holds points 3..7: its error names points[5] too, not points[2]
    let sh = args(Some("1/2"));
    let e2 = run_code(
        2,
        &sh.iter()
            .map(|x| x as &dyn AsRef<std::ffi::OsStr>)
            .collect::<Vec<_>>(),
    );
    assert_eq!(e1, e2);
    // shard 0/2 (points 0..3) has no bad point
    let ok = args(Some("0/2"));
    run_ok(
        &ok.iter()
            .map(|x| x as &dyn AsRef<std::ffi::OsStr>)
            .collect::<Vec<_>>(),
    );
}
