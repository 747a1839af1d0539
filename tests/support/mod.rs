//! The one scaffolding module of the integration tests, reached as `mod support;`.
//!
//! - here: running the binary, fixture paths, reading and writing arrays and reports, rayon
//!   pools of a given size ([`in_pool`]), renders compared bit for bit
//!   ([`assert_same_radiance`]), the smoke emulations that change one GPU knob.
//!   Arguments are `&[&dyn AsRef<OsStr>]`, so strings and paths mix:
//!   `run_ok(&[&"--quiet", &"budget", &scene, &"--out", &dir])`;
//! - [`fog`]: independent references for the fog tests (brute-force spline evaluation and
//!   breakpoints, their own Gauss–Legendre);
//! - [`f32_fog`]: a plain-f32 re-implementation of the as-stated `thesis` integrator;
//! - [`fog_skip`]: maps, models and rays of the fog skipping tests.
//!
//! Seeded randomness comes from `brume::num::rng`.
#![allow(dead_code)]

pub mod f32_fog;
pub mod fog;
pub mod fog_skip;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Asserts that `got` has `want`'s radiance bit for bit, pixel by pixel and channel by channel
/// (`label` names the case in the message); returns the number of `want`'s pixels with a
/// positive red channel.
pub fn assert_same_radiance(
    got: &brume::image::Image,
    want: &brume::image::Image,
    label: &str,
) -> usize {
    assert_eq!(
        got.radiance.len(),
        want.radiance.len(),
        "{label}: pixel count"
    );
    let mut lit = 0;
    for (i, (a, b)) in got.radiance.iter().zip(&want.radiance).enumerate() {
        for c in 0..3 {
            assert_eq!(
                a[c].to_bits(),
                b[c].to_bits(),
                "{label}, pixel {i}, channel {c}: {} vs {}",
                a[c],
                b[c]
            );
        }
        lit += usize::from(b[0] > 0.0);
    }
    lit
}

/// `f()` run in a fresh rayon pool of `n` threads (the determinism tests compare 1, 2, 8).
pub fn in_pool<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
        .install(f)
}

/// The emulations that change one GPU knob of the oracle's configuration each: 16-bit
/// storage, the propagation in f32 with FMA, 8-bit trilinear weights.
pub fn single_knob_emulations() -> [brume::smoke::render::GpuEmulation; 3] {
    use brume::real::Arith;
    use brume::smoke::render::GpuEmulation;
    [
        GpuEmulation {
            storage: brume::io::Dtype::F16,
            ..GpuEmulation::ORACLE
        },
        GpuEmulation {
            propagation: Arith::F32Fma,
            ..GpuEmulation::ORACLE
        },
        GpuEmulation {
            filter8: true,
            ..GpuEmulation::ORACLE
        },
    ]
}

/// Command-line arguments of mixed kinds (string literals, paths).
pub type Args<'a> = [&'a dyn AsRef<OsStr>];

/// The `brume` binary under test.
pub fn brume() -> Command {
    Command::new(env!("CARGO_BIN_EXE_brume"))
}

/// `fixtures/<rel>` in the crate.
pub fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(rel)
}

/// Runs `brume args…` and returns its output (whatever the exit status).
pub fn run(args: &Args) -> Output {
    brume()
        .args(args.iter().map(|a| a.as_ref()))
        .output()
        .expect("the brume binary runs")
}

/// Runs `brume args…` and requires success, showing its stderr otherwise.
pub fn run_ok(args: &Args) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "brume {:?} failed ({:?}): {}",
        args.iter().map(|a| a.as_ref()).collect::<Vec<_>>(),
        out.status.code(),
        stderr(&out)
    );
    out
}

/// Runs `brume args…`, requires exit code `code`, and returns its stderr.
pub fn run_code(code: i32, args: &Args) -> String {
    let out = run(args);
    assert_eq!(
        out.status.code(),
        Some(code),
        "brume {:?}: {}",
        args.iter().map(|a| a.as_ref()).collect::<Vec<_>>(),
        stderr(&out)
    );
    stderr(&out)
}

/// The process' stderr as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The process' stdout followed by its stderr, as text.
pub fn text(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned() + &stderr(out)
}

/// Parses a JSON file.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Writes a 1-to-4-D f64 array as .npy.
pub fn write_f64(path: &Path, shape: &[usize], data: &[f64]) {
    brume::io::write_npy(path, shape, data, brume::io::Dtype::F64).unwrap();
}

/// The exit code of `brume --quiet diff A B extra…`.
pub fn diff_code(a: &Path, b: &Path, extra: &Args) -> Option<i32> {
    let mut args: Vec<&dyn AsRef<OsStr>> = vec![&"--quiet", &"diff", &a, &b];
    args.extend_from_slice(extra);
    run(&args).status.code()
}

/// A seeded mix of narrow and wide smoke particles in [-1.2, 1.2]³ (every third one wide).
pub fn mixed_particles(n: usize, seed: u64) -> Vec<brume::smoke::model::Rbf> {
    let mut r = brume::num::rng::Lcg(seed);
    (0..n)
        .map(|i| brume::smoke::model::Rbf {
            center: r.v(glam::DVec3::splat(-1.2), glam::DVec3::splat(1.2)),
            density: 0.5 + 3.0 * r.f(),
            // alternate narrow and wide particles
            inverse_width: if i % 3 == 0 {
                1.0 + r.f()
            } else {
                6.0 + 10.0 * r.f()
            },
        })
        .collect()
}
