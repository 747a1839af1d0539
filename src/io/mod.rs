//! File interchange: `.npy` arrays, EXR and PNG images, JSON manifests, atomic writes.
//!
//! Everything a user hands brume goes through here and is validated before use: the dtype and
//! shape of an array are checked against the file's length before anything is allocated, and
//! errors name the file and what was expected. Every writer writes to a temporary file in the
//! destination folder and renames it into place, so an interrupted run leaves no half-written
//! output; a folder output (a pyramid) is written beside its target and swapped in whole
//! ([`write_dir`]). Before anything is created an output path is checked ([`guard`]): links,
//! directories and special files are refused, and in a tracked run so are the run's own inputs.
//!
//! Conventions (a contract for scripts and GPU harnesses):
//! - arrays are C-order (row-major); a Fortran-order `.npy` is accepted and transposed on read;
//! - image row 0 is array row 0 (the top row of the picture), column 0 is the left;
//! - grayscale PNGs read as `v / (2^bits − 1)`, with no gamma decoding.

mod array;
mod bounded;
mod field;
pub mod guard;
mod image_io;
pub mod limits;
mod npy_header;
pub mod provenance;

/// The storage precision of an array in a file; its rounding lives with the GPU emulation.
pub use crate::real::Dtype;
pub use array::{read_npy, write_npy, write_npy_map, Array};
pub use bounded::{open_regular, read_bytes, read_text, MAX_TEXT_BYTES};
pub use field::{read_field, Field};
pub use guard::{note_input, track_run};
pub use image_io::{
    read_exr, read_map, read_png_gray, write_exr, write_exr_with, write_png_gray16, write_png_rgb8,
    ExrImage,
};
pub use limits::{check_allocation, memory_limit};
pub use npy_header::{MAX_NPY_HEADER, MAX_NPY_HEADER_DEPTH};

use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// Largest number of elements brume accepts in one array read from a file (2³² elements,
/// 32 GiB as f64). Sizes beyond it are refused before any allocation.
pub const MAX_ELEMENTS: u64 = 1 << 32;

/// Temporary files of writes in flight, so an interrupted run can remove them
/// ([`remove_inflight_temporaries`]).
static INFLIGHT: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Set by [`remove_inflight_temporaries`]: no write starts after it.
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether [`remove_inflight_temporaries`] has run: the process is being interrupted, and a
/// write that failed for that reason should end the run as interrupted, not as an error.
pub fn interrupted() -> bool {
    INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst)
}

/// Fails once the process is being interrupted (called under the [`inflight`] lock).
fn not_interrupted(path: &Path) -> Result<()> {
    if INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) {
        return Err(Error::Unsupported(format!(
            "{}: not written, the run is being interrupted",
            path.display()
        )));
    }
    Ok(())
}

fn inflight() -> std::sync::MutexGuard<'static, Vec<std::path::PathBuf>> {
    INFLIGHT.lock().unwrap_or_else(|e| e.into_inner())
}

/// The temporary files of the writes in flight now.
pub fn inflight_temporaries() -> Vec<std::path::PathBuf> {
    inflight().clone()
}

/// Removes the temporary files and folders of every write still in flight. The CLI calls it
/// from its Ctrl-C handler before exiting, so an interrupted run leaves neither half-written
/// outputs (those are only ever renamed into place whole) nor temporary files behind. A folder
/// swap in progress ([`write_dir`]) holds the same lock, so this waits until the swap is done:
/// the target is then the old folder or the new one, never a mix.
///
/// From then on no write of this process starts: a writer that has not yet created its
/// temporary file fails instead (creating a temporary and registering it happen under the same
/// lock), so nothing new appears while the process exits.
pub fn remove_inflight_temporaries() {
    let mut list = inflight();
    INTERRUPTED.store(true, std::sync::atomic::Ordering::SeqCst);
    for p in list.drain(..) {
        if p.is_dir() {
            let _ = std::fs::remove_dir_all(p);
        } else {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Writes a file atomically: `fill` writes into a temporary file created next to `path`, which
/// is then renamed over `path`. The file gets the usual permissions of a new file (on Unix
/// 0666 less the process' umask). On any error (a full disk included: the data are flushed and
/// synced before the rename; inside a folder output being filled on this thread, [`write_dir`],
/// the sync is done before the folder's swap instead) the temporary file is removed and `path`
/// is left as it was; on an interrupt see [`remove_inflight_temporaries`]. `path` is first
/// checked by [`guard::check_output_file`].
///
/// # Errors
/// [`Error::Format`] when `path` is refused by [`guard::check_output_file`] (a link, a directory,
/// a special file, an input of a tracked run, ...); [`Error::Io`] when the folder or the temporary file cannot
/// be created, written or renamed; any error of `fill`. `path` is left as it was.
pub fn atomic_write(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<&mut std::fs::File>) -> Result<()>,
) -> Result<()> {
    guard::check_output_file(path)?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".brume-tmp-");
    // the usual permissions of a new file (0666 less the umask), not the temporary file's
    // owner-only 0600, which the rename would otherwise carry over to the output
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    // the folder and the temporary are created and registered under the interrupt lock
    let (mut tmp, tmp_path) = {
        let mut list = inflight();
        not_interrupted(path)?;
        if !dir.exists() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        let tmp = builder.tempfile_in(dir).map_err(|e| Error::io(dir, e))?;
        let tmp_path = tmp.path().to_path_buf();
        list.push(tmp_path.clone());
        (tmp, tmp_path)
    };
    // inside a folder output the sync is left to the folder's sync thread ([`write_dir`])
    let deferred = DEFERRED_SYNC.with(|d| d.borrow().as_ref().map(|w| w.sender.clone()));
    let filled = fill_and_persist(path, &mut tmp, fill, deferred.is_none());
    // the rename under the interrupt lock, so the cleanup never races a new name into a folder
    // it is removing
    let mut list = inflight();
    let result = filled.and_then(|()| {
        not_interrupted(path)?;
        tmp.persist(path).map_err(|e| Error::io(path, e.error))
    });
    list.retain(|p| p != &tmp_path);
    drop(list);
    let file = result?;
    if let Some(tx) = deferred {
        // the sync thread lives until the folder is swapped in (it ends only then)
        let _ = tx.send((path.to_path_buf(), file));
    }
    Ok(())
}

fn fill_and_persist(
    path: &Path,
    tmp: &mut tempfile::NamedTempFile,
    fill: impl FnOnce(&mut std::io::BufWriter<&mut std::fs::File>) -> Result<()>,
    sync: bool,
) -> Result<()> {
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        fill(&mut w)?;
        w.flush().map_err(|e| Error::io(path, e))?;
    }
    if sync {
        tmp.as_file().sync_all().map_err(|e| Error::io(path, e))?;
    }
    Ok(())
}

/// The sync thread of a folder output being filled on this thread ([`write_dir`]): the files
/// [`atomic_write`] completes are sent to it and synced there, while the next ones are
/// computed and written.
struct SyncWorker {
    sender: std::sync::mpsc::Sender<(std::path::PathBuf, std::fs::File)>,
    thread: std::thread::JoinHandle<Result<()>>,
}

impl SyncWorker {
    /// `None` when no thread can be started: then every file is synced before its rename.
    fn start() -> Option<Self> {
        let (sender, rx) = std::sync::mpsc::channel::<(std::path::PathBuf, std::fs::File)>();
        let thread = std::thread::Builder::new()
            .name("brume-fsync".into())
            .spawn(move || {
                // every file is synced even after a failure, the first failure is reported
                let mut first = Ok(());
                for (path, file) in rx {
                    if let Err(e) = file.sync_all() {
                        if first.is_ok() {
                            first = Err(Error::io(&path, e));
                        }
                    }
                }
                first
            })
            .ok()?;
        Some(Self { sender, thread })
    }

    /// Waits until every file sent is synced; the first failure, naming its file.
    fn finish(self) -> Result<()> {
        drop(self.sender);
        self.thread
            .join()
            .unwrap_or_else(|_| Err(Error::Unsupported("the file sync thread failed".into())))
    }
}

std::thread_local! {
    static DEFERRED_SYNC: std::cell::RefCell<Option<SyncWorker>> =
        const { std::cell::RefCell::new(None) };
}

/// Writes raw bytes atomically (see [`atomic_write`]).
///
/// # Errors
/// Those of [`atomic_write`].
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    atomic_write(path, |w| w.write_all(bytes).map_err(|e| Error::io(path, e)))
}

/// Writes a value as pretty-printed JSON, atomically.
///
/// # Errors
/// [`Error::Format`] when `value` cannot be serialised; those of [`atomic_write`].
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::format(path, format!("cannot serialise JSON: {e}")))?;
    write_bytes(path, text.as_bytes())
}

/// Writes a folder output (a pyramid: several files that only make sense together) as a whole
/// or not at all. `dir` is checked by [`guard::check_output_dir`]; `fill` writes the files into a
/// new temporary folder beside `dir` (same parent, so the swap is a rename); then, under the lock
/// the Ctrl-C cleanup takes, an existing `dir` is renamed aside, the new folder renamed in and
/// the old one removed. On any error of `fill` the temporary folder is removed and `dir` is
/// left as it was.
///
/// Durability: after a crash or power loss the folder under `dir` is the old one or the whole
/// new one, never one with a half-written or missing file. The files [`atomic_write`] writes
/// into the temporary folder on the calling thread are synced by a helper thread while `fill`
/// goes on (their final name is the folder's, which nothing sees before the swap, so a file
/// need not be on disk before its rename inside the temporary folder); the swap waits until
/// every one of them and the temporary folder's entries are synced, and a failed sync fails
/// the write (naming the file) with `dir` left as it was. Files written on other threads are
/// synced before their rename, as [`atomic_write`] always does. After the swap the parent
/// folder is synced once, so the new folder's name is durable when this returns
/// (notes/benchmarks.md measures what the syncs cost).
///
/// An existing `dir` is replaced only when it is empty or looks like an earlier brume output: it
/// holds a `manifest.json` with a `schema_version` and nothing but regular `.npy`, `.json`,
/// `.png` and `.exr` files. Any other content is refused rather than deleted.
///
/// # Errors
/// [`Error::Format`] when `dir` is refused (a link, a file, an input folder of a tracked run, a
/// folder holding other files, the file-system root); [`Error::Io`] when it cannot be created,
/// written or swapped; any error of `fill`.
pub fn write_dir(dir: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    guard::check_output_dir(dir)?;
    let refuse = |why: String| Error::format(dir, format!("refusing to write: {why}"));
    let name = dir
        .file_name()
        .filter(|n| *n != "." && *n != "..")
        .map(|n| n.to_os_string());
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let (parent, name) = match name {
        Some(n) => (parent, n),
        None => {
            // `.`, `..`, `a/..`: resolve to a real name, so the swap renames the folder itself
            let c = std::fs::canonicalize(dir).map_err(|e| Error::io(dir, e))?;
            match (c.parent(), c.file_name()) {
                (Some(p), Some(n)) => (p.to_path_buf(), n.to_os_string()),
                _ => return Err(refuse("it is the file-system root".into())),
            }
        }
    };
    let target = parent.join(&name);
    let exists = match std::fs::symlink_metadata(&target) {
        Ok(_) => {
            check_replaceable(&target).map_err(refuse)?;
            true
        }
        Err(_) => false,
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".brume-tmp-");
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o777));
    let tmp = {
        let mut list = inflight();
        not_interrupted(dir)?;
        std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
        let tmp = builder
            .tempdir_in(&parent)
            .map_err(|e| Error::io(&parent, e))?
            .keep();
        list.push(tmp.clone());
        tmp
    };
    // the files written on this thread are synced by a sync thread while the next ones are
    // written; all of them, and the folder's entries, before the swap
    let outer =
        DEFERRED_SYNC.with(|d| std::mem::replace(&mut *d.borrow_mut(), SyncWorker::start()));
    let filled = fill(&tmp);
    let worker = DEFERRED_SYNC.with(|d| std::mem::replace(&mut *d.borrow_mut(), outer));
    let synced = worker.map_or(Ok(()), SyncWorker::finish);
    if let Err(e) = filled.and(synced) {
        let mut list = inflight();
        list.retain(|p| p != &tmp);
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    sync_folder(&tmp);
    // the swap, under the lock the Ctrl-C cleanup takes: an interrupt waits for it
    let mut list = inflight();
    not_interrupted(dir)?;
    let result = swap_in(&tmp, &target, &parent, exists);
    list.retain(|p| p != &tmp);
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    drop(list);
    if result.is_ok() {
        sync_folder(&parent);
    }
    result
}

/// Makes the renames in `dir` durable (an fsync of the folder itself), best effort: the files
/// renamed in are complete whether or not it succeeds (their data were synced before the
/// rename); what it adds is that the new names survive a power loss once the call returns. A
/// file system that cannot sync a folder (an error here) leaves the output as complete.
fn sync_folder(dir: &Path) {
    #[cfg(unix)]
    if let Ok(f) = std::fs::File::open(dir) {
        let _ = f.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

/// Why an existing folder may not be replaced by a folder output (see [`write_dir`]).
fn check_replaceable(dir: &Path) -> std::result::Result<(), String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("cannot list it: {e}"))?;
    let mut has_manifest = false;
    let mut count = 0usize;
    for e in entries {
        let e = e.map_err(|e| format!("cannot list it: {e}"))?;
        count += 1;
        let name = e.file_name().to_string_lossy().to_string();
        let regular = e.file_type().map(|t| t.is_file()).unwrap_or(false);
        let ours = [".npy", ".json", ".png", ".exr"]
            .iter()
            .any(|x| name.ends_with(x));
        if !regular || !ours {
            return Err(format!(
                "it holds `{name}`, which is not a file of an earlier brume output (only .npy, .json, .png and .exr files are replaced); name a new or empty folder"
            ));
        }
        if name == "manifest.json" {
            has_manifest = read_text(&e.path(), "a manifest")
                .map(|t| t.contains("\"schema_version\""))
                .unwrap_or(false);
        }
    }
    if count > 0 && !has_manifest {
        return Err(
            "it holds files but no manifest.json with a schema_version, so it is not an earlier brume output; name a new or empty folder"
                .into(),
        );
    }
    Ok(())
}

fn swap_in(tmp: &Path, target: &Path, parent: &Path, exists: bool) -> Result<()> {
    if !exists {
        return std::fs::rename(tmp, target).map_err(|e| Error::io(target, e));
    }
    let aside = tempfile::Builder::new()
        .prefix(".brume-old-")
        .tempdir_in(parent)
        .map_err(|e| Error::io(parent, e))?
        .keep();
    // rename onto an empty directory replaces it (POSIX)
    std::fs::rename(target, &aside).map_err(|e| {
        let _ = std::fs::remove_dir(&aside);
        Error::io(target, e)
    })?;
    if let Err(e) = std::fs::rename(tmp, target) {
        let _ = std::fs::rename(&aside, target);
        return Err(Error::io(target, e));
    }
    std::fs::remove_dir_all(&aside).map_err(|e| Error::io(&aside, e))
}

/// Reads a JSON file into `T`, naming the file and serde's complaint on failure.
///
/// # Errors
/// Those of [`read_text`] (a regular file of at most [`MAX_TEXT_BYTES`]); [`Error::Format`]
/// with serde's complaint when it is not valid JSON for `T`.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    note_input(path);
    let text = read_text(path, "a JSON file")?;
    serde_json::from_str(&text).map_err(|e| Error::format(path, format!("invalid JSON: {e}")))
}

/// Reads a TOML file into `T`, naming the file and the offending key on failure.
///
/// # Errors
/// Those of [`read_text`] (a regular file of at most [`MAX_TEXT_BYTES`]); [`Error::Format`]
/// naming the offending key when it is not valid TOML for `T`.
pub fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    note_input(path);
    let text = read_text(path, "a TOML file")?;
    toml::from_str(&text).map_err(|e| Error::format(path, format!("invalid scene: {e}")))
}

/// Returns the first non-finite value of `data` (C-order) as an [`Error::NonFinite`] naming its
/// multi-index in `shape`.
///
/// # Errors
/// [`Error::NonFinite`] naming `what`, the multi-index and the value of the first non-finite
/// element.
pub fn check_finite(what: &str, shape: &[usize], data: &[f64]) -> Result<()> {
    match data.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(flat) => Err(Error::NonFinite {
            what: what.to_string(),
            index: unravel(flat, shape),
            value: data[flat],
        }),
    }
}

/// What identifies a file's content cheaply: its length and modification time. A reader takes
/// one before and one after reading; a difference means the file changed while it was read.
pub(crate) fn stamp(path: &Path) -> Result<(u64, Option<std::time::SystemTime>)> {
    let m = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    Ok((m.len(), m.modified().ok()))
}

/// Refuses a read whose file changed between `before` and now ([`stamp`]).
///
/// # Errors
/// [`Error::Format`] naming the file when its length or modification time changed.
pub(crate) fn unchanged_since(
    path: &Path,
    before: (u64, Option<std::time::SystemTime>),
) -> Result<()> {
    if stamp(path)? != before {
        return Err(Error::format(
            path,
            "the file changed while it was being read; read it again once the writer is done",
        ));
    }
    Ok(())
}

/// A path's extension, lower-cased (empty when it has none): how readers pick a format.
pub(crate) fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default()
}

/// C-order flat index → multi-index.
pub fn unravel(mut flat: usize, shape: &[usize]) -> Vec<usize> {
    let mut idx = vec![0; shape.len()];
    for (d, &n) in shape.iter().enumerate().rev() {
        if n > 0 {
            idx[d] = flat % n;
            flat /= n;
        }
    }
    idx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unravel_matches_c_order() {
        let shape = [2, 3, 4];
        let mut flat = 0;
        for i in 0..2 {
            for j in 0..3 {
                for k in 0..4 {
                    assert_eq!(unravel(flat, &shape), vec![i, j, k]);
                    flat += 1;
                }
            }
        }
    }

    #[test]
    fn atomic_write_leaves_nothing_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.bin");
        let r = atomic_write(&p, |w| {
            w.write_all(b"partial").unwrap();
            Err(Error::Unsupported("interrupted".into()))
        });
        assert!(r.is_err());
        assert!(!p.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn writes_in_flight_are_registered_for_interrupt_cleanup() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.bin");
        let mut seen = None;
        atomic_write(&p, |w| {
            w.write_all(b"data").unwrap();
            // the one temporary file in this folder is registered while the write is in flight
            let mine: Vec<_> = inflight_temporaries()
                .into_iter()
                .filter(|t| t.starts_with(dir.path()))
                .collect();
            assert_eq!(mine.len(), 1);
            assert!(mine[0].exists());
            seen = Some(mine[0].clone());
            Ok(())
        })
        .unwrap();
        let tmp = seen.unwrap();
        assert!(!tmp.exists());
        assert!(!inflight_temporaries().contains(&tmp));
        assert_eq!(std::fs::read(&p).unwrap(), b"data");
    }

    #[test]
    fn a_file_changing_while_read_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        write_npy(&p, &[4], &[1.0, 2.0, 3.0, 4.0], Dtype::F64).unwrap();
        let before = stamp(&p).unwrap();
        assert!(unchanged_since(&p, before).is_ok());
        // another writer appends while the reader works
        let mut f = std::fs::OpenOptions::new().append(true).open(&p).unwrap();
        f.write_all(&[0u8; 8]).unwrap();
        drop(f);
        let e = unchanged_since(&p, before).unwrap_err().to_string();
        assert!(e.contains("changed while it was being read"), "{e}");
    }

    #[test]
    fn a_folder_output_is_swapped_in_whole_or_not_at_all() {
        let root = tempfile::tempdir().unwrap();
        let d = root.path().join("P");
        write_dir(&d, |t| {
            write_bytes(&t.join("manifest.json"), b"{\"schema_version\": 1}")?;
            write_bytes(&t.join("a.npy"), b"old")
        })
        .unwrap();
        // a failing rewrite leaves the old folder as it was and nothing beside it
        let r = write_dir(&d, |t| {
            write_bytes(&t.join("manifest.json"), b"{\"new\": 1}")?;
            Err(Error::Unsupported("interrupted".into()))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(d.join("a.npy")).unwrap(), b"old");
        assert_eq!(
            std::fs::read(d.join("manifest.json")).unwrap(),
            b"{\"schema_version\": 1}"
        );
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
        // a successful one replaces every file: the old layer is gone
        write_dir(&d, |t| {
            write_bytes(&t.join("manifest.json"), b"{\"schema_version\": 1}")
        })
        .unwrap();
        assert!(!d.join("a.npy").exists());
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
        // a folder with foreign content is refused, not deleted
        std::fs::write(d.join("notes.txt"), b"mine").unwrap();
        let e = write_dir(&d, |_| Ok(())).unwrap_err().to_string();
        assert!(e.contains("notes.txt"), "{e}");
        assert_eq!(std::fs::read(d.join("notes.txt")).unwrap(), b"mine");
    }

    #[test]
    fn a_folder_outputs_files_are_synced_by_its_sync_thread_only_while_it_is_filled() {
        let deferred = || DEFERRED_SYNC.with(|d| d.borrow().is_some());
        let root = tempfile::tempdir().unwrap();
        assert!(!deferred());
        let d = root.path().join("P");
        write_dir(&d, |t| {
            assert!(deferred());
            // a file written on another thread is synced there, before its rename
            let t2 = t.to_path_buf();
            std::thread::spawn(move || {
                assert!(!DEFERRED_SYNC.with(|d| d.borrow().is_some()));
                write_bytes(&t2.join("b.npy"), b"other thread")
            })
            .join()
            .unwrap()?;
            write_bytes(&t.join("manifest.json"), b"{\"schema_version\": 1}")?;
            write_bytes(&t.join("a.npy"), &[7u8; 100_000])
        })
        .unwrap();
        assert!(!deferred());
        assert_eq!(std::fs::read(d.join("a.npy")).unwrap(), vec![7u8; 100_000]);
        assert_eq!(std::fs::read(d.join("b.npy")).unwrap(), b"other thread");
        // a failed fill ends the sync thread too: later writes sync before their rename
        let r = write_dir(&d, |t| {
            write_bytes(&t.join("a.npy"), b"x")?;
            Err(Error::Unsupported("interrupted".into()))
        });
        assert!(r.is_err() && !deferred());
        assert_eq!(std::fs::read(d.join("a.npy")).unwrap(), vec![7u8; 100_000]);
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 1);
    }

    #[test]
    fn check_finite_names_first_index() {
        let e = check_finite("map", &[2, 2], &[0.0, 1.0, f64::NAN, f64::INFINITY]).unwrap_err();
        match e {
            Error::NonFinite { index, .. } => assert_eq!(index, vec![1, 0]),
            _ => panic!("wrong error"),
        }
    }
}
