//! The golden fixtures: `brume fixtures check` recomputes every case at 1, 2 and 8 threads and
//! finds them bit-identical to each other and to the committed copies; a tampered copy is caught.

use std::path::Path;
use std::process::Command;

fn brume() -> Command {
    Command::new(env!("CARGO_BIN_EXE_brume"))
}

#[test]
fn golden_fixtures_are_reproduced_bit_for_bit_at_every_thread_count() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let out = brume()
        .args(["--quiet", "fixtures", "check", "--fixtures"])
        .arg(&fixtures)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn a_changed_golden_copy_fails_the_check() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&fixtures, dir.path());
    let gold = dir.path().join("golden/patch-integrate/v.npy");
    let mut a = brume::io::read_npy(&gold).unwrap();
    a.data[3] += 1e-9;
    brume::io::write_npy(&gold, &a.shape, &a.data, a.dtype).unwrap();
    let out = brume()
        .args(["fixtures", "check", "--only", "patch", "--fixtures"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("FAIL patch-integrate v.npy"), "{text}");
}
