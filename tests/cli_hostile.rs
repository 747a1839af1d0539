//! Hostile output paths and resource requests, end to end: every case the binary must refuse
//! with a clear error (exit 2) while leaving what was there untouched, byte for byte. The
//! reference is the file system itself: each test records the bytes (or the file type) before the
//! run and compares after.

mod support;

use std::path::{Path, PathBuf};
use support::{run, stderr, write_f64};

/// A 16×16 map with values in (0, 1).
fn map16() -> Vec<f64> {
    (0..256)
        .map(|i| 0.5 + 0.4 * ((i % 16) as f64 * 0.4).sin() * ((i / 16) as f64 * 0.3).cos())
        .collect()
}

/// Every file under `dir` with its bytes, sorted by path.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap_or_default()));
            }
        }
    }
    out.sort();
    out
}

fn decompose(input: &Path, extra: &[&str], out: &Path) -> std::process::Output {
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![
        &"--quiet",
        &"wavelet",
        &"decompose",
        &input,
        &"--basis",
        &"quadratic",
        &"--boundary",
        &"zero",
    ];
    if !extra.contains(&"--levels") {
        args.extend([&"--levels" as &dyn AsRef<std::ffi::OsStr>, &"2"]);
    }
    args.extend(extra.iter().map(|e| e as &dyn AsRef<std::ffi::OsStr>));
    args.extend([&"--out" as &dyn AsRef<std::ffi::OsStr>, &out]);
    run(&args)
}

/// Requires exit 2 with every `needles` in stderr; returns stderr.
fn refused(out: &std::process::Output, needles: &[&str]) -> String {
    let e = stderr(out);
    assert_eq!(out.status.code(), Some(2), "expected a refusal: {e}");
    for n in needles {
        assert!(e.contains(n), "`{n}` not in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
    e
}

/// A folder with a map and its pyramid `P`.
fn with_pyramid() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let m = d.path().join("m.npy");
    write_f64(&m, &[16, 16], &map16());
    let p = d.path().join("P");
    let o = decompose(&m, &[], &p);
    assert!(o.status.success(), "{}", stderr(&o));
    (d, m, p)
}

#[cfg(unix)]
#[test]
fn special_output_paths_are_refused_and_left_as_they_were() {
    use std::os::unix::fs::FileTypeExt;
    let (d, _m, p) = with_pyramid();
    // a symbolic link: neither replaced nor written through
    let target = d.path().join("target.npy");
    std::fs::write(&target, b"keep me").unwrap();
    let link = d.path().join("link.npy");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let o = run(&[&"wavelet", &"reconstruct", &p, &"--out", &link]);
    refused(&o, &["link.npy", "symbolic link"]);
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read(&target).unwrap(), b"keep me");
    // a FIFO
    let fifo = d.path().join("pipe.npy");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let o = run(&[&"wavelet", &"reconstruct", &p, &"--out", &fifo]);
    refused(&o, &["pipe.npy", "FIFO"]);
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
    // a directory where a file is expected
    let o = run(&[&"wavelet", &"reconstruct", &p, &"--out", &d.path()]);
    refused(&o, &["directory"]);
    // a character device: a private copy of /dev/null made with mknod where that is allowed
    // (root), so a regression could never replace the system's own
    let dev = d.path().join("null.npy");
    let made = std::process::Command::new("mknod")
        .arg(&dev)
        .args(["c", "1", "3"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if made {
        let o = run(&[&"wavelet", &"reconstruct", &p, &"--out", &dev]);
        refused(&o, &["character device"]);
        assert!(std::fs::symlink_metadata(&dev)
            .unwrap()
            .file_type()
            .is_char_device());
    } else {
        eprintln!("mknod not permitted here: the character-device case is covered by the library's unit test only");
    }
    // an output folder that is a link or a file
    let dlink = d.path().join("Plink");
    std::os::unix::fs::symlink(&p, &dlink).unwrap();
    let o = decompose(&d.path().join("m.npy"), &[], &dlink);
    refused(&o, &["symbolic link"]);
    let o = decompose(&d.path().join("m.npy"), &[], &target);
    refused(&o, &["not a directory"]);
    assert_eq!(std::fs::read(&target).unwrap(), b"keep me");
}

#[test]
fn outputs_naming_inputs_are_refused() {
    let (d, m, p) = with_pyramid();
    let before = snapshot(d.path());
    // wavelet reconstruct P --out P/approx.npy
    let o = run(&[
        &"wavelet",
        &"reconstruct",
        &p,
        &"--out",
        &p.join("approx.npy"),
    ]);
    refused(&o, &["approx.npy", "input of this run"]);
    // wavelet deconstruct P --out P, and through another spelling of the same folder
    let o = run(&[&"wavelet", &"deconstruct", &p, &"--out", &p]);
    refused(&o, &["input of this run"]);
    let other = d.path().join("P").join("..").join("P");
    let o = run(&[&"wavelet", &"deconstruct", &p, &"--out", &other]);
    refused(&o, &["input of this run"]);
    // decompose a layer of P into P
    let o = decompose(&p.join("approx.npy"), &[], &p);
    refused(&o, &["input of this run"]);
    // diff a.npy b.npy --json a.npy
    let b = d.path().join("b.npy");
    write_f64(&b, &[16, 16], &map16());
    let o = run(&[&"--quiet", &"diff", &m, &b, &"--json", &m]);
    refused(&o, &["m.npy", "input of this run"]);
    // the same file by a relative path with `.` in it
    let o = support::brume()
        .current_dir(d.path())
        .args(["--quiet", "diff", "m.npy", "b.npy", "--json", "./b.npy"])
        .output()
        .unwrap();
    refused(&o, &["input of this run"]);
    let mut after = snapshot(d.path());
    after.retain(|(p, _)| !p.ends_with("b.npy"));
    assert_eq!(before, after, "an input changed");
}

/// The fog scene of `fixtures/fog/scene16.toml` with a PNG fogmap `map.png` beside it.
fn png_fog_scene(d: &Path) -> PathBuf {
    let text = std::fs::read_to_string(support::fixture("fog/scene16.toml"))
        .unwrap()
        .replace("fogmap16.npy", "map.png");
    let scene = d.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    brume::io::write_png_gray16(&d.join("map.png"), 16, 16, &map16()).unwrap();
    scene
}

#[test]
fn fog_outputs_naming_inputs_or_each_other_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let scene = png_fog_scene(d.path());
    let map_before = std::fs::read(d.path().join("map.png")).unwrap();
    // fog render --out map.exr would write its default preview map.png over the fogmap
    let o = run(&[
        &"--quiet",
        &"fog",
        &"render",
        &scene,
        &"--out",
        &d.path().join("map.exr"),
    ]);
    refused(&o, &["map.png", "input of this run"]);
    assert!(
        !d.path().join("map.exr").exists(),
        "nothing is written before the refusal"
    );
    assert_eq!(std::fs::read(d.path().join("map.png")).unwrap(), map_before);
    // --png same.exr --out same.exr
    let same = d.path().join("same.exr");
    let o = run(&[
        &"--quiet", &"fog", &"render", &scene, &"--out", &same, &"--png", &same,
    ]);
    refused(&o, &["same.exr", "same file"]);
    assert!(!same.exists());
    // fog optical-depth --rays r.npy --out r.npy
    let rays = d.path().join("r.npy");
    let o = run(&[&"--quiet", &"fog", &"rays", &scene, &"--out", &rays]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rays_before = std::fs::read(&rays).unwrap();
    let o = run(&[
        &"--quiet",
        &"fog",
        &"optical-depth",
        &scene,
        &"--rays",
        &rays,
        &"--out",
        &rays,
    ]);
    refused(&o, &["r.npy", "input of this run"]);
    assert_eq!(std::fs::read(&rays).unwrap(), rays_before);
    // zero rays: a clear refusal, not a panic inside the EXR writer
    let empty = d.path().join("empty.npy");
    write_f64(&empty, &[0, 7], &[]);
    let o = run(&[
        &"--quiet",
        &"fog",
        &"render",
        &scene,
        &"--rays",
        &empty,
        &"--out",
        &d.path().join("z.exr"),
    ]);
    refused(&o, &["rays", "at least one ray"]);
    assert!(!d.path().join("z.exr").exists());
}

#[test]
fn a_pyramid_is_replaced_as_a_whole() {
    let (d, m, p) = with_pyramid();
    // a three-level pyramid replaced by a one-level one: no layer of the old one survives
    let o = decompose(&m, &["--levels", "3"], &p);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(p.join("detail_2_psi_psi.npy").exists());
    let o = decompose(&m, &["--levels", "1"], &p);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> = std::fs::read_dir(&p)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "approx.npy",
            "detail_0_phi_psi.npy",
            "detail_0_psi_phi.npy",
            "detail_0_psi_psi.npy",
            "manifest.json"
        ]
    );
    // nothing is left beside it
    let left: Vec<String> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with(".brume"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    // a folder holding anything else is not a pyramid and is not replaced
    let foreign = d.path().join("docs");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("thesis.txt"), b"mine").unwrap();
    let o = decompose(&m, &[], &foreign);
    refused(&o, &["thesis.txt", "new or empty folder"]);
    assert_eq!(std::fs::read(foreign.join("thesis.txt")).unwrap(), b"mine");
    // the current folder holds the input: refused
    let o = support::brume()
        .current_dir(d.path())
        .args([
            "--quiet",
            "wavelet",
            "decompose",
            "m.npy",
            "--basis",
            "linear",
        ])
        .args(["--levels", "1", "--boundary", "zero", "--out", "."])
        .output()
        .unwrap();
    refused(&o, &["input of this run"]);
}

/// Ctrl-C while `decompose` rewrites an existing pyramid: afterwards the folder is the old
/// pyramid byte for byte or a complete new one, never a mix, and no temporary is left.
#[cfg(unix)]
#[test]
fn an_interrupted_rewrite_leaves_the_old_pyramid_or_the_new_one() {
    let d = tempfile::tempdir().unwrap();
    let n = 512;
    let mut r = brume::num::rng::SplitMix64(11);
    let big: Vec<f64> = (0..n * n).map(|_| r.f()).collect();
    let m = d.path().join("big.npy");
    write_f64(&m, &[n, n], &big);
    let p = d.path().join("P");
    let o = decompose(&m, &["--levels", "3"], &p);
    assert!(o.status.success(), "{}", stderr(&o));
    let old = snapshot(&p);
    let mut outcomes = (0, 0);
    for delay_ms in [5u64, 30, 60, 120, 250, 500] {
        let mut child = support::brume()
            .args(["--quiet", "wavelet", "decompose"])
            .arg(&m)
            .args([
                "--basis",
                "bspline:4",
                "--levels",
                "2",
                "--boundary",
                "zero",
            ])
            .arg("--out")
            .arg(&p)
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = std::process::Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
        let code = child.wait().unwrap().code();
        assert!(code == Some(130) || code == Some(0), "{code:?}");
        let now = snapshot(&p);
        if now == old {
            outcomes.0 += 1;
        } else {
            // the new pyramid, complete: it reads and reconstructs, and its manifest is new
            let (stored, man) = brume::wavelet::store::read_pyramid(&p).unwrap();
            assert_eq!(man.m, 4, "a mix: new layers under the old manifest");
            assert_eq!(man.levels, 2);
            drop(stored);
            outcomes.1 += 1;
            // put the old one back for the next delay
            let o = decompose(&m, &["--levels", "3"], &p);
            assert!(o.status.success());
            assert_eq!(snapshot(&p), old, "the old pyramid is deterministic");
        }
        for e in std::fs::read_dir(d.path()).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().to_string();
            assert!(
                !name.starts_with(".brume"),
                "left behind: {name} (delay {delay_ms} ms)"
            );
        }
    }
    eprintln!(
        "interrupts: {} left the old pyramid, {} the new one",
        outcomes.0, outcomes.1
    );
}

/// A full disk (a 64 KiB tmpfs, mounted where permitted: root on Linux) and an unwritable place:
/// a clear error, nothing under the final name, no temporary left.
#[test]
fn a_full_disk_or_an_unwritable_place_leaves_nothing_half_written() {
    let d = tempfile::tempdir().unwrap();
    let m = d.path().join("m.npy");
    let mut r = brume::num::rng::SplitMix64(5);
    let data: Vec<f64> = (0..128 * 128).map(|_| r.f()).collect();
    write_f64(&m, &[128, 128], &data);
    // the parent of the output is a regular file
    let o = decompose(&m, &[], &m.join("P"));
    refused(&o, &["m.npy"]);
    let o = run(&[
        &"--quiet",
        &"fogmap",
        &"julia",
        &"--size",
        &"8,8",
        &"--out",
        &m.join("j.npy"),
    ]);
    refused(&o, &["m.npy"]);
    #[cfg(target_os = "linux")]
    {
        let mnt = d.path().join("tiny");
        std::fs::create_dir(&mnt).unwrap();
        let mounted = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
            .arg(&mnt)
            .stderr(std::process::Stdio::null())
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        if !mounted {
            eprintln!("cannot mount a tmpfs here (not root?): the full-disk case is skipped");
            return;
        }
        // a 128×128 f64 pyramid (about 150 KiB of layers) does not fit in 64 KiB
        let p = mnt.join("P");
        let o = decompose(&m, &[], &p);
        let e = refused(&o, &[]);
        assert!(e.contains("No space left") || e.contains("space"), "{e}");
        // a single file that does not fit
        let j = mnt.join("j.npy");
        let o = run(&[
            &"--quiet", &"fogmap", &"julia", &"--size", &"128,128", &"--out", &j,
        ]);
        refused(&o, &["j.npy"]);
        let left: Vec<_> = std::fs::read_dir(&mnt).unwrap().collect();
        let _ = std::process::Command::new("umount").arg(&mnt).status();
        assert!(left.is_empty(), "left on the full disk: {left:?}");
    }
}

#[test]
fn resource_requests_beyond_the_limits_are_refused_before_work() {
    let d = tempfile::tempdir().unwrap();
    let m = d.path().join("m.npy");
    write_f64(&m, &[16, 16], &map16());
    let t0 = std::time::Instant::now();
    for n in ["100000", "18446744073709551615"] {
        let o = run(&[
            &"--threads",
            &n,
            &"--quiet",
            &"fogmap",
            &"julia",
            &"--size",
            &"8,8",
            &"--out",
            &d.path().join("j.npy"),
        ]);
        refused(&o, &["threads", "at most", n]);
    }
    // --tolerance below the rounding floor; --margin whose layers need 16 GiB
    let o = decompose(&m, &["--tolerance", "1e-300"], &d.path().join("P"));
    refused(&o, &["tolerance", "4 ε"]);
    let o = decompose(&m, &["--margin", "8192"], &d.path().join("P"));
    refused(&o, &["margin 8192", "would need", "bytes", "memory limit"]);
    assert!(!d.path().join("P").exists());
    // smoke inject at 4096×4096×16: refused with the bytes it would need
    let text = std::fs::read_to_string(support::fixture("smoke/fig12_4_particles.toml"))
        .unwrap()
        .replacen(
            "extinction_resolution = [32, 32, 32]",
            "extinction_resolution = [4096, 4096, 16]",
            1,
        );
    let scene = d.path().join("big.toml");
    std::fs::write(&scene, text).unwrap();
    let o = run(&[
        &"--quiet",
        &"smoke",
        &"inject",
        &scene,
        &"--out",
        &d.path().join("V"),
    ]);
    refused(&o, &["4096", "would need", "memory limit"]);
    assert!(
        t0.elapsed().as_secs() < 20,
        "refusals must come before the work: {:?}",
        t0.elapsed()
    );
}

/// A PNG whose header declares `w × h` pixels of `color_type` (0 gray, 6 RGBA) and `depth` bits,
/// with a token IDAT: a decompression bomb's header, checked before decoding.
fn png_header_only(w: u32, h: u32, depth: u8, color_type: u8) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = 0xffff_ffffu32;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xedb8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }
    fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        out.extend_from_slice(&body);
        out.extend_from_slice(&crc32(&body).to_be_bytes());
    }
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[depth, color_type, 0, 0, 0]);
    chunk(&mut out, b"IHDR", &ihdr);
    // a zlib stream of one stored empty block
    chunk(
        &mut out,
        b"IDAT",
        &[
            0x78, 0x01, 0x01, 0x00, 0x00, 0xff, 0xff, 0x00, 0x00, 0x00, 0x01,
        ],
    );
    chunk(&mut out, b"IEND", &[]);
    out
}

#[test]
fn image_bombs_are_refused_from_their_headers() {
    let d = tempfile::tempdir().unwrap();
    // 16k × 16k RGBA16: 2 GiB decoded plus 8 GiB of f64 samples, beyond the default 4 GiB
    let bomb = d.path().join("bomb.png");
    std::fs::write(&bomb, png_header_only(16384, 16384, 16, 6)).unwrap();
    let t0 = std::time::Instant::now();
    let o = decompose(&bomb, &[], &d.path().join("P"));
    refused(
        &o,
        &["bomb.png", "16384x16384", "would need", "memory limit"],
    );
    // 16k × 16k gray8 (2.25 GiB) under a 1 GiB budget set by the environment
    let gray = d.path().join("gray.png");
    std::fs::write(&gray, png_header_only(16384, 16384, 8, 0)).unwrap();
    let o = support::brume()
        .env("BRUME_MEMORY_LIMIT", "1G")
        .args(["--quiet", "diff"])
        .arg(&gray)
        .arg(&gray)
        .output()
        .unwrap();
    refused(&o, &["gray.png", "would need", "BRUME_MEMORY_LIMIT=1G"]);
    assert!(t0.elapsed().as_secs() < 10, "{:?}", t0.elapsed());
}

/// `realdir/` holding a sentinel `sentinel` (bytes `keep me`), `dirlink -> realdir` and
/// `filelink -> realdir/sentinel`, in `d`.
#[cfg(unix)]
fn linked_folder(d: &Path, sentinel: &str) -> (PathBuf, PathBuf, PathBuf) {
    let real = d.join("realdir");
    std::fs::create_dir_all(&real).unwrap();
    let file = real.join(sentinel);
    std::fs::write(&file, b"keep me").unwrap();
    let dirlink = d.join("dirlink");
    std::os::unix::fs::symlink(&real, &dirlink).unwrap();
    let filelink = d.join("filelink");
    std::os::unix::fs::symlink(&file, &filelink).unwrap();
    (real, dirlink, filelink)
}

#[cfg(unix)]
#[test]
fn folder_outputs_given_as_links_are_refused_and_never_written_through() {
    let smoke = support::fixture("smoke/fig12_4_particles.toml");
    let tetra = support::fixture("smoke/mesh_tetra.toml");
    let fog = support::fixture("fog/scene16.toml");
    type Case<'a> = (&'a str, Vec<&'a dyn AsRef<std::ffi::OsStr>>);
    let cases: Vec<Case> = vec![
        ("extinction.npy", vec![&"smoke", &"inject", &smoke]),
        ("geometry.npy", vec![&"smoke", &"voxelize", &tetra]),
        ("occlusion_0.npy", vec![&"smoke", &"propagate", &smoke]),
        ("budget.npy", vec![&"budget", &fog]),
        (
            "sweep_mu.csv",
            vec![
                &"sweep",
                &fog,
                &"--knob",
                &"mu",
                &"--values",
                &"1",
                &"--repeats",
                &"1",
            ],
        ),
        ("julia64.png", vec![&"demo"]),
    ];
    for (sentinel, head) in cases {
        let d = tempfile::tempdir().unwrap();
        let (real, dirlink, filelink) = linked_folder(d.path(), sentinel);
        let before = snapshot(&real);
        for (link, name) in [(&dirlink, "dirlink"), (&filelink, "filelink")] {
            let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&"--quiet"];
            args.extend(head.iter().copied());
            args.extend([&"--out" as &dyn AsRef<std::ffi::OsStr>, link]);
            let o = run(&args);
            let e = refused(&o, &[name, "symbolic link", "output folder"]);
            assert!(
                std::fs::symlink_metadata(link)
                    .unwrap()
                    .file_type()
                    .is_symlink(),
                "{sentinel}: {e}"
            );
            assert_eq!(snapshot(&real), before, "{sentinel} via {name}: {e}");
        }
    }
}

#[test]
fn a_folder_output_that_is_a_file_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("existing_file");
    std::fs::write(&file, b"keep me").unwrap();
    let o = run(&[&"--quiet", &"demo", &"--out", &file]);
    refused(&o, &["existing_file", "not a directory", "output folder"]);
    assert_eq!(std::fs::read(&file).unwrap(), b"keep me");
    let smoke = support::fixture("smoke/fig12_4_particles.toml");
    let o = run(&[&"--quiet", &"smoke", &"inject", &smoke, &"--out", &file]);
    refused(&o, &["existing_file", "not a directory"]);
    assert_eq!(std::fs::read(&file).unwrap(), b"keep me");
}

/// A `.npy` file whose header (padded like NumPy's) is `dict`, with `data` after it.
fn npy_with_header(dict: &str, data: &[u8]) -> Vec<u8> {
    // spaces and a newline end the header so the data start at a multiple of 64
    let pad = " ".repeat(63 - (10 + dict.len()) % 64);
    let header = format!("{dict}{pad}\n");
    let len = (header.len() as u16).to_le_bytes();
    [b"\x93NUMPY\x01\x00", &len[..], header.as_bytes(), data].concat()
}

/// The hostile `.npy` inputs kept in `fixtures/fuzz/`, built here by their definition: a
/// header of 26 nested lists (its parse used to take time exponential in the depth: more than
/// 10 s), and a 20-byte file declaring a header of 0xFFFFFFF0 bytes (allocated before anything
/// was checked: 4 GiB, then an abort).
fn hostile_npys() -> Vec<(&'static str, Vec<u8>)> {
    let nested = npy_with_header(
        &format!(
            "{{'descr': {}'<f8'{}, 'fortran_order': False, 'shape': (2,), }}",
            "[".repeat(26),
            "]".repeat(26)
        ),
        &[0; 16],
    );
    let mut forged = b"\x93NUMPY\x02\x00".to_vec();
    forged.extend_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
    forged.extend_from_slice(&[b' '; 8]);
    vec![
        ("npy_nested_26.npy", nested),
        ("npy_header_len_4g.npy", forged),
    ]
}

/// Every reader of arrays refuses the hostile headers at once, naming the file; the copies in
/// `fixtures/fuzz/` are these very bytes.
#[test]
fn hostile_npy_headers_are_refused_at_once() {
    let d = tempfile::tempdir().unwrap();
    let good = d.path().join("good.npy");
    write_f64(&good, &[2], &[0.0, 1.0]);
    for (name, bytes) in hostile_npys() {
        let stored = std::fs::read(support::fixture(&format!("fuzz/{name}"))).unwrap();
        assert_eq!(
            stored, bytes,
            "fixtures/fuzz/{name} differs from its definition"
        );
        let p = d.path().join(name);
        std::fs::write(&p, &bytes).unwrap();
        let t0 = std::time::Instant::now();
        let needle = if name.contains("nested") {
            "nests brackets 27 deep"
        } else {
            "4294967280 bytes"
        };
        refused(&run(&[&"--quiet", &"diff", &p, &good]), &[name, needle]);
        refused(&decompose(&p, &[], &d.path().join("P")), &[name, needle]);
        let o = run(&[
            &"--quiet",
            &"fog",
            &"optical-depth",
            &support::fixture("fog/scene16.toml"),
            &"--rays",
            &p,
            &"--out",
            &d.path().join("od.npy"),
        ]);
        refused(&o, &[name, needle]);
        assert!(t0.elapsed().as_secs() < 5, "{name}: {:?}", t0.elapsed());
    }
}

/// Inputs read whole (a scene, an OBJ, a shard sidecar, a pyramid manifest, `golden.toml`)
/// given as links to endless devices are refused at once, naming the link, instead of being
/// read until memory runs out.
#[cfg(unix)]
#[test]
fn device_inputs_are_refused_at_once() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    for dev in ["/dev/zero", "/dev/urandom"] {
        let t0 = std::time::Instant::now();
        let link = |name: &str| {
            let p = d.path().join(name);
            let _ = std::fs::remove_file(&p);
            std::os::unix::fs::symlink(dev, &p).unwrap();
            p
        };
        let needle = "not a regular file";
        let scene = link("scene.toml");
        for cmd in [["fog", "render"], ["smoke", "render"]] {
            let o = run(&[&"--quiet", &cmd[0], &cmd[1], &scene, &"--out", &out]);
            refused(&o, &["scene.toml", needle]);
        }
        // a smoke scene whose mesh is the device
        link("tetra.obj");
        let mesh_scene = d.path().join("mesh.toml");
        std::fs::copy(support::fixture("smoke/mesh_tetra.toml"), &mesh_scene).unwrap();
        let o = run(&[
            &"--quiet",
            &"smoke",
            &"voxelize",
            &mesh_scene,
            &"--out",
            &out,
        ]);
        refused(&o, &["tetra.obj", needle]);
        // a shard sidecar
        let part = link("r.shard-0000-of-0001.json");
        refused(
            &run(&[&"--quiet", &"merge", &part]),
            &["r.shard-0000-of-0001.json", needle],
        );
        // a pyramid's manifest
        let p = d.path().join("P");
        std::fs::create_dir_all(&p).unwrap();
        let _ = std::fs::remove_file(p.join("manifest.json"));
        std::os::unix::fs::symlink(dev, p.join("manifest.json")).unwrap();
        let o = run(&[&"--quiet", &"wavelet", &"reconstruct", &p, &"--out", &out]);
        refused(&o, &["manifest.json", needle]);
        // golden.toml
        let f = d.path().join("fx");
        std::fs::create_dir_all(&f).unwrap();
        let _ = std::fs::remove_file(f.join("golden.toml"));
        std::os::unix::fs::symlink(dev, f.join("golden.toml")).unwrap();
        let o = run(&[&"--quiet", &"fixtures", &"check", &"--fixtures", &f]);
        refused(&o, &["golden.toml", needle]);
        assert!(t0.elapsed().as_secs() < 10, "{dev}: {:?}", t0.elapsed());
    }
}

/// `diff --heatmap` of a 5000 × 1 array used to magnify it 480 times (480 × 2.4 M pixels,
/// 3.4 GB) and abort; now it is drawn unmagnified (its longer side is past 8192 / 2) above the
/// 360-pixel colour bar, and refused against a budget too small for that figure.
#[test]
fn a_tall_heatmap_is_drawn_at_a_sensible_size_or_refused() {
    let d = tempfile::tempdir().unwrap();
    let (a, b) = (d.path().join("a.npy"), d.path().join("b.npy"));
    write_f64(&a, &[5000, 1], &vec![0.0; 5000]);
    write_f64(
        &b,
        &[5000, 1],
        &(0..5000).map(|i| i as f64).collect::<Vec<_>>(),
    );
    let png = d.path().join("h.png");
    let t0 = std::time::Instant::now();
    let o = run(&[&"--quiet", &"diff", &a, &b, &"--heatmap", &png]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let (w, h) = image::image_dimensions(&png).unwrap();
    // legend_below: 360 wide; the heatmap's 5000 rows, a gap of 8, the bar's 76 rows
    assert_eq!((w, h), (360, 5000 + 8 + 76));
    assert!(t0.elapsed().as_secs() < 10, "{:?}", t0.elapsed());
    let o = support::brume()
        .env("BRUME_MEMORY_LIMIT", "1M")
        .args(["--quiet", "diff"])
        .arg(&a)
        .arg(&b)
        .arg("--heatmap")
        .arg(d.path().join("h2.png"))
        .output()
        .unwrap();
    refused(&o, &["heatmap figure of 1x5000", "memory limit"]);
    assert!(!d.path().join("h2.png").exists());
}

/// A golden case's tolerance must be a finite number ≥ 0: `abs = nan` made every comparison
/// pass (NaN compares false both ways), so a changed golden file went through.
#[test]
fn golden_tolerances_that_are_not_finite_or_negative_are_refused() {
    let d = tempfile::tempdir().unwrap();
    for (key, v) in [
        ("abs", "nan"),
        ("rel", "inf"),
        ("abs", "-1e-9"),
        ("rel", "-inf"),
    ] {
        let toml = format!(
            "[[case]]\nname = \"c\"\nrun = [[\"fogmap\", \"julia\", \"--size\", \"4,4\", \
             \"--out\", \"{{out}}/j.npy\"]]\noutputs = [\"j.npy\"]\n{key} = {v}\n"
        );
        std::fs::write(d.path().join("golden.toml"), toml).unwrap();
        let o = run(&[&"--quiet", &"fixtures", &"check", &"--fixtures", &d.path()]);
        refused(
            &o,
            &[
                "golden.toml",
                "case[0] (c)",
                &format!("`{key}`"),
                "finite number ≥ 0",
            ],
        );
    }
}

/// A numeric flag given a negative or infinite value reaches brume's own check, which names the
/// flag and the range, instead of being taken for a flag by the parser (`-inf` read as `-i`).
#[test]
fn negative_and_infinite_numbers_reach_the_range_checks() {
    let d = tempfile::tempdir().unwrap();
    let smoke = support::fixture("smoke/fig12_4_particles.toml");
    let out = d.path().join("V");
    for v in ["-inf", "-1", "inf", "nan"] {
        let o = run(&[
            &"--quiet",
            &"smoke",
            &"inject",
            &smoke,
            &"--tolerance",
            &v,
            &"--out",
            &out,
        ]);
        let e = refused(&o, &["--tolerance", "finite number ≥ 0"]);
        assert!(!e.contains("unexpected argument"), "{v}: {e}");
        assert!(!out.exists(), "{v}: nothing may be written");
    }
    let map = support::fixture("fog/fogmap16.npy");
    let o = run(&[
        &"--quiet",
        &"wavelet",
        &"decompose",
        &map,
        &"--basis",
        &"linear",
        &"--levels",
        &"1",
        &"--boundary",
        &"zero",
        &"--tolerance",
        &"-inf",
        &"--out",
        &out,
    ]);
    refused(&o, &["tolerance", "positive number", "-inf"]);
}
