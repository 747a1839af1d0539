//! File interchange: `.npy` arrays, EXR and PNG images, JSON manifests, atomic writes.
//!
//! Everything a user hands brume goes through here and is validated before use: the dtype and
//! shape of an array are checked against the file's length before anything is allocated, and
//! errors name the file and what was expected. Every writer writes to a temporary file in the
//! destination folder and renames it into place, so an interrupted run leaves no half-written
//! output.
//!
//! Conventions (a contract for scripts and GPU harnesses):
//! - arrays are C-order (row-major); a Fortran-order `.npy` is accepted and transposed on read;
//! - image row 0 is array row 0 (the top row of the picture), column 0 is the left;
//! - grayscale PNGs read as `v / (2^bits − 1)`, with no gamma decoding.

mod array;
mod field;
mod image_io;
pub mod provenance;

/// The storage precision of an array in a file; its rounding lives with the GPU emulation.
pub use crate::real::Dtype;
pub use array::{read_npy, write_npy, Array};
pub use field::{read_field, Field};
pub use image_io::{
    read_exr, read_map, read_png_gray, write_exr, write_exr_with, write_png_gray16, write_png_rgb8,
    ExrImage,
};

use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// Largest number of elements brume accepts in one array read from a file (2³² elements,
/// 32 GiB as f64). Sizes beyond it are refused before any allocation.
pub const MAX_ELEMENTS: u64 = 1 << 32;

/// Temporary files of writes in flight, so an interrupted run can remove them
/// ([`remove_inflight_temporaries`]).
static INFLIGHT: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

fn inflight() -> std::sync::MutexGuard<'static, Vec<std::path::PathBuf>> {
    INFLIGHT.lock().unwrap_or_else(|e| e.into_inner())
}

/// The temporary files of the writes in flight now.
pub fn inflight_temporaries() -> Vec<std::path::PathBuf> {
    inflight().clone()
}

/// Removes the temporary files of every write still in flight. The CLI calls it from its
/// Ctrl-C handler before exiting, so an interrupted run leaves neither half-written outputs
/// (those are only ever renamed into place whole) nor temporary files behind.
pub fn remove_inflight_temporaries() {
    for p in inflight().drain(..) {
        let _ = std::fs::remove_file(p);
    }
}

/// Writes a file atomically: `fill` writes into a temporary file created next to `path`, which
/// is then renamed over `path`. The file gets the usual permissions of a new file (on Unix
/// 0666 less the process' umask). On any error the temporary file is removed and `path` is left
/// as it was; on an interrupt see [`remove_inflight_temporaries`].
///
/// # Errors
/// [`Error::Io`] when the folder or the temporary file cannot be created, written or renamed; any
/// error of `fill`. `path` is left as it was.
pub fn atomic_write(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<&mut std::fs::File>) -> Result<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !dir.exists() {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let mut builder = tempfile::Builder::new();
    builder.prefix(".brume-tmp-");
    // the usual permissions of a new file (0666 less the umask), not the temporary file's
    // owner-only 0600, which the rename would otherwise carry over to the output
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut tmp = builder.tempfile_in(dir).map_err(|e| Error::io(dir, e))?;
    let tmp_path = tmp.path().to_path_buf();
    inflight().push(tmp_path.clone());
    let result = fill_and_persist(path, &mut tmp, fill).and_then(|()| {
        tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
        Ok(())
    });
    inflight().retain(|p| p != &tmp_path);
    result
}

fn fill_and_persist(
    path: &Path,
    tmp: &mut tempfile::NamedTempFile,
    fill: impl FnOnce(&mut std::io::BufWriter<&mut std::fs::File>) -> Result<()>,
) -> Result<()> {
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        fill(&mut w)?;
        w.flush().map_err(|e| Error::io(path, e))?;
    }
    tmp.as_file().sync_all().map_err(|e| Error::io(path, e))?;
    Ok(())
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

/// Reads a JSON file into `T`, naming the file and serde's complaint on failure.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read; [`Error::Format`] with serde's complaint when it is
/// not valid JSON for `T`.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::format(path, format!("invalid JSON: {e}")))
}

/// Reads a TOML file into `T`, naming the file and the offending key on failure.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read; [`Error::Format`] naming the offending key when it
/// is not valid TOML for `T`.
pub fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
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
    fn check_finite_names_first_index() {
        let e = check_finite("map", &[2, 2], &[0.0, 1.0, f64::NAN, f64::INFINITY]).unwrap_err();
        match e {
            Error::NonFinite { index, .. } => assert_eq!(index, vec![1, 0]),
            _ => panic!("wrong error"),
        }
    }
}
