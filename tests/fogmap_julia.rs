//! Julia fogmaps (ch. 10): closed forms for c = 0, exact symmetry, animation endpoints,
//! determinism, bad parameters.

use brume::fogmap::{density, julia, julia_animation, smooth_escape, JuliaParams};

/// c = 0: z_n = z_0^{2^n}, so the smooth escape time is exactly μ = 1 + log2(ln R / ln|z_0|)
/// for |z_0| > 1 (reference: that closed form), and points with |z_0| < 1 never escape.
#[test]
fn c_zero_matches_closed_form_escape_time() {
    let r = 256.0f64;
    for &(x, y) in &[
        (1.5, 0.0),
        (0.0, -1.01),
        (3.0, 4.0),
        (200.0, 1.0),
        (-1.2, 0.7),
    ] {
        let mod_z = (x * x + y * y as f64).sqrt();
        let want = 1.0 + ((r.ln()) / mod_z.ln()).log2();
        let got = smooth_escape((x, y), (0.0, 0.0), 1000, r).unwrap();
        assert!(
            (got - want).abs() <= 1e-9 * want.abs().max(1.0),
            "z0=({x},{y}) {got} {want}"
        );
    }
    for &(x, y) in &[(0.0, 0.0), (0.5, 0.5), (-0.99, 0.0), (0.0, 0.7)] {
        assert_eq!(smooth_escape((x, y), (0.0, 0.0), 500, r), None);
        let p = JuliaParams {
            c: (0.0, 0.0),
            ..Default::default()
        };
        assert_eq!(
            density((x, y), &p),
            1.0,
            "stable points have the highest density"
        );
    }
    // faster escape → lower density
    let p = JuliaParams {
        c: (0.0, 0.0),
        ..Default::default()
    };
    assert!(density((1.1, 0.0), &p) > density((2.0, 0.0), &p));
    assert!(density((2.0, 0.0), &p) > density((20.0, 0.0), &p));
}

/// (−z)² = z², so the map of a window symmetric about 0 is exactly invariant under a 180°
/// rotation, whatever c (bit-exact: the orbits coincide after one step).
#[test]
fn point_symmetry_is_exact() {
    let p = JuliaParams {
        c: (-0.8, 0.156),
        window: [-1.5, -1.0, 1.5, 1.0],
        size: [48, 32],
        ..Default::default()
    };
    let m = julia(&p).unwrap();
    let (w, h) = (48, 32);
    for i in 0..h {
        for k in 0..w {
            assert_eq!(m[i * w + k], m[(h - 1 - i) * w + (w - 1 - k)], "({i},{k})");
        }
    }
    assert!(m.iter().all(|v| (0.0..=1.0).contains(v)));
    assert!(m.iter().any(|&v| v == 1.0) && m.iter().any(|&v| v < 0.5));
}

#[test]
fn row_zero_is_the_top_of_the_window() {
    let p = JuliaParams {
        size: [4, 2],
        window: [0.0, 0.0, 4.0, 2.0],
        ..Default::default()
    };
    assert_eq!(p.position(0, 0), (0.5, 1.5));
    assert_eq!(p.position(1, 3), (3.5, 0.5));
}

#[test]
fn animation_endpoints_and_thread_determinism() {
    let p = JuliaParams {
        size: [40, 30],
        ..Default::default()
    };
    let frames = julia_animation(&p, (-0.7, 0.27), 4).unwrap();
    assert_eq!(frames.len(), 4);
    assert_eq!(frames[0], julia(&p).unwrap());
    let last_exact = julia(&JuliaParams {
        c: (-0.8 + (-0.7 - -0.8) * 1.0, 0.156 + (0.27 - 0.156) * 1.0),
        ..p.clone()
    })
    .unwrap();
    assert_eq!(frames[3], last_exact);
    assert_ne!(frames[3], frames[0]);
    let run = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(|| julia(&p).unwrap())
    };
    let one: Vec<u64> = run(1).iter().map(|v| v.to_bits()).collect();
    for n in [2, 8] {
        let other: Vec<u64> = run(n).iter().map(|v| v.to_bits()).collect();
        assert_eq!(one, other);
    }
}

#[test]
fn bad_parameters_are_refused() {
    let bad = [
        JuliaParams {
            size: [0, 4],
            ..Default::default()
        },
        JuliaParams {
            window: [1.0, 0.0, 0.0, 1.0],
            ..Default::default()
        },
        JuliaParams {
            c: (f64::NAN, 0.0),
            ..Default::default()
        },
        JuliaParams {
            bailout: 1.0,
            ..Default::default()
        },
        JuliaParams {
            iterations: 0,
            ..Default::default()
        },
        JuliaParams {
            gamma: -1.0,
            ..Default::default()
        },
    ];
    for p in bad {
        assert!(julia(&p).is_err(), "{p:?}");
    }
    assert!(julia_animation(&JuliaParams::default(), (0.0, 0.0), 0).is_err());
}

#[test]
fn cli_writes_maps_and_animation_frames() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("f.npy");
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_brume"))
        .args([
            "fogmap",
            "julia",
            "--c",
            "-0.8,0.156",
            "--window",
            "-0.7,0,-0.35,0.35",
            "--size",
            "20,10",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let a = brume::io::read_npy(&out).unwrap();
    assert_eq!(a.shape, vec![10, 20]);
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_brume"))
        .args([
            "fogmap", "julia", "--size", "8,8", "--frames", "3", "--c-to", "-0.7,0.2",
        ])
        .arg("--out")
        .arg(d.path().join("a.png"))
        .output()
        .unwrap();
    assert!(st.status.success());
    for f in 0..3 {
        assert!(d.path().join(format!("a_{f:03}.png")).exists());
    }
    let st = std::process::Command::new(env!("CARGO_BIN_EXE_brume"))
        .args(["fogmap", "julia", "--size", "8,x", "--out"])
        .arg(d.path().join("b.npy"))
        .output()
        .unwrap();
    assert!(!st.status.success() && String::from_utf8_lossy(&st.stderr).contains("size"));
}
