//! `brume patch` command line: plumbing (shapes, row order, --cell, errors). The values are
//! checked against closed forms (linear φφ: √2·2/3 on the diagonal of its support, ¼ on the
//! knot-line segment) and, row by row, against the library's segment_integral, whose own
//! correctness is established in tests/patch_exact.rs.

use brume::bspline::BSpline;
use brume::io::{read_npy, write_npy, Dtype};
use brume::patch::{segment_integral, PatchTable, Product};
mod support;

use glam::DVec2;
use std::ffi::OsStr;
use std::path::Path;
use support::{run, run_code, run_ok, stderr, Args};

/// `brume --quiet patch integrate opts… --segments S --out V`, which must succeed.
fn integrate(opts: &Args, segments: &Path, out: &Path) {
    let head: [&dyn AsRef<OsStr>; 3] = [&"--quiet", &"patch", &"integrate"];
    run_ok(&[&head[..], opts, &[&"--segments", &segments, &"--out", &out]].concat());
}

#[test]
fn integrate_writes_k_values_in_row_order() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("s.npy");
    let v = dir.path().join("v.npy");
    let rows = [
        [0.0, 0.0, 2.0, 2.0],
        [0.0, 0.5, 1.0, 0.5],
        [1.0, -3.0, 1.0, 5.0],
        [0.3, 0.2, 0.3, 0.2],
        [5.0, 5.0, 6.0, 7.0],
    ];
    let data: Vec<f64> = rows.iter().flatten().copied().collect();
    write_npy(&s, &[rows.len(), 4], &data, Dtype::F64).unwrap();
    integrate(&[&"--basis", &"linear", &"--function", &"phi_phi"], &s, &v);
    let a = read_npy(&v).unwrap();
    assert_eq!(a.shape, vec![rows.len()]);
    assert!((a.data[0] - std::f64::consts::SQRT_2 * 2.0 / 3.0).abs() < 1e-15);
    assert!((a.data[1] - 0.25).abs() < 1e-15);
    assert!((a.data[2] - 1.0).abs() < 1e-15);
    assert_eq!(a.data[3], 0.0);
    assert_eq!(a.data[4], 0.0);
    // --cell restricts; every function name works
    let bs = BSpline::new(3).unwrap();
    for f in Product::ALL {
        integrate(
            &[
                &"--basis",
                &"quadratic",
                &"--function",
                &f.name(),
                &"--cell",
                &"1,2",
                &"--precision",
                &"f32",
            ],
            &s,
            &v,
        );
        let a = read_npy(&v).unwrap();
        assert_eq!(a.dtype, Dtype::F32);
        for (k, r) in rows.iter().enumerate() {
            let want = segment_integral(
                &bs,
                f,
                DVec2::new(r[0], r[1]),
                DVec2::new(r[2], r[3]),
                Some((1, 2)),
            )
            .unwrap();
            assert_eq!(a.data[k], want as f32 as f64, "{f} row {k}");
        }
    }
}

#[test]
fn integrate_and_table_refuse_bad_input_with_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("s.npy");
    let v = dir.path().join("v.npy");
    let run = |extra: &[&str], data: &[f64], shape: &[usize]| {
        write_npy(&s, shape, data, Dtype::F64).unwrap();
        let mut args: Vec<&dyn AsRef<OsStr>> = vec![&"patch", &"integrate", &"--basis", &"linear"];
        args.extend(extra.iter().map(|e| e as &dyn AsRef<OsStr>));
        args.extend([&"--segments" as &dyn AsRef<OsStr>, &s, &"--out", &v]);
        let out = run(&args);
        (out.status.code(), stderr(&out))
    };
    let ok = [0.0, 0.0, 1.0, 1.0];
    let (code, err) = run(
        &["--function", "phi_phi"],
        &[0.0, f64::NAN, 1.0, 1.0],
        &[1, 4],
    );
    assert_eq!(code, Some(2));
    assert!(
        err.contains("non-finite") && err.contains("[0, 1]"),
        "{err}"
    );
    let (code, err) = run(&["--function", "phi_phi"], &[0.0; 6], &[2, 3]);
    assert_eq!(code, Some(2));
    assert!(err.contains("K×4"), "{err}");
    let (code, err) = run(&["--function", "phi_phy"], &ok, &[1, 4]);
    assert_eq!(code, Some(2));
    assert!(err.contains("phi_phi, phi_psi"), "{err}");
    let (code, err) = run(&["--function", "phi_psi", "--cell", "2,0"], &ok, &[1, 4]);
    assert_eq!(code, Some(2));
    assert!(err.contains("outside the support"), "{err}");
    let (code, err) = run(&["--function", "phi_psi", "--cell", "1"], &ok, &[1, 4]);
    assert_eq!(code, Some(2));
    assert!(err.contains("I,J"), "{err}");
    let (code, _) = run(&["--function", "phi_psi", "--cell", "-1,0"], &ok, &[1, 4]);
    assert_eq!(code, Some(2));
    assert!(!v.exists(), "no output after a failure");
    // table: n out of range, bad basis
    for args in [
        ["--basis", "linear", "--n", "1"],
        ["--basis", "linear", "--n", "100"],
        ["--basis", "cubic", "--n", "4"],
    ] {
        let t = dir.path().join("t.exr");
        let (b, n) = (args[1], args[3]);
        run_code(
            2,
            &[&"patch", &"table", &"--basis", &b, &"--n", &n, &"--out", &t],
        );
        assert!(!dir.path().join("t.exr").exists());
    }
}

#[test]
fn table_command_writes_the_library_table() {
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path().join("t.exr");
    let npy = dir.path().join("t.npy");
    let haar4: [&dyn AsRef<OsStr>; 7] = [
        &"--quiet", &"patch", &"table", &"--basis", &"haar", &"--n", &"4",
    ];
    run_ok(&[&haar4[..], &[&"--out", &t, &"--npy", &npy]].concat());
    let bs = BSpline::new(1).unwrap();
    let want = PatchTable::build(&bs, 4).unwrap();
    assert_eq!(PatchTable::read_exr(&t, &bs).unwrap(), want);
    let a = read_npy(&npy).unwrap();
    assert_eq!(a.shape, vec![32, 32]);
    let w: Vec<f64> = want.texels().iter().map(|&v| v as f64).collect();
    assert_eq!(a.data, w);
    // --precision f16: the library's half-rounded table
    run_ok(&[&haar4[..], &[&"--precision", &"f16", &"--out", &t]].concat());
    let half = want.rounded(Dtype::F16);
    assert_eq!(PatchTable::read_exr(&t, &bs).unwrap(), half);
    run_code(
        2,
        &[&haar4[1..], &[&"--precision", &"f64", &"--out", &t]].concat(),
    );
}

#[test]
fn integrate_is_bit_identical_across_thread_counts() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("s.npy");
    let mut lcg = brume::num::rng::Lcg(12345);
    let data: Vec<f64> = (0..4000).map(|_| lcg.f() * 7.0 - 1.0).collect();
    write_npy(&s, &[1000, 4], &data, Dtype::F64).unwrap();
    let mut outs = Vec::new();
    for threads in ["1", "2", "8"] {
        let v = dir.path().join(format!("v{threads}.npy"));
        integrate(
            &[
                &"--threads",
                &threads,
                &"--basis",
                &"quadratic",
                &"--function",
                &"psi_psi",
            ],
            &s,
            &v,
        );
        outs.push(std::fs::read(&v).unwrap());
    }
    assert_eq!(outs[0], outs[1]);
    assert_eq!(outs[0], outs[2]);
}
