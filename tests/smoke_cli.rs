//! `brume smoke …`: the command-line contract, end to end, and its refusals.

use brume::io::{read_npy, write_npy, Dtype};
use std::path::Path;
use std::process::Command;

fn brume(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_brume"))
        .args(args)
        .output()
        .expect("run brume");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const SCENE: &str = r#"
[volume]
min = [-1, -1, -1]
max = [1, 1, 1]
extinction_resolution = [12, 10, 8]
occlusion_resolution = [6, 5, 4]
[[rbf]]
center = [0.1, 0, 0]
density = 3.0
inverse_width = 3.0
[[light]]
position = [0.05, 0.6, 0.1]
intensity = 1
[[light]]
position = [-0.5, -0.5, 0.5]
intensity = [1, 0.5, 0.2]
[camera]
position = [0, 0, 3]
target = [0, 0, 0]
up = [0, 1, 0]
fov = 40
resolution = [6, 4]
"#;

/// fixtures/smoke/teapot_box.toml at extinction resolution `res` (its box OBJ by absolute path).
fn teapot_box(res: &str) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smoke/teapot_box.toml");
    std::fs::read_to_string(&root)
        .unwrap()
        .replace("[40, 40, 40]", res)
        .replace(
            "cornell_box.obj",
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("fixtures/smoke/cornell_box.obj")
                .to_str()
                .unwrap(),
        )
}

fn scene(dir: &Path, text: &str) -> String {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let i = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let p = dir.join(format!("scene{i}.toml"));
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn inject_writes_volume_and_manifest_in_both_layouts() {
    let d = tempfile::tempdir().unwrap();
    let s = scene(d.path(), SCENE);
    let out = d.path().join("a");
    let (c, _, e) = brume(&[
        "smoke",
        "inject",
        &s,
        "--out",
        out.to_str().unwrap(),
        "--precision",
        "f64",
        "--gpu-layout",
    ]);
    assert_eq!(c, 0, "{e}");
    let a = read_npy(&out.join("extinction.npy")).unwrap();
    assert_eq!(a.shape, vec![12, 10, 8]);
    let m: serde_json::Value = brume::io::read_json(&out.join("extinction.json")).unwrap();
    assert_eq!(m["schema_version"], 1);
    assert_eq!(m["layout"], "xyz");
    assert_eq!(m["resolution"], serde_json::json!([12, 10, 8]));
    let rgba = read_npy(&out.join("extinction_rgba.npy")).unwrap();
    assert_eq!(rgba.shape, vec![8, 10, 12, 4]);
    let outz = d.path().join("z");
    let (c, _, e) = brume(&[
        "smoke",
        "inject",
        &s,
        "--out",
        outz.to_str().unwrap(),
        "--precision",
        "f64",
        "--layout",
        "zyx",
    ]);
    assert_eq!(c, 0, "{e}");
    let z = read_npy(&outz.join("extinction.npy")).unwrap();
    assert_eq!(z.shape, vec![8, 10, 12]);
    // [ix, iy, iz] of the xyz file equals [iz, iy, ix] of the zyx file
    for (i, j, k) in [(0, 0, 0), (3, 7, 5), (11, 9, 7)] {
        assert_eq!(a.data[(i * 10 + j) * 8 + k], z.data[(k * 10 + j) * 12 + i]);
    }
    // the peak of the injected Gaussian sits near its centre cell and matches ρ at that centre
    let h = [2.0 / 12.0, 0.2, 0.25];
    let (i, j, k) = (6, 5, 4);
    let x = [
        -1.0 + (i as f64 + 0.5) * h[0],
        -1.0 + (j as f64 + 0.5) * h[1],
        -1.0 + (k as f64 + 0.5) * h[2],
    ];
    let r2 = (x[0] - 0.1f64).powi(2) + x[1].powi(2) + x[2].powi(2);
    let want = 3.0 * (-9.0 * r2).exp();
    assert!((a.data[(i * 10 + j) * 8 + k] - want).abs() < 1e-6 * want);
}

#[test]
fn propagate_writes_one_volume_per_light_and_gpu_textures() {
    let d = tempfile::tempdir().unwrap();
    let s = scene(d.path(), SCENE);
    let out = d.path().join("o");
    for m in ["opv", "opv-literal", "corrected"] {
        let (c, _, e) = brume(&[
            "smoke",
            "propagate",
            &s,
            "--out",
            out.to_str().unwrap(),
            "--method",
            m,
            "--gpu-layout",
        ]);
        assert_eq!(c, 0, "{m}: {e}");
    }
    let v = read_npy(&out.join("occlusion_1.npy")).unwrap();
    assert_eq!(v.shape, vec![6, 5, 4]);
    let t = read_npy(&out.join("occlusion_rgba_0.npy")).unwrap();
    assert_eq!(t.shape, vec![4, 5, 6, 4]);
    // channel 1 holds light 1, as f16
    let f = v.data[(2 * 5 + 3) * 4 + 1];
    let g = t.data[((1 * 5 + 3) * 6 + 2) * 4 + 1];
    assert!((f - g).abs() <= 1e-3 * f.abs() + 1e-7);
    // ping-pong gives the same file
    let out2 = d.path().join("p");
    let (c, _, e) = brume(&[
        "smoke",
        "propagate",
        &s,
        "--out",
        out2.to_str().unwrap(),
        "--pingpong",
        "--precision",
        "f64",
    ]);
    assert_eq!(c, 0, "{e}");
    let (c, _, _) = brume(&[
        "smoke",
        "propagate",
        &s,
        "--out",
        out.to_str().unwrap(),
        "--precision",
        "f64",
    ]);
    assert_eq!(c, 0);
    assert_eq!(
        read_npy(&out2.join("occlusion_0.npy")).unwrap().data,
        read_npy(&out.join("occlusion_0.npy")).unwrap().data
    );
}

#[test]
fn optical_depth_methods_agree_where_they_should_and_refuse_where_they_must() {
    let d = tempfile::tempdir().unwrap();
    let s = scene(d.path(), SCENE);
    let pts = d.path().join("p.npy");
    let p = [0.3, -0.2, 0.1, -0.6, 0.4, -0.3, 0.0, 0.0, 0.0];
    write_npy(&pts, &[3, 3], &p, Dtype::F64).unwrap();
    let mut res = std::collections::HashMap::new();
    for m in ["opv", "opv-literal", "corrected", "dda", "exact"] {
        let o = d.path().join(format!("{m}.npy"));
        let (c, _, e) = brume(&[
            "smoke",
            "optical-depth",
            &s,
            "--points",
            pts.to_str().unwrap(),
            "--light",
            "0",
            "--method",
            m,
            "--out",
            o.to_str().unwrap(),
        ]);
        assert_eq!(c, 0, "{m}: {e}");
        let t = read_npy(&o).unwrap();
        assert_eq!(t.shape, vec![3]);
        res.insert(m, t.data);
    }
    // exact: the library's closed form (itself tested against quadrature)
    let scn = brume::smoke::Scene::load(Path::new(&s)).unwrap();
    for i in 0..3 {
        let x = glam::DVec3::new(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
        let e = brume::smoke::optical_depth::exact_rbf(
            &scn.rbfs,
            scn.volume.min,
            scn.volume.max,
            x,
            scn.lights[0].position,
        );
        assert_eq!(res["exact"][i], e);
    }
    // the DDA through a fine point-sampled EV converges to the same integral (midpoint rule:
    // O(h²) per cell)
    let fine = scene(d.path(), &SCENE.replace("[12, 10, 8]", "[64, 64, 64]"));
    let o = d.path().join("fine.npy");
    let (c, _, e) = brume(&[
        "smoke",
        "optical-depth",
        &fine,
        "--points",
        pts.to_str().unwrap(),
        "--light",
        "0",
        "--method",
        "dda",
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(c, 0, "{e}");
    let t = read_npy(&o).unwrap().data;
    for i in 0..3 {
        let coarse_err = (res["dda"][i] - res["exact"][i]).abs();
        let fine_err = (t[i] - res["exact"][i]).abs();
        assert!(
            fine_err < 0.02 * res["exact"][i] && fine_err < coarse_err,
            "{i}: {fine_err} {coarse_err}"
        );
    }
    // light outside the box: exact works, propagation refuses with the reason
    let out_scene = SCENE.replace("position = [0.05, 0.6, 0.1]", "position = [0.05, 3.0, 0.1]");
    let s2 = scene(d.path(), &out_scene);
    let o = d.path().join("x.npy");
    let (c, _, e) = brume(&[
        "smoke",
        "optical-depth",
        &s2,
        "--points",
        pts.to_str().unwrap(),
        "--light",
        "0",
        "--method",
        "exact",
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(c, 0, "{e}");
    let (c, _, e) = brume(&[
        "smoke",
        "optical-depth",
        &s2,
        "--points",
        pts.to_str().unwrap(),
        "--light",
        "0",
        "--method",
        "opv",
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(c, 2);
    assert!(e.contains("outside") && e.contains("light's cell"), "{e}");
    let (c, _, e) = brume(&[
        "smoke",
        "optical-depth",
        &s,
        "--points",
        pts.to_str().unwrap(),
        "--light",
        "7",
        "--method",
        "dda",
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(c, 2);
    assert!(e.contains("light") && e.contains("0..2"), "{e}");
    // a point outside the box for the OPV read
    write_npy(&pts, &[1, 3], &[5.0, 0.0, 0.0], Dtype::F64).unwrap();
    let (c, _, e) = brume(&[
        "smoke",
        "optical-depth",
        &s,
        "--points",
        pts.to_str().unwrap(),
        "--light",
        "0",
        "--method",
        "opv",
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(c, 2);
    assert!(e.contains("points[0]"), "{e}");
    // malformed points
    write_npy(&pts, &[2, 2], &[0.0; 4], Dtype::F64).unwrap();
    let (c, _, e) = brume(&[
        "smoke",
        "optical-depth",
        &s,
        "--points",
        pts.to_str().unwrap(),
        "--light",
        "0",
        "--method",
        "dda",
        "--out",
        o.to_str().unwrap(),
    ]);
    assert_eq!(c, 2);
    assert!(e.contains("K×3"), "{e}");
}

#[test]
fn bad_scenes_are_refused_naming_the_key_and_nothing_is_written() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    for (bad, key) in [
        (
            SCENE.replace("density = 3.0", "density = nan"),
            "rbf[0].density",
        ),
        (
            SCENE.replace("density = 3.0", "density = -3.0"),
            "rbf[0].density",
        ),
        (
            SCENE.replace("[12, 10, 8]", "[100000, 100000, 100000]"),
            "volume.extinction_resolution",
        ),
        (
            SCENE.replace("[6, 5, 4]", "[0, 5, 4]"),
            "volume.occlusion_resolution",
        ),
        (SCENE.replace("fov = 40", "fov = 400"), "camera.fov"),
        (
            SCENE.replace("[volume]", "[volume]\nextinction = \"missing.npy\""),
            "missing.npy",
        ),
        ("not toml at all [".to_string(), ".toml"),
    ] {
        let s = scene(d.path(), &bad);
        let (c, _, e) = brume(&["smoke", "inject", &s, "--out", out.to_str().unwrap()]);
        assert_eq!(c, 2, "{key}");
        assert!(e.contains(key), "{key}: {e}");
    }
    assert!(!out.join("extinction.npy").exists());
    // an extinction file of the wrong shape, or negative values
    let ev = d.path().join("ev.npy");
    write_npy(&ev, &[12, 10, 7], &vec![1.0; 840], Dtype::F32).unwrap();
    let s = scene(
        d.path(),
        &SCENE.replace("[volume]", "[volume]\nextinction = \"ev.npy\""),
    );
    let (c, _, e) = brume(&["smoke", "inject", &s, "--out", out.to_str().unwrap()]);
    assert_eq!(c, 2);
    assert!(e.contains("ev.npy") && e.contains("[12, 10, 8]"), "{e}");
    let mut v = vec![1.0; 960];
    v[17] = -1.0;
    write_npy(&ev, &[12, 10, 8], &v, Dtype::F32).unwrap();
    let (c, _, e) = brume(&["smoke", "inject", &s, "--out", out.to_str().unwrap()]);
    assert_eq!(c, 2);
    assert!(e.contains("negative") && e.contains("[0, 2, 1]"), "{e}");
    // a malformed OBJ
    std::fs::write(d.path().join("m.obj"), "v 0 0 0\nf 1 2 3\n").unwrap();
    let s = scene(
        d.path(),
        &format!("{SCENE}\n[[mesh]]\nobj = \"m.obj\"\nextinction = 1.0\n"),
    );
    let (c, _, e) = brume(&["smoke", "voxelize", &s, "--out", out.to_str().unwrap()]);
    assert_eq!(c, 2);
    assert!(e.contains("m.obj"), "{e}");
}

#[test]
fn render_writes_exr_and_png_and_trace_lists_steps() {
    let d = tempfile::tempdir().unwrap();
    let s = scene(d.path(), SCENE);
    for m in ["stated", "corrected", "exact"] {
        let img = d.path().join(format!("{m}.exr"));
        let (c, _, e) = brume(&[
            "smoke",
            "render",
            &s,
            "--method",
            m,
            "--out",
            img.to_str().unwrap(),
            "--spp",
            "4",
        ]);
        assert_eq!(c, 0, "{m}: {e}");
        let x = brume::io::read_exr(&img).unwrap();
        assert_eq!((x.width, x.height), (6, 4));
        for ch in ["R", "G", "B"] {
            assert!(x
                .channel(ch)
                .unwrap()
                .iter()
                .all(|v| v.is_finite() && *v >= 0.0));
        }
        assert!(img.with_extension("png").exists());
    }
    let (c, out, e) = brume(&["smoke", "trace", &s, "--pixel", "3,2"]);
    assert_eq!(c, 0, "{e}");
    assert!(
        out.contains("step") && out.contains("rho") && out.contains("radiance"),
        "{out}"
    );
    let (c, _, e) = brume(&["smoke", "trace", &s, "--pixel", "9,2"]);
    assert_eq!(c, 2);
    assert!(e.contains("pixel"), "{e}");
    let (c, _, e) = brume(&[
        "smoke",
        "render",
        &s,
        "--out",
        d.path().join("q.exr").to_str().unwrap(),
        "--spp",
        "3",
    ]);
    assert_eq!(c, 2);
    assert!(e.contains("--spp"), "{e}");
}

#[test]
fn voxelize_reports_the_open_teapot_and_writes_normals() {
    let d = tempfile::tempdir().unwrap();
    let text = teapot_box("[16, 16, 16]");
    let s = scene(d.path(), &text);
    let out = d.path().join("v");
    for mode in ["conservative", "slices"] {
        let (c, _, e) = brume(&[
            "smoke",
            "voxelize",
            &s,
            "--out",
            out.to_str().unwrap(),
            "--mode",
            mode,
        ]);
        assert_eq!(c, 0, "{e}");
        assert!(e.contains("not well formed"), "{e}");
    }
    let g = read_npy(&out.join("geometry.npy")).unwrap();
    assert_eq!(g.shape, vec![16, 16, 16]);
    assert!(g.data.iter().any(|v| *v > 0.0));
    assert!(read_npy(&out.join("normal_y.npy")).is_ok());
}

/// `voxelize --compare`: the class volume and the printed counts equal a count made here from
/// the two voxelisations computed through the library (`voxelise` in each mode, classified by
/// extinction > 0 in this test, not by `voxelise::compare`); the slices are a subset of the
/// conservative set, so class 3 is empty.
#[test]
fn voxelize_compare_counts_equal_independent_count() {
    use brume::smoke::mesh::load_scene_meshes;
    use brume::smoke::voxelise::{voxelise_scene, Mode};
    let d = tempfile::tempdir().unwrap();
    let text = teapot_box("[14, 12, 10]");
    let s = scene(d.path(), &text);
    let out = d.path().join("v");
    let (c, o, e) = brume(&[
        "smoke",
        "voxelize",
        &s,
        "--out",
        out.to_str().unwrap(),
        "--compare",
    ]);
    assert_eq!(c, 0, "{e}");
    let sc = brume::smoke::Scene::load(Path::new(&s)).unwrap();
    let meshes = load_scene_meshes(&sc).unwrap();
    let dims = sc.volume.extinction_resolution;
    let a = voxelise_scene(&sc, &meshes, dims, Mode::Conservative);
    let b = voxelise_scene(&sc, &meshes, dims, Mode::Slices);
    let mut want = [0usize; 4];
    let mut class = Vec::new();
    for (x, y) in a.density.data.iter().zip(&b.density.data) {
        let k = if *x > 0.0 && *y > 0.0 {
            1
        } else if *x > 0.0 {
            2
        } else if *y > 0.0 {
            3
        } else {
            0
        };
        want[k] += 1;
        class.push(k as f64);
    }
    let line = format!(
        "neither {}, both {}, conservative only {}, slices only {}",
        want[0], want[1], want[2], want[3]
    );
    assert!(o.contains(&line), "{o} vs {line}");
    assert!(want[1] > 0 && want[2] > 0, "{line}");
    assert_eq!(want[3], 0, "slices ⊂ conservative");
    let g = read_npy(&out.join("compare.npy")).unwrap();
    assert_eq!(g.shape, dims.to_vec());
    assert_eq!(g.data, class);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    assert_eq!(m["extra"]["counts"]["both"], want[1]);
    eprintln!("voxelize --compare 14×12×10 teapot box: {line}");
}
