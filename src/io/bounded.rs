//! Whole-file reads with a stated limit: every input brume reads whole (a scene, a manifest, a
//! sidecar, an OBJ mesh, a golden file) is read here. Only regular files are read (a link is
//! followed to its target): a device such as `/dev/zero` or `/dev/urandom` never ends, and a
//! FIFO blocks until someone writes to it. A file is read through a limit one byte past its
//! maximum, so one that grows while it is read is refused as well.

use crate::error::{Error, Result};
use std::io::Read;
use std::path::Path;

/// Largest text input (a TOML scene, a JSON manifest or sidecar, `golden.toml`) brume reads:
/// 64 MiB, far beyond any such file it writes or reads.
pub const MAX_TEXT_BYTES: u64 = 64 << 20;

/// Opens `path` for reading, refusing anything but a regular file (after following links).
///
/// # Errors
/// [`Error::Io`] when the file cannot be opened; [`Error::Format`] naming the file when it is a
/// device, a FIFO, a socket or a folder.
pub fn open_regular(path: &Path) -> Result<std::fs::File> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    regular(path, &meta)?;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    // the path may have been replaced between the two calls: check what was opened
    regular(path, &file.metadata().map_err(|e| Error::io(path, e))?)?;
    Ok(file)
}

fn regular(path: &Path, meta: &std::fs::Metadata) -> Result<()> {
    if meta.is_file() {
        return Ok(());
    }
    let kind = if meta.is_dir() {
        "a folder"
    } else {
        "a device, FIFO or socket"
    };
    Err(Error::format(
        path,
        format!("not a regular file ({kind}); brume reads inputs only from regular files"),
    ))
}

/// The bytes of the regular file `path`, refused beyond `max` bytes (`what` names the kind of
/// input in the refusal) and beyond the memory budget ([`super::limits`]).
///
/// # Errors
/// Those of [`open_regular`]; [`Error::Format`] naming the file when it holds more than `max`
/// bytes; [`Error::Unsupported`] when its length exceeds the memory budget; [`Error::Io`] when
/// it cannot be read.
pub fn read_bytes(path: &Path, max: u64, what: &str) -> Result<Vec<u8>> {
    let file = open_regular(path)?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let too_long = || {
        Error::format(
            path,
            format!(
                "{what} larger than {max} bytes ({}), the most brume reads",
                super::limits::human_bytes(max)
            ),
        )
    };
    if len > max {
        return Err(too_long());
    }
    super::check_allocation(&format!("{}: reading {what}", path.display()), Some(len))?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > max {
        return Err(too_long());
    }
    Ok(bytes)
}

/// The UTF-8 text of the regular file `path`, at most [`MAX_TEXT_BYTES`] (`what` names the kind
/// of input in a refusal: "a smoke scene").
///
/// # Errors
/// Those of [`read_bytes`]; [`Error::Format`] naming the file when it is not UTF-8.
pub fn read_text(path: &Path, what: &str) -> Result<String> {
    let bytes = read_bytes(path, MAX_TEXT_BYTES, what)?;
    String::from_utf8(bytes).map_err(|e| {
        Error::format(
            path,
            format!(
                "{what} must be UTF-8 text: invalid byte at offset {}",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    /// Links to endless devices are refused at once, naming the link, for every whole-file
    /// read.
    #[cfg(unix)]
    #[test]
    fn links_to_devices_are_refused_at_once() {
        let dir = tempfile::tempdir().unwrap();
        for dev in ["/dev/zero", "/dev/urandom"] {
            let link = dir.path().join("scene.toml");
            let _ = std::fs::remove_file(&link);
            std::os::unix::fs::symlink(dev, &link).unwrap();
            let t = Instant::now();
            for r in [
                read_text(&link, "a scene").map(|_| ()),
                read_bytes(&link, 1 << 40, "a mesh").map(|_| ()),
                super::super::read_toml::<toml::Table>(&link).map(|_| ()),
                super::super::read_json::<serde_json::Value>(&link).map(|_| ()),
                super::super::read_npy(&link).map(|_| ()),
            ] {
                let m = r.unwrap_err().to_string();
                assert!(
                    m.contains("scene.toml") && m.contains("not a regular file"),
                    "{m}"
                );
            }
            assert!(t.elapsed() < Duration::from_secs(2));
        }
        let m = read_text(dir.path(), "a scene").unwrap_err().to_string();
        assert!(m.contains("a folder"), "{m}");
    }

    /// Reference: the file's own bytes; one byte over the limit is refused, naming the file.
    #[test]
    fn reads_are_bounded_and_exact() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.json");
        std::fs::write(&p, b"{\"a\": 1}").unwrap();
        assert_eq!(read_bytes(&p, 8, "a manifest").unwrap(), b"{\"a\": 1}");
        assert_eq!(read_text(&p, "a manifest").unwrap(), "{\"a\": 1}");
        let m = read_bytes(&p, 7, "a manifest").unwrap_err().to_string();
        assert!(
            m.contains("m.json") && m.contains("a manifest larger than 7 bytes"),
            "{m}"
        );
        std::fs::write(&p, b"ok\xff").unwrap();
        let m = read_text(&p, "a manifest").unwrap_err().to_string();
        assert!(m.contains("m.json") && m.contains("offset 2"), "{m}");
    }
}
