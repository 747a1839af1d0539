//! Atomic writes (`brume::io::atomic_write`) as a user sees them: outputs get the usual
//! permissions of a new file, 0666 less the umask, not the temporary file's owner-only 0600.
//! Reference: the umask arithmetic of open(2), with the umask set by the shell that runs the
//! binary.

#[cfg(unix)]
#[test]
fn outputs_get_0666_less_the_umask() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    for (umask, expected) in [
        ("022", 0o644),
        ("027", 0o640),
        ("002", 0o664),
        ("077", 0o600),
    ] {
        let out = dir.path().join(format!("julia_{umask}.npy"));
        let status = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!(
                "umask {umask} && exec \"$0\" --quiet fogmap julia --size 8,8 --out \"$1\""
            ))
            .arg(env!("CARGO_BIN_EXE_brume"))
            .arg(&out)
            .status()
            .unwrap();
        assert!(status.success(), "umask {umask}");
        let mode = std::fs::metadata(&out).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, expected, "umask {umask}: mode {mode:o}");
    }
}
