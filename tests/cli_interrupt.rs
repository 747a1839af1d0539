//! An interrupted run (Ctrl-C) exits with 130 and leaves no temporary file and no half-written
//! output: every file it left is complete and readable.

mod support;

#[cfg(unix)]
#[test]
fn ctrl_c_leaves_only_complete_outputs() {
    use std::process::Command;
    let dir = tempfile::tempdir().unwrap();
    let mut child = support::brume()
        .args(["--quiet", "demo", "--out"])
        .arg(dir.path())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let code = child.wait().unwrap().code();
    // 130 from the handler; 0 if the demo finished before the signal arrived
    assert!(code == Some(130) || code == Some(0), "{code:?}");
    let mut stack = vec![dir.path().to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            assert!(
                !name.starts_with(".brume-tmp-"),
                "temporary file left: {}",
                p.display()
            );
            if p.is_dir() {
                stack.push(p);
            } else if name.ends_with(".npy") || name.ends_with(".exr") || name.ends_with(".png") {
                brume::io::read_field(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            }
        }
    }
}
