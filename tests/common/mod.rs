//! Scaffolding shared by the CLI tests: running the binary, fixture paths, reading outputs.
#![allow(dead_code)]

pub mod f32_fog;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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

/// Runs `brume` with `args`, returning its output (never panics on a failing command).
pub fn run<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    brume().args(args).output().expect("the brume binary runs")
}

/// Runs `brume` with `args` and requires success, printing its stderr otherwise.
pub fn run_ok<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let out = run(args);
    assert!(
        out.status.success(),
        "brume failed ({:?}): {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The process' stderr as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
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

/// The exit code of `brume --quiet diff A B [extra…]`.
pub fn diff_code(a: &Path, b: &Path, extra: &[&std::ffi::OsStr]) -> Option<i32> {
    brume()
        .args(["--quiet", "diff"])
        .arg(a)
        .arg(b)
        .args(extra)
        .status()
        .unwrap()
        .code()
}
