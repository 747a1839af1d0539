//! What an output may replace: the checks every writer runs before it creates anything.
//!
//! Always, whether or not a run is tracked: an output path that is a symbolic link, a directory
//! (where a file is expected), a FIFO, a socket or a character or block device is refused, never
//! replaced (a write renames a temporary file over its target, which would silently turn
//! `/dev/null` or a link into a regular file). brume does not write through links: name the
//! link's target itself. A folder output (a command's `--out` folder) is checked likewise,
//! before any work, by [`check_output_folder`]: absent or a real directory, never a link (to a
//! directory or to anything else) nor a file.
//!
//! In a tracked run ([`track_run`], which the command-line tool turns on for every command that
//! reads inputs and writes outputs) a registry remembers every file read through [`crate::io`] and
//! every file and folder written, by their resolved paths (links and `..` resolved,
//! [`std::fs::canonicalize`]). An output is then refused when it names an input of the same run,
//! when it was already written in the same run, and a folder output when it is, or holds, an
//! input of the run. Untracked (the library's default, so that a program or a test may rewrite
//! its own files), only the special-file checks apply.
//!
//! The checks run before the temporary file is created; a file that another process turns into a
//! link between the check and the final rename is not detected (the window is the write itself).

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

static TRACKED: AtomicBool = AtomicBool::new(false);

#[derive(Default)]
struct Registry {
    reads: Vec<PathBuf>,
    writes: Vec<PathBuf>,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    reads: Vec::new(),
    writes: Vec::new(),
});

fn registry() -> std::sync::MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

/// Turns on the run registry for the rest of the process: from now on an output that names a
/// file read (through [`crate::io`], or declared with [`note_input`]) or already written is
/// refused. There is no way to turn it off again.
pub fn track_run() {
    TRACKED.store(true, Ordering::SeqCst);
}

/// Whether [`track_run`] was called.
pub fn tracked() -> bool {
    TRACKED.load(Ordering::SeqCst)
}

/// Records `path` as an input of this run (a no-op unless the run is tracked, or when the path
/// cannot be resolved: then it was not read either). Every reader of [`crate::io`] calls it; a
/// module that reads a file by other means (a TOML scene, an OBJ mesh) calls it too.
pub fn note_input(path: &Path) {
    if !tracked() {
        return;
    }
    if let Ok(p) = std::fs::canonicalize(path) {
        let mut r = registry();
        if !r.reads.contains(&p) {
            r.reads.push(p);
        }
    }
}

/// The files read so far in a tracked run (resolved paths, in the order first read); empty
/// when the run is not tracked.
pub fn inputs_read() -> Vec<PathBuf> {
    registry().reads.clone()
}

/// The resolved form of a path that may not exist yet: the canonical parent (the nearest
/// existing ancestor, canonicalised, with the rest appended) joined with the file name.
fn resolve(path: &Path) -> PathBuf {
    if let Ok(p) = std::fs::canonicalize(path) {
        return p;
    }
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()
            .map(|d| d.join(path))
            .unwrap_or_else(|_| path.to_path_buf())
    };
    let mut tail = Vec::new();
    let mut cur = abs.as_path();
    loop {
        if let Ok(c) = std::fs::canonicalize(cur) {
            let mut out = c;
            for t in tail.iter().rev() {
                out.push(t);
            }
            return out;
        }
        match (cur.parent(), cur.file_name()) {
            (Some(p), Some(n)) => {
                tail.push(n.to_os_string());
                cur = p;
            }
            _ => return abs,
        }
    }
}

fn refuse(path: &Path, why: String) -> Error {
    Error::format(path, format!("refusing to write: {why}"))
}

/// What kind of special file `path` is, if it is one (`None`: absent or a regular file).
fn special_kind(meta: &std::fs::Metadata) -> Option<&'static str> {
    let ft = meta.file_type();
    if ft.is_symlink() {
        return Some("a symbolic link (brume neither replaces links nor writes through them; name the target itself)");
    }
    if ft.is_dir() {
        return Some("a directory, where a file is expected");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return Some("a FIFO (named pipe), not a regular file");
        }
        if ft.is_char_device() {
            return Some("a character device, not a regular file");
        }
        if ft.is_block_device() {
            return Some("a block device, not a regular file");
        }
        if ft.is_socket() {
            return Some("a socket, not a regular file");
        }
    }
    if !ft.is_file() {
        return Some("not a regular file");
    }
    None
}

/// Checks that `path` may be written as a file (see the module doc) and, in a tracked run,
/// records it as written. [`super::atomic_write`] calls it first.
///
/// # Errors
/// [`Error::Format`] naming `path` and saying why when `path` is a link, a directory
/// or a special file, or, in a tracked run, an input of the run or a file the run already wrote.
pub fn check_output_file(path: &Path) -> Result<()> {
    refuse_special(path)?;
    if !tracked() {
        return Ok(());
    }
    let p = resolve(path);
    let mut r = registry();
    refuse_claimed(path, &p, &r)?;
    r.writes.push(p);
    Ok(())
}

/// Refuses `path` when it is a link, a directory or a special file.
fn refuse_special(path: &Path) -> Result<()> {
    if let Ok(meta) = std::fs::symlink_metadata(path) {
        if let Some(kind) = special_kind(&meta) {
            return Err(refuse(path, format!("it is {kind}")));
        }
    }
    Ok(())
}

/// Refuses `path` (resolved to `p`) when it is an input of this run or a file the run already
/// wrote.
fn refuse_claimed(path: &Path, p: &Path, r: &Registry) -> Result<()> {
    if r.reads.iter().any(|q| q == p) {
        return Err(refuse(
            path,
            format!(
                "it is an input of this run ({}); name another output",
                p.display()
            ),
        ));
    }
    if r.writes.iter().any(|q| q == p) {
        return Err(refuse(
            path,
            format!(
                "this run already wrote {}; two outputs name the same file",
                p.display()
            ),
        ));
    }
    Ok(())
}

/// Checks, before any work is done, the files a command will write: each as
/// [`check_output_file`] would (special files always; inputs and earlier outputs in a tracked
/// run) but without recording it, and all pairwise distinct after resolution (`--png x.exr --out
/// x.exr`). A command calls it once its inputs are read, so a refusal costs no computation and
/// no output is written before another is refused.
///
/// # Errors
/// [`Error::Format`] naming the path naming the first path refused and why.
pub fn precheck_outputs(paths: &[&Path]) -> Result<()> {
    let mut seen: Vec<PathBuf> = Vec::new();
    for path in paths {
        refuse_special(path)?;
        let p = resolve(path);
        if seen.contains(&p) {
            return Err(refuse(
                path,
                format!(
                    "two outputs of this command name the same file {}",
                    p.display()
                ),
            ));
        }
        if tracked() {
            refuse_claimed(path, &p, &registry())?;
        }
        seen.push(p);
    }
    Ok(())
}

/// Checks that `dir` may be used as a folder output, the one check every command that writes
/// into a folder runs on it before any work: `dir` is absent (it is then created) or a real
/// directory. It is looked at itself ([`std::fs::symlink_metadata`]): a symbolic link (to a
/// directory or to anything else) is refused, never written through, and so is anything else
/// that is not a directory. As for files, the folders above `dir` are not examined (a path
/// through a linked parent folder is accepted). Nothing is recorded: the files written inside
/// are checked one by one as they are written ([`check_output_file`]); a folder output replaced
/// as a whole is checked by [`check_output_dir`], which runs this check first.
///
/// # Errors
/// [`Error::Format`] naming `dir` and saying that it is a link or not a directory, where an
/// output folder is expected.
pub fn check_output_folder(dir: &Path) -> Result<()> {
    if let Ok(meta) = std::fs::symlink_metadata(dir) {
        let ft = meta.file_type();
        if ft.is_symlink() {
            return Err(refuse(
                dir,
                "it is a symbolic link, where an output folder is expected (brume neither replaces links nor writes through them; name the target itself)".into(),
            ));
        }
        if !ft.is_dir() {
            return Err(refuse(
                dir,
                "it exists and is not a directory, where an output folder is expected".into(),
            ));
        }
    }
    Ok(())
}

/// Checks that `dir` may be replaced as a folder output (a pyramid): it passes
/// [`check_output_folder`] (absent or a real directory, not a link, not a file), and, in a
/// tracked run, neither is nor holds an input of this run nor was already written by it.
/// Records it as written.
///
/// # Errors
/// [`Error::Format`] naming the path saying which rule `dir` breaks.
pub fn check_output_dir(dir: &Path) -> Result<()> {
    check_output_folder(dir)?;
    if !tracked() {
        return Ok(());
    }
    let p = resolve(dir);
    let mut r = registry();
    if let Some(input) = r.reads.iter().find(|f| f.starts_with(&p)) {
        return Err(refuse(
            dir,
            format!(
                "the folder holds {}, an input of this run, and would be replaced as a whole; name another output folder",
                input.display()
            ),
        ));
    }
    if let Some(w) = r
        .writes
        .iter()
        .find(|w| w.starts_with(&p) || p.starts_with(w))
    {
        return Err(refuse(
            dir,
            format!(
                "this run already wrote {}; two outputs overlap",
                w.display()
            ),
        ));
    }
    r.writes.push(p);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolve_of_missing_path_uses_canonical_ancestor() {
        let dir = tempfile::tempdir().unwrap();
        let canon = std::fs::canonicalize(dir.path()).unwrap();
        let p = dir.path().join("a").join("..").join("b.npy");
        // `a` does not exist, so `..` cannot be resolved by the kernel; the path stays lexical
        // below the canonical ancestor
        let r = resolve(&p);
        assert!(r.starts_with(&canon), "{}", r.display());
        std::fs::write(dir.path().join("c.npy"), b"x").unwrap();
        let q = dir.path().join(".").join("c.npy");
        assert_eq!(resolve(&q), canon.join("c.npy"));
    }

    #[cfg(unix)]
    #[test]
    fn special_files_are_refused_untracked() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("t.npy");
        std::fs::write(&target, b"keep").unwrap();
        let link = dir.path().join("l.npy");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let e = check_output_file(&link).unwrap_err().to_string();
        assert!(e.contains("symbolic link"), "{e}");
        let e = check_output_file(dir.path()).unwrap_err().to_string();
        assert!(e.contains("directory"), "{e}");
        let e = check_output_file(Path::new("/dev/null"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("character device"), "{e}");
        assert!(check_output_file(&target).is_ok());
        let e = check_output_dir(&target).unwrap_err().to_string();
        assert!(e.contains("not a directory"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn folder_outputs_that_are_links_or_files_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real");
        std::fs::create_dir(&real).unwrap();
        let file = dir.path().join("f");
        std::fs::write(&file, b"keep").unwrap();
        assert!(check_output_folder(&real).is_ok());
        assert!(check_output_folder(&dir.path().join("absent")).is_ok());
        for (target, name) in [(&real, "dirlink"), (&file, "filelink")] {
            let link = dir.path().join(name);
            std::os::unix::fs::symlink(target, &link).unwrap();
            let e = check_output_folder(&link).unwrap_err().to_string();
            assert!(e.contains(name) && e.contains("symbolic link"), "{e}");
            let e = check_output_dir(&link).unwrap_err().to_string();
            assert!(e.contains("symbolic link"), "{e}");
        }
        let e = check_output_folder(&file).unwrap_err().to_string();
        assert!(
            e.contains("not a directory") && e.contains("output folder"),
            "{e}"
        );
        // the folders above are not examined, as for files
        assert!(check_output_folder(&dir.path().join("dirlink").join("sub")).is_ok());
    }
}
